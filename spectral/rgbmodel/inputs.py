"""The RGB model's inputs, made in one place: spectra for what the user gave as RGB, and
the RGB colours the RGB model multiplies (given, or derived from spectra).

The scene loader keeps what the user wrote: a spectrum, or an RGB triple (linear, in the
scene's ``[settings] space``). At render and shade set-up :func:`prepare` makes, for the
spectral model, an upsampled spectrum for each RGB triple (Jakob & Hanika 2019 through
:mod:`spectral.colorimetry.upsampling`) and a reflectance background's emission under the
space's white; :func:`light_rgb` and :func:`material_rgb` give the RGB model its colours:
the RGB the user gave when it applies (:func:`given_rgb_applies`), else the colours of the
spectra through the render's projection (the one exit from spectra to colour).

User RGB names a colour as the CIE observer sees it, so upsampling inverts colorimetry's
projection (:class:`~spectral.colorimetry.projection.Projection`) of the scene's own space,
not the render's.
"""

from __future__ import annotations

from dataclasses import replace
from weakref import WeakKeyDictionary

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..colorimetry.spaces import colour_space, white_spectrum
from ..colorimetry.upsampling import rgb_to_reflectance
from ..scene.lights import POSITIONED_KINDS, Light, check_attenuation_gain, check_light_peak
from ..scene.loader import Scene
from ..scene.materials import Material, finish_material
from ..scene.settings import Settings
from ..spectra.spectrum import Quantity, Spectrum
from ..validate import Table

_PREPARED: WeakKeyDictionary[Scene, Scene] = WeakKeyDictionary()


def pending(scene: Scene) -> bool:
    """Whether ``scene`` holds RGB (or a reflectance background) whose spectra are not made."""
    background = scene.background
    return (
        any(light.spectrum is None for light in scene.lights)
        or any(m.pending for m in scene.materials)
        or (background is None and scene.background_rgb is not None)
        or (background is not None and background.quantity is Quantity.REFLECTANCE)
    )


def prepare(scene: Scene) -> Scene:
    """``scene`` with every spectrum made that the user gave as RGB (and a reflectance
    background's emission); the scene itself when there is none. Errors that need those
    spectra (a light's peak, a point light's attenuated peak, the physical flavour's
    energy check) name the scene entry as the loader's do. Made once per scene."""
    if not pending(scene):
        return scene
    made = _PREPARED.get(scene)
    if made is None:
        settings = scene.settings
        projection = Projection.create(settings.grid, settings.observer, settings.space)
        background, background_rgb = _background(scene, projection)
        made = replace(
            scene,
            lights=tuple(_light(light, settings, projection) for light in scene.lights),
            materials=tuple(_material(m, settings, projection) for m in scene.materials),
            background=background,
            background_rgb=background_rgb,
        )
        _PREPARED[scene] = made
    return made


def rgb_emission(
    rgb: NDArray[np.float64], projection: Projection, observer: str = "cie1931"
) -> Spectrum:
    """A relative emission spectrum whose projected colour is the linear ``rgb`` (>= 0) of
    ``projection``'s space: the space's white times a reflectance upsampled (Jakob & Hanika
    2019) to the colour that makes the product come out as ``rgb``.

    The white's own projection P(W) is neutral only up to the grid's truncation and
    sampling (P(D65)/Y = (0.997, 1.001, 0.998) on 400–700 nm at 5 nm), so the reflectance
    asked for is rgb ⊙ Y(W)/P(W), not rgb itself; exact to the upsampling's round trip.
    """
    grid = projection.grid
    name = f"rgb:{list(rgb)}"
    white = white_spectrum(projection.space, grid)
    white_y = projection.xyz(white.values)[1]
    target = np.asarray(rgb, dtype=np.float64) * (white_y / projection(white.values))
    peak = float(target.max())
    if peak <= 0:
        return Spectrum(grid, np.zeros(grid.count), Quantity.RELATIVE, name)
    refl = rgb_to_reflectance(target / peak, projection.space, grid, observer)
    return Spectrum(grid, refl.values * white.values * (peak / white_y), Quantity.RELATIVE, name)


def _light(light: Light, settings: Settings, projection: Projection) -> Light:
    """A light given as RGB with its spectrum in the flavour's unit: classic, the upsampled
    shape (colour and luminance of the RGB) times the intensity, which the RGB model's
    colour carries too; physical, the shape's total over the grid equal to the amount."""
    given = light.given
    if light.spectrum is not None or given is None:
        return light
    shape = rgb_emission(given.rgb, projection, settings.observer)
    table = Table({}, given.where)
    if settings.shading == "classic":
        factor, quantity, rgb = given.amount, Quantity.RELATIVE, given.rgb * given.amount
    else:
        factor, quantity, rgb = given.amount / shape.integrate(), Quantity.ENERGY, None
    check_light_peak(table, given.key, given.shown, shape, factor)
    spectrum = shape.scaled(factor, quantity)
    if light.kind in POSITIONED_KINDS:
        check_attenuation_gain(table, spectrum, light.attenuation)
    return replace(light, spectrum=spectrum, rgb=rgb)


def _material(material: Material, settings: Settings, projection: Projection) -> Material:
    """A material with RGB coefficients (kd, ks, ka, a mirror's kr, a glass's internal
    transmittance) given their upsampled reflectances, then the
    flavour's rules (:func:`~spectral.scene.materials.finish_material`); in the physical
    flavour its default ambient's RGB is the albedo kd + ks of the RGB model."""
    if not material.pending:
        return material

    def reflectance(spectrum: Spectrum | None, rgb: NDArray[np.float64] | None) -> Spectrum:
        if spectrum is not None:
            return spectrum
        return rgb_to_reflectance(rgb, projection.space, settings.grid, settings.observer)

    def optional(spectrum: Spectrum | None, rgb: NDArray[np.float64] | None) -> Spectrum | None:
        return None if spectrum is None and rgb is None else reflectance(spectrum, rgb)

    made = replace(
        material,
        diffuse=reflectance(material.diffuse, material.diffuse_rgb),
        specular=reflectance(material.specular, material.specular_rgb),
        ambient=reflectance(material.ambient, material.ambient_rgb),
        mirror=optional(material.mirror, material.mirror_rgb),
        transmittance=optional(material.transmittance, material.transmittance_rgb),
    )
    made = finish_material(made, settings)
    if settings.shading == "physical" and material.ambient_default:
        made = replace(made, ambient_rgb=_albedo_rgb(made, projection))
    return made


def _albedo_rgb(material: Material, projection: Projection) -> NDArray[np.float64] | None:
    """The RGB model's kd + ks where the user gave either as RGB (None where neither)."""
    if material.diffuse_rgb is None and material.specular_rgb is None:
        return None
    kd, ks = (
        given if given is not None else projection.reflectance_rgb(spectrum)
        for given, spectrum in (
            (material.diffuse_rgb, material.diffuse),
            (material.specular_rgb, material.specular),
        )
    )
    return kd + ks


def _background(
    scene: Scene, projection: Projection
) -> tuple[Spectrum | None, NDArray[np.float64] | None]:
    """The background's emission: RGB upsampled; a reflectance seen under the space's
    white at luminance 1; anything else as loaded."""
    background, rgb = scene.background, scene.background_rgb
    if background is None and rgb is not None:
        return rgb_emission(rgb, projection, scene.settings.observer), rgb
    if background is not None and background.quantity is Quantity.REFLECTANCE:
        white = white_spectrum(projection.space, scene.grid)
        white = white.scaled(1.0 / projection.xyz(white.values)[1])
        return (background * white).scaled(1.0, Quantity.RELATIVE), None
    return background, rgb


# --- the RGB model's colours ----------------------------------------------------------------


def given_rgb_applies(scene: Scene, projection: Projection) -> bool:
    """Whether RGB the user gave in ``scene`` can be used as-is with ``projection``.

    Such RGB is in the scene's ``[settings] space`` (its spectra were upsampled there). In
    another output space (``--space``, ``render(space=...)``) the same numbers would mean
    other colours, so the RGB model derives those inputs from the upsampled spectra instead,
    as it does for every named spectrum.
    """
    own, out = colour_space(scene.settings.space), projection.space
    return bool(
        np.allclose(own.matrix_from_xyz, out.matrix_from_xyz, rtol=0, atol=1e-12)
        and np.allclose(own.white_xy, out.white_xy, rtol=0, atol=1e-12)
    )


def light_rgb(light: Light, projection: Projection, use_given: bool = True) -> NDArray[np.float64]:
    """The RGB model's colour of a light (of a prepared scene): the colour of its spectrum,
    unless given (and ``use_given``)."""
    if use_given and light.rgb is not None:
        return light.rgb
    return projection(light.spectrum)


def material_rgb(
    material: Material, projection: Projection, use_given: bool = True
) -> tuple[NDArray[np.float64], ...]:
    """The RGB model's (ka, kd, ks) of a material (of a prepared scene): each reflectance's
    colour under the space's white, unless the user gave RGB (and ``use_given``)."""

    def rgb(given, spectrum):
        if use_given and given is not None:
            return given
        return projection.reflectance_rgb(spectrum)

    return (
        rgb(material.ambient_rgb, material.ambient),
        rgb(material.diffuse_rgb, material.diffuse),
        rgb(material.specular_rgb, material.specular),
    )


def emission_rgb(material: Material, projection: Projection) -> NDArray[np.float64]:
    """The RGB model's radiance of an emitting material: the colour of its emission
    spectrum (W·sr⁻¹·m⁻²·nm⁻¹ ȳ-weighted, as a light's); zeros for non-emitters."""
    if material.emission is None:
        return np.zeros(3)
    return projection(material.emission)


# --- the prefiltered RGB model (Ward & Eydelberg-Vileshin 2002) --------------------------


def prefiltered_colour(
    reflectance: Spectrum, light: NDArray[np.float64], projection: Projection
) -> NDArray[np.float64]:
    """A reflectance's prefiltered RGB (unitless, 3): the colour of (reflectance × light)
    over the colour of the light, per channel (Ward & Eydelberg-Vileshin 2002), so that the
    RGB model's first bounce light_rgb ⊙ kd is the colour of the product of spectra, exactly.
    A channel where the light's colour is not positive (a light outside the gamut) takes
    the reflectance's colour under the space's white, as the plain RGB model does."""
    lit = projection(light)
    plain = projection.reflectance_rgb(reflectance)
    if not np.any(light > 0):
        return plain
    product = projection(reflectance.values * light)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(lit > 0, product / lit, plain)


def prefiltered_material_rgb(
    material: Material, projection: Projection, light: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """The prefiltered model's (ka, kd, ks) of a material (of a prepared scene) under
    ``light`` (:meth:`spectral.scene.loader.Scene.light_spectrum`): each reflectance's
    :func:`prefiltered_colour`; the RGB a user gave is not used (prefiltering needs the
    spectrum, here the upsampled one)."""
    return tuple(
        prefiltered_colour(spectrum, light, projection)
        for spectrum in (material.ambient, material.diffuse, material.specular)
    )

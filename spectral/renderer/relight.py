"""Relighting a direct-lit render: its per-pixel geometric factors, and each light's colour
products under other spectra.

The direct integrator's image is a sum over lights (:mod:`spectral.renderer.phong`): each
camera sample on material m adds ka·La (the ambient products A_m) and, for each direct
light l, D_l·P^d_ml + S_l·P^s_ml, where D_l and S_l are the wavelength-independent factors
of :func:`~spectral.renderer.phong.geometric_factors` (cosine, lobe, fall-off, shadow) and
P^d_ml, P^s_ml the per-(material, light) products E_l·kd and E_l·ks of the model's tables
(the spectral model's projected once through the film's exit: the exact fast path). The
film averages a pixel's samples, so a pixel p is

    I_p = (background share) + Σ_m w_pm·A_m + Σ_l Σ_m (D̄_plm·P^d_ml + S̄_plm·P^s_ml)

with w_pm the share of its samples that hit material m and D̄_plm, S̄_plm the factors of
those samples summed over the pixel's samples (:class:`LightFactors`, made by
:func:`light_factors`). Giving light l another spectrum changes only its products, so the
relit image is the rendered one plus Σ_m D̄_plm·ΔP^d_ml + S̄_plm·ΔP^s_ml (an ambient light:
w_pm·ΔA_m). The products are made here, by the tables every integrator reads
(:func:`~spectral.renderer.tables.channel_tables`), for each spectrum the comparison page
offers (:data:`RELIGHT_SPECTRA`, :func:`relighting`): the page only sums factor × product,
and the physics stays in one place. A fluorescent material's products are its matrix on
the light (D·E), still one per (material, light): its renders are relit exactly too.

Renders of the whitted and path integrators bounce light between surfaces (a light's
contribution is no longer one product per material) and cannot be relit this way
(:func:`relight_problem`); neither can a camera's processed image (its white balance and
development are not linear in one light).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..errors import SpectralError
from ..rgbmodel.fluorescence import RGB_MODELS
from ..rgbmodel.inputs import prepare
from ..scene.camera import Camera
from ..scene.lights import Light, light_under
from ..scene.loader import Scene
from ..scene.materials import textured_materials
from ..spectra.spectrum import Spectrum
from .film import Film
from .phong import SurfacePoints, geometric_factors
from .raycast import scene_epsilon, trace, visibility
from .tables import channel_tables, direct_lights

if TYPE_CHECKING:
    from .render import RenderResult

BLACKBODY_KELVIN = (1900, 2200, 2500, 2700, 2856, 3000, 3500, 4000, 4500, 5000, 5500, 6000,
                    6500, 7500, 9000, 12000)  # fmt: skip
"""The blackbodies the page offers, K (1900 K: a candle's; 2856 K: CIE A's)."""

LED_PEAKS_NM = (405, 430, 450, 460, 470, 490, 505, 520, 530, 550, 570, 590, 610, 630, 660)
"""The single LEDs the page offers, by peak (nm; Ohno's shape, FWHM 20 nm)."""


def relight_spectra() -> tuple[tuple[str, str], ...]:
    """(family, name) of every spectrum the comparison page offers a light: the CIE
    illuminants the library knows (``cie:*``, colour-science's), the blackbodies of
    :data:`BLACKBODY_KELVIN` and the LEDs of :data:`LED_PEAKS_NM`."""
    from ..spectra.library import available

    cie = [("CIE illuminant", name) for name in available()["cie"]]
    blackbodies = [("blackbody", f"blackbody:{k}") for k in BLACKBODY_KELVIN]
    leds = [("LED", f"led:{peak}") for peak in LED_PEAKS_NM]
    return tuple(cie + blackbodies + leds)


RELIGHT_MODELS = ("spectral", *RGB_MODELS)
"""The models whose images can be relit (not the camera's: its development is not
linear in one light)."""


@dataclass(frozen=True, eq=False)
class LightFactors:
    """The wavelength-independent factors of a direct render, per pixel and material.

    A pixel's entries are consecutive (row-major pixels, then material): ``count`` (H·W,)
    how many entries each pixel has (the materials its camera samples hit; 0: all missed),
    ``material`` (E,) each entry's material index, ``weight`` (E,) the share of the pixel's
    samples that hit it (unitless; the ambient light's factor), ``diffuse`` and ``specular``
    (L, E) the factors D_l and S_l of :func:`~spectral.renderer.phong.geometric_factors`
    (shadows included) of those samples, summed over them and divided by the pixel's sample
    count (unitless in the classic flavour; sr⁻¹ times the light's irradiance per unit of
    its amount in the physical one), for each of the L direct lights."""

    width: int
    height: int
    count: NDArray[np.int32]
    material: NDArray[np.int32]
    weight: NDArray[np.float64]
    diffuse: NDArray[np.float64]
    specular: NDArray[np.float64]

    @property
    def entries(self) -> int:
        """E, the number of (pixel, material) entries."""
        return len(self.material)

    def pixel(self) -> NDArray[np.intp]:
        """Each entry's row-major pixel index, (E,)."""
        return np.repeat(np.arange(self.width * self.height), self.count)


def light_factors(scene: Scene, camera: Camera, progress: bool | None = False) -> LightFactors:
    """The :class:`LightFactors` of a direct render of ``scene`` through ``camera``: the same
    camera samples as the render (:meth:`~spectral.scene.camera.Camera.sample_rays`, tile by
    tile as the film takes them), traced and shaded step by step as the direct integrator's
    numpy reference does (:func:`~spectral.renderer.direct.shade_tile_numpy`: hits, shadow
    rays, :func:`~spectral.renderer.phong.geometric_factors`), then summed per (pixel,
    material). ``progress``: a bar over the tiles (None: on a terminal)."""
    from ..progress import bar

    scene = prepare(scene)
    eps = scene_epsilon(scene, camera)
    lights = len(direct_lights(scene))
    materials = max(1, len(scene.materials))
    frame = Film(camera, ())
    samples = camera.samples
    parts: list[tuple] = []
    tiles = bar(frame.tiles(), progress, "relight factors", unit="tile", total=frame.tile_count())
    for p0, p1 in tiles:
        o, d = camera.sample_rays(p0, p1)
        hits = trace(scene, o, d, eps)
        hit = hits.object >= 0
        position = o[hit] + hits.t[hit, None] * d[hit]
        material = textured_materials(scene.materials, scene.objects, hits.object[hit], position)
        points = SurfacePoints(position, hits.normal[hit], material, np.ascontiguousarray(-d[hit]))
        vis = visibility(scene, position, points.normal, eps) if scene.settings.shadows else None
        factors = geometric_factors(points, scene, vis)
        pixel = p0 + np.flatnonzero(hit) // samples
        key = pixel.astype(np.int64) * materials + material
        unique, inverse = np.unique(key, return_inverse=True)
        n = len(unique)
        weight = np.bincount(inverse, minlength=n) / samples
        diffuse = np.array([np.bincount(inverse, factors.diffuse[i], n) for i in range(lights)])
        specular = np.array([np.bincount(inverse, factors.specular[i], n) for i in range(lights)])
        count = np.bincount(unique // materials - p0, minlength=p1 - p0)
        parts.append((count, unique % materials, weight, diffuse.reshape(lights, n) / samples,
                      specular.reshape(lights, n) / samples))  # fmt: skip
    if hasattr(tiles, "close"):
        tiles.close()
    width, height = camera.resolution
    joined = [np.concatenate([part[i] for part in parts], axis=-1) for i in range(5)]
    return LightFactors(
        width, height, joined[0].astype(np.int32), joined[1].astype(np.int32), joined[2],
        joined[3].reshape(lights, -1), joined[4].reshape(lights, -1),
    )  # fmt: skip


def relight_problem(scene: Scene) -> str | None:
    """Why a render of ``scene`` cannot be relit from its factors (None: it can): its
    integrator bounces light, or it has no lights."""
    from .render import integrator_name

    name = integrator_name(scene)
    if name != "direct":
        return (
            f"{name} integrator: light bounces between surfaces, so the image is no sum over "
            "lights of per-pixel factors times per-material products"
        )
    if not scene.lights:
        return "the scene has no lights"
    return None


@dataclass(frozen=True, eq=False)
class LightProducts:
    """One light's colour products for the relit models: ``own`` (G, M, P, 3) as rendered
    and ``under`` (K, G, M, P, 3) with each offered spectrum in its place, for the G models
    of :class:`Relighting`, the M materials and P products (a direct light's diffuse and
    specular, E·kd and E·ks; an ambient light's one, La·ka), in the models' linear colour
    (the lights' unit). ``column`` is its index among the direct lights (its factors' row),
    −1 for an ambient light; ``rendered`` the offered spectrum it was rendered with (−1:
    none of them)."""

    label: str
    kind: str
    spectrum: str
    column: int
    rendered: int
    own: NDArray[np.float64]
    under: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Relighting:
    """What the comparison page needs to relight a direct render: the ``models`` it relights
    (image names), the offered spectra (``names``, ``families``, ``spectra`` (K, Nλ) on the
    render's grid at ``wavelengths_nm``, each scaled to a peak of 1), each light's
    :class:`LightProducts` and the render's :class:`LightFactors`; ``materials`` M."""

    models: tuple[str, ...]
    names: tuple[str, ...]
    families: tuple[str, ...]
    spectra: NDArray[np.float64]
    wavelengths_nm: NDArray[np.float64]
    lights: tuple[LightProducts, ...]
    factors: LightFactors
    materials: int

    def relit(self, images: dict[str, NDArray], choice: dict[int, int]) -> dict[str, NDArray]:
        """The images (each (H, W, 3), of :attr:`models`) with light i under offered spectrum
        ``choice[i]`` (indices into :attr:`names`): the rendered image plus each changed
        light's factors times its change of products (what the page computes, float64)."""
        f = self.factors
        pixel = f.pixel()
        out = {}
        for g, model in enumerate(self.models):
            image = np.asarray(images[model], dtype=np.float64).reshape(-1, 3).copy()
            for i, k in choice.items():
                light = self.lights[i]
                if k == light.rendered:
                    continue
                delta = light.under[k, g] - light.own[g]  # (M, P, 3)
                if light.column < 0:
                    add = f.weight[:, None] * delta[f.material, 0]
                else:
                    add = (f.diffuse[light.column][:, None] * delta[f.material, 0]
                           + f.specular[light.column][:, None] * delta[f.material, 1])  # fmt: skip
                np.add.at(image, pixel, add)
            out[model] = image.reshape(np.shape(images[model]))
        return out


def offered_spectra(scene: Scene) -> list[tuple[str, str, Spectrum]]:
    """(family, name, spectrum on the scene's grid) of each spectrum a light may take: the
    scene's own lights' (named) spectra, then :func:`relight_spectra`; those that cannot be
    read on the grid (data that ends inside it, under the scene's extrapolation) or have no
    luminance (classic) or power (physical) there are left out."""
    from ..scene.lights import emission_measure
    from ..spectra.library import resolve

    settings = scene.settings
    found: dict[str, tuple[str, Spectrum]] = {}
    for light in scene.lights:
        if light.given is None and light.spectrum is not None and light.spectrum.name:
            found.setdefault(light.spectrum.name, ("the scene's lights", light.spectrum))
    for family, name in relight_spectra():
        if name in found:
            continue
        try:
            found[name] = (family, resolve(name, scene.grid, "emission",
                                           extrapolate=settings.extrapolate))  # fmt: skip
        except SpectralError:
            continue
    offered = []
    for name, (family, spectrum) in found.items():
        if emission_measure(spectrum, settings.shading, settings.observer) > 0:
            offered.append((family, name, spectrum))
    return offered


def _group(model: str) -> str:
    """The column group of the tables whose Phong products give ``model``'s image."""
    return "projected" if model == "spectral" else model


def _products(scene: Scene, lights: Sequence[Light], models, projection) -> NDArray[np.float64]:
    """Products (K, G, M, P, 3) of each of ``lights`` (all direct, or all ambient) alone in
    ``scene``, per model: the tables' Phong products (P = 2: diffuse, specular; ambient:
    P = 1, the ambient product)."""
    ambient = lights[0].kind == "ambient"
    per_model = []
    for model in models:
        if ambient:  # ambient lights add up in the tables: one at a time
            rows = [
                channel_tables(
                    replace(scene, lights=(light,)), _group(model), projection
                ).phong.ambient[:, None]
                for light in lights
            ]
            per_model.append(np.stack(rows))  # (K, M, 1, 3)
        else:  # each direct light is its own column of the tables: all at once
            phong = channel_tables(replace(scene, lights=tuple(lights)), _group(model),
                                   projection).phong  # fmt: skip
            both = np.stack([phong.diffuse, phong.specular], axis=2)  # (M, K, 2, 3)
            per_model.append(both.transpose(1, 0, 2, 3))
    return np.stack(per_model, axis=1)


def relighting(
    scene: Scene,
    camera: Camera,
    projection: Projection,
    models: Sequence[str],
    progress: bool | None = False,
) -> Relighting:
    """The :class:`Relighting` of a direct render of ``scene`` through ``camera`` with
    ``models`` (those of :data:`RELIGHT_MODELS`), its colours through ``projection``: the
    factors (:func:`light_factors`) and every light's products under each offered spectrum
    (:func:`offered_spectra`), made by the tables every integrator reads. A SpectralError
    when the render cannot be relit (:func:`relight_problem`)."""
    scene = prepare(scene)
    problem = relight_problem(scene)
    if problem is not None:
        raise SpectralError(f"{scene.source}: cannot be relit: {problem}")
    models = tuple(m for m in models if m in RELIGHT_MODELS)
    if not models:
        raise SpectralError(f"{scene.source}: no image of a model that can be relit")
    offered = offered_spectra(scene)
    names = tuple(name for _, name, _ in offered)
    settings = scene.settings
    lights = []
    column = 0
    for light in scene.lights:
        own_name = light.spectrum.name if light.given is None else ""
        under = [light if name == own_name else
                 light_under(light, spectrum, settings.shading, settings.observer)
                 for _, name, spectrum in offered]  # fmt: skip
        products = _products(scene, [light, *under], models, projection)
        direct = light.kind != "ambient"
        lights.append(LightProducts(
            light.label, light.kind, own_name or "RGB as given", column if direct else -1,
            names.index(own_name) if own_name in names else -1, products[0], products[1:],
        ))  # fmt: skip
        column += direct
    spectra = np.array([s.values / max(float(np.max(s.values)), 1e-300) for _, _, s in offered])
    factors = light_factors(scene, camera, progress)
    return Relighting(
        models, names, tuple(f for f, _, _ in offered), spectra.reshape(len(offered), -1),
        scene.grid.wavelengths, tuple(lights), factors, len(scene.materials),
    )  # fmt: skip


def render_relighting(result: RenderResult, progress: bool | None = False) -> Relighting:
    """:func:`relighting` of a render's result (its scene, camera, space and images)."""
    projection = result.scene.projection(result.space.name)
    return relighting(result.scene, result.camera, projection, tuple(result.images), progress)

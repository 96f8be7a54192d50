"""One Phong equation for both models.

    L = A · ( ka·La + Σ_i E_i · ( kd · D_i + ks · S_i ) )

The geometric factors D_i (diffuse) and S_i (specular) of each light do not depend on
wavelength: they are computed once per sample by :func:`geometric_factors`. The colour sum
is written once, :func:`phong_sum`, over colour tables whose last axis is the channel axis:

- the RGB model's tables: lights and surfaces projected to RGB first, then multiplied (3
  channels);
- the spectral model's per-wavelength products (Nλ channels), to be projected after the
  sum (the reference path);
- the same products projected once per (material, light); as projection is linear, summing
  these is exactly the projected per-wavelength sum, at the cost of the RGB model (the fast
  path).

All three are :class:`~spectral.renderer.tables.ChannelTables` column groups
(:func:`~spectral.renderer.tables.channel_tables`), the tables every integrator reads.

Flavours: ``classic`` is the course's unitless Phong, D = max(0, n·l)·att and
S = [n·l > 0]·max(0, e·r)^p·att with att = 1/(a + b·r + c·r²) for point lights;
``physical`` uses the Lambert BRDF kd/π and the normalised Phong lobe ks·(p+2)/(2π)·cos^p α,
so D = cos θ·G/π and S = cos θ·G·(p+2)/(2π)·max(0, e·r)^p, with G the irradiance per unit
light (1 for a directional light's irradiance, 1/r² for a point light's intensity). Its
results are spectral radiance, W·sr⁻¹·m⁻²·nm⁻¹.

As in the course's exercise, a sample is shaded whichever way its normal faces the viewer
(vertex shading has no back-face test); the renderer turns normals towards the camera.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..errors import SpectralError
from ..rgbmodel.fluorescence import RGB_MODELS
from ..rgbmodel.inputs import prepare
from ..scene.loader import Scene
from .bsdf import phong_factors, rough_factors, rough_glass_factors
from .tables import PhongProducts, channel_tables, direct_lights, spectral_tables

Model = Literal["spectral", "rgb", "rgb-d65", "rgb-reduced", "prefiltered"]
Evaluation = Literal["fast", "reference"]
"""The spectral model's evaluation: the exact projection of products (``"fast"``) or per
wavelength (``"reference"``)."""
CHUNK = 1 << 15  # samples per chunk on the per-wavelength path (bounds its memory)


@dataclass(frozen=True, eq=False)
class SurfacePoints:
    """
    Surface samples to shade (the geometry stage's output).

    ``position`` (n, 3) in world units; ``normal`` (n, 3) unit normals; ``material`` (n,)
    indices into the scene's materials; ``view`` (n, 3) unit vectors towards the viewer, or
    None for a viewer at infinity along the scene's view direction. ``len()`` is n.

    Parameters
    ----------
    position : numpy.ndarray
        Sample positions, (n, 3), world units.
    normal : numpy.ndarray
        Unit normals, (n, 3).
    material : numpy.ndarray
        Indices into ``scene.materials``, (n,), integer.
    view : numpy.ndarray, optional
        Unit vectors towards the viewer, (n, 3); default None (the scene's ``view``).

    Examples
    --------
    >>> import numpy as np
    >>> import spectral as sp
    >>> scene = sp.default_scene()  # a D65 light towards (1, 1, 2), a red plastic
    >>> points = sp.SurfacePoints(
    ...     position=np.zeros((2, 3)),
    ...     normal=np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),
    ...     material=np.zeros(2, dtype=np.intp),
    ... )
    >>> len(points)
    2
    """

    position: NDArray[np.float64]
    normal: NDArray[np.float64]
    material: NDArray[np.intp]
    view: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return len(self.normal)


@dataclass(frozen=True, eq=False)
class GeometricFactors:
    """Per (direct) light and sample: ``diffuse`` and ``specular`` weights, shape (L, n).

    Unitless in the classic flavour; in the physical flavour, sr⁻¹ times the light's
    irradiance per unit of its quantity (1 for directional irradiance, m⁻² for a point
    light's radiant intensity).
    """

    diffuse: NDArray[np.float64]
    specular: NDArray[np.float64]

    def subset(self, sl: slice) -> GeometricFactors:
        return GeometricFactors(self.diffuse[:, sl], self.specular[:, sl])


def _dot(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64] | float:
    """Row-wise dot product of (n, 3) and/or (3,) vectors."""
    if a.ndim == 2 and b.ndim == 2:
        return np.einsum("ij,ij->i", a, b)
    return a @ b if a.ndim == 2 else b @ a if b.ndim == 2 else float(a @ b)


def geometric_factors(
    points: SurfacePoints,
    scene: Scene,
    visibility: NDArray[np.bool_] | None = None,
) -> GeometricFactors:
    """The wavelength-independent factors of every direct light at every sample.

    ``visibility`` (L, n), when given, is the shadow-ray result: False where a light is
    occluded. The reference of the direct integrator's compiled tiles
    (:func:`spectral.renderer.direct_kernel.hit_kernel`, held equal by tests; the
    factors' compiled forms: :mod:`spectral.renderer.bsdf_kernel`).

    Classic flavour: ``diffuse`` is cos θ = n·l (0 facing away), ``specular`` the Phong
    lobe max(e·r, 0)^exponent; physical flavour: the normalised BRDF's Lambert and lobe
    terms times cos θ. Both are multiplied by a point light's fall-off.

    Parameters
    ----------
    points : SurfacePoints
        The n samples.
    scene : Scene
        Its point and directional lights (L of them) and materials' exponents are used.
    visibility : numpy.ndarray, optional
        Shadow-ray result, (L, n), bool; default None (every light visible).

    Returns
    -------
    GeometricFactors
        ``diffuse`` and ``specular`` weights, shape (L, n) each: unitless in the classic
        flavour; in the physical one sr⁻¹ times the light's irradiance per unit of its
        quantity.

    Examples
    --------
    >>> import numpy as np
    >>> import spectral as sp
    >>> scene = sp.default_scene()  # a D65 light towards (1, 1, 2), a red plastic
    >>> points = sp.SurfacePoints(
    ...     position=np.zeros((2, 3)),
    ...     normal=np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),
    ...     material=np.zeros(2, dtype=np.intp),
    ... )
    >>> factors = sp.geometric_factors(points, scene)
    >>> factors.diffuse.round(4).tolist()  # cos θ to the light, per light and point
    [[0.8165, 0.4082]]
    >>> factors.specular.round(4).tolist()
    [[0.0173, 0.0]]
    """
    lights = direct_lights(scene)
    n = points.normal
    view = points.view if points.view is not None else scene.view
    exponent = np.array([m.exponent for m in scene.materials], dtype=np.float64)[points.material]
    physical = scene.settings.shading == "physical"
    diffuse = np.empty((len(lights), len(points)))
    specular = np.empty_like(diffuse)
    for i, light in enumerate(lights):
        geometry = light.geometry(points.position)  # direction, distance, fall-off
        to_light = geometry.direction
        if physical:  # the BRDF's one place: Lambert + the normalised lobe, times cos θ
            shape = (len(n), 3)
            d, s = phong_factors(
                n, np.broadcast_to(view, shape), np.broadcast_to(to_light, shape), exponent
            )
        else:
            cos_theta = _dot(n, to_light)
            lit = cos_theta > 0
            cos_theta = np.where(lit, cos_theta, 0.0)
            # r = 2(n·l)n − l, so e·r = 2(n·l)(n·e) − l·e without forming r.
            e_dot_r = 2.0 * cos_theta * _dot(n, view) - _dot(view, to_light)
            lobe = np.maximum(e_dot_r, 0.0) ** exponent
            d, s = cos_theta, np.where(lit, lobe, 0.0)
        d, s = d * geometry.falloff, s * geometry.falloff  # 1.0 for a directional light
        if visibility is not None:
            d, s = d * visibility[i], s * visibility[i]
        diffuse[i], specular[i] = d, s
    return GeometricFactors(diffuse, specular)


@dataclass(frozen=True, eq=False)
class RoughFactors:
    """Per (direct) light and sample of a rough conductor: ``lobe`` the microfacet BRDF's
    f·cos θᵢ per unit Fresnel reflectance times the light's fall-off (and visibility), sr⁻¹
    times the light's irradiance per unit of its quantity, and ``cos_h`` the cosine of the
    view to the half vector at which F is taken; (L, n) each."""

    lobe: NDArray[np.float64]
    cos_h: NDArray[np.float64]


def rough_light_factors(
    points: SurfacePoints,
    scene: Scene,
    alpha: NDArray[np.float64],
    visibility: NDArray[np.bool_] | None = None,
) -> RoughFactors:
    """The wavelength-independent factors of every direct light at rough-conductor samples
    of GGX roughness ``alpha`` (n,) (:func:`spectral.renderer.bsdf.rough_factors`; the
    light's direction and fall-off from :meth:`~spectral.scene.lights.Light.geometry`, as
    :func:`geometric_factors`); ``visibility`` (L, n): the shadow rays' result. The
    radiance is Σ_i E_i · F(cos_h) · lobe (:func:`rough_light_sum`)."""
    return _lobes_per_light(
        points, scene, visibility, lambda n, view, to: rough_factors(n, view, to, alpha)
    )


def rough_transmission_factors(
    points: SurfacePoints,
    scene: Scene,
    alpha: NDArray[np.float64],
    eta: NDArray[np.float64],
    visibility: NDArray[np.bool_] | None = None,
) -> RoughFactors:
    """The wavelength-independent factors of every direct light on the far side of rough
    glass samples (GGX ``alpha`` (n,), ``eta`` (n,) n(view's side)/n(far side)) through
    its transmission lobe (:func:`spectral.renderer.bsdf.rough_glass_factors`), as
    :func:`rough_light_factors` for reflection; ``visibility`` (L, n): the shadow rays' from
    the far side. The radiance is Σ_i E_i · (1 − F(cos_h)) · lobe (:func:`rough_light_sum`
    with 1 − F)."""
    return _lobes_per_light(
        points, scene, visibility, lambda n, view, to: rough_glass_factors(n, view, to, alpha, eta)
    )


def _lobes_per_light(points: SurfacePoints, scene: Scene, visibility, lobe_of) -> RoughFactors:
    """Per direct light, the lobe ``lobe_of(normal, view, direction to the light)`` (its
    value and cos_h; each (n,)) at ``points`` times the light's fall-off and, where given,
    ``visibility`` (L, n): what :func:`rough_light_factors` and
    :func:`rough_transmission_factors` share."""
    lights = direct_lights(scene)
    n = points.normal
    view = points.view if points.view is not None else scene.view
    shape = (len(n), 3)
    lobe = np.empty((len(lights), len(points)))
    cos_h = np.empty_like(lobe)
    for i, light in enumerate(lights):
        geometry = light.geometry(points.position)
        to_light = np.broadcast_to(geometry.direction, shape)
        f, c, _ = lobe_of(n, np.broadcast_to(view, shape), to_light)
        f = f * geometry.falloff
        if visibility is not None:
            f = f * visibility[i]
        lobe[i], cos_h[i] = f, c
    return RoughFactors(lobe, cos_h)


def rough_light_sum(factors: RoughFactors, reflectance, light) -> NDArray[np.float64]:
    """Σ_i E_i · F(cos_h_i) · lobe_i per sample and channel (n, C): ``reflectance(cos)``
    the Fresnel reflectance (n, C) of the samples at cosines (n,) (the one Fresnel of
    :mod:`spectral.optics`, or a coating's), ``light`` the lights' amounts (L, C), or per
    sample (L, n, C)."""
    out = np.zeros((factors.lobe.shape[1], light.shape[-1]))
    for i in range(factors.lobe.shape[0]):
        out += factors.lobe[i][:, None] * reflectance(factors.cos_h[i]) * light[i]
    return out


def phong_sum(
    factors: GeometricFactors,
    material: NDArray[np.intp],
    tables: PhongProducts,
) -> NDArray[np.float64]:
    """
    The colour sum ka·La + Σ_i (kd·E_i·D_i + ks·E_i·S_i) per sample, shape (n, C).

    The reference of :func:`spectral.renderer.direct_kernel.sum_kernel`.

    Parameters
    ----------
    factors : GeometricFactors
        D_i and S_i, shape (L, n) each (:func:`geometric_factors`).
    material : numpy.ndarray
        Each sample's material index, (n,).
    tables : PhongProducts
        ``ambient`` (M, C), ``diffuse`` and ``specular`` (M, L, C): from
        :func:`spectral_tables` (C = Nλ) or :func:`rgb_tables` (C = 3).

    Returns
    -------
    numpy.ndarray
        The sums, (n, C), float64, in the tables' unit.

    Examples
    --------
    The spectral sum, then projected, and the RGB model's sum: under the space's own white
    (D65 in sRGB) the two agree.

    >>> import numpy as np
    >>> import spectral as sp
    >>> scene = sp.default_scene()  # a D65 light towards (1, 1, 2), a red plastic
    >>> points = sp.SurfacePoints(
    ...     position=np.zeros((2, 3)),
    ...     normal=np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),
    ...     material=np.zeros(2, dtype=np.intp),
    ... )
    >>> factors = sp.geometric_factors(points, scene)
    >>> spectra = sp.phong_sum(factors, points.material, sp.spectral_tables(scene))
    >>> spectra.shape
    (2, 61)
    >>> scene.projection()(spectra).round(4).tolist()
    [[0.3664, 0.0269, 0.0377], [0.1814, 0.0117, 0.0171]]
    >>> rgb = sp.rgb_tables(scene, scene.projection())
    >>> sp.phong_sum(factors, points.material, rgb).round(4).tolist()
    [[0.3664, 0.0269, 0.0377], [0.1814, 0.0117, 0.0171]]
    """
    single = tables.ambient.shape[0] == 1

    def pick(table: NDArray[np.float64]) -> NDArray[np.float64]:
        # One material: broadcast its row instead of gathering n copies.
        return table[0] if single else table[material]

    out = np.broadcast_to(pick(tables.ambient), (len(material), tables.ambient.shape[-1])).copy()
    for i in range(factors.diffuse.shape[0]):
        out += factors.diffuse[i][:, None] * pick(tables.diffuse[:, i])
        out += factors.specular[i][:, None] * pick(tables.specular[:, i])
    return out


def model_tables(
    scene: Scene, model: Model, path: Evaluation, projection: Projection
) -> PhongProducts:
    """The tables :func:`shade` sums for ``model`` and ``path``: 3 channels, except the
    spectral reference path's Nλ."""
    if model in RGB_MODELS:
        return channel_tables(scene, model, projection).phong
    if model != "spectral":
        expected = ", ".join(("spectral", *RGB_MODELS))
        raise SpectralError(f"unknown model {model!r}; expected one of {expected}")
    group = "spectral" if path == "reference" else "projected"
    return channel_tables(scene, group, projection).phong


def shade_spectra(
    points: SurfacePoints, scene: Scene, factors: GeometricFactors | None = None
) -> NDArray[np.float64]:
    """
    Per-wavelength result for every sample, shape (n, Nλ).

    The full spectral values (the scene flavour's unit per nm). Memory grows as n·Nλ;
    shade in chunks for large n.

    Parameters
    ----------
    points : SurfacePoints
        The n samples.
    scene : Scene
        Lights and materials.
    factors : GeometricFactors, optional
        Precomputed :func:`geometric_factors`.

    Returns
    -------
    numpy.ndarray
        The spectra, (n, Nλ), float64.

    Examples
    --------
    >>> import numpy as np
    >>> import spectral as sp
    >>> scene = sp.default_scene()  # a D65 light towards (1, 1, 2), a red plastic
    >>> points = sp.SurfacePoints(
    ...     position=np.zeros((2, 3)),
    ...     normal=np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]),
    ...     material=np.zeros(2, dtype=np.intp),
    ... )
    >>> spectra = sp.shade_spectra(points, scene)
    >>> spectra.shape
    (2, 61)
    >>> spectra[0, ::20].round(3).tolist()  # 400, 500, 600, 700 nm
    [0.038, 0.044, 0.146, 0.433]
    """
    scene = prepare(scene)
    factors = factors if factors is not None else geometric_factors(points, scene)
    return phong_sum(factors, points.material, spectral_tables(scene))


def shade(
    points: SurfacePoints,
    scene: Scene,
    model: Model = "spectral",
    path: Evaluation = "fast",
    projection: Projection | None = None,
    factors: GeometricFactors | None = None,
    tables: PhongProducts | None = None,
) -> NDArray[np.float64]:
    """Shade ``points`` with ``model``; linear colour in the projection's space, (n, 3).

    ``path="reference"`` evaluates the spectral model per wavelength, in chunks, and
    projects each sample's spectrum; ``"fast"`` projects per (material, light) first.
    ``factors`` and ``tables`` (from :func:`model_tables`) may be passed in when the same
    scene is shaded many times. RGB the user gave is made into spectra first
    (:func:`spectral.rgbmodel.prepare`).

    Parameters
    ----------
    points : SurfacePoints
        The n samples.
    scene : Scene
        Lights and materials; it must have at least one material.
    model : {"spectral", "rgb"}, optional
        The spectral model (per wavelength) or the three-primary RGB model; default
        ``"spectral"``.
    path : {"fast", "reference"}, optional
        The evaluation; default ``"fast"``.
    projection : Projection, optional
        The projection to the output space, on the scene's grid; default the scene's own.
    factors : GeometricFactors, optional
        Precomputed :func:`geometric_factors`.
    tables : PhongProducts, optional
        Precomputed tables for ``model`` and ``path``.

    Returns
    -------
    numpy.ndarray
        Linear colour in the projection's space, (n, 3), float64.

    Raises
    ------
    SpectralError
        If the projection's grid is not the scene's, the scene has no materials, or
        ``model`` or ``path`` is unknown.

    Examples
    --------
    ColorChecker red lit head-on by CIE F11: the two models differ by about 3 ΔE.

    >>> import numpy as np
    >>> import spectral as sp
    >>> scene = sp.scene_from_dict({
    ...     "lights": [{"kind": "directional", "spectrum": "cie:F11", "direction": [0, 0, 1]}],
    ...     "materials": [{"name": "red", "diffuse": "colorchecker:red", "specular": 0.0}],
    ... })
    >>> point = sp.SurfacePoints(
    ...     position=np.zeros((1, 3)), normal=np.array([[0.0, 0.0, 1.0]]),
    ...     material=np.zeros(1, dtype=np.intp),
    ... )
    >>> spectral = sp.shade(point, scene)
    >>> rgb = sp.shade(point, scene, model="rgb")
    >>> spectral.round(4).tolist(), rgb.round(4).tolist()
    ([[0.5379, 0.0299, 0.0179]], [[0.6297, 0.0265, 0.0224]])
    >>> round(float(sp.delta_e(spectral, rgb)[0]), 2)
    2.92
    >>> sp.shade(point, scene, path="reference").round(4).tolist()  # per wavelength
    [[0.5379, 0.0299, 0.0179]]
    """
    scene = prepare(scene)
    projection = projection or scene.projection()
    if projection.grid != scene.grid:
        raise SpectralError(f"projection grid {projection.grid} differs from the scene's")
    if len(scene.materials) == 0:
        raise SpectralError(f"{scene.source}: the scene has no materials")
    if path not in ("fast", "reference"):
        raise SpectralError(f"unknown path {path!r}; expected fast or reference")
    factors = factors if factors is not None else geometric_factors(points, scene)
    tables = tables if tables is not None else model_tables(scene, model, path, projection)
    if model == "spectral" and path == "reference":
        out = np.empty((len(points), 3))
        for start in range(0, len(points), CHUNK):
            sl = slice(start, start + CHUNK)
            spectra = phong_sum(factors.subset(sl), points.material[sl], tables)
            out[sl] = projection(spectra)
        return out
    return phong_sum(factors, points.material, tables)

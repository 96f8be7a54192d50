"""Lights: directional, point, spot and ambient, with their spectra in the flavour's unit, and
their geometry as seen from surface points (the one place it is computed: shading's
factors and the renderer's shadow rays both ask :meth:`Light.geometry`). These are the
reference. Their one compiled form, per ray on scalars, is :mod:`spectral.scene.lights_kernel`
(:meth:`Light.geometry` and :meth:`AreaLight.sample`; the direct integrator's compiled
tiles and the path kernel call it), held to these by tests/test_twins.py; importing this
module imports no numba."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..spectra.spectrum import Quantity, Spectrum
from ..validate import Table
from ..warps import unit_circle

LIGHT_KINDS = ("directional", "point", "spot", "ambient")

LIGHT_CODES = {"directional": 0, "point": 1, "spot": 2}
"""A direct light's kind code in the compiled kernels' tables
(:mod:`spectral.scene.lights_kernel`)."""

POSITIONED_KINDS = ("point", "spot")
"""The kinds of light at a position, with a fall-off 1/(a + b·r + c·r²)."""

DEFAULT_CONE_ANGLE = 30.0
"""A spot light's default ``cone_angle``, degrees (pbrt-v4's ``coneangle``)."""
DEFAULT_FALLOFF_WIDTH = 5.0
"""Degrees between a spot light's default ``falloff_start`` and its ``cone_angle``
(pbrt-v4's ``conedeltaangle``)."""

LIGHT_LIMIT = 1e20
"""Largest value a light's spectrum may take (per nm, in the flavour's unit), also once
attenuated at 1 scene unit: beyond it, shaded values overflow the outputs' float32."""


@dataclass(frozen=True, eq=False)
class GivenRGB:
    """A light's colour as the user wrote it: ``rgb``, linear in the scene's ``[settings]
    space``, scaled by ``amount`` (the flavour's unit; a point light's power already
    divided by 4π) given as ``key`` (written as ``shown``). Its spectrum is made at render
    and shade set-up (:func:`spectral.rgbmodel.prepare`); errors found then name
    ``where``, the ``[[lights]]`` entry."""

    rgb: NDArray[np.float64]
    key: str
    amount: float
    shown: float
    where: str


@dataclass(frozen=True, eq=False)
class LightGeometry:
    """A direct light seen from n points.

    ``direction``: unit vectors towards the light, (n, 3), or one (3,) for a directional
    light; ``distance``: world units to the light, (n,), or ``inf`` for a directional light;
    ``falloff``: the attenuation 1/(a + b·r + c·r²) of a point light (unitless in the
    classic flavour, m⁻² per unit intensity in the physical one), (n,); a spot light's
    times its beam's angular factor (:func:`spot_factor`); 1.0 for a directional light.
    """

    direction: NDArray[np.float64]
    distance: NDArray[np.float64] | float
    falloff: NDArray[np.float64] | float


def spot_factor(
    cos_theta: NDArray[np.float64], cos_cone: float, cos_falloff_start: float
) -> NDArray[np.float64]:
    """
    A spot light's angular factor (unitless, 0 to 1) at angle θ from its axis.

    pbrt-v4's convention (``SpotLight::I``, src/pbrt/lights.cpp): the smoothstep of cos θ
    between the cosines of the cone's half-angle and of the fall-off's start, 1 inside the
    fall-off start, 0 beyond the cone, a hard edge where the two angles are equal. (Mitsuba 3's
    ``spot`` ramps linearly in the angle instead; smoothstep in cos θ makes the beam's
    solid angle exact in closed form: :func:`beam_solid_angle`.)

    Parameters
    ----------
    cos_theta : numpy.ndarray
        cos θ of the directions from the light to the shaded points, (n,).
    cos_cone, cos_falloff_start : float
        cos of ``cone_angle`` and of ``falloff_start`` (cos_cone <= cos_falloff_start).

    Returns
    -------
    numpy.ndarray
        The factor, (n,). (Compiled: :func:`spectral.scene.lights_kernel.spot_factor`.)

    Examples
    --------
    >>> import numpy as np
    >>> cosines = np.cos(np.radians([0.0, 25.0, 27.5, 30.0, 40.0]))
    >>> spot_factor(cosines, np.cos(np.radians(30)), np.cos(np.radians(25))).round(3).tolist()
    [1.0, 1.0, 0.531, 0.0, 0.0]
    """
    if cos_cone == cos_falloff_start:  # a hard edge (pbrt's SmoothStep with a == b)
        return np.where(cos_theta < cos_cone, 0.0, 1.0)
    t = np.clip((cos_theta - cos_cone) / (cos_falloff_start - cos_cone), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def cone_cosines(cone_angle: float, falloff_start: float) -> tuple[float, float]:
    """(cos ``cone_angle``, cos ``falloff_start``), unitless, of angles in degrees: the
    numbers a spot light's angular factor (:func:`spot_factor`) and the kernels' tables
    take."""
    return math.cos(math.radians(cone_angle)), math.cos(math.radians(falloff_start))


def beam_solid_angle(cos_cone: float, cos_falloff_start: float) -> float:
    """The integral of :func:`spot_factor` over the sphere of directions, sr:
    2π·((1 − cos start) + (cos start − cos cone)/2) (the smoothstep's mean over its band is
    1/2; pbrt-v4's ``SpotLight::Phi``). A spot of radiant intensity I on its axis emits
    I × this; a ``power`` Φ gives I = Φ / this. A point light's is 4π."""
    return 2 * math.pi * ((1 - cos_falloff_start) + (cos_falloff_start - cos_cone) / 2)


@dataclass(frozen=True, eq=False)
class Light:
    """
    A light: directional, point, spot or ambient.

    ``spectrum`` is in the flavour's unit (see :mod:`spectral.scene.loader`);
    a light the user gave as RGB keeps it in ``given``, and its ``spectrum`` (and ``rgb``,
    the RGB model's colour of a classic light) are None until
    :func:`spectral.rgbmodel.prepare` makes them; ``rgb`` None otherwise: derived.
    :meth:`geometry` gives the direction, distance and fall-off seen from surface points.
    A spot light is a point light times an angular factor (:func:`spot_factor`) of the
    angle θ between its ``axis`` and the direction from it to the shaded point.

    Parameters
    ----------
    kind : {"directional", "point", "spot", "ambient"}
        The kind of light.
    spectrum : Spectrum or None
        The emission, shape (Nλ,), in the flavour's unit: classic, scaled to the luminance
        ``intensity``; physical, directional irradiance W·m⁻²·nm⁻¹, point intensity
        W·sr⁻¹·nm⁻¹ (a spot's on its axis), ambient radiance W·sr⁻¹·m⁻²·nm⁻¹. None while
        a given RGB waits.
    direction : numpy.ndarray, optional
        Unit vector towards the light (3,) (directional).
    position : numpy.ndarray, optional
        World position (3,) (point, spot).
    attenuation : tuple of float, optional
        (a, b, c) of a point or spot light's fall-off 1/(a + b·r + c·r²), r in world
        units; default (1, 0, 0).
    rgb : numpy.ndarray, optional
        The RGB model's colour (3,) of a light the user gave as RGB; None: derived.
    label : str, optional
        The ``[[lights]]`` entry, for messages (e.g. ``"[[lights]] #1"``).
    given : GivenRGB, optional
        The RGB colour and amount as the user wrote them; None for a spectrum.
    axis : numpy.ndarray, optional
        Unit vector (3,) from a spot light along its beam, into the scene (spot).
    cone_angle : float, optional
        Degrees: a spot light's half-angle from its axis beyond which it sends no light.
    falloff_start : float, optional
        Degrees: the half-angle where its smooth fall-off begins (<= ``cone_angle``).

    Examples
    --------
    A point light 2 units above the origin with inverse-square fall-off:

    >>> import numpy as np
    >>> import spectral as sp
    >>> lamp = sp.Light(
    ...     "point", sp.resolve("cie:D65"), position=np.array([0.0, 0.0, 2.0]),
    ...     attenuation=(0.0, 0.0, 1.0),
    ... )
    >>> seen = lamp.geometry(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    >>> seen.direction.tolist(), seen.distance.tolist(), seen.falloff.tolist()
    ([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]], [2.0, 1.0], [0.25, 1.0])

    The same lamp as a spot pointing down, its cone 30° from the axis, fading from 20°:
    the floor's irradiance times r² is 1 on its axis, 0.57 at 25° (the smoothstep is of
    cos θ), 0 at 40°:

    >>> spot = sp.Light(
    ...     "spot", sp.resolve("cie:D65"), position=np.array([0.0, 0.0, 2.0]),
    ...     attenuation=(0.0, 0.0, 1.0), axis=np.array([0.0, 0.0, -1.0]),
    ...     cone_angle=30.0, falloff_start=20.0,
    ... )
    >>> x = 2 * np.tan(np.radians([0.0, 25.0, 40.0]))  # points on the floor z = 0
    >>> floor = np.stack([x, np.zeros(3), np.zeros(3)], axis=1)
    >>> r = 2 / np.cos(np.radians([0.0, 25.0, 40.0]))
    >>> (spot.geometry(floor).falloff * r**2).round(2).tolist()
    [1.0, 0.57, 0.0]

    The lights of the ColorChecker scene:

    >>> scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    >>> [light.kind for light in scene.lights]
    ['directional', 'ambient']
    >>> scene.lights[0].direction.round(3).tolist()
    [-0.324, 0.811, 0.487]
    """

    kind: str
    spectrum: Spectrum | None
    direction: NDArray[np.float64] | None = None
    """Unit vector towards the light (directional)."""
    position: NDArray[np.float64] | None = None
    """World position (point, spot)."""
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)
    rgb: NDArray[np.float64] | None = None
    label: str = ""
    given: GivenRGB | None = None
    axis: NDArray[np.float64] | None = None
    """Unit vector from the light along its beam, into the scene (spot)."""
    cone_angle: float = 180.0
    """Degrees from the axis beyond which a spot sends no light."""
    falloff_start: float = 180.0
    """Degrees from the axis where a spot's smooth fall-off begins."""

    @property
    def cone_cosines(self) -> tuple[float, float]:
        """(cos ``cone_angle``, cos ``falloff_start``) of a spot light (:func:`cone_cosines`)."""
        return cone_cosines(self.cone_angle, self.falloff_start)

    def geometry(self, points: NDArray[np.float64]) -> LightGeometry:
        """Direction, distance and fall-off of this light from ``points`` (n, 3), world
        units; a spot light's fall-off includes its angular factor. An ambient light has
        no direction: asking is an error. (Compiled:
        :func:`spectral.scene.lights_kernel.light_geometry`.)"""
        if self.kind == "directional":
            return LightGeometry(self.direction, np.inf, 1.0)
        if self.kind not in POSITIONED_KINDS:
            raise SpectralError(f"a {self.kind} light has no direction, distance or fall-off")
        offset = self.position - points
        distance = np.sqrt(np.einsum("ij,ij->i", offset, offset))
        direction = offset / np.maximum(distance, 1e-300)[:, None]
        a, b, c = self.attenuation
        with np.errstate(divide="ignore", over="ignore"):
            falloff = 1.0 / (a + b * distance + c * distance * distance)
        # A point light at the point itself (r = 0 with a = 0: infinite irradiance from an
        # undefined direction) contributes nothing rather than inf · 0 = NaN.
        falloff = np.where(np.isfinite(falloff), falloff, 0.0)
        if self.kind == "spot":
            ax, ay, az = self.axis
            # cos θ of the direction from the light, summed as the compiled twin sums it
            cos_theta = -(direction[:, 0] * ax + direction[:, 1] * ay + direction[:, 2] * az)
            falloff = falloff * spot_factor(cos_theta, *self.cone_cosines)
        return LightGeometry(direction, distance, falloff)


def emission_measure(shape: Spectrum, shading: str, observer: str) -> float:
    """What a light's amount sets of its spectrum ``shape`` (a named spectrum on the
    scene's grid): in the classic flavour its luminance Y (the observer's, a flat 1 has
    Y = 1), in the physical one its integral Σ v·Δλ over the grid (the values' unit × nm).
    The loader scales a light's spectrum by amount / this."""
    if shading == "classic":
        from ..colorimetry.observer import luminance

        return luminance(shape.values, shape.grid, observer)
    return shape.integrate()


def emission_quantity(shading: str) -> Quantity:
    """The quantity a light's spectrum holds in ``shading``: relative (classic) or energy."""
    return Quantity.RELATIVE if shading == "classic" else Quantity.ENERGY


def light_under(light: Light, shape: Spectrum, shading: str, observer: str) -> Light:
    """``light`` with the spectrum ``shape`` (a named spectrum on its grid) in place of its
    own, as the scene file would make it with that ``spectrum`` and the same amount: the
    classic flavour's luminance, the physical flavour's irradiance, intensity or radiance
    (a power already turned into intensity), the amount of a light given as RGB as the
    user wrote it. Kind, place, fall-off and cone stay. A SpectralError when ``shape`` has
    no luminance (classic) or no power (physical) on the grid."""
    measure = emission_measure(shape, shading, observer)
    if not measure > 0:
        what = "luminance" if shading == "classic" else "power"
        raise SpectralError(f"{shape.name!r} has no {what} on the grid {shape.grid}")
    if light.given is not None:
        amount = light.given.amount
    else:
        amount = emission_measure(light.spectrum, shading, observer)
    spectrum = shape.scaled(amount / measure, emission_quantity(shading))
    return replace(light, spectrum=spectrum, rgb=None, given=None)


def check_light_peak(t: Table, key: str, amount: float, shape: Spectrum, factor: float) -> None:
    """Raise, naming ``key``, when ``shape`` × ``factor`` would exceed LIGHT_LIMIT; checked in
    Python floats, where an overflow is inf rather than a NumPy warning."""
    peak = float(shape.values.max()) * factor
    if not peak <= LIGHT_LIMIT:
        raise t.error(
            key,
            f"{amount:g} makes the light's spectrum peak at {peak:.3g} per nm, above "
            f"{LIGHT_LIMIT:g}; expected a smaller {key}",
        )


def check_attenuation_gain(
    t: Table, spectrum: Spectrum, attenuation: tuple[float, float, float]
) -> None:
    """Raise, naming ``attenuation``, when a point light attenuated at 1 scene unit would
    exceed LIGHT_LIMIT: 1/(a + b r + c r²) at r = 1 is at most 1/(smallest coefficient)."""
    gain = float(spectrum.values.max()) / min(v for v in attenuation if v > 0)
    if gain > LIGHT_LIMIT:
        raise t.error(
            "attenuation",
            f"{list(attenuation)} scales the light to {gain:.3g} per nm at 1 scene unit, above "
            f"{LIGHT_LIMIT:g}; expected larger coefficients (or a weaker light)",
        )


# --- area lights: objects whose material emits -----------------------------------------


@dataclass(frozen=True, eq=False)
class AreaLight:
    """An emitting object (index ``object`` into the scene's objects, of ``material``):
    its ``area`` (world units², taken as m²) and how to sample points on it uniformly by
    area (:meth:`sample`), with the shape's own normal (the lit side, unless
    ``two_sided``)."""

    object: int
    material: int
    area: float
    two_sided: bool
    shape: object

    def sample(self, u1, u2, u3) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Points (n, 3) uniform on the emitter's area and their unit normals (n, 3), from
        uniform numbers ``u1``, ``u2``, ``u3`` (n,) each; the pdf is 1/``area`` per m²."""
        return _sample_surface(self.shape, u1, u2, u3)


def emitter_area(obj, where: str) -> float:
    """Area (world units²) of an emitting object; refuses shapes that cannot emit (planes
    and boxes) and emitters of zero area, naming ``where``."""
    from .shapes import Mesh, Rectangle, Sphere

    if isinstance(obj, Rectangle):
        lin = obj.matrix[:3, :3]
        area = float(
            np.linalg.norm(np.cross(lin @ obj.u, lin @ obj.v)) * 4 * np.prod(obj.half_size)
        )
    elif isinstance(obj, Sphere):
        lin = obj.matrix[:3, :3]
        scale = np.linalg.svd(lin, compute_uv=False)
        if np.ptp(scale) > 1e-9 * scale.max():
            raise SpectralError(
                f"{where}: an emitting sphere must be scaled alike on every axis (its area "
                "light samples a sphere, not an ellipsoid)"
            )
        area = float(4 * np.pi * (obj.radius * scale[0]) ** 2)
    elif isinstance(obj, Mesh):
        area = float(np.asarray(obj.mesh.area_faces).sum())
    else:
        raise SpectralError(
            f"{where}: an emitting material needs a rectangle, sphere or mesh (area lights); "
            f"found a {type(obj).__name__.lower()}"
        )
    if not (np.isfinite(area) and area > 0):
        raise SpectralError(
            f"{where}: the emitter has zero area ({area:g}); an area light needs one"
        )
    return area


def _sample_surface(obj, u1, u2, u3):
    from .shapes import Mesh, Rectangle, Sphere, normalise

    if isinstance(obj, Rectangle):
        local = (
            obj.point
            + ((2 * u1 - 1) * obj.half_size[0])[:, None] * obj.u
            + ((2 * u2 - 1) * obj.half_size[1])[:, None] * obj.v
        )
        normal = np.broadcast_to(obj.normal, local.shape)
    elif isinstance(obj, Sphere):
        z = 1 - 2 * u1
        r = np.sqrt(np.maximum(0.0, 1 - z * z))
        cos_phi, sin_phi = unit_circle(u2)
        normal = np.stack([r * cos_phi, r * sin_phi, z], axis=1)
        local = obj.center + obj.radius * normal
    elif isinstance(obj, Mesh):
        areas = np.asarray(obj.mesh.area_faces)
        cdf = np.cumsum(areas) / areas.sum()
        face = np.minimum(np.searchsorted(cdf, u3, side="right"), len(cdf) - 1)
        tri = np.asarray(obj.mesh.triangles)[face]
        su = np.sqrt(u1)  # uniform on the triangle (Turk 1990)
        b0, b1 = 1 - su, u2 * su
        points = (
            b0[:, None] * tri[:, 0] + b1[:, None] * tri[:, 1] + (1 - b0 - b1)[:, None] * tri[:, 2]
        )
        return points, np.asarray(obj.mesh.face_normals)[face]
    else:  # pragma: no cover - refused by emitter_area
        raise SpectralError(f"a {type(obj).__name__} cannot emit")
    if obj.identity:
        return local, np.ascontiguousarray(normal)
    world = local @ obj.matrix[:3, :3].T + obj.matrix[:3, 3]
    return world, normalise(normal @ obj.inverse[:3, :3])


def area_lights(scene) -> list[AreaLight]:
    """The scene's area lights: every object whose material has an ``emission``."""
    out = []
    for k, obj in enumerate(scene.objects):
        material = scene.materials[obj.material]
        if material.emission is None:
            continue
        area = emitter_area(obj, f"{scene.source}: object {obj.label!r}")
        out.append(AreaLight(k, obj.material, area, material.two_sided, obj))
    return out

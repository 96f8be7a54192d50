"""Materials: Phong coefficients as reflectance spectra, and the specular kinds the
``whitted`` integrator follows (mirrors, conductors, dielectrics).

``kind``:

- ``"phong"`` (default): the local Phong term; an optional ``mirror`` reflectance adds
  Whitted's reflected term kr·L(reflected ray);
- ``"mirror"``: ideal specular reflection weighted by the reflectance ``mirror`` (kr);
- ``"conductor"``: ideal specular reflection weighted by the unpolarised Fresnel
  reflectance of the complex index ``ior`` (n + ik per wavelength); with a ``roughness``
  α > 0, a rough metal: GGX microfacets of width α (:mod:`spectral.renderer.microfacet`)
  with that Fresnel reflectance per band;
- ``"dielectric"``: Fresnel reflection and Snell refraction through ``ior`` (n per
  wavelength), total internal reflection, and an optional internal ``transmittance`` per
  unit length (Beer–Lambert).

A Phong material may be **fluorescent** (``fluorescence``): its diffuse reflectance is then
a reradiation matrix D[out, in] on the scene's grid (:mod:`spectral.spectra.bispectral`),
whose diagonal is ``diffuse`` (the plain reflectance, what the RGB model sees); the
specular term stays on top.

A ``checker`` texture alternates the diffuse spectrum of a Phong material on planes and
rectangles: the scene holds its second colour as a twin material (:attr:`Checker.twin`),
so every colour table keeps one row per material. The lookup's one compiled form (the
path kernel's) is :mod:`spectral.scene.materials_kernel`; importing this module imports no
numba.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..optics.ior import RefractiveIndex
from ..spectra.bispectral import Reradiation
from ..spectra.spectrum import Quantity, Spectrum
from .settings import Settings

MATERIAL_KINDS = ("phong", "mirror", "conductor", "dielectric", "thin_film")
SPECULAR_KINDS = ("mirror", "conductor", "dielectric", "thin_film")
ROUGH_KINDS = ("conductor", "dielectric")
"""Kinds that take a ``roughness`` (GGX α in [0, 1]; 0: ideal specular; a dielectric's
without a ``film``)."""
FILM_KINDS = ("conductor", "dielectric", "thin_film")
"""Kinds that take a thin-film ``film``: a coating on a metal or glass, or the film alone
(``thin_film``: a free-standing film in air, a soap bubble's wall)."""


@dataclass(frozen=True, eq=False)
class FilmGradient:
    """A film thickness that varies linearly in world space: the film's ``thickness_nm``
    at the point ``start`` (world units, (3,)), ``stop_nm`` (nm, ≥ 0) at ``stop`` (world
    units, (3,), not ``start``), linear in the projection of a point on the segment
    between them and clamped beyond its ends (:func:`film_thickness_at`)."""

    stop_nm: float
    start: NDArray[np.float64]
    stop: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ThinFilm:
    """A thin coherent film: ``thickness_nm`` (nm, ≥ 0) of refractive index ``ior`` (real
    part taken per band), on the surface of a conductor or dielectric, or alone in air
    (:mod:`spectral.optics.thin_film`). With a ``gradient`` the thickness varies over the
    surface: ``thickness_nm`` is then the thickness at the gradient's start point."""

    thickness_nm: float
    ior: RefractiveIndex
    gradient: FilmGradient | None = None

    def thickness_row(self) -> tuple[float, float, NDArray[np.float64], NDArray[np.float64]]:
        """The film's thickness as :func:`film_thickness_at` takes it: the thickness at the
        origin (nm), its change along the segment (nm), the origin (3,) (world units) and
        the axis (3,) (per world unit: the segment over its squared length, so that a
        point's dot product with it is its fraction of the way). A constant film's change
        and axis are zero: its thickness is ``thickness_nm`` exactly, everywhere."""
        g = self.gradient
        if g is None:
            return self.thickness_nm, 0.0, np.zeros(3), np.zeros(3)
        span = g.stop - g.start
        return self.thickness_nm, g.stop_nm - self.thickness_nm, g.start, span / (span @ span)

    def thickness_at(self, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """The film's thickness (nm) at world points ``position`` (..., 3)."""
        return film_thickness_at(*self.thickness_row(), position)


def film_thickness_at(
    thickness: NDArray[np.float64] | float,
    change: NDArray[np.float64] | float,
    origin: NDArray[np.float64],
    axis: NDArray[np.float64],
    position: NDArray[np.float64],
) -> NDArray[np.float64]:
    """
    A thin film's thickness (nm) at world points: ``thickness`` + ``change`` · s, s the
    point's fraction of the way along the gradient's segment, (p − origin)·axis clamped to
    [0, 1] (:meth:`ThinFilm.thickness_row`). Broadcasts over leading axes: per row (R,)
    and (R, 3), or one film's numbers.

    The one numpy form of the lookup; the compiled twin, per hit, is
    :func:`spectral.scene.materials_kernel.film_thickness_at` (the same operations in the
    same order, held to this by tests/test_twins.py). A zero change (a constant film, NaN
    for none) returns ``thickness`` exactly.

    Parameters
    ----------
    thickness : float or numpy.ndarray
        nm at the origin (NaN: no film), shape (...).
    change : float or numpy.ndarray
        nm from the origin to the segment's other end, shape (...).
    origin, axis : numpy.ndarray
        (..., 3): the segment's start (world units) and the segment over its squared
        length (per world unit).
    position : numpy.ndarray
        (..., 3) world units.

    Returns
    -------
    numpy.ndarray
        nm, shape (...).

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    >>> film_thickness_at(150.0, 750.0, np.array([0.0, 2.0, 0.0]),
    ...                   np.array([0.0, -0.5, 0.0]), p).tolist()
    [150.0, 525.0, 900.0]
    """
    d = position - origin
    # written out (not einsum) so that the compiled twin's scalar sum rounds the same
    s = d[..., 0] * axis[..., 0] + d[..., 1] * axis[..., 1] + d[..., 2] * axis[..., 2]
    return thickness + change * np.minimum(np.maximum(s, 0.0), 1.0)


"""Kinds with no local Phong term: only the rays they reflect or refract carry light."""


@dataclass(frozen=True)
class Checker:
    """A checker texture: cells of side ``scale`` (world units) in the surface's own
    (u, v) coordinates; the odd cells take the material at index ``twin`` (same
    coefficients, the second diffuse colour)."""

    twin: int
    scale: float


@dataclass(frozen=True, eq=False)
class Material:
    """
    A material: Phong coefficients and the specular kinds (see the module notes).

    Phong coefficients as reflectance spectra (unitless, in [0, 1]); the ``*_rgb`` fields
    hold the RGB the user gave (linear, the scene's ``[settings] space``), else None
    (derived). A coefficient given as RGB has no spectrum (None) until
    :func:`spectral.rgbmodel.prepare` makes it; ``where`` names the ``[[materials]]`` entry
    for errors found then; ``ambient_default``: ka was not given (classic: ka = kd;
    physical: the albedo kd + ks).

    Specular terms (see the module notes): ``mirror`` is kr (unitless, in [0, 1]) of a
    mirror or of a Phong material's reflective term; ``ior`` the refractive index of a
    conductor or dielectric; ``ior_rgb`` the RGB model's one index of a dielectric (None:
    n at the d line); ``transmittance`` a dielectric's internal transmittance through one
    scene unit of its body (unitless, in (0, 1]; None: clear).

    Parameters
    ----------
    name : str
        The material's name in the scene.
    diffuse, specular, ambient : Spectrum or None
        kd, ks and ka, reflectances of shape (Nλ,); None while a given RGB waits.
    exponent : float, optional
        The Phong exponent; default 20.
    metal : bool, optional
        Whether the specular colour is the diffuse one (``specular = "metal"``); default
        False.
    diffuse_rgb, specular_rgb, ambient_rgb : numpy.ndarray, optional
        The RGB (3,) the user gave for kd, ks, ka; None: derived from the spectra.
    kind : {"phong", "mirror", "conductor", "dielectric"}, optional
        Default ``"phong"``.
    mirror : Spectrum, optional
        kr, shape (Nλ,); ``mirror_rgb`` its given RGB.
    mirror_rgb : numpy.ndarray, optional
        The RGB (3,) the user gave for kr.
    ior : RefractiveIndex, optional
        n (+ ik) per wavelength of a conductor or dielectric.
    ior_rgb : float, optional
        The RGB model's one index of a dielectric; None: n at the d line.
    transmittance : Spectrum, optional
        A dielectric's internal transmittance per scene unit, shape (Nλ,); None: clear.
    checker : Checker, optional
        A checker texture of the diffuse colour (its twin material's index and cell size).
    transmittance_rgb : numpy.ndarray, optional
        The RGB (3,) the user gave for the transmittance.
    where : str, optional
        The ``[[materials]]`` entry, for messages.
    ambient_default : bool, optional
        Whether ka was left out (classic: ka = kd; physical: the albedo kd + ks).
    emission : Spectrum, optional
        An area light's radiance, W·sr⁻¹·m⁻²·nm⁻¹ (path integrator).
    two_sided : bool, optional
        Whether an emitter emits on both sides; default False.
    emission_power : float, optional
        The emitters' total power in W while the loader converts it to ``emission``.
    fluorescence : Reradiation, optional
        A fluorescent Phong material's reradiation matrix D[out, in], (Nλ, Nλ),
        dimensionless, energy form (the reflected + reradiated spectral quantity is D @ E
        for an incident E, no Δλ); its diagonal is ``diffuse``. None: not fluorescent.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    >>> skin = scene.materials[scene.material_index("dark skin")]
    >>> skin.kind, skin.exponent, skin.diffuse.name, skin.specular.name
    ('phong', 40.0, 'colorchecker:dark skin', 'constant:0.15')
    >>> skin.ambient_default, skin.local, skin.specular_ray  # ka = kd; no mirror term
    (True, True, False)
    >>> gold = sp.load_scene(sp.example_scene_path("metals")).materials[0]
    >>> gold.name, gold.kind, gold.ior.name, gold.local
    ('gold', 'conductor', 'Au', False)
    """

    name: str
    diffuse: Spectrum | None
    specular: Spectrum | None
    ambient: Spectrum | None
    exponent: float = 20.0
    metal: bool = False
    diffuse_rgb: NDArray[np.float64] | None = None
    specular_rgb: NDArray[np.float64] | None = None
    ambient_rgb: NDArray[np.float64] | None = None
    kind: str = "phong"
    mirror: Spectrum | None = None
    mirror_rgb: NDArray[np.float64] | None = None
    ior: RefractiveIndex | None = None
    ior_rgb: float | None = None
    transmittance: Spectrum | None = None
    checker: Checker | None = None
    transmittance_rgb: NDArray[np.float64] | None = None
    where: str = ""
    ambient_default: bool = False
    emission: Spectrum | None = None
    """An area light's radiance (W·sr⁻¹·m⁻²·nm⁻¹) leaving every object of this material
    (the path integrator's emitters), on the side its normal faces unless ``two_sided``."""
    two_sided: bool = False
    emission_power: float | None = None
    """The emitters' total power (W) when given as ``power``: the loader turns it into the
    radiance of ``emission`` once the objects' area is known, then sets this to None."""
    fluorescence: Reradiation | None = None
    """A fluorescent material's reradiation matrix D[out, in] (Nλ, Nλ), dimensionless,
    energy form: S = D @ E, no Δλ (:mod:`spectral.spectra.bispectral`); its diagonal is
    ``diffuse``. None: not fluorescent."""
    film: ThinFilm | None = None
    """A thin-film coating (conductor, dielectric) or the film itself (``thin_film``);
    None: no film."""
    roughness: float = 0.0
    """A conductor's or a dielectric's GGX roughness α (unitless, 0 ≤ α ≤ 1; the
    microfacet distribution's width, :mod:`spectral.renderer.microfacet`): 0 is the ideal
    (smooth) surface, and α below :data:`spectral.renderer.microfacet.MIN_ROUGHNESS` is
    rendered as one."""

    @property
    def pending(self) -> bool:
        """Whether a coefficient given as RGB still waits for its spectrum."""
        return (
            self.diffuse is None
            or self.specular is None
            or self.ambient is None
            or (self.mirror is None and self.mirror_rgb is not None)
            or (self.transmittance is None and self.transmittance_rgb is not None)
        )

    @property
    def local(self) -> bool:
        """Whether a hit on this material has a local Phong term."""
        return self.kind not in SPECULAR_KINDS

    @property
    def specular_ray(self) -> bool:
        """Whether a hit on this material sends on a reflected (or refracted) ray."""
        return self.kind in SPECULAR_KINDS or self.mirror is not None or self.mirror_rgb is not None


def textured_materials(
    materials: tuple[Material, ...],
    objects,
    object_index: NDArray[np.intp],
    position: NDArray[np.float64],
) -> NDArray[np.intp]:
    """Material index of every hit (``object_index`` (n,) into ``objects``, hit
    ``position`` (n, 3) in world units): the object's material, or its checker twin on the
    odd cells of a checker texture. (Compiled, per hit:
    :mod:`spectral.scene.materials_kernel`, held to this by tests/test_twins.py.)"""
    material = np.array([obj.material for obj in objects], dtype=np.intp)[object_index]
    for m, mat in enumerate(materials):
        if mat.checker is None:
            continue
        rows = np.flatnonzero(material == m)
        for k in np.unique(object_index[rows]):
            mine = rows[object_index[rows] == k]
            u, v = objects[k].surface_uv(position[mine])
            cell = np.floor(u / mat.checker.scale) + np.floor(v / mat.checker.scale)
            material[mine[cell % 2 == 1]] = mat.checker.twin
    return material


def finish_material(material: Material, settings: Settings) -> Material:
    """The flavour's rules on a Phong material whose spectra are all known: in the physical
    flavour a metal reflects only at its surface (no diffuse term), the default ambient is
    the albedo kd + ks (the RGB model's albedo colour is made by :mod:`spectral.rgbmodel`)
    and kd + ks (+ kr) must not exceed 1 (energy conservation)."""
    if settings.shading != "physical" or material.kind != "phong":
        return material
    grid = settings.grid
    diffuse, diffuse_rgb = material.diffuse, material.diffuse_rgb
    ambient, ambient_rgb = material.ambient, material.ambient_rgb
    if material.metal:
        # A metal reflects only at its surface: no diffuse (body) term.
        diffuse = Spectrum(grid, np.zeros(grid.count), Quantity.REFLECTANCE, "constant:0")
        diffuse_rgb = None if diffuse_rgb is None else np.zeros(3)
    if material.ambient_default:
        # Under uniform ambient radiance a surface reflects its albedo kd + ks (the
        # normalised lobe integrates to ks): a plastic kd + ks, a metal its reflectance.
        ambient, ambient_rgb = diffuse + material.specular, None
    # A fluorescent surface returns its matrix's energy yield per excitation band.
    fluorescence = material.fluorescence
    body = diffuse.values if fluorescence is None else fluorescence.energy_yield()
    total = body + material.specular.values
    mirror = material.mirror
    if mirror is not None:
        total = total + mirror.values
    if np.any(total > 1 + 1e-9):
        i = int(np.argmax(total))
        terms = "diffuse" if fluorescence is None else "fluorescence (its energy yield)"
        terms += " + specular" + (" + mirror" if mirror is not None else "")
        raise SpectralError(
            f"{material.where}: {terms} = {total[i]:.3g} at "
            f"{grid.wavelengths[i]:g} nm; the physical flavour needs it <= 1 "
            "(energy conservation)"
        )
    return replace(
        material, diffuse=diffuse, diffuse_rgb=diffuse_rgb, ambient=ambient, ambient_rgb=ambient_rgb
    )


FILM_INTEGRATORS = ("direct", "whitted", "path")
"""The integrators that take thin films (direct: a film's surface shows black, as every
specular kind's; whitted and path: exact per band)."""


def refuse_films(materials, objects, integrator: str) -> None:
    """Refuse a thin film on a material an object shows when ``integrator`` does not take
    films (an integrator registered without them): an error naming the material."""
    if integrator in FILM_INTEGRATORS:
        return
    for m in sorted({obj.material for obj in objects}):
        if materials[m].film is not None:
            raise SpectralError(
                f"{materials[m].where}: key 'film': thin films are not yet supported by the "
                f'{integrator} integrator; render them with integrator = "whitted"'
            )

"""Shadow rays through free-standing thin films: the numpy reference.

A ``thin_film`` object (a soap bubble's wall) reflects R(λ, θ) and passes 1 − R straight
on, so a shadow ray towards a light is not stopped by it: each crossing multiplies the
light by its transmittance 1 − R per channel, at the channel's wavelength, the cosine of
the ray to the film's normal there and the film's thickness at that point
(:func:`spectral.renderer.tables.film_thickness`); any other object stops it (a sphere of
film is crossed twice: the product of both). :func:`shadow_transmittance` is the one
function that walks a shadow ray so; its compiled twin is
:func:`spectral.renderer.path_kernel.shadow_transmittance` (tests/test_twins.py holds them
together). A scene without film objects (:func:`has_films`) keeps the plain any-hit test
(:func:`spectral.renderer.raycast.visibility`, ``occluded``): the integrators ask this
module only where a film may be in the way.

:func:`light_transmittance` makes the point, spot and directional lights' shadow rays as
:func:`~spectral.renderer.raycast.visibility` does; :func:`film_products` the Phong
products of a light's filtered light (a fluorescent surface's matrix acts on the light
after the film: D @ (T ⊙ E)).

Lengths are world units; transmittances are unitless, per channel.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..optics.thin_film import thin_film_reflectance
from ..rays import ray_engine
from ..scene.loader import Scene
from ..scene.materials import textured_materials
from ..spectra.bispectral import reradiated
from .raycast import OFFSET, occluded, shadow_rays
from .tables import ChannelTables, direct_lights, film_thickness

UNLIMITED = 1 << 30
"""A crossing budget that no shadow ray reaches (whitted's: its shadow rays are not paths)."""


def has_films(scene: Scene) -> bool:
    """Whether some object of ``scene`` is a free-standing thin film (material kind
    ``thin_film``): only then may a shadow ray pass through an object."""
    return any(scene.materials[obj.material].kind == "thin_film" for obj in scene.objects)


def shadow_transmittance(
    scene: Scene,
    tables: ChannelTables,
    origins: NDArray[np.float64],
    directions: NDArray[np.float64],
    t_max: NDArray[np.float64],
    eps: float,
    crossings: int = UNLIMITED,
) -> NDArray[np.float64]:
    """The transmittance (R, C) per channel of the shadow rays o + t·d, 0 < t < ``t_max``
    (``origins``, unit ``directions`` (R, 3), ``t_max`` (R,), world units): 1 where nothing
    is in the way, the product of 1 − R(λ_c, |cos θ|, thickness) over the thin films
    crossed, and 0 where any other object is met or more than ``crossings`` films are.

    After a crossing at t the ray goes on from t + OFFSET·eps (``eps`` the scene's
    epsilon): past the film, which it cannot meet again there. Rays that the any-hit test
    finds unblocked cost that test alone. (Compiled:
    :func:`spectral.renderer.path_kernel.shadow_transmittance`.)"""
    out = np.ones((len(origins), tables.wavelength.shape[0]))
    if not len(origins):
        return out
    live = np.flatnonzero(occluded(scene, origins, directions, t_max))
    t_lo = np.zeros(live.size)
    engine = ray_engine(scene)
    kind = np.array([m.kind for m in scene.materials])
    passed = 0
    while live.size:  # one film (or the blocker) per live ray and round
        o, d = origins[live], directions[live]
        obj, t, prim = engine.intersect(o, d, t_lo, t_max[live])
        hit = obj >= 0
        live, t_lo, o, d, obj, t, prim = (a[hit] for a in (live, t_lo, o, d, obj, t, prim))
        position = o + t[:, None] * d
        material = textured_materials(scene.materials, scene.objects, obj, position)
        film = kind[material] == "thin_film"
        if passed == crossings:  # the budget is spent: a further film stops the ray too
            film[:] = False
        out[live[~film]] = 0.0
        live, t_lo, o, d, obj, t, prim, position, material = (
            a[film] for a in (live, t_lo, o, d, obj, t, prim, position, material)
        )
        normal = np.zeros((live.size, 3))
        for k in np.unique(obj):  # only the films this round met
            rows = np.flatnonzero(obj == k)
            normal[rows] = scene.objects[k].normals(o[rows], d[rows], t[rows], prim[rows])
        cos_i = np.abs(np.einsum("ij,ij->i", d, normal))
        r = thin_film_reflectance(
            cos_i[:, None], tables.wavelength, film_thickness(tables, material, position)[:, None],
            tables.film_n[material], 1.0, 0.0, 1.0,
        )  # fmt: skip
        out[live] *= 1.0 - r
        t_lo = t + OFFSET * eps
        passed += 1
    return out


def light_transmittance(
    scene: Scene,
    tables: ChannelTables,
    position: NDArray[np.float64],
    normal: NDArray[np.float64],
    eps: float,
    crossings: int = UNLIMITED,
) -> tuple[NDArray[np.bool_], list[tuple[NDArray[np.intp], NDArray[np.float64]]]]:
    """The point, spot and directional lights' shadow rays from ``position`` (n, 3) lifted
    along ``normal`` (n, 3), as :func:`spectral.renderer.raycast.visibility` casts them
    (towards the lights the normal faces), through thin films
    (:func:`shadow_transmittance`): (visible (L, n): False where a light is blocked;
    per light, the rows whose light passed a film and its transmittance there (rows, C))."""
    visible = np.ones((len(direct_lights(scene)), len(position)), dtype=bool)
    filtered = []
    for i, (rows, start, d, t_max) in enumerate(shadow_rays(scene, position, normal, eps)):
        through = shadow_transmittance(scene, tables, start, d, t_max, eps, crossings)
        dark = ~(through > 0).any(axis=1)
        visible[i, rows[dark]] = False
        some = np.flatnonzero(~dark & (through < 1).any(axis=1))  # a film was crossed
        filtered.append((rows[some], through[some]))
    return visible, filtered


def film_products(
    tables: ChannelTables, material: NDArray[np.intp], i: int, through: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The Phong products (diffuse, specular), (R, C) each, of direct light i at surfaces
    of ``material`` (R,) where its light arrives through films with the transmittance
    ``through`` (R, C): the tables' kd·E_i and ks·E_i times the transmittance, and at a
    fluorescent surface D @ (T ⊙ E_i) (the film filters the light before the surface
    reradiates it)."""
    diffuse = tables.phong.diffuse[material, i] * through
    specular = tables.phong.specular[material, i] * through
    matrix = tables.fluorescent[material]
    for f in np.unique(matrix[matrix >= 0]):
        mine = np.flatnonzero(matrix == f)
        diffuse[mine] = reradiated(tables.light[i] * through[mine], tables.reradiation[f])
    return diffuse, specular

"""Checker textures and film thicknesses, compiled (numba): the one scalar form of the
lookup of :func:`spectral.scene.materials.textured_materials` and of
:func:`spectral.scene.materials.film_thickness_at` per hit, for the path kernel
(:mod:`spectral.renderer.path_kernel` imports these; the direct integrator's compiled
tiles look textures up in numpy before their kernel).

- :func:`surface_uv`: a plane's or rectangle's surface coordinates (u, v) of a world point
  (:meth:`spectral.scene.shapes.Plane.surface_uv`), from the ray engine's shape row and
  the path kernel's ``uv_axes``, ``uv_point`` (:mod:`spectral.renderer.path_compiled`);
- :func:`checker_odd`: whether (u, v) lies on an odd cell, ⌊u/s⌋ + ⌊v/s⌋ odd (those take
  the checker's twin material);
- :func:`film_thickness_at`: a thin film's thickness (nm) at a world point, linear along
  its gradient's segment and clamped beyond it.

Each is its numpy twin's formula on scalars, in the kernel's arithmetic order
(tests/test_twins.py holds each to its twin). Kept apart from :mod:`.materials` so that
importing the numpy reference imports no numba.
"""

from __future__ import annotations

import math

from ..backend import DEVICE, njit
from .shapes_kernel import point_to_object


@njit(forceinline=True, **DEVICE)
def surface_uv(s, axes, origin, px, py, pz):
    """(u, v), object units, of the world point p on a plane or rectangle of shape row ``s``
    (world → object in s[1:13], s[0] = 1: the identity), spanned by ``axes`` (2, 3) from
    ``origin`` (3,) in its own frame (spectral.scene.shapes.Plane.surface_uv)."""
    if s[0] != 1.0:
        px, py, pz = point_to_object(s, px, py, pz)
    ox, oy, oz = px - origin[0], py - origin[1], pz - origin[2]
    u = ox * axes[0, 0] + oy * axes[0, 1] + oz * axes[0, 2]
    v = ox * axes[1, 0] + oy * axes[1, 1] + oz * axes[1, 2]
    return u, v


@njit(forceinline=True, **DEVICE)
def checker_odd(u, v, scale):
    """Whether (u, v) lies on an odd cell of a checker of side ``scale``: ⌊u/scale⌋ +
    ⌊v/scale⌋ odd (spectral.scene.materials.textured_materials, ``cell % 2 == 1``)."""
    cell = math.floor(u / scale) + math.floor(v / scale)
    return cell - 2.0 * math.floor(cell * 0.5) == 1.0


@njit(forceinline=True, **DEVICE)
def film_thickness_at(thickness, change, origin, axis, px, py, pz):
    """A thin film's thickness (nm) at the world point p: ``thickness`` (nm at the
    gradient's ``origin`` (3,), world units; NaN: no film) + ``change`` (nm) · s, s =
    (p − origin)·``axis`` (3,) (per world unit) clamped to [0, 1]
    (spectral.scene.materials.film_thickness_at)."""
    if change == 0.0:  # a constant film (or none): its thickness, without the projection
        return thickness
    s = (px - origin[0]) * axis[0] + (py - origin[1]) * axis[1] + (pz - origin[2]) * axis[2]
    return thickness + change * min(max(s, 0.0), 1.0)

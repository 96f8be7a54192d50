"""The compiled scalar forms of the shapes' geometry the kernels share, beside the numpy
reference in :mod:`spectral.scene.shapes`: the shape codes of a kernel shape row, the
world→object map of a row (its affine rows ``s[1:13]``), unit vectors, and the analytic
shapes' normals (``SceneObject.normals``). The ray engine (:mod:`spectral.rays.kernels`),
the direct tile kernel, the path kernel and the light and texture kernels import them from
here. Importing :mod:`spectral.scene.shapes` does not import this module (nor numba).

A kernel shape row (``SHAPE_WIDTH`` floats, :meth:`spectral.rays.engine.RayEngine`):
``s[0]`` 1 for an identity transform, ``s[1:13]`` the world→object rows, ``s[13:]`` the
shape's own parameters (a sphere's centre and radius, a box's corners, a plane's or
rectangle's world normal at ``s[16:19]``).
"""

from __future__ import annotations

import math

import numpy as np

from ..backend import DEVICE, njit

SPHERE, PLANE, RECTANGLE, BOX, MESH = 0, 1, 2, 3, 4
"""The shape codes of the kernels' ``kinds`` table."""


@njit(forceinline=True, **DEVICE)
def unit_vector(x, y, z):
    """v / max(|v|, 1e-300), as spectral.scene.shapes.normalise (unitless)."""
    length = max(math.sqrt(x * x + y * y + z * z), 1e-300)
    return x / length, y / length, z / length


@njit(forceinline=True, **DEVICE)
def point_to_object(s, x, y, z):
    """The world point (x, y, z) in the object frame of kernel shape row ``s`` (its
    world→object rows s[1:13]): the one copy of the affine map the kernels share."""
    return (
        x * s[1] + y * s[2] + z * s[3] + s[4],
        x * s[5] + y * s[6] + z * s[7] + s[8],
        x * s[9] + y * s[10] + z * s[11] + s[12],
    )


@njit(forceinline=True, **DEVICE)
def vector_to_object(s, x, y, z):
    """The world direction (x, y, z) in the object frame of shape row ``s`` (the linear
    part of :func:`point_to_object`; not normalised)."""
    return (
        x * s[1] + y * s[2] + z * s[3],
        x * s[5] + y * s[6] + z * s[7],
        x * s[9] + y * s[10] + z * s[11],
    )


@njit(forceinline=True, **DEVICE)
def analytic_normal(kind, s, ox, oy, oz, dx, dy, dz, t, px, py, pz):
    """Unit normal at the hit o + t·d = p of an analytic shape, as ``SceneObject.normals``:
    the ray taken to the object's frame through the world→object rows of its kernel row
    ``s``, the local normal back through (M⁻¹)ᵀ. The one compiled copy: the direct
    tile kernel and the path kernel both call it."""
    identity = s[0] == 1.0
    if kind == PLANE or kind == RECTANGLE:  # as Plane.normals: one normal
        nx, ny, nz = s[16], s[17], s[18]
    else:
        if not identity:
            lx, ly, lz = point_to_object(s, ox, oy, oz)
            ex, ey, ez = vector_to_object(s, dx, dy, dz)
            px, py, pz = lx + t * ex, ly + t * ey, lz + t * ez
        if kind == SPHERE:  # as Sphere.local_normals
            nx, ny, nz = (px - s[13]) / s[16], (py - s[14]) / s[16], (pz - s[15]) / s[16]
        else:  # as Box.local_normals: the axis where |q| is largest (the first)
            qx = (px - (s[13] + s[16]) / 2) / ((s[16] - s[13]) / 2)
            qy = (py - (s[14] + s[17]) / 2) / ((s[17] - s[14]) / 2)
            qz = (pz - (s[15] + s[18]) / 2) / ((s[18] - s[15]) / 2)
            nx, ny, nz = 0.0, 0.0, 0.0
            if abs(qx) >= abs(qy) and abs(qx) >= abs(qz):
                nx = np.sign(qx)
            elif abs(qy) >= abs(qz):
                ny = np.sign(qy)
            else:
                nz = np.sign(qz)
    if not identity:  # (M⁻¹)ᵀ n in row-vector form, normalised
        wx = nx * s[1] + ny * s[5] + nz * s[9]
        wy = nx * s[2] + ny * s[6] + nz * s[10]
        wz = nx * s[3] + ny * s[7] + nz * s[11]
        nx, ny, nz = unit_vector(wx, wy, wz)
    return nx, ny, nz

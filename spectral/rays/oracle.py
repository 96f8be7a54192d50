"""The numpy loop over objects: the reference the compiled engine is tested against, and
the engine of the numpy backend (``SPECTRAL_BACKEND=numpy``, or a small render while the
compiled kernels are not compiled yet).

Each object intersects the whole batch with its own numpy test
(:meth:`spectral.scene.shapes.SceneObject.intersect`); meshes go through trimesh (Embree when
``embreex`` is installed) — or, with ``exact_meshes=True``, through a float64 numpy
Möller–Trumbore over every triangle, the oracle of the compiled triangle test (rays ×
triangles work: for small meshes only).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..scene.shapes import NO_HIT, Mesh, SceneObject
from .engine import ray_batch, triangle_table

BLOCK = 1 << 20  # rays × triangles evaluated at once by the exact mesh test


def triangles_t(
    tri: NDArray[np.float64], o: NDArray[np.float64], d: NDArray[np.float64], t_min
) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """Nearest hit beyond t_min of each ray among triangle rows (v0, e1, e2), Möller–Trumbore
    as the compiled kernel, edges included: (t, inf where none; row index, −1 where none).
    Ties go to the lower row."""
    n = len(o)
    best = np.full(n, NO_HIT)
    which = np.full(n, -1, dtype=np.intp)
    t_min = np.broadcast_to(np.asarray(t_min, dtype=np.float64), (n,))
    step = max(1, BLOCK // max(1, n))
    for s in range(0, len(tri), step):
        q = tri[s : s + step]
        v0, e1, e2 = q[None, :, 0:3], q[None, :, 3:6], q[None, :, 6:9]
        dd = d[:, None, :]
        p = np.cross(dd, e2)
        det = np.sum(e1 * p, axis=2)
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            tv = o[:, None, :] - v0
            u = np.sum(tv * p, axis=2) * inv
            qv = np.cross(tv, e1)
            v = np.sum(dd * qv, axis=2) * inv
            t = np.sum(e2 * qv, axis=2) * inv
            # u + v of ±inf (a ray in the triangle's plane) is nan: not a hit
            ok = (det != 0) & (u >= 0) & (u <= 1) & (v >= 0) & (u + v <= 1) & (t > t_min[:, None])
        t = np.where(ok, t, NO_HIT)
        j = np.argmin(t, axis=1)
        tj = t[np.arange(n), j]
        closer = tj < best
        best = np.where(closer, tj, best)
        which = np.where(closer, s + j, which)
    return best, which


class NumpyEngine:
    """The numpy loop over ``objects`` with the compiled engine's interface."""

    name = "numpy"

    def __init__(self, objects: Sequence[SceneObject], exact_meshes: bool = False) -> None:
        self.objects = tuple(objects)
        self.exact_meshes = exact_meshes
        self._triangles: dict[int, tuple[NDArray[np.float64], NDArray[np.intp]]] = {}

    def _object_t(self, k: int, o, d, t_min) -> tuple[NDArray[np.float64], NDArray | None]:
        obj = self.objects[k]
        if not isinstance(obj, Mesh):
            return obj.intersect(o, d, t_min)
        if not self.exact_meshes:
            return obj.intersect(o, d, t_min)
        if k not in self._triangles:
            tri, valid = triangle_table(obj)
            ids = np.flatnonzero(valid)
            self._triangles[k] = (tri[ids], ids)
        tri, ids = self._triangles[k]
        t, row = triangles_t(tri, o, d, t_min)
        return t, np.where(row >= 0, ids[row], -1)

    def intersect(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: ArrayLike = 0.0,
        t_max: ArrayLike = np.inf,
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.intp]]:
        """As :meth:`spectral.rays.engine.RayEngine.intersect`."""
        o, d, lo, hi = ray_batch(origins, directions, t_min, t_max)
        best_t = np.broadcast_to(hi, (len(o),)).copy()
        best = np.full(len(o), -1, dtype=np.intp)
        prim = np.full(len(o), -1, dtype=np.intp)
        for k in range(len(self.objects)):
            t, extra = self._object_t(k, o, d, lo)
            closer = t < best_t
            best_t = np.where(closer, t, best_t)
            best[closer] = k
            if extra is not None:
                prim[closer] = extra[closer]
            else:
                prim[closer] = -1
        best_t[best < 0] = NO_HIT
        return best, best_t, prim

    def occluded(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: ArrayLike = 0.0,
        t_max: ArrayLike = np.inf,
    ) -> NDArray[np.bool_]:
        """As :meth:`spectral.rays.engine.RayEngine.occluded`."""
        o, d, lo, hi = ray_batch(origins, directions, t_min, t_max)
        lo, hi = np.broadcast_to(lo, (len(o),)), np.broadcast_to(hi, (len(o),))
        blocked = np.zeros(len(o), dtype=bool)
        # The rays not yet blocked, compacted only when an object blocks some (gathering every
        # ray's origin and direction again for every object cost as much as the intersections).
        todo = np.arange(len(o))
        for k in range(len(self.objects)):
            if not len(todo):
                break
            t, _ = self._object_t(k, o, d, lo)
            hit = t < hi
            if hit.any():
                blocked[todo[hit]] = True
                keep = ~hit
                todo, o, d, lo, hi = todo[keep], o[keep], d[keep], lo[keep], hi[keep]
        return blocked

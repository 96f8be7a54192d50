"""The ray engine: one BVH over every shape of a scene, traversed by compiled kernels.

``RayEngine(objects)`` is built once per scene: analytic shapes (spheres, rectangles, boxes,
each through its object→world transform) are one primitive each, bounded by their
transformed local box's corners; every non-degenerate triangle of a mesh is one primitive;
planes are unbounded, so they stay outside the BVH in a short list tested against every
ray. ``intersect`` gives each ray's nearest hit, ``occluded`` whether any hit lies in the
ray's interval (shadow rays). Normals are not the engine's business: the objects compute
them (:meth:`spectral.scene.shapes.SceneObject.normals`, a mesh from the triangle index).

Where embreex is installed, mesh triangles go to Embree instead of the BVH (see
:class:`RayEngine`: float32 casting, float64 t), the analytic shapes stay in the BVH.

Which engine a scene's rays go through (this one, or the numpy loop over objects, its
reference) is :mod:`spectral.rays.selection`'s business.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..backend import kernel_pool, kernel_threads
from ..errors import SpectralError
from ..scene.shapes import Box, Mesh, Plane, Rectangle, SceneObject, Sphere

BOUND_PAD = 1e-7
"""Primitive boxes grow by this fraction of the scene's size (at least 1 world unit), so
rounding in the box test never rejects a ray the exact primitive test accepts."""
DEGENERATE_SINE = 1e-12
"""Triangles whose edges e1, e2 have |e1 × e2| ≤ this · |e1| |e2| (zero area) are dropped."""

MIN_CHUNK = 4096  # rays per task: below this, the hand-off costs more than it saves
EMBREE_MARGIN = 1e-6
"""Embree casts in float32: its interval is widened at both ends by this fraction of the
coordinates' size (about 16 float32 rounding steps), so no triangle the float64 test
accepts falls outside it; a triangle it finds at or below t_min sends the ray to the
exact BVH."""

PYTHON_BUILD_MAX = 256
"""Below this many primitives a BVH whose builders' machine code is not at hand is built
by their own source in Python (``build_bvh.py_func``, ``widen_bvh.py_func``: the same tree,
20 ms for the Cornell box's 36 primitives, 70 ms for 200; their one helper, ``_half_area``,
is compiled on its first call, in 0.04 CPU s) instead of compiling them (2 CPU s and about
30 MiB of a first render's peak memory)."""

EMBREE_MIN_TRIANGLES = 2048
"""By default meshes go to Embree only when they hold this many triangles in all: below it
the one BVH measured faster (Embree's call and the second pass cost more than they save;
the crossover measured here lay between 320 and 1280 triangles)."""


def bvh_builders() -> tuple:
    """The numba dispatchers that build the BVH (binary, then wide)."""
    from . import kernels as K

    return K.build_bvh, K.widen_bvh


def builders_needed(objects: Sequence[SceneObject]) -> tuple:
    """The BVH builders a compiled engine over ``objects`` runs as machine code: none below
    :data:`PYTHON_BUILD_MAX` primitives (every triangle and shape counted: the exact BVH a
    scene whose meshes Embree holds falls back on holds them all), else
    :func:`bvh_builders` — kernels a render of them needs at hand."""
    count = sum(len(o.mesh.faces) if isinstance(o, Mesh) else 1 for o in objects)
    return bvh_builders() if count >= PYTHON_BUILD_MAX else ()


def build_tree(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> tuple:
    """The wide BVH over primitive boxes ``lo``, ``hi`` (n, 3), world units: (node_box,
    node_first, node_count, order, wide_box, wide_child, wide_depth) as
    :func:`spectral.rays.kernels.build_bvh` and :func:`~spectral.rays.kernels.widen_bvh` give
    them: by their machine code, or below :data:`PYTHON_BUILD_MAX` primitives, where that is
    not at hand, by their source in Python. A first compile here (a large scene's) is
    announced as the kernels' are."""
    from ..backend import compile_notice, compiled_or_cached

    build, widen = builders = bvh_builders()
    lo, hi = np.ascontiguousarray(lo), np.ascontiguousarray(hi)
    compiling = compile_notice("the BVH builder", 2.0, builders, None)
    if len(lo) < PYTHON_BUILD_MAX and not compiled_or_cached(*builders):
        build, widen, compiling = build.py_func, widen.py_func, contextlib.nullcontext()
    with compiling:
        box, first, count, order = build(lo, hi)
        return box, first, count, order, *widen(box, first, count)


def compile_builders() -> None:
    """Compile the BVH's builders (or load them from the cache), as a large scene runs them."""
    build, widen = bvh_builders()
    box, first, count, _ = build(np.zeros((2, 3)), np.ones((2, 3)))
    widen(box, first, count)


def embree_available() -> bool:
    """Whether embreex (Embree's Python binding; x86-64 and arm64 only) is importable."""
    try:
        from embreex import mesh_construction, rtcore_scene  # noqa: F401
    except ImportError:
        return False
    return True


def run_chunks(kernel, n: int, arrays: tuple, tables: tuple, outputs: tuple) -> None:
    """``kernel(*arrays, *tables, *outputs)`` over the n rays, in contiguous chunks spread
    over :func:`spectral.backend.kernel_threads` threads. The kernels release the GIL
    (``nogil``), so the chunks run on every core; per-ray arrays are sliced, the scene's
    tables are shared."""
    count = min(kernel_threads(), max(1, n // MIN_CHUNK))
    if count == 1:
        kernel(*arrays, *tables, *outputs)
        return
    # A few chunks per thread, so a thread that drew cheap rays (sky) takes another.
    pieces = min(2 * count, max(1, n // MIN_CHUNK))
    bounds = np.linspace(0, n, pieces + 1).astype(np.int64)

    def one(i: int) -> None:
        s, e = bounds[i], bounds[i + 1]
        # per-ray arrays are sliced; a t_min or t_max of one value serves every chunk
        mine = (a[s:e] if len(a) == n else a for a in arrays)
        kernel(*mine, *tables, *(a[s:e] for a in outputs))

    for future in [kernel_pool().submit(one, i) for i in range(pieces)]:
        future.result()


class Engine(Protocol):
    """What the renderer asks of a ray engine (world units throughout)."""

    def intersect(
        self, origins: ArrayLike, directions: ArrayLike, t_min: ArrayLike, t_max: ArrayLike
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.intp]]: ...

    def occluded(
        self, origins: ArrayLike, directions: ArrayLike, t_min: ArrayLike, t_max: ArrayLike
    ) -> NDArray[np.bool_]: ...


def triangle_table(mesh: Mesh) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """A mesh's triangles as rows (v0, e1 = v1 − v0, e2 = v2 − v0), (T, 9), world units;
    and which of them have an area (degenerate ones can never be hit)."""
    corners = np.asarray(mesh.mesh.triangles, dtype=np.float64)
    v0 = corners[:, 0]
    e1 = corners[:, 1] - v0
    e2 = corners[:, 2] - v0
    cross = np.linalg.norm(np.cross(e1, e2), axis=1)
    valid = cross > DEGENERATE_SINE * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1)
    return np.ascontiguousarray(np.hstack([v0, e1, e2])), valid


def kernel_array(value: ArrayLike) -> NDArray[np.float64]:
    """``value`` as a C-contiguous, writeable float64 array (copied only when it is not).
    Writeable because numba types a read-only array apart: a read-only view (a
    ``np.broadcast_to`` of one ray, a cached table) would compile a kernel a second time,
    seconds on a fresh machine, for the same code."""
    a = np.ascontiguousarray(value, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def ray_batch(
    origins: ArrayLike, directions: ArrayLike, t_min: ArrayLike, t_max: ArrayLike
) -> tuple[NDArray[np.float64], ...]:
    """Origins and directions as C-contiguous float64 (n, 3), and t_min, t_max (numbers or
    per-ray arrays) as float64 of length n, or 1 for one value for all — the one layout the
    compiled kernels take (writeable: :func:`kernel_array`)."""
    o = kernel_array(origins)
    d = kernel_array(directions)
    if o.ndim != 2 or o.shape[1] != 3 or d.shape != o.shape:
        raise SpectralError(
            f"rays: expected origins and directions of shape (n, 3) alike, found "
            f"{o.shape} and {d.shape}"
        )
    n = len(o)

    def interval_end(value: ArrayLike, name: str) -> NDArray[np.float64]:
        t = kernel_array(value).reshape(-1)
        if len(t) not in (1, n):
            raise SpectralError(f"rays: {name} holds {len(t)} values for {n} rays")
        return t

    return o, d, interval_end(t_min, "t_min"), interval_end(t_max, "t_max")


def local_corners(obj: SceneObject) -> NDArray[np.float64]:
    """Corners of a box around an analytic shape in its own frame, (m, 3)."""
    if isinstance(obj, Sphere):
        lo, hi = obj.center - obj.radius, obj.center + obj.radius
    elif isinstance(obj, Box):
        lo, hi = obj.lo, obj.hi
    else:  # a rectangle: its four corners
        hu, hv = obj.half_size
        return np.array(
            [obj.point + a * hu * obj.u + b * hv * obj.v for a in (-1, 1) for b in (-1, 1)]
        )
    return np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )


class RayEngine:
    """The compiled engine over ``objects`` (a scene's, in order: object k of the results
    is ``objects[k]``).

    With ``embree`` (default: when embreex is installed and the meshes hold at least
    ``EMBREE_MIN_TRIANGLES`` triangles) mesh triangles are cast by Embree
    (float32, SIMD-wide BVH; it releases the GIL, so chunks run on every core) and the
    analytic shapes by the numba BVH; the nearer hit wins. Embree's triangle is then
    tested again in float64 (the BVH kernels' own Möller–Trumbore), so t is the numba
    BVH's to the last bit; the rare ray whose triangle the float64 test rejects (an edge,
    or a hit at t_min, within float32 rounding) is cast again through a BVH over
    everything (built on first need). Without ``embree`` one BVH holds every shape."""

    name = "numba"

    def __init__(self, objects: Sequence[SceneObject], embree: bool | None = None) -> None:
        from . import kernels as K

        self._k = K
        self.objects = tuple(objects)
        if embree is None:
            triangles = sum(len(o.mesh.faces) for o in self.objects if isinstance(o, Mesh))
            embree = triangles >= EMBREE_MIN_TRIANGLES and embree_available()
        self.embree = bool(embree)
        self._exact: RayEngine | None = None
        self._exact_lock = threading.Lock()
        embree_parts: list[tuple[int, NDArray[np.float64], NDArray[np.intp]]] = []
        n_obj = len(self.objects)
        self.kinds = np.zeros(n_obj, dtype=np.int32)
        self.shapes = np.zeros((n_obj, K.SHAPE_WIDTH))
        planes = []
        lo_parts, hi_parts, obj_parts, id_parts, tri_parts = [], [], [], [], []
        for k, obj in enumerate(self.objects):
            if isinstance(obj, Mesh):
                self.kinds[k] = K.MESH
                tri, valid = triangle_table(obj)
                ids = np.flatnonzero(valid)
                if self.embree:
                    if len(ids):
                        embree_parts.append((k, tri[ids], ids))
                    continue
                corners = np.asarray(obj.mesh.triangles, dtype=np.float64)[ids]
                lo_parts.append(corners.min(axis=1))
                hi_parts.append(corners.max(axis=1))
                obj_parts.append(np.full(len(ids), k, dtype=np.int32))
                id_parts.append(ids.astype(np.int32))
                tri_parts.append(tri[ids])
                continue
            self.kinds[k] = self._shape_row(obj, self.shapes[k])
            if isinstance(obj, Plane) and not isinstance(obj, Rectangle):
                planes.append(k)
                continue
            world = local_corners(obj) @ obj.matrix[:3, :3].T + obj.matrix[:3, 3]
            lo_parts.append(world.min(axis=0, keepdims=True))
            hi_parts.append(world.max(axis=0, keepdims=True))
            obj_parts.append(np.array([k], dtype=np.int32))
            id_parts.append(np.array([-1], dtype=np.int32))
            tri_parts.append(np.zeros((1, 9)))
        self.planes = np.array(planes, dtype=np.int32)
        lo = np.concatenate([np.zeros((0, 3)), *lo_parts])
        hi = np.concatenate([np.zeros((0, 3)), *hi_parts])
        if len(lo):
            pad = BOUND_PAD * max(1.0, float(np.max(np.abs(np.concatenate([lo, hi])))))
            lo, hi = lo - pad, hi + pad
        box, first, count, order, wide_box, wide_child, wide_depth = build_tree(lo, hi)
        self.node_box = np.ascontiguousarray(box)
        self.node_first = np.ascontiguousarray(first)
        self.node_count = np.ascontiguousarray(count)
        self.wide_box = np.ascontiguousarray(wide_box)
        self.wide_child = np.ascontiguousarray(wide_child)
        # a nearest-hit walk holds at most WIDTH − 1 waiting children per level, and WIDTH
        # of the last
        self.stack_size = (K.WIDTH - 1) * int(wide_depth) + 2
        self.prim_object = np.concatenate([np.zeros(0, np.int32), *obj_parts])[order]
        self.prim_id = np.concatenate([np.zeros(0, np.int32), *id_parts])[order]
        self.tri = np.ascontiguousarray(np.concatenate([np.zeros((0, 9)), *tri_parts])[order])
        self._scene = self._embree_scene(embree_parts) if embree_parts else None

    def _embree_scene(self, parts):
        """An Embree scene of every mesh's triangles as one geometry (Embree's triangle
        index is the row of the tables that take it back to object, triangle index and
        float64 corners)."""
        from embreex import mesh_construction, rtcore_scene

        self.row_object = np.concatenate([np.full(len(ids), k, np.int32) for k, _, ids in parts])
        self.row_tri = np.concatenate([ids for _, _, ids in parts]).astype(np.int64)
        self.row_corners = np.ascontiguousarray(np.concatenate([tri for _, tri, _ in parts]))
        v0 = self.row_corners[:, 0:3]
        corners = np.stack(
            [v0, v0 + self.row_corners[:, 3:6], v0 + self.row_corners[:, 6:9]], axis=1
        )
        scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(scene, corners.astype(np.float32))
        # the first call commits the scene: here, not in two pool threads at once
        one = np.array([[0.0, 0.0, 0.0]], dtype=np.float32)
        scene.run(one, one + 1.0)
        return scene

    def _exact_engine(self) -> RayEngine:
        """The BVH over every shape, for the rays Embree's float32 leaves unsure."""
        with self._exact_lock:
            if self._exact is None:
                self._exact = RayEngine(self.objects, embree=False)
            return self._exact

    def _cast(self, o, d, t_min, t_far):
        """Embree's nearest triangle of each ray in (t_min, t_far), the interval widened by
        EMBREE_MARGIN: its row in the triangle tables, −1 for none."""
        n = len(o)
        start, direction = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32)
        reach = np.empty(n, np.float32)
        self._k.embree_rays(o, d, t_min, t_far, EMBREE_MARGIN, start, direction, reach)
        return self._scene.run(start, direction, reach)  # triangle rows, −1 for none

    def _intersect_chunk(self, o, d, lo, hi, obj, t, prim) -> None:
        """One chunk of ``intersect``: the analytic shapes' BVH, then Embree's triangles."""
        K = self._k
        K.intersect_kernel(o, d, lo, hi, *self._tables(), obj, t, prim)
        n = len(o)
        row = self._cast(o, d, lo, np.minimum(hi, t))
        unsure = np.zeros(n, dtype=np.bool_)
        K.merge_triangle_hits(
            o, d, lo, hi, row, self.row_object, self.row_tri, self.row_corners,
            obj, t, prim, unsure,
        )  # fmt: skip
        rows = np.flatnonzero(unsure)
        if len(rows):
            r_obj, r_t, r_prim = (np.empty(len(rows), a.dtype) for a in (obj, t, prim))
            ends = (a[rows] if len(a) == n else a for a in (lo, hi))
            K.intersect_kernel(
                o[rows], d[rows], *ends, *self._exact_engine()._tables(), r_obj, r_t, r_prim
            )
            obj[rows], t[rows], prim[rows] = r_obj, r_t, r_prim

    def _occluded_chunk(self, o, d, lo, hi, out) -> None:
        """One chunk of ``occluded``: the analytic shapes' BVH, then Embree's triangles for
        the rays still open."""
        K = self._k
        K.occluded_kernel(o, d, lo, hi, *self._tables(), out)
        n = len(o)
        rows = np.flatnonzero(~out)
        if not len(rows):
            return
        m = len(rows)
        if m < n:  # the rays still open (all of them in a scene of meshes only)
            o, d = o[rows], d[rows]
            lo, hi = (a[rows] if len(a) == n else a for a in (lo, hi))
        row = self._cast(o, d, lo, np.broadcast_to(hi, m).copy())  # writeable: one signature
        blocked = np.zeros(m, dtype=np.bool_)
        unsure = np.zeros(m, dtype=np.bool_)
        K.triangle_blocks(o, d, lo, hi, row, self.row_corners, blocked, unsure)
        again = np.flatnonzero(unsure)
        if len(again):
            exact = np.empty(len(again), dtype=np.bool_)
            ends = (a[again] if len(a) == m else a for a in (lo, hi))
            K.occluded_kernel(o[again], d[again], *ends, *self._exact_engine()._tables(), exact)
            blocked[again] = exact
        out[rows] = blocked

    def _shape_row(self, obj: SceneObject, row: NDArray[np.float64]) -> int:
        """Fill an analytic object's kernel row (see spectral.rays.kernels); its kind."""
        K = self._k
        row[0] = 1.0 if obj.identity else 0.0
        row[1:13] = obj.inverse[:3, :4].ravel()
        if isinstance(obj, Sphere):
            row[13:16], row[16] = obj.center, obj.radius
            return K.SPHERE
        if isinstance(obj, Box):
            row[13:16], row[16:19] = obj.lo, obj.hi
            return K.BOX
        if isinstance(obj, Plane):
            row[13:16], row[16:19] = obj.point, obj.normal
            if isinstance(obj, Rectangle):
                row[19:22], row[22:25] = obj.u, obj.v
                row[25], row[26] = obj.half_size
                return K.RECTANGLE
            return K.PLANE
        raise SpectralError(f"{obj.label}: the ray engine has no test for {type(obj).__name__}")

    @property
    def primitives(self) -> int:
        """Primitives the engine tests: analytic shapes and triangles, in the BVH or Embree's
        scene (planes are outside both)."""
        return len(self.prim_object) + (len(self.row_tri) if self._scene else 0)

    def bvh_tables(self) -> tuple:
        """The tables of a BVH over every shape, for compiled callers that trace one ray at
        a time (:func:`spectral.rays.kernels.nearest_hit`, ``any_hit``): (wide_box,
        wide_child, node_first, node_count, prim_object, prim_id, tri, shapes, kinds,
        planes, stack_size). With Embree holding the meshes, those of the BVH over everything that
        the engine builds for the rays Embree leaves unsure (the same hits, bit for bit)."""
        return (self._exact_engine() if self._scene is not None else self)._tables()

    def _tables(self):
        return (
            self.wide_box,
            self.wide_child,
            self.node_first,
            self.node_count,
            self.prim_object,
            self.prim_id,
            self.tri,
            self.shapes,
            self.kinds,
            self.planes,
            self.stack_size,
        )

    def intersect(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: ArrayLike = 0.0,
        t_max: ArrayLike = np.inf,
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.intp]]:
        """Nearest hit of each ray o + t·d with t_min < t < t_max (t in units of |d|):
        (object index, −1 where none; t, inf where none; primitive index — a mesh's
        triangle, −1 otherwise)."""
        o, d, lo, hi = ray_batch(origins, directions, t_min, t_max)
        n = len(o)
        obj = np.empty(n, dtype=np.intp)
        t = np.empty(n)
        prim = np.empty(n, dtype=np.intp)
        if self._scene is None:
            kernel, tables = self._k.intersect_kernel, self._tables()
        else:
            kernel, tables = self._intersect_chunk, ()
        run_chunks(kernel, n, (o, d, lo, hi), tables, (obj, t, prim))
        return obj, t, prim

    def occluded(
        self,
        origins: ArrayLike,
        directions: ArrayLike,
        t_min: ArrayLike = 0.0,
        t_max: ArrayLike = np.inf,
    ) -> NDArray[np.bool_]:
        """True where the ray o + t·d meets any object with t_min < t < t_max."""
        o, d, lo, hi = ray_batch(origins, directions, t_min, t_max)
        out = np.empty(len(o), dtype=np.bool_)
        if self._scene is None:
            kernel, tables = self._k.occluded_kernel, self._tables()
        else:
            kernel, tables = self._occluded_chunk, ()
        run_chunks(kernel, len(o), (o, d, lo, hi), tables, (out,))
        return out

"""Compiled (numba) kernels of the ray engine: primitive tests, BVH traversal, BVH building.

Every kernel is ``cache=True``: the first process on a machine compiles them (seconds) and
writes the machine code to ``__pycache__`` beside this file (or numba's per-user cache
folder where that is not writable, ``NUMBA_CACHE_DIR`` overrides); later processes load it.
The kernels are serial and release the GIL (``nogil``): :func:`spectral.rays.engine.run_chunks`
runs chunks of a batch on a thread per core (``NUMBA_NUM_THREADS``; a tile loop's thread
keeps its own share, :func:`spectral.backend.kernel_threads`). That compiles in half
the time ``parallel=True`` (prange) took here, and needs no numba threading
layer (the default one aborts when two threads launch parallel kernels at once, GNU OpenMP
when a process forks after using it).

The primitive tests repeat, operation for operation, the numpy tests of
:mod:`spectral.scene.shapes` (the oracle), so both give the same t to rounding: no fast-math
(IEEE inf/nan semantics and no re-association), ``error_model="numpy"`` (x/0 is ±inf, as
in numpy, not an exception).

Data layout (built by :mod:`spectral.rays.engine`), lengths in world units:

- ``shapes[k]``: object k's row, ``SHAPE_WIDTH`` float64 — ``[0]`` 1.0 when its transform
  is the identity, ``[1:13]`` the world→object matrix's top 3×4 rows, ``[13:]`` the shape's
  parameters in its own frame (see ``shape_t``); ``kinds[k]`` its kind (``SPHERE``…).
- The binary BVH the builder makes: ``node_box[i] = (lo xyz, hi xyz)``; ``node_count[i] >
  0`` for a leaf holding primitive slots ``node_first[i] … + node_count[i] − 1``, else an
  interior node whose children are ``node_first[i]`` and ``node_first[i] + 1``.
- The wide BVH the traversals walk (:func:`widen_bvh`: the binary one with every
  ``WIDTH`` nearest-to-the-root descendants of a node as one node's children):
  ``wide_box[w, :, c]`` child c's box (lo xyz, hi xyz), ``wide_child[w, c]`` the wide
  node it is (≥ 0) or ``~leaf`` (< 0) for the binary leaf ``leaf`` whose primitives it
  holds; an unused child has the point box at +inf (lo = hi = +inf in x, y and z), which
  no ray enters before inf (a box of lo +inf, hi −inf would be, to the slab test, all
  of space).
  Wide node 0 is the root. A walk starts there, not at a box around everything: the
  root's four boxes cost one SIMD test, as one box would, so a ray that misses the scene
  is done after one test all the same.
- Primitive slots (BVH order): ``prim_object`` (the object index), ``prim_id`` (a mesh's
  triangle index; −1 for analytic shapes), and for triangles ``tri[slot] = (v0, e1, e2)``
  in world space (e1 = v1 − v0, e2 = v2 − v0).
- ``planes``: indices of unbounded objects (planes), tested against every ray.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from ..backend import DEVICE, JIT, njit
from ..scene.shapes_kernel import (  # noqa: F401  (the shape codes, re-exported for the engine)
    BOX,
    MESH,
    PLANE,
    RECTANGLE,
    SPHERE,
    analytic_normal,
    point_to_object,
    unit_vector,
    vector_to_object,
)

SHAPE_WIDTH = 32
# A node with at most LEAF_SIZE primitives is always a leaf. 2, not 4: on the Cornell box
# (walls of 2 large triangles) 4 forced a wall and the floor into one leaf, so a ray
# tested 9.0 triangles (shadow rays 8.2); with 2 the SAH parts them (3.2 and 1.3 tests,
# 1.4x faster traversal, the same hits).
LEAF_SIZE = 2
MAX_LEAF = 16  # ... and with up to this many, when the SAH says splitting does not pay
BINS = 16  # SAH bins per axis
# Children of a wide node. 4: a ray tests their boxes in one go (SIMD lanes), and on the
# Cornell box nearest-hit rays ran 1.3x and shadow rays 1.6x as fast as through the
# binary tree before the box tests shared lanes (the same hits).
WIDTH = 4
NO_HIT = np.inf
_I32 = ir.IntType(32)


# --- primitive tests: the t of the nearest hit beyond t_min (inf where none) ------------

# The per-ray functions here are inlined by LLVM (``forceinline``), not by numba (``inline=
# "always"``): numba types and lowers each once, as a function of its own, where its own
# inlining re-ran its front end on the callee at every call site (shape_t inlined 4 tests,
# and the traversals inlined shape_t twice each): 3.5 of the 7 CPU s of intersect_kernel's
# first compile, 25 of the path kernel's 55. LLVM inlines them all the same (no call is
# left in the traversal loops), so the machine code and the images are unchanged.


@njit(forceinline=True, **DEVICE)
def _sphere_t(s, ox, oy, oz, dx, dy, dz, t_min):
    # as objects.Sphere.local_t: centre s[13:16], radius s[16]
    ocx, ocy, ocz = ox - s[13], oy - s[14], oz - s[15]
    a = dx * dx + dy * dy + dz * dz
    half_b = ocx * dx + ocy * dy + ocz * dz
    c = ocx * ocx + ocy * ocy + ocz * ocz - s[16] * s[16]
    disc = half_b * half_b - a * c
    # selects, not branches (a ray in lanes, spectral.renderer.wave_kernel): a miss's root
    # is nan and fails the tests
    root = math.sqrt(disc)
    t = (-half_b - root) / a
    t = t if t > t_min else (-half_b + root) / a
    return t if (disc >= 0.0) & (t > t_min) else NO_HIT


@njit(forceinline=True, **DEVICE)
def _plane_t(s, ox, oy, oz, dx, dy, dz, t_min):
    # as objects.Plane._plane_t: point s[13:16], unit normal s[16:19]
    denom = dx * s[16] + dy * s[17] + dz * s[18]
    t = ((s[13] - ox) * s[16] + (s[14] - oy) * s[17] + (s[15] - oz) * s[18]) / denom
    return t if (abs(denom) > 1e-12) & (t > t_min) else NO_HIT


@njit(forceinline=True, **DEVICE)
def _rectangle_t(s, ox, oy, oz, dx, dy, dz, t_min):
    # as objects.Rectangle.local_t: the plane's, then u s[19:22], v s[22:25], half sizes
    # s[25], s[26]
    # selects, not branches (as _sphere_t): a miss of the plane is inf, and stays a miss
    t = _plane_t(s, ox, oy, oz, dx, dy, dz, t_min)
    px, py, pz = ox + t * dx - s[13], oy + t * dy - s[14], oz + t * dz - s[15]
    inside = (abs(px * s[19] + py * s[20] + pz * s[21]) <= s[25]) & (
        abs(px * s[22] + py * s[23] + pz * s[24]) <= s[26]
    )
    return t if inside else NO_HIT


@njit(forceinline=True, **DEVICE)
def _slab(lo, hi, o, d):
    # one axis of objects.Box.local_t: nan (0·inf, a ray in the slab's plane) is ±inf there
    inv = 1.0 / d
    t0 = (lo - o) * inv
    t1 = (hi - o) * inv
    if t0 != t0:
        t0 = -np.inf
    if t1 != t1:
        t1 = np.inf
    return min(t0, t1), max(t0, t1)


@njit(forceinline=True, **DEVICE)
def _box_t(s, ox, oy, oz, dx, dy, dz, t_min):
    # as objects.Box.local_t: lo s[13:16], hi s[16:19]
    n0, f0 = _slab(s[13], s[16], ox, dx)
    n1, f1 = _slab(s[14], s[17], oy, dy)
    n2, f2 = _slab(s[15], s[18], oz, dz)
    t_enter = max(max(n0, n1), n2)
    t_exit = min(min(f0, f1), f2)
    t = t_enter if t_enter > t_min else t_exit
    return t if (t_enter <= t_exit and t > t_min) else NO_HIT


@njit(forceinline=True, **DEVICE)
def shape_t(kind, s, ox, oy, oz, dx, dy, dz, t_min):
    """t of an analytic shape's nearest hit beyond t_min, the ray taken to its own frame
    through the stored world→object matrix (d is not normalised there, so t is the same
    parameter as in world space)."""
    if s[0] != 1.0:
        ox, oy, oz = point_to_object(s, ox, oy, oz)
        dx, dy, dz = vector_to_object(s, dx, dy, dz)
    if kind == SPHERE:
        return _sphere_t(s, ox, oy, oz, dx, dy, dz, t_min)
    if kind == BOX:
        return _box_t(s, ox, oy, oz, dx, dy, dz, t_min)
    if kind == RECTANGLE:
        return _rectangle_t(s, ox, oy, oz, dx, dy, dz, t_min)
    return _plane_t(s, ox, oy, oz, dx, dy, dz, t_min)


@njit(forceinline=True, **DEVICE)
def triangle_t(q, ox, oy, oz, dx, dy, dz, t_min):
    """Möller–Trumbore: t of the hit of a world-space triangle q = (v0, e1, e2) beyond
    t_min, edges included (inf where none or where the ray lies in its plane)."""
    e2x, e2y, e2z = q[6], q[7], q[8]
    px = dy * e2z - dz * e2y
    py = dz * e2x - dx * e2z
    pz = dx * e2y - dy * e2x
    e1x, e1y, e1z = q[3], q[4], q[5]
    det = e1x * px + e1y * py + e1z * pz
    inv_det = 1.0 / det  # inf at det 0: u, v are then nan or inf and fail their tests
    tx, ty, tz = ox - q[0], oy - q[1], oz - q[2]
    u = (tx * px + ty * py + tz * pz) * inv_det
    qx = ty * e1z - tz * e1y
    qy = tz * e1x - tx * e1z
    qz = tx * e1y - ty * e1x
    v = (dx * qx + dy * qy + dz * qz) * inv_det
    t = (e2x * qx + e2y * qy + e2z * qz) * inv_det
    # one test of all at the end: an early return per test is a branch the CPU guesses
    # wrong for half of an incoherent ray's triangles
    inside = (det != 0.0) & (u >= 0.0) & (u <= 1.0) & (v >= 0.0) & (u + v <= 1.0)
    return t if inside & (t > t_min) else NO_HIT


# --- traversal ---------------------------------------------------------------------------


def _splat(builder, value, lanes):
    """A vector of ``lanes`` copies of the scalar ``value`` (LLVM IR)."""
    vector = ir.VectorType(value.type, lanes)
    one = builder.insert_element(ir.Constant(vector, ir.Undefined), value, ir.Constant(_I32, 0))
    return builder.shuffle_vector(
        one, ir.Constant(vector, ir.Undefined), ir.Constant(ir.VectorType(_I32, lanes), [0] * lanes)
    )


@intrinsic
def _child_entries(typingctx, wide_box, node, ox, oy, oz, ix, iy, iz, t_near, t_far):
    """Entry t of the ray o + t·d (``ix`` … = 1/d) into each child's box of wide node
    ``node`` within [t_near, t_far], inf where it does not enter: a tuple of ``WIDTH``
    floats. The slab test, per axis: a0 = (lo − o)·i, a1 = (hi − o)·i, near = a1 if a1 <
    a0 else a0 and far the other, t_near = near if near > t_near, t_far = far if far <
    t_far; entered where t_near ≤ t_far. A nan bound (0·inf: the ray lies in a face's
    plane) fails every compare, so it leaves that bound open (conservative).

    Written as LLVM vectors of ``WIDTH`` doubles, one lane a child (AVX2 here): numba
    leaves LLVM's straight-line vectoriser off, and the same test written per child in
    Python stayed four scalar tests, 1.15-1.2x slower rays on the Cornell box."""
    floats = (ox, oy, oz, ix, iy, iz, t_near, t_far)
    if not (
        isinstance(wide_box, types.Array)
        and wide_box.ndim == 3
        and wide_box.layout == "C"
        and wide_box.dtype == types.float64
        and isinstance(node, types.Integer)
        and all(f == types.float64 for f in floats)
    ):
        return None  # numba's typing error names the call
    sig = types.UniTuple(types.float64, WIDTH)(
        wide_box, node, ox, oy, oz, ix, iy, iz, t_near, t_far
    )

    def codegen(context, builder, signature, args):
        boxes = context.make_array(signature.args[0])(context, builder, args[0])
        index = context.cast(builder, args[1], signature.args[1], types.intp)
        lanes = ir.VectorType(ir.DoubleType(), WIDTH)
        start = builder.mul(index, ir.Constant(index.type, 6 * WIDTH))
        rows = builder.bitcast(builder.gep(boxes.data, [start]), lanes.as_pointer())
        row = [builder.load(builder.gep(rows, [ir.Constant(_I32, r)]), align=8) for r in range(6)]
        o = [_splat(builder, args[2 + a], WIDTH) for a in range(3)]
        inv = [_splat(builder, args[5 + a], WIDTH) for a in range(3)]
        near_t = _splat(builder, args[8], WIDTH)
        far_t = _splat(builder, args[9], WIDTH)
        for a in range(3):
            a0 = builder.fmul(builder.fsub(row[a], o[a]), inv[a])
            a1 = builder.fmul(builder.fsub(row[3 + a], o[a]), inv[a])
            swap = builder.fcmp_ordered("<", a1, a0)
            near = builder.select(swap, a1, a0)
            far = builder.select(swap, a0, a1)
            near_t = builder.select(builder.fcmp_ordered(">", near, near_t), near, near_t)
            far_t = builder.select(builder.fcmp_ordered("<", far, far_t), far, far_t)
        entered = builder.fcmp_ordered("<=", near_t, far_t)
        entry = builder.select(
            entered, near_t, _splat(builder, ir.Constant(ir.DoubleType(), NO_HIT), WIDTH)
        )
        values = [builder.extract_element(entry, ir.Constant(_I32, c)) for c in range(WIDTH)]
        return context.make_tuple(builder, signature.return_type, values)

    return sig, codegen


@njit(forceinline=True, **DEVICE)
def _slot_t(slot, ox, oy, oz, dx, dy, dz, lo, prim_object, prim_id, tri, shapes, kinds):
    """t of the nearest hit beyond lo of the primitive in BVH slot ``slot`` (a triangle or
    an analytic shape), inf where none."""
    if prim_id[slot] >= 0:
        return triangle_t(tri[slot], ox, oy, oz, dx, dy, dz, lo)
    k = prim_object[slot]
    return shape_t(kinds[k], shapes[k], ox, oy, oz, dx, dy, dz, lo)


@njit(forceinline=True, **DEVICE)
def _leaf_hit(
    leaf, ox, oy, oz, dx, dy, dz, lo, best, best_object, best_prim, node_first, node_count,
    prim_object, prim_id, tri, shapes, kinds,
):  # fmt: skip
    """The nearest of (best, best_object, best_prim) and the hits of a leaf's primitives
    beyond lo; ties go to the lower object index, then the lower triangle."""
    first = node_first[leaf]
    for slot in range(first, first + node_count[leaf]):
        k = prim_object[slot]
        p = prim_id[slot]
        t = _slot_t(slot, ox, oy, oz, dx, dy, dz, lo, prim_object, prim_id, tri, shapes, kinds)
        if t < best or (
            t == best and t < NO_HIT and (k < best_object or (k == best_object and p < best_prim))
        ):
            best, best_object, best_prim = t, k, p
    return best, best_object, best_prim


@njit(forceinline=True, **DEVICE)
def nearest_hit(
    ox, oy, oz, dx, dy, dz, lo, hi, wide_box, wide_child, node_first, node_count, prim_object,
    prim_id, tri, shapes, kinds, planes, stack, stack_t,
):  # fmt: skip
    """Nearest hit of one ray o + t·d with lo < t < hi: (object index, −1 for none; t, inf
    for none; primitive id, a mesh's triangle or −1). Ties go to the lower object index,
    then the lower triangle, as in the numpy loop over objects, whatever the order the
    boxes are visited in. ``stack``, ``stack_t``: the caller's traversal stacks
    (``stack_size`` entries), so a compiled caller (the path kernel,
    :mod:`spectral.renderer.path_kernel`) traces one ray at a time without allocating."""
    best = hi
    best_object = -1
    best_prim = -1
    for j in range(planes.shape[0]):
        k = planes[j]
        t = shape_t(kinds[k], shapes[k], ox, oy, oz, dx, dy, dz, lo)
        if t < best:
            best, best_object = t, k
    if wide_box.shape[0] > 0:
        ix, iy, iz = 1.0 / dx, 1.0 / dy, 1.0 / dz
        stack[0], stack_t[0] = 0, lo
        top = 1
        while top > 0:
            top -= 1
            if stack_t[top] > best:  # a nearer hit was found since it was pushed
                continue
            # A leaf popped: its primitives. A node: the children whose boxes the ray
            # enters by the best hit (entry == best is kept: the tie rule settles it),
            # nodes and leaves alike, pushed so that the nearest is popped first.
            node = stack[top]
            if node < 0:
                best, best_object, best_prim = _leaf_hit(
                    ~node, ox, oy, oz, dx, dy, dz, lo, best, best_object, best_prim,
                    node_first, node_count, prim_object, prim_id, tri, shapes, kinds,
                )  # fmt: skip
                continue
            entries = _child_entries(wide_box, node, ox, oy, oz, ix, iy, iz, lo, best)
            base = top
            for c in range(WIDTH):
                entry = entries[c]
                if not entry < NO_HIT:
                    continue
                j = top
                while j > base and stack_t[j - 1] < entry:
                    stack[j], stack_t[j] = stack[j - 1], stack_t[j - 1]
                    j -= 1
                stack[j], stack_t[j] = wide_child[node, c], entry
                top += 1
    if best_object < 0:
        best = NO_HIT
    return best_object, best, best_prim


@njit(forceinline=True, **DEVICE)
def any_hit(
    ox, oy, oz, dx, dy, dz, lo, hi, wide_box, wide_child, node_first, node_count, prim_object,
    prim_id, tri, shapes, kinds, planes, stack,
):  # fmt: skip
    """Whether one ray o + t·d meets anything with lo < t < hi (a shadow ray): stops at the
    first hit found. ``stack``: the caller's traversal stack (see :func:`nearest_hit`)."""
    for j in range(planes.shape[0]):
        k = planes[j]
        if shape_t(kinds[k], shapes[k], ox, oy, oz, dx, dy, dz, lo) < hi:
            return True
    if wide_box.shape[0] == 0:
        return False
    ix, iy, iz = 1.0 / dx, 1.0 / dy, 1.0 / dz
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        node = stack[top]
        entries = _child_entries(wide_box, node, ox, oy, oz, ix, iy, iz, lo, hi)
        for c in range(WIDTH):
            if not entries[c] < NO_HIT:
                continue
            child = wide_child[node, c]
            if child >= 0:
                stack[top] = child
                top += 1
                continue
            first = node_first[~child]
            for slot in range(first, first + node_count[~child]):
                if _slot_t(slot, ox, oy, oz, dx, dy, dz, lo, prim_object, prim_id, tri,
                           shapes, kinds) < hi:  # fmt: skip
                    return True
    return False


# --- rays in lanes: every primitive tested against many rays at once ----------------------

# A small scene's rays go faster tested against every primitive, primitive by primitive in
# loops over the rays that LLVM vectorises (SIMD lanes), than each walked through the BVH:
# the walk's branches depend on the ray, and for incoherent rays (a path's bounces) the CPU
# guesses them wrong (spectral.renderer.wave_kernel; docs/benchmarks.md). The rays are rows
# 0-5 of an array R (origin xyz, direction xyz), by ray; outputs are arrays of their own (a
# row of R written while others are read keeps LLVM from vectorising).

LANE_PRIMS = 128
"""Primitives (triangles, analytic shapes, planes) at most of a scene whose rays a caller in
lanes tests against every one (:func:`lanes_nearest`, :func:`lanes_occluded`):
``scripts/exp_lanes.py`` (the Cornell box and small triangles in it, a path's bounce and
shadow rays from its surfaces) measured the lanes at 0.35x the walk's time per bounce ray
and 0.6x per shadow ray with the box's 31 primitives, 0.5x and 0.8x with 128, and the
shadow rays even at about 192."""


def lane_order(prim_object, prim_id, planes) -> np.ndarray:
    """The order :func:`lanes_nearest` tests a scene's primitives in, by object, then
    triangle, so that the first nearest hit found is the one :func:`nearest_hit`'s tie
    rule keeps: a BVH slot ``s`` for its primitive, ``~k`` for plane object ``k``."""
    planes = np.asarray(planes, dtype=np.int64)
    objects = np.concatenate([planes, np.asarray(prim_object, dtype=np.int64)])
    prims = np.concatenate([np.full(len(planes), -1), np.asarray(prim_id, dtype=np.int64)])
    entries = np.concatenate([~planes, np.arange(len(prim_object), dtype=np.int64)])
    return np.ascontiguousarray(entries[np.lexsort((prims, objects))])


@njit(**DEVICE)
def shape_lanes_t(count, kind, s, R, lo, out):
    """``out[j]`` = :func:`shape_t` of ray j of R (j < count): for an untransformed
    rectangle or sphere the test decided once, outside the loop over the rays (in the
    loop, branches that keep LLVM from vectorising it)."""
    # the lights' shapes (an area light is a rectangle, a sphere or a mesh) get loops of
    # their own; the rest, rarer in a small scene, the general test (each loop more is
    # machine code a first compile pays for in memory)
    if s[0] == 1.0 and kind == RECTANGLE:
        for j in range(count):
            out[j] = _rectangle_t(s, R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], lo)
    elif s[0] == 1.0 and kind == SPHERE:
        for j in range(count):
            out[j] = _sphere_t(s, R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], lo)
    else:
        for j in range(count):
            out[j] = shape_t(kind, s, R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], lo)


@njit(**DEVICE)
def lanes_nearest(
    count, R, lo, order, prim_object, prim_id, tri, shapes, kinds, out_t, out_k, out_p, scratch
):  # fmt: skip
    """:func:`nearest_hit` (with no upper bound) of rays 0 … count − 1 of R, every
    primitive tested in ``order`` (:func:`lane_order`): t to ``out_t`` (inf where none),
    the object and the primitive (a mesh's triangle, −1 otherwise) to ``out_k``,
    ``out_p``; the same hits and ties. ``scratch``: an array of ``count`` floats."""
    for j in range(count):
        out_t[j], out_k[j], out_p[j] = NO_HIT, -1, -1
    for i in range(order.shape[0]):
        e = order[i]
        if e < 0 or prim_id[e] < 0:  # a plane or an analytic shape: object k
            k = ~e if e < 0 else prim_object[e]
            shape_lanes_t(count, kinds[k], shapes[k], R, lo, scratch)
            for j in range(count):
                nearer = scratch[j] < out_t[j]
                out_t[j] = scratch[j] if nearer else out_t[j]
                out_k[j] = k if nearer else out_k[j]
                out_p[j] = -1 if nearer else out_p[j]
            continue
        k, p, q = prim_object[e], prim_id[e], tri[e]
        for j in range(count):
            t = triangle_t(q, R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], lo)
            nearer = t < out_t[j]
            out_t[j] = t if nearer else out_t[j]
            out_k[j] = k if nearer else out_k[j]
            out_p[j] = p if nearer else out_p[j]


@njit(**DEVICE)
def lanes_occluded(
    count, R, reach, lo, order, prim_object, prim_id, tri, shapes, kinds, lit, scratch
):  # fmt: skip
    """:func:`any_hit` of rays 0 … count − 1 of R with lo < t < ``R[reach, j]``, every
    primitive tested (no early exit: lanes): ``lit[j]`` set to 0 where ray j meets
    something (its other entries are left as they are)."""
    for i in range(order.shape[0]):
        e = order[i]
        if e < 0 or prim_id[e] < 0:
            k = ~e if e < 0 else prim_object[e]
            shape_lanes_t(count, kinds[k], shapes[k], R, lo, scratch)
            for j in range(count):
                lit[j] = 0.0 if scratch[j] < R[reach, j] else lit[j]
            continue
        q = tri[e]
        for j in range(count):
            t = triangle_t(q, R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], lo)
            lit[j] = 0.0 if t < R[reach, j] else lit[j]


# The batch kernels loop over rays with the traversal inlined by LLVM (a call per ray cost
# 20-27 % of the rays' time on the Cornell box), in loops that count no references; the
# wrappers allocate the stacks.


@njit(**DEVICE)
def _intersect_rays(
    o, d, t_min, t_max, wide_box, wide_child, node_first, node_count, prim_object, prim_id,
    tri, shapes, kinds, planes, stack, stack_t, out_object, out_t, out_prim,
):  # fmt: skip
    n = o.shape[0]
    lo_step = 1 if t_min.shape[0] == n else 0
    hi_step = 1 if t_max.shape[0] == n else 0
    for r in range(n):
        out_object[r], out_t[r], out_prim[r] = nearest_hit(
            o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], t_min[r * lo_step],
            t_max[r * hi_step], wide_box, wide_child, node_first, node_count, prim_object,
            prim_id, tri, shapes, kinds, planes, stack, stack_t,
        )  # fmt: skip


@njit(**DEVICE)
def _occluded_rays(
    o, d, t_min, t_max, wide_box, wide_child, node_first, node_count, prim_object, prim_id,
    tri, shapes, kinds, planes, stack, out,
):  # fmt: skip
    n = o.shape[0]
    lo_step = 1 if t_min.shape[0] == n else 0
    hi_step = 1 if t_max.shape[0] == n else 0
    for r in range(n):
        out[r] = any_hit(
            o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], t_min[r * lo_step],
            t_max[r * hi_step], wide_box, wide_child, node_first, node_count, prim_object,
            prim_id, tri, shapes, kinds, planes, stack,
        )  # fmt: skip


@njit(**JIT)
def intersect_kernel(
    o,
    d,
    t_min,
    t_max,
    wide_box,
    wide_child,
    node_first,
    node_count,
    prim_object,
    prim_id,
    tri,
    shapes,
    kinds,
    planes,
    stack_size,
    out_object,
    out_t,
    out_prim,
):
    """Nearest hit of every ray with t_min < t < t_max (per ray, or one value: length 1):
    object index (−1: none), t, and the primitive id (see :func:`nearest_hit`)."""
    stack = np.empty(stack_size, dtype=np.int32)
    stack_t = np.empty(stack_size)
    _intersect_rays(
        o, d, t_min, t_max, wide_box, wide_child, node_first, node_count, prim_object, prim_id,
        tri, shapes, kinds, planes, stack, stack_t, out_object, out_t, out_prim,
    )  # fmt: skip


@njit(**JIT)
def occluded_kernel(
    o,
    d,
    t_min,
    t_max,
    wide_box,
    wide_child,
    node_first,
    node_count,
    prim_object,
    prim_id,
    tri,
    shapes,
    kinds,
    planes,
    stack_size,
    out,
):
    """Any hit with t_min < t < t_max (shadow rays): stops at the first one found."""
    stack = np.empty(stack_size, dtype=np.int32)
    _occluded_rays(
        o, d, t_min, t_max, wide_box, wide_child, node_first, node_count, prim_object, prim_id,
        tri, shapes, kinds, planes, stack, out,
    )  # fmt: skip


# --- building ----------------------------------------------------------------------------


@njit(**JIT)
def _half_area(lx, ly, lz, hx, hy, hz):
    ex, ey, ez = hx - lx, hy - ly, hz - lz
    return ex * ey + ey * ez + ez * ex


@njit(**JIT)
def build_bvh(lo, hi):
    """A binned-SAH BVH over primitive boxes lo, hi (n, 3): (node_box, node_first,
    node_count, order) — ``order[slot]`` is the primitive in each slot."""
    n = lo.shape[0]
    cap = max(1, 2 * n - 1)
    node_box = np.empty((cap, 6))
    node_first = np.zeros(cap, dtype=np.int32)
    node_count = np.zeros(cap, dtype=np.int32)
    order = np.arange(n)
    centre = np.empty((n, 3))  # loops, not array expressions: a third less to compile
    for i in range(n):
        for a in range(3):
            centre[i, a] = (lo[i, a] + hi[i, a]) * 0.5
    work_node = np.empty(cap, dtype=np.int64)
    work_start = np.empty(cap, dtype=np.int64)
    work_end = np.empty(cap, dtype=np.int64)
    bin_count = np.empty(BINS, dtype=np.int64)
    bin_box = np.empty((BINS, 6))
    right_area = np.empty(BINS)
    right_count = np.empty(BINS, dtype=np.int64)
    clo, chi = np.empty(3), np.empty(3)  # the node's centroid bounds
    used = 1
    if n == 0:
        return node_box[:0], node_first[:0], node_count[:0], order
    work_node[0], work_start[0], work_end[0] = 0, 0, n
    top = 1
    while top > 0:
        top -= 1
        node, start, end = work_node[top], work_start[top], work_end[top]
        b = node_box[node]
        b[0] = b[1] = b[2] = np.inf
        b[3] = b[4] = b[5] = -np.inf
        for a in range(3):
            clo[a], chi[a] = np.inf, -np.inf
        for i in range(start, end):
            p = order[i]
            for a in range(3):
                b[a] = min(b[a], lo[p, a])
                b[3 + a] = max(b[3 + a], hi[p, a])
                clo[a] = min(clo[a], centre[p, a])
                chi[a] = max(chi[a], centre[p, a])
        count = end - start
        if count <= LEAF_SIZE:
            node_first[node], node_count[node] = start, count
            continue
        # The cheapest binned split: cost ∝ area·count of both sides (traversal cost 1,
        # intersection cost 1, both relative to this node's area).
        best_cost, best_axis, best_bin = np.inf, -1, -1
        for a in range(3):
            extent = chi[a] - clo[a]
            if not extent > 0.0:
                continue
            scale = BINS / extent
            for k in range(BINS):
                bin_count[k] = 0
                for c in range(3):
                    bin_box[k, c], bin_box[k, 3 + c] = np.inf, -np.inf
            for i in range(start, end):
                p = order[i]
                k = min(BINS - 1, int((centre[p, a] - clo[a]) * scale))
                bin_count[k] += 1
                for c in range(3):
                    bin_box[k, c] = min(bin_box[k, c], lo[p, c])
                    bin_box[k, 3 + c] = max(bin_box[k, 3 + c], hi[p, c])
            # sweep from the right: area and count of bins k … BINS−1
            rx0 = ry0 = rz0 = np.inf
            rx1 = ry1 = rz1 = -np.inf
            rc = 0
            for k in range(BINS - 1, 0, -1):
                rx0, ry0, rz0 = (
                    min(rx0, bin_box[k, 0]),
                    min(ry0, bin_box[k, 1]),
                    min(rz0, bin_box[k, 2]),
                )
                rx1, ry1, rz1 = (
                    max(rx1, bin_box[k, 3]),
                    max(ry1, bin_box[k, 4]),
                    max(rz1, bin_box[k, 5]),
                )
                rc += bin_count[k]
                right_count[k] = rc
                right_area[k] = _half_area(rx0, ry0, rz0, rx1, ry1, rz1) if rc > 0 else 0.0
            lx0 = ly0 = lz0 = np.inf
            lx1 = ly1 = lz1 = -np.inf
            lc = 0
            for k in range(BINS - 1):  # split between bins k and k + 1
                lx0, ly0, lz0 = (
                    min(lx0, bin_box[k, 0]),
                    min(ly0, bin_box[k, 1]),
                    min(lz0, bin_box[k, 2]),
                )
                lx1, ly1, lz1 = (
                    max(lx1, bin_box[k, 3]),
                    max(ly1, bin_box[k, 4]),
                    max(lz1, bin_box[k, 5]),
                )
                lc += bin_count[k]
                if lc == 0 or right_count[k + 1] == 0:
                    continue
                cost = _half_area(lx0, ly0, lz0, lx1, ly1, lz1) * lc + (
                    right_area[k + 1] * right_count[k + 1]
                )
                if cost < best_cost:
                    best_cost, best_axis, best_bin = cost, a, k
        area = _half_area(b[0], b[1], b[2], b[3], b[4], b[5])
        if best_axis < 0:
            # every centroid in one point: halve by order (any split is as good)
            mid = start + count // 2
        else:
            if count <= MAX_LEAF and best_cost >= count * area - area:
                node_first[node], node_count[node] = start, count
                continue
            scale = BINS / (chi[best_axis] - clo[best_axis])
            i, j = start, end - 1
            while i <= j:
                k = min(BINS - 1, int((centre[order[i], best_axis] - clo[best_axis]) * scale))
                if k <= best_bin:
                    i += 1
                else:
                    order[i], order[j] = order[j], order[i]
                    j -= 1
            mid = i
            if mid == start or mid == end:
                mid = start + count // 2
        child = used
        used += 2
        node_first[node], node_count[node] = child, 0
        work_node[top], work_start[top], work_end[top] = child + 1, mid, end
        work_node[top + 1], work_start[top + 1], work_end[top + 1] = child, start, mid
        top += 2
    return node_box[:used], node_first[:used], node_count[:used], order


@njit(**JIT)
def widen_bvh(node_box, node_first, node_count):
    """The binary BVH (``build_bvh``'s nodes) as a ``WIDTH``-wide one: (wide_box (m, 6,
    WIDTH), wide_child (m, WIDTH), depth) as in the module text; ``depth`` its number of
    levels. A wide node's children are its binary node's descendants, the one of largest
    area among them opened in turn until there are ``WIDTH`` or every one is a leaf."""
    n = node_box.shape[0]
    cap = max(n, 1)  # a node per binary interior node at most (one for a root leaf)
    wide_box = np.empty((cap, 6, WIDTH))
    wide_child = np.full((cap, WIDTH), -1, dtype=np.int32)
    if n == 0:
        return wide_box[:0], wide_child[:0], 0
    work_node = np.empty(cap, dtype=np.int64)
    work_wide = np.empty(cap, dtype=np.int64)
    work_depth = np.empty(cap, dtype=np.int64)
    kids = np.empty(WIDTH, dtype=np.int64)
    work_node[0], work_wide[0], work_depth[0] = 0, 0, 1
    top, used, depth = 1, 1, 0
    while top > 0:
        top -= 1
        node, wide, level = work_node[top], work_wide[top], work_depth[top]
        depth = max(depth, level)
        if node_count[node] > 0:
            kids[0] = node
            m = 1
        else:
            kids[0], kids[1] = node_first[node], node_first[node] + 1
            m = 2
        while m < WIDTH:
            pick, pick_area = -1, -1.0
            for i in range(m):
                k = kids[i]
                if node_count[k] == 0:
                    b = node_box[k]
                    area = _half_area(b[0], b[1], b[2], b[3], b[4], b[5])
                    if area > pick_area:
                        pick, pick_area = i, area
            if pick < 0:
                break
            k = kids[pick]
            kids[pick], kids[m] = node_first[k], node_first[k] + 1
            m += 1
        wide_box[wide] = np.inf  # unused children: the point box at +inf
        for c in range(m):
            k = kids[c]
            for j in range(6):
                wide_box[wide, j, c] = node_box[k, j]
            if node_count[k] > 0:
                wide_child[wide, c] = ~k
            else:
                wide_child[wide, c] = used
                work_node[top], work_wide[top], work_depth[top] = k, used, level + 1
                top += 1
                used += 1
    return wide_box[:used], wide_child[:used], depth


# --- triangles cast by Embree (float32), settled in float64 ------------------------------


@njit(**JIT)
def merge_triangle_hits(
    o, d, t_min, t_max, row_hit, row_object, row_tri, tri, out_object, out_t, out_prim, unsure
):  # fmt: skip
    """Fold Embree's nearest triangle of each ray (``row_hit``: its row in ``tri``,
    ``row_object`` and ``row_tri``; −1 for none) into the analytic shapes' nearest hits
    ``out_*``: its t is recomputed in float64 (``triangle_t``, the BVH kernels' own test)
    and kept when nearer (ties: lower object, then lower triangle). ``unsure[r]`` is set
    where the float64 test rejects Embree's triangle (an edge or t_min in float32
    rounding): those rays need the exact BVH."""
    n = o.shape[0]
    lo_step = 1 if t_min.shape[0] == n else 0
    hi_step = 1 if t_max.shape[0] == n else 0
    for r in range(n):
        row = row_hit[r]
        if row < 0:
            continue
        lo = t_min[r * lo_step]
        t = triangle_t(tri[row], o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], lo)
        if t == NO_HIT:
            unsure[r] = True
            continue
        if not t < t_max[r * hi_step]:
            continue
        k = row_object[row]
        p = row_tri[row]
        best = out_t[r]
        b = out_object[r]
        if t < best or (t == best and (k < b or (k == b and p < out_prim[r]))):
            out_object[r], out_t[r], out_prim[r] = k, t, p


@njit(**JIT)
def triangle_blocks(o, d, t_min, t_max, row_hit, tri, out, unsure):
    """Shadow rays: Embree's nearest triangle (its row in ``tri``, −1 for none) blocks the
    ray where its float64 t lies in (t_min, t_max); ``unsure`` where the float64 test
    rejects it (see ``merge_triangle_hits``)."""
    n = o.shape[0]
    lo_step = 1 if t_min.shape[0] == n else 0
    hi_step = 1 if t_max.shape[0] == n else 0
    for r in range(n):
        row = row_hit[r]
        if row < 0:
            continue
        lo = t_min[r * lo_step]
        t = triangle_t(tri[row], o[r, 0], o[r, 1], o[r, 2], d[r, 0], d[r, 1], d[r, 2], lo)
        if t == NO_HIT:
            unsure[r] = True
        elif t < t_max[r * hi_step]:
            out[r] = True


@njit(**JIT)
def embree_rays(o, d, t_min, t_far, margin, out_o, out_d, out_reach):
    """Embree's float32 rays for the interval (t_min, t_far) of each ray (t_far per ray):
    the origin moved to t_min less a margin, the reach the interval plus a margin at each
    end; margins are ``margin`` times the coordinates' size over |d| (float32 rounding of
    the origin and of the hit point)."""
    n = o.shape[0]
    lo_step = 1 if t_min.shape[0] == n else 0
    for r in range(n):
        ox, oy, oz = o[r, 0], o[r, 1], o[r, 2]
        dx, dy, dz = d[r, 0], d[r, 1], d[r, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        size = max(abs(ox), abs(oy), abs(oz))
        back = margin * size / length if length > 0.0 else 0.0
        lo = t_min[r * lo_step]
        start = lo - back
        out_o[r, 0], out_o[r, 1], out_o[r, 2] = ox + start * dx, oy + start * dy, oz + start * dz
        out_d[r, 0], out_d[r, 1], out_d[r, 2] = dx, dy, dz
        span = t_far[r] - lo
        if span < np.inf:
            reach = size + span * max(abs(dx), abs(dy), abs(dz))
            out_reach[r] = span + back + (margin * reach / length if length > 0.0 else 0.0)
        else:
            out_reach[r] = np.inf

"""The compiled ray engine (spectral.rays) against the numpy loop over objects (its oracle),
and its t_min/t_max semantics, edge cases and BVH invariants."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from spectral.errors import SpectralError
from spectral.rays import NumpyEngine, RayEngine, build_engine, ray_engine
from spectral.scene.shapes import Box, Mesh, Plane, Rectangle, Sphere

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("numba")

RNG_SEED = 20261215


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rotation about x, then y, then z (degrees), as scene transforms."""
    out = np.eye(3)
    for axis, angle in ((0, rx), (1, ry), (2, rz)):
        c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        out = m @ out
    return out


def matrix(scale=(1, 1, 1), rotate=(0, 0, 0), translate=(0, 0, 0)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = rotation(*rotate) @ np.diag(scale)
    m[:3, 3] = translate
    return m


def sphere(center=(0, 0, 0), radius=1.0, m=None):
    return Sphere(0, "sphere", np.eye(4) if m is None else m, np.array(center, float), radius)


def plane(point=(0, 0, 0), normal=(0, 1, 0), m=None):
    n = np.array(normal, float)
    return Plane(
        0, "plane", np.eye(4) if m is None else m, np.array(point, float), n / np.linalg.norm(n)
    )


def rectangle(center=(0, 0, 0), m=None, half=(0.7, 0.4)):
    return Rectangle(
        0,
        "rectangle",
        np.eye(4) if m is None else m,
        np.array(center, float),
        np.array([0.0, 0, 1]),
        np.array([1.0, 0, 0]),
        np.array([0.0, 1, 0]),
        half,
    )


def box(lo=(-0.5, -0.3, -0.4), hi=(0.6, 0.5, 0.2), m=None):
    return Box(0, "box", np.eye(4) if m is None else m, np.array(lo, float), np.array(hi, float))


def mesh(tm, smooth=False):
    return Mesh(0, "mesh", np.eye(4), tm, smooth)


def icosphere(subdivisions=2, radius=1.0, m=None):
    tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    if m is not None:
        tm.apply_transform(m)
    return tm


def random_rays(n: int, targets: np.ndarray, spread: float = 4.0, seed: int = RNG_SEED):
    """Rays from random points in a cube of side 2·spread, half of them aimed at random
    points near ``targets`` (so most hit), half in random directions."""
    rng = np.random.default_rng(seed)
    o = rng.uniform(-spread, spread, (n, 3))
    aim = targets[rng.integers(0, len(targets), n)] + rng.normal(0, 0.5, (n, 3))
    d = aim - o
    d[n // 2 :] = rng.normal(size=(n - n // 2, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return o, d


def assert_same_hits(objects, o, d, t_min=1e-9, t_max=np.inf, min_hits=0.2):
    """The engine and the exact numpy oracle agree: object, triangle, t to 1e-9 relative;
    and occluded() agrees with both."""
    engine = RayEngine(objects)
    oracle = NumpyEngine(objects, exact_meshes=True)
    obj, t, prim = engine.intersect(o, d, t_min, t_max)
    ref_obj, ref_t, ref_prim = oracle.intersect(o, d, t_min, t_max)
    np.testing.assert_array_equal(obj, ref_obj)
    np.testing.assert_array_equal(prim, ref_prim)
    np.testing.assert_allclose(t, ref_t, rtol=1e-9)
    assert np.all(np.isinf(t[obj < 0])) and np.all(np.isfinite(t[obj >= 0]))
    assert np.mean(obj >= 0) >= min_hits
    blocked = engine.occluded(o, d, t_min, t_max)
    np.testing.assert_array_equal(blocked, oracle.occluded(o, d, t_min, t_max))
    np.testing.assert_array_equal(blocked, obj >= 0)
    return obj, t, prim


TILT = matrix(scale=(1.7, 0.6, 1.2), rotate=(20, -35, 50), translate=(0.3, -0.2, 0.4))

SHAPES = {
    "sphere": lambda: [sphere((0.2, 0.1, -0.3), 1.1)],
    "ellipsoid": lambda: [sphere((0.1, 0, 0), 0.9, TILT)],
    "plane": lambda: [plane((0, -0.5, 0), (0.2, 1, 0.1))],
    "transformed plane": lambda: [plane((0, -0.5, 0), (0, 1, 0), TILT)],
    "rectangle": lambda: [rectangle((0.1, 0.2, 0))],
    "transformed rectangle": lambda: [rectangle((0.1, 0.2, 0), TILT)],
    "box": lambda: [box()],
    "transformed box": lambda: [box(m=TILT)],
    "mesh": lambda: [mesh(icosphere(2, 1.2))],
    "transformed mesh": lambda: [mesh(icosphere(2, 1.0, TILT))],
}


@pytest.mark.parametrize("kind", SHAPES)
def test_each_shape_kind_matches_the_numpy_oracle(kind):
    objects = SHAPES[kind]()
    o, d = random_rays(4000, np.zeros((1, 3)))
    assert_same_hits(objects, o, d, min_hits=0.05)


def test_a_mixed_scene_of_every_kind_matches_the_oracle_with_ties_to_the_lower_object():
    """Many overlapping shapes (the BVH has several levels); the floor plane and a rectangle
    lying in it give equal t, which go to the lower object index as in the numpy loop."""
    rng = np.random.default_rng(7)
    objects = [plane((0, -1, 0), (0, 1, 0))]
    objects.append(
        Rectangle(
            0,
            "tile",
            np.eye(4),
            np.array([0.0, -1, 0]),
            np.array([0.0, 1, 0]),
            np.array([1.0, 0, 0]),
            np.array([0.0, 0, 1]),
            (1.0, 1.0),
        )
    )
    for _ in range(60):
        objects.append(sphere(rng.uniform(-3, 3, 3), rng.uniform(0.1, 0.6)))
    for _ in range(20):
        m = matrix(rng.uniform(0.3, 1.5, 3), rng.uniform(-90, 90, 3), rng.uniform(-3, 3, 3))
        objects.append(box(m=m) if rng.random() < 0.5 else rectangle(m=m))
    objects.append(mesh(icosphere(1, 0.8, matrix(translate=(1, 1, 1)))))
    objects.append(sphere((0, 0, 0), 0.5, TILT))
    engine = RayEngine(objects)
    assert engine.primitives == len(objects) - 1 + 80 - 1  # planes are outside the BVH
    targets = np.array([[0, -1, 0], [2, 1, -1], [-2, 0, 2], [1, 1, 1]], float)
    o, d = random_rays(6000, targets)
    obj, _, _ = assert_same_hits(objects, o, d, min_hits=0.4)
    assert np.any(obj == 0)  # the floor, not the tile lying in it, at equal t
    assert not np.any(obj == 1)


def test_t_min_and_t_max_are_open_bounds_per_ray_or_shared():
    """A unit sphere at the origin, rays from z = 5 down −z: hits at t = 4 and 6."""
    engine = RayEngine([sphere()])
    o = np.tile([0.0, 0, 5], (6, 1))
    d = np.tile([0.0, 0, -1], (6, 1))
    t_min = np.array([0, 4, 3.9, 5.9, 6, 0])
    t_max = np.array([np.inf, np.inf, 4.0, np.inf, np.inf, 4.0 + 1e-12])
    obj, t, _ = engine.intersect(o, d, t_min, t_max)
    # beyond t_min = 4 the near hit no longer counts: the far one; t_max = 4 is open
    np.testing.assert_array_equal(obj, [0, 0, -1, 0, -1, 0])
    np.testing.assert_allclose(t, [4, 6, np.inf, 6, np.inf, 4], rtol=1e-15)
    np.testing.assert_array_equal(engine.occluded(o, d, t_min, t_max), obj >= 0)
    # one shared value works like a column of them
    shared = engine.intersect(o, d, 4.5, 10.0)
    np.testing.assert_allclose(shared[1], 6.0, rtol=1e-15)
    with pytest.raises(SpectralError, match="t_max holds 2 values for 6 rays"):
        engine.intersect(o, d, 0.0, [1.0, 2.0])


def test_read_only_rays_reuse_the_kernels_compiled_signature():
    """One shadow ray of a directional light is ``np.broadcast_to(d, (1, 3))``: C-contiguous
    but read-only, which numba types apart. The engine hands the kernels writeable copies,
    so such rays hit the same as writeable ones and compile nothing more (a second compile
    of occluded_kernel cost 13 CPU s on an empty cache)."""
    from spectral.rays import kernels as K
    from spectral.rays.engine import ray_batch

    engine = RayEngine([sphere()])
    o = np.array([[0.0, 0, 5]])
    d = np.broadcast_to(np.array([0.0, 0, -1]), (1, 3))
    t_max = np.broadcast_to(np.array([10.0]), (1,))
    assert not d.flags.writeable and d.flags.c_contiguous
    assert all(a.flags.writeable and a.flags.c_contiguous for a in ray_batch(o, d, 0.0, t_max))
    assert engine.occluded(o, d.copy(), 0.0, 10.0)[0]  # the writeable signature, compiled
    np.testing.assert_allclose(engine.intersect(o, d.copy())[1], [4.0], rtol=1e-15)
    before = {k: list(k.signatures) for k in (K.occluded_kernel, K.intersect_kernel)}
    assert engine.occluded(o, d, 0.0, t_max)[0]
    obj, t, _ = engine.intersect(o, d, 0.0, t_max)
    assert obj[0] == 0 and t[0] == pytest.approx(4.0, rel=1e-15)
    assert {k: list(k.signatures) for k in before} == before


def test_rays_starting_on_surfaces():
    """From points on a sphere (radius 2): outward rays leave it, inward rays meet the far
    side at t = 2·r·cos θ; the oracle agrees ray for ray."""
    rng = np.random.default_rng(3)
    n = 3000
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    cos_inward = -np.einsum("ij,ij->i", p, d)
    o = 2.0 * p
    objects = [sphere(radius=2.0)]
    obj, t, _ = RayEngine(objects).intersect(o, d, 1e-9)
    inward = cos_inward > 1e-6
    clear = np.abs(cos_inward) > 1e-6  # not (numerically) tangent
    np.testing.assert_array_equal(obj[clear], np.where(inward, 0, -1)[clear])
    np.testing.assert_allclose(t[inward], 4.0 * cos_inward[inward], rtol=1e-9, atol=1e-12)
    assert_same_hits(objects, o, d, t_min=1e-9, min_hits=0.4)
    # and from the faces of a box, and a triangle mesh's vertices
    cube = [box((-1, -1, -1), (1, 1, 1)), mesh(icosphere(1, 3.0))]
    q = rng.uniform(-1, 1, (n, 3))
    q[np.arange(n), rng.integers(0, 3, n)] = rng.choice([-1.0, 1.0], n)
    assert_same_hits(cube, q, d, t_min=1e-9, min_hits=0.9)


def test_empty_scene_and_a_scene_of_only_planes():
    o, d = random_rays(500, np.zeros((1, 3)))
    obj, t, prim = RayEngine([]).intersect(o, d)
    assert np.all(obj == -1) and np.all(np.isinf(t)) and np.all(prim == -1)
    assert not RayEngine([]).occluded(o, d).any()
    assert len(RayEngine([]).intersect(np.zeros((0, 3)), np.zeros((0, 3)))[0]) == 0

    floors = [plane((0, -1, 0), (0, 1, 0)), plane((0, 2, 0), (0, -1, 0), TILT)]
    engine = RayEngine(floors)
    assert engine.primitives == 0
    obj, _, _ = assert_same_hits(floors, o, d, min_hits=0.5)
    assert {0, 1} <= set(np.unique(obj))
    # a ray parallel to the planes, between them, hits nothing
    obj, _, _ = engine.intersect(np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]))
    assert obj[0] == -1


def test_degenerate_triangles_are_never_hit():
    """A quad of two triangles plus zero-area ones (a repeated vertex, three collinear
    vertices) lying across it: rays hit only the two real triangles (ids 0 and 3)."""
    vertices = np.array(
        [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [-1, 0, 0], [0, 0, 0], [1, 0, 0]],
        float,
    )
    faces = np.array([[0, 1, 2], [4, 5, 6], [5, 5, 2], [0, 2, 3]])
    tm = trimesh.Trimesh(vertices, faces, process=False)
    objects = [mesh(tm)]
    rng = np.random.default_rng(5)
    xy = rng.uniform(-1.2, 1.2, (2000, 2))
    xy[:200, 1] = 0.0  # along the collinear triangle's line
    o = np.column_stack([xy, np.full(len(xy), 3.0)])
    d = np.tile([0.0, 0, -1], (len(o), 1))
    obj, t, prim = assert_same_hits(objects, o, d, min_hits=0.5)
    inside = np.all(np.abs(xy) <= 1, axis=1)
    np.testing.assert_array_equal(obj >= 0, inside)
    assert set(np.unique(prim[obj >= 0])) == {0, 3}
    np.testing.assert_allclose(t[obj >= 0], 3.0, rtol=1e-15)
    only_degenerate = trimesh.Trimesh(vertices, faces[1:3], process=False)
    assert RayEngine([mesh(only_degenerate)]).primitives == 0
    assert not RayEngine([mesh(only_degenerate)]).occluded(o, d).any()


def test_mesh_hits_agree_with_trimesh_embree():
    """The engine's float64 triangles against trimesh's caster (Embree, float32): the same
    triangle for rays well inside triangles, t to float32 precision."""
    objects = [mesh(icosphere(3, 1.0, matrix(scale=(1.5, 1, 0.8), translate=(0, 0.2, 0))))]
    o, d = random_rays(3000, np.zeros((1, 3)))
    obj, t, prim = RayEngine(objects).intersect(o, d, 1e-9)
    ref_obj, ref_t, ref_prim = NumpyEngine(objects).intersect(o, d, 1e-9)
    agree = (obj == ref_obj) & (prim == ref_prim)
    assert agree.mean() > 0.99  # rays through edges may pick either neighbour
    both = agree & (obj >= 0)
    assert both.sum() > 1000
    np.testing.assert_allclose(t[both], ref_t[both], rtol=1e-5)


def test_bvh_holds_every_primitive_once_and_boxes_nest():
    rng = np.random.default_rng(11)
    objects = [sphere(rng.uniform(-5, 5, 3), rng.uniform(0.05, 0.5)) for _ in range(300)]
    objects.append(mesh(icosphere(2, 1.0)))
    engine = RayEngine(objects, embree=False)  # every primitive in the BVH
    box_, first, count = engine.node_box, engine.node_first, engine.node_count
    seen = np.zeros(engine.primitives, dtype=int)
    depth = 0
    todo = [(0, 1)]
    while todo:
        node, level = todo.pop()
        depth = max(depth, level)
        if count[node] > 0:
            seen[first[node] : first[node] + count[node]] += 1
            continue
        for child in (first[node], first[node] + 1):
            assert np.all(box_[child, :3] >= box_[node, :3])
            assert np.all(box_[child, 3:] <= box_[node, 3:])
            todo.append((child, level + 1))
    np.testing.assert_array_equal(seen, 1)
    assert depth < 40  # SAH keeps 620 primitives shallow
    # The wide tree the traversals walk from its root, node 0: every binary leaf once, each
    # child's box the binary node's, nested in its parent's (the root's in the binary
    # root's); unused children hold the point box at +inf; every wide node reached once.
    wide_box, wide_child = engine.wide_box, engine.wide_child
    width = wide_child.shape[1]
    assert width == 4 and len(wide_box) < len(box_) / 2
    leaves = np.zeros(len(box_), dtype=int)
    reached = np.zeros(len(wide_box), dtype=int)
    wide_depth = 0
    todo = [(0, 1, box_[0])]
    while todo:
        node, level, outer = todo.pop()
        reached[node] += 1
        wide_depth = max(wide_depth, level)
        for c in range(width):
            lo_c, hi_c = wide_box[node, :3, c], wide_box[node, 3:, c]
            if np.all(lo_c == np.inf):
                assert np.all(hi_c == np.inf)
                continue
            assert np.all(lo_c >= outer[:3]) and np.all(hi_c <= outer[3:])
            child = wide_child[node, c]
            if child < 0:
                leaves[~child] += 1
                assert count[~child] > 0
                np.testing.assert_array_equal(box_[~child], np.concatenate([lo_c, hi_c]))
            else:
                todo.append((child, level + 1, np.concatenate([lo_c, hi_c])))
    np.testing.assert_array_equal(leaves, count > 0)
    np.testing.assert_array_equal(reached, 1)
    # a nearest-hit walk holds at most width − 1 waiting children per level, width at the last
    assert engine.stack_size >= (width - 1) * wide_depth + 1
    # and a traversal of it finds what the loop over objects finds, rays along the axes
    # (signed zeros in d: slabs of 0·inf) included
    o, d = random_rays(5000, np.array([[0.0, 0, 0], [3, 3, 3], [-3, 2, -1]]))
    axes = np.repeat(np.concatenate([np.eye(3), -np.eye(3)]), 50, axis=0)
    axes[axes == 0] = np.tile([0.0, -0.0], axes.size // 2)[: int((axes == 0).sum())]
    d = np.concatenate([d, axes])
    o = np.concatenate([o, rng.uniform(-5, 5, (len(axes), 3))])
    assert_same_hits(objects, o, d, min_hits=0.2)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 37, 255])
def test_a_small_bvh_built_in_python_is_the_compiled_builders_tree(n, monkeypatch):
    """Below PYTHON_BUILD_MAX primitives, where the builders are not compiled, build_tree runs
    their source in Python: the same tree, array for array; above it, or once they are at
    hand, their machine code."""
    from spectral.rays import engine as E

    rng = np.random.default_rng(n)
    centre = rng.uniform(-3, 3, (n, 3))
    if n == 37:
        centre[:20] = centre[0]  # coincident centroids: the halve-by-order split
    half = rng.uniform(0.01, 0.5, (n, 3))
    lo, hi = centre - half, centre + half
    build, widen = E.bvh_builders()
    compiled = (*build(lo, hi), *widen(*build(lo, hi)[:3]))
    monkeypatch.setattr("spectral.backend.compiled_or_cached", lambda *kernels: False)
    ran = []
    monkeypatch.setattr(E, "bvh_builders", lambda: (Watched(build, ran), Watched(widen, ran)))
    in_python = E.build_tree(lo, hi)
    assert ran == ["py_func", "py_func"]
    assert len(in_python) == len(compiled) == 7
    for a, b in zip(in_python, compiled, strict=True):
        np.testing.assert_array_equal(a, b)
        assert np.asarray(a).dtype == np.asarray(b).dtype or np.ndim(a) == 0  # the depth
    ran.clear()
    monkeypatch.setattr(E, "PYTHON_BUILD_MAX", n)  # as large a scene: compiled
    E.build_tree(lo, hi)
    assert ran == ["compiled", "compiled"]


class Watched:
    """A numba dispatcher that records whether its machine code or its Python ran."""

    def __init__(self, dispatcher, ran):
        self.dispatcher, self.ran = dispatcher, ran

    def __call__(self, *args):
        self.ran.append("compiled")
        return self.dispatcher(*args)

    def py_func(self, *args):
        self.ran.append("py_func")
        return self.dispatcher.py_func(*args)


def test_child_entries_are_the_slab_test_lane_by_lane():
    """The wide node's SIMD box test (LLVM vectors) against the slab test in numpy, lane by
    lane and bit for bit: boxes around, beside and behind the origin, empty boxes (never
    entered), directions with signed zero components (0·inf: nan bounds left open) and
    origins on a face."""
    from numba import njit

    from spectral.rays.kernels import WIDTH, _child_entries

    @njit
    def entries(boxes, o, inv, t_near, t_far, out):
        for r in range(o.shape[0]):
            e = _child_entries(
                boxes, r % boxes.shape[0], o[r, 0], o[r, 1], o[r, 2], inv[r, 0], inv[r, 1],
                inv[r, 2], t_near[r], t_far[r],
            )  # fmt: skip
            for c in range(WIDTH):
                out[r, c] = e[c]

    rng = np.random.default_rng(5)
    nodes, n = 64, 4096
    lo = rng.uniform(-2, 0.5, (nodes, 3, WIDTH))
    boxes = np.concatenate([lo, lo + rng.uniform(0.5, 2.5, (nodes, 3, WIDTH))], axis=1)
    boxes[::7, :, 3] = np.inf  # unused children: the point box at +inf
    o = rng.uniform(-1.5, 1.5, (n, 3))
    o[::9, 0] = boxes[np.arange(0, n, 9) % nodes, 0, 1]  # on child 1's lo x face
    d = rng.normal(size=(n, 3))
    d[::5, rng.integers(0, 3)] = 0.0
    d[1::5, rng.integers(0, 3)] = -0.0
    d[::9, 0] = 0.0
    with np.errstate(divide="ignore"):
        inv = 1.0 / d
    t_near = rng.uniform(0, 0.5, n)
    t_far = np.where(rng.random(n) < 0.5, np.inf, rng.uniform(0.5, 4, n))
    out = np.empty((n, WIDTH))
    entries(boxes, o, inv, t_near, t_far, out)

    b = boxes[np.arange(n) % nodes]  # (n, 6, WIDTH)
    near, far = t_near[:, None].copy(), t_far[:, None].copy()
    with np.errstate(invalid="ignore"):
        for a in range(3):
            a0 = (b[:, a] - o[:, a, None]) * inv[:, a, None]
            a1 = (b[:, 3 + a] - o[:, a, None]) * inv[:, a, None]
            swap = a1 < a0
            lo_t, hi_t = np.where(swap, a1, a0), np.where(swap, a0, a1)
            near = np.where(lo_t > near, lo_t, near)
            far = np.where(hi_t < far, hi_t, far)
        expected = np.where(near <= far, near, np.inf)
    np.testing.assert_array_equal(out, expected)
    empty = np.arange(n) % nodes % 7 == 0
    assert np.all(out[empty, 3] == np.inf)  # no ray enters an empty box
    assert 0.1 < np.isfinite(out[~empty]).mean() < 0.9  # entered and missed boxes both
    assert np.isfinite(out[::9, 1]).any()  # rays in child 1's face plane: the bound open


def test_many_rays_split_over_threads_equal_one_call():
    """run_chunks splits big batches over the thread pool: the result equals one kernel
    call over all rays."""
    from spectral.rays import kernels

    objects = [sphere((0, 0, 0), 1.0), plane((0, -1, 0)), box(m=TILT)]
    engine = RayEngine(objects)
    o, d = random_rays(50_000, np.zeros((1, 3)))
    obj, t, _ = engine.intersect(o, d, 1e-9)
    one = (np.empty(len(o), np.intp), np.empty(len(o)), np.empty(len(o), np.intp))
    lo, hi = np.array([1e-9]), np.array([np.inf])
    kernels.intersect_kernel(o, d, lo, hi, *engine._tables(), *one)
    np.testing.assert_array_equal(obj, one[0])
    np.testing.assert_array_equal(t, one[1])
    blocked = np.empty(len(o), np.bool_)
    kernels.occluded_kernel(o, d, lo, hi, *engine._tables(), blocked)
    np.testing.assert_array_equal(engine.occluded(o, d, 1e-9), blocked)


def test_each_backend_builds_its_engine():
    objects = [sphere()]
    assert isinstance(build_engine(objects, "numpy"), NumpyEngine)
    assert isinstance(build_engine(objects, "compiled"), RayEngine)
    assert isinstance(build_engine(objects), RayEngine)


def test_a_scene_builds_its_engine_once(monkeypatch):
    from spectral.scene.loader import scene_from_dict

    scene = scene_from_dict(
        {
            "materials": [{"name": "w", "diffuse": [0.5, 0.5, 0.5]}],
            "objects": [{"kind": "sphere", "radius": 1, "material": "w"}],
        }
    )
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")
    first = ray_engine(scene)
    assert ray_engine(scene) is first and isinstance(first, RayEngine)
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")
    assert isinstance(ray_engine(scene), NumpyEngine)


@pytest.mark.parametrize("name", ["colorchecker", "metal_plastic", "two_lights"])
def test_renders_with_the_engine_equal_renders_with_the_numpy_loop(name, monkeypatch):
    from spectral.demo import example_scene_path
    from spectral.renderer.render import render
    from spectral.scene.loader import load_scene

    scene = load_scene(example_scene_path(name))
    camera = scene.camera.with_resolution(64, 48)
    monkeypatch.setenv("SPECTRAL_BACKEND", "compiled")  # small: on an empty cache, numpy
    engine = render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    monkeypatch.setenv("SPECTRAL_BACKEND", "numpy")
    numpy_loop = render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    np.testing.assert_array_equal(engine.object_id, numpy_loop.object_id)
    assert (engine.object_id >= 0).mean() > 0.3
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(
            engine.images[model], numpy_loop.images[model], rtol=1e-6, atol=1e-7
        )


def test_plane_and_rectangle_normals_are_the_transformed_normal_everywhere():
    """Planes give one normal per hit without computing the hit points; it equals the
    general object-space path (the normal through (M⁻¹)ᵀ) at every hit."""
    from spectral.scene.shapes import SceneObject

    o, d = random_rays(400, np.zeros((1, 3)))
    for obj in (plane((0, -0.5, 0), (0.2, 1, 0.1), TILT), rectangle((0.1, 0.2, 0), TILT)):
        _, t, _ = NumpyEngine([obj]).intersect(o, d, 1e-9)
        hit = np.isfinite(t)
        assert hit.sum() > 20
        fast = obj.normals(o[hit], d[hit], t[hit])
        general = SceneObject.normals(obj, o[hit], d[hit], t[hit])
        np.testing.assert_allclose(fast, general, rtol=0, atol=1e-15)
        assert not np.allclose(fast[0], obj.normal)  # the transform turned it


def test_a_forked_child_casts_rays_with_its_own_threads():
    """The thread pool belongs to its process: a worker forked after the parent cast rays
    (run_sweep's process pool) makes its own instead of waiting on the parent's threads."""
    import multiprocessing

    objects = [sphere(), plane((0, -1, 0))]
    o, d = random_rays(20_000, np.zeros((1, 3)))
    expected = RayEngine(objects).intersect(o, d, 1e-9)[0]  # the parent's pool exists now
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as pool:
        got = pool.apply_async(_child_objects_hit, (objects, o, d)).get(timeout=60)
    np.testing.assert_array_equal(got, expected)


def _child_objects_hit(objects, o, d):
    return RayEngine(objects).intersect(o, d, 1e-9)[0]


def test_kernel_threads_follow_numba_num_threads(tmp_path):
    code = "from spectral.backend import kernel_threads; print(kernel_threads())"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "1"


@pytest.mark.parametrize("kind", ["perspective", "orthographic"])
def test_camera_rays_equal_the_per_pixel_formula_bit_for_bit(kind):
    """Primary rays are built from per-column and per-row terms; they equal, bit for bit,
    base + x·right + y·up summed per pixel (so renders did not move)."""
    from spectral.scene.camera import Camera

    camera = Camera(
        kind, np.array([0.5, 6, 6.6]), np.array([0, 0, 0.15]), None, 38.0, 3.3, (37, 23)
    )
    forward, right, up = camera.basis()
    w, h = camera.resolution
    rows = np.arange(4, 19, dtype=np.float64)
    y = 1.0 - 2.0 * (rows + 0.5) / h
    x = 2.0 * (np.arange(w) + 0.5) / w - 1.0
    yy, xx = (g.ravel() for g in np.meshgrid(y, x, indexing="ij"))
    if kind == "perspective":
        half = math.tan(math.radians(38.0) / 2)
        d = forward + (xx * half * (w / h))[:, None] * right + (yy * half)[:, None] * up
        d /= np.linalg.norm(d, axis=1)[:, None]
        o = np.broadcast_to(camera.position, d.shape)
    else:
        o = camera.position + (xx * 1.65)[:, None] * right + (yy * 1.65 / (w / h))[:, None] * up
        d = np.broadcast_to(forward, o.shape)
    got_o, got_d = camera.rays(4, 19)
    np.testing.assert_array_equal(got_o, o)
    np.testing.assert_array_equal(got_d, d)
    assert got_o.flags.c_contiguous and got_d.flags.c_contiguous


# --- meshes through Embree (float32), settled in float64 ---------------------------------

needs_embree = pytest.mark.skipif(
    not __import__("spectral.rays.engine", fromlist=["x"]).embree_available(),
    reason="embreex not installed",
)


def both_engines(objects):
    """The engine with meshes through Embree and the one with every shape in the BVH."""
    fast, bvh = RayEngine(objects, embree=True), RayEngine(objects, embree=False)
    assert fast._scene is not None and bvh._scene is None
    return fast, bvh


@needs_embree
def test_embree_meshes_equal_the_bvh_bit_for_bit_beside_analytic_shapes():
    """Two meshes (one transformed, one sharing space with a sphere) beside spheres, a box
    and a plane: Embree's float32 hits, refined in float64, give the BVH's object,
    triangle and t exactly, the oracle's to 1e-9; per-ray t_max cuts as in the BVH."""
    objects = [
        plane((0, -1.5, 0)),
        mesh(icosphere(3, 1.0, matrix(translate=(1.2, 0, 0)))),
        sphere((1.2, 0.3, 0), 0.5),  # inside and through the first mesh
        box(m=TILT),
        mesh(icosphere(2, 0.8, matrix((1.5, 0.7, 1.0), (10, 20, 30), (-1.5, 0.5, 0.5)))),
    ]
    o, d = random_rays(20000, np.array([[1.2, 0, 0], [-1.5, 0.5, 0.5], [0, 0, 0]]))
    # The exact numpy oracle on every 4th ray (aimed and random alike): it tests each ray
    # against every triangle, 50 s for all 20 000 at load 6; the engines compare on all.
    checked, _, _ = assert_same_hits(objects, o[::4], d[::4], min_hits=0.5)
    assert set(np.unique(checked)) == {-1, 0, 1, 2, 3, 4}
    fast, bvh = both_engines(objects)
    obj, t, prim = bvh.intersect(o, d, 1e-9)
    np.testing.assert_array_equal(obj[::4], checked)
    for a, b in zip(fast.intersect(o, d, 1e-9), (obj, t, prim), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(fast.occluded(o, d, 1e-9), obj >= 0)
    rng = np.random.default_rng(5)
    t_max = np.where(rng.random(len(o)) < 0.5, t * rng.uniform(0.5, 1.5, len(o)), np.inf)
    for t_min in (1e-9, rng.uniform(0, 2, len(o))):
        got, ref = fast.intersect(o, d, t_min, t_max), bvh.intersect(o, d, t_min, t_max)
        for a, b in zip(got, ref, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(
            fast.occluded(o, d, t_min, t_max), bvh.occluded(o, d, t_min, t_max)
        )


def edge_distance(tm, o, d, prim):
    """How far (barycentric) the ray o + t·d passes from the nearest edge of triangle
    ``prim`` of ``tm``, in its plane: 0 on an edge or vertex."""
    v0, v1, v2 = (tm.triangles[prim, i] for i in range(3))
    e1, e2 = v1 - v0, v2 - v0
    p = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, p)
    s = o - v0
    u = np.einsum("ij,ij->i", s, p) / det
    v = np.einsum("ij,ij->i", d, np.cross(s, e1)) / det
    return np.abs(np.stack([u, v, 1 - u - v])).min(axis=0)


@needs_embree
def test_rays_through_edges_and_vertices_fall_back_to_the_exact_bvh():
    """Rays aimed exactly at a mesh's vertices and edge midpoints (where float32 and float64
    may pick different triangles) and rays leaving the mesh's own surface: results equal
    the BVH's — through its fallback for the rays Embree leaves unsure — except a few
    rays through a vertex or edge at the silhouette, where float32 rounding (1e-7 of the
    coordinates) turns a grazing hit into a miss or back: there the hit lies within 1e-6
    (barycentric) of the triangle's edge."""
    tm = icosphere(2, 1.0)
    objects = [mesh(tm), sphere((0, 0, 0), 0.3)]
    edges = tm.vertices[tm.edges_unique].mean(axis=1)
    targets = np.concatenate([tm.vertices, edges])
    rng = np.random.default_rng(9)
    o = rng.normal(size=(len(targets), 3))
    o *= 4.0 / np.linalg.norm(o, axis=1, keepdims=True)
    d = targets - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # and from points on the mesh, in random directions (t_min 1e-9: in float32 rounding)
    s = tm.triangles[rng.integers(0, len(tm.faces), 5000)]
    w = rng.dirichlet([1, 1, 1], 5000)
    o2 = np.einsum("ij,ijk->ik", w, s)
    d2 = rng.normal(size=(5000, 3))
    d2 /= np.linalg.norm(d2, axis=1, keepdims=True)
    o, d = np.concatenate([o, o2]), np.concatenate([d, d2])
    fast, bvh = both_engines(objects)
    (obj, t, prim), (ref_obj, ref_t, ref_prim) = (
        fast.intersect(o, d, 1e-9),
        bvh.intersect(o, d, 1e-9),
    )
    differ = (obj != ref_obj) | (prim != ref_prim)
    assert np.mean(differ) < 0.01 and not np.any(differ[len(targets) :])
    # each difference: a grazing hit on an edge or vertex (of whichever side hit the mesh)
    side = np.where(ref_obj[differ] == 0, ref_prim[differ], prim[differ])
    assert np.all(edge_distance(tm, o[differ], d[differ], side) < 1e-6)
    same = ~differ
    np.testing.assert_array_equal(t[same], ref_t[same])  # float64 t, bit for bit
    blocked = fast.occluded(o, d, 1e-9)
    np.testing.assert_array_equal(blocked[same], bvh.occluded(o, d, 1e-9)[same])
    assert fast._exact is not None  # the fallback did run


@needs_embree
def test_embree_meshes_split_over_threads_and_coincident_meshes_tie():
    """A big batch (chunks on the thread pool) equals the BVH; where two copies of one mesh
    are hit at equal t (an exact tie), Embree may report either copy's triangle (the BVH
    the lower object): same t and triangle index, the object one of the two."""
    tm = icosphere(3, 1.0)
    objects = [sphere((3, 0, 0), 0.5), mesh(tm), mesh(tm.copy())]
    o, d = random_rays(200_000, np.array([[0.0, 0, 0], [3, 0, 0]]), seed=2)
    fast, bvh = both_engines(objects)
    (obj, t, prim), (ref_obj, ref_t, ref_prim) = (
        fast.intersect(o, d, 1e-9),
        bvh.intersect(o, d, 1e-9),
    )
    np.testing.assert_array_equal(t, ref_t)
    np.testing.assert_array_equal(prim, ref_prim)
    np.testing.assert_array_equal(np.where(obj == 2, 1, obj), ref_obj)
    assert np.sum(ref_obj == 1) > 10_000 and not np.any(ref_obj == 2)
    np.testing.assert_array_equal(fast.occluded(o, d, 1e-9), obj >= 0)
    # one copy alone: the rays of the batch agree with the BVH object for object
    single = [sphere((3, 0, 0), 0.5), mesh(tm)]
    for a, b in zip(*(e.intersect(o, d, 1e-9) for e in both_engines(single)), strict=True):
        np.testing.assert_array_equal(a, b)


def test_without_embree_every_shape_is_in_the_bvh():
    objects = [mesh(icosphere(1, 1.0)), sphere()]
    engine = RayEngine(objects, embree=False)
    assert engine._scene is None and engine.primitives == 80 + 1
    assert_same_hits(objects, *random_rays(2000, np.zeros((1, 3))), min_hits=0.3)


def test_meshes_go_to_embree_by_default_only_when_big():
    """Below EMBREE_MIN_TRIANGLES the one BVH is faster: the default keeps small meshes in
    it, and sends big ones to Embree where embreex is installed."""
    from spectral.rays.engine import EMBREE_MIN_TRIANGLES, embree_available

    small, big = icosphere(3, 1.0), icosphere(4, 1.0)
    assert len(small.faces) < EMBREE_MIN_TRIANGLES <= len(big.faces)
    assert RayEngine([mesh(small), sphere()])._scene is None
    assert (RayEngine([mesh(big)])._scene is not None) == embree_available()


STACK_CHILD = """
import numpy as np
from spectral.rays import RayEngine
from spectral.rays import kernels as K
from spectral.scene.shapes import Sphere

# Spheres in a row whose boxes overlap, and rays along the row inside every box but
# outside every sphere: each walk enters every box and finds nothing, the stack's worst.
objects = [Sphere(k, f"s{k}", np.eye(4), np.array([0.37 * k, 0.0, 0.0]), 1.0) for k in range(500)]
engine = RayEngine(objects, embree=False)
n = 64
o = np.column_stack([np.full(n, -10.0), np.linspace(0.75, 0.95, n), np.linspace(0.95, 0.75, n)])
d = np.tile([1.0, 0.0, 0.0], (n, 1))
lo, hi = np.array([1e-9]), np.array([np.inf])
tables = engine._tables()[:-1]
for size in (engine.stack_size // 2, engine.stack_size):
    obj, t, prim = np.empty(n, np.intp), np.empty(n), np.empty(n, np.intp)
    try:
        K.intersect_kernel(o, d, lo, hi, *tables, size, obj, t, prim)
        print(size, "fits", int((obj >= 0).sum()))
    except IndexError:
        print(size, "overflows")
"""


def test_the_traversal_stack_holds_the_worst_walk(tmp_path):
    """The stack the engine sizes from the wide tree's depth holds a nearest-hit walk that
    enters every box, under numba's bounds checks (a child process with its own kernel
    cache); half of it overflows there, so the scene does fill a stack. (An any-hit walk
    pushes nodes only, never more.)"""
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run(
        [sys.executable, "-c", STACK_CHILD], capture_output=True, text=True, env=env,
        cwd=tmp_path, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    half, full = done.stdout.split("\n")[:2]
    assert half.endswith("overflows"), done.stdout
    assert full.endswith("fits 0"), done.stdout

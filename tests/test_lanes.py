"""Rays in lanes (spectral.rays.kernels.lanes_nearest, lanes_occluded): every primitive
tested against many rays at once gives the BVH walk's hits bit for bit (object, triangle,
t), with its ties, on every kind of shape, transformed shapes, planes, meshes and rays
through the meshes' shared edges."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from test_ray_engine import SHAPES, TILT, box, icosphere, mesh, plane, random_rays, sphere

from spectral.rays import RayEngine
from spectral.rays import kernels as K
from spectral.scene.shapes import Rectangle

pytest.importorskip("numba")


@functools.cache
def _driver():
    """The lanes' driver, compiled once per process (numba's cache keeps it between runs)."""
    from numba import njit

    @njit(cache=True)
    def run(R, lo, order, tables, out_t, out_k, out_p, lit):
        prim_object, prim_id, tri, shapes, kinds = tables
        scratch = np.empty(R.shape[1])
        width = 256
        G = np.empty((7, width))
        for s in range(0, R.shape[1], width):
            n = min(width, R.shape[1] - s)
            G[:, :n] = R[:, s : s + n]
            t, k, p = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64)
            K.lanes_nearest(n, G, lo, order, prim_object, prim_id, tri, shapes, kinds, t, k, p,
                            scratch)  # fmt: skip
            out_t[s : s + n], out_k[s : s + n], out_p[s : s + n] = t, k, p
            free = np.ones(n)
            K.lanes_occluded(n, G, 6, lo, order, prim_object, prim_id, tri, shapes, kinds,
                             free, scratch)  # fmt: skip
            lit[s : s + n] = free

    return run


def lanes(objects, o, d, lo, reach):
    """The lanes' nearest hits (object, t, triangle) and which rays reach ``reach``
    unblocked, of rays o, d, in waves of 256."""
    run = _driver()
    engine = RayEngine(objects)
    (_, _, _, _, prim_object, prim_id, tri, shapes, kinds, planes, _) = engine.bvh_tables()
    order = K.lane_order(prim_object, prim_id, planes)
    n = len(o)
    R = np.ascontiguousarray(np.vstack([o.T, d.T, np.broadcast_to(reach, n)[None]]))
    out = np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n)
    run(R, lo, order, (prim_object, prim_id, tri, shapes, kinds), *out)
    return engine, out


def assert_walks_agree(objects, o, d, lo=1e-9, reach=np.inf, min_hits=0.2):
    reach = np.broadcast_to(np.asarray(reach, dtype=float), len(o))
    engine, (t, k, p, lit) = lanes(objects, o, d, lo, reach)
    obj, t_bvh, prim = engine.intersect(o, d, lo)
    np.testing.assert_array_equal(k, obj)
    np.testing.assert_array_equal(p, prim)
    np.testing.assert_array_equal(t, t_bvh)  # bit for bit: the same tests, in any order
    np.testing.assert_array_equal(lit == 0, engine.occluded(o, d, lo, reach))
    assert np.mean(obj >= 0) >= min_hits
    return obj


@pytest.mark.parametrize("kind", SHAPES)
def test_each_shape_kind_in_lanes_is_the_bvh_walk(kind):
    o, d = random_rays(3000, np.zeros((1, 3)))
    assert_walks_agree(SHAPES[kind](), o, d, min_hits=0.05)
    # shadow rays: a reach before and beyond the hits
    reach = np.random.default_rng(1).uniform(0.5, 8.0, len(o))
    assert_walks_agree(SHAPES[kind](), o, d, lo=0.0, reach=reach, min_hits=0.05)


def test_a_mixed_scene_in_lanes_keeps_the_ties_to_the_lower_object_and_triangle():
    """A floor plane with a rectangle lying in it (equal t: the lower object), spheres,
    turned boxes and two coincident meshes (equal t: the lower object, and within a mesh
    rays through its triangles' shared edges: the lower triangle)."""
    rng = np.random.default_rng(11)
    floor = Rectangle(0, "tile", np.eye(4), np.array([0.0, -1, 0]), np.array([0.0, 1, 0]),
                      np.array([1.0, 0, 0]), np.array([0.0, 0, 1]), (1.0, 1.0))  # fmt: skip
    objects = [plane((0, -1, 0), (0, 1, 0)), floor, sphere((0, 0, 0), 0.5)]
    objects.append(box(m=TILT))
    tm = icosphere(1, 1.4)
    objects += [mesh(tm), mesh(tm)]
    o, d = random_rays(4000, np.array([[0, -1, 0], [0, 0, 0]], float))
    # rays from outside through the midpoints of the mesh's edges
    edges = tm.vertices[tm.edges_unique].mean(axis=1)
    start = edges * 3.0 + rng.normal(0, 0.01, edges.shape)
    through = edges - start
    through /= np.linalg.norm(through, axis=1, keepdims=True)
    o, d = np.vstack([o, start]), np.vstack([d, through])
    obj = assert_walks_agree(objects, o, d, min_hits=0.4)
    assert np.any(obj == 0) and not np.any(obj == 1)  # the plane, not the tile in it
    assert np.any(obj == 4) and not np.any(obj == 5)  # the first of the coincident meshes


def test_rays_in_lanes_from_the_cornell_boxs_surfaces():
    """The example Cornell box (meshes and the light's rectangle), the rays a path's
    bounces cast: from points on its walls and blocks, and shadow rays to the light."""
    import spectral as sp

    s = sp.load_scene(sp.example_scene_path("cornell_box"))
    assert len(RayEngine(s.objects).bvh_tables()[4]) <= K.LANE_PRIMS
    rng = np.random.default_rng(2)
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([0.556, 0.549, 0.559])
    o = lo + (hi - lo) * rng.uniform(0.01, 0.99, (3000, 3))
    o[:1000, 1] = 0.0  # on the floor
    d = rng.normal(size=(3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert_walks_agree(s.objects, o, d, min_hits=0.6)  # its front is open
    light = np.array([0.278, 0.548, 0.279])
    w = light - o
    reach = np.linalg.norm(w, axis=1)
    assert_walks_agree(s.objects, o, w / reach[:, None], lo=0.0, reach=reach * (1 - 1e-7),
                       min_hits=0.6)  # fmt: skip


def test_the_script_prints_both_ways_per_primitive_count():
    import contextlib
    import io
    import re
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
    import exp_lanes

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = exp_lanes.main(["--rays", "3000", "--repeat", "1", "--counts", "31,40"])
    text = out.getvalue()
    assert status == 0, text
    rows = re.findall(r"^\s+(\d+) \| +([\d.]+) · +([\d.]+) \(([\d.]+)x\) \| +([\d.]+) · +([\d.]+)",
                      text, re.M)  # fmt: skip
    assert [int(r[0]) for r in rows] == [31, 40]
    assert all(float(x) > 0 for r in rows for x in r[1:])

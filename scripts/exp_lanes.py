"""Where rays in lanes stop paying: a path's bounce and shadow rays on the Cornell box with
more and more small triangles in it, tested against every primitive in lanes
(:func:`spectral.rays.kernels.lanes_nearest`, ``lanes_occluded``) and walked through the
BVH a ray at a time (``nearest_hit``, ``any_hit``), on one thread.

The rays are what a path casts from a surface it hit: cosine-distributed bounces, and
shadow rays to random points on the light (:func:`rays`).
Every ray is traced once per timing (a branch predictor that has seen the same rays before
would flatter the walk), best of ``--repeat``. Printed: ns per ray both ways and their
ratio per primitive count, with the date, machine and load; the crossover is where
:data:`spectral.rays.kernels.LANE_PRIMS` belongs.

    .venv/bin/python scripts/exp_lanes.py [--rays 262144] [--repeat 3] [--counts 31,64,128]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
if str(REPO / "scripts") not in sys.path:
    sys.path.insert(0, str(REPO / "scripts"))

from bench_fluorescence import load, machine  # noqa: E402  (the machine line, the load)

BOX_LO, BOX_HI = np.array([0.0, 0.0, 0.0]), np.array([0.556, 0.549, 0.559])
LIGHT = (np.array([0.213, 0.548, 0.227]), np.array([0.343, 0.548, 0.332]))  # its corners
WAVE = 1024


def clutter(n: int, seed: int = 3):
    """A mesh of ``n`` small random triangles inside the box (a trimesh)."""
    import trimesh

    rng = np.random.default_rng(seed)
    centres = BOX_LO + (BOX_HI - BOX_LO) * rng.uniform(0.1, 0.9, (n, 3))
    corners = centres[:, None, :] + rng.normal(0, 0.03, (n, 3, 3))
    return trimesh.Trimesh(corners.reshape(-1, 3), np.arange(3 * n).reshape(n, 3), process=False)


def engine_with(extra: int):
    """The compiled ray engine of the Cornell box with ``extra`` triangles more."""
    import spectral as sp
    from spectral.rays import RayEngine
    from spectral.scene.shapes import Mesh

    objects = list(sp.load_scene(sp.example_scene_path("cornell_box")).objects)
    if extra:
        objects.append(Mesh(len(objects), "clutter", np.eye(4), clutter(extra), False))
    return RayEngine(objects, embree=False)


def rays(engine, n: int, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """(bounce rays, shadow rays) of the points ``n`` rays from random points in the box hit,
    as a path casts them: each from just above its surface, cosine-distributed about the
    side it was seen from, and to a random point on the light where that is above the
    surface; rows 0-5 origin, direction; row 6 the reach (inf for bounces)."""
    rng = np.random.default_rng(seed)
    o = BOX_LO + (BOX_HI - BOX_LO) * rng.uniform(0.01, 0.99, (2 * n, 3))
    d = rng.normal(size=(2 * n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    k, t, prim = engine.intersect(o, d, 1e-9)
    hit = (k >= 0) & (prim >= 0)  # on a triangle (the light's rectangle left out)
    o, d, t, k, prim = o[hit][:n], d[hit][:n], t[hit][:n], k[hit][:n], prim[hit][:n]
    tables = engine.bvh_tables()
    slots = {(int(a), int(b)): i for i, (a, b) in enumerate(zip(tables[4], tables[5], strict=True))}
    tri = tables[6][[slots[(int(a), int(b))] for a, b in zip(k, prim, strict=True)]]
    normal = np.cross(tri[:, 3:6], tri[:, 6:9])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    normal *= -np.sign(np.einsum("ij,ij->i", normal, d))[:, None]  # the side seen
    p = o + t[:, None] * d + normal * 1e-7
    u1, u2 = rng.random(len(p)), rng.random(len(p))
    side = np.where(np.abs(normal[:, :1]) > 0.9, [[0.0, 1, 0]], [[1.0, 0, 0]])
    e1 = np.cross(normal, side)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(normal, e1)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    w = ((r * np.cos(phi))[:, None] * e1 + (r * np.sin(phi))[:, None] * e2
         + np.sqrt(1 - u1)[:, None] * normal)  # fmt: skip
    bounce = np.vstack([p.T, w.T, np.full((1, len(p)), np.inf)])
    y = LIGHT[0] + (LIGHT[1] - LIGHT[0]) * rng.random((len(p), 3))
    to = y - p
    reach = np.linalg.norm(to, axis=1)
    to /= reach[:, None]
    up = np.einsum("ij,ij->i", to, normal) > 0  # next-event estimation skips the rest
    shadow = np.vstack([p[up].T, to[up].T, reach[up][None] * (1 - 1e-7)])
    return np.ascontiguousarray(bounce), np.ascontiguousarray(shadow)


def kernels():
    """The numba drivers: each way, nearest and occluded, over all rays."""
    from numba import njit

    from spectral.rays import kernels as K

    @njit(cache=False, error_model="numpy")
    def walk_nearest(R, tables, stack, stack_t, out):
        wide_box, wide_child, first, count, prim_object, prim_id, tri, shapes, kinds, planes = (
            tables
        )
        for j in range(R.shape[1]):
            _, t, _ = K.nearest_hit(R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], 1e-9,
                                    np.inf, wide_box, wide_child, first, count, prim_object,
                                    prim_id, tri, shapes, kinds, planes, stack,
                                    stack_t)  # fmt: skip
            out[j] = t

    @njit(cache=False, error_model="numpy")
    def walk_occluded(R, tables, stack, out):
        wide_box, wide_child, first, count, prim_object, prim_id, tri, shapes, kinds, planes = (
            tables
        )
        for j in range(R.shape[1]):
            hit = K.any_hit(R[0, j], R[1, j], R[2, j], R[3, j], R[4, j], R[5, j], 0.0, R[6, j],
                            wide_box, wide_child, first, count, prim_object, prim_id, tri,
                            shapes, kinds, planes, stack)  # fmt: skip
            out[j] = 0.0 if hit else 1.0

    @njit(cache=False, error_model="numpy")
    def wave(R, s, G):
        """Rays s … s + n − 1 of R into G (a wave, as the wave kernel gathers its rays): n."""
        n = min(G.shape[1], R.shape[1] - s)
        for r in range(G.shape[0]):
            for j in range(n):
                G[r, j] = R[r, s + j]
        return n

    @njit(cache=False, error_model="numpy")
    def lanes_nearest(R, tables, order, G, t, k, p, scratch, out):
        _, _, _, _, prim_object, prim_id, tri, shapes, kinds, _ = tables
        for s in range(0, R.shape[1], G.shape[1]):
            n = wave(R, s, G)
            K.lanes_nearest(n, G, 1e-9, order, prim_object, prim_id, tri, shapes, kinds, t, k,
                            p, scratch)  # fmt: skip
            for j in range(n):
                out[s + j] = t[j]

    @njit(cache=False, error_model="numpy")
    def lanes_occluded(R, tables, order, G, lit, scratch, out):
        _, _, _, _, prim_object, prim_id, tri, shapes, kinds, _ = tables
        for s in range(0, R.shape[1], G.shape[1]):
            n = wave(R, s, G)
            for j in range(n):
                lit[j] = 1.0
            K.lanes_occluded(n, G, 6, 0.0, order, prim_object, prim_id, tri, shapes, kinds,
                             lit, scratch)  # fmt: skip
            for j in range(n):
                out[s + j] = lit[j]

    return walk_nearest, walk_occluded, lanes_nearest, lanes_occluded


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rays", type=int, default=262144)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--counts", default="31,64,96,128,192,256,384",
                        help="primitives of the scenes (the box's 31, and more)")  # fmt: skip
    args = parser.parse_args(argv)
    from spectral.rays import kernels as K

    counts = [int(c) for c in args.counts.split(",")]
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    print(f"rays in lanes against the BVH walk, {when}: {machine()}, load {load()}; "
          f"{args.rays} bounce rays and their shadow rays, one thread, best of {args.repeat}; "
          f"LANE_PRIMS = {K.LANE_PRIMS}")  # fmt: skip
    walk_nearest, walk_occluded, lanes_nearest, lanes_occluded = kernels()
    G = np.empty((7, WAVE))
    t, lit, scratch = np.empty(WAVE), np.empty(WAVE), np.empty(WAVE)
    k, p = np.empty(WAVE, np.int64), np.empty(WAVE, np.int64)
    print(" primitives | bounce rays: walk · lanes ns/ray (lanes/walk) | shadow rays: the same")
    for count in counts:
        engine = engine_with(max(0, count - 31))
        bounce, shadow = rays(engine, args.rays)
        tables = engine.bvh_tables()
        stack, stack_t = np.empty(tables[-1], np.int32), np.empty(tables[-1])
        tables = tables[:-1]
        order = K.lane_order(tables[4], tables[5], tables[9])
        outs = [np.empty(bounce.shape[1]), np.empty(bounce.shape[1])]
        outs += [np.empty(shadow.shape[1]), np.empty(shadow.shape[1])]
        runs = {
            "walk nearest": (walk_nearest, (bounce, tables, stack, stack_t, outs[0])),
            "lanes nearest": (lanes_nearest, (bounce, tables, order, G, t, k, p, scratch, outs[1])),
            "walk occluded": (walk_occluded, (shadow, tables, stack, outs[2])),
            "lanes occluded": (lanes_occluded, (shadow, tables, order, G, lit, scratch, outs[3])),
        }
        best = dict.fromkeys(runs, np.inf)
        for _ in range(args.repeat + 1):  # the first round compiles
            for name, (run, run_args) in runs.items():
                start = time.perf_counter()
                run(*run_args)
                best[name] = min(best[name], time.perf_counter() - start)
        if not (np.array_equal(outs[0], outs[1]) and np.array_equal(outs[2], outs[3])):
            raise SystemExit(f"{count} primitives: the lanes' hits differ from the walk's")
        n = {"nearest": bounce.shape[1], "occluded": shadow.shape[1]}
        ns = {name: 1e9 * s / n[name.split()[1]] for name, s in best.items()}
        cells = [
            f"{ns[f'walk {kind}']:6.1f} · {ns[f'lanes {kind}']:6.1f} "
            f"({ns[f'lanes {kind}'] / ns[f'walk {kind}']:.2f}x)"
            for kind in ("nearest", "occluded")
        ]
        print(f" {len(order):10d} | {cells[0]} | {cells[1]}")
    print(f"load at the end {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the ray engine (spectral.rays), all measured in one run.

- Rays per second on the ColorChecker scene at 1920x1080 (24 spheres and a floor plane):
  primary rays (nearest hit) and the renderer's shadow rays towards its directional light
  (any hit), for the compiled engine and for the numpy loop over objects, and their ratio.
- Rays per second on a triangle mesh of about 1.3 M triangles (trimesh icosphere, 8
  subdivisions) seen by a 1920x1080 camera, for the engine (triangles through Embree when
  ``embreex`` is installed, settled in float64), for the numba BVH alone, for trimesh's
  caster and for embreex's own ``run()`` on one thread, all interleaved; how many rays the
  engine and the BVH alone answer differently (near-ties); both build times.
- Seconds per 1920x1080 ColorChecker frame with shadows (the spectral model's fast path),
  engine against the numpy loop.
- The kernels' first compile: a child process with an empty numba cache builds an engine and
  casts a few rays (compiling every kernel), then a second child does the same from the
  cache; and the whole ``spectral demo`` in a child with an empty cache (``--skip-demo``
  skips it).

Floors: ≥ 20 M rays/s primary and shadow on the ColorChecker scene; ≥ 10 M rays/s on the
mesh; the frame ≥ 5 x faster than with the numpy loop; the demo < 30 s with the compile.

Timing: best of ``--repeat`` runs, engine and numpy loop interleaved so a burst of load from
other processes hits both alike; wall-clock seconds, with the load average printed at the
start and end (the machine's other work slows both sides).

    .venv/bin/python scripts/bench_rays.py [--repeat N] [--skip-demo] [--skip-compile]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

PRIMARY_FLOOR = 20e6
MESH_FLOOR = 10e6
FRAME_FLOOR = 5.0
DEMO_FLOOR_S = 30.0
SIZE = (1920, 1080)
MESH_SUBDIVISIONS = 8

COMPILE_CHILD = """
import time
t0 = time.perf_counter()
import numpy as np
from spectral.scene.shapes import Plane, Sphere
from spectral.rays import RayEngine
up = np.array([0.0, 1, 0])
objects = [Sphere(0, "s", np.eye(4), np.zeros(3), 1.0), Plane(0, "p", np.eye(4), -up, up)]
engine = RayEngine(objects)
o, d = np.tile([0.0, 0, 5], (8, 1)), np.tile([0.0, 0, -1], (8, 1))
engine.intersect(o, d, 1e-9)
engine.occluded(o, d, 1e-9)
print(time.perf_counter() - t0)
"""


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def best_of(repeat: int, *funcs):
    """Best wall seconds of each function over ``repeat`` interleaved rounds."""
    best = [float("inf")] * len(funcs)
    for _ in range(repeat):
        for i, f in enumerate(funcs):
            t0 = time.perf_counter()
            f()
            best[i] = min(best[i], time.perf_counter() - t0)
    return best


def tiles(camera, rows_per_tile: int):
    """The camera's primary rays in the renderer's tiles of rows."""
    return [
        camera.rays(r0, min(camera.height_px, r0 + rows_per_tile))
        for r0 in range(0, camera.height_px, rows_per_tile)
    ]


def colorchecker_rays(repeat: int) -> dict:
    from spectral import load_scene
    from spectral.demo import example_scene_path
    from spectral.rays import NumpyEngine, RayEngine
    from spectral.renderer.film import TILE_PIXELS
    from spectral.renderer.raycast import scene_epsilon, trace
    from spectral.renderer.tables import direct_lights

    scene = load_scene(example_scene_path("colorchecker"))
    camera = scene.camera.with_resolution(*SIZE)
    eps = scene_epsilon(scene, camera)
    engine, loop = RayEngine(scene.objects), NumpyEngine(scene.objects)
    primary = tiles(camera, max(1, TILE_PIXELS // SIZE[0]))
    # The renderer's shadow rays: from each hit, offset along the normal, towards the
    # directional light, where the light is above the surface.
    (light,) = [li for li in direct_lights(scene) if li.kind == "directional"]
    shadow = []
    for o, d in primary:
        hits = trace(scene, o, d, eps)
        hit = hits.object >= 0
        start = o[hit] + hits.t[hit, None] * d[hit] + hits.normal[hit] * (10 * eps)
        lit = hits.normal[hit] @ light.direction > 0
        s = np.ascontiguousarray(start[lit])
        shadow.append((s, np.ascontiguousarray(np.broadcast_to(light.direction, s.shape))))
    n_primary = sum(len(o) for o, _ in primary)
    n_shadow = sum(len(o) for o, _ in shadow)
    engine.intersect(*primary[0], eps)  # compile or load the kernels outside the timing
    engine.occluded(*shadow[0], 0.0)

    def cast(eng, batches, any_hit):
        def run():
            for o, d in batches:
                if any_hit:
                    eng.occluded(o, d, 0.0, np.inf)
                else:
                    eng.intersect(o, d, eps, np.inf)

        return run

    p_engine, p_loop = best_of(repeat, cast(engine, primary, False), cast(loop, primary, False))
    s_engine, s_loop = best_of(repeat, cast(engine, shadow, True), cast(loop, shadow, True))
    return {
        "primary": (n_primary / p_engine, n_primary / p_loop),
        "shadow": (n_shadow / s_engine, n_shadow / s_loop),
        "counts": (n_primary, n_shadow),
    }


def mesh_rays(repeat: int) -> dict:
    import trimesh

    from spectral.rays import RayEngine
    from spectral.scene.camera import Camera
    from spectral.scene.shapes import Mesh

    tm = trimesh.creation.icosphere(subdivisions=MESH_SUBDIVISIONS, radius=1.0)
    mesh = Mesh(0, "icosphere", np.eye(4), tm, False)
    t0 = time.perf_counter()
    engine = RayEngine([mesh])  # triangles through Embree where embreex is installed
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    bvh = RayEngine([mesh], embree=False)  # the numba BVH alone
    bvh_build = time.perf_counter() - t0
    camera = Camera("perspective", np.array([0.0, 0.6, 3.2]), np.zeros(3), None, 45.0)
    o, d = camera.with_resolution(*SIZE).rays(0, SIZE[1])
    # shadow-like rays: from the hit points towards a light, any hit
    obj, t, _ = bvh.intersect(o, d, 1e-9)
    hit = obj >= 0
    light = np.array([0.3, 1.0, 0.5]) / np.linalg.norm([0.3, 1.0, 0.5])
    s = np.ascontiguousarray(o[hit] + t[hit, None] * d[hit])
    s_d = np.ascontiguousarray(np.broadcast_to(light, s.shape))
    for eng in (engine, bvh):  # compile or load the kernels, and warm up
        eng.intersect(o[:8], d[:8])
        eng.occluded(s[:8], s_d[:8], 1e-6)
    # the same answers: object and triangle, t bit for bit (near-ties counted)
    got = engine.intersect(o, d, 1e-9)
    differ = int(np.sum((got[0] != obj) | (got[2] != bvh.intersect(o, d, 1e-9)[2])))
    t_equal = bool(np.array_equal(got[1][got[0] == obj], t[got[0] == obj]))
    caster = tm.ray  # trimesh's: Embree-backed when embreex is importable
    subset = slice(0, len(o), 4)  # trimesh's wrapper is slow: a quarter of the rays
    o_sub, d_sub = np.ascontiguousarray(o[subset]), np.ascontiguousarray(d[subset])
    caster.intersects_id(o_sub[:8], d_sub[:8], multiple_hits=False)  # its own set-up
    timed = [
        lambda: engine.intersect(o, d, 1e-9),
        lambda: bvh.intersect(o, d, 1e-9),
        lambda: engine.occluded(s, s_d, 1e-6),
        lambda: bvh.occluded(s, s_d, 1e-6),
        lambda: caster.intersects_id(o_sub, d_sub, multiple_hits=False),
    ]
    embree = None
    try:  # embreex's own call, without trimesh's wrapper: float32, one thread
        from embreex import mesh_construction, rtcore_scene
    except ImportError:
        pass
    else:
        scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(scene, np.asarray(tm.triangles, dtype=np.float32))
        o32, d32 = o.astype(np.float32), d.astype(np.float32)
        scene.run(o32[:8], d32[:8], output=1)
        timed.append(lambda: scene.run(o32, d32, output=1))
    # all interleaved, so a burst of load from other processes hits each alike
    e_t, b_t, s_t, bs_t, tm_t, *embree_t = best_of(repeat, *timed)
    if embree_t:
        embree = len(o) / embree_t[0]
    return {
        "embree": embree,
        "triangles": len(tm.faces),
        "build": build,
        "bvh_build": bvh_build,
        "engine": len(o) / e_t,
        "bvh": len(o) / b_t,
        "engine_shadow": len(s) / s_t,
        "bvh_shadow": len(s) / bs_t,
        "trimesh": len(o_sub) / tm_t,
        "trimesh_kind": type(caster).__module__ + "." + type(caster).__name__,
        "hit_share": float(hit.mean()),
        "uses_embree": engine._scene is not None,
        "differ": differ,
        "t_equal": t_equal,
        "rays": len(o),
    }


def frame_times(repeat: int) -> tuple[float, float]:
    from spectral import load_scene
    from spectral.demo import example_scene_path
    from spectral.renderer.render import render

    scene = load_scene(example_scene_path("colorchecker"))
    assert scene.settings.shadows
    camera = scene.camera.with_resolution(*SIZE)

    def frame(name):
        # The numpy loop renders as the renderer did before the engine: one tile at a time.
        settings = {"SPECTRAL_BACKEND": name}
        if name == "numpy":
            settings["SPECTRAL_TILE_THREADS"] = "1"

        def run():
            os.environ.update(settings)
            try:
                render(scene, ("spectral",), camera=camera, progress=False)
            finally:
                for key in settings:
                    os.environ.pop(key)

        return run

    tiny = scene.camera.with_resolution(64, 36)
    for name in ("compiled", "numpy"):
        os.environ["SPECTRAL_BACKEND"] = name
        render(scene, ("spectral",), camera=tiny, progress=False)
        os.environ.pop("SPECTRAL_BACKEND")
    engine, loop = best_of(repeat, frame("compiled"), frame("numpy"))
    return engine, loop


def child_seconds(code_or_args: list[str], cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    env.pop("SPECTRAL_BACKEND", None)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, *code_or_args], capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        raise SystemExit(f"child {code_or_args[:2]} failed (exit {done.returncode})")
    return seconds


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, metavar="N", help="best of N")
    parser.add_argument("--skip-demo", action="store_true", help="skip the fresh-cache demo")
    parser.add_argument("--skip-compile", action="store_true", help="skip the compile timing")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    from spectral.backend import kernel_threads

    print(
        f"ray engine benchmark: {SIZE[0]}x{SIZE[1]}; best of {args.repeat}; "
        f"{os.cpu_count()} CPUs, {kernel_threads()} kernel threads; load average {load()}",
        flush=True,
    )
    ok = True
    rows = []
    if not args.skip_compile:
        with tempfile.TemporaryDirectory() as cache:
            first = child_seconds(["-c", COMPILE_CHILD], cache)
            cached = child_seconds(["-c", COMPILE_CHILD], cache)
        print(f"kernels: first process {first:.1f} s (compiling), later ones {cached:.1f} s")
        rows.append(("first compile (new process, empty cache)", f"{first:.1f} s", ""))
        rows.append(("same, kernels from the cache", f"{cached:.1f} s", ""))
    if not args.skip_demo:
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            demo = child_seconds(["-m", "spectral", "demo", "--out", out], cache)
        passed = demo < DEMO_FLOOR_S
        ok &= passed
        print(f"spectral demo with an empty kernel cache: {demo:.1f} s", flush=True)
        rows.append(("spectral demo, empty kernel cache", f"{demo:.1f} s", verdict(passed)))

    cc = colorchecker_rays(args.repeat)
    for key in ("primary", "shadow"):
        fast, slow = cc[key]
        passed = fast >= PRIMARY_FLOOR
        ok &= passed
        rows.append(
            (
                f"ColorChecker {key} rays: engine · numpy loop (ratio)",
                f"{fast / 1e6:.1f} M/s · {slow / 1e6:.2f} M/s ({fast / slow:.0f} x)",
                verdict(passed),
            )
        )
    print(f"ColorChecker: {cc['counts'][0]:,} primary, {cc['counts'][1]:,} shadow rays", flush=True)

    m = mesh_rays(args.repeat)
    passed = m["engine"] >= MESH_FLOOR
    ok &= passed
    print(
        f"mesh: {m['triangles']:,} triangles, built in {m['build']:.2f} s "
        f"({'Embree' if m['uses_embree'] else 'numba BVH'}; the numba BVH alone "
        f"{m['bvh_build']:.2f} s), {m['hit_share']:.0%} of the camera rays hit; trimesh "
        f"caster {m['trimesh_kind']}; engine vs BVH alone: {m['differ']} of {m['rays']:,} "
        f"rays differ in object or triangle, t of the rest "
        f"{'bit for bit equal' if m['t_equal'] else 'NOT equal'}",
        flush=True,
    )
    rows.append(
        (
            f"{m['triangles'] / 1e6:.1f} M-triangle mesh, camera rays: engine · numba BVH "
            "alone (ratio)",
            f"{m['engine'] / 1e6:.1f} M/s · {m['bvh'] / 1e6:.1f} M/s "
            f"({m['engine'] / m['bvh']:.1f} x)",
            verdict(passed),
        )
    )
    if m["embree"] is not None:
        rows.append(
            (
                "same mesh, embreex's own run() (float32, one thread): engine / it",
                f"{m['embree'] / 1e6:.1f} M/s ({m['engine'] / m['embree']:.2f} x)",
                "",
            )
        )
    rows.append(
        (
            "same mesh, trimesh's caster: engine / it",
            f"{m['trimesh'] / 1e6:.2f} M/s ({m['engine'] / m['trimesh']:.0f} x)",
            "",
        )
    )
    rows.append(
        (
            "mesh shadow rays (any hit): engine · numba BVH alone",
            f"{m['engine_shadow'] / 1e6:.1f} M/s · {m['bvh_shadow'] / 1e6:.1f} M/s "
            f"({m['engine_shadow'] / m['bvh_shadow']:.1f} x)",
            "",
        )
    )
    rows.append(
        ("mesh build: engine · numba BVH alone", f"{m['build']:.2f} s · {m['bvh_build']:.2f} s", "")
    )

    engine_s, loop_s = frame_times(args.repeat)
    passed = loop_s / engine_s >= FRAME_FLOOR
    ok &= passed
    rows.append(
        (
            "1920x1080 ColorChecker frame, shadows, spectral: engine · numpy loop (serial)",
            f"{engine_s:.2f} s · {loop_s:.2f} s ({loop_s / engine_s:.1f} x)",
            verdict(passed),
        )
    )

    print()
    width = max(len(r[0]) for r in rows)
    for label, figure, result in rows:
        print(f"{label:<{width}}  {figure:<34} {result}")
    print(f"load average at the end: {load()}")
    print("all floors met" if ok else "some floor NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

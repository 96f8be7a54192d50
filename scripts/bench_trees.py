"""Frame and path speed of two checkouts of the package, side by side in one run.

For a restructuring that must not slow anything down: each checkout renders, in its own
child process (``PYTHONPATH`` = the checkout, every stage compiled, its kernels compiled
before the timing), the 1920×1080 ColorChecker frame (direct integrator, the spectral
model's exact fast path) and the 256×256 Cornell box path-traced at 16 samples per pixel
with both models (``--samples``, ``--models`` change these). Rounds alternate the
checkouts' order; each figure is the best of its rounds, with the ratio (second ÷ first)
of the frame time and of the path samples per second.

    .venv/bin/python scripts/bench_trees.py BEFORE_DIR AFTER_DIR [--rounds 3]
        [--samples 16] [--models spectral,rgb]

A checkout is any directory holding ``spectral/`` (``git worktree add DIR COMMIT``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
import spectral as sp
what = sys.argv[1]
if what == "frame":
    scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    camera = scene.camera.with_resolution(1920, 1080)
    models = ("spectral",)
else:
    scene = sp.load_scene(sp.example_scene_path("cornell_box"))
    camera = scene.camera.with_resolution(256, 256).with_samples(int(sys.argv[3]))
    models = tuple(sys.argv[4].split(","))
sp.render(scene, models, camera=camera.with_resolution(64, 64), progress=False)  # compile
best = float("inf")
for _ in range(int(sys.argv[2])):
    t = time.perf_counter()
    sp.render(scene, models, camera=camera, progress=False)
    best = min(best, time.perf_counter() - t)
w, h = camera.resolution
print(json.dumps({"seconds": best, "samples_per_s": w * h * camera.samples / best}))
"""

# Every stage compiled, by the variables of either side of the backend change.
COMPILED = {
    "SPECTRAL_BACKEND": "compiled",
    "SPECTRAL_RAY_ENGINE": "numba",
    "SPECTRAL_TILE_KERNEL": "numba",
    "SPECTRAL_PATH_KERNEL": "numba",
    "COLOUR_SCIENCE__FILTER_USAGE_WARNINGS": "1",
}


def child(tree: str, what: str, repeat: int, samples: int = 16, models: str = "spectral,rgb"):
    env = {**os.environ, **COMPILED, "PYTHONPATH": tree}
    done = subprocess.run(
        [sys.executable, "-c", CHILD, what, str(repeat), str(samples), models],
        capture_output=True, text=True, env=env, cwd=tree, check=False,
    )  # fmt: skip
    if done.returncode:
        raise SystemExit(f"{tree} {what}: {done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs=2, help="the two checkouts (before, after)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeat", type=int, default=2, help="renders per child (best)")
    parser.add_argument("--samples", type=int, default=16, help="the path render's spp")
    parser.add_argument("--models", default="spectral,rgb", help="the path render's models")
    args = parser.parse_args(argv)
    trees = [os.path.abspath(t) for t in args.trees]
    print(f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} CPUs, "
          f"load {' '.join(f'{x:.2f}' for x in os.getloadavg())}")  # fmt: skip
    best: dict[tuple[int, str], dict] = {}
    for r in range(args.rounds):
        order = [0, 1] if r % 2 == 0 else [1, 0]
        for what in ("frame", "path"):
            for i in order:
                got = child(trees[i], what, args.repeat, args.samples, args.models)
                old = best.get((i, what))
                if old is None or got["seconds"] < old["seconds"]:
                    best[(i, what)] = got
    for i, tree in enumerate(trees):
        f, p = best[(i, "frame")], best[(i, "path")]
        print(f"{tree}: 1920x1080 frame {f['seconds']:.3f} s; Cornell box "
              f"256x256x{args.samples} {args.models} "
              f"{p['seconds']:.2f} s, {p['samples_per_s'] / 1e3:.0f}k samples/s")  # fmt: skip
    frame = best[(1, "frame")]["seconds"] / best[(0, "frame")]["seconds"]
    path = best[(1, "path")]["samples_per_s"] / best[(0, "path")]["samples_per_s"]
    print(f"after / before: frame time {frame:.3f}x, path samples per second {path:.3f}x")
    print(f"load at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

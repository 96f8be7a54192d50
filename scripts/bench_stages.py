"""Where a small render's time goes, stage by stage, as a command spends it.

Each scene is rendered in a child process of its own (the kernels already in numba's cache,
the colour tables in the table cache), timed stage by stage with ``time.perf_counter``:

- imports: the package and what the command line imports;
- scene: reading the scene file (``load_scene``) and sizing its camera;
- numba's set-up: importing numba and its first dispatch of a cached kernel (numba's
  runtime set up, one kernel read from the cache; the typing and lowering registries,
  which numba's own cache load would install too, are left out for cached kernels:
  :mod:`spectral.backend`), which every process that runs a compiled kernel pays once;
- kernel loads: the render's kernels read from numba's cache and their modules imported
  (the first render's time outside its tiles, less the second's; it holds the first
  render's share of the preparation that a second render of the same scene finds made);
- preparation: the second render's time outside its tiles (the ray engine, the film; the
  scene's tables are kept per scene);
- tiles: the second render's tile loop (tracing and shading);
- EXR: writing the image (``save_render``).

Each stage is printed with its share of the whole (their sum, the command's own work), and
marked where it is more than a tenth of it. Printed with the date, the machine and its
load; best of ``--repeat`` children per scene.

    .venv/bin/python scripts/bench_stages.py [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

from bench_command import compile_bytecode

SCENES = {
    "colorchecker 640x480, direct": ("colorchecker", (640, 480), 1),
    "cornell_box 64x64, 16 spp, path": ("cornell_box", (64, 64), 16),
}
"""Small renders that run on the compiled backend (above their integrators' numpy_sooner)."""

STAGES = ("imports", "scene", "numba set-up", "kernel loads", "preparation", "tiles", "EXR")

CHILD = r"""
import json, os, sys, tempfile, time
clock = time.perf_counter
t = {}
start = clock()
import numpy
import spectral as sp
import spectral.cli.render  # what `spectral render` imports
from spectral.outputs import save_render
t["imports"] = clock() - start
name, width, height, samples = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
mark = clock()
scene = sp.load_scene(name)
camera = scene.camera.with_resolution(width, height).with_samples(samples)
t["scene"] = clock() - mark
mark = clock()
from spectral.rays.kernels import _half_area  # imports numba
_half_area(0.0, 0.0, 0.0, 1.0, 1.0, 1.0)  # numba's set-up: its runtime, a kernel from its cache
t["numba set-up"] = clock() - mark
import spectral.renderer.render as R
in_tiles = [0.0]
tile_loop = R.render_tiles
def timed(*args, **kwargs):
    began = clock()
    tile_loop(*args, **kwargs)
    in_tiles[0] += clock() - began
R.render_tiles = timed
walls = []
for _ in range(2):
    in_tiles[0] = 0.0
    mark = clock()
    result = sp.render(scene, ("spectral",), camera=camera, progress=False)
    walls.append((clock() - mark, in_tiles[0]))
(first, first_tiles), (second, second_tiles) = walls
t["kernel loads"] = max(0.0, (first - first_tiles) - (second - second_tiles))
t["preparation"] = second - second_tiles
t["tiles"] = second_tiles
with tempfile.TemporaryDirectory() as folder:
    mark = clock()
    save_render(result, __import__("pathlib").Path(folder) / "x.exr")
    t["EXR"] = clock() - mark
print(json.dumps(t))
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, metavar="N", help="best of N")
    args = parser.parse_args(argv)
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    print(
        f"render stages, {time.strftime('%Y-%m-%d %H:%M %Z')}: {platform.machine()}, "
        f"{os.cpu_count()} CPUs, load average {load}; best of {args.repeat} children each"
    )
    env = dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    compile_bytecode()
    for label, (name, (width, height), samples) in SCENES.items():
        argv_child = [sys.executable, "-c", CHILD, name, str(width), str(height), str(samples)]
        subprocess.run(argv_child, env=env, check=True, capture_output=True)  # fills caches
        runs = []
        for _ in range(args.repeat):
            done = subprocess.run(argv_child, env=env, check=True, capture_output=True)
            runs.append(json.loads(done.stdout.decode().strip().splitlines()[-1]))
        best = {stage: min(run[stage] for run in runs) for stage in STAGES}
        whole = sum(best.values())
        print(f"\n{label}: {whole:.3f} s in all")
        for stage in STAGES:
            share = best[stage] / whole
            flag = "  (more than a tenth)" if share > 0.1 and stage != "tiles" else ""
            print(f"  {stage:<14}{best[stage]:8.3f} s {share:7.1%}{flag}")
    print(f"\nload average at the end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

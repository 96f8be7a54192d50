"""The path kernel's two forms side by side on the same paths: one path at a time per
core (:func:`spectral.renderer.path_kernel.path_kernel`) and the fast path for diffuse
scenes, paths in waves of lanes (:func:`spectral.renderer.wave_kernel.wave_kernel`).

It renders the example Cornell box with the per-path kernel once, keeping the kernel's
own inputs (camera rays, sample ids, tables), checks that the scene is one the wave form
takes (:func:`spectral.renderer.path_compiled.wave_fits`; exit status 2 where not), then
traces those paths with both forms, for ``--rounds`` interleaved rounds on one thread and
on two (half the rays each). Prints the date, machine and load, the largest difference
between the two images and the times.

    .venv/bin/python scripts/exp_wavefront.py [--resolution 128x128] [--samples 16]
        [--max-depth 8] [--lanes 1024] [--rounds 3] [--step 5]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

import spectral as sp
from spectral.renderer import path_compiled as PC
from spectral.renderer import path_kernel as PK
from spectral.renderer.sampler import SOBOL
from spectral.renderer.wave_kernel import wave_kernel, wave_scratch
from spectral.spectra.spectrum import WavelengthGrid


def kernel_inputs(scene: sp.Scene) -> tuple:
    """The path kernel's inputs for a render of ``scene``: its pieces' rays joined."""
    pieces = []
    kernel = PK.path_kernel

    class Keep:  # the kernel, keeping a copy of its inputs
        def __call__(self, *args):
            pieces.append(tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
            return kernel(*args)

        def __getattr__(self, name):
            return getattr(kernel, name)

    fits = PC.wave_fits
    PK.path_kernel, PC.wave_fits = Keep(), lambda scene: False  # the per-path kernel's inputs
    try:
        sp.render(scene, ("spectral",), progress=False)
    finally:
        PK.path_kernel, PC.wave_fits = kernel, fits
    first = list(pieces[0])
    per_pixel = first[10]
    for i in (0, 1, 2):
        first[i] = np.concatenate([p[i] for p in pieces])
    n = len(first[0])
    first[9] = np.zeros((n // per_pixel, pieces[0][9].shape[1]))
    first[13], first[14] = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.bool_)
    return tuple(first)


def run_path(args: tuple, s: int, e: int) -> np.ndarray:
    """The path kernel on rays s:e of its inputs ``args``: their rows."""
    per_pixel, mat, prm = args[10], args[5], args[8]
    rows = np.zeros(((e - s) // per_pixel, args[9].shape[1]))
    scratch = PK.path_scratch(rows, mat, prm)
    head = (args[0][s:e], args[1][s:e], args[2][s:e], *args[3:9], rows, per_pixel)
    first = (np.empty(e - s, dtype=np.int64), np.empty(e - s, dtype=np.bool_))
    PK.path_kernel(*head, args[11], args[12], *first, args[15], args[16], *scratch)
    return rows


def run_wave(args: tuple, s: int, e: int, lanes: int) -> np.ndarray:
    """The wave form on rays s:e of the per-path kernel's inputs ``args``: their rows."""
    per_pixel, prm = args[10], args[8]
    rows = np.zeros(((e - s) // per_pixel, args[9].shape[1]))
    first = (np.empty(e - s, dtype=np.int64), np.empty(e - s, dtype=np.bool_))
    independent = None if prm.sampler == SOBOL else True
    wave_kernel(args[0][s:e], args[1][s:e], args[2][s:e], *args[3:9], rows, per_pixel,
                args[11], args[12], *first, independent, None, PC.lanes_order(args[3]),
                *wave_scratch(rows.shape[1], prm.stack_size, lanes))  # fmt: skip
    return rows


def main(argv: list[str] | None = None) -> int:
    before = os.environ.get("SPECTRAL_BACKEND")
    os.environ.setdefault("SPECTRAL_BACKEND", "compiled")  # the path kernel, however small
    try:
        return _main(argv)
    finally:  # in-process callers (tests) keep their environment
        if before is None:
            os.environ.pop("SPECTRAL_BACKEND", None)


def _main(argv: list[str] | None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", default="128x128", metavar="WxH")
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--max-depth", type=int, default=8)
    parser.add_argument("--lanes", type=int, default=1024)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--step", type=int, default=5, help="the grid's band width, nm")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    grid = WavelengthGrid(400, 700, args.step)
    scene = sp.load_scene(sp.example_scene_path("cornell_box"), grid=grid)
    scene = replace(scene, settings=replace(scene.settings, max_depth=args.max_depth))
    scene = replace(scene, camera=scene.camera.with_resolution(width, height)
                    .with_samples(args.samples))  # fmt: skip
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    print(f"{stamp}, {platform.machine()}, {os.cpu_count()} CPUs, load average {load}")
    if not PC.wave_fits(scene):
        print("exp_wavefront: the scene is not one the wave form takes (wave_fits)")
        return 2
    inputs = kernel_inputs(scene)
    n, per_pixel = len(inputs[0]), inputs[10]
    print(f"Cornell box {width}x{height}, {args.samples} spp, max_depth {args.max_depth}, "
          f"{grid.count} bands: {n} paths; waves of {args.lanes} lanes")  # fmt: skip
    want, got = run_path(inputs, 0, n), run_wave(inputs, 0, n, args.lanes)  # (compiled here)
    diff = float(np.abs(got - want).max() / np.abs(want).max())
    print(f"largest difference, wave against per-path form: {diff:.2g} of the brightest row")
    half = n // 2 // per_pixel * per_pixel
    pool = ThreadPoolExecutor(2)
    best = {key: math.inf for key in ("path 1", "wave 1", "path 2", "wave 2")}
    forms = [("path", lambda s, e: run_path(inputs, s, e)),
             ("wave", lambda s, e: run_wave(inputs, s, e, args.lanes))]  # fmt: skip
    for r in range(args.rounds):
        for key, run in forms if r % 2 == 0 else forms[::-1]:
            t0 = time.perf_counter()
            run(0, n)
            best[key + " 1"] = min(best[key + " 1"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            list(pool.map(lambda se, run=run: run(*se), [(0, half), (half, n)]))
            best[key + " 2"] = min(best[key + " 2"], time.perf_counter() - t0)
    for threads in (1, 2):
        a, b = best[f"path {threads}"], best[f"wave {threads}"]
        print(f"{threads} thread{'s' if threads > 1 else ''}: per-path form {a * 1e3:.1f} ms "
              f"({n / a / 1e6:.2f} M paths/s), wave {b * 1e3:.1f} ms: {a / b:.2f}x "
              f"(best of {args.rounds} interleaved rounds)")  # fmt: skip
    print("load average at the end " + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of the ray-cast renderer on the example scenes, all measured in one run.

Seconds per frame (default 1920x1080, the scene's camera at that resolution) for the RGB model
alone, the spectral model's exact fast path alone at 5 nm and at 1 nm, and its per-wavelength
reference path at 5 nm; their ratios; and the peak memory (RSS) of a 3840x2160, 1 nm spectral
render without a spectral EXR (``keep_spectra=False``), each in a child process.

Floors: fast spectral <= 1.3 x the RGB model's time per frame (at 5 nm and at 1 nm);
peak RSS of the 4K, 1 nm render < 2 GB.

Timing: every configuration is rendered once at a tiny resolution first (imports, observer
tables, caches), then the configurations of a scene are interleaved ``--repeat`` times and the
best time of each is kept, so a burst of load from other processes hits them alike.

Memory: on Linux a child's ``ru_maxrss`` starts from its parent's resident size at the fork
(the exec keeps the high-water mark), so the 4K children run first, from a parent that has
imported nothing but the standard library (about 10 MB). The figure per scene is that
child's own (``os.wait4``); the overall one is ``getrusage(RUSAGE_CHILDREN).ru_maxrss``.

    .venv/bin/python scripts/bench_render.py [--scenes NAME ...] [--resolution WxH]
                                             [--repeat N] [--skip-4k]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

RGB_FLOOR = 1.3
RSS_FLOOR_BYTES = 2 * 10**9
UHD = (3840, 2160)
WARM_UP = (64, 36)

# Runs in a child: the 4K, 1 nm spectral render of one scene; prints one JSON line.
CHILD = """
import json, resource, sys, time
from spectral import WavelengthGrid, load_scene
from spectral.demo import example_scene_path
from spectral.renderer.direct import render

name, width, height = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
scene = load_scene(example_scene_path(name), grid=WavelengthGrid(400, 700, 1))
camera = scene.camera.with_resolution(width, height)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
render(scene, models=("spectral",), keep_spectra=False, camera=camera, progress=False)
seconds = time.perf_counter() - t0
print(json.dumps({"seconds": seconds, "before_kib": before, "bands": scene.grid.count}))
"""

NAMES = "from spectral.demo import example_scene_names; print(*example_scene_names())"


def child_env() -> dict[str, str]:
    return dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")


def resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, found {text!r}") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"expected a positive resolution, found {text!r}")
    return w, h


def mb(kib: float) -> str:
    return f"{kib * 1024 / 1e6:,.0f} MB"


def run_4k(names: list[str]) -> tuple[dict[str, dict], int]:
    """Each scene's 4K child: (its JSON report + its own peak RSS, KiB); and the overall
    RUSAGE_CHILDREN peak, KiB."""
    rows = {}
    for name in names:
        cmd = [sys.executable, "-c", CHILD, name, str(UHD[0]), str(UHD[1])]
        with tempfile.TemporaryFile() as err_file:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=err_file,
                env=child_env(),
            )
            # Read its output to the end, then reap it ourselves: wait4 gives this child's
            # own rusage (subprocess's wait would discard it).
            out = proc.stdout.read()
            proc.stdout.close()
            _, status, usage = os.wait4(proc.pid, 0)
            proc.returncode = os.waitstatus_to_exitcode(status)
            err_file.seek(0)
            err = err_file.read()
        if proc.returncode != 0:
            sys.stderr.write(err.decode(errors="replace"))
            raise SystemExit(f"the 4K render of {name} failed (exit {proc.returncode})")
        report = json.loads(out.decode().strip().splitlines()[-1])
        report["peak_kib"] = usage.ru_maxrss
        rows[name] = report
    return rows, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss


def scene_names() -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", NAMES], capture_output=True, text=True, env=child_env()
    )
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        raise SystemExit("cannot list the example scenes")
    return done.stdout.split()


def bench_frames(names: list[str], size: tuple[int, int], repeat: int) -> dict[str, dict]:
    """Best seconds per frame of each configuration on each scene."""
    from spectral import WavelengthGrid, load_scene
    from spectral.demo import example_scene_path
    from spectral.renderer.direct import render

    results = {}
    for name in names:
        path = example_scene_path(name)
        scene5 = load_scene(path)
        scene1 = load_scene(path, grid=WavelengthGrid(400, 700, 1))
        configs = {
            "rgb": (scene5, {"models": ("rgb",)}),
            "fast5": (scene5, {"models": ("spectral",)}),
            "fast1": (scene1, {"models": ("spectral",)}),
            "ref5": (scene5, {"models": ("spectral",), "path": "reference"}),
        }
        camera = scene5.camera.with_resolution(*size)
        tiny = scene5.camera.with_resolution(*WARM_UP)
        for scene, kwargs in configs.values():
            render(scene, camera=tiny, progress=False, **kwargs)
        best = dict.fromkeys(configs, float("inf"))
        for _ in range(repeat):
            for key, (scene, kwargs) in configs.items():
                t0 = time.perf_counter()
                render(scene, camera=camera, progress=False, **kwargs)
                best[key] = min(best[key], time.perf_counter() - t0)
        best["objects"] = len(scene5.objects)
        best["lights"] = len(scene5.lights)
        best["shadows"] = scene5.settings.shadows
        results[name] = best
        print(
            f"  {name}: rgb {best['rgb']:.2f} s, fast 5 nm {best['fast5']:.2f} s, "
            f"fast 1 nm {best['fast1']:.2f} s, per-λ 5 nm {best['ref5']:.2f} s",
            flush=True,
        )
    return results


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", metavar="NAME", help="default: all examples")
    parser.add_argument("--resolution", type=resolution, default=(1920, 1080), metavar="WxH")
    parser.add_argument("--repeat", type=int, default=1, metavar="N", help="best of N")
    parser.add_argument("--skip-4k", action="store_true", help="skip the 4K memory renders")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    names = args.scenes or scene_names()
    w, h = args.resolution
    print(
        f"spectral renderer benchmark: scenes {', '.join(names)}; {w}x{h}; best of "
        f"{args.repeat}; {os.cpu_count()} CPUs, load average "
        f"{' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    ok = True

    # 1. Memory first, while this process is small (see the module docstring).
    memory = None
    if not args.skip_4k:
        print(f"4K memory: {UHD[0]}x{UHD[1]}, 1 nm, spectral fast path, no spectral EXR ...")
        memory, overall_kib = run_4k(names)

    # 2. Time per frame.
    print("timing ...", flush=True)
    frames = bench_frames(names, args.resolution, args.repeat)

    print()
    print(f"Seconds per frame at {w}x{h} (best of {args.repeat})")
    header = (
        f"{'scene':<14} {'obj':>3} {'lights':>6} {'rgb':>7} {'fast 5nm':>8} {'fast 1nm':>8} "
        f"{'per-λ 5nm':>9} │ {'fast5/rgb':>9} {'fast1/rgb':>9} {'per-λ/fast':>10}"
    )
    print(header)
    print("─" * len(header))
    totals = dict.fromkeys(("rgb", "fast5", "fast1", "ref5"), 0.0)
    for name, r in frames.items():
        for key in totals:
            totals[key] += r[key]
        print(
            f"{name:<14} {r['objects']:>3} {r['lights']:>6} {r['rgb']:7.2f} {r['fast5']:8.2f} "
            f"{r['fast1']:8.2f} {r['ref5']:9.2f} │ {r['fast5'] / r['rgb']:9.2f} "
            f"{r['fast1'] / r['rgb']:9.2f} {r['ref5'] / r['fast5']:10.2f}"
        )
    if len(frames) > 1:
        t = totals
        print("─" * len(header))
        print(
            f"{'all scenes':<14} {'':>3} {'':>6} {t['rgb']:7.2f} {t['fast5']:8.2f} "
            f"{t['fast1']:8.2f} {t['ref5']:9.2f} │ {t['fast5'] / t['rgb']:9.2f} "
            f"{t['fast1'] / t['rgb']:9.2f} {t['ref5'] / t['fast5']:10.2f}"
        )

    if memory is not None:
        print()
        print(
            f"Peak RSS, {UHD[0]}x{UHD[1]}, 1 nm ({next(iter(memory.values()))['bands']} bands), "
            "spectral fast path, keep_spectra=False (child process)"
        )
        mheader = f"{'scene':<14} {'peak RSS':>10} {'after load':>10} {'render s':>9}"
        print(mheader)
        print("─" * len(mheader))
        for name, m in memory.items():
            print(
                f"{name:<14} {mb(m['peak_kib']):>10} {mb(m['before_kib']):>10} {m['seconds']:9.2f}"
            )
        print(f"RUSAGE_CHILDREN ru_maxrss over every child: {mb(overall_kib)}")

    print()
    print("Floors")
    worst5 = max(r["fast5"] / r["rgb"] for r in frames.values())
    worst1 = max(r["fast1"] / r["rgb"] for r in frames.values())
    for label, worst in (("5 nm", worst5), ("1 nm", worst1)):
        passed = worst <= RGB_FLOOR
        ok &= passed
        print(
            f"  fast spectral {label} <= {RGB_FLOOR} x RGB per frame: worst scene "
            f"{worst:.2f} x  {verdict(passed)}"
        )
    if memory is None:
        print("  4K 1 nm peak RSS < 2 GB: skipped (--skip-4k)")
    else:
        peak = max(overall_kib, *(m["peak_kib"] for m in memory.values())) * 1024
        passed = peak < RSS_FLOOR_BYTES
        ok &= passed
        print(
            f"  4K 1 nm peak RSS < {RSS_FLOOR_BYTES / 1e9:g} GB: {peak / 1e6:,.0f} MB  "
            f"{verdict(passed)}"
        )
    print("all floors met" if ok else "some floor NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

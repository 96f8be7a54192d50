"""Benchmark of the ray-cast renderer on the example scenes, all measured in one run.

Seconds per frame (default 1920x1080, the scene's camera at that resolution) for the RGB model
alone, the spectral model's exact fast path alone at 5 nm and at 1 nm, and its per-wavelength
reference path at 5 nm; their ratios; and the peak memory (RSS) of a 3840x2160, 1 nm spectral
render without a spectral EXR (``keep_spectra=False``), each in a child process. These cover
the direct-integrator example scenes (the default ``--scenes``).

The whitted integrator: the same direct scenes rendered with ``integrator =
"whitted"`` against the direct integrator (spectral fast path, 5 nm), which they must not
cost more than (no specular materials: camera rays end at their first hit); the ``prism``
scene at 640x480, 4 samples per pixel, 5 nm, spectral and RGB frames, and the share of
camera rays that split into band groups (their first hit is dispersive glass); and the peak
RSS of the prism with dispersion at 1 nm, in children at two resolutions: beyond the images
the temporaries are bounded by the tiles, so the 4K figure is the larger child's peak plus
the difference of the arrays (``spectral.renderer.render.render_memory``), or measured outright with
``--prism-4k`` (about 40 minutes here).

Floors: fast spectral <= 1.3 x the RGB model's time per frame (at 5 nm and at 1 nm);
peak RSS of the 4K, 1 nm render < 2 GB; whitted on scenes without specular materials
<= 1.1 x direct (the same work: 10 % for noise); prism spectral frame <= 20 x its RGB frame;
4K, 1 nm prism with dispersion < 2 GB.

Timing: every configuration is rendered once at a tiny resolution first (imports, observer
tables, caches), then the configurations of a scene are interleaved ``--repeat`` times and the
best time of each is kept, so a burst of load from other processes hits them alike.

Memory: on Linux a child's ``ru_maxrss`` starts from its parent's resident size at the fork
(the exec keeps the high-water mark), so the 4K children run first, from a parent that has
imported nothing but the standard library (about 10 MB). The figure per scene is that
child's own (``os.wait4``); the overall one is ``getrusage(RUSAGE_CHILDREN).ru_maxrss``.

    .venv/bin/python scripts/bench_render.py [--scenes NAME ...] [--resolution WxH]
                                             [--repeat N] [--skip-4k] [--skip-whitted]
                                             [--prism-4k]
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
WHITTED_FLOOR = 1.1
PRISM = "prism"
PRISM_SIZE = (640, 480)
PRISM_SAMPLES = 4
PRISM_FLOOR = 20.0
PRISM_MEMORY_SIZES = ((160, 120), (320, 240))

# Runs in a child: the 4K, 1 nm spectral render of one scene; prints one JSON line.
CHILD = """
import json, resource, sys, time
from spectral import WavelengthGrid, load_scene
from spectral.demo import example_scene_path
from spectral.renderer.render import render

name, width, height = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
samples = int(sys.argv[4]) if len(sys.argv) > 4 else 1
scene = load_scene(example_scene_path(name), grid=WavelengthGrid(400, 700, 1))
camera = scene.camera.with_resolution(width, height).with_samples(samples)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = time.perf_counter()
render(scene, models=("spectral",), keep_spectra=False, camera=camera, progress=False)
seconds = time.perf_counter() - t0
print(json.dumps({"seconds": seconds, "before_kib": before, "bands": scene.grid.count}))
"""

NAMES = """
from spectral import example_scene_names, load_scene
print(*[n for n in example_scene_names() if load_scene(n).settings.integrator == "direct"])
"""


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


def run_4k(
    names: list[str], size: tuple[int, int] = UHD, samples: int = 1
) -> tuple[dict[str, dict], int]:
    """Each scene's 4K (or ``size``) 1 nm child: (its JSON report + its own peak RSS, KiB);
    and the overall RUSAGE_CHILDREN peak, KiB."""
    rows = {}
    for name in names:
        cmd = [sys.executable, "-c", CHILD, name, str(size[0]), str(size[1]), str(samples)]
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
    from spectral.renderer.render import render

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


def bench_whitted(names: list[str], size: tuple[int, int], repeat: int) -> dict[str, dict]:
    """Best seconds per frame of the direct scenes, spectral fast path at 5 nm, with the
    direct integrator and with the whitted one."""
    from dataclasses import replace

    from spectral import load_scene
    from spectral.demo import example_scene_path
    from spectral.renderer.render import render

    results = {}
    for name in names:
        direct = load_scene(example_scene_path(name))
        whitted = replace(direct, settings=replace(direct.settings, integrator="whitted"))
        camera = direct.camera.with_resolution(*size)
        tiny = direct.camera.with_resolution(*WARM_UP)
        configs = {"direct": direct, "whitted": whitted}
        for scene in configs.values():
            render(scene, ("spectral",), camera=tiny, progress=False)
        best = dict.fromkeys(configs, float("inf"))
        for _ in range(repeat):
            for key, scene in configs.items():
                t0 = time.perf_counter()
                render(scene, ("spectral",), camera=camera, progress=False)
                best[key] = min(best[key], time.perf_counter() - t0)
        results[name] = best
        print(f"  {name}: direct {best['direct']:.2f} s, whitted {best['whitted']:.2f} s")
    return results


def split_share(scene, camera) -> float:
    """Share of the camera's sample rays whose first hit is dispersive glass (where the
    spectral model splits them into band groups)."""
    import numpy as np

    from spectral.renderer.film import Film
    from spectral.renderer.raycast import scene_epsilon, trace

    wavelengths = scene.grid.wavelengths
    dispersive = np.array(
        [m.kind == "dielectric" and m.ior.dispersive(wavelengths) for m in scene.materials]
    )
    material = np.array([obj.material for obj in scene.objects])
    eps = scene_epsilon(scene, camera)
    split = total = 0
    for p0, p1 in Film(camera, ("rgb",)).tiles():
        hits = trace(scene, *camera.sample_rays(p0, p1), eps)
        hit = hits.object >= 0
        split += int(dispersive[material[hits.object[hit]]].sum())
        total += hits.object.size
    return split / total


def bench_prism(repeat: int) -> dict:
    """The prism scene at PRISM_SIZE, PRISM_SAMPLES per pixel, 5 nm: best seconds per frame
    of the spectral and the RGB model, and the share of camera rays that split."""
    from spectral import load_scene
    from spectral.demo import example_scene_path
    from spectral.renderer.render import render

    scene = load_scene(example_scene_path(PRISM))
    camera = scene.camera.with_resolution(*PRISM_SIZE).with_samples(PRISM_SAMPLES)
    for model in ("spectral", "rgb"):
        render(scene, (model,), camera=camera.with_resolution(*WARM_UP), progress=False)
    best = {"spectral": float("inf"), "rgb": float("inf")}
    for _ in range(repeat):
        for model in best:
            t0 = time.perf_counter()
            render(scene, (model,), camera=camera, progress=False)
            best[model] = min(best[model], time.perf_counter() - t0)
    best["split_share"] = split_share(scene, camera)
    print(
        f"  {PRISM}: spectral {best['spectral']:.2f} s, rgb {best['rgb']:.2f} s, "
        f"{100 * best['split_share']:.1f} % of camera rays split"
    )
    return best


def prism_4k_estimate(memory: dict[str, dict]) -> tuple[int, str]:
    """(bytes, how): the 4K, 1 nm prism's peak from the children's: the largest child's peak
    plus the arrays a 4K frame holds beyond that child's (temporaries are per tile)."""
    from spectral.renderer.render import render_memory

    (w, h), report = max(memory.items(), key=lambda item: item[0][0] * item[0][1])
    arrays = render_memory(*UHD, report["bands"], ("spectral",)).arrays
    arrays -= render_memory(w, h, report["bands"], ("spectral",)).arrays
    return report["peak_kib"] * 1024 + arrays, f"{w}x{h} child + the 4K frame's arrays"


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", metavar="NAME", help="default: all examples")
    parser.add_argument("--resolution", type=resolution, default=(1920, 1080), metavar="WxH")
    parser.add_argument("--repeat", type=int, default=1, metavar="N", help="best of N")
    parser.add_argument("--skip-4k", action="store_true", help="skip the 4K memory renders")
    parser.add_argument(
        "--skip-whitted", action="store_true", help="skip the whitted integrator's figures"
    )
    parser.add_argument(
        "--prism-4k", action="store_true", help="render the 4K, 1 nm prism outright (slow)"
    )
    args = parser.parse_args()
    # The compiled ray engine even for the tiny warm-up renders (on an empty numba cache they
    # would run on numpy, and the first timed frame would pay the compile); children inherit it.
    os.environ.setdefault("SPECTRAL_BACKEND", "compiled")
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
    prism_memory = None
    if not args.skip_whitted:
        sizes = (UHD,) if args.prism_4k else PRISM_MEMORY_SIZES
        print(f"prism memory: 1 nm, with dispersion, at {', '.join(f'{w}x{h}' for w, h in sizes)}")
        prism_memory = {size: run_4k([PRISM], size)[0][PRISM] for size in sizes}

    # 2. Time per frame.
    print("timing ...", flush=True)
    frames = bench_frames(names, args.resolution, args.repeat)
    whitted = prism = None
    if not args.skip_whitted:
        print("whitted ...", flush=True)
        whitted = bench_whitted(names, args.resolution, args.repeat)
        prism = bench_prism(args.repeat)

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

    if whitted is not None:
        print()
        print(f"Whitted integrator, spectral fast path at 5 nm, {w}x{h} (best of {args.repeat})")
        wheader = f"{'scene':<14} {'direct s':>9} {'whitted s':>9} {'whitted/direct':>14}"
        print(wheader)
        print("─" * len(wheader))
        for name, r in whitted.items():
            ratio = r["whitted"] / r["direct"]
            print(f"{name:<14} {r['direct']:9.2f} {r['whitted']:9.2f} {ratio:14.2f}")
        pw, ph = PRISM_SIZE
        print(
            f"{PRISM} at {pw}x{ph}, {PRISM_SAMPLES} samples per pixel, 5 nm: spectral "
            f"{prism['spectral']:.2f} s, RGB {prism['rgb']:.2f} s "
            f"({prism['spectral'] / prism['rgb']:.1f} x); camera rays that split "
            f"{100 * prism['split_share']:.1f} %"
        )
    if prism_memory is not None:
        for (pw, ph), m in prism_memory.items():
            print(
                f"{PRISM} at {pw}x{ph}, 1 nm, with dispersion: peak RSS {mb(m['peak_kib'])} "
                f"({m['seconds']:.1f} s)"
            )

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
    if whitted is None:
        print("  whitted floors: skipped (--skip-whitted)")
    else:
        worst = max(r["whitted"] / r["direct"] for r in whitted.values())
        passed = worst <= WHITTED_FLOOR
        ok &= passed
        print(
            f"  whitted on scenes without specular materials <= {WHITTED_FLOOR} x direct: "
            f"worst scene {worst:.2f} x  {verdict(passed)}"
        )
        ratio = prism["spectral"] / prism["rgb"]
        passed = ratio <= PRISM_FLOOR
        ok &= passed
        print(
            f"  {PRISM} spectral frame <= {PRISM_FLOOR:g} x RGB: {ratio:.1f} x  {verdict(passed)}"
        )
        if UHD in prism_memory:
            peak, how = prism_memory[UHD]["peak_kib"] * 1024, "measured"
        else:
            peak, how = prism_4k_estimate(prism_memory)
        passed = peak < RSS_FLOOR_BYTES
        ok &= passed
        print(
            f"  4K 1 nm {PRISM} with dispersion, peak RSS < {RSS_FLOOR_BYTES / 1e9:g} GB: "
            f"{peak / 1e6:,.0f} MB ({how})  {verdict(passed)}"
        )
    print("all floors met" if ok else "some floor NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

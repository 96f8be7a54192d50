"""Fluorescence benchmark: what a fluorescent bounce costs the path integrator.

The example Cornell box (its 400–700 nm, 5 nm grid: 61 bands) rendered twice by the
compiled path kernel, the spectral and RGB models on the same paths: as it is, and with
its back wall the 3M yellow Post-It (``fluorescence = "postit_yellow"``, the measured
matrix resampled to the grid). Interleaved renders, the best of ``--repeat`` each; printed
with the date, the machine and its load:

- samples per second of each box and their ratio;
- the fluorescent bounces (the frames the path integrator opens, one Nλ × Nλ product
  each) and the surface hits per sample of each box, counted by the numpy integrator on the
  same samples (it takes the same paths as the kernel);
- the extra time per fluorescent bounce: the fluorescent box's time less the plain box's
  time per hit times its hits, over its fluorescent bounces (the paths differ a little:
  the Post-It returns less light than the white wall, so paths end sooner).

    .venv/bin/python scripts/bench_fluorescence.py [--resolution WxH] [--spp N]
        [--max-depth N] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import spectral as sp

MODELS = ("spectral", "rgb")


def boxes(resolution: tuple[int, int], spp: int, max_depth: int) -> dict[str, sp.Scene]:
    """The plain Cornell box and the one whose back wall is the yellow Post-It."""
    from spectral.scene.loader import example_scenes_dir

    text = sp.example_scene_path("cornell_box").read_text(encoding="utf-8")
    out = {}
    for name in ("plain", "fluorescent"):
        data = tomllib.loads(text)
        data["settings"]["max_depth"] = max_depth
        data["camera"]["resolution"] = list(resolution)
        data["settings"]["samples"] = spp
        if name == "fluorescent":
            data["materials"].append(
                {"name": "post-it", "fluorescence": "postit_yellow", "specular": 0.0}
            )
            back = next(o for o in data["objects"] if "back_wall" in o["file"])
            back["material"] = "post-it"
        out[name] = sp.scene_from_dict(data, "cornell_box", example_scenes_dir())
    return out


def seconds(scene: sp.Scene) -> float:
    """Wall time (s) of one render of both models."""
    return sp.render(scene, MODELS, progress=False).seconds


def counts(scene: sp.Scene) -> tuple[int, int]:
    """(surface hits, fluorescent bounces) of the scene's samples, by the numpy integrator
    (the same paths as the kernel's)."""
    from spectral.renderer import path

    hits, bounces = [0], [0]
    trace, open_frame = path.trace, path.Frames.open

    def counting_trace(*args, **kwargs):
        found = trace(*args, **kwargs)
        hits[0] += int((found.object >= 0).sum())
        return found

    def counting_open(self, sink, row, *rest):
        bounces[0] += len(row)
        return open_frame(self, sink, row, *rest)

    path.trace, path.Frames.open = counting_trace, counting_open
    saved = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = "numpy"
    try:
        sp.render(scene, MODELS, progress=False)
    finally:
        path.trace, path.Frames.open = trace, open_frame
        if saved is None:
            os.environ.pop("SPECTRAL_BACKEND")
        else:
            os.environ["SPECTRAL_BACKEND"] = saved
    return hits[0], bounces[0]


def machine() -> str:
    cpuinfo = Path("/proc/cpuinfo")
    model = platform.processor() or "?"
    if cpuinfo.exists():
        names = [line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines()
                 if line.startswith("model name")]  # fmt: skip
        model = names[0] if names else model
    return f"{os.cpu_count()} CPUs ({len(os.sched_getaffinity(0))} usable), {model}"


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="64x64", metavar="WxH")
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--max-depth", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    scenes = boxes((width, height), args.spp, args.max_depth)
    samples = width * height * args.spp
    print(
        f"fluorescence benchmark, {time.strftime('%Y-%m-%d %H:%M %Z')}: the Cornell box at "
        f"{width}x{height}, {args.spp} spp, max_depth {args.max_depth}, models "
        f"{' + '.join(MODELS)}, {scenes['plain'].grid.count} bands; backend "
        f"{os.environ.get('SPECTRAL_BACKEND', 'decided per render')}\n"
        f"machine: {machine()}; load average {load()} (start)"
    )
    for scene in scenes.values():  # the first compile, and the tables' caches
        replace_camera = replace(scene.camera, resolution=(8, 8), samples=1)
        sp.render(scene, MODELS, camera=replace_camera, progress=False)
    best = {name: float("inf") for name in scenes}
    for _ in range(args.repeat):
        for name, scene in scenes.items():
            best[name] = min(best[name], seconds(scene))
    hits = {name: counts(scene) for name, scene in scenes.items()}
    rate = {name: samples / best[name] for name in scenes}
    plain_hits, _ = hits["plain"]
    fluo_hits, bounces = hits["fluorescent"]
    per_hit = best["plain"] / plain_hits
    extra = (best["fluorescent"] - per_hit * fluo_hits) / max(bounces, 1)
    print(f"\n{'box':<14}{'s (best)':>10}{'samples/s':>12}{'hits/sample':>13}"
          f"{'fluorescent bounces/sample':>28}")  # fmt: skip
    for name in scenes:
        h, b = hits[name]
        print(f"{name:<14}{best[name]:>10.3f}{rate[name]:>12,.0f}{h / samples:>13.3f}"
              f"{b / samples:>28.3f}")  # fmt: skip
    print(
        f"\nsamples/s fluorescent / plain: {rate['fluorescent'] / rate['plain']:.3f}\n"
        f"time per hit (plain box): {per_hit * 1e6:.3f} µs; extra time per fluorescent bounce: "
        f"{extra * 1e6:.3f} µs ({extra / per_hit:.2f} hits' worth)\n"
        f"load average {load()} (end)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

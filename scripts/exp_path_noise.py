"""Where the Cornell box's path-traced noise comes from: by the hits a path may make, by region.

The example box at 256×256 (the spectral model, sobol numbers, as bench_path.py) rendered
with ``[settings] max_depth`` each of ``--depths`` (1: the light seen and next-event
estimation at the first hit alone; 2: one bounce of indirect light more; …), each twice
at ``--spp`` with two seeds. Per depth: the render's seconds; the mean ΔE 2000 between the
two renders (their noise, √2 times one render's against the converged image), in
bench_path's exposure (linear sRGB scaled to the reference's 99th-percentile luminance;
its cached reference when present, else the two renders' mean), over the pixels that see
the box and per object they see first (the share of the pixels beside it); and the share
of the deepest render's squared noise that each depth adds (ΔE² as a variance: the noise
of light after that many hits). Prints the date, the machine and the load.

    .venv/bin/python scripts/exp_path_noise.py [--depths 1,2,3,4,8] [--spp 64]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import bench_path as bench  # noqa: E402  (the box, the error's exposure, the renders)

import spectral as sp  # noqa: E402


def with_depth(scene, depth: int):
    """The box with ``[settings] max_depth`` = ``depth``."""
    return replace(scene, settings=replace(scene.settings, max_depth=depth))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--depths", default="1,2,3,4,8")
    parser.add_argument("--spp", type=int, default=64)
    parser.add_argument("--reference-spp", type=int, default=4096)
    args = parser.parse_args(argv)
    depths = sorted(int(v) for v in args.depths.split(","))
    scene, data = bench.cornell((256, 256), depths[-1])
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    print(f"{stamp}, {platform.machine()}, {os.cpu_count()} CPUs, load average {load}")
    bench.ours(with_depth(scene, 1), 1, 0)  # the kernel compiled (or loaded) before any timing
    labels = [obj.label for obj in scene.objects]
    rows = []
    for depth in depths:
        deep = with_depth(scene, depth)
        (t1, a, ids), (_, b, _) = (bench.ours(deep, args.spp, seed) for seed in (11, 12))
        rows.append((depth, t1, a, b, ids))
    path = bench.reference_cache_path(scene, data, args.reference_spp)
    ids = rows[-1][4]
    mask = ids >= 0
    if path.exists():
        _, image, _, _ = bench.reference_render(scene, data, args.reference_spp)
        exposure, what = bench.Error(image, mask).scale, f"its {args.reference_spp}-spp reference"
    else:
        mean = (rows[-1][2] + rows[-1][3]) / 2
        exposure, what = bench.Error(mean, mask).scale, "the deepest renders' mean"
    print(f"Cornell box 256x256, {args.spp} spp, spectral model; exposure: bench_path's, {what}")
    regions = [(k, label) for k, label in enumerate(labels) if (ids == k).any()]
    share = {label: 100.0 * (ids == k).sum() / mask.sum() for k, label in regions}
    print(f"{'depth':>5} {'seconds':>8} {'ΔE00':>6} {'added':>6}  per region (pixels' share)")
    squared, added = 0.0, []  # the deepest render's ΔE² so far, and what each depth adds
    for depth, seconds, a, b, _ in rows:
        per_pixel = np.zeros(ids.shape)
        per_pixel[mask] = sp.delta_e(a[mask] * exposure, b[mask] * exposure, bench.SPACE)
        noise = float(per_pixel[mask].mean())
        added.append(noise**2 - squared)
        squared = noise**2
        parts = ", ".join(f"{label} {per_pixel[ids == k].mean():.2f}" for k, label in regions)
        print(f"{depth:5d} {seconds:8.2f} {noise:6.3f} {added[-1]:6.3f}  {parts}")
    previous = [0, *depths[:-1]]
    hits = [
        f"hit {d}" if d == e + 1 else f"hits {e + 1}-{d}"
        for d, e in zip(depths, previous, strict=True)
    ]
    print("share of the squared noise each depth adds: " + ", ".join(
        f"{h} {100 * part / squared:.0f} %" for h, part in zip(hits, added, strict=True)
    ))  # fmt: skip
    print("pixels' share: " + ", ".join(f"{label} {v:.0f} %" for label, v in share.items()))
    print("load average at the end " + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Where Russian roulette starts, on the Cornell box: error per second for each first hit.

The example box at 256×256 (``max_depth`` 8, the spectral model, sobol numbers, as
bench_path.py) with ``[settings] roulette_depth`` each of ``--depths``, in ``--rounds``
interleaved rounds (the depths' order reversed every other round, so load changes fall on
all). Per depth and sample count of ``--spp``: the mean ΔE 2000 against bench_path's
cached reference (exp_sampler.py's choice of reference), the render's seconds and the ΔE
efficiency 1/(ΔE²·t) (ΔE ∝ spp^−½: equal efficiency, equal time to a given error); and,
from two renders of different seeds at ``--pair-spp``, the squared error per second
1/(MSE·t) of linear sRGB scaled to the 99th percentile's luminance (the bright regions'
noise, where ΔE weighs the dark ones'). Ratios are to the first depth. Prints the date,
the machine and the load.

    .venv/bin/python scripts/exp_roulette.py [--depths 3,4,5] [--spp 64,256] [--rounds 2]
        [--pair-spp 64]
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

import bench_path as bench  # noqa: E402  (the box, the error, the renders)
from exp_sampler import reference  # noqa: E402  (bench_path's cached reference, or our own)


def with_roulette(scene, depth: int):
    """The box with ``[settings] roulette_depth`` = ``depth``."""
    return replace(scene, settings=replace(scene.settings, roulette_depth=depth))


def squared_error_rate(scene, spp: int) -> float:
    """1/(MSE·t) from two renders of ``scene`` with different seeds (MSE of their difference
    halved, linear sRGB over the 99th percentile's luminance; t one render's seconds)."""
    (t1, a, _), (t2, b, _) = bench.ours(scene, spp, 11), bench.ours(scene, spp, 12)
    scale = float(np.percentile((a + b).mean(axis=-1), 99)) / 2
    mse = float(((a - b) ** 2).mean()) / 2 / scale**2
    return 1.0 / (mse * (t1 + t2) / 2)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--depths", default="3,4,5")
    parser.add_argument("--spp", default="64,256")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--pair-spp", type=int, default=64)
    parser.add_argument("--reference-spp", type=int, default=4096)
    args = parser.parse_args(argv)
    depths = [int(v) for v in args.depths.split(",")]
    counts = [int(v) for v in args.spp.split(",")]
    scene, data = bench.cornell((256, 256), 8)
    image, ids, what = reference(scene, data, args.reference_spp)
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load = " ".join(f"{v:.2f}" for v in os.getloadavg())
    print(f"{stamp}, {platform.machine()}, {os.cpu_count()} CPUs, load average {load}")
    print(f"Cornell box 256x256, max_depth 8, spectral model; reference: {what}")
    error = bench.Error(image, ids >= 0)
    scenes = {d: with_roulette(scene, d) for d in depths}
    bench.ours(scenes[depths[0]], 1, 0)  # the kernel compiled (or loaded) before any timing
    found: dict[tuple[int, int], list[tuple[float, float]]] = {}
    rates: dict[int, list[float]] = {d: [] for d in depths}
    for r in range(args.rounds):
        for d in depths if r % 2 == 0 else depths[::-1]:
            for spp in counts:
                seconds, img, _ = bench.ours(scenes[d], spp, 7)
                found.setdefault((d, spp), []).append((error(img), seconds))
            rates[d].append(squared_error_rate(scenes[d], args.pair_spp))
    print(f"{'depth':>5} {'spp':>5} {'mean ΔE00':>10} {'seconds':>8} {'1/(ΔE²t)':>9} {'ratio':>6}")
    for spp in counts:
        first = None
        for d in depths:
            e = float(np.mean([v[0] for v in found[d, spp]]))
            t = min(v[1] for v in found[d, spp])
            efficiency = 1.0 / (e * e * t)
            first = first or efficiency
            print(f"{d:5d} {spp:5d} {e:10.3f} {t:8.2f} {efficiency:9.4f} {efficiency / first:6.2f}")
    print(f"squared error per second (two seeds at {args.pair_spp} spp, best of the rounds):")
    best = {d: max(rates[d]) for d in depths}
    for d in depths:
        print(f"  roulette_depth {d}: {best[d]:8.1f} ({best[d] / best[depths[0]]:.2f} ×)")
    print("load average at the end " + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

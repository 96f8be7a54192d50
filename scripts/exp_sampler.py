"""The path integrator's samplers on the Cornell box: sobol against independent numbers.

The example box at 256×256 (``max_depth`` 8, the spectral model, as bench_path.py), at
each sample count of ``--spp`` and each of ``--seeds`` seeds, one render per sampler,
the two interleaved (sobol first for even seeds, independent first for odd ones, so load
changes fall on both). Error: bench_path's mean ΔE 2000 against its cached reference of
``--reference-spp`` samples per pixel when that is in the cache; else against a 1024-spp
reference of the independent sampler rendered here (and cached too; the script says
which). Printed per sample count: each sampler's mean ΔE and render time, the ratio of
the errors, the independent samples per pixel that would reach sobol's error (ΔE ∝
spp^−½ from its own figure), and each sampler's cost per camera sample (µs).

    .venv/bin/python scripts/exp_sampler.py [--resolution WxH] [--spp 16,64,256]
        [--seeds N] [--reference-spp N]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import bench_path as bench  # noqa: E402  (the box, the reference cache, the error)

SAMPLERS = ("sobol", "independent")
FALLBACK_SPP = 1024


def with_sampler(scene, data: dict, sampler: str):
    """The box and its TOML data with ``[settings] sampler``."""
    data = {**data, "settings": {**data["settings"], "sampler": sampler}}
    return replace(scene, settings=replace(scene.settings, sampler=sampler)), data


def reference(scene, data: dict, spp: int):
    """(image, object ids, what it is) of the reference to measure against."""
    path = bench.reference_cache_path(scene, data, spp)
    if path.exists():
        seconds, image, ids, _ = bench.reference_render(scene, data, spp)
        return image, ids, f"bench_path's cached {spp}-spp reference ({seconds:.0f} s)"
    own, own_data = with_sampler(scene, data, "independent")
    started = time.perf_counter()
    seconds, image, ids, cached = bench.reference_render(own, own_data, FALLBACK_SPP)
    how = "cached" if cached else f"rendered now in {time.perf_counter() - started:.0f} s"
    return (
        image,
        ids,
        (
            f"no {spp}-spp reference in the cache: our own {FALLBACK_SPP}-spp reference of the "
            f"independent sampler ({how}; its noise is in every figure)"
        ),
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resolution", default="256x256")
    parser.add_argument("--spp", default="16,64,256")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--reference-spp", type=int, default=4096)
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.split("x"))
    counts = [int(v) for v in args.spp.split(",")]
    scene, data = bench.cornell((width, height), 8)
    image, ids, what = reference(scene, data, args.reference_spp)
    print(f"Cornell box {width}x{height}, max_depth 8, spectral model; reference: {what}")
    error = bench.Error(image, ids >= 0)
    scenes = {s: with_sampler(scene, data, s)[0] for s in SAMPLERS}
    bench.ours(scenes["sobol"], 1, 0)  # the kernel compiled (or loaded) before any timing
    pixels = width * height
    print(f"{'spp':>5} {'sampler':>12} {'mean ΔE00':>10} {'seconds':>8} {'µs/sample':>10}")
    rows = {}
    for spp in counts:
        found = {s: ([], []) for s in SAMPLERS}
        for seed in range(args.seeds):
            order = SAMPLERS if seed % 2 == 0 else SAMPLERS[::-1]
            for s in order:
                seconds, img, _ = bench.ours(scenes[s], spp, 100 + seed)
                found[s][0].append(error(img))
                found[s][1].append(seconds)
        for s in SAMPLERS:
            e, t = float(np.mean(found[s][0])), float(np.mean(found[s][1]))
            rows[spp, s] = (e, t)
            print(f"{spp:5d} {s:>12} {e:10.3f} {t:8.2f} {1e6 * t / (spp * pixels):10.3f}")
    print("\nsobol against independent at equal samples per pixel:")
    for spp in counts:
        (es, ts), (ei, ti) = rows[spp, "sobol"], rows[spp, "independent"]
        equal = spp * (ei / es) ** 2  # independent's spp to sobol's error, at ΔE ∝ spp^−½
        print(
            f"  {spp:4d} spp: ΔE {es:.3f} vs {ei:.3f} (ratio {es / ei:.3f}; independent "
            f"would need about {equal:.0f} spp), time per sample ratio {ts / ti:.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

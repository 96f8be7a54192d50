"""Rough-conductor benchmark: what a rough lobe costs the path integrator.

The example scene ``rough_metals`` (fifteen conductor spheres at GGX roughness 0.05, 0.2
and 0.5, a point, a directional and an area light, a checker floor; 61 bands) rendered by
the compiled path kernel, the spectral and RGB models on the same paths: as it is, and
with every roughness set to 0 (the same metals as ideal conductors: one mirror direction
and no next-event estimation at their hits). Interleaved renders, the best of
``--repeat`` each; printed with the date, the machine and its load:

- each scene's wall time, CPU time (this process, every thread) and samples per second,
  and the ratios rough / smooth of the time per sample (the floor, on the CPU time, which
  other processes' load moves less than the wall time: at most 1.5);
- the surface hits and the conductor hits per sample of each scene, counted by the numpy
  integrator on the same samples (it takes the same paths as the kernel);
- the time per hit of the smooth scene, and the extra time per rough-conductor hit (the
  rough scene's time less the smooth scene's per hit times its hits, over its rough hits).

Scenes without roughness are held unchanged by ``scripts/bench_trees.py`` (this tree
against the one before rough conductors, the ColorChecker frame and the Cornell box).

``--scene rough_glass`` measures rough glass the same way: the example scene
``rough_glass`` (six glass spheres at α 0.02, 0.1, 0.3, clear and N-SF11) against the same
glass ideal; its "conductor" column counts the glass hits, its rough hits the rough glass's.

    .venv/bin/python scripts/bench_rough.py [--scene NAME] [--resolution WxH] [--spp N]
        [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import numpy as np

import spectral as sp

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

from bench_fluorescence import load, machine  # noqa: E402  (the machine's description)

MODELS = ("spectral", "rgb")
FLOOR = 1.5


SCENES = ("rough_metals", "rough_glass")


def scenes(
    resolution: tuple[int, int], spp: int, name: str = "rough_metals"
) -> dict[str, sp.Scene]:
    """The example scene ``name`` (:data:`SCENES`) as shipped and with every roughness 0,
    at ``resolution``, ``spp``."""
    scene = sp.load_scene(name)
    camera = scene.camera.with_resolution(*resolution).with_samples(spp)
    rough = replace(scene, camera=camera)
    smooth = rough.with_materials(tuple(replace(m, roughness=0.0) for m in rough.materials))
    return {"rough": rough, "smooth": smooth}


def seconds(scene: sp.Scene) -> tuple[float, float]:
    """(wall, CPU) seconds of one render of both models on the compiled backend (CPU: this
    process, every thread; less moved by other processes' load than the wall time)."""
    wall, cpu = time.perf_counter(), time.process_time()
    sp.render(scene, MODELS, progress=False)
    return time.perf_counter() - wall, time.process_time() - cpu


def counts(scene: sp.Scene) -> tuple[int, int, int]:
    """(surface hits, conductor or glass hits, rough-conductor or rough-glass hits) of the
    scene's samples, by the numpy integrator (the same paths as the kernel's)."""
    from spectral.renderer import path

    found = [0, 0, 0]
    scatter = path._scatter

    def counting_scatter(scene_, tables, choices, kind, material, *rest):
        found[0] += len(kind)
        found[1] += int(np.isin(kind, (path.KIND_CONDUCTOR, path.KIND_DIELECTRIC)).sum())
        rough = path.rough_conductors(tables, kind, material)
        found[2] += int((rough | path.rough_dielectrics(tables, choices, kind, material)).sum())
        return scatter(scene_, tables, choices, kind, material, *rest)

    path._scatter = counting_scatter
    saved = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = "numpy"
    try:
        sp.render(scene, MODELS, progress=False)
    finally:
        path._scatter = scatter
        if saved is None:
            os.environ.pop("SPECTRAL_BACKEND")
        else:
            os.environ["SPECTRAL_BACKEND"] = saved
    return found[0], found[1], found[2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="rough_metals", choices=SCENES)
    parser.add_argument("--resolution", default="160x100", metavar="WxH")
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    found = scenes((width, height), args.spp, args.scene)
    samples = width * height * args.spp
    saved = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = "compiled"
    try:
        return _run(args, found, width, height, samples)
    finally:
        if saved is None:
            os.environ.pop("SPECTRAL_BACKEND")
        else:
            os.environ["SPECTRAL_BACKEND"] = saved


def _run(args, found, width: int, height: int, samples: int) -> int:
    print(
        f"rough-surface benchmark, {time.strftime('%Y-%m-%d %H:%M %Z')}: {args.scene} at "
        f"{width}x{height}, {args.spp} spp, max_depth {found['rough'].settings.max_depth}, "
        f"models {' + '.join(MODELS)}, {found['rough'].grid.count} bands, compiled path "
        f"kernel\nmachine: {machine()}; load average {load()} (start)"
    )
    for scene in found.values():  # the first compile, and the tables' caches
        small = replace(scene.camera, resolution=(8, 8), samples=1)
        sp.render(scene, MODELS, camera=small, progress=False)
    best = {name: float("inf") for name in found}
    cpu = {name: float("inf") for name in found}
    for _ in range(args.repeat):
        for name, scene in found.items():
            wall, used = seconds(scene)
            best[name], cpu[name] = min(best[name], wall), min(cpu[name], used)
    hits = {name: counts(scene) for name, scene in found.items()}
    rate = {name: samples / best[name] for name in found}
    smooth_hits = hits["smooth"][0]
    rough_hits, _, rough_conductor_hits = hits["rough"]
    per_hit = best["smooth"] / smooth_hits
    extra = (best["rough"] - per_hit * rough_hits) / max(rough_conductor_hits, 1)
    print(f"\n{'scene':<8}{'s (best)':>10}{'CPU s':>8}{'samples/s':>12}{'hits/sample':>13}"
          f"{'conductor hits/sample':>23}{'rough hits/sample':>19}")  # fmt: skip
    for name in found:
        h, c, r = hits[name]
        print(f"{name:<8}{best[name]:>10.3f}{cpu[name]:>8.3f}{rate[name]:>12,.0f}"
              f"{h / samples:>13.3f}{c / samples:>23.3f}{r / samples:>19.3f}")  # fmt: skip
    ratio = best["rough"] / best["smooth"]
    cpu_ratio = cpu["rough"] / cpu["smooth"]
    print(
        f"\ntime per sample rough / smooth: wall {ratio:.3f}, CPU {cpu_ratio:.3f} (floor, on "
        f"the CPU time: ≤ {FLOOR:g}, {'met' if cpu_ratio <= FLOOR else 'NOT met'})\n"
        f"time per hit (smooth scene): {per_hit * 1e6:.3f} µs; extra time per rough-conductor "
        f"hit: {extra * 1e6:.3f} µs ({extra / per_hit:.2f} hits' worth)\n"
        f"load average {load()} (end)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

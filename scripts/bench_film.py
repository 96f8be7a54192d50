"""Thin-film benchmark: what a film costs the path integrator per sample.

Two pairs of scenes, each rendered by the compiled path kernel with the spectral and RGB
models on the same paths, with and without thin films, interleaved, the best of
``--repeat`` each (wall and CPU seconds; the floor on the CPU time, which other processes'
load moves less than the wall time):

- ``coated_lens`` on the path integrator: an N-BK7 sphere with a quarter-wave MgF₂ coating
  beside a bare one, against the same scene with the coating removed (both bare);
- ``rough_metals`` with its roughness set to 0 (ideal conductors, so that the film is the
  only difference), every metal under a 300 nm film of n = 1.5, against the same metals
  bare.

Printed with the date, the machine and its load: the compiled film reflectance's time per
band in a loop over 61 bands (a coated metal's hit) beside the bare conductor's Fresnel,
each scene's seconds and samples per second, and the ratio film / bare of the time per
sample (floor: at most 1.5).

    .venv/bin/python scripts/bench_film.py [--resolution WxH] [--spp N] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import spectral as sp

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

from bench_fluorescence import load, machine  # noqa: E402  (the machine's description)
from bench_rough import MODELS, seconds  # noqa: E402  (one render's wall and CPU seconds)

FLOOR = 1.5
COATING = {"thickness_nm": 300.0, "ior": 1.5}


def pairs(resolution: tuple[int, int], spp: int) -> dict[str, tuple[sp.Scene, sp.Scene]]:
    """Per pair, (with films, without), at ``resolution`` and ``spp`` on the path
    integrator."""
    from spectral.scene.loader import scene_from_dict

    out = {}
    lens = sp.load_scene("coated_lens")
    lens = replace(lens, settings=replace(lens.settings, integrator="path", max_depth=8))
    lens = replace(lens, camera=lens.camera.with_resolution(*resolution).with_samples(spp))
    out["coated_lens"] = (lens, lens.with_materials(
        tuple(replace(m, film=None) for m in lens.materials)))  # fmt: skip
    metals = sp.load_scene("rough_metals")
    camera = metals.camera.with_resolution(*resolution).with_samples(spp)
    metals = replace(metals, camera=camera)
    bare = metals.with_materials(tuple(replace(m, roughness=0.0) for m in metals.materials))
    coated = _coated(bare, scene_from_dict)
    out["coated metals"] = (coated, bare)
    return out


def _coated(scene: sp.Scene, scene_from_dict) -> sp.Scene:
    """``scene`` with :data:`COATING` on every conductor, made by the loader (so the film
    is read and checked as a scene file's would be)."""
    import tomllib

    data = tomllib.loads(sp.example_scene_path("rough_metals").read_text(encoding="utf-8"))
    for material in data["materials"]:
        material.pop("roughness", None)
        if material.get("kind") == "conductor":
            material["film"] = dict(COATING)
    base = sp.example_scene_path("rough_metals").parent
    loaded = scene_from_dict(data, "rough_metals (coated)", base)
    return replace(loaded, camera=scene.camera)


def per_band(hits: int = 100_000, bands: int = 61) -> dict[str, float]:
    """ns per band of the compiled film reflectance (300 nm of n = 1.5 on a metal) and of
    the bare conductor's Fresnel, each in a loop over ``bands`` bands at ``hits`` random
    angles, as a coated metal's hit evaluates them (best of 3)."""
    import numpy as np

    from spectral.backend import njit
    from spectral.optics.fresnel_kernel import fresnel_conductor
    from spectral.optics.thin_film_kernel import thin_film_reflectance

    @njit
    def film(cosines, wavelength, n, k, out):
        for cos_i in cosines:
            for c in range(out.shape[0]):
                out[c] = thin_film_reflectance(cos_i, wavelength[c], 300.0, 1.5, n[c], k[c], 1.0)

    @njit
    def bare(cosines, wavelength, n, k, out):
        for cos_i in cosines:
            for c in range(out.shape[0]):
                out[c] = fresnel_conductor(cos_i, n[c], k[c])

    rng = np.random.default_rng(1)
    cosines = rng.uniform(0.0, 1.0, hits)
    wavelength = np.linspace(400.0, 700.0, bands)
    n, k = np.linspace(0.2, 1.5, bands), np.linspace(2.0, 4.0, bands)  # gold-like
    out = np.zeros(bands)
    best = {}
    for name, kernel in (("film", film), ("bare conductor", bare)):
        kernel(cosines[:10], wavelength, n, k, out)  # compile
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            kernel(cosines, wavelength, n, k, out)
            times.append(time.perf_counter() - t0)
        best[name] = min(times) / (hits * bands) * 1e9
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="160x100", metavar="WxH")
    parser.add_argument("--spp", type=int, default=16)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    saved = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = "compiled"
    try:
        found = pairs((width, height), args.spp)
        print(
            f"thin-film benchmark, {time.strftime('%Y-%m-%d %H:%M %Z')}: {width}x{height}, "
            f"{args.spp} spp, models {' + '.join(MODELS)}, compiled path kernel\nmachine: "
            f"{machine()}; load average {load()} (start)"
        )
        for name, ns in per_band().items():
            print(f"{name} reflectance, compiled, in a loop over 61 bands: {ns:.1f} ns a band")
        scenes = {f"{name}, {which}": scene for name, pair in found.items()
                  for which, scene in zip(("film", "bare"), pair, strict=True)}  # fmt: skip
        for scene in scenes.values():  # the first compile, and the tables' caches
            small = replace(scene.camera, resolution=(8, 8), samples=1)
            sp.render(scene, MODELS, camera=small, progress=False)
        wall = dict.fromkeys(scenes, float("inf"))
        cpu = dict.fromkeys(scenes, float("inf"))
        for _ in range(args.repeat):
            for name, scene in scenes.items():
                w, c = seconds(scene)
                wall[name], cpu[name] = min(wall[name], w), min(cpu[name], c)
    finally:
        if saved is None:
            os.environ.pop("SPECTRAL_BACKEND")
        else:
            os.environ["SPECTRAL_BACKEND"] = saved
    samples = width * height * args.spp
    print(f"\n{'scene':<24}{'s (best)':>10}{'CPU s':>8}{'samples/s':>12}")
    for name in scenes:
        print(f"{name:<24}{wall[name]:>10.3f}{cpu[name]:>8.3f}{samples / wall[name]:>12,.0f}")
    print()
    for name in found:
        ratio = cpu[f"{name}, film"] / cpu[f"{name}, bare"]
        wall_ratio = wall[f"{name}, film"] / wall[f"{name}, bare"]
        verdict = "met" if ratio <= FLOOR else "NOT met"
        print(f"{name}: time per sample film / bare: CPU {ratio:.3f}, wall {wall_ratio:.3f} "
              f"(floor, on the CPU time: ≤ {FLOOR:g}, {verdict})")  # fmt: skip
    print(f"load average {load()} (end)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

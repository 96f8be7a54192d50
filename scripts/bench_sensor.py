"""Benchmark of the sensor's raw exposure, all measured in one run:

1. the shot-noise draw at several mean electron counts over N pixels: numpy's exact
   Poisson sampler (one generator, one thread) against ``expose``'s compiled kernel
   (:mod:`spectral.sensor.noise`: exact Poisson by inversion below ``PTRS_FROM_E``
   electrons and Hörmann's PTRS above, plus read noise, well, gain and rounding, on
   numba's threads); the kernel is compiled (or loaded from its cache) before timing;
2. ``expose`` on a 1920×1080 Bayer mosaic (a grey scene at a given mean) with noise and
   without, against the projection the sensor adds (radiance (H·W, Nλ) @ electron matrix);
3. the camera render's cost floor: the 1920×1080 ColorChecker frame (the scene the other
   benchmarks use) rendered without a sensor and with one, noise on. "Without": the
   spectral model's exact fast path (``render(..., models=("spectral",))``). "With": the
   same render of the scene with a ``[sensor]`` (the film also projects the (material,
   light) products with the sensor's matrix: photo-electrons and incident photons per
   pixel), then the raw: mosaic and exposure (noise, clipping, quantisation) — the
   "one extra projection per pixel plus the noise draw" that the floor is on;
   the whole capture (:func:`spectral.sensor.capture.capture`: the raw, then demosaic,
   white balance, colour matrix fit and output space) is printed beside it. Neither
   writes files. The ColorChecker scene is classic-flavour: the sensor
   gets ``radiance_scale`` :data:`RADIANCE_SCALE` (an absolute scale, W·sr⁻¹·m⁻²·nm⁻¹
   per scene unit). Both render once at 64×36 first (imports, tables, kernel caches),
   then they alternate ``--repeat`` times and the best of each is kept. Floor: with /
   without ≤ :data:`FRAME_FLOOR`.

    .venv/bin/python scripts/bench_sensor.py [--pixels N] [--repeat R] [--resolution WxH]
                                             [--camera NAME] [--only-frame]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")
# The compiled ray engine even for the small warm-up renders (on an empty numba cache they
# would run on numpy, and the first timed frame would pay the compile).
os.environ.setdefault("SPECTRAL_BACKEND", "compiled")

from spectral import WavelengthGrid
from spectral.sensor import CameraOptics, electron_matrix, expose, sensor_by_name
from spectral.sensor.noise import PTRS_FROM_E

FRAME_FLOOR = 1.5
RADIANCE_SCALE = 2e-4
"""W·sr⁻¹·m⁻²·nm⁻¹ per unit of the classic ColorChecker scene's radiance in part 3."""
WARM_UP = (64, 36)


def best_of(repeat: int, work) -> float:
    """The shortest of ``repeat`` wall-clock times of ``work()``, seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pixels", type=int, default=2_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--resolution", default="1920x1080", metavar="WxH", help="part 3")
    parser.add_argument("--camera", default="Nikon D810", help="part 3's sensitivities")
    parser.add_argument("--only-frame", action="store_true", help="part 3 only")
    args = parser.parse_args()
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    if args.only_frame:
        return bench_frame((width, height), args.repeat, args.camera)
    rng = np.random.default_rng(1)

    grid = WavelengthGrid(400, 700, 5)
    sensor = sensor_by_name("Canon_EOS_R5", grid)
    optics = CameraOptics()
    start = time.perf_counter()
    expose(np.ones((2, 2)), sensor, optics.exposure_s, seed=1)
    print(f"first noisy expose (compiles the kernel, or loads its cache): "
          f"{time.perf_counter() - start:.2f} s")  # fmt: skip
    print(f"shot noise over {args.pixels:,} pixels (best of {args.repeat}); PTRS from "
          f"{PTRS_FROM_E:g} e")  # fmt: skip
    print(f"{'mean e':>8} {'numpy s':>10} {'kernel s':>10} {'ratio':>6}")
    for mean in (3.0, 10.0, 100.0, 1000.0, 10_000.0, 30_000.0):
        lam = np.full(args.pixels, mean)
        exact = best_of(args.repeat, lambda lam=lam: rng.poisson(lam))
        kernel = best_of(
            args.repeat, lambda lam=lam: expose(lam, sensor, optics.exposure_s, seed=1)
        )
        print(f"{mean:8g} {exact:10.3f} {kernel:10.3f} {exact / kernel:6.2f}")

    matrix = electron_matrix(grid, optics, sensor)
    radiance = np.full((1080 * 1920, grid.count), 0.002)  # W·sr⁻¹·m⁻²·nm⁻¹, a grey scene
    project = best_of(args.repeat, lambda: radiance @ matrix)
    expected = (radiance[:1] @ matrix)[0, 1]
    mosaic_e = np.full((1080, 1920), expected)
    noisy = best_of(args.repeat, lambda: expose(mosaic_e, sensor, optics.exposure_s, seed=1))
    clean = best_of(
        args.repeat, lambda: expose(mosaic_e, sensor, optics.exposure_s, seed=1, noise=False)
    )
    print(f"\n1920x1080, {grid.count} bands, {expected:.0f} e per pixel (green):")
    print(f"  projection to electrons  {project:.3f} s")
    print(f"  expose, noise on         {noisy:.3f} s  ({noisy / project:.2f}x the projection)")
    print(f"  expose, noise off        {clean:.3f} s  ({clean / project:.2f}x the projection)")
    return bench_frame((width, height), args.repeat, args.camera)


def bench_frame(size: tuple[int, int], repeat: int, camera_name: str) -> int:
    """Part 3: the ColorChecker frame without and with a sensor (noise on); exit status 1
    when the ratio misses the floor."""
    from dataclasses import replace

    from spectral import load_scene
    from spectral.renderer.render import render
    from spectral.sensor import mosaic
    from spectral.sensor.capture import capture

    plain = load_scene("colorchecker")
    sensor = replace(sensor_by_name(camera_name, plain.grid), radiance_scale=RADIANCE_SCALE)
    with_sensor = replace(plain, sensor=sensor)
    camera = plain.camera.with_resolution(*size)
    tiny = plain.camera.with_resolution(*WARM_UP)

    def without(cam):
        render(plain, ("spectral",), camera=cam, progress=False)

    def with_sensor_render(cam):
        return render(with_sensor, ("spectral",), camera=cam, progress=False)

    def raw_of(result):  # the sensor stage's own work after the film: mosaic and noise
        return expose(mosaic(result.photons[..., :3], sensor.cfa), sensor, 1 / 60, seed=0)

    tiny_result = with_sensor_render(tiny)
    without(tiny), raw_of(tiny_result), capture(tiny_result)
    best = dict.fromkeys(("without", "render", "raw", "capture"), float("inf"))
    for _ in range(repeat):
        for key in best:
            start = time.perf_counter()
            if key == "without":
                without(camera)
            elif key == "render":
                result = with_sensor_render(camera)
            elif key == "raw":
                raw_of(result)
            else:
                shot = capture(result)
            best[key] = min(best[key], time.perf_counter() - start)
    stage = best["render"] + best["raw"]
    ratio = stage / best["without"]
    full = (best["render"] + best["capture"]) / best["without"]
    w, h = size
    print(f"\nColorChecker {w}x{h}, spectral fast path, {plain.grid}, {sensor.sensitivities.name}, "
          f"noise on, best of {repeat}:")  # fmt: skip
    print(f"  render without a sensor              {best['without']:.2f} s")
    print(f"  render with the sensor (the film)    {best['render']:.2f} s")
    print(f"  mosaic + exposure noise (the raw)    {best['raw']:.2f} s")
    print(f"  whole capture (raw + processing)     {best['capture']:.2f} s")
    verdict = "met" if ratio <= FRAME_FLOOR else "NOT met"
    print(
        f"  camera render to the raw / without   {ratio:.2f}x (floor <= {FRAME_FLOOR}x): {verdict}"
    )
    print(f"  to the processed image / without     {full:.2f}x")
    print(f"  brightest pixel {shot.expected_e.max():.0f} e of a {sensor.full_well_e:.0f} e well")
    return 0 if ratio <= FRAME_FLOOR else 1


if __name__ == "__main__":
    raise SystemExit(main())

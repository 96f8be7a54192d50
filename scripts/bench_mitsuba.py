"""Peer benchmark: our exact spectral frame against Mitsuba 3 on the same ColorChecker scene.

The scene is the ColorChecker example in a like-for-like variant, built through the public
API: the physical flavour (Lambert kd/π), shadows on, diffuse reflection only (specular 0),
the directional CIE D65 light only (no ambient). Its irradiance is set so that a perfect
white diffuser facing the light has luminance Y = 1 (π / Y of the unit-irradiance
spectrum), so ΔE 2000 is measured at a normal exposure. Mitsuba 3 (``llvm_ad_spectral``,
``direct`` integrator: one emitter sample per pixel sample, no BSDF samples, which cannot
reach a directional light; box pixel filter) gets the same spheres, floor, camera and light,
and the same reflectance and irradiance spectra (W·m⁻²·nm⁻¹, 400–700 nm, zero outside).

Measured, in one run, at each ``--resolution`` (default 640x480 and 1920x1080):
- our frame: the spectral model's fast path, noise-free at one ray per pixel (best of
  ``--repeat``, after a first call; the kernels' compile is bench_rays.py's business),
  and, interleaved with it, the same frame on the numpy backend
  (``SPECTRAL_BACKEND=numpy``: the compiled kernels' numpy references);
- Mitsuba for each sampler at the sample counts it takes as given (independent: powers of
  2; ldsampler: powers of 4; stratified, multijitter: squares; orthogonal: squares of
  primes) up to ``--max-spp`` (default 64), until the mean ΔE 2000 against our frame falls
  below 0.5 over interior pixels (3x3 neighbourhood on one object and one side of every
  shadow edge: Mitsuba averages each pixel's area, we sample its centre, so silhouettes
  and shadow edges are left out); its render time (best of ``--repeat``, after a first
  call that compiles the kernel or loads it from Dr.Jit's cache in ``$HOME/.drjit``).
  Every sampler runs at the first size; later sizes run only the one that was fastest
  there (``--every-sampler``: all at every size);
- the ratio ours / Mitsuba's best sampler, timed again in interleaved rounds (best of
  ``--repeat``, wall and CPU seconds). Floor: at most 1/3 at every resolution.

Same reference: our fast path against our per-wavelength path (ΔE ≈ 0), and a long
Mitsuba render (``--reference-spp``, default 1024 spp at 320x240) against our frame, with
the one scale between the two (our ȳ normalisation Σȳ·Δλ over 400–700 nm against
Mitsuba's ∫ȳ over 360–830 nm, both from their own CMF tables) and the per-channel ratio
fitted on that render. The first Mitsuba compile is measured in a child process with an
empty Dr.Jit cache (``--skip-compile`` skips it).

Mitsuba is optional (``pip install '.[peers]'``). Dr.Jit 1.5 aborts with libLLVM 15
(``Cannot select: fminimum``); Debian's ``libllvm19`` works: ``DRJIT_LIBLLVM_PATH`` is
taken from the environment, else found in /usr/lib/llvm-19/lib or
/usr/lib/x86_64-linux-gnu. Without Mitsuba or LLVM 19 the script says so and exits 0
(``SPECTRAL_BENCH_NO_MITSUBA=1`` acts as if Mitsuba were absent).

    .venv/bin/python scripts/bench_mitsuba.py [--resolution WxH ...] [--max-spp N]
        [--samplers NAME,...] [--repeat N] [--reference-spp N] [--skip-compile]
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

import spectral as sp

TARGET_DELTA_E = 0.5
RATIO_FLOOR = 1 / 3
VARIANT = "llvm_ad_spectral"
SAMPLERS = ("independent", "stratified", "multijitter", "orthogonal", "ldsampler")
NOT_INSTALLED = "Mitsuba 3 not installed: pip install '.[peers]' and apt-get install libllvm19"
BACKEND = "SPECTRAL_BACKEND"  # numpy / compiled: every stage of the render
ABSENT_ENV = "SPECTRAL_BENCH_NO_MITSUBA"
"""Set to 1 to run as if Mitsuba were not installed (the test suite's CI path)."""
LLVM_ENV = "DRJIT_LIBLLVM_PATH"
LLVM_GLOBS = (
    "/usr/lib/llvm-19/lib/libLLVM.so.19*",
    "/usr/lib/llvm-19/lib/libLLVM-19.so*",
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19*",
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so*",
    "/usr/lib/aarch64-linux-gnu/libLLVM.so.19*",
    "/usr/lib/aarch64-linux-gnu/libLLVM-19.so*",
)

# A tiny render in a child process: an LLVM that Dr.Jit cannot use aborts the process
# (LLVM ERROR, not a Python exception), so it must not be this one.
PROBE = """
import mitsuba as mi
mi.set_variant("{variant}")
T = mi.ScalarTransform4f
scene = mi.load_dict({{
    "type": "scene",
    "integrator": {{"type": "direct"}},
    "ball": {{"type": "sphere"}},
    "light": {{"type": "directional", "direction": [0, 0, -1]}},
    "sensor": {{"type": "perspective", "to_world": T().look_at(origin=[0, 0, 4],
        target=[0, 0, 0], up=[0, 1, 0]), "film": {{"type": "hdrfilm", "width": 4,
        "height": 4}}}},
}})
mi.render(scene, spp=1)
print(mi.__version__)
"""

# The first compile: a child with an empty Dr.Jit kernel cache ($HOME/.drjit) renders a
# small frame twice with the given sampler and spp; prints both wall times.
COMPILE_CHILD = """
import sys, time
sys.path.insert(0, {scripts!r})
import numpy as np
import bench_mitsuba as bench
mi = bench.import_mitsuba()
scene, data = bench.bench_scene()
peer = mi.load_dict(bench.mitsuba_scene(mi, scene, data, (160, 120), {sampler!r}, {spp}))
times = []
for _ in range(2):
    t0 = time.perf_counter()
    np.asarray(mi.render(peer, spp={spp}))
    times.append(time.perf_counter() - t0)
print("SECONDS", *times)
"""


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def find_libllvm() -> str | None:
    """The libLLVM 19 for Dr.Jit: ``$DRJIT_LIBLLVM_PATH`` when set, else the first found."""
    given = os.environ.get(LLVM_ENV)
    if given:
        return given if Path(given).is_file() else None
    for pattern in LLVM_GLOBS:
        found = sorted(glob.glob(pattern))
        if found:
            return found[0]
    return None


def mitsuba_unavailable() -> str | None:
    """Why Mitsuba cannot run here (None when it can); sets ``DRJIT_LIBLLVM_PATH``."""
    if os.environ.get(ABSENT_ENV) == "1" or importlib.util.find_spec("mitsuba") is None:
        return NOT_INSTALLED
    llvm = find_libllvm()
    if llvm is None:
        where = os.environ.get(LLVM_ENV) or ", ".join(LLVM_GLOBS[::2])
        return f"{NOT_INSTALLED} (no libLLVM 19 found: {where})"
    os.environ[LLVM_ENV] = llvm
    try:
        done = subprocess.run(
            [sys.executable, "-c", PROBE.format(variant=VARIANT)],
            capture_output=True,
            text=True,
            timeout=300,
        )
    except subprocess.TimeoutExpired:
        return f"Mitsuba 3 did not render a 4x4 test frame in 300 s with {llvm}"
    if done.returncode != 0:
        lines = (done.stderr or done.stdout).strip().splitlines()
        last = lines[-1] if lines else f"exit status {done.returncode}"
        return (
            f"Mitsuba 3 cannot render with {llvm}: {last} (Dr.Jit needs libLLVM 19: "
            "apt-get install libllvm19, or set DRJIT_LIBLLVM_PATH)"
        )
    return None


def import_mitsuba():
    """Mitsuba in the spectral LLVM variant (after :func:`mitsuba_unavailable` said yes)."""
    if LLVM_ENV not in os.environ:
        llvm = find_libllvm()
        if llvm:
            os.environ[LLVM_ENV] = llvm
    import mitsuba as mi

    mi.set_variant(VARIANT)
    mi.set_log_level(mi.LogLevel.Error)  # sample counts are chosen valid; no warnings
    return mi


def bench_scene(irradiance: float | None = None, shadows: bool = True):
    """The like-for-like ColorChecker scene and its TOML-shaped data: physical flavour,
    diffuse only, the directional light alone with ``irradiance`` W/m² over the grid
    (default: a white diffuser facing the light has Y = 1)."""
    data = tomllib.loads(sp.example_scene_path("colorchecker").read_text(encoding="utf-8"))
    data["settings"].update(shading="physical", shadows=shadows)
    lights = [light for light in data["lights"] if light["kind"] == "directional"]
    for light in lights:
        light.pop("intensity", None)
        light["irradiance"] = 1.0 if irradiance is None else irradiance
    data["lights"] = lights
    for material in data["materials"]:
        material["specular"] = 0.0
        material.pop("exponent", None)
    if "samples" in data["camera"]:
        data["camera"]["samples"] = 1  # one ray per pixel centre: the exact frame, noise-free
    scene = sp.scene_from_dict(data, "colorchecker (physical, diffuse only)")
    if irradiance is None:
        # Lambert: L = kd E / π, so the white diffuser's Y = 1 needs Y(E) = π.
        y_unit = float(scene.projection().xyz(scene.lights[0].spectrum)[1])
        return bench_scene(math.pi / y_unit, shadows)
    return scene, data


INTEGRATORS = {
    # Emitter sampling reaches the directional light; BSDF samples never can.
    "direct": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
    "direct, defaults (1 emitter + 1 BSDF sample)": {"type": "direct"},
    "path, max_depth 2": {"type": "path", "max_depth": 2},
}
"""Mitsuba integrators: the first is the benchmark's; the others are timed for comparison."""


def mitsuba_scene(
    mi,
    scene,
    data,
    resolution: tuple[int, int],
    sampler: str,
    spp: int = 4,
    integrator: str = "direct",
) -> dict:
    """Mitsuba's ``load_dict`` description of ``scene`` (from its TOML ``data``)."""
    transform = mi.ScalarTransform4f
    wavelengths = scene.grid.wavelengths

    def spectrum(values) -> dict:
        pairs = zip(wavelengths, values, strict=True)
        return {"type": "spectrum", "value": [(float(w), float(v)) for w, v in pairs]}

    camera = data["camera"]
    width, height = resolution
    (light,) = scene.lights
    out = {
        "type": "scene",
        "integrator": INTEGRATORS[integrator],
        "sensor": {
            "type": "perspective",
            "fov": float(camera["fov"]),
            "fov_axis": "y",  # ours is vertical; Mitsuba's default axis is x
            "to_world": transform().look_at(
                origin=camera["position"], target=camera["look_at"], up=camera["up"]
            ),
            "film": {
                "type": "hdrfilm",
                "width": width,
                "height": height,
                "rfilter": {"type": "box"},
                "pixel_format": "xyz",  # our own XYZ → RGB matrix, not Mitsuba's
            },
            "sampler": {"type": sampler, "sample_count": spp},
        },
        # Mitsuba's direction is the one light travels; ours points towards the light.
        "light": {
            "type": "directional",
            "direction": (-light.direction).tolist(),
            "irradiance": spectrum(light.spectrum.values),
        },
    }
    materials = {m.name: m for m in scene.materials}
    for i, obj in enumerate(data["objects"]):
        if "transform" in obj:
            raise SystemExit(f"object {i + 1}: transforms are not translated for Mitsuba")
        reflectance = spectrum(materials[obj["material"]].diffuse.values)
        bsdf = {"type": "diffuse", "reflectance": reflectance}
        if obj["kind"] == "sphere":
            shape = {"type": "sphere", "center": obj["center"], "radius": obj["radius"]}
        elif obj["kind"] == "plane":
            # A rectangle (local z = its normal) far larger than the view stands for the plane.
            normal = np.asarray(obj["normal"], dtype=float)
            up = [0.0, 0.0, 1.0] if abs(normal[2]) < 0.9 else [1.0, 0.0, 0.0]
            frame = transform().look_at(
                origin=obj["point"], target=(np.asarray(obj["point"]) + normal).tolist(), up=up
            )
            shape = {"type": "rectangle", "to_world": frame @ transform().scale(1e3)}
        else:
            raise SystemExit(f"object {i + 1}: kind {obj['kind']!r} is not translated for Mitsuba")
        out[f"object {i + 1}"] = {**shape, "bsdf": bsdf}
    return out


def mitsuba_scale(mi, scene) -> float:
    """Factor taking Mitsuba's XYZ to ours for the same radiance: Mitsuba divides
    ∫cmf·L dλ by its ∫ȳ over 360–830 nm, we divide Σcmf·L by Σȳ over the grid."""
    ours = float(sp.cmfs(scene.grid, scene.settings.observer)[:, 1].sum()) * scene.grid.step
    return 1.0 / (mi.MI_CIE_Y_NORMALIZATION * ours)


def same_in_3x3(values: np.ndarray) -> np.ndarray:
    """True where a pixel's 3x3 neighbourhood (edge pixels repeated) equals the pixel."""
    padded = np.pad(values, 1, mode="edge")
    windows = sliding_window_view(padded, (3, 3))
    return np.all(windows == values[..., None, None], axis=(-2, -1))


def interior_pixels(object_id: np.ndarray, shadowed: np.ndarray) -> np.ndarray:
    """Pixels away from silhouettes and shadow edges: one object and one shadow state in
    their 3x3 neighbourhood."""
    return (object_id >= 0) & same_in_3x3(object_id) & same_in_3x3(shadowed)


def spp_counts(sampler: str, max_spp: int) -> list[int]:
    """The sample counts ``sampler`` takes as given (it rounds others up), up to max_spp:
    squares (stratified, multijitter), squares of primes (orthogonal), powers of 4 from 4
    (ldsampler: square powers of 2; it rounds 1 up to 4), powers of 2 (independent)."""
    if sampler in ("stratified", "multijitter"):
        return [k * k for k in range(1, math.isqrt(max_spp) + 1)]
    if sampler == "orthogonal":
        primes = [p for p in range(2, math.isqrt(max_spp) + 1) if all(p % q for q in range(2, p))]
        return [p * p for p in primes]
    step, counts = (4, [4]) if sampler == "ldsampler" else (2, [1])
    while counts[-1] * step <= max_spp:
        counts.append(counts[-1] * step)
    return [c for c in counts if c <= max_spp]


def best_of(repeat: int, func) -> tuple[float, object]:
    """Best wall seconds of ``func`` over ``repeat`` runs, and its last result."""
    best, result = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = func()
        best = min(best, time.perf_counter() - t0)
    return best, result


def best_of_pair(repeat: int, first, second) -> tuple[tuple[float, float], object]:
    """Best wall seconds of ``first`` and ``second`` over ``repeat`` interleaved rounds, and
    ``first``'s last result."""
    best, result = [math.inf, math.inf], None
    for _ in range(repeat):
        for i, func in enumerate((first, second)):
            t0 = time.perf_counter()
            value = func()
            best[i] = min(best[i], time.perf_counter() - t0)
            if i == 0:
                result = value
    return (best[0], best[1]), result


def interleaved(repeat: int, *funcs) -> list[tuple[float, float]]:
    """Best wall and best CPU seconds (this process, every thread) of each function over
    ``repeat`` interleaved rounds, so that a burst of load from other processes hits all
    alike."""
    wall, cpu = [math.inf] * len(funcs), [math.inf] * len(funcs)
    for _ in range(repeat):
        for i, func in enumerate(funcs):
            w0, c0 = time.perf_counter(), time.process_time()
            func()
            wall[i] = min(wall[i], time.perf_counter() - w0)
            cpu[i] = min(cpu[i], time.process_time() - c0)
    return list(zip(wall, cpu, strict=True))


class Frame:
    """Our frame at one resolution: the reference image, its interior pixels and times."""

    def __init__(self, scene, data, resolution: tuple[int, int], repeat: int):
        camera = scene.camera.with_resolution(*resolution)
        self.resolution = resolution

        def ours():
            return sp.render(scene, ("spectral",), camera=camera, progress=False)

        self.render = ours

        def ours_numpy_tiles():
            os.environ[BACKEND] = "numpy"
            try:
                return ours()
            finally:
                os.environ.pop(BACKEND)

        os.environ[BACKEND] = "compiled"  # compiled now even on an empty kernel cache
        try:
            ours()  # the ray engine is built, and the kernels loaded, outside the timing
        finally:
            os.environ.pop(BACKEND)
        ours_numpy_tiles()
        # The same frame on the numpy backend (the references of the compiled kernels),
        # interleaved with the compiled one.
        (self.seconds, self.numpy_tiles_seconds), result = best_of_pair(
            repeat, ours, ours_numpy_tiles
        )
        self.image = result.images["spectral"]
        self.space = result.space
        unshadowed_scene, _ = bench_scene(data["lights"][0]["irradiance"], shadows=False)
        unshadowed = sp.render(unshadowed_scene, ("spectral",), camera=camera, progress=False)
        shadowed = np.any(unshadowed.images["spectral"] != self.image, axis=-1)
        self.interior = interior_pixels(result.object_id, shadowed)
        self.reference = self.image[self.interior]

    def delta_e(self, xyz: np.ndarray) -> float:
        """Mean ΔE 2000 over the interior pixels of an XYZ image against our frame."""
        rgb = xyz[self.interior] @ self.space.matrix_from_xyz.T
        return float(sp.delta_e(self.reference, rgb, self.space).mean())


def mitsuba_xyz(mi, peer, spp: int, scale: float) -> np.ndarray:
    """A Mitsuba render (seed 0) as float64 XYZ on our scale; evaluated before returning."""
    return np.asarray(mi.render(peer, spp=spp, seed=0), dtype=np.float64)[..., :3] * scale


def peer_run(mi, scene, data, frame: Frame, sampler: str, args, scale: float) -> dict:
    """Mitsuba with ``sampler`` at increasing spp until ΔE < target (or --max-spp)."""
    counts = spp_counts(sampler, args.max_spp)
    if not counts:
        return {"sampler": sampler, "rows": [], "reached": None, "peer": None}
    description = mitsuba_scene(mi, scene, data, frame.resolution, sampler, counts[0])
    peer = mi.load_dict(description)
    rows = []
    for spp in counts:

        def run(spp=spp):
            return mitsuba_xyz(mi, peer, spp, scale)

        t0 = time.perf_counter()
        run()  # compiles the kernel, or loads it from Dr.Jit's cache
        first = time.perf_counter() - t0
        seconds, xyz = best_of(1, run)
        used = peer.sensors()[0].sampler().sample_count()  # what the sampler took
        de = frame.delta_e(xyz)
        if de < TARGET_DELTA_E and args.repeat > 1:
            seconds = min(seconds, best_of(args.repeat - 1, run)[0])
        rows.append({"spp": used, "delta_e": de, "seconds": seconds, "first": first})
        print(
            f"  {sampler:<12} {used:>5} spp  ΔE {de:7.3f}  {seconds:7.3f} s  "
            f"(first call {first:.3f} s)",
            flush=True,
        )
        if de < TARGET_DELTA_E:
            break
    reached = rows[-1] if rows and rows[-1]["delta_e"] < TARGET_DELTA_E else None
    return {"sampler": sampler, "rows": rows, "reached": reached, "peer": peer}


def other_integrators(mi, scene, data, frame: Frame, best: dict, args, scale: float) -> None:
    """The best sampler's spp with Mitsuba's other integrators: time and ΔE."""
    sampler, spp = best["sampler"], best["reached"]["spp"]
    for name in list(INTEGRATORS)[1:]:
        description = mitsuba_scene(mi, scene, data, frame.resolution, sampler, spp, name)
        peer = mi.load_dict(description)

        def run(peer=peer):
            return mitsuba_xyz(mi, peer, spp, scale)

        run()  # compile
        seconds, xyz = best_of(args.repeat, run)
        print(
            f"  {sampler} {spp} spp with {name}: {seconds:.3f} s (ΔE {frame.delta_e(xyz):.3f})",
            flush=True,
        )


def reference_check(mi, scene, data, args, scale: float) -> None:
    """Our fast path against our per-wavelength path, and a long Mitsuba render against
    our frame, at --reference-resolution."""
    resolution = args.reference_resolution
    frame = Frame(scene, data, resolution, 1)
    camera = scene.camera.with_resolution(*resolution)
    per_band = sp.render(scene, ("spectral",), path="reference", camera=camera, progress=False)
    de = sp.delta_e(frame.image, per_band.images["spectral"], frame.space)
    print(
        f"same reference, {resolution[0]}x{resolution[1]}: our fast path against our "
        f"per-wavelength path: mean ΔE {de.mean():.2g}, max {de.max():.2g}",
        flush=True,
    )
    if args.reference_spp < 1:
        return
    peer = mi.load_dict(
        mitsuba_scene(mi, scene, data, resolution, args.reference_sampler, args.reference_spp)
    )
    t0 = time.perf_counter()
    xyz = mitsuba_xyz(mi, peer, args.reference_spp, scale)
    seconds = time.perf_counter() - t0
    rgb = xyz[frame.interior] @ frame.space.matrix_from_xyz.T
    fitted = frame.reference.sum(axis=0) / rgb.sum(axis=0)
    mean = float(sp.delta_e(frame.reference, rgb, frame.space).mean())
    print(
        f"Mitsuba {args.reference_spp} spp ({args.reference_sampler}, {seconds:.1f} s) "
        f"against our frame: mean ΔE {mean:.3f} over interior pixels "
        f"({frame.interior.mean():.0%} of the image), after the scale {scale:.5f} "
        f"(our Σȳ·Δλ over {scene.grid.label} against Mitsuba's ∫ȳ over 360–830 nm); "
        f"ours / scaled Mitsuba per channel (R, G, B): " + ", ".join(f"{r:.4f}" for r in fitted),
        flush=True,
    )


def trend(rows: list[dict]) -> str:
    """For a sampler short of the target: its last ΔE and the spp its last two rows'
    power law (ΔE ∝ spp^-a) would need."""
    if not rows:
        return ""
    last = rows[-1]
    text = f" (ΔE {last['delta_e']:.2f}"
    if len(rows) > 1 and rows[-2]["delta_e"] > last["delta_e"] > 0:
        a = math.log(rows[-2]["delta_e"] / last["delta_e"]) / math.log(
            last["spp"] / rows[-2]["spp"]
        )
        text += f"; its trend, ΔE ∝ spp^-{a:.2f}, reaches {TARGET_DELTA_E} near "
        text += f"{last['spp'] * (last['delta_e'] / TARGET_DELTA_E) ** (1 / a):.0f} spp"
    return text + ")"


def first_compile(sampler: str, spp: int) -> tuple[float, float] | None:
    """Wall seconds of the first and second render in a child with an empty Dr.Jit cache."""
    with tempfile.TemporaryDirectory() as home:
        env = dict(os.environ, HOME=home, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
        code = COMPILE_CHILD.format(scripts=str(Path(__file__).parent), sampler=sampler, spp=spp)
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    if done.returncode != 0:
        sys.stderr.write(done.stderr[-2000:])
        return None
    line = [li for li in done.stdout.splitlines() if li.startswith("SECONDS ")][-1]
    first, second = map(float, line.split()[1:3])
    return first, second


def resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, found {text!r}") from None
    if width < 4 or height < 4:
        raise argparse.ArgumentTypeError(f"expected at least 4x4 pixels, found {text!r}")
    return width, height


def samplers(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in SAMPLERS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown sampler {', '.join(unknown) or text!r}; "
            f"expected some of {', '.join(SAMPLERS)}"
        )
    return names


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--resolution", type=resolution, nargs="+", default=[(640, 480), (1920, 1080)],
        metavar="WxH", help="frame sizes (default 640x480 1920x1080)",
    )  # fmt: skip
    parser.add_argument("--max-spp", type=int, default=64, metavar="N", help="most Mitsuba spp")
    parser.add_argument(
        "--samplers", type=samplers, default=list(SAMPLERS), metavar="NAME,...",
        help=f"Mitsuba samplers to try (default all: {','.join(SAMPLERS)})",
    )  # fmt: skip
    parser.add_argument(
        "--every-sampler", action="store_true",
        help="try every sampler at every size (default: after the first size, only the best)",
    )  # fmt: skip
    parser.add_argument("--repeat", type=int, default=5, metavar="N", help="best of N timings")
    parser.add_argument(
        "--reference-spp", type=int, default=1024, metavar="N",
        help="spp of the long Mitsuba render checked against ours (0: skip it)",
    )  # fmt: skip
    parser.add_argument(
        "--reference-resolution", type=resolution, default=(320, 240), metavar="WxH",
        help="size of that check (default 320x240)",
    )  # fmt: skip
    parser.add_argument(
        "--reference-sampler", choices=SAMPLERS, default="multijitter",
        help="sampler of the long render (default multijitter)",
    )  # fmt: skip
    parser.add_argument(
        "--skip-compile", action="store_true",
        help="skip timing Mitsuba's first compile in a child with an empty kernel cache",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.repeat < 1 or args.max_spp < 1:
        parser.error("--repeat and --max-spp must be at least 1")

    why_not = mitsuba_unavailable()
    if why_not:
        print(why_not)
        print("Mitsuba 3 peer benchmark skipped.")
        return 0
    mi = import_mitsuba()
    import drjit as dr

    scene, data = bench_scene()
    scale = mitsuba_scale(mi, scene)
    irradiance = data["lights"][0]["irradiance"]
    print(
        f"Mitsuba 3 peer benchmark: ColorChecker, physical flavour, shadows, diffuse only, "
        f"one directional D65 light of {irradiance:.4g} W/m² over {scene.grid.label} "
        f"(white diffuser facing it: Y = 1); ΔE 2000 target {TARGET_DELTA_E}",
        flush=True,
    )
    print(
        f"mitsuba {mi.__version__} ({VARIANT}, {os.environ[LLVM_ENV]}), drjit {dr.__version__} "
        f"({dr.thread_count()} threads); {os.cpu_count()} CPUs; best of {args.repeat}; "
        f"load average {load()}",
        flush=True,
    )
    reference_check(mi, scene, data, args, scale)

    summary = []
    tried = args.samplers
    for size in args.resolution:
        frame = Frame(scene, data, size, args.repeat)
        print(
            f"{size[0]}x{size[1]}: our exact spectral frame {frame.seconds:.3f} s (numpy "
            f"backend: {frame.numpy_tiles_seconds:.3f} s, "
            f"{frame.numpy_tiles_seconds / frame.seconds:.2f} x); "
            f"interior pixels {frame.interior.mean():.0%} of the image",
            flush=True,
        )
        runs = [peer_run(mi, scene, data, frame, s, args, scale) for s in tried]
        reached = [r for r in runs if r["reached"]]
        best = min(reached, key=lambda r: r["reached"]["seconds"]) if reached else None
        timing = None
        if best:
            other_integrators(mi, scene, data, frame, best, args, scale)
            spp = best["reached"]["spp"]
            timing = interleaved(
                args.repeat,
                frame.render,
                lambda peer=best["peer"], spp=spp: mitsuba_xyz(mi, peer, spp, scale),
            )
        summary.append((size, frame, best, runs, timing))
        if best and not args.every_sampler:
            tried = [best["sampler"]]  # the ranking holds across sizes; saves minutes at 1080p

    if not args.skip_compile:
        sampler = summary[-1][2]["sampler"] if summary[-1][2] else args.samplers[0]
        spp = summary[-1][2]["reached"]["spp"] if summary[-1][2] else 1
        compiled = first_compile(sampler, spp)
        if compiled:
            print(
                f"Mitsuba's first compile ({sampler}, {spp} spp, 160x120, empty Dr.Jit cache): "
                f"first render {compiled[0]:.2f} s, second {compiled[1]:.2f} s "
                f"(compile ≈ {compiled[0] - compiled[1]:.2f} s)",
                flush=True,
            )

    print()
    ok = True
    for size, frame, best, runs, timing in summary:
        label = f"{size[0]}x{size[1]}"
        if best is None:
            ok = False
            print(f"{label}: no sampler reached ΔE < {TARGET_DELTA_E} by {args.max_spp} spp "
                  f"(ours {frame.seconds:.3f} s); raise --max-spp")  # fmt: skip
            continue
        hit = best["reached"]
        (ours_wall, ours_cpu), (peer_wall, peer_cpu) = timing
        ratio = ours_wall / peer_wall
        passed = ratio <= RATIO_FLOOR
        ok &= passed
        others = ", ".join(
            f"{r['sampler']} {r['reached']['spp']} spp {r['reached']['seconds']:.3f} s"
            if r["reached"]
            else f"{r['sampler']} > {args.max_spp} spp{trend(r['rows'])}"
            for r in runs
            if r is not best
        )
        print(
            f"{label}: ours {ours_wall:.3f} s; Mitsuba to ΔE < {TARGET_DELTA_E}: {best['sampler']} "
            f"{hit['spp']} spp {peer_wall:.3f} s (ΔE {hit['delta_e']:.3f}); ours / Mitsuba "
            f"{ratio:.3f} (floor ≤ {RATIO_FLOOR:.3f}) {'PASS' if passed else 'FAIL'}; CPU s "
            f"{ours_cpu:.2f} · {peer_cpu:.2f} ({ours_cpu / peer_cpu:.3f})"
        )
        if others:
            print(f"  other samplers: {others}")
    print(f"load average at the end: {load()}")
    print("all floors met" if ok else "some floor NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

"""Path-tracing benchmark: the Cornell box at 256×256, ours against Mitsuba 3, in one run.

Ours: the example scene ``cornell_box`` (path integrator, ``--max-depth`` surface hits,
default 8), the spectral model alone, at 1, 2, 4, … spp up to ``--max-spp`` (default
1024), each a fresh render with its own seed; samples per second (camera samples) and rays
per second (every ray traced: camera, continuation and shadow rays, counted in a separate
1 spp render by wrapping the ray engine's entry points).

References: a long render of our own at ``--reference-spp`` (default 4096: four 1024-spp
renders with their own seeds, averaged) and, where Mitsuba is installed, one of Mitsuba's
at ``--mitsuba-reference-spp`` (default 4096, its ``ldsampler``, in passes of 64 spp),
each rendered once and kept under ``$SPECTRAL_BENCH_CACHE`` (default
``~/.cache/spectral/bench_path``; named by a hash of the scene's data, meshes, spp and
seed, and Mitsuba's version); their render times and the mean ΔE between the two are
printed. Every render's error is measured against both, so that neither renderer is
timed against its own converged image alone. Error: mean ΔE 2000 (linear sRGB, both
images scaled by the one factor that puts the reference's 99th percentile Y at 1) over
the pixels that see the box. A reference's own noise is in every number against it (a
render cannot come closer to it than its noise): at 4096 spp it is a quarter of a
256-spp render's. The time to reach a mean ΔE below 1 and below 0.5 is interpolated
between the render times of the two sample counts that bracket it (log time against log
ΔE); where a target is not reached, the times to the lowest error both renderers
reached are compared.

Mitsuba 3 (``llvm_ad_spectral``, where installed: ``pip install '.[peers]'``; see
bench_mitsuba.py for its libLLVM 19): the same box (the same OBJ meshes and the light
rectangle, the measured spectra on our grid, zero outside 400–700 nm), ``path`` integrator
with ``max_depth`` = ours + 1 (Mitsuba counts the camera segment), box filter, its XYZ
scaled to ours (``bench_mitsuba.mitsuba_scale``) and through our XYZ → RGB matrix, timed
against the same reference with each sampler of ``--mitsuba-samplers`` (default
``independent``, its default, and ``ldsampler``, its low-discrepancy one) at the sample
counts that sampler takes, in passes of at most 64 spp (:data:`MITSUBA_PASS_SPP`). The
ratio of the times to equal error is printed per sampler and per reference (the floors:
docs/benchmarks.md).

Raysect (where installed: ``pip install '.[peers]'``; see ``raysect_renderer`` for its
set-up) renders the same box at 1, 4, 16, … spp up to ``--raysect-max-spp`` (default
64; its renders are slow) against the same reference, and the times to the lowest error
both reached are compared; where it is not installed, the issue's measured figures (18 s
for 16 spp and 223 s for 256 spp on this box at 256×256, 2 cores) are printed beside ours
at the same sample counts (not to equal error).

Ours renders through the compiled path kernel (``spectral.renderer.path_kernel``) unless
``SPECTRAL_BACKEND=numpy`` is set (the numpy integrator: the same image to rounding).

    .venv/bin/python scripts/bench_path.py [--resolution WxH] [--max-spp N]
        [--reference-spp N] [--mitsuba-reference-spp N] [--max-depth N]
        [--raysect-max-spp N] [--mitsuba-samplers NAME,...] [--reference-only]
"""

from __future__ import annotations

import argparse
import importlib.util
import itertools
import os
import resource
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import numpy as np

import spectral as sp
from spectral.files import atomic_output

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import bench_mitsuba as peers  # noqa: E402  (Mitsuba's set-up: LLVM, variant, scale)

TARGETS = (1.0, 0.5)
RAYSECT_MEASURED = {16: 18.0, 256: 223.0}  # s at 256×256 on 2 cores (measured for the team)
SPACE = "srgb-linear"


def cornell(resolution: tuple[int, int], max_depth: int) -> tuple[sp.Scene, dict]:
    """The example Cornell box with ``max_depth`` and ``resolution``, and its TOML data."""
    from spectral.scene.loader import example_scenes_dir

    data = tomllib.loads(sp.example_scene_path("cornell_box").read_text(encoding="utf-8"))
    data["settings"]["max_depth"] = max_depth
    data["camera"]["resolution"] = list(resolution)
    return sp.scene_from_dict(data, "cornell_box", example_scenes_dir()), data


def ours(scene: sp.Scene, spp: int, seed: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Wall time (s), linear sRGB image and object ids of one spectral render at ``spp``:
    beyond the camera's 1024 spp, renders of at most 1024 spp with the seeds seed, seed + 1,
    …, averaged."""
    seconds, image = 0.0, 0.0
    chunks = [min(1024, spp - s) for s in range(0, spp, 1024)]
    for i, n in enumerate(chunks):
        camera = replace(scene.camera, samples=n, seed=seed + i)
        result = sp.render(scene, ("spectral",), camera=camera, space=SPACE, progress=False)
        seconds += result.seconds
        image = image + result.images["spectral"].astype(np.float64) * (n / spp)
    return seconds, image, result.object_id


REFERENCE_SEED = 1_000_003


def reference_cache_path(scene: sp.Scene, data: dict, spp: int, renderer: str = "") -> Path:
    """Where the reference render of ``spp`` samples per pixel of this box is kept: under
    ``$SPECTRAL_BENCH_CACHE`` (default ``~/.cache/spectral/bench_path``), named by a hash of
    the scene's TOML data, its mesh files, the sample count and the seed (a converged
    image does not depend on the code that rendered it, so a change of code keeps it);
    ``renderer`` names a peer's (its name and version: ``reference-mitsuba-…``), "" ours."""
    import hashlib
    import json

    from spectral.scene.loader import example_scenes_dir

    digest = hashlib.sha256(json.dumps(data, sort_keys=True).encode())
    for obj in data["objects"]:
        if "file" in obj:
            digest.update((example_scenes_dir() / obj["file"]).read_bytes())
    digest.update(f"{spp} {REFERENCE_SEED} {SPACE}".encode())
    if renderer:
        digest.update(renderer.encode())
    root = Path(os.environ.get("SPECTRAL_BENCH_CACHE", Path.home() / ".cache/spectral/bench_path"))
    width, height = scene.camera.resolution
    who = f"{renderer.split()[0]}-" if renderer else ""
    return root / f"reference-{who}{width}x{height}-{spp}spp-{digest.hexdigest()[:16]}.npz"


def reference_render(
    scene: sp.Scene, data: dict, spp: int
) -> tuple[float, np.ndarray, np.ndarray, bool]:
    """(render seconds, linear sRGB image, object ids, whether it came from the cache) of
    our reference render at ``spp``: rendered once and kept (:func:`reference_cache_path`),
    written atomically."""
    return _kept(reference_cache_path(scene, data, spp), lambda: ours(scene, spp, REFERENCE_SEED))


def mitsuba_reference(
    scene: sp.Scene, data: dict, spp: int, ids: np.ndarray
) -> tuple[float, np.ndarray, bool, str]:
    """(render seconds, linear sRGB image, whether it came from the cache, a description)
    of Mitsuba's reference at ``spp`` (its ``ldsampler``, passes of
    :data:`MITSUBA_PASS_SPP`), kept as ours is; ``ids``: our reference's object ids, stored
    beside it."""
    mi = peers.import_mitsuba()
    who = f"mitsuba {mi.__version__} {peers.VARIANT} ldsampler"

    def render():
        seconds, image = mitsuba_renderer(scene, data, "ldsampler")(spp)
        return seconds, image, ids

    seconds, image, _, cached = _kept(reference_cache_path(scene, data, spp, who), render)
    return seconds, image, cached, who


def _kept(path: Path, render) -> tuple[float, np.ndarray, np.ndarray, bool]:
    """``render()``'s (seconds, image, ids) from ``path`` where it is kept, else rendered
    and kept there (written atomically), with whether it came from the cache."""
    if path.exists():
        with np.load(path) as kept:
            return float(kept["seconds"]), kept["image"], kept["ids"], True
    seconds, image, ids = render()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_output(path) as partial:  # removed if the write fails or is interrupted
        np.savez(partial, seconds=seconds, image=image, ids=ids)
    return seconds, image, ids, False


def count_rays(scene: sp.Scene) -> int:
    """Rays traced by a 1 spp render: the ray engine's closest-hit and shadow entry points
    wrapped to count their rays, in a render by the numpy integrator (the compiled kernel
    traces the same paths, so the same rays, inside one call)."""
    import spectral.renderer.path as path
    import spectral.renderer.raycast as raycast

    counted = [0]
    trace, occluded = path.trace, raycast.occluded

    def counting_trace(scene_, o, d, eps, *args, **kwargs):
        counted[0] += len(o)
        return trace(scene_, o, d, eps, *args, **kwargs)

    def counting_occluded(scene_, o, d, *args, **kwargs):
        counted[0] += len(o)
        return occluded(scene_, o, d, *args, **kwargs)

    # path's shadow rays and raycast.visibility's (point lights) both count
    path.trace, path.occluded = counting_trace, counting_occluded
    raycast.occluded = counting_occluded
    before = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = "numpy"
    try:
        ours(scene, 1, 7)
    finally:
        path.trace, path.occluded = trace, occluded
        raycast.occluded = occluded
        if before is None:
            del os.environ["SPECTRAL_BACKEND"]
        else:
            os.environ["SPECTRAL_BACKEND"] = before
    return counted[0]


class Error:
    """Mean ΔE 2000 of an image against the reference (one exposure for both)."""

    def __init__(self, reference: np.ndarray, mask: np.ndarray):
        y = reference[mask] @ sp.colour_space(SPACE).matrix_to_xyz[1]
        self.scale = 1.0 / float(np.percentile(y, 99))
        self.reference, self.mask = reference * self.scale, mask

    def __call__(self, image: np.ndarray) -> float:
        a, b = self.reference[self.mask], image[self.mask] * self.scale
        return float(sp.delta_e(a, b, SPACE).mean())


EQUAL_TIME_SPP = (16, 64, 256, 1024)
"""Our sample counts at whose render times the peers' errors are compared."""


def sweep(
    name: str, render, counts: list[int], errors: dict[str, Error]
) -> dict[str, list[tuple[int, float, float]]]:
    """Per reference of ``errors``: (spp, seconds, mean ΔE against it) per sample count,
    stopping once below the last target against every reference."""
    return interleaved([(name, render, counts)], errors)[0]


def interleaved(
    sweeps: list[tuple[str, object, list[int]]], errors: dict[str, Error]
) -> list[dict[str, list[tuple[int, float, float]]]]:
    """:func:`sweep` of each (name, render, counts) of ``sweeps``, their renders taken in
    turn by sample count (the fewest samples any sweep has still to render, then the
    next): the host's speed moves by a fifth from one minute to the next, and each
    renderer's sweep then spans the same minutes (every render keeps both cores busy, so
    none runs beside another)."""
    rows = [{ref: [] for ref in errors} for _ in sweeps]
    left = [list(counts) for _, _, counts in sweeps]
    while any(left):
        s = min((c[0], i) for i, c in enumerate(left) if c)[1]
        name, render, _ = sweeps[s]
        spp = left[s].pop(0)
        seconds, image = render(spp)
        found = {ref: error(image) for ref, error in errors.items()}
        for ref, e in found.items():
            rows[s][ref].append((spp, seconds, e))
        shown = " · ".join(f"{e:.3f}" for e in found.values())
        print(f"  {name:19s} {spp:5d} spp  {seconds:8.2f} s  mean ΔE00 {shown}")
        if all(e < TARGETS[-1] for e in found.values()):
            left[s] = []
    return rows


def error_at(rows, seconds: float) -> float | None:
    """The mean ΔE a sweep reaches in ``seconds``: interpolated (log ΔE against log time)
    between the two renders that bracket it; None outside the sweep's times."""
    for (_, s0, e0), (_, s1, e1) in itertools.pairwise(rows):
        if s0 <= seconds <= s1 and s0 < s1:
            f = np.log(seconds / s0) / np.log(s1 / s0)
            return float(np.exp(np.log(e0) + f * np.log(e1 / e0)))
    return None


def time_to(rows, target: float) -> float | None:
    """Seconds to a mean ΔE of ``target``: interpolated (log time against log ΔE) between
    the two sample counts that bracket it; None where no render came below it."""
    for (_, s0, e0), (_, s1, e1) in itertools.pairwise(rows):
        if e1 <= target <= e0 and e1 < e0:
            f = np.log(e0 / target) / np.log(e0 / e1)
            return float(np.exp(np.log(s0) + f * np.log(s1 / s0)))
    return rows[0][1] if rows and rows[0][2] <= target else None


# --- Mitsuba ------------------------------------------------------------------------------


def mitsuba_dict(
    mi, scene: sp.Scene, data: dict, spp: int, seed: int, sampler: str = "independent"
) -> dict:
    """Mitsuba's ``load_dict`` description of the Cornell box (from its TOML ``data``)."""
    from spectral.scene.loader import example_scenes_dir

    transform = mi.ScalarTransform4f
    wavelengths = scene.grid.wavelengths

    def spectrum(values) -> dict:
        pairs = zip(wavelengths, values, strict=True)
        return {"type": "spectrum", "value": [(float(w), float(v)) for w, v in pairs]}

    camera = data["camera"]
    width, height = scene.camera.resolution
    out = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": scene.settings.max_depth + 1},
        "sensor": {
            "type": "perspective",
            "fov": float(camera["fov"]),
            "fov_axis": "y",
            "to_world": transform().look_at(
                origin=camera["position"], target=camera["look_at"], up=camera["up"]
            ),
            "film": {
                "type": "hdrfilm",
                "width": width,
                "height": height,
                "rfilter": {"type": "box"},
                "pixel_format": "xyz",
            },
            "sampler": {"type": sampler, "sample_count": spp, "seed": seed},
        },
    }
    materials = {m.name: m for m in scene.materials}
    for i, obj in enumerate(data["objects"]):
        material = materials[obj["material"]]
        diffuse = {"type": "diffuse", "reflectance": spectrum(material.diffuse.values)}
        bsdf = {"type": "twosided", "bsdf": diffuse}
        if obj["kind"] == "mesh":
            shape = {"type": "obj", "filename": str(example_scenes_dir() / obj["file"]),
                     "face_normals": True}  # fmt: skip
        elif obj["kind"] == "rectangle":
            center = np.asarray(obj["center"], dtype=float)
            frame = transform().look_at(
                origin=center.tolist(), target=(center + obj["normal"]).tolist(), up=obj["up"]
            )
            w, h = obj["size"]
            shape = {"type": "rectangle", "to_world": frame @ transform().scale([w / 2, h / 2, 1])}
        else:
            raise SystemExit(f"object {i + 1}: kind {obj['kind']!r} is not translated")
        shape["bsdf"] = bsdf
        if material.emission is not None:
            shape["emitter"] = {"type": "area", "radiance": spectrum(material.emission.values)}
        out[f"object {i + 1}"] = shape
    return out


MITSUBA_PASS_SPP = 64
"""Mitsuba renders at most this many spp per call (its wavefront holds every sample of the
frame at once: its time per sample grows beyond about 64 spp at 256x256 on this machine);
more samples are passes with their own seeds, averaged."""


def mitsuba_renderer(scene: sp.Scene, data: dict, sampler: str = "independent"):
    """A function spp → (seconds, linear sRGB image) rendering with Mitsuba 3 with
    ``sampler``, in passes of at most :data:`MITSUBA_PASS_SPP` (each its own seed)."""
    mi = peers.import_mitsuba()
    scale = peers.mitsuba_scale(mi, scene)
    to_rgb = sp.colour_space(SPACE).matrix_from_xyz.T
    loaded = {}

    def one(spp: int, seed: int) -> np.ndarray:
        if spp not in loaded:
            loaded[spp] = mi.load_dict(mitsuba_dict(mi, scene, data, spp, 5, sampler))
        return np.asarray(mi.render(loaded[spp], spp=spp, seed=seed), dtype=np.float64)

    def render(spp: int):
        passes = [min(MITSUBA_PASS_SPP, spp - s) for s in range(0, spp, MITSUBA_PASS_SPP)]
        for n in set(passes):  # load (and compile) outside the timing
            if n not in loaded:
                one(n, 0)
        t0 = time.perf_counter()
        xyz = sum(one(n, 1000 * spp + i) * (n / spp) for i, n in enumerate(passes))
        return time.perf_counter() - t0, xyz * scale @ to_rgb

    render(1 if sampler == "independent" else peers.spp_counts(sampler, 64)[0])
    return render


# --- Raysect ------------------------------------------------------------------------------


def raysect_renderer(scene: sp.Scene, data: dict):
    """A function spp → (seconds, linear sRGB image) rendering with Raysect: the same box
    (the OBJ meshes, the light rectangle as two triangles), the measured spectra as
    InterpolatedSF on our grid, Lambert surfaces, the light a UniformSurfaceEmitter (it
    emits from both sides and does not reflect: ours reflects kd = white; its upper side
    faces the ceiling 0.05 mm away), one spectral ray of ``grid.count - 1`` bins over the
    grid's range (every bin on every path, as ours), its path tracer with importance
    sampling of the light, max_depth as ours + 1 (the camera segment), Russian roulette
    from the 3rd bounce, full-frame sampling of ``spp`` per pixel; its spectral radiance
    is taken to our grid (bin centres, interpolated) and projected by our projection."""
    from raysect.optical import InterpolatedSF, World, translate
    from raysect.optical.material import Lambert, UniformSurfaceEmitter
    from raysect.optical.observer import (
        FullFrameSampler2D,
        PinholeCamera,
        SpectralRadiancePipeline2D,
    )
    from raysect.primitive import Mesh, import_obj

    from spectral.scene.loader import example_scenes_dir

    grid = scene.grid
    wavelengths = grid.wavelengths
    projection = scene.projection(SPACE)
    world = World()
    materials = {m.name: m for m in scene.materials}
    for obj in data["objects"]:
        material = materials[obj["material"]]
        if material.emission is not None:
            surface = UniformSurfaceEmitter(InterpolatedSF(wavelengths, material.emission.values))
            surface.importance = 1.0
        else:
            surface = Lambert(InterpolatedSF(wavelengths, material.diffuse.values))
        if obj["kind"] == "mesh":
            import_obj(str(example_scenes_dir() / obj["file"]), parent=world, material=surface)
        else:  # the light rectangle as two triangles
            c = np.asarray(obj["center"], dtype=float)
            n = np.asarray(obj["normal"], dtype=float)
            v = np.asarray(obj["up"], dtype=float)
            u = np.cross(v, n)
            hu, hv = obj["size"][0] / 2, obj["size"][1] / 2
            corners = [c - hu * u - hv * v, c + hu * u - hv * v, c + hu * u + hv * v,
                       c - hu * u + hv * v]  # fmt: skip
            Mesh(np.array(corners), np.array([[0, 1, 2], [0, 2, 3]]), parent=world,
                 material=surface)  # fmt: skip
    camera_data = data["camera"]
    width, height = scene.camera.resolution
    pipeline = SpectralRadiancePipeline2D(accumulate=False)
    camera = PinholeCamera(
        (width, height), fov=float(camera_data["fov"]), parent=world,
        transform=translate(*camera_data["position"]), pipelines=[pipeline],
        frame_sampler=FullFrameSampler2D(),
    )  # fmt: skip
    camera.quiet = True
    camera.spectral_rays = 1
    camera.spectral_bins = grid.count - 1
    camera.min_wavelength, camera.max_wavelength = float(grid.start), float(grid.stop)
    camera.ray_importance_sampling = True
    camera.ray_max_depth = scene.settings.max_depth + 1
    camera.ray_extinction_min_depth = 3
    bins = grid.start + (np.arange(grid.count - 1) + 0.5) * grid.step

    def render(spp: int):
        camera.pixel_samples = spp
        t0 = time.perf_counter()
        camera.observe()
        seconds = time.perf_counter() - t0
        mean = np.asarray(pipeline.frame.mean, dtype=np.float64)  # (x, y, bins)
        spectra = np.stack([np.interp(wavelengths, bins, s) for s in mean.reshape(-1, len(bins))])
        rgb = projection(spectra).reshape(width, height, 3).transpose(1, 0, 2)
        return seconds, rgb

    return render


def report(ref: str, mine, theirs: dict) -> None:
    """Print the times to each target, the errors at equal time and the times to the
    lowest error both reached, against the reference ``ref``: ``mine`` our sweep's rows,
    ``theirs`` Mitsuba's per sampler."""
    print(f"against {ref} reference: time to mean ΔE 2000 below target (s):")
    for target in TARGETS:
        a = time_to(mine, target)
        line = f"  < {target:g}: ours {a if a is None else round(a, 2)}"
        for sampler, rows in theirs.items():
            b = time_to(rows, target)
            line += f"; Mitsuba {sampler} {b if b is None else round(b, 2)}"
            if a is not None and b is not None:
                line += f", ours / Mitsuba {a / b:.2f}"
        print(line)
    if theirs:
        print("  mean ΔE 2000 at equal time (each peer at our render's seconds):")
    for spp, seconds, e in mine:
        if spp not in EQUAL_TIME_SPP or not theirs:
            continue
        line = f"  ours {spp:4d} spp, {seconds:6.2f} s: ours {e:.3f}"
        for sampler, rows in theirs.items():
            b = error_at(rows, seconds)
            line += f"; Mitsuba {sampler} " + ("beyond its sweep" if b is None else f"{b:.3f}")
        print(line)
    for sampler, rows in theirs.items():  # the lowest error both reached
        common = max(min(e for *_, e in mine), min(e for *_, e in rows))
        a, b = time_to(mine, common), time_to(rows, common)
        if a is not None and b is not None:
            print(f"  = {common:.3g} (lowest both reached): ours {a:.2f}, Mitsuba {sampler} "
                  f"{b:.2f}, ours / Mitsuba {a / b:.2f}")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    before = os.environ.get("SPECTRAL_BACKEND")
    try:
        return _main(argv)
    finally:  # in-process callers (tests) keep their environment
        if before is None:
            os.environ.pop("SPECTRAL_BACKEND", None)
        else:
            os.environ["SPECTRAL_BACKEND"] = before


def _main(argv: list[str] | None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="256x256", metavar="WxH")
    parser.add_argument("--max-spp", type=int, default=1024)
    parser.add_argument("--reference-spp", type=int, default=4096)
    parser.add_argument("--mitsuba-reference-spp", type=int, default=4096)
    parser.add_argument("--max-depth", type=int, default=8)
    parser.add_argument("--raysect-max-spp", type=int, default=64)
    parser.add_argument("--mitsuba-samplers", default="independent,ldsampler",
                        help="Mitsuba's samplers to run, comma-separated")  # fmt: skip
    parser.add_argument("--reference-only", action="store_true",
                        help="render (or find) the reference and stop")  # fmt: skip
    args = parser.parse_args(argv)
    resolution = tuple(int(v) for v in args.resolution.lower().split("x"))
    counts = [1 << k for k in range(args.max_spp.bit_length()) if 1 << k <= args.max_spp]
    scene, data = cornell(resolution, args.max_depth)
    grid = scene.grid
    print(f"Cornell box {resolution[0]}x{resolution[1]}, max_depth {args.max_depth}, grid "
          f"{grid.start:g}-{grid.stop:g}/{grid.step:g} nm, load {peers.load()}")  # fmt: skip
    # the compiled path kernel even for the small renders (unless told numpy), compiled here
    os.environ.setdefault("SPECTRAL_BACKEND", "compiled")
    ours(replace(scene, camera=replace(scene.camera, resolution=(8, 8))), 1, 0)  # kernels
    seconds, reference, ids, cached = reference_render(scene, data, args.reference_spp)
    kept = reference_cache_path(scene, data, args.reference_spp)
    kept = f" (kept from an earlier run: {kept})" if cached else ""
    print(f"reference: ours at {args.reference_spp} spp, {seconds:.1f} s{kept}")
    why = peers.mitsuba_unavailable()
    errors = {"our": Error(reference, ids >= 0)}
    if why is None:
        m_seconds, m_image, m_cached, who = mitsuba_reference(
            scene, data, args.mitsuba_reference_spp, ids
        )
        kept = " (kept from an earlier run)" if m_cached else ""
        print(f"reference: Mitsuba ({who}) at {args.mitsuba_reference_spp} spp, "
              f"{m_seconds:.1f} s{kept}; mean ΔE00 between the two references "
              f"{errors['our'](m_image):.3f}")  # fmt: skip
        errors["Mitsuba's"] = Error(m_image, ids >= 0)
    if args.reference_only:
        return 0
    against = " · ".join(f"against {ref} reference" for ref in errors)
    pixels = resolution[0] * resolution[1]
    rays = count_rays(scene)
    print(f"ours: spectral model, every band on every path; mean ΔE {against}")
    sweeps = [("ours", lambda spp: ours(scene, spp, spp)[:2], counts)]
    samplers = args.mitsuba_samplers.split(",") if why is None else []
    for sampler in samplers:
        print(f"mitsuba {sampler}: Mitsuba 3 ({peers.VARIANT}, path, max_depth "
              f"{args.max_depth + 1}, {sampler} sampler, passes of at most {MITSUBA_PASS_SPP} "
              "spp)")  # fmt: skip
        counts_m = counts if sampler == "independent" else peers.spp_counts(sampler, args.max_spp)
        sweeps.append((f"mitsuba {sampler}", mitsuba_renderer(scene, data, sampler), counts_m))
    if why is not None:
        print(f"Mitsuba 3: skipped: {why}")
    print("the renders, each renderer's in turn:")
    swept = interleaved(sweeps, errors)
    mine_by_ref = swept[0]
    mine = mine_by_ref["our"]
    per_sample = [spp * pixels / s for spp, s, _ in mine]
    print(f"ours: {max(per_sample):,.0f} samples/s, {max(per_sample) * rays / pixels:,.0f} "
          f"rays/s ({rays / pixels:.2f} rays per sample), peak RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")  # fmt: skip
    theirs = {}
    for sampler, rows in zip(samplers, swept[1:], strict=True):
        fastest = max(spp * pixels / s for spp, s, _ in rows["our"])
        print(f"mitsuba {sampler}: {fastest:,.0f} samples/s")
        theirs[sampler] = rows
    for ref in errors:
        report(ref, mine_by_ref[ref], {sampler: rows[ref] for sampler, rows in theirs.items()})
    error = errors["our"]
    if raysect_available():
        print(f"Raysect {_raysect_version()} (path tracer, light importance-sampled, "
              f"ray_max_depth {args.max_depth + 1}, full-frame sampler):")  # fmt: skip
        raysect_counts = [4**k for k in range(8) if 4**k <= args.raysect_max_spp]
        rs = sweep("raysect", raysect_renderer(scene, data), raysect_counts, {"our": error})
        rs = rs["our"]
        common = max(min(e for *_, e in mine), min(e for *_, e in rs))
        a, b = time_to(mine, common), time_to(rs, common)
        if a is not None and b is not None:
            print(f"  = {common:.3g} (lowest both reached): ours {a:.2f}, Raysect {b:.2f}, "
                  f"Raysect / ours {b / a:.1f}")  # fmt: skip
        times = {spp: s for spp, s, _ in mine}
        shown = [f"{spp} spp: ours {times[spp]:.2f} s, Raysect {s:.2f} s ({s / times[spp]:.1f}x)"
                 for spp, s, _ in rs if spp in times]  # fmt: skip
        print("  at equal samples: " + "; ".join(shown))
    else:
        times = {spp: s for spp, s, _ in mine}
        shown = [
            f"{spp} spp: ours {times[spp]:.1f} s, Raysect {t:g} s ({t / times[spp]:.1f}x)"
            for spp, t in RAYSECT_MEASURED.items()
            if spp in times
        ]
        print("Raysect not installed; its times measured on the same box (256x256, 2 cores): "
              + ("; ".join(shown) or "no common sample count"))  # fmt: skip
    return 0


RAYSECT_ABSENT_ENV = "SPECTRAL_BENCH_NO_RAYSECT"
"""Set to 1 to run as if Raysect were not installed (its renders take minutes)."""


def raysect_available() -> bool:
    """Whether Raysect can render here (installed, and not switched off by the environment)."""
    if os.environ.get(RAYSECT_ABSENT_ENV) == "1":
        return False
    return importlib.util.find_spec("raysect") is not None


def _raysect_version() -> str:
    from importlib.metadata import version

    return version("raysect")


if __name__ == "__main__":
    sys.exit(main())

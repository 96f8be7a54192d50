"""The demos: the 24 ColorChecker patches as spheres, with both models, and how far apart
the models are. :func:`image_demo` (``spectral demo``) ray-casts the example scene under
D65 and F11 and writes EXRs and a comparison PNG; :func:`vertex_demo`
(``spectral demo --vertices N``) shades vertex spheres under D65, A and F11."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .analysis.compare import DeltaEStats
from .colorimetry.difference import delta_e
from .colorimetry.spaces import colour_space
from .errors import SpectralError
from .files import output_folder
from .io.png import DisplayOptions
from .io.vertices import write_vertices
from .renderer.phong import SurfacePoints, geometric_factors, shade
from .scene.loader import (
    Scene,
    example_scene_names,  # noqa: F401  (here for callers of earlier versions)
    example_scene_path,
    load_scene,
    read_scene_data,
    scene_from_dict,
    scene_name,
)
from .spectra.library import colorchecker_names

DEMO_ILLUMINANTS = ("cie:D65", "cie:A", "cie:F11")


def fibonacci_sphere(count: int) -> NDArray[np.float64]:
    """``count`` nearly uniform unit vectors (the golden-angle spiral), shape (count, 3)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def patch_spheres(vertices_per_patch: int) -> SurfacePoints:
    """24 unit spheres on a 6 × 4 grid (patch 1 top left), one material per sphere."""
    normals = fibonacci_sphere(vertices_per_patch)
    centres = np.array([[2.5 * (k % 6), -2.5 * (k // 6), 0.0] for k in range(24)])
    positions = (centres[:, None, :] + normals[None]).reshape(-1, 3)
    material = np.repeat(np.arange(24), vertices_per_patch)
    return SurfacePoints(positions, np.tile(normals, (24, 1)), material)


def demo_scene(illuminant: str) -> object:
    materials = [
        {"name": n, "diffuse": f"colorchecker:{i + 1}", "specular": 0.1, "exponent": 30}
        for i, n in enumerate(colorchecker_names())
    ]
    lights = [
        {"kind": "directional", "spectrum": illuminant, "direction": [1.0, 1.0, 2.0]},
        {"kind": "ambient", "spectrum": illuminant, "intensity": 0.1},
    ]
    return scene_from_dict({"lights": lights, "materials": materials}, f"<demo {illuminant}>")


def vertex_demo(out_dir: Path | None = None, vertices_per_patch: int = 2000) -> dict:
    """Shade the patch spheres under each demo illuminant with both models; print and
    return per-illuminant ΔE 2000 statistics (and the worst patch)."""
    if vertices_per_patch < 1:
        raise SpectralError(f"vertices per patch {vertices_per_patch}: expected at least 1")
    from .memory import VERTEX_BYTES, require_memory

    require_memory(
        24 * vertices_per_patch * VERTEX_BYTES,
        f"--vertices {vertices_per_patch} (24 × {vertices_per_patch} shaded vertices)",
        "use fewer --vertices",
    )
    points = patch_spheres(vertices_per_patch)
    names = colorchecker_names()
    results = {}
    print(
        f"ColorChecker spheres: 24 × {vertices_per_patch} vertices, one directional light "
        "+ ambient, classic Phong, linear sRGB"
    )
    print(f"{'illuminant':<10} {'mean ΔE00':>9} {'p95':>7} {'max':>7}  worst patch")
    for illuminant in DEMO_ILLUMINANTS:
        scene = demo_scene(illuminant)
        projection = scene.projection()
        factors = geometric_factors(points, scene)
        spectral = shade(points, scene, "spectral", projection=projection, factors=factors)
        rgb = shade(points, scene, "rgb", projection=projection, factors=factors)
        de = delta_e(spectral, rgb, projection.space)
        stats = DeltaEStats.of(de)
        per_patch = np.array([de[points.material == k].mean() for k in range(24)])
        worst = int(per_patch.argmax())
        print(
            f"{illuminant:<10} {stats.mean:9.3f} {stats.p95:7.3f} {stats.max:7.3f}  "
            f"{worst + 1} {names[worst]} (mean {per_patch[worst]:.2f})"
        )
        results[illuminant] = {"stats": stats, "per_patch": per_patch}
        if out_dir is not None:
            output_folder(out_dir)
            stem = illuminant.replace(":", "_")
            encode = colour_space("srgb").encode
            for model, colours in (("spectral", spectral), ("rgb", rgb)):
                write_vertices(
                    out_dir / f"{stem}.{model}-model.ply",
                    points.position,
                    encode(np.clip(colours, 0, None)),
                    {"delta_e2000": de},
                    eight_bit=True,
                )
    if out_dir is not None:
        print(f"shaded vertices (8-bit sRGB PLY with a delta_e2000 property) in {out_dir}")
    return results


IMAGE_DEMO_ILLUMINANTS = ("cie:D65", "cie:F11")
CORNELL_DEMO_SIZE = 128
"""The demo's Cornell box at the ColorChecker scene's own resolution: pixels each way."""
CORNELL_DEMO_MIN_SIZE = 16
"""The demo's Cornell box at the smallest: pixels each way."""
CORNELL_DEMO_SAMPLES = 16
"""The demo's Cornell box: paths per pixel."""


@dataclass(frozen=True)
class PlannedRender:
    """One render the image demo makes, known before any is made."""

    scene: str
    """The example scene's name."""
    purpose: str
    """What the render is for: the illuminant's name, ``model difference`` or ``noise floor``."""
    width: int
    """Pixels across."""
    height: int
    """Pixels down."""
    samples: int
    """Camera samples (paths) per pixel."""

    @property
    def camera_samples(self) -> int:
        """Camera samples of the whole render: width × height × samples per pixel."""
        return self.width * self.height * self.samples


def cornell_size(resolution: tuple[int, int] | None, default: tuple[int, int]) -> int:
    """The demo's Cornell box side in pixels for the ColorChecker renders at ``resolution``
    (WIDTH, HEIGHT; None: the scene's ``default``): :data:`CORNELL_DEMO_SIZE` scaled by
    √(W·H / the default's W·H), so the box keeps its share of the demo's pixels, at least
    :data:`CORNELL_DEMO_MIN_SIZE`. A resolution of no more pixels than the default's never
    gets a larger box."""
    if resolution is None:
        return CORNELL_DEMO_SIZE
    share = resolution[0] * resolution[1] / (default[0] * default[1])
    return max(CORNELL_DEMO_MIN_SIZE, round(CORNELL_DEMO_SIZE * math.sqrt(share)))


def image_demo_plan(
    resolution: tuple[int, int] | None = None,
    illuminants: tuple[str, ...] = IMAGE_DEMO_ILLUMINANTS,
) -> tuple[PlannedRender, ...]:
    """The renders :func:`image_demo` makes at ``resolution`` (WIDTH, HEIGHT of the
    ColorChecker renders; None: the scene's own, 640 × 480), in order: the ColorChecker
    scene under each illuminant, then the Cornell box (:func:`cornell_size`,
    :data:`CORNELL_DEMO_SAMPLES` paths per pixel) and its noise floor's second render."""
    camera = load_scene(example_scene_path("colorchecker")).camera
    width, height = resolution or camera.resolution
    side = cornell_size(resolution, camera.resolution)
    checker = [
        PlannedRender("colorchecker", name, width, height, camera.samples) for name in illuminants
    ]
    cornell = [
        PlannedRender("cornell_box", purpose, side, side, CORNELL_DEMO_SAMPLES)
        for purpose in ("model difference", "noise floor")
    ]
    return (*checker, *cornell)


def scene_under(
    scene: str | Path, illuminant: str, grid=None, settings: dict | None = None
) -> Scene:
    """The scene ``scene`` (a path or an example's name) with every light's spectrum
    replaced by ``illuminant``, on ``grid`` if given, with ``settings`` (e.g.
    ``{"extrapolate": "hold"}``) merged into its ``[settings]``. Its ``source`` is
    ``scene`` as given, an example's file by the example's name (:func:`scene_name`; the
    lights carry the illuminant)."""
    data, path = read_scene_data(scene)
    data.setdefault("settings", {}).update(settings or {})
    for light in data.get("lights", []):
        light["spectrum"] = illuminant
    return scene_from_dict(data, scene_name(scene), path.parent, grid=grid)


def image_demo(
    out_dir: Path,
    resolution: tuple[int, int] | None = None,
    illuminants: tuple[str, ...] = IMAGE_DEMO_ILLUMINANTS,
    progress: bool | None = None,
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
    display: DisplayOptions | None = None,
) -> dict[str, DeltaEStats]:
    """Render the ColorChecker scene under each illuminant with both models; write the EXRs,
    a spectral EXR, a comparison PNG (spectral | RGB | ΔE 2000) per illuminant and
    ``stats.json`` (every object's row); print and return the ΔE statistics per
    illuminant over the object pixels of ``objects`` (default all but the infinite planes:
    the floor, as for every ΔE headline) less ``exclude``, with the worst objects' rows. The PNGs
    share one colour bar range (``display.vmax``, default 10); ``display`` sets their
    exposure, tone curve and adaptation. ``resolution`` (WIDTH, HEIGHT) is the ColorChecker
    renders' (default the scene's, 640 × 480); the Cornell box follows it
    (:func:`cornell_size`); :func:`image_demo_plan` lists the renders. The last lines name
    every file written (:func:`written_lines`)."""
    from .analysis.compare import object_statistics, object_table, select_objects
    from .files import atomic_output, json_text
    from .io.naming import spectrum_output
    from .outputs import check_adapt_to, preview_notes, save_render
    from .renderer.render import render

    if not illuminants:
        raise SpectralError("image demo: no illuminants given; expected at least one name")
    first = scene_under("colorchecker", illuminants[0])
    labels = [obj.label for obj in first.objects]
    select_objects(labels, objects, exclude)  # unknown names fail before any work
    check_adapt_to(display, first)
    plan = image_demo_plan(resolution, illuminants)
    output_folder(out_dir)
    stats = {}
    found = {}
    seconds = {}
    written: list[tuple[Path, ...]] = []  # the files of each render, in order
    framed = first.camera.frame_note(*resolution) if resolution else None
    notes: list[str] = [framed] if framed else []
    for planned in plan[: len(illuminants)]:  # the ColorChecker renders, one per illuminant
        illuminant = planned.purpose
        scene = scene_under("colorchecker", illuminant)
        camera = scene.camera
        if resolution:  # as render --resolution: what the scene frames stays in the image
            camera = camera.with_resolution(planned.width, planned.height, keep_frame=True)
        result = render(
            scene, ("spectral", "rgb"), keep_spectra=True, camera=camera, progress=progress
        )
        stem = illuminant.replace(":", "_")
        out = out_dir / f"colorchecker_{stem}.exr"
        saved = save_render(
            result,
            out,
            spectral_exr=spectrum_output(out),
            png=out.with_suffix(".png"),
            display=display,
            progress=progress,
            objects=objects,
            exclude=exclude,
        )
        written.append(saved.files)
        notes.extend(f"{illuminant}: {line}" for line in preview_notes(result, saved.display))
        if saved.display.auto:
            notes.append(f"{illuminant}: {saved.display.auto_line()}")
        found[illuminant] = object_statistics(
            saved.delta_e, result.object_id, labels, objects, exclude
        )
        stats[illuminant] = found[illuminant].stats
        seconds[illuminant] = result.seconds
    cornell, cornell_files = _cornell_demo(out_dir, plan[-1].width, progress, display)
    written.append(cornell_files)
    stats_json = out_dir / "stats.json"
    with atomic_output(stats_json) as tmp:
        report = {ill: {"render_s": seconds[ill], **f.as_dict()} for ill, f in found.items()}
        report["cornell_box"] = cornell
        tmp.write_text(json_text(report, str(stats_json)) + "\n", encoding="utf-8")
    written.append((stats_json,))
    w, h = camera.resolution
    settings = scene.settings
    print(
        f"ColorChecker spheres, {w}x{h}, {settings.shading} Phong"
        f"{' with shadows' if settings.shadows else ''}, {result.space.name}; "
        f"ΔE 2000 spectral vs RGB model over {found[illuminants[-1]].describe()}"
    )
    print(f"{'illuminant':<10} {'mean':>7} {'p95':>7} {'max':>7}  {'render s':>8}")
    for illuminant, s in stats.items():
        print(
            f"{illuminant:<10} {s.mean:7.3f} {s.p95:7.3f} {s.max:7.3f}  {seconds[illuminant]:8.2f}"
        )
    print("per object, worst first:")
    columns = {ill.removeprefix("cie:"): f.rows for ill, f in found.items()}
    for line in object_table(columns, more=f"all rows in {out_dir}/stats.json"):
        print(line)
    for line in notes:
        print(line)
    shown = saved.display
    exposure = "auto exposure" if shown.auto else f"exposure {shown.exposure_ev:+.2f} EV"
    look = shown.look()
    if (display or DisplayOptions()).over(scene.display).adapt_to == "scene":
        cat = shown.adaptation
        look = f"tone {shown.tone}, each adapted from its light to {cat.target} ({cat.transform})"
    print(f"previews: {exposure}, {look} (titles say which)")
    c = cornell
    print(
        f"Cornell box (path traced, {c['size']}x{c['size']}, {c['samples']} samples per pixel, "
        f"{c['render_s']:.2f} s): ΔE 2000 spectral vs RGB mean {c['mean']:.3f}, p95 "
        f"{c['p95']:.3f}; noise floor (another seed) spectral {c['noise_spectral']:.3f}, RGB "
        f"{c['noise_rgb']:.3f}"
    )
    for line in written_lines(out_dir, written):
        print(line)
    return stats


DEMO_FILE_KINDS = {
    ".spectral-model.exr": "the spectral model's RGB image",
    ".rgb-model.exr": "the RGB model's RGB image",
    ".spectrum.exr": "one channel per wavelength",
    ".png": "spectral | RGB | ΔE 2000",
    ".json": "ΔE per object",
}
"""What each kind of demo file holds, by the end of its name."""


def written_lines(out_dir: Path, written: Sequence[Sequence[Path]]) -> list[str]:
    """Lines naming the files ``written`` (one group per render, in order) in ``out_dir``,
    each by its name in the folder, then what each kind of file present holds
    (:data:`DEMO_FILE_KINDS`); nothing is named that was not written."""

    def shown(path: Path) -> str:
        return path.name if path.parent == out_dir else str(path)

    lines = [f"files written to {out_dir}/:"]
    lines += ["  " + ", ".join(shown(p) for p in group) for group in written if group]
    names = [p.name for group in written for p in group]
    kinds = [
        f"*{end}: {what}"
        for end, what in DEMO_FILE_KINDS.items()
        if any(name.endswith(end) for name in names)
    ]
    if kinds:
        lines.append(f"({'; '.join(kinds)})")
    return lines


def cornell_demo(
    out_dir: Path,
    size: int = CORNELL_DEMO_SIZE,
    progress: bool | None = None,
    display: DisplayOptions | None = None,
) -> dict:
    """The example ``cornell_box`` path-traced with both models (square, ``size`` pixels
    each way; :data:`CORNELL_DEMO_SAMPLES` paths per pixel): its EXRs (one per model and
    the spectral EXR) and comparison PNG in ``out_dir``, and its numbers (ΔE 2000
    spectral vs RGB over every object, and the noise floor per model against another
    seed, on the same scale)."""
    return _cornell_demo(out_dir, size, progress, display)[0]


def _cornell_demo(
    out_dir: Path, size: int, progress: bool | None, display: DisplayOptions | None
) -> tuple[dict, tuple[Path, ...]]:
    """:func:`cornell_demo`'s numbers, and the files it wrote."""
    from .analysis.compare import noise_floor, object_statistics
    from .io.naming import spectrum_output
    from .outputs import save_render
    from .renderer.render import render

    scene = load_scene(example_scene_path("cornell_box"))
    camera = scene.camera.with_resolution(size, size).with_samples(CORNELL_DEMO_SAMPLES)
    # The path integrator carries every band anyway: keeping them costs a cube of
    # size² × Nλ float32 (4 MB at 128², 61 bands) and no measurable time.
    result = render(scene, ("spectral", "rgb"), keep_spectra=True, camera=camera, progress=progress)
    out = out_dir / "cornell_box.exr"
    saved = save_render(
        result,
        out,
        spectral_exr=spectrum_output(out),
        png=out.with_suffix(".png"),
        display=display,
        progress=progress,
    )
    names = [obj.label for obj in scene.objects]
    found = object_statistics(saved.delta_e, result.object_id, names)
    _, floor = noise_floor(result, saved.delta_e_scale)
    return {
        "size": size,
        "samples": CORNELL_DEMO_SAMPLES,
        "render_s": result.seconds,
        "mean": found.stats.mean,
        "p95": found.stats.p95,
        "noise_spectral": floor["spectral"].stats.mean,
        "noise_rgb": floor["rgb"].stats.mean,
        **found.as_dict(),
    }, saved.files

"""The comparison page of ``spectral view``: one self-contained HTML file.

The page (its script :file:`page.js` and style :file:`page.css` inlined, no network access,
no external fonts) holds every image's linear values as float32, the ΔE 2000 maps as
computed here by :func:`~spectral.analysis.compare.compare_loaded` (the code of ``spectral
compare``, so its statistics are compare's), the object ids and names, and the spectral
cube when there is one. Each array is embedded as base64 of its bytes, split into byte
planes (the first byte of every value, then the second, …: smooth images then compress
well) and deflated (zlib; the browser inflates with ``DecompressionStream``). Above
:data:`PAGE_MAX_BYTES` the page holds a reduced cube: every k-th pixel's spectrum in each
direction, said on the page.

The page shows linear values with the steps of :func:`spectral.io.png.to_display_srgb`
(exposure 2^EV, the hue-preserving gamut mapping, ``clip`` or ``reinhard``, sRGB encoding),
ported to the page's script; ``tests/test_view_page.py`` holds the two equal pixel for pixel
in a real browser.
"""

from __future__ import annotations

import base64
import html
import json
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.observer import OBSERVER_NAMES, cmfs
from ..colorimetry.spaces import ColourSpace, colour_space
from ..errors import SpectralError
from ..files import atomic_output
from ..io.png import DELTA_E_RANGE, TONES, DisplayOptions, choose_display
from ..spectra.spectrum import WavelengthGrid
from .compare import (
    DELTA_E_PERCENTILE,
    LoadedRender,
    compare_loaded,
    delta_e_scale_note,
    emitter_ids,
    scale_pixels,
    select_objects,
)
from .view_inputs import ViewInputs, ViewRender

PAGE_MAX_BYTES = 50_000_000
"""Above this size (bytes) the page holds a reduced spectral cube (every k-th pixel)."""

CUBE_MIN_SHARE = 6
"""A reduced cube may take at least 1/6 of the page's size limit (bytes, base64), even when
the images alone come near it: the probe keeps spectra to show."""

HISTOGRAM_BINS = 50
FALSE_COLOUR_STOPS = (-10.0, 2.0)
"""The false-colour bar's range: exposed luminance Y from 2^-10 to 2^2 (EV stops)."""

MODEL_LABELS = {"spectral": "spectral model", "rgb": "RGB model", "camera": "camera"}
PAIRS = (("spectral", "rgb"), ("spectral", "camera"))
"""The images of one render the page sets against each other (the first is the reference)."""

_ASSETS = Path(__file__).parent


@dataclass(frozen=True)
class PageOptions:
    """How the page opens and what its ΔE statistics cover: ``exposure_ev`` (EV; None:
    0 EV for classic renders, auto exposure for physical ones), ``tone`` (``clip`` or
    ``reinhard``), the headline ``objects`` less ``exclude`` (as ``spectral compare``'s
    options), the top of the ΔE maps' colour bar ``vmax`` (ΔE) and ``max_bytes``, the
    size above which the cube is reduced."""

    exposure_ev: float | None = None
    tone: str = "clip"
    objects: Sequence[str] | None = None
    exclude: Sequence[str] | None = None
    vmax: float = DELTA_E_RANGE
    max_bytes: int = PAGE_MAX_BYTES

    def __post_init__(self) -> None:
        if self.tone not in TONES:
            raise SpectralError(f"--tone {self.tone!r}; expected one of {', '.join(TONES)}")
        if self.exposure_ev is not None and not math.isfinite(self.exposure_ev):
            raise SpectralError(f"--exposure {self.exposure_ev!r}; expected a finite EV")
        if not (math.isfinite(self.vmax) and self.vmax > 0):
            raise SpectralError(f"--vmax {self.vmax!r}; expected a number of ΔE above 0")


@dataclass(frozen=True, eq=False)
class ViewDifference:
    """The ΔE 2000 of image ``b`` against image ``a`` (keys of the page's images): per pixel
    ``values`` (H, W), the report of ``spectral compare`` and the pixels its statistics
    count (``headline``, (H, W) bool)."""

    label: str
    a: str
    b: str
    values: NDArray[np.float64]
    report: dict
    headline: NDArray[np.bool_]
    stats_file: str | None = None
    scale_where: NDArray[np.bool_] | None = None
    """The pixels (H, W) whose luminance sets a physical-flavour ΔE's scale (compare's
    :func:`~spectral.analysis.compare.scale_pixels`); None: no scale (classic, or no ids)."""
    headline_ids: tuple[int, ...] | None = None
    """The object ids the statistics count (None: every pixel)."""


@dataclass(frozen=True)
class PageSummary:
    """What :func:`write_view_page` wrote: the page's size in bytes, the cube's stride (1:
    every pixel; None: no cube) and the notes the page states."""

    path: Path
    bytes: int
    cube_stride: int | None
    notes: tuple[str, ...] = field(default_factory=tuple)


def page_images(renders: Sequence[ViewRender]) -> list[tuple[str, str, int, str, LoadedRender]]:
    """(key, label, render index, model, image) of every image, in the page's order."""
    several = len(renders) > 1
    found = []
    for r, render in enumerate(renders):
        for model, image in render.images.items():
            label = MODEL_LABELS.get(model, model)
            if model == "spectral" and image.projected:
                label += f" (projected from {Path(image.source).name})"
            found.append((f"i{len(found)}", f"{render.name} · {label}" if several else label,
                          r, model, image))  # fmt: skip
    return found


def view_differences(inputs: ViewInputs, options: PageOptions) -> list[ViewDifference]:
    """The ΔE 2000 maps the page shows, each computed as ``spectral compare`` computes it:
    in each render, the RGB model and the camera against the spectral model; without such
    a pair, the second image against the first. A ``stats.json`` given for a pair chooses
    its objects (its ``included``) and must agree with what the images give."""
    images = page_images(inputs.renders)
    pairs = []
    for r in range(len(inputs.renders)):
        keys = {model: key for key, _, i, model, _ in images if i == r}
        for first, second in PAIRS:
            if first in keys and second in keys:
                pairs.append((keys[first], keys[second]))
    if not pairs and len(images) >= 2:
        pairs.append((images[0][0], images[1][0]))
    by_key = {key: (label, image) for key, label, _, _, image in images}
    unused = dict(inputs.stats)
    found = []
    for a_key, b_key in pairs:
        (a_label, a), (b_label, b) = by_key[a_key], by_key[b_key]
        stats_file, stats = _stats_for(unused, a, b)
        objects, exclude = options.objects, options.exclude
        if stats is not None:
            objects, exclude = _stats_selection(stats_file, stats)
        report, values = compare_loaded(a, b, "de2000", None, objects, exclude)
        if stats is not None:
            _check_stats(stats_file, stats, report)
        label = f"ΔE 2000 · {b_label} vs {a_label}"
        where = None
        if report["delta_e_scale"] is not None and a.object_id is not None:
            chosen = select_objects(a.object_names, objects, exclude)
            where = scale_pixels(a.object_id, chosen, emitter_ids(a.attributes))
        headline, ids = _headline(a, report)
        found.append(
            ViewDifference(label, a_key, b_key, values, report, headline, stats_file, where, ids)
        )
    if unused:
        path, report = next(iter(unused.items()))
        raise SpectralError(
            f"{path}: compares {Path(str(report['a'])).name} and {Path(str(report['b'])).name}, "
            "not a pair the page shows; expected the stats.json of spectral compare of the "
            "spectral model against the RGB model or the camera"
        )
    return found


def _stats_for(unused: dict, a: LoadedRender, b: LoadedRender):
    names = (Path(a.source).name, Path(b.source).name)
    for path, report in list(unused.items()):
        if (Path(str(report["a"])).name, Path(str(report["b"])).name) == names:
            del unused[path]
            return path, report
    return None, None


def _stats_selection(path: str, report: dict):
    """The ``objects`` and ``exclude`` that give ``report``'s statistics again."""
    if report.get("metric") != "de2000":
        raise SpectralError(
            f"{path}: metric {report.get('metric')!r}; the page shows ΔE 2000 (spectral "
            "compare --metric de2000)"
        )
    over = str(report.get("statistics_over", ""))
    if over.startswith("the pixels of the mask"):
        raise SpectralError(f"{path}: made with --mask; the page takes object selections only")
    included = report.get("included")
    if isinstance(included, list) and included:
        return [str(n) for n in included], None
    return None, None


def _check_stats(path: str, given: dict, report: dict) -> None:
    """A SpectralError when a stats.json's statistics are not those the images give."""
    ours, theirs = report["stats"], given.get("stats", {})
    for key, value in ours.items():
        other = theirs.get(key) if isinstance(theirs, dict) else None
        if not isinstance(other, int | float) or not math.isclose(
            other, value, rel_tol=1e-9, abs_tol=1e-12
        ):
            raise SpectralError(
                f"{path}: its ΔE {key} is {other!r}, but the images give {value!r}; expected "
                "the stats.json of these two files (compare them again)"
            )


def _headline(a: LoadedRender, report: dict) -> tuple[NDArray[np.bool_], tuple[int, ...] | None]:
    """The pixels (H, W) the report's statistics count, and the object ids they are of
    (None: every pixel)."""
    shape = a.rgb.shape[:2]
    if "included" not in report or a.object_id is None:
        return np.ones(shape, dtype=bool), None
    names = list(a.object_names)
    chosen = select_objects(names, report["included"] or None) if names else ()
    return np.isin(a.object_id, np.asarray(chosen, dtype=np.int64)), tuple(chosen)


# --- the page's data ----------------------------------------------------------------------


def pack(array: NDArray, level: int = 6) -> tuple[dict, str]:
    """(description, base64 text) of ``array``: its little-endian bytes split into byte
    planes, deflated (zlib format). The description gives ``dtype`` and ``shape``."""
    data = np.ascontiguousarray(array)
    dtype = data.dtype.newbyteorder("<")
    raw = np.frombuffer(data.astype(dtype, copy=False).tobytes(), dtype=np.uint8)
    size = dtype.itemsize
    planes = raw.reshape(-1, size).T.tobytes() if size > 1 else raw.tobytes()
    text = base64.b64encode(zlib.compress(planes, level)).decode("ascii")
    return {"dtype": dtype.name, "shape": list(data.shape), "planes": size}, text


def cube_stride(height: int, width: int, bands: int, budget: int) -> int:
    """The smallest k (>= 1) such that every k-th pixel's spectrum in each direction
    (float32 bands, base64 without compression) fits in ``budget`` bytes."""
    k = 1
    while math.ceil(height / k) * math.ceil(width / k) * bands * 4 * 4 / 3 > budget:
        k += 1
    return k


def space_data(space: ColourSpace) -> dict:
    """The matrices and constants the page's display and chromaticities need."""
    srgb = colour_space("srgb-linear")
    matrix = srgb.matrix_from_xyz @ space.matrix_to_xyz
    same = np.allclose(matrix, np.eye(3), rtol=0, atol=1e-12)  # as display_linear decides
    luma = srgb.matrix_to_xyz[1]
    return {
        "name": space.name,
        "toXyz": space.matrix_to_xyz.ravel().tolist(),
        "toSrgb": None if same else matrix.ravel().tolist(),
        "luma": luma.tolist(),
        "lumaSum": float(luma.sum()),
        "white": list(space.white_xy),
        "primaries": list(space.primaries_xy) if space.primaries_xy is not None else None,
    }


def spectral_locus(observer: str) -> list[list[float]]:
    """The spectral locus (x, y) of ``observer``, 360–830 nm every 5 nm."""
    bars = cmfs(WavelengthGrid(360.0, 830.0, 5.0), observer)
    total = bars.sum(axis=-1)
    keep = total > 1e-6
    xy = bars[keep, :2] / total[keep, None]
    return np.round(xy, 6).tolist()


def colour_map(name: str) -> list[int]:
    """The matplotlib colour map ``name`` as 256 RGB triples (0–255), flattened."""
    from .plots import pyplot

    table = pyplot().get_cmap(name)(np.linspace(0.0, 1.0, 256))[:, :3]
    return np.rint(table * 255).astype(int).ravel().tolist()


def relight_note(render: ViewRender) -> str:
    """What the page says about relighting ``render``."""
    if render.relighting is not None:
        relit = " and ".join(MODEL_LABELS.get(m, m) for m in render.relighting.models)
        said = (
            "Relighting: choose each light's spectrum under Relight (the CIE illuminants, "
            "blackbodies and LEDs the project knows, on the render's grid): the "
            f"{relit} and their ΔE map are recomputed exactly from the direct render's "
            "per-pixel factors (the products of each light with each material made as the "
            "render made them)."
        )
        if "camera" in render.images:
            said += (
                " The camera's image and its ΔE map stay as rendered (its development is not "
                "relit)."
            )
        if render.cube is not None:
            said += " The probe's spectrum is the rendered one."
        return said
    if render.relight_note is not None:
        return render.relight_note
    integrator = render.attributes.get("spectralIntegrator")
    if integrator == "direct":
        return (
            "Relighting: not from these files (a direct-lit render can be relit exactly, but "
            "its EXRs do not hold the per-light factors; make the page with spectral render "
            "… --view, or show the render in a notebook, to relight it)."
        )
    if integrator in ("whitted", "path"):
        return f"Relighting: not possible ({integrator} integrator: light paths bounce)."
    return "Relighting: not possible (the files do not say which integrator made them)."


def render_data(render: ViewRender, observer: str) -> dict:
    """The page's description of one render (its headers' scene, lights and flavour)."""
    attributes = render.attributes
    first = next(iter(render.images.values()))
    return {
        "name": render.name,
        "scene": str(attributes.get("spectralScene", "")),
        "lights": str(attributes.get("spectralLights", "")),
        "shading": str(attributes.get("spectralShading", "")),
        "units": str(attributes.get("spectralUnits", "")),
        "integrator": str(attributes.get("spectralIntegrator", "")),
        "observer": observer,
        "objectNames": list(first.object_names),
        "relight": relight_note(render),
        "relighting": None,
    }


def initial_display(inputs: ViewInputs, options: PageOptions) -> tuple[float, str]:
    """(EV, note) the page opens with: the EV asked; else 0 EV, or for physical-flavour
    renders (radiance far below 1) the auto exposure of the first image over its objects."""
    first = next(iter(inputs.renders[0].images.values()))
    if options.exposure_ev is not None:
        return float(options.exposure_ev), ""
    if first.attributes.get("spectralShading") != "physical":
        return 0.0, ""
    hit = first.object_id >= 0 if first.object_id is not None else None
    if hit is not None and not hit.any():
        hit = None
    shown = choose_display(DisplayOptions(auto_percentile=99.0), first.rgb, first.space, 0.0, hit)
    return shown.exposure_ev, f"auto exposure {shown.exposure_ev:+.2f} EV: {shown.auto}"


def page_data(inputs: ViewInputs, options: PageOptions) -> tuple[dict, dict[str, str]]:
    """(the page's description, its arrays as base64 text by id)."""
    renders = inputs.renders
    images = page_images(renders)
    differences = view_differences(inputs, options)
    first = images[0][4]
    height, width = first.rgb.shape[:2]
    blobs: dict[str, str] = {}
    shapes: dict[str, dict] = {}

    def add(array: NDArray, lazy: bool = False) -> str:
        key = f"b{len(blobs)}"
        shapes[key], blobs[key] = pack(array)
        if lazy:  # decoded when first needed (relighting), not when the page opens
            shapes[key]["lazy"] = True
        return key

    ev, ev_note = initial_display(inputs, options)
    notes = [ev_note] if ev_note else []
    data: dict = {
        "scaleRuleTemplate": delta_e_scale_note(1.0).replace("1)", "{scale})"),
        "scalePercentile": DELTA_E_PERCENTILE,
        "width": width,
        "height": height,
        "space": space_data(first.space),
        "display": {"ev": ev, "tone": options.tone, "note": ev_note},
        "images": [],
        "renders": [],
        "differences": [],
        "falseColour": list(FALSE_COLOUR_STOPS),
        "colourMaps": {"magma": colour_map("magma"), "viridis": colour_map("viridis")},
        "notes": notes,
        "blobs": shapes,
    }
    for key, label, r, model, image in images:
        data["images"].append({
            "key": key, "label": label, "render": r, "model": model,
            "source": image.source, "blob": add(image.rgb.astype(np.float32)),
        })  # fmt: skip
    observers = []
    for render in renders:
        observer = render.attributes.get("spectralObserver")
        observer = observer if observer in OBSERVER_NAMES else "cie1931"
        observers.append(observer)
        described = render_data(render, observer)
        ids = next((i.object_id for i in render.images.values() if i.object_id is not None), None)
        described["ids"] = add(ids.astype(np.int32)) if ids is not None else None
        described["cube"] = None
        if render.relighting is not None:
            keys = {model: key for key, _, i, model, _ in images if i == r}
            described["relighting"] = relighting_data(render.relighting, keys, add)
        data["renders"].append(described)
    vmax = options.vmax
    for d, difference in enumerate(differences):
        counted = difference.values[difference.headline]
        top = max(float(counted.max()) if counted.size else 0.0, 1e-9)
        counts, edges = np.histogram(counted, bins=HISTOGRAM_BINS, range=(0.0, top))
        report = difference.report
        data["differences"].append({
            "key": f"d{d}", "label": difference.label, "a": difference.a, "b": difference.b,
            "blob": add(difference.values.astype(np.float32)), "vmax": vmax,
            "stats": report["stats"], "pixels": report["pixels"],
            "statisticsOver": report["statistics_over"], "regions": report["regions"],
            "scaleRule": report["delta_e_scale_rule"], "statsFile": difference.stats_file,
            "histogram": {"edges": edges.tolist(), "counts": counts.tolist()},
            "headlineIds": None if difference.headline_ids is None else
            list(difference.headline_ids), "scale": report["delta_e_scale"],
            "scaleWhere": None if difference.scale_where is None else
            add(difference.scale_where.astype(np.uint8), lazy=True),
        })  # fmt: skip
    data["locus"] = spectral_locus(observers[0])
    # The cubes take what is left of the page's size, every k-th pixel when that is short.
    used = sum(len(t) for t in blobs.values()) + len(json.dumps(data))
    cubes = [(r, render.cube) for r, render in enumerate(renders) if render.cube is not None]
    for r, cube in cubes:
        bands = cube.spectra.shape[-1]
        budget = max((options.max_bytes - used) // len(cubes), options.max_bytes // CUBE_MIN_SHARE)
        k = cube_stride(height, width, bands, budget)
        kept = cube.spectra[::k, ::k]
        data["renders"][r]["cube"] = {
            "blob": add(kept), "wavelengths": cube.wavelengths_nm.tolist(), "stride": k,
            "units": cube.units, "source": cube.source,
        }  # fmt: skip
        if k > 1:
            notes.append(
                f"{Path(cube.source).name}: the page keeps every {k}th pixel's spectrum in "
                f"each direction ({kept.shape[1]}x{kept.shape[0]} of {width}x{height}), so "
                f"that the page stays near {options.max_bytes / 1e6:.0f} MB; the probe shows "
                "the spectrum of the kept pixel at the top left of the pixel's block"
            )
        used += len(blobs[data["renders"][r]["cube"]["blob"]])
    if not cubes:
        notes.append(
            "No spectral EXR: the probe shows colours only (render with --spectral-exr "
            "NAME.spectrum.exr and give it to spectral view to see spectra)."
        )
    data["title"] = page_title(renders)
    return data, blobs


def relighting_data(relighting, keys: dict[str, str], add) -> dict:
    """The page's description of a render's relighting (:class:`~spectral.renderer.relight.
    Relighting`): the images it relights (``keys``: model → image key), the offered
    spectra, each light's products (float64) and the factors (float32), their arrays added
    by ``add`` to be decoded when the page first relights."""
    factors = relighting.factors
    lights = []
    for light in relighting.lights:
        lights.append({
            "label": light.label, "kind": light.kind, "spectrum": light.spectrum,
            "column": light.column, "rendered": light.rendered,
            "products": int(light.own.shape[-2]),
            "own": add(light.own, lazy=True), "under": add(light.under, lazy=True),
        })  # fmt: skip
    f32 = np.float32
    return {
        "images": [keys[model] for model in relighting.models],
        "models": list(relighting.models),
        "materials": relighting.materials,
        "names": list(relighting.names),
        "families": list(relighting.families),
        "wavelengths": relighting.wavelengths_nm.tolist(),
        "spectra": add(relighting.spectra.astype(f32)),
        "lights": lights,
        "factors": {
            "entries": factors.entries,
            "lights": int(factors.diffuse.shape[0]),
            "count": add(factors.count, lazy=True),
            "material": add(factors.material, lazy=True),
            "weight": add(factors.weight.astype(f32), lazy=True),
            "diffuse": add(factors.diffuse.astype(f32), lazy=True),
            "specular": add(factors.specular.astype(f32), lazy=True),
        },
    }


def page_title(renders: Sequence[ViewRender]) -> str:
    """The renders' names, their scene and lights, e.g. "two_lights · lights led:460, …"."""
    parts = []
    for render in renders:
        scene = Path(str(render.attributes.get("spectralScene", "") or render.name)).name
        lights = render.attributes.get("spectralLights")
        part = render.name if scene == render.name else f"{render.name} ({scene})"
        parts.append(part + (f" · lights {lights}" if lights else ""))
    return " | ".join(parts)


def page_html(data: dict, blobs: dict[str, str]) -> str:
    """The page: its description as JSON, the arrays as base64 in script elements the
    browser does not run, the style and the script inlined."""
    style = (_ASSETS / "page.css").read_text(encoding="utf-8")
    script = (_ASSETS / "page.js").read_text(encoding="utf-8")
    described = json.dumps(data, allow_nan=False, ensure_ascii=False).replace("</", "<\\/")
    arrays = "\n".join(
        f'<script type="application/octet-stream" id="{key}">{text}</script>'
        for key, text in blobs.items()
    )
    title = html.escape(data["title"])
    return (
        PAGE_TEMPLATE.replace("{title}", title)
        .replace("{style}", style)
        .replace("{data}", described)
        .replace("{arrays}", arrays)
        .replace("{script}", script)
    )


PAGE_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; \
script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:; \
connect-src data: blob:">
<title>spectral view · {title}</title>
<style>
{style}
</style>
</head>
<body>
<noscript>This page needs JavaScript to show the renders.</noscript>
<script type="application/json" id="view-data">{data}</script>
{arrays}
<script>
{script}
</script>
</body>
</html>
"""


def view_page(inputs: ViewInputs, options: PageOptions | None = None) -> tuple[bytes, dict]:
    """The comparison page of ``inputs`` as UTF-8 bytes, and its description (the JSON the
    page holds: its notes, the cubes' strides).

    Raises
    ------
    SpectralError
        If the images cannot be compared (sizes, spaces, a stats.json of other images).
    """
    data, blobs = page_data(inputs, options or PageOptions())
    return page_html(data, blobs).encode("utf-8"), data


def page_summary(path: Path, encoded: bytes, data: dict) -> PageSummary:
    """What a page of ``encoded`` bytes described by ``data`` holds (:class:`PageSummary`)."""
    strides = [r["cube"]["stride"] for r in data["renders"] if r["cube"] is not None]
    return PageSummary(path, len(encoded), max(strides) if strides else None,
                       tuple(data["notes"]))  # fmt: skip


def write_view_page(path: str | Path, inputs: ViewInputs, options: PageOptions | None = None):
    """Write the comparison page of ``inputs`` to ``path`` (atomically: within an active
    :class:`~spectral.files.OutputSet` it joins the set); return a :class:`PageSummary`.

    Raises
    ------
    SpectralError
        If the images cannot be compared (sizes, spaces, a stats.json of other images) or
        the file cannot be written.
    """
    target = Path(path)
    if target.suffix.lower() not in (".html", ".htm"):
        raise SpectralError(f"{target}: expected a page name ending in .html")
    encoded, data = view_page(inputs, options)
    with atomic_output(target) as tmp:
        tmp.write_bytes(encoded)
    return page_summary(target, encoded, data)

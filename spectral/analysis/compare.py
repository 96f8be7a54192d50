"""Colour differences between two renders: ΔE statistics, difference maps, per-region rows.

Renders are compared in CIE L*a*b* under their space's white (ΔE 2000 by default, or
ΔE 1976), or by RMSE of the linear values. Spectral EXRs are projected to colour first.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.difference import delta_e
from ..colorimetry.observer import OBSERVER_NAMES, check_grid
from ..colorimetry.projection import Projection
from ..colorimetry.spaces import ColourSpace, colour_space
from ..errors import SpectralError, suggest
from ..io.exr import ExrImage, read_exr
from ..io.png import DisplayOptions, far_outside_gamut
from ..spectra.spectrum import DEFAULT_GRID, WavelengthGrid

DELTA_E_METHODS = {"de2000": "CIE 2000", "de76": "CIE 1976", "de94": "CIE 1994"}


@dataclass(frozen=True)
class DeltaEStats:
    """
    Summary of per-sample ΔE values (unitless ΔE units).

    Make one with :meth:`of` from any array of ΔE values (flattened); ``line()`` gives a
    one-line summary, ``as_dict()`` the fields.

    Parameters
    ----------
    count : int
        Number of values.
    mean, median, p95, max : float
        Their mean, median, 95th percentile and maximum, ΔE.
    share_above_1, share_above_2, share_above_5 : float
        The fraction of values above 1, 2 and 5 ΔE, in [0, 1].

    Raises
    ------
    SpectralError
        :meth:`of` raises it for an empty array.

    Examples
    --------
    >>> import spectral as sp
    >>> stats = sp.DeltaEStats.of([0.5, 1.5, 2.5, 6.0])
    >>> stats.count, stats.mean, stats.median, stats.share_above_2
    (4, 2.625, 2.0, 0.5)
    >>> stats.line()
    'mean 2.625  p95 5.475  max 6.000'
    """

    count: int
    mean: float
    median: float
    p95: float
    max: float
    share_above_1: float
    share_above_2: float
    share_above_5: float

    @classmethod
    def of(cls, values: ArrayLike) -> DeltaEStats:
        v = np.asarray(values, dtype=np.float64).ravel()
        if v.size == 0:
            raise SpectralError("no values to summarise (no pixels or samples selected)")
        return cls(
            int(v.size),
            float(v.mean()),
            float(np.median(v)),
            float(np.percentile(v, 95)),
            float(v.max()),
            float(np.mean(v > 1)),
            float(np.mean(v > 2)),
            float(np.mean(v > 5)),
        )

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def line(self) -> str:
        return f"mean {self.mean:.3f}  p95 {self.p95:.3f}  max {self.max:.3f}"


# --- comparing two renders ---------------------------------------------------------------

METRICS = ("de2000", "de76", "rmse")
METRIC_LABELS = {"de2000": "ΔE 2000", "de76": "ΔE 1976", "rmse": "RMSE (linear)"}
# What compare_renders writes into its output folder: difference map, A | B | map, report.
REPORT_FILES = ("difference.png", "side_by_side.png", "stats.json")


@dataclass(frozen=True, eq=False)
class LoadedRender:
    """A render read for comparison: ``rgb`` (H, W, 3) linear values of ``space``;
    ``object_id`` (H, W) and ``object_names`` when the file carries them."""

    source: str
    rgb: NDArray[np.float64]
    space: ColourSpace
    object_id: NDArray[np.int32] | None
    object_names: tuple[str, ...]
    projected: bool
    """True when ``rgb`` was projected from the file's spectral bands."""
    attributes: dict = field(default_factory=dict)
    """The file's header attributes (e.g. ``spectralScene``, ``spectralLights``)."""


def same_space(a: ColourSpace, b: ColourSpace) -> bool:
    """Whether two spaces give the same linear values: same matrix and white (names differ
    between aliases such as 'linear-srgb' and 'srgb-linear')."""
    return bool(
        np.allclose(a.matrix_from_xyz, b.matrix_from_xyz, atol=1e-9)
        and np.allclose(a.white_xy, b.white_xy, atol=1e-9)
    )


def declared_space(image: ExrImage) -> ColourSpace | None:
    """The colour space an EXR declares: our ``colourSpace`` attribute, else a known space
    whose chromaticities match the header's, else None."""
    name = image.attributes.get("colourSpace")
    if isinstance(name, str):
        try:
            return colour_space(name)
        except SpectralError:
            pass
    if image.chromaticities is None:
        return None
    for candidate in ("srgb-linear", "xyz", "acescg", "ACES2065-1", "rec2020", "display-p3"):
        space = colour_space(candidate)
        if np.allclose(space.chromaticities, image.chromaticities, atol=1e-4):
            return space
    return None


def load_render(
    path: str | Path,
    space: str | ColourSpace | None = None,
    observer: str | None = None,
    project_to: ColourSpace | None = None,
) -> LoadedRender:
    """Read an RGB EXR, or a spectral EXR (its bands projected with ``observer`` to
    ``space``, else ``project_to``, else its declared space), for comparison. ``observer``
    defaults to the one the file's ``spectralObserver`` attribute names (what the render
    used), else CIE 1931. ``space`` must agree with what an RGB EXR declares; it defaults
    to the declared space, else linear sRGB. A missing ``NAME.spectral-model.exr`` is read
    as ``NAME.spectral.exr`` (and so on) when that exists: what earlier versions wrote."""
    path = _existing_output(Path(path))
    _refuse_camera_data(path)
    image = read_exr(path)
    wanted = colour_space(space) if isinstance(space, str) else space
    if image.spectra is not None:
        target = wanted or project_to or declared_space(image) or colour_space("srgb-linear")
        if observer is None:
            declared_observer = image.attributes.get("spectralObserver")
            observer = declared_observer if declared_observer in OBSERVER_NAMES else "cie1931"
        check_finite(image.spectra, str(path), [f"{w:g} nm" for w in image.wavelengths_nm])
        rgb = _project_bands(image, target, observer, str(path))
        return LoadedRender(
            str(path), rgb, target, image.object_id, image.object_names, True, image.attributes
        )
    declared = declared_space(image)
    if wanted is not None and declared is not None and not same_space(declared, wanted):
        raise SpectralError(
            f"{path}: the image is in {declared.name!r}, not {wanted.name!r}; compare renders "
            "in the same space (render again with --space)"
        )
    target = declared or wanted or colour_space("srgb-linear")
    rgb = np.asarray(image.rgb, dtype=np.float64)
    check_finite(rgb, str(path), ("R", "G", "B"))
    return LoadedRender(
        str(path), rgb, target, image.object_id, image.object_names, False, image.attributes
    )


CAMERA_DATA_MODELS = ("camera raw", "camera photons")
"""``spectralModel`` values of a render's camera files that are not colour images."""


def _refuse_camera_data(path: Path) -> None:
    """A SpectralError when ``path`` is a camera raw (DN) or photons (e⁻) file: its channels
    are camera signals, not colours of a space, and compared as linear sRGB they gave a
    ΔE of 130; the processed ``NAME.camera.exr`` is the camera's colour image."""
    from ..io.camera import CAMERA_SUFFIXES
    from ..io.exr import read_exr_attributes

    model = read_exr_attributes(path).get("spectralModel")
    if model not in CAMERA_DATA_MODELS:
        return
    kind = model.split()[1]
    name = path.name
    suffix = CAMERA_SUFFIXES[kind]
    stem = name[: -len(suffix)] if name.endswith(suffix) else path.stem
    camera = path.with_name(stem + CAMERA_SUFFIXES["camera"])
    raise SpectralError(
        f"{path}: a camera {kind} file (spectralModel {model!r}: "
        f"{'digital numbers' if kind == 'raw' else 'photo-electrons and photons'}, not the "
        f"colours of a space); compare the camera's processed image, {camera}"
    )


def check_finite(pixels: NDArray, source: str, channels: Sequence[str]) -> None:
    """A SpectralError naming ``source``, the first bad pixel (x, y) and channel, and the
    count, when ``pixels`` (H, W, C) hold NaN or infinite values: statistics over them
    would be NaN."""
    bad = ~np.isfinite(pixels)
    if not bad.any():
        return
    y, x, c = (int(i) for i in np.argwhere(bad)[0])
    pixels_bad = int(bad.any(axis=-1).sum())
    raise SpectralError(
        f"{source}: {pixels_bad} pixel(s) hold NaN or infinite values, the first at "
        f"x={x}, y={y} ({channels[c]} = {pixels[y, x, c]}); expected finite values"
    )


def _existing_output(path: Path) -> Path:
    """``path``, or the same output under the other naming when only that exists."""
    from ..io.naming import other_naming

    other = other_naming(path)
    if not path.exists() and other is not None and other.is_file():
        return other
    return path


def _project_bands(image: ExrImage, space: ColourSpace, observer: str, source: str):
    wl = image.wavelengths_nm
    steps = np.diff(wl)
    if wl.size < 2 or not np.allclose(steps, steps[0], rtol=1e-6):
        raise SpectralError(f"{source}: spectral bands must be evenly spaced to be projected")
    try:
        grid = WavelengthGrid(float(wl[0]), float(wl[-1]), float(steps[0]))
        check_grid(grid, observer)
    except SpectralError as exc:
        raise SpectralError(f"{source}: spectral bands: {exc}") from None
    return Projection.create(grid, observer, space)(image.spectra.astype(np.float64))


DELTA_E_PERCENTILE = 99.0
"""Physical-flavour images (absolute radiance, Y ≪ 1) are compared on the scale where this
percentile of luminance Y over the headline object pixels of the first image is 1."""


def delta_e_scale(linear: ArrayLike, space: ColourSpace, where: ArrayLike | None) -> float:
    """The factor (unitless; 1/(W·sr⁻¹·m⁻²) for radiance) that both images of a
    physical-flavour ΔE are multiplied by: the one that puts the 99th percentile of Y over
    the pixels ``where`` (H, W; None: all) of ``linear`` (the spectral, first image) at 1,
    auto-exposure's rule. ΔE on absolute radiance (Y ≈ 1e-4) reads near zero, as CIELAB
    takes such colours for near black. 1 when those pixels are black. ``where`` should
    leave out the pixels that see a light (:func:`scale_pixels`): their share of an image
    changes with its size, and the percentile would jump onto them."""
    from ..io.png import auto_exposure

    _, level = auto_exposure(linear, space, DELTA_E_PERCENTILE, where)
    scale = 1.0 / level if level > 0 else 1.0
    return scale if np.isfinite(scale) else 1.0


EMITTERS_KEY = "spectralEmitters"
"""EXR attribute: the object ids (comma-separated) of the area lights, when there are any."""


def light_pixels(object_id: NDArray, emitters: Sequence[int]) -> NDArray[np.bool_]:
    """The pixels (H, W) that see a light: those whose object is one of ``emitters`` (ids)
    and their eight neighbours (an edge pixel's samples see the light in part)."""
    seen = np.isin(object_id, np.asarray(emitters, dtype=np.int64))
    if not seen.any():
        return seen
    grown = seen.copy()
    height, width = seen.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            src = seen[max(0, -dy) : height - max(0, dy), max(0, -dx) : width - max(0, dx)]
            grown[max(0, dy) : height - max(0, -dy), max(0, dx) : width - max(0, -dx)] |= src
    return grown


def scale_pixels(
    object_id: NDArray, chosen: Sequence[int], emitters: Sequence[int] = ()
) -> NDArray[np.bool_]:
    """The pixels (H, W) :func:`delta_e_scale` reads: those of the ``chosen`` objects (ids)
    that do not see a light (:func:`light_pixels` of ``emitters``)."""
    return np.isin(object_id, np.asarray(chosen, dtype=np.int64)) & ~light_pixels(
        object_id, emitters
    )


def emitter_ids(attributes: dict) -> tuple[int, ...]:
    """The area lights' object ids an EXR's attributes name (:data:`EMITTERS_KEY`)."""
    text = str(attributes.get(EMITTERS_KEY, "") or "")
    return tuple(int(v) for v in text.split(",") if v.strip().lstrip("-").isdigit())


def delta_e_scale_note(scale: float) -> str:
    """What a printed or stored ΔE of physical-flavour images was computed on."""
    return (
        f"ΔE on the scale where the {DELTA_E_PERCENTILE:g}th percentile of Y over the "
        "headline objects of the spectral (first) image, less the pixels that see a light, "
        f"is 1 (both images × {scale:.6g})"
    )


def difference_map(
    a: LoadedRender, b: LoadedRender, metric: str = "de2000", scale: float = 1.0
) -> NDArray:
    """Per-pixel difference (H, W) of two loaded renders by ``metric``; a ΔE after
    multiplying both by ``scale`` (:func:`delta_e_scale`; RMSE stays in the images' units)."""
    if a.rgb.shape != b.rgb.shape:
        raise SpectralError(
            f"{b.source} is {b.rgb.shape[1]}x{b.rgb.shape[0]} but {a.source} is "
            f"{a.rgb.shape[1]}x{a.rgb.shape[0]}; expected renders of the same size"
        )
    if not same_space(a.space, b.space):
        raise SpectralError(
            f"{a.source} is in {a.space.name!r} but {b.source} in {b.space.name!r}; "
            "expected renders in the same space (render again with --space)"
        )
    if metric == "rmse":
        return np.sqrt(np.mean((a.rgb - b.rgb) ** 2, axis=-1))
    if metric not in DELTA_E_METHODS:
        raise SpectralError(f"unknown metric {metric!r}; expected one of {', '.join(METRICS)}")
    from ..progress import current

    rgb_a, rgb_b = (a.rgb, b.rgb) if scale == 1.0 else (a.rgb * scale, b.rgb * scale)
    return delta_e(rgb_a, rgb_b, a.space, DELTA_E_METHODS[metric], progress=current())


def region_rows(values: NDArray, labels: NDArray, names: dict[int, str]) -> list[dict]:
    """Statistics per labelled region (label >= 0), one row per label."""
    rows = []
    for label in np.unique(labels):
        if label < 0:
            continue
        stats = DeltaEStats.of(values[labels == label])
        rows.append(
            {"id": int(label), "name": names.get(int(label), f"region {label}"), **stats.as_dict()}
        )
    return rows


# --- object selection and per-object tables ----------------------------------------------

OBJECT_ROWS_SHOWN = 10
"""Rows of a per-object table printed by default (worst first); JSON holds them all."""


def object_aliases(label: str) -> tuple[str, ...]:
    """Names that pick an object: its label (``sphere 2 (dark skin)``), and for a label of
    that form its material (``dark skin``) and its kind and number (``sphere 2``)."""
    found = re.fullmatch(r"(\w+ \d+) \((.*)\)", label)
    return (label, found.group(2), found.group(1)) if found else (label,)


BACKGROUND_KIND = "plane"
"""Objects of this kind (infinite planes: a floor, a wall) act as the background: they fill
much of an image, nearly alike in both models, and would dilute a ΔE headline. Left out of
it by default (still listed as rows); ``--objects`` names them, ``--objects all`` takes
every object."""

ALL_OBJECTS = "all"
"""The ``--objects`` name that takes every object, infinite planes included."""


def is_background_object(label: str) -> bool:
    """Whether the object labelled ``label`` is an infinite plane. Labels start with the
    object's kind (``plane 1 (floor)``), in renders and in the EXRs' ``objectNames``; an
    object given its own ``name`` in the scene is never taken for one."""
    return re.fullmatch(rf"{BACKGROUND_KIND} \d+ \(.*\)", label) is not None


def select_objects(
    names: Sequence[str],
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
) -> tuple[int, ...]:
    """Indices into ``names`` (object labels) of the objects whose pixels count: those
    ``objects`` names (``all``: every object; default every object but the infinite planes,
    :func:`is_background_object`, or all when there are only planes), less those
    ``exclude`` names. A name matches an object's label, material or kind and number
    (:func:`object_aliases`), ignoring case; an unknown name is a SpectralError naming it,
    with close names suggested."""

    def matching(name: str, option: str) -> set[int]:
        key = name.strip().lower()
        hits = {i for i, label in enumerate(names) if key in map(str.lower, object_aliases(label))}
        if not hits:
            choices = [a for label in names for a in object_aliases(label)]
            listed = ", ".join(repr(n) for n in names[:OBJECT_ROWS_SHOWN])
            more = ", …" if len(names) > OBJECT_ROWS_SHOWN else ""
            raise SpectralError(
                f"{option} {name!r}: no such object{suggest(name, choices)}; expected an "
                f"object's name or material: {listed or 'none'}{more}"
            )
        return hits

    chosen = {i for i, label in enumerate(names) if not is_background_object(label)}
    if not chosen or (objects and any(n.strip().lower() == ALL_OBJECTS for n in objects)):
        chosen = set(range(len(names)))
    elif objects:
        chosen = set().union(*(matching(n, "--objects") for n in objects))
    for name in exclude or ():
        chosen -= matching(name, "--exclude")
    if not chosen:
        raise SpectralError("--objects/--exclude leave no objects to compare")
    return tuple(sorted(chosen))


@dataclass(frozen=True)
class ObjectStatistics:
    """ΔE over the pixels of the selected objects (the background never counts), and one
    row per object seen in the image (``included`` says whether it is in ``stats``)."""

    stats: DeltaEStats
    pixels: int
    included: tuple[str, ...]
    excluded: tuple[str, ...]
    rows: tuple[dict, ...]
    """Per object, by id: id, name, count, mean, median, p95, max, shares, included."""

    def describe(self) -> str:
        """What the headline covers, e.g. ``24 of 25 objects (without plane 1 (floor)),
        99632 pixels; background left out``."""
        total = len(self.included) + len(self.excluded)

        def listed(names: tuple[str, ...]) -> str:
            return ", ".join(names[:3]) + (", …" if len(names) > 3 else "")

        if not self.excluded:
            what = f"all {total} objects"
        elif len(self.excluded) <= len(self.included):
            what = f"{len(self.included)} of {total} objects (without {listed(self.excluded)})"
        else:
            what = f"{len(self.included)} of {total} objects (only {listed(self.included)})"
        return f"{what}, {self.pixels} pixels; background left out"

    def as_dict(self) -> dict:
        return {
            "pixels": self.pixels,
            "included": list(self.included),
            "excluded": list(self.excluded),
            "stats": self.stats.as_dict(),
            "objects": [dict(r) for r in self.rows],
        }


def object_statistics(
    values: NDArray,
    object_id: NDArray,
    names: Sequence[str],
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
) -> ObjectStatistics:
    """Statistics of per-pixel ``values`` (e.g. ΔE, (H, W)) over the object pixels
    (``object_id`` >= 0) of the objects :func:`select_objects` picks, with per-object rows."""
    chosen = select_objects(names, objects, exclude)
    inside = np.isin(object_id, chosen)
    if not inside.any():
        picked = ", ".join(repr(names[i]) for i in chosen)
        raise SpectralError(f"the objects selected ({picked}) cover no pixels of the image")
    rows = tuple(
        dict(r, included=r["id"] in chosen)
        for r in region_rows(values, object_id, dict(enumerate(names)))
    )
    return ObjectStatistics(
        DeltaEStats.of(values[inside]),
        int(inside.sum()),
        tuple(names[i] for i in chosen),
        tuple(n for i, n in enumerate(names) if i not in chosen),
        rows,
    )


def noise_floor(
    result,
    scale: float | None,
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
) -> tuple[int, dict[str, ObjectStatistics]]:
    """The Monte Carlo noise floor of a path-traced two-model ``result`` (a
    :class:`~spectral.renderer.direct.RenderResult`): ΔE 2000 per model between it and a
    second render with the next seed, on the same ``scale`` (of the model difference) and
    over the same objects. A model difference below it is noise, not the model. Returns
    (the other seed, statistics per model)."""
    from ..renderer.render import render

    camera = result.camera
    seed = camera.seed + 1 if camera.seed < 2**63 - 1 else camera.seed - 1
    space = result.space.name
    other = render(
        result.scene, ("spectral", "rgb"), "fast", space, camera=camera.with_seed(seed),
        progress=False,
    )  # fmt: skip
    names = [obj.label for obj in result.scene.objects]
    factor = 1.0 if scale is None else scale
    found = {}
    for model in ("spectral", "rgb"):
        de = delta_e(result.images[model] * factor, other.images[model] * factor, result.space)
        found[model] = object_statistics(de, result.object_id, names, objects, exclude)
    return seed, found


def object_table(
    columns: dict[str, Sequence[dict]],
    limit: int | None = OBJECT_ROWS_SHOWN,
    more: str = "",
    what: str = "object",
    keys: Sequence[str] | None = None,
) -> list[str]:
    """Lines of a per-object table, worst first: one column group per entry of ``columns``
    (e.g. per illuminant; rows as :func:`region_rows` gives them, matched by id), sorted by
    the largest mean over the groups; the ``limit`` worst rows, then the rows left out of
    the headline statistics (marked; up to ``limit`` of them), then a line saying how many
    rows are not shown (and ``more``, where to find them). ``keys``: each group's columns
    (default mean, p95 and max for one group, mean and max for several)."""
    if keys is None:
        keys = ("mean", "p95", "max") if len(columns) == 1 else ("mean", "max")
    by_id: dict[int, dict[str, dict]] = {}
    for title, rows in columns.items():
        for row in rows:
            by_id.setdefault(row["id"], {})[title] = row
    order = sorted(by_id, key=lambda i: -max(r["mean"] for r in by_id[i].values()))
    heads = [f"{title} {key}".strip() for title in columns for key in keys]
    width = max(8, *(len(h) for h in heads))
    shown = order[:limit]
    # Rows left out of the headline are listed too (after the worst), so that what the
    # headline leaves out, and by how much it differs, stays visible.
    left_out = [i for i in order[len(shown) :] if not _included(by_id[i])]
    listed = shown + left_out[:limit]
    # The name column fits the longest name listed: a label is never cut.
    names = [next(iter(by_id[i].values()))["name"] for i in listed]
    column = max(30, len(what), *(len(n) for n in names)) if names else max(30, len(what))
    lines = [f"  {what:<{column}} {'pixels':>7} " + " ".join(f"{h:>{width}}" for h in heads)]
    for i in listed:
        group = by_id[i]
        first = next(iter(group.values()))
        cells = [
            f"{group[t][k]:{width}.3f}" if t in group else f"{'–':>{width}}"
            for t in columns
            for k in keys
        ]
        mark = "" if _included(group) else "  (left out)"
        lines.append(f"  {first['name']:<{column}} {first['count']:7d} " + " ".join(cells) + mark)
    hidden = len(order) - len(shown) - len(left_out[:limit])
    if hidden:
        lines.append(f"  … {hidden} more {what}(s){f' ({more})' if more else ''}")
    return lines


def _included(group: dict[str, dict]) -> bool:
    return all(row.get("included", True) for row in group.values())


def read_mask(path: str | Path, shape: tuple[int, int]) -> NDArray[np.int64]:
    """Labels (H, W) from a mask image (PNG or EXR; first channel): 0 is outside, every
    other value a region."""
    path = Path(path)
    if path.suffix.lower() == ".exr":
        image = read_exr(path)
        plane = image.rgb[..., 0] if image.rgb is not None else image.spectra[..., 0]
    else:
        import io
        import warnings

        from PIL import Image, UnidentifiedImageError

        from ..files import IMAGE_MAX_BYTES, read_bytes

        data = read_bytes(path, "mask image", IMAGE_MAX_BYTES)
        try:
            with warnings.catch_warnings():
                # Pillow warns, then refuses, on images of many pixels (decompression bombs);
                # the size is checked against the renders' before any pixel is decoded.
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                with Image.open(io.BytesIO(data)) as img:
                    width, height = img.size
                    if (height, width) != shape:
                        raise SpectralError(
                            f"{path}: mask is {width}x{height}, the renders "
                            f"{shape[1]}x{shape[0]}; expected the same size"
                        )
                    plane = np.asarray(img)
        except (OSError, UnidentifiedImageError, Image.DecompressionBombError) as exc:
            raise SpectralError(f"{path}: cannot read mask image ({exc})") from None
        if plane.ndim == 3:
            plane = plane[..., 0]
    if plane.shape != shape:
        raise SpectralError(
            f"{path}: mask is {plane.shape[1]}x{plane.shape[0]}, the renders "
            f"{shape[1]}x{shape[0]}; expected the same size"
        )
    return np.rint(np.asarray(plane, dtype=np.float64)).astype(np.int64)


def compare_loaded(
    a: LoadedRender,
    b: LoadedRender,
    metric: str = "de2000",
    mask: str | Path | None = None,
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
) -> tuple[dict, NDArray[np.float64]]:
    """The report of :func:`compare_renders` for two renders read already (or made in
    memory, as ``spectral render --view`` does), and the per-pixel difference (H, W) its
    statistics summarise: ΔE of ``b`` against ``a`` on the physical-flavour scale where
    both are physical (:func:`delta_e_scale`), or the RMSE of the linear values."""
    if metric not in METRICS:
        raise SpectralError(f"unknown metric {metric!r}; expected one of {', '.join(METRICS)}")
    rows: list[dict] = []
    selection: dict = {}
    with_ids = (
        a.object_id is not None
        and b.object_id is not None
        and np.array_equal(a.object_id, b.object_id)
    )
    labels = read_mask(mask, a.rgb.shape[:2]) if mask is not None else None
    scale = None
    physical = all(r.attributes.get("spectralShading") == "physical" for r in (a, b))
    if physical and metric != "rmse":  # as render --model both does: see delta_e_scale
        if labels is not None:
            where = labels != 0
        elif with_ids:
            chosen = select_objects(a.object_names, objects, exclude)
            where = scale_pixels(a.object_id, chosen, emitter_ids(a.attributes))
        else:
            where = None
        scale = delta_e_scale(a.rgb, a.space, where)
    values = difference_map(a, b, metric, 1.0 if scale is None else scale)
    if labels is not None:
        inside = labels != 0
        if not inside.any():
            raise SpectralError(f"{mask}: the mask selects no pixels")
        selection["statistics_over"] = f"the pixels of the mask {mask}"
        if len(np.unique(labels[inside])) > 1:
            rows = region_rows(values, np.where(inside, labels, -1), {})
        stats, pixels = DeltaEStats.of(values[inside]), int(inside.sum())
    elif with_ids:
        found = object_statistics(values, a.object_id, a.object_names, objects, exclude)
        rows = list(found.rows)
        selection = {
            "statistics_over": found.describe(),
            "included": list(found.included),
            "excluded": list(found.excluded),
        }
        stats, pixels = found.stats, found.pixels
    elif objects or exclude:
        which = a if a.object_id is None else b
        raise SpectralError(
            f"{which.source}: the render carries no object ids matching the other's; "
            "--objects/--exclude need two renders of one scene by spectral render"
        )
    else:
        selection["statistics_over"] = "all pixels (the renders carry no common object ids)"
        stats, pixels = DeltaEStats.of(values), int(values.size)
    report = {
        "a": a.source,
        "b": b.source,
        "metric": metric,
        "space": a.space.name,
        "size": [int(values.shape[1]), int(values.shape[0])],
        "pixels": pixels,
        **selection,
        "stats": stats.as_dict(),
        "regions": rows,
        # Physical-flavour renders (both): the factor both were scaled by before the ΔE.
        "delta_e_scale": None if scale is None else scale,
        "delta_e_scale_rule": None if scale is None else delta_e_scale_note(scale),
    }
    # Share of each render's pixels far outside the space's gamut (previews desaturate them).
    outside = {
        k: float(np.mean(far_outside_gamut(r.rgb, r.space))) for k, r in (("a", a), ("b", b))
    }
    report["far_outside_gamut"] = outside
    return report, values


def compare_renders(
    path_a: str | Path,
    path_b: str | Path,
    out_dir: str | Path | None = None,
    space: str | None = None,
    metric: str = "de2000",
    mask: str | Path | None = None,
    exposure_ev: float = 0.0,
    objects: Sequence[str] | None = None,
    exclude: Sequence[str] | None = None,
    display: DisplayOptions | None = None,
) -> dict:
    """Compare two renders; return (and with ``out_dir``, write) the report.

    ``display`` sets the figures' exposure (default ``exposure_ev``), tone curve,
    adaptation (to a light's spectrum name; "scene" needs a scene) and colour bar range
    (default :data:`~spectral.io.png.DELTA_E_RANGE` for ΔE, the map's maximum for RMSE).

    The report holds the overall statistics and per-region rows. With a mask: over the
    mask's pixels, a row per mask value. Else, when both renders carry the same object
    ids: over the object pixels (the background never counts) of the ``objects`` (default
    all but infinite planes, :func:`select_objects`) less the ``exclude`` ones, a row per
    object (``included`` says whether it counts).
    Else over all pixels. ``statistics_over`` says which. ``out_dir`` gets
    ``difference.png`` (map with a colour bar), ``side_by_side.png`` (A | B | map) and
    ``stats.json``.
    """
    if metric not in METRICS:
        raise SpectralError(f"unknown metric {metric!r}; expected one of {', '.join(METRICS)}")
    if mask is not None and (objects or exclude):
        raise SpectralError("give --mask or --objects/--exclude, not both")
    if display is not None and display.adapt_to == "scene":
        raise SpectralError(
            "--adapt-to scene: compare has no scene; give the light's spectrum name, e.g. cie:A"
        )
    a = load_render(path_a, space)
    b = load_render(path_b, space, project_to=a.space)
    report, values = compare_loaded(a, b, metric, mask, objects, exclude)
    if out_dir is not None:
        shown = _report_display(a, display, exposure_ev)
        report["display"] = shown.describe()
        _write_report(Path(out_dir), report, a, b, values, metric, shown, display)
    return report


def _report_display(a: LoadedRender, options: DisplayOptions | None, exposure_ev: float):
    """How the figures show the renders: exposure chosen over A's object pixels when asked."""
    from ..colorimetry.adaptation import adaptation, light_white
    from ..io.png import choose_display

    options = (options or DisplayOptions()).over()
    cat = None
    if options.adapt_to != "none":
        observer = a.attributes.get("spectralObserver")
        observer = observer if observer in OBSERVER_NAMES else "cie1931"
        white = light_white(options.adapt_to, DEFAULT_GRID, observer, ("none",))
        cat = adaptation(white, a.space, options.cat, options.adapt_to)
    hit = a.object_id >= 0 if a.object_id is not None else None
    if hit is not None and not hit.any():
        hit = None
    return choose_display(options, a.rgb, a.space, exposure_ev, hit, cat)


def _report_title(a: LoadedRender, b: LoadedRender) -> str:
    """The renders compared, and the scenes and lights their headers name (once if equal)."""
    title = f"{Path(a.source).name} vs {Path(b.source).name}"
    for key, prefix in (("spectralScene", ""), ("spectralLights", "lights ")):
        said = [r.attributes.get(key) for r in (a, b)]
        said = [v for v in said if isinstance(v, str) and v]
        said = list(dict.fromkeys(Path(v).name if key == "spectralScene" else v for v in said))
        if said:
            title += f" · {prefix}{' vs '.join(said)}"
    return title


def _write_report(out: Path, report, a, b, values, metric, shown, options) -> None:
    from ..files import atomic_output, json_text, output_folder, output_set
    from ..io.png import DELTA_E_RANGE
    from .figures import write_comparison_png, write_heatmap_png

    difference, side_by_side, stats = (out / name for name in REPORT_FILES)
    label = METRIC_LABELS[metric]
    vmax = options.vmax if options is not None else None
    if vmax is None and metric != "rmse":
        vmax = DELTA_E_RANGE  # one scale for every comparison
    title = _report_title(a, b)
    # The three files appear together, and never in place of a render being compared.
    with output_set([(a.source, "first render"), (b.source, "second render")]):
        output_folder(out)
        write_heatmap_png(difference, values, label, vmax, title=title)
        write_comparison_png(
            side_by_side,
            [a.rgb, b.rgb],
            values,
            a.space,
            shown.exposure_ev,
            titles=[Path(a.source).name, Path(b.source).name, label],
            max_delta_e=vmax,
            label=label,
            tone=shown.tone,
            adaptation=shown.adaptation,
            title=f"{title} · {shown.describe()}",
        )
        with atomic_output(stats) as tmp:
            tmp.write_text(json_text(report, str(stats)) + "\n", encoding="utf-8")

"""Colour differences between two renders: ΔE statistics, difference maps, per-region rows.

Renders are compared in CIE L*a*b* under their space's white (ΔE 2000 by default, or
ΔE 1976), or by RMSE of the linear values. Spectral EXRs are projected to colour first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import SpectralError
from .exr import ExrImage, read_exr
from .observer import OBSERVER_NAMES, ColourSpace, Projection, colour_space, delta_e
from .spectrum import WavelengthGrid

DELTA_E_METHODS = {"de2000": "CIE 2000", "de76": "CIE 1976", "de94": "CIE 1994"}


@dataclass(frozen=True)
class DeltaEStats:
    """Summary of per-sample ΔE values (unitless ΔE units)."""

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
    image = read_exr(path)
    wanted = colour_space(space) if isinstance(space, str) else space
    if image.spectra is not None:
        target = wanted or project_to or declared_space(image) or colour_space("srgb-linear")
        if observer is None:
            declared_observer = image.attributes.get("spectralObserver")
            observer = declared_observer if declared_observer in OBSERVER_NAMES else "cie1931"
        check_finite(image.spectra, str(path), [f"{w:g} nm" for w in image.wavelengths_nm])
        rgb = _project_bands(image, target, observer, str(path))
        return LoadedRender(str(path), rgb, target, image.object_id, image.object_names, True)
    declared = declared_space(image)
    if wanted is not None and declared is not None and not same_space(declared, wanted):
        raise SpectralError(
            f"{path}: the image is in {declared.name!r}, not {wanted.name!r}; compare renders "
            "in the same space (render again with --space)"
        )
    target = declared or wanted or colour_space("srgb-linear")
    rgb = np.asarray(image.rgb, dtype=np.float64)
    check_finite(rgb, str(path), ("R", "G", "B"))
    return LoadedRender(str(path), rgb, target, image.object_id, image.object_names, False)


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
    from .image import other_naming

    other = other_naming(path)
    if not path.exists() and other is not None and other.is_file():
        return other
    return path


def _project_bands(image: ExrImage, space: ColourSpace, observer: str, source: str):
    wl = image.wavelengths_nm
    steps = np.diff(wl)
    if wl.size < 2 or not np.allclose(steps, steps[0], rtol=1e-6):
        raise SpectralError(f"{source}: spectral bands must be evenly spaced to be projected")
    grid = WavelengthGrid(float(wl[0]), float(wl[-1]), float(steps[0]))
    return Projection.create(grid, observer, space)(image.spectra.astype(np.float64))


def difference_map(a: LoadedRender, b: LoadedRender, metric: str = "de2000") -> NDArray:
    """Per-pixel difference (H, W) of two loaded renders by ``metric``."""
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
    return delta_e(a.rgb, b.rgb, a.space, DELTA_E_METHODS[metric])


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


def read_mask(path: str | Path, shape: tuple[int, int]) -> NDArray[np.int64]:
    """Labels (H, W) from a mask image (PNG or EXR; first channel): 0 is outside, every
    other value a region."""
    path = Path(path)
    if path.suffix.lower() == ".exr":
        image = read_exr(path)
        plane = image.rgb[..., 0] if image.rgb is not None else image.spectra[..., 0]
    else:
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(path) as img:
                plane = np.asarray(img)
        except (OSError, UnidentifiedImageError) as exc:
            raise SpectralError(f"{path}: cannot read mask image ({exc})") from None
        if plane.ndim == 3:
            plane = plane[..., 0]
    if plane.shape != shape:
        raise SpectralError(
            f"{path}: mask is {plane.shape[1]}x{plane.shape[0]}, the renders "
            f"{shape[1]}x{shape[0]}; expected the same size"
        )
    return np.rint(np.asarray(plane, dtype=np.float64)).astype(np.int64)


def compare_renders(
    path_a: str | Path,
    path_b: str | Path,
    out_dir: str | Path | None = None,
    space: str | None = None,
    metric: str = "de2000",
    mask: str | Path | None = None,
    exposure_ev: float = 0.0,
) -> dict:
    """Compare two renders; return (and with ``out_dir``, write) the report.

    The report holds the overall statistics (over the mask's pixels when a mask is given)
    and per-region rows: one per mask value, else one per object when both renders carry
    the same object ids. ``out_dir`` gets ``difference.png`` (map with a colour bar),
    ``side_by_side.png`` (A | B | map) and ``stats.json``.
    """
    if metric not in METRICS:
        raise SpectralError(f"unknown metric {metric!r}; expected one of {', '.join(METRICS)}")
    a = load_render(path_a, space)
    b = load_render(path_b, space, project_to=a.space)
    values = difference_map(a, b, metric)
    inside = np.ones(values.shape, dtype=bool)
    rows: list[dict] = []
    if mask is not None:
        labels = read_mask(mask, values.shape)
        inside = labels != 0
        if not inside.any():
            raise SpectralError(f"{mask}: the mask selects no pixels")
        if len(np.unique(labels[inside])) > 1:
            rows = region_rows(values, np.where(inside, labels, -1), {})
    elif (
        a.object_id is not None
        and b.object_id is not None
        and np.array_equal(a.object_id, b.object_id)
    ):
        names = dict(enumerate(a.object_names))
        rows = region_rows(values, a.object_id, names)
    stats = DeltaEStats.of(values[inside])
    report = {
        "a": a.source,
        "b": b.source,
        "metric": metric,
        "space": a.space.name,
        "size": [int(values.shape[1]), int(values.shape[0])],
        "pixels": int(inside.sum()),
        "stats": stats.as_dict(),
        "regions": rows,
    }
    if out_dir is not None:
        _write_report(Path(out_dir), report, a, b, values, metric, exposure_ev)
    return report


def _write_report(out: Path, report, a, b, values, metric, exposure_ev) -> None:
    from .fileio import atomic_output, json_text, output_folder
    from .preview import write_comparison_png, write_heatmap_png

    output_folder(out)
    label = METRIC_LABELS[metric]
    write_heatmap_png(out / "difference.png", values, label)
    write_comparison_png(
        out / "side_by_side.png",
        [a.rgb, b.rgb],
        values,
        a.space,
        exposure_ev,
        titles=[Path(a.source).name, Path(b.source).name, label],
        label=label,
    )
    with atomic_output(out / "stats.json") as tmp:
        tmp.write_text(json_text(report, str(out / "stats.json")) + "\n", encoding="utf-8")

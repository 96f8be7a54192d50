"""Display previews: 8-bit sRGB PNGs of linear images, and the spectral-vs-RGB figure.

Exposure and the sRGB transfer curve are applied here only, for looking at images; EXRs
keep the linear values (see :mod:`spectral.exr`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import SpectralError
from .fileio import atomic_output
from .observer import ColourSpace, colour_space

DELTA_E_LABEL = "ΔE 2000"

# Figure layout, in pixels (the figure is drawn at DPI dots per inch).
DPI = 100
MIN_PANEL_PX = 256  # small images are enlarged by a whole factor to at least this size
MAX_PANEL_PX = 1024  # larger ones are shown every k-th pixel, to at most this size
PAD_PX = 12
TITLE_PX = 36
COLOURBAR_PX = 16
COLOURBAR_LABELS_PX = 64


def to_display_srgb(
    linear: ArrayLike, space: ColourSpace, exposure_ev: float = 0.0
) -> NDArray[np.uint8]:
    """8-bit sRGB for display of ``linear`` (H, W, 3) values of ``space``.

    Values are scaled by 2**``exposure_ev``, converted through XYZ to linear sRGB,
    sRGB-encoded, clipped to [0, 1] and rounded to 8 bits. Only the space's matrix is used
    (its values are taken as linear even for the encoded 'srgb' space). NaN shows as black.
    """
    values = _check_image(linear, "preview image")
    if not np.isfinite(exposure_ev):
        raise SpectralError(f"exposure {exposure_ev!r} EV; expected a finite number")
    srgb_linear = colour_space("srgb-linear")
    matrix = srgb_linear.matrix_from_xyz @ space.matrix_to_xyz
    if np.allclose(matrix, np.eye(3), rtol=0, atol=1e-12):
        matrix = np.eye(3)  # the same space: no round-off from the matrix round trip
    with np.errstate(invalid="ignore", over="ignore"):
        scaled = values.astype(np.float64) * 2.0**exposure_ev
    # Non-finite values would spread to the other channels through the matrix (inf · 0):
    # NaN shows as 0, ±inf as a value far beyond the clip.
    scaled = np.nan_to_num(scaled, nan=0.0, posinf=1e30, neginf=-1e30)
    rgb = scaled @ matrix.T
    encoded = colour_space("srgb").encode(np.clip(rgb, 0.0, None))
    return np.rint(np.clip(encoded, 0.0, 1.0) * 255.0).astype(np.uint8)


def write_png(
    path: str | Path, linear: ArrayLike, space: ColourSpace, exposure_ev: float = 0.0
) -> None:
    """Write ``linear`` (H, W, 3) values of ``space`` as an 8-bit sRGB PNG, atomically."""
    from PIL import Image

    target = _check_png(path)
    pixels = to_display_srgb(linear, space, exposure_ev)
    with atomic_output(target) as tmp:
        Image.fromarray(pixels).save(tmp, format="PNG")


def comparison_size(height: int, width: int, panels: int) -> tuple[int, int]:
    """(height, width) in pixels of the comparison figure for images of height × width and
    ``panels`` image panels (the ΔE map comes in addition)."""
    step = _shrink(height, width)
    height, width = -(-height // step), -(-width // step)
    scale = _scale(height, width)
    ph, pw = height * scale, width * scale
    fig_w = PAD_PX + (panels + 1) * (pw + PAD_PX) + COLOURBAR_PX + COLOURBAR_LABELS_PX
    fig_h = TITLE_PX + ph + PAD_PX
    return fig_h, fig_w


def write_comparison_png(
    path: str | Path,
    panels: Sequence[ArrayLike],
    delta_e: ArrayLike,
    space: ColourSpace,
    exposure_ev: float = 0.0,
    titles: Sequence[str] | None = None,
    max_delta_e: float | None = None,
    label: str = DELTA_E_LABEL,
) -> None:
    """Side-by-side figure, written atomically as a PNG: each of ``panels`` (linear (H, W, 3)
    images of ``space``, e.g. [spectral, rgb]) as a display image at the same exposure, then
    the ΔE 2000 map ``delta_e`` (H, W) with a colour bar from 0 to ``max_delta_e`` (default:
    the map's maximum). ``titles``: one per panel, optionally one more for the map.

    Images are shown pixel for pixel (enlarged by a whole factor when smaller than
    256 pixels, every k-th pixel when larger than 1024); :func:`comparison_size` gives the
    figure's size.
    """
    target = _check_png(path)
    if len(panels) == 0:
        raise SpectralError(f"{target}: no panels; expected at least one image")
    images = [_check_image(p, f"{target}: panel {i + 1}") for i, p in enumerate(panels)]
    height, width = images[0].shape[:2]
    for i, image in enumerate(images):
        if image.shape[:2] != (height, width):
            raise SpectralError(
                f"{target}: panel {i + 1} is {image.shape[0]}×{image.shape[1]}, panel 1 is "
                f"{height}×{width}; expected images of the same size"
            )
    de = np.asarray(delta_e, dtype=np.float64)
    if de.shape != (height, width):
        raise SpectralError(
            f"{target}: ΔE map shape {de.shape}; expected ({height}, {width}) like the panels"
        )
    names = _titles(target, titles, len(images), label)
    finite = de[np.isfinite(de)]
    if max_delta_e is None:
        max_delta_e = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    elif not np.isfinite(max_delta_e) or max_delta_e <= 0:
        raise SpectralError(f"{target}: max_delta_e {max_delta_e!r}; expected a number > 0")
    step = _shrink(height, width)
    if step > 1:  # keep big renders' figures to a viewable size (colour bar uses all pixels)
        images = [image[::step, ::step] for image in images]
        de = de[::step, ::step]
        height, width = de.shape
    displays = [to_display_srgb(image, space, exposure_ev) for image in images]

    from .plots import pyplot

    plt = pyplot()
    scale = _scale(height, width)
    ph, pw = height * scale, width * scale
    fig_h, fig_w = comparison_size(height, width, len(images))
    fig = plt.figure(figsize=(fig_w / DPI, fig_h / DPI), dpi=DPI)
    try:

        def axes(left_px: int, width_px: int):
            box = (left_px / fig_w, PAD_PX / fig_h, width_px / fig_w, ph / fig_h)
            return fig.add_axes(box)

        left = PAD_PX
        for display, name in zip(displays, names, strict=False):
            ax = axes(left, pw)
            ax.imshow(display, interpolation="nearest", aspect="auto")
            _frame(ax, name)
            left += pw + PAD_PX
        ax = axes(left, pw)
        heat = ax.imshow(
            de,
            cmap="magma",
            vmin=0.0,
            vmax=max_delta_e,
            interpolation="nearest",
            aspect="auto",
        )
        _frame(ax, names[-1])
        left += pw + PAD_PX
        bar = fig.colorbar(heat, cax=axes(left, COLOURBAR_PX))
        bar.set_label(label)
        with atomic_output(target) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    finally:
        plt.close(fig)


def write_heatmap_png(
    path: str | Path,
    values: ArrayLike,
    label: str = DELTA_E_LABEL,
    vmax: float | None = None,
    title: str = "",
) -> None:
    """A per-pixel difference map (H, W) as a PNG with a labelled colour bar, atomically."""
    target = _check_png(path)
    data = np.asarray(values, dtype=np.float64)
    if data.ndim != 2 or data.size == 0:
        raise SpectralError(f"{target}: map shape {data.shape}; expected (height, width)")
    finite = data[np.isfinite(data)]
    if vmax is None:
        vmax = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    from .plots import pyplot

    plt = pyplot()
    step = _shrink(*data.shape)
    data = data[::step, ::step]
    height, width = data.shape
    scale = _scale(height, width)
    fig_w = width * scale + 2 * PAD_PX + COLOURBAR_PX + COLOURBAR_LABELS_PX
    fig_h = height * scale + TITLE_PX + PAD_PX
    fig = plt.figure(figsize=(fig_w / DPI, fig_h / DPI), dpi=DPI)
    try:
        ax = fig.add_axes(
            (PAD_PX / fig_w, PAD_PX / fig_h, width * scale / fig_w, height * scale / fig_h)
        )
        heat = ax.imshow(
            data, cmap="magma", vmin=0.0, vmax=vmax, interpolation="nearest", aspect="auto"
        )
        _frame(ax, title or label)
        cax = fig.add_axes(
            (
                (2 * PAD_PX + width * scale) / fig_w,
                PAD_PX / fig_h,
                COLOURBAR_PX / fig_w,
                height * scale / fig_h,
            )
        )
        fig.colorbar(heat, cax=cax).set_label(label)
        with atomic_output(target) as tmp:
            fig.savefig(tmp, format="png", dpi=DPI)
    finally:
        plt.close(fig)


def _frame(ax, title: str) -> None:
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_title(title, fontsize=10)


def _shrink(height: int, width: int) -> int:
    return max(1, -(-max(height, width) // MAX_PANEL_PX))


def _scale(height: int, width: int) -> int:
    return max(1, -(-MIN_PANEL_PX // max(height, width)))


def _titles(
    target: Path, titles: Sequence[str] | None, count: int, label: str = DELTA_E_LABEL
) -> list[str]:
    if titles is None:
        return [f"image {i + 1}" for i in range(count)] + [label]
    titles = [str(t) for t in titles]
    if len(titles) == count:
        return [*titles, label]
    if len(titles) == count + 1:
        return titles
    raise SpectralError(
        f"{target}: {len(titles)} titles for {count} panels; expected {count} or {count + 1}"
    )


def _check_png(path: str | Path) -> Path:
    target = Path(path)
    if target.suffix.lower() != ".png":
        raise SpectralError(f"{target}: expected a file name ending in .png")
    return target


def _check_image(values: ArrayLike, what: str) -> NDArray:
    array = np.asarray(values)
    if not np.issubdtype(array.dtype, np.number) or np.issubdtype(array.dtype, np.complexfloating):
        raise SpectralError(f"{what}: dtype {array.dtype}; expected real numbers")
    if array.ndim != 3 or array.shape[2] != 3 or array.shape[0] == 0 or array.shape[1] == 0:
        raise SpectralError(f"{what}: shape {array.shape}; expected (height, width, 3)")
    return array


__all__ = [
    "DELTA_E_LABEL",
    "comparison_size",
    "to_display_srgb",
    "write_comparison_png",
    "write_heatmap_png",
    "write_png",
]

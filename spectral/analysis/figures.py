"""Figures: the spectral-vs-RGB comparison (display panels beside the ΔE map) and the
difference heat map, as PNGs written atomically.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.adaptation import Adaptation
from ..colorimetry.spaces import ColourSpace
from ..errors import SpectralError
from ..io.png import MAX_VMAX, check_image, check_png, png_output, to_display_srgb

DELTA_E_LABEL = "ΔE 2000"

# Figure layout, in pixels (the figure is drawn at DPI dots per inch).
DPI = 100
MIN_PANEL_PX = 256  # small images are enlarged by a whole factor to at least this size
MAX_PANEL_PX = 1024  # larger ones are shown every k-th pixel, to at most this size
PAD_PX = 12
TITLE_PX = 36
FIGURE_TITLE_PX = 22  # per line of the figure's own title (scene, lights, display)
TITLE_CHAR_PX = 7  # mean width of a title character (10 pt), to break long titles
COLOURBAR_PX = 16
COLOURBAR_LABELS_PX = 64
TICK_LABEL_PX = 16  # a colour bar's tick label (8 pt) and the gap to the next one


def comparison_size(height: int, width: int, panels: int, title: str = "") -> tuple[int, int]:
    """(height, width) in pixels of the comparison figure's layout for images of
    height × width and ``panels`` image panels (the ΔE map comes in addition), with a line
    for the figure ``title`` when one is given. The written PNG is cropped to its content
    and grows where text (a long title, the colour bar's labels) needs more room."""
    step = _shrink(height, width)
    height, width = -(-height // step), -(-width // step)
    scale = _scale(height, width)
    ph, pw = height * scale, width * scale
    fig_w = PAD_PX + (panels + 1) * (pw + PAD_PX) + COLOURBAR_PX + COLOURBAR_LABELS_PX
    fig_h = FIGURE_TITLE_PX * len(_title_lines(title, fig_w)) + TITLE_PX + ph + PAD_PX
    return fig_h, fig_w


def _title_lines(title: str, width_px: int) -> list[str]:
    """``title`` broken at its " · " separators into lines that fit ``width_px``."""
    if not title:
        return []
    fit = max(24, width_px // TITLE_CHAR_PX)
    lines: list[str] = []
    for part in title.split(" · "):
        if lines and len(lines[-1]) + 3 + len(part) <= fit:
            lines[-1] += " · " + part
        else:
            lines.append(part)
    return lines


def write_comparison_png(
    path: str | Path | BinaryIO,
    panels: Sequence[ArrayLike],
    delta_e: ArrayLike,
    space: ColourSpace,
    exposure_ev: float = 0.0,
    titles: Sequence[str] | None = None,
    max_delta_e: float | None = None,
    label: str = DELTA_E_LABEL,
    tone: str = "clip",
    adaptation: Adaptation | None = None,
    title: str = "",
    map_note: str = "",
    metadata: dict[str, str] | None = None,
) -> None:
    """
    Side-by-side figure of images and their ΔE map, written atomically as a PNG.

    Side-by-side figure, written atomically as a PNG: each of ``panels`` (linear (H, W, 3)
    images of ``space``, e.g. [spectral, rgb]) as a display image with the same exposure,
    ``tone`` and ``adaptation`` (see :func:`to_display_srgb`), then the ΔE map ``delta_e``
    (H, W) with a colour bar from 0 to ``max_delta_e`` (default: the map's maximum; larger
    values show in the top colour, and the bar gets an arrow). ``titles``: one per panel,
    optionally one more for the map; ``title``: a line above all (e.g. scene and light).

    Images are shown pixel for pixel (enlarged by a whole factor when smaller than
    256 pixels, every k-th pixel when larger than 1024); :func:`comparison_size` gives the
    figure's layout.

    Parameters
    ----------
    path : str, pathlib.Path or binary stream
        The PNG file to write, or a stream to write its bytes to (e.g. ``io.BytesIO``).
    panels : sequence of array_like
        Linear (H, W, 3) images of ``space``.
    delta_e : array_like
        The (H, W) ΔE map.
    space : ColourSpace
        The panels' colour space.
    exposure_ev : float, optional
        Exposure of every panel, EV; default 0.
    titles : sequence of str, optional
        One per panel, optionally one more for the map.
    max_delta_e : float, optional
        Top of the colour bar; default None (the map's maximum).
    label : str, optional
        The colour bar's label; default ``"ΔE 2000"``.
    tone : {"clip", "reinhard"}, optional
        The tone curve; default ``"clip"``.
    adaptation : Adaptation, optional
        A chromatic adaptation of the panels; default None.
    title : str, optional
        A line above everything; default ``""``.
    map_note : str, optional
        Text written across the map (e.g. why it is black); default ``""``.
    metadata : dict of str to str, optional
        Text chunks of the PNG (keyword: text), e.g. ``{"Title": ...}``; default none.

    Raises
    ------
    SpectralError
        If the panels' or map's shapes disagree, an option is invalid, or the file cannot
        be written.

    Examples
    --------
    Two 8×6 panels (enlarged by a whole factor) and their ΔE map:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from PIL import Image
    >>> import spectral as sp
    >>> spectral = np.full((6, 8, 3), 0.18)
    >>> rgb = spectral * 1.1
    >>> delta_e = sp.delta_e(spectral, rgb)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "compare.png"
    ...     sp.write_comparison_png(
    ...         path, [spectral, rgb], delta_e, sp.colour_space(), titles=["spectral", "rgb"]
    ...     )
    ...     with Image.open(path) as png:
    ...         print(png.mode, png.size[0] > 3 * 8)
    RGBA True
    """
    target = check_png(path)
    if len(panels) == 0:
        raise SpectralError(f"{target}: no panels; expected at least one image")
    images = [check_image(p, f"{target}: panel {i + 1}") for i, p in enumerate(panels)]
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
    max_delta_e = _colour_range(target, de, max_delta_e, "max_delta_e")
    step = _shrink(height, width)
    if step > 1:  # keep big renders' figures to a viewable size (colour bar uses all pixels)
        images = [image[::step, ::step] for image in images]
        de = de[::step, ::step]
        height, width = de.shape
    displays = [to_display_srgb(image, space, exposure_ev, tone, adaptation) for image in images]

    from .plots import pyplot

    plt = pyplot()
    scale = _scale(height, width)
    ph, pw = height * scale, width * scale
    fig_h, fig_w = comparison_size(height, width, len(images), title)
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
        if map_note:
            ax.text(
                0.5, 0.5, map_note, transform=ax.transAxes, ha="center", va="center",
                color="white", fontsize=9, wrap=True, linespacing=1.4,
            )  # fmt: skip
        left += pw + PAD_PX
        _colour_bar(fig, heat, axes(left, COLOURBAR_PX), label, de, max_delta_e, ph)
        if title:
            text = "\n".join(_title_lines(title, fig_w))
            fig.suptitle(text, y=1.0 - 4.0 / fig_h, va="top", fontsize=10, linespacing=1.5)
        _save(fig, target, metadata)
    finally:
        plt.close(fig)


def write_heatmap_png(
    path: str | Path,
    values: ArrayLike,
    label: str = DELTA_E_LABEL,
    vmax: float | None = None,
    title: str = "",
) -> None:
    """A per-pixel difference map (H, W) as a PNG with a labelled colour bar from 0 to
    ``vmax`` (default: the map's maximum; larger values show in the top colour), written
    atomically; ``title`` above it (e.g. the renders, scene and lights compared)."""
    target = check_png(path)
    data = np.asarray(values, dtype=np.float64)
    if data.ndim != 2 or data.size == 0:
        raise SpectralError(f"{target}: map shape {data.shape}; expected (height, width)")
    vmax = _colour_range(target, data, vmax, "vmax")
    from .plots import pyplot

    plt = pyplot()
    step = _shrink(*data.shape)
    data = data[::step, ::step]
    height, width = data.shape
    scale = _scale(height, width)
    fig_w = width * scale + 2 * PAD_PX + COLOURBAR_PX + COLOURBAR_LABELS_PX
    lines = _title_lines(title, fig_w)
    fig_h = height * scale + TITLE_PX + PAD_PX + FIGURE_TITLE_PX * len(lines)
    fig = plt.figure(figsize=(fig_w / DPI, fig_h / DPI), dpi=DPI)
    try:
        ax = fig.add_axes(
            (PAD_PX / fig_w, PAD_PX / fig_h, width * scale / fig_w, height * scale / fig_h)
        )
        heat = ax.imshow(
            data, cmap="magma", vmin=0.0, vmax=vmax, interpolation="nearest", aspect="auto"
        )
        _frame(ax, label)
        if lines:
            fig.suptitle(
                "\n".join(lines), y=1.0 - 4.0 / fig_h, va="top", fontsize=10, linespacing=1.5
            )
        cax = fig.add_axes(
            (
                (2 * PAD_PX + width * scale) / fig_w,
                PAD_PX / fig_h,
                COLOURBAR_PX / fig_w,
                height * scale / fig_h,
            )
        )
        _colour_bar(fig, heat, cax, label, data, vmax, height * scale)
        _save(fig, target)
    finally:
        plt.close(fig)


def _colour_range(target: Path, values: NDArray, vmax: float | None, what: str) -> float:
    """The top of a map's colour bar: ``vmax`` (checked), else the map's finite maximum
    (at most :data:`MAX_VMAX`)."""
    if vmax is None:
        finite = values[np.isfinite(values)]
        top = float(finite.max()) if finite.size else 0.0
        return min(top, MAX_VMAX) if top > 0 else 1.0
    if not 0 < vmax <= MAX_VMAX:
        raise SpectralError(f"{target}: {what} {vmax!r}; expected a number > 0, at most 1e100")
    return float(vmax)


def _colour_bar(fig, heat, cax, label: str, values: NDArray, vmax: float, px: int) -> None:
    """A colour bar ``px`` pixels tall, with as many ticks as fit without overlapping."""
    from matplotlib.ticker import FixedLocator, FormatStrFormatter, MaxNLocator

    above = bool(np.any(values[np.isfinite(values)] > vmax))
    bar = fig.colorbar(heat, cax=cax, extend="max" if above else "neither")
    if px < 2 * TICK_LABEL_PX:
        bar.locator = FixedLocator([vmax])  # room for one label: the top of the range
    else:
        bar.locator = MaxNLocator(nbins=min(5, px // TICK_LABEL_PX))
    bar.formatter = FormatStrFormatter("%.3g")  # short tick labels, whatever the range
    bar.update_ticks()
    bar.ax.tick_params(labelsize=8)
    bar.set_label(label)


def _save(fig, target: Path | BinaryIO, metadata: dict[str, str] | None = None) -> None:
    """Save ``fig`` as a PNG atomically, grown (or cropped) to fit all its text, so no
    title or colour bar label is ever cut off; panels keep their pixel size. ``metadata``
    become the PNG's text chunks (Latin-1 text as tEXt, other text as iTXt)."""
    with png_output(target) as tmp:
        fig.savefig(
            tmp, format="png", dpi=DPI, bbox_inches="tight", pad_inches=PAD_PX / DPI / 2,
            metadata=metadata,
        )  # fmt: skip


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

"""Display previews: 8-bit sRGB PNGs of linear images, and the spectral-vs-RGB figure.

Exposure (given, or chosen from a percentile of luminance), chromatic adaptation, the
hue-preserving gamut mapping, the tone curve and the sRGB transfer curve are applied here
only, for looking at images (:func:`to_display_srgb` lists the steps); EXRs keep the
linear values (see :mod:`spectral.exr`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import SpectralError, suggest
from .fileio import atomic_output
from .observer import ColourSpace, colour_space

DELTA_E_LABEL = "ΔE 2000"
DELTA_E_RANGE = 10.0
"""Default top of the ΔE colour bar (ΔE units) in the commands' figures: fixed, so figures
of different lights and scenes share one scale; larger values show in the top colour."""

MAX_VMAX = 1e100
"""Largest top of a colour bar (matplotlib's bar overflows near the float64 limit)."""

TONES = ("clip", "reinhard")
"""Tone curves for previews (formulas in :func:`to_display_srgb`)."""

FAR_OUTSIDE_GAMUT = 0.05
"""A colour is *far outside* a gamut when a channel is below −5 % of its luminance Y."""

CAT_TRANSFORMS = {"von-kries": "Von Kries", "bradford": "Bradford", "cat16": "CAT16"}
"""Chromatic adaptation transforms offered for display (our name: colour-science's)."""

# Exposure is applied per pixel as a power-of-two shift of its largest channel: beyond
# 2**64 a pixel is over range at any tone curve (it shows at its hue's brightest), below
# 2**-1100 it is black in float64, so clamping the shift keeps every finite EV finite.
_MAX_SHIFT = 64
_MIN_SHIFT = -1100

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


@dataclass(frozen=True, eq=False)
class Adaptation:
    """Complete (D = 1) chromatic adaptation of XYZ from the white ``source`` to the white
    ``target``, as a 3 × 3 ``matrix`` on XYZ column vectors; for display only."""

    source: str
    target: str
    transform: str
    matrix: NDArray[np.float64]

    @property
    def label(self) -> str:
        return f"adapted {self.source} → {self.target} ({self.transform})"


def adaptation(
    source_xyz: ArrayLike, space: ColourSpace, transform: str = "bradford", source: str = ""
) -> Adaptation:
    """The adaptation that shows the white ``source_xyz`` (XYZ, any scale) as the white of
    ``space``, by colour-science's von Kries-type ``colour.chromatic_adaptation`` with the
    ``transform`` (von-kries, bradford or cat16)."""
    from ._colour import colour

    if transform not in CAT_TRANSFORMS:
        raise SpectralError(
            f"chromatic adaptation {transform!r}{suggest(transform, CAT_TRANSFORMS)}; "
            f"expected one of {', '.join(CAT_TRANSFORMS)}"
        )
    white = np.asarray(source_xyz, dtype=np.float64)
    if white.shape != (3,) or not np.all(np.isfinite(white)) or not white[1] > 0:
        raise SpectralError(
            f"white {source or list(white)}: expected XYZ with luminance Y > 0 to adapt from"
        )
    x, y = space.white_xy
    target = np.array([x / y, 1.0, (1.0 - x - y) / y])
    # The transform is linear in XYZ: adapting the unit vectors gives the matrix's columns.
    columns = colour.chromatic_adaptation(
        np.eye(3),
        white / white[1],
        target,
        method="Von Kries",
        transform=CAT_TRANSFORMS[transform],
    )
    return Adaptation(
        source or "white", f"{space.white_name}", transform, np.asarray(columns).T.copy()
    )


@dataclass(frozen=True)
class DisplayOptions:
    """What the user asked of previews (command-line ``--exposure``, ``--auto-exposure``,
    ``--tone``, ``--adapt-to``, ``--cat``, ``--vmax``); EXRs are never affected.

    ``exposure_ev`` None means the scene's ``[camera] exposure`` (0 EV without a scene);
    ``auto_percentile`` P chooses the exposure so the P-th percentile of luminance Y over
    the object pixels (all pixels without object ids) shows at 1; ``adapt_to`` is "none",
    "scene" (the summed colour of the scene's lights) or a light's spectrum name;
    ``vmax`` is the top of ΔE colour bars (default :data:`DELTA_E_RANGE`)."""

    exposure_ev: float | None = None
    auto_percentile: float | None = None
    tone: str = "clip"
    adapt_to: str = "none"
    cat: str = "bradford"
    vmax: float | None = None

    def __post_init__(self) -> None:
        if self.tone not in TONES:
            raise SpectralError(
                f"--tone {self.tone!r}{suggest(self.tone, TONES)}; "
                f"expected one of {', '.join(TONES)}"
            )
        if self.cat not in CAT_TRANSFORMS:
            raise SpectralError(
                f"--cat {self.cat!r}{suggest(self.cat, CAT_TRANSFORMS)}; "
                f"expected one of {', '.join(CAT_TRANSFORMS)}"
            )
        if self.auto_percentile is not None and not 0.0 < self.auto_percentile <= 100.0:
            raise SpectralError(
                f"--auto-exposure {self.auto_percentile!r}; expected a percentile 0 < P <= 100"
            )
        if self.vmax is not None and not 0 < self.vmax <= MAX_VMAX:
            raise SpectralError(f"--vmax {self.vmax!r}; expected a number > 0, at most 1e100")


@dataclass(frozen=True)
class Display:
    """How a preview shows linear values: ``exposure_ev`` (EV), ``tone`` curve and optional
    ``adaptation``; ``auto`` tells how an automatic exposure was chosen ("" if given)."""

    exposure_ev: float = 0.0
    tone: str = "clip"
    adaptation: Adaptation | None = None
    auto: str = ""

    def describe(self) -> str:
        """One line for figure titles and command output."""
        exposure = f"exposure {self.exposure_ev:+.2f} EV" + (" (auto)" if self.auto else "")
        return f"{exposure}, {self.look()}"

    def look(self) -> str:
        """The tone curve and adaptation, e.g. "tone clip, no adaptation"."""
        adapted = self.adaptation.label if self.adaptation else "no adaptation"
        return f"tone {self.tone}, {adapted}"

    def auto_line(self) -> str:
        return f"auto exposure {self.exposure_ev:+.2f} EV: {self.auto}" if self.auto else ""


def choose_display(
    options: DisplayOptions | None,
    image: ArrayLike,
    space: ColourSpace,
    default_ev: float = 0.0,
    where: ArrayLike | None = None,
    adaptation: Adaptation | None = None,
) -> Display:
    """The :class:`Display` for ``image`` (H, W, 3, linear ``space``) under ``options``:
    the exposure given, else ``default_ev``, or chosen from ``image`` over the pixels
    ``where`` (H, W) is true (all pixels when None)."""
    options = options or DisplayOptions()
    exposure = options.exposure_ev if options.exposure_ev is not None else default_ev
    auto = ""
    if options.auto_percentile is not None:
        exposure, level = auto_exposure(image, space, options.auto_percentile, where)
        over = "object pixels" if where is not None else "all pixels"
        auto = f"the {options.auto_percentile:g}th percentile of Y over {over} ({level:.4g}) at 1"
        if level <= 0:
            auto = f"the {options.auto_percentile:g}th percentile of Y over {over} is 0 (black)"
    return Display(exposure, options.tone, adaptation, auto)


def light_white(name: str, grid, observer: str = "cie1931") -> NDArray[np.float64]:
    """XYZ (Y = 1) of the light spectrum called ``name`` on ``grid``: a white to adapt from."""
    from .library import resolve
    from .observer import Projection

    try:
        spectrum = resolve(name, grid, role="emission")
    except SpectralError as exc:
        raise SpectralError(f"--adapt-to {name!r}: {exc}") from None
    xyz = Projection.create(grid, observer).xyz(spectrum.values)
    if not xyz[1] > 0:
        raise SpectralError(f"--adapt-to {name!r}: the light has no luminance on the grid {grid}")
    return xyz / xyz[1]


def luminance(linear: ArrayLike, space: ColourSpace) -> NDArray[np.float64]:
    """Luminance Y (the unit of the values) of linear ``space`` colours (..., 3) → (...)."""
    return np.asarray(linear, dtype=np.float64) @ space.matrix_to_xyz[1]


def far_outside_gamut(linear: ArrayLike, space: ColourSpace) -> NDArray[np.bool_]:
    """Where linear ``space`` colours (..., 3) are far outside the space's gamut: a channel
    below −:data:`FAR_OUTSIDE_GAMUT` times the colour's luminance (or negative at Y <= 0)."""
    values = np.nan_to_num(np.asarray(linear, dtype=np.float64))
    y = luminance(values, space)
    lowest = values.min(axis=-1)
    return (lowest < -FAR_OUTSIDE_GAMUT * np.maximum(y, 0.0)) & (lowest < 0)


def auto_exposure(
    linear: ArrayLike,
    space: ColourSpace,
    percentile: float = 99.0,
    where: ArrayLike | None = None,
) -> tuple[float, float]:
    """(EV, Y) such that the ``percentile`` of luminance Y over the pixels ``where`` (H, W)
    is true (default: all pixels) maps to 1: EV = −log2 Y. A zero or negative percentile
    (a black image) gives 0 EV."""
    if not 0.0 < percentile <= 100.0:
        raise SpectralError(f"auto-exposure percentile {percentile!r}; expected 0 < P <= 100")
    y = luminance(linear, space)
    chosen = y[np.asarray(where, dtype=bool)] if where is not None else y.ravel()
    chosen = chosen[np.isfinite(chosen)]
    if chosen.size == 0:
        return 0.0, 0.0
    level = float(np.percentile(chosen, percentile))
    return (-float(np.log2(level)) if level > 0 else 0.0), level


def _expose(values: NDArray[np.float64], exposure_ev: float) -> NDArray[np.float64]:
    """``values`` (finite, |v| <= 1e30) × 2**``exposure_ev``, for any finite EV without
    overflow: beyond ±512 EV each pixel is shifted by a power of two clamped to
    [2**-1100, 2**64] times its largest channel (bit for bit the plain product wherever
    that does not overflow)."""
    if abs(exposure_ev) <= 512:  # |v| <= 1e30 < 2**100: the product stays below 2**612
        return values * 2.0**exposure_ev
    whole = math.floor(min(max(exposure_ev, -4096.0), 4096.0))
    fraction = 2.0 ** (exposure_ev - whole) if abs(exposure_ev) < 4096 else 1.0
    _, peak = np.frexp(np.max(np.abs(values), axis=-1, keepdims=True))
    shift = np.clip(peak + whole, _MIN_SHIFT, _MAX_SHIFT)
    return np.ldexp(np.ldexp(values, -peak) * fraction, shift)


def display_linear(
    linear: ArrayLike,
    space: ColourSpace,
    exposure_ev: float = 0.0,
    tone: str = "clip",
    adaptation: Adaptation | None = None,
) -> NDArray[np.float64]:
    """Linear sRGB in [0, 1] for display of ``linear`` (..., 3) values of ``space``; the
    steps are those of :func:`to_display_srgb` before its encoding."""
    values = np.asarray(linear)
    if not np.isfinite(exposure_ev):
        raise SpectralError(f"exposure {exposure_ev!r} EV; expected a finite number")
    if tone not in TONES:
        raise SpectralError(
            f"tone curve {tone!r}{suggest(tone, TONES)}; expected one of {', '.join(TONES)}"
        )
    srgb_linear = colour_space("srgb-linear")
    matrix = srgb_linear.matrix_from_xyz @ space.matrix_to_xyz
    if adaptation is not None:
        matrix = srgb_linear.matrix_from_xyz @ adaptation.matrix @ space.matrix_to_xyz
    elif np.allclose(matrix, np.eye(3), rtol=0, atol=1e-12):
        matrix = None  # the same space: no round-off from the matrix round trip
    # Non-finite values would spread to the other channels through the matrix (inf · 0):
    # NaN shows as 0, ±inf as a value far beyond the range.
    values = np.nan_to_num(values.astype(np.float64), nan=0.0, posinf=1e30, neginf=-1e30)
    rgb = _expose(values, exposure_ev)
    if matrix is not None:
        rgb = rgb @ matrix.T
    luma = srgb_linear.matrix_to_xyz[1]
    y = rgb @ luma
    # Out of gamut (a channel < 0): mix with the grey of the same luminance, just enough
    # to bring the lowest channel to 0 (keeps Y and the dominant wavelength); Y <= 0 is black.
    outside = rgb.min(axis=-1) < 0
    if outside.any():
        colours, level = rgb[outside], np.maximum(y[outside], 0.0)
        grey = level / luma.sum()  # (g, g, g) has luminance Y
        lowest = colours.min(axis=-1)
        mix = np.divide(grey, grey - lowest, out=np.zeros_like(grey), where=grey > 0)
        rgb[outside] = grey[:, None] + mix[:, None] * (colours - grey[:, None])
        y[outside] = level
    if tone == "reinhard":
        rgb /= (1.0 + np.maximum(y, 0.0))[..., None]
    # Over range: divide by the largest channel (keeps the hue; per-channel clipping
    # would turn a bright blue magenta or white).
    rgb /= np.maximum(rgb.max(axis=-1, keepdims=True), 1.0)
    return np.clip(rgb, 0.0, 1.0, out=rgb)


def to_display_srgb(
    linear: ArrayLike,
    space: ColourSpace,
    exposure_ev: float = 0.0,
    tone: str = "clip",
    adaptation: Adaptation | None = None,
) -> NDArray[np.uint8]:
    """8-bit sRGB for display of ``linear`` (H, W, 3) values of ``space``.

    In order: values are scaled by 2**``exposure_ev`` (any finite EV); optionally adapted
    (``adaptation``, XYZ → XYZ); converted through XYZ to linear sRGB (only the space's
    matrix is used: its values are taken as linear even for the encoded 'srgb' space);
    a colour outside the sRGB gamut (a negative channel) is mixed with the grey of its own
    luminance Y until its lowest channel is 0; the ``tone`` curve: ``clip`` (default,
    values in [0, 1] unchanged) or ``reinhard`` (each colour scaled by 1/(1 + Y), i.e.
    Y → Y/(1 + Y), hue kept); a colour whose largest channel still exceeds 1 is divided
    by that channel (hue kept, not clipped per channel); then sRGB-encoded and rounded to
    8 bits. NaN shows as black. EXRs never see any of this.
    """
    values = _check_image(linear, "preview image")
    rgb = display_linear(values, space, exposure_ev, tone, adaptation)
    encoded = colour_space("srgb").encode(rgb)
    return np.rint(np.clip(encoded, 0.0, 1.0) * 255.0).astype(np.uint8)


def display_hex(linear: ArrayLike, space: ColourSpace) -> str:
    """'#rrggbb' of one linear colour of ``space`` as :func:`to_display_srgb` shows it."""
    pixel = to_display_srgb(np.asarray(linear, dtype=np.float64).reshape(1, 1, 3), space)
    return "#" + "".join(f"{int(c):02x}" for c in pixel[0, 0])


def write_png(
    path: str | Path,
    linear: ArrayLike,
    space: ColourSpace,
    exposure_ev: float = 0.0,
    tone: str = "clip",
    adaptation: Adaptation | None = None,
) -> None:
    """Write ``linear`` (H, W, 3) values of ``space`` as an 8-bit sRGB PNG, atomically
    (display steps as in :func:`to_display_srgb`)."""
    from PIL import Image

    target = _check_png(path)
    pixels = to_display_srgb(linear, space, exposure_ev, tone, adaptation)
    with atomic_output(target) as tmp:
        Image.fromarray(pixels).save(tmp, format="PNG")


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
    path: str | Path,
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
) -> None:
    """Side-by-side figure, written atomically as a PNG: each of ``panels`` (linear (H, W, 3)
    images of ``space``, e.g. [spectral, rgb]) as a display image with the same exposure,
    ``tone`` and ``adaptation`` (see :func:`to_display_srgb`), then the ΔE map ``delta_e``
    (H, W) with a colour bar from 0 to ``max_delta_e`` (default: the map's maximum; larger
    values show in the top colour, and the bar gets an arrow). ``titles``: one per panel,
    optionally one more for the map; ``title``: a line above all (e.g. scene and light).

    Images are shown pixel for pixel (enlarged by a whole factor when smaller than
    256 pixels, every k-th pixel when larger than 1024); :func:`comparison_size` gives the
    figure's layout.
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
        left += pw + PAD_PX
        _colour_bar(fig, heat, axes(left, COLOURBAR_PX), label, de, max_delta_e, ph)
        if title:
            text = "\n".join(_title_lines(title, fig_w))
            fig.suptitle(text, y=1.0 - 4.0 / fig_h, va="top", fontsize=10, linespacing=1.5)
        _save(fig, target)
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
    target = _check_png(path)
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


def _save(fig, target: Path) -> None:
    """Save ``fig`` as a PNG atomically, grown (or cropped) to fit all its text, so no
    title or colour bar label is ever cut off; panels keep their pixel size."""
    with atomic_output(target) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, bbox_inches="tight", pad_inches=PAD_PX / DPI / 2)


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

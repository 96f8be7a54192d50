"""Display previews: 8-bit sRGB PNGs of linear images.

Exposure (given, or chosen from a percentile of luminance), chromatic adaptation, the
hue-preserving gamut mapping, the tone curve and the sRGB transfer curve are applied here
only, for looking at images (:func:`to_display_srgb` lists the steps); EXRs keep the
linear values (see :mod:`spectral.io.exr`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.adaptation import CAT_TRANSFORMS, Adaptation
from ..colorimetry.spaces import ColourSpace, colour_space
from ..errors import SpectralError, suggest
from ..files import atomic_output

DELTA_E_RANGE = 10.0
"""Default top of the ΔE colour bar (ΔE units) in the commands' figures: fixed, so figures
of different lights and scenes share one scale; larger values show in the top colour."""

MAX_VMAX = 1e100
"""Largest top of a colour bar (matplotlib's bar overflows near the float64 limit)."""

TONES = ("clip", "reinhard")
"""Tone curves for previews (formulas in :func:`to_display_srgb`)."""

FAR_OUTSIDE_GAMUT = 0.05
"""A colour is *far outside* a gamut when a channel is below −5 % of its luminance Y."""

# Exposure is applied per pixel as a power-of-two shift of its largest channel: beyond
# 2**64 a pixel is over range at any tone curve (it shows at its hue's brightest), below
# 2**-1100 it is black in float64, so clamping the shift keeps every finite EV finite.
_MAX_SHIFT = 64

_MIN_SHIFT = -1100


@dataclass(frozen=True)
class DisplayOptions:
    """How previews show linear values, as asked (command-line ``--exposure``,
    ``--auto-exposure``, ``--tone``, ``--adapt-to``, ``--cat``, ``--vmax``, or a scene's
    ``[display]`` table); EXRs are never affected.

    A field left None is not asked: :meth:`over` fills it from a scene's ``[display]``,
    then from the built-in defaults (:data:`BUILT_IN_DISPLAY`). ``exposure_ev`` (EV) None
    means the scene's ``[camera] exposure`` (0 EV without a scene); ``auto_percentile`` P
    chooses the exposure so the P-th percentile of luminance Y over the object pixels (all
    pixels without object ids) shows at 1; the two are asked, or not, together.
    ``adapt_to`` is "none", "scene" (the summed colour of the scene's lights, area lights
    and, without either, its background) or a light's spectrum name; ``vmax`` is the top
    of ΔE colour bars (default :data:`DELTA_E_RANGE`)."""

    exposure_ev: float | None = None
    auto_percentile: float | None = None
    tone: str | None = None
    adapt_to: str | None = None
    cat: str | None = None
    vmax: float | None = None

    def __post_init__(self) -> None:
        if self.tone is not None and self.tone not in TONES:
            raise SpectralError(
                f"--tone {self.tone!r}{suggest(self.tone, TONES)}; "
                f"expected one of {', '.join(TONES)}"
            )
        if self.cat is not None and self.cat not in CAT_TRANSFORMS:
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

    def over(self, defaults: DisplayOptions | None = None) -> DisplayOptions:
        """These options with every field not asked taken from ``defaults`` (a scene's
        ``[display]``), then from :data:`BUILT_IN_DISPLAY`; the exposure (a given EV or
        an automatic one) is taken as a pair, so ``--exposure`` overrides a scene's
        automatic exposure and ``--auto-exposure`` a scene's EV."""
        layers = [self] + ([defaults] if defaults is not None else []) + [BUILT_IN_DISPLAY]
        asked = (o for o in layers if o.exposure_ev is not None or o.auto_percentile is not None)
        exposure = next(asked, BUILT_IN_DISPLAY)

        def first(name: str):
            return next(v for o in layers if (v := getattr(o, name)) is not None)

        return DisplayOptions(
            exposure.exposure_ev,
            exposure.auto_percentile,
            first("tone"),
            first("adapt_to"),
            first("cat"),
            next((o.vmax for o in layers if o.vmax is not None), None),
        )


BUILT_IN_DISPLAY = DisplayOptions(None, None, "clip", "none", "bradford")
"""What previews do when neither the command nor the scene asks: the scene's ``[camera]``
exposure (0 EV), tone ``clip``, no adaptation, the Bradford transform."""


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
    options = (options or DisplayOptions()).over()
    exposure = options.exposure_ev if options.exposure_ev is not None else default_ev
    auto = ""
    if options.auto_percentile is not None:
        exposure, level = auto_exposure(image, space, options.auto_percentile, where)
        over = "object pixels" if where is not None else "all pixels"
        auto = f"the {options.auto_percentile:g}th percentile of Y over {over} ({level:.4g}) at 1"
        if level <= 0:
            auto = f"the {options.auto_percentile:g}th percentile of Y over {over} is 0 (black)"
    return Display(exposure, options.tone, adaptation, auto)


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
    """
    8-bit sRGB for display of ``linear`` (H, W, 3) values of ``space``.

    In order: values are scaled by 2**``exposure_ev`` (any finite EV); optionally adapted
    (``adaptation``, XYZ → XYZ); converted through XYZ to linear sRGB (only the space's
    matrix is used: its values are taken as linear even for the encoded 'srgb' space);
    a colour outside the sRGB gamut (a negative channel) is mixed with the grey of its own
    luminance Y until its lowest channel is 0; the ``tone`` curve: ``clip`` (default,
    values in [0, 1] unchanged) or ``reinhard`` (each colour scaled by 1/(1 + Y), i.e.
    Y → Y/(1 + Y), hue kept); a colour whose largest channel still exceeds 1 is divided
    by that channel (hue kept, not clipped per channel); then sRGB-encoded and rounded to
    8 bits. NaN shows as black. EXRs never see any of this.

    Parameters
    ----------
    linear : array_like
        Linear values of ``space``, (H, W, 3).
    space : ColourSpace
        Their colour space.
    exposure_ev : float, optional
        Exposure in EV, a factor 2**EV; default 0.
    tone : {"clip", "reinhard"}, optional
        The tone curve; default ``"clip"``.
    adaptation : Adaptation, optional
        A chromatic adaptation (XYZ → XYZ); default None.

    Returns
    -------
    numpy.ndarray
        (H, W, 3) uint8 sRGB-encoded values.

    Raises
    ------
    SpectralError
        If the exposure is not finite or the tone curve is unknown.

    Examples
    --------
    18 % grey, an orange, a too-bright orange (scaled down, hue kept) and an out-of-gamut
    colour (mixed with grey):

    >>> import numpy as np
    >>> import spectral as sp
    >>> linear = np.array([[[0.18, 0.18, 0.18], [1.0, 0.5, 0.0], [2.0, 1.0, 0.5],
    ...                     [-0.1, 0.5, 0.2]]])
    >>> sp.to_display_srgb(linear, sp.colour_space()).tolist()
    [[[118, 118, 118], [255, 188, 0], [255, 188, 137], [0, 182, 133]]]
    >>> sp.to_display_srgb(linear[:, :1], sp.colour_space(), exposure_ev=1.0).tolist()
    [[[162, 162, 162]]]
    """
    values = check_image(linear, "preview image")
    rgb = display_linear(values, space, exposure_ev, tone, adaptation)
    encoded = colour_space("srgb").encode(rgb)
    return np.rint(np.clip(encoded, 0.0, 1.0) * 255.0).astype(np.uint8)


def display_hex(linear: ArrayLike, space: ColourSpace) -> str:
    """'#rrggbb' of one linear colour of ``space`` as :func:`to_display_srgb` shows it."""
    pixel = to_display_srgb(np.asarray(linear, dtype=np.float64).reshape(1, 1, 3), space)
    return "#" + "".join(f"{int(c):02x}" for c in pixel[0, 0])


def write_png(
    path: str | Path | BinaryIO,
    linear: ArrayLike,
    space: ColourSpace,
    exposure_ev: float = 0.0,
    tone: str = "clip",
    adaptation: Adaptation | None = None,
    title: str = "",
    metadata: dict[str, str] | None = None,
) -> None:
    """
    Write ``linear`` (H, W, 3) values of ``space`` as an 8-bit sRGB PNG, atomically.

    The display steps are those of :func:`to_display_srgb`. With a ``title``, a white band
    above the image holds it (broken at " · " into lines), the image keeps its pixels one
    for one below, and the text chunk ``spectral:image`` gives its box in the PNG
    ("left top width height", :func:`read_preview` reads it back); ``metadata`` become the
    PNG's text chunks.

    Parameters
    ----------
    path : str, pathlib.Path or binary stream
        The PNG file to write, or a stream to write its bytes to (e.g. ``io.BytesIO``).
    linear : array_like
        Linear values of ``space``, (H, W, 3).
    space : ColourSpace
        Their colour space.
    exposure_ev : float, optional
        Exposure in EV; default 0.
    tone : {"clip", "reinhard"}, optional
        The tone curve; default ``"clip"``.
    adaptation : Adaptation, optional
        A chromatic adaptation; default None.
    title : str, optional
        A title above the image; default none.
    metadata : dict of str to str, optional
        Text chunks (keyword: text); default none.

    Raises
    ------
    SpectralError
        If an option is invalid or the file cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from PIL import Image
    >>> import spectral as sp
    >>> grey = np.full((6, 8, 3), 0.18)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     sp.write_png(Path(folder) / "grey.png", grey, sp.colour_space())
    ...     with Image.open(Path(folder) / "grey.png") as png:
    ...         print(png.size, png.mode, png.getpixel((0, 0)))
    (8, 6) RGB (118, 118, 118)
    """
    from PIL import Image, PngImagePlugin

    target = check_png(path)
    pixels = to_display_srgb(linear, space, exposure_ev, tone, adaptation)
    image = Image.fromarray(pixels)
    info = PngImagePlugin.PngInfo()
    for key, text in (metadata or {}).items():
        info.add_text(key, text)  # Latin-1 as tEXt, other text as iTXt
    if title:
        image, box = _titled(image, title)
        info.add_text(IMAGE_BOX_KEY, " ".join(map(str, box)))
    with png_output(target) as tmp:
        image.save(tmp, format="PNG", pnginfo=info)


IMAGE_BOX_KEY = "spectral:image"
"""PNG text chunk of a titled preview: the image's box in it, "left top width height"."""

TITLE_FONT_PX = 13
TITLE_LINE_PX = 18
TITLE_PAD_PX = 6
TITLE_MIN_WIDTH_PX = 360  # narrower images get a wider band, their title one line longer


def _titled(image, title: str):
    """``image`` (PIL) below a white band holding ``title``, and the image's box."""
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.truetype(_title_font(), TITLE_FONT_PX)
    width = max(image.width, TITLE_MIN_WIDTH_PX)
    lines: list[str] = []
    for part in title.split(" · "):
        joined = f"{lines[-1]} · {part}" if lines else part
        if lines and font.getlength(joined) <= width - 2 * TITLE_PAD_PX:
            lines[-1] = joined
        else:
            lines.append(part)
    width = max(width, *(int(font.getlength(line)) + 2 * TITLE_PAD_PX for line in lines))
    band = TITLE_PAD_PX * 2 + TITLE_LINE_PX * len(lines)
    canvas = Image.new("RGB", (width, band + image.height), "white")
    draw = ImageDraw.Draw(canvas)
    for i, line in enumerate(lines):
        x = (width - font.getlength(line)) / 2
        draw.text((x, TITLE_PAD_PX + i * TITLE_LINE_PX), line, fill="black", font=font)
    left = (width - image.width) // 2
    canvas.paste(image, (left, band))
    return canvas, (left, band, image.width, image.height)


def _title_font() -> str:
    """The TrueType font of titles: matplotlib's DejaVu Sans (it has Δ, · and →)."""
    from matplotlib import font_manager

    return font_manager.findfont("DejaVu Sans")


def read_preview(path: str | Path) -> NDArray[np.uint8]:
    """The image of a PNG preview, (H, W, 3) 8-bit sRGB: its box (text chunk
    :data:`IMAGE_BOX_KEY`) of a titled preview, else the whole PNG."""
    from PIL import Image

    with Image.open(path) as png:
        box = png.text.get(IMAGE_BOX_KEY) if hasattr(png, "text") else None
        pixels = np.asarray(png.convert("RGB"))
    if not box:
        return pixels
    left, top, width, height = (int(v) for v in box.split())
    return pixels[top : top + height, left : left + width]


@contextmanager
def png_output(target: Path | BinaryIO) -> Iterator[Path | BinaryIO]:
    """Where a PNG is saved: a binary stream itself (a notebook's in-memory PNG), else an
    atomic temporary file that becomes ``target``."""
    if hasattr(target, "write"):
        yield target
    else:
        with atomic_output(target) as tmp:
            yield tmp


def check_png(path: str | Path | BinaryIO):
    """``path`` as a Path ending in .png, or a binary stream unchanged."""
    if hasattr(path, "write"):
        return path
    target = Path(path)
    if target.suffix.lower() != ".png":
        raise SpectralError(f"{target}: expected a file name ending in .png")
    return target


def check_image(values: ArrayLike, what: str) -> NDArray:
    array = np.asarray(values)
    if not np.issubdtype(array.dtype, np.number) or np.issubdtype(array.dtype, np.complexfloating):
        raise SpectralError(f"{what}: dtype {array.dtype}; expected real numbers")
    if array.ndim != 3 or array.shape[2] != 3 or array.shape[0] == 0 or array.shape[1] == 0:
        raise SpectralError(f"{what}: shape {array.shape}; expected (height, width, 3)")
    return array

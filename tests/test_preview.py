"""Display previews: exposure, sRGB encoding, space conversion, PNG files, comparison figure."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from spectral.analysis.figures import DELTA_E_LABEL, comparison_size, write_comparison_png
from spectral.colorimetry.spaces import colour_space
from spectral.errors import SpectralError
from spectral.io.png import to_display_srgb, write_png

SRGB = colour_space("srgb-linear")
XYZ = colour_space("xyz")

# IEC 61966-2-1 linear sRGB → XYZ (D65), written out here rather than taken from the code.
SRGB_TO_XYZ = np.array(
    [
        [0.4124, 0.3576, 0.1805],
        [0.2126, 0.7152, 0.0722],
        [0.0193, 0.1192, 0.9505],
    ]
)


def srgb_encode(v):
    """The sRGB transfer function, from IEC 61966-2-1."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(np.abs(v), 1 / 2.4) - 0.055)


def expected_8bit(linear):
    return np.rint(np.clip(srgb_encode(np.clip(linear, 0, None)), 0, 1) * 255).astype(np.uint8)


def pixel(values):
    return np.array(values, dtype=np.float64).reshape(1, 1, 3)


def test_middle_grey_encodes_to_118():
    out = to_display_srgb(pixel([0.18, 0.18, 0.18]), SRGB)
    assert out.dtype == np.uint8 and out.shape == (1, 1, 3)
    # 1.055 · 0.18^(1/2.4) − 0.055 = 0.4614 → 117.7 → 118
    assert round(float(srgb_encode(0.18)) * 255) == 118
    np.testing.assert_array_equal(out[0, 0], [118, 118, 118])


def test_exposure_doubles_linear_values_before_encoding():
    np.testing.assert_array_equal(to_display_srgb(pixel([0.5, 0.5, 0.5]), SRGB, 1.0), 255)
    np.testing.assert_array_equal(to_display_srgb(pixel([0.5, 0.5, 0.5]), SRGB, 0.0), 188)
    # +1 EV on 0.09 equals 0 EV on 0.18; −2 EV on 0.72 too
    np.testing.assert_array_equal(to_display_srgb(pixel([0.09] * 3), SRGB, 1.0), 118)
    np.testing.assert_array_equal(to_display_srgb(pixel([0.72] * 3), SRGB, -2.0), 118)
    # exposure acts on linear values: encoding 0.5 then doubling would give 255 too, but
    # 0.25 at +1 EV must be encode(0.5) = 188, not 2 · encode(0.25) = 2 · 137
    np.testing.assert_array_equal(to_display_srgb(pixel([0.25] * 3), SRGB, 1.0), 188)


def test_random_values_match_the_reference_formula():
    linear = np.random.default_rng(5).uniform(0, 1, size=(8, 9, 3))
    np.testing.assert_array_equal(to_display_srgb(linear, SRGB), expected_8bit(linear))
    # in range after the exposure (0.7 · √2 < 1): exactly the plain formula
    np.testing.assert_array_equal(
        to_display_srgb(0.7 * linear, SRGB, 0.5), expected_8bit(0.7 * linear * 2**0.5)
    )


def test_clipping():
    # over range and out of gamut keep their hue (tests/test_display.py has the formulas):
    # a 7 in green is divided by 7, not clipped per channel
    out = to_display_srgb(pixel([0.0, 7.0, 1.0]), SRGB)
    np.testing.assert_array_equal(out[0, 0], expected_8bit([0.0, 1.0, 1 / 7]))
    out = to_display_srgb(pixel([np.nan, np.inf, 0.0]), SRGB)
    np.testing.assert_array_equal(out[0, 0], [0, 255, 0])
    # the linear toe: 0.002 is below the 0.0031308 break point
    assert to_display_srgb(pixel([0.002] * 3), SRGB)[0, 0, 0] == round(12.92 * 0.002 * 255)


def test_xyz_white_is_srgb_white():
    x, y = 0.3127, 0.3290  # D65
    for luminance, expected in ((1.0, 255), (0.18, 118)):
        xyz = luminance * np.array([x / y, 1.0, (1 - x - y) / y])
        np.testing.assert_array_equal(to_display_srgb(pixel(xyz), XYZ)[0, 0], [expected] * 3)


def test_xyz_colour_converts_to_srgb():
    rgb = np.array([0.2, 0.5, 0.1])
    out = to_display_srgb(pixel(SRGB_TO_XYZ @ rgb), XYZ)
    # the 4-decimal standard matrix may move a channel by one level at most
    assert np.max(np.abs(out[0, 0].astype(int) - expected_8bit(rgb).astype(int))) <= 1
    # and XYZ of a saturated red stays red
    red = to_display_srgb(pixel(SRGB_TO_XYZ @ [0.6, 0.0, 0.0]), XYZ)[0, 0]
    assert red[0] == expected_8bit(0.6) and red[1] <= 1 and red[2] <= 1


def test_other_rgb_space_converts_through_xyz():
    """ACEScg's white is ACES's (≈ D60), not D65: white in ACEScg is not exactly sRGB white,
    but a colour computed through the colour-science matrices lands where expected."""
    acescg = colour_space("acescg")
    rgb = np.array([0.3, 0.2, 0.05])
    in_acescg = acescg.matrix_from_xyz @ (SRGB.matrix_to_xyz @ rgb)
    np.testing.assert_array_equal(
        to_display_srgb(pixel(in_acescg), acescg), pixel(expected_8bit(rgb))
    )
    assert not np.array_equal(
        to_display_srgb(pixel(in_acescg), acescg), to_display_srgb(pixel(in_acescg), SRGB)
    )


def test_bad_preview_input():
    with pytest.raises(SpectralError, match=r"expected \(height, width, 3\)"):
        to_display_srgb(np.ones((4, 4)), SRGB)
    with pytest.raises(SpectralError, match="expected a finite number"):
        to_display_srgb(pixel([1, 1, 1]), SRGB, float("nan"))


# --- files --------------------------------------------------------------------------------


def test_write_png_round_trip(tmp_path):
    linear = np.random.default_rng(1).uniform(0, 1.4, size=(7, 11, 3))  # in range at −0.5 EV
    path = tmp_path / "preview.png"
    write_png(path, linear, SRGB, exposure_ev=-0.5)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = mpimg.imread(path)
    assert back.shape == (7, 11, 3)
    np.testing.assert_array_equal(
        np.rint(back * 255).astype(np.uint8), expected_8bit(linear * 2**-0.5)
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["preview.png"]


def test_write_png_rejects_other_suffix_and_keeps_existing(tmp_path):
    with pytest.raises(SpectralError, match=r"\.png"):
        write_png(tmp_path / "preview.jpg", np.ones((2, 2, 3)), SRGB)
    path = tmp_path / "keep.png"
    write_png(path, np.full((2, 2, 3), 0.18), SRGB)
    before = path.read_bytes()
    with pytest.raises(SpectralError):
        write_png(path, np.ones((2, 2, 4)), SRGB)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


def _panels(height, width):
    red = np.zeros((height, width, 3))
    red[..., 0] = 0.5  # display (188, 0, 0)
    green = np.zeros((height, width, 3))
    green[..., 1] = 0.18  # display (0, 118, 0)
    return red, green


def _count(image_8bit, rgb, tolerance=0):
    """Pixels of ``image_8bit`` within ``tolerance`` levels of ``rgb`` in every channel."""
    difference = np.abs(image_8bit[..., :3].astype(int) - np.asarray(rgb, dtype=int))
    return int(np.count_nonzero(np.all(difference <= tolerance, axis=-1)))


@pytest.mark.parametrize(("height", "width"), [(40, 60), (300, 400)])
def test_comparison_png(tmp_path, height, width):
    red, green = _panels(height, width)
    delta_e = np.tile(np.linspace(0, 6, width), (height, 1))
    path = tmp_path / "compare.png"
    write_comparison_png(path, [red, green], delta_e, SRGB, titles=["spectral", "rgb"])
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    figure = mpimg.imread(path)
    # the layout's size, cropped to its content (less than one margin on each side)
    layout = np.array(comparison_size(height, width, 2))
    assert np.all(layout - 24 <= figure.shape[:2]) and np.all(figure.shape[:2] <= layout)
    scale = max(1, -(-256 // max(height, width)))
    assert figure.shape[0] >= height * scale and figure.shape[1] >= 3 * width * scale
    pixels = np.rint(figure * 255).astype(np.uint8)
    # each panel is shown pixel for pixel (or by a whole factor), at the display colour;
    # only the frame (antialiased, up to 2 pixels) may cover its edge
    inner = (height * scale - 4) * (width * scale - 4)
    assert inner <= _count(pixels, (188, 0, 0)) <= height * width * scale**2
    assert inner <= _count(pixels, (0, 118, 0)) <= height * width * scale**2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare.png"]


def test_comparison_size_grows_with_the_image():
    small = comparison_size(300, 400, 2)
    large = comparison_size(600, 800, 2)
    assert large[0] - small[0] == 300
    assert large[1] - small[1] == 3 * 400  # two panels and the ΔE map
    assert comparison_size(300, 400, 3)[1] - small[1] == 400 + 12
    # tiny images are enlarged by a whole factor
    assert comparison_size(32, 16, 2)[0] == comparison_size(256, 128, 2)[0]


def test_comparison_exposure_and_heat_map(tmp_path):
    red, green = _panels(20, 30)
    delta_e = np.zeros((20, 30))
    delta_e[:, 15:] = 10.0  # right half at the top of the colour bar
    path = tmp_path / "exposed.png"
    write_comparison_png(path, [red, green], delta_e, SRGB, exposure_ev=1.0, max_delta_e=10.0)
    pixels = np.rint(mpimg.imread(path) * 255).astype(np.uint8)
    assert _count(pixels, (255, 0, 0)) > 0  # 0.5 at +1 EV
    assert _count(pixels, (188, 0, 0)) == 0
    import matplotlib

    cmap = matplotlib.colormaps["magma"]
    low = np.array(cmap(0.0)[:3]) * 255
    high = np.array(cmap(1.0)[:3]) * 255
    # each half of the map (20 × 15 pixels, enlarged 9 times), and not the other half;
    # matplotlib truncates colour-map values to 8 bits, so allow one level
    half = (20 * 9 - 4) * (15 * 9 - 4)
    assert half <= _count(pixels, low, 1) < 2 * half
    assert half <= _count(pixels, high, 1) < 2 * half


def test_comparison_errors(tmp_path):
    red, green = _panels(4, 5)
    path = tmp_path / "c.png"
    with pytest.raises(SpectralError, match="at least one image"):
        write_comparison_png(path, [], np.zeros((4, 5)), SRGB)
    with pytest.raises(SpectralError, match="same size"):
        write_comparison_png(path, [red, green[:3]], np.zeros((4, 5)), SRGB)
    with pytest.raises(SpectralError, match=r"expected \(4, 5\)"):
        write_comparison_png(path, [red, green], np.zeros((5, 4)), SRGB)
    with pytest.raises(SpectralError, match="3 titles for 1 panels"):
        write_comparison_png(path, [red], np.zeros((4, 5)), SRGB, titles=["a", "b", "c"])
    with pytest.raises(SpectralError, match="max_delta_e"):
        write_comparison_png(path, [red], np.zeros((4, 5)), SRGB, max_delta_e=0)
    with pytest.raises(SpectralError, match=r"\.png"):
        write_comparison_png(tmp_path / "c.svg", [red], np.zeros((4, 5)), SRGB)
    assert list(tmp_path.iterdir()) == []


def test_comparison_titles_and_label(tmp_path, monkeypatch):
    """The titles and the colour bar label reach the figure (checked on the figure object)."""
    from spectral.analysis import plots

    plt = plots.pyplot()
    seen = {}
    close = plt.close

    def spy(fig):
        seen["titles"] = [ax.get_title() for ax in fig.axes]
        seen["labels"] = [ax.get_ylabel() for ax in fig.axes]
        close(fig)

    monkeypatch.setattr(plt, "close", spy)
    red, green = _panels(4, 5)
    write_comparison_png(tmp_path / "t.png", [red, green], np.ones((4, 5)), SRGB, titles=["S", "R"])
    assert seen["titles"][:3] == ["S", "R", DELTA_E_LABEL]
    assert DELTA_E_LABEL in seen["labels"]
    assert DELTA_E_LABEL == "ΔE 2000"

"""Display of renders: hue-preserving previews and swatches (negative channels on the
encoded scale), exposure (validated at parse time), auto-exposure, tone curves, chromatic
adaptation, figure titles and colour bars."""

from __future__ import annotations

import json
import math

import matplotlib.image as mpimg
import numpy as np
import pytest
from conftest import GREY_SPHERE, run_cli

from spectral.analysis.figures import write_comparison_png
from spectral.colorimetry.adaptation import adaptation, light_white
from spectral.colorimetry.projection import Projection
from spectral.colorimetry.spaces import colour_space
from spectral.errors import SpectralError
from spectral.io.exr import read_exr
from spectral.io.png import (
    DELTA_E_RANGE,
    auto_exposure,
    display_linear,
    far_outside_gamut,
    read_preview,
    to_display_srgb,
)
from spectral.scene.loader import load_scene
from spectral.spectra.library import resolve
from spectral.spectra.spectrum import DEFAULT_GRID

SRGB = colour_space("srgb-linear")
LUMA = SRGB.matrix_to_xyz[1]  # Y of linear sRGB (colour-science's matrix)
assert np.allclose(LUMA, [0.2126, 0.7152, 0.0722], atol=1e-4)  # IEC 61966-2-1


def srgb_encode(v):
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(np.abs(v), 1 / 2.4) - 0.055)


def eight_bit(linear):
    return np.rint(srgb_encode(linear) * 255).astype(np.uint8)


def pixel(values):
    return np.array(values, dtype=np.float64).reshape(1, 1, 3)


def shown(values, *args, **kwargs):
    return display_linear(pixel(values), SRGB, *args, **kwargs)[0, 0]


SCENE = (
    """
[settings]
shading = "{shading}"
grid = "400:700:10"
[camera]
kind = "orthographic"
position = [0, 0, 5]
width = 4.0
resolution = [32, 24]
exposure = {exposure}
[[lights]]
kind = "directional"
spectrum = "{light}"
direction = [0, 0, 1]
{amount} = {intensity}
"""
    + GREY_SPHERE
)


def scene_file(tmp_path, light="cie:D65", intensity=1.0, exposure=0.0, shading="classic"):
    amount = "intensity" if shading == "classic" else "irradiance"
    text = SCENE.format(
        light=light, intensity=intensity, exposure=exposure, shading=shading, amount=amount
    )
    path = tmp_path / "scene.toml"
    path.write_text(text, encoding="utf-8")
    return path


def ok(done):
    assert done.returncode == 0, done.stderr
    return done


# --- hue-preserving display ---------------------------------------------------------------


def led_colour(peak_nm=450, luminance=0.6):
    """Linear sRGB of an LED scaled to luminance Y, as the classic flavour lights it."""
    projection = Projection.create(DEFAULT_GRID, "cie1931", SRGB)
    values = resolve(f"led:{peak_nm}", DEFAULT_GRID).values
    return projection(values) * luminance / projection.xyz(values)[1]


def test_blue_led_shows_blue_not_magenta():
    colour = led_colour()
    assert colour[2] > 20 and colour[1] < -1  # far over range and out of gamut
    out = to_display_srgb(pixel(colour), SRGB)[0, 0]
    # per-channel clipping gave (255, 0, 255), magenta; hue kept: blue, little red, no green
    assert out[2] == 255 and out[1] == 0 and out[0] < 128


def test_out_of_gamut_colour_mixes_with_grey_of_its_luminance():
    colour = np.array([-0.05, 0.3, 0.1])
    y = colour @ LUMA
    out = shown(colour)
    assert out.min() == pytest.approx(0.0, abs=1e-12)
    assert out @ LUMA == pytest.approx(y, rel=1e-9)  # luminance kept
    # on the line from the grey of the same luminance to the colour (dominant hue kept)
    grey = y / LUMA.sum()  # (g, g, g) of luminance Y
    mix = (out - grey) / (colour - grey)
    np.testing.assert_allclose(mix, mix[0], rtol=1e-9)
    assert 0 < mix[0] < 1


def test_over_range_colour_is_divided_by_its_largest_channel():
    np.testing.assert_allclose(shown([2.0, 1.0, 0.5]), [1.0, 0.5, 0.25])
    np.testing.assert_allclose(shown([3.0, 3.0, 3.0]), [1.0, 1.0, 1.0])
    # in range and in gamut: unchanged
    np.testing.assert_array_equal(shown([0.2, 0.9, 0.0]), [0.2, 0.9, 0.0])


def test_reinhard_tone_curve():
    # grey: Y → Y / (1 + Y)
    for v in (0.25, 1.0, 3.0):
        y = v * LUMA.sum()  # 1 up to the matrix's rounding
        np.testing.assert_allclose(shown([v] * 3, tone="reinhard"), [v / (1 + y)] * 3)
    colour = np.array([0.8, 0.4, 0.2])
    np.testing.assert_allclose(shown(colour, tone="reinhard"), colour / (1 + colour @ LUMA))
    with pytest.raises(SpectralError, match="did you mean 'reinhard'"):
        shown(colour, tone="reinhart")


@pytest.mark.parametrize("ev", [1024.0, 1e308, 300.0, 5000.5])
def test_any_finite_exposure_shows_full_brightness_with_hue(ev):
    image = np.zeros((2, 2, 3))
    image[0, 0] = [0.1, 0.05, 0.0]
    image[1, 1] = [1e-30, 0.0, 0.0]
    out = to_display_srgb(image, SRGB, ev)
    np.testing.assert_array_equal(out[0, 0], eight_bit([1.0, 0.5, 0.0]))
    np.testing.assert_array_equal(out[1, 1], [255, 0, 0])
    np.testing.assert_array_equal(out[0, 1], [0, 0, 0])  # black stays black


@pytest.mark.parametrize("ev", [-1024.0, -1e308])
def test_huge_negative_exposure_is_black(ev):
    out = to_display_srgb(np.full((2, 2, 3), 1e30), SRGB, ev)
    np.testing.assert_array_equal(out, 0)


def test_exposure_is_exact_where_in_range():
    linear = np.random.default_rng(3).uniform(0, 0.01, size=(5, 6, 3))
    for ev in (6.0, 6.3, -0.7):
        scaled = linear * 2.0**ev
        inside = scaled.max(axis=-1) <= 1
        out = to_display_srgb(linear, SRGB, ev)
        np.testing.assert_array_equal(out[inside], eight_bit(scaled[inside]))


def test_far_outside_gamut_threshold():
    y_of = lambda c: np.asarray(c) @ LUMA  # noqa: E731
    assert not far_outside_gamut(np.array([0.5, 0.5, 0.5]), SRGB)
    near = np.array([0.5, 0.5, 0.0])
    near[2] = -0.04 * y_of(near)  # −4 % of Y
    assert not far_outside_gamut(near, SRGB)
    far = np.array([0.5, 0.5, 0.0])
    far[2] = -0.06 * y_of(far)
    assert far_outside_gamut(far, SRGB)
    assert far_outside_gamut(led_colour(), SRGB)
    assert not far_outside_gamut(np.zeros(3), SRGB)


# --- exposure in scene files and on the command line --------------------------------------


@pytest.mark.parametrize("value", ["1e308", "-301", "inf", "nan"])
def test_camera_exposure_is_validated_at_parse_time(tmp_path, value):
    with pytest.raises(SpectralError, match=r"\[camera\]: key 'exposure'"):
        load_scene(scene_file(tmp_path, exposure=value))


def test_render_png_at_exposure_1024_does_not_crash_or_leave_the_exr(tmp_path):
    """Regression: exposure 1024 with --png raised OverflowError after the EXR was written."""
    path = scene_file(tmp_path, exposure=1024)
    done = run_cli("render", path, "--out", "x.exr", "--png", "x.png", cwd=tmp_path)
    assert done.returncode == 2 and "exposure 1024.0 EV" in done.stderr
    assert not (tmp_path / "x.exr").exists()
    high = scene_file(tmp_path, exposure=300)
    ok(run_cli("render", high, "--out", "x.exr", "--png", "x.png", cwd=tmp_path))
    done = run_cli("render", high, "--out", "y.exr", "--exposure", "1e308", cwd=tmp_path)
    assert done.returncode == 2 and "--exposure: exposure 1e+308 EV" in done.stderr
    done = run_cli(
        "render", path, "--out", "z.exr", "--png", "z.png", "--exposure", "200", cwd=tmp_path
    )
    ok(done)
    image = read_preview(tmp_path / "z.png") / 255
    assert image[12, 16, :3].max() == 1.0  # the sphere's centre at full brightness


def test_exposure_option_overrides_the_camera(tmp_path):
    path = scene_file(tmp_path, exposure=-3)
    ok(run_cli("render", path, "--out", "a.exr", "--png", "a.png", cwd=tmp_path))
    done = ok(
        run_cli(
            "render", path, "--out", "b.exr", "--png", "b.png", "--exposure", "-1", cwd=tmp_path
        )
    )
    assert "preview: exposure -1.00 EV" in done.stdout
    a = np.asarray(read_exr(tmp_path / "a.exr").rgb, dtype=np.float64)
    for name, ev in (("a.png", -3.0), ("b.png", -1.0)):
        png = read_preview(tmp_path / name).astype(np.float64)
        np.testing.assert_array_equal(png, to_display_srgb(a, SRGB, ev))


# --- auto-exposure --------------------------------------------------------------------------


def test_auto_exposure_maps_the_percentile_of_luminance_to_one():
    y = np.linspace(0.0, 0.5, 101)
    image = np.repeat(y[:, None], 3, axis=1).reshape(101, 1, 3) / LUMA.sum()
    ev, level = auto_exposure(image, SRGB, 90.0)
    assert level == pytest.approx(0.45)
    assert ev == pytest.approx(-math.log2(0.45))
    where = np.zeros((101, 1), dtype=bool)
    where[:11] = True  # Y from 0 to 0.05
    ev, level = auto_exposure(image, SRGB, 100.0, where)
    assert level == pytest.approx(0.05) and ev == pytest.approx(-math.log2(0.05))
    assert auto_exposure(np.zeros((2, 2, 3)), SRGB) == (0.0, 0.0)
    with pytest.raises(SpectralError, match="percentile"):
        auto_exposure(image, SRGB, 0.0)


def test_physical_render_is_dark_until_auto_exposure(tmp_path):
    path = scene_file(tmp_path, shading="physical", intensity=0.01)
    done = ok(run_cli("render", path, "--out", "a.exr", "--png", "a.png", cwd=tmp_path))
    assert "the preview is dark" in done.stdout and "--auto-exposure would use" in done.stdout
    assert read_preview(tmp_path / "a.png").max() < 0.2 * 255
    done = ok(
        run_cli("render", path, "--out", "b.exr", "--png", "b.png", "--auto-exposure", cwd=tmp_path)
    )
    rgb = np.asarray(read_exr(tmp_path / "b.exr").rgb, dtype=np.float64)
    hit = read_exr(tmp_path / "b.exr").object_id >= 0
    y99 = np.percentile((rgb @ LUMA)[hit], 99)
    line = next(x for x in done.stdout.splitlines() if x.startswith("auto exposure"))
    assert f"{-math.log2(y99):+.2f} EV" in line
    assert "99th percentile of Y over object pixels" in line
    assert "the preview is dark" not in done.stdout
    png = read_preview(tmp_path / "b.png").astype(np.float64)
    np.testing.assert_array_equal(png, to_display_srgb(rgb, SRGB, -math.log2(y99)))
    assert png.max() == 255


def test_auto_exposure_and_exposure_are_exclusive(tmp_path):
    path = scene_file(tmp_path)
    done = run_cli(
        "render", path, "--out", "a.exr", "--exposure", "1", "--auto-exposure", cwd=tmp_path
    )
    assert done.returncode == 2 and "not allowed with" in done.stderr
    done = run_cli(
        "render", path, "--out", "a.exr", "--png", "a.png", "--auto-exposure",
        "--percentile", "150", cwd=tmp_path,
    )  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]
    assert done.returncode == 2 and "expected a percentile" in done.stderr
    done = run_cli("render", path, "--out", "a.exr", "--percentile", "90", cwd=tmp_path)
    assert done.returncode == 2 and "goes with --auto-exposure" in done.stderr


def test_auto_exposure_before_the_scene_is_a_flag(tmp_path):
    """`--auto-exposure SCENE` renders SCENE (an optional value would swallow it as P)."""
    path = scene_file(tmp_path)
    done = run_cli(
        "render", "--auto-exposure", "--percentile", "50", path, "--out", "a.exr",
        "--png", "a.png", cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "auto exposure" in done.stdout
    assert (tmp_path / "a.png").is_file()


# --- tone and swatches on the command line ------------------------------------------------


def test_spectra_show_blue_led_swatch_is_blue_and_says_far_outside():
    done = ok(run_cli("spectra", "show", "led:450"))
    line = next(x for x in done.stdout.splitlines() if x.startswith("# sRGB"))
    swatch = line.split()[-1]
    assert swatch != "#ff00ff" and swatch[5:] == "ff" and swatch[3:5] == "00"
    assert int(swatch[1:3], 16) < 0x80
    assert "far outside the sRGB gamut" in done.stdout
    # in-gamut colours are as before, and get no note
    done = ok(run_cli("spectra", "show", "colorchecker:13"))
    line = next(x for x in done.stdout.splitlines() if x.startswith("# sRGB"))
    assert line.split()[-1] == "#2e3e97"
    assert "far outside" not in done.stdout


def test_plot_swatch_sits_beside_the_data(tmp_path, monkeypatch):
    """The swatch was drawn inside the plot's top right corner, over a rising curve."""
    from spectral.analysis import plots

    plt = plots.pyplot()
    seen = {}
    close = plt.close

    def spy(fig):
        seen["axes"] = [ax.get_position() for ax in fig.axes]
        seen["images"] = [img.get_array() for ax in fig.axes for img in ax.get_images()]
        close(fig)

    monkeypatch.setattr(plt, "close", spy)
    done = ok(run_cli("spectra", "show", "cie:A", "--plot", tmp_path / "a.png"))
    plot_box, swatch_box = seen["axes"]
    assert swatch_box.x0 >= plot_box.x1  # entirely to the right of the data
    swatch = next(x for x in done.stdout.splitlines() if x.startswith("# sRGB")).split()[-1]
    expected = [int(swatch[i : i + 2], 16) / 255 for i in (1, 3, 5)]
    np.testing.assert_allclose(np.asarray(seen["images"][0])[0, 0], expected)


def test_tone_option(tmp_path):
    path = scene_file(tmp_path, intensity=4.0)  # over range: the sphere's centre at Y ≈ 2
    ok(run_cli("render", path, "--out", "a.exr", "--png", "clip.png", cwd=tmp_path))
    ok(
        run_cli(
            "render", path, "--out", "a.exr", "--png", "r.png", "--tone", "reinhard", cwd=tmp_path
        )
    )
    rgb = np.asarray(read_exr(tmp_path / "a.exr").rgb, dtype=np.float64)
    r = read_preview(tmp_path / "r.png").astype(np.float64)
    np.testing.assert_array_equal(r, to_display_srgb(rgb, SRGB, tone="reinhard"))
    assert not np.array_equal(r, read_preview(tmp_path / "clip.png").astype(np.float64))
    done = run_cli(
        "render", path, "--out", "b.exr", "--png", "b.png", "--tone", "gamma", cwd=tmp_path
    )
    assert done.returncode == 2 and "--tone 'gamma'" in done.stderr


def test_render_says_when_a_light_is_far_outside_the_gamut(tmp_path):
    led = scene_file(tmp_path, light="led:450")
    done = ok(run_cli("render", led, "--out", "a.exr", "--model", "both", cwd=tmp_path))
    assert "light [[lights]] #1 (led:450) is far outside the srgb-linear gamut" in done.stdout
    assert (
        "pixels far outside the srgb-linear gamut" in done.stdout
        and "(spectral model)" in done.stdout
    )
    report = ok(
        run_cli("compare", "a.spectral-model.exr", "a.rgb-model.exr", "--json", cwd=tmp_path)
    )
    shares = json.loads(report.stdout)["far_outside_gamut"]
    assert shares["a"] > 0.1 and shares["b"] > 0.1  # the lit sphere is the LED's blue
    done = ok(run_cli("compare", "a.spectral-model.exr", "a.rgb-model.exr", cwd=tmp_path))
    assert "note: pixels far outside the srgb-linear gamut" in done.stdout
    done = ok(run_cli("render", scene_file(tmp_path), "--out", "b.exr", cwd=tmp_path))
    assert "far outside" not in done.stdout


# --- chromatic adaptation -----------------------------------------------------------------


@pytest.mark.parametrize("transform", ["von-kries", "bradford", "cat16"])
def test_adaptation_shows_the_light_white_as_neutral(transform):
    white = light_white("cie:A", DEFAULT_GRID)
    cat = adaptation(white, SRGB, transform, "cie:A")
    grey = 0.18 * (white @ SRGB.matrix_from_xyz.T)  # the light's white at Y = 0.18, linear
    out = to_display_srgb(pixel(grey), SRGB, adaptation=cat)[0, 0]
    np.testing.assert_array_equal(out, [118, 118, 118])
    unadapted = to_display_srgb(pixel(grey), SRGB)[0, 0]
    assert unadapted[0] > unadapted[2] + 40  # A is orange without adaptation
    assert cat.label == f"adapted cie:A → D65 ({transform})"


def test_adaptation_transforms_differ_and_bad_names_fail():
    white = light_white("cie:F11", DEFAULT_GRID)
    vk = adaptation(white, SRGB, "von-kries").matrix
    bradford = adaptation(white, SRGB, "bradford").matrix
    assert np.abs(vk - bradford).max() > 1e-3
    with pytest.raises(SpectralError, match="did you mean 'bradford'"):
        adaptation(white, SRGB, "bradfrod")
    with pytest.raises(SpectralError, match="cie:D66"):
        light_white("cie:D66", DEFAULT_GRID)
    with pytest.raises(SpectralError, match=r"--adapt-to 'colorchecker:1'.*emission"):
        light_white("colorchecker:1", DEFAULT_GRID)
    with pytest.raises(SpectralError, match="no luminance"):
        light_white("constant:0", DEFAULT_GRID)


def test_render_adapt_to_scene(tmp_path):
    path = scene_file(tmp_path, light="cie:A")
    ok(run_cli("render", path, "--out", "a.exr", "--png", "a.png", cwd=tmp_path))
    done = ok(
        run_cli(
            "render", path, "--out", "b.exr", "--png", "b.png", "--adapt-to", "scene", cwd=tmp_path
        )
    )
    assert "adapted cie:A → D65 (bradford)" in done.stdout
    plain = read_preview(tmp_path / "a.png")[12, 16].astype(np.float64)
    adapted = read_preview(tmp_path / "b.png")[12, 16].astype(np.float64)
    assert plain[0] - plain[2] > 40  # the grey sphere under A looks orange
    assert np.ptp(adapted) <= 1  # and neutral to a viewer adapted to A
    np.testing.assert_array_equal(
        read_exr(tmp_path / "a.exr").rgb, read_exr(tmp_path / "b.exr").rgb
    )  # EXRs untouched
    done = run_cli(
        "render", path, "--out", "c.exr", "--png", "c.png", "--adapt-to", "cie:Q", cwd=tmp_path
    )
    assert done.returncode == 2 and not (tmp_path / "c.exr").exists()


# --- figures: titles and colour bars ------------------------------------------------------


@pytest.fixture
def figures(monkeypatch):
    """The figures the code closes: suptitle, axes titles, colour ranges, label boxes."""
    from spectral.analysis import plots

    plt = plots.pyplot()
    seen = []
    close = plt.close

    def spy(fig):
        renderer = fig.canvas.get_renderer()
        heat = [im for ax in fig.axes for im in ax.get_images() if im.get_cmap().name == "magma"]
        labels = [ax.yaxis.label for ax in fig.axes if ax.get_ylabel()]
        seen.append(
            {
                "title": fig._suptitle.get_text() if fig._suptitle else "",
                "clim": [im.get_clim() for im in heat],
                "tight": fig.get_tightbbox(renderer),
                "label_boxes": [t.get_window_extent(renderer) for t in labels],
                "dpi": fig.dpi,
            }
        )
        close(fig)

    monkeypatch.setattr(plt, "close", spy)
    return seen


def test_render_comparison_names_scene_and_light_with_fixed_range(tmp_path, figures):
    path = scene_file(tmp_path, light="cie:F11")
    args = ("render", path, "--out", "a.exr", "--model", "both", "--png", "a.png")
    ok(run_cli(*args, cwd=tmp_path))
    ok(run_cli(*args, "--vmax", "2.5", cwd=tmp_path))
    first, second = figures
    assert "scene.toml" in first["title"] and "lights cie:F11" in first["title"]
    assert "exposure +0.00 EV" in first["title"] and "no adaptation" in first["title"]
    assert first["clim"] == [(0.0, DELTA_E_RANGE)] and second["clim"] == [(0.0, 2.5)]
    for bad in ("0", "nan", "1e308"):  # 1e308 overflowed matplotlib's colour bar
        done = run_cli(*args, "--vmax", bad, cwd=tmp_path)
        assert done.returncode == 2 and "--vmax" in done.stderr and "expected" in done.stderr


def test_demo_figures_share_one_colour_range(tmp_path, figures):
    ok(run_cli("demo", "--out", tmp_path / "d", "--resolution", "32x24", "--quiet"))
    assert [f["clim"] for f in figures] == [[(0.0, DELTA_E_RANGE)]] * 3  # and the Cornell box
    assert figures[0]["title"].startswith("colorchecker")
    assert figures[2]["title"].startswith("cornell_box")
    assert "lights cie:D65" in figures[0]["title"] and "lights cie:F11" in figures[1]["title"]


def test_compare_figures_title_range_and_display(tmp_path, figures):
    path = scene_file(tmp_path, light="cie:A")
    ok(run_cli("render", path, "--out", "a.exr", "--model", "both", cwd=tmp_path))
    done = ok(
        run_cli(
            "compare", "a.spectral-model.exr", "a.rgb-model.exr", "--out", "cmp", "--auto-exposure",
            "--adapt-to", "cie:A", "--vmax", "4", cwd=tmp_path,
        )
    )  # fmt: skip
    assert "figures: exposure" in done.stdout and "(auto)" in done.stdout
    assert "far outside" not in done.stdout  # a grey sphere under A is inside sRGB
    difference, side = figures
    for figure in (difference, side):
        assert "a.spectral-model.exr vs a.rgb-model.exr" in figure["title"]
        assert "lights directional cie:A" in figure["title"] and "scene.toml" in figure["title"]
        assert figure["clim"] == [(0.0, 4.0)]
    assert "adapted cie:A → D65" in side["title"]
    done = run_cli(
        "compare", "a.spectral-model.exr", "a.rgb-model.exr", "--adapt-to", "scene", cwd=tmp_path
    )
    assert done.returncode == 2 and "compare has no scene" in done.stderr


def test_colour_bar_label_is_never_cut_off(tmp_path, figures):
    """Regression: at small heights (and with long tick labels) the bar's label ran off the
    figure; the PNG now grows to its content."""
    for height, width in ((12, 400), (48, 64)):
        panel = np.full((height, width, 3), 0.18)
        de = np.tile(np.linspace(0, 0.0012, width), (height, 1))
        path = tmp_path / f"c{height}.png"
        write_comparison_png(path, [panel, panel], de, SRGB, title="a · b")
        figure = figures[-1]
        saved_h, saved_w = mpimg.imread(path).shape[:2]
        tight = figure["tight"]  # inches
        for box in figure["label_boxes"]:
            # the label's right and bottom edges lie inside the saved image
            assert box.x1 - tight.x0 * figure["dpi"] <= saved_w
            assert box.y0 >= tight.y0 * figure["dpi"] - 1
            assert box.width > 0 and box.height > 0
        assert saved_h >= height and saved_w >= 3 * width


def test_spectra_show_prints_a_negative_channel_on_the_encoded_scale():
    done = run_cli("spectra", "show", "led:450")
    assert done.returncode == 0, done.stderr
    line = next(x for x in done.stdout.splitlines() if x.startswith("# sRGB (encoded"))
    r, g, b = (float(v) for v in line.split(":")[1].split()[:3])
    # linear G is −3.395 (far out of gamut): mirrored encoding −1.70, not 12.92 × −3.395
    assert g == pytest.approx(-(1.055 * 3.3946 ** (1 / 2.4) - 0.055), abs=2e-3)
    assert -2 < g < 0 and b > 1 and r > 1

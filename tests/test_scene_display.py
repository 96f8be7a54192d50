"""A scene's [display] table (exposure, adaptation, tone and transform of its previews),
the command line's display options over it key by key, --adapt-to scene with area lights
and backgrounds, titled previews with their text chunks, and the ΔE map's note when the
two models agree."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import GREY_SPHERE, run_cli
from PIL import Image

import spectral as sp
from spectral.errors import SpectralError
from spectral.io.exr import read_exr
from spectral.io.png import BUILT_IN_DISPLAY, DisplayOptions, read_preview, to_display_srgb
from spectral.outputs import agreement_note

SRGB = sp.colour_space("srgb-linear")

SCENE = (
    """
[settings]
grid = "400:700:10"
{display}
[camera]
kind = "orthographic"
position = [0, 0, 5]
width = 4.0
resolution = [32, 24]
[[lights]]
kind = "directional"
spectrum = "{light}"
direction = [0, 0, 1]
"""
    + GREY_SPHERE
)


def scene_file(tmp_path, display: str = "", light: str = "cie:A"):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE.format(display=display, light=light), encoding="utf-8")
    return path


def ok(done):
    assert done.returncode == 0, done.stderr
    return done


def centre(tmp_path, name):
    return read_preview(tmp_path / name)[12, 16].astype(np.float64)


# --- the [display] table ----------------------------------------------------------------


def test_display_table_parses_each_key(tmp_path):
    scene = sp.load_scene(
        scene_file(
            tmp_path, '[display]\nexposure = "auto"\npercentile = 90\nadapt_to = "scene"\n'
            'tone = "reinhard"\ncat = "cat16"'
        )
    )  # fmt: skip
    assert scene.display == DisplayOptions(None, 90.0, "reinhard", "scene", "cat16")
    assert sp.load_scene(scene_file(tmp_path, "[display]\nexposure = -1.5")).display == (
        DisplayOptions(-1.5)
    )
    assert sp.load_scene(scene_file(tmp_path)).display == DisplayOptions()


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ('exposure = "bright"', ["[display]", "'exposure'", '"auto"']),
        ("exposure = 1000", ["[display]", "'exposure'", "1000"]),
        ("percentile = 50", ["[display]", "'percentile'", "auto"]),
        ('adapt_to = "cie:Q"', ["[display]", "'adapt_to'", "cie:Q", '"scene"']),
        ('tone = "gamma"', ["[display]", "'tone'", "clip, reinhard"]),
        ('adapt = "scene"', ["[display]", "unknown key 'adapt'", "adapt_to"]),
    ],
)
def test_display_table_errors_name_the_key(tmp_path, table, words):
    with pytest.raises(SpectralError) as error:
        sp.load_scene(scene_file(tmp_path, f"[display]\n{table}"))
    for word in words:
        assert word in str(error.value)
    assert "scene.toml" in str(error.value)


def test_one_exposure_in_display_or_camera_not_both(tmp_path):
    path = scene_file(tmp_path, "[display]\nexposure = 1")
    text = path.read_text().replace('kind = "orthographic"', 'kind = "orthographic"\nexposure = 2')
    path.write_text(text)
    done = run_cli("render", path, "--out", "x.exr", cwd=tmp_path)
    assert done.returncode == 2 and "[display]" in done.stderr and "not both" in done.stderr
    assert not (tmp_path / "x.exr").exists()


def test_options_over_a_scene_take_each_key_not_asked_from_it():
    scene = DisplayOptions(None, 90.0, "reinhard", "scene", "cat16")
    assert DisplayOptions().over(scene) == scene
    assert DisplayOptions(exposure_ev=1.0).over(scene) == DisplayOptions(
        1.0, None, "reinhard", "scene", "cat16"
    )  # a given EV replaces the scene's automatic exposure, and nothing else
    assert DisplayOptions(auto_percentile=99.0, tone="clip").over(DisplayOptions(2.0)) == (
        DisplayOptions(None, 99.0, "clip", "none", "bradford")
    )
    assert DisplayOptions().over() == BUILT_IN_DISPLAY


def test_render_preview_follows_the_scene_display_and_the_command_overrides(tmp_path):
    plain = scene_file(tmp_path)
    ok(run_cli("render", plain, "--out", "a.exr", "--png", "a.png", cwd=tmp_path))
    orange = centre(tmp_path, "a.png")
    assert orange[0] - orange[2] > 40  # grey under illuminant A, no adaptation

    adapted = scene_file(tmp_path, '[display]\nadapt_to = "scene"\nexposure = -1')
    done = ok(run_cli("render", adapted, "--out", "b.exr", "--png", "b.png", cwd=tmp_path))
    assert "exposure -1.00 EV" in done.stdout and "adapted cie:A → D65" in done.stdout
    grey = centre(tmp_path, "b.png")
    assert np.ptp(grey) <= 1 and grey[1] < orange[1]  # neutral, and darker by the EV
    rgb = np.asarray(read_exr(tmp_path / "b.exr").rgb, dtype=np.float64)
    a = np.asarray(read_exr(tmp_path / "a.exr").rgb, dtype=np.float64)
    np.testing.assert_array_equal(rgb, a)  # EXRs never follow the display

    done = ok(
        run_cli(
            "render", adapted, "--out", "c.exr", "--png", "c.png", "--adapt-to", "none",
            "--exposure", "0", cwd=tmp_path,
        )
    )  # fmt: skip
    np.testing.assert_array_equal(centre(tmp_path, "c.png"), orange)
    assert "no adaptation" in done.stdout


# --- --adapt-to scene: every kind of light ---------------------------------------------


def test_adapt_to_scene_counts_area_lights(tmp_path):
    """The Cornell box is lit by an emitter only: its white is the emission's."""
    done = ok(
        run_cli(
            "render", "cornell_box", "--resolution", "16x16", "--samples", "1", "--out",
            "c.exr", "--png", "c.png", "--adapt-to", "scene", cwd=tmp_path,
        )
    )  # fmt: skip
    assert "adapted cornell_light → D65" in done.stdout


def test_adapt_to_scene_uses_the_background_when_nothing_else_lights(tmp_path):
    path = scene_file(tmp_path)
    text = path.read_text().replace(
        '[[lights]]\nkind = "directional"\nspectrum = "cie:A"\ndirection = [0, 0, 1]\n', ""
    )
    text = text.replace('grid = "400:700:10"', 'grid = "400:700:10"\nbackground = "cie:A"')
    path.write_text(text)
    scene = sp.load_scene(path)
    assert not scene.lights and scene.background is not None
    from spectral.outputs import scene_white

    white = scene_white(scene, "srgb-linear")
    x, y = white[:2] / white.sum()
    assert (x, y) == pytest.approx((0.4476, 0.4074), abs=2e-3)  # illuminant A (CIE 15)


def test_adapt_to_scene_without_light_fails_before_the_render(tmp_path):
    path = scene_file(tmp_path)
    text = path.read_text().replace(
        '[[lights]]\nkind = "directional"\nspectrum = "cie:A"\ndirection = [0, 0, 1]\n', ""
    )
    path.write_text(text)
    done = run_cli("render", path, "--out", "x.exr", "--adapt-to", "scene", cwd=tmp_path)
    assert done.returncode == 2 and "--adapt-to scene" in done.stderr
    assert "no light to adapt to" in done.stderr and not (tmp_path / "x.exr").exists()


# --- titled previews and their text chunks ---------------------------------------------


def test_one_model_preview_is_titled_and_keeps_its_pixels(tmp_path):
    ok(run_cli("render", scene_file(tmp_path), "--out", "a.exr", "--png", "a.png", cwd=tmp_path))
    with Image.open(tmp_path / "a.png") as png:
        text = dict(png.text)
        width, height = png.size
    assert text["Title"].startswith("spectral model · scene.toml · lights cie:A")
    assert "exposure +0.00 EV" in text["Title"]
    assert text["spectral:scene"] == "scene.toml"  # as the user named it, no folder
    assert text["spectral:lights"] == "directional cie:A"
    assert text["spectral:display"] == "exposure +0.00 EV, tone clip, no adaptation"
    assert text["Software"].startswith("spectral ")
    _, top, w, h = map(int, text["spectral:image"].split())
    assert (w, h) == (32, 24) and top > 0 and height == top + h and width >= w
    rgb = np.asarray(read_exr(tmp_path / "a.exr").rgb, dtype=np.float64)
    np.testing.assert_array_equal(read_preview(tmp_path / "a.png"), to_display_srgb(rgb, SRGB))
    band = np.asarray(Image.open(tmp_path / "a.png").convert("L"))[:top]
    assert band.min() < 128  # the title is drawn (dark text on the white band)


def test_comparison_preview_carries_the_same_text_chunks(tmp_path):
    ok(
        run_cli(
            "render", scene_file(tmp_path), "--model", "both", "--out", "a.exr", "--png",
            "a.png", cwd=tmp_path,
        )
    )  # fmt: skip
    with Image.open(tmp_path / "a.png") as png:
        text = dict(png.text)
    assert text["spectral:models"] == "spectral, rgb"
    assert text["Title"].startswith("scene.toml · lights cie:A")


# --- the ΔE map says why it is black -----------------------------------------------------


def test_map_note_when_the_light_is_the_spaces_white(tmp_path):
    scene = sp.load_scene(scene_file(tmp_path, light="cie:D65"))
    result = sp.render(scene, ("spectral", "rgb"), progress=False)
    de = sp.delta_e(result.images["spectral"], result.images["rgb"], result.space)
    assert de[result.object_id >= 0].max() < 0.5  # diffuse grey under the space's white
    note = agreement_note(result, de)
    assert "the models agree" in note and "srgb-linear's white" in note and "D65" in note


def test_no_map_note_when_the_models_differ(tmp_path):
    path = scene_file(tmp_path, light="cie:F11")
    path.write_text(path.read_text().replace("diffuse = 0.5", 'diffuse = "colorchecker:red"'))
    result = sp.render(sp.load_scene(path), ("spectral", "rgb"), progress=False)
    de = sp.delta_e(result.images["spectral"], result.images["rgb"], result.space)
    assert de[result.object_id >= 0].max() > 0.5
    assert agreement_note(result, de) == ""


def test_under_a_non_white_light_the_note_gives_no_reason(tmp_path):
    """Grey under A: the models agree (a flat reflectance), but not because of the white."""
    result = sp.render(sp.load_scene(scene_file(tmp_path)), ("spectral", "rgb"), progress=False)
    de = sp.delta_e(result.images["spectral"], result.images["rgb"], result.space)
    note = agreement_note(result, de)
    assert note.startswith("the models agree") and "white" not in note


# --- example scenes look as people know them ---------------------------------------------


def test_cornell_box_preview_is_bright_and_adapted_by_default(tmp_path):
    done = ok(
        run_cli(
            "render", "cornell_box", "--resolution", "24x24", "--samples", "4", "--out",
            "c.exr", "--png", "c.png", cwd=tmp_path,
        )
    )  # fmt: skip
    assert "exposure +1.80 EV" in done.stdout and "adapted cornell_light → D65" in done.stdout
    assert "the preview is dark" not in done.stdout
    wall = read_preview(tmp_path / "c.png")[8:16, 8:16].astype(np.float64)  # back wall
    assert np.ptp(wall.mean(axis=(0, 1))) < 25  # white, not khaki


# --- the ΔE headline's scale does not jump with the image's size -------------------------


def test_cornell_box_headline_scale_is_stable_across_resolutions():
    """The 99th percentile of Y over the objects used to land on the light and its edge
    pixels at some sizes (×1.19 at 64², ×3.9 at 80²); without the pixels that see a light
    it stays put."""
    from spectral.outputs import headline_scale

    scene = sp.load_scene(sp.example_scene_path("cornell_box"))
    scales = []
    for size in (48, 64, 80, 128, 256):
        camera = scene.camera.with_resolution(size, size).with_samples(16)
        result = sp.render(scene, ("spectral",), camera=camera, progress=False)
        scales.append(headline_scale(result))
    assert max(scales) / min(scales) < 1.05, scales


def test_light_pixels_grow_the_emitters_by_one_pixel():
    from spectral.analysis.compare import light_pixels, scale_pixels

    ids = np.full((5, 6), 0)
    ids[2, 3] = 7  # one pixel of the emitter, object 7
    seen = light_pixels(ids, [7])
    assert seen.sum() == 9 and seen[1:4, 2:5].all()
    assert not light_pixels(ids, []).any()
    where = scale_pixels(ids, [0, 7], [7])
    assert where.sum() == 30 - 9


def test_chart_objects_are_labelled_by_their_patch():
    scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    labels = [obj.label for obj in scene.objects]
    assert labels[0] == "plane 1 (floor)"  # a background keeps its kind
    assert labels[18] == "patch 18 (cyan)"  # as the chart and colorchecker:18 number it
    assert labels[24] == "patch 24 (black 2 (1.5 D))"
    metals = [obj.label for obj in sp.load_scene(sp.example_scene_path("metals")).objects]
    assert "patch 1 (dark skin)" in metals and "sphere 1 (gold)" in metals


def test_two_objects_of_one_patch_keep_their_kind_labels():
    scene = sp.scene_from_dict(
        {
            "materials": [{"name": "c", "diffuse": "colorchecker:cyan"}],
            "objects": [
                {"kind": "sphere", "center": [0, 0, 0], "radius": 1, "material": "c"},
                {"kind": "sphere", "center": [3, 0, 0], "radius": 1, "material": "c"},
                {"kind": "sphere", "center": [6, 0, 0], "radius": 1, "material": "c",
                 "name": "mine"},
            ],
        }
    )  # fmt: skip
    assert [o.label for o in scene.objects] == ["sphere 1 (c)", "sphere 2 (c)", "mine"]


def test_object_table_never_cuts_a_label():
    from spectral.analysis.compare import object_table

    long = "patch 24 (a very long neutral patch name (1.05 D) indeed)"
    rows = [{"id": 0, "name": long, "count": 10, "mean": 1.0, "p95": 2.0, "max": 3.0,
             "included": True}]  # fmt: skip
    lines = object_table({"": rows})
    assert any(long in line for line in lines)

"""`spectral render` and `spectral demo` end to end: in-process (``run_cli``), and one
render as a user runs it (``python -m spectral`` in a process of its own); the outputs'
names and the render summary."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import run_cli, run_module
from conftest import run_cli as run

import spectral as sp
from spectral.demo import example_scene_path
from spectral.errors import SpectralError
from spectral.io.exr import read_exr


def test_render_both_models_writes_exrs_spectral_exr_and_png(tmp_path):
    scene = example_scene_path("two_lights")
    out = tmp_path / "shot.exr"
    result = run_module(
        "render",
        str(scene),
        "--out",
        str(out),
        "--model",
        "both",
        "--resolution",
        "48x32",
        "--spectral-exr",
        str(tmp_path / "shot.spectrum.exr"),
        "--png",
        str(tmp_path / "shot.png"),
        "--quiet",
    )
    assert result.returncode == 0, result.stderr
    spectral = read_exr(tmp_path / "shot.spectral-model.exr")
    rgb = read_exr(tmp_path / "shot.rgb-model.exr")
    assert spectral.rgb.shape == rgb.rgb.shape == (32, 48, 3)
    assert spectral.attributes["spectralModel"] == "spectral"
    assert rgb.attributes["spectralModel"] == "rgb"
    assert spectral.attributes["spectralGrid"] == "400:700:5"
    assert spectral.attributes["spectralShading"] == "classic"
    assert spectral.attributes["spectralObserver"] == "cie1931"
    assert spectral.chromaticities == pytest.approx(
        (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290), abs=1e-6
    )
    cube = read_exr(tmp_path / "shot.spectrum.exr")
    assert cube.spectra.shape == (32, 48, 61)
    np.testing.assert_allclose(cube.wavelengths_nm, np.arange(400, 701, 5))
    # The spectral EXR's bands project to the spectral model's image.
    from spectral.scene.loader import load_scene

    projection = load_scene(scene).projection()
    np.testing.assert_allclose(
        projection(cube.spectra.astype(np.float64)), spectral.rgb, rtol=1e-4, atol=1e-6
    )
    assert (tmp_path / "shot.png").stat().st_size > 1000
    assert not np.allclose(spectral.rgb, rgb.rgb)  # a blue LED: the models differ


def test_render_half_reference_and_grid(tmp_path):
    out = tmp_path / "ref.exr"
    result = run(
        "render",
        str(example_scene_path("metal_plastic")),
        "--out",
        str(out),
        "--resolution",
        "32x18",
        "--half",
        "--reference",
        "--grid",
        "400:700:10",
        "--quiet",
    )
    assert result.returncode == 0, result.stderr
    image = read_exr(out)
    assert image.rgb.shape == (18, 32, 3)
    assert image.attributes["spectralPath"] == "reference"
    assert image.attributes["spectralGrid"] == "400:700:10"


@pytest.mark.parametrize(
    ("scene_text", "message"),
    [
        ("[camera]\nresolution = [0, 10]\n", "resolution"),
        (
            "[camera]\n[[objects]]\nkind = 'sphere'\nradius = 1\nmaterial = 'x'\n",
            "unknown material 'x'",
        ),
        ("[settings]\nshadow = true\n", "unknown key 'shadow'"),
        ("[[objects]]\nkind = 'sphere'\nradius = 1\nmaterial = 'm'\n", "[camera] table"),
    ],
)
def test_render_errors_exit_2_and_leave_nothing(tmp_path, scene_text, message):
    scene = tmp_path / "bad.toml"
    scene.write_text(
        "[[materials]]\nname = 'm'\n" + scene_text if "materials" not in scene_text else scene_text
    )
    out = tmp_path / "out" / "img.exr"
    out.parent.mkdir()
    result = run("render", str(scene), "--out", str(out))
    assert result.returncode == 2
    assert message in result.stderr
    assert "bad.toml" in result.stderr or "camera" in result.stderr
    assert list(out.parent.iterdir()) == []


def test_render_to_a_missing_folder_fails_before_rendering(tmp_path):
    result = run(
        "render",
        str(example_scene_path("colorchecker")),
        "--out",
        str(tmp_path / "nowhere" / "x.exr"),
    )
    assert result.returncode == 2
    assert "does not exist" in result.stderr


def planned_samples(resolution=None) -> int:
    from spectral.demo import image_demo_plan

    return sum(r.camera_samples for r in image_demo_plan(resolution))


def test_the_demo_plans_its_renders_and_fewer_pixels_never_plan_more_samples():
    from spectral.cli import build_parser
    from spectral.demo import image_demo_plan

    default = image_demo_plan()
    assert [(r.scene, r.width, r.height, r.samples) for r in default] == [
        ("colorchecker", 640, 480, 1),
        ("colorchecker", 640, 480, 1),
        ("cornell_box", 128, 128, 16),  # the model difference
        ("cornell_box", 128, 128, 16),  # its noise floor: the same camera, another seed
    ]
    most = planned_samples()
    assert most == 2 * 640 * 480 + 2 * 128 * 128 * 16
    assert planned_samples((640, 480)) == most
    # 320x240: a quarter of the pixels, a quarter of the samples (a 64-pixel box).
    assert [r.width for r in image_demo_plan((320, 240))] == [320, 320, 64, 64]
    assert planned_samples((320, 240)) == most // 4
    sizes = [(w, h) for w in (1, 8, 64, 160, 320, 479, 480, 639, 640) for h in (1, 6, 240, 480)]
    sizes += [(1000, 300), (300, 1000)]  # other shapes of fewer pixels
    counts = {size: planned_samples(size) for size in sizes}
    assert all(count <= most for count in counts.values()), counts
    by_pixels = sorted(counts, key=lambda size: size[0] * size[1])
    assert all(counts[a] <= counts[b] for a, b in itertools.pairwise(by_pixels)), counts
    # The help says what the option changes, in the plan's numbers.
    demo = next(sub for name, sub in _commands(build_parser()) if name == "demo")
    (option,) = [a for a in demo._actions if "--resolution" in a.option_strings]
    assert "ColorChecker renders (default 640x480)" in option.help
    assert "128x128 at 640x480" in option.help and "16 paths per pixel" in option.help
    assert f"at least {image_demo_plan((1, 1))[-1].width};" in option.help


def _commands(parser):
    import argparse

    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices.items()


def test_demo_at_a_small_resolution(tmp_path):
    import json

    from spectral.demo import image_demo_plan

    result = run("demo", "--out", str(tmp_path / "demo"), "--resolution", "64x48", "--quiet")
    assert result.returncode == 0, result.stderr
    cornell = json.loads((tmp_path / "demo" / "stats.json").read_text())["cornell_box"]
    assert cornell["size"] == image_demo_plan((64, 48))[-1].width == 16  # as planned
    names = sorted(p.name for p in (tmp_path / "demo").iterdir())
    for illuminant in ("cie_D65", "cie_F11"):
        for suffix in (".spectral-model.exr", ".rgb-model.exr", ".spectrum.exr", ".png"):
            assert f"colorchecker_{illuminant}{suffix}" in names
    lines = {
        line.split()[0]: line.split()
        for line in result.stdout.splitlines()
        if line.startswith("cie:")
    }
    # Under D65 (sRGB's white) the models agree; under F11 they do not.
    assert float(lines["cie:D65"][1]) < 1e-3
    assert float(lines["cie:F11"][1]) > 0.5


def test_half_overflow_in_the_spectral_exr_leaves_no_file(tmp_path):
    """Regression: the RGB EXRs were written before the spectral cube was found to exceed
    the half-float range, so a failed `--half` render left a partial set of outputs."""
    scene = tmp_path / "bright.toml"
    scene.write_text(
        "[settings]\nshading = 'physical'\n"
        "[camera]\nposition = [0, 0, 5]\nresolution = [16, 12]\n"
        "[[lights]]\nkind = 'directional'\nspectrum = 'mono:550'\ndirection = [0, 0, 1]\n"
        "irradiance = 2e6\n"
        "[[materials]]\nname = 'm'\ndiffuse = 0.8\nspecular = 0.0\n"
        "[[objects]]\nkind = 'sphere'\nradius = 1\nmaterial = 'm'\n"
    )
    out = tmp_path / "out"
    out.mkdir()
    result = run(
        "render", str(scene), "--out", str(out / "img.exr"), "--model", "both",
        "--spectral-exr", str(out / "cube.exr"), "--png", str(out / "img.png"), "--half",
        "--quiet",
    )  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert "half-float range" in result.stderr and "cube.exr" in result.stderr
    assert "Traceback" not in result.stderr
    assert list(out.iterdir()) == []


def test_render_an_example_scene_by_name(tmp_path):
    ok = run(
        "render",
        "metal_plastic",
        "--out",
        str(tmp_path / "mp.exr"),
        "--resolution",
        "32x18",
        "--quiet",
        cwd=tmp_path,
    )
    assert ok.returncode == 0, ok.stderr
    assert read_exr(tmp_path / "mp.exr").rgb.shape == (18, 32, 3)
    typo = run("render", "metal_plastc", "--out", str(tmp_path / "x.exr"), cwd=tmp_path)
    assert typo.returncode == 2
    assert "did you mean 'metal_plastic'" in typo.stderr
    assert not (tmp_path / "x.exr").exists()


# --- output names, summaries and the demo ----------------------------------------------------


def test_rgb_only_render_summary_names_no_spectral_path(tmp_path):
    out = tmp_path / "x.exr"
    done = run_cli("render", "two_lights", "--out", out, "--model", "rgb", "--resolution", "16x12")
    assert done.returncode == 0, done.stderr
    summary = next(line for line in done.stdout.splitlines() if line.startswith("rendered"))
    assert "(rgb, 400–700 nm" in summary and "path" not in summary
    done = run_cli("render", "two_lights", "--out", out, "--model", "both", "--resolution", "4x3")
    assert "(spectral, rgb, fast path, " in done.stdout


def test_both_models_are_named_model_and_the_wavelength_image_spectrum(tmp_path):
    out = tmp_path / "shot.exr"
    done = run_cli(
        "render", "two_lights", "--out", out, "--model", "both", "--resolution", "8x6",
        "--spectral-exr", tmp_path / "shot.spectrum.exr", "--quiet",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "shot.rgb-model.exr",
        "shot.spectral-model.exr",
        "shot.spectrum.exr",
    ]
    for model in ("spectral", "rgb"):
        image = sp.read_exr(tmp_path / f"shot.{model}-model.exr")
        assert image.attributes["spectralModel"] == model and image.spectra is None
    assert sp.read_exr(tmp_path / "shot.spectrum.exr").spectra.shape == (6, 8, 61)


def test_image_demo_with_no_illuminants_is_a_named_error(tmp_path):
    from spectral.demo import image_demo

    with pytest.raises(SpectralError, match="no illuminants"):
        image_demo(tmp_path / "demo", (8, 6), illuminants=())
    assert not (tmp_path / "demo").exists()


def test_the_demos_name_their_outputs_by_model(tmp_path, capsys):
    from spectral.demo import image_demo, vertex_demo

    image_demo(tmp_path / "img", (8, 6), illuminants=("cie:A",), progress=False)
    images = [p for p in (tmp_path / "img").iterdir() if p.suffix in (".exr", ".png")]
    assert sorted(p.name for p in images) == [
        "colorchecker_cie_A.png",
        "colorchecker_cie_A.rgb-model.exr",
        "colorchecker_cie_A.spectral-model.exr",
        "colorchecker_cie_A.spectrum.exr",
        "cornell_box.png",
        "cornell_box.rgb-model.exr",
        "cornell_box.spectral-model.exr",
        "cornell_box.spectrum.exr",
    ]
    vertex_demo(tmp_path / "vtx", vertices_per_patch=1)
    names = sorted(p.name for p in (tmp_path / "vtx").iterdir())
    assert names[:2] == ["cie_A.rgb-model.ply", "cie_A.spectral-model.ply"] and len(names) == 6
    assert "spectrum.exr" in capsys.readouterr().out


def test_the_demo_names_exactly_the_files_it_wrote(tmp_path, capsys):
    from spectral.demo import image_demo

    out = tmp_path / "demo"
    image_demo(out, (8, 6), illuminants=("cie:F11",), progress=False)
    lines = capsys.readouterr().out.splitlines()
    head = lines.index(f"files written to {out}/:")
    said = [name for line in lines[head + 1 : -1] for name in line.strip().split(", ")]
    assert lines[-1].startswith("(*.spectral-model.exr: ")  # what each kind holds
    assert sorted(said) == sorted(p.name for p in out.iterdir())  # each one, and no other
    assert "cornell_box.spectrum.exr" in said and "stats.json" in said
    cube = sp.read_exr(out / "cornell_box.spectrum.exr")
    box = sp.read_exr(out / "cornell_box.spectral-model.exr")
    assert cube.spectra.shape == (16, 16, 61) and cube.attributes["spectralScene"] == "cornell_box"
    assert box.attributes["spectralScene"] == "cornell_box"  # not the install path
    # The cube's RGB preview is the spectral model's image.
    np.testing.assert_array_equal(cube.rgb, box.rgb)


def test_demo_help_says_the_default_rule():
    done = run_cli("demo", "--help")
    text = " ".join(done.stdout.split())
    assert "default all objects" not in text
    assert "default every object but infinite planes" in text

"""`spectral render` and `spectral demo` end to end: in-process (``run_cli``), and one
render as a user runs it (``python -m spectral`` in a process of its own); the outputs'
names and the render summary."""

from __future__ import annotations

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


def test_demo_at_a_small_resolution(tmp_path):
    result = run("demo", "--out", str(tmp_path / "demo"), "--resolution", "64x48", "--quiet")
    assert result.returncode == 0, result.stderr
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
    ]
    vertex_demo(tmp_path / "vtx", vertices_per_patch=1)
    names = sorted(p.name for p in (tmp_path / "vtx").iterdir())
    assert names[:2] == ["cie_A.rgb-model.ply", "cie_A.spectral-model.ply"] and len(names) == 6
    assert "spectrum.exr" in capsys.readouterr().out


def test_demo_help_says_the_default_rule():
    done = run_cli("demo", "--help")
    text = " ".join(done.stdout.split())
    assert "default all objects" not in text
    assert "default every object but infinite planes" in text

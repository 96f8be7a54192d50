"""Names, defaults and code health (issue 7 §3 and §7): output names, scene names in the
API and in EXR headers, the shade command's defaults, help texts, spectrum arithmetic,
physical materials, the shadow-ray offset and the camera's geometry."""

from __future__ import annotations

import argparse
import re

import numpy as np
import pytest
from conftest import run_cli, write_text

import spectral as sp
from spectral.cli import build_parser
from spectral.errors import SpectralError
from spectral.rgbmodel import prepare

PHYSICAL_SCENE = """
[settings]
shading = "physical"

[[lights]]
kind = "directional"
spectrum = "cie:D65"
direction = [0, 0, 1]
irradiance = 1.0

[[materials]]
name = "grey"
diffuse = 0.5
specular = 0.1
"""


@pytest.fixture
def one_vertex(tmp_path):
    return write_text(tmp_path / "v.txt", "0 0 0 0 0 1\n")


# --- §7: shade --material SPECTRUM in the physical flavour -------------------------------


def test_shade_spectrum_material_is_held_to_the_physical_energy_check(tmp_path, one_vertex):
    scene = write_text(tmp_path / "p.toml", PHYSICAL_SCENE)
    # kd 0.95 + the plastic's ks 0.2 = 1.15 > 1: the TOML loader rejects it, so must shade.
    done = run_cli(
        "shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", scene,
        "--material", "constant:0.95",
    )  # fmt: skip
    assert done.returncode == 2, done.stdout
    assert "energy conservation" in done.stderr and "1.15" in done.stderr
    assert not (tmp_path / "o.txt").exists()
    # kd 0.8 + ks 0.2 = 1 is allowed.
    done = run_cli(
        "shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", scene,
        "--material", "constant:0.8",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert np.loadtxt(tmp_path / "o.txt").shape == (6,)


# --- §3 small ones ------------------------------------------------------------------------


def test_shade_says_one_vertex(tmp_path, one_vertex):
    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt")
    assert done.returncode == 0, done.stderr
    assert "wrote 1 vertex (" in done.stdout and "vertices" not in done.stdout


def test_rgb_only_render_summary_names_no_spectral_path(tmp_path):
    out = tmp_path / "x.exr"
    done = run_cli("render", "two_lights", "--out", out, "--model", "rgb", "--resolution", "16x12")
    assert done.returncode == 0, done.stderr
    summary = next(line for line in done.stdout.splitlines() if line.startswith("rendered"))
    assert "(rgb, 400–700 nm" in summary and "path" not in summary
    done = run_cli("render", "two_lights", "--out", out, "--model", "both", "--resolution", "4x3")
    assert "(spectral, rgb, fast path, " in done.stdout


def _subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                for inner_name, inner in _subparsers(sub):
                    yield f"{name} {inner_name}", inner


def test_every_option_has_help_and_no_help_names_an_issue():
    for name, sub in _subparsers(build_parser()):
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                continue
            assert action.help, f"spectral {name} {'/'.join(action.option_strings) or action.dest}"
        text = sub.format_help()
        assert not re.search(r"\bissues?\b|#\d", text, re.IGNORECASE), f"spectral {name}"


def test_no_script_or_module_names_an_internal_issue_number():
    """The experiment and benchmark scripts take their --help text from their docstrings;
    neither those nor the package's texts point at the project's issue tracker."""
    from conftest import REPO

    sources = [*(REPO / "scripts").glob("*.py"), *(REPO / "spectral").rglob("*.py")]
    assert len(sources) > 20
    for path in sources:
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"\bissues? \d", text, re.IGNORECASE), path.name


def test_spectra_list_shows_the_documented_cie_names():
    done = run_cli("spectra", "list")
    names = done.stdout.split()
    assert "cie:F11" in names and "cie:F2" in names
    assert "cie:FL11" not in names
    assert sp.resolve("cie:F11").values.tolist() == sp.resolve("cie:FL11").values.tolist()


# --- §7: the demo -------------------------------------------------------------------------


def test_image_demo_with_no_illuminants_is_a_named_error(tmp_path):
    from spectral.demo import image_demo

    with pytest.raises(SpectralError, match="no illuminants"):
        image_demo(tmp_path / "demo", (8, 6), illuminants=())
    assert not (tmp_path / "demo").exists()


# --- §3: output names a user cannot mix up -----------------------------------------------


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


def test_other_naming_maps_current_and_earlier_names_both_ways():
    from pathlib import Path

    from spectral.io.naming import other_naming

    pairs = [
        ("a/x.spectral-model.exr", "a/x.spectral.exr"),
        ("x.rgb-model.exr", "x.rgb.exr"),
        ("x.spectrum.exr", "x.spectra.exr"),
    ]
    for current, earlier in pairs:
        assert other_naming(Path(current)) == Path(earlier)
        assert other_naming(Path(earlier)) == Path(current)
    assert other_naming(Path("x.exr")) is None
    assert other_naming(Path(".spectral.exr")) is None


def test_compare_reads_the_names_earlier_versions_wrote(tmp_path):
    from spectral.analysis.compare import compare_renders

    out = tmp_path / "shot.exr"
    run_cli("render", "two_lights", "--out", out, "--model", "both", "--resolution", "8x6")
    now = compare_renders(tmp_path / "shot.spectral-model.exr", tmp_path / "shot.rgb-model.exr")
    # As an earlier version left them:
    for model in ("spectral", "rgb"):
        (tmp_path / f"shot.{model}-model.exr").rename(tmp_path / f"shot.{model}.exr")
    for a, b in (("spectral.exr", "rgb.exr"), ("spectral-model.exr", "rgb-model.exr")):
        report = compare_renders(tmp_path / f"shot.{a}", tmp_path / f"shot.{b}")
        assert report["a"].endswith("shot.spectral.exr") and report["b"].endswith("shot.rgb.exr")
        assert report["stats"] == now["stats"] and now["stats"]["max"] > 1


# --- §3: the API takes example names; docs/api.md's example runs anywhere ---------------


def test_load_scene_takes_an_example_name_from_any_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = sp.load_scene("two_lights")
    assert scene.source == "two_lights" and scene.camera is not None and scene.objects
    assert len(scene.lights) == len(sp.load_scene(sp.example_scene_path("two_lights")).lights)
    with pytest.raises(SpectralError, match=r"no such file \(did you mean 'two_lights'\?\)"):
        sp.load_scene("two_light")


def test_the_api_docs_python_example_runs_from_another_folder(tmp_path, monkeypatch, capsys):
    from conftest import REPO

    text = (REPO / "docs" / "api.md").read_text(encoding="utf-8")
    block = text.split("## Example", 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(block, "docs/api.md", "exec"), namespace)
    assert namespace["de"].shape == (48, 64)
    # The example's comments quote what it prints: the light budget, then the prism's events.
    budget_line = capsys.readouterr().out.splitlines()[0]
    photons, lumens = (float(v) for v in budget_line.split())
    assert photons == pytest.approx(2.79e18, rel=2e-3) and lumens == pytest.approx(683, rel=1e-3)
    assert [e.event for e in namespace["path"].events] == ["refract", "refract", "miss"]


# --- §3: EXR headers name the scene as given, the lights apart, and true units ------------


def test_headers_hold_the_scene_as_named_and_the_lights_apart(tmp_path):
    from spectral.demo import image_demo

    image_demo(tmp_path, (8, 6), illuminants=("cie:F11",), progress=False)
    for suffix in ("spectral-model", "rgb-model", "spectrum"):
        attributes = sp.read_exr(tmp_path / f"colorchecker_cie_F11.{suffix}.exr").attributes
        assert attributes["spectralScene"] == "colorchecker"
        assert attributes["spectralLights"] == "directional cie:F11, ambient cie:F11"
        assert attributes["spectralUnits"].startswith("unitless")
        # Classic renders are unitless: no radiometric unit is claimed.
        assert "emissiveUnits" not in attributes
    scene_toml = write_text(tmp_path / "mine.toml", "[camera]\n" + ONE_SPHERE)
    done = run_cli("render", scene_toml, "--out", tmp_path / "mine.exr", "--resolution", "4x3")
    assert done.returncode == 0, done.stderr
    assert sp.read_exr(tmp_path / "mine.exr").attributes["spectralScene"] == str(scene_toml)


ONE_SPHERE = """position = [0, 0, 5]
[[lights]]
kind = "directional"
spectrum = "cie:A"
direction = [0, 0, 1]
[[materials]]
name = "grey"
diffuse = 0.5
[[objects]]
kind = "sphere"
center = [0, 0, 0]
radius = 1
material = "grey"
"""


def test_a_physical_spectral_exr_claims_radiance_units(tmp_path):
    scene_toml = write_text(
        tmp_path / "p.toml", '[settings]\nshading = "physical"\n[camera]\n' + ONE_SPHERE
    )
    done = run_cli(
        "render", scene_toml, "--out", tmp_path / "p.exr", "--resolution", "4x3",
        "--spectral-exr", tmp_path / "p.spectrum.exr", "--quiet",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    cube = sp.read_exr(tmp_path / "p.spectrum.exr").attributes
    assert cube["emissiveUnits"] == "W.m^-2.sr^-1"
    assert cube["spectralUnits"].startswith("W.m^-2.sr^-1.nm^-1")
    assert cube["spectralLights"] == "directional cie:A"


# --- §3: shade says which scene and material it used -------------------------------------


def test_shade_without_a_scene_describes_the_built_in_one(tmp_path, one_vertex):
    from spectral.scene.loader import default_scene

    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt", "--grid", "400:700:10")
    assert done.returncode == 0, done.stderr
    first = done.stdout.splitlines()[0]
    assert first.startswith("built-in scene (no --scene): one directional cie:D65 light")
    assert "'colorchecker' (diffuse colorchecker:red, specular 0.2, exponent 20)" in first
    assert "400–700 nm step 10 nm" in first
    # What it says is what the built-in scene holds.
    scene = default_scene()
    assert scene.lights[0].spectrum.name == "cie:D65" and scene.materials[0].name in first
    np.testing.assert_allclose(scene.lights[0].direction * np.sqrt(6), [1, 1, 2])


def test_shade_names_the_material_it_takes_from_several(tmp_path, one_vertex):
    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", "two_lights")
    assert done.returncode == 0, done.stderr
    names = [m.name for m in sp.load_scene("two_lights").materials]
    assert len(names) > 1
    assert done.stdout.startswith(f"material {names[0]!r}: the first of {len(names)} in two_lights")
    assert "built-in" not in done.stdout
    # One material, or one chosen: nothing to say.
    done = run_cli(
        "shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", "two_lights",
        "--material", names[1],
    )  # fmt: skip
    assert done.stdout.startswith("wrote 1 vertex")


# --- §7: spectrum arithmetic keeps track of the quantity ---------------------------------


def test_spectrum_arithmetic_defines_or_refuses_mixed_quantities():
    grid = sp.WavelengthGrid(400, 700, 100)
    Q = sp.Quantity

    def spectrum(quantity, value=1.0):
        return sp.Spectrum(grid, np.full(4, value), quantity, quantity.value)

    energy, relative = spectrum(Q.ENERGY, 2.0), spectrum(Q.RELATIVE)
    photon, reflectance = spectrum(Q.PHOTON), spectrum(Q.REFLECTANCE, 0.5)
    # Was "energy": a sum of two quantities has no unit.
    for a, b in ((energy, relative), (relative, energy), (energy, photon), (reflectance, energy)):
        with pytest.raises(SpectralError, match=r"'\+' needs spectra of one quantity"):
            a + b
        with pytest.raises(SpectralError, match="'-' needs spectra of one quantity"):
            a - b
    for a, b in ((energy, relative), (photon, energy), (relative, relative)):
        with pytest.raises(SpectralError, match="two emission spectra"):
            a * b
        with pytest.raises(SpectralError, match="two emission spectra"):
            a / b
    # Defined: one quantity adds; a reflectance scales an emission in either order.
    assert (energy + energy).quantity is Q.ENERGY and (energy - energy).values[0] == 0
    for emission in (energy, relative, photon):
        assert (emission * reflectance).quantity is emission.quantity
        assert (reflectance * emission).quantity is emission.quantity
        assert (emission / reflectance).quantity is emission.quantity
    np.testing.assert_allclose((energy / reflectance).values, 4.0)
    assert (reflectance * reflectance).quantity is Q.REFLECTANCE
    assert (3 * energy).quantity is Q.ENERGY and (energy + 1).values[0] == 3.0


# --- §7: the shadow-ray offset and the camera's geometry ---------------------------------


def _lit_mesh_scene(tmp_path, shadows: bool):
    trimesh = pytest.importorskip("trimesh")
    ball = tmp_path / "ball.obj"
    if not ball.exists():
        # A convex mesh of flat triangles: no point of it can shadow another lit point.
        trimesh.creation.icosphere(subdivisions=3, radius=1.0).export(ball, include_normals=False)
    return sp.scene_from_dict(
        {
            "settings": {"shadows": shadows},
            "camera": {
                "kind": "orthographic",
                "position": [0.3, 0.4, 5],
                "look_at": [0, 0, 0],
                "width": 2.4,
                "resolution": [96, 96],
            },
            "lights": [
                {"kind": "directional", "spectrum": "cie:D65", "direction": [0.4, 0.6, 1]},
                {"kind": "point", "spectrum": "cie:D65", "position": [-1.5, 1.0, 3.0]},
            ],
            "materials": [{"name": "w", "diffuse": [0.8, 0.8, 0.8], "specular": 0.0}],
            # Flat facets: a smooth normal near the terminator may face a light its own
            # face does not, and then the face shadows it (rightly).
            "objects": [{"kind": "mesh", "file": "ball.obj", "material": "w", "flat": True}],
        },
        "<mesh acne>",
        base_dir=tmp_path,
    )


def test_a_lit_convex_mesh_never_shadows_itself(tmp_path):
    """Shadow rays start off the surface by the scene's offset: on a convex mesh every pixel
    facing a light is lit by it, so shadows on and off give the same image, pixel for pixel
    (without the offset about one mesh pixel in seven self-shadowed)."""
    plain = sp.render(_lit_mesh_scene(tmp_path, False), ("rgb",), progress=False)
    shadowed = sp.render(_lit_mesh_scene(tmp_path, True), ("rgb",), progress=False)
    mesh = plain.object_id == 0
    assert mesh.sum() > 5000
    assert np.array_equal(shadowed.object_id, plain.object_id)
    darker = np.any(shadowed.images["rgb"] != plain.images["rgb"], axis=-1)
    assert int(darker[mesh].sum()) == 0


@pytest.mark.parametrize("resolution", [(64, 48), (48, 64), (33, 17)])
def test_perspective_rays_make_the_field_of_view_with_square_pixels(resolution):
    w, h = resolution
    fov = 50.0
    camera = sp.Camera("perspective", np.array([1.0, 2.0, 7.0]), np.array([1.0, 2.0, 0.0]),
                       fov_deg=fov, resolution=resolution)  # fmt: skip
    origins, d = camera.rays(0, h)
    np.testing.assert_allclose(origins, np.broadcast_to([1.0, 2.0, 7.0], origins.shape))
    # On the image plane one unit in front of the camera (forward is -z, right +x, up +y):
    plane = d[:, :2] / -d[:, 2:3]
    x, y = plane[:, 0].reshape(h, w), plane[:, 1].reshape(h, w)
    half = np.tan(np.radians(fov) / 2)
    pitch = 2 * half / h  # the vertical pixel size
    # Pixel centres: the top row sits half a pixel below the top edge, which makes fov/2.
    np.testing.assert_allclose(y[0], half - pitch / 2)
    np.testing.assert_allclose(y[-1], -(half - pitch / 2))
    np.testing.assert_allclose(np.arctan(y[0, 0] + pitch / 2), np.radians(fov) / 2)
    # Horizontally the same pixel size (square pixels): the width spans aspect × the height.
    np.testing.assert_allclose(np.diff(x, axis=1), pitch)
    np.testing.assert_allclose(-np.diff(y, axis=0), pitch)
    np.testing.assert_allclose(x[:, -1] + pitch / 2, half * w / h)
    np.testing.assert_allclose(x[:, 0] - pitch / 2, -half * w / h)


@pytest.mark.parametrize("resolution", [(64, 48), (20, 40)])
def test_orthographic_rays_span_the_width_with_square_pixels(resolution):
    w, h = resolution
    camera = sp.Camera("orthographic", np.array([0.0, 0.0, 5.0]), np.zeros(3), width=3.0,
                       resolution=resolution)  # fmt: skip
    origins, d = camera.rays(0, h)
    np.testing.assert_allclose(d, np.broadcast_to([0.0, 0.0, -1.0], d.shape))
    x, y = origins[:, 0].reshape(h, w), origins[:, 1].reshape(h, w)
    pitch = 3.0 / w
    np.testing.assert_allclose(np.diff(x, axis=1), pitch)
    np.testing.assert_allclose(-np.diff(y, axis=0), pitch)
    np.testing.assert_allclose([x[0, 0] - pitch / 2, x[0, -1] + pitch / 2], [-1.5, 1.5])
    np.testing.assert_allclose(y[0, 0] + pitch / 2, 1.5 * h / w)  # the top row is +up
    # Tiles of rows give the same rays as the whole image.
    tile_o, _ = camera.rays(3, 7)
    np.testing.assert_allclose(tile_o, origins[3 * w : 7 * w])


# --- §7: the physical flavour's ambient term ---------------------------------------------


def _ambient_only(material: dict, grid="400:700:10"):
    scene = sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "grid": grid},
            "lights": [{"kind": "ambient", "spectrum": "constant:1", "radiance": 30.0}],
            "materials": [{"name": "m", "exponent": 30, **material}],
        }
    )
    point = sp.SurfacePoints(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.zeros(1, int))
    radiance = 30.0 / (31 * 10)  # W·sr⁻¹·m⁻²·nm⁻¹: the flat shape carries 30 W·sr⁻¹·m⁻²
    return scene, sp.shade_spectra(point, scene)[0] / radiance


def test_physical_ambient_is_the_albedo_so_a_metal_keeps_its_reflectance():
    # Uniform radiance L on a surface whose normalised lobe integrates to ks: kd + ks of L.
    scene, ratio = _ambient_only({"diffuse": 0.6, "specular": 0.3})
    np.testing.assert_allclose(ratio, 0.9, rtol=1e-12)  # was 0.6: the lobe's share left out
    # A white furnace: kd + ks = 1 reflects the ambient radiance exactly.
    np.testing.assert_allclose(_ambient_only({"diffuse": 0.7, "specular": 0.3})[1], 1.0)
    # A metal has no body (diffuse) term, but reflects uniform light by its reflectance.
    scene, ratio = _ambient_only({"diffuse": "gold", "specular": "metal"})
    gold = sp.resolve("gold", scene.grid, "reflectance").values
    np.testing.assert_allclose(ratio, gold, rtol=1e-12)
    assert not scene.materials[0].diffuse.values.any()
    # An explicit ambient is kept; RGB inputs give the RGB model the same albedo.
    np.testing.assert_allclose(_ambient_only({"diffuse": 0.6, "ambient": 0.1})[1], 0.1)
    scene, _ = _ambient_only({"diffuse": [0.5, 0.3, 0.1], "specular": 0.2})
    ambient_rgb = prepare(scene).materials[0].ambient_rgb  # made at set-up
    np.testing.assert_allclose(ambient_rgb, [0.7, 0.5, 0.3], rtol=1e-12)


def test_area_emitters_are_named_as_the_scene_lights(tmp_path):
    """The Cornell box has no [[lights]], only an emitting material: headers and figure
    titles name it (they said "lights none")."""
    done = run_cli(
        *("render", "cornell_box", "--out", tmp_path / "box.exr", "--png", tmp_path / "box.png"),
        *("--resolution", "8x8", "--samples", "1", "--quiet"),
    )
    assert done.returncode == 0, done.stderr
    attributes = sp.read_exr(tmp_path / "box.exr").attributes
    assert attributes["spectralLights"] == "area cornell_light"

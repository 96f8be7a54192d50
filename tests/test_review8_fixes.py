"""Fixes from the independent review of issue 8."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import run_cli

import spectral as sp
from spectral.scene.loader import scene_from_dict

PLAIN_WHITTED = """
[settings]
integrator = "whitted"
grid = "400:700:20"
background = "constant:0.5"
[camera]
position = [0, 1, 6]
look_at = [0, 0.8, 0]
resolution = [32, 24]
[[lights]]
kind = "directional"
direction = [1, 2, 1]
[[materials]]
name = "matte"
diffuse = "colorchecker:red"
[[objects]]
kind = "sphere"
center = [0, 1, 0]
radius = 1
material = "matte"
"""


def test_whitted_without_specular_materials_renders_through_the_direct_integrator(
    tmp_path, monkeypatch
):
    from spectral.renderer import whitted

    def refuse(*args, **kwargs):
        raise AssertionError("the whitted integrator ran on a scene without specular rays")

    monkeypatch.setattr(whitted, "transport", refuse)
    (tmp_path / "s.toml").write_text(PLAIN_WHITTED)
    done = run_cli("render", "s.toml", "--out", "x.exr", "--model", "both", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "whitted integrator (no specular materials: direct)" in done.stdout
    assert (tmp_path / "x.spectral-model.exr").exists()


@pytest.mark.parametrize("integrator", ["whitted", "path"])
def test_render_reference_is_refused_on_whitted_and_path_scenes(tmp_path, integrator):
    (tmp_path / "s.toml").write_text(
        PLAIN_WHITTED.replace(
            'integrator = "whitted"', f'integrator = "{integrator}"\nshading = "physical"'
        )
    )
    done = run_cli("render", "s.toml", "--out", "x.exr", "--reference", cwd=tmp_path)
    assert done.returncode == 2
    assert "--reference applies to the direct integrator" in done.stderr
    assert "Traceback" not in done.stderr
    assert not list(tmp_path.glob("x*.exr"))


def glass_scene(scale: float, integrator: str = "whitted"):
    """A glass sphere before a red one, lit from above, seen from 5 radii; every length
    times ``scale`` (directional light and constant background: nothing else has a size)."""
    return scene_from_dict(
        {
            "settings": {
                "integrator": integrator,
                "grid": "400:700:20",
                "background": "constant:0.5",
                "shading": "physical",
            },
            "camera": {
                "position": [0, 0, 5 * scale],
                "look_at": [0, 0, 0],
                "fov": 40,
                "resolution": [48, 48],
            },
            "lights": [{"kind": "directional", "direction": [1, 2, 1]}],
            "materials": [
                {"name": "glass", "kind": "dielectric", "ior": "N-BK7"},
                {"name": "red", "diffuse": "colorchecker:red"},
            ],
            "objects": [
                {"kind": "sphere", "center": [0, 0, 0], "radius": scale, "material": "glass"},
                {
                    "kind": "sphere",
                    "center": [0.8 * scale, 0.3 * scale, -3 * scale],
                    "radius": 1.5 * scale,
                    "material": "red",
                },
            ],
        }
    )


@pytest.mark.parametrize("integrator", ["direct", "whitted"])
def test_a_scene_and_its_scaled_copy_render_the_same(integrator):
    # The self-intersection offset is relative to the scene's size: no absolute floor.
    big = sp.render(glass_scene(1.0, integrator), ("spectral", "rgb"))
    small = sp.render(glass_scene(1e-3, integrator), ("spectral", "rgb"))
    np.testing.assert_array_equal(small.object_id, big.object_id)
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(small.images[model], big.images[model], rtol=1e-5, atol=1e-6)


def test_trace_ray_from_inside_glass_is_a_located_error():
    scene = sp.load_scene("prism")
    with pytest.raises(sp.SpectralError, match=r"from inside .* origin is inside it"):
        sp.trace_ray(scene, (0, 0.5, 0), (1, 0, 0), 550.0)
    # From the camera, outside the prism, the ray meets its entry face first.
    found = sp.trace_ray(
        scene, scene.camera.position, scene.camera.look_at - scene.camera.position, 550.0
    )
    assert found.events[0].event in ("refract", "total internal reflection", "reflect")


@pytest.mark.parametrize("integrator", ["whitted", "path"])
def test_render_with_the_camera_inside_glass_is_refused(integrator):
    scene = glass_scene(1.0, integrator)
    # At z = 0.5, inside the glass sphere of radius 1 (the camera looks at its centre).
    inside = replace(scene.camera, position=np.array([0.0, 0.0, 0.5])).with_resolution(16, 16)
    with pytest.raises(sp.SpectralError, match="camera is inside glass object 'sphere"):
        sp.render(scene, ("spectral", "rgb"), camera=inside)
    sp.render(scene, ("spectral", "rgb"), camera=scene.camera.with_resolution(16, 16))


def humped_glass(tmp_path, tolerance: float):
    """A glass sphere of a CSV glass whose n peaks at 550 nm (1.5 at both ends of the grid,
    1.7 in the middle), split_tolerance ``tolerance`` degrees."""
    (tmp_path / "hump.csv").write_text("wavelength_nm,n\n400,1.5\n550,1.7\n700,1.5\n")
    data = {
        "settings": {
            "integrator": "whitted",
            "grid": "400:700:20",
            "background": "constant:0.5",
            "split_tolerance": tolerance,
        },
        "camera": {"position": [0, 0, 5], "look_at": [0, 0, 0], "fov": 30,
                   "resolution": [24, 24]},
        "lights": [{"kind": "directional", "direction": [1, 2, 1]}],
        "materials": [
            {"name": "glass", "kind": "dielectric", "ior": "hump.csv"},
            {"name": "red", "diffuse": "colorchecker:red"},
        ],
        "objects": [
            {"kind": "sphere", "center": [0, 0, 0], "radius": 1, "material": "glass"},
            {"kind": "sphere", "center": [0.8, 0.3, -3], "radius": 1.5, "material": "red"},
        ],
    }  # fmt: skip
    return scene_from_dict(data, "<test>", tmp_path)


def test_a_glass_whose_index_is_not_monotonic_is_split_band_by_band(tmp_path):
    # Bands 400 and 700 nm share n = 1.5, so their directions agree: the extremes no longer
    # bound the 550 nm band's (n = 1.7). Every band is compared, as with tolerance 0.
    grouped = sp.render(humped_glass(tmp_path, 0.05), ("spectral",), keep_spectra=True)
    exact = sp.render(humped_glass(tmp_path, 0.0), ("spectral",), keep_spectra=True)
    assert np.abs(exact.spectra - 0.5).max() > 0.05  # the glass shows its background
    np.testing.assert_allclose(grouped.spectra, exact.spectra, atol=0.02)


@pytest.mark.parametrize("value", [0.5, "0.99", "sellmeier:-0.5,0,0,0.01,0,0"])
def test_an_index_below_1_is_refused_alike_as_a_constant_and_as_sellmeier(value):
    from spectral.optics import parse_ior

    with pytest.raises(sp.SpectralError, match="expected n ≥ 1"):
        parse_ior(value, "s.toml: ior", wavelengths_nm=[400.0, 700.0])
    assert parse_ior(1.0, "ior").n(550.0) == 1.0  # n = 1 (no refraction) is allowed


def test_an_index_table_short_of_the_d_line_suggests_ior_rgb(tmp_path):
    # The spectral grid 600-700 nm is covered; the RGB model's index at 587.56 nm is not.
    (tmp_path / "red_glass.csv").write_text("wavelength_nm,n\n600,1.52\n700,1.51\n")
    text = PLAIN_WHITTED.replace('grid = "400:700:20"', 'grid = "600:700:20"')
    text += '[[materials]]\nname = "glass"\nkind = "dielectric"\nior = "red_glass.csv"\n'
    text += '[[objects]]\nkind = "sphere"\ncenter = [0, 1, 2]\nradius = 0.3\nmaterial = "glass"\n'
    (tmp_path / "s.toml").write_text(text)
    done = run_cli("render", "s.toml", "--out", "x.exr", "--model", "rgb", cwd=tmp_path)
    assert done.returncode == 2
    assert "d line (587.562 nm)" in done.stderr and "ior_rgb" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "x.exr").exists()
    (tmp_path / "s.toml").write_text(
        text.replace('ior = "red_glass.csv"', 'ior = "red_glass.csv"\nior_rgb = 1.52')
    )
    done = run_cli("render", "s.toml", "--out", "x.exr", "--model", "rgb", cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_a_glass_mesh_wound_inward_is_not_taken_for_a_camera_inside_it(tmp_path):
    # Media are tracked by entering and leaving: a closed mesh whose faces wind inward is
    # still glass seen from outside.
    shipped = sp.example_scene_path("prism")
    faces = []
    for line in (shipped.parent / "prism_60.obj").read_text().splitlines():
        if line.startswith("f "):
            line = "f " + " ".join(reversed(line.split()[1:]))
        faces.append(line)
    (tmp_path / "inward.obj").write_text("\n".join(faces) + "\n")
    text = shipped.read_text().replace('file = "prism_60.obj"', 'file = "inward.obj"')
    assert "inward.obj" in text
    (tmp_path / "p.toml").write_text(text)
    inward, outward = sp.load_scene(tmp_path / "p.toml"), sp.load_scene(shipped)
    camera = outward.camera.with_resolution(32, 24)
    found = sp.render(inward, ("spectral",), camera=camera).images["spectral"]
    expected = sp.render(outward, ("spectral",), camera=camera).images["spectral"]
    np.testing.assert_allclose(found, expected, rtol=1e-6, atol=1e-7)

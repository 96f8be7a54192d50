"""Materials: mirror, conductor and dielectric kinds, Phong's mirror term, the
checker texture, and the located errors of bad optical input."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli, whitted_scene_text

import spectral as sp
from spectral.optics import D_LINE_NM, normal_reflectance, parse_ior
from spectral.scene.loader import scene_from_dict

PRISM = sp.example_scene_path("colorchecker").parent / "prism_60.obj"


def scene_with(*materials, objects=None, settings=None):
    data = {"materials": list(materials)}
    if objects is not None:
        data["objects"] = objects
    if settings is not None:
        data["settings"] = settings
    return scene_from_dict(data, "s.toml")


def test_kinds_are_parsed_with_their_optics():
    scene = scene_with(
        {"name": "glass", "kind": "dielectric", "ior": "N-BK7", "transmittance": 0.9},
        {"name": "gold", "kind": "conductor", "ior": "Au"},
        {"name": "silvered", "kind": "mirror", "mirror": 0.95},
        {"name": "lacquer", "diffuse": "colorchecker:red", "mirror": 0.1},
        {"name": "plain"},
    )
    glass, gold, silvered, lacquer, plain = scene.materials
    assert [m.kind for m in scene.materials] == [
        "dielectric",
        "conductor",
        "mirror",
        "phong",
        "phong",
    ]
    assert glass.ior.n(D_LINE_NM) == pytest.approx(1.5168, abs=1e-4)
    np.testing.assert_allclose(glass.transmittance.values, 0.9)
    assert gold.ior.is_conductor and gold.ior.k(600.0) > 2
    np.testing.assert_allclose(silvered.mirror.values, 0.95)
    np.testing.assert_allclose(lacquer.mirror.values, 0.1)
    assert plain.mirror is None and plain.kind == "phong"
    # Specular kinds have no local Phong term; Phong with a mirror term has both.
    assert not glass.local and glass.specular_ray
    assert lacquer.local and lacquer.specular_ray
    assert plain.local and not plain.specular_ray
    np.testing.assert_array_equal(glass.diffuse.values, 0.0)


def test_checker_makes_a_twin_material_after_the_scenes_own():
    scene = scene_with(
        {"name": "floor", "diffuse": {"checker": ["constant:0.9", "constant:0.1"], "scale": 0.5}},
        {"name": "ball"},
        objects=[
            {"kind": "plane", "material": "floor"},
            {"kind": "sphere", "radius": 1, "material": "ball"},
        ],
    )
    floor, _, twin = scene.materials
    assert floor.checker.twin == 2 and floor.checker.scale == 0.5
    np.testing.assert_allclose(floor.diffuse.values, 0.9)
    np.testing.assert_allclose(twin.diffuse.values, 0.1)
    assert scene.objects[1].material == 1  # indices of the scene's own materials stay put


def test_checker_cells_alternate_in_a_direct_render():
    scene = scene_from_dict(
        {
            "camera": {
                "kind": "orthographic",
                "position": [0, 5, 0],
                "look_at": [0, 0, 0],
                "up": [0, 0, -1],
                "width": 4,
                "resolution": [8, 8],
            },
            "lights": [{"kind": "ambient", "intensity": 1.0}],
            "materials": [
                {"name": "floor", "diffuse": {"checker": ["constant:1", "constant:0"]}},
            ],
            "objects": [{"kind": "plane", "material": "floor"}],
        }
    )
    image = sp.render(scene, ("rgb",)).images["rgb"][..., 1]
    # 4 world units over 8 pixels: cells of 1 unit are 2x2 pixel blocks, alternating.
    blocks = image[::2, ::2] > 0.5
    assert blocks.sum() == 8
    assert np.all(blocks[:, 1:] != blocks[:, :-1]) and np.all(blocks[1:] != blocks[:-1])
    np.testing.assert_allclose(image[image > 0.5], 1.0, rtol=2e-3)  # P(D65)/Y
    np.testing.assert_allclose(image[image <= 0.5], 0.0, atol=1e-12)


def test_conductor_rgb_channels_sample_n_k_where_each_cmf_peaks():
    from spectral.rgbmodel.specular import channel_wavelengths, rgb_index

    scene = scene_with({"name": "gold", "kind": "conductor", "ior": "Au"})
    projection = scene.projection()
    wl = channel_wavelengths(projection)
    assert wl[0] > wl[1] > wl[2] and 590 <= wl[0] <= 620 and 430 <= wl[2] <= 460
    n, k = rgb_index(scene.materials[0], projection)
    n_ref, _ = parse_ior("Au").nk(wl)
    np.testing.assert_allclose(n, n_ref)
    # Gold reflects red far more than blue.
    r = normal_reflectance(n, k)
    assert r[0] > 0.85 and r[2] < 0.45


def test_dielectric_rgb_index_is_the_d_line_or_ior_rgb():
    from spectral.rgbmodel.specular import rgb_index

    scene = scene_with(
        {"name": "a", "kind": "dielectric", "ior": "SF11"},
        {"name": "b", "kind": "dielectric", "ior": "SF11", "ior_rgb": 1.7},
    )
    projection = scene.projection()
    n_a, _ = rgb_index(scene.materials[0], projection)
    n_b, _ = rgb_index(scene.materials[1], projection)
    np.testing.assert_allclose(n_a, parse_ior("SF11").n(D_LINE_NM))
    np.testing.assert_allclose(n_b, 1.7)


@pytest.mark.parametrize(
    "material, expected",
    [
        ({"kind": "dielectric", "ior": "N-BK8"}, ["key 'ior'", "N-BK7"]),
        ({"kind": "conductor", "ior": "gol"}, ["key 'ior'", "gold"]),
        ({"kind": "dielectric", "ior": 0}, ["key 'ior'", "n ≥ 1"]),
        ({"kind": "dielectric", "ior": -1.5}, ["key 'ior'", "n ≥ 1"]),
        ({"kind": "dielectric", "ior": float("nan")}, ["key 'ior'", "n ≥ 1"]),
        ({"kind": "dielectric", "ior": "sellmeier:-0.5,0,0,0.01,0,0"}, ["key 'ior'", "n ≥ 1"]),
        ({"kind": "dielectric", "ior": "sellmeier:1,0,0,0.25,0,0"}, ["key 'ior'", "pole"]),
        ({"kind": "dielectric", "ior": "Au"}, ["key 'ior'", "conductor"]),
        ({"kind": "dielectric"}, ["key 'ior'", "required"]),
        ({"kind": "mirror", "mirror": 1.5}, ["key 'mirror'", "[0, 1]"]),
        ({"kind": "mirrror"}, ["key 'kind'", "mirror"]),
        ({"kind": "mirror", "diffuse": 0.5}, ["unknown key 'diffuse'"]),
    ],
)
def test_bad_optics_name_the_material_and_key(material, expected):
    with pytest.raises(sp.SpectralError) as caught:
        scene_with({"name": "m", **material})
    message = str(caught.value)
    assert "s.toml: [[materials]] #1" in message
    for part in expected:
        assert part in message, message


def test_negative_k_in_an_index_csv_names_the_file_line_and_key(tmp_path):
    table = tmp_path / "metal.csv"
    table.write_text("wavelength_nm,n,k\n400,0.5,2.0\n700,0.4,-1.0\n")
    with pytest.raises(sp.SpectralError) as caught:
        scene_with({"name": "m", "kind": "conductor", "ior": str(table)})
    message = str(caught.value)
    assert "key 'ior'" in message and "metal.csv:3" in message and "negative" in message


@pytest.mark.parametrize("depth", [0, -1, 2.5])
def test_max_depth_below_one_or_fractional_is_refused(depth):
    with pytest.raises(sp.SpectralError, match=r"\[settings\]: key 'max_depth'"):
        scene_with(settings={"integrator": "whitted", "max_depth": depth})


def test_checker_on_a_sphere_is_refused():
    with pytest.raises(sp.SpectralError, match=r"\[\[objects\]\] #1.*plane or a rectangle"):
        scene_with(
            {"name": "c", "diffuse": {"checker": ["constant:1", "constant:0"]}},
            objects=[{"kind": "sphere", "radius": 1, "material": "c"}],
        )


SCENE = whitted_scene_text(
    '[[materials]]\nname = "glass"\nkind = "dielectric"\nior = {ior}\n'
    '[[objects]]\nkind = "mesh"\nfile = "{mesh}"\nflat = true\nmaterial = "glass"\n',
    background=None,
)


def test_open_dielectric_mesh_is_an_error_and_nothing_is_written(tmp_path):
    lines = PRISM.read_text().splitlines()
    (tmp_path / "open.obj").write_text("\n".join(lines[:-2]) + "\n")  # two faces fewer
    (tmp_path / "s.toml").write_text(SCENE.format(ior='"N-BK7"', mesh="open.obj"))
    done = run_cli("render", "s.toml", "--out", "x.exr", "--quiet", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "not closed" in done.stderr and "[[objects]] #1" in done.stderr
    assert "refraction needs a closed surface" in done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "x.exr").exists()
    # The shipped prism is closed: it renders.
    (tmp_path / "p.toml").write_text(SCENE.format(ior='"N-BK7"', mesh=PRISM.as_posix()))
    done = run_cli("render", "p.toml", "--out", "p.exr", "--quiet", cwd=tmp_path)
    assert done.returncode == 0 and "not closed" not in done.stderr


def test_bad_ior_on_the_command_line_is_exit_2_and_writes_nothing(tmp_path):
    (tmp_path / "s.toml").write_text(SCENE.format(ior='"N-BK77"', mesh=PRISM.as_posix()))
    done = run_cli("render", "s.toml", "--out", "x.exr", "--png", "x.png", cwd=tmp_path)
    assert done.returncode == 2
    assert "[[materials]] #1 ('glass'): key 'ior'" in done.stderr and "N-BK7" in done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_specular_materials_under_the_direct_integrator_get_a_note():
    objects = [{"kind": "sphere", "radius": 1, "material": "glass"}]
    glass = {"name": "glass", "kind": "dielectric", "ior": 1.5}
    scene = scene_with(glass, {"name": "unused", "kind": "mirror"}, objects=objects)
    (note,) = scene.notes
    assert "'glass'" in note and "'unused'" not in note and 'integrator = "whitted"' in note
    whitted = scene_with(glass, objects=objects, settings={"integrator": "whitted"})
    assert whitted.notes == ()


def test_checker_of_rgb_colours_renders_in_both_models():
    scene = scene_from_dict(
        {
            "camera": {"position": [0, 3, 3], "look_at": [0, 0, 0], "resolution": [16, 12]},
            "lights": [{"kind": "directional", "direction": [0, 1, 0]}],
            "materials": [
                {"name": "floor", "diffuse": {"checker": [[0.8, 0.1, 0.1], [0.1, 0.1, 0.8]]}}
            ],
            "objects": [{"kind": "plane", "material": "floor"}],
        }
    )
    result = sp.render(scene, ("spectral", "rgb"))
    rgb = result.images["rgb"].reshape(-1, 3)
    red, blue = rgb[:, 0] > rgb[:, 2], rgb[:, 2] > rgb[:, 0]
    assert red.sum() > 20 and blue.sum() > 20  # both colours show
    de = sp.delta_e(result.images["spectral"], result.images["rgb"], result.space)
    assert np.median(de) < 1.0  # a D65 light: the models agree up to the upsampling

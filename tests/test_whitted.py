"""The whitted integrator and trace_ray: the prism's deviations, a furnace check through
glass, bounds, the RGB model against the spectral one, the split tolerance's convergence
(non-monotonic indices too), Beer–Lambert, and the direct results left as they were; scenes
without specular materials rendered direct, a scene and its scaled copy alike, and a camera
or ray start inside glass refused."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import prism_deviation, run_cli, whitted_scene_text

import spectral as sp
from spectral.io.exr import read_exr
from spectral.optics import D_LINE_NM, parse_ior
from spectral.scene.loader import scene_from_dict

PRISM = sp.example_scene_path("colorchecker").parent / "prism_60.obj"
APEX = math.radians(60.0)


def prism_scene(ior="N-BK7"):
    return scene_from_dict(
        {
            "settings": {"integrator": "whitted"},
            "materials": [{"name": "glass", "kind": "dielectric", "ior": ior}],
            "objects": [{"kind": "mesh", "file": str(PRISM), "flat": True, "material": "glass"}],
        },
        "prism.toml",
    )


@pytest.mark.parametrize(
    "wavelength, deviation", [(587.5618, 38.647), (400.0, 39.896), (700.0, 38.319)]
)
def test_prism_deviation_at_the_d_lines_minimum_deviation_incidence(wavelength, deviation):
    scene = prism_scene()
    found = math.degrees(prism_deviation(scene, 49.323, wavelength))
    assert found == pytest.approx(deviation, abs=5e-4)


@pytest.mark.parametrize("wavelength", [400.0, 486.1327, 587.5618, 656.2725, 700.0])
def test_prism_minimum_deviation_gives_the_index(wavelength):
    scene = prism_scene()
    n = float(parse_ior("N-BK7").n(wavelength))
    # At minimum deviation the ray crosses the prism symmetrically: sin θ = n sin(A/2).
    incidence = math.degrees(math.asin(n * math.sin(APEX / 2)))
    deviation = prism_deviation(scene, incidence, wavelength)
    assert deviation == pytest.approx(2 * math.asin(n * math.sin(APEX / 2)) - APEX, abs=1e-6)
    assert math.sin((APEX + deviation) / 2) / math.sin(APEX / 2) == pytest.approx(n, abs=1e-6)
    # Off the minimum, the deviation is larger.
    assert prism_deviation(scene, incidence + 3, wavelength) > deviation
    assert prism_deviation(scene, incidence - 3, wavelength) > deviation


def test_trace_ray_events_reflect_and_total_internal_reflection():
    scene = prism_scene()
    outward = np.array([-math.sin(APEX), math.cos(APEX), 0.0])
    target = np.array([-0.5, math.sqrt(3) / 2, 0.0])
    # Reflected at the first face: the mirror direction, then away.
    path = sp.trace_ray(scene, target + 2 * outward, -outward, 550.0, follow="reflect")
    assert [e.event for e in path.events] == ["reflect", "miss"]
    np.testing.assert_allclose(path.directions[1], outward, atol=1e-12)
    np.testing.assert_allclose(path.vertices[0], target, atol=1e-9)
    # Straight down through the apex region onto the base at a steep inner angle: a ray
    # entering the base normally meets a side face at 60° > the critical angle (41.2°).
    path = sp.trace_ray(scene, [-0.3, -2.0, 0.0], [0, 1, 0], D_LINE_NM)
    assert [e.event for e in path.events][:2] == ["refract", "total internal reflection"]
    with pytest.raises(sp.SpectralError, match="follow"):
        sp.trace_ray(scene, [0, -2, 0], [0, 1, 0], 550.0, follow="both")
    with pytest.raises(sp.SpectralError, match="max_depth"):
        sp.trace_ray(scene, [0, -2, 0], [0, 1, 0], 550.0, max_depth=0)
    with pytest.raises(sp.SpectralError, match="wavelength"):
        sp.trace_ray(scene, [0, -2, 0], [0, 1, 0], float("nan"))
    # One hit allowed: the path stops inside the glass after its first refraction.
    path = sp.trace_ray(scene, [-0.3, -2.0, 0.0], [0, 1, 0], D_LINE_NM, max_depth=1)
    assert [e.event for e in path.events] == ["refract"] and len(path.vertices) == 1


def furnace_scene(max_depth=8, ior="N-BK7", transmittance=None):
    glass = {"name": "glass", "kind": "dielectric", "ior": ior}
    if transmittance is not None:
        glass["transmittance"] = transmittance
    return scene_from_dict(
        {
            "settings": {
                "integrator": "whitted",
                "grid": "400:700:20",
                "max_depth": max_depth,
                "background": "constant:1",
            },
            "camera": {
                "kind": "orthographic",
                "position": [0, 0, 5],
                "width": 2.0,
                "resolution": [48, 48],
            },
            "materials": [glass],
            "objects": [{"kind": "sphere", "radius": 0.99, "material": "glass"}],
        },
        "furnace.toml",
    )


def test_furnace_a_clear_glass_sphere_in_uniform_light_shows_the_light():
    mean, p99 = {}, {}
    for depth in (2, 4, 8, 16):
        scene = furnace_scene(depth)
        result = sp.render(scene, ("spectral",), keep_spectra=True)
        ratio = result.spectra / result.scene.background.values
        inside = result.object_id == 0
        assert inside.sum() > 1000
        error = np.abs(ratio[inside] - 1)
        mean[depth], p99[depth] = float(error.mean()), float(np.percentile(error, 99))
        # Nothing is created: every band is at most the surrounding light (float32 images).
        assert ratio.max() <= 1 + 1e-6
    # Truncation loses what is still inside after max_depth hits, most at the grazing rim
    # (measured, mean · 99th percentile over the sphere's pixels: depth 2: 7.6e-2 · 0.25;
    # 4: 4.1e-3 · 8.1e-2; 8: 4.2e-4 · 1.9e-2; 16: 4.6e-5 · 1.0e-3).
    # The RGB model (one index) sees the same surrounding light through the sphere.
    rgb = sp.render(furnace_scene(16), ("rgb",))
    background = rgb.images["rgb"][0, 0]  # a corner pixel sees the background itself
    inside = rgb.object_id == 0
    assert np.abs(rgb.images["rgb"][inside] / background - 1).mean() < 1e-4
    assert mean[2] > mean[4] > mean[8] > mean[16]
    assert mean[8] < 1e-3 and p99[8] < 3e-2
    assert mean[16] < 1e-4 and p99[16] < 2e-3


def test_beer_lambert_through_a_slab_without_reflection():
    # ior 1: no Fresnel reflection, so only the body's absorption remains.
    scene = scene_from_dict(
        {
            "settings": {"integrator": "whitted", "grid": "400:700:20", "background": "constant:1"},
            "camera": {
                "kind": "orthographic",
                "position": [0, 0, 5],
                "width": 1.0,
                "resolution": [8, 8],
            },
            "materials": [
                {"name": "filter", "kind": "dielectric", "ior": 1.0, "transmittance": 0.5}
            ],
            "objects": [
                {"kind": "box", "min": [-2, -2, -1], "max": [2, 2, 1], "material": "filter"}
            ],
        }
    )
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True)
    # 0.5 per unit over 2 units (less the new rays' start offset, 5e-5 units in all).
    expected = np.broadcast_to(0.25 * result.scene.background.values, result.spectra.shape)
    np.testing.assert_allclose(result.spectra, expected, rtol=1e-4)
    # A neutral filter: the RGB model's transmittance is 0.5 per channel too.
    np.testing.assert_allclose(result.images["rgb"], result.images["spectral"], rtol=1e-5)
    # Given as RGB, the RGB model takes the transmittance as it is: a red filter.
    red = replace(scene, materials=(replace(scene.materials[0], transmittance=None,
                  transmittance_rgb=np.array([1.0, 0.5, 0.5])),))  # fmt: skip
    clear = replace(scene, materials=(replace(scene.materials[0], transmittance=None),))
    image, seen = (sp.render(x, ("rgb",)).images["rgb"] for x in (red, clear))
    np.testing.assert_allclose(image, seen * [1.0, 0.25, 0.25], rtol=1e-4)  # start offsets


def glass_room(ior=1.5, metal=False, dispersive=False):
    floor = {"checker": ["constant:0.8", "constant:0.2"], "scale": 0.5}
    materials = [
        {"name": "floor", "diffuse": floor, "specular": 0.1, "mirror": 0.2},
        {"name": "glass", "kind": "dielectric", "ior": "SF11" if dispersive else ior},
        {"name": "mirror", "kind": "mirror", "mirror": 0.9},
    ]
    if metal:
        materials[2] = {"name": "mirror", "kind": "conductor", "ior": "Au"}
    return scene_from_dict(
        {
            "settings": {
                "integrator": "whitted",
                "shadows": True,
                "grid": "400:700:20",
                "background": "constant:0.5",
            },
            "camera": {"position": [0, 2, 6], "look_at": [0, 0.8, 0], "resolution": [48, 36]},
            "lights": [
                {"kind": "directional", "direction": [1, 2, 1]},
                {"kind": "ambient", "intensity": 0.1},
            ],
            "materials": materials,
            "objects": [
                {"kind": "plane", "material": "floor"},
                {"kind": "sphere", "center": [-1, 1, 0], "radius": 1, "material": "glass"},
                {"kind": "sphere", "center": [1.2, 1, 0], "radius": 1, "material": "mirror"},
            ],
        },
        "room.toml",
    )


def test_rgb_model_equals_spectral_model_with_neutral_surfaces_and_constant_ior():
    scene = glass_room(ior=1.5)
    result = sp.render(scene, ("spectral", "rgb"))
    spectral, rgb = result.images["spectral"], result.images["rgb"]
    assert spectral.max() > 0.3
    np.testing.assert_allclose(rgb, spectral, rtol=1e-5, atol=1e-6)
    # A gold sphere is not neutral: the models differ there, only there.
    gold = sp.render(glass_room(ior=1.5, metal=True), ("spectral", "rgb"))
    de = sp.delta_e(gold.images["spectral"], gold.images["rgb"], gold.space)
    on_gold = gold.object_id == 2
    assert de[on_gold].mean() > 1.0
    assert np.median(de[gold.object_id == 0]) < 0.5


def test_whitted_results_stay_within_their_inputs_bound():
    # No lights: every path ends in the background, weighted by reflectances <= 1.
    scene = glass_room(dispersive=True)
    scene = replace(scene, lights=())
    result = sp.render(scene, ("spectral",), keep_spectra=True)
    assert np.all(result.spectra <= result.scene.background.values * (1 + 1e-6))  # float32
    assert np.all(result.spectra >= 0)


def test_dispersion_split_converges_as_the_tolerance_shrinks():
    scene = glass_room(dispersive=True)

    def spectra(tolerance):
        settings = replace(scene.settings, split_tolerance_deg=tolerance)
        return sp.render(replace(scene, settings=settings), ("spectral",), keep_spectra=True)

    exact = spectra(0.0).spectra
    errors = [float(np.abs(spectra(t).spectra - exact).mean()) for t in (2.0, 0.5, 0.05)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.1 * errors[0]


def test_first_hit_fast_path_equals_the_per_band_path():
    # Without kept spectra, camera rays that end at a Phong hit take the projected
    # (fast) tables; with them, every ray carries every band. The images agree.
    scene = glass_room(dispersive=True)
    fast = sp.render(scene, ("spectral",)).images["spectral"]
    per_band = sp.render(scene, ("spectral",), keep_spectra=True).images["spectral"]
    np.testing.assert_allclose(fast, per_band, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("name", sp.example_scene_names())
def test_whitted_without_specular_materials_equals_the_direct_render(name):
    scene = sp.load_scene(name)
    if any(m.specular_ray for m in scene.materials):
        pytest.skip("a scene with mirrors or glass: the integrators differ by design")
    camera = scene.camera.with_resolution(40, 30)
    scene = replace(scene, settings=replace(scene.settings, integrator="direct"))  # path: not
    direct = sp.render(scene, ("spectral", "rgb"), camera=camera)
    whitted = replace(scene, settings=replace(scene.settings, integrator="whitted"))
    found = sp.render(whitted, ("spectral", "rgb"), camera=camera)
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(found.images[model], direct.images[model], atol=1e-6)
    np.testing.assert_array_equal(found.object_id, direct.object_id)


def test_render_command_with_a_whitted_scene_and_both_models(tmp_path):
    body = (
        '[[materials]]\nname = "glass"\nkind = "dielectric"\nior = "SF11"\n'
        f'[[objects]]\nkind = "mesh"\nfile = "{PRISM.as_posix()}"\nflat = true\n'
        'material = "glass"\n'
    )
    (tmp_path / "s.toml").write_text(whitted_scene_text(body))
    done = run_cli(
        "render", "s.toml", "--out", "x.exr", "--model", "both", "--spectral-exr", "c.exr",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "ΔE 2000 spectral vs RGB" in done.stdout
    assert "whitted integrator, max_depth 8" in done.stdout
    spectral = read_exr(tmp_path / "x.spectral-model.exr").rgb
    assert spectral.shape == (24, 32, 3) and np.isfinite(spectral).all()
    assert read_exr(tmp_path / "c.exr").spectra.shape == (24, 32, 16)


def test_batches_and_split_chunks_do_not_change_the_image(monkeypatch):
    # Tiny batches: the stack takes every batch and every dispersive split in pieces.
    from spectral.renderer import whitted

    scene = glass_room(dispersive=True)
    # 24×18: still 4 batches of 125 rays and dispersive splits 3 rays at a time (the
    # Python per batch is the cost: 48×36 took 4× as long for the same check)
    scene = replace(scene, settings=replace(scene.settings, split_tolerance_deg=0.2),
                    camera=scene.camera.with_resolution(24, 18))  # fmt: skip
    whole = sp.render(scene, ("spectral",), keep_spectra=True).spectra
    assert whole.shape[:2] == (18, 24) and whole.max() > 0.1
    monkeypatch.setattr(whitted, "BATCH_VALUES", 2000)
    pieces = sp.render(scene, ("spectral",), keep_spectra=True).spectra
    np.testing.assert_allclose(pieces, whole, rtol=1e-6, atol=1e-7)


def mirror_sphere(material, lights=()):
    return scene_from_dict(
        {
            "lights": list(lights),
            "settings": {"integrator": "whitted", "grid": "400:700:20", "background": "constant:1"},
            "camera": {
                "kind": "orthographic",
                "position": [0, 0, 5],
                "width": 0.01,
                "resolution": [2, 2],
            },
            "materials": [{"name": "m", **material}],
            "objects": [{"kind": "sphere", "radius": 1, "material": "m"}],
        }
    )


def test_conductor_at_normal_incidence_reflects_its_normal_reflectance():
    from spectral.optics import normal_reflectance

    scene = mirror_sphere({"kind": "conductor", "ior": "Au"})
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True)
    n, k = parse_ior("Au").nk(scene.grid.wavelengths)
    # The pixels look at the sphere's pole within 0.15°: normal incidence to 1e-5.
    background = result.scene.background.values  # the emission the render saw
    expected = np.broadcast_to(normal_reflectance(n, k) * background, (2, 2, 16))
    np.testing.assert_allclose(result.spectra, expected, rtol=1e-5)
    # Gold in the RGB model (n, k at each channel's peak) is yellow, as in the spectral one.
    rgb = result.images["rgb"][0, 0]
    assert rgb[0] > rgb[1] > rgb[2]


def test_mirror_and_phong_mirror_term_weight_the_reflected_ray():
    scene = mirror_sphere({"kind": "mirror", "mirror": 0.7})
    mirror = sp.render(scene, ("spectral",), keep_spectra=True)
    expected = np.broadcast_to(0.7 * mirror.scene.background.values, (2, 2, 16))
    np.testing.assert_allclose(mirror.spectra, expected, rtol=1e-6)
    # A black Phong surface with kr = 0.3 under an ambient light of 1: its local term is 0,
    # so what it shows is kr times the background it reflects.
    lacquer = mirror_sphere(
        {"diffuse": 0.0, "specular": 0.0, "mirror": 0.3}, [{"kind": "ambient", "intensity": 1}]
    )
    found = sp.render(lacquer, ("spectral",), keep_spectra=True).spectra
    np.testing.assert_allclose(found, 0.3 * expected / 0.7, rtol=1e-6)


# --- the command line's contract on whitted scenes, good and bad ----------------------------

GOOD_OPTICS = [
    'kind = "dielectric"\nior = "N-BK7"',
    'kind = "dielectric"\nior = 1.33\ntransmittance = 0.8',
    'kind = "dielectric"\nior = "SF11"\nior_rgb = 1.8',
    'kind = "dielectric"\nior = "sellmeier:1.04,0.23,1.01,0.006,0.02,103.6"',
    'kind = "conductor"\nior = "Au"',
    'kind = "conductor"\nior = "brass"',
    'kind = "mirror"\nmirror = 0.9',
    'kind = "mirror"\nmirror = "colorchecker:red"',
    'diffuse = "colorchecker:cyan"\nmirror = 0.3',
]
BAD_OPTICS = [
    'kind = "dielectric"\nior = "N-BK77"',
    'kind = "dielectric"\nior = 0',
    'kind = "dielectric"\nior = nan',
    'kind = "dielectric"\nior = -inf',
    'kind = "dielectric"\nior = "sellmeier:1,0,0,0.25,0,0"',
    'kind = "dielectric"\nior = "sellmeier:-2,0,0,0.01,0,0"',
    'kind = "dielectric"\nior = "Au"',
    'kind = "dielectric"\nior = "N-BK7"\ntransmittance = 1.5',
    'kind = "conductor"\nior = "bras"',
    'kind = "conductor"\nior = "missing.csv"',
    'kind = "conductor"',
    'kind = "mirror"\nmirror = -0.1',
    'kind = "glass"\nior = 1.5',
    'kind = "mirror"\nior = 1.5',
]


CONTRACT_SCENE = """
[settings]
integrator = "whitted"
grid = "400:700:50"
max_depth = {depth}
split_tolerance = {tolerance}
background = "constant:0.5"
[camera]
position = [0, 1, 5]
look_at = [0, 0.5, 0]
resolution = [8, 6]
[[lights]]
kind = "directional"
direction = [1, 2, 1]
[[materials]]
name = "m"
{optics}
[[materials]]
name = "floor"
diffuse = {{checker = ["constant:0.9", "constant:0.1"], scale = 0.5}}
[[objects]]
kind = "sphere"
center = [0, 1, 0]
radius = 1
material = "m"
[[objects]]
kind = "plane"
material = "floor"
"""


@pytest.mark.parametrize(
    "optics, depth, tolerance",
    [(o, 3, 0.05) for o in GOOD_OPTICS + BAD_OPTICS]
    + [(GOOD_OPTICS[0], d, 0.05) for d in (0, -1, 2.5, 1001)]
    + [(GOOD_OPTICS[0], 3, t) for t in (-1, 0, 11)],
)
def test_whitted_scenes_hold_the_command_line_contract(tmp_path, optics, depth, tolerance):
    from test_contract_fuzz import check_contract

    valid = optics in GOOD_OPTICS and depth in (1, 3, 8) and 0 <= tolerance <= 10
    (tmp_path / "s.toml").write_text(
        CONTRACT_SCENE.format(optics=optics, depth=depth, tolerance=tolerance)
    )
    outputs = ["x.spectral-model.exr", "x.rgb-model.exr", "x.png"]
    args = ["render", "s.toml", "--out", "x.exr", "--model", "both", "--png", "x.png"]
    check_contract(tmp_path, args, outputs, valid)


# --- which integrator runs, and what it refuses -----------------------------------------------


PLAIN_WHITTED = whitted_scene_text(
    '[[materials]]\nname = "matte"\ndiffuse = "colorchecker:red"\n'
    '[[objects]]\nkind = "sphere"\ncenter = [0, 1, 0]\nradius = 1\nmaterial = "matte"\n'
)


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


# --- scale invariance, media and the split tolerance ------------------------------------------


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


# --- the ray tree's budget --------------------------------------------------------------

MIRROR_BOX = """
[settings]
integrator = "whitted"
grid = "400:700:20"
max_depth = 1000
background = "constant:0.5"

[camera]
position = [0.4, 0.3, 1.5]
look_at = [0, 0, 0]
resolution = [1, 1]

[[lights]]
kind = "point"
position = [0.5, 1.5, 0.5]
intensity = 1.0

[[materials]]
name = "mirror"
kind = "mirror"
mirror = 1.0

[[materials]]
name = "glass"
kind = "dielectric"
ior = 5.83

[[materials]]
name = "floor"
diffuse = 0.5
mirror = 0.9

[[objects]]
kind = "sphere"
center = [0, 0, 0]
radius = 0.5
material = "glass"
""" + "".join(
    f'\n[[objects]]\nkind = "plane"\npoint = {[2 * s * (i == a) for i in range(3)]}\n'
    f"normal = {[-s * (i == a) for i in range(3)]}\n"
    f'material = "{"floor" if (a, s) == (1, -1) else "mirror"}"\n'
    for a in range(3)
    for s in (1, -1)
)
"""A glass sphere of R ≈ T ≈ 0.5 at normal incidence (n = 5.83) inside a closed mirror box
(its floor a Phong surface with a mirror term, where the light is seen), at max_depth
1000: unbounded, its ray tree would reach millions of rays per camera ray."""


def test_a_ray_tree_between_mirrors_stops_at_its_budget_and_says_so(tmp_path, capsys):
    from spectral.renderer.whitted import RAY_BUDGET

    path = tmp_path / "box.toml"
    path.write_text(MIRROR_BOX, encoding="utf-8")
    result = sp.render(sp.load_scene(path), ("spectral",), progress=False)
    said = capsys.readouterr().err
    assert f"1 camera ray(s) of a tile reached the budget of {RAY_BUDGET} rays" in said
    assert "up to max_depth 1000" in said and said.count("note:") == 1
    value = result.images["spectral"][0, 0]
    assert np.all(np.isfinite(value)) and value.min() > 0  # the lit floor, seen in the box


def test_the_budget_keeps_each_camera_rays_first_rays_and_sums_to_the_whole_below_it():
    from spectral.renderer.raycast import scene_epsilon
    from spectral.renderer.whitted import _within_budget, model_channels, trace_paths
    from spectral.rgbmodel.inputs import prepare

    spent = np.array([0, 3, 5])
    keep = _within_budget(spent, np.array([1, 0, 1, 1, 2, 0, 1]), 5)
    assert keep.tolist() == [True, True, True, False, False, True, False]
    assert spent.tolist() == [2, 5, 5]
    scene = glass_room(ior=1.5)
    prepared = prepare(scene)
    o, d = scene.camera.with_resolution(8, 6).sample_rays(0, 48)
    channels = model_channels(prepared, "rgb", prepared.projection())
    eps = scene_epsilon(prepared, scene.camera)
    cut = []
    whole = trace_paths(prepared, o, d, channels, eps, on_budget=cut.append)
    assert cut == []  # max_depth 8: within the default budget
    small = trace_paths(prepared, o, d, channels, eps, ray_budget=3, on_budget=cut.append)
    assert len(cut) == 1 and cut[0] > 0
    assert np.all(small <= whole + 1e-12) and small.sum() < whole.sum()  # light left out
    again = trace_paths(prepared, o, d, channels, eps, ray_budget=1 << 20)
    np.testing.assert_array_equal(again, whole)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"max_depth": 1001}, r"max_depth must be a whole number from 1 to 1000 \(as "),
        ({"max_depth": 0}, "from 1 to 1000"),
        ({"direction": (1, 0)}, r"direction must be 3 finite numbers \(x, y, z\), found \(1, 0\)"),
        ({"direction": "up"}, "direction must be 3 finite numbers"),
        ({"direction": (0, 0, 0)}, "direction must be non-zero"),
        ({"origin": [[0, 1], [2, 3]]}, "origin must be 3 finite numbers"),
        ({"wavelength_nm": "green"}, "wavelength must be a number of nm, found 'green'"),
    ],
)  # fmt: skip
def test_trace_ray_refuses_bad_arguments_by_name(kwargs, message):
    scene = sp.load_scene("prism")
    args = {"origin": scene.camera.position, "direction": (1, 0, 0), "wavelength_nm": 550.0}
    with pytest.raises(sp.SpectralError, match=message):
        sp.trace_ray(scene, **{**args, **kwargs})

"""The path integrator: furnace tests with analytic radiance and the
Monte Carlo rate, max_depth = 1 against the direct integrator, BSDF energy, the paired RGB
model on neutral scenes, no colour noise against the per-wavelength reference, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import run_cli

from spectral.errors import SpectralError
from spectral.renderer import bsdf
from spectral.renderer.path import path_choices, path_tables, trace_paths
from spectral.renderer.raycast import scene_epsilon, trace
from spectral.renderer.render import render
from spectral.renderer.tables import join_tables, take_channels
from spectral.rgbmodel.inputs import prepare
from spectral.scene.loader import scene_from_dict

GRID = "400:700:100"  # 4 bands of 100 nm: a flat spectrum of v per nm integrates to 400 v
BANDS, STEP = 4, 100.0


def inside_camera(resolution=(8, 8), samples=1, seed=0):
    return {
        "position": [0.0, 0.0, 0.0],
        "look_at": [0.0, 0.0, -1.0],
        "fov": 60,
        "resolution": list(resolution),
        "samples": samples,
        "seed": seed,
    }


def path_scene(settings=None, **tables):
    """A path-integrator scene (sampler: the default, sobol, unless ``settings`` say)."""
    data = {"settings": {"shading": "physical", "integrator": "path", "grid": GRID}}
    data["settings"].update(settings or {})
    data.update(tables)
    return scene_from_dict(data, "test.toml")


def radiance(scene) -> np.ndarray:
    """Per-pixel spectral radiance (H, W, Nλ), W·sr⁻¹·m⁻²·nm⁻¹."""
    return render(scene, ("spectral",), keep_spectra=True, progress=False).spectra


# --- furnace tests -----------------------------------------------------------------------


def closed_sphere_point_light(samples, seed=0, sampler="sobol"):
    """pbrt-v4's test: inside a closed sphere of albedo 0.5, a point light of intensity π
    W·sr⁻¹·nm⁻¹ at its centre: L = (ρ E/π)/(1 − ρ) = 1 (E = π/r², r = 1)."""
    return path_scene(
        {"max_depth": 60, "sampler": sampler},
        camera=inside_camera(samples=samples, seed=seed),
        lights=[
            {
                "kind": "point",
                "position": [0, 0, 0],
                "spectrum": "constant:1",
                "intensity": math.pi * BANDS * STEP,
            }
        ],
        materials=[{"name": "grey", "diffuse": 0.5, "specular": 0.0}],
        objects=[{"kind": "sphere", "radius": 1.0, "material": "grey"}],
    )


def closed_sphere_emitter(samples, rho=0.5, seed=0, sampler="sobol"):
    """Inside a closed sphere of albedo ρ that emits Le = 1 W·sr⁻¹·m⁻²·nm⁻¹ inwards:
    L = Le/(1 − ρ)."""
    return path_scene(
        {"max_depth": 60, "sampler": sampler},
        camera=inside_camera(samples=samples, seed=seed),
        materials=[
            {
                "name": "glow",
                "diffuse": rho,
                "specular": 0.0,
                "emission": "constant:1",
                "radiance": BANDS * STEP,
                "two_sided": True,
            }
        ],
        objects=[{"kind": "sphere", "radius": 1.0, "material": "glow"}],
    )


def rms_error(scene, expected):
    values = radiance(scene)
    return float(np.sqrt(np.mean((values - expected) ** 2))), float(values.mean())


def test_point_light_in_a_closed_sphere_has_radiance_one():
    error, mean = rms_error(closed_sphere_point_light(16), 1.0)
    assert mean == pytest.approx(1.0, abs=0.01)
    assert error < 0.05


MC_RATIO = 4.0  # √(64/4): the error ratio of 4 and 64 samples at the Monte Carlo rate
RATE_TOLERANCE = 0.35


def assert_rates(furnace, expected):
    """Independent numbers converge at the Monte Carlo rate (error ∝ 1/√N, from 4 to 64
    samples); sobol at least at that rate, unbiased (its mean the analytic value)."""
    coarse, _ = rms_error(furnace(4, "independent"), expected)
    fine, _ = rms_error(furnace(64, "independent"), expected)
    assert coarse / fine == pytest.approx(MC_RATIO, rel=RATE_TOLERANCE)
    coarse_s, _ = rms_error(furnace(4, "sobol"), expected)
    fine_s, mean = rms_error(furnace(64, "sobol"), expected)
    assert coarse_s / fine_s >= MC_RATIO * (1 - RATE_TOLERANCE)
    assert fine_s < fine * (1 + RATE_TOLERANCE)  # and no worse than independent numbers
    assert mean == pytest.approx(expected, rel=0.01)


def test_point_light_furnace_converges_at_the_monte_carlo_rate():
    assert_rates(lambda n, sampler: closed_sphere_point_light(n, sampler=sampler), 1.0)


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.8])
def test_emitting_closed_sphere_converges_to_le_over_one_minus_rho(rho):
    error, mean = rms_error(closed_sphere_emitter(16, rho), 1.0 / (1.0 - rho))
    assert mean == pytest.approx(1.0 / (1.0 - rho), rel=0.02)
    if rho == 0:  # only the emitter: every camera ray sees Le exactly
        assert error < 1e-12


def test_emitter_furnace_converges_at_the_monte_carlo_rate():
    assert_rates(lambda n, sampler: closed_sphere_emitter(n, sampler=sampler), 2.0)


def test_white_object_in_a_uniform_environment_disappears():
    scene = path_scene(
        camera={"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 40, "resolution": [16, 12],
                "samples": 4},
        lights=[{"kind": "ambient", "spectrum": "constant:1", "radiance": BANDS * STEP}],
        materials=[{"name": "white", "diffuse": 1.0, "specular": 0.0}],
        objects=[{"kind": "sphere", "radius": 1.0, "material": "white"}],
    )  # fmt: skip
    result = render(scene, ("spectral",), keep_spectra=True, progress=False)
    assert (result.object_id >= 0).any() and (result.object_id < 0).any()
    np.testing.assert_allclose(result.spectra, 1.0, rtol=1e-6)


# --- against the direct integrator ---------------------------------------------------------


def lit_scene(integrator, max_depth=1, space_white=False, samples=1, seed=0):
    light = "cie:D65" if space_white else "blackbody:3000"
    settings = {"max_depth": max_depth, "shadows": True} if integrator != "direct" else {}
    settings["integrator"] = integrator
    if integrator == "direct":
        settings["shadows"] = True
    return path_scene(
        settings,
        camera={"position": [0, 1, 5], "look_at": [0, 0, 0], "fov": 40, "resolution": [24, 16],
                "samples": samples, "seed": seed},
        lights=[
            {"kind": "point", "position": [2, 3, 2], "spectrum": light, "power": 400},
            {"kind": "directional", "direction": [-1, 1, 1], "spectrum": light, "irradiance": 2},
        ],
        materials=[
            {"name": "red", "diffuse": "colorchecker:red", "specular": 0.1, "exponent": 30},
            {"name": "floor", "diffuse": 0.6 if space_white else "colorchecker:blue",
             "specular": 0.0},
            {"name": "grey", "diffuse": 0.3, "specular": 0.4, "exponent": 10},
        ],
        objects=[
            {"kind": "sphere", "center": [-0.6, 0, 0], "radius": 0.7, "material": "grey"
             if space_white else "red"},
            {"kind": "sphere", "center": [0.9, -0.3, 0.5], "radius": 0.4, "material": "grey"},
            {"kind": "rectangle", "center": [0, -0.7, 0], "normal": [0, 1, 0], "up": [0, 0, -1],
             "size": [6, 6], "material": "floor"},
        ],
    )  # fmt: skip


def test_max_depth_one_reproduces_the_direct_integrator():
    direct = render(lit_scene("direct"), ("spectral", "rgb"), progress=False)
    path = render(lit_scene("path"), ("spectral", "rgb"), progress=False)
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(path.images[model], direct.images[model], rtol=1e-5, atol=1e-9)


def test_more_bounces_add_light():
    one = render(lit_scene("path", 1, samples=4), ("spectral",), progress=False)
    many = render(lit_scene("path", 8, samples=4), ("spectral",), progress=False)
    gain = many.images["spectral"].mean() / one.images["spectral"].mean()
    # 1.022 at 64 spp; at 4 spp seeds 0-3 give 1.0192 / 1.0213 / 1.0203 / 1.0223
    assert 1.015 < gain < 2.0


# --- BSDF energy ---------------------------------------------------------------------------


def hemisphere(count=400):
    """Midpoint quadrature on the hemisphere about +z: directions (N, 3), solid angles."""
    theta = (np.arange(count) + 0.5) * (np.pi / 2) / count
    phi = (np.arange(2 * count) + 0.5) * np.pi / count
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    dw = np.sin(t) * (np.pi / 2 / count) * (np.pi / count)
    return d.reshape(-1, 3), dw.ravel()


@pytest.mark.parametrize("exponent", [1.0, 10.0, 100.0])
@pytest.mark.parametrize("angle", [0.0, 30.0, 60.0, 85.0])
def test_phong_albedo_at_most_one(exponent, angle):
    wi, dw = hemisphere()
    a = math.radians(angle)
    wo = np.broadcast_to([math.sin(a), 0.0, math.cos(a)], wi.shape)
    n = np.broadcast_to([0.0, 0.0, 1.0], wi.shape)
    fd, fs = bsdf.phong_factors(n, wo, wi, exponent)
    assert (fd * dw).sum() == pytest.approx(1.0, abs=2e-4)  # Lambert: exactly 1
    albedo = (fs * dw).sum()
    assert albedo <= 1.0 + 1e-4
    if angle == 0.0:  # the normalisation: 1 at normal incidence
        assert albedo == pytest.approx(1.0, abs=2e-3)
    # The sampler's pdf integrates to 1 over the sphere (the lobe may dip below).
    pdf = bsdf.phong_pdf(n, wo, wi, exponent, 0.5, 0.5)
    assert (pdf * dw).sum() <= 1.0 + 1e-4


@pytest.mark.parametrize("angle", [0.0, 45.0, 80.0])
def test_importance_sampled_weights_average_the_albedo(angle):
    """E[f·cos/pdf] over the sampler's directions equals the quadrature albedo."""
    rng = np.random.default_rng(1)
    count = 200_000
    a = math.radians(angle)
    wo = np.tile([math.sin(a), 0.0, math.cos(a)], (count, 1))
    n = np.tile([0.0, 0.0, 1.0], (count, 1))
    exponent = 20.0
    u = rng.random((count, 3))
    wi = np.where(
        (u[:, 0] < 0.5)[:, None],
        bsdf.sample_cosine(n, u[:, 1], u[:, 2]),
        bsdf.sample_lobe(bsdf.mirror_of_view(n, wo), exponent, u[:, 1], u[:, 2]),
    )
    fd, fs = bsdf.phong_factors(n, wo, wi, exponent)
    pdf = bsdf.phong_pdf(n, wo, wi, exponent, 0.5, 0.5)
    qd, qw = hemisphere()
    fd_q, fs_q = bsdf.phong_factors(
        np.broadcast_to([0, 0, 1.0], qd.shape), np.broadcast_to(wo[0], qd.shape), qd, exponent
    )
    assert np.mean(fd / pdf) == pytest.approx((fd_q * qw).sum(), rel=0.01)
    assert np.mean(fs / pdf) == pytest.approx((fs_q * qw).sum(), rel=0.01)


def test_specular_materials_return_at_most_what_they_receive():
    from spectral.optics import fresnel_conductor, fresnel_dielectric, parse_ior

    cos = np.cos(np.radians([0.0, 30.0, 60.0, 85.0, 89.9]))[:, None]
    wl = np.linspace(400, 700, 31)
    n, k = parse_ior("gold", "ior", None, "hold", wl).nk(wl)
    r = fresnel_conductor(cos, n, k)
    assert np.all((r >= 0) & (r <= 1))
    for eta in (1 / 1.5, 1.5):
        assert np.all((fresnel_dielectric(cos, eta) >= 0) & (fresnel_dielectric(cos, eta) <= 1))


# --- both models on the same paths ---------------------------------------------------------


def camera_paths(scene, bands=None):
    """Per-sample radiance of the scene's camera samples through :func:`trace_paths`,
    spectral then RGB channels, and the tables."""
    scene = prepare(scene)
    camera = scene.camera
    projection = scene.projection()
    tables = join_tables(
        [path_tables(scene, "spectral", projection), path_tables(scene, "rgb", projection)]
    )
    if bands is not None:
        tables = take_channels(tables, bands)
    o, d = camera.sample_rays(0, camera.width_px * camera.height_px)
    eps = scene_epsilon(scene, camera)
    sample = np.arange(len(o))
    out = trace_paths(scene, o, d, sample, tables, path_choices(scene), camera.seed, eps,
                      trace(scene, o, d, eps))  # fmt: skip
    return out, projection


def test_neutral_scene_spectral_equals_rgb_sample_by_sample():
    scene = lit_scene("path", 6, space_white=True, samples=2)
    out, projection = camera_paths(scene)
    spectral = projection(out[:, :-3])
    rgb = out[:, -3:]
    assert rgb.max() > 0
    np.testing.assert_allclose(spectral, rgb, rtol=1e-9, atol=1e-12 * rgb.max())


def test_spectral_image_has_no_colour_noise_against_the_per_band_reference():
    scene = lit_scene("path", 6, samples=1)
    full, projection = camera_paths(scene)
    reference = np.concatenate(
        [camera_paths(scene, [b])[0] for b in range(len(scene.grid.wavelengths))], axis=1
    )
    xyz, ref_xyz = projection.xyz(full[:, :-3]), projection.xyz(reference)
    lit = xyz[:, 1] > 1e-6 * xyz[:, 1].max()
    xy = xyz[lit, :2] / xyz[lit].sum(axis=1, keepdims=True)
    ref_xy = ref_xyz[lit, :2] / ref_xyz[lit].sum(axis=1, keepdims=True)
    np.testing.assert_allclose(xy, ref_xy, atol=1e-6)


def test_the_image_does_not_depend_on_the_seed_only_through_noise():
    a = render(lit_scene("path", 4, samples=4, seed=1), ("spectral",), progress=False)
    b = render(lit_scene("path", 4, samples=4, seed=1), ("spectral",), progress=False)
    c = render(lit_scene("path", 4, samples=4, seed=2), ("spectral",), progress=False)
    np.testing.assert_array_equal(a.images["spectral"], b.images["spectral"])
    assert not np.array_equal(a.images["spectral"], c.images["spectral"])
    assert c.images["spectral"].mean() == pytest.approx(a.images["spectral"].mean(), rel=0.05)


# --- bad input -----------------------------------------------------------------------------


SPHERE = '[[objects]]\nkind = "sphere"\nradius = 1\nmaterial = "m"'


def write_scene(tmp_path, settings="", material="", objects=SPHERE):
    text = f"""
[settings]
shading = "physical"
integrator = "path"
grid = "{GRID}"
{settings}
[camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
resolution = [8, 8]
[[lights]]
kind = "point"
position = [0, 2, 3]
power = 10
[[materials]]
name = "m"
diffuse = 0.5
{material}
{objects}
"""
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "settings, material, objects, message",
    [
        ("samples = 0", "", SPHERE, "samples 0"),
        ("max_depth = 0", "", SPHERE, "max_depth"),
        ("", 'emission = "constant:1"\nradiance = -1', SPHERE, "radiance"),
        ("", 'emission = "constant:1"\nradiance = nan', SPHERE, "radiance"),
        ("", 'emission = "constant:1"', '[[objects]]\nkind = "plane"\nmaterial = "m"',
         "rectangle, sphere or mesh"),
        ('shading = "classic"', "", SPHERE, 'needs shading = "physical"'),
    ],
)  # fmt: skip
def test_bad_input_is_a_located_error(tmp_path, settings, material, objects, message):
    scene = write_scene(tmp_path, settings, material, objects)
    if 'shading = "classic"' in settings:
        scene.write_text(scene.read_text().replace('shading = "physical"\n', "", 1))
    out = tmp_path / "x.exr"
    done = run_cli("render", scene, "--out", out, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "scene.toml" in done.stderr and message in done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()


def test_zero_area_emitter_is_refused():
    from spectral.scene.lights import emitter_area
    from spectral.scene.shapes import Rectangle

    flat = np.diag([1.0, 1.0, 1.0, 1.0])
    flat[1, 1] = 0.0  # squashed onto a line: (the loader refuses such a scale itself)
    rect = Rectangle(0, "r", np.eye(4), np.zeros(3), np.array([0, 0, 1.0]),
                     np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), (0.5, 0.0))  # fmt: skip
    with pytest.raises(SpectralError, match="zero area"):
        emitter_area(rect, "scene.toml: [[objects]] #1")


def test_render_cli_takes_samples_and_seed(tmp_path):
    scene = write_scene(tmp_path)
    out = tmp_path / "x.exr"
    done = run_cli("render", scene, "--out", out, "--samples", "2", "--seed", "7", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    expected = "path integrator, 2 samples per pixel, seed 7, sobol sampler, max_depth 16"
    assert expected in done.stdout
    bad = run_cli("render", scene, "--out", out, "--seed", "-1", cwd=tmp_path)
    assert bad.returncode == 2 and "--seed" in bad.stderr


# --- the Cornell box -----------------------------------------------------------------------


def test_cornell_box_ships_the_published_data():
    import spectral as sp
    from spectral.scene.lights import area_lights
    from spectral.spectra.library import resolve
    from spectral.spectra.spectrum import DEFAULT_GRID

    scene = sp.load_scene(sp.example_scene_path("cornell_box"))
    red = resolve("cornell_red", DEFAULT_GRID, "reflectance")
    assert red.values[0] == pytest.approx(0.040) and red.values.max() <= 0.657 + 1e-12
    light = resolve("cornell_light", DEFAULT_GRID, "emission")
    assert light.values[int(np.argmin(abs(DEFAULT_GRID.wavelengths - 600.0)))] == pytest.approx(
        15.6
    )
    (emitter,) = area_lights(prepare(scene))
    assert emitter.area == pytest.approx(0.130 * 0.105)  # 13 650 mm²
    assert scene.objects[emitter.object].point[1] == pytest.approx(0.54875)  # 0.05 mm down
    # The light's spectrum is the published numbers, per nm, on the default grid.
    emission = scene.materials[emitter.material].emission.values
    assert emission.max() == pytest.approx(18.4, rel=1e-9)
    # The meshes hold the published quads, in metres (the floor: not a rectangle).
    floor = next(o for o in scene.objects if o.label == "floor")
    published = np.array([[552.8, 0, 0], [0, 0, 0], [0, 0, 559.2], [549.6, 0, 559.2]]) / 1000
    np.testing.assert_allclose(
        np.unique(floor.mesh.vertices, axis=0), np.unique(published, axis=0), atol=1e-9
    )


def test_cornell_box_renders_both_models_with_their_noise_floor(tmp_path):
    out = tmp_path / "cb.exr"
    options = ("--model", "both", "--resolution", "24x24", "--samples", "2", "--seed", "5")
    done = run_cli("render", "cornell_box", "--out", out, *options, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "cb.spectral-model.exr").exists()
    lines = done.stdout.splitlines()
    model = next(i for i, line in enumerate(lines) if line.startswith("ΔE 2000 spectral vs RGB"))
    floors = [line for line in lines if line.startswith("noise floor: ΔE 2000")]
    assert [f.split(" seed")[0] for f in floors] == [
        "noise floor: ΔE 2000 spectral",
        "noise floor: ΔE 2000 RGB",
    ]
    assert "seed 5 vs seed 6 (2 samples per pixel): mean" in floors[0]
    assert lines.index(floors[0]) > model


def test_demo_renders_the_cornell_box_with_its_noise_floor(tmp_path):
    from spectral.demo import cornell_demo

    found = cornell_demo(tmp_path, 16, progress=False)
    assert found["size"] == 16 and found["samples"] == 16
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "cornell_box.png",
        "cornell_box.rgb-model.exr",
        "cornell_box.spectral-model.exr",
        "cornell_box.spectrum.exr",
    ]
    assert found["mean"] > 0 and found["noise_spectral"] > 0 and found["noise_rgb"] > 0


# --- glass ---------------------------------------------------------------------------------


def glass_furnace(samples, ior, tolerance=0.05, seed=0, sampler="sobol"):
    """A glass sphere alone in a uniform environment: in expectation it disappears."""
    return path_scene(
        {"max_depth": 40, "split_tolerance": tolerance, "sampler": sampler},
        camera={"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 30, "resolution": [12, 12],
                "samples": samples, "seed": seed},
        lights=[{"kind": "ambient", "spectrum": "constant:1", "radiance": BANDS * STEP}],
        materials=[{"name": "glass", "kind": "dielectric", "ior": ior}],
        objects=[{"kind": "sphere", "radius": 1.0, "material": "glass"}],
    )  # fmt: skip


def test_clear_glass_disappears_in_a_uniform_environment():
    values = radiance(glass_furnace(4, 1.5))
    np.testing.assert_allclose(values, 1.0, rtol=1e-9)  # R/P and T/(1 − P) are exactly 1


@pytest.mark.parametrize("sampler", ["independent", "sobol"])
def test_dispersive_glass_disappears_on_average_at_the_monte_carlo_rate(sampler):
    coarse = radiance(glass_furnace(4, "N-SF11", sampler=sampler))
    fine = radiance(glass_furnace(64, "N-SF11", sampler=sampler))
    assert fine.mean() == pytest.approx(1.0, abs=0.03)
    error = [float(np.sqrt(np.mean((v - 1.0) ** 2))) for v in (coarse, fine)]
    if sampler == "independent":
        assert error[0] / error[1] == pytest.approx(MC_RATIO, rel=RATE_TOLERANCE)
    else:  # at least the Monte Carlo rate
        assert error[0] / error[1] >= MC_RATIO * (1 - RATE_TOLERANCE)
    wide = radiance(glass_furnace(64, "N-SF11", tolerance=1.0, sampler=sampler))
    assert np.sqrt(np.mean((wide - 1.0) ** 2)) < error[1]  # more bands ride along


# --- emitters ------------------------------------------------------------------------------


@pytest.mark.parametrize("two_sided, sides", [(False, 1.0), (True, 2.0)])
def test_emitter_power_becomes_radiance_over_its_area(two_sided, sides):
    """A Lambertian emitter of area A radiating Φ watts from each lit side has radiance
    L = Φ/(sides · π · A): here two rectangles of 0.5 × 2 m² share 10 W."""
    rect = {"kind": "rectangle", "normal": [0, 0, 1], "size": [0.5, 2.0], "material": "lamp"}
    scene = path_scene(
        materials=[{"name": "lamp", "diffuse": 0.0, "specular": 0.0, "emission": "cie:A",
                    "power": 10.0, "two_sided": two_sided}],
        objects=[dict(rect, center=[0, 0, 0]), dict(rect, center=[3, 0, 0])],
    )  # fmt: skip
    emission = scene.materials[0].emission
    assert emission.integrate() == pytest.approx(10.0 / (sides * math.pi * 2 * 1.0))


def test_one_sided_emitter_is_dark_from_behind():
    lamp = {"name": "lamp", "diffuse": 0.0, "specular": 0.0, "emission": "constant:1",
            "radiance": BANDS * STEP}  # fmt: skip
    seen = {}
    for facing in (1, -1):
        scene = path_scene(
            camera={"position": [0, 0, 3], "look_at": [0, 0, 0], "resolution": [8, 8]},
            materials=[lamp],
            objects=[{"kind": "rectangle", "normal": [0, 0, facing], "size": [4, 4],
                      "material": "lamp"}],
        )  # fmt: skip
        seen[facing] = radiance(scene)
    np.testing.assert_allclose(seen[1], 1.0, rtol=1e-12)
    np.testing.assert_array_equal(seen[-1], 0.0)


@pytest.mark.parametrize("value", ["-0.5", "nan"])
def test_negative_or_nan_emission_spectrum_is_a_located_error(tmp_path, value):
    (tmp_path / "bad.csv").write_text(f"wavelength_nm,relative\n400,1\n550,{value}\n700,1\n")
    scene = write_scene(tmp_path, material='emission = "bad.csv"')
    done = run_cli("render", scene, "--out", tmp_path / "x.exr", cwd=tmp_path)
    assert done.returncode == 2 and "emission" in done.stderr and "scene.toml" in done.stderr
    assert not (tmp_path / "x.exr").exists()


def sphere_light_over_floor(samples, sampler, resolution=(4, 4)):
    """A sphere of radius r = 0.5 and radiance L at height h = 2 above a Lambertian floor
    of albedo ρ = 0.5, the camera on the floor just below it: E = π L (r/h)² there."""
    return path_scene(
        {"max_depth": 1, "sampler": sampler},
        camera={"position": [0, 0.3, 3], "look_at": [0, 0, 0], "fov": 0.2,
                "resolution": list(resolution), "samples": samples},
        materials=[
            {"name": "floor", "diffuse": 0.5, "specular": 0.0},
            {"name": "lamp", "diffuse": 0.0, "specular": 0.0, "emission": "constant:1",
             "radiance": BANDS * STEP},
        ],
        objects=[
            {"kind": "rectangle", "normal": [0, 1, 0], "up": [0, 0, -1], "size": [10, 10],
             "material": "floor"},
            {"kind": "sphere", "center": [0, 2.0, 0], "radius": 0.5, "material": "lamp"},
        ],
    )  # fmt: skip


@pytest.mark.parametrize("sampler, tolerance", [("sobol", 0.01), ("independent", 0.10)])
def test_sphere_light_irradiance_is_analytic(sampler, tolerance):
    """The floor's radiance below the sphere is ρ L (r/h)² (next-event samples on the
    sphere's area and BSDF samples, combined by MIS). The tolerances are 3σ or more of the
    16-pixel mean at 256 samples: sobol 0.1 % (8 seeds); independent 3.0 % (40 seeds,
    mean −0.07 %; 2.4 % with the counters before depth got its own field)."""
    result = render(sphere_light_over_floor(256, sampler), ("spectral",), keep_spectra=True,
                    progress=False)  # fmt: skip
    assert (result.object_id == 0).all()  # the floor just below the lamp
    assert result.spectra.mean() == pytest.approx(0.5 * (0.5 / 2.0) ** 2, rel=tolerance)


def test_sobol_points_cut_the_direct_lights_noise_below_monte_carlos():
    """At 64 samples per pixel, stratified light points and BSDF directions (sobol) leave
    well under half the error of independent numbers (measured: a fifth) about the same
    analytic mean (to 3σ of the 4096-sample mean: independent's σ is about 3 %)."""
    expected = 0.5 * (0.5 / 2.0) ** 2
    error = {}
    for sampler, tolerance in (("independent", 0.10), ("sobol", 0.02)):
        values = radiance(sphere_light_over_floor(64, sampler, (8, 8)))
        error[sampler] = float(np.sqrt(np.mean((values - expected) ** 2)))
        assert values.mean() == pytest.approx(expected, rel=tolerance)
    assert error["sobol"] < 0.5 * error["independent"]

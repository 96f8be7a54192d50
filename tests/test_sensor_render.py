"""The sensor as the film's exit: the camera's channel in every integrator, its
outputs and the command line; saturation reported with a suggested exposure, the camera
files' headers."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    SENSOR_SCENE_BODY,
    luther_csv,
    sensor_scene_file,
    sensor_scene_text,
    sensor_shot,
)

from spectral.colorimetry.observer import xyz_weights
from spectral.renderer import film
from spectral.renderer.progressive import render_progressive
from spectral.renderer.render import render
from spectral.scene.loader import load_scene
from spectral.sensor.capture import capture

# (scene, integrator it renders with, resolution, samples per pixel)
SCENES = {
    "direct": ("colorchecker", (40, 30), 1),
    "whitted": ("metals", (40, 30), 1),
    "path": ("cornell_box", (16, 16), 2),
}


def _scene(kind: str):
    name, (w, h), spp = SCENES[kind]
    scene = load_scene(name)
    assert scene.settings.integrator == kind
    return scene, scene.camera.with_resolution(w, h).with_samples(spp)


GAINS = np.array([2.0, 3.0, 5.0, 7.0])
"""The test exit's scale per column (so that it is no projection the film has already)."""


def _xyz_exit(scene) -> film.SensorExit:
    """An exit whose 'electrons' are the observer's X, Y, Z and whose photons are Y, each
    times its :data:`GAINS`."""
    m = xyz_weights(scene.grid, scene.settings.observer)
    return film.SensorExit(np.column_stack([m, m[:, 1]]) * GAINS)


@pytest.fixture
def xyz_sensor(monkeypatch):
    """Every render's exit is the CIE 1931 XYZ projection times :data:`GAINS` (the film's
    plumbing alone)."""
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: _xyz_exit(scene))


@pytest.mark.parametrize("kind", sorted(SCENES))
def test_a_sensor_leaves_the_models_images_bit_for_bit(kind, monkeypatch):
    scene, camera = _scene(kind)
    plain = render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    assert plain.photons is None
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: _xyz_exit(scene))
    for models in (("spectral", "rgb"), ("rgb",)):
        seen = render(scene, models, camera=camera, progress=False)
        assert seen.photons.shape == (*camera.resolution[::-1], 4)
        assert tuple(seen.images) == models
        for model in models:
            assert np.array_equal(seen.images[model], plain.images[model]), (kind, model)
        assert np.array_equal(seen.object_id, plain.object_id)


@pytest.mark.parametrize("kind", sorted(SCENES))
def test_the_camera_channel_is_the_spectral_values_through_the_sensor(kind, xyz_sensor):
    scene, camera = _scene(kind)
    for models in (("spectral",), ("rgb",)):
        result = render(scene, models, "fast", "srgb-linear", keep_spectra=True,
                        camera=camera, progress=False)  # fmt: skip
        # The exit is a linear map of each pixel's spectrum (box filter and projection
        # commute): the photons are the kept spectra through the matrix.
        expected = np.asarray(result.spectra, dtype=np.float64) @ _xyz_exit(scene).matrix
        assert np.allclose(result.photons, expected, rtol=2e-6, atol=1e-9 * expected.max())
    # Without kept spectra (the fast paths): the observer's XYZ image itself.
    result = render(scene, ("spectral",), "fast", "xyz", camera=camera, progress=False)
    xyz = result.images["spectral"][..., [0, 1, 2, 1]] * GAINS
    assert np.allclose(result.photons, xyz, rtol=1e-6, atol=1e-7 * xyz.max())


def test_progressive_passes_carry_the_camera_channel(xyz_sensor):
    scene, camera = _scene("path")
    state = render_progressive(scene, ("spectral", "rgb"), "xyz", False, camera.with_samples(4),
                               False, pass_samples=2)  # fmt: skip
    result = state.result
    assert state.passes == 2 and tuple(result.images) == ("spectral", "rgb")
    xyz = result.images["spectral"][..., [0, 1, 2, 1]] * GAINS
    assert xyz.max() > 0
    assert np.allclose(result.photons, xyz, rtol=1e-6, atol=1e-7 * xyz.max())


def test_the_film_applies_the_fall_off_per_pixel(monkeypatch):
    scene, camera = _scene("direct")
    w, h = camera.resolution
    falloff = np.linspace(0.5, 1.0, w * h).reshape(h, w)
    on_axis = _xyz_exit(scene)
    off_axis = film.SensorExit(on_axis.matrix, falloff)
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: on_axis)
    a = render(scene, ("spectral",), camera=camera, progress=False)
    monkeypatch.setattr(film, "sensor_exit", lambda scene, camera=None: off_axis)
    b = render(scene, ("spectral",), camera=camera, progress=False)
    assert np.allclose(b.photons, a.photons * falloff[..., None], rtol=1e-6)


# --- through a real [sensor] ---------------------------------------------------------------

H_PLANCK, C_LIGHT = 6.62607015e-34, 299792458.0


def sensor_scene(tmp_path, integrator="direct", sensitivities=None, cfa="none",
                 exposure_s=0.01, extra_settings=""):  # fmt: skip
    """``tmp_path/INTEGRATOR.toml``: the sensor scene at 32 × 20, by default with a Luther
    camera for CIE 1931 (``cie1931.csv``)."""
    if sensitivities is None:
        sensitivities = luther_csv(tmp_path).name
    path = tmp_path / f"{integrator}.toml"
    text = sensor_scene_text(sensitivities, cfa, exposure_s, (32, 20), integrator=integrator,
                             settings_extra=extra_settings)  # fmt: skip
    path.write_text(text, encoding="utf-8")
    return path


def photons_per_unit_radiance(grid, f_number, exposure_s, pitch_um, qe):
    """Photons per pixel per band per W·sr⁻¹·m⁻²·nm⁻¹, computed here from the definitions:
    E = π L / (4 N²), n = E · A · t · Δλ · λ / (h c), times the QE."""
    area = (pitch_um * 1e-6) ** 2
    wl_m = grid.wavelengths * 1e-9
    energy_j = np.pi / (4 * f_number**2) * area * exposure_s * grid.step
    return energy_j * wl_m / (H_PLANCK * C_LIGHT) * qe


@pytest.mark.parametrize("integrator", ["direct", "path"])
def test_a_cie_1931_sensor_reproduces_the_xyz_render_up_to_the_stated_scale(tmp_path, integrator):
    from spectral.colorimetry.observer import cmfs

    extra = "samples = 2\nmax_depth = 2" if integrator == "path" else ""
    scene = load_scene(sensor_scene(tmp_path, integrator, extra_settings=extra))
    result = render(scene, ("spectral",), "fast", "xyz", camera=scene.camera, progress=False)
    xyz = result.images["spectral"].astype(np.float64)
    assert xyz[..., 1].max() > 0
    grid = scene.grid
    sensor = scene.sensor
    bars = cmfs(grid, "cie1931")
    # The loader divides the curves by their largest sample: s_c = (cmf_c / λ) / peak.
    peak = (bars / grid.wavelengths[:, None]).max()
    k = photons_per_unit_radiance(grid, 8.0, 0.01, sensor.pixel_pitch_um, sensor.quantum_efficiency)
    # electrons_c = Σ L · k(λ) · cmf_c / (λ peak) and k(λ) ∝ λ: = K · Σ L cmf_c, and the
    # render's XYZ = Σ L cmf_c / Σ ȳ, so electrons = XYZ · K · Σ ȳ.
    scale = (k / grid.wavelengths)[0] / peak * bars[:, 1].sum()
    assert np.allclose(k / grid.wavelengths, (k / grid.wavelengths)[0], rtol=1e-12)
    electrons = result.photons[..., :3]
    assert np.allclose(electrons, xyz * scale, rtol=2e-6, atol=1e-6 * scale * xyz.max())


def test_render_writes_the_camera_files_with_the_sensor_in_their_headers(tmp_path, cli):
    from spectral.io.camera import sensor_attributes
    from spectral.io.exr import read_exr, read_exr_channels
    from spectral.sensor.optics import electron_matrix, incident_photon_weights

    path = sensor_scene(tmp_path, cfa="RGGB")
    out = tmp_path / "shot.exr"
    done = cli("render", path, "--out", out, "--spectral-exr", tmp_path / "shot.spectrum.exr",
               "--seed", "7", "--quiet")  # fmt: skip
    assert done.returncode == 0, done.stderr
    scene = load_scene(path)
    raw, attributes = read_exr_channels(tmp_path / "shot.raw.exr")
    assert set(raw) == {"RGGB", "objectId"}
    assert raw["RGGB"].shape == (20, 32)
    # Every sensor attribute round-trips exactly (numbers as their repr).
    from spectral.sensor.capture import Capture

    stub = Capture(*[None] * 4, seed=7, noise=True, white_balance=None, colour_matrix=None,
                   fit="", scale=1.0)  # fmt: skip
    stub_result = type("R", (), {"scene": scene, "camera": scene.camera})()
    expected = sensor_attributes(stub_result, stub)
    assert {k: attributes[k] for k in expected} == expected
    assert attributes["sensorCfa"] == "RGGB" and attributes["sensorNoise"] == "on"
    assert float(attributes["cameraFNumber"]) == 8.0 and attributes["sensorSeed"] == "7"
    # photons.R/G/B are the radiance through the electron matrix, photons.total the
    # incident photons, of the same pixels.
    photons, p_attributes = read_exr_channels(tmp_path / "shot.photons.exr")
    assert "expected photo-electrons" in p_attributes["spectralUnits"]
    cube = read_exr(tmp_path / "shot.spectrum.exr").spectra.astype(np.float64)
    m = electron_matrix(scene.grid, scene.camera.optics, scene.sensor)
    for i, c in enumerate("RGB"):
        want = cube @ m[:, i]
        assert np.allclose(photons[f"photons.{c}"], want, rtol=1e-5, atol=1e-6 * want.max())
    total = cube @ incident_photon_weights(scene.grid, scene.camera.optics, scene.sensor)
    assert np.allclose(photons["photons.total"], total, rtol=1e-5, atol=1e-6 * total.max())
    assert (photons["photons.total"] >= photons["photons.G"]).all()  # QE ≤ 1, curves ≤ 1
    camera = read_exr(tmp_path / "shot.camera.exr")
    assert camera.rgb.shape == (20, 32, 3) and camera.attributes["spectralModel"] == "camera"


def test_the_same_seed_gives_the_same_raw_and_another_seed_another(tmp_path):
    from spectral.sensor.capture import capture

    scene = load_scene(sensor_scene(tmp_path, cfa="RGGB"))
    result = render(scene, ("spectral",), camera=scene.camera, progress=False)
    a, b = capture(result, seed=3), capture(result, seed=3)
    c = capture(result, seed=4)
    quiet = capture(result, noise=False)
    assert np.array_equal(a.raw_dn, b.raw_dn)
    assert not np.array_equal(a.raw_dn, c.raw_dn)
    # Shot noise is a few electrons on these counts: the noisy raws scatter about the
    # noise-free one, which the seed does not change.
    assert np.array_equal(quiet.raw_dn, capture(result, noise=False, seed=9).raw_dn)
    assert 0 < np.abs(a.raw_dn - quiet.raw_dn).mean() < 0.2 * quiet.raw_dn.mean()


def test_a_luther_camera_sees_what_the_eye_sees_and_compare_says_so(tmp_path, cli):
    path = sensor_scene(tmp_path, cfa="none", exposure_s=1.0)  # ~10⁴ e: fine quantisation
    out = tmp_path / "eye.exr"
    done = cli("render", path, "--out", out, "--model", "both", "--noise", "off")
    assert done.returncode == 0, done.stderr
    assert "ΔE 2000 camera vs eye (spectral model) over" in done.stdout
    compared = cli("compare", tmp_path / "eye.spectral-model.exr", tmp_path / "eye.camera.exr",
                   "--json")  # fmt: skip
    assert compared.returncode == 0, compared.stderr
    import json

    report = json.loads(compared.stdout)
    assert report["regions"] and report["stats"]["count"] > 0
    # x̄ȳz̄ curves fit XYZ exactly (a least-squares matrix of a Luther camera is exact):
    # only the rounding to whole DN remains (10³–10⁴ e on these objects).
    assert report["stats"]["mean"] < 0.05 and report["stats"]["max"] < 0.25


def test_a_real_camera_differs_from_the_eye(tmp_path, cli):
    path = sensor_scene(tmp_path, sensitivities="Nikon D810", cfa="none", exposure_s=1.0)
    done = cli("render", path, "--out", tmp_path / "d810.exr", "--noise", "off")
    assert done.returncode == 0, done.stderr
    compared = cli("compare", tmp_path / "d810.exr", tmp_path / "d810.camera.exr", "--json")
    import json

    stats = json.loads(compared.stdout)["stats"]
    assert 0.1 < stats["mean"] < 10  # metameric error of a real camera: not zero, not wild


def test_sensor_shortcut_and_its_bad_input_end_to_end(tmp_path, cli):
    path = sensor_scene(tmp_path)
    out = tmp_path / "x.exr"
    bad = cli("render", path, "--out", out, "--sensor", "Nikn D810")
    assert bad.returncode == 2
    assert "--sensor: unknown camera 'Nikn D810'" in bad.stderr and "Nikon D810" in bad.stderr
    for option, value in (("--f-number", "0"), ("--exposure-time", "-1")):
        bad = cli("render", path, "--out", out, option, value)
        assert bad.returncode == 2 and option in bad.stderr, bad.stderr
    plain = sensor_scene(tmp_path).read_text().split("[sensor]")[0] + "\n" + SENSOR_SCENE_BODY
    no_sensor = tmp_path / "plain.toml"
    no_sensor.write_text(plain.replace("f_number = 8\n", ""), encoding="utf-8")
    bad = cli("render", no_sensor, "--out", out, "--noise", "off")
    assert bad.returncode == 2 and "--noise" in bad.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["cie1931.csv", "direct.toml", "plain.toml"]
    )
    good = cli("render", no_sensor, "--out", out, "--sensor", "Nikon D810", "--quiet")
    assert good.returncode == 0, good.stderr
    assert {"x.exr", "x.raw.exr", "x.photons.exr", "x.camera.exr"} <= {
        p.name for p in tmp_path.iterdir()
    }


# --- saturation reported, exposure suggested ----------------------------------------------------


def test_saturation_is_counted_with_an_exposure_that_avoids_it(tmp_path, cli):
    from spectral.io.exr import read_exr_channels
    from spectral.sensor.raw import mosaic

    # The default sensor (30 000 e⁻) at 30 s on this scene (~10⁴ e⁻ a second on the
    # plane): the plane and spheres saturate.
    path = sensor_scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", sensor_extra="",
                      exposure_s=30.0)  # fmt: skip
    result, got = sensor_shot(path)
    assert got.saturated_share > 0.5
    sensor = result.scene.sensor
    mean = mosaic(got.expected_e, "RGGB") + sensor.dark_current_e_per_s * 30.0
    want = 30.0 * sensor.saturation_e / np.percentile(mean, 99.9)
    assert want * 0.9 <= got.suggested_exposure_s <= want  # two digits, rounded down
    # Saturated pixels are white after the pipeline (highlight clipping): the plane is.
    from scipy.ndimage import minimum_filter

    # (away from edges: the demosaic reads 5 × 5 neighbourhoods)
    dimmest = minimum_filter(got.expected_e.min(axis=-1), size=5, mode="constant")
    plane = (result.object_id == 2) & (dimmest > 2 * sensor.saturation_e)
    assert plane.sum() > 20
    xyz = got.processed[plane] @ np.linalg.inv(result.space.matrix_from_xyz).T
    white = xyz.sum(axis=1)
    xy = xyz[:, :2] / white[:, None]
    np.testing.assert_allclose(xy, [[0.3127, 0.3290]] * len(xy), atol=0.01)  # D65's
    # At the suggested exposure nearly nothing saturates.
    slow = sensor_scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", sensor_extra="",
                      exposure_s=got.suggested_exposure_s, name="slow")  # fmt: skip
    _, fixed = sensor_shot(slow)
    assert fixed.saturated_share <= 0.002 and fixed.suggested_exposure_s is None
    # The command line says so, and the camera files carry the share.
    out = tmp_path / "hot.exr"
    done = cli("render", path, "--out", out, "--noise", "off", "--quiet")
    assert done.returncode == 0, done.stderr
    assert f"{got.saturated_share:.1%} of the raw samples are saturated" in done.stderr
    assert f"--exposure-time {got.suggested_exposure_s:.2g}" in done.stderr
    _, header = read_exr_channels(tmp_path / "hot.camera.exr")
    assert float(header["sensorSaturatedShare"]) == got.saturated_share
    assert float(header["sensorSuggestedExposureS"]) == got.suggested_exposure_s


def test_the_camera_example_scene_renders_without_saturating():
    scene = load_scene("colorchecker_camera")
    assert scene.sensor is not None and scene.settings.shading == "classic"
    camera = scene.camera.with_resolution(64, 48)
    result = render(scene, ("spectral",), camera=camera, progress=False)
    got = capture(result, noise=False)
    assert got.saturated_share == 0.0
    # bright enough to be well exposed: the brightest sample above a third of saturation
    assert got.expected_e.max() > scene.sensor.saturation_e / 3


def test_render_memory_counts_the_sensor():
    from spectral.renderer.render import SENSOR_CAPTURE_BYTES_PER_PIXEL, render_memory

    plain = render_memory(1920, 1080, 61, ("spectral",))
    camera = render_memory(1920, 1080, 61, ("spectral",), sensor=True)
    pixels = 1920 * 1080
    assert camera.arrays - plain.arrays == 16 * pixels  # the film's e⁻ r, g, b and photons
    assert camera.saving - plain.saving == SENSOR_CAPTURE_BYTES_PER_PIXEL * pixels
    assert 300e6 < SENSOR_CAPTURE_BYTES_PER_PIXEL * pixels < 500e6


# --- the command line and the camera files' headers ------------------------------------------


def test_spectra_list_names_the_cameras_with_their_source(cli):
    from spectral.sensor.sensitivities import camera_names

    done = cli("spectra", "list")
    assert done.returncode == 0, done.stderr
    listed = done.stdout.split("cameras:")[1]
    for name in camera_names():
        assert f"\n  {name}  (" in listed, name
    assert "  Nikon_D810  (github.com/wetadigital/physlight data/camera/Nikon_D810" in listed
    assert "Sigma SDMerill (NPL)  (colour-science" in listed


def test_sensor_takes_the_scenes_extrapolation_and_says_it_once(tmp_path, cli):
    out = tmp_path / "sigma.exr"
    # The Sigma's data ends at 680 nm; the grid runs to 700.
    strict = sensor_scene_file(tmp_path, name="strict")
    bad = cli("render", strict, "--out", out, "--sensor", "Sigma SDMerill (NPL)")
    assert bad.returncode == 2
    assert "data covers 400–680 nm" in bad.stderr
    assert '[settings] extrapolate = "hold"' in bad.stderr
    assert "--extrapolate" not in bad.stderr  # render has no such option
    held = sensor_scene_file(tmp_path, name="held", settings_extra='extrapolate = "hold"')
    good = cli("render", held, "--out", out, "--sensor", "Sigma SDMerill (NPL)", "--quiet")
    assert good.returncode == 0, good.stderr
    typo = cli("render", held, "--out", out, "--sensor", "Nikn D810")
    assert typo.returncode == 2 and typo.stderr.count("--sensor") == 1, typo.stderr
    assert "--sensor: unknown camera 'Nikn D810'" in typo.stderr
    plain = tmp_path / "plain.toml"
    plain.write_text(held.read_text().split("[sensor]")[0], encoding="utf-8")
    one = cli("render", plain, "--out", out, "--noise-seed", "3")
    assert one.returncode == 2 and "--noise-seed applies to a camera sensor" in one.stderr


def test_the_raw_header_carries_the_scene_files_numbers(tmp_path, cli):
    from spectral.io.exr import read_exr_channels

    sensor = ("quantum_efficiency = 0.6\npixel_pitch_um = 3.5\nfull_well_e = 40000\n"
              "read_noise_e = 1.5\ndark_current_e_per_s = 0.25\nadc_bits = 12\niso = 200\n"
              "black_level_dn = 128")  # fmt: skip
    path = sensor_scene_file(tmp_path, sensitivities="Nikon D810", cfa="GRBG", exposure_s=0.5,
                      sensor_extra=sensor, camera_extra="cos4 = true")  # fmt: skip
    done = cli("render", path, "--out", tmp_path / "h.exr", "--seed", "11", "--quiet")
    assert done.returncode == 0, done.stderr
    _, header = read_exr_channels(tmp_path / "h.raw.exr")
    numbers = {"sensorQuantumEfficiency": 0.6, "sensorPixelPitchUm": 3.5,
               "sensorFullWellE": 40000.0, "sensorReadNoiseE": 1.5,
               "sensorDarkCurrentEPerS": 0.25, "sensorBlackLevelDn": 128.0,
               "cameraFNumber": 8.0, "cameraExposureS": 0.5,
               "sensorGainEPerDn": 40000 / 4095 / 2}  # ISO 200: half ISO 100's gain  # fmt: skip
    assert {k: float(header[k]) for k in numbers} == numbers
    assert header["sensorAdcBits"] == 12 and header["sensorCfa"] == "GRBG"
    assert header["sensorCamera"] == "Nikon_D810" and header["cameraCos4"] == "on"
    assert header["sensorSeed"] == "11" and header["sensorNoise"] == "on"
    assert header["sensorSensitivitiesSource"].startswith("Source: github.com/wetadigital")


def test_noise_seed_draws_other_noise_on_the_same_render(tmp_path, cli):
    from spectral.io.exr import read_exr_channels

    path = sensor_scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", exposure_s=0.05,
                      sensor_extra="")  # fmt: skip
    raws = {}
    for tag, noise_seed in (("seed", None), ("same", "5"), ("other", "6")):
        extra = () if noise_seed is None else ("--noise-seed", noise_seed)
        done = cli("render", path, "--out", tmp_path / f"{tag}.exr", "--seed", "5", "--quiet",
                   *extra)  # fmt: skip
        assert done.returncode == 0, done.stderr
        raws[tag] = read_exr_channels(tmp_path / f"{tag}.raw.exr")
    assert np.array_equal(raws["seed"][0]["RGGB"], raws["same"][0]["RGGB"])
    assert not np.array_equal(raws["seed"][0]["RGGB"], raws["other"][0]["RGGB"])
    assert raws["other"][1]["sensorSeed"] == "6"
    bad = cli("render", path, "--out", tmp_path / "x.exr", "--noise-seed", "-1")
    assert bad.returncode == 2 and "--noise-seed: seed" in bad.stderr


def test_compare_refuses_the_camera_raw_and_photons_naming_the_camera_image(tmp_path, cli):
    path = sensor_scene_file(tmp_path, cfa="none", exposure_s=0.05, sensor_extra="")
    done = cli("render", path, "--out", tmp_path / "c.exr", "--quiet")
    assert done.returncode == 0, done.stderr
    for kind in ("raw", "photons"):
        bad = cli("compare", tmp_path / "c.exr", tmp_path / f"c.{kind}.exr")
        assert bad.returncode == 2, bad.stdout
        assert f"a camera {kind} file" in bad.stderr
        assert str(tmp_path / "c.camera.exr") in bad.stderr
    good = cli("compare", tmp_path / "c.exr", tmp_path / "c.camera.exr", "--json")
    assert good.returncode == 0, good.stderr


def test_classic_scenes_take_sensor_with_radiance_scale(tmp_path, cli):
    from spectral.io.exr import read_exr_channels

    out = tmp_path / "cc.exr"
    args = ("render", "colorchecker", "--out", out, "--resolution", "32x24", "--quiet")
    bad = cli(*args, "--sensor", "Nikon D810")
    assert bad.returncode == 2 and "give --radiance-scale" in bad.stderr
    good = cli(*args, "--sensor", "Nikon D810", "--radiance-scale", "0.02")
    assert good.returncode == 0, good.stderr
    _, header = read_exr_channels(tmp_path / "cc.raw.exr")
    assert float(header["sensorRadianceScale"]) == 0.02
    physical = cli("render", sensor_scene_file(tmp_path), "--out", out, "--radiance-scale", "0.02")
    assert physical.returncode == 2 and "for the classic flavour" in physical.stderr
    assert cli(*args, "--radiance-scale", "0.02").returncode == 2  # no sensor


def test_render_prints_the_matrix_alone_beside_the_camera_difference(tmp_path, cli):
    path = sensor_scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", sensor_extra="",
                      exposure_s=0.05)  # fmt: skip
    done = cli("render", path, "--out", tmp_path / "m.exr", "--noise", "off")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    first = next(i for i, t in enumerate(lines) if t.startswith("ΔE 2000 camera vs eye (spectral"))
    assert "matrix alone (no mosaic, no noise)" in "".join(lines[first + 1 :])

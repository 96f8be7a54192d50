"""Fixes from the review of the camera model: the lens and the observer in the camera's
balance and fit, ISO 100 and a black level by default, saturation reported and highlights
clipped."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SENSOR_SCENE_BODY

from spectral.renderer.render import render
from spectral.scene.loader import load_scene
from spectral.sensor.capture import capture
from spectral.spectra.spectrum import WavelengthGrid

GRID = WavelengthGrid(400, 700, 10)

SCENE = (
    """
[settings]
grid = {{start = 400, stop = 700, step = 10}}
shading = "physical"
shadows = true
background = "black"
observer = "{observer}"
{settings_extra}

[camera]
position = [0.0, 1.2, 5.0]
look_at = [0.0, 0.5, 0.0]
fov = 40
resolution = [24, 16]
f_number = 8
exposure_s = {exposure_s}
{camera_extra}

[sensor]
sensitivities = "{sensitivities}"
cfa = "{cfa}"
{sensor_extra}
"""
    + SENSOR_SCENE_BODY
)


def luther_csv(tmp_path, observer="cie1931"):
    """Curves x̄/λ, ȳ/λ, z̄/λ of ``observer``: on the photon basis a camera that counts
    what the observer sees (the Luther condition)."""
    from spectral.colorimetry.observer import cmfs

    bars = cmfs(GRID, observer)
    rows = "\n".join(
        f"{w:g},{x / w!r},{y / w!r},{z / w!r}"
        for w, (x, y, z) in zip(GRID.wavelengths, bars, strict=True)
    )
    path = tmp_path / f"{observer}.csv"
    path.write_text(f"# Source: {observer} over λ (a test camera)\nwavelength_nm,r,g,b\n"
                    + rows + "\n", encoding="utf-8")  # fmt: skip
    return path


def scene_file(tmp_path, sensitivities=None, observer="cie1931", cfa="none",
               exposure_s=1.0, camera_extra="", sensor_extra="full_well_e = 1e9\nadc_bits = 32",
               name="scene", settings_extra=""):  # fmt: skip
    if sensitivities is None:
        sensitivities = luther_csv(tmp_path, observer).name
    path = tmp_path / f"{name}.toml"
    path.write_text(SCENE.format(observer=observer, sensitivities=sensitivities, cfa=cfa,
                                 exposure_s=exposure_s, camera_extra=camera_extra,
                                 sensor_extra=sensor_extra, settings_extra=settings_extra),
                    encoding="utf-8")  # fmt: skip
    return path


def shot(path, noise=False, space="srgb-linear"):
    scene = load_scene(path)
    result = render(scene, ("spectral",), "fast", space, camera=scene.camera, progress=False)
    return result, capture(result, noise=noise)


# --- MUST 1: the lens transmittance in the balance and the fit --------------------------


def test_a_white_stays_neutral_behind_a_coloured_lens(tmp_path):
    # An orange "lens" (the ColorChecker orange as a transmittance: 0.05 in the blue,
    # 0.6 in the red): the electrons carry it, so must the balance.
    path = scene_file(tmp_path, camera_extra='lens_transmittance = "colorchecker:orange"')
    result, got = shot(path, space="xyz")
    scene = result.scene
    white = result.object_id == [o.label for o in scene.objects].index("plane 3 (white)")
    eye = result.images["spectral"][white].astype(np.float64)
    lit = eye[:, 1] > 0.5 * eye[:, 1].max()  # not in a sphere's shadow
    assert lit.sum() > 50
    eye, camera = eye[lit], got.processed[white][lit]
    # Behind the lens the camera is no longer a Luther camera (x̄T/λ, …): its white is
    # neutral up to the least-squares matrix's own error on white.
    eye_xy = eye[:, :2] / eye.sum(axis=1, keepdims=True)
    camera_xy = camera[:, :2] / camera.sum(axis=1, keepdims=True)
    np.testing.assert_allclose(camera_xy, eye_xy, atol=0.004)
    # Balanced and fitted without the lens (the old code), the white came out orange.
    ratio = camera.mean(axis=0) / eye.mean(axis=0)
    np.testing.assert_allclose(ratio, ratio[1], rtol=0.03)


# --- MUST 2: the fit against the scene's observer ---------------------------------------


def test_a_luther_camera_for_cie_1964_sees_what_the_1964_observer_sees(tmp_path):
    from spectral.colorimetry.difference import delta_e

    path = scene_file(tmp_path, observer="cie1964")
    result, got = shot(path)
    assert result.scene.settings.observer == "cie1964"
    hit = result.object_id >= 0
    de = delta_e(result.images["spectral"], got.processed, result.space)[hit]
    # Exact but for float rounding (2e-5); fitted against CIE 1931 (the old code) this
    # camera scored a mean ΔE of 0.028 (max 0.089) on these three colours.
    assert de.mean() < 0.002 and de.max() < 0.01, (de.mean(), de.max())


# --- MUST 3: ISO 100 and a black level by default ---------------------------------------


def test_the_default_sensor_is_iso_100_with_a_black_level(tmp_path):
    from spectral.sensor.parameters import (
        Sensor,
        default_black_level_dn,
        gain_from_iso,
        parse_sensor,
    )
    from spectral.sensor.raw import expose
    from spectral.sensor.sensitivities import load_sensitivities

    curves = load_sensitivities("Nikon D810", GRID)
    s = Sensor(curves)
    assert s.gain_e_per_dn == pytest.approx(30000 / 16383, rel=1e-15)
    assert s.black_level_dn == 256.0
    # The well now fills the converter: 29 000 e⁻ is below the top code (at 1 e⁻/DN it
    # clipped at 16 383), and the first to clip is the code at (16383 − 256) · 1.83 e⁻.
    quiet = expose(np.full((2, 2), 29000.0), s, 0.01, seed=1, noise=False)
    assert (quiet < s.white_level_dn).all()
    assert quiet[0, 0] == np.rint((29000 + 0.001) / s.gain_e_per_dn + 256)
    assert s.saturation_e == pytest.approx((16383 - 256) * 30000 / 16383)
    # A dark frame's mean sits at the black level: the read noise is not cut at 0 DN.
    dark = expose(np.zeros((200, 200)), s, 0.01, seed=3)
    signal = (dark - 256.0) * s.gain_e_per_dn
    assert abs(signal.mean() - 0.001) < 5 * math.hypot(2.0, s.gain_e_per_dn / math.sqrt(12)) / 200
    assert dark.min() > 256 - 10  # nothing near code 0
    # The defaults follow the table's well and bits; a given gain or black level wins.
    table = {"sensitivities": "Nikon D810", "adc_bits": 12, "full_well_e": 20000}
    t12 = parse_sensor(table, "s.toml", GRID, "physical", None)
    assert t12.gain_e_per_dn == pytest.approx(gain_from_iso(100, 20000, 12))
    assert t12.black_level_dn == 64.0
    given = parse_sensor({**table, "gain_e_per_dn": 3, "black_level_dn": 10}, "s.toml", GRID,
                         "physical", None)  # fmt: skip
    assert (given.gain_e_per_dn, given.black_level_dn) == (3.0, 10.0)
    assert [default_black_level_dn(b) for b in (1, 5, 6, 8, 12, 14, 16, 32)] == [
        0, 0, 1, 4, 64, 256, 256, 256,
    ]  # fmt: skip


# --- MUST 4 and 5: saturation reported, highlights clipped ------------------------------


def test_highlights_saturated_in_some_channels_come_out_white():
    from spectral.sensor.pipeline import highlight_clip_level, process

    class Stub:
        cfa = "none"
        black_level_dn = 100.0
        gain_e_per_dn = 2.0
        saturation_e = 1000.0  # 500 DN above black

    raw = np.array([[[600.0, 600.0, 600.0],  # every channel at saturation
                     [600.0, 300.0, 200.0]]])  # red saturated only  # fmt: skip
    wb = np.array([2.0, 1.0, 1.5])
    assert highlight_clip_level(Stub(), wb) == 500.0
    assert highlight_clip_level(Stub(), wb, in_electrons=True) == 1000.0
    out = process(raw, Stub(), wb, np.eye(3), "xyz")[0]
    np.testing.assert_allclose(out[0], 500.0)  # white, not (1000, 500, 750): magenta
    np.testing.assert_allclose(out[1], [500.0, 200.0, 150.0])
    free = process(raw, Stub(), wb, np.eye(3), "xyz", clip_highlights=False)[0]
    np.testing.assert_allclose(free[0], [1000.0, 500.0, 750.0])


def test_saturation_is_counted_with_an_exposure_that_avoids_it(tmp_path, cli):
    from spectral.io.exr import read_exr_channels
    from spectral.sensor.raw import mosaic

    # The default sensor (30 000 e⁻) at 30 s on this scene (~10⁴ e⁻ a second on the
    # plane): the plane and spheres saturate.
    path = scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", sensor_extra="",
                      exposure_s=30.0)  # fmt: skip
    result, got = shot(path)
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
    slow = scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", sensor_extra="",
                      exposure_s=got.suggested_exposure_s, name="slow")  # fmt: skip
    _, fixed = shot(slow)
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


# --- SHOULD 7, 8, 10, 14; NIT 19, 23: the command line ---------------------------------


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
    strict = scene_file(tmp_path, name="strict")
    bad = cli("render", strict, "--out", out, "--sensor", "Sigma SDMerill (NPL)")
    assert bad.returncode == 2
    assert "data covers 400–680 nm" in bad.stderr
    assert '[settings] extrapolate = "hold"' in bad.stderr
    assert "--extrapolate" not in bad.stderr  # render has no such option
    held = scene_file(tmp_path, name="held", settings_extra='extrapolate = "hold"')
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
    path = scene_file(tmp_path, sensitivities="Nikon D810", cfa="GRBG", exposure_s=0.5,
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

    path = scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", exposure_s=0.05,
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
    path = scene_file(tmp_path, cfa="none", exposure_s=0.05, sensor_extra="")
    done = cli("render", path, "--out", tmp_path / "c.exr", "--quiet")
    assert done.returncode == 0, done.stderr
    for kind in ("raw", "photons"):
        bad = cli("compare", tmp_path / "c.exr", tmp_path / f"c.{kind}.exr")
        assert bad.returncode == 2, bad.stdout
        assert f"a camera {kind} file" in bad.stderr
        assert str(tmp_path / "c.camera.exr") in bad.stderr
    good = cli("compare", tmp_path / "c.exr", tmp_path / "c.camera.exr", "--json")
    assert good.returncode == 0, good.stderr


# --- SHOULD 9, 11, 15, 16, 17 -------------------------------------------------------------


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
    physical = cli("render", scene_file(tmp_path), "--out", out, "--radiance-scale", "0.02")
    assert physical.returncode == 2 and "for the classic flavour" in physical.stderr
    assert cli(*args, "--radiance-scale", "0.02").returncode == 2  # no sensor


def test_the_camera_example_scene_renders_without_saturating():
    scene = load_scene("colorchecker_camera")
    assert scene.sensor is not None and scene.settings.shading == "classic"
    camera = scene.camera.with_resolution(64, 48)
    result = render(scene, ("spectral",), camera=camera, progress=False)
    got = capture(result, noise=False)
    assert got.saturated_share == 0.0
    # bright enough to be well exposed: the brightest sample above a third of saturation
    assert got.expected_e.max() > scene.sensor.saturation_e / 3


def test_the_matrix_alone_is_the_luther_cameras_exact_answer_through_a_mosaic(tmp_path):
    from spectral.colorimetry.difference import delta_e

    result, got = shot(scene_file(tmp_path, cfa="RGGB"))
    hit = result.object_id >= 0
    eye = result.images["spectral"]
    matrix_only = delta_e(eye, got.matrix_only, result.space)[hit]
    demosaiced = delta_e(eye, got.processed, result.space)[hit]
    assert matrix_only.max() < 0.01  # a Luther camera's matrix is exact
    assert demosaiced.mean() > 10 * matrix_only.mean() + 0.1  # the mosaic's share


def test_render_prints_the_matrix_alone_beside_the_camera_difference(tmp_path, cli):
    path = scene_file(tmp_path, sensitivities="Nikon D810", cfa="RGGB", sensor_extra="",
                      exposure_s=0.05)  # fmt: skip
    done = cli("render", path, "--out", tmp_path / "m.exr", "--noise", "off")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    first = next(i for i, t in enumerate(lines) if t.startswith("ΔE 2000 camera vs eye (spectral"))
    assert "matrix alone (no mosaic, no noise)" in "".join(lines[first + 1 :])


def test_the_cos4_fall_off_is_corrected_in_the_pipeline_and_kept_in_the_raw(tmp_path):
    from spectral.colorimetry.difference import delta_e

    result, got = shot(scene_file(tmp_path, camera_extra="cos4 = true"))
    hit = result.object_id >= 0
    de = delta_e(result.images["spectral"], got.processed, result.space)[hit]
    assert de.mean() < 0.01 and de.max() < 0.05, (de.mean(), de.max())  # was 2.1 mean
    # The raw and the expected electrons keep the fall-off: flat-field them and they are
    # the lens-free render's.
    flat, _ = shot(scene_file(tmp_path, name="flat"))
    h, w = got.expected_e.shape[:2]
    falloff = result.camera.cos4_falloff(w, h)
    assert falloff.min() < 0.9
    np.testing.assert_allclose(got.expected_e, flat.photons[..., :3] * falloff[..., None],
                               rtol=1e-5, atol=1e-3)  # fmt: skip


def test_process_in_bands_is_the_whole_images_processing(tmp_path, monkeypatch):
    from spectral import backend
    from spectral.sensor import capture as capture_module
    from spectral.sensor.pipeline import process

    path = scene_file(tmp_path, sensitivities="Nikon D810", cfa="GBRG", sensor_extra="",
                      exposure_s=0.05, camera_extra="cos4 = true")  # fmt: skip
    scene = load_scene(path)
    camera = scene.camera.with_resolution(40, 136)  # tall: several bands of rows
    result = render(scene, ("spectral",), camera=camera, progress=False)
    monkeypatch.setattr(backend, "tile_threads", lambda: 3)
    got = capture(result, seed=2)

    light_white = got.white_balance[1] / got.white_balance
    whole = process(got.raw_dn, scene.sensor, "scene-light", got.colour_matrix, result.space,
                    light_white=light_white, in_electrons=True,
                    flat_field=camera.cos4_falloff(40, 136))  # fmt: skip
    assert capture_module.BAND_OVERLAP % 2 == 0
    np.testing.assert_allclose(got.processed, whole * got.scale, rtol=1e-12, atol=1e-12)


def test_a_noise_free_raw_through_the_identity_matrix_is_xyz_up_to_the_stated_scale(tmp_path):
    # §3: x̄ȳz̄/λ curves, no noise, an identity matrix (and no balance): the processed
    # image is the XYZ render times electrons per XYZ unit, K · Σȳ (optics' constants).
    from spectral.colorimetry.observer import cmfs
    from spectral.sensor.pipeline import process

    result, got = shot(scene_file(tmp_path), space="xyz")
    scene = result.scene
    sensor = scene.sensor
    bars = cmfs(GRID, "cie1931")
    peak = (bars / GRID.wavelengths[:, None]).max()
    h_planck, c_light = 6.62607015e-34, 299792458.0
    energy_j = math.pi / (4 * 8.0**2) * (sensor.pixel_pitch_um * 1e-6) ** 2 * 1.0 * GRID.step
    per_nm = energy_j * 1e-9 / (h_planck * c_light) * sensor.quantum_efficiency  # × λ(nm)
    scale = per_nm / peak * bars[:, 1].sum()  # electrons per unit of the render's XYZ
    out = process(got.raw_dn, sensor, [1.0, 1.0, 1.0], np.eye(3), "xyz", in_electrons=True)
    dark = sensor.dark_current_e_per_s * 1.0  # 1 s: in every pixel of the raw
    xyz = result.images["spectral"].astype(np.float64) * scale + dark
    # rounding to whole DN (0.23 e⁻ at this sensor's gain) is all that is left
    np.testing.assert_allclose(out, xyz, atol=0.5 * sensor.gain_e_per_dn + 1e-6 * xyz.max())


def test_render_memory_counts_the_sensor():
    from spectral.renderer.render import SENSOR_CAPTURE_BYTES_PER_PIXEL, render_memory

    plain = render_memory(1920, 1080, 61, ("spectral",))
    camera = render_memory(1920, 1080, 61, ("spectral",), sensor=True)
    pixels = 1920 * 1080
    assert camera.arrays - plain.arrays == 16 * pixels  # the film's e⁻ r, g, b and photons
    assert camera.saving - plain.saving == SENSOR_CAPTURE_BYTES_PER_PIXEL * pixels
    assert 300e6 < SENSOR_CAPTURE_BYTES_PER_PIXEL * pixels < 500e6

"""The camera's colour pipeline: demosaic, linearise, white balance, the colour matrix
against colour-science's own fits, and the Nikon 5100 ΔE numbers; through a rendered scene,
the lens and the scene's observer in the balance and fit, cos⁴ flat-fielding, processing in
bands, and highlights clipped to white."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from conftest import sensor_grid, sensor_scene_file, sensor_shot

from spectral.colorimetry.observer import cmfs
from spectral.colorimetry.spaces import colour_space
from spectral.errors import SpectralError
from spectral.renderer.render import render
from spectral.scene.loader import load_scene
from spectral.sensor.capture import capture
from spectral.sensor.characterisation import (
    adaptation_matrix,
    chart_reflectances,
    fit_colour_matrix,
    patch_delta_e,
    training_data,
)
from spectral.sensor.pipeline import (
    camera_white,
    demosaic,
    grey_patch_white,
    linearise,
    process,
    white_balance_multipliers,
)
from spectral.spectra.library import resolve
from spectral.spectra.spectrum import WavelengthGrid

GRID = WavelengthGrid(400, 700, 5)
SENSOR_GRID = sensor_grid()  # the sensor scenes' 10 nm grid
NIKON = "Nikon 5100 (NPL)"


@pytest.fixture(scope="module")
def nikon(colour):
    """The Nikon 5100's curves from colour-science, linearly interpolated onto GRID."""
    data = colour.MSDS_CAMERA_SENSITIVITIES[NIKON]
    return np.stack(
        [np.interp(GRID.wavelengths, data.wavelengths, data.values[:, i]) for i in range(3)], -1
    )


@pytest.fixture(scope="module")
def lights():
    return {name: resolve(f"cie:{name}", GRID) for name in ("D65", "A")}


def _shape(colour):
    return colour.SpectralShape(GRID.start, GRID.stop, GRID.step)


def _colour_training_rgb_xyz(colour, sensitivities, light, chart="ColorChecker N Ohta"):
    """The chart's camera RGB (white = 1) and XYZ (white Y = 1) by colour-science's own
    sd_to_XYZ (Integration), the camera's curves standing in for CMFs: independent of
    the package's sums."""
    shape = _shape(colour)
    wl = shape.wavelengths
    camera = colour.MultiSpectralDistributions(sensitivities, wl)
    observer = colour.MultiSpectralDistributions(cmfs(GRID), wl)
    sd_light = colour.SpectralDistribution(light.values, wl)
    patches = [
        colour.SpectralDistribution(np.interp(wl, sd.wavelengths, sd.values), wl)
        for sd in colour.SDS_COLOURCHECKERS[chart].values()
    ]
    ones = colour.SpectralDistribution(np.ones(len(wl)), wl)

    def tristimulus(bars, sd):
        return colour.sd_to_XYZ(sd, bars, sd_light, method="Integration")

    rgb = np.array([tristimulus(camera, sd) for sd in patches]) / tristimulus(camera, ones)
    xyz = np.array([tristimulus(observer, sd) for sd in patches]) / 100
    return rgb, xyz


# ---- the colour matrix against colour-science ---------------------------------------


def test_least_squares_matrix_is_colour_sciences_cheung_fit(colour, nikon, lights):
    ours = fit_colour_matrix(nikon, GRID, lights["D65"], "least-squares", basis="energy")
    rgb, xyz = _colour_training_rgb_xyz(colour, nikon, lights["D65"])
    theirs = colour.characterisation.matrix_colour_correction(rgb, xyz, method="Cheung 2004")
    np.testing.assert_allclose(ours, theirs, atol=1e-6)


def test_photon_basis_is_the_energy_fit_of_curves_times_wavelength(nikon, lights):
    d65 = lights["D65"]
    photon = fit_colour_matrix(nikon, GRID, d65, basis="photon")
    tilted = nikon * GRID.wavelengths[:, None]
    np.testing.assert_allclose(photon, fit_colour_matrix(tilted, GRID, d65, basis="energy"))
    # and the basis matters: λ tilts the curves (matrix entries move by more than 0.01)
    assert np.abs(photon - fit_colour_matrix(nikon, GRID, d65, basis="energy")).max() > 0.01


def test_idt_matrix_is_colour_sciences_matrix_idt(colour, nikon, lights):
    ours = fit_colour_matrix(nikon, GRID, lights["D65"], "idt", basis="energy")
    # colour-science called directly on the raw curves: green made the highest-peaked
    # channel (× 1.01; white balance cancels any channel scale) so its illuminant
    # normalisation uses green, and its ACES2065-1 output taken to XYZ and adapted to D65.
    shape = _shape(colour)
    curves = nikon * np.array([1.0, 1.01, 1.0])
    camera = colour.characterisation.RGB_CameraSensitivities(
        curves, shape.wavelengths, labels=("r", "g", "b")
    )
    chart = colour.MultiSpectralDistributions(chart_reflectances(GRID).T, shape.wavelengths)
    observer = colour.MultiSpectralDistributions(cmfs(GRID), shape.wavelengths)
    light = colour.SpectralDistribution(lights["D65"].values, shape.wavelengths)
    to_aces, _ = colour.matrix_idt(camera, light, training_data=chart, cmfs=observer)
    aces = colour.RGB_COLOURSPACES["ACES2065-1"]
    d65 = cmfs(GRID).T @ lights["D65"].values
    cat = colour.adaptation.matrix_chromatic_adaptation_VonKries(
        colour.xy_to_XYZ(aces.whitepoint), d65 / d65[1], "CAT02"
    )
    theirs = cat @ aces.matrix_RGB_to_XYZ @ to_aces
    np.testing.assert_allclose(ours, theirs, atol=1e-6)
    # white-preserving: the camera's white lands on D65's white exactly
    np.testing.assert_allclose(ours @ np.ones(3), d65 / d65[1], atol=1e-9)


def test_white_preserving_fit_maps_white_to_the_reference_and_costs_residual(nikon, lights):
    rgb, xyz, ref = training_data(nikon, GRID, lights["D65"])
    free = fit_colour_matrix(nikon, GRID, lights["D65"], "least-squares")
    kept = fit_colour_matrix(nikon, GRID, lights["D65"], "white-preserving")
    np.testing.assert_allclose(kept @ np.ones(3), ref, atol=1e-12)
    assert not np.allclose(free @ np.ones(3), ref, atol=1e-3)  # the free fit misses it
    residual = [np.sum((rgb @ m.T - xyz) ** 2) for m in (free, kept)]
    assert residual[0] < residual[1]  # the constraint costs least-squares residual


def test_adaptation_matrix_maps_the_source_white_to_the_target(lights):
    a = cmfs(GRID).T @ lights["A"].values
    d65 = cmfs(GRID).T @ lights["D65"].values
    np.testing.assert_allclose(adaptation_matrix(a, d65) @ a, d65, rtol=1e-12)
    np.testing.assert_allclose(adaptation_matrix(d65, d65), np.eye(3), atol=1e-12)


# ---- the Nikon 5100 numbers ---------------------------------------------------


@pytest.mark.parametrize(
    ("chart", "d65_mean", "a_mean", "a_max"),
    [
        # colour-science's BabelColor average chart: the 1.0, 3.2 and 8.9
        ("BabelColor Average", 1.0, 3.2, 8.9),
        # the scenes' (Ohta) chart, same convention: measured 0.993, 3.235, 9.250
        ("ColorChecker N Ohta", 0.993, 3.235, 9.250),
    ],
)
def test_nikon_5100_delta_e_under_d65_and_a(nikon, lights, chart, d65_mean, a_mean, a_max):
    # Convention: energy basis (as colour-science sums), plain least squares under D65,
    # the camera white-balanced to each light, the observer's XYZ adapted by CAT02 to
    # D65, ΔE 2000 against D65's white.
    matrix = fit_colour_matrix(nikon, GRID, lights["D65"], chart=chart, basis="energy")
    under_d65 = patch_delta_e(nikon, GRID, lights["D65"], matrix, chart=chart, basis="energy")
    under_a = patch_delta_e(nikon, GRID, lights["A"], matrix, chart=chart, basis="energy")
    tol = 0.15 if chart == "BabelColor Average" else 0.005
    assert under_d65.mean() == pytest.approx(d65_mean, abs=tol)
    assert under_a.mean() == pytest.approx(a_mean, abs=tol)
    assert under_a.max() == pytest.approx(a_max, abs=tol)


def test_cie_1931_camera_needs_no_matrix_beyond_its_white_balance(lights):
    bars = cmfs(GRID)
    for light in lights.values():
        # reference white = the light itself: no adaptation, so the eye is matched exactly
        matrix = fit_colour_matrix(bars, GRID, light, reference_white=light, basis="energy")
        white = bars.T @ light.values
        # balancing divided each channel by the white's X, Y, Z; the matrix puts it back,
        # so balance · matrix is the identity
        np.testing.assert_allclose(matrix @ np.diag(1 / (white / white[1])), np.eye(3), atol=1e-9)
        de = patch_delta_e(bars, GRID, light, matrix, reference_white=light, basis="energy")
        assert de.max() < 1e-6


# ---- white balance --------------------------------------------------------------------


def test_scene_light_white_balance_maps_a_perfect_white_to_equal_channels(nikon, lights):
    for light in lights.values():
        white = camera_white(nikon, light)
        m = white_balance_multipliers(white)
        assert m[1] == 1.0
        np.testing.assert_allclose(white * m, white[1], rtol=1e-12)
    # A is red-heavy: the red multiplier is below D65's, the blue above
    m_a = white_balance_multipliers(camera_white(nikon, lights["A"]))
    m_d65 = white_balance_multipliers(camera_white(nikon, lights["D65"]))
    assert m_a[0] < m_d65[0] and m_a[2] > m_d65[2]


@pytest.mark.parametrize("bad", [[1.0, 0.0, 1.0], [1.0, -2.0, 1.0], [1.0, np.nan, 1.0], [1, 2]])
def test_white_balance_refuses_a_white_without_signal(bad):
    with pytest.raises(SpectralError, match="white camera RGB"):
        white_balance_multipliers(bad)


# ---- demosaic -------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["malvar2004", "bilinear", "menon2007"])
@pytest.mark.parametrize("cfa", ["RGGB", "BGGR", "GRBG", "GBRG"])
def test_demosaic_of_a_flat_field_is_the_flat_field(colour_demosaicing, method, cfa):
    grey = np.full((16, 20), 0.37)
    np.testing.assert_allclose(demosaic(grey, cfa, method), 0.37, rtol=1e-12)
    colour = np.array([0.8, 0.35, 0.1])
    field = colour_demosaicing.mosaicing_CFA_Bayer(np.broadcast_to(colour, (16, 20, 3)), cfa)
    # every pixel, the border too (colour-demosaicing alone gets the border wrong)
    flat = np.broadcast_to(colour, (16, 20, 3))
    np.testing.assert_allclose(demosaic(field, cfa, method), flat, atol=1e-12)
    corner = colour_demosaicing.demosaicing_CFA_Bayer_bilinear(field, cfa)[0, 0]
    assert not np.allclose(corner, colour)


def test_mosaic_demosaic_round_trip_of_a_smooth_image(colour_demosaicing):
    y, x = np.mgrid[0:48, 0:64] / 64.0
    image = np.stack(
        [0.5 + 0.3 * np.sin(2 * x + y), 0.4 + 0.2 * np.cos(3 * y), 0.3 + 0.25 * x * y], -1
    )
    raw = colour_demosaicing.mosaicing_CFA_Bayer(image, "RGGB")
    # the steepest change between neighbouring pixels: a mirrored border can be off by
    # about two of those (it reflects the slope), the inside far less
    slope = max(np.abs(np.diff(image, axis=a)).max() for a in (0, 1))
    inner = (slice(2, -2), slice(2, -2))
    for method, bound in (("malvar2004", 1e-3), ("bilinear", 1e-3), ("menon2007", 5e-3)):
        error = np.abs(demosaic(raw, "RGGB", method) - image)
        assert error[inner].max() < bound, (method, error[inner].max())
        assert error.max() < 2 * slope, (method, error.max(), slope)
    # the image varies by 0.3 across it: the bound is a real interpolation, not a copy
    assert np.ptp(image[..., 0]) > 0.25


def test_malvar_is_colour_demosaicings_malvar(colour_demosaicing):
    rng = np.random.default_rng(4)
    raw = rng.uniform(0, 1000, (10, 14))
    for cfa in ("RGGB", "GBRG"):
        expected = colour_demosaicing.demosaicing_CFA_Bayer_Malvar2004(raw, cfa)
        # equal wherever the 5 × 5 kernels stay inside the image (the border is ours)
        np.testing.assert_allclose(demosaic(raw, cfa)[2:-2, 2:-2], expected[2:-2, 2:-2], rtol=1e-12)


def test_demosaic_none_passes_three_channels_and_refuses_bad_input():
    image = np.arange(24.0).reshape(2, 4, 3)
    assert demosaic(image, "none") is not None
    np.testing.assert_array_equal(demosaic(image, "none"), image)
    with pytest.raises(SpectralError, match=r"expected \(H, W, 3\)"):
        demosaic(np.zeros((4, 4)), "none")
    with pytest.raises(SpectralError, match="colour filter array 'RGBG'"):
        demosaic(np.zeros((4, 4)), "RGBG")
    with pytest.raises(SpectralError, match="did you mean 'malvar2004'"):
        demosaic(np.zeros((4, 4)), "RGGB", "malvar")
    with pytest.raises(SpectralError, match=r"expected \(H, W\)"):
        demosaic(np.zeros((4, 4, 3)), "RGGB")


@pytest.fixture(scope="module")
def colour_demosaicing(colour):
    import colour_demosaicing as module

    return module


# ---- linearise and the whole pipeline -------------------------------------------------


def test_linearise_subtracts_black_and_converts_to_electrons():
    raw = np.array([[64.0, 100.0], [60.0, 1064.0]])
    np.testing.assert_array_equal(linearise(raw, 64), [[0, 36], [-4, 1000]])
    np.testing.assert_array_equal(linearise(raw, 64, 2.5), [[0, 90], [-10, 2500]])
    with pytest.raises(SpectralError, match="gain 0"):
        linearise(raw, 64, 0)
    with pytest.raises(SpectralError, match="black level -1"):
        linearise(raw, -1)


@dataclass
class _Sensor:
    cfa: str = "RGGB"
    black_level_dn: float = 64.0
    gain_e_per_dn: float = 2.0
    saturation_e: float = 1e9


def test_process_turns_a_raw_chart_into_the_observers_colours(colour_demosaicing, nikon, lights):
    # Every patch as a 6×6 block of a noise-free raw under D65 (energy basis), then the
    # pipeline: its output equals the fit's own camera XYZ → sRGB, patch by patch.
    light = lights["D65"]
    rgb, _, _ = training_data(nikon, GRID, light, basis="energy")
    green_white = 800.0  # DN above black for the perfect white
    matrix = fit_colour_matrix(nikon, GRID, light, basis="energy")
    raw_white = camera_white(nikon, light, "energy")
    raw_rgb = rgb * raw_white / raw_white[1] * green_white  # unbalanced, DN
    blocks = np.repeat(np.repeat(raw_rgb.reshape(4, 6, 3), 6, 0), 6, 1)
    raw = colour_demosaicing.mosaicing_CFA_Bayer(blocks, "RGGB") + 64.0
    space = colour_space("srgb-linear")
    out = process(raw, _Sensor(), "scene-light", matrix, space, light_white=raw_white)
    expected = (rgb @ matrix.T) @ space.matrix_from_xyz.T * green_white
    centres = out[3::6, 3::6].reshape(24, 3)  # block centres: demosaic exact inside a block
    np.testing.assert_allclose(centres, expected, rtol=1e-9)
    # patch 22 (neutral 5)
    mask = np.zeros(raw.shape, bool)
    mask[3 * 6 + 1 : 3 * 6 + 5, 3 * 6 + 1 : 3 * 6 + 5] = True
    # grey-patch balance (identity matrix, XYZ "space"): the patch's balanced camera RGB
    # is grey at its green level
    balanced = process(raw, _Sensor(), "grey-patch", np.eye(3), "xyz", grey_mask=mask)
    neutral = grey_patch_white(balanced, mask)
    np.testing.assert_allclose(neutral, neutral[1], rtol=1e-9)
    patch_white = grey_patch_white(demosaic(linearise(raw, 64.0), "RGGB"), mask)
    np.testing.assert_allclose(neutral, patch_white[1], rtol=1e-9)  # green unchanged
    # in electrons: the same image × the gain
    electrons = process(
        raw, _Sensor(), "scene-light", matrix, space, light_white=raw_white, in_electrons=True
    )
    np.testing.assert_allclose(electrons, out * 2.0, rtol=1e-12)


def test_process_refuses_bad_white_balance_and_matrix():
    raw = np.full((4, 4), 100.0)
    for wb, extra, message in [
        ("grey-patch", {}, "expected the patch's mask"),
        ("scene-light", {}, "expected the camera RGB of the light's white"),
        ("grey-world", {}, "white balance 'grey-world'"),
        ([1.0, 0.0, 1.0], {}, "multipliers"),
    ]:
        with pytest.raises(SpectralError, match=message):
            process(raw, _Sensor(), wb, np.eye(3), **extra)
    with pytest.raises(SpectralError, match="3 × 3"):
        process(raw, _Sensor(), [1.0, 1.0, 1.0], np.eye(2))
    with pytest.raises(SpectralError, match="no pixel selected"):
        process(raw, _Sensor(), "grey-patch", np.eye(3), grey_mask=np.zeros((4, 4), bool))


def test_fit_refuses_bad_curves_methods_and_charts(nikon, lights):
    with pytest.raises(SpectralError, match=r"expected \(61, 3\)"):
        fit_colour_matrix(nikon[:, :2], GRID, lights["D65"])
    with pytest.raises(SpectralError, match="≥ 0"):
        fit_colour_matrix(-nikon, GRID, lights["D65"])
    with pytest.raises(SpectralError, match="colour matrix method 'lsq'"):
        fit_colour_matrix(nikon, GRID, lights["D65"], "lsq")
    with pytest.raises(SpectralError, match="ColorChecker chart 'Ohta'"):
        fit_colour_matrix(nikon, GRID, lights["D65"], chart="Ohta")
    with pytest.raises(SpectralError, match="curve basis 'photons'"):
        fit_colour_matrix(nikon, GRID, lights["D65"], basis="photons")
    with pytest.raises(SpectralError, match="grid"):
        fit_colour_matrix(nikon, GRID, resolve("cie:D65", WavelengthGrid(400, 700, 10)))


def test_the_fits_default_basis_is_the_sensors(nikon, lights):
    from spectral.sensor.sensitivities import CURVE_BASIS

    default = fit_colour_matrix(nikon, GRID, lights["D65"])
    np.testing.assert_array_equal(
        default, fit_colour_matrix(nikon, GRID, lights["D65"], basis=CURVE_BASIS)
    )


# ---- the camera experiment ------------------------------------------------------------


def test_camera_experiment_small(tmp_path, nikon, lights):
    import importlib
    import sys

    from conftest import REPO

    sys.path.insert(0, str(REPO / "scripts"))
    try:
        exp = importlib.import_module("exp_camera")
    finally:
        sys.path.remove(str(REPO / "scripts"))
    summary = exp.run(tmp_path, small=True, workers=1, progress=False)
    table = summary["delta_e"]
    # part (a): the Nikon 5100 rows are patch_delta_e's, on the photon basis
    matrix = fit_colour_matrix(nikon, GRID, lights["D65"])
    for light in ("D65", "A"):
        de = patch_delta_e(nikon, GRID, lights[light], matrix)
        row = table[f"{NIKON} | cie:{light} | D65"]
        assert row["mean"] == pytest.approx(de.mean(), rel=1e-9)
        assert row["max"] == pytest.approx(de.max(), rel=1e-9)
    for camera in summary["cameras"]:
        same = table[f"{camera} | cie:D65 | refit"], table[f"{camera} | cie:D65 | D65"]
        assert same[0] == same[1]  # under D65 the re-fit is the D65 fit
        # re-fitting under A helps: the least-squares fit under A is at least as good there
        assert table[f"{camera} | cie:A | refit"]["mean"] < table[f"{camera} | cie:A | D65"]["mean"]
    # part (b): 16 seeds × 128 green pixels; σ's sampling error is ≈ 1/√(2·2048) = 1.6 %
    ratio = np.asarray(summary["snr"]["measured_over_analytic"])
    assert np.all(np.abs(ratio - 1) < 0.05), ratio
    # the analytic SNR approaches the shot limit at high counts, the read floor at low
    snr = summary["snr"]
    assert snr["analytic"][-1] / snr["shot_limit"][-1] > 0.99
    assert snr["analytic"][0] < min(snr["shot_limit"][0], snr["read_floor"][0])
    # part (c): the mosaic costs colour (demosaicing at edges and highlights), and ΔE
    # against the observer grows as the light falls by 8 stops (electrons ÷ 256)
    row = summary["low_light_row"]
    assert row["no_mosaic_delta_e_mean"] < row["noise_free_delta_e_mean"]
    # at stop 0 (thousands of electrons a pixel) shot noise moves the mean ΔE by a fraction
    # of a percent, either way for a given seed; 8 stops down it dominates
    assert row["delta_e_mean"][0] == pytest.approx(row["noise_free_delta_e_mean"], rel=0.02)
    assert row["delta_e_mean"][0] < row["delta_e_mean"][1]
    electrons = row["mean_green_electrons"]
    assert electrons[1] / electrons[0] == pytest.approx(2.0**-8)
    written = {p.name for p in tmp_path.iterdir()}
    expected = {"camera.json", "delta_e.csv", "snr.csv", "camera_delta_e.png", "camera_snr.png"}
    assert expected | {"camera_low_light.png"} <= written


@pytest.mark.parametrize("cfa", ["RGGB", "BGGR", "GRBG", "GBRG"])
def test_demosaic_reads_the_sensors_mosaic_in_its_own_phase(cfa):
    from spectral.sensor.raw import mosaic

    colour = np.array([0.8, 0.35, 0.1])
    flat = np.broadcast_to(colour, (8, 10, 3))
    np.testing.assert_allclose(demosaic(mosaic(flat, cfa), cfa), flat, atol=1e-12)


# --- through a rendered scene: the lens and the observer in the balance and the fit ----------


def test_a_white_stays_neutral_behind_a_coloured_lens(tmp_path):
    # An orange "lens" (the ColorChecker orange as a transmittance: 0.05 in the blue,
    # 0.6 in the red): the electrons carry it, so must the balance.
    path = sensor_scene_file(tmp_path, camera_extra='lens_transmittance = "colorchecker:orange"')
    result, got = sensor_shot(path, space="xyz")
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
    # Balanced and fitted without the lens, the white would come out orange.
    ratio = camera.mean(axis=0) / eye.mean(axis=0)
    np.testing.assert_allclose(ratio, ratio[1], rtol=0.03)


def test_a_luther_camera_for_cie_1964_sees_what_the_1964_observer_sees(tmp_path):
    from spectral.colorimetry.difference import delta_e

    path = sensor_scene_file(tmp_path, observer="cie1964")
    result, got = sensor_shot(path)
    assert result.scene.settings.observer == "cie1964"
    hit = result.object_id >= 0
    de = delta_e(result.images["spectral"], got.processed, result.space)[hit]
    # Exact but for float rounding (2e-5); fitted against CIE 1931 instead, this
    # camera scores a mean ΔE of 0.028 (max 0.089) on these three colours.
    assert de.mean() < 0.002 and de.max() < 0.01, (de.mean(), de.max())


def test_the_matrix_alone_is_the_luther_cameras_exact_answer_through_a_mosaic(tmp_path):
    from spectral.colorimetry.difference import delta_e

    result, got = sensor_shot(sensor_scene_file(tmp_path, cfa="RGGB"))
    hit = result.object_id >= 0
    eye = result.images["spectral"]
    matrix_only = delta_e(eye, got.matrix_only, result.space)[hit]
    demosaiced = delta_e(eye, got.processed, result.space)[hit]
    assert matrix_only.max() < 0.01  # a Luther camera's matrix is exact
    assert demosaiced.mean() > 10 * matrix_only.mean() + 0.1  # the mosaic's share


def test_the_cos4_fall_off_is_corrected_in_the_pipeline_and_kept_in_the_raw(tmp_path):
    from spectral.colorimetry.difference import delta_e

    result, got = sensor_shot(sensor_scene_file(tmp_path, camera_extra="cos4 = true"))
    hit = result.object_id >= 0
    de = delta_e(result.images["spectral"], got.processed, result.space)[hit]
    assert de.mean() < 0.01 and de.max() < 0.05, (de.mean(), de.max())  # 2.1 mean uncorrected
    # The raw and the expected electrons keep the fall-off: flat-field them and they are
    # the lens-free render's.
    flat, _ = sensor_shot(sensor_scene_file(tmp_path, name="flat"))
    h, w = got.expected_e.shape[:2]
    falloff = result.camera.cos4_falloff(w, h)
    assert falloff.min() < 0.9
    np.testing.assert_allclose(got.expected_e, flat.photons[..., :3] * falloff[..., None],
                               rtol=1e-5, atol=1e-3)  # fmt: skip


def test_a_noise_free_raw_through_the_identity_matrix_is_xyz_up_to_the_stated_scale(tmp_path):
    # x̄ȳz̄/λ curves, no noise, an identity matrix (and no balance): the processed
    # image is the XYZ render times electrons per XYZ unit, K · Σȳ (optics' constants).
    from spectral.colorimetry.observer import cmfs
    from spectral.sensor.pipeline import process

    result, got = sensor_shot(sensor_scene_file(tmp_path), space="xyz")
    scene = result.scene
    sensor = scene.sensor
    bars = cmfs(SENSOR_GRID, "cie1931")
    peak = (bars / SENSOR_GRID.wavelengths[:, None]).max()
    h_planck, c_light = 6.62607015e-34, 299792458.0
    energy_j = math.pi / (4 * 8.0**2) * (sensor.pixel_pitch_um * 1e-6) ** 2 * 1.0 * SENSOR_GRID.step
    per_nm = energy_j * 1e-9 / (h_planck * c_light) * sensor.quantum_efficiency  # × λ(nm)
    scale = per_nm / peak * bars[:, 1].sum()  # electrons per unit of the render's XYZ
    out = process(got.raw_dn, sensor, [1.0, 1.0, 1.0], np.eye(3), "xyz", in_electrons=True)
    dark = sensor.dark_current_e_per_s * 1.0  # 1 s: in every pixel of the raw
    xyz = result.images["spectral"].astype(np.float64) * scale + dark
    # rounding to whole DN (0.23 e⁻ at this sensor's gain) is all that is left
    np.testing.assert_allclose(out, xyz, atol=0.5 * sensor.gain_e_per_dn + 1e-6 * xyz.max())


def test_process_in_bands_is_the_whole_images_processing(tmp_path, monkeypatch):
    from spectral import backend
    from spectral.sensor import capture as capture_module
    from spectral.sensor.pipeline import process

    path = sensor_scene_file(tmp_path, sensitivities="Nikon D810", cfa="GBRG", sensor_extra="",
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


# --- highlights saturated in some channels ----------------------------------------------------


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

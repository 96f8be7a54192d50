"""The sensor model library: sensitivities, parameters, optics and photon
counts, the raw exposure with its noise, and the scene file's [sensor] and optics keys.
References are computed here from first principles (scipy.constants h, c, k)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.constants as sc
from conftest import REPO, run_cli, sensor_grid, write_text

from spectral.colorimetry.observer import xyz_weights
from spectral.errors import SpectralError
from spectral.scene.camera import Camera
from spectral.scene.loader import scene_from_dict
from spectral.sensor import (
    CameraOptics,
    Sensor,
    camera_names,
    cfa_channels,
    electron_matrix,
    expose,
    gain_from_iso,
    image_irradiance,
    incident_photon_weights,
    load_sensitivities,
    mosaic,
    photons_per_band,
    sensor_by_name,
)
from spectral.spectra.library import blackbody
from spectral.spectra.spectrum import Quantity, Spectrum, WavelengthGrid

GRID = WavelengthGrid(400, 700, 5)
SENSOR_GRID = sensor_grid()  # the sensor scenes' 10 nm grid
SHIPPED = (
    "Canon_EOS_5D_Mark_II", "Canon_EOS_5D_Mark_III", "Canon_EOS_5D_Mark_IV", "Canon_EOS_R5",
    "Fujifilm_X-T4", "Nikon_D810", "Nikon_D850", "Sony_ILCE-7M3", "Sony_ILCE-7RM3",
)  # fmt: skip


def camera_csv(path: Path, rows: list[tuple], header: str = "wavelength_nm,r,g,b") -> Path:
    body = "\n".join(",".join(repr(float(v)) for v in row) for row in rows)
    return write_text(path, f"# Source: written by the test\n{header}\n{body}\n")


def flat_camera(tmp_path: Path, r=0.5, g=1.0, b=0.25) -> Path:
    return camera_csv(tmp_path / "flat.csv", [(380, r, g, b), (780, r, g, b)])


def analytic_photons(radiance_w, wavelengths_nm, step_nm, f_number, exposure_s, area_m2):
    """Photons per pixel per band: E = π L / (4 N²) on the pixel for t seconds, divided by
    the photon energy h c / λ (λ in metres), times the band width Δλ (nm: L is per nm)."""
    energy = math.pi * radiance_w / (4 * f_number**2) * area_m2 * exposure_s * step_nm
    return energy / (sc.h * sc.c / (wavelengths_nm * 1e-9))


# --- sensitivities ----------------------------------------------------------------------


def test_every_shipped_camera_and_colour_science_entry_loads_with_its_source():
    names = camera_names()
    assert names == [*SHIPPED, "Nikon 5100 (NPL)", "Sigma SDMerill (NPL)"]
    for name in SHIPPED:
        s = load_sensitivities(name, GRID)
        assert s.name == name and s.values.shape == (GRID.count, 3)
        assert s.source.startswith("Source: github.com/wetadigital/physlight")
        assert f'model "{name.split("_", 1)[1].replace("_", " ")}"' in s.source
        first = (REPO / "spectra" / "cameras" / f"{name}.csv").read_text().splitlines()[0]
        assert first == f"# {s.source}"
    nikon = load_sensitivities("nikon 5100 (npl)", GRID)
    assert "MSDS_CAMERA_SENSITIVITIES['Nikon 5100 (NPL)']" in nikon.source


def test_names_ignore_case_and_take_spaces_for_underscores():
    a = load_sensitivities("Canon EOS R5", GRID)
    b = load_sensitivities("canon_eos_r5", GRID)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.name == "Canon_EOS_R5"


def test_curves_are_peak_normalised_over_the_data_and_resampled_linearly(tmp_path, colour):
    # Peak 4 at 550 nm in g: every value is divided by 4; 402.5 nm lies halfway 400–405.
    rows = [(380, 0, 0, 0), (400, 1, 2, 0), (405, 2, 2, 1), (550, 0, 4, 1), (780, 0, 0, 2)]
    s = load_sensitivities(camera_csv(tmp_path / "c.csv", rows), WavelengthGrid(400, 410, 2.5))
    np.testing.assert_allclose(s.values[0], [0.25, 0.5, 0.0])
    np.testing.assert_allclose(s.values[1], [0.375, 0.5, 0.125])
    # the same data from colour-science's camera dataset, resampled as colour aligns it
    nikon = load_sensitivities("Nikon 5100 (NPL)", GRID)
    data = colour.MSDS_CAMERA_SENSITIVITIES["Nikon 5100 (NPL)"]
    at = np.searchsorted(data.wavelengths, GRID.wavelengths)
    np.testing.assert_allclose(nikon.values, data.values[at] / data.values.max(), rtol=1e-12)


def test_a_relative_csv_is_found_in_the_scene_folder(tmp_path):
    flat_camera(tmp_path)
    s = load_sensitivities("flat.csv", GRID, base_dir=tmp_path)
    np.testing.assert_allclose(s.values[0], [0.5, 1.0, 0.25])
    assert s.source == "Source: written by the test"


def test_descending_and_semicolon_tables_and_the_hold_policy(tmp_path):
    down = write_text(tmp_path / "down.csv", "wavelength_nm;r;g;b\n780;1;2;4\n380;1;2;0\n")
    s = load_sensitivities(down, WavelengthGrid(380, 780, 200))
    np.testing.assert_allclose(s.values, [[0.25, 0.5, 0], [0.25, 0.5, 0.5], [0.25, 0.5, 1]])
    # Sigma's data ends at 680 nm: a 400–700 grid needs the end values held
    held = load_sensitivities("Sigma SDMerill (NPL)", GRID, extrapolate="hold")
    np.testing.assert_array_equal(held.values[-4:], np.broadcast_to(held.values[-5], (4, 3)))


# --- photon counts ----------------------------------------------------------------------


@pytest.mark.parametrize("grid", [GRID, WavelengthGrid(400, 700, 1)], ids=["5nm", "1nm"])
def test_flat_radiance_gives_the_analytic_photon_count_per_band_and_in_total(grid):
    optics = CameraOptics(f_number=2.8, exposure_s=0.01)
    area = (3.76e-6) ** 2
    radiance = np.full((2, 3, grid.count), 0.01)  # W·sr⁻¹·m⁻²·nm⁻¹, a uniform patch
    got = photons_per_band(radiance, grid, optics, area)
    want = analytic_photons(0.01, grid.wavelengths, grid.step, 2.8, 0.01, area)
    np.testing.assert_allclose(got, np.broadcast_to(want, got.shape), rtol=1e-9, atol=0)
    sensor = Sensor(load_sensitivities("Canon_EOS_R5", grid), pixel_pitch_um=3.76)
    total = radiance @ incident_photon_weights(grid, optics, sensor)
    np.testing.assert_allclose(total, want.sum(), rtol=1e-9, atol=0)
    # by hand: E = π·0.01/(4·2.8²) = 1.0e-3 W·m⁻²·nm⁻¹, × 1.41e-11 m² × 0.01 s × 300 nm
    # = 4.25e-14 J, / 3.6e-19 J (a 550 nm photon) ≈ 1.2e5 photons
    assert 1.15e5 < want.sum() < 1.25e5
    np.testing.assert_allclose(
        image_irradiance(radiance, grid, optics), math.pi * 0.01 / (4 * 2.8**2), rtol=1e-12
    )


def test_blackbody_radiance_gives_the_photon_radiance_count():
    # Planck's photon radiance 2c/λ⁴ / (exp(hc/λkT) − 1) (photons·s⁻¹·sr⁻¹·m⁻³): no h c / λ
    # division, an independent route to the same count.
    t_k, optics, area = 5000.0, CameraOptics(f_number=8.0, exposure_s=1 / 250), (5e-6) ** 2
    wl = GRID.wavelengths * 1e-9
    photon_radiance = 2 * sc.c / wl**4 / np.expm1(sc.h * sc.c / (wl * sc.k * t_k)) * 1e-9
    want = math.pi * photon_radiance / (4 * 8.0**2) * area * (1 / 250) * GRID.step
    radiance = blackbody(t_k, GRID).values  # W·sr⁻¹·m⁻²·nm⁻¹
    got = photons_per_band(radiance, GRID, optics, area)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)
    assert got.sum() == pytest.approx(want.sum(), rel=1e-9)


# --- the electron matrix ------------------------------------------------------------------


def test_electron_matrix_is_photons_times_qe_times_the_curves(tmp_path):
    rows = [(400 + 10 * i, 0.1 + 0.01 * i, 0.5 - 0.01 * i, 0.02 * i) for i in range(31)]
    curves = load_sensitivities(camera_csv(tmp_path / "c.csv", rows), GRID)
    table = np.array(rows)
    peak = table[:, 1:].max()  # 0.6: b at 700 nm
    sensor = Sensor(curves, quantum_efficiency=0.6, pixel_pitch_um=5.0)
    optics = CameraOptics(f_number=4.0, exposure_s=0.02)
    m = electron_matrix(GRID, optics, sensor)
    photons = analytic_photons(1.0, GRID.wavelengths, 5.0, 4.0, 0.02, 25e-12)
    curve = [np.interp(GRID.wavelengths, table[:, 0], table[:, c]) for c in (1, 2, 3)]
    want = np.stack([photons * 0.6 * s / peak for s in curve], axis=-1)
    np.testing.assert_allclose(m, want, rtol=1e-9)
    # linear in radiance: a·L1 + b·L2 → a·e1 + b·e2
    rng = np.random.default_rng(3)
    l1, l2 = rng.uniform(0, 0.02, (2, 5, GRID.count))
    np.testing.assert_allclose((2 * l1 + 0.5 * l2) @ m, 2 * (l1 @ m) + 0.5 * (l2 @ m), rtol=1e-12)


def test_lens_transmittance_multiplies_each_band(tmp_path):
    sensor = Sensor(load_sensitivities(flat_camera(tmp_path), GRID))
    ramp = Spectrum(GRID, np.linspace(0.2, 0.9, GRID.count), Quantity.REFLECTANCE, "ramp")
    bare = electron_matrix(GRID, CameraOptics(), sensor)
    lens = electron_matrix(GRID, CameraOptics(transmittance=ramp), sensor)
    np.testing.assert_allclose(lens, bare * ramp.values[:, None], rtol=1e-12)


def test_classic_flavour_radiance_scale_enters_the_matrix(tmp_path):
    curves = load_sensitivities(flat_camera(tmp_path), GRID)
    physical = electron_matrix(GRID, CameraOptics(), Sensor(curves))
    classic = electron_matrix(GRID, CameraOptics(), Sensor(curves, radiance_scale=0.03))
    np.testing.assert_allclose(classic, 0.03 * physical, rtol=1e-12)


def test_cie_1931_curves_as_a_camera_give_the_observer_xyz_weights(tmp_path, colour):
    """With photon-basis curves an x̄ȳz̄ camera counts Σ photons·x̄ ∝ Σ L·λ·x̄; the CMFs
    converted to photon basis, x̄(λ)·λ0/λ, give columns proportional to the rendering's
    xyz_weights, with the scale k = π/(4N²)·A·t·Δλ·QE·λ0/(h c)·Σȳ / peak (peak: the
    largest value of the converted data)."""
    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    wl, lam0 = cmf.wavelengths, 555.0
    photon_basis = cmf.values * (lam0 / wl)[:, None]
    rows = [(w, *v) for w, v in zip(wl, photon_basis, strict=True)]
    path = camera_csv(tmp_path / "xyz.csv", rows)
    sensor = Sensor(load_sensitivities(path, GRID), quantum_efficiency=1.0)
    optics = CameraOptics(f_number=2.0, exposure_s=0.1)
    m = electron_matrix(GRID, optics, sensor)
    weights = xyz_weights(GRID, "cie1931")
    sum_ybar = np.interp(GRID.wavelengths, wl, cmf.values[:, 1]).sum()
    peak = photon_basis.max()
    k = math.pi / 16 * 16e-12 * 0.1 * 5.0 * lam0 * 1e-9 / (sc.h * sc.c) * sum_ybar / peak
    np.testing.assert_allclose(m, k * weights, rtol=1e-9)
    # the raw CMFs (energy-basis shapes read as photon basis) weight band λ by λ/λ0 more
    rows = [(w, *v) for w, v in zip(wl, cmf.values, strict=True)]
    raw_path = camera_csv(tmp_path / "raw.csv", rows)
    m_raw = electron_matrix(GRID, optics, Sensor(load_sensitivities(raw_path, GRID), 1.0))
    per_photon = (lam0 / GRID.wavelengths)[:, None]
    k_raw = k * peak / cmf.values.max()
    np.testing.assert_allclose(m_raw * per_photon, k_raw * weights, rtol=1e-9)


def test_cos4_falloff_of_a_perspective_camera():
    fov = 60.0
    optics = CameraOptics(cos4=True)
    cam = Camera(position=(0, 0, 5), look_at=(0, 0, 0), fov_deg=fov, resolution=(8, 6),
                 optics=optics)  # fmt: skip
    f = cam.cos4_falloff(8, 6)
    half = math.tan(math.radians(fov) / 2)
    x = (2 * (np.arange(8) + 0.5) / 8 - 1) * half * 8 / 6
    y = (1 - 2 * (np.arange(6) + 0.5) / 6) * half
    want = 1.0 / (1.0 + x[None, :] ** 2 + y[:, None] ** 2) ** 2
    np.testing.assert_allclose(f, want, rtol=1e-12)
    assert f.shape == (6, 8) and f.max() < 1
    off = Camera(position=(0, 0, 5), look_at=(0, 0, 0), resolution=(8, 6), optics=CameraOptics())
    np.testing.assert_array_equal(off.cos4_falloff(8, 6), np.ones((6, 8)))
    ortho = Camera(kind="orthographic", resolution=(8, 6), optics=optics)
    np.testing.assert_array_equal(ortho.cos4_falloff(8, 6), np.ones((6, 8)))


# --- parameters -------------------------------------------------------------------------


def test_sensor_defaults_and_derived_values():
    s = sensor_by_name("Sony ILCE-7M3", GRID)
    assert (s.quantum_efficiency, s.pixel_pitch_um, s.full_well_e, s.read_noise_e) == (
        0.5,
        4.0,
        30000.0,
        2.0,
    )
    # ISO 100 (the full well at the top code) and a black level of 256 DN by default
    assert (s.dark_current_e_per_s, s.adc_bits, s.gain_e_per_dn, s.black_level_dn) == (
        0.1,
        14,
        30000 / 16383,
        256.0,
    )
    assert s.cfa == "RGGB" and s.radiance_scale is None
    assert s.pixel_area_m2 == pytest.approx(16e-12, rel=1e-15)
    assert s.white_level_dn == 16383.0
    # ISO rule: at ISO 100 the full well fills the ADC range; ISO 400 a quarter of the gain
    assert gain_from_iso(100, 30000, 14) == pytest.approx(30000 / 16383)
    assert gain_from_iso(400, 30000, 14) == pytest.approx(30000 / 16383 / 4)


# --- the scene file -------------------------------------------------------------------------


def physical_scene(sensor: dict | None = None, camera: dict | None = None) -> dict:
    data: dict = {
        "settings": {"shading": "physical"},
        "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1],
                    "irradiance": 1.0}],
        "materials": [{"name": "grey", "diffuse": 0.5, "specular": 0.1}],
        "camera": {"position": [0, 0, 5], **(camera or {})},
    }  # fmt: skip
    if sensor is not None:
        data["sensor"] = sensor
    return data


def test_a_scene_without_sensor_tables_is_unchanged():
    scene = scene_from_dict(physical_scene())
    assert scene.sensor is None and scene.camera.optics is None


def test_sensor_and_optics_tables_are_read(tmp_path):
    flat_camera(tmp_path)
    write_text(tmp_path / "lens.csv", "wavelength_nm,value\n380,0.9\n780,0.8\n")
    scene = scene_from_dict(
        physical_scene(
            {"kind": "camera", "sensitivities": "flat.csv", "quantum_efficiency": 0.7,
             "pixel_pitch_um": 5.9, "full_well_e": 50000, "read_noise_e": 3.5,
             "dark_current_e_per_s": 0.5, "adc_bits": 12, "iso": 200, "black_level_dn": 64,
             "cfa": "bggr"},
            {"f_number": 5.6, "exposure_s": 0.004, "lens_transmittance": "lens.csv",
             "cos4": True},
        ),
        "s.toml",
        tmp_path,
    )  # fmt: skip
    s, o = scene.sensor, scene.camera.optics
    assert (s.quantum_efficiency, s.pixel_pitch_um, s.full_well_e) == (0.7, 5.9, 50000)
    assert (s.read_noise_e, s.dark_current_e_per_s, s.adc_bits, s.black_level_dn) == (
        3.5,
        0.5,
        12,
        64,
    )
    assert s.cfa == "BGGR" and s.gain_e_per_dn == pytest.approx(50000 / 4095 / 2)
    np.testing.assert_allclose(s.sensitivities.values[0], [0.5, 1.0, 0.25])
    assert (o.f_number, o.exposure_s, o.cos4) == (5.6, 0.004, True)
    assert o.transmittance.values[0] == pytest.approx(0.9 - 0.1 * 20 / 400)
    # a [sensor] without optics keys gets the default optics
    default = scene_from_dict(physical_scene({"sensitivities": "Nikon D850"})).camera.optics
    assert (default.f_number, default.exposure_s, default.transmittance) == (4.0, 1 / 60, None)


def test_classic_scene_takes_radiance_scale():
    data = physical_scene({"sensitivities": "Nikon_D810", "radiance_scale": 0.05})
    data["settings"] = {"shading": "classic"}
    del data["lights"][0]["irradiance"]
    assert scene_from_dict(data).sensor.radiance_scale == 0.05


BAD_SENSOR = [
    ({"sensitivities": "Canon EOS R6"}, "key 'sensitivities': unknown camera 'Canon EOS R6' "
     "(did you mean 'Canon EOS R5'"),
    ({}, "key 'sensitivities': is required"),
    ({"sensitivities": "Nikon_D850", "full_well_e": 0}, "key 'full_well_e': expected a capacity"),
    ({"sensitivities": "Nikon_D850", "full_well_e": -5}, "found -5"),
    ({"sensitivities": "Nikon_D850", "adc_bits": 0}, "key 'adc_bits': expected a whole number "
     "of bits from 1 to 32, found 0"),
    ({"sensitivities": "Nikon_D850", "adc_bits": 33}, "from 1 to 32, found 33"),
    ({"sensitivities": "Nikon_D850", "adc_bits": 12.5}, "found 12.5"),
    ({"sensitivities": "Nikon_D850", "read_noise_e": -1}, "key 'read_noise_e': expected a "
     "number >= 0, found -1"),
    ({"sensitivities": "Nikon_D850", "cfa": "RGBW"}, "key 'cfa': expected one of RGGB, BGGR, "
     "GRBG, GBRG, none, found 'RGBW'"),
    ({"sensitivities": "Nikon_D850", "quantum_efficiency": 1.5}, "key 'quantum_efficiency'"),
    ({"sensitivities": "Nikon_D850", "iso": 100, "gain_e_per_dn": 2}, "give only one of"),
    ({"sensitivities": "Nikon_D850", "radiance_scale": 2.0}, "key 'radiance_scale': is for the "
     "classic flavour only"),
    ({"sensitivities": "Nikon_D850", "full_wel_e": 1}, "unknown key 'full_wel_e' (did you mean "
     "'full_well_e'?)"),
    ({"sensitivities": "Nikon_D850", "kind": "eye"}, "key 'kind': expected one of camera"),
    ({"sensitivities": "Nikon_D850", "black_level_dn": 70000}, "key 'black_level_dn'"),
    ({"sensitivities": "Sigma SDMerill (NPL)"}, "data covers 400–680 nm but the grid is "
     "400–700 nm"),
]  # fmt: skip


@pytest.mark.parametrize(("table", "message"), BAD_SENSOR, ids=[m for _, m in BAD_SENSOR])
def test_bad_sensor_tables_are_located_errors(table, message):
    with pytest.raises(SpectralError) as err:
        scene_from_dict(physical_scene(table), "s.toml")
    assert str(err.value).startswith("s.toml: [sensor]: "), str(err.value)
    assert message in str(err.value)


BAD_OPTICS = [
    ({"f_number": 0}, "key 'f_number': expected a number > 0, found 0"),
    ({"f_number": -2.8}, "found -2.8"),
    ({"exposure_s": 0}, "key 'exposure_s': expected a number > 0, found 0"),
    ({"cos4": "yes"}, "key 'cos4': expected true or false"),
    ({"lens_transmittance": "constant:1.5"}, "key 'lens_transmittance'"),
    ({"f_numbr": 2}, "unknown key 'f_numbr' (did you mean 'f_number'?)"),
]


@pytest.mark.parametrize(("camera", "message"), BAD_OPTICS, ids=[m for _, m in BAD_OPTICS])
def test_bad_optics_keys_are_located_errors(camera, message):
    with pytest.raises(SpectralError) as err:
        scene_from_dict(physical_scene({"sensitivities": "Nikon_D850"}, camera), "s.toml")
    assert str(err.value).startswith("s.toml: [camera]: "), str(err.value)
    assert message in str(err.value)


def test_classic_scene_with_a_sensor_needs_radiance_scale():
    data = physical_scene({"sensitivities": "Nikon_D810"})
    data["settings"] = {"shading": "classic"}
    del data["lights"][0]["irradiance"]
    with pytest.raises(SpectralError, match=r"s.toml: \[sensor\]: key 'radiance_scale': is "
                       "required in the classic flavour"):  # fmt: skip
        scene_from_dict(data, "s.toml")


BAD_CSV = [
    ("wavelength_nm,r,g,b\n400,0.1,0.2,0.3\n500,0.1,-0.2,0.3\n700,0,0,0\n",
     "bad.csv:4: column 'g': negative value -0.2"),
    ("wavelength_nm,r,g\n400,0.1,0.2\n700,0.1,0.2\n",
     "bad.csv:2: expected the header 'wavelength_nm,r,g,b', found 'wavelength_nm,r,g' "
     "(missing 'b')"),
    ("wavelength_nm,r,g,b,ir\n400,1,1,1,1\n700,1,1,1,1\n", "(unexpected 'ir')"),
    ("wavelength_nm,b,g,r\n400,1,1,1\n700,1,1,1\n", "(columns out of order)"),
    ("wavelength_nm,r,g,b\n400,1,1,1\n700,1,1\n",
     "bad.csv:4: expected 4 comma-separated values (wavelength_nm,r,g,b), found 3"),
    ("wavelength_nm,r,g,b\n400,1,1,1\n600,1,1,1\n500,1,1,1\n700,1,1,1\n",
     "bad.csv:5: column 'wavelength_nm': wavelengths must increase strictly (500 nm after "
     "600 nm)"),
    ("wavelength_nm,r,g,b\n400,1,x,1\n700,1,1,1\n", "bad.csv:3: expected numbers"),
    ("wavelength_nm,r,g,b\n400,1,nan,1\n700,1,1,1\n", "bad.csv:3: column 'g': NaN"),
    ("wavelength_nm,r,g,b\n450,1,1,1\n700,1,1,1\n", "data covers 450–700 nm but the grid is"),
    ("wavelength_nm,r,g,b\n400,1,0,1\n700,1,0,1\n", "channel 'g' has no response on the grid"),
]  # fmt: skip


@pytest.mark.parametrize(("text", "message"), BAD_CSV, ids=[m for _, m in BAD_CSV])
def test_bad_sensitivity_csvs_name_file_line_and_column(tmp_path, text, message):
    write_text(tmp_path / "bad.csv", "# Source: a test\n" + text)
    with pytest.raises(SpectralError) as err:
        scene_from_dict(physical_scene({"sensitivities": "bad.csv"}), "s.toml", tmp_path)
    said = str(err.value)
    assert said.startswith("s.toml: [sensor]: key 'sensitivities': "), said
    assert message in said


def test_the_command_line_refuses_a_bad_sensor_with_exit_2_and_writes_nothing(tmp_path):
    scene = write_text(
        tmp_path / "s.toml",
        '[settings]\nshading = "physical"\n[camera]\nposition = [0, 0, 5]\nf_number = 0\n'
        '[sensor]\nsensitivities = "Canon EOS R5"\n',
    )
    done = run_cli("render", scene, "--out", tmp_path / "x.exr", "--resolution", "4x3",
                   "--quiet")  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert "[camera]: key 'f_number': expected a number > 0, found 0" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


# --- the raw exposure -----------------------------------------------------------------------

ROWS, COLS = 200, 1000
"""One array of 200 000 pixels of one expectation: as many seeds of one pixel."""


def raw_sensor(tmp_path: Path, **parameters) -> Sensor:
    parameters = {"gain_e_per_dn": 1.0, "black_level_dn": 0.0, **parameters}  # DN = e⁻
    return Sensor(load_sensitivities(flat_camera(tmp_path), GRID), **parameters)


def within(measured: float, expected: float, standard_error: float, k: float = 5.0) -> bool:
    return abs(measured - expected) <= k * standard_error


@pytest.mark.parametrize("cfa", ["RGGB", "BGGR", "GRBG", "GBRG"])
def test_mosaic_keeps_each_pixels_filter_channel(cfa):
    image = np.broadcast_to(np.arange(3.0), (5, 7, 3)) + np.arange(35.0).reshape(5, 7, 1) * 10
    got = mosaic(image, cfa)
    cell = np.array([{"R": 0, "G": 1, "B": 2}[c] for c in cfa]).reshape(2, 2)
    for y in range(5):
        for x in range(7):
            assert got[y, x] == image[y, x, cell[y % 2, x % 2]]
    cd = pytest.importorskip("colour_demosaicing")  # its masks, an independent reading
    masks = cd.masks_CFA_Bayer((5, 7), cfa)
    np.testing.assert_array_equal(got, sum(image[..., c] * masks[c] for c in range(3)))
    np.testing.assert_array_equal(cfa_channels(cfa, 5, 7), np.argmax(np.stack(masks, -1), -1))


def test_mosaic_none_is_the_three_channel_image_and_bad_patterns_fail():
    image = np.random.default_rng(0).uniform(size=(3, 4, 3))
    np.testing.assert_array_equal(mosaic(image, "none"), image)
    with pytest.raises(SpectralError, match="cfa 'RGBW': expected one of RGGB"):
        mosaic(image, "RGBW")
    with pytest.raises(SpectralError, match=r"expected an \(H, W, 3\) image"):
        mosaic(image[..., 0], "RGGB")


def test_low_counts_are_exact_poisson(tmp_path):
    # mean 0.5 electrons, no dark current or read noise, 1 e/DN: P(k) = e^-0.5 0.5^k / k!
    sensor = raw_sensor(tmp_path, read_noise_e=0.0, dark_current_e_per_s=0.0)
    raw = expose(np.full((ROWS, COLS), 0.5), sensor, 0.01, seed=11)
    n = raw.size
    for k in range(4):
        p = math.exp(-0.5) * 0.5**k / math.factorial(k)
        share = float(np.mean(raw == k))
        assert within(share, p, math.sqrt(p * (1 - p) / n)), (k, share, p)
    assert within(raw.mean(), 0.5, math.sqrt(0.5 / n))
    assert within(raw.var(), 0.5, 0.5 * math.sqrt(2 / n) * 1.5)


@pytest.mark.parametrize(
    ("electrons", "gain", "read", "black"),
    [(50.0, 2.0, 3.0, 100.0), (5000.0, 4.0, 5.0, 64.0)],  # both exact Poisson (PTRS)
    ids=["poisson-55", "poisson-5005"],
)
def test_mean_and_variance_of_the_raw_signal(tmp_path, electrons, gain, read, black):
    dark_rate, t = 10.0, 0.5  # 5 dark electrons on average
    sensor = raw_sensor(tmp_path, read_noise_e=read, dark_current_e_per_s=dark_rate,
                        gain_e_per_dn=gain, black_level_dn=black)  # fmt: skip
    raw = expose(np.full((ROWS, COLS), electrons), sensor, t, seed=3)
    mu = electrons + dark_rate * t
    mean = mu / gain + black
    variance = mu / gain**2 + (read / gain) ** 2 + 1 / 12
    n = raw.size
    assert within(raw.mean(), mean, math.sqrt(variance / n)), (raw.mean(), mean)
    assert within(raw.var(), variance, variance * math.sqrt(2 / n)), (raw.var(), variance)
    np.testing.assert_array_equal(raw, np.rint(raw))  # whole DN


def test_quantisation_adds_a_twelfth_of_a_dn_squared(tmp_path):
    # read noise alone at σ = 1 DN: variance 1 + 1/12 (the rounding's), not 1
    sensor = raw_sensor(tmp_path, read_noise_e=10.0, dark_current_e_per_s=0.0,
                        gain_e_per_dn=10.0, black_level_dn=100.0)  # fmt: skip
    raw = expose(np.zeros((ROWS, COLS)), sensor, 1.0, seed=5)
    n = raw.size
    assert within(raw.var(), 1 + 1 / 12, (1 + 1 / 12) * math.sqrt(2 / n))
    assert not within(raw.var(), 1.0, math.sqrt(2 / n))
    steps = np.unique(np.diff(np.unique(raw)))
    np.testing.assert_array_equal(steps, [1.0])  # one DN apart


def test_full_well_and_adc_range_clip(tmp_path):
    sensor = raw_sensor(tmp_path, read_noise_e=0.0, full_well_e=30000.0, adc_bits=16)
    over = np.full((4, 5), 1e6)
    np.testing.assert_array_equal(expose(over, sensor, 0.01, seed=1), 30000.0)
    np.testing.assert_array_equal(expose(np.full((2, 2), 1e300), sensor, 0.01, 1), 30000.0)
    # read noise comes after the well: clipped pixels still scatter around it
    noisy = raw_sensor(tmp_path, read_noise_e=2.0, full_well_e=30000.0, adc_bits=16)
    raw = expose(np.full((ROWS, COLS), 1e6), noisy, 0.01, seed=2)
    assert within(raw.mean(), 30000.0, math.sqrt(4 / raw.size))
    assert within(raw.var(), 4 + 1 / 12, (4 + 1 / 12) * math.sqrt(2 / raw.size))
    # a 12-bit converter tops out at 4095 DN; nothing goes below 0 DN
    small = raw_sensor(tmp_path, adc_bits=12, read_noise_e=5.0)
    top = expose(np.full((3, 3), 20000.0), small, 0.01, seed=1)
    np.testing.assert_array_equal(top, 4095.0)
    dark = expose(np.zeros((ROWS, 10)), small, 0.01, seed=1)
    assert dark.min() == 0.0 and np.mean(dark == 0) > 0.4


def test_noise_off_is_the_rounded_clipped_expectation(tmp_path):
    sensor = raw_sensor(tmp_path, gain_e_per_dn=2.5, black_level_dn=10.0, full_well_e=1000.0,
                        dark_current_e_per_s=4.0)  # fmt: skip
    expected = np.array([[0.0, 2.5 * 3.3, 2.5 * 7.7], [500.0, 999.0, 5000.0]])
    got = expose(expected, sensor, 0.5, seed=1, noise=False)
    mu = np.minimum(expected + 2.0, 1000.0)
    np.testing.assert_array_equal(got, np.rint(mu / 2.5 + 10.0))
    assert got[0, 1] == 14.0 and got[1, 2] == 410.0  # 3.3 + 0.8 + 10 → 14; the well: 400 + 10
    np.testing.assert_array_equal(got, expose(expected, sensor, 0.5, seed=99, noise=False))


def test_seeds_reproduce_and_rows_are_the_same_however_the_image_is_cut(tmp_path):
    sensor = raw_sensor(tmp_path, cfa="none")
    expected = np.random.default_rng(1).uniform(0, 3000, (9, 6, 3))  # means up to 3000 e
    whole = expose(expected, sensor, 0.01, seed=42)
    np.testing.assert_array_equal(whole, expose(expected, sensor, 0.01, seed=42))
    assert np.mean(whole != expose(expected, sensor, 0.01, seed=43)) > 0.5
    top = expose(expected[:4], sensor, 0.01, seed=42)
    bottom = expose(expected[4:], sensor, 0.01, seed=42, first_row=4)
    np.testing.assert_array_equal(np.concatenate([top, bottom]), whole)


def test_bad_exposure_input_is_refused(tmp_path):
    sensor = raw_sensor(tmp_path)
    with pytest.raises(SpectralError, match="finite and not negative"):
        expose(np.array([[-1.0]]), sensor, 0.01, seed=1)
    with pytest.raises(SpectralError, match="expected a number > 0"):
        expose(np.zeros((1, 1)), sensor, 0.0, seed=1)
    with pytest.raises(SpectralError, match="seed -1"):
        expose(np.zeros((1, 1)), sensor, 0.01, seed=-1)


def test_the_default_sensor_is_iso_100_with_a_black_level(tmp_path):
    from spectral.sensor.parameters import (
        Sensor,
        default_black_level_dn,
        gain_from_iso,
        parse_sensor,
    )
    from spectral.sensor.raw import expose
    from spectral.sensor.sensitivities import load_sensitivities

    curves = load_sensitivities("Nikon D810", SENSOR_GRID)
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
    t12 = parse_sensor(table, "s.toml", SENSOR_GRID, "physical", None)
    assert t12.gain_e_per_dn == pytest.approx(gain_from_iso(100, 20000, 12))
    assert t12.black_level_dn == 64.0
    given = parse_sensor({**table, "gain_e_per_dn": 3, "black_level_dn": 10}, "s.toml", SENSOR_GRID,
                         "physical", None)  # fmt: skip
    assert (given.gain_e_per_dn, given.black_level_dn) == (3.0, 10.0)
    assert [default_black_level_dn(b) for b in (1, 5, 6, 8, 12, 14, 16, 32)] == [
        0, 0, 1, 4, 64, 256, 256, 256,
    ]  # fmt: skip

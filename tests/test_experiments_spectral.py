"""Experiments 1, 2 and 6 at their reduced size, each key number checked
against an independent computation straight from colour-science or by hand."""

from __future__ import annotations

import csv
import importlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"
SHAPE = (400, 700, 5)
OBSERVER = "CIE 1931 2 Degree Standard Observer"
H_J_S, C_M_S = 6.62607015e-34, 299792458.0


def script(name: str):
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module(name)


@pytest.fixture(scope="module")
def cs(colour):
    """colour-science objects on the experiments' 400–700 nm, 5 nm shape."""
    shape = colour.SpectralShape(*SHAPE)
    cmfs = colour.MSDS_CMFS[OBSERVER].copy().align(shape)
    srgb = colour.RGB_COLOURSPACES["sRGB"]

    def illuminant(name: str):
        key = {"F2": "FL2", "F7": "FL7", "F11": "FL11"}.get(name, name)
        return colour.SDS_ILLUMINANTS[key].copy().align(shape)

    def sd(values):
        return colour.SpectralDistribution(np.asarray(values), np.arange(400.0, 701.0, 5.0))

    def reflectance_xyz(reflectance, light):
        """CIE 15 colorimetry: perfect diffuser Y = 1 under ``light``."""
        return colour.sd_to_XYZ(reflectance, cmfs, light, method="Integration") / 100

    def lab_under(xyz, light):
        white = reflectance_xyz(sd(np.ones(61)), light)
        return colour.XYZ_to_Lab(xyz, colour.XYZ_to_xy(white))

    return {
        "shape": shape,
        "cmfs": cmfs,
        "srgb": srgb,
        "illuminant": illuminant,
        "sd": sd,
        "reflectance_xyz": reflectance_xyz,
        "lab_under": lab_under,
    }


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# --- experiment 1: illuminant sweep -------------------------------------------------------


def expected_sweep_delta_e(colour, cs, patch: int, light_name: str) -> float:
    """ΔE 2000 spectral vs RGB model for a diffuse patch lit head-on, from colour-science."""
    patch_sd = list(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values())[patch - 1]
    patch_sd = patch_sd.copy().align(cs["shape"])
    light = cs["illuminant"](light_name)
    d65 = cs["illuminant"]("D65")
    to_rgb = np.asarray(cs["srgb"].matrix_XYZ_to_RGB)
    # Spectral model: the light scaled to Y = 1 times the reflectance, projected; that is
    # the reflectance's colour under the light with the perfect diffuser at Y = 1.
    xyz_spectral = cs["reflectance_xyz"](patch_sd, light)
    # RGB model: light RGB (its colour at Y = 1) × patch RGB (its colour under D65,
    # white-balanced so that the perfect white is (1, 1, 1)).
    xyz_light = colour.sd_to_XYZ(light, cs["cmfs"], method="Integration")
    rgb_light = to_rgb @ (xyz_light / xyz_light[1])
    rgb_patch = to_rgb @ cs["reflectance_xyz"](patch_sd, d65)
    rgb_white = to_rgb @ cs["reflectance_xyz"](cs["sd"](np.ones(61)), d65)
    xyz_rgb = np.linalg.solve(to_rgb, rgb_light * rgb_patch / rgb_white)
    white = np.asarray(cs["srgb"].whitepoint)
    lab_a = colour.XYZ_to_Lab(xyz_spectral, white)
    lab_b = colour.XYZ_to_Lab(xyz_rgb, white)
    return float(colour.delta_E(lab_a, lab_b, method="CIE 2000"))


def test_illuminant_sweep_matches_colour_science(tmp_path, colour, cs):
    exp = script("exp_illuminant_sweep")
    summary = exp.run(tmp_path, small=True, workers=1, progress=False)
    for name in ("delta_e.csv", "illuminant_sweep.json", "bars.png", "table.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    assert json.loads((tmp_path / "illuminant_sweep.json").read_text())["worst"] == summary["worst"]
    table = summary["delta_e"]
    assert set(table) == {"cie:D65", "cie:A", "cie:F11"}
    # Under the space's own white the two models agree exactly.
    assert max(table["cie:D65"].values()) < 1e-9
    for light, patch in (("A", 18), ("F11", 18), ("A", 7), ("F11", 2), ("A", 22)):
        expected = expected_sweep_delta_e(colour, cs, patch, light)
        assert table[f"cie:{light}"][str(patch)] == pytest.approx(expected, rel=1e-6, abs=1e-9)
    worst = summary["worst"]
    all_values = [v for per in table.values() for v in per.values()]
    assert worst["delta_e"] == max(all_values) > 2.0
    rows = read_csv_rows(tmp_path / "delta_e.csv")
    assert len(rows) == 24
    assert float(rows[17]["cie:A"]) == pytest.approx(table["cie:A"]["18"])


def test_illuminant_sweep_on_a_local_dask_cluster(tmp_path, dask_scheduler):
    exp = script("exp_illuminant_sweep")
    local = exp.run(tmp_path / "local", small=True, workers=1, progress=False)
    remote = exp.run(tmp_path / "dask", small=True, scheduler=dask_scheduler, progress=False)
    assert remote["delta_e"] == local["delta_e"]


def test_illuminant_sweep_command_line(tmp_path, capsys):
    exp = script("exp_illuminant_sweep")
    assert exp.main(["--out", str(tmp_path / "cli"), "--small", "--workers", "2"]) == 0
    out = capsys.readouterr().out
    assert "worst: patch" in out and "cie:F11" in out
    assert (tmp_path / "cli" / "bars.png").exists()


# --- experiment 2: metamerism -------------------------------------------------------------


def read_spectrum(path: Path) -> np.ndarray:
    rows = read_csv_rows(path)
    wl = [float(r["wavelength_nm"]) for r in rows]
    assert wl == list(np.arange(400.0, 701.0, 5.0))
    return np.array([float(r["reflectance"]) for r in rows])


def test_metameric_pair_matches_under_d65_and_not_under_a(tmp_path, colour, cs):
    exp = script("exp_metamerism")
    summary = exp.run(tmp_path, small=True, workers=1, progress=False)
    for name in ("R1.csv", "R2.csv", "metamerism.csv", "metamerism.json", "metamerism.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    r1, r2 = read_spectrum(tmp_path / "R1.csv"), read_spectrum(tmp_path / "R2.csv")
    assert r2.min() >= 0 and r2.max() <= 1
    assert np.abs(r2 - r1).max() > 0.05  # really a different spectrum

    # Independently: colour-science colorimetry of the two files under D65, A and F11.
    lab = {}
    for light in ("D65", "A", "F11"):
        ill = cs["illuminant"](light)
        lab[light] = [
            cs["lab_under"](cs["reflectance_xyz"](cs["sd"](r), ill), ill) for r in (r1, r2)
        ]
    de = {k: float(colour.delta_E(a, b, method="CIE 2000")) for k, (a, b) in lab.items()}
    assert de["D65"] < 0.5
    assert de["A"] > 2.0
    assert de["F11"] > 2.0
    lights = summary["lights"]
    for light in ("D65", "A", "F11"):
        assert lights[f"cie:{light}"]["delta_e2000"] == pytest.approx(de[light], abs=1e-6)
    # The index, straight from colour-science's XYZ (reference D65, test A).
    d65, a = cs["illuminant"]("D65"), cs["illuminant"]("A")
    xyz = {(k, i): cs["reflectance_xyz"](cs["sd"](r), ill)
           for k, ill in (("D65", d65), ("A", a)) for i, r in enumerate((r1, r2))}  # fmt: skip
    white_a = colour.XYZ_to_xy(cs["reflectance_xyz"](cs["sd"](np.ones(61)), a))
    index = colour.difference.XYZ_to_metamerism_index(
        xyz["A", 1], xyz["A", 0], xyz["D65", 1], xyz["D65", 0],
        correction="Multiplicative", method="CIE 2000", illuminant=white_a,
    )  # fmt: skip
    assert lights["cie:A"]["metamerism_index"] == pytest.approx(float(index), abs=1e-6)
    # Rendered: the spectral model sees the mismatch, the RGB model cannot.
    assert lights["cie:D65"]["render_delta_e_spectral"] < 0.5
    assert lights["cie:A"]["render_delta_e_spectral"] > 2.0
    for light in ("D65", "A", "F11"):
        assert lights[f"cie:{light}"]["render_delta_e_rgb"] < 1e-6


# --- experiment 6: photon budget ----------------------------------------------------------


def test_photon_budget_of_the_lights_and_the_centre_pixel(tmp_path, colour, cs):
    exp = script("exp_photon_budget")
    summary = exp.run(tmp_path, small=True, progress=False)
    for name in ("lights.csv", "centre_row.csv", "photon_budget.json", "photon_budget.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    mono = summary["lights_at_1w"]["mono:555"]
    assert mono["photon_flux_per_s"] == pytest.approx(555e-9 / (H_J_S * C_M_S), rel=1e-12)
    assert mono["photon_flux_per_s"] == pytest.approx(2.7939e18, rel=2e-5)
    assert mono["luminous_flux_lm"] == pytest.approx(683.0, rel=1e-9)
    assert len(summary["lights_at_1w"]) == 11

    # The floor pixel under the light: L(λ) = ρ/π · I(λ)/r², I = P/4π · s(λ)/Σ s Δλ, and
    # N = Σ L(λ) Ω A Δλ · λ/(h c), with s the CIE D65 table itself.
    cam, scene = summary["camera"], summary["scene"]
    wl = np.arange(400.0, 701.0, 5.0)
    s = cs["illuminant"]("D65").values
    intensity = scene["power_w"] / (4 * math.pi) * s / (s.sum() * 5.0)  # W·sr⁻¹·nm⁻¹
    radiance = scene["floor_reflectance"] / math.pi * intensity / scene["light_height_m"] ** 2
    n = np.sum(radiance * cam["pixel_sr"] * cam["aperture_m2"] * 5.0 * wl * 1e-9 / (H_J_S * C_M_S))
    centre = summary["photons_per_pixel_per_s"]["centre"]
    assert centre == pytest.approx(n, rel=1e-5)
    assert summary["snr"]["centre"] == pytest.approx(math.sqrt(n), rel=1e-5)


def test_photon_budget_camera_parameters(tmp_path):
    exp = script("exp_photon_budget")
    summary = exp.run(
        tmp_path, small=True, progress=False, light="mono:555", power_w=2.0,
        pixel_sr=1e-8, aperture_m2=1e-4, exposure_s=0.01,
    )  # fmt: skip
    # A 555 nm line: N = Ω A · ρ/π · P/(4π r²) / (h c / 555 nm), by hand.
    n = 1e-8 * 1e-4 * 0.5 / math.pi * 2.0 / (4 * math.pi) * 555e-9 / (H_J_S * C_M_S)
    assert summary["photons_per_pixel_per_s"]["centre"] == pytest.approx(n, rel=1e-5)
    assert summary["snr"]["centre"] == pytest.approx(math.sqrt(n * 0.01), rel=1e-5)
    rows = read_csv_rows(tmp_path / "centre_row.csv")
    middle = rows[len(rows) // 2]
    assert float(middle["x_m"]) == pytest.approx(0.0, abs=1e-12)
    assert float(middle["photons_per_s"]) == pytest.approx(n, rel=1e-5)
    # The floor falls off as cos³θ / r² away from the point under the light.
    x = float(rows[len(rows) // 2 + 4]["x_m"])
    falloff = float(rows[len(rows) // 2 + 4]["photons_per_s"]) / n
    assert falloff == pytest.approx((1 + x * x) ** -1.5, rel=1e-5)


def test_photon_budget_command_line(tmp_path, capsys):
    exp = script("exp_photon_budget")
    out = tmp_path / "cli"
    assert exp.main(["--out", str(out), "--small", "--pixel-sr", "2e-9", "--power-w", "3"]) == 0
    printed = capsys.readouterr().out
    assert "mono:555" in printed and "photons/s at the centre pixel" in printed
    data = json.loads((out / "photon_budget.json").read_text())
    assert data["camera"]["pixel_sr"] == 2e-9 and data["scene"]["power_w"] == 3.0


def test_thin_film_experiment_small(tmp_path, colour):
    """The soap film's colour strips: each spectral-model colour is the projection of
    colour-science's transfer-matrix reflectance under D65, the RGB model's is the film at
    its three channel wavelengths, and the ΔE between them is colour-science's."""
    exp = script("exp_thin_film")
    assert exp.main(["--out", str(tmp_path), "--small", "--quiet"]) == 0
    for name in ("thin_film.csv", "thin_film_grids.csv", "thin_film.json", "thin_film.png"):
        assert (tmp_path / name).stat().st_size > 0
    with open(tmp_path / "thin_film.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    summary = json.loads((tmp_path / "thin_film.json").read_text())
    wavelengths = np.arange(360.0, 831.0)
    cmfs = colour.MSDS_CMFS[OBSERVER].copy().align(colour.SpectralShape(360, 830, 1)).values
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().extrapolate(colour.SpectralShape(300, 830, 1))
    d65 = d65.align(colour.SpectralShape(360, 830, 1)).values
    to_rgb = np.linalg.inv(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ)
    for row in rows[:: max(1, len(rows) // 8)]:
        d = float(row["thickness_nm"])
        r, _ = colour.phenomena.thin_film_tmm([1.0, exp.FILM_INDEX, 1.0], d, wavelengths, 0)
        xyz = (r[:, 0, 0, 0] * d65) @ cmfs / (d65 @ cmfs[:, 1])
        expected = to_rgb @ xyz
        got = [float(row[f"spectral_{c}"]) for c in "rgb"]
        np.testing.assert_allclose(got, expected, atol=2e-4)
        at = np.array(summary["rgb_model_wavelengths_nm"])
        r3, _ = colour.phenomena.thin_film_tmm([1.0, exp.FILM_INDEX, 1.0], d, at, 0)
        rgb = [float(row[f"rgb_{c}"]) for c in "rgb"]
        np.testing.assert_allclose(rgb, r3[:, 0, 0, 0], atol=1e-12)
    assert summary["rgb_model_wavelengths_nm"] == pytest.approx([605, 539, 445], abs=3)
    # the RGB model aliases: visibly off within the first interference order, far off later
    assert summary["models_delta_e"]["first_visible_nm"] < 200
    assert summary["models_delta_e"]["max"] > 10
    # the spectral model itself: 10 nm holds up to films of about 5 µm, 5 nm to about 10
    grids = summary["coarse_grids"]
    assert grids["10nm"]["max_up_to_1500nm"] < 0.5 and grids["5nm"]["max_up_to_1500nm"] < 0.2
    assert 3000 < grids["10nm"]["first_visible_nm"] < grids["5nm"]["first_visible_nm"]
    # the rendered bubble: both models on the same rays, its ΔE over the bubble's pixels
    assert (tmp_path / "thin_film_bubble.png").stat().st_size > 0
    bubble = summary["bubble"]["delta_e"]
    assert bubble["count"] > 0.05 * 96 * 60  # the bubble fills part of the frame
    assert bubble["mean"] > 1 and bubble["max"] > bubble["p95"] >= bubble["median"]

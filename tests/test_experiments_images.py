"""Experiments 3, 4 and 5 and the runner at their reduced size; each key
number is checked against an independent computation from colour-science's data (linear
interpolation, rectangle-rule sums, its sRGB matrix and ΔE 2000) or from the geometry."""

from __future__ import annotations

import csv
import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
SCRIPTS = REPO / "scripts"
OBSERVER = "CIE 1931 2 Degree Standard Observer"


def script(name: str):
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module(name)


# --- independent colorimetry --------------------------------------------------------------


class Colorimetry:
    """Spectra on a grid from colour-science's raw tables (linear interpolation, end values
    held outside the data: numpy's interp), XYZ by Σ cmf·S, linear sRGB by its matrix."""

    def __init__(self, colour, start=400.0, stop=700.0, step=5.0):
        self.colour = colour
        self.wl = np.arange(start, stop + step / 2, step)
        data = colour.MSDS_CMFS[OBSERVER]
        self.cmf = np.stack(
            [np.interp(self.wl, data.wavelengths, data.values[:, i]) for i in range(3)], -1
        )
        srgb = colour.RGB_COLOURSPACES["sRGB"]
        self.to_rgb = np.asarray(srgb.matrix_XYZ_to_RGB)
        self.white_xy = np.asarray(srgb.whitepoint)

    def on_grid(self, sd) -> np.ndarray:
        return np.interp(self.wl, sd.wavelengths, sd.values)

    def illuminant(self, name: str) -> np.ndarray:
        return self.on_grid(self.colour.SDS_ILLUMINANTS[name])

    def patch(self, index: int) -> np.ndarray:
        patches = list(self.colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values())
        return self.on_grid(patches[index - 1])

    def metal(self, symbol: str) -> np.ndarray:
        """Normal-incidence reflectance ((n-1)² + k²)/((n+1)² + k²) from a shipped n, k table."""
        path = REPO / "spectra" / "metals" / f"{symbol}.csv"
        data = np.genfromtxt(path, delimiter=",", skip_header=2)
        n, k = data[:, 1], data[:, 2]
        return np.interp(self.wl, data[:, 0], ((n - 1) ** 2 + k**2) / ((n + 1) ** 2 + k**2))

    def lit_rgb(self, reflectance: np.ndarray, light: np.ndarray) -> np.ndarray:
        """Linear sRGB of R under a light of luminance 1: M · Σcmf·R·E / Σȳ·E."""
        xyz = (reflectance * light) @ self.cmf / (light @ self.cmf[:, 1])
        return self.to_rgb @ xyz

    def rgb_model(self, reflectance: np.ndarray, light: np.ndarray) -> np.ndarray:
        """The RGB model's product: (R's colour under D65, white-balanced) × light colour."""
        d65 = self.illuminant("D65")
        surface = self.lit_rgb(reflectance, d65) / self.lit_rgb(np.ones_like(d65), d65)
        return surface * self.lit_rgb(np.ones_like(light), light)

    def delta_e(self, rgb_a, rgb_b) -> float:
        inv = np.linalg.inv(self.to_rgb)
        lab = [
            self.colour.XYZ_to_Lab(inv @ np.asarray(c, dtype=float), self.white_xy)
            for c in (rgb_a, rgb_b)
        ]
        return float(self.colour.delta_E(lab[0], lab[1], method="CIE 2000"))


# --- experiment 3: wavelength sampling ----------------------------------------------------


@pytest.fixture(scope="module")
def sampling(tmp_path_factory):
    out = tmp_path_factory.mktemp("wavelength_sampling")
    summary = script("exp_wavelength_sampling").run(out, small=True, workers=2, progress=False)
    return out, summary


def sampling_row(summary, illuminant, step, kind="sampling"):
    return next(
        r
        for r in summary["rows"]
        if r["illuminant"] == illuminant and r["kind"] == kind and r["step_nm"] == step
    )


def test_sampling_writes_its_outputs(sampling):
    out, summary = sampling
    for name in ("sampling.csv", "patches.csv", "wavelength_sampling.json"):
        assert (out / name).stat().st_size > 0
    assert (out / "delta_e_vs_step.png").stat().st_size > 1000
    assert json.loads((out / "wavelength_sampling.json").read_text())["steps_nm"] == [1, 5, 20]
    assert summary["full_grid"] == "360:830:1" and summary["full_extrapolate"] == "hold"
    assert summary["data_grid"] == "380:780:1"
    with (out / "sampling.csv").open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    against = {(r["illuminant"], r["kind"]): (r["against"], r["extrapolate"]) for r in rows}
    for ill in ("cie:F11", "cie:D65"):
        assert against[ill, "sampling"] == ("400:700:1", "error")
        assert against[ill, "truncation"] == ("360:830:1", "hold")
        assert against[ill, "truncation_data_range"] == ("380:780:1", "error")
    assert len(rows) == 2 * (3 + 2)


def test_the_1nm_render_against_itself_is_zero(sampling):
    _, summary = sampling
    for ill in ("cie:F11", "cie:D65"):
        row = sampling_row(summary, ill, 1)
        assert row["mean"] == 0.0 and row["max"] == 0.0
        # The per-wavelength reference path gives the fast path's image.
        assert row["fast_vs_reference_path_max"] < 1e-3


def test_coarse_sampling_fails_on_the_spiky_light(sampling):
    _, summary = sampling
    f11_20, f11_5 = sampling_row(summary, "cie:F11", 20), sampling_row(summary, "cie:F11", 5)
    d65_20 = sampling_row(summary, "cie:D65", 20)
    assert f11_5["max"] < 0.5  # the default 5 nm grid is fine even for F11's lines
    assert f11_20["mean"] > 5.0 > d65_20["mean"]  # 20 nm misses F11's lines, not D65
    for ill in ("cie:F11", "cie:D65"):
        full = sampling_row(summary, ill, 1, "truncation")
        data = sampling_row(summary, ill, 1, "truncation_data_range")
        assert (full["wavelengths"], data["wavelengths"]) == (471, 401)
        # 400–700 nm loses little against 360–830 nm (held ends) or 380–780 nm ...
        assert 0.0 < data["max"] < full["max"] < 1.0
        # ... and the CMFs are tiny beyond 380/780 nm: the two references nearly agree.
        assert full["max"] - data["max"] < 0.01
        assert full["fast_vs_reference_path_max"] < 1e-3  # both paths hold the ends alike


def test_flat_grey_under_d65_hardly_changes_with_the_step(sampling, colour):
    _, summary = sampling
    grey = summary["patch_names"].index("flat 0.5")
    de = summary["patches"]["cie:D65"]["delta_e_vs_1nm"]["step 5"][grey]
    assert de < 0.1
    fine, coarse = Colorimetry(colour, step=1.0), Colorimetry(colour, step=5.0)
    expect = fine.delta_e(
        coarse.lit_rgb(np.full(61, 0.5), coarse.illuminant("D65")),
        fine.lit_rgb(np.full(301, 0.5), fine.illuminant("D65")),
    )
    assert de == pytest.approx(expect, abs=1e-6)


@pytest.mark.parametrize("illuminant, name", [("cie:F11", "FL11"), ("cie:D65", "D65")])
@pytest.mark.parametrize("patch", [7, 18, 19])
def test_patch_colours_and_delta_e_match_colour_science(sampling, colour, illuminant, name, patch):
    """A flat-lit pixel of a patch: Σ cmf·E·R / Σ ȳ·E on each grid, straight from the data."""
    _, summary = sampling
    entry = summary["patches"][illuminant]
    ref = Colorimetry(colour, step=1.0)
    ref_rgb = ref.lit_rgb(ref.patch(patch), ref.illuminant(name))
    np.testing.assert_allclose(entry["rgb"]["step 1"][patch - 1], ref_rgb, rtol=0, atol=1e-9)
    for step in summary["steps_nm"]:
        c = Colorimetry(colour, step=float(step))
        rgb = c.lit_rgb(c.patch(patch), c.illuminant(name))
        np.testing.assert_allclose(entry["rgb"][f"step {step}"][patch - 1], rgb, atol=1e-9)
        got = entry["delta_e_vs_1nm"][f"step {step}"][patch - 1]
        assert got == pytest.approx(ref.delta_e(rgb, ref_rgb), abs=1e-6)
    for key, (start, stop) in {
        "truncation_vs_380_780": (380.0, 780.0),
        "truncation_vs_360_830_hold": (360.0, 830.0),
    }.items():
        full = Colorimetry(colour, start, stop, 1.0)  # numpy's interp holds the end values
        full_rgb = full.lit_rgb(full.patch(patch), full.illuminant(name))
        assert entry[key][patch - 1] == pytest.approx(ref.delta_e(ref_rgb, full_rgb), abs=1e-6)


def held_360_830_rgb(colour, reflectance_sd, illuminant_sd, scale=1.0) -> np.ndarray:
    """colour-science's own route: both spectra aligned to 360–830 nm at 1 nm (linear
    interpolation, end values held beyond the data), sd_to_XYZ by integration with the
    perfect diffuser at Y = 100, sRGB by its matrix; ``scale`` multiplies the reflectance."""
    shape = colour.SpectralShape(360, 830, 1)

    def held(sd):
        return sd.copy().align(
            shape,
            interpolator=colour.LinearInterpolator,
            extrapolator=colour.Extrapolator,
            extrapolator_kwargs={"method": "Constant", "left": None, "right": None},
        )

    cmfs = colour.MSDS_CMFS[OBSERVER].copy().align(shape)
    xyz = colour.sd_to_XYZ(
        held(reflectance_sd) * scale, cmfs, held(illuminant_sd), method="Integration"
    )
    return np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_XYZ_to_RGB) @ (xyz / 100)


@pytest.mark.parametrize("illuminant, name", [("cie:F11", "FL11"), ("cie:D65", "D65")])
@pytest.mark.parametrize("patch", [7, 18, 19])
def test_full_range_patch_colours_are_colour_sciences_360_830_with_ends_held(
    sampling, colour, illuminant, name, patch
):
    """The 360–830 nm reference of a patch is sd_to_XYZ on a 360–830 nm shape with the
    reflectance's and the light's end values held (both data stop at 380 or 780 nm)."""
    _, summary = sampling
    entry = summary["patches"][illuminant]
    assert entry["grids"]["full 360-830 hold"] == "360:830:1"
    patch_sd = list(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values())[patch - 1]
    light_sd = colour.SDS_ILLUMINANTS[name]
    assert patch_sd.shape.start == 380 and light_sd.shape.end == 780  # the hold is needed
    expect = held_360_830_rgb(colour, patch_sd, light_sd)
    got = entry["rgb"]["full 360-830 hold"][patch - 1]
    np.testing.assert_allclose(got, expect, rtol=0, atol=1e-9)
    # 380–780 nm is the data's own range: no extrapolation, and not the same colour.
    data = Colorimetry(colour, 380.0, 780.0, 1.0)
    data_rgb = data.lit_rgb(data.patch(patch), data.illuminant(name))
    np.testing.assert_allclose(entry["rgb"]["data 380-780"][patch - 1], data_rgb, atol=1e-9)
    assert np.abs(expect - data_rgb).max() > 1e-6
    assert entry["full_ranges_380_780_vs_360_830"][patch - 1] == pytest.approx(
        Colorimetry(colour).delta_e(data_rgb, expect), abs=1e-6
    )
    ref = Colorimetry(colour, step=1.0)
    ref_rgb = ref.lit_rgb(ref.patch(patch), ref.illuminant(name))
    assert entry["truncation_vs_360_830_hold"][patch - 1] == pytest.approx(
        ref.delta_e(ref_rgb, expect), abs=1e-6
    )


@pytest.mark.parametrize("illuminant, name", [("cie:F11", "FL11"), ("cie:D65", "D65")])
def test_full_range_reference_render_floor_is_colour_sciences_360_830(colour, illuminant, name):
    """The experiment's 360–830 nm reference render (extrapolate = "hold"): every floor
    pixel (ColorChecker neutral 5, no specular, normal +y) is that grey under the light at
    luminance 1 times n·l + 0.15 (the directional light and the ambient 0.15), or, in a
    sphere's shadow, times 0.15 alone."""
    exp = script("exp_wavelength_sampling")
    task = {"illuminant": illuminant, "grid": "360:830:1", "extrapolate": "hold"}
    render = exp.render_variant({**task, "resolution": (64, 48)})
    grey = list(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values())[21]
    colour_at_1 = held_360_830_rgb(colour, grey, colour.SDS_ILLUMINANTS[name])
    light = np.array([-0.4, 1.0, 0.6])  # the example scene's directional light
    lit = colour_at_1 * (light[1] / np.linalg.norm(light) + 0.15)
    shadow = colour_at_1 * 0.15
    floor = render["object_id"] == 0  # the scene's first object, the plane
    for model in ("spectral", "reference_path"):
        pixels = render[model][floor]
        is_lit = np.abs(pixels - lit).max(axis=1) < 1e-6
        is_shadow = np.abs(pixels - shadow).max(axis=1) < 1e-6
        assert (is_lit | is_shadow).all(), model
        assert is_lit.sum() > 10 * is_shadow.sum() > 0


# --- experiment 4: Phong exponent ---------------------------------------------------------


@pytest.fixture(scope="module")
def exponent(tmp_path_factory):
    out = tmp_path_factory.mktemp("phong_exponent")
    summary = script("exp_phong_exponent").run(out, small=True, workers=2, progress=False)
    return out, summary


def orthographic_sphere(resolution: int, width: float):
    """Pixel-centre normals of a unit sphere seen by an orthographic camera along −z."""
    delta = width / resolution
    idx = np.arange(resolution) - (resolution - 1) / 2
    x = idx[None, :] * delta
    y = -idx[:, None] * delta
    r2 = x * x + y * y
    hit = r2 < 1.0
    z = np.sqrt(np.clip(1.0 - r2, 0.0, None))
    return np.stack(np.broadcast_arrays(x, y, z), -1), hit


def test_exponent_sweep_writes_one_contact_sheet(exponent):
    out, summary = exponent
    assert (out / "contact_sheet.png").stat().st_size > 1000
    assert (out / "exponents.csv").read_text().count("\n") == 1 + 6
    assert summary["exponents"] == [0, 1, 2, 10, 25, 100]


def test_sphere_pixels_and_lit_half_follow_the_geometry(exponent):
    _, summary = exponent
    res = summary["resolution"][0]
    normal, hit = orthographic_sphere(res, summary["view_width"])
    row, col = summary["geometry"]["highlight_pixel"]
    h = normal[row, col]
    light = 2.0 * h[2] * h - np.array([0.0, 0.0, 1.0])  # the mirror of e about h
    np.testing.assert_allclose(summary["geometry"]["light_direction"], light, atol=1e-12)
    lit = hit & (normal @ light > 0)
    assert summary["sphere_pixels"] == int(hit.sum())
    assert abs(summary["lit_pixels"] - int(lit.sum())) <= 2


def test_peak_specular_is_ks_times_the_light_at_e_dot_r_one(exponent, colour):
    _, summary = exponent
    c = Colorimetry(colour)
    light = c.illuminant("FL11")
    expect = summary["specular"] * c.lit_rgb(np.ones_like(light), light)
    for p, e in summary["per_exponent"].items():
        for model in ("spectral", "rgb"):
            got = e[f"{model}_specular_at_highlight"]
            np.testing.assert_allclose(got, expect, rtol=0, atol=2e-6, err_msg=f"p={p} {model}")
            # ... and it is the brightest specular value on the sphere.
            np.testing.assert_allclose(e[f"{model}_specular_max"], got, atol=2e-6)


def test_p0_specular_is_constant_over_the_lit_half(exponent, colour):
    _, summary = exponent
    e = summary["per_exponent"][0]
    c = Colorimetry(colour)
    light = c.illuminant("FL11")
    expect = summary["specular"] * c.lit_rgb(np.ones_like(light), light)
    for model in ("spectral", "rgb"):
        np.testing.assert_allclose(e[f"{model}_specular_lit_min"], expect, atol=2e-6)
        np.testing.assert_allclose(e[f"{model}_specular_lit_max"], expect, atol=2e-6)
        assert e[f"{model}_specular_unlit_max"] == 0.0


def test_highlight_delta_e_matches_an_independent_pixel(exponent, colour):
    """At the highlight: (ka·La + kd·E·n·l) + ks·E with ka = kd, La = 0.05 E, n·l = h_z."""
    _, summary = exponent
    c = Colorimetry(colour)
    light, orange = c.illuminant("FL11"), c.patch(7)
    n_dot_l = summary["geometry"]["highlight_normal"][2]
    body = n_dot_l + summary["ambient"]
    ks = summary["specular"] * c.lit_rgb(np.ones_like(light), light)
    spectral = body * c.lit_rgb(orange, light) + ks
    rgb = body * c.rgb_model(orange, light) + ks
    expect = c.delta_e(spectral, rgb)
    for e in summary["per_exponent"].values():
        np.testing.assert_allclose(e["spectral_at_highlight"], spectral, atol=2e-6)
        np.testing.assert_allclose(e["rgb_at_highlight"], rgb, atol=2e-6)
        assert e["delta_e_at_highlight"] == pytest.approx(expect, abs=1e-3)
    means = [summary["per_exponent"][k]["mean"] for k in summary["per_exponent"]]
    assert means == sorted(means)  # a broader neutral lobe dilutes the body's error


# --- experiment 5: metal vs plastic -------------------------------------------------------


@pytest.fixture(scope="module")
def metal(tmp_path_factory):
    out = tmp_path_factory.mktemp("metal_plastic")
    summary = script("exp_metal_plastic").run(out, small=True, workers=2, progress=False)
    return out, summary


def test_metal_plastic_writes_its_outputs(metal):
    out, summary = metal
    assert (out / "contact_sheet.png").stat().st_size > 1000
    assert (out / "metal_plastic.csv").read_text().count("\n") == 1 + 8
    assert len(summary["variants"]) == 8


def test_under_d65_the_models_agree_and_the_plastic_highlight_is_neutral(metal):
    _, summary = metal
    for name in ("gold plastic", "gold metal", "copper plastic", "copper metal"):
        v = summary["variants"][f"{name} | cie:D65"]
        assert v["max"] < 1e-3 and v["delta_e_at_highlight"] < 1e-3
        np.testing.assert_allclose(v["spectral_at_highlight"], v["rgb_at_highlight"], atol=2e-6)
    plastic = summary["variants"]["gold plastic | cie:D65"]
    xy = plastic["spectral_specular_xy"]
    assert xy == pytest.approx([0.3127, 0.3290], abs=0.003)  # the white of D65
    gold_metal = summary["variants"]["gold metal | cie:D65"]["spectral_specular_xy"]
    assert gold_metal[0] > 0.34  # a metal's highlight takes the surface colour


def test_under_a_the_plastic_highlight_is_the_same_in_both_models(metal):
    _, summary = metal
    for name in ("gold plastic", "copper plastic"):
        v = summary["variants"][f"{name} | cie:A"]
        assert v["specular_delta_e"] < 1e-3
        assert v["mean"] > 0.5  # the body still differs
        assert v["delta_e_at_highlight"] < v["mean"]


@pytest.mark.parametrize("metal_name", ["gold", "copper"])
def test_metal_highlight_under_a_matches_metal_times_cie_a(metal, colour, metal_name):
    _, summary = metal
    v = summary["variants"][f"{metal_name} metal | cie:A"]
    c = Colorimetry(colour)
    light, reflectance = c.illuminant("A"), c.metal({"gold": "Au", "copper": "Cu"}[metal_name])
    # The specular term alone: ks·E with ks = the metal's reflectance.
    spec_spectral, spec_rgb = c.lit_rgb(reflectance, light), c.rgb_model(reflectance, light)
    np.testing.assert_allclose(v["spectral_specular_at_highlight"], spec_spectral, atol=2e-6)
    np.testing.assert_allclose(v["rgb_specular_at_highlight"], spec_rgb, atol=2e-6)
    assert v["specular_delta_e"] == pytest.approx(c.delta_e(spec_spectral, spec_rgb), abs=1e-3)
    # The whole highlight pixel: body 0.35·R·(n·l + ambient) plus the specular term.
    body = summary["body"] * (summary["geometry"]["highlight_normal"][2] + summary["ambient"])
    spectral = (1.0 + body) * spec_spectral
    rgb = (1.0 + body) * spec_rgb
    expect = c.delta_e(spectral, rgb)
    assert expect > 1.0
    assert v["delta_e_at_highlight"] == pytest.approx(expect, abs=1e-3)
    assert v["delta_e_at_highlight"] >= v["mean"]  # the highlight is where the models part


# --- the runner and Dask ------------------------------------------------------------------


def test_run_all_small_only_one_experiment(tmp_path, capsys):
    run_all = script("run_all")
    argv = ["--small", "--only", "phong_exponent", "--out", str(tmp_path), "--workers", "2"]
    assert run_all.main([*argv, "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "phong_exponent" in out and "ok" in out
    rows = json.loads((tmp_path / "summary.json").read_text())["experiments"]
    assert [r["experiment"] for r in rows] == ["phong_exponent"] and rows[0]["ok"]
    assert (tmp_path / "phong_exponent" / "contact_sheet.png").exists()
    assert not (tmp_path / "metal_plastic").exists()


def test_run_all_as_a_script_rejects_an_unknown_experiment(tmp_path):
    # A real process, as a user runs it: the script finds its own modules from any folder.
    proc = subprocess.run(
        [sys.executable, str(SCRIPTS / "run_all.py"), "--only", "phong", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 2
    assert "unknown experiment 'phong'" in proc.stderr


def test_exponent_sweep_on_a_local_dask_cluster(tmp_path, exponent, dask_scheduler):
    _, local = exponent
    summary = script("exp_phong_exponent").run(
        tmp_path, small=True, scheduler=dask_scheduler, progress=False
    )
    for p, e in summary["per_exponent"].items():
        assert e["mean"] == pytest.approx(local["per_exponent"][p]["mean"], abs=1e-9)
    assert math.isfinite(summary["headline"]["value"][0])

"""Issue 7 §2, §4, §6 (statistics and light): non-finite and overflowing inputs are refused
by name, JSON output is always valid JSON, --extrapolate on `light` and `spectra show`."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_cli, write_text

import spectral as sp
from spectral.errors import SpectralError
from spectral.fileio import json_text


def strict_json(text: str):
    """json.loads that refuses NaN and Infinity, as every other JSON reader does."""

    def refuse(token: str):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


# --- §6: huge and non-finite values -------------------------------------------------------


@pytest.fixture
def huge_csv(tmp_path):
    rows = "".join(f"{w},1e308\n" for w in range(400, 701, 50))
    return write_text(tmp_path / "huge.csv", "wavelength_nm,value\n" + rows)


def test_light_of_a_huge_relative_csv_is_its_shape(huge_csv):
    """A relative CSV of 1e308 everywhere is a flat spectrum: its scale does not matter."""
    done = run_cli("light", huge_csv, "--power", "1", "--json", "--grid", "400:700:50")
    assert done.returncode == 0, done.stderr
    data = strict_json(done.stdout)
    grid = sp.WavelengthGrid(400, 700, 50)
    flat = sp.light_budget(sp.Spectrum.constant(1.0, grid, "relative"), 1.0)
    assert data["photon_flux_per_s"] == pytest.approx(flat.photon_flux_per_s, rel=1e-12)
    assert data["luminous_flux_lm"] == pytest.approx(flat.luminous_flux_lm, rel=1e-12)


def test_spectra_show_of_a_huge_relative_csv_has_its_colour(huge_csv):
    done = run_cli("spectra", "show", huge_csv, "--grid", "400:700:50")
    assert done.returncode == 0, done.stderr
    xyz_line = next(line for line in done.stdout.splitlines() if line.startswith("# XYZ"))
    x, y, z = (float(v) for v in xyz_line.split(":")[-1].split())
    grid = sp.WavelengthGrid(400, 700, 50)
    expected = sp.spectrum_to_xyz(sp.Spectrum.constant(1.0, grid, "relative"))
    assert (x, y, z) == pytest.approx(tuple(expected), rel=1e-5)
    assert y == pytest.approx(1.0)


def test_absolute_xyz_that_overflows_is_a_named_error(tmp_path):
    path = write_text(tmp_path / "e.csv", "wavelength_nm,energy\n400,1e308\n700,1e308\n")
    spectrum = sp.resolve(str(path))
    with pytest.raises(SpectralError, match=r"e\.csv.*too large"):
        sp.spectrum_to_xyz(spectrum)
    done = run_cli("spectra", "show", path)
    assert done.returncode == 0 and "no colour" in done.stdout and "too large" in done.stdout
    assert "Traceback" not in done.stderr and "RuntimeWarning" not in done.stderr


def test_plotting_huge_values_is_refused_before_anything_is_written(huge_csv, tmp_path):
    plot = tmp_path / "p.png"
    done = run_cli("spectra", "show", huge_csv, "--grid", "400:700:50", "--plot", plot)
    assert done.returncode == 2, done.stderr
    assert "huge.csv" in done.stderr and "too large to plot" in done.stderr
    assert done.stdout == "" and not plot.exists()


def test_light_power_that_overflows_is_refused_not_infinity():
    done = run_cli("light", "cie:A", "--power", "1e308", "--json")
    assert done.returncode == 2
    assert "power 1e+308 W: too large" in done.stderr and done.stdout == ""
    # The largest powers that still count: finite, exact to rounding.
    ok = run_cli("light", "cie:A", "--power", "1e280", "--json")
    assert ok.returncode == 0, ok.stderr
    data = strict_json(ok.stdout)
    one = sp.light_budget(sp.resolve("cie:A"), 1.0)
    assert data["photon_flux_per_s"] == pytest.approx(one.photon_flux_per_s * 1e280, rel=1e-12)


def test_json_text_refuses_non_finite_numbers_by_field():
    assert strict_json(json_text({"a": [1.0, 2]}, "x")) == {"a": [1.0, 2]}
    with pytest.raises(SpectralError, match=r"stats\.json: 'stats'\['mean'\] = nan"):
        json_text({"stats": {"mean": float("nan")}}, "stats.json")
    with pytest.raises(SpectralError, match=r"'rows'\[1\] = inf"):
        json_text({"rows": [0.0, np.float64("inf")]}, "x")


def write_raw_rgb_exr(path, rgb: np.ndarray) -> None:
    """An RGB EXR written with OpenEXR itself (our writer refuses NaN)."""
    import OpenEXR

    channels = {c: np.ascontiguousarray(rgb[..., i], dtype=np.float32) for i, c in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(header, channels).write(str(path))


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_compare_refuses_non_finite_pixels_by_file_and_pixel(tmp_path, bad):
    good = np.full((4, 6, 3), 0.25)
    broken = good.copy()
    broken[2, 5, 1] = bad
    broken[3, 0, :] = bad
    write_raw_rgb_exr(tmp_path / "a.exr", good)
    write_raw_rgb_exr(tmp_path / "b.exr", broken)
    out = tmp_path / "report"
    done = run_cli("compare", tmp_path / "a.exr", tmp_path / "b.exr", "--out", out, "--json")
    assert done.returncode == 2
    assert "b.exr: 2 pixel(s) hold NaN or infinite values, the first at x=5, y=2 (G = " in (
        done.stderr
    )
    assert done.stdout == "" and not (out / "stats.json").exists()


# --- §4: --extrapolate --------------------------------------------------------------------


def test_light_and_spectra_show_take_extrapolate():
    # colour-science's F11 is tabulated over 380–780 nm.
    refused = run_cli("light", "cie:F11", "--power", "1", "--grid", "360:700:5")
    assert refused.returncode == 2 and "--extrapolate hold" in refused.stderr
    held = run_cli(
        "light", "cie:F11", "--power", "1", "--grid", "360:700:5", "--extrapolate", "hold", "--json"
    )
    zero = run_cli(
        "light", "cie:F11", "--power", "1", "--grid", "360:700:5", "--extrapolate", "zero", "--json"
    )
    assert held.returncode == 0 and zero.returncode == 0, held.stderr + zero.stderr
    first_band = [strict_json(d.stdout)["bands"][0] for d in (held, zero)]
    f11 = sp.resolve("cie:F11", sp.WavelengthGrid(380, 780, 5))
    # zero: nothing below 380 nm; hold: 380 nm's value at 360–375 nm too.
    assert first_band[1]["radiant_flux_w"] < first_band[0]["radiant_flux_w"]
    show = run_cli("spectra", "show", "cie:F11", "--grid", "360:700:5", "--extrapolate", "hold")
    assert show.returncode == 0, show.stderr
    rows = dict(line.split(",") for line in show.stdout.splitlines()[2:6])
    assert float(rows["360"]) == pytest.approx(f11.values[0], rel=1e-5)

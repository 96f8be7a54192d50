"""Light bookkeeping: radiant, photon and luminous flux against independent references, and
`spectral light`'s share of a light's power on the grid (Stefan–Boltzmann, Planck)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.constants as sc
from conftest import run_cli

from spectral import (
    DEFAULT_GRID,
    Quantity,
    SpectralError,
    WavelengthGrid,
    light_budget,
    resolve,
    spectral_power,
)

ONE_NM = WavelengthGrid(400, 700, 1)


def efficacy_from_colour_arrays(colour, illuminant, start, stop, step):
    """K_m Σ S V Δλ / Σ S Δλ straight from colour-science's tables (rectangle rule), V = 0
    outside its table (360–830 nm), where colour-science would hold its end values."""
    sd = colour.SDS_ILLUMINANTS[illuminant]
    v = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    wl = np.arange(start, stop + step / 2, step)
    s = np.array([sd[w] for w in wl])
    vv = np.array([v[w] if v.wavelengths[0] <= w <= v.wavelengths[-1] else 0.0 for w in wl])
    return 683.0 * np.sum(s * vv) / np.sum(s)


@pytest.mark.parametrize("grid", [DEFAULT_GRID, ONE_NM], ids=["5nm", "1nm"])
def test_one_watt_at_555nm(grid):
    b = light_budget(resolve("mono:555", grid), 1.0)
    assert b.radiant_flux_w == 1.0
    assert b.luminous_flux_lm == pytest.approx(683.0, rel=1e-12)
    assert b.luminous_efficacy_lm_per_w == pytest.approx(683.0, rel=1e-12)
    q = sc.h * sc.c / 555e-9
    assert b.mean_photon_energy_j == pytest.approx(q, rel=1e-12)
    assert b.mean_photon_energy_j == pytest.approx(3.57918e-19, rel=1e-5)
    assert b.photon_flux_per_s == pytest.approx(1 / q, rel=1e-12)
    assert b.photon_flux_per_s == pytest.approx(2.7939e18, rel=1e-4)
    assert b.mean_photon_energy_ev == pytest.approx(2.23395, rel=1e-5)
    assert b.range_nm == (400.0, 700.0)


def test_off_grid_line_splits_its_power():
    # 1 W at 557.5 nm on the 5 nm grid: half at 555, half at 560
    b = light_budget(resolve("mono:557.5"), 1.0)
    q555, q560 = sc.h * sc.c / 555e-9, sc.h * sc.c / 560e-9
    assert b.photon_flux_per_s == pytest.approx(0.5 / q555 + 0.5 / q560, rel=1e-12)


def test_d65_efficacy_over_400_700(colour):
    ref5 = efficacy_from_colour_arrays(colour, "D65", 400, 700, 5)
    ref1 = efficacy_from_colour_arrays(colour, "D65", 400, 700, 1)
    b5 = light_budget(resolve("cie:D65"), 10.0)
    b1 = light_budget(resolve("cie:D65", ONE_NM), 10.0)
    assert b5.luminous_efficacy_lm_per_w == pytest.approx(ref5, rel=1e-12)
    assert b1.luminous_efficacy_lm_per_w == pytest.approx(ref1, rel=1e-12)
    assert b5.luminous_flux_lm == pytest.approx(10 * ref5, rel=1e-12)
    # DEPENDENCY-NOTES: ~251 lm/W over 400–700 nm, ~191 lm/W over 300–780 nm. That is
    # colour-science's luminous_efficacy, a trapezoid rule; the package sums rectangles
    # (CIE 15), which gives the end samples full weight: 247.9 lm/W at 5 nm, 250.5 at 1 nm.
    trapezoid = colour.luminous_efficacy(
        colour.SDS_ILLUMINANTS["D65"].copy().align(colour.SpectralShape(400, 700, 5))
    )
    print(f"D65 400–700 nm: {ref5:.2f} lm/W (5 nm), {ref1:.2f} (1 nm), trapezoid {trapezoid:.2f}")
    assert trapezoid == pytest.approx(251.2, abs=0.1)
    assert ref5 == pytest.approx(247.9, abs=0.1)
    assert ref1 == pytest.approx(trapezoid, rel=3e-3)
    wide = light_budget(resolve("cie:D65", WavelengthGrid(300, 780, 5)), 1.0)
    assert wide.luminous_efficacy_lm_per_w == pytest.approx(
        efficacy_from_colour_arrays(colour, "D65", 300, 780, 5), rel=1e-12
    )
    assert wide.luminous_efficacy_lm_per_w == pytest.approx(191, abs=1.5)
    assert wide.range_nm == (300.0, 780.0)


def test_illuminant_a_efficacy(colour):
    ref = efficacy_from_colour_arrays(colour, "A", 400, 700, 5)
    b = light_budget(resolve("cie:A"), 1.0)
    assert b.luminous_efficacy_lm_per_w == pytest.approx(ref, rel=1e-12)


def test_photon_flux_of_d65_by_hand(colour):
    sd = colour.SDS_ILLUMINANTS["D65"]
    wl = DEFAULT_GRID.wavelengths
    s = np.array([sd[w] for w in wl])
    phi = 2.0 * s / (s.sum() * 5.0)  # W/nm carrying 2 W
    expected = np.sum(phi * 5.0 * wl * 1e-9 / (sc.h * sc.c))
    b = light_budget(resolve("cie:D65"), 2.0)
    assert b.photon_flux_per_s == pytest.approx(expected, rel=1e-12)
    assert b.mean_photon_energy_j == pytest.approx(2.0 / expected, rel=1e-12)


def test_bands_add_up():
    b = light_budget(resolve("blackbody:3000"), 5.0)
    assert [(x.start_nm, x.stop_nm) for x in b.bands] == [
        (400, 450),
        (450, 500),
        (500, 550),
        (550, 600),
        (600, 650),
        (650, 700),
    ]
    assert sum(x.radiant_flux_w for x in b.bands) == pytest.approx(5.0, rel=1e-12)
    assert sum(x.photon_flux_per_s for x in b.bands) == pytest.approx(b.photon_flux_per_s)
    assert sum(x.luminous_flux_lm for x in b.bands) == pytest.approx(b.luminous_flux_lm)
    # a blackbody at 3000 K rises through the visible
    watts = [x.radiant_flux_w for x in b.bands]
    assert watts == sorted(watts)
    d = b.as_dict()
    assert d["range_nm"] == [400.0, 700.0] and len(d["bands"]) == 6


def test_spectral_power_scales_and_converts():
    phi = spectral_power(resolve("cie:A"), 3.0)
    assert phi.quantity is Quantity.ENERGY
    assert phi.integrate() == pytest.approx(3.0)
    photons = resolve("blackbody:5000").to_photons()
    assert spectral_power(photons, 1.0).integrate() == pytest.approx(1.0)
    np.testing.assert_allclose(
        spectral_power(photons, 1.0).values, spectral_power(resolve("blackbody:5000"), 1.0).values
    )


def test_bad_lights():
    with pytest.raises(SpectralError, match="reflectance, not a light"):
        spectral_power(resolve("colorchecker:1"), 1.0)
    with pytest.raises(SpectralError, match="watts"):
        light_budget(resolve("cie:A"), -1.0)
    with pytest.raises(SpectralError, match="watts"):
        light_budget(resolve("cie:A"), float("nan"))
    with pytest.raises(SpectralError, match="no power"):
        light_budget(resolve("led:380:5", WavelengthGrid(600, 700, 5)), 1.0)


def test_zero_watts_keeps_efficacy_and_mean_photon_energy_defined():
    """Regression: at 0 W efficacy and mean photon energy were NaN, which `spectral light
    --json` printed as the invalid JSON token NaN; they are properties of the spectrum."""
    import json
    import math

    d65 = resolve("cie:D65")
    zero, one = light_budget(d65, 0.0), light_budget(d65, 1.0)
    assert zero.luminous_flux_lm == 0 and zero.photon_flux_per_s == 0
    assert zero.luminous_efficacy_lm_per_w == pytest.approx(one.luminous_efficacy_lm_per_w)
    assert zero.mean_photon_energy_j == pytest.approx(one.mean_photon_energy_j)
    assert one.luminous_efficacy_lm_per_w == pytest.approx(one.luminous_flux_lm, rel=1e-12)
    assert math.isfinite(zero.mean_photon_energy_ev)
    json.loads(json.dumps(zero.as_dict(), allow_nan=False))


# --- `spectral light`: the grid's share of the power, lumens by the rectangle rule ---------


def planck_radiance(wavelength_nm, temperature_k):
    """Planck's law, W·sr⁻¹·m⁻²·nm⁻¹, from scipy's constants (independent of the package)."""
    from scipy.constants import Boltzmann as k
    from scipy.constants import c, h

    lam = np.asarray(wavelength_nm, dtype=np.float64) * 1e-9
    return 2 * h * c**2 / lam**5 / np.expm1(h * c / (lam * k * temperature_k)) * 1e-9


def test_total_power_share_and_lumens_follow_stefan_boltzmann(colour):
    """100 W over all wavelengths of a 2856 K blackbody: the grid (400–700/5 nm) holds
    Σ B·5 nm / (σT⁴/π) of it, the rule the table counts by (the trapezoid rule gives 6.527 W,
    1.8 % less), and 683 ∫V·B dλ / (σT⁴/π) · 100 W lumens. The rectangle rule on 5 nm
    samples is within 0.1 % of the integral here (V·B is smooth and small at the ends)."""
    from scipy.constants import Stefan_Boltzmann

    total = Stefan_Boltzmann * 2856**4 / np.pi  # W·sr⁻¹·m⁻², all wavelengths
    grid = np.arange(400, 701, 5)
    share = planck_radiance(grid, 2856).sum() * 5 / total
    done = run_cli("light", "blackbody:2856", "--total-power", "100", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert share * 100 == pytest.approx(6.646, abs=1e-3)
    assert data["radiant_flux_w"] == pytest.approx(100 * share, rel=1e-6)
    assert data["full_range"]["share_in_grid"] == pytest.approx(share, rel=1e-6)
    v = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    fine = np.linspace(400, 700, 30001)  # 0.01 nm: the integral to ~1e-7
    integral = np.trapezoid(
        planck_radiance(fine, 2856) * np.interp(fine, v.wavelengths, v.values), fine
    )
    lumens = 683 * integral / total * 100
    assert data["luminous_flux_lm"] == pytest.approx(lumens, rel=1e-3)
    # --power is within the grid: the full range is that over the same share.
    power = json.loads(run_cli("light", "blackbody:2856", "--power", "100", "--json").stdout)
    assert power["full_range"]["radiant_flux_w"] == pytest.approx(100 / share, rel=1e-6)
    assert power["full_range"]["radiant_flux_w"] == pytest.approx(1504.6, abs=0.1)


def test_share_is_one_when_the_grid_is_the_data(colour):
    """On CIE A's own samples (300–780/5 nm) the grid holds all of the light's power."""
    done = run_cli("light", "cie:A", "--power", "1", "--grid", "300:780:5", "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["full_range"]["share_in_grid"] == pytest.approx(1.0, 1e-12)


def test_share_is_at_most_one_on_a_coarse_grid():
    """A 1 nm-wide LED on 5 nm samples: Σ v·Δλ over the grid exceeds the light's own
    integral (3.8 times); the grid then holds all of it, not 377 %."""
    done = run_cli("light", "led:450:1", "--total-power", "2", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["full_range"]["share_in_grid"] == 1.0
    assert data["radiant_flux_w"] == pytest.approx(2.0, rel=1e-12)

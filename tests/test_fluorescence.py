"""Fluorescence: the bispectral matrices (data, reading, resampling, the photon budget),
the scene key, and the direct integrator's fluorescent Phong products.

Reference values: the shipped matrices' luminance and chromaticity under CIE D65 (the data
README's recipe: CIE 1931 2°, D65 tabulated at 300–780 nm every 10 nm, Y = 100·Σȳ·S/Σȳ·E
over 380–780 nm); photon conservation of a synthetic fluorophore by hand.
"""

from __future__ import annotations

import doctest

import numpy as np
import pytest

import spectral as sp
from spectral.errors import SpectralError
from spectral.spectra import bispectral
from spectral.spectra.bispectral import (
    Reradiation,
    check_budget,
    measured_reradiation,
    read_matrix_csv,
    reradiation_from_spectra,
)

NATIVE = sp.WavelengthGrid(300, 780, 10)  # the shipped matrices' excitation grid


def test_the_module_examples_run():
    result = doctest.testmod(bispectral, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 8 and result.failed == 0


# --- the shipped data ----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["postit_pink", "postit_yellow"])
def test_the_shipped_matrices_keep_their_source_and_every_entry(name):
    path = bispectral.shipped_matrices()[name]
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# Source: github.com/afichet/spectral-exr app/fluo-exr/fluo_data.h")
    assert "BSD-3-Clause" in first and "Labsphere" in first
    m = read_matrix_csv(path)
    assert m.values.shape == (41, 49) and m.step_nm == 10.0
    assert m.excitation_nm[[0, -1]].tolist() == [300.0, 780.0]
    assert m.emission_nm[[0, -1]].tolist() == [380.0, 780.0]
    assert m.comment == first.lstrip("# ").strip()
    # the fluorescence peaks at emission > excitation (the Stokes shift)
    k, j = np.unravel_index(np.argmax(np.where(m.emission_nm[:, None] > m.excitation_nm,
                                               m.values, 0)), m.values.shape)  # fmt: skip
    peak = {"postit_pink": (560, 610, 0.0473), "postit_yellow": (470, 520, 0.0378)}[name]
    assert (m.excitation_nm[j], m.emission_nm[k]) == peak[:2]
    assert m.values[k, j] == pytest.approx(peak[2], abs=5e-5)


def recipe(values_of_s, e_native):
    """Y and xy of S over 380–780 nm against E, as the data README computes them: colour-
    science's CIE 1931 2° at 380–780 nm every 10 nm, no interpolation."""
    import colour

    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    bars = np.array([cmf[w] for w in range(380, 781, 10)])  # (41, 3)
    inside = NATIVE.wavelengths >= 380
    s, e = values_of_s[inside], e_native[inside]
    xyz = bars.T @ s
    return 100 * xyz[1] / (bars[:, 1] @ e), xyz[:2] / xyz.sum()


def tabulated_d65():
    import colour

    d65 = colour.SDS_ILLUMINANTS["D65"]
    return np.array([d65[w] for w in range(300, 781, 10)])


REFERENCE = {  # the data README's table: Y full (negatives → 0), Y diagonal, Y as stored; xy
    "postit_pink": (56.40, 40.03, 55.78, (0.4053, 0.2770), (0.3467, 0.2512)),
    "postit_yellow": (95.47, 78.19, 94.92, (0.4006, 0.4976), (0.4236, 0.4744)),
}


@pytest.mark.parametrize("name", list(REFERENCE))
def test_the_luminance_under_d65_is_the_published_one(name):
    full, diagonal, stored, xy_stored, xy_diagonal = REFERENCE[name]
    e = tabulated_d65()

    def matrix(**keep):
        return measured_reradiation(name, NATIVE, extrapolate="zero", **keep)

    clamped = matrix(keep_negative=False, keep_anti_stokes=True)
    raw = matrix(keep_noise=True)
    y, _ = recipe(clamped.apply(e), e)
    assert round(y, 2) == full
    y, xy = recipe(raw.apply(e), e)
    assert round(y, 2) == stored and tuple(np.round(xy, 4)) == xy_stored
    y, xy = recipe(raw.diagonal * e, e)
    assert round(y, 2) == diagonal and tuple(np.round(xy, 4)) == xy_diagonal
    # the default (the Stokes rule and no negatives) lies between the diagonal and the full
    y_default, _ = recipe(matrix().apply(e), e)
    assert diagonal + 15 < y_default < full


@pytest.mark.parametrize("name", ["postit_pink", "postit_yellow"])
def test_the_d65_luminance_does_not_depend_on_the_grid(name):
    """Y under D65 on a 10, 5 and 2 nm grid (each with its own D65 and CMFs): the shares of
    each 10 nm entry keep the fluorescence's part of Y to 0.1 (without them a 5 nm grid
    would double it) and Y itself to 0.15 (the diagonal's own sampling moves it 0.13)."""
    luminance, fluorescent = [], []
    for step in (10, 5, 2):
        grid = sp.WavelengthGrid(300, 780, step)
        r = measured_reradiation(name, grid, extrapolate="zero")
        e = sp.resolve("cie:D65", grid).values
        ybar = sp.cmfs(grid)[:, 1]
        y = 100 * ybar @ r.apply(e) / (ybar @ e)
        luminance.append(y)
        fluorescent.append(y - 100 * ybar @ (r.diagonal * e) / (ybar @ e))
    assert fluorescent[0] > 15
    assert np.ptp(fluorescent) < 0.1 and np.ptp(luminance) < 0.15


def test_on_its_own_grid_the_matrix_is_the_file():
    m = read_matrix_csv(bispectral.matrix_file("postit_pink"))
    values, _ = bispectral.clean_entries(m)
    r = measured_reradiation("postit_pink", NATIVE, extrapolate="zero")
    np.testing.assert_array_equal(r.matrix[8:], values)  # emission 380–780 nm: rows 8…
    assert not r.matrix[:8].any()  # nothing is emitted or reflected below 380 nm


def test_the_stokes_rule_holds_by_construction_and_noise_is_counted():
    grid = sp.WavelengthGrid(380, 780, 5)
    pink = measured_reradiation("postit_pink", grid)
    assert not np.triu(pink.matrix, k=1).any()  # no λo < λi entry
    assert pink.matrix.min() >= 0
    assert "dropped 820 anti-Stokes entries" in pink.dropped
    assert "259 negative entries" in pink.dropped
    yellow = measured_reradiation("postit_yellow", grid)
    assert "820 anti-Stokes entries" in yellow.dropped and "349 negative" in yellow.dropped
    noisy = measured_reradiation("postit_pink", grid, keep_noise=True)
    assert np.triu(noisy.matrix, k=1).any() and noisy.matrix.min() < 0 and noisy.dropped == ""


@pytest.mark.parametrize("step", [10, 5, 2])
def test_the_shipped_matrices_keep_the_photon_budget(step):
    grid = sp.WavelengthGrid(300, 780, step)
    for name in ("postit_pink", "postit_yellow"):
        r = measured_reradiation(name, grid, extrapolate="hold")
        photons, energy = r.photon_yield(), r.energy_yield()
        assert photons.max() < 1 and photons.min() >= 0
        below = np.tril(r.matrix, k=-1).any(axis=0)  # bands that fluoresce
        assert below.sum() > 40
        assert np.all(energy[below] < photons[below])  # the Stokes loss


# --- matrices from spectra: photons are conserved -------------------------------------------

FLUO_GRID = sp.WavelengthGrid(300, 700, 5)


def fluorophore(phi: float, reflectance: float = 0.0) -> Reradiation:
    wl = FLUO_GRID.wavelengths
    a = sp.Spectrum(FLUO_GRID, 0.9 * np.exp(-(((wl - 360) / 25) ** 2)), "reflectance")
    e = sp.Spectrum(FLUO_GRID, np.exp(-(((wl - 450) / 30) ** 2)))
    r = sp.Spectrum.constant(reflectance, FLUO_GRID)
    return reradiation_from_spectra(a, e, phi, r.scaled(1.0, "reflectance"), "synthetic")


def test_a_fluorophore_re_emits_every_photon_it_absorbs():
    wl = FLUO_GRID.wavelengths
    r = fluorophore(1.0)
    a = 0.9 * np.exp(-(((wl - 360) / 25) ** 2))
    e = np.exp(-(((wl - 450) / 30) ** 2))
    beyond = np.array([e[wl > w].sum() > 0 for w in wl])
    np.testing.assert_allclose(r.photon_yield(), np.where(beyond, a, 0.0), rtol=0, atol=1e-12)
    # under a light: photons out (∝ S·λ) = photons absorbed (∝ a·E·λ)
    light = sp.resolve("cie:D65", FLUO_GRID).values
    out = r.apply(light) @ wl
    absorbed = (np.where(beyond, a, 0.0) * light) @ wl
    assert out == pytest.approx(absorbed, rel=1e-12)
    # energy out / energy in: the photon-weighted mean of λi/λo
    for i in (4, 12, 20):  # 320, 360, 400 nm
        longer = wl > wl[i]
        mean_ratio = (e[longer] * wl[i] / wl[longer]).sum() / e[longer].sum()
        assert r.energy_yield()[i] / r.photon_yield()[i] == pytest.approx(mean_ratio, rel=1e-12)
    assert np.all(np.triu(r.matrix) == 0)  # nothing reflected, nothing anti-Stokes
    half = fluorophore(0.5)
    np.testing.assert_allclose(half.photon_yield(), r.photon_yield() / 2, rtol=1e-12, atol=0)
    np.testing.assert_allclose(half.energy_yield(), r.energy_yield() / 2, rtol=1e-12, atol=0)


def test_a_fluorophore_refuses_to_make_light():
    with pytest.raises(SpectralError, match=r"synthetic: quantum_yield 1\.2 is outside \[0, 1\]"):
        fluorophore(1.2)
    with pytest.raises(
        SpectralError,
        match=r"synthetic: excitation band 350 nm returns 1\.067 photons per incident",
    ):
        fluorophore(1.0, reflectance=0.3)  # 0.3 reflected + 0.77 reradiated at 350 nm
    zero = sp.Spectrum(FLUO_GRID, np.zeros(FLUO_GRID.count))
    a = sp.Spectrum.constant(0.5, FLUO_GRID).scaled(1.0, "reflectance")
    with pytest.raises(SpectralError, match="x: emission is zero everywhere on the grid"):
        reradiation_from_spectra(a, zero, 0.5, a, "x")


def test_the_budget_check_names_the_band():
    wl = np.array([400.0, 410.0, 420.0])
    d = np.diag([0.5, 0.5, 0.5])
    d[2, 1] = 0.52  # band 410 nm: 0.5 + 0.52·420/410 photons
    with pytest.raises(SpectralError, match=r"m\.csv: excitation band 410 nm returns 1\.033"):
        check_budget(d, wl, wl, "m.csv", 0.01)
    d[2, 1] = 0.495  # photons 0.5 + 0.507 = 1.007 (within the tolerance) but energy 0.995
    check_budget(d, wl, wl, "m.csv", 0.01)
    anti = np.diag([0.5, 0.5, 0.5])
    anti[0, 1] = 0.52  # anti-Stokes: more energy than photons, 1.02 of the energy
    with pytest.raises(
        SpectralError, match=r"band 410 nm fluoresces but returns 1\.02 of its energy"
    ):
        check_budget(anti, wl, wl, "m.csv", 0.01)


# --- bad CSVs: located errors ----------------------------------------------------------------


def write_matrix(path, rows, header="excitation_nm,emission_nm,value"):
    path.write_text("# test matrix\n" + header + "\n" + "".join(f"{r}\n" for r in rows))
    return path


def diagonal_rows(reflectance=0.5, wavelengths=(400, 410, 420)):
    return [f"{x},{o},{reflectance if x == o else 0.0}" for x in wavelengths for o in wavelengths]


@pytest.mark.parametrize(
    ("rows", "header", "message"),
    [
        (diagonal_rows(), "excitation_nm,emission,value", r"m\.csv:2: expected the header"),
        (diagonal_rows()[:-1], None, r"m\.csv: the pair excitation 420 nm, emission 420 nm is "
                                     "missing"),
        ([*diagonal_rows(), "410,400,0.0"], None,
         r"m\.csv:12: the pair excitation 410 nm, emission 400 nm is given twice \(first on "
         r"line 6\)"),
        ([*diagonal_rows()[:4], "410,410,nan", *diagonal_rows()[5:]], None,
         r"m\.csv:7: column 'value': NaN or infinite value"),
        (diagonal_rows(wavelengths=(400, 410, 430)), None, r"excitation wavelengths must be "
                                                           "evenly spaced"),
        (diagonal_rows(1.2), None, r"m\.csv: excitation band 400 nm returns 1\.2 photons"),
    ],
)  # fmt: skip
def test_bad_matrix_files_are_located_errors(tmp_path, rows, header, message):
    path = write_matrix(tmp_path / "m.csv", rows, header or "excitation_nm,emission_nm,value")
    with pytest.raises(SpectralError, match=message):
        measured_reradiation(str(path), sp.WavelengthGrid(400, 420, 10))


def test_an_unknown_matrix_name_suggests_the_shipped_ones():
    with pytest.raises(SpectralError, match=r"'postit_pnk' \(did you mean 'postit_pink'"):
        measured_reradiation("postit_pnk", NATIVE)


def test_a_grid_beyond_the_diagonal_follows_the_extrapolation_rule():
    with pytest.raises(SpectralError, match=r"postit_pink\.csv diagonal \(reflectance\)'?: data "
                                            r"covers 380–780 nm"):  # fmt: skip
        measured_reradiation("postit_pink", NATIVE)
    held = measured_reradiation("postit_pink", NATIVE, extrapolate="hold")
    assert held.diagonal[0] == held.diagonal[8] > 0  # 300 nm holds the 380 nm reflectance
    with pytest.raises(SpectralError, match="holds none of the matrix's excitation bands"):
        measured_reradiation("postit_pink", sp.WavelengthGrid(800, 900, 10), extrapolate="zero")

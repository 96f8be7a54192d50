"""Wavelength grids, spectra, resampling policies, arithmetic and the CSV reader."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import write_text

import spectral as sp
from spectral import DEFAULT_GRID, Quantity, SpectralError, Spectrum, WavelengthGrid, read_csv
from spectral.spectra.library import mono_line
from spectral.units import photon_energy_j

# --- grids --------------------------------------------------------------------------------


def test_default_grid():
    assert DEFAULT_GRID == WavelengthGrid(400, 700, 5)
    assert DEFAULT_GRID.count == 61
    wl = DEFAULT_GRID.wavelengths
    assert wl[0] == 400 and wl[-1] == 700 and wl[1] - wl[0] == 5


def test_one_nm_grid():
    grid = WavelengthGrid.parse("400:700:1")
    assert grid.count == 301
    np.testing.assert_array_equal(grid.wavelengths, np.arange(400, 701, dtype=float))
    assert grid.label == "400:700:1"


def test_other_ranges_and_fractional_steps():
    grid = WavelengthGrid.parse("360:830:2.5")
    assert grid.count == 189
    assert grid.wavelengths[-1] == pytest.approx(830.0)


@pytest.mark.parametrize(
    "text",
    [
        "400:700",
        "400-700-5",
        "a:700:5",
        "400:700:5:1",
        "",
        "700:400:5",
        "400:700:0",
        "400:700:7",
        "400:700:-5",
        "0:700:5",
        "400:nan:5",
        "400:inf:5",
    ],
)
def test_bad_grid_text_is_rejected(text):
    with pytest.raises(SpectralError, match="grid"):
        WavelengthGrid.parse(text)


# --- spectra ------------------------------------------------------------------------------


def test_spectrum_validates_length_and_finiteness():
    with pytest.raises(SpectralError, match="60 values for a grid of 61"):
        Spectrum(DEFAULT_GRID, np.ones(60))
    values = np.ones(61)
    values[3] = np.nan
    with pytest.raises(SpectralError, match="finite"):
        Spectrum(DEFAULT_GRID, values)


def test_spectrum_values_are_read_only_copies():
    source = np.ones(61)
    s = Spectrum(DEFAULT_GRID, source)
    source[0] = 5
    assert s.values[0] == 1
    with pytest.raises(ValueError):
        s.values[0] = 2


def test_linear_interpolation_between_samples():
    s = Spectrum.from_samples([400, 500, 700], [0.0, 1.0, 0.0], WavelengthGrid(400, 700, 25))
    expected = {400: 0.0, 425: 0.25, 450: 0.5, 500: 1.0, 550: 0.75, 600: 0.5, 700: 0.0}
    for wl, value in expected.items():
        i = int((wl - 400) / 25)
        assert s.values[i] == pytest.approx(value, abs=1e-15)


def test_out_of_range_policies():
    wl, v = [450.0, 650.0], [0.2, 0.6]
    with pytest.raises(SpectralError, match=r"450–650 nm.*grid"):
        Spectrum.from_samples(wl, v)  # default policy: error
    held = Spectrum.from_samples(wl, v, extrapolate="hold")
    assert held.values[0] == pytest.approx(0.2) and held.values[-1] == pytest.approx(0.6)
    zero = Spectrum.from_samples(wl, v, extrapolate="zero")
    assert zero.values[0] == 0 and zero.values[-1] == 0
    assert zero.values[10] == pytest.approx(0.2)  # 450 nm is inside
    assert zero.values[50] == pytest.approx(0.6)  # 650 nm is inside
    inside = Spectrum.from_samples(wl, v, WavelengthGrid(450, 650, 50))
    np.testing.assert_allclose(inside.values, [0.2, 0.3, 0.4, 0.5, 0.6])


def test_error_policy_tolerates_only_rounding_at_the_data_ends():
    """A grid half a nanometre past the data is outside it (the end value would be held
    silently); a grid end that differs from the data's only by float rounding is inside."""
    wl, v = [400.0, 700.0], [0.2, 0.8]
    for grid in (WavelengthGrid(399.5, 700, 0.5), WavelengthGrid(400, 700.5, 0.5)):
        with pytest.raises(SpectralError, match=r"400–700 nm.*grid"):
            Spectrum.from_samples(wl, v, grid)
    # 0.1 + 0.2 = 0.30000000000000004: a relative error of 1e-16, far below the tolerance
    rounded = Spectrum.from_samples([0.1 + 0.2, 1.0], [0.5, 1.5], WavelengthGrid(0.3, 1.0, 0.1))
    np.testing.assert_allclose(rounded.values, np.linspace(0.5, 1.5, 8), rtol=1e-12)


def test_from_samples_rejects_non_increasing_wavelengths():
    with pytest.raises(SpectralError, match=r"increase strictly .*500 nm is followed by 500 nm"):
        Spectrum.from_samples([400, 500, 500, 700], [1, 2, 3, 4])
    with pytest.raises(SpectralError, match="increase strictly"):
        Spectrum.from_samples([700, 400], [1, 2])
    with pytest.raises(SpectralError, match="finite"):
        Spectrum.from_samples([400, 700], [1, np.inf])


def test_resample_to_one_nm_keeps_sample_values_and_is_linear():
    five = Spectrum(DEFAULT_GRID, np.linspace(0, 1, 61) ** 2, Quantity.REFLECTANCE)
    one = five.resample(WavelengthGrid(400, 700, 1))
    assert one.grid.count == 301
    np.testing.assert_allclose(one.values[::5], five.values, atol=1e-15)
    # halfway between 400 and 405 nm: the mean of the two samples
    assert one.values[2] == pytest.approx(0.6 * five.values[0] + 0.4 * five.values[1])
    assert one.quantity is Quantity.REFLECTANCE
    with pytest.raises(SpectralError):
        five.resample(WavelengthGrid(380, 700, 5))


def test_arithmetic():
    a = Spectrum(DEFAULT_GRID, np.full(61, 0.5), Quantity.REFLECTANCE, "a")
    light = Spectrum(DEFAULT_GRID, np.linspace(1, 2, 61), Quantity.ENERGY, "light")
    product = a * light
    np.testing.assert_allclose(product.values, 0.5 * np.linspace(1, 2, 61))
    assert product.quantity is Quantity.ENERGY  # reflectance × emission is emission
    np.testing.assert_allclose((light * a).values, product.values)
    np.testing.assert_allclose((2 * a).values, 1.0)
    np.testing.assert_allclose((a * 2).values, 1.0)
    np.testing.assert_allclose((a + a).values, 1.0)
    np.testing.assert_allclose((1 + a).values, 1.5)
    np.testing.assert_allclose((light - product).values, 0.5 * np.linspace(1, 2, 61))
    np.testing.assert_allclose((light / 2).values, np.linspace(0.5, 1, 61))
    np.testing.assert_allclose(a.scaled(3).values, 1.5)
    assert a.scaled(1, Quantity.RELATIVE).quantity is Quantity.RELATIVE
    other = Spectrum(WavelengthGrid(400, 700, 1), np.ones(301))
    with pytest.raises(SpectralError, match="different grids"):
        a * other
    with pytest.raises(TypeError):
        a * "x"


def test_integrate_is_the_rectangle_rule():
    s = Spectrum.constant(2.0, DEFAULT_GRID, Quantity.RELATIVE)
    assert s.integrate() == pytest.approx(2.0 * 61 * 5)
    ramp = Spectrum(WavelengthGrid(400, 700, 1), np.arange(301, dtype=float))
    assert ramp.integrate() == pytest.approx(sum(range(301)) * 1.0)


def test_photon_conversion_round_trip():
    s = Spectrum(DEFAULT_GRID, np.linspace(1, 3, 61), Quantity.ENERGY, "e")
    p = s.to_photons()
    assert p.quantity is Quantity.PHOTON
    np.testing.assert_allclose(p.values, s.values / photon_energy_j(DEFAULT_GRID.wavelengths))
    back = p.to_energy()
    assert back.quantity is Quantity.ENERGY
    np.testing.assert_allclose(back.values, s.values, rtol=1e-14)
    with pytest.raises(SpectralError, match="not energy"):
        p.to_photons()
    with pytest.raises(SpectralError, match="not photon"):
        s.to_energy()


def test_check_reflectance():
    ok = Spectrum.constant(1.0, DEFAULT_GRID)
    assert ok.check_reflectance() is ok
    values = np.full(61, 0.5)
    values[20] = 1.2
    with pytest.raises(SpectralError, match=r"found 1\.2 at 500 nm"):
        Spectrum(DEFAULT_GRID, values, Quantity.REFLECTANCE, "r").check_reflectance()


# --- mono lines ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("wl", "grid"),
    [
        (555.0, DEFAULT_GRID),
        (552.3, DEFAULT_GRID),
        (400.0, DEFAULT_GRID),
        (700.0, DEFAULT_GRID),
        (697.5, DEFAULT_GRID),
        (512.75, WavelengthGrid(400, 700, 1)),
    ],
)
def test_mono_line_has_unit_area_and_exact_centroid(wl, grid):
    line = mono_line(wl, grid)
    assert line.integrate() == pytest.approx(1.0, rel=1e-12)
    centroid = np.sum(line.values * grid.wavelengths) * grid.step
    assert centroid == pytest.approx(wl, rel=1e-12)
    assert np.count_nonzero(line.values) <= 2
    assert np.all(line.values >= 0)


def test_mono_line_outside_grid():
    with pytest.raises(SpectralError, match="outside the grid"):
        mono_line(720.0, DEFAULT_GRID)


# --- CSV ----------------------------------------------------------------------------------


def test_read_csv_with_comments_and_declared_quantity(tmp_path):
    path = write_text(
        tmp_path / "r.csv",
        "# a test reflectance\nwavelength_nm,reflectance\n380,0.1\n\n550,0.5\n"
        "# mid comment\n800,0.9\n",
    )
    s = read_csv(path)
    assert s.quantity is Quantity.REFLECTANCE
    assert s.values[0] == pytest.approx(0.1 + (20 / 170) * 0.4)
    assert s.values[30] == pytest.approx(0.5)


def test_read_csv_undeclared_quantity_uses_argument(tmp_path):
    path = write_text(tmp_path / "e.csv", "wavelength_nm,value\n400,1\n700,2\n")
    assert read_csv(path).quantity is Quantity.RELATIVE
    assert read_csv(path, quantity="energy").quantity is Quantity.ENERGY


@pytest.mark.parametrize(
    ("body", "line", "message"),
    [
        ("wavelength_nm,value\n400,1\n500,2\n500,3\n700,1\n", 4, "increase strictly"),
        ("wavelength_nm,value\n400,1\n600,2\n550,3\n700,1\n", 4, "increase strictly"),
        ("wavelength_nm,reflectance\n400,0.1\n550,-0.2\n700,0.3\n", 3, "negative value"),
        ("wavelength_nm,reflectance\n400,0.1\n550,0.5\n700,1.3\n", 4, "above 1"),
        ("wavelength_nm,value\n400,1\n550,x\n700,1\n", 3, "expected numbers"),
        ("wavelength_nm,value\n400,1\n550,1,2\n700,1\n", 3, "expected 2"),
        ("wavelength_nm,value\n400,1\n550,nan\n700,1\n", 3, "NaN"),
        ("# only comments\n400,1\n700,1\n", 2, "header"),
    ],
)
def test_read_csv_errors_name_file_and_line(tmp_path, body, line, message):
    path = write_text(tmp_path / "bad.csv", body)
    with pytest.raises(SpectralError, match=message) as info:
        read_csv(path)
    assert f"{path}:{line}:" in str(info.value)


def test_read_csv_range_and_missing(tmp_path):
    path = write_text(tmp_path / "short.csv", "wavelength_nm,value\n450,1\n650,1\n")
    with pytest.raises(SpectralError, match=r"short\.csv: data covers 450–650 nm"):
        read_csv(path)
    assert read_csv(path, extrapolate="hold").values[0] == 1
    with pytest.raises(SpectralError, match="cannot read"):
        read_csv(tmp_path / "missing.csv")
    empty = write_text(tmp_path / "empty.csv", "# nothing\n")
    with pytest.raises(SpectralError, match="empty"):
        read_csv(empty)


def test_spectrum_arithmetic_defines_or_refuses_mixed_quantities():
    grid = sp.WavelengthGrid(400, 700, 100)
    Q = sp.Quantity

    def spectrum(quantity, value=1.0):
        return sp.Spectrum(grid, np.full(4, value), quantity, quantity.value)

    energy, relative = spectrum(Q.ENERGY, 2.0), spectrum(Q.RELATIVE)
    photon, reflectance = spectrum(Q.PHOTON), spectrum(Q.REFLECTANCE, 0.5)
    # A sum of two quantities has no unit (it is not "energy").
    for a, b in ((energy, relative), (relative, energy), (energy, photon), (reflectance, energy)):
        with pytest.raises(SpectralError, match=r"'\+' needs spectra of one quantity"):
            a + b
        with pytest.raises(SpectralError, match="'-' needs spectra of one quantity"):
            a - b
    for a, b in ((energy, relative), (photon, energy), (relative, relative)):
        with pytest.raises(SpectralError, match="two emission spectra"):
            a * b
        with pytest.raises(SpectralError, match="two emission spectra"):
            a / b
    # Defined: one quantity adds; a reflectance scales an emission in either order.
    assert (energy + energy).quantity is Q.ENERGY and (energy - energy).values[0] == 0
    for emission in (energy, relative, photon):
        assert (emission * reflectance).quantity is emission.quantity
        assert (reflectance * emission).quantity is emission.quantity
        assert (emission / reflectance).quantity is emission.quantity
    np.testing.assert_allclose((energy / reflectance).values, 4.0)
    assert (reflectance * reflectance).quantity is Q.REFLECTANCE
    assert (3 * energy).quantity is Q.ENERGY and (energy + 1).values[0] == 3.0

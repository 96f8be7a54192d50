"""The naming syntax for spectra: every family resolves, unknown names get suggestions."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.constants as sc
from conftest import run_cli, write_text
from scipy.optimize import brentq

import spectral as sp
from spectral import DEFAULT_GRID, Quantity, SpectralError, WavelengthGrid, available, resolve
from spectral.spectra.library import colorchecker_names, shipped_dir, shipped_spectra

ONE_NM = WavelengthGrid(400, 700, 1)


def at(spectrum, wl):
    return float(spectrum.values[round((wl - spectrum.grid.start) / spectrum.grid.step)])


@pytest.mark.parametrize(
    ("name", "quantity"),
    [
        ("cie:D65", Quantity.RELATIVE),
        ("cie:A", Quantity.RELATIVE),
        ("cie:D50", Quantity.RELATIVE),
        ("cie:F2", Quantity.RELATIVE),
        ("cie:F7", Quantity.RELATIVE),
        ("cie:F11", Quantity.RELATIVE),
        ("cie:FL11", Quantity.RELATIVE),
        ("blackbody:2856", Quantity.ENERGY),
        ("mono:555", Quantity.RELATIVE),
        ("led:450", Quantity.RELATIVE),
        ("led:450:30", Quantity.RELATIVE),
        ("colorchecker:1", Quantity.REFLECTANCE),
        ("colorchecker:24", Quantity.REFLECTANCE),
        ("colorchecker:dark skin", Quantity.REFLECTANCE),
        ("colorchecker:Dark Skin", Quantity.REFLECTANCE),
        ("colorchecker:white 9.5", Quantity.REFLECTANCE),
        ("constant:0.5", Quantity.RELATIVE),
        ("gold", Quantity.REFLECTANCE),
        ("silver", Quantity.REFLECTANCE),
    ],
)
@pytest.mark.parametrize("grid", [DEFAULT_GRID, ONE_NM], ids=["5nm", "1nm"])
def test_every_family_resolves(name, quantity, grid):
    s = resolve(name, grid)
    assert s.grid == grid
    assert s.quantity is quantity
    assert s.values.shape == (grid.count,)
    assert np.all(np.isfinite(s.values)) and np.all(s.values >= 0) and s.values.max() > 0


def test_every_listed_name_resolves():
    names = available()
    assert set(names) >= {"cie", "blackbody", "mono", "led", "colorchecker", "constant", "shipped"}
    narrow = []
    for name in names["cie"]:
        try:
            s = resolve(name)
        except SpectralError as exc:
            # a few ISO 7589 tables stop before 700 nm: the default policy is an error
            assert "choose a grid inside" in str(exc), name
            narrow.append(name)
            s = resolve(name, WavelengthGrid(400, 560, 10))
        assert s.values.max() > 0, name
    assert len(narrow) <= 7 and all("ISO 7589" in n for n in narrow)
    assert len(names["colorchecker"]) == 24
    for entry in names["colorchecker"]:
        assert resolve(entry.split(" (")[0]).quantity is Quantity.REFLECTANCE
    assert {"gold", "silver", "copper", "aluminium", "brass"} <= set(names["shipped"])
    for name in names["shipped"]:  # reflectances, and the Cornell box light's emission
        role = "emission" if name == "cornell_light" else "reflectance"
        assert resolve(name, role=role).values.max() > 0
    for family in ("blackbody", "mono", "led", "constant"):
        example = names[family][0].split("e.g. ")[-1]
        assert resolve(example).values.max() > 0


def test_cie_f_aliases_match_colour_science_fl(colour):
    f2 = resolve("cie:F2")
    fl2 = resolve("cie:FL2")
    np.testing.assert_array_equal(f2.values, fl2.values)
    sd = colour.SDS_ILLUMINANTS["FL11"]
    f11 = resolve("cie:F11")
    assert at(f11, 610) == pytest.approx(sd[610])
    d65 = resolve("cie:D65")
    assert at(d65, 560) == pytest.approx(100.0)  # D65 is normalised to 100 at 560 nm


def test_colorchecker_by_number_and_name_agree(colour):
    patches = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]
    names = colorchecker_names()
    assert names[0] == "dark skin" and len(names) == 24
    one = resolve("colorchecker:1")
    np.testing.assert_array_equal(one.values, resolve("colorchecker:dark skin").values)
    assert at(one, 550) == pytest.approx(patches["dark skin"][550])
    assert at(resolve("colorchecker:15"), 650) == pytest.approx(patches["red"][650])


def test_blackbody_is_planck_radiance_per_nm():
    s = resolve("blackbody:2856")
    wl = DEFAULT_GRID.wavelengths * 1e-9
    expected = 2 * sc.h * sc.c**2 / wl**5 / np.expm1(sc.h * sc.c / (wl * sc.k * 2856)) * 1e-9
    np.testing.assert_allclose(s.values, expected, rtol=1e-12)


def test_mono_and_led_peaks():
    mono = resolve("mono:555")
    assert at(mono, 555) == pytest.approx(1 / 5) and mono.integrate() == pytest.approx(1)
    led = resolve("led:450", ONE_NM)
    assert led.grid.wavelengths[np.argmax(led.values)] == 450
    # Ohno (2005): g = exp(-((λ-λ0)/Δλ)²), S = (g + 2g⁵)/3; its FWHM is 2·sqrt(-ln g*)·Δλ
    # with g* + 2g*⁵ = 1.5, and the name's width is that FWHM.
    g_half = brentq(lambda g: g + 2 * g**5 - 1.5, 0.5, 1.0)
    assert 2 * np.sqrt(-np.log(g_half)) == pytest.approx(0.9218, abs=1e-4)
    for width in (20.0, 40.0):
        led = resolve(f"led:450:{width:g}", WavelengthGrid(400, 700, 0.1))
        above = led.grid.wavelengths[led.values >= led.values.max() / 2]
        assert above[-1] - above[0] == pytest.approx(width, abs=0.25)


def test_constant_takes_the_role():
    assert resolve("constant:0.5").quantity is Quantity.RELATIVE
    r = resolve("constant:0.5", role="reflectance")
    assert r.quantity is Quantity.REFLECTANCE
    np.testing.assert_array_equal(r.values, 0.5)
    with pytest.raises(SpectralError, match="in \\[0, 1\\]"):
        resolve("constant:1.5", role="reflectance")


def test_gold_reflectance_matches_the_data_readme():
    # /work/shared/data/README.md: Au at 450 / 550 / 650 nm = 0.386 / 0.847 / 0.940
    gold = resolve("gold", role="reflectance")
    for wl, expected in ((450, 0.386), (550, 0.847), (650, 0.940)):
        assert at(gold, wl) == pytest.approx(expected, abs=6e-4)
    copper = resolve("copper")
    for wl, expected in ((450, 0.553), (550, 0.634), (650, 0.941)):
        assert at(copper, wl) == pytest.approx(expected, abs=6e-4)


def test_shipped_spectra_are_found():
    folder = shipped_dir()
    assert folder.is_dir()
    assert (folder / "metals" / "Au.csv").is_file()
    assert "gold" not in shipped_spectra()  # made from the n, k table: one source


def test_csv_path_absolute_relative_and_base_dir(tmp_path, monkeypatch):
    path = write_text(tmp_path / "flat.csv", "wavelength_nm,value\n380,0.25\n780,0.25\n")
    s = resolve(str(path), role="reflectance")
    assert s.quantity is Quantity.REFLECTANCE
    np.testing.assert_allclose(s.values, 0.25)
    assert resolve("flat.csv", base_dir=tmp_path).values[0] == pytest.approx(0.25)
    monkeypatch.chdir(tmp_path)
    assert resolve("./flat.csv").values[0] == pytest.approx(0.25)
    with pytest.raises(SpectralError, match="does not exist"):
        resolve("missing.csv")


def test_roles_are_enforced():
    with pytest.raises(SpectralError, match="reflectance is expected"):
        resolve("cie:D65", role="reflectance")
    with pytest.raises(SpectralError, match="emission spectrum is expected"):
        resolve("colorchecker:3", role="emission")


@pytest.mark.parametrize(
    ("name", "suggestion"),
    [
        ("cie:D66", "cie:D65"),
        ("cie:D6", "cie:D65"),
        ("colorchecker:dark skn", "dark skin"),
        ("glod", "gold"),
        ("silvr", "silver"),
        ("ce:D65", "cie:D65"),
    ],
)
def test_unknown_names_get_suggestions(name, suggestion):
    with pytest.raises(SpectralError) as info:
        resolve(name)
    message = str(info.value)
    assert repr(name) in message
    assert f"did you mean '{suggestion}'" in message or f"'{suggestion}'" in message
    assert "spectral spectra list" in message


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("colorchecker:25", "1 to 24"),
        ("colorchecker:0", "1 to 24"),
        ("blackbody:-5", "positive"),
        ("blackbody:hot", "kelvin"),
        ("mono:x", "wavelength"),
        ("mono:800", "outside the grid"),
        ("led:450:0", "positive"),
        ("constant:-1", "negative"),
        ("constant:nan", "finite"),
        ("", "non-empty"),
        ("nothing-like-this", "unknown spectrum"),
    ],
)
def test_bad_names(name, message):
    with pytest.raises(SpectralError, match=message):
        resolve(name)


def test_grid_outside_the_data_range():
    with pytest.raises(SpectralError, match="choose a grid inside"):
        resolve("cie:D65", WavelengthGrid(250, 700, 5))
    with pytest.raises(SpectralError, match="choose a grid inside"):
        resolve("colorchecker:1", WavelengthGrid(360, 830, 5))


def test_spectra_list_shows_the_documented_cie_names():
    done = run_cli("spectra", "list")
    names = done.stdout.split()
    assert "cie:F11" in names and "cie:F2" in names
    assert "cie:FL11" not in names
    assert sp.resolve("cie:F11").values.tolist() == sp.resolve("cie:FL11").values.tolist()

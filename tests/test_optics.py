"""Refractive indices (spectral.optics.ior) and Snell/Fresnel (spectral.optics.fresnel),
held to catalogue values, analytic results and the published reference numbers."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import spectral as sp
from spectral.errors import SpectralError
from spectral.optics import (
    C_LINE_NM,
    D_LINE_NM,
    F_LINE_NM,
    brewster_angle,
    critical_angle,
    data_dir,
    fresnel_conductor,
    fresnel_dielectric,
    fresnel_dielectric_sp,
    glass_names,
    metal_names,
    normal_reflectance,
    parse_ior,
    reflect,
    refract,
)

GRID = np.arange(400.0, 701.0, 20.0)
PRISM_APEX = math.radians(60.0)


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_units(count: int, seed: int = 1) -> np.ndarray:
    return unit(np.random.default_rng(seed).normal(size=(count, 3)))


# --- refractive indices ----------------------------------------------------------------


@pytest.mark.parametrize("name", ["N-BK7", "BK7", "bk7", "n bk7"])
def test_schott_n_bk7_at_the_fraunhofer_lines(name):
    bk7 = parse_ior(name, "ior")
    assert bk7.name == "N-BK7"
    n = bk7.n([486.13, 587.56, 656.27])
    np.testing.assert_allclose(n, [1.522376, 1.516800, 1.514322], atol=1e-6)
    np.testing.assert_allclose(bk7.n([F_LINE_NM, D_LINE_NM, C_LINE_NM]), n, atol=1e-6)
    assert not bk7.is_conductor and np.all(bk7.k(GRID) == 0)
    assert bk7.dispersive(GRID) and not bk7.dispersive([550.0])


def test_shipped_glasses_match_their_catalogue_nd_and_abbe_number():
    # SCHOTT catalogue n_d and V_d (shared/data/README.md's table).
    catalogue = {
        "N-BAF10": (1.67003, 47.11),
        "N-FK51A": (1.48656, 84.47),
        "N-LASF9": (1.85025, 32.17),
        "N-SF5": (1.67271, 32.25),
        "N-SF10": (1.72828, 28.53),
        "N-SF11": (1.78472, 25.68),
    }
    for name, (nd, vd) in catalogue.items():
        glass = parse_ior(name.removeprefix("N-"))
        assert glass.name == name
        n_f, n_d, n_c = glass.n([F_LINE_NM, D_LINE_NM, C_LINE_NM])
        assert n_d == pytest.approx(nd, abs=3e-6)
        assert (n_d - 1) / (n_f - n_c) == pytest.approx(vd, abs=0.006)
    assert set(catalogue) < set(glass_names())
    assert parse_ior("fused silica").n(D_LINE_NM) == pytest.approx(1.458464, abs=1e-6)


def test_sellmeier_text_equals_the_shipped_glass_and_its_table():
    text = "sellmeier:1.03961212,0.231792344,1.01046945,0.00600069867,0.0200179144,103.560653"
    custom = parse_ior(text)
    np.testing.assert_allclose(custom.n(GRID), parse_ior("N-BK7").n(GRID), rtol=0, atol=1e-15)
    # pbrt's BK7 table is the same fit sampled every 22 nm from 300 nm: at its samples the
    # two agree exactly, between them linear interpolation is off by up to 7e-5 (at 400 nm).
    table = parse_ior(str(data_dir() / "glasses" / "BK7.csv"))
    assert table.range_nm == (300.0, 916.0)
    np.testing.assert_allclose(table.n([300.0, 586.0, 916.0]), custom.n([300.0, 586.0, 916.0]))
    np.testing.assert_allclose(table.n(GRID), custom.n(GRID), atol=7e-5)


def test_a_parsed_index_passes_through_with_its_new_field_and_policy():
    gold = parse_ior("gold", "a")
    again = parse_ior(gold, "b", extrapolate="hold")
    assert (again.where, again.extrapolate, again.name) == ("b", "hold", "Au")
    np.testing.assert_array_equal(again.nk(GRID), gold.nk(GRID))
    np.testing.assert_array_equal(again.nk(950.0), gold.nk(gold.range_nm[1]))


def test_constant_index_from_a_number_or_its_text():
    for value in (1.5, 1, "1.5", " 1.5 "):
        ior = parse_ior(value)
        assert np.all(ior.n(GRID) == float(value)) and np.all(ior.k(GRID) == 0)
        assert not ior.dispersive(GRID) and not ior.is_conductor
    assert parse_ior(1.33).n(np.zeros((2, 3)) + 500).shape == (2, 3)


def test_gold_at_650_nm_by_linear_interpolation():
    for name in ("Au", "gold", "GOLD"):
        n, k = parse_ior(name).nk(650.0)
        assert float(n) == pytest.approx(0.1678, abs=5e-5)
        assert float(k) == pytest.approx(3.1378, abs=5e-5)
    au = parse_ior("gold")
    assert au.is_conductor and au.name == "Au" and au.source.startswith("pbrt names no")
    assert set(metal_names()) == {"Ag", "Al", "Au", "Cu", "CuZn"}


def test_metal_normal_incidence_reflectance_matches_the_data_readme():
    table = {  # shared/data/README.md, R at 450 / 550 / 650 nm
        "Ag": (0.918, 0.960, 0.970),
        "Al": (0.924, 0.921, 0.912),
        "Au": (0.386, 0.847, 0.940),
        "Cu": (0.553, 0.634, 0.941),
        "CuZn": (0.434, 0.789, 0.887),
    }
    aliases = {"Ag": "silver", "Al": "aluminium", "Au": "gold", "Cu": "copper", "CuZn": "brass"}
    for metal, expected in table.items():
        n, k = parse_ior(metal).nk([450.0, 550.0, 650.0])
        np.testing.assert_allclose(np.round(normal_reflectance(n, k), 3), expected, atol=1e-12)
        assert parse_ior(aliases[metal]).name == metal


def test_metal_spectra_are_made_from_the_n_k_tables():
    """`gold`, `silver`, … come from the shipped n, k tables, one source (they were CSVs
    written by a script, rounded to 6 digits)."""
    from spectral.spectra.library import METAL_SPECTRA, available, resolve
    from spectral.spectra.spectrum import Quantity, WavelengthGrid

    assert set(METAL_SPECTRA) <= set(available()["shipped"])
    # brass's table is every 10 nm from 290 nm: on such a grid R is the table's exactly
    grid = WavelengthGrid(400, 700, 10)
    brass = resolve("brass", grid, "reflectance")
    n, k = parse_ior("CuZn").nk(grid.wavelengths)
    assert brass.quantity is Quantity.REFLECTANCE
    np.testing.assert_allclose(brass.values, normal_reflectance(n, k), rtol=0, atol=1e-15)
    # the values the old gold.csv held (its first and a middle row, 6 digits)
    au = parse_ior("Au")
    r = normal_reflectance(au.table_n, au.table_k)
    assert (au.table_nm[0], round(float(r[0]), 6)) == (298.75705, 0.375645)
    gold = resolve("gold", WavelengthGrid(450, 650, 100), "reflectance").values
    np.testing.assert_allclose(gold, [0.386, 0.847, 0.940], atol=1e-3)
    with pytest.raises(SpectralError, match=r"spectrum 'gold': data covers 298\.757"):
        resolve("gold", WavelengthGrid(200, 700, 10))
    held = resolve("gold", WavelengthGrid(200, 700, 10), extrapolate="hold").values
    assert held[0] == held[9] == pytest.approx(r[0])


def test_extrapolation_policy_outside_a_table():
    gold = parse_ior("Au", "materials[1].ior")
    with pytest.raises(SpectralError, match=r"materials\[1\]\.ior: Au has data for 298.757–885.6"):
        gold.n([300.0, 900.0])
    held = parse_ior("Au", extrapolate="hold")
    np.testing.assert_allclose(held.nk(900.0), held.nk(gold.range_nm[1]))
    np.testing.assert_allclose(held.nk(250.0), held.nk(gold.range_nm[0]))
    # "zero": no interface beyond the data (n = 1, k = 0 reflects nothing, as a zero spectrum)
    none = parse_ior("Au", extrapolate="zero")
    n, k = none.nk([650.0, 900.0])
    assert (n[1], k[1]) == (1.0, 0.0) and normal_reflectance(n, k)[1] == 0
    assert (n[0], k[0]) == tuple(gold.nk(650.0))
    # a catalogue glass holds within its stated validity range only (N-LASF9 from 365 nm)
    with pytest.raises(SpectralError, match="N-LASF9 has data for 365–2500 nm, but 360 nm"):
        parse_ior("LASF9", wavelengths_nm=np.arange(360.0, 831.0, 5.0))
    assert parse_ior("LASF9", extrapolate="hold").n(360.0) == parse_ior("LASF9").n(365.0)


def test_index_csv_with_and_without_k(tmp_path):
    (tmp_path / "film.csv").write_text("# my film\nwavelength_nm,n,k\n400,2.0,0.5\n700,1.0,0.2\n")
    (tmp_path / "glass.csv").write_text("wavelength_nm,n\n400,1.6\n700,1.5\n")
    film = parse_ior("film.csv", base_dir=tmp_path)
    np.testing.assert_allclose(film.nk(550.0), (1.5, 0.35))
    assert film.is_conductor and film.source == "my film"
    glass = parse_ior(str(tmp_path / "glass.csv"))
    assert glass.n(475.0) == pytest.approx(1.575) and not glass.is_conductor


# --- bad input (each a located SpectralError) ------------------------------------------


@pytest.mark.parametrize(
    ("value", "fragment"),
    [
        ("BK8", "unknown glass or metal 'BK8' (did you mean 'BK7'"),
        ("N-SF12", "(did you mean 'N-SF11'"),
        ("gould", "(did you mean 'gold'"),
        ("Ag2", "(did you mean 'Ag'"),
        (0, "expected n ≥ 1, a finite number (no glass has n < 1), found 0"),
        (-1.5, "found -1.5"),
        (float("nan"), "found nan"),
        ("nan", "found nan"),
        ("inf", "found inf"),
        (True, "expected a refractive index"),
        ([1.5], "expected a refractive index"),
        ("", "expected a refractive index"),
        ("sellmeier:1,2,3", "expected six finite numbers"),
        ("sellmeier:1,2,3,4,5,x", "expected six finite numbers"),
        ("sellmeier:1,0,0,0.01,0,nan", "expected six finite numbers"),
        # a pole at 447 nm, inside 400–700 nm (between two bands of the grid)
        ("sellmeier:1,0.2,1,0.006,0.2,100", "C = 0.2 µm² has a pole at 447.214 nm"),
        # negative B: n² = 1 − 0.5·0.16/0.15 < 1 at 400 nm
        ("sellmeier:-0.5,0,0,0.01,0.02,100", "give n = 0.68313 at 400 nm"),
        ("sellmeier:-2,0,0,0.01,0.02,100", "give n² = -1.13333 at 400 nm"),
        ("sellmeier:1e308,1e308,0,0.01,0.02,100", "give n = inf at 400 nm"),
    ],
)
def test_bad_ior_values_name_the_field(value, fragment):
    with pytest.raises(SpectralError) as caught:
        parse_ior(value, "scene.toml: [[materials]] 'glass': ior", wavelengths_nm=GRID)
    message = str(caught.value)
    assert message.startswith("scene.toml: [[materials]] 'glass': ior: ")
    assert fragment in message


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("wavelength_nm,n,k\n400,1.5,-0.1\n700,1.5,0\n", "bad.csv:2: k must not be negative"),
        ("wavelength_nm,n\n400,1.5\n700,0\n", "bad.csv:3: n must be above 0, found 0"),
        ("wavelength_nm,n\n400,-1\n700,1\n", "bad.csv:2: n must be above 0"),
        ("wavelength_nm,value\n400,1.5\n", "bad.csv:1: expected the header 'wavelength_nm,n'"),
        ("wavelength_nm,n,k,x\n400,1,1,1\n", "bad.csv:1: expected the header"),
        ("wavelength_nm,n,k\n400,1.5\n700,1.5,0\n", "bad.csv:2: expected 3 comma-separated"),
        ("wavelength_nm,n\n400,abc\n700,1\n", "bad.csv:2: expected numbers"),
        ("wavelength_nm,n\n400,nan\n700,1\n", "bad.csv:2: NaN or infinite"),
        ("wavelength_nm,n\n500,1.5\n400,1.5\n", "bad.csv:3: wavelengths (nm) must be positive"),
        ("wavelength_nm,n\n400,1.5\n", "at least two rows"),
        ("# only a comment\n", "at least two rows"),
        (b"\xff\xfe\x00bad", "binary data, not a text refractive index CSV"),
    ],
)
def test_bad_index_csv_names_file_and_line(tmp_path, text, fragment):
    path = tmp_path / "bad.csv"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(SpectralError) as caught:
        parse_ior("bad.csv", "materials[0].ior", base_dir=tmp_path)
    assert str(caught.value).startswith(f"materials[0].ior: {path}")
    assert fragment in str(caught.value)


def test_missing_index_csv_and_bad_wavelengths(tmp_path):
    with pytest.raises(
        SpectralError, match=r"ior: .*nothere\.csv: cannot read refractive index CSV: no such"
    ):
        parse_ior(str(tmp_path / "nothere.csv"))
    with pytest.raises(SpectralError, match="wavelengths must be finite and positive"):
        parse_ior("BK7").n([500.0, -1.0])
    with pytest.raises(SpectralError, match="extrapolate must be 'error', 'hold' or 'zero'"):
        parse_ior("BK7", extrapolate="clamp")  # type: ignore[arg-type]


def test_shipped_data_files_name_their_source():
    folder = data_dir()
    metals = sorted(p.stem for p in (folder / "metals").glob("*.csv"))
    glasses = sorted(p.stem for p in (folder / "glasses").glob("*.csv"))
    assert metals == ["Ag", "Al", "Au", "Cu", "CuZn"]
    assert glasses == ["BAF10", "BK7", "FK51A", "LASF9", "SF10", "SF11", "SF5", "sellmeier"]
    for path in [*(folder / "metals").glob("*.csv"), *(folder / "glasses").glob("*.csv")]:
        first = path.read_text(encoding="utf-8").splitlines()[0]
        assert first.startswith("# ") and ("pbrt" in first or "SCHOTT" in first), path


# --- Snell's law -----------------------------------------------------------------------


def test_refraction_keeps_snell_plane_and_unit_length():
    d = random_units(500, seed=2)
    n = random_units(500, seed=3)
    eta = np.random.default_rng(4).uniform(0.5, 1.9, size=500)
    t, tir = refract(d, n, eta)
    facing = np.where((np.sum(d * n, -1) > 0)[:, None], -n, n)
    ok = ~tir
    assert ok.sum() > 200 and tir.sum() > 20
    np.testing.assert_allclose(np.linalg.norm(t, axis=-1), 1.0, atol=1e-12)
    # the tangential component is scaled by eta: n₁ sin θ₁ = n₂ sin θ₂, same direction
    tangent = lambda v: v - np.sum(v * facing, -1, keepdims=True) * facing  # noqa: E731
    np.testing.assert_allclose(tangent(t)[ok], eta[ok, None] * tangent(d)[ok], atol=1e-12)
    # in the plane of d and n, and on the far side of the surface
    np.testing.assert_allclose(np.sum(t * np.cross(d, n), -1), 0.0, atol=1e-12)
    assert np.all(np.sum(t[ok] * facing[ok], -1) < 0)
    # total internal reflection exactly where η sin θ₁ > 1; there, the mirror direction
    sin_i = np.linalg.norm(np.cross(d, n), axis=-1)
    np.testing.assert_array_equal(tir, eta * sin_i > 1)
    np.testing.assert_allclose(t[tir], reflect(d, n)[tir], atol=1e-12)


def test_refraction_at_normal_incidence_goes_straight_and_the_normal_side_does_not_matter():
    d = np.array([0.0, 0.0, -1.0])
    for n in ([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]):
        t, tir = refract(d, n, 1 / 1.5)
        np.testing.assert_allclose(t, d, atol=1e-15)
        assert not tir


def test_refraction_broadcasts_rays_by_bands_and_reverses():
    bk7 = parse_ior("N-BK7")
    eta = 1.0 / bk7.n(GRID)  # air → glass, one per band
    d = random_units(7)[:, None, :]
    n = np.array([0.0, 0.0, 1.0])
    d = np.where(d[..., 2:] > 0, -d, d)  # all come from above
    t, tir = refract(d, n, eta)
    assert t.shape == (7, GRID.size, 3) and tir.shape == (7, GRID.size) and not tir.any()
    # the way back (glass → air) returns the incident direction: light paths reverse
    back, tir_back = refract(-t, n, 1.0 / eta)
    assert not tir_back.any()
    np.testing.assert_allclose(back, np.broadcast_to(-d, back.shape), atol=1e-12)


def test_critical_angle_and_total_internal_reflection_for_n_bk7():
    n_d = parse_ior("N-BK7").n(D_LINE_NM)
    theta_c = critical_angle(n_d, 1.0)
    assert math.degrees(theta_c) == pytest.approx(41.245, abs=5e-4)
    assert np.isnan(critical_angle(1.0, n_d))  # no TIR going into the denser medium
    n = np.array([0.0, 0.0, 1.0])
    angles = theta_c + np.array([-1e-6, 1e-6, 0.3])
    d = np.stack([np.sin(angles), np.zeros(3), np.cos(angles)], axis=-1)  # from inside, upwards
    t, tir = refract(d, n, n_d)
    assert tir.tolist() == [False, True, True]
    np.testing.assert_allclose(t[1:], reflect(d, n)[1:])
    assert fresnel_dielectric(np.cos(angles), n_d)[1:].tolist() == [1.0, 1.0]
    assert fresnel_dielectric(np.cos(angles[0]), n_d) < 1.0


def test_reflect_is_an_involution_and_mirrors_the_normal_component():
    d, n = random_units(100, seed=5), random_units(100, seed=6)
    r = reflect(d, n)
    np.testing.assert_allclose(reflect(r, n), d, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(np.sum(r * n, -1), -np.sum(d * n, -1), atol=1e-14)
    np.testing.assert_allclose(np.cross(r, n), np.cross(d, n), atol=1e-14)  # same tangent


def _prism_deviation(n_glass, incidence: float, rotation: np.ndarray) -> np.ndarray:
    """Deviation (radians) of a ray through a 60° prism, refracted at both faces in 3-D
    (the whole prism and ray turned by ``rotation``), per entry of ``n_glass``."""
    half = PRISM_APEX / 2
    entry = np.array([-math.cos(half), math.sin(half), 0.0])  # outward face normals
    exit_ = np.array([math.cos(half), math.sin(half), 0.0])
    along_entry = np.array([math.sin(half), math.cos(half), 0.0])  # towards the apex
    d = math.cos(incidence) * -entry + math.sin(incidence) * along_entry
    d, entry, exit_ = d @ rotation.T, entry @ rotation.T, exit_ @ rotation.T
    n_glass = np.atleast_1d(n_glass)
    inside, tir1 = refract(d, entry, 1.0 / n_glass)
    out, tir2 = refract(inside, exit_, n_glass)
    assert not tir1.any() and not tir2.any()
    return np.arccos(np.clip(out @ d, -1, 1))


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_prism_deviation_of_n_bk7():
    bk7 = parse_ior("N-BK7")
    n = bk7.n([587.56, 400.0, 700.0])
    deviation = np.degrees(_prism_deviation(n, math.radians(49.323), _rotation(7)))
    np.testing.assert_allclose(deviation, [38.647, 39.896, 38.319], atol=6e-4)
    assert deviation[1] - deviation[2] == pytest.approx(1.58, abs=5e-3)
    # at each band's own minimum-deviation incidence, n = sin((A + D)/2) / sin(A/2)
    n_grid = bk7.n(GRID)
    for n_band in n_grid:
        incidence = math.asin(n_band * math.sin(PRISM_APEX / 2))
        d_min = float(_prism_deviation(n_band, incidence, _rotation(8))[0])
        assert d_min == pytest.approx(2 * incidence - PRISM_APEX, abs=1e-9)
        recovered = math.sin((PRISM_APEX + d_min) / 2) / math.sin(PRISM_APEX / 2)
        assert recovered == pytest.approx(n_band, abs=1e-9)
        # and it is the minimum: a degree either side deviates more
        for other in (incidence - 0.02, incidence + 0.02):
            assert _prism_deviation(n_band, other, _rotation(8))[0] > d_min


# --- Fresnel ---------------------------------------------------------------------------


def test_fresnel_dielectric_at_normal_incidence_and_energy():
    n = parse_ior("N-SF11").n(GRID)
    np.testing.assert_allclose(fresnel_dielectric(1.0, 1 / n), ((n - 1) / (n + 1)) ** 2)
    np.testing.assert_allclose(fresnel_dielectric(1.0, n), ((n - 1) / (n + 1)) ** 2)
    assert fresnel_dielectric(1.0, 1 / 1.5) == pytest.approx(0.04)
    cos_i = np.linspace(0.0, 1.0, 101)[:, None]
    r = fresnel_dielectric(cos_i, 1 / n)
    assert r.shape == (101, GRID.size) and np.all((r >= 0) & (r <= 1))
    assert np.all(np.diff(r, axis=0) <= 1e-15)  # more reflection towards grazing
    np.testing.assert_allclose(r[0], 1.0)  # grazing: everything is reflected
    # R + T = 1 with T from the transmitted beam's power: T = (n₂cos θ₂)/(n₁cos θ₁)·|t|²
    # for each polarisation, t_s = 2n₁cos θ₁/(n₁cos θ₁ + n₂cos θ₂), t_p likewise.
    n1, n2 = 1.0, 1.5
    theta = np.linspace(0.0, 1.5, 31)
    cos_t = np.sqrt(1 - (n1 / n2 * np.sin(theta)) ** 2)
    c = np.cos(theta)
    ts = 2 * n1 * c / (n1 * c + n2 * cos_t)
    tp = 2 * n1 * c / (n2 * c + n1 * cos_t)
    ratio = n2 * cos_t / (n1 * c)
    rs, rp = fresnel_dielectric_sp(c, n1 / n2)
    np.testing.assert_allclose(rs + ratio * ts**2, 1.0, atol=1e-12)
    np.testing.assert_allclose(rp + ratio * tp**2, 1.0, atol=1e-12)
    # a ray's reflectance is the same from either side of the interface (Stokes relations)
    np.testing.assert_allclose(fresnel_dielectric(cos_t, n2 / n1), fresnel_dielectric(c, n1 / n2))


def test_brewster_angle_has_no_p_reflection():
    n = parse_ior("N-BK7").n(GRID)
    theta_b = brewster_angle(1.0, n)
    assert math.degrees(brewster_angle(1.0, 1.5)) == pytest.approx(56.30993, abs=1e-5)
    rs, rp = fresnel_dielectric_sp(np.cos(theta_b), 1 / n)
    np.testing.assert_allclose(rp, 0.0, atol=1e-28)
    assert np.all(rs > 0.1)
    # the reflected and refracted rays are perpendicular there
    d = np.stack([np.sin(theta_b), np.zeros_like(n), -np.cos(theta_b)], axis=-1)
    t, _ = refract(d, [0.0, 0.0, 1.0], 1 / n)
    np.testing.assert_allclose(np.sum(t * reflect(d, [0.0, 0.0, 1.0]), -1), 0.0, atol=1e-14)
    # inside the glass, Brewster's angle is the complement
    rs_in, rp_in = fresnel_dielectric_sp(np.cos(brewster_angle(n, 1.0)), n)
    np.testing.assert_allclose(rp_in, 0.0, atol=1e-28)
    np.testing.assert_allclose(rs_in, rs)  # the same interface, seen from the other side


def test_fresnel_conductor_normal_grazing_and_dielectric_limit():
    for metal in metal_names():
        n, k = parse_ior(metal).nk(GRID)
        np.testing.assert_allclose(fresnel_conductor(1.0, n, k), normal_reflectance(n, k))
        grazing = fresnel_conductor(np.array([1e-3, 1e-6, 0.0])[:, None], n, k)
        assert np.all(grazing[0] > 0.99) and np.all(grazing[1] > 1 - 1e-5)
        np.testing.assert_allclose(grazing[2], 1.0)
    cos_i = np.linspace(0.0, 1.0, 51)[:, None]
    n = np.array([1.2, 1.5, 2.4])
    np.testing.assert_allclose(
        fresnel_conductor(cos_i, n, 0.0), fresnel_dielectric(cos_i, 1 / n), atol=1e-14
    )
    # seen from water, index and reflectance are relative to it
    np.testing.assert_allclose(
        fresnel_conductor(cos_i, 1.5 * 1.33, 0.0, n_outside=1.33),
        fresnel_dielectric(cos_i, 1 / 1.5),
        atol=1e-14,
    )


def test_fresnel_conductor_equals_the_real_valued_closed_form():
    """Against the closed form with a² + b² (pbrt-v3 FrConductor, Born & Wolf)."""
    n, k = parse_ior("gold").nk(GRID)
    theta = np.linspace(0.0, 1.55, 40)[:, None]
    s2, c = np.sin(theta) ** 2, np.cos(theta)
    t0 = n**2 - k**2 - s2
    a2b2 = np.sqrt(t0**2 + 4 * n**2 * k**2)
    a = np.sqrt(0.5 * (a2b2 + t0))
    rs = (a2b2 + c**2 - 2 * a * c) / (a2b2 + c**2 + 2 * a * c)
    t3 = a2b2 * c**2 + s2**2
    t4 = 2 * a * c * s2
    rp = rs * (t3 - t4) / (t3 + t4)
    np.testing.assert_allclose(fresnel_conductor(c, n, k), 0.5 * (rs + rp), atol=1e-13)


def test_angle_helpers_refuse_bad_indices():
    with pytest.raises(SpectralError, match="n2: a refractive index must be"):
        critical_angle(1.5, 0.0)
    with pytest.raises(SpectralError, match="n1: a refractive index must be"):
        brewster_angle(float("nan"), 1.0)


def test_an_index_csv_is_read_by_the_bounded_reader(tmp_path):
    """A FIFO (no writer) is refused at once instead of hanging, like every other input."""
    fifo = tmp_path / "nk.csv"
    os.mkfifo(fifo)
    with pytest.raises(SpectralError, match=r"nk\.csv: .*FIFO .*expected a regular file"):
        parse_ior(str(fifo))


@pytest.mark.parametrize("value", [0.5, "0.99", "sellmeier:-0.5,0,0,0.01,0,0"])
def test_an_index_below_1_is_refused_alike_as_a_constant_and_as_sellmeier(value):
    from spectral.optics import parse_ior

    with pytest.raises(sp.SpectralError, match="expected n ≥ 1"):
        parse_ior(value, "s.toml: ior", wavelengths_nm=[400.0, 700.0])
    assert parse_ior(1.0, "ior").n(550.0) == 1.0  # n = 1 (no refraction) is allowed

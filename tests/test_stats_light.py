"""Statistics and light: non-finite and overflowing inputs are refused
by name, JSON output is always valid JSON, --extrapolate on `light` and `spectra show`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli, write_text

import spectral as sp
from spectral.errors import SpectralError
from spectral.files import json_text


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


# --- §2: statistics over object pixels, per-object tables, --objects / --exclude ----------

LABELS = ["plane 1 (floor)", "sphere 2 (dark skin)", "sphere 3 (cyan)", "lamp"]


def test_select_objects_by_label_material_or_kind_and_number():
    from spectral.analysis.compare import select_objects

    assert select_objects(LABELS) == (1, 2, 3)  # infinite planes are background by default
    assert select_objects(LABELS, objects=["all"]) == (0, 1, 2, 3)
    assert select_objects(LABELS, exclude=["Floor"]) == (1, 2, 3)
    assert select_objects(LABELS, objects=["sphere 2", "CYAN", "lamp"]) == (1, 2, 3)
    assert select_objects(LABELS, objects=["sphere 3 (cyan)", "floor"], exclude=["cyan"]) == (0,)
    with pytest.raises(SpectralError, match=r"--exclude 'flor': no such object \(did you mean"):
        select_objects(LABELS, exclude=["flor"])
    with pytest.raises(SpectralError, match=r"--objects 'teapot': no such object; expected"):
        select_objects(LABELS, objects=["teapot"])
    with pytest.raises(SpectralError, match="leave no objects"):
        select_objects(LABELS, objects=["lamp"], exclude=["lamp"])


def test_object_statistics_leave_out_the_background_and_excluded_objects():
    from spectral.analysis.compare import object_statistics

    ids = np.array([[-1, 0, 0, 0], [1, 1, 2, -1]])
    de = np.array([[99.0, 0.1, 0.1, 0.1], [4.0, 6.0, 2.0, 99.0]])
    every = object_statistics(de, ids, LABELS, objects=["all"])
    assert every.pixels == 6 and every.stats.mean == pytest.approx(12.3 / 6)
    assert object_statistics(de, ids, LABELS).stats.mean == pytest.approx(4.0)  # no plane
    without_floor = object_statistics(de, ids, LABELS, exclude=["floor"])
    assert without_floor.stats.mean == pytest.approx(4.0) and without_floor.stats.max == 6.0
    # The lamp is selected though not in view: it counts as an object, with no pixels.
    assert without_floor.describe() == (
        "3 of 4 objects (without plane 1 (floor)), 3 pixels; background left out"
    )
    rows = {r["name"]: r for r in without_floor.rows}
    assert set(rows) == set(LABELS[:3])  # the lamp is not in view: no row
    assert rows["plane 1 (floor)"]["included"] is False and rows[LABELS[2]]["included"]
    assert rows[LABELS[1]]["mean"] == pytest.approx(5.0) and rows[LABELS[1]]["count"] == 2
    with pytest.raises(SpectralError, match="cover no pixels"):
        object_statistics(de, ids, LABELS, objects=["lamp"])


def test_object_table_shows_the_worst_rows_then_the_left_out_ones():
    from spectral.analysis.compare import object_table

    rows = [
        {"id": i, "name": f"o{i}", "included": i != 0, "count": 1, "mean": m, "p95": m, "max": m}
        for i, m in enumerate([0.5, 3.0, 1.0, 9.0, 2.0])
    ]
    lines = object_table({"": rows}, limit=2, more="see x")
    assert [line.split()[0] for line in lines[1:4]] == ["o3", "o1", "o0"]
    assert lines[3].endswith("(left out)")
    assert lines[4] == "  … 2 more object(s) (see x)"
    # Several groups: sorted by the largest mean over the groups.
    other = [dict(r, mean=10 - r["mean"]) for r in rows]
    lines = object_table({"A": rows, "B": other}, limit=None)
    assert lines[0].split() == "object pixels A mean A max B mean B max".split()
    assert [line.split()[0] for line in lines[1:]] == [
        "o0",
        "o2",
        "o3",
        "o4",
        "o1",
    ]  # o2, o3 tie: by id


@pytest.fixture(scope="module")
def two_lights(tmp_path_factory):
    """two_lights at 64x48, both models, rendered by the command line with --exclude floor."""
    folder = tmp_path_factory.mktemp("two_lights")
    done = run_cli(
        "render", "two_lights", "--out", folder / "shot.exr", "--model", "both",
        "--resolution", "64x48", "--exclude", "floor", cwd=folder,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return folder, done


def independent_delta_e(folder):
    """ΔE 2000 per pixel and the object ids, straight from the two EXRs."""
    a = sp.read_exr(folder / "shot.spectral-model.exr")
    b = sp.read_exr(folder / "shot.rgb-model.exr")
    de = sp.delta_e(a.rgb.astype(np.float64), b.rgb.astype(np.float64), "srgb-linear")
    return de, a.object_id, list(a.object_names)


def test_render_both_reports_object_pixels_without_the_excluded(two_lights):
    folder, done = two_lights
    de, ids, names = independent_delta_e(folder)
    floor = names.index("plane 5 (floor)")
    assert (ids == -1).any()  # some background in view, which must not count
    expected = de[(ids >= 0) & (ids != floor)]
    headline = next(line for line in done.stdout.splitlines() if line.startswith("ΔE 2000"))
    assert "over 4 of 5 objects (without plane 5 (floor))" in headline
    assert f"{expected.size} pixels" in headline
    assert f"mean {expected.mean():.3f}" in headline and f"max {expected.max():.3f}" in headline
    table = done.stdout.splitlines()
    worst = table[table.index(headline) + 2].split("  ")
    cyan = de[ids == names.index("patch 18 (cyan)")]
    assert worst[1].strip() == "patch 18 (cyan)"  # the blue LED on the cyan sphere: worst
    assert float(worst[-3]) == pytest.approx(cyan.mean(), abs=5e-4)
    assert any(line.rstrip().endswith("(left out)") and "floor" in line for line in table)


def test_render_unknown_object_fails_before_rendering(tmp_path):
    done = run_cli(
        "render", "two_lights", "--out", tmp_path / "x.exr", "--model", "both",
        "--resolution", "16x12", "--objects", "cyan,ptach 7",
    )  # fmt: skip
    assert done.returncode == 2
    assert "--objects 'ptach 7': no such object (did you mean 'patch 7'" in done.stderr
    assert list(tmp_path.iterdir()) == []
    single = run_cli("render", "two_lights", "--out", tmp_path / "x.exr", "--exclude", "floor")
    assert single.returncode == 2 and "--model both" in single.stderr


def test_compare_defaults_to_object_pixels_and_takes_objects(two_lights, tmp_path):
    folder, _ = two_lights
    de, ids, names = independent_delta_e(folder)
    a, b = folder / "shot.spectral-model.exr", folder / "shot.rgb-model.exr"
    every = run_cli("compare", a, b, "--json")
    report = strict_json(every.stdout)
    headline = (ids >= 0) & (ids != names.index("plane 5 (floor)"))  # planes: background
    assert report["pixels"] == int(headline.sum()) < ids.size
    assert report["stats"]["mean"] == pytest.approx(de[headline].mean(), rel=1e-6)
    assert [r["name"] for r in report["regions"]] == names
    picked = run_cli("compare", a, b, "--objects", "cyan", "--objects", "orange", "--out", tmp_path)
    assert picked.returncode == 0, picked.stderr
    saved = strict_json((tmp_path / "stats.json").read_text())
    chosen = np.isin(ids, [names.index("patch 18 (cyan)"), names.index("patch 7 (orange)")])
    assert saved["stats"]["mean"] == pytest.approx(de[chosen].mean(), rel=1e-6)
    assert saved["included"] == ["patch 18 (cyan)", "patch 7 (orange)"]
    assert [r["included"] for r in saved["regions"]] == [False, True, True, False, False]
    assert "(only patch 18 (cyan), patch 7 (orange))" in picked.stdout
    wrong = run_cli("compare", a, b, "--exclude", "flor")
    assert wrong.returncode == 2 and "did you mean 'floor'" in wrong.stderr


def test_demo_headline_is_over_the_patch_spheres(tmp_path):
    out = tmp_path / "demo"
    done = run_cli("demo", "--out", out, "--resolution", "64x48", "--quiet")
    assert done.returncode == 0, done.stderr
    saved = strict_json((out / "stats.json").read_text())
    f11 = saved["cie:F11"]
    assert f11["excluded"] == ["plane 1 (floor)"] and len(f11["included"]) == 24
    assert len(f11["objects"]) == 25  # every object's row, the floor's too
    patches = [r for r in f11["objects"] if r["included"]]
    count = sum(r["count"] for r in patches)
    assert f11["pixels"] == count
    mean = sum(r["mean"] * r["count"] for r in patches) / count
    assert f11["stats"]["mean"] == pytest.approx(mean, rel=1e-9)
    lines = done.stdout.splitlines()
    headline = next(line.split() for line in lines if line.startswith("cie:F11"))
    assert float(headline[1]) == pytest.approx(f11["stats"]["mean"], abs=5e-4)
    floor = next(r for r in f11["objects"] if not r["included"])
    assert floor["mean"] < 0.2 < f11["stats"]["mean"]  # the floor hid the patches' ΔE
    start = lines.index("per object, worst first:") + 2
    rows = lines[start : start + 10]
    f11_means = [float(line.split()[-2]) for line in rows]
    assert f11_means == sorted(f11_means, reverse=True)
    assert (
        lines[start + 10].strip().startswith("plane 1 (floor)")
        and "(left out)" in lines[start + 10]
    )
    assert lines[start + 11].strip().startswith("… 14 more object(s)")


# --- §2: `spectral light`: full-range power and light-quality metrics ---------------------


def planck_radiance(wavelength_nm, temperature_k):
    """Planck's law, W·sr⁻¹·m⁻²·nm⁻¹, from scipy's constants (independent of the package)."""
    from scipy.constants import Boltzmann as k
    from scipy.constants import c, h

    lam = np.asarray(wavelength_nm) * 1e-9
    return 2 * h * c**2 / lam**5 / np.expm1(h * c / (lam * k * temperature_k)) * 1e-9


def test_blackbody_full_range_is_stefan_boltzmann():
    from scipy.constants import Stefan_Boltzmann
    from scipy.integrate import quad

    done = run_cli("light", "blackbody:2856", "--power", "100", "--json")
    assert done.returncode == 0, done.stderr
    data = strict_json(done.stdout)
    full = data["full_range"]
    total = Stefan_Boltzmann * 2856**4 / np.pi  # W·sr⁻¹·m⁻² over all wavelengths
    assert quad(planck_radiance, 10, 1e6, args=(2856,), limit=200)[0] == pytest.approx(total, 1e-6)
    share = quad(planck_radiance, 400, 700, args=(2856,))[0] / total
    assert share == pytest.approx(0.0653, abs=5e-4)  # a 2856 K lamp: 6.5 % visible
    # The grid's share by the rule its power is counted by: Σ B·Δλ over the 5 nm samples.
    share = planck_radiance(np.arange(400, 701, 5), 2856).sum() * 5 / total
    assert full["radiant_flux_w"] == pytest.approx(100 / share, rel=1e-4)
    assert full["range_nm"] is None and "Stefan–Boltzmann" in full["description"]


def test_total_power_puts_its_share_in_the_grid():
    given = strict_json(run_cli("light", "blackbody:2856", "--total-power", "100", "--json").stdout)
    share = given["full_range"]["share_in_grid"]
    assert given["radiant_flux_w"] == pytest.approx(100 * share, rel=1e-12)
    assert given["full_range"]["radiant_flux_w"] == pytest.approx(100, rel=1e-12)
    per_watt = sp.light_budget(sp.resolve("blackbody:2856"), 1.0)
    assert given["luminous_flux_lm"] == pytest.approx(100 * share * per_watt.luminous_flux_lm)
    text = run_cli("light", "blackbody:2856", "--total-power", "100").stdout
    assert "full range          100 W over all wavelengths" in text
    both = run_cli("light", "cie:A", "--power", "1", "--total-power", "1")
    assert both.returncode == 2 and "not allowed with" in both.stderr
    bad = run_cli("light", "cie:A", "--total-power", "inf")
    assert bad.returncode == 2 and "--total-power inf" in bad.stderr


def test_full_range_of_a_cie_table_is_its_own_data(colour):
    data = strict_json(run_cli("light", "cie:D65", "--power", "1", "--json").stdout)
    d65 = colour.SDS_ILLUMINANTS["D65"]
    wl, v = d65.wavelengths, d65.values
    inside = (wl >= 400) & (wl <= 700)
    share = v[inside].sum() / v.sum()  # both Σ v·Δλ on 5 nm samples
    assert data["full_range"]["range_nm"] == [300.0, 780.0]
    assert data["full_range"]["share_in_grid"] == pytest.approx(share, rel=1e-12)
    # A line or a flat spectrum has nothing beyond the grid.
    for name in ("mono:555", "constant:1"):
        assert (
            strict_json(run_cli("light", name, "--power", "1", "--json").stdout)["full_range"]
            is None
        )


@pytest.mark.parametrize("name", ["cie:F11", "cie:A", "cie:LED-B3"])
def test_light_quality_is_colour_sciences(colour, name):
    sd = colour.SDS_ILLUMINANTS[name.removeprefix("cie:").replace("F11", "FL11")]
    quality = strict_json(run_cli("light", name, "--power", "1", "--json").stdout)["light_quality"]
    from spectral.colour_science import quiet

    with quiet():  # colour-science's "Aligning ..." warnings
        uv = colour.xy_to_UCS_uv(colour.XYZ_to_xy(colour.sd_to_XYZ(sd.copy())))
        cct, duv = colour.temperature.uv_to_CCT(uv, method="Ohno 2013")
        cri = colour.colour_rendering_index(sd.copy(), additional_data=True)
        # A copy: TM-30 trims a spectrum that starts before 380 nm in place (colour 0.4.7).
        tm30 = colour.colour_fidelity_index(
            sd.copy(), additional_data=True, method="ANSI/IES TM-30-18"
        )
    assert quality["cct_k"] == pytest.approx(cct, abs=0.5)
    assert quality["duv"] == pytest.approx(duv, abs=2e-5)
    assert quality["cri_ra"] == pytest.approx(cri.Q_a, abs=1e-6)
    assert quality["cri_r9"] == pytest.approx(cri.Q_as[9].Q_a, abs=1e-6)
    assert quality["tm30_rf"] == pytest.approx(tm30.R_f, abs=1e-6)
    assert quality["tm30_rg"] == pytest.approx(tm30.R_g, abs=1e-6)
    assert quality["range_nm"] == [float(sd.shape.start), float(sd.shape.end)]
    assert quality["notes"] == {}


def test_light_quality_of_known_lights():
    def quality(name):
        return strict_json(run_cli("light", name, "--power", "1", "--json").stdout)["light_quality"]

    planck = quality("blackbody:2856")  # the reference illuminant itself
    assert planck["cct_k"] == pytest.approx(2856, abs=1)
    assert abs(planck["duv"]) < 1e-4
    for key in ("cri_ra", "cri_r9", "tm30_rf", "tm30_rg"):
        assert planck[key] == pytest.approx(100, abs=0.01)
    f11 = quality("cie:F11")  # a triphosphor lamp: good Ra, poor R9 (CIE 15 tables)
    assert f11["cct_k"] == pytest.approx(4000, abs=5)
    assert f11["cri_ra"] == pytest.approx(83, abs=0.5) and f11["cri_r9"] < 30


@pytest.mark.parametrize(
    ("name", "reason"),
    [
        ("mono:555", "not a white light"),
        ("led:450", "not a white light"),
        # Deep red lies near the Planckian locus's end, but below 1000 K.
        ("mono:610", "CCT 909.5 K is outside 1000–100000 K"),
    ],
)
def test_coloured_lights_have_no_cct_or_rendering_index(name, reason):
    done = run_cli("light", name, "--power", "1", "--json")
    assert done.returncode == 0, done.stderr
    quality = strict_json(done.stdout)["light_quality"]
    assert (abs(quality["duv"]) > 0.05) == (reason == "not a white light")
    for key in ("cct_k", "cri_ra", "cri_r9", "tm30_rf", "tm30_rg"):
        assert quality[key] is None and reason in quality["notes"][key]
    text = run_cli("light", name, "--power", "1").stdout
    assert "CIE 13.3 Ra, CIE 13.3 R9, TM-30-18 Rf, TM-30-18 Rg: undefined" in text


def test_an_amber_line_near_the_locus_renders_colours_badly():
    """A 590 nm line (as a low-pressure sodium lamp) sits near the Planckian locus, so its
    CCT and indices are defined, and Ra is negative, as quoted for sodium lamps (≈ −44)."""
    quality = strict_json(run_cli("light", "mono:590", "--power", "1", "--json").stdout)
    quality = quality["light_quality"]
    assert 1500 < quality["cct_k"] < 2000 and abs(quality["duv"]) < 0.05
    assert -60 < quality["cri_ra"] < -30 and quality["cri_r9"] < -300
    assert quality["tm30_rf"] < 5


def test_a_scale_factor_changes_neither_the_share_nor_the_quality():
    plain, *scaled = (
        strict_json(run_cli("light", name, "--power", "1", "--json").stdout)
        for name in ("cie:A", "3*cie:A", "cie:A*0.5")
    )
    for other in scaled:
        assert other["full_range"]["share_in_grid"] == pytest.approx(
            plain["full_range"]["share_in_grid"], rel=1e-12
        )
        assert other["light_quality"]["cri_ra"] == pytest.approx(plain["light_quality"]["cri_ra"])


# --- §2: experiment figures ---------------------------------------------------------------


def experiment(name: str):
    import importlib
    import sys

    scripts = str(Path(__file__).resolve().parent.parent / "scripts")
    if scripts not in sys.path:
        sys.path.insert(0, scripts)
    return importlib.import_module(name)


@pytest.fixture
def figures(monkeypatch):
    """The matplotlib figures experiments save, kept open for inspection."""
    common = experiment("experiment_common")
    saved = {}
    real = common.save_figure

    def keep(fig, path, dpi=100):
        saved[Path(path).name] = fig
        return real(fig, path, dpi)

    monkeypatch.setattr(common, "save_figure", keep)
    monkeypatch.setattr(common.pyplot(), "close", lambda *a, **k: None)
    return saved


def test_metamerism_small_run_finds_the_full_runs_pair(tmp_path, figures):
    exp = experiment("exp_metamerism")
    summary = exp.run(tmp_path, small=True, workers=1, progress=False)
    c = summary["construction"]
    # The full run's pair (docs/experiments.md: ΔE 19 under A, 23 under F11): the search
    # covers all 24 patches at --small too (it was 4 patches, which found patch 2 and ΔE 16.6).
    assert (c["patch"], c["centre_nm"], c["sigma_nm"]) == (21, 600, 35.0)
    assert summary["lights"]["cie:A"]["delta_e2000"] == pytest.approx(19.06, abs=0.01)
    assert summary["lights"]["cie:F11"]["delta_e2000"] == pytest.approx(23.39, abs=0.01)
    # No other patch, centre, width or sign beats it (the scalar ΔE of each patch's best).
    grid = sp.DEFAULT_GRID
    projector = exp.metameric_black_basis(grid)
    wl = grid.wavelengths
    r1 = sp.resolve("colorchecker:21", grid, "reflectance")
    black = projector @ np.exp(-0.5 * ((wl - 600) / 35.0) ** 2)
    r2 = sp.Spectrum(grid, r1.values + c["scale"] * black, r1.quantity, "R2")
    assert exp.colorimetric_delta_e(r1, r2, "cie:A") == pytest.approx(19.06, abs=0.01)
    fig = figures["metamerism.png"]
    assert any("Why the rendered ΔE differs from the colorimetric one" in t.get_text()
               for t in fig.texts)  # fmt: skip
    titles = [ax.get_title() for ax in fig.axes]
    a = summary["lights"]["cie:A"]
    assert any(
        f"rendered ΔE00 {a['render_delta_e_spectral']:.2f}" in t and "colorimetric ΔE00 19.06" in t
        for t in titles
    )


def test_photon_budget_bars_start_at_zero_and_state_the_camera(tmp_path, figures):
    exp = experiment("exp_photon_budget")
    exp.run(tmp_path, small=True, progress=False, pixel_sr=2e-9, aperture_m2=3e-4, exposure_s=0.5)
    fig = figures["photon_budget.png"]
    bars = [ax for ax in fig.axes if ax.patches]
    assert len(bars) == 3
    for ax in bars:
        heights = [p.get_height() for p in ax.patches]
        assert ax.get_ylim()[0] == 0 and ax.get_ylim()[1] >= max(heights)
    title = fig.get_suptitle()
    assert "Ω = 2e-09 sr" in title and "A = 0.0003 m²" in title and "t = 0.5 s" in title


def test_objects_need_renders_with_object_ids(tmp_path):
    write_raw_rgb_exr(tmp_path / "a.exr", np.full((4, 6, 3), 0.25))
    write_raw_rgb_exr(tmp_path / "b.exr", np.full((4, 6, 3), 0.5))
    plain = run_cli("compare", tmp_path / "a.exr", tmp_path / "b.exr", "--json")
    report = strict_json(plain.stdout)
    assert report["pixels"] == 24 and "no common object ids" in report["statistics_over"]
    done = run_cli("compare", tmp_path / "a.exr", tmp_path / "b.exr", "--exclude", "floor")
    assert done.returncode == 2 and "a.exr: the render carries no object ids" in done.stderr


def test_grid_samples_beyond_the_data_count_in_the_full_range(colour):
    """F11's table starts at 380 nm; on 360–700 nm with held ends the grid adds 360–375 nm
    (four samples of the 380 nm value, 5 nm each) to both the grid's part and the whole."""
    argv = ("light", "cie:F11", "--power", "1", "--grid", "360:700:5", "--json")
    held = strict_json(run_cli(*argv, "--extrapolate", "hold").stdout)["full_range"]
    sd = colour.SDS_ILLUMINANTS["FL11"]
    wl, v = sd.wavelengths, sd.values
    extra = 4 * v[0] * 5.0
    inside = wl <= 700
    expected = (v[inside].sum() * 5.0 + extra) / (v.sum() * 5.0 + extra)
    assert held["share_in_grid"] == pytest.approx(expected, rel=1e-12)
    assert held["range_nm"] == [380.0, 780.0]

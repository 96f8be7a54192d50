"""The prefiltered RGB model (Ward & Eydelberg-Vileshin 2002) and the interreflection
experiment: exact for the first bounce and not beyond, the same as the RGB
model under the space's white, only with the path integrator; the experiment's analytic
chains against colour-science, and its --small run's properties."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

import spectral as sp
from spectral.rgbmodel.inputs import prefiltered_colour
from spectral.scene.loader import example_scenes_dir

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"
sys.path.insert(0, str(SCRIPTS))
os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import exp_interreflection as exp  # noqa: E402


def box(depth: int, integrator: str = "path", light: str = "cie:F11") -> sp.Scene:
    data = exp.room_scene("cornell", light, "srgb-linear", depth, small=True)
    data["settings"]["integrator"] = integrator
    data["camera"]["resolution"] = [12, 12]
    return sp.scene_from_dict(data, "box.toml", example_scenes_dir())


def models(depth: int) -> dict[str, np.ndarray]:
    result = sp.render(box(depth), ("spectral", "rgb", "prefiltered"), progress=False)
    return {m: result.images[m].astype(np.float64) for m in result.images}


def mean_delta_e(images: dict[str, np.ndarray], model: str) -> float:
    k = 1.0 / images["spectral"].max()  # one exposure for both
    return float(sp.delta_e(images["spectral"] * k, images[model] * k).mean())


def test_prefiltered_is_exact_for_the_first_bounce_and_not_beyond():
    one = models(1)
    np.testing.assert_allclose(one["prefiltered"], one["spectral"], rtol=1e-5, atol=1e-9)
    assert mean_delta_e(one, "rgb") > 0.1  # F11 is not the space's white
    two = models(2)
    assert mean_delta_e(two, "prefiltered") > 0.01
    # the first bounce is in the deeper image too: deeper paths only add light
    assert (two["spectral"] >= one["spectral"] - 1e-6).all()


def test_prefiltered_under_the_space_white_is_the_rgb_model():
    grid = sp.WavelengthGrid.parse("400:700:20")
    projection = sp.Projection.create(grid, "cie1931", "srgb-linear")
    red = sp.resolve("colorchecker:15", grid, "reflectance")
    d65 = sp.resolve("cie:D65", grid, "emission").values * 3.0  # scale does not matter
    np.testing.assert_allclose(
        prefiltered_colour(red, d65, projection), projection.reflectance_rgb(red), rtol=1e-12
    )


def test_the_scene_light_sums_every_light_and_emitter():
    scene = box(1)
    light = sp.resolve("cie:F11", scene.grid, "emission")
    total = scene.light_spectrum()
    # one emitter: its emission, F11's shape
    np.testing.assert_allclose(total / total.max(), light.values / light.values.max(), rtol=1e-9)


def test_prefiltered_needs_the_path_integrator():
    with pytest.raises(
        sp.SpectralError, match='prefiltered RGB model renders with integrator = "path"'
    ):
        sp.render(box(1, integrator="direct"), ("spectral", "prefiltered"), progress=False)


def independent_chain(wall: str, light: str, space_name: str, n: int, grid) -> tuple:
    """ΔE 2000 of n bounces, RGB and prefiltered vs spectral, from colour-science's CMFs,
    matrices, L*a*b* and ΔE (the spectra read as the experiment reads them)."""
    import colour

    shape = colour.SpectralShape(grid.start, grid.stop, grid.step)
    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape).values
    cs = colour.RGB_COLOURSPACES[{"srgb-linear": "sRGB", "acescg": "ACEScg"}[space_name]]
    white_xy = cs.whitepoint

    def xyz(values):
        return values @ cmf / cmf[:, 1].sum()

    def rgb(values):
        return cs.matrix_XYZ_to_RGB @ xyz(values)

    def lab(rgb_values):
        # the exact inverse: colour-science rounds sRGB's RGB→XYZ matrix to 4 decimals
        return colour.XYZ_to_Lab(np.linalg.solve(cs.matrix_XYZ_to_RGB, rgb_values), white_xy)

    e = sp.resolve(exp.light_spectrum(light), grid, "emission").values
    e = e / xyz(e)[1]
    rho = sp.resolve(f"cornell_{wall}", grid, "reflectance").values
    exact = lab(rgb(e * rho**n))
    pre = rgb(e) * (rgb(e * rho) / rgb(e)) ** n
    d65 = colour.SDS_ILLUMINANTS["D65"].copy().align(shape).values
    plain = rgb(e) * (rgb(rho * d65) / rgb(d65)) ** n
    de = colour.delta_E
    return float(de(exact, lab(plain), method="CIE 2000")), float(
        de(exact, lab(pre), method="CIE 2000")
    )


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("interreflection")
    return exp.run(out, small=True, workers=1, progress=False), out


def test_analytic_chains_match_colour_science(small_run):
    summary, _ = small_run
    grid = sp.WavelengthGrid.parse(exp.SMALL_GRID)
    checked = 0
    for row in summary["chain"]:
        if row["light"] == "cie:F11" or row["bounces"] not in (1, 2, 8):
            continue
        rgb_de, pre_de = independent_chain(row["wall"], row["light"], row["space"],
                                           row["bounces"], grid)  # fmt: skip
        if row["space"] == "srgb-linear":  # the plain model's white: D65 in sRGB only
            assert row["rgb"] == pytest.approx(rgb_de, rel=1e-6, abs=1e-9)
        assert row["prefiltered"] == pytest.approx(pre_de, rel=1e-6, abs=1e-9)
        checked += 1
    assert checked == 2 * 2 * 3 * 3
    # exact for one bounce, not for two; the red chain differs by ΔE > 2 after 2 bounces
    one = [r for r in summary["chain"] if r["bounces"] == 1]
    assert max(r["prefiltered"] for r in one) < 1e-6
    red2 = next(r for r in summary["chain"] if (r["wall"], r["light"], r["space"],
                r["bounces"]) == ("red", "cornell", "srgb-linear", 2))  # fmt: skip
    assert red2["rgb"] > 2 and red2["prefiltered"] > 2


def test_small_run_curves(small_run):
    summary, out = small_run
    curves = summary["curves"]
    assert len(curves) == 2 * 3 * 2 * 2 and summary["depths"] == list(range(1, 9))
    for key, values in curves.items():
        assert len(values) == 8 and all(v >= 0 for v in values)
        if key.endswith("|prefiltered"):
            assert values[0] < 1e-3, key  # exact first bounce
            assert values[-1] > values[0], key
    # under D65 in sRGB the scene's light is the space's white: both RGB models agree
    for room in exp.ROOMS:
        a = curves[f"{room}|cie:D65|srgb-linear|rgb"]
        b = curves[f"{room}|cie:D65|srgb-linear|prefiltered"]
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)
    # the RGB model errs from the first bounce under a light that is not the white
    assert curves["cornell|cornell|srgb-linear|rgb"][0] > 0.1
    for name in ("interreflection.png", "interreflection.csv", "interreflection_chain.csv",
                 "interreflection.json"):  # fmt: skip
        assert (out / name).stat().st_size > 0


# --- scripts/bench_path.py ---------------------------------------------------------------


def test_bench_path_time_to_error_interpolates_in_log_log():
    import bench_path

    rows = [(1, 1.0, 4.0), (4, 4.0, 2.0), (16, 16.0, 1.0)]
    # ΔE ∝ t^(-1/2): ΔE 2√2 lies half-way (in log) between 1 s and 4 s, so at 2 s
    assert bench_path.time_to(rows, 2 * 2**0.5) == pytest.approx(2.0, rel=1e-12)
    assert bench_path.time_to(rows, 1.0) == pytest.approx(16.0)
    assert bench_path.time_to(rows, 0.5) is None
    assert bench_path.time_to(rows, 5.0) == 1.0  # the first render is already below


def test_bench_path_error_at_equal_time_interpolates_in_log_log():
    import bench_path

    rows = [(1, 1.0, 4.0), (4, 4.0, 2.0), (16, 16.0, 1.0)]
    assert bench_path.error_at(rows, 2.0) == pytest.approx(2 * 2**0.5, rel=1e-12)
    assert bench_path.error_at(rows, 16.0) == pytest.approx(1.0)
    assert bench_path.error_at(rows, 0.5) is None and bench_path.error_at(rows, 17.0) is None


def test_bench_path_runs_small_without_mitsuba(monkeypatch, capsys, tmp_path):
    import bench_path

    monkeypatch.setenv("SPECTRAL_BENCH_NO_MITSUBA", "1")
    monkeypatch.setenv("SPECTRAL_BENCH_NO_RAYSECT", "1")
    monkeypatch.setenv("SPECTRAL_BENCH_CACHE", str(tmp_path))
    args = ["--resolution", "16x16", "--max-spp", "2", "--reference-spp", "4"]
    assert bench_path.main(args) == 0
    out = capsys.readouterr().out
    assert "reference: ours at 4 spp" in out and "Mitsuba 3: skipped" in out
    assert "rays per sample" in out and "< 1: ours" in out
    (kept,) = tmp_path.glob("reference-16x16-4spp-*.npz")  # one file, no partial left
    # a second run takes the kept reference instead of rendering it again
    assert bench_path.main([*args, "--reference-only"]) == 0
    assert f"kept from an earlier run: {kept}" in capsys.readouterr().out


def test_bench_path_measures_every_render_against_both_references(monkeypatch, capsys, tmp_path):
    import bench_path

    monkeypatch.setenv("SPECTRAL_BENCH_NO_RAYSECT", "1")
    monkeypatch.setenv("SPECTRAL_BENCH_CACHE", str(tmp_path))
    monkeypatch.setattr(bench_path.peers, "mitsuba_unavailable", lambda: None)
    # a stand-in for Mitsuba: its reference is ours made 10 % brighter, its renders ours
    # at the same spp, so against its reference our renders carry that bias too
    mine = {}

    def fake_reference(scene, data, spp, ids):
        seconds, image, _, _ = bench_path.reference_render(scene, data, 4)
        mine["reference"], mine["mask"] = image, ids >= 0
        return seconds, image * 1.1, False, "stand-in"

    def fake_renderer(scene, data, sampler):
        return lambda spp: bench_path.ours(scene, spp, spp)[:2]

    monkeypatch.setattr(bench_path, "mitsuba_reference", fake_reference)
    monkeypatch.setattr(bench_path, "mitsuba_renderer", fake_renderer)
    monkeypatch.setattr(bench_path.peers, "spp_counts", lambda sampler, top: [1, 2])
    args = ["--resolution", "16x16", "--max-spp", "2", "--reference-spp", "4",
            "--mitsuba-samplers", "ldsampler"]  # fmt: skip
    assert bench_path.main(args) == 0
    out = capsys.readouterr().out
    assert "reference: Mitsuba (stand-in) at 4096 spp" in out
    # the two references' distance: our reference against itself 10 % brighter
    reference = mine["reference"]
    between = bench_path.Error(reference, mine["mask"])(reference * 1.1)
    assert f"between the two references {between:.3f}" in out and between > 0.5
    assert "against our reference: time to" in out and "against Mitsuba's reference: time to" in out
    # each render's line holds its error against both; the same renders, so ours and the
    # stand-in's rows agree, and against the brighter reference every error differs
    lines = [line for line in out.splitlines() if " spp " in line and "mean ΔE00 " in line]
    spp = [line.split()[line.split().index("spp") - 1] for line in lines]
    rows = {(line.split()[0], n): line.split("mean ΔE00 ")[1].split(" · ")
            for line, n in zip(lines, spp, strict=True)}  # fmt: skip
    assert len(rows) == 4 and all(len(pair) == 2 and pair[0] != pair[1] for pair in rows.values())
    assert rows["ours", "1"] == rows["mitsuba", "1"] and rows["ours", "2"] == rows["mitsuba", "2"]
    # taken in turn: each renderer's 1 spp before either's 2
    assert [line.split()[0] for line in lines] == ["ours", "mitsuba", "ours", "mitsuba"]


def test_bench_path_reference_beyond_1024_spp_averages_renders(monkeypatch):
    import bench_path

    calls = []

    def fake_render(scene, models, camera, space, progress):
        calls.append((camera.samples, camera.seed))
        image = np.full((2, 2, 3), float(camera.seed))
        return type("R", (), {"seconds": 1.0, "images": {"spectral": image},
                              "object_id": np.zeros((2, 2), int)})  # fmt: skip

    monkeypatch.setattr(bench_path.sp, "render", fake_render)
    scene, _ = bench_path.cornell((2, 2), 1)
    seconds, image, _ = bench_path.ours(scene, 2500, 10)
    assert calls == [(1024, 10), (1024, 11), (452, 12)]
    assert seconds == 3.0
    # weighted by each render's samples: (1024·10 + 1024·11 + 452·12) / 2500
    assert image[0, 0, 0] == pytest.approx((1024 * 10 + 1024 * 11 + 452 * 12) / 2500)

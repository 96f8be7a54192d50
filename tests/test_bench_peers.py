"""scripts/bench_mitsuba.py: the Mitsuba 3 peer benchmark skips cleanly where Mitsuba is
absent (CI), builds the like-for-like scene, and, where Mitsuba is installed, matches our
frame after its one scale."""

from __future__ import annotations

import importlib
import importlib.util
import math
import os
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def bench():
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module("bench_mitsuba")


@cache
def mitsuba_missing() -> str | None:
    return bench().mitsuba_unavailable()


needs_mitsuba = pytest.mark.skipif(
    "mitsuba_missing()", reason="Mitsuba 3 with libLLVM 19 is not installed (optional peers)"
)
TINY = ["--resolution", "64x48", "--max-spp", "4", "--repeat", "1", "--reference-spp", "0"]
TINY += ["--reference-resolution", "64x48", "--skip-compile"]


def test_without_mitsuba_the_benchmark_says_how_to_install_it_and_exits_0(monkeypatch, capsys):
    monkeypatch.setenv("SPECTRAL_BENCH_NO_MITSUBA", "1")
    assert bench().main(TINY) == 0
    out = capsys.readouterr().out
    assert "Mitsuba 3 not installed: pip install '.[peers]' and apt-get install libllvm19" in out
    assert "skipped" in out and "ΔE" not in out


def test_without_libllvm_19_the_benchmark_skips_and_names_the_path(monkeypatch, capsys):
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", "/nonexistent/libLLVM.so.19")
    assert bench().main(TINY) == 0
    out = capsys.readouterr().out
    assert "Mitsuba 3 not installed" in out and "ΔE" not in out
    installed = importlib.util.find_spec("mitsuba") is not None
    if installed and os.environ.get("SPECTRAL_BENCH_NO_MITSUBA") != "1":  # LLVM is the reason
        assert "no libLLVM 19 found: /nonexistent/libLLVM.so.19" in out


def test_the_like_for_like_scene_is_diffuse_with_shadows_and_one_light_at_white_y_1():
    scene, data = bench().bench_scene()
    assert scene.settings.shading == "physical" and scene.settings.shadows
    (light,) = scene.lights
    assert light.kind == "directional"
    # Lambert: a white diffuser facing the light has L = E/π, so Y(E) = π gives Y = 1.
    assert float(scene.projection().xyz(light.spectrum)[1]) == pytest.approx(math.pi, rel=1e-12)
    assert light.spectrum.integrate() == pytest.approx(data["lights"][0]["irradiance"])
    assert all(np.all(m.specular.values == 0) for m in scene.materials)
    assert len(scene.materials) == 25 and len(scene.objects) == 25
    assert getattr(scene.camera, "samples", 1) == 1  # the exact frame: pixel centres


def test_sample_counts_are_the_ones_each_sampler_takes_as_given():
    counts = bench().spp_counts
    assert counts("independent", 64) == [1, 2, 4, 8, 16, 32, 64]
    assert counts("stratified", 50) == [1, 4, 9, 16, 25, 36, 49]
    assert counts("orthogonal", 130) == [4, 9, 25, 49, 121]
    assert counts("ldsampler", 100) == [4, 16, 64]
    assert counts("ldsampler", 3) == []


def test_a_sampler_short_of_the_target_gets_its_power_law_trend():
    rows = [{"spp": 32, "delta_e": 2.0}, {"spp": 128, "delta_e": 1.0}]
    # ΔE ∝ spp^-0.5: half the ΔE again at 4 x the spp, 0.5 at 512 spp.
    assert bench().trend(rows) == " (ΔE 1.00; its trend, ΔE ∝ spp^-0.50, reaches 0.5 near 512 spp)"
    assert bench().trend(rows[1:]) == " (ΔE 1.00)"


def test_interior_pixels_leave_out_silhouettes_and_shadow_edges():
    object_id = np.zeros((6, 8), dtype=np.int32)
    object_id[:, 4:] = 1
    shadowed = np.zeros((6, 8), dtype=bool)
    shadowed[3:, :] = True
    inside = bench().interior_pixels(object_id, shadowed)
    expected = np.ones((6, 8), dtype=bool)
    expected[:, 3:5] = False  # either side of the silhouette between columns 3 and 4
    expected[2:4, :] = False  # either side of the shadow edge between rows 2 and 3
    assert np.array_equal(inside, expected)
    object_id[0, 0] = -1  # background is never interior, nor are its neighbours
    inside = bench().interior_pixels(object_id, shadowed)
    assert not inside[0, 0] and not inside[1, 1] and inside[0, 2]


@needs_mitsuba
def test_mitsuba_matches_our_frame_after_its_one_scale():
    b = bench()
    mi = b.import_mitsuba()
    scene, data = b.bench_scene()
    scale = b.mitsuba_scale(mi, scene)
    # Σȳ·Δλ over 400–700 nm at 5 nm (ours) against Mitsuba's ∫ȳ over 360–830 nm: ~0.9995.
    assert scale == pytest.approx(1.0, abs=2e-3)
    frame = b.Frame(scene, data, (64, 48), 1)
    assert 0.5 < frame.interior.mean() < 0.9
    peer = mi.load_dict(b.mitsuba_scene(mi, scene, data, (64, 48), "multijitter", 64))
    xyz = b.mitsuba_xyz(mi, peer, 64, scale)
    # 64 stratified samples: mean ΔE about 0.3 (a mirrored or unscaled image: above 10).
    assert frame.delta_e(xyz) < 1.0
    rgb = xyz[frame.interior] @ frame.space.matrix_from_xyz.T
    assert rgb.sum(axis=0) == pytest.approx(frame.reference.sum(axis=0), rel=0.01)


@needs_mitsuba
def test_a_tiny_real_run_prints_our_time_mitsuba_and_the_verdict(capsys):
    code = bench().main([*TINY, "--samplers", "stratified,ldsampler", "--max-spp", "16"])
    out = capsys.readouterr().out
    assert code in (0, 1)  # 1: the floor's verdict, not an error
    assert "our fast path against our per-wavelength path: mean ΔE 0" in out
    assert "64x48: our exact spectral frame" in out
    assert "stratified       4 spp" in out and "stratified      16 spp" in out
    # ldsampler (4, 16 spp) reaches ΔE ≈ 0.3 at 16 spp; the other integrators follow.
    assert "ldsampler       16 spp" in out and "with path, max_depth 2" in out
    assert "64x48: ours " in out and "Mitsuba to ΔE < 0.5: ldsampler 16 spp" in out


def test_the_whole_command_benchmark_times_ours_alone_without_mitsuba(monkeypatch, capsys):
    bench()  # scripts/ on the path
    command = importlib.import_module("bench_command")
    monkeypatch.setenv("SPECTRAL_BENCH_NO_MITSUBA", "1")
    assert command.main(["--repeat", "1", "--resolution", "64x48"]) == 0
    out = capsys.readouterr().out
    assert "timing ours alone" in out
    (row,) = [line for line in out.splitlines() if line.startswith("spectral render")]
    wall, cpu = (float(v) for v in row.split()[-4:-2])
    assert 0 < wall < 120 and 0 < cpu < 120


def test_the_stages_benchmark_accounts_for_a_small_render(capsys):
    """Every stage of both small renders is printed, and they add up to the whole."""
    bench()  # scripts/ on the path
    stages = importlib.import_module("bench_stages")
    assert stages.main(["--repeat", "1"]) == 0
    out = capsys.readouterr().out
    blocks = out.split("\n\n")[1:-1]
    assert len(blocks) == len(stages.SCENES)
    for block in blocks:
        head, *rows = block.strip().splitlines()
        whole = float(head.split(": ")[-1].split()[0])
        seconds = {row[:16].strip(): float(row[16:].split()[0]) for row in rows}
        assert list(seconds) == list(stages.STAGES)
        assert sum(seconds.values()) == pytest.approx(whole, abs=0.01)
        assert seconds["tiles"] > 0 and seconds["numba set-up"] > 0


def test_the_dask_benchmark_renders_the_same_image_on_a_cluster(capsys):
    pytest.importorskip("distributed")
    bench()  # scripts/ on the path
    dask_bench = importlib.import_module("bench_dask")
    argv = ["--resolution", "24x24", "--samples", "4", "--pass-samples", "2", "--repeat", "1"]
    assert dask_bench.main(argv) == 0
    out = capsys.readouterr().out
    assert "images equal bit for bit: yes" in out and "2 passes of 2" in out


# --- the rough gold sphere against Mitsuba's roughconductor ---------------------------------


def rough():
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    return importlib.import_module("bench_rough_mitsuba")


ROUGH_TINY = ["--resolution", "24x24", "--samples", "4", "--spp", "16", "--seeds", "2"]


def test_the_rough_check_without_mitsuba_renders_ours_and_exits_0(monkeypatch, capsys):
    monkeypatch.setenv("SPECTRAL_BENCH_NO_MITSUBA", "1")
    assert rough().main(ROUGH_TINY) == 0
    out = capsys.readouterr().out
    assert "rough gold sphere, α = 0.2, 24×24" in out and "ours: path integrator" in out
    assert "rough-conductor check skipped" in out and "region" not in out


def test_the_rough_checks_regions_cover_the_lit_sphere_and_g_only_grows():
    """The regions partition the lit, whole-pixel sphere; the separable/correlated G
    ratio is at least 1 and grows towards the rim."""
    import spectral as sp

    bench_rough = rough()
    scene = sp.scene_from_dict(bench_rough.scene_data(0.2, (48, 48), 1))
    geometry = bench_rough.pixel_geometry(scene)
    masks = [mask for _, mask in bench_rough.regions(geometry)]
    assert np.array_equal(np.sum(masks, axis=0), geometry["inside"].astype(int))
    g = geometry["g_ratio"][geometry["inside"]]
    assert g.min() >= 1.0 and g.max() > 1.002
    rim = geometry["inside"] & (geometry["cos_o"] < bench_rough.RIM)
    assert g.mean() < geometry["g_ratio"][rim].mean()
    result = sp.render(scene, ("spectral",), progress=False)
    assert np.all(result.object_id[geometry["inside"]] == 0)


@needs_mitsuba
def test_the_rough_gold_sphere_agrees_with_mitsubas_roughconductor(capsys):
    """Region means within 3 σ of Mitsuba's noise or 0.3 % (at 96×96: fewer pixels let our
    own pixel noise, which σ leaves out, show)."""
    small = ["--resolution", "96x96", "--samples", "16", "--spp", "64", "--seeds", "3"]
    assert rough().main(small) == 0
    out = capsys.readouterr().out
    assert "roughconductor ggx" in out and "or 0.30%: yes" in out

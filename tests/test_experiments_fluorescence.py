"""The fluorescence experiment (scripts/exp_fluorescence.py) at its reduced size: its files,
its ΔE 2000 against a hand computation from the reradiation matrix (D @ E projected), the
RGB models' known behaviour (the D65 appearance exact under D65, the diagonal not; under
a 365 nm UV-A LED no model without reradiation shows the glow), and the photon budget's
incident light from the light's spectrum and its order (reradiated ≤ absorbed ≤ incident)."""

from __future__ import annotations

import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import spectral as sp

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"
FLUORESCENT = ("pink Post-It", "yellow Post-It", "brightened paper")
ORDINARY = ("plain paper", "red", "green", "blue", "white")
H_J_S, C_M_S = 6.62607015e-34, 299792458.0
COS = 1 / math.sqrt(1.13)  # the light's direction (0.2, 0.3, 1) on the patches' normal


def script(name: str):
    if str(SCRIPTS) not in sys.path:
        sys.path.insert(0, str(SCRIPTS))
    import importlib

    return importlib.import_module(name)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    exp = script("exp_fluorescence")
    out = tmp_path_factory.mktemp("fluorescence")
    assert exp.main(["--out", str(out), "--small", "--quiet"]) == 0
    return exp, out, json.loads((out / "fluorescence.json").read_text())


def test_it_writes_its_tables_and_figure(run):
    exp, out, summary = run
    for name in ("fluorescence.csv", "fluorescence_budget.csv", "fluorescence.json",
                 "fluorescence.png"):  # fmt: skip
        assert (out / name).stat().st_size > 0
    with open(out / "fluorescence.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(exp.LIGHTS) * 8 * len(exp.MODELS)  # lights × patches × models
    with open(out / "fluorescence_budget.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == len(exp.LIGHTS) * 3
    assert list(summary["lights"]) == list(exp.LIGHTS)
    assert summary["resolution"] == [40, 24]
    for light in summary["lights"].values():
        assert light["fluorescent_patches"] == list(FLUORESCENT)


def light_on_patch(spectrum: str, grid) -> np.ndarray:
    """The irradiance (W·m⁻²·nm⁻¹, (Nλ,)) on a patch: the scene's 1000 W/m² over the grid
    at the light's incidence."""
    e = sp.resolve(spectrum, grid, "emission", extrapolate="zero").values
    return e * 1000.0 / (e.sum() * grid.step) * COS


@pytest.mark.parametrize("light", ["A", "LED 405 nm", "UV-A LED 365 nm"])
def test_the_delta_e_is_the_matrix_projected_by_hand(run, light):
    """The pink Post-It's radiance (Lambert: D @ E / π) projected, against its diagonal
    alone and against the D65 appearance under the light's colour, on the experiment's
    scale."""
    exp, _, summary = run
    scene = sp.load_scene("fluorescent")
    grid, space = scene.grid, sp.colour_space("srgb-linear")
    projection = sp.Projection.create(grid, "cie1931", "srgb-linear")
    d = next(m for m in scene.materials if m.name == "pink Post-It").fluorescence.matrix
    e = light_on_patch(exp.LIGHTS[light], grid)
    d65 = sp.resolve("cie:D65", grid, "emission").values
    full = projection(d @ e / np.pi)
    diagonal = projection(np.diagonal(d) * e / np.pi)
    d65_look = projection(e / np.pi) * projection(d @ d65) / projection(d65)
    s = summary["lights"][light]
    k = s["delta_e_scale"]
    for model, colour in (("diagonal", diagonal), ("rgb-d65", d65_look)):
        expected = float(sp.delta_e(full[None] * k, colour[None] * k, space)[0])
        assert s["delta_e"][model]["pink Post-It"] == pytest.approx(expected, rel=1e-5)


def test_under_d65_the_d65_appearance_is_exact_and_the_diagonal_is_not(run):
    d65 = run[2]["lights"]["D65"]
    for patch in FLUORESCENT:
        assert d65["delta_e"]["rgb-d65"][patch] < 1e-3
        assert d65["delta_e"]["rgb"][patch] > 7  # 11.6, 9.0, 8.2
        # under the space's white, the RGB model of the diagonal is the diagonal's spectrum
        assert d65["delta_e"]["rgb"][patch] == pytest.approx(
            d65["delta_e"]["diagonal"][patch], abs=1e-3
        )
    # the reduced matrix sees the Post-Its' visible excitation, not the brightener's UV
    assert d65["delta_e"]["rgb-reduced"]["pink Post-It"] < 4  # 2.8
    assert d65["delta_e"]["rgb-reduced"]["brightened paper"] > 7  # 7.9
    for patch in ORDINARY:
        assert max(d65["delta_e"][m][patch] for m in ("rgb", "rgb-d65", "rgb-reduced")) < 1e-3


def test_dropping_the_fluorescence_changes_only_the_fluorescent_patches(run):
    for light in run[2]["lights"].values():
        for patch in ORDINARY:
            assert light["delta_e"]["diagonal"][patch] < 1e-6
        assert min(light["delta_e"]["diagonal"][p] for p in ("pink Post-It", "yellow Post-It")) > 3


def test_under_ultraviolet_only_reradiation_shows_the_glow(run):
    uv = run[2]["lights"]["UV-A LED 365 nm"]
    seen = uv["luminance_bispectral"]
    for patch in FLUORESCENT:
        # the bispectral model shows each fluorescent patch over a hundred times brighter
        # than the white one, which returns only the LED's violet tail (Y 0.13-1 vs 8e-5) ...
        assert seen[patch] > 100 * seen["white"]
        # ... the diagonal returns (almost) none of that light (0.1 % at most), the RGB
        # models a few percent at most
        assert uv["luminance_ratio"]["diagonal"][patch] < 5e-3
        for model in ("rgb", "rgb-d65", "rgb-reduced"):
            assert abs(uv["luminance_ratio"][model][patch]) < 0.05
            assert uv["delta_e"][model][patch] > 30


def test_the_photon_budget_is_the_lights_photons_and_in_order(run):
    exp, _, summary = run
    grid = sp.load_scene("fluorescent").grid
    for label, light in summary["lights"].items():
        e = light_on_patch(exp.LIGHTS[label], grid) * grid.step  # W/m² per band
        photons = float((e * grid.wavelengths * 1e-9 / (H_J_S * C_M_S)).sum())
        for material in FLUORESCENT:
            b = light["photon_budget"][material]
            assert b["incident_energy"] == pytest.approx(1000.0 * COS, rel=1e-9)
            assert b["incident_photons"] == pytest.approx(photons, rel=1e-9)
            assert 0 < b["reradiated_photons"] <= b["absorbed_photons"] <= b["incident_photons"]
            assert 0 < b["reradiated_energy"] <= b["absorbed_energy"] <= b["incident_energy"]
            assert b["stokes_loss"] > 0  # each reradiated photon has less energy
    # the brightener's UV excitation: under 365 nm it reradiates most of what it absorbs
    uv = summary["lights"]["UV-A LED 365 nm"]["photon_budget"]["brightened paper"]
    assert uv["reradiated_per_absorbed_photon"] > 0.5  # 53 %


def test_run_all_knows_it():
    assert "fluorescence" in script("run_all").EXPERIMENTS

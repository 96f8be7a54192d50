"""Names, defaults and code health (issue 7 §3 and §7): output names, scene names in the
API and in EXR headers, the shade command's defaults, help texts, spectrum arithmetic,
physical materials, the shadow-ray offset and the camera's geometry."""

from __future__ import annotations

import argparse
import re

import numpy as np
import pytest
from conftest import run_cli, write_text

import spectral as sp
from spectral.cli import build_parser
from spectral.errors import SpectralError

PHYSICAL_SCENE = """
[settings]
shading = "physical"

[[lights]]
kind = "directional"
spectrum = "cie:D65"
direction = [0, 0, 1]
irradiance = 1.0

[[materials]]
name = "grey"
diffuse = 0.5
specular = 0.1
"""


@pytest.fixture
def one_vertex(tmp_path):
    return write_text(tmp_path / "v.txt", "0 0 0 0 0 1\n")


# --- §7: shade --material SPECTRUM in the physical flavour -------------------------------


def test_shade_spectrum_material_is_held_to_the_physical_energy_check(tmp_path, one_vertex):
    scene = write_text(tmp_path / "p.toml", PHYSICAL_SCENE)
    # kd 0.95 + the plastic's ks 0.2 = 1.15 > 1: the TOML loader rejects it, so must shade.
    done = run_cli(
        "shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", scene,
        "--material", "constant:0.95",
    )  # fmt: skip
    assert done.returncode == 2, done.stdout
    assert "energy conservation" in done.stderr and "1.15" in done.stderr
    assert not (tmp_path / "o.txt").exists()
    # kd 0.8 + ks 0.2 = 1 is allowed.
    done = run_cli(
        "shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", scene,
        "--material", "constant:0.8",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert np.loadtxt(tmp_path / "o.txt").shape == (6,)


# --- §3 small ones ------------------------------------------------------------------------


def test_shade_says_one_vertex(tmp_path, one_vertex):
    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt")
    assert done.returncode == 0, done.stderr
    assert "wrote 1 vertex (" in done.stdout and "vertices" not in done.stdout


def test_rgb_only_render_summary_names_no_spectral_path(tmp_path):
    out = tmp_path / "x.exr"
    done = run_cli("render", "two_lights", "--out", out, "--model", "rgb", "--resolution", "16x12")
    assert done.returncode == 0, done.stderr
    summary = next(line for line in done.stdout.splitlines() if line.startswith("rendered"))
    assert "(rgb, 400–700 nm" in summary and "path" not in summary
    done = run_cli("render", "two_lights", "--out", out, "--model", "both", "--resolution", "4x3")
    assert "(spectral, rgb, fast path, " in done.stdout


def _subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield name, sub
                for inner_name, inner in _subparsers(sub):
                    yield f"{name} {inner_name}", inner


def test_every_option_has_help_and_no_help_names_an_issue():
    for name, sub in _subparsers(build_parser()):
        for action in sub._actions:
            if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
                continue
            assert action.help, f"spectral {name} {'/'.join(action.option_strings) or action.dest}"
        text = sub.format_help()
        assert not re.search(r"\bissues?\b|#\d", text, re.IGNORECASE), f"spectral {name}"


def test_spectra_list_shows_the_documented_cie_names():
    done = run_cli("spectra", "list")
    names = done.stdout.split()
    assert "cie:F11" in names and "cie:F2" in names
    assert "cie:FL11" not in names
    assert sp.resolve("cie:F11").values.tolist() == sp.resolve("cie:FL11").values.tolist()


# --- §7: the demo -------------------------------------------------------------------------


def test_image_demo_with_no_illuminants_is_a_named_error(tmp_path):
    from spectral.demo import image_demo

    with pytest.raises(SpectralError, match="no illuminants"):
        image_demo(tmp_path / "demo", (8, 6), illuminants=())
    assert not (tmp_path / "demo").exists()

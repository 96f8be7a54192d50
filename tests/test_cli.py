"""The command line end to end (in-process through ``run_cli``; ``--help`` and the console
script as real processes), error cases included, and the shipped spectra in a built wheel;
what shade says of its scene and material, and help for every option."""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, run_cli, run_module, run_script, write_text
from plyfile import PlyData

import spectral as sp
from spectral import (
    SurfacePoints,
    default_scene,
    delta_e,
    load_scene,
    read_vertices,
    shade,
)
from spectral.cli import build_parser

SCENE = """
[settings]
grid = "400:700:5"

[[lights]]
kind = "directional"
spectrum = "cie:F11"
direction = [1, 1, 2]

[[lights]]
kind = "point"
spectrum = "cie:A"
position = [0, 3, 3]
attenuation = [1, 0.1, 0]

[[materials]]
name = "red"
diffuse = "colorchecker:red"
specular = 0.3
exponent = 15

[[materials]]
name = "cyan"
diffuse = "colorchecker:cyan"
specular = 0.1
"""


@pytest.fixture
def vertices(tmp_path):
    rng = np.random.default_rng(2)
    normals = rng.normal(size=(200, 3))
    normals[:, 2] = np.abs(normals[:, 2])
    lines = ["# x y z nx ny nz", ""]
    for p, n in zip(rng.uniform(-1, 1, (200, 3)), normals, strict=True):
        lines.append(" ".join(f"{v:.6f}" for v in (*p, *n)))
    lines[5] = lines[5].replace(" ", ",")  # a comma-separated line among them
    return write_text(tmp_path / "verts.txt", "\n".join(lines) + "\n")


def ok(done: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert done.returncode == 0, f"exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    return done


def api_colours(vertex_file, scene, material=0, model="spectral", space=None):
    positions, normals = read_vertices(vertex_file)
    pts = SurfacePoints(positions, normals, np.full(len(normals), material, dtype=np.intp))
    projection = scene.projection(space)
    return projection.space.encode(shade(pts, scene, model, projection=projection)), projection


# --- commands that work -------------------------------------------------------------------


def test_help_of_every_command():
    done = ok(run_module("--help"))  # a real interpreter start, as a user runs it
    for command in ("demo", "spectra", "light", "shade"):
        assert command in done.stdout
    for args in (["shade", "--help"], ["light", "--help"], ["spectra", "show", "--help"]):
        assert "usage:" in ok(run_cli(*args)).stdout


def test_spectra_list_from_another_folder(tmp_path):
    for runner in (run_cli, run_script):  # in-process, and the installed console script
        out = ok(runner("spectra", "list", cwd=tmp_path)).stdout
        for name in (
            "cie:D65",
            "cie:A",
            "cie:F11",
            "blackbody:",
            "mono:",
            "led:",
            "colorchecker:1 (dark skin)",
            "constant:",
            "gold",
            "silver",
            "copper",
        ):
            assert name in out, name


def test_spectra_list_names_the_shipped_metals_without_an_install_path(tmp_path):
    from importlib import resources

    from spectral.shipped_data import data_dir

    out = ok(run_cli("spectra", "list", cwd=tmp_path)).stdout
    (line,) = [x for x in out.splitlines() if x.startswith("shipped:")]
    where = line.rsplit(", ", 1)[1].rstrip(")")
    # Relative to the folder holding the package, and that is where the metals are.
    assert not Path(where).is_absolute() and where.endswith("/metals")
    root = Path(str(resources.files("spectral"))).parent
    assert (root / where / "Au.csv").is_file()
    assert (root / where).resolve() == (data_dir() / "metals").resolve()
    for absolute in (str(root), str(data_dir()), "site-packages"):
        assert absolute not in out


def test_spectra_show_with_grid_and_plot(tmp_path):
    png = tmp_path / "gold.png"
    out = ok(run_cli("spectra", "show", "gold", "--grid", "400:700:10", "--plot", png)).stdout
    lines = out.splitlines()
    assert lines[1] == "wavelength_nm,value"
    rows = [line for line in lines if line[:1].isdigit()]
    assert len(rows) == 31 and rows[0].startswith("400,") and rows[-1].startswith("700,")
    assert float(rows[5].split(",")[1]) == pytest.approx(0.386, abs=1e-3)  # 450 nm
    assert "# XYZ" in out and "# sRGB" in out and "#" in lines[-2]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image

    image = matplotlib.image.imread(png)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gold.png"]  # no temp file left


def test_spectra_show_names():
    out = ok(run_cli("spectra", "show", "colorchecker:dark skin")).stdout
    assert "colorchecker:dark skin" in out and "reflectance" in out
    out = ok(run_cli("spectra", "show", "cie:F2", "--grid", "400:700:1")).stdout
    assert len([x for x in out.splitlines() if x[:1].isdigit()]) == 301


def test_light_json():
    data = json.loads(ok(run_cli("light", "mono:555", "--power", "1", "--json")).stdout)
    for key in (
        "radiant_flux_w",
        "photon_flux_per_s",
        "luminous_flux_lm",
        "luminous_efficacy_lm_per_w",
        "mean_photon_energy_j",
        "range_nm",
    ):
        assert key in data, key
    assert data["radiant_flux_w"] == 1.0
    assert data["luminous_flux_lm"] == pytest.approx(683.0, rel=1e-12)
    assert data["luminous_efficacy_lm_per_w"] == pytest.approx(683.0, rel=1e-12)
    assert data["photon_flux_per_s"] == pytest.approx(2.7939e18, rel=1e-4)
    assert data["mean_photon_energy_j"] == pytest.approx(6.62607015e-34 * 299792458 / 555e-9)
    assert data["range_nm"] == [400.0, 700.0]


def test_light_text_and_grid():
    out = ok(run_cli("light", "cie:D65", "--power", "10", "--grid", "360:780:5")).stdout
    assert "within 360–780 nm" in out
    assert "luminous efficacy" in out and "lm/W" in out and "photons/s" in out and " eV" in out
    data = json.loads(ok(run_cli("light", "cie:D65", "--power", "2", "--json")).stdout)
    assert data["luminous_efficacy_lm_per_w"] == pytest.approx(247.9, abs=0.1)
    assert data["luminous_flux_lm"] == pytest.approx(2 * 247.9, abs=0.2)


def test_shade_default_scene_to_txt(tmp_path, vertices):
    out = tmp_path / "out.txt"
    done = ok(run_cli("shade", vertices, "--out", out))
    assert "wrote 200 vertices" in done.stdout
    table = np.loadtxt(out)
    assert table.shape == (200, 6)
    expected, _ = api_colours(vertices, default_scene())
    np.testing.assert_allclose(table[:, 3:], expected, rtol=6e-6, atol=1e-6)
    np.testing.assert_allclose(table[:, :3], read_vertices(vertices)[0], atol=1e-6)


def test_shade_formats(tmp_path, vertices):
    expected, _ = api_colours(vertices, default_scene())
    ok(run_cli("shade", vertices, "--out", tmp_path / "o.csv"))
    csv = np.loadtxt(tmp_path / "o.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(csv[:, 3:], expected, rtol=6e-6, atol=1e-6)
    assert (tmp_path / "o.csv").read_text().startswith("x,y,z,r,g,b\n")
    ok(run_cli("shade", vertices, "--out", tmp_path / "o.xyz"))
    np.testing.assert_allclose(np.loadtxt(tmp_path / "o.xyz")[:, 3:], expected, atol=1e-6)
    # PLY defaults to 8-bit sRGB-encoded vertex colours
    ok(run_cli("shade", vertices, "--out", tmp_path / "o.ply"))
    v = PlyData.read(str(tmp_path / "o.ply"))["vertex"]
    assert len(v) == 200 and v["red"].dtype == np.uint8
    srgb, _ = api_colours(vertices, default_scene(), space="srgb")
    eight = np.round(np.clip(srgb, 0, 1) * 255)
    np.testing.assert_array_equal(np.stack([v["red"], v["green"], v["blue"]], 1), eight)
    # --format 8bit on text
    ok(run_cli("shade", vertices, "--out", tmp_path / "o8.txt", "--format", "8bit"))
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "o8.txt")[:, 3:], eight)


def test_shade_compare(tmp_path, vertices):
    out = tmp_path / "cmp.txt"
    scene_file = write_text(tmp_path / "scene.toml", SCENE)
    done = ok(run_cli("shade", vertices, "--out", out, "--scene", scene_file, "--compare"))
    assert "ΔE 2000 spectral vs RGB over 200 vertices" in done.stdout
    stats = done.stdout.split("vertices:")[1].split()
    assert stats[0] == "mean" and stats[2] == "p95" and stats[4] == "max"
    mean, p95, top = float(stats[1]), float(stats[3]), float(stats[5])
    table = np.loadtxt(out)
    assert table.shape == (200, 7)
    assert out.read_text().splitlines()[0] == "# x y z r g b delta_e2000"
    scene = load_scene(scene_file)
    spectral, projection = api_colours(vertices, scene)
    rgb, _ = api_colours(vertices, scene, model="rgb")
    de = delta_e(spectral, rgb, projection.space)
    np.testing.assert_allclose(table[:, 6], de, atol=1e-4)
    assert mean == pytest.approx(de.mean(), abs=1e-3)
    assert p95 == pytest.approx(np.percentile(de, 95), abs=1e-3)
    assert top == pytest.approx(de.max(), abs=1e-3)
    assert 0 < mean <= p95 <= top  # F11 and A on a saturated red: the models differ


def test_shade_scene_material_model_and_spaces(tmp_path, vertices):
    scene_file = write_text(tmp_path / "scene.toml", SCENE)
    scene = load_scene(scene_file)
    cases = [
        (["--material", "cyan"], {"material": 1}),
        (["--model", "rgb"], {"model": "rgb"}),
        (["--space", "xyz"], {"space": "xyz"}),
        (["--space", "srgb"], {"space": "srgb"}),
        (
            ["--space", "ACEScg", "--material", "cyan", "--model", "rgb"],
            {"space": "ACEScg", "material": 1, "model": "rgb"},
        ),
    ]
    for k, (args, kwargs) in enumerate(cases):
        out = tmp_path / f"o{k}.txt"
        ok(run_cli("shade", vertices, "--out", out, "--scene", scene_file, *args))
        expected, _ = api_colours(vertices, scene, **kwargs)
        np.testing.assert_allclose(
            np.loadtxt(out)[:, 3:], expected, rtol=6e-6, atol=1e-6, err_msg=" ".join(args)
        )
    # the models and spaces really differ from each other
    base = np.loadtxt(tmp_path / "o0.txt")[:, 3:]
    assert np.abs(base - np.loadtxt(tmp_path / "o4.txt")[:, 3:]).max() > 1e-3


def test_shade_material_as_spectrum_name(tmp_path, vertices):
    out = tmp_path / "o.txt"
    ok(
        run_cli(
            "shade",
            vertices,
            "--out",
            out,
            "--material",
            "colorchecker:cyan",
            "--grid",
            "400:700:1",
        )
    )
    table = np.loadtxt(out)
    assert table.shape == (200, 6) and table[:, 3:].max() > 0
    # a cyan plastic reflects more blue than red under D65
    assert np.median(table[:, 5] - table[:, 3]) > 0


def test_shade_ply_input(tmp_path, vertices):
    positions, normals = read_vertices(vertices)
    from plyfile import PlyElement

    vertex = np.empty(len(positions), dtype=[(n, "f4") for n in ("x", "y", "z", "nx", "ny", "nz")])
    for i, n in enumerate(("x", "y", "z")):
        vertex[n] = positions[:, i]
        vertex["n" + n] = normals[:, i]
    PlyData([PlyElement.describe(vertex, "vertex")]).write(str(tmp_path / "in.ply"))
    ok(run_cli("shade", tmp_path / "in.ply", "--out", tmp_path / "o.txt"))
    expected, _ = api_colours(vertices, default_scene())
    np.testing.assert_allclose(np.loadtxt(tmp_path / "o.txt")[:, 3:], expected, atol=2e-6)


def test_demo_vertices(tmp_path):
    done = ok(run_cli("demo", "--vertices", "100", "--out", tmp_path / "demo", timeout=300))
    out = done.stdout
    for illuminant in ("cie:D65", "cie:A", "cie:F11"):
        assert illuminant in out
    line = next(x for x in out.splitlines() if x.startswith("cie:F11"))
    assert float(line.split()[1]) > 1.0  # mean ΔE under F11
    d65 = next(x for x in out.splitlines() if x.startswith("cie:D65"))
    assert float(d65.split()[1]) < 0.01


# --- bad input: status 2, a message naming the problem, no output left behind --------------


BAD_CASES = {
    "malformed line": ("0 0 0 0 0 1\n1 2 3 4 5\n", [], r"verts\.txt:2: expected 6 numbers"),
    "nan": ("# c\n0 0 0 0 0 1\n\n0 nan 0 0 0 1\n", [], r"verts\.txt:4: NaN or infinite"),
    "zero normal": ("0 0 0 0 0 1\n0 0 0 0 0 0\n", [], r"verts\.txt:2: zero-length normal"),
    "unknown spectrum": (
        None,
        ["--material", "colorchecker:rde"],
        "--material 'colorchecker:rde'.*did you mean 'red'",
    ),
    "unknown material": (
        None,
        ["--scene", "scene.toml", "--material", "rde"],
        r"--material 'rde' \(did you mean 'red'\?\): not a material of "
        "scene.toml",
    ),
    "unknown toml key": (
        None,
        ["--scene", "typo.toml"],
        r"typo\.toml: \[\[lights\]\] #1: unknown key 'intensty' \(did you mean "
        "'intensity'",
    ),
    "unknown light spectrum": (
        None,
        ["--scene", "badlight.toml"],
        "badlight.toml: .*key 'spectrum': unknown CIE illuminant 'cie:D66' "
        r"\(did you mean 'cie:D65'",
    ),
    "unwritable output": (
        None,
        ["--out", "missing-folder/out.txt"],
        "out.txt: cannot write: folder .*missing-folder.* does not exist",
    ),
    "bad grid": (None, ["--grid", "400:700"], "grid '400:700': expected START:STOP:STEP"),
    "grid outside observer": (None, ["--grid", "100:350:5"], "100:350:5.*has no band within"),
    "grid outside data": (None, ["--grid", "370:700:5"], "colorchecker.*data covers 380–780 nm"),
    "unknown space": (None, ["--space", "srgbb"], "unknown colour space 'srgbb'"),
    "unknown output format": (None, ["--out", "out.obj"], "unknown output format"),
    "missing vertices": (None, ["--vertices-file", "nope.txt"], "vertex file: no such file"),
}


@pytest.mark.parametrize("case", list(BAD_CASES))
def test_shade_errors_exit_2_and_leave_nothing(tmp_path, case):
    import re

    text, args, pattern = BAD_CASES[case]
    write_text(tmp_path / "verts.txt", text or "0 0 0 0 0 1\n1 1 1 0 1 1\n")
    write_text(tmp_path / "scene.toml", SCENE)
    write_text(tmp_path / "typo.toml", '[[lights]]\nkind = "ambient"\nintensty = 2\n')
    write_text(
        tmp_path / "badlight.toml",
        '[[lights]]\nkind = "directional"\ndirection = [0, 0, 1]\nspectrum = "cie:D66"\n',
    )
    before = sorted(p.name for p in tmp_path.iterdir())
    vertex_file = "verts.txt"
    if "--vertices-file" in args:
        vertex_file = args[1]
        args = []
    if "--out" not in args:
        args = [*args, "--out", "out.txt"]
    done = run_cli("shade", vertex_file, *args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert done.stderr.startswith("spectral: error: ")
    assert re.search(pattern, done.stderr), done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no output, no temp files


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["spectra", "show", "cie:D66"], "did you mean 'cie:D65'"),
        (["spectra", "show", "glod"], "did you mean 'gold'"),
        (["spectra", "show", "cie:D65", "--grid", "200:700:5"], "data covers 300–780 nm"),
        (["spectra", "show", "gold", "--grid", "400:700:7"], "whole number of steps"),
        (["light", "colorchecker:3", "--power", "1"], "emission spectrum is expected"),
        (["light", "cie:A", "--power", "-1"], "watts"),
        (["light", "cie:A", "--power", "1", "--grid", "700:400:5"], "0 < start < stop"),
    ],
)
def test_other_command_errors_exit_2(tmp_path, args, pattern):
    import re

    done = run_cli(*args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert re.search(pattern, done.stderr), done.stderr
    assert "Traceback" not in done.stderr


def test_plot_to_missing_folder_leaves_nothing(tmp_path):
    done = run_cli("spectra", "show", "gold", "--plot", "nowhere/gold.png", cwd=tmp_path)
    assert done.returncode == 2 and "does not exist" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_usage_errors_exit_2():
    done = run_cli("shade")
    assert done.returncode == 2 and "usage:" in done.stderr
    assert run_cli("light", "cie:A", "--power", "1", "--total-power", "1").returncode == 2


def test_light_without_power_counts_1_w_within_the_grid_and_says_so(capsys):
    from spectral.cli import main

    assert main(["light", "mono:555"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].startswith("mono:555: 1 W within 400–700 nm")
    assert lines[1] == "  (no --power or --total-power given: 1 W within the grid)"
    flux = next(line for line in lines if "luminous flux" in line)
    assert float(flux.split()[2]) == pytest.approx(683.0, rel=1e-5)  # 1 W at 555 nm
    assert main(["light", "mono:555", "--json"]) == 0
    done = capsys.readouterr()
    data = json.loads(done.out)  # stdout stays one JSON object
    assert data["radiant_flux_w"] == 1.0
    assert data["luminous_flux_lm"] == pytest.approx(683.0, rel=1e-12)
    assert done.err == "note: no --power or --total-power given: 1 W within the grid\n"
    assert main(["light", "mono:555", "--power", "2"]) == 0
    assert "given" not in capsys.readouterr().out


def test_an_unknown_option_is_named_by_its_command_with_the_close_ones(tmp_path):
    done = run_cli("render", "colorchecker", "--resolutoin", "64x48")
    assert done.returncode == 2
    assert done.stderr.startswith("usage: spectral render ")
    assert done.stderr.endswith(
        "spectral render: error: unrecognized option: --resolutoin (did you mean --resolution?)\n"
    )  # before the missing --out
    done = run_cli("demo", "--fast")
    assert done.returncode == 2
    assert done.stderr.startswith("usage: spectral demo ")
    assert "spectral demo: error: unrecognized option: --fast" in done.stderr
    done = run_cli("spectra", "show", "cie:A", "--grdi", "400:700:5")
    assert done.returncode == 2 and done.stderr.startswith("usage: spectral spectra show ")
    assert "unrecognized option: --grdi (did you mean --grid?)" in done.stderr


def test_an_abbreviated_option_is_refused_not_expanded(tmp_path):
    out = tmp_path / "x.exr"
    done = run_cli("render", "colorchecker", "--res", "64x48", "--out", out, "--quiet")
    assert done.returncode == 2
    assert done.stderr.startswith("usage: spectral render ")
    assert done.stderr.endswith(
        "unrecognized option: --res (did you mean --resolution?); options are not abbreviated\n"
    )
    assert list(tmp_path.iterdir()) == []
    for name, sub in [("spectral", build_parser()), *_subparsers(build_parser())]:
        assert sub.allow_abbrev is False, name


def test_negative_numbers_and_equals_forms_are_no_unknown_options(tmp_path):
    out = tmp_path / "x.exr"
    args = ("render", "two_lights", f"--out={out}", "--resolution=8x6", "--exposure", "-1")
    assert ok(run_cli(*args, "--quiet")).returncode == 0
    assert out.exists()


def test_a_colour_space_name_inside_others_suggests_them(tmp_path):
    done = run_cli("render", "colorchecker", "--space", "P3", "--out", tmp_path / "x.exr")
    assert done.returncode == 2
    message = done.stderr.splitlines()[-1]
    assert message.startswith("spectral: error: unknown colour space 'P3' (did you mean ")
    assert "'Display P3'" in message and "'DCI-P3'" in message and "'P3-D65'" in message
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(sp.SpectralError, match=r"'srgbb' \(did you mean 'sRGB'"):
        sp.colour_space("srgbb")  # difflib's close matches stay first


def test_adapt_to_suggests_scene_and_the_scene_s_lights(tmp_path):
    done = run_cli("render", "colorchecker", "--adapt-to", "sceen", "--out", tmp_path / "x.exr")
    assert done.returncode == 2
    assert done.stderr == (
        "spectral: error: --adapt-to 'sceen' (did you mean 'scene' or 'cie:E'?); expected "
        "none, scene, cie:D65 or a light's spectrum name\n"
    )
    demo = run_cli("demo", "--adapt-to", "sceen", "--out", tmp_path / "d", "--quiet")
    assert demo.returncode == 2 and "(did you mean 'scene'" in demo.stderr  # before any render
    assert list(tmp_path.iterdir()) == []
    # A misspelt light of the scene is suggested; a name far from the words keeps the
    # spectrum's own message.
    done = run_cli("render", "colorchecker", "--adapt-to", "cie:D66", "--out", tmp_path / "x.exr")
    assert done.returncode == 2 and "'cie:D66' (did you mean 'cie:D65'" in done.stderr
    bad = "blackbody:hot"
    done = run_cli("render", "colorchecker", "--adapt-to", bad, "--out", tmp_path / "x.exr")
    assert done.returncode == 2
    assert f"--adapt-to '{bad}': spectrum '{bad}': expected a temperature in kelvin" in done.stderr
    assert list(tmp_path.iterdir()) == []


# --- shipped spectra outside an editable install --------------------------------------------


def _installed_files() -> list[str] | None:
    """Files of the installed distribution when it is a regular (non-editable) install."""
    try:
        dist = metadata.distribution("spectral-phong")
    except metadata.PackageNotFoundError:
        return None
    files = [str(f) for f in dist.files or []]
    if not any(f.endswith("spectral/__init__.py") for f in files):
        return None  # editable: the files live in the checkout
    return files


def test_shipped_spectra_are_in_the_wheel(tmp_path):
    """The CSV spectra must reach a non-editable install. Builds the wheel when hatchling is
    importable (offline, no build isolation); on a machine where the package was installed
    from '.' (as CI does) also checks the installed files and runs the installed command
    from another folder."""
    checked = False
    folder = REPO / "spectra"
    shipped = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.csv"))
    assert "metals/Au.csv" in shipped and "glasses/sellmeier.csv" in shipped
    files = _installed_files()
    if files is not None:
        installed = sorted(
            f.replace(os.sep, "/").split("spectral/data/", 1)[1]
            for f in files
            if "spectral/data/" in f.replace(os.sep, "/")
        )
        assert set(shipped) <= set(installed), installed
        out = ok(run_script("spectra", "list", cwd=tmp_path)).stdout
        assert "gold" in out and "spectral/data/metals" in out and "site-packages" not in out
        checked = True
    try:
        import hatchling
    except ImportError:
        hatchling = None
    if hatchling is not None:
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "pip",
                "wheel",
                "--no-deps",
                "--no-build-isolation",
                "-q",
                "-w",
                str(tmp_path / "dist"),
                str(REPO),
            ],
            capture_output=True,
            text=True,
            timeout=180,
            env=dict(os.environ, PIP_NO_INDEX="1"),
        )
        assert done.returncode == 0, done.stderr
        (wheel,) = (tmp_path / "dist").glob("spectral_phong-*.whl")
        names = zipfile.ZipFile(wheel).namelist()
        for csv in shipped:
            assert f"spectral/data/{csv}" in names
        entry = (
            zipfile.ZipFile(wheel)
            .read(next(n for n in names if n.endswith("entry_points.txt")))
            .decode()
        )
        assert "spectral = spectral.cli:run" in entry
        checked = True
    if not checked:
        pytest.skip("neither hatchling nor a non-editable install is available here")


def test_spectra_show_without_luminance_and_unknown_plot_format(tmp_path):
    """Regression: `spectra show constant:0` died on NaN (round(nan)) with a traceback, and a
    --plot suffix matplotlib cannot write (e.g. .txt) escaped as a ValueError traceback."""
    done = ok(run_cli("spectra", "show", "constant:0", "--plot", "flat.png", cwd=tmp_path))
    assert "no luminance" in done.stdout and "Traceback" not in done.stderr
    assert len([x for x in done.stdout.splitlines() if x[:1].isdigit()]) == 61
    assert (tmp_path / "flat.png").read_bytes()[:4] == b"\x89PNG"
    done = run_cli("spectra", "show", "gold", "--plot", "gold.txt", cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert done.stderr.startswith("spectral: error: gold.txt: cannot write a figure as 'txt'")
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flat.png"]


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["demo", "--out", "afile", "--resolution", "8x6", "--quiet"], "afile: cannot write"),
        (["demo", "--out", "afile", "--vertices", "3"], "afile: cannot write"),
        (["demo", "--vertices", "-5"], "--vertices -5: expected at least 1"),
        (["demo", "--vertices", "0"], "--vertices 0: expected at least 1"),
        (["compare", "a.exr", "a.exr", "--out", "afile"], "afile: cannot write"),
    ],
)
def test_output_folder_errors_exit_2(tmp_path, args, pattern):
    """Regression: an output folder that is a file (or cannot be created) escaped as a
    FileExistsError traceback from mkdir; a negative --vertices as a numpy ValueError."""
    import re

    import spectral as sp

    (tmp_path / "afile").write_text("keep me\n")
    image = np.zeros((4, 6, 3), dtype=np.float32)
    sp.write_rgb_exr(tmp_path / "a.exr", image, sp.colour_space("srgb-linear"))
    before = sorted(p.name for p in tmp_path.iterdir())
    done = run_cli(*args, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert re.search(pattern, done.stderr), done.stderr
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "afile").read_text() == "keep me\n"


def test_file_system_errors_exit_2_without_a_traceback(monkeypatch, capsys):
    """An OSError the file system raises mid-command (permissions, a full disk) is reported
    as `spectral: error: ...` with exit status 2, not as a traceback."""
    from spectral import cli
    from spectral.cli import spectra

    def refuse(args):
        raise PermissionError(13, "Permission denied", "out/x.txt")

    monkeypatch.setattr(spectra, "cmd_spectra_list", refuse)
    assert cli.main(["spectra", "list"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("spectral: error: ") and "Permission denied: 'out/x.txt'" in err


# --- shade: what it says about its scene and material, its energy check ---------------------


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


def test_shade_says_one_vertex(tmp_path, one_vertex):
    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt")
    assert done.returncode == 0, done.stderr
    assert "wrote 1 vertex (" in done.stdout and "vertices" not in done.stdout


def test_shade_prints_the_built_in_scene_line_after_the_inputs_and_not_when_quiet(tmp_path):
    (tmp_path / "v.txt").write_text("0 0 0 0 0 1\n")
    bad = run_cli("shade", "missing.txt", "--out", "o.txt", cwd=tmp_path)
    assert bad.returncode == 2 and "built-in scene" not in bad.stdout
    quiet = run_cli("shade", "v.txt", "--out", "o.txt", "--quiet", cwd=tmp_path)
    assert quiet.returncode == 0 and "built-in scene" not in quiet.stdout
    loud = run_cli("shade", "v.txt", "--out", "o.txt", cwd=tmp_path)
    assert loud.stdout.startswith("built-in scene (no --scene):")


def test_shade_without_a_scene_describes_the_built_in_one(tmp_path, one_vertex):
    from spectral.scene.loader import default_scene

    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt", "--grid", "400:700:10")
    assert done.returncode == 0, done.stderr
    first = done.stdout.splitlines()[0]
    assert first.startswith("built-in scene (no --scene): one directional cie:D65 light")
    assert "'colorchecker' (diffuse colorchecker:red, specular 0.2, exponent 20)" in first
    assert "400–700 nm step 10 nm" in first
    # What it says is what the built-in scene holds.
    scene = default_scene()
    assert scene.lights[0].spectrum.name == "cie:D65" and scene.materials[0].name in first
    np.testing.assert_allclose(scene.lights[0].direction * np.sqrt(6), [1, 1, 2])


def test_shade_names_the_material_it_takes_from_several(tmp_path, one_vertex):
    done = run_cli("shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", "two_lights")
    assert done.returncode == 0, done.stderr
    names = [m.name for m in sp.load_scene("two_lights").materials]
    assert len(names) > 1
    assert done.stdout.startswith(f"material {names[0]!r}: the first of {len(names)} in two_lights")
    assert "built-in" not in done.stdout
    # One material, or one chosen: nothing to say.
    done = run_cli(
        "shade", one_vertex, "--out", tmp_path / "o.txt", "--scene", "two_lights",
        "--material", names[1],
    )  # fmt: skip
    assert done.stdout.startswith("wrote 1 vertex")


# --- help texts ------------------------------------------------------------------------------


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


RUN_ENTRY = """
import atexit, sys
from spectral.cli import run
atexit.register(lambda: print("atexit handler ran", flush=True))
sys.argv = ["spectral", *sys.argv[1:]]
run()
"""


@pytest.mark.parametrize(
    "argv, code, printed",
    [(["light", "cie:D65"], 0, "luminous flux"), (["light", "no-such-light"], 2, "no-such-light")],
)
def test_the_command_ends_without_teardown_yet_runs_atexit_and_keeps_its_code(argv, code, printed):
    """`spectral` (console script, ``python -m spectral``) ends by os._exit after main()
    to skip freeing numba's objects: its exit status, its piped output (flushed, not lost
    in a buffer) and the atexit handlers of what it loaded are all still there."""
    done = subprocess.run(
        [sys.executable, "-c", RUN_ENTRY, *argv], capture_output=True, text=True, timeout=120,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )  # fmt: skip
    assert done.returncode == code, done.stderr
    assert printed in done.stdout + done.stderr
    assert done.stdout.rstrip().endswith("atexit handler ran")


MMAPPED_BLOCKS = """
import ctypes, sys
import numpy as np
from spectral.cli import keep_freed_memory
FIELDS = "arena ordblks smblks hblks hblkhd usmblks fsmblks uordblks fordblks keepcost"
class Mallinfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in FIELDS.split()]
libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Mallinfo2
tuned = sys.argv[1] == "tuned" and keep_freed_memory()
before = libc.mallinfo2().hblks
block = np.ones(16 << 17)  # 16 MiB
print(tuned, libc.mallinfo2().hblks - before)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_the_command_keeps_freed_arrays_in_the_heap_for_reuse():
    """keep_freed_memory (run() calls it): a 16 MiB array, which glibc's malloc would map
    on its own (and unmap when freed, so the next tile's faults its pages in again),
    comes from the heap."""
    said = {}
    for how in ("default", "tuned"):
        done = subprocess.run(
            [sys.executable, "-c", MMAPPED_BLOCKS, how], capture_output=True, text=True,
            timeout=120, env=dict(os.environ, PYTHONPATH=str(REPO)),
        )  # fmt: skip
        if done.returncode != 0 and "mallinfo2" in done.stderr:
            pytest.skip("the C library has no mallinfo2 (not glibc 2.33+)")
        assert done.returncode == 0, done.stderr
        said[how] = done.stdout.split()
    assert said == {"default": ["False", "1"], "tuned": ["True", "0"]}


class _Unwritable:
    closed = False

    def __init__(self, error: type[OSError]) -> None:
        self.error = error

    def flush(self) -> None:
        raise self.error(27, "File too large")


def _close_stdout():
    os.close(1)


def test_the_command_says_when_its_last_output_cannot_be_written_and_not_when_stdout_is_gone(
    monkeypatch, capfd
):
    """run()'s own flush of stdout before os._exit: a write that fails (a file-size limit,
    a full disk) is said and ends with Python's status 120, never 0 with a cut file; a
    reader gone (a broken pipe) or a stdout that is not there (`spectral ... >&-`) is no
    failure."""
    from spectral.cli import _flush_streams

    monkeypatch.setattr(sys, "stdout", _Unwritable(OSError))
    assert _flush_streams(0) == 120
    assert _flush_streams(2) == 2  # the command's own failure stays its status
    assert "cannot write the output: [Errno 27] File too large" in capfd.readouterr().err
    monkeypatch.setattr(sys, "stdout", _Unwritable(BrokenPipeError))
    assert _flush_streams(0) == 0
    monkeypatch.setattr(sys, "stdout", None)
    assert _flush_streams(0) == 0
    done = subprocess.run(
        [sys.executable, "-m", "spectral", "light", "cie:D65"], stderr=subprocess.PIPE,
        text=True, timeout=120, env=dict(os.environ, PYTHONPATH=str(REPO)),
        preexec_fn=_close_stdout,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr


LATE_THREAD = """
import sys, threading, time
from spectral.cli import run
def late():
    time.sleep(0.3)
    print("the thread finished", flush=True)
threading.Thread(target=late).start()  # not a daemon: exit waits for it
sys.argv = ["spectral", "light", "cie:D65"]
run()
"""


def test_the_command_waits_for_its_non_daemon_threads_as_interpreter_exit_does():
    """run() ends by os._exit, but only after what the interpreter's exit does first:
    a non-daemon thread still at work finishes (a writer started by a command)."""
    done = subprocess.run(
        [sys.executable, "-c", LATE_THREAD], capture_output=True, text=True, timeout=120,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "the thread finished" in done.stdout

"""Fixes from the independent review of issue 7: each test fails before its fix."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import run_cli


def planck_radiance(wavelength_nm, temperature_k):
    """Planck's law, W·sr⁻¹·m⁻²·nm⁻¹, from scipy's constants (independent of the package)."""
    from scipy.constants import Boltzmann as k
    from scipy.constants import c, h

    lam = np.asarray(wavelength_nm, dtype=np.float64) * 1e-9
    return 2 * h * c**2 / lam**5 / np.expm1(h * c / (lam * k * temperature_k)) * 1e-9


# --- 2: `spectral light`: one integration rule for the grid's share -------------------------


def test_total_power_share_and_lumens_follow_stefan_boltzmann(colour):
    """100 W over all wavelengths of a 2856 K blackbody: the grid (400–700/5 nm) holds
    Σ B·5 nm / (σT⁴/π) of it, the rule the table counts by (trapezoids gave 6.527 W,
    1.8 % less), and 683 ∫V·B dλ / (σT⁴/π) · 100 W lumens. The rectangle rule on 5 nm
    samples is within 0.1 % of the integral here (V·B is smooth and small at the ends)."""
    from scipy.constants import Stefan_Boltzmann

    total = Stefan_Boltzmann * 2856**4 / np.pi  # W·sr⁻¹·m⁻², all wavelengths
    grid = np.arange(400, 701, 5)
    share = planck_radiance(grid, 2856).sum() * 5 / total
    done = run_cli("light", "blackbody:2856", "--total-power", "100", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert share * 100 == pytest.approx(6.646, abs=1e-3)
    assert data["radiant_flux_w"] == pytest.approx(100 * share, rel=1e-6)
    assert data["full_range"]["share_in_grid"] == pytest.approx(share, rel=1e-6)
    v = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    fine = np.linspace(400, 700, 30001)  # 0.01 nm: the integral to ~1e-7
    integral = np.trapezoid(
        planck_radiance(fine, 2856) * np.interp(fine, v.wavelengths, v.values), fine
    )
    lumens = 683 * integral / total * 100
    assert data["luminous_flux_lm"] == pytest.approx(lumens, rel=1e-3)
    # --power is within the grid: the full range is that over the same share.
    power = json.loads(run_cli("light", "blackbody:2856", "--power", "100", "--json").stdout)
    assert power["full_range"]["radiant_flux_w"] == pytest.approx(100 / share, rel=1e-6)
    assert power["full_range"]["radiant_flux_w"] == pytest.approx(1504.6, abs=0.1)


def test_share_is_one_when_the_grid_is_the_data(colour):
    """On CIE A's own samples (300–780/5 nm) the grid holds all of the light's power."""
    done = run_cli("light", "cie:A", "--power", "1", "--grid", "300:780:5", "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["full_range"]["share_in_grid"] == pytest.approx(1.0, 1e-12)


# --- 10: sRGB encoding of negative values ---------------------------------------------------


def test_srgb_encodes_negatives_by_the_mirrored_curve():
    from spectral.colorimetry.spaces import colour_space

    srgb = colour_space("srgb")
    values = np.array([-3.395, -0.5, -0.001, 0.0, 0.001, 0.5, 3.395])
    encoded = srgb.encode(values)
    np.testing.assert_allclose(encoded[:3], -srgb.encode(-values[:3]), rtol=1e-15)
    assert encoded[0] == pytest.approx(-(1.055 * 3.395 ** (1 / 2.4) - 0.055), rel=1e-6)
    np.testing.assert_allclose(srgb.decode(encoded), values, rtol=1e-12, atol=1e-15)


def test_spectra_show_prints_a_negative_channel_on_the_encoded_scale():
    done = run_cli("spectra", "show", "led:450")
    assert done.returncode == 0, done.stderr
    line = next(x for x in done.stdout.splitlines() if x.startswith("# sRGB (encoded"))
    r, g, b = (float(v) for v in line.split(":")[1].split()[:3])
    # linear G is −3.395 (far out of gamut): mirrored encoding −1.70, not 12.92 × −3.395
    assert g == pytest.approx(-(1.055 * 3.3946 ** (1 / 2.4) - 0.055), abs=2e-3)
    assert -2 < g < 0 and b > 1 and r > 1


def test_share_is_at_most_one_on_a_coarse_grid():
    """A 1 nm-wide LED on 5 nm samples: Σ v·Δλ over the grid exceeds the light's own
    integral (3.8 times); the grid then holds all of it, not 377 %."""
    done = run_cli("light", "led:450:1", "--total-power", "2", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["full_range"]["share_in_grid"] == 1.0
    assert data["radiant_flux_w"] == pytest.approx(2.0, rel=1e-12)


# --- 3: a signal during the final renames ---------------------------------------------------


def test_termination_inside_the_renames_undoes_them(tmp_path, monkeypatch):
    """A Terminated raised by the second rename (a SIGTERM handled meanwhile): the first
    output gets its old contents back, the second never appears, no temporary is left."""
    import os

    from spectral import files
    from spectral.files import OutputSet, Terminated

    old = tmp_path / "a.txt"
    old.write_text("old contents")
    new = tmp_path / "b.txt"
    real_replace = os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise Terminated(15)
        real_replace(src, dst)

    monkeypatch.setattr(files.os, "replace", replace)
    with pytest.raises(Terminated), OutputSet() as outputs:
        for target in (old, new):
            outputs.file(target)
            with outputs.writing(target) as tmp:
                tmp.write_text("new contents")
    assert old.read_text() == "old contents"
    assert not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_a_signal_in_a_critical_section_is_raised_when_it_ends():
    import signal

    from spectral.files import Terminated, _raise_terminated, _signals_held, signals_raise

    reached = []
    with pytest.raises(Terminated) as stopped, signals_raise():  # as the command line runs
        with _signals_held():
            _raise_terminated(signal.SIGTERM, None)  # the handler, while a section is open
            reached.append("after the handler")
    assert reached == ["after the handler"] and stopped.value.signum == signal.SIGTERM
    # Real signals to the process: SIGTERM under signals_raise, SIGINT's own handler.
    with pytest.raises(Terminated), signals_raise():
        with _signals_held():
            signal.raise_signal(signal.SIGTERM)
            reached.append("after SIGTERM")
    with pytest.raises(KeyboardInterrupt):
        with _signals_held():
            signal.raise_signal(signal.SIGINT)
            reached.append("after SIGINT")
    assert reached[1:] == ["after SIGTERM", "after SIGINT"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(Terminated), signals_raise():
        _raise_terminated(signal.SIGTERM, None)  # no section open: raised at once


# --- 1: no command replaces a file it reads -------------------------------------------------

REFLECTANCE = "wavelength_nm,value\n400,0.5\n700,0.5\n"
SCENE = """
[settings]
grid = {{start = 400, stop = 700, step = 20}}
[camera]
position = [0, 0, 5]
look_at = [0, 0, 0]
fov = 40
resolution = [8, 6]
[[lights]]
kind = "directional"
spectrum = "cie:D65"
direction = [0, 0, 1]
[[materials]]
name = "grey"
diffuse = "refl.csv"
[[objects]]
kind = "{kind}"
{geometry}
material = "grey"
"""
TRIANGLE_PLY = """ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
element face 1
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
3 0 1 2
"""


def _unchanged(folder, files):
    """Every file in ``folder`` is one of ``files`` (name → text) with that text."""
    assert {p.name: p.read_text() for p in folder.iterdir()} == files


def test_shade_refuses_to_replace_its_material_csv(tmp_path):
    (tmp_path / "v.txt").write_text("0 0 0 0 0 1\n")
    (tmp_path / "refl.csv").write_text(REFLECTANCE)
    done = run_cli("shade", "v.txt", "--material", "refl.csv", "--out", "refl.csv", cwd=tmp_path)
    assert done.returncode == 2
    assert "refl.csv: --out would replace the spectrum CSV the command reads" in done.stderr
    assert "not a reflectance spectrum" not in done.stderr
    _unchanged(tmp_path, {"v.txt": "0 0 0 0 0 1\n", "refl.csv": REFLECTANCE})


@pytest.mark.parametrize(
    ("kind", "geometry", "out"),
    [
        ("sphere", "center = [0, 0, 0]\nradius = 1", "refl.csv"),  # a material's CSV
        ("mesh", 'file = "m.ply"', "m.ply"),  # a mesh the scene names
    ],
)
def test_shade_refuses_to_replace_a_file_its_scene_reads(tmp_path, kind, geometry, out):
    files = {
        "v.txt": "0 0 0 0 0 1\n",
        "refl.csv": REFLECTANCE,
        "m.ply": TRIANGLE_PLY,
        "s.toml": SCENE.format(kind=kind, geometry=geometry),
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    done = run_cli("shade", "v.txt", "--scene", "s.toml", "--out", out, cwd=tmp_path)
    assert done.returncode == 2
    assert f"{out}: --out would replace the " in done.stderr and "the command reads" in done.stderr
    _unchanged(tmp_path, files)
    # The same scene with another output is fine.
    done = run_cli("shade", "v.txt", "--scene", "s.toml", "--out", "o.txt", cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_render_refuses_to_replace_a_file_its_scene_reads(tmp_path):
    """The scene's CSV is a link to the file --png names: the same file, resolved."""
    (tmp_path / "data.png").write_text(REFLECTANCE)
    (tmp_path / "refl.csv").symlink_to("data.png")
    scene = SCENE.format(kind="sphere", geometry="center = [0, 0, 0]\nradius = 1")
    (tmp_path / "s.toml").write_text(scene)
    done = run_cli("render", "s.toml", "--out", "x.exr", "--png", "data.png", cwd=tmp_path)
    assert done.returncode == 2
    assert "data.png: --png would replace the spectrum CSV the command reads" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.png", "refl.csv", "s.toml"]
    assert (tmp_path / "data.png").read_text() == REFLECTANCE


def test_reading_outside_an_output_set_is_unaffected(tmp_path):
    from spectral.files import SPECTRUM_MAX_BYTES, OutputSet, read_text

    path = tmp_path / "refl.csv"
    path.write_text(REFLECTANCE)
    assert read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES) == REFLECTANCE
    outputs = OutputSet()
    outputs.file(path, "--out")  # declared but not active: reads are not checked
    assert read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES) == REFLECTANCE
    with outputs, pytest.raises(Exception, match="--out would replace the spectrum CSV"):
        read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES)
    assert path.read_text() == REFLECTANCE


def test_shade_prints_the_built_in_scene_line_after_the_inputs_and_not_when_quiet(tmp_path):
    (tmp_path / "v.txt").write_text("0 0 0 0 0 1\n")
    bad = run_cli("shade", "missing.txt", "--out", "o.txt", cwd=tmp_path)
    assert bad.returncode == 2 and "built-in scene" not in bad.stdout
    quiet = run_cli("shade", "v.txt", "--out", "o.txt", "--quiet", cwd=tmp_path)
    assert quiet.returncode == 0 and "built-in scene" not in quiet.stdout
    loud = run_cli("shade", "v.txt", "--out", "o.txt", cwd=tmp_path)
    assert loud.stdout.startswith("built-in scene (no --scene):")


# --- 4: one default for the ΔE headline: infinite planes are background ---------------------


def test_select_objects_leaves_planes_out_by_default():
    from spectral.analysis.compare import select_objects

    labels = ["sphere 1 (white)", "plane 2 (floor)", "rectangle 3 (card)", "wall"]
    assert select_objects(labels) == (0, 2, 3)  # a rectangle is finite; a named object counts
    assert select_objects(labels, ["all"]) == (0, 1, 2, 3)
    assert select_objects(labels, ["floor", "white"]) == (0, 1)
    assert select_objects(labels, exclude=["card"]) == (0, 3)
    assert select_objects(["plane 1 (floor)"]) == (0,)  # only planes: they are what there is


def test_render_and_compare_leave_the_floor_out_of_the_headline(tmp_path):
    from spectral.colorimetry.difference import delta_e
    from spectral.io.exr import read_exr

    out = tmp_path / "t.exr"
    done = run_cli("render", "two_lights", "--model", "both", "--resolution", "64x40", "--out", out)
    assert done.returncode == 0, done.stderr
    a, b = tmp_path / "t.spectral-model.exr", tmp_path / "t.rgb-model.exr"
    ra, rb = read_exr(a), read_exr(b)
    de = delta_e(ra.rgb, rb.rgb, "srgb-linear")
    floor = ra.object_names.index("plane 5 (floor)")
    spheres = (ra.object_id >= 0) & (ra.object_id != floor)
    objects = ra.object_id >= 0
    headline = next(x for x in done.stdout.splitlines() if x.startswith("ΔE 2000 spectral vs RGB"))
    assert "4 of 5 objects (without plane 5 (floor))" in headline
    assert f"{int(spheres.sum())} pixels" in headline
    assert f"mean {de[spheres].mean():.3f}" in headline
    assert any("plane 5 (floor)" in x and "(left out)" in x for x in done.stdout.splitlines())
    # compare: the same rule from the EXRs' labels; --objects all takes every object
    report = json.loads(run_cli("compare", a, b, "--json").stdout)
    assert report["excluded"] == ["plane 5 (floor)"] and report["pixels"] == int(spheres.sum())
    assert report["stats"]["mean"] == pytest.approx(de[spheres].mean(), rel=1e-9)
    every = json.loads(run_cli("compare", a, b, "--json", "--objects", "all").stdout)
    assert every["excluded"] == [] and every["pixels"] == int(objects.sum())
    assert every["stats"]["mean"] == pytest.approx(de[objects].mean(), rel=1e-9)
    # render's --objects all too
    done = run_cli(
        "render",
        "two_lights",
        "--model",
        "both",
        "--resolution",
        "64x40",
        "--out",
        out,
        "--objects",
        "all",
    )
    assert f"over all 5 objects, {int(objects.sum())} pixels" in done.stdout


def test_demo_help_says_the_default_rule():
    done = run_cli("demo", "--help")
    text = " ".join(done.stdout.split())
    assert "default all objects" not in text
    assert "default every object but infinite planes" in text


# --- 5: ΔE of physical-flavour renders on the auto-exposure scale ---------------------------

PHYSICAL_SCENE = """
[settings]
shading = "physical"
grid = {start = 400, stop = 700, step = 20}

[camera]
position = [0, 1, 6]
look_at = [0, 0.5, 0]
fov = 40
resolution = [64, 48]

[[lights]]
kind = "point"
spectrum = "cie:A"
position = [2, 4, 4]
intensity = 0.01

[[materials]]
name = "cyan"
diffuse = "colorchecker:cyan"
specular = 0.1

[[materials]]
name = "orange"
diffuse = "colorchecker:orange"
specular = 0.1

[[materials]]
name = "floor"
diffuse = "colorchecker:neutral 8"
specular = 0.0

[[objects]]
kind = "sphere"
center = [-0.8, 0.7, 0]
radius = 0.7
material = "cyan"

[[objects]]
kind = "sphere"
center = [0.8, 0.7, 0]
radius = 0.7
material = "orange"

[[objects]]
kind = "plane"
point = [0, 0, 0]
normal = [0, 1, 0]
material = "floor"
"""


def test_physical_delta_e_is_on_the_auto_exposure_scale(tmp_path, colour):
    from spectral.colorimetry.difference import delta_e
    from spectral.io.exr import read_exr

    (tmp_path / "phys.toml").write_text(PHYSICAL_SCENE)
    done = run_cli("render", "phys.toml", "--model", "both", "--out", "p.exr", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    a, b = tmp_path / "p.spectral-model.exr", tmp_path / "p.rgb-model.exr"
    ra, rb = read_exr(a), read_exr(b)
    spheres = np.isin(ra.object_id, [0, 1])  # the floor (a plane) is background
    to_y = colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ[1]
    y = ra.rgb.astype(np.float64) @ to_y
    scale = 1 / np.percentile(y[spheres], 99)
    assert 1e5 < scale < 1e8  # absolute radiance: Y far below 1e-4 here
    de = delta_e(ra.rgb * scale, rb.rgb * scale, "srgb-linear")[spheres]
    raw = delta_e(ra.rgb, rb.rgb, "srgb-linear")[spheres]
    assert raw.mean() < 0.1 * de.mean()  # what the headline said before: near zero
    lines = done.stdout.splitlines()
    note = next(x for x in lines if x.startswith("ΔE on the scale where the 99th percentile"))
    assert float(note.split("× ")[1].split(")")[0]) == pytest.approx(scale, rel=1e-4)
    headline = next(x for x in lines if x.startswith("ΔE 2000 spectral vs RGB"))
    assert f"mean {de.mean():.3f}" in headline
    # compare: the same scale, from the EXRs' spectralShading = physical, kept in stats.json
    done = run_cli("compare", a, b, "--out", tmp_path / "cmp", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    report = json.loads((tmp_path / "cmp" / "stats.json").read_text())
    assert report["delta_e_scale"] == pytest.approx(scale, rel=1e-4)
    assert "99th percentile of Y" in report["delta_e_scale_rule"]
    assert report["stats"]["mean"] == pytest.approx(de.mean(), rel=1e-4)
    # RMSE stays in the images' units; classic renders are unchanged (their white is Y = 1)
    rmse = json.loads(run_cli("compare", a, b, "--metric", "rmse", "--json").stdout)
    assert rmse["delta_e_scale"] is None
    classic = tmp_path / "c.exr"
    run_cli("render", "two_lights", "--model", "both", "--resolution", "32x20", "--out", classic)
    pair = (tmp_path / "c.spectral-model.exr", tmp_path / "c.rgb-model.exr")
    assert json.loads(run_cli("compare", *pair, "--json").stdout)["delta_e_scale"] is None


# --- 6, 7: OBJ and PLY alike: vertices in no face, faces of zero area -----------------------

OBJ_UNUSED = "v 5 5 5\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 4\n"
PLY_UNUSED = """ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 1
property list uchar int vertex_indices
end_header
5 5 5
0 0 0
1 0 0
0 1 0
3 1 2 3
"""


@pytest.mark.parametrize(("name", "text"), [("m.obj", OBJ_UNUSED), ("m.ply", PLY_UNUSED)])
def test_vertices_in_no_face_are_ignored_with_a_note(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    done = run_cli("shade", name, "--out", "o.ply", "--format", "float", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"note: {name}: 1 vertex in no face ignored" in done.stderr
    from plyfile import PlyData

    ply = PlyData.read(tmp_path / "o.ply")
    xyz = np.stack([ply["vertex"][k] for k in "xyz"], axis=1)
    np.testing.assert_array_equal(xyz, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert [list(f) for f in ply["face"]["vertex_indices"]] == [[0, 1, 2]]
    np.testing.assert_allclose(np.stack([ply["vertex"][k] for k in ("nx", "ny", "nz")], 1)[:, 2], 1)


def test_a_zero_area_face_fails_only_its_own_vertices(tmp_path):
    # A square of two triangles, plus a zero-area triangle on two of its corners and a
    # fifth vertex on their line (it lies in no face with an area).
    square = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n"
    (tmp_path / "ok.obj").write_text(square + "f 2 2 4\n")
    done = run_cli("shade", "ok.obj", "--out", "o.txt", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    normals_ok = np.loadtxt(tmp_path / "o.txt")
    assert normals_ok.shape == (4, 6)
    (tmp_path / "bad.obj").write_text(square + "v 1 2 0\nf 2 4 5\n")
    done = run_cli("shade", "bad.obj", "--out", "o2.txt", cwd=tmp_path)
    assert done.returncode == 2
    # OBJ counts vertices from 1: the fifth 'v' line
    assert "bad.obj: vertex 5: zero-length normal: every face it is in has zero area" in (
        done.stderr
    )
    assert not (tmp_path / "o2.txt").exists()


# --- minor: messages, bounds, docs ----------------------------------------------------------


def test_an_exr_write_error_names_only_the_target(tmp_path, monkeypatch):
    import OpenEXR

    from spectral.colorimetry.spaces import colour_space
    from spectral.errors import SpectralError
    from spectral.io.exr import write_rgb_exr

    def full_disk(self, path):
        raise RuntimeError(
            f'Cannot open image file for writing: "{path}". No space left on device.'
        )

    monkeypatch.setattr(OpenEXR.File, "write", full_disk)
    target = tmp_path / "x.exr"
    with pytest.raises(SpectralError) as failed:
        write_rgb_exr(target, np.zeros((2, 2, 3)), colour_space("srgb-linear"))
    message = str(failed.value)
    assert message == (
        f'{target}: cannot write EXR (Cannot open image file for writing: "{target}". '
        "No space left on device.)"
    )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("geometry", "message"),
    [
        ('kind = "sphere"\nradius = 1e-300', "key 'radius': expected a number >= 1e-09"),
        ('kind = "rectangle"\nsize = [1e-300, 1]', "key 'size': expected a width and height in"),
        ('kind = "box"\nmin = [0, 0, 0]\nmax = [1, 1e-300, 1]', "by 1e-09 at least"),
    ],
)
def test_sizes_below_the_smallest_are_refused(tmp_path, geometry, message):
    from spectral.errors import SpectralError
    from spectral.scene.loader import load_scene

    text = (
        f'[[materials]]\nname = "grey"\ndiffuse = 0.5\n[[objects]]\n{geometry}\nmaterial = "grey"\n'
    )
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(SpectralError, match=message):
        load_scene(tmp_path / "s.toml")
    # The smallest size is accepted.
    ok = text.replace("1e-300", "1e-9")
    (tmp_path / "s.toml").write_text(ok)
    assert len(load_scene(tmp_path / "s.toml").objects) == 1


def test_spectrum_material_ambient_is_kd_plus_ks_in_the_physical_flavour(tmp_path):
    from spectral.scene.loader import load_scene, spectrum_material

    doc = " ".join(spectrum_material.__doc__.split())
    assert "ka = kd + ks in the physical one" in doc and "ka = kd)" not in doc
    scene = tmp_path / "p.toml"
    scene.write_text(
        '[settings]\nshading = "physical"\n[[lights]]\nkind = "directional"\n'
        'spectrum = "cie:D65"\ndirection = [0, 0, 1]\nirradiance = 1.0\n'
    )
    material = spectrum_material(load_scene(scene), "colorchecker:red", specular=0.2)
    np.testing.assert_allclose(material.ambient.values, material.diffuse.values + 0.2)


def test_docs_give_the_exposure_cap():
    from pathlib import Path

    from spectral.scene.camera import MAX_EXPOSURE_EV

    repo = Path(__file__).parents[1]
    pages = [repo / "README.md", *sorted((repo / "docs").glob("*.md"))]
    docs = "\n".join(page.read_text(encoding="utf-8") for page in pages)
    assert "any finite EV" not in docs
    cli = (repo / "docs" / "cli.md").read_text(encoding="utf-8")
    assert f"EV from −{MAX_EXPOSURE_EV:g} to {MAX_EXPOSURE_EV:g}" in cli


def test_spectra_show_refuses_a_plot_over_the_spectrum_it_reads(tmp_path):
    (tmp_path / "fig.png").write_text(REFLECTANCE)
    (tmp_path / "spec.csv").symlink_to("fig.png")
    done = run_cli("spectra", "show", "spec.csv", "--plot", "fig.png", cwd=tmp_path)
    assert done.returncode == 2
    assert "fig.png: --plot would replace the spectrum CSV the command reads" in done.stderr
    assert (tmp_path / "fig.png").read_text() == REFLECTANCE
    done = run_cli("spectra", "show", "spec.csv", "--plot", "other.png", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "other.png").read_bytes().startswith(b"\x89PNG")

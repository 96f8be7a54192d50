"""Reading inputs as people have them, and as a fuzzer makes them: spectrometer CSVs,
meshes without normals, bad bytes, devices, FIFOs, huge or deeply nested files."""

from __future__ import annotations

import functools
import os
import tracemalloc

import numpy as np
import pytest
from conftest import run_cli, write_text
from plyfile import PlyData, PlyElement

from spectral.errors import SpectralError
from spectral.files import SCENE_MAX_BYTES, read_bytes, read_text, text_chunks
from spectral.io import vertices as vertices_module
from spectral.io.vertices import read_vertex_data, read_vertices
from spectral.spectra.csvfile import read_csv
from spectral.spectra.library import resolve
from spectral.spectra.spectrum import Quantity, WavelengthGrid
from spectral.validate import MAX_TOML_NESTING, load_toml

COARSE = WavelengthGrid(400, 700, 100)
LATIN1_E = b"\xe9"  # 'é' in Latin-1: not UTF-8


def files_in(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# --- the one reader: regular files, bounded, UTF-8 ---------------------------------------


@pytest.fixture
def fifo(tmp_path):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    path = tmp_path / "pipe.csv"
    os.mkfifo(path)
    return path


def test_a_fifo_without_writer_is_refused_not_waited_for(fifo):
    for reader in (read_csv, load_toml, read_vertices):
        with pytest.raises(SpectralError, match=r"pipe\.csv: cannot read .*FIFO"):
            reader(fifo)


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_devices_are_refused_before_any_read():
    for reader in (read_csv, load_toml, read_vertices):
        with pytest.raises(SpectralError, match=r"/dev/zero: cannot read .*character device"):
            reader("/dev/zero")


def test_a_folder_is_named(tmp_path):
    with pytest.raises(SpectralError, match="cannot read scene file: it is a folder"):
        load_toml(tmp_path)


def test_size_bound_is_checked_and_said(tmp_path):
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (SCENE_MAX_BYTES + 1))
    with pytest.raises(SpectralError, match=r"big\.toml: scene file is 4\.0 MiB, above the limit"):
        load_toml(big)
    small = write_text(tmp_path / "s.txt", "x" * 100)
    with pytest.raises(SpectralError, match="above the limit of 99 bytes"):
        read_bytes(small, "test file", 99)
    assert read_bytes(small, "test file", 100) == b"x" * 100


@pytest.mark.parametrize(
    ("name", "body", "reader"),
    [
        ("s.csv", b"wavelength_nm,value\n# caf" + LATIN1_E + b"\n400,1\n700,1\n", read_csv),
        ("v.txt", b"0 0 0 0 0 1\n# caf" + LATIN1_E + b"\n1 1 1 0 0 1\n", read_vertices),
        ("s.toml", b"[settings]\n# caf" + LATIN1_E + b"\n", load_toml),
    ],
)
def test_a_latin1_byte_is_located(tmp_path, name, body, reader):
    path = tmp_path / name
    path.write_bytes(body)
    with pytest.raises(SpectralError) as info:
        reader(path)
    assert str(info.value).startswith(f"{path}:2: not UTF-8 text (byte 0xE9)")


def test_binary_garbage_and_nul_bytes_are_not_text(tmp_path):
    garbage = tmp_path / "g.csv"
    garbage.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(SpectralError, match=r"g\.csv:1: NUL byte: binary data, not a text"):
        read_csv(garbage)
    late = tmp_path / "late.csv"
    late.write_bytes(b"wavelength_nm,value\n400,1\n700\x00,1\n")
    with pytest.raises(SpectralError, match=r"late\.csv:3: NUL byte"):
        read_csv(late)


def test_a_bom_is_accepted_everywhere(tmp_path):
    bom = "\ufeff"
    vertices = write_text(tmp_path / "v.txt", bom + "0 0 0 0 0 2\n")
    np.testing.assert_allclose(read_vertices(vertices)[1], [[0, 0, 1]])
    csv = write_text(tmp_path / "s.csv", bom + "wavelength_nm,reflectance\n400,0.5\n700,0.5\n")
    assert read_csv(csv, COARSE).quantity is Quantity.REFLECTANCE
    scene = write_text(tmp_path / "s.toml", bom + "[settings]\nshadows = true\n")
    assert load_toml(scene) == {"settings": {"shadows": True}}


def test_text_chunks_end_at_lines_and_count_them(tmp_path):
    body = "".join(f"line {i}\n" for i in range(1, 101))
    path = write_text(tmp_path / "t.txt", body)
    chunks = list(text_chunks(path, "test file", 10_000, chunk_bytes=64))
    assert len(chunks) > 10
    assert "".join(text for _, text in chunks) == body == read_text(path, "test file", 10_000)
    for first_line, text in chunks:
        assert text.endswith("\n") and text.startswith(f"line {first_line}\n")
    one_long_line = write_text(tmp_path / "long.txt", "x" * 1000)
    with pytest.raises(SpectralError, match=r"long\.txt:1: a line longer than 64 bytes"):
        list(text_chunks(one_long_line, "test file", 10_000, chunk_bytes=64))


def test_commands_turn_bad_inputs_into_exit_2_and_write_nothing(tmp_path, fifo):
    (tmp_path / "latin1.csv").write_bytes(b"wavelength_nm,value\n# " + LATIN1_E + b"\n")
    (tmp_path / "latin1.txt").write_bytes(b"# " + LATIN1_E + b"\n0 0 0 0 0 1\n")
    (tmp_path / "latin1.toml").write_bytes(b"# " + LATIN1_E + b"\n")
    before = files_in(tmp_path)
    cases = [
        (("spectra", "show", "./latin1.csv"), "latin1.csv:2: not UTF-8"),
        (("shade", "latin1.txt", "--out", "o.txt"), "latin1.txt:1: not UTF-8"),
        (("render", "latin1.toml", "--out", "o.exr"), "latin1.toml:1: not UTF-8"),
        (("render", fifo.name, "--out", "o.exr"), "FIFO"),
        (("shade", "latin1.txt", "--scene", fifo.name, "--out", "o.txt"), "FIFO"),
        (("spectra", "show", f"./{fifo.name}"), "FIFO"),
    ]
    for args, message in cases:
        done = run_cli(*args, cwd=tmp_path)
        assert done.returncode == 2, (args, done.stderr)
        assert message in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert files_in(tmp_path) == before


# --- TOML nesting -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "a = " + "[" * 100_000 + "]" * 100_000 + "\n",
        "a = " + "{b = " * 5000 + "1" + "}" * 5000 + "\n",
        "[t]\nx = 1\na = " + "[" * 101 + "]" * 101 + "\n",
    ],
    ids=["arrays x1e5", "inline tables x5000", "101 deep on line 3"],
)
def test_deep_toml_nesting_is_a_located_error(tmp_path, text):
    path = write_text(tmp_path / "deep.toml", text)
    with pytest.raises(SpectralError, match=f"nested more than {MAX_TOML_NESTING} deep"):
        load_toml(path)
    if text.startswith("[t]"):
        with pytest.raises(SpectralError, match=r"deep\.toml:3: arrays or tables nested"):
            load_toml(path)


def test_long_dotted_keys_are_refused_before_the_parser_slows_down(tmp_path):
    """tomllib takes time quadratic in a dotted key's parts (1e5 parts: minutes)."""
    key = ".".join(["a"] * 100_000)
    for text in (
        f"x = 1\nsettings.{key} = 1\n",
        f"x = 1\n[{key}]\n",
        f"x = 1\ny = {{{key} = 1}}\n",
    ):
        path = write_text(tmp_path / "dots.toml", text)
        with pytest.raises(
            SpectralError, match=r"dots\.toml:2: a dotted key of more than 100 parts"
        ):
            load_toml(path)
    floats = "a = [" + ", ".join(["0.5"] * 500) + "]\nb.c.d = 1.5\n"
    assert load_toml(write_text(tmp_path / "floats.toml", floats))["b"] == {"c": {"d": 1.5}}
    dotted = ".".join(["a"] * 100)
    assert load_toml(write_text(tmp_path / "ok.toml", f"{dotted} = 1\n"))["a"]["a"]


def test_nesting_at_the_bound_and_brackets_in_strings_and_comments_are_fine(tmp_path):
    deep = "a = " + "[" * MAX_TOML_NESTING + "]" * MAX_TOML_NESTING + "\n"
    assert "a" in load_toml(write_text(tmp_path / "ok.toml", deep))
    brackets = "[" * 500
    text = f"s = \"{brackets}\"\nt = '{brackets}'\nu = '''\n{brackets}\n'''\n# {brackets}\n"
    assert load_toml(write_text(tmp_path / "str.toml", text))["s"] == brackets


# --- spectrometer CSVs --------------------------------------------------------------------


def test_tab_semicolon_and_space_separated_csvs_read_alike(tmp_path):
    expected = read_csv(
        write_text(tmp_path / "c.csv", "wavelength_nm,reflectance\n400,0.5\n700,0.25\n"), COARSE
    ).values
    bodies = {
        "t.csv": "wavelength_nm\treflectance\n400\t0.5\n700\t0.25\n",
        "s.csv": "wavelength_nm;reflectance\n400;0,5\n700;0,25\n",  # decimal commas
        "w.csv": "wavelength_nm reflectance\n400  0.5\n700 0.25\n",
        "q.csv": '"wavelength_nm","reflectance"\n"400","0.5"\n"700","0.25"\n',
    }
    for name, body in bodies.items():
        values = read_csv(write_text(tmp_path / name, body), COARSE).values
        np.testing.assert_allclose(values, expected, err_msg=name)
    np.testing.assert_allclose(expected, [0.5, 0.5 - 0.25 / 3, 0.5 - 0.5 / 3, 0.25])


def test_percent_headers_divide_by_100_and_plain_percent_values_get_a_hint(tmp_path):
    for header in ("lambda,R%", "wavelength_nm,reflectance_%", "nm,reflectance (%)", "nm,%"):
        path = write_text(tmp_path / "p.csv", f"{header}\n400,50\n700,20\n")
        spectrum = read_csv(path, COARSE)
        assert spectrum.quantity is Quantity.REFLECTANCE, header
        np.testing.assert_allclose(spectrum.values[[0, -1]], [0.5, 0.2], err_msg=header)
    plain = write_text(tmp_path / "plain.csv", "nm,reflectance\n400,0.5\n700,45\n")
    with pytest.raises(SpectralError, match=r"plain\.csv:3: reflectance 45 is above 1; .*"):
        read_csv(plain, COARSE)
    with pytest.raises(SpectralError, match="divide the values by 100"):
        read_csv(plain, COARSE)


def test_descending_wavelengths_are_sorted_and_their_errors_keep_file_lines(tmp_path):
    down = write_text(tmp_path / "d.csv", "wavelength_nm,value\n700,3\n550,2\n400,1\n")
    np.testing.assert_allclose(read_csv(down, COARSE).values, [1, 5 / 3, 7 / 3, 3])
    bad = write_text(tmp_path / "bad.csv", "wavelength_nm,value\n700,3\n550,-2\n400,1\n")
    with pytest.raises(SpectralError, match=r"bad\.csv:3: negative value -2"):
        read_csv(bad, COARSE)
    zigzag = write_text(tmp_path / "z.csv", "wavelength_nm,value\n700,3\n400,2\n550,1\n")
    with pytest.raises(SpectralError, match=r"z\.csv:3: wavelengths must increase strictly"):
        read_csv(zigzag, COARSE)


def test_unknown_header_words_are_rejected_naming_the_known_ones(tmp_path):
    path = write_text(tmp_path / "lr.csv", "lambda,R\n400,0.5\n700,0.5\n")
    with pytest.raises(SpectralError) as info:
        read_csv(path, COARSE)
    message = str(info.value)
    assert message.startswith(f"{path}:1: unknown quantity 'R' in the header")
    for word in ("reflectance", "relative", "energy", "photon", "value", "%"):
        assert word in message
    # The words that are known still declare their quantity.
    energy = write_text(tmp_path / "e.csv", "wavelength_nm,Energy\n400,1\n700,1\n")
    assert read_csv(energy, COARSE).quantity is Quantity.ENERGY


def test_a_messy_csv_goes_the_line_by_line_way_and_still_reads(tmp_path):
    messy = "wavelength_nm,value\n400, 1  # a comment\n   \n550 ,2\n700,3\n"
    values = read_csv(write_text(tmp_path / "m.csv", messy), COARSE).values
    np.testing.assert_allclose(values, [1, 1 + 2 / 3, 2 + 1 / 3, 3])
    underscore = write_text(tmp_path / "u.csv", "wavelength_nm,value\n400,1\n700,1_000\n")
    with pytest.raises(SpectralError, match=r"u\.csv:3: expected numbers"):
        read_csv(underscore, COARSE)


def test_a_large_csv_is_read_in_memory_proportional_to_its_size(tmp_path):
    rows = 100_000
    wl = np.linspace(380.0, 780.0, rows)
    path = tmp_path / "big.csv"
    table = np.stack([wl, np.full(rows, 0.5)], axis=1)
    np.savetxt(
        path, table, fmt="%.6f", delimiter=",", header="wavelength_nm,reflectance", comments=""
    )
    size = path.stat().st_size
    tracemalloc.start()
    try:
        spectrum = read_csv(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    np.testing.assert_allclose(spectrum.values, 0.5)
    # The text, its bytes while decoding, and 1 MiB pieces parsed by numpy (was ~35x).
    assert peak < 3 * size + 6 * 2**20, (peak, size)


def test_scale_factor_on_either_side_and_a_missing_colon_hint():
    gold = resolve("gold", COARSE, "reflectance").values
    np.testing.assert_allclose(resolve("gold*0.3", COARSE, "reflectance").values, 0.3 * gold)
    np.testing.assert_allclose(resolve("0.3 * gold", COARSE, "reflectance").values, 0.3 * gold)
    for typo, meant in (
        ("led450", "led:450"),
        ("mono 555", "mono:555"),
        ("Blackbody2856", "blackbody:2856"),
    ):
        with pytest.raises(
            SpectralError, match=f"unknown spectrum '{typo}' \\(did you mean '{meant}'"
        ):
            resolve(typo, COARSE)


# --- vertex files and meshes --------------------------------------------------------------


def test_vertex_text_in_chunks_gives_the_same_data_and_the_right_lines(tmp_path, monkeypatch):
    rng = np.random.default_rng(7)
    data = np.hstack([rng.normal(size=(300, 3)), rng.normal(size=(300, 3)) + 3])
    lines = ["# x y z nx ny nz"] + [" ".join(f"{v:.9g}" for v in row) for row in data]
    path = write_text(tmp_path / "v.txt", "\n".join(lines) + "\n")
    whole = read_vertices(path)
    small = functools.partial(text_chunks, chunk_bytes=256)
    monkeypatch.setattr(vertices_module, "text_chunks", small)
    chunked = read_vertices(path)
    np.testing.assert_array_equal(whole[0], chunked[0])
    np.testing.assert_array_equal(whole[1], chunked[1])
    np.testing.assert_allclose(whole[0], data[:, :3], rtol=1e-8)
    lines[251] = "0 0 0 1_000 0 1"  # a digit separator is not a number in a data file
    write_text(path, "\n".join(lines) + "\n")
    with pytest.raises(SpectralError, match=r"v\.txt:252: '1_000' is not a number"):
        read_vertices(path)
    lines[251] = "0 0 0 0 0 0"
    write_text(path, "\n".join(lines) + "\n")
    with pytest.raises(SpectralError, match=r"v\.txt:252: zero-length normal"):
        read_vertices(path)


def test_huge_and_tiny_normals_are_normalised_not_zeroed(tmp_path):
    path = write_text(tmp_path / "v.txt", "0 0 0 1e200 1e200 1e200\n0 0 0 0 -1e-200 0\n")
    _, normals = read_vertices(path)
    np.testing.assert_allclose(normals, [[3**-0.5] * 3, [0, -1, 0]])


def icosphere_ply(path, with_normals: bool = False, text: bool = False):
    trimesh = pytest.importorskip("trimesh")
    ball = trimesh.creation.icosphere(subdivisions=1, radius=2.0)
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4")]
    if with_normals:
        fields += [("nx", "f4"), ("ny", "f4"), ("nz", "f4")]
    vertex = np.empty(len(ball.vertices), dtype=fields)
    for i, axis in enumerate("xyz"):
        vertex[axis] = ball.vertices[:, i]
        if with_normals:
            vertex["n" + axis] = ball.vertices[:, i] / 2
    face = np.empty(len(ball.faces), dtype=[("vertex_indices", "O")])
    face["vertex_indices"] = list(ball.faces.astype(np.int32))
    elements = [
        PlyElement.describe(vertex, "vertex"),
        PlyElement.describe(face, "face", val_types={"vertex_indices": "i4"}),
    ]
    PlyData(elements, text=text).write(str(path))
    return ball


def test_a_ply_mesh_without_normals_gets_smooth_normals_from_its_faces(tmp_path):
    ball = icosphere_ply(tmp_path / "ball.ply")
    data = read_vertex_data(tmp_path / "ball.ply")
    # On a sphere's symmetric mesh the smooth normal is the radial direction.
    radial = ball.vertices / np.linalg.norm(ball.vertices, axis=1, keepdims=True)
    np.testing.assert_allclose(data.normals, radial, atol=1e-6)
    np.testing.assert_array_equal(np.array(data.faces), ball.faces)


def test_an_obj_mesh_is_a_vertex_file_too(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    ball = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    ball.export(tmp_path / "ball.obj", include_normals=False)
    data = read_vertex_data(tmp_path / "ball.obj")
    np.testing.assert_allclose(
        data.normals,
        ball.vertices / np.linalg.norm(ball.vertices, axis=1, keepdims=True),
        atol=1e-6,
    )
    assert len(data.faces) == 80


def test_shade_ply_output_keeps_the_faces_and_normals(tmp_path):
    ball = icosphere_ply(tmp_path / "ball.ply", with_normals=True, text=True)
    done = run_cli("shade", "ball.ply", "--out", "shaded.ply", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = PlyData.read(str(tmp_path / "shaded.ply"))
    np.testing.assert_array_equal(np.stack(out["face"]["vertex_indices"]), ball.faces)
    vertex = out["vertex"]
    normals = np.stack([vertex["nx"], vertex["ny"], vertex["nz"]], axis=1)
    np.testing.assert_allclose(normals, ball.vertices / 2, atol=1e-6)
    assert vertex["red"].dtype == np.uint8 and vertex["red"].max() > 0


def test_ply_errors_name_the_property_and_face(tmp_path):
    vertex = np.empty(
        2, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("nx", "O"), ("ny", "f4"), ("nz", "f4")]
    )
    vertex["x"] = vertex["y"] = vertex["z"] = vertex["ny"] = 0
    vertex["nz"] = 1
    vertex["nx"] = [np.array([0.0, 1.0], dtype=np.float32)] * 2
    PlyData([PlyElement.describe(vertex, "vertex", val_types={"nx": "f4"})]).write(
        str(tmp_path / "list.ply")
    )
    with pytest.raises(SpectralError, match=r"list\.ply: PLY vertex property 'nx' is a list"):
        read_vertices(tmp_path / "list.ply")
    ball = icosphere_ply(tmp_path / "ball.ply")
    ply = PlyData.read(str(tmp_path / "ball.ply"))
    ply["face"]["vertex_indices"][5] = np.array([0, 1, 99], dtype=np.int32)
    ply.write(str(tmp_path / "badface.ply"))
    with pytest.raises(
        SpectralError,
        match=rf"badface\.ply: face 5: expected at least 3 indices of the {len(ball.vertices)}",
    ):
        read_vertices(tmp_path / "badface.ply")


def test_mesh_errors_name_the_file_and_vertex(tmp_path):
    from spectral.scene.loader import scene_from_dict

    def load(obj_text: bytes, **extra):
        (tmp_path / "m.obj").write_bytes(obj_text)
        obj = {"kind": "mesh", "file": "m.obj", "material": "w", **extra}
        return scene_from_dict({"materials": WHITE, "objects": [obj]}, "s", base_dir=tmp_path)

    triangle = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
    assert load(triangle).objects[0].smooth and not load(triangle, flat=True).objects[0].smooth
    with pytest.raises(SpectralError, match=r"m\.obj: vertex 1 is \[nan, 0\.0, 0\.0\]"):
        load(triangle.replace(b"v 1 0 0", b"v nan 0 0"))
    with pytest.raises(SpectralError, match=r"m\.obj: vertex 2 is \[0\.0, inf, 0\.0\]"):
        load(triangle.replace(b"v 0 1 0", b"v 0 inf 0"))
    with pytest.raises(SpectralError) as info:
        load(bytes(range(1, 256)) * 8)  # garbage: was "No module named 'charset_normalizer'"
    assert "m.obj:2: not UTF-8 text (byte 0x80)" in str(info.value)  # after b"\n" (10)
    assert "charset" not in str(info.value)
    with pytest.raises(SpectralError, match="key 'flat': expected true or false"):
        load(triangle, flat="yes")


WHITE = [{"name": "w", "diffuse": [0.8, 0.8, 0.8], "specular": 0.0}]


def ortho_mesh_scene(tmp_path, **mesh):
    from spectral.scene.loader import scene_from_dict

    return scene_from_dict(
        {
            "camera": {"kind": "orthographic", "position": [0, 0, 5], "width": 2.2},
            "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0.3, 0.4, 1]}],
            "materials": WHITE,
            "objects": [{"kind": "mesh", "file": "ball.obj", "material": "w", **mesh}],
        },
        "<test>",
        base_dir=tmp_path,
    )


def test_a_mesh_without_normals_renders_smooth_by_default(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    from spectral.renderer.render import render
    from spectral.scene.camera import Camera  # noqa: F401  (the scene's camera type)

    ball = trimesh.creation.icosphere(subdivisions=1, radius=1.0)
    ball.export(tmp_path / "ball.obj", include_normals=False)
    smooth = ortho_mesh_scene(tmp_path)
    camera = smooth.camera.with_resolution(64, 64)
    image = render(smooth, ("rgb",), camera=camera, progress=False)
    flat = render(ortho_mesh_scene(tmp_path, flat=True), ("rgb",), camera=camera, progress=False)
    hit = image.object_id >= 0
    distinct = [len(np.unique(np.round(r.images["rgb"][..., 1][hit], 6))) for r in (image, flat)]
    # 80 flat facets give at most 80 shades; smooth normals vary across every facet.
    assert distinct[1] <= 80 < 3 * 80 < distinct[0], distinct


# --- grids ---------------------------------------------------------------------------------


@pytest.mark.parametrize("text", ["400:700:1e-9", "1e-300:1:1e-300", "400:700:0.001"])
def test_grids_with_too_many_bands_are_refused_before_allocating(text):
    with pytest.raises(SpectralError, match="expected at most 10000 bands and a step of at least"):
        WavelengthGrid.parse(text)
    done = run_cli("spectra", "show", "constant:0.5", "--grid", text)
    assert done.returncode == 2 and done.stderr.startswith(f"spectral: error: --grid {text}:")


def test_a_grid_at_the_band_limit_is_fine():
    grid = WavelengthGrid(400, 499.99, 0.01)
    assert grid.count == 10_000 and grid.wavelengths[-1] == pytest.approx(499.99)
    with pytest.raises(SpectralError, match=r"400:500:0\.01: 10001 bands"):
        WavelengthGrid(400, 500, 0.01)


def test_a_grid_outside_the_observer_names_its_source(tmp_path):
    from spectral.scene.loader import scene_from_dict

    with pytest.raises(SpectralError, match=r"s\.toml: \[settings\]: key 'grid': the grid 850–900"):
        scene_from_dict({"settings": {"grid": "850:900:5"}}, "s.toml")
    with pytest.raises(SpectralError, match=r"s\.toml: grid override 200:350:5: .*360–830 nm"):
        scene_from_dict({}, "s.toml", grid=WavelengthGrid(200, 350, 5))
    done = run_cli("render", "colorchecker", "--grid", "850:900:5", "--out", "x.exr", cwd=tmp_path)
    assert done.returncode == 2
    assert "--grid 850:900:5: the grid 850–900 nm step 5 nm has no band within" in done.stderr
    assert files_in(tmp_path) == []


def test_a_grid_beyond_the_observer_meets_the_data_rules_of_its_spectra(tmp_path):
    """A grid may leave the observer's range; then each spectrum's own rule applies: the
    ColorChecker's data (380–780 nm) refuses a 300 nm grid, naming the material and key."""
    done = run_cli("render", "colorchecker", "--grid", "300:780:10", "--out", "x.exr", cwd=tmp_path)
    assert done.returncode == 2
    assert "colorchecker: [[materials]] #1 ('floor'): key 'diffuse': spectrum 'colorchecker:" in (
        done.stderr
    )
    assert "data covers 380–780 nm but the grid is 300–780 nm" in done.stderr
    assert 'extrapolate = "hold"' in done.stderr
    assert "--extrapolate" not in done.stderr  # render has no such option: the scene's key
    assert files_in(tmp_path) == []


def test_spectral_exr_bands_outside_the_observer_name_the_file(tmp_path):
    from spectral.analysis.compare import load_render
    from spectral.io.exr import write_spectral_exr

    wavelengths = np.arange(850.0, 1001.0, 50.0)
    cube = np.ones((4, 6, wavelengths.size), dtype=np.float32)
    write_spectral_exr(tmp_path / "wide.exr", cube, wavelengths, np.ones((4, 6, 3), np.float32))
    with pytest.raises(SpectralError, match=r"wide\.exr: spectral bands: the grid 850–1000"):
        load_render(tmp_path / "wide.exr")


# --- late errors become load-time errors naming the field ---------------------------------


def scene_with(light=None, obj=None, settings=None):
    from spectral.scene.loader import scene_from_dict

    lights = [light or {"kind": "directional", "direction": [0, 0, 1]}]
    objects = [obj or {"kind": "sphere", "radius": 1, "material": "w"}]
    data = {"settings": settings or {}, "lights": lights, "materials": WHITE, "objects": objects}
    return scene_from_dict(data, "s.toml")


@pytest.mark.parametrize(
    ("light", "key"),
    [
        ({"kind": "directional", "direction": [0, 0, 1], "intensity": 1e308}, "intensity"),
        ({"kind": "point", "position": [0, 0, 3], "attenuation": [1e-300, 0, 0]}, "attenuation"),
        ({"kind": "point", "position": [0, 0, 3], "attenuation": [0, 0, 1e-30]}, "attenuation"),
    ],
)
def test_overflowing_lights_are_named_at_load(light, key):
    with pytest.raises(SpectralError, match=rf"\[\[lights\]\] #1: key '{key}': .* above 1e\+20"):
        scene_with(light)


def test_physical_overflow_is_named_too():
    light = {"kind": "point", "position": [0, 0, 3], "power": 1e300}
    with pytest.raises(SpectralError, match=r"key 'power': 1e\+300 makes the light's spectrum"):
        scene_with(light, settings={"shading": "physical"})


def test_huge_directions_are_normalised_and_huge_sizes_refused():
    plane = {"kind": "plane", "normal": [1e200, 1e200, 1e200], "material": "w"}
    np.testing.assert_allclose(scene_with(obj=plane).objects[0].normal, [3**-0.5] * 3)
    light = {"kind": "directional", "direction": [0, 1e-200, 0]}
    np.testing.assert_allclose(scene_with(light).lights[0].direction, [0, 1, 0])
    cases = [
        ({"kind": "sphere", "radius": 1, "material": "w", "transform": {"scale": 1e200}}, "scale"),
        ({"kind": "sphere", "radius": 1e200, "material": "w"}, "radius"),
        ({"kind": "sphere", "radius": 1, "center": [1e300, 0, 0], "material": "w"}, "center"),
        (
            {
                "kind": "sphere",
                "radius": 1,
                "material": "w",
                "transform": {"translate": [0, 0, 1e99]},
            },
            "translate",
        ),
    ]
    for obj, key in cases:
        with pytest.raises(SpectralError, match=rf"\[\[objects\]\] #1.*key '{key}'"):
            scene_with(obj=obj)


def test_a_scene_in_srgb_renders_linear_exrs_with_a_note(tmp_path):
    from spectral.io.exr import read_exr

    scene = """[settings]\nspace = "srgb"\n[camera]\nposition = [0, 0, 5]\nresolution = [16, 12]
[[lights]]\nkind = "directional"\ndirection = [0, 0, 1]
[[materials]]\nname = "w"\ndiffuse = 0.5\n[[objects]]\nkind = "sphere"\nradius = 1\nmaterial = "w"
"""
    write_text(tmp_path / "s.toml", scene)
    done = run_cli("render", "s.toml", "--out", "x.exr", "--quiet", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "note: EXRs are linear; writing srgb as srgb-linear" in done.stderr
    assert read_exr(tmp_path / "x.exr").attributes.get("colourSpace") == "srgb-linear"


# --- masks ---------------------------------------------------------------------------------


def png_header_only(path, width: int, height: int) -> None:
    """A PNG that declares width x height (one bit per pixel) and holds no pixel data."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))


def test_a_decompression_bomb_mask_is_refused_before_decoding(tmp_path):
    from spectral.analysis.compare import read_mask

    png_header_only(tmp_path / "bomb.png", 100_000, 100_000)
    with pytest.raises(SpectralError, match=r"bomb\.png: cannot read mask image \(Image size"):
        read_mask(tmp_path / "bomb.png", (48, 64))
    png_header_only(tmp_path / "big.png", 10_000, 8_000)  # under Pillow's guard, wrong size
    with pytest.raises(SpectralError, match=r"big\.png: mask is 10000x8000, the renders 64x48"):
        read_mask(tmp_path / "big.png", (48, 64))


def test_vertex_memory_stays_near_the_result(tmp_path, monkeypatch):
    """Chunked parsing into arrays sized from the file: the peak is the (n, 3) + (n, 3)
    result plus a few chunks (reading the whole text at once took ~6x the file)."""
    chunk = 128 * 1024
    monkeypatch.setattr(
        vertices_module, "text_chunks", functools.partial(text_chunks, chunk_bytes=chunk)
    )
    rng = np.random.default_rng(3)
    data = rng.normal(size=(50_000, 6))
    path = tmp_path / "v.txt"
    np.savetxt(path, data, fmt="%.6f")
    tracemalloc.start()
    try:
        positions, normals = read_vertices(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    np.testing.assert_allclose(positions, data[:, :3], atol=5e-7)
    result = positions.nbytes + normals.nbytes
    assert peak < 1.1 * result + 12 * chunk, (peak, result, path.stat().st_size)


def test_ply_counts_beyond_the_file_are_refused_before_allocating(tmp_path):
    header = "ply\nformat {}\nelement vertex {}\nproperty float x\nproperty float y\n"
    header += "property float z\nend_header\n"
    for fmt, body in (("binary_little_endian 1.0", b"\0" * 12), ("ascii 1.0", b"0 0 0\n")):
        path = tmp_path / "lie.ply"
        path.write_bytes(header.format(fmt, 10**9).encode() + body)
        with pytest.raises(
            SpectralError, match=r"lie\.ply: PLY header declares 1000000000 'vertex'"
        ):
            read_vertices(path)
        path.write_bytes(header.format(fmt, 1).encode() + body)  # the honest count
        with pytest.raises(SpectralError, match="lack nx, ny, nz and there are no faces"):
            read_vertices(path)


def test_extreme_wavelengths_are_compared_not_subtracted(tmp_path):
    import warnings

    path = write_text(tmp_path / "x.csv", "wavelength_nm,value\n1e308,2\n-1e308,2\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # np.diff overflowed with a RuntimeWarning
        np.testing.assert_allclose(read_csv(path, COARSE).values, 2)


def test_an_obj_of_2d_vertices_is_named_not_a_crash(tmp_path):
    path = tmp_path / "flat.obj"
    path.write_bytes(b"v 0 0\nv 1 0\nv 0 1\nf 1 2 3\n")  # found by mutating meshes
    with pytest.raises(SpectralError, match=r"flat\.obj: expected x y z vertices and triangle"):
        read_vertices(path)

"""Vertex lists: text and PLY in, coloured text and PLY out, errors with line numbers;
OBJ and PLY meshes with vertices in no face or faces of zero area."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import run_cli, write_text
from plyfile import PlyData, PlyElement

from spectral import SpectralError, read_vertices, write_vertices


def test_text_with_commas_whitespace_comments_and_blank_lines(tmp_path):
    path = write_text(
        tmp_path / "v.txt",
        "# x y z nx ny nz\n"
        "0 0 0 0 0 1\n"
        "\n"
        "1,2,3, 0,0,2   # a trailing comment\n"
        "   \t\n"
        "-1.5\t2e-1  3   3 4 0\n"
        "# the end\n",
    )
    positions, normals = read_vertices(path)
    np.testing.assert_allclose(positions, [[0, 0, 0], [1, 2, 3], [-1.5, 0.2, 3]])
    np.testing.assert_allclose(normals, [[0, 0, 1], [0, 0, 1], [0.6, 0.8, 0]])


def test_normals_are_normalised(tmp_path):
    rng = np.random.default_rng(5)
    data = np.hstack([rng.normal(size=(100, 3)), rng.normal(size=(100, 3)) * 7])
    path = tmp_path / "v.xyz"
    np.savetxt(path, data)
    positions, normals = read_vertices(path)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=1e-14)
    np.testing.assert_allclose(
        normals * np.linalg.norm(data[:, 3:], axis=1)[:, None], data[:, 3:], rtol=1e-12
    )
    np.testing.assert_allclose(positions, data[:, :3], rtol=1e-12)


def test_single_vertex_and_crlf(tmp_path):
    path = tmp_path / "one.txt"
    path.write_bytes(b"1 2 3 0 1 0\r\n")
    positions, normals = read_vertices(path)
    assert positions.shape == (1, 3)
    np.testing.assert_allclose(normals, [[0, 1, 0]])


def make_ply(path, rows, extra_props=()):
    dtype = [(n, "f4") for n in ("x", "y", "z", "nx", "ny", "nz", *extra_props)]
    vertex = np.array([tuple(r) for r in rows], dtype=dtype)
    PlyData([PlyElement.describe(vertex, "vertex")], text=True).write(str(path))
    return path


def test_ply_with_normals_in(tmp_path):
    path = make_ply(tmp_path / "in.ply", [(0, 0, 0, 0, 0, 3, 1), (1, 1, 1, 1, 0, 0, 2)], ("s",))
    positions, normals = read_vertices(path)
    np.testing.assert_allclose(positions, [[0, 0, 0], [1, 1, 1]])
    np.testing.assert_allclose(normals, [[0, 0, 1], [1, 0, 0]])


def test_ply_errors(tmp_path):
    no_normals = tmp_path / "pos.ply"
    vertex = np.array([(0, 0, 0)], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    PlyData([PlyElement.describe(vertex, "vertex")]).write(str(no_normals))
    with pytest.raises(SpectralError, match="lack nx, ny, nz"):
        read_vertices(no_normals)
    zero = make_ply(tmp_path / "zero.ply", [(0, 0, 0, 0, 0, 1), (0, 0, 0, 0, 0, 0)])
    with pytest.raises(SpectralError, match=r"zero\.ply: vertex 1: zero-length normal"):
        read_vertices(zero)
    nan = make_ply(tmp_path / "nan.ply", [(0, 0, np.nan, 0, 0, 1)])
    with pytest.raises(SpectralError, match="vertex 0: NaN or infinite"):
        read_vertices(nan)
    junk = write_text(tmp_path / "junk.ply", "not a ply\n")
    with pytest.raises(SpectralError, match="cannot read PLY"):
        read_vertices(junk)


@pytest.mark.parametrize(
    ("body", "line", "message"),
    [
        ("0 0 0 0 0 1\n0 0 0 0 1\n", 2, "expected 6 numbers 'x y z nx ny nz', found 5"),
        ("# header\n\n0 0 0 0 0 1\n0 0 0 0 0 1 7\n", 4, "found 7"),
        ("0 0 0 0 0 1\n0 0 zero 0 0 1\n", 2, "'zero' is not a number"),
        ("0,0,0,0,0,1\n0,0,0,0,0,1\n# c\n\n1 1 1 1 x 1\n", 5, "'x' is not a number"),
        ("# a\n0 0 0 0 0 1\n\n0 nan 0 0 0 1\n", 4, "NaN or infinite value"),
        ("0 0 0 0 0 1\n# c\n0 0 0 inf 0 1\n", 3, "NaN or infinite value"),
        ("0 0 0 0 0 1\n\n\n0 0 0 0 0 0\n", 4, "zero-length normal"),
        (
            "0 0 0 0 0 1\n0 0 0 0 0 0   # zero\n1 1 1 0 0 0\n",
            2,
            ":2 (and 1 more): zero-length normal",
        ),
    ],
)
def test_text_errors_name_the_line(tmp_path, body, line, message):
    path = write_text(tmp_path / "bad.txt", body)
    with pytest.raises(SpectralError) as info:
        read_vertices(path)
    text = str(info.value)
    assert text.startswith(f"{path}:{line}:") or text.startswith(f"{path}:{line} (and ")
    assert message in text


def test_empty_and_missing_files(tmp_path):
    empty = write_text(tmp_path / "empty.txt", "# nothing here\n\n")
    with pytest.raises(SpectralError, match="no vertices found"):
        read_vertices(empty)
    with pytest.raises(SpectralError, match="cannot read vertex file: no such file"):
        read_vertices(tmp_path / "missing.txt")
    binary = tmp_path / "bin.txt"
    binary.write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(SpectralError, match="a text vertex file"):
        read_vertices(binary)


POSITIONS = np.array([[0.0, 1.0, 2.0], [3.5, -4.25, 5.0]])
COLOURS = np.array([[0.1, 0.5, 0.9], [1.2, -0.1, 0.25]])


def test_write_txt_csv_xyz(tmp_path):
    extra = {"delta_e2000": np.array([1.5, 0.25])}
    write_vertices(tmp_path / "o.txt", POSITIONS, COLOURS, extra)
    txt = (tmp_path / "o.txt").read_text().splitlines()
    assert txt[0] == "# x y z r g b delta_e2000"
    np.testing.assert_allclose(
        np.loadtxt(tmp_path / "o.txt"),
        np.hstack([POSITIONS, COLOURS, extra["delta_e2000"][:, None]]),
    )
    write_vertices(tmp_path / "o.csv", POSITIONS, COLOURS)
    csv = (tmp_path / "o.csv").read_text().splitlines()
    assert csv[0] == "x,y,z,r,g,b"
    assert csv[1] == "0,1,2,0.1,0.5,0.9"
    write_vertices(tmp_path / "o.xyz", POSITIONS, COLOURS)
    xyz = (tmp_path / "o.xyz").read_text().splitlines()
    assert len(xyz) == 2 and xyz[1] == "3.5 -4.25 5 1.2 -0.1 0.25"
    # the written file reads back as a vertex list (x y z + colours as "normals")
    back, _ = read_vertices(tmp_path / "o.xyz")
    np.testing.assert_allclose(back, POSITIONS)


def test_write_eight_bit(tmp_path):
    write_vertices(tmp_path / "o.txt", POSITIONS, COLOURS, eight_bit=True)
    rows = np.loadtxt(tmp_path / "o.txt")
    np.testing.assert_array_equal(rows[:, 3:], [[26, 128, 230], [255, 0, 64]])


def test_write_ply_with_vertex_colours(tmp_path):
    write_vertices(
        tmp_path / "o.ply",
        POSITIONS,
        COLOURS,
        {"delta_e2000": np.array([1.0, 2.0])},
        eight_bit=True,
    )
    ply = PlyData.read(str(tmp_path / "o.ply"))
    v = ply["vertex"]
    assert v["red"].dtype == np.uint8
    np.testing.assert_array_equal(v["red"], [26, 255])
    np.testing.assert_array_equal(v["green"], [128, 0])
    np.testing.assert_array_equal(v["blue"], [230, 64])
    np.testing.assert_allclose(v["x"], POSITIONS[:, 0])
    np.testing.assert_allclose(v["delta_e2000"], [1.0, 2.0])
    write_vertices(tmp_path / "f.ply", POSITIONS, COLOURS)
    v = PlyData.read(str(tmp_path / "f.ply"))["vertex"]
    assert v["red"].dtype == np.float32
    np.testing.assert_allclose(v["green"], COLOURS[:, 1], rtol=1e-6)


def test_write_errors_leave_nothing_behind(tmp_path):
    with pytest.raises(SpectralError, match=r"unknown output format '\.obj'"):
        write_vertices(tmp_path / "o.obj", POSITIONS, COLOURS)
    with pytest.raises(SpectralError, match="does not exist"):
        write_vertices(tmp_path / "no" / "o.txt", POSITIONS, COLOURS)
    with pytest.raises(ValueError):
        write_vertices(tmp_path / "o.txt", POSITIONS, COLOURS[:1])  # shapes disagree
    assert list(tmp_path.iterdir()) == []


def test_write_replaces_atomically(tmp_path):
    target = tmp_path / "o.txt"
    target.write_text("old\n")
    with pytest.raises(ValueError):
        write_vertices(target, POSITIONS, COLOURS[:1])
    assert target.read_text() == "old\n"  # a failed write keeps the good file
    write_vertices(target, POSITIONS, COLOURS)
    assert target.read_text().startswith("# x y z r g b")
    assert [p.name for p in tmp_path.iterdir()] == ["o.txt"]


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_written_files_get_the_usual_mode_of_a_new_file(tmp_path, umask, mode):
    """The temporary file is private (0600) while it is written; the finished file has the
    mode any new file gets, 0666 less the umask."""
    import os
    import stat

    old = os.umask(umask)
    try:
        write_vertices(tmp_path / "o.ply", POSITIONS, COLOURS)
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "o.ply").stat().st_mode) == mode


# --- OBJ and PLY alike: vertices in no face, faces of zero area ------------------------------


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

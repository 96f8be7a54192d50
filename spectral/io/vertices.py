"""Vertex lists: read ``x y z nx ny nz`` text, PLY or OBJ, write coloured text or PLY.

Text input: one vertex per line, whitespace- or comma-separated, ``#`` starts a comment,
blank lines are skipped. Normals are normalised; a zero-length normal is an error. A PLY
or OBJ without normals gets smooth normals from its faces, and a PLY output keeps the
faces, so the result opens as a coloured mesh.
"""

from __future__ import annotations

import io
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..files import (
    MESH_MAX_BYTES,
    VERTEX_MAX_BYTES,
    atomic_output,
    decode_text,
    read_bytes,
    text_chunks,
)
from ..spectra.csvfile import is_number_text
from ..validate import COORDINATE_LIMIT, unit_rows
from .plain_mesh import read_plain_obj

TEXT_SUFFIXES = (".txt", ".xyz", ".csv")


@dataclass(frozen=True, eq=False)
class VertexData:
    """Vertices read from a file: positions (n, 3), unit normals (n, 3), and for a mesh
    (PLY with faces, OBJ) its faces: one array of vertex indices per face, else None."""

    positions: NDArray[np.float64]
    normals: NDArray[np.float64]
    faces: list[NDArray[np.int64]] | None = None
    ignored: int = 0
    """Vertices of a mesh in no face, left out (a mesh exporter often leaves them)."""


def read_vertices(path: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    Positions (n, 3) and unit normals (n, 3) from a text, PLY or OBJ vertex file.

    Text files hold ``x y z nx ny nz`` rows (the normals are normalised); a PLY or OBJ
    without normals gets smooth vertex normals from its faces (see
    :func:`read_vertex_data`).

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.txt``/``.xyz``/``.csv`` text file, ``.ply`` or ``.obj``.

    Returns
    -------
    positions : numpy.ndarray
        (n, 3) float64, world units.
    normals : numpy.ndarray
        (n, 3) float64 unit normals.

    Raises
    ------
    SpectralError
        If the file is missing, too large or malformed, or a normal is zero.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import spectral as sp
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "points.txt"
    ...     _ = path.write_text("0 0 0 0 0 1\\n1 0 0 0 0 2\\n")
    ...     positions, normals = sp.read_vertices(path)
    >>> positions.tolist(), normals.tolist()
    ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    """
    data = read_vertex_data(path)
    return data.positions, data.normals


def read_vertex_data(path: str | Path) -> VertexData:
    """Read a vertex file: ``x y z nx ny nz`` text (bounded by
    :data:`spectral.files.VERTEX_MAX_BYTES`, read in chunks), a PLY, or an OBJ mesh
    (bounded by :data:`spectral.files.MESH_MAX_BYTES`).

    A PLY or OBJ without normals gets smooth vertex normals from its faces (trimesh's
    angle-weighted average of the faces around each vertex; faces of zero area add
    nothing); its faces are kept. A mesh's vertices in no face are left out (counted in
    ``ignored``); a vertex whose faces all have zero area has no normal: an error naming
    it as the file counts vertices (from 1 in an OBJ, from 0 in a PLY).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    faces = None
    lines = None  # text files name lines in messages, meshes vertex numbers
    numbers = None
    ignored = 0
    if suffix in (".ply", ".obj"):
        data, faces, first = _read_ply(path) if suffix == ".ply" else _read_obj(path)
        if faces:
            data, faces, kept, ignored = _drop_unreferenced(data, faces)
            numbers = kept + first if first is not None else None
        positions, normals = np.ascontiguousarray(data[:, :3]), data[:, 3:6].copy()
    else:
        positions, normals = _read_text(path)
        lines = path
    if positions.shape[0] == 0:
        raise SpectralError(f"{path}: no vertices found; expected lines 'x y z nx ny nz'")
    bad = ~(np.all(np.isfinite(positions), axis=1) & np.all(np.isfinite(normals), axis=1))
    if bad.any():
        raise SpectralError(f"{_where(path, lines, bad)}: NaN or infinite value")
    huge = np.any(np.abs(positions) > COORDINATE_LIMIT, axis=1)
    if huge.any():
        raise SpectralError(f"{_where(path, lines, huge)}: coordinate beyond ±{COORDINATE_LIMIT:g}")
    normals = unit_rows(normals, in_place=True)
    zero = ~np.any(normals, axis=1)
    if zero.any():
        where = _where(path, lines, zero, numbers)
        if faces and not _on_a_face_with_area(positions, faces)[int(np.argmax(zero))]:
            raise SpectralError(
                f"{where}: zero-length normal: every face it is in has zero area; expected "
                "a vertex of a face with an area, or normals in the file"
            )
        raise SpectralError(f"{where}: zero-length normal")
    return VertexData(positions, normals, faces, ignored)


def _where(
    path: Path, lines: Path | None, mask: NDArray[np.bool_], numbers: NDArray | None = None
) -> str:
    """Where the first row of ``mask`` is: its line in a text file, else its vertex number
    (``numbers``: the file's number of each row, when known; else the row index)."""
    index = int(np.argmax(mask))
    count = int(mask.sum())
    more = f" (and {count - 1} more)" if count > 1 else ""
    if lines is None:
        return f"{path}: vertex {int(numbers[index]) if numbers is not None else index}{more}"
    return f"{path}:{_line_of_row(lines, index)}{more}"


def _fan(faces: list[NDArray[np.int64]]) -> NDArray[np.int64]:
    """Polygon faces fanned into triangles (m, 3)."""
    return np.array(
        [(f[0], f[k], f[k + 1]) for f in faces for k in range(1, len(f) - 1)], dtype=np.int64
    ).reshape(-1, 3)


def _on_a_face_with_area(
    positions: NDArray[np.float64], faces: list[NDArray[np.int64]]
) -> NDArray[np.bool_]:
    """Per vertex: whether one of its faces has a non-zero area."""
    triangles = _fan(faces)
    p = positions[triangles]
    with np.errstate(all="ignore"):
        area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    found = np.zeros(len(positions), dtype=bool)
    found[triangles[area > 0].ravel()] = True
    return found


def _drop_unreferenced(
    data: NDArray[np.float64], faces: list[NDArray[np.int64]]
) -> tuple[NDArray[np.float64], list[NDArray[np.int64]], NDArray[np.int64], int]:
    """A mesh's rows (x y z nx ny nz) without the vertices in no face, the faces renumbered,
    the kept rows' indices in the file, and how many were left out."""
    used = np.zeros(len(data), dtype=bool)
    for face in faces:
        used[face] = True
    kept = np.flatnonzero(used)
    if len(kept) == len(data):
        return data, faces, kept, 0
    new_index = np.cumsum(used) - 1
    return data[kept], [new_index[f] for f in faces], kept, len(data) - len(kept)


_COMMENT = re.compile(r"#[^\n]*")


def _chunks(path: Path):
    """(first line number, text with comments removed and commas as spaces) per chunk."""
    for first_line, text in text_chunks(path, "vertex file", VERTEX_MAX_BYTES):
        cleaned = _COMMENT.sub("", text) if "#" in text else text
        yield first_line, cleaned.replace(",", " ")


def _read_text(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions and (raw) normals of a text vertex file, parsed chunk by chunk by numpy
    into arrays sized from the file: memory stays near the (n, 3) + (n, 3) result."""
    try:
        size = os.stat(path).st_size
    except OSError:
        size = 0  # text_chunks reports why the file cannot be read
    positions = normals = np.zeros((0, 3))
    count = done_bytes = 0
    for first_line, cleaned in _chunks(path):
        done_bytes += len(cleaned)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # loadtxt warns on an empty chunk
                data = np.loadtxt(io.StringIO(cleaned), dtype=np.float64, ndmin=2)
            if data.size and data.shape[1] != 6:
                raise ValueError
        except ValueError:
            _raise_first_bad_line(path, cleaned, first_line)
            raise SpectralError(f"{path}: cannot parse; expected lines 'x y z nx ny nz'") from None
        if not data.size:
            continue
        rows = len(data)
        if count + rows > len(positions):
            # Room for the rest of the file at this chunk's rows per byte, and 5 % more.
            rest = max(size - done_bytes, 0) * rows / max(len(cleaned), 1)
            capacity = max(count + rows + int(1.05 * rest) + 16, int(1.5 * len(positions)))
            positions = _grown(positions, capacity, count)
            normals = _grown(normals, capacity, count)
        positions[count : count + rows] = data[:, :3]
        normals[count : count + rows] = data[:, 3:]
        count += rows
    if count < 0.9 * len(positions):  # much less than estimated (comments): give it back
        return positions[:count].copy(), normals[:count].copy()
    return positions[:count], normals[:count]


def _grown(array: NDArray[np.float64], capacity: int, count: int) -> NDArray[np.float64]:
    grown = np.empty((capacity, 3))
    grown[:count] = array[:count]
    return grown


def _line_of_row(path: Path, index: int) -> int:
    """The line number of data row ``index`` (0-based) of a text vertex file."""
    seen = 0
    for first_line, cleaned in _chunks(path):
        for lineno, line in enumerate(cleaned.split("\n"), first_line):
            if line.strip():
                if seen == index:
                    return lineno
                seen += 1
    raise AssertionError(index)


def _raise_first_bad_line(path: Path, cleaned: str, first_line: int) -> None:
    for lineno, line in enumerate(cleaned.split("\n"), first_line):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 6:
            raise SpectralError(
                f"{path}:{lineno}: expected 6 numbers 'x y z nx ny nz', found {len(fields)}"
            )
        for field in fields:
            if not is_number_text(field):
                raise SpectralError(f"{path}:{lineno}: {field!r} is not a number")


def _read_ply(path: Path) -> tuple[NDArray[np.float64], list[NDArray[np.int64]] | None, int]:
    """Rows x y z nx ny nz, faces (or None), and the number of the first vertex (0)."""
    from plyfile import PlyData, PlyListProperty

    raw = read_bytes(path, "PLY file", MESH_MAX_BYTES)
    check_ply_counts(raw, path)
    try:
        ply = PlyData.read(io.BytesIO(raw))
    except Exception as exc:  # plyfile raises several types for malformed files
        raise SpectralError(f"{path}: cannot read PLY file ({exc})") from None
    if "vertex" not in ply:
        raise SpectralError(f"{path}: PLY file has no 'vertex' element")
    vertex = ply["vertex"]
    properties = {p.name: p for p in vertex.properties}
    missing = [n for n in ("x", "y", "z") if n not in properties]
    if missing:
        raise SpectralError(f"{path}: PLY vertices lack {', '.join(missing)}; expected positions")
    wanted = ["x", "y", "z", *(n for n in ("nx", "ny", "nz") if n in properties)]
    for name in wanted:
        if isinstance(properties[name], PlyListProperty):
            raise SpectralError(
                f"{path}: PLY vertex property {name!r} is a list; expected a number per vertex"
            )
    positions = np.stack([np.asarray(vertex[n], dtype=np.float64) for n in wanted[:3]], axis=1)
    faces = _ply_faces(ply, path, len(positions))
    if len(wanted) == 6:
        normals = np.stack([np.asarray(vertex[n], dtype=np.float64) for n in wanted[3:]], axis=1)
    elif faces:
        normals = _face_normals(positions, faces, path)
    else:
        lacking = [n for n in ("nx", "ny", "nz") if n not in properties]
        raise SpectralError(
            f"{path}: PLY vertices lack {', '.join(lacking)} and there are no faces to "
            "compute normals from; expected normals or faces"
        )
    return np.hstack([positions, normals]), faces, 0


def _ply_faces(ply, path: Path, count: int) -> list[NDArray[np.int64]] | None:
    if "face" not in ply:
        return None
    element = ply["face"]
    names = [p.name for p in element.properties]
    key = next((n for n in ("vertex_indices", "vertex_index") if n in names), None)
    if key is None:
        raise SpectralError(f"{path}: PLY faces lack 'vertex_indices'")
    faces = [np.asarray(f, dtype=np.int64).ravel() for f in element[key]]
    _check_faces(faces, count, path)
    return faces


def _check_faces(faces: list[NDArray[np.int64]], count: int, path: Path) -> None:
    for i, face in enumerate(faces):
        if face.size < 3 or face.min() < 0 or face.max() >= count:
            raise SpectralError(
                f"{path}: face {i}: expected at least 3 indices of the {count} vertices, found "
                f"{face.tolist()}"
            )


def _face_normals(
    positions: NDArray[np.float64], faces: list[NDArray[np.int64]], path: Path
) -> NDArray[np.float64]:
    """Smooth vertex normals from polygon faces (fanned into triangles), as trimesh
    computes them for meshes in scenes (faces of zero area add nothing; vertices in no
    face get zeros, and are left out by the caller)."""
    import trimesh

    with np.errstate(all="ignore"):
        mesh = trimesh.Trimesh(positions, _fan(faces), process=False)
        return np.array(mesh.vertex_normals, dtype=np.float64)


def _read_obj(path: Path) -> tuple[NDArray[np.float64], list[NDArray[np.int64]], int | None]:
    """Rows x y z nx ny nz, faces, and the number of the first vertex as the file counts
    (1), or None when the rows are not the file's ``v`` lines one for one (trimesh splits a
    vertex whose faces give it several texture coordinates or normals)."""
    mesh = load_mesh_file(path, keep_order=True)
    faces = [np.asarray(f, dtype=np.int64) for f in np.asarray(mesh.faces)]
    normals = np.asarray(mesh.vertex_normals, dtype=np.float64)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    raw_count = mesh.metadata.get("spectral_v_lines")
    first = 1 if raw_count == len(vertices) else None
    return np.hstack([vertices, normals]), faces, first


_PLY_SIZES = {
    **dict.fromkeys(("char", "uchar", "int8", "uint8"), 1),
    **dict.fromkeys(("short", "ushort", "int16", "uint16"), 2),
    **dict.fromkeys(("int", "uint", "float", "int32", "uint32", "float32"), 4),
    **dict.fromkeys(("double", "float64"), 8),
}


def check_ply_counts(raw: bytes, path: Path) -> None:
    """Raise unless ``raw`` is a PLY whose header's element counts fit in the file: readers
    allocate count × row size up front, so a 100-byte file declaring 1e9 vertices would
    take gigabytes before failing. A binary row takes at least the sum of its scalar sizes
    (a list at least its count's), an ASCII row 2 bytes per property ("0 ")."""
    if not raw.startswith(b"ply"):
        raise SpectralError(f"{path}: cannot read PLY file: it does not start with 'ply'")
    end = raw.find(b"end_header")
    if end < 0:
        raise SpectralError(f"{path}: cannot read PLY file: its header has no 'end_header'")
    ascii_format = b"format ascii" in raw[:end]
    body = len(raw) - end
    needed, row, count, name = 0, 0, 0, ""
    for line in raw[:end].decode("ascii", "replace").splitlines():
        words = line.split()
        if words[:1] == ["element"] and len(words) == 3:
            needed += count * row
            name, row = words[1], 0
            count = int(words[2]) if words[2].isdigit() else 0
        elif words[:1] == ["property"] and len(words) >= 3:
            kind = words[2] if words[1] == "list" else words[1]
            row += 2 if ascii_format else _PLY_SIZES.get(kind, 1)
        if count * row > body or needed > body:
            raise SpectralError(
                f"{path}: PLY header declares {count} '{name}' rows, more than the file's "
                f"{body} bytes of data can hold"
            )
    if needed + count * row > body:
        raise SpectralError(f"{path}: PLY header declares more rows than the file holds")


def load_mesh_file(path: Path, keep_order: bool = False):
    """A trimesh.Trimesh from an OBJ or PLY file, read through the bounded reader (an OBJ
    must be UTF-8 text), or a :class:`~spectral.io.plain_mesh.PlainMesh` (the same arrays
    and attributes, without importing trimesh) from a plain OBJ; vertices checked finite
    and within ±COORDINATE_LIMIT. Errors are SpectralErrors naming the file.
    ``keep_order``: an OBJ's vertices stay its ``v`` lines, in order, also those in no face
    (trimesh drops them otherwise); the number of ``v`` lines is in
    ``metadata["spectral_v_lines"]``. ``metadata["spectral_file_normals"]`` says whether
    the file gave the vertex normals (else they are trimesh's, from the faces)."""
    kind = path.suffix.lower().lstrip(".")
    raw = read_bytes(path, "mesh file", MESH_MAX_BYTES)
    options = {}
    if kind == "obj":
        text = decode_text(raw, path, "OBJ mesh")
        plain = None if keep_order else read_plain_obj(text)
        if plain is not None:
            plain.metadata["spectral_file_normals"] = False
            _check_vertices(plain.vertices, path)
            return plain  # normals from the faces of finite vertices are finite
        raw = text.encode("utf-8")
        options["maintain_order"] = keep_order
    else:
        check_ply_counts(raw, path)
    import trimesh

    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            mesh = _one_mesh(
                trimesh.load(io.BytesIO(raw), file_type=kind, process=False, **options)
            )
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise SpectralError(f"{path}: cannot read mesh ({exc})") from None
    if isinstance(mesh, trimesh.Trimesh):
        # Normals trimesh was given (the file's) sit in its cache before anything asks for
        # them; its own exporters tell given from computed normals the same way.
        mesh.metadata["spectral_file_normals"] = "vertex_normals" in mesh._cache
    if kind == "obj" and isinstance(mesh, trimesh.Trimesh):
        mesh.metadata["spectral_v_lines"] = len(re.findall(rb"(?m)^[ \t]*v[ \t]", raw))
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise SpectralError(f"{path}: holds no triangles")
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise SpectralError(f"{path}: expected x y z vertices and triangle faces")
    _check_vertices(vertices, path)
    try:  # the file's normals, else trimesh's from the faces: checked now, not in shading
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            normals = np.asarray(mesh.vertex_normals, dtype=np.float64)
    except Exception as exc:  # trimesh's errors on inconsistent files vary
        raise SpectralError(f"{path}: cannot get vertex normals ({exc})") from None
    if normals.shape != vertices.shape:
        raise SpectralError(f"{path}: {len(normals)} vertex normals for {len(vertices)} vertices")
    bad = ~np.all(np.isfinite(normals), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise SpectralError(
            f"{path}: vertex {i} has the normal {normals[i].tolist()}; expected finite numbers"
        )
    return mesh


def _check_vertices(vertices: NDArray[np.float64], path: Path) -> None:
    bad = ~np.all(np.isfinite(vertices), axis=1) | np.any(
        np.abs(vertices) > COORDINATE_LIMIT, axis=1
    )
    if bad.any():
        i = int(np.argmax(bad))
        raise SpectralError(
            f"{path}: vertex {i} is {vertices[i].tolist()}; expected finite coordinates "
            f"within ±{COORDINATE_LIMIT:g}"
        )


def _one_mesh(loaded):
    """The one Trimesh of what trimesh.load read: the mesh itself, or a Scene's meshes (an
    OBJ's material groups) joined with the file's normals kept (``Scene.to_mesh`` drops
    them); None when it read no mesh."""
    import trimesh

    if isinstance(loaded, trimesh.Trimesh):
        return loaded
    if not isinstance(loaded, trimesh.Scene):
        return None
    parts = []
    for node in loaded.graph.nodes_geometry:
        matrix, name = loaded.graph[node]
        part = loaded.geometry[name]
        if isinstance(part, trimesh.Trimesh):
            if not np.allclose(matrix, np.eye(4)):
                part = part.copy()
                part.apply_transform(matrix)
            parts.append(part)
    return trimesh.util.concatenate(parts) if parts else None


def check_vertex_output(path: str | Path) -> Path:
    """``path`` as a Path; a SpectralError unless it names a vertex output format
    (.txt, .xyz, .csv text or .ply)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (*TEXT_SUFFIXES, ".ply"):
        raise SpectralError(
            f"{path}: unknown output format {suffix or '(none)'!r}; expected .txt, .xyz, .csv "
            "or .ply"
        )
    return path


def write_vertices(
    path: str | Path,
    positions: NDArray[np.float64],
    colours: NDArray[np.float64],
    extra: dict[str, NDArray[np.float64]] | None = None,
    eight_bit: bool = False,
    normals: NDArray[np.float64] | None = None,
    faces: list[NDArray[np.int64]] | None = None,
    progress: bool | None = False,
) -> None:
    """
    Write ``x y z r g b [extra…]`` as .txt/.xyz/.csv text or a PLY with vertex colours.

    ``eight_bit`` clips colours to [0, 1] and writes integers 0–255; otherwise floats
    (in a PLY float32, or double for a column float32 cannot hold). NaN or infinite values
    are refused before anything is written.
    A PLY also gets ``normals`` (nx ny nz) and ``faces`` (a face element) when given, so
    a shaded mesh stays a mesh; text formats hold points only. The file appears only when
    complete. ``progress`` shows a bar over the text rows (None: on a terminal); a million
    rows take seconds.

    Parameters
    ----------
    path : str or pathlib.Path
        The file; its suffix picks the format (``.ply`` or text).
    positions : numpy.ndarray
        (n, 3) positions.
    colours : numpy.ndarray
        (n, 3) colours (e.g. linear RGB from :func:`shade`).
    extra : dict of str to numpy.ndarray, optional
        More (n,) columns, by name.
    eight_bit : bool, optional
        Clip colours to [0, 1] and write 0–255 integers; default False (floats).
    normals : numpy.ndarray, optional
        (n, 3) normals (PLY only).
    faces : list of numpy.ndarray, optional
        Vertex indices of each face (PLY only).
    progress : bool or None, optional
        A bar over the text rows; None: on a terminal. Default False.

    Raises
    ------
    SpectralError
        If a value is NaN or infinite, or the file cannot be written. (Arrays of
        different lengths raise numpy's ValueError.)

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> import spectral as sp
    >>> positions = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    >>> colours = np.eye(3)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     sp.write_vertices(Path(folder) / "points.txt", positions, colours)
    ...     print((Path(folder) / "points.txt").read_text(), end="")
    ...     ply = Path(folder) / "points.ply"
    ...     sp.write_vertices(ply, positions, colours, normals=np.tile([0.0, 0.0, 1.0], (3, 1)))
    ...     normals = sp.read_vertices(ply)[1]
    # x y z r g b
    0 0 0 1 0 0
    1 0 0 0 1 0
    0 1 0 0 0 1
    >>> normals.tolist()
    [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    """
    path = check_vertex_output(path)
    suffix = path.suffix.lower()
    extra = extra or {}
    _check_finite(path, {"position": positions, "colour": colours, "normal": normals, **extra})
    if eight_bit:
        colours = np.round(np.clip(colours, 0.0, 1.0) * 255.0).astype(np.uint8)
    with atomic_output(path) as tmp:
        if suffix == ".ply":
            _write_ply(tmp, positions, colours, extra, normals, faces)
        else:
            _write_text(tmp, suffix, positions, colours, extra, eight_bit, progress)


def _check_finite(path: Path, columns: dict[str, NDArray | None]) -> None:
    """Before anything is written: a SpectralError naming the first vertex with a NaN or
    infinite value in one of ``columns`` (name → (n,) or (n, k) values)."""
    for name, values in columns.items():
        if values is None:
            continue
        values = np.asarray(values)
        bad = ~np.isfinite(values).reshape(len(values), -1).all(axis=1)
        if bad.any():
            count = int(bad.sum())
            more = f" (and {count - 1} more)" if count > 1 else ""
            raise SpectralError(
                f"{path}: vertex {int(np.argmax(bad))}{more}: {name} is NaN or infinite; "
                "expected finite values"
            )


def _ply_float(*arrays: NDArray) -> str:
    """PLY float type for values: float32, or double where float32 would overflow to inf
    (beyond ±3.4e38)."""
    limit = float(np.finfo(np.float32).max)
    fits = all(np.all(np.abs(np.asarray(a, dtype=np.float64)) <= limit) for a in arrays)
    return "f4" if fits else "f8"


TEXT_ROWS_PER_CHUNK = 1 << 16  # rows per np.savetxt call, one step of the progress bar


def _write_text(tmp, suffix, positions, colours, extra, eight_bit, progress) -> None:
    from ..progress import bar

    names = ["x", "y", "z", "r", "g", "b", *extra]
    columns = [positions, colours.astype(np.float64), *(v[:, None] for v in extra.values())]
    table = np.hstack(columns)
    colour_fmt = ["%d"] * 3 if eight_bit else ["%.6g"] * 3
    fmt = ["%.6g"] * 3 + colour_fmt + ["%.4f"] * len(extra)
    delimiter = "," if suffix == ".csv" else " "
    header = delimiter.join(names) if suffix != ".xyz" else ""
    comments = "" if suffix == ".csv" else "# "
    starts = range(0, len(table), TEXT_ROWS_PER_CHUNK)
    with open(tmp, "w", encoding="utf-8", newline="") as stream:
        if header:  # as np.savetxt writes it
            stream.write(comments + header + "\n")
        for start in bar(starts, progress if len(starts) > 1 else False, "writing", unit="chunk"):
            rows = table[start : start + TEXT_ROWS_PER_CHUNK]
            np.savetxt(stream, rows, fmt=fmt, delimiter=delimiter)


def _write_ply(tmp, positions, colours, extra, normals=None, faces=None) -> None:
    from plyfile import PlyData, PlyElement

    colour_type = "u1" if colours.dtype == np.uint8 else _ply_float(colours)
    position_type = _ply_float(positions)
    normal_fields = [("nx", "f4"), ("ny", "f4"), ("nz", "f4")] if normals is not None else []
    dtype = [
        ("x", position_type),
        ("y", position_type),
        ("z", position_type),
        *normal_fields,
        ("red", colour_type),
        ("green", colour_type),
        ("blue", colour_type),
        *((k, _ply_float(v)) for k, v in extra.items()),
    ]
    vertex = np.empty(len(positions), dtype=dtype)
    for i, axis in enumerate("xyz"):
        vertex[axis] = positions[:, i]
        if normals is not None:
            vertex["n" + axis] = normals[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        vertex[channel] = colours[:, i]
    for key, values in extra.items():
        vertex[key] = values
    elements = [PlyElement.describe(vertex, "vertex")]
    if faces:
        face = np.empty(len(faces), dtype=[("vertex_indices", "O")])
        face["vertex_indices"] = [np.asarray(f, dtype=np.int32) for f in faces]
        elements.append(
            PlyElement.describe(
                face, "face", len_types={"vertex_indices": "u1"}, val_types={"vertex_indices": "i4"}
            )
        )
    PlyData(elements, text=False).write(str(tmp))

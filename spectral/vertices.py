"""Vertex lists: read ``x y z nx ny nz`` text or PLY, write coloured text or PLY.

Text input: one vertex per line, whitespace- or comma-separated, ``#`` starts a comment,
blank lines are skipped. Normals are normalised; a zero-length normal is an error.
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .errors import SpectralError
from .fileio import atomic_output
from .spectrum import is_number_text

TEXT_SUFFIXES = (".txt", ".xyz", ".csv")


def read_vertices(path: str | Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions (n, 3) and unit normals (n, 3) from a text or PLY vertex file."""
    path = Path(path)
    if not path.is_file():
        raise SpectralError(f"{path}: no such vertex file")
    if path.suffix.lower() == ".ply":
        data, lines = _read_ply(path), None
    else:
        data, lines = _read_text(path)
    if data.shape[0] == 0:
        raise SpectralError(f"{path}: no vertices found; expected lines 'x y z nx ny nz'")
    bad = ~np.all(np.isfinite(data), axis=1)
    if bad.any():
        raise SpectralError(f"{_where(path, lines, bad)}: NaN or infinite value")
    positions, normals = data[:, :3], data[:, 3:6]
    length = np.sqrt(np.einsum("ij,ij->i", normals, normals))
    zero = length < 1e-12
    if zero.any():
        raise SpectralError(f"{_where(path, lines, zero)}: zero-length normal")
    return np.ascontiguousarray(positions), normals / length[:, None]


def _where(path: Path, lines: NDArray[np.intp] | None, mask: NDArray[np.bool_]) -> str:
    index = int(np.argmax(mask))
    count = int(mask.sum())
    more = f" (and {count - 1} more)" if count > 1 else ""
    if lines is None:
        return f"{path}: vertex {index}{more}"
    return f"{path}:{int(lines[index])}{more}"


_COMMENT = re.compile(r"#[^\n]*")


def _read_text(path: Path) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SpectralError(f"{path}: not a text file (expected 'x y z nx ny nz' lines)") from None
    cleaned = _COMMENT.sub("", text) if "#" in text else text
    cleaned = cleaned.replace(",", " ")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # loadtxt warns on an empty file; we report it
            data = np.loadtxt(io.StringIO(cleaned), dtype=np.float64, ndmin=2)
        if data.size and data.shape[1] != 6:
            raise ValueError
    except ValueError:
        _raise_first_bad_line(path, cleaned)
        raise SpectralError(f"{path}: cannot parse; expected lines 'x y z nx ny nz'") from None
    return data, _content_line_numbers(cleaned)


def _content_line_numbers(cleaned: str) -> NDArray[np.intp]:
    """1-based numbers of the lines that hold data (line numbers for error messages)."""
    return np.array(
        [i for i, line in enumerate(cleaned.split("\n"), 1) if line.strip()], dtype=np.intp
    )


def _raise_first_bad_line(path: Path, cleaned: str) -> None:
    for lineno, line in enumerate(cleaned.split("\n"), 1):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != 6:
            raise SpectralError(
                f"{path}:{lineno}: expected 6 numbers 'x y z nx ny nz', found {len(fields)}"
            )
        try:
            [float(f) for f in fields]
        except ValueError:
            bad = next(f for f in fields if not is_number_text(f))
            raise SpectralError(f"{path}:{lineno}: {bad!r} is not a number") from None


def _read_ply(path: Path) -> NDArray[np.float64]:
    from plyfile import PlyData

    try:
        ply = PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for malformed files
        raise SpectralError(f"{path}: cannot read PLY file ({exc})") from None
    if "vertex" not in ply:
        raise SpectralError(f"{path}: PLY file has no 'vertex' element")
    vertex = ply["vertex"]
    names = [p.name for p in vertex.properties]
    needed = ["x", "y", "z", "nx", "ny", "nz"]
    missing = [n for n in needed if n not in names]
    if missing:
        raise SpectralError(
            f"{path}: PLY vertices lack {', '.join(missing)}; expected positions and normals"
        )
    return np.stack([np.asarray(vertex[n], dtype=np.float64) for n in needed], axis=1)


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
) -> None:
    """Write ``x y z r g b [extra…]`` as .txt/.xyz/.csv text or a PLY with vertex colours.

    ``eight_bit`` clips colours to [0, 1] and writes integers 0–255; otherwise floats.
    The file appears only when complete.
    """
    path = check_vertex_output(path)
    suffix = path.suffix.lower()
    extra = extra or {}
    if eight_bit:
        colours = np.round(np.clip(colours, 0.0, 1.0) * 255.0).astype(np.uint8)
    with atomic_output(path) as tmp:
        if suffix == ".ply":
            _write_ply(tmp, positions, colours, extra)
        else:
            _write_text(tmp, suffix, positions, colours, extra, eight_bit)


def _write_text(tmp, suffix, positions, colours, extra, eight_bit) -> None:
    names = ["x", "y", "z", "r", "g", "b", *extra]
    columns = [positions, colours.astype(np.float64), *(v[:, None] for v in extra.values())]
    table = np.hstack(columns)
    colour_fmt = ["%d"] * 3 if eight_bit else ["%.6g"] * 3
    fmt = ["%.6g"] * 3 + colour_fmt + ["%.4f"] * len(extra)
    delimiter = "," if suffix == ".csv" else " "
    header = delimiter.join(names) if suffix != ".xyz" else ""
    comments = "" if suffix == ".csv" else "# "
    np.savetxt(tmp, table, fmt=fmt, delimiter=delimiter, header=header, comments=comments)


def _write_ply(tmp, positions, colours, extra) -> None:
    from plyfile import PlyData, PlyElement

    colour_type = "u1" if colours.dtype == np.uint8 else "f4"
    dtype = [
        ("x", "f4"),
        ("y", "f4"),
        ("z", "f4"),
        ("red", colour_type),
        ("green", colour_type),
        ("blue", colour_type),
        *((k, "f4") for k in extra),
    ]
    vertex = np.empty(len(positions), dtype=dtype)
    for i, axis in enumerate("xyz"):
        vertex[axis] = positions[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        vertex[channel] = colours[:, i]
    for key, values in extra.items():
        vertex[key] = values
    PlyData([PlyElement.describe(vertex, "vertex")], text=False).write(str(tmp))

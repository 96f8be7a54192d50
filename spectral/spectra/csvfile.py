"""Spectra from CSV files: a two-column ``wavelength_nm,Q`` table, bounded in size, with
errors that name the file and line; and the number syntax the input files share.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from array import array
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from .spectrum import DEFAULT_GRID, Extrapolation, Quantity, Spectrum, WavelengthGrid

CSV_QUANTITY_WORDS = tuple(q.value for q in Quantity)
CSV_NEUTRAL_WORDS = ("value", "values")
"""Second header names that declare no quantity (the caller's is used)."""
_DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", None: "whitespace"}


def _csv_quantity(cell: str, path: Path, line: int) -> tuple[Quantity | None, bool]:
    """The quantity a CSV's second header name declares (None: the caller's) and whether
    the values are percent (a ``%`` or ``percent`` in the name)."""
    lowered = cell.strip().lower()
    percent = "%" in lowered or "percent" in lowered
    word = re.sub(r"percent|[%()\[\]_\s-]+", " ", lowered).strip()
    if word in CSV_QUANTITY_WORDS:
        return Quantity(word), percent
    if percent:  # percent values are fractions of a whole: a reflectance
        return Quantity.REFLECTANCE, True
    if word in CSV_NEUTRAL_WORDS:
        return None, False
    raise SpectralError(
        f"{path}:{line}: unknown quantity {cell.strip()!r} in the header; expected "
        f"'wavelength_nm,Q' with Q one of {', '.join(CSV_QUANTITY_WORDS)} or value (a "
        "surface reads value as a reflectance, a light as relative); a % marks percent "
        "reflectance (e.g. 'R%', 'reflectance_%')"
    )


def read_csv(
    path: str | Path,
    grid: WavelengthGrid = DEFAULT_GRID,
    quantity: Quantity | str | None = None,
    extrapolate: Extrapolation = "error",
) -> Spectrum:
    """Read a two-column spectrum CSV: ``#`` comments, a header line, then
    ``wavelength_nm,value`` rows.

    - Separators: comma, semicolon, tab or spaces, as the header line uses them; with
      semicolons or tabs a decimal comma (``400;12,5``) is read as a decimal point.
    - The second header name declares the quantity: ``reflectance``, ``relative``,
      ``energy`` or ``photon`` override ``quantity``; ``value`` takes ``quantity``
      (default: relative); any other word is an error. A ``%`` or ``percent`` in it
      (``R%``, ``reflectance (%)``, ``%``) means percent values, divided by 100 here,
      of a reflectance unless a quantity word says otherwise.
    - Wavelengths (nm) increase strictly, or decrease strictly throughout (then sorted).

    The file is bounded by :data:`spectral.files.SPECTRUM_MAX_BYTES`. Errors name the
    file and line.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.
    grid : WavelengthGrid, optional
        The grid the samples are resampled to (linear interpolation); default
        :data:`DEFAULT_GRID`.
    quantity : Quantity or str, optional
        The quantity of a file whose header declares none (``value``); default None,
        read as :attr:`Quantity.RELATIVE`.
    extrapolate : {"error", "hold", "zero"}, optional
        Where ``grid`` leaves the file's wavelengths: an error (default), the end values
        held, or zeros.

    Returns
    -------
    Spectrum
        The spectrum on ``grid``, shape (Nλ,), named by the file's path.

    Raises
    ------
    SpectralError
        If the file is missing, too large or empty, the header is not two names or names
        an unknown quantity, a row is not two numbers, there are fewer than two rows, a
        value is NaN, infinite or negative, the wavelengths are not monotonic, a
        reflectance exceeds 1, or the grid leaves the data with ``extrapolate="error"``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import spectral as sp
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = Path(folder) / "filter.csv"
    ...     _ = path.write_text("wavelength_nm,R%\\n400,10\\n550,60\\n700,80\\n")
    ...     spectrum = sp.read_csv(path)
    >>> spectrum.quantity  # a % in the header: percent reflectance
    <Quantity.REFLECTANCE: 'reflectance'>
    >>> spectrum.values[[0, 30, 60]].round(3).tolist()  # 400, 550 and 700 nm
    [0.1, 0.6, 0.8]
    """
    from ..files import SPECTRUM_MAX_BYTES, read_text

    path = Path(path)
    text = read_text(path, "spectrum CSV", SPECTRUM_MAX_BYTES)
    header_line, header_text, body_start = _first_content_line(text)
    if header_text is None:
        raise SpectralError(f"{path}: empty spectrum file; expected a header and rows")
    delimiter = next((d for d in ("\t", ";", ",") if d in header_text), None)
    header = _cells(header_text, delimiter)
    if len(header) != 2 or is_number_text(header[0]):
        raise SpectralError(
            f"{path}:{header_line}: expected a header line such as 'wavelength_nm,value'"
        )
    declared, percent = _csv_quantity(header[1], path, header_line)
    quantity = Quantity(declared or quantity or Quantity.RELATIVE)
    decimal_comma = delimiter in ("\t", ";")  # they go with decimal commas: 400;12,5
    table, row_line = _csv_rows(text, body_start, delimiter, decimal_comma, path, header_line)
    if table.shape[0] < 2:
        raise SpectralError(f"{path}: expected at least two rows of samples")
    wl, values = table[:, 0], table[:, 1]
    rising = wl[1:] > wl[:-1]  # compared, not subtracted: 1e308 - -1e308 overflows
    descending = bool(np.all(wl[1:] < wl[:-1]))
    if descending:  # spectrometers often write them so: sort
        wl, values = wl[::-1], values[::-1]

    def fail(bad: NDArray[np.bool_], message) -> SpectralError:
        i = int(np.argmax(bad))
        row = len(wl) - 1 - i if descending else i
        return SpectralError(f"{path}:{row_line(row)}: {message(i)}")

    finite = np.isfinite(wl) & np.isfinite(values)
    if not finite.all():
        raise fail(~finite, lambda i: "NaN or infinite value")
    if not descending and not rising.all():
        bad = np.concatenate(([False], ~rising))
        raise fail(
            bad,
            lambda i: (
                f"wavelengths must increase strictly ({wl[i]:g} nm after "
                f"{wl[i - 1]:g} nm), or decrease throughout"
            ),
        )
    if np.any(values < 0):
        raise fail(values < 0, lambda i: f"negative value {values[i]:g}")
    if percent:
        values = values / 100.0
    if quantity is Quantity.REFLECTANCE and np.any(values > 1):
        hint = ""
        if not percent and values.max() <= 100:
            hint = (
                "; if the file holds percent, mark the header (e.g. "
                f"'{header[0].strip()},reflectance_%') or divide the values by 100"
            )
        raise fail(values > 1, lambda i: f"reflectance {values[i]:g} is above 1{hint}")
    try:
        return Spectrum.from_samples(wl, values, grid, quantity, str(path), extrapolate)
    except SpectralError as exc:
        raise SpectralError(str(exc).replace(f"spectrum {str(path)!r}", str(path))) from None


@dataclass(frozen=True, eq=False)
class ColumnTable:
    """A CSV table of named columns over wavelength, as :func:`read_columns` reads it."""

    path: Path
    comment: str
    """The file's first ``#`` comment line without the ``#`` (e.g. a ``Source:`` line);
    empty when it has none."""
    columns: tuple[str, ...]
    """The value columns' names, as the header has them (after ``wavelength_nm``)."""
    wavelengths_nm: NDArray[np.float64]
    """Sample wavelengths, nm, strictly increasing, shape (n,)."""
    values: NDArray[np.float64]
    """The samples, shape (n, len(columns)), in the file's own unit."""


@dataclass(frozen=True, eq=False)
class CsvRows:
    """The numeric rows of a CSV with a fixed header, as :func:`read_rows` reads them."""

    path: Path
    comment: str
    """The file's first ``#`` comment line without the ``#``; empty when it has none."""
    table: NDArray[np.float64]
    """The rows, shape (n, len(names)), finite, in the file's order."""
    line_of: Callable[[int], int]
    """The file's line number of row i (for messages)."""


def read_rows(path: str | Path, names: tuple[str, ...], what: str = "CSV table") -> CsvRows:
    """Read a CSV of numbers under the header ``names`` (compared ignoring case): ``#``
    comments, the header line, then rows of finite numbers, separated as :func:`read_csv`
    reads them. The file is bounded by :data:`spectral.files.SPECTRUM_MAX_BYTES`; every
    error names the file and line (and, for a bad value, the column)."""
    from ..files import SPECTRUM_MAX_BYTES, read_text

    path = Path(path)
    expected = ",".join(names)
    text = read_text(path, what, SPECTRUM_MAX_BYTES)
    comment = next(
        (ln.strip().lstrip("#").strip() for ln in text.splitlines() if ln.strip().startswith("#")),
        "",
    )
    header_line, header_text, body_start = _first_content_line(text)
    if header_text is None:
        raise SpectralError(f"{path}: empty {what}; expected the header '{expected}' and rows")
    delimiter = next((d for d in ("\t", ";", ",") if d in header_text), None)
    header = [c.strip().lower() for c in _cells(header_text, delimiter)]
    if header != list(names):
        missing = [n for n in names if n not in header]
        extra = [c for c in header if c not in names]
        found = [f"missing {', '.join(map(repr, missing))}"] if missing else []
        found += [f"unexpected {', '.join(map(repr, extra))}"] if extra else []
        raise SpectralError(
            f"{path}:{header_line}: expected the header '{expected}', found "
            f"{header_text!r} ({'; '.join(found) or 'columns out of order'})"
        )
    decimal_comma = delimiter in ("\t", ";")
    table, row_line = _csv_rows(
        text, body_start, delimiter, decimal_comma, path, header_line, names
    )
    bad = ~np.isfinite(table)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise SpectralError(
            f"{path}:{row_line(int(row))}: column {names[col]!r}: NaN or infinite value"
        )
    return CsvRows(path, comment, table, row_line)


def read_columns(
    path: str | Path, columns: tuple[str, ...], what: str = "CSV table"
) -> ColumnTable:
    """Read a CSV of several value columns: ``#`` comments, the header
    ``wavelength_nm,<columns...>`` (names compared ignoring case), then rows of numbers.

    Separators as :func:`read_csv` reads them. Wavelengths (nm) increase strictly, or
    decrease strictly throughout (then sorted); values are finite and not negative. The file
    is bounded by :data:`spectral.files.SPECTRUM_MAX_BYTES`. Every error names the file,
    the line and, for a bad value, the column.
    """
    rows = read_rows(path, ("wavelength_nm", *columns), what)
    path, comment, table, row_line = rows.path, rows.comment, rows.table, rows.line_of
    if table.shape[0] < 2:
        raise SpectralError(f"{path}: expected at least two rows of samples")
    wl, values = table[:, 0], table[:, 1:]
    descending = bool(np.all(wl[1:] < wl[:-1]))
    if descending:
        wl, values = wl[::-1], values[::-1]

    def line_of(i: int) -> int:
        return row_line(len(wl) - 1 - i if descending else i)

    rising = wl[1:] > wl[:-1]  # compared, not subtracted: no overflow
    if not descending and not rising.all():
        i = int(np.argmax(~rising)) + 1
        raise SpectralError(
            f"{path}:{line_of(i)}: column 'wavelength_nm': wavelengths must increase strictly "
            f"({wl[i]:g} nm after {wl[i - 1]:g} nm), or decrease throughout"
        )
    if np.any(values < 0):
        row, col = np.argwhere(values < 0)[0]
        raise SpectralError(
            f"{path}:{line_of(int(row))}: column {columns[col]!r}: negative value "
            f"{values[row, col]:g}; expected values >= 0"
        )
    wl, values = np.ascontiguousarray(wl), np.ascontiguousarray(values)
    wl.flags.writeable = values.flags.writeable = False
    return ColumnTable(path, comment, tuple(columns), wl, values)


def _first_content_line(text: str) -> tuple[int, str | None, int]:
    """(line number, stripped text, offset after it) of the first line that is neither
    blank nor a ``#`` comment; text None when there is none."""
    pos, lineno = 0, 0
    while pos < len(text):
        end = text.find("\n", pos)
        end = len(text) if end < 0 else end
        lineno += 1
        line = text[pos:end].strip()
        pos = end + 1
        if line and not line.startswith("#"):
            return lineno, line, pos
    return lineno, None, pos


def _cells(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return [c.strip().strip('"').strip() for c in next(csv.reader([line], delimiter=delimiter))]


def _csv_rows(
    text: str,
    start: int,
    delimiter: str | None,
    decimal_comma: bool,
    path: Path,
    header_line: int,
    names: tuple[str, ...] = ("wavelength_nm", "value"),
):
    """The (n, len(names)) samples of a CSV's rows (``text`` from offset ``start``, after the
    header on line ``header_line``; ``names``: the columns, for messages), and a function from
    sample index to its line number. numpy
    parses clean files, piece by piece (memory stays near the file's size); anything it
    refuses goes through a line by line reading that names the first bad line."""
    first_line = header_line + 1
    try:
        parts = []
        for piece in _pieces(text, start):
            if decimal_comma:
                piece = piece.replace(",", ".")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # loadtxt warns on an empty piece
                part = np.loadtxt(
                    io.StringIO(piece),
                    delimiter=delimiter,
                    comments="#",
                    quotechar='"' if delimiter else None,
                    ndmin=2,
                )
            if part.size and part.shape[1] != len(names):
                raise ValueError
            if part.size:
                parts.append(part)
        table = np.concatenate(parts) if parts else np.zeros((0, len(names)))
        return table, lambda i: _content_lines(text[start:], first_line)[i]
    except ValueError:
        pass
    body = text[start:].replace(",", ".") if decimal_comma else text[start:]
    samples = array("d")
    numbers: list[int] = []
    name = _DELIMITER_NAMES[delimiter]
    for lineno, raw in enumerate(io.StringIO(body), start=first_line):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        cells = _cells(line, delimiter)
        if len(cells) != len(names):
            raise SpectralError(
                f"{path}:{lineno}: expected {len(names)} {name}-separated values "
                f"({','.join(names)}), found {len(cells)}"
            )
        try:
            samples.extend(parse_number(cell) for cell in cells)
        except ValueError:
            raise SpectralError(f"{path}:{lineno}: expected numbers, found {cells!r}") from None
        numbers.append(lineno)
    table = np.frombuffer(samples, dtype=np.float64).reshape(-1, len(names))
    return table, numbers.__getitem__


def _pieces(text: str, start: int, size: int = 1 << 20):
    """``text[start:]`` in pieces of about ``size`` characters that end at a line end."""
    while start < len(text):
        end = text.find("\n", start + size)
        end = len(text) if end < 0 else end + 1
        yield text[start:end]
        start = end


def _content_lines(body: str, first_line: int) -> list[int]:
    """Line numbers of the data lines of a CSV body (for messages only)."""
    return [
        n
        for n, raw in enumerate(io.StringIO(body), start=first_line)
        if raw.split("#", 1)[0].strip()
    ]


def parse_number(text: str) -> float:
    """``text`` as a float, the way numbers are written in data files: no ``_`` digit
    separators (Python's ``float`` accepts ``1_000``); ValueError otherwise."""
    if "_" in text:
        raise ValueError(text)
    return float(text)


def is_number_text(text: str) -> bool:
    """Whether ``text`` parses as a float."""
    try:
        parse_number(text)
    except ValueError:
        return False
    return True

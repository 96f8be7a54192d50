"""colour-science's tables as plain arrays, so that commands need not import it.

Importing colour-science costs about half a second (it imports scipy's interpolation and
every one of its own subpackages), more than a small command's whole work. The tables the
package reads from it — the CIE observers, the photopic luminous efficiency, the
illuminants, the ColorChecker, the RGB colourspaces and their whites — are exported from
colour-science by code on first use into one ``.npz`` file of a versioned cache, and read
from there by later processes. Nothing is typed in: the file is made from the installed
colour-science, and its name carries that version, this module's :data:`FORMAT` and a
hash of its code, so an upgrade or an edit makes a new one (tests check every table
against colour-science itself); files no install has read for :data:`UNUSED_DAYS` are
removed when a new one is made.

Light-quality metrics (CCT, Ra, TM-30: colour-science's formulas, not tables) are kept
there too, per spectrum (:func:`remembered` / :func:`remember`), so describing a light a
second time needs no colour-science either.

The cache folder is ``SPECTRAL_CACHE_DIR``, else ``$XDG_CACHE_HOME/spectral``, else
``~/.cache/spectral``. Where it cannot be written (or there is none: no home directory) the
tables are made in memory in each process (as before the cache existed); a damaged file
(anything that does not read back as this module wrote it) is made again. Files are
written whole (a temporary, then a rename; Ctrl-C, SIGTERM and SIGHUP never leave the
temporary behind) with the mode the umask gives, so a folder shared by several users or
a cluster's workers serves them all.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import zipfile
from collections.abc import Callable
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .files import write_whole

FORMAT = 2
"""The layout of the exported file; raised when what is exported changes. The cache's
names carry it with :func:`code_digest` too, so that an edit of this module that forgets
to raise it still makes the tables afresh."""

OBSERVERS = {
    "cie1931": "CIE 1931 2 Degree Standard Observer",
    "cie1964": "CIE 1964 10 Degree Standard Observer",
}
"""The package's observer names and colour-science's."""

SRGB_TOP = 2.0
"""The tabulated sRGB curve's last encoded value (linear 4.95: whites a little above 1
stay on the table)."""
SRGB_SAMPLES = 2**16 + 1
"""Samples of each tabulated sRGB curve (:func:`srgb_curve`)."""
PHOTOPIC = "CIE 1924 Photopic Standard Observer"
COLORCHECKER = "ColorChecker N Ohta"


class Table(NamedTuple):
    """One tabulated spectrum: ``wavelengths`` (nm, increasing) and ``values`` (its unit,
    one column per channel for the observers), named as colour-science's spectra are."""

    wavelengths: NDArray[np.float64]
    values: NDArray[np.float64]


class RgbSpace(NamedTuple):
    """A colour-science RGB colourspace as numbers: XYZ (Y = 1) to linear RGB, the white's
    CIE 1931 xy and name, the primaries (rx, ry, gx, gy, bx, by)."""

    matrix_from_xyz: NDArray[np.float64]
    white_xy: tuple[float, float]
    white_name: str
    primaries_xy: tuple[float, ...]


def cache_folder() -> Path | None:
    """Where the exported tables and remembered metrics live (see the module's text); None
    when there is no such place (no variable and no home directory: a container's user
    without a passwd entry and no ``HOME``), and nothing is cached."""
    given = os.environ.get("SPECTRAL_CACHE_DIR")
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME")
    if not base:
        try:
            base = str(Path.home() / ".cache")
        except RuntimeError:  # "Could not determine home directory."
            return None
    return Path(base) / "spectral"


def colour_version() -> str:
    """The installed colour-science's version, read from its metadata (no import)."""
    return metadata.version("colour-science")


@cache
def code_digest() -> str:
    """8 hex digits of a hash of this module's source: what the tables are made by (the
    package's version's instead where the source cannot be read, as in a frozen app)."""
    try:
        code = Path(__file__).read_bytes()
    except OSError:
        from ._version import __version__

        code = __version__.encode()
    return hashlib.sha256(code).hexdigest()[:8]


def _tag() -> str:
    """What a cached table or remembered result was made with: colour-science's version,
    :data:`FORMAT` and :func:`code_digest`."""
    return f"{colour_version()}-tables-{FORMAT}-{code_digest()}"


def table_file() -> Path | None:
    """The exported tables' file for this colour-science, :data:`FORMAT` and this module's
    code (None: no cache folder, :func:`cache_folder`)."""
    folder = cache_folder()
    if folder is None:
        return None
    return folder / f"colour-science-{_tag()}.npz"


UNUSED_DAYS = 30
"""A cached table file or remembered result not read for this many days is removed when
tables are next exported (a new colour-science, format or code): several installs may
share one cache, each reading its own files, so only disuse marks a file stale."""


def _used(path: Path) -> None:
    """Mark ``path`` as read (its modification time, refreshed at most once a day)."""
    try:
        if time.time() - path.stat().st_mtime > 86400:
            os.utime(path)
    except OSError:
        pass


def _prune(folder: Path) -> None:
    """Remove the table files and remembered results in ``folder`` not read for
    :data:`UNUSED_DAYS`; what cannot be removed is left."""
    old = time.time() - UNUSED_DAYS * 86400
    for path in (*folder.glob("colour-science-*-tables-*.npz"), *folder.glob("remembered/*.json")):
        try:
            if path.stat().st_mtime < old:
                path.unlink()
        except OSError:
            pass


def _export() -> dict[str, NDArray]:
    """Every table, read from colour-science, as named arrays (names in ``index``)."""
    from .colour_science import colour, quiet

    arrays: dict[str, NDArray] = {}
    index: dict[str, list[str]] = {}

    def put(key: str, sd) -> None:
        arrays[f"{key}/wavelengths"] = np.asarray(sd.wavelengths, dtype=np.float64)
        arrays[f"{key}/values"] = np.asarray(sd.values, dtype=np.float64)

    with quiet():
        for name, full in OBSERVERS.items():
            put(f"cmfs/{name}", colour.MSDS_CMFS[full])
        put("photopic", colour.colorimetry.SDS_LEFS_PHOTOPIC[PHOTOPIC])
        index["illuminants"] = list(colour.SDS_ILLUMINANTS)
        for name in index["illuminants"]:
            put(f"illuminant/{name}", colour.SDS_ILLUMINANTS[name])
        patches = colour.SDS_COLOURCHECKERS[COLORCHECKER]
        index["colorchecker"] = list(patches)
        for i, name in enumerate(index["colorchecker"]):
            put(f"colorchecker/{i}", patches[name])
        index["rgb_spaces"] = list(colour.RGB_COLOURSPACES)
        index["rgb_white_names"] = []
        for i, name in enumerate(index["rgb_spaces"]):
            space = colour.RGB_COLOURSPACES[name]
            arrays[f"rgb/{i}/matrix"] = np.asarray(space.matrix_XYZ_to_RGB, dtype=np.float64)
            arrays[f"rgb/{i}/white_xy"] = np.asarray(space.whitepoint, dtype=np.float64)
            arrays[f"rgb/{i}/primaries"] = np.asarray(space.primaries, dtype=np.float64).ravel()
            white = str(space.whitepoint_name)
            index["rgb_white_names"].append(white)
            # The white's spectrum: the illuminant of that name, else the CIE D series at
            # the white's chromaticity (colour-science's, as spaces.white_spectrum says).
            if white in colour.SDS_ILLUMINANTS:
                sd = colour.SDS_ILLUMINANTS[white]
            else:
                sd = colour.sd_CIE_illuminant_D_series(np.asarray(space.whitepoint))
            put(f"rgb/{i}/white", sd)
        # The sRGB transfer curve both ways, each on an evenly spaced grid (srgb_curve).
        eotf = np.asarray(colour.models.eotf_sRGB(_srgb_grid(SRGB_TOP)), dtype=np.float64)
        arrays["srgb/eotf"] = eotf
        root = _srgb_grid(float(eotf[-1]) ** 0.25)  # evenly in the linear value's 4th root
        inverse = colour.models.eotf_inverse_sRGB(root**4)
        arrays["srgb/inverse_eotf"] = np.asarray(inverse, dtype=np.float64)
    return _pack(arrays, index)


def _pack(arrays: dict[str, NDArray], index: dict[str, list[str]]) -> dict[str, NDArray]:
    """Every array laid end to end in one ``data`` array, with each one's offset and shape
    in the ``index`` (JSON): one file member to read rather than hundreds."""
    shapes: dict[str, list] = {}
    offset = 0
    for key, array in arrays.items():
        shapes[key] = [offset, list(array.shape)]
        offset += array.size
    data = np.concatenate([a.ravel() for a in arrays.values()])
    return {"data": data, "index": np.array(json.dumps({"names": index, "arrays": shapes}))}


def _write(path: Path, arrays: dict[str, NDArray]) -> None:
    """Write ``arrays`` to ``path`` as one ``.npz``, whole or not at all."""
    write_whole(path, lambda stream: np.savez(stream, **arrays), "wb")


def _read(path: Path) -> tuple[NDArray[np.float64], dict]:
    """The packed data and its index as :func:`_write` wrote them to ``path``; any other
    content (truncated, altered, another layout) raises ValueError, a missing or
    unreadable file OSError."""
    try:
        with np.load(path, allow_pickle=False) as stored:
            data, index = stored["data"], json.loads(str(stored["index"]))
    except (zipfile.BadZipFile, KeyError, EOFError) as exc:  # not as written
        raise ValueError(f"{path}: {exc}") from exc
    try:
        names, shapes = index["names"], index["arrays"]
        whole = (
            data.dtype == np.float64
            and data.ndim == 1
            and set(names) >= _NAMES
            and set(shapes) >= _ARRAYS
            and all(offset + int(np.prod(shape)) <= data.size for offset, shape in shapes.values())
        )
    except (TypeError, ValueError, KeyError):
        whole = False
    if not whole:
        raise ValueError(f"{path}: not a table file of format {FORMAT}")
    return data, index


_NAMES = {"illuminants", "colorchecker", "rgb_spaces", "rgb_white_names"}
"""The lists every table file's index names."""
_ARRAYS = {
    "photopic/values",
    "srgb/eotf",
    "srgb/inverse_eotf",
    *(f"cmfs/{name}/{part}" for name in OBSERVERS for part in ("wavelengths", "values")),
}
"""Arrays every table file holds (the others follow the names in its index)."""


@cache
def _stored() -> tuple[NDArray[np.float64], dict]:
    """The exported tables (the packed data and its index): read from the cache, exported
    to it when absent or unreadable, made in memory when the cache cannot be written."""
    path = table_file()
    try:
        if path is None:
            raise FileNotFoundError("no cache folder")
        data, index = _read(path)
        _used(path)
    except (OSError, ValueError):  # absent, unreadable or damaged: made again
        packed = _export()
        data, index = packed["data"], json.loads(str(packed["index"]))
        if path is not None:
            try:
                _write(path, packed)
                _prune(path.parent)
            except OSError:
                pass  # a read-only home: every process makes its own tables
    data.flags.writeable = False
    return data, index


def _index() -> dict[str, list[str]]:
    return _stored()[1]["names"]


def _array(key: str) -> NDArray[np.float64]:
    data, index = _stored()
    offset, shape = index["arrays"][key]
    return data[offset : offset + int(np.prod(shape))].reshape(shape)


def _table(key: str) -> Table:
    return Table(_array(f"{key}/wavelengths"), _array(f"{key}/values"))


def cmfs_table(observer: str) -> Table:
    """The colour matching functions of ``observer`` (a key of :data:`OBSERVERS`): values
    (N, 3) x̄, ȳ, z̄, unitless."""
    return _table(f"cmfs/{observer}")


def photopic_table() -> Table:
    """CIE 1924 photopic luminous efficiency V(λ), unitless."""
    return _table("photopic")


def illuminant_names() -> list[str]:
    """colour-science's illuminant names, in its order (``FL11`` for the CIE's F11)."""
    return list(_index()["illuminants"])


def illuminant_table(name: str) -> Table:
    """The relative spectral power of the illuminant ``name`` (one of
    :func:`illuminant_names`), as colour-science tabulates it."""
    return _table(f"illuminant/{name}")


def colorchecker_tables() -> dict[str, Table]:
    """The 24 ColorChecker reflectances (N. Ohta's measurements), by patch name in chart
    order."""
    return {name: _table(f"colorchecker/{i}") for i, name in enumerate(_index()["colorchecker"])}


def rgb_space_names() -> list[str]:
    """colour-science's RGB colourspace names."""
    return list(_index()["rgb_spaces"])


def rgb_space(name: str) -> RgbSpace:
    """The RGB colourspace ``name`` (one of :func:`rgb_space_names`)."""
    i = _index()["rgb_spaces"].index(name)
    white = _array(f"rgb/{i}/white_xy")
    return RgbSpace(
        _array(f"rgb/{i}/matrix"),
        (float(white[0]), float(white[1])),
        _index()["rgb_white_names"][i],
        tuple(float(v) for v in _array(f"rgb/{i}/primaries")),
    )


def white_table(white_name: str, white_xy: tuple[float, float]) -> Table | None:
    """The spectrum of an RGB colourspace's white called ``white_name`` at ``white_xy``
    (the illuminant of that name, else the D-series spectrum at that chromaticity); None
    when no colourspace has that white."""
    for i, name in enumerate(_index()["rgb_white_names"]):
        xy = _array(f"rgb/{i}/white_xy")
        if name == white_name and (float(xy[0]), float(xy[1])) == tuple(white_xy):
            return _table(f"rgb/{i}/white")
    return None


def _srgb_grid(top: float) -> NDArray[np.float64]:
    return np.linspace(0.0, top, SRGB_SAMPLES)


class SrgbCurve(NamedTuple):
    """colour-science's sRGB transfer curve, tabulated both ways on evenly spaced grids, so
    that a value's place in a table is one division (no search): ``eotf`` the linear
    values at encoded values ``k · encoded_step`` (to :data:`SRGB_TOP`), ``inverse_eotf``
    the encoded values at linear values ``(k · root_step)⁴`` (the fourth root spreads the
    steep foot of the curve). Piecewise-linear interpolation is within 1e-7 of the curve
    (the worst at its knee)."""

    eotf: NDArray[np.float64]
    encoded_step: float
    inverse_eotf: NDArray[np.float64]
    root_step: float


def srgb_curve() -> SrgbCurve:
    """The sRGB curve's tables (:class:`SrgbCurve`)."""
    eotf = _array("srgb/eotf")
    encoded_step = float(_srgb_grid(SRGB_TOP)[1])
    root_step = float(_srgb_grid(float(eotf[-1]) ** 0.25)[1])
    return SrgbCurve(eotf, encoded_step, _array("srgb/inverse_eotf"), root_step)


# --- remembered results of colour-science's formulas ----------------------------------


def spectrum_key(kind: str, wavelengths: NDArray, values: NDArray) -> str:
    """A name for one result of ``kind`` on one spectrum: a hash of the kind (which should
    name every setting of the package's own that shapes the result), this colour-science,
    :data:`FORMAT` and this module's code, and the samples' exact bytes and counts (so no
    split of the same bytes between ``wavelengths`` and ``values`` gives the same name)."""
    wavelengths = np.ascontiguousarray(wavelengths, dtype=np.float64)
    values = np.ascontiguousarray(values, dtype=np.float64)
    digest = hashlib.sha256()
    digest.update(f"{kind}|{_tag()}|{wavelengths.size}|{values.size}|".encode())
    digest.update(wavelengths.tobytes())
    digest.update(values.tobytes())
    return digest.hexdigest()[:32]


def _remembered_file(key: str) -> Path | None:
    folder = cache_folder()
    return None if folder is None else folder / "remembered" / f"{key}.json"


def remembered(key: str) -> dict | None:
    """The result stored under ``key`` by :func:`remember` (a dict), or None."""
    path = _remembered_file(key)
    if path is None:
        return None
    try:
        found = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    _used(path)
    return found if isinstance(found, dict) else None


def remember(key: str, result: dict) -> None:
    """Store ``result`` (JSON-able) under ``key``, whole or not at all; a cache that cannot
    be written is left alone (the result is made again next time)."""
    path = _remembered_file(key)
    if path is None:
        return
    text = json.dumps(result)  # not JSON-able: a TypeError before any file is made
    try:
        write_whole(path, lambda stream: stream.write(text), "w")
    except OSError:
        pass


def remembered_values(
    kind: str, wavelengths: NDArray, parameters: tuple[float, ...], make: Callable[[], NDArray]
) -> NDArray[np.float64]:
    """The values ``make()`` gives for ``kind`` at ``parameters`` on ``wavelengths`` (nm),
    remembered after the first call (JSON keeps float64 exactly), so that a spectrum from a
    colour-science formula (a blackbody, an LED) needs no colour-science the next time."""
    key = spectrum_key(kind, wavelengths, np.asarray(parameters, dtype=np.float64))
    found = remembered(key)
    if found is not None:
        try:
            values = np.asarray(found["values"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            values = None
        if values is not None and values.shape == np.shape(wavelengths):
            return values  # else not as remember() wrote it: made again
    values = np.asarray(make(), dtype=np.float64)
    remember(key, {"values": values.tolist()})
    return values


__all__ = [
    "FORMAT",
    "OBSERVERS",
    "RgbSpace",
    "SrgbCurve",
    "Table",
    "cache_folder",
    "cmfs_table",
    "colorchecker_tables",
    "colour_version",
    "illuminant_names",
    "illuminant_table",
    "photopic_table",
    "remember",
    "remembered",
    "remembered_values",
    "rgb_space",
    "rgb_space_names",
    "spectrum_key",
    "srgb_curve",
    "table_file",
    "white_table",
]

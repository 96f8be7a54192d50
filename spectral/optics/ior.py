"""Refractive index per wavelength: the real index n(λ) and the extinction coefficient k(λ)
(both dimensionless; the complex index is n + ik), relative to vacuum (≈ air; SCHOTT's
catalogue indices are relative to air).

One naming syntax, :func:`parse_ior`, shared by scenes, the command line and the Python API:

=====================================  ==================================================
``1.5`` (a number, or its text)        a constant index, n > 0, k = 0
``"N-BK7"``, ``"BK7"``, ``"SF11"`` …   a shipped glass: SCHOTT Sellmeier coefficients
                                       (``glasses/sellmeier.csv``); ``fused_silica``
                                       (Malitson 1965) too
``"sellmeier:B1,B2,B3,C1,C2,C3"``      n² − 1 = Σ Bᵢλ²/(λ² − Cᵢ), λ in µm, Cᵢ in µm²
``"Au"``, ``"gold"``, ``"CuZn"`` …     a shipped metal: tabulated n, k (``metals/``),
                                       linear interpolation
``"path/to/file.csv"``                 a table with the header ``wavelength_nm,n`` or
                                       ``wavelength_nm,n,k``, linear interpolation
=====================================  ==================================================

Glasses with Sellmeier coefficients use them (exact at every wavelength); the tabulated
glasses of ``glasses/<Name>.csv`` (pbrt-v4's, sampled from the same fits) are the source
only for a glass without coefficients, and can always be read as a CSV path.
"""

from __future__ import annotations

import csv
import math
import numbers
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError, suggest
from ..shipped_data import data_dir as shipped_data

Extrapolation = Literal["error", "hold", "zero"]
"""Where wavelengths leave an index's data: ``"error"``; ``"hold"`` the end values;
``"zero"``: no interface there (n = 1, k = 0: a surface that neither reflects nor bends,
the index counterpart of a spectrum's zero)."""

D_LINE_NM = 587.5618
"""Helium d line, nm: where catalogues quote n_d (and the RGB model's one index)."""
F_LINE_NM = 486.1327
"""Hydrogen F line, nm."""
C_LINE_NM = 656.2725
"""Hydrogen C line, nm."""

"""Largest n, k table read (bytes): far above any measured table, so a wrong file fails
fast instead of filling memory."""
SELLMEIER_PREFIX = "sellmeier:"
METAL_ALIASES = {
    "gold": "Au",
    "silver": "Ag",
    "copper": "Cu",
    "aluminium": "Al",
    "aluminum": "Al",
    "brass": "CuZn",
}


@dataclass(frozen=True, eq=False)
class RefractiveIndex:
    """A refractive index n(λ) + i·k(λ), from exactly one of: a ``constant``, ``sellmeier``
    coefficients (B1, B2, B3 dimensionless; C1, C2, C3 in µm²), or a table (``table_nm`` in
    nm, ``table_n``, ``table_k`` dimensionless, interpolated linearly).

    ``range_nm`` is where the data holds (a table's span, a catalogue's validity range);
    beyond it ``extrapolate`` decides (see :data:`Extrapolation`). ``where`` names the
    field the index came from, for error messages; ``source`` says where the data comes
    from (a shipped file's first ``#`` line)."""

    name: str
    where: str = "ior"
    constant: float | None = None
    sellmeier: tuple[float, float, float, float, float, float] | None = None
    table_nm: NDArray[np.float64] | None = None
    table_n: NDArray[np.float64] | None = None
    table_k: NDArray[np.float64] | None = None
    range_nm: tuple[float, float] | None = None
    extrapolate: Extrapolation = "error"
    source: str = ""

    def __post_init__(self) -> None:
        given = [self.constant is not None, self.sellmeier is not None, self.table_n is not None]
        if sum(given) != 1:
            raise ValueError("RefractiveIndex needs exactly one of constant, sellmeier, table")
        if self.extrapolate not in ("error", "hold", "zero"):
            raise SpectralError(
                f"{self.where}: extrapolate must be 'error', 'hold' or 'zero', "
                f"found {self.extrapolate!r}"
            )

    @property
    def is_conductor(self) -> bool:
        """True when the data has absorption (k > 0 somewhere): a metal, not a dielectric."""
        return self.table_k is not None and bool(np.any(self.table_k > 0))

    def n(self, wavelengths_nm: ArrayLike) -> NDArray[np.float64]:
        """Real index n at ``wavelengths_nm`` (nm, any shape), dimensionless."""
        return self.nk(wavelengths_nm)[0]

    def k(self, wavelengths_nm: ArrayLike) -> NDArray[np.float64]:
        """Extinction coefficient k ≥ 0 at ``wavelengths_nm`` (nm); 0 for dielectrics."""
        return self.nk(wavelengths_nm)[1]

    def dispersive(self, wavelengths_nm: ArrayLike) -> bool:
        """True when n differs between the given wavelengths (nm): a ray through this surface
        takes a different direction per band."""
        if self.constant is not None:
            return False
        n = self.n(wavelengths_nm)
        return bool(n.size > 1 and np.ptp(n) > 0)

    def nk(self, wavelengths_nm: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(n, k) at ``wavelengths_nm`` (nm, any shape; each result has that shape)."""
        wl = np.asarray(wavelengths_nm, dtype=np.float64)
        if not np.all(np.isfinite(wl) & (wl > 0)):
            raise SpectralError(f"{self.where}: wavelengths must be finite and positive (nm)")
        inside, at = self._inside(wl)
        k = np.zeros(wl.shape)
        if self.constant is not None:
            n = np.full(wl.shape, self.constant)
        elif self.sellmeier is not None:
            n = _sellmeier_n(self.sellmeier, at, f"{self.where}: {self.name}")
        else:
            n = np.interp(at, self.table_nm, self.table_n)
            if self.table_k is not None:
                k = np.interp(at, self.table_nm, self.table_k)
        if inside is not None:  # extrapolate = "zero": no interface beyond the data
            n = np.where(inside, n, 1.0)
            k = np.where(inside, k, 0.0)
        return n, k

    def _inside(self, wl: NDArray[np.float64]) -> tuple[NDArray[np.bool_] | None, NDArray]:
        """(mask of wavelengths inside the data, or None when all are usable as they are;
        the wavelengths to evaluate at) under the extrapolation policy."""
        if self.range_nm is None or wl.size == 0:
            return None, wl
        lo, hi = self.range_nm
        tol = 1e-9 * hi  # a grid's float rounding at the table's ends is inside
        outside = (wl < lo - tol) | (wl > hi + tol)
        if not outside.any():
            return None, np.clip(wl, lo, hi)
        if self.extrapolate == "error":
            far = float(wl[outside].flat[0])
            raise SpectralError(
                f"{self.where}: {self.name} has data for {lo:g}–{hi:g} nm, but {far:g} nm is "
                "asked for; use wavelengths inside that range, or hold the end values "
                '(extrapolate="hold")'
            )
        clipped = np.clip(wl, lo, hi)
        return (~outside if self.extrapolate == "zero" else None), clipped


def _sellmeier_n(
    coefficients: tuple[float, ...], wavelengths_nm: NDArray[np.float64], where: str
) -> NDArray[np.float64]:
    """n from SCHOTT's form n² = 1 + Σ Bᵢλ²/(λ² − Cᵢ) (λ in µm, Cᵢ in µm²); a pole
    (λ² = Cᵢ) within the wavelengths' span, or n < 1, is an error naming ``where``."""
    b, c = coefficients[:3], coefficients[3:]
    lam2 = (wavelengths_nm / 1000.0) ** 2
    if lam2.size:
        lo, hi = float(lam2.min()), float(lam2.max())
        for ci in c:
            if ci > 0 and lo <= ci <= hi:  # n runs through infinity between two bands too
                raise SpectralError(
                    f"{where}: the Sellmeier term with C = {ci:g} µm² has a pole at "
                    f"{1000 * math.sqrt(ci):g} nm, inside the wavelengths asked for "
                    f"({1000 * math.sqrt(lo):g}–{1000 * math.sqrt(hi):g} nm)"
                )
    with np.errstate(all="ignore"):
        n2 = 1.0 + sum(bi * lam2 / (lam2 - ci) for bi, ci in zip(b, c, strict=True))
    bad = ~(np.isfinite(n2) & (n2 >= 1.0))  # NaN, or overflow of huge coefficients
    if np.any(bad):
        at = float(np.asarray(wavelengths_nm)[bad].flat[0])
        value = float(np.asarray(n2)[bad].flat[0])
        shown = f"n = {math.sqrt(value):.6g}" if value >= 0 else f"n² = {value:.6g}"
        raise SpectralError(
            f"{where}: the Sellmeier coefficients give {shown} at {at:g} nm; "
            "expected n ≥ 1 (check the order B1,B2,B3,C1,C2,C3 and that C is in µm²)"
        )
    return np.sqrt(n2)


# --- shipped data --------------------------------------------------------------------


def data_dir() -> Path:
    """Folder of the shipped optical data, holding ``metals/`` and ``glasses/``: the
    package's data folder (:func:`spectral.shipped_data.data_dir`)."""
    folder = shipped_data()
    if (folder / "metals").is_dir() and (folder / "glasses").is_dir():
        return folder
    raise SpectralError(
        f"the shipped optical data (metals/, glasses/) is missing; looked in {folder}"
    )


def _key(name: str) -> str:
    """A name as looked up: case, spaces, '_' and '-' do not matter (``n-bk7`` = ``N BK7``)."""
    return "-".join(name.strip().lower().replace("_", " ").replace("-", " ").split())


@cache
def _glasses() -> dict[str, RefractiveIndex]:
    """Shipped glasses by :func:`_key` of every accepted name."""
    folder = data_dir() / "glasses"
    path = folder / "sellmeier.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    source = lines[0].lstrip("#").strip()
    found: dict[str, RefractiveIndex] = {}
    for row in csv.DictReader(line for line in lines if not line.startswith("#")):
        coefficients = tuple(
            float(row[f]) for f in ("B1", "B2", "B3", "C1_um2", "C2_um2", "C3_um2")
        )
        span = (float(row["lambda_min_nm"]), float(row["lambda_max_nm"]))
        name = row["glass"]
        found[_key(name)] = RefractiveIndex(
            name, sellmeier=coefficients, range_nm=span, source=f"{source}; {row['source']}"
        )
    # SCHOTT's N- (lead-free) names answer without the prefix too, where no other glass
    # has that name: "BK7" is N-BK7 (the tables pbrt ships as BK7, SF11 … are N- fits).
    for key, glass in list(found.items()):
        if key.startswith("n-") and key[2:] not in found:
            found[key[2:]] = glass
    for table in sorted(folder.glob("*.csv")):
        if table.name != "sellmeier.csv" and _key(table.stem) not in found:
            found[_key(table.stem)] = read_index_csv(table, name=table.stem)
    return found


@cache
def _metals() -> dict[str, RefractiveIndex]:
    """Shipped metals by :func:`_key` of their symbol and common name."""
    found = {
        _key(p.stem): read_index_csv(p, name=p.stem)
        for p in sorted((data_dir() / "metals").glob("*.csv"))
    }
    for alias, symbol in METAL_ALIASES.items():
        if _key(symbol) in found:
            found[_key(alias)] = found[_key(symbol)]
    return found


def glass_names() -> list[str]:
    """The shipped glasses' names (the catalogue's; ``BK7`` for ``N-BK7`` works too)."""
    return sorted({g.name for g in _glasses().values()})


def metal_names() -> list[str]:
    """The shipped metals' symbols (``Au``; ``gold`` and the other common names work too)."""
    return sorted({m.name for m in _metals().values()})


def _accepted_names() -> list[str]:
    glasses = [*glass_names(), *(g[2:] for g in glass_names() if g.startswith("N-"))]
    return [*glasses, *metal_names(), *METAL_ALIASES]


# --- parsing -------------------------------------------------------------------------


def parse_ior(
    value: object,
    where: str = "ior",
    base_dir: Path | None = None,
    extrapolate: Extrapolation = "error",
    wavelengths_nm: ArrayLike | None = None,
) -> RefractiveIndex:
    """The refractive index ``value`` names (see the module docstring). ``where`` names the
    field for error messages; a :class:`RefractiveIndex` passes through, with these
    ``where`` and ``extrapolate`` (e.g. ``"scene.toml: [[materials]] 'glass': ior"``); relative
    CSV paths are looked up in ``base_dir`` (a scene's folder) first. With
    ``wavelengths_nm`` (nm) the index is evaluated there once, so that a Sellmeier pole or
    data that does not cover them fails here, at parse time."""
    parsed = value if isinstance(value, RefractiveIndex) else _parse(value, where, base_dir)
    index = replace(parsed, where=where, extrapolate=extrapolate)
    if wavelengths_nm is not None:
        index.nk(wavelengths_nm)
    return index


def _parse(value: object, where: str, base_dir: Path | None) -> RefractiveIndex:
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return _constant(float(value), where)
    if not isinstance(value, str) or not value.strip():
        raise SpectralError(
            f"{where}: expected a refractive index (a number such as 1.5, or a name such as "
            f"'N-BK7'), found {value!r}"
        )
    text = value.strip()
    try:
        number = float(text) if "_" not in text else None
    except ValueError:
        number = None
    if number is not None:
        return _constant(number, where)
    if text.lower().startswith(SELLMEIER_PREFIX):
        return _parse_sellmeier(text, where)
    if text.lower().endswith(".csv") or "/" in text or "\\" in text:
        path = Path(text).expanduser()
        if not path.is_absolute() and base_dir is not None and (base_dir / path).exists():
            path = base_dir / path
        return read_index_csv(path, where)
    key = _key(text)
    known = _glasses().get(key) or _metals().get(key)
    if known is not None:
        return known
    raise SpectralError(
        f"{where}: unknown glass or metal {text!r}{suggest(text, _accepted_names())}; "
        f"expected a number, a glass ({', '.join(glass_names())}), a metal "
        f"({', '.join(metal_names())} or {', '.join(METAL_ALIASES)}), "
        "'sellmeier:B1,B2,B3,C1,C2,C3' or a CSV file (wavelength_nm,n[,k])"
    )


def _constant(value: float, where: str) -> RefractiveIndex:
    # One rule with the Sellmeier form's: no glass has n < 1 (and 1/n would be > 1).
    if not (math.isfinite(value) and value >= 1):
        raise SpectralError(
            f"{where}: expected n ≥ 1, a finite number (no glass has n < 1), found {value:g}"
        )
    return RefractiveIndex(f"{value:g}", constant=value)


def _parse_sellmeier(text: str, where: str) -> RefractiveIndex:
    cells = [c.strip() for c in text[len(SELLMEIER_PREFIX) :].split(",")]
    try:
        coefficients = tuple(float(c) for c in cells)
    except ValueError:
        coefficients = ()
    if len(coefficients) != 6 or not all(math.isfinite(c) for c in coefficients):
        raise SpectralError(
            f"{where}: {text!r}: expected six finite numbers 'sellmeier:B1,B2,B3,C1,C2,C3' "
            f"(n² − 1 = Σ Bᵢλ²/(λ² − Cᵢ), λ in µm, Cᵢ in µm²), found {len(cells)} value(s)"
        )
    return RefractiveIndex(text, sellmeier=coefficients)  # type: ignore[arg-type]


def read_index_csv(path: str | Path, where: str = "", name: str = "") -> RefractiveIndex:
    """Read an index table: ``#`` comment lines, the header ``wavelength_nm,n`` or
    ``wavelength_nm,n,k``, then rows; wavelengths (nm) increase strictly, n > 0, k ≥ 0.
    Errors name ``where`` (the field), the file and the line."""
    from ..files import SPECTRUM_MAX_BYTES, read_text

    path = Path(path)
    at = f"{where}: {path}" if where else str(path)
    try:
        # The package's one bounded reader: regular files only, a size bound, UTF-8 with
        # BOM, and an input of the command's output set (never replaced by an output).
        text = read_text(path, "refractive index CSV", SPECTRUM_MAX_BYTES)
    except SpectralError as exc:
        raise SpectralError(f"{where}: {exc}" if where else str(exc)) from None
    header: list[str] | None = None
    rows: list[list[float]] = []
    comment = ""
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            comment = comment or line.lstrip("#").strip()
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = [c.lower() for c in cells]
            if header not in (["wavelength_nm", "n"], ["wavelength_nm", "n", "k"]):
                raise SpectralError(
                    f"{at}:{lineno}: expected the header 'wavelength_nm,n' or "
                    f"'wavelength_nm,n,k', found {line!r}"
                )
            continue
        if len(cells) != len(header):
            raise SpectralError(
                f"{at}:{lineno}: expected {len(header)} comma-separated values "
                f"({','.join(header)}), found {len(cells)}"
            )
        try:
            row = [float(c) for c in cells]
        except ValueError:
            raise SpectralError(f"{at}:{lineno}: expected numbers, found {line!r}") from None
        if not all(math.isfinite(v) for v in row):
            raise SpectralError(f"{at}:{lineno}: NaN or infinite value")
        wl, n, *k = row
        if wl <= 0 or (rows and wl <= rows[-1][0]):
            raise SpectralError(
                f"{at}:{lineno}: wavelengths (nm) must be positive and increase strictly, "
                f"found {wl:g}" + (f" after {rows[-1][0]:g}" if rows else "")
            )
        if n <= 0:
            raise SpectralError(f"{at}:{lineno}: n must be above 0, found {n:g}")
        if k and k[0] < 0:
            raise SpectralError(f"{at}:{lineno}: k must not be negative, found {k[0]:g}")
        rows.append(row)
    if header is None or len(rows) < 2:
        raise SpectralError(
            f"{at}: expected a header 'wavelength_nm,n[,k]' and at least two rows of samples"
        )
    table = np.array(rows)
    table.flags.writeable = False
    return RefractiveIndex(
        name or str(path),
        where=where or "ior",
        table_nm=table[:, 0],
        table_n=table[:, 1],
        table_k=table[:, 2] if table.shape[1] == 3 else None,
        range_nm=(float(table[0, 0]), float(table[-1, 0])),
        source=comment,
    )

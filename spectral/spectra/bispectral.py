"""Bispectral (reradiation, Donaldson) matrices: fluorescent surfaces on a wavelength grid.

A fluorescent surface absorbs light at one wavelength and re-emits it at a longer one. Its
reflectance becomes a matrix D(λi → λo), stored as ``D[out, in]`` on the scene's grid, in
the **energy form used for shading**: for an incident spectral irradiance E (any spectral
quantity per nm) sampled on the grid, the reflected plus reradiated spectrum is

    S(λo) = Σ_i D[o, i] · E(λi),   i.e.  S = D @ E,

in the unit of E, relative to a perfect white diffuser (S = E). Sums run over the grid's
bands and are **not** multiplied by Δλ: each entry already holds the width of its
excitation band. The diagonal is the plain reflectance (what a non-bispectral measurement
gives); the entries below it (λo > λi) are the fluorescence. Entries above it (λo < λi,
anti-Stokes) break the Stokes rule and are never made; measured ones are dropped unless
kept on purpose (``keep_noise``).

Photons and energy: a photon at λ carries hc/λ, so the photons reradiated at λo per photon
incident at λi are D[o, i]·λo/λi. Per excitation band, :func:`photon_yield` is
Σ_o D[o, i]·λo/λi (reflected + reradiated photons per incident photon, at most 1) and
:func:`energy_yield` is Σ_o D[o, i] (energy out per energy in, below the photon yield
wherever there is fluorescence: each reradiated photon has less energy than the one
absorbed, the Stokes loss).

Two sources:

- a measured matrix (:func:`measured_reradiation`): a long-format CSV
  ``excitation_nm,emission_nm,value`` on one uniform band width (the shipped
  ``postit_pink`` and ``postit_yellow``: 3M Post-It notes, BFC-450 measurements, in the
  data folder's ``fluorescence/``), resampled band-consistently to the grid
  (:func:`resample_bands`);
- spectra (:func:`reradiation_from_spectra`): an absorbed fraction a(λ), an emission
  spectrum e(λ) and a quantum yield Φ, built in photon units and converted to energy.

Checked once, when made (:func:`check_budget`): per excitation band, reflected +
reradiated photons ≤ incident photons, and energy out < energy in wherever there is
fluorescence; a violation is an error naming the file and the band.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError, suggest
from ..shipped_data import data_dir
from .csvfile import read_rows
from .spectrum import Extrapolation, Quantity, Spectrum, WavelengthGrid

FLUORESCENCE_FOLDER = "fluorescence"
"""The data folder's subfolder of shipped matrices, each ``NAME.csv`` named ``NAME``."""

CSV_COLUMNS = ("excitation_nm", "emission_nm", "value")
"""The header of a matrix CSV: one row per (excitation, emission) pair."""

MEASURED_TOLERANCE = 0.01
"""How far a measured matrix's photon or energy yield may exceed 1 per excitation band
(absolute): the shipped BFC-450 matrices carry noise of up to ±0.0135 on single entries
(their yields peak at 0.958). Matrices built from spectra meet the budget to rounding
(:data:`BUILT_TOLERANCE`)."""

BUILT_TOLERANCE = 1e-9
"""The budget's tolerance for matrices built from spectra (rounding only)."""


@dataclass(frozen=True, eq=False)
class MeasuredMatrix:
    """A matrix as its CSV holds it: ``values`` (No, Ni), ``values[k, j]`` the entry
    D(excitation_nm[j] → emission_nm[k]), dimensionless, per excitation band of width
    ``step_nm`` (nm; the excitation and emission wavelengths share it); ``comment`` the
    file's first ``#`` line (its ``Source:``)."""

    path: Path
    comment: str
    excitation_nm: NDArray[np.float64]
    emission_nm: NDArray[np.float64]
    values: NDArray[np.float64]
    step_nm: float


@dataclass(frozen=True, eq=False)
class Reradiation:
    """
    A fluorescent surface's matrix on a scene's grid, in the energy form used for shading.

    Parameters
    ----------
    name : str
        Where it came from (a shipped name, a CSV path, or the spectra it was built of).
    grid : WavelengthGrid
        The scene's grid (Nλ bands).
    matrix : numpy.ndarray
        D[out, in], (Nλ, Nλ), dimensionless (see the module notes): S = D @ E, no Δλ.
    dropped : str, optional
        What was left out of the source, said in a note (e.g. the measured anti-Stokes and
        negative entries); empty when nothing was.

    Examples
    --------
    >>> import spectral as sp
    >>> from spectral.spectra.bispectral import measured_reradiation
    >>> pink = measured_reradiation("postit_pink", sp.WavelengthGrid(380, 780, 10))
    >>> pink.matrix.shape, round(float(pink.diagonal[23]), 4)  # the reflectance at 610 nm
    ((41, 41), 0.788)
    >>> print(pink.dropped)  # doctest: +NORMALIZE_WHITESPACE
    postit_pink: dropped 820 anti-Stokes entries (emission below excitation,
    |value| <= 0.0132) and 259 negative entries (>= -0.0037) of the measurement's noise;
    keep_noise = true keeps them
    """

    name: str
    grid: WavelengthGrid
    matrix: NDArray[np.float64]
    dropped: str = ""

    def __post_init__(self) -> None:
        matrix = np.array(self.matrix, dtype=np.float64)
        n = self.grid.count
        if matrix.shape != (n, n) or not np.all(np.isfinite(matrix)):
            raise SpectralError(
                f"{self.name}: a reradiation matrix on {self.grid} must be ({n}, {n}) and "
                f"finite; found shape {matrix.shape}"
            )
        matrix.flags.writeable = False
        object.__setattr__(self, "matrix", matrix)

    @property
    def diagonal(self) -> NDArray[np.float64]:
        """The plain reflectance D[i, i], (Nλ,), unitless: what the surface returns at the
        wavelength it is lit with."""
        return np.diagonal(self.matrix).copy()

    def reflectance(self) -> Spectrum:
        """The diagonal as a reflectance spectrum (the RGB model's diffuse colour)."""
        return Spectrum(self.grid, self.diagonal, Quantity.REFLECTANCE, f"{self.name} diagonal")

    def apply(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """S = D @ E over the last axis: ``values`` (..., Nλ) of incident light → (..., Nλ)
        reflected + reradiated, in the unit of ``values``."""
        return reradiated(values, self.matrix)

    def photon_yield(self) -> NDArray[np.float64]:
        """Reflected + reradiated photons per incident photon, per excitation band (Nλ,)."""
        return photon_yield(self.matrix, self.grid.wavelengths, self.grid.wavelengths)

    def energy_yield(self) -> NDArray[np.float64]:
        """Energy out per energy in, per excitation band (Nλ,)."""
        return energy_yield(self.matrix)


# --- the product -----------------------------------------------------------------------------


def reradiated(values: NDArray[np.float64], matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """
    The light a fluorescent surface returns: S = D @ E over the last axis, S(λo) =
    Σ_i D[o, i]·E(λi), for ``values`` E (..., C) of incident light (any spectral quantity)
    and ``matrix`` D[out, in] (C, C), energy form; in the unit of E.

    The one matrix–vector product of fluorescence: the tables' Phong products, the path
    integrator's light at a fluorescent bounce. Its compiled twin is
    :func:`spectral.spectra.bispectral_kernel.reradiated`.

    Examples
    --------
    Light at 400 nm reradiated at 500 nm (0.8 of its energy), the rest absorbed:

    >>> import numpy as np
    >>> from spectral.spectra.bispectral import reradiated
    >>> d = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.8, 0.0, 0.0]])  # 400, 450, 500
    >>> reradiated(np.array([1.0, 0.0, 0.0]), d).tolist()
    [0.0, 0.0, 0.8]
    """
    return np.asarray(values, dtype=np.float64) @ np.asarray(matrix, dtype=np.float64).T


def nonzero_spans(matrices: NDArray[np.float64]) -> NDArray[np.int64]:
    """Each row's span of non-zero entries, (F, C, 2): [first, last + 1) of the columns
    i where ``matrices`` (F, C, C) has D[o, i] ≠ 0 ([0, 0) for a row of zeros); the
    compiled product sums over it alone (a Stokes matrix is lower-triangular: about half
    its entries are zeros)."""
    matrices = np.asarray(matrices)
    nonzero = matrices != 0
    any_ = nonzero.any(axis=-1)
    c = matrices.shape[-1]
    first = np.where(any_, np.argmax(nonzero, axis=-1), 0)
    last = np.where(any_, c - np.argmax(nonzero[..., ::-1], axis=-1), 0)
    return np.ascontiguousarray(np.stack([first, last], axis=-1), dtype=np.int64)


# --- yields and the load check --------------------------------------------------------------


def photon_yield(
    matrix: NDArray[np.float64], excitation_nm: NDArray[np.float64], emission_nm: NDArray
) -> NDArray[np.float64]:
    """Σ_o D[o, i]·λo/λi per excitation band i, (Ni,): photons out per photon in, of an
    energy-form ``matrix`` (No, Ni) on those wavelengths (nm)."""
    ratio = np.asarray(emission_nm, dtype=np.float64)[:, None] / np.asarray(excitation_nm)[None]
    return (np.asarray(matrix) * ratio).sum(axis=0)


def energy_yield(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """Σ_o D[o, i] per excitation band i, (Ni,): energy out per energy in."""
    return np.asarray(matrix, dtype=np.float64).sum(axis=0)


def check_budget(
    matrix: NDArray[np.float64],
    excitation_nm: NDArray[np.float64],
    emission_nm: NDArray[np.float64],
    where: str,
    tolerance: float,
) -> None:
    """Refuse a matrix (No, Ni) that makes light: per excitation band, reflected +
    reradiated photons must not exceed the incident ones (:func:`photon_yield` ≤ 1 +
    ``tolerance``), and where the band fluoresces (an entry off the diagonal is positive)
    the energy out must stay below the energy in (:func:`energy_yield` < 1, to the same
    tolerance). The error names ``where`` and the band (nm)."""
    ex = np.asarray(excitation_nm, dtype=np.float64)
    em = np.asarray(emission_nm, dtype=np.float64)
    photons = photon_yield(matrix, ex, em)
    over = photons > 1.0 + tolerance
    if over.any():
        i = int(np.argmax(over))
        raise SpectralError(
            f"{where}: excitation band {ex[i]:g} nm returns {photons[i]:.4g} photons per "
            f"incident photon (reflected + reradiated); a surface cannot return more than it "
            f"receives (at most 1, to {tolerance:g})"
        )
    off = np.asarray(matrix) * (em[:, None] != ex[None, :])
    fluorescent = (off > 0).any(axis=0)
    energy = energy_yield(matrix)
    hot = fluorescent & ~(energy < 1.0 + tolerance)
    if hot.any():
        i = int(np.argmax(hot))
        raise SpectralError(
            f"{where}: excitation band {ex[i]:g} nm fluoresces but returns {energy[i]:.4g} "
            "of its energy; energy out must stay below energy in where light is reradiated "
            "(the Stokes loss)"
        )


# --- measured matrices ----------------------------------------------------------------------


def shipped_matrices() -> dict[str, Path]:
    """The shipped matrices by name (``postit_pink``, ``postit_yellow``)."""
    folder = data_dir() / FLUORESCENCE_FOLDER
    return {p.stem: p for p in sorted(folder.glob("*.csv"))} if folder.is_dir() else {}


def matrix_file(source: str, base_dir: Path | None = None) -> Path:
    """The CSV of ``source``: a shipped name, else a path (relative to ``base_dir``); an
    error naming the shipped ones when neither exists."""
    shipped = shipped_matrices()
    if source in shipped:
        return shipped[source]
    path = Path(source)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    if path.is_file():
        return path
    names = list(shipped)
    raise SpectralError(
        f"unknown fluorescence matrix {source!r}{suggest(source, names)}: neither a shipped "
        f"name ({', '.join(names)}) nor a CSV file (excitation_nm,emission_nm,value)"
    )


def is_matrix_source(source: str) -> bool:
    """Whether ``source`` names a matrix: a shipped one, or a file whose first line that is
    not a ``#`` comment is the header ``excitation_nm,emission_nm,value`` (any case; comma,
    semicolon or tab separated)."""
    if source in shipped_matrices():
        return True
    path = Path(source)
    if not path.is_file():
        return False
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for _, line in zip(range(1000), f, strict=False):  # a comment block, then the header
                text = line.strip()
                if text and not text.startswith("#"):
                    cells = text.replace(";", ",").replace("\t", ",").split(",")
                    return [c.strip().lower() for c in cells] == list(CSV_COLUMNS)
    except OSError:
        return False
    return False


def read_matrix_csv(path: str | Path) -> MeasuredMatrix:
    """
    Read a matrix CSV: ``#`` comments, the header ``excitation_nm,emission_nm,value``, then
    one row per (excitation, emission) pair, every pair of the two wavelength sets exactly
    once (in any order).

    The excitation and the emission wavelengths (nm) are each evenly spaced with one step,
    the band width of every entry. Values are dimensionless (see the module notes).

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.

    Returns
    -------
    MeasuredMatrix
        The entries as (emission, excitation), in the file's units.

    Raises
    ------
    SpectralError
        Naming the file and line: wrong columns, a non-finite value, a wavelength not
        above 0, a pair given twice; naming the file and the pair: a pair missing; uneven
        or unequal spacings.

    Examples
    --------
    >>> from spectral.spectra.bispectral import matrix_file, read_matrix_csv
    >>> m = read_matrix_csv(matrix_file("postit_yellow"))
    >>> m.values.shape, m.step_nm, m.excitation_nm[[0, -1]].tolist()
    ((41, 49), 10.0, [300.0, 780.0])
    """
    rows = read_rows(path, CSV_COLUMNS, "fluorescence CSV")
    path, table = rows.path, rows.table
    if table.shape[0] == 0:
        raise SpectralError(f"{path}: no rows; expected one per (excitation, emission) pair")
    ex, em = table[:, 0], table[:, 1]
    bad = ~((ex > 0) & (em > 0))
    if bad.any():
        i = int(np.argmax(bad))
        raise SpectralError(f"{path}:{rows.line_of(i)}: wavelengths must be above 0 nm")
    excitation, j = np.unique(ex, return_inverse=True)
    emission, k = np.unique(em, return_inverse=True)
    seen = np.full((emission.size, excitation.size), -1, dtype=np.intp)
    for row in range(table.shape[0]):
        first = seen[k[row], j[row]]
        if first >= 0:
            raise SpectralError(
                f"{path}:{rows.line_of(row)}: the pair excitation {ex[row]:g} nm, emission "
                f"{em[row]:g} nm is given twice (first on line {rows.line_of(first)})"
            )
        seen[k[row], j[row]] = row
    missing = np.argwhere(seen < 0)
    if missing.size:
        kk, jj = missing[0]
        raise SpectralError(
            f"{path}: the pair excitation {excitation[jj]:g} nm, emission {emission[kk]:g} nm "
            f"is missing ({len(missing)} of {seen.size} pairs are); every excitation needs a "
            "row for every emission wavelength (0 where there is no response)"
        )
    step = _even_step(path, "excitation", excitation)
    if emission.size > 1 and not np.isclose(_even_step(path, "emission", emission), step):
        raise SpectralError(
            f"{path}: the emission step differs from the excitation step ({step:g} nm); "
            "every entry is one band of the same width"
        )
    values = np.empty(seen.shape)
    values[k, j] = table[:, 2]
    return MeasuredMatrix(path, rows.comment, excitation, emission, values, step)


def _even_step(path: Path, what: str, wavelengths: NDArray[np.float64]) -> float:
    """The spacing of evenly spaced ``wavelengths`` (nm), else an error naming the file."""
    if wavelengths.size < 2:
        raise SpectralError(
            f"{path}: one {what} wavelength ({wavelengths[0]:g} nm); expected at least two, "
            "evenly spaced (they give the band width)"
        )
    steps = np.diff(wavelengths)
    if not np.allclose(steps, steps[0], rtol=1e-6, atol=0):
        i = int(np.argmax(~np.isclose(steps, steps[0], rtol=1e-6, atol=0)))
        raise SpectralError(
            f"{path}: {what} wavelengths must be evenly spaced (one band width); "
            f"{wavelengths[i + 1]:g} nm follows {wavelengths[i]:g} nm after steps of {steps[0]:g}"
        )
    return float(steps[0])


def clean_entries(
    measured: MeasuredMatrix, keep_negative: bool = False, keep_anti_stokes: bool = False
) -> tuple[NDArray[np.float64], str]:
    """The entries (No, Ni) with the measurement's noise dropped (set to 0), and a note
    counting what was dropped (empty when nothing was): anti-Stokes entries (emission below
    excitation: physically 0) unless ``keep_anti_stokes``, and negative ones unless
    ``keep_negative`` — the choice of Fichet's reference code (fluo-exr: negatives clamped
    to 0, only excitation ≤ emission kept)."""
    values = measured.values.copy()
    anti = measured.emission_nm[:, None] < measured.excitation_nm[None, :]
    parts = []
    if not keep_anti_stokes:
        noisy = anti & (values != 0)
        if noisy.any():
            parts.append(
                f"{int(noisy.sum())} anti-Stokes entries (emission below excitation, "
                f"|value| <= {np.abs(values[noisy]).max():.3g})"
            )
        values[anti] = 0.0
    if not keep_negative:
        negative = values < 0
        if negative.any():
            parts.append(f"{int(negative.sum())} negative entries (>= {values.min():.2g})")
        values[negative] = 0.0
    note = ""
    if parts:
        note = (
            f"dropped {' and '.join(parts)} of the measurement's noise; keep_noise = true "
            "keeps them"
        )
    return values, note


def band_overlaps(
    fine_nm: NDArray[np.float64], fine_step: float, coarse_nm: NDArray[np.float64], step: float
) -> NDArray[np.float64]:
    """(len(fine), len(coarse)) the length (nm) of each fine band [λ ± fine_step/2] that
    lies in each coarse band [λ ± step/2]."""
    lo = np.maximum(fine_nm[:, None] - fine_step / 2, coarse_nm[None, :] - step / 2)
    hi = np.minimum(fine_nm[:, None] + fine_step / 2, coarse_nm[None, :] + step / 2)
    return np.clip(hi - lo, 0.0, None)


def resample_bands(
    measured: MeasuredMatrix,
    values: NDArray[np.float64],
    grid: WavelengthGrid,
    extrapolate: Extrapolation = "error",
    where: str = "",
) -> NDArray[np.float64]:
    """
    A measured matrix's ``values`` (No, Ni) on ``grid``, band-consistently: D[out, in],
    (Nλ, Nλ), so that the response to a smooth light is the same on any grid.

    Each measured entry is the response of an emission band of width Δ (``step_nm``) to an
    excitation band of width Δ. On a grid of step h:

    - **the diagonal** (excitation = emission: the plain reflectance, a property of one
      wavelength) is interpolated linearly at the grid's wavelengths, like any reflectance;
      where the grid leaves its range, ``extrapolate`` decides (an error, ``"hold"``,
      ``"zero"``);
    - **the fluorescence** (the other entries) is shared: grid band m takes of measured
      excitation band j the share a_mj = |[λm ± h/2] ∩ [λj ± Δ/2]| / Δ of its entry, and
      emits into grid band p the measured emission band k's density with the weight
      b_pk = |[λp ± h/2] ∩ [λk ± Δ/2]| / h, so that G = B · F · Aᵀ. On a 5 nm grid each
      10 nm entry is spread over the (two or three) grid bands it covers, each taking half
      its value or less (a 2 nm grid: five bands, a fifth each); on a 20 nm grid two
      excitation bands add. Under a light smooth over a band, Σ_m G[p, m]·E(λm) is the
      measured output of the emission band holding λp, and each excitation band's energy
      yield is the mean of the measured ones it covers. Outside the measured wavelengths
      there is no fluorescence. Light that stays within one grid band (p = m) is added to
      the diagonal, as the measured diagonal holds a band's own fluorescence.

    Parameters
    ----------
    measured : MeasuredMatrix
        The file's wavelengths and band width.
    values : numpy.ndarray
        Its entries (No, Ni), cleaned or not (:func:`clean_entries`).
    grid : WavelengthGrid
        The scene's grid.
    extrapolate : {"error", "hold", "zero"}, optional
        The diagonal's rule where the grid leaves it; default ``"error"``.
    where : str, optional
        Names the matrix in errors.

    Returns
    -------
    numpy.ndarray
        D[out, in], (Nλ, Nλ), energy form.

    Examples
    --------
    >>> import numpy as np
    >>> import spectral as sp
    >>> from spectral.spectra.bispectral import (
    ...     clean_entries, matrix_file, read_matrix_csv, resample_bands)
    >>> m = read_matrix_csv(matrix_file("postit_pink"))
    >>> values, _ = clean_entries(m)
    >>> coarse = resample_bands(m, values, sp.WavelengthGrid(380, 780, 10))
    >>> fine = resample_bands(m, values, sp.WavelengthGrid(380, 780, 5))
    >>> # under a flat light, the output at 610 nm; the energy yield of the 560 nm band
    >>> [round(float(d.sum(axis=1)[i]), 3) for d, i in ((coarse, 23), (fine, 46))]
    [1.323, 1.323]
    >>> [round(float(d.sum(axis=0)[i]), 3) for d, i in ((coarse, 18), (fine, 36))]
    [0.625, 0.624]
    """
    ex, em, step = measured.excitation_nm, measured.emission_nm, measured.step_nm
    wl, h = grid.wavelengths, grid.step
    diagonal = np.isclose(em[:, None], ex[None, :], rtol=0, atol=1e-9 * step)
    fluorescence = np.where(diagonal, 0.0, values)
    share = band_overlaps(wl, h, ex, step) / step  # A (Nλ, Ni)
    density = band_overlaps(wl, h, em, step) / h  # B (Nλ, No)
    out = density @ fluorescence @ share.T
    rows, cols = np.nonzero(diagonal)
    name = where or str(measured.path)
    if rows.size < 2:
        raise SpectralError(
            f"{name}: {rows.size} entries with excitation = emission; the diagonal (the "
            "plain reflectance) needs at least two"
        )
    reflectance = Spectrum.from_samples(
        em[rows], values[rows, cols], grid, Quantity.REFLECTANCE,
        f"{name} diagonal (reflectance)", extrapolate,
    )  # fmt: skip
    within = np.diagonal(out).copy()  # the light that stays within its own grid band
    np.fill_diagonal(out, reflectance.values + within)
    return out


def measured_reradiation(
    source: str,
    grid: WavelengthGrid,
    keep_noise: bool = False,
    extrapolate: Extrapolation = "error",
    base_dir: Path | None = None,
    keep_negative: bool | None = None,
    keep_anti_stokes: bool | None = None,
) -> Reradiation:
    """
    A measured matrix on ``grid``: read (:func:`read_matrix_csv`), cleaned
    (:func:`clean_entries`; ``keep_noise`` keeps both the negative and the anti-Stokes
    entries, ``keep_negative`` and ``keep_anti_stokes`` choose each), checked as measured
    (:func:`check_budget`, tolerance :data:`MEASURED_TOLERANCE`), resampled
    (:func:`resample_bands`) and checked again on the grid.

    Parameters
    ----------
    source : str
        A shipped name (``postit_pink``, ``postit_yellow``) or a CSV path.
    grid : WavelengthGrid
        The scene's grid.
    keep_noise : bool, optional
        Keep the measurement's negative and anti-Stokes entries; default False.
    extrapolate : {"error", "hold", "zero"}, optional
        The diagonal's rule where the grid leaves it; default ``"error"``.
    base_dir : pathlib.Path, optional
        The folder a relative path is read from.
    keep_negative, keep_anti_stokes : bool, optional
        Each kind of noise on its own (default: ``keep_noise``).

    Returns
    -------
    Reradiation
        Named ``source``; ``dropped`` says what the cleaning left out.

    Raises
    ------
    SpectralError
        A bad file (see :func:`read_matrix_csv`), a budget that makes light, or a grid
        that leaves the diagonal's range under ``extrapolate = "error"``.
    """
    path = matrix_file(source, base_dir)
    measured = read_matrix_csv(path)
    keep_negative = keep_noise if keep_negative is None else keep_negative
    keep_anti_stokes = keep_noise if keep_anti_stokes is None else keep_anti_stokes
    values, note = clean_entries(measured, keep_negative, keep_anti_stokes)
    check_budget(values, measured.excitation_nm, measured.emission_nm, str(path),
                 MEASURED_TOLERANCE)  # fmt: skip
    wl = grid.wavelengths
    if wl[-1] < measured.excitation_nm[0] - measured.step_nm / 2 or (
        wl[0] > measured.excitation_nm[-1] + measured.step_nm / 2
    ):
        raise SpectralError(
            f"{path}: the grid {grid} holds none of the matrix's excitation bands "
            f"({measured.excitation_nm[0]:g}–{measured.excitation_nm[-1]:g} nm)"
        )
    matrix = resample_bands(measured, values, grid, extrapolate, str(path))
    check_budget(matrix, wl, wl, f"{path} on the grid {grid}", MEASURED_TOLERANCE)
    return Reradiation(source, grid, matrix, f"{source}: {note}" if note else "")


# --- matrices from spectra ------------------------------------------------------------------


def reradiation_from_spectra(
    excitation: Spectrum,
    emission: Spectrum,
    quantum_yield: float,
    reflectance: Spectrum,
    name: str = "fluorophore",
) -> Reradiation:
    """
    A fluorophore's matrix from spectra, built in photon units and converted to energy.

    Per photon incident at λi, a(λi) are absorbed and Φ·a(λi) re-emitted, spread over the
    longer wavelengths as the emission spectrum: the photons out at λo per photon in at λi
    are P[o, i] = Φ·a(λi)·e(λo) / Σ_{λo' > λi} e(λo') for λo > λi (0 otherwise: the
    Stokes rule), so Σ_o P[o, i] = Φ·a(λi) wherever e has some light beyond λi (an
    excitation band above all of e re-emits nothing). Energy form: D[o, i] = P[o, i]·λi/λo
    (a photon at λ carries hc/λ), plus the reflectance on the diagonal.

    Parameters
    ----------
    excitation : Spectrum
        a(λ), the absorbed fraction of the incident photons, in [0, 1], on the grid.
    emission : Spectrum
        e(λ), the emission's shape (photons per nm, any scale), not negative and not zero
        everywhere on the grid.
    quantum_yield : float
        Φ, photons re-emitted per photon absorbed, in [0, 1].
    reflectance : Spectrum
        The diagonal: the plain reflectance, in [0, 1].
    name : str, optional
        For messages.

    Returns
    -------
    Reradiation
        On the spectra's grid; checked: R(λ) + Φ·a(λ) ≤ 1 per band (to rounding).

    Raises
    ------
    SpectralError
        A yield outside [0, 1], an excitation outside [0, 1], a negative or all-zero
        emission, or a budget above 1; each names ``name`` (and the band).

    Examples
    --------
    A fluorophore that absorbs every photon at 400 nm and re-emits them all at 500 nm:

    >>> import numpy as np
    >>> import spectral as sp
    >>> from spectral.spectra.bispectral import reradiation_from_spectra
    >>> grid = sp.WavelengthGrid(400, 500, 50)
    >>> a = sp.Spectrum(grid, [1.0, 0.0, 0.0], "reflectance")
    >>> e = sp.Spectrum(grid, [0.0, 0.0, 1.0])
    >>> r = reradiation_from_spectra(a, e, 1.0, sp.Spectrum(grid, np.zeros(3), "reflectance"))
    >>> r.matrix.round(3).tolist()  # energy: 400/500 of it arrives at 500 nm
    [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.8, 0.0, 0.0]]
    >>> r.photon_yield().tolist(), r.energy_yield().round(3).tolist()
    ([1.0, 0.0, 0.0], [0.8, 0.0, 0.0])
    """
    grid = excitation.grid
    for spectrum in (emission, reflectance):
        if spectrum.grid != grid:
            raise SpectralError(f"{name}: the spectra must share one grid")
    if not 0.0 <= quantum_yield <= 1.0:
        raise SpectralError(
            f"{name}: quantum_yield {quantum_yield:g} is outside [0, 1] (photons re-emitted "
            "per photon absorbed cannot exceed 1)"
        )
    wl = grid.wavelengths
    for label, spectrum in (("excitation", excitation), ("diffuse reflectance", reflectance)):
        bad = (spectrum.values < 0) | (spectrum.values > 1)
        if bad.any():
            i = int(np.argmax(bad))
            raise SpectralError(
                f"{name}: {label} {spectrum.values[i]:.4g} at {wl[i]:g} nm is outside [0, 1] "
                "(a fraction of the incident photons)"
            )
    e = emission.values
    if np.any(e < 0):
        i = int(np.argmax(e < 0))
        raise SpectralError(f"{name}: emission is negative at {wl[i]:g} nm")
    if not np.any(e > 0):
        raise SpectralError(f"{name}: emission is zero everywhere on the grid {grid}")
    longer = np.tril(np.ones((grid.count, grid.count)), k=-1)  # [o, i]: λo > λi
    beyond = longer.T @ e  # Σ_{o > i} e(λo) per excitation band i
    with np.errstate(divide="ignore", invalid="ignore"):
        shape = np.where(beyond > 0, 1.0 / beyond, 0.0)
    photons = quantum_yield * longer * e[:, None] * (excitation.values * shape)[None, :]
    matrix = photons * (wl[None, :] / wl[:, None]) + np.diag(reflectance.values)
    check_budget(matrix, wl, wl, name, BUILT_TOLERANCE)
    return Reradiation(name, grid, matrix)

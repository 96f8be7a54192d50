"""Camera spectral sensitivities: measured r, g, b curves, by name or from a CSV file.

Where they come from (:func:`camera_names`):

- the cameras shipped in the data folder's ``cameras/`` (``Canon_EOS_R5``, ``Nikon_D850``,
  …; measured by Weta Digital, each file's ``# Source:`` line says how), found by file
  stem ignoring case, with spaces for underscores (``"Canon EOS R5"``);
- colour-science's ``colour.MSDS_CAMERA_SENSITIVITIES`` entries that it ships offline
  (``'Nikon 5100 (NPL)'``, ``'Sigma SDMerill (NPL)'``);
- a CSV file ``wavelength_nm,r,g,b`` (``#`` comment lines first; the first one is kept as
  the provenance), read by :func:`spectral.spectra.csvfile.read_columns`.

**The basis of the curves** (:data:`CURVE_BASIS`): the published curves are relative and
say neither whether they are per unit energy or per photon. Here they are taken as the
shapes of the *photon-basis* quantum efficiency: a channel's photo-electrons are
Σ_λ photons(λ) · QE · s_c(λ) (:func:`spectral.sensor.optics.electron_matrix`). This is
the one place that choice is made: flip :data:`CURVE_BASIS` to ``"energy"`` and both the
electrons (:func:`photon_quantum_efficiency`, read by the optics) and the characterisation's
fits (:mod:`spectral.sensor.characterisation`, whose ``basis`` defaults to it) read the
curves as per-energy responsivities.

**Normalisation**: the values are divided by their largest sample over the data's own
range (all three channels together, so their ratios stay as measured; colour-science's NPL
data already has each channel peak at 1), so 1 is the curves' peak and
``Sensor.quantum_efficiency`` is the electrons per photon there. Then each channel is
resampled onto the scene's grid by :meth:`spectral.spectra.spectrum.Spectrum.from_samples`
(linear interpolation; the grid must lie inside the data unless the extrapolation policy
says ``hold`` or ``zero``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError, suggest
from ..shipped_data import data_dir
from ..spectra.csvfile import read_columns
from ..spectra.spectrum import Extrapolation, Quantity, Spectrum, WavelengthGrid
from ..units import photon_energy_j

CURVE_BASIS = "photon"
"""The curves are read as photon-basis quantum-efficiency shapes (see the module text);
``"energy"``: as responsivities per unit energy. Read at each use, never copied."""
CHANNELS = ("r", "g", "b")
COLOUR_SCIENCE_OFFLINE = ("Nikon 5100 (NPL)", "Sigma SDMerill (NPL)")
"""colour-science's camera datasets that it ships (the others download at run time)."""


@dataclass(frozen=True, eq=False)
class Sensitivities:
    """A camera's r, g, b relative spectral responsivities on a wavelength grid.

    ``values`` (Nλ, 3), unitless: photon-basis responsivity relative to the curves' peak
    over their data (1 = the peak; :data:`CURVE_BASIS`). ``source`` is the provenance line
    (a file's ``# Source:`` header, or the colour-science dataset)."""

    name: str
    source: str
    grid: WavelengthGrid
    values: NDArray[np.float64]

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.float64)
        if values.shape != (self.grid.count, 3):
            raise SpectralError(
                f"sensitivities {self.name!r}: expected ({self.grid.count}, 3) values for "
                f"the grid {self.grid}, found {values.shape}"
            )
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise SpectralError(
                f"sensitivities {self.name!r}: values must be finite and not negative"
            )
        values.flags.writeable = False
        object.__setattr__(self, "values", values)

    def channel(self, index: int) -> Spectrum:
        """Channel ``index`` (0 r, 1 g, 2 b) as a relative spectrum."""
        return Spectrum(
            self.grid, self.values[:, index], Quantity.RELATIVE, f"{self.name} {CHANNELS[index]}"
        )


def photon_quantum_efficiency(curves: Sensitivities) -> NDArray[np.float64]:
    """(Nλ, 3) ``curves`` as photon-basis quantum-efficiency shapes, unitless, peak 1 (×
    ``Sensor.quantum_efficiency``: electrons per photon): the values as they are on the
    photon basis (:data:`CURVE_BASIS`); on the energy basis per unit energy × the photon
    energy h c / λ (:func:`spectral.units.photon_energy_j`, the optics' own) is per
    photon, renormalised to its peak on the grid."""
    if CURVE_BASIS == "photon":
        return curves.values
    if CURVE_BASIS != "energy":
        raise SpectralError(f"curve basis {CURVE_BASIS!r}: expected photon or energy")
    per_photon = curves.values * photon_energy_j(curves.grid.wavelengths)[:, None]
    return per_photon / per_photon.max()


def _key(name: str) -> str:
    """A camera name as looked up: case and spaces-for-underscores do not matter."""
    return "_".join(name.strip().lower().replace("_", " ").split())


def cameras_dir() -> Path:
    """The folder of the shipped camera CSVs (``cameras/`` in the package's data folder)."""
    return data_dir() / "cameras"


@cache
def _shipped() -> dict[str, Path]:
    return {_key(p.stem): p for p in sorted(cameras_dir().glob("*.csv"))}


def camera_names() -> list[str]:
    """Every camera name :func:`load_sensitivities` accepts: the shipped cameras' file
    stems, then colour-science's offline datasets."""
    return [p.stem for p in _shipped().values()] + list(COLOUR_SCIENCE_OFFLINE)


def camera_sources() -> dict[str, str]:
    """Every camera name of :func:`camera_names` with its provenance: a shipped file's first
    ``#`` comment line (its ``Source:`` line), or the colour-science dataset (read without
    loading the curves)."""
    found = {}
    for path in _shipped().values():
        with path.open(encoding="utf-8") as f:
            first = next((line for line in f if line.strip()), "")
        found[path.stem] = first.lstrip("#").strip() if first.startswith("#") else str(path)
    for name in COLOUR_SCIENCE_OFFLINE:
        found[name] = "colour-science: colour.MSDS_CAMERA_SENSITIVITIES, shipped offline"
    return found


def load_sensitivities(
    spec: str | Path,
    grid: WavelengthGrid,
    where: str = "sensitivities",
    base_dir: Path | None = None,
    extrapolate: Extrapolation = "error",
) -> Sensitivities:
    """The sensitivities ``spec`` names (a camera name or a CSV path; see the module text),
    peak-normalised and resampled onto ``grid``. Relative paths are looked up in
    ``base_dir`` (a scene's folder) first. Errors start with ``where`` (e.g. the scene
    file's table and key) and name the file, line and column."""
    if isinstance(spec, str) and not spec.strip():
        raise SpectralError(f"{where}: expected a camera name or a CSV file, found {spec!r}")
    text = str(spec).strip()
    if isinstance(spec, Path) or text.lower().endswith(".csv") or "/" in text or "\\" in text:
        path = Path(text).expanduser()
        if not path.is_absolute() and base_dir is not None and (base_dir / path).exists():
            path = base_dir / path
        if not path.exists():  # a folder or a device: the reader says what it is
            raise SpectralError(f"{where}: sensitivity file {text!r} does not exist")
        return _from_csv(path, path.name, grid, where, extrapolate)
    shipped = _shipped().get(_key(text))
    if shipped is not None:
        return _from_csv(shipped, shipped.stem, grid, where, extrapolate)
    for name in COLOUR_SCIENCE_OFFLINE:
        if _key(name) == _key(text):
            return _from_colour(name, grid, where, extrapolate)
    names = camera_names()
    shown = [n.replace("_", " ") for n in names] if " " in text else names
    raise SpectralError(
        f"{where}: unknown camera {text!r}{suggest(text, shown)}; expected one of "
        f"{', '.join(names)} (case and spaces for underscores do not matter) or a CSV file "
        "'wavelength_nm,r,g,b'"
    )


def _from_csv(
    path: Path, name: str, grid: WavelengthGrid, where: str, extrapolate: Extrapolation
) -> Sensitivities:
    try:
        table = read_columns(path, CHANNELS, "sensitivity CSV")
    except SpectralError as exc:
        raise SpectralError(f"{where}: {exc}") from None
    source = table.comment or f"file {path}"
    return _resampled(name, source, table.wavelengths_nm, table.values, grid, f"{where}: {path}",
                      extrapolate)  # fmt: skip


def _from_colour(
    name: str, grid: WavelengthGrid, where: str, extrapolate: Extrapolation
) -> Sensitivities:
    from ..colour_science import colour, quiet

    with quiet():
        msds = colour.MSDS_CAMERA_SENSITIVITIES[name]
    source = (
        f"colour-science {colour.__version__}: colour.MSDS_CAMERA_SENSITIVITIES[{name!r}] "
        f"({msds.shape.start:g}–{msds.shape.end:g} nm, step {msds.shape.interval:g} nm)"
    )
    return _resampled(name, source, msds.wavelengths, msds.values, grid, f"{where}: {name!r}",
                      extrapolate)  # fmt: skip


def _resampled(
    name: str,
    source: str,
    wavelengths_nm: NDArray[np.float64],
    values: NDArray[np.float64],
    grid: WavelengthGrid,
    where: str,
    extrapolate: Extrapolation,
) -> Sensitivities:
    """Peak-normalised curves (Nλ, 3) on ``grid``; each channel resampled as a spectrum."""
    peak = float(np.max(values))
    if not peak > 0:
        raise SpectralError(f"{where}: every sensitivity value is zero; expected a response")
    columns = []
    for c, label in enumerate(CHANNELS):
        try:
            spectrum = Spectrum.from_samples(
                wavelengths_nm, values[:, c] / peak, grid, Quantity.RELATIVE, name, extrapolate
            )
        except SpectralError as exc:  # the data's range against the grid's
            message = str(exc).replace(f"spectrum {name!r}: ", "")
            raise SpectralError(f"{where}: {message}") from None
        if not spectrum.values.any():
            raise SpectralError(
                f"{where}: channel {label!r} has no response on the grid {grid}; "
                "expected every channel to respond somewhere on it"
            )
        columns.append(spectrum.values)
    return Sensitivities(name, source, grid, np.stack(columns, axis=-1))

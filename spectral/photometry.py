"""Radiometric, photon and photometric bookkeeping for a light of given spectrum and power.

Everything is integrated over the spectrum's own grid (rectangle rule); the range is part of
every result, because luminous efficacy in particular depends on it (D65: ~251 lm/W over
400–700 nm, ~191 lm/W over 300–780 nm).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np

from .errors import SpectralError
from .observer import photopic_efficiency
from .spectrum import Quantity, Spectrum
from .units import ELEMENTARY_CHARGE_C, K_M_LM_PER_W, photon_energy_j


@dataclass(frozen=True)
class Band:
    """One row of the per-band table: samples with ``start_nm`` <= λ < ``stop_nm``."""

    start_nm: float
    stop_nm: float
    radiant_flux_w: float
    photon_flux_per_s: float
    luminous_flux_lm: float


@dataclass(frozen=True)
class LightBudget:
    """A light's totals over ``range_nm`` (the grid's first and last sample, nm)."""

    name: str
    range_nm: tuple[float, float]
    radiant_flux_w: float
    """Radiant flux Φ_e, W."""
    photon_flux_per_s: float
    """Photon flux Φ_p, photons/s."""
    luminous_flux_lm: float
    """Luminous flux Φ_v = K_m Σ Φ_e(λ) V(λ) Δλ, lm."""
    luminous_efficacy_lm_per_w: float
    """Φ_v / Φ_e, lm/W."""
    mean_photon_energy_j: float
    """Φ_e / Φ_p, J."""
    bands: tuple[Band, ...]

    @property
    def mean_photon_energy_ev(self) -> float:
        """Mean photon energy, eV."""
        return self.mean_photon_energy_j / ELEMENTARY_CHARGE_C

    def as_dict(self) -> dict[str, object]:
        data = asdict(self)
        data["range_nm"] = list(self.range_nm)
        data["mean_photon_energy_ev"] = self.mean_photon_energy_ev
        data["bands"] = [asdict(b) for b in self.bands]
        return data


def spectral_power(spectrum: Spectrum, power_w: float) -> Spectrum:
    """The spectrum's shape scaled so that Σ Φ(λ) Δλ = ``power_w``: spectral power, W/nm."""
    if not (math.isfinite(power_w) and power_w >= 0):
        raise SpectralError(f"power {power_w!r}: expected a finite number of watts >= 0")
    if spectrum.quantity is Quantity.REFLECTANCE:
        raise SpectralError(f"spectrum {spectrum.name!r} is a reflectance, not a light")
    if spectrum.quantity is Quantity.PHOTON:
        spectrum = spectrum.to_energy()
    peak = float(spectrum.values.max())
    if not peak > 0:
        raise SpectralError(
            f"spectrum {spectrum.name!r} has no power in {spectrum.grid}; choose a grid that "
            "covers its emission"
        )
    # Only the shape matters: scale to a peak of 1 first, so that huge values (1e308 in a
    # CSV) do not overflow the sum.
    shape = spectrum.values / peak
    with np.errstate(over="ignore"):
        values = shape * (power_w / (float(shape.sum()) * spectrum.grid.step))
    if not np.all(np.isfinite(values)):
        raise SpectralError(f"power {power_w:g} W: too large (the spectral power overflows)")
    return Spectrum(spectrum.grid, values, Quantity.ENERGY, spectrum.name)


def light_budget(spectrum: Spectrum, power_w: float, band_nm: float = 50.0) -> LightBudget:
    """Totals for a light of relative or absolute ``spectrum`` carrying ``power_w`` watts
    within the spectrum's grid, with a per-band table of ``band_nm``-wide bands."""
    phi = spectral_power(spectrum, power_w)
    grid = phi.grid
    wl = grid.wavelengths
    with np.errstate(over="ignore"):  # an overflow is reported below, by name
        photons = phi.values / photon_energy_j(wl) * grid.step
        watts = phi.values * grid.step
        lumens = K_M_LM_PER_W * photopic_efficiency(grid) * watts
        finite = math.isfinite(float(photons.sum())) and math.isfinite(float(lumens.sum()))
    if not finite:
        raise SpectralError(
            f"power {power_w:g} W: too large; the photon flux of {spectrum.name!r} overflows "
            "a float64"
        )
    edges = np.arange(grid.start, grid.stop + band_nm, band_nm)
    bands = []
    for lo, hi in itertools.pairwise(edges):
        last = hi >= grid.stop
        sel = (wl >= lo) & ((wl <= hi) if last else (wl < hi))
        bands.append(
            Band(
                float(lo),
                float(min(hi, grid.stop)),
                float(watts[sel].sum()),
                float(photons[sel].sum()),
                float(lumens[sel].sum()),
            )
        )
    n_photons = float(photons.sum())
    # Efficacy and mean photon energy are ratios fixed by the spectrum's shape: take them
    # from the shape at 1 W, so that they stay defined (not NaN, invalid JSON) at 0 W.
    unit = spectral_power(spectrum, 1.0).values * grid.step
    unit_lumens = float(np.sum(K_M_LM_PER_W * photopic_efficiency(grid) * unit))
    unit_photons = float(np.sum(unit / photon_energy_j(wl)))
    return LightBudget(
        name=spectrum.name,
        range_nm=(grid.start, grid.stop),
        radiant_flux_w=float(power_w),
        photon_flux_per_s=n_photons,
        luminous_flux_lm=float(lumens.sum()),
        luminous_efficacy_lm_per_w=unit_lumens,
        mean_photon_energy_j=1.0 / unit_photons,
        bands=tuple(bands),
    )

"""Physical constants and the energy <-> photon bookkeeping.

Wavelengths are in nanometres everywhere in the package; they become metres only here,
at the q = h c / λ boundary.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

PLANCK_J_S: float = 6.62607015e-34
"""Planck constant h, J·s (exact, SI 2019)."""
SPEED_OF_LIGHT_M_S: float = 299792458.0
"""Speed of light in vacuum c, m/s (exact)."""
ELEMENTARY_CHARGE_C: float = 1.602176634e-19
"""Elementary charge e, C (exact); 1 eV = e joules."""
K_M_LM_PER_W: float = 683.0
"""Maximum luminous efficacy of photopic vision K_m, lm/W (at 555 nm, by the candela's definition
683 lm/W at 540 THz)."""
NM_TO_M: float = 1e-9


def photon_energy_j(wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """Energy of one photon, q = h c / λ, in joules, for λ in nm."""
    wl = np.asarray(wavelength_nm, dtype=np.float64)
    if np.any(wl <= 0):
        raise ValueError("wavelengths must be positive (nm)")
    return PLANCK_J_S * SPEED_OF_LIGHT_M_S / (wl * NM_TO_M)


def photon_energy_ev(wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """Energy of one photon in electronvolts, for λ in nm."""
    return photon_energy_j(wavelength_nm) / ELEMENTARY_CHARGE_C


def energy_to_photons(values: ArrayLike, wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """Spectral power (W/nm) to photon rate (photons·s⁻¹·nm⁻¹), sample by sample.

    Works for any radiometric spectral quantity: W·sr⁻¹·m⁻²·nm⁻¹ becomes
    photons·s⁻¹·sr⁻¹·m⁻²·nm⁻¹. The wavelength axis is the last axis of `values`.
    """
    return np.asarray(values, dtype=np.float64) / photon_energy_j(wavelength_nm)


def photons_to_energy(values: ArrayLike, wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """Photon rate (photons·s⁻¹·nm⁻¹) to spectral power (W/nm); inverse of energy_to_photons."""
    return np.asarray(values, dtype=np.float64) * photon_energy_j(wavelength_nm)

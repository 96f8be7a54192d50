"""Physical constants and the energy <-> photon bookkeeping.

Wavelengths are in nanometres everywhere in the package; they become metres only here,
at the q = h c / λ boundary.

Constants
---------
PLANCK_J_S
    Planck constant h, J·s (exact, SI 2019).
SPEED_OF_LIGHT_M_S
    Speed of light in vacuum c, m/s (exact).
K_M_LM_PER_W
    Maximum luminous efficacy of photopic vision K_m, lm/W.

Examples
--------
The three constants ``spectral`` exports, with their units in their names:

>>> import spectral as sp
>>> sp.PLANCK_J_S
6.62607015e-34
>>> sp.SPEED_OF_LIGHT_M_S
299792458.0
>>> sp.K_M_LM_PER_W
683.0

h·c in J·m, the numerator of a photon's energy q = h c / λ:

>>> print(f"{sp.PLANCK_J_S * sp.SPEED_OF_LIGHT_M_S:.4e}")
1.9864e-25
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
    """
    Energy of one photon, q = h c / λ, in joules, for λ in nm.

    Parameters
    ----------
    wavelength_nm : array_like
        Wavelength(s) λ in nm, any shape; every value must be positive.

    Returns
    -------
    numpy.ndarray
        Photon energy in J, float64, the shape of ``wavelength_nm`` (a 0-d array for a
        scalar).

    Raises
    ------
    ValueError
        If any wavelength is zero or negative.

    Examples
    --------
    >>> import spectral as sp
    >>> print(f"{sp.photon_energy_j(550.0):.4e}")
    3.6117e-19
    >>> sp.photon_energy_j([400.0, 700.0]).shape
    (2,)
    """
    wl = np.asarray(wavelength_nm, dtype=np.float64)
    if np.any(wl <= 0):
        raise ValueError("wavelengths must be positive (nm)")
    return PLANCK_J_S * SPEED_OF_LIGHT_M_S / (wl * NM_TO_M)


def photon_energy_ev(wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """
    Energy of one photon in electronvolts, for λ in nm.

    Parameters
    ----------
    wavelength_nm : array_like
        Wavelength(s) λ in nm, any shape; every value must be positive.

    Returns
    -------
    numpy.ndarray
        Photon energy in eV, float64, the shape of ``wavelength_nm``.

    Raises
    ------
    ValueError
        If any wavelength is zero or negative.

    Examples
    --------
    A green photon carries about 2.25 eV; the ends of the visible range 3.1 and 1.77 eV:

    >>> import spectral as sp
    >>> float(sp.photon_energy_ev(550.0))  # doctest: +ELLIPSIS
    2.254...
    >>> sp.photon_energy_ev([400.0, 700.0]).round(3).tolist()
    [3.1, 1.771]
    """
    return photon_energy_j(wavelength_nm) / ELEMENTARY_CHARGE_C


def energy_to_photons(values: ArrayLike, wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """
    Spectral power (W/nm) to photon rate (photons·s⁻¹·nm⁻¹), sample by sample.

    Works for any radiometric spectral quantity: W·sr⁻¹·m⁻²·nm⁻¹ becomes
    photons·s⁻¹·sr⁻¹·m⁻²·nm⁻¹. The wavelength axis is the last axis of `values`.

    Parameters
    ----------
    values : array_like
        Radiometric spectral values (W/nm, or W·sr⁻¹·m⁻²·nm⁻¹, ...), shape (..., Nλ).
    wavelength_nm : array_like
        The wavelengths of the samples in nm, shape (Nλ,) (or anything that broadcasts
        against ``values``); every value must be positive.

    Returns
    -------
    numpy.ndarray
        The photon rates, float64, the broadcast shape of the two inputs: each value
        divided by the energy of one photon, h c / λ.

    Raises
    ------
    ValueError
        If any wavelength is zero or negative.

    Examples
    --------
    One watt at 550 nm is about 2.8e18 photons per second:

    >>> import spectral as sp
    >>> print(f"{sp.energy_to_photons(1.0, 550.0):.3e}")
    2.769e+18
    >>> sp.energy_to_photons([[1.0, 1.0]], [400.0, 700.0]).shape
    (1, 2)
    """
    return np.asarray(values, dtype=np.float64) / photon_energy_j(wavelength_nm)


def photons_to_energy(values: ArrayLike, wavelength_nm: ArrayLike) -> NDArray[np.float64]:
    """
    Photon rate (photons·s⁻¹·nm⁻¹) to spectral power (W/nm); inverse of energy_to_photons.

    Parameters
    ----------
    values : array_like
        Photon rates (photons·s⁻¹·nm⁻¹, or per sr and m² ...), shape (..., Nλ).
    wavelength_nm : array_like
        The wavelengths of the samples in nm, shape (Nλ,) (or anything that broadcasts
        against ``values``); every value must be positive.

    Returns
    -------
    numpy.ndarray
        The spectral powers, float64, the broadcast shape of the two inputs: each value
        times the energy of one photon, h c / λ.

    Raises
    ------
    ValueError
        If any wavelength is zero or negative.

    Examples
    --------
    The round trip through :func:`energy_to_photons` returns the watts:

    >>> import spectral as sp
    >>> photons = sp.energy_to_photons([1.0, 2.0], [500.0, 600.0])
    >>> sp.photons_to_energy(photons, [500.0, 600.0]).round(12).tolist()
    [1.0, 2.0]
    """
    return np.asarray(values, dtype=np.float64) * photon_energy_j(wavelength_nm)

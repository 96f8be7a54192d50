"""A fluorescent material's numbers as a colour scientist reads them: its photon and energy
yields per excitation band, and its colour under an illuminant with and without its
fluorescence (``spectral spectra show`` of a matrix)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.observer import xyz_weights
from ..errors import SpectralError
from ..spectra.bispectral import Reradiation
from ..spectra.spectrum import Spectrum

YIELD_COLUMNS = ("excitation_nm", "reflectance", "photon_yield", "energy_yield",
                 "fluorescence_share")  # fmt: skip
"""The columns of :func:`band_yields`."""


def band_yields(reradiation: Reradiation) -> NDArray[np.float64]:
    """
    Per excitation band (Nλ, 5): its wavelength (nm), the plain reflectance D[i, i], the
    photon yield (reflected + reradiated photons per incident photon), the energy yield
    (energy out per energy in) and the fluorescence share (the reradiated photons'
    share of the photons returned: 1 − D[i, i] / photon yield; 0 where none return).

    Examples
    --------
    >>> import spectral as sp
    >>> from spectral.analysis.fluorescent_colour import band_yields
    >>> from spectral.spectra.bispectral import measured_reradiation
    >>> pink = measured_reradiation("postit_pink", sp.WavelengthGrid(300, 780, 10),
    ...                             extrapolate="zero")
    >>> band_yields(pink)[26].round(4).tolist()  # the 560 nm band fluoresces most
    [560.0, 0.2512, 0.6726, 0.625, 0.6265]
    """
    photons = reradiation.photon_yield()
    diagonal = reradiation.diagonal
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(photons > 0, 1.0 - diagonal / photons, 0.0)
    return np.stack(
        [reradiation.grid.wavelengths, diagonal, photons, reradiation.energy_yield(), share],
        axis=1,
    )


@dataclass(frozen=True)
class FluorescentColour:
    """A fluorescent material's colour under ``illuminant`` (a spectrum name): ``full``
    the XYZ of the light it returns, D @ E (reflected + reradiated), and ``diagonal`` that
    of D[i, i]·E alone (what a non-bispectral measurement sees), each with the perfect
    white diffuser at Y = 100 (CIE 15's normalisation)."""

    illuminant: str
    observer: str
    full: NDArray[np.float64]
    diagonal: NDArray[np.float64]

    @staticmethod
    def xy(xyz: NDArray[np.float64]) -> NDArray[np.float64]:
        """Chromaticity (x, y) of ``xyz``."""
        return xyz[:2] / xyz.sum()


def colour_under(
    reradiation: Reradiation, illuminant: Spectrum, observer: str = "cie1931"
) -> FluorescentColour:
    """
    The colour of ``reradiation`` lit by ``illuminant`` (on its grid), with and without
    its fluorescence: XYZ = 100·Σ cmf·S / Σ ȳ·E over the grid, S = D @ E or D[i, i]·E (the
    bands outside the observer's 360–830 nm have no colour).

    Raises
    ------
    SpectralError
        If the grids differ or the illuminant has no luminance on the grid.

    Examples
    --------
    >>> import spectral as sp
    >>> from spectral.analysis.fluorescent_colour import colour_under
    >>> from spectral.spectra.bispectral import measured_reradiation
    >>> grid = sp.WavelengthGrid(300, 780, 10)
    >>> pink = measured_reradiation("postit_pink", grid, extrapolate="zero", keep_noise=True)
    >>> colour = colour_under(pink, sp.resolve("cie:D65", grid))
    >>> round(float(colour.full[1]), 2), round(float(colour.diagonal[1]), 2)  # Y
    (55.78, 40.03)
    """
    if illuminant.grid != reradiation.grid:
        raise SpectralError(
            f"{reradiation.name}: the illuminant {illuminant.name} is on {illuminant.grid}, "
            f"the matrix on {reradiation.grid}; expected one grid"
        )
    bars = xyz_weights(reradiation.grid, observer)  # (Nλ, 3), any common scale
    e = illuminant.values
    white = float(bars[:, 1] @ e)
    if not white > 0:
        raise SpectralError(
            f"{illuminant.name}: no luminance on {reradiation.grid}; a colour needs light "
            "the observer sees"
        )
    full = 100.0 * (reradiation.apply(e) @ bars) / white
    diagonal = 100.0 * ((reradiation.diagonal * e) @ bars) / white
    return FluorescentColour(illuminant.name, observer, full, diagonal)


__all__ = ["YIELD_COLUMNS", "FluorescentColour", "band_yields", "colour_under"]

"""Projection of spectra to XYZ and to the linear channels of a colour space.

Normalisation of the rendering projection (as pbrt-v4 and Mitsuba 3 do it): for spectral
values L(λ) on a grid,

    XYZ = Σ cmf(λ) L(λ) / Σ ȳ(λ)

so a flat spectrum of 1 has Y = 1 on any grid, and Y keeps the unit of L (a spectral radiance
in W·sr⁻¹·m⁻²·nm⁻¹ gives Y as a ȳ-weighted mean spectral radiance; luminance in cd/m² is
K_m · Σȳ·Δλ · Y). Colorimetry of a reflectance under an illuminant normalises instead so the
perfect diffuser has Y = 1, as CIE 15 does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError
from ..spectra.spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid
from ..units import K_M_LM_PER_W
from .observer import cmfs, xyz_weights
from .spaces import ColourSpace, colour_space, white_spectrum


@dataclass(frozen=True, eq=False)
class Projection:
    """
    Linear map from spectral values on ``grid`` to the linear channels of ``space``.

    ``matrix`` has shape (Nλ, 3): ``values @ matrix`` projects. The ``space``'s encoding
    (sRGB's transfer curve) is not part of it; apply ``space.encode`` at output time.

    Build one with :meth:`create`. Calling the projection on values (..., Nλ) or a
    :class:`Spectrum` gives the space's linear channels (..., 3); :meth:`xyz` gives XYZ
    with the rendering normalisation (a flat spectrum of 1 has Y = 1, and Y keeps the
    values' unit); :meth:`reflectance_rgb` is the RGB model's colour of a surface.

    Parameters
    ----------
    grid : WavelengthGrid
        The wavelengths of the values projected.
    observer : str
        The CIE observer, ``"cie1931"`` or ``"cie1964"``.
    space : ColourSpace
        The output space.
    matrix : numpy.ndarray
        Spectral values to the space's linear channels, shape (Nλ, 3):
        ``xyz_matrix @ space.matrix_from_xyz.T``.
    xyz_matrix : numpy.ndarray
        Spectral values to XYZ, shape (Nλ, 3): the colour matching functions divided by
        Σ ȳ.

    Examples
    --------
    >>> import spectral as sp
    >>> projection = sp.Projection.create()  # 400–700 nm, CIE 1931, linear sRGB
    >>> projection.matrix.shape
    (61, 3)
    >>> flat = sp.Spectrum.constant(1.0)
    >>> projection.xyz(flat).round(4).tolist()  # Y = 1 for a flat spectrum of 1
    [0.9985, 1.0, 0.9971]
    >>> projection.reflectance_rgb(sp.resolve("colorchecker:1")).round(4).tolist()
    [0.1759, 0.0783, 0.0503]
    """

    grid: WavelengthGrid
    observer: str
    space: ColourSpace
    matrix: NDArray[np.float64]
    xyz_matrix: NDArray[np.float64]

    @classmethod
    def create(
        cls,
        grid: WavelengthGrid = DEFAULT_GRID,
        observer: str = "cie1931",
        space: str | ColourSpace = "srgb-linear",
    ) -> Projection:
        space = colour_space(space) if isinstance(space, str) else space
        xyz_matrix = xyz_weights(grid, observer)
        matrix = xyz_matrix @ space.matrix_from_xyz.T
        return cls(grid, observer, space, matrix, xyz_matrix)

    def __call__(self, values: ArrayLike | Spectrum) -> NDArray[np.float64]:
        """Project values with the wavelength axis last: (..., Nλ) → (..., 3)."""
        if isinstance(values, Spectrum):
            values = values.values
        return np.asarray(values, dtype=np.float64) @ self.matrix

    def xyz(self, values: ArrayLike | Spectrum) -> NDArray[np.float64]:
        """(..., Nλ) → XYZ with this projection's normalisation (flat 1 has Y = 1)."""
        if isinstance(values, Spectrum):
            values = values.values
        return np.asarray(values, dtype=np.float64) @ self.xyz_matrix

    def reflectance_rgb(self, reflectance: Spectrum) -> NDArray[np.float64]:
        """The RGB model's colour for a surface: its colour under the space's white,
        white-balanced so the perfect reflector is (1, 1, 1)."""
        white = white_spectrum(self.space, self.grid).values
        return self(reflectance.values * white) / self(white)


def spectrum_to_xyz(
    spectrum: Spectrum,
    illuminant: Spectrum | None = None,
    observer: str = "cie1931",
) -> NDArray[np.float64]:
    """
    CIE XYZ of a spectrum.

    - a reflectance: under ``illuminant`` (default D65), normalised so that the perfect
      diffuser has Y = 1 (colour-science's Y = 100 scale divided by 100);
    - an energy spectrum (W·nm⁻¹ per geometry): absolute, XYZ = K_m Σ cmf L Δλ, so Y is in
      lm (for W/nm) or cd/m² (for W·sr⁻¹·m⁻²·nm⁻¹);
    - a photon spectrum: converted to energy first, then as an energy spectrum;
    - a relative emission: normalised to Y = 1.

    Parameters
    ----------
    spectrum : Spectrum
        The spectrum, values of shape (..., Nλ).
    illuminant : Spectrum, optional
        The light a reflectance is seen under, resampled to the spectrum's grid; default
        None, CIE D65. Ignored for emission spectra.
    observer : {"cie1931", "cie1964"}, optional
        The CIE standard observer; default ``"cie1931"``.

    Returns
    -------
    numpy.ndarray
        X, Y, Z on the last axis, shape (..., 3), float64; unitless (Y = 1 scale) for a
        reflectance or relative emission, lm or cd/m² for an absolute one.

    Raises
    ------
    SpectralError
        If an absolute spectrum's XYZ overflows float64, a relative emission has no
        luminance on its grid, or the observer or grid is not one the CIE data covers.

    Examples
    --------
    A ColorChecker patch under D65, and D65 itself:

    >>> import spectral as sp
    >>> sp.spectrum_to_xyz(sp.resolve("colorchecker:1")).round(4).tolist()  # dark skin
    [0.1094, 0.097, 0.0604]
    >>> sp.spectrum_to_xyz(sp.resolve("cie:D65")).round(4).tolist()
    [0.9494, 1.0, 1.0871]

    An absolute spectrum: 0.01 W/nm over 400–700 nm gives Y in lumens:

    >>> flat = sp.Spectrum.constant(0.01, quantity="energy")
    >>> sp.spectrum_to_xyz(flat).round(1).tolist()
    [728.4, 729.5, 727.3]
    """
    bars = cmfs(spectrum.grid, observer)
    step = spectrum.grid.step
    if spectrum.quantity is Quantity.REFLECTANCE:
        if illuminant is None:
            from ..spectra.library import resolve

            illuminant = resolve("cie:D65", spectrum.grid)
        s = illuminant.resample(spectrum.grid).values
        return (spectrum.values * s) @ bars / (s @ bars[:, 1])
    if spectrum.quantity is Quantity.PHOTON:
        spectrum = spectrum.to_energy()
    if spectrum.quantity is Quantity.ENERGY:
        with np.errstate(over="ignore", invalid="ignore"):
            xyz = K_M_LM_PER_W * (spectrum.values @ bars * step)
        if not np.all(np.isfinite(xyz)):
            raise SpectralError(
                f"spectrum {spectrum.name!r}: values up to {spectrum.values.max():g} are too "
                "large for absolute XYZ (it overflows a float64)"
            )
        return xyz
    # A relative emission is normalised to Y = 1: its scale does not matter, so divide by
    # the peak first and huge values (1e308) do not overflow the sum.
    peak = np.max(np.abs(spectrum.values), axis=-1, keepdims=True)
    xyz = (spectrum.values / np.where(peak > 0, peak, 1.0)) @ bars * step
    if np.any(xyz[..., 1] <= 0):
        raise SpectralError(
            f"spectrum {spectrum.name!r} has no luminance on the grid {spectrum.grid}; "
            "a relative emission cannot be normalised to Y = 1"
        )
    return xyz / xyz[..., 1:2]

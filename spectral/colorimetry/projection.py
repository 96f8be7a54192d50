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
    """Linear map from spectral values on ``grid`` to the linear channels of ``space``.

    ``matrix`` has shape (Nλ, 3): ``values @ matrix`` projects. The ``space``'s encoding
    (sRGB's transfer curve) is not part of it; apply ``space.encode`` at output time.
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
    """CIE XYZ of a spectrum.

    - a reflectance: under ``illuminant`` (default D65), normalised so that the perfect
      diffuser has Y = 1 (colour-science's Y = 100 scale divided by 100);
    - an energy spectrum (W·nm⁻¹ per geometry): absolute, XYZ = K_m Σ cmf L Δλ, so Y is in
      lm (for W/nm) or cd/m² (for W·sr⁻¹·m⁻²·nm⁻¹);
    - a relative emission: normalised to Y = 1.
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

"""The film: the one exit from spectra to colour for rendering and shading.

Every spectral value a render or a shade turns into colour passes here: the spectral
model's products and per-wavelength sums, the RGB model's light and surface colours
(:mod:`spectral.rgbmodel`), the background. Today the film is the CIE observer's
projection to the output space (:class:`~spectral.colorimetry.projection.Projection`:
XYZ = Σ cmf·L / Σ ȳ, then the space's matrix); a camera sensor replaces it here.
Colorimetry of stored or named spectra (``spectral compare`` of a spectral EXR,
``spectral spectra show``) uses :mod:`spectral.colorimetry` directly: it reports what
the CIE observer sees, whatever film a render used.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.projection import Projection
from ..spectra.spectrum import Spectrum, WavelengthGrid


def film_projection(grid: WavelengthGrid, observer: str, space: str) -> Projection:
    """The projection a render on ``grid`` develops its spectra with, to ``space``."""
    return Projection.create(grid, observer, space)


def develop(values: ArrayLike | Spectrum, projection: Projection) -> NDArray[np.float64]:
    """Linear colour of the projection's space, (..., 3), of spectral values (..., Nλ) in
    the flavour's unit (the colour keeps it: Y is a ȳ-weighted mean of the values)."""
    return projection(values)


def develop_xyz(values: ArrayLike | Spectrum, projection: Projection) -> NDArray[np.float64]:
    """XYZ (a flat spectrum of 1 has Y = 1), (..., 3), of spectral values (..., Nλ)."""
    return projection.xyz(values)


def surface_colour(reflectance: Spectrum, projection: Projection) -> NDArray[np.float64]:
    """The RGB model's colour of a reflectance (unitless, 3): its colour under the space's
    white, white-balanced so the perfect reflector is (1, 1, 1)."""
    return projection.reflectance_rgb(reflectance)

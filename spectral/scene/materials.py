"""Materials: Phong coefficients as reflectance spectra."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..spectra.spectrum import Spectrum


@dataclass(frozen=True, eq=False)
class Material:
    """Phong coefficients as reflectance spectra (unitless, in [0, 1]); the ``*_rgb`` fields
    hold the RGB model's coefficients when the user gave RGB, else None (derived)."""

    name: str
    diffuse: Spectrum
    specular: Spectrum
    ambient: Spectrum
    exponent: float = 20.0
    metal: bool = False
    diffuse_rgb: NDArray[np.float64] | None = None
    specular_rgb: NDArray[np.float64] | None = None
    ambient_rgb: NDArray[np.float64] | None = None

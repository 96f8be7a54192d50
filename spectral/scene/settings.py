"""Scene-wide settings: wavelength grid, observer, output space, shading flavour,
shadows and the extrapolation policy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..spectra.spectrum import DEFAULT_GRID, WavelengthGrid

Shading = Literal["classic", "physical"]


@dataclass(frozen=True)
class Settings:
    """Scene-wide settings."""

    grid: WavelengthGrid = DEFAULT_GRID
    observer: str = "cie1931"
    space: str = "srgb-linear"
    shading: Shading = "classic"
    shadows: bool = False
    """Cast shadow rays (the classic model has none)."""
    extrapolate: str = "error"
    """Where the grid leaves a spectrum's data: "error", "hold" the end values, or "zero"."""

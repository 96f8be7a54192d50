"""Lights: directional, point and ambient, with their spectra in the flavour's unit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..spectra.spectrum import Spectrum

LIGHT_KINDS = ("directional", "point", "ambient")


@dataclass(frozen=True, eq=False)
class Light:
    """A light. ``spectrum`` is already in the flavour's unit (see :mod:`spectral.scene.loader`);
    ``rgb`` is the RGB model's colour when the user gave RGB, else None (derived)."""

    kind: str
    spectrum: Spectrum
    direction: NDArray[np.float64] | None = None
    """Unit vector towards the light (directional)."""
    position: NDArray[np.float64] | None = None
    """World position (point)."""
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)
    rgb: NDArray[np.float64] | None = None
    label: str = ""

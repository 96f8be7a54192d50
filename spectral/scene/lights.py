"""Lights: directional, point and ambient, with their spectra in the flavour's unit, and
their geometry as seen from surface points (the one place it is computed: shading's
factors and the renderer's shadow rays both ask :meth:`Light.geometry`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..spectra.spectrum import Spectrum

LIGHT_KINDS = ("directional", "point", "ambient")


@dataclass(frozen=True, eq=False)
class LightGeometry:
    """A direct light seen from n points.

    ``direction``: unit vectors towards the light, (n, 3), or one (3,) for a directional
    light; ``distance``: world units to the light, (n,), or ``inf`` for a directional light;
    ``falloff``: the attenuation 1/(a + b·r + c·r²) of a point light (unitless in the
    classic flavour, m⁻² per unit intensity in the physical one), (n,), or 1.0 for a
    directional light.
    """

    direction: NDArray[np.float64]
    distance: NDArray[np.float64] | float
    falloff: NDArray[np.float64] | float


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

    def geometry(self, points: NDArray[np.float64]) -> LightGeometry:
        """Direction, distance and fall-off of this light from ``points`` (n, 3), world
        units. An ambient light has no direction: asking is an error."""
        if self.kind == "directional":
            return LightGeometry(self.direction, np.inf, 1.0)
        if self.kind != "point":
            raise SpectralError(f"a {self.kind} light has no direction, distance or fall-off")
        offset = self.position - points
        distance = np.sqrt(np.einsum("ij,ij->i", offset, offset))
        direction = offset / np.maximum(distance, 1e-300)[:, None]
        a, b, c = self.attenuation
        with np.errstate(divide="ignore", over="ignore"):
            falloff = 1.0 / (a + b * distance + c * distance * distance)
        # A point light at the point itself (r = 0 with a = 0: infinite irradiance from an
        # undefined direction) contributes nothing rather than inf · 0 = NaN.
        falloff = np.where(np.isfinite(falloff), falloff, 0.0)
        return LightGeometry(direction, distance, falloff)

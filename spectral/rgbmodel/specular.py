"""The RGB model's specular optics for the ``whitted`` integrator: three channels of kr,
refractive index and internal transmittance per material.

What three-primary renderers do, and what this one does:

- a mirror's kr and a glass's internal transmittance are colours like any reflectance
  (the spectrum's colour under the space's white, white-balanced), or the RGB given;
- a dielectric has one index for all three channels (no dispersion, as Mitsuba 3's
  dielectric): ``ior_rgb``, else n at the helium d line (587.56 nm);
- a conductor uses the exact Fresnel equations per channel with the complex index n + ik
  at one representative wavelength per channel: where that channel's colour-matching
  function peaks on the grid (for sRGB about 600, 545 and 445 nm). pbrt-v3's RGB mode
  and Mitsuba 3's RGB variants instead project the n and k spectra to RGB (an index is
  not a reflectance, so that colour has no physical meaning); real-time renderers take
  the normal-incidence colour F0 with Schlick's approximation. Sampling n, k keeps the
  exact Fresnel equations of :mod:`spectral.optics`, the one place of that physics.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..errors import SpectralError
from ..optics.ior import D_LINE_NM
from ..scene.materials import Material


def channel_wavelengths(projection: Projection) -> NDArray[np.float64]:
    """Representative wavelength (nm) of each output channel: the grid wavelength where
    the channel's colour-matching function (a column of the projection) peaks."""
    return projection.grid.wavelengths[np.argmax(projection.matrix, axis=0)]


def rgb_mirror(material: Material, projection: Projection, use_given: bool) -> NDArray:
    """kr of ``material`` in three channels (zeros without a reflective term)."""
    if material.mirror is None:
        return np.zeros(3)
    if use_given and material.mirror_rgb is not None:
        return material.mirror_rgb
    return projection.reflectance_rgb(material.mirror)


def rgb_index(material: Material, projection: Projection) -> tuple[NDArray, NDArray]:
    """(n, k) per channel of a conductor or dielectric (ones and zeros for others)."""
    if material.ior is None:
        return np.ones(3), np.zeros(3)
    if material.kind == "dielectric":
        if material.ior_rgb is not None:
            return np.full(3, float(material.ior_rgb)), np.zeros(3)
        try:
            n = material.ior.n(D_LINE_NM)
        except SpectralError as error:  # an index table that does not reach the d line
            raise SpectralError(
                f"{error}; the RGB model takes a glass's index at the d line "
                f"({D_LINE_NM:g} nm): give the material ior_rgb = <n>"
            ) from None
        return np.full(3, float(n)), np.zeros(3)
    return material.ior.nk(channel_wavelengths(projection))


def rgb_transmittance(material: Material, projection: Projection, use_given: bool) -> NDArray:
    """Internal transmittance through one scene unit, three channels (ones when clear):
    the RGB given (``use_given``), else the spectrum's colour."""
    if use_given and material.transmittance_rgb is not None:
        return material.transmittance_rgb
    if material.transmittance is None:
        return np.ones(3)
    return projection.reflectance_rgb(material.transmittance)

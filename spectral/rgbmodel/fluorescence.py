"""What an RGB engine can make of a fluorescent surface: its colours for the RGB models.

An RGB triple cannot move light from one wavelength to another, so a three-channel
renderer stands a reradiation matrix D[out, in] (energy form, out = D @ in, unitless) in
by one of three things, each a named model (:data:`RGB_MODELS`):

- ``rgb``: the diagonal's colour
  (:meth:`~spectral.colorimetry.projection.Projection.reflectance_rgb`), the reflectance a
  non-bispectral measurement gives;
- ``rgb-d65``: the full (reflected + reradiated) appearance under CIE D65, normalised as a
  reflectance, :func:`d65_appearance_rgb`, used as a plain diagonal reflectance under
  every light;
- ``rgb-reduced``: a 3 × 3 reradiation matrix, :func:`reduced_matrix` (Fichet, Belcour and
  Barla 2024), applied at every bounce where the spectral model applies D.

For a surface without fluorescence all three are the same colour.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection

RGB_MODELS = ("rgb", "rgb-d65", "rgb-reduced")
"""The RGB models that differ only at fluorescent surfaces (one column group each)."""


def d65_appearance_rgb(
    matrix: NDArray[np.float64], projection: Projection, d65: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The ``rgb-d65`` model's diffuse colour (3,), unitless: per channel
    P(D @ E65) / P(E65), the colour of what the surface returns under CIE D65 (reflected
    and reradiated) over the colour of D65 itself, with P the output space's projection
    (``projection``) and E65 ``d65`` (Nλ,) on its grid. A perfect white diffuser gives
    (1, 1, 1); with D diagonal and the output space's white D65 it is the ``rgb`` model's
    colour of the diagonal."""
    return projection(matrix @ d65) / projection(d65)


def reduced_matrix(matrix: NDArray[np.float64], projection: Projection) -> NDArray[np.float64]:
    """The ``rgb-reduced`` model's 3 × 3 matrix R[out, in] (unitless) of ``matrix``
    D[out, in] (Nλ × Nλ): out_rgb = R @ in_rgb maps an RGB irradiance to the RGB the
    surface returns.

    With C the output space's colour-matching functions on the grid (Nλ × 3, the
    projection's matrix: rgb = Cᵀ S), Fichet, Belcour and Barla (2024) reduce D to
    (CᵀC)⁻¹ Cᵀ D C, which acts on the coefficients a of a spectrum S = C a in the basis
    C. An RGB engine holds measured values e = Cᵀ E, not coefficients: E is rebuilt as
    the least-norm spectrum with those values, E = C (CᵀC)⁻¹ e, and returns Cᵀ D E, so

        R = Cᵀ D C (CᵀC)⁻¹,

    the paper's matrix in the values' basis (similar to it through CᵀC: the same
    eigenvalues). It is exact for every light in the span of C (R Cᵀ E = Cᵀ D E there),
    gives ρ·I for a grey D = ρ·I, and for a general diagonal D mixes channels a little
    (the CMFs overlap)."""
    c = projection.matrix
    gram = c.T @ c
    return np.linalg.solve(gram.T, (c.T @ matrix @ c).T).T

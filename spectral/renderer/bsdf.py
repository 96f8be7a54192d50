"""The physical flavour's Phong BSDF for Monte Carlo: evaluation, sampling and pdf.

f(wo, wi) = kd/π + ks·(p+2)/(2π)·max(0, r·wi)^p, with r = 2(n·wo)n − wo the mirror
direction of the viewer (sr⁻¹): Lambert plus the normalised Phong lobe, written once
here (:func:`phong_factors`; the physical flavour's
:func:`spectral.renderer.phong.geometric_factors` uses it for every light). Its albedo
is at most kd + ks ≤ 1 (the loader refuses more), so no sample returns more light than
it receives.

Directions are unit vectors (n, 3); ``normal`` faces the side the light comes from.
The functions return wavelength-independent factors (per unit kd and ks), so one call
serves every channel of both models. Sampling is by lobe: the cosine-weighted hemisphere
(pdf cos θ/π) for the diffuse part, cos^p α about r (pdf (p+1)/(2π)·cos^p α) for the
lobe; a direction's pdf is the lobes' mixture, and pdfs are per steradian.

These are the reference. Their one compiled form, per ray on scalars, is
:mod:`spectral.renderer.bsdf_kernel` (the path kernel's and the direct integrator's
compiled tiles'), held to these function by function by tests/test_twins.py; importing
this module imports no numba.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..optics import reflect


def _dot(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.einsum("ij,ij->i", a, b)


def tangent_frame(axis: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """Two unit vectors (n, 3) that make a right-handed orthonormal frame with ``axis``
    (Duff et al. 2017, branchless)."""
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    sign = np.where(z >= 0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    t = np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=1)
    s = np.stack([b, sign + y * y * a, -y], axis=1)
    return t, s


def _about(axis, cos_t, phi) -> NDArray[np.float64]:
    """Unit directions at polar angle arccos(``cos_t``) and azimuth ``phi`` about ``axis``."""
    t, s = tangent_frame(axis)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    return (
        (sin_t * np.cos(phi))[:, None] * t
        + (sin_t * np.sin(phi))[:, None] * s
        + cos_t[:, None] * axis
    )


def sample_cosine(normal, u1, u2) -> NDArray[np.float64]:
    """Cosine-weighted directions about ``normal`` from uniform numbers ``u1``, ``u2``."""
    return _about(normal, np.sqrt(1.0 - u1), 2.0 * np.pi * u2)


def sample_lobe(axis, exponent, u1, u2) -> NDArray[np.float64]:
    """Directions about ``axis`` with density (p+1)/(2π)·cos^p α, p = ``exponent``."""
    return _about(axis, u1 ** (1.0 / (exponent + 1.0)), 2.0 * np.pi * u2)


def mirror_of_view(normal, wo) -> NDArray[np.float64]:
    """r = 2(n·wo)n − wo: the lobe's axis for the viewer direction ``wo``."""
    return reflect(-wo, normal)


def phong_factors(normal, wo, wi, exponent) -> tuple[NDArray, NDArray]:
    """f·cos θᵢ per unit kd and per unit ks (sr⁻¹), (n,) each: cos θᵢ/π and
    (p+2)/(2π)·max(0, r·wi)^p·cos θᵢ; zero below the surface. (Compiled:
    :func:`spectral.renderer.bsdf_kernel.phong_factors`.)"""
    cos_i = _dot(normal, wi)
    above = cos_i > 0
    cos_i = np.where(above, cos_i, 0.0)
    cos_a = np.maximum(_dot(mirror_of_view(normal, wo), wi), 0.0)
    lobe = np.where(above, cos_a**exponent, 0.0)
    return cos_i / np.pi, lobe * cos_i * (exponent + 2.0) / (2.0 * np.pi)


def phong_pdf(normal, wo, wi, exponent, p_diffuse, p_lobe) -> NDArray[np.float64]:
    """Density (sr⁻¹) of sampling ``wi`` when the diffuse part is chosen with probability
    ``p_diffuse`` and the lobe with ``p_lobe`` (n,) each (a mirror term takes the rest)."""
    cos_i = np.maximum(_dot(normal, wi), 0.0)
    cos_a = np.maximum(_dot(mirror_of_view(normal, wo), wi), 0.0)
    return p_diffuse * cos_i / np.pi + p_lobe * (exponent + 1.0) / (2.0 * np.pi) * cos_a**exponent


def power_heuristic(pdf_a, pdf_b) -> NDArray[np.float64]:
    """Veach's power heuristic (β = 2): the weight of the strategy of density ``pdf_a``
    against ``pdf_b``; 0 where both are 0."""
    a2, b2 = pdf_a * pdf_a, pdf_b * pdf_b
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        w = a2 / (a2 + b2)
    return np.where(np.isfinite(w), w, np.where(np.isinf(pdf_a), 1.0, 0.0))

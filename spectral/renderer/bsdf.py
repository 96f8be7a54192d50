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

A rough conductor's BSDF is the GGX microfacet lobe of :mod:`spectral.renderer.microfacet`
(isotropic α), brought to world directions here in the frame of the normal
(:func:`tangent_frame`): :func:`sample_rough` draws a visible normal and reflects the view
about it, :func:`rough_factors` evaluates the lobe for a given direction; both per unit
Fresnel reflectance, returning the cosine F is to be taken at (the caller's, per channel:
the one Fresnel of :mod:`spectral.optics`).

These are the reference. Their one compiled form, per ray on scalars, is
:mod:`spectral.renderer.bsdf_kernel` (the path kernel's and the direct integrator's
compiled tiles'), held to these function by function by tests/test_twins.py; importing
this module imports no numba.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..optics import reflect
from ..warps import unit_circle
from . import microfacet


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


def _about(axis, cos_t, u) -> NDArray[np.float64]:
    """Unit directions at polar angle arccos(``cos_t``) and azimuth 2π``u`` about ``axis``."""
    t, s = tangent_frame(axis)
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    cos_phi, sin_phi = unit_circle(u)
    return (sin_t * cos_phi)[:, None] * t + (sin_t * sin_phi)[:, None] * s + cos_t[:, None] * axis


def sample_cosine(normal, u1, u2) -> NDArray[np.float64]:
    """Cosine-weighted directions about ``normal`` from uniform numbers ``u1``, ``u2``."""
    return _about(normal, np.sqrt(1.0 - u1), u2)


def sample_lobe(axis, exponent, u1, u2) -> NDArray[np.float64]:
    """Directions about ``axis`` with density (p+1)/(2π)·cos^p α, p = ``exponent``."""
    return _about(axis, u1 ** (1.0 / (exponent + 1.0)), u2)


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


def _local(v, t, s, n) -> NDArray[np.float64]:
    """Directions ``v`` (n, 3) in the frame (t, s, n): (v·t, v·s, v·n)."""
    return np.stack([_dot(v, t), _dot(v, s), _dot(v, n)], axis=1)


def sample_rough(normal, wo, alpha, u1, u2) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """A rough conductor's sampled direction from the view ``wo`` (n, 3) at GGX roughness
    ``alpha`` (n,) by two uniform numbers (n,) each: a visible normal m drawn from the view
    (:func:`spectral.renderer.microfacet.sample_visible_normal`, in the frame of ``normal``)
    and the view reflected about it. Returns (wi (n, 3), the sample's weight f·cos/pdf per
    unit F, G₂/G₁(ωo) (n,) (0 where wi falls below the surface), cos ωo·m (n,) at which F
    is taken, the pdf (n,) sr⁻¹). (Compiled: :func:`spectral.renderer.bsdf_kernel.sample_rough`.)"""
    t, s = tangent_frame(normal)
    wo_l = _local(wo, t, s, normal)
    m = microfacet.sample_visible_normal(wo_l, u1, u2, alpha, alpha)
    wi_l = microfacet.reflect_about(wo_l, m)
    cos_om = np.sum(wo_l * m, axis=-1)
    weight = microfacet.reflection_weight(wi_l, wo_l, alpha, alpha)
    pdf = microfacet.reflection_pdf(wi_l, wo_l, alpha, alpha)
    wi = wi_l[:, :1] * t + wi_l[:, 1:2] * s + wi_l[:, 2:] * normal
    return wi, weight, cos_om, pdf


def rough_factors(normal, wo, wi, alpha) -> tuple[NDArray, NDArray, NDArray]:
    """A rough conductor's lobe towards ``wi`` from the view ``wo`` (n, 3) at GGX roughness
    ``alpha`` (n,): (f·cos θᵢ per unit F, sr⁻¹, D G₂/(4 cos θo) (n,) (0 where either
    direction is below the surface); cos ωo·h, h the half vector, at which F is taken (1
    where the lobe is 0); the pdf of sampling ``wi`` (n,), :func:`sample_rough`'s).
    (Compiled: :func:`spectral.renderer.bsdf_kernel.rough_factors`.)"""
    t, s = tangent_frame(normal)
    wo_l, wi_l = _local(wo, t, s, normal), _local(wi, t, s, normal)
    above = (wi_l[:, 2] > 0) & (wo_l[:, 2] > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        lobe = microfacet.reflection_lobe(wi_l, wo_l, alpha, alpha) * wi_l[:, 2]
        cos_oh = np.sum(wo_l * microfacet.half_vector(wi_l, wo_l), axis=-1)
        pdf = np.where(above, microfacet.reflection_pdf(wi_l, wo_l, alpha, alpha), 0.0)
    return np.where(above, lobe, 0.0), np.where(above, cos_oh, 1.0), pdf


def sample_rough_glass(normal, wo, alpha, u1, u2) -> tuple[NDArray, NDArray]:
    """A rough dielectric's micro-normal: a visible normal drawn from the view ``wo`` (n, 3)
    at GGX roughness ``alpha`` (n,) by two uniform numbers (n,) each, as
    :func:`sample_rough` draws it, in world coordinates. Returns (m (n, 3), cos ωo·m (n,),
    at which the Fresnel reflectance chooses reflection or refraction through m: the
    caller's, with :func:`spectral.optics.reflect` and :func:`spectral.optics.refract`).
    (Compiled: :func:`spectral.renderer.bsdf_kernel.sample_rough_glass`.)"""
    t, s = tangent_frame(normal)
    wo_l = _local(wo, t, s, normal)
    m_l = microfacet.sample_visible_normal(wo_l, u1, u2, alpha, alpha)
    m = m_l[:, :1] * t + m_l[:, 1:2] * s + m_l[:, 2:] * normal
    return m, np.sum(wo_l * m_l, axis=-1)


def rough_glass_weight(normal, wo, wi, alpha, eta, reflected) -> tuple[NDArray, NDArray]:
    """A rough dielectric's sampled direction ``wi`` (n, 3) from the view ``wo``: where
    ``reflected`` (n,), the view reflected about a micro-normal (its lobe on the view's
    side of ``normal``), else refracted through one with ``eta`` (n,) (n(view's side)/n(far
    side); its lobe on the far side). Returns (its weight f·|cos θi|/pdf per unit F or
    1 − F and per unit probability of the branch, G₂/G₁(ωo) (n,); its pdf per unit
    probability of the branch (n,) sr⁻¹: :func:`spectral.renderer.microfacet.reflection_pdf`
    or :func:`~spectral.renderer.microfacet.transmission_pdf`); (0, 0) where the direction
    is not on its branch's lobe (a reflection below the surface, a refraction above it).
    (Compiled: :func:`spectral.renderer.bsdf_kernel.rough_glass_weight`.)"""
    t, s = tangent_frame(normal)
    wo_l, wi_l = _local(wo, t, s, normal), _local(wi, t, s, normal)
    up = np.where(reflected[:, None], wi_l, wi_l * np.array([1.0, 1.0, -1.0]))
    weight = microfacet.reflection_weight(up, wo_l, alpha, alpha)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_t = microfacet.transmission_pdf(wi_l, wo_l, alpha, alpha, eta)
        p_r = microfacet.reflection_pdf(wi_l, wo_l, alpha, alpha)
    pdf = np.where(reflected, p_r, p_t)
    weight = np.where(pdf > 0, weight, 0.0)
    return weight, np.where(pdf > 0, pdf, 0.0)


def rough_glass_factors(normal, wo, wi, alpha, eta) -> tuple[NDArray, NDArray, NDArray]:
    """A rough dielectric's transmission lobe towards ``wi`` on the far side of ``normal``
    from the view ``wo`` (n, 3) at GGX roughness ``alpha`` (n,), ``eta`` (n,) n(view's
    side)/n(far side): (f·|cos θi| per unit 1 − F (n,), sr⁻¹; cos ωo·m, m the generalised
    half vector, at which F is taken (1 where the lobe is 0); the pdf of sampling ``wi``
    per unit probability of refraction (n,), :func:`rough_glass_weight`'s), 0 where no
    micro-normal refracts ``wo`` into ``wi``; the counterpart of :func:`rough_factors`.
    (Compiled: :func:`spectral.renderer.bsdf_kernel.rough_glass_factors`.)"""
    t, s = tangent_frame(normal)
    wo_l, wi_l = _local(wo, t, s, normal), _local(wi, t, s, normal)
    with np.errstate(invalid="ignore", divide="ignore"):
        lobe = microfacet.transmission_lobe(wi_l, wo_l, alpha, alpha, eta) * np.abs(wi_l[:, 2])
        m = microfacet.refraction_half_vector(wi_l, wo_l, eta)
        cos_om = np.sum(wo_l * m, axis=-1)
        pdf = microfacet.transmission_pdf(wi_l, wo_l, alpha, alpha, eta)
    ok = lobe > 0
    return np.where(ok, lobe, 0.0), np.where(ok, cos_om, 1.0), np.where(ok, pdf, 0.0)

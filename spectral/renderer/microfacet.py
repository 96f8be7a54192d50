"""Rough surfaces: the GGX (Trowbridge–Reitz) microfacet distribution with Smith's
masking–shadowing and the sampling of visible normals, the one place of that physics.

Directions are unit vectors in the surface's local frame, the macro normal along +z,
on a trailing axis of length 3, pointing away from the surface (``wo`` towards the viewer,
``wi`` towards the light); every function broadcasts. Roughness α (``ax``, ``ay``: along
the frame's x and y; isotropic when equal) is the GGX width: α → 0 is a mirror, α = 1 very
rough. Quantities: D(m) in sr⁻¹ (per unit projected area of the macro surface:
∫ D(m) (m·n) dω_m = 1); Λ, G₁, G₂ unitless; pdfs in sr⁻¹.

- D(m) = 1 / (π αx αy ((mx/αx)² + (my/αy)² + mz²)²) (Trowbridge & Reitz 1975; Walter et
  al. 2007);
- Λ(ω) = (√(1 + (αx² ωx² + αy² ωy²)/ωz²) − 1)/2, G₁(ω) = 1/(1 + Λ(ω)); the
  height-correlated G₂(ωi, ωo) = 1/(1 + Λ(ωi) + Λ(ωo)) (Heitz 2014);
- the visible normals seen from ωo, D_ωo(m) = G₁(ωo) max(0, ωo·m) D(m) / ωo_z, sampled
  exactly by :func:`sample_visible_normal` (Heitz, "Sampling the GGX Distribution of
  Visible Normals", JCGT 2018, with Dupuy & Benyoub's spherical caps, HPG 2023); the pdf
  of the reflected direction is D_ωo(m) / (4 ωo·m), and its weight f cos θi/pdf per unit F
  is G₂/G₁(ωo) (:func:`reflection_weight`);
- a conductor's or a dielectric's reflection lobe f = F(ωo·m) D(m) G₂ / (4 ωi_z ωo_z)
  (:func:`reflection_lobe`, with F given per band by the caller: the one Fresnel of
  :mod:`spectral.optics`).

- a dielectric's transmission through m, the generalised half vector m ∝ η ωo + ωi
  (:func:`refraction_half_vector`): the pdf D_ωo(m) |ωi·m| / (ωi·m + η ωo·m)² of the
  direction refracted through a visible normal (:func:`transmission_pdf`) and the BTDF per
  unit (1 − F) (:func:`transmission_lobe`, Walter et al. 2007 without its η², as pbrt-v4
  carries importance and as the project's ideal glass), whose sample weight is G₂/G₁ too.

The compiled form, per ray on scalars, is :mod:`spectral.renderer.microfacet_kernel`,
held to this one by tests/test_twins.py; tests/test_microfacet.py holds this one to the
white furnace, a χ² test of the sampler against its pdf, reciprocity and the mirror limit.
pbrt-v4 (``TrowbridgeReitzDistribution``, util/scattering.h) and Mitsuba 3
(``MicrofacetDistribution``, render/microfacet.h) write the same formulas.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..warps import unit_circle

MIN_ROUGHNESS = 1e-4
"""The smallest α the distribution takes (below it D overflows float64 at m = n): a
roughness below it is a mirror, which the integrators treat as ideal specular."""


def _xyz(v: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    v = np.asarray(v, dtype=np.float64)
    return v[..., 0], v[..., 1], v[..., 2]


def distribution(m: ArrayLike, ax: ArrayLike, ay: ArrayLike) -> NDArray[np.float64]:
    """GGX D(m), sr⁻¹, of unit micro-normals ``m`` (0 below the surface, m_z ≤ 0)."""
    mx, my, mz = _xyz(m)
    ax, ay = np.asarray(ax, dtype=np.float64), np.asarray(ay, dtype=np.float64)
    s = (mx / ax) ** 2 + (my / ay) ** 2 + mz * mz
    with np.errstate(divide="ignore", invalid="ignore"):
        d = 1.0 / (np.pi * ax * ay * s * s)
    return np.where(mz > 0, d, 0.0)


def smith_lambda(w: ArrayLike, ax: ArrayLike, ay: ArrayLike) -> NDArray[np.float64]:
    """Smith's Λ(ω) for GGX, unitless (∞ at and below the horizon, ω_z ≤ 0)."""
    wx, wy, wz = _xyz(w)
    ax, ay = np.asarray(ax, dtype=np.float64), np.asarray(ay, dtype=np.float64)
    # a direction a hair above the horizon: tan² overflows to ∞, Λ is ∞ (G₁ = 0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        tan2 = (ax * ax * wx * wx + ay * ay * wy * wy) / (wz * wz)
        lam = 0.5 * (np.sqrt(1.0 + tan2) - 1.0)
    return np.where(wz > 0, lam, np.inf)


def masking(w: ArrayLike, ax: ArrayLike, ay: ArrayLike) -> NDArray[np.float64]:
    """G₁(ω) = 1/(1 + Λ(ω)), the share of the micro-surface seen from ω, unitless."""
    return 1.0 / (1.0 + smith_lambda(w, ax, ay))


def masking_shadowing(
    wi: ArrayLike, wo: ArrayLike, ax: ArrayLike, ay: ArrayLike
) -> NDArray[np.float64]:
    """Height-correlated G₂(ωi, ωo) = 1/(1 + Λ(ωi) + Λ(ωo)), unitless."""
    return 1.0 / (1.0 + smith_lambda(wi, ax, ay) + smith_lambda(wo, ax, ay))


def visible_normal_pdf(
    wo: ArrayLike, m: ArrayLike, ax: ArrayLike, ay: ArrayLike
) -> NDArray[np.float64]:
    """D_ωo(m) = G₁(ωo) max(0, ωo·m) D(m) / ωo_z, sr⁻¹: the density of the normals
    :func:`sample_visible_normal` draws."""
    wo, m = np.asarray(wo, dtype=np.float64), np.asarray(m, dtype=np.float64)
    cos_om = np.maximum(0.0, np.sum(wo * m, axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        pdf = masking(wo, ax, ay) * cos_om * distribution(m, ax, ay) / wo[..., 2]
    return np.where(wo[..., 2] > 0, pdf, 0.0)


def sample_visible_normal(
    wo: ArrayLike, u1: ArrayLike, u2: ArrayLike, ax: ArrayLike, ay: ArrayLike
) -> NDArray[np.float64]:
    """A micro-normal drawn from D_ωo (:func:`visible_normal_pdf`) by two uniform numbers
    in [0, 1), for ``wo`` above the surface: stretch the view to the unit hemisphere's
    configuration, draw the visible hemisphere's normal, unstretch (Heitz 2018). The
    hemisphere's visible normals are drawn as a point c uniform on the spherical cap
    {c_z ≥ −v_z} plus the view v (Dupuy & Benyoub, "Sampling Visible GGX Normals with
    Spherical Caps", HPG 2023), the same distribution as Heitz's projected disk without
    its frame about v: that frame's azimuth is ill-conditioned when v nears the normal
    (rounding in v's x, y turns it at will), so two sides rounding v apart would draw
    different normals; here the sample is a smooth function of v."""
    wx, wy, wz = _xyz(wo)
    ax, ay = np.asarray(ax, dtype=np.float64), np.asarray(ay, dtype=np.float64)
    vx, vy, vz = ax * wx, ay * wy, wz
    norm = np.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = vx / norm, vy / norm, vz / norm
    cos_phi, sin_phi = unit_circle(u2)
    # the cap's z uniform on [−v_z, 1]: z = 1 − w, w = u1 (1 + v_z); sin² = w (2 − w), not
    # 1 − z², which near the pole (z → 1) loses half its digits to one ulp of z; and
    # 2 − w as (1 − u1)(1 + v_z) + (1 − v_z), a sum of two terms ≥ 0, not a difference
    # that cancels where w → 2 (u1 → 1, v_z → 1); h_z = z + v_z as (1 − u1)(1 + v_z), not
    # the sum of a rounded z and v_z, which cancels as u1 → 1
    u1 = np.asarray(u1, dtype=np.float64)
    w = u1 * (1.0 + vz)
    rest = (1.0 - u1) * (1.0 + vz)  # 1 + v_z − w
    sin_t = np.sqrt(np.clip(w * (rest + (1.0 - vz)), 0.0, 1.0))
    hx, hy, hz = sin_t * cos_phi + vx, sin_t * sin_phi + vy, rest
    mx, my, mz = ax * hx, ay * hy, np.maximum(0.0, hz)
    norm = np.sqrt(mx * mx + my * my + mz * mz)
    return np.stack([mx / norm, my / norm, mz / norm], axis=-1)


def reflect_about(wo: ArrayLike, m: ArrayLike) -> NDArray[np.float64]:
    """ωi = 2(ωo·m)m − ωo: the mirror direction of ``wo`` about the micro-normal ``m``."""
    wo, m = np.asarray(wo, dtype=np.float64), np.asarray(m, dtype=np.float64)
    return 2.0 * np.sum(wo * m, axis=-1, keepdims=True) * m - wo


def half_vector(wi: ArrayLike, wo: ArrayLike) -> NDArray[np.float64]:
    """The micro-normal that reflects ``wo`` into ``wi``: (ωi + ωo)/|ωi + ωo|."""
    h = np.asarray(wi, dtype=np.float64) + np.asarray(wo, dtype=np.float64)
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def reflection_pdf(
    wi: ArrayLike, wo: ArrayLike, ax: ArrayLike, ay: ArrayLike
) -> NDArray[np.float64]:
    """The pdf (sr⁻¹) of ``wi`` when a visible normal is sampled from ``wo`` and ``wo``
    reflected about it: D_ωo(m) / (4 ωo·m) with m the half vector."""
    m = half_vector(wi, wo)
    cos_om = np.sum(np.asarray(wo, dtype=np.float64) * m, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        pdf = visible_normal_pdf(wo, m, ax, ay) / (4.0 * cos_om)
    return np.where((cos_om > 0) & (np.asarray(wi)[..., 2] > 0), pdf, 0.0)


def reflection_weight(
    wi: ArrayLike, wo: ArrayLike, ax: ArrayLike, ay: ArrayLike
) -> NDArray[np.float64]:
    """The weight f·ωi_z/pdf(ωi) per unit F of a direction drawn by visible-normal sampling
    from ``wo`` and reflected into ``wi``: G₂(ωi, ωo)/G₁(ωo) = (1 + Λ(ωo))/(1 + Λ(ωi) +
    Λ(ωo)), unitless, in [0, 1]; 0 where either direction is at or below the surface."""
    wi, wo = np.asarray(wi, dtype=np.float64), np.asarray(wo, dtype=np.float64)
    lam_o = smith_lambda(wo, ax, ay)
    with np.errstate(invalid="ignore"):
        g = (1.0 + lam_o) / (1.0 + smith_lambda(wi, ax, ay) + lam_o)
    return np.where((wi[..., 2] > 0) & (wo[..., 2] > 0), g, 0.0)


def reflection_lobe(
    wi: ArrayLike, wo: ArrayLike, ax: ArrayLike, ay: ArrayLike, fresnel: ArrayLike = 1.0
) -> NDArray[np.float64]:
    """The microfacet reflection BRDF f = F D(m) G₂(ωi, ωo) / (4 ωi_z ωo_z), sr⁻¹, with m
    the half vector and ``fresnel`` F(ωo·m) (unitless; broadcast: one per band on a
    trailing axis after the directions' own); 0 where either direction is below."""
    wi, wo = np.asarray(wi, dtype=np.float64), np.asarray(wo, dtype=np.float64)
    m = half_vector(wi, wo)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (
            distribution(m, ax, ay)
            * masking_shadowing(wi, wo, ax, ay)
            / (4.0 * wi[..., 2] * wo[..., 2])
        )
    f = np.where((wi[..., 2] > 0) & (wo[..., 2] > 0), f, 0.0)
    fresnel = np.asarray(fresnel, dtype=np.float64)
    return f if fresnel.ndim == 0 else f[..., None] * fresnel


def refraction_half_vector(wi: ArrayLike, wo: ArrayLike, eta: ArrayLike) -> NDArray[np.float64]:
    """The micro-normal that refracts ``wo`` (above the surface) into ``wi`` (below): the
    generalised half vector η ωo + ωi normalised and turned above the surface (Walter et al.
    2007, eq. 16; pbrt-v4's ωo + η′ωi), ``eta`` = n(ωo's side)/n(ωi's side) (the index the
    path comes from over the one it enters, :func:`spectral.optics.refract`'s η)."""
    wi, wo = np.asarray(wi, dtype=np.float64), np.asarray(wo, dtype=np.float64)
    h = np.asarray(eta, dtype=np.float64)[..., None] * wo + wi
    with np.errstate(divide="ignore", invalid="ignore"):
        h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    return np.where(h[..., 2:] < 0, -h, h)


def _transmission_terms(wi, wo, ax, ay, eta):
    """(m, ωi·m, ωo·m, (ωi·m + η ωo·m)², whether the pair is a refraction through m)."""
    wi, wo = np.asarray(wi, dtype=np.float64), np.asarray(wo, dtype=np.float64)
    m = refraction_half_vector(wi, wo, eta)
    cos_im, cos_om = np.sum(wi * m, axis=-1), np.sum(wo * m, axis=-1)
    denom = (cos_im + np.asarray(eta, dtype=np.float64) * cos_om) ** 2
    ok = (wo[..., 2] > 0) & (wi[..., 2] < 0) & (cos_om > 0) & (cos_im < 0) & (denom > 0)
    return m, cos_im, cos_om, denom, ok


def transmission_pdf(
    wi: ArrayLike, wo: ArrayLike, ax: ArrayLike, ay: ArrayLike, eta: ArrayLike
) -> NDArray[np.float64]:
    """The pdf (sr⁻¹) of ``wi`` (below the surface) when a visible normal m is sampled from
    ``wo`` and ``wo`` refracted through it with ``eta`` (:func:`refraction_half_vector`'s):
    D_ωo(m) |ωi·m| / (ωi·m + η ωo·m)², the visible normals' density times the Jacobian
    dωm/dωi of refraction (Walter et al. 2007, eq. 17); 0 where no m refracts ``wo`` into
    ``wi`` (ωi above the surface, a back-facing micro-normal)."""
    m, cos_im, _, denom, ok = _transmission_terms(wi, wo, ax, ay, eta)
    with np.errstate(divide="ignore", invalid="ignore"):
        pdf = visible_normal_pdf(wo, m, ax, ay) * np.abs(cos_im) / denom
    return np.where(ok, pdf, 0.0)


def transmission_lobe(
    wi: ArrayLike, wo: ArrayLike, ax: ArrayLike, ay: ArrayLike, eta: ArrayLike
) -> NDArray[np.float64]:
    """The microfacet transmission BTDF per unit (1 − F), sr⁻¹, of light from ``wi``
    (below) to ``wo`` (above): |ωi·m||ωo·m| D(m) G₂(ωi, ωo) / (|ωi_z| ωo_z (ωi·m + η ωo·m)²)
    (Walter et al. 2007, eq. 21, without its η² factor, as pbrt-v4's ``DielectricBxDF``
    carries importance: the project's ideal glass scales no radiance by η² either, so the
    α → 0 limit is that glass); G₂ of ωi taken on its own side (Λ is even in ω_z). Its
    sample weight f·|ωi_z|/pdf per unit (1 − F) is G₂/G₁(ωo), as for reflection."""
    wi = np.asarray(wi, dtype=np.float64)
    m, cos_im, cos_om, denom, ok = _transmission_terms(wi, wo, ax, ay, eta)
    up = wi * np.array([1.0, 1.0, -1.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (
            np.abs(cos_im) * cos_om * distribution(m, ax, ay)
            * masking_shadowing(up, wo, ax, ay)
            / (np.abs(wi[..., 2]) * np.asarray(wo)[..., 2] * denom)
        )  # fmt: skip
    return np.where(ok, f, 0.0)

"""The compiled (scalar, per ray) form of :mod:`spectral.renderer.microfacet`: the GGX
distribution, Smith's Λ and masking–shadowing, the visible-normal sampler, the
reflection pdf, the sampler's weight and the reflection lobe (per unit F), in the
reference's arithmetic; local-frame directions as (x, y, z) scalars. Held to the numpy
reference by tests/test_twins.py."""

from __future__ import annotations

import math

from ..backend import DEVICE, njit
from ..warps_kernel import unit_circle


@njit(forceinline=True, **DEVICE)
def distribution(mx, my, mz, ax, ay):
    """GGX D(m), sr⁻¹ (spectral.renderer.microfacet.distribution)."""
    if mz <= 0.0:
        return 0.0
    s = (mx / ax) ** 2 + (my / ay) ** 2 + mz * mz
    return 1.0 / (math.pi * ax * ay * s * s)


@njit(forceinline=True, **DEVICE)
def smith_lambda(wx, wy, wz, ax, ay):
    """Smith's Λ(ω) for GGX; inf at and below the horizon."""
    if wz <= 0.0:
        return math.inf
    tan2 = (ax * ax * wx * wx + ay * ay * wy * wy) / (wz * wz)
    return 0.5 * (math.sqrt(1.0 + tan2) - 1.0)


@njit(forceinline=True, **DEVICE)
def masking(wx, wy, wz, ax, ay):
    """G₁(ω) = 1/(1 + Λ(ω))."""
    return 1.0 / (1.0 + smith_lambda(wx, wy, wz, ax, ay))


@njit(forceinline=True, **DEVICE)
def masking_shadowing(ix, iy, iz, ox, oy, oz, ax, ay):
    """Height-correlated G₂(ωi, ωo) = 1/(1 + Λ(ωi) + Λ(ωo))."""
    return 1.0 / (1.0 + smith_lambda(ix, iy, iz, ax, ay) + smith_lambda(ox, oy, oz, ax, ay))


@njit(forceinline=True, **DEVICE)
def visible_normal_pdf(ox, oy, oz, mx, my, mz, ax, ay):
    """D_ωo(m) = G₁(ωo) max(0, ωo·m) D(m) / ωo_z, sr⁻¹."""
    if oz <= 0.0:
        return 0.0
    cos_om = max(0.0, ox * mx + oy * my + oz * mz)
    return masking(ox, oy, oz, ax, ay) * cos_om * distribution(mx, my, mz, ax, ay) / oz


@njit(forceinline=True, **DEVICE)
def sample_visible_normal(ox, oy, oz, u1, u2, ax, ay):
    """A micro-normal (x, y, z) drawn from D_ωo by two uniforms (Heitz 2018's stretch, the
    visible hemisphere by Dupuy & Benyoub 2023's spherical cap)."""
    vx, vy, vz = ax * ox, ay * oy, oz
    norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = vx / norm, vy / norm, vz / norm
    cos_phi, sin_phi = unit_circle(u2)
    # z = 1 − w, sin² = w (2 − w), 2 − w and z + v_z without cancelling at either pole
    # (microfacet.sample_visible_normal)
    w = u1 * (1.0 + vz)
    rest = (1.0 - u1) * (1.0 + vz)  # 1 + v_z − w
    sin_t = math.sqrt(min(max(w * (rest + (1.0 - vz)), 0.0), 1.0))
    hx, hy, hz = sin_t * cos_phi + vx, sin_t * sin_phi + vy, rest
    mx, my, mz = ax * hx, ay * hy, max(0.0, hz)
    norm = math.sqrt(mx * mx + my * my + mz * mz)
    return mx / norm, my / norm, mz / norm


@njit(forceinline=True, **DEVICE)
def reflection_pdf(ix, iy, iz, ox, oy, oz, ax, ay):
    """The pdf (sr⁻¹) of ωi by visible-normal sampling from ωo and reflection:
    D_ωo(m) / (4 ωo·m), m the half vector."""
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    norm = math.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hy, hz = hx / norm, hy / norm, hz / norm
    cos_om = ox * hx + oy * hy + oz * hz
    if cos_om <= 0.0 or iz <= 0.0:
        return 0.0
    return visible_normal_pdf(ox, oy, oz, hx, hy, hz, ax, ay) / (4.0 * cos_om)


@njit(forceinline=True, **DEVICE)
def reflection_weight(ix, iy, iz, ox, oy, oz, ax, ay):
    """G₂(ωi, ωo)/G₁(ωo) = (1 + Λ(ωo))/(1 + Λ(ωi) + Λ(ωo)): a reflected visible-normal
    sample's f·cos/pdf per unit F; 0 at or below the surface."""
    if iz <= 0.0 or oz <= 0.0:
        return 0.0
    lam_o = smith_lambda(ox, oy, oz, ax, ay)
    return (1.0 + lam_o) / (1.0 + smith_lambda(ix, iy, iz, ax, ay) + lam_o)


@njit(forceinline=True, **DEVICE)
def reflection_lobe(ix, iy, iz, ox, oy, oz, ax, ay):
    """D(m) G₂(ωi, ωo) / (4 ωi_z ωo_z), sr⁻¹, m the half vector: the reflection lobe per
    unit F (spectral.renderer.microfacet.reflection_lobe with fresnel 1); 0 below."""
    if iz <= 0.0 or oz <= 0.0:
        return 0.0
    hx, hy, hz = ix + ox, iy + oy, iz + oz
    norm = math.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hy, hz = hx / norm, hy / norm, hz / norm
    g = masking_shadowing(ix, iy, iz, ox, oy, oz, ax, ay)
    return distribution(hx, hy, hz, ax, ay) * g / (4.0 * iz * oz)


@njit(forceinline=True, **DEVICE)
def _refraction_half(ix, iy, iz, ox, oy, oz, eta):
    """The generalised half vector m of a refraction from ωo (above) into ωi (below) with
    eta, on the normal's side, with ωi·m, ωo·m and (ωi·m + η ωo·m)²; that last 0 where no
    micro-normal refracts ωo into ωi (transmission_pdf's and transmission_lobe's test)."""
    hx, hy, hz = eta * ox + ix, eta * oy + iy, eta * oz + iz
    norm = math.sqrt(hx * hx + hy * hy + hz * hz)
    if not norm > 0.0:
        return 0.0, 0.0, 1.0, 0.0, 0.0, 0.0
    hx, hy, hz = hx / norm, hy / norm, hz / norm
    if hz < 0.0:
        hx, hy, hz = -hx, -hy, -hz
    cos_im = ix * hx + iy * hy + iz * hz
    cos_om = ox * hx + oy * hy + oz * hz
    denom = (cos_im + eta * cos_om) ** 2
    if not (oz > 0.0 and iz < 0.0 and cos_om > 0.0 and cos_im < 0.0 and denom > 0.0):
        denom = 0.0
    return hx, hy, hz, cos_im, cos_om, denom


@njit(forceinline=True, **DEVICE)
def transmission_pdf(ix, iy, iz, ox, oy, oz, ax, ay, eta):
    """The pdf (sr⁻¹) of ωi (below) by visible-normal sampling from ωo and refraction with
    eta (spectral.renderer.microfacet.transmission_pdf): D_ωo(m) |ωi·m| / (ωi·m + η ωo·m)²,
    m the generalised half vector; 0 where no micro-normal refracts ωo into ωi."""
    hx, hy, hz, cos_im, _cos_om, denom = _refraction_half(ix, iy, iz, ox, oy, oz, eta)
    if not denom > 0.0:
        return 0.0
    return visible_normal_pdf(ox, oy, oz, hx, hy, hz, ax, ay) * abs(cos_im) / denom


@njit(forceinline=True, **DEVICE)
def transmission_lobe(ix, iy, iz, ox, oy, oz, ax, ay, eta):
    """The transmission BTDF per unit (1 − F), sr⁻¹, ωi below, ωo above
    (spectral.renderer.microfacet.transmission_lobe): |ωi·m||ωo·m| D(m) G₂ / (|ωi_z| ωo_z
    (ωi·m + η ωo·m)²), m the generalised half vector; 0 where no m refracts ωo into ωi."""
    hx, hy, hz, cos_im, cos_om, denom = _refraction_half(ix, iy, iz, ox, oy, oz, eta)
    if not denom > 0.0:
        return 0.0
    g = masking_shadowing(ix, iy, -iz, ox, oy, oz, ax, ay)
    return abs(cos_im) * cos_om * distribution(hx, hy, hz, ax, ay) * g / (abs(iz) * oz * denom)

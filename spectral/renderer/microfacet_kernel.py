"""The compiled (scalar, per ray) form of :mod:`spectral.renderer.microfacet`: the GGX
distribution, Smith's Λ and masking–shadowing, the visible-normal sampler and the
reflection pdf, in the reference's arithmetic; local-frame directions as (x, y, z)
scalars. Held to the numpy reference by tests/test_twins.py."""

from __future__ import annotations

import math

from ..backend import DEVICE, njit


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
    """A micro-normal (x, y, z) drawn from D_ωo by two uniforms (Heitz 2018)."""
    vx, vy, vz = ax * ox, ay * oy, oz
    norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = vx / norm, vy / norm, vz / norm
    lensq = vx * vx + vy * vy
    if lensq > 0.0:
        inv = 1.0 / math.sqrt(lensq)
        t1x, t1y = -vy * inv, vx * inv
    else:
        t1x, t1y = 1.0, 0.0
    t2x, t2y, t2z = -vz * t1y, vz * t1x, vx * t1y - vy * t1x
    r = math.sqrt(u1)
    phi = 2.0 * math.pi * u2
    p1, p2 = r * math.cos(phi), r * math.sin(phi)
    s = 0.5 * (1.0 + vz)
    p2 = (1.0 - s) * math.sqrt(max(0.0, 1.0 - p1 * p1)) + s * p2
    p3 = math.sqrt(max(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p1 * t1x + p2 * t2x + p3 * vx
    ny = p1 * t1y + p2 * t2y + p3 * vy
    nz = p2 * t2z + p3 * vz
    mx, my, mz = ax * nx, ay * ny, max(0.0, nz)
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

"""Snell and Fresnel, compiled (numba): the one scalar form of :mod:`spectral.optics.fresnel`
per ray, for the compiled kernels (:mod:`spectral.renderer.path_kernel` imports these).

Each function is its numpy twin's formula on scalars, in the kernels' arithmetic order
(tests/test_twins.py holds each to its twin over random directions, indices with total
internal reflection, conductors' n + ik and grazing angles); the conductor's reflectance
is the one exception, its complex equations expanded into real arithmetic (the same
reflectance to 1e-12, and a loop over a material's channels vectorises). Conventions as the numpy
module's: ``d`` the way the ray travels, ``n`` the normal on either side, ``eta = n₁/n₂``.
Kept apart from :mod:`.fresnel` so that importing the numpy reference imports no numba.
"""

from __future__ import annotations

import math

from ..backend import DEVICE, njit


@njit(forceinline=True, **DEVICE)
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@njit(forceinline=True, **DEVICE)
def reflect(dx, dy, dz, nx, ny, nz):
    """d − 2(d·n)n (spectral.optics.reflect)."""
    k = 2.0 * _dot(dx, dy, dz, nx, ny, nz)
    return dx - k * nx, dy - k * ny, dz - k * nz


@njit(forceinline=True, **DEVICE)
def refract(dx, dy, dz, nx, ny, nz, eta):
    """The refracted direction of d at normal n (either side), eta = n₁/n₂; the mirror
    direction under total internal reflection (spectral.optics.refract)."""
    cos_i = -_dot(dx, dy, dz, nx, ny, nz)
    if cos_i < 0:
        nx, ny, nz = -nx, -ny, -nz
    cos_i = abs(cos_i)
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    if sin2_t > 1.0:
        k = 2.0 * cos_i
        return dx + k * nx, dy + k * ny, dz + k * nz
    cos_t = math.sqrt(max(0.0, 1.0 - sin2_t))
    k = eta * cos_i - cos_t
    return eta * dx + k * nx, eta * dy + k * ny, eta * dz + k * nz


@njit(forceinline=True, **DEVICE)
def fresnel_dielectric(cos_i, eta):
    """Unpolarised R at a dielectric interface, eta = n₁/n₂ (spectral.optics.fresnel_dielectric)."""
    cos_i = min(max(abs(cos_i), 0.0), 1.0)
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    if sin2_t > 1.0:
        return 1.0
    cos_t = math.sqrt(max(0.0, 1.0 - sin2_t))
    rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    rs2 = rs * rs if math.isfinite(rs) else 1.0
    rp2 = rp * rp if math.isfinite(rp) else 1.0
    return 0.5 * (rs2 + rp2)


_TINY_SCALE = 2.0**600
"""fresnel_conductor's scale of t₀ and 2nk when both are below 1e-100 (their squares then
stay normal down to the smallest subnormal)."""


@njit(forceinline=True, **DEVICE)
def fresnel_conductor(cos_i, n, k):
    """Unpolarised R of a surface of index n + ik seen from vacuum
    (spectral.optics.fresnel_conductor), in real arithmetic: with a + ib = √(η² − sin²θ)
    (η = n + ik), a² + b² = √(t₀² + 4n²k²), t₀ = n² − k² − sin²θ = (n − 1)(n + 1) − k² + cos²θ,

        Rs = (a² + b² − 2a cos θ + cos²θ) / (a² + b² + 2a cos θ + cos²θ),
        Rp = Rs (cos²θ (a² + b²) − 2a cos θ sin²θ + sin⁴θ)
                / (cos²θ (a² + b²) + 2a cos θ sin²θ + sin⁴θ)

    (the numpy reference's complex Fresnel equations expanded: pbrt-v3's FrConductor).
    Written without branches (each choice a select of two values) so that a loop over a
    material's channels vectorises: 30 times faster than complex square roots and
    quotients. a² + b² is scaled by 2⁶⁰⁰ when t₀ and 2nk are both below 1e-100 (their
    squares would underflow at grazing incidence near η = 1), and a² is 2n²k²/(a² + b² − t₀)
    where t₀ < 0, so that it does not cancel. Full reflection where the quotients are not
    finite (grazing at η = 1), as the reference; the result is kept in [0, 1] (cos θ below
    1e-150, where cos²θ is subnormal, leaves both forms to rounding there)."""
    cos_i = min(max(abs(cos_i), 0.0), 1.0)
    cos2 = cos_i * cos_i
    sin2 = 1.0 - cos2
    t0 = (n - 1.0) * (n + 1.0) - k * k + cos2  # n² − k² − sin²θ, not cancelling near n = 1
    two_nk = 2.0 * n * k
    scale = _TINY_SCALE if max(abs(t0), abs(two_nk)) < 1e-100 else 1.0
    ts, ns = t0 * scale, two_nk * scale
    a2b2 = math.sqrt(ts * ts + ns * ns) / scale
    above = 0.5 * (a2b2 + t0)
    below = 0.5 * two_nk * two_nk / (a2b2 - t0)
    a2 = above if t0 >= 0.0 else below
    t1 = a2b2 + cos2
    t2 = 2.0 * cos_i * math.sqrt(a2)
    d1 = t1 + t2
    rs = (t1 - t2) / d1 if d1 > 0.0 else 1.0
    t3 = cos2 * a2b2 + sin2 * sin2
    t4 = t2 * sin2
    d2 = t3 + t4
    rp = rs * (t3 - t4) / d2 if d2 > 0.0 else 1.0
    r = 0.5 * (rs + rp)
    r = r if r - r == 0.0 else 1.0  # finite (NaN and ±inf give NaN): as math.isfinite
    return min(max(r, 0.0), 1.0)

"""Snell and Fresnel, compiled (numba): the one scalar form of :mod:`spectral.optics.fresnel`
per ray, for the compiled kernels (:mod:`spectral.renderer.path_kernel` imports these).

Each function is its numpy twin's formula on scalars, in the kernels' arithmetic order
(tests/test_twins.py holds each to its twin over random directions, indices with total
internal reflection, conductors' n + ik and grazing angles). Conventions as the numpy
module's: ``d`` the way the ray travels, ``n`` the normal on either side, ``eta = n₁/n₂``.
Kept apart from :mod:`.fresnel` so that importing the numpy reference imports no numba.
"""

from __future__ import annotations

import math

import numpy as np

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


@njit(forceinline=True, **DEVICE)
def fresnel_conductor(cos_i, n, k):
    """Unpolarised R of a surface of index n + ik seen from vacuum
    (spectral.optics.fresnel_conductor)."""
    cos_i = min(max(abs(cos_i), 0.0), 1.0)
    eta = complex(n, k)
    cos_t = np.sqrt(1.0 - (1.0 - cos_i * cos_i) / (eta * eta))
    below_s, below_p = cos_i + eta * cos_t, eta * cos_i + cos_t
    if below_s == 0 or below_p == 0:  # grazing at η = 1: numba's complex x/0 raises
        return 1.0  # numpy's 0/0 (or x/0) is not finite, so its R is 1
    rs = (cos_i - eta * cos_t) / below_s
    rp = (eta * cos_i - cos_t) / below_p
    r = 0.5 * (abs(rs) ** 2 + abs(rp) ** 2)
    return r if math.isfinite(r) else 1.0

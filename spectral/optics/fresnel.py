"""Reflection and refraction at a smooth surface: the one place Snell's law and Fresnel's
equations live.

Conventions (all functions broadcast, so one call covers rays × wavelength bands):

- Directions are unit 3-vectors on a trailing axis of length 3: ``d`` is the way the
  incident ray travels (towards the surface), ``n`` the surface normal, on either side.
- ``eta = n₁/n₂`` is the index of the medium the ray comes from over the index of the
  medium it enters (entering glass from air: 1/1.5; leaving it: 1.5). ``eta`` broadcasts
  against the directions' shape without their last axis: for one index per band, give
  directions of shape (rays, 1, 3) and ``eta`` of shape (bands,).
- Angles are radians; ``cos_i`` is the cosine of the angle of incidence (to the normal),
  its sign ignored (``eta`` already says which side the ray comes from).
- Reflectances R are the unpolarised power reflectance (the mean of the s and p terms);
  the transmitted share of power is T = 1 − R (no absorption at the interface).

The inputs are not checked here (these run per ray); :mod:`.ior` checks the indices.
These are the reference. Their one compiled form, per ray on scalars, is
:mod:`spectral.optics.fresnel_kernel` (reflect, refract, both Fresnel reflectances; the
path kernel's), held to these function by function by tests/test_twins.py (the
conductor's compiled form is the real-valued expansion of the complex equations below,
without branches, so that a loop over the channels vectorises); importing this module
imports no numba.
References for the same formulas: pbrt-v4 ``util/scattering.h`` (Reflect, Refract,
FrDielectric, FrComplex) and Mitsuba 3 ``render/fresnel.h``, which write the relative
index the other way up (n₂/n₁).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError


def reflect(d: ArrayLike, n: ArrayLike) -> NDArray[np.float64]:
    """Mirror direction of ``d`` about the normal ``n`` (either side): d − 2(d·n)n."""
    d, n = np.asarray(d, dtype=np.float64), np.asarray(n, dtype=np.float64)
    return d - 2.0 * np.sum(d * n, axis=-1, keepdims=True) * n


def _cos_transmitted(
    cos_i: NDArray[np.float64], eta: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """(cos θ₂, total internal reflection mask) by Snell's law n₁ sin θ₁ = n₂ sin θ₂, with
    ``cos_i`` = cos θ₁ ≥ 0 and ``eta`` = n₁/n₂; cos θ₂ is 0 where light cannot enter."""
    eta = np.asarray(eta, dtype=np.float64)
    sin2_t = eta * eta * (1.0 - cos_i * cos_i)
    tir = sin2_t > 1.0
    return np.sqrt(np.maximum(0.0, 1.0 - sin2_t)), tir


def refract(
    d: ArrayLike, n: ArrayLike, eta: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """(refracted direction, total internal reflection mask) of the unit direction ``d`` at
    a surface of unit normal ``n`` (either side), ``eta = n₁/n₂`` (see the module notes).

    Vector form of Snell's law: with the normal turned to face the incident ray and
    cos θ₁ = −d·n, t = η d + (η cos θ₁ − cos θ₂) n. t is a unit vector in the plane of ``d``
    and ``n``, on the far side, and its component along the surface is η times ``d``'s
    (n₁ sin θ₁ = n₂ sin θ₂). Where sin θ₂ would exceed 1 the light is totally reflected:
    the mask is True and the direction given there is the mirror direction."""
    d, n = np.asarray(d, dtype=np.float64), np.asarray(n, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    cos_i = -np.sum(d * n, axis=-1)
    facing = np.where((cos_i < 0)[..., None], -n, n)  # the normal on the incident side
    cos_i = np.abs(cos_i)
    cos_t, tir = _cos_transmitted(cos_i, eta)
    transmitted = eta[..., None] * d + (eta * cos_i - cos_t)[..., None] * facing
    if tir.any():
        mirrored = d + 2.0 * cos_i[..., None] * facing
        transmitted = np.where(tir[..., None], mirrored, transmitted)
    return transmitted, tir


def fresnel_dielectric_sp(
    cos_i: ArrayLike, eta: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(Rs, Rp): power reflectance of s- (perpendicular) and p- (parallel) polarised light
    at a dielectric interface, ``eta = n₁/n₂``; both are 1 under total internal reflection.

    Rs = ((n₁cos θ₁ − n₂cos θ₂)/(n₁cos θ₁ + n₂cos θ₂))²,
    Rp = ((n₂cos θ₁ − n₁cos θ₂)/(n₂cos θ₁ + n₁cos θ₂))² (0 at Brewster's angle)."""
    cos_i = np.clip(np.abs(np.asarray(cos_i, dtype=np.float64)), 0.0, 1.0)
    eta = np.asarray(eta, dtype=np.float64)
    cos_t, tir = _cos_transmitted(cos_i, eta)
    with np.errstate(invalid="ignore", divide="ignore"):  # 0/0 only at grazing incidence
        rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
        rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    # Grazing incidence with eta = 1 gives 0/0; its limit, like TIR, is full reflection.
    rs2 = np.where(tir | ~np.isfinite(rs), 1.0, rs * rs)
    rp2 = np.where(tir | ~np.isfinite(rp), 1.0, rp * rp)
    return rs2, rp2


def fresnel_dielectric(cos_i: ArrayLike, eta: ArrayLike) -> NDArray[np.float64]:
    """Unpolarised power reflectance R = (Rs + Rp)/2 at a dielectric interface, ``eta =
    n₁/n₂`` (1 under total internal reflection); the transmitted share is T = 1 − R."""
    rs, rp = fresnel_dielectric_sp(cos_i, eta)
    return 0.5 * (rs + rp)


def fresnel_conductor(
    cos_i: ArrayLike, n: ArrayLike, k: ArrayLike, n_outside: ArrayLike = 1.0
) -> NDArray[np.float64]:
    """Unpolarised power reflectance of a surface of complex index n + ik (k ≥ 0; a metal's
    tabulated n, k) seen from a medium of real index ``n_outside`` (1: vacuum or air).

    Exact Fresnel equations with the complex relative index η = (n + ik)/n_outside:
    cos θ₂ = √(1 − sin²θ₁/η²) (complex), rs = (cos θ₁ − η cos θ₂)/(cos θ₁ + η cos θ₂),
    rp = (η cos θ₁ − cos θ₂)/(η cos θ₁ + cos θ₂), R = (|rs|² + |rp|²)/2. It is
    ((n − 1)² + k²)/((n + 1)² + k²) at normal incidence, tends to 1 at grazing incidence,
    and equals :func:`fresnel_dielectric` (with eta = n_outside/n) when k = 0."""
    cos_i = np.clip(np.abs(np.asarray(cos_i, dtype=np.float64)), 0.0, 1.0)
    eta = (np.asarray(n, dtype=np.float64) + 1j * np.asarray(k, dtype=np.float64)) / (
        np.asarray(n_outside, dtype=np.float64)
    )
    # 0/0 at grazing incidence with η = 1, and |η| so small (a table's n, k ≈ 1e-300) that
    # η² underflows: both limits are full reflection. cos²θ₂ = (η² − 1 + cos²θ₁)/η², with
    # η² − 1 = (η − 1)(η + 1): near η = 1 and grazing incidence, 1 − sin²θ₁/η² would lose
    # the digits of cos²θ₁ to cancellation.
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        cos_t = np.sqrt(((eta - 1.0) * (eta + 1.0) + cos_i * cos_i) / (eta * eta))
        rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
        rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
        r = 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)
    return np.where(np.isfinite(r), r, 1.0)


def normal_reflectance(n: ArrayLike, k: ArrayLike = 0.0) -> NDArray[np.float64]:
    """Reflectance at normal incidence of a surface of index n + ik (relative to the
    outside medium): ((n − 1)² + k²)/((n + 1)² + k²); ((n − 1)/(n + 1))² for a dielectric."""
    n, k = np.asarray(n, dtype=np.float64), np.asarray(k, dtype=np.float64)
    return ((n - 1.0) ** 2 + k * k) / ((n + 1.0) ** 2 + k * k)


def _indices(n1: ArrayLike, n2: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n1, n2 = np.asarray(n1, dtype=np.float64), np.asarray(n2, dtype=np.float64)
    for name, value in (("n1", n1), ("n2", n2)):
        if not np.all(np.isfinite(value) & (value > 0)):
            raise SpectralError(f"{name}: a refractive index must be a finite number above 0")
    return n1, n2


def critical_angle(n1: ArrayLike, n2: ArrayLike) -> NDArray[np.float64]:
    """Angle of incidence (radians) beyond which light going from index ``n1`` towards
    ``n2`` is totally reflected: arcsin(n₂/n₁); NaN where n₁ ≤ n₂ (no such angle)."""
    n1, n2 = _indices(n1, n2)
    with np.errstate(invalid="ignore"):
        return np.where(n1 > n2, np.arcsin(np.minimum(n2 / n1, 1.0)), np.nan)


def brewster_angle(n1: ArrayLike, n2: ArrayLike) -> NDArray[np.float64]:
    """Brewster's angle (radians) from index ``n1`` towards ``n2``: arctan(n₂/n₁), where
    p-polarised light is not reflected at all (Rp = 0)."""
    n1, n2 = _indices(n1, n2)
    return np.arctan(n2 / n1)

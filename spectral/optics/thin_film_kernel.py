"""The compiled (scalar, per ray) form of :mod:`spectral.optics.thin_film`: one film's
unpolarised reflectance, in the same arithmetic (complex cosines by Snell's law, the
interfaces' Fresnel amplitudes, Airy's sum). Held to the numpy reference by
tests/test_twins.py."""

from __future__ import annotations

import cmath
import math

from ..backend import DEVICE, njit

_TINY = 1e-150  # spectral.optics.thin_film.GRAZING: a denominator's square underflows


@njit(forceinline=True, **DEVICE)
def _amplitudes(na, ca, nb, cb):
    """Fresnel amplitude reflection coefficients (s, p) from medium a into medium b."""
    rs = (na * ca - nb * cb) / (na * ca + nb * cb)
    rp = (nb * ca - na * cb) / (nb * ca + na * cb)
    return rs, rp


@njit(forceinline=True, **DEVICE)
def thin_film_reflectance(cos_i, wavelength_nm, thickness_nm, n_film, n_sub, k_sub, n_out):
    """Unpolarised power reflectance of a film of index ``n_film`` (real) and thickness
    ``thickness_nm`` on a substrate n_sub + i·k_sub, seen from a medium of index ``n_out``
    at ``cos_i``, for vacuum wavelength ``wavelength_nm``
    (spectral.optics.thin_film.thin_film_reflectance)."""
    cos_0 = min(max(abs(cos_i), 0.0), 1.0)
    if cos_0 == 0.0:
        return 1.0  # grazing: every interface reflects fully, as the numpy reference says
    n0, n1, n2 = complex(n_out, 0.0), complex(n_film, 0.0), complex(n_sub, k_sub)
    sin_0 = math.sqrt(1.0 - cos_0 * cos_0)
    s1, s2 = n0 * sin_0 / n1, n0 * sin_0 / n2
    cos_1, cos_2 = cmath.sqrt(1.0 - s1 * s1), cmath.sqrt(1.0 - s2 * s2)
    c0 = complex(cos_0, 0.0)
    # Grazing between (nearly) equal indices: a denominator is 0, or so small that numba's
    # complex division (through |b|²) underflows and raises; the limit there is full
    # reflection, as the numpy reference's (its r₀₁ is 1, so R is 1).
    for below in (n0 * c0 + n1 * cos_1, n1 * c0 + n0 * cos_1,
                  n1 * cos_1 + n2 * cos_2, n2 * cos_1 + n1 * cos_2):  # fmt: skip
        if abs(below) < _TINY:
            return 1.0
    r01s, r01p = _amplitudes(n0, c0, n1, cos_1)
    r12s, r12p = _amplitudes(n1, cos_1, n2, cos_2)
    delta = 2.0 * math.pi * n1 * thickness_nm * cos_1 / wavelength_nm
    phase = cmath.exp(2j * delta)
    below_s, below_p = 1.0 + r01s * r12s * phase, 1.0 + r01p * r12p * phase
    if abs(below_s) < _TINY or abs(below_p) < _TINY:
        return 1.0  # both faces reflect fully (|r₀₁| = |r₁₂| = 1): so does the film
    rs = (r01s + r12s * phase) / below_s
    rp = (r01p + r12p * phase) / below_p
    return 0.5 * (abs(rs) ** 2 + abs(rp) ** 2)

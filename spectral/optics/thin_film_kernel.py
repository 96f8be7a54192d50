"""The compiled (scalar, per ray) form of :mod:`spectral.optics.thin_film`: one film's
unpolarised reflectance, by the same equations (complex cosines by Snell's law, the
interfaces' Fresnel amplitudes, Airy's sum) written out in real arithmetic, each complex
number as its real and imaginary parts: numba's complex type goes through library calls
and guarded divisions that keep a per-band loop from vectorising. Every branch is a choice
between two computed values (a select), and the phase factor's cosine and sine come from
:func:`sin_cos` (arithmetic, no library call; the exponential of an evanescent wave, beyond
the film's critical angle only, is the one call left), so that a loop over a material's
bands compiles to vector instructions (AVX2 or AVX-512, as the CPU has;
scripts/bench_film.py prints the time per band). Held to the numpy reference by
tests/test_twins.py."""

from __future__ import annotations

import math

from ..backend import DEVICE, njit
from ..warps_kernel import quarter_sin_cos

_TINY = 1e-150  # spectral.optics.thin_film.GRAZING: a denominator's square underflows
_TINY2 = _TINY * _TINY  # |z|² below it: |z| below _TINY

# sin and cos by Cody and Waite's reduction modulo π/2 (π/2 in three parts, the first two
# of 33 bits, so that their products with a quotient below 2²⁰ are exact) and the minimax
# polynomials on [−π/4, π/4] of fdlibm's __kernel_sin and __kernel_cos (Sun Microsystems,
# 1993; spectral.warps_kernel.quarter_sin_cos): within 2 ulp of libm's for |x| < 1.6·10⁶
# (tests/test_twins.py), beyond every film phase 4π n d / λ the loader admits (d ≤ 1 mm)
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624879595063154e-21


@njit(forceinline=True, **DEVICE)
def sin_cos(x):
    """(sin x, cos x) of x in radians, |x| < 1.6·10⁶, in arithmetic and selects only (a
    loop calling it vectorises where one calling math.sin would not)."""
    q = math.floor(x * (2.0 / math.pi) + 0.5)  # x = q·π/2 + r, |r| ≤ π/4
    r = ((x - q * _PIO2_1) - q * _PIO2_2) - q * _PIO2_3
    s, c = quarter_sin_cos(r)
    quadrant = q - 4.0 * math.floor(0.25 * q)  # 0, 1, 2 or 3
    odd = quadrant == 1.0 or quadrant == 3.0
    sin_x, cos_x = (c if odd else s), (s if odd else c)
    sin_x = -sin_x if quadrant >= 2.0 else sin_x
    cos_x = -cos_x if (quadrant == 1.0 or quadrant == 2.0) else cos_x
    return sin_x, cos_x


@njit(forceinline=True, **DEVICE)
def _sqrt(x, y):
    """The principal square root of x + iy, as (real, imaginary) (cmath.sqrt's branch: the
    imaginary part takes y's sign, −0 included). The larger part from √((|z| + |x|)/2), the
    other as y over twice it, so neither cancels (|z| − |x| would, for |y| ≪ |x|)."""
    larger = math.sqrt(0.5 * (math.sqrt(x * x + y * y) + abs(x)))
    other = 0.5 * y / max(larger, _TINY)
    right = x >= 0.0
    return (larger if right else abs(other)), (other if right else math.copysign(larger, y))


@njit(forceinline=True, **DEVICE)
def _over(a, br, bi):
    """The real a over br + i·bi by Smith's division, as numpy divides complex numbers (so
    that sin θ₂, whose square is subtracted from 1 near grazing, rounds as the reference's)."""
    wide = abs(br) >= abs(bi)  # both branches' values, then the choice (a select)
    major, minor = (br, bi) if wide else (bi, br)
    ratio = minor / major
    below = major + minor * ratio
    whole, part = a / below, a * ratio / below
    return (whole if wide else part), (-part if wide else -whole)


@njit(forceinline=True, **DEVICE)
def _ratio(ar, ai, br, bi):
    """(a / b) as (real, imaginary), and |b|²."""
    size = br * br + bi * bi
    scale = 1.0 / max(size, _TINY2)
    return (ar * br + ai * bi) * scale, (ai * br - ar * bi) * scale, size


@njit(forceinline=True, **DEVICE)
def _amplitudes(na, car, cai, nbr, nbi, cbr, cbi):
    """Fresnel amplitude reflection coefficients (s, p) from medium a (real index na,
    complex cosine ca) into medium b (complex index nb, cosine cb), each (real, imaginary),
    and the smaller of the two denominators' |·|²."""
    ar, ai = na * car, na * cai  # na·ca
    br, bi = nbr * cbr - nbi * cbi, nbr * cbi + nbi * cbr  # nb·cb
    rsr, rsi, ds = _ratio(ar - br, ai - bi, ar + br, ai + bi)
    cr, ci = nbr * car - nbi * cai, nbr * cai + nbi * car  # nb·ca
    dr, di = na * cbr, na * cbi  # na·cb
    rpr, rpi, dp = _ratio(cr - dr, ci - di, cr + dr, ci + di)
    return rsr, rsi, rpr, rpi, min(ds, dp)


@njit(forceinline=True, **DEVICE)
def _airy(r01r, r01i, r12r, r12i, er, ei):
    """|r|² of Airy's sum r = (r₀₁ + r₁₂ e) / (1 + r₀₁ r₁₂ e) (e the round trip's phase
    factor), and the denominator's |·|²."""
    tr, ti = r12r * er - r12i * ei, r12r * ei + r12i * er  # r₁₂ e
    nr, ni = r01r + tr, r01i + ti
    dr, di = 1.0 + r01r * tr - r01i * ti, r01r * ti + r01i * tr
    below = dr * dr + di * di
    return (nr * nr + ni * ni) / max(below, _TINY2), below


@njit(forceinline=True, **DEVICE)
def thin_film_reflectance(cos_i, wavelength_nm, thickness_nm, n_film, n_sub, k_sub, n_out):
    """Unpolarised power reflectance of a film of index ``n_film`` (real) and thickness
    ``thickness_nm`` on a substrate n_sub + i·k_sub, seen from a medium of index ``n_out``
    at ``cos_i``, for vacuum wavelength ``wavelength_nm``
    (spectral.optics.thin_film.thin_film_reflectance)."""
    cos_0 = min(max(abs(cos_i), 0.0), 1.0)
    sin_0 = math.sqrt(1.0 - cos_0 * cos_0)
    # Snell's law: sin θ₁ = n₀ sin θ₀ / n₁ (real), sin θ₂ = n₀ sin θ₀ / n₂ (complex).
    s1 = n_out * sin_0 / n_film
    c1sq = 1.0 - s1 * s1  # real: cos θ₁ is real, or imaginary beyond the critical angle
    c1r, c1i = math.sqrt(max(c1sq, 0.0)), math.sqrt(max(-c1sq, 0.0))
    s2r, s2i = _over(n_out * sin_0, n_sub, k_sub)
    c2r, c2i = _sqrt(1.0 - (s2r * s2r - s2i * s2i), -2.0 * s2r * s2i)
    r01sr, r01si, r01pr, r01pi, below01 = _amplitudes(n_out, cos_0, 0.0, n_film, 0.0, c1r, c1i)
    r12sr, r12si, r12pr, r12pi, below12 = _amplitudes(n_film, c1r, c1i, n_sub, k_sub, c2r, c2i)
    # The round trip's phase factor e = exp(2iδ), δ = 2π n₁ d cos θ₁ / λ (complex).
    k = 2.0 * math.pi * n_film * thickness_nm / wavelength_nm
    grow = math.exp(-2.0 * k * c1i) if c1i != 0.0 else 1.0  # evanescent only beyond θc
    sin_phase, cos_phase = sin_cos(2.0 * k * c1r)
    er, ei = grow * cos_phase, grow * sin_phase
    rs2, below_s = _airy(r01sr, r01si, r12sr, r12si, er, ei)
    rp2, below_p = _airy(r01pr, r01pi, r12pr, r12pi, er, ei)
    # Grazing, or grazing between (nearly) equal indices: a denominator vanishes, and the
    # limit is full reflection, as the numpy reference's.
    vanished = min(min(below01, below12), min(below_s, below_p)) < _TINY2
    return 1.0 if (cos_0 == 0.0 or vanished) else 0.5 * (rs2 + rp2)

"""The BSDF, compiled (numba): the one scalar form of :mod:`spectral.renderer.bsdf` (the
Phong BSDF's evaluation, sampling and pdf, a rough conductor's visible-normal sample and
lobe in the normal's frame, the power heuristic) and of the classic flavour's factors of
:func:`spectral.renderer.phong.geometric_factors`, per ray, for the compiled kernels (the
direct integrator's tiles, :mod:`spectral.renderer.direct_kernel`, and the path kernel,
:mod:`spectral.renderer.path_kernel`, import these).

Each function is its numpy twin's formula on scalars, in the kernels' arithmetic order
(tests/test_twins.py holds each to its twin). Directions are unit 3-vectors given as
three scalars; ``n`` faces the side the light comes from; ``r`` is the lobe's axis, the
mirror of the view r = 2(n·wo)n − wo (:func:`spectral.optics.fresnel_kernel.reflect` of
the incoming ray's direction −wo). Kept apart from :mod:`.bsdf` so that importing the
numpy reference imports no numba.
"""

from __future__ import annotations

import math

from ..backend import DEVICE, njit
from ..warps_kernel import unit_circle
from .microfacet_kernel import (
    reflection_lobe,
    reflection_pdf,
    reflection_weight,
    sample_visible_normal,
    transmission_lobe,
    transmission_pdf,
)

_PI = math.pi


@njit(forceinline=True, **DEVICE)
def _dot(ax, ay, az, bx, by, bz):
    return ax * bx + ay * by + az * bz


@njit(forceinline=True, **DEVICE)
def tangent_frame(ax, ay, az):
    """(t, s): two unit vectors making a right-handed orthonormal frame with the unit axis
    (spectral.renderer.bsdf.tangent_frame: Duff et al. 2017, branchless)."""
    sign = 1.0 if az >= 0 else -1.0
    a = -1.0 / (sign + az)
    b = ax * ay * a
    return 1.0 + sign * ax * ax * a, sign * b, -sign * ax, b, sign + ay * ay * a, -ay


@njit(forceinline=True, **DEVICE)
def about(ax, ay, az, cos_t, u):
    """A unit direction at polar angle arccos(cos_t), azimuth 2πu about the axis
    (spectral.renderer.bsdf._about)."""
    tx, ty, tz, sx, sy, sz = tangent_frame(ax, ay, az)
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    cos_phi, sin_phi = unit_circle(u)
    c, s = sin_t * cos_phi, sin_t * sin_phi
    return c * tx + s * sx + cos_t * ax, c * ty + s * sy + cos_t * ay, c * tz + s * sz + cos_t * az


@njit(forceinline=True, **DEVICE)
def sample_cosine(nx, ny, nz, u1, u2):
    """A cosine-weighted direction about n from uniform numbers u1, u2
    (spectral.renderer.bsdf.sample_cosine)."""
    return about(nx, ny, nz, math.sqrt(1.0 - u1), u2)


@njit(forceinline=True, **DEVICE)
def sample_lobe(ax, ay, az, exponent, u1, u2):
    """A direction about the axis of density (p+1)/(2π)·cos^p α, p = ``exponent``
    (spectral.renderer.bsdf.sample_lobe)."""
    return about(ax, ay, az, u1 ** (1.0 / (exponent + 1.0)), u2)


@njit(forceinline=True, **DEVICE)
def phong_factors(nx, ny, nz, rx, ry, rz, wx, wy, wz, exponent, has_lobe):
    """f·cos θᵢ per unit kd and per unit ks (sr⁻¹) for the lobe axis r = the mirror of the
    view (spectral.renderer.bsdf.phong_factors); the lobe's 0 when the material has none
    (``has_lobe`` False: ks is 0 in every channel, so its term is skipped, as numpy does)."""
    cos_i = _dot(nx, ny, nz, wx, wy, wz)
    above = cos_i > 0
    cos_i = cos_i if above else 0.0
    if not has_lobe:
        return cos_i / _PI, 0.0
    cos_a = max(_dot(rx, ry, rz, wx, wy, wz), 0.0)
    lobe = cos_a**exponent if above else 0.0
    return cos_i / _PI, lobe * cos_i * (exponent + 2.0) / (2.0 * _PI)


@njit(forceinline=True, **DEVICE)
def phong_pdf(nx, ny, nz, rx, ry, rz, wx, wy, wz, exponent, p_diffuse, p_lobe):
    """Density (sr⁻¹) of sampling w (spectral.renderer.bsdf.phong_pdf)."""
    cos_i = max(_dot(nx, ny, nz, wx, wy, wz), 0.0)
    if p_lobe == 0.0:  # 0 · a finite lobe: the diffuse part alone, bit for bit
        return p_diffuse * cos_i / _PI + 0.0
    cos_a = max(_dot(rx, ry, rz, wx, wy, wz), 0.0)
    return p_diffuse * cos_i / _PI + p_lobe * (exponent + 1.0) / (2.0 * _PI) * cos_a**exponent


@njit(forceinline=True, **DEVICE)
def sample_rough(nx, ny, nz, ox, oy, oz, alpha, u1, u2):
    """A rough conductor's sampled direction (spectral.renderer.bsdf.sample_rough):
    (wi x, y, z, the weight G₂/G₁(ωo) per unit F, cos ωo·m, the pdf)."""
    tx, ty, tz, sx, sy, sz = tangent_frame(nx, ny, nz)
    lx, ly, lz = (
        _dot(ox, oy, oz, tx, ty, tz),
        _dot(ox, oy, oz, sx, sy, sz),
        _dot(ox, oy, oz, nx, ny, nz),
    )
    mx, my, mz = sample_visible_normal(lx, ly, lz, u1, u2, alpha, alpha)
    cos_om = lx * mx + ly * my + lz * mz
    ix, iy, iz = 2.0 * cos_om * mx - lx, 2.0 * cos_om * my - ly, 2.0 * cos_om * mz - lz
    weight = reflection_weight(ix, iy, iz, lx, ly, lz, alpha, alpha)
    pdf = reflection_pdf(ix, iy, iz, lx, ly, lz, alpha, alpha)
    return (
        ix * tx + iy * sx + iz * nx, ix * ty + iy * sy + iz * ny, ix * tz + iy * sz + iz * nz,
        weight, cos_om, pdf,
    )  # fmt: skip


@njit(forceinline=True, **DEVICE)
def _local_pair(nx, ny, nz, ox, oy, oz, wx, wy, wz):
    """The view o and the direction w in the tangent frame of the normal n (x, y along its
    tangents, z along n), as bsdf._local puts them."""
    tx, ty, tz, sx, sy, sz = tangent_frame(nx, ny, nz)
    return (
        _dot(ox, oy, oz, tx, ty, tz), _dot(ox, oy, oz, sx, sy, sz), _dot(ox, oy, oz, nx, ny, nz),
        _dot(wx, wy, wz, tx, ty, tz), _dot(wx, wy, wz, sx, sy, sz), _dot(wx, wy, wz, nx, ny, nz),
    )  # fmt: skip


@njit(forceinline=True, **DEVICE)
def rough_factors(nx, ny, nz, ox, oy, oz, wx, wy, wz, alpha):
    """A rough conductor's lobe towards w (spectral.renderer.bsdf.rough_factors): (f·cos θᵢ
    per unit F, cos ωo·h, the pdf); (0, 1, 0) where either direction is below."""
    lx, ly, lz, ix, iy, iz = _local_pair(nx, ny, nz, ox, oy, oz, wx, wy, wz)
    if not (iz > 0.0 and lz > 0.0):
        return 0.0, 1.0, 0.0
    hx, hy, hz = ix + lx, iy + ly, iz + lz
    norm = math.sqrt(hx * hx + hy * hy + hz * hz)
    cos_oh = lx * (hx / norm) + ly * (hy / norm) + lz * (hz / norm)
    lobe = reflection_lobe(ix, iy, iz, lx, ly, lz, alpha, alpha) * iz
    return lobe, cos_oh, reflection_pdf(ix, iy, iz, lx, ly, lz, alpha, alpha)


@njit(forceinline=True, **DEVICE)
def power_heuristic(pdf_a, pdf_b):
    """Veach's power heuristic (spectral.renderer.bsdf.power_heuristic)."""
    a2, b2 = pdf_a * pdf_a, pdf_b * pdf_b
    w = a2 / (a2 + b2)
    if math.isfinite(w):
        return w
    return 1.0 if math.isinf(pdf_a) else 0.0


@njit(forceinline=True, **DEVICE)
def classic_factors(nx, ny, nz, vx, vy, vz, lx, ly, lz, exponent, has_lobe):
    """The classic flavour's (diffuse, specular) factors max(0, n·l) and max(0, e·r)^p
    towards the unit direction l for the viewer at e = v, r = 2(n·l)n − l (the classic
    branch of spectral.renderer.phong.geometric_factors, e·r = 2(n·l)(n·e) − l·e without
    forming r); the specular 0 below the surface and without ``has_lobe`` (every ks 0)."""
    cos_t = _dot(nx, ny, nz, lx, ly, lz)
    lit = cos_t > 0
    if not lit:
        cos_t = 0.0
    sv = 0.0
    if has_lobe and lit:
        n_dot_e = _dot(nx, ny, nz, vx, vy, vz)
        e_dot_r = 2.0 * cos_t * n_dot_e - _dot(vx, vy, vz, lx, ly, lz)
        sv = max(e_dot_r, 0.0) ** exponent
    return cos_t, sv


@njit(forceinline=True, **DEVICE)
def sample_rough_glass(nx, ny, nz, ox, oy, oz, alpha, u1, u2):
    """A rough dielectric's visible micro-normal (spectral.renderer.bsdf.sample_rough_glass):
    (m x, y, z in world coordinates, cos ωo·m)."""
    tx, ty, tz, sx, sy, sz = tangent_frame(nx, ny, nz)
    lx, ly, lz = (
        _dot(ox, oy, oz, tx, ty, tz),
        _dot(ox, oy, oz, sx, sy, sz),
        _dot(ox, oy, oz, nx, ny, nz),
    )
    mx, my, mz = sample_visible_normal(lx, ly, lz, u1, u2, alpha, alpha)
    return (
        mx * tx + my * sx + mz * nx, mx * ty + my * sy + mz * ny, mx * tz + my * sz + mz * nz,
        lx * mx + ly * my + lz * mz,
    )  # fmt: skip


@njit(forceinline=True, **DEVICE)
def rough_glass_weight(nx, ny, nz, ox, oy, oz, wx, wy, wz, alpha, eta, reflected):
    """A rough dielectric's sampled direction's (weight G₂/G₁(ωo), pdf) per unit F or
    1 − F and per unit branch probability, reflected or refracted
    (spectral.renderer.bsdf.rough_glass_weight); (0, 0) off its branch's lobe."""
    lx, ly, lz, ix, iy, iz = _local_pair(nx, ny, nz, ox, oy, oz, wx, wy, wz)
    if reflected:
        pdf = reflection_pdf(ix, iy, iz, lx, ly, lz, alpha, alpha)
        weight = reflection_weight(ix, iy, iz, lx, ly, lz, alpha, alpha)
    else:
        pdf = transmission_pdf(ix, iy, iz, lx, ly, lz, alpha, alpha, eta)
        weight = reflection_weight(ix, iy, -iz, lx, ly, lz, alpha, alpha)
    if not pdf > 0.0:
        return 0.0, 0.0
    return weight, pdf


@njit(forceinline=True, **DEVICE)
def rough_glass_factors(nx, ny, nz, ox, oy, oz, wx, wy, wz, alpha, eta):
    """A rough dielectric's transmission lobe towards w on the far side
    (spectral.renderer.bsdf.rough_glass_factors): (f·|cos θi| per unit 1 − F, cos ωo·m,
    the pdf per unit probability of refraction); (0, 1, 0) off the lobe."""
    lx, ly, lz, ix, iy, iz = _local_pair(nx, ny, nz, ox, oy, oz, wx, wy, wz)
    lobe = transmission_lobe(ix, iy, iz, lx, ly, lz, alpha, alpha, eta) * abs(iz)
    if not lobe > 0.0:
        return 0.0, 1.0, 0.0
    hx, hy, hz = eta * lx + ix, eta * ly + iy, eta * lz + iz
    norm = math.sqrt(hx * hx + hy * hy + hz * hz)
    hx, hy, hz = hx / norm, hy / norm, hz / norm
    if hz < 0.0:
        hx, hy, hz = -hx, -hy, -hz
    cos_om = lx * hx + ly * hy + lz * hz
    return lobe, cos_om, transmission_pdf(ix, iy, iz, lx, ly, lz, alpha, alpha, eta)

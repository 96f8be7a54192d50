"""Every compiled scalar formula against its numpy reference, one property test per pair.

The compiled kernels (the direct integrator's tiles, the path kernel) take their physics
from one compiled module per family, beside its numpy twin: Snell and Fresnel
(:mod:`spectral.optics.fresnel_kernel` vs :mod:`spectral.optics.fresnel`). Each is called
here through a small ``@njit`` wrapper (they are ``inline="always"``: the wrapper compiles
them as the kernels do, with the kernels' error model) and held to the reference over
random unit directions, normals on either side, grazing angles (cos θ near 0),
dielectric indices on both sides of 1 (total internal reflection) and conductors' n + ik.

Tolerance: :data:`RTOL` relative, with an absolute floor :data:`ATOL` where a value is ~0
(a component of a direction that lies in a coordinate plane, a reflectance at Brewster's
angle)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from spectral import optics
from spectral.backend import JIT
from spectral.optics import fresnel_kernel as FK

RTOL = 1e-12
ATOL = 1e-15
JIT_TEST = {**JIT, "cache": False}  # the kernels' options, without writing a cache here
SETTINGS = settings(max_examples=200, deadline=None)


def close(got, want, rtol=RTOL, atol=ATOL):
    np.testing.assert_allclose(
        np.asarray(got, float), np.asarray(want, float), rtol=rtol, atol=atol
    )


# --- strategies ---------------------------------------------------------------------------


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.sqrt(v @ v)


vectors = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: sum(x * x for x in v) > 1e-4)
units = vectors.map(_unit)
# cosines of the angle to the normal: anywhere, and grazing (|cos| down to 1e-12, and 0)
grazing = st.floats(1e-12, 1e-3).flatmap(lambda c: st.sampled_from([c, -c]))
cosines = st.one_of(st.floats(-1.0, 1.0), grazing, st.sampled_from([0.0, 1.0, -1.0]))
# relative indices n₁/n₂: into and out of glass, eta > 1 (total internal reflection), 1
etas = st.one_of(st.floats(0.2, 3.0), st.sampled_from([1.0, 1 / 1.5, 1.5, 2.4]))


@st.composite
def incidences(draw):
    """(d, n): a unit direction d meeting the unit normal n (either side) at cos = −d·n."""
    n = draw(units)
    other = draw(units)
    tangent = other - (other @ n) * n
    if tangent @ tangent < 1e-8:  # other along n: any perpendicular
        tangent = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    tangent = _unit(tangent)
    c = draw(cosines)
    d = _unit(-c * n + math.sqrt(max(0.0, 1.0 - c * c)) * tangent)
    if draw(st.booleans()):
        n = -n  # the normal on the ray's side or the far side
    return d, n


# --- Snell and Fresnel ----------------------------------------------------------------------


@njit(**JIT_TEST)
def _reflect(d, n):
    return FK.reflect(d[0], d[1], d[2], n[0], n[1], n[2])


@njit(**JIT_TEST)
def _refract(d, n, eta):
    return FK.refract(d[0], d[1], d[2], n[0], n[1], n[2], eta)


@njit(**JIT_TEST)
def _fresnel_dielectric(cos_i, eta):
    return FK.fresnel_dielectric(cos_i, eta)


@njit(**JIT_TEST)
def _fresnel_conductor(cos_i, n, k):
    return FK.fresnel_conductor(cos_i, n, k)


@SETTINGS
@given(incidences())
def test_reflect_is_the_numpy_reflect(dn):
    d, n = dn
    close(_reflect(d, n), optics.reflect(d[None], n[None])[0])


@SETTINGS
@given(incidences(), etas)
def test_refract_is_the_numpy_refract_and_mirrors_under_total_internal_reflection(dn, eta):
    d, n = dn
    want, tir = optics.refract(d[None], n[None], np.array([eta]))
    got = _refract(d, n, eta)
    close(got, want[0])
    if tir[0]:
        close(got, optics.reflect(d[None], n[None])[0])


@SETTINGS
@given(cosines, etas)
def test_fresnel_dielectric_is_the_numpy_reflectance(cos_i, eta):
    close(_fresnel_dielectric(cos_i, eta), optics.fresnel_dielectric(cos_i, eta))


@SETTINGS
@given(
    cosines,
    st.one_of(st.floats(0.02, 6.0), st.just(1.0)),
    st.one_of(st.floats(0.0, 10.0), st.just(0.0)),
)
def test_fresnel_conductor_is_the_numpy_reflectance_of_n_plus_ik(cos_i, n, k):
    close(_fresnel_conductor(cos_i, n, k), optics.fresnel_conductor(cos_i, n, k))

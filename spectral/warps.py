"""Warps of uniform numbers: the azimuth's unit circle, (cos 2πu, sin 2πu), shared by every
sampler that draws an azimuth (the BSDF's cosine and lobe directions, GGX's visible
normals, points on a spherical light). Its compiled twin is
:mod:`spectral.warps_kernel`, held to it by tests/test_twins.py.

The circle is a polynomial, not libm's cos and sin of 2πu: u in [0, 1) is reduced to the
nearest quarter turn exactly (4u − q), the remainder r = (4u − q)·π/2 lies in [−π/4, π/4],
and sin r, cos r are fdlibm's kernels there (Sun Microsystems' ``k_sin.c`` and ``k_cos.c``
minimax coefficients, error below 2⁻⁵⁸). Worst error 1.9e-16 over 3·10⁵ points against a
long-double reference, where cos and sin of a rounded 2πu are off by up to 6.9e-16
(tests/test_twins.py holds it to 2.5e-16), and no libm call in the compiled twin."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

SIN_COEFFS = (
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
)
"""sin r ≈ r + r³(S1 + r²(S2 + … r² S6)) on [−π/4, π/4] (fdlibm ``k_sin.c``)."""
COS_COEFFS = (
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
)
"""cos r ≈ 1 − r²/2 + r⁴(C1 + r²(C2 + … r² C6)) on [−π/4, π/4] (fdlibm ``k_cos.c``)."""
QUARTER_TURN = math.pi / 2  # radians


def unit_circle(u: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(cos 2πu, sin 2πu) of uniform numbers ``u`` in [0, 1): the azimuth 2πu's point on
    the unit circle."""
    x = 4.0 * np.asarray(u, dtype=np.float64)  # exact
    q = np.floor(x + 0.5)
    r = (x - q) * QUARTER_TURN  # x − q exact: the remainder in quarter turns
    z = r * r
    s1, s2, s3, s4, s5, s6 = SIN_COEFFS
    c1, c2, c3, c4, c5, c6 = COS_COEFFS
    s = r + r * z * (s1 + z * (s2 + z * (s3 + z * (s4 + z * (s5 + z * s6)))))
    c = 1.0 - 0.5 * z + z * z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * c6)))))
    k = q.astype(np.int64) & 3  # the quarter turns: 2πu = k·π/2 + r
    return np.choose(k, [c, -s, -c, s]), np.choose(k, [s, c, -s, -c])

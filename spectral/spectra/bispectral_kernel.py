"""Fluorescence, compiled (numba): the one scalar form of the reradiation product of
:func:`spectral.spectra.bispectral.reradiated`, for the path kernel
(:mod:`spectral.renderer.path_kernel`).

tests/test_twins.py holds it to its numpy twin. Kept apart from :mod:`.bispectral` so
that importing the numpy reference imports no numba.
"""

from __future__ import annotations

from ..backend import DEVICE, njit


@njit(forceinline=True, **DEVICE)
def reradiated(matrices, f, values, out):
    """out = D @ values with D = ``matrices[f]`` (F, C, C), D[out, in], energy form:
    out[o] = Σ_i D[o, i]·values[i] over the C channels of ``values`` (C,), in its unit
    (spectral.spectra.bispectral.reradiated). ``out`` (C,) must not be ``values``."""
    n = values.shape[0]
    for o in range(n):
        s = 0.0
        for i in range(n):
            s += matrices[f, o, i] * values[i]
        out[o] = s

"""Fluorescence, compiled (numba): the one scalar form of the reradiation product of
:func:`spectral.spectra.bispectral.reradiated`, for the path kernel
(:mod:`spectral.renderer.path_kernel`).

tests/test_twins.py holds it to its numpy twin. Kept apart from :mod:`.bispectral` so
that importing the numpy reference imports no numba.
"""

from __future__ import annotations

from ..backend import DEVICE, njit


@njit(forceinline=True, **DEVICE)
def reradiated(matrices, spans, f, values, out):
    """out = D @ values with D = ``matrices[f]`` (F, C, C), D[out, in], energy form:
    out[o] = Σ_i D[o, i]·values[i] over the C channels of ``values`` (C,), in its unit
    (spectral.spectra.bispectral.reradiated), each row summed over its span of non-zero
    entries ``spans[f, o]`` ([first, last + 1): spectral.spectra.bispectral.nonzero_spans;
    the zeros outside add nothing). ``out`` (C,) must not be ``values``."""
    for o in range(values.shape[0]):
        s = 0.0
        for i in range(spans[f, o, 0], spans[f, o, 1]):
            s += matrices[f, o, i] * values[i]
        out[o] = s

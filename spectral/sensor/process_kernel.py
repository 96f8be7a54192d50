"""The camera pipeline's per-pixel work, compiled: Malvar 2004 demosaic, white balance,
highlight clip and the colour matrix in one pass.

:func:`develop` is what :func:`spectral.sensor.pipeline.process` runs (its module text
gives the steps and units): one pass linearises the raw (black level, gain, flat field)
into a float64 mosaic; the next reads, for each output pixel, the 5 × 5 neighbourhood of
that mosaic (DN or e⁻ above black), interpolates the two missing
channels with H. S. Malvar, L. He and R. Cutler's gradient-corrected linear filters
("High-quality linear interpolation for demosaicing of Bayer-patterned color images",
ICASSP 2004), multiplies by the white-balance multipliers, clips at the highlight level
and applies the 3 × 3 matrix from balanced camera RGB to the output space, writing the
(H, W, 3) result once — no (H, W, 3) temporaries. Float64 throughout.

It equals colour-demosaicing's ``demosaicing_CFA_Bayer_Malvar2004`` on the pipeline's
mirrored input (:data:`~spectral.sensor.pipeline.DEMOSAIC_PAD` pixels of numpy
``"reflect"`` border, cropped after) to rounding (tests/test_sensor_process_kernel.py):
inside the crop the library's filters never reach its own border, so the kernel reads
the reflected pixel directly (index −k → k, n − 1 + k → n − 1 − k) instead of padding.
That needs at least :data:`~spectral.sensor.pipeline.MIN_SIDE` pixels a side; smaller
mosaics, and the other demosaic methods, keep the library.

Numba conventions as :mod:`spectral.sensor.noise`: ``cache=True`` (compiled once per
machine, seconds), ``parallel=True`` over rows, its fork-safe threading layer and its
launch lock (the ``workqueue`` layer aborts when two Python threads launch at once).
"""

from __future__ import annotations

import numpy as np
from numba import prange
from numpy.typing import NDArray

from ..backend import JIT, njit, parallel_launch


@njit(inline="always", **JIT)
def _mirror(k, n):
    """Index ``k`` (−2 … n + 1) reflected into 0 … n − 1 without repeating the edge."""
    if k < 0:
        return -k
    if k >= n:
        return 2 * (n - 1) - k
    return k


@njit(inline="always", **JIT)
def _linear(raw, i, j, black, factor, flat):
    """The signal above black of ``raw[i, j]``: (raw − black) × factor ÷ flat[i, j] (no
    flat field when ``flat`` is empty), in the order :func:`~.pipeline.linearise` and
    the flat field's division take."""
    value = (np.float64(raw[i, j]) - black) * factor
    return value / flat[i, j] if flat.shape[0] else value


@njit(parallel=True, **JIT)
def _develop_mosaic(raw, black, factor, flat, red_row, red_col, multipliers, level, to_space,
                    out):  # fmt: skip
    """``out`` (H, W, 3) of the raw mosaic ``raw`` (H, W) whose red pixels sit at row
    parity ``red_row`` and column parity ``red_col`` (module text)."""
    height, width = raw.shape
    signal = np.empty((height, width))  # the linear mosaic: the demosaic reads it 13 times
    for i in prange(height):
        for j in range(width):
            signal[i, j] = _linear(raw, i, j, black, factor, flat)
    wr, wg, wb = multipliers[0], multipliers[1], multipliers[2]
    for i in prange(height):
        n2, n1 = signal[_mirror(i - 2, height)], signal[_mirror(i - 1, height)]
        s0 = signal[i]
        p1, p2 = signal[_mirror(i + 1, height)], signal[_mirror(i + 2, height)]
        in_red_row = (i & 1) == red_row
        for j in range(width):
            w2, w1 = _mirror(j - 2, width), _mirror(j - 1, width)
            e1, e2 = _mirror(j + 1, width), _mirror(j + 2, width)
            c = s0[j]
            cross1 = n1[j] + p1[j] + s0[w1] + s0[e1]  # the 4 nearest
            diag = n1[w1] + n1[e1] + p1[w1] + p1[e1]
            if in_red_row == ((j & 1) == red_col):  # a red or a blue pixel
                # Malvar's G at R/B, and the other of R/B (Rb_BB_Br_RR), ÷ 8
                far = n2[j] + p2[j] + s0[w2] + s0[e2]
                g = (4.0 * c + 2.0 * cross1 - far) / 8.0
                other = (6.0 * c + 2.0 * diag - 1.5 * far) / 8.0
                r, b = (c, other) if in_red_row else (other, c)
            else:  # a green pixel: R and B from its row's and its column's neighbours
                g = c
                along_row = (5.0 * c + 4.0 * (s0[w1] + s0[e1]) - (s0[w2] + s0[e2]) - diag
                             + 0.5 * (n2[j] + p2[j])) / 8.0  # fmt: skip
                along_col = (5.0 * c + 4.0 * (n1[j] + p1[j]) - (n2[j] + p2[j]) - diag
                             + 0.5 * (s0[w2] + s0[e2])) / 8.0  # fmt: skip
                r, b = (along_row, along_col) if in_red_row else (along_col, along_row)
            _finish(r * wr, g * wg, b * wb, level, to_space, out, i, j)


@njit(inline="always", **JIT)
def _finish(r, g, b, level, to_space, out, i, j):
    """Clip balanced camera RGB at ``level`` and write ``to_space`` @ it to ``out[i, j]``."""
    r, g, b = min(r, level), min(g, level), min(b, level)
    for k in range(3):
        out[i, j, k] = to_space[k, 0] * r + to_space[k, 1] * g + to_space[k, 2] * b


@njit(parallel=True, **JIT)
def _develop_rgb(raw, black, factor, flat, multipliers, level, to_space, out):
    """``out`` (H, W, 3) of a three-channel raw ``raw`` (H, W, 3)."""
    height, width = raw.shape[:2]
    shaded = flat.shape[0] > 0
    for i in prange(height):
        for j in range(width):
            r = (np.float64(raw[i, j, 0]) - black) * factor
            g = (np.float64(raw[i, j, 1]) - black) * factor
            b = (np.float64(raw[i, j, 2]) - black) * factor
            if shaded:
                r, g, b = r / flat[i, j], g / flat[i, j], b / flat[i, j]
            _finish(r * multipliers[0], g * multipliers[1], b * multipliers[2], level,
                    to_space, out, i, j)  # fmt: skip


def develop(
    raw: NDArray[np.floating],
    cfa: str,
    black: float,
    factor: float,
    flat_field: NDArray[np.float64] | None,
    multipliers: NDArray[np.float64],
    level: float,
    to_space: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The processed image (H, W, 3) of ``raw`` (DN, or e⁻ for a black level of 0; an
    (H, W) Bayer mosaic with layout ``cfa``, each side ≥
    :data:`~spectral.sensor.pipeline.MIN_SIDE`, or (H, W, 3) with ``cfa = "none"``; float32
    or float64, any strides): linearised as (raw − ``black``) × ``factor`` (the gain in
    e⁻/DN, or 1), ÷ ``flat_field`` (H, W), unitless, unless None; Malvar 2004 demosaic;
    × the white-balance ``multipliers`` (3,), unitless; clipped at ``level`` (the
    linear signal's unit; ``inf``: no clip); then ``to_space`` (3, 3) from balanced camera
    RGB to the output space's linear channels. The caller
    (:func:`~spectral.sensor.pipeline.process`) has checked the arguments."""
    if cfa == "none":  # capture's float32 view of the film, read in place (a copy: 3x slower)
        values = raw if raw.dtype in (np.float32, np.float64) else raw.astype(np.float64)
    else:
        # A mosaic as C-contiguous float64, what expose makes: numba compiles a kernel once
        # per array type (8 CPU s on a fresh machine); the kernel reads each value as float64,
        # so another dtype's copy gives the same image to the bit.
        values = np.ascontiguousarray(raw, dtype=np.float64)
    out = np.empty((*values.shape[:2], 3))
    flat = np.empty((0, 0)) if flat_field is None else np.ascontiguousarray(flat_field, np.float64)
    scalars = float(black), float(factor), flat
    weights = np.ascontiguousarray(multipliers, dtype=np.float64)
    matrix = np.ascontiguousarray(to_space, dtype=np.float64)
    with parallel_launch():
        if cfa == "none":
            _develop_rgb(values, *scalars, weights, float(level), matrix, out)
        else:
            red_row, red_col = divmod(cfa.index("R"), 2)
            _develop_mosaic(values, *scalars, red_row, red_col, weights, float(level), matrix,
                            out)  # fmt: skip
    return out


def demosaic_malvar2004(signal: NDArray[np.float64], cfa: str) -> NDArray[np.float64]:
    """Camera RGB (H, W, 3) of the Bayer mosaic ``signal`` (H, W; each side ≥
    :data:`~spectral.sensor.pipeline.MIN_SIDE`) with layout ``cfa``, by the compiled
    Malvar 2004 alone, in the signal's unit."""
    return develop(signal, cfa, 0.0, 1.0, None, np.ones(3), np.inf, np.eye(3))

"""The exposure's noise, compiled: shot noise, full well, read noise and read-out per pixel.

:func:`noisy_raw` is the noisy branch of :func:`spectral.sensor.raw.expose` (whose module
text gives the chain and its units). Per value of the raw (a pixel behind a CFA, a pixel's
channel without one):

1. shot noise: an exact Poisson draw of the mean μ electrons — for μ < :data:`PTRS_FROM_E`
   by inversion (a sequential search up the cumulative distribution from k = 0, one
   uniform); from it on by Hörmann's transformed rejection with squeeze (W. Hörmann, "The
   transformed rejection method for generating Poisson random variables", Insurance:
   Mathematics and Economics 12 (1993) 39–45, algorithm PTRS; the sampler numpy uses
   for μ ≥ 10, written here from the paper's description), which is exact for μ ≥ 10 and
   takes 1.33 (μ = 10) to 1.13 (μ ≥ 1000) pairs of uniforms per draw on average, and
   evaluates the pmf in 82 % to 20 % of draws (measured over 10⁶ draws; log k! from a
   table below k = 1024, where the frames' counts lie). No normal approximation anywhere;
2. full-well clipping;
3. read noise, normal, by Marsaglia and Tsang's ziggurat (G. Marsaglia, W. W. Tsang, "The
   ziggurat method for generating random variables", Journal of Statistical Software 5(8)
   (2000); 256 layers of equal area under e^(−x²/2), :func:`ziggurat_tables`; Marsaglia's
   1964 exact tail beyond r): an exact rejection method that returns from its first
   uniform in 98.5 % of draws (Σ x[i+1]/x[i] / 256), measured 2.6× faster here than
   Box–Muller's log, square root and cosine, which cost as much as the shot noise itself;
4. ÷ gain, + black level, rounded to whole DN, clipped to the ADC's range.

Random numbers: counter-based, so a value's draws depend on (seed, index, draw number)
only — the same raw however the image is cut into bands (``first_row``) and however many
threads run the kernel. The index of the value in row r, column j of the (rows, values
per row) raw is r · values per row + j (r the global image row: pixel index = row · width
+ column behind a CFA; a 1-D array is one row). Uniform number d of index i is
SplitMix64's finaliser (:func:`spectral.rng_kernel.mix`, the compiled twin of
:func:`spectral.rng.mix`) of counter · golden + key, key = mix(seed · golden + golden)
(:func:`spectral.rng.seed_key`) as for the camera's numbers, counter = :data:`_STREAM` |
i << 16 | d: draws 0, 1, … are the read noise's (one per ziggurat try, two per tail try),
2¹⁵, 2¹⁵ + 1, … the shot noise's (one for inversion, two per rejection trial). The stream
bits keep the counters apart from the camera's jitter and the path tracer's numbers, which
use the same seed. The uniforms are (bits >> 11 + ½) · 2⁻⁵³, in the open interval (0, 1),
so log u and 1/u are finite.

The kernel is ``parallel=True`` (prange over the values); it compiles once on the first
call on a machine (seconds; ``cache=True`` keeps it in ``__pycache__``, or numba's
per-user cache folder) and later processes load it. Threading layer: unless
``NUMBA_THREADING_LAYER`` is set, the first launch asks numba for a fork-safe one
(``forksafe``: TBB where installed, else numba's own ``workqueue``), because the default on
Linux, GNU OpenMP, hangs a child forked after its parent ran the kernel (``sweep.py``'s
process pool forks) — measured here. The ``workqueue`` layer aborts when two Python
threads launch parallel kernels at once, so launches take one lock. Both are
:func:`spectral.backend.parallel_launch`, which the sensor's other ``parallel=True`` kernel
(:mod:`.process_kernel`) shares.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange
from numpy.typing import NDArray

from ..backend import JIT, njit, parallel_launch
from ..errors import SpectralError
from ..rng import GOLDEN as _GOLDEN
from ..rng import seed_key
from ..rng_kernel import mix as _mix  # the compiled SplitMix64 finaliser: its one copy

PTRS_FROM_E = 10.0
"""Mean electron count from which shot noise is drawn by PTRS (below: by inversion)."""
# apart from the camera's counters (< 2⁶²), the passes' (2⁶²), the paths' (2⁶³, 2⁶³ + 2⁶¹)
_STREAM = np.uint64(0b11 << 62)
_DRAW_BITS = np.uint64(16)  # draws per value: 2¹⁵ for each of the two noises
_SHOT_DRAWS = 1 << 15  # the first shot-noise draw; below it the read noise's
_DRAW_MASK = (1 << 15) - 1  # past 32 768 draws (never, in practice) a noise's draws wrap
MAX_VALUES = 1 << 46
"""Values per raw the counter holds (index << 16 must stay below the stream bits)."""
_HALF_UNIT = 2.0**-54
_UNIT = 2.0**-53
_TABLED = 1024
_LOG_FACTORIAL = np.array([math.lgamma(k + 1.0) for k in range(_TABLED)])  # log k!


@njit(inline="always", **JIT)
def _open_uniform(key, base, draw):
    """Uniform number ``draw`` of the value whose counter base is ``base``, in (0, 1)."""
    bits = _mix((base | np.uint64(draw)) * _GOLDEN + key)
    return np.float64(bits >> np.uint64(11)) * _UNIT + _HALF_UNIT


@njit(**JIT)
def poisson(mean, key, base):
    """An exact Poisson draw of ``mean`` (≥ 0), from draws 2¹⁵, … of ``base`` (module text).
    Returns a float holding a whole number."""
    if mean <= 0.0:
        return 0.0
    if mean < PTRS_FROM_E:
        # Inversion: the smallest k with F(k) ≥ u. The sum reaches 1 to rounding; a u above
        # the rounded total (probability < 1e-15) stops where the terms underflow.
        u = _open_uniform(key, base, _SHOT_DRAWS)
        k = 0.0
        term = math.exp(-mean)
        total = term
        while u > total and term > 0.0:
            k += 1.0
            term *= mean / k
            total += term
        return k
    # PTRS (Hörmann 1993): a hat from the inverse of a transformed uniform, a squeeze
    # that accepts most draws without the pmf, and the pmf test for the rest.
    b = 0.931 + 2.53 * math.sqrt(mean)
    a = -0.059 + 0.02483 * b
    alpha = 1.1239 + 1.1328 / (b - 3.4)
    v_r = 0.9277 - 3.6224 / (b - 2.0)
    draw = 0
    while True:
        u = _open_uniform(key, base, _SHOT_DRAWS | draw) - 0.5
        v = _open_uniform(key, base, _SHOT_DRAWS | (draw + 1))
        draw = (draw + 2) & _DRAW_MASK
        us = 0.5 - abs(u)
        k = np.floor((2.0 * a / us + b) * u + mean + 0.43)  # a float: no int64 overflow
        if us >= 0.07 and v <= v_r:
            return k
        if k < 0.0 or (us < 0.013 and v > us):
            continue
        # accept when v · α / (a/us² + b) ≤ P(k) = e^-μ μ^k / k!, in logs
        log_k_factorial = _LOG_FACTORIAL[np.int64(k)] if k < _TABLED else math.lgamma(k + 1.0)
        log_pmf = -mean + k * math.log(mean) - log_k_factorial
        if math.log(v * alpha / (a / (us * us) + b)) <= log_pmf:
            return k


ZIGGURAT_R = 3.6541528853610088
"""The base layer's edge r of a 256-layer ziggurat for e^(−x²/2) (Marsaglia & Tsang 2000):
the one r whose layers of equal area close at the top (tests/test_sensor_noise_kernel.py)."""


def ziggurat_tables(layers: int = 256, r: float = ZIGGURAT_R):
    """(x, f, closure): the ziggurat's edges x[0 … layers] for f(x) = e^(−x²/2) and
    f(x[i]). Layer i holds |x| ≤ x[i] between heights f(x[i]) and f(x[i+1]); every layer
    has the area v = r f(r) + ∫_r^∞ f (the base's rectangle x[0] · f(r) stands for the base
    with its tail), so x[0] = v / f(r), x[1] = r and f(x[i+1]) = f(x[i]) + v / x[i];
    x[layers] = 0. ``closure`` is f(x[layers−1]) + v / x[layers−1] − 1: zero when ``r`` is
    right (the top layer's area is v too)."""
    from scipy.special import erfc

    v = r * math.exp(-0.5 * r * r) + math.sqrt(math.pi / 2) * erfc(r / math.sqrt(2))
    x = np.zeros(layers + 1)
    x[0], x[1] = v / math.exp(-0.5 * r * r), r
    for i in range(1, layers - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(math.exp(-0.5 * x[i] ** 2) + v / x[i]))
    top = x[layers - 1]
    return x, np.exp(-0.5 * x * x), math.exp(-0.5 * top * top) + v / top - 1.0


_ZIG_X, _ZIG_F, _ = ziggurat_tables()
_ZIG_LAYER = np.uint64(255)


@njit(inline="always", **JIT)
def _standard_normal(key, base):
    """A standard normal number from draws 0, 1, … of ``base`` (the ziggurat: each try takes
    one number's bits 0–7 for the layer and bits 11–63 for a signed uniform)."""
    draw = 0
    while True:
        bits = _mix((base | np.uint64(draw)) * _GOLDEN + key)
        draw = (draw + 1) & _DRAW_MASK
        i = np.int64(bits & _ZIG_LAYER)
        u = np.float64(bits >> np.uint64(11)) * (2.0 * _UNIT) - 1.0 + _UNIT  # in (−1, 1)
        x = u * _ZIG_X[i]
        if abs(x) < _ZIG_X[i + 1]:  # inside the layer's part wholly under the curve
            return x
        if i == 0:  # beyond r: Marsaglia's tail, x = r + a with a ~ e^(−r a − a²/2)
            while True:
                a = -math.log(_open_uniform(key, base, draw)) / ZIGGURAT_R
                c = -math.log(_open_uniform(key, base, (draw + 1) & _DRAW_MASK))
                draw = (draw + 2) & _DRAW_MASK
                if 2.0 * c > a * a:
                    return ZIGGURAT_R + a if u > 0.0 else -(ZIGGURAT_R + a)
        y = _ZIG_F[i] + _open_uniform(key, base, draw) * (_ZIG_F[i + 1] - _ZIG_F[i])
        draw = (draw + 1) & _DRAW_MASK
        if y < math.exp(-0.5 * x * x):  # in the wedge under the curve
            return x


@njit(parallel=True, **JIT)
def _noisy_values(expected, dark, first_index, key, well, read_noise, gain, black, white, out):
    """``out`` DN of ``expected`` electrons (both flat), the first of index ``first_index``,
    with ``dark`` electrons added to each (module text)."""
    # Far above the well every draw clips (P(Poisson(4w + 1000) < w) < e^-1000); the cap
    # keeps the sampler's logarithms accurate.
    cap = 4.0 * well + 1000.0
    for i in prange(expected.size):
        base = _STREAM | (np.uint64(first_index + i) << _DRAW_BITS)
        electrons = min(poisson(min(expected[i] + dark, cap), key, base), well)
        if read_noise > 0.0:
            electrons += read_noise * _standard_normal(key, base)
        dn = np.rint(electrons / gain + black)
        out[i] = min(max(dn, 0.0), white)


def noisy_raw(
    expected_e: NDArray[np.float64], dark_e: float, seed: int, first_row: int, sensor
) -> NDArray[np.float64]:
    """Raw DN (float64 holding whole numbers, the shape of ``expected_e``) of
    ``expected_e``, the expected photo-electrons per value (its first axis the image rows,
    the first of them image row ``first_row``), with ``dark_e`` dark electrons per value,
    through :class:`~spectral.sensor.parameters.Sensor` ``sensor``'s well, read noise, gain,
    black level and converter, drawn from ``seed`` as the module text says."""
    values = np.ascontiguousarray(expected_e, dtype=np.float64).reshape(-1)
    rows = expected_e.shape[0] if expected_e.ndim >= 2 else 1  # a 1-D array is one row
    first_index = first_row * (values.size // rows if rows else 0)
    if first_index + values.size > MAX_VALUES:
        raise SpectralError(f"expose: more than {MAX_VALUES} raw values; expected fewer")
    key = seed_key(seed)
    out = np.empty_like(values)
    with parallel_launch():
        _noisy_values(values, float(dark_e), np.int64(first_index), np.uint64(key),
                      float(sensor.full_well_e), float(sensor.read_noise_e),
                      float(sensor.gain_e_per_dn), float(sensor.black_level_dn),
                      sensor.white_level_dn, out)  # fmt: skip
    return out.reshape(expected_e.shape)

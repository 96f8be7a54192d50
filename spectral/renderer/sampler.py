"""The path integrator's random numbers: ``[settings] sampler = "sobol" | "independent"``.

Every path vertex draws its numbers by dimension (:data:`VERTEX_DIMENSIONS`): 0 the lobe
choice (or glass's reflect/refract), 1–2 the BSDF direction, 3 the hero band at dispersive
glass, 7 Russian roulette, and per area light i: 8 + 3i, 9 + 3i the point on it and
10 + 3i the triangle of a mesh emitter. A number is a function of (seed, camera sample,
depth, dimension) alone, so an image does not depend on tiles, batches, passes or workers.
A camera sample's id is ``pixel · 2**SAMPLE_BITS + index`` (the index of the sample
within its pixel, :func:`spectral.scene.camera.pass_sample_ids`), for one-shot and
progressive renders alike.

- ``independent``: each number hashed from a counter of (sample id, depth, dimension)
  (SplitMix64, :func:`spectral.rng.uniform`): plain Monte Carlo, error ∝ 1/√N.
- ``sobol`` (the default): padded, Owen-scrambled Sobol points (Burley 2020, "Practical
  Hash-based Owen Scrambling", JCGT 9(4)). Each 2-D pair of a vertex (the BSDF direction,
  each light's point) and each 1-D dimension is its own low-discrepancy sequence over the
  samples of a pixel: Sobol's first two dimensions (a (0,2)-sequence in base 2) at a
  shuffled index, Owen-scrambled. The shuffle and the scrambles are hash-based nested
  uniform permutations (Laine–Karras style, with Vegdahl's 2021 constants) seeded per
  (seed, pixel, depth, dimension): pairs and pixels are decorrelated, and because an
  Owen shuffle maps the indices 0 … 2**k − 1 onto an aligned block of 2**k Sobol
  indices, the first 2**k samples of every pair form a (0,k,2)-net (one point in every
  elementary interval of area 2**−k), whatever the sample count; any N keeps the net of
  the largest 2**k ≤ N. Stratifying the direct light and the first bounce this way cuts
  their noise well below the Monte Carlo rate; the estimate stays unbiased (every
  number is uniform on [0, 1)).

Counter layout (64-bit counters hashed by SplitMix64; every stream apart from the others):

=========================  ================================================================
camera jitter              < 2⁴⁰ (:mod:`spectral.scene.camera`)
progressive passes         2⁶² + (< 2³⁹)
independent path numbers   2⁶³ + sample id << 23 | depth << 12 | dim  (< 2⁶³ + 2⁶¹)
sobol seeds                2⁶³ + 2⁶¹ + pixel << 23 | depth << 12 | dim  (< 2⁶³ + 2⁶¹ + 2⁵¹)
sensor noise               3 · 2⁶² + …
=========================  ================================================================

with sample ids < 2³⁸ (2²⁸ pixels · 2¹⁰ samples), pixels < 2²⁸, a vertex's depth in its
own :data:`DEPTH_BITS` = 11 bits (< 2048, above the loader's max_depth ≤ 1000) and its
dimension in its own :data:`DIM_BITS` = 12 bits (< 4096): no dimension of one depth can
reach the next depth's counters. A vertex takes 8 + 3E dimensions for E area lights, so a
scene holds at most :data:`MAX_AREA_LIGHTS` = 1362 of them (:func:`vertex_dimensions`
refuses more at set-up).

This module holds the numpy form (the reference, :func:`vertex_numbers`); the path
kernel's compiled form is :mod:`spectral.renderer.sampler_kernel`, the same integers
operation for operation (equal numbers, bit for bit).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..rng import GOLDEN as _GOLDEN
from ..rng import mix as _mix
from ..rng import seed_key as _seed_key
from ..rng import uniform as _uniform
from ..scene.camera import SAMPLE_BITS
from ..scene.settings import SAMPLERS, Settings

DEFAULT_SAMPLER = Settings.sampler
"""``[settings] sampler``'s default (SAMPLERS names them)."""
SOBOL, INDEPENDENT = 0, 1
"""The compiled kernel's sampler codes (:func:`sampler_code`)."""
PAIR_STARTS = (1,)
"""Vertex dimensions that start a 2-D pair besides the area lights' 8 + 3i: the BSDF
direction (1, 2). Every other dimension is 1-D."""
DIM_BITS = 12
"""Bits of a vertex's dimension in a counter: 2¹² = 4096 dimensions per path vertex."""
DEPTH_BITS = 11
"""Bits of a vertex's depth in a counter, above the dimension's: depths below 2048."""
VERTEX_BITS = DEPTH_BITS + DIM_BITS
"""Bits of (depth, dimension) below the sample id (or the pixel) in a counter."""
VERTEX_DIMENSIONS = 1 << DIM_BITS
"""Dimensions a path vertex may draw (8 + 3 per area light must fit)."""
MAX_VERTEX_DEPTH = (1 << DEPTH_BITS) - 1
"""Deepest vertex a counter holds (the loader's max_depth ≤ 1000 stays below)."""
MAX_AREA_LIGHTS = (VERTEX_DIMENSIONS - 8) // 3
"""Most area lights a path-traced scene may hold (1362): 8 + 3 · 1362 ≤ 4096."""
PATH_STREAM = np.uint64(1 << 63)
"""The independent sampler's counters, 2⁶³ + sample << 23 | depth << 12 | dim: below
2⁶³ + 2⁶¹ for sample ids below 2³⁸."""
SOBOL_STREAM = np.uint64((1 << 63) | (1 << 61))
"""The sobol sampler's seed counters, 2⁶³ + 2⁶¹ + pixel << 23 | depth << 12 | dim: apart
from the paths', the camera's (< 2⁴⁰), the passes' (2⁶² + …) and the sensor noise's
(3 · 2⁶² + …)."""
INDEX_MASK = (1 << SAMPLE_BITS) - 1
_MASK32 = np.uint64(0xFFFFFFFF)
_UNIT32 = 2.0**-32


def sampler_code(name: str) -> int:
    """The kernel's code of the sampler ``name`` (one of :data:`SAMPLERS`)."""
    if name not in SAMPLERS:
        raise ValueError(f"unknown sampler {name!r}; expected one of {', '.join(SAMPLERS)}")
    return SOBOL if name == "sobol" else INDEPENDENT


def vertex_dimensions(emitters: int, where: str = "scene") -> int:
    """The random dimensions (8 + 3 per area light) of a path vertex with ``emitters``
    area lights; a :class:`SpectralError` located at ``where`` when they do not fit the
    counter's :data:`DIM_BITS` (more than :data:`MAX_AREA_LIGHTS` area lights)."""
    if emitters > MAX_AREA_LIGHTS:
        raise SpectralError(
            f"{where}: {emitters} area lights (objects whose material has an emission): the "
            f"path integrator takes at most {MAX_AREA_LIGHTS} (each draws 3 of a path "
            f"vertex's {VERTEX_DIMENSIONS} random dimensions)"
        )
    return 8 + 3 * emitters


def _vertex_field(depth: int, dim: int) -> np.uint64:
    """The counter's low :data:`VERTEX_BITS`: depth << DIM_BITS | dim."""
    if not 0 <= depth <= MAX_VERTEX_DEPTH or not 0 <= dim < VERTEX_DIMENSIONS:
        raise ValueError(f"depth {depth}, dimension {dim}: outside the counter's fields")
    return np.uint64(depth << DIM_BITS | dim)


def pair_starts(emitters: int) -> tuple[int, ...]:
    """Vertex dimensions that start a 2-D pair with ``emitters`` area lights."""
    return PAIR_STARTS + tuple(8 + 3 * i for i in range(emitters))


# --- 32-bit integer steps (uint64 arrays holding 32-bit values) ---------------------------


def reverse_bits(x: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """The 32 low bits of ``x`` in reverse order."""
    m = np.uint64
    x = ((x & m(0xAAAAAAAA)) >> m(1)) | ((x & m(0x55555555)) << m(1))
    x = ((x & m(0xCCCCCCCC)) >> m(2)) | ((x & m(0x33333333)) << m(2))
    x = ((x & m(0xF0F0F0F0)) >> m(4)) | ((x & m(0x0F0F0F0F)) << m(4))
    x = ((x & m(0xFF00FF00)) >> m(8)) | ((x & m(0x00FF00FF)) << m(8))
    return ((x >> m(16)) | (x << m(16))) & _MASK32


def owen_reversed(x: NDArray[np.uint64], seed: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """A hash-based nested uniform permutation of bit-reversed 32-bit values (Vegdahl's
    improved Laine–Karras hash): each output bit depends on the seed and on the input
    bits at and below it only, so on the reversed (fraction) digits it is an Owen
    scramble."""
    m = np.uint64
    x = x ^ ((x * m(0x3D20ADEA)) & _MASK32)
    x = (x + seed) & _MASK32
    x = (x * ((seed >> m(16)) | m(1))) & _MASK32
    x = x ^ ((x * m(0x05526C56)) & _MASK32)
    return x ^ ((x * m(0x53A22864)) & _MASK32)


def owen(x: NDArray[np.uint64], seed: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """Owen scrambling of the 32-bit fractions ``x`` (Burley's nested_uniform_scramble)."""
    return reverse_bits(owen_reversed(reverse_bits(x), seed))


def _sobol1_reversed_directions() -> NDArray[np.uint64]:
    """Sobol's second dimension's direction numbers, bit-reversed: v₀ = 1, vᵦ = vᵦ₋₁ ⊕
    (vᵦ₋₁ << 1) (its generator matrix is Pascal's triangle mod 2)."""
    v = [1]
    for _ in range(31):
        v.append((v[-1] ^ (v[-1] << 1)) & 0xFFFFFFFF)
    return np.array(v, dtype=np.uint64)


SOBOL1_REVERSED = _sobol1_reversed_directions()


def _byte_tables(directions: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """(4, 256) tables of a generator matrix: entry [k, b] the XOR of the directions of the
    set bits of byte b at bits 8k … 8k + 7 (the matrix is linear over GF(2), so an index's
    value is the XOR of its four bytes' entries: four loads instead of a branch per bit)."""
    out = np.zeros((4, 256), dtype=np.uint64)
    for k in range(4):
        for b in range(256):
            for j in range(8):
                if b >> j & 1:
                    out[k, b] ^= directions[8 * k + j]
    return out


SOBOL1_REVERSED_BYTES = _byte_tables(SOBOL1_REVERSED)
"""The compiled form's tables of :data:`SOBOL1_REVERSED` (numpy's form goes bit by bit)."""


def sobol1_reversed(index: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """Sobol's second dimension of the 32-bit ``index``, bit-reversed (the reversed form
    is what :func:`owen_reversed` scrambles)."""
    out = np.zeros_like(index)
    for bit in range(32):
        on = ((index >> np.uint64(bit)) & np.uint64(1)).astype(bool)
        out[on] ^= SOBOL1_REVERSED[bit]
    return out


def seeds(key: np.uint64, pixel: NDArray[np.uint64], depth: int, dim: int):
    """(shuffle, x scramble, y scramble) 32-bit seeds of dimension ``dim`` (a pair's
    first) at ``depth`` of ``pixel``: h = SplitMix64 of the counter (2⁶³ + 2⁶¹ + pixel << 23
    | depth << 12 | dim) gives the shuffle (its low 32 bits) and the x scramble (its high
    32); the y scramble is the low 32 bits of SplitMix64's finaliser of h + golden."""
    counter = (pixel << np.uint64(VERTEX_BITS)) | _vertex_field(depth, dim) | SOBOL_STREAM
    h = _mix(counter * _GOLDEN + key)
    h2 = _mix(h + _GOLDEN)
    return h & _MASK32, h >> np.uint64(32), h2 & _MASK32


def sobol_1d(key: np.uint64, pixel, index, depth: int, dim: int) -> NDArray[np.float64]:
    """The padded sobol sampler's number of 1-D dimension ``dim`` (R,) in [0, 1) for the
    samples ``index`` (R,) of ``pixel`` (R,): van der Corput at an Owen-shuffled index,
    Owen-scrambled."""
    shuffle, sx, _ = seeds(key, pixel, depth, dim)
    i = owen(index, shuffle)
    return reverse_bits(owen_reversed(i, sx)).astype(np.float64) * _UNIT32


def sobol_2d(key: np.uint64, pixel, index, depth: int, dim: int):
    """The padded sobol sampler's point (u, v), each (R,) in [0, 1), of the pair (dim,
    dim + 1): Sobol's dimensions 0 and 1 at an Owen-shuffled index, each Owen-scrambled."""
    shuffle, sx, sy = seeds(key, pixel, depth, dim)
    i = owen(index, shuffle)
    u = reverse_bits(owen_reversed(i, sx))
    v = reverse_bits(owen_reversed(sobol1_reversed(i), sy))
    return u.astype(np.float64) * _UNIT32, v.astype(np.float64) * _UNIT32


def seed_key(seed: int) -> np.uint64:
    """The key of ``seed`` (SplitMix64 of seed · golden + golden: :func:`spectral.rng.seed_key`)."""
    return _seed_key(seed)


def vertex_numbers(
    sampler: str, seed: int, sample: NDArray[np.integer], depth: int, dims: int, emitters: int
) -> NDArray[np.float64]:
    """Numbers (R, dims) in [0, 1) of the path vertices at ``depth`` of the camera samples
    ``sample`` (R,) (ids pixel << SAMPLE_BITS | index), by ``sampler``; ``emitters``: the
    scene's area lights (whose dimensions 8 + 3i, 9 + 3i are pairs)."""
    sampler_code(sampler)  # refuses an unknown name
    if dims > VERTEX_DIMENSIONS:
        raise ValueError(f"{dims} dimensions per vertex: the counter holds {VERTEX_DIMENSIONS}")
    sample = np.asarray(sample).astype(np.uint64)
    if sampler == "independent":
        base = (sample << np.uint64(VERTEX_BITS)) | _vertex_field(depth, 0) | PATH_STREAM
        return _uniform(seed, base[:, None] + np.arange(dims, dtype=np.uint64))
    key = seed_key(seed)
    pixel = sample >> np.uint64(SAMPLE_BITS)
    index = sample & np.uint64(INDEX_MASK)
    out = np.empty((len(sample), dims))
    starts = [d for d in pair_starts(emitters) if d + 1 < dims]
    paired = set(starts) | {d + 1 for d in starts}
    for d in starts:
        out[:, d], out[:, d + 1] = sobol_2d(key, pixel, index, depth, d)
    for d in range(dims):
        if d not in paired:
            out[:, d] = sobol_1d(key, pixel, index, depth, d)
    return out

"""The path kernel's random numbers, compiled: :mod:`spectral.renderer.sampler`'s two
samplers one number (or one 2-D pair) at a time, the same integers operation for operation
(tests/test_sampler.py and tests/test_path_kernel.py hold them equal).

Every value is a uint64 holding 32 (or 64) bits; numba mixes a uint64 with a signed
integer into a float, so every constant here is a uint64. The counter hash itself is
:func:`spectral.rng_kernel.mix` (the compiled twin of :func:`spectral.rng.mix`).
"""

from __future__ import annotations

import numpy as np

from ..backend import DEVICE, njit
from ..rng import GOLDEN
from ..rng_kernel import mix  # SplitMix64's finaliser: its one compiled form
from ..scene.camera import SAMPLE_BITS
from .sampler import (
    DIM_BITS,
    INDEPENDENT,
    INDEX_MASK,
    PATH_STREAM,
    SOBOL1_REVERSED_BYTES,
    SOBOL_STREAM,
    VERTEX_BITS,
)

_GOLDEN = GOLDEN
_PATH_STREAM = PATH_STREAM
_SOBOL_STREAM = SOBOL_STREAM
_MASK32 = np.uint64(0xFFFFFFFF)
_DIM_BITS = np.uint64(DIM_BITS)
_VERTEX_BITS = np.uint64(VERTEX_BITS)
_BITS = np.uint64(SAMPLE_BITS)
_INDEX = np.uint64(INDEX_MASK)
_SOBOL1 = SOBOL1_REVERSED_BYTES  # a global array: a constant of the compiled code
_BYTE = np.uint64(255)
_U24 = np.uint64(24)
_U1, _U2, _U4, _U8, _U16 = (np.uint64(v) for v in (1, 2, 4, 8, 16))
_U32, _U11 = np.uint64(32), np.uint64(11)
_UNIT53 = 2.0**-53
_UNIT32 = 2.0**-32


@njit(forceinline=True, **DEVICE)
def independent(key, sample, depth, dim):
    """The independent sampler's number ``dim`` at ``depth`` of camera sample ``sample``,
    in [0, 1): ``_uniform(seed, counter)`` of the counter (2⁶³ + sample << 23 | depth << 12)
    + dim, with ``key`` = mix(seed·golden + golden)."""
    base = (np.uint64(sample) << _VERTEX_BITS) | (np.uint64(depth) << _DIM_BITS) | _PATH_STREAM
    bits = mix((base + np.uint64(dim)) * _GOLDEN + key)
    return np.float64(bits >> _U11) * _UNIT53


@njit(forceinline=True, **DEVICE)
def reverse_bits(x):
    """The 32 low bits of ``x`` reversed (sampler.reverse_bits)."""
    x = ((x & np.uint64(0xAAAAAAAA)) >> _U1) | ((x & np.uint64(0x55555555)) << _U1)
    x = ((x & np.uint64(0xCCCCCCCC)) >> _U2) | ((x & np.uint64(0x33333333)) << _U2)
    x = ((x & np.uint64(0xF0F0F0F0)) >> _U4) | ((x & np.uint64(0x0F0F0F0F)) << _U4)
    x = ((x & np.uint64(0xFF00FF00)) >> _U8) | ((x & np.uint64(0x00FF00FF)) << _U8)
    return ((x >> _U16) | (x << _U16)) & _MASK32


@njit(forceinline=True, **DEVICE)
def owen_reversed(x, seed):
    """Vegdahl's nested uniform permutation of a bit-reversed value (sampler.owen_reversed)."""
    x = x ^ ((x * np.uint64(0x3D20ADEA)) & _MASK32)
    x = (x + seed) & _MASK32
    x = (x * ((seed >> _U16) | _U1)) & _MASK32
    x = x ^ ((x * np.uint64(0x05526C56)) & _MASK32)
    return x ^ ((x * np.uint64(0x53A22864)) & _MASK32)


@njit(forceinline=True, **DEVICE)
def _counter_hash(key, sample, depth, dim):
    """(SplitMix64 of the (pixel, depth, dim) counter, the sample's index in its pixel)
    (sampler.seeds: its first hash)."""
    s = np.uint64(sample)
    counter = (((s >> _BITS) << _VERTEX_BITS) | (np.uint64(depth) << _DIM_BITS)
               | np.uint64(dim) | _SOBOL_STREAM)  # fmt: skip
    return mix(counter * _GOLDEN + key), s & _INDEX


@njit(forceinline=True, **DEVICE)
def _shuffle(index, seed):
    """The Owen-shuffled sample index (sampler.owen(index, seed))."""
    return reverse_bits(owen_reversed(reverse_bits(index), seed))


@njit(forceinline=True, **DEVICE)
def sample_1d(sampler, key, sample, depth, dim):
    """Number ``dim`` (a 1-D dimension) at ``depth`` of camera sample ``sample`` by the
    sampler code ``sampler`` (sampler.SOBOL or INDEPENDENT), in [0, 1)."""
    if sampler == INDEPENDENT:
        return independent(key, sample, depth, dim)
    h, index = _counter_hash(key, sample, depth, dim)
    i = _shuffle(index, h & _MASK32)
    return np.float64(reverse_bits(owen_reversed(i, h >> _U32))) * _UNIT32


@njit(forceinline=True, **DEVICE)
def sample_2d(sampler, key, sample, depth, dim):
    """Numbers ``dim``, ``dim + 1`` (a 2-D pair) at ``depth`` of camera sample ``sample``."""
    if sampler == INDEPENDENT:
        return independent(key, sample, depth, dim), independent(key, sample, depth, dim + 1)
    h, index = _counter_hash(key, sample, depth, dim)
    sy = mix(h + _GOLDEN) & _MASK32
    i = _shuffle(index, h & _MASK32)
    u = reverse_bits(owen_reversed(i, h >> _U32))
    t = _SOBOL1  # Sobol's dimension 1, bit-reversed, byte by byte
    acc = (t[0, i & _BYTE] ^ t[1, (i >> _U8) & _BYTE] ^ t[2, (i >> _U16) & _BYTE]
           ^ t[3, (i >> _U24) & _BYTE])  # fmt: skip
    v = reverse_bits(owen_reversed(acc, sy))
    return np.float64(u) * _UNIT32, np.float64(v) * _UNIT32

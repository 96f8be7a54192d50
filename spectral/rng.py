"""The counter-based random numbers every renderer and the sensor share: SplitMix64's
finaliser (:func:`mix`) of a counter, keyed by the seed, so a number depends on (seed,
counter) only, not on how the work is cut into tiles, passes, bands or threads.

This is the numpy form (the reference), importing no numba; the compiled form of
:func:`mix`, the one the kernels use (the path kernel's samplers,
:mod:`spectral.renderer.sampler_kernel`, and the sensor's noise,
:mod:`spectral.sensor.noise`), is :mod:`spectral.rng_kernel`, held to this bit for bit by
tests/test_twins.py. Every value is a uint64; arithmetic wraps mod 2⁶⁴ by design.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
"""2⁶⁴/φ: the counters' stride before mixing (and the seed's, for the key)."""
M1 = np.uint64(0xBF58476D1CE4E5B9)
M2 = np.uint64(0x94D049BB133111EB)
"""SplitMix64's two multipliers."""
S30, S27, S31 = np.uint64(30), np.uint64(27), np.uint64(31)


def mix(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijection of uint64 whose
    outputs pass as independent uniform bits for consecutive inputs."""
    z = (z ^ (z >> S30)) * M1
    z = (z ^ (z >> S27)) * M2
    return z ^ (z >> S31)


def seed_key(seed: int) -> np.uint64:
    """The key of ``seed``: mix(seed · golden + golden), added to every mixed counter."""
    return mix(np.array([seed], dtype=np.uint64) * GOLDEN + GOLDEN)[0]


def uniform(seed: int, counter: NDArray[np.uint64]) -> NDArray[np.float64]:
    """Uniform numbers in [0, 1), one per ``counter``: the top 53 bits of
    mix(counter · golden + key)."""
    bits = mix(counter * GOLDEN + seed_key(seed))  # uint64 arithmetic wraps (mod 2**64) by design
    return (bits >> np.uint64(11)).astype(np.float64) * 2.0**-53

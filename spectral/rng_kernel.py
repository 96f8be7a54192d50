"""The counter hash, compiled (numba): :func:`mix`, the one compiled form of
:func:`spectral.rng.mix` (SplitMix64's finaliser), which the path kernel's samplers
(:mod:`spectral.renderer.sampler_kernel`) and the sensor's noise
(:mod:`spectral.sensor.noise`) draw their numbers through; tests/test_twins.py holds it to
the numpy form bit for bit. Every constant is a uint64 (numba mixes a uint64 with a signed
integer into a float).
"""

from __future__ import annotations

from .backend import DEVICE, njit
from .rng import M1, M2, S27, S30, S31


@njit(forceinline=True, **DEVICE)
def mix(z):
    """SplitMix64's finaliser of the uint64 ``z`` (spectral.rng.mix)."""
    z = (z ^ (z >> S30)) * M1
    z = (z ^ (z >> S27)) * M2
    return z ^ (z >> S31)

"""Scene-wide settings: wavelength grid, observer, output space, shading flavour,
shadows and the extrapolation policy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ..spectra.spectrum import DEFAULT_GRID, WavelengthGrid

Shading = Literal["classic", "physical"]
Integrator = str
INTEGRATORS = ["direct", "whitted", "path"]
"""The integrator names a scene may give in ``[settings] integrator``: the built-in ones,
and any a program registers (:func:`spectral.renderer.render.register_integrator`)."""
DEFAULT_SPLIT_TOLERANCE_DEG = 0.05
DEFAULT_MAX_DEPTH = {"direct": 8, "whitted": 8, "path": 16}
"""Each integrator's default ``max_depth`` (most surface hits along a path): the one place
it is set, for scene files and for ``Settings`` made in code."""
DEFAULT_ROULETTE_DEPTH = 5
"""The path integrator's default ``roulette_depth`` (Mitsuba's too): from an earlier hit,
Russian roulette cuts light that reaches the Cornell box's ceiling and the blocks' sides
after two or three bounces, whose noise sets the image's mean ΔE. From the fifth hit the
box reaches a given mean ΔE 2000 in 0.83-0.9 × the time it takes from the fourth, at 1.07 ×
the squared error per second (``scripts/exp_roulette.py``; docs/benchmarks.md, "Path
tracing")."""
SAMPLERS = ("sobol", "independent")
"""The path integrator's samplers (:mod:`spectral.renderer.sampler`)."""


@dataclass(frozen=True)
class Settings:
    """Scene-wide settings."""

    grid: WavelengthGrid = DEFAULT_GRID
    observer: str = "cie1931"
    space: str = "srgb-linear"
    shading: Shading = "classic"
    shadows: bool = False
    """Cast shadow rays (the classic model has none)."""
    extrapolate: str = "error"
    """Where the grid leaves a spectrum's data: "error", "hold" the end values, or "zero"."""
    integrator: Integrator = "direct"
    """``"direct"``: local Phong shading at the first hit; ``"whitted"``: also follows
    mirror reflection and refraction (:mod:`spectral.renderer.whitted`); ``"path"``: path
    tracing, the reflection equation by Monte Carlo (:mod:`spectral.renderer.path`)."""
    max_depth: int | None = None
    """Whitted and path: most surface hits along a path (the camera ray's hit is the
    first); None: the integrator's :data:`DEFAULT_MAX_DEPTH` (8 for whitted, 16 for
    path), which it becomes on construction."""
    split_tolerance_deg: float = DEFAULT_SPLIT_TOLERANCE_DEG
    """Whitted, spectral model: bands whose refracted directions differ by at most this
    angle (degrees) travel on as one ray; 0 splits every band."""
    sampler: str = "sobol"
    """Path: the random numbers of the paths (:mod:`spectral.renderer.sampler`):
    ``"sobol"`` padded Owen-scrambled Sobol points, stratified per pixel, or
    ``"independent"`` numbers (plain Monte Carlo)."""
    roulette_depth: int = DEFAULT_ROULETTE_DEPTH
    """Path: the surface hit from which Russian roulette plays (the camera ray's hit
    is the first): before it every path goes on to ``max_depth``."""

    def __post_init__(self) -> None:
        if self.max_depth is None:  # frozen: set once, here
            object.__setattr__(self, "max_depth", DEFAULT_MAX_DEPTH[self.integrator])

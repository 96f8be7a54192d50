"""Colour differences between two renders of the same samples: ΔE statistics."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

DELTA_E_METHODS = {"de2000": "CIE 2000", "de76": "CIE 1976", "de94": "CIE 1994"}


@dataclass(frozen=True)
class DeltaEStats:
    """Summary of per-sample ΔE values (unitless ΔE units)."""

    count: int
    mean: float
    median: float
    p95: float
    max: float
    share_above_1: float
    share_above_2: float
    share_above_5: float

    @classmethod
    def of(cls, values: ArrayLike) -> DeltaEStats:
        v = np.asarray(values, dtype=np.float64).ravel()
        if v.size == 0:
            raise ValueError("no ΔE values")
        return cls(
            int(v.size),
            float(v.mean()),
            float(np.median(v)),
            float(np.percentile(v, 95)),
            float(v.max()),
            float(np.mean(v > 1)),
            float(np.mean(v > 2)),
            float(np.mean(v > 5)),
        )

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def line(self) -> str:
        return f"mean {self.mean:.3f}  p95 {self.p95:.3f}  max {self.max:.3f}"

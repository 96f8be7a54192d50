"""Import colour-science once, quietly, and hand out its datasets on our grids."""

from __future__ import annotations

import os
import warnings
from functools import cache

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import colour

colour.utilities.filter_warnings(colour_runtime_warnings=True, colour_usage_warnings=True)

OBSERVERS = {
    "cie1931": "CIE 1931 2 Degree Standard Observer",
    "cie1964": "CIE 1964 10 Degree Standard Observer",
}


@cache
def colorchecker() -> dict[str, object]:
    """The 24 ColorChecker reflectances (N. Ohta's measurements, 380–780 nm at 5 nm)."""
    return dict(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"])


__all__ = ["OBSERVERS", "colorchecker", "colour"]

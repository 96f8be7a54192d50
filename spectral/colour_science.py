"""Import colour-science once, for the code that needs its functions (its tables come from
:mod:`spectral.colour_tables`, which needs no import of it after the first export).

Two things here keep the package's use of colour-science from costing other code:

- ``import colour`` also imports ``colour.plotting`` and with it matplotlib.pyplot (about
  0.4 s of every command); nothing here plots through colour-science, so that subpackage
  is loaded lazily (:class:`importlib.util.LazyLoader`), on its first attribute access.
- colour-science's usage and runtime warnings (e.g. "Aligning ...") are silenced only
  inside the package's own calls (:func:`quiet`), not for the whole process.
"""

from __future__ import annotations

import contextlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Iterator


class _LazyPlotting(importlib.abc.MetaPathFinder):
    """Finds ``colour.plotting`` as usual, but with a loader that runs it on first use."""

    def find_spec(self, name, path, target=None):
        if name != "colour.plotting":
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = importlib.util.LazyLoader(spec.loader)
        return spec


def _import_colour():
    if "colour" in sys.modules:  # imported before us: leave it as it is
        return sys.modules["colour"]
    finder = _LazyPlotting()
    sys.meta_path.insert(0, finder)
    try:
        import colour
    finally:
        sys.meta_path.remove(finder)
    return colour


colour = _import_colour()

# colour-science's own warning classes (not subclasses of one another).
_WARNINGS = (
    colour.utilities.ColourWarning,
    colour.utilities.ColourUsageWarning,
    colour.utilities.ColourRuntimeWarning,
)


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Silence colour-science's warnings inside the block (or the decorated function) only;
    everyone else's warnings, and colour-science's outside it, are left alone."""
    with warnings.catch_warnings():
        for category in _WARNINGS:
            warnings.filterwarnings("ignore", category=category)
        yield


__all__ = ["colour", "quiet"]

"""The hooks through which low-layer objects reach the code that draws and probes them.

``RenderResult``, ``Spectrum`` and ``ExrImage`` show in Jupyter (``_repr_png_``) and a
render answers ``probe``, but the drawing lives in the layers above them
(:mod:`spectral.notebook`, on :mod:`spectral.analysis` and :mod:`spectral.outputs`), which
import those objects. So imports keep pointing down: :mod:`spectral.notebook` registers
its functions here when :mod:`spectral` is imported, and the objects call them by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .errors import SpectralError

_HOOKS: dict[str, Callable[..., Any]] = {}


def register_hook(name: str, function: Callable[..., Any]) -> None:
    """Make ``function`` the one :func:`call_hook` calls for ``name``."""
    _HOOKS[name] = function


def call_hook(name: str, *args: Any) -> Any:
    """``name``'s registered function called with ``args``; a SpectralError when nothing
    registered it (the package :mod:`spectral` was not imported)."""
    function = _HOOKS.get(name)
    if function is None:
        raise SpectralError(f"{name}: not available until the package spectral is imported")
    return function(*args)

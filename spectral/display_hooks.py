"""The hooks through which low-layer objects reach the code that draws and probes them.

``RenderResult``, ``Spectrum`` and ``ExrImage`` show in Jupyter (``_repr_png_``) and a
render answers ``probe``, but the drawing lives in the layers above them
(:mod:`spectral.notebook`, on :mod:`spectral.analysis` and :mod:`spectral.outputs`), which
import those objects. So imports keep pointing down: :mod:`spectral.notebook` registers
its functions here, imported by name the first time an object calls one.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

_HOOKS: dict[str, Callable[..., Any]] = {}


def register_hook(name: str, function: Callable[..., Any]) -> None:
    """Make ``function`` the one :func:`call_hook` calls for ``name``."""
    _HOOKS[name] = function


PROVIDER = "spectral.notebook"
"""The module whose ``register()`` registers every hook (imported on first call)."""


def call_hook(name: str, *args: Any) -> Any:
    """``name``'s registered function called with ``args`` (registering them first)."""
    if name not in _HOOKS:
        registered = dict(_HOOKS)
        importlib.import_module(PROVIDER).register()
        _HOOKS.update(registered)  # a hook someone registered before keeps its function
    return _HOOKS[name](*args)

"""Which ray engine a scene's rays go through: chosen once per render by its backend.

A render picks the scene's implementation at its start (:func:`choose_engine`, by the
render's backend, :func:`spectral.backend.decide_backend`): the compiled engine
(:class:`spectral.rays.engine.RayEngine`), or the numpy loop over objects
(:class:`spectral.rays.oracle.NumpyEngine`, the reference, the same hits to its tested
tolerance). ``ray_engine(scene)`` is the engine chosen for the scene; outside a render (a
single ray, a few vertices) it is the compiled engine only where its kernels are at hand,
so a small call never waits for a first compile.
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Sequence

from ..backend import decide_backend, forced_backend
from ..scene.shapes import SceneObject
from .engine import Engine, RayEngine, builders_needed
from .oracle import NumpyEngine


def ray_kernels(traversals: bool = True) -> tuple:
    """The compiled engine's traversal dispatchers (nearest and any hit; none without
    ``traversals``: the path kernel traverses the BVH itself): what a render on the compiled
    backend needs at hand. The BVH's builders are not among them: a small scene's tree is
    built by their source in Python until they are compiled, and a large scene's build
    announces its own first compile (:func:`spectral.rays.engine.build_tree`)."""
    from . import kernels as K

    return (K.intersect_kernel, K.occluded_kernel) if traversals else ()


def build_engine(objects: Sequence[SceneObject], backend: str = "compiled") -> Engine:
    """An engine over ``objects`` for ``backend`` ("compiled" or "numpy")."""
    return RayEngine(objects) if backend == "compiled" else NumpyEngine(objects)


_ENGINES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_ENGINES_LOCK = threading.Lock()


def _scene_engine(scene, backend: str) -> Engine:
    """The scene's engine of that backend: kept while the scene lives and its objects stay."""
    with _ENGINES_LOCK:
        cached = _ENGINES.get(scene)
        if cached is not None and cached[0] == backend and cached[1] is scene.objects:
            return cached[2]
        engine = build_engine(scene.objects, backend)
        _ENGINES[scene] = (backend, scene.objects, engine)
        return engine


def choose_engine(scene, backend: str) -> Engine:
    """The engine of a render of ``scene`` on ``backend`` ("compiled" or "numpy"), chosen
    at the render's start: later :func:`ray_engine` calls on the scene (every tile's) get
    it."""
    return _scene_engine(scene, backend)


def ray_engine(scene) -> Engine:
    """The scene's engine, built on first use and kept while the scene lives (a render
    builds it once, not per tile): the one :func:`choose_engine` chose for it, unless
    ``SPECTRAL_BACKEND`` now forces the other; for a scene no render chose one for (a
    single ray, a few vertices), the compiled engine where its kernels are at hand, else
    numpy (such a call never waits for a first compile)."""
    forced = forced_backend()
    cached = _ENGINES.get(scene)
    if cached is not None and cached[1] is scene.objects and forced in (None, cached[0]):
        return cached[2]
    kernels = ray_kernels() + builders_needed(scene.objects)
    return _scene_engine(scene, forced or decide_backend(0, kernels))

"""Rays against a scene's shapes: the compiled BVH engine and its numpy reference.

``ray_engine(scene)`` is the scene's engine (built once, kept while the scene lives);
``engine.intersect(origins, directions, t_min, t_max)`` gives each ray's nearest hit
(object index, t, primitive index) and ``engine.occluded(...)`` whether anything lies in
the ray's interval. A render chooses the scene's engine at its start
(``choose_engine(scene, backend)``, by the render's backend: :mod:`spectral.backend`).
"""

from .engine import RayEngine
from .oracle import NumpyEngine
from .selection import build_engine, choose_engine, ray_engine, ray_kernels

__all__ = [
    "NumpyEngine",
    "RayEngine",
    "build_engine",
    "choose_engine",
    "ray_engine",
    "ray_kernels",
]

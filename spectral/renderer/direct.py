"""The ``direct`` integrator: one geometry pass per batch of camera samples feeds every
model.

Each batch the tile loop (:func:`spectral.renderer.render.run_tiles`) hands the transport
is traced once (primary rays, then optional shadow rays per light); the
wavelength-independent Phong factors are computed once and summed with each model's colour
tables, so both models see the same samples, and the film averages them per pixel. Memory
per tile is bounded (``TILE_PIXELS`` rays); the full spectral cube (H, W, Nλ) is held only
when asked for (``keep_spectra``, for a spectral EXR), and
:func:`spectral.io.exr.spectral_exr_bytes` says its size up front.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..backend import tile_threads
from ..colorimetry.projection import Projection
from ..scene.loader import Scene
from ..scene.materials import textured_materials
from . import film
from .film import Samples
from .phong import Evaluation, SurfacePoints, geometric_factors, model_tables, phong_sum, shade
from .raycast import scene_epsilon, trace, visibility
from .tables import (
    PhongProducts,
    background_colours,
    camera_background,
    projected_tables,
    spectral_tables,
)

if TYPE_CHECKING:
    from .render import RenderRequest


@dataclass(frozen=True, eq=False)
class DirectTransport:
    """The direct integrator's transport: each batch of camera rays shaded by
    ``shade_tile`` (:func:`tile_shader`), ``threads`` batches at once (the kernels and numpy
    release the GIL)."""

    shade_tile: Callable[[NDArray[np.float64], NDArray[np.float64]], Samples]
    threads: int

    def __call__(self, o: NDArray[np.float64], d: NDArray[np.float64], sample) -> Samples:
        return self.shade_tile(o, d)


def transport(request: RenderRequest) -> DirectTransport:
    """The direct integrator's :class:`~spectral.renderer.render.Transport` for
    ``request``: each model's colour tables (the spectral model's projected products on the
    fast evaluation, its per-band tables on the reference one), the kept spectra's tables,
    the background, and with a sensor the camera's channel (the spectral model's exact
    fast path through the sensor's exit)."""
    scene, projection, sensor = request.scene, request.projection, request.sensor
    path = request.evaluation
    eps = scene_epsilon(scene, request.camera)
    tables = {m: model_tables(scene, m, path, projection) for m in request.models}
    spectral_ref = spectral_tables(scene) if request.keep_spectra else None
    background = background_colours(scene, projection, request.models)
    if sensor is not None:  # the camera's channel: the spectral model's exact fast path
        tables[film.CAMERA] = projected_tables(spectral_tables(scene), sensor)
        background[film.CAMERA] = camera_background(scene, sensor)
    shade_tile = tile_shader(
        scene, path, projection, tables, spectral_ref, background, eps, request.backend
    )
    return DirectTransport(shade_tile, tile_threads())


def tile_shader(
    scene: Scene,
    path: Evaluation,
    projection: Projection,
    tables: dict[str, PhongProducts],
    spectral_ref: PhongProducts | None,
    background: dict[str, NDArray],
    eps: float,
    backend: str = "compiled",
) -> Callable[[NDArray[np.float64], NDArray[np.float64]], Samples]:
    """The direct integrator's shading of a tile's camera rays (origins, unit directions,
    (n, 3) each) with ``tables[model]`` for each model (and the camera's channel,
    :data:`film.CAMERA`, with a sensor) on the render's ``backend``: compiled
    (:mod:`.direct_kernel`) for the fast evaluation, else :func:`shade_tile_numpy` (the
    reference; also the per-band evaluation's, which runs on the compiled ray engine on
    the compiled backend). The render's ray engine is chosen here
    (:func:`spectral.rays.engine.choose_engine`)."""
    from ..rays.selection import choose_engine

    engine = choose_engine(scene, backend)
    per_band = path == "reference" and "spectral" in tables
    if backend == "compiled" and not per_band:
        from .direct_kernel import CompiledTileShader

        return CompiledTileShader(scene, engine, tables, spectral_ref, background, eps)

    def shade_tile(o: NDArray[np.float64], d: NDArray[np.float64]) -> Samples:
        return shade_tile_numpy(
            scene, path, projection, tables, spectral_ref, background, eps, o, d
        )

    return shade_tile


def shade_tile_numpy(
    scene: Scene,
    path: Evaluation,
    projection: Projection,
    tables: dict[str, PhongProducts],
    spectral_ref: PhongProducts | None,
    background: dict[str, NDArray],
    eps: float,
    o: NDArray[np.float64],
    d: NDArray[np.float64],
) -> Samples:
    """Shade the camera rays o + t·d through numpy, step by step (:func:`trace`,
    :func:`visibility`, :func:`geometric_factors`, :func:`shade`): the reference of
    :class:`spectral.renderer.direct_kernel.CompiledTileShader`."""
    hits = trace(scene, o, d, eps)
    hit = hits.object >= 0
    position = o[hit] + hits.t[hit, None] * d[hit]
    material = textured_materials(scene.materials, scene.objects, hits.object[hit], position)
    points = SurfacePoints(position, hits.normal[hit], material, np.ascontiguousarray(-d[hit]))
    vis = visibility(scene, position, points.normal, eps) if scene.settings.shadows else None
    factors = geometric_factors(points, scene, vis)
    colours = {}
    for model in tables:  # the models, and the camera's channel with a sensor
        tile = np.empty((len(o), len(background[model])))
        tile[~hit] = background[model]
        if model == film.CAMERA:
            tile[hit] = phong_sum(factors, points.material, tables[model])
        else:
            tile[hit] = shade(points, scene, model, path, projection, factors, tables[model])
        colours[model] = tile
    spectra = None
    if spectral_ref is not None:
        spectra = np.empty((len(o), scene.grid.count))
        spectra[~hit] = 0.0 if scene.background is None else scene.background.values
        spectra[hit] = phong_sum(factors, points.material, spectral_ref)
    return Samples(hits.object, colours, spectra)

"""Ray casting renderer: one geometry pass per tile feeds both models.

Each tile of the film (:mod:`.film`) is traced once through the camera's samples (primary
rays, then optional shadow rays per light); the wavelength-independent Phong factors are
computed once and summed with each model's colour tables, so both models see the same
samples, and the film averages them per pixel. Memory per tile is bounded
(``TILE_PIXELS`` rays); the full spectral cube (H, W, Nλ) is held only when asked for
(``keep_spectra``, for a spectral EXR), and :func:`spectral.io.exr.spectral_exr_bytes`
says its size up front.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..backend import tile_threads
from ..colorimetry.projection import Projection
from ..colorimetry.spaces import ColourSpace
from ..errors import SpectralError
from ..rays.first_compile import FIRST_COMPILE_SAMPLES
from ..rgbmodel.inputs import given_rgb_applies, prepare
from ..scene.camera import Camera
from ..scene.loader import Scene
from ..scene.materials import textured_materials
from . import film
from .film import Film
from .phong import (
    ColourTables,
    Model,
    Path,
    SurfacePoints,
    geometric_factors,
    model_tables,
    phong_sum,
    projected_tables,
    shade,
    spectral_tables,
)
from .transport import follows_specular_rays, scene_epsilon, trace, visibility


@dataclass(frozen=True, eq=False)
class RenderResult:
    """Images of one render. ``images[model]`` is (H, W, 3) float32, linear in ``space``
    (classic flavour: unitless; physical: ȳ-weighted spectral radiance,
    W·sr⁻¹·m⁻²·nm⁻¹); ``spectra`` (H, W, Nλ) float32 spectral values when kept (a
    view of band-major storage: ``spectra[..., i]`` is contiguous, the cube is not);
    ``object_id`` (H, W) int32, −1 for background; ``photons`` (H, W, 4) float32 when the
    scene has a ``[sensor]`` (else None): per pixel and exposure, the camera's expected
    photo-electrons of its r, g, b channels (detected photons, before noise and clipping)
    and the photons reaching the pixel over the grid (see
    :class:`~spectral.renderer.film.SensorExit`)."""

    images: dict[str, NDArray[np.float32]]
    spectra: NDArray[np.float32] | None
    object_id: NDArray[np.int32]
    space: ColourSpace
    scene: Scene
    camera: Camera
    seconds: float
    photons: NDArray[np.float32] | None = None

    @classmethod
    def of_film(
        cls, frame: Film, space: ColourSpace, scene: Scene, camera: Camera, started: float
    ) -> RenderResult:
        """The result of a render into ``frame`` that began at ``time.perf_counter()``
        ``started`` (s): the film's images, spectra and object ids."""
        seconds = time.perf_counter() - started
        return cls(
            frame.images, frame.spectra, frame.object_id, space, scene, camera, seconds,
            frame.photons,
        )  # fmt: skip


def render(
    scene: Scene,
    models: tuple[Model, ...] = ("spectral", "rgb"),
    path: Path = "fast",
    space: str | None = None,
    keep_spectra: bool = False,
    camera: Camera | None = None,
    progress: bool | None = None,
) -> RenderResult:
    """Render ``scene`` through its camera (or ``camera``) with each of ``models``.

    ``models``: ``"spectral"``, ``"rgb"`` and, with the path integrator, ``"prefiltered"``
    (the RGB model with each surface's colour taken under the scene's light over the
    light's colour, :func:`spectral.rgbmodel.inputs.prefiltered_colour`).
    ``path`` is the spectral model's path (``"fast"`` exact projection of products, or
    ``"reference"`` per wavelength). ``keep_spectra`` also keeps every pixel's spectrum.
    ``progress``: a bar over the tiles (None: only on a terminal).
    """
    from ..progress import bar as progress_bar

    scene = prepare(scene)  # the RGB the user gave becomes spectra here, not at load
    camera = camera or scene.camera
    if camera is None:
        raise SpectralError(f"{scene.source}: the scene has no [camera] table; add one to render")
    if not scene.objects:
        raise SpectralError(f"{scene.source}: the scene has no [[objects]] to render")
    if "prefiltered" in models and scene.settings.integrator != "path":
        raise SpectralError(
            f'{scene.source}: the prefiltered RGB model renders with integrator = "path" only '
            f'(this scene\'s integrator is "{scene.settings.integrator}")'
        )
    _require_render_memory(scene, camera, models, path, keep_spectra)
    if scene.settings.integrator == "whitted" and follows_specular_rays(scene):
        from .whitted import render_whitted

        return render_whitted(scene, models, space, keep_spectra, camera, progress)
    if scene.settings.integrator == "path":
        from .path import render_path

        return render_path(scene, models, space, keep_spectra, camera, progress)
    started = time.perf_counter()
    projection: Projection = scene.projection(space)
    eps = scene_epsilon(scene, camera)
    tables = {m: model_tables(scene, m, path, projection) for m in models}
    spectral_ref = spectral_tables(scene) if keep_spectra else None
    background = background_colours(scene, projection, models)
    sensor = film.sensor_exit(scene, camera)
    if sensor is not None:  # the camera's channel: the spectral model's exact fast path
        tables[film.CAMERA] = projected_tables(spectral_tables(scene), sensor)
        background[film.CAMERA] = camera_background(scene, sensor)
    frame = Film(camera, models, scene.grid.count if keep_spectra else None, sensor)

    width, height = camera.resolution
    samples = width * height * camera.samples
    shade_tile = tile_shader(
        scene, path, projection, tables, spectral_ref, background, eps, samples
    )

    def render_tile(span: tuple[int, int]) -> None:
        p0, p1 = span
        shaded = shade_tile(*camera.sample_rays(p0, p1))
        frame.add_object_ids(p0, p1, shaded.object)
        for model in tables:  # the models, and the camera's channel with a sensor
            frame.add(model, p0, p1, shaded.colours[model])
        if keep_spectra:
            frame.add_spectra(p0, p1, shaded.spectra)

    # Tiles are independent and write disjoint rows of the film, and a tile's kernels and
    # numpy work release the GIL: a thread per core renders them side by side.
    workers = min(tile_threads(), frame.tile_count())
    pool = ThreadPoolExecutor(workers, "spectral-tiles") if workers > 1 else None
    try:
        done = (
            map(render_tile, frame.tiles())
            if pool is None
            else pool.map(render_tile, frame.tiles())
        )
        bar = progress_bar(done, progress, "render", unit="tile", total=frame.tile_count())
        for _ in bar:
            pass
        bar.close()
    finally:
        if pool is not None:  # on an error or Ctrl-C, the tiles not yet started never start
            pool.shutdown(wait=True, cancel_futures=True)
    return RenderResult.of_film(frame, projection.space, scene, camera, started)


TILE_KERNEL_VARIABLE = "SPECTRAL_TILE_KERNEL"
"""``SPECTRAL_TILE_KERNEL=numpy`` makes the direct integrator shade its tiles through numpy
(:func:`shade_tile_numpy`) with the compiled ray engine too."""


@dataclass(frozen=True, eq=False)
class ShadedTile:
    """A tile's camera samples shaded: ``object`` (n,) the hit object (−1: none),
    ``colours[model]`` (n, 3) in the render's colour unit (the camera's channel: (n, 4)
    photo-electrons and photons, see :class:`film.Film`), ``spectra`` (n, Nλ) when kept."""

    object: NDArray[np.intp]
    colours: dict[str, NDArray[np.float64]]
    spectra: NDArray[np.float64] | None


def tile_shader(
    scene: Scene,
    path: Path,
    projection: Projection,
    tables: dict[str, ColourTables],
    spectral_ref: ColourTables | None,
    background: dict[str, NDArray],
    eps: float,
    camera_samples: int = FIRST_COMPILE_SAMPLES,
) -> Callable[[NDArray[np.float64], NDArray[np.float64]], ShadedTile]:
    """The direct integrator's shading of a tile's camera rays (origins, unit directions,
    (n, 3) each) with ``tables[model]`` for each model (and the camera's channel,
    :data:`film.CAMERA`, with a sensor): compiled (:mod:`.direct_kernel`) for the fast path
    with the compiled ray engine, else :func:`shade_tile_numpy` (the reference; also with
    ``SPECTRAL_TILE_KERNEL=numpy``, and for a render of fewer than
    :data:`FIRST_COMPILE_SAMPLES` ``camera_samples`` while the kernels are not compiled
    yet; ``SPECTRAL_TILE_KERNEL=numba`` forces them, and so the compiled engine). The
    render's ray engine is chosen here (:func:`spectral.rays.engine.choose_engine`)."""
    from ..rays.engine import RayEngine, choose_engine

    choice = os.environ.get(TILE_KERNEL_VARIABLE, "").strip().lower()
    engine = choose_engine(scene, None if choice == "numba" else camera_samples)
    per_band = path == "reference" and "spectral" in tables
    if isinstance(engine, RayEngine) and not per_band and choice != "numpy":
        from .direct_kernel import CompiledTileShader, kernels_compiled

        small = camera_samples < FIRST_COMPILE_SAMPLES
        if choice == "numba" or not small or kernels_compiled():
            return CompiledTileShader(scene, engine, tables, spectral_ref, background, eps)

    def shade_tile(o: NDArray[np.float64], d: NDArray[np.float64]) -> ShadedTile:
        return shade_tile_numpy(
            scene, path, projection, tables, spectral_ref, background, eps, o, d
        )

    return shade_tile


def shade_tile_numpy(
    scene: Scene,
    path: Path,
    projection: Projection,
    tables: dict[str, ColourTables],
    spectral_ref: ColourTables | None,
    background: dict[str, NDArray],
    eps: float,
    o: NDArray[np.float64],
    d: NDArray[np.float64],
) -> ShadedTile:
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
    return ShadedTile(hits.object, colours, spectra)


def _require_render_memory(scene: Scene, camera: Camera, models, path, keep_spectra) -> None:
    """Refuse, before allocating, a render whose arrays and tile temporaries cannot fit."""
    from ..memory import render_memory, require_memory

    width, height = camera.resolution
    bands = scene.grid.count
    need = render_memory(
        width,
        height,
        bands,
        tuple(models),
        keep_spectra,
        path == "reference",
        samples=camera.samples,
    )
    kept = f", keeping {bands} bands per pixel" if keep_spectra else ""
    require_memory(
        need.arrays + need.rendering,
        f"a {width}x{height} render ({', '.join(models)}{kept})",
        "render at a smaller resolution"
        + (", on a coarser grid or without the spectral image" if keep_spectra else ""),
    )


def camera_background(scene: Scene, sensor: film.SensorExit) -> NDArray[np.float64]:
    """Photo-electrons and photons (4,) of a camera sample that hits nothing: the
    background through the sensor (the spectral background; none is black)."""
    return np.zeros(4) if scene.background is None else film.develop(scene.background, sensor)


def background_colours(scene: Scene, projection: Projection, models) -> dict[str, NDArray]:
    out = {}
    given = scene.background_rgb is not None and given_rgb_applies(scene, projection)
    for model in models:
        if scene.background is None:
            out[model] = np.zeros(3)
        elif model == "rgb" and given:
            out[model] = scene.background_rgb
        else:
            out[model] = film.develop(scene.background, projection)
    return out

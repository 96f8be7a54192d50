"""The render skeleton: one ``render`` for every integrator, one tile loop.

:func:`render` checks the request once (camera, objects, models, memory, the sensor's
development), prepares the scene, picks the integrator from :data:`INTEGRATORS` by the
scene's ``[settings] integrator`` and asks it for its transport: a callable that turns a
batch of camera samples (origins, unit directions, (n, 3) each, and their sample ids)
into :class:`~spectral.renderer.film.Samples` — every model's colour, the camera's channel
with a sensor, the spectra when kept. The one tile loop (:func:`render_tiles`) owns what
is the same for all of them: the film's tiles, the threads that render them, the progress
bar, cancellation on an error or Ctrl-C, and the result.

A new integrator is one module with a ``transport(request)`` function and one line in
:data:`INTEGRATORS` (loaded on first use, so a render imports only its own integrator).
"""

from __future__ import annotations

import importlib
import inspect
import sys
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..backend import compile_notice, decide_backend, run_interruptibly, share_cores
from ..colorimetry.projection import Projection
from ..colorimetry.spaces import ColourSpace
from ..display_hooks import call_hook
from ..errors import SpectralError
from ..io.exr import bispectral_exr_bytes, spectral_exr_bytes
from ..memory import require_memory
from ..rgbmodel.fluorescence import RGB_MODELS
from ..rgbmodel.inputs import prepare
from ..scene.camera import Camera, pass_sample_ids
from ..scene.loader import Scene
from ..scene.materials import refuse_films
from ..scene.shapes import Mesh
from . import film
from .film import TILE_PIXELS, Film, Samples
from .phong import Evaluation, Model


@dataclass(frozen=True, eq=False)
class RenderResult:
    """
    Images of one render, as :func:`render` returns them.

    ``images[model]`` is (H, W, 3) float32, linear in ``space``
    (classic flavour: unitless; physical: ȳ-weighted spectral radiance,
    W·sr⁻¹·m⁻²·nm⁻¹); ``spectra`` (H, W, Nλ) float32 spectral values when kept (a
    view of band-major storage: ``spectra[..., i]`` is contiguous, the cube is not);
    ``object_id`` (H, W) int32, −1 for background; ``photons`` (H, W, 4) float32 when the
    scene has a ``[sensor]`` (else None): per pixel and exposure, the camera's expected
    photo-electrons of its r, g, b channels (detected photons, before noise and clipping)
    and the photons reaching the pixel over the grid (see
    :class:`~spectral.renderer.film.SensorExit`); ``seconds`` the render's wall time (s).

    Parameters
    ----------
    images : dict of str to numpy.ndarray
        Per model name (``"spectral"``, ``"rgb"``, ``"prefiltered"``), the (H, W, 3)
        float32 linear image.
    spectra : numpy.ndarray or None
        (H, W, Nλ) float32 spectral values with ``keep_spectra``, else None.
    object_id : numpy.ndarray
        (H, W) int32 index into ``scene.objects`` of what each pixel sees, −1 background.
    space : ColourSpace
        The images' colour space.
    scene : Scene
        The scene rendered (its RGB inputs made into spectra).
    camera : Camera
        The camera rendered through.
    seconds : float
        Wall time, s.
    photons : numpy.ndarray or None, optional
        (H, W, 4) float32 expected photo-electrons (r, g, b) and photons with a
        ``[sensor]``; default None.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    >>> result = sp.render(scene, camera=scene.camera.with_resolution(8, 6), progress=False)
    >>> sorted(result.images), result.images["rgb"].shape, result.images["rgb"].dtype
    (['rgb', 'spectral'], (6, 8, 3), dtype('float32'))
    >>> result.object_id.shape, result.space.name, result.spectra is None
    ((6, 8), 'srgb-linear', True)
    """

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

    def probe(self, x: int, y: int) -> Any:
        """The pixel (``x`` across, ``y`` down from the top left) as the comparison page
        of this render's files shows it (:class:`~spectral.analysis.probe.Probe`): each
        model's linear values and xy, the ΔE 2000 of the RGB model against the spectral
        model, the object under it, its spectrum when kept. A SpectralError outside the
        image."""
        return call_hook("render_probe", self, x, y)  # spectral.notebook (a higher layer)

    def _repr_png_(self) -> bytes:
        """Jupyter's picture of the render: its PNG preview as ``save_render`` writes it
        (both models: spectral | RGB | ΔE 2000), with the scene's ``[display]``."""
        return call_hook("render_png", self)  # spectral.notebook (a higher layer)

    def _repr_html_(self) -> str | None:
        """Jupyter's rich view of the render: the comparison page of ``spectral view``
        (wipe, probe, ΔE map; relighting for a direct render) in an iframe, or None when
        that page would pass :data:`spectral.notebook.HTML_MAX_BYTES` (Jupyter then shows
        :meth:`_repr_png_`)."""
        return call_hook("render_html", self)  # spectral.notebook (a higher layer)


@dataclass(frozen=True, eq=False)
class RenderRequest:
    """What an integrator's transport is made for: the prepared ``scene``, the ``models``,
    the spectral model's ``evaluation`` (``"fast"`` or ``"reference"``), the film's
    ``projection`` (observer and output ``space``, None: the scene's), ``keep_spectra``,
    the ``camera``, the camera's exit ``sensor`` (None without a ``[sensor]``) and
    ``camera_samples`` (pixels × samples per pixel), and the ``backend`` every stage runs
    on ("numpy" or "compiled", decided once: :func:`render_backend`)."""

    scene: Scene
    models: tuple[Model, ...]
    evaluation: Evaluation
    projection: Projection
    space: str | None
    keep_spectra: bool
    camera: Camera
    sensor: film.SensorExit | None
    camera_samples: int
    backend: str


def render_backend(integrator: str, camera_samples: int, scene: Scene | None = None) -> str:
    """The backend of a render of ``scene`` with ``integrator`` of ``camera_samples``
    camera samples: :func:`spectral.backend.decide_backend` over the kernels that
    integrator runs. Its ``numpy_sooner`` does not hold for a scene whose meshes the numpy
    ray engine would first import trimesh for (:func:`numpy_engine_imports_trimesh`:
    0.3-0.7 s, more than numba's set-up; the Cornell box at 32×32, 4 spp: 0.43 s compiled
    from the cache, 0.74 s on numpy)."""
    chosen = INTEGRATORS[integrator]
    sooner = chosen.numpy_sooner
    if scene is not None and numpy_engine_imports_trimesh(scene):
        sooner = 0
    return decide_backend(camera_samples, lambda: chosen.compiled_kernels(scene), sooner)


def numpy_engine_imports_trimesh(scene: Scene) -> bool:
    """Whether the numpy ray engine would import trimesh for ``scene`` (its meshes' ray
    intersector): the scene has meshes and trimesh is not imported (plain OBJ meshes are
    read without it)."""
    return "trimesh" not in sys.modules and any(isinstance(o, Mesh) for o in scene.objects)


class Transport(Protocol):
    """An integrator's light transport for one render: called with a batch of camera rays
    (origins, unit directions, (n, 3) float64 each) and their sample ids (n,) int64, it
    returns their :class:`~spectral.renderer.film.Samples`. ``threads``: how many batches
    the tile loop may run at once (1 for a transport whose kernels spread one batch over
    the cores themselves). A transport may also name ``tile_rays``, the camera rays per
    batch it takes at most (default :data:`~spectral.renderer.film.TILE_PIXELS`)."""

    threads: int

    def __call__(
        self, o: NDArray[np.float64], d: NDArray[np.float64], sample: NDArray[np.int64]
    ) -> Samples: ...


def _load(where: str):
    module, name = where.split(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class Integrator:
    """A registered integrator: ``transport`` the ``"module:function"`` that makes its
    :class:`Transport` from a :class:`RenderRequest`, ``models`` the models it renders,
    ``kernels`` the ``"module:function"`` giving the numba dispatchers it runs on the
    compiled backend besides the ray engine's (None: only those), ``compile_cpu_s`` about
    how long their first compile takes, together with the ray engine's (CPU s, on this
    project's 2-core machines: ``scripts/bench_startup.py --compile``; or the
    ``"module:function"`` giving it for a scene: :meth:`compile_seconds`), ``numpy_sooner``
    the camera samples below which its numpy reference finishes a whole render before
    numba has set itself up in a fresh process (0.15-0.3 s: its import and first dispatch,
    even from the cache; :func:`spectral.backend.decide_backend`), ``ray_traversals`` whether it
    casts rays through the ray engine's traversal kernels (False: its own kernels traverse
    the engine's BVH, and only its build is needed)."""

    transport: str | Callable[[RenderRequest], Transport]
    models: tuple[str, ...] = ("spectral", *RGB_MODELS)
    kernels: str | None = None
    compile_cpu_s: float | str = 6.0
    numpy_sooner: int = 0
    ray_traversals: bool = True

    def load(self) -> Callable[[RenderRequest], Transport]:
        return self.transport if callable(self.transport) else _load(self.transport)

    def compile_seconds(self, scene: Scene | None = None) -> float:
        """About how long the first compile of this integrator's kernels takes, CPU s (for
        ``scene``, where ``compile_cpu_s`` names a function of it)."""
        if isinstance(self.compile_cpu_s, str):
            return float(_load(self.compile_cpu_s)(scene))
        return float(self.compile_cpu_s)

    def compiled_kernels(self, scene: Scene | None = None) -> tuple:
        """Every numba dispatcher a compiled render with this integrator runs; of ``scene``,
        where its ``kernels`` function takes one (the path kernel's form for that scene,
        :class:`spectral.backend.KernelForm`)."""
        from ..rays.engine import builders_needed
        from ..rays.selection import ray_kernels
        from ..scene import camera_kernel

        own = ()
        if self.kernels:
            given = _load(self.kernels)
            takes_scene = scene is not None and len(inspect.signature(given).parameters) > 0
            own = tuple(given(scene) if takes_scene else given())
        builders = builders_needed(scene.objects) if scene is not None else ()
        return ray_kernels(self.ray_traversals) + builders + camera_kernel.kernels() + own


INTEGRATORS: dict[str, Integrator] = {
    "direct": Integrator(
        "spectral.renderer.direct:transport",
        kernels="spectral.renderer.direct_kernel:kernels",
        compile_cpu_s=8.0,
        numpy_sooner=1 << 18,  # measured: 320x240 0.30 s on numpy, 0.48 s compiled
    ),
    "whitted": Integrator(
        "spectral.renderer.whitted:transport", compile_cpu_s=6.0, numpy_sooner=1 << 16
    ),  # glass_spheres 64x48x4: 0.86 s on numpy, 1.10 s compiled
    "path": Integrator(
        "spectral.renderer.path:transport",
        ("spectral", *RGB_MODELS, "prefiltered"),
        "spectral.renderer.path_compiled:kernels",
        compile_cpu_s="spectral.renderer.path_compiled:compile_cpu_s",
        numpy_sooner=1 << 13,  # the Cornell box 32x32x16: 0.35 s on numpy, 0.31 s compiled
        ray_traversals=False,
    ),
}
"""The integrators by the name ``[settings] integrator`` gives."""


def register_integrator(name: str, integrator: Integrator, max_depth: int = 8) -> None:
    """Make ``integrator`` the one that renders scenes whose ``[settings] integrator`` is
    ``name`` (scene files may give the name from then on; ``max_depth`` its default most
    surface hits per path)."""
    from ..scene import settings

    INTEGRATORS[name] = integrator
    if name not in settings.INTEGRATORS:
        settings.INTEGRATORS.append(name)
    settings.DEFAULT_MAX_DEPTH.setdefault(name, max_depth)


def integrator_name(scene: Scene) -> str:
    """The integrator that renders ``scene``: its ``[settings] integrator``, except that a
    whitted scene without a material that sends on a reflected or refracted ray renders
    through ``direct`` (the same image, tested, at the direct cost)."""
    name = scene.settings.integrator
    if name == "whitted" and not any(m.specular_ray for m in scene.materials):
        return "direct"
    return name


def check_models(scene: Scene, models: tuple[str, ...]) -> None:
    """Refuse models the scene's integrator does not render (the one place they are
    checked)."""
    name = scene.settings.integrator
    known = INTEGRATORS[name].models
    for model in models:
        if model in known:
            continue
        only = [n for n, i in INTEGRATORS.items() if model in i.models]
        if only:
            label = "prefiltered RGB" if model == "prefiltered" else model
            raise SpectralError(
                f"{scene.source}: the {label} model renders with integrator = "
                + " or ".join(f'"{n}"' for n in only)
                + f' only (this scene\'s integrator is "{name}")'
            )
        raise SpectralError(
            f"{scene.source}: unknown model {model!r}: expected one of {', '.join(known)}"
        )


# Temporaries, bytes (measured, rounded up):
TILE_BYTES_PER_PIXEL = 400  # rays, hits, geometric factors and RGB shading of a tile pixel
TILE_BYTES_PER_SAMPLE = 24  # per tile pixel and band: per-wavelength shading (float64)
RGB_EXR_BYTES_PER_PIXEL = 20  # the EXR writer's contiguous R, G, B and objectId planes
PNG_BYTES_PER_PIXEL = 200  # a single-image PNG preview: exposure, matrix, encoding (float64)
DELTA_E_BYTES_PER_PIXEL = 400  # ΔE 2000 between the models: CIELAB of both (float64)
SENSOR_FILM_BYTES_PER_PIXEL = 16  # the film's photo-electrons r, g, b and photons (float32)
SENSOR_CAPTURE_BYTES_PER_PIXEL = 8 * (3 + 3 + 3 + 3 + 3) + 8 * 2 + 8 * 6
"""The camera's capture per pixel, float64 (:func:`spectral.sensor.capture.capture`): the
mosaic and the raw (3 values each without a CFA), the demosaiced camera RGB, the processed
and the matrix-only images; the two camera-vs-eye ΔE maps and the scaled copies of the
images they compare (ΔE itself runs in bounded chunks): 184 B, 381 MB at 1920×1080."""
BISPECTRAL_EXR_OVERHEAD = 1.75
"""A bispectral EXR's write peaks at this many times its planes' bytes (measured: 400×300
on 41 bands, 396 MiB of float32 planes, peaked 655 MiB above the process before it)."""
MARGIN = 0.06  # added to the sum of arrays and temporaries (see RenderMemory.peak)


@dataclass(frozen=True)
class RenderMemory:
    """Bytes a render needs: ``arrays`` (images, object ids, spectral cube) held throughout,
    ``rendering`` the temporaries while tiles are shaded, ``saving`` the temporaries while
    the files are written."""

    arrays: int
    rendering: int
    saving: int

    @property
    def peak(self) -> int:
        """The most held at once, bytes, with a margin for the allocator and the libraries
        (a 1920x1080, 1 nm render with a spectral EXR measured 3% above the sum)."""
        return int((self.arrays + max(self.rendering, self.saving)) * (1 + MARGIN))


def render_memory(
    width: int,
    height: int,
    bands: int,
    models: tuple[str, ...],
    keep_spectra: bool = False,
    reference: bool = False,
    half: bool = False,
    png: bool = False,
    samples: int = 1,
    sensor: bool = False,
    bispectral: bool = False,
) -> RenderMemory:
    """Memory of a ``width`` × ``height`` render on ``bands`` wavelengths with ``models``;
    ``keep_spectra`` for a spectral EXR (the cube is kept, and written with ``half`` as
    float16 copies), ``reference`` for the per-wavelength path, ``png`` for a preview;
    ``samples`` camera rays per pixel (a tile's temporaries are per ray); ``sensor`` for a
    camera sensor (the film's electrons, and the capture made before the files are
    written); ``bispectral`` for a bispectral EXR (its Nλ(Nλ + 1)/2 + 3 planes, held at
    once while it is written, and the writer's buffers:
    :data:`BISPECTRAL_EXR_OVERHEAD`)."""
    pixels = width * height
    arrays = pixels * (3 * 4 * len(models) + 4 + (SENSOR_FILM_BYTES_PER_PIXEL if sensor else 0))
    if keep_spectra:
        arrays += spectral_exr_bytes(height, width, bands)
    tile = min(pixels * samples, TILE_PIXELS)  # rays per tile
    per_tile_pixel = TILE_BYTES_PER_PIXEL * len(models)
    if keep_spectra or reference:
        per_tile_pixel += TILE_BYTES_PER_SAMPLE * bands
    both = len(models) > 1
    saving = [RGB_EXR_BYTES_PER_PIXEL * pixels]
    if both:
        saving.append(DELTA_E_BYTES_PER_PIXEL * pixels)  # the comparison PNG is small
    elif png:
        saving.append(PNG_BYTES_PER_PIXEL * pixels)
    if keep_spectra and half:
        saving.append(spectral_exr_bytes(height, width, bands, half=True))
    if bispectral:
        planes = bispectral_exr_bytes(height, width, bands, half)
        saving.append(int(planes * BISPECTRAL_EXR_OVERHEAD))
    capture = SENSOR_CAPTURE_BYTES_PER_PIXEL * pixels if sensor else 0  # held while writing
    return RenderMemory(arrays, tile * per_tile_pixel, max(saving) + capture)


def check_development(scene: Scene, camera: Camera, space: str | None) -> None:
    """Refuse, before the render, a camera that cannot develop it (a located error: see
    :mod:`spectral.sensor.development`); nothing to check without a ``[sensor]``."""
    if scene.sensor is not None:
        from ..sensor.development import plan_development

        plan_development(scene, camera, space)


def require_render_memory(
    scene: Scene, camera: Camera, models, evaluation: Evaluation, keep_spectra: bool
) -> None:
    """Refuse, before allocating, a render whose arrays and tile temporaries cannot fit."""
    width, height = camera.resolution
    bands = scene.grid.count
    need = render_memory(
        width,
        height,
        bands,
        tuple(models),
        keep_spectra,
        evaluation == "reference",
        samples=camera.samples,
    )
    kept = f", keeping {bands} bands per pixel" if keep_spectra else ""
    require_memory(
        need.arrays + need.rendering,
        f"a {width}x{height} render ({', '.join(models)}{kept})",
        "render at a smaller resolution"
        + (", on a coarser grid or without the spectral image" if keep_spectra else ""),
    )


def render(
    scene: Scene,
    models: tuple[Model, ...] = ("spectral", "rgb"),
    evaluation: Evaluation = "fast",
    space: str | None = None,
    keep_spectra: bool = False,
    camera: Camera | None = None,
    progress: bool | None = None,
    *,
    path: Evaluation | None = None,
) -> RenderResult:
    """
    Render ``scene`` through its camera (or ``camera``) with each of ``models``.

    ``models``: ``"spectral"``, ``"rgb"`` and, with the path integrator, ``"prefiltered"``
    (the RGB model with each surface's colour taken under the scene's light over the
    light's colour, :func:`spectral.rgbmodel.inputs.prefiltered_colour`).
    ``evaluation`` is the spectral model's evaluation in the direct integrator (``"fast"``:
    the exact projection of products, or ``"reference"``: per wavelength; ``path=`` is its
    former name, still accepted). ``space``: the output colour space (default the
    scene's). ``keep_spectra`` also keeps every pixel's spectrum. ``progress``: a bar over
    the tiles (None: only on a terminal).

    The integrator is the scene's ``[settings] integrator`` (direct, whitted or path);
    the engine is numpy or compiled (numba) by the size of the render, or as
    ``SPECTRAL_BACKEND`` forces it.

    Parameters
    ----------
    scene : Scene
        The scene; it needs ``[[objects]]`` and a camera (its own, or ``camera``).
    models : tuple of str, optional
        Models to render: ``"spectral"``, ``"rgb"``, ``"prefiltered"`` (path integrator);
        default ``("spectral", "rgb")``.
    evaluation : {"fast", "reference"}, optional
        The spectral model's evaluation in the direct integrator; default ``"fast"``.
    space : str, optional
        The output colour space; default None (the scene's ``[settings] space``).
    keep_spectra : bool, optional
        Also keep every pixel's spectrum (``RenderResult.spectra``); default False.
    camera : Camera, optional
        Renders through this camera instead of the scene's; default None.
    progress : bool or None, optional
        A progress bar over the tiles; None: only on a terminal.
    path : {"fast", "reference"}, optional
        Keyword only: the former name of ``evaluation``; it wins when given.

    Returns
    -------
    RenderResult
        The images (H, W, 3) float32 per model, object ids, optional spectra.

    Raises
    ------
    SpectralError
        If the scene has no camera or no objects, a model is unknown or not available with
        the scene's integrator, the render would not fit in memory, or the scene's
        ``[sensor]`` cannot develop it.

    Examples
    --------
    The ColorChecker scene at 8×6 pixels, keeping the spectra:

    >>> import numpy as np
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("colorchecker"))
    >>> small = scene.camera.with_resolution(8, 6)
    >>> result = sp.render(scene, camera=small, keep_spectra=True, progress=False)
    >>> result.images["spectral"].shape, result.spectra.shape
    ((6, 8, 3), (6, 8, 61))
    >>> int(result.object_id[3, 4]), scene.objects[22].label  # doctest: +ELLIPSIS
    (22, ...)
    >>> delta_e = sp.delta_e(result.images["spectral"], result.images["rgb"])
    >>> delta_e.shape, round(float(delta_e.max()), 3)  # D65 in sRGB: the models agree
    ((6, 8), 0.0)
    """
    if path is not None:
        evaluation = path
    if camera is None:
        camera = scene.camera
    if camera is None:
        raise SpectralError(f"{scene.source}: the scene has no [camera] table; add one to render")
    if not scene.objects:
        raise SpectralError(f"{scene.source}: the scene has no [[objects]] to render")
    models = tuple(models)
    check_models(scene, models)
    require_render_memory(scene, camera, models, evaluation, keep_spectra)
    started = time.perf_counter()
    scene = prepare(scene)  # the RGB the user gave becomes spectra here, not at load
    check_development(scene, camera, space)
    width, height = camera.resolution
    samples = width * height * camera.samples
    name = integrator_name(scene)
    refuse_films(scene.materials, scene.objects, name)  # a registered one may take none
    request = RenderRequest(
        scene, models, evaluation, scene.projection(space), space, keep_spectra, camera,
        film.sensor_exit(scene, camera), samples, render_backend(name, samples, scene),
    )  # fmt: skip
    transport = make_transport(
        name, request.backend, camera, progress, lambda: INTEGRATORS[name].load()(request), scene
    )
    frame = Film(
        camera, models, scene.grid.count if keep_spectra else None, request.sensor,
        getattr(transport, "tile_rays", None),
    )  # fmt: skip
    render_tiles(frame, transport, progress, request.backend == "compiled")
    return RenderResult.of_film(frame, request.projection.space, scene, camera, started)


def make_transport(
    name: str,
    backend: str,
    camera: Camera,
    progress: bool | None,
    make: Callable[[], Transport],
    scene: Scene | None = None,
) -> Transport:
    """The transport ``make()`` builds for integrator ``name`` (of ``scene``: the kernels'
    forms it runs). On the compiled ``backend`` with kernels not yet at hand, the first
    compile is announced
    (:func:`spectral.backend.compile_notice`) and done here, on one camera sample, before
    any tile or pass starts, on a helper thread (:func:`spectral.backend.run_interruptibly`:
    SIGTERM or Ctrl-C stops the command at once)."""
    if backend != "compiled":
        return make()
    integrator = INTEGRATORS[name]
    kernels = integrator.compiled_kernels(scene)
    what = f"the {name} integrator's kernels"

    def first_compile() -> Transport:
        from ..rays.engine import builders_needed, compile_builders

        transport = make()
        o, d = camera.sample_rays(0, 1, compiled=True)
        transport(o, d, pass_sample_ids(np.arange(1), 0, camera.samples).ravel())
        if scene is not None and builders_needed(scene.objects):
            compile_builders()  # here, not where Embree's unsure rays first need the BVH
        return transport

    about = integrator.compile_seconds(scene)
    with compile_notice(what, about, kernels, progress) as compiling:
        # On a helper thread, so that a signal stops the command at once, not after it.
        return run_interruptibly(first_compile) if compiling else make()


def render_tiles(
    frame: Film, transport: Transport, progress: bool | None, compiled: bool = False
) -> None:
    """Every tile of ``frame`` through ``transport``: its camera samples
    (:meth:`~spectral.scene.camera.Camera.sample_rays`, ids of sample 0 on; ``compiled``:
    through the camera's kernel, on the compiled backend) into the film, by
    :func:`run_tiles`."""
    camera = frame.camera

    def rays(p0: int, p1: int):
        o, d = camera.sample_rays(p0, p1, compiled)
        return o, d, pass_sample_ids(np.arange(p0, p1), 0, camera.samples).ravel()

    run_tiles(frame.tiles(), frame.tile_count(), rays, frame.add_samples, transport, progress)


def run_tiles(
    spans: Iterable[tuple[int, int]],
    count: int,
    rays: Callable[[int, int], tuple[NDArray, NDArray, NDArray]],
    store: Callable[[int, int, Samples], None],
    transport: Transport,
    progress: bool | None,
) -> None:
    """The one tile loop, of a render and of a progressive pass: for each of the ``count``
    pixel ranges ``spans``, ``store(p0, p1, transport(*rays(p0, p1)))``, on up to
    ``transport.threads`` threads, with a progress bar over the tiles; an error or Ctrl-C
    in any tile stops the rest (tiles not yet started never start)."""
    from threadpoolctl import threadpool_limits

    from ..progress import bar as progress_bar

    failed = threading.Event()

    def render_tile(span: tuple[int, int]) -> None:
        if failed.is_set():  # a tile failed (or Ctrl-C): the queued ones start no work
            return
        share_cores(workers)  # this tile's kernels take their share of the cores
        p0, p1 = span
        try:
            store(p0, p1, transport(*rays(p0, p1)))
        except BaseException:
            failed.set()
            raise

    # Tiles are independent and write disjoint rows of the film, and a tile's kernels and
    # numpy work release the GIL: a thread per core renders them side by side. BLAS (a
    # tile's projections are matrix products) gets one thread: the kernels already keep
    # every core busy, and OpenBLAS's idle threads spin after each product, taking a core
    # from them (a third of the CPU time of a path render on 2 cores; bench_path.py).
    workers = min(transport.threads, count)
    pool = ThreadPoolExecutor(workers, "spectral-tiles") if workers > 1 else None
    blas = threadpool_limits(1, user_api="blas")
    try:
        done = map(render_tile, spans) if pool is None else pool.map(render_tile, spans)
        bar = progress_bar(done, progress, "render", unit="tile", total=count)
        for _ in bar:
            pass
        bar.close()
    except BaseException:  # Ctrl-C in this thread: the running tiles end at their next start
        failed.set()
        raise
    finally:
        if pool is not None:  # on an error or Ctrl-C, the tiles not yet started never start
            pool.shutdown(wait=True, cancel_futures=True)
        blas.restore_original_limits()

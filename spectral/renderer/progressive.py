"""Progressive path renders: passes of samples, a convergence estimate, time budgets, and
passes sent to a Dask cluster.

A pass gives every pixel K more samples (``pass_samples``, or K chosen so that a pass takes
about :data:`PASS_SECONDS`). Sample s of pixel p always has the same camera position
(:meth:`spectral.scene.camera.Camera.pass_offsets`) and the same path random numbers (the
path integrator's samplers are keyed by the sample id ``p · 2**SAMPLE_BITS + s``), so the
image does not depend on how the samples are split into passes, nor on where the passes
run: passes return per-pixel sums (:class:`FilmSums`), which add up, and the image is the
sum over the sample count (each pass weighted by its samples). Sums of different splits
differ only in the order of float64 additions.

Convergence: the film keeps, per pixel, the sum and the sum of squares of the samples' Y
(the luminance of the first model, spectral when rendered), not two half-buffers: with
``sampler = "independent"`` the samples of a pixel are independent, so the sample variance
gives the standard error of the pixel's mean directly with n − 1 degrees of freedom (a
half-buffer difference has one per pixel, and doubles the image memory). With the sobol
sampler (the default) a pixel's samples are stratified, not independent: the same
estimate usually overstates the error, so ``target_noise`` usually stops late. It is not
a bound: Owen's bound for scrambled (0,m,2)-nets is a variance ≤ 2σ²/n, so a pixel's
true error may exceed the estimate by up to √2 (and a render can then stop early).
:func:`relative_noise` summarises it as the :data:`NOISE_PERCENTILE`-th percentile, over
the pixels that see an object, of the relative standard error se(Ȳ)/Ȳ.

Stopping: after the pass that reaches the sample count (``camera.samples``), that crosses
``seconds``, that brings the noise estimate to ``target_noise`` or below, or that was
running when SIGINT came (a second SIGINT raises KeyboardInterrupt at once).
"""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..scene.camera import Camera, pass_sample_ids
from ..scene.loader import Scene
from ..sweep import (
    ClusterError,
    completed,
    dask_client,
    dask_timeout,
    failure_reason,
    require_workers,
    scheduler_label,
)
from . import film
from .film import TILE_PIXELS
from .path import PathSetup, PathTransport, path_setup
from .phong import Model
from .raycast import trace
from .render import (
    RenderResult,
    check_development,
    make_transport,
    render_backend,
    require_render_memory,
    run_tiles,
)

PASS_SECONDS = 1.5
"""Wall time a pass aims at when ``pass_samples`` is not given (s)."""
_clock = time.perf_counter  # wall time (s): the budget's clock
NOISE_PERCENTILE = 90.0
"""The percentile of per-pixel relative standard errors that the noise estimate reports."""


@dataclass(eq=False)
class FilmSums:
    """Per-pixel sums of ``samples`` samples per pixel (P = H·W pixels, row-major):
    ``colour[model]`` (P, 3) of the models' linear colours (and, with a sensor,
    ``colour[CAMERA]`` (P, 4) of the camera's photo-electrons and photons), ``spectra``
    (P, Nλ) of spectral radiance when kept (W·sr⁻¹·m⁻²·nm⁻¹), ``y`` and ``y2`` (P,) of
    the noise model's Y and Y²; ``seconds`` the wall time spent making them (s). float64
    throughout."""

    samples: int
    colour: dict[str, NDArray[np.float64]]
    spectra: NDArray[np.float64] | None
    y: NDArray[np.float64]
    y2: NDArray[np.float64]
    seconds: float = 0.0

    def add(self, other: FilmSums) -> None:
        """Add ``other``'s samples to these (in place)."""
        self.samples += other.samples
        for model, values in other.colour.items():
            self.colour[model] += values
        if self.spectra is not None:
            self.spectra += other.spectra
        self.y += other.y
        self.y2 += other.y2
        self.seconds += other.seconds


def film_bytes(pixels: int, models: tuple[str, ...], bands: int | None) -> int:
    """Memory (bytes) of a progressive film of ``pixels`` pixels: its :class:`FilmSums` and
    the sums of the pass being added to them (float64 each)."""
    return 2 * 8 * pixels * (3 * len(models) + 2 + (bands or 0))


def noise_model(models: tuple[str, ...]) -> str:
    """The model whose Y the convergence estimate follows: spectral when rendered."""
    return "spectral" if "spectral" in models else models[0]


def noise_weights(setup: PathSetup, model: str) -> NDArray[np.float64]:
    """Weights (C,) of the radiance columns whose sum is ``model``'s Y (the Y row of the
    output space's RGB → XYZ matrix, through the projection for the spectral model)."""
    y_row = setup.projection.space.matrix_to_xyz[1]  # Y of the RGB model's linear colour
    weights = np.zeros(setup.tables.background.shape[-1])
    columns = setup.columns[model]
    weights[columns] = setup.projection.matrix @ y_row if model == "spectral" else y_row
    return weights


def render_samples(
    setup: PathSetup,
    camera: Camera,
    models: tuple[Model, ...],
    keep_spectra: bool,
    start: int,
    stop: int,
) -> FilmSums:
    """The sums of the samples [start, stop) of every pixel: one pass (a Dask task too)."""
    began = _clock()
    width, height = camera.resolution
    pixels, k = width * height, stop - start
    y_model = noise_model(models)
    channels = list(models) + ([film.CAMERA] if setup.sensor is not None else [])
    colour = {m: np.zeros((pixels, 4 if m == film.CAMERA else 3)) for m in channels}
    spectra = np.zeros((pixels, setup.scene.grid.count)) if keep_spectra else None
    y, y2 = np.zeros(pixels), np.zeros(pixels)
    transport = PathTransport(setup, models, keep_spectra, k, noise_weights(setup, y_model))
    per_tile = max(1, TILE_PIXELS // k)
    spans = [(p0, min(pixels, p0 + per_tile)) for p0 in range(0, pixels, per_tile)]

    def rays(p0: int, p1: int):
        o, d = camera.pass_rays(p0, p1, start, stop, setup.backend == "compiled")
        return o, d, pass_sample_ids(np.arange(p0, p1), start, stop).ravel()

    def store(p0: int, p1: int, samples) -> None:  # the pass's per-pixel sums
        for model, summed in samples.colours.items():
            if model == film.CAMERA:
                summed = setup.sensor.off_axis(summed, p0, p1)
            colour[model][p0:p1] = summed
        y[p0:p1], y2[p0:p1] = samples.luminance[:, 0], samples.luminance[:, 1]
        if spectra is not None:
            spectra[p0:p1] = samples.spectra

    run_tiles(spans, len(spans), rays, store, transport, False)
    return FilmSums(k, colour, spectra, y, y2, _clock() - began)


def relative_noise(sums: FilmSums, object_id: NDArray[np.integer]) -> float:
    """The convergence estimate of ``sums``: the :data:`NOISE_PERCENTILE`-th percentile,
    over the pixels whose object id is not −1 (every pixel when none is), of the relative
    standard error of the pixel's mean Y, se/Ȳ (unitless; pixels with Ȳ ≤ 0 left out).
    Infinite with fewer than 2 samples per pixel."""
    n = sums.samples
    if n < 2:
        return float("inf")
    mean = sums.y / n
    var = np.maximum(sums.y2 - sums.y * mean, 0.0) / (n - 1)
    se = np.sqrt(var / n)
    keep = object_id.reshape(-1) >= 0
    if not keep.any():
        keep = np.ones_like(keep)
    keep &= mean > 0
    if not keep.any():
        return 0.0
    return float(np.percentile(se[keep] / mean[keep], NOISE_PERCENTILE))


def pixel_standard_error(sums: FilmSums) -> NDArray[np.float64]:
    """Standard error (P,) of each pixel's mean Y, in Y's unit (NaN below 2 samples)."""
    n = sums.samples
    if n < 2:
        return np.full(sums.y.shape, np.nan)
    var = np.maximum(sums.y2 - sums.y * (sums.y / n), 0.0) / (n - 1)
    return np.sqrt(var / n)


@dataclass(eq=False)
class Progressive:
    """A progressive render's outcome: ``result`` (the images of every sample made),
    ``sums`` the film's sums, ``passes``, ``noise`` (:func:`relative_noise`), ``stopped``
    why it ended ("samples", "time", "noise", "interrupted")."""

    result: RenderResult
    sums: FilmSums
    passes: int
    noise: float
    stopped: str
    pass_sizes: list[int] = field(default_factory=list)


class _LocalPasses:
    """Passes run in this process, one at a time."""

    workers = 1

    def __init__(self, setup, *, camera, models, keep):
        self._args = (setup, camera, models, keep)

    def submit(self, start: int, stop: int):
        return (start, stop)

    def result(self, handle) -> FilmSums:
        return render_samples(*self._args, *handle)

    def cancel(self, handles) -> None:
        pass


class _DaskPasses:
    """Passes as tasks of a Dask cluster: the setup is sent once (scatter, to every
    worker), each pass returns its :class:`FilmSums`. Every Dask failure is a
    :class:`~spectral.sweep.ClusterError`; a wait for a pass ends when the scheduler is
    lost or no worker is left for :func:`~spectral.sweep.dask_timeout`."""

    def __init__(self, client, workers: int, setup, *, camera, models, keep):
        self._client = client
        self._seconds = dask_timeout()
        self._label = scheduler_label(client)
        self.workers = workers
        with self._failures("sending the scene"):
            self._setup = client.scatter(setup, broadcast=True)
        self._args = (camera, models, keep)

    @contextlib.contextmanager
    def _failures(self, doing: str) -> Iterator[None]:
        try:
            yield
        except ClusterError:
            raise
        except Exception as exc:
            raise ClusterError(f"{self._label}: {doing}: {failure_reason(exc)}") from None

    def submit(self, start: int, stop: int):
        with self._failures("sending a pass"):
            return self._client.submit(
                render_samples, self._setup, *self._args, start, stop, pure=False
            )

    def result(self, handle) -> FilmSums:
        _, sums = next(completed(self._client, [handle], self._seconds))
        return sums

    def cancel(self, handles) -> None:
        if handles:
            with contextlib.suppress(Exception):  # a lost cluster has nothing to cancel
                self._client.cancel(list(handles))


@contextlib.contextmanager
def stop_on_interrupt(note: Callable[[str], None]) -> Iterator[threading.Event]:
    """An event set by the first SIGINT within the block (``note`` tells the user the
    current pass finishes); a second SIGINT raises KeyboardInterrupt at once. Outside the
    main thread, or when SIGINT is not Python's default, SIGINT is left alone."""
    stop = threading.Event()
    main = threading.current_thread() is threading.main_thread()
    if not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield stop
        return

    def handler(signum, frame):
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()
        note("interrupted: finishing the current pass, then writing it (Ctrl-C again to abort)")

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, previous)


def render_progressive(
    scene: Scene,
    models: tuple[Model, ...],
    space: str | None,
    keep_spectra: bool,
    camera: Camera,
    progress: bool | None = None,
    pass_samples: int | None = None,
    seconds: float | None = None,
    target_noise: float | None = None,
    scheduler: str | Any | None = None,
    on_pass: Callable[[Progressive, bool], None] | None = None,
) -> Progressive:
    """Render ``scene`` (integrator = "path") in passes until ``camera.samples`` samples
    per pixel, ``seconds`` of wall time (s; the pass that crosses it is the last) or a
    :func:`relative_noise` of ``target_noise`` (unitless, e.g. 0.01), whichever comes
    first, or SIGINT. ``pass_samples``: samples per pixel per pass (default: chosen to take
    about :data:`PASS_SECONDS`). ``scheduler``: a Dask scheduler address or Client to run
    the passes on (one in flight per worker). ``on_pass(state, last)`` after each pass,
    with the running estimate. ``progress``: a bar of passes, samples per second, elapsed
    and remaining time (None: on a terminal)."""
    started = _clock()
    if not scene.objects:
        raise SpectralError(f"{scene.source}: the scene has no [[objects]] to render")
    require_render_memory(scene, camera, models, "fast", keep_spectra)
    options = (progress, pass_samples, seconds, target_noise, on_pass, started)
    if scheduler is None:
        runner = functools.partial(_LocalPasses, camera=camera, models=models, keep=keep_spectra)
        return _render_passes(scene, models, space, keep_spectra, camera, runner, *options)
    # Connected, and with a worker, before the scene is prepared and compiled here.
    with dask_client(scheduler) as client:
        workers = require_workers(client, dask_timeout())
        runner = functools.partial(_DaskPasses, client, workers, camera=camera, models=models,
                                   keep=keep_spectra)  # fmt: skip
        return _render_passes(scene, models, space, keep_spectra, camera, runner, *options)


def _render_passes(
    scene: Scene,
    models: tuple[Model, ...],
    space: str | None,
    keep_spectra: bool,
    camera: Camera,
    make_runner: Callable[[PathSetup], Any],
    progress: bool | None,
    pass_samples: int | None,
    seconds: float | None,
    target_noise: float | None,
    on_pass: Callable[[Progressive, bool], None] | None,
    started: float,
) -> Progressive:
    """:func:`render_progressive`'s passes, run by ``make_runner(setup)`` (a
    :class:`_LocalPasses` or :class:`_DaskPasses`); ``started`` the render's start
    (:data:`_clock`, s)."""
    from ..progress import bar as progress_bar

    total = camera.samples
    width, height = camera.resolution
    backend = render_backend("path", width * height * total, scene)
    setup = path_setup(scene, models, space, keep_spectra, camera, backend)
    check_development(setup.scene, camera, space)
    make_transport(  # a first compile is announced and done before the passes
        "path",
        backend,
        camera,
        progress,
        lambda: PathTransport(setup, models, keep_spectra),
        setup.scene,
    )
    object_id = _centre_ids(setup, camera)
    bands = setup.scene.grid.count if keep_spectra else None
    pixels = width * height
    summed = models + ((film.CAMERA,) if setup.sensor is not None else ())
    sums = FilmSums(
        0, {m: np.zeros((pixels, 4 if m == film.CAMERA else 3)) for m in summed},
        np.zeros((pixels, bands)) if bands else None, np.zeros(pixels), np.zeros(pixels),
    )  # fmt: skip
    bar = progress_bar(
        progress=progress,
        desc="render",
        total=seconds if seconds is not None else total,
        unit="s" if seconds is not None else "spp",
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining} {postfix}",
    )
    state = Progressive(_result(sums, setup, camera, object_id, 0.0), sums, 0, np.inf, "")

    def note(text: str) -> None:
        bar.clear()
        print(f"note: {text}", file=sys.stderr)

    with contextlib.ExitStack() as stack:
        stack.callback(bar.close)
        runner = make_runner(setup)
        interrupted = stack.enter_context(stop_on_interrupt(note))
        planned, flight = 0, []  # samples handed out; passes in flight (oldest first)
        per_sample = None  # seconds per sample per pixel, measured
        first = _clock()  # the passes' start: the rate leaves the setup out
        while True:
            try:
                while len(flight) < runner.workers and planned < total:
                    left = None if seconds is None else seconds - (_clock() - started)
                    k = pass_samples or _auto_pass(per_sample, left)
                    k = min(k, total - planned)
                    flight.append(runner.submit(planned, planned + k))
                    planned += k
                if not flight:
                    state.stopped = "samples"
                    break
                done = runner.result(flight.pop(0))  # in order: the same sums every run
            except ClusterError as exc:
                raise _during_pass(exc, state) from None
            sums.add(done)
            per_sample = done.seconds / done.samples
            state.passes += 1
            state.pass_sizes.append(done.samples)
            state.noise = relative_noise(sums, object_id)
            elapsed = _clock() - started
            state.result = _result(sums, setup, camera, object_id, elapsed)
            rate = pixels * sums.samples / max(_clock() - first, 1e-9)
            bar.update((min(elapsed, seconds) if seconds is not None else sums.samples) - bar.n)
            bar.set_postfix_str(
                f"pass {state.passes}, {sums.samples} spp, {rate:.3g} samples/s, "
                f"noise {state.noise:.2%}"
            )
            if interrupted.is_set():
                state.stopped = "interrupted"
            elif target_noise is not None and state.noise <= target_noise:
                state.stopped = "noise"
            elif seconds is not None and elapsed >= seconds:
                state.stopped = "time"
            elif sums.samples >= total:
                state.stopped = "samples"
            if on_pass is not None:
                on_pass(state, bool(state.stopped))
                if not state.stopped and interrupted.is_set():  # came while writing
                    state.stopped = "interrupted"
            if state.stopped:
                runner.cancel(flight)
                break
    return state


def _during_pass(exc: ClusterError, state: Progressive) -> ClusterError:
    """The cluster failure ``exc`` with the pass it stopped and the passes complete before
    it (which the film holds)."""
    n, samples = state.passes, state.sums.samples
    spp = f"{samples} sample{'s' if samples != 1 else ''} per pixel"
    if n == 0:
        complete = "no pass was complete"
    elif n == 1:
        complete = f"pass 1 ({spp}) was complete"
    else:
        complete = f"passes 1–{n} ({spp}) were complete"
    error = ClusterError(f"{exc}, during pass {n + 1}; {complete}")
    error.passes = n
    return error


def _auto_pass(per_sample: float | None, left: float | None) -> int:
    """Samples per pixel of the next pass: 1 until a pass is measured, then enough for
    about :data:`PASS_SECONDS` at the last pass's rate (s per sample per pixel), and no
    more than the time ``left`` of a budget (s) allows, so the last pass overshoots it
    by little. Passes in flight on other workers do not change the size."""
    if per_sample is None:
        return 1
    aim = PASS_SECONDS if left is None else min(PASS_SECONDS, max(left, 0.0))
    return max(1, int(aim / max(per_sample, 1e-9)))


def _centre_ids(setup: PathSetup, camera: Camera) -> NDArray[np.int32]:
    """Object ids (H, W) of the pixel-centre rays (a progressive film's object id: a
    pass-independent choice, unlike the majority of a changing set of samples)."""
    width, height = camera.resolution
    ids = np.empty((height, width), dtype=np.int32)
    rows = max(1, TILE_PIXELS // width)
    for r0 in range(0, height, rows):
        r1 = min(height, r0 + rows)
        o, d = camera.rays(r0, r1)
        ids[r0:r1] = trace(setup.scene, o, d, setup.eps).object.reshape(r1 - r0, width)
    return ids


def _result(sums: FilmSums, setup: PathSetup, camera: Camera, object_id, seconds: float):
    """The running estimate as a :class:`RenderResult` (float32 means of the sums)."""
    width, height = camera.resolution
    n = max(sums.samples, 1)
    images = {
        m: (values / n).astype(np.float32).reshape(height, width, values.shape[-1])
        for m, values in sums.colour.items()
    }
    photons = images.pop(film.CAMERA, None)
    spectra = None
    if sums.spectra is not None:
        planes = np.ascontiguousarray((sums.spectra / n).T.astype(np.float32))
        spectra = planes.reshape(-1, height, width).transpose(1, 2, 0)
    # The result's camera carries the samples made (what a second render should match).
    made = camera.with_samples(n)
    return RenderResult(images, spectra, object_id, setup.projection.space, setup.scene, made,
                        seconds, photons)  # fmt: skip

"""The film: where camera samples become pixels, and the camera's exit from spectra.

Every spectral value a render or a shade turns into colour leaves through one exit, the
scene's :class:`~spectral.colorimetry.projection.Projection` (``scene.projection(space)``:
the CIE observer, XYZ = Σ cmf·L / Σ ȳ, then the output space's matrix): the spectral
model's products and per-wavelength sums, the RGB model's light and surface colours
(:mod:`spectral.rgbmodel`), the background. A scene with a ``[sensor]`` also develops the
spectral model's values with the camera's exit (:class:`SensorExit`: expected
photo-electrons per pixel and channel, the sensor's electron matrix in place of the
observer, and the incident photons) on the same camera samples: the film's ``photons``
image, the :data:`CAMERA` channel of the integrators.

A render's images are filled tile by tile (:class:`Film`). :meth:`Film.tiles` gives the
tiles as ranges of row-major pixels, each small enough that all its camera samples
(pixels × samples rays, at most :data:`TILE_PIXELS`) form one batch, so memory is bounded
by the tile whatever the resolution or the sample count. For each tile an integrator
traces :meth:`spectral.scene.camera.Camera.sample_rays` and hands the samples' values, in
that order, to :meth:`Film.add` (colours of a model), :meth:`Film.add_spectra` (spectral
values) and :meth:`Film.add_object_ids`.

Reconstruction is a box filter: a pixel is the unweighted mean of its samples, which are
spread over the pixel's own square (see ``Camera.sample_offsets``), so it is the pixel's
area average. With one sample per pixel the value is stored unchanged. A pixel's object id
is the object most of its samples hit (a tie goes to the lowest id, the background −1
first); ΔE and per-object statistics stay per pixel.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..spectra.spectrum import Spectrum

if TYPE_CHECKING:  # the film needs only the camera's resolution and samples
    from ..scene.camera import Camera
    from ..scene.loader import Scene

CAMERA = "camera"
"""The name of the camera's channel beside the models (``Film.add(CAMERA, ...)``): the
expected photo-electrons of the spectral model's values through the sensor."""


@dataclass(frozen=True, eq=False)
class SensorExit:
    """The camera's exit from spectra. ``matrix`` (Nλ, 4) maps spectral values (…, Nλ) in
    the scene flavour's unit (physical: W·sr⁻¹·m⁻²·nm⁻¹; classic: unitless, times the
    sensor's ``radiance_scale``) to, per pixel and exposure, the expected photo-electrons
    of the r, g, b channels (columns 0–2, before noise and clipping: the detected photons,
    :func:`spectral.sensor.optics.electron_matrix`) and the photons reaching the pixel
    over the grid (column 3, :func:`spectral.sensor.optics.incident_photon_weights`).
    ``falloff`` (H, W): the optics' cos⁴θ per pixel, or None (on axis everywhere)."""

    matrix: NDArray[np.float64]
    falloff: NDArray[np.float64] | None = None

    def __call__(self, values: ArrayLike | Spectrum) -> NDArray[np.float64]:
        """Photo-electrons and incident photons (…, 4) of on-axis spectral values (…, Nλ)."""
        if isinstance(values, Spectrum):
            values = values.values
        return np.asarray(values, dtype=np.float64) @ self.matrix

    def off_axis(self, pixels: NDArray, start: int, stop: int) -> NDArray:
        """``pixels`` (stop − start, 4), the row-major pixels [start, stop), with the
        fall-off of their place in the image."""
        if self.falloff is None:
            return pixels
        return pixels * self.falloff.reshape(-1)[start:stop, None]


def sensor_exit(scene: Scene, camera: Camera | None = None) -> SensorExit | None:
    """The exit through the scene's ``[sensor]`` and the optics of ``camera`` (default the
    scene's; no optics given: :class:`~spectral.sensor.optics.CameraOptics`' defaults), or
    None for a scene without a sensor (the observer only)."""
    sensor = getattr(scene, "sensor", None)
    if sensor is None:
        return None
    from ..sensor.optics import (
        CameraOptics,
        electron_matrix,
        incident_photon_weights,
    )

    camera = camera or scene.camera
    optics = getattr(camera, "optics", None) or CameraOptics()
    electrons = electron_matrix(scene.grid, optics, sensor)
    incident = incident_photon_weights(scene.grid, optics, sensor)
    falloff = None
    if optics.cos4:
        falloff = camera.cos4_falloff(*camera.resolution)
    return SensorExit(np.column_stack([electrons, incident]), falloff)


TILE_PIXELS = 1 << 16
"""Camera rays per tile (pixels × samples): the batch size of tracing and shading, unless
the transport asks for fewer (``tile_rays``: an integrator whose per-ray rows are wide)."""


def box_filter(values: NDArray, samples: int) -> NDArray[np.float64]:
    """Per-pixel means, (pixels, C), of ``values`` (pixels × samples, C) ordered pixel by
    pixel as :meth:`Camera.sample_rays` makes them; the values' unit is kept. One sample per
    pixel: the values themselves."""
    if samples == 1:
        return values
    return values.reshape(-1, samples, values.shape[-1]).mean(axis=1)


def majority_ids(ids: NDArray[np.integer], samples: int) -> NDArray[np.integer]:
    """Per-pixel object ids, (pixels,), of the samples' ids (pixels × samples,): the id most
    samples of the pixel hit, the lowest of tied ones (−1, the background, first)."""
    if samples == 1:
        return ids
    rows = ids.reshape(-1, samples)
    width = int(rows.max()) + 2 if rows.size else 1  # ids −1 … max, as counts' columns
    if width * len(rows) <= 4 * rows.size:
        # a count per (pixel, id): linear in the samples, where the sort below was a tenth
        # of a path render's time outside its kernel; the first of the most is the lowest
        slots = (rows + 1) + width * np.arange(len(rows))[:, None]
        counts = np.bincount(slots.ravel(), minlength=width * len(rows)).reshape(-1, width)
        return (np.argmax(counts, axis=1) - 1).astype(ids.dtype)
    return _majority_by_sorting(rows)


def _majority_by_sorting(rows: NDArray[np.integer]) -> NDArray[np.integer]:
    """:func:`majority_ids` of (pixels, samples) ids with many distinct objects: the rows
    sorted, the longest run of equal ids (the first of the longest: the lowest)."""
    ordered = np.sort(rows, axis=1)
    samples = ordered.shape[1]
    # Length of the run of equal ids ending at each position, in the sorted rows.
    index = np.broadcast_to(np.arange(samples), ordered.shape)
    starts = np.ones(ordered.shape, dtype=bool)
    starts[:, 1:] = ordered[:, 1:] != ordered[:, :-1]
    run_start = np.maximum.accumulate(np.where(starts, index, 0), axis=1)
    longest = np.argmax(index - run_start, axis=1)  # first maximum: the lowest tied id
    return ordered[np.arange(len(ordered)), longest]


@dataclass(frozen=True, eq=False)
class Samples:
    """A batch of camera samples as an integrator's transport hands them to the film:
    ``object`` (n,) the object each camera ray hits first (−1: none), ``colours[channel]``
    (n, 3) each model's linear colour in the render's colour unit (the camera's channel
    :data:`CAMERA`: (n, 4) photo-electrons and photons on axis), ``spectra`` (n, Nλ)
    spectral values (W·sr⁻¹·m⁻²·nm⁻¹ in the physical flavour) when the render keeps them.
    ``summed``: the colours and spectra are each pixel's sums over its samples, (pixels,
    …) (the box filter's sums, taken by the transport); the object ids are still per
    sample. ``luminance`` (pixels, 2): each pixel's Σ Y and Σ Y² over its samples of the
    noise model's Y, where the transport was asked for them (progressive passes)."""

    object: NDArray[np.intp]
    colours: dict[str, NDArray[np.float64]]
    spectra: NDArray[np.float64] | None = None
    summed: bool = False
    luminance: NDArray[np.float64] | None = None


class Film:
    """The image planes of a render: ``images[model]`` (H, W, 3) float32, linear in the
    output space (the integrator's colour unit); ``spectra`` (H, W, Nλ) float32 when bands
    are kept (a view of band-major storage: ``spectra[..., i]`` is a contiguous plane);
    ``object_id`` (H, W) int32, −1 for background; ``photons`` (H, W, 4) float32 when the
    render has a sensor (``sensor``; stored by ``add(CAMERA, ...)``): expected
    photo-electrons per pixel of the r, g, b channels and the incident photons (see
    :class:`SensorExit`). ``tile_rays``: camera rays per tile at most (:meth:`tiles`;
    None: :data:`TILE_PIXELS`)."""

    def __init__(
        self,
        camera: Camera,
        models: tuple[str, ...],
        bands: int | None = None,
        sensor: SensorExit | None = None,
        tile_rays: int | None = None,
    ):
        width, height = camera.resolution
        self.camera = camera
        self.samples = camera.samples
        # a pixel's samples are never split; TILE_PIXELS read now (tests lower it)
        self.tile_rays = max(1, int(TILE_PIXELS if tile_rays is None else tile_rays))
        self.images = {m: np.empty((height, width, 3), dtype=np.float32) for m in models}
        self.sensor = sensor
        self.photons = None
        if sensor is not None:
            self.photons = np.empty((height, width, 4), dtype=np.float32)
        self.spectra = None
        if bands is not None:
            # Stored band by band, seen as (H, W, Nλ): the spectral EXR writer passes each
            # band's plane on without copying the whole cube.
            self._planes = np.empty((bands, height, width), dtype=np.float32)
            self.spectra = self._planes.transpose(1, 2, 0)
        self.object_id = np.empty((height, width), dtype=np.int32)

    def tiles(self) -> Iterator[tuple[int, int]]:
        """Row-major pixel ranges [start, stop) covering the image, of at most ``tile_rays``
        (default :data:`TILE_PIXELS`) camera rays each: whole rows while a row's samples fit
        in a tile (one sample per pixel: the tiles of rows the renderer always used), else parts
        of a row."""
        total, per_tile = self._pixels_per_tile()
        for start in range(0, total, per_tile):
            yield start, min(total, start + per_tile)

    def tile_count(self) -> int:
        """How many tiles :meth:`tiles` gives."""
        total, per_tile = self._pixels_per_tile()
        return -(-total // per_tile)

    def _pixels_per_tile(self) -> tuple[int, int]:
        """(pixels in the image, pixels per tile)."""
        width, height = self.camera.resolution
        per_tile = max(1, self.tile_rays // self.samples)
        if per_tile >= width:
            per_tile -= per_tile % width
        return width * height, per_tile

    def add(
        self, model: str, start: int, stop: int, colours: NDArray, summed: bool = False
    ) -> None:
        """Store the pixels [start, stop) of ``model``'s image from its samples' colours,
        (pixels × samples, 3) in :meth:`Camera.sample_rays` order, by the box filter
        (``model`` :data:`CAMERA`: the samples' photo-electrons and photons, (…, 4), on
        axis; the film applies the fall-off); ``summed``: the colours are the pixels'
        sums over their samples, (pixels, …)."""
        pixels = self._means(colours, summed)
        if model == CAMERA:
            with np.errstate(over="ignore"):  # beyond float32: the capture names the keys
                self.photons.reshape(-1, 4)[start:stop] = self.sensor.off_axis(pixels, start, stop)
            return
        self.images[model].reshape(-1, 3)[start:stop] = pixels

    def add_spectra(self, start: int, stop: int, values: NDArray, summed: bool = False) -> None:
        """Store the pixels [start, stop) of the spectral image from the samples' spectral
        values, (pixels × samples, Nλ), by the box filter (``summed``: the pixels' sums
        over their samples, (pixels, Nλ))."""
        pixels = self._means(values, summed)
        self._planes.reshape(len(self._planes), -1)[:, start:stop] = pixels.T

    def _means(self, values: NDArray, summed: bool) -> NDArray[np.float64]:
        """The pixels' means of samples' ``values`` (pixels × samples, …) by the box
        filter, or of the pixels' sums over their samples (``summed``: (pixels, …))."""
        return values / self.samples if summed else box_filter(values, self.samples)

    def add_samples(self, start: int, stop: int, samples: Samples) -> None:
        """Store the pixels [start, stop) of every plane from their camera samples (in
        :meth:`Camera.sample_rays` order)."""
        self.add_object_ids(start, stop, samples.object)
        for channel, colours in samples.colours.items():
            self.add(channel, start, stop, colours, samples.summed)
        if samples.spectra is not None:
            self.add_spectra(start, stop, samples.spectra, samples.summed)

    def add_object_ids(self, start: int, stop: int, ids: NDArray[np.integer]) -> None:
        """Store the pixels [start, stop) of the object ids from the samples' hit object
        indices (−1: none), by :func:`majority_ids`."""
        self.object_id.reshape(-1)[start:stop] = majority_ids(ids, self.samples)

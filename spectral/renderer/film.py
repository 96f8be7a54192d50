"""The film: the one exit from spectra to colour, and where camera samples become pixels.

Every spectral value a render or a shade turns into colour passes here: the spectral
model's products and per-wavelength sums, the RGB model's light and surface colours
(:mod:`spectral.rgbmodel`), the background. Today the film is the CIE observer's
projection to the output space (:class:`~spectral.colorimetry.projection.Projection`:
XYZ = Σ cmf·L / Σ ȳ, then the space's matrix); a camera sensor replaces it here.
Colorimetry of stored or named spectra (``spectral compare`` of a spectral EXR,
``spectral spectra show``) uses :mod:`spectral.colorimetry` directly: it reports what
the CIE observer sees, whatever film a render used.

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
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.projection import Projection
from ..spectra.spectrum import Spectrum, WavelengthGrid

if TYPE_CHECKING:  # the film needs only the camera's resolution and samples
    from ..scene.camera import Camera


def film_projection(grid: WavelengthGrid, observer: str, space: str) -> Projection:
    """The projection a render on ``grid`` develops its spectra with, to ``space``."""
    return Projection.create(grid, observer, space)


def develop(values: ArrayLike | Spectrum, projection: Projection) -> NDArray[np.float64]:
    """Linear colour of the projection's space, (..., 3), of spectral values (..., Nλ) in
    the flavour's unit (the colour keeps it: Y is a ȳ-weighted mean of the values)."""
    return projection(values)


def develop_xyz(values: ArrayLike | Spectrum, projection: Projection) -> NDArray[np.float64]:
    """XYZ (a flat spectrum of 1 has Y = 1), (..., 3), of spectral values (..., Nλ)."""
    return projection.xyz(values)


def surface_colour(reflectance: Spectrum, projection: Projection) -> NDArray[np.float64]:
    """The RGB model's colour of a reflectance (unitless, 3): its colour under the space's
    white, white-balanced so the perfect reflector is (1, 1, 1)."""
    return projection.reflectance_rgb(reflectance)


TILE_PIXELS = 1 << 16
"""Camera rays per tile (pixels × samples): the batch size of tracing and shading."""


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
    ordered = np.sort(ids.reshape(-1, samples), axis=1)
    # Length of the run of equal ids ending at each position, in the sorted rows.
    index = np.broadcast_to(np.arange(samples), ordered.shape)
    starts = np.ones(ordered.shape, dtype=bool)
    starts[:, 1:] = ordered[:, 1:] != ordered[:, :-1]
    run_start = np.maximum.accumulate(np.where(starts, index, 0), axis=1)
    longest = np.argmax(index - run_start, axis=1)  # first maximum: the lowest tied id
    return ordered[np.arange(len(ordered)), longest]


class Film:
    """The image planes of a render: ``images[model]`` (H, W, 3) float32, linear in the
    output space (the integrator's colour unit); ``spectra`` (H, W, Nλ) float32 when bands
    are kept (a view of band-major storage: ``spectra[..., i]`` is a contiguous plane);
    ``object_id`` (H, W) int32, −1 for background."""

    def __init__(self, camera: Camera, models: tuple[str, ...], bands: int | None = None):
        width, height = camera.resolution
        self.camera = camera
        self.samples = camera.samples
        self.images = {m: np.empty((height, width, 3), dtype=np.float32) for m in models}
        self.spectra = None
        if bands is not None:
            # Stored band by band, seen as (H, W, Nλ): the spectral EXR writer passes each
            # band's plane on without copying the whole cube.
            self._planes = np.empty((bands, height, width), dtype=np.float32)
            self.spectra = self._planes.transpose(1, 2, 0)
        self.object_id = np.empty((height, width), dtype=np.int32)

    def tiles(self) -> Iterator[tuple[int, int]]:
        """Row-major pixel ranges [start, stop) covering the image, of at most
        :data:`TILE_PIXELS` camera rays each: whole rows while a row's samples fit in a
        tile (one sample per pixel: the tiles of rows the renderer always used), else parts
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
        per_tile = max(1, TILE_PIXELS // self.samples)
        if per_tile >= width:
            per_tile -= per_tile % width
        return width * height, per_tile

    def add(self, model: str, start: int, stop: int, colours: NDArray) -> None:
        """Store the pixels [start, stop) of ``model``'s image from its samples' colours,
        (pixels × samples, 3) in :meth:`Camera.sample_rays` order, by the box filter."""
        self.images[model].reshape(-1, 3)[start:stop] = box_filter(colours, self.samples)

    def add_spectra(self, start: int, stop: int, values: NDArray) -> None:
        """Store the pixels [start, stop) of the spectral image from the samples' spectral
        values, (pixels × samples, Nλ), by the box filter."""
        pixels = box_filter(values, self.samples)
        self._planes.reshape(len(self._planes), -1)[:, start:stop] = pixels.T

    def add_object_ids(self, start: int, stop: int, ids: NDArray[np.integer]) -> None:
        """Store the pixels [start, stop) of the object ids from the samples' hit object
        indices (−1: none), by :func:`majority_ids`."""
        self.object_id.reshape(-1)[start:stop] = majority_ids(ids, self.samples)

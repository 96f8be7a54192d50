"""Cameras: primary rays through pixel centres, or through stratified sub-pixel samples.

``[camera]`` keys: ``kind = "perspective" | "orthographic"``, ``position``, ``look_at``,
``up = [0, 1, 0]``, ``fov = 40`` (vertical, degrees; perspective) or ``width`` (world units;
orthographic), ``resolution = [640, 480]`` (width, height in pixels), ``exposure = 0.0``
(EV, applied to PNG previews only; at most ±300), ``samples = 1`` (camera rays per pixel,
1 to 1024; see :meth:`Camera.sample_offsets`) and ``seed = 0`` (of their jitter).
A camera sensor's optics (``f_number``, ``exposure_s``, ``lens_transmittance``, ``cos4``)
are read by :func:`spectral.sensor.optics.parse_optics` into :attr:`Camera.optics`.

The sub-pixel sample positions are made in one place, :meth:`Camera.sample_offsets`, and
the rays through them in :meth:`Camera.sample_rays`; every integrator traces those, and
the film (:mod:`spectral.renderer.film`) averages them per pixel, so both colour models
and repeated renders see the same samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..rng import uniform as _uniform
from ..sensor.optics import CameraOptics, parse_optics
from ..spectra.spectrum import WavelengthGrid
from ..validate import COORDINATE_LIMIT, Table, numbers

MAX_PIXELS = 16384
MAX_SAMPLES = 1024
"""Most camera rays per pixel (a 32×32 grid of strata): beyond it the box filter's edge
error (below 1/32 of a pixel) no longer shows in 8-bit output, and a frame takes hours."""
MAX_SEED = 2**63 - 1
MAX_EXPOSURE_EV = 300.0
"""Largest |exposure| in EV: beyond ±300 EV every nonzero float32 value (2**-149 to
2**128) shows black or at full brightness, so a larger value is a mistake."""


def check_exposure(ev: float, where: str) -> float:
    """``ev`` (EV) when it is a usable exposure; else a SpectralError naming ``where``."""
    if not math.isfinite(ev) or abs(ev) > MAX_EXPOSURE_EV:
        raise SpectralError(
            f"{where}: exposure {ev!r} EV; expected a number from {-MAX_EXPOSURE_EV:g} to "
            f"{MAX_EXPOSURE_EV:g} (2**EV scales the preview; beyond ±300 every value shows "
            "black or white)"
        )
    return float(ev)


def check_samples(value: object, where: str) -> int:
    """``value`` as a number of camera rays per pixel (a whole number from 1 to
    :data:`MAX_SAMPLES`); else a SpectralError naming ``where``."""
    whole = isinstance(value, int | float) and not isinstance(value, bool)
    if whole and math.isfinite(value) and value == int(value) and 1 <= value <= MAX_SAMPLES:
        return int(value)
    raise SpectralError(
        f"{where}: samples {value!r}; expected a whole number of camera rays per pixel from 1 "
        f"to {MAX_SAMPLES} (1: the pixel centre; N > 1: stratified sub-pixel samples)"
    )


def check_seed(value: object, where: str) -> int:
    if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= MAX_SEED:
        return value
    raise SpectralError(f"{where}: seed {value!r}; expected a whole number from 0 to 2**63 - 1")


SAMPLE_BITS = (MAX_SAMPLES - 1).bit_length()
"""Bits of the sample index in a camera sample's id (pixel << bits | sample)."""
_PASS_STREAM = np.uint64(1 << 62)  # progressive jitter, apart from the stratified samples'


def pass_sample_ids(pixels: NDArray[np.integer], start: int, stop: int) -> NDArray[np.int64]:
    """Ids (len(pixels), stop − start) of the samples [start, stop) of ``pixels``: pixel ·
    2**SAMPLE_BITS + sample, the same whatever the passes (the path integrator's random
    numbers are keyed by them, in one-shot and progressive renders alike)."""
    if not 0 <= start <= stop <= MAX_SAMPLES:
        raise ValueError(f"samples [{start}, {stop}) outside [0, {MAX_SAMPLES}]")
    pixels = np.asarray(pixels, dtype=np.int64)
    return (pixels[:, None] << SAMPLE_BITS) + np.arange(start, stop, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class Camera:
    """
    A pinhole (perspective) or orthographic camera; positions in world units.

    A scene's ``[camera]`` table makes one (see the module notes for its keys).
    :meth:`rays` gives the rays through the pixel centres, :meth:`sample_rays` those
    through the sub-pixel samples of :meth:`sample_offsets`; :meth:`with_resolution`
    copies the camera at another size.

    Parameters
    ----------
    kind : {"perspective", "orthographic"}, optional
        The projection; default ``"perspective"``.
    position : array_like, optional
        The eye (3,); default (0, 0, 5).
    look_at : array_like, optional
        The point the camera looks at (3,); default the origin. Must differ from
        ``position``.
    up : array_like, optional
        The up direction (3,), not parallel to the viewing direction; default (0, 1, 0).
    fov_deg : float, optional
        Vertical field of view in degrees (perspective); default 40.
    width : float, optional
        Width of the view in world units (orthographic); default 2.
    resolution : tuple of int, optional
        (width, height) in pixels, 1 to 16384 each; default (640, 480).
    exposure_ev : float, optional
        Exposure in EV, applied to PNG previews only (2**EV); at most ±300. Default 0.
    samples : int, optional
        Camera rays per pixel, 1 (the pixel centre) to 1024 (stratified); default 1.
    seed : int, optional
        Seed of the sub-pixel jitter, 0 to 2**63 - 1; default 0.
    optics : CameraOptics, optional
        The lens and shutter a sensor sees through; default None.

    Raises
    ------
    SpectralError
        If ``position`` equals ``look_at``, ``up`` is parallel to the viewing direction,
        or the resolution, exposure, samples or seed is out of range.

    Examples
    --------
    >>> import spectral as sp
    >>> camera = sp.Camera(resolution=(8, 6))
    >>> camera.position.tolist(), camera.width_px, camera.height_px
    ([0.0, 0.0, 5.0], 8, 6)
    >>> origins, directions = camera.rays(0, 6)  # every row: 48 rays
    >>> directions.shape
    (48, 3)
    >>> directions[0].round(3).tolist()  # the top-left pixel's ray
    [-0.376, 0.269, -0.887]
    >>> sp.Camera(position=[0, 0, 0], look_at=[0, 0, 0])
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: [camera]: position and look_at must differ
    """

    kind: str = "perspective"
    position: NDArray[np.float64] = None  # type: ignore[assignment]
    look_at: NDArray[np.float64] = None  # type: ignore[assignment]
    up: NDArray[np.float64] = None  # type: ignore[assignment]
    fov_deg: float = 40.0
    width: float = 2.0
    resolution: tuple[int, int] = (640, 480)
    exposure_ev: float = 0.0
    samples: int = 1
    seed: int = 0
    optics: CameraOptics | None = None
    """The lens and shutter a sensor sees through (None: none given; a scene with a
    ``[sensor]`` gets the defaults of :class:`CameraOptics`)."""

    def __post_init__(self) -> None:
        defaults = {"position": (0.0, 0.0, 5.0), "look_at": (0.0, 0.0, 0.0), "up": (0, 1, 0)}
        for key, value in defaults.items():
            current = getattr(self, key)
            object.__setattr__(
                self, key, np.asarray(value if current is None else current, dtype=np.float64)
            )
        forward = self.look_at - self.position
        if np.linalg.norm(forward) == 0:
            raise SpectralError("[camera]: position and look_at must differ")
        if np.linalg.norm(np.cross(forward, self.up)) < 1e-12 * np.linalg.norm(forward):
            raise SpectralError("[camera]: up must not be parallel to the viewing direction")
        w, h = self.resolution
        if not (1 <= w <= MAX_PIXELS and 1 <= h <= MAX_PIXELS):
            raise SpectralError(
                f"[camera]: resolution {w}x{h}: expected 1 to {MAX_PIXELS} pixels each way"
            )
        check_exposure(self.exposure_ev, "[camera]")
        check_samples(self.samples, "[camera]")
        check_seed(self.seed, "[camera]")

    @property
    def height_px(self) -> int:
        return self.resolution[1]

    @property
    def width_px(self) -> int:
        return self.resolution[0]

    def with_resolution(self, width: int, height: int, keep_frame: bool = False) -> Camera:
        """
        This camera at ``width`` × ``height`` pixels.

        The view keeps its vertical field of view (perspective) or its width in world
        units (orthographic), so at another aspect ratio the sides are cut or added. With
        ``keep_frame`` the image holds everything this camera frames: the view is widened
        across the axis that gains room, vertically for a narrower image (perspective:
        tan(fov′/2) = tan(fov/2) · (W/H) / (w/h)) and horizontally for a wider one
        (orthographic: width′ = width · (w/h) / (W/H)), so the frame touches two opposite
        edges. At the same aspect ratio both give the same camera.

        Parameters
        ----------
        width, height : int
            The new resolution in pixels.
        keep_frame : bool, optional
            Widen the view so the whole of this camera's frame stays inside; default False.

        Returns
        -------
        Camera
            The copy; :meth:`widened_axis` says which way the view was widened.

        Examples
        --------
        >>> import spectral as sp
        >>> camera = sp.Camera(fov_deg=26.0, resolution=(640, 240))
        >>> round(camera.with_resolution(160, 120, keep_frame=True).fov_deg, 4)
        49.569
        >>> camera.with_resolution(160, 60, keep_frame=True).fov_deg
        26.0
        """
        size = (int(width), int(height))
        axis = self.widened_axis(*size) if keep_frame else None
        if axis is None:
            return replace(self, resolution=size)
        (w0, h0), (w1, h1) = self.resolution, size
        gain = (w0 * h1) / (w1 * h0)  # (W/H) / (w/h): how much narrower the new image is
        if self.kind == "perspective":
            if axis == "horizontally":  # the vertical field of view already frames it
                return replace(self, resolution=size)
            half = math.tan(math.radians(self.fov_deg) / 2.0) * gain
            return replace(self, resolution=size, fov_deg=math.degrees(2.0 * math.atan(half)))
        if axis == "vertically":  # the width already frames it
            return replace(self, resolution=size)
        return replace(self, resolution=size, width=self.width / gain)

    def widened_axis(self, width: int, height: int) -> str | None:
        """How :meth:`with_resolution` with ``keep_frame`` widens this camera's view at
        ``width`` × ``height`` pixels: ``"vertically"`` (a narrower image), ``"horizontally"``
        (a wider one) or None (the same aspect ratio)."""
        w0, h0 = self.resolution
        narrower, wider = width * h0 < w0 * height, width * h0 > w0 * height
        return "vertically" if narrower else "horizontally" if wider else None

    def frame_note(self, width: int, height: int) -> str | None:
        """A one-line note of how ``with_resolution(width, height, keep_frame=True)`` widens
        this camera's view, or None when its view is the plain ``with_resolution``'s (the
        same aspect ratio, or a wider perspective image, which its vertical fov frames)."""
        axis = self.widened_axis(width, height)
        fitted = self.with_resolution(width, height, keep_frame=True)
        if self.kind == "perspective":
            change = f"vertical fov {self.fov_deg:g}° → {fitted.fov_deg:.4g}°"
            same = fitted.fov_deg == self.fov_deg
        else:
            change = f"width {self.width:g} → {fitted.width:.4g}"
            same = fitted.width == self.width
        if axis is None or same:
            return None
        w0, h0 = self.resolution
        return (
            f"the scene frames {w0}×{h0}; at {width}×{height} the view is widened {axis} to "
            f"keep it ({change})"
        )

    def cos4_falloff(self, width: int, height: int) -> NDArray[np.float64]:
        """(height, width) factor cos⁴θ of each pixel centre's ray against the optical axis
        (this camera's own rays at that resolution), when ``optics.cos4`` is on; ones
        otherwise, and for an orthographic camera (its rays are all parallel to the axis).
        The sensor's off-axis fall-off (:mod:`spectral.sensor.optics`)."""
        if self.optics is None or not self.optics.cos4 or self.kind != "perspective":
            return np.ones((height, width))
        forward = self.basis()[0]
        _, directions = self.with_resolution(width, height).rays(0, height)
        cos = directions @ forward
        return (cos**4).reshape(height, width)

    def basis(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Unit (forward, right, up) vectors of the image plane."""
        forward = self.look_at - self.position
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return forward, right, np.cross(right, forward)

    def with_samples(self, samples: int, where: str = "samples") -> Camera:
        """This camera with ``samples`` rays per pixel (checked; ``where`` names the source
        in the error, e.g. ``--samples``)."""
        return replace(self, samples=check_samples(samples, where))

    def with_seed(self, seed: int, where: str = "seed") -> Camera:
        """This camera with the random numbers of ``seed`` (checked; ``where`` names the
        source in the error, e.g. ``--seed``)."""
        return replace(self, seed=check_seed(seed, where))

    def rays(
        self, row_start: int, row_stop: int, compiled: bool = False
    ) -> tuple[NDArray[np.float64], ...]:
        """Origins and unit directions, (n, 3) each, for the pixel rows [row_start, row_stop),
        row-major, through pixel centres (row 0 is the top of the image); ``compiled``:
        through the camera's compiled kernel (the same bits; for renders on the compiled
        backend, which has numba loaded)."""
        w, h = self.resolution
        rows = np.arange(row_start, row_stop, dtype=np.float64)
        cols = np.arange(w, dtype=np.float64)
        y = 1.0 - 2.0 * (rows + 0.5) / h  # +1 at the top edge
        x = 2.0 * (cols + 0.5) / w - 1.0
        # A column term per column and a row term per row, broadcast over the tile: a third
        # of the work of per-pixel grids, and bit for bit the same sums.
        return self._rays_through(x[None, :], y[:, None], compiled)

    def sample_offsets(self, pixels: NDArray[np.integer]) -> NDArray[np.float64]:
        """Sub-pixel sample positions, (len(pixels), samples, 2): (x, y) in [0, 1)² from the
        pixel's top-left corner (x right, y down), of the row-major pixel indices ``pixels``
        (row · width + column). The one place camera samples are made.

        One sample is the pixel centre (0.5, 0.5), no jitter, so ``samples = 1`` gives the
        pixel-centre image. N = m² samples are stratified on an m × m grid, one uniformly
        jittered sample per cell; any other N by N-rooks (Shirley 1991): N columns and N rows
        of strata, one sample in each, the rows in a random order per pixel. The random
        numbers come from a counter-based generator keyed by ``seed``, the pixel index and
        the sample: deterministic, independent of tiling, and different in every pixel (no
        repeating pattern)."""
        n = self.samples
        pixels = np.asarray(pixels, dtype=np.uint64)
        if n == 1:
            return np.full((len(pixels), 1, 2), 0.5)
        counter = (pixels[:, None] * np.uint64(n) + np.arange(n, dtype=np.uint64)) * np.uint64(3)
        jitter = np.stack(
            [_uniform(self.seed, counter), _uniform(self.seed, counter + np.uint64(1))], axis=-1
        )
        m = math.isqrt(n)
        strata = np.arange(n)
        if m * m == n:
            cells = np.stack([strata % m, strata // m], axis=-1).astype(np.float64)
            return (cells[None, :, :] + jitter) / m
        order = np.argsort(_uniform(self.seed, counter + np.uint64(2)), axis=1)
        cells = np.stack([np.broadcast_to(strata, order.shape), order], axis=-1)
        return (cells + jitter) / n

    def sample_rays(
        self, pixel_start: int, pixel_stop: int, compiled: bool = False
    ) -> tuple[NDArray[np.float64], ...]:
        """Origins and unit directions, (pixels × samples, 3) each, of every camera sample of
        the row-major pixels [pixel_start, pixel_stop) (a tile may start and end inside a
        row): pixel by pixel, each pixel's ``samples`` rays consecutive, at the positions of
        :meth:`sample_offsets`. Integrators trace these and give their colours, in this
        order, to :meth:`spectral.renderer.film.Film.add`. With one sample per pixel these
        are :meth:`rays`, bit for bit; ``compiled`` as there."""
        w = self.resolution[0]
        if self.samples == 1 and pixel_start % w == 0 and pixel_stop % w == 0:
            # whole rows: the faster form
            return self.rays(pixel_start // w, pixel_stop // w, compiled)
        pixels = np.arange(pixel_start, pixel_stop)
        return self._rays_at(pixels, self.sample_offsets(pixels), compiled)

    def pass_offsets(self, pixels: NDArray[np.integer], start: int, stop: int) -> NDArray:
        """Sub-pixel positions, (len(pixels), stop − start, 2) in [0, 1)², of the samples
        [start, stop) of each pixel in a progressive render (one made of passes,
        :mod:`spectral.renderer.progressive`): each uniformly jittered over the whole pixel
        from a counter of (pixel, sample) alone, so sample s of pixel p is the same however
        the samples are split into passes, and any number of them is an unbiased box
        filter (strata over an unknown total cannot be made)."""
        pixels = np.asarray(pixels, dtype=np.uint64)
        ids = pass_sample_ids(pixels, start, stop).astype(np.uint64)
        counter = ids * np.uint64(2) + _PASS_STREAM
        return np.stack(
            [_uniform(self.seed, counter), _uniform(self.seed, counter + np.uint64(1))], axis=-1
        )

    def pass_rays(
        self, pixel_start: int, pixel_stop: int, start: int, stop: int, compiled: bool = False
    ) -> tuple[NDArray[np.float64], ...]:
        """Origins and unit directions, (pixels × (stop − start), 3), of the samples
        [start, stop) of the pixels [pixel_start, pixel_stop) (:meth:`pass_offsets`),
        pixel by pixel as :meth:`sample_rays` orders them; ``compiled`` as in :meth:`rays`."""
        pixels = np.arange(pixel_start, pixel_stop)
        return self._rays_at(pixels, self.pass_offsets(pixels, start, stop), compiled)

    def _rays_at(self, pixels: NDArray[np.integer], offsets: NDArray, compiled: bool):
        """The rays through each of the row-major ``pixels`` at its sub-pixel ``offsets``
        ((len(pixels), k, 2) in [0, 1)² from its top-left corner), pixel by pixel."""
        w, h = self.resolution
        cols = (pixels % w).astype(np.float64)[:, None]
        rows = (pixels // w).astype(np.float64)[:, None]
        x = 2.0 * (cols + offsets[..., 0]) / w - 1.0
        y = 1.0 - 2.0 * (rows + offsets[..., 1]) / h
        return self._rays_through(x.ravel(), y.ravel(), compiled)

    def _rays_through(self, x: NDArray[np.float64], y: NDArray[np.float64], compiled: bool = False):
        """(origins, unit directions), (n, 3) each, of the rays through the image-plane
        points (x, y): −1..1 from the left to the right edge and from the bottom to the top
        edge; ``x`` and ``y`` broadcast against each other (n points in all), both (n,) or
        one a row and one a column. ``compiled``: a perspective camera's through
        :func:`spectral.scene.camera_kernel.camera_rays`, the same bits."""
        w, h = self.resolution
        forward, right, up = self.basis()
        aspect = w / h
        # base + x term + y term per ray, summed in that order
        if self.kind == "perspective":
            half = math.tan(math.radians(self.fov_deg) / 2.0)
            x_term, y_term = x * half * aspect, y * half
        else:
            half_w = self.width / 2.0
            x_term, y_term = x * half_w, y * half_w / aspect
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        n = math.prod(shape)
        d, o = np.empty((n, 3)), np.empty((n, 3))
        position = np.asarray(self.position, dtype=np.float64)
        if compiled and n:
            from .camera_kernel import camera_rays

            x_term, y_term = np.atleast_1d(x_term), np.atleast_1d(y_term)
            if x_term.ndim == 1:  # (n,) points: a column
                x_term, y_term = x_term[:, None], y_term[:, None]
            perspective = self.kind == "perspective"
            base, fixed = (forward, position) if perspective else (position, forward)
            camera_rays(x_term, y_term, base, right, up, fixed, perspective, o, d)
        elif self.kind == "perspective":
            # One coordinate plane at a time (numpy's (n, 3) arithmetic runs an inner loop
            # of 3): the same operations in the same order, so the same bits, and the
            # length as np.linalg.norm sums it, ((x² + y²) + z²).
            parts = [
                np.broadcast_to(forward[k] + x_term * right[k] + y_term * up[k], shape).reshape(n)
                for k in range(3)
            ]
            length = np.sqrt(parts[0] * parts[0] + parts[1] * parts[1] + parts[2] * parts[2])
            for k in range(3):
                np.divide(parts[k], length, out=d[:, k])
                o[:, k] = position[k]
        else:
            columns = position + x_term[..., None] * right
            o[:] = (columns + y_term[..., None] * up).reshape(-1, 3)
            d[:] = forward
        return o, d


def parse_camera(
    data: object,
    where: str,
    grid: WavelengthGrid | None = None,
    base_dir=None,
    extrapolate: str = "error",
) -> Camera:
    """A :class:`Camera` from a ``[camera]`` table; ``grid`` (the scene's), ``base_dir`` and
    ``extrapolate`` are for the optics' lens transmittance spectrum."""
    t = Table(data, f"{where}: [camera]")
    kind = t.string("kind", "perspective", ("perspective", "orthographic"))
    position = t.vector("position", [0.0, 0.0, 5.0])
    look_at = t.vector("look_at", [0.0, 0.0, 0.0])
    up = t.vector("up", [0.0, 1.0, 0.0], unit=True)
    fov = width = None
    if kind == "perspective":
        fov = t.number("fov", 40.0, positive=True)
        if fov >= 180:
            raise t.error(
                "fov", f"expected a vertical field of view below 180 degrees, found {fov:g}"
            )
    else:
        width = t.number("width", 2.0, positive=True, maximum=COORDINATE_LIMIT)
    res = numbers(t, "resolution", 2, [640, 480])
    if any(v != int(v) or v < 1 for v in res):
        raise t.error("resolution", f"expected two whole numbers >= 1, found {list(res)}")
    exposure = check_exposure(t.number("exposure", 0.0), f"{t.where}: key 'exposure'")
    samples = check_samples(t.raw("samples", 1), f"{t.where}: key 'samples'")
    seed = check_seed(t.raw("seed", 0), f"{t.where}: key 'seed'")
    optics = parse_optics(t, grid, base_dir, extrapolate)  # type: ignore[arg-type]
    t.finish()
    try:
        return Camera(
            kind,
            position,
            look_at,
            up,
            fov or 40.0,
            width or 2.0,
            (int(res[0]), int(res[1])),
            exposure,
            samples,
            seed,
            optics,
        )
    except SpectralError as exc:
        raise SpectralError(f"{where}: {exc}") from None

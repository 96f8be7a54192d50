"""Cameras: primary rays through pixel centres.

``[camera]`` keys: ``kind = "perspective" | "orthographic"``, ``position``, ``look_at``,
``up = [0, 1, 0]``, ``fov = 40`` (vertical, degrees; perspective) or ``width`` (world units;
orthographic), ``resolution = [640, 480]`` (width, height in pixels), ``exposure = 0.0``
(EV, applied to PNG previews only; at most ±300).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..validate import COORDINATE_LIMIT, Table, numbers

MAX_PIXELS = 16384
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


@dataclass(frozen=True, eq=False)
class Camera:
    """A pinhole (perspective) or orthographic camera; positions in world units."""

    kind: str = "perspective"
    position: NDArray[np.float64] = None  # type: ignore[assignment]
    look_at: NDArray[np.float64] = None  # type: ignore[assignment]
    up: NDArray[np.float64] = None  # type: ignore[assignment]
    fov_deg: float = 40.0
    width: float = 2.0
    resolution: tuple[int, int] = (640, 480)
    exposure_ev: float = 0.0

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

    @property
    def height_px(self) -> int:
        return self.resolution[1]

    @property
    def width_px(self) -> int:
        return self.resolution[0]

    def with_resolution(self, width: int, height: int) -> Camera:
        return replace(self, resolution=(int(width), int(height)))

    def basis(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Unit (forward, right, up) vectors of the image plane."""
        forward = self.look_at - self.position
        forward = forward / np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return forward, right, np.cross(right, forward)

    def rays(self, row_start: int, row_stop: int) -> tuple[NDArray[np.float64], ...]:
        """Origins and unit directions, (n, 3) each, for the pixel rows [row_start, row_stop),
        row-major, through pixel centres (row 0 is the top of the image)."""
        w, h = self.resolution
        forward, right, up = self.basis()
        rows = np.arange(row_start, row_stop, dtype=np.float64)
        cols = np.arange(w, dtype=np.float64)
        y = 1.0 - 2.0 * (rows + 0.5) / h  # +1 at the top edge
        x = 2.0 * (cols + 0.5) / w - 1.0
        aspect = w / h
        n = len(y) * w
        # base + column term + row term per pixel (summed in that order), each term made
        # once per column or row and broadcast: a third of the work of per-pixel grids
        if self.kind == "perspective":
            half = math.tan(math.radians(self.fov_deg) / 2.0)
            columns = forward + (x * half * aspect)[:, None] * right
            d = (columns[None, :, :] + ((y * half)[:, None] * up)[:, None, :]).reshape(n, 3)
            d /= np.linalg.norm(d, axis=1)[:, None]
            o = np.broadcast_to(self.position, d.shape).copy()
        else:
            half_w = self.width / 2.0
            columns = self.position + (x * half_w)[:, None] * right
            o = columns[None, :, :] + ((y * half_w / aspect)[:, None] * up)[:, None, :]
            o = o.reshape(n, 3)
            d = np.broadcast_to(forward, o.shape).copy()
        return o, d


def parse_camera(data: object, where: str) -> Camera:
    """A :class:`Camera` from a ``[camera]`` table."""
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
        )
    except SpectralError as exc:
        raise SpectralError(f"{where}: {exc}") from None

"""Colour difference: CIE L*a*b* and ΔE (2000 by default), computed in bounded chunks."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError
from .spaces import ColourSpace, colour_space


def xyz_to_lab(xyz: ArrayLike, white_xy: tuple[float, float]) -> NDArray[np.float64]:
    """CIE L*a*b* of XYZ (Y = 1 for the reference white) against the white ``white_xy``."""
    from ..colour_science import colour, quiet

    with quiet():
        return np.asarray(colour.XYZ_to_Lab(np.asarray(xyz, dtype=np.float64), np.array(white_xy)))


DELTA_E_CHUNK = 1 << 15  # samples per chunk: colour-science's ΔE 2000 makes ~40 float64
# temporaries per sample; chunks bound them to ~10 MB whatever the image size (a 1080p image
# in one piece took 700 MB) and keep them in cache (5× faster there, measured).


FLOAT32_MAX = float(np.finfo(np.float32).max)
"""The largest colour component ΔE takes (the images' type): L*a*b* of larger ones overflow
ΔE 2000's seventh powers."""


def delta_e(
    rgb_a: ArrayLike,
    rgb_b: ArrayLike,
    space: str | ColourSpace = "srgb-linear",
    method: str = "CIE 2000",
    progress: bool | None = False,
) -> NDArray[np.float64]:
    """
    Per-sample colour difference of two linear colours in ``space`` (ΔE 2000 default).

    Computed in L*a*b* under the space's white (white = Y 1); unitless, shape of the
    inputs' broadcast without the channel axis; NaN where either colour is not finite or
    beyond the float32 range (±3.4e38). Computed in chunks of
    :data:`DELTA_E_CHUNK` samples (bounded memory), only where the colours differ (equal
    finite colours are 0 exactly: e.g. a render's background, the same in both models);
    ``progress`` shows a bar over the chunks (None: on a terminal).

    Parameters
    ----------
    rgb_a, rgb_b : array_like
        Linear colours in ``space``, channels last, shapes (..., 3) that broadcast.
    space : str or ColourSpace, optional
        The space of both colours; default ``"srgb-linear"``.
    method : str, optional
        A colour-science ``delta_E`` method: ``"CIE 2000"`` (default), ``"CIE 1976"``,
        ``"CIE 1994"``, ``"CMC"``, ...
    progress : bool or None, optional
        Show a progress bar over the chunks; None: on a terminal. Default False.

    Returns
    -------
    numpy.ndarray
        ΔE per sample, float64, the broadcast shape without its last axis.

    Raises
    ------
    SpectralError
        If the broadcast shape does not have 3 channels last, or ``space`` is unknown.

    Examples
    --------
    >>> import numpy as np
    >>> import spectral as sp
    >>> brick = [0.5, 0.2, 0.1]
    >>> round(float(sp.delta_e(brick, [0.5, 0.22, 0.1])), 3)  # a 2 % step in green
    2.933
    >>> round(float(sp.delta_e(brick, [0.5, 0.22, 0.1], method="CIE 1976")), 3)
    3.781
    >>> float(sp.delta_e(brick, brick))  # equal colours: exactly 0
    0.0
    >>> sp.delta_e(np.full((2, 3, 3), 0.5), [0.5, 0.5, 0.45]).shape  # an image, a colour
    (2, 3)
    """
    from ..colour_science import colour, quiet
    from ..progress import bar

    space = colour_space(space) if isinstance(space, str) else space
    to_xyz = space.matrix_to_xyz.T
    a, b = np.asarray(rgb_a), np.asarray(rgb_b)
    shape = np.broadcast_shapes(a.shape, b.shape)
    if not shape or shape[-1] != 3:
        raise SpectralError(f"ΔE: colours of shape {shape}; expected 3 channels last")
    a = np.broadcast_to(a, shape).reshape(-1, 3)
    b = np.broadcast_to(b, shape).reshape(-1, 3)
    out = np.zeros(len(a))
    # Colours beyond float32 (no image holds them) or not finite have no ΔE: NaN, quietly.
    usable = np.all(np.abs(a) <= FLOAT32_MAX, axis=1) & np.all(np.abs(b) <= FLOAT32_MAX, axis=1)
    out[~usable] = np.nan
    differ = np.flatnonzero(usable & ~np.all(a == b, axis=1))
    starts = range(0, len(differ), DELTA_E_CHUNK)
    label = f"ΔE {method.removeprefix('CIE ')}"
    for start in bar(starts, progress if len(starts) > 1 else False, label, unit="chunk"):
        rows = differ[start : start + DELTA_E_CHUNK]
        lab_a = xyz_to_lab(a[rows] @ to_xyz, space.white_xy)
        lab_b = xyz_to_lab(b[rows] @ to_xyz, space.white_xy)
        with quiet():
            out[rows] = colour.delta_E(lab_a, lab_b, method=method)
    return out.reshape(shape[:-1])

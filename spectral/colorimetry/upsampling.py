"""RGB to spectrum: a smooth reflectance for a linear RGB colour (Jakob & Hanika 2019)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from ..errors import SpectralError
from ..spectra.spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid
from .observer import check_observer
from .projection import Projection
from .spaces import ColourSpace, colour_space, white_spectrum


def rgb_to_reflectance(
    rgb: ArrayLike,
    space: str | ColourSpace = "srgb-linear",
    grid: WavelengthGrid = DEFAULT_GRID,
    observer: str = "cie1931",
) -> Spectrum:
    """
    A smooth reflectance whose colour under the space's white is the linear ``rgb``.

    The Jakob & Hanika (2019) sigmoid-polynomial upsampling of colour-science, cached per
    colour. Components must be in [0, 1].

    Parameters
    ----------
    rgb : array_like
        Three linear components in [0, 1] (any shape with three values).
    space : str or ColourSpace, optional
        The space ``rgb`` is in; its white is the illuminant the colour is matched under.
        Default ``"srgb-linear"``.
    grid : WavelengthGrid, optional
        The grid of the result; default :data:`DEFAULT_GRID`.
    observer : {"cie1931", "cie1964"}, optional
        The observer the colour is matched for; default ``"cie1931"``.

    Returns
    -------
    Spectrum
        A reflectance on ``grid``, shape (Nλ,), named ``rgb:R,G,B``.

    Raises
    ------
    SpectralError
        If ``rgb`` is not three numbers in [0, 1], or ``space`` or ``observer`` is unknown.

    Examples
    --------
    >>> import spectral as sp
    >>> brick = sp.rgb_to_reflectance([0.5, 0.2, 0.1])
    >>> brick.name, brick.quantity, brick.values.shape
    ('rgb:0.5,0.2,0.1', <Quantity.REFLECTANCE: 'reflectance'>, (61,))
    >>> sp.Projection.create().reflectance_rgb(brick).round(3).tolist()  # the colour back
    [0.5, 0.2, 0.1]
    """
    space = colour_space(space) if isinstance(space, str) else space
    check_observer(observer)
    values = tuple(float(v) for v in np.asarray(rgb, dtype=np.float64).ravel())
    if len(values) != 3 or not all(0.0 <= v <= 1.0 for v in values):
        raise SpectralError(f"RGB colour {list(values)}: expected three numbers in [0, 1]")
    return _upsample(values, space, grid, observer)


@lru_cache(maxsize=1024)
def _upsample(
    rgb: tuple[float, float, float], space: ColourSpace, grid: WavelengthGrid, observer: str
) -> Spectrum:
    from ..colour_science import colour, quiet
    from ..colour_tables import OBSERVERS

    name = f"rgb:{rgb[0]:g},{rgb[1]:g},{rgb[2]:g}"
    if max(rgb) <= 0:
        return Spectrum(grid, np.zeros(grid.count), Quantity.REFLECTANCE, name)
    shape = colour.SpectralShape(grid.start, grid.stop, grid.step)
    with quiet():
        cmf = colour.MSDS_CMFS[OBSERVERS[observer]].copy().align(shape)
    white = white_spectrum(space, grid)
    illuminant = colour.SpectralDistribution(white.values, grid.wavelengths)
    # The RGB model's surface colour is P(R·W) / P(W) (see Projection.reflectance_rgb);
    # Jakob 2019 matches XYZ normalised so the perfect diffuser under W has Y = 1.
    projection = Projection.create(grid, observer, space)
    target = (np.asarray(rgb) * projection(white.values)) @ space.matrix_to_xyz.T
    xyz = target / projection.xyz(white.values)[1]
    with quiet():
        sd = colour.recovery.XYZ_to_sd_Jakob2019(xyz, cmfs=cmf, illuminant=illuminant)
    values = np.clip(np.asarray(sd.values), 0.0, 1.0)
    return Spectrum(grid, values, Quantity.REFLECTANCE, name)

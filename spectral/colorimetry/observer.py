"""CIE standard observers: colour matching functions and the photopic V(λ), and the
wavelength range they cover.

A wavelength grid may extend below and above the observer's data (UV that excites a
fluorescent surface, near infrared): those bands carry energy and photons through a scene
and project to zero colour, as the colour matching functions are zero outside their data
(the CIE tables end at 360 and 830 nm, where every function is below 2·10⁻⁴ of its peak).
A grid must still reach into the observer's range, else no colour can be made.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError, suggest
from ..spectra.spectrum import DEFAULT_GRID, WavelengthGrid

OBSERVER_NAMES = ("cie1931", "cie1964")


def check_observer(observer: str) -> str:
    """``observer`` when it is one of OBSERVER_NAMES, else a SpectralError naming them."""
    if observer not in OBSERVER_NAMES:
        raise SpectralError(
            f"unknown observer {observer!r}{suggest(observer, OBSERVER_NAMES)}; "
            f"expected one of {', '.join(OBSERVER_NAMES)}"
        )
    return observer


@lru_cache(maxsize=4)
def observer_range(observer: str = "cie1931") -> tuple[float, float]:
    """First and last wavelength (nm) of the observer's colour matching functions."""
    from ..colour_tables import cmfs_table

    wl = cmfs_table(check_observer(observer)).wavelengths
    return float(wl[0]), float(wl[-1])


def check_grid(grid: WavelengthGrid, observer: str = "cie1931", where: str = "") -> None:
    """Raise a SpectralError, prefixed by ``where`` (the field or file that gave the grid),
    unless at least one of ``grid``'s wavelengths lies within the observer's data (bands
    beyond it are allowed: they project to zero colour)."""
    lo, hi = observer_range(observer)
    wl = grid.wavelengths
    if not np.any((wl >= lo) & (wl <= hi)):
        prefix = f"{where}: " if where else ""
        raise SpectralError(
            f"{prefix}the grid {grid} has no band within the {observer} observer's data, "
            f"{lo:g}–{hi:g} nm, so it has no colour; choose a grid that overlaps it (bands "
            "beyond it are allowed and project to zero colour)"
        )


@lru_cache(maxsize=32)
def cmfs(grid: WavelengthGrid = DEFAULT_GRID, observer: str = "cie1931") -> NDArray[np.float64]:
    """
    Colour matching functions x̄, ȳ, z̄ on ``grid``, shape (Nλ, 3), unitless.

    colour-science's tables, linearly interpolated to the grid's wavelengths, and zero at
    wavelengths outside the tables (360–830 nm for both observers): such bands have no
    colour, so a spectrum's projection on a grid that extends beyond the observer equals
    the projection of its part inside. Cached per (grid, observer), so the array is
    read-only.

    Parameters
    ----------
    grid : WavelengthGrid, optional
        The wavelengths; default :data:`DEFAULT_GRID`. At least one must lie within the
        observer's data (360–830 nm for both); the others get zeros.
    observer : {"cie1931", "cie1964"}, optional
        The CIE 1931 2° or the CIE 1964 10° standard observer; default ``"cie1931"``.

    Returns
    -------
    numpy.ndarray
        x̄, ȳ, z̄ in the columns, shape (Nλ, 3), float64, read-only.

    Raises
    ------
    SpectralError
        If ``observer`` is unknown or no wavelength of ``grid`` lies within the observer's
        data.

    Examples
    --------
    >>> import spectral as sp
    >>> bars = sp.cmfs()
    >>> bars.shape
    (61, 3)
    >>> bars[31].round(4).tolist()  # x̄, ȳ, z̄ at 555 nm: the peak of ȳ
    [0.5121, 1.0, 0.0057]
    >>> sp.cmfs(sp.WavelengthGrid(380.0, 780.0, 5.0), "cie1964").shape
    (81, 3)
    >>> sp.cmfs(sp.WavelengthGrid(300.0, 780.0, 10.0))[:7, 1].tolist()  # zero below 360 nm
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.917e-06]
    """
    from ..colour_tables import cmfs_table

    data = cmfs_table(check_observer(observer))  # colour-science's, from the table cache
    wl = data.wavelengths
    check_grid(grid, observer)
    # Zero outside the tables: those bands carry light through a scene but have no colour.
    values = np.stack(
        [np.interp(grid.wavelengths, wl, data.values[:, i], left=0.0, right=0.0) for i in range(3)],
        -1,
    )
    values.flags.writeable = False
    return values


@lru_cache(maxsize=32)
def xyz_weights(
    grid: WavelengthGrid = DEFAULT_GRID, observer: str = "cie1931"
) -> NDArray[np.float64]:
    """The rendering normalisation's weights, (Nλ, 3), unitless: ``values @ weights`` is
    XYZ = Σ cmf·L / Σ ȳ, so a flat spectrum of 1 has Y = 1 on any grid and Y keeps the
    unit of L (see :mod:`spectral.colorimetry.projection`)."""
    bars = cmfs(grid, observer)
    weights = bars / bars[:, 1].sum()
    weights.flags.writeable = False
    return weights


def luminance(values: NDArray[np.float64], grid: WavelengthGrid, observer: str) -> float:
    """Y of one spectrum's ``values`` on ``grid`` by :func:`xyz_weights` (the unit of the
    values: a flat 1 has Y = 1)."""
    return float((np.asarray(values, dtype=np.float64) @ xyz_weights(grid, observer))[1])


@lru_cache(maxsize=32)
def photopic_efficiency(grid: WavelengthGrid = DEFAULT_GRID) -> NDArray[np.float64]:
    """CIE 1924 photopic luminous efficiency V(λ) on ``grid``, shape (Nλ,), unitless; zero
    outside its table (360–830 nm)."""
    from ..colour_tables import photopic_table

    data = photopic_table()  # colour-science's, from the table cache
    values = np.interp(grid.wavelengths, data.wavelengths, data.values, left=0.0, right=0.0)
    values.flags.writeable = False
    return values

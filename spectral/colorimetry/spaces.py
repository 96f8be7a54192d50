"""Output colour spaces: linear RGB spaces from colour-science, sRGB-encoded, XYZ; each
space's white and its spectrum.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import SpectralError, suggest
from ..spectra.spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid


@dataclass(frozen=True, eq=False)
class ColourSpace:
    """
    An output space: linear channels from XYZ by ``matrix_from_xyz``, then ``encode``.

    ``white_xy`` is the space's white chromaticity; a surface's RGB in the RGB model is its
    colour under the illuminant ``white_name`` (a colour-science illuminant, or a CIE D-series
    spectrum at ``white_xy`` when colour-science has none by that name).

    Get one by name with :func:`colour_space`. :meth:`encode` and :meth:`decode` apply and
    undo the transfer function (only ``srgb`` has one; negative values by the mirrored
    curve); ``matrix_to_xyz`` is the inverse matrix; ``chromaticities`` the EXR header's
    eight numbers.

    Parameters
    ----------
    name : str
        The space's name, e.g. ``"srgb-linear"``, ``"srgb"``, ``"xyz"``, ``"acescg"``.
    matrix_from_xyz : numpy.ndarray
        XYZ (Y = 1 scale) to the linear channels, shape (3, 3): ``rgb = M @ xyz``.
    white_xy : tuple of float
        The white's CIE 1931 chromaticity (x, y).
    white_name : str
        The white's illuminant name, e.g. ``"D65"``.
    primaries_xy : tuple of float or None
        (rx, ry, gx, gy, bx, by); None for XYZ.
    encoded : bool, optional
        Whether the channels carry the sRGB transfer curve; default False (linear).

    Examples
    --------
    >>> import numpy as np
    >>> import spectral as sp
    >>> srgb = sp.colour_space("srgb")
    >>> srgb.white_name, srgb.white_xy, srgb.encoded
    ('D65', (0.3127, 0.329), True)
    >>> srgb.chromaticities
    (0.64, 0.33, 0.3, 0.6, 0.15, 0.06, 0.3127, 0.329)
    >>> srgb.encode(np.array([0.18, -0.18])).round(4).tolist()  # 18 % grey, mirrored
    [0.4614, -0.4614]
    """

    name: str
    matrix_from_xyz: NDArray[np.float64]
    white_xy: tuple[float, float]
    white_name: str
    primaries_xy: tuple[float, ...] | None
    encoded: bool = False

    @property
    def is_linear(self) -> bool:
        return not self.encoded

    def encode(self, linear: NDArray[np.float64]) -> NDArray[np.float64]:
        """Apply the transfer function (only 'srgb' has one here); linear spaces pass through.
        Negative values (out of gamut) are encoded by the mirrored curve, −encode(|x|), so
        their size reads on the same scale (the linear segment alone gave −43.9 for −3.4)."""
        if not self.encoded:
            return linear
        return _srgb_curve(np.asarray(linear, dtype=np.float64), inverse=True)

    def decode(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inverse of :meth:`encode` (negative values by the mirrored curve too)."""
        if not self.encoded:
            return values
        return _srgb_curve(np.asarray(values, dtype=np.float64), inverse=False)

    @property
    def matrix_to_xyz(self) -> NDArray[np.float64]:
        return np.linalg.inv(self.matrix_from_xyz)

    @property
    def chromaticities(self) -> tuple[float, ...]:
        """(rx, ry, gx, gy, bx, by, wx, wy) for an EXR header; XYZ uses the CIE primaries."""
        if self.primaries_xy is None:  # OpenEXR's convention for XYZ: identity, white E
            return (1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1 / 3, 1 / 3)
        return (*self.primaries_xy, *self.white_xy)


def _srgb_curve(values: NDArray[np.float64], inverse: bool) -> NDArray[np.float64]:
    """colour-science's sRGB inverse EOTF (``inverse``: linear to encoded) or EOTF of
    ``values``, mirrored for negatives. From its curve tabulated in the table cache (within
    1e-7, no import of colour-science; encoded values to 2, linear to 4.95; each value's
    place in the evenly spaced table is one division); beyond the table (and for non-finite
    values), colour-science's function."""
    from ..colour_tables import srgb_curve

    curve = srgb_curve()
    size = np.abs(values)
    if inverse:
        table, position = curve.inverse_eotf, np.sqrt(size)
        np.sqrt(position, out=position)
        position *= 1.0 / curve.root_step
    else:
        table, position = curve.eotf, size * (1.0 / curve.encoded_step)
    last = len(table) - 1
    on_table = position <= last  # False for NaN and beyond the table
    everywhere = bool(on_table.all())
    if not everywhere:
        position[~on_table] = 0.0
    below = position.astype(np.intp)
    np.minimum(below, last - 1, out=below)
    position -= below  # the fraction of the step
    low = np.take(table, below)
    out = np.take(table, below + 1)
    out -= low
    out *= position
    out += low
    if not everywhere:
        from ..colour_science import colour, quiet

        curve_function = colour.models.eotf_inverse_sRGB if inverse else colour.models.eotf_sRGB
        with quiet():
            out = np.where(on_table, out, np.asarray(curve_function(size)))
    return np.copysign(out, values)


SPACE_ALIASES = {
    "srgb-linear": "sRGB",
    "linear-srgb": "sRGB",
    "srgb": "sRGB",
    "rec709": "ITU-R BT.709",
    "rec2020": "ITU-R BT.2020",
    "acescg": "ACEScg",
    "aces2065-1": "ACES2065-1",
    "display-p3": "Display P3",
    "adobe-rgb": "Adobe RGB (1998)",
    "prophoto": "ProPhoto RGB",
}


@cache
def colour_space(name: str = "srgb-linear") -> ColourSpace:
    """
    The output space called ``name``.

    ``srgb-linear`` (default), ``srgb`` (sRGB-encoded), ``xyz``, or any RGB colourspace
    colour-science knows (case-insensitive, e.g. ``ACEScg``, ``ITU-R BT.2020``); named RGB
    spaces give linear values. ``xyz`` is reported relative to D65 (for L*a*b* and ΔE).
    Cached per name.

    Parameters
    ----------
    name : str, optional
        The space's name; default ``"srgb-linear"``.

    Returns
    -------
    ColourSpace
        The space.

    Raises
    ------
    SpectralError
        If no space has that name (the message suggests the nearest, and the names that
        contain it: 'P3' suggests 'DCI-P3' and 'Display P3').

    Examples
    --------
    >>> import spectral as sp
    >>> space = sp.colour_space()
    >>> space.name, space.is_linear, space.white_name
    ('srgb-linear', True, 'D65')
    >>> space.matrix_from_xyz.round(4)[0].tolist()  # XYZ to linear R
    [3.2406, -1.5372, -0.4986]
    >>> sp.colour_space("ACEScg").white_name
    'ACES'
    >>> sp.colour_space("srgbb")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: unknown colour space 'srgbb' (did you mean 'sRGB' ...
    """
    from ..colour_tables import rgb_space, rgb_space_names

    if name.lower() == "xyz":
        # XYZ is reported relative to D65 for Lab and ΔE, the default space's white.
        return ColourSpace("xyz", np.eye(3), (0.3127, 0.3290), "D65", None, False)
    key = SPACE_ALIASES.get(name.lower())
    if key is None:
        lowered = {k.lower(): k for k in rgb_space_names()}
        key = lowered.get(name.lower())
    if key is None:
        choices = ["xyz", *SPACE_ALIASES, *rgb_space_names()]
        hint = suggest(name, choices, contains=True, most=6)  # 'P3' finds 'Display P3'
        raise SpectralError(
            f"unknown colour space {name!r}{hint}; expected srgb-linear, srgb, xyz or a "
            "colour-science RGB colourspace name"
        )
    cs = rgb_space(key)  # colour-science's, from the table cache
    canonical = name.lower() if name.lower() in SPACE_ALIASES else key
    return ColourSpace(
        canonical,
        np.array(cs.matrix_from_xyz, dtype=np.float64),
        cs.white_xy,
        cs.white_name,
        cs.primaries_xy,
        encoded=name.lower() == "srgb",
    )


def white_spectrum(space: ColourSpace, grid: WavelengthGrid = DEFAULT_GRID) -> Spectrum:
    """Relative spectrum of the space's white (its illuminant), on ``grid``."""
    return _white_spectrum(space.white_name, space.white_xy, grid)


@lru_cache(maxsize=32)
def _white_spectrum(white_name: str, white_xy: tuple[float, float], grid) -> Spectrum:
    from ..colour_tables import white_table

    sd = white_table(white_name, white_xy)  # the named illuminant, else the D series
    if sd is None:  # a white no colourspace has: colour-science's D series at its xy
        from ..colour_science import colour, quiet

        with quiet():
            sd = colour.sd_CIE_illuminant_D_series(np.array(white_xy))
    return Spectrum.from_samples(
        sd.wavelengths, sd.values, grid, Quantity.RELATIVE, f"white:{white_name}", "hold"
    )


def xyz_to_space(xyz: ArrayLike, space: str | ColourSpace = "srgb-linear") -> NDArray[np.float64]:
    """
    XYZ (Y = 1 scale) to the channels of ``space``, encoded if the space is.

    Parameters
    ----------
    xyz : array_like
        CIE XYZ on the last axis, shape (..., 3), Y = 1 scale.
    space : str or ColourSpace, optional
        The output space, or its name for :func:`colour_space`; default
        ``"srgb-linear"``.

    Returns
    -------
    numpy.ndarray
        The space's channels, shape (..., 3), float64 (sRGB-encoded for ``"srgb"``).

    Raises
    ------
    SpectralError
        If ``space`` is a name no space has.

    Examples
    --------
    D65's white is (1, 1, 1) in sRGB; a ColorChecker patch's XYZ in linear and encoded sRGB:

    >>> import spectral as sp
    >>> sp.xyz_to_space([0.9505, 1.0, 1.089]).round(3).tolist()
    [1.0, 1.0, 1.0]
    >>> xyz = sp.spectrum_to_xyz(sp.resolve("colorchecker:1"))
    >>> sp.xyz_to_space(xyz).round(3).tolist()
    [0.175, 0.078, 0.05]
    >>> sp.xyz_to_space(xyz, "srgb").round(3).tolist()
    [0.456, 0.31, 0.248]
    """
    space = colour_space(space) if isinstance(space, str) else space
    return space.encode(np.asarray(xyz, dtype=np.float64) @ space.matrix_from_xyz.T)

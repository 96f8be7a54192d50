"""CIE observers, projection of spectra to XYZ and RGB colourspaces, upsampling, ΔE.

Normalisation of the rendering projection (as pbrt-v4 and Mitsuba 3 do it): for spectral
values L(λ) on a grid,

    XYZ = Σ cmf(λ) L(λ) / Σ ȳ(λ)

so a flat spectrum of 1 has Y = 1 on any grid, and Y keeps the unit of L (a spectral radiance
in W·sr⁻¹·m⁻²·nm⁻¹ gives Y as a ȳ-weighted mean spectral radiance; luminance in cd/m² is
K_m · Σȳ·Δλ · Y). Colorimetry of a reflectance under an illuminant normalises instead so the
perfect diffuser has Y = 1, as CIE 15 does.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import SpectralError, suggest
from .spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid
from .units import K_M_LM_PER_W

OBSERVER_NAMES = ("cie1931", "cie1964")


def _check_observer(observer: str) -> str:
    if observer not in OBSERVER_NAMES:
        raise SpectralError(
            f"unknown observer {observer!r}{suggest(observer, OBSERVER_NAMES)}; "
            f"expected one of {', '.join(OBSERVER_NAMES)}"
        )
    return observer


@lru_cache(maxsize=4)
def observer_range(observer: str = "cie1931") -> tuple[float, float]:
    """First and last wavelength (nm) of the observer's colour matching functions."""
    from ._colour import OBSERVERS, colour, quiet

    with quiet():
        wl = colour.MSDS_CMFS[OBSERVERS[_check_observer(observer)]].wavelengths
    return float(wl[0]), float(wl[-1])


def check_grid(grid: WavelengthGrid, observer: str = "cie1931", where: str = "") -> None:
    """Raise a SpectralError, prefixed by ``where`` (the field or file that gave the grid),
    unless ``grid`` lies within the observer's data."""
    lo, hi = observer_range(observer)
    if grid.start < lo or grid.stop > hi:
        prefix = f"{where}: " if where else ""
        raise SpectralError(
            f"{prefix}the grid {grid} leaves the {observer} observer's data, {lo:g}–{hi:g} "
            "nm; choose a grid within it"
        )


@lru_cache(maxsize=32)
def cmfs(grid: WavelengthGrid = DEFAULT_GRID, observer: str = "cie1931") -> NDArray[np.float64]:
    """Colour matching functions x̄, ȳ, z̄ on ``grid``, shape (Nλ, 3), unitless."""
    from ._colour import OBSERVERS, colour, quiet

    with quiet():
        data = colour.MSDS_CMFS[OBSERVERS[_check_observer(observer)]]
    wl = data.wavelengths
    check_grid(grid, observer)
    values = np.stack([np.interp(grid.wavelengths, wl, data.values[:, i]) for i in range(3)], -1)
    values.flags.writeable = False
    return values


@lru_cache(maxsize=32)
def photopic_efficiency(grid: WavelengthGrid = DEFAULT_GRID) -> NDArray[np.float64]:
    """CIE 1924 photopic luminous efficiency V(λ) on ``grid``, shape (Nλ,), unitless."""
    from ._colour import colour, quiet

    with quiet():
        data = colour.colorimetry.SDS_LEFS_PHOTOPIC["CIE 1924 Photopic Standard Observer"]
    values = np.interp(grid.wavelengths, data.wavelengths, data.values)
    values.flags.writeable = False
    return values


# --- colourspaces -------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ColourSpace:
    """An output space: linear channels from XYZ by ``matrix_from_xyz``, then ``encode``.

    ``white_xy`` is the space's white chromaticity; a surface's RGB in the RGB model is its
    colour under the illuminant ``white_name`` (a colour-science illuminant, or a CIE D-series
    spectrum at ``white_xy`` when colour-science has none by that name).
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
        """Apply the transfer function (only 'srgb' has one here); linear spaces pass through."""
        if not self.encoded:
            return linear
        from ._colour import colour, quiet

        with quiet():
            return np.asarray(colour.models.eotf_inverse_sRGB(linear))

    def decode(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self.encoded:
            return values
        from ._colour import colour, quiet

        with quiet():
            return np.asarray(colour.models.eotf_sRGB(values))

    @property
    def matrix_to_xyz(self) -> NDArray[np.float64]:
        return np.linalg.inv(self.matrix_from_xyz)

    @property
    def chromaticities(self) -> tuple[float, ...]:
        """(rx, ry, gx, gy, bx, by, wx, wy) for an EXR header; XYZ uses the CIE primaries."""
        if self.primaries_xy is None:  # OpenEXR's convention for XYZ: identity, white E
            return (1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1 / 3, 1 / 3)
        return (*self.primaries_xy, *self.white_xy)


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
    """The output space called ``name``: ``srgb-linear`` (default), ``srgb`` (sRGB-encoded),
    ``xyz``, or any RGB colourspace colour-science knows (case-insensitive, e.g.
    ``ACEScg``, ``ITU-R BT.2020``); named RGB spaces give linear values."""
    from ._colour import colour

    if name.lower() == "xyz":
        # XYZ is reported relative to D65 for Lab and ΔE, the default space's white.
        return ColourSpace("xyz", np.eye(3), (0.3127, 0.3290), "D65", None, False)
    key = SPACE_ALIASES.get(name.lower())
    if key is None:
        lowered = {k.lower(): k for k in colour.RGB_COLOURSPACES}
        key = lowered.get(name.lower())
    if key is None:
        choices = ["xyz", *SPACE_ALIASES, *colour.RGB_COLOURSPACES]
        raise SpectralError(
            f"unknown colour space {name!r}{suggest(name, choices)}; expected srgb-linear, "
            "srgb, xyz or a colour-science RGB colourspace name"
        )
    cs = colour.RGB_COLOURSPACES[key]
    canonical = name.lower() if name.lower() in SPACE_ALIASES else key
    return ColourSpace(
        canonical,
        np.asarray(cs.matrix_XYZ_to_RGB, dtype=np.float64),
        (float(cs.whitepoint[0]), float(cs.whitepoint[1])),
        str(cs.whitepoint_name),
        tuple(float(v) for v in np.asarray(cs.primaries).ravel()),
        encoded=name.lower() == "srgb",
    )


def white_spectrum(space: ColourSpace, grid: WavelengthGrid = DEFAULT_GRID) -> Spectrum:
    """Relative spectrum of the space's white (its illuminant), on ``grid``."""
    return _white_spectrum(space.white_name, space.white_xy, grid)


@lru_cache(maxsize=32)
def _white_spectrum(white_name: str, white_xy: tuple[float, float], grid) -> Spectrum:
    from ._colour import colour, quiet

    with quiet():
        if white_name in colour.SDS_ILLUMINANTS:
            sd = colour.SDS_ILLUMINANTS[white_name]
        else:
            sd = colour.sd_CIE_illuminant_D_series(np.array(white_xy))
    return Spectrum.from_samples(
        sd.wavelengths, sd.values, grid, Quantity.RELATIVE, f"white:{white_name}", "hold"
    )


# --- projection ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Projection:
    """Linear map from spectral values on ``grid`` to the linear channels of ``space``.

    ``matrix`` has shape (Nλ, 3): ``values @ matrix`` projects. The ``space``'s encoding
    (sRGB's transfer curve) is not part of it; apply ``space.encode`` at output time.
    """

    grid: WavelengthGrid
    observer: str
    space: ColourSpace
    matrix: NDArray[np.float64]
    xyz_matrix: NDArray[np.float64]

    @classmethod
    def create(
        cls,
        grid: WavelengthGrid = DEFAULT_GRID,
        observer: str = "cie1931",
        space: str | ColourSpace = "srgb-linear",
    ) -> Projection:
        space = colour_space(space) if isinstance(space, str) else space
        bars = cmfs(grid, observer)
        xyz_matrix = bars / bars[:, 1].sum()
        matrix = xyz_matrix @ space.matrix_from_xyz.T
        return cls(grid, observer, space, matrix, xyz_matrix)

    def __call__(self, values: ArrayLike | Spectrum) -> NDArray[np.float64]:
        """Project values with the wavelength axis last: (..., Nλ) → (..., 3)."""
        if isinstance(values, Spectrum):
            values = values.values
        return np.asarray(values, dtype=np.float64) @ self.matrix

    def xyz(self, values: ArrayLike | Spectrum) -> NDArray[np.float64]:
        """(..., Nλ) → XYZ with this projection's normalisation (flat 1 has Y = 1)."""
        if isinstance(values, Spectrum):
            values = values.values
        return np.asarray(values, dtype=np.float64) @ self.xyz_matrix

    def reflectance_rgb(self, reflectance: Spectrum) -> NDArray[np.float64]:
        """The RGB model's colour for a surface: its colour under the space's white,
        white-balanced so the perfect reflector is (1, 1, 1)."""
        white = white_spectrum(self.space, self.grid).values
        return self(reflectance.values * white) / self(white)


# --- colorimetry --------------------------------------------------------------------------


def spectrum_to_xyz(
    spectrum: Spectrum,
    illuminant: Spectrum | None = None,
    observer: str = "cie1931",
) -> NDArray[np.float64]:
    """CIE XYZ of a spectrum.

    - a reflectance: under ``illuminant`` (default D65), normalised so that the perfect
      diffuser has Y = 1 (colour-science's Y = 100 scale divided by 100);
    - an energy spectrum (W·nm⁻¹ per geometry): absolute, XYZ = K_m Σ cmf L Δλ, so Y is in
      lm (for W/nm) or cd/m² (for W·sr⁻¹·m⁻²·nm⁻¹);
    - a relative emission: normalised to Y = 1.
    """
    bars = cmfs(spectrum.grid, observer)
    step = spectrum.grid.step
    if spectrum.quantity is Quantity.REFLECTANCE:
        if illuminant is None:
            from .library import resolve

            illuminant = resolve("cie:D65", spectrum.grid)
        s = illuminant.resample(spectrum.grid).values
        return (spectrum.values * s) @ bars / (s @ bars[:, 1])
    if spectrum.quantity is Quantity.PHOTON:
        spectrum = spectrum.to_energy()
    if spectrum.quantity is Quantity.ENERGY:
        with np.errstate(over="ignore", invalid="ignore"):
            xyz = K_M_LM_PER_W * (spectrum.values @ bars * step)
        if not np.all(np.isfinite(xyz)):
            raise SpectralError(
                f"spectrum {spectrum.name!r}: values up to {spectrum.values.max():g} are too "
                "large for absolute XYZ (it overflows a float64)"
            )
        return xyz
    # A relative emission is normalised to Y = 1: its scale does not matter, so divide by
    # the peak first and huge values (1e308) do not overflow the sum.
    peak = np.max(np.abs(spectrum.values), axis=-1, keepdims=True)
    xyz = (spectrum.values / np.where(peak > 0, peak, 1.0)) @ bars * step
    if np.any(xyz[..., 1] <= 0):
        raise SpectralError(
            f"spectrum {spectrum.name!r} has no luminance on the grid {spectrum.grid}; "
            "a relative emission cannot be normalised to Y = 1"
        )
    return xyz / xyz[..., 1:2]


def xyz_to_space(xyz: ArrayLike, space: str | ColourSpace = "srgb-linear") -> NDArray[np.float64]:
    """XYZ (Y = 1 scale) to the channels of ``space``, encoded if the space is."""
    space = colour_space(space) if isinstance(space, str) else space
    return space.encode(np.asarray(xyz, dtype=np.float64) @ space.matrix_from_xyz.T)


def xyz_to_lab(xyz: ArrayLike, white_xy: tuple[float, float]) -> NDArray[np.float64]:
    """CIE L*a*b* of XYZ (Y = 1 for the reference white) against the white ``white_xy``."""
    from ._colour import colour, quiet

    with quiet():
        return np.asarray(colour.XYZ_to_Lab(np.asarray(xyz, dtype=np.float64), np.array(white_xy)))


DELTA_E_CHUNK = 1 << 15  # samples per chunk: colour-science's ΔE 2000 makes ~40 float64
# temporaries per sample; chunks bound them to ~10 MB whatever the image size (a 1080p image
# in one piece took 700 MB) and keep them in cache (5× faster there, measured).


def delta_e(
    rgb_a: ArrayLike,
    rgb_b: ArrayLike,
    space: str | ColourSpace = "srgb-linear",
    method: str = "CIE 2000",
    progress: bool | None = False,
) -> NDArray[np.float64]:
    """Per-sample colour difference of two linear colours in ``space`` (ΔE 2000 default),
    computed in L*a*b* under the space's white (white = Y 1); unitless, shape of the
    inputs' broadcast without the channel axis. Computed in chunks of
    :data:`DELTA_E_CHUNK` samples (bounded memory), only where the colours differ (equal
    finite colours are 0 exactly: e.g. a render's background, the same in both models);
    ``progress`` shows a bar over the chunks (None: on a terminal)."""
    from ._colour import colour, quiet
    from .progress import bar

    space = colour_space(space) if isinstance(space, str) else space
    to_xyz = space.matrix_to_xyz.T
    a, b = np.asarray(rgb_a), np.asarray(rgb_b)
    shape = np.broadcast_shapes(a.shape, b.shape)
    if not shape or shape[-1] != 3:
        raise SpectralError(f"ΔE: colours of shape {shape}; expected 3 channels last")
    a = np.broadcast_to(a, shape).reshape(-1, 3)
    b = np.broadcast_to(b, shape).reshape(-1, 3)
    out = np.zeros(len(a))
    differ = np.flatnonzero(~(np.all(a == b, axis=1) & np.all(np.isfinite(a), axis=1)))
    starts = range(0, len(differ), DELTA_E_CHUNK)
    label = f"ΔE {method.removeprefix('CIE ')}"
    for start in bar(starts, progress if len(starts) > 1 else False, label, unit="chunk"):
        rows = differ[start : start + DELTA_E_CHUNK]
        lab_a = xyz_to_lab(a[rows] @ to_xyz, space.white_xy)
        lab_b = xyz_to_lab(b[rows] @ to_xyz, space.white_xy)
        with quiet():
            out[rows] = colour.delta_E(lab_a, lab_b, method=method)
    return out.reshape(shape[:-1])


# --- upsampling ---------------------------------------------------------------------------


def rgb_to_reflectance(
    rgb: ArrayLike,
    space: str | ColourSpace = "srgb-linear",
    grid: WavelengthGrid = DEFAULT_GRID,
    observer: str = "cie1931",
) -> Spectrum:
    """A smooth reflectance whose colour under the space's white is the linear ``rgb``
    (Jakob & Hanika 2019, colour-science), cached per colour. Components must be in [0, 1]."""
    space = colour_space(space) if isinstance(space, str) else space
    _check_observer(observer)
    values = tuple(float(v) for v in np.asarray(rgb, dtype=np.float64).ravel())
    if len(values) != 3 or not all(0.0 <= v <= 1.0 for v in values):
        raise SpectralError(f"RGB colour {list(values)}: expected three numbers in [0, 1]")
    return _upsample(values, space, grid, observer)


@lru_cache(maxsize=1024)
def _upsample(
    rgb: tuple[float, float, float], space: ColourSpace, grid: WavelengthGrid, observer: str
) -> Spectrum:
    from ._colour import OBSERVERS, colour, quiet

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

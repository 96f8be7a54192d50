"""One naming syntax for spectra, shared by the Python API, the command line and scenes.

=======================  ==========================================================
``cie:D65``              a CIE illuminant colour-science ships (``cie:F2`` = ``FL2``)
``blackbody:2856``       Planck radiance at T kelvin, W·sr⁻¹·m⁻²·nm⁻¹
``mono:555``             a narrow line at λ nm: unit area, split between the two
                         neighbouring grid samples when λ is between them
``led:450`` ``led:450:30``  a single LED (Ohno 2005) at peak λ nm, FWHM 20 nm or as given
``colorchecker:1``       ColorChecker patch 1–24 or by name (``colorchecker:dark skin``)
``constant:0.5``         a flat spectrum
``gold``                 a shipped metal's normal-incidence reflectance (from its n, k)
``path/to/file.csv``     a CSV file: a header line, then ``wavelength_nm,value`` rows
``0.3*gold``             any of the above scaled by a factor (``gold*0.3`` too)
=======================  ==========================================================
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np

from ..errors import SpectralError, suggest
from ..shipped_data import data_dir
from ..units import PLANCK_J_S, SPEED_OF_LIGHT_M_S
from .csvfile import is_number_text, read_csv
from .spectrum import DEFAULT_GRID, Extrapolation, Quantity, Spectrum, WavelengthGrid

Role = Literal["reflectance", "emission", "any"]
BOLTZMANN_J_PER_K = 1.380649e-23  # exact, SI 2019
LED_DEFAULT_FWHM_NM = 20.0
# Ohno's (2005) LED shape S = (g + 2g⁵)/3, g = exp(-((λ-λ0)/Δλ)²), is half its peak where
# g + 2g⁵ = 1.5 (g = 0.80861), so its full width at half maximum is 2·sqrt(-ln g)·Δλ.
OHNO_FWHM_PER_WIDTH = 0.9218231196498559
PREFIXES = ("cie", "blackbody", "mono", "led", "colorchecker", "constant")
METAL_SPECTRA = ("gold", "silver", "copper", "aluminium", "brass")
"""Reflectance spectra made from the shipped n, k tables (:mod:`spectral.optics`: Au, Ag,
Cu, Al, CuZn), so that one source holds each metal."""


def shipped_dir() -> Path:
    """Folder of the CSV spectra shipped with the package (the data folder's top level)."""
    return data_dir()


SPECTRUM_FOLDERS = ("cornell",)
"""Data subfolders of spectra, named FOLDER_STEM (``cornell_white``: the Cornell box's
measured white); the other subfolders hold refractive indices (:mod:`spectral.optics`)."""


def shipped_spectra() -> dict[str, Path]:
    """Shipped CSV spectra by name: the top level's file stems, and FOLDER_STEM for the
    files of :data:`SPECTRUM_FOLDERS`."""
    folder = shipped_dir()
    if not folder.is_dir():
        return {}
    out = {p.stem: p for p in sorted(folder.glob("*.csv"))}
    for sub in SPECTRUM_FOLDERS:
        out.update({f"{sub}_{p.stem}": p for p in sorted((folder / sub).glob("*.csv"))})
    return out


def metal_reflectance(
    name: str, grid: WavelengthGrid = DEFAULT_GRID, extrapolate: Extrapolation = "error"
) -> Spectrum:
    """Normal-incidence reflectance ((n − 1)² + k²)/((n + 1)² + k²) of the shipped metal
    ``name`` (one of :data:`METAL_SPECTRA`), at its n, k table's own wavelengths, then
    resampled to ``grid`` like any tabulated spectrum."""
    from ..optics import normal_reflectance, parse_ior

    metal = parse_ior(name, f"spectrum {name!r}")
    reflectance = normal_reflectance(metal.table_n, metal.table_k)
    return Spectrum.from_samples(
        metal.table_nm, reflectance, grid, Quantity.REFLECTANCE, name, extrapolate
    )


def _illuminants() -> dict[str, str]:
    from ..colour_tables import illuminant_names

    names = {n.upper(): n for n in illuminant_names()}
    # The CIE writes F2, colour-science FL2: accept both.
    names.update({"F" + n[2:]: n for n in list(names.values()) if n.startswith("FL")})
    return names


def _colorchecker_names() -> list[str]:
    from ..colour_tables import colorchecker_tables

    return list(colorchecker_tables())


def available() -> dict[str, list[str]]:
    """
    Every name `resolve` accepts, grouped by family (parameterised families by example).

    Returns
    -------
    dict of str to list of str
        Keys ``cie``, ``blackbody``, ``mono``, ``led``, ``colorchecker``, ``constant`` and
        ``shipped`` (the metals and the shipped CSV spectra); the parameterised families
        list one pattern with an example, ``colorchecker`` its 24 patches by number and
        name.

    Examples
    --------
    >>> import spectral as sp
    >>> names = sp.available()
    >>> list(names)
    ['cie', 'blackbody', 'mono', 'led', 'colorchecker', 'constant', 'shipped']
    >>> names["colorchecker"][:2]
    ['colorchecker:1 (dark skin)', 'colorchecker:2 (light skin)']
    >>> names["shipped"][:5]
    ['gold', 'silver', 'copper', 'aluminium', 'brass']
    >>> "cie:D65" in names["cie"]
    True
    """
    return {
        "cie": [f"cie:{n}" for n in _illuminants_display()],
        "blackbody": ["blackbody:<kelvin>  e.g. blackbody:2856"],
        "mono": ["mono:<nm>  e.g. mono:555"],
        "led": [f"led:<peak nm>[:<fwhm nm, default {LED_DEFAULT_FWHM_NM:g}>]  e.g. led:450"],
        "colorchecker": [
            f"colorchecker:{i + 1} ({n})" for i, n in enumerate(_colorchecker_names())
        ],
        "constant": ["constant:<value>  e.g. constant:0.5"],
        "shipped": [*METAL_SPECTRA, *shipped_spectra()],
    }


def _illuminants_display() -> list[str]:
    from ..colour_tables import illuminant_names

    # The CIE's names, as documented (F11); colour-science's FL11 is accepted too.
    return ["F" + n[2:] if n.startswith("FL") else n for n in illuminant_names()]


def _from_colour(
    sd, grid: WavelengthGrid, quantity: Quantity, name: str, extrapolate: Extrapolation
) -> Spectrum:
    return Spectrum.from_samples(sd.wavelengths, sd.values, grid, quantity, name, extrapolate)


def mono_line(wavelength_nm: float, grid: WavelengthGrid, name: str = "") -> Spectrum:
    """A line of unit area (Σ v·Δλ = 1) at ``wavelength_nm``, split linearly between the two
    neighbouring samples so that its area and centroid are exact on any grid."""
    if not grid.start <= wavelength_nm <= grid.stop:
        raise SpectralError(
            f"spectrum {name or f'mono:{wavelength_nm:g}'!r}: {wavelength_nm:g} nm is outside "
            f"the grid {grid}"
        )
    pos = (wavelength_nm - grid.start) / grid.step
    lo = min(math.floor(pos), grid.count - 1)
    frac = pos - lo
    values = np.zeros(grid.count)
    values[lo] = (1.0 - frac) / grid.step
    if frac > 1e-12:
        values[lo + 1] = frac / grid.step
    return Spectrum(grid, values, Quantity.RELATIVE, name or f"mono:{wavelength_nm:g}")


def blackbody(temperature_k: float, grid: WavelengthGrid = DEFAULT_GRID) -> Spectrum:
    """Planck spectral radiance at ``temperature_k``, W·sr⁻¹·m⁻²·nm⁻¹ (exact SI constants)."""
    from ..colour_tables import remembered_values

    if not (math.isfinite(temperature_k) and temperature_k > 0):
        raise SpectralError("blackbody: temperature must be a positive number of kelvin")
    c1 = 2 * math.pi * PLANCK_J_S * SPEED_OF_LIGHT_M_S**2
    c2 = PLANCK_J_S * SPEED_OF_LIGHT_M_S / BOLTZMANN_J_PER_K

    def planck():
        from ..colour_science import colour, quiet

        shape = colour.SpectralShape(grid.start, grid.stop, grid.step)
        with quiet():
            return colour.sd_blackbody(temperature_k, shape, c1=c1, c2=c2).values

    values = remembered_values("blackbody", grid.wavelengths, (temperature_k, c1, c2), planck)
    return Spectrum(grid, values, Quantity.ENERGY, f"blackbody:{temperature_k:g}")


def spectrum_names() -> list[str]:
    """The names an unknown spectrum name is matched against for a suggestion: the metals,
    the shipped spectra, the families' prefixes (``blackbody:``, ...) and every CIE
    illuminant (``cie:D65``, ...)."""
    return [
        *METAL_SPECTRA,
        *shipped_spectra(),
        *(f"{p}:" for p in PREFIXES),
        *(f"cie:{n}" for n in _illuminants()),
    ]


def resolve(
    name: str,
    grid: WavelengthGrid = DEFAULT_GRID,
    role: Role = "any",
    base_dir: Path | None = None,
    extrapolate: Extrapolation = "error",
) -> Spectrum:
    """The spectrum called ``name`` (see the module docstring), on ``grid``.

    ``role`` says what the caller needs: a ``"reflectance"`` must be a reflectance in
    [0, 1]; an ``"emission"`` must be a light. Flat constants and CSV files whose header
    does not declare a quantity take the role's. Relative paths are looked up in
    ``base_dir`` (a scene's folder) first. ``extrapolate`` is the policy where ``grid``
    leaves tabulated data: ``"error"`` (default), ``"hold"`` the end values, ``"zero"``.

    Parameters
    ----------
    name : str
        A spectrum name: ``cie:D65``, ``blackbody:2856``, ``mono:555``, ``led:450[:30]``,
        ``colorchecker:1``, ``constant:0.5``, a shipped metal or spectrum, a CSV path, any
        of them with a scale factor ``0.3*gold`` (see :func:`available`).
    grid : WavelengthGrid, optional
        The grid of the result; default :data:`DEFAULT_GRID`.
    role : {"any", "reflectance", "emission"}, optional
        What the caller needs; default ``"any"``.
    base_dir : pathlib.Path, optional
        Folder relative CSV paths are looked up in first; default None.
    extrapolate : {"error", "hold", "zero"}, optional
        The policy where ``grid`` leaves tabulated data; default ``"error"``.

    Returns
    -------
    Spectrum
        The spectrum on ``grid``, shape (Nλ,), named ``name``; its quantity is the
        family's: ``blackbody`` is energy (W·sr⁻¹·m⁻²·nm⁻¹), ``cie``, ``mono`` and ``led``
        relative, ``colorchecker`` and the metals reflectance.

    Raises
    ------
    SpectralError
        If the name is empty or unknown (the message suggests the nearest), a parameter
        is malformed, the file is missing or bad, the grid leaves the data with
        ``extrapolate="error"``, or the spectrum does not fit ``role``.

    Examples
    --------
    >>> import spectral as sp
    >>> d65 = sp.resolve("cie:D65")
    >>> d65.quantity, d65.values.shape
    (<Quantity.RELATIVE: 'relative'>, (61,))
    >>> patch = sp.resolve("colorchecker:1")
    >>> patch.name, round(float(patch.values[20]), 3)  # dark skin at 500 nm
    ('colorchecker:dark skin', 0.061)
    >>> round(sp.resolve("mono:555").integrate(), 6)  # a line of unit area
    1.0
    >>> sp.resolve("blackbody:2856").quantity
    <Quantity.ENERGY: 'energy'>
    >>> sp.resolve("cie:D65", role="reflectance")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: ... emission spectrum ..., but a reflectance is expected here
    """
    if not isinstance(name, str) or not name.strip():
        raise SpectralError(f"spectrum name {name!r}: expected a non-empty string")
    name = name.strip()
    spectrum = _resolve(name, grid, role, base_dir, extrapolate)
    if role == "reflectance":
        if spectrum.quantity is not Quantity.REFLECTANCE:
            raise SpectralError(
                f"spectrum {name!r} is an emission spectrum ({spectrum.quantity.value}), "
                "but a reflectance is expected here"
            )
        spectrum.check_reflectance(f"spectrum {name!r}")
    elif role == "emission" and spectrum.quantity is Quantity.REFLECTANCE:
        raise SpectralError(
            f"spectrum {name!r} is a reflectance, but a light's emission spectrum is expected"
        )
    return spectrum


def _resolve(
    name: str, grid: WavelengthGrid, role: Role, base_dir: Path | None, extrapolate: Extrapolation
) -> Spectrum:
    factor_text, rest = split_factor(name)
    if factor_text:
        factor = _number(factor_text.strip(), name, "a scale factor")
        if factor < 0:
            raise SpectralError(f"spectrum {name!r}: a scale factor must not be negative")
        inner = _resolve(rest.strip(), grid, role, base_dir, extrapolate)
        return Spectrum(grid, inner.values * factor, inner.quantity, name)
    default_quantity = Quantity.REFLECTANCE if role == "reflectance" else Quantity.RELATIVE
    prefix, sep, arg = name.partition(":")
    key = prefix.lower()
    if sep and key in PREFIXES:
        return _resolve_family(key, arg.strip(), name, grid, default_quantity, extrapolate)
    if name.lower().endswith(".csv") or "/" in name or "\\" in name:
        path = Path(name).expanduser()
        if not path.is_absolute() and base_dir is not None and (base_dir / path).exists():
            path = base_dir / path
        if not path.exists():
            raise SpectralError(f"spectrum file {name!r} does not exist")
        return read_csv(path, grid, default_quantity, extrapolate)
    if name in METAL_SPECTRA:
        return metal_reflectance(name, grid, extrapolate)
    shipped = shipped_spectra()
    if name in shipped:
        return _named(read_csv(shipped[name], grid, default_quantity, extrapolate), name)
    # "led450", "mono 555": a family name without its colon; suggest the written form first.
    missing_colon = re.fullmatch(rf"({'|'.join(PREFIXES)})[\s_-]*(\S.*)", name, re.I)
    if missing_colon:
        family, arg = missing_colon.groups()
        hint = f" (did you mean '{family.lower()}:{arg}'?)"
    else:
        hint = suggest(name, spectrum_names())
    raise SpectralError(
        f"unknown spectrum {name!r}{hint}; see 'spectral spectra list' for the names"
    )


def split_factor(name: str) -> tuple[str, str]:
    """A scale factor on either side, ``0.3*gold`` or ``gold*0.3``: (``"0.3"``, ``"gold"``);
    ``("", name)`` without one."""
    factor_text, star, rest = name.partition("*")
    if not (star and is_number_text(factor_text)):
        rest, star, factor_text = name.rpartition("*")
    return (factor_text, rest) if star and is_number_text(factor_text) else ("", name)


def _named(spectrum: Spectrum, name: str) -> Spectrum:
    return Spectrum(spectrum.grid, spectrum.values, spectrum.quantity, name)


def _number(arg: str, name: str, what: str) -> float:
    try:
        value = float(arg)
    except ValueError:
        raise SpectralError(f"spectrum {name!r}: expected {what}, found {arg!r}") from None
    if not math.isfinite(value):
        raise SpectralError(f"spectrum {name!r}: {what} must be finite")
    return value


def _resolve_family(
    family: str,
    arg: str,
    name: str,
    grid: WavelengthGrid,
    default_quantity: Quantity,
    extrapolate: Extrapolation,
) -> Spectrum:
    from ..colour_tables import colorchecker_tables, illuminant_names, illuminant_table

    if family == "cie":
        names = _illuminants()
        key = arg.upper()
        if key not in names:
            raise SpectralError(
                f"unknown CIE illuminant {name!r}"
                f"{suggest(name, [f'cie:{n}' for n in (*names, *illuminant_names())])}; "
                "see 'spectral spectra list'"
            )
        sd = illuminant_table(names[key])  # colour-science's, from the table cache
        return _from_colour(sd, grid, Quantity.RELATIVE, f"cie:{arg}", extrapolate)
    if family == "blackbody":
        temperature = _number(arg, name, "a temperature in kelvin")
        return _named(blackbody(temperature, grid), name)
    if family == "mono":
        return mono_line(_number(arg, name, "a wavelength in nm"), grid, name)
    if family == "led":
        peak_text, _, fwhm_text = arg.partition(":")
        peak = _number(peak_text, name, "a peak wavelength in nm")
        fwhm = _number(fwhm_text, name, "a FWHM in nm") if fwhm_text else LED_DEFAULT_FWHM_NM
        if peak <= 0 or fwhm <= 0:
            raise SpectralError(f"spectrum {name!r}: peak and FWHM must be positive (nm)")
        from ..colour_tables import remembered_values

        width = fwhm / OHNO_FWHM_PER_WIDTH  # so that the curve's FWHM is the one asked for

        def ohno():
            from ..colour_science import colour, quiet

            shape = colour.SpectralShape(grid.start, grid.stop, grid.step)
            with quiet():
                return colour.colorimetry.sd_single_led_Ohno2005(peak, width, shape=shape).values

        values = remembered_values("led Ohno 2005", grid.wavelengths, (peak, width), ohno)
        return Spectrum(grid, values, Quantity.RELATIVE, name)
    if family == "colorchecker":
        patches = colorchecker_tables()
        patch_names = list(patches)
        if arg.isdigit():
            index = int(arg)
            if not 1 <= index <= len(patch_names):
                raise SpectralError(f"spectrum {name!r}: ColorChecker patches are 1 to 24")
            patch = patch_names[index - 1]
        else:
            lowered = {n.lower(): n for n in patch_names}
            # Accept the short name of the neutrals too: "white 9.5" for "white 9.5 (.05 D)".
            short = {n.split(" (")[0].lower(): n for n in patch_names}
            patch = lowered.get(arg.lower()) or short.get(arg.lower())
            if patch is None:
                raise SpectralError(
                    f"unknown ColorChecker patch {name!r}{suggest(arg, patch_names)}; "
                    "use 1–24 or a name from 'spectral spectra list'"
                )
        return _from_colour(
            patches[patch], grid, Quantity.REFLECTANCE, f"colorchecker:{patch}", extrapolate
        )
    if family == "constant":
        value = _number(arg, name, "a number")
        if value < 0:
            raise SpectralError(f"spectrum {name!r}: a constant must not be negative")
        return _named(Spectrum.constant(value, grid, default_quantity), name)
    raise AssertionError(family)


@cache
def colorchecker_names() -> tuple[str, ...]:
    """The 24 patch names in order (patch 1 first)."""
    return tuple(_colorchecker_names())


# --- a spectrum over its own data's range (not a chosen grid) -----------------------------

STEFAN_BOLTZMANN_W_PER_M2_K4 = (
    2 * math.pi**5 * BOLTZMANN_J_PER_K**4 / (15 * PLANCK_J_S**3 * SPEED_OF_LIGHT_M_S**2)
)
"""Stefan–Boltzmann constant σ = 2π⁵k⁴/(15h³c²), W·m⁻²·K⁻⁴ (from the exact SI constants)."""
CSV_SEARCH_GRID = WavelengthGrid(100, 10000, 1)
"""Where a CSV's own samples are looked for (nm), at 1 nm, zero beyond the file's data."""
LED_TAIL_FWHM = 10.0
"""An LED's shape is taken over its peak ± this many FWHM (beyond, it is below 1e-30)."""
ANALYTIC_GRID = WavelengthGrid(360, 830, 1)
"""Where analytic spectra (blackbody) are tabulated for light-quality metrics, nm."""


@dataclass(frozen=True, eq=False)
class SourceData:
    """A spectrum over its own data's range: ``spectrum`` on a uniform grid that covers the
    tabulated data (a CIE table's own samples, a CSV's samples at 1 nm, an LED over its
    tails, a blackbody over 360–830 nm), in the same unit and scale as :func:`resolve`
    gives on any grid; ``origin`` says where it comes from.

    ``total`` is its integral over all wavelengths when that is known analytically (a
    blackbody: σT⁴/π, W·sr⁻¹·m⁻²), else None (the integral is the data's Σ v·Δλ)."""

    spectrum: Spectrum
    origin: str
    total: float | None = None

    @property
    def description(self) -> str:
        """Where the full-range integral comes from and which range it covers."""
        if self.total is not None:
            return f"all wavelengths ({self.origin}: Stefan–Boltzmann σT⁴/π)"
        return f"{self.spectrum.grid.start:g}–{self.spectrum.grid.stop:g} nm ({self.origin})"

    @property
    def range_nm(self) -> tuple[float, float] | None:
        """The wavelengths (nm) the total covers; None for all wavelengths (analytic)."""
        grid = self.spectrum.grid
        return None if self.total is not None else (grid.start, grid.stop)

    def integral(self) -> float:
        """Σ v·Δλ over the data (or the analytic total): the values' unit × nm."""
        return self.total if self.total is not None else self.spectrum.integrate()


def source_data(name: str, base_dir: Path | None = None) -> SourceData | None:
    """The light ``name`` over its own data's range (see :class:`SourceData`), or None when
    it has no data beyond a grid of its own: a ``mono:`` line (all of it lies on the grid)
    or a ``constant:`` (flat everywhere, no range of its own)."""
    name = name.strip()
    factor_text, rest = split_factor(name)
    if factor_text:
        inner = source_data(rest.strip(), base_dir)
        if inner is None:
            return None
        factor = _number(factor_text.strip(), name, "a scale factor")
        total = None if inner.total is None else inner.total * factor
        spectrum = inner.spectrum.scaled(factor)
        return SourceData(_named(spectrum, name), inner.origin, total)
    prefix, sep, arg = name.partition(":")
    key = prefix.lower()
    if sep and key in ("mono", "constant", "colorchecker"):
        return None
    if sep and key == "cie":
        from ..colour_tables import illuminant_table

        known = _illuminants().get(arg.strip().upper())
        if known is None:
            resolve(name)  # raises the named error
            return None
        wl = illuminant_table(known).wavelengths  # the table's own samples, evenly spaced
        grid = WavelengthGrid(float(wl[0]), float(wl[-1]), float(wl[1] - wl[0]))
        spectrum = resolve(name, grid, "emission")
        return SourceData(spectrum, "colour-science's table")
    if sep and key == "blackbody":
        spectrum = resolve(name, ANALYTIC_GRID, "emission")
        temperature = _number(arg.strip(), name, "a temperature in kelvin")
        total = STEFAN_BOLTZMANN_W_PER_M2_K4 * temperature**4 / math.pi
        return SourceData(spectrum, "Planck's law", total)
    if sep and key == "led":
        peak_text, _, fwhm_text = arg.partition(":")
        peak = _number(peak_text, name, "a peak wavelength in nm")
        fwhm = _number(fwhm_text, name, "a FWHM in nm") if fwhm_text else LED_DEFAULT_FWHM_NM
        lo = max(1.0, math.floor(peak - LED_TAIL_FWHM * fwhm))
        grid = WavelengthGrid(lo, max(lo + 1, math.ceil(peak + LED_TAIL_FWHM * fwhm)), 1)
        spectrum = resolve(name, grid, "emission")
        return SourceData(spectrum, f"the Ohno 2005 LED shape to ± {LED_TAIL_FWHM:g} FWHM")
    # A CSV (a path or a shipped name): its samples at 1 nm, cropped to where they are.
    wide = resolve(name, CSV_SEARCH_GRID, "emission", base_dir, extrapolate="zero")
    inside = np.flatnonzero(wide.values > 0)
    if inside.size == 0:
        return None
    first = int(inside[0])
    last = min(max(int(inside[-1]), first + 1), wide.grid.count - 1)  # two samples at least
    first = min(first, last - 1)
    wl = wide.grid.wavelengths
    grid = WavelengthGrid(float(wl[first]), float(wl[last]), 1)
    spectrum = Spectrum(grid, wide.values[first : last + 1], wide.quantity, wide.name)
    return SourceData(spectrum, "the file's non-zero samples, at 1 nm")

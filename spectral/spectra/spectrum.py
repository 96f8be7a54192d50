"""Wavelength grids and spectra: values on a grid plus the quantity they hold.

Conventions
-----------
- Wavelengths are in nm. A grid is uniform: ``start``, ``stop`` (inclusive) and ``step``.
- Resampling from arbitrary (λ, value) samples is *linear* interpolation between the given
  samples (no overshoot, so a reflectance stays within [0, 1]). Outside the samples'
  range the policy is ``"error"`` by default (a grid that leaves the data's range is a
  mistake worth hearing about); ``"hold"`` repeats the end values (colour-science's
  default) and ``"zero"`` pads with zeros.
- Integration is the rectangle rule Σ v(λ_i)·Δλ, the rule of CIE 15 and of
  colour-science's ``sd_to_XYZ(method="Integration")``, so results agree to rounding.

Constants
---------
DEFAULT_GRID
    The package's default grid, :class:`WavelengthGrid` ``()``: 400–700 nm in 5 nm steps,
    61 samples.

Examples
--------
>>> import spectral as sp
>>> sp.DEFAULT_GRID
WavelengthGrid(start=400.0, stop=700.0, step=5.0)
>>> sp.DEFAULT_GRID.count, sp.DEFAULT_GRID.label
(61, '400:700:5')
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..display_hooks import call_hook
from ..errors import SpectralError
from ..units import energy_to_photons, photons_to_energy

Extrapolation = Literal["error", "hold", "zero"]

COMMAND_LINE_HOLD_HINT = "; on the command line, --extrapolate hold"
"""The grid-range error's hint for commands with ``--extrapolate`` (``render`` has none:
it leaves this out)."""


MAX_BANDS = 10_000
"""Most samples a wavelength grid may have (0.047 nm steps over 360–830 nm)."""


MIN_STEP_NM = 0.01
"""Smallest grid step, nm."""


@dataclass(frozen=True)
class WavelengthGrid:
    """
    A uniform wavelength grid; ``start`` and ``stop`` (inclusive) and ``step`` in nm.

    The grid is frozen (hashable, compared by value). :meth:`parse` reads the command
    line's ``"start:stop:step"``; ``count`` is Nλ, ``wavelengths`` the sample wavelengths
    (nm, shape (Nλ,)) and ``label`` the ``start:stop:step`` text.

    Parameters
    ----------
    start : float, optional
        First wavelength, nm; positive. Default 400.
    stop : float, optional
        Last wavelength (inclusive), nm; greater than ``start``. Default 700.
    step : float, optional
        Spacing, nm; at least 0.01 nm, and ``stop - start`` must be a whole number of
        steps. Default 5.

    Raises
    ------
    SpectralError
        If a value is not finite, the grid is not 0 < start < stop with step > 0, the step
        is below 0.01 nm or the grid has more than 10 000 samples, or ``stop - start`` is
        not a whole number of steps.

    Examples
    --------
    >>> import spectral as sp
    >>> grid = sp.WavelengthGrid(380.0, 780.0, 10.0)
    >>> grid.count
    41
    >>> grid.wavelengths[:3].tolist()
    [380.0, 390.0, 400.0]
    >>> print(grid)
    380–780 nm step 10 nm
    >>> sp.WavelengthGrid.parse("400:700:10").count
    31
    >>> sp.WavelengthGrid(400.0, 700.0, 7.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: wavelength grid 400:700:7: stop - start must be a whole ...
    """

    start: float = 400.0
    stop: float = 700.0
    step: float = 5.0

    def __post_init__(self) -> None:
        values = (self.start, self.stop, self.step)
        if not all(math.isfinite(v) for v in values):
            raise SpectralError(f"wavelength grid {self}: values must be finite numbers")
        if self.step <= 0 or self.stop <= self.start or self.start <= 0:
            raise SpectralError(
                f"wavelength grid {self.label}: expected 0 < start < stop and step > 0 (nm)"
            )
        # Bounded before anything is allocated: Nλ values per pixel or vertex follow.
        bands = (self.stop - self.start) / self.step + 1
        if self.step < MIN_STEP_NM or bands > MAX_BANDS:
            count = f"{bands:.0f}" if bands < 1e9 else f"{bands:.3g}"
            raise SpectralError(
                f"wavelength grid {self.label}: {count} bands; expected at most {MAX_BANDS} "
                f"bands and a step of at least {MIN_STEP_NM:g} nm"
            )
        n = (self.stop - self.start) / self.step
        if abs(n - round(n)) > 1e-6:
            raise SpectralError(
                f"wavelength grid {self.label}: stop - start must be a whole number of steps"
            )

    @classmethod
    def parse(cls, text: str) -> WavelengthGrid:
        """Parse ``"start:stop:step"`` in nm, e.g. ``"400:700:5"``."""
        parts = text.split(":")
        try:
            if len(parts) != 3:
                raise ValueError
            start, stop, step = (float(p) for p in parts)
        except ValueError:
            raise SpectralError(
                f"grid {text!r}: expected START:STOP:STEP in nm, e.g. 400:700:5"
            ) from None
        return cls(start, stop, step)

    @property
    def count(self) -> int:
        """Number of samples Nλ."""
        return round((self.stop - self.start) / self.step) + 1

    @property
    def wavelengths(self) -> NDArray[np.float64]:
        """Sample wavelengths, nm."""
        return self.start + self.step * np.arange(self.count, dtype=np.float64)

    @property
    def label(self) -> str:
        """``start:stop:step`` as the command line writes it."""
        return f"{self.start:g}:{self.stop:g}:{self.step:g}"

    def __str__(self) -> str:
        return f"{self.start:g}–{self.stop:g} nm step {self.step:g} nm"


DEFAULT_GRID = WavelengthGrid()


class Quantity(StrEnum):
    """
    What a spectrum's values are.

    A string enumeration: each member equals its value (``Quantity("energy") is
    Quantity.ENERGY``), so the text a scene or CSV header writes selects it.

    Attributes
    ----------
    REFLECTANCE : str
        ``"reflectance"``: unitless reflectance factor in [0, 1].
    RELATIVE : str
        ``"relative"``: relative spectral emission, a shape only, scaled when it is used.
    ENERGY : str
        ``"energy"``: absolute radiometric spectral quantity in W·nm⁻¹ per unit of
        geometry (W/nm for a power, W·sr⁻¹·m⁻²·nm⁻¹ for a radiance).
    PHOTON : str
        ``"photon"``: the same in photon units, photons·s⁻¹·nm⁻¹ per unit of geometry.

    Examples
    --------
    >>> import spectral as sp
    >>> [q.value for q in sp.Quantity]
    ['reflectance', 'relative', 'energy', 'photon']
    >>> sp.Quantity("energy") is sp.Quantity.ENERGY
    True
    >>> sp.Quantity.REFLECTANCE.is_emission, sp.Quantity.PHOTON.is_emission
    (False, True)
    """

    REFLECTANCE = "reflectance"
    """Unitless reflectance factor in [0, 1]."""
    RELATIVE = "relative"
    """Relative spectral emission: a shape only, scaled when it is used."""
    ENERGY = "energy"
    """Absolute radiometric spectral quantity in W·nm⁻¹ per unit of geometry (e.g. W/nm for a
    power, W·sr⁻¹·m⁻²·nm⁻¹ for a radiance)."""
    PHOTON = "photon"
    """The same in photon units: photons·s⁻¹·nm⁻¹ per unit of geometry."""

    @property
    def is_emission(self) -> bool:
        return self is not Quantity.REFLECTANCE


@dataclass(frozen=True, eq=False)
class Spectrum:
    """
    Values on a wavelength grid, with the quantity they hold.

    ``values`` has the grid's Nλ samples on its last axis; the unit follows ``quantity``
    (see :class:`Quantity`). Arithmetic with numbers and with spectra on the same grid gives
    new spectra: a number keeps the quantity; ``+`` and ``-`` need spectra of one quantity;
    ``*`` and ``/`` with a reflectance give the other operand's quantity (reflectance ×
    emission is emission), and of two emissions are an error. ``integrate`` sums over
    wavelength (units × nm).

    The spectrum is frozen and its ``values`` are a read-only float64 copy.
    :meth:`from_samples` resamples (λ, value) samples to a grid (linear interpolation),
    :meth:`constant` makes a flat spectrum; :meth:`resample`, :meth:`scaled`,
    :meth:`to_photons` / :meth:`to_energy` and :meth:`check_reflectance` return spectra.

    Parameters
    ----------
    grid : WavelengthGrid
        The wavelengths of the samples.
    values : array_like
        The samples, shape (..., Nλ) with Nλ = ``grid.count``; finite.
    quantity : Quantity or str, optional
        What the values are; default :attr:`Quantity.RELATIVE`.
    name : str, optional
        A name for messages and file headers; default ``""``.

    Raises
    ------
    SpectralError
        If the last axis of ``values`` does not have ``grid.count`` samples, or a value is
        NaN or infinite. Arithmetic raises it for spectra on different grids, ``+``/``-``
        of different quantities and ``*``/``/`` of two emissions.

    Examples
    --------
    A reflectance ramp from two samples, resampled to the default 400–700 nm, 5 nm grid:

    >>> import spectral as sp
    >>> ramp = sp.Spectrum.from_samples(
    ...     [400.0, 700.0], [0.2, 0.8], quantity="reflectance", name="ramp"
    ... )
    >>> ramp.values.shape, ramp.values[:3].round(3).tolist()
    ((61,), [0.2, 0.21, 0.22])
    >>> round(ramp.integrate(), 3)  # Σ v·Δλ, nm
    152.5

    A reflectance times a light is a light; two lights cannot be multiplied:

    >>> d65 = sp.resolve("cie:D65")
    >>> (ramp * d65).quantity
    <Quantity.RELATIVE: 'relative'>
    >>> d65 * d65  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: ...'*' of two emission spectra has no defined quantity...
    """

    grid: WavelengthGrid
    values: NDArray[np.float64]
    quantity: Quantity = Quantity.RELATIVE
    name: str = ""

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.float64)
        if values.shape[-1:] != (self.grid.count,):
            raise SpectralError(
                f"spectrum {self.name!r}: {values.shape[-1] if values.ndim else 0} values "
                f"for a grid of {self.grid.count} wavelengths ({self.grid})"
            )
        if not np.all(np.isfinite(values)):
            raise SpectralError(f"spectrum {self.name!r}: values must be finite (no NaN or inf)")
        values.flags.writeable = False
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "quantity", Quantity(self.quantity))

    # construction -----------------------------------------------------------------------
    @classmethod
    def from_samples(
        cls,
        wavelengths_nm: ArrayLike,
        values: ArrayLike,
        grid: WavelengthGrid = DEFAULT_GRID,
        quantity: Quantity | str = Quantity.RELATIVE,
        name: str = "",
        extrapolate: Extrapolation = "error",
    ) -> Spectrum:
        """Resample (λ, value) samples to ``grid`` by linear interpolation.

        ``wavelengths_nm`` must increase strictly. Outside their range, ``extrapolate``
        decides: ``"error"`` (default), ``"hold"`` the end values, or ``"zero"``.
        """
        wl = np.asarray(wavelengths_nm, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
        if wl.ndim != 1 or v.shape != wl.shape or wl.size < 2:
            raise SpectralError(
                f"spectrum {name!r}: expected matching 1-D wavelength and value arrays of at "
                "least two samples"
            )
        if not (np.all(np.isfinite(wl)) and np.all(np.isfinite(v))):
            raise SpectralError(f"spectrum {name!r}: samples must be finite (no NaN or inf)")
        not_rising = wl[1:] <= wl[:-1]  # compared, not subtracted (no overflow at 1e308)
        if not_rising.any():
            i = int(np.argmax(not_rising))
            raise SpectralError(
                f"spectrum {name!r}: wavelengths must increase strictly "
                f"({wl[i]:g} nm is followed by {wl[i + 1]:g} nm)"
            )
        target = grid.wavelengths
        tol = 1e-9 * max(1.0, grid.stop)
        outside = (target < wl[0] - tol) | (target > wl[-1] + tol)
        if outside.any() and extrapolate == "error":
            raise SpectralError(
                f"spectrum {name!r}: data covers {wl[0]:g}–{wl[-1]:g} nm but the grid is "
                f"{grid}; choose a grid inside the data's range, or hold the end values "
                f'(extrapolate="hold"; in a scene, [settings] extrapolate = "hold"'
                f"{COMMAND_LINE_HOLD_HINT})"
            )
        resampled = np.interp(target, wl, v)
        if extrapolate == "zero":
            resampled[outside] = 0.0
        return cls(grid, resampled, Quantity(quantity), name)

    @classmethod
    def constant(
        cls, value: float, grid: WavelengthGrid = DEFAULT_GRID, quantity=Quantity.REFLECTANCE
    ) -> Spectrum:
        """A flat spectrum of ``value`` at every wavelength."""
        return cls(grid, np.full(grid.count, float(value)), quantity, f"constant:{value:g}")

    # arithmetic -------------------------------------------------------------------------
    def _operand(self, other: object) -> NDArray[np.float64] | float | None:
        if isinstance(other, Spectrum):
            if other.grid != self.grid:
                raise SpectralError(
                    f"spectra {self.name!r} and {other.name!r} are on different grids "
                    f"({self.grid} vs {other.grid}); resample one first"
                )
            return other.values
        if isinstance(other, int | float | np.floating | np.integer):
            return float(other)
        return None

    def _result(self, values: NDArray[np.float64], other: object, op: str) -> Spectrum:
        name = f"({self.name}{op}{getattr(other, 'name', other)})"
        return Spectrum(self.grid, values, self._quantity_with(other, op), name)

    def _quantity_with(self, other: object, op: str) -> Quantity:
        """The quantity of ``self op other``: a number keeps this spectrum's; a sum or
        difference needs one quantity; in a product or quotient a reflectance (unitless)
        takes the other's quantity, and two emissions are an error (no defined unit)."""
        if not isinstance(other, Spectrum):
            return self.quantity
        a, b = self.quantity, other.quantity
        if op in "+-":
            if a is not b:
                raise SpectralError(
                    f"spectra {self.name!r} ({a.value}) and {other.name!r} ({b.value}): "
                    f"'{op}' needs spectra of one quantity; convert one first "
                    "(e.g. to_energy(), scaled(factor, quantity))"
                )
            return a
        if a is Quantity.REFLECTANCE:
            return b
        if b is Quantity.REFLECTANCE:
            return a
        raise SpectralError(
            f"spectra {self.name!r} ({a.value}) and {other.name!r} ({b.value}): '{op}' of two "
            "emission spectra has no defined quantity; expected one to be a reflectance"
        )

    def __mul__(self, other: object) -> Spectrum:
        v = self._operand(other)
        return NotImplemented if v is None else self._result(self.values * v, other, "*")

    __rmul__ = __mul__

    def __add__(self, other: object) -> Spectrum:
        v = self._operand(other)
        return NotImplemented if v is None else self._result(self.values + v, other, "+")

    __radd__ = __add__

    def __sub__(self, other: object) -> Spectrum:
        v = self._operand(other)
        return NotImplemented if v is None else self._result(self.values - v, other, "-")

    def __truediv__(self, other: object) -> Spectrum:
        v = self._operand(other)
        return NotImplemented if v is None else self._result(self.values / v, other, "/")

    def scaled(self, factor: float, quantity: Quantity | None = None) -> Spectrum:
        """This spectrum times ``factor``, optionally relabelled as another quantity."""
        return Spectrum(self.grid, self.values * factor, quantity or self.quantity, self.name)

    # measures ---------------------------------------------------------------------------
    def integrate(self) -> float:
        """Σ v(λ)·Δλ over the grid (rectangle rule): the values' unit × nm."""
        return float(np.sum(self.values) * self.grid.step)

    def resample(self, grid: WavelengthGrid, extrapolate: Extrapolation = "error") -> Spectrum:
        """The same spectrum on another grid (linear interpolation)."""
        if grid == self.grid:
            return self
        return Spectrum.from_samples(
            self.grid.wavelengths, self.values, grid, self.quantity, self.name, extrapolate
        )

    def to_photons(self) -> Spectrum:
        """Energy units (W·nm⁻¹…) to photon units (photons·s⁻¹·nm⁻¹…)."""
        if self.quantity is not Quantity.ENERGY:
            raise SpectralError(f"spectrum {self.name!r} is {self.quantity.value}, not energy")
        values = energy_to_photons(self.values, self.grid.wavelengths)
        return Spectrum(self.grid, values, Quantity.PHOTON, self.name)

    def to_energy(self) -> Spectrum:
        """Photon units back to energy units; inverse of :meth:`to_photons`."""
        if self.quantity is not Quantity.PHOTON:
            raise SpectralError(f"spectrum {self.name!r} is {self.quantity.value}, not photon")
        values = photons_to_energy(self.values, self.grid.wavelengths)
        return Spectrum(self.grid, values, Quantity.ENERGY, self.name)

    def _repr_png_(self) -> bytes | None:
        """Jupyter's picture of a single spectrum: its plot with its colour's swatch, as
        ``spectral spectra show --plot`` draws it (None for a stack of spectra)."""
        if self.values.ndim != 1:
            return None
        return call_hook("spectrum_png", self)  # spectral.notebook (a higher layer)

    def check_reflectance(self, where: str = "") -> Spectrum:
        """Raise unless every value is within [0, 1]; returns self."""
        where = where or f"spectrum {self.name!r}"
        bad = (self.values < 0) | (self.values > 1)
        if bad.any():
            i = int(np.argmax(bad))
            raise SpectralError(
                f"{where}: a reflectance must lie in [0, 1], found {self.values[i]:g} "
                f"at {self.grid.wavelengths[i]:g} nm"
            )
        return self

"""Radiometric, photon and photometric bookkeeping for a light of given spectrum and power.

Everything is integrated over the spectrum's own grid (rectangle rule); the range is part of
every result, because luminous efficacy in particular depends on it (D65: ~251 lm/W over
400–700 nm, ~191 lm/W over 300–780 nm).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np

from ..colorimetry.observer import photopic_efficiency
from ..errors import SpectralError
from ..spectra.library import SourceData
from ..spectra.spectrum import Quantity, Spectrum, WavelengthGrid
from ..units import ELEMENTARY_CHARGE_C, K_M_LM_PER_W, photon_energy_j


@dataclass(frozen=True)
class Band:
    """One row of the per-band table: samples with ``start_nm`` <= λ < ``stop_nm``."""

    start_nm: float
    stop_nm: float
    radiant_flux_w: float
    photon_flux_per_s: float
    luminous_flux_lm: float


@dataclass(frozen=True)
class LightBudget:
    """
    A light's totals over ``range_nm`` (the grid's first and last sample, nm).

    What :func:`light_budget` returns; ``mean_photon_energy_ev`` gives the mean photon
    energy in eV and ``as_dict`` the fields as JSON-ready data.

    Parameters
    ----------
    name : str
        The light's spectrum name.
    range_nm : tuple of float
        (first, last) wavelength of the grid, nm.
    radiant_flux_w : float
        Radiant flux Φ_e, W.
    photon_flux_per_s : float
        Photon flux Φ_p, photons/s.
    luminous_flux_lm : float
        Luminous flux Φ_v = K_m Σ Φ_e(λ) V(λ) Δλ, lm.
    luminous_efficacy_lm_per_w : float
        Φ_v / Φ_e, lm/W.
    mean_photon_energy_j : float
        Φ_e / Φ_p, J.
    bands : tuple of Band
        The per-band table: each band's ``start_nm``, ``stop_nm``, ``radiant_flux_w``,
        ``photon_flux_per_s`` and ``luminous_flux_lm``.

    Examples
    --------
    >>> import spectral as sp
    >>> budget = sp.light_budget(sp.resolve("cie:D65"), 1.0, band_nm=100.0)
    >>> budget.range_nm, budget.radiant_flux_w
    ((400.0, 700.0), 1.0)
    >>> round(budget.luminous_efficacy_lm_per_w, 1), round(budget.mean_photon_energy_ev, 3)
    (247.9, 2.289)
    >>> [(band.start_nm, round(band.radiant_flux_w, 3)) for band in budget.bands]
    [(400.0, 0.357), (500.0, 0.348), (600.0, 0.294)]
    """

    name: str
    range_nm: tuple[float, float]
    radiant_flux_w: float
    """Radiant flux Φ_e, W."""
    photon_flux_per_s: float
    """Photon flux Φ_p, photons/s."""
    luminous_flux_lm: float
    """Luminous flux Φ_v = K_m Σ Φ_e(λ) V(λ) Δλ, lm."""
    luminous_efficacy_lm_per_w: float
    """Φ_v / Φ_e, lm/W."""
    mean_photon_energy_j: float
    """Φ_e / Φ_p, J."""
    bands: tuple[Band, ...]

    @property
    def mean_photon_energy_ev(self) -> float:
        """Mean photon energy, eV."""
        return self.mean_photon_energy_j / ELEMENTARY_CHARGE_C

    def as_dict(self) -> dict[str, object]:
        data = asdict(self)
        data["range_nm"] = list(self.range_nm)
        data["mean_photon_energy_ev"] = self.mean_photon_energy_ev
        data["bands"] = [asdict(b) for b in self.bands]
        return data


def spectral_power(spectrum: Spectrum, power_w: float) -> Spectrum:
    """
    The spectrum's shape scaled so that Σ Φ(λ) Δλ = ``power_w``: spectral power, W/nm.

    A photon spectrum is converted to energy first; only the shape matters.

    Parameters
    ----------
    spectrum : Spectrum
        A light: relative, energy or photon spectrum.
    power_w : float
        The total power over the grid, W; finite and >= 0.

    Returns
    -------
    Spectrum
        An energy spectrum in W/nm on the same grid, shape (Nλ,).

    Raises
    ------
    SpectralError
        If ``spectrum`` is a reflectance or has no power on its grid, or ``power_w`` is
        negative, not finite, or overflows.

    Examples
    --------
    >>> import spectral as sp
    >>> phi = sp.spectral_power(sp.resolve("cie:D65"), 2.0)
    >>> phi.quantity, round(phi.integrate(), 6)  # W/nm, summing to 2 W
    (<Quantity.ENERGY: 'energy'>, 2.0)
    >>> sp.spectral_power(sp.resolve("colorchecker:1"), 1.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spectral.errors.SpectralError: spectrum ... is a reflectance, not a light
    """
    if not (math.isfinite(power_w) and power_w >= 0):
        raise SpectralError(f"power {power_w!r}: expected a finite number of watts >= 0")
    if spectrum.quantity is Quantity.REFLECTANCE:
        raise SpectralError(f"spectrum {spectrum.name!r} is a reflectance, not a light")
    if spectrum.quantity is Quantity.PHOTON:
        spectrum = spectrum.to_energy()
    peak = float(spectrum.values.max())
    if not peak > 0:
        raise SpectralError(
            f"spectrum {spectrum.name!r} has no power in {spectrum.grid}; choose a grid that "
            "covers its emission"
        )
    # Only the shape matters: scale to a peak of 1 first, so that huge values (1e308 in a
    # CSV) do not overflow the sum.
    shape = spectrum.values / peak
    with np.errstate(over="ignore"):
        values = shape * (power_w / (float(shape.sum()) * spectrum.grid.step))
    if not np.all(np.isfinite(values)):
        raise SpectralError(f"power {power_w:g} W: too large (the spectral power overflows)")
    return Spectrum(spectrum.grid, values, Quantity.ENERGY, spectrum.name)


def light_budget(spectrum: Spectrum, power_w: float, band_nm: float = 50.0) -> LightBudget:
    """
    Totals for a light of ``spectrum``'s shape carrying ``power_w`` watts.

    Totals for a light of relative or absolute ``spectrum`` carrying ``power_w`` watts
    within the spectrum's grid, with a per-band table of ``band_nm``-wide bands (the last
    band ends at the grid's last sample and includes it). The luminous efficacy and mean
    photon energy depend on the shape only (they stay defined at 0 W).

    Parameters
    ----------
    spectrum : Spectrum
        A light: relative, energy or photon spectrum (only its shape is used).
    power_w : float
        The radiant flux within the grid, W; finite and >= 0.
    band_nm : float, optional
        Width of the table's bands, nm; default 50.

    Returns
    -------
    LightBudget
        Radiant, photon and luminous flux, efficacy, mean photon energy and the bands.

    Raises
    ------
    SpectralError
        If ``spectrum`` is a reflectance or has no power on its grid, or ``power_w`` is
        negative, not finite, or so large that the photon flux overflows.

    Examples
    --------
    A 1 W monochromatic 555 nm light gives K_m = 683 lm; 1 W of D65 about 248 lm:

    >>> import spectral as sp
    >>> round(sp.light_budget(sp.resolve("mono:555"), 1.0).luminous_flux_lm, 1)
    683.0
    >>> budget = sp.light_budget(sp.resolve("cie:D65"), 1.0)
    >>> round(budget.luminous_flux_lm, 1), f"{budget.photon_flux_per_s:.3e}"
    (247.9, '2.727e+18')
    >>> len(budget.bands)  # 400-450, ..., 650-700 nm
    6
    """
    phi = spectral_power(spectrum, power_w)
    grid = phi.grid
    wl = grid.wavelengths
    with np.errstate(over="ignore"):  # an overflow is reported below, by name
        photons = phi.values / photon_energy_j(wl) * grid.step
        watts = phi.values * grid.step
        lumens = K_M_LM_PER_W * photopic_efficiency(grid) * watts
        finite = math.isfinite(float(photons.sum())) and math.isfinite(float(lumens.sum()))
    if not finite:
        raise SpectralError(
            f"power {power_w:g} W: too large; the photon flux of {spectrum.name!r} overflows "
            "a float64"
        )
    edges = np.arange(grid.start, grid.stop + band_nm, band_nm)
    bands = []
    for lo, hi in itertools.pairwise(edges):
        last = hi >= grid.stop
        sel = (wl >= lo) & ((wl <= hi) if last else (wl < hi))
        bands.append(
            Band(
                float(lo),
                float(min(hi, grid.stop)),
                float(watts[sel].sum()),
                float(photons[sel].sum()),
                float(lumens[sel].sum()),
            )
        )
    n_photons = float(photons.sum())
    # Efficacy and mean photon energy are ratios fixed by the spectrum's shape: take them
    # from the shape at 1 W, so that they stay defined (not NaN, invalid JSON) at 0 W.
    unit = spectral_power(spectrum, 1.0).values * grid.step
    unit_lumens = float(np.sum(K_M_LM_PER_W * photopic_efficiency(grid) * unit))
    unit_photons = float(np.sum(unit / photon_energy_j(wl)))
    return LightBudget(
        name=spectrum.name,
        range_nm=(grid.start, grid.stop),
        radiant_flux_w=float(power_w),
        photon_flux_per_s=n_photons,
        luminous_flux_lm=float(lumens.sum()),
        luminous_efficacy_lm_per_w=unit_lumens,
        mean_photon_energy_j=1.0 / unit_photons,
        bands=tuple(bands),
    )


# --- beyond the grid: full-range power ----------------------------------------------------


@dataclass(frozen=True)
class FullRange:
    """A light's power over its own data's range (or all wavelengths), set against the
    power within the grid."""

    description: str
    """Which data, over which range, e.g. "Planck's law, all wavelengths (...)"."""
    range_nm: tuple[float, float] | None
    """The data's range, nm; None for all wavelengths (an analytic total)."""
    share_in_grid: float
    """Power within the grid / full-range power (unitless, 0–1)."""

    def radiant_flux_w(self, grid_power_w: float) -> float:
        """Full-range radiant flux, W, of a light with ``grid_power_w`` W within the grid."""
        return grid_power_w / self.share_in_grid

    def as_dict(self, grid_power_w: float) -> dict[str, object]:
        return {
            "description": self.description,
            "range_nm": list(self.range_nm) if self.range_nm else None,
            "radiant_flux_w": self.radiant_flux_w(grid_power_w),
            "share_in_grid": self.share_in_grid,
        }


def full_range(spectrum: Spectrum, source: SourceData) -> FullRange:
    """How much of the light's power lies within ``spectrum``'s grid range: Σ v·Δλ over
    the grid's samples (the rule :func:`light_budget` counts the grid's power by), over
    the integral of ``source`` (the same light over its own data: Σ v·Δλ over its
    samples, or its analytic total), at most 1. Grid samples beyond the data (where the
    grid extrapolates) count in both."""
    on_grid = spectrum.to_energy() if spectrum.quantity is Quantity.PHOTON else spectrum
    data = source.spectrum
    data = data.to_energy() if data.quantity is Quantity.PHOTON else data
    # One common scale for every sum, so that huge values (1e308) do not overflow them.
    peak = max(float(on_grid.values.max()), float(data.values.max()))
    if not peak > 0:
        raise SpectralError(f"spectrum {spectrum.name!r} has no power")
    wl, values = data.grid.wavelengths, data.values / peak
    grid = spectrum.grid
    tol = 1e-9 * max(1.0, grid.stop)
    # The rectangle rule over the grid's own samples, as light_budget counts the power
    # within the grid (trapezoids here made --total-power ~2 % off the table); the grid
    # samples beyond the data (where the grid extrapolates) count in the whole too.
    part = float(np.sum(on_grid.values / peak)) * grid.step
    whole = (
        source.total / peak
        if source.total is not None
        else float(np.sum(values)) * (data.grid.step)
    )
    beyond = (grid.wavelengths < wl[0] - tol) | (grid.wavelengths > wl[-1] + tol)
    extrapolated = float(np.sum(on_grid.values[beyond] / peak)) * grid.step
    # At most all of it: on a step coarser than the data's features (a narrow LED on 5 nm,
    # flat data ending at the grid's ends) the samples' cells reach beyond the light.
    share = min(part / (whole + extrapolated), 1.0)
    return FullRange(source.description, source.range_nm, share)


# --- light quality (colour-science) -------------------------------------------------------

DUV_LIMIT = 0.05
"""CIE 15: a correlated colour temperature has no meaning for chromaticities farther than
5·10⁻² (CIE 1960 uv) from the Planckian locus; CRI and TM-30 compare with a reference
illuminant at the CCT, so they are left out there too."""
CCT_RANGE_K = (1000.0, 100000.0)
"""The range of Ohno's (2013) method in colour-science, K."""


@dataclass(frozen=True)
class LightQuality:
    """Light-quality metrics from colour-science; a metric is None where it is undefined,
    with the reason in ``notes``."""

    source: str
    """Which data, over which grid, the metrics were computed from."""
    range_nm: tuple[float, float]
    cct_k: float | None
    """Correlated colour temperature, K (Ohno 2013, CIE 1931 2°)."""
    duv: float | None
    """Distance from the Planckian locus in CIE 1960 uv (positive above it), unitless."""
    cri_ra: float | None
    """CIE 13.3 general colour rendering index Ra (unitless, 100 = the reference)."""
    cri_r9: float | None
    """CIE 13.3 special index R9 (saturated red), unitless."""
    tm30_rf: float | None
    """ANSI/IES TM-30-18 fidelity index Rf, unitless."""
    tm30_rg: float | None
    """ANSI/IES TM-30-18 gamut index Rg, unitless."""
    notes: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        data = asdict(self)
        data["range_nm"] = list(self.range_nm)
        return data


def light_quality(spectrum: Spectrum, origin: str = "") -> LightQuality:
    """CCT and Duv (Ohno 2013), CIE 13.3 Ra and R9, ANSI/IES TM-30-18 Rf and Rg of the
    light ``spectrum`` (best given over its own data's range; ``origin`` says where it
    comes from), all by colour-science, which takes the spectrum to its own ranges: CCT,
    Duv and CRI to 360–830 nm (end values held beyond the data), TM-30 to 380–780 nm
    (zeros beyond the data). Remembered per spectrum shape in the table cache
    (:mod:`spectral.colour_tables`), so the same light described again needs no
    colour-science."""
    from ..colour_tables import remember, remembered, spectrum_key

    data_range = (spectrum.grid.start, spectrum.grid.stop)
    source = f"{origin} over {spectrum.grid}" if origin else f"{spectrum.grid}"
    if spectrum.quantity is Quantity.PHOTON:
        spectrum = spectrum.to_energy()
    peak = float(spectrum.values.max())
    if not peak > 0:
        found = _quality_of(None, "the spectrum has no power")
        return LightQuality(source, data_range, **found["metrics"], notes=found["notes"])
    # Only the shape matters: a relative spectrum of peak 1 (no overflow from 1e308 data).
    spectrum = Spectrum(spectrum.grid, spectrum.values / peak, Quantity.RELATIVE, spectrum.name)
    if spectrum.grid.step not in (1.0, 5.0):  # colour-science's TM-30 takes 1 or 5 nm
        grid = spectrum.grid
        spectrum = spectrum.resample(
            WavelengthGrid(math.ceil(grid.start), math.floor(grid.stop), 1)
        )
    key = spectrum_key(_quality_kind(), spectrum.grid.wavelengths, spectrum.values)
    found = remembered(key)
    if not _is_quality(found):  # none, or not as _quality_of makes them: made again
        found = _quality_of(spectrum)
        remember(key, found)
    return LightQuality(source, data_range, **found["metrics"], notes=found["notes"])


def _quality_kind() -> str:
    """The remembered metrics' kind: every setting of this module's that shapes them
    (a change to one is a new kind, not a stale answer; raise the number when
    :func:`_quality_of` changes otherwise)."""
    return f"light quality 1|Duv {DUV_LIMIT!r}|CCT {CCT_RANGE_K!r}"


_METRICS = ("cct_k", "duv", "cri_ra", "cri_r9", "tm30_rf", "tm30_rg")


def _is_quality(found: object) -> bool:
    """Whether ``found`` is :func:`_quality_of`'s answer (a remembered one read back)."""
    return (
        isinstance(found, dict)
        and isinstance(found.get("notes"), dict)
        and isinstance(found.get("metrics"), dict)
        and set(found["metrics"]) == set(_METRICS)
    )


def _quality_of(spectrum: Spectrum | None, reason: str = "") -> dict[str, dict]:
    """:func:`light_quality`'s metrics and notes of the peak-1 relative ``spectrum`` (None:
    every metric missing, for ``reason``), as ``{"metrics": …, "notes": …}``."""
    notes: dict[str, str] = {}
    metrics: dict[str, float | None] = dict.fromkeys(_METRICS)

    def result(reason: str = "") -> dict[str, dict]:
        """The metrics so far, with ``reason`` for every one still missing."""
        if reason:
            notes.update({k: reason for k, v in metrics.items() if v is None})
        return {"metrics": metrics, "notes": notes}

    if spectrum is None:
        return result(reason)  # no colour-science needed
    from ..colour_science import colour, quiet

    grid = spectrum.grid
    wl = grid.wavelengths
    if np.count_nonzero((wl >= 360.0) & (wl <= 830.0)) < 2:  # the CIE observers' range
        return result(f"the data ({grid.start:g}–{grid.stop:g} nm) lies outside 360–830 nm")
    with quiet():
        # Linear interpolation to colour-science's 1 nm grids, as everywhere in the package
        # (and as its own illuminant tables do; its default, Sprague, overshoots). A new
        # object: its TM-30 trims a spectrum that starts before 380 nm in place.
        sd = colour.SpectralDistribution(
            spectrum.values, wl, name=spectrum.name, interpolator=colour.LinearInterpolator
        )
        xyz = colour.sd_to_XYZ(sd)  # CIE 1931 2°, ASTM E308 weights
        if not xyz[1] > 0:
            return result("the light has no luminance (no colour)")
        uv = colour.xy_to_UCS_uv(colour.XYZ_to_xy(xyz))
        cct, duv = (float(v) for v in colour.temperature.uv_to_CCT(uv, method="Ohno 2013"))
        metrics["duv"] = duv
        if abs(duv) > DUV_LIMIT:
            return result(f"|Duv| = {abs(duv):.3g} > {DUV_LIMIT:g}: not a white light (CIE 15)")
        if not CCT_RANGE_K[0] <= cct <= CCT_RANGE_K[1]:
            return result(f"CCT {cct:.4g} K is outside {CCT_RANGE_K[0]:g}–{CCT_RANGE_K[1]:g} K")
        metrics["cct_k"] = cct
        try:
            cri = colour.colour_rendering_index(sd, additional_data=True)
            metrics["cri_ra"], metrics["cri_r9"] = float(cri.Q_a), float(cri.Q_as[9].Q_a)
        except (ValueError, ArithmeticError) as exc:
            notes["cri_ra"] = notes["cri_r9"] = f"colour-science: {exc}"
        try:
            tm30 = colour.colour_fidelity_index(
                sd, additional_data=True, method="ANSI/IES TM-30-18"
            )
            metrics["tm30_rf"], metrics["tm30_rg"] = float(tm30.R_f), float(tm30.R_g)
        except (ValueError, ArithmeticError) as exc:
            notes["tm30_rf"] = notes["tm30_rg"] = f"colour-science: {exc}"
    return result()

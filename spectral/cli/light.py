"""``spectral light``: radiant, photon and luminous flux of a light, and its quality metrics."""

from __future__ import annotations

import math
import sys

from ..errors import SpectralError
from ..files import json_text
from .options import add_extrapolate_option, parse_grid

DEFAULT_POWER_W = 1.0
"""Radiant power within the grid when neither --power nor --total-power is given, W."""
DEFAULTED_POWER = f"no --power or --total-power given: {DEFAULT_POWER_W:g} W within the grid"


def add_parser(sub) -> None:
    """Add the ``light`` command to the subcommands ``sub``."""
    light = sub.add_parser("light", help="radiant, photon and luminous flux of a light")
    light.add_argument("name", help="the light's spectrum, e.g. cie:A, led:450, mono:555")
    power = light.add_mutually_exclusive_group()
    power.add_argument(
        "--power",
        type=float,
        metavar="W",
        help="radiant power within the grid's range, W (what the table counts; default "
        f"{DEFAULT_POWER_W:g} W when --total-power is not given either)",
    )
    power.add_argument(
        "--total-power",
        type=float,
        metavar="W",
        help="radiant power over the light's whole spectrum (its data's range; all "
        "wavelengths for a blackbody), W; the grid holds its share of it",
    )
    light.add_argument("--grid", type=str, default="400:700:5", help="START:STOP:STEP in nm")
    light.add_argument("--json", action="store_true", help="print one JSON object")
    add_extrapolate_option(light)
    light.set_defaults(func=cmd_light)


def cmd_light(args) -> int:
    from ..analysis.photometry import full_range, light_budget, light_quality
    from ..spectra.library import resolve, source_data

    grid = parse_grid(args.grid, colour=False)  # V(λ) is 0 where the observer has no data
    spectrum = resolve(args.name, grid, role="emission", extrapolate=args.extrapolate)
    source = source_data(args.name)
    beyond = full_range(spectrum, source) if source is not None else None
    if args.total_power is not None:
        if not (math.isfinite(args.total_power) and args.total_power >= 0):
            raise SpectralError(
                f"--total-power {args.total_power!r}: expected a finite number of watts >= 0"
            )
        share = beyond.share_in_grid if beyond is not None else 1.0
        power = args.total_power * share
    elif args.power is not None:
        power = args.power
    else:
        power = DEFAULT_POWER_W
    defaulted = args.power is None and args.total_power is None
    budget = light_budget(spectrum, power)
    if source is not None:
        quality = light_quality(source.spectrum, source.origin)
    else:
        quality = light_quality(spectrum, "the grid (no data beyond it)")
    if args.json:
        data = {
            "name": budget.name,
            "radiant_flux_w": budget.radiant_flux_w,
            "photon_flux_per_s": budget.photon_flux_per_s,
            "luminous_flux_lm": budget.luminous_flux_lm,
            "luminous_efficacy_lm_per_w": budget.luminous_efficacy_lm_per_w,
            "mean_photon_energy_j": budget.mean_photon_energy_j,
            "mean_photon_energy_ev": budget.mean_photon_energy_ev,
            "range_nm": list(budget.range_nm),
            "full_range": beyond.as_dict(power) if beyond is not None else None,
            "light_quality": quality.as_dict(),
            "bands": [b.__dict__ for b in budget.bands],
        }
        print(json_text(data, f"light {args.name}"))
        if defaulted:  # stdout stays one JSON object
            print(f"note: {DEFAULTED_POWER}", file=sys.stderr)
        return 0
    lo, hi = budget.range_nm
    print(
        f"{budget.name}: {power:g} W within {lo:g}–{hi:g} nm (grid {grid}; sums Σ·Δλ "
        "over the grid samples, as CIE 15)"
    )
    if defaulted:
        print(f"  ({DEFAULTED_POWER})")
    print(f"  radiant flux        {budget.radiant_flux_w:.6g} W")
    print(f"  photon flux         {budget.photon_flux_per_s:.6e} photons/s")
    print(f"  luminous flux       {budget.luminous_flux_lm:.6g} lm")
    print(f"  luminous efficacy   {budget.luminous_efficacy_lm_per_w:.6g} lm/W")
    print(
        f"  mean photon energy  {budget.mean_photon_energy_j:.6e} J "
        f"({budget.mean_photon_energy_ev:.4f} eV)"
    )
    if beyond is not None:
        print(
            f"  full range          {beyond.radiant_flux_w(power):.6g} W over "
            f"{beyond.description}; {beyond.share_in_grid:.2%} of it within the grid"
        )
    else:
        print("  full range          the grid holds all of it (no data beyond the grid)")
    _print_light_quality(quality)
    print("  band (nm)      W            photons/s      lm")
    for b in budget.bands:
        print(
            f"  {b.start_nm:4g}–{b.stop_nm:<4g}  {b.radiant_flux_w:11.5g}  "
            f"{b.photon_flux_per_s:13.5e}  {b.luminous_flux_lm:10.5g}"
        )
    return 0


def _print_light_quality(quality) -> None:
    print(
        f"  light quality (colour-science) from {quality.source}; CCT, Duv, Ra, R9 on "
        "360–830 nm (end values held), TM-30 on 380–780 nm (zeros beyond the data)"
    )
    rows = (
        ("CCT (Ohno 2013)", "cct_k", 0, " K"),
        ("Duv", "duv", 4, ""),
        ("CIE 13.3 Ra", "cri_ra", 1, ""),
        ("CIE 13.3 R9", "cri_r9", 1, ""),
        ("TM-30-18 Rf", "tm30_rf", 1, ""),
        ("TM-30-18 Rg", "tm30_rg", 1, ""),
    )
    missing: dict[str, list[str]] = {}
    for label, key, decimals, unit in rows:
        value = getattr(quality, key)
        if value is None:
            missing.setdefault(quality.notes[key], []).append(label)
        else:
            value = round(value, decimals) or 0.0  # no "-0.0000"
            print(f"    {label:<17} {value:.{decimals}f}{unit}")
    for reason, labels in missing.items():
        print(f"    {', '.join(labels)}: undefined ({reason})")

"""``spectral spectra list`` and ``spectral spectra show``: the spectrum names, and one spectrum's
samples, colour and plot."""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import SpectralError
from ..files import OutputSet
from .options import add_extrapolate_option, parse_grid


def add_parser(sub) -> None:
    """Add the ``spectra`` command to the subcommands ``sub``."""
    spectra = sub.add_parser("spectra", help="list, show and plot spectra")
    spectra_sub = spectra.add_subparsers(
        dest="spectra_command", required=True, metavar="SUBCOMMAND"
    )
    lst = spectra_sub.add_parser("list", help="list the available spectrum names")
    lst.set_defaults(func=cmd_spectra_list)
    show = spectra_sub.add_parser(
        "show",
        help="print a spectrum's samples and colour, or a fluorescent material's yields and "
        "colour under D65",
    )
    show.add_argument(
        "name",
        help="a spectrum name, e.g. cie:D65, colorchecker:5, gold; or a fluorescence matrix "
        "(postit_pink, postit_yellow or an excitation_nm,emission_nm,value CSV)",
    )
    show.add_argument(
        "--grid",
        type=str,
        help="START:STOP:STEP in nm (default 400:700:5; a matrix: 300:780:10, its own)",
    )
    show.add_argument(
        "--observer",
        default="cie1931",
        choices=("cie1931", "cie1964"),
        help="CIE 1931 2° (default) or CIE 1964 10° standard observer",
    )
    show.add_argument(
        "--plot",
        type=Path,
        help="write a plot of the spectrum (PNG/SVG); of a matrix, its heat map and the light "
        "it returns under D65 with and without fluorescence",
    )
    show.add_argument(
        "--keep-noise",
        action="store_true",
        help="a measured matrix: keep its anti-Stokes and negative entries (as stored)",
    )
    add_extrapolate_option(show)
    # Unset: spectra take "error", a matrix's diagonal "zero" (no reflectance beyond it).
    show.set_defaults(func=cmd_spectra_show, extrapolate=None)


def cmd_spectra_list(args) -> int:
    from ..shipped_data import shipped_label
    from ..spectra.library import available, shipped_dir

    metals = shipped_label(shipped_dir() / "metals")  # no install path: where in the package
    for family, names in available().items():
        notes = {
            "shipped": f"  (metals: normal-incidence reflectance from the n, k tables shipped "
            f"with spectral, {metals})",
            "cie": "  (cie:F2 is colour-science's FL2)",
        }
        where = notes.get(family, "")
        print(f"{family}:{where}")
        for name in names:
            print(f"  {name}")
    print("a path to a CSV file: a header line, then wavelength_nm,value rows")
    from ..spectra.bispectral import read_matrix_csv, shipped_matrices

    print("fluorescence:  (reradiation matrices: [[materials]] fluorescence = NAME; "
          "spectra show NAME prints their yields and colour)")  # fmt: skip
    for name, path in shipped_matrices().items():
        source = read_matrix_csv(path).comment.removeprefix("Source:").strip()
        what = re.search(r'entry header: "([^"]+)"', source)  # the measurement's own label
        label = f"{what[1]}; " if what else ""
        print(f"  {name}  ({label}{source.split(' at commit')[0]})")
    print("  or a CSV file: excitation_nm,emission_nm,value")
    from ..sensor.sensitivities import camera_sources

    print("cameras:  (render --sensor NAME, [sensor] sensitivities; case and spaces for "
          "underscores do not matter)")  # fmt: skip
    for name, source in camera_sources().items():
        # The source's head: where it comes from (the file keeps the whole line).
        short = source.removeprefix("Source:").strip().split(" at commit")[0].split(" (")[0]
        print(f"  {name}  ({short})")
    print("  or a CSV file: wavelength_nm,r,g,b")
    return 0


def cmd_spectra_show(args) -> int:
    import numpy as np

    from ..spectra.bispectral import is_matrix_source

    if is_matrix_source(args.name):
        return show_matrix(args)
    if args.keep_noise:
        raise SpectralError(f"--keep-noise: {args.name} is not a fluorescence matrix")
    args.grid = args.grid or "400:700:5"
    args.extrapolate = args.extrapolate or "error"

    from ..analysis.plots import swatch_of
    from ..colorimetry.projection import spectrum_to_xyz
    from ..colorimetry.spaces import colour_space, xyz_to_space
    from ..io.png import far_outside_gamut
    from ..spectra.library import resolve
    from ..spectra.spectrum import Quantity

    grid = parse_grid(args.grid, colour=False)  # samples print on any grid; colour says why not
    outputs = OutputSet()
    if args.plot:
        outputs.file(args.plot, "--plot")
    with outputs:  # a spectrum file read here is an input: never the --plot it would replace
        spectrum = resolve(args.name, grid, extrapolate=args.extrapolate)
    if args.plot:
        from ..analysis.plots import check_figure_path, check_plottable

        check_figure_path(args.plot)
        check_plottable([spectrum])
    print(f"# {spectrum.name}: {spectrum.quantity.value}, {grid}")
    print("wavelength_nm,value")
    for w, v in zip(grid.wavelengths, spectrum.values, strict=True):
        print(f"{w:g},{v:.6g}")
    try:
        xyz = spectrum_to_xyz(spectrum, observer=args.observer)
    except SpectralError as exc:  # e.g. a relative emission with no luminance: no colour
        print(f"# no colour: {exc}")
        xyz = None
    if xyz is None or not xyz.sum() > 0:
        if xyz is not None:
            print(f"# XYZ ({args.observer}): {xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g} (black)")
        if args.plot:
            from ..analysis.plots import plot_spectra

            plot_spectra([spectrum], args.plot)
            print(f"# plot written to {args.plot}")
        return 0
    swatch = swatch_of(xyz, spectrum.quantity)
    relative, linear, hex_colour = swatch.relative, swatch.linear, swatch.hex
    srgb = xyz_to_space(relative, "srgb")
    xy = xyz[:2] / xyz.sum()
    basis = {
        Quantity.REFLECTANCE: "under CIE D65, perfect white Y = 1",
        Quantity.ENERGY: "absolute, K_m = 683 lm/W",
        Quantity.RELATIVE: "relative, Y = 1",
        Quantity.PHOTON: "absolute, K_m = 683 lm/W",
    }[spectrum.quantity]
    print(f"# XYZ ({args.observer}, {basis}): {xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}")
    print(f"# xy: {xy[0]:.5f} {xy[1]:.5f}")
    # The swatch is the colour as previews show it: hue kept when out of gamut or range.
    linear_srgb = colour_space("srgb-linear")
    print(f"# sRGB (encoded, Y = 1 scale): {srgb[0]:.4f} {srgb[1]:.4f} {srgb[2]:.4f} {hex_colour}")
    if far_outside_gamut(linear, linear_srgb):
        lowest = int(np.argmin(linear))
        share = linear[lowest] / max(float(relative[1]), 1e-300)
        print(
            f"# far outside the sRGB gamut: linear {'RGB'[lowest]} = {linear[lowest]:.4g} "
            f"({share:.0%} of the luminance); the swatch mixes in grey of the same "
            "luminance and scales by its largest channel (hue kept)"
        )
    if args.plot:
        from ..analysis.plots import plot_spectra

        plot_spectra([spectrum], args.plot, colours=[swatch.srgb], swatch_label=hex_colour)
        print(f"# plot written to {args.plot}")
    return 0


def show_matrix(args) -> int:
    """``spectra show`` of a fluorescence matrix: per excitation band its reflectance,
    photon and energy yields and fluorescence share, then its colour under CIE D65 with
    and without the fluorescence; ``--plot`` a heat map and the two returned spectra."""
    from ..analysis.fluorescent_colour import YIELD_COLUMNS, band_yields, colour_under
    from ..spectra.bispectral import matrix_file, measured_reradiation, read_matrix_csv
    from ..spectra.library import resolve
    from ..spectra.spectrum import Quantity, Spectrum

    grid = parse_grid(args.grid or "300:780:10", colour=False)
    extrapolate = args.extrapolate or "zero"
    outputs = OutputSet()
    if args.plot:
        from ..analysis.plots import check_figure_path

        outputs.file(args.plot, "--plot")
        check_figure_path(args.plot)
    with outputs:  # the CSV read here is an input: never the --plot it would replace
        reradiation = measured_reradiation(args.name, grid, args.keep_noise, extrapolate)
        measured = read_matrix_csv(matrix_file(args.name))
        d65 = resolve("cie:D65", grid, extrapolate=extrapolate)
    noise = "as stored (--keep-noise)" if args.keep_noise else "noise dropped"
    print(f"# {reradiation.name}: reradiation matrix, {grid}, {noise}")
    if measured.comment:
        print(f"# {measured.comment}")
    if reradiation.dropped:
        print(f"# {reradiation.dropped}")
    lo, hi = measured.emission_nm[0], measured.emission_nm[-1]
    if grid.wavelengths[0] < lo or grid.wavelengths[-1] > hi:
        print(f"# reflectance outside {lo:g}–{hi:g} nm (the diagonal's data): "
              f"--extrapolate {extrapolate}")  # fmt: skip
    print(",".join(YIELD_COLUMNS))
    for row in band_yields(reradiation):
        print(f"{row[0]:g}," + ",".join(f"{v:.6g}" for v in row[1:]))
    try:
        colour = colour_under(reradiation, d65, args.observer)
    except SpectralError as exc:  # e.g. a grid outside the observer: no colour
        print(f"# no colour: {exc}")
        return 0
    print(f"# under CIE D65 ({args.observer}, the perfect white diffuser Y = 100):")
    for label, xyz in (("with fluorescence", colour.full), ("diagonal alone", colour.diagonal)):
        x, y = colour.xy(xyz)
        print(f"# {label}: XYZ {xyz[0]:.4f} {xyz[1]:.4f} {xyz[2]:.4f}  Y {xyz[1]:.2f}  "
              f"xy {x:.4f} {y:.4f}")  # fmt: skip
    print(f"# fluorescence adds Y {colour.full[1] - colour.diagonal[1]:.2f}")
    if args.plot:
        from ..analysis.plots import plot_reradiation

        returned = [
            Spectrum(grid, reradiation.apply(d65.values), Quantity.RELATIVE,
                     "D65 returned, with fluorescence"),
            Spectrum(grid, reradiation.diagonal * d65.values, Quantity.RELATIVE,
                     "D65 returned, diagonal alone"),
            Spectrum(grid, d65.values, Quantity.RELATIVE, "CIE D65 (a white diffuser)"),
        ]  # fmt: skip
        plot_reradiation(reradiation.matrix, grid.wavelengths, returned, args.plot,
                         f"{reradiation.name} under CIE D65")  # fmt: skip
        print(f"# plot written to {args.plot}")
    return 0

"""Options and argument types the commands share: resolution, grids, object selection,
extrapolation and the display options of previews."""

from __future__ import annotations

import argparse

from ..errors import SpectralError


def parse_resolution(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w < 1 or h < 1:
            raise ValueError
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 640x480") from None
    return w, h


def parse_whole_number(text: str) -> int | str:
    """``text`` as an int when it is one ("16", "1e3" is not), else unchanged, for a check
    that names the option."""
    try:
        return int(text.strip())
    except ValueError:
        return text


def parse_positive_number(text: str, option: str, what: str, most: float | None = None) -> float:
    """``text`` as a finite number > 0 (and ≤ ``most``), else a SpectralError naming
    ``option`` and ``what`` it is (e.g. "a wall time in seconds")."""
    import math

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0 and (most is None or value <= most)):
        bound = f" up to {most:g}" if most is not None else ""
        raise SpectralError(f"{option} {text}: expected {what}, a number above 0{bound}")
    return value


def parse_grid(text: str, colour: bool = True):
    """``--grid START:STOP:STEP``; with ``colour``, checked against the observers' data (both
    observers span the same range) so that the message names the option."""
    from ..colorimetry.observer import check_grid
    from ..spectra.spectrum import WavelengthGrid

    try:
        grid = WavelengthGrid.parse(text)
    except SpectralError as exc:
        raise SpectralError(f"--grid {text}: {exc}") from None
    if colour:
        check_grid(grid, where=f"--grid {text}")
    return grid


def parse_object_names(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",")]
    if not all(names):
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated object names")
    return names


def add_object_options(parser: argparse.ArgumentParser) -> None:
    """--objects and --exclude: which objects' pixels the ΔE statistics cover."""
    parser.add_argument(
        "--objects",
        type=parse_object_names,
        action="extend",
        metavar="NAME,...",
        help="ΔE statistics over these objects only (a label such as 'sphere 2 (dark skin)', "
        "its material 'dark skin', or 'sphere 2'; 'all' for every object); default every "
        "object but infinite planes (kind plane, e.g. a floor: they count as background, "
        "listed as rows marked '(left out)'); never the background",
    )
    parser.add_argument(
        "--exclude",
        type=parse_object_names,
        action="extend",
        metavar="NAME",
        help="leave these objects out of the ΔE statistics (repeatable, or comma-separated)",
    )


def add_extrapolate_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--extrapolate",
        choices=("error", "hold", "zero"),
        default="error",
        help="where the grid leaves the spectrum's data: error (default), hold the end "
        "values, or zero",
    )


def add_display_options(parser: argparse.ArgumentParser) -> None:
    """--exposure, --auto-exposure, --tone, --adapt-to, --cat and --vmax (PNGs only)."""
    group = parser.add_argument_group(
        "display", "how PNG previews and figures show the linear values (EXRs stay exact)"
    )
    exposure = group.add_mutually_exclusive_group()
    exposure.add_argument(
        "--exposure",
        type=float,
        metavar="EV",
        help="scale by 2**EV before display (default: the scene's [display] or [camera] "
        "exposure, or 0)",
    )
    # A flag, not an optional value: `--auto-exposure SCENE` must not read SCENE as P.
    exposure.add_argument(
        "--auto-exposure",
        action="store_true",
        help="choose the exposure so the --percentile P of luminance Y over object pixels "
        "(all pixels without object ids) shows at 1; prints the EV",
    )
    group.add_argument(
        "--percentile",
        type=float,
        metavar="P",
        help="with --auto-exposure: the percentile of Y shown at 1 (default 99)",
    )
    group.add_argument(
        "--tone",
        metavar="CURVE",
        help="clip (default, unless the scene's [display] says otherwise: values in [0, 1] "
        "as they are, a brighter colour divided by its "
        "largest channel) or reinhard (each colour scaled by 1/(1 + Y)); both keep the hue "
        "and show out-of-gamut colours mixed with grey of their luminance",
    )
    group.add_argument(
        "--adapt-to",
        metavar="WHITE",
        help="show what a viewer adapted to WHITE sees: none (default, unless the scene's "
        "[display] says otherwise), scene (the scene's lights, area lights or background; "
        "render and demo) or a light's spectrum name, e.g. cie:A",
    )
    group.add_argument(
        "--cat",
        metavar="TRANSFORM",
        help="chromatic adaptation transform for --adapt-to: von-kries, bradford (default) "
        "or cat16 (colour-science, complete adaptation)",
    )
    group.add_argument(
        "--vmax",
        type=float,
        metavar="DE",
        help="top of the difference map's colour bar (default: 10 for ΔE, the map's "
        "maximum for RMSE)",
    )


def display_options(args):
    """The DisplayOptions of --exposure, --auto-exposure, --tone, --adapt-to, --cat, --vmax:
    None where not given (a scene's [display], then the built-in defaults, fill them)."""
    from ..io.png import DisplayOptions
    from ..scene.camera import check_exposure

    if args.exposure is not None:
        check_exposure(args.exposure, "--exposure")
    if args.percentile is not None and not args.auto_exposure:
        raise SpectralError(f"--percentile {args.percentile:g}: goes with --auto-exposure")
    auto = (99.0 if args.percentile is None else args.percentile) if args.auto_exposure else None
    return DisplayOptions(args.exposure, auto, args.tone, args.adapt_to, args.cat, args.vmax)

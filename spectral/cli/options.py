"""The parser every command uses (:class:`CommandParser`), and the options and argument
types the commands share: resolution, grids, object selection, extrapolation and the
display options of previews."""

from __future__ import annotations

import argparse
import difflib
import sys
from collections.abc import Sequence
from typing import NoReturn

from ..errors import SpectralError


class CommandParser(argparse.ArgumentParser):
    """An argparse parser whose options are spelled out, for the ``spectral`` command and
    each of its commands (argparse makes every subcommand's parser of this class too).

    An abbreviation is refused, never expanded (``--res`` is not ``--resolution``: an
    option added later must not change what an old command line means). An option the
    parser does not know is reported by the command's own parser, with its own usage and
    the close option names (``--resolutoin``: did you mean --resolution?), before any other
    usage error of the same command line; exit status 2, as for every usage error."""

    def __init__(self, *args, allow_abbrev: bool = False, **kwargs) -> None:
        super().__init__(*args, allow_abbrev=allow_abbrev, **kwargs)
        self._given: list[str] = []  # the arguments being parsed, for error()

    def parse_known_args(self, args=None, namespace=None):
        self._given = list(sys.argv[1:] if args is None else args)
        namespace, extras = super().parse_known_args(args, namespace)
        if extras:  # reported here, so a command's own parser names them with its usage
            self.error(self._unrecognized(extras))
        return namespace, extras

    def error(self, message: str) -> NoReturn:
        unknown = self.unknown_options(self._given)
        if unknown and not message.startswith("unrecognized"):
            message = self._unrecognized(unknown)
        super().error(message)

    def option_names(self) -> list[str]:
        """Every option string of this parser (``-h``, ``--help``, ``--out``, ...)."""
        return [name for action in self._actions for name in action.option_strings]

    def unknown_options(self, args: Sequence[str]) -> list[str]:
        """The arguments of ``args`` that look like options this parser does not know (the
        part before ``=``); negative numbers are values. A parser with subcommands looks
        only before its command's name: the command's parser reads the rest."""
        known = set(self.option_names())
        commands = any(isinstance(a, argparse._SubParsersAction) for a in self._actions)
        found = []
        for arg in args:
            if arg == "--":
                break
            if not arg.startswith("-") or arg == "-" or " " in arg or _is_number(arg):
                if commands:
                    break
                continue
            option = arg.split("=", 1)[0]
            if option not in known and option not in found:
                found.append(option)
        return found

    def close_options(self, option: str) -> list[str]:
        """This parser's long options that ``option`` may have meant: those it abbreviates,
        else difflib's close matches (at most 3)."""
        names = [n for n in self.option_names() if n.startswith("--")]
        starting = [n for n in names if n.startswith(option) and len(option) > 2]
        return starting[:3] or difflib.get_close_matches(option.lower(), names, n=3, cutoff=0.6)

    def _unrecognized(self, extras: Sequence[str]) -> str:
        """The message for ``extras``: each unknown option with what it may have meant,
        then the other arguments left over."""
        parts = []
        abbreviated = False
        for option in self.unknown_options(extras):
            meant = self.close_options(option)
            abbreviated = abbreviated or any(m.startswith(option) for m in meant)
            parts.append(option + (f" (did you mean {' or '.join(meant)}?)" if meant else ""))
        if not parts:
            return f"unrecognized arguments: {' '.join(extras)}"
        what = "option" if len(parts) == 1 else "options"
        note = "; options are not abbreviated" if abbreviated else ""
        return f"unrecognized {what}: {', '.join(parts)}{note}"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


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
        help="ΔE statistics over these objects only (a label such as 'patch 1 (dark skin)', "
        "its material 'dark skin', or 'patch 1'; 'all' for every object); default every "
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

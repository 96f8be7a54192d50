"""The ``spectral`` command line: :func:`main` and the parser; one module per command
(``demo``, ``render``, ``compare``, ``spectra``, ``light``, ``shade``, ``compile``), the
options they share in :mod:`.options`."""

from __future__ import annotations

import argparse
import sys

from ..errors import SpectralError
from ..files import Terminated, signals_raise
from ..progress import default as progress_default
from . import compare, compile, demo, light, render, shade, spectra
from .options import CommandParser

EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    """The ``spectral`` parser: a :class:`CommandParser`, as is every command's (argparse
    makes the subcommands' parsers of the parser's own class)."""
    parser = CommandParser(
        prog="spectral",
        description="Spectral-to-RGB light simulator: per-wavelength Phong shading against "
        "the three-primary RGB model.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo.add_parser(sub)
    render.add_parser(sub)
    compare.add_parser(sub)
    spectra.add_parser(sub)
    light.add_parser(sub)
    shade.add_parser(sub)
    compile.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # SIGTERM and SIGHUP raise like SIGINT, so temporary outputs are removed.
        # Progress lines of work deep inside other calls (mesh loading): on a terminal.
        with signals_raise(), progress_default(False if getattr(args, "quiet", False) else None):
            return int(args.func(args) or 0)
    except SpectralError as exc:
        print(f"spectral: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except OSError as exc:  # the file system refused (permissions, disk full, ...)
        print(f"spectral: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated as exc:
        # A signal held back during the final renames arrives after them: the outputs are
        # then all there; before, none is.
        print(f"spectral: stopped by {exc}; no partial output left", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("spectral: interrupted; no partial output left", file=sys.stderr)
        return 130

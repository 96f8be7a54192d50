"""The figures of docs/benchmarks.md's accuracy table that come from a command line: each
command is run here as docs/ gives it (in-process, through ``spectral.cli.main``), and its
lines that hold the figures are printed beside it, with the date, machine and load.

    .venv/bin/python scripts/doc_figures.py [--only NAME,...]

NAME: ``cornell-noise`` (the Cornell box at 64×64, 16 samples: model difference and noise
floor), ``cornell-camera`` (the same box at 48×48, 4 samples, through the Nikon D810: camera
vs eye through the mosaic and the matrix alone).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

FIGURES = {
    "cornell-noise": (
        "render cornell_box --model both --resolution 64x64 --samples 16",
        ("ΔE 2000 spectral vs RGB", "noise floor"),
    ),
    "cornell-camera": (
        "render cornell_box --model both --sensor Nikon_D810 --noise off --resolution 48x48 "
        "--samples 4 --exposure-time 2.7e-05",
        ("ΔE 2000 camera vs eye",),
    ),
}
"""Name: (the command after ``spectral``, the starts of the output lines that hold its
figures)."""


def run(command: str, starts: tuple[str, ...]) -> list[str]:
    """The output lines of ``spectral COMMAND --out TMP/x.exr`` that start with ``starts``."""
    from spectral.cli import main

    with tempfile.TemporaryDirectory() as folder:
        argv = [*command.split(), "--out", str(Path(folder) / "x.exr")]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        if code:
            raise SystemExit(f"spectral {command}: exit {code}\n{err.getvalue()}")
    lines = (out.getvalue() + err.getvalue()).splitlines()
    return [line for line in lines if line.startswith(starts)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", help="comma-separated names: " + ", ".join(FIGURES))
    args = parser.parse_args(argv)
    names = args.only.split(",") if args.only else list(FIGURES)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        parser.error(f"unknown figure {unknown[0]!r}; expected {', '.join(FIGURES)}")
    print(
        f"docs/benchmarks.md figures, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: "
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load {' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    for name in names:
        command, starts = FIGURES[name]
        print(f"\n{name}: spectral {command}")
        for line in run(command, starts):
            print(f"  {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

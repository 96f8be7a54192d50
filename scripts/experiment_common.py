"""Shared helpers for the experiment scripts in scripts/ (issue 4 §2).

Every experiment is one command with the same options, writes its numbers as JSON and CSV
and its figures as PNG into one output folder, atomically (a failed run never leaves a
truncated file). Only the public API of `spectral` is used.

Stable interface (other experiments depend on it):

- ``parse_args(description, default_out, argv, extra=None) -> argparse.Namespace`` with
  ``--out``, ``--small``, ``--workers``, ``--scheduler``, ``--quiet`` (``extra(parser)`` adds
  an experiment's own options);
- ``write_json(path, data)``; ``write_csv(path, header, rows)``;
- ``figure_path(out_dir, name) -> Path``;
- ``save_figure(fig, path, dpi)``; ``pyplot()``; ``print_table(header, rows)``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import numpy as np

from spectral.fileio import atomic_output
from spectral.plots import pyplot

__all__ = [
    "figure_path",
    "parse_args",
    "print_table",
    "pyplot",
    "save_figure",
    "write_csv",
    "write_json",
]


def parse_args(
    description: str,
    default_out: str | Path,
    argv: Sequence[str] | None = None,
    extra: Callable[[argparse.ArgumentParser], None] | None = None,
) -> argparse.Namespace:
    """The common options of every experiment.

    ``--out DIR`` (default ``default_out``), ``--small`` (reduced size for CI),
    ``--workers N`` (local processes; default all cores), ``--scheduler ADDRESS`` (a Dask
    scheduler, e.g. ``tcp://host:8786``), ``--quiet`` (no progress bars or summary).
    ``extra``, when given, is called with the parser to add an experiment's own options.
    """
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument(
        "--out",
        type=Path,
        default=Path(default_out),
        help=f"output folder for figures, CSV and JSON (default: {default_out})",
    )
    parser.add_argument("--small", action="store_true", help="reduced size (fast; used in CI)")
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: all cores; 1 runs in this process)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the sweep on an existing Dask scheduler, e.g. tcp://host:8786",
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress bars and no summary table"
    )
    if extra is not None:
        extra(parser)
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error("--workers must be at least 1")
    return args


def _jsonable(value: Any) -> Any:
    """NumPy scalars/arrays, Paths and non-finite floats made JSON-safe."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON to ``path`` atomically (NumPy values converted)."""
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(_jsonable(data), indent=2) + "\n", encoding="utf-8")
    return path


def write_csv(path: str | Path, header: list[str], rows: list[list]) -> Path:
    """Write a CSV table (one header row, then ``rows``) to ``path`` atomically."""
    path = Path(path)
    with atomic_output(path) as tmp:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for row in rows:
                writer.writerow(_jsonable(list(row)))
    return path


def figure_path(out_dir: str | Path, name: str) -> Path:
    """``out_dir/name.png`` (``name`` may carry its own suffix); creates ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    return path if path.suffix else path.with_suffix(".png")


def save_figure(fig, path: str | Path, dpi: int = 100) -> Path:
    """Save a matplotlib figure atomically and close it."""
    path = Path(path)
    plt = pyplot()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip(".").lower() or "png")
    plt.close(fig)
    return path


def print_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """Print a small aligned text table (floats with 4 significant digits)."""

    def fmt(v: Any) -> str:
        if isinstance(v, (float, np.floating)):
            return f"{v:.4g}"
        return str(v)

    cells = [[fmt(v) for v in row] for row in rows]
    widths = [
        max(len(str(h)), *(len(r[i]) for r in cells)) if cells else len(str(h))
        for i, h in enumerate(header)
    ]
    print("  ".join(str(h).ljust(w) for h, w in zip(header, widths, strict=True)))
    print("  ".join("-" * w for w in widths))
    for r in cells:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))

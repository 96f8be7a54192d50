"""Shared helpers for the experiment scripts in scripts/.

Every experiment is one command with the same options, writes its numbers as JSON and CSV
and its figures as PNG into one output folder, atomically (a failed run never leaves a
truncated file). Only the public API of `spectral` is used.

Stable interface (other experiments depend on it):

- ``parse_args(description, default_out, argv, extra=None) -> argparse.Namespace`` with
  ``--out``, ``--small``, ``--workers``, ``--scheduler``, ``--quiet`` (``extra(parser)`` adds
  an experiment's own options); ``experiment_main(doc, name, run, report, argv)``, an
  experiment's whole ``main()``;
- ``run_sweep(func, items, workers, scheduler, progress, desc)``: ``spectral.run_sweep``
  that also works on a remote Dask cluster;
- ``write_json(path, data)``; ``write_csv(path, header, rows)``;
- ``figure_path(out_dir, name) -> Path``;
- ``save_figure(fig, path, dpi)``; ``pyplot()``; ``print_table(header, rows)``;
  ``headline_text(headline)``; ``image_panel(ax, image, space)``;
- scenes: ``orthographic_camera(width, resolution)``, ``highlight_geometry(...)`` and
  ``sphere_scene(...)`` (one sphere, highlight on a pixel centre), ``render_both_models``
  (a sweep task); ``colorchecker_name(k)``;
- ΔE 2000 over object pixels: ``delta_e_stats(a, b, mask)``, ``delta_e_map(a, b, mask)``.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import numpy as np

import spectral as sp
from spectral.analysis.plots import pyplot
from spectral.files import atomic_output

__all__ = [
    "colorchecker_name",
    "delta_e_map",
    "delta_e_stats",
    "experiment_main",
    "figure_path",
    "format_value",
    "headline_text",
    "highlight_geometry",
    "image_panel",
    "orthographic_camera",
    "parse_args",
    "print_table",
    "pyplot",
    "render_both_models",
    "run_sweep",
    "save_figure",
    "sphere_scene",
    "write_csv",
    "write_json",
]

QUIET_HELP = "no progress bars and no summary table"


def parse_args(
    description: str,
    default_out: str | Path,
    argv: Sequence[str] | None = None,
    extra: Callable[[argparse.ArgumentParser], None] | None = None,
    quiet_help: str = QUIET_HELP,
) -> argparse.Namespace:
    """The common options of every experiment (and of ``run_all.py``).

    ``--out DIR`` (default ``default_out``), ``--small`` (reduced size for CI),
    ``--workers N`` (local processes; default all cores), ``--scheduler ADDRESS`` (a Dask
    scheduler, e.g. ``tcp://host:8786``), ``--quiet`` (``quiet_help`` says what it turns
    off). ``extra``, when given, is called with the parser to add a script's own options.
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
    parser.add_argument("--quiet", action="store_true", help=quiet_help)
    if extra is not None:
        extra(parser)
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error("--workers must be at least 1")
    return args


def experiment_main(
    doc: str,
    name: str,
    run: Callable[..., dict],
    report: Callable[[dict], None],
    argv: Sequence[str] | None = None,
    extra: Callable[[argparse.ArgumentParser], None] | None = None,
    options: Sequence[str] = (),
) -> int:
    """An experiment's ``main()``: its command line, its run and its printed summary.

    Parses the common options (description: the first line of ``doc``; default output
    folder ``out/<name>``) and ``extra``'s, calls ``run(out, small, workers, scheduler,
    progress, **{o: args.o for o in options})`` (progress bars off with ``--quiet``, else
    on a terminal only) and, unless ``--quiet``, ``report(summary)`` followed by where the
    files went. Returns the exit status, 0.
    """
    args = parse_args(doc.splitlines()[0], f"out/{name}", argv, extra=extra)
    summary = run(
        args.out,
        args.small,
        args.workers,
        args.scheduler,
        False if args.quiet else None,
        **{option: getattr(args, option) for option in options},
    )
    if not args.quiet:
        report(summary)
        print(f"results in {args.out}/")
    return 0


def run_sweep(
    func: Callable[[Any], Any],
    items: Sequence[Any],
    workers: int | None,
    scheduler: str | None,
    progress: bool | None,
    desc: str,
) -> list:
    """``spectral.run_sweep(func, items, ...)``: ``[func(item) for item in items]`` on local
    processes, or on the Dask cluster at ``scheduler``.

    On a cluster, ``func`` travels by value (with the module that defines it and this one):
    scripts/ is not a package the scheduler or the workers could import."""
    if scheduler is not None:
        import cloudpickle

        for module in {func.__module__, __name__} - {"__main__"}:
            cloudpickle.register_pickle_by_value(sys.modules[module])
        func = _ByValue(func)
    return sp.run_sweep(
        func, items, workers=workers, scheduler=scheduler, progress=progress, desc=desc
    )


class _ByValue:
    """A sweep function that pickles by value even under plain ``pickle``.

    Dask pickles its task graph with plain pickle first, which names a function by module
    and qualified name; registering the module with cloudpickle does not change that, so
    a scheduler that cannot import scripts/ failed to read the graph. This wrapper pickles
    as ``cloudpickle.loads(cloudpickle.dumps(func))``, which any process with cloudpickle
    and ``spectral`` can load."""

    def __init__(self, func: Callable[[Any], Any]) -> None:
        self.func = func

    def __reduce__(self):
        import cloudpickle

        return (cloudpickle.loads, (cloudpickle.dumps(self.func),))

    def __call__(self, item: Any) -> Any:
        return self.func(item)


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


def format_value(value: Any) -> str:
    """A number with 4 significant digits, a list or tuple of them in brackets; else str."""
    if isinstance(value, float | np.floating):
        return f"{value:.4g}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return str(value)


def headline_text(headline: dict) -> str:
    """An experiment's ``{"label": ..., "value": ...}`` headline as one line."""
    return f"{headline['label']}: {format_value(headline['value'])}"


def image_panel(ax, image: np.ndarray, space) -> None:
    """Show a linear RGB image (H, W, 3) in ``space`` as display sRGB, pixel for pixel,
    without axis ticks."""
    ax.imshow(sp.to_display_srgb(image, space), interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])


# --- scenes ------------------------------------------------------------------------------


def colorchecker_name(patch: int) -> str:
    """The ColorChecker patch's name (``patch`` 1–24), e.g. ``"dark skin"``."""
    return sp.resolve(f"colorchecker:{patch}").name.split(":", 1)[1]


def orthographic_camera(width: float, resolution: Sequence[int]) -> dict:
    """A TOML-shaped orthographic camera at (0, 0, 5) looking at the origin along −z, up
    +y: ``width`` world units (metres in a physical scene) across, ``resolution`` = (width,
    height) pixels. Pixel centres sit at odd multiples of half a pixel from the axis."""
    return {
        "kind": "orthographic",
        "position": [0.0, 0.0, 5.0],
        "look_at": [0.0, 0.0, 0.0],
        "up": [0.0, 1.0, 0.0],
        "width": width,
        "resolution": list(resolution),
    }


def highlight_geometry(
    resolution: int, view_width: float, radius: float, highlight_offset: float
) -> dict:
    """Where the highlight falls on a sphere of ``radius`` at the origin, seen by
    ``orthographic_camera(view_width, (resolution, resolution))``, and the light direction
    that puts it on a pixel centre.

    Pixel centres sit at multiples of Δ = view_width / resolution (world units) from the
    axis (odd ``resolution``); the highlight's normal h = (−kΔ, kΔ, √(1 − 2k²Δ²)) / R,
    with k = round(highlight_offset · R / Δ), is that of the pixel k columns left of and k
    rows above the centre, and the light l = 2(h·e)h − e reflects the view e = (0, 0, 1)
    about it, so e·r = 1 there exactly. Returns ``pixel_size`` (Δ), ``highlight_pixel``
    (row, column), ``highlight_normal``, ``light_direction`` (unit) and
    ``n_dot_l_at_highlight``."""
    delta = view_width / resolution
    k = round(highlight_offset * radius / delta)
    hx, hy = -k * delta / radius, k * delta / radius
    h = np.array([hx, hy, math.sqrt(1.0 - hx * hx - hy * hy)])
    light = 2.0 * h[2] * h - np.array([0.0, 0.0, 1.0])
    centre = (resolution - 1) // 2
    return {
        "pixel_size": delta,
        "highlight_pixel": [centre - k, centre - k],  # (row, column)
        "highlight_normal": h.tolist(),
        "light_direction": (light / np.linalg.norm(light)).tolist(),
        "n_dot_l_at_highlight": float(h @ light),
    }


def sphere_scene(
    material: dict,
    light: str,
    resolution: int,
    *,
    ambient: float,
    view_width: float,
    radius: float,
    highlight_offset: float,
) -> dict:
    """The TOML-shaped scene of one sphere (``radius`` world units, at the origin) made of
    ``material`` (a ``[[materials]]`` table), classic Phong without shadows, linear sRGB:
    one directional ``light`` of luminance 1 aimed by :func:`highlight_geometry` so that the
    highlight falls on a pixel centre, an ambient light of the same spectrum at ``ambient``
    (relative to 1), and a square ``resolution``-pixel orthographic camera ``view_width``
    across along −z."""
    geometry = highlight_geometry(resolution, view_width, radius, highlight_offset)
    return {
        "settings": {"shading": "classic", "space": "srgb-linear", "shadows": False},
        "camera": orthographic_camera(view_width, (resolution, resolution)),
        "lights": [
            {
                "kind": "directional",
                "spectrum": light,
                "direction": geometry["light_direction"],
                "intensity": 1.0,
            },
            {"kind": "ambient", "spectrum": light, "intensity": ambient},
        ],
        "materials": [material],
        "objects": [
            {
                "kind": "sphere",
                "center": [0.0, 0.0, 0.0],
                "radius": radius,
                "material": material["name"],
            }
        ],
    }


def render_both_models(task: dict) -> dict:
    """One sweep task (module level: picklable): the TOML-shaped ``task["scene"]`` (named
    ``task["source"]`` in errors) rendered with the spectral and the RGB model.

    Returns ``key`` (``task["key"]``, unchanged), ``spectral`` and ``rgb`` (linear RGB,
    (H, W, 3) float64), ``object_id`` ((H, W), −1 where no object) and ``seconds`` (the
    render's wall time, s)."""
    scene = sp.scene_from_dict(task["scene"], task["source"])
    result = sp.render(scene, ("spectral", "rgb"), progress=False)
    return {
        "key": task["key"],
        "spectral": result.images["spectral"].astype(np.float64),
        "rgb": result.images["rgb"].astype(np.float64),
        "object_id": result.object_id,
        "seconds": result.seconds,
    }


# --- ΔE 2000 over object pixels ----------------------------------------------------------


def delta_e_stats(
    a: np.ndarray, b: np.ndarray, mask: np.ndarray, space: Any = "srgb-linear"
) -> dict[str, float]:
    """Statistics of the per-pixel ΔE 2000 (unitless) between linear RGB images ``a`` and
    ``b`` ((H, W, 3) in ``space``, L*a*b* under its white) over the pixels where ``mask``
    ((H, W) bool) is true: ``count``, ``mean``, ``median``, ``p95``, ``max`` and the share
    of pixels above 1, 2 and 5 (``share_above_1`` ...), as in ``spectral.DeltaEStats``."""
    return sp.DeltaEStats.of(sp.delta_e(a[mask], b[mask], space)).as_dict()


def delta_e_map(
    a: np.ndarray, b: np.ndarray, mask: np.ndarray, space: Any = "srgb-linear"
) -> np.ndarray:
    """The per-pixel ΔE 2000 (unitless, (H, W)) between linear RGB images ``a`` and ``b``
    in ``space``, 0 where ``mask`` is false (background pixels)."""
    return np.where(mask, sp.delta_e(a, b, space), 0.0)

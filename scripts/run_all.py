"""Run the experiment suite with a progress bar and an overall summary.

    .venv/bin/python scripts/run_all.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--only NAME[,NAME...]] [--quiet]

Each experiment writes into ``DIR/<name>/`` (default ``out/<name>/``); the summary table
(each experiment's headline number, its time and its folder) is printed at the end and
written as ``DIR/summary.json`` and ``DIR/summary.csv``. A failing experiment is reported
in the table and the others still run; the exit status is 1 if any failed.

Experiments: illuminant_sweep, metamerism, wavelength_sampling, phong_exponent,
metal_plastic, photon_budget, dispersion, interreflection, camera, thin_film, fluorescence.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import experiment_common as common  # noqa: E402

EXPERIMENTS = (
    "illuminant_sweep",
    "metamerism",
    "wavelength_sampling",
    "phong_exponent",
    "metal_plastic",
    "photon_budget",
    "dispersion",
    "interreflection",
    "camera",
    "thin_film",
    "fluorescence",
)


def _illuminant_sweep(s: dict) -> str:
    w = s["worst"]
    where = f"patch {w['patch']} {w['patch_name']} under {w['illuminant']}"
    return f"worst ΔE00 {w['delta_e']:.2f}: {where}"


def _metamerism(s: dict) -> str:
    parts = [f"{light} ΔE00 {v['delta_e2000']:.2f}" for light, v in s["lights"].items()]
    return "pair: " + ", ".join(parts)


def _photon_budget(s: dict) -> str:
    n = s["photons_per_pixel_per_s"]["centre"]
    return f"{n:.3g} photons/s at the centre pixel, SNR {s['snr']['centre']:.3g} (centre)"


HEADLINES: dict[str, Callable[[dict], str]] = {
    "illuminant_sweep": _illuminant_sweep,
    "metamerism": _metamerism,
    "photon_budget": _photon_budget,
}


def headline(name: str, summary: dict) -> str:
    """One line for the summary table: the experiment's ``headline`` entry (label and
    value) when it has one, else a known key of its numbers."""
    try:
        if isinstance(summary.get("headline"), dict):
            return common.headline_text(summary["headline"])
        if name in HEADLINES:
            return HEADLINES[name](summary)
    except (KeyError, TypeError, ValueError):
        pass
    return "(see the JSON)"


def load(name: str):
    """The experiment module ``scripts/exp_<name>.py``."""
    return importlib.import_module(f"exp_{name}")


def parse_only(text: str | None) -> list[str]:
    """The experiments named in ``--only`` (comma-separated; ``exp_`` and ``.py`` optional)
    in suite order, all of them for none; an unknown name is an ``ArgumentTypeError``."""
    if not text:
        return list(EXPERIMENTS)
    names = [n.strip().removeprefix("exp_").removesuffix(".py") for n in text.split(",")]
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"unknown experiment {', '.join(map(repr, unknown))}; "
            f"expected some of {', '.join(EXPERIMENTS)}"
        )
    return [n for n in EXPERIMENTS if n in names]  # suite order, no duplicates


def run(
    out_dir: Path,
    names: Sequence[str] = EXPERIMENTS,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> list[dict]:
    """Run ``names`` in order; one row per experiment (name, ok, headline, seconds, folder)."""
    from tqdm import tqdm

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    disable = None if progress is None else not progress
    bar = tqdm(list(names), desc="experiments", unit="exp", disable=disable)
    for name in bar:
        bar.set_postfix_str(name)
        folder = out_dir / name
        started = time.perf_counter()
        row = {"experiment": name, "folder": str(folder)}
        try:  # on a Dask cluster, experiment_common.run_sweep sends the module by value
            summary = load(name).run(
                folder, small=small, workers=workers, scheduler=scheduler, progress=False
            )
            row.update(ok=True, headline=headline(name, summary))
        except Exception as exc:  # one failure must not stop the suite
            row.update(ok=False, headline=f"FAILED: {type(exc).__name__}: {exc}")
            row["traceback"] = traceback.format_exc()
        row["seconds"] = time.perf_counter() - started
        rows.append(row)
    bar.close()
    common.write_json(out_dir / "summary.json", {"small": small, "experiments": rows})
    common.write_csv(
        out_dir / "summary.csv",
        ["experiment", "ok", "seconds", "headline", "folder"],
        [[r["experiment"], r["ok"], r["seconds"], r["headline"], r["folder"]] for r in rows],
    )
    return rows


def main(argv: list[str] | None = None) -> int:
    def only(parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--only",
            type=parse_only,
            default=list(EXPERIMENTS),
            metavar="NAME[,NAME]",
            help=f"run only these experiments (of {', '.join(EXPERIMENTS)})",
        )

    args = common.parse_args(
        __doc__.splitlines()[0], "out", argv, extra=only, quiet_help="no progress bar"
    )
    rows = run(
        args.out, args.only, args.small, args.workers, args.scheduler, False if args.quiet else None
    )
    print()
    common.print_table(
        ["experiment", "status", "seconds", "headline", "folder"],
        [
            [
                r["experiment"],
                "ok" if r["ok"] else "FAILED",
                r["seconds"],
                r["headline"],
                r["folder"],
            ]
            for r in rows
        ],
    )
    for r in rows:
        if not r["ok"]:
            print(f"\n{r['experiment']} failed:\n{r['traceback']}", file=sys.stderr)
    print(f"\nsummary in {args.out / 'summary.json'} and {args.out / 'summary.csv'}")
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())

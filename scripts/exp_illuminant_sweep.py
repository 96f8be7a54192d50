"""Experiment 1: the 24 ColorChecker patches under seven illuminants.

For each patch and illuminant, a diffuse patch lit head-on (n·l = 1, classic Phong, light
luminance Y = 1, linear sRGB) is shaded with the spectral model (multiply per wavelength,
then project) and with the RGB model (project light and patch to RGB, then multiply); the
table is the ΔE 2000 between the two. The RGB model's patch colour is its colour under
D65, the space's white, so under D65 the models agree and elsewhere they drift apart.

One task per illuminant, run in parallel by ``spectral.run_sweep`` (local processes, or a
Dask cluster with ``--scheduler``).

    .venv/bin/python scripts/exp_illuminant_sweep.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--quiet]

Writes ``delta_e.csv`` (patch × illuminant), ``illuminant_sweep.json``, ``bars.png`` and
``table.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp

NAME = "illuminant_sweep"
ILLUMINANTS = ("cie:D65", "cie:A", "cie:D50", "cie:F2", "cie:F7", "cie:F11", "cie:LED-B3")
SMALL_ILLUMINANTS = ("cie:D65", "cie:A", "cie:F11")
PATCHES = tuple(range(1, 25))


def patch_scene(illuminant: str, patches: tuple[int, ...] = PATCHES) -> sp.Scene:
    """One material per patch (pure diffuse), one directional light along the view axis."""
    return sp.scene_from_dict(
        {
            "settings": {"shading": "classic", "space": "srgb-linear"},
            "view": {"direction": [0.0, 0.0, 1.0]},
            "lights": [
                {
                    "kind": "directional",
                    "spectrum": illuminant,
                    "direction": [0.0, 0.0, 1.0],
                    "intensity": 1.0,
                }
            ],
            "materials": [
                {"name": f"patch {k}", "diffuse": f"colorchecker:{k}", "specular": 0.0}
                for k in patches
            ],
        },
        f"<illuminant sweep {illuminant}>",
    )


def shade_patches(task: tuple[str, tuple[int, ...]]) -> dict:
    """One sweep task: both models' linear sRGB and their ΔE 2000 for every patch."""
    illuminant, patches = task
    scene = patch_scene(illuminant, patches)
    n = len(patches)
    points = sp.SurfacePoints(
        position=np.zeros((n, 3)),
        normal=np.tile([0.0, 0.0, 1.0], (n, 1)),
        material=np.arange(n),
    )
    projection = scene.projection()
    factors = sp.geometric_factors(points, scene)
    spectral = sp.shade(points, scene, "spectral", projection=projection, factors=factors)
    rgb = sp.shade(points, scene, "rgb", projection=projection, factors=factors)
    return {
        "illuminant": illuminant,
        "spectral_rgb": spectral,
        "rgb_rgb": rgb,
        "delta_e": sp.delta_e(spectral, rgb, projection.space),
    }


def bar_figure(path: Path, de: np.ndarray, names: list[str], illuminants: list[str]) -> None:
    plt = common.pyplot()
    n_patch, n_ill = de.shape
    fig, ax = plt.subplots(figsize=(max(8.0, 0.55 * n_patch + 2), 4.2))
    width = 0.8 / n_ill
    x = np.arange(n_patch)
    colours = plt.get_cmap("tab10")
    for j, ill in enumerate(illuminants):
        ax.bar(x + (j - (n_ill - 1) / 2) * width, de[:, j], width, label=ill, color=colours(j))
    ax.set_xticks(x, [f"{i + 1} {n}" for i, n in enumerate(names)], rotation=60, ha="right")
    ax.set_ylabel("ΔE 2000 (spectral vs RGB model)")
    ax.set_title("ColorChecker patches, diffuse, lit head-on: spectral vs RGB model")
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(ncol=min(n_ill, 7), fontsize="small", loc="upper left")
    fig.tight_layout()
    common.save_figure(fig, path, dpi=90)


def table_figure(path: Path, de: np.ndarray, names: list[str], illuminants: list[str]) -> None:
    plt = common.pyplot()
    n_patch, n_ill = de.shape
    fig, ax = plt.subplots(figsize=(1.1 * n_ill + 3.2, 0.28 * n_patch + 1.6))
    im = ax.imshow(de, cmap="magma_r", aspect="auto", vmin=0)
    for i in range(n_patch):
        for j in range(n_ill):
            v = de[i, j]
            dark = v > 0.6 * de.max()
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7,
                    color="white" if dark else "black")  # fmt: skip
    ax.set_xticks(range(n_ill), illuminants, rotation=30, ha="right")
    ax.set_yticks(range(n_patch), [f"{i + 1} {n}" for i, n in enumerate(names)], fontsize=7)
    ax.set_title("ΔE 2000, spectral vs RGB model")
    fig.colorbar(im, ax=ax, label="ΔE 2000")
    fig.tight_layout()
    common.save_figure(fig, path, dpi=90)


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Run the sweep, write the CSV, JSON and figures into ``out_dir``; return the numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    illuminants = list(SMALL_ILLUMINANTS if small else ILLUMINANTS)
    patches = PATCHES
    results = common.run_sweep(
        shade_patches,
        [(ill, patches) for ill in illuminants],
        workers,
        scheduler,
        progress,
        "illuminants",
    )
    de = np.stack([r["delta_e"] for r in results], axis=1)  # (patch, illuminant)
    names = [common.colorchecker_name(k) for k in patches]
    i, j = np.unravel_index(int(np.argmax(de)), de.shape)
    summary = {
        "experiment": NAME,
        "setup": "diffuse ColorChecker patch, n·l = 1, classic Phong, light Y = 1, "
        "linear sRGB, ΔE 2000 in Lab under D65",
        "grid": str(sp.DEFAULT_GRID),
        "illuminants": illuminants,
        "patches": [{"index": k, "name": n} for k, n in zip(patches, names, strict=True)],
        "delta_e": {
            ill: {str(k): float(de[p, c]) for p, k in enumerate(patches)}
            for c, ill in enumerate(illuminants)
        },
        "per_illuminant": {
            ill: {
                "mean": float(de[:, c].mean()),
                "max": float(de[:, c].max()),
                "worst_patch": int(patches[int(de[:, c].argmax())]),
                "worst_patch_name": names[int(de[:, c].argmax())],
            }
            for c, ill in enumerate(illuminants)
        },
        "worst": {
            "patch": int(patches[i]),
            "patch_name": names[i],
            "illuminant": illuminants[j],
            "delta_e": float(de[i, j]),
        },
        "colours": {
            r["illuminant"]: {"spectral": r["spectral_rgb"], "rgb": r["rgb_rgb"]} for r in results
        },
    }
    common.write_csv(
        out_dir / "delta_e.csv",
        ["patch", "name", *illuminants],
        [[k, n, *de[p]] for p, (k, n) in enumerate(zip(patches, names, strict=True))],
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    bar_figure(common.figure_path(out_dir, "bars"), de, names, illuminants)
    table_figure(common.figure_path(out_dir, "table"), de, names, illuminants)
    return summary


def report(summary: dict) -> None:
    """Print the per-illuminant table and the worst patch."""
    rows = [
        [ill, s["mean"], s["max"], f"{s['worst_patch']} {s['worst_patch_name']}"]
        for ill, s in summary["per_illuminant"].items()
    ]
    common.print_table(["illuminant", "mean ΔE00", "max ΔE00", "worst patch"], rows)
    w = summary["worst"]
    print(
        f"worst: patch {w['patch']} ({w['patch_name']}) under {w['illuminant']}, "
        f"ΔE 2000 = {w['delta_e']:.2f}"
    )


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

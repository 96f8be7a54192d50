"""Experiment 4: the Phong exponent sweep p = 0, 1, 2, 10, 25, 100 on a sphere.

One plastic sphere (ColorChecker orange body, neutral specular ks = 0.5), one directional
CIE F11 light of luminance 1 (and a dim F11 ambient light, 0.05, to show the silhouette),
classic Phong, an orthographic camera along
+z (so e = (0, 0, 1) at every pixel). The light is placed so that the highlight, where
e·r = 1 and the lobe max(0, e·r)^p is 1 for every p, falls exactly on a pixel centre. Each
exponent is rendered with the spectral and the RGB model; a variant without specular gives
the diffuse part, so the specular term alone is the difference. The contact sheet has one
column per p and one row per model; the numbers are the ΔE 2000 between the models over
the sphere per p, the specular term at the highlight pixel (ks times the light's colour),
and for p = 0 the spread of the specular term over the lit half (constant: x^0 = 1).

The neutral highlight is the same in both models (ks times the light's colour); only the
diffuse body colour differs, so a broader, brighter lobe (small p) dilutes the ΔE.

Variants are rendered in parallel by ``spectral.run_sweep`` (local processes, or a Dask
cluster with ``--scheduler``).

    .venv/bin/python scripts/exp_phong_exponent.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--quiet]

Writes ``contact_sheet.png``, ``exponents.csv`` and ``phong_exponent.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp

NAME = "phong_exponent"
EXPONENTS = (0, 1, 2, 10, 25, 100)
LIGHT = "cie:F11"
DIFFUSE = "colorchecker:orange"
SPECULAR = 0.5
RADIUS = 1.0
VIEW_WIDTH = 2.4  # orthographic view width, world units
RESOLUTION = 255  # square and odd: the centre pixel is on the axis
SMALL_RESOLUTION = 63
AMBIENT = 0.05
HIGHLIGHT_OFFSET = 0.3  # highlight position, in sphere radii, up and to the left


def highlight_geometry(resolution: int) -> dict:
    """Where the highlight falls and the light direction that puts it on a pixel centre
    (``experiment_common.highlight_geometry`` for this sphere and view)."""
    return common.highlight_geometry(resolution, VIEW_WIDTH, RADIUS, HIGHLIGHT_OFFSET)


def sphere_scene(exponent: float, specular: float, resolution: int, light: str = LIGHT) -> dict:
    """The TOML-shaped scene of one variant: the plastic sphere with Phong ``exponent`` and
    neutral specular ``specular`` (reflectance, 0–1) under ``light``."""
    material = {"name": "plastic", "diffuse": DIFFUSE, "specular": specular, "exponent": exponent}
    return common.sphere_scene(
        material,
        light,
        resolution,
        ambient=AMBIENT,
        view_width=VIEW_WIDTH,
        radius=RADIUS,
        highlight_offset=HIGHLIGHT_OFFSET,
    )


# --- figure --------------------------------------------------------------------------------


def contact_sheet(path: Path, renders: dict, stats: dict, exponents, title: str) -> None:
    plt = common.pyplot()
    space = sp.colour_space("srgb-linear")
    cols = len(exponents)
    fig, axes = plt.subplots(2, cols, figsize=(1.9 * cols + 0.6, 4.6), squeeze=False)
    for j, p in enumerate(exponents):
        r = renders[p]
        for i, model in enumerate(("spectral", "rgb")):
            ax = axes[i][j]
            common.image_panel(ax, r[model], space)
            if i == 0:
                ax.set_title(f"p = {p:g}", fontsize=11)
            if j == 0:
                ax.set_ylabel("spectral" if model == "spectral" else "RGB", fontsize=11)
        s = stats[p]
        axes[1][j].set_xlabel(f"ΔE00 mean {s['mean']:.2f}\nmax {s['max']:.2f}", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    common.save_figure(fig, path, dpi=80)


# --- the experiment ------------------------------------------------------------------------


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Render the sweep, write the contact sheet, CSV and JSON; return the numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    resolution = SMALL_RESOLUTION if small else RESOLUTION
    exponents = EXPONENTS
    variants = {f"p={p:g}": sphere_scene(p, SPECULAR, resolution) for p in exponents}
    variants["diffuse only"] = sphere_scene(1, 0.0, resolution)
    tasks = [
        {"key": key, "source": f"<{NAME} {key}>", "scene": scene} for key, scene in variants.items()
    ]
    results = common.run_sweep(
        common.render_both_models, tasks, workers, scheduler, progress, "exponents"
    )
    base = results[-1]
    renders = dict(zip(exponents, results[:-1], strict=True))
    geometry = highlight_geometry(resolution)
    hr, hc = geometry["highlight_pixel"]
    sphere = base["object_id"] >= 0
    # The diffuse-only render is ka·La (the same on every sphere pixel) plus kd·E·n·l, which
    # is > 0 exactly where n·l > 0: the lit half.
    level = base["spectral"].sum(axis=-1)
    lit = sphere & (level > level[sphere].min() + 1e-6)
    space = sp.colour_space("srgb-linear")

    per_p: dict = {}
    rows = []
    for p in exponents:
        r = renders[p]
        de = common.delta_e_map(r["spectral"], r["rgb"], sphere, space)
        s = sp.DeltaEStats.of(de[sphere]).as_dict()
        entry = {"exponent": p, **s, "delta_e_lit_mean": float(de[lit].mean())}
        entry["delta_e_at_highlight"] = float(de[hr, hc])
        for model in ("spectral", "rgb"):
            specular = r[model] - base[model]
            entry[f"{model}_at_highlight"] = r[model][hr, hc].tolist()
            entry[f"{model}_specular_at_highlight"] = specular[hr, hc].tolist()
            entry[f"{model}_specular_max"] = specular[sphere].max(axis=0).tolist()
            if p == 0:
                values = specular[lit]
                entry[f"{model}_specular_lit_min"] = values.min(axis=0).tolist()
                entry[f"{model}_specular_lit_max"] = values.max(axis=0).tolist()
                unlit = specular[sphere & ~lit]
                entry[f"{model}_specular_unlit_max"] = float(np.abs(unlit).max(initial=0.0))
        entry["seconds"] = r["seconds"]
        per_p[p] = entry
        rows.append(
            [
                p,
                s["mean"],
                s["median"],
                s["p95"],
                s["max"],
                entry["delta_e_lit_mean"],
                entry["delta_e_at_highlight"],
                *entry["spectral_specular_at_highlight"],
                *entry["rgb_specular_at_highlight"],
                r["seconds"],
            ]
        )
    summary = {
        "experiment": NAME,
        "setup": (
            f"one sphere (diffuse {DIFFUSE}, plastic specular ks = {SPECULAR}), one "
            f"directional {LIGHT} light of luminance 1, ambient {AMBIENT}, classic Phong, "
            f"orthographic {resolution}x{resolution}, linear sRGB; ΔE 2000 spectral vs RGB "
            "over the sphere's pixels"
        ),
        "light": LIGHT,
        "diffuse": DIFFUSE,
        "specular": SPECULAR,
        "ambient": AMBIENT,
        "radius": RADIUS,
        "view_width": VIEW_WIDTH,
        "resolution": [resolution, resolution],
        "exponents": list(exponents),
        "geometry": geometry,
        "sphere_pixels": int(sphere.sum()),
        "lit_pixels": int(lit.sum()),
        "per_exponent": per_p,
        "headline": {
            "label": f"sphere mean ΔE00 spectral vs RGB, p = {exponents[0]:g} / {exponents[-1]:g}",
            "value": [per_p[exponents[0]]["mean"], per_p[exponents[-1]]["mean"]],
        },
    }
    common.write_csv(
        out_dir / "exponents.csv",
        [
            "exponent",
            "mean",
            "median",
            "p95",
            "max",
            "lit_mean",
            "at_highlight",
            "spectral_spec_r",
            "spectral_spec_g",
            "spectral_spec_b",
            "rgb_spec_r",
            "rgb_spec_g",
            "rgb_spec_b",
            "seconds",
        ],
        rows,
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    contact_sheet(
        common.figure_path(out_dir, "contact_sheet"),
        renders,
        per_p,
        exponents,
        f"Phong exponent sweep: {DIFFUSE} plastic (ks = {SPECULAR}) under {LIGHT}; "
        "top spectral, bottom RGB model",
    )
    return summary


def report(summary: dict) -> None:
    """Print the per-exponent table."""
    header = ["p", "mean ΔE00", "p95", "max", "ΔE at highlight", "specular at highlight"]
    table = [
        [
            p,
            e["mean"],
            e["p95"],
            e["max"],
            e["delta_e_at_highlight"],
            " ".join(f"{v:.3f}" for v in e["spectral_specular_at_highlight"]),
        ]
        for p, e in summary["per_exponent"].items()
    ]
    common.print_table(header, table)


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

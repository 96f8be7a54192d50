"""Experiment 4 (issue 4): the Phong exponent sweep p = 0, 1, 2, 10, 25, 100 on a sphere.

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

import math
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
    """Where the highlight falls and the light direction that puts it on a pixel centre.

    Pixel centres of the orthographic camera sit at multiples of Δ = width / resolution
    from the axis; the highlight's normal h = (−kΔ, kΔ, √(1 − 2k²Δ²)) / R is that of the
    pixel k columns left of and k rows above the centre, and the light l = 2(h·e)h − e
    reflects the view e = (0, 0, 1) about it, so e·r = 1 there exactly."""
    delta = VIEW_WIDTH / resolution
    k = round(HIGHLIGHT_OFFSET * RADIUS / delta)
    hx, hy = -k * delta / RADIUS, k * delta / RADIUS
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


def sphere_scene(exponent: float, specular: float, resolution: int, light: str = LIGHT) -> dict:
    """The TOML-shaped scene of one variant."""
    geometry = highlight_geometry(resolution)
    return {
        "settings": {"shading": "classic", "space": "srgb-linear", "shadows": False},
        "camera": {
            "kind": "orthographic",
            "position": [0.0, 0.0, 5.0],
            "look_at": [0.0, 0.0, 0.0],
            "up": [0.0, 1.0, 0.0],
            "width": VIEW_WIDTH,
            "resolution": [resolution, resolution],
        },
        "lights": [
            {
                "kind": "directional",
                "spectrum": light,
                "direction": geometry["light_direction"],
                "intensity": 1.0,
            },
            {"kind": "ambient", "spectrum": light, "intensity": AMBIENT},
        ],
        "materials": [
            {"name": "plastic", "diffuse": DIFFUSE, "specular": specular, "exponent": exponent}
        ],
        "objects": [
            {"kind": "sphere", "center": [0.0, 0.0, 0.0], "radius": RADIUS, "material": "plastic"}
        ],
    }


# --- sweep task (module level: picklable) --------------------------------------------------


def render_variant(task: dict) -> dict:
    """One sweep task: render a scene dict with both models."""
    scene = sp.scene_from_dict(task["scene"], f"<{NAME} {task['label']}>")
    result = sp.render(scene, ("spectral", "rgb"), progress=False)
    return {
        "label": task["label"],
        "spectral": result.images["spectral"].astype(np.float64),
        "rgb": result.images["rgb"].astype(np.float64),
        "object_id": result.object_id,
        "seconds": result.seconds,
    }


def sweep(func, items, workers, scheduler, progress, desc):
    """``sp.run_sweep``; on a Dask cluster this module travels by value (scripts/ is not a
    package the workers could import)."""
    if scheduler is not None and __name__ != "__main__":
        import cloudpickle

        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    return sp.run_sweep(
        func, items, workers=workers, scheduler=scheduler, progress=progress, desc=desc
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
            ax.imshow(sp.to_display_srgb(r[model], space), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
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
    tasks = [
        {"label": f"p={p:g}", "scene": sphere_scene(p, SPECULAR, resolution)} for p in exponents
    ]
    tasks.append({"label": "diffuse only", "scene": sphere_scene(1, 0.0, resolution)})
    results = sweep(render_variant, tasks, workers, scheduler, progress, "exponents")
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
        de = sp.delta_e(r["spectral"], r["rgb"], space)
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


def main(argv: list[str] | None = None) -> int:
    args = common.parse_args(__doc__.splitlines()[0], f"out/{NAME}", argv)
    summary = run(args.out, args.small, args.workers, args.scheduler, False if args.quiet else None)
    if not args.quiet:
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
        print(f"results in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())

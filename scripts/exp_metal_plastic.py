"""Experiment 5 (issue 4): metal versus plastic, spectral and RGB, under D65 and A.

The same sphere with a gold and a copper body colour (diffuse 0.35 × the metal's
normal-incidence reflectance), each as a plastic (neutral specular: ks = 0.8 at every
wavelength) and as a metal (coloured specular: ks = the metal's reflectance, the shipped
``gold`` and ``copper`` spectra), exponent 40, one directional light of luminance 1 and a
dim ambient light (0.05) of the same spectrum, classic Phong, orthographic camera along +z.
As in experiment 4 the highlight (e·r = 1) falls exactly on a pixel centre. Each variant is
rendered with both models, and once without specular so that the specular term alone (the
highlight's own colour) is the difference.

What to expect: the RGB model's surface colours are their colours under D65 (the space's
white), so under D65 both models agree everywhere, metal or plastic. Under A a plastic's
highlight is ks times the light's colour in both models (the same), and the models differ
only in the body; a metal's highlight is the product of two spectra, gold × A, which the RGB
model approximates by the product of two RGB triples, so the highlight itself changes
colour between the models.

Variants are rendered in parallel by ``spectral.run_sweep`` (local processes, or a Dask
cluster with ``--scheduler``).

    .venv/bin/python scripts/exp_metal_plastic.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--quiet]

Writes ``contact_sheet.png``, ``metal_plastic.csv`` and ``metal_plastic.json``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp

NAME = "metal_plastic"
ILLUMINANTS = ("cie:D65", "cie:A")
METALS = ("gold", "copper")
BODY = 0.35  # diffuse = BODY × the metal's reflectance
PLASTIC_SPECULAR = 0.8
EXPONENT = 40.0
AMBIENT = 0.05
RADIUS = 1.0
VIEW_WIDTH = 2.4
RESOLUTION = 255  # square and odd: the centre pixel is on the axis
SMALL_RESOLUTION = 63
HIGHLIGHT_OFFSET = 0.3


def materials() -> list[dict]:
    """The four materials: each metal's colour as a plastic and as a metal."""
    out = []
    for metal in METALS:
        body = f"{BODY:g}*{metal}"
        out.append(
            {
                "name": f"{metal} plastic",
                "diffuse": body,
                "specular": PLASTIC_SPECULAR,
                "exponent": EXPONENT,
            }
        )
        out.append(
            {"name": f"{metal} metal", "diffuse": body, "specular": metal, "exponent": EXPONENT}
        )
    return out


def highlight_geometry(resolution: int) -> dict:
    """The light direction that puts the highlight (e·r = 1) on a pixel centre: the normal
    h of the pixel k columns left of and k rows above the centre, and l = 2(h·e)h − e."""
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


def sphere_scene(material: dict, illuminant: str, resolution: int) -> dict:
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
                "spectrum": illuminant,
                "direction": geometry["light_direction"],
                "intensity": 1.0,
            },
            {"kind": "ambient", "spectrum": illuminant, "intensity": AMBIENT},
        ],
        "materials": [material],
        "objects": [
            {
                "kind": "sphere",
                "center": [0.0, 0.0, 0.0],
                "radius": RADIUS,
                "material": material["name"],
            }
        ],
    }


# --- sweep task (module level: picklable) --------------------------------------------------


def render_variant(task: dict) -> dict:
    """One sweep task: render a scene dict with both models."""
    scene = sp.scene_from_dict(task["scene"], f"<{NAME} {task['key']}>")
    result = sp.render(scene, ("spectral", "rgb"), progress=False)
    return {
        "key": task["key"],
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


def contact_sheet(path: Path, renders: dict, stats: dict, names: list[str], de_max: float):
    plt = common.pyplot()
    space = sp.colour_space("srgb-linear")
    rows = [(ill, kind) for ill in ILLUMINANTS for kind in ("spectral", "rgb", "ΔE")]
    fig, axes = plt.subplots(
        len(rows), len(names), figsize=(1.75 * len(names) + 1.4, 1.75 * len(rows) + 0.6),
        squeeze=False,
    )  # fmt: skip
    heat = None
    for i, (ill, kind) in enumerate(rows):
        for j, name in enumerate(names):
            ax = axes[i][j]
            r = renders[(name, ill)]["full"]
            if kind == "ΔE":
                de = np.where(r["object_id"] >= 0, sp.delta_e(r["spectral"], r["rgb"], space), 0)
                heat = ax.imshow(de, cmap="magma", vmin=0, vmax=de_max, interpolation="nearest")
                s = stats[(name, ill)]
                ax.set_xlabel(
                    f"mean {s['mean']:.2f}, highlight {s['delta_e_at_highlight']:.2f}", fontsize=7
                )
            else:
                ax.imshow(sp.to_display_srgb(r[kind], space), interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(name, fontsize=10)
            if j == 0:
                label = {"spectral": "spectral", "rgb": "RGB", "ΔE": "ΔE 2000"}[kind]
                ax.set_ylabel(f"{ill}\n{label}", fontsize=9)
    fig.suptitle("Metal (coloured specular) vs plastic (neutral specular)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.9, 1))
    if heat is not None:
        cax = fig.add_axes((0.91, 0.1, 0.02, 0.8))
        fig.colorbar(heat, cax=cax, label="ΔE 2000 spectral vs RGB")
    common.save_figure(fig, path, dpi=80)


# --- the experiment ------------------------------------------------------------------------


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Render every variant, write the contact sheet, CSV and JSON; return the numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    resolution = SMALL_RESOLUTION if small else RESOLUTION
    mats = materials()
    names = [m["name"] for m in mats]
    tasks = []
    for m in mats:
        for ill in ILLUMINANTS:
            tasks.append(
                {"key": (m["name"], ill, "full"), "scene": sphere_scene(m, ill, resolution)}
            )
            bare = {**m, "specular": 0.0}
            tasks.append(
                {"key": (m["name"], ill, "diffuse"), "scene": sphere_scene(bare, ill, resolution)}
            )
    results = sweep(render_variant, tasks, workers, scheduler, progress, "materials")
    renders: dict = {}
    for r in results:
        name, ill, part = r["key"]
        renders.setdefault((name, ill), {})[part] = r
    geometry = highlight_geometry(resolution)
    hr, hc = geometry["highlight_pixel"]
    space = sp.colour_space("srgb-linear")

    stats: dict = {}
    rows = []
    for name in names:
        for ill in ILLUMINANTS:
            full, bare = renders[(name, ill)]["full"], renders[(name, ill)]["diffuse"]
            sphere = full["object_id"] >= 0
            de = sp.delta_e(full["spectral"], full["rgb"], space)
            entry = {"material": name, "illuminant": ill}
            entry.update(sp.DeltaEStats.of(de[sphere]).as_dict())
            entry["delta_e_at_highlight"] = float(de[hr, hc])
            spec = {m: full[m][hr, hc] - bare[m][hr, hc] for m in ("spectral", "rgb")}
            entry["specular_delta_e"] = float(sp.delta_e(spec["spectral"], spec["rgb"], space))
            for m in ("spectral", "rgb"):
                entry[f"{m}_at_highlight"] = full[m][hr, hc].tolist()
                entry[f"{m}_specular_at_highlight"] = spec[m].tolist()
                xyz = spec[m] @ space.matrix_to_xyz.T
                entry[f"{m}_specular_xy"] = (xyz[:2] / max(xyz.sum(), 1e-30)).tolist()
            entry["highlight_vs_body"] = (
                "highlight differs more than the body"
                if entry["delta_e_at_highlight"] > entry["mean"]
                else "body differs more than the highlight"
            )
            stats[(name, ill)] = entry
            rows.append(
                [
                    name,
                    ill,
                    entry["mean"],
                    entry["p95"],
                    entry["max"],
                    entry["delta_e_at_highlight"],
                    entry["specular_delta_e"],
                    *entry["spectral_specular_at_highlight"],
                    *entry["rgb_specular_at_highlight"],
                ]
            )
    de_max = max(s["max"] for s in stats.values())
    headline_key = (f"{METALS[0]} metal", "cie:A")
    summary = {
        "experiment": NAME,
        "setup": (
            f"one sphere, diffuse {BODY:g} × metal reflectance; plastic ks = "
            f"{PLASTIC_SPECULAR:g}, metal ks = the metal's reflectance; p = {EXPONENT:g}; one "
            f"directional light of luminance 1 + ambient {AMBIENT:g}; classic Phong; "
            f"orthographic {resolution}x{resolution}; linear sRGB; ΔE 2000 spectral vs RGB"
        ),
        "illuminants": list(ILLUMINANTS),
        "materials": mats,
        "body": BODY,
        "plastic_specular": PLASTIC_SPECULAR,
        "exponent": EXPONENT,
        "ambient": AMBIENT,
        "resolution": [resolution, resolution],
        "geometry": geometry,
        "variants": {f"{name} | {ill}": s for (name, ill), s in stats.items()},
        "headline": {
            "label": f"{headline_key[0]} under {headline_key[1]}: highlight ΔE00 spectral vs RGB",
            "value": stats[headline_key]["delta_e_at_highlight"],
        },
    }
    common.write_csv(
        out_dir / f"{NAME}.csv",
        [
            "material",
            "illuminant",
            "mean",
            "p95",
            "max",
            "at_highlight",
            "specular_term_delta_e",
            "spectral_spec_r",
            "spectral_spec_g",
            "spectral_spec_b",
            "rgb_spec_r",
            "rgb_spec_g",
            "rgb_spec_b",
        ],
        rows,
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    contact_sheet(common.figure_path(out_dir, "contact_sheet"), renders, stats, names, de_max)
    return summary


def main(argv: list[str] | None = None) -> int:
    args = common.parse_args(__doc__.splitlines()[0], f"out/{NAME}", argv)
    summary = run(args.out, args.small, args.workers, args.scheduler, False if args.quiet else None)
    if not args.quiet:
        header = ["material", "illuminant", "mean ΔE00", "max", "at highlight", "specular term"]
        table = [
            [
                v["material"],
                v["illuminant"],
                v["mean"],
                v["max"],
                v["delta_e_at_highlight"],
                v["specular_delta_e"],
            ]
            for v in summary["variants"].values()
        ]
        common.print_table(header, table)
        print(f"{summary['headline']['label']}: {summary['headline']['value']:.4g}")
        print(f"results in {args.out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())

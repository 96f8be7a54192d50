"""Experiment 5: metal versus plastic, spectral and RGB, under D65 and A.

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

import sys
from pathlib import Path

import experiment_common as common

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
    """The light direction that puts the highlight (e·r = 1) on a pixel centre
    (``experiment_common.highlight_geometry`` for this sphere and view)."""
    return common.highlight_geometry(resolution, VIEW_WIDTH, RADIUS, HIGHLIGHT_OFFSET)


def sphere_scene(material: dict, illuminant: str, resolution: int) -> dict:
    """The TOML-shaped scene of one variant: the sphere made of ``material`` under
    ``illuminant``."""
    return common.sphere_scene(
        material,
        illuminant,
        resolution,
        ambient=AMBIENT,
        view_width=VIEW_WIDTH,
        radius=RADIUS,
        highlight_offset=HIGHLIGHT_OFFSET,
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
                de = common.delta_e_map(r["spectral"], r["rgb"], r["object_id"] >= 0, space)
                heat = ax.imshow(de, cmap="magma", vmin=0, vmax=de_max, interpolation="nearest")
                ax.set_xticks([])
                ax.set_yticks([])
                s = stats[(name, ill)]
                ax.set_xlabel(
                    f"mean {s['mean']:.2f}, highlight {s['delta_e_at_highlight']:.2f}", fontsize=7
                )
            else:
                common.image_panel(ax, r[kind], space)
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
            for part, material in (("full", m), ("diffuse", {**m, "specular": 0.0})):
                key = (m["name"], ill, part)
                scene = sphere_scene(material, ill, resolution)
                tasks.append({"key": key, "source": f"<{NAME} {key}>", "scene": scene})
    results = common.run_sweep(
        common.render_both_models, tasks, workers, scheduler, progress, "materials"
    )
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
            de = common.delta_e_map(full["spectral"], full["rgb"], sphere, space)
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


def report(summary: dict) -> None:
    """Print the per-variant table and the headline."""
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
    print(common.headline_text(summary["headline"]))


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

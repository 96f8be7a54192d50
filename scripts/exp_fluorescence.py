"""Fluorescence: what the RGB models (and a spectral model without the reradiation) make
of fluorescent surfaces under five lights, against the full bispectral spectral model.

The ``fluorescent`` example scene (two 3M Post-It notes with measured reradiation
matrices, a paper with a synthetic optical brightener, the same paper without it and four
ColorChecker patches on a grey board; grid 300–780 nm in 10 nm, physical flavour, one
directional light of 1000 W/m² over the grid) is rendered under CIE D65, CIE A, CIE F11, a
405 nm LED and a 365 nm UV-A LED. The two LEDs are SYNTHETIC: the project's LED model
(Ohno 2005, ``led:PEAK:FWHM``) at 405 and 365 nm, 20 nm full width at half maximum; the
365 nm one lies on the scene's grid (from 300 nm) with a violet tail to about 400 nm.

Per light, the reference is the spectral model with each fluorescent surface's full matrix
D[out, in] (reflected + reradiated light = D @ E). Against it, per patch (the mean over its
pixels), the ΔE 2000 of:

- ``diagonal``: the spectral model with the fluorescence dropped (the matrix's diagonal as
  a plain reflectance): what a spectral renderer without bispectral support shows;
- ``rgb``: the RGB model of the diagonal;
- ``rgb-d65``: the RGB model of the surface's full appearance under D65;
- ``rgb-reduced``: the RGB model with the reduced 3 × 3 reradiation matrix (Fichet, Belcour
  and Barla 2024).

Both images of a ΔE are multiplied by the factor ``spectral render`` uses (the 99th
percentile of the bispectral image's luminance Y over the patches and the board at 1), so
the numbers are those ``spectral render fluorescent --light L --model
spectral,rgb,rgb-d65,rgb-reduced`` prints. Beside each ΔE, the patch's luminance in the
model over the bispectral one (and the bispectral luminance on the ΔE's scale). And per
fluorescent material and light, its photon budget over its pixels (``sp.photon_budget``:
photons incident, absorbed and reradiated, the energy lost to the Stokes shift).

    .venv/bin/python scripts/exp_fluorescence.py [--out DIR] [--small] [--quiet]

Writes ``fluorescence.csv`` (per light, patch and model: ΔE 2000 mean and max, luminance
ratio), ``fluorescence_budget.csv`` (per light and fluorescent material: the photon
budget), ``fluorescence.json`` (the summary) and ``fluorescence.png`` (the images, every
model under every light, and the ΔE bars). ``--small`` renders 40 × 24 pixels instead of
the scene's 320 × 192 (the patches are flat and evenly lit: the same numbers).
"""

from __future__ import annotations

import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp
from spectral.outputs import headline_scale

NAME = "fluorescence"
SCENE = "fluorescent"
LIGHTS = {
    "D65": "cie:D65",
    "A": "cie:A",
    "F11": "cie:F11",
    "LED 405 nm": "led:405:20",
    "UV-A LED 365 nm": "led:365:20",
}
"""Label: spectrum name. The LEDs are synthetic (Ohno 2005's model, 20 nm FWHM)."""
RENDERED = ("spectral", "rgb", "rgb-d65", "rgb-reduced")
MODELS = ("diagonal", "rgb", "rgb-d65", "rgb-reduced")
"""The models compared with the bispectral spectral model (``diagonal``: the spectral
model with the fluorescence dropped)."""
MODEL_LABELS = {
    "spectral": "spectral (bispectral)",
    "diagonal": "spectral, diagonal only",
    "rgb": "rgb (diagonal)",
    "rgb-d65": "rgb-d65 (D65 appearance)",
    "rgb-reduced": "rgb-reduced (3×3 matrix)",
}
BACKGROUND_OBJECTS = ("board",)
"""Objects that are not patches (the board behind them): rendered, not tabulated."""
SMALL_RESOLUTION = (40, 24)
BUDGET_FIELDS = (
    "incident_photons",
    "absorbed_photons",
    "reradiated_photons",
    "incident_energy",
    "absorbed_energy",
    "reradiated_energy",
    "stokes_loss",
)
SHARES = (
    "absorbed_per_incident_photon",
    "reradiated_per_incident_photon",
    "reradiated_per_absorbed_photon",
    "stokes_loss_per_incident_energy",
)


def scene_under(spectrum: str) -> sp.Scene:
    """The ``fluorescent`` example with its light's spectrum replaced by ``spectrum`` (the
    light keeps its direction and its 1000 W/m²), as ``render --light`` does."""
    path = sp.example_scene_path(SCENE)
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    for light in data["lights"]:
        light["spectrum"] = spectrum
    return sp.scene_from_dict(data, SCENE, path.parent)


def without_fluorescence(scene: sp.Scene) -> sp.Scene:
    """``scene`` with every fluorescent material's matrix dropped: its diffuse reflectance
    is the matrix's diagonal already, so the spectral model then shades the diagonal."""
    materials = tuple(replace(m, fluorescence=None) for m in scene.materials)
    return replace(scene, materials=materials)


def luminance(image: np.ndarray, space) -> np.ndarray:
    """Y (H, W) of a linear RGB image (H, W, 3) of ``space``."""
    return image @ np.asarray(space.matrix_to_xyz)[1]


def render_light(label: str, resolution: tuple[int, int] | None) -> dict:
    """Every model's image of the scene under ``LIGHTS[label]``, the per-patch ΔE 2000 and
    luminance ratios against the bispectral model, and the photon budget."""
    scene = scene_under(LIGHTS[label])
    camera = scene.camera if resolution is None else scene.camera.with_resolution(*resolution)
    result = sp.render(scene, RENDERED, camera=camera, progress=False)
    plain = sp.render(without_fluorescence(scene), ("spectral",), camera=camera, progress=False)
    images = {m: result.images[m].astype(np.float64) for m in RENDERED}
    images["diagonal"] = plain.images["spectral"].astype(np.float64)
    scale = headline_scale(result)  # the factor spectral render's ΔE lines use
    space = result.space
    ids = result.object_id
    reference = images["spectral"] * scale
    y_reference = luminance(images["spectral"], space)
    patches = [(k, o.label) for k, o in enumerate(scene.objects) if o.label not in
               BACKGROUND_OBJECTS]  # fmt: skip
    fluorescent = {o.label for o in scene.objects
                   if scene.materials[o.material].fluorescence is not None}  # fmt: skip
    delta_e, delta_e_max, y_ratio = {}, {}, {}
    for model in MODELS:
        de = sp.delta_e(reference, images[model] * scale, space)
        y = luminance(images[model], space)
        delta_e[model] = {name: float(de[ids == k].mean()) for k, name in patches}
        delta_e_max[model] = {name: float(de[ids == k].max()) for k, name in patches}
        y_ratio[model] = {name: float(y[ids == k].mean() / y_reference[ids == k].mean())
                          for k, name in patches}  # fmt: skip
    seen = {name: float(y_reference[ids == k].mean() * scale) for k, name in patches}
    budget = [b.as_dict() for b in sp.photon_budget(result)]
    return {
        "light": label,
        "spectrum": LIGHTS[label],
        "scale": scale,
        "patches": [name for _, name in patches],
        "fluorescent": sorted(fluorescent, key=[n for _, n in patches].index),
        "delta_e": delta_e,
        "delta_e_max": delta_e_max,
        "luminance_ratio": y_ratio,
        "luminance": seen,
        "budget": budget,
        "images": images,
        "space": space,
        "display": scene.display,
        "resolution": [camera.width_px, camera.height_px],
    }


def figure(path: Path, runs: list[dict]) -> None:
    """Per light one row: the bispectral image, each model's image (the scene's display:
    one exposure for every light, each bringing the same irradiance) and the patches' ΔE
    bars."""
    plt = common.pyplot()
    columns = ("spectral", *MODELS)
    fig = plt.figure(figsize=(17, 1.62 * len(runs) + 1.1))
    grid = fig.add_gridspec(len(runs), len(columns) + 1,
                            width_ratios=[1] * len(columns) + [2.1], wspace=0.06,
                            hspace=0.12, left=0.05, right=0.95, top=0.9,
                            bottom=0.1)  # fmt: skip
    colours = ("tab:grey", "tab:red", "tab:blue", "tab:green")
    top = 0.0
    for r in runs:
        top = max(top, *(v for m in MODELS for v in r["delta_e"][m].values()))
    for row, r in enumerate(runs):
        display = r["display"]
        for col, model in enumerate(columns):
            ax = fig.add_subplot(grid[row, col])
            shown = sp.to_display_srgb(
                r["images"][model],
                r["space"],
                display.exposure_ev or 0.0,
                display.tone or "clip",
            )
            ax.imshow(shown, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            if row == 0:
                ax.set_title(MODEL_LABELS[model], fontsize=8)
            if col == 0:
                ax.set_ylabel(f"{r['light']}\n{r['spectrum']}", fontsize=8)
        ax = fig.add_subplot(grid[row, len(columns)])
        patches = r["patches"]
        x = np.arange(len(patches))
        width = 0.8 / len(MODELS)
        for i, (model, colour) in enumerate(zip(MODELS, colours, strict=True)):
            values = [r["delta_e"][model][p] for p in patches]
            ax.bar(x + (i - 1.5) * width, values, width, color=colour, label=model)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylim(0, top * 1.5)
        ax.yaxis.tick_right()
        ax.yaxis.set_label_position("right")
        ax.set_ylabel("ΔE 2000 vs\nbispectral", fontsize=8)
        ax.set_xticks(x)
        short = [p.replace(" Post-It", "").replace("brightened paper", "brightened")
                 .replace("plain paper", "plain") for p in patches]  # fmt: skip
        ax.set_xticklabels(short if row == len(runs) - 1 else [], fontsize=7, rotation=30)
        ax.tick_params(axis="y", labelsize=7)
        ax.grid(axis="y", alpha=0.3)
        for k, p in enumerate(patches):
            if p in r["fluorescent"]:
                ax.axvspan(k - 0.45, k + 0.45, color="gold", alpha=0.12, lw=0)
        if row == 0:
            ax.legend(fontsize=7, ncol=4, loc="lower right", bbox_to_anchor=(1.0, 1.0),
                      frameon=False)  # fmt: skip
    size = "×".join(map(str, runs[0]["resolution"]))
    fig.suptitle(
        f"Fluorescent scene ({size}, 300–780 nm, 1000 W/m² per light; LEDs synthetic, 20 nm "
        "FWHM): the bispectral spectral model against the models without reradiation\n"
        "(previews at the scene's one exposure for every light; bars: each patch's mean "
        "ΔE 2000, the fluorescent patches shaded)",
        fontsize=9,
    )
    common.save_figure(fig, path, dpi=90)


def run(out: Path, small: bool, workers, scheduler, progress) -> dict:
    resolution = SMALL_RESOLUTION if small else None
    runs = [render_light(label, resolution) for label in LIGHTS]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for r in runs:
        for patch in r["patches"]:
            for model in MODELS:
                rows.append([r["light"], r["spectrum"], patch, patch in r["fluorescent"], model,
                             r["delta_e"][model][patch], r["delta_e_max"][model][patch],
                             r["luminance_ratio"][model][patch]])  # fmt: skip
    header = ["light", "spectrum", "patch", "fluorescent", "model", "delta_e_mean",
              "delta_e_max", "luminance_ratio"]  # fmt: skip
    common.write_csv(out / "fluorescence.csv", header, rows)
    budget_rows = [[r["light"], r["spectrum"], b["material"], b["pixels"],
                    *(b[k] for k in BUDGET_FIELDS), *(b[k] for k in SHARES)]
                   for r in runs for b in r["budget"]]  # fmt: skip
    common.write_csv(out / "fluorescence_budget.csv",
                     ["light", "spectrum", "material", "pixels", *BUDGET_FIELDS, *SHARES],
                     budget_rows)  # fmt: skip
    worst = max(
        ((r["delta_e"][m][p], m, r["light"], p) for r in runs for m in MODELS[1:]
         for p in r["fluorescent"]),
    )  # fmt: skip
    summary = {
        "headline": {
            "label": f"worst RGB-model ΔE 2000 on a fluorescent patch ({worst[1]}, "
            f"{worst[3]}, {worst[2]})",
            "value": worst[0],
        },
        "scene": SCENE,
        "resolution": runs[0]["resolution"],
        "lights": {
            r["light"]: {
                "spectrum": r["spectrum"],
                "delta_e_scale": r["scale"],
                "fluorescent_patches": r["fluorescent"],
                "delta_e": r["delta_e"],
                "delta_e_max": r["delta_e_max"],
                "luminance_ratio": r["luminance_ratio"],
                "luminance_bispectral": r["luminance"],
                "photon_budget": {b["material"]: b for b in r["budget"]},
            }
            for r in runs
        },
        "worst": {"delta_e": worst[0], "model": worst[1], "light": worst[2], "patch": worst[3]},
    }
    common.write_json(out / "fluorescence.json", summary)
    figure(common.figure_path(out, NAME), runs)
    return summary


def cell(light: dict, model: str, patch: str) -> str:
    """A patch's mean ΔE 2000 under one light, with its luminance ratio (model over the
    bispectral model) for a fluorescent patch."""
    text = f"{light['delta_e'][model][patch]:.2f}"
    if patch in light["fluorescent_patches"]:
        text += f" ({light['luminance_ratio'][model][patch]:.2f})"
    return text


def report(summary: dict) -> None:
    w, h = summary["resolution"]
    print(f"{summary['scene']} scene at {w}x{h}: mean ΔE 2000 per patch against the "
          "bispectral spectral model (on a fluorescent patch, in brackets, its luminance Y "
          "in the model over the bispectral model's)")  # fmt: skip
    for light, s in summary["lights"].items():
        patches = list(s["delta_e"]["rgb"])
        print(f"\n{light} ({s['spectrum']}); fluorescent: {', '.join(s['fluorescent_patches'])}")
        rows = [[model, *(cell(s, model, p) for p in patches)] for model in MODELS]
        common.print_table(["model", *patches], rows)
    print("\nphoton budget (first hits, mean over each material's pixels)")
    header = ["light", "material", "incident photons/s/m²", "absorbed", "reradiated",
              "reradiated/absorbed", "Stokes loss W/m²", "Stokes/incident energy"]  # fmt: skip
    rows = [
        [light, m, b["incident_photons"], f"{b['absorbed_per_incident_photon']:.1%}",
         f"{b['reradiated_per_incident_photon']:.1%}",
         f"{b['reradiated_per_absorbed_photon']:.1%}", b["stokes_loss"],
         f"{b['stokes_loss_per_incident_energy']:.2%}"]
        for light, s in summary["lights"].items() for m, b in s["photon_budget"].items()
    ]  # fmt: skip
    common.print_table(header, rows)
    print(f"\n{common.headline_text(summary['headline'])}")


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

"""Thin-film interference: the colour of a soap film against its thickness, in the spectral
model and in the RGB model, and how coarse a wavelength grid the film tolerates.

A free-standing soap film (n = 1.33, in air) of thickness 0 to 1500 nm, seen at normal
incidence under CIE D65, reflects R(λ; d) (spectral.optics.thin_film, Airy's sum). The
spectral model's colour is the projection of R·D65 on a 1 nm grid over 360–830 nm (linear
sRGB, D65's luminance at 1); the RGB model's evaluates the film at the three wavelengths
it uses for every wavelength-dependent optical quantity (where each sRGB channel's
colour-matching function peaks on the grid, about 600, 545 and 445 nm), as an RGB renderer
that samples a film at three wavelengths does (Belcour & Barla 2017 show the artefact).
Per thickness: the ΔE 2000 between the two models, and the spectral model's own error on
coarser grids (5 and 10 nm over 400–700 nm against the 1 nm render), which grows with the
thickness as the spectrum's fringes narrow (their period in wavenumber is 1/(2nd)).

    .venv/bin/python scripts/exp_thin_film.py [--out DIR] [--small] [--quiet]

The example scene ``soap_bubble`` (a draining film, 150 nm at the top to 900 nm at the
bottom, over a checker floor) is rendered with both models on the same rays: the two
images and the per-pixel ΔE 2000 between them, with its statistics over the bubble's
pixels.

Writes ``thin_film.csv`` (per thickness: both models' linear sRGB and their ΔE 2000),
``thin_film_grids.csv`` (per thickness to 20 µm: each coarse grid's ΔE against 1 nm),
``thin_film.json`` (the summary), ``thin_film.png`` (the two colour strips and the ΔE
curves) and ``thin_film_bubble.png`` (the bubble in both models and its ΔE map).
"""

from __future__ import annotations

import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp
from spectral.optics.thin_film import thin_film_reflectance
from spectral.rgbmodel.specular import channel_wavelengths

NAME = "thin_film"
FILM_INDEX = 1.33  # soap (water) film, n at the d line
LIGHT = "cie:D65"
THICKNESS_NM = np.arange(0.0, 1500.0 + 1e-9, 2.0)
SMALL_THICKNESS_NM = np.arange(0.0, 1500.0 + 1e-9, 20.0)
REFERENCE_GRID = sp.WavelengthGrid(360.0, 830.0, 1.0)
SAMPLING_REFERENCE = sp.WavelengthGrid(400.0, 700.0, 1.0)
COARSE_GRIDS = {"5nm": sp.WavelengthGrid(400.0, 700.0, 5.0),
                "10nm": sp.WavelengthGrid(400.0, 700.0, 10.0)}  # fmt: skip
THICK_NM = np.arange(0.0, 20000.0 + 1e-9, 10.0)  # the grids' sweep, to thick films
SMALL_THICK_NM = np.arange(0.0, 20000.0 + 1e-9, 100.0)
VISIBLE = 1.0  # ΔE 2000 below it: no visible difference


def film_colours(grid: sp.WavelengthGrid, thickness_nm: np.ndarray) -> np.ndarray:
    """(T, 3) linear sRGB of the film at each thickness under the light (Y of the light 1),
    the spectral model on ``grid``."""
    projection = sp.Projection.create(grid, "cie1931", "srgb-linear")
    light = sp.resolve(LIGHT, grid, "emission", extrapolate="hold").values
    light = light / projection.xyz(light)[1]
    reflected = thin_film_reflectance(1.0, grid.wavelengths[None, :], thickness_nm[:, None],
                                      FILM_INDEX)  # fmt: skip
    return projection(reflected * light)


def rgb_model_colours(thickness_nm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3) linear sRGB of the RGB model (the film at each channel's wavelength, under
    the space's white (1, 1, 1)), and those three wavelengths (nm)."""
    projection = sp.Projection.create(REFERENCE_GRID, "cie1931", "srgb-linear")
    wavelengths = channel_wavelengths(projection)
    return (
        thin_film_reflectance(1.0, wavelengths[None, :], thickness_nm[:, None], FILM_INDEX),
        wavelengths,
    )


def delta_e(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """ΔE 2000 per thickness between two (T, 3) linear sRGB rows."""
    return sp.delta_e(a[None], b[None], sp.colour_space("srgb-linear"))[0]


def strips_figure(path: Path, thickness, spectral, rgb, gap, thick, coarse) -> None:
    plt = common.pyplot()
    fig = plt.figure(figsize=(11, 7.2))
    grid = fig.add_gridspec(4, 1, height_ratios=[1, 1, 2.2, 2.2], hspace=0.45)
    extent = (thickness[0], thickness[-1], 0, 1)
    shown = sp.colour_space("srgb-linear")
    top = None
    for row, (colours, title) in enumerate(((spectral, "spectral model"),
                                            (rgb, "RGB model"))):  # fmt: skip
        ax = fig.add_subplot(grid[row], sharex=top)
        top = top or ax
        strip = sp.to_display_srgb(colours[None], shown, exposure_ev=1.0)
        ax.imshow(np.repeat(strip, 12, axis=0), aspect="auto", extent=extent)
        ax.set_yticks([])
        ax.set_ylabel(title, rotation=0, ha="right", va="center", fontsize=8)
        ax.tick_params(labelbottom=False)
    ax = fig.add_subplot(grid[2], sharex=top)
    ax.plot(thickness, gap, color="k", lw=1.0)
    ax.axhline(VISIBLE, color="grey", lw=0.6, ls=":")
    ax.set_ylabel("ΔE 2000,\nspectral vs RGB")
    ax.set_xlabel(f"soap film thickness (nm), n = {FILM_INDEX}, normal incidence, {LIGHT}")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(grid[3])
    for (label, values), colour in zip(coarse.items(), ("tab:blue", "tab:orange"), strict=True):
        ax.plot(thick / 1000, values, color=colour, lw=0.8, label=f"{label} grid vs 1 nm")
    ax.axhline(VISIBLE, color="grey", lw=0.6, ls=":")
    ax.set_yscale("symlog", linthresh=0.1)
    ax.set_ylim(0.0, None)
    ax.set_ylabel("ΔE 2000, spectral\nmodel's sampling")
    ax.set_xlabel("film thickness (µm): the fringes narrow until a coarse grid aliases them")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.suptitle("Thin-film interference colours: spectral model against RGB model (+1 EV)")
    common.save_figure(fig, path, dpi=90)


BUBBLE_RESOLUTION = (480, 300)
SMALL_BUBBLE_RESOLUTION = (96, 60)


def render_bubble(small: bool) -> dict:
    """The ``soap_bubble`` scene in both models: the images (H, W, 3 linear sRGB), the
    mask of the bubble's pixels, and the ΔE 2000 statistics over them."""
    scene = sp.load_scene("soap_bubble")
    width, height = SMALL_BUBBLE_RESOLUTION if small else BUBBLE_RESOLUTION
    camera = scene.camera.with_resolution(width, height).with_samples(1 if small else 4)
    result = sp.render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    film = [i for i, obj in enumerate(scene.objects)
            if scene.materials[obj.material].kind == "thin_film"]  # fmt: skip
    mask = np.isin(result.object_id, film)
    spectral, rgb = (result.images[m].astype(np.float64) for m in ("spectral", "rgb"))
    space = result.space
    return {
        "spectral": spectral,
        "rgb": rgb,
        "mask": mask,
        "space": space,
        "delta_e": common.delta_e_map(spectral, rgb, mask, space),
        "stats": common.delta_e_stats(spectral, rgb, mask, space),
        "resolution": [width, height],
    }


def bubble_figure(path: Path, bubble: dict) -> None:
    plt = common.pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6))
    rows, cols = np.nonzero(bubble["mask"])  # the panels show the bubble and a margin
    pad = max(2, (rows.max() - rows.min()) // 8)
    crop = (slice(max(0, rows.min() - pad), rows.max() + pad + 1),
            slice(max(0, cols.min() - pad), cols.max() + pad + 1))  # fmt: skip
    scale = 1.0 / max(float(np.percentile(bubble["spectral"], 99)), 1e-12)
    for ax, key, title in ((axes[0], "spectral", "spectral model"),
                           (axes[1], "rgb", "RGB model (the film at 3 wavelengths)")):  # fmt: skip
        common.image_panel(ax, bubble[key][crop] * scale, bubble["space"])
        ax.set_title(title, fontsize=9)
    shown = axes[2].imshow(bubble["delta_e"][crop], cmap="magma", interpolation="nearest")
    axes[2].set_xticks([])
    axes[2].set_yticks([])
    stats = bubble["stats"]
    axes[2].set_title(
        f"ΔE 2000 on the bubble: mean {stats['mean']:.1f}, p95 {stats['p95']:.1f}", fontsize=9
    )
    fig.colorbar(shown, ax=axes[2], fraction=0.046, pad=0.02)
    fig.suptitle("soap_bubble: a draining film (150 → 900 nm), spectral against RGB model")
    common.save_figure(fig, path, dpi=90)


def first_at_or_above(values: np.ndarray, thickness: np.ndarray, level: float) -> float | None:
    """The smallest thickness (nm) where ``values`` reach ``level``; None if they never do."""
    above = np.nonzero(values >= level)[0]
    return float(thickness[above[0]]) if above.size else None


def run(out: Path, small: bool, workers, scheduler, progress) -> dict:
    thickness = SMALL_THICKNESS_NM if small else THICKNESS_NM
    spectral = film_colours(REFERENCE_GRID, thickness)
    rgb, wavelengths = rgb_model_colours(thickness)
    gap = delta_e(spectral, rgb)
    # The grids' own sampling error, on thicker films too (their fringes narrow as 1/d):
    # each coarse grid against 1 nm over the same 400–700 nm.
    thick = SMALL_THICK_NM if small else THICK_NM
    fine = film_colours(SAMPLING_REFERENCE, thick)
    coarse = {label: delta_e(film_colours(grid, thick), fine)
              for label, grid in COARSE_GRIDS.items()}  # fmt: skip
    Path(out).mkdir(parents=True, exist_ok=True)
    header = ["thickness_nm", "spectral_r", "spectral_g", "spectral_b", "rgb_r", "rgb_g",
              "rgb_b", "delta_e_models"]  # fmt: skip
    rows = [[d, *s, *r, g] for d, s, r, g in zip(thickness, spectral, rgb, gap, strict=True)]
    common.write_csv(Path(out) / "thin_film.csv", header, rows)
    header = ["thickness_nm", *(f"delta_e_{k}_vs_1nm" for k in coarse)]
    rows = [[d, *(coarse[k][i] for k in coarse)] for i, d in enumerate(thick)]
    common.write_csv(Path(out) / "thin_film_grids.csv", header, rows)
    summary = {
        "headline": {"label": "soap film, max ΔE 2000 spectral vs RGB", "value": float(gap.max())},
        "film_index": FILM_INDEX,
        "light": LIGHT,
        "rgb_model_wavelengths_nm": wavelengths.tolist(),
        "thickness_nm": [float(thickness[0]), float(thickness[-1])],
        "models_delta_e": {
            "mean": float(gap.mean()),
            "max": float(gap.max()),
            "first_visible_nm": first_at_or_above(gap, thickness, VISIBLE),
        },
        "grids_thickness_nm": [float(thick[0]), float(thick[-1])],
        "coarse_grids": {
            k: {
                "max_up_to_1500nm": float(v[thick <= 1500].max()),
                "first_visible_nm": first_at_or_above(v, thick, VISIBLE),
            }
            for k, v in coarse.items()
        },
    }
    bubble = render_bubble(small)
    summary["bubble"] = {"resolution": bubble["resolution"], "delta_e": bubble["stats"]}
    bubble_figure(common.figure_path(out, "thin_film_bubble"), bubble)
    common.write_json(Path(out) / "thin_film.json", summary)
    strips_figure(common.figure_path(out, "thin_film"), thickness, spectral, rgb, gap,
                  thick, coarse)  # fmt: skip
    return summary


def report(summary: dict) -> None:
    m = summary["models_delta_e"]
    w = ", ".join(f"{v:g}" for v in summary["rgb_model_wavelengths_nm"])
    print(
        f"soap film n = {summary['film_index']} under {summary['light']}, "
        f"{summary['thickness_nm'][0]:g}–{summary['thickness_nm'][1]:g} nm; the RGB model "
        f"samples it at {w} nm"
    )
    print(
        f"spectral vs RGB model: ΔE 2000 mean {m['mean']:.2f}, max {m['max']:.2f}, first "
        f"visible (≥ {VISIBLE:g}) at {m['first_visible_nm']} nm"
    )
    b = summary["bubble"]
    print(
        f"soap_bubble at {b['resolution'][0]}x{b['resolution'][1]}: ΔE 2000 spectral vs RGB "
        f"on the bubble mean {b['delta_e']['mean']:.2f}, p95 {b['delta_e']['p95']:.2f}, "
        f"max {b['delta_e']['max']:.2f}; {b['delta_e']['share_above_2']:.0%} of its pixels "
        "above 2"
    )
    t0, t1 = summary["grids_thickness_nm"]
    for label, c in summary["coarse_grids"].items():
        print(
            f"spectral model on a {label} grid vs 1 nm (400–700 nm): max ΔE up to 1500 nm "
            f"{c['max_up_to_1500nm']:.3f}; first visible, over {t0:g}–{t1:g} nm, at "
            f"{c['first_visible_nm']} nm"
        )


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

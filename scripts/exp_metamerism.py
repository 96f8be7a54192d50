"""Experiment 2: a metameric pair that matches under D65 and not under A or F11.

Construction: R2 = R1 + s·b, where R1 is a ColorChecker reflectance and b is a metameric
black under D65, a smooth Gaussian bump projected onto the null space of the 3 × Nλ matrix
CMF·diag(D65), so that R1 and R2 have the same XYZ under D65 on the grid. The scale s is
the largest that keeps R2 in [0, 1] (with a 2 % margin); the patch, bump centre, width and
sign are chosen to make the mismatch under illuminant A largest.

Reported per light (D65, A, F11): the colorimetric ΔE 2000 of the pair (CIE 15: XYZ with the
perfect diffuser at Y = 1, L*a*b* relative to that light's white), the ISO 18314-4
metamerism index colour-science computes (reference D65, multiplicative correction), and
the ΔE 2000 between the two rendered spheres (classic Phong, linear sRGB, L*a*b* under D65)
for the spectral and the RGB model. The RGB model gives the pair one RGB colour (their
colour under D65), so it cannot tell them apart under any light.

    .venv/bin/python scripts/exp_metamerism.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--quiet]

``--small`` renders smaller spheres; the search is the same, so it finds the same pair.

Writes ``R1.csv`` and ``R2.csv`` (the pair, ``wavelength_nm,reflectance``),
``metamerism.csv`` (per light), ``metamerism.json`` and ``metamerism.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import colour
import experiment_common as common
import numpy as np

import spectral as sp
from spectral.colorimetry.difference import xyz_to_lab

NAME = "metamerism"
REFERENCE = "cie:D65"
LIGHTS = ("cie:D65", "cie:A", "cie:F11")
TARGET = "cie:A"
MARGIN = 0.98
CENTRES_NM = tuple(range(410, 700, 10))
WIDTHS_NM = (20.0, 35.0)  # Gaussian σ


# --- construction ----------------------------------------------------------------------


def metameric_black_basis(grid: sp.WavelengthGrid = sp.DEFAULT_GRID) -> np.ndarray:
    """Projector (Nλ × Nλ) onto the null space of M = CMFᵀ·diag(D65): P = I − Mᵀ(MMᵀ)⁻¹M."""
    m = sp.cmfs(grid).T * sp.resolve(REFERENCE, grid).values  # (3, Nλ)
    return np.eye(grid.count) - m.T @ np.linalg.solve(m @ m.T, m)


def max_scale(r1: np.ndarray, black: np.ndarray) -> float:
    """The largest s >= 0 with 0 <= r1 + s·black <= 1 everywhere."""
    up = black > 1e-12
    down = black < -1e-12
    limits = [np.inf]
    if up.any():
        limits.append(float(np.min((1.0 - r1[up]) / black[up])))
    if down.any():
        limits.append(float(np.min(r1[down] / -black[down])))
    return max(0.0, min(limits))


def lab_under(reflectance: sp.Spectrum, light: str) -> np.ndarray:
    """CIE L*a*b* of a reflectance under ``light``, relative to that light's white."""
    illuminant = sp.resolve(light, reflectance.grid)
    xyz = sp.spectrum_to_xyz(reflectance, illuminant)
    white = sp.spectrum_to_xyz(sp.Spectrum.constant(1.0, reflectance.grid), illuminant)
    return xyz_to_lab(xyz, tuple(colour.XYZ_to_xy(white)))


def colorimetric_delta_e(r1: sp.Spectrum, r2: sp.Spectrum, light: str):
    """ΔE 2000 of R1 and R2 under ``light`` (a float; an array for a batch of R2 rows)."""
    de = colour.delta_E(lab_under(r1, light), lab_under(r2, light), method="CIE 2000")
    return float(de) if np.ndim(de) == 0 else np.asarray(de)


def metamerism_index(r1: sp.Spectrum, r2: sp.Spectrum, light: str) -> float:
    """ISO 18314-4 M_t of sample R2 against standard R1, reference D65, test ``light``."""
    grid = r1.grid
    test, ref = sp.resolve(light, grid), sp.resolve(REFERENCE, grid)
    white = sp.spectrum_to_xyz(sp.Spectrum.constant(1.0, grid), test)
    return float(
        colour.difference.XYZ_to_metamerism_index(
            sp.spectrum_to_xyz(r2, test),
            sp.spectrum_to_xyz(r1, test),
            sp.spectrum_to_xyz(r2, ref),
            sp.spectrum_to_xyz(r1, ref),
            correction="Multiplicative",
            method="CIE 2000",
            illuminant=colour.XYZ_to_xy(white),
        )
    )


def find_pair() -> dict:
    """Search every patch × bump centre × width × sign for the largest ΔE under
    ``TARGET`` (all candidates of a patch at once: a few hundred milliseconds in all, so
    ``--small`` searches the same space and finds the same pair as the full run)."""
    grid = sp.DEFAULT_GRID
    wl = grid.wavelengths
    projector = metameric_black_basis(grid)
    bumps = [(c, w) for c in CENTRES_NM for w in WIDTHS_NM]
    blacks = np.array([projector @ np.exp(-0.5 * ((wl - c) / w) ** 2) for c, w in bumps])
    best: dict = {"delta_e": -1.0}
    for k in range(1, 25):
        r1 = sp.resolve(f"colorchecker:{k}", grid, "reflectance")
        for sign in (1.0, -1.0):
            scales = np.array([MARGIN * max_scale(r1.values, sign * b) for b in blacks])
            r2 = r1.values + (scales * sign)[:, None] * blacks
            de = colorimetric_delta_e(r1, sp.Spectrum(grid, r2, r1.quantity, "R2"), TARGET)
            i = int(np.argmax(de))
            if de[i] > best["delta_e"]:
                best = {
                    "delta_e": float(de[i]),
                    "patch": k,
                    "patch_name": common.colorchecker_name(k),
                    "centre_nm": bumps[i][0],
                    "sigma_nm": bumps[i][1],
                    "scale": float(scales[i] * sign),
                    "r1": r1.values,
                    "r2": r2[i],
                }
    return best


# --- rendering -------------------------------------------------------------------------


def sphere_scene(light: str, r1_csv: str, r2_csv: str, width_px: int) -> sp.Scene:
    """Two plastic spheres (R1 left, R2 right) under ``light``; an orthographic camera whose
    left and right image halves map onto each other pixel for pixel."""
    return sp.scene_from_dict(
        {
            "settings": {"shading": "classic", "space": "srgb-linear"},
            "camera": common.orthographic_camera(4.8, (width_px, width_px // 2)),
            "lights": [
                {"kind": "directional", "spectrum": light, "direction": [-1.0, 1.0, 1.5]},
                {"kind": "ambient", "spectrum": light, "intensity": 0.1},
            ],
            "materials": [
                {"name": "R1", "diffuse": r1_csv, "specular": 0.1, "exponent": 40},
                {"name": "R2", "diffuse": r2_csv, "specular": 0.1, "exponent": 40},
            ],
            "objects": [
                {"kind": "sphere", "center": [-1.2, 0.0, 0.0], "radius": 1.0, "material": "R1"},
                {"kind": "sphere", "center": [1.2, 0.0, 0.0], "radius": 1.0, "material": "R2"},
            ],
        },
        f"<metameric spheres under {light}>",
    )


def render_pair(task: tuple[str, str, str, int]) -> dict:
    """One sweep task: render both spheres under one light; ΔE between the two halves."""
    light, r1_csv, r2_csv, width_px = task
    result = sp.render(sphere_scene(light, r1_csv, r2_csv, width_px), progress=False)
    half = width_px // 2
    hit = (result.object_id[:, :half] == 0) & (result.object_id[:, half:] == 1)
    out = {"light": light, "space": result.space, "images": result.images}
    for model, image in result.images.items():
        de = common.delta_e_stats(image[:, :half], image[:, half:], hit, result.space)
        out[model] = {"mean": de["mean"], "max": de["max"]}
    return out


def write_spectrum_csv(path: Path, values: np.ndarray) -> None:
    wl = sp.DEFAULT_GRID.wavelengths
    # csv writes floats as their shortest exact repr: the file reads back bit for bit.
    rows = [[float(w), float(v)] for w, v in zip(wl, values, strict=True)]
    common.write_csv(path, ["wavelength_nm", "reflectance"], rows)


WHY_THEY_DIFFER = (
    "Why the rendered ΔE differs from the colorimetric one: the colorimetric ΔE is CIE 15's "
    "for flat samples (the perfect diffuser at Y = 1, L*a*b* relative to each light's own "
    "white, so the eye is adapted to the light); the rendered ΔE is the mean over the "
    "spheres' pixels, with L*a*b* against D65, the output space's white (no adaptation to "
    "A or F11), shading that darkens most pixels (a darker pair differs by less), and a "
    "neutral highlight (constant specular) shared by both spheres. The RGB model gives R1 and "
    "R2 one RGB colour, their colour under D65, so it sees ΔE 0 under every light."
)


def figure(path: Path, pair: dict, rows: list[dict], renders: list[dict]) -> None:
    plt = common.pyplot()
    wl = sp.DEFAULT_GRID.wavelengths
    n = len(renders)
    fig = plt.figure(figsize=(3.2 * n, 8.6))
    grid = fig.add_gridspec(3, n, height_ratios=[1.5, 1, 1])
    ax = fig.add_subplot(grid[0, :])
    ax.plot(
        wl,
        pair["r1"],
        lw=2,
        color="tab:blue",
        label=f"R1: ColorChecker {pair['patch']} {pair['patch_name']}",
    )
    ax.plot(wl, pair["r2"], lw=2, color="tab:orange", label="R2 = R1 + metameric black (D65)")
    ax.set_xlabel("wavelength (nm)")
    ax.set_ylabel("reflectance")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    twin = ax.twinx()
    for light, colour_name in zip(LIGHTS, ("0.45", "tab:red", "tab:green"), strict=False):
        s = sp.resolve(light).values
        twin.plot(wl, s / s.max(), lw=0.8, ls="--", color=colour_name, label=f"{light} (relative)")
    twin.set_ylim(0, 1.05)
    twin.set_yticks([])
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(
        lines[0] + more[0], lines[1] + more[1], fontsize="small", loc="upper left", framealpha=0.9
    )
    ax.set_title("A metameric pair: equal under D65 on 400–700 nm")
    for j, (row, rendered) in enumerate(zip(rows, renders, strict=True)):
        for i, model in enumerate(("spectral", "rgb")):
            a = fig.add_subplot(grid[1 + i, j])
            common.image_panel(a, rendered["images"][model], rendered["space"])
            de = row[f"render_delta_e_{model}"]
            a.set_title(
                f"{row['light']}, {model} model: rendered ΔE00 {de:.2f}\n"
                f"(colorimetric ΔE00 {row['delta_e2000']:.2f})",
                fontsize=8,
            )
    fig.text(0.01, 0.01, WHY_THEY_DIFFER, fontsize=8, wrap=True, va="bottom")
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    common.save_figure(fig, path, dpi=80)


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Construct the pair, render it, write CSV/JSON/figure into ``out_dir``; return numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pair = find_pair()
    grid = sp.DEFAULT_GRID
    r1 = sp.Spectrum(grid, pair["r1"], sp.Quantity.REFLECTANCE, "R1")
    r2 = sp.Spectrum(grid, pair["r2"], sp.Quantity.REFLECTANCE, "R2")
    r1_csv, r2_csv = out_dir / "R1.csv", out_dir / "R2.csv"
    write_spectrum_csv(r1_csv, r1.values)
    write_spectrum_csv(r2_csv, r2.values)
    width_px = 120 if small else 320
    renders = common.run_sweep(
        render_pair,
        [(light, str(r1_csv.resolve()), str(r2_csv.resolve()), width_px) for light in LIGHTS],
        workers,
        scheduler,
        progress,
        "lights",
    )
    rows = [
        {
            "light": light,
            "delta_e2000": colorimetric_delta_e(r1, r2, light),
            "metamerism_index": metamerism_index(r1, r2, light),
            "render_delta_e_spectral": rendered["spectral"]["mean"],
            "render_delta_e_rgb": rendered["rgb"]["mean"],
        }
        for light, rendered in zip(LIGHTS, renders, strict=True)
    ]
    summary = {
        "experiment": NAME,
        "construction": {k: v for k, v in pair.items() if k not in ("r1", "r2", "delta_e")},
        "grid": str(grid),
        "r1": r1.values,
        "r2": r2.values,
        "r2_range": [float(r2.values.min()), float(r2.values.max())],
        "lights": {row["light"]: {k: v for k, v in row.items() if k != "light"} for row in rows},
        "notes": "delta_e2000: CIE 15 colorimetry, L*a*b* relative to each light's white; "
        "metamerism_index: colour.difference.XYZ_to_metamerism_index, reference D65, "
        "multiplicative correction; render_delta_e_*: mean ΔE 2000 between the two rendered "
        "spheres pixel for pixel (classic Phong, linear sRGB, L*a*b* under D65)",
    }
    header = list(rows[0])
    common.write_csv(out_dir / f"{NAME}.csv", header, [[r[h] for h in header] for r in rows])
    common.write_json(out_dir / f"{NAME}.json", summary)
    figure(common.figure_path(out_dir, NAME), pair, rows, renders)
    return summary


def report(summary: dict) -> None:
    """Print the construction and the per-light table."""
    c = summary["construction"]
    print(
        f"R1 = ColorChecker {c['patch']} ({c['patch_name']}); R2 = R1 + {c['scale']:.3g} × "
        f"metameric black (bump at {c['centre_nm']} nm, σ {c['sigma_nm']:g} nm)"
    )
    rows = [
        [light, v["delta_e2000"], v["metamerism_index"], v["render_delta_e_spectral"],
         v["render_delta_e_rgb"]]
        for light, v in summary["lights"].items()
    ]  # fmt: skip
    common.print_table(
        ["light", "ΔE00", "metamerism index", "render ΔE00 spectral", "render ΔE00 RGB"],
        rows,
    )


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

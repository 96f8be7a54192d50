"""Experiment 3: how fine must the wavelength grid be?

The ColorChecker example scene (24 plastic spheres on a grey floor, classic Phong with
shadows, linear sRGB) is rendered under CIE F11 (spiky: three narrow emission lines, so
sampling matters) and CIE D65 (smooth) on 400–700 nm grids of 1, 2, 5, 10 and 20 nm, and on
the CIE's full 360–830 nm range at 1 nm as the reference. Per pixel (object pixels only),
the ΔE 2000 of each render against the 400–700 nm, 1 nm render gives the sampling error;
the 1 nm render over 400–700 nm against the 360–830 nm, 1 nm render gives the truncation
error. Each render is timed on the fast path (both models, the cost of an RGB render) and on
the per-wavelength reference path (spectral model only), whose cost grows with Nλ.

Full range: the shipped data stops short of 360–830 nm: the ColorChecker reflectances and
CIE F11 cover 380–780 nm, D65 and A 300–780 nm (all tabulated every 5 nm). The 360–830 nm
reference is rendered with ``[settings] extrapolate = "hold"``: each spectrum keeps its
data's end value beyond its range (colour-science's own default when it aligns data). A
second truncation row compares against 380–780 nm, the widest range every input's data
covers (no extrapolation); the CMFs are tiny beyond 380/780 nm, so the two references agree
closely. A per-patch colorimetric table makes the same comparisons for each patch's diffuse
colour lit head-on by a light of luminance 1 — what a flat-lit pixel of it shows:
RGB = P(R·E) / Y(E), with P the linear sRGB projection on the grid.

Grid variants are rendered in parallel by ``spectral.run_sweep`` (local processes, or a Dask
cluster with ``--scheduler``).

    .venv/bin/python scripts/exp_wavelength_sampling.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--quiet]

Writes ``sampling.csv`` (one row per illuminant and grid: ``kind`` is ``sampling``, or
``truncation`` against 360–830 nm (hold) and ``truncation_data_range`` against 380–780 nm;
``against`` and ``extrapolate`` name the render compared against), ``patches.csv`` (per patch,
illuminant and grid), ``wavelength_sampling.json``, ``delta_e_vs_step.png`` (ΔE and time
against the step, log x) and ``comparison_<illuminant>_<step>nm.png`` (the coarsest grid
against 1 nm, with the ΔE map).
"""

from __future__ import annotations

import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp
from spectral.demo import scene_under

NAME = "wavelength_sampling"
ILLUMINANTS = ("cie:F11", "cie:D65")
STEPS = (1, 2, 5, 10, 20)
SMALL_STEPS = (1, 5, 20)
RANGE = (400, 700)
FULL_RANGE = (360, 830)  # the CIE's full range, reached by holding the data's end values
DATA_RANGE = (380, 780)  # what every input's data covers (see the module docstring)
RESOLUTION = (640, 480)
SMALL_RESOLUTION = (64, 48)
FLAT_GREY = 0.5
SCENE = "colorchecker"


def grid_of(start: float, stop: float, step: float) -> sp.WavelengthGrid:
    return sp.WavelengthGrid(float(start), float(stop), float(step))


REFERENCE_GRID = grid_of(*RANGE, 1)
FULL_GRID = grid_of(*FULL_RANGE, 1)
DATA_GRID = grid_of(*DATA_RANGE, 1)
# The truncation rows: kind -> (the 1 nm grid the 400–700 nm render is compared against,
# its extrapolation policy where the grid leaves a spectrum's data).
TRUNCATIONS = {
    "truncation": (FULL_GRID, "hold"),
    "truncation_data_range": (DATA_GRID, "error"),
}


def example_scene(illuminant: str, grid: sp.WavelengthGrid, extrapolate: str) -> sp.Scene:
    """The example scene on ``grid`` with every light's spectrum replaced by ``illuminant``
    and ``[settings] extrapolate`` set to ``extrapolate`` ("error" or "hold")."""
    return scene_under(SCENE, illuminant, grid, {"extrapolate": extrapolate})


# --- sweep task (module level: picklable) --------------------------------------------------


def render_variant(task: dict) -> dict:
    """One sweep task: the example scene under ``illuminant`` on ``grid`` (with the
    ``extrapolate`` policy), both models on the fast path, and the spectral model on the
    per-wavelength reference path (for its time)."""
    grid = sp.WavelengthGrid.parse(task["grid"])
    scene = example_scene(task["illuminant"], grid, task["extrapolate"])
    camera = scene.camera.with_resolution(*task["resolution"])
    fast = sp.render(scene, ("spectral", "rgb"), path="fast", camera=camera, progress=False)
    reference = sp.render(scene, ("spectral",), path="reference", camera=camera, progress=False)
    return {
        "illuminant": task["illuminant"],
        "grid": task["grid"],
        "spectral": fast.images["spectral"],
        "rgb": fast.images["rgb"],
        "reference_path": reference.images["spectral"],
        "object_id": fast.object_id,
        "seconds_fast": fast.seconds,
        "seconds_reference": reference.seconds,
    }


# --- per-patch colorimetry -----------------------------------------------------------------


def patch_reflectances(grid: sp.WavelengthGrid, extrapolate: str = "error") -> list[sp.Spectrum]:
    """The 24 ColorChecker patches and a flat grey on ``grid`` (``extrapolate="hold"``: the
    data's end values beyond 380–780 nm)."""
    out = [
        sp.resolve(f"colorchecker:{k}", grid, "reflectance", extrapolate=extrapolate)
        for k in range(1, 25)
    ]
    out.append(sp.Spectrum.constant(FLAT_GREY, grid))
    return out


def patch_colours(
    illuminant: str, grid: sp.WavelengthGrid, extrapolate: str = "error"
) -> np.ndarray:
    """(25, 3) linear sRGB of each patch's diffuse colour under a light of Y = 1:
    P(R·E) / Y(E), the classic flavour's flat-lit pixel (n·l = 1, no specular); with
    ``extrapolate="hold"`` the patch's and the light's end values are held beyond their
    data."""
    projection = sp.Projection.create(grid, "cie1931", "srgb-linear")
    light = sp.resolve(illuminant, grid, "emission", extrapolate=extrapolate)
    light = light.values / projection.xyz(light.values)[1]
    return np.array([projection(r.values * light) for r in patch_reflectances(grid, extrapolate)])


def patch_names() -> list[str]:
    return [*(common.colorchecker_name(k) for k in range(1, 25)), f"flat {FLAT_GREY:g}"]


# --- figures -------------------------------------------------------------------------------


def step_figure(path: Path, rows: list[dict], illuminants, steps) -> None:
    plt = common.pyplot()
    fig, (ax, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = {"cie:F11": "tab:orange", "cie:D65": "tab:blue"}
    for ill in illuminants:
        c = colours.get(ill)
        sampled = [r for r in rows if r["illuminant"] == ill and r["kind"] == "sampling"]
        sampled = [r for r in sampled if r["step_nm"] > 1]
        x = [r["step_nm"] for r in sampled]
        ax.plot(x, [r["mean"] for r in sampled], "o-", color=c, label=f"{ill} mean")
        ax.plot(x, [r["p95"] for r in sampled], "s--", color=c, label=f"{ill} p95", alpha=0.8)
        ax.plot(x, [r["max"] for r in sampled], "^:", color=c, label=f"{ill} max", alpha=0.8)
        trunc = next(r for r in rows if r["illuminant"] == ill and r["kind"] == "truncation")
        ax.axhline(trunc["max"], color=c, lw=0.8, ls="-.", alpha=0.6)
        ax.text(
            x[0],
            trunc["max"],
            f" {ill} truncation 400–700 vs {FULL_RANGE[0]}–{FULL_RANGE[1]}, hold (max)",
            color=c,
            fontsize=7,
            va="bottom",
        )
        timed = [r for r in rows if r["illuminant"] == ill and r["kind"] == "sampling"]
        xs = [r["step_nm"] for r in timed]
        ax_t.plot(xs, [r["seconds_fast"] for r in timed], "o-", color=c, label=f"{ill} fast")
        ax_t.plot(
            xs, [r["seconds_reference"] for r in timed], "s--", color=c, label=f"{ill} reference"
        )
    from matplotlib.ticker import NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks([s for s in steps if s > 1], [f"{s:g}" for s in steps if s > 1])
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("wavelength step (nm), 400–700 nm")
    ax.set_ylabel("ΔE 2000 against the 1 nm render")
    ax.set_title("Sampling error, spectral model, object pixels")
    ax.axhline(1.0, color="k", lw=0.6, ls=":")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    ax_t.set_xscale("log")
    ax_t.set_xticks(list(steps), [f"{s:g}" for s in steps])
    ax_t.xaxis.set_minor_formatter(NullFormatter())
    ax_t.set_xlabel("wavelength step (nm)")
    ax_t.set_ylabel("render time (s)")
    ax_t.set_title("Time: fast path (both models) vs per-wavelength")
    ax_t.grid(alpha=0.3, which="both")
    ax_t.legend(fontsize=7)
    fig.tight_layout()
    common.save_figure(fig, path, dpi=80)


# --- the experiment ------------------------------------------------------------------------


def comparison(a: dict, b: dict, mask: np.ndarray, own: dict) -> dict:
    """One row's numbers: ΔE 2000 statistics of render ``a`` against ``b`` over the object
    pixels ``mask`` (spectral model; ``rgb_model_*`` for the RGB model), and of ``own``
    (``a`` or ``b``, the render the row is about): the gap between its two models, its
    fast against its per-wavelength path, and its render times (s)."""
    row = common.delta_e_stats(a["spectral"], b["spectral"], mask)
    rgb = common.delta_e_stats(a["rgb"], b["rgb"], mask)
    row["rgb_model_mean"], row["rgb_model_max"] = rgb["mean"], rgb["max"]
    gap = common.delta_e_stats(own["spectral"], own["rgb"], mask)
    row["model_gap_mean"], row["model_gap_max"] = gap["mean"], gap["max"]
    paths = common.delta_e_stats(own["reference_path"], own["spectral"], mask)
    row["fast_vs_reference_path_max"] = paths["max"]
    row["seconds_fast"] = own["seconds_fast"]
    row["seconds_reference"] = own["seconds_reference"]
    return row


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Render every grid variant, compare, write CSV, JSON and figures; return the numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    steps = SMALL_STEPS if small else STEPS
    resolution = SMALL_RESOLUTION if small else RESOLUTION
    grids = {s: grid_of(*RANGE, s) for s in steps}
    variants = [(g, "error") for g in grids.values()] + list(TRUNCATIONS.values())
    tasks = [
        {"illuminant": ill, "grid": g.label, "extrapolate": policy, "resolution": resolution}
        for ill in ILLUMINANTS
        for g, policy in variants
    ]
    results = common.run_sweep(render_variant, tasks, workers, scheduler, progress, "grids")
    renders = {(r["illuminant"], r["grid"]): r for r in results}

    rows: list[dict] = []
    for ill in ILLUMINANTS:
        ref = renders[(ill, REFERENCE_GRID.label)]
        mask = ref["object_id"] >= 0
        for step, grid in grids.items():
            r = renders[(ill, grid.label)]
            assert np.array_equal(r["object_id"], ref["object_id"])  # same geometry
            row = {"illuminant": ill, "kind": "sampling", "grid": grid.label, "step_nm": step}
            row["range_nm"] = f"{grid.start:g}–{grid.stop:g}"
            row["against"], row["extrapolate"] = REFERENCE_GRID.label, "error"
            row["wavelengths"] = grid.count
            row.update(comparison(r, ref, mask, own=r))
            rows.append(row)
        for kind, (full_grid, policy) in TRUNCATIONS.items():
            full = renders[(ill, full_grid.label)]
            row = {"illuminant": ill, "kind": kind, "grid": REFERENCE_GRID.label, "step_nm": 1}
            row["range_nm"] = f"{RANGE[0]}–{RANGE[1]} vs {full_grid.start:g}–{full_grid.stop:g}"
            row["against"], row["extrapolate"] = full_grid.label, policy
            row["wavelengths"] = full_grid.count
            row.update(comparison(ref, full, mask, own=full))
            rows.append(row)

    # Per-patch colorimetry: the same comparisons for a flat-lit diffuse patch.
    names = patch_names()
    patch_grids = {f"step {s}": (g, "error") for s, g in grids.items()}
    patch_grids["data 380-780"] = (DATA_GRID, "error")
    patch_grids["full 360-830 hold"] = (FULL_GRID, "hold")
    patches: dict = {}
    patch_rows = []
    for ill in ILLUMINANTS:
        colours = {key: patch_colours(ill, *g) for key, g in patch_grids.items()}
        ref = colours["step 1"]
        entry: dict = {"grids": {k: g.label for k, (g, _) in patch_grids.items()}, "rgb": {}}
        entry["delta_e_vs_1nm"] = {}
        for key, rgb in colours.items():
            entry["rgb"][key] = rgb
            if key.startswith("step"):
                entry["delta_e_vs_1nm"][key] = sp.delta_e(rgb, ref, "srgb-linear")
        entry["truncation_vs_380_780"] = sp.delta_e(ref, colours["data 380-780"], "srgb-linear")
        entry["truncation_vs_360_830_hold"] = sp.delta_e(
            ref, colours["full 360-830 hold"], "srgb-linear"
        )
        entry["full_ranges_380_780_vs_360_830"] = sp.delta_e(
            colours["data 380-780"], colours["full 360-830 hold"], "srgb-linear"
        )
        patches[ill] = entry
        for p, name in enumerate(names):
            patch_rows.append(
                [
                    ill,
                    p + 1,
                    name,
                    *(float(entry["delta_e_vs_1nm"][f"step {s}"][p]) for s in steps),
                    float(entry["truncation_vs_380_780"][p]),
                    float(entry["truncation_vs_360_830_hold"][p]),
                ]
            )

    coarsest = max(steps)
    worst = max((r for r in rows if r["kind"] == "sampling"), key=lambda r: r["max"])
    at5 = {r["illuminant"]: r for r in rows if r["kind"] == "sampling" and r["step_nm"] == 5}
    headline_ill = "cie:F11"
    summary = {
        "experiment": NAME,
        "setup": (
            f"example scene {SCENE!r} (classic Phong, shadows, linear sRGB), "
            f"{resolution[0]}x{resolution[1]}; ΔE 2000 over object pixels against the "
            f"{REFERENCE_GRID} render; truncation against the full-range render "
            f'{FULL_GRID} with the data\'s end values held (extrapolate = "hold") and '
            f"against {DATA_GRID} (the range the ColorChecker and F11 data cover)"
        ),
        "resolution": list(resolution),
        "illuminants": list(ILLUMINANTS),
        "steps_nm": list(steps),
        "reference_grid": REFERENCE_GRID.label,
        "full_grid": FULL_GRID.label,
        "full_extrapolate": TRUNCATIONS["truncation"][1],
        "data_grid": DATA_GRID.label,
        "rows": rows,
        "patch_names": names,
        "patches": patches,
        "worst": {k: worst[k] for k in ("illuminant", "step_nm", "mean", "p95", "max")},
        "headline": {
            "label": f"{headline_ill} 5 nm vs 1 nm, max ΔE00",
            "value": at5[headline_ill]["max"] if headline_ill in at5 else worst["max"],
        },
    }
    columns = [
        "illuminant",
        "kind",
        "grid",
        "step_nm",
        "range_nm",
        "against",
        "extrapolate",
        "wavelengths",
        "mean",
        "median",
        "p95",
        "max",
        "share_above_1",
        "rgb_model_mean",
        "rgb_model_max",
        "model_gap_mean",
        "model_gap_max",
        "fast_vs_reference_path_max",
        "seconds_fast",
        "seconds_reference",
    ]
    common.write_csv(out_dir / "sampling.csv", columns, [[r[c] for c in columns] for r in rows])
    common.write_csv(
        out_dir / "patches.csv",
        [
            "illuminant",
            "patch",
            "name",
            *(f"de_{s}nm_vs_1nm" for s in steps),
            "truncation_vs_380_780",
            "truncation_vs_360_830_hold",
        ],
        patch_rows,
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    step_figure(common.figure_path(out_dir, "delta_e_vs_step"), rows, ILLUMINANTS, steps)
    ref = renders[(headline_ill, REFERENCE_GRID.label)]
    coarse = renders[(headline_ill, grids[coarsest].label)]
    de_map = common.delta_e_map(coarse["spectral"], ref["spectral"], ref["object_id"] >= 0)
    stem = headline_ill.replace("cie:", "")
    sp.write_comparison_png(
        common.figure_path(out_dir, f"comparison_{stem}_{coarsest}nm"),
        [ref["spectral"], coarse["spectral"]],
        de_map,
        sp.colour_space("srgb-linear"),
        titles=[f"{headline_ill} 1 nm", f"{headline_ill} {coarsest} nm", "ΔE 2000"],
    )
    return summary


def report(summary: dict) -> None:
    """Print one row per illuminant and grid, and the headline."""
    header = ["illuminant", "grid", "mean ΔE00", "p95", "max", "fast s", "reference s"]
    table = [
        [
            r["illuminant"],
            r["grid"]
            if r["kind"] == "sampling"
            else f"{r['grid']} vs {r['against']}" + (" hold" if r["extrapolate"] == "hold" else ""),
            r["mean"],
            r["p95"],
            r["max"],
            r["seconds_fast"],
            r["seconds_reference"],
        ]
        for r in summary["rows"]
    ]
    common.print_table(header, table)
    print(common.headline_text(summary["headline"]))


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

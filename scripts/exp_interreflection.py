"""Experiment 8: interreflection, spectral vs RGB vs prefiltered RGB, against path depth.

Each bounce multiplies reflectances, and a product of RGB triples is not the RGB of the
product of spectra. Two rooms, both the example scene ``cornell_box`` (the published
geometry, camera and light):

- ``cornell``: the box's measured white, red (left) and green (right) surfaces;
- ``saturated``: every surface (walls, floor, ceiling, blocks) ColorChecker
  ``SATURATED_PATCH``.

Each room under the Cornell light, CIE D65 and CIE F11, rendered with the ``path``
integrator at ``max_depth`` = 1 … 8 in linear sRGB and in ACEScg, with three models on
the same paths (same random numbers): the spectral model, the RGB model (each surface's
colour under the space's white) and the prefiltered RGB model of Ward & Eydelberg-Vileshin
(2002: each surface's colour under the scene's light over the light's colour), which is
exact for the first bounce and not beyond. Each image is scaled by the one factor that
puts the 99th percentile of the spectral image's Y over the room at 1; ΔE 2000 (L*a*b*
under the space's white) of each RGB model against the spectral one, mean over every pixel
that sees the room (not the light, whose emission is the same colour in every model).

Analytic check, independent of rendering: the colour of a chain of n bounces off one wall
under the light (light scaled to Y = 1): the spectral model's colour of E·ρⁿ against the
RGB model's RGB(E) ⊙ RGB(ρ)ⁿ and the prefiltered model's RGB(E) ⊙ (RGB(ρE)/RGB(E))ⁿ.

    .venv/bin/python scripts/exp_interreflection.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--quiet]

Writes ``interreflection.png``, ``interreflection.csv`` (one row per room, light, space,
depth), ``interreflection_chain.csv`` and ``interreflection.json``.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp

NAME = "interreflection"
ROOMS = ("cornell", "saturated")
LIGHTS = ("cornell", "cie:D65", "cie:F11")
SPACES = ("srgb-linear", "acescg")
MODELS = ("rgb", "prefiltered")
DEPTHS = tuple(range(1, 9))
SATURATED_PATCH = 15  # ColorChecker red
RESOLUTION, SMALL_RESOLUTION = (64, 64), (16, 16)
SAMPLES, SMALL_SAMPLES = 16, 2
GRID, SMALL_GRID = "400:700:5", "400:700:20"
SEED = 1
CHAIN_WALLS = ("red", "green", "white")


def light_spectrum(light: str) -> str:
    """The spectrum name of ``light`` (``cornell``: the box's measured emission)."""
    return "cornell_light" if light == "cornell" else light


def room_scene(room: str, light: str, space: str, depth: int, small: bool) -> dict:
    """The TOML-shaped scene of ``room`` under ``light`` with ``max_depth`` = ``depth``:
    the example scene ``cornell_box`` (its files relative to the example scenes' folder),
    its light's emission ``light`` at the box's radiance; the saturated room has every
    surface ColorChecker ``SATURATED_PATCH``."""
    data = tomllib.loads(sp.example_scene_path("cornell_box").read_text(encoding="utf-8"))
    data["settings"].update(
        {"max_depth": depth, "space": space, "grid": SMALL_GRID if small else GRID}
    )
    data["settings"].pop("samples", None)
    data["camera"].update(
        {
            "resolution": list(SMALL_RESOLUTION if small else RESOLUTION),
            "samples": SMALL_SAMPLES if small else SAMPLES,
            "seed": SEED,
        }
    )
    for material in data["materials"]:
        if room == "saturated":
            material["diffuse"] = f"colorchecker:{SATURATED_PATCH}"
        if "emission" in material:
            material["emission"] = light_spectrum(light)
    return data


def exposure(image: np.ndarray, mask: np.ndarray, space: str) -> float:
    """The factor that puts the 99th percentile of ``image``'s Y over ``mask`` at 1."""
    y = image[mask] @ sp.colour_space(space).matrix_to_xyz[1]
    top = float(np.percentile(y, 99))
    return 1.0 / top if top > 0 else 1.0


def render_task(task: dict) -> dict:
    """One sweep task (module level: picklable): the three models of one scene; mean ΔE
    2000 of each RGB model against the spectral one, and the images."""
    from spectral.scene.loader import example_scenes_dir

    scene = sp.scene_from_dict(task["scene"], task["source"], example_scenes_dir())
    space = task["space"]
    result = sp.render(scene, ("spectral", *MODELS), space=space, progress=False)
    # the room's pixels, not the light's (its emission is the same colour in every model)
    emitters = [
        i for i, o in enumerate(scene.objects) if scene.materials[o.material].emission is not None
    ]
    mask = (result.object_id >= 0) & ~np.isin(result.object_id, emitters)
    images = {m: result.images[m].astype(np.float64) for m in ("spectral", *MODELS)}
    k = exposure(images["spectral"], mask, space)
    images = {m: v * k for m, v in images.items()}
    stats = {m: common.delta_e_stats(images["spectral"], images[m], mask, space) for m in MODELS}
    return {**task["key"], "stats": stats, "images": images, "seconds": result.seconds}


def chain_delta_e(grid: sp.WavelengthGrid) -> list[dict]:
    """The analytic chains: for each wall, light and space, ΔE 2000 of the RGB and the
    prefiltered model's colour of n bounces (n in DEPTHS) against the spectral one."""
    rows = []
    for light in LIGHTS:
        emission = sp.resolve(light_spectrum(light), grid, "emission").values
        for space in SPACES:
            projection = sp.Projection.create(grid, "cie1931", space)
            e = emission / projection.xyz(emission)[1]
            e_rgb = projection(e)
            for wall in CHAIN_WALLS:
                rho = sp.resolve(f"cornell_{wall}", grid, "reflectance")
                plain = projection.reflectance_rgb(rho)
                prefiltered = projection(e * rho.values) / e_rgb
                for n in DEPTHS:
                    exact = projection(e * rho.values**n)
                    rows.append({
                        "wall": wall, "light": light, "space": space, "bounces": n,
                        "rgb": float(sp.delta_e(exact, e_rgb * plain**n, space)),
                        "prefiltered": float(sp.delta_e(exact, e_rgb * prefiltered**n, space)),
                    })  # fmt: skip
    return rows


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Render every room, light, space and depth; write the figure, CSVs and JSON; return
    the numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    depths = DEPTHS
    tasks = [
        {
            "key": {"room": room, "light": light, "space": space, "depth": depth},
            "space": space,
            "scene": room_scene(room, light, space, depth, small),
            "source": f"<{NAME} {room} {light} {space} depth {depth}>",
        }
        for room in ROOMS
        for light in LIGHTS
        for space in SPACES
        for depth in depths
    ]
    results = common.run_sweep(render_task, tasks, workers, scheduler, progress, "renders")
    rows, curves = [], {}
    for r in results:
        key = (r["room"], r["light"], r["space"])
        for model in MODELS:
            curves.setdefault(f"{key[0]}|{key[1]}|{key[2]}|{model}", {})[r["depth"]] = r["stats"][
                model
            ]["mean"]
        rows.append([r["room"], r["light"], r["space"], r["depth"],
                     r["stats"]["rgb"]["mean"], r["stats"]["rgb"]["p95"],
                     r["stats"]["prefiltered"]["mean"], r["stats"]["prefiltered"]["p95"],
                     r["seconds"]])  # fmt: skip
    grid = sp.WavelengthGrid.parse(SMALL_GRID if small else GRID)
    chain = chain_delta_e(grid)
    deepest = max(depths)
    worst = max(
        (r for r in results), key=lambda r: r["stats"]["rgb"]["mean"] if r["depth"] == 8 else -1
    )
    summary = {
        "experiment": NAME,
        "setup": (
            f"the example scene cornell_box (its surfaces; ColorChecker {SATURATED_PATCH} "
            "everywhere) under the Cornell light, D65, F11; path integrator "
            f"at {list(SMALL_RESOLUTION if small else RESOLUTION)} px, "
            f"{SMALL_SAMPLES if small else SAMPLES} samples per pixel, seed {SEED}, grid "
            f"{SMALL_GRID if small else GRID}; images scaled so the spectral image's 99th "
            "percentile Y over the room is 1; mean ΔE 2000 over the room's pixels (not the light's)"
        ),
        "small": small,
        "curves": {k: [v[d] for d in depths] for k, v in curves.items()},
        "depths": list(depths),
        "chain": chain,
        "headline": {
            "label": (
                f"worst mean ΔE00 RGB vs spectral at depth {deepest}: {worst['room']} under "
                f"{worst['light']} in {worst['space']} (prefiltered "
                f"{worst['stats']['prefiltered']['mean']:.2f})"
            ),
            "value": worst["stats"]["rgb"]["mean"],
        },
    }
    common.write_csv(
        out_dir / f"{NAME}.csv",
        ["room", "light", "space", "max_depth", "rgb_mean_de", "rgb_p95_de",
         "prefiltered_mean_de", "prefiltered_p95_de", "seconds"],
        rows,
    )  # fmt: skip
    common.write_csv(
        out_dir / f"{NAME}_chain.csv",
        ["wall", "light", "space", "bounces", "rgb_de", "prefiltered_de"],
        [list(c.values()) for c in chain],
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    images = {(r["room"], r["light"], r["space"]): r["images"] for r in results
              if r["depth"] == deepest}  # fmt: skip
    figure(common.figure_path(out_dir, NAME), summary, images)
    return summary


def figure(path: Path, summary: dict, images: dict) -> Path:
    """Mean ΔE against depth per room and light (both models, both spaces), and the
    deepest renders of each room under the Cornell light in sRGB."""
    plt = common.pyplot()
    fig, axes = plt.subplots(
        len(ROOMS), len(LIGHTS) + 1, figsize=(17, 7.5), squeeze=False,
        gridspec_kw={"width_ratios": [1] * len(LIGHTS) + [2.2]},
    )  # fmt: skip
    depths = summary["depths"]
    styles = {"rgb": "-", "prefiltered": "--"}
    colours = {"srgb-linear": "tab:blue", "acescg": "tab:red"}
    for i, room in enumerate(ROOMS):
        for j, light in enumerate(LIGHTS):
            ax = axes[i][j]
            for space in SPACES:
                for model in MODELS:
                    ax.plot(depths, summary["curves"][f"{room}|{light}|{space}|{model}"],
                            styles[model], color=colours[space], marker="o", markersize=3,
                            label=f"{model}, {space}")  # fmt: skip
            ax.set_title(f"{room} room, {light.removeprefix('cie:')} light", fontsize=9)
            ax.set_xlabel("max_depth")
            ax.set_ylabel("mean ΔE 2000 vs spectral")
            ax.grid(alpha=0.3)
            if i == 0 and j == 0:
                ax.legend(fontsize=7)
        strip = np.concatenate(
            [images[(room, "cornell", "srgb-linear")][m] for m in ("spectral", *MODELS)], axis=1
        )
        common.image_panel(axes[i][-1], strip, sp.colour_space("srgb-linear"))
        axes[i][-1].set_title(
            f"{room} room, Cornell light, sRGB, depth {max(depths)}:\nspectral | rgb | prefiltered",
            fontsize=9,
        )
    fig.tight_layout()
    return common.save_figure(fig, path, dpi=90)


def report(summary: dict) -> None:
    """Print mean ΔE at depth 1, 2, 4 and 8 per room, light, space and model."""
    depths = summary["depths"]
    shown = [d for d in (1, 2, 4, 8) if d in depths]
    table = []
    for key, values in summary["curves"].items():
        table.append([*key.split("|"), *(values[depths.index(d)] for d in shown)])
    common.print_table(["room", "light", "space", "model", *(f"d={d}" for d in shown)], table)
    print(common.headline_text(summary["headline"]))


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

"""Experiment 7: dispersion through a prism, rendered and analytic, spectral vs RGB.

A 60° prism (the shipped ``prism_60.obj``: equilateral cross-section of side 2 in the x–y
plane, base on y = 0, apex edge along z) of N-BK7, and of the dense flint N-SF11, seen by
an orthographic camera whose rays meet the first face at the glass's minimum-deviation
incidence for the d line (587.56 nm): inside, the d-line rays run parallel to the base.
Behind the second face, ``BACKDROP_DISTANCE`` along the d line's exit direction and facing
it, is a white slit (a thin lit rectangle, ``SLIT_PIXELS`` pixels wide as seen) on black.
The camera's up is the prism's edge, so the spectrum spreads along the image rows.

Analytic part: for every band, the pixel column where the slit appears, from the glass's
n(λ) (SCHOTT Sellmeier) by Snell's law in vector form (``spectral.optics.refract``) through
the two faces, from the camera's own pixel-centre rays to the slit's plane; the lateral
colour spread is that column at 400 nm minus the column at 700 nm, in pixels.

Rendered part: the ``whitted`` integrator's spectral image of the same scene
(``samples`` sub-pixel samples per pixel), the slit's centroid column per band along the
middle row, against the analytic columns; and the RGB model (one index for all three
channels, n at the d line) which draws the slit once, white, where the d line lands, with
the ΔE 2000 map between the models.

    .venv/bin/python scripts/exp_dispersion.py [--out DIR] [--small] [--quiet]

Writes ``dispersion.png``, ``dispersion.csv`` (columns per band and glass) and
``dispersion.json``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp
from spectral.optics import D_LINE_NM, parse_ior, refract

NAME = "dispersion"
GLASSES = ("N-BK7", "N-SF11")
APEX_DEG = 60.0
SIDE = 2.0  # the prism's cross-section: side 2, base y = 0, apex edge at y = √3 (world units)
BASE_HEIGHT = 0.0
EDGE_AXIS = np.array([0.0, 0.0, 1.0])  # the apex edge (and the camera's up)
BEAM_HEIGHT = math.sqrt(3.0) / 2.0  # the d-line ray's height above the base inside
VIEW_WIDTH = 1.0  # world units across the image (orthographic)
RESOLUTION = (400, 8)
SMALL_RESOLUTION = (200, 4)
BACKDROP_DISTANCE = 1.5  # world units from the exit point to the slit, along the d line
SLIT_PIXELS = 3.0  # the slit's width in pixels at the d line
SAMPLES = 16
SMALL_SAMPLES = 4
GRID = "400:700:10"
SMALL_GRID = "400:700:20"
MAX_DEPTH = 3  # entry face, exit face, slit: deeper paths (internal reflections) miss it
CAMERA_DISTANCE = 4.0  # world units from the camera to the entry point


# --- geometry --------------------------------------------------------------------------------


def _faces() -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """((point, outward unit normal) of the entry face, the same of the exit face): the
    faces from the base's left end up to the apex, and from the apex down to the right."""
    apex = np.array([0.0, BASE_HEIGHT + SIDE * math.sqrt(3.0) / 2.0, 0.0])
    a = math.radians(APEX_DEG / 2.0)
    entry = (apex, np.array([-math.cos(a), math.sin(a), 0.0]))
    exit_ = (apex, np.array([math.cos(a), math.sin(a), 0.0]))
    return entry, exit_


def _plane_hit(origins, directions, point, normal):
    """Points where the rays o + t·d (t > 0) meet the plane; NaN where they do not."""
    along = directions @ normal
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((point - origins) @ normal) / along
    t = np.where(t > 0, t, np.nan)
    return origins + t[..., None] * directions


def prism_geometry(glass: str, resolution=RESOLUTION, distance: float = BACKDROP_DISTANCE) -> dict:
    """Where the camera and the slit go for ``glass``: the camera's rays meet the entry face
    at the d line's minimum-deviation incidence (inside, the d-line rays run parallel to the
    base at ``BEAM_HEIGHT``), and the slit faces the d line's exit direction ``distance``
    beyond the exit face. Positions in world units, angles in degrees."""
    (_, entry_normal), (_, exit_normal) = _faces()
    n_d = float(parse_ior(glass).n(D_LINE_NM))
    inside = np.array([1.0, 0.0, 0.0])
    # The incident direction: the inside ray run backwards, out through the entry face.
    backwards, _ = refract(-inside, entry_normal, n_d)
    incident = -backwards
    outgoing, tir = refract(inside, exit_normal, n_d)
    assert not tir
    y = BASE_HEIGHT + BEAM_HEIGHT
    enter = np.array([-(SIDE / 2.0) + (y - BASE_HEIGHT) / math.sqrt(3.0), y, 0.0])
    leave = np.array([-enter[0], y, 0.0])
    slit_centre = leave + distance * outgoing
    # The slit's width across the image: pixels seen through the prism at the d line (the
    # anamorphic factor is 1 at minimum deviation, so one pixel is VIEW_WIDTH / width).
    pixel = VIEW_WIDTH / resolution[0]
    incidence = math.degrees(math.acos(-float(incident @ entry_normal)))
    deviation = math.degrees(math.acos(float(incident @ outgoing)))
    return {
        "glass": glass,
        "n_d": n_d,
        "incidence_deg": incidence,
        "deviation_d_deg": deviation,
        "camera_position": (enter - CAMERA_DISTANCE * incident).tolist(),
        "camera_forward": incident.tolist(),
        "exit_direction": outgoing.tolist(),
        "slit_centre": slit_centre.tolist(),
        "slit_width": SLIT_PIXELS * pixel,
        "pixel": pixel,
        "resolution": list(resolution),
    }


def deviations_deg(geometry: dict, wavelengths_nm) -> np.ndarray:
    """(bands,): the angle, degrees, between the camera's rays and the rays leaving the
    prism at each wavelength (the prism's deviation at the geometry's incidence)."""
    (_, entry_normal), (_, exit_normal) = _faces()
    n = parse_ior(geometry["glass"]).n(np.asarray(wavelengths_nm, dtype=np.float64))
    incident = np.array(geometry["camera_forward"])
    inside, _ = refract(incident[None, :], entry_normal, 1.0 / n)
    outgoing, _ = refract(inside, exit_normal, n)
    return np.degrees(np.arccos(np.clip(outgoing @ incident, -1.0, 1.0)))


def camera(geometry: dict, samples: int = 1) -> sp.Camera:
    """The experiment's orthographic camera for ``geometry``."""
    position = np.array(geometry["camera_position"])
    return sp.Camera(
        "orthographic",
        position,
        position + np.array(geometry["camera_forward"]),
        EDGE_AXIS,
        width=VIEW_WIDTH,
        resolution=tuple(geometry["resolution"]),
        samples=samples,
    )


def slit_axis(geometry: dict) -> np.ndarray:
    """Unit vector across the slit, in its plane (perpendicular to the edge axis)."""
    axis = np.cross(EDGE_AXIS, np.array(geometry["exit_direction"]))
    return axis / np.linalg.norm(axis)


def slit_offsets(geometry: dict, wavelengths_nm) -> np.ndarray:
    """(pixels, bands): where each middle-row pixel-centre ray of band λ meets the slit's
    plane, as the distance across the slit from its centre (world units); NaN for rays that
    do not pass through both faces (or are totally reflected)."""
    cam = camera(geometry)
    row = cam.height_px // 2
    origins, directions = cam.rays(row, row + 1)
    n = parse_ior(geometry["glass"]).n(np.asarray(wavelengths_nm, dtype=np.float64))
    (entry_point, entry_normal), (exit_point, exit_normal) = _faces()
    p1 = _plane_hit(origins, directions, entry_point, entry_normal)
    inside = _on_face(p1)
    d1, _ = refract(directions[:, None, :], entry_normal, 1.0 / n)  # (pixels, bands, 3)
    p2 = _plane_hit(p1[:, None, :], d1, exit_point, exit_normal)
    d2, tir = refract(d1, exit_normal, n)
    passes = inside[:, None] & _on_face(p2) & ~tir
    centre = np.array(geometry["slit_centre"])
    p3 = _plane_hit(p2, d2, centre, np.array(geometry["exit_direction"]))
    offsets = (p3 - centre) @ slit_axis(geometry)
    return np.where(passes, offsets, np.nan)


def _on_face(points: np.ndarray) -> np.ndarray:
    """Whether points on a face's plane lie on the face itself (above the base, below the
    apex, within the edge's length)."""
    top = BASE_HEIGHT + SIDE * math.sqrt(3.0) / 2.0
    y, z = points[..., 1], points[..., 2]
    with np.errstate(invalid="ignore"):
        return (y >= BASE_HEIGHT) & (y <= top) & (np.abs(z) <= SIDE / 2.0)


def analytic_columns(geometry: dict, wavelengths_nm) -> np.ndarray:
    """(bands,): the column (pixel units, pixel k's centre at k) where the slit's centre
    appears at each wavelength, by linear interpolation between the pixel centres whose
    rays land on either side of it (exact for the orthographic camera: the landing point
    is affine in the column)."""
    offsets = slit_offsets(geometry, wavelengths_nm)
    columns = np.arange(offsets.shape[0], dtype=np.float64)
    out = np.full(offsets.shape[1], np.nan)
    for i in range(offsets.shape[1]):
        s = offsets[:, i]
        sign = np.sign(s)
        cross = np.flatnonzero(np.isfinite(s[:-1]) & np.isfinite(s[1:]) & (sign[:-1] != sign[1:]))
        if cross.size:
            k = cross[0]
            out[i] = columns[k] + s[k] / (s[k] - s[k + 1])
    return out


def lateral_spread(geometry: dict, short_nm: float = 400.0, long_nm: float = 700.0) -> float:
    """The lateral colour spread, pixels: how far apart the slit's images at ``short_nm``
    and ``long_nm`` land (the short wavelength is deviated more: to the left here)."""
    short, long = analytic_columns(geometry, [short_nm, long_nm])
    return float(abs(long - short))


# --- the rendered scene ----------------------------------------------------------------------


def scene_dict(geometry: dict, samples: int = SAMPLES, grid: str = GRID) -> dict:
    """The TOML-shaped scene of ``geometry``: the prism (``prism_60.obj``, of the glass) and
    the white slit, lit by an ambient D65 light of luminance 1 (so the slit looks the same
    from every direction), classic Phong, the ``whitted`` integrator, black background."""
    position = np.array(geometry["camera_position"])
    return {
        "settings": {
            "grid": grid,
            "integrator": "whitted",
            "max_depth": MAX_DEPTH,
            # Every band its own ray: grouped bands share a direction (up to 0.05° off by
            # default, half a pixel on the slit here), which the columns would show.
            "split_tolerance": 0.0,
            "shadows": False,
        },
        "camera": {
            "kind": "orthographic",
            "position": position.tolist(),
            "look_at": (position + np.array(geometry["camera_forward"])).tolist(),
            "up": EDGE_AXIS.tolist(),
            "width": VIEW_WIDTH,
            "resolution": list(geometry["resolution"]),
            "samples": samples,
        },
        "lights": [{"kind": "ambient", "spectrum": "cie:D65", "intensity": 1.0}],
        "materials": [
            {"name": "glass", "kind": "dielectric", "ior": geometry["glass"]},
            {"name": "slit", "diffuse": "constant:0.9", "specular": 0.0},
        ],
        "objects": [
            {"kind": "mesh", "file": "prism_60.obj", "flat": True, "material": "glass"},
            {
                "kind": "rectangle",
                "center": geometry["slit_centre"],
                "normal": (-np.array(geometry["exit_direction"])).tolist(),
                "up": EDGE_AXIS.tolist(),
                "size": [geometry["slit_width"], 1.0],
                "material": "slit",
            },
        ],
    }


def render_glass(task: dict) -> dict:
    """One sweep task: render ``task``'s scene (both models, spectra kept) and return the
    images, the spectra summed over the rows (every row sees the same slit: more samples
    for the centroid) and the object ids."""
    scene = sp.scene_from_dict(task["scene"], task["source"], task["base_dir"])
    result = sp.render(scene, ("spectral", "rgb"), keep_spectra=True, progress=False)
    return {
        "glass": task["glass"],
        "spectral": result.images["spectral"],
        "rgb": result.images["rgb"],
        "object_id": result.object_id,
        "column_spectra": result.spectra.astype(np.float64).sum(axis=0),
        "wavelengths": scene.grid.wavelengths,
        "seconds": result.seconds,
    }


def measured_columns(column_spectra: np.ndarray) -> np.ndarray:
    """(bands,): the slit image's centroid column (pixel k's centre at k) per band, from
    spectral values per column (columns, bands): the box filter makes a pixel's value its
    covered share, so the centroid is the image's centre to a small part of a pixel."""
    columns = np.arange(column_spectra.shape[0], dtype=np.float64)
    weight = column_spectra.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (columns @ column_spectra) / weight


# --- figure ------------------------------------------------------------------------------------


def figure(path: Path, renders: dict, numbers: dict, space) -> None:
    """Per glass, the spectral and RGB images (one display scale per glass) and the ΔE 2000
    map; beside them the slit's column against wavelength, analytic and rendered."""
    plt = common.pyplot()
    fig = plt.figure(figsize=(11.0, 6.0))
    grid = fig.add_gridspec(3 * len(GLASSES), 2, width_ratios=(1.5, 1.0), hspace=0.6)
    heat = None
    for g, glass in enumerate(GLASSES):
        r = renders[glass]
        scale = 1.0 / max(float(np.percentile(r["spectral"].max(axis=-1), 99.5)), 1e-12)
        de = sp.delta_e(r["spectral"], r["rgb"], space)
        for k, (label, image) in enumerate(
            (("spectral", r["spectral"]), ("RGB (n_d)", r["rgb"]), ("ΔE 2000", de))
        ):
            ax = fig.add_subplot(grid[3 * g + k, 0])
            if image.ndim == 3:
                ax.imshow(sp.to_display_srgb(image * scale, space), aspect="auto",
                          interpolation="nearest")  # fmt: skip
            else:
                heat = ax.imshow(image, cmap="magma", vmin=0, vmax=50, aspect="auto",
                                 interpolation="nearest")  # fmt: skip
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_ylabel(label, fontsize=8, rotation=0, ha="right", va="center")
            if k == 0:
                n = numbers[glass]
                ax.set_title(
                    f"{glass}: spread 400–700 nm {n['spread_rendered_px']:.2f} px rendered, "
                    f"{n['spread_analytic_px']:.2f} px analytic ({n['angular_spread_deg']:.2f}°)",
                    fontsize=9,
                )
    ax = fig.add_subplot(grid[:, 1])
    for glass, colour in zip(GLASSES, ("tab:blue", "tab:red"), strict=True):
        n = numbers[glass]
        fine = np.linspace(400.0, 700.0, 121)
        ax.plot(fine, analytic_columns(renders[glass]["geometry"], fine), color=colour,
                label=f"{glass} analytic")  # fmt: skip
        ax.plot(n["wavelengths_nm"], n["rendered_columns"], "o", ms=3, color=colour,
                label=f"{glass} rendered (max |Δ| {n['max_error_px']:.3f} px)")  # fmt: skip
    ax.set_xlabel("wavelength (nm)")
    ax.set_ylabel("column of the slit's image (pixels)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    if heat is not None:
        fig.colorbar(heat, ax=ax, location="bottom", label="ΔE 2000 spectral vs RGB", shrink=0.8)
    fig.suptitle(
        "Dispersion through a 60° prism: a white slit seen through it, spectral vs RGB model",
        fontsize=10,
    )
    common.save_figure(fig, path, dpi=90)


# --- the experiment ------------------------------------------------------------------------


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> dict:
    """Render the prism of each glass, measure the slit's column per band, compare with the
    analytic columns; write the figure, CSV and JSON; return the numbers."""
    from spectral.scene.loader import example_scenes_dir

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    resolution = SMALL_RESOLUTION if small else RESOLUTION
    samples = SMALL_SAMPLES if small else SAMPLES
    grid = SMALL_GRID if small else GRID
    geometries = {g: prism_geometry(g, resolution) for g in GLASSES}
    tasks = [
        {
            "glass": g,
            "scene": scene_dict(geometries[g], samples, grid),
            "source": f"<{NAME} {g}>",
            "base_dir": example_scenes_dir(),
        }
        for g in GLASSES
    ]
    results = common.run_sweep(render_glass, tasks, workers, scheduler, progress, "glasses")
    renders = {r["glass"]: {**r, "geometry": geometries[r["glass"]]} for r in results}
    space = sp.colour_space("srgb-linear")
    numbers: dict = {}
    rows = []
    for glass in GLASSES:
        r, geometry = renders[glass], geometries[glass]
        wl = r["wavelengths"]
        analytic = analytic_columns(geometry, wl)
        rendered = measured_columns(r["column_spectra"])
        prism = r["object_id"] >= 0
        de = sp.delta_e(r["spectral"], r["rgb"], space)
        ends = deviations_deg(geometry, [400.0, 700.0])
        numbers[glass] = {
            "glass": glass,
            "n_d": geometry["n_d"],
            "incidence_deg": geometry["incidence_deg"],
            "deviation_d_deg": geometry["deviation_d_deg"],
            "angular_spread_deg": float(ends[0] - ends[1]),
            "spread_analytic_px": lateral_spread(geometry),
            "spread_rendered_px": float(abs(rendered[-1] - rendered[0])),
            "max_error_px": float(np.nanmax(np.abs(rendered - analytic))),
            "wavelengths_nm": wl.tolist(),
            "analytic_columns": analytic.tolist(),
            "rendered_columns": rendered.tolist(),
            "delta_e_prism": sp.DeltaEStats.of(de[prism]).as_dict(),
            "seconds": r["seconds"],
        }
        rows += [[glass, w, a, m, m - a] for w, a, m in zip(wl, analytic, rendered, strict=True)]
    summary = {
        "experiment": NAME,
        "setup": (
            f"60° prism (prism_60.obj), orthographic {resolution[0]}x{resolution[1]} at the d "
            f"line's minimum deviation, {samples} samples per pixel, grid {grid}, whitted "
            f"integrator (split_tolerance 0: every band its own ray), a white slit "
            f"{SLIT_PIXELS:g} px wide {BACKDROP_DISTANCE:g} units behind the exit face; "
            "columns: pixel k's centre at k; spread: 400 nm to 700 nm"
        ),
        "resolution": list(resolution),
        "samples": samples,
        "grid": grid,
        "glasses": numbers,
        "headline": {
            "label": "lateral spread 400–700 nm, rendered / analytic (px): "
            + ", ".join(
                f"{g} {v['spread_rendered_px']:.2f} / {v['spread_analytic_px']:.2f}"
                for g, v in numbers.items()
            ),
            "value": max(numbers[g]["max_error_px"] for g in GLASSES),
        },
    }
    common.write_csv(
        out_dir / f"{NAME}.csv",
        ["glass", "wavelength_nm", "analytic_column", "rendered_column", "difference_px"],
        rows,
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    figure(common.figure_path(out_dir, NAME), renders, numbers, space)
    return summary


def report(summary: dict) -> None:
    """Print the per-glass table and the headline."""
    header = ["glass", "n_d", "deviation (°)", "spread (°)", "analytic px", "rendered px",
              "max |Δ| px", "mean ΔE00 prism"]  # fmt: skip
    table = [
        [g, v["n_d"], v["deviation_d_deg"], v["angular_spread_deg"], v["spread_analytic_px"],
         v["spread_rendered_px"], v["max_error_px"], v["delta_e_prism"]["mean"]]
        for g, v in summary["glasses"].items()
    ]  # fmt: skip
    common.print_table(header, table)
    print(common.headline_text(summary["headline"]) + " (largest |rendered − analytic|, px)")


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(__doc__, NAME, run, report, argv)


if __name__ == "__main__":
    sys.exit(main())

"""Experiment 9: the camera as a third answer beside the eye and the RGB model.

Part (a), colour: for every shipped camera (``spectral.sensor.camera_names``: nine
measured by Weta Digital and colour-science's two), the 24 ColorChecker patches (N. Ohta,
the scenes' chart) under CIE D65, A, F11 and LED-B3, as the camera shows them —
white-balanced to the light (green = 1), then a 3 × 3 matrix to CIE XYZ — against the CIE
1931 observer's XYZ adapted by CAT02 to D65; ΔE 2000 in L*a*b* against D65. Two matrices
per light: the one fitted under D65 (a camera set up in daylight), and one re-fitted under
that light (``spectral.sensor.characterisation``; least squares by default, ``--method``).
The curves are read on the photon basis (``spectral.sensor.sensitivities.CURVE_BASIS``),
400–700 nm at 5 nm; a camera's curve beyond its data counts as 0.

Part (b), noise: a grey patch (ColorChecker 22, neutral 5, under D65) behind the Nikon D850
curves and the default sensor (``spectral.sensor.Sensor``: QE 0.5, read noise 2 e⁻, dark
current 0.1 e⁻/s, 14 bits, full well 30 000 e⁻, RGGB) with the well at the top code
(1.83 e⁻/DN) and a black level of 256 DN, at 1/100 s, for 10 to 10⁵
incident photons per pixel: the green pixels' signal-to-noise ratio measured over many
noise seeds by ``spectral.sensor.raw.expose`` (mean / standard deviation, over seeds, per
pixel, averaged over the pixels) against the shot limit √μ (μ: expected photo-electrons)
and the full analytic SNR μ / √(μ + dark + σ_read² + g²/12), whose low end is the
read-noise floor μ / σ_read.

Part (c), a low-light image row: the demo's ColorChecker scene rendered with a ``[sensor]``
(the same camera and sensor, the Python API's ``spectral.render``), developed by the
pipeline at exposures falling by stops, against the observer's render
(:func:`low_light_row`).

One sweep task per camera, then one per exposure (``spectral.run_sweep``: local
processes, or a Dask cluster with ``--scheduler``).

    .venv/bin/python scripts/exp_camera.py [--out DIR] [--small] [--workers N]
        [--scheduler ADDRESS] [--method least-squares|white-preserving|idt] [--quiet]

Writes ``delta_e.csv`` (camera × light × matrix: mean and max), ``snr.csv``,
``camera.json``, ``camera_delta_e.png``, ``camera_snr.png`` and ``camera_low_light.png``.
"""

from __future__ import annotations

import sys
import tomllib
from dataclasses import replace
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp
from spectral.sensor import CameraOptics, Sensor, camera_names, load_sensitivities
from spectral.sensor.characterisation import FIT_METHODS, chart_reflectances, patch_delta_e
from spectral.sensor.pipeline import fit_colour_matrix, linearise
from spectral.sensor.sensitivities import CURVE_BASIS as BASIS

NAME = "camera"
GRID = sp.DEFAULT_GRID
LIGHTS = ("cie:D65", "cie:A", "cie:F11", "cie:LED-B3")
SMALL_LIGHTS = ("cie:D65", "cie:A")
SMALL_CAMERAS = ("Nikon 5100 (NPL)", "Nikon_D850")
NOISE_CAMERA = "Nikon_D850"
GREY_PATCH = 22  # neutral 5 (.70 D)
EXPOSURE_S = 0.01
PHOTONS = np.logspace(1, 5, 17)  # incident photons per pixel, 10 … 1e5
SMALL_PHOTONS = np.logspace(1, 5, 5)
SEEDS, SMALL_SEEDS = 64, 16
PATCH_PIXELS = 16  # the grey patch is PATCH_PIXELS² raw pixels
ROW_RESOLUTION, SMALL_ROW_RESOLUTION = (240, 180), (48, 36)
STOPS, SMALL_STOPS = (0, -2, -4, -6, -8, -10), (0, -8)
WELL_SHARE = 0.8  # stop 0: the spheres' 99th-percentile green pixel at 80 % of the well


# ---- (a) colour -----------------------------------------------------------------------


def camera_errors(task: tuple[str, tuple[str, ...], str]) -> list[dict]:
    """One sweep task: ΔE 2000 per patch for one camera under every light, with the D65
    matrix and re-fitted under the light."""
    camera, lights, method = task
    curves = load_sensitivities(camera, GRID, extrapolate="zero").values
    daylight = fit_colour_matrix(curves, GRID, sp.resolve("cie:D65", GRID), method, basis=BASIS)
    rows = []
    for light in lights:
        spectrum = sp.resolve(light, GRID)
        refit = fit_colour_matrix(curves, GRID, spectrum, method, basis=BASIS)
        for fitted, matrix in (("D65", daylight), ("refit", refit)):
            de = patch_delta_e(curves, GRID, spectrum, matrix, basis=BASIS)
            rows.append({"camera": camera, "light": light, "matrix": fitted, "delta_e": de})
    return rows


def delta_e_figure(path: Path, rows: list[dict], cameras, lights) -> None:
    plt = common.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.6), sharey=True)
    width = 0.8 / len(lights)
    x = np.arange(len(cameras))
    colours = plt.get_cmap("tab10")
    for ax, fitted in zip(axes, ("D65", "refit"), strict=True):
        for j, light in enumerate(lights):
            means = [_row(rows, c, light, fitted)["delta_e"].mean() for c in cameras]
            maxes = [_row(rows, c, light, fitted)["delta_e"].max() for c in cameras]
            at = x + (j - (len(lights) - 1) / 2) * width
            ax.bar(at, means, width, color=colours(j), label=light.removeprefix("cie:"))
            ax.plot(at, maxes, "_", color="k", ms=6)
        ax.set_xticks(x, [c.replace("_", " ") for c in cameras], rotation=40, ha="right")
        title = "matrix fitted under D65" if fitted == "D65" else "matrix re-fitted per light"
        ax.set_title(f"camera vs CIE 1931 observer, {title}")
        ax.grid(axis="y", alpha=0.3)
        ax.axhline(1.0, color="k", lw=0.6, ls=":")
    axes[0].set_ylabel("ΔE 2000, 24 patches: mean (bar), max (–)")
    axes[0].legend(fontsize="small")
    fig.tight_layout()
    common.save_figure(fig, path, dpi=90)


def _row(rows: list[dict], camera: str, light: str, fitted: str) -> dict:
    return next(
        r for r in rows if (r["camera"], r["light"], r["matrix"]) == (camera, light, fitted)
    )


# ---- (b) noise ------------------------------------------------------------------------


def grey_patch_electrons(sensor: Sensor, photons: float) -> np.ndarray:
    """Expected photo-electrons r, g, b (3,) of a pixel receiving ``photons`` photons (all
    bands) from the grey patch under D65: photons share the bands as the patch's
    reflected spectrum does (energy ÷ hc/λ), each band × QE × the channel's curve."""
    light = sp.resolve("cie:D65", GRID)
    energy = chart_reflectances(GRID)[GREY_PATCH - 1] * light.values
    share = energy * GRID.wavelengths  # ∝ photons per band
    share = share / share.sum()
    return photons * sensor.quantum_efficiency * (share @ sensor.sensitivities.values)


def measured_snr(sensor: Sensor, photons: float, seeds: int) -> tuple[float, float]:
    """(expected green electrons μ, measured SNR) of the grey patch's green pixels: their
    mean signal over ``seeds`` exposures ÷ the noise σ, from the variance over the seeds
    of each pixel, averaged over the pixels."""
    from spectral.sensor.raw import expose, mosaic

    electrons = grey_patch_electrons(sensor, photons)
    image = np.broadcast_to(electrons, (PATCH_PIXELS, PATCH_PIXELS, 3))
    expected = mosaic(image, sensor.cfa)
    green = np.zeros(expected.shape, bool)
    green[0::2, 1::2] = green[1::2, 0::2] = True  # RGGB's greens
    signal = np.stack(
        [
            linearise(expose(expected, sensor, EXPOSURE_S, seed), sensor.black_level_dn)
            * sensor.gain_e_per_dn
            for seed in range(seeds)
        ]
    )[:, green]
    # Pooled: the mean signal over the per-pixel variance across seeds, averaged over the
    # pixels (a per-pixel ratio averaged would be biased high by Jensen: 5 % at 16 seeds).
    noise = np.sqrt(signal.var(axis=0, ddof=1).mean())
    return float(electrons[1]), float(signal.mean() / noise)


def noise_sensor() -> Sensor:
    """The default sensor behind the noise camera's curves: ISO 100 (the full well at the
    top code, full well / (2¹⁴ − 1) e⁻/DN) and a black level of 256 DN, so read noise
    around black is not clipped at 0 DN."""
    return Sensor(load_sensitivities(NOISE_CAMERA, GRID))


def snr_task(task: tuple[float, int]) -> tuple[float, float]:
    """One sweep task: :func:`measured_snr` at ``photons`` over ``seeds`` seeds."""
    photons, seeds = task
    return measured_snr(noise_sensor(), photons, seeds)


def analytic_snr(sensor: Sensor, mu_e: np.ndarray) -> dict[str, np.ndarray]:
    """Shot limit √μ, the read-noise floor μ / σ_read, and the whole model's SNR."""
    dark = sensor.dark_current_e_per_s * EXPOSURE_S
    quantisation = sensor.gain_e_per_dn**2 / 12  # e⁻², rounding to whole DN
    total = mu_e / np.sqrt(mu_e + dark + sensor.read_noise_e**2 + quantisation)
    return {"shot": np.sqrt(mu_e), "read_floor": mu_e / sensor.read_noise_e, "model": total}


def snr_figure(path: Path, photons, mu_e, measured, analytic, sensor: Sensor) -> None:
    plt = common.pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 4.6))
    ax.loglog(photons, analytic["shot"], "k--", lw=1, label="shot limit √μ")
    ax.loglog(photons, analytic["read_floor"], "k:", lw=1, label="read-noise floor μ / σ_read")
    ax.loglog(photons, analytic["model"], "C0-", lw=1.5, label="analytic, all noise")
    ax.loglog(photons, measured, "C3o", ms=5, label="measured (expose, many seeds)")
    ax.set_xlabel("incident photons per pixel per exposure")
    ax.set_ylabel("SNR of the green pixels (mean / σ)")
    ax.set_title(
        f"grey patch (22) under D65, {NOISE_CAMERA.replace('_', ' ')} curves\nQE "
        f"{sensor.quantum_efficiency:g}, read noise {sensor.read_noise_e:g} e⁻, "
        f"{sensor.gain_e_per_dn:.3g} e⁻/DN, full well {sensor.full_well_e:g} e⁻",
        fontsize="medium",
    )
    ax.set_ylim(0.3, None)
    ax.grid(which="both", alpha=0.25)
    ax.legend(fontsize="small")
    fig.tight_layout()
    common.save_figure(fig, path, dpi=90)


# ---- (c) low light --------------------------------------------------------------------


def sensor_scene() -> sp.Scene:
    """The demo's ColorChecker scene (classic flavour, D65) with a ``[sensor]``: the noise
    camera's curves at ISO 100 (the well at the top code), black level 256 DN, and a
    radiance scale of 1 W·sr⁻¹·m⁻²·nm⁻¹ per unit (the level is set by :data:`WELL_SHARE`)."""
    path = sp.example_scene_path("colorchecker")
    data = tomllib.loads(path.read_text())
    data["sensor"] = {
        "kind": "camera",
        "sensitivities": NOISE_CAMERA,
        "radiance_scale": 1.0,
    }
    return sp.scene_from_dict(data, "<colorchecker with a sensor>", base_dir=path.parent)


def low_light_row(out_dir: Path, small: bool) -> dict:
    """The demo scene seen by the camera at falling exposure: rendered once (the expected
    photo-electrons per pixel), then per stop the electrons × 2^stop (a shorter exposure:
    everything is linear in t, the dark current of the scene's shutter time kept), the
    noisy raw (``expose``), and the pipeline (Malvar 2004, scene-light white balance,
    least-squares matrix fitted under D65). Each processed image is shown ÷ 2^stop, scaled
    by one number (the noise-free stop-0 image's mean Y over the spheres made the
    observer's), and compared with the observer's render: mean ΔE 2000 over the spheres
    (the floor, an infinite plane, left out as in every ΔE headline)."""
    from spectral.sensor.pipeline import camera_white, process
    from spectral.sensor.raw import expose, mosaic

    scene = sensor_scene()
    sensor = scene.sensor
    width, height = SMALL_ROW_RESOLUTION if small else ROW_RESOLUTION
    camera = scene.camera.with_resolution(width, height)
    result = sp.render(scene, ("spectral",), camera=camera, progress=False)
    eye = np.asarray(result.images["spectral"], dtype=np.float64)
    from spectral.scene.shapes import Sphere

    spheres = [i for i, obj in enumerate(scene.objects) if isinstance(obj, Sphere)]
    spheres = np.isin(result.object_id, spheres)
    electrons = np.asarray(result.photons[..., :3], dtype=np.float64)
    # Stop 0 puts the 99th-percentile green pixel of the spheres at WELL_SHARE of the well.
    electrons *= WELL_SHARE * sensor.full_well_e / np.percentile(electrons[spheres, 1], 99)
    curves = sensor.sensitivities.values
    d65 = sp.resolve("cie:D65", scene.grid)
    matrix = fit_colour_matrix(curves, scene.grid, d65, basis=BASIS)
    white = camera_white(curves, d65, BASIS)
    optics = camera.optics or CameraOptics()  # no [camera] optics: their defaults
    exposure_s = optics.exposure_s

    def developed(stop: float, noise: bool, seed: int, seen=sensor) -> np.ndarray:
        raw = expose(mosaic(electrons * 2.0**stop, seen.cfa), seen, exposure_s, seed, noise)
        out = process(raw, seen, "scene-light", matrix, result.space, light_white=white)
        return out / 2.0**stop

    def mean_de(image: np.ndarray) -> float:
        return common.delta_e_stats(image * scale, eye, spheres, result.space)["mean"]

    clean = developed(0, False, 0)
    scale = eye[spheres, 1].mean() / (clean[spheres] @ result.space.matrix_to_xyz[1]).mean()
    # the same without the mosaic (a three-channel sensor): the colour matrix's error alone
    unmosaiced = developed(0, False, 0, replace(sensor, cfa="none"))
    stops = SMALL_STOPS if small else STOPS
    images = [developed(stop, True, k) for k, stop in enumerate(stops)]
    de = [mean_de(img) for img in images]
    green = electrons[spheres, 1].mean()

    plt = common.pyplot()
    panels = len(stops) + 2
    fig, axes = plt.subplots(1, panels, figsize=(2.2 * panels, 2.2 * height / width + 0.9))
    common.image_panel(axes[0], eye, result.space)
    axes[0].set_title("CIE 1931 observer\n", fontsize="small")
    common.image_panel(axes[1], clean * scale, result.space)
    axes[1].set_title(f"camera, no noise\nΔE00 {mean_de(clean):.2f}", fontsize="small")
    for ax, stop, img, d in zip(axes[2:], stops, images, de, strict=True):
        common.image_panel(ax, img * scale, result.space)
        ax.set_title(f"{stop:+g} EV, {green * 2.0**stop:.3g} e⁻\nΔE00 {d:.2f}", fontsize="small")
    fig.suptitle(
        f"{NOISE_CAMERA.replace('_', ' ')}, {width}×{height}, at falling exposure (mean green "
        "e⁻ per sphere pixel; mean ΔE 2000 vs the observer over the spheres)",
        fontsize="small",
    )
    fig.tight_layout()
    common.save_figure(fig, common.figure_path(out_dir, "camera_low_light"), dpi=90)
    return {
        "resolution": [width, height],
        "stops": list(stops),
        "mean_green_electrons": [float(green * 2.0**s) for s in stops],
        "delta_e_mean": de,
        "noise_free_delta_e_mean": mean_de(clean),
        "no_mosaic_delta_e_mean": mean_de(unmosaiced),
    }


# ---- run ------------------------------------------------------------------------------


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    method: str = "least-squares",
) -> dict:
    """Run parts (a) and (b), write CSV, JSON and figures into ``out_dir``; return numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cameras = list(SMALL_CAMERAS if small else camera_names())
    lights = list(SMALL_LIGHTS if small else LIGHTS)
    tasks = [(camera, tuple(lights), method) for camera in cameras]
    per_camera = common.run_sweep(camera_errors, tasks, workers, scheduler, progress, "cameras")
    rows = [row for camera_rows in per_camera for row in camera_rows]

    sensor = noise_sensor()
    photons = SMALL_PHOTONS if small else PHOTONS
    seeds = SMALL_SEEDS if small else SEEDS
    tasks = [(float(n), seeds) for n in photons]
    points = common.run_sweep(snr_task, tasks, workers, scheduler, progress, "exposures")
    mu_e = np.array([p[0] for p in points])
    measured = np.array([p[1] for p in points])
    analytic = analytic_snr(sensor, mu_e)
    row = low_light_row(out_dir, small)

    table = {
        f"{r['camera']} | {r['light']} | {r['matrix']}": {
            "mean": float(r["delta_e"].mean()),
            "max": float(r["delta_e"].max()),
            "worst_patch": int(np.argmax(r["delta_e"])) + 1,
        }
        for r in rows
    }
    worst = max(rows, key=lambda r: r["delta_e"].mean())
    summary = {
        "experiment": NAME,
        "setup": "ColorChecker (Ohta) 24 patches, camera white-balanced to the light then a "
        f"3x3 matrix ({method}) to XYZ, vs CIE 1931 XYZ adapted (CAT02) to D65; ΔE 2000 "
        f"against D65; curves on the {BASIS} basis, {GRID}",
        "method": method,
        "cameras": cameras,
        "lights": lights,
        "delta_e": table,
        "delta_e_per_patch": {
            f"{r['camera']} | {r['light']} | {r['matrix']}": r["delta_e"] for r in rows
        },
        "headline": {
            "label": f"worst mean ΔE00 ({worst['camera']}, {worst['light']}, {worst['matrix']})",
            "value": float(worst["delta_e"].mean()),
        },
        "snr": {
            "camera": NOISE_CAMERA,
            "exposure_s": EXPOSURE_S,
            "seeds": seeds,
            "patch_pixels": PATCH_PIXELS**2,
            "photons_per_pixel": photons,
            "green_electrons": mu_e,
            "measured": measured,
            "shot_limit": analytic["shot"],
            "read_floor": analytic["read_floor"],
            "analytic": analytic["model"],
            "measured_over_analytic": measured / analytic["model"],
        },
        "low_light_row": row,
    }
    common.write_csv(
        out_dir / "delta_e.csv",
        ["camera", "light", "matrix", "mean", "max", "worst_patch"],
        [[*k.split(" | "), v["mean"], v["max"], v["worst_patch"]] for k, v in table.items()],
    )
    snr_columns = (photons, mu_e, measured, analytic["model"], analytic["shot"])
    common.write_csv(
        out_dir / "snr.csv",
        ["photons", "green_electrons", "measured", "analytic", "shot_limit", "read_floor"],
        [list(values) for values in zip(*snr_columns, analytic["read_floor"], strict=True)],
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    delta_e_figure(common.figure_path(out_dir, "camera_delta_e"), rows, cameras, lights)
    snr_figure(common.figure_path(out_dir, "camera_snr"), photons, mu_e, measured, analytic, sensor)
    return summary


def report(summary: dict) -> None:
    """Print mean (max) ΔE per camera and light, both matrices, and the SNR check."""
    lights = summary["lights"]
    rows = []
    for camera in summary["cameras"]:
        row = [camera]
        for light in lights:
            for fitted in ("D65", "refit"):
                v = summary["delta_e"][f"{camera} | {light} | {fitted}"]
                row.append(f"{v['mean']:.2f} ({v['max']:.1f})")
        rows.append(row)
    header = ["camera"]
    for light in lights:
        header += [f"{light.removeprefix('cie:')} D65-M", f"{light.removeprefix('cie:')} refit"]
    common.print_table(header, rows)
    snr = summary["snr"]
    ratio = np.asarray(snr["measured_over_analytic"])
    print(
        f"SNR ({snr['camera']}, {snr['seeds']} seeds × {snr['patch_pixels'] // 2} green "
        f"pixels): measured / analytic {ratio.min():.3f} … {ratio.max():.3f} over "
        f"{snr['photons_per_pixel'][0]:g} … {snr['photons_per_pixel'][-1]:g} photons per pixel"
    )


def _options(parser) -> None:
    parser.add_argument(
        "--method",
        choices=FIT_METHODS,
        default="least-squares",
        help="colour matrix fit (default least-squares)",
    )


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(
        __doc__, NAME, run, report, argv, extra=_options, options=("method",)
    )


if __name__ == "__main__":
    sys.exit(main())

"""Experiment 6: photon budget of the shipped lights, and photons per camera pixel.

Part 1: for each light at 1 W (over 400–700 nm): photon flux, luminous flux and mean photon
energy (``spectral.light_budget``).

Part 2: a physically shaded scene (a grey Lambert floor with three ColorChecker spheres, lit
by an isotropic point light of ``--power-w`` watts at 1 m above the floor, shadows on), seen
straight down by an orthographic camera. With every pixel's spectral radiance L(λ)
(W·sr⁻¹·m⁻²·nm⁻¹), a camera pixel of solid angle Ω (``--pixel-sr``) behind an aperture of
area A (``--aperture-m2``) receives

    N = Σ_λ L(λ) · Ω · A · Δλ / (h c / λ)        photons per second,

and over an exposure t (``--exposure-s``) the shot-noise limited SNR is √(N t).
The defaults are a 4 µm pixel behind a 50 mm f/2.8 lens: Ω = (4 µm / 50 mm)² sr,
A = π (50 mm / 2.8 / 2)² m².

The budgets are microseconds of work and the scene is one render, so nothing here is worth
a parallel sweep: ``--workers`` and ``--scheduler`` are accepted for a uniform interface.

    .venv/bin/python scripts/exp_photon_budget.py [--out DIR] [--small] [--quiet]
        [--light NAME] [--power-w W] [--pixel-sr SR] [--aperture-m2 M2] [--exposure-s S]

Writes ``lights.csv``, ``photon_budget.json``, ``centre_row.csv`` (photons/s and SNR along
the image's middle row, through the point under the light) and ``photon_budget.png``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import experiment_common as common
import numpy as np

import spectral as sp

NAME = "photon_budget"
LIGHTS = (
    "cie:D65",
    "cie:A",
    "cie:F2",
    "cie:F7",
    "cie:F11",
    "cie:LED-B3",
    "blackbody:2856",
    "led:450",
    "led:530",
    "led:630",
    "mono:555",
)
PIXEL_SR = (4e-6 / 50e-3) ** 2  # 4 µm pixel, 50 mm focal length
APERTURE_M2 = math.pi * (50e-3 / 2.8 / 2) ** 2  # f/2.8
LIGHT_HEIGHT_M = 1.0
FLOOR_REFLECTANCE = 0.5
FIELD_M = 4.0  # width of the orthographic view, m


def budgets(lights=LIGHTS, power_w: float = 1.0) -> list[sp.LightBudget]:
    return [sp.light_budget(sp.resolve(name), power_w) for name in lights]


def floor_scene(light: str, power_w: float, resolution: int) -> sp.Scene:
    """A Lambert floor (z = 0, reflectance 0.5) with three spheres, a point light of
    ``power_w`` W at 1 m above the origin, physical flavour; an orthographic camera looking
    straight down whose centre pixel (odd ``resolution``) sees the floor under the light."""
    spheres = [
        ("red", "colorchecker:15", [1.0, 0.0, 0.3]),
        ("green", "colorchecker:14", [-0.5, 0.866, 0.3]),
        ("blue", "colorchecker:13", [-0.5, -0.866, 0.3]),
    ]
    return sp.scene_from_dict(
        {
            "settings": {"shading": "physical", "shadows": True},
            "camera": common.orthographic_camera(FIELD_M, (resolution, resolution)),
            "lights": [
                {
                    "kind": "point",
                    "spectrum": light,
                    "position": [0.0, 0.0, LIGHT_HEIGHT_M],
                    "power": power_w,
                }
            ],
            "materials": [
                {"name": "floor", "diffuse": f"constant:{FLOOR_REFLECTANCE}", "specular": 0.0},
                *(
                    {"name": n, "diffuse": s, "specular": 0.04, "exponent": 50}
                    for n, s, _ in spheres
                ),
            ],
            "objects": [
                {"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "floor"},
                *(
                    {"kind": "sphere", "center": c, "radius": 0.3, "material": n}
                    for n, _, c in spheres
                ),
            ],
        },
        f"<photon budget floor, {light} {power_w:g} W>",
    )


def photons_per_pixel(
    spectra: np.ndarray, grid: sp.WavelengthGrid, pixel_sr: float, aperture_m2: float
) -> np.ndarray:
    """N = Σ_λ L(λ)·Ω·A·Δλ / (h c / λ), photons/s per pixel, from radiance (H, W, Nλ)."""
    photon_radiance = sp.energy_to_photons(spectra, grid.wavelengths)  # photons/(s·sr·m²·nm)
    return photon_radiance.sum(axis=-1) * grid.step * pixel_sr * aperture_m2


def figure(
    path: Path, table: list[sp.LightBudget], result, n: np.ndarray, snr: np.ndarray, summary: dict
):
    """Bars of the lights at 1 W (from zero, so heights compare), the scene, and its photons
    per pixel and SNR maps, titled with the camera's Ω, A and t and the scene's light."""
    from matplotlib.colors import LogNorm

    plt = common.pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 9))
    names = [b.name for b in table]
    x = np.arange(len(table))
    panels = [
        ([b.photon_flux_per_s for b in table], "photon flux at 1 W (photons/s)"),
        ([b.luminous_flux_lm for b in table], "luminous flux at 1 W (lm)"),
        ([b.mean_photon_energy_ev for b in table], "mean photon energy (eV)"),
    ]
    for ax, (values, label) in zip(axes[0], panels, strict=True):
        ax.bar(x, values, color="tab:blue")
        ax.set_xticks(x, names, rotation=50, ha="right", fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
        ax.set_ylim(0, max(values) * 1.08)  # from zero: bar heights compare as ratios

    image = result.images["spectral"]
    peak = float(np.percentile(image[result.object_id >= 0].max(axis=-1), 99))
    preview = sp.to_display_srgb(image, result.space, exposure_ev=-math.log2(peak))
    axes[1, 0].imshow(preview)
    axes[1, 0].set_title("scene (spectral model, exposed to its 99th percentile)", fontsize=10)
    cam, scene = summary["camera"], summary["scene"]
    for ax, values, label in (
        (axes[1, 1], n, "photons / pixel / s"),
        (axes[1, 2], snr, f"shot-noise SNR √(N·t), t = {cam['exposure_s']:g} s"),
    ):
        positive = values[values > 0]
        cmap = plt.get_cmap("viridis").with_extremes(bad="black")
        im = ax.imshow(
            np.ma.masked_less_equal(values, 0),
            cmap=cmap,
            norm=LogNorm(vmin=max(positive.min(), positive.max() * 1e-3), vmax=positive.max()),
        )
        fig.colorbar(im, ax=ax, label=label, fraction=0.046)
        ax.set_title(label, fontsize=10)
    for ax in axes[1]:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(
        f"lights at 1 W over {summary['grid']}; scene: {scene['light']} {scene['power_w']:g} W "
        f"point light {scene['light_height_m']:g} m above a ρ = {scene['floor_reflectance']:g} "
        f"floor; camera: pixel solid angle Ω = {cam['pixel_sr']:.3g} sr, aperture "
        f"A = {cam['aperture_m2']:.3g} m², exposure t = {cam['exposure_s']:g} s",
        fontsize=10,
    )
    fig.tight_layout()
    common.save_figure(fig, path, dpi=70)


def run(
    out_dir: Path,
    small: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    *,
    light: str = "cie:D65",
    power_w: float = 1.0,
    pixel_sr: float = PIXEL_SR,
    aperture_m2: float = APERTURE_M2,
    exposure_s: float = 1.0,
) -> dict:
    """Light budgets and the per-pixel photon image; files into ``out_dir``; the numbers."""
    del workers, scheduler  # nothing to parallelise (see the module docstring)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    table = budgets()
    resolution = 33 if small else 201
    scene = floor_scene(light, power_w, resolution)
    result = sp.render(scene, ("spectral",), keep_spectra=True, progress=progress)
    n = photons_per_pixel(result.spectra.astype(np.float64), scene.grid, pixel_sr, aperture_m2)
    snr = np.sqrt(n * exposure_s)
    centre = resolution // 2
    summary = {
        "experiment": NAME,
        "grid": str(scene.grid),
        "lights_at_1w": {
            b.name: {
                "photon_flux_per_s": b.photon_flux_per_s,
                "luminous_flux_lm": b.luminous_flux_lm,
                "luminous_efficacy_lm_per_w": b.luminous_efficacy_lm_per_w,
                "mean_photon_energy_ev": b.mean_photon_energy_ev,
                "mean_photon_energy_j": b.mean_photon_energy_j,
            }
            for b in table
        },
        "camera": {
            "pixel_sr": pixel_sr,
            "aperture_m2": aperture_m2,
            "exposure_s": exposure_s,
            "resolution": [resolution, resolution],
        },
        "scene": {
            "light": light,
            "power_w": power_w,
            "light_height_m": LIGHT_HEIGHT_M,
            "floor_reflectance": FLOOR_REFLECTANCE,
        },
        "photons_per_pixel_per_s": {
            "centre": float(n[centre, centre]),
            "max": float(n.max()),
            "mean_over_objects": float(n[result.object_id >= 0].mean()),
        },
        "snr": {"centre": float(snr[centre, centre]), "max": float(snr.max())},
    }
    common.write_csv(
        out_dir / "lights.csv",
        ["light", "photon_flux_per_s", "luminous_flux_lm", "mean_photon_energy_ev"],
        [[b.name, b.photon_flux_per_s, b.luminous_flux_lm, b.mean_photon_energy_ev] for b in table],
    )
    x_m = ((np.arange(resolution) + 0.5) / resolution - 0.5) * FIELD_M  # pixel centres, world x
    common.write_csv(
        out_dir / "centre_row.csv",
        ["column", "x_m", "photons_per_s", "snr"],
        [[c, x_m[c], n[centre, c], snr[centre, c]] for c in range(resolution)],
    )
    common.write_json(out_dir / f"{NAME}.json", summary)
    figure(common.figure_path(out_dir, NAME), table, result, n, snr, summary)
    return summary


def options(parser) -> None:
    parser.add_argument("--light", default="cie:D65", help="the scene's light (default cie:D65)")
    parser.add_argument("--power-w", type=float, default=1.0, help="its power, W (default 1)")
    parser.add_argument(
        "--pixel-sr", type=float, default=PIXEL_SR, help=f"pixel solid angle, sr ({PIXEL_SR:.3g})"
    )
    parser.add_argument(
        "--aperture-m2", type=float, default=APERTURE_M2, help=f"aperture, m² ({APERTURE_M2:.3g})"
    )
    parser.add_argument("--exposure-s", type=float, default=1.0, help="exposure, s (default 1)")


def report(summary: dict) -> None:
    """Print the light budgets and the centre pixel's photon count and SNR."""
    rows = [
        [name, v["photon_flux_per_s"], v["luminous_flux_lm"], v["mean_photon_energy_ev"]]
        for name, v in summary["lights_at_1w"].items()
    ]
    common.print_table(["light (1 W)", "photons/s", "lm", "mean photon eV"], rows)
    p, s, cam = summary["photons_per_pixel_per_s"], summary["snr"], summary["camera"]
    print(
        f"{summary['scene']['light']} {summary['scene']['power_w']:g} W at 1 m over a "
        f"ρ = {FLOOR_REFLECTANCE} floor; pixel {cam['pixel_sr']:.3g} sr, aperture "
        f"{cam['aperture_m2']:.3g} m²: {p['centre']:.4g} photons/s at the centre pixel "
        f"(max {p['max']:.4g}); SNR over {cam['exposure_s']:g} s: {s['centre']:.4g}"
    )


def main(argv: list[str] | None = None) -> int:
    return common.experiment_main(
        __doc__,
        NAME,
        run,
        report,
        argv,
        extra=options,
        options=("light", "power_w", "pixel_sr", "aperture_m2", "exposure_s"),
    )


if __name__ == "__main__":
    sys.exit(main())

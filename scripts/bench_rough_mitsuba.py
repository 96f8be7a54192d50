"""Peer check: a rough gold sphere against Mitsuba 3's ``roughconductor``, region by region.

The scene: a gold sphere of radius 1 (GGX ``roughness = 0.2``, the shipped Au n + ik) seen
from 4 units by a perspective camera, under one directional CIE D65 light, against black
(no ambient light, no floor: every pixel is the sphere's single reflection of the light,
or black). Ours: the path integrator (its next-event estimation of the light is the
whole image; the sampled directions leave into black), ``--samples`` jittered camera
samples per pixel, the spectral model. Mitsuba 3 (``llvm_ad_spectral``, ``direct``
integrator: one emitter sample, no BSDF sample, which cannot reach a directional light;
box pixel filter): the same sphere, camera and light, ``roughconductor`` with
``distribution = "ggx"``, ``alpha = 0.2``, its ``eta`` and ``k`` the same n, k per band
(our grid's values, which Mitsuba interpolates linearly), the light's irradiance our
spectrum (W·m⁻²·nm⁻¹ on 400–700 nm, zero outside), rendered ``--seeds`` times with its own
seeds at ``--spp`` each, in XYZ.

Comparison: both images in XYZ, Mitsuba's on our scale by the factor between the two
normalisations (our Σȳ·Δλ over the grid against Mitsuba's ∫ȳ over 360–830 nm:
``bench_mitsuba.mitsuba_scale``), then by one more scale fitted by least squares on Y over
every lit pixel (what is left between the two CMF tables, our grid's sums and Mitsuba's
interpolation of our spectra). Regions of the sphere by the lobe: the cosine of the
pixel's normal with the half vector of the light and the view (n·h, from the camera ray's
own geometry at the pixel centre) in bands from the highlight's core to its tail, and the
rim (cos θo < 0.3) apart; silhouette pixels (the sphere's edge within the pixel) are left
out. Each region's mean X, Y, Z, ours against Mitsuba's mean over its seeds, with
Mitsuba's noise the standard error of its seeds' region means.

The one difference in the models: Mitsuba 3's ``roughconductor`` uses Smith's separable
masking–shadowing G₁(ωi)G₁(ωo), we (as pbrt-v4) the height-correlated
1/(1 + Λ(ωi) + Λ(ωo)), larger by the factor (1 + Λi + Λo + ΛiΛo)/(1 + Λi + Λo): at α = 0.2
1e-5 where light and view are high, 0.3–0.5 % towards the terminator and the rim. The
script prints that factor per region (over the region's pixel centres, weighted by
Mitsuba's Y), which multiplies Mitsuba's means (and their errors) before they are compared
(the fit above includes it, per pixel); a region agrees when each of X, Y, Z is within 3
standard errors or 0.3 %: Y agrees within the noise at the defaults, X and Z not quite
(our grid's sums against Mitsuba's continuous wavelengths, where gold's reflectance climbs
through the blue: up to 0.18 % in Z at 5 nm, 0.12 % with ``--step 1``).

Mitsuba is optional; where it cannot be imported by this interpreter (see
``bench_mitsuba.mitsuba_unavailable``: libLLVM 19), the script says so and exits 0. With
Mitsuba in another virtual environment, run this file with that interpreter and this
repository first on the path, e.g.

    PYTHONPATH=. /work/peers/bin/python scripts/bench_rough_mitsuba.py [--resolution WxH]
        [--samples N] [--spp N] [--seeds N] [--alpha A]
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import numpy as np

import spectral as sp

SCRIPTS = Path(__file__).resolve().parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import bench_mitsuba as peers  # noqa: E402  (Mitsuba's set-up: LLVM, variant, scale)

LIGHT_TOWARDS = (0.45, 0.55, 0.70)  # towards the light (normalised by the loader)
CAMERA = {"position": [0.0, 0.0, 4.0], "look_at": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
          "fov": 32.0}  # fmt: skip
LOBE_EDGES = (1.0, 0.995, 0.98, 0.95, 0.9, 0.8, 0.6, 0.0)
"""n·h bands of the regions, from the highlight's core (n·h near 1) to its tail."""
RIM = 0.3
"""Pixels with cos θo below this are the rim region, whatever their n·h."""
SIGMAS = 3.0
FLOOR = 3e-3


def scene_data(alpha: float, resolution: tuple[int, int], samples: int, step: float = 5) -> dict:
    """The scene's TOML-shaped data (see the module notes), on a 400–700 nm grid of
    ``step`` nm."""
    width, height = resolution
    return {
        "settings": {"shading": "physical", "integrator": "path", "max_depth": 2,
                     "grid": {"start": 400, "stop": 700, "step": step}},
        "camera": {**CAMERA, "resolution": [width, height], "samples": samples, "seed": 1},
        "lights": [{"kind": "directional", "spectrum": "cie:D65",
                    "direction": list(LIGHT_TOWARDS), "irradiance": 1000.0}],
        "materials": [{"name": "gold", "kind": "conductor", "ior": "Au", "roughness": alpha}],
        "objects": [{"kind": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0,
                     "material": "gold"}],
    }  # fmt: skip


def ours(scene: sp.Scene) -> tuple[float, np.ndarray]:
    """Our render on the compiled backend: (seconds, XYZ image (H, W, 3) of the spectral
    model), timed after a first tiny render (the kernels compiled, or loaded from numba's
    cache: the backend is set, as a tiny render would otherwise run on numpy)."""
    saved = os.environ.get("SPECTRAL_BACKEND")
    os.environ["SPECTRAL_BACKEND"] = "compiled"
    try:
        tiny = scene.camera.with_resolution(8, 8).with_samples(1)
        sp.render(scene, ("spectral",), camera=tiny, progress=False)
        t0 = time.perf_counter()
        result = sp.render(scene, ("spectral",), keep_spectra=True, progress=False)
        seconds = time.perf_counter() - t0
    finally:
        if saved is None:
            os.environ.pop("SPECTRAL_BACKEND")
        else:
            os.environ["SPECTRAL_BACKEND"] = saved
    return seconds, scene.projection().xyz(result.spectra)


def pixel_geometry(scene: sp.Scene) -> dict[str, np.ndarray]:
    """Per pixel centre: whether the camera ray hits the sphere with the whole pixel on it
    (its four corners' rays hit too), cos θo, n·h and the separable/correlated G ratio."""
    from spectral.renderer import microfacet as mf

    camera = scene.camera
    width, height = camera.resolution
    ys, xs = np.mgrid[0:height, 0:width]
    light = np.asarray(scene.lights[0].direction, dtype=float)
    alpha = scene.materials[0].roughness

    forward, right, up = camera.basis()
    half = math.tan(math.radians(camera.fov_deg) / 2.0)

    def hit(px, py):
        """The camera ray through image point (px, py) (pixels from the top-left corner)
        against the unit sphere: (hit, point, direction)."""
        x = (2.0 * px / width - 1.0).ravel()[:, None] * half * width / height
        y = (1.0 - 2.0 * py / height).ravel()[:, None] * half
        d = forward + x * right + y * up
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.broadcast_to(camera.position, d.shape)
        b = np.einsum("ij,ij->i", o, d)
        disc = b * b - (np.einsum("ij,ij->i", o, o) - 1.0)
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        return disc > 0, o + t[:, None] * d, d

    inside, p, d = hit(xs + 0.5, ys + 0.5)
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):  # the whole pixel on the sphere
        inside &= hit(xs + dx + 0.0, ys + dy + 0.0)[0]
    n = p / np.linalg.norm(p, axis=1, keepdims=True)
    wo = -d
    h = light + wo
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    cos_o = np.einsum("ij,ij->i", n, wo)
    n_h = np.einsum("ij,ij->i", n, h)
    # the two masking-shadowing forms in the normal's frame (isotropic: cosines suffice)
    cos_i = n @ light
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = [mf.smith_lambda(np.stack([np.sqrt(np.maximum(0, 1 - c * c)), 0 * c, c], -1),
                               alpha, alpha) for c in (cos_i, cos_o)]  # fmt: skip
        ratio = (1 + lam[0] + lam[1] + lam[0] * lam[1]) / (1 + lam[0] + lam[1])
    lit = inside & (cos_i > 0) & (cos_o > 0)
    shape = (height, width)
    return {"inside": lit.reshape(shape), "cos_o": cos_o.reshape(shape),
            "n_h": n_h.reshape(shape), "g_ratio": ratio.reshape(shape)}  # fmt: skip


def regions(geometry: dict[str, np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """(label, mask) of each region (see the module notes); empty ones left out."""
    inside, cos_o, n_h = geometry["inside"], geometry["cos_o"], geometry["n_h"]
    out = []
    body = inside & (cos_o >= RIM)
    for hi, lo in itertools.pairwise(LOBE_EDGES):
        mask = body & (n_h <= hi) & (n_h > lo)
        if mask.any():
            out.append((f"n·h {lo:.3f}–{hi:.3f}", mask))
    rim = inside & (cos_o < RIM)
    if rim.any():
        out.append((f"rim (cos θo < {RIM})", rim))
    return out


def mitsuba_dict(mi, scene: sp.Scene, data: dict, spp: int) -> dict:
    """Mitsuba's ``load_dict`` description of the scene (see the module notes)."""
    transform = mi.ScalarTransform4f
    wavelengths = scene.grid.wavelengths

    def spectrum(values) -> dict:
        pairs = zip(wavelengths, values, strict=True)
        return {"type": "spectrum", "value": [(float(w), float(v)) for w, v in pairs]}

    camera = data["camera"]
    width, height = camera["resolution"]
    (light,) = scene.lights
    material = scene.materials[0]
    n, k = material.ior.nk(wavelengths)
    return {
        "type": "scene",
        "integrator": peers.INTEGRATORS["direct"],
        "sensor": {
            "type": "perspective",
            "fov": float(camera["fov"]),
            "fov_axis": "y",
            "to_world": transform().look_at(
                origin=camera["position"], target=camera["look_at"], up=camera["up"]
            ),
            "film": {
                "type": "hdrfilm",
                "width": width,
                "height": height,
                "rfilter": {"type": "box"},
                "pixel_format": "xyz",
            },
            "sampler": {"type": "independent", "sample_count": spp},
        },
        "light": {
            "type": "directional",
            "direction": (-np.asarray(light.direction)).tolist(),  # the way light travels
            "irradiance": spectrum(light.spectrum.values),
        },
        "ball": {
            "type": "sphere",
            "center": [0.0, 0.0, 0.0],
            "radius": 1.0,
            "bsdf": {
                "type": "roughconductor",
                "distribution": "ggx",
                "alpha": float(material.roughness),
                "eta": spectrum(n),
                "k": spectrum(k),
            },
        },
    }


def mitsuba_renders(scene: sp.Scene, data: dict, spp: int, seeds: int):
    """(seconds per render, XYZ images (seeds, H, W, 3) on our scale, the scale)."""
    mi = peers.import_mitsuba()
    scale = peers.mitsuba_scale(mi, scene)
    peer = mi.load_dict(mitsuba_dict(mi, scene, data, spp))
    np.asarray(mi.render(peer, spp=spp, seed=1000))  # compile (or load the kernel) first
    images, seconds = [], math.inf
    for seed in range(seeds):
        t0 = time.perf_counter()
        image = np.asarray(mi.render(peer, spp=spp, seed=seed), dtype=np.float64)[..., :3]
        seconds = min(seconds, time.perf_counter() - t0)
        images.append(image * scale)
    return seconds, np.stack(images), scale


def compare(ours_xyz, peer_xyz, geometry) -> tuple[list[dict], float]:
    """Each region's means and verdict (see the module notes), and the one fitted scale."""
    inside = geometry["inside"]
    g_pixel = geometry["g_ratio"]
    # the one scale: least squares of our Y on Mitsuba's times the G factor, every lit pixel
    y_ours = ours_xyz[inside, 1]
    y_peer = peer_xyz.mean(axis=0)[inside, 1] * g_pixel[inside]
    fitted = float(y_ours @ y_peer / (y_peer @ y_peer))
    rows = []
    for label, mask in regions(geometry):
        mine = ours_xyz[mask].mean(axis=0)
        per_seed = peer_xyz[:, mask].mean(axis=1)  # (seeds, 3)
        theirs = per_seed.mean(axis=0)
        error = per_seed.std(axis=0, ddof=1) / math.sqrt(len(per_seed))
        # the G ratio over the region, weighted by the light Mitsuba sees at each pixel
        weight = peer_xyz.mean(axis=0)[mask, 1]
        g = float(g_pixel[mask] @ weight / weight.sum())
        want = fitted * g * theirs
        off = np.abs(mine - want)
        sigma = off / (fitted * g * error)
        ok = bool(np.all((sigma <= SIGMAS) | (off <= FLOOR * np.abs(want))))
        rows.append({"label": label, "pixels": int(mask.sum()), "ours": mine,
                     "mitsuba": theirs, "error": error, "g_ratio": g, "sigma": sigma,
                     "residual": mine / want, "ok": ok})  # fmt: skip
    return rows, fitted


def resolution(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, found {text!r}") from None
    if width < 8 or height < 8:
        raise argparse.ArgumentTypeError(f"expected at least 8x8 pixels, found {text!r}")
    return width, height


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=resolution, default=(160, 160), metavar="WxH")
    parser.add_argument("--samples", type=int, default=64, metavar="N",
                        help="our camera samples per pixel (default 64)")  # fmt: skip
    parser.add_argument("--spp", type=int, default=256, metavar="N",
                        help="Mitsuba's samples per pixel per render (default 256)")  # fmt: skip
    parser.add_argument("--seeds", type=int, default=4, metavar="N",
                        help="Mitsuba renders, each its own seed (default 4)")  # fmt: skip
    parser.add_argument("--alpha", type=float, default=0.2, help="GGX α (default 0.2)")
    parser.add_argument("--step", type=float, default=5.0, metavar="NM",
                        help="our grid's step, 400–700 nm (default 5)")  # fmt: skip
    args = parser.parse_args(argv)
    data = scene_data(args.alpha, args.resolution, args.samples, args.step)
    scene = sp.scene_from_dict(data, "rough gold sphere")
    seconds, ours_xyz = ours(scene)
    width, height = args.resolution
    print(f"rough gold sphere, α = {args.alpha:g}, {width}×{height}, {time.strftime('%Y-%m-%d')}, "
          f"{os.cpu_count()} cores, load {peers.load()}")  # fmt: skip
    print(f"ours: path integrator, {args.samples} samples per pixel, {args.step:g} nm grid, "
          f"{seconds:.2f} s")  # fmt: skip
    why = peers.mitsuba_unavailable()
    if why is not None:
        print(why)
        print("Mitsuba 3 rough-conductor check skipped.")
        return 0
    import mitsuba

    peer_seconds, peer_xyz, scale = mitsuba_renders(scene, data, args.spp, args.seeds)
    print(f"Mitsuba {mitsuba.__version__} ({peers.VARIANT}, direct, roughconductor ggx): "
          f"{args.seeds} renders × {args.spp} spp, {peer_seconds:.2f} s each")  # fmt: skip
    geometry = pixel_geometry(scene)
    rows, fitted = compare(ours_xyz, peer_xyz, geometry)
    print(f"scale of Mitsuba's XYZ to ours: {scale:.6g} (the normalisations'); the one scale "
          f"fitted on Y (with the G factor): × {fitted:.5f}")  # fmt: skip
    print(f"{'region':<22}{'pixels':>7}  {'Y ours':>9} {'Y Mitsuba':>9} {'± σ':>8} "
          f"{'ours/Mitsuba X, Y, Z':>22} {'G ratio':>8} {'after G, scale':>22} "
          f"{'|off|/σ':>14}")  # fmt: skip
    for row in rows:
        ratio = row["ours"] / row["mitsuba"]
        print(f"{row['label']:<22}{row['pixels']:>7}  {row['ours'][1]:>9.5g} "
              f"{row['mitsuba'][1]:>9.5g} {row['error'][1]:>8.2g} "
              f"{' '.join(f'{r:.4f}' for r in ratio):>22} {row['g_ratio']:>8.5f} "
              f"{' '.join(f'{r:.4f}' for r in row['residual']):>22} "
              f"{' '.join(f'{v:.1f}' for v in row['sigma']):>14}"
              f"{'' if row['ok'] else '  NO'}")  # fmt: skip
    agree = all(row["ok"] for row in rows)
    worst = max(float(np.abs(row["residual"] - 1).max()) for row in rows)
    print(f"after the one scale and the G factor, every region's X, Y, Z within {SIGMAS:g} σ "
          f"of Mitsuba's noise or {FLOOR:.2%}: {'yes' if agree else 'NO'} (largest "
          f"difference {worst:.3%})")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

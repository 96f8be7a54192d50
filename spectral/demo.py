"""The demo: the 24 ColorChecker patches as shaded spheres of vertices, under three
illuminants, with both models, and how far apart the models are."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .compare import DeltaEStats
from .library import colorchecker_names
from .observer import colour_space, delta_e
from .scene import scene_from_dict
from .shading import SurfacePoints, geometric_factors, shade
from .vertices import write_vertices

DEMO_ILLUMINANTS = ("cie:D65", "cie:A", "cie:F11")


def fibonacci_sphere(count: int) -> NDArray[np.float64]:
    """``count`` nearly uniform unit vectors (the golden-angle spiral), shape (count, 3)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(1.0 - z * z)
    phi = np.pi * (3.0 - np.sqrt(5.0)) * i
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def patch_spheres(vertices_per_patch: int) -> SurfacePoints:
    """24 unit spheres on a 6 × 4 grid (patch 1 top left), one material per sphere."""
    normals = fibonacci_sphere(vertices_per_patch)
    centres = np.array([[2.5 * (k % 6), -2.5 * (k // 6), 0.0] for k in range(24)])
    positions = (centres[:, None, :] + normals[None]).reshape(-1, 3)
    material = np.repeat(np.arange(24), vertices_per_patch)
    return SurfacePoints(positions, np.tile(normals, (24, 1)), material)


def demo_scene(illuminant: str) -> object:
    materials = [
        {"name": n, "diffuse": f"colorchecker:{i + 1}", "specular": 0.1, "exponent": 30}
        for i, n in enumerate(colorchecker_names())
    ]
    lights = [
        {"kind": "directional", "spectrum": illuminant, "direction": [1.0, 1.0, 2.0]},
        {"kind": "ambient", "spectrum": illuminant, "intensity": 0.1},
    ]
    return scene_from_dict({"lights": lights, "materials": materials}, f"<demo {illuminant}>")


def vertex_demo(out_dir: Path | None = None, vertices_per_patch: int = 2000) -> dict:
    """Shade the patch spheres under each demo illuminant with both models; print and
    return per-illuminant ΔE 2000 statistics (and the worst patch)."""
    points = patch_spheres(vertices_per_patch)
    names = colorchecker_names()
    results = {}
    print(
        f"ColorChecker spheres: 24 × {vertices_per_patch} vertices, one directional light "
        "+ ambient, classic Phong, linear sRGB"
    )
    print(f"{'illuminant':<10} {'mean ΔE00':>9} {'p95':>7} {'max':>7}  worst patch")
    for illuminant in DEMO_ILLUMINANTS:
        scene = demo_scene(illuminant)
        projection = scene.projection()
        factors = geometric_factors(points, scene)
        spectral = shade(points, scene, "spectral", projection=projection, factors=factors)
        rgb = shade(points, scene, "rgb", projection=projection, factors=factors)
        de = delta_e(spectral, rgb, projection.space)
        stats = DeltaEStats.of(de)
        per_patch = np.array([de[points.material == k].mean() for k in range(24)])
        worst = int(per_patch.argmax())
        print(
            f"{illuminant:<10} {stats.mean:9.3f} {stats.p95:7.3f} {stats.max:7.3f}  "
            f"{worst + 1} {names[worst]} (mean {per_patch[worst]:.2f})"
        )
        results[illuminant] = {"stats": stats, "per_patch": per_patch}
        if out_dir is not None:
            out_dir.mkdir(parents=True, exist_ok=True)
            stem = illuminant.replace(":", "_")
            encode = colour_space("srgb").encode
            for model, colours in (("spectral", spectral), ("rgb", rgb)):
                write_vertices(
                    out_dir / f"{stem}.{model}.ply",
                    points.position,
                    encode(np.clip(colours, 0, None)),
                    {"delta_e2000": de},
                    eight_bit=True,
                )
    if out_dir is not None:
        print(f"shaded vertices (8-bit sRGB PLY with a delta_e2000 property) in {out_dir}")
    return results

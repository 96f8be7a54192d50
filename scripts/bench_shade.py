"""Benchmark of vertex shading: the RGB model, the spectral model's exact fast path and its
per-wavelength reference path, for 1 million vertices and 2 lights at 5 nm and at 1 nm, all
measured in one run; then the whole ``spectral shade`` command on a 1-million-vertex text file.

Uses only the public API (SurfacePoints, geometric_factors, shade). The geometric factors do
not depend on the model, so they are timed once per grid and reported separately; each
model's time is reported without them ("shade") and with them ("total").

Floors: fast spectral <= 1.5 x the RGB model; the whole command < 10 s.

    .venv/bin/python scripts/bench_shade.py [--vertices N] [--repeat R] [--keep DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

from spectral import (
    SurfacePoints,
    default_scene,
    geometric_factors,
    read_vertices,
    scene_from_dict,
    shade,
    write_vertices,
)

FAST_FLOOR = 1.5
COMMAND_FLOOR_S = 10.0


def bench_scene(grid: str):
    return scene_from_dict(
        {
            "settings": {"grid": grid},
            "lights": [
                {"kind": "directional", "spectrum": "cie:D65", "direction": [1, 1, 2]},
                {
                    "kind": "point",
                    "spectrum": "cie:A",
                    "position": [2, -1, 3],
                    "attenuation": [1, 0.1, 0.01],
                },
            ],
            "materials": [
                {"name": "red", "diffuse": "colorchecker:red", "specular": 0.2, "exponent": 20}
            ],
        },
        f"<bench {grid}>",
    )


def best(fn, repeat: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return min(times), result


def random_points(n: int, seed: int = 0) -> SurfacePoints:
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return SurfacePoints(rng.uniform(-1, 1, (n, 3)), normals, np.zeros(n, dtype=np.intp))


def bench_models(n: int, repeat: int) -> bool:
    points = random_points(n)
    ok = True
    print(f"{n:,} vertices, 2 lights (directional D65 + point A), 1 material; best of {repeat}")
    print(f"{'grid':>9} {'path':<22} {'shade s':>8} {'total s':>8} {'÷ rgb':>7}")
    for grid in ("400:700:5", "400:700:1"):
        scene = bench_scene(grid)
        projection = scene.projection()
        shade(random_points(1000), scene, projection=projection)  # warm caches
        t_factors, factors = best(lambda s=scene: geometric_factors(points, s), repeat)
        rows = {}
        results = {}
        for label, model, path in (
            ("rgb model", "rgb", "fast"),
            ("spectral fast", "spectral", "fast"),
            ("spectral per-λ", "spectral", "reference"),
        ):
            t, out = best(
                lambda m=model, p=path, s=scene, j=projection, f=factors: shade(
                    points, s, m, p, j, f
                ),
                repeat if path == "fast" else max(1, repeat // 2),
            )
            rows[label] = t
            results[label] = out
        print(f"{grid:>9} {'geometric factors':<22} {t_factors:8.3f}")
        for label, t in rows.items():
            ratio = (t + t_factors) / (rows["rgb model"] + t_factors)
            print(f"{'':>9} {label:<22} {t:8.3f} {t + t_factors:8.3f} {ratio:7.2f}")
        fast_ratio = rows["spectral fast"] / rows["rgb model"]
        total_ratio = (rows["spectral fast"] + t_factors) / (rows["rgb model"] + t_factors)
        ref_ratio = rows["spectral per-λ"] / rows["spectral fast"]
        diff = np.abs(results["spectral fast"] - results["spectral per-λ"]).max()
        print(
            f"{'':>9} fast/rgb {fast_ratio:.2f} (shade only), {total_ratio:.2f} (with factors); "
            f"per-λ/fast {ref_ratio:.1f}; max |fast - per-λ| = {diff:.1e}"
        )
        if total_ratio > FAST_FLOOR:
            ok = False
            print(f"{'':>9} FAIL: fast spectral is over {FAST_FLOOR} x the RGB model")
    return ok


def bench_command(n: int, keep: Path | None) -> bool:
    folder = Path(tempfile.mkdtemp(prefix="bench_shade.")) if keep is None else keep
    folder.mkdir(parents=True, exist_ok=True)
    points = random_points(n, seed=1)
    vertices = folder / "vertices.txt"
    table = np.hstack([points.position, points.normal])
    t0 = time.perf_counter()
    np.savetxt(vertices, table, fmt="%.6f", header="x y z nx ny nz")
    print(
        f"\nwrote {n:,} vertices to {vertices} ({vertices.stat().st_size / 1e6:.0f} MB) "
        f"in {time.perf_counter() - t0:.1f} s"
    )
    ok = True
    env = dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    for extra in ([], ["--compare"]):
        out = folder / "shaded.txt"
        cmd = [sys.executable, "-m", "spectral", "shade", str(vertices), "--out", str(out), *extra]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, env=env)
        elapsed = time.perf_counter() - t0
        if done.returncode != 0:
            print(done.stderr)
            return False
        label = "spectral shade " + " ".join(["VERTICES", "--out", "OUT.txt", *extra])
        verdict = "ok" if elapsed < COMMAND_FLOOR_S else "OVER the floor"
        print(f"{label:<46} {elapsed:6.2f} s  ({verdict}, floor {COMMAND_FLOOR_S:g} s)")
        if not extra and elapsed >= COMMAND_FLOOR_S:
            ok = False
    # where the command's time goes, stage by stage, in this process
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import spectral.cli, spectral.colour_science"], env=env)
    t_import = time.perf_counter() - t0
    t_read, (positions, normals) = best(lambda: read_vertices(vertices), 1)
    scene = default_scene()  # what the command shades with when no --scene is given
    pts = SurfacePoints(positions, normals, np.zeros(len(normals), dtype=np.intp))
    t_shade, colours = best(lambda: shade(pts, scene), 1)
    t_write, _ = best(lambda: write_vertices(folder / "stage.txt", positions, colours), 1)
    print(
        f"stages: start-up + imports {t_import:.2f} s, read {t_read:.2f} s, "
        f"shade {t_shade:.2f} s, write {t_write:.2f} s"
    )
    if keep is None:
        for p in folder.iterdir():
            p.unlink()
        folder.rmdir()
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vertices", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--keep", type=Path, help="keep the vertex files in this folder")
    args = parser.parse_args()
    print(f"numpy {np.__version__}, {os.cpu_count()} CPUs")
    ok = bench_models(args.vertices, args.repeat)
    ok = bench_command(args.vertices, args.keep) and ok
    print("\nall floors met" if ok else "\nsome floor NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

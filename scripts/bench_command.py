"""Whole-command benchmark: a 1080p ColorChecker render as a user runs it, against Mitsuba 3.

Each figure is one child process, from its start to its exit (Python's start-up, imports,
scene loading, the kernels loaded from their cache, the render, the EXR written), reaped
with ``os.wait4`` for its CPU seconds and peak RSS; the commands run in interleaved rounds
(ours, then each Mitsuba variant, ``--repeat`` times) and the best of each is kept, so a
load change hits all of them alike. One untimed round first fills every cache (our kernel
and table caches, Dr.Jit's kernel cache).

- ours: ``spectral render colorchecker --resolution 1920x1080 --model spectral --out
  x.exr --quiet``: the direct integrator's exact spectral frame, one RGB EXR;
- Mitsuba 3 (``llvm_ad_rgb`` at 1 spp, and ``llvm_ad_spectral`` at 16 spp, the count at
  which its best sampler lands within ΔE 0.5 of our frame, bench_mitsuba.py): a script
  that imports mitsuba, loads the like-for-like scene of ``scripts/bench_mitsuba.py`` (the
  same spheres, floor, camera, light and spectra; diffuse only, so it does a little less
  than ours) from a JSON file written beforehand, renders and writes the EXR.

Floor (issue: start-up): ours at most Mitsuba RGB's whole-command wall time.

    .venv/bin/python scripts/bench_command.py [--repeat N] [--resolution WxH]

Mitsuba is optional (``pip install '.[peers]'``, Debian's ``libllvm19``); without it only
our command is timed.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import bench_mitsuba as peer
import numpy as np

# The Mitsuba command: argv = scene JSON, variant, spp, output EXR.
MITSUBA_COMMAND = r"""
import json, sys
import mitsuba as mi
path, variant, spp, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
mi.set_variant(variant)
mi.set_log_level(mi.LogLevel.Error)

def build(node):
    if isinstance(node, dict):
        if "matrix" in node and len(node) == 1:
            return mi.ScalarTransform4f(node["matrix"])
        return {key: build(value) for key, value in node.items()}
    if isinstance(node, list):
        return [build(value) for value in node]
    return node

with open(path) as stream:
    description = build(json.load(stream))
if variant.endswith("_rgb"):
    description["sensor"]["film"]["pixel_format"] = "rgb"
image = mi.render(mi.load_dict(description), spp=spp)
mi.util.write_bitmap(out, image)
"""


def child(argv: list[str], env: dict[str, str], cwd: Path | None = None) -> dict[str, float]:
    """Run one command to its end: wall and CPU seconds, peak RSS (``rss_kib``: KiB, the
    unit of ``ru_maxrss``), the child's own rusage (``os.wait4``, not its children's)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, cwd=cwd
    )
    err = proc.stderr.read()
    proc.stderr.close()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        sys.stderr.write(err.decode(errors="replace")[-3000:])
        raise SystemExit(f"failed: {' '.join(argv)}")
    return {"wall": wall, "cpu": usage.ru_utime + usage.ru_stime, "rss_kib": usage.ru_maxrss}


def compile_bytecode() -> None:
    """Bring the package's bytecode up to date, as pip does when it installs it: a source
    tree run with ``PYTHONDONTWRITEBYTECODE`` set (as on the project's machines), or not
    run since an edit, compiles its changed modules again in every child (20 modules of a
    1080p render: 0.08 s)."""
    import compileall

    import spectral

    compileall.compile_dir(Path(spectral.__file__).parent, quiet=1)


def interleaved_rounds(
    commands: dict[str, list[str]], env: dict[str, str], repeat: int, cwd: Path | None = None
) -> dict[str, list[dict[str, float]]]:
    """Each command's :func:`child` figures over ``repeat`` rounds that run every command
    in turn (a load change hits all of them alike), after one round that fills every cache
    (kernel and table caches, Dr.Jit's, the package's bytecode) and is not measured."""
    compile_bytecode()
    for argv in commands.values():
        child(argv, env, cwd)
    runs: dict[str, list[dict[str, float]]] = {label: [] for label in commands}
    for _ in range(repeat):
        for label, argv in commands.items():
            runs[label].append(child(argv, env, cwd))
    return runs


def to_json(node):
    """The ``load_dict`` description with transforms as their 4x4 matrices."""
    if isinstance(node, dict):
        return {key: to_json(value) for key, value in node.items()}
    if isinstance(node, list | tuple):
        return [to_json(value) for value in node]
    if hasattr(node, "matrix"):
        return {"matrix": np.asarray(node.matrix, dtype=float).tolist()}
    if isinstance(node, np.generic):
        return node.item()
    return node


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, metavar="N", help="best of N")
    parser.add_argument("--resolution", default="1920x1080", metavar="WxH")
    parser.add_argument("--spectral-spp", type=int, default=16, metavar="N")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    env = dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1", PYTHONWARNINGS="ignore")
    print(
        f"whole-command benchmark, {time.strftime('%Y-%m-%d')}: {platform.machine()}, "
        f"{os.cpu_count()} CPUs, load average {peer.load()}; best of {args.repeat} "
        "interleaved rounds"
    )
    with tempfile.TemporaryDirectory(prefix="bench_command.") as folder:
        out = Path(folder)
        commands = {
            "spectral render (direct, exact spectral frame)": [
                sys.executable, "-m", "spectral", "render", "colorchecker", "--resolution",
                args.resolution, "--model", "spectral", "--out", str(out / "ours.exr"),
                "--quiet",
            ],
        }  # fmt: skip
        why_not = peer.mitsuba_unavailable()
        if why_not:
            print(f"Mitsuba: {why_not}; timing ours alone")
        else:
            mi = peer.import_mitsuba()
            scene, data = peer.bench_scene()
            description = peer.mitsuba_scene(mi, scene, data, (width, height), "independent", 1)
            scene_file = out / "scene.json"
            scene_file.write_text(json.dumps(to_json(description)))
            env[peer.LLVM_ENV] = os.environ[peer.LLVM_ENV]
            for variant, spp in (("llvm_ad_rgb", 1), ("llvm_ad_spectral", args.spectral_spp)):
                commands[f"Mitsuba {mi.__version__} {variant}, {spp} spp"] = [
                    sys.executable, "-c", MITSUBA_COMMAND, str(scene_file), variant, str(spp),
                    str(out / f"{variant}.exr"),
                ]  # fmt: skip
        runs = interleaved_rounds(commands, env, args.repeat)
    best = {label: {k: min(r[k] for r in rs) for k in rs[0]} for label, rs in runs.items()}
    for r in best.values():
        r["rss"] = r["rss_kib"] / 1e3  # MB
    print(f"\n{'command (whole process)':<50} {'wall s':>7} {'CPU s':>7} {'peak RSS':>9}")
    for label, r in best.items():
        print(f"{label:<50} {r['wall']:7.2f} {r['cpu']:7.2f} {r['rss']:6.0f} MB")
    ours = best[next(iter(best))]
    for label, r in list(best.items())[1:]:
        verdict = ""
        if "_rgb" in label:
            verdict = (
                "  (floor: at most 1: met)" if ours["wall"] <= r["wall"] else "  (floor: NOT met)"
            )
        print(
            f"ours / {label}: wall {ours['wall'] / r['wall']:.2f} x, CPU "
            f"{ours['cpu'] / r['cpu']:.2f} x, peak RSS {ours['rss'] / r['rss']:.2f} x{verdict}"
        )
    print(f"load average at the end {peer.load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Peak-memory benchmark: whole commands' peak RSS against Mitsuba 3 on the same scenes.

Each figure is one child process from its start to its exit, reaped with ``os.wait4`` for
its peak RSS (``ru_maxrss``, MiB) and wall seconds; the warm commands run in interleaved
rounds (ours, then Mitsuba's, ``--repeat`` times) after one untimed round that fills every
cache, and the lowest and highest peak of each are printed. Measured, in one run:

(a) a warm path render: ``spectral render cornell_box --resolution 256x256 --samples 64``
    (the path integrator, both kernels and tables from their caches) against Mitsuba 3
    (``llvm_ad_spectral``, ``path``, ``max_depth`` ours + 1, 64 spp, the same OBJ meshes
    and spectra: bench_path.py's ``mitsuba_dict``) with its Dr.Jit kernel cache filled;
    floor: ours at most 1.5 × Mitsuba's;
(b) the same two commands in a process that compiles: ours with an empty
    ``NUMBA_CACHE_DIR`` (a new temporary folder, as ``bench_startup.py --compile`` makes
    it; the colour tables stay cached), Mitsuba with an empty Dr.Jit cache (``HOME`` a new
    temporary folder: the cache is ``$HOME/.drjit``); one run each; floor: ours at most
    2 × Mitsuba's first compile (the ratio to Mitsuba's warm render is printed too);
(c) the 1080p direct render: ``spectral render colorchecker --resolution 1920x1080
    --model spectral`` against Mitsuba's like-for-like diffuse scene of bench_mitsuba.py
    (``llvm_ad_rgb`` at 1 spp, ``llvm_ad_spectral`` at 16 spp: its ΔE 0.5 against our
    frame; bench_command.py's commands); floor: ours at most Mitsuba's (spectral).

Mitsuba runs on ``--peer-python`` (default: this interpreter), which must import mitsuba
(``pip install '.[peers]'``) and find libLLVM 19 (bench_mitsuba.py); the scenes are built
there once and handed to the timed children as JSON, so the timed Mitsuba children import
mitsuba alone. Without Mitsuba (or with ``SPECTRAL_BENCH_NO_MITSUBA=1``) only ours are
measured.

    .venv/bin/python scripts/bench_memory.py [--repeat N] [--peer-python PATH] [--skip-compile]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parent
ROOT = SCRIPTS.parent
if str(SCRIPTS) not in sys.path:
    sys.path.insert(0, str(SCRIPTS))

import bench_command  # noqa: E402  (the child's figures, the rounds, Mitsuba's command)
import bench_mitsuba as peer  # noqa: E402  (libLLVM's look-up, the load average)
from bench_command import MITSUBA_COMMAND  # noqa: E402  (load a JSON scene, render, write)

WARM_FLOOR = 1.5
"""A warm path render's peak RSS at most this many times Mitsuba's."""
COMPILE_FLOOR = 2.0
"""A compiling path render's peak RSS at most this many times Mitsuba's first compile."""
DIRECT_FLOOR = 1.0
"""The 1080p direct render's peak RSS at most Mitsuba's (spectral mode)."""
CORNELL_SPP = 64
DIRECT_SPECTRAL_SPP = 16  # Mitsuba spectral's spp to ΔE 0.5 against our frame (bench_mitsuba)

# Run on the peer's interpreter (scripts and the repository on its path): writes the two
# scenes' load_dict descriptions as JSON, transforms as their 4x4 matrices.
PREPARE = r"""
import json, sys
from pathlib import Path
import bench_command, bench_mitsuba, bench_path
folder = Path(sys.argv[1])
mi = bench_mitsuba.import_mitsuba()
scene, data = bench_path.cornell((256, 256), 8)
box = bench_path.mitsuba_dict(mi, scene, data, int(sys.argv[2]), 5)
(folder / "cornell.json").write_text(json.dumps(bench_command.to_json(box)))
scene, data = bench_mitsuba.bench_scene()
frame = bench_mitsuba.mitsuba_scene(mi, scene, data, (1920, 1080), "independent", 1)
(folder / "colorchecker.json").write_text(json.dumps(bench_command.to_json(frame)))
print(mi.__version__)
"""


def in_mib(figures: dict[str, float]) -> dict[str, float]:
    """:func:`bench_command.child`'s figures as this benchmark prints them: wall seconds,
    peak RSS (``rss``) in MiB."""
    return {"wall": figures["wall"], "rss": figures["rss_kib"] / 1024}


def child(argv: list[str], env: dict[str, str]) -> dict[str, float]:
    """One command to its end, run in the repository (:func:`in_mib`)."""
    return in_mib(bench_command.child(argv, env, ROOT))


def prepare_mitsuba(python: str, folder: Path, env: dict[str, str]) -> str:
    """The Mitsuba version after writing both scenes' JSON into ``folder``; raises
    RuntimeError saying why Mitsuba cannot run."""
    if os.environ.get(peer.ABSENT_ENV) == "1":
        raise RuntimeError(f"{peer.ABSENT_ENV}=1")
    if peer.find_libllvm() is None:
        raise RuntimeError("no libLLVM 19 found (bench_mitsuba.py)")
    env[peer.LLVM_ENV] = peer.find_libllvm()
    path = os.pathsep.join([str(SCRIPTS), str(ROOT)])
    done = subprocess.run(
        [python, "-c", PREPARE, str(folder), str(CORNELL_SPP)], capture_output=True,
        text=True, env=dict(env, PYTHONPATH=path), cwd=ROOT, check=False,
    )  # fmt: skip
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines() or [f"exit status {done.returncode}"]
        raise RuntimeError(f"{python} cannot build the Mitsuba scenes: {lines[-1]}")
    return done.stdout.split()[-1]


def spread(runs: list[dict[str, float]]) -> str:
    """'lo–hi MiB' of the runs' peaks (one figure for one run)."""
    lo, hi = min(r["rss"] for r in runs), max(r["rss"] for r in runs)
    return f"{lo:.0f} MiB" if round(lo) == round(hi) else f"{lo:.0f}–{hi:.0f} MiB"


def verdict(ours: float, theirs: float, floor: float) -> str:
    ratio = ours / theirs
    met = "met" if ratio <= floor else f"NOT met, {ours - floor * theirs:.0f} MiB over"
    return f"{ratio:.2f} × (floor {floor:g} ×: {met})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, metavar="N", help="warm rounds")
    parser.add_argument("--peer-python", default=sys.executable, metavar="PATH",
                        help="an interpreter that imports mitsuba")  # fmt: skip
    parser.add_argument("--skip-compile", action="store_true", help="leave (b) out")
    args = parser.parse_args(argv)
    env = dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1", PYTHONWARNINGS="ignore")
    env.pop("PYTHONPATH", None)  # ours: the checkout's package, from the working folder
    print(
        f"peak-memory benchmark, {time.strftime('%Y-%m-%d %H:%M')}: {platform.machine()}, "
        f"{os.cpu_count()} CPUs ({platform.processor() or platform.platform()}), load "
        f"average {peer.load()}; warm: {args.repeat} interleaved rounds after a filling one"
    )
    with tempfile.TemporaryDirectory(prefix="bench_memory.") as tmp:
        folder = Path(tmp)
        spectral = [sys.executable, "-m", "spectral", "render", "--quiet"]
        ours = {
            "box": [*spectral, "cornell_box", "--resolution", "256x256", "--samples",
                    str(CORNELL_SPP), "--out", str(folder / "box.exr")],
            "frame": [*spectral, "colorchecker", "--resolution", "1920x1080", "--model",
                      "spectral", "--out", str(folder / "frame.exr")],
        }  # fmt: skip
        theirs: dict[str, list[str]] = {}
        try:
            version = prepare_mitsuba(args.peer_python, folder, env)
        except RuntimeError as exc:
            print(f"Mitsuba: {exc}; measuring ours alone")
            version = None
        if version:

            def mitsuba(scene: str, variant: str, spp: int) -> list[str]:
                return [args.peer_python, "-c", MITSUBA_COMMAND, str(folder / f"{scene}.json"),
                        variant, str(spp), str(folder / f"{scene}-{variant}.exr")]  # fmt: skip

            theirs = {
                "box": mitsuba("cornell", "llvm_ad_spectral", CORNELL_SPP),
                "frame rgb": mitsuba("colorchecker", "llvm_ad_rgb", 1),
                "frame": mitsuba("colorchecker", "llvm_ad_spectral", DIRECT_SPECTRAL_SPP),
            }
        commands = {**{f"ours {k}": v for k, v in ours.items()},
                    **{f"Mitsuba {k}": v for k, v in theirs.items()}}  # fmt: skip
        rounds = bench_command.interleaved_rounds(commands, env, args.repeat, ROOT)
        runs = {label: [in_mib(r) for r in rs] for label, rs in rounds.items()}
        if not args.skip_compile:
            with tempfile.TemporaryDirectory(prefix="bench_memory.numba.") as cache:
                runs["ours box compiling"] = [child(ours["box"], dict(env, NUMBA_CACHE_DIR=cache))]
            if theirs:
                with tempfile.TemporaryDirectory(prefix="bench_memory.home.") as home:
                    runs["Mitsuba box compiling"] = [child(theirs["box"], dict(env, HOME=home))]
    low = {label: min(r["rss"] for r in rs) for label, rs in runs.items()}
    names = {
        "ours box": "(a) spectral render cornell_box 256x256, 64 spp (path), warm",
        "Mitsuba box": f"(a) Mitsuba {version} llvm_ad_spectral path, 64 spp, warm",
        "ours box compiling": "(b) the same, ours compiling (empty numba cache)",
        "Mitsuba box compiling": "(b) the same, Mitsuba compiling (empty Dr.Jit cache)",
        "ours frame": "(c) spectral render colorchecker 1920x1080 --model spectral",
        "Mitsuba frame rgb": f"(c) Mitsuba {version} llvm_ad_rgb, 1 spp",
        "Mitsuba frame": f"(c) Mitsuba {version} llvm_ad_spectral, {DIRECT_SPECTRAL_SPP} spp",
    }
    print(f"\n{'command (whole process)':<66} {'peak RSS':>13} {'wall s':>7}")
    for label in names:
        if label in runs:
            wall = min(r["wall"] for r in runs[label])
            print(f"{names[label]:<66} {spread(runs[label]):>13} {wall:7.2f}")
    if "Mitsuba box" in low:
        print(f"\n(a) warm path render, ours / Mitsuba: "
              f"{verdict(low['ours box'], low['Mitsuba box'], WARM_FLOOR)}")  # fmt: skip
    if "Mitsuba box compiling" in low:
        compiling = low["ours box compiling"]
        print(f"(b) compiling, ours / Mitsuba compiling: "
              f"{verdict(compiling, low['Mitsuba box compiling'], COMPILE_FLOOR)}"
              f"; / Mitsuba warm {compiling / low['Mitsuba box']:.2f} ×")  # fmt: skip
    if "Mitsuba frame" in low:
        print(f"(c) 1080p direct, ours / Mitsuba spectral: "
              f"{verdict(low['ours frame'], low['Mitsuba frame'], DIRECT_FLOOR)}; / Mitsuba "
              f"RGB {low['ours frame'] / low['Mitsuba frame rgb']:.2f} ×")  # fmt: skip
    print(f"load average at the end {peer.load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

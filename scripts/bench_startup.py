"""Benchmark of a command's fixed costs: start-up, and what --model both adds to a render.

Every figure is one child process (``python -m spectral ...``), reaped with ``os.wait4`` so
its own CPU time (user + system) and peak RSS are read; the best of ``--repeat`` runs is
kept. Measured:

- ``spectral --help``, ``spectral light cie:A``, ``spectral spectra show cie:D65``,
  ``spectral shade`` of a three-vertex file and a 320x240 render: start-up, mostly imports
  (colour-science is not among them once its tables are in the table cache,
  :mod:`spectral.colour_tables`; a first run fills the cache, and is left out of the best
  of N; ``import colour`` alone is timed for comparison);
- a 1920x1080 render of the ColorChecker scene with one model and with both: wall time,
  CPU time and peak RSS, and their ratios (both models share the ray casting; the second
  model adds its shading, its EXR and the ΔE 2000 between the two).

``--compile`` measures numba's first compile instead: each group of kernels in a child
process of its own with an empty ``NUMBA_CACHE_DIR`` (a new temporary folder), the CPU
seconds of every kernel's first compile (numba's ``numba:compile`` events, the compiling
thread's CPU time, callees it compiles included) split into numba's passes (typing, numba's
own inlining, the other front-end passes, lowering to LLVM IR) and LLVM (numba's
``llvm_lock`` timer; with ``--llvm-timings`` LLVM's optimisation and code generation
apart): the ray engine's kernels (the BVH's builders, a two-object scene's traversals),
the direct integrator's tile kernels and the path kernel (tiny renders of the ColorChecker
and the Cornell box with every stage compiled), the sampler (inlined into the path kernel:
timed through a small kernel of its own), the sensor's kernels (noise and development);
then the whole first path render (a
12x12 Cornell box, 4 samples per pixel, in a child with an empty cache) and the same render
from the cache it left. ``--python`` runs the children on another interpreter (an installed
package, not this checkout: PYTHONPATH is dropped and the children run outside the tree).

    .venv/bin/python scripts/bench_startup.py [--repeat N] [--resolution WxH]
    .venv/bin/python scripts/bench_startup.py --compile [--repeat N] [--groups rays,path]
        [--python PATH] [--llvm-timings]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_command import compile_bytecode

QUICK_FLOOR_S = 0.5
"""The wall time a small command (light, spectra show, shade) should stay under, s."""

COMPILED = {"SPECTRAL_BACKEND": "compiled"}  # every stage compiled, whatever the size
"""Every stage of a render on the compiled kernels, whatever its size."""
GROUPS = ("rays", "direct", "path", "sampler", "sensor")

# The child of --compile: sys.argv[1] a group of GROUPS; prints one JSON line.
COMPILE_CHILD = r"""
import json, os, resource, sys, tempfile, threading, time
from numba.core import event

local = threading.local()
compiles = []  # every numba:compile: its kernel, root (top-level kernel), thread CPU s
passes = {}  # "root\tpass" -> CPU s of numba's passes, exclusive of what nests in them
roots = {}  # qualname of a compiled dispatcher -> (dispatcher, its root)


class Listener(event.Listener):
    def on_start(self, ev):
        stack = local.__dict__.setdefault("stack", [])
        if ev.kind == "numba:compile":
            name = ev.data["dispatcher"].py_func.__qualname__
            root = stack[0][1] if stack else name
            roots.setdefault(name, (ev.data["dispatcher"], root))
        else:
            name = ev.data["name"].split(" [")[0]
        stack.append([ev.kind, name, time.thread_time(), time.perf_counter(), 0.0])

    def on_end(self, ev):
        stack = local.stack
        kind, name, c0, w0, inner = stack.pop()
        cpu = time.thread_time() - c0
        if stack:
            stack[-1][4] += cpu
        root = stack[0][1] if stack else name
        if kind == "numba:compile":
            compiles.append({"kernel": name, "root": root, "cpu": cpu,
                             "wall": time.perf_counter() - w0, "depth": len(stack)})
        else:
            key = root + "\t" + name
            passes[key] = passes.get(key, 0.0) + cpu - inner


listener = Listener()
event.register("numba:compile", listener)
event.register("numba:run_pass", listener)


def usage():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def warm():  # numba's once-per-process set-up (LLVM, typing registries): a trivial kernel
    from numba import njit
    njit(lambda x: x + 1)(1)


def rays():
    import numpy as np
    from spectral.rays import RayEngine
    from spectral.rays.engine import compile_builders
    from spectral.scene.shapes import Plane, Sphere
    compile_builders()  # a two-object scene's tree is built in Python: the builders apart
    up = np.array([0.0, 1, 0])
    objects = [Sphere(0, "s", np.eye(4), np.zeros(3), 1.0), Plane(0, "p", np.eye(4), -up, up)]
    engine = RayEngine(objects)
    o, d = np.tile([0.0, 0, 5], (8, 1)), np.tile([0.0, 0, -1], (8, 1))
    engine.intersect(o, d, 1e-9)
    engine.occluded(o, d, 1e-9)


def render(*argv):
    from spectral.cli import main
    with tempfile.TemporaryDirectory() as folder:
        out = os.path.join(folder, "x.exr")
        assert main(["render", *argv, "--out", out, "--quiet"]) == 0


def direct():
    render("colorchecker", "--resolution", "20x15")


def path():
    render("cornell_box", "--resolution", "12x12", "--samples", "4")


def sampler():
    import numpy as np
    from numba import njit
    from spectral.renderer.sampler_kernel import sample_1d, sample_2d

    @njit(error_model="numpy", nogil=True)  # (no cache: this file has none)
    def sampler_kernel(kind, key, n, out):
        for s in range(n):
            a = sample_1d(kind, key, s, 0, 0)
            b, c = sample_2d(kind, key, s, 0, 1)
            out[s] = a + b + c

    sampler_kernel(0, np.uint64(1), 4, np.empty(4))


def sensor():
    from types import SimpleNamespace
    import numpy as np
    from spectral.sensor.noise import noisy_raw
    from spectral.sensor.process_kernel import develop
    camera = SimpleNamespace(full_well_e=1e4, read_noise_e=2.0, gain_e_per_dn=1.0,
                             black_level_dn=64.0, white_level_dn=4095.0)
    raw = noisy_raw(np.full((8, 8), 100.0), 1.0, 1, 0, camera)
    develop(raw, "RGGB", 64.0, 1.0, None, np.ones(3), np.inf, np.eye(3))
    develop(np.ones((8, 8, 3)), "none", 0.0, 1.0, None, np.ones(3), np.inf, np.eye(3))


start = usage()
warm()
warmed = usage()
globals()[sys.argv[1]]()
done = usage()
llvm = {}  # root -> {"lock": wall s under numba's LLVM lock, LLVM pass timings...}
for name, (dispatcher, root) in roots.items():
    mine = llvm.setdefault(root, {})
    for cres in dispatcher.overloads.values():
        md = cres.metadata or {}
        if name == root:  # a root's lock timer holds its callees' too
            mine["lock"] = mine.get("lock", 0.0) + md.get("timers", {}).get("llvm_lock", 0.0)
        for record in md.get("llvm_pass_timings") or ():
            head = "codegen" if record.name.startswith("Finalize") else "opt"
            mine[head] = mine.get(head, 0.0) + record.timings.get_total_time()
import spectral
signatures = {name: len(d.signatures) for name, (d, root) in roots.items() if name == root}
print(json.dumps({"warm": warmed - start, "cpu": done - warmed, "compiles": compiles,
                  "passes": passes, "llvm": llvm, "signatures": signatures,
                  "module": spectral.__file__}))
"""

TYPING = ("nopython_type_inference", "partial_type_inference")
INLINING = ("inline_inlinables", "inline_overloads", "inline_closure_likes")
LOWERING = ("native_lowering", "native_parfor_lowering")


def child(
    args: list[str], env: dict[str, str] | None = None, python: str | None = None,
    cwd: str | None = None,
) -> dict[str, float]:  # fmt: skip
    """Run one child; its wall and CPU seconds and peak RSS (MB)."""
    env = env or dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [python or sys.executable, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        env=env, cwd=cwd,
    )  # fmt: skip
    err = proc.stderr.read()
    proc.stderr.close()
    # wait4 gives this child's own rusage (subprocess's wait would discard it).
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        sys.stderr.write(err.decode(errors="replace"))
        raise SystemExit(f"failed: {' '.join(args)}")
    return {
        "wall": wall,
        "cpu": usage.ru_utime + usage.ru_stime,
        "rss_mb": usage.ru_maxrss * 1024 / 1e6,
    }


def compile_child(python: str, group: str, env: dict[str, str]) -> dict:
    """One --compile child: the group's kernels compiled into an empty cache."""
    with tempfile.TemporaryDirectory(prefix="bench_compile.") as cache:
        proc = subprocess.run(
            [python, "-c", COMPILE_CHILD, group], capture_output=True, cwd=cache,
            env=dict(env, NUMBA_CACHE_DIR=cache), check=False,
        )  # fmt: skip
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr.decode(errors="replace"))
        raise SystemExit(f"failed: compile child {group}")
    return json.loads(proc.stdout.decode().strip().splitlines()[-1])


def compile_rows(run: dict) -> list[tuple[str, dict[str, float]]]:
    """Per top-level kernel of a child: CPU s in all, and its split."""
    rows = []
    for c in run["compiles"]:
        if c["depth"] or c["kernel"] == "warm.<locals>.<lambda>":
            continue
        root = c["kernel"]
        own = {k.split("\t")[1]: v for k, v in run["passes"].items() if k.split("\t")[0] == root}
        timings = run["llvm"].get(root, {})
        # numba's LLVM lock timer is wall time: scaled to CPU by the compile's CPU / wall
        llvm = timings.get("lock", 0.0) * min(1.0, c["cpu"] / max(c["wall"], 1e-9))
        lowering = sum(own.get(k, 0.0) for k in LOWERING)
        split = {
            "CPU s": c["cpu"],
            "typing": sum(own.get(k, 0.0) for k in TYPING),
            "inlining": sum(own.get(k, 0.0) for k in INLINING),
            "other passes": sum(v for k, v in own.items() if k not in TYPING + INLINING + LOWERING),
            "lowering": max(0.0, lowering - llvm),
            "LLVM": llvm,
        }
        if "opt" in timings:
            split["LLVM opt"], split["codegen"] = timings["opt"], timings.get("codegen", 0.0)
        rows.append((root, split))
    return rows


def compile_main(args) -> int:
    python = args.python or sys.executable
    env = dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1", **COMPILED)
    if args.python:  # the interpreter's own spectral, not this checkout
        env.pop("PYTHONPATH", None)
    if args.llvm_timings:
        env["NUMBA_LLVM_PASS_TIMINGS"] = "1"
    model = next(
        (line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
         if line.startswith("model name")), platform.processor() or "?",
    ) if Path("/proc/cpuinfo").exists() else platform.processor()  # fmt: skip
    print(
        f"numba first-compile benchmark, {time.strftime('%Y-%m-%d %H:%M %Z')}: {python}\n"
        f"machine: {os.cpu_count()} CPUs ({len(os.sched_getaffinity(0))} usable), {model}; "
        f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; best of {args.repeat}"
    )
    groups = [g for g in args.groups.split(",") if g]
    columns = ["CPU s", "typing", "inlining", "other passes", "lowering", "LLVM"]
    if args.llvm_timings:
        columns += ["LLVM opt", "codegen"]
    print(f"\n{'group / kernel':<30}" + "".join(f"{c:>13}" for c in columns))
    total = 0.0
    module = None
    for group in groups:
        runs = [compile_child(python, group, env) for _ in range(args.repeat)]
        run = min(runs, key=lambda r: r["cpu"])
        module = run["module"]
        total_group = run["cpu"]
        print(f"{group} (child CPU s {total_group:.2f}, numba set-up {run['warm']:.2f})")
        for name, split in compile_rows(run):
            sigs = run["signatures"].get(name, 0)
            label = f"  {name}" + (f" [{sigs} sigs]" if sigs != 1 else "")
            print(f"{label:<30}" + "".join(f"{split.get(c, 0.0):13.2f}" for c in columns))
        if group in ("rays", "path"):
            total += total_group
    print(f"(spectral from {module})")
    with tempfile.TemporaryDirectory(prefix="bench_compile.") as cache:
        out = str(Path(cache) / "x.exr")
        argv = ["-m", "spectral", "render", "cornell_box", "--resolution", "12x12",
                "--samples", "4", "--out", out, "--quiet"]  # fmt: skip
        first, again = [], []
        for _ in range(args.repeat):
            for name in os.listdir(cache):
                if name != "x.exr":
                    shutil.rmtree(Path(cache) / name, ignore_errors=True)
            first.append(child(argv, dict(env, NUMBA_CACHE_DIR=cache), python, cache))
            again.append(child(argv, dict(env, NUMBA_CACHE_DIR=cache), python, cache))
    cold = min(r["cpu"] for r in first)
    warm = min(r["cpu"] for r in again)
    print(
        f"\nfirst path render (cornell_box 12x12, 4 spp, every stage compiled): "
        f"{cold:.2f} CPU s on an empty cache, {warm:.2f} from the cache "
        f"({cold - warm:.2f} CPU s of compiling); wall {min(r['wall'] for r in first):.2f} s"
    )
    print(f"load average at the end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


def best(args: list[str], repeat: int) -> dict[str, float]:
    runs = [child(args) for _ in range(repeat)]
    return {key: min(r[key] for r in runs) for key in runs[0]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, metavar="N", help="best of N")
    parser.add_argument("--resolution", default="1920x1080", metavar="WxH")
    parser.add_argument("--compile", action="store_true", help="numba's first compile")
    parser.add_argument("--groups", default=",".join(GROUPS), help="with --compile")
    parser.add_argument("--python", help="with --compile: the children's interpreter")
    parser.add_argument("--llvm-timings", action="store_true", help="LLVM opt and codegen apart")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    if args.compile:
        return compile_main(args)
    compile_bytecode()
    print(
        f"spectral start-up benchmark: best of {args.repeat}; {os.cpu_count()} CPUs, load "
        f"average {' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    with tempfile.TemporaryDirectory(prefix="bench_startup.") as folder:
        out = str(Path(folder) / "x.exr")
        vertices = Path(folder) / "v.txt"
        vertices.write_text("0 0 0 0 0 1\n1 0 0 0 0.6 0.8\n0 1 0 0.6 0 0.8\n")
        shaded = str(Path(folder) / "shaded.txt")
        small = ["render", "colorchecker", "--out", out, "--resolution", "320x240", "--quiet"]
        big = ["render", "colorchecker", "--out", out, "--resolution", args.resolution]
        quick = {
            "spectral light cie:A": ["light", "cie:A"],
            "spectral spectra show cie:D65": ["spectra", "show", "cie:D65"],
            "spectral shade (3 vertices)": ["shade", str(vertices), "--out", shaded],
        }
        for command in quick.values():  # fills the table cache (a first run's cost)
            child(["-m", "spectral", *command])
        one = best(["-m", "spectral", *big, "--quiet"], args.repeat)
        both = best(["-m", "spectral", *big, "--model", "both", "--quiet"], args.repeat)
        rows = [
            ("python -c 'import colour'", best(["-c", "import colour"], args.repeat)),
            ("spectral --help", best(["-m", "spectral", "--help"], args.repeat)),
            *((label, best(["-m", "spectral", *c], args.repeat)) for label, c in quick.items()),
            ("render 320x240", best(["-m", "spectral", *small], args.repeat)),
            (f"render {args.resolution}, one model", one),
            (f"render {args.resolution}, --model both", both),
        ]
    print(f"\n{'command':<34} {'wall s':>7} {'CPU s':>7} {'peak RSS':>9}")
    for label, r in rows:
        mark = ""
        if label in quick:
            mark = "  (under 0.5 s)" if r["wall"] < QUICK_FLOOR_S else "  (NOT under 0.5 s)"
        print(f"{label:<34} {r['wall']:7.2f} {r['cpu']:7.2f} {r['rss_mb']:6.0f} MB{mark}")
    print(
        f"\n--model both / one model: wall {both['wall'] / one['wall']:.2f} x, "
        f"CPU {both['cpu'] / one['cpu']:.2f} x, peak RSS {both['rss_mb'] / one['rss_mb']:.2f} x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

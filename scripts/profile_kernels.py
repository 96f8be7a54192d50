"""Where the compiled kernels' time goes, by source line: a sampling profile through ``perf``.

numba's compiled code has no symbols that ``perf`` can read (it is loaded by LLVM's JIT
linker from numba's cache), so this script makes them readable itself:

1. a child process renders on the compiled backend (``--integrator path``: the Cornell box;
   ``direct``: the 1080p ColorChecker frame) with numba's kernels compiled with debug line
   tables (``NUMBA_DEBUGINFO=1``, in a cache folder of their own, ``--cache``: the first
   run compiles them, a few minutes, later runs load them) and glibc's malloc set as the
   ``spectral`` command sets it, under ``perf record`` on the monotonic clock;
2. the child keeps the object code numba loads for each of the integrator's kernels
   (``Integrator.compiled_kernels``) and says where LLVM put it, and the times its timed
   render began and ended;
3. each sample of the timed render is placed: in a kernel's code it is turned into the
   source lines of its inlining chain (``addr2line`` on the object, ``-i``), else by
   ``perf``'s own symbol (numpy, BLAS, libm, Python, the OS kernel).

Printed: the timed render's samples by where they fell (each kernel, libm, numpy and BLAS,
Python, the OS), those outside the kernels by symbol, and within the kernels by innermost
source file, by innermost line (with its text) and by the kernel's own line the chain
starts from (the path kernel: a line of its loop over the paths). With the date, machine
and load. Needs ``perf`` (Debian's ``linux-perf``) and binutils' ``addr2line``.
``--bands`` instead prints the path kernel's samples/s on coarser grids (no perf).

    .venv/bin/python scripts/profile_kernels.py [--integrator path|direct]
        [--resolution WxH] [--samples N] [--cache DIR] [--top 25]
    .venv/bin/python scripts/profile_kernels.py --bands [--samples 128]
"""

from __future__ import annotations

import argparse
import collections
import json
import linecache
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
if str(REPO / "scripts") not in sys.path:
    sys.path.insert(0, str(REPO / "scripts"))

from bench_fluorescence import load, machine  # noqa: E402  (the machine line, the load)

DEFAULT_CACHE = Path(tempfile.gettempdir()) / "spectral-kernel-profile"

CHILD = r"""
import json, sys, time
from numba.core import codegen
objects = {}
set_compiled_object = codegen.CPUCodeLibrary._set_compiled_object

def keep(library, code):  # a cached kernel's object code, handed to its library
    objects[library.name] = code
    return set_compiled_object(library, code)

codegen.CPUCodeLibrary._set_compiled_object = keep
from spectral.cli import keep_freed_memory
keep_freed_memory()  # malloc as the spectral command sets it
import spectral as sp
from spectral.renderer.render import INTEGRATORS
out, integrator, name = sys.argv[1], sys.argv[2], sys.argv[3]
width, height, samples = int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6])
scene = sp.load_scene(sp.example_scene_path(name))
camera = scene.camera.with_resolution(width, height, keep_frame=True).with_samples(samples)
warm = camera.with_resolution(64, 48, keep_frame=True).with_samples(1)
sp.render(scene, ("spectral",), camera=warm, progress=False)
began = time.clock_gettime(time.CLOCK_MONOTONIC)
sp.render(scene, ("spectral",), camera=camera, progress=False)
ended = time.clock_gettime(time.CLOCK_MONOTONIC)
kernels, compiled_here = [], 0
for dispatcher in INTEGRATORS[integrator].compiled_kernels(scene):
    dispatcher = getattr(dispatcher, "dispatcher", dispatcher)  # a KernelForm's dispatcher
    for cres in dispatcher.overloads.values():
        library = cres.library
        if library.name not in objects:  # compiled in this process: cached for the next run
            compiled_here += 1
            continue
        path = f"{out}.{len(kernels)}.o"
        with open(path, "wb") as stream:
            stream.write(objects[library.name])
        address = library.get_pointer_to_function(cres.fndesc.llvm_func_name)
        kernels.append({"name": dispatcher.py_func.__name__, "object": path,
                        "symbol": cres.fndesc.llvm_func_name, "address": address})
with open(out, "w") as stream:
    json.dump({"began": began, "ended": ended, "kernels": kernels,
               "compiled_here": compiled_here}, stream)
"""

SCENES = {"path": ("cornell_box", "128x128", 128), "direct": ("colorchecker", "1920x1080", 1)}
"""Each integrator's scene, resolution and samples per pixel by default."""


def run_child(work: Path, cache: Path, args) -> tuple[dict, Path]:
    """One profiled child; its report (times, kernels) and perf's data file."""
    report, data = work / "child.json", work / "perf.data"
    env = dict(
        os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_DEBUGINFO="1",
        SPECTRAL_BACKEND="compiled", PYTHONPATH=str(REPO),
    )  # fmt: skip
    width, height = args.resolution
    command = [
        "perf", "record", "-q", "-k", "CLOCK_MONOTONIC", "-F", str(args.frequency),
        "-o", str(data), "--", sys.executable, "-c", CHILD, str(report), args.integrator,
        SCENES[args.integrator][0], str(width), str(height), str(args.samples),
    ]  # fmt: skip
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"the profiled render failed:\n{done.stderr[-3000:]}")
    return json.loads(report.read_text()), data


def symbol_place(obj: str, symbol: str) -> tuple[int, str, int]:
    """Where ``symbol`` is in the relocatable object ``obj``: its offset in its section,
    the section's name and the section's size (bytes), from one ``readelf -SW -sW``."""
    listing = subprocess.run(
        ["readelf", "-SW", "-sW", obj], capture_output=True, text=True
    ).stdout  # fmt: skip
    section_of: dict[str, tuple[str, int]] = {}  # index → (name, size)
    for line in listing.splitlines():
        parts = line.replace("[ ", "[").split()
        if len(parts) > 5 and parts[0].startswith("[") and parts[0][1:-1].isdigit():
            section_of[parts[0][1:-1]] = (parts[1], int(parts[5], 16))
        elif len(parts) >= 8 and parts[7] == symbol:
            name, size = section_of[parts[6]]
            return int(parts[1], 16), name, size
    raise SystemExit(f"{obj}: no symbol {symbol}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--integrator", choices=sorted(SCENES), default="path")
    parser.add_argument("--resolution", help="default: the integrator's (SCENES)")
    parser.add_argument("--samples", type=int, help="default: the integrator's (SCENES)")
    parser.add_argument("--frequency", type=int, default=2000, help="samples per second")
    parser.add_argument("--cache", type=Path, default=DEFAULT_CACHE)
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument(
        "--bands", action="store_true",
        help="instead: samples/s of the same box on 5, 10, 20 and 50 nm grids (no perf)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    _, resolution, samples = SCENES[args.integrator]
    args.resolution = tuple(int(v) for v in (args.resolution or resolution).lower().split("x"))
    args.samples = samples if args.samples is None else args.samples
    if args.bands:
        return band_sweep(args)
    for tool in ("perf", "addr2line", "readelf"):
        if shutil.which(tool) is None:
            raise SystemExit(f"{tool} is not on PATH (Debian: linux-perf, binutils)")
    print(f"kernel profile, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: "
          f"{machine()}, load {load()}")  # fmt: skip
    w, h = args.resolution
    print(f"{SCENES[args.integrator][0]} {w}x{h}, {args.samples} spp, {args.integrator} "
          f"integrator, spectral model; kernels with line tables in {args.cache}")  # fmt: skip
    args.cache.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="spectral-profile-"))
    try:
        return report_profile(work, args)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def report_profile(work: Path, args) -> int:
    """Profile (:func:`run_child`) and print the report."""
    report, data = run_child(work, args.cache, args)
    if report["compiled_here"]:  # compiled (and cached) by this child: profile again
        print("(the kernels were compiled with line tables first; profiling again)")
        report, data = run_child(work, args.cache, args)
    script = subprocess.run(
        ["perf", "script", "-i", str(data), "-F", "time,ip,sym,dso", "--ns"],
        capture_output=True, text=True,
    ).stdout  # fmt: skip
    ranges = []  # (start, end, kernel) of each kernel's executable section in memory
    for kernel in report["kernels"]:
        offset, section, size = symbol_place(kernel["object"], kernel["symbol"])
        start = kernel["address"] - offset
        ranges.append((start, start + size, kernel, section))
    where, inside, outside = collections.Counter(), collections.Counter(), collections.Counter()
    for line in script.splitlines():
        parts = line.split()
        if len(parts) < 2:
            continue
        try:
            stamp = float(parts[0].rstrip(":"))
            ip = int(parts[1], 16)
        except ValueError:
            continue
        if not report["began"] <= stamp <= report["ended"]:
            continue
        hit = next((r for r in ranges if r[0] <= ip < r[1]), None)
        if hit is not None:
            inside[(ranges.index(hit), ip - hit[0])] += 1
            where[f"kernel {hit[2]['name']} (numba)"] += 1
            continue
        dso = parts[-1].strip("()")
        name = Path(dso).name
        outside[f"{parts[2] if len(parts) > 3 else '?'} ({name})"] += 1
        if "libm" in name:
            where[f"libm ({parts[2] if len(parts) > 3 else '?'})"] += 1
        elif "openblas" in name or "numpy" in dso or "_multiarray" in name:
            where["numpy and BLAS"] += 1
        elif "python" in name:
            where["Python"] += 1
        elif "kernel" in dso:
            where["the OS kernel"] += 1
        elif "JIT" in dso or dso == "unknown":
            where["other compiled kernels"] += 1
        else:
            where[name or "?"] += 1
    total = sum(where.values())
    seconds = report["ended"] - report["began"]
    print(f"timed render {seconds:.2f} s, {total} samples on both cores")
    for name, count in where.most_common(12):
        print(f"  {100 * count / total:5.1f} %  {name}")
    print("outside the kernel, by symbol:")
    for name, count in outside.most_common(min(args.top, 15)):
        print(f"  {100 * count / total:5.1f} %  {name}")
    chains = {}
    for k, (_, _, kernel, section) in enumerate(ranges):
        offsets = sorted(off for (j, off) in inside if j == k)
        for off, chain in inline_chains(kernel["object"], section, offsets).items():
            chains[(k, off)] = chain
    n = max(1, sum(inside.values()))
    by_file, by_line, by_root = collections.Counter(), collections.Counter(), collections.Counter()
    for key, count in inside.items():
        chain = chains.get(key) or ["?"]
        by_file[chain[0].rsplit(":", 1)[0]] += count
        by_line[chain[0]] += count
        by_root[chain[-1]] += count
    print("within the kernels, by innermost source file:")
    for name, count in by_file.most_common(args.top):
        print(f"  {100 * count / n:5.1f} %  {name}")
    print("by innermost line:")
    for name, count in by_line.most_common(args.top):
        print(f"  {100 * count / n:5.1f} %  {name:40s} {source_text(name)}")
    print("by the kernel's own line it is under:")
    for name, count in by_root.most_common(min(args.top, 10)):
        print(f"  {100 * count / n:5.1f} %  {name:40s} {source_text(name)}")
    print(f"load average at the end {load()}")
    return 0


def band_sweep(args) -> int:
    """The path kernel's samples/s on coarser grids: how much of a sample's time is per
    band (in this process, the kernels from the package's own numba cache)."""
    os.environ.setdefault("SPECTRAL_BACKEND", "compiled")
    import spectral as sp
    from spectral.spectra.spectrum import WavelengthGrid

    w, h = args.resolution
    print(f"path kernel per band, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}: "
          f"{machine()}, load {load()}; Cornell box {w}x{h}, {args.samples} spp, "
          "spectral model, best of 2")  # fmt: skip
    for step in (5, 10, 20, 50):
        grid = WavelengthGrid(400, 700, step)
        scene = sp.load_scene(sp.example_scene_path("cornell_box"), grid=grid)
        camera = scene.camera.with_resolution(w, h).with_samples(args.samples)
        tiny = camera.with_resolution(8, 8).with_samples(1)
        sp.render(scene, ("spectral",), camera=tiny, progress=False)  # kernels loaded
        best = math.inf
        for _ in range(2):
            began = time.perf_counter()
            sp.render(scene, ("spectral",), camera=camera, progress=False)
            best = min(best, time.perf_counter() - began)
        rate = w * h * args.samples / best
        print(f"  {step:2d} nm ({grid.count:2d} bands): {rate / 1e6:.2f} M samples/s")
    print(f"load average at the end {load()}")
    return 0


def inline_chains(obj: str, section: str, offsets: list[int]) -> dict[int, list[str]]:
    """Each offset's inlining chain, innermost first, as repository-relative file:line."""
    chains: dict[int, list[str]] = {}
    for start in range(0, len(offsets), 2000):  # a bounded command line
        batch = offsets[start : start + 2000]
        listing = subprocess.run(
            ["addr2line", "-a", "-i", "-j", section, "-e", obj, *map(hex, batch)],
            capture_output=True, text=True,
        ).stdout  # fmt: skip
        current = None
        for line in listing.splitlines():
            if line.startswith("0x"):
                current = int(line, 16)
                chains[current] = []
            elif current is not None:
                chains[current].append(relative(line.split(" (discriminator")[0]))
    return chains


def relative(location: str) -> str:
    path, _, line = location.rpartition(":")
    try:
        path = str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        pass
    return f"{path}:{line}"


def source_text(location: str) -> str:
    path, _, line = location.rpartition(":")
    if not line.isdigit():
        return ""
    return linecache.getline(str(REPO / path), int(line)).strip()[:60]


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark of a command's fixed costs: start-up, and what --model both adds to a render.

Every figure is one child process (``python -m spectral ...``), reaped with ``os.wait4`` so
its own CPU time (user + system) and peak RSS are read; the best of ``--repeat`` runs is
kept. Measured:

- ``spectral --help`` and a 320x240 render: start-up, mostly imports (colour-science's own,
  with its plotting package loaded lazily, and, for comparison, imported eagerly as
  colour-science does by itself);
- a 1920x1080 render of the ColorChecker scene with one model and with both: wall time,
  CPU time and peak RSS, and their ratios (both models share the ray casting; the second
  model adds its shading, its EXR and the ΔE 2000 between the two).

    .venv/bin/python scripts/bench_startup.py [--repeat N] [--resolution WxH]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# colour-science's plotting package, imported before the command (as `import colour` alone
# would do): the cost the lazy import saves.
EAGER = "import sys, colour.plotting; from spectral.cli import main; sys.exit(main(sys.argv[1:]))"


def child(args: list[str]) -> dict[str, float]:
    """Run one child; its wall and CPU seconds and peak RSS (MB)."""
    env = dict(os.environ, COLOUR_SCIENCE__FILTER_USAGE_WARNINGS="1")
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env
    )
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


def best(args: list[str], repeat: int) -> dict[str, float]:
    runs = [child(args) for _ in range(repeat)]
    return {key: min(r[key] for r in runs) for key in runs[0]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, metavar="N", help="best of N")
    parser.add_argument("--resolution", default="1920x1080", metavar="WxH")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    print(
        f"spectral start-up benchmark: best of {args.repeat}; {os.cpu_count()} CPUs, load "
        f"average {' '.join(f'{v:.2f}' for v in os.getloadavg())}"
    )
    with tempfile.TemporaryDirectory(prefix="bench_startup.") as folder:
        out = str(Path(folder) / "x.exr")
        small = ["render", "colorchecker", "--out", out, "--resolution", "320x240", "--quiet"]
        big = ["render", "colorchecker", "--out", out, "--resolution", args.resolution]
        one = best(["-m", "spectral", *big, "--quiet"], args.repeat)
        both = best(["-m", "spectral", *big, "--model", "both", "--quiet"], args.repeat)
        rows = [
            ("spectral --help", best(["-m", "spectral", "--help"], args.repeat)),
            ("render 320x240", best(["-m", "spectral", *small], args.repeat)),
            ("  colour.plotting eager", best(["-c", EAGER, *small], args.repeat)),
            (f"render {args.resolution}, one model", one),
            (f"render {args.resolution}, --model both", both),
        ]
    print(f"\n{'command':<34} {'wall s':>7} {'CPU s':>7} {'peak RSS':>9}")
    for label, r in rows:
        print(f"{label:<34} {r['wall']:7.2f} {r['cpu']:7.2f} {r['rss_mb']:6.0f} MB")
    print(
        f"\n--model both / one model: wall {both['wall'] / one['wall']:.2f} x, "
        f"CPU {both['cpu'] / one['cpu']:.2f} x, peak RSS {both['rss_mb'] / one['rss_mb']:.2f} x"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

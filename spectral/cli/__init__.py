"""The ``spectral`` command line: :func:`main` and the parser; one module per command
(``demo``, ``render``, ``compare``, ``view``, ``spectra``, ``light``, ``shade``,
``compile``), the
options they share in :mod:`.options`."""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import sys
import threading
from typing import NoReturn

from ..backend import leave_out_blas_probe, work_abandoned
from ..errors import SpectralError
from ..files import Terminated, signals_raise
from ..progress import default as progress_default
from . import compare, compile, demo, light, render, shade, spectra, view
from .options import CommandParser

EXIT_BAD_INPUT = 2


def build_parser() -> argparse.ArgumentParser:
    """The ``spectral`` parser: a :class:`CommandParser`, as is every command's (argparse
    makes the subcommands' parsers of the parser's own class)."""
    parser = CommandParser(
        prog="spectral",
        description="Spectral-to-RGB light simulator: per-wavelength Phong shading against "
        "the three-primary RGB model.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    demo.add_parser(sub)
    render.add_parser(sub)
    compare.add_parser(sub)
    view.add_parser(sub)
    spectra.add_parser(sub)
    light.add_parser(sub)
    shade.add_parser(sub)
    compile.add_parser(sub)
    return parser


def out_of_memory(command: str, exc: BaseException) -> str:
    """What to say when ``spectral COMMAND`` ran out of memory: the failed allocation, the
    address-space limit when one is set (``ulimit -v``, which the estimates read but
    cannot foresee every library's share of), and that nothing is left behind."""
    from ..memory import address_space_limit, available_bytes, format_bytes

    said = f"spectral {command}: out of memory ({exc or 'an allocation failed'})"
    limit = address_space_limit()
    if limit is not None:
        said += f"; the process may use {format_bytes(limit)} of address space (ulimit -v)"
    else:
        left = available_bytes()
        if left is not None:
            said += f"; {format_bytes(left)} is available"
    return said + "; no partial output left: ask for less (a smaller --resolution, fewer outputs)"


def run() -> NoReturn:
    """The ``spectral`` command (its console script and ``python -m spectral``):
    :func:`main`, then the process ends without tearing its modules down. Freeing numba's
    and LLVM's objects at interpreter exit takes 0.1-0.2 s, a sixth of a small render's
    whole command (scripts/bench_command.py). What the interpreter's exit does first still
    runs: the streams flushed (a failed write is said, status 120), non-daemon threads and
    thread pools joined, the atexit handlers. Every output is complete and in place when
    :func:`main` returns (each is renamed into place by its writer). Under a profiler or
    a tracer (``python -m cProfile``) the process ends as usual."""
    keep_freed_memory()
    code = main()
    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)  # CPython's
    join_threads = getattr(threading, "_shutdown", None)  # what interpreter exit runs first
    if run_exit_handlers is None or join_threads is None or sys.getprofile() or sys.gettrace():
        sys.exit(code)  # a profiler or tracer (python -m cProfile) writes after we return
    code = _flush_streams(code)
    join_threads()  # non-daemon threads and thread pools' exit hooks, as at exit
    run_exit_handlers()
    os._exit(_flush_streams(code))


MALLOC_MMAP_THRESHOLD = 32 << 20
"""Bytes (glibc's largest) from which the command's allocations are mappings of their own."""
MALLOC_TRIM_THRESHOLD = 256 << 20
"""Free bytes at the top of the heap that the command keeps rather than returns."""


def keep_freed_memory() -> bool:
    """Have glibc's malloc keep freed arrays for reuse in this process: a block above its
    mmap threshold (dynamic, from 128 KiB) is a mapping of its own and goes back to the
    system when freed, so each tile's arrays of the same sizes fault their pages in anew
    (a 1080p direct render: 89 000 page faults, a fifth of its CPU time in the kernel);
    with these thresholds and one arena for every thread they are reused (24 000; peak
    RSS +2 %). For the command's own process (:func:`run`); False where the C library has
    no ``mallopt`` (not glibc) or refuses."""
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    m_trim_threshold, m_mmap_threshold, m_arena_max = -1, -3, -8  # glibc's malloc.h
    return all(
        mallopt(option, value) == 1
        for option, value in (
            (m_mmap_threshold, MALLOC_MMAP_THRESHOLD),
            (m_trim_threshold, MALLOC_TRIM_THRESHOLD),
            (m_arena_max, 1),
        )
    )


def _flush_streams(code: int) -> int:
    """Flush stdout and stderr; ``code``, or 120 (Python's own status for it) when one
    cannot be written (a full disk, a file-size limit), said on stderr if it can be. A
    stream closed or absent, or a reader gone (a broken pipe), is no failure."""
    for stream in (sys.stdout, sys.stderr):
        if stream is None or getattr(stream, "closed", False):
            continue
        try:
            stream.flush()
        except BrokenPipeError:
            pass
        except (OSError, ValueError) as exc:
            with contextlib.suppress(Exception):
                print(f"spectral: error: cannot write the output: {exc}", file=sys.__stderr__)
            code = code or 120
    return code


def main(argv: list[str] | None = None) -> int:
    leave_out_blas_probe()  # a command runs the project's kernels alone
    parser = build_parser()
    args = parser.parse_args(argv)
    code = _run(args)
    if work_abandoned():  # a compile left running by a signal: do not wait for it
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _noted(exc: BaseException) -> str:
    """The notes added to ``exc`` on its way up (e.g. which outputs are kept), as a tail."""
    return "".join(f"; {note}" for note in getattr(exc, "__notes__", ()))


def _run(args) -> int:
    try:
        # SIGTERM and SIGHUP raise like SIGINT, so temporary outputs are removed.
        # Progress lines of work deep inside other calls (mesh loading): on a terminal.
        with signals_raise(), progress_default(False if getattr(args, "quiet", False) else None):
            return int(args.func(args) or 0)
    except SpectralError as exc:
        print(f"spectral: error: {exc}{_noted(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError as exc:  # an allocation the estimates did not foresee failed
        print(f"spectral: error: {out_of_memory(args.command, exc)}{_noted(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except RuntimeError as exc:
        if str(exc) != "can't start new thread":  # a thread's stack is memory too
            raise
        print(f"spectral: error: {out_of_memory(args.command, exc)}{_noted(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except OSError as exc:  # the file system refused (permissions, disk full, ...)
        print(f"spectral: error: {exc}{_noted(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated as exc:
        # A signal held back during the final renames arrives after them: the outputs are
        # then all there; before, none is (or those a note names as kept).
        left = _noted(exc) or "; no partial output left"
        print(f"spectral: stopped by {exc}{left}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt as exc:
        left = _noted(exc) or "; no partial output left"
        print(f"spectral: interrupted{left}", file=sys.stderr)
        return 130

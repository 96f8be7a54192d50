"""Progress bars on long work: tqdm on stderr, shown on a terminal unless asked otherwise.

Every long stage (rendering tiles, ΔE in chunks, writing a spectral EXR, shading a large
vertex list) takes ``progress``: True shows a bar, False hides it, None (the default of the
command line) shows it only when stderr is a terminal (``isatty``), so pipes, logs and
``--quiet`` stay clean. A terminal that reports no size (a pseudo-terminal nobody sized, as
``script(1)`` opens when it is not itself run from a terminal) is taken as ``COLUMNS`` ×
``LINES``, else 80 × 24: tqdm would size the bar −1 × −1 and print nothing.

Work deep inside other calls (loading a mesh while a scene is read, the ΔE of ``spectral
compare``) follows the :func:`default` the command line sets instead of a parameter
(:func:`current`); for the API it is False.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Iterable, Iterator
from contextvars import ContextVar
from typing import Any

TICK_S = 0.5  # how often a line without steps of its own refreshes its elapsed time
FALLBACK_SIZE = (80, 24)
"""Columns and lines of a terminal that reports a size of 0 (and no ``COLUMNS``/``LINES``)."""

_DEFAULT: ContextVar[bool | None] = ContextVar("spectral_progress", default=False)


@contextlib.contextmanager
def default(progress: bool | None) -> Iterator[None]:
    """Within the block, :func:`activity` lines follow ``progress`` (the command line:
    None, or False with ``--quiet``)."""
    token = _DEFAULT.set(progress)
    try:
        yield
    finally:
        _DEFAULT.reset(token)


def current() -> bool | None:
    """The progress setting of the enclosing :func:`default` block (False outside one)."""
    return _DEFAULT.get()


def bar(
    iterable: Iterable | None = None,
    progress: bool | None = None,
    desc: str = "",
    total: float | None = None,
    unit: str = "it",
    **options: Any,
):
    """A tqdm bar on stderr that leaves no line behind; disabled by ``progress=False``,
    and by ``progress=None`` when stderr is not a terminal."""
    from tqdm import tqdm

    shape = {} if progress is False else unsized_terminal_shape(sys.stderr)
    return tqdm(
        iterable,
        desc=desc,
        total=total,
        unit=unit,
        disable=None if progress is None else not progress,
        leave=False,
        file=sys.stderr,
        **(shape | options),
    )


def unsized_terminal_shape(stream) -> dict[str, int]:
    """tqdm's ``ncols``/``nrows`` for a bar on ``stream`` when it is a terminal that reports
    0 columns or lines: ``COLUMNS``/``LINES`` from the environment, else
    :data:`FALLBACK_SIZE`, less one as tqdm takes them (the last column stays free). Empty
    otherwise (tqdm asks the terminal itself); tqdm would take 0 × 0 as −1 × −1 and print
    nothing at all."""
    try:
        size = os.get_terminal_size(stream.fileno())
    except (AttributeError, OSError, ValueError):  # not a terminal, or no file descriptor
        return {}
    shape = {}
    for key, have, variable, fallback in (
        ("ncols", size.columns, "COLUMNS", FALLBACK_SIZE[0]),
        ("nrows", size.lines, "LINES", FALLBACK_SIZE[1]),
    ):
        if have <= 0:
            value = os.environ.get(variable, "")
            shape[key] = (int(value) if value.isdigit() and int(value) > 1 else fallback) - 1
    return shape


class ByteCounter:
    """A binary stream that counts what passes through it on a bar (unit B): for writers
    that take a stream and give no progress of their own (OpenEXR compresses in one call)."""

    def __init__(self, stream, progress: bool | None, desc: str) -> None:
        self._stream = stream
        self._bar = bar(progress=progress, desc=desc, unit="B", unit_scale=True)

    def write(self, data) -> int:
        n = self._stream.write(data)
        self._bar.update(len(data))
        return n

    def tell(self) -> int:
        return self._stream.tell()

    def seek(self, *args) -> int:
        return self._stream.seek(*args)

    def close(self) -> None:
        self._bar.close()


class _Ticker:
    """Refreshes a bar every :data:`TICK_S` from a thread, so its elapsed time moves
    while one long call (trimesh, np.loadtxt) gives no steps."""

    def __init__(self, shown) -> None:
        self._bar = shown
        self._stop = threading.Event()
        self._thread = None
        if not shown.disable:
            self._thread = threading.Thread(target=self._run, daemon=True)
            self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(TICK_S):
            self._bar.refresh()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


@contextlib.contextmanager
def activity(desc: str, progress: bool | str | None = "default") -> Iterator[None]:
    """A line ``desc`` with the elapsed time, for one long call that reports nothing
    (e.g. loading a mesh); ``progress`` as for :func:`bar`, by default :func:`default`'s."""
    shown = bar(
        progress=current() if progress == "default" else progress,
        desc=desc,
        bar_format="{desc} {elapsed}",
    )
    ticker = _Ticker(shown)
    try:
        yield
    finally:
        ticker.stop()
        shown.close()


class Stages:
    """One bar over the named stages of a command, naming the stage under way:
    ``with Stages(["reading", "shading", "writing"], progress, "shade") as stages:``, then
    ``stages.next()`` as each one ends; the bar is gone when the block ends, error or not."""

    def __init__(self, names: Iterable[str], progress: bool | None, desc: str) -> None:
        self._names = list(names)
        self._bar = bar(progress=progress, desc=desc, total=len(self._names), unit="stage")
        self._bar.set_postfix_str(self._names[0] if self._names else "")
        self._ticker = _Ticker(self._bar)

    def next(self) -> None:
        self._bar.update()
        if self._bar.n < len(self._names):
            self._bar.set_postfix_str(self._names[self._bar.n])

    def close(self) -> None:
        self._ticker.stop()
        self._bar.close()

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

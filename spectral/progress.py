"""Progress bars on long work: tqdm on stderr, shown on a terminal unless asked otherwise.

Every long stage (rendering tiles, ΔE in chunks, writing a spectral EXR, shading a large
vertex list) takes ``progress``: True shows a bar, False hides it, None (the default of the
command line) shows it only when stderr is a terminal, so pipes, logs and ``--quiet`` stay
clean.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any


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

    return tqdm(
        iterable,
        desc=desc,
        total=total,
        unit=unit,
        disable=None if progress is None else not progress,
        leave=False,
        file=sys.stderr,
        **options,
    )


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

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Stages:
    """One bar over the named stages of a command, naming the stage under way:
    ``with Stages(["reading", "shading", "writing"], progress, "shade") as stages:``, then
    ``stages.next()`` as each one ends; the bar is gone when the block ends, error or not."""

    def __init__(self, names: Iterable[str], progress: bool | None, desc: str) -> None:
        self._names = list(names)
        self._bar = bar(progress=progress, desc=desc, total=len(self._names), unit="stage")
        self._bar.set_postfix_str(self._names[0] if self._names else "")

    def next(self) -> None:
        self._bar.update()
        if self._bar.n < len(self._names):
            self._bar.set_postfix_str(self._names[self._bar.n])

    def close(self) -> None:
        self._bar.close()

    def __enter__(self) -> Stages:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

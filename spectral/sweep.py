"""Parallel sweeps: run independent scene variants over local processes or a Dask cluster.

A sweep is a picklable function of one argument mapped over a list of items. Locally it
runs in a process pool over all cores (processes, not threads: the work is NumPy-bound
but holds the GIL between calls); with ``scheduler="tcp://host:8786"`` it runs on an
existing Dask distributed cluster instead, so a sweep too big for one machine goes to a
real engine. Results come back in the order of ``items``, with a progress bar.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

from .errors import SpectralError

T = TypeVar("T")
R = TypeVar("R")
CONNECT_TIMEOUT = "5s"  # how long to wait for a Dask scheduler before giving up


def default_workers() -> int:
    """Cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_sweep(
    func: Callable[[T], R],
    items: Iterable[T],
    workers: int | None = None,
    scheduler: str | Any | None = None,
    progress: bool | None = None,
    desc: str = "sweep",
) -> list[R]:
    """
    ``[func(item) for item in items]``, in parallel.

    ``workers``: local processes (default: all cores; 1 runs in this process, handy for
    debugging). ``scheduler``: a Dask scheduler address (``"tcp://…"``) or a
    ``distributed.Client``; when given, the work goes to that cluster. ``progress``: a tqdm
    bar (None: only on a terminal).

    Parameters
    ----------
    func : callable
        Called once per item; with more than one process it must be picklable (a
        module-level function).
    items : iterable
        The inputs.
    workers : int, optional
        Local processes; default None (all cores). One item, or ``workers=1``, runs in
        this process.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address or client; default None (local processes).
    progress : bool or None, optional
        Show a tqdm bar; None: only on a terminal.
    desc : str, optional
        The bar's label; default ``"sweep"``.

    Returns
    -------
    list
        ``func(item)`` for each item, in the items' order.

    Examples
    --------
    >>> import math
    >>> import spectral as sp
    >>> sp.run_sweep(math.sqrt, [1, 4, 9], workers=1, progress=False)
    [1.0, 2.0, 3.0]
    """
    from .progress import bar

    items = list(items)
    if scheduler is not None:
        return _run_dask(func, items, scheduler, progress, desc)
    workers = workers or default_workers()
    if workers == 1 or len(items) <= 1:
        return [func(item) for item in bar(items, progress, desc)]
    results: list[Any] = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        futures = {pool.submit(func, item): i for i, item in enumerate(items)}
        for future in bar(as_completed(futures), progress, desc, total=len(items)):
            results[futures[future]] = future.result()
    return results


@contextlib.contextmanager
def dask_client(scheduler: str | Any) -> Iterator[Any]:
    """A ``distributed.Client`` of ``scheduler`` (a ``"tcp://…"`` address, connected within
    :data:`CONNECT_TIMEOUT` and closed after the block, or a Client, used as is); a
    SpectralError naming the address when Dask is missing or the scheduler cannot be
    reached."""
    try:
        from distributed import Client
    except ImportError:
        raise SpectralError(
            "--scheduler needs Dask distributed: pip install 'dask[distributed]'"
        ) from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT) if own else scheduler
    except (OSError, ValueError, TypeError) as exc:  # unreachable, or not an address
        raise SpectralError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
    try:
        yield client
    finally:
        if own:
            client.close()


def _run_dask(func, items: Sequence, scheduler, progress: bool | None, desc: str) -> list:
    from .progress import bar

    with dask_client(scheduler) as client:
        from distributed import as_completed as dask_completed

        # pure=False: every item is its own task even when two items are equal.
        futures = client.map(func, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(items)
        for future in bar(dask_completed(futures), progress, desc, total=len(futures)):
            results[index[future.key]] = future.result()
        return results

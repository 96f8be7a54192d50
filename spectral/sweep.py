"""Parallel sweeps: run independent scene variants over local processes or a Dask cluster.

A sweep is a picklable function of one argument mapped over a list of items. Locally it
runs in a process pool over all cores (processes, not threads: the work is NumPy-bound
but holds the GIL between calls); with ``scheduler="tcp://host:8786"`` it runs on an
existing Dask distributed cluster instead, so a sweep too big for one machine goes to a
real engine. Results come back in the order of ``items``, with a progress bar.

Dask is reached through :func:`dask_client`, bounded in time (:func:`dask_timeout`), and
its every failure is a :class:`ClusterError` that names ``--scheduler``: a server that
says nothing, one that is not a Dask scheduler, a cluster without workers, a scheduler or
the last worker lost under work, a task that failed on a worker.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import socket
import struct
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import CancelledError, ProcessPoolExecutor, as_completed
from typing import Any, TypeVar

from .backend import usable_cores
from .errors import SpectralError

T = TypeVar("T")
R = TypeVar("R")
DASK_TIMEOUT = 10.0
"""How long (s) a Dask scheduler has to answer the connection and its handshake, and a
cluster to have a worker (at the start, or again after losing its last one)."""
TIMEOUT_VARIABLE = "SPECTRAL_DASK_TIMEOUT"
"""The environment variable that replaces :data:`DASK_TIMEOUT` (s)."""
HANDSHAKE_BYTES = 65536
"""The longest first message taken from a server as a Dask handshake (bytes; a scheduler's
is about 60)."""
POLL_SECONDS = 0.5
"""How often (s) work waiting on a cluster checks that the scheduler and a worker are there."""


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
    workers = workers or usable_cores()
    if workers == 1 or len(items) <= 1:
        return [func(item) for item in bar(items, progress, desc)]
    results: list[Any] = [None] * len(items)
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        futures = {pool.submit(func, item): i for i, item in enumerate(items)}
        for future in bar(as_completed(futures), progress, desc, total=len(items)):
            results[futures[future]] = future.result()
    return results


# --- Dask: a bounded connection, and every failure as a ClusterError ----------------------


class ClusterError(SpectralError):
    """A Dask cluster failed: no scheduler answered, the server is not one, no worker
    joined, the scheduler or every worker was lost, or a task failed on a worker. The
    message starts with ``--scheduler ADDRESS:`` and says what failed; ``passes`` is the
    number of a progressive render's passes complete before it (None outside one)."""

    passes: int | None = None


def dask_timeout() -> float:
    """How long (s) a Dask scheduler has to answer the connection and its handshake, and
    a cluster to have a worker: ``SPECTRAL_DASK_TIMEOUT`` if set, else :data:`DASK_TIMEOUT`."""
    given = os.environ.get(TIMEOUT_VARIABLE, "").strip()
    if not given:
        return DASK_TIMEOUT
    try:
        seconds = float(given)
    except ValueError:
        seconds = float("nan")
    if not math.isfinite(seconds) or seconds <= 0:
        raise SpectralError(
            f"{TIMEOUT_VARIABLE}={given!r}: expected a positive number of seconds, e.g. 30"
        )
    return seconds


def scheduler_label(scheduler: str | Any) -> str:
    """``--scheduler ADDRESS``, the prefix of every Dask failure's message."""
    address = getattr(getattr(scheduler, "scheduler", None), "address", scheduler)
    return f"--scheduler {address}"


@contextlib.contextmanager
def dask_client(scheduler: str | Any) -> Iterator[Any]:
    """A ``distributed.Client`` of ``scheduler`` (an address, connected within
    :func:`dask_timeout` and closed after the block; or a Client, used as is). A
    ClusterError when Dask is missing, no scheduler answers in time, the server at a
    ``tcp://`` address does not speak Dask's handshake (checked first by
    :func:`check_scheduler`, so junk from it is never read as a length to allocate), or
    the scheduler refuses the client."""
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError(
            "--scheduler needs Dask distributed: pip install 'dask[distributed]'"
        ) from None
    if isinstance(scheduler, Client):
        yield scheduler
        return
    seconds = dask_timeout()
    label = scheduler_label(scheduler)
    check_scheduler(scheduler, seconds)
    try:
        client = Client(scheduler, timeout=seconds)
    except (OSError, TimeoutError) as exc:  # CommClosedError is an OSError
        raise ClusterError(
            f"{label}: cannot reach a Dask scheduler within {seconds:g} s: {failure_reason(exc)}"
        ) from None
    except Exception as exc:  # junk past the handshake, a refused client
        why = failure_reason(exc)
        raise ClusterError(f"{label}: the Dask scheduler failed to connect: {why}") from None
    try:
        yield client
    finally:
        # Closing a client whose scheduler was lost cancels its reconnection, which Dask
        # logs with a traceback: the ClusterError has said what happened.
        with _quiet("distributed"), contextlib.suppress(Exception):
            client.close(timeout=seconds)


@contextlib.contextmanager
def _quiet(name: str) -> Iterator[None]:
    """Logger ``name`` and its children report only CRITICAL records within the block (each
    by its own level: Dask sets some children's)."""
    names = [n for n in logging.root.manager.loggerDict if n.split(".")[0] == name]
    loggers = [logging.getLogger(n) for n in {name, *names}]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)


def check_scheduler(address: str, seconds: float) -> None:
    """Check that a Dask scheduler speaks at ``address`` (``tcp://HOST:PORT`` or
    ``HOST:PORT``; other schemes are left to Dask) within ``seconds`` (s): a TCP connection
    (retried while refused, as Dask does) and the handshake a scheduler sends first, a
    length-prefixed msgpack mapping of at most :data:`HANDSHAKE_BYTES`. A ClusterError
    when nothing answers in time, the server closes or sends anything else."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    label = scheduler_label(address)
    try:
        if not isinstance(address, str):
            raise TypeError(f"found {type(address).__name__}")
        scheme, location = parse_address(address)
        registry.get_backend(scheme)  # a scheme Dask knows
        if scheme != "tcp":
            return
        host, port = parse_host_port(location)
        if not 0 < int(port) < 65536:
            raise ValueError(f"port {port} is not from 1 to 65535")
    except (ValueError, TypeError) as exc:
        raise ClusterError(
            f"{label}: not a Dask scheduler address such as tcp://HOST:8786 ({exc})"
        ) from None
    deadline = time.monotonic() + seconds
    try:
        with _connect(host, int(port), deadline) as sock:
            (length,) = struct.unpack("Q", _receive(sock, 8, deadline))
            if not 8 <= length <= HANDSHAKE_BYTES:
                raise ClusterError(
                    f"{label}: not a Dask scheduler: its first message claims {length} bytes "
                    f"(a Dask handshake has at most {HANDSHAKE_BYTES})"
                )
            body = _receive(sock, length, deadline)
    except TimeoutError:
        raise ClusterError(
            f"{label}: no Dask scheduler answered within {seconds:g} s (is it the scheduler's "
            f"port, 8786 by default? {TIMEOUT_VARIABLE} sets the wait)"
        ) from None
    except (EOFError, ConnectionResetError):
        raise ClusterError(
            f"{label}: not a Dask scheduler: the server closed the connection without a Dask "
            "handshake"
        ) from None
    except ConnectionError as exc:
        raise ClusterError(
            f"{label}: cannot reach a Dask scheduler within {seconds:g} s: {failure_reason(exc)}"
        ) from None
    except OSError as exc:  # an unknown host, no route
        why = failure_reason(exc)
        raise ClusterError(f"{label}: cannot reach a Dask scheduler: {why}") from None
    if not isinstance(_handshake(body), dict):
        raise ClusterError(
            f"{label}: not a Dask scheduler: its first message is not a Dask handshake"
        )


def _connect(host: str, port: int, deadline: float) -> socket.socket:
    """A TCP connection to ``host:port``, retried while refused until ``deadline``
    (time.monotonic, s); TimeoutError when it passes."""
    pause = 0.02
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        try:
            return socket.create_connection((host, port), timeout=left)
        except ConnectionRefusedError:
            if deadline - time.monotonic() <= pause:
                raise
            time.sleep(pause)
            pause = min(2 * pause, 0.5)


def _receive(sock: socket.socket, count: int, deadline: float) -> bytes:
    """Exactly ``count`` bytes from ``sock`` before ``deadline`` (time.monotonic, s):
    TimeoutError when it passes, EOFError when the server closes first."""
    chunks, got = [], 0
    while got < count:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        sock.settimeout(left)
        chunk = sock.recv(min(count - got, 65536))
        if not chunk:
            raise EOFError
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _handshake(body: bytes) -> Any:
    """The message of a Dask frame set ``body`` (after its length): a count of frames, their
    lengths (uint64 each) and the frames, the first a msgpack message; None when ``body``
    is not one. Plain msgpack: nothing in it is unpickled."""
    import msgpack

    try:
        (frames,) = struct.unpack_from("Q", body)
        if not 1 <= frames <= len(body) // 8 - 1:
            return None
        lengths = struct.unpack_from(f"{frames}Q", body, 8)
        start = 8 * (1 + frames)
        if start + sum(lengths) > len(body):
            return None
        return msgpack.unpackb(body[start : start + lengths[0]], raw=False, use_list=False)
    except (struct.error, ValueError, TypeError, msgpack.UnpackException):
        return None


def failure_reason(exc: BaseException) -> str:
    """What Dask's exception ``exc`` means, in a line."""
    aio = sys.modules.get("asyncio")  # not imported for this: Dask's loop has loaded it
    if isinstance(exc, (CancelledError, *((aio.CancelledError,) if aio else ()))):
        groups = getattr(exc, "error_groups", None)  # several futures: the largest group's
        why = getattr(exc, "reason", None) or (groups[0].reason if groups else "")
        if "connection-lost" in why:
            return "the connection to the Dask scheduler was lost"
        if why in ("lost dependencies", "already forgotten"):  # its data went with a worker
            return f"a Dask worker that held the work's data left ({why})"
        return f"the Dask scheduler cancelled the work ({why or 'no reason given'})"
    if type(exc).__name__ == "KilledWorker":
        tries = getattr(exc, "allowed_failures", None)
        many = f" ({tries + 1} workers)" if isinstance(tries, int) else ""
        return f"every Dask worker that ran a task died{many}; see the workers' logs"
    if isinstance(exc, SpectralError):
        return str(exc)
    if isinstance(exc, OSError) and getattr(exc, "strerror", None):
        return exc.strerror
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def require_workers(client: Any, seconds: float) -> int:
    """The number of workers of ``client``'s cluster, once it has one; a ClusterError
    when none joins within ``seconds`` (s) or the scheduler stops answering."""
    label = scheduler_label(client)
    deadline = time.monotonic() + seconds
    while True:
        count = _workers(client, seconds)
        if count:
            return count
        if time.monotonic() >= deadline:
            raise ClusterError(
                f"{label}: no Dask worker joined within {seconds:g} s; start one (dask worker "
                f"{client.scheduler.address}) or use another --scheduler"
            )
        time.sleep(min(0.1, seconds))


def _workers(client: Any, seconds: float) -> int:
    """Workers the scheduler knows of, asked within ``seconds`` (s)."""
    if client.status != "running":  # reconnecting or closed: the scheduler was lost
        raise ClusterError(
            f"{scheduler_label(client)}: the connection to the Dask scheduler was lost"
        )
    try:
        return len(client.nthreads(callback_timeout=seconds))
    except Exception as exc:
        raise ClusterError(f"{scheduler_label(client)}: {failure_reason(exc)}") from None


def completed(client: Any, futures: Sequence, seconds: float) -> Iterator[Any]:
    """``futures`` of ``client`` as they finish, each with its result, as
    ``(future, result)``; waiting as long as the cluster works on them, which is checked
    every :data:`POLL_SECONDS`. A ClusterError when the scheduler is lost, when no worker
    has been there for ``seconds`` (s), or when a task failed (with its exception)."""
    from distributed import wait

    label = scheduler_label(client)
    pending = list(futures)
    alone_since = None  # when the cluster was last seen without a worker
    while pending:
        try:
            done, left = wait(pending, timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
        except TimeoutError:  # nothing finished yet: is anyone still working?
            if _workers(client, seconds):
                alone_since = None
            elif alone_since is None:
                alone_since = time.monotonic()
            elif time.monotonic() - alone_since >= seconds:
                raise ClusterError(
                    f"{label}: every Dask worker left and none joined within {seconds:g} s"
                ) from None
            continue
        except Exception as exc:  # cancelled: the scheduler lost
            raise ClusterError(f"{label}: {failure_reason(exc)}") from None
        for future in (f for f in pending if f in done):
            yield future, task_result(future, label)
        pending = list(left)


def task_result(future: Any, label: str) -> Any:
    """``future.result()`` of a finished future; its failure as a ClusterError."""
    try:
        return future.result()
    except ClusterError:
        raise
    except CancelledError as exc:
        raise ClusterError(f"{label}: {failure_reason(exc)}") from None
    except Exception as exc:
        why = failure_reason(exc)
        raise ClusterError(f"{label}: a task failed on a Dask worker: {why}") from None


def _run_dask(func, items: Sequence, scheduler, progress: bool | None, desc: str) -> list:
    from .progress import bar

    seconds = dask_timeout()
    with dask_client(scheduler) as client:
        require_workers(client, seconds)
        # pure=False: every item is its own task even when two items are equal.
        futures = client.map(func, items, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(items)
        finished = completed(client, futures, seconds)
        for future, result in bar(finished, progress, desc, total=len(futures)):
            results[index[future.key]] = result
        return results

"""Where the numba options and the thread policy live, once for every compiled kernel.

Every kernel module compiles with :data:`JIT` (functions called per batch) or
:data:`DEVICE` (functions called once per ray or vertex, inlined by LLVM into their
callers). Importing this module imports no numba and configures nothing: numba's own
settings (``NUMBA_CACHE_DIR``, ``NUMBA_NUM_THREADS``, ``NUMBA_THREADING_LAYER``) stay the
user's, and the one process-wide choice the project makes for its parallel kernels (a
fork-safe threading layer) is made by :func:`parallel_launch`, at the first parallel
launch, and only where the user set none.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

from .errors import SpectralError

JIT: dict[str, object] = {"cache": True, "error_model": "numpy", "nogil": True}
"""numba options of every compiled kernel: cached on disk (``NUMBA_CACHE_DIR`` or beside
the module), numpy's error model (0/0 is nan, no ZeroDivisionError), the GIL released so
tile and ray threads run side by side."""

DEVICE: dict[str, object] = {**JIT, "_nrt": False}
"""Options of functions called once per ray or vertex: as :data:`JIT`, without reference
counting of their array arguments (numba counts them atomically at every call: 3x the cost
of a ray); they allocate nothing."""

TILE_THREADS_VARIABLE = "SPECTRAL_TILE_THREADS"


def tile_threads() -> int:
    """Threads that render tiles (or develop sensor bands) at once:
    ``SPECTRAL_TILE_THREADS`` if set, else one per core this process may run on."""
    given = os.environ.get(TILE_THREADS_VARIABLE, "").strip()
    if given:
        try:
            count = int(given)
        except ValueError:
            count = 0
        if count < 1:
            raise SpectralError(
                f"{TILE_THREADS_VARIABLE}={given!r}: expected a whole number of threads >= 1"
            )
        return count
    return max(1, len(os.sched_getaffinity(0)))


def kernel_threads() -> int:
    """Threads the ray and path kernels run on: ``NUMBA_NUM_THREADS`` (numba's setting;
    default, one per core)."""
    from numba import config

    return max(1, int(config.NUMBA_NUM_THREADS))


_pool: tuple[int, int, ThreadPoolExecutor] | None = None
_pool_lock = threading.Lock()


def kernel_pool(count: int) -> ThreadPoolExecutor:
    """The process's pool of ``count`` threads for chunks of ray and path kernels (a forked
    child makes its own: the parent's threads do not exist there)."""
    global _pool
    with _pool_lock:
        if _pool is None or _pool[0] != os.getpid() or _pool[1] != count:
            _pool = (os.getpid(), count, ThreadPoolExecutor(count, "spectral-kernels"))
        return _pool[2]


_LAUNCH = threading.Lock()


@contextlib.contextmanager
def parallel_launch() -> Iterator[None]:
    """Hold around every launch of a ``parallel=True`` kernel: one launch at a time (numba's
    fork-safe layer does not take launches from several threads at once), and before the
    first one numba's threading layer becomes the fork-safe one (so forked and Dask
    workers can launch too) unless ``NUMBA_THREADING_LAYER`` names one. numba reads the
    setting at its first parallel launch, process-wide."""
    with _LAUNCH:
        if not os.environ.get("NUMBA_THREADING_LAYER"):
            from numba import config

            if config.THREADING_LAYER == "default":
                config.THREADING_LAYER = "forksafe"
        yield

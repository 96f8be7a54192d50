"""The backend decision, the numba options and the thread policy, once for every kernel.

**Backend.** Every stage of a render (the ray engine, the direct integrator's tile shading,
the path kernel) runs either on its numpy reference or on its compiled numba kernel, and
one rule decides which, once per render (:func:`decide_backend`; the render carries the
answer in its request): ``SPECTRAL_BACKEND=numpy|compiled`` forces one (``auto``, or
unset: the rule); else a render of fewer than :data:`FIRST_COMPILE_SAMPLES` camera samples
runs on numpy while the kernels it needs are neither compiled in this process nor in
numba's on-disk cache (their first compile takes longer than numpy takes for such a
render), a render smaller still (its integrator's ``numpy_sooner``) runs on numpy until
numba has run in this process (any of its kernels dispatched: numba's set-up, even from
the cache, takes 0.15-0.3 s), and every other render runs compiled. numba is a required
dependency (wheels for every platform the package supports): numpy is the reference
backend, not a fallback for a missing install.

**Kernels.** Every kernel module compiles with :data:`JIT` (functions called per batch) or
:data:`DEVICE` (functions called once per ray or vertex, inlined by LLVM into their
callers), through this module's :func:`njit`: numba's, with its on-disk cache made safe
for the project's kernels alone. A cache that cannot be read (garbage, truncated or empty
index or data files, another machine's code) is recompiled over; where numba finds no
writable cache location (``NUMBA_CACHE_DIR``, the package's ``__pycache__`` folders, the
user's cache folder: a read-only install with an unwritable home), the kernels compile in
each process instead of failing at import; and a compiled kernel that cannot be saved is
used all the same. Each of these says so in one line on stderr, once per process.
Importing this module imports no numba and configures nothing: numba's own settings
(``NUMBA_CACHE_DIR``, ``NUMBA_NUM_THREADS``, ``NUMBA_THREADING_LAYER``) stay the user's,
and the one process-wide choice the project makes for its parallel kernels (a fork-safe
threading layer) is made by :func:`parallel_launch`, at the first parallel launch, and
only where the user set none. The ``spectral`` command (its own process, no user kernels)
also has numba's set-up leave out its BLAS probe (:func:`leave_out_blas_probe`).
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import hashlib
import inspect
import os
import re
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from .errors import SpectralError

T = TypeVar("T")

JIT: dict[str, object] = {"cache": True, "error_model": "numpy", "nogil": True}
"""numba options of every compiled kernel: cached on disk (``NUMBA_CACHE_DIR`` or beside
the module), numpy's error model (0/0 is nan, no ZeroDivisionError), the GIL released so
tile and ray threads run side by side."""

DEVICE: dict[str, object] = {
    **JIT,
    "_nrt": False,
    "no_cpython_wrapper": True,
    "no_cfunc_wrapper": True,
}
"""Options of functions called once per ray or vertex, from compiled kernels only: as
:data:`JIT`, without reference counting of their array arguments (numba counts them
atomically at every call: 3x the cost of a ray; they allocate nothing), and without the
wrappers that let Python or C call them (numba builds both for each of the few hundred,
which the kernels inline: a first path render's compile takes 0.68x the time without them,
and its peak memory 80 MiB less). Such a function cannot be called from Python (numba's
dispatcher would jump to a wrapper that is not there): a test calls it through a small
``@njit`` wrapper, as the kernels do."""

_SAID: set[str] = set()
_SAID_LOCK = threading.Lock()


def _say_once(kind: str, line: str) -> None:
    """Print ``line`` on stderr unless a line of this ``kind`` was printed before."""
    import sys

    with _SAID_LOCK:
        if kind in _SAID:
            return
        _SAID.add(kind)
    print(line, file=sys.stderr, flush=True)


_LEAN = False
_LEAN_LOCK = threading.Lock()
_BLAS_PROBE = "scipy.linalg.cython_blas"


def leave_out_blas_probe() -> None:
    """Have numba's set-up in this process skip its BLAS probe: numba imports
    ``scipy.linalg.cython_blas`` (all of ``scipy.linalg``: about 13 MiB of peak RSS and
    0.2 CPU s) when its array functions load, only to choose how ``np.correlate`` and
    ``np.convolve`` form inner products; the project's kernels use neither, and ``np.dot``
    still finds BLAS when a kernel uses it (it asks again when it compiles). Called by the
    command line's :func:`spectral.cli.main`, whose commands run no kernels but the
    project's; a library user's numba keeps its own set-up."""
    global _LEAN, _COMMAND
    _LEAN = _COMMAND = True


_COMMAND = False
NUMBA_CONFIG_FILE = ".numba_config.yaml"
"""numba's settings file, read from the working folder when numba is imported."""


@contextlib.contextmanager
def _held_absent(module: str, hold: bool = True) -> Iterator[None]:
    """Within the block (when ``hold``), importing ``module`` fails (a None in
    ``sys.modules``); after it the module is importable again."""
    if hold:
        sys.modules[module] = None
    try:
        yield
    finally:
        if hold and module in sys.modules and sys.modules[module] is None:
            del sys.modules[module]


def _import_numba() -> None:
    """Import numba, in the command (:func:`leave_out_blas_probe`) without PyYAML where
    the working folder holds no :data:`NUMBA_CONFIG_FILE`: numba imports PyYAML at its
    start-up only to read that file (0.01-0.015 s of a command)."""
    if "numba" in sys.modules:
        return
    hold = _COMMAND and "yaml" not in sys.modules and not os.path.isfile(NUMBA_CONFIG_FILE)
    with _held_absent("yaml", hold):
        import numba  # noqa: F401


def _lean_numba() -> None:
    """With :func:`leave_out_blas_probe`, numba's array functions loaded once while the
    probe's module is held absent (a None in ``sys.modules`` fails its import), then the
    module is importable again; nothing once scipy.linalg or those functions are loaded."""
    global _LEAN
    with _LEAN_LOCK:
        if not _LEAN:
            return
        _LEAN = False
        if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
            return
        with _held_absent(_BLAS_PROBE):
            import numba.np.arraymath  # noqa: F401


def njit(*args, **options):
    """numba's ``njit`` (same arguments) for the project's kernels: with ``cache=True``
    the dispatcher's on-disk cache is :func:`_guarded_cache_type`'s, which recompiles over
    an unreadable cache and keeps a kernel it cannot save, and which is left out, with a
    note, where numba has no writable cache location (see the module text)."""
    _import_numba()
    from numba import njit as numba_njit

    cache = bool(options.pop("cache", False))
    if not cache:  # it compiles on its first call: numba's full set-up, lean
        _lean_numba()

    def decorate(function):
        dispatcher = numba_njit(**options)(function)
        if cache and hasattr(dispatcher, "_cache"):  # not under NUMBA_DISABLE_JIT
            try:
                dispatcher._cache = _guarded_cache_type()(dispatcher.py_func)
            except RuntimeError as exc:  # numba: "cannot cache function …: no locator"
                _lean_numba()  # it compiles in this process: numba's full set-up, lean
                _say_once(
                    "no-locator",
                    f"spectral: note: numba has no writable cache location ({exc}; it tries "
                    "NUMBA_CACHE_DIR, the package's __pycache__ folders and the user's cache "
                    "folder): the kernels compile in every process; set NUMBA_CACHE_DIR to a "
                    "writable folder to keep them",
                )
        return dispatcher

    if args and callable(args[0]) and not options:
        return decorate(args[0])
    return decorate


_FROM_IMPORT = re.compile(r"^from (\.+)([\w.]*) import \(?([\w, ]*)", re.MULTILINE)


def kernel_source_files(root: Path) -> list[Path]:
    """The sources the compiled kernels under package folder ``root`` are made of, sorted:
    every ``*_kernel.py`` and ``kernels.py`` file, and each package module those import
    names from (device functions inlined into the kernels, constants and records frozen
    into their machine code, the numba options)."""
    kernels = set()
    for folder, subfolders, names in os.walk(root):
        subfolders[:] = [d for d in subfolders if d != "__pycache__"]  # numba's files
        kernels.update(
            Path(folder, n) for n in names if n.endswith("_kernel.py") or n == "kernels.py"
        )
    files = set(kernels)
    for file in kernels:
        for dots, module, names in _FROM_IMPORT.findall(file.read_text(encoding="utf-8")):
            base = file.parent
            for _ in range(len(dots) - 1):
                base = base.parent
            target = base.joinpath(*module.split(".")) if module else base
            candidates = [target.with_suffix(".py"), target / "__init__.py"]
            if not module:  # from . import a, b: modules of the package
                candidates += [base / f"{name.strip()}.py" for name in names.split(",")]
            files.update(c for c in candidates if c.is_file() and root in c.parents)
    return sorted(files)


def sources_digest(root: Path) -> str:
    """A digest of :func:`kernel_source_files` (their paths under ``root`` and contents)."""
    digest = hashlib.sha256()
    for file in kernel_source_files(root):
        digest.update(file.relative_to(root).as_posix().encode() + b"\0")
        digest.update(file.read_bytes() + b"\0")
    return digest.hexdigest()[:20]


@functools.cache
def kernel_sources_digest() -> str:
    """:func:`sources_digest` of this package, once per process. It is part of every cached
    kernel's key (:func:`_guarded_cache_type`): numba's cache checks a kernel's own source
    file alone, so an edit to a module whose device functions are inlined into kernels of
    other files (``bsdf_kernel.py`` into ``direct_kernel.py`` and ``path_kernel.py``) left
    their cached machine code stale, used without a word."""
    return sources_digest(Path(__file__).resolve().parent)


RUNTIME_FORMAT = 1
"""Layout of a cached runtime file (:func:`initialize_runtime`)."""


def initialize_runtime(target_context, folder: Path) -> None:
    """numba's runtime (its reference counting and allocation, which compiled kernels call
    into) set up as ``numba.core.runtime.rtsys.initialize`` does, with its compiled
    functions read from an object file in ``folder`` (the kernel cache's) where an earlier
    process left one. numba compiles them from LLVM IR in every process: 0.04 s, and LLVM's
    optimiser touches about 27 MiB of its library's pages, a sixth of a warm path render's
    peak memory. The file is keyed by numba's and llvmlite's versions and the CPU code is
    made for, holds a SHA-256 of its contents (anything else is compiled over), and is
    written whole; a folder it cannot be written to only costs the compile. With
    ``NUMBA_DEBUG_NRT`` (whose functions print and take other arguments) numba compiles
    them as always."""
    from llvmlite import binding as ll
    from numba.core import config
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import _nrt_python, nrtdynmod, rtsys

    with global_compiler_lock:
        if rtsys._init:
            return
        if config.NRT_STATS:
            _nrt_python.memsys_enable_stats()
        for name, address in _nrt_python.c_helpers.items():  # as numba names them
            ll.add_symbol(name if name.startswith("_") else "NRT_" + name, address)
        if config.DEBUG_NRT:  # its debugging builds change the functions: numba's own
            rtsys._library = nrtdynmod.compile_nrt_functions(target_context)
        else:
            rtsys._library = _cached_runtime(target_context, folder)
        rtsys._init = True


def _cached_runtime(target_context, folder: Path):
    """numba's runtime library, from its object file in ``folder``, else compiled (as
    ``nrtdynmod.compile_nrt_functions`` does, its object code kept) and saved there
    (:func:`initialize_runtime`)."""
    import pickle

    from numba.core.runtime import nrtdynmod

    codegen = target_context.codegen()
    key = repr((RUNTIME_FORMAT, _versions(), codegen.magic_tuple()))
    path = folder / f"numba-runtime-{hashlib.sha256(key.encode()).hexdigest()[:16]}.bin"
    with contextlib.suppress(OSError, ValueError):
        raw = path.read_bytes()
        digest, payload = raw[:32], raw[32:]
        if digest == hashlib.sha256(payload).digest():
            return _library_of_object_code(codegen, pickle.loads(payload))
    module, library = nrtdynmod.create_nrt_module(target_context)
    library.enable_object_caching()
    library.add_ir_module(module)
    library.finalize()
    payload = pickle.dumps(library.serialize_using_object_code(), protocol=4)
    from .files import write_whole

    with contextlib.suppress(OSError):
        write_whole(path, lambda f: f.write(hashlib.sha256(payload).digest() + payload), "wb")
    return library


def _versions() -> tuple[str, str]:
    import llvmlite
    import numba

    return numba.__version__, llvmlite.__version__


@contextlib.contextmanager
def _bitcode_parsed_lazily(codegen) -> Iterator[None]:
    """While a cached kernel is read, ``codegen`` rebuilds its library from the object
    code alone (:func:`_library_of_object_code`)."""
    from numba.core.compiler_lock import global_compiler_lock

    with global_compiler_lock:  # numba's loads hold it already: no other load sees this
        codegen.unserialize_library = functools.partial(_library_of_object_code, codegen)
        try:
            yield
        finally:
            del codegen.unserialize_library


def _library_of_object_code(codegen, serialized: tuple):
    """numba's ``unserialize_library`` of a cached kernel (its object code and its LLVM
    bitcode), without parsing the bitcode until a kernel compiled in this process links
    against it: numba parses it on every load to learn the names the object code defines
    (0.05-0.08 s for the path kernel's 1.2 MB, half a path render's kernel loads), names
    read here from the object's symbol table. Anything but a 64-bit little-endian ELF
    object (macOS, Windows) goes through numba's own load."""
    name, kind, data = serialized
    symbols = elf_defined_symbols(data[0]) if kind == "object" else None
    if symbols is None:
        return type(codegen).unserialize_library(codegen, serialized)
    from llvmlite import binding as ll

    object_code, bitcode = data
    library = codegen.create_library(name)
    library.enable_object_caching()
    library._set_compiled_object(object_code)
    library._finalize_final_module()
    codegen._engine._defined_symbols |= symbols

    def module_for_linking():
        if library._shared_module is None:
            library._shared_module = ll.parse_bitcode(bitcode)
        return library._shared_module

    library._get_module_for_linking = module_for_linking
    return library


def elf_defined_symbols(code: bytes) -> set[str] | None:
    """The global and weak symbols a 64-bit little-endian ELF object defines (its symbol
    table's entries in a section), or None for any other object format."""
    import struct

    if code[:4] != b"\x7fELF" or code[4:6] != b"\x02\x01":
        return None
    (table,) = struct.unpack_from("<Q", code, 0x28)
    size, count = struct.unpack_from("<HH", code, 0x3A)
    # (type, offset, size, link) of each section header
    sections = [struct.unpack_from("<4xI16xQQI", code, table + i * size) for i in range(count)]
    names = set()
    for kind, offset, length, link in sections:
        if kind != 2:  # SHT_SYMTAB
            continue
        strings = sections[link][1]
        for at in range(offset, offset + length, 24):  # Elf64_Sym
            name, info, _, section = struct.unpack_from("<IBBH", code, at)
            if info >> 4 in (1, 2) and section != 0:  # STB_GLOBAL, STB_WEAK; defined
                start = strings + name
                names.add(code[start : code.index(b"\0", start)].decode())
    return names


@functools.cache
def _guarded_cache_type():
    """numba's per-function cache, guarded: an overload it cannot load (any error reading
    or rebuilding it) is compiled again, its index removed so the new one is written
    whole; one it cannot save is used all the same. A note on stderr says each, once."""
    from numba.core.caching import FunctionCache

    class GuardedCache(FunctionCache):
        def _index_key(self, sig, codegen):
            return (*super()._index_key(sig, codegen), kernel_sources_digest())

        def load_overload(self, sig, target_context):
            # numba's own load first installs every typing and lowering registry
            # (target_context.refresh(): importing numba.np's array functions and the
            # rest, about 0.06-0.1 s, most of a command's numba set-up), which a kernel
            # read from the cache never uses; it needs only the runtime its code calls
            # into. A miss compiles, and numba's compiler refreshes the context itself.
            initialize_runtime(target_context, Path(self._cache_path))
            cres = None  # also when the guard swallows a spurious I/O error (Windows)
            try:
                with (
                    self._guard_against_spurious_io_errors(),
                    _bitcode_parsed_lazily(target_context.codegen()),
                ):
                    cres = self._load_overload(sig, target_context)
            except Exception as exc:  # garbage, truncated, empty: numba's pickles fail
                index = self._cache_file._index_path
                with contextlib.suppress(OSError):
                    os.remove(index)
                what = os.path.basename(index).removesuffix(".nbi")
                told = " ".join(str(exc).split())  # one line (pickle's messages wrap)
                _say_once(
                    "unreadable",
                    f"spectral: note: numba's kernel cache in {self._cache_path} is unreadable "
                    f"({what}: {type(exc).__name__}: {told}); compiling the kernels again and "
                    "caching them anew",
                )
                cres = None
            if cres is None:  # numba compiles it next: its full set-up, lean
                _lean_numba()
            return cres

        def save_overload(self, sig, data):
            try:
                super().save_overload(sig, data)
            except Exception as exc:
                _say_once(
                    "unsaved",
                    f"spectral: note: cannot save compiled kernels in numba's cache "
                    f"{self._cache_path} ({type(exc).__name__}: {exc}); they compile again "
                    "in the next process",
                )

    return GuardedCache


BACKEND_VARIABLE = "SPECTRAL_BACKEND"
BACKENDS = ("numpy", "compiled")
"""The backends; ``SPECTRAL_BACKEND`` takes these and ``auto`` (the rule)."""

FIRST_COMPILE_SAMPLES = 1 << 20
"""Camera samples (pixels × samples per pixel) from which a render is worth a first
compile: below it, numpy finishes sooner than numba compiles (the demo's renders: 640×480
frames, the Cornell box's 2 × 128×128×16)."""


def forced_backend() -> str | None:
    """The backend ``SPECTRAL_BACKEND`` forces ("numpy" or "compiled"), None when it is
    unset or ``auto``."""
    name = os.environ.get(BACKEND_VARIABLE, "").strip().lower()
    if name in ("", "auto"):
        return None
    if name not in BACKENDS:
        raise SpectralError(
            f"environment variable {BACKEND_VARIABLE}={name!r}: expected one of auto, "
            + ", ".join(BACKENDS)
        )
    return name


def decide_backend(
    camera_samples: int | None,
    kernels: Sequence[object] | Callable[[], Sequence[object]] = (),
    numpy_sooner: int = 0,
) -> str:
    """The backend ("numpy" or "compiled") of a render of ``camera_samples`` camera samples
    that needs the numba dispatchers ``kernels`` (or a function giving them, called only
    when the rule needs them) — the one rule (module notes). ``camera_samples`` None: no
    size to weigh (compiled unless forced). ``numpy_sooner``: below this many samples numpy
    finishes the whole render before numba has set itself up (its first dispatch in a
    process, from the cache too), so such a render runs on numpy until numba has run in
    this process — any of ``kernels`` dispatched: once it is up, loading an integrator's
    other kernels from the cache takes a few hundredths of a second. Without numba
    imported nothing has run, and the kernels are not looked up (importing numba and the
    kernel modules alone takes about 0.45 s)."""
    forced = forced_backend()
    if forced is not None:
        return forced
    if camera_samples is None:
        return "compiled"
    if camera_samples < numpy_sooner and not _numba_has_run(kernels):
        return "numpy"
    if camera_samples >= FIRST_COMPILE_SAMPLES:
        return "compiled"
    return "compiled" if compiled_or_cached(*_listed(kernels)) else "numpy"


def _listed(kernels) -> Sequence[object]:
    return kernels() if callable(kernels) else kernels


@dataclass(frozen=True)
class KernelForm:
    """One specialisation of a numba dispatcher, for :func:`compiled_or_cached`: the
    signatures whose arguments named in ``none`` are NoneType where True and another type
    where False (the path kernel's ``films`` and ``non_phong``: a form compiled for one
    scene is not at hand for a scene that needs another)."""

    dispatcher: object
    none: tuple[tuple[str, bool], ...]

    @functools.cached_property
    def _positions(self) -> tuple[tuple[int, bool], ...]:
        """(argument position, whether NoneType) of each of ``none``."""
        names = list(inspect.signature(self.dispatcher.py_func).parameters)
        return tuple((names.index(name), is_none) for name, is_none in self.none)

    def matches(self, args: Sequence[object]) -> bool:
        """Whether a signature's argument types ``args`` are this form's."""
        from numba.core import types

        return all(isinstance(args[i], types.NoneType) == is_none for i, is_none in self._positions)


def _dispatcher_and_form(kernel) -> tuple[object, KernelForm | None]:
    return (kernel.dispatcher, kernel) if isinstance(kernel, KernelForm) else (kernel, None)


def _numba_has_run(kernels) -> bool:
    """Whether numba has dispatched any of ``kernels`` in this process (so its set-up is
    paid); False without looking them up while numba is not even imported."""
    if callable(kernels) and "numba" not in sys.modules:
        return False
    return any(_dispatcher_and_form(k)[0].signatures for k in _listed(kernels))


def compiled_or_cached(*dispatchers) -> bool:
    """Whether every numba dispatcher's machine code is at hand: compiled in this process
    (it has a signature), or in numba's on-disk cache — an index that numba would load, i.e.
    written by this numba version for the module's current source and holding at least one
    compiled signature (numba's own ``FunctionCache`` names the file); for a
    :class:`KernelForm`, a signature of that form. True for none given."""
    return all(_at_hand(dispatcher) for dispatcher in dispatchers)


def _at_hand(kernel) -> bool:
    dispatcher, form = _dispatcher_and_form(kernel)
    if any(form is None or form.matches(sig) for sig in dispatcher.signatures):
        return True
    index = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if index is None:  # a dispatcher without a cache: only this process compiles it
        return False
    load = getattr(index, "_load_index", None)
    if load is None:  # numba's private layout moved: look for the file
        path = getattr(index, "_index_path", None)
        return bool(path) and os.path.exists(path)
    try:
        # {} when the file is missing, from another numba version or for an older source
        entries = load()
    except Exception:  # unreadable (garbage, truncated, empty): it compiles again
        return False

    def of_form(key) -> bool:
        return form is None or (isinstance(key, tuple) and form.matches(key[0]))

    if not isinstance(dispatcher._cache, _guarded_cache_type()):
        return any(of_form(key) for key in entries)
    # an entry made from the kernels' present sources (older ones stay in the index)
    digest = kernel_sources_digest()
    return any(isinstance(key, tuple) and key[-1:] == (digest,) and of_form(key) for key in entries)


_ANNOUNCE: contextvars.ContextVar[bool] = contextvars.ContextVar("spectral_announce", default=True)


@contextlib.contextmanager
def compiles_announced(announce: bool) -> Iterator[None]:
    """Within the block, :func:`compile_notice` says nothing when ``announce`` is False
    (``spectral compile``, which is the compile the notice would point to)."""
    token = _ANNOUNCE.set(announce)
    try:
        yield
    finally:
        _ANNOUNCE.reset(token)


@contextlib.contextmanager
def compile_notice(
    what: str, about_cpu_s: float, kernels: Sequence[object], progress: bool | None
) -> Iterator[bool]:
    """Around work that compiles ``kernels`` on first use: where any of them is not at
    hand, one line on stderr says what compiles, about how long it takes (``about_cpu_s``,
    CPU s; numba compiles on one core, so about as many seconds of wall time) and that it
    happens once per installation, then an elapsed-time line while it runs (hidden with
    ``progress`` False; on a terminal only with None); a compile announced within it (the
    BVH's builders, under a first render's) says nothing more. Yields whether it compiles."""
    if compiled_or_cached(*kernels):
        yield False
        return
    if not _ANNOUNCE.get():
        yield True
        return
    import sys

    from .progress import activity

    print(
        f"spectral: compiling {what} for this machine, about {about_cpu_s:.0f} CPU s; once per "
        "installation (numba's cache keeps them; `spectral compile` does it ahead of time)",
        file=sys.stderr,
        flush=True,
    )
    token = _ANNOUNCE.set(False)  # one notice: the compiles within this one are its own
    try:
        with activity("compiling kernels", progress):
            yield True
    finally:
        _ANNOUNCE.reset(token)


_ABANDONED = threading.Event()


def run_interruptibly(work: Callable[[], T]) -> T:
    """``work()`` (a first compile) on a helper thread while the main thread waits, so that
    SIGTERM, SIGHUP and SIGINT act at once: Python runs signal handlers in the main thread
    between bytecodes, and a compile spends up to a minute in single calls into LLVM. The
    handler's exception leaves the wait and the helper is abandoned
    (:func:`work_abandoned`: the command then exits without waiting for it). Outside the
    main thread, ``work()`` runs in place."""
    if threading.current_thread() is not threading.main_thread():
        return work()
    box: dict[str, object] = {}
    done = threading.Event()
    context = contextvars.copy_context()  # the caller's settings (progress, announcements)

    def run() -> None:
        try:
            box["value"] = context.run(work)
        except BaseException as exc:  # handed to the main thread
            box["error"] = exc
        finally:
            done.set()

    threading.Thread(target=run, name="spectral-compile", daemon=True).start()
    try:
        done.wait()  # interruptible: a signal's handler runs here
    except BaseException:
        _ABANDONED.set()
        raise
    if "error" in box:
        raise box["error"]  # type: ignore[misc]
    return box["value"]  # type: ignore[return-value]


def work_abandoned() -> bool:
    """Whether a :func:`run_interruptibly` helper was left running by a signal."""
    return _ABANDONED.is_set()


def kernel_record(record_type, schema: dict[str, str], **values):
    """``record_type(**values)`` — a named tuple of a kernel's tables, made by name and
    checked against ``schema`` (field → ``"f8 2"``: dtype code and number of dimensions of
    a C-contiguous array, or ``"f8"``/``"i8"``/``"u8"`` alone for a scalar): a missing,
    extra or mistyped field is a TypeError that names it, before numba would quietly
    compile a second signature or read one array as another."""
    fields = tuple(record_type._fields)
    if set(values) != set(fields) or set(schema) != set(fields):
        missing = sorted(set(fields) - set(values))
        extra = sorted(set(values) - set(fields))
        raise TypeError(f"{record_type.__name__}: missing {missing}, unknown {extra}")
    import numpy as np

    for name, spec in schema.items():
        code, *dims = spec.split()
        value = values[name]
        if dims:
            ok = (
                isinstance(value, np.ndarray)
                and value.dtype == np.dtype(code)
                and value.ndim == int(dims[0])
                and value.flags.c_contiguous
            )
            got = (
                f"{value.dtype} {value.ndim}-D"
                if isinstance(value, np.ndarray)
                else type(value).__name__
            )
        else:
            ok = isinstance(value, np.generic | int | float) and np.asarray(value).dtype.kind == (
                np.dtype(code).kind
            )
            got = type(value).__name__
        if not ok:
            wanted = f"{spec} (C-contiguous)" if dims else f"a {spec} scalar"
            raise TypeError(f"{record_type.__name__}.{name}: expected {wanted}, found {got}")
    return record_type(**values)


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
    return usable_cores()


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the system has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


_TILE_THREAD = threading.local()


def share_cores(threads: int) -> None:
    """Say that the calling thread is one of ``threads`` that render tiles side by side
    (:func:`spectral.renderer.render.run_tiles` says it on each of its threads), so that
    its kernels take their share of the cores (:func:`kernel_threads`)."""
    _TILE_THREAD.sharing = max(1, int(threads))


def all_kernel_threads() -> int:
    """``NUMBA_NUM_THREADS`` (numba's setting; default, one per core): the size of the
    kernels' thread pool (:func:`kernel_pool`)."""
    from numba import config

    return max(1, int(config.NUMBA_NUM_THREADS))


def kernel_threads() -> int:
    """Threads one call of a ray or path kernel is split over: :func:`all_kernel_threads`,
    divided among the tile loop's threads on one of them (with a thread per core the
    kernels run on the calling thread: splitting them again over the cores handed each
    piece to a pool thread and back, while the cores were busy with the other tiles; the
    Cornell box path render 0.92x the time, the 1080p direct command 0.86x)."""
    return max(1, all_kernel_threads() // getattr(_TILE_THREAD, "sharing", 1))


_pool: tuple[int, int, ThreadPoolExecutor] | None = None
_pool_lock = threading.Lock()


def kernel_pool() -> ThreadPoolExecutor:
    """The process's pool of :func:`all_kernel_threads` threads, shared by every tile
    thread's calls, for chunks of ray and path kernels (a forked child makes its own: the
    parent's threads do not exist there)."""
    global _pool
    count = all_kernel_threads()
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

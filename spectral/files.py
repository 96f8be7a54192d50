"""Writing output files safely: checked up front, written to temporaries, renamed together.

An :class:`OutputSet` holds every output of one command. Each output is declared before any
work (:meth:`OutputSet.file`, :meth:`OutputSet.folder`): its name, its folder, that it is no
folder, not read-only, not another output of the set and not one of the command's inputs.
Writers then write each file into a temporary file beside its target
(:func:`atomic_output` joins the set that is active); only when every output is written
are they renamed into place, one after the other, with SIGINT, SIGTERM and SIGHUP held
back meanwhile. What is guaranteed:

- a failure (error, exception, SIGINT, or SIGTERM/SIGHUP while :func:`signals_raise` is in
  force, as it is for the whole ``spectral`` command) before the renames leaves nothing
  new: every temporary file is removed, and folders the set created are removed again;
- a rename failing part-way (the file system refusing the last step, or any exception)
  undoes the renames
  already made: new files are removed, replaced files get their old contents back (kept
  as a hard link while renaming; where the file system has no hard links they cannot be
  restored and the message says so);
- a process killed outright (SIGKILL, power loss) can leave ``.NAME.XXXXXXXX.SUFFIX``
  temporaries beside the targets, never a truncated target.

Without an active set, :func:`atomic_output` writes one file the same way.

Reading: every input is opened by :func:`open_input` (regular files only, a size bound
per kind of input; an input of the active set, refused if it is one of its outputs) and
text is decoded by :func:`decode_text` (UTF-8, a BOM accepted, a
located error for other bytes).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import secrets
import signal
import stat
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from .errors import SpectralError

# The signals after which a command cleans up and stops (SIGHUP and SIGTERM would kill the
# process without running any cleanup if left to their default action).
_STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)
)
_RAISING_SIGNALS = tuple(s for s in _STOP_SIGNALS if s != getattr(signal, "SIGINT", None))

# The output sets being written, innermost last; per thread (and task), so that writers
# in a worker thread never join the main thread's set.
_active: contextvars.ContextVar[tuple[OutputSet, ...]] = contextvars.ContextVar(
    "spectral_output_sets", default=()
)


class ReplacesInput(SpectralError):
    """An output of a command names a file the command reads."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived; raised in the main thread like KeyboardInterrupt for SIGINT,
    so that ``finally`` blocks remove temporary files."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    def __str__(self) -> str:
        return signal.Signals(self.signum).name


# Critical sections (the final renames, making and removing temporaries) open in the main
# thread, and the stop signals that came meanwhile (in arrival order). Python runs signal
# handlers in the main thread whichever thread the signal was delivered to, so deferring
# them there covers every thread (a mask per thread, pthread_sigmask, did not: a SIGTERM
# delivered to OpenEXR's or numba's threads still raised inside the renames).
_held_depth = 0
_pending: list[int] = []


def _raise_terminated(signum, frame) -> None:
    if _held_depth > 0:  # in a critical section: raised when it ends
        if signum not in _pending:
            _pending.append(signum)
        return
    raise Terminated(signum)


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` (in the main thread;
    elsewhere signal handlers cannot be set and the block runs unchanged). Only signals at
    their default action are taken over (an ignored SIGHUP under ``nohup`` stays ignored);
    the previous handlers come back on leaving."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for signum in _RAISING_SIGNALS:
        if signal.getsignal(signum) is signal.SIG_DFL:
            previous[signum] = signal.signal(signum, _raise_terminated)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """Hold back SIGINT, SIGTERM and SIGHUP (they take effect when the block ends), so that
    the renames of a set and the removal of temporaries are not cut short. Their handlers
    become :func:`_raise_terminated` for the block, which records a signal as pending; on
    leaving, the previous handlers come back and each pending signal is acted on as they
    would have (KeyboardInterrupt, :class:`Terminated`, or the default action)."""
    global _held_depth
    if threading.current_thread() is not threading.main_thread():
        yield  # handlers run in the main thread only: nothing arrives here
        return
    saved = {}
    if _held_depth == 0:
        for signum in _STOP_SIGNALS:
            handler = signal.getsignal(signum)
            if handler not in (signal.SIG_IGN, None, _raise_terminated):
                saved[signum] = signal.signal(signum, _raise_terminated)
    _held_depth += 1
    try:
        yield
    finally:
        _held_depth -= 1
        if _held_depth == 0:
            for signum, handler in saved.items():
                signal.signal(signum, handler)
            pending = list(_pending)
            _pending.clear()
            for signum in pending:
                _deliver(signum)


def _deliver(signum: int) -> None:
    """Act on a held-back signal as its handler (now restored) would have."""
    handler = signal.getsignal(signum)
    if handler is _raise_terminated:
        raise Terminated(signum)
    if callable(handler):
        handler(signum, None)  # Python's SIGINT handler raises KeyboardInterrupt
    elif handler == signal.SIG_DFL:
        signal.raise_signal(signum)  # the default action: the process ends


def _folder_of(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _identity(path: Path) -> str:
    """What makes two names the same file: the real path (symbolic links resolved)."""
    return os.path.realpath(path)


def _same_file(a: Path, b: Path) -> bool:
    if _identity(a) == _identity(b):
        return True
    try:
        return os.path.samefile(a, b)  # hard links, bind mounts
    except OSError:
        return False


def _new_file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


@dataclass
class _Output:
    target: Path
    what: str
    temporary: Path | None = None


class OutputSet:
    """The output files of one command: declared and checked before any work, written into
    temporary files, renamed into place together when the set is left without an error.

    Use as ``with OutputSet(inputs) as outputs: outputs.file(...); ...; write...``; writers
    that go through :func:`atomic_output` join the innermost active set.
    """

    def __init__(self, inputs: Iterable[tuple[str | Path | None, str]] = ()) -> None:
        self._inputs: list[tuple[Path, str]] = []
        self._outputs: dict[str, _Output] = {}
        self._folders: dict[str, tuple[Path, str]] = {}
        self._created: list[Path] = []
        for path, what in inputs:
            self.input(path, what)

    # --- declaring ---------------------------------------------------------------------------

    def input(self, path: str | Path | None, what: str) -> None:
        """Declare a file the command reads (``what`` names it in messages, e.g. "scene"),
        so that no output may replace it."""
        if path is None:
            return
        source = Path(path)
        for output in self._outputs.values():
            if _same_file(output.target, source):
                raise ReplacesInput(
                    f"{output.target}: {output.what} would replace the {what} the command "
                    f"reads ({source}); expected another file"
                )
        self._inputs.append((source, what))

    def folder(self, path: str | Path, what: str = "output folder") -> Path:
        """Declare a folder the outputs go into; it is created with the first file written
        into it and removed again if the set fails. A SpectralError naming it when it is a
        file, or cannot be created or written."""
        folder = Path(path)
        if folder.exists() and not folder.is_dir():
            raise SpectralError(f"{folder}: cannot write into it: it is a file, expected a folder")
        existing = folder
        while not existing.exists():  # the nearest existing ancestor must take the new folder
            if existing.is_symlink():
                raise SpectralError(
                    f"{folder}: cannot create the folder: {existing} is a broken link"
                )
            existing = existing.parent
        if not existing.is_dir():
            raise SpectralError(f"{folder}: cannot create the folder: {existing} is a file")
        if not os.access(existing, os.W_OK | os.X_OK):
            where = "the folder" if existing == folder else f"folder {str(existing)!r}"
            raise SpectralError(f"{folder}: cannot write: {where} is not writable")
        self._folders.setdefault(_identity(folder), (folder, what))
        return folder

    def file(
        self, path: str | Path, what: str = "output", suffixes: Iterable[str] | None = None
    ) -> Path:
        """Declare an output file (``what`` names it in messages, e.g. "--png"); checked now:
        its suffix (one of ``suffixes``, any case), that its folder exists (or is a declared
        one) and is writable, that it is not a folder nor a read-only file, and that it is
        neither one of the inputs nor another output. Declaring the same file again under
        the same ``what`` is allowed (and does nothing)."""
        target = Path(path)
        if suffixes is not None:
            allowed = tuple(s.lower() for s in suffixes)
            if target.suffix.lower() not in allowed:
                raise SpectralError(
                    f"{target}: {what}: expected a file name ending in {' or '.join(allowed)}"
                )
        key = _identity(target)
        known = self._outputs.get(key)
        if known is not None:
            if known.what == what:
                return known.target
            raise SpectralError(
                f"{target}: {what} and {known.what} ({known.target}) name the same file; "
                "expected a different file for each output"
            )
        for other in self._outputs.values():
            if _same_file(target, other.target):
                raise SpectralError(
                    f"{target}: {what} and {other.what} ({other.target}) name the same file; "
                    "expected a different file for each output"
                )
        for source, source_what in self._inputs:
            if _same_file(target, source):
                raise ReplacesInput(
                    f"{target}: {what} would replace the {source_what} the command reads "
                    f"({source}); expected another file"
                )
        self._check_writable(target)
        self._outputs[key] = _Output(target, what)
        return target

    def _check_writable(self, target: Path) -> None:
        folder = _folder_of(target)
        if target.is_dir():
            raise SpectralError(f"{target}: cannot write: it is a folder")
        if target.exists() or target.is_symlink():
            try:
                mode = target.stat().st_mode
            except OSError as exc:
                raise SpectralError(f"{target}: cannot write ({exc.strerror})") from None
            if not stat.S_ISREG(mode):
                raise SpectralError(f"{target}: cannot write: it is not a regular file")
            if not mode & 0o222 or not os.access(target, os.W_OK):
                raise SpectralError(
                    f"{target}: cannot write: the file is read-only; make it writable or "
                    "choose another name"
                )
        if _identity(folder) in self._folders:
            return  # created with the first file written into it
        if not folder.is_dir():
            raise SpectralError(f"{target}: cannot write: folder {str(folder)!r} does not exist")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise SpectralError(f"{target}: cannot write: folder {str(folder)!r} is not writable")

    # --- writing -----------------------------------------------------------------------------

    @contextlib.contextmanager
    def writing(self, path: str | Path, suffix: str | None = None) -> Iterator[Path]:
        """Yield the temporary file to write ``path`` into (declaring ``path`` if it was
        not); it is renamed into place when the whole set is. An OSError while writing
        (a full disk, say) becomes a SpectralError naming ``path``."""
        target = Path(path)
        output = self._outputs.get(_identity(target))
        if output is None:
            self.file(target)
            output = self._outputs[_identity(target)]
        if output.temporary is not None:
            raise SpectralError(f"{target}: written twice by one command; expected one writer")
        folder = _folder_of(target)
        # Signals wait while a folder or temporary is made and recorded: one that came in
        # between would leave it unrecorded, so never removed.
        with _signals_held():
            self._make_folder(folder)
            try:
                fd, name = tempfile.mkstemp(
                    prefix=f".{target.name}.", suffix=suffix or target.suffix, dir=folder
                )
            except OSError as exc:
                raise SpectralError(f"{target}: cannot write ({exc.strerror})") from None
            os.close(fd)
            output.temporary = Path(name)
        try:
            yield output.temporary
        except OSError as exc:
            self._remove_temporary(output)
            reason = exc.strerror or str(exc)
            raise SpectralError(f"{target}: cannot write ({reason})") from exc
        except BaseException:
            self._remove_temporary(output)
            raise

    def _make_folder(self, folder: Path) -> None:
        if folder.is_dir():
            return
        missing = []
        walk = folder
        while not walk.exists():
            missing.append(walk)
            walk = walk.parent
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SpectralError(f"{folder}: cannot create the folder ({exc.strerror})") from None
        self._created.extend(reversed(missing))

    def _remove_temporary(self, output: _Output) -> None:
        with _signals_held():
            if output.temporary is not None:
                with contextlib.suppress(OSError):
                    output.temporary.unlink()
                output.temporary = None

    def commit(self) -> None:
        """Rename every written temporary into place (signals held back meanwhile). On a
        failure part-way, the renames made are undone and a SpectralError names the file."""
        written = [o for o in self._outputs.values() if o.temporary is not None]
        new_mode = _new_file_mode()
        with _signals_held():
            done: list[tuple[_Output, bool, Path | None]] = []
            try:
                for output in written:
                    # mkstemp makes the file private (0600): a new file gets the usual mode,
                    # a replaced one keeps its own.
                    old_mode = self._mode_of(output.target)
                    os.chmod(output.temporary, old_mode if old_mode is not None else new_mode)
                    backup = self._keep_old(output.target)
                    try:
                        os.replace(output.temporary, output.target)
                    except BaseException:
                        if backup is not None:
                            backup.unlink(missing_ok=True)
                        raise
                    done.append((output, old_mode is not None, backup))
                    output.temporary = None
            except BaseException as exc:
                # Undo what was renamed and remove every temporary whatever stopped the
                # renames (an exception other than OSError re-raises after that).
                lost = self._undo(done)
                self.discard()
                if not isinstance(exc, OSError):
                    raise
                note = f"; {', '.join(map(str, lost))} could not be restored" if lost else ""
                raise SpectralError(
                    f"{output.target}: cannot write ({exc.strerror or exc}); no output was "
                    f"written{note}"
                ) from None
            for _, _, backup in done:
                if backup is not None:
                    with contextlib.suppress(OSError):
                        backup.unlink()

    @staticmethod
    def _mode_of(path: Path) -> int | None:
        try:
            return stat.S_IMODE(path.stat().st_mode)
        except OSError:
            return None

    @staticmethod
    def _keep_old(target: Path) -> Path | None:
        """A hard link to the file ``target`` replaces (to restore it on failure), or None."""
        if not target.is_file():
            return None
        backup = _folder_of(target) / f".{target.name}.{secrets.token_hex(4)}.old"
        try:
            os.link(target, backup)
        except OSError:
            return None
        return backup

    @staticmethod
    def _undo(done: list[tuple[_Output, bool, Path | None]]) -> list[Path]:
        """Undo the renames made (latest first); return the replaced files whose old
        contents could not be restored."""
        lost = []
        for output, existed, backup in reversed(done):
            try:
                if backup is not None:
                    os.replace(backup, output.target)
                elif existed:
                    lost.append(output.target)  # no hard link was possible: keep the new one
                else:
                    output.target.unlink()
            except OSError:
                lost.append(output.target)
        return lost

    def discard(self) -> None:
        """Remove every temporary file, and the folders this set created if left empty."""
        with _signals_held():
            for output in self._outputs.values():
                self._remove_temporary(output)
            for folder in reversed(self._created):
                with contextlib.suppress(OSError):
                    folder.rmdir()
            self._created.clear()

    def __enter__(self) -> OutputSet:
        _active.set((*_active.get(), self))
        return self

    def __exit__(self, kind, value, traceback) -> None:
        _active.set(tuple(s for s in _active.get() if s is not self))
        if kind is None:
            self.commit()
        else:
            self.discard()


def active_outputs() -> OutputSet | None:
    """The innermost output set being written, or None."""
    sets = _active.get()
    return sets[-1] if sets else None


@contextlib.contextmanager
def output_set(inputs: Iterable[tuple[str | Path | None, str]] = ()) -> Iterator[OutputSet]:
    """The active output set (its inputs extended by ``inputs``), or a new one for the
    block, so a library function's outputs join its caller's set."""
    current = active_outputs()
    if current is not None:
        for path, what in inputs:
            current.input(path, what)
        yield current
        return
    with OutputSet(inputs) as outputs:
        yield outputs


@contextlib.contextmanager
def atomic_output(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; ``path`` appears when complete.

    Within an active :class:`OutputSet` the file joins it (renamed with the others when the
    set is done); otherwise it is renamed as soon as the block ends. The temporary name
    keeps ``path``'s suffix (or ``suffix``) so writers that look at it (EXR, PNG) pick the
    right format. On any exception the temporary file is removed; an OSError while writing
    becomes a SpectralError naming ``path``.
    """
    with output_set() as outputs, outputs.writing(path, suffix) as tmp:
        yield tmp


def write_whole(path: Path, write: Callable[[object], None], mode: str) -> None:
    """Write ``path`` by ``write(stream)`` (``mode`` "wb" or "w") whole or not at all: a
    temporary beside it, then a rename, so a concurrent reader never sees half a file and
    an interrupted or failed write leaves none (SIGINT, SIGTERM and SIGHUP are held back
    while the temporary is made and while it is renamed or removed, as an
    :class:`OutputSet` does). For files that are no command's output (the table cache),
    outside any output set. The file gets the mode the umask gives (not
    mkstemp's 0600). An OSError is the caller's to handle."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with _signals_held():
        handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, mode, **({"encoding": "utf-8"} if "b" not in mode else {})) as f:
            write(f)
        os.chmod(temporary, _new_file_mode())  # (os.fchmod is POSIX only)
        with _signals_held():
            os.replace(temporary, path)
    except BaseException:
        with _signals_held():
            Path(temporary).unlink(missing_ok=True)
        raise


def probe_writable(path: str | Path) -> None:
    """Fail early, before long work, when a file cannot be created at ``path``."""
    OutputSet().file(path)


def output_folder(path: str | Path) -> Path:
    """Create the output folder ``path`` (and its parents) if needed; a SpectralError naming
    it when it is a file or cannot be created. Within an active :class:`OutputSet` the
    folder is declared in it instead (created with its first file, removed on failure)."""
    current = active_outputs()
    if current is not None:
        return current.folder(path)
    outputs = OutputSet()
    folder = outputs.folder(path)
    outputs._make_folder(folder)
    return folder


def json_text(data: object, what: str) -> str:
    """``data`` as indented JSON, always valid JSON: a SpectralError naming ``what`` and the
    field when a number is NaN or infinite (``json.dumps`` would write ``NaN``/``Infinity``,
    which JSON does not allow)."""
    import json
    import math

    def first_bad(value: object, where: str) -> str | None:
        if isinstance(value, float) and not math.isfinite(value):
            return f"{where} = {value}"
        if isinstance(value, dict):
            items = value.items()
        elif isinstance(value, list | tuple):
            items = enumerate(value)
        else:
            return None
        for key, item in items:
            found = first_bad(item, f"{where}[{key!r}]" if where else repr(key))
            if found:
                return found
        return None

    bad = first_bad(data, "")
    if bad is not None:
        raise SpectralError(f"{what}: {bad} is not a finite number; no JSON written")
    return json.dumps(data, indent=2, allow_nan=False)


__all__ = [
    "OutputSet",
    "ReplacesInput",
    "Terminated",
    "active_outputs",
    "atomic_output",
    "json_text",
    "output_folder",
    "output_set",
    "probe_writable",
    "signals_raise",
]
# --- reading input files ------------------------------------------------------------------

MIB = 1024 * 1024
# Size bounds of the inputs, checked from the file's size before reading and enforced
# while reading (so /dev/zero-like files cannot make a read unbounded). Generous for real
# data: a 1 nm spectrum is a few kB, a scene a few kB, 10 M vertices ~0.6 GB of text.
SCENE_MAX_BYTES = 4 * MIB
SPECTRUM_MAX_BYTES = 64 * MIB
VERTEX_MAX_BYTES = 1024 * MIB
MESH_MAX_BYTES = 512 * MIB
IMAGE_MAX_BYTES = 512 * MIB
CHUNK_BYTES = 4 * MIB
"""Vertex files are parsed in chunks of about this many bytes (bounds the memory)."""

_KINDS = {
    0o010000: "a FIFO (named pipe)",
    0o020000: "a character device",
    0o060000: "a block device",
    0o140000: "a socket",
    0o040000: "a folder",
}


def _describe_mode(mode: int) -> str:
    return _KINDS.get(stat.S_IFMT(mode), "not a regular file")


def _size_text(n: int) -> str:
    return f"{n / MIB:.1f} MiB" if n >= MIB else f"{n} bytes"


@contextlib.contextmanager
def open_input(path: str | Path, what: str, max_bytes: int) -> Iterator[BinaryIO]:
    """Open the regular file ``path`` for reading bytes, or raise a SpectralError naming it.

    Folders, FIFOs, devices and sockets are refused (a FIFO without a writer would block
    forever, /dev/zero never ends); so is a file larger than ``max_bytes`` (bytes). The
    check is on the opened file itself (opened non-blocking), so nothing can swap it in
    between. ``what`` names the kind of input in messages ("scene file", ...).

    Within an active :class:`OutputSet` the file becomes one of its inputs: a SpectralError
    if it is one of the set's outputs (a command must not replace a file it reads).
    """
    path = Path(path)
    current = active_outputs()
    if current is not None:
        current.input(path, what)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise SpectralError(f"{path}: cannot read {what}: no such file") from None
    except IsADirectoryError:
        raise SpectralError(f"{path}: cannot read {what}: it is a folder") from None
    except OSError as exc:
        raise SpectralError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise SpectralError(
                f"{path}: cannot read {what}: it is {_describe_mode(info.st_mode)}, "
                "expected a regular file"
            )
        if info.st_size > max_bytes:
            raise SpectralError(
                f"{path}: {what} is {_size_text(info.st_size)}, above the limit of "
                f"{_size_text(max_bytes)} for a {what}"
            )
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        stream = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with stream:
        yield stream


def read_bytes(path: str | Path, what: str, max_bytes: int) -> bytes:
    """The whole content of the regular file ``path`` (at most ``max_bytes`` bytes)."""
    with open_input(path, what, max_bytes) as stream:
        # One read of the size the file says it has (a read of max_bytes would allocate
        # all of it), then smaller reads for what a growing or /proc-like file adds.
        want = min(os.fstat(stream.fileno()).st_size, max_bytes) + 1
        blocks, total = [], 0
        while True:
            try:
                block = stream.read(want)
            except OSError as exc:
                raise SpectralError(f"{path}: cannot read {what} ({exc.strerror})") from None
            if not block:
                return b"".join(blocks)
            blocks.append(block)
            total += len(block)
            if total > max_bytes:
                raise SpectralError(
                    f"{path}: {what} is larger than the limit of {_size_text(max_bytes)} for "
                    f"a {what}"
                )
            want = MIB


def decode_text(data: bytes, path: str | Path, what: str, first_line: int = 1) -> str:
    """``data`` as UTF-8 text (a leading BOM dropped), or a SpectralError naming the line
    and the first byte that is not UTF-8, or a NUL byte (binary data, not text).
    ``first_line`` is the line number of ``data``'s first line (for chunks)."""
    nul = data.find(b"\x00")  # binary files have them early; UTF-8 text never does
    if nul >= 0:
        line = first_line + data.count(b"\n", 0, nul)
        raise SpectralError(f"{path}:{line}: NUL byte: binary data, not a text {what}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + data.count(b"\n", 0, exc.start)
        raise SpectralError(
            f"{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02X}); expected a text {what}"
        ) from None
    return text.removeprefix("\ufeff") if first_line == 1 else text


def read_text(path: str | Path, what: str, max_bytes: int) -> str:
    """The UTF-8 text of the regular file ``path`` (BOM accepted), bounded by ``max_bytes``
    bytes; every failure a SpectralError naming the file (and line for bad bytes)."""
    return decode_text(read_bytes(path, what, max_bytes), path, what)


def text_chunks(
    path: str | Path, what: str, max_bytes: int, chunk_bytes: int = CHUNK_BYTES
) -> Iterator[tuple[int, str]]:
    """The text of ``path`` in pieces of about ``chunk_bytes`` bytes that end at a line
    end, each with the line number of its first line; checked as :func:`read_text` does,
    without holding the whole file in memory."""
    line = 1
    total = 0
    rest = b""
    with open_input(path, what, max_bytes) as stream:
        while True:
            try:
                block = stream.read(chunk_bytes)
            except OSError as exc:
                raise SpectralError(f"{path}: cannot read {what} ({exc.strerror})") from None
            total += len(block)
            if total > max_bytes:
                raise SpectralError(
                    f"{path}: {what} is larger than the limit of {_size_text(max_bytes)} for "
                    f"a {what}"
                )
            data = rest + block
            if not block:
                if data:
                    yield line, decode_text(data, path, what, line)
                return
            end = data.rfind(b"\n") + 1
            if end == 0:
                if len(data) > chunk_bytes:  # no line end in sight: not a line-based file
                    raise SpectralError(
                        f"{path}:{line}: a line longer than {_size_text(chunk_bytes)}; "
                        f"expected a text {what}"
                    )
                rest = data
                continue
            piece, rest = data[:end], data[end:]
            yield line, decode_text(piece, path, what, line)
            line += piece.count(b"\n")

"""Writing output files safely: into a temporary file beside the target, then a rename.

A failed or interrupted write never leaves a truncated file, and never replaces a good
file with a broken one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import SpectralError


@contextlib.contextmanager
def atomic_output(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success rename it to ``path``.

    The temporary name keeps ``path``'s suffix (or ``suffix``) so writers that look at it
    (EXR, PNG) pick the right format. On any exception the temporary file is removed.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise SpectralError(f"{target}: cannot write: folder {str(folder)!r} does not exist")
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=suffix or target.suffix, dir=folder
        )
    except OSError as exc:
        raise SpectralError(f"{target}: cannot write ({exc.strerror})") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes the file private (0600); give it the usual mode of a new file.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def probe_writable(path: str | Path) -> None:
    """Fail early, before long work, when a file cannot be created at ``path``."""
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise SpectralError(f"{target}: cannot write: it is a folder")
    if not folder.is_dir():
        raise SpectralError(f"{target}: cannot write: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise SpectralError(f"{target}: cannot write: folder {str(folder)!r} is not writable")


def output_folder(path: str | Path) -> Path:
    """Create the output folder ``path`` (and its parents) if needed; a SpectralError naming
    it when it is a file or cannot be created."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise SpectralError(f"{folder}: cannot write into it: it is a file, expected a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SpectralError(f"{folder}: cannot create the folder ({exc.strerror})") from None
    if not os.access(folder, os.W_OK):
        raise SpectralError(f"{folder}: cannot write: the folder is not writable")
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

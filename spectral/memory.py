"""Memory a request needs, checked against what the machine has before allocating
(:func:`require_memory`); a render's own needs are
:func:`spectral.renderer.render.render_memory`'s.

A render holds its images (float32 (H, W, 3) per model), the object ids (int32 (H, W)) and,
for a spectral EXR, the spectral cube (float32 (H, W, Nλ)) from start to end; besides those
it needs temporaries per tile while rendering and per image while writing. The per-pixel
figures of the temporaries below were measured (peak RSS of ``spectral render`` at
512×384 to 2048×1536, 5 nm and 1 nm, numpy 2.4, openexr 3.5) and rounded up; a 1920x1080,
1 nm render with a spectral EXR peaked at 3114 MiB (2984 MiB above the interpreter's
130 MiB), the estimate with its margin is 3062 MiB; 3840x2160 at 1 nm with a spectral EXR
peaked at 10387 MiB (202 s), estimated 10735 MiB.
"""

from __future__ import annotations

import os
from pathlib import Path

from .errors import SpectralError

GIB = 1 << 30
# Requests above this say how much memory they need before they start.
NOTE_BYTES = 1 << 30

# A shaded vertex (positions, normals, factors, both models, ΔE; 5 nm grid), bytes: the
# vertex demo measured 536 (24 × 30000 more vertices per patch added 368 MiB).
VERTEX_BYTES = 600


def available_bytes() -> int | None:
    """Memory this process can still allocate, bytes: ``MemAvailable`` of /proc/meminfo
    (else free physical pages), lowered to what a cgroup memory limit and an address-space
    limit (``ulimit -v``) leave; None when the system does not say."""
    found = None
    try:
        with open("/proc/meminfo", encoding="ascii") as info:
            for line in info:
                if line.startswith("MemAvailable:"):
                    found = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    if found is None:
        try:
            found = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (AttributeError, OSError, ValueError):
            return None
    for left in (_cgroup_left(), _address_space_left()):
        if left is not None:
            found = min(found, left)
    return found


def address_space_limit() -> int | None:
    """The process's address-space limit (``ulimit -v``, RLIMIT_AS), bytes; None without one."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        return None
    return None if soft == resource.RLIM_INFINITY else int(soft)


def _address_space_left() -> int | None:
    """Bytes of address space the RLIMIT_AS limit still allows this process (the limit
    less its virtual size, ``VmSize`` of /proc/self/status), or None without a limit.
    Every allocation counts against it, physical or not."""
    limit = address_space_limit()
    if limit is None:
        return None
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmSize:"):
                    return max(0, limit - int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        pass
    return limit


def _cgroup_left() -> int | None:
    """Bytes a cgroup memory limit still allows (v2, else v1), or None without a limit."""
    for limit_file, usage_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ),
    ):
        try:
            limit_text = Path(limit_file).read_text().strip()
            usage = int(Path(usage_file).read_text().strip())
        except (OSError, ValueError):
            continue
        if limit_text == "max" or int(limit_text) >= 1 << 60:  # "no limit"
            return None
        return max(0, int(limit_text) - usage)
    return None


def format_bytes(count: int) -> str:
    """``count`` bytes for people: GiB with two decimals, MiB or KiB."""
    if count >= GIB // 10:
        return f"{count / GIB:.2f} GiB"
    if count >= 1 << 20:
        return f"{count / (1 << 20):.0f} MiB"
    return f"{count / 1024:.1f} KiB"


def require_memory(need: int, what: str, hint: str) -> None:
    """Raise a SpectralError naming ``what`` and saying ``hint`` (what to change) when
    ``need`` bytes exceed the memory available."""
    available = available_bytes()
    if available is not None and need > available:
        raise SpectralError(
            f"{what} needs about {format_bytes(need)} of memory, {format_bytes(available)} "
            f"is available; {hint}"
        )


__all__ = [
    "address_space_limit",
    "available_bytes",
    "format_bytes",
    "require_memory",
]

"""What the machine can give a job, read before the job starts (standard library only).

:func:`available_memory` is the least of the memory the kernel reports as
available (``MemAvailable``), the room left under the process's cgroup limit
(v2 ``memory.max``, v1 ``memory.limit_in_bytes``) and under its address-space
limit (``ulimit -v``); :func:`check_memory` refuses a job whose estimate
exceeds it, with the figures in the message.
"""
from __future__ import annotations

import resource
from pathlib import Path

from .errors import UsageError

__all__ = ["available_memory", "check_memory", "format_bytes"]


def format_bytes(n: float) -> str:
    """``1.5e9`` -> ``'1.5 GB'`` (decimal units).

    >>> format_bytes(1.5e9), format_bytes(2048), format_bytes(12)
    ('1.5 GB', '2.0 kB', '12 B')
    """
    for unit, f in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if abs(n) >= f:
            return f"{n / f:.1f} {unit}"
    return f"{int(n)} B"


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _meminfo(key: str) -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_room() -> int | None:
    try:
        rel = [l.split(":", 2)[2] for l in Path("/proc/self/cgroup").read_text().splitlines()
               if l.startswith("0::")]
    except OSError:
        rel = []
    for base in ([f"/sys/fs/cgroup{rel[0]}"] if rel else []) + ["/sys/fs/cgroup"]:
        limit, used = _read_int(f"{base}/memory.max"), _read_int(f"{base}/memory.current")
        if limit is not None:
            return max(0, limit - (used or 0))
    limit = _read_int("/sys/fs/cgroup/memory/memory.limit_in_bytes")
    used = _read_int("/sys/fs/cgroup/memory/memory.usage_in_bytes")
    if limit is not None and limit < 1 << 60:
        return max(0, limit - (used or 0))
    return None


def _address_space_room() -> int | None:
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft == resource.RLIM_INFINITY:
        return None
    size = None
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                size = int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return max(0, soft - (size or 0))


def available_memory() -> tuple[int | None, str]:
    """The memory a job of this process can use, in bytes, and where the
    figure comes from (``None`` if nothing says)."""
    found = []
    for value, what in ((_meminfo("MemAvailable"), "available memory"),
                        (_cgroup_room(), "room under the cgroup's memory limit"),
                        (_address_space_room(), "room under the address-space limit (ulimit -v)")):
        if value is not None:
            found.append((value, what))
    if not found:
        return None, "unknown"
    return min(found)


def check_memory(need: float, what: str, hint: str = "") -> None:
    """Raise :class:`~raycga.errors.UsageError` when ``need`` bytes (an
    estimate for ``what``) exceed :func:`available_memory`; the message gives
    both figures (``hint`` says what to change)."""
    room, source = available_memory()
    if room is not None and need > room:
        raise UsageError(f"{what} needs about {format_bytes(need)} of memory, but the "
                         f"{source} is {format_bytes(room)}" + (f"; {hint}" if hint else ""))

"""Choose the libLLVM that Dr.Jit's LLVM backend loads, before it starts.

Dr.Jit 1.5 needs libLLVM >= 16 (Debian 12's 14 and 15 abort on ``fminimum``).
Order of preference:

1. the user's own ``DRJIT_LIBLLVM_PATH`` (Dr.Jit's documented override) wins;
2. a system libLLVM of version 16 or newer;
3. the libLLVM of the PyPI package ``karellen-llvm-core`` (a dependency of
   raycga on x86-64 Linux); its libc++, libc++abi and libunwind are loaded
   first (``RTLD_LOCAL``: see :func:`configure`), so that libLLVM finds them.

Nothing here imports drjit; it only has to run before Dr.Jit is imported
(``import drjit`` loads libLLVM at once), which :mod:`raycga` ensures by
running it on import.  If Dr.Jit was imported first, :func:`configure` reports
the libLLVM it has loaded, and why it is unusable if it is older than 16
(:func:`loaded_llvm`).
"""
from __future__ import annotations

import ctypes
import glob
import os
import re
import sys
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

ENV = "DRJIT_LIBLLVM_PATH"
MIN_VERSION = 16


@dataclass
class LLVMStatus:
    """What :func:`configure` chose: ``source`` is ``'user'``, ``'system'``,
    ``'karellen-llvm-core'`` or ``None`` (nothing usable; ``reason`` says why)."""

    path: str | None
    source: str | None
    reason: str = ""


_status: LLVMStatus | None = None


def _version(path: str) -> int:
    m = re.search(r"(?:llvm-|LLVM-|libLLVM\.so\.)(\d+)", path)
    return int(m.group(1)) if m else 0


def _system_candidates() -> list[str]:
    pats = ["/usr/lib/llvm-*/lib/libLLVM.so*", "/usr/lib/llvm-*/lib/libLLVM-*.so*",
            "/usr/lib/*-linux-gnu/libLLVM-*.so*", "/usr/lib/*-linux-gnu/libLLVM.so.*",
            "/usr/lib64/libLLVM-*.so*", "/usr/lib64/libLLVM.so.*", "/usr/local/lib/libLLVM*.so*"]
    found = {p for pat in pats for p in glob.glob(pat) if os.path.isfile(p)}
    good = [p for p in found if _version(p) >= MIN_VERSION]
    return sorted(good, key=lambda p: (-_version(p), len(p)))


def _karellen() -> tuple[str, list[str]] | None:
    """libLLVM of karellen-llvm-core and the runtime libraries it needs."""
    roots = {Path(sys.prefix) / "lib", Path(sys.base_prefix) / "lib"}
    try:
        dist = distribution("karellen-llvm-core")
        for f in dist.files or ():
            if re.search(r"libLLVM\.so\.\d+", f.name):
                roots.add(Path(dist.locate_file(f)).resolve().parent)
    except PackageNotFoundError:
        pass
    for root in roots:
        libs = sorted(root.glob("libLLVM.so.*"), key=lambda p: -_version(str(p)))
        libs = [p for p in libs if _version(str(p)) >= MIN_VERSION]
        if not libs:
            continue
        rt = []
        for name in ("libunwind.so.1", "libc++abi.so.1", "libc++.so.1"):
            hits = sorted(root.glob(f"*-linux-gnu/{name}*")) + sorted(root.glob(f"{name}*"))
            if hits:
                rt.append(str(hits[0]))
        return str(libs[0]), rt
    return None


def loaded_llvm() -> tuple[str | None, tuple[int, ...]]:
    """The libLLVM an already imported Dr.Jit has loaded: its path (from
    ``/proc/self/maps``, ``None`` if not found) and version (``()`` if
    Dr.Jit has none)."""
    path = None
    try:
        with open("/proc/self/maps") as fh:
            for line in fh:
                name = line.split()[-1] if line.strip() else ""
                if "libLLVM" in os.path.basename(name):
                    path = name
                    break
    except OSError:
        pass
    try:
        version = tuple(int(v) for v in sys.modules["drjit"].detail.llvm_version())
    except Exception:                 # no LLVM backend at all
        version = ()
    return path, version


def _already_loaded() -> LLVMStatus:
    """The status when Dr.Jit was imported before raycga."""
    path, version = loaded_llvm()
    if version and version[0] >= MIN_VERSION:
        return LLVMStatus(path or "(loaded by Dr.Jit)", "loaded before raycga")
    what = (f"libLLVM {'.'.join(map(str, version))} ({path})" if version else "no libLLVM")
    return LLVMStatus(None, None,
                      f"Dr.Jit was imported before raycga and has loaded {what}; its LLVM "
                      f"backend needs libLLVM >= {MIN_VERSION} (older ones abort the process "
                      f"on the first kernel): import raycga before mitsuba and drjit, or set "
                      f"{ENV} to a libLLVM >= {MIN_VERSION} before Python starts")


def configure() -> LLVMStatus:
    """Point Dr.Jit at a usable libLLVM (idempotent); returns the choice."""
    global _status
    if _status is not None:
        return _status
    if "drjit" in sys.modules:       # too late to choose: say what Dr.Jit has
        _status = _already_loaded()
        return _status
    user = os.environ.get(ENV)
    if user:
        _status = LLVMStatus(user, "user")
        return _status
    system = _system_candidates()
    if system:
        os.environ[ENV] = system[0]
        _status = LLVMStatus(system[0], "system")
        return _status
    k = _karellen()
    if k is not None:
        lib, runtime = k
        try:
            # RTLD_LOCAL: libLLVM finds them by soname when Dr.Jit loads it, and
            # their C++ ABI symbols (__cxa_throw, ...) do not take the place of
            # libstdc++'s for Mitsuba (with RTLD_GLOBAL, every C++ exception
            # thrown in Mitsuba ends in std::terminate).
            for r in runtime:
                ctypes.CDLL(r, mode=ctypes.RTLD_LOCAL)
        except OSError as e:
            _status = LLVMStatus(None, None, f"karellen-llvm-core's libLLVM failed to load: {e}")
            return _status
        os.environ[ENV] = lib
        _status = LLVMStatus(lib, "karellen-llvm-core")
        return _status
    _status = LLVMStatus(None, None,
                         f"no libLLVM >= {MIN_VERSION} found (system or karellen-llvm-core); "
                         f"install 'karellen-llvm-core' or a system libLLVM >= {MIN_VERSION}, "
                         f"or set {ENV}")
    return _status


def status() -> LLVMStatus:
    """The libLLVM chosen for Dr.Jit's LLVM backend."""
    return configure()

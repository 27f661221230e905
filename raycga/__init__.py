"""raycga: exact quadric mirrors and catadioptric cameras for Mitsuba 3, with
conformal geometric algebra (Wareham, Cameron & Lasenby) as the mathematics.

Importing raycga makes its Mitsuba plugins (the ``paraboloid`` shape and the
``catadioptric`` sensor) loadable by name in every scalar and LLVM variant, and
points Dr.Jit's LLVM backend at a usable libLLVM (see :mod:`raycga._llvm`).
The CGA core is :mod:`raycga.cga`.
"""
from __future__ import annotations

import os
from pathlib import Path

from . import _llvm

__version__ = "0.1.0"
__all__ = ["plugin_dir", "plugin_names", "llvm_status", "PLUGINS"]

#: The Mitsuba plugins raycga builds.
PLUGINS = ("paraboloid", "spheroid", "hyperboloid", "catadioptric")

_llvm.configure()
llvm_status = _llvm.status


def plugin_dir() -> Path:
    """The folder that holds raycga's ``plugins/<name>.so``: pass it to the
    ``mitsuba`` command-line program as ``mitsuba -a DIR``.

    ``RAYCGA_PLUGIN_DIR`` overrides it (a folder holding ``plugins/``).
    Raises ``FileNotFoundError`` when the plugins were not built (raycga was
    not installed with ``pip install .``).
    """
    env = os.environ.get("RAYCGA_PLUGIN_DIR")
    base = Path(env) if env else Path(__file__).resolve().parent
    missing = [n for n in PLUGINS if not (base / "plugins" / f"{n}.so").is_file()]
    if missing:
        raise FileNotFoundError(
            f"raycga: compiled plugins {missing} not found in {base / 'plugins'}; "
            "build and install raycga with 'pip install .' (or 'make install')")
    return base


def plugin_names() -> tuple[str, ...]:
    return PLUGINS


def _register() -> None:
    try:
        d = plugin_dir()
    except FileNotFoundError:
        return  # a source checkout without built plugins: the CGA core still works
    import mitsuba as mi
    fr = mi.file_resolver()
    if str(d) not in [str(fr[i]) for i in range(len(fr))]:
        fr.prepend(str(d))


_register()

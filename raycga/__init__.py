"""raycga: exact quadric mirrors and catadioptric cameras for Mitsuba 3, with
conformal geometric algebra (Wareham, Cameron & Lasenby) as the mathematics.

The layers, from the bottom (each imports only those below it):

- :mod:`raycga.cga`: the algebra (numpy);
- :mod:`raycga.geometry`: the conic mirror, frames, image conics (numpy);
- :mod:`raycga.cameras`: the camera models (numpy, scipy);
- :mod:`raycga.rendering`: the Mitsuba layer (rigs, scenes, rendering, files,
  ground truth);
- :mod:`raycga.validation`: the line-image validator and its references;
- :mod:`raycga.animation`: interpolation, deformation, trajectories;
- :mod:`raycga.apps`: the command line and the demos.

Importing raycga imports neither Mitsuba nor Dr.Jit.  It points Dr.Jit's LLVM
backend at a usable libLLVM (:mod:`raycga._llvm`, before Dr.Jit starts), and
makes raycga's Mitsuba plugins (the ``paraboloid``, ``spheroid`` and
``hyperboloid`` shapes, the ``catadioptric`` sensor) loadable by name in every
scalar and LLVM variant as soon as Mitsuba is imported (at once if it already
is).
"""
from __future__ import annotations

import importlib.abc
import importlib.util
import os
import sys
import warnings
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

from . import _llvm

__version__ = "0.1.0"
__all__ = ["plugin_dir", "plugin_names", "llvm_status", "PLUGINS", "__version__"]

#: The Mitsuba plugins raycga builds.
PLUGINS = ("paraboloid", "spheroid", "hyperboloid", "catadioptric")

_llvm.configure()
llvm_status = _llvm.status


def _check_llvm_order() -> None:
    """Dr.Jit imported before raycga with a libLLVM it cannot use: refuse
    when a Mitsuba LLVM variant is already set (its first kernel would abort
    the process), else warn (the LLVM variants are refused by
    :func:`raycga.rendering.render.set_variant`)."""
    st = llvm_status()
    if st.path is not None or "drjit" not in sys.modules:
        return
    mi = sys.modules.get("mitsuba")
    variant = getattr(mi, "variant", lambda: None)() if mi is not None else None
    if variant and str(variant).startswith("llvm_"):
        raise ImportError(f"raycga: Mitsuba variant '{variant}' is set, but {st.reason}")
    warnings.warn(f"raycga: the LLVM variants are unusable in this process: {st.reason}",
                  RuntimeWarning, stacklevel=3)


_check_llvm_order()


def _installed_package() -> Path | None:
    """raycga's folder in the installed distribution (``site-packages/raycga``),
    or ``None``; when this copy is a source checkout (``import raycga`` from the
    checkout's root finds the sources first), the compiled plugins and the
    demo scenes are there."""
    try:
        try:
            dist = distribution("raycga")
        except PackageNotFoundError:
            return None
        folder = Path(dist.locate_file("raycga")).resolve()
    except Exception:               # a broken installation: nothing to find there
        return None
    return folder if folder.is_dir() and folder != Path(__file__).resolve().parent else None


def _has_plugins(base: Path) -> list[str]:
    return [n for n in PLUGINS if not (base / "plugins" / f"{n}.so").is_file()]


def plugin_dir() -> Path:
    """The folder that holds raycga's ``plugins/<name>.so``: pass it to the
    ``mitsuba`` command-line program as ``mitsuba -a DIR``.

    ``RAYCGA_PLUGIN_DIR`` overrides it (a folder holding ``plugins/``).  Else
    it is this package's folder, or, when this is a source checkout without
    built plugins (run from the checkout's root after ``pip install .``), the
    installed distribution's.  Raises ``FileNotFoundError`` when the plugins
    were not built (raycga was not installed with ``pip install .``).
    """
    env = os.environ.get("RAYCGA_PLUGIN_DIR")
    if env:
        missing = _has_plugins(Path(env))
        if missing:
            raise FileNotFoundError(
                f"raycga: RAYCGA_PLUGIN_DIR='{env}' does not hold raycga's compiled plugins "
                f"({', '.join(missing)} missing from {Path(env) / 'plugins'}); point it at a "
                "folder that holds plugins/<name>.so, or unset it")
        return Path(env)
    here = Path(__file__).resolve().parent
    missing = _has_plugins(here)
    if not missing:
        return here
    installed = _installed_package()
    if installed is not None and not _has_plugins(installed):
        return installed
    raise FileNotFoundError(
        f"raycga: compiled plugins {missing} not found in {here / 'plugins'}"
        + (f" nor in the installed {installed / 'plugins'}" if installed else "")
        + "; build and install raycga with 'pip install .' (or 'make install')")


def plugin_names() -> tuple[str, ...]:
    return PLUGINS


def _register(mi) -> None:
    """Prepend the plugin folder to Mitsuba's file resolver (once)."""
    try:
        d = plugin_dir()
    except FileNotFoundError as e:
        if os.environ.get("RAYCGA_PLUGIN_DIR"):     # the user's setting is wrong: say so
            warnings.warn(str(e), RuntimeWarning, stacklevel=2)
        return  # a source checkout without built plugins: the math layers still work
    fr = mi.file_resolver()
    if str(d) not in [str(fr[i]) for i in range(len(fr))]:
        fr.prepend(str(d))


class _RegisterOnImport(importlib.abc.MetaPathFinder):
    """Registers the plugins right after ``import mitsuba`` has run (the
    first time), so that ``import raycga`` does not import Mitsuba itself."""

    def find_spec(self, name, path=None, target=None):
        if name != "mitsuba":
            return None
        sys.meta_path.remove(self)                  # find the real spec, once
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        exec_module = spec.loader.exec_module

        def exec_and_register(module):
            exec_module(module)
            _register(sys.modules.get(name, module))   # mitsuba may replace its module

        spec.loader.exec_module = exec_and_register
        return spec


if "mitsuba" in sys.modules:
    _register(sys.modules["mitsuba"])
elif not any(isinstance(f, _RegisterOnImport) for f in sys.meta_path):
    sys.meta_path.insert(0, _RegisterOnImport())

"""Rendering Mitsuba scenes with raycga's plugins: variants, scenes, passes.

Renders in passes (each with its own seed) so that progress can be shown and
memory stays bounded.  The output files are :mod:`raycga.rendering.outputs`'.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import mitsuba as mi
import numpy as np

from .. import llvm_status
from ..errors import RenderError, UsageError

__all__ = ["DEFAULT_VARIANT", "set_variant", "parse_resolution", "load_scene", "render"]

DEFAULT_VARIANT = "llvm_ad_rgb"


def set_variant(variant: str) -> None:
    """Select a Mitsuba variant, with a clear error for unusable ones."""
    if variant not in mi.variants():
        raise RenderError(f"unknown Mitsuba variant '{variant}'; available: "
                          f"{', '.join(mi.variants())}")
    if variant.startswith("llvm_") and llvm_status().path is None:
        raise RenderError(f"variant '{variant}' needs Dr.Jit's LLVM backend: "
                          f"{llvm_status().reason}; or choose a scalar_* variant")
    if variant.startswith("cuda_"):
        raise RenderError(f"variant '{variant}': raycga's shapes are CPU-only in Mitsuba 3.9.1 "
                          "(an out-of-tree shape has no OptiX program); use llvm_* or scalar_*")
    mi.set_variant(variant)


def parse_resolution(text: str) -> tuple[int, int]:
    """'WxH' -> (W, H), both positive."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as e:
        raise UsageError(f"resolution must be WxH with positive integers (got '{text}')") from e
    if w <= 0 or h <= 0 or w > 65536 or h > 65536:
        raise UsageError(f"resolution must be WxH with 1 <= W, H <= 65536 (got '{text}')")
    return w, h


def load_scene(path: str | os.PathLike, resolution: tuple[int, int] | None = None, **params):
    """Load a Mitsuba XML scene (raycga's plugins available); ``resolution``
    resizes the first sensor's film.  Scene parameters (``$name``) go in
    ``params`` (Mitsuba rejects parameters that the scene does not use)."""
    path = Path(path)
    if not path.is_file():
        raise RenderError(f"scene file '{path}' not found")
    try:
        scene = mi.load_file(str(path), **{k: str(v) for k, v in params.items()})
    except Exception as e:  # Mitsuba raises RuntimeError/ValueError with its parser message
        raise RenderError(f"cannot load scene '{path}': {str(e).strip()}") from e
    if not scene.sensors():
        raise RenderError(f"scene '{path}' has no sensor")
    if resolution is not None:
        p = mi.traverse(scene.sensors()[0])
        p["film.size"] = list(resolution)
        p["film.crop_size"] = list(resolution)
        p["film.crop_offset"] = [0, 0]
        p.update()
    return scene


def render(scene, spp: int | None = None, passes: int | None = None, seed: int = 0,
           progress: bool = True) -> np.ndarray:
    """Render the scene's first sensor; returns the image as float32 (H, W, C).

    ``spp`` overrides the sampler's sample count; the samples are split into
    ``passes`` renders with different seeds and averaged.
    """
    if scene.integrator() is None:
        raise RenderError("the scene has no integrator (add e.g. <integrator type=\"path\"/>)")
    sensor = scene.sensors()[0]
    total = int(spp) if spp is not None else int(sensor.sampler().sample_count())
    if total <= 0:
        raise RenderError(f"spp must be a positive integer (got {total})")
    if passes is None:
        passes = max(1, min(16, total // 16))
    passes = max(1, min(passes, total))
    counts = [total // passes + (1 if i < total % passes else 0) for i in range(passes)]
    acc = None
    t0 = time.time()
    for i, n in enumerate(counts):
        try:
            img = np.array(mi.render(scene, spp=n, seed=seed * 65536 + i), dtype=np.float64)
        except Exception as e:      # Mitsuba reports render errors as plain exceptions
            raise RenderError(f"rendering failed: {str(e).strip()}") from e
        acc = img * n if acc is None else acc + img * n
        if progress:
            done = sum(counts[: i + 1])
            sys.stderr.write(f"\r  rendering: {done}/{total} spp ({i + 1}/{passes} passes, "
                             f"{time.time() - t0:.1f} s)")
            sys.stderr.flush()
    if progress:
        sys.stderr.write("\n")
    out = (acc / total).astype(np.float32)
    if not np.all(np.isfinite(out)):
        raise RenderError("the render has non-finite pixels")
    return out

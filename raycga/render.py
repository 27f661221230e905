"""Rendering Mitsuba scenes with raycga's plugins, and writing images safely.

Renders in passes (each with its own seed) so that progress can be shown and
memory stays bounded; writes every output to a temporary file in the same
folder and renames it into place, so that a failure never leaves a partial or
corrupt file behind.
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_VARIANT = "llvm_ad_rgb"


class RenderError(RuntimeError):
    """A scene could not be loaded or rendered (the message says why)."""


def set_variant(variant: str) -> None:
    """Select a Mitsuba variant, with a clear error for unusable ones."""
    import mitsuba as mi

    from . import llvm_status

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
    except ValueError:
        raise ValueError(f"resolution must be WxH with positive integers (got '{text}')") from None
    if w <= 0 or h <= 0 or w > 65536 or h > 65536:
        raise ValueError(f"resolution must be WxH with 1 <= W, H <= 65536 (got '{text}')")
    return w, h


def load_scene(path: str | os.PathLike, resolution: tuple[int, int] | None = None, **params):
    """Load a Mitsuba XML scene (raycga's plugins available); ``resolution``
    resizes the first sensor's film.  Scene parameters (``$name``) go in
    ``params`` (Mitsuba rejects parameters that the scene does not use)."""
    import mitsuba as mi

    path = Path(path)
    if not path.is_file():
        raise RenderError(f"scene file '{path}' not found")
    try:
        scene = mi.load_file(str(path), **{k: str(v) for k, v in params.items()})
    except Exception as e:  # Mitsuba raises RuntimeError/ValueError with its parser message
        raise RenderError(f"cannot load scene '{path}': {str(e).strip()}") from None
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
    import mitsuba as mi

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
            raise RenderError(f"rendering failed: {str(e).strip()}") from None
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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic(path: Path, write) -> None:
    """Write ``path`` through ``write(tmp)`` to a temporary file beside it,
    renamed into place only on success: never a partial file.  The file gets
    the permissions a plain ``open`` would give it (``0o666`` less the umask)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_exr(image: np.ndarray, path: str | os.PathLike) -> None:
    """Write a float image as OpenEXR (float32), atomically."""
    import mitsuba as mi

    arr = np.ascontiguousarray(image, dtype=np.float32)
    _atomic(Path(path), lambda tmp: mi.Bitmap(arr).write(tmp))


def write_png(image: np.ndarray, path: str | os.PathLike) -> None:
    """Write an sRGB 8-bit preview of a linear float image, atomically."""
    import mitsuba as mi

    arr = np.ascontiguousarray(np.clip(image, 0.0, None), dtype=np.float32)
    bmp = mi.Bitmap(arr)
    fmt = mi.Bitmap.PixelFormat.RGB if arr.ndim == 3 and arr.shape[2] == 3 else mi.Bitmap.PixelFormat.Y
    png = bmp.convert(fmt, mi.Struct.Type.UInt8, srgb_gamma=True)
    _atomic(Path(path), lambda tmp: png.write(tmp))


def write_render(scene, image: np.ndarray, path: str | os.PathLike,
                 camera=None) -> list[Path]:
    """Write a render as ``path`` (EXR), its PNG preview beside it and, for a
    central catadioptric rig, its unified camera model (``.omnidir.json``,
    :func:`raycga.omnidir.write_render_sidecar`, which takes ``camera`` if the
    caller has built it); each file atomically.  Returns the paths written."""
    from .omnidir import write_render_sidecar

    path = Path(path)
    write_exr(image, path)
    write_png(image, path.with_suffix(".png"))
    side = write_render_sidecar(scene, path, camera=camera)
    return [path, path.with_suffix(".png")] + ([side] if side is not None else [])


def read_exr(path: str | os.PathLike) -> np.ndarray:
    """Read an image (EXR or anything Mitsuba's Bitmap reads) as float32 (H, W, C)."""
    import mitsuba as mi

    path = Path(path)
    if not path.is_file():
        raise RenderError(f"image file '{path}' not found")
    try:
        bmp = mi.Bitmap(str(path))
    except Exception as e:
        raise RenderError(f"cannot read image '{path}': {str(e).strip()}") from None
    arr = np.array(bmp.convert(component_format=mi.Struct.Type.Float32), dtype=np.float32)
    return arr if arr.ndim == 3 else arr[..., None]

"""The files of a render, each written atomically: the EXR, its PNG preview and,
for a central catadioptric rig, its camera model (``.omnidir.json``).

Every output goes to a temporary file in the same folder and is renamed into
place (:mod:`raycga.atomic`), so that a failure never leaves a partial or
corrupt file behind.
"""
from __future__ import annotations

import os
from pathlib import Path

import mitsuba as mi
import numpy as np

from ..atomic import atomic_write
from ..cameras import UnifiedCamera
from ..cameras.opencv import sidecar_path, write_sidecar
from ..errors import RenderError, SceneError
from .scene import camera as scene_camera

__all__ = ["write_exr", "write_png", "read_exr", "write_render", "write_render_sidecar"]


def write_exr(image: np.ndarray, path: str | os.PathLike) -> None:
    """Write a float image as OpenEXR (float32), atomically."""
    arr = np.ascontiguousarray(image, dtype=np.float32)
    atomic_write(path, lambda tmp: mi.Bitmap(arr).write(tmp))


def write_png(image: np.ndarray, path: str | os.PathLike) -> None:
    """Write an sRGB 8-bit preview of a linear float image, atomically."""
    arr = np.ascontiguousarray(np.clip(image, 0.0, None), dtype=np.float32)
    bmp = mi.Bitmap(arr)
    fmt = mi.Bitmap.PixelFormat.RGB if arr.ndim == 3 and arr.shape[2] == 3 else mi.Bitmap.PixelFormat.Y
    png = bmp.convert(fmt, mi.Struct.Type.UInt8, srgb_gamma=True)
    atomic_write(path, lambda tmp: png.write(tmp))


def write_render(scene, image: np.ndarray, path: str | os.PathLike,
                 camera=None) -> list[Path]:
    """Write a render as ``path`` (EXR), its PNG preview beside it and, for a
    central catadioptric rig, its unified camera model (``.omnidir.json``,
    :func:`write_render_sidecar`, which takes ``camera`` if the caller has
    built it); each file atomically.  Returns the paths written."""
    path = Path(path)
    write_exr(image, path)
    write_png(image, path.with_suffix(".png"))
    side = write_render_sidecar(scene, path, camera=camera)
    return [path, path.with_suffix(".png")] + ([side] if side is not None else [])


def read_exr(path: str | os.PathLike) -> np.ndarray:
    """Read an image (EXR or anything Mitsuba's Bitmap reads) as float32 (H, W, C)."""
    path = Path(path)
    if not path.is_file():
        raise RenderError(f"image file '{path}' not found")
    try:
        bmp = mi.Bitmap(str(path))
    except Exception as e:
        raise RenderError(f"cannot read image '{path}': {str(e).strip()}") from e
    arr = np.array(bmp.convert(component_format=mi.Struct.Type.Float32), dtype=np.float32)
    return arr if arr.ndim == 3 else arr[..., None]


def write_render_sidecar(scene, render_path, sensor_index=0, camera=None):
    """Write the unified (cv2.omnidir) model of a loaded Mitsuba scene's rig
    next to its render (:func:`sidecar_path`), atomically.

    ``camera`` is the rig's model if the caller has it already
    (:func:`raycga.rendering.scene.camera` or :func:`~raycga.rendering.scene.rig`
    of the scene); otherwise it is built here.
    Returns the sidecar's path, or ``None`` (nothing written) when the scene is
    not a central catadioptric rig (:class:`~raycga.errors.SceneError`, e.g. a
    non-central rig or a plain camera).
    """
    cam = camera
    if cam is not None and not isinstance(cam, UnifiedCamera):
        return None                  # a non-central rig (TracedRig): no unified model
    if cam is None:
        try:
            cam = scene_camera(scene, sensor_index)
        except SceneError:
            return None
    return write_sidecar(cam, sidecar_path(render_path))

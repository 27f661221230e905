"""The files of a render, written all or nothing: the EXR (every channel of the
film, with its own channel names: AOVs become layers), its PNG preview (the
colour channels, with alpha if the film has it) and, for a central
catadioptric rig, its camera files (:func:`raycga.cameras.camera_files`: the
cv2.omnidir JSON ``.omnidir.json``, the OpenCV FileStorage ``.opencv.yaml`` and
the Kalibr camchain ``.kalibr.yaml``).

The files are computed first, staged beside their paths and renamed into place
together (:class:`raycga.atomic.OutputSet`), so that a failure never leaves a
partial or corrupt file, nor one file of a set without the others.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import mitsuba as mi
import numpy as np

from .. import __version__
from ..atomic import OutputSet, atomic_write
from ..cameras import UnifiedCamera, camera_file_paths, write_camera_files
from ..cameras.opencv import sidecar_path, to_opencv
from ..errors import OutputError, RenderError, SceneError
from .render import Image
from .scene import camera as scene_camera

__all__ = ["write_exr", "write_png", "read_exr", "write_render", "render_camera", "render_sidecar",
           "write_render_sidecar", "exr_bitmap", "png_bitmap", "image_writes", "render_paths",
           "OUTPUT_SUFFIXES", "IMAGE_SUFFIXES"]

#: What ``write_render`` writes beside ``path`` (an .exr).
OUTPUT_SUFFIXES = (".exr", ".png", ".omnidir.json", ".opencv.yaml", ".kalibr.yaml")

#: The image formats ``write_render`` writes: OpenEXR (every channel, with a PNG
#: preview beside it) or one tonemapped 8-bit picture.
IMAGE_SUFFIXES = (".exr", ".png", ".jpg", ".jpeg")


def render_paths(path: str | os.PathLike) -> list[Path]:
    """The files :func:`write_render` may write for ``path``: the image (and,
    for an EXR, its PNG preview) and the camera model.

    >>> [p.name for p in render_paths("r/a.exr")]
    ['a.exr', 'a.png', 'a.omnidir.json', 'a.opencv.yaml', 'a.kalibr.yaml']
    >>> [p.name for p in render_paths("r/a.jpg")]
    ['a.jpg', 'a.omnidir.json', 'a.opencv.yaml', 'a.kalibr.yaml']
    """
    path = Path(path)
    images = [path, path.with_suffix(".png")] if path.suffix.lower() == ".exr" else [path]
    return images + list(camera_file_paths(path).values())


def _as_image(image) -> Image:
    if isinstance(image, Image):
        return image
    arr = np.asarray(image, dtype=np.float32)
    if arr.ndim == 2:
        arr = arr[..., None]
    C = arr.shape[2]
    names = {1: ("Y",), 2: ("Y", "A"), 3: ("R", "G", "B"), 4: ("R", "G", "B", "A")}.get(
        C, tuple(f"C{k}" for k in range(C)))
    fmt = {1: "Y", 2: "YA", 3: "RGB", 4: "RGBA"}.get(C, "MultiChannel")
    return Image(arr, names, fmt, min(C, 3) if C > 4 else C, spp=0, passes=0)


def exr_bitmap(image) -> "mi.Bitmap":
    """The float32 bitmap of every channel of a render (an :class:`Image` or
    an array (H, W, C)), with the film's channel names and raycga's metadata
    (``raycga.spp``, ``raycga.passes``, ``raycga.version``): what the EXR holds."""
    im = _as_image(image)
    arr = np.ascontiguousarray(im.pixels, dtype=np.float32)
    fmt = getattr(mi.Bitmap.PixelFormat, im.pixel_format)
    bmp = mi.Bitmap(arr, fmt, list(im.channels)) if im.pixel_format == "MultiChannel" else \
        mi.Bitmap(arr, fmt)
    meta = bmp.metadata()
    meta["raycga.version"] = __version__
    if im.spp:
        meta["raycga.spp"] = int(im.spp)
        meta["raycga.passes"] = int(im.passes)
    for k, v in im.metadata.items():
        meta[f"raycga.{k}"] = v
    return bmp


def png_bitmap(image, alpha: bool = True) -> "mi.Bitmap":
    """The sRGB 8-bit preview of a render's colour channels (RGB, with alpha
    if the film has it and ``alpha``; luminance films stay grey; AOVs are left
    out)."""
    im = _as_image(image)
    colour = np.ascontiguousarray(np.clip(im.colour, 0.0, None), dtype=np.float32)
    src_fmt = im.colour_format
    if src_fmt == "MultiChannel":          # an unnamed colour: its first three channels
        colour = np.ascontiguousarray(colour[..., :3])
        src_fmt = "RGB" if colour.shape[2] == 3 else "Y"
    target = {"XYZ": "RGB", "XYZA": "RGBA"}.get(src_fmt, src_fmt)
    if not alpha:
        target = {"RGBA": "RGB", "YA": "Y"}.get(target, target)
    bmp = mi.Bitmap(colour, getattr(mi.Bitmap.PixelFormat, src_fmt))
    return bmp.convert(getattr(mi.Bitmap.PixelFormat, target), mi.Struct.Type.UInt8,
                       srgb_gamma=True)


def write_exr(image, path: str | os.PathLike) -> None:
    """Write a float image (an :class:`~raycga.rendering.render.Image` or an
    array) as OpenEXR (float32, every channel), atomically."""
    bmp = exr_bitmap(image)
    atomic_write(path, lambda tmp: bmp.write(tmp))


def write_png(image, path: str | os.PathLike) -> None:
    """Write an sRGB 8-bit preview of a linear float image, atomically."""
    png = png_bitmap(image)
    atomic_write(path, lambda tmp: png.write(tmp))


def render_camera(scene, camera=None, sensor_index: int = 0) -> UnifiedCamera | None:
    """The unified (cv2.omnidir) model of a loaded scene's rig, or ``None``
    when the scene is not a central catadioptric rig (:class:`~raycga.errors.SceneError`:
    a non-central rig, a plain camera).  ``camera`` is the rig's model if the
    caller has it (:func:`raycga.rendering.scene.rig`)."""
    cam = camera
    if cam is not None and not isinstance(cam, UnifiedCamera):
        return None                  # a non-central rig (TracedRig): no unified model
    if cam is None:
        try:
            cam = scene_camera(scene, sensor_index)
        except SceneError:
            return None
    return cam


def render_sidecar(scene, camera=None, sensor_index: int = 0) -> dict | None:
    """The dict the ``.omnidir.json`` of the scene's rig holds
    (:func:`render_camera`), or ``None``."""
    cam = render_camera(scene, camera, sensor_index)
    return None if cam is None else to_opencv(cam)


def image_writes(image, path: str | os.PathLike) -> dict:
    """The image files of :func:`write_render` for ``path``, as
    ``{path: write(tmp)}`` for :meth:`raycga.atomic.OutputSet.add_many`: an
    EXR (:func:`exr_bitmap`) and its PNG preview, or one tonemapped picture
    (``.png``, ``.jpg``).  Each converts and encodes when called."""
    path = Path(path)
    kind = path.suffix.lower()
    if kind not in IMAGE_SUFFIXES:
        raise OutputError(f"output '{path}' must end in {', '.join(IMAGE_SUFFIXES)}")
    image = _as_image(image)
    if kind == ".exr":
        return {path: lambda tmp: exr_bitmap(image).write(tmp),
                path.with_suffix(".png"): lambda tmp: png_bitmap(image).write(tmp)}
    return {path: lambda tmp: png_bitmap(image, alpha=(kind == ".png")).write(tmp)}


def write_render(scene, image, path: str | os.PathLike, camera=None,
                 out: OutputSet | None = None, sensor_index: int = 0) -> list[Path]:
    """Write a render as ``path``: an EXR (every channel of the film) with its
    PNG preview beside it, or, for ``path`` ending in ``.png`` or ``.jpg``,
    that tonemapped picture alone; and, for a central catadioptric rig, its
    camera files (:func:`raycga.cameras.camera_files` of :func:`render_camera`,
    which takes ``camera`` if the caller has built it; ``False``: the scene
    has none; else the model of sensor ``sensor_index``): all or nothing (:class:`~raycga.atomic.OutputSet`;
    pass ``out`` to make them part of a larger set, committed by its owner).
    The images are encoded concurrently (:func:`image_writes`).  Returns the
    paths written."""
    path = Path(path)
    images = image_writes(image, path)
    cam = None if camera is False else render_camera(scene, camera=camera,
                                                     sensor_index=sensor_index)
    own = out is None
    out = OutputSet() if own else out
    try:
        out.add_many(images)                  # the EXR and its PNG encoded at once
        cameras = [] if cam is None else write_camera_files(cam, path, out=out)
        if own:
            out.commit()
    except BaseException:
        if own:
            out.discard()
        raise
    return list(images) + cameras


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

    Returns the sidecar's path, or ``None`` (nothing written) when the scene is
    not a central catadioptric rig (:func:`render_sidecar`).
    """
    side = render_sidecar(scene, camera=camera, sensor_index=sensor_index)
    if side is None:
        return None
    path = sidecar_path(render_path)
    atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(side, indent=2) + "\n"))
    return path

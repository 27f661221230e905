"""Per-pixel ground truth of a catadioptric rig, as one multi-layer OpenEXR file.

For a loaded Mitsuba scene whose sensor is raycga's ``catadioptric`` sensor,
at every pixel centre of the film's crop window (the whole film unless a crop
is set), the sensor's own ray after the mirror (the ray it renders with) and
what it sees.  Channels (float32; all positions and directions in world space
unless said otherwise):

=========================  ==================================================
``ray_o.X``, ``.Y``, ``.Z``  the viewing ray's origin: the mirror hit point
``ray_d.X``, ``.Y``, ``.Z``  the viewing ray's unit direction after the mirror
``mirror.X``, ``.Y``, ``.Z`` the same hit point in the mirror's local frame
                             (focus at the origin, axis +z, the units of the
                             sensor's ``semi_latus_rectum``; before to_world)
``normal.X``, ``.Y``, ``.Z`` the mirror's unit normal at the hit, pointing away
                             from the focus (the convex side)
``depth.Y``                  distance along ``ray_d`` from ``ray_o`` to the
                             first surface of the scene (``scene.ray_intersect``),
                             world units; ``+inf`` where the ray hits nothing
``mask.Y``                   1 where the pixel centre's camera ray reaches the
                             mirror from the camera's side (the sensor's weight
                             is non-zero), else 0
=========================  ==================================================

Where ``mask.Y`` is 0 there is no viewing ray: the ray, mirror and normal
channels are 0 and ``depth.Y`` is ``+inf``.  Pixel ``(i, j)`` (column, row) of
the file is the film's pixel ``crop_offset + (i, j)``, sampled at its centre
(film position ``+ 0.5``).  The mirror and the camera are not part of the scene
(the sensor emits the reflected rays), so ``depth`` is the distance to the
scene proper; a scene that also holds the mirror shape at the sensor's mirror
would be hit at depth ~0.

Use from Python (:func:`groundtruth`, :func:`write_groundtruth`,
:func:`read_groundtruth`) or ``raycga groundtruth SCENE.xml -o GT.exr``.
"""
from __future__ import annotations

import os
from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np

from ..atomic import atomic_write
from ..errors import SceneError, UsageError
from ..geometry.frames import as_matrix4
from ..resources import check_memory
from .scene import scene_sensor

__all__ = ["CHANNELS", "groundtruth", "write_groundtruth", "read_groundtruth"]

#: The layers and their channels, in the order :func:`groundtruth` returns them.
LAYERS = {"ray_o": "XYZ", "ray_d": "XYZ", "mirror": "XYZ", "normal": "XYZ",
          "depth": "Y", "mask": "Y"}
CHANNELS = [f"{layer}.{c}" for layer, cs in LAYERS.items() for c in cs]

#: Memory a pixel of :func:`groundtruth` and :func:`write_groundtruth` takes at
#: their peak, about (measured: 390 to 490 B in llvm_ad_rgb, 512^2 to 2048^2).
GROUNDTRUTH_BYTES_PER_PIXEL = 600


def _sensor(scene, sensor_index):
    sensor = scene_sensor(scene, sensor_index)
    if sensor.class_name() != "CatadioptricCamera":
        raise SceneError(f"the sensor is '{sensor.class_name()}', not raycga's 'catadioptric' "
                         "sensor: ground truth needs the analytic rig")
    return sensor


def _sample(sensor, scene, samples):
    """Rays of the sensor at film positions samples (N, 2) and the scene's depth."""
    if dr.size_v(mi.Float) == 1:       # scalar variant: one ray at a time
        o = np.empty((len(samples), 3))
        d = np.empty((len(samples), 3))
        w = np.empty(len(samples))
        t = np.empty(len(samples))
        for k, s in enumerate(samples):
            ray, wt = sensor.sample_ray(0.0, 0.5, mi.Point2f(*s), mi.Point2f(0.5, 0.5))
            o[k] = np.array(ray.o).ravel()
            d[k] = np.array(ray.d).ravel()
            w[k] = float(np.array(wt).ravel()[0])
            si = scene.ray_intersect(ray)
            t[k] = float(si.t) if bool(si.is_valid()) else np.inf
        return o, d, w, t
    ray, wt = sensor.sample_ray(0.0, 0.5, mi.Point2f(samples.T.astype(np.float32)),
                                mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    t = np.where(np.array(si.is_valid(), dtype=bool), np.array(si.t, dtype=np.float64), np.inf)
    return (np.array(ray.o, dtype=np.float64).T, np.array(ray.d, dtype=np.float64).T,
            np.array(wt, dtype=np.float64)[0], t)


def groundtruth(scene, sensor_index: int = 0) -> dict:
    """The ground truth of the scene's catadioptric sensor: a dict of float32
    arrays of shape (H, W) (``depth``, ``mask``) or (H, W, 3) (``ray_o``,
    ``ray_d``, ``mirror``, ``normal``), H x W the film's crop window.  See the
    module documentation for their meaning."""
    sensor = _sensor(scene, sensor_index)
    film = sensor.film()
    cw, ch = (int(v) for v in film.crop_size())
    ox, oy = (int(v) for v in film.crop_offset())
    params = mi.traverse(sensor)
    M = as_matrix4(params["to_world"])
    alpha = float(params["eccentricity"])

    check_memory(GROUNDTRUTH_BYTES_PER_PIXEL * cw * ch,
                 f"the ground truth of a {cw}x{ch} film ({cw * ch / 1e6:.1f} Mpixel)",
                 "lower the resolution")
    jj, ii = np.mgrid[0:ch, 0:cw]
    # film position = sample * crop_size + crop_offset (in pixels): pixel centres
    samples = np.c_[(ii.ravel() + 0.5) / cw, (jj.ravel() + 0.5) / ch]
    o, d, w, t = _sample(sensor, scene, samples)
    mask = w > 0.0

    local = (np.linalg.inv(M) @ np.c_[o, np.ones(len(o))].T).T[:, :3]
    r = np.linalg.norm(local, axis=1, keepdims=True)
    n_local = np.where(r > 0, local / np.where(r > 0, r, 1.0), 0.0) - [0.0, 0.0, alpha]
    n = (M[:3, :3] @ n_local.T).T
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)

    out = {"ray_o": o, "ray_d": d, "mirror": local, "normal": n,
           "depth": np.where(mask, t, np.inf), "mask": mask.astype(np.float64)}
    for k in ("ray_o", "ray_d", "mirror", "normal"):
        out[k] = np.where(mask[:, None], out[k], 0.0)
    return {k: v.reshape((ch, cw) + v.shape[1:]).astype(np.float32) for k, v in out.items()}


def write_groundtruth(scene, path: str | os.PathLike, sensor_index: int = 0) -> dict:
    """Compute :func:`groundtruth` and write it as one multi-layer EXR at
    ``path`` (atomically: never a partial file).  Returns the arrays."""
    gt = groundtruth(scene, sensor_index)
    planes = [gt[layer][..., i] if gt[layer].ndim == 3 else gt[layer]
              for layer, cs in LAYERS.items() for i in range(len(cs))]
    arr = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    bmp = mi.Bitmap(arr, mi.Bitmap.PixelFormat.MultiChannel, CHANNELS)
    atomic_write(path, lambda tmp: bmp.write(tmp))
    return gt


def read_groundtruth(path: str | os.PathLike) -> dict:
    """Read a file written by :func:`write_groundtruth` back into the dict of
    :func:`groundtruth` (channels are stored sorted by name in the EXR)."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"ground-truth file '{path}' not found")
    bmp = mi.Bitmap(str(path))
    st = bmp.struct_()
    names = [st[i].name for i in range(len(st))]
    arr = np.array(bmp, dtype=np.float32)
    if arr.ndim == 2:
        arr = arr[..., None]
    missing = [c for c in CHANNELS if c not in names]
    if missing:
        raise UsageError(f"'{path}' is not a raycga ground-truth file (missing {missing})")
    col = {nm: arr[..., i] for i, nm in enumerate(names)}
    out = {}
    for layer, cs in LAYERS.items():
        planes = [col[f"{layer}.{c}"] for c in cs]
        out[layer] = planes[0] if len(planes) == 1 else np.stack(planes, axis=-1)
    return out

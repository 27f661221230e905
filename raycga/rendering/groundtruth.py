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

The layers split in two: what the rig alone decides (:func:`viewing_rays`:
rays, mirror points, normals, mask; :data:`RAY_LAYERS`) and what the scene
decides (:func:`trace_depth`: ``depth``).  A rig moved rigidly carries its
rays with it (:func:`pose_rays`), so many frames of one rig need its rays
once and one ``depth`` per frame (what :mod:`raycga.datasets` writes).
"""
from __future__ import annotations

import functools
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

__all__ = ["CHANNELS", "LAYERS", "RAY_LAYERS", "DEPTH_LAYERS", "groundtruth", "viewing_rays",
           "trace_depth", "sensor_depth", "pose_rays", "write_groundtruth", "write_layers",
           "read_groundtruth"]

#: The layers and their channels, in the order :func:`groundtruth` returns them.
LAYERS = {"ray_o": "XYZ", "ray_d": "XYZ", "mirror": "XYZ", "normal": "XYZ",
          "depth": "Y", "mask": "Y"}
#: The layers the rig alone decides (:func:`viewing_rays`): all but ``depth``.
RAY_LAYERS = {k: v for k, v in LAYERS.items() if k != "depth"}
#: The layer the scene decides (:func:`trace_depth`).
DEPTH_LAYERS = {"depth": "Y"}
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


def _pixel_centres(cw: int, ch: int) -> np.ndarray:
    """The film positions (N, 2) of the centres of a ``cw`` x ``ch`` crop
    window's pixels, row by row: film position = sample * crop_size +
    crop_offset (pixels)."""
    jj, ii = np.mgrid[0:ch, 0:cw]
    return np.c_[(ii.ravel() + 0.5) / cw, (jj.ravel() + 0.5) / ch]


@functools.lru_cache(maxsize=4)
def _film_samples(variant: str, cw: int, ch: int) -> "mi.Point2f":
    """:func:`_pixel_centres` as the variant's ``Point2f`` (kept: a
    dataset's every frame has the same film)."""
    return mi.Point2f(_pixel_centres(cw, ch).T.astype(np.float32))


def _film_rays(sensor):
    """The sensor's rays through the centres of its film's crop window and
    their weights, as float64 arrays ``(o, d, w)`` of shapes (N, 3), (N, 3), (N,)."""
    cw, ch = (int(v) for v in sensor.film().crop_size())
    if dr.size_v(mi.Float) == 1:       # scalar variant: one ray at a time
        samples = _pixel_centres(cw, ch)
        rays = [sensor.sample_ray(0.0, 0.5, mi.Point2f(*s), mi.Point2f(0.5, 0.5))
                for s in samples]
        o = np.array([np.array(r.o).ravel() for r, _ in rays], dtype=np.float64)
        d = np.array([np.array(r.d).ravel() for r, _ in rays], dtype=np.float64)
        w = np.array([float(np.array(wt).ravel()[0]) for _, wt in rays])
        return o, d, w
    ray, wt = sensor.sample_ray(0.0, 0.5, _film_samples(mi.variant(), cw, ch),
                                mi.Point2f(0.5, 0.5))
    return (np.array(ray.o, dtype=np.float64).T, np.array(ray.d, dtype=np.float64).T,
            np.array(wt, dtype=np.float64)[0])


def _check_film(sensor):
    film = sensor.film()
    cw, ch = (int(v) for v in film.crop_size())
    check_memory(GROUNDTRUTH_BYTES_PER_PIXEL * cw * ch,
                 f"the ground truth of a {cw}x{ch} film ({cw * ch / 1e6:.1f} Mpixel)",
                 "lower the resolution")
    return ch, cw


def viewing_rays(scene, sensor_index: int = 0) -> dict:
    """Every layer of :func:`groundtruth` but ``depth``: what the rig alone
    decides (its viewing rays, mirror points, normals and mask), without the
    scene's content.  A dict of float32 arrays of shape (H, W) (``mask``) or
    (H, W, 3); ``scene`` needs no content but the sensor."""
    sensor = _sensor(scene, sensor_index)
    ch, cw = _check_film(sensor)
    params = mi.traverse(sensor)
    M = as_matrix4(params["to_world"])
    alpha = float(params["eccentricity"])
    o, d, w = _film_rays(sensor)
    mask = w > 0.0
    local = (np.linalg.inv(M) @ np.c_[o, np.ones(len(o))].T).T[:, :3]
    r = np.linalg.norm(local, axis=1, keepdims=True)
    n_local = np.where(r > 0, local / np.where(r > 0, r, 1.0), 0.0) - [0.0, 0.0, alpha]
    n = (M[:3, :3] @ n_local.T).T
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    out = {"ray_o": o, "ray_d": d, "mirror": local, "normal": n}
    for k in out:
        out[k] = np.where(mask[:, None], out[k], 0.0).reshape(ch, cw, 3).astype(np.float32)
    out["mask"] = mask.reshape(ch, cw).astype(np.float32)
    return out


def trace_depth(scene, ray_o, ray_d, mask) -> np.ndarray:
    """``depth`` of :func:`groundtruth` for the rays ``(ray_o, ray_d)``
    (float32 (H, W, 3), world; traced as they are) where ``mask`` is non-zero:
    the distance to the scene's first surface (``scene.ray_intersect``),
    ``+inf`` where a ray meets nothing and where ``mask`` is 0.  float32 (H, W)."""
    m = np.asarray(mask) > 0
    depth = np.full(m.shape, np.inf, dtype=np.float32)
    o = np.ascontiguousarray(np.asarray(ray_o, dtype=np.float32)[m])
    d = np.ascontiguousarray(np.asarray(ray_d, dtype=np.float32)[m])
    if not len(o):
        return depth
    if dr.size_v(mi.Float) == 1:
        t = np.empty(len(o), dtype=np.float32)
        for k in range(len(o)):
            si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*o[k]), mi.Vector3f(*d[k])))
            t[k] = float(si.t) if bool(si.is_valid()) else np.inf
    else:
        si = scene.ray_intersect(mi.Ray3f(mi.Point3f(o.T), mi.Vector3f(d.T)))
        t = np.array(si.t, dtype=np.float32)
        t[~np.array(si.is_valid(), dtype=bool)] = np.inf
    depth[m] = t
    return depth


def sensor_depth(scene, sensor_index: int = 0) -> np.ndarray:
    """``depth`` of :func:`groundtruth`, alone (float32 (H, W)): the
    sensor's own rays traced as they are made, without the other layers
    (the same values, bit for bit: the same rays)."""
    sensor = _sensor(scene, sensor_index)
    ch, cw = _check_film(sensor)
    if dr.size_v(mi.Float) == 1:
        o, d, w = _film_rays(sensor)
        return trace_depth(scene, o.reshape(ch, cw, 3), d.reshape(ch, cw, 3),
                           (w > 0).reshape(ch, cw))
    ray, wt = sensor.sample_ray(0.0, 0.5, _film_samples(mi.variant(), cw, ch),
                                mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    t = dr.select(si.is_valid() & (wt[0] > 0.0), si.t, dr.inf)
    return np.array(t, dtype=np.float32).reshape(ch, cw)


def pose_rays(rays: dict, pose) -> dict:
    """The layers of :func:`viewing_rays` (or :func:`groundtruth`) of a rig
    at the identity pose, moved to ``pose`` (4x4, world-from-rig, a rotation
    times a uniform scale and a translation): ``ray_o`` as points, ``ray_d``
    and ``normal`` as directions (renormalised), in float64 and rounded to
    float32 once; ``mirror`` (the mirror's own frame) and ``mask`` as they
    are; a ``depth`` given times the pose's scale.

    The rays of a rig at the identity pose, posed, are the rays of the rig at
    ``pose`` up to their float32 rounding (tests/rendering/test_groundtruth.py).
    """
    M = np.asarray(pose, dtype=np.float64)
    A, t = M[:3, :3], M[:3, 3]
    scale = float(np.cbrt(np.linalg.det(A)))
    m = np.asarray(rays["mask"]) > 0
    out = dict(rays)
    for k, point in (("ray_o", True), ("ray_d", False), ("normal", False)):
        v = np.asarray(rays[k], dtype=np.float64)[m] @ A.T
        if point:
            v += t
        else:
            v /= np.linalg.norm(v, axis=1, keepdims=True)
        full = np.zeros(m.shape + (3,), dtype=np.float32)
        full[m] = v
        out[k] = full
    if "depth" in rays:
        out["depth"] = (np.asarray(rays["depth"], dtype=np.float64) * scale).astype(np.float32)
    return out


def groundtruth(scene, sensor_index: int = 0) -> dict:
    """The ground truth of the scene's catadioptric sensor: a dict of float32
    arrays of shape (H, W) (``depth``, ``mask``) or (H, W, 3) (``ray_o``,
    ``ray_d``, ``mirror``, ``normal``), H x W the film's crop window.  See the
    module documentation for their meaning: :func:`viewing_rays` and
    :func:`trace_depth` of its rays."""
    rays = viewing_rays(scene, sensor_index)
    rays["depth"] = trace_depth(scene, rays["ray_o"], rays["ray_d"], rays["mask"])
    return {k: rays[k] for k in LAYERS}


def write_layers(path: str | os.PathLike, arrays: dict, layers: dict | None = None) -> None:
    """Write the ``layers`` (default :data:`LAYERS`; a dict layer -> channel
    letters) of ``arrays`` as one float32 multi-layer EXR (channels
    ``layer.X``, ...), atomically: never a partial file."""
    layers = LAYERS if layers is None else layers
    planes = [arrays[layer][..., i] if len(cs) > 1 else arrays[layer]
              for layer, cs in layers.items() for i in range(len(cs))]
    names = [f"{layer}.{c}" for layer, cs in layers.items() for c in cs]
    arr = np.ascontiguousarray(np.stack(planes, axis=-1), dtype=np.float32)
    bmp = mi.Bitmap(arr, mi.Bitmap.PixelFormat.MultiChannel, names)
    atomic_write(path, lambda tmp: bmp.write(tmp))


def write_groundtruth(scene, path: str | os.PathLike, sensor_index: int = 0) -> dict:
    """Compute :func:`groundtruth` and write it as one multi-layer EXR at
    ``path`` (atomically: never a partial file).  Returns the arrays."""
    gt = groundtruth(scene, sensor_index)
    write_layers(path, gt)
    return gt


def read_groundtruth(path: str | os.PathLike, layers: dict | None = None) -> dict:
    """Read a file written by :func:`write_groundtruth` (or :func:`write_layers`
    with ``layers``) back into the dict of :func:`groundtruth` (channels are
    stored sorted by name in the EXR)."""
    layers = LAYERS if layers is None else layers
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"ground-truth file '{path}' not found")
    bmp = mi.Bitmap(str(path))
    st = bmp.struct_()
    names = [st[i].name for i in range(len(st))]
    arr = np.array(bmp, dtype=np.float32)
    if arr.ndim == 2:
        arr = arr[..., None]
    missing = [f"{layer}.{c}" for layer, cs in layers.items() for c in cs
               if f"{layer}.{c}" not in names]
    if missing:
        raise UsageError(f"'{path}' is not a raycga ground-truth file (missing {missing})")
    col = {nm: arr[..., i] for i, nm in enumerate(names)}
    out = {}
    for layer, cs in layers.items():
        planes = [col[f"{layer}.{c}"] for c in cs]
        out[layer] = planes[0] if len(planes) == 1 else np.stack(planes, axis=-1)
    return out

"""Rendering the frames of a dataset: what a worker does with one task.

:func:`render_frame` takes one frame's task (its specification, the dataset
folder, the thread count) and, in the worker's process:

1. finds the scene with the rig in it in the process's cache (keyed by
   variant, scene and rig; loaded on a miss: the content once per scene, the
   rig put into it once per rig) and moves the rig to the frame's pose
   through ``mi.traverse`` (``to_world`` and ``params.update()``: no reload);
2. skips the frame if it is already complete on disk
   (:func:`raycga.datasets.layout.verify_frame`);
3. renders it (:func:`raycga.rendering.render.render_image`, the frame's
   seed), computes the ground truth, and writes every file of the frame, its
   record last, into one :class:`raycga.atomic.OutputSet` renamed into place
   at the end: a worker killed at any point leaves no part of a frame (its
   staging folder, hidden, is removed by the client,
   :func:`raycga.datasets.layout.clear_staging`).

Errors raycga raises on purpose (:class:`~raycga.errors.RaycgaError`: a scene
Mitsuba refuses, a rig that cannot be built) are the frame's, and retrying
would repeat them: the task returns them as a failure with its cause.  Any
other exception (a file system error, a bug, memory) is raised, and the
engine retries the task.

The caches are the process's: a worker keeps :data:`MAX_CACHED` rigs in
scenes (least recently used dropped first); rendering holds a process-wide
lock, so a worker with several task threads renders one frame at a time.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import socket
import threading
import time
import traceback
from collections import OrderedDict
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import mitsuba as mi
import numpy as np
import psutil

from .. import __version__
from ..animation.trajectory import camera_model
from ..atomic import OutputSet, temporary_folder
from ..cameras import camera_files
from ..errors import RaycgaError, RenderError, UsageError
from ..rendering import outputs
from ..rendering import render as R
from ..rendering import rigs as rig_builders
from ..rendering.groundtruth import (DEPTH_LAYERS, LAYERS, RAY_LAYERS, pose_rays,
                                     read_groundtruth, sensor_depth, viewing_rays,
                                     write_groundtruth, write_layers)
from . import layout as L
from .manifest import RigVariant
from .scenes import compose, load_content, shipped_scene

__all__ = ["render_frame", "rendered_frames", "current_frame", "Posed", "rig_description",
           "write_rig_rays", "frame_groundtruth", "MAX_CACHED", "clear_caches"]

#: Rigs in scenes a worker process keeps loaded.
MAX_CACHED = 2

_LOCK = threading.RLock()
_CONTENT: OrderedDict = OrderedDict()      # (variant, scene) -> Content
_POSED: OrderedDict = OrderedDict()        # (variant, scene, rig) -> Posed
_CAMERA_BYTES: dict = {}                   # (root, rig, suffix, sha256) -> bytes
_RENDERED = [0]                            # frames this process has rendered
_CURRENT: list = [None]                    # the frame being rendered now


def rendered_frames() -> int:
    """How many frames this process has rendered (skipped ones not counted)."""
    return _RENDERED[0]


def current_frame() -> str | None:
    """The id of the frame this process is rendering now, or ``None``
    (``client.run(current_frame)`` asks every worker)."""
    return _CURRENT[0]


def _versions() -> dict:
    out = {"raycga": __version__}
    for name in ("mitsuba", "drjit"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "unknown"
    return out


_VERSIONS = _versions()


def _key(obj) -> str:
    return json.dumps(obj, sort_keys=True)


def _to_world(M) -> "mi.ScalarTransform4f":
    return mi.ScalarTransform4f(np.asarray(M, dtype=np.float64).tolist())


def _at_identity(rig: RigVariant, spp: int) -> tuple[dict, np.ndarray, dict]:
    """The rig's sensor dict, its size ``diag(scale, scale, scale, 1)`` and
    the exact sensor at the identity pose (``to_world`` the size: the rig's
    frame, world units).  The sampler (stratified) is made for a square count,
    which Mitsuba takes without a warning; render_image renders the frame's
    spp exactly, in passes it takes."""
    sensor = rig.sensor(spp=max(1, math.isqrt(int(spp))) ** 2)
    size = np.diag([rig.scale, rig.scale, rig.scale, 1.0])
    return sensor, size, dict(sensor, to_world=_to_world(size))


def _set(params, key, M) -> None:
    params[key] = type(params[key])(np.asarray(M, dtype=np.float64).tolist())


class Posed:
    """A rig in a scene, moved from pose to pose (:meth:`move`).

    On the exact path one scene holds the content and the ``catadioptric``
    sensor; it is rendered and gives the ground truth.  On the shape path the
    render scene holds the content, Mitsuba's camera and the mirror shape
    (:func:`raycga.rendering.rigs.shape_rig`), and a second scene of the same
    content with the exact sensor of the same rig gives the ground truth (the
    mirror shape would be hit at depth 0).  The sensor's ``to_world`` is
    ``pose @ diag(scale, scale, scale, 1)``.
    """

    def __init__(self, content, rig: RigVariant, integrator, spp: int, groundtruth: bool):
        self.rig = rig
        self.sensor, self.size, exact = _at_identity(rig, spp)
        if rig.path == "exact":
            self.scene = compose(content, integrator, {"sensor": exact})
            self.gt_scene = self.scene
        else:
            try:
                parts = rig_builders.shape_rig(exact, material=rig.material)
            except ValueError as e:
                raise RenderError(f"rig '{rig.id}': {e}") from e
            self.scene = compose(content, integrator, {"sensor": parts["camera"],
                                                      "mirror": parts["mirror"]})
            self.gt_scene = compose(content, None, {"sensor": exact}) if groundtruth else None
        self.params = mi.traverse(self.scene)
        self.gt_params = None if self.gt_scene is None or self.gt_scene is self.scene else \
            mi.traverse(self.gt_scene.sensors()[0])

    def move(self, pose) -> None:
        """Put the rig at ``pose`` (world-from-rig, 4x4)."""
        M = np.asarray(pose, dtype=np.float64) @ self.size
        if self.rig.path == "exact":
            _set(self.params, "sensor.to_world", M)
        else:
            parts = rig_builders.shape_rig(dict(self.sensor, to_world=_to_world(M)),
                                           material=self.rig.material)
            _set(self.params, "sensor.to_world", parts["camera"]["to_world"].matrix)
            _set(self.params, "mirror.to_world", parts["mirror"]["to_world"].matrix)
            if self.gt_params is not None:
                _set(self.gt_params, "to_world", M)
                self.gt_params.update()
        self.params.update()


def _cached(cache: OrderedDict, key, make):
    if key in cache:
        cache.move_to_end(key)
        return cache[key], False
    value = make()
    cache[key] = value
    while len(cache) > MAX_CACHED:
        cache.popitem(last=False)
    return value, True


def clear_caches() -> None:
    """Drop the process's loaded scenes (and their Mitsuba objects)."""
    with _LOCK:
        _POSED.clear()
        _CONTENT.clear()
        _CAMERA_BYTES.clear()


def _scene_file(scene: dict, scene_path: str | None) -> str | None:
    """The XML file of a scene on this machine (a shipped scene: this raycga's
    copy), checked against the plan's checksum."""
    if scene["kind"] != "xml":
        return None
    path = Path(shipped_scene(scene["source"]) if scene["shipped"] else scene_path or "")
    try:
        sha = L.sha256_file(path)
    except OSError as e:
        raise RenderError(f"scene '{scene['id']}': cannot read '{path}' ({e})") from e
    if sha != scene["sha256"]:
        raise RenderError(f"scene '{scene['id']}': '{path}' is not the file the plan was made "
                          "from (its checksum differs; another raycga, or an edited file)")
    return str(path)


def _posed(spec: dict, scene_path: str | None) -> tuple[Posed, bool]:
    variant = spec["variant"]
    skey = (variant, _key(spec["scene"]))

    def make():
        content, _ = _cached(_CONTENT, skey, lambda: load_content(
            spec["scene"], _scene_file(spec["scene"], scene_path)))
        integ = spec["scene"]["integrator"] or content.integrator or spec["integrator"]
        return Posed(content, RigVariant.from_identity(spec["rig"]), integ, spec["spp"],
                     spec["groundtruth"])
    return _cached(_POSED, skey + (_key(spec["rig"]),), make)


def _camera_bytes(root: Path, spec: dict) -> dict:
    """The rig's camera files (``rigs/RIG.*``), checked against the
    specification's checksums."""
    out = {}
    for suffix, sha in spec.get("camera_files", {}).items():
        key = (str(root), spec["rig"]["id"], suffix, sha)
        if key not in _CAMERA_BYTES:
            path = root / L.rig_paths(spec["rig"]["id"])[suffix]
            data = path.read_bytes()
            if hashlib.sha256(data).hexdigest() != sha:
                raise RenderError(f"'{path}' is not the rig's camera file the plan names "
                                  "(its checksum differs): rerun to rewrite the rig files")
            _CAMERA_BYTES[key] = data
        out[suffix] = _CAMERA_BYTES[key]
    return out


def _rays_file(root: Path, spec: dict) -> Path:
    """``rigs/RIG.rays.exr`` of the frame's rig, checked against its specification."""
    path = root / L.rig_paths(spec["rig"]["id"])["rays"]
    try:
        sha = L.sha256_file(path)
    except OSError as e:
        raise RenderError(f"the rig's rays '{path}' cannot be read ({e}): rerun to "
                          "rewrite the rig files") from e
    if sha != spec["rig_rays"]:
        raise RenderError(f"'{path}' is not the rig's rays the plan names (its checksum "
                          "differs): rerun to rewrite the rig files")
    return path


def write_rig_rays(rig: RigVariant, variant: str, path: str | os.PathLike) -> str:
    """Write ``rigs/RIG.rays.exr``: the rig's :func:`raycga.rendering.groundtruth.viewing_rays`
    at the identity pose (the sensor's ``to_world`` its size, ``diag(scale,
    scale, scale, 1)``: the rig's frame, world units), atomically, unless the
    file holds those bytes already; returns its SHA-256."""
    R.set_variant(variant)
    _, _, exact = _at_identity(rig, 1)
    try:
        scene = mi.load_dict({"type": "scene", "sensor": exact})
    except Exception as e:                 # Mitsuba's plain exceptions
        raise RenderError(f"rig '{rig.id}': {str(e).strip()}") from e
    rays = viewing_rays(scene)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with temporary_folder(path) as folder:
        tmp = Path(folder) / path.name
        write_layers(tmp, rays, RAY_LAYERS)
        sha = L.sha256_file(tmp)
        if not (path.is_file() and L.sha256_file(path) == sha):
            os.replace(tmp, path)
    return sha


def _record(root: Path, frame) -> dict:
    fid = frame if isinstance(frame, str) else frame["frame_id"]
    seq, _, num = fid.partition("/")
    path = root / L.record_path({"sequence": seq, "frame": int(num)}) if num.isdigit() else None
    if path is None or not path.is_file():
        raise UsageError(f"'{root}' has no complete frame '{fid}' (a frame id is SEQ/NNNNNN, "
                         "index.csv: frame_id)")
    return json.loads(path.read_text())


def frame_groundtruth(root: str | os.PathLike, frame) -> dict:
    """Every ground-truth layer of a dataset's frame, in world coordinates:
    the dict of :func:`raycga.rendering.groundtruth.groundtruth` (float32).

    ``frame`` is a frame id (``SEQ/NNNNNN``, an ``index.csv`` row's
    ``frame_id``) or its record.  With ``groundtruth = "depth"`` the rig's
    rays (``rigs/RIG.rays.exr``, checked against the frame's specification)
    moved by the frame's pose (:func:`raycga.rendering.groundtruth.pose_rays`)
    and the frame's depth; with ``"world"`` the frame's ``.gt.exr``.
    """
    root = Path(root)
    record = _record(root, frame)
    spec, files = record["spec"], record["files"]
    if spec["groundtruth"] == "world":
        return read_groundtruth(root / files["groundtruth"]["path"])
    if spec["groundtruth"] != "depth":
        raise UsageError(f"frame '{spec['frame_id']}' of '{root}' has no ground truth "
                         "(its dataset's groundtruth is false)")
    posed = pose_rays(read_groundtruth(_rays_file(root, spec), RAY_LAYERS), spec["pose"])
    # the depth file is the world's already (traced at the pose): not scaled again
    posed["depth"] = read_groundtruth(root / files["depth"]["path"], DEPTH_LAYERS)["depth"]
    return {k: posed[k] for k in LAYERS}


def _write(root: Path, spec: dict, spec_sha: str, posed: Posed, img, cameras: dict, clock):
    """Every file of the frame, its record last, in one OutputSet."""
    paths = L.frame_paths(spec)
    with OutputSet() as out:
        writes = outputs.image_writes(img, root / paths["image"])
        if spec["groundtruth"] == "depth":
            depth = sensor_depth(posed.gt_scene)
            clock("groundtruth")
            writes[root / paths["depth"]] = lambda tmp: write_layers(tmp, {"depth": depth},
                                                                      DEPTH_LAYERS)
        elif spec["groundtruth"] == "world":
            write_groundtruth(posed.gt_scene, out.staged(root / paths["groundtruth"]))
            out.add(root / paths["groundtruth"], None)
            clock("groundtruth")
        text = L.pose_text(spec)
        writes[root / paths["pose"]] = lambda tmp: Path(tmp).write_text(text)
        for suffix, data in cameras.items():
            writes[root / paths[L.CAMERA_ROLES[suffix]]] = \
                lambda tmp, data=data: Path(tmp).write_bytes(data)
        out.add_many(writes)               # the images and the depth encoded at once
        clock("write")
        files = {}
        for role, rel in paths.items():
            tmp = out.staged(root / rel)
            files[role] = {"path": rel, "sha256": L.sha256_file(tmp), "bytes": tmp.stat().st_size}
        clock("checksums")
        H, W = img.pixels.shape[:2]
        record = {"format": L.FRAME_FORMAT[0], "format_version": L.FRAME_FORMAT[1],
                  "frame_id": spec["frame_id"], "spec_sha256": spec_sha, "spec": spec,
                  "render": {"spp": int(img.spp), "passes": int(img.passes),
                             "channels": list(img.channels), "size": [int(W), int(H)]},
                  "versions": _VERSIONS, "files": files}
        data = (json.dumps(record, indent=1, sort_keys=True, allow_nan=False) + "\n").encode()
        out.add(root / L.record_path(spec), lambda tmp: Path(tmp).write_bytes(data))
    clock("commit")
    return record, hashlib.sha256(data).hexdigest()


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def render_frame(task: dict) -> dict:
    """Render and write one frame (see the module notes); returns its result:
    ``frame_id``, ``status`` (``done``, ``skipped``: complete already, or
    ``failed``: a :class:`~raycga.errors.RaycgaError`, with ``error`` and
    ``traceback``), ``record`` and ``record_sha256`` (done, skipped),
    ``seconds`` (by stage), ``worker`` (host:pid) and ``rss`` (the
    process's resident memory after the frame, bytes).

    ``task``: ``spec`` and ``spec_sha256`` (the frame), ``root`` (the dataset
    folder), ``scene_path`` (an XML scene's file; a shipped scene is this
    raycga's own copy), ``threads`` (render threads; ``None``: all cores),
    ``verify`` (``"checksums"`` or ``"sizes"``, :func:`raycga.datasets.layout.verify_frame`).
    """
    spec, spec_sha, root = task["spec"], task["spec_sha256"], Path(task["root"])
    result = {"frame_id": spec["frame_id"], "worker": _worker_name(), "seconds": {}}
    t = [time.perf_counter()]

    def clock(stage):
        now = time.perf_counter()
        result["seconds"][stage] = result["seconds"].get(stage, 0.0) + now - t[0]
        t[0] = now

    with _LOCK:
        _CURRENT[0] = spec["frame_id"]
        try:
            record, _ = L.verify_frame(root, spec, spec_sha, task.get("verify", "checksums"))
            clock("verify")
            if record is not None:
                result.update(status="skipped", record=record,
                              record_sha256=L.sha256_file(root / L.record_path(spec)))
            else:
                R.set_variant(spec["variant"])
                R.set_thread_count(task.get("threads"))
                posed, loaded = _posed(spec, task.get("scene_path"))
                clock("load" if loaded else "cached")
                posed.move(spec["pose"])
                clock("move")
                cameras = _camera_bytes(root, spec)
                img = R.render_image(posed.scene, spp=spec["spp"], seed=spec["seed"],
                                     progress=False)
                clock("render")
                record, rsha = _write(root, spec, spec_sha, posed, img, cameras, clock)
                result.update(status="done", record=record, record_sha256=rsha)
                _RENDERED[0] += 1
        except RaycgaError as e:
            result.update(status="failed", error=f"{type(e).__name__}: {e}",
                          traceback=traceback.format_exc())
        finally:
            _CURRENT[0] = None
    result["rss"] = psutil.Process().memory_info().rss
    return result


def rig_description(rig: RigVariant, variant: str, spp: int) -> tuple[dict, dict]:
    """A rig's ``rigs/RIG.json`` (builder, values, the sensor dict and its
    camera model, :func:`raycga.animation.trajectory.camera_model`) and the
    texts of its camera files in the rig's frame, by suffix (central rigs;
    ``{}`` for the others), computed at the identity pose in ``variant``."""
    R.set_variant(variant)
    sensor, _, exact = _at_identity(rig, spp)
    try:
        if rig.path == "exact":
            parts = {"sensor": exact}
        else:
            shape = rig_builders.shape_rig(exact, material=rig.material)
            parts = {"sensor": shape["camera"], "mirror": shape["mirror"]}
        scene = mi.load_dict({"type": "scene", **parts})
        model = camera_model(mi.load_dict(exact))
    except Exception as e:                 # Mitsuba's plain exceptions, the builders' ValueError
        raise RenderError(f"rig '{rig.id}': {str(e).strip()}") from e
    cam = outputs.render_camera(scene)
    files = camera_files(cam) if cam is not None else {}
    desc = {"id": rig.id, "name": rig.name, "builder": rig.builder, "params": rig.params,
            "path": rig.path, "material": rig.material, "scale": rig.scale,
            "displace": rig.displace, "central": cam is not None,
            "sensor": json.loads(json.dumps(sensor, default=str)),
            "camera_model": model, "camera_files": sorted(files)}
    return desc, files

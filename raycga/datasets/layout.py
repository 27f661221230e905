"""What a dataset folder holds, and how each file is checked (no Mitsuba).

Layout of ``DIR`` (``raycga dataset MANIFEST --out DIR``)::

    DIR/dataset.json            the description: every convention, the plan, the columns
    DIR/README.md               the same conventions in prose
    DIR/manifest.toml           the manifest the dataset was made from (a copy)
    DIR/index.csv               one row per planned frame (INDEX_COLUMNS), rewritten
                                atomically by the client
    DIR/failures.json           the frames that failed, with their causes
    DIR/log.jsonl               one line per frame done, skipped or failed in each run
                                (timings, worker, memory): informational, append-only
    DIR/rigs/RIG.json           each rig: builder, values, sensor, camera model
    DIR/rigs/RIG.omnidir.json   a central rig's camera files, in the rig's frame
         RIG.opencv.yaml, RIG.kalibr.yaml
    DIR/rigs/RIG.rays.exr       the rig's ground-truth rays, in the rig's frame: every
                                layer of raycga.rendering.groundtruth but depth
                                (groundtruth "depth", the default)
    DIR/frames/SEQ/groundtruth.txt   the sequence's poses (TUM), its complete frames
    DIR/frames/SEQ/NNNNNN.exr        the image (every channel of the film, float32)
                      NNNNNN.png        its 8-bit sRGB preview
                      NNNNNN.depth.exr  the depth along the posed sensor's rays (groundtruth
                                        "depth"; frame_groundtruth gives every layer)
                      NNNNNN.gt.exr     every ground-truth layer, world (groundtruth "world")
                      NNNNNN.pose.txt   the pose (one TUM line)
                      NNNNNN.omnidir.json, .opencv.yaml, .kalibr.yaml   the rig's camera
                                        files (central rigs; the bytes of rigs/RIG.*)
                      NNNNNN.json       the frame's record: its specification and the
                                        SHA-256 and size of each of its other files

``SEQ`` is ``RIG__SCENE__TRAJECTORY``; ``NNNNNN`` the frame's number in its
sequence.  A frame's files, its record included, are renamed into place
together (:class:`raycga.atomic.OutputSet`): a frame is on disk whole or not
at all, and it is *complete* when its record's specification checksum is the
planned frame's (:func:`raycga.datasets.manifest.spec_sha256`) and every file
the record names has its size and SHA-256 (:func:`verify_frame`).
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import shutil
from pathlib import Path

import numpy as np

from .. import __version__
from ..atomic import write_text
from ..cameras import CAMERA_FILE_SUFFIXES
from ..rendering.groundtruth import CHANNELS as GROUNDTRUTH_CHANNELS
from ..rendering.groundtruth import DEPTH_LAYERS, RAY_LAYERS

__all__ = ["DATASET_FORMAT", "FRAME_FORMAT", "ROLES", "CAMERA_ROLES", "INDEX_COLUMNS", "VERIFY",
           "frame_stem", "frame_paths", "record_path", "sha256_file", "verify_frame",
           "index_row", "index_text", "read_index", "pose_text", "describe", "readme",
           "clear_staging", "rig_paths"]

#: The ``format`` tag and version of ``dataset.json`` and of the frame records.
DATASET_FORMAT = ("raycga.dataset", 2)
FRAME_FORMAT = ("raycga.dataset-frame", 2)

#: A central rig's camera files, by suffix -> their role (index column).
CAMERA_ROLES = {".omnidir.json": "omnidir", ".opencv.yaml": "opencv", ".kalibr.yaml": "kalibr"}
assert tuple(CAMERA_ROLES) == CAMERA_FILE_SUFFIXES

#: Every file a frame may have, by role -> suffix (the record, ``.json``, names them).
ROLES = {"image": ".exr", "preview": ".png", "depth": ".depth.exr", "groundtruth": ".gt.exr",
         "pose": ".pose.txt",
         **{role: suffix for suffix, role in CAMERA_ROLES.items()}}
RECORD_SUFFIX = ".json"

#: The columns of ``index.csv`` and what each holds.
INDEX_COLUMNS = {
    "frame_id": "SEQ/NNNNNN: the frame's id (its files are frames/SEQ/NNNNNN.*)",
    "status": "done (the files are complete), failed (see error and failures.json) or "
              "pending (not rendered yet)",
    "sequence": "SEQ = RIG__SCENE__TRAJECTORY",
    "frame": "the frame's number in its sequence (0, 1, ...)",
    "rig": "the rig's id (rigs/RIG.json)",
    "scene": "the scene's id (dataset.json: scenes)",
    "trajectory": "the trajectory's id (dataset.json: trajectories)",
    "timestamp": "the pose's time (TUM timestamp; the key poses' unit, or frame / fps)",
    "tx": "the pose: world-from-rig translation, world units",
    "ty": "", "tz": "",
    "qx": "the pose: world-from-rig rotation, Hamilton unit quaternion, scalar last",
    "qy": "", "qz": "", "qw": "",
    "pose_scale": "the pose's uniform scale (1 but for dilating key poses)",
    "seed": "the frame's render seed (0 .. 2^32 - 1, distinct within the dataset): pass i "
            "of the render is seeded raycga.rendering.render.pass_seed(seed, i) (seed * 65536 + "
            "i below 2^16)",
    "spp": "samples per pixel asked for",
    "variant": "the Mitsuba variant rendered in",
    **{role: f"path of the frame's {role} file, relative to the dataset folder (empty: none)"
       for role in ROLES},
    "record": "path of the frame's record (NNNNNN.json)",
    **{f"{role}_sha256": f"SHA-256 of the {role} file's bytes" for role in ROLES},
    "record_sha256": "SHA-256 of the record's bytes",
    "spec_sha256": "SHA-256 of the frame's specification (canonical JSON): the frame is "
                   "re-rendered when its specification changes",
    "error": "why the frame failed (failed rows)",
}
for _k, _v in list(INDEX_COLUMNS.items()):        # the tx, ty, ... continuations
    if not _v:
        INDEX_COLUMNS[_k] = "(as above)"


def frame_stem(spec: dict) -> str:
    """``frames/SEQ/NNNNNN``, relative to the dataset folder."""
    return f"frames/{spec['sequence']}/{int(spec['frame']):06d}"


def frame_paths(spec: dict) -> dict:
    """The files a frame has, by role, relative to the dataset folder."""
    stem = frame_stem(spec)
    gt = {"depth": ["depth"], "world": ["groundtruth"]}.get(spec["groundtruth"], [])
    roles = ["image", "preview"] + gt + ["pose"]
    roles += [CAMERA_ROLES[s] for s in spec.get("camera_files", {})]
    return {role: stem + ROLES[role] for role in roles}


def record_path(spec: dict) -> str:
    return frame_stem(spec) + RECORD_SUFFIX


def rig_paths(rig_id: str) -> dict:
    """A rig's files in ``rigs/``: ``{"json": ..., "rays": ..., ".omnidir.json": ..., ...}``."""
    return {"json": f"rigs/{rig_id}.json", "rays": f"rigs/{rig_id}.rays.exr",
            **{s: f"rigs/{rig_id}{s}" for s in CAMERA_FILE_SUFFIXES}}


def sha256_file(path: str | os.PathLike) -> str:
    """The SHA-256 of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


VERIFY = ("checksums", "sizes")


def verify_frame(root: str | os.PathLike, spec: dict, spec_sha: str, verify: str = "checksums"):
    """``(record, None)`` if the frame of ``spec`` is complete in ``root``,
    else ``(None, reason)``: no record, a record of another specification,
    a file missing or of another size or (``verify="checksums"``, the
    default) another SHA-256 than its record's.  ``verify="sizes"`` reads no
    file's contents but the record (much faster on large datasets; a file
    corrupted in place at the same size goes unnoticed)."""
    if verify not in VERIFY:
        raise ValueError(f"verify: expected one of {VERIFY}, got {verify!r}")
    root = Path(root)
    rp = root / record_path(spec)
    try:
        record = json.loads(rp.read_text())
    except FileNotFoundError:
        return None, "not rendered"
    except (OSError, ValueError) as e:
        return None, f"unreadable record ({e})"
    if not isinstance(record, dict) or record.get("format") != FRAME_FORMAT[0]:
        return None, "not a frame record"
    if record.get("spec_sha256") != spec_sha:
        return None, "rendered from another specification"
    files = record.get("files", {})
    if set(files) != set(frame_paths(spec)):
        return None, "another set of files"
    for role, f in files.items():
        p = root / f["path"]
        try:
            size = p.stat().st_size
        except OSError:
            return None, f"{role} file missing"
        if size != f["bytes"]:
            return None, f"{role} file has {size} bytes, the record {f['bytes']}"
        if verify == "checksums" and sha256_file(p) != f["sha256"]:
            return None, f"{role} file's checksum differs from the record's"
    return record, None


def pose_text(spec: dict) -> str:
    """The frame's pose file: a comment line and its TUM line."""
    return ("# timestamp tx ty tz qx qy qz qw (TUM; world-from-rig, see dataset.json)\n"
            + spec["tum"] + "\n")


def index_row(spec: dict, spec_sha: str, status: str, record: dict | None = None,
              record_sha: str = "", error: str = "") -> dict:
    """The ``index.csv`` row of a frame."""
    t = spec["tum"].split()
    M = np.asarray(spec["pose"], dtype=np.float64)
    row = {"frame_id": spec["frame_id"], "status": status, "sequence": spec["sequence"],
           "frame": spec["frame"], "rig": spec["rig"]["id"], "scene": spec["scene"]["id"],
           "trajectory": spec["trajectory"], "timestamp": t[0],
           **dict(zip(("tx", "ty", "tz", "qx", "qy", "qz", "qw"), t[1:])),
           "pose_scale": f"{float(np.cbrt(np.linalg.det(M[:3, :3]))):.12g}",
           "seed": spec["seed"], "spp": spec["spp"], "variant": spec["variant"]}
    files = record["files"] if record else {}
    for role in ROLES:
        row[role] = files[role]["path"] if role in files else ""
        row[f"{role}_sha256"] = files[role]["sha256"] if role in files else ""
    row["record"] = record_path(spec) if record else ""
    row["record_sha256"] = record_sha
    row["spec_sha256"] = spec_sha
    row["error"] = error
    return {k: row.get(k, "") for k in INDEX_COLUMNS}


def index_text(rows) -> str:
    """``index.csv``'s text (RFC 4180, a header line, ``\\n`` line ends)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(INDEX_COLUMNS), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def read_index(root: str | os.PathLike) -> list[dict]:
    """The rows of ``DIR/index.csv`` (dicts of strings)."""
    with open(Path(root) / "index.csv", newline="") as f:
        return list(csv.DictReader(f))


def clear_staging(root: str | os.PathLike) -> int:
    """Remove the staging folders a killed writer left in ``frames/*/`` (hidden
    folders; a frame is committed by renaming out of them, so what is left
    in one is never part of the dataset); returns how many.  Call it only
    when no writer is at work (the dataset lock is held, every task ended)."""
    n = 0
    frames = Path(root) / "frames"
    if not frames.is_dir():
        return 0
    for seq in frames.iterdir():
        if not seq.is_dir():
            continue
        for p in seq.iterdir():
            if p.name.startswith(".") and p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
                n += 1
    return n


# ------------------------------------------------------------------ description

CONVENTIONS = {
    "image": "NNNNNN.exr: every channel of the film, float32, linear (R, G, B for the RGB "
             "variants), its metadata raycga.spp (samples rendered) and raycga.passes; "
             "NNNNNN.png: the colour as 8-bit sRGB (a preview, clipped). Pixel (u, v) = "
             "(column, row); the top-left corner of pixel (0, 0) is (0, 0), its centre "
             "(0.5, 0.5).",
    "groundtruth": "At every pixel centre, the rig's own viewing ray after the mirror and "
                   "what it meets, float32 (raycga.rendering.groundtruth): ray_o.XYZ (the "
                   "mirror hit), ray_d.XYZ (unit direction), mirror.XYZ (the hit in the "
                   "mirror's local frame), normal.XYZ (the mirror's unit normal, away from the "
                   "focus), depth.Y (distance along ray_d to the first surface of the scene, "
                   "world units; +inf where nothing), mask.Y (1 where the pixel sees the "
                   "mirror); where mask is 0 the rays are 0 and depth +inf. With groundtruth "
                   "'depth' (the default) the layers but depth are the rig's, once, in the "
                   "rig's frame (rigs/RIG.rays.exr: the rig at the identity pose), and each "
                   "frame has NNNNNN.depth.exr: the depth along the posed sensor's own rays "
                   "(those it rendered the frame with). raycga.datasets.frame_groundtruth(DIR, "
                   "FRAME_ID) gives every layer in world coordinates: the rig's rays moved by "
                   "the frame's pose (raycga.rendering.groundtruth.pose_rays: ray_o as points, "
                   "ray_d and normal as directions, in float64, rounded to float32 once; the "
                   "sensor's own rays up to that rounding) and the depth. With 'world' each "
                   "frame has NNNNNN.gt.exr, every layer in world coordinates from the posed "
                   "sensor itself (as raycga groundtruth writes; its depth the same, bit for "
                   "bit). "
                   "On the shape path the ground truth is the exact sensor's of the same rig, "
                   "in the scene without the mirror shape.",
    "rig_frame": "The rig's frame: the mirror frame (origin at the focus, the single "
                 "viewpoint of a central rig; +z the mirror axis from the vertex through the "
                 "focus; image column u grows with +x, row v with +y, or -y for the "
                 "ellipsoidal rig that looks down), in world units: p_rig = scale * p_local, "
                 "scale the rig's size (rigs/RIG.json: scale) and p_local the builder's "
                 "local units (raycga.rendering.rigs).",
    "pose": "NNNNNN.pose.txt, index.csv (tx..qw) and frames/SEQ/groundtruth.txt: TUM RGB-D "
            "'timestamp tx ty tz qx qy qz qw', world-from-rig: p_world = s R(q) p_rig + t "
            "(s: pose_scale, 1 but for dilating key poses), Hamilton unit quaternion with "
            "the scalar last, quaternion signs continuous along a sequence. The sensor's "
            "to_world is the pose times diag(scale, scale, scale, 1).",
    "camera_files": "NNNNNN.omnidir.json, .opencv.yaml, .kalibr.yaml (central rigs: para, "
                    "hyper, ellipsoidal, undisplaced): the rig's camera in the rig's frame, "
                    "the same bytes for every frame of the rig (rigs/RIG.*; "
                    "raycga.cameras.camera_files of the rig at the identity pose): their "
                    "rvec/tvec (R, t) map rig-frame points to the omnidir camera frame. A "
                    "world point X lands on the pixel cv2.omnidir.projectPoints(X_rig, rvec, "
                    "tvec, K, xi, D) gives with X_rig = R(q)^T (X - t) / s, the frame's pose "
                    "(q, t, s); equivalently rvec, tvec of the world: R_cam R(q)^T / s and "
                    "t_cam - R_cam R(q)^T t / s. OpenCV's pixel centres are at integers (the "
                    "files say so).",
    "noncentral": "Rigs without a single viewpoint (displaced cameras, the spherical mirror, "
                  "a perspective camera below a paraboloid) have no camera files: their "
                  "model is the per-pixel rays of the ground truth: rigs/RIG.rays.exr "
                  "(ray_o, ray_d in the rig's frame; groundtruth 'depth') or each frame's "
                  "NNNNNN.gt.exr (world; groundtruth 'world').",
    "seeds": "Every frame's seed is the first 32 bits of sha256('DATASET_SEED:FRAME_ID'), "
             "or where two frames' collide, of sha256('DATASET_SEED:FRAME_ID:K') for the "
             "first K that makes it distinct, frame ids in sorted order "
             "(raycga.datasets.manifest.frame_seeds); the same manifest gives the same "
             "images, bit for bit, on any number of workers and threads.",
    "checksums": "SHA-256 of each file's bytes, in the frame's record (NNNNNN.json: "
                 "files.ROLE.sha256, .bytes) and in index.csv (ROLE_sha256).",
    "resume": "Re-running the same command keeps every frame whose record has the planned "
              "specification's checksum and whose files have the recorded sizes and "
              "checksums, and renders the others (missing, corrupt, failed, or planned "
              "differently). A frame appears whole or not at all.",
}


def describe(plan, variant: str, rigs: dict, frames: int) -> dict:
    """``dataset.json``: the format, the plan's parts and every convention."""
    return {
        "format": DATASET_FORMAT[0], "format_version": DATASET_FORMAT[1],
        "name": plan.name, "made_by": f"raycga {__version__}", "manifest": "manifest.toml",
        "manifest_sha256": hashlib.sha256(plan.text.encode()).hexdigest(),
        "variant": variant, "seed": plan.seed, "spp": plan.spp,
        "groundtruth": plan.groundtruth, "frames": frames,
        "sequences": [{"id": s.id, "rig": s.rig, "scene": s.scene, "trajectory": s.trajectory,
                       "frames": plan.trajectories[s.trajectory].frames} for s in plan.sequences],
        "rigs": rigs,
        "scenes": {k: v.identity() for k, v in plan.scenes.items()},
        "trajectories": {k: {"kind": t.kind, "frames": t.frames, "scheme": t.scheme,
                             "times": [float(x) for x in t.times]}
                         for k, t in plan.trajectories.items()},
        "groundtruth_channels": {"rays": [f"{k}.{c}" for k, cs in RAY_LAYERS.items()
                                          for c in cs],
                                 "depth": [f"{k}.{c}" for k, cs in DEPTH_LAYERS.items()
                                           for c in cs],
                                 "groundtruth": list(GROUNDTRUTH_CHANNELS)},
        "files": {role: f"frames/SEQ/NNNNNN{suffix}" for role, suffix in ROLES.items()},
        "record": "frames/SEQ/NNNNNN.json",
        "index_columns": INDEX_COLUMNS,
        "conventions": CONVENTIONS,
    }


def readme(desc: dict) -> str:
    """``README.md`` of a dataset: its parts and conventions in prose."""
    lines = [f"# {desc['name']}", "",
             f"A dataset made by {desc['made_by']} from `manifest.toml` "
             f"(`raycga dataset manifest.toml --out DIR`): {desc['frames']} frames in "
             f"{len(desc['sequences'])} sequences, {desc['spp']} samples per pixel, Mitsuba "
             f"variant `{desc['variant']}`. `dataset.json` holds everything below as data.", "",
             "## Files", ""]
    lines += [f"- `{p}`: {role}" for role, p in desc["files"].items()]
    lines += [f"- `{desc['record']}`: the frame's record (specification, checksums)",
              "- `index.csv`: one row per frame (columns below)",
              "- `failures.json`: the frames that failed and why",
              "- `rigs/RIG.json` (and a central rig's camera files, and its rays "
              "`rigs/RIG.rays.exr`): each rig", "",
              "## Conventions", ""]
    lines += [f"- **{k}**: {v}" for k, v in desc["conventions"].items()]
    lines += ["", "## index.csv", ""]
    lines += [f"- `{k}`: {v}" for k, v in desc["index_columns"].items()]
    lines += ["", "## Sequences", "", "| sequence | rig | scene | trajectory | frames |",
              "|---|---|---|---|---|"]
    lines += [f"| {s['id']} | {s['rig']} | {s['scene']} | {s['trajectory']} | {s['frames']} |"
              for s in desc["sequences"]]
    return "\n".join(lines) + "\n"


def write_json(path, obj) -> None:
    """Write ``obj`` as indented JSON, atomically."""
    write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


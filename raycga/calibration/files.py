"""The files of a calibration view set, written all or nothing.

:func:`write_view_set` writes into one folder::

    view_0000.exr, view_0000.png, ...   each view's render (EXR: every channel, float;
                                        PNG: the 8-bit sRGB picture a detector reads)
    opencv_points.npz                   OpenCV: object and image points per view
    opencv_points.json                  the same as JSON
    corners.csv                         every corner of every view, one line each
    calibration.json                    the set: rig, target, poses, ground truth, files
    target.kalibr.yaml                  Kalibr's target file (checkerboards)
    camera.omnidir.json, camera.opencv.yaml, camera.kalibr.yaml
                                        the true camera model (central rigs;
                                        raycga.cameras.camera_files; .kalibr.yaml is
                                        Kalibr's camchain, raycga.cameras.kalibr)

Pixels
------
Every pixel coordinate in these files is in OpenCV's (and Kalibr's)
convention: pixel centres at integers, ``(0, 0)`` the centre of the top-left
pixel, ``u`` the column, ``v`` the row.  (raycga's continuous coordinates,
pixel centres at ``i + 0.5``, are these plus 0.5.)

OpenCV
------
``opencv_points.npz`` holds, for view ``k``, ``object_points_kkkk`` (1, N, 3)
and ``image_points_kkkk`` (1, N, 2), float64, the layout
``cv2.omnidir.calibrate`` takes (a list of such arrays, one per view), of the
view's *visible* corners, with ``corner_ids_kkkk`` (N,) (the target's corner
ids, :mod:`raycga.calibration.targets`); and ``image_size`` ``[W, H]``,
``views``, ``pattern_size`` (checkerboards: OpenCV's ``patternSize``).
Object points are in the target frame (world units).  ``opencv_points.json``
has the same under ``"views"`` (a list of ``{"view", "image",
"corner_ids", "object_points", "image_points"}``).  :func:`read_opencv_points`
reads either back as the lists ``calibrate`` takes::

    obj, img, ids, size = read_opencv_points("out/opencv_points.npz")
    rms, K, xi, D, rvecs, tvecs, idx = cv2.omnidir.calibrate(obj, img, size, None, None, None,
                                                               flags, criteria)

Kalibr
------
``target.kalibr.yaml`` is Kalibr's ``checkerboard`` target (``targetRows``,
``targetCols``: inner corners; ``rowSpacingMeters``, ``colSpacingMeters``:
the square, in the scene's world units, which Kalibr calls metres); a square
grid has no Kalibr target type (an ``aprilgrid`` needs its tags), so it gets
none.  ``camera.kalibr.yaml`` is the true model as Kalibr's camchain.

Plain
-----
``corners.csv``: ``view,corner,X,Y,Z,u,v,visible``: the corner's world point
(the rig's world: the mirror's local frame, focus at the origin, for a rig
without ``to_world``), its exact pixel (empty where not visible) and
``visible`` (1 or 0).  ``calibration.json`` (``"format":
"raycga.calibration"``) holds the rig's sensor, its model (central rigs: the
unified model in the camera files' convention and as ``cv2.omnidir.calibrate``
returns it, :func:`calibrate_frame`), the target, the settings, the files,
and per view the image names, the pose ``world_from_target``, the target's
pose in ``calibrate``'s camera frame (central rigs) and every corner's id,
world point, pixel and visibility.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import re
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import __version__
from ..atomic import OutputSet, check_output_dir, locked, signals_deferred
from ..cameras import camera_file_paths, camera_files
from ..cameras.kalibr import kalibr_camchain
from ..errors import UsageError
from ..rendering import outputs
from .targets import Checkerboard

__all__ = ["FORMAT", "FORMAT_VERSION", "PIXELS", "view_names", "opencv_points",
           "opencv_points_json", "read_opencv_points", "kalibr_target_yaml", "corners_csv",
           "calibrate_frame", "manifest", "view_set_paths", "write_view_set"]

FORMAT = "raycga.calibration"
FORMAT_VERSION = 1

PIXELS = ("OpenCV's convention: pixel centres at integer coordinates, (0, 0) the centre of "
          "the top-left pixel, u the column, v the row (raycga's continuous coordinates are "
          "u + 0.5, v + 0.5)")

_VIEW_RE = re.compile(r"^view_(\d{4,})\.(exr|png)$")


def view_names(k: int) -> dict:
    """The file names of view ``k``'s images."""
    return {"image": f"view_{k:04d}.exr", "preview": f"view_{k:04d}.png"}


def _visible_points(vs, k):
    t = vs.truths[k]
    ids = np.flatnonzero(t.visible)
    obj = vs.target.corners()[ids]
    return ids, obj, t.opencv_pixels[ids]


def opencv_points(vs):
    """``(object_points, image_points, corner_ids)``: per view, the visible
    corners' object points (1, N, 3), OpenCV pixels (1, N, 2), both float64,
    and ids (N,): the lists ``cv2.omnidir.calibrate`` takes."""
    obj, img, ids = [], [], []
    for k in range(len(vs)):
        i, o, p = _visible_points(vs, k)
        obj.append(o.reshape(1, -1, 3).astype(np.float64))
        img.append(p.reshape(1, -1, 2).astype(np.float64))
        ids.append(i)
    return obj, img, ids


def _npz_arrays(vs) -> dict:
    obj, img, ids = opencv_points(vs)
    out = {"image_size": np.array(vs.resolution, dtype=np.int64),
           "views": np.array(len(vs), dtype=np.int64)}
    if isinstance(vs.target, Checkerboard):
        out["pattern_size"] = np.array(vs.target.pattern_size, dtype=np.int64)
    for k, (o, p, i) in enumerate(zip(obj, img, ids)):
        out[f"object_points_{k:04d}"] = o
        out[f"image_points_{k:04d}"] = p
        out[f"corner_ids_{k:04d}"] = i.astype(np.int64)
    return out


def _write_npz(arrays, path):
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def _json_text(data) -> str:
    """JSON with numbers that read back exactly (``repr`` of each double)."""
    return json.dumps(data, indent=1, allow_nan=False) + "\n"


def _rows(a):
    return np.asarray(a, dtype=np.float64).tolist()


def opencv_points_json(vs) -> str:
    """The text of ``opencv_points.json`` (module notes)."""
    obj, img, ids = opencv_points(vs)
    data = {"format": FORMAT + ".opencv", "format_version": FORMAT_VERSION,
            "pixels": PIXELS, "image_size": list(vs.resolution),
            "object_points": "target frame, world units (raycga.calibration.targets)",
            "read": "obj = [np.array(v['object_points']).reshape(1, -1, 3) for v in views], "
                    "img likewise (1, -1, 2): the lists cv2.omnidir.calibrate takes",
            "views": [{"view": k, "image": view_names(k)["preview"],
                       "corner_ids": [int(v) for v in i],
                       "object_points": _rows(o.reshape(-1, 3)),
                       "image_points": _rows(p.reshape(-1, 2))}
                      for k, (o, p, i) in enumerate(zip(obj, img, ids))]}
    if isinstance(vs.target, Checkerboard):
        data["pattern_size"] = list(vs.target.pattern_size)
    return _json_text(data)


def read_opencv_points(path):
    """``(object_points, image_points, corner_ids, image_size)`` from an
    ``opencv_points.npz`` or ``.json`` (module notes): lists per view, arrays
    (1, N, 3) and (1, N, 2) float64, and ``(W, H)``."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"'{path}': no such file")
    try:
        if path.suffix == ".npz":
            with np.load(path) as d:
                n = int(d["views"])
                return ([d[f"object_points_{k:04d}"] for k in range(n)],
                        [d[f"image_points_{k:04d}"] for k in range(n)],
                        [d[f"corner_ids_{k:04d}"] for k in range(n)],
                        tuple(int(v) for v in d["image_size"]))
        data = json.loads(path.read_text())
        views = data["views"]
        return ([np.array(v["object_points"], dtype=np.float64).reshape(1, -1, 3) for v in views],
                [np.array(v["image_points"], dtype=np.float64).reshape(1, -1, 2) for v in views],
                [np.array(v["corner_ids"], dtype=np.int64) for v in views],
                tuple(int(v) for v in data["image_size"]))
    except (KeyError, ValueError, TypeError, OSError) as e:
        raise UsageError(f"'{path}': not an OpenCV points file of raycga ({e})") from e


def _yaml_float(x) -> str:
    """A double as YAML 1.1 reads it as a float (a decimal point, the shortest repr)."""
    r = repr(float(x))
    if "e" in r and "." not in r:
        m, e = r.split("e")
        r = f"{m}.0e{e}"
    return r


def kalibr_target_yaml(target):
    """Kalibr's target file of a checkerboard (module notes), or ``None`` for a
    target Kalibr has no type for (a square grid) or a board with fewer than
    3 inner corners a side (Kalibr's minimum)."""
    if not isinstance(target, Checkerboard):
        return None
    cols, rows = target.pattern_size
    if cols < 3 or rows < 3:
        return None
    s = _yaml_float(target.square)
    return "\n".join([
        f"# raycga {__version__} calibration target, as Kalibr's target file "
        "(kalibr_common/ConfigReader.py: CalibrationTargetParameters).",
        f"# A checkerboard of {target.rows} x {target.cols} squares of side {s} (world units, "
        "which Kalibr calls metres), with a white margin",
        f"# of {_yaml_float(target.margin)}; targetRows x targetCols are its inner corners "
        "(OpenCV's patternSize is (targetCols, targetRows)).",
        "# Corner ids as raycga's (row-major, r * targetCols + c); Kalibr puts corner (r, c) at "
        "(r * rowSpacing, c * colSpacing, 0),",
        "# raycga at (c * square, r * square, 0): x and y swapped, a reflection in the plane "
        "that a planar target's pose absorbs.",
        "target_type: 'checkerboard'",
        f"targetCols: {cols}",
        f"targetRows: {rows}",
        f"rowSpacingMeters: {s}",
        f"colSpacingMeters: {s}",
    ]) + "\n"


def _csv_number(x) -> str:
    return "" if not math.isfinite(x) else repr(float(x))


def corners_csv(vs) -> str:
    """The text of ``corners.csv`` (module notes)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["view", "corner", "X", "Y", "Z", "u", "v", "visible"])
    for k, t in enumerate(vs.truths):
        px = t.opencv_pixels
        for i in range(len(t.visible)):
            w.writerow([k, i, *(repr(float(c)) for c in t.corners_world[i]),
                        _csv_number(px[i, 0]), _csv_number(px[i, 1]), int(t.visible[i])])
    return buf.getvalue()


def calibrate_frame(camera, truths=()) -> dict:
    """The true camera as ``cv2.omnidir.calibrate`` returns it.

    ``calibrate`` forces ``fx, fy > 0``; a one-mirror image is mirrored, so
    its camera frame is the camera file's with ``y`` negated (Kalibr's frame,
    :func:`raycga.cameras.kalibr.kalibr_camchain`: ``X = A X_world + b``, ``A
    = S R`` a reflection).  Returns ``xi``, ``fx``, ``fy``, ``cx``, ``cy``
    (OpenCV pixels), ``skew`` (``K[0, 1]`` times the sign of ``fy``: 0 for
    raycga's rigs) and, per view of ``truths``, the target's pose
    in that frame as ``calibrate`` gives it (``rvec``, ``tvec``): for the
    planar target's points (``z = 0``) ``A R_wt`` equals the proper rotation
    ``A R_wt F``, ``F = diag(1, 1, det A)``, and ``tvec = A t_wt + b``."""
    k = kalibr_camchain(camera)
    xi, fu, fv, pu, pv = k["intrinsics"]
    A, b = k["A"], k["b"]
    F = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(A)))])
    poses = []
    for t in truths:
        M = t.world_from_target
        R = A @ M[:3, :3] @ F
        poses.append({"rvec": Rotation.from_matrix(R).as_rotvec().tolist(),
                      "tvec": (A @ M[:3, 3] + b).tolist()})
    return {"xi": xi, "fx": fu, "fy": fv, "cx": pu, "cy": pv,
            "skew": float(k["skew"]) * float(k["S"][1, 1]),
            "frame": "the camera files' omnidir frame with y negated (A = S R, b = S t: "
                     f"S = diag({', '.join(repr(float(v)) for v in np.diag(k['S']))}))",
            "A": _rows(A), "b": _rows(b), "views": poses}


def _sensor_json(sensor) -> dict:
    out = {}
    for key, v in sensor.items():
        if key == "to_world":
            out[key] = _rows(np.array(getattr(v, "matrix", v), dtype=np.float64).reshape(4, 4))
        elif isinstance(v, dict):
            out[key] = _sensor_json(v)
        elif isinstance(v, (np.ndarray, list, tuple)):
            out[key] = _rows(v)
        else:
            out[key] = v
    return out


def manifest(vs, files) -> dict:
    """The dict ``calibration.json`` holds (module notes); ``files`` are the
    set's file names by role."""
    cal = calibrate_frame(vs.model, vs.truths) if vs.central else None
    views = []
    for k, t in enumerate(vs.truths):
        px = t.opencv_pixels
        v = {"view": k, "world_from_target": _rows(t.world_from_target),
             "visible_corners": int(t.visible.sum()),
             "corners": {"id": list(range(len(t.visible))),
                         "world": _rows(t.corners_world),
                         "pixel": [None if not ok else _rows(p) for p, ok in zip(px, t.visible)],
                         "visible": [bool(x) for x in t.visible]}}
        if vs.images is not None:
            v.update(view_names(k))
        if cal is not None:
            v["target_in_calibrate_frame"] = cal["views"][k]
        views.append(v)
    model = {"central": vs.central}
    if cal is not None:
        model.update({"calibrate": {k: cal[k] for k in ("xi", "fx", "fy", "cx", "cy", "skew",
                                                        "frame", "A", "b")},
                      "camera_files": {s: files[s] for s in files if s.startswith(".")}})
    else:
        model["note"] = ("a non-central rig: no single viewpoint, no unified (cv2.omnidir) "
                         "model; the sensor's parameters are the model (raycga.cameras.TracedRig)")
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "raycga": __version__,
            "rig": vs.rig, "sensor": _sensor_json(vs.sensor), "resolution": list(vs.resolution),
            "model": model, "target": vs.target.describe(), "settings": dict(vs.settings),
            "pixels": PIXELS,
            "world": "the rig's world frame (a rig without to_world: the mirror's local frame, "
                     "focus at the origin, axis +z); world units",
            "files": {k: v for k, v in files.items() if not k.startswith(".")},
            "views": views}


#: The set's files other than the images and the camera files.
_FILES = {"opencv_npz": "opencv_points.npz", "opencv_json": "opencv_points.json",
          "csv": "corners.csv", "manifest": "calibration.json",
          "kalibr_target": "target.kalibr.yaml"}


def view_set_paths(out, views: int, rendered: bool = True) -> list[Path]:
    """Every path :func:`write_view_set` may write in ``out`` for a set of
    ``views`` views: to check before the work
    (:func:`raycga.atomic.check_output_file` each)."""
    out = Path(out)
    paths = [out / name for name in _FILES.values()]
    paths += list(camera_file_paths(out / "camera").values())
    if rendered:
        paths += [out / name for k in range(int(views)) for name in view_names(k).values()]
    return paths


def write_view_set(out, vs) -> list[Path]:
    """Write the view set ``vs`` into the folder ``out`` (module notes): all
    or nothing (:class:`~raycga.atomic.OutputSet`: a failure or an
    interruption leaves the folder as it was).  Images of a larger set
    written there before (``view_NNNN.exr/.png`` beyond this set's) are
    removed after the commit, under the folder's lock.  Returns the paths."""
    out = check_output_dir(out, "output folder")
    kal = kalibr_target_yaml(vs.target)
    files = {k: v for k, v in _FILES.items() if k != "kalibr_target" or kal is not None}
    texts = {}
    if vs.central:
        cams = camera_files(vs.model)
        paths = camera_file_paths(out / "camera")
        for suffix, text in cams.items():
            files[suffix] = paths[suffix].name
            texts[paths[suffix].name] = text
    texts.update({files["opencv_json"]: opencv_points_json(vs), files["csv"]: corners_csv(vs)})
    if kal is not None:
        texts[files["kalibr_target"]] = kal
    arrays = _npz_arrays(vs)
    texts[files["manifest"]] = _json_text(manifest(vs, files))
    written = []
    with OutputSet() as oset:
        if vs.images is not None:
            for k, img in enumerate(vs.images):
                written += outputs.write_render(None, img, out / view_names(k)["image"],
                                                camera=False, out=oset)
        oset.add(out / files["opencv_npz"], lambda tmp: _write_npz(arrays, tmp))
        written.append(out / files["opencv_npz"])
        for name, text in texts.items():
            oset.add(out / name, lambda tmp, text=text: Path(tmp).write_text(text))
            written.append(out / name)
    n = len(vs) if vs.images is not None else 0
    with signals_deferred(), locked(out):
        for f in out.iterdir():
            m = _VIEW_RE.match(f.name)
            if m and int(m.group(1)) >= n:
                os.unlink(f)
    return written

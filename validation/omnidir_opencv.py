"""The unified-model camera files against OpenCV's own ``cv2.omnidir`` (and
Kalibr's omni projection).

Every render of a central rig comes with ``<run>.omnidir.json``: the rig as
Mei's unified camera model in the convention of ``cv2.omnidir.projectPoints``
(``K``, ``xi``, ``D``, ``rvec``, ``tvec``, ``image_size``; conventions in
``raycga/cameras/opencv.py``), and the same camera as an OpenCV FileStorage
YAML (``<run>.opencv.yaml``) and a Kalibr camchain (``<run>.kalibr.yaml``,
``raycga/cameras/kalibr.py``).  For each ``.omnidir.json`` in ``RENDERS``
(``--renders``, default ``renders/``; the demo's and ``line_images.py``'s):

0. **The files agree.**  ``cv2.FileStorage`` reads ``K``, ``D``, ``xi``,
   ``rvec`` and ``tvec`` of the ``.opencv.yaml`` back exactly as the JSON has
   them.  A run without the YAML files (renders of an older raycga) gets them
   made from its camera model (``raycga.cameras.camera_files``; the report
   says so).  Below, *cv2* projects with the FileStorage's parameters and
   *Kalibr* with the ``.kalibr.yaml``'s intrinsics in the frame its comments
   state (``X = A X_world + b``), by Kalibr's ``OmniProjection`` equations.

1. **raycga's model.**  Seeded random 3-D points that the rig sees (pixels
   drawn uniformly over the image, their viewing directions, distances from
   just beyond the mirror to 10^4 times its distance), projected by OpenCV's
   ``cv2.omnidir.projectPoints`` with the file's parameters and by raycga's
   camera model of the loaded scene (``raycga.rendering.scene.camera``,
   ``UnifiedCamera.project``; continuous pixels, less 0.5 for OpenCV's pixel
   centres at integers).  Both are float64: they must agree to ``MODEL_TOL_PX``.
2. **The sensor's rays** (the exact path: the ``catadioptric`` sensor).  The
   per-pixel ground truth (``raycga.rendering.groundtruth.groundtruth``: the
   viewing ray leaving the mirror, ``ray_o`` on the mirror and ``ray_d``, world)
   of the scene at the run's scale and resolution: points along each ray,
   ``ray_o + k |ray_o - F| ray_d`` for ``k`` in ``GT_STEPS`` (``F`` the file's
   viewpoint, ``-R^T t``), must project with ``cv2.omnidir`` onto that pixel's
   centre (pixel ``(i, j)``: OpenCV's ``(i, j)``).  The sensor computes its rays
   in float32: the tolerance is ``GT_TOL_ULPS`` float32 epsilons (2^-24) of the
   image size.  The shape path (Mitsuba's own camera and a mirror shape) has no
   such ground truth.  Kalibr's projection is held to the same bound, and
   ``cv2.omnidir.undistortPoints`` of every mirror pixel is compared with the
   sensor's ray: the fraction of its (unsigned) bearings that point backwards
   (``Xs_z < 0``), against the count the ``.omnidir.json`` states.

The run (scene, scale, resolution, variant) of a file is read from
``RENDERS/<run>.json`` (or the demo's ``summary.json``); a file without one is
checked against a ``UnifiedCamera`` built from the file's own reference fields
(``K_continuous``, ``R_cam_from_local``, ``to_local``, ...) and without
ground truth.

Needs OpenCV with its contrib modules (``opencv-contrib-python-headless``);
without ``cv2.omnidir`` the report says so, has no numbers, and the exit
status is 0.  Otherwise exit status 1 if a check fails, 2 on bad input (no
camera files, a malformed one).

    python validation/omnidir_opencv.py [--renders renders] [--out validation/omnidir_opencv.md]
                                        [--points 20000] [--gt-pixels 0] [--seed 0]
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

import _common as C                       # imports raycga first
from raycga.cameras import UnifiedCamera, camera_file_paths, camera_files
from raycga.errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, RaycgaError, SceneError
from raycga.rendering import groundtruth as G
from raycga.rendering import render as R
from raycga.rendering import scene as S

#: cv2.omnidir and raycga's model, both float64, must agree to this (px).
MODEL_TOL_PX = 1e-6
#: The ground truth is float32: its tolerance is this many float32 epsilons
#: (2^-24) of the image size, max(W, H) (9.8e-4 px at 1024 x 1024).
GT_TOL_ULPS = 16
#: Points along a ground-truth ray, at these multiples of the mirror point's
#: distance from the viewpoint beyond the mirror point.
GT_STEPS = (2.0, 10.0, 1000.0)


def gt_tol(size) -> float:
    return GT_TOL_ULPS * 2.0 ** -24 * max(size)


def load_cv2():
    """``(cv2, None)``, or ``(None, why)`` when ``cv2.omnidir`` is missing."""
    try:
        import cv2
    except ImportError as e:
        return None, (f"OpenCV is not installed (`import cv2`: {e}); install "
                      "`opencv-contrib-python-headless`")
    if not hasattr(cv2, "omnidir"):
        return None, (f"OpenCV {cv2.__version__} has no `cv2.omnidir` (a build without the "
                      "contrib modules); install `opencv-contrib-python-headless`")
    return cv2, None


def read_filestorage(cv2, path: Path) -> dict:
    """``K``, ``D``, ``xi``, ``rvec``, ``tvec`` of an ``.opencv.yaml``, as
    ``cv2.FileStorage`` reads them."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise ValueError(f"{path}: cv2.FileStorage cannot open it")
    try:
        out = {k: fs.getNode(k).mat() for k in ("K", "D", "rvec", "tvec")}
        out["xi"] = fs.getNode("xi").real()
    finally:
        fs.release()
    if any(v is None for v in out.values()):
        raise ValueError(f"{path}: no K, D, rvec or tvec matrix: not a camera file")
    return out


def read_kalibr(text: str, path) -> dict:
    """The intrinsics of a ``.kalibr.yaml`` and its frame ``X = A X_world + b``."""
    m = re.search(r"^  intrinsics: (\[.*\])$", text, re.M)
    a = re.search(r"^#\s+A = (\[\[.*\]\])$", text, re.M)
    b = re.search(r"^#\s+b = (\[.*\])$", text, re.M)
    if not (m and a and b):
        raise ValueError(f"{path}: no intrinsics or no stated frame: not a raycga Kalibr file")
    return {"intrinsics": json.loads(m.group(1)), "A": np.array(json.loads(a.group(1))),
            "b": np.array(json.loads(b.group(1)))}


def kalibr_project(points, kal):
    """Kalibr's ``OmniProjection::euclideanToKeypoint`` (no distortion) of world
    points, and its validity test ``X_z > -xi |X|`` (``xi <= 1``)."""
    xi, fu, fv, cu, cv = kal["intrinsics"]
    X = np.asarray(points, dtype=np.float64) @ kal["A"].T + kal["b"]
    d = np.linalg.norm(X, axis=-1)
    rz = 1.0 / (X[:, 2] + xi * d)
    valid = X[:, 2] > -(xi if xi <= 1.0 else 1.0 / xi) * d
    return np.stack([fu * X[:, 0] * rz + cu, fv * X[:, 1] * rz + cv], axis=-1), valid


def skew_shift(side) -> float:
    """The most the skew of ``K`` (which the Kalibr file leaves out) moves a pixel of the image."""
    K = np.asarray(side["K"], dtype=np.float64)
    H = side["image_size"][1]
    return float(abs(K[0, 1]) * max(abs(K[1, 2] + 0.5), abs(H - K[1, 2] - 0.5)) / abs(K[1, 1]))


def camera_file_set(cv2, path: Path, side: dict, cam: UnifiedCamera, tmp: Path) -> dict:
    """The FileStorage parameters and the Kalibr camera of a run: from its
    ``.opencv.yaml`` and ``.kalibr.yaml``, or made from ``cam`` where missing."""
    name = path.name[: -len(".omnidir.json")]
    paths = camera_file_paths(path.with_name(name + ".exr"))
    made, texts = [], None
    for suffix in (".opencv.yaml", ".kalibr.yaml"):
        if not paths[suffix].is_file():
            texts = camera_files(cam) if texts is None else texts
            if suffix not in texts:            # a skewed K: no Kalibr file
                paths[suffix] = None
                continue
            tmp.mkdir(parents=True, exist_ok=True)
            paths[suffix] = tmp / (name + suffix)
            paths[suffix].write_text(texts[suffix])
            made.append(suffix)
    fs = read_filestorage(cv2, paths[".opencv.yaml"])
    if ".opencv.yaml" in made:     # made from today's model: compare with its own JSON
        side = json.loads(texts[".omnidir.json"])
    agree = (np.array_equal(fs["K"], side["K"]) and np.array_equal(fs["D"].ravel(), side["D"])
             and fs["xi"] == side["xi"] and np.array_equal(fs["rvec"].ravel(), side["rvec"])
             and np.array_equal(fs["tvec"].ravel(), side["tvec"]))
    kal = (None if paths[".kalibr.yaml"] is None else
           read_kalibr(paths[".kalibr.yaml"].read_text(), paths[".kalibr.yaml"]))
    return {"fs": {"K": fs["K"], "D": fs["D"], "xi": fs["xi"], "rvec": fs["rvec"],
                   "tvec": fs["tvec"]}, "kalibr": kal, "made": made, "agree": bool(agree)}


def cv2_project(cv2, points, side):
    """``cv2.omnidir.projectPoints`` of world points (N, 3) with a camera file's parameters."""
    P = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 1, 3))
    ip, _ = cv2.omnidir.projectPoints(
        P, np.asarray(side["rvec"], dtype=np.float64).reshape(3, 1),
        np.asarray(side["tvec"], dtype=np.float64).reshape(3, 1),
        np.asarray(side["K"], dtype=np.float64), float(side["xi"]),
        np.asarray(side["D"], dtype=np.float64).reshape(1, 4))
    return ip.reshape(-1, 2)


def run_record(renders: Path, name: str, summary):
    path = renders / f"{name}.json"
    if path.is_file():
        with open(path) as f:
            return json.load(f)
    for rec in summary or ():
        if rec.get("run") == name:
            return rec
    return None


def camera_from_file(side) -> UnifiedCamera:
    """raycga's model built from a camera file's reference fields (no scene)."""
    ell = side.get("semi_latus_rectum")
    return UnifiedCamera(
        K=side["K_continuous"], xi=side["xi"], cam_from_local=side["R_cam_from_local"],
        local_from_world=side["to_local"], resolution=side["image_size"],
        theta_min=side["theta_view_deg"][0], theta_max=side["theta_view_deg"][1],
        eccentricity=side.get("eccentricity") if ell is not None else None,
        semi_latus_rectum=ell,
        mirror_side=-1 if side.get("rig") == "ellipsoidal" else 1, rig=side.get("rig", ""))


def seen_points(cam: UnifiedCamera, n: int, rng):
    """``n`` seeded random world points the rig sees, and their continuous pixels."""
    W, H = cam.resolution
    pts, pxs = [], []
    have = 0
    for _ in range(50):
        px = rng.uniform([0.0, 0.0], [W, H], size=(4 * n, 2))
        u = cam.pixel_to_direction(px)
        ok = np.all(np.isfinite(u), axis=-1)
        ok[ok] &= cam.in_view_direction(u[ok])
        u = u[ok]
        r = cam.mirror_distance(u)
        s = r * (1.0 + 10.0 ** rng.uniform(-2.0, 4.0, size=len(u)))
        P = cam.points_to_world(s[:, None] * u)
        q, vis = cam.project(P)
        pts.append(P[vis])
        pxs.append(q[vis])
        have += int(vis.sum())
        if have >= n:
            break
    P, q = np.concatenate(pts)[:n], np.concatenate(pxs)[:n]
    if len(P) == 0:
        raise SceneError("the model sees no point in the image")
    return P, q


def check_model(cv2, cam, files, n, seed):
    P, q = seen_points(cam, n, np.random.default_rng(seed))
    err = np.hypot(*(cv2_project(cv2, P, files["fs"]) - (q - 0.5)).T)
    kerr = np.full(1, np.nan)
    if files["kalibr"] is not None:
        kp, valid = kalibr_project(P, files["kalibr"])
        kerr = np.where(valid, np.hypot(*(kp - (q - 0.5)).T), np.inf)
    return {"n": len(P), "max": float(np.max(err)), "median": float(np.median(err)),
            "kalibr_max": float(np.max(kerr))}


def check_groundtruth(cv2, scene, side, files, n_pixels, seed):
    """cv2.omnidir (and Kalibr's projection) of points along the sensor's
    ground-truth rays against the pixel centres, and the bearings of
    cv2.omnidir.undistortPoints against the rays; ``None`` when the scene's
    sensor is not the ``catadioptric`` one."""
    try:
        gt = G.groundtruth(scene)
    except SceneError:
        return None
    mask = gt["mask"] > 0
    jj, ii = np.nonzero(mask)
    sel = np.arange(len(ii))
    if n_pixels and n_pixels < len(sel):
        sel = np.sort(np.random.default_rng(seed).choice(len(sel), n_pixels, replace=False))
    ii, jj = ii[sel], jj[sel]
    o = gt["ray_o"][jj, ii].astype(np.float64)
    d = gt["ray_d"][jj, ii].astype(np.float64)
    Rm = cv2.Rodrigues(np.asarray(side["rvec"], dtype=np.float64).reshape(3, 1))[0]
    F = -Rm.T @ np.asarray(side["tvec"], dtype=np.float64)
    r = np.linalg.norm(o - F, axis=1)
    errs, kerrs = [], []
    for k in GT_STEPS:
        X = o + (k * r)[:, None] * d
        ip = cv2_project(cv2, X, files["fs"])
        errs.append(np.hypot(ip[:, 0] - ii, ip[:, 1] - jj))
        if files["kalibr"] is not None:
            kp, valid = kalibr_project(X, files["kalibr"])
            kerrs.append(np.where(valid, np.hypot(kp[:, 0] - ii, kp[:, 1] - jj), np.inf))
        else:
            kerrs.append(np.full(1, np.nan))
    err = np.concatenate(errs)
    # undistortPoints' bearing (x, y, 1) against the ray's direction from the viewpoint
    fs = files["fs"]
    und = cv2.omnidir.undistortPoints(
        np.ascontiguousarray(np.c_[ii, jj].astype(np.float64).reshape(-1, 1, 2)), fs["K"],
        fs["D"], np.array([[fs["xi"]]]), np.eye(3)).reshape(-1, 2)
    view = (o + (2.0 * r)[:, None] * d) - F     # a point the pixel sees, from the viewpoint F
    cam_dir = view @ Rm.T
    backward = int(np.sum(np.einsum("ij,ij->i", np.c_[und, np.ones(len(und))], cam_dir) < 0))
    return {"pixels": len(ii), "mask": int(mask.sum()), "n": len(err),
            "max": float(np.max(err)), "median": float(np.median(err)),
            "per_step": [float(np.max(e)) for e in errs],
            "kalibr_max": float(np.max(np.concatenate(kerrs))),
            "backward": backward, "backward_fraction": backward / max(len(ii), 1)}


def check_file(cv2, path: Path, renders: Path, summary, args, tmp: Path) -> dict:
    name = path.name[: -len(".omnidir.json")]
    seed = [args.seed, zlib.crc32(name.encode())]        # per file, whatever else is there
    with open(path) as f:
        side = json.load(f)
    for key in ("K", "xi", "D", "rvec", "tvec", "image_size"):
        if key not in side:
            raise ValueError(f"{path}: no '{key}': not a camera file")
    row = {"run": name, "file": path, "rig": side.get("rig", "?"), "xi": float(side["xi"]),
           "size": tuple(side["image_size"]), "notes": []}
    rec = run_record(renders, name, summary)
    scene = None
    t0 = time.time()
    if rec is not None:
        sfile = C.scene_file(rec["scene"])
        R.set_variant(rec.get("variant", R.DEFAULT_VARIANT))
        scene = R.load_scene(sfile, tuple(side["image_size"]), **rec.get("params", {}))
        cam = S.camera(scene)
        row.update(scene=sfile.name, scale=rec.get("params", {}).get("scale"), source="scene")
        if tuple(rec.get("resolution", side["image_size"])) != tuple(side["image_size"]):
            row["notes"].append(f"run resolution {rec['resolution']} != file's "
                                f"{side['image_size']}")
    else:
        cam = camera_from_file(side)
        row.update(scene="–", scale=None, source="file")
        row["notes"].append("no run record: raycga's model built from the file, no ground truth")
    row["path"] = ("exact" if scene is not None and
                   scene.sensors()[0].class_name() == "CatadioptricCamera" else
                   "shape" if scene is not None else "unknown")
    files = camera_file_set(cv2, path, side, cam, tmp)
    row["agree"] = files["agree"]
    if files["made"]:
        row["notes"].append(f"no {' or '.join(files['made'])} beside the JSON (an older "
                            "render): made from the camera model")
    row["model"] = check_model(cv2, cam, files, args.points, seed)
    row["gt"] = (check_groundtruth(cv2, scene, side, files, args.gt_pixels, seed)
                 if scene is not None else None)
    stated = side.get("undistort_caveat")
    row["stated_backward"] = None if stated is None else stated["backward_fraction"]
    row["seconds"] = time.time() - t0
    row["gt_tol"] = gt_tol(row["size"])
    fails = []
    if not files["agree"]:
        fails.append(f"`{name}`: cv2.FileStorage does not read the .opencv.yaml's K, D, xi, rvec, "
                     "tvec back as the .omnidir.json has them")
    if files["kalibr"] is None:
        row["notes"].append("no Kalibr file: K has a skew Kalibr's omni model cannot hold")
    elif not row["model"]["kalibr_max"] <= MODEL_TOL_PX + skew_shift(side):
        fails.append(f"`{name}`: Kalibr's projection vs raycga's model "
                     f"{row['model']['kalibr_max']:.3g} px > {MODEL_TOL_PX:g} px + the shift of "
                     "the skew the Kalibr file leaves out")
    if (row["gt"] is not None and files["kalibr"] is not None
            and not row["gt"]["kalibr_max"] <= row["gt_tol"]):
        fails.append(f"`{name}`: Kalibr's projection vs the sensor's rays "
                     f"{row['gt']['kalibr_max']:.3g} px > {row['gt_tol']:.3g} px")
    if not row["model"]["max"] <= MODEL_TOL_PX:
        fails.append(f"`{name}`: cv2.omnidir vs raycga's model {row['model']['max']:.3g} px > "
                     f"{MODEL_TOL_PX:g} px")
    if row["gt"] is not None and not row["gt"]["max"] <= row["gt_tol"]:
        fails.append(f"`{name}`: cv2.omnidir vs the sensor's rays {row['gt']['max']:.3g} px > "
                     f"{row['gt_tol']:.3g} px")
    row["fails"] = fails
    print(f"  {name}: model max {row['model']['max']:.3g} px"
          + (f", ground truth max {row['gt']['max']:.3g} px" if row["gt"] else "")
          + f" ({row['seconds']:.1f} s)", file=sys.stderr)
    return row


def header(cmd, args, extra=()) -> list[str]:
    return (["# The unified-model camera files against OpenCV's `cv2.omnidir` and Kalibr", "",
             "Reproduce (from the repository's root, after `make demo` and "
             "`validation/line_images.py`):", "", "```sh", cmd, "```", "",
             "Every render of a central rig comes with `<run>.omnidir.json`, the rig as Mei's "
             "unified camera model in the convention of `cv2.omnidir.projectPoints` (K, ξ, D = 0, "
             "rvec, tvec; `raycga/cameras/opencv.py`). Each file is held to OpenCV's own "
             "implementation, `cv2.omnidir.projectPoints`, on two references: raycga's camera "
             "model of the same scene (seeded random points the rig sees; both float64), and, for "
             "the exact path, the `catadioptric` sensor's own viewing rays (the per-pixel ground "
             "truth, `raycga groundtruth`): points along each pixel's ray must land on that "
             "pixel's centre. The same camera's OpenCV FileStorage YAML (`<run>.opencv.yaml`) must "
             "read back (`cv2.FileStorage`) exactly as the JSON, and its Kalibr camchain "
             "(`<run>.kalibr.yaml`) must do the same with Kalibr's omni projection "
             "(`OmniProjection::euclideanToKeypoint`) in the frame the file states. "
             "`cv2.omnidir.undistortPoints` returns unsigned bearings: the fraction of mirror "
             "pixels where they point backwards is measured against the sensor's rays.",
             "", "## Machine", ""]
            + C.machine_facts([f"renders: `{C.rel(args.renders)}`"] + list(extra)))


def report(rows, cmd, args, failures, n_checks, cv2) -> str:
    out = header(cmd, args, [f"OpenCV {cv2.__version__} (`cv2.omnidir` from "
                             f"`{C.rel(Path(cv2.__file__).parent)}`)"])
    tol_note = (f"{GT_TOL_ULPS}·2⁻²⁴·max(W, H): "
                + ", ".join(sorted({f"{gt_tol(r['size']):.2g} px at {r['size'][0]}×{r['size'][1]}"
                                    for r in rows})))
    out += ["", "## Results", "",
            f"Errors in pixels. *model*: |cv2.omnidir − raycga| over seeded random points the rig "
            f"sees (`UnifiedCamera.project`, less ½ px), tolerance {MODEL_TOL_PX:g} px. *rays*: "
            f"|cv2.omnidir(ray_o + k·|ray_o − F|·ray_d) − pixel centre| for k = "
            f"{', '.join(f'{k:g}' for k in GT_STEPS)} over "
            + ("every mirror pixel" if not args.gt_pixels else
               f"up to {args.gt_pixels} seeded random mirror pixels")
            + f" of the ground truth (float32 rays), tolerance {tol_note}. *Kalibr*: the same "
              "with Kalibr's projection and the `.kalibr.yaml`. *files*: the `.opencv.yaml` "
              "reads back as the JSON. *backward*: mirror pixels whose "
              "`cv2.omnidir.undistortPoints` bearing (x, y, 1) points away from the sensor's ray "
              "(measured; the JSON's own count in brackets, where the file states one).", "",
            "| run | rig | path | scene | scale | ξ | image | files | model: points | model: max | "
            "model: median | Kalibr model: max | rays: pixels | rays: max | rays: median | "
            "Kalibr rays: max | backward | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m, g = r["model"], r["gt"]
        gcols = (f"{g['pixels']} × {len(GT_STEPS)} | {g['max']:.2e} | {g['median']:.2e} "
                 f"| {C.fmt(g['kalibr_max'], '.2e')}" if g else "– | – | – | –")
        back = "–" if g is None else f"{100.0 * g['backward_fraction']:.2f} %"
        if r["stated_backward"] is not None:
            back += f" ({100.0 * r['stated_backward']:.2f} %)"
        scene = f"`{r['scene']}`" if r["scene"] != "–" else "–"
        out.append(f"| `{r['run']}` | {r['rig']} | {r['path']} | {scene} "
                   f"| {C.fmt(r['scale'], 'g')} | {r['xi']:.6g} | {r['size'][0]}×{r['size'][1]} "
                   f"| {'same' if r['agree'] else '**differ**'} "
                   f"| {m['n']} | {m['max']:.2e} | {m['median']:.2e} | {C.fmt(m['kalibr_max'], '.2e')} "
                   f"| {gcols} | {back} | {'**FAIL**' if r['fails'] else 'pass'} |")
    notes = [f"- `{r['run']}`: {n}" for r in rows for n in r["notes"]]
    shape = [r["run"] for r in rows if r["gt"] is None and r["source"] == "scene"]
    if shape:
        notes.append("- no ground-truth rays for " + ", ".join(f"`{s}`" for s in shape)
                     + ": the shape path (Mitsuba's own camera and a mirror shape) has no "
                       "analytic per-pixel ray")
    if notes:
        out += [""] + notes
    gts = [r["gt"] for r in rows if r["gt"]]
    ms = [r["model"] for r in rows]
    out += ["", "## Summary", "",
            f"- cv2.omnidir against raycga's model: {sum(m['n'] for m in ms)} points over "
            f"{len(ms)} camera files, largest difference {max(m['max'] for m in ms):.2e} px "
            f"(Kalibr's projection: {float(np.nanmax([m['kalibr_max'] for m in ms])):.2e} px)."]
    if gts:
        out.append(f"- cv2.omnidir against the sensor's rays: {sum(g['n'] for g in gts)} points "
                   f"along the rays of {sum(g['pixels'] for g in gts)} pixels over {len(gts)} "
                   f"camera files, largest distance from the pixel centre "
                   f"{max(g['max'] for g in gts):.2e} px, median "
                   f"{float(np.median([g['median'] for g in gts])):.2e} px (the rays are float32); "
                   f"Kalibr's projection: largest {float(np.nanmax([g['kalibr_max'] for g in gts])):.2e} px.")
        by_rig = {}
        for r in rows:
            if r["gt"]:
                by_rig.setdefault(r["rig"], []).append(r["gt"]["backward_fraction"])
        out.append("- cv2.omnidir.undistortPoints: bearings pointing backwards (Xs_z < 0), "
                   "fraction of the mirror pixels: "
                   + ", ".join(f"{rig} {100.0 * min(v):.2f}–{100.0 * max(v):.2f} %"
                               if min(v) != max(v) else f"{rig} {100.0 * v[0]:.2f} %"
                               for rig, v in sorted(by_rig.items())) + ".")
    out += ["", "## Verdict", ""]
    if failures:
        out += [f"**FAILED**: {len(failures)} of {n_checks} checks:", ""]
        out += [f"- {f}" for f in failures]
    else:
        out.append(f"All {n_checks} checks pass: every `.opencv.yaml` reads back as its JSON, "
                   "and OpenCV's `cv2.omnidir.projectPoints` and Kalibr's omni projection with "
                   f"every camera file reproduce raycga's model to {MODEL_TOL_PX:g} px"
                   + (" and land the points of the exact path's viewing rays on their pixels' "
                      "centres to float32 precision." if gts else
                      "; no file had ground-truth rays to check."))
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--renders", type=Path, default=C.ROOT / "renders",
                   help="folder of the renders and their *.omnidir.json (default: renders/)")
    p.add_argument("--out", type=Path, default=C.ROOT / "validation" / "omnidir_opencv.md",
                   help="the report (default: validation/omnidir_opencv.md)")
    p.add_argument("--points", type=int, default=20000,
                   help="random points per camera file (default 20000)")
    p.add_argument("--gt-pixels", type=int, default=0,
                   help="mirror pixels of the ground truth per file, a seeded random subsample "
                        "(default 0: all)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random points (default 0)")
    args = p.parse_args(argv)
    opts = [("--renders", C.rel(args.renders)), ("--out", C.rel(args.out))]
    for flag, val, default in (("--points", args.points, 20000),
                               ("--gt-pixels", args.gt_pixels, 0), ("--seed", args.seed, 0)):
        if val != default:
            opts.append((flag, val))
    cmd = C.command("omnidir_opencv.py", opts)

    cv2, why = load_cv2()
    if cv2 is None:
        text = "\n".join(header(cmd, args) + [
            "", "## Not run", "", f"{why}. Nothing was compared: this report has no numbers.", ""])
        C.finish(text, args.out)
        return EXIT_OK

    files = sorted(args.renders.glob("*.omnidir.json"))
    if not files:
        print(f"omnidir_opencv: no *.omnidir.json in {C.rel(args.renders)} (run `make demo`)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        summary = C.load_summary(args.renders)
        print(f"omnidir_opencv: {len(files)} camera files in {C.rel(args.renders)}",
              file=sys.stderr)
        with tempfile.TemporaryDirectory() as tmp:
            rows = [check_file(cv2, f, args.renders, summary, args, Path(tmp)) for f in files]
    except (RaycgaError, ValueError, KeyError, json.JSONDecodeError) as e:
        print(f"omnidir_opencv: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    failures = [f for r in rows for f in r["fails"]]
    n_checks = 3 * len(rows) + 2 * sum(r["gt"] is not None for r in rows)
    C.finish(report(rows, cmd, args, failures, n_checks, cv2), args.out)
    return EXIT_FAILED if failures else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

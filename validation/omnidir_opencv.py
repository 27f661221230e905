"""The unified-model camera files against OpenCV's own ``cv2.omnidir``.

Every render of a central rig comes with ``<run>.omnidir.json``: the rig as
Mei's unified camera model in the convention of ``cv2.omnidir.projectPoints``
(``K``, ``xi``, ``D``, ``rvec``, ``tvec``, ``image_size``; conventions in
``raycga/cameras/opencv.py``).  For each such file in ``RENDERS`` (``--renders``,
default ``renders/``; the demo's and ``line_images.py``'s):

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
   such ground truth.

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
import sys
import time
import zlib
from pathlib import Path

import numpy as np

import _common as C                       # imports raycga first
from raycga.cameras import UnifiedCamera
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
        alpha=side.get("eccentricity") if ell is not None else None, ell=ell,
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


def check_model(cv2, cam, side, n, seed):
    P, q = seen_points(cam, n, np.random.default_rng(seed))
    err = np.hypot(*(cv2_project(cv2, P, side) - (q - 0.5)).T)
    return {"n": len(P), "max": float(np.max(err)), "median": float(np.median(err))}


def check_groundtruth(cv2, scene, side, n_pixels, seed):
    """cv2.omnidir of points along the sensor's ground-truth rays against the
    pixel centres; ``None`` when the scene's sensor is not the ``catadioptric`` one."""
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
    errs = []
    for k in GT_STEPS:
        ip = cv2_project(cv2, o + (k * r)[:, None] * d, side)
        errs.append(np.hypot(ip[:, 0] - ii, ip[:, 1] - jj))
    err = np.concatenate(errs)
    return {"pixels": len(ii), "mask": int(mask.sum()), "n": len(err),
            "max": float(np.max(err)), "median": float(np.median(err)),
            "per_step": [float(np.max(e)) for e in errs]}


def check_file(cv2, path: Path, renders: Path, summary, args) -> dict:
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
    row["model"] = check_model(cv2, cam, side, args.points, seed)
    row["gt"] = (check_groundtruth(cv2, scene, side, args.gt_pixels, seed)
                 if scene is not None else None)
    row["seconds"] = time.time() - t0
    row["gt_tol"] = gt_tol(row["size"])
    fails = []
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
    return ([f"# The unified-model camera files against OpenCV's `cv2.omnidir`", "",
             "Reproduce (from the repository's root, after `make demo` and "
             "`validation/line_images.py`):", "", "```sh", cmd, "```", "",
             "Every render of a central rig comes with `<run>.omnidir.json`, the rig as Mei's "
             "unified camera model in the convention of `cv2.omnidir.projectPoints` (K, ξ, D = 0, "
             "rvec, tvec; `raycga/cameras/opencv.py`). Each file is held to OpenCV's own "
             "implementation, `cv2.omnidir.projectPoints`, on two references: raycga's camera "
             "model of the same scene (seeded random points the rig sees; both float64), and, for "
             "the exact path, the `catadioptric` sensor's own viewing rays (the per-pixel ground "
             "truth, `raycga groundtruth`): points along each pixel's ray must land on that "
             "pixel's centre.", "", "## Machine", ""]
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
            + f" of the ground truth (float32 rays), tolerance {tol_note}.", "",
            "| run | rig | path | scene | scale | ξ | image | model: points | model: max | "
            "model: median | rays: pixels | rays: max | rays: median | verdict |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        m, g = r["model"], r["gt"]
        gcols = (f"{g['pixels']} × {len(GT_STEPS)} | {g['max']:.2e} | {g['median']:.2e}"
                 if g else "– | – | –")
        scene = f"`{r['scene']}`" if r["scene"] != "–" else "–"
        out.append(f"| `{r['run']}` | {r['rig']} | {r['path']} | {scene} "
                   f"| {C.fmt(r['scale'], 'g')} | {r['xi']:.6g} | {r['size'][0]}×{r['size'][1]} "
                   f"| {m['n']} | {m['max']:.2e} | {m['median']:.2e} | {gcols} "
                   f"| {'**FAIL**' if r['fails'] else 'pass'} |")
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
            f"{len(ms)} camera files, largest difference {max(m['max'] for m in ms):.2e} px."]
    if gts:
        out.append(f"- cv2.omnidir against the sensor's rays: {sum(g['n'] for g in gts)} points "
                   f"along the rays of {sum(g['pixels'] for g in gts)} pixels over {len(gts)} "
                   f"camera files, largest distance from the pixel centre "
                   f"{max(g['max'] for g in gts):.2e} px, median "
                   f"{float(np.median([g['median'] for g in gts])):.2e} px (the rays are float32).")
    out += ["", "## Verdict", ""]
    if failures:
        out += [f"**FAILED**: {len(failures)} of {n_checks} checks:", ""]
        out += [f"- {f}" for f in failures]
    else:
        out.append(f"All {n_checks} checks pass: OpenCV's `cv2.omnidir.projectPoints` with every "
                   f"camera file reproduces raycga's model to {MODEL_TOL_PX:g} px"
                   + (" and lands the points of the exact path's viewing rays on their pixels' "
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
        rows = [check_file(cv2, f, args.renders, summary, args) for f in files]
    except (RaycgaError, ValueError, KeyError, json.JSONDecodeError) as e:
        print(f"omnidir_opencv: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    failures = [f for r in rows for f in r["fails"]]
    n_checks = len(rows) + sum(r["gt"] is not None for r in rows)
    C.finish(report(rows, cmd, args, failures, n_checks, cv2), args.out)
    return EXIT_FAILED if failures else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

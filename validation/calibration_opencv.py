"""Calibration targets with exact ground truth, against OpenCV's own calibration.

For each central rig (para-catadioptric, hyper-catadioptric, ellipsoidal) a
checkerboard is put at seeded random poses in front of the rig
(``raycga.calibration``: every inner corner and the whole plate in view, tilts
and distances spread), rendered through the exact path (the ``catadioptric``
sensor) and written as ``raycga calibration`` writes it (``RENDERS/<run>/``);
then, from those files alone:

1. **Detection.**  Every view's PNG (8-bit sRGB, as ``cv2.imread`` reads it)
   goes through ``cv2.findChessboardCornersSB`` (``sb``) and
   ``cv2.findChessboardCorners`` + ``cv2.cornerSubPix`` (``classic``)
   (``raycga.calibration.detect``); each detected corner is paired with the
   nearest exact corner of ``opencv_points.npz``, and the distances are
   summarised per view (median, max px).  A detection whose corners are not
   one to one with the board's, or with one more than ``FALSE_PX`` off, is
   false (the detector took another corner).
2. **Calibration on the detections.**  ``cv2.omnidir.calibrate`` with ``D``
   and the skew fixed at 0 (``CALIB_FIX_SKEW | CALIB_FIX_K1 | K2 | P1 |
   P2``), criteria (COUNT + EPS, 2000, 1e-14), on every view where the
   detector found a board (false detections included, with the target's
   object points in the detector's order: what a user has); ``xi``, ``fx``,
   ``fy``, ``cx``, ``cy`` against the true
   model as ``calibrate`` returns it (``calibration.json``'s
   ``model.calibrate``: ``fy > 0``, its frame the camera file's mirrored in
   ``y``).
3. **Calibration on the exact corners** of the same views (``opencv_points.npz``):
   exact to round-off, which checks the ground truth, the conventions and
   the per-view poses (``target_in_calibrate_frame``) at once.
4. **D free.**  The same two calibrations (``sb`` detections) with ``D``
   free (only the skew fixed), stopped at a relative change of 1e-14 or run
   for all 2000 iterations: how ``xi``, the focal length and ``k1`` trade
   off, and how much where ``calibrate`` stops decides.

Each central rig is run twice: clean (the render as it is) and degraded
(Gaussian blur of ``--blur`` px, then Gaussian noise of ``--noise``, in the
render's linear units; the white cells are 0.9, the black 0.05).

For the non-central rigs (a spherical mirror; the hyper-catadioptric rig with
its camera displaced from the second focus) the views' exact corners (no
render) are calibrated as if the rig were central (``D`` fixed, and ``D``
free); the central model's pose in the world is fitted to all views' corners
at once (``raycga.calibration.calibrate.world_pose``), and the error a user
then makes is measured per pixel: on a grid of mirror pixels every 8 px, the
points along each pixel's true viewing ray at several distances, projected
by that central model, against the pixel centre (median, 95th percentile,
max px).  The central rigs' exact calibrations go through the same measure
as a control (it must give round-off).

Checks (exit status 1 when one fails): the exact calibrations of the central
rigs within 1e-8 (xi, relative f) and 1e-6 px (cx, cy), every view used, and
their per-pixel control within 1e-6 px; the clean renders' ``sb`` detections
within a median of 0.1 px of the exact corners and a mean offset of 0.05 px
(a pixel-convention error of half a pixel, or a target rendered elsewhere
than its ground truth says, would not be).  The detections' calibrations are
reported, with the issue's figures (xi within 1e-3, f within 0.3 %) marked,
not checked.

    python validation/calibration_opencv.py [--renders renders/calibration]
        [--out validation/calibration_opencv.md] [--views 12] [--resolution 800]
        [--spp 16] [--seed 0] [--noise 0.01] [--blur 0.7] [-m llvm_ad_rgb] [-t N]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import _common as C                       # imports raycga first
from raycga.calibration import (Checkerboard, calibrate, calibrate_frame, central_model_error,
                                compare, detect_checkerboard, make_view_set, match,
                                read_opencv_points, rig_sensor, world_pose, write_view_set)
from raycga.calibration.detect import cv2
from raycga.errors import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, RaycgaError
from raycga.rendering import render as R

#: The rigs: (run name, rig builder name, its parameters).
CENTRAL = [("para", "para", {}),
           ("hyper", "hyper", {"eccentricity": 1.5}),
           ("ellipsoidal", "ellipsoidal", {"eccentricity": 0.5})]
NONCENTRAL = [("spherical", "spherical", {}),
              ("displaced", "displaced", {"eccentricity": 1.5})]
#: The target and the poses (world units: the mirrors have semi-latus rectum 1).
BOARD = dict(rows=7, cols=9, square=0.35)
DISTANCE = (2.5, 4.5)
TILT = (0.0, 50.0)
#: Distances along the true rays at which the central model's error is measured:
#: the views' nearest and farthest, and far away.
ERROR_DISTANCES = (DISTANCE[0], DISTANCE[1], 100.0)
#: Bounds of the checks (module notes) and the issue's figures.
EXACT_TOL = 1e-8
EXACT_PX_TOL = 1e-6
#: A detection with a corner farther than this from every exact one is false (px).
FALSE_PX = 2.0
#: The clean renders' sb detections: their median error over all corners and
#: their mean offset must stay within these (px): a wrong pixel convention
#: (half a pixel) or a misplaced target would not.
DETECT_MEDIAN_PX, DETECT_OFFSET_PX = 0.1, 0.05
ISSUE_XI, ISSUE_F = 1e-3, 3e-3
#: The relative-change thresholds of the D-free calibrations (2000 iterations at
#: most): CRITERIA's 1e-14, and 1e-16, which calibrate never meets (it runs them all).
FREE_EPS = (1e-14, 1e-16)


def log(msg):
    print(f"calibration_opencv: {msg}", file=sys.stderr, flush=True)


def detections(cv, run_dir: Path, vs, img_exact, ids_exact):
    """Per detector: per-view errors, and the detections as a user calibrates
    with them: every board found, the target's object points in the
    detector's order (any of the board's symmetric orders is a valid pose of
    a planar target), false detections included."""
    out = {}
    board = vs.target
    for method in ("sb", "classic"):
        per_view, obj, img, views = [], [], [], []
        for k in range(len(vs)):
            g = cv.imread(str(run_dir / f"view_{k:04d}.png"), cv.IMREAD_GRAYSCALE)
            found = detect_checkerboard(g, board, method)
            if found is None:
                per_view.append({"view": k, "found": False})
                continue
            obj.append(board.corners().reshape(1, -1, 3))
            img.append(found.reshape(1, -1, 2))
            views.append(k)
            truth = np.full((board.corner_count, 2), np.nan)
            truth[ids_exact[k]] = img_exact[k].reshape(-1, 2)
            m = match(found, truth)
            if m is None:
                per_view.append({"view": k, "found": True, "false": True,
                                 "why": "not one to one with the board's corners"})
                continue
            ids, err = m
            v = {"view": k, "found": True, "n": len(ids), "median": float(np.median(err)),
                 "max": float(err.max()), "offset": (found - truth[ids]).mean(0),
                 "errors": err}
            v["false"] = bool(v["max"] > FALSE_PX)
            if v["false"]:
                v["why"] = f"a corner {v['max']:.1f} px off"
            per_view.append(v)
        out[method] = {"views": per_view, "obj": obj, "img": img, "used_views": views}
    return out


def run_central(name, kind, params, args, noise, blur, board):
    run = f"{name}" + ("_degraded" if noise or blur else "")
    run_dir = args.renders / run
    t0 = time.time()
    vs = make_view_set(rig_sensor(kind, resolution=args.resolution, spp=args.spp, **params),
                       board, args.views, rig=kind, seed=args.seed, distance=DISTANCE,
                       tilt=TILT, spp=args.spp, noise=noise, blur=blur)
    write_view_set(run_dir, vs)
    t_render = time.time() - t0
    log(f"{run}: {len(vs)} views rendered and written in {t_render:.1f} s")
    obj_x, img_x, ids_x, size = read_opencv_points(run_dir / "opencv_points.npz")
    truth = calibrate_frame(vs.model, vs.truths)
    t1 = time.time()
    det = detections(cv2, run_dir, vs, img_x, ids_x)
    log(f"{run}: detections in {time.time() - t1:.1f} s")
    t1 = time.time()
    exact = calibrate(obj_x, img_x, size)
    exact_free = {eps: calibrate(obj_x, img_x, size, fix_distortion=False,
                                 criteria=(3, 2000, eps)) for eps in FREE_EPS}
    pose = world_pose(exact, vs.truths, img_x)
    control = central_model_error(exact, pose, vs.model, ERROR_DISTANCES)
    cal = {}
    for method, d in det.items():
        if len(d["obj"]) >= 3:
            r = calibrate(d["obj"], d["img"], size)
            rf = {eps: calibrate(d["obj"], d["img"], size, fix_distortion=False,
                                 criteria=(3, 2000, eps))
                  for eps in (FREE_EPS if method == "sb" else ())}
            cal[method] = {"fixed": r, "free": rf, "views": [d["used_views"][i] for i in r["used"]]}
    log(f"{run}: calibrations in {time.time() - t1:.1f} s")
    # the per-view poses of the exact calibration against calibration.json's
    pose_err = max(
        max(float(np.linalg.norm(exact["rvecs"][j] - truth["views"][k]["rvec"])),
            float(np.linalg.norm(exact["tvecs"][j] - truth["views"][k]["tvec"])))
        for j, k in enumerate(exact["used"]))
    return {"run": run, "name": name, "kind": kind, "vs": vs, "truth": truth, "det": det,
            "exact": exact, "exact_free": exact_free, "cal": cal, "control": control,
            "pose_err": pose_err, "t_render": t_render, "noise": noise, "blur": blur}


def run_noncentral(name, kind, params, args, board):
    t0 = time.time()
    vs = make_view_set(rig_sensor(kind, resolution=args.resolution, **params), board,
                       args.views, rig=kind, seed=args.seed, distance=DISTANCE, tilt=TILT,
                       render=False)
    write_view_set(args.renders / name, vs)
    obj, img, ids, size = read_opencv_points(args.renders / name / "opencv_points.npz")
    out = {"run": name, "kind": kind, "vs": vs, "t": 0.0}
    for mode, free in (("fixed", False), ("free", True)):
        r = calibrate(obj, img, size, fix_distortion=not free, criteria=(3, 2000, FREE_EPS[-1]))
        pose = world_pose(r, vs.truths, img)
        out[mode] = {"cal": r, "pose": pose,
                     "error": central_model_error(r, pose, vs.model, ERROR_DISTANCES)}
    out["t"] = time.time() - t0
    log(f"{name}: {len(vs)} views, calibrated as central in {out['t']:.1f} s")
    return out


# ---------------------------------------------------------------- the report

def _e(x, spec=".2e"):
    return C.fmt(x, spec)


def central_checks(r):
    fails = []
    c = compare(r["exact"], r["truth"])
    if not (abs(c["xi"]) <= EXACT_TOL and abs(c["fx"]) <= EXACT_TOL and abs(c["fy"]) <= EXACT_TOL
            and abs(c["cx"]) <= EXACT_PX_TOL and abs(c["cy"]) <= EXACT_PX_TOL):
        fails.append(f"{r['run']}: the exact calibration is off the true model ({c})")
    if len(r["exact"]["used"]) != len(r["vs"]):
        fails.append(f"{r['run']}: calibrate dropped views of the exact corners")
    if max(e["max"] for e in r["control"]) > EXACT_PX_TOL:
        fails.append(f"{r['run']}: the per-pixel control of the exact calibration exceeds "
                     f"{EXACT_PX_TOL:g} px")
    if not (r["noise"] or r["blur"]):
        ok = [v for v in r["det"]["sb"]["views"] if v["found"] and not v["false"]]
        err = np.concatenate([v["errors"] for v in ok]) if ok else np.array([np.inf])
        off = np.abs(np.mean([v["offset"] for v in ok], axis=0)) if ok else np.array([np.inf])
        if not (np.median(err) <= DETECT_MEDIAN_PX and off.max() <= DETECT_OFFSET_PX):
            fails.append(f"{r['run']}: sb detections off the exact corners (median "
                         f"{np.median(err):.3f} px, mean offset {off.max():.3f} px)")
    return fails


def detection_table(results):
    lines = ["| run | detector | views found | false | median px per view (min–max) | max px "
             "per view (min–max) | all corners: median, rms, max px | mean offset (du, dv) px |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        for method, d in r["det"].items():
            found = [v for v in d["views"] if v["found"]]
            false = [v for v in found if v["false"]]
            ok = [v for v in found if not v["false"]]
            head = f"| `{r['run']}` | {method} | {len(found)} / {len(d['views'])} | {len(false)} |"
            if not ok:
                lines.append(head + " – | – | – | – |")
                continue
            med = [v["median"] for v in ok]
            mx = [v["max"] for v in ok]
            err = np.concatenate([v["errors"] for v in ok])
            off = np.mean([v["offset"] for v in ok], axis=0)
            lines.append(
                head + f" {min(med):.3f}–{max(med):.3f} | {min(mx):.3f}–{max(mx):.3f} | "
                f"{np.median(err):.3f}, {np.sqrt(np.mean(err ** 2)):.3f}, {err.max():.3f} | "
                f"{off[0]:+.3f}, {off[1]:+.3f} |")
    return lines


def per_view_table(r):
    lines = [f"`{r['run']}`, per view (median / max px; – not found; false: ✗ and why):", "",
             "| detector | " + " | ".join(str(k) for k in range(len(r["vs"]))) + " |",
             "|---" * (len(r["vs"]) + 1) + "|"]
    for method, d in r["det"].items():
        cells = [("–" if not v["found"] else f"✗ {v['why']}" if v["false"] else
                  f"{v['median']:.3f} / {v['max']:.3f}") for v in d["views"]]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return lines


def calibration_table(results):
    lines = ["| run | data | views used | rms px | ξ (true) | Δξ | fx rel. err. | "
             "fy rel. err. | Δcx px | Δcy px | issue's ξ 1e-3, f 0.3 % |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        degraded = r["noise"] or r["blur"]          # the clean run's poses: its exact corners
        rows = [] if degraded else [("exact corners", r["exact"], r["exact"]["used"])]
        for method, c in r["cal"].items():
            rows.append((f"{method} detections", c["fixed"], c["views"]))
        for label, res, used in rows:
            c = compare(res, r["truth"])
            within = abs(c["xi"]) <= ISSUE_XI and max(abs(c["fx"]), abs(c["fy"])) <= ISSUE_F
            lines.append(
                f"| `{r['run']}` | {label} | {len(used)} / {len(r['vs'])} | {res['rms']:.3g} | "
                f"{r['truth']['xi']:.6f} | {c['xi']:+.2e} | {c['fx']:+.2e} | {c['fy']:+.2e} | "
                f"{c['cx']:+.2e} | {c['cy']:+.2e} | {'yes' if within else 'no'} |")
    return lines


def free_table(results):
    lines = ["| run | data | stop at relative change | rms px | ξ (true) | ξ | fx (true) | fx | "
             "k1 | k2 | p1 | p2 |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        rows = [] if r["noise"] or r["blur"] else [("exact corners", r["exact_free"])]
        if "sb" in r["cal"]:
            rows.append(("sb detections", r["cal"]["sb"]["free"]))
        for label, by_eps in rows:
            for eps, res in by_eps.items():
                D = res["D"]
                lines.append(
                    f"| `{r['run']}` | {label} | {eps:g} | {res['rms']:.3g} | "
                    f"{r['truth']['xi']:.4f} | {res['xi']:.4f} | {r['truth']['fx']:.2f} | "
                    f"{res['K'][0, 0]:.2f} | {D[0]:+.4f} | {D[1]:+.5f} | {D[2]:+.1e} | "
                    f"{D[3]:+.1e} |")
    return lines


def control_table(results):
    lines = ["| run | " + " | ".join(f"at {d:g}: median / max px" for d in ERROR_DISTANCES)
             + " | per-view poses vs calibration.json |", "|---" * (len(ERROR_DISTANCES) + 2) + "|"]
    for r in results:
        if r.get("noise") or r.get("blur"):
            continue
        cells = [f"{e['median']:.1e} / {e['max']:.1e}" for e in r["control"]]
        lines.append(f"| `{r['run']}` | " + " | ".join(cells) + f" | {r['pose_err']:.1e} |")
    return lines


def noncentral_table(results):
    lines = ["| rig | D | calibrate rms px | ξ | γ (fx) | joint-pose rms px | "
             + " | ".join(f"at {d:g}: median / p95 / max px" for d in ERROR_DISTANCES) + " |",
             "|---" * (6 + len(ERROR_DISTANCES)) + "|"]
    for r in results:
        for mode in ("fixed", "free"):
            c, pose, err = r[mode]["cal"], r[mode]["pose"], r[mode]["error"]
            cells = [f"{e['median']:.3f} / {e['p95']:.3f} / {e['max']:.3f}"
                     + (f" ({e['unprojected']} unprojected)" if e["unprojected"] else "")
                     for e in err]
            lines.append(f"| `{r['run']}` | {'0' if mode == 'fixed' else 'free'} | "
                         f"{c['rms']:.3f} | {c['xi']:.4f} | {c['K'][0, 0]:.2f} | "
                         f"{pose['rms']:.3f} | " + " | ".join(cells) + " |")
    return lines


def report(cmd, args, central, noncentral, fails, t_total) -> str:
    L = ["# Calibration targets with exact ground truth, against `cv2.omnidir.calibrate`", "",
         "Written by `validation/calibration_opencv.py` (its docstring says what it measures "
         "and how); reproduce with", "", "```sh", cmd, "```", "",
         *C.machine_facts([f"OpenCV {cv2.__version__}", f"Mitsuba variant {args.variant}",
                           f"wall time {t_total / 60:.1f} min (renders, detections and "
                           "calibrations)"]), "",
         "## Set-up", "",
         f"- Target: a checkerboard of {BOARD['rows']} x {BOARD['cols']} squares of "
         f"{BOARD['square']} (world units; a white margin of one square), "
         f"{(BOARD['rows'] - 1) * (BOARD['cols'] - 1)} inner corners; white cells reflectance "
         "0.9, black 0.05, a constant environment of radiance 1 (`raycga.calibration.scene`).",
         f"- Poses: {args.views} views, seed {args.seed}, the plate's centre {DISTANCE[0]:g}–"
         f"{DISTANCE[1]:g} from the mirror along a viewing ray drawn uniformly over the image, "
         f"tilted {TILT[0]:g}–{TILT[1]:g}° from facing the rig; every corner and the whole "
         "plate in view, the plate clear of the mirror and of the camera's view of it.",
         f"- Renders: {args.resolution}², {args.spp} spp (stratified), `direct` integrator, "
         "through the exact `catadioptric` sensor. Degraded runs: Gaussian blur σ = "
         f"{args.blur:g} px, then Gaussian noise σ = {args.noise:g}.",
         "- Rigs (mirrors of semi-latus rectum 1): para (orthographic camera, ξ = 1), hyper "
         "(α = 1.5, pinhole at the second focus, ξ = 12/13), ellipsoidal (α = 0.5, ξ = 0.8); "
         "non-central: spherical (radius 1, camera 4 below the centre) and displaced (the "
         "hyper rig with its camera moved by (0.05, -0.03, -0.1) from the second focus).",
         f"- The view sets are in `{C.rel(args.renders)}/<run>/` as `raycga calibration` "
         "writes them; everything below is read from those files.", "",
         "## 1. Detected corners against the exact ones", "",
         "Distances in px between each detected corner and its exact one (the pixels of "
         "`opencv_points.npz`, paired by nearest neighbour), per view and over all views of "
         "the true detections; the mean offset is the mean of detected less exact. A false "
         f"detection (corners not one to one with the board's, or one more than {FALSE_PX:g} "
         "px off) is counted apart; the calibrations below use every detection, false ones "
         "included, with the target's object points in the detector's order, as a user "
         "would.", "",
         *detection_table(central), ""]
    for r in central:
        L += per_view_table(r) + [""]
    L += ["## 2–3. `cv2.omnidir.calibrate`, D and skew fixed at 0", "",
          "Errors against the true model as `calibrate` returns it (ξ; fx, fy = |γ| > 0; cx, "
          "cy in OpenCV pixels: `calibration.json`'s `model.calibrate`); relative for fx, fy. "
          "The exact corners are the same views' `opencv_points.npz` (a degraded run has its "
          "clean run's poses, so its exact corners and their rows are the clean run's). "
          "`views used`: those `calibrate` kept (it drops a view whose initial fit is 100 px "
          "off).", "",
          *calibration_table(central), "",
          "Control: the exact calibrations' central model, its pose fitted to all views at "
          "once, against the rig's own rays on a grid of mirror pixels (as for the non-central "
          "rigs below); and the largest difference of the per-view poses `calibrate` returned "
          "(rvec rad, tvec world units) from `calibration.json`'s `target_in_calibrate_frame`:", "",
          *control_table(central), "",
          "## 4. D free: ξ, γ and k1 trade off", "",
          "The same calibrations with D = (k1, k2, p1, p2) free (skew fixed), stopped by "
          "`calibrate`'s relative change of the parameters at 1e-14 (`CRITERIA`), or run for "
          "all 2000 iterations (1e-16 is never met):", "",
          *free_table(central), "",
          "## 5. Non-central rigs calibrated as central", "",
          "`cv2.omnidir.calibrate` (2000 iterations) on the exact corners of the same kind of "
          "views (no render); "
          "its intrinsics with one pose fitted to all views' corners (joint-pose rms), then per "
          "pixel, on a grid every 8 px over the mirror, the points of the true viewing ray at "
          "each distance (world units from the mirror), projected by that central model, "
          "against the pixel centre:", "",
          *noncentral_table(noncentral), "",
          "## Checks", ""]
    if fails:
        L += ["FAILED:", ""] + [f"- {f}" for f in fails]
    else:
        L += ["All passed: the exact calibrations of the central rigs within "
              f"{EXACT_TOL:g} (ξ, relative f) and {EXACT_PX_TOL:g} px (cx, cy), with every view "
              f"used; their per-pixel controls within {EXACT_PX_TOL:g} px; the clean renders' "
              f"`sb` detections within a median of {DETECT_MEDIAN_PX:g} px of the exact corners "
              f"and a mean offset of {DETECT_OFFSET_PX:g} px."]
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--renders", type=Path, default=C.ROOT / "renders" / "calibration",
                   help="folder of the view sets (default: renders/calibration)")
    p.add_argument("--out", type=Path, default=C.ROOT / "validation" / "calibration_opencv.md",
                   help="the report (default: validation/calibration_opencv.md)")
    p.add_argument("--views", type=int, default=12, help="views per rig (default 12)")
    p.add_argument("--resolution", type=int, default=800, help="image side, px (default 800)")
    p.add_argument("--spp", type=int, default=16, help="samples per pixel (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the poses (default 0)")
    p.add_argument("--noise", type=float, default=0.01, help="degraded runs' noise sigma "
                   "(default 0.01)")
    p.add_argument("--blur", type=float, default=0.7, help="degraded runs' blur sigma, px "
                   "(default 0.7)")
    p.add_argument("-m", "--variant", default=R.DEFAULT_VARIANT)
    p.add_argument("-t", "--threads", type=int, default=None)
    args = p.parse_args(argv)
    defaults = {"--views": 12, "--resolution": 800, "--spp": 16, "--seed": 0, "--noise": 0.01,
                "--blur": 0.7, "-m": R.DEFAULT_VARIANT}
    opts = [("--renders", C.rel(args.renders)), ("--out", C.rel(args.out))]
    for flag, val in (("--views", args.views), ("--resolution", args.resolution),
                      ("--spp", args.spp), ("--seed", args.seed), ("--noise", args.noise),
                      ("--blur", args.blur), ("-m", args.variant)):
        if val != defaults[flag]:
            opts.append((flag, val))
    cmd = C.command("calibration_opencv.py", opts)
    if cv2 is None or not hasattr(cv2, "omnidir"):
        print("calibration_opencv: needs OpenCV with cv2.omnidir: pip install "
              "'raycga[opencv]'", file=sys.stderr)
        return EXIT_BAD_INPUT
    t0 = time.time()
    try:
        R.set_variant(args.variant)
        if args.threads:
            R.set_thread_count(args.threads)
        board = Checkerboard(**BOARD)
        central = []
        for name, kind, params in CENTRAL:
            central.append(run_central(name, kind, params, args, 0.0, 0.0, board))
        for name, kind, params in CENTRAL:
            central.append(run_central(name, kind, params, args, args.noise, args.blur, board))
        noncentral = [run_noncentral(name, kind, params, args, board)
                      for name, kind, params in NONCENTRAL]
    except RaycgaError as e:
        print(f"calibration_opencv: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    fails = [f for r in central if not (r["noise"] or r["blur"]) for f in central_checks(r)]
    C.finish(report(cmd, args, central, noncentral, fails, time.time() - t0), args.out)
    return EXIT_FAILED if fails else EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

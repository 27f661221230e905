"""``cv2.omnidir.calibrate`` on a view set, its result against the true model,
and the error of the best central model of a non-central rig.

Needs OpenCV with its contrib modules (``pip install "raycga[opencv]"``);
this module imports without it and its functions then raise
:class:`~raycga.errors.UsageError` saying so.

Two traps of ``calibrate``
--------------------------
*fy > 0.*  ``calibrate`` returns positive focal lengths; a one-mirror image is
mirrored, so its camera frame is the camera file's (``fy = -gamma``) with
``y`` negated (:func:`raycga.calibration.files.calibrate_frame`: the values
and per-view poses it should return).  Compare ``fx, fy`` with ``|fx|,
|fy|``; the two models project every point to the same pixel.

*D free.*  With the distortion ``D = (k1, k2, p1, p2)`` free, ``xi``, the
focal length and ``k1`` trade off: a larger ``xi`` with a larger ``gamma``
and a positive ``k1`` fits the same corners almost as well, along a valley
so flat that where ``calibrate`` stops decides ``xi``
(``validation/calibration_opencv.md``: on the exact corners of the
hyperbolic rig, stopped at a relative change of 1e-14, ``xi`` 0.965 for
0.923 at an rms of 1e-5 px, the truth only after all 2000 iterations; on
detected corners of the ellipsoidal rig ``xi`` 0.98 or 0.65 for 0.8 at the
same rms, by the stopping rule alone).  :data:`FIX_D` (the default) fixes
``D = 0`` and the skew, as the rigs have neither.

The optimisation
----------------
``calibrate`` damps its Gauss-Newton steps by ``1 - 0.99^(iteration + 1)``
(``modules/ccalib/src/omnidir.cpp``), so it converges slowly: :data:`CRITERIA`
(2000 iterations or a relative change of 1e-14) takes it to round-off on
exact corners with ``D`` fixed (1e-14 relative), where 200 iterations and
1e-8 stop at about 1e-7 relative; with ``D`` free, see above.  It drops views whose initial fit (``xi = 1``, the
principal point at the image centre) is off by 100 px or more: ``used``
lists the views it kept.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from ..errors import UsageError
from .detect import cv2, require_cv2

__all__ = ["FIX_D", "CRITERIA", "calibrate", "compare", "world_pose", "central_model_error"]

#: ``calibrate``'s flags that fix D = 0 and the skew (``CALIB_FIX_SKEW |
#: CALIB_FIX_K1 | CALIB_FIX_K2 | CALIB_FIX_P1 | CALIB_FIX_P2``; 0 without OpenCV).
FIX_D = 0
if cv2 is not None and hasattr(cv2, "omnidir"):
    FIX_D = (cv2.omnidir.CALIB_FIX_SKEW | cv2.omnidir.CALIB_FIX_K1 | cv2.omnidir.CALIB_FIX_K2
             | cv2.omnidir.CALIB_FIX_P1 | cv2.omnidir.CALIB_FIX_P2)
#: ``calibrate``'s termination criteria here: ``(COUNT + EPS, 2000, 1e-14)``.
CRITERIA = (3, 2000, 1e-14)


def calibrate(object_points, image_points, image_size, *, fix_distortion=True,
              criteria=CRITERIA) -> dict:
    """``cv2.omnidir.calibrate`` of per-view object points (1, N, 3) and OpenCV
    pixels (1, N, 2) (:func:`raycga.calibration.files.opencv_points`).

    ``fix_distortion``: ``D = 0`` and no skew (:data:`FIX_D`), else only the
    skew fixed.  Returns ``rms`` (px), ``K`` (3x3), ``xi``, ``D`` (4,),
    ``rvecs`` and ``tvecs`` ((n, 3), of the views used) and ``used`` (their
    indices in the input)."""
    c = require_cv2("cv2.omnidir.calibrate")
    obj = [np.ascontiguousarray(np.asarray(o, dtype=np.float64).reshape(1, -1, 3))
           for o in object_points]
    img = [np.ascontiguousarray(np.asarray(p, dtype=np.float64).reshape(1, -1, 2))
           for p in image_points]
    if len(obj) != len(img) or not obj:
        raise UsageError("calibrate: give as many views of object points as of image points")
    flags = FIX_D if fix_distortion else c.omnidir.CALIB_FIX_SKEW
    try:
        rms, K, xi, D, rvecs, tvecs, idx = c.omnidir.calibrate(
            obj, img, tuple(int(v) for v in image_size), None, None, None, flags,
            tuple(criteria))
    except c.error as e:
        raise UsageError(f"cv2.omnidir.calibrate failed: {str(e).strip()}") from e
    return {"rms": float(rms), "K": np.asarray(K, dtype=np.float64),
            "xi": float(np.ravel(xi)[0]), "D": np.asarray(D, dtype=np.float64).ravel(),
            "rvecs": np.asarray(rvecs, dtype=np.float64).reshape(-1, 3),
            "tvecs": np.asarray(tvecs, dtype=np.float64).reshape(-1, 3),
            "used": np.asarray(idx, dtype=np.int64).ravel()}


def compare(result: dict, truth: dict) -> dict:
    """The calibration's errors against the true model in ``calibrate``'s
    frame (:func:`raycga.calibration.files.calibrate_frame`): ``xi`` (result
    less truth), ``fx``, ``fy`` (relative), ``cx``, ``cy`` (px)."""
    K = result["K"]
    return {"xi": result["xi"] - truth["xi"], "fx": K[0, 0] / truth["fx"] - 1.0,
            "fy": K[1, 1] / truth["fy"] - 1.0, "cx": K[0, 2] - truth["cx"],
            "cy": K[1, 2] - truth["cy"]}


def _project(points_world, A, b, K, xi, D, domain=True):
    """``cv2.omnidir.projectPoints`` of world points through ``X = A X_world + b``
    (``A`` a rotation or a reflection); with ``domain``, NaN outside the
    model's domain (``X_z / |X| + xi <= 0``, where ``projectPoints`` returns a
    meaningless pixel)."""
    c = require_cv2("cv2.omnidir.projectPoints")
    Xw = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    S = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(A)))])
    R = A @ S                                   # proper: X = R (S X_world) + b
    ip, _ = c.omnidir.projectPoints(np.ascontiguousarray((Xw @ S).reshape(-1, 1, 3)),
                                    Rotation.from_matrix(R).as_rotvec().reshape(3, 1),
                                    np.asarray(b, dtype=np.float64).reshape(3, 1), K, float(xi),
                                    np.asarray(D, dtype=np.float64).reshape(1, 4))
    if not domain:
        return ip.reshape(-1, 2)
    Xc = Xw @ np.asarray(A).T + np.asarray(b).ravel()
    ok = Xc[:, 2] / np.linalg.norm(Xc, axis=-1) + float(xi) > 0.0
    return np.where(ok[:, None], ip.reshape(-1, 2), np.nan)


def world_pose(result: dict, truths, image_points) -> dict:
    """One camera pose in the world for a calibration's intrinsics: ``X_cam =
    A X_world + b``, fitted to every used view's corners at once.

    ``calibrate`` gives a pose per view (target -> camera); with the views'
    true poses each is a world -> camera map, a rotation or (a mirrored image)
    a reflection ``A_k = R_k F R_wt^T``, ``F = diag(1, 1, -1)`` or the
    identity.  A central rig's maps agree; a non-central rig's do not, and
    the one that fits all views best (least squares on the reprojection of
    the corners, from each ``A_k`` and both signs of ``F``) is the central
    model a user would take.  Returns ``A``, ``b``, ``rms`` (px) and ``n`` (corners)."""
    used = result["used"]
    X = np.concatenate([truths[k].corners_world[truths[k].visible] for k in used])
    U = np.concatenate([np.asarray(image_points[k], dtype=np.float64).reshape(-1, 2)
                        for k in used])
    K, xi, D = result["K"], result["xi"], result["D"]
    best = None
    for det in (1.0, -1.0):
        F = np.diag([1.0, 1.0, det])
        S = np.diag([1.0, 1.0, det])
        starts = []
        for j, k in enumerate(used):
            Rk = Rotation.from_rotvec(result["rvecs"][j]).as_matrix()
            Rwt, twt = truths[k].world_from_target[:3, :3], truths[k].world_from_target[:3, 3]
            A = Rk @ F @ Rwt.T
            starts.append((A, result["tvecs"][j] - A @ twt))

        def resid(p):
            A = Rotation.from_rotvec(p[:3]).as_matrix() @ S
            return (_project(X, A, p[3:], K, xi, D, domain=False) - U).ravel()

        for A0, b0 in starts[:3]:
            p0 = np.r_[Rotation.from_matrix(A0 @ S).as_rotvec(), b0]
            if not np.all(np.isfinite(resid(p0))):
                continue
            fit = least_squares(resid, p0, x_scale="jac", method="lm")
            rms = float(np.sqrt(np.mean(np.sum(fit.fun.reshape(-1, 2) ** 2, axis=1))))
            if best is None or rms < best["rms"]:
                best = {"A": Rotation.from_rotvec(fit.x[:3]).as_matrix() @ S, "b": fit.x[3:],
                        "rms": rms, "n": int(len(X))}
    return best


def central_model_error(result: dict, pose: dict, model, distances, step: int = 8) -> list:
    """How far a central model (a calibration's intrinsics, ``pose`` from
    :func:`world_pose`) puts the points the rig truly sees, per pixel.

    On a grid of pixel centres ``step`` px apart, every pixel whose viewing
    ray the rig ``model`` has (a mirror pixel), the points along the true
    ray at each of ``distances`` (world units from its mirror point) are
    projected by the central model; the error is the distance of that pixel
    from the pixel centre.  Returns per distance ``{"distance", "pixels",
    "unprojected", "median", "p95", "max"}`` (px; ``unprojected``: pixels the
    central model has no image for)."""
    W, H = model.resolution
    g = np.arange(step / 2.0, W, step), np.arange(step / 2.0, H, step)
    px = np.stack(np.meshgrid(*g), axis=-1).reshape(-1, 2)
    o, d, ok = model.local_rays(px)
    px, o, d = px[ok], model.points_to_world(o[ok]), model.directions_to_world(d[ok])
    out = []
    for s in distances:
        q = _project(o + float(s) * d, pose["A"], pose["b"], result["K"], result["xi"],
                     result["D"]) + 0.5            # OpenCV pixels -> raycga's
        e = np.linalg.norm(q - px, axis=-1)
        fin = np.isfinite(e)
        e = e[fin]
        out.append({"distance": float(s), "pixels": int(fin.sum()),
                    "unprojected": int((~fin).sum()),
                    "median": float(np.median(e)) if e.size else float("nan"),
                    "p95": float(np.percentile(e, 95)) if e.size else float("nan"),
                    "max": float(e.max()) if e.size else float("nan")})
    return out

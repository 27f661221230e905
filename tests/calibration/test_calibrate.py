"""The real ``cv2.omnidir.calibrate`` on view sets: exact on the exact corners,
within measured tolerances on the corners OpenCV detects in the renders, and
inexact for a non-central rig.  Marked ``mitsuba`` (the ``llvm`` fixture)."""
from __future__ import annotations

import time

import cv2
import numpy as np
import pytest

from raycga.calibration import (Checkerboard, calibrate, calibrate_frame, central_model_error,
                                compare, detect_checkerboard, grey, make_view_set, opencv_points,
                                rig_sensor, world_pose)
from raycga.cameras.opencv import to_opencv

#: Mitsuba and raycga's plugins (tests/conftest.py marks by folder only the Mitsuba
#: layers' folders and the tests taking a variant fixture; these need them all).
pytestmark = pytest.mark.mitsuba

RIGS = [("para", {}), ("hyper", {"eccentricity": 1.5}), ("ellipsoidal", {"eccentricity": 0.5})]


def _exact_set(kind, params, views=8, seed=0):
    return make_view_set(rig_sensor(kind, resolution=400, **params), Checkerboard(), views,
                         seed=seed, render=False)


@pytest.mark.parametrize("kind, params", RIGS)
def test_calibrate_on_the_exact_corners_is_exact(llvm, kind, params):
    """The true model to round-off (measured: 1e-14 relative, 1e-12 px), every
    view kept, and the per-view poses those of calibration.json."""
    vs = _exact_set(kind, params)
    obj, img, _ = opencv_points(vs)
    r = calibrate(obj, img, vs.resolution)
    truth = calibrate_frame(vs.model, vs.truths)
    err = compare(r, truth)
    assert abs(err["xi"]) < 1e-9 and abs(err["fx"]) < 1e-9 and abs(err["fy"]) < 1e-9, err
    assert abs(err["cx"]) < 1e-6 and abs(err["cy"]) < 1e-6, err
    assert r["rms"] < 1e-8 and r["used"].tolist() == list(range(len(vs)))
    for j, k in enumerate(r["used"]):
        assert np.allclose(r["rvecs"][j], truth["views"][k]["rvec"], atol=1e-9)
        assert np.allclose(r["tvecs"][j], truth["views"][k]["tvec"], atol=1e-9)
    # the control of the per-pixel measure: the central model found is the rig's own
    pose = world_pose(r, vs.truths, img)
    for e in central_model_error(r, pose, vs.model, (3.0, 100.0), step=16):
        assert e["max"] < 1e-6 and e["unprojected"] == 0 and e["pixels"] > 100


def test_the_fy_trap(llvm):
    """calibrate returns fy > 0 where the camera file has fy < 0 (a mirrored
    image): the same camera in the frame with y negated, which projects every
    corner to the same pixel as the camera file does."""
    vs = _exact_set("hyper", {"eccentricity": 1.5}, views=6)
    obj, img, _ = opencv_points(vs)
    r = calibrate(obj, img, vs.resolution)
    side = to_opencv(vs.model)
    assert side["K"][1][1] < 0 < r["K"][1, 1] and np.isclose(r["K"][1, 1], -side["K"][1][1])
    X = np.concatenate([t.corners_world for t in vs.truths]).reshape(-1, 1, 3)
    file_px, _ = cv2.omnidir.projectPoints(X, np.array(side["rvec"]), np.array(side["tvec"]),
                                           np.array(side["K"]), side["xi"],
                                           np.zeros((1, 4)))
    for j, k in enumerate(r["used"]):
        cal_px, _ = cv2.omnidir.projectPoints(obj[k], r["rvecs"][j], r["tvecs"][j], r["K"],
                                              r["xi"], r["D"].reshape(1, 4))
        n = obj[k].shape[1]
        ref = file_px.reshape(-1, 2)[k * n:(k + 1) * n]
        assert np.abs(cal_px.reshape(-1, 2) - ref).max() < 1e-6


def test_calibrate_on_detected_corners(llvm):
    """8 views of the hyper-catadioptric rig at 500², 16 spp: cv2.omnidir.calibrate
    (D = 0) on the corners cv2.findChessboardCornersSB finds in the rendered
    PNGs recovers xi and f.

    Tolerances measured on this set-up at seeds 0-4 (|dxi| <= 2.2e-3,
    |df| / f <= 6.0e-3, |dcx|, |dcy| <= 1.1 px, rms 0.07-0.11 px; seed 0:
    dxi -6.6e-4, df / f -3.1e-3, dcy -1.1 px, rms 0.080 px): xi within 4e-3,
    f within 1 %, the principal point within 2 px, rms below 0.2 px."""
    t0 = time.perf_counter()
    board = Checkerboard()
    vs = make_view_set(rig_sensor("hyper", resolution=500, eccentricity=1.5), board, 8, seed=0,
                       spp=16)
    obj, img = [], []
    for im in vs.images:
        found = detect_checkerboard(grey(im), board, "sb")
        if found is not None:
            obj.append(board.corners())          # the detector's order: any is a valid pose
            img.append(found)
    assert len(obj) >= 6
    r = calibrate(obj, img, vs.resolution)
    err = compare(r, calibrate_frame(vs.model))
    assert abs(err["xi"]) <= 4e-3 and max(abs(err["fx"]), abs(err["fy"])) <= 1e-2, err
    assert max(abs(err["cx"]), abs(err["cy"])) <= 2.0 and r["rms"] < 0.2, (err, r["rms"])
    print(f"8 views rendered, detected and calibrated in {time.perf_counter() - t0:.1f} s: "
          f"rms {r['rms']:.3f} px, {err}")


def test_a_noncentral_rig_has_no_exact_central_model(llvm):
    """The spherical mirror's exact corners: no central model fits them (rms
    0.77 px at 800² in the study; here 400²), and the best one is pixels off
    along the rig's true rays."""
    vs = make_view_set(rig_sensor("spherical", resolution=400), Checkerboard(), 6, seed=0,
                       render=False)
    assert not vs.central
    obj, img, _ = opencv_points(vs)
    r = calibrate(obj, img, vs.resolution)
    assert r["rms"] > 0.05
    pose = world_pose(r, vs.truths, img)
    err = central_model_error(r, pose, vs.model, (3.0,), step=16)[0]
    assert err["median"] > 0.5 and err["pixels"] > 100

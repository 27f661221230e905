"""Calibration targets with exact ground truth (``raycga calibration``).

Planar targets (:mod:`.targets`: a checkerboard, a grid of squares) at seeded
random poses in front of a catadioptric rig (:mod:`.poses`), rendered through
the exact path (:mod:`.scene`: the ``catadioptric`` sensor), with the exact
pixel of every corner from the exact forward projection
(:func:`raycga.cameras.project`) and its visibility; a view set
(:mod:`.views`) is written all or nothing as OpenCV, Kalibr and plain files
(:mod:`.files`).  :mod:`.detect` and :mod:`.calibrate` hold OpenCV's corner
detectors and ``cv2.omnidir.calibrate`` to that truth (they need the optional
extra ``raycga[opencv]``; this package imports without it).

Layer: above ``rendering`` and ``animation``, below ``datasets`` and ``apps``.

A view set in Python::

    import raycga, mitsuba as mi
    from raycga.calibration import Checkerboard, make_view_set, rig_sensor, write_view_set
    mi.set_variant("llvm_ad_rgb")
    vs = make_view_set(rig_sensor("hyper", resolution=800, eccentricity=1.5),
                       Checkerboard(rows=7, cols=9, square=0.3), 12, spp=16, seed=0)
    write_view_set("calib_hyper", vs)
"""
from .calibrate import CRITERIA, FIX_D, calibrate, central_model_error, compare, world_pose
from .detect import DETECTORS, OPENCV_EXTRA, detect_checkerboard, grey, match, require_cv2
from .files import (calibrate_frame, corners_csv, kalibr_target_yaml, manifest, opencv_points,
                    opencv_points_json, read_opencv_points, view_set_paths, write_view_set)
from .poses import ViewTruth, sample_poses, to_world, view_truth
from .scene import degrade, load_rig, render_views, target_shapes, view_scene
from .targets import TARGET_KINDS, Checkerboard, SquareGrid, make_target
from .views import CENTRAL_RIGS, RIG_KINDS, ViewSet, make_view_set, rig_sensor

__all__ = ["Checkerboard", "SquareGrid", "TARGET_KINDS", "make_target", "ViewTruth",
           "sample_poses", "to_world", "view_truth", "target_shapes", "view_scene", "load_rig",
           "render_views", "degrade", "RIG_KINDS", "CENTRAL_RIGS", "ViewSet", "make_view_set",
           "rig_sensor", "opencv_points", "opencv_points_json", "read_opencv_points",
           "kalibr_target_yaml", "corners_csv", "calibrate_frame", "manifest", "view_set_paths",
           "write_view_set",
           "DETECTORS", "OPENCV_EXTRA", "require_cv2", "grey", "detect_checkerboard", "match",
           "FIX_D", "CRITERIA", "calibrate", "compare", "world_pose", "central_model_error"]

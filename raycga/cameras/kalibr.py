"""Kalibr's camera chain (camchain) YAML of a central rig: the ``.kalibr.yaml``
camera file of a render (:func:`raycga.cameras.camera_files`).

The camera is ``cam0`` of a one-camera chain: ``camera_model: omni`` (Mei's
unified model), ``intrinsics: [xi, fu, fv, pu, pv]``, ``distortion_model:
none`` with ``distortion_coeffs: []`` (what Kalibr's own writer produces for
its ``omni-none`` model), ``resolution: [W, H]``.  Kalibr rejects negative
focal lengths (``kalibr_common/ConfigReader.py``: ``fu, fv, pu, pv >= 0``), so
``fu = |fx|``, ``fv = |fy|`` and the file's camera frame is the omnidir frame
with the axis of the negative focal length negated (``y`` for every raycga
rig): a left-handed frame, stated in the file's comments with its map from
world coordinates.  Pixel centres are at integers, as in OpenCV: Kalibr starts
the principal point at ``((W - 1) / 2, (H - 1) / 2)`` and counts a keypoint as
on the image for ``0 <= u < W`` (``OmniProjection::initializeIntrinsics``,
``isValid``).  No ``T_cam_imu``: a render has no IMU, and the map from world to
that frame is a reflection, which no Kalibr transformation holds.

Sources: Kalibr's ``aslam_cv/aslam_cameras/include/aslam/cameras/implementation/OmniProjection.hpp``
(projection ``u = fu X_x / (X_z + xi |X|) + pu``, validity ``X_z > -xi |X|`` for
``xi <= 1``, the signed back-projection ``keypointToEuclidean``),
``kalibr_common/ConfigReader.py`` (the checks: ``xi >= 0``, ``fu, fv, pu, pv >=
0`` floats, ``'none'`` with 0 coefficients, ``resolution`` two ints, every
top-level key a camera), ``kalibr_camera_calibration/CameraUtils.py`` (the
camchain Kalibr writes) and the wiki page "yaml formats".  Numpy only.
"""
from __future__ import annotations

import math

import numpy as np

from .opencv import _comment, _header, _mat, _num, _seq, cam_from_world

__all__ = ["KALIBR_FORMAT", "SKEW_TOL_PX", "skew_shift", "kalibr_camchain", "kalibr_yaml"]

#: The format tag (and version) of the ``.kalibr.yaml`` files.
KALIBR_FORMAT = ("raycga.kalibr-camchain", 1)
#: Largest shift (pixels, anywhere in the image) by which leaving out ``K``'s
#: skew may move a pixel: the float32 rounding of a pinhole read off Mitsuba's
#: rays (the shape path) gives a skew of about 1e-7 px, which moves no pixel by
#: more than 1e-6 px; a larger skew has no Kalibr file.
SKEW_TOL_PX = 1e-4


def skew_shift(camera) -> float:
    """The most that leaving out ``K``'s skew moves a pixel of the image:
    ``|K[0, 1]| max(cy, H - cy) / |fy|`` pixels (0 without skew)."""
    K = camera.K
    H = camera.resolution[1]
    return float(abs(K[0, 1]) * max(abs(K[1, 2]), abs(H - K[1, 2])) / abs(K[1, 1]))


def kalibr_camchain(camera) -> dict:
    """The Kalibr parameters of ``camera`` and the frame they are expressed in.

    Returns
    -------
    dict
        ``intrinsics`` ``[xi, fu, fv, pu, pv]`` (``fu = |fx|``, ``fv = |fy|``,
        ``(pu, pv)`` the principal point, OpenCV's pixel convention),
        ``resolution`` ``[W, H]``, ``S`` (``diag(sign fx, sign fy, 1)``),
        ``A`` and ``b``: Kalibr's camera frame from world coordinates, ``X = A
        X_world + b`` (``A = S R``, ``b = S t``; ``det A = det S``), and
        ``A_local`` (``S R_cam_from_local``: its axes in the mirror-local
        frame); ``skew`` (``K[0, 1]``, pixels, left out) and ``skew_shift_px``
        (the most it moves a pixel of the image: ``|skew| max(cy, H - cy) / |fy|``).

    Raises
    ------
    ValueError
        For a skewed ``K`` whose skew moves a pixel by more than
        :data:`SKEW_TOL_PX` (Kalibr's omni model has no skew).

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> k = kalibr_camchain(UnifiedCamera.para(1.0, 4.0, (100, 100)))
    >>> k["intrinsics"], np.diag(k["S"]).tolist()
    ([1.0, 25.0, 25.0, 49.5, 49.5], [1.0, -1.0, 1.0])
    >>> k["A_local"].tolist()         # x = local +x, y = local +y, z = local -z: left-handed
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]
    """
    K = camera.K
    W, H = camera.resolution
    skew = float(K[0, 1])
    shift = skew_shift(camera)
    if not shift <= SKEW_TOL_PX:
        raise ValueError(f"Kalibr's omni model has no skew: K[0, 1] = {skew:g} px moves pixels "
                         f"by up to {shift:.3g} px (more than {SKEW_TOL_PX:g} px): no Kalibr file")
    S = np.diag([math.copysign(1.0, K[0, 0]), math.copysign(1.0, K[1, 1]), 1.0])
    R, t = cam_from_world(camera)
    return {"intrinsics": [float(camera.xi), float(abs(K[0, 0])), float(abs(K[1, 1])),
                           float(K[0, 2] - 0.5), float(K[1, 2] - 0.5)],
            "resolution": [int(W), int(H)], "S": S, "A": S @ R, "b": S @ t,
            "A_local": S @ camera.cam_from_local, "skew": skew, "skew_shift_px": shift}


def _axis_words(A_local) -> str:
    names = ("x", "y", "z")
    out = []
    for k, row in enumerate(A_local):
        j = int(np.argmax(np.abs(row)))
        if abs(abs(row[j]) - 1.0) < 1e-12:
            out.append(f"{names[k]} = local {'+' if row[j] > 0 else '-'}{names[j]}")
        else:
            out.append(f"{names[k]} = local {_seq(row)}")
    return ", ".join(out)


def kalibr_yaml(camera) -> str:
    """The ``.kalibr.yaml`` camera file: ``camera`` as a Kalibr camchain with
    one camera, ``cam0`` (module notes).

    Raises
    ------
    ValueError
        For a skewed ``K`` (:func:`kalibr_camchain`, :data:`SKEW_TOL_PX`).
    """
    k = kalibr_camchain(camera)
    xi, fu, fv, pu, pv = k["intrinsics"]
    W, H = k["resolution"]
    S = np.diag(k["S"])
    flipped = [n for n, sgn in zip(("x", "y"), S[:2]) if sgn < 0]
    proper = not flipped or len(flipped) == 2
    if flipped:
        frame = (f"the omnidir camera frame with {' and '.join(flipped)} negated, S = "
                 f"diag({', '.join(_num(v) for v in S)})")
        why = ("Kalibr accepts only fu, fv >= 0 (kalibr_common/ConfigReader.py), and here "
               f"cv2.omnidir's {' and '.join('f' + n for n in flipped)} < 0 (the image of one "
               "mirror is mirrored): so fu = |fx|, fv = |fy|, and this file's camera frame is")
    else:
        frame = "the omnidir camera frame itself (S = identity)"
        why = "fx, fy > 0: fu = fx, fv = fy, and this file's camera frame is"
    F = camera.points_to_world(np.zeros(3))
    reflection = ", and the map from world to this frame is a reflection, which no Kalibr " \
        "transformation holds" if not proper else ""
    skew = (f"Skew: cv2.omnidir's K has a skew K[0, 1] = {_num(k['skew'])} px, left out here "
            "(Kalibr's omni model has none); it moves no pixel of the image by more than "
            f"{k['skew_shift_px']:.2g} px." if k["skew"] != 0.0 else None)
    lines = _header("Kalibr camera chain (camchain) YAML", KALIBR_FORMAT, camera) + [
        "# Kalibr's camchain format: https://github.com/ethz-asl/kalibr/wiki/yaml-formats",
        "#",
        *_comment("Model: camera_model 'omni' (Mei's unified model, aslam_cv OmniProjection) "
                  "with distortion_model 'none' (Kalibr's 'omni-none'). For a point X in the "
                  "camera frame below, d = |X|: seen where X_z > -xi d (xi <= 1),"),
        "#     u = fu X_x / (X_z + xi d) + pu,  v = fv X_y / (X_z + xi d) + pv.",
        *_comment("intrinsics: [xi, fu, fv, pu, pv]: xi dimensionless; the focal lengths fu, fv "
                  "and the principal point pu, pv in pixels. resolution: [width, height], "
                  "pixels."),
        *_comment("Pixels: pixel centres at integer coordinates, (0, 0) the centre of the "
                  "top-left pixel, u the column, v the row (OpenCV's convention, which Kalibr "
                  "shares: it starts pu, pv at ((W - 1) / 2, (H - 1) / 2)); raycga's continuous "
                  "pixel coordinates are u + 0.5, v + 0.5. Kalibr counts a keypoint as on the "
                  "image for 0 <= u < W, 0 <= v < H."),
        *_comment(f"Signs and frame: {why} {frame}:"),
        "#     X = A X_world + b, with",
        f"#     A = {_mat(k['A'])}",
        f"#     b = {_seq(k['b'])}",
        *_comment("(A = S R, b = S t, world units, R and t those of the .omnidir.json; det A = "
                  f"{'+1: a rotation' if proper else '-1: a reflection, no rigid motion'}). "
                  "Axes in the mirror's local frame (focus at the origin, axis +z): "
                  f"{_axis_words(k['A_local'])} ({'right' if proper else 'left'}-handed); the "
                  "principal point sees +z. Origin: the single viewpoint, at world "
                  f"{_seq(F)}.", first="#   "),
        *_comment("No T_cam_imu, T_cn_cnm1 or rostopic: a render has no IMU, no second camera "
                  f"and no ROS topic{reflection}."),
        *_comment("Distortion: 'none' takes no coefficients (distortion_coeffs: []), as "
                  "Kalibr's own camchain writer has it; a Kalibr without the 'omni-none' model "
                  "reads the same camera as distortion_model: radtan, distortion_coeffs: [0.0, "
                  "0.0, 0.0, 0.0]."),
        *(_comment(skew) if skew else []),
        *_comment("Bearings: Kalibr's keypointToEuclidean gives (m_x, m_y, 1 - xi (|m|^2 + 1) / "
                  "(xi + sqrt(1 + (1 - xi^2) |m|^2))), m = ((u - pu) / fu, (v - pv) / fv): a "
                  "positive multiple of the unit bearing (signed, unlike the unsigned one of "
                  "cv2.omnidir.undistortPoints), in this file's frame."),
        "cam0:",
        "  camera_model: omni",
        f"  intrinsics: {_seq([xi, fu, fv, pu, pv])}",
        "  distortion_model: none",
        "  distortion_coeffs: []",
        f"  resolution: [{int(W)}, {int(H)}]",
    ]
    return "\n".join(lines) + "\n"

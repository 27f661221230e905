"""OpenCV's checkerboard detectors on rendered views, held to the exact corners.

Needs OpenCV with its contrib modules (``pip install "raycga[opencv]"``, the
package ``opencv-contrib-python-headless``); this module imports without it
and its functions then raise :class:`~raycga.errors.UsageError` saying so.

Two detectors (:data:`DETECTORS`), on the 8-bit grey picture a user would
load (:func:`grey`: the view's sRGB PNG, as written beside its EXR):

``sb``
    ``cv2.findChessboardCornersSB`` with ``CALIB_CB_EXHAUSTIVE |
    CALIB_CB_ACCURACY`` (its own sub-pixel fit).  Not ``CALIB_CB_NORMALIZE_IMAGE``:
    its histogram equalisation of a catadioptric image (black outside the
    mirror, the bright sky around the board) makes it miss every board here.
``classic``
    ``cv2.findChessboardCorners`` (``CALIB_CB_ADAPTIVE_THRESH``; with
    ``CALIB_CB_NORMALIZE_IMAGE`` too it finds fewer boards here, as ``sb``
    does) then ``cv2.cornerSubPix`` with a half-window
    of 0.4 times the smallest distance between neighbouring corners (at least
    2, at most 11 px: a window reaching the next corner biases the fit; the
    squares of a catadioptric image shrink towards the centre), criteria 100
    iterations or 0.001 px.

Detected corners come in the detector's order, which may be any of the
board's symmetric orders; :func:`match` pairs them with the ground truth by
nearest neighbour (one to one, or it says not), which is what the errors
are measured with (a calibration needs no pairing: any of the orders is a
valid pose of the planar target).
"""
from __future__ import annotations

import numpy as np

from ..errors import UsageError
from ..rendering import outputs

try:
    import cv2
except ImportError:              # the optional extra raycga[opencv]
    cv2 = None

__all__ = ["DETECTORS", "OPENCV_EXTRA", "require_cv2", "grey", "detect_checkerboard", "match"]

DETECTORS = ("sb", "classic")
#: How to install what this module needs.
OPENCV_EXTRA = ('pip install "raycga[opencv]" (the package opencv-contrib-python-headless: '
                "OpenCV with cv2.omnidir)")


def require_cv2(what: str):
    """``cv2``, or :class:`~raycga.errors.UsageError` naming ``what`` and the extra."""
    if cv2 is None:
        raise UsageError(f"{what} needs OpenCV, which is not installed: {OPENCV_EXTRA}")
    if not hasattr(cv2, "omnidir"):
        raise UsageError(f"{what} needs OpenCV's contrib modules (cv2.omnidir), which OpenCV "
                         f"{cv2.__version__} lacks: {OPENCV_EXTRA}")
    return cv2


def grey(image) -> np.ndarray:
    """The 8-bit grey picture of a render (an :class:`~raycga.rendering.render.Image`
    or a float array): its sRGB PNG preview (:func:`raycga.rendering.outputs.png_bitmap`)
    as ``cv2.imread(png, cv2.IMREAD_GRAYSCALE)`` reads it; a uint8 array is returned as it is."""
    a = np.asarray(getattr(image, "pixels", image))
    if a.dtype == np.uint8 and a.ndim == 2:
        return a
    c = require_cv2("grey")
    rgb = np.array(outputs.png_bitmap(image, alpha=False))
    if rgb.ndim == 2 or rgb.shape[-1] == 1:
        return rgb.reshape(rgb.shape[:2])
    return c.cvtColor(rgb, c.COLOR_RGB2GRAY)


def _subpix_window(corners, pattern) -> int:
    nj, ni = pattern
    P = corners.reshape(ni, nj, 2)
    d = np.concatenate([np.linalg.norm(np.diff(P, axis=0), axis=-1).ravel(),
                        np.linalg.norm(np.diff(P, axis=1), axis=-1).ravel()])
    return int(np.clip(0.4 * d.min(), 2, 11))


def detect_checkerboard(image, target, method: str = "sb"):
    """The inner corners of ``target`` (a :class:`~raycga.calibration.targets.Checkerboard`)
    found in a view by ``method`` (:data:`DETECTORS`; module notes): an array
    (N, 2) of OpenCV pixels (centres at integers) in the detector's order, or
    ``None`` when the board is not found."""
    c = require_cv2("corner detection")
    if method not in DETECTORS:
        raise UsageError(f"detector: expected one of {', '.join(DETECTORS)}, got {method!r}")
    g = grey(image)
    pattern = tuple(int(v) for v in target.pattern_size)
    if method == "sb":
        ok, corners = c.findChessboardCornersSB(
            g, pattern, flags=c.CALIB_CB_EXHAUSTIVE | c.CALIB_CB_ACCURACY)
        return corners.reshape(-1, 2).astype(np.float64) if ok else None
    ok, corners = c.findChessboardCorners(g, pattern, flags=c.CALIB_CB_ADAPTIVE_THRESH)
    if not ok:
        return None
    w = _subpix_window(corners.reshape(-1, 2), pattern)
    corners = c.cornerSubPix(g, corners, (w, w), (-1, -1),
                             (c.TERM_CRITERIA_EPS + c.TERM_CRITERIA_COUNT, 100, 1e-3))
    return corners.reshape(-1, 2).astype(np.float64)


def match(detected, truth_pixels, visible=None):
    """Pair detected corners with the exact ones (OpenCV pixels both).

    Returns ``(ids, errors)``: for each detection the id of the nearest
    exact corner (among the ``visible`` ones) and the distance to it, px; or
    ``None`` when the pairing is not one to one (a detection off the board).
    """
    P = np.asarray(detected, dtype=np.float64).reshape(-1, 2)
    T = np.asarray(truth_pixels, dtype=np.float64).reshape(-1, 2)
    ok = np.all(np.isfinite(T), axis=-1) if visible is None else np.asarray(visible, bool)
    cand = np.flatnonzero(ok)
    if len(cand) < len(P):
        return None
    d = np.linalg.norm(P[:, None, :] - T[cand][None, :, :], axis=-1)
    j = np.argmin(d, axis=1)
    if len(set(j.tolist())) != len(j):
        return None
    return cand[j], d[np.arange(len(P)), j]

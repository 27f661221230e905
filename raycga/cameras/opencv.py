"""The OpenCV convention of the unified camera model: ``cv2.omnidir`` parameters,
their projection, and the ``.omnidir.json`` camera file written beside renders.

``cv2.omnidir.projectPoints`` (Mei's unified model with ``D = 0``) lands a
3-D point on the pixel where raycga's render shows it; :data:`CONVENTIONS`
(written into every file) says how.  Numpy and scipy only.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..atomic import write_text

__all__ = ["CONVENTIONS", "to_opencv", "opencv_project", "sidecar_path", "write_sidecar"]

CONVENTIONS = (
    "cv2.omnidir (Mei unified model): X_cam = R X_world + t; Xs = X_cam/|X_cam|; "
    "m = (Xs_x, Xs_y)/(Xs_z + xi); (u, v, 1) = K (m, 1); D = 0 (no distortion). "
    "K follows OpenCV's pixel convention (pixel centres at integer coordinates, "
    "(0, 0) = centre of the top-left pixel, u = column, v = row); raycga's "
    "continuous coordinates are u + 0.5, v + 0.5. rvec/tvec (Rodrigues vector and "
    "translation) map world points to the omnidir camera frame, whose origin is "
    "the mirror focus (the single viewpoint); t is in world units. fy < 0 because "
    "a one-mirror image is mirrored (it has the orientation of a reflection): "
    "cv2.omnidir.projectPoints uses K as given and reproduces the render. Points "
    "are imaged only if their direction is inside the mirror's visible range "
    "(theta_view_deg, polar angle from the mirror axis in the mirror frame "
    "'to_local') and beyond the mirror.")




def to_opencv(camera) -> dict:
    """Parameters in the convention of ``cv2.omnidir`` (JSON-ready dict).

    Keys: ``K`` (3x3, OpenCV pixel convention: ``cx - 0.5``, ``cy -
    0.5``), ``xi``, ``D`` (``[0, 0, 0, 0]``), ``rvec``, ``tvec`` (world ->
    omnidir camera; ``t`` in world units), ``R``, ``t``, ``image_size``
    ``[W, H]``, ``conventions`` (text) and, for reference, ``gamma``,
    ``K_continuous`` (raycga's pixel centres at ``i + 0.5``),
    ``R_cam_from_local``, ``to_local``, ``theta_view_deg``, ``rig``,
    ``eccentricity``, ``semi_latus_rectum``.

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> d = to_opencv(UnifiedCamera.para(1.0, 4.0, (100, 100)))
    >>> d["K"], d["xi"], d["rvec"]
    ([[25.0, 0.0, 49.5], [0.0, -25.0, 49.5], [0.0, 0.0, 1.0]], 1.0, [3.141592653589793, 0.0, 0.0])
    """
    s = camera.local_scale
    Q = camera.local_from_world[:3, :3] / s
    R = camera.cam_from_local @ Q
    t = camera.cam_from_local @ camera.local_from_world[:3, 3] / s
    rvec = Rotation.from_matrix(R).as_rotvec()
    Kcv = camera.K.copy()
    Kcv[0, 2] -= 0.5
    Kcv[1, 2] -= 0.5

    def lst(a):
        return np.asarray(a, dtype=np.float64).tolist()

    return {
        "model": "omnidir",
        "K": lst(Kcv), "xi": float(camera.xi), "D": [0.0, 0.0, 0.0, 0.0],
        "rvec": lst(rvec), "tvec": lst(t), "R": lst(R), "t": lst(t),
        "image_size": [int(camera.resolution[0]), int(camera.resolution[1])],
        "gamma": camera.gamma, "K_continuous": lst(camera.K),
        "R_cam_from_local": lst(camera.cam_from_local), "to_local": lst(camera.local_from_world),
        "theta_view_deg": [camera.theta_min, camera.theta_max], "rig": camera.rig,
        "eccentricity": camera.alpha, "semi_latus_rectum": camera.ell,
        "conventions": CONVENTIONS,
    }


def opencv_project(points, params):
    """Reimplementation of ``cv2.omnidir.projectPoints`` (``D = 0``) on a sidecar.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        World points.
    params : dict
        :func:`to_opencv` output (``K``, ``xi``, ``rvec``, ``tvec``).

    Returns
    -------
    ndarray, shape (N, 2)
        Pixels in OpenCV's convention (pixel centres at integers).

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> cam = UnifiedCamera.para(ell=1.0, width=4.0, resolution=(100, 100))
    >>> opencv_project([[0.0, 0.0, -5.0]], to_opencv(cam))   # the vertex: image centre
    array([[49.5, 49.5]])
    """
    P = np.atleast_2d(np.asarray(points, dtype=np.float64))
    R = Rotation.from_rotvec(np.asarray(params["rvec"], dtype=np.float64).ravel()).as_matrix()
    t = np.asarray(params["tvec"], dtype=np.float64).ravel()
    K = np.asarray(params["K"], dtype=np.float64)
    xi = float(params["xi"])
    Xc = P @ R.T + t
    Xs = Xc / np.linalg.norm(Xc, axis=-1, keepdims=True)
    x = Xs[:, 0] / (Xs[:, 2] + xi)
    y = Xs[:, 1] / (Xs[:, 2] + xi)
    return np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)


def sidecar_path(render_path):
    """Where the camera sidecar of a render goes: ``image.exr -> image.omnidir.json``.

    Examples
    --------
    >>> sidecar_path("renders/hyper.exr").as_posix()
    'renders/hyper.omnidir.json'
    """
    p = Path(render_path)
    return p.with_name(p.stem + ".omnidir.json")


def write_sidecar(camera, path) -> Path:
    """Write :func:`to_opencv` of ``camera`` as JSON to ``path``, atomically."""
    return write_text(path, json.dumps(to_opencv(camera), indent=2) + "\n")

"""The OpenCV convention of the unified camera model (``cv2.omnidir``'s
parameters and their projection) and the camera files written beside renders.

``cv2.omnidir.projectPoints`` (Mei's unified model with ``D = 0``) lands a
3-D point on the pixel where raycga's render shows it; :data:`CONVENTIONS`,
:data:`FIELDS` and the per-camera ``camera_frame`` and ``undistort_caveat``
(written into every file) say how.  Numpy and scipy only (``cv2`` is not
imported).

The camera files of a render
----------------------------

Every render of a central rig comes with its :class:`~raycga.cameras.UnifiedCamera`
in three files beside the image (``image.exr`` -> ``image.<suffix>``,
:func:`raycga.cameras.camera_file_paths`):

``.omnidir.json``
    raycga's own file (:func:`to_opencv`, ``"format": "raycga.omnidir"``):
    ``cv2.omnidir``'s parameters (``K``, ``xi``, ``D``, ``rvec``, ``tvec``),
    the rig and its frames, every field's meaning and units (:data:`FIELDS`).
``.opencv.yaml``
    The same parameters as an OpenCV FileStorage YAML (:func:`opencv_yaml`):
    ``cv2.FileStorage(path, cv2.FILE_STORAGE_READ).getNode("K").mat()`` is
    ``K``, and so for ``D`` (1x4), ``rvec``, ``tvec`` (3x1) and ``R``; ``xi`` is
    a real (``.real()``, as OpenCV's own ``omni_calibration`` sample writes
    it: ``projectPoints`` takes it as a float, ``undistortPoints`` as a 1x1
    array); the image size as ``image_width``, ``image_height`` (ints) and
    ``image_size`` (``[W, H]``).  Every double is printed to read back exactly
    (the shortest ``repr``).
``.kalibr.yaml``
    The camera as a Kalibr camera chain (:mod:`raycga.cameras.kalibr`): ``omni``
    model, ``fu, fv > 0`` in a frame with ``y`` negated (left-handed), stated
    in the file.

:func:`raycga.cameras.camera_files` gives the three texts, computed in full
and without I/O, so that a render writer can stage them in its all-or-nothing
output set with the image (:func:`raycga.cameras.write_camera_files`);
:func:`write_sidecar` writes the JSON alone.

The ``.omnidir.json`` format
----------------------------

``format_version`` 2 (this one) added ``format``, ``format_version``,
``viewpoint_world``, ``camera_frame``, ``undistort_caveat`` and ``fields``
to the keys of version 1 (the unversioned files of earlier raycga 0.1.0:
``model``, ``K``, ``xi``, ``D``, ``rvec``, ``tvec``, ``R``, ``t``,
``image_size``, ``gamma``, ``K_continuous``, ``R_cam_from_local``,
``to_local``, ``theta_view_deg``, ``rig``, ``eccentricity``,
``semi_latus_rectum``, ``conventions``), whose meaning is unchanged.

Sources of the OpenCV conventions: ``modules/ccalib/src/omnidir.cpp``
(``projectPoints``, ``undistortPoints``; the installed OpenCV 4.14's
``undistortPoints`` returns ``(Xs_x / Xs_z, Xs_y / Xs_z)``, measured) and
``modules/ccalib/samples/omni_calibration.cpp`` (``xi`` written as a real).
"""
from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import __version__
from ..atomic import write_text

__all__ = ["CONVENTIONS", "FIELDS", "FORMAT", "FORMAT_VERSION", "OPENCV_FORMAT", "to_opencv",
           "opencv_project", "backward_bearings", "cam_from_world", "omnidir_json", "opencv_yaml",
           "sidecar_path", "write_sidecar"]

#: The format tag (and version) of the ``.opencv.yaml`` files.
OPENCV_FORMAT = ("raycga.opencv-omnidir", 1)

#: The ``format`` tag of the ``.omnidir.json`` files, and their version.
FORMAT = "raycga.omnidir"
FORMAT_VERSION = 2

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

#: What every field of the ``.omnidir.json`` means, with its units (written into the file).
FIELDS = {
    "format": "'raycga.omnidir': this file's format",
    "format_version": "the format's version (an int): 2 added format, format_version, "
                      "viewpoint_world, camera_frame, undistort_caveat and fields to the keys "
                      "of the unversioned version 1, whose meaning is unchanged",
    "model": "'omnidir': Mei's unified (sphere) model as cv2.omnidir implements it",
    "K": "3x3 [[fx, s, cx], [0, fy, cy], [0, 0, 1]], pixels, OpenCV's convention (pixel "
         "centres at integers): K_continuous with cx and cy less 0.5; fx = gamma > 0, "
         "fy = -gamma < 0, s = 0 for every rig raycga builds",
    "xi": "the mirror parameter xi (dimensionless): 2 alpha / (1 + alpha^2), 1 for the "
          "paraboloid; xi <= 1 for every rig",
    "D": "distortion [k1, k2, p1, p2] in cv2.omnidir's order (radial k1, k2; tangential "
         "p1, p2; dimensionless): all 0",
    "rvec": "Rodrigues vector (axis times angle, radians) of R",
    "tvec": "translation t of X_cam = R X_world + t, world units (same as t)",
    "R": "3x3 proper rotation, world -> omnidir camera frame (rows: the camera axes in "
         "world coordinates)",
    "t": "translation, world units (same as tvec)",
    "image_size": "[W, H] = [width, height] in pixels (columns, rows)",
    "gamma": "the generalised focal length |fx| = |fy|, pixels: s ell for the para rig (s = "
             "image width in pixels / orthographic width in local units), f (alpha^2 - 1) / "
             "(alpha^2 + 1) for the hyper rig and f (1 - alpha^2) / (1 + alpha^2) for the "
             "ellipsoidal rig (f: the pinhole's focal length, pixels)",
    "K_continuous": "3x3 K in raycga's continuous pixel coordinates (pixel (i, j) covers "
                    "[i, i+1) x [j, j+1), its centre is (i + 0.5, j + 0.5)), pixels",
    "R_cam_from_local": "3x3 proper rotation, mirror-local frame -> omnidir camera frame "
                        "(R = R_cam_from_local times the rotation of to_local)",
    "to_local": "4x4 world -> mirror-local similarity (rotation times a uniform scale, and a "
                "translation): local coordinates = to_local (X_world, 1); the local frame has "
                "the mirror's focus F1 at the origin and its axis along +z; local units are "
                "the units of semi_latus_rectum",
    "theta_view_deg": "[min, max], degrees: the visible viewing directions, by their polar "
                      "angle from local +z (the direction from the focus to the scene point)",
    "rig": "'para' (paraboloid and an orthographic camera along its axis), 'hyper' "
           "(hyperboloid and a pinhole at its second focus) or 'ellipsoidal' (prolate "
           "spheroid and a pinhole at its second focus): the name of the rig builder in "
           "raycga.rendering.rigs",
    "eccentricity": "the mirror's eccentricity alpha (dimensionless), the plugins' parameter",
    "semi_latus_rectum": "the mirror's semi-latus rectum ell, local units, the plugins' "
                         "parameter",
    "viewpoint_world": "the single viewpoint (the focus F1) in world coordinates, world "
                       "units: -R^T t",
    "camera_frame": "the omnidir camera frame's origin and axes, and how pixels follow them",
    "undistort_caveat": "what cv2.omnidir.undistortPoints returns for this camera, and on how "
                        "many of its mirror pixels its bearing points backwards",
    "fields": "this table: every field's meaning and units",
    "conventions": "the model and conventions in one paragraph",
}


def _lst(a):
    return np.asarray(a, dtype=np.float64).tolist()


def backward_bearings(camera, rows: int = 64) -> dict:
    """The mirror pixels whose ``cv2.omnidir.undistortPoints`` bearing points backwards.

    ``undistortPoints`` returns ``(Xs_x / Xs_z, Xs_y / Xs_z)`` (OpenCV 4.x;
    measured with 4.14): the bearing ``(x, y, 1)`` it implies is ``Xs /
    Xs_z``, right where ``Xs_z > 0`` and opposite to the true one where ``Xs_z
    < 0``.  ``Xs_z = 0`` on the circle ``|m| = 1 / xi`` of the normalised
    plane (``m = K^-1 (u, v, 1)``): for ``xi = 1`` the image of the horizon
    ``theta = 90 deg``.  Counted over every pixel centre whose viewing
    direction is in the visible range (:meth:`UnifiedCamera.in_view_direction`:
    the mirror's pixels), ``rows`` image rows at a time.

    Returns
    -------
    dict
        ``mirror_pixels``, ``backward_pixels`` (ints) and ``fraction`` (their
        ratio; 0 without mirror pixels).

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> b = backward_bearings(UnifiedCamera.para(1.0, 2.0, (100, 100), theta_min=90.0))
    >>> b["backward_pixels"]          # theta >= 90 deg: every bearing points forwards
    0
    """
    W, H = camera.resolution
    zrow = camera.cam_from_local[2]
    seen = back = 0
    ii = np.arange(W) + 0.5
    for j0 in range(0, H, rows):
        jj = np.arange(j0, min(H, j0 + rows)) + 0.5
        px = np.stack(np.broadcast_arrays(ii[None, :], jj[:, None]), axis=-1)
        u = camera.pixel_to_direction(px)
        with np.errstate(invalid="ignore"):
            ok = np.all(np.isfinite(u), axis=-1)
            ok &= camera.in_view_direction(np.where(ok[..., None], u, [0.0, 0.0, 1.0]))
        seen += int(ok.sum())
        back += int((ok & (u @ zrow < 0.0)).sum())
    return {"mirror_pixels": seen, "backward_pixels": back,
            "fraction": back / seen if seen else 0.0}


def _camera_frame(camera, R) -> dict:
    """The omnidir camera frame of ``camera`` in words and numbers."""
    K = camera.K
    u_dir = "+x_cam" if K[0, 0] > 0 else "-x_cam"
    v_dir = "+y_cam" if K[1, 1] > 0 else "-y_cam"
    Rl = camera.cam_from_local
    if K[0, 0] * K[1, 1] < 0:
        flip = "y_cam" if K[1, 1] < 0 else "x_cam"
        handedness = ("the image is mirrored (a one-mirror image has the orientation of a "
                      "reflection): with R proper, fx and fy have opposite signs; a tool that "
                      "forces fx, fy > 0 (cv2.omnidir.calibrate, Kalibr) describes the same "
                      f"camera in the frame with {flip} negated, which is left-handed in world "
                      "terms (the .kalibr.yaml beside this file)")
    else:
        handedness = ("fx and fy have the same sign: the camera's own pixel map flips the "
                      "image, undoing the mirror's reflection")
    names = {(0, 1): "+x", (0, -1): "-x", (1, 1): "+y", (1, -1): "-y", (2, 1): "+z", (2, -1): "-z"}

    def local_axis(row):
        k = int(np.argmax(np.abs(row)))
        if abs(abs(row[k]) - 1.0) < 1e-12:
            return f"local {names[(k, 1 if row[k] > 0 else -1)]}"
        return f"local {np.round(row, 12).tolist()}"

    return {
        "origin": "the single viewpoint: the mirror's focus F1 (viewpoint_world; the local "
                  "origin)",
        "axes": "x_cam, y_cam, z_cam are the rows of R (world coordinates) and of "
                "R_cam_from_local (local coordinates); a right-handed frame (R is a proper "
                "rotation)",
        "x_cam": local_axis(Rl[0]), "y_cam": local_axis(Rl[1]), "z_cam": local_axis(Rl[2]),
        "x_cam_world": _lst(R[0]), "y_cam_world": _lst(R[1]), "z_cam_world": _lst(R[2]),
        "pixels": f"column u grows along {u_dir} and row v along {v_dir} (fx "
                  f"{'>' if K[0, 0] > 0 else '<'} 0, fy {'>' if K[1, 1] > 0 else '<'} 0); the "
                  "principal point (cx, cy) sees the direction +z_cam; directions with Xs_z + "
                  "xi <= 0 are outside the model",
        "handedness": handedness,
    }


def _undistort_caveat(camera, counts) -> dict:
    return {
        "returns": "cv2.omnidir.undistortPoints(pixels, K, D, xi, R) returns (Xs_x / Xs_z, Xs_y "
                   "/ Xs_z) (OpenCV 4.14, measured): the bearing (x, y, 1) it implies is "
                   "unsigned, right where Xs_z > 0 and pointing backwards where Xs_z < 0 (the "
                   "pixels with |K^-1 (u, v, 1)| > 1 / xi)",
        "signed_bearing": "Xs = lift (m_x, m_y, 1) - (0, 0, xi), m = K^-1 (u, v, 1), lift = (xi "
                          "+ sqrt(1 + (1 - xi^2) |m|^2)) / (1 + |m|^2) (raycga: "
                          "UnifiedCamera.pixel_to_direction, in the local frame)",
        "mirror_pixels": counts["mirror_pixels"],
        "backward_pixels": counts["backward_pixels"],
        "backward_fraction": counts["fraction"],
        "counted": "over every pixel centre of this image whose viewing direction is in "
                   "theta_view_deg (the mirror's pixels)",
    }


def cam_from_world(camera):
    """``(R, t)``: the omnidir camera frame from world coordinates, ``X_cam = R
    X_world + t`` (``R`` a proper rotation, ``t`` in world units)."""
    s = camera.local_scale
    R = camera.cam_from_local @ (camera.local_from_world[:3, :3] / s)
    t = camera.cam_from_local @ camera.local_from_world[:3, 3] / s
    return R, t


def to_opencv(camera) -> dict:
    """Parameters in the convention of ``cv2.omnidir`` (JSON-ready dict): the
    ``.omnidir.json`` camera file.

    Keys: ``format`` (``'raycga.omnidir'``), ``format_version``, ``model``,
    ``K`` (3x3, OpenCV pixel convention: ``cx - 0.5``, ``cy - 0.5``), ``xi``,
    ``D`` (``[0, 0, 0, 0]``), ``rvec``, ``tvec`` (world -> omnidir camera;
    ``t`` in world units), ``R``, ``t``, ``image_size`` ``[W, H]`` and, for
    reference, ``gamma``, ``K_continuous`` (raycga's pixel centres at ``i +
    0.5``), ``R_cam_from_local``, ``to_local``, ``theta_view_deg``, ``rig``,
    ``eccentricity``, ``semi_latus_rectum``, ``viewpoint_world``; the
    documentation ``camera_frame``, ``undistort_caveat`` (with this camera's
    count of backward bearings, :func:`backward_bearings`), ``fields``
    (:data:`FIELDS`) and ``conventions`` (:data:`CONVENTIONS`).

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> d = to_opencv(UnifiedCamera.para(1.0, 4.0, (100, 100)))
    >>> d["K"], d["xi"], d["rvec"]
    ([[25.0, 0.0, 49.5], [0.0, -25.0, 49.5], [0.0, 0.0, 1.0]], 1.0, [3.141592653589793, 0.0, 0.0])
    >>> d["format"], d["format_version"], d["camera_frame"]["z_cam"]
    ('raycga.omnidir', 2, 'local -z')
    """
    R, t = cam_from_world(camera)
    rvec = Rotation.from_matrix(R).as_rotvec()
    Kcv = camera.K.copy()
    Kcv[0, 2] -= 0.5
    Kcv[1, 2] -= 0.5
    return {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "model": "omnidir",
        "K": _lst(Kcv), "xi": float(camera.xi), "D": [0.0, 0.0, 0.0, 0.0],
        "rvec": _lst(rvec), "tvec": _lst(t), "R": _lst(R), "t": _lst(t),
        "image_size": [int(camera.resolution[0]), int(camera.resolution[1])],
        "gamma": camera.gamma, "K_continuous": _lst(camera.K),
        "R_cam_from_local": _lst(camera.cam_from_local), "to_local": _lst(camera.local_from_world),
        "theta_view_deg": [camera.theta_min, camera.theta_max], "rig": camera.rig,
        "eccentricity": camera.alpha, "semi_latus_rectum": camera.ell,
        "viewpoint_world": _lst(camera.points_to_world(np.zeros(3))),
        "camera_frame": _camera_frame(camera, R),
        "undistort_caveat": _undistort_caveat(camera, backward_bearings(camera)),
        "fields": dict(FIELDS),
        "conventions": CONVENTIONS,
    }


def opencv_project(points, params):
    """Reimplementation of ``cv2.omnidir.projectPoints`` (``D = 0``) on a
    camera file's parameters; broadcasts like numpy.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        World points.
    params : dict
        :func:`to_opencv` output (``K``, ``xi``, ``rvec``, ``tvec``).

    Returns
    -------
    ndarray, shape (..., 2)
        Pixels in OpenCV's convention (pixel centres at integers).

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> cam = UnifiedCamera.para(semi_latus_rectum=1.0, width=4.0, resolution=(100, 100))
    >>> opencv_project([[0.0, 0.0, -5.0]], to_opencv(cam))   # the vertex: image centre
    array([[49.5, 49.5]])
    >>> opencv_project([0.0, 0.0, -5.0], to_opencv(cam))
    array([49.5, 49.5])
    """
    P = np.asarray(points, dtype=np.float64)
    R = Rotation.from_rotvec(np.asarray(params["rvec"], dtype=np.float64).ravel()).as_matrix()
    t = np.asarray(params["tvec"], dtype=np.float64).ravel()
    K = np.asarray(params["K"], dtype=np.float64)
    xi = float(params["xi"])
    Xc = P @ R.T + t
    Xs = Xc / np.linalg.norm(Xc, axis=-1, keepdims=True)
    x = Xs[..., 0] / (Xs[..., 2] + xi)
    y = Xs[..., 1] / (Xs[..., 2] + xi)
    return np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)


def sidecar_path(render_path):
    """Where the camera sidecar of a render goes: ``image.exr -> image.omnidir.json``
    (all of a render's camera files: :func:`raycga.cameras.camera_file_paths`).

    Examples
    --------
    >>> sidecar_path("renders/hyper.exr").as_posix()
    'renders/hyper.omnidir.json'
    """
    p = Path(render_path)
    return p.with_name(p.stem + ".omnidir.json")


def omnidir_json(camera) -> str:
    """The text of the ``.omnidir.json`` camera file (:func:`to_opencv`, indented JSON)."""
    return json.dumps(to_opencv(camera), indent=2) + "\n"


def write_sidecar(camera, path) -> Path:
    """Write the ``.omnidir.json`` of ``camera`` (:func:`to_opencv`) to ``path``,
    atomically; the JSON alone (all three camera files of a render, all or
    nothing: :func:`raycga.cameras.write_camera_files`)."""
    return write_text(path, omnidir_json(camera))


# ---------------------------------------------------------------- numbers

def _num(x) -> str:
    """A double as the shortest text that reads back exactly (``repr``), with a
    decimal point (YAML 1.1 readers, PyYAML's among them, read ``1e-05`` as a
    string but ``1.0e-05`` as a float)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"a camera file holds finite numbers only (got {x})")
    r = repr(x)
    if "e" in r and "." not in r:
        mant, exp = r.split("e")
        r = f"{mant}.0e{exp}"
    return r


def _seq(values) -> str:
    return "[" + ", ".join(_num(v) for v in np.asarray(values, dtype=np.float64).ravel()) + "]"


def _mat(M) -> str:
    """A matrix as one line of nested lists (comments, JSON-readable)."""
    return "[" + ", ".join(_seq(row) for row in np.atleast_2d(M)) + "]"


def _comment(text: str, first: str = "# ", rest: str = "#   ", width: int = 100) -> list:
    """A paragraph as YAML comment lines of at most ``width`` characters."""
    return textwrap.wrap(text, width=width, initial_indent=first, subsequent_indent=rest,
                         break_long_words=False, break_on_hyphens=False)


def _par(label: str, text: str) -> list:
    """A labelled comment paragraph, its lines aligned after the label."""
    return _comment(text, first=f"# {label:<9}", rest="#" + " " * 10)


def _header(title: str, fmt, camera) -> list:
    return [f"# raycga camera file, format {fmt[0]}, version {fmt[1]}."] + _comment(
        f"{title}: the {camera.rig or 'central'} rig of a raycga {__version__} render, the camera "
        "of the .omnidir.json beside this file (raycga's own file, with every field's meaning "
        "and units) in another tool's conventions.", rest="# ")


# ---------------------------------------------------------------- OpenCV FileStorage

def _cv_matrix(name: str, M) -> list:
    M = np.atleast_2d(np.asarray(M, dtype=np.float64))
    return [f"{name}: !!opencv-matrix", f"   rows: {M.shape[0]}", f"   cols: {M.shape[1]}",
            "   dt: d", f"   data: {_seq(M)}"]


def opencv_yaml(camera, side: dict | None = None) -> str:
    """The ``.opencv.yaml`` camera file: ``cv2.omnidir``'s parameters as an
    OpenCV FileStorage YAML (module notes); ``side`` is :func:`to_opencv` of
    ``camera`` if the caller has it.

    Examples
    --------
    >>> from raycga.cameras import UnifiedCamera
    >>> text = opencv_yaml(UnifiedCamera.para(1.0, 4.0, (100, 100)))
    >>> print("\\n".join([l for l in text.splitlines() if not l.startswith("#")][:14]))
    %YAML:1.0
    ---
    format: "raycga.opencv-omnidir"
    format_version: 1
    model: omnidir
    rig: "para"
    image_width: 100
    image_height: 100
    image_size: [100, 100]
    K: !!opencv-matrix
       rows: 3
       cols: 3
       dt: d
       data: [25.0, 0.0, 49.5, 0.0, -25.0, 49.5, 0.0, 0.0, 1.0]
    """
    side = to_opencv(camera) if side is None else side
    W, H = side["image_size"]
    cav = side["undistort_caveat"]
    lines = ["%YAML:1.0", "---"] + _header("OpenCV FileStorage YAML for cv2.omnidir",
                                            OPENCV_FORMAT, camera) + [
        "#",
        *_par("Read:", "fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ); K = "
              "fs.getNode(\"K\").mat(), D = fs.getNode(\"D\").mat(), xi = "
              "fs.getNode(\"xi\").real(); rvec, tvec and R: .mat() likewise."),
        *_par("Project:", "cv2.omnidir.projectPoints(X_world.reshape(-1, 1, 3), rvec, tvec, K, "
              "xi, D) lands a world point on the pixel where the render shows it (xi a Python "
              "float there)."),
        *_par("Model:", "X_cam = R X_world + t (t = tvec, world units; rvec = Rodrigues vector "
              "of R, radians); Xs = X_cam / |X_cam|; m = (Xs_x, Xs_y) / (Xs_z + xi); (u, v, 1) = "
              "K (m, 1); D = [k1, k2, p1, p2] = 0."),
        *_par("Pixels:", "OpenCV's convention: pixel centres at integer coordinates, (0, 0) the "
              "centre of the top-left pixel, u the column, v the row; raycga's continuous "
              "coordinates are u + 0.5, v + 0.5."),
        *_par("Frame:", "the omnidir camera frame: origin the mirror's focus (the single "
              "viewpoint), axes the rows of R (right-handed); the principal point sees +z_cam. "
              + ("fy < 0 because the image of one mirror is mirrored; cv2.omnidir uses K as "
                 "given (a calibration that forces fy > 0 describes the camera in the frame "
                 "with y negated: the .kalibr.yaml)." if camera.K[1, 1] < 0 < camera.K[0, 0]
                 else "")),
        *_par("Units:", "K, image sizes: pixels; xi, D: dimensionless; rvec: radians; tvec: "
              "world units; theta_view_deg: degrees; semi_latus_rectum: the mirror's local "
              "units."),
        *_par("Caveat:", "cv2.omnidir.undistortPoints(px.reshape(-1, 1, 2), K, D, "
              "np.array([[xi]]), np.eye(3)) returns (Xs_x / Xs_z, Xs_y / Xs_z): an unsigned "
              "bearing, pointing backwards where Xs_z < 0; that is "
              f"{cav['backward_pixels']} of the {cav['mirror_pixels']} mirror pixels of this "
              f"image ({100.0 * cav['backward_fraction']:.2f} %)."),
        f"format: \"{OPENCV_FORMAT[0]}\"",
        f"format_version: {OPENCV_FORMAT[1]}",
        "model: omnidir",
        f"rig: \"{camera.rig}\"",
        f"image_width: {int(W)}",
        f"image_height: {int(H)}",
        f"image_size: [{int(W)}, {int(H)}]",
    ]
    lines += _cv_matrix("K", side["K"])
    lines += _cv_matrix("D", np.reshape(side["D"], (1, 4)))
    lines += [f"xi: {_num(side['xi'])}"]
    lines += _cv_matrix("rvec", np.reshape(side["rvec"], (3, 1)))
    lines += _cv_matrix("tvec", np.reshape(side["tvec"], (3, 1)))
    lines += _cv_matrix("R", side["R"])
    lines += [f"gamma: {_num(side['gamma'])}",
              f"theta_view_deg: {_seq(side['theta_view_deg'])}"]
    if side["eccentricity"] is not None:
        lines += [f"eccentricity: {_num(side['eccentricity'])}",
                  f"semi_latus_rectum: {_num(side['semi_latus_rectum'])}"]
    return "\n".join(lines) + "\n"

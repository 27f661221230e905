"""Camera trajectories: a catadioptric rig moved along interpolated key poses.

:func:`render_trajectory` (``raycga animate``) loads a scene whose first sensor
is the ``catadioptric`` rig, interpolates the key poses with one of
:data:`raycga.animation.motion.SCHEMES`, and for every frame sets the sensor's
``to_world``, renders, and writes::

    OUT/frame_0000.exr, OUT/frame_0000.png, ...   the frames (EXR data, PNG preview)
    OUT/frame_0000.omnidir.json, ...              each frame's unified camera model
                                                  (cv2.omnidir, raycga.cameras.opencv)
    OUT/groundtruth.txt                           the pose of every frame (TUM format)
    OUT/camera.json                               the rig's camera model + conventions

Everything is rendered into a temporary folder next to ``OUT`` and moved into
place only when the whole sequence succeeded, so a failure leaves no partial
sequence behind.

Frame conventions
-----------------
*Camera frame* = the rig's mirror frame (see :mod:`raycga.geometry.mirror`):
origin at the mirror's focus (the single effective viewpoint), ``+z`` along
the mirror axis from the vertex through the focus (the orthographic camera
looks along ``+z`` at the convex side of the mirror, so the image centre sees
``-z``), image column ``u`` growing with ``+x`` and row ``v`` with ``+y``.

*Poses* are world-from-camera: ``p_world = s R p_cam + t`` with ``(R, t)`` in
the TUM file (and ``s`` the rig's size, below).  ``groundtruth.txt`` has one
line ``timestamp tx ty tz qx qy qz qw`` per frame (TUM RGB-D format: Hamilton
unit quaternion, scalar last), in the scene's world units; timestamps are the
key poses' time unit (seconds by convention).  Quaternion signs are kept
continuous along the sequence.

*Rig size*: the key poses place the rig in the world; the uniform scale of the
scene's own sensor ``to_world`` (e.g. ``$scale``) is kept as the rig's size,
so the sensor's ``to_world`` is ``[s_k R | t] @ diag(s_rig)`` (its rotation and
translation, if any, are replaced).  Key poses with a scale (§3.4 dilations)
grow or shrink the rig; the TUM file keeps the rigid part and ``camera.json``
lists the per-frame scale.  Mitsuba stores ``to_world`` in single precision,
so a rendered pose agrees with its float64 ground truth to about 1e-7
relative.

Key poses file
--------------
JSON ``{"scheme": "bezier", "poses": [{"t": 0.0, "translation": [x, y, z],
"quaternion_wxyz": [w, x, y, z]}, ...]}``; a pose may instead give
``"quaternion_xyzw"``, ``"rotation_matrix"`` (3x3), ``"axis"`` +
``"angle_deg"``, or a whole ``"matrix"`` (4x4), and optionally ``"scale"``;
``"t"`` is on every pose or on none (times 0, 1, 2, ...).  Or a TUM trajectory
(``timestamp tx ty tz qx qy qz qw`` lines, ``#`` comments).

Examples
--------
>>> import numpy as np
>>> from raycga.animation.motion import key_rotors
>>> R = key_rotors(translation=[[0, 0, 0], [1.0, 2.0, 3.0]])
>>> print(tum_lines([0.0, 0.5], R), end="")
0.000000000 0.000000000000 0.000000000000 0.000000000000 0.000000000000 0.000000000000 0.000000000000 1.000000000000
0.500000000 1.000000000000 2.000000000000 3.000000000000 0.000000000000 0.000000000000 0.000000000000 1.000000000000
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import mitsuba as mi
import numpy as np

from ..atomic import check_output_dir, locked, signals_deferred, temporary_folder
from ..errors import SceneError, UsageError
from ..progress import Progress
from ..rendering import outputs, render as R
from .motion import (SCHEMES, Interpolant, key_rotors, pose_components, pose_matrices,
                     rotor_from_pose)

__all__ = ["DEMO_KEYS", "load_keys", "parse_keys", "read_tum", "tum_lines", "frame_times",
           "camera_model", "render_trajectory"]

#: A demo trajectory for the line and room scenes (scale 1): the rig rises,
#: turns about its axis and tilts a little (the mirror sees up to 45 degrees
#: above its horizon, so it stays nearly upright).
DEMO_KEYS = {
    "scheme": "bezier",
    "poses": [
        {"t": 0.0, "translation": [0.0, 0.0, 0.0], "axis": [0, 0, 1], "angle_deg": 0.0},
        {"t": 1.0, "translation": [1.2, 0.5, 0.3], "axis": [0.15, 0.1, 1.0], "angle_deg": 40.0},
        {"t": 2.0, "translation": [1.5, 2.0, 0.6], "axis": [-0.2, 0.1, 1.0], "angle_deg": 100.0},
        {"t": 3.0, "translation": [0.3, 2.5, 0.2], "axis": [0.0, 0.0, 1.0], "angle_deg": 160.0},
    ],
}

_FRAME_RE = re.compile(r"^frame_(\d{4,})\.(exr|png|omnidir\.json|opencv\.yaml|kalibr\.yaml)$")


# ------------------------------------------------------------------ key poses
def _vec(pose, key, n, i):
    v = np.asarray(pose[key], dtype=float)
    if v.shape != (n,) and not (n == 16 and v.shape == (4, 4)) and not (n == 9 and v.shape == (3, 3)):
        raise ValueError(f"key pose {i}: '{key}' must have {n} numbers, got shape {v.shape}")
    return v


def parse_keys(data):
    """Key poses from a parsed JSON document (see the module docstring).

    Returns
    -------
    rotors : Multivector (K,)
    times : ndarray (K,) or None
    scheme : str or None

    Examples
    --------
    >>> R, t, s = parse_keys({"poses": [{"translation": [0, 0, 0]},
    ...                                 {"translation": [1, 0, 0], "axis": [0, 0, 1], "angle_deg": 90}]})
    >>> R.shape, t, s
    ((2,), None, None)
    """
    if not isinstance(data, dict) or not isinstance(data.get("poses"), list):
        raise ValueError("the key poses file must be a JSON object with a list 'poses'")
    scheme = data.get("scheme")
    if scheme is not None and scheme not in SCHEMES:
        raise ValueError(f"unknown interpolation scheme '{scheme}'; choose one of "
                         f"{', '.join(SCHEMES)}")
    poses = data["poses"]
    if len(poses) < 2:
        raise ValueError(f"interpolation needs at least 2 key poses, got {len(poses)}")
    rotors, times = [], []
    known = {"t", "matrix", "translation", "quaternion_wxyz", "quaternion_xyzw",
             "rotation_matrix", "axis", "angle_deg", "scale"}
    for i, p in enumerate(poses):
        if not isinstance(p, dict):
            raise ValueError(f"key pose {i} must be a JSON object")
        unknown = set(p) - known
        if unknown:
            raise ValueError(f"key pose {i}: unknown field(s) {sorted(unknown)}")
        times.append(p.get("t"))
        if "matrix" in p:
            if set(p) - {"t", "matrix"}:
                raise ValueError(f"key pose {i}: 'matrix' cannot be combined with other fields")
            try:
                rotors.append(key_rotors(_vec(p, "matrix", 16, i).reshape(1, 4, 4))[0])
            except ValueError as e:
                raise ValueError(f"key pose {i}: " + str(e).replace("pose matrix 0", "the matrix")
                                 ) from e
            continue
        rots = [k for k in ("quaternion_wxyz", "quaternion_xyzw", "rotation_matrix", "axis")
                if k in p]
        if len(rots) > 1:
            raise ValueError(f"key pose {i}: give one rotation, got {rots}")
        rot = None
        if rots == ["quaternion_wxyz"]:
            rot = _vec(p, "quaternion_wxyz", 4, i)
        elif rots == ["quaternion_xyzw"]:
            rot = _vec(p, "quaternion_xyzw", 4, i)[[3, 0, 1, 2]]
        elif rots == ["rotation_matrix"]:
            rot = _vec(p, "rotation_matrix", 9, i).reshape(3, 3)
        elif rots == ["axis"]:
            if "angle_deg" not in p:
                raise ValueError(f"key pose {i}: 'axis' needs 'angle_deg'")
            a = _vec(p, "axis", 3, i)
            na = np.linalg.norm(a)
            if not na > 0:
                raise ValueError(f"key pose {i}: the rotation axis is zero")
            th = np.radians(float(p["angle_deg"]))
            rot = np.concatenate([[np.cos(th / 2)], np.sin(th / 2) * a / na])
        elif "angle_deg" in p:
            raise ValueError(f"key pose {i}: 'angle_deg' needs 'axis'")
        tr = _vec(p, "translation", 3, i) if "translation" in p else np.zeros(3)
        sc = float(p["scale"]) if "scale" in p else None
        try:
            R = rotor_from_pose(rot, tr, sc)
        except ValueError as e:
            raise ValueError(f"key pose {i}: {e}") from e
        rotors.append(R)
    have = [t is not None for t in times]
    if any(have) and not all(have):
        raise ValueError("give 't' on every key pose or on none")
    times = np.array(times, dtype=float) if all(have) else None
    return key_rotors(rotors), times, scheme


def read_tum(path):
    """Read a TUM trajectory: ``(timestamps (K,), translations (K, 3), quaternions xyzw (K, 4))``."""
    rows = []
    for ln, line in enumerate(Path(path).read_text().splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        parts = line.split()
        if len(parts) != 8:
            raise ValueError(f"{path}:{ln}: a TUM line has 8 numbers "
                             f"'timestamp tx ty tz qx qy qz qw', got {len(parts)}")
        try:
            rows.append([float(v) for v in parts])
        except ValueError as e:
            raise ValueError(f"{path}:{ln}: not a number in '{line}'") from e
    if not rows:
        raise ValueError(f"{path}: no poses")
    a = np.array(rows)
    return a[:, 0], a[:, 1:4], a[:, 4:8]


def load_keys(path):
    """Key poses from a JSON file or a TUM trajectory: ``(rotors, times, scheme)``."""
    path = Path(path)
    if not path.is_file():
        raise UsageError(f"key poses file '{path}' not found")
    text = path.read_text()
    if path.suffix.lower() == ".json" or text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise UsageError(f"{path}: malformed JSON: {e}") from e
        try:
            return parse_keys(data)
        except ValueError as e:
            raise UsageError(f"{path}: {e}") from e
    try:
        t, c, q = read_tum(path)
        return key_rotors(rotor_from_pose(q[:, [3, 0, 1, 2]], c)), t, None
    except ValueError as e:
        raise UsageError(str(e) if str(e).startswith(str(path)) else f"{path}: {e}") from e


# ------------------------------------------------------------------ output
def tum_lines(times, rotors) -> str:
    """TUM lines ``timestamp tx ty tz qx qy qz qw`` of rigid(+scale) rotors."""
    q, c, _ = pose_components(rotors)
    out = []
    for ti, ci, qi in zip(np.asarray(times, float), c, q):
        vals = [ci[0], ci[1], ci[2], qi[1], qi[2], qi[3], qi[0]]
        out.append(f"{ti:.9f} " + " ".join(f"{(v if abs(v) >= 5e-13 else 0.0):.12f}"
                                           for v in vals))
    return "\n".join(out) + "\n"


def frame_times(times, frames: int) -> np.ndarray:
    """``frames`` equally spaced times from the first key time to the last."""
    if frames < 1:
        raise ValueError(f"frames must be >= 1, got {frames}")
    return np.linspace(times[0], times[-1], frames)


def camera_model(sensor) -> dict:
    """The catadioptric rig's camera model (intrinsics and conventions) as a dict.

    The orthographic para-catadioptric rig carries its projection in closed
    form; a rig with a perspective camera (hyper-catadioptric, ellipsoidal, or
    non-central) carries its parameters, and the projection of every frame is
    its ``frame_NNNN.omnidir.json`` (central rigs only)."""
    if sensor.class_name() != "CatadioptricCamera":
        raise SceneError(f"the scene's sensor is '{sensor.class_name()}', not a 'catadioptric' "
                         "rig (raycga animate moves the catadioptric sensor)")
    p = mi.traverse(sensor)
    W, H = (int(v) for v in sensor.film().size())
    alpha = float(p["eccentricity"])
    ell = float(p["semi_latus_rectum"])
    base = np.array(p["to_world"].matrix, dtype=np.float64).reshape(4, 4)
    s_rig = float(np.cbrt(np.linalg.det(base[:3, :3])))
    if "width" in p:                       # the orthographic camera
        width = float(p["width"])
        s = W / width
        model = "para-catadioptric" if abs(alpha - 1.0) < 1e-7 else "catadioptric-conic"
        camera = {"width_local": width}
        image = {"pixel_from_plane": [[s, 0.0, W / 2.0], [0.0, s, H / 2.0]]}
        frame = ("origin at the mirror focus (the single effective viewpoint); +z the "
                 "mirror axis from the vertex through the focus (the orthographic "
                 "camera looks along +z, the image centre sees -z); image column u "
                 "grows with +x, row v with +y")
        projection = ("p_cam = R^T (p_world - t) / (rig_scale * frame scale) with (R, t) the "
                      "TUM pose; d = p_cam / |p_cam|; paraboloid (eccentricity 1): "
                      "(x, y) = semi_latus_rectum * (d_x, d_y) / (1 - d_z), "
                      "(u, v) = pixel_from_plane @ (x, y, 1); seen where the angle of d from "
                      "+z is in [theta_min_deg, theta_max_deg]")
    else:                                  # a perspective camera
        model = ("hyper-catadioptric" if alpha > 1.0 else "ellipsoidal" if alpha > 0.0
                 else "spherical (non-central)")
        camera = {"fov_deg": float(p["fov"]),
                  "camera_position_local": [float(v) for v in
                                            np.array(p["camera_position"]).ravel()]}
        image = {}
        frame = ("the mirror frame: origin at the mirror focus (the single effective "
                 "viewpoint of a central rig), +z the mirror axis; the pinhole sits at "
                 "camera_position_local and looks along the axis towards the focus")
        projection = ("frame_NNNN.omnidir.json: the unified camera model of each frame in "
                      "the convention of cv2.omnidir.projectPoints (K, xi, D, rvec, tvec; "
                      "OpenCV pixel centres at integers); absent for a non-central rig")
    return {
        "format": "raycga-catadioptric-rig/1",
        "model": model,
        "eccentricity": alpha,
        "semi_latus_rectum": ell,
        "rig_scale": s_rig,
        "semi_latus_rectum_world": ell * s_rig,
        "theta_min_deg": float(p["theta_min"]),
        "theta_max_deg": float(p["theta_max"]),
        **camera,
        "resolution": [W, H],
        **image,
        "camera_frame": frame,
        "pixel_convention": ("continuous (u, v) = (column, row); the top-left corner of pixel "
                             "(0, 0) is (0, 0), pixel centres are at i + 0.5"),
        "projection": projection,
        "pose_file": "groundtruth.txt",
        "pose_convention": ("TUM RGB-D 'timestamp tx ty tz qx qy qz qw': world-from-camera, "
                            "p_world = R(q) p_cam + t (times the scale), Hamilton unit "
                            "quaternion with the scalar last, world units of the scene"),
    }


# ------------------------------------------------------------------ render
def _set_to_world(sensor_params, M):
    T = type(sensor_params["to_world"])
    sensor_params["to_world"] = T(np.asarray(M, dtype=np.float64).tolist())
    sensor_params.update()


def render_trajectory(scene_path, out, keys=None, times=None, scheme=None, frames: int = 24,
                      spp=None, resolution=None, variant="llvm_ad_rgb", params=None,
                      progress: bool = True, seed: int = 0) -> dict:
    """Render a catadioptric rig moved along interpolated key poses.

    Parameters
    ----------
    scene_path : path
        Mitsuba scene whose first sensor is a ``catadioptric`` rig.
    out : path
        Output folder (created; files of an earlier sequence are replaced).
    keys : optional
        Key poses in any form :func:`raycga.animation.motion.key_rotors` takes, a path to
        a key poses file (:func:`load_keys`), or a dict like
        :data:`DEMO_KEYS` (the default).
    times : array_like, optional
        Key times (default: from the file, else ``0, 1, ...``).
    scheme : str, optional
        Interpolation scheme (default: from the file, else ``"bezier"``).
    frames : int
        Number of frames, equally spaced from the first to the last key time.

    Returns
    -------
    dict
        The camera model written to ``camera.json`` (with the frame list).
    """
    file_times = file_scheme = None
    if keys is None:
        keys = DEMO_KEYS
    if isinstance(keys, (str, os.PathLike)):
        keys, file_times, file_scheme = load_keys(keys)
    elif isinstance(keys, dict):
        keys, file_times, file_scheme = parse_keys(keys)
    scheme = scheme or file_scheme or "bezier"
    times = file_times if times is None else times
    try:
        interp = Interpolant(keys, times=times, scheme=scheme)
        ft = frame_times(interp.times, int(frames))
    except ValueError as e:                 # the key poses, times or scheme given
        raise UsageError(str(e)) from e
    rotors = interp(ft)
    M = pose_matrices(rotors)
    scales = np.cbrt(np.linalg.det(M[:, :3, :3]))

    R.set_variant(variant)
    scene = R.load_scene(scene_path, resolution, **(params or {}))
    sensor = scene.sensors()[0]
    model = camera_model(sensor)
    sp = mi.traverse(sensor)
    s_rig = model["rig_scale"]
    out = check_output_dir(out)
    with temporary_folder(out) as tmp:
        names = []
        prog = progress if isinstance(progress, Progress) else Progress(bool(progress))
        with prog.count(len(M), "frames", "animate") as bar:
            for k, Mk in enumerate(M):
                to_world = Mk @ np.diag([s_rig, s_rig, s_rig, 1.0])
                _set_to_world(sp, to_world)
                img = R.render_image(scene, spp=spp, seed=seed + k, progress=False)
                name = f"frame_{k:04d}"
                outputs.write_render(scene, img, tmp / f"{name}.exr")   # with this frame's cv2.omnidir model
                names.append(name)
                bar.update(1)
        (tmp / "groundtruth.txt").write_text(
            f"# raycga animate: {Path(scene_path).name}, scheme {scheme}, {len(M)} frames\n"
            "# world-from-camera (camera = mirror frame), see camera.json\n"
            "# timestamp tx ty tz qx qy qz qw\n" + tum_lines(ft, rotors))
        model.update({
            "scene": str(scene_path),
            "scheme": scheme,
            "key_times": interp.times.tolist(),
            "key_poses_tum": [[float(v) for v in line.split()]
                              for line in tum_lines(interp.times, interp.keys).splitlines()],
            "frames": [{"file": f"{n}.exr", "preview": f"{n}.png", "timestamp": float(t),
                        "scale": float(s)} for n, t, s in zip(names, ft, scales)],
            "spp": spp, "variant": variant,
        })
        (tmp / "camera.json").write_text(json.dumps(model, indent=2) + "\n")
        # move the complete sequence into place (signals held back, the folder
        # locked against another writer); drop frames of a longer earlier one
        out.mkdir(parents=True, exist_ok=True)
        with signals_deferred(), locked(out):
            for f in out.iterdir():
                m = _FRAME_RE.match(f.name)
                if m and int(m.group(1)) >= len(M):
                    f.unlink()
            for f in sorted(tmp.iterdir()):
                os.replace(f, out / f.name)
    return model

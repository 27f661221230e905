"""Reading a catadioptric rig and its straight lines back from a Mitsuba scene.

The validator knows the scene's 3-D lines and camera from the loaded scene
itself, not from a second copy kept by hand:

- lines are the scene's emissive ``cylinder`` shapes: Mitsuba builds a
  cylinder's ``to_world`` as ``T(p0) * frame * S(radius, radius, |p1 - p0|)``
  about the local unit cylinder z in [0, 1], so its end points and radius are
  ``to_world`` applied to (0, 0, 0), (0, 0, 1) and (1, 0, 0);
- the rig is either a ``catadioptric`` sensor (camera and mirror in one), an
  ``orthographic`` sensor looking along the axis of a ``paraboloid`` shape, or a
  ``perspective`` one at the second focus of a ``hyperboloid`` or ``spheroid``
  shape.  The pixel map of the orthographic camera is built from the sensor's
  ``to_world`` and Mitsuba's orthographic conventions (its rays are float32, and
  a map read off them is a similarity only to float32 rounding), made the
  nearest exact similarity in the mirror's frame; the pinhole of the
  perspective one is read off its rays.
  Every central rig gives a :class:`~raycga.cameras.UnifiedCamera` (the
  para-catadioptric rig its ``xi = 1`` member; see
  :func:`raycga.cameras.camera_from_sensor_params`); rigs without a single
  viewpoint raise :class:`~raycga.errors.SceneError`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import mitsuba as mi
from scipy.linalg import rq

from ..cameras import (TracedRig, UnifiedCamera, camera_from_pinhole, camera_from_sensor_params,
                       traced_rig_from_sensor_params)
from ..errors import NonCentralError, SceneError
from ..geometry.frames import as_matrix4, clean_similarity, f32_decimal

__all__ = ["Line", "lines", "camera", "rig", "scene_sensor"]


@dataclass(frozen=True)
class Line:
    """A straight line of the scene: an emissive cylinder from p0 to p1."""

    name: str
    p0: np.ndarray
    p1: np.ndarray
    radius: float


def lines(scene) -> list[Line]:
    """The emissive cylinders of a loaded Mitsuba scene, in world space."""
    out = []
    for i, shape in enumerate(scene.shapes()):
        if shape.class_name() != "Cylinder" or shape.emitter() is None:
            continue
        M = as_matrix4(mi.traverse(shape)["to_world"])
        p0 = M[:3, 3].copy()
        p1 = M[:3, 2] + M[:3, 3]
        radius = float(np.linalg.norm(M[:3, 0]))
        out.append(Line(shape.id() or f"cylinder_{i}", p0, p1, radius))
    return out


#: class names of raycga's conic mirror shapes and their plugin names
_MIRRORS = {"Paraboloid": "paraboloid", "Hyperboloid": "hyperboloid", "Spheroid": "spheroid"}


def _find_mirror(scene, kinds=("Paraboloid",)):
    mirrors = [s for s in scene.shapes() if s.class_name() in kinds]
    if not mirrors:
        return None
    if len(mirrors) > 1:
        names = " or ".join(f"'{_MIRRORS[k]}'" for k in kinds)
        raise SceneError(f"the scene has more than one {names} mirror; which one the camera "
                         "looks at is ambiguous")
    return mirrors[0], mi.traverse(mirrors[0])


def _local_sensor_rays(sensor, local_from_world, positions):
    """Origins and (unnormalised) directions, in the mirror frame ``local_from_world``,
    of a Mitsuba sensor's rays at film positions in ``[0, 1]^2``."""
    O, D = [], []
    for c in positions:
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.ScalarPoint2f(c), mi.ScalarPoint2f(0.5, 0.5))
        O.append((local_from_world @ np.append(np.array(ray.o, dtype=np.float64).ravel(), 1.0))[:3])
        D.append(local_from_world[:3, :3] @ np.array(ray.d, dtype=np.float64).ravel())
    return np.array(O), np.array(D)


def _pinhole(sensor, local_from_world, W, H, n=5):
    """The pinhole of a perspective sensor, read off its own rays, in the mirror frame.

    Returns ``(K, R, c)``: intrinsics (continuous pixels), rotation local ->
    camera (rows: camera axes, optical axis ``R[2]``) and the centre (local).
    The centre is the point nearest to all rays; ``R^T K^-1`` is the direct
    linear transform of pixels ``(u, v, 1)`` to the rays' directions, split
    by an RQ decomposition with ``K[2, 2] = 1``, ``fx > 0`` and ``R`` proper.
    """
    g = (np.arange(n) + 0.5) / n
    pos = np.array([(x, y) for y in g for x in g])
    O, D = _local_sensor_rays(sensor, local_from_world, pos)
    D = D / np.linalg.norm(D, axis=1, keepdims=True)
    # centre: least-squares point of the ray lines
    P = np.eye(3)[None] - D[:, :, None] * D[:, None, :]
    c = np.linalg.solve(P.sum(axis=0), np.einsum("nij,nj->i", P, O))
    # DLT: d x (M h) = 0
    h = np.c_[pos * [W, H], np.ones(len(pos))]
    rows = []
    for d, hh in zip(D, h):
        sk = np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])
        rows.append(np.einsum("rj,k->rjk", sk, hh).reshape(3, 9))
    M = np.linalg.svd(np.concatenate(rows))[2][-1].reshape(3, 3)
    if np.mean(np.einsum("ij,nj,ni->n", M, h, D)) < 0:
        M = -M
    Kp, Rp = rq(np.linalg.inv(M))
    Dg = np.diag(np.where(np.diag(Kp) < 0, -1.0, 1.0))
    Dg[0, 0] = Dg[1, 1] = 1.0
    Dg[2, 2] = np.sign(Kp[2, 2])
    Kp, Rp = Kp @ Dg, Dg @ Rp
    if np.linalg.det(Rp) < 0:
        F = np.diag([-1.0, 1.0, 1.0])
        Kp, Rp = Kp @ F, F @ Rp
    if Kp[0, 0] < 0:
        F = np.diag([-1.0, -1.0, 1.0])
        Kp, Rp = Kp @ F, F @ Rp
    Kp = Kp / Kp[2, 2]
    Kp[1, 0] = Kp[2, 0] = Kp[2, 1] = 0.0
    return Kp, Rp, c


def _sensor_params(params) -> dict:
    """The ``catadioptric`` sensor's parameters (``mi.traverse``) as plain values:
    the doubles the plugin computes with (``camera_position`` a float64 array),
    and ``to_world`` (float32 in Mitsuba) as the nearest exact similarity."""
    out = {}
    keys = set(params.keys())
    for k in ("eccentricity", "semi_latus_rectum", "theta_min", "theta_max", "width", "fov"):
        if k in keys:
            out[k] = float(params[k])
    if "perspective" in keys:
        out["perspective"] = bool(params["perspective"])
    if "camera_position" in keys:
        out["camera_position"] = np.array(params["camera_position"], dtype=np.float64).ravel()
    out["to_world"] = clean_similarity(as_matrix4(params["to_world"]))
    return out


def scene_sensor(scene, sensor_index: int = 0):
    """The scene's sensor ``sensor_index``, or :class:`~raycga.errors.SceneError`."""
    sensors = scene.sensors()
    if not sensors:
        raise SceneError("the scene has no sensor")
    if not 0 <= sensor_index < len(sensors):
        raise SceneError(f"sensor_index {sensor_index}: the scene has {len(sensors)} sensor(s)")
    return sensors[sensor_index]


def camera(scene, sensor_index: int = 0) -> UnifiedCamera:
    """The camera model of a loaded scene: a :class:`~raycga.cameras.UnifiedCamera`.

    For a ``catadioptric`` sensor at a central rig (orthographic camera and
    paraboloid; perspective camera at the second focus of an ellipsoid or a
    hyperboloid), an ``orthographic`` sensor looking along the axis of a
    ``paraboloid`` shape, or a ``perspective`` sensor at the second focus of a
    ``hyperboloid`` or ``spheroid`` shape.  Raises
    :class:`~raycga.errors.SceneError` when the scene is not a central
    catadioptric rig (no single viewpoint: no unified model).
    """
    sensor = scene_sensor(scene, sensor_index)
    film = sensor.film()
    W, H = (int(v) for v in film.size())
    if tuple(int(v) for v in film.crop_size()) != (W, H):
        raise SceneError("the film has a crop window; validate the full film")
    params = mi.traverse(sensor)
    kind = sensor.class_name()

    if kind == "CatadioptricCamera":
        return camera_from_sensor_params(_sensor_params(params), (W, H))

    if kind == "PerspectiveCamera":
        found = _find_mirror(scene, tuple(_MIRRORS))
        if found is None:
            raise SceneError("sensor 'PerspectiveCamera' is not a para-catadioptric camera, and "
                             "there is no 'hyperboloid' or 'spheroid' mirror in the scene for it to "
                             "look at from its second focus")
        mirror, mparams = found
        to_world = clean_similarity(as_matrix4(mparams["to_world"]))
        K_pin, R_pin, c = _pinhole(sensor, np.linalg.inv(to_world), W, H)
        return camera_from_pinhole(float(mparams["eccentricity"]),
                                   float(mparams["semi_latus_rectum"]), K_pin, R_pin, c,
                                   (W, H), float(mparams["theta_min"]),
                                   float(mparams["theta_max"]), to_world,
                                   rtol=1e-5, atol=1e-5)

    if kind != "OrthographicCamera":
        raise SceneError(f"sensor '{kind}' is not a catadioptric camera: use a 'catadioptric' "
                         "sensor, an 'orthographic' one with a 'paraboloid' mirror or a "
                         "'perspective' one at the second focus of a 'hyperboloid' or 'spheroid'")
    found = _find_mirror(scene)
    if found is None:
        other = _find_mirror(scene, ("Hyperboloid", "Spheroid"))
        if other is not None:
            raise NonCentralError(f"an orthographic camera with a "
                                  f"'{_MIRRORS[other[0].class_name()]}' mirror has no single "
                                  "viewpoint (only the paraboloid focuses parallel rays): "
                                  "non-central, no unified camera model")
        raise SceneError("an orthographic sensor but no 'paraboloid' mirror in the scene")
    mirror, mparams = found
    to_world = clean_similarity(as_matrix4(mparams["to_world"]))
    local_from_world = np.linalg.inv(to_world)
    C, dl = _orthographic_plane_map(params, local_from_world, W, H)
    if dl[2] < 1.0 - 1e-5:
        raise SceneError("the orthographic camera does not look along the mirror's axis "
                         f"(its direction in the mirror frame is {np.round(dl, 6).tolist()}, "
                         "not +z)")
    Csim, dev = _nearest_similarity(C[:, :2])
    if dev > _SIMILARITY_RTOL:
        raise SceneError("the orthographic camera and the paraboloid: its pixels are not "
                         "square in the mirror's frame (the pixel map deviates from a "
                         f"similarity by {dev:.3g} relative, more than float32 rounding): "
                         "not a para-catadioptric camera")
    # local (x, y) = Csim (px, py) + C[:, 2]; invert it
    Binv = np.linalg.inv(Csim)
    A = np.column_stack([Binv, -Binv @ C[:, 2]])
    try:
        return UnifiedCamera.para_from_plane_map(
            float(mparams["semi_latus_rectum"]), A, (W, H),
            float(mparams["theta_min"]), float(mparams["theta_max"]),
            local_from_world)
    except ValueError as e:
        raise SceneError(f"the orthographic camera and the paraboloid: {e}") from e


#: float32 rounding of Mitsuba's transforms: the largest relative deviation of a
#: read-back similarity from an exact one that is still taken as rounding
_SIMILARITY_RTOL = 1e-5


def _orthographic_plane_map(params, local_from_world, W, H):
    """The pixel map of Mitsuba's ``orthographic`` sensor in the mirror frame,
    from its ``to_world`` and the film size (not from its float32 rays).

    Mitsuba's orthographic camera (``src/sensors/orthographic.cpp``, the
    ``orthographic_projection`` of ``ProjectiveCamera``) puts the film position
    ``(sx, sy) = (px / W, py / H)`` at the camera-space point ``(1 - 2 sx, (1 -
    2 sy) H / W, near_clip)`` and traces it along camera ``+z``, all through
    ``to_world``.  So the local ``(x, y)`` of pixel ``(px, py)`` is ``C (px, py,
    1)``, ``C`` the 2x3 affine map returned, with the ray direction ``dl``
    (local, unit).  ``to_world`` is read back as float32 and its entries taken
    as the shortest decimals that round to them (scene files give decimals).
    The ray origin's depth along the direction does not enter (the direction
    is the axis up to float32 rounding, checked by the caller).
    """
    S = as_matrix4(params["to_world"])
    S = np.array([[f32_decimal(v) for v in row] for row in S])
    L = local_from_world @ S                      # local from camera space
    # camera (x, y, 0, 1) = J (px, py, 1)
    J = np.array([[-2.0 / W, 0.0, 1.0], [0.0, -2.0 / W, H / W], [0.0, 0.0, 0.0],
                  [0.0, 0.0, 1.0]])
    C = L[:2] @ J
    d = L[:3, 2]
    return C, d / np.linalg.norm(d)


def _nearest_similarity(B):
    """The 2x2 similarity (``s Q``, ``Q`` a rotation or a reflection, the one of
    ``B``'s orientation) nearest to ``B`` in the Frobenius norm, and the relative
    deviation ``|B - s Q| / |s Q|``."""
    B = np.asarray(B, dtype=np.float64)
    if np.linalg.det(B) >= 0:        # [[a, -b], [b, a]]
        a, b = 0.5 * (B[0, 0] + B[1, 1]), 0.5 * (B[1, 0] - B[0, 1])
        S = np.array([[a, -b], [b, a]])
    else:                            # [[a, b], [b, -a]]
        a, b = 0.5 * (B[0, 0] - B[1, 1]), 0.5 * (B[0, 1] + B[1, 0])
        S = np.array([[a, b], [b, -a]])
    nS = np.linalg.norm(S)
    return S, (float(np.linalg.norm(B - S) / nS) if nS > 0 else float("inf"))


def rig(scene, sensor_index: int = 0) -> UnifiedCamera | TracedRig:
    """The model of a loaded scene's rig, central or not: its
    :func:`camera` (a :class:`~raycga.cameras.UnifiedCamera`) for a central
    rig, else, for raycga's ``catadioptric`` sensor without a single viewpoint
    (a displaced camera, a spherical mirror, an orthographic camera with
    ``eccentricity != 1``), its :class:`~raycga.cameras.TracedRig`
    (:func:`~raycga.cameras.traced_rig_from_sensor_params`).  Other rigs
    without a single viewpoint raise :class:`~raycga.errors.NonCentralError`."""
    try:
        return camera(scene, sensor_index)
    except NonCentralError:
        sensor = scene_sensor(scene, sensor_index)
        if sensor.class_name() != "CatadioptricCamera":
            raise
        W, H = (int(v) for v in sensor.film().size())
        return traced_rig_from_sensor_params(_sensor_params(mi.traverse(sensor)), (W, H))

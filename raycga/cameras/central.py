"""Camera models from a rig's parameters: the central-rig checks.

:func:`camera_from_sensor_params` turns the parameters of a ``catadioptric``
sensor (plain values, as read from a scene by
:func:`raycga.rendering.scene.camera`) into its :class:`UnifiedCamera`, and
:func:`camera_from_pinhole` does it for any pinhole at a conic mirror; both
raise :class:`~raycga.errors.SceneError` for a rig without a single viewpoint.
:func:`traced_rig_from_sensor_params` turns the same parameters into the
:class:`TracedRig` of any rig, central or not.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import NonCentralError, SceneError
from ..geometry.frames import as_matrix4
from ..geometry.mirror import ConicMirror, second_focus
from .traced import TracedRig
from .unified import UnifiedCamera

__all__ = ["camera_from_sensor_params", "camera_from_pinhole", "traced_rig_from_sensor_params"]


def _param(params, key, default=None):
    """``params[key]``, or ``default`` where it is missing or ``None``."""
    try:
        v = params[key]
    except (KeyError, TypeError):
        return default
    return default if v is None else v


def camera_from_sensor_params(params, resolution, *, rtol=1e-6):
    """Unified camera of a ``catadioptric`` sensor's parameters.

    Parameters
    ----------
    params : mapping
        ``eccentricity``, ``semi_latus_rectum``, ``theta_min``, ``theta_max``
        (degrees, the mirror patch; ``theta_min`` defaults to the sensor's
        :meth:`ConicMirror.default_theta_min_deg`), ``to_world`` (4x4, the
        rig's ``world_from_local``), ``width`` (orthographic
        image width, local units), ``perspective`` (bool; default False),
        ``fov`` (full horizontal field of view, degrees, of the perspective
        camera), ``camera_position`` (local; default ``F2``).
    resolution : (int, int)
        ``(W, H)`` of the film.
    rtol : float
        Relative tolerance of the central-rig tests.

    Returns
    -------
    UnifiedCamera

    Raises
    ------
    raycga.errors.SceneError
        For a rig with no single viewpoint (no unified model) or bad parameters.

    Examples
    --------
    >>> p = {"eccentricity": 1.8, "semi_latus_rectum": 1.0, "theta_min": 70.0,
    ...      "theta_max": 180.0, "to_world": np.eye(4), "perspective": True, "fov": 40.0}
    >>> cam = camera_from_sensor_params(p, (512, 512))
    >>> cam.rig, round(cam.xi, 9)
    ('hyper', 0.849056604)
    >>> p["camera_position"] = [0.0, 0.1, second_focus(1.8, 1.0)]
    >>> camera_from_sensor_params(p, (512, 512))   # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    raycga.errors.NonCentralError: the perspective camera is displaced from the mirror's second focus ...
    """
    W, H = int(resolution[0]), int(resolution[1])
    alpha = float(_param(params, "eccentricity", 1.0))
    ell = float(_param(params, "semi_latus_rectum", 1.0))
    tmin = float(_param(params, "theta_min", ConicMirror.default_theta_min_deg(alpha)))
    tmax = float(_param(params, "theta_max", 180.0))
    world_from_local = as_matrix4(_param(params, "to_world"))
    perspective = bool(_param(params, "perspective", False))
    try:
        if not perspective:
            if abs(alpha - 1.0) > 1e-7:
                raise NonCentralError(
                    f"an orthographic camera with a mirror of eccentricity {alpha:g} has no single "
                    "viewpoint (only the paraboloid, eccentricity 1, focuses parallel rays): "
                    "non-central, no unified camera model")
            width = _param(params, "width")
            if width is None:
                # the sensor's default: the patch's diameter (ConicMirror::unit_extent)
                width = 2.0 * ConicMirror(1.0, ell, tmin, tmax).unit_extent()[0]
            return UnifiedCamera.para(ell, float(width), (W, H), tmin, tmax, world_from_local)
        z2 = second_focus(alpha, ell)
        cp = _param(params, "camera_position")
        if cp is None:
            if not math.isfinite(z2) or alpha == 0.0:
                raise SceneError("the perspective catadioptric sensor has no 'camera_position'")
            cp = [0.0, 0.0, z2]
        cp = np.asarray(cp, dtype=np.float64).ravel()
        fov = _param(params, "fov")
        if fov is None:
            raise SceneError("the perspective catadioptric sensor has no 'fov' parameter")
        # the sensor's pinhole: square pixels, principal point at the centre, looking along
        # the axis towards the focus's plane z = 0 (camera frame (x, +-y, +-z))
        K_pin = UnifiedCamera._pinhole_K((W, H), None, float(fov), None)
        look = 1.0 if cp[2] < 0 else -1.0
        R_pin = np.diag([1.0, look, look])
        return camera_from_pinhole(alpha, ell, K_pin, R_pin, cp, (W, H), tmin, tmax, world_from_local,
                                   rtol=rtol)
    except SceneError:
        raise
    except ValueError as e:
        raise SceneError(f"catadioptric sensor: {e}") from e


def traced_rig_from_sensor_params(params, resolution):
    """The :class:`TracedRig` of a ``catadioptric`` sensor's parameters: any
    rig, central or not, with the sensor's cameras and defaults.

    Parameters
    ----------
    params : mapping
        As for :func:`camera_from_sensor_params`: ``eccentricity``,
        ``semi_latus_rectum``, ``theta_min``, ``theta_max``, ``to_world``
        (4x4, ``world_from_local``), ``perspective``, ``width``
        (orthographic), ``fov`` and ``camera_position`` (perspective).  A
        missing value takes the sensor's default: ``theta_min`` by
        :meth:`ConicMirror.default_theta_min_deg`, ``width`` the patch's
        diameter, ``camera_position`` the second focus, ``fov`` by
        :meth:`ConicMirror.default_fov`.
    resolution : (int, int)
        ``(W, H)`` of the film.

    Returns
    -------
    TracedRig
        The sensor's camera: orthographic looking along ``+z``, ``width``
        local units across the image; or the pinhole at ``camera_position``
        with ``f = W / 2 / tan(fov / 2)`` pixels, the principal point at the
        image centre, looking along ``+z`` below the focus's plane ``z = 0``
        and along ``-z`` above it.

    Raises
    ------
    raycga.errors.SceneError
        For parameters the sensor rejects.

    Examples
    --------
    >>> p = {"eccentricity": 1.5, "semi_latus_rectum": 1.0, "theta_min": 60.0,
    ...      "perspective": True, "fov": 60.0, "camera_position": [0.05, 0.0, -2.3]}
    >>> rig = traced_rig_from_sensor_params(p, (64, 48))
    >>> rig.look, round(float(rig.K[0, 0]), 6)
    (1, 55.425626)
    """
    W, H = int(resolution[0]), int(resolution[1])
    alpha = float(_param(params, "eccentricity", 1.0))
    ell = float(_param(params, "semi_latus_rectum", 1.0))
    try:
        mirror = ConicMirror(alpha, ell, _param(params, "theta_min"),
                             float(_param(params, "theta_max", 180.0)))
        common = {"theta_min": mirror.theta_min, "theta_max": mirror.theta_max,
                  "world_from_local": as_matrix4(_param(params, "to_world"))}
        if not bool(_param(params, "perspective", False)):
            width = float(_param(params, "width", 2.0 * mirror.unit_extent()[0]))
            return TracedRig(alpha, ell, (W, H), width=width, look=1, **common)
        cp = _param(params, "camera_position")
        if cp is None:
            z2 = second_focus(alpha, ell)
            if not math.isfinite(z2) or alpha == 0.0:
                raise SceneError("the perspective catadioptric sensor has no 'camera_position'")
            cp = [0.0, 0.0, z2]
        cp = np.asarray(cp, dtype=np.float64).ravel()
        fov = _param(params, "fov")
        fov = mirror.default_fov(cp) if fov is None else float(fov)
        return TracedRig(alpha, ell, (W, H), fov=fov, camera_position=cp,
                         look=1 if cp[2] < 0.0 else -1, **common)
    except SceneError:
        raise
    except ValueError as e:
        raise SceneError(f"catadioptric sensor: {e}") from e


def camera_from_pinhole(eccentricity, semi_latus_rectum, K_pin, R_pin, position, resolution,
                        theta_min, theta_max, world_from_local=None, *, rtol=1e-6, atol=1e-6):
    """Unified camera of a pinhole (any intrinsics, orientation and position,
    in the mirror-local frame) looking at a conic mirror of ``eccentricity``
    ``alpha`` and ``semi_latus_rectum`` ``ell`` (the plugins' parameters), or
    :class:`~raycga.errors.SceneError`.

    Central only when the pinhole is at the second focus of an ellipsoid or a
    hyperboloid (within ``rtol`` of the focal distance); its optical axis must
    lie on the mirror axis (within ``atol``; it is then snapped to it).

    Examples
    --------
    >>> R = np.diag([1.0, -1.0, -1.0])
    >>> K = [[300.0, 0.0, 100.0], [0.0, 300.0, 100.0], [0.0, 0.0, 1.0]]
    >>> cam = camera_from_pinhole(0.5, 1.0, K, R, [0, 0, second_focus(0.5, 1.0)], (200, 200),
    ...                           90.0, 180.0)
    >>> cam.rig, float(cam.K[0, 0])
    ('ellipsoidal', 180.0)
    >>> camera_from_pinhole(0.0, 1.0, K, R, [0, 0, 2.0], (200, 200), 90.0, 180.0)
    Traceback (most recent call last):
    ...
    raycga.errors.NonCentralError: a spherical mirror (eccentricity 0) has no single viewpoint: non-central, no unified camera model
    """
    alpha, ell = float(eccentricity), float(semi_latus_rectum)
    if alpha == 0.0:
        raise NonCentralError("a spherical mirror (eccentricity 0) has no single viewpoint: "
                              "non-central, no unified camera model")
    if abs(alpha - 1.0) <= 1e-7:
        raise NonCentralError("a perspective camera with a paraboloid has no single viewpoint "
                              "(the paraboloid's second focus is at infinity: use the "
                              "orthographic camera): non-central, no unified camera model")
    z2 = second_focus(alpha, ell)
    cp = np.asarray(position, dtype=np.float64).ravel()
    off = float(np.linalg.norm(cp - [0.0, 0.0, z2]))
    if off > rtol * max(abs(z2), ell):
        raise NonCentralError(
            f"the perspective camera is displaced from the mirror's second focus "
            f"(0, 0, {z2:.6g}) by {off:.3g} local units: non-central, no unified camera model")
    R_pin = np.array(R_pin, dtype=np.float64)
    if R_pin.shape != (3, 3):
        raise SceneError("R_pin must be 3x3")
    if np.max(np.abs(R_pin[2, :2])) > atol or np.max(np.abs(R_pin[:2, 2])) > atol:
        raise SceneError("the pinhole at the second focus does not look along the mirror axis: "
                         "central, but the cv2.omnidir model (camera on the mirror axis) cannot "
                         "express a tilted camera")
    U, _, Vt = np.linalg.svd(R_pin[:2, :2])
    R_pin[:2, :2] = U @ Vt
    R_pin[2, :2] = R_pin[:2, 2] = 0.0
    R_pin[2, 2] = math.copysign(1.0, R_pin[2, 2])
    try:
        return UnifiedCamera.from_pinhole(alpha, ell, K_pin, R_pin, resolution, theta_min,
                                          theta_max, world_from_local)
    except ValueError as e:
        raise SceneError(str(e)) from e

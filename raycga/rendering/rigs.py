"""Catadioptric rigs in one call: Mitsuba dicts for raycga's ``catadioptric`` sensor.

Every builder returns the dict of one ``catadioptric`` sensor (camera and
analytic mirror in one; the exact path), ready for ``mi.load_dict`` or as the
``sensor`` entry of a scene dict; :func:`shape_rig` turns such a dict into the
same rig made of Mitsuba parts (a mirror shape with a perfect ``conductor`` and
Mitsuba's own ``orthographic`` or ``perspective`` sensor; the shape path).

Central rigs (a single effective viewpoint at the mirror's focus, the local
origin):

- :func:`para`: orthographic camera + paraboloid;
- :func:`hyper`: perspective camera at the second focus of a
  hyperboloid, below the mirror, looking up (+z);
- :func:`ellipsoidal`: perspective camera at the second focus of a spheroid,
  above the mirror's bowl, looking down (-z) into it.

Non-central rigs (they render just as correctly, without a single viewpoint):
``camera_offset`` of the hyperbolic and ellipsoidal rigs (the camera displaced
from the second focus), ``camera_position`` of :func:`para` (a
perspective camera below a paraboloid), :func:`spherical` (a spherical mirror
and a perspective camera), and :func:`displaced` for any perspective rig.

Units and frames are the sensor's (see plugins/catadioptric.cpp): the mirror's
local frame has the focus at the origin and the axis +z; the surface is
``r(theta) = l / (1 - alpha cos theta)`` about the focus, ``theta`` the polar
angle from +z, and the mirror is ``theta_min <= theta <= theta_max`` (degrees);
the rig sees the directions from the focus with those polar angles (the
ellipsoidal rig: the opposite ones, ``180 - theta``).  Lengths are in the
local frame's units; ``to_world`` (rigid motion and uniform scale) places the
rig.  The mirror is fixed by two of

- ``eccentricity`` alpha,
- ``semi_latus_rectum`` l (distance from the focus to the mirror across the
  axis),
- ``focal_distance`` d, the distance between the two foci,
  ``d = 2 alpha l / |alpha^2 - 1|`` (the camera-to-viewpoint distance of the
  central rig),
- ``rim_radius``, the radius of the mirror's rim circle at ``theta_min``;

the others follow (``ValueError`` naming the parameter when no mirror fits).

Camera intrinsics: square pixels, principal point at the image centre,
``fov`` (full horizontal field of view, degrees) or ``focal_px`` (focal length
in pixels, ``fov = 2 atan(W / (2 focal_px))``); by default the mirror just
fills the image width (:meth:`raycga.geometry.ConicMirror.default_fov`).  ``resolution`` is ``N`` or
``(W, H)``.  Pixel ``(u, v)`` with ``u`` the column: ``u`` grows with local
+x; ``v`` with +y (camera looking up, the hyperbolic, parabolic and spherical
rigs) or -y (looking down, the ellipsoidal rig).
"""
from __future__ import annotations

import math
from numbers import Integral

import mitsuba as mi
import numpy as np

from ..geometry.frames import as_matrix4
from ..geometry.mirror import ConicMirror, check_number, semi_latus_rectum_from_rim, solve_mirror

__all__ = ["para", "hyper", "ellipsoidal", "spherical", "displaced", "shape_rig"]

# ---------------------------------------------------------------- checks


def _vec3(name, value):
    try:
        v = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected 3 numbers, got {value!r}") from e
    if v.size != 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected 3 finite numbers, got {value!r}")
    return v


def _resolution(resolution):
    if isinstance(resolution, (Integral, np.integer)) and not isinstance(resolution, bool):
        resolution = (int(resolution), int(resolution))
    try:
        W, H = resolution
    except (TypeError, ValueError) as e:
        raise ValueError(f"resolution: expected N or (W, H), got {resolution!r}") from e
    for v in (W, H):
        if isinstance(v, bool) or not isinstance(v, (Integral, np.integer)) or not 1 <= v <= 65536:
            raise ValueError(f"resolution: expected positive integers <= 65536, got {resolution!r}")
    return int(W), int(H)


def _mirror(alpha, ell, theta_min, theta_max) -> ConicMirror:
    """The rig's mirror, its numbers checked (``ValueError`` naming the parameter)."""
    tmin = None if theta_min is None else check_number("theta_min", theta_min)
    return ConicMirror(alpha, ell, tmin, check_number("theta_max", theta_max))


def _intrinsics(fov, focal_px, W):
    if fov is not None and focal_px is not None:
        raise ValueError("fov: give fov or focal_px, not both")
    if focal_px is not None:
        f = check_number("focal_px", focal_px, positive=True)
        return 2.0 * math.degrees(math.atan(0.5 * W / f))
    if fov is not None:
        return check_number("fov", fov, lo=0.0, hi=180.0, lo_open=True, hi_open=True)
    return None


# ---------------------------------------------------------------- the mirror


# ---------------------------------------------------------------- builders


def _transform(to_world):
    if to_world is None:
        return None
    if isinstance(to_world, (np.ndarray, list, tuple)):
        M = np.asarray(to_world, dtype=np.float64)
        if M.shape != (4, 4) or not np.all(np.isfinite(M)):
            raise ValueError("to_world: expected a 4x4 matrix of finite numbers")
        if mi.variant() is None:
            raise ValueError("to_world: set a Mitsuba variant first (mi.set_variant) to pass "
                             "a matrix")
        return mi.ScalarTransform4f(M.tolist())
    return to_world


def _film_sampler(d, W, H, spp):
    d["film"] = {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"}}
    if spp is not None:
        if isinstance(spp, bool) or not isinstance(spp, (Integral, np.integer)) or spp < 1:
            raise ValueError(f"spp: expected a positive integer, got {spp!r}")
        d["sampler"] = {"type": "stratified", "sample_count": int(spp)}
    return d


def _sensor(alpha, ell, tmin, tmax, camera, W, H, spp, to_world, **extra):
    d = {"type": "catadioptric", "eccentricity": float(alpha), "semi_latus_rectum": float(ell),
         "theta_min": float(tmin), "theta_max": float(tmax), "camera": camera}
    d.update({k: v for k, v in extra.items() if v is not None})
    tw = _transform(to_world)
    if tw is not None:
        d["to_world"] = tw
    return _film_sampler(d, W, H, spp)


def _perspective_checks(m: ConicMirror, c, fov):
    """The checks the sensor makes, in Python (clear errors before loading)."""
    if c[2] == 0.0:
        raise ValueError("camera_position: must be above or below the focus's plane z = 0 "
                         "(the camera looks along the axis towards it)")
    if not abs(float(m.side(c))) > 1e-9 * (m.ell + abs(c[2])):
        raise ValueError("camera_position: lies on the mirror's conic")
    if fov is None:
        fov = m.default_fov(c)
    return fov


def para(*, semi_latus_rectum=None, rim_radius=None, theta_min=45.0,
                      theta_max=180.0, resolution=1024, width=None, camera_position=None,
                      fov=None, focal_px=None, to_world=None, spp=None) -> dict:
    """The para-catadioptric rig: an orthographic camera looking along +z at a
    paraboloid (central).  The mirror: ``semi_latus_rectum`` or ``rim_radius``
    (the rim at ``theta_min``; default l = 1).  ``width``: of the orthographic
    image in local units (default: the rim's diameter).

    Non-central variant: ``camera_position`` (local point) puts a perspective
    camera there instead (``fov`` / ``focal_px``; default: the mirror fills
    the width).
    """
    m = _mirror(1.0, 1.0, theta_min, theta_max)
    tmin, tmax = m.theta_min, m.theta_max
    if semi_latus_rectum is not None and rim_radius is not None:
        raise ValueError("rim_radius: give semi_latus_rectum or rim_radius, not both")
    if rim_radius is not None:
        R = check_number("rim_radius", rim_radius, positive=True)
        if not math.sin(math.radians(tmin)) > 0.0:
            raise ValueError("rim_radius: the rim at theta_min = 180 is a point")
        ell = semi_latus_rectum_from_rim(1.0, R, tmin)
    else:
        ell = 1.0 if semi_latus_rectum is None else check_number("semi_latus_rectum",
                                                          semi_latus_rectum, positive=True)
    W, H = _resolution(resolution)
    if camera_position is None:
        if fov is not None or focal_px is not None:
            raise ValueError("fov: the orthographic camera has no field of view (give width, "
                             "or camera_position for a perspective camera)")
        w = None if width is None else check_number("width", width, positive=True)
        return _sensor(1.0, ell, tmin, tmax, "orthographic", W, H, spp, to_world, width=w)
    if width is not None:
        raise ValueError("width: applies to the orthographic camera only (not with "
                         "camera_position)")
    c = _vec3("camera_position", camera_position)
    fv = _intrinsics(fov, focal_px, W)
    _perspective_checks(ConicMirror(1.0, ell, tmin, tmax), c, fv)
    return _sensor(1.0, ell, tmin, tmax, "perspective", W, H, spp, to_world,
                   camera_position=c.tolist(), fov=fv)


def _focal_rig(kind, eccentricity, semi_latus_rectum, focal_distance, rim_radius, theta_min,
               theta_max, resolution, fov, focal_px, camera_offset, to_world, spp):
    a, ell, tmin = solve_mirror(kind, eccentricity=eccentricity,
                                semi_latus_rectum=semi_latus_rectum,
                                focal_distance=focal_distance, rim_radius=rim_radius,
                                theta_min=theta_min)
    m = _mirror(a, ell, tmin, theta_max)
    tmin, tmax = m.theta_min, m.theta_max
    W, H = _resolution(resolution)
    c = np.array([0.0, 0.0, m.second_focus()])
    if camera_offset is not None:
        c = c + _vec3("camera_offset", camera_offset)
    fv = _intrinsics(fov, focal_px, W)
    try:
        _perspective_checks(m, c, fv)
    except ValueError as e:
        raise ValueError(f"{e} (camera at {c.tolist()})") from e
    return _sensor(a, ell, tmin, tmax, "perspective", W, H, spp, to_world,
                   camera_position=c.tolist(), fov=fv)


def hyper(*, eccentricity=None, semi_latus_rectum=None, focal_distance=None,
                       rim_radius=None, theta_min=None, theta_max=180.0, resolution=1024,
                       fov=None, focal_px=None, camera_offset=None, to_world=None,
                       spp=None) -> dict:
    """The hyper-catadioptric rig: a perspective camera at the second focus
    (0, 0, -d) of a hyperboloid, looking up (+z) at its convex side (central:
    the viewpoint is the focus at the origin).  The mirror from two of
    ``eccentricity`` (> 1), ``semi_latus_rectum``, ``focal_distance`` d and
    ``rim_radius`` (default eccentricity 2, l = 1); the rig sees polar angles
    ``theta_min`` (default: the plugins' rule) to ``theta_max``.

    Non-central variant: ``camera_offset`` (local vector) displaces the camera
    from the second focus.
    """
    return _focal_rig("hyperboloid", eccentricity, semi_latus_rectum, focal_distance,
                      rim_radius, theta_min, theta_max, resolution, fov, focal_px,
                      camera_offset, to_world, spp)


def ellipsoidal(*, eccentricity=None, semi_latus_rectum=None, focal_distance=None,
                rim_radius=None, theta_min=90.0, theta_max=180.0, resolution=1024, fov=None,
                focal_px=None, camera_offset=None, to_world=None, spp=None) -> dict:
    """The ellipsoidal rig: a perspective camera at the second focus (0, 0, +d)
    of a spheroid, looking down (-z) into the mirror's bowl (central: the
    viewpoint is the focus at the origin; the rig sees the directions
    ``180 - theta`` for the mirror's polar angles theta, the sky above).  The
    mirror from two of ``eccentricity`` (in (0, 1)), ``semi_latus_rectum``,
    ``focal_distance`` d and ``rim_radius`` (default eccentricity 0.5, l = 1).
    ``theta_min`` defaults to 90: the bowl below the focus's plane, so that no
    reflected ray meets the mirror again (it would for theta < 180 - theta_min;
    the sensor gives those pixels zero weight).

    Non-central variant: ``camera_offset`` (local vector) displaces the camera
    from the second focus.
    """
    return _focal_rig("spheroid", eccentricity, semi_latus_rectum, focal_distance,
                      rim_radius, theta_min, theta_max, resolution, fov, focal_px,
                      camera_offset, to_world, spp)


def spherical(*, radius=1.0, camera_distance=4.0, camera_position=None, theta_min=None,
              theta_max=180.0, resolution=1024, fov=None, focal_px=None, to_world=None,
              spp=None) -> dict:
    """A spherical mirror (eccentricity 0, radius l about the local origin)
    and a perspective camera (non-central): by default on the axis at
    ``camera_distance`` below the centre, looking up (+z) at the convex cap
    theta_min..theta_max (default theta_min: the part of the cap the camera
    sees, 180 - acos(radius / camera_distance), plus a margin of 1 percent of
    the visible range; the cap's silhouette is at the tangent cone).
    ``camera_position`` (local point) instead of ``camera_distance``.
    """
    R = check_number("radius", radius, positive=True)
    if camera_position is not None:
        c = _vec3("camera_position", camera_position)
    else:
        dist = check_number("camera_distance", camera_distance, positive=True)
        if not dist > R:
            raise ValueError(f"camera_distance: must exceed the radius {R:g} (got {dist:g}): "
                             "a camera inside looks at the concave side; use camera_position")
        c = np.array([0.0, 0.0, -dist])
    if theta_min is None:
        dc = float(np.linalg.norm(c))
        if dc > R and c[0] == 0.0 and c[1] == 0.0 and c[2] < 0.0:
            vis = 180.0 - math.degrees(math.acos(R / dc))      # silhouette
            theta_min = vis + 0.01 * (180.0 - vis)
        else:
            theta_min = ConicMirror.default_theta_min_deg(0.0)
    m = _mirror(0.0, R, theta_min, theta_max)
    tmin, tmax = m.theta_min, m.theta_max
    W, H = _resolution(resolution)
    fv = _intrinsics(fov, focal_px, W)
    _perspective_checks(m, c, fv)
    return _sensor(0.0, R, tmin, tmax, "perspective", W, H, spp, to_world,
                   camera_position=c.tolist(), fov=fv)


def displaced(sensor: dict, offset) -> dict:
    """A copy of a perspective rig's sensor dict with the camera moved by
    ``offset`` (local vector): the non-central variant of a central rig.  The
    field of view is kept (fixed at the original rig's, default included)."""
    _check_sensor(sensor)
    if sensor.get("camera") != "perspective" or "camera_position" not in sensor:
        raise ValueError("sensor: displaced() needs a perspective rig with camera_position")
    out = dict(sensor)
    c = _vec3("camera_position", sensor["camera_position"])
    m = ConicMirror(float(sensor["eccentricity"]), float(sensor["semi_latus_rectum"]),
                    float(sensor["theta_min"]), float(sensor["theta_max"]))
    fov = sensor.get("fov")
    if fov is None:
        fov = m.default_fov(c)
    c2 = c + _vec3("offset", offset)
    _perspective_checks(m, c2, fov)
    out["camera_position"] = c2.tolist()
    out["fov"] = float(fov)
    return out


def _check_sensor(sensor):
    if not isinstance(sensor, dict) or sensor.get("type") != "catadioptric":
        raise ValueError("sensor: expected the dict of a 'catadioptric' sensor (from a rig "
                         "builder)")


# ---------------------------------------------------------------- shape path


def shape_rig(sensor: dict, *, material: str = "none") -> dict:
    """The rig of a ``catadioptric`` sensor dict made of Mitsuba parts:
    ``{'camera': <Mitsuba orthographic or perspective sensor>, 'mirror': <the
    paraboloid, spheroid or hyperboloid shape with a conductor BSDF>}``, with
    the same image geometry (pixel <-> camera ray) as the sensor.  Add both to
    a scene dict (the shape path: the mirror is part of the scene, and the
    reflected rays leave it with Mitsuba's ray-spawn offset).  ``material`` is
    the conductor's (default 'none': a perfect mirror).  Needs a Mitsuba
    variant (the camera's transform)."""
    _check_sensor(sensor)
    if mi.variant() is None:
        raise ValueError("sensor: set a Mitsuba variant first (mi.set_variant)")
    a = float(sensor.get("eccentricity", 1.0))
    ell = float(sensor.get("semi_latus_rectum", 1.0))
    m = ConicMirror(a, ell, sensor.get("theta_min"), float(sensor.get("theta_max", 180.0)))
    tmin, tmax = m.theta_min, m.theta_max
    camera = sensor.get("camera", "orthographic" if a == 1.0 else "perspective")
    M = as_matrix4(sensor.get("to_world"))
    s = float(np.cbrt(np.linalg.det(M[:3, :3])))
    R = M[:3, :3] / s
    film = dict(sensor["film"])
    W, H = int(film["width"]), int(film["height"])

    kind = "paraboloid" if a == 1.0 else ("spheroid" if a < 1.0 else "hyperboloid")
    mirror = {"type": kind, "semi_latus_rectum": ell, "theta_min": tmin, "theta_max": tmax,
              "to_world": mi.ScalarTransform4f(M.tolist()),
              "bsdf": {"type": "conductor", "material": material}}
    if kind != "paraboloid":
        mirror["eccentricity"] = a

    if camera == "orthographic":
        t = np.radians(np.linspace(tmin, tmax, 20001))
        rho, z = m.profile(t)
        width = float(sensor.get("width", 2.0 * rho.max()))
        z0, z1 = float(z.min()), float(z.max())
        # camera space: x, y in [-1, 1] x [-H/W, H/W] scaled by width/2; rays start
        # at z0 - l (as the sensor's), one unit after the lookat origin, and end
        # l above the mirror's top (Mitsuba's orthographic camera takes its
        # far_clip - near_clip in world units: the ray's length; past the
        # mirror the image is black, as the sensor's)
        L = np.eye(4)
        L[:3, :3] = np.column_stack([[-1.0, 0, 0], [0, -1.0, 0], [0, 0, 1.0]]) * np.array(
            [width / 2, width / 2, 1.0])
        L[:3, 3] = [0.0, 0.0, z0 - ell - 1.0]
        cam = {"type": "orthographic", "near_clip": 1.0,
               "far_clip": 1.0 + s * (z1 - z0 + 2.0 * ell),
               "to_world": mi.ScalarTransform4f((M @ L).tolist())}
    else:
        c = _vec3("camera_position", sensor["camera_position"])
        fov = sensor.get("fov")
        if fov is None:
            fov = m.default_fov(c)
        look = 1.0 if c[2] < 0.0 else -1.0
        # Mitsuba's camera frame: (left, up, forward) = columns; image u grows
        # along -left, v along -up.  Catadioptric: u along +x, v along look * y.
        F = np.column_stack([[-1.0, 0, 0], [0, -look, 0], [0, 0, look]])
        cw = M[:3, :3] @ c + M[:3, 3]
        T = np.eye(4)
        T[:3, :3] = R @ F
        T[:3, 3] = cw
        # near clip: well inside the distance to the mirror; far: the scene
        t = np.radians(np.linspace(tmin, tmax, 2001))
        rho, z = m.profile(t)
        dmin = float(np.min(np.hypot(rho - math.hypot(c[0], c[1]), z - c[2]))) * s
        cam = {"type": "perspective", "fov": float(fov), "fov_axis": "x",
               "near_clip": 1e-3 * dmin, "far_clip": 1e7 * dmin,
               "to_world": mi.ScalarTransform4f(T.tolist())}
        if m.side(c) < 0.0:
            mirror["flip_normals"] = True      # seen from inside: the conductor's side
    if "sampler" in sensor:
        cam["sampler"] = dict(sensor["sampler"])
    cam["film"] = film
    return {"camera": cam, "mirror": mirror}

"""Reading a para-catadioptric rig and its straight lines back from a Mitsuba scene.

The validator knows the scene's 3-D lines and camera from the loaded scene
itself, not from a second copy kept by hand:

- lines are the scene's emissive ``cylinder`` shapes: Mitsuba builds a
  cylinder's ``to_world`` as ``T(p0) * frame * S(radius, radius, |p1 - p0|)``
  about the local unit cylinder z in [0, 1], so its end points and radius are
  ``to_world`` applied to (0, 0, 0), (0, 0, 1) and (1, 0, 0);
- the rig is either a ``catadioptric`` sensor (camera and mirror in one) or an
  ``orthographic`` sensor looking along the axis of a ``paraboloid`` shape; the
  pixel map of the orthographic camera is read off the sensor's own rays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class SceneError(ValueError):
    """The scene is not a rig that raycga can validate (the message says why)."""


@dataclass(frozen=True)
class Line:
    """A straight line of the scene: an emissive cylinder from p0 to p1."""

    name: str
    p0: np.ndarray
    p1: np.ndarray
    radius: float


def _matrix(t) -> np.ndarray:
    return np.array(t.matrix, dtype=np.float64).reshape(4, 4)


def lines(scene) -> list[Line]:
    """The emissive cylinders of a loaded Mitsuba scene, in world space."""
    import mitsuba as mi

    out = []
    for i, shape in enumerate(scene.shapes()):
        if shape.class_name() != "Cylinder" or shape.emitter() is None:
            continue
        M = _matrix(mi.traverse(shape)["to_world"])
        p0 = M[:3, 3].copy()
        p1 = M[:3, 2] + M[:3, 3]
        radius = float(np.linalg.norm(M[:3, 0]))
        out.append(Line(shape.id() or f"cylinder_{i}", p0, p1, radius))
    return out


def _param(params, key, default=None):
    return float(params[key]) if key in params.keys() else default


def _find_mirror(scene):
    import mitsuba as mi

    mirrors = [s for s in scene.shapes() if s.class_name() == "Paraboloid"]
    if not mirrors:
        return None
    if len(mirrors) > 1:
        raise SceneError("the scene has more than one paraboloid mirror; which one the camera "
                         "looks at is ambiguous")
    return mirrors[0], mi.traverse(mirrors[0])


def camera(scene, sensor_index: int = 0):
    """The :class:`~raycga.catadioptric.ParaCatadioptricCamera` of a loaded scene.

    Raises :class:`SceneError` when the scene is not a para-catadioptric rig.
    """
    import mitsuba as mi

    from .catadioptric import ParaCatadioptricCamera

    sensors = scene.sensors()
    if not sensors:
        raise SceneError("the scene has no sensor")
    sensor = sensors[sensor_index]
    film = sensor.film()
    W, H = (int(v) for v in film.size())
    if tuple(int(v) for v in film.crop_size()) != (W, H):
        raise SceneError("the film has a crop window; validate the full film")
    params = mi.traverse(sensor)
    kind = sensor.class_name()

    if kind == "CatadioptricCamera":
        alpha = _param(params, "eccentricity")
        if abs(alpha - 1.0) > 1e-7:
            raise SceneError(f"the catadioptric sensor's mirror has eccentricity {alpha:g}; "
                             "the line-image validator handles the paraboloid (1) only")
        to_world = _matrix(params["to_world"])
        ell = _param(params, "semi_latus_rectum")
        width = _param(params, "width")
        s = W / width
        A = np.array([[s, 0.0, W / 2.0], [0.0, s, H / 2.0]])
        return ParaCatadioptricCamera(ell=ell, theta_min=_param(params, "theta_min"),
                                      theta_max=_param(params, "theta_max"),
                                      to_local=np.linalg.inv(to_world), A=A, resolution=(W, H))

    if kind != "OrthographicCamera":
        raise SceneError(f"sensor '{kind}' is not a para-catadioptric camera: use a "
                         "'catadioptric' sensor or an 'orthographic' one with a 'paraboloid' mirror")
    found = _find_mirror(scene)
    if found is None:
        raise SceneError("an orthographic sensor but no 'paraboloid' mirror in the scene")
    mirror, mparams = found
    to_local = np.linalg.inv(_matrix(mparams["to_world"]))

    # The orthographic camera's pixel map, read off its own rays (film corners).
    corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]
    local, dirs = [], []
    for c in corners:
        ray, _ = sensor.sample_ray(0.0, 0.5, mi.ScalarPoint2f(c), mi.ScalarPoint2f(0.5, 0.5))
        o = np.array(ray.o, dtype=np.float64).ravel()
        d = np.array(ray.d, dtype=np.float64).ravel()
        local.append((to_local @ np.append(o, 1.0))[:3])
        dirs.append(to_local[:3, :3] @ d)
    dl = dirs[0] / np.linalg.norm(dirs[0])
    if dl[2] < 1.0 - 1e-5:
        raise SceneError("the orthographic camera does not look along the mirror's axis "
                         f"(its direction in the mirror frame is {np.round(dl, 6).tolist()}, "
                         "not +z)")
    L00, L10, L01 = (v[:2] for v in local)
    # local(px, py) = L00 + (px/W) (L10 - L00) + (py/H) (L01 - L00); invert it.
    B = np.column_stack([(L10 - L00) / W, (L01 - L00) / H])
    Binv = np.linalg.inv(B)
    A = np.column_stack([Binv, -Binv @ L00])
    return ParaCatadioptricCamera(ell=_param(mparams, "semi_latus_rectum"),
                                  theta_min=_param(mparams, "theta_min"),
                                  theta_max=_param(mparams, "theta_max"),
                                  to_local=to_local, A=A, resolution=(W, H))

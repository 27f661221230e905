"""The Python conventions of the camera classes: every projection and
back-projection broadcasts like numpy (``(..., 3) -> (..., 2)`` and back), and
the constructors take the plugins' parameter names (``eccentricity``,
``semi_latus_rectum``)."""
from __future__ import annotations

import inspect

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.cameras import (TracedRig, UnifiedCamera, camera_from_pinhole, opencv_project,
                            to_opencv)
from raycga.geometry import second_focus

W, H = 64, 48
SHAPES = [(), (7,), (2, 5)]


def pose(seed):
    rng = np.random.default_rng(seed)
    M = np.eye(4)
    M[:3, :3] = 1.7 * Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    M[:3, 3] = rng.normal(size=3)
    return M


def unified_cameras():
    M = pose(1)
    return [UnifiedCamera.para(1.0, 4.0, (W, H), theta_min=30.0, world_from_local=M),
            UnifiedCamera.hyper(1.5, 1.0, (W, H), f=60.0, theta_min=60.0, world_from_local=M),
            UnifiedCamera.ellipsoidal(0.5, 1.0, (W, H), f=60.0, world_from_local=M),
            UnifiedCamera(np.array([[40.0, 0, 32], [0, -40.0, 24], [0, 0, 1]]), 0.8,
                          resolution=(W, H))]                  # no mirror surface


def traced_rigs():
    M = pose(2)
    return [TracedRig(1.0, 1.0, (W, H), width=4.0, theta_min=30.0, world_from_local=M),
            TracedRig(1.5, 1.0, (W, H), f=60.0, theta_min=60.0, world_from_local=M),
            TracedRig(0.5, 1.0, (W, H), f=60.0, world_from_local=M),
            TracedRig(0.0, 1.0, (W, H), f=40.0, camera_position=[0.1, 0.0, -4.0], look=1,
                      theta_min=100.0)]


def inputs(shape, seed=0):
    rng = np.random.default_rng(seed)
    P = rng.normal(size=shape + (3,)) * 3.0
    px = rng.uniform([0.0, 0.0], [W, H], size=shape + (2,))
    return P, P / np.linalg.norm(P, axis=-1, keepdims=True), px


def unified_methods(cam):
    """name -> (function of (P, u, px), shapes of its outputs given the batch shape)."""
    return {
        "project": (lambda P, u, px: cam.project(P), ((2,), ())),
        "direction_to_pixel": (lambda P, u, px: cam.direction_to_pixel(u), (2,)),
        "pixel_to_direction": (lambda P, u, px: cam.pixel_to_direction(px), (3,)),
        "pixel_to_ray": (lambda P, u, px: cam.pixel_to_ray(px, return_mask=True),
                         ((3,), (3,), ())),
        "local_rays": (lambda P, u, px: cam.local_rays(px), ((3,), (3,), ())),
        "direction_jacobian": (lambda P, u, px: cam.direction_jacobian(px), (3, 2)),
        "solid_angle": (lambda P, u, px: cam.solid_angle(px), ()),
        "scale_at_pixel": (lambda P, u, px: cam.scale_at_pixel(px), ()),
        "pixel_derivative": (lambda P, u, px: cam.pixel_derivative(u, u[..., ::-1]), (2,)),
        "in_view_direction": (lambda P, u, px: cam.in_view_direction(u), ()),
        "mirror_distance": (lambda P, u, px: cam.mirror_distance(u), ()),
        "mirror_point": (lambda P, u, px: cam.mirror_point(u), (3,)),
        "depth_ok": (lambda P, u, px: cam.depth_ok(u, np.linalg.norm(P, axis=-1)), ()),
        "in_image": (lambda P, u, px: cam.in_image(px), ()),
        "points_to_local": (lambda P, u, px: cam.points_to_local(P), (3,)),
        "points_to_world": (lambda P, u, px: cam.points_to_world(P), (3,)),
        "directions_to_world": (lambda P, u, px: cam.directions_to_world(u), (3,)),
        "opencv_project": (lambda P, u, px: opencv_project(P, to_opencv(cam)), (2,)),
    }


def traced_methods(rig):
    return {
        "camera_rays": (lambda P, u, px: rig.camera_rays(px), ((3,), (3,))),
        "pinhole_pixel": (lambda P, u, px: rig.pinhole_pixel(P), (2,)),
        "trace": (lambda P, u, px: rig.trace(px), ((3,), (3,), ())),
        "local_rays": (lambda P, u, px: rig.local_rays(px), ((3,), (3,), ())),
        "ray_footprint": (lambda P, u, px: rig.ray_footprint(px), ((), ())),
        "in_patch": (lambda P, u, px: rig.in_patch(u), ()),
        "in_image": (lambda P, u, px: rig.in_image(px), ()),
    }


def check_broadcasting(fn, core):
    """``fn`` on inputs of every batch shape gives outputs of that batch shape
    (and ``core`` trailing dimensions), equal to the rows of the flat call."""
    P, u, px = inputs((2, 5), seed=3)
    flat = fn(P.reshape(-1, 3), u.reshape(-1, 3), px.reshape(-1, 2))
    for shape in SHAPES:
        n = int(np.prod(shape, dtype=int))
        args = tuple(a.reshape(-1, a.shape[-1])[:n].reshape(shape + a.shape[-1:])
                     for a in (P, u, px))
        out = fn(*args)
        many = isinstance(out, tuple)
        outs, cores, flats = (out, core, flat) if many else ((out,), (core,), (flat,))
        assert len(outs) == len(cores)
        for o, c, f in zip(outs, cores, flats):
            o = np.asarray(o)
            assert o.shape == shape + tuple(c), (shape, o.shape)
            f = np.asarray(f)[:n]
            if f.dtype == bool:
                np.testing.assert_array_equal(o.reshape((n,) + tuple(c)), f)
            else:         # a different batch may round differently in the last bit (BLAS)
                np.testing.assert_allclose(o.reshape((n,) + tuple(c)), f, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("k", range(4))
def test_unified_camera_broadcasts(k):
    cam = unified_cameras()[k]
    for name, (fn, core) in unified_methods(cam).items():
        try:
            check_broadcasting(fn, core)
        except AssertionError as e:
            raise AssertionError(f"{cam.rig or 'plain'}.{name}: {e}") from e


@pytest.mark.parametrize("k", range(4))
def test_traced_rig_broadcasts(k):
    rig = traced_rigs()[k]
    for name, (fn, core) in traced_methods(rig).items():
        try:
            check_broadcasting(fn, core)
        except AssertionError as e:
            raise AssertionError(f"TracedRig {k}.{name}: {e}") from e


def test_project_of_one_point_and_bad_shapes():
    cam = unified_cameras()[0]
    P = cam.points_to_world(np.array([1.0, 0.5, -2.0]))
    px, vis = cam.project(P)
    assert px.shape == (2,) and np.ndim(vis) == 0 and bool(vis)
    o, d, m = cam.pixel_to_ray(px, return_mask=True)
    assert o.shape == d.shape == (3,) and bool(m)
    np.testing.assert_allclose(np.cross(P - cam.points_to_world(np.zeros(3)), d), 0.0,
                               atol=1e-9)
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        cam.project([1.0, 2.0])
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        cam.pixel_to_ray([1.0, 2.0, 3.0])


def same_camera(a, b):
    import dataclasses

    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name))
               for f in dataclasses.fields(UnifiedCamera))


def test_constructors_take_the_plugins_parameter_names():
    """``eccentricity`` and ``semi_latus_rectum``, as the Mitsuba plugins call
    them (``ell`` and ``alpha`` stay the attributes' short names)."""
    tw = pose(4)
    kw = dict(resolution=(W, H), world_from_local=tw)
    para = UnifiedCamera.para(semi_latus_rectum=0.8, width=3.0, theta_min=40.0, **kw)
    hyper = UnifiedCamera.hyper(eccentricity=1.6, semi_latus_rectum=0.8, fov=60.0,
                                theta_min=60.0, **kw)
    ell = UnifiedCamera.ellipsoidal(eccentricity=0.6, semi_latus_rectum=0.8, f=50.0, **kw)
    A = [[20.0, 0.0, 32.0], [0.0, 20.0, 24.0]]
    plane = UnifiedCamera.para_from_plane_map(semi_latus_rectum=0.8, pixel_from_plane=A,
                                              resolution=(W, H))
    K_pin = np.array([[50.0, 0.0, 32.0], [0.0, 50.0, 24.0], [0.0, 0.0, 1.0]])
    pin = UnifiedCamera.from_pinhole(eccentricity=1.6, semi_latus_rectum=0.8, K_pin=K_pin,
                                     R_pin=np.eye(3), resolution=(W, H), theta_min=60.0)
    cfp = camera_from_pinhole(eccentricity=0.6, semi_latus_rectum=0.8, K_pin=K_pin,
                              R_pin=np.diag([1.0, -1.0, -1.0]),
                              position=[0.0, 0.0, second_focus(0.6, 0.8)], resolution=(W, H),
                              theta_min=90.0, theta_max=180.0, world_from_local=tw)
    for cam, a in ((para, 1.0), (hyper, 1.6), (ell, 0.6), (plane, 1.0), (pin, 1.6), (cfp, 0.6)):
        assert cam.eccentricity == cam.alpha == a and cam.semi_latus_rectum == cam.ell == 0.8
    np.testing.assert_allclose(cfp.K, ell.K, rtol=1e-14)
    same = UnifiedCamera(ell.K, ell.xi, ell.cam_from_local, ell.local_from_world, (W, H),
                         ell.theta_min, ell.theta_max, eccentricity=0.6, semi_latus_rectum=0.8,
                         mirror_side=-1, rig="ellipsoidal")
    assert same_camera(same, ell)
    # the old keyword names are gone (positional calls are unchanged)
    for fn, old in ((UnifiedCamera.para, "ell"), (UnifiedCamera.hyper, "alpha"),
                    (UnifiedCamera.ellipsoidal, "alpha"), (UnifiedCamera.from_pinhole, "alpha"),
                    (UnifiedCamera.para_from_plane_map, "A"), (camera_from_pinhole, "ell")):
        params = inspect.signature(fn).parameters
        assert old not in params, (fn.__name__, old)
        assert "semi_latus_rectum" in params, fn.__name__
    assert "alpha" not in inspect.signature(UnifiedCamera).parameters
    with pytest.raises(TypeError):
        UnifiedCamera.para(ell=1.0, width=4.0, resolution=(W, H))
    assert same_camera(UnifiedCamera.para(0.8, 3.0, (W, H), 40.0, 180.0, tw), para)


def test_project_broadcasts_like_numpy():
    """raycga.cameras.project: points (..., 3) give pixels (..., K, 2) and the
    rest alike, each the same as the flat call."""
    from raycga.cameras import project

    rig = TracedRig(0.0, 1.0, (64, 64), f=40.0, camera_position=[0.0, 0.0, -4.0], look=1,
                    theta_min=100.0)
    rng = np.random.default_rng(5)
    P = rng.normal(size=(2, 5, 3)) * 3.0 + [0.0, 0.0, -1.0]
    flat = project(rig, P.reshape(-1, 3), max_solutions=2)
    full = project(rig, P, max_solutions=2)
    assert full.pixels.shape == (2, 5, 2, 2) and full.count.shape == (2, 5)
    assert full.mirror_points.shape == (2, 5, 2, 3) and full.visible.shape == (2, 5, 2)
    np.testing.assert_array_equal(full.pixels.reshape(-1, 2, 2), flat.pixels)
    np.testing.assert_array_equal(full.visible.reshape(-1, 2), flat.visible)
    one = project(rig, P[0, 0], max_solutions=2)
    assert one.pixels.shape == (2, 2) and one.count.shape == ()
    np.testing.assert_array_equal(one.pixels, flat.pixels[0])
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        project(rig, np.zeros((4, 2)))

"""Tests of the exact forward projection (raycga.cameras.projection).

Every rig is held to its own ray trace (:meth:`TracedRig.local_rays`, float64):
a point on the reflected ray of a pixel must project back to that pixel, and
every solution must obey the law of reflection, checked here from the quadric's
implicit gradient and the camera ray of the returned pixel (not the module's
formulas).  The central rigs are held to the unified model as well.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.cameras import (Projection, TracedRig, UnifiedCamera, project,
                            traced_rig_from_sensor_params)
from raycga.errors import SceneError
from raycga.geometry import ConicMirror, second_focus

W, H = 640, 480


def random_to_world(rng):
    """A seeded random similarity: rotation, translation, scale in [0.1, 10]."""
    M = np.eye(4)
    M[:3, :3] = float(np.exp(rng.uniform(np.log(0.1), np.log(10.0)))) * \
        Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    M[:3, 3] = rng.uniform(-3.0, 3.0, 3)
    return M


def limit_deg(alpha):
    return math.degrees(ConicMirror.theta_limit(alpha))


def perspective(alpha, ell, c, tmin, tmax, rng):
    """A pinhole rig at local ``c`` whose image the mirror just fills."""
    fov = ConicMirror(alpha, ell, tmin, tmax).default_fov(c)
    return TracedRig(alpha, ell, (W, H), fov=fov, camera_position=c, look=1 if c[2] < 0 else -1,
                     theta_min=tmin, theta_max=tmax, world_from_local=random_to_world(rng))


def orthographic(alpha, ell, tmin, tmax, rng):
    width = 2.0 * ConicMirror(alpha, ell, tmin, tmax).unit_extent()[0] * rng.uniform(1.0, 1.3)
    return TracedRig(alpha, ell, (W, H), width=width, look=1, theta_min=tmin, theta_max=tmax,
                     world_from_local=random_to_world(rng))


def rigs(seed, theta_max=180.0):
    """``(name, TracedRig)``: every kind of rig, seeded random parameters."""
    rng = np.random.default_rng(seed)
    ell = float(rng.uniform(0.5, 2.0))
    dist = float(rng.uniform(2.5, 5.0)) * ell
    vis = 180.0 - math.degrees(math.acos(ell / dist))          # the sphere's silhouette
    yield "sphere on axis", perspective(0.0, ell, [0.0, 0.0, -dist], vis + 0.01 * (180 - vis),
                                        theta_max, rng)
    c = np.array([*rng.uniform(-0.5, 0.5, 2), -rng.uniform(2.5, 5.0)]) * ell
    yield "sphere off axis", perspective(0.0, ell, c, float(rng.uniform(100.0, 120.0)),
                                         theta_max, rng)
    for a in (0.5, 1.5, 1.0):
        tmin = max(limit_deg(a) + float(rng.uniform(5.0, 20.0)), float(rng.uniform(30.0, 70.0)))
        yield f"orthographic alpha={a}", orthographic(a, ell, tmin, theta_max, rng)
    a = float(rng.uniform(1.2, 3.0))
    z2 = second_focus(a, ell)
    c = np.array([0.0, 0.0, z2]) + rng.uniform(-0.15, 0.15, 3) * abs(z2)
    yield "hyperboloid, displaced", perspective(a, ell, c, limit_deg(a) + float(rng.uniform(5, 20)),
                                               theta_max, rng)
    a = float(rng.uniform(0.3, 0.8))
    z2 = second_focus(a, ell)
    c = np.array([0.0, 0.0, z2]) + rng.uniform(-0.1, 0.1, 3) * abs(z2)
    yield "ellipsoid, displaced", perspective(a, ell, c, float(rng.uniform(90.0, 110.0)),
                                             theta_max, rng)


def traced_points(rig, rng, n, ts):
    """Pixels seen by the rig and world points at distances ``ts`` (times ell)
    along their reflected rays: ``(pixels, points)`` of shapes (M, 2), (M, len(ts), 3)."""
    px = rng.uniform([0.0, 0.0], [W, H], size=(n, 2))
    o, d, ok = rig.local_rays(px)
    X = o[ok, None, :] + rig.ell * np.asarray(ts)[None, :, None] * d[ok, None, :]
    return px[ok], rig.points_to_world(X)


def check_reflection(rig, pr, points_world, tol=1e-9):
    """Every valid solution obeys the law of reflection, from first principles:
    the mirror point is on the quadric and on the camera ray of its pixel, the
    normal is the quadric's gradient, the angles of incidence and reflection are
    equal, incident ray, normal and reflected ray coplanar, and the point is on
    the reflecting side (measured: angles and coplanarity to 2e-12; asserted
    ``tol``).  Returns the number of solutions checked."""
    v = pr.valid
    p = pr.mirror_points[v]
    X = rig.points_to_local(np.repeat(points_world[:, None], v.shape[1], axis=1)[v])
    a, ell = rig.alpha, rig.ell
    r = np.linalg.norm(p, axis=-1)
    scale = np.maximum(ell, r)
    assert np.all(np.abs(r - ell - a * p[:, 2]) <= 1e-12 * scale)
    assert np.all(ell + a * p[:, 2] > 0)
    o, i = rig.camera_rays(pr.pixels[v])
    assert np.all(np.linalg.norm(np.cross(p - o, i), axis=-1) <= 1e-9 * scale)
    if not rig.orthographic:
        assert np.all(np.sum((p - o) * i, axis=-1) > 0)
    n = np.c_[p[:, 0], p[:, 1], (1 - a * a) * p[:, 2] - a * ell]
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    e = (X - p) / np.linalg.norm(X - p, axis=-1, keepdims=True)
    assert np.all(np.abs(np.sum(i * n, -1) + np.sum(e * n, -1)) <= tol)     # equal angles
    assert np.all(np.abs(np.linalg.det(np.stack([i, n, e], axis=-1))) <= tol)  # coplanar
    assert np.all(np.sum(i * n, -1) * np.sum(e * n, -1) < 0)                 # reflected
    return int(v.sum())


# ---------------------------------------------------------------- back to the traced pixel

@pytest.mark.parametrize("seed", [0, 1])
def test_points_on_traced_rays_project_to_their_pixel(seed):
    """A point at distance 0.02 to 200 ell along the reflected ray of a pixel
    has a visible solution at that pixel.  Measured (seeds 0..5, 640 x 480):
    at most 6e-12 px (the displaced ellipsoid; the others 2e-12 px); asserted
    1e-6 px."""
    rng = np.random.default_rng(seed)
    ts = (0.02, 0.5, 5.0, 200.0)
    for name, rig in rigs(seed):
        px, X = traced_points(rig, rng, 100, ts)
        assert len(px) > 30, name
        pr = project(rig, X.reshape(-1, 3))
        err = np.linalg.norm(pr.pixels - np.repeat(px, len(ts), axis=0)[:, None], axis=-1)
        err = np.where(pr.visible, err, np.inf).min(axis=1)
        assert err.max() <= 1e-6, (name, float(err.max()))
        check_reflection(rig, pr, X.reshape(-1, 3))


def test_solutions_of_random_points_reflect():
    """Random points around the mirror: every valid solution obeys the law of
    reflection, visible ones are in the patch and the image, and on the
    closed mirrors (spheres, ellipsoids) points have more than one solution
    (the others seen from inside the mirror)."""
    rng = np.random.default_rng(5)
    many = {}
    for name, rig in rigs(5):
        X = rng.normal(size=(200, 3)) * rng.uniform(0.2, 5.0, size=(200, 1)) * rig.ell
        pr = project(rig, rig.points_to_world(X))
        assert check_reflection(rig, pr, rig.points_to_world(X)) > 80, name
        vis = pr.visible
        assert np.all(rig.in_patch(pr.mirror_points[vis])) and np.all(rig.in_image(pr.pixels[vis]))
        np.testing.assert_array_equal(pr.count, pr.valid.sum(axis=1))
        many[name] = float(np.mean(pr.count > 1))
    # measured: spheres and the orthographic ellipsoid 0.86-0.88 (up to 3 solutions),
    # the displaced ellipsoid 0.1, the displaced hyperboloid and orthographic alpha >= 1 none
    for name in ("sphere on axis", "sphere off axis", "orthographic alpha=0.5",
                 "ellipsoid, displaced"):
        assert many[name] > 0.02, many


def test_a_concave_mirror_reflects_a_point_twice():
    """Inside an ellipsoid seen from near its second focus, a point has two
    reflection points: on its way to the first focus and after it (valid
    counts of 2, both pixels tracing back to the point).  The reflected rays
    of almost all of these pixels meet the patch again beyond the point, so
    the ``catadioptric`` sensor (and TracedRig.trace) give them no ray:
    ``visible`` says so, as the sensor renders."""
    rng = np.random.default_rng(9)
    z2 = second_focus(0.5, 1.0)
    rig = TracedRig(0.5, 1.0, (W, H), fov=100.0, camera_position=[0.1, -0.05, z2 + 0.1],
                    theta_min=40.0, world_from_local=random_to_world(rng))
    X = rng.uniform(-1.0, 1.0, size=(300, 3)) * [1.0, 1.0, 1.4] + [0.0, 0.0, 0.5]
    Xw = rig.points_to_world(X)
    pr = project(rig, Xw)
    twice = pr.valid.sum(axis=1) == 2
    assert twice.mean() > 0.05
    check_reflection(rig, pr, Xw)
    for k in range(2):
        p, refl, mask = rig.trace(pr.pixels[twice, k])
        np.testing.assert_allclose(p, pr.mirror_points[twice, k], atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(np.cross(X[twice] - p, refl), axis=-1), 0.0,
                                   atol=1e-9)
        # visible exactly where the traced pixel has a ray
        np.testing.assert_array_equal(pr.visible[twice, k], mask & rig.in_image(pr.pixels[twice, k]))


# ---------------------------------------------------------------- points that are not seen

@pytest.mark.parametrize("seed", [2, 3])
def test_points_behind_the_mirror_or_off_the_patch_are_not_seen(seed):
    """Points inside the mirror's body (beyond the mirror along the camera ray;
    for the ellipsoid seen from inside, outside it) have no visible solution;
    nor, for a camera outside (a convex mirror shows a point at most once),
    have points on the reflected rays of the sheet's hole at the bottom of the
    patch (where the camera ray meets the sheet first)."""
    rng = np.random.default_rng(seed)
    for name, rig in rigs(seed, theta_max=float(rng.uniform(150.0, 172.0))):
        m = ConicMirror(rig.alpha, rig.ell, rig.theta_min, rig.theta_max)
        px = rng.uniform([0.0, 0.0], [W, H], size=(150, 2))
        p, _, mask = rig.trace(px)
        d = rig.camera_rays(px)[1]
        inside = bool(not rig.orthographic and m.side(rig.camera_position) < 0)
        X = p + rig.ell * rng.uniform(1e-3, 0.3, size=len(px))[:, None] * d
        hidden = [X[mask & ((m.side(X) > 0) if inside else (m.side(X) < 0))]]
        assert len(hidden[0]) > 20, name
        if not inside:
            th = np.radians(rng.uniform(rig.theta_max + 0.5, 179.5, 100))
            ph = rng.uniform(0.0, 2.0 * np.pi, 100)
            q = m.point(np.c_[np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
            p, refl, _ = rig.trace(rig.pinhole_pixel(q))
            first = np.linalg.norm(p - q, axis=-1) <= 1e-9 * rig.ell
            assert first.sum() > 20, name
            t = rig.ell * rng.uniform(0.05, 20.0, (first.sum(), 1))
            hidden.append(q[first] + t * refl[first])
        Xw = rig.points_to_world(np.concatenate(hidden))
        pr = project(rig, Xw)
        assert not pr.visible.any(), name
        check_reflection(rig, pr, Xw)


# ---------------------------------------------------------------- the central rigs

def central_rigs(seed):
    """``(UnifiedCamera, TracedRig)`` of the same central rig: the hyperbolic
    and ellipsoidal rigs (camera at the second focus) and the para-catadioptric."""
    rng = np.random.default_rng(seed)
    ell = float(rng.uniform(0.3, 3.0))
    tw = random_to_world(rng)
    a = float(rng.uniform(1.2, 3.0))
    tmin = limit_deg(a) + float(rng.uniform(5.0, 20.0))
    fov = ConicMirror(a, ell, tmin).default_fov([0.0, 0.0, second_focus(a, ell)])
    yield (UnifiedCamera.hyper(a, ell, (W, H), fov=fov, theta_min=tmin, world_from_local=tw),
           TracedRig(a, ell, (W, H), fov=fov, theta_min=tmin, world_from_local=tw))
    a = float(rng.uniform(0.3, 0.8))
    tmin = float(rng.uniform(90.0, 110.0))
    fov = ConicMirror(a, ell, tmin).default_fov([0.0, 0.0, second_focus(a, ell)])
    yield (UnifiedCamera.ellipsoidal(a, ell, (W, H), fov=fov, theta_min=tmin, world_from_local=tw),
           TracedRig(a, ell, (W, H), fov=fov, theta_min=tmin, world_from_local=tw))
    tmin = float(rng.uniform(30.0, 60.0))
    width = 2.0 * ConicMirror(1.0, ell, tmin).unit_extent()[0]
    yield (UnifiedCamera.para(ell, width, (W, H), tmin, world_from_local=tw),
           TracedRig(1.0, ell, (W, H), width=width, theta_min=tmin, world_from_local=tw))


@pytest.mark.parametrize("seed", [0, 1])
def test_central_rigs_match_the_unified_model(seed):
    """Points the unified model sees (beyond the mirror, or beyond the focus for
    the ellipsoid): the traced rig sees them at the unified model's pixel
    (measured, seeds 0..5: 8e-13 px; asserted 1e-7 px) and mirror point, and
    a convex rig nowhere else."""
    rng = np.random.default_rng(seed)
    for cam, rig in central_rigs(seed):
        px = rng.uniform([0.0, 0.0], [W, H], size=(400, 2))
        o, d, ok = cam.pixel_to_ray(px, return_mask=True)
        f1 = cam.points_to_world(np.zeros(3))
        start = np.linalg.norm(o - f1, axis=1) if cam.mirror_side > 0 else 0.0
        X = f1 + (start + rng.uniform(0.05, 20.0, len(px)) * cam.ell / cam.local_scale)[:, None] * d
        ref = project(cam, X)
        assert ref.visible[ok, 0].mean() > 0.95, cam.rig
        pr = project(rig, X)
        seen = ref.visible[:, 0]
        err = np.linalg.norm(pr.pixels - ref.pixels[:, :1], axis=-1)
        hit = np.where(pr.visible, err, np.inf).argmin(axis=1)
        err = np.take_along_axis(err, hit[:, None], axis=1)[:, 0]
        assert err[seen].max() <= 1e-7, (cam.rig, float(err[seen].max()))
        mp = np.take_along_axis(pr.mirror_points, hit[:, None, None], axis=1)[:, 0]
        np.testing.assert_allclose(mp[seen], ref.mirror_points[seen, 0], atol=1e-9 * cam.ell)
        if cam.mirror_side > 0:
            np.testing.assert_array_equal(pr.visible.sum(axis=1), seen.astype(int))


def test_project_delegates_to_the_unified_model():
    cam = UnifiedCamera.para(1.0, 4.0, (100, 100), theta_min=30.0)
    X = np.array([[0.0, 0.0, -3.0], [0.0, 0.0, -0.2], [1.0, 2.0, 0.5]])
    px, vis = cam.project(X)
    pr = project(cam, X, max_solutions=2)
    assert isinstance(pr, Projection) and pr.pixels.shape == (3, 2, 2)
    np.testing.assert_array_equal(pr.visible[:, 0], vis)
    np.testing.assert_array_equal(pr.valid[:, 0], [True, False, True])   # the second is inside
    np.testing.assert_array_equal(pr.pixels[pr.valid[:, 0], 0], px[pr.valid[:, 0]])
    assert not pr.valid[:, 1].any() and np.isnan(pr.pixels[:, 1]).all()
    np.testing.assert_array_equal(pr.count, [1, 0, 1])


# ---------------------------------------------------------------- the record

def test_record_layout_and_special_points():
    """Slots: valid first, visible first among them, NaN after; ``max_solutions``
    cuts the slots (not the count); a point on the symmetry axis gets the
    solutions in one plane through it."""
    rig = TracedRig(0.0, 1.0, (64, 64), f=40.0, camera_position=[0.0, 0.0, -4.0], look=1,
                    theta_min=100.0)
    X = np.array([[3.0, 0.0, -1.0], [0.0, 0.0, -2.0], [0.0, 0.0, 3.0], [0.0, 0.0, -1.0]])
    pr = project(rig, X)
    assert pr.pixels.shape == (4, 2, 2) and pr.mirror_points.shape == (4, 2, 3)
    # the last one is on the mirror: seen only through the top, from inside
    np.testing.assert_array_equal(pr.count, [2, 2, 2, 1])
    np.testing.assert_array_equal(pr.visible, [[True, False], [True, False], [False, False],
                                               [False, False]])
    np.testing.assert_allclose(pr.pixels[1, 0], [32.0, 32.0], atol=1e-12)   # the vertex
    np.testing.assert_allclose(pr.mirror_points[1], [[0, 0, -1.0], [0, 0, 1.0]], atol=1e-12)
    np.testing.assert_allclose(pr.mirror_points[3], [[0, 0, 1.0], [np.nan] * 3], atol=1e-12)
    check_reflection(rig, pr, X)
    one = project(rig, X, max_solutions=1)
    assert one.pixels.shape == (4, 1, 2)
    np.testing.assert_array_equal(one.count, pr.count)
    np.testing.assert_array_equal(one.pixels[:, 0], pr.pixels[:, 0])
    with pytest.raises(ValueError, match="max_solutions"):
        project(rig, X, max_solutions=0)
    with pytest.raises(TypeError, match="TracedRig or a UnifiedCamera"):
        project(object(), X)


# ---------------------------------------------------------------- the sensor's rig

def test_traced_rig_from_sensor_params():
    """The sensor's cameras and defaults: the pinhole's focal length from fov,
    looking towards the focus's plane; the orthographic camera looking up."""
    tw = random_to_world(np.random.default_rng(4))
    base = {"semi_latus_rectum": 0.8, "to_world": tw}
    c = [0.05, -0.02, second_focus(0.5, 0.8) + 0.1]
    rig = traced_rig_from_sensor_params({**base, "eccentricity": 0.5, "theta_min": 95.0,
                                         "perspective": True, "fov": 70.0,
                                         "camera_position": c}, (W, H))
    ref = TracedRig(0.5, 0.8, (W, H), f=W / 2 / math.tan(math.radians(35.0)), camera_position=c,
                    look=-1, theta_min=95.0, world_from_local=tw)
    px = np.random.default_rng(1).uniform([0, 0], [W, H], size=(200, 2))
    for got, want in zip(rig.local_rays(px), ref.local_rays(px)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(rig.world_from_local, tw, rtol=1e-13, atol=1e-13)
    # defaults: theta_min and fov as the sensor, camera at the second focus
    rig = traced_rig_from_sensor_params({**base, "eccentricity": 2.0, "perspective": True},
                                        (W, H))
    m = ConicMirror(2.0, 0.8)
    assert (rig.theta_min, rig.theta_max, rig.look) == (m.theta_min, 180.0, 1)
    np.testing.assert_array_equal(rig.camera_position, [0.0, 0.0, second_focus(2.0, 0.8)])
    f = W / 2 / math.tan(math.radians(m.default_fov(rig.camera_position)) / 2)
    assert rig.K[0, 0] == pytest.approx(f, rel=1e-14)
    # orthographic, any eccentricity, looking up; default width: the patch's diameter
    rig = traced_rig_from_sensor_params({**base, "eccentricity": 0.5, "theta_min": 60.0}, (W, H))
    o, d = rig.camera_rays(np.array([[0.0, H / 2], [W, H / 2]]))
    np.testing.assert_allclose(d, [[0, 0, 1.0], [0, 0, 1.0]])
    np.testing.assert_allclose(o[1, 0] - o[0, 0],
                               2 * ConicMirror(0.5, 0.8, 60.0).unit_extent()[0], rtol=1e-14)
    with pytest.raises(SceneError, match="camera_position"):
        traced_rig_from_sensor_params({**base, "eccentricity": 0.0, "perspective": True,
                                       "fov": 40.0}, (W, H))
    with pytest.raises(SceneError, match="theta_min"):
        traced_rig_from_sensor_params({**base, "eccentricity": 2.0, "theta_min": 50.0}, (W, H))

"""Tests of the para-catadioptric camera model and the analytic line images."""

import numpy as np
import pytest

from raycga.catadioptric import (ParaCatadioptricCamera, direction_to_stereo,
                                 stereo_to_direction)


def _rot(axis, ang):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


@pytest.fixture(params=["identity", "general"])
def cam(request):
    """A plain camera and one with a rotated/scaled/translated mirror and a
    rotated + flipped pixel map."""
    if request.param == "identity":
        return ParaCatadioptricCamera.centered(1.0, 40.0, 175.0, (384, 320))
    to_world = np.eye(4)
    to_world[:3, :3] = 2.5 * _rot([0.3, -1.0, 0.4], 0.7)
    to_world[:3, 3] = [0.4, -1.2, 3.0]
    s, a = 70.0, 0.3
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ np.diag([1.0, -1.0])
    A = np.hstack([s * R, [[190.2], [161.7]]])
    return ParaCatadioptricCamera(1.3, 35.0, 170.0, np.linalg.inv(to_world), A, (384, 320))


def test_stereo_round_trip():
    rng = np.random.default_rng(1)
    u = rng.normal(size=(1000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u = u[u[:, 2] < 0.99]
    for ell in (0.5, 1.0, 3.0):
        np.testing.assert_allclose(stereo_to_direction(direction_to_stereo(u, ell), ell), u,
                                   atol=1e-12)


def test_reflection_law_and_mirror_surface(cam):
    """pixel_to_ray obeys the law of reflection on x^2+y^2 = l^2 + 2 l z."""
    rng = np.random.default_rng(2)
    W, H = cam.resolution
    px = rng.uniform([0, 0], [W, H], size=(500, 2))
    o, d = cam.pixel_to_ray(px)
    ol = cam.world_to_local(o)
    dl = d @ cam.to_local[:3, :3].T
    dl /= np.linalg.norm(dl, axis=1, keepdims=True)
    ell = cam.ell
    np.testing.assert_allclose(ol[:, 0] ** 2 + ol[:, 1] ** 2, ell ** 2 + 2 * ell * ol[:, 2],
                               rtol=1e-10, atol=1e-10)
    # surface normal (gradient of x^2 + y^2 - 2 l z) and incoming direction +z
    nrm = np.stack([2 * ol[:, 0], 2 * ol[:, 1], -2 * ell * np.ones(len(ol))], axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    din = np.array([0.0, 0.0, 1.0])
    refl = din - 2 * (nrm @ din)[:, None] * nrm
    np.testing.assert_allclose(refl, dl, atol=1e-10)
    # the reflected ray points away from the focus (convex side)
    np.testing.assert_allclose(np.cross(ol, dl), 0, atol=1e-10)
    assert np.all(np.einsum("ij,ij->i", ol, dl) > 0)
    # the camera ray comes from below (local z < mirror point)
    np.testing.assert_allclose(cam.local_to_pixel(ol[:, :2]), px, atol=1e-9)


def test_project_pixel_to_ray_round_trip(cam):
    rng = np.random.default_rng(3)
    W, H = cam.resolution
    px = rng.uniform([0, 0], [W, H], size=(400, 2))
    o, d, inm = cam.pixel_to_ray(px, return_mask=True)
    pts = o + rng.uniform(0.5, 20.0, size=(len(o), 1)) * d
    px2, vis = cam.project(pts)
    np.testing.assert_allclose(px2, px, atol=1e-8)
    np.testing.assert_array_equal(vis, inm)
    # points between the focus and the mirror are hidden
    foc = cam.local_to_world(np.zeros(3))
    _, vis_in = cam.project(foc + 0.5 * (o - foc))
    assert not vis_in.any()


def test_theta_range_visibility(cam):
    t = np.radians([cam.theta_min - 1, cam.theta_min + 1, cam.theta_max - 1, cam.theta_max + 1])
    u = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], axis=1)
    pts = cam.local_to_world(50 * u)
    px, vis = cam.project(pts)
    inside = cam.in_image(px)
    np.testing.assert_array_equal(vis, np.array([False, True, True, False]) & inside)


def test_line_image_matches_projected_points(cam):
    """Independent check: project many points of each segment, compare with the circle."""
    rng = np.random.default_rng(4)
    n_checked = 0
    for _ in range(40):
        p0 = cam.local_to_world(rng.uniform(-3, 3, 3))
        p1 = cam.local_to_world(rng.uniform(-3, 3, 3))
        li = cam.line_image(p0, p1)
        if li.degenerate:
            continue
        t = np.linspace(0, 1, 2001)[:, None]
        px, vis = cam.project(p0 + t * (p1 - p0))
        ok = np.all(np.isfinite(px), axis=1)
        d = np.hypot(px[ok, 0] - li.cx, px[ok, 1] - li.cy) - li.r
        assert np.max(np.abs(d)) < 1e-7 * max(1.0, li.r)
        # visible polyline: its points project from visible directions
        if vis.any():
            assert li.visible, "visible points but no visible arc"
            allpts = np.concatenate(li.polyline)
            dd = np.hypot(allpts[:, 0] - li.cx, allpts[:, 1] - li.cy) - li.r
            assert np.max(np.abs(dd)) < 1e-7 * max(1.0, li.r)
            pl = li.points_local(np.concatenate([np.linspace(a, b, 50) for a, b in li.visible]))
            _, v2 = cam.project(cam.local_to_world(pl))
            assert v2.mean() > 0.95
            n_checked += 1
    assert n_checked > 5


def test_line_image_equals_paper_eq16():
    """Eq. (16) with e1 -> z, e2 -> x, e3 -> y (paper uses ell = 1)."""
    cam = ParaCatadioptricCamera(1.0, 1.0, 179.0, np.eye(4), [[1, 0, 0], [0, 1, 0]], (10, 10))
    rng = np.random.default_rng(5)
    for _ in range(20):
        a_loc = rng.normal(size=3)
        m_loc = rng.normal(size=3)
        m_loc /= np.linalg.norm(m_loc)
        # paper components: a1 = z, a2 = x, a3 = y
        a1, a2, a3 = a_loc[2], a_loc[0], a_loc[1]
        m1, m2, m3 = m_loc[2], m_loc[0], m_loc[1]
        den = a2 * m3 - a3 * m2
        cx = -(a3 * m1 - a1 * m3) / den
        cy = -(a1 * m2 - a2 * m1) / den
        r = np.sqrt(1 + cx ** 2 + cy ** 2)
        li = cam.line_image(a_loc, a_loc + m_loc)
        np.testing.assert_allclose([li.cx, li.cy, li.r], [cx, cy, r], rtol=1e-10, atol=1e-10)


def test_degenerate_lines():
    cam = ParaCatadioptricCamera.centered(1.0, 40.0, 175.0, (64, 64))
    li = cam.line_image([1.0, 2.0, -1.0], [1.0, 2.0, 1.0])      # plane contains the axis
    assert li.degenerate and "M_z" in li.reason
    li = cam.line_image([1.0, 1.0, 1.0], [2.0, 2.0, 2.0])       # through the focus
    assert li.degenerate and "focus" in li.reason


def test_non_similarity_rejected():
    with pytest.raises(ValueError):
        ParaCatadioptricCamera(1.0, 30, 170, np.eye(4), [[1.0, 0, 0], [0, 2.0, 0]], (8, 8))


def test_pixel_scale_in_line_image():
    """Scaling A scales the circle; a flip mirrors the centre."""
    c1 = ParaCatadioptricCamera(1.0, 30, 170, np.eye(4), [[10.0, 0, 50], [0, 10.0, 50]], (100, 100))
    c2 = ParaCatadioptricCamera(1.0, 30, 170, np.eye(4), [[20.0, 0, 50], [0, -20.0, 50]], (100, 100))
    p0, p1 = [-2.0, 0.7, -0.4], [2.0, 0.9, 0.1]
    l1, l2 = c1.line_image(p0, p1), c2.line_image(p0, p1)
    assert l2.r == pytest.approx(2 * l1.r)
    assert l2.cx - 50 == pytest.approx(2 * (l1.cx - 50))
    assert l2.cy - 50 == pytest.approx(-2 * (l1.cy - 50))


def test_doctests():
    import doctest
    import raycga.catadioptric as m
    r = doctest.testmod(m, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                        extraglobs={"np": np})
    assert r.failed == 0 and r.attempted > 10

"""Tests of the para-catadioptric rig, the unified model's xi = 1 member, and its
line images (circles, eq. 16), against the closed forms of the orthographic
camera and the paraboloid written out here."""

import numpy as np
import pytest

from raycga.cameras import UnifiedCamera


def para_camera(ell, theta_min, theta_max, resolution, local_from_world=None, A=None):
    """The rig whose orthographic camera maps the local plane point (x, y) to the
    pixel A (x, y, 1); default A: the rim touches the shorter image side."""
    W, H = resolution
    if A is None:
        s = (min(W, H) / 2.0) / (ell / np.tan(np.radians(theta_min) / 2.0))
        A = [[s, 0.0, W / 2.0], [0.0, s, H / 2.0]]
    cam = UnifiedCamera.para_from_plane_map(ell, A, resolution, theta_min, theta_max,
                                            local_from_world)
    cam.A = np.asarray(A, dtype=np.float64)          # for the tests' closed forms
    return cam


def local_to_pixel(cam, xy):
    return xy @ cam.A[:, :2].T + cam.A[:, 2]


def stereo(u, ell):
    """The stereographic map of the paraboloid: (x, y) = ell (u_x, u_y) / (1 - u_z)."""
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    return ell * u[..., :2] / (1.0 - u[..., 2:3])


def _rot(axis, ang):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


@pytest.fixture(params=["identity", "general"])
def cam(request):
    """A plain camera and one with a rotated/scaled/translated mirror and a
    rotated + flipped pixel map."""
    if request.param == "identity":
        return para_camera(1.0, 40.0, 175.0, (384, 320))
    to_world = np.eye(4)
    to_world[:3, :3] = 2.5 * _rot([0.3, -1.0, 0.4], 0.7)
    to_world[:3, 3] = [0.4, -1.2, 3.0]
    s, a = 70.0, 0.3
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ np.diag([1.0, -1.0])
    A = np.hstack([s * R, [[190.2], [161.7]]])
    return para_camera(1.3, 35.0, 170.0, (384, 320), np.linalg.inv(to_world), A)


def test_unified_model_is_the_stereographic_map(cam):
    """xi = 1: the pixel of a direction is A (stereo(u), 1), and back."""
    rng = np.random.default_rng(1)
    u = rng.normal(size=(1000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u = u[u[:, 2] < 0.99]
    px = local_to_pixel(cam, stereo(u, cam.ell))
    np.testing.assert_allclose(cam.direction_to_pixel(u), px, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(cam.pixel_to_direction(px), u, atol=1e-10)


def test_reflection_law_and_mirror_surface(cam):
    """pixel_to_ray obeys the law of reflection on x^2+y^2 = l^2 + 2 l z."""
    rng = np.random.default_rng(2)
    W, H = cam.resolution
    px = rng.uniform([0, 0], [W, H], size=(500, 2))
    o, d = cam.pixel_to_ray(px)
    ol = cam.points_to_local(o)
    dl = d @ cam.local_from_world[:3, :3].T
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
    np.testing.assert_allclose(local_to_pixel(cam, ol[:, :2]), px, atol=1e-9)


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
    foc = cam.points_to_world(np.zeros(3))
    _, vis_in = cam.project(foc + 0.5 * (o - foc))
    assert not vis_in.any()


def test_theta_range_visibility(cam):
    t = np.radians([cam.theta_min - 1, cam.theta_min + 1, cam.theta_max - 1, cam.theta_max + 1])
    u = np.stack([np.sin(t), np.zeros_like(t), np.cos(t)], axis=1)
    pts = cam.points_to_world(50 * u)
    px, vis = cam.project(pts)
    inside = cam.in_image(px)
    np.testing.assert_array_equal(vis, np.array([False, True, True, False]) & inside)


def test_line_image_matches_projected_points(cam):
    """Independent check: project many points of each segment, compare with the circle."""
    rng = np.random.default_rng(4)
    n_checked = 0
    for _ in range(40):
        p0 = cam.points_to_world(rng.uniform(-3, 3, 3))
        p1 = cam.points_to_world(rng.uniform(-3, 3, 3))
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
            _, v2 = cam.project(cam.points_to_world(pl))
            assert v2.mean() > 0.95
            n_checked += 1
    assert n_checked > 5


def test_line_image_equals_paper_eq16():
    """Eq. (16) with e1 -> z, e2 -> x, e3 -> y (paper uses ell = 1)."""
    cam = para_camera(1.0, 1.0, 179.0, (10, 10), A=[[1, 0, 0], [0, 1, 0]])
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
    cam = para_camera(1.0, 40.0, 175.0, (64, 64))
    li = cam.line_image([1.0, 2.0, -1.0], [1.0, 2.0, 1.0])      # plane contains the axis
    assert li.degenerate and "M_z" in li.reason and li.kind == "degenerate"
    li = cam.line_image([1.0, 1.0, 1.0], [2.0, 2.0, 2.0])       # through the focus
    assert li.degenerate and "focus" in li.reason


def test_non_similarity_rejected():
    with pytest.raises(ValueError):
        para_camera(1.0, 30, 170, (8, 8), A=[[1.0, 0, 0], [0, 2.0, 0]])


def test_pixel_scale_in_line_image():
    """Scaling A scales the circle; a flip mirrors the centre."""
    c1 = para_camera(1.0, 30, 170, (100, 100), A=[[10.0, 0, 50], [0, 10.0, 50]])
    c2 = para_camera(1.0, 30, 170, (100, 100), A=[[20.0, 0, 50], [0, -20.0, 50]])
    p0, p1 = [-2.0, 0.7, -0.4], [2.0, 0.9, 0.1]
    l1, l2 = c1.line_image(p0, p1), c2.line_image(p0, p1)
    assert l2.r == pytest.approx(2 * l1.r)
    assert l2.cx - 50 == pytest.approx(2 * (l1.cx - 50))
    assert l2.cy - 50 == pytest.approx(-2 * (l1.cy - 50))


def test_circles_are_conics_of_kind_circle(cam):
    """The one line-image record: for xi = 1 the conic is the circle (cx, cy, r)."""
    li = cam.line_image(cam.points_to_world([-2.0, 0.7, -0.4]), cam.points_to_world([2.0, 0.9, 0.1]))
    assert li.kind == "circle"
    t = np.linspace(0.0, 2 * np.pi, 50)
    h = np.stack([li.cx + li.r * np.cos(t), li.cy + li.r * np.sin(t), np.ones_like(t)], axis=1)
    assert np.max(np.abs(np.einsum("ij,jk,ik->i", h, li.conic, h))) < 1e-12

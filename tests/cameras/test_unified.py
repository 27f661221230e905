"""Tests of the unified (cv2.omnidir) camera model of the central catadioptric rigs.

The model is held to an independent numpy ray trace of each rig
(:class:`raycga.cameras.TracedRig`: camera rays, quadric intersection, law of
reflection; nothing of the unified model), to the closed forms of the
para-catadioptric rig and eq. (16), to the CGA core, and to Mitsuba's own rays when the plugins are built.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga import cga
from raycga.cameras import (UnifiedCamera, camera_from_pinhole, camera_from_sensor_params,
                            opencv_project)
from raycga.geometry import ConicMirror, conic_type, second_focus, semi_latus_rectum_from_foci
from raycga.cameras import TracedRig
from raycga.errors import SceneError

W, H = 640, 480


def random_to_world(rng, scale_range=(0.05, 20.0)):
    M = np.eye(4)
    s = float(np.exp(rng.uniform(*np.log(scale_range))))
    M[:3, :3] = s * Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    M[:3, 3] = rng.uniform(-3, 3, 3)
    return M


def points_on_rays(cam, px, rng, t=(0.1, 10.0)):
    """World points seen at pixels ``px``: along the viewing ray beyond the mirror
    (convex rigs) or beyond the focus (ellipsoid), and the visibility mask."""
    o, d, m = cam.pixel_to_ray(px, return_mask=True)
    f1 = cam.points_to_world(np.zeros(3))
    sc = float(np.cbrt(np.linalg.det(cam.world_from_local[:3, :3])))
    start = np.linalg.norm(o - f1, axis=1) if cam.mirror_side > 0 else 0.0
    return f1 + (start + rng.uniform(*t, size=len(o)) * sc)[:, None] * d, m


def rim_focal(alpha, ell, theta_rim, radius_px):
    """Focal length (px) of the pinhole at F2 that sees the mirror point at
    polar angle ``theta_rim`` (degrees) at ``radius_px`` from the centre."""
    t = math.radians(theta_rim)
    r = ell / (1 - alpha * math.cos(t))
    q = np.array([r * math.sin(t), r * math.cos(t) - second_focus(alpha, ell)])
    return radius_px * abs(q[1]) / q[0]


def rigs(seed, n=4):
    """(kind, UnifiedCamera, TracedRig) over seeded random alpha, ell, f."""
    rng = np.random.default_rng(seed)
    for kind in ("hyper", "ellipsoidal", "para"):
        for _ in range(n):
            ell = float(rng.uniform(0.2, 4.0))
            tw = random_to_world(rng)
            if kind == "hyper":
                a = float(rng.uniform(1.02, 5.0))
                tmin = math.degrees(math.acos(1 / a)) + float(rng.uniform(1, 20))
                f = rim_focal(a, ell, tmin, float(rng.uniform(0.25, 0.8)) * W)
                yield kind, (UnifiedCamera.hyper(a, ell, (W, H), f=f, theta_min=tmin,
                                                      world_from_local=tw),
                             TracedRig(a, ell, (W, H), f=f, theta_min=tmin, world_from_local=tw))
            elif kind == "ellipsoidal":
                a = float(rng.uniform(0.02, 0.98))
                tmin = float(rng.uniform(60, 120))
                f = rim_focal(a, ell, max(tmin, 180 - tmin), float(rng.uniform(0.25, 0.8)) * W)
                yield kind, (UnifiedCamera.ellipsoidal(a, ell, (W, H), f=f, theta_min=tmin,
                                                       world_from_local=tw),
                             TracedRig(a, ell, (W, H), f=f, theta_min=tmin, world_from_local=tw))
            else:
                width = float(rng.uniform(1.0, 10.0)) * ell
                tmin = float(rng.uniform(15, 60))
                yield kind, (UnifiedCamera.para(ell, width, (W, H), theta_min=tmin, world_from_local=tw),
                             TracedRig(1.0, ell, (W, H), width=width, theta_min=tmin, world_from_local=tw))


# ----------------------------------------------------------------------------
# the model against the ray trace
# ----------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1])
def test_model_matches_ray_trace(seed):
    """Pixel -> traced reflected ray == pixel_to_direction (1e-9); the ray passes
    through the focus; direction -> mirror point -> pinhole == direction_to_pixel."""
    rng = np.random.default_rng(100 + seed)
    n_checked = {"hyper": 0, "ellipsoidal": 0, "para": 0}
    for kind, (cam, rig) in rigs(seed):
        px = rng.uniform([0, 0], [W, H], size=(1500, 2))
        p, d, mask = rig.trace(px)
        u = cam.pixel_to_direction(px)
        np.testing.assert_array_equal(cam.in_view_direction(u), mask)
        ok = mask
        assert ok.sum() > 100
        n_checked[kind] += int(ok.sum())
        # central: the reflected ray's line passes through F1 (the local origin)
        scale = np.linalg.norm(p[ok], axis=1)
        assert np.max(np.linalg.norm(np.cross(p[ok], d[ok]), axis=1) / scale) < 1e-12
        np.testing.assert_allclose(u[ok], d[ok], atol=1e-12)
        np.testing.assert_allclose(cam.direction_to_pixel(d[ok]), px[ok], atol=1e-9)
        # forward, through the conic's polar equation and the camera alone
        np.testing.assert_allclose(rig.pinhole_pixel(cam.mirror_point(d[ok])), px[ok], atol=1e-9)
        np.testing.assert_allclose(cam.mirror_point(d[ok]), p[ok], atol=1e-12 * np.max(scale))
        # world rays
        o_w, d_w, m_w = cam.pixel_to_ray(px[ok], return_mask=True)
        assert m_w.all()
        np.testing.assert_allclose(o_w, rig.points_to_world(p[ok]),
                                   atol=1e-11 * max(1.0, float(np.abs(o_w).max())))
    assert min(n_checked.values()) > 1000


def test_closed_forms():
    """xi = 2 alpha / (1 + alpha^2), gamma = f |alpha^2 - 1| / (alpha^2 + 1), fy = -gamma,
    R = R_x(pi) (convex rigs) or R_z(pi) (ellipsoid), principal point at the centre."""
    for a in (1.3, 2.0, 4.0):
        cam = UnifiedCamera.hyper(a, 1.0, (W, H), f=700.0)
        assert cam.xi == pytest.approx(2 * a / (1 + a * a), rel=1e-15)
        np.testing.assert_allclose(cam.K, [[700 * (a * a - 1) / (a * a + 1), 0, W / 2],
                                           [0, -700 * (a * a - 1) / (a * a + 1), H / 2],
                                           [0, 0, 1]], rtol=1e-14)
        np.testing.assert_array_equal(cam.cam_from_local, np.diag([1.0, -1.0, -1.0]))
    for a in (0.1, 0.5, 0.9):
        cam = UnifiedCamera.ellipsoidal(a, 1.0, (W, H), f=700.0)
        assert cam.xi == pytest.approx(2 * a / (1 + a * a), rel=1e-15)
        assert cam.K[0, 0] == pytest.approx(700 * (1 - a * a) / (1 + a * a), rel=1e-14)
        assert cam.K[1, 1] == -cam.K[0, 0]
        np.testing.assert_array_equal(cam.cam_from_local, np.diag([-1.0, -1.0, 1.0]))
    cam = UnifiedCamera.para(1.5, 6.0, (W, H))
    assert cam.xi == 1.0 and cam.gamma == pytest.approx(W / 6.0 * 1.5)
    # foci
    assert second_focus(2.0, 3.0) == pytest.approx(-4.0)
    assert second_focus(0.5, 1.5) == pytest.approx(2.0)
    for a in (0.3, 1.7):
        ell = semi_latus_rectum_from_foci(a, 2.5)
        assert abs(second_focus(a, ell)) == pytest.approx(2.5)


def test_general_pinhole_matches_ray_trace():
    """from_pinhole: skew, non-square pixels, offset principal point, a camera
    rotated about the axis and flipped pixel axes, all against the ray trace."""
    rng = np.random.default_rng(7)
    for alpha, look in ((1.6, 1), (0.5, -1)):
        ell = 0.9
        z2 = second_focus(alpha, ell)
        for _ in range(3):
            phi = rng.uniform(-np.pi, np.pi)
            R = np.diag([1.0, look, look]) if look < 0 else np.eye(3)
            R = Rotation.from_rotvec([0, 0, phi]).as_matrix() @ R
            fy = rng.uniform(300, 900) * rng.choice([-1, 1])   # fy < 0: a mirrored pinhole
            K = np.array([[rng.uniform(300, 900), rng.uniform(-20, 20), rng.uniform(250, 390)],
                          [0.0, fy, rng.uniform(180, 300)], [0.0, 0.0, 1.0]])
            tmin, tmax = (60.0 if alpha > 1 else 90.0), 180.0
            cam = UnifiedCamera.from_pinhole(alpha, ell, K, R, (W, H), tmin, tmax)
            rig = TracedRig(alpha, ell, (W, H), K=K, R_cam=R, camera_position=[0, 0, z2],
                            theta_min=tmin, theta_max=tmax)
            px = rng.uniform([0, 0], [W, H], size=(1000, 2))
            p, d, mask = rig.trace(px)
            u = cam.pixel_to_direction(px)
            ok = mask
            assert ok.sum() > 50, (alpha, look)
            np.testing.assert_allclose(u[ok], d[ok], atol=1e-12)
            np.testing.assert_allclose(cam.direction_to_pixel(d[ok]), px[ok], atol=1e-9)
            np.testing.assert_array_equal(cam.in_view_direction(u)[ok], True)


def test_para_equivalence():
    """The xi = 1 member built from an orthographic pixel map A (plain, flipped,
    rotated) reproduces that map through the paraboloid's closed forms: pixel =
    A (ell (u_x, u_y) / (1 - u_z), 1), mirror point (x, y, (x^2 + y^2 - ell^2) /
    (2 ell)), conformal scale s (x^2 + y^2 + ell^2) / (2 ell); the mirrored image
    needs fy < 0."""
    rng = np.random.default_rng(3)
    s, a, ell = 70.0, 0.3, 1.3
    Rr = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    for L, fy_positive in ((np.eye(2), False), (np.diag([1.0, -1.0]), True),
                           (Rr, False), (Rr @ np.diag([1.0, -1.0]), True)):
        A = np.hstack([s * L, [[190.2], [161.7]]])
        tw = random_to_world(rng)
        uc = UnifiedCamera.para_from_plane_map(ell, A, (384, 320), 35.0, 170.0, np.linalg.inv(tw))
        assert np.linalg.det(uc.cam_from_local) == pytest.approx(1.0)
        assert (uc.K[1, 1] > 0) == fy_positive and uc.K[0, 0] > 0
        u = rng.normal(size=(500, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        u = u[u[:, 2] < 0.99]
        xy = ell * u[:, :2] / (1.0 - u[:, 2:3])
        np.testing.assert_allclose(uc.direction_to_pixel(u), xy @ A[:, :2].T + A[:, 2],
                                   rtol=1e-12, atol=1e-9)
        pix = rng.uniform([0, 0], [384, 320], size=(300, 2))
        o, d, m = uc.local_rays(pix)
        xy = np.linalg.solve(A[:, :2], (pix - A[:, 2]).T).T
        q = np.sum(xy * xy, axis=1)
        np.testing.assert_allclose(o, np.c_[xy, (q - ell ** 2) / (2 * ell)], atol=1e-9)
        np.testing.assert_allclose(uc.scale_at_pixel(pix), s * (q + ell ** 2) / (2 * ell),
                                   rtol=1e-10)
        np.testing.assert_allclose(uc.solid_angle(pix), uc.scale_at_pixel(pix) ** -2, rtol=1e-10)
    # the sensor convention: A = [[s, 0, W/2], [0, s, H/2]] <-> para(ell, width = W / s)
    a_map = UnifiedCamera.para_from_plane_map(1.2, [[50.0, 0, 160], [0, 50.0, 120]], (320, 240),
                                              40.0, 180.0)
    uc = UnifiedCamera.para(1.2, 320 / 50.0, (320, 240), 40.0, 180.0)
    pts = rng.normal(size=(200, 3)) * 4
    np.testing.assert_allclose(uc.project(pts)[0], a_map.project(pts)[0], atol=1e-10)
    np.testing.assert_array_equal(uc.project(pts)[1], a_map.project(pts)[1])


def test_round_trips_jacobian_and_solid_angle():
    rng = np.random.default_rng(4)
    for kind, (cam, _) in rigs(5, n=2):
        px = rng.uniform([0, 0], [W, H], size=(400, 2))
        u = cam.pixel_to_direction(px)
        np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-14)
        np.testing.assert_allclose(cam.direction_to_pixel(u), px, atol=1e-9)
        # world points along the rays project back (beyond the mirror)
        pts, m = points_on_rays(cam, px, rng)
        pp, vis = cam.project(pts)
        np.testing.assert_allclose(pp[vis], px[vis], atol=1e-8)
        np.testing.assert_array_equal(vis, m & cam.in_image(px))
        # Jacobian vs central differences; solid angle closed form vs |J_u x J_v|
        J = cam.direction_jacobian(px)
        h = 1e-4
        Jn = np.stack([(cam.pixel_to_direction(px + [h, 0]) - cam.pixel_to_direction(px - [h, 0])),
                       (cam.pixel_to_direction(px + [0, h]) - cam.pixel_to_direction(px - [0, h]))],
                      axis=-1) / (2 * h)
        np.testing.assert_allclose(J, Jn, atol=1e-8 * np.abs(J).max())
        sa = np.linalg.norm(np.cross(J[..., 0], J[..., 1]), axis=-1)
        np.testing.assert_allclose(cam.solid_angle(px), sa, rtol=1e-10)
        # pixel_derivative is the inverse Jacobian along a tangent
        du = J @ np.array([1.0, 0.0])
        np.testing.assert_allclose(cam.pixel_derivative(u, du), np.tile([1.0, 0.0], (len(u), 1)),
                                   atol=1e-9)
        sv = np.linalg.svd(J, compute_uv=False)
        np.testing.assert_allclose(cam.scale_at_pixel(px), 1.0 / sv[:, 0], rtol=1e-10)


def test_xi_to_one_continuity():
    """alpha -> 1 with gamma held fixed: the hyperbolic rig tends to the
    para-catadioptric one, the ellipsoidal rig to xi = 1 with R_z(pi), both
    quadratically in |alpha - 1| (1 - xi = (1 - alpha)^2 / (1 + alpha^2))."""
    g = 200.0
    para = UnifiedCamera.para(1.0, W / g, (W, H), theta_min=30.0)
    concave = UnifiedCamera(para.K, 1.0, np.diag([-1.0, -1.0, 1.0]), np.eye(4), (W, H))
    rng = np.random.default_rng(6)
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    uh = u[u[:, 2] < 0.3]
    ue = u[u[:, 2] > -0.3]
    errs_h, errs_e = [], []
    for eps in (1e-2, 1e-3, 1e-4):
        a = 1 + eps
        h = UnifiedCamera.hyper(a, 1.0, (W, H), f=g * (a * a + 1) / (a * a - 1))
        errs_h.append(np.abs(h.direction_to_pixel(uh) - para.direction_to_pixel(uh)).max())
        a = 1 - eps
        e = UnifiedCamera.ellipsoidal(a, 1.0, (W, H), f=g * (1 + a * a) / (1 - a * a))
        errs_e.append(np.abs(e.direction_to_pixel(ue) - concave.direction_to_pixel(ue)).max())
    for errs in (errs_h, errs_e):
        assert errs[-1] < 1e-5
        assert errs[0] / errs[1] == pytest.approx(100, rel=0.2)
        assert errs[1] / errs[2] == pytest.approx(100, rel=0.2)


# ----------------------------------------------------------------------------
# line images
# ----------------------------------------------------------------------------

def _sampson(C, px):
    h = np.c_[px, np.ones(len(px))]
    F = np.einsum("ij,jk,ik->i", h, C, h)
    G = 2 * (h @ C)[:, :2]
    return F / np.linalg.norm(G, axis=1)


def test_line_conic_contains_projected_points():
    """Every projected point of a segment lies on its analytic conic (and the
    visible polyline too); the normal is the CGA plane's."""
    rng = np.random.default_rng(8)
    n_checked = 0
    kinds = set()
    for kind, (cam, _) in rigs(9, n=2):
        for _ in range(15):
            p0 = cam.points_to_world(rng.uniform(-3, 3, 3))
            p1 = cam.points_to_world(rng.uniform(-3, 3, 3))
            li = cam.line_image(p0, p1)
            if li.degenerate:
                continue
            kinds.add(li.kind)
            t = np.linspace(0, 1, 501)[:, None]
            px, vis = cam.project(p0 + t * (p1 - p0))
            fin = np.all(np.isfinite(px), axis=1)
            tol = 1e-11 * max(W, float(np.abs(px[fin]).max()))
            assert np.max(np.abs(_sampson(li.conic, px[fin]))) < tol
            h = np.c_[px[fin], np.ones(fin.sum())]
            Cs = cam.line_conic(p0, p1)
            assert np.max(np.abs(np.einsum("ij,jk,ik->i", h, Cs, h))) < 1e-10 * np.abs(h).max() ** 2
            # the normal from CGA == the moment direction a x (b - a)
            a, b = cam.points_to_local(p0), cam.points_to_local(p1)
            M = np.cross(a, b - a)
            np.testing.assert_allclose(li.n, M / np.linalg.norm(M), atol=1e-12)
            if vis.any():
                assert li.visible
                allp = np.concatenate(li.polyline)
                assert np.max(np.abs(_sampson(li.conic, allp))) < 1e-8
                pl = li.points_local(np.concatenate([np.linspace(x, y, 40) for x, y in li.visible]))
                assert cam.project(cam.points_to_world(pl))[1].mean() > 0.95
                n_checked += 1
    assert n_checked > 20
    assert {"ellipse", "hyperbola", "circle"} <= kinds


def test_xi_one_conic_is_eq16_circle():
    """For xi = 1 the conic is the circle of eq. (16): centre -ell M_xy / M_z and
    radius ell |M| / |M_z| in the local plane (M = a x m the line's moment), and
    the CGA core's (eq. 14 evaluated in the algebra)."""
    rng = np.random.default_rng(10)
    ell, N = 1.7, 800
    s = (N / 2.0) / (ell / np.tan(np.radians(20.0)))
    A = np.array([[s, 0.0, N / 2.0], [0.0, s, N / 2.0]])
    uc = UnifiedCamera.para_from_plane_map(ell, A, (N, N), 40.0, 179.0)
    n = 0
    for _ in range(60):
        p0, p1 = rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)
        b = uc.line_image(p0, p1)
        M = np.cross(p0, p1 - p0)
        if b.degenerate:
            assert abs(M[2]) < 1e-9 * np.linalg.norm(M)
            continue
        assert b.kind == "circle"
        c_loc = -ell * M[:2] / M[2]
        cx, cy = A @ np.r_[c_loc, 1.0]
        np.testing.assert_allclose([b.cx, b.cy, b.r], [cx, cy, s * ell * np.linalg.norm(M) / abs(M[2])],
                                   rtol=1e-9, atol=1e-8)
        ref = cga.para_line_image_cga(np.array([p0[2], p0[0], p0[1]]) / ell,
                                      np.array([p1[2] - p0[2], p1[0] - p0[0], p1[1] - p0[1]]))
        cx, cy = A @ np.array([ref.center[0] * ell, ref.center[1] * ell, 1.0])
        np.testing.assert_allclose([b.cx, b.cy], [cx, cy], rtol=1e-9, atol=1e-7 * s)
        np.testing.assert_allclose(b.r, ref.radius * ell * s, rtol=1e-9)
        n += 1
    assert n > 40


def test_degenerate_line_images_and_conic_types():
    cam = UnifiedCamera.hyper(1.5, 1.0, (W, H), f=500.0)
    li = cam.line_image([1.0, 2.0, -1.0], [1.0, 2.0, 1.0])       # plane contains the axis
    assert li.degenerate and "axis" in li.reason and li.kind == "degenerate"
    li = cam.line_image([1.0, 1.0, 1.0], [2.0, 2.0, 2.0])        # through the focus
    assert li.degenerate and "focus" in li.reason
    with pytest.raises(ValueError, match="viewpoint"):
        cam.line_conic([1.0, 1.0, 1.0], [2.0, 2.0, 2.0])
    # a line in the plane z = 0 (n = e_z) images as the circle of radius gamma / xi
    li = cam.line_image([-5.0, 1.0, 0.0], [5.0, 1.0, 0.0])
    assert li.kind == "circle" and li.r == pytest.approx(cam.gamma / cam.xi, rel=1e-12)
    assert conic_type(np.diag([1.0, 2.0, -1.0])) == "ellipse"
    assert conic_type(np.array([[0.0, 0, 1], [0, 1, 0], [1, 0, 0]])) == "parabola"


# ----------------------------------------------------------------------------
# OpenCV convention, sidecar, sensor parameters
# ----------------------------------------------------------------------------

def test_to_opencv_round_trip(tmp_path):
    """Projecting world points with the sidecar's K, xi, rvec, tvec (OpenCV
    convention, pixel centres at integers) lands on the render's pixels."""
    rng = np.random.default_rng(11)
    for kind, (cam, _) in rigs(12, n=2):
        px = rng.uniform([0, 0], [W, H], size=(300, 2))
        pts, m = points_on_rays(cam, px, rng)
        path = tmp_path / f"{kind}.json"
        cam.write_sidecar(path)
        side = json.loads(path.read_text())
        assert side["D"] == [0.0, 0.0, 0.0, 0.0] and side["image_size"] == [W, H]
        assert side["xi"] == cam.xi and "fy < 0" in side["conventions"]
        np.testing.assert_allclose(opencv_project(pts, side) + 0.5, px, atol=1e-7)
        R = np.array(side["R"])
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(Rotation.from_rotvec(side["rvec"]).as_matrix(), R, atol=1e-12)
        # the camera centre is the focus, in world units
        np.testing.assert_allclose(-R.T @ np.array(side["tvec"]), cam.points_to_world(np.zeros(3)),
                                   atol=1e-9 * max(1.0, np.abs(cam.world_from_local[:3, 3]).max()))
        assert not list(tmp_path.glob(".*"))                   # atomic: no temporary left


def test_against_cv2_omnidir():
    import cv2      # opencv-contrib-python-headless, a test dependency: cv2.omnidir is real
    rng = np.random.default_rng(13)
    for kind, (cam, _) in rigs(14, n=2):
        px = rng.uniform([0, 0], [W, H], size=(200, 2))
        pts, m = points_on_rays(cam, px, rng)
        pts = pts[m]
        side = cam.to_opencv()
        out, _ = cv2.omnidir.projectPoints(pts.reshape(-1, 1, 3), np.array(side["rvec"]),
                                           np.array(side["tvec"]), np.array(side["K"]),
                                           side["xi"], np.zeros((1, 4)))
        np.testing.assert_allclose(out.reshape(-1, 2) + 0.5, px[m], atol=1e-6)


def test_camera_from_sensor_params():
    tw = random_to_world(np.random.default_rng(15))
    base = {"semi_latus_rectum": 0.8, "theta_max": 180.0, "to_world": tw}
    cam = camera_from_sensor_params({**base, "eccentricity": 1.0, "theta_min": 40.0,
                                     "width": 5.0}, (W, H))
    ref = UnifiedCamera.para(0.8, 5.0, (W, H), 40.0, 180.0, tw)
    np.testing.assert_array_equal(cam.K, ref.K)
    cam = camera_from_sensor_params({**base, "eccentricity": 2.0, "theta_min": 70.0,
                                     "perspective": True, "fov": 50.0,
                                     "camera_position": [0, 0, second_focus(2.0, 0.8)]}, (W, H))
    ref = UnifiedCamera.hyper(2.0, 0.8, (W, H), fov=50.0, theta_min=70.0, world_from_local=tw)
    np.testing.assert_allclose(cam.K, ref.K, rtol=1e-15)
    assert cam.rig == "hyper" and cam.xi == ref.xi
    cam = camera_from_sensor_params({**base, "eccentricity": 0.5, "theta_min": 100.0,
                                     "perspective": True, "fov": 70.0}, (W, H))
    ref = UnifiedCamera.ellipsoidal(0.5, 0.8, (W, H), fov=70.0, theta_min=100.0, world_from_local=tw)
    np.testing.assert_allclose(cam.K, ref.K, rtol=1e-15)
    np.testing.assert_array_equal(cam.cam_from_local, ref.cam_from_local)
    assert (cam.theta_min, cam.theta_max) == (0.0, 80.0)
    # non-central rigs: no unified model
    bad = [({"eccentricity": 2.0, "width": 3.0}, "orthographic camera with a mirror of eccentricity"),
           ({"eccentricity": 0.0, "perspective": True, "fov": 40.0,
             "camera_position": [0, 0, -3.0]}, "spherical mirror"),
           ({"eccentricity": 1.0, "perspective": True, "fov": 40.0,
             "camera_position": [0, 0, -3.0]}, "paraboloid"),
           ({"eccentricity": 2.0, "perspective": True, "fov": 40.0, "theta_min": 70.0,
             "camera_position": [0.01, 0, second_focus(2.0, 0.8)]}, "displaced"),
           ({"eccentricity": 2.0, "perspective": True, "theta_min": 70.0}, "fov"),
           ({"eccentricity": 2.0, "perspective": True, "fov": 40.0, "theta_min": 50.0},
            "asymptote")]
    for extra, msg in bad:
        with pytest.raises(SceneError, match=msg):
            camera_from_sensor_params({**base, **extra}, (W, H))
    with pytest.raises(SceneError, match="non-central"):
        camera_from_sensor_params({**base, "eccentricity": 0.0, "perspective": True,
                                   "fov": 40.0, "camera_position": [0, 0, -3.0]}, (W, H))
    tilted = Rotation.from_rotvec([0.1, 0, 0]).as_matrix()
    with pytest.raises(SceneError, match="tilted"):
        camera_from_pinhole(2.0, 0.8, np.eye(3), tilted, [0, 0, second_focus(2.0, 0.8)],
                            (W, H), 70.0, 180.0)


def test_bad_input():
    K = np.array([[100.0, 0, 50], [0, -100.0, 50], [0, 0, 1]])
    ok = dict(K=K, xi=0.9, resolution=(100, 100))
    UnifiedCamera(**ok)
    K10 = K.copy()
    K10[1, 0] = 1.0
    for change, msg in [({"K": np.eye(2)}, "3x3"), ({"K": K10}, "K must"),
                        ({"xi": -0.1}, "xi"), ({"xi": np.nan}, "xi"),
                        ({"cam_from_local": np.diag([1.0, 1.0, -1.0])}, "proper rotation"),
                        ({"local_from_world": np.diag([1.0, 2.0, 1.0, 1.0])}, "uniform"),
                        ({"local_from_world": np.diag([-1.0, 1.0, 1.0, 1.0])}, "positive"),
                        ({"theta_min": 90.0, "theta_max": 80.0}, "theta_min"),
                        ({"resolution": (0, 10)}, "resolution"),
                        ({"eccentricity": 1.2}, "both eccentricity and semi_latus_rectum"),
                        ({"mirror_side": 0}, "mirror_side")]:
        with pytest.raises(ValueError, match=msg):
            UnifiedCamera(**{**ok, **change})
    with pytest.raises(ValueError, match="asymptote"):
        UnifiedCamera.hyper(2.0, 1.0, (W, H), f=100.0, theta_min=59.0)
    with pytest.raises(ValueError, match="exactly one"):
        UnifiedCamera.hyper(2.0, 1.0, (W, H), f=100.0, fov=40.0)
    with pytest.raises(ValueError, match="eccentricity > 1"):
        UnifiedCamera.hyper(0.5, 1.0, (W, H), f=100.0)
    with pytest.raises(ValueError, match="0 < eccentricity < 1"):
        UnifiedCamera.ellipsoidal(1.5, 1.0, (W, H), f=100.0)
    with pytest.raises(ValueError, match="fov"):
        UnifiedCamera.ellipsoidal(0.5, 1.0, (W, H), fov=180.0)
    with pytest.raises(ValueError, match="looks away"):
        UnifiedCamera.from_pinhole(2.0, 1.0, np.eye(3), np.diag([1.0, -1.0, -1.0]), (W, H), 70.0)
    with pytest.raises(ValueError, match="looks away"):
        UnifiedCamera.from_pinhole(0.5, 1.0, np.eye(3), np.eye(3), (W, H), 0.0, 40.0)
    with pytest.raises(ValueError, match="give exactly one"):
        TracedRig(1.0, 1.0, (W, H), f=100.0, width=3.0)


def test_doctests():
    import doctest
    import raycga.cameras.unified as m
    r = doctest.testmod(m, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                        extraglobs={"np": np})
    assert r.failed == 0 and r.attempted > 15


def test_sensor_params_default_theta_min_is_the_sensors():
    """Without theta_min the model takes the sensor's default (a quarter of the way
    from the eccentricity's limit to 180 degrees), not 45 degrees for every mirror."""
    p = {"eccentricity": 1.8, "semi_latus_rectum": 1.0, "perspective": True, "fov": 40.0}
    cam = camera_from_sensor_params(p, (256, 256))
    assert cam.theta_min == ConicMirror.default_theta_min_deg(1.8) > 45.0

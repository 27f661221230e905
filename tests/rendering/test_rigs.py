"""The catadioptric sensor's perspective rigs (plugins/catadioptric.cpp), the rig
builders (raycga/rendering/rigs.py), the ground truth (raycga/rendering/groundtruth.py) and the
perspective demo scenes.

The sensor's expectations are computed here from geometry alone, in float64
numpy, independently of the plugin's conic transform: the conic
``|p| = l + alpha p_z`` about its focus (a quadratic along each camera ray),
its normal ``p/|p| - alpha e_z``, the law of reflection, the pinhole camera
of the stated intrinsics, and the central rigs' defining property, that every
ray leaving the mirror lies on a line through the focus.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi
import drjit as dr

from raycga import cga
from raycga.geometry import ConicMirror
from raycga.rendering import rigs

VARIANTS = [v for v in ("scalar_rgb", "llvm_ad_rgb") if v in mi.variants()]
SCENES = Path(__file__).resolve().parents[2] / "scenes"


# ---------------------------------------------------------------- helpers

from sensor_helpers import load_sensor as load, random_to_world, sample_rays as sample  # noqa: E402


def to_local(M, o, d):
    """World rays -> the mirror's local frame (lengths in local units)."""
    Minv = np.linalg.inv(M)
    s = np.cbrt(np.linalg.det(M[:3, :3]))
    lo = (Minv[:3, :3] @ o.T).T + Minv[:3, 3]
    ld = (Minv[:3, :3] @ d.T).T * s
    return lo, ld


def second_focus(alpha, ell):
    return np.array([0.0, 0.0, 2 * alpha * ell / (1 - alpha * alpha)])


def pinhole(s, c, fov, W, H):
    """The stated intrinsics: film position s in [0,1]^2 -> unit local direction."""
    f = 0.5 * W / math.tan(math.radians(fov) / 2)
    u, v = s[:, 0] * W, s[:, 1] * H
    look = 1.0 if c[2] < 0 else -1.0
    d = np.c_[(u - W / 2) / f, look * (v - H / 2) / f, np.full(len(s), look)]
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def first_hit(c, d, alpha, ell, tmin, tmax):
    """First hit of the rays c + t d (local) with the patch: (hit, t, p, theta_deg),
    from the quadric |p|^2 = (l + alpha p_z)^2 on the sheet l + alpha p_z > 0."""
    c = np.broadcast_to(c, d.shape)
    k = ell + alpha * c[:, 2]
    A = np.sum(d * d, 1) - alpha ** 2 * d[:, 2] ** 2
    B = np.sum(c * d, 1) - alpha * d[:, 2] * k
    C = np.sum(c * c, 1) - k * k
    disc = B * B - A * C
    best_t = np.full(len(d), np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(np.maximum(disc, 0))
        roots = [(-B - sq) / A, (-B + sq) / A]
        lin = np.abs(A) < 1e-14
        roots.append(np.where(lin, -C / (2 * B), np.nan))
        for t in roots:
            p = c + t[:, None] * d
            r = np.linalg.norm(p, axis=1)
            th = np.degrees(np.arccos(np.clip(p[:, 2] / r, -1, 1)))
            ok = ((disc >= 0) | lin) & (t > 1e-12) & (ell + alpha * p[:, 2] > 0) & \
                 (th >= tmin) & (th <= tmax) & np.isfinite(t) & (t < best_t)
            best_t = np.where(ok, t, best_t)
    hit = np.isfinite(best_t)
    p = c + np.where(hit, best_t, 0)[:, None] * d
    r = np.linalg.norm(p, axis=1)
    th = np.degrees(np.arccos(np.clip(p[:, 2] / np.where(r > 0, r, 1), -1, 1)))
    return hit, best_t, p, th


def expected(c, dc, alpha, ell, tmin, tmax, tol=1e-3):
    """Independent expectation of the sensor's weight for camera rays c + t dc:
    (lit, first-hit point, edge) -- lit where the first hit is on the patch,
    reached from the camera's side, and (camera inside) the reflected ray does
    not meet the patch again; edge marks rays within tol degrees of a rim
    (first or second hit), where float rounding may decide either way."""
    hit, t, p, th = first_hit(c, dc, alpha, ell, tmin, tmax)
    inside = np.linalg.norm(c) - (ell + alpha * c[2]) < 0
    q = np.where(hit[:, None], p, [0.0, 0.0, -ell / (1 + alpha)])
    n = normal(q, alpha)
    facing = np.sum(dc * n, 1) * (-1 if inside else 1) < 0
    lit = hit & facing
    edge = (np.abs(th - tmin) < tol) | (np.abs(th - tmax) < tol)
    if inside:
        # the reflected ray's other meet with the whole conic, and whether it is on the patch
        r = reflect(dc, n)
        q2 = q + 1e-9 * (ell + np.linalg.norm(q, axis=1))[:, None] * r
        h2, _, _, th2 = first_hit(q2, r, alpha, ell, 0.0, 180.0)
        lit &= ~(h2 & (th2 >= tmin) & (th2 <= tmax))
        edge |= hit & h2 & ((np.abs(th2 - tmin) < tol) | (np.abs(th2 - tmax) < tol))
    return lit, p, edge


def normal(p, alpha):
    n = p / np.linalg.norm(p, axis=1, keepdims=True) - [0, 0, alpha]
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def reflect(d, n):
    return d - 2 * np.sum(d * n, 1, keepdims=True) * n


def rim_tan(alpha, ell, tmin, tmax, c):
    """Independent default-fov rule: dense max of (rho + |c_x|) / depth."""
    th = np.radians(np.linspace(tmin, tmax, 400001))
    r = ell / (1 - alpha * np.cos(th))
    look = 1.0 if c[2] < 0 else -1.0
    return np.max((r * np.sin(th) + abs(c[0])) / (look * (r * np.cos(th) - c[2])))


CENTRAL = [  # (alpha, ell, theta_min): hyperbolic and elliptic central rigs
    (1.5, 5 / 12, 60.0), (2.0, 1.0, 75.0), (3.0, 0.7, 80.0), (1.05, 0.2, 30.0),
    (0.5, 0.75, 90.0), (0.8, 1.3, 100.0), (0.2, 1.0, 95.0),
]


# ---------------------------------------------------------------- central rigs

@pytest.mark.parametrize("alpha,ell,tmin", CENTRAL)
def test_central_rig_single_viewpoint_reflection_and_intrinsics(variant, alpha, ell, tmin):
    """Perspective camera at the second focus: every emitted ray starts on the
    mirror, is the reflection of the pinhole ray from the camera through the
    pixel (stated intrinsics: fov, principal point at the centre, u along +x,
    v along +-y), and lies on a line through the focus."""
    rng = np.random.default_rng(int(alpha * 100 + tmin))
    scale = float(10.0 ** rng.uniform(-2, 2))
    M = random_to_world(rng, scale)
    W, H = 80, 60
    cam = load(M, W, H, eccentricity=alpha, semi_latus_rectum=ell, theta_min=tmin)
    p = mi.traverse(cam)
    assert bool(p["perspective"])
    c = second_focus(alpha, ell)
    np.testing.assert_allclose(np.array(p["camera_position"]).ravel(), c, rtol=1e-6, atol=1e-7)
    fov = float(p["fov"])
    assert math.tan(math.radians(fov) / 2) == pytest.approx(rim_tan(alpha, ell, tmin, 180, c),
                                                            rel=1e-6)
    n = 300 if variant.startswith("scalar") else 20000
    s = rng.uniform(0, 1, (n, 2))
    o, d, w = sample(cam, s)
    lo, ld = to_local(M, o, d)

    # the expected camera ray and its first hit, independently
    dc = pinhole(s, c, fov, W, H)
    lit, p_ref, rim = expected(c, dc, alpha, ell, tmin, 180.0)
    assert np.all(((w > 0) == lit) | rim)
    assert 0.3 * n < np.count_nonzero(w > 0)
    ok = (w > 0) & ~rim
    lo, ld, dc, p_ref = lo[ok], ld[ok], dc[ok], p_ref[ok]
    r = np.linalg.norm(lo, axis=1)
    big = ell + r.max()
    # on the mirror: |p| - l - alpha p_z = 0
    np.testing.assert_allclose(r - ell - alpha * lo[:, 2], 0.0, atol=3e-6 * big)
    np.testing.assert_allclose(lo, p_ref, atol=3e-6 * big)
    # pixel -> pinhole ray: the hit is on the camera ray of the stated intrinsics
    v = lo - c
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(v, dc, atol=2e-5)
    # the law of reflection
    np.testing.assert_allclose(np.linalg.norm(ld, axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(ld, reflect(dc, normal(lo, alpha)), atol=3e-5)
    # central: every ray's line passes through the focus (distance < 1e-4 relative)
    dist = np.linalg.norm(np.cross(lo, ld), axis=1) / r
    assert dist.max() < 1e-4
    # hyperboloid: the ray leaves the focus's side outwards; spheroid: through the focus
    radial = np.einsum("ij,ij->i", lo, ld) / r
    if alpha > 1:
        np.testing.assert_allclose(radial, 1.0, atol=1e-4)
    else:
        np.testing.assert_allclose(radial, -1.0, atol=1e-4)


@pytest.mark.parametrize("alpha,ell,tmin", [(1.5, 5 / 12, 60.0), (0.5, 0.75, 90.0)])
def test_central_rig_matches_the_cga_reference(alpha, ell, tmin):
    """The same camera rays traced through the CGA reference (raycga.cga, the
    algebra itself): hit points and reflected directions agree."""
    mi.set_variant("llvm_ad_rgb")
    rng = np.random.default_rng(8)
    W, H = 64, 64
    cam = load(None, W, H, eccentricity=alpha, semi_latus_rectum=ell, theta_min=tmin)
    c = second_focus(alpha, ell)
    s = rng.uniform(0, 1, (3000, 2))
    o, d, w = sample(cam, s)
    dc = pinhole(s, c, float(mi.traverse(cam)["fov"]), W, H)
    # world = the mirror's local frame (axis +z): local_from_world=None
    ref = cga.intersect_conic(np.tile(c, (len(s), 1)), dc, alpha, ell, theta_range=(tmin, 180.0))
    hit, p, refl = ref.hit, ref.points, ref.reflected
    th = np.degrees(np.arccos(np.clip(p[:, 2] / np.linalg.norm(p, axis=1), -1, 1)))
    rim = np.abs(th - tmin) < 1e-3
    assert np.all(((w > 0) == hit) | rim)
    ok = hit & ~rim
    np.testing.assert_allclose(o[ok], p[ok], atol=3e-6)
    np.testing.assert_allclose(d[ok], refl[ok], atol=3e-5)


def test_variants_agree():
    """scalar_rgb and llvm_ad_rgb emit the same rays (both rigs, float64 inside)."""
    rng = np.random.default_rng(2)
    s = rng.uniform(0, 1, (200, 2))
    M = random_to_world(rng, 3.0)
    out = {}
    for v in VARIANTS:
        mi.set_variant(v)
        res = []
        for kw in ({"eccentricity": 1.5, "semi_latus_rectum": 5 / 12, "theta_min": 60.0},
                   {"eccentricity": 0.5, "semi_latus_rectum": 0.75, "theta_min": 90.0},
                   {"eccentricity": 0.0, "camera_position": [0.3, 0.1, -3.0],
                    "theta_min": 110.0}):
            o, d, w = sample(load(M, 40, 30, **kw), s)
            res.append(np.c_[o, d, w])
        out[v] = np.concatenate(res)
    if len(out) == 2:
        a, b = out.values()
        np.testing.assert_array_equal(a[:, 6] > 0, b[:, 6] > 0)
        np.testing.assert_allclose(a, b, atol=2e-6 * np.abs(a).max())


# ---------------------------------------------------------------- non-central

def fit_viewpoint(o, d):
    """The point closest (least squares) to all the lines o + t d, and the rms distance."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for oi, di in zip(o, d):
        P = np.eye(3) - np.outer(di, di)
        A += P
        b += P @ oi
    x = np.linalg.solve(A, b)
    dist = np.linalg.norm(np.cross(o - x, d), axis=1)
    return x, float(np.sqrt(np.mean(dist ** 2)))


@pytest.mark.parametrize("alpha,ell,tmin,offset", [
    (1.5, 5 / 12, 60.0, (0.05, 0.0, 0.0)), (1.5, 5 / 12, 60.0, (0.0, 0.0, -0.2)),
    (0.5, 0.75, 90.0, (0.0, 0.04, 0.1)),
])
def test_displaced_camera_is_non_central(variant, alpha, ell, tmin, offset):
    """A camera moved off the second focus still renders exactly (rays start on
    the mirror, law of reflection for the pinhole ray from the new position)
    but no point lies on all the rays: measurably non-central."""
    c = second_focus(alpha, ell) + np.array(offset)
    W, H = 64, 64
    fov = 80.0
    cam = load(None, W, H, eccentricity=alpha, semi_latus_rectum=ell, theta_min=tmin,
               camera_position=c.tolist(), fov=fov)
    np.testing.assert_allclose(np.array(mi.traverse(cam)["camera_position"]).ravel(), c,
                               atol=1e-7)
    rng = np.random.default_rng(4)
    n = 300 if variant.startswith("scalar") else 5000
    s = rng.uniform(0, 1, (n, 2))
    o, d, w = sample(cam, s)
    dc = pinhole(s, c, fov, W, H)
    lit, p_ref, rim = expected(c, dc, alpha, ell, tmin, 180.0)
    assert np.all(((w > 0) == lit) | rim)
    ok = (w > 0) & ~rim
    assert ok.sum() > 0.2 * n
    np.testing.assert_allclose(o[ok], p_ref[ok], atol=5e-6)
    np.testing.assert_allclose(d[ok], reflect(dc[ok], normal(o[ok], alpha)), atol=3e-5)
    _, rms = fit_viewpoint(o[ok], d[ok])
    dist_focus = np.linalg.norm(np.cross(o[ok], d[ok]), axis=1)
    assert rms > 1e-3 * ell and dist_focus.max() > 1e-2 * ell
    # the central rig passes the same fit with rms ~ 0
    cam0 = load(None, W, H, eccentricity=alpha, semi_latus_rectum=ell, theta_min=tmin)
    o0, d0, w0 = sample(cam0, s)
    x0, rms0 = fit_viewpoint(o0[w0 > 0], d0[w0 > 0])
    assert rms0 < 1e-5 * ell and np.linalg.norm(x0) < 1e-4 * ell


def test_spherical_mirror(variant):
    """alpha = 0 with a perspective camera: rays start on the sphere |p| = l,
    obey the law of reflection, and have no single viewpoint."""
    ell, c = 1.3, np.array([0.2, -0.1, -4.0])
    cam = load(None, 64, 64, eccentricity=0.0, semi_latus_rectum=ell, theta_min=110.0,
               camera_position=c.tolist())
    fov = float(mi.traverse(cam)["fov"])
    assert math.tan(math.radians(fov) / 2) == pytest.approx(rim_tan(0.0, ell, 110, 180, c),
                                                            rel=1e-6)
    n = 300 if variant.startswith("scalar") else 5000
    s = np.random.default_rng(5).uniform(0, 1, (n, 2))
    o, d, w = sample(cam, s)
    dc = pinhole(s, c, fov, 64, 64)
    lit, p_ref, rim = expected(c, dc, 0.0, ell, 110.0, 180.0)
    assert np.all(((w > 0) == lit) | rim)
    ok = (w > 0) & ~rim
    assert ok.sum() > 0.3 * n
    np.testing.assert_allclose(np.linalg.norm(o[ok], axis=1), ell, atol=3e-6)
    np.testing.assert_allclose(d[ok], reflect(dc[ok], o[ok] / ell), atol=3e-5)
    _, rms = fit_viewpoint(o[ok], d[ok])
    assert rms > 1e-2 * ell


def test_wrong_side_hits_are_black(variant):
    """A sphere with holes at both poles seen from below: camera rays through
    the bottom hole reach the inside of the upper part (the mirror's back) and
    get weight 0, like the rays through both holes; the rest are reflected."""
    c = np.array([0.0, 0.0, -4.0])
    cam = load(None, 101, 101, eccentricity=0.0, theta_min=10.0, theta_max=170.0,
               camera_position=c.tolist(), fov=8.0)
    n = 300 if variant.startswith("scalar") else 20000
    s = np.random.default_rng(6).uniform(0, 1, (n, 2))
    o, d, w = sample(cam, s)
    dc = pinhole(s, c, 8.0, 101, 101)
    tan = np.hypot(dc[:, 0], dc[:, 1]) / dc[:, 2]
    hit, t, p_ref, th = first_hit(c, dc, 0.0, 1.0, 10.0, 170.0)
    back = hit & (np.sum(dc * normal(np.where(hit[:, None], p_ref, 1.0), 0.0), 1) > 0)
    assert back.sum() > 0.02 * n            # the case occurs: rays reach the back side
    edge = (np.abs(th - 170) < 1e-3) | (np.abs(th - 10) < 1e-3)
    expect = hit & ~back
    assert np.all(((w > 0) == expect) | edge)
    lit, _, edge2 = expected(c, dc, 0.0, 1.0, 10.0, 170.0)
    np.testing.assert_array_equal(lit, expect)
    # the disk inside the bottom hole's rim (tan ~ 0.0576) is black throughout
    assert not np.any(w[tan < 0.99 * math.sin(math.radians(10)) / (4 - math.cos(math.radians(10)))] > 0)


def test_ellipsoid_second_hits_are_black(variant):
    """Seen from inside, a spheroid patch that reaches above the focus's plane
    (theta_min = 60) would reflect the rays of theta in [60, 120] onto itself:
    those pixels get weight 0; the rest pass through the focus."""
    alpha, ell, tmin = 0.5, 0.75, 60.0
    c = second_focus(alpha, ell)
    fov = 2 * math.degrees(math.atan(1.8))       # theta = 120 is seen at tan 0.4, 60 at 1.73
    cam = load(None, 64, 64, eccentricity=alpha, semi_latus_rectum=ell, theta_min=tmin,
               fov=fov)
    n = 1000 if variant.startswith("scalar") else 20000
    s = np.random.default_rng(7).uniform(0, 1, (n, 2))
    o, d, w = sample(cam, s)
    dc = pinhole(s, c, fov, 64, 64)
    hit, t, p_ref, th = first_hit(c, dc, alpha, ell, tmin, 180.0)
    again = hit & (th < 180.0 - tmin)
    assert again.sum() > 0.3 * n and (hit & ~again).sum() > 0.015 * n
    edge = (np.abs(th - (180 - tmin)) < 1e-3) | (np.abs(th - tmin) < 1e-3)
    assert np.all(((w > 0) == (hit & ~again)) | edge)
    lit, _, edge2 = expected(c, dc, alpha, ell, tmin, 180.0)
    assert np.all((lit == (hit & ~again)) | edge | edge2)
    ok = (w > 0) & ~edge
    np.testing.assert_allclose(np.linalg.norm(np.cross(o[ok], d[ok]), axis=1), 0.0, atol=1e-5)


@pytest.mark.parametrize("alpha,tmin,tmax", [(0.5, 45.0, 180.0), (0.5, 30.0, 150.0),
                                           (2.0, 80.0, 180.0), (0.0, 100.0, 180.0)])
def test_orthographic_camera_any_eccentricity(variant, alpha, tmin, tmax):
    """camera = "orthographic" with alpha != 1 (non-central): the camera ray
    through local (x, y) along +z, reflected where it first meets the patch
    from below; rays through a hole that would reach the mirror's back are black."""
    ell, W, H = 0.8, 64, 48
    cam = load(None, W, H, eccentricity=alpha, semi_latus_rectum=ell, theta_min=tmin,
               theta_max=tmax, camera="orthographic")
    width = float(mi.traverse(cam)["width"])
    n = 300 if variant.startswith("scalar") else 5000
    s = np.random.default_rng(12).uniform(0, 1, (n, 2))
    o, d, w = sample(cam, s)
    xy = np.c_[(s[:, 0] - 0.5) * width, (s[:, 1] - 0.5) * width * H / W]
    c = np.c_[xy, np.full(n, -10.0 * ell)]
    dz = np.tile([0.0, 0.0, 1.0], (n, 1))
    hit, t, p_ref, th = first_hit(c, dz, alpha, ell, tmin, tmax)
    q = np.where(hit[:, None], p_ref, [0.0, 0.0, -1.0])
    lit = hit & (normal(q, alpha)[:, 2] < 0)
    edge = (np.abs(th - tmin) < 1e-3) | (np.abs(th - tmax) < 1e-3)
    assert np.all(((w > 0) == lit) | edge)
    ok = (w > 0) & ~edge
    assert ok.sum() > 0.2 * n
    np.testing.assert_allclose(o[ok], p_ref[ok], atol=3e-6)
    np.testing.assert_allclose(d[ok], reflect(dz[ok], normal(o[ok], alpha)), atol=3e-5)


# ---------------------------------------------------------------- parameters

def test_traverse_parameters(variant):
    cam = load(None, eccentricity=2.0, semi_latus_rectum=1.5)
    p = mi.traverse(cam)
    assert bool(p["perspective"]) is True
    assert float(p["eccentricity"]) == 2.0 and float(p["semi_latus_rectum"]) == 1.5
    assert float(p["theta_min"]) == pytest.approx(90.0)     # default rule, not 45
    assert float(p["theta_max"]) == 180.0
    assert "width" not in p.keys()
    np.testing.assert_allclose(np.array(p["camera_position"]).ravel(), [0, 0, -2.0], atol=1e-6)
    assert 0 < float(p["fov"]) < 180
    assert p.flags("perspective") & mi.ParamFlags.ReadOnly      # the camera kind is fixed
    for k in ("fov", "camera_position"):                          # writable (test_parameters.py)
        assert not p.flags(k) & mi.ParamFlags.ReadOnly
    cam = load(None)                                   # alpha = 1: orthographic
    p = mi.traverse(cam)
    assert bool(p["perspective"]) is False and "fov" not in p.keys()
    assert "camera_position" not in p.keys() and float(p["width"]) > 0
    # orthographic with alpha >= sqrt(2): the default theta_min is valid
    cam = load(None, eccentricity=2.0, camera="orthographic")
    assert float(mi.traverse(cam)["theta_min"]) == pytest.approx(90.0)
    _, _, w = sample(cam, np.array([[0.5, 0.5], [0.7, 0.4]]))
    assert np.all(w > 0)


@pytest.mark.parametrize("params,name", [
    ({"eccentricity": 2.0, "fov": 0.0}, "fov"),
    ({"eccentricity": 2.0, "fov": 180.0}, "fov"),
    ({"eccentricity": 2.0, "fov": -5.0}, "fov"),
    ({"eccentricity": 2.0, "fov": float("nan")}, "fov"),
    ({"eccentricity": 2.0, "camera": "fisheye"}, "camera"),
    ({"eccentricity": 0.0}, "camera_position"),                       # required for a sphere
    ({"camera": "perspective"}, "camera_position"),                   # required for alpha = 1
    ({"eccentricity": 2.0, "camera_position": [0, 0, 0.0]}, "camera_position"),   # plane z = 0
    ({"eccentricity": 0.0, "camera_position": [0, 0, -1.0]}, "camera_position"),  # on the sphere
    ({"eccentricity": 0.0, "camera_position": [0, 0, float("inf")]}, "camera_position"),
    # outside, far off the axis, narrow: no mirror in the image
    ({"eccentricity": 2.0, "camera_position": [30.0, 0, -5.0], "fov": 10.0}, "camera_position"),
    # the hyperboloid's vertex is behind a camera at z = -0.2: no default fov
    ({"eccentricity": 2.0, "camera_position": [3.0, 0, -0.2]}, "fov"),
    ({"eccentricity": 2.0, "width": 2.0}, "width"),                   # orthographic only
    ({"fov": 40.0}, "fov"),                                           # perspective only
    ({"camera_position": [0, 0, -3.0]}, "camera_position"),           # perspective only
    ({"eccentricity": 2.0, "theta_min": 45.0}, "theta_min"),          # inside the asymptotes
    ({"eccentricity": -0.5}, "eccentricity"),
])
def test_bad_parameters(variant, params, name):
    with pytest.raises(RuntimeError, match=name):
        load(None, **params)


def test_paraboloid_with_a_perspective_camera(variant):
    """alpha = 1 with a perspective camera below (non-central) renders exactly."""
    c = np.array([0.0, 0.0, -3.0])
    cam = load(None, 64, 64, camera="perspective", camera_position=c.tolist())
    fov = float(mi.traverse(cam)["fov"])
    s = np.random.default_rng(9).uniform(0, 1, (300, 2))
    o, d, w = sample(cam, s)
    dc = pinhole(s, c, fov, 64, 64)
    lit, p_ref, rim = expected(c, dc, 1.0, 1.0, 45.0, 180.0)
    assert np.all(((w > 0) == lit) | rim)
    ok = (w > 0) & ~rim
    np.testing.assert_allclose(o[ok], p_ref[ok], atol=1e-5)
    np.testing.assert_allclose(d[ok], reflect(dc[ok], normal(o[ok], 1.0)), atol=3e-5)


# ---------------------------------------------------------------- rig builders

def test_rig_builders_load_and_match_their_parameters(variant):
    W, H = 96, 64
    cases = [
        (rigs.para(rim_radius=2.0, theta_min=50, resolution=(W, H)), 1.0, False),
        (rigs.hyper(rim_radius=1.5, focal_distance=1.0, theta_min=60,
                                 resolution=(W, H), focal_px=40.0), None, True),
        (rigs.ellipsoidal(eccentricity=0.6, focal_distance=2.0, resolution=(W, H), fov=50),
         0.6, True),
        (rigs.spherical(radius=0.5, camera_distance=3.0, resolution=(W, H)), 0.0, True),
        (rigs.hyper(eccentricity=2.0, semi_latus_rectum=1.0, resolution=(W, H),
                                 camera_offset=(0.1, 0, 0), fov=90), 2.0, True),
        (rigs.para(camera_position=(0, 0, -4), resolution=(W, H)), 1.0, True),
    ]
    for d, alpha, persp in cases:
        cam = mi.load_dict(d)
        p = mi.traverse(cam)
        assert bool(p["perspective"]) is persp
        assert tuple(int(v) for v in cam.film().size()) == (W, H)
        if alpha is not None:
            assert float(p["eccentricity"]) == pytest.approx(alpha)
        if persp:
            c = np.array(d["camera_position"])
            np.testing.assert_allclose(np.array(p["camera_position"]).ravel(), c, atol=1e-6)
            expect = d.get("fov") or ConicMirror(d["eccentricity"], d["semi_latus_rectum"],
                                                 d["theta_min"], d["theta_max"]).default_fov(c)
            assert float(p["fov"]) == pytest.approx(expect, rel=1e-6)
        _, _, w = sample(cam, np.array([[0.5, 0.5], [0.5, 0.3]]))
        assert np.any(w > 0)
    # focal_px -> fov
    d = cases[1][0]
    assert d["fov"] == pytest.approx(2 * math.degrees(math.atan(W / 2 / 40.0)))
    # the para rig's rim radius
    assert ConicMirror(1.0, cases[0][0]["semi_latus_rectum"], 50).rim_radius() == pytest.approx(2.0)


@pytest.mark.parametrize("call,name", [
    (lambda: rigs.hyper(eccentricity=0.5), "eccentricity"),
    (lambda: rigs.ellipsoidal(eccentricity=1.5), "eccentricity"),
    (lambda: rigs.hyper(eccentricity=2, semi_latus_rectum=1, rim_radius=1),
     "rim_radius"),
    (lambda: rigs.hyper(rim_radius=-1.0), "rim_radius"),
    (lambda: rigs.hyper(focal_distance=0.0), "focal_distance"),
    (lambda: rigs.hyper(rim_radius=100.0, focal_distance=1.0, theta_min=120),
     "rim_radius"),
    (lambda: rigs.hyper(theta_min=30.0), "theta_min"),
    (lambda: rigs.ellipsoidal(theta_max=80.0), "theta_max"),
    (lambda: rigs.hyper(fov=180.0), "fov"),
    (lambda: rigs.hyper(fov=30, focal_px=100), "fov"),
    (lambda: rigs.hyper(focal_px=0), "focal_px"),
    (lambda: rigs.hyper(resolution=0), "resolution"),
    (lambda: rigs.hyper(resolution=(10, 2.5)), "resolution"),
    (lambda: rigs.hyper(spp=0), "spp"),
    (lambda: rigs.hyper(camera_offset=(0, 0)), "camera_offset"),
    (lambda: rigs.hyper(camera_offset=(0, 0, 4 / 3)), "camera_position"),
    (lambda: rigs.para(fov=40), "fov"),
    (lambda: rigs.para(width=-1), "width"),
    (lambda: rigs.para(semi_latus_rectum=1, rim_radius=2), "rim_radius"),
    (lambda: rigs.spherical(radius=1.0, camera_distance=0.5), "camera_distance"),
    (lambda: rigs.spherical(radius="big"), "radius"),
    (lambda: rigs.displaced({"type": "perspective"}, (0, 0, 1)), "sensor"),
])
def test_rig_builders_reject_bad_input(call, name):
    with pytest.raises(ValueError, match=name):
        call()


@pytest.mark.parametrize("build", [
    lambda: rigs.para(theta_min=50, resolution=(48, 40)),
    lambda: rigs.hyper(eccentricity=1.5, focal_distance=1.0, theta_min=60,
                                    resolution=(48, 40)),
    lambda: rigs.ellipsoidal(eccentricity=0.5, focal_distance=1.0, resolution=(48, 40)),
    lambda: rigs.spherical(camera_position=(0.1, 0, -3), resolution=(48, 40)),
    lambda: rigs.displaced(rigs.hyper(resolution=(48, 40)), (0.05, -0.02, 0.1)),
])
@pytest.mark.parametrize("scale", [0.01, 1.0, 100.0])
def test_shape_rig_sees_the_same_mirror_points(build, scale):
    """shape_rig(): Mitsuba's own camera ray through a film position hits the
    mirror shape where the catadioptric sensor's ray starts."""
    mi.set_variant("llvm_ad_rgb")
    rng = np.random.default_rng(int(scale * 100))
    M = random_to_world(rng, scale)
    d = build()
    d["to_world"] = mi.ScalarTransform4f(M.tolist())
    parts = rigs.shape_rig(d)
    scene = mi.load_dict({"type": "scene", "mirror": parts["mirror"], "sensor": parts["camera"]})
    cam = mi.load_dict(d)
    s = rng.uniform(0.02, 0.98, (4000, 2))
    o, _, w = sample(cam, s)
    ray, _ = scene.sensors()[0].sample_ray(0.0, 0.5, mi.Point2f(s.T.astype(np.float32)),
                                           mi.Point2f(0.5, 0.5))
    si = scene.ray_intersect(ray)
    valid = np.array(si.is_valid())
    ps = np.array(si.p, dtype=np.float64).T
    lo = (np.linalg.inv(M) @ np.c_[ps, np.ones(len(ps))].T).T[:, :3]
    th = np.degrees(np.arccos(np.clip(lo[:, 2] / np.linalg.norm(lo, axis=1), -1, 1)))
    edge = np.abs(th - float(d["theta_min"])) < 0.05
    both = valid & (w > 0)
    # every mirror pixel of the sensor is a mirror hit of the shape's camera
    assert np.all(~(w > 0) | valid | edge)
    assert both.sum() > 0.3 * len(s)
    np.testing.assert_allclose(ps[both & ~edge], o[both & ~edge], atol=2e-5 * scale * 3)


# ---------------------------------------------------------------- ground truth

def test_groundtruth(tmp_path, variant):
    """Mask = the sensor's weight at the pixel centres; ray origins on the
    mirror; the depth of a known plane; the EXR round trip."""
    from raycga.rendering import groundtruth as gtm

    W, H = (40, 32) if variant.startswith("llvm") else (24, 20)
    rng = np.random.default_rng(10)
    scale = 2.0
    M = random_to_world(rng, scale)
    alpha, ell = 1.5, 5 / 12
    sensor = {"type": "catadioptric", "eccentricity": alpha, "semi_latus_rectum": ell,
              "theta_min": 60.0, "to_world": mi.ScalarTransform4f(M.tolist()),
              "film": {"type": "hdrfilm", "width": W, "height": H}}
    # a plane z = -3 of the mirror frame (the floor) -- a big rectangle
    Pl = M @ np.array([[50.0, 0, 0, 0], [0, 50.0, 0, 0], [0, 0, 1, -3.0], [0, 0, 0, 1]])
    scene = mi.load_dict({"type": "scene", "sensor": sensor,
                          "floor": {"type": "rectangle",
                                    "to_world": mi.ScalarTransform4f(Pl.tolist())}})
    path = tmp_path / "gt.exr"
    gt = gtm.write_groundtruth(scene, path)
    back = gtm.read_groundtruth(path)
    for k in gt:
        np.testing.assert_array_equal(back[k], gt[k])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gt.exr"]   # no temporary left

    jj, ii = np.mgrid[0:H, 0:W]
    s = np.c_[(ii.ravel() + 0.5) / W, (jj.ravel() + 0.5) / H]
    o, d, w = sample(scene.sensors()[0], s)
    mask = gt["mask"].ravel() > 0
    np.testing.assert_array_equal(mask, w > 0)
    assert 0.3 < mask.mean() < 1.0
    np.testing.assert_allclose(gt["ray_o"].reshape(-1, 3)[mask], o[mask], atol=1e-6 * scale)
    np.testing.assert_allclose(gt["ray_d"].reshape(-1, 3)[mask], d[mask], atol=1e-6)
    assert np.all(gt["ray_o"].reshape(-1, 3)[~mask] == 0)
    assert np.all(np.isinf(gt["depth"].ravel()[~mask]))
    # origins on the mirror, in the local channel
    lo = gt["mirror"].reshape(-1, 3)[mask].astype(np.float64)
    r = np.linalg.norm(lo, axis=1)
    np.testing.assert_allclose(r - ell - alpha * lo[:, 2], 0.0, atol=2e-6 * (1 + r.max()))
    lw = (M @ np.c_[lo, np.ones(len(lo))].T).T[:, :3]
    np.testing.assert_allclose(lw, o[mask], atol=2e-6 * scale * (1 + r.max()))
    # normal: away from the focus, and the reflection of the camera ray
    nw = gt["normal"].reshape(-1, 3)[mask]
    nl = normal(lo, alpha)
    np.testing.assert_allclose(nw, (M[:3, :3] @ nl.T).T / scale, atol=2e-5)
    # depth of the plane z = -3 (local): t along the unit world direction
    ll, dl = to_local(M, o[mask], d[mask])
    t_local = (-3.0 - ll[:, 2]) / dl[:, 2]
    ext = np.max(np.abs(ll + t_local[:, None] * dl)[:, :2], axis=1)   # the square |x|, |y| < 50
    expect = np.where((dl[:, 2] < 0) & (ext < 50), t_local * scale, np.inf)
    got = gt["depth"].ravel()[mask]
    assert np.isfinite(expect).sum() > 20 and np.isinf(expect).sum() > 20
    edge = (dl[:, 2] < 0) & (np.abs(ext - 50) < 0.1)
    np.testing.assert_array_equal(np.isinf(got)[~edge], np.isinf(expect)[~edge])
    fin = np.isfinite(expect) & ~edge
    np.testing.assert_allclose(got[fin], expect[fin], rtol=2e-5)


def test_groundtruth_mask_matches_the_render(tmp_path):
    """Rendered under a constant sky, the pixels the mask calls mirror are lit
    and the others black (up to the pixels cut by the rim)."""
    from raycga.rendering import groundtruth as gtm

    mi.set_variant("llvm_ad_rgb")
    d = rigs.ellipsoidal(eccentricity=0.5, focal_distance=1.0, resolution=48)
    scene = mi.load_dict({"type": "scene", "sensor": d, "sky": {"type": "constant"},
                          "integrator": {"type": "path"}})
    img = np.array(mi.render(scene, spp=64))[..., 0]
    mask = gtm.groundtruth(scene)["mask"] > 0
    inner = (img > 0.999)
    outer = (img < 0.001)
    assert np.all(inner <= mask) and np.all(outer <= ~mask)
    assert (inner | outer).mean() > 0.85


def test_groundtruth_rejects_other_sensors():
    from raycga.rendering import groundtruth as gtm

    mi.set_variant("scalar_rgb")
    scene = mi.load_dict({"type": "scene", "sensor": {"type": "perspective"}})
    with pytest.raises(ValueError, match="catadioptric"):
        gtm.groundtruth(scene)


# ---------------------------------------------------------------- demo scenes

@pytest.mark.parametrize("name,alpha,f2", [("hyper", 1.5, -1.0), ("ellipsoid", 0.5, 1.0)])
@pytest.mark.parametrize("scale", [0.01, 1.0, 100.0])
def test_demo_scenes_are_one_rig(name, alpha, f2, scale):
    """The exact and shape scenes of a perspective rig: the same mirror, the
    camera at the second focus (times $scale) with the same field of view, and
    the lines of lines.xml."""
    mi.set_variant("llvm_ad_rgb")
    ex = mi.load_file(str(SCENES / f"{name}_lines_exact.xml"), scale=str(scale), res="32")
    sh = mi.load_file(str(SCENES / f"{name}_lines_shape.xml"), scale=str(scale), res="32")
    cam = ex.sensors()[0]
    p = mi.traverse(cam)
    assert float(p["eccentricity"]) == alpha
    ell = float(p["semi_latus_rectum"])
    assert 2 * alpha * ell / abs(alpha ** 2 - 1) == pytest.approx(1.0, rel=1e-6)
    np.testing.assert_allclose(np.array(p["camera_position"]).ravel(), [0, 0, f2], atol=1e-6)
    pc = mi.traverse(sh.sensors()[0])
    M = np.array(pc["to_world"].matrix).reshape(4, 4)
    np.testing.assert_allclose(M[:3, 3], [0, 0, f2 * scale], atol=1e-6 * scale)
    np.testing.assert_allclose(M[:3, 2], [0, 0, -np.sign(f2)], atol=1e-6)
    assert float(np.array(pc["x_fov"]).ravel()[0]) == pytest.approx(float(p["fov"]), rel=1e-5)
    mirror = [s for s in sh.shapes() if s.id() == "mirror"][0]
    mp = mi.traverse(mirror)
    for k in ("eccentricity", "semi_latus_rectum", "theta_min", "theta_max"):
        assert float(mp[k]) == pytest.approx(float(p[k]))
    ne = len([s for s in ex.shapes() if s.is_emitter()])
    assert ne == len([s for s in sh.shapes() if s.is_emitter()]) == 10

"""Tests of :mod:`raycga.geometry.mirror` (numpy only: no Mitsuba, no Dr.Jit).

Style: one behaviour per test, seeded random mirrors over the eccentricities
ALPHAS and several semi-latus recta and theta ranges (MIRROR_CASES), and every
expected value derived independently of the code under test, from the
implicit description of the surface only,

    |p| = ell + alpha p_z        (focus at the origin, axis +z),

or from textbook facts about conics (foci, reflection, surface of revolution),
never copied from raycga.  Where the code computes a maximum (extent, support,
field of view) it is checked two-sidedly against a brute-force search: it must
bound every sample of a dense grid from above, and equal the grid's best point
refined by a general-purpose optimiser.

The twin test against the compiled C++ (through Mitsuba) is
``test_mirror_twin.py``.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import integrate, optimize

from raycga.geometry.mirror import (ConicMirror, conic_normal, polar_radius, reflect,
                                    second_focus, solve_mirror, sphere_to_conic)

ALPHAS = [0.0, 0.3, 0.9, 1.0, 1.5, 3.0]
# theta ranges: the plugins' defaults; a band strictly inside (0, 180); the
# whole sheet (from 0 for alpha < 1, from just above the hyperboloid's
# asymptotic cone otherwise); a rim within 0.01-0.1 degrees of the cone (or a
# spheroid cap about its far vertex); a band of half a degree.
MIRROR_CASES = ["default", "band", "full", "near_limit", "narrow"]
EPS = np.finfo(float).eps


# ---------------------------------------------------------------- independent helpers

from mirror_helpers import limit_deg, sph, theta_deg_of  # noqa: E402


def q_of(alpha, theta):
    """1 - alpha cos theta, written as (1 - alpha) + 2 alpha sin^2(theta/2)
    (no cancellation near theta = 0 for alpha <= 1)."""
    return (1.0 - alpha) + 2.0 * alpha * np.sin(0.5 * np.asarray(theta, float)) ** 2


def r_solve(ell, alpha, theta):
    """Distance from the focus to the sheet along polar angle theta: the root r
    of |r u| = ell + alpha r u_z, i.e. r (1 - alpha cos theta) = ell."""
    return ell / q_of(alpha, theta)


def q_rel(m):
    """Relative rounding of 1 - alpha cos theta as the code computes it (by
    cancellation), over the patch: a few eps / q at theta_min, where q is least."""
    return 4 * EPS / float(q_of(m.alpha, math.radians(m.theta_min)))


def rho_z(ell, alpha, theta):
    r = r_solve(ell, alpha, theta)
    return r * np.sin(theta), r * np.cos(theta)


def random_mirror(alpha, case, seed):
    """A seeded random ConicMirror for the eccentricity and theta-range case,
    and the generator (for the test's own random draws)."""
    rng = np.random.default_rng([seed, ALPHAS.index(alpha) if alpha in ALPHAS else 99,
                                 MIRROR_CASES.index(case)])
    ell = float(10.0 ** rng.uniform(-2.0, 2.0))
    lim = limit_deg(alpha)
    if case == "default":
        return ConicMirror(alpha, ell), rng
    if case == "band":
        tmin = rng.uniform(lim + 1.0, 150.0)
        tmax = rng.uniform(tmin + 1.0, 179.0)
    elif case == "full":
        tmin = 0.0 if alpha < 1.0 else lim + rng.uniform(0.5, 5.0)
        tmax = 180.0
    elif case == "near_limit":
        if alpha < 1.0:
            tmin, tmax = 0.0, rng.uniform(10.0, 170.0)
        else:
            tmin = lim + rng.uniform(0.01, 0.1)
            tmax = rng.choice([rng.uniform(100.0, 179.0), 180.0])
    elif case == "narrow":
        tmin = rng.uniform(lim + 1.0, 179.0)
        tmax = tmin + 0.5
    else:
        raise AssertionError(case)
    return ConicMirror(alpha, ell, float(tmin), float(tmax)), rng


def sheet_directions(m, rng, n, margin_deg=1e-6, lo=None, hi=None):
    """n random unit directions with polar angle uniform in (lo, hi) degrees
    (default: all of the focus's sheet), azimuth uniform."""
    lo = limit_deg(m.alpha) + margin_deg if lo is None else lo
    hi = 180.0 if hi is None else hi
    th = np.radians(rng.uniform(lo, hi, n))
    return sph(th, rng.uniform(0.0, 2.0 * np.pi, n)), th


def patch_directions(m, rng, n):
    """Directions in the patch: theta uniform in cos over [theta_min, theta_max]
    and in degrees (so that both ends are sampled)."""
    c = rng.uniform(math.cos(math.radians(m.theta_max)), math.cos(math.radians(m.theta_min)), n)
    t = np.r_[np.arccos(c[: n // 2]),
              np.radians(rng.uniform(m.theta_min, m.theta_max, n - n // 2))]
    return sph(t, rng.uniform(0.0, 2.0 * np.pi, n)), t


def patch_size(m):
    """Largest distance of a patch point from the focus (brute force)."""
    t = np.radians(np.linspace(m.theta_min, m.theta_max, 2001))
    return float(np.max(np.abs(r_solve(m.ell, m.alpha, t))))


def mirror_params(fn):
    fn = pytest.mark.parametrize("case", MIRROR_CASES)(fn)
    return pytest.mark.parametrize("alpha", ALPHAS)(fn)


def refine_max(fun, grid, vals):
    """Maximum of fun(theta) near the best of the samples vals = fun(grid): the
    bracket of grid points around it, searched by bounded Brent."""
    i = int(np.argmax(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    res = optimize.minimize_scalar(lambda t: -fun(t), bounds=(lo, hi), method="bounded",
                                   options=dict(xatol=1e-14, maxiter=2000))
    return max(float(vals[i]), -float(res.fun), fun(lo), fun(hi))


# ---------------------------------------------------------------- the module is numpy only

def test_module_imports_neither_mitsuba_nor_drjit():
    code = ("import sys, raycga.geometry.mirror; "
            "bad = [m for m in ('mitsuba', 'drjit') if m in sys.modules]; "
            "sys.exit(f'imported {bad}' if bad else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr + res.stdout


# ---------------------------------------------------------------- the surface

@mirror_params
def test_point_is_on_the_conic_along_the_direction(alpha, case):
    m, rng = random_mirror(alpha, case, 1)
    u, _ = sheet_directions(m, rng, 500)
    scaled = u * 10.0 ** rng.uniform(-3, 3, (len(u), 1))      # any length, same direction
    p = m.point(scaled)
    assert p.shape == u.shape
    rp = np.linalg.norm(p, axis=-1)
    # |p| = ell + alpha p_z, to rounding of |p|
    np.testing.assert_array_less(np.abs(rp - m.ell - alpha * p[:, 2]), 8 * EPS * (1 + alpha) * rp)
    # along u, in front of the focus
    np.testing.assert_allclose(p / rp[:, None], u, atol=1e-14)
    assert np.all(np.sum(p * u, axis=-1) > 0)
    # one direction and a stack of them give the same as the batch
    np.testing.assert_array_equal(m.point(scaled[0]), p[0])
    assert m.point(scaled.reshape(5, 100, 3)).shape == (5, 100, 3)


@pytest.mark.parametrize("alpha", [1.0, 1.5, 3.0])
def test_point_is_nan_off_the_sheet(alpha):
    """Inside the asymptotic cone (theta < acos(1/alpha)) a ray from the focus
    never meets the focus's sheet."""
    m = ConicMirror(alpha, 2.0)
    rng = np.random.default_rng(7)
    th = np.radians(rng.uniform(0.0, limit_deg(alpha) - 1e-6, 200)) if alpha > 1 else np.zeros(3)
    p = m.point(sph(th, rng.uniform(0, 2 * np.pi, th.size)))
    assert np.all(np.isnan(p))


@mirror_params
def test_normal_is_orthogonal_to_the_surface_and_points_away_from_the_focus(alpha, case):
    m, rng = random_mirror(alpha, case, 2)
    _, th = sheet_directions(m, rng, 300, margin_deg=1e-3)
    th = np.clip(th, 1e-3, np.pi - 1e-3)          # the phi tangent vanishes at the poles
    ph = rng.uniform(0, 2 * np.pi, th.size)
    P = lambda t, f: m.point(sph(t, f))                            # noqa: E731
    p = P(th, ph)
    n = m.normal(p)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, rtol=1e-14)
    # central differences along the surface; the step in theta is scaled by
    # 1 - alpha cos theta, the length over which r(theta) varies
    q = 1.0 - alpha * np.cos(th)
    h = 1e-4 * np.minimum(q, 1.0)
    t_th = (P(th + h, ph) - P(th - h, ph)) / (2 * h)[:, None]
    t_ph = (P(th, ph + 1e-5) - P(th, ph - 1e-5)) / 2e-5
    for t in (t_th, t_ph):
        cos = np.abs(np.sum(n * t, axis=-1)) / np.linalg.norm(t, axis=-1)
        assert cos.max() < 1e-6, cos.max()
    # away from the focus (the origin): towards the convex side
    assert np.all(np.sum(n * p, axis=-1) > 0)
    # and towards increasing |p| - ell - alpha p_z (outwards), by a small step
    f = lambda x: np.linalg.norm(x, axis=-1) - m.ell - alpha * x[..., 2]   # noqa: E731
    step = 1e-6 * np.linalg.norm(p, axis=-1, keepdims=True)
    assert np.all(f(p + step * n) > 0) and np.all(f(p - step * n) < 0)


@mirror_params
def test_side_and_on_sheet(alpha, case):
    m, rng = random_mirror(alpha, case, 3)
    u, _ = sheet_directions(m, rng, 400)
    p = m.point(u)
    # s p for a surface point p: |s p| - ell - alpha s p_z = (s - 1) ell
    s = rng.uniform(0.05, 3.0, len(p))
    side = m.side(s[:, None] * p)
    np.testing.assert_allclose(side, (s - 1) * m.ell,
                               atol=16 * EPS * (1 + alpha) * float(np.max(s[:, None] * np.abs(p))))
    assert np.all(m.side(0.999 * p) < 0) and np.all(m.side(1.001 * p) > 0)
    assert m.side(np.zeros(3)) == pytest.approx(-m.ell)                # the focus is inside
    # shrinking towards the focus stays on the focus's side of the sheet boundary
    assert np.all(m.on_sheet(rng.uniform(0.0, 1.0, (len(p), 1)) * p))
    assert np.all(m.on_sheet(p))
    if alpha > 1.0:
        # the other sheet: the points ell y / (1 - alpha y_z) with 1 - alpha y_z < 0
        y, _ = sheet_directions(m, rng, 300, lo=0.0, hi=limit_deg(alpha) - 1e-6)
        po = m.ell * y / (1.0 - alpha * y[:, 2:3])
        rpo = np.linalg.norm(po, axis=-1)
        # |p| = -(ell + alpha p_z)
        np.testing.assert_allclose(rpo, -(m.ell + alpha * po[:, 2]), rtol=1e-9)
        assert not np.any(m.on_sheet(po))
        np.testing.assert_allclose(m.side(po), 2 * rpo, rtol=1e-9)
    if alpha > 0.0:
        zb = -m.ell / alpha                                  # the plane between the sheets
        for dz, want in ((1e-9, True), (-1e-9, False)):
            pts = np.c_[rng.normal(size=(50, 2)) * m.ell, np.full(50, zb + dz * m.ell)]
            assert np.all(m.on_sheet(pts) == want)


@mirror_params
def test_in_patch_against_theta(alpha, case):
    m, rng = random_mirror(alpha, case, 4)
    v = rng.normal(size=(4000, 3)) * 10.0 ** rng.uniform(-3, 3, (4000, 1))
    # and directions concentrated around both ends of the patch
    for t in (m.theta_min, m.theta_max):
        th = np.radians(np.clip(t + rng.uniform(-1e-3, 1e-3, 500), 0, 180))
        v = np.r_[v, sph(th, rng.uniform(0, 2 * np.pi, th.size))]
    t = theta_deg_of(v)
    want = (t >= m.theta_min) & (t <= m.theta_max)
    clear = (np.abs(t - m.theta_min) > 1e-9) & (np.abs(t - m.theta_max) > 1e-9)
    got = m.in_patch(v)
    np.testing.assert_array_equal(got[clear], want[clear])
    # points of the surface: as their directions
    ok = ~np.isnan(m.point(v)).any(axis=-1)
    np.testing.assert_array_equal(m.in_patch(m.point(v[ok]))[clear[ok]], want[ok][clear[ok]])
    assert not m.in_patch(np.zeros(3))


# ---------------------------------------------------------------- the slab form of the patch

@mirror_params
def test_patch_z_slab_is_the_theta_range_on_the_sheet(alpha, case):
    m, rng = random_mirror(alpha, case, 5)
    lo, hi = m.patch_z()
    u, th = sheet_directions(m, rng, 4000)
    # and many directions right at both ends of the patch
    for t in (m.theta_min, m.theta_max):
        tt = np.radians(np.clip(t + rng.uniform(-1e-4, 1e-4, 1000), limit_deg(alpha) + 1e-7, 180))
        u, th = np.r_[u, sph(tt, rng.uniform(0, 2 * np.pi, tt.size))], np.r_[th, tt]
    p = m.ell * u / (1.0 - alpha * u[:, 2:3])          # the sheet's points (independent of point())
    t = np.degrees(th)
    in_theta = (t >= m.theta_min) & (t <= m.theta_max)
    in_slab = (p[:, 2] >= lo) & (p[:, 2] <= hi)
    clear = (np.abs(t - m.theta_min) > 1e-7) & (np.abs(t - m.theta_max) > 1e-7)
    np.testing.assert_array_equal(in_slab[clear], in_theta[clear])
    # the bounds are exactly "none" at the vertices
    if m.theta_min == 0.0:
        assert hi == math.inf
    else:
        assert math.isfinite(hi)
    vertex_z = -m.ell / (1.0 + alpha)                    # theta = 180: |z| = ell + alpha z, z < 0
    if m.theta_max == 180.0:
        # no lower bound on the sheet: the slab reaches the plane between the
        # sheets (below the vertex, which rounding cannot then cut)
        assert lo <= vertex_z
        if alpha > 0:
            assert lo == pytest.approx(-m.ell / alpha, rel=1e-15)
        else:
            assert lo == -math.inf
    else:
        assert lo > vertex_z
    if alpha > 1.0:
        # the hyperboloid's other sheet is never in the slab
        y, _ = sheet_directions(m, rng, 2000, lo=0.0, hi=limit_deg(alpha) - 1e-7)
        po = m.ell * y / (1.0 - alpha * y[:, 2:3])
        assert not np.any((po[:, 2] >= lo) & (po[:, 2] <= hi))


# ---------------------------------------------------------------- sizes against brute force

def _grid_theta(m, n):
    return np.radians(np.linspace(m.theta_min, m.theta_max, n))


@mirror_params
def test_unit_extent_against_brute_force(alpha, case):
    m, _ = random_mirror(alpha, case, 6)
    rho_max, z_min, z_max = m.unit_extent()
    th = _grid_theta(m, 200001)
    rho, z = rho_z(m.ell, alpha, th)
    L = patch_size(m)
    best = refine_max(lambda t: float(rho_z(m.ell, alpha, t)[0]), th, rho)
    tol = 1e-13 + q_rel(m)
    assert rho_max >= rho.max() * (1 - tol) - 4 * EPS * L
    assert rho_max == pytest.approx(best, rel=tol + 1e-12, abs=4 * EPS * L)
    assert z_min == pytest.approx(z.min(), rel=tol, abs=4 * EPS * L)
    assert z_max == pytest.approx(z.max(), rel=tol, abs=4 * EPS * L)


@mirror_params
def test_support_against_brute_force(alpha, case):
    m, rng = random_mirror(alpha, case, 7)
    th = _grid_theta(m, 1201)
    ph = np.linspace(0, 2 * np.pi, 181)
    P = m.ell * sph(th[:, None], ph[None, :]) / q_of(alpha, th)[:, None, None]
    P = P.reshape(-1, 3)
    L = patch_size(m)
    axes = np.r_[np.eye(3), -np.eye(3)]
    ws = np.r_[axes, rng.normal(size=(10, 3)) * rng.uniform(0.1, 10, (10, 1))]
    thf = _grid_theta(m, 20001)
    rho, z = rho_z(m.ell, alpha, thf)
    for w in ws:
        got = m.support(w)
        scale = np.linalg.norm(w) * L
        tol = 8 * EPS * scale + q_rel(m) * scale
        assert got >= (P @ w).max() - tol, (w, got)                       # an upper bound
        # over the circle of polar angle theta, w . p peaks at
        # w_z z + max_phi rho (w_x cos phi + w_y sin phi) = w_z z + |w_xy| rho
        s = math.hypot(w[0], w[1])
        def f(t):
            rho_t, z_t = rho_z(m.ell, alpha, t)
            return float(w[2] * z_t + s * rho_t)
        best = refine_max(f, thf, w[2] * z + s * rho)
        assert got == pytest.approx(best, rel=1e-11, abs=tol), (w, got, best)
    assert m.support(np.zeros(3)) == 0.0


def _area_reference(m):
    """The area of the surface of revolution rho(z) between the patch's
    heights: A = 2 pi int rho sqrt(1 + rho'^2) dz = 2 pi int sqrt(rho^2 +
    (rho rho')^2) dz with rho^2 = (ell + alpha z)^2 - z^2 (from |p| = ell +
    alpha p_z), so rho rho' = alpha (ell + alpha z) - z: no polar form, no
    theta, finite at the vertices."""
    a, ell = m.alpha, m.ell
    zs = [ell * math.cos(math.radians(t)) / float(q_of(a, math.radians(t)))
          for t in (m.theta_max, m.theta_min)]
    # rho^2 = ell^2 + 2 alpha ell z + (alpha^2 - 1) z^2, rho rho' = alpha ell + (alpha^2 - 1) z
    # (expanded: no cancellation of large terms far up the paraboloid)
    e = (a - 1.0) * (a + 1.0)
    g = lambda z: math.sqrt(max(ell * ell + 2 * a * ell * z + e * z * z, 0.0)   # noqa: E731
                            + (a * ell + e * z) ** 2)
    pts = np.linspace(zs[0], zs[1], 65)
    return 2 * math.pi * sum(integrate.quad(g, x0, x1, epsabs=0, epsrel=1e-13, limit=200)[0]
                             for x0, x1 in zip(pts[:-1], pts[1:]))


@mirror_params
def test_surface_area_against_an_independent_integral(alpha, case):
    m, _ = random_mirror(alpha, case, 8)
    assert m.surface_area() == pytest.approx(_area_reference(m), rel=1e-10 + 2 * q_rel(m))


@pytest.mark.parametrize("seed", range(4))
def test_surface_area_closed_forms(seed):
    """Sphere: a zone of height h has area 2 pi ell h.  Paraboloid: from
    A = 2 pi ell^2 int sqrt(2 (1 - c)) / (1 - c)^3 dc over c = cos theta,
    A = (4 sqrt(2) / 3) pi ell^2 [(1 - c_max)^-3/2 - (1 - c_min)^-3/2]."""
    rng = np.random.default_rng(seed)
    ell = 10 ** rng.uniform(-2, 2)
    t0 = rng.uniform(0.5, 90)
    t1 = rng.choice([180.0, rng.uniform(t0 + 1, 180)])
    c0, c1 = math.cos(math.radians(t0)), math.cos(math.radians(t1))
    sphere = ConicMirror(0.0, ell, t0, t1)
    assert sphere.surface_area() == pytest.approx(2 * math.pi * ell * ell * (c0 - c1), rel=1e-12)
    para = ConicMirror(1.0, ell, t0, t1)
    want = 4 * math.sqrt(2) / 3 * math.pi * ell ** 2 * ((1 - c0) ** -1.5 - (1 - c1) ** -1.5)
    assert para.surface_area() == pytest.approx(want, rel=1e-12)
    # the whole sphere, and a hemisphere
    assert ConicMirror(0.0, ell, 0.0, 180.0).surface_area() == pytest.approx(4 * math.pi * ell ** 2,
                                                                              rel=1e-13)
    assert ConicMirror(0.0, ell, 90.0, 180.0).surface_area() == pytest.approx(
        2 * math.pi * ell ** 2, rel=1e-13)


@pytest.mark.parametrize("alpha", [1.5, 3.0])
@pytest.mark.parametrize("delta", [1e-2, 1e-3])
def test_surface_area_near_the_asymptotic_cone(alpha, delta):
    m = ConicMirror(alpha, 1.0, limit_deg(alpha) + delta, 180.0)
    assert m.surface_area() == pytest.approx(_area_reference(m), rel=1e-9)


# ---------------------------------------------------------------- foci and reflection

@mirror_params
def test_second_focus_by_the_focal_property(alpha, case):
    m, rng = random_mirror(alpha, case, 9)
    f2 = m.second_focus()
    assert second_focus(alpha, m.ell) == f2
    assert m.focal_distance() == abs(f2)
    if alpha == 1.0:
        assert f2 == math.inf and m.focal_distance() == math.inf
        return
    u, _ = sheet_directions(m, rng, 500, margin_deg=1e-2)
    p = m.ell * u / (1.0 - alpha * u[:, 2:3])
    d1 = np.linalg.norm(p, axis=-1)
    d2 = np.linalg.norm(p - np.array([0.0, 0.0, f2]), axis=-1)
    L = d1.max()
    if alpha < 1.0:
        # the ellipse: the sum of the distances to the foci is constant, the
        # vertex-to-vertex length r(0) + r(pi) (solving |p| = ell + alpha p_z on the axis)
        major = m.ell / (1 - alpha) + m.ell / (1 + alpha)
        np.testing.assert_allclose(d1 + d2, major, rtol=0, atol=64 * EPS * L)
        assert f2 >= 0 and (alpha == 0 or f2 > 0)       # on +z (the centre for the sphere)
        assert np.all(m.side(np.array([0, 0, f2])) < 0)  # inside, with the focus
    else:
        # the hyperbola: the difference is constant, the distance between the
        # vertices of the two sheets on the axis, ell/(alpha-1) - ell/(alpha+1)
        gap = m.ell / (alpha - 1) - m.ell / (alpha + 1)
        np.testing.assert_allclose(d2 - d1, gap, rtol=0, atol=64 * EPS * L)
        assert f2 < 0                                    # on -z
        assert np.all(m.side(np.array([0, 0, f2])) > 0)  # on the convex side


@mirror_params
def test_reflection_through_the_second_focus(alpha, case):
    m, rng = random_mirror(alpha, case, 10)
    u, _ = patch_directions(m, rng, 500)
    y = u / np.linalg.norm(u, axis=-1, keepdims=True)
    p = m.point(y)
    np.testing.assert_allclose(sphere_to_conic(y, alpha) * m.ell, p, rtol=1e-13,
                               atol=1e-13 * np.abs(p).max())
    n = conic_normal(y, alpha)
    np.testing.assert_allclose(n, m.normal(p), atol=1e-12)
    d = reflect(y, n)
    # a reflection: the length is kept, the normal component flips, d - y is along n
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0, rtol=1e-13)
    np.testing.assert_allclose(np.sum(d * n, -1), -np.sum(y * n, -1), atol=1e-13)
    np.testing.assert_allclose(np.cross(d - y, n), 0.0, atol=1e-13)
    if alpha == 1.0:
        want = np.broadcast_to([0.0, 0.0, 1.0], d.shape)           # parallel to the axis, +z
    elif alpha == 0.0:
        want = -y                                                  # back through the centre
    else:
        f2 = np.array([0.0, 0.0, m.second_focus()])
        # ellipse: towards the second focus; hyperbola: away from it (it is virtual)
        want = (f2 - p) if alpha < 1.0 else (p - f2)
        want = want / np.linalg.norm(want, axis=-1, keepdims=True)
    np.testing.assert_allclose(d, want, atol=1e-9)


def test_polar_radius_and_its_derivative():
    rng = np.random.default_rng(11)
    for alpha in ALPHAS:
        lim = math.radians(limit_deg(alpha))
        t = rng.uniform(lim + 0.05, math.pi, 200)
        r, dr = polar_radius(np.cos(t), np.sin(t), alpha)
        # r solves |r u| = 1 + alpha r u_z for the unit vector u at theta
        u = sph(t, 0.0)
        np.testing.assert_allclose(r, 1 + alpha * r * u[:, 2], rtol=1e-13)
        h = 1e-6
        rp = polar_radius(np.cos(t + h), np.sin(t + h), alpha)[0]
        rm = polar_radius(np.cos(t - h), np.sin(t - h), alpha)[0]
        np.testing.assert_allclose(dr, (rp - rm) / (2 * h), rtol=1e-6, atol=1e-9 * np.abs(r).max())
        assert isinstance(polar_radius(0.5, math.sqrt(0.75), alpha)[0], float)
        m = ConicMirror(alpha, 3.0)
        np.testing.assert_allclose(m.polar_r(t), 3.0 * r, rtol=1e-15)
        rho, z = m.profile(t)
        np.testing.assert_allclose(np.hypot(rho, z), 3.0 * r, rtol=1e-14)
        np.testing.assert_allclose(np.arctan2(rho, z), t, atol=1e-12)
        np.testing.assert_allclose(m.z_of_cos(np.cos(t)), z, rtol=1e-13,
                                   atol=1e-13 * np.abs(z).max())


@mirror_params
def test_rim_and_angles(alpha, case):
    m, _ = random_mirror(alpha, case, 12)
    t0 = math.radians(m.theta_min)
    rim = m.ell * math.sin(t0) / float(q_of(alpha, t0))
    assert m.rim_radius() == pytest.approx(rim, rel=1e-14 + q_rel(m), abs=1e-300)
    assert m.cos_max() == pytest.approx(math.cos(t0), abs=1e-16)
    assert m.cos_min() == pytest.approx(math.cos(math.radians(m.theta_max)), abs=1e-16)
    lim = m.theta_limit(alpha)
    if alpha >= 1:
        assert alpha * math.cos(lim) == pytest.approx(1.0, rel=1e-15)   # 1 - alpha cos = 0
    else:
        assert lim == 0.0


@pytest.mark.parametrize("alpha", ALPHAS)
def test_default_theta_min(alpha):
    """A quarter of the way from the asymptotic cone (0 for alpha < 1) to 180."""
    lim = limit_deg(alpha)
    want = lim + (180 - lim) / 4
    assert ConicMirror.default_theta_min_deg(alpha) == pytest.approx(want, rel=1e-15)
    m = ConicMirror(alpha, 1.0)
    assert m.theta_min == ConicMirror.default_theta_min_deg(alpha) and m.theta_max == 180.0
    if alpha <= 1.0:
        assert want == 45.0
    assert ConicMirror.default_theta_min_deg(2.0) == pytest.approx(90.0, rel=1e-15)


# ---------------------------------------------------------------- the default field of view

def _cameras(m, rng):
    """Camera positions in front of the whole patch: below its lowest point
    looking +z, above its highest looking -z, on and off the axis, and the
    second focus when it qualifies."""
    _, z_lo, z_hi = m.unit_extent()
    L = patch_size(m)
    cams = []
    for _ in range(3):
        off = rng.normal(size=2) * L * rng.choice([0.0, 0.3])
        below = min(z_lo, 0.0) - rng.uniform(0.05, 3.0) * L
        above = max(z_hi, 0.0) + rng.uniform(0.05, 3.0) * L
        cams += [[off[0], off[1], below], [off[0], off[1], above]]
    f2 = m.second_focus()
    if math.isfinite(f2) and f2 != 0.0 and (z_hi < f2 if f2 > 0 else z_lo > f2):
        cams.append([0.0, 0.0, f2])
    return np.array(cams)


@mirror_params
def test_default_fov_fits_the_silhouette_exactly(alpha, case):
    m, rng = random_mirror(alpha, case, 13)
    th = _grid_theta(m, 2001)
    ph = np.linspace(0, 2 * np.pi, 73)                      # includes 0 and pi
    P = (m.ell * sph(th[:, None], ph[None, :]) / q_of(alpha, th)[:, None, None]).reshape(-1, 3)
    thf = _grid_theta(m, 20001)
    rho, z = rho_z(m.ell, alpha, thf)
    for c in _cameras(m, rng):
        look = 1.0 if c[2] < 0 else -1.0
        depth = look * (P[:, 2] - c[2])
        assert np.all(depth > 0)
        # the image's half-width in the camera's x (= local x) per unit depth
        x_img = np.abs(P[:, 0] - c[0]) / depth
        tan_half = math.tan(math.radians(m.default_fov(c)) / 2)
        assert tan_half >= x_img.max() * (1 - 1e-12 - q_rel(m))          # everything fits
        # over a circle, |p_x - c_x| peaks at rho + |c_x| (phi = 0 or pi)
        f = lambda t: float((rho_z(m.ell, alpha, t)[0] + abs(c[0]))    # noqa: E731
                            / (look * (rho_z(m.ell, alpha, t)[1] - c[2])))
        best = refine_max(f, thf, (rho + abs(c[0])) / (look * (z - c[2])))
        assert tan_half == pytest.approx(best, rel=1e-10 + q_rel(m)), (c, tan_half, best)


def test_default_fov_errors():
    m = ConicMirror(0.5, 1.0, 45.0, 180.0)
    _, z_lo, z_hi = m.unit_extent()
    with pytest.raises(ValueError, match=r"^camera_position:"):
        m.default_fov([0.1, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"^fov:"):                 # the camera is in the slab
        m.default_fov([0.0, 0.0, 0.5 * z_hi])
    with pytest.raises(ValueError, match=r"^fov:"):                 # 180 degrees or more
        m.default_fov([1e12, 0.0, z_lo - 1.0])


# ---------------------------------------------------------------- solve_mirror

def _quantities(kind, a, ell, tmin):
    """Eccentricity, semi-latus rectum, focal distance and rim radius of a
    mirror, from the conic's vertices on the axis and its rim circle (solving
    |p| = ell + alpha p_z, or |p| = -(ell + alpha p_z) on the other sheet)."""
    if kind == "spheroid":
        v1, v2 = ell / (1 - a), -ell / (1 + a)          # the two vertices of the ellipse
    else:
        v1, v2 = -ell / (1 + a), -ell / (a - 1)         # the vertices of the two sheets
    centre = 0.5 * (v1 + v2)                             # midway between the foci
    t = math.radians(tmin)
    rim = ell * math.sin(t) / (1 - a * math.cos(t))
    return dict(eccentricity=a, semi_latus_rectum=ell, focal_distance=2 * abs(centre),
                rim_radius=rim)


PAIRS = [("eccentricity", "semi_latus_rectum"), ("eccentricity", "focal_distance"),
         ("eccentricity", "rim_radius"), ("semi_latus_rectum", "focal_distance"),
         ("semi_latus_rectum", "rim_radius"), ("focal_distance", "rim_radius")]


@pytest.mark.parametrize("pair", PAIRS, ids=["+".join(k[:3] for k in p) for p in PAIRS])
@pytest.mark.parametrize("kind,alpha", [("spheroid", 0.3), ("spheroid", 0.9),
                                        ("hyperboloid", 1.5), ("hyperboloid", 3.0)])
@pytest.mark.parametrize("seed", range(3))
def test_solve_mirror_round_trip(kind, alpha, pair, seed):
    rng = np.random.default_rng([seed, int(alpha * 10), PAIRS.index(pair)])
    ell = 10 ** rng.uniform(-2, 2)
    if kind == "spheroid":
        tmin = rng.choice([rng.uniform(10, 75), rng.uniform(105, 170)])
    else:
        tmin = rng.uniform(max(limit_deg(alpha), 90.0) + 10, 170)
    q = _quantities(kind, alpha, ell, tmin)
    a2, ell2, tmin2 = solve_mirror(kind, theta_min=tmin, **{k: q[k] for k in pair})
    assert (a2, ell2, tmin2) == pytest.approx((alpha, ell, tmin), rel=1e-9)
    q2 = _quantities(kind, a2, ell2, tmin2)
    for k in q:
        assert q2[k] == pytest.approx(q[k], rel=1e-9), k
    m = ConicMirror(a2, ell2, tmin2)
    assert m.focal_distance() == pytest.approx(q["focal_distance"], rel=1e-9)
    assert m.rim_radius() == pytest.approx(q["rim_radius"], rel=1e-9)


@pytest.mark.parametrize("kind,alpha", [("spheroid", 0.3), ("spheroid", 0.9),
                                        ("hyperboloid", 1.5), ("hyperboloid", 3.0)])
def test_solve_mirror_default_theta_min(kind, alpha):
    """Without theta_min the rim is at the plugins' default for the solved
    eccentricity."""
    ell = 2.5
    lim = limit_deg(alpha)
    tdef = lim + (180 - lim) / 4
    q = _quantities(kind, alpha, ell, tdef)
    for pair in [("eccentricity", "semi_latus_rectum"), ("eccentricity", "rim_radius"),
                 ("semi_latus_rectum", "focal_distance"), ("focal_distance", "rim_radius")]:
        if kind == "hyperboloid" and pair == ("focal_distance", "rim_radius"):
            continue                     # theta_min moves with alpha: not always unique
        a2, ell2, tmin2 = solve_mirror(kind, **{k: q[k] for k in pair})
        assert (a2, ell2, tmin2) == pytest.approx((alpha, ell, tdef), rel=1e-9), pair


def test_solve_mirror_defaults():
    assert solve_mirror("hyperboloid") == pytest.approx((2.0, 1.0, 90.0))
    assert solve_mirror("spheroid") == pytest.approx((0.5, 1.0, 45.0))
    a, ell, _ = solve_mirror("hyperboloid", semi_latus_rectum=3.0)
    assert (a, ell) == (2.0, 3.0)
    a, ell, _ = solve_mirror("spheroid", focal_distance=2.0)
    assert a == 0.5 and 2 * a * ell / (1 - a * a) == pytest.approx(2.0)


@pytest.mark.parametrize("kwargs,name", [
    (dict(kind="paraboloid"), "kind"),
    (dict(kind="hyperboloid", eccentricity=0.5), "eccentricity"),
    (dict(kind="hyperboloid", eccentricity=1.0), "eccentricity"),
    (dict(kind="spheroid", eccentricity=1.0), "eccentricity"),
    (dict(kind="spheroid", eccentricity=float("nan")), "eccentricity"),
    (dict(kind="spheroid", semi_latus_rectum=-1.0), "semi_latus_rectum"),
    (dict(kind="spheroid", focal_distance=0.0), "focal_distance"),
    (dict(kind="hyperboloid", rim_radius=float("inf")), "rim_radius"),
    (dict(kind="hyperboloid", eccentricity=2.0, semi_latus_rectum=1.0, rim_radius=1.0),
     "rim_radius"),
    (dict(kind="hyperboloid", semi_latus_rectum=1.0, focal_distance=1.0, rim_radius=1.0),
     "rim_radius"),
    # |sin t / (1 - alpha cos t)| < 1 / (1 - cos t) ... the rim cannot be 1000 ell at 100 degrees
    (dict(kind="spheroid", semi_latus_rectum=1.0, rim_radius=1000.0, theta_min=100.0),
     "rim_radius"),
    (dict(kind="hyperboloid", eccentricity=2.0, rim_radius=1.0, theta_min=50.0), "theta_min"),
])
def test_solve_mirror_errors_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        solve_mirror(**kwargs)


# ---------------------------------------------------------------- the constructor's checks

@pytest.mark.parametrize("args,name", [
    ((-0.1, 1.0), "eccentricity"),
    ((float("nan"), 1.0), "eccentricity"),
    ((float("inf"), 1.0), "eccentricity"),
    ((0.5, 0.0), "semi_latus_rectum"),
    ((0.5, -2.0), "semi_latus_rectum"),
    ((0.5, float("nan")), "semi_latus_rectum"),
    ((0.5, float("inf")), "semi_latus_rectum"),
    ((0.5, 1.0, -1.0), "theta_min"),
    ((1.0, 1.0, 0.0), "theta_min"),                  # the paraboloid's theta = 0 is at infinity
    ((2.0, 1.0, 60.0), "theta_min"),                 # on the asymptotic cone
    ((2.0, 1.0, 30.0), "theta_min"),
    ((3.0, 1.0, float("nan")), "theta_min"),
    ((0.5, 1.0, float("-inf")), "theta_min"),
    ((0.5, 1.0, float("inf")), "theta_min"),         # no theta_max can make it valid
    ((2.0, 1.0, float("inf")), "theta_min"),
    ((0.5, 1.0, 200.0), "theta_min"),
    ((0.5, 1.0, 180.0), "theta_min"),
    ((0.5, 1.0, 10.0, 190.0), "theta_max"),
    ((0.5, 1.0, 10.0, 10.0), "theta_max"),
    ((0.5, 1.0, 100.0, 90.0), "theta_max"),
    ((2.0, 1.0, 100.0, float("nan")), "theta_max"),
    ((2.0, 1.0, 100.0, float("inf")), "theta_max"),
])
def test_constructor_errors_name_the_parameter(args, name):
    with pytest.raises(ValueError, match=rf"^{name}:") as info:
        ConicMirror(*args)
    if name.startswith("theta"):
        # the message states the admissible range and echoes both values
        msg = str(info.value)
        assert "theta_min < theta_max <= 180" in msg and "got theta_min" in msg


@pytest.mark.parametrize("args", [(0.0, 1.0, 0.0, 180.0), (0.5, 1.0, 0.0, 1e-9),
                                  (0.99, 1e-3, 179.0, 180.0), (1.0, 1.0, 1e-9, 180.0),
                                  (2.0, 1.0, 60.000001), (3.0, 1e3)])
def test_constructor_accepts_the_edges(args):
    m = ConicMirror(*args)
    assert isinstance(m.alpha, float) and isinstance(m.theta_min, float)

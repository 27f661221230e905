"""§4: the conic transform, its properties (§4.1), intersection (§4.2), reflection (§4.3)."""

import numpy as np
import pytest

from raycga.cga.conformal import G41, e1, n, nbar, up, down, line, plane, sphere, circle
from raycga.cga.rotors import (rotation, translation, dilation, rotor_from_matrix, rotor_exp,
                               bivector)
from raycga.cga.conic import (conic_matrix, conic_transform, conic_transform_inverse,
                              conic_point, conic_point_inverse, unit_sphere, intersect_conic,
                              conic_ray_hits, ConicHits, PAPER_FROM_LOCAL, paper_from_local,
                              local_from_paper)

ALPHAS = [0.0, 0.3, 0.8, 1.0, 1.5, 3.0]


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def sphere_points(rng, k):
    return unit(rng.normal(size=(k, 3)))


@pytest.mark.parametrize("alpha", ALPHAS)
def test_conic_transform_definition_from_the_algebra(alpha):
    """C(X) = beta[X + alpha/2 (X.e1) ^ nbar], normalised C.n = -1, is x/(1 - alpha x1)."""
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 3))
    X = up(x)
    C = X + ((X | e1) ^ nbar) * (alpha / 2)                     # §4, beta = 1
    np.testing.assert_allclose(conic_transform(X, alpha).data, C.data, atol=1e-13)
    beta = -1.0 / (C | n).scalar_part()                          # C . n = -1
    Cn = C * beta
    np.testing.assert_allclose((Cn | n).scalar_part(), -1, atol=1e-13)
    # spatial part of C after normalisation, read directly (no down())
    np.testing.assert_allclose(Cn.data[:, 1:4], x / (1 - alpha * x[:, :1]), rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(down(C), x / (1 - alpha * x[:, :1]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(conic_point(x, alpha), x / (1 - alpha * x[:, :1]))
    # the inverse: y -> y / (1 + alpha y1)
    y = rng.normal(size=(200, 3))
    np.testing.assert_allclose(down(conic_transform_inverse(up(y), alpha)),
                               y / (1 + alpha * y[:, :1]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(conic_point_inverse(conic_point(x, alpha), alpha), x,
                               atol=1e-9)
    # the paper's set for X in S (unit sphere): 1/(1 - a cos th)(n/2 + x) - nbar/2
    s = sphere_points(rng, 50)
    xs = G41.vector(np.c_[s, np.zeros((50, 2))])
    Cs = conic_transform(up(s), alpha)
    Cs = Cs * (-1.0 / (Cs | n).scalar_part())
    ref = (n * 0.5 + xs) * (1 / (1 - alpha * s[:, 0])) - nbar * 0.5
    np.testing.assert_allclose(Cs.data, ref.data, rtol=1e-12, atol=1e-12)


def test_conic_matrix_is_linear_det1_and_inverse():
    for a in ALPHAS:
        K = conic_matrix(a)
        assert np.isclose(np.linalg.det(K), 1.0)
        np.testing.assert_allclose(K @ conic_matrix(-a), np.eye(5), atol=1e-15)
        np.testing.assert_allclose(K @ n.data[1:6], n.data[1:6])        # C(n) = n
        np.testing.assert_allclose(K @ nbar.data[1:6], nbar.data[1:6])  # C(nbar) = nbar


@pytest.mark.parametrize("alpha", [0.3, 1.0, 2.0])
def test_sec41_outer_products_preserved_flats_stay_flats(alpha):
    rng = np.random.default_rng(2)
    k = 40
    V = [G41.vector(rng.normal(size=(k, 5))) for _ in range(4)]
    C = lambda X: conic_transform(X, alpha)
    np.testing.assert_allclose(C(V[0] ^ V[1]).data, (C(V[0]) ^ C(V[1])).data, atol=1e-12)
    np.testing.assert_allclose(C(V[0] ^ V[1] ^ V[2] ^ V[3]).data,
                               (C(V[0]) ^ C(V[1]) ^ C(V[2]) ^ C(V[3])).data, atol=1e-11)
    # not the inner / geometric product
    assert np.abs(C(V[0] | V[1]).data - (C(V[0]) | C(V[1])).data).max() > 1e-3
    p = rng.normal(size=(3, k, 3))
    X = [up(p[i]) for i in range(3)]
    L, Phi = line(X[0], X[1]), plane(X[0], X[1], X[2])
    for F in (L, Phi):
        CF = C(F)
        assert np.abs((CF ^ n).data).max() < 1e-12          # still contains n: a flat
    # the image line passes through the images of the points
    y = conic_point(p, alpha)
    s = rng.uniform(-2, 2, (k, 1))
    on = up(y[0] + s * (y[1] - y[0])) ^ C(L)
    assert np.abs(on.data).max() < 1e-9 * np.abs(C(L).data).max()
    # round objects are not flats
    assert np.abs((C(circle(*X)) ^ n).data).max() > 1e-3


def test_sec41_directions_from_origin_preserved():
    rng = np.random.default_rng(3)
    for a in ALPHAS:
        x = rng.normal(size=(100, 3)) * 0.3
        y = down(conic_transform(up(x), a))
        np.testing.assert_allclose(np.cross(x, y), 0, atol=1e-12)
        assert np.all(np.sum(x * y, 1) * (1 - a * x[:, 0]) > 0)
        # the displayed formula for a point on an axis e1: a1/(1 - alpha a1) e1
        a1 = rng.normal(size=20) * 0.3
        y1 = down(conic_transform(up(np.c_[a1, 0 * a1, 0 * a1]), a))
        np.testing.assert_allclose(y1[:, 0], a1 / (1 - a * a1), rtol=1e-12)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_sec4_unit_sphere_maps_onto_the_conic(alpha):
    rng = np.random.default_rng(4)
    s = sphere_points(rng, 500)
    s = s[1 - alpha * s[:, 0] > 1e-3]
    y = down(conic_transform(up(s), alpha))
    r = np.linalg.norm(y, axis=1)
    np.testing.assert_allclose(r - alpha * y[:, 0], 1.0, atol=1e-11 * r.max())
    if alpha == 0:
        np.testing.assert_allclose(r, 1, atol=1e-14)
    elif alpha < 1:  # ellipse: foci at 0 and 2 alpha a e1, sum of distances 2a
        a = 1 / (1 - alpha ** 2)
        d2 = np.linalg.norm(y - np.array([2 * alpha * a, 0, 0]), axis=1)
        np.testing.assert_allclose(r + d2, 2 * a, rtol=1e-12)
    elif alpha == 1:  # the paraboloid of §4
        np.testing.assert_allclose(2 * y[:, 0], y[:, 1] ** 2 + y[:, 2] ** 2 - 1,
                                   atol=1e-10 * r.max() ** 2)
    else:  # hyperbola branch: foci 0 and -2 alpha/(alpha^2 - 1) e1, |d1 - d2| = 2|a|
        a = 1 / (alpha ** 2 - 1)
        d2 = np.linalg.norm(y + np.array([2 * alpha * a, 0, 0]), axis=1)
        np.testing.assert_allclose(np.abs(r - d2), 2 * a, rtol=1e-10)
    # Sigma = F(e1)^F(e2)^F(e3)^F(-e1) is the unit sphere
    S = unit_sphere()
    assert np.abs((up(s) ^ S).data).max() < 1e-12
    assert np.abs((up(1.1 * s) ^ S).data).min(axis=-1).min() >= 0
    assert np.all(np.abs((up(1.1 * s) ^ S).data).max(axis=-1) > 1e-3)


# ------------------------------------------------------- independent reference
# These work in raycga's local frame (mirror axis +z), as intersect_conic does.
EZ = np.array([0.0, 0.0, 1.0])


def brute_roots(o_loc, d_loc, alpha, ell):
    """Nearest positive root of |p| - alpha p_z - ell on the ray, by bracketing.

    Written independently of the algebra: sign changes on a fine grid, then
    60 bisection steps per bracket (float64).
    """
    g = lambda p: np.linalg.norm(p, axis=-1) - alpha * p[..., 2] - ell
    ts = np.concatenate([np.linspace(0.0, 20.0, 6000, endpoint=False),
                         np.geomspace(20.0, 1e7, 3000)])
    samples = ts.size
    vals = g(o_loc[:, None, :] + ts[None, :, None] * d_loc[:, None, :])
    change = np.sign(vals[:, :-1]) * np.sign(vals[:, 1:]) <= 0
    change &= ~((vals[:, :-1] == 0) & (np.arange(samples - 1) == 0))
    has = np.any(change, axis=1)
    first = np.argmax(change, axis=1)
    lo, hi = ts[first].copy(), ts[first + 1].copy()
    glo = g(o_loc + lo[:, None] * d_loc)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        gm = g(o_loc + mid[:, None] * d_loc)
        left = np.sign(gm) == np.sign(glo)
        lo = np.where(left, mid, lo)
        glo = np.where(left, gm, glo)
        hi = np.where(left, hi, mid)
    return has, 0.5 * (lo + hi)


def random_rigid(rng):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q *= np.sign(np.linalg.det(Q))
    M = np.eye(4)
    M[:3, :3] = Q
    M[:3, 3] = rng.normal(size=3)
    return M


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("placement", ["identity", "matrix", "rotor"])
def test_intersect_conic_matches_root_finder(alpha, placement):
    rng = np.random.default_rng(int(alpha * 10) + {"identity": 0, "matrix": 100, "rotor": 200}[placement])
    k = 400
    ell = rng.uniform(0.5, 2.0)
    M = np.eye(4) if placement == "identity" else random_rigid(rng)
    to_local = None if placement == "identity" else (M if placement == "matrix"
                                                     else rotor_from_matrix(M))
    Minv = np.linalg.inv(M)
    o_loc = rng.uniform(-3, 3, (k, 3))
    d_loc = unit(rng.normal(size=(k, 3)))
    # half of the rays aimed at points near the focus, so that many hit
    aim = rng.uniform(-ell, ell, (k // 2, 3))
    d_loc[: k // 2] = unit(aim - o_loc[: k // 2])
    o = o_loc @ Minv[:3, :3].T + Minv[:3, 3]
    d = d_loc @ Minv[:3, :3].T
    res = intersect_conic(o, d, alpha, ell, to_local)
    assert isinstance(res, ConicHits)
    hit, t, p, nrm, refl = res.hit, res.t, res.points, res.normals, res.reflected
    has, t_ref = brute_roots(o_loc, d_loc, alpha, ell)
    # rays the grid cannot resolve (double roots within one cell) are near-tangent
    agree = hit == has
    assert agree.mean() >= 0.995, np.flatnonzero(~agree)
    both = hit & has
    assert both.sum() > 100
    np.testing.assert_allclose(t[both], t_ref[both], atol=1e-9, rtol=1e-10)
    np.testing.assert_allclose(p[both], o[both] + t[both, None] * d[both], atol=1e-9)
    assert np.all(np.isinf(t[~hit])) and np.all(np.isnan(p[~hit]))
    # normals: gradient of |y| - alpha y_z in local coordinates, rotated to world
    y = p[both] @ M[:3, :3].T + M[:3, 3]
    grad = unit(unit(y) - alpha * EZ)
    np.testing.assert_allclose(nrm[both], grad @ M[:3, :3], atol=1e-9)
    # reflection: d - 2 (d.n) n
    du = unit(d[both])
    nn = nrm[both]
    np.testing.assert_allclose(refl[both], du - 2 * np.sum(du * nn, 1)[:, None] * nn, atol=1e-9)


def test_sec42_points_lie_on_line_and_conic_and_sec43_plane_is_tangent():
    rng = np.random.default_rng(9)
    k = 100
    alpha = 0.6
    V = rotor_exp(bivector(s=rng.normal(size=3), t=rng.normal(size=3)))
    o = rng.uniform(-1, 1, (k, 3))
    d = unit(rng.normal(size=(k, 3)))
    res = conic_ray_hits(o, d, alpha, V)
    h = res.hit
    assert h.sum() > 20
    L = line(up(o), up(o + d))
    for c in range(2):
        ok = np.isfinite(res.candidate_t[c])
        P = up(res.candidates[c][ok])
        assert np.abs((P ^ L[ok]).data).max() < 1e-9                 # on L
    # tangent plane contains the hit point and is orthogonal to the normal
    Phi = res.tangent_planes[h]
    assert np.abs((up(res.points[h]) ^ Phi).data).max() < 1e-9
    # L' = Phi L Phi passes through the hit point
    assert np.abs((up(res.points[h]) ^ res.reflected_lines[h]).data).max() < 1e-8


def test_paraboloid_focus_property():
    """Axial rays (along -z) from inside the paraboloid reflect through the focus (origin)."""
    rng = np.random.default_rng(10)
    xy = rng.uniform(-2, 2, (100, 2))
    o = np.c_[xy, np.full(100, 50.0)]
    d = np.tile([0, 0, -1.0], (100, 1))
    res = intersect_conic(o, d, 1.0, 1.0)
    assert res.hit.all()
    np.testing.assert_allclose(res.reflected, unit(-res.points), atol=1e-12)
    # on the paraboloid 2 z = x^2 + y^2 - 1 (local, axis +z)
    x, y, z = res.points.T
    np.testing.assert_allclose(2 * z, x ** 2 + y ** 2 - 1, atol=1e-10)


# ------------------------------------------- paper frame (e1) <-> local frame (+z)
def test_paper_from_local_is_the_axis_swap():
    """paper (e1, e2, e3) = local (z, x, y); a rotation; the two functions are inverse."""
    np.testing.assert_array_equal(PAPER_FROM_LOCAL @ [0, 0, 1], [1, 0, 0])   # +z -> e1
    np.testing.assert_array_equal(PAPER_FROM_LOCAL @ [1, 0, 0], [0, 1, 0])   # x -> e2
    np.testing.assert_array_equal(PAPER_FROM_LOCAL @ [0, 1, 0], [0, 0, 1])   # y -> e3
    np.testing.assert_array_equal(PAPER_FROM_LOCAL.T @ PAPER_FROM_LOCAL, np.eye(3))
    assert np.linalg.det(PAPER_FROM_LOCAL) == 1.0
    assert not PAPER_FROM_LOCAL.flags.writeable
    v = np.random.default_rng(20).normal(size=(4, 5, 3))
    np.testing.assert_array_equal(paper_from_local(v), v[..., [2, 0, 1]])
    np.testing.assert_array_equal(local_from_paper(paper_from_local(v)), v)
    np.testing.assert_array_equal(paper_from_local(local_from_paper(v)), v)


@pytest.mark.parametrize("alpha", ALPHAS)
def test_local_conic_maps_to_the_papers_conic(alpha):
    """A point of the +z-axis conic |p| = ell + alpha p_z (local polar form) is, in
    the paper's frame, on |y| - alpha y.e1 = ell; and the paper's conic_point of the
    unit sphere, scaled by ell, comes back onto the local conic."""
    rng = np.random.default_rng(21)
    ell = 1.3
    th = rng.uniform(0, np.pi, 300)
    ph = rng.uniform(0, 2 * np.pi, 300)
    keep = 1 - alpha * np.cos(th) > 1e-3
    th, ph = th[keep], ph[keep]
    r = ell / (1 - alpha * np.cos(th))                    # r(theta), theta from +z
    p = r[:, None] * np.c_[np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]
    y = paper_from_local(p)
    np.testing.assert_allclose(np.linalg.norm(y, axis=1) - alpha * y[:, 0], ell,
                               atol=1e-12 * r.max())
    np.testing.assert_allclose(y[:, 0], p[:, 2])          # y . e1 is the local z
    # and back: the paper's C_alpha of the unit sphere, in local coordinates
    s = local_from_paper(ell * conic_point(paper_from_local(unit(p)), alpha))
    np.testing.assert_allclose(s, p, rtol=1e-12, atol=1e-12)


def quadratic_hits(o, d, alpha, ell, theta_range=None):
    """Nearest root t > 0 of |o + t d| = ell + alpha (o + t d)_z, local frame.

    Independent of the algebra: squaring gives a t^2 + b t + c = 0 with
    a = d.d - alpha^2 d_z^2, b = 2 (o.d - alpha d_z (ell + alpha o_z)),
    c = o.o - (ell + alpha o_z)^2; a root is on the surface iff
    ell + alpha p_z > 0 (the other sheet for alpha > 1 has |p| = -(...)),
    and on the patch iff its polar angle from +z is in theta_range.
    """
    a = np.sum(d * d, 1) - alpha ** 2 * d[:, 2] ** 2
    h = ell + alpha * o[:, 2]
    b = 2 * (np.sum(o * d, 1) - alpha * d[:, 2] * h)
    c = np.sum(o * o, 1) - h ** 2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(disc)
        q = -0.5 * (b + np.where(b >= 0, sq, -sq))        # stable pair of roots
        roots = np.stack([q / a, c / q])
    best = np.full(len(o), np.inf)
    for t in roots:
        pt = o + t[:, None] * d
        ok = (disc >= 0) & np.isfinite(t) & (t > 0) & (ell + alpha * pt[:, 2] > 0)
        if theta_range is not None:
            cz = pt[:, 2] / np.linalg.norm(pt, axis=1)
            ok &= (cz <= np.cos(np.radians(theta_range[0]))) & \
                  (cz >= np.cos(np.radians(theta_range[1])))
        best = np.where(ok & (t < best), t, best)
    return np.isfinite(best), best, disc


@pytest.mark.parametrize("alpha", [0.0, 0.5, 1.0, 1.5])
@pytest.mark.parametrize("theta_range", [None, (25.0, 150.0)])
@pytest.mark.parametrize("placement", ["identity", "rigid"])
def test_intersect_conic_local_frame_matches_quadratic(alpha, theta_range, placement):
    """intersect_conic works in raycga's frame: rays given in the local frame (axis
    +z, theta from +z) hit where the local quadratic says, with normal
    p/|p| - alpha e_z; and it is conic_ray_hits on the paper-frame rays."""
    rng = np.random.default_rng(int(10 * alpha) + (0 if theta_range is None else 50)
                                + (0 if placement == "identity" else 500))
    k, ell = 600, 0.8
    o_loc = rng.uniform(-3, 3, (k, 3))
    d_loc = unit(rng.uniform(-ell, ell, (k, 3)) - o_loc)  # aimed near the focus
    M = np.eye(4) if placement == "identity" else random_rigid(rng)
    Minv = np.linalg.inv(M)                               # local -> world
    o = o_loc @ Minv[:3, :3].T + Minv[:3, 3]
    d = d_loc @ Minv[:3, :3].T
    res = intersect_conic(o, d, alpha, ell, None if placement == "identity" else M,
                          theta_range=theta_range)
    has, t_ref, disc = quadratic_hits(o_loc, d_loc, alpha, ell, theta_range)
    p_loc = o_loc + np.where(has, t_ref, 0)[:, None] * d_loc
    # near-tangent rays and points on the patch's rim may decide either way
    doubt = np.abs(disc) < 1e-9
    if theta_range is not None:
        th = np.degrees(np.arccos(np.clip(p_loc[:, 2] / np.linalg.norm(p_loc, axis=1), -1, 1)))
        doubt |= has & (np.min(np.abs(th[:, None] - np.array(theta_range)), axis=1) < 1e-6)
    assert np.all((res.hit == has) | doubt)
    both = res.hit & has
    assert both.sum() > 100
    np.testing.assert_allclose(res.t[both], t_ref[both], rtol=1e-10, atol=1e-10)
    p_got = res.points[both] @ M[:3, :3].T + M[:3, 3]     # back to local
    np.testing.assert_allclose(p_got, p_loc[both], atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(p_got, axis=1) - alpha * p_got[:, 2], ell,
                               atol=1e-10)
    n_got = res.normals[both] @ M[:3, :3].T
    np.testing.assert_allclose(n_got, unit(unit(p_loc[both]) - alpha * EZ), atol=1e-10)
    if placement == "identity":
        # the same hits, by the paper-frame algebra on the converted rays
        paper = conic_ray_hits(paper_from_local(o_loc), paper_from_local(d_loc), alpha,
                               dilation(-np.log(ell)), theta_range=theta_range)
        np.testing.assert_array_equal(paper.hit, res.hit)
        np.testing.assert_allclose(local_from_paper(paper.points[both]), res.points[both],
                                   atol=1e-12)
        np.testing.assert_allclose(local_from_paper(paper.reflected[both]),
                                   res.reflected[both], atol=1e-12)

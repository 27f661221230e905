"""§1.2: up/down (eqs. 5, 6), rotors on points (7, 8), Table 1, eqs. 9-11, meet."""

import numpy as np
import pytest

from raycga.cga.conformal import (G41, e, ebar, n, nbar, einf, eo, I, up, down, line,
                                  circle, plane, sphere, meet, point_pair_points,
                                  line_direction, plane_normal, normalise_point)
from raycga.cga.rotors import rotation, translation, dilation, invert, rotor_exp, bivector

rng = np.random.default_rng(7)


def test_basis_and_null_vectors():
    assert (e * e).scalar_part() == 1 and (ebar * ebar).scalar_part() == -1
    assert (e | ebar).scalar_part() == 0
    assert not np.any((n * n).data) and not np.any((nbar * nbar).data)   # null
    assert (n | nbar).scalar_part() == 2
    assert G41.blade_names[1:6] == ["e1", "e2", "e3", "e4", "e5"]
    assert (I * I).scalar_part() == -1


@pytest.mark.parametrize("scale", [1.0, 0.37, 5.0])
def test_eq5_up_definition_and_eq6_down(scale):
    x = rng.normal(size=(100, 3)) * 3
    X = up(x, scale)
    # eq. (5) built independently from the algebra
    xv = G41.vector(np.c_[x, np.zeros((100, 2))])
    x2 = np.sum(x * x, -1)
    ref = (n * x2 + xv * (2 * scale) - nbar * scale ** 2) * (1 / (2 * scale ** 2))
    np.testing.assert_allclose(X.data, ref.data, atol=1e-12)
    np.testing.assert_allclose((X * X).data, 0, atol=1e-11)           # null
    np.testing.assert_allclose((X | n).scalar_part(), -1, atol=1e-14)   # X.n = -1
    # eq. (6) literally: scale (X ^ n) . e = x + scale ebar; down keeps the spatial part
    lit = ((X ^ n) | e) * scale
    np.testing.assert_allclose(lit.data[:, 1:4], x, atol=1e-12)
    np.testing.assert_allclose(lit.data[:, 5], scale, atol=1e-12)
    np.testing.assert_allclose(down(X, scale), x, atol=1e-12)
    np.testing.assert_allclose(down(X * -2.5, scale), x, atol=1e-12)    # homogeneous


def test_origin_and_infinity():
    np.testing.assert_allclose(up(np.zeros(3)).data, (-0.5 * nbar).data)  # F(0) ∝ nbar
    big = up(np.array([1e8, 0, 0]))
    np.testing.assert_allclose((big * (2 / 1e16)).data, n.data, atol=1e-7)  # -> n


def test_clifford_vocabulary():
    # clifford: up(x) = x + x^2/2 einf + eo
    x = rng.normal(size=(10, 3))
    xv = G41.vector(np.c_[x, np.zeros((10, 2))])
    cl = xv + einf * (0.5 * np.sum(x * x, -1)) + eo
    np.testing.assert_allclose(up(x).data, cl.data, atol=1e-14)
    np.testing.assert_allclose(up(x, 2.0).data, up(x / 2.0).data, atol=1e-14)
    assert (eo | einf).scalar_part() == -1


def test_eq7_8_rotation_commutes_with_F():
    axis = rng.normal(size=(50, 3))
    ang = rng.uniform(-4, 4, 50)
    R = rotation(axis, ang)
    x = rng.normal(size=(50, 3))
    lhs = R * up(x) * ~R
    # R x ~R computed on the spatial vector alone
    xv = G41.vector(np.c_[x, np.zeros((50, 2))])
    Rx = (R * xv * ~R).data[:, 1:4]
    np.testing.assert_allclose(lhs.data, up(Rx).data, atol=1e-12)
    # rotors leave n, nbar invariant
    np.testing.assert_allclose((R * n * ~R).data, np.broadcast_to(n.data, (50, 32)), atol=1e-14)
    np.testing.assert_allclose((R * nbar * ~R).data, np.broadcast_to(nbar.data, (50, 32)),
                               atol=1e-14)
    # eq. (3): anticlockwise rotation about the axis (Rodrigues, independent)
    k = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
    rod = x * c + np.cross(k, x) * s + k * np.sum(k * x, 1, keepdims=True) * (1 - c)
    np.testing.assert_allclose(Rx, rod, atol=1e-12)


def test_translation_dilation_inversion():
    x = rng.normal(size=(40, 3))
    a = rng.normal(size=(40, 3))
    T = translation(a)
    np.testing.assert_allclose((T * up(x) * ~T).data, up(x + a).data, atol=1e-12)
    # T_a = exp(n a / 2)
    av = G41.vector(np.c_[a, np.zeros((40, 2))])
    np.testing.assert_allclose(T.data, G41.exp_series(n * av * 0.5).data, atol=1e-12)
    alpha = rng.uniform(-2, 2, 40)
    D = dilation(alpha)
    np.testing.assert_allclose(D.data, G41.exp_series(G41.blade("e45", alpha / 2)).data,
                               atol=1e-12)
    DX = D * up(x) * ~D
    np.testing.assert_allclose((DX * DX).data, 0, atol=1e-10)
    np.testing.assert_allclose(down(DX), np.exp(-alpha)[:, None] * x, atol=1e-12)
    Y = invert(up(x))
    np.testing.assert_allclose((Y * Y).data, 0, atol=1e-10)
    np.testing.assert_allclose(down(Y), x / np.sum(x * x, 1, keepdims=True), atol=1e-12)


def _on(M, pts):
    return np.max(np.abs((up(pts) ^ M).data), axis=-1)


def test_table1_objects():
    p = rng.normal(size=(4, 20, 3))
    X = [up(p[i]) for i in range(4)]
    L = line(X[0], X[1])
    C = circle(X[0], X[1], X[2])
    Phi = plane(X[0], X[1], X[2])
    Sig = sphere(*X)
    s = rng.uniform(-3, 3, (20, 1))
    # points on the line
    assert np.all(_on(L, p[0] + s * (p[1] - p[0])) < 1e-9)
    assert np.all(_on(L, p[0] + s * (p[1] - p[0]) + 0.1) > 1e-6)
    np.testing.assert_allclose(line_direction(L), p[1] - p[0], atol=1e-12)
    # points on the plane
    u, v = rng.uniform(-2, 2, (2, 20, 1))
    assert np.all(_on(Phi, p[0] + u * (p[1] - p[0]) + v * (p[2] - p[0])) < 1e-8)
    m, d = plane_normal(Phi)
    np.testing.assert_allclose(np.sum(m * p[2], -1), d, atol=1e-10)
    # circle: points on it are concyclic with the three; sphere contains the 4
    for i in range(3):
        assert np.all(_on(C, p[i]) < 1e-9)
    for i in range(4):
        assert np.all(_on(Sig, p[i]) < 1e-9)
    # independent sphere through 4 points: solve |x - c|^2 = r^2 linear system
    A = 2 * (p[1:] - p[0]).transpose(1, 0, 2)
    b = (np.sum(p[1:] ** 2, -1) - np.sum(p[0] ** 2, -1)).T
    c = np.linalg.solve(A, b[..., None])[..., 0]
    r = np.linalg.norm(p[0] - c, axis=-1)
    dirs = rng.normal(size=(20, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    assert np.all(_on(Sig, c + r[:, None] * dirs) < 1e-7 * np.max(np.abs(Sig.data), -1))


def test_eq9_10_11_rotor_on_sphere():
    p = rng.normal(size=(4, 10, 3))
    M = sphere(*[up(p[i]) for i in range(4)])                 # eq. (9)
    R = rotor_exp(bivector(s=rng.normal(size=(10, 3)), t=rng.normal(size=(10, 3))))
    RMR = R * M * ~R
    Y = [R * up(p[i]) * ~R for i in range(4)]
    np.testing.assert_allclose(RMR.data, (Y[0] ^ Y[1] ^ Y[2] ^ Y[3]).data, atol=1e-10)  # (10)
    Fy = [up(down(Yi)) for Yi in Y]
    np.testing.assert_allclose(RMR.data, (Fy[0] ^ Fy[1] ^ Fy[2] ^ Fy[3]).data, atol=1e-9)  # (11)


def test_meet_line_sphere_and_planes():
    c = rng.normal(size=(30, 3))
    r = rng.uniform(0.5, 2, 30)
    o = c + rng.uniform(-1, 1, (30, 3)) * (0.5 * r[:, None] / np.sqrt(3))
    d = rng.normal(size=(30, 3))
    dirs = np.stack([np.eye(3)[0], np.eye(3)[1], np.eye(3)[2], -np.eye(3)[0]])
    Sig = sphere(*[up(c + r[:, None] * dirs[i]) for i in range(4)])
    L = line(up(o), up(o + d))
    A, B, T2 = point_pair_points(meet(Sig, L))
    assert np.all(T2 > 0)                                  # origin inside: 2 real points
    # independent: |o + t d - c|^2 = r^2
    qa = np.sum(d * d, 1)
    qb = 2 * np.sum(d * (o - c), 1)
    qc = np.sum((o - c) ** 2, 1) - r ** 2
    disc = np.sqrt(qb ** 2 - 4 * qa * qc)
    t1, t2 = (-qb - disc) / (2 * qa), (-qb + disc) / (2 * qa)
    pa, pb = down(A), down(B)
    ts = np.sort(np.stack([np.sum((pa - o) * d, 1) / qa, np.sum((pb - o) * d, 1) / qa]), 0)
    np.testing.assert_allclose(ts[0], t1, atol=1e-10)
    np.testing.assert_allclose(ts[1], t2, atol=1e-10)
    # a line missing the sphere gives an imaginary pair
    far = line(up(c + 10.0), up(c + 10.0 + d))
    assert np.all(point_pair_points(meet(Sig, far))[2] < 0)
    # meet of two planes is a line (dual of a bivector): contains the common points
    q = rng.normal(size=(3, 30, 3))
    P1 = plane(up(q[0]), up(q[1]), up(q[2]))
    P2 = plane(up(q[0]), up(q[1]), up(rng.normal(size=(30, 3))))
    M = meet(P1, P2)
    assert M.grades_present(1e-9 * np.abs(M.data).max()) == [3]
    s = rng.uniform(-2, 2, (30, 1))
    pts = q[0] + s * (q[1] - q[0])
    assert np.all(np.max(np.abs((up(pts) ^ M).data), -1) < 1e-8 * np.abs(M.data).max())


def test_normalise_point():
    X = up(rng.normal(size=(5, 3))) * rng.uniform(-3, 3, 5)
    np.testing.assert_allclose((normalise_point(X) | n).scalar_part(), -1, atol=1e-14)

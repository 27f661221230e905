"""§5: para-catadioptric line images, eqs. (13)-(16)."""

import numpy as np

from raycga.cga.conformal import G41, I, I3, n, up, line, meet
from raycga.cga.conic import conic_ray_hits
from raycga.cga.lineimage import (line_from_plucker, image_ray, reflected_image_ray,
                                  para_line_image_cga, para_line_image_eq16,
                                  line_image_condition)


def vec(v):
    v = np.asarray(v, dtype=float)
    return G41.vector(np.concatenate([v, np.zeros(v.shape[:-1] + (2,))], axis=-1))


def proportional(A, B, tol=1e-10):
    """A = k B for a non-zero scalar k per batch element."""
    a, b = A.data, B.data
    k = np.sum(a * b, -1) / np.sum(b * b, -1)
    return np.abs(a - k[..., None] * b).max() < tol * np.abs(a).max() and np.all(k != 0)


def stereo_image(X):
    """Image of scene points by the mirror (independent of the algebra).

    The ray from X towards the focus meets the paraboloid |p| - p1 = 1 at
    p = X^/(1 - X^_1); the orthographic camera along e1 images it at (p2, p3).
    """
    u = X / np.linalg.norm(X, axis=-1, keepdims=True)
    return u[..., 1:] / (1 - u[..., :1])


def test_eq15_line_dual_form():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(30, 3))
    m = rng.normal(size=(30, 3))
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    L = line_from_plucker(a, m)
    s = rng.uniform(-3, 3, (30, 1))
    assert np.abs((up(a + s * m) ^ L).data).max() < 1e-10                 # contains a + s m
    np.testing.assert_allclose(L.data, -line(up(a), up(a + m)).data, atol=1e-12)
    # eq. (15) exactly as printed, [m I3 + ((a ^ m) I3) n]^*, is the line through -a
    printed = (vec(m) * I3 + ((vec(a) ^ vec(m)) * I3) * n) * I
    assert np.abs((up(-a + s * m) ^ printed).data).max() < 1e-10
    assert np.abs((up(a) ^ printed).data).max(axis=-1).min() > 1e-6


def test_S1_and_eq13_reflected_ray():
    rng = np.random.default_rng(2)
    x, y = rng.uniform(-2, 2, (2, 40))
    # the printed S1 = [e23 + (x e3 - y e2) n]^* is eq. (15) printed with a = x e2 + y e3
    S1p = (G41.blade("e23") + (vec(np.c_[0 * x, 0 * x, x]) - vec(np.c_[0 * x, y, 0 * x])) * n) * I
    printed15 = (vec(np.tile([1.0, 0, 0], (40, 1))) * I3
                 + ((vec(np.c_[0 * x, x, y]) ^ vec(np.tile([1.0, 0, 0], (40, 1)))) * I3) * n) * I
    np.testing.assert_allclose(S1p.data, printed15.data, atol=1e-14)
    # the ray of image point (x, y), reflected by the mirror (§4.3) is eq. (13)
    S1 = image_ray(x, y)
    o = np.c_[np.full(40, 30.0), x, y]
    res = conic_ray_hits(o, np.tile([-1.0, 0, 0], (40, 1)), 1.0)
    assert res.hit.all()
    assert np.abs((up(o) ^ S1).data).max() < 1e-9
    assert proportional(res.reflected_lines, reflected_image_ray(x, y))
    # S2 passes through the focus and the mirror point (x, y) lies on it
    S2 = reflected_image_ray(x, y)
    assert np.abs((up(np.zeros(3)) ^ S2).data).max() < 1e-14
    assert np.abs((up(res.points) ^ S2).data).max() < 1e-9


def test_eq14_condition_vanishes_exactly_on_image_points():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(20, 3)) * 2
    m = rng.normal(size=(20, 3))
    L = line_from_plucker(a, m)
    X = a + rng.uniform(-3, 3, (20, 1)) * m
    xy = stereo_image(X)
    f_on = line_image_condition(L, xy[:, 0], xy[:, 1])
    np.testing.assert_allclose(f_on, 0, atol=1e-12)
    f_off = line_image_condition(L, xy[:, 0] + 0.3, xy[:, 1] - 0.2)
    assert np.all(np.abs(f_off) > 1e-6)
    # the meet of two lines is a multiple of n (checked in the algebra)
    M = meet(L, reflected_image_ray(xy[:, 0] + 0.3, xy[:, 1]))
    v = M.data[:, 1:6]
    np.testing.assert_allclose(v[:, :3], 0, atol=1e-12)
    np.testing.assert_allclose(v[:, 3], v[:, 4], atol=1e-12)
    # L v S2 = 0 iff the lines meet: they do at the scene point
    S2 = reflected_image_ray(xy[:, 0], xy[:, 1])
    assert np.abs((up(X) ^ S2).data).max() < 1e-9


def test_eq16_circle_cga_vs_closed_form_and_physics():
    rng = np.random.default_rng(4)
    a = rng.normal(size=(200, 3)) * 3
    m = rng.normal(size=(200, 3))
    img = para_line_image_cga(a, m)
    ref = para_line_image_eq16(a, m)
    np.testing.assert_allclose(img.center, ref.center, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(img.radius, ref.radius, rtol=1e-9)
    # coefficients c0 + c1 x + c2 y + c3 r^2 equal eq. (16)'s up to scale
    np.testing.assert_allclose(img.coeffs / img.coeffs[:, 3:], ref.coeffs, rtol=1e-9,
                               atol=1e-9)
    # independent check: images of points on the line lie on the circle
    X = a[:, None, :] + rng.uniform(-5, 5, (200, 7, 1)) * m[:, None, :]
    xy = stereo_image(X)
    dist = np.linalg.norm(xy - ref.center[:, None, :], axis=-1)
    np.testing.assert_allclose(dist, np.broadcast_to(ref.radius[:, None], dist.shape),
                               rtol=1e-9)
    # the same from eq. (15) as printed (line through -a): eq. (16) is invariant
    img2 = para_line_image_cga(-a, m)
    np.testing.assert_allclose(img2.center, ref.center, rtol=1e-9, atol=1e-9)

"""The action of similarity versors far from the origin (issue #10, A).

``apply_to_points`` of ``V = T_c R_Q D`` (one versor, or one per point) and
``similarity_map`` are held to an independent reference: ``s Q x + c`` with
``Q`` the rotation matrix of the rotor's quaternion, evaluated in 40-digit
mpmath.  Before the closed form of ``similarity_map`` the batched path kept the
``x^2`` terms of the 5x5 matrix (zero, but with round-off ``eps |c|^2``) and
lost ``eps |c|^2 |x|^2`` relatively (3e-4 at ``|c| = |x| = 1e3``); both paths
lost ``eps |c|^2`` in ``-Y . n = Y5 - Y4``.
"""
import mpmath as mp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.cga import G41, e, up, down
from raycga.cga.rotors import (apply_to_points, dilation, quaternion_to_rotor, rotation,
                               similarity_map, similarity_product, translation)

EPS = np.finfo(float).eps
MAGS = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5]


def quat_matrix_mp(q):
    """Rotation matrix of the (normalised) quaternion ``(w, x, y, z)``, mpmath."""
    w, a, b, d = (mp.mpf(float(v)) for v in q)
    nn = mp.sqrt(w * w + a * a + b * b + d * d)
    w, a, b, d = w / nn, a / nn, b / nn, d / nn
    return [[1 - 2 * (b * b + d * d), 2 * (a * b - d * w), 2 * (a * d + b * w)],
            [2 * (a * b + d * w), 1 - 2 * (a * a + d * d), 2 * (b * d - a * w)],
            [2 * (a * d - b * w), 2 * (b * d + a * w), 1 - 2 * (a * a + b * b)]]


def reference(q, s, c, x):
    """``s Q x + c`` per row, in 40-digit arithmetic, rounded once."""
    out = np.empty_like(x)
    with mp.workdps(40):
        for k in range(len(x)):
            Q = quat_matrix_mp(q[k])
            for i in range(3):
                out[k, i] = float(mp.mpf(float(s[k])) * mp.fsum(
                    Q[i][j] * mp.mpf(float(x[k, j])) for j in range(3)) + mp.mpf(float(c[k, i])))
    return out


def random_similarities(rng, k, cmag, smin=1e-2, smax=1e2):
    q = Rotation.random(k, random_state=rng).as_quat()[:, [3, 0, 1, 2]]
    c = rng.normal(size=(k, 3))
    c *= cmag / np.linalg.norm(c, axis=1, keepdims=True)
    s = np.exp(rng.uniform(np.log(smin), np.log(smax), k))
    R = translation(c) * quaternion_to_rotor(q) * dilation(-np.log(s))
    return R, q, s, c


@pytest.mark.parametrize("cmag", MAGS)
@pytest.mark.parametrize("xfar", [False, True])
def test_apply_to_points_far_from_origin(cmag, xfar):
    """Batched (one rotor per point) and single-versor paths: as accurate as each
    other and as the rotor's own components allow, whatever |c|."""
    rng = np.random.default_rng(int(cmag) + 7 * xfar)
    k = 60
    R, q, s, c = random_similarities(rng, k, cmag)
    x = rng.normal(size=(k, 3)) * (cmag if xfar else 1.0)
    want = reference(q, s, c, x)
    got_b = apply_to_points(R, x)
    got_s = np.array([apply_to_points(R[i], x[i:i + 1])[0] for i in range(k)])
    nx = np.linalg.norm(x, axis=1)
    # the rounding of the rotor's components: the dilation's cosh(a/2) and
    # sinh(a/2) stored apart, so s Q and the translation part are relative to
    # eps max(s, 1/s)
    unit = EPS * np.maximum(s, 1 / s) * (s * nx + cmag)
    # the bound: relative eps (s^2 + 1/s^2 + |c|^2)
    loose = EPS * (s * s + 1 / (s * s) + cmag * cmag) * np.linalg.norm(want, axis=1)
    for got in (got_b, got_s):
        err = np.linalg.norm(got - want, axis=1)
        assert np.all(err <= 16 * unit), (err / unit).max()
        assert np.all(err <= 4 * loose)
    np.testing.assert_allclose(got_b, got_s, rtol=0, atol=16 * unit.max())


@pytest.mark.parametrize("cmag", [1.0, 1e3, 1e6])
def test_similarity_map_is_the_pose(cmag):
    """similarity_map: A = s Q to eps max(s, 1/s) and b = c to eps |c|, not eps |c|^2."""
    rng = np.random.default_rng(3)
    k = 40
    R, q, s, c = random_similarities(rng, k, cmag, 0.1, 10.0)
    A, b = similarity_map(R)
    Q = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    sc = np.maximum(s, 1 / s)
    assert np.all(np.abs(A - s[:, None, None] * Q).max(axis=(1, 2)) <= 32 * EPS * sc * s)
    assert np.all(np.abs(b - c).max(axis=1) <= 8 * EPS * sc * cmag)
    # the length scale l of eq. (5): down(V up(x, l) ~V, l) = s Q x + l c
    x = rng.normal(size=(k, 3))
    want = np.einsum("kij,kj->ki", s[:, None, None] * Q, x) + 2.5 * c
    np.testing.assert_allclose(apply_to_points(R, x, 2.5), want, rtol=0, atol=32 * EPS * cmag)
    if cmag == 1.0:
        np.testing.assert_allclose(apply_to_points(R, x, 2.5), down(R * up(x, 2.5) * ~R, 2.5),
                                   rtol=0, atol=1e-12)


def test_similarity_map_other_versors():
    """Reflections in planes (odd versors that fix infinity) take the closed form
    too; transversions and inversions do not fix infinity: the general path in
    apply_to_points (also inside a batch of similarities), an error in
    similarity_map."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=(50, 3))
    m = G41.vector([0.3, -0.4, 1.2, 0.0, 0.0])
    plane = m + 0.7 * (G41.blade("e4") + G41.blade("e5"))        # m + d n
    V = translation([3.0, 1.0, -2.0]) * plane * rotation([1.0, 2.0, 0.5], 0.8)
    want = down(V * up(x) * V.inv())
    np.testing.assert_allclose(apply_to_points(V, x), want, atol=1e-12)
    A, b = similarity_map(V)
    np.testing.assert_allclose(x @ A.T + b, want, atol=1e-12)
    assert np.linalg.det(A) < 0
    transversion = 1.0 + G41.blade("e1") * (G41.blade("e4") - G41.blade("e5")) * 0.25
    for W in (e, transversion):
        with pytest.raises(ValueError, match="does not fix the point at infinity"):
            similarity_map(W)
    R, _, _, _ = random_similarities(rng, 50, 10.0, 0.5, 2.0)
    d = R.data.copy()
    d[7] = e.data
    d[11] = transversion.data
    Rb = type(R)(G41, d)
    np.testing.assert_allclose(apply_to_points(Rb, x), down(Rb * up(x) * Rb.inv()), atol=1e-10)


@pytest.mark.parametrize("cmag", [1.0, 1e3, 1e6])
def test_similarity_product_far_poses(cmag):
    """The relative motion R2 ~R1 of two poses far from the origin: its rotation
    to eps (the plain product multiplies the two translation parts together
    and keeps eps |c|^2 of their cancelling products), its translation to
    eps |c|; an nbar part falls back to the plain product."""
    rng = np.random.default_rng(12)
    k = 40
    R1, q1, s1, c1 = random_similarities(rng, k, cmag, 0.5, 2.0)
    R2, q2, s2, c2 = random_similarities(rng, k, cmag, 0.5, 2.0)
    Q1 = Rotation.from_quat(q1[:, [1, 2, 3, 0]]).as_matrix()
    Q2 = Rotation.from_quat(q2[:, [1, 2, 3, 0]]).as_matrix()
    # x -> M2 M1^-1 x: A = (s2/s1) Q2 Q1^T, b = c2 - A c1
    Aw = (s2 / s1)[:, None, None] * np.einsum("kij,klj->kil", Q2, Q1)
    bw = c2 - np.einsum("kij,kj->ki", Aw, c1)
    A, b = similarity_map(similarity_product(R2, R1.reverse()))
    assert np.abs(A - Aw).max() <= 64 * EPS
    assert np.abs(b - bw).max() <= 64 * EPS * cmag
    Ap, _ = similarity_map(R2 * R1.reverse())
    if cmag >= 1e6:
        assert np.abs(Ap - Aw).max() > 1e3 * np.abs(A - Aw).max()       # the plain product
    transversion = 1.0 + G41.blade("e1") * (G41.blade("e4") - G41.blade("e5")) * 0.25
    np.testing.assert_array_equal(similarity_product(transversion, R1).data,
                                  (transversion * R1).data)

"""Pose interpolation by bivectors (§3): SLERP (eq. 4), screw/conical helices
(§3.3, §3.4), key poses, smoothness, degenerate keys, bad input.

The expected values are computed independently of the algebra: quaternion
SLERP in its power form, Rodrigues' formula, and the screw axis / fixed point
of the relative motion found by Euclidean linear algebra.
"""
import numpy as np
import pytest

from raycga.cga import G41, rotation, translation, dilation, rotor_exp, bivector
from raycga.cga import Multivector, quaternion_to_rotor
from raycga.cga.rotors import rotor_to_quaternion
from raycga.animation.motion import (SCHEMES, Interpolant, interpolate, key_rotors, lerp,
                           pose_components, pose_matrices, quadratic_bivector, generators,
                           unwrap_generators, rotor_from_pose)


# ------------------------------------------------------------------ helpers
def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def rodrigues(u, ang):
    """Rotation matrix by angle ``ang`` right-handedly about unit ``u``."""
    u = unit(np.asarray(u, float))
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


def affine(A, c):
    M = np.eye(4)
    M[:3, :3], M[:3, 3] = A, c
    return M


def random_poses(rng, k, scale=False, max_angle=np.pi):
    """Random 4x4 poses [[s Q, c], [0, 1]] and their (axis, angle, c, s)."""
    ax = unit(rng.normal(size=(k, 3)))
    ang = rng.uniform(0, max_angle, k)
    c = rng.normal(size=(k, 3)) * 2
    s = np.exp(rng.uniform(-0.7, 0.7, k)) if scale else np.ones(k)
    M = np.stack([affine(s[i] * rodrigues(ax[i], ang[i]), c[i]) for i in range(k)])
    return M, ax, ang, c, s


def qmul(p, q):
    w1, x1, y1, z1 = np.moveaxis(p, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(q, -1, 0)
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def qconj(q):
    return q * np.array([1, -1, -1, -1.0])


def qpow(q, lam):
    """Unit quaternion to a real power: exp(lam log q)."""
    v = q[..., 1:]
    nv = np.linalg.norm(v, axis=-1)
    th = np.arctan2(nv, q[..., 0])
    axis = np.where(nv[..., None] > 0, v / np.where(nv > 0, nv, 1)[..., None], 0.0)
    return np.concatenate([np.cos(lam * th)[..., None], np.sin(lam * th)[..., None] * axis], -1)


def slerp_eq4(q0, q1, lam):
    """Eq. (4): q0 (q0^-1 q1)^lam, with -q1 when q0 . q1 < 0."""
    q1 = np.where((np.sum(q0 * q1, -1) < 0)[..., None], -q1, q1)
    return qmul(q0, qpow(qmul(qconj(q0), q1), lam))


def axis_angle(Q):
    """Axis and angle in (0, pi) of a rotation matrix (not near 0 or pi)."""
    th = np.arccos(np.clip((np.trace(Q) - 1) / 2, -1, 1))
    u = np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]]) / (2 * np.sin(th))
    return u, th


# ------------------------------------------------------------------ eq. (4)
def test_piecewise_linear_pure_rotations_is_slerp():
    """§3.1: for pure rotations R_{n,lam} = exp(lam ell(R_{n+1} ~R_n)) R_n is SLERP."""
    rng = np.random.default_rng(4)
    q = unit(rng.normal(size=(6, 4)))
    q[2] = unit(q[1] + 1e-9 * rng.normal(size=4))          # almost identical keys
    q[4] = unit(np.array([-q[3, 1], q[3, 0], -q[3, 3], q[3, 2]]) + 1e-6 * rng.normal(size=4))
    assert abs(np.dot(q[3], q[4])) < 1e-5                  # relative rotation ~ pi
    for i in range(1, 6):                                  # make eq. (4) flip q_{n+1}
        if (i in (2, 5)) == (np.dot(q[i - 1], q[i]) > 0):
            q[i:] = -q[i:]
    dots = np.sum(q[1:] * q[:-1], axis=1)
    assert (dots < 0).sum() == 2
    times = np.array([0.0, 0.7, 1.0, 2.5, 3.0, 4.2])
    keys = key_rotors(rotation=q)
    t = np.linspace(0, 4.2, 301)
    got = rotor_to_quaternion(interpolate(keys, t, "linear", times))
    # eq. (4) applied key to key, each q_{n+1} sign-fixed against q_n as eq. (4) does
    qc = q.copy()
    for i in range(1, len(qc)):
        if np.dot(qc[i - 1], qc[i]) < 0:
            qc[i] = -qc[i]
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 2)
    lam = (t - times[i]) / (times[i + 1] - times[i])
    want = slerp_eq4(qc[i], qc[i + 1], lam)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # the two-pose primitive, with the input signs as given
    lam = np.linspace(0, 1, 41)
    for a, b in [(q[0], q[1]), (q[0], -q[1])]:             # both cases of eq. (4)
        got = rotor_to_quaternion(lerp(quaternion_to_rotor(a), quaternion_to_rotor(b), lam))
        np.testing.assert_allclose(got, slerp_eq4(a, b, lam), rtol=0, atol=1e-12)


# ------------------------------------------------------------ input forms
@pytest.mark.parametrize("scheme", SCHEMES)
def test_same_result_whichever_form(scheme):
    rng = np.random.default_rng(7)
    k = 3 if scheme == "quadratic" else 5
    M, ax, ang, c, s = random_poses(rng, k, scale=True, max_angle=2.5)
    quat = np.concatenate([np.cos(ang / 2)[:, None], np.sin(ang / 2)[:, None] * ax], -1)
    sign = rng.choice([-1.0, 1.0], k)          # a rotor and its negative: the same pose
    hand = [translation(c[i]) * rotation(ax[i], ang[i]) * dilation(-np.log(s[i])) * sign[i]
            for i in range(k)]
    forms = [key_rotors(M),
             key_rotors(rotation=M[:, :3, :3] / s[:, None, None], translation=c, scale=s),
             key_rotors(rotation=quat * sign[:, None], translation=c, scale=s),
             key_rotors(hand)]
    np.testing.assert_allclose(pose_matrices(forms[0]), M, atol=1e-12)
    times = np.cumsum(np.r_[0, rng.uniform(0.5, 2, k - 1)])
    t = np.linspace(times[0], times[-1], 57)
    ref = Interpolant(forms[0], times, scheme)
    Rref, Mref = ref(t), ref.matrices(t)
    for f in forms[1:]:
        g = Interpolant(f, times, scheme)
        np.testing.assert_allclose(g.matrices(t), Mref, atol=1e-12)
        R = g(t).data
        flip = np.sign(np.sum(R * Rref.data * G41.square_signs, -1))[:, None]
        np.testing.assert_allclose(R * flip, Rref.data, atol=1e-12)   # rotors up to sign
    # matrices in, matrices out
    np.testing.assert_allclose(Interpolant(M, times, scheme).matrices(t), Mref, atol=1e-12)


# -------------------------------------------------------- §3.3 screw motion
def test_linear_interpolant_is_the_screw_motion_of_chasles():
    """The origin of the frame moves on a cylindrical helix about the screw
    axis of the relative motion, with Chasles' pitch; the pose turns by lam*theta."""
    rng = np.random.default_rng(12)
    for trial in range(5):
        M, *_ = random_poses(rng, 2, max_angle=3.0)
        D = M[1] @ np.linalg.inv(M[0])                  # relative motion, world frame
        Q, d = D[:3, :3], D[:3, 3]
        u, th = axis_angle(Q)
        assert 0.05 < th < np.pi - 0.05
        pitch = np.dot(d, u) / th                       # Chasles: advance per radian
        c = np.linalg.lstsq(np.eye(3) - Q, d - np.dot(d, u) * u, rcond=None)[0]
        lam = np.linspace(0, 1, 33)
        got = pose_matrices(interpolate(M, lam, "linear"))
        # screw: rotate by lam*theta about the axis through c, advance lam*theta*pitch
        want = np.stack([affine(rodrigues(u, l * th), c - rodrigues(u, l * th) @ c
                                + l * th * pitch * u) @ M[0] for l in lam])
        np.testing.assert_allclose(got, want, atol=1e-11)
        # the helix, explicitly: constant distance to the axis, linear advance and angle
        o = got[:, :3, 3] - c
        axial = o @ u
        radial = o - axial[:, None] * u
        r = np.linalg.norm(radial, axis=-1)
        np.testing.assert_allclose(r, r[0], rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(axial - axial[0], lam * th * pitch, atol=1e-11)
        e1 = radial[0] / r[0]
        e2 = np.cross(u, e1)
        ang = np.unwrap(np.arctan2(radial @ e2, radial @ e1))
        np.testing.assert_allclose(ang, lam * th, atol=1e-10)
        # the pose change is the pure rotation R_{lam psi, P} (§3.3, "Pose of ...")
        for l, G in zip(lam, got):
            np.testing.assert_allclose(G[:3, :3] @ M[0, :3, :3].T, rodrigues(u, l * th),
                                       atol=1e-11)


def test_dilation_linear_interpolant_is_a_conical_helix():
    """§3.4: with a dilation the origin moves on a conical helix (a spiral
    similarity about the fixed point of the relative motion)."""
    rng = np.random.default_rng(3)
    for trial in range(4):
        M, *_ = random_poses(rng, 2, scale=True, max_angle=3.0)
        D = M[1] @ np.linalg.inv(M[0])
        sig = np.cbrt(np.linalg.det(D[:3, :3]))
        Q, d = D[:3, :3] / sig, D[:3, 3]
        assert abs(np.log(sig)) > 0.05
        u, th = axis_angle(Q)
        c = np.linalg.solve(np.eye(3) - sig * Q, d)     # the fixed point (cone apex)
        lam = np.linspace(0, 1, 33)
        got = pose_matrices(interpolate(M, lam, "linear"))
        want = np.stack([affine(sig ** l * rodrigues(u, l * th),
                                c - sig ** l * rodrigues(u, l * th) @ c) @ M[0] for l in lam])
        np.testing.assert_allclose(got, want, atol=1e-11)
        o = got[:, :3, 3] - c
        axial = o @ u
        radial = np.linalg.norm(o - axial[:, None] * u, axis=-1)
        np.testing.assert_allclose(radial, radial[0] * sig ** lam, rtol=1e-10)   # on the cone
        np.testing.assert_allclose(axial, axial[0] * sig ** lam, rtol=1e-9, atol=1e-11)


# ------------------------------------------------------------- key poses
@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("scale", [False, True])
def test_every_scheme_passes_through_its_key_poses(scheme, scale):
    rng = np.random.default_rng(21 + scale)
    k = 3 if scheme == "quadratic" else 6
    M, *_ = random_poses(rng, k, scale=scale, max_angle=2.8)
    times = np.cumsum(np.r_[0.5, rng.uniform(0.2, 3, k - 1)])
    f = Interpolant(M, times, scheme)
    np.testing.assert_allclose(f.matrices(times), M, atol=1e-11)
    q, c, s = pose_components(f(times))
    np.testing.assert_allclose(c, M[:, :3, 3], atol=1e-11)
    np.testing.assert_allclose(s, np.cbrt(np.linalg.det(M[:, :3, :3])), rtol=1e-12)


def test_quadratic_is_the_formula_of_section_3_2():
    rng = np.random.default_rng(5)
    M, *_ = random_poses(rng, 3, scale=True, max_angle=1.5)
    R = key_rotors(M)
    B = [generators(R[i]) for i in range(3)]
    t = np.linspace(2.0, 6.0, 21)                      # equally spaced keys 2, 4, 6
    lam = (t - 4.0) / 2.0
    Bl = quadratic_bivector(*B, lam)
    want = pose_matrices(rotor_exp(bivector(s=Bl[:, :3], t=Bl[:, 3:6], omega=Bl[:, 6])))
    got = Interpolant(M, [2.0, 4.0, 6.0], "quadratic").matrices(t)
    np.testing.assert_allclose(got, want, atol=1e-12)


@pytest.mark.parametrize("scheme", ["linear", "bezier", "cubic", "quadratic"])
def test_uniform_screw_motion_is_reproduced(scheme):
    """Keys on one screw exp(t B) (R0 for the relative schemes) give that screw."""
    B = bivector(s=[0.3, -0.5, 0.8], t=[0.4, 1.0, -0.7], omega=0.15)
    times = np.array([0.0, 0.4, 1.5, 2.0, 2.6]) if scheme != "quadratic" else np.array([0, .7, 2])
    R0 = rotor_from_pose(rotation=[0.5, 0.5, -0.5, 0.5], translation=[1.0, -2, 0.5])
    relative = scheme in ("linear", "bezier")
    keys = [rotor_exp(B * ti) * R0 if relative else rotor_exp(B * ti) for ti in times]
    t = np.linspace(times[0], times[-1], 41)
    want = pose_matrices(Multivector_stack([rotor_exp(B * ti) * R0 if relative else
                                            rotor_exp(B * ti) for ti in t]))
    np.testing.assert_allclose(Interpolant(keys, times, scheme).matrices(t), want, atol=1e-11)


def Multivector_stack(mvs):
    return Multivector(G41, np.stack([m.data for m in mvs]))


def test_relative_schemes_are_bi_invariant_direct_ones_are_not():
    rng = np.random.default_rng(8)
    M, *_ = random_poses(rng, 5, max_angle=2.0)
    A, *_ = random_poses(rng, 1, max_angle=2.0)
    Bm, *_ = random_poses(rng, 1, max_angle=2.0)
    moved = A[0] @ M @ Bm[0]                      # new world frame and new body frame
    t = np.linspace(0, 4, 33)
    for scheme in ("linear", "bezier"):
        want = np.einsum("ij,tjk,kl->til", A[0], pose_matrices(interpolate(M, t, scheme)), Bm[0])
        np.testing.assert_allclose(pose_matrices(interpolate(moved, t, scheme)), want,
                                   atol=1e-10)
    want = np.einsum("ij,tjk,kl->til", A[0], pose_matrices(interpolate(M, t, "cubic")), Bm[0])
    # direct interpolation of ell(R_i) depends on the world origin (documented)
    assert np.abs(pose_matrices(interpolate(moved, t, "cubic")) - want).max() > 1e-3


# --------------------------------------------------------------- smoothness
def _jumps(f, tk, order, h):
    """Jump of the order-th finite-difference derivative of the pose across tk."""
    def deriv(t0, side):
        ts = t0 + side * h * np.arange(order + 1)
        Ms = f.matrices(ts)
        if order == 1:
            return side * (Ms[1] - Ms[0]) / h
        return (Ms[2] - 2 * Ms[1] + Ms[0]) / h ** 2
    return max(np.abs(deriv(t, -1) - deriv(t, +1)).max() for t in tk)


def test_continuity_orders():
    rng = np.random.default_rng(31)
    M, *_ = random_poses(rng, 5, scale=True, max_angle=2.5)
    times = np.array([0.0, 1.0, 1.6, 3.0, 4.0])
    inner = times[1:-1]
    lin, cub, bez = (Interpolant(M, times, s) for s in ("linear", "cubic", "bezier"))
    # C1: the one-sided first derivatives agree at the keys (O(h))
    assert _jumps(cub, inner, 1, 1e-6) < 1e-4
    assert _jumps(bez, inner, 1, 1e-6) < 1e-4
    assert _jumps(lin, inner, 1, 1e-6) > 1e-1            # the kinks of §3.1, Fig. 2a
    # C2 for the cubic spline, not for the Bezier curve
    # (the one-sided differences are O(h) off: the cubic's jump shrinks with h)
    assert _jumps(cub, inner, 2, 1e-5) < 1e-2
    assert _jumps(bez, inner, 2, 1e-5) > 1.0


# --------------------------------------------------------- degenerate keys
def _degenerate_pairs():
    T = translation([1.0, -2.0, 0.5])
    Rz = lambda a: rotation([0, 0, 1.0], a)
    return {
        "pure translation": [translation([0.0, 0, 0]), T],
        "identical": [T * Rz(0.4), T * Rz(0.4)],
        "identical with scale": [dilation(0.3) * T, dilation(0.3) * T],
        "opposite signs": [T * Rz(0.4), -(T * Rz(0.4))],
        "rotation pi - 1e-9": [T, T * Rz(np.pi - 1e-9) * translation([0, 0, 1.0])],
        "rotation pi": [Rz(0.0), translation([0.3, 0, 0]) * Rz(np.pi)],
        "rotation pi + 1e-9": [Rz(0.0), Rz(np.pi + 1e-9)],
        "identity": [Rz(0.0), Rz(0.0)],
    }


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("case", list(_degenerate_pairs()))
def test_degenerate_key_poses_interpolate_without_nan(scheme, case):
    A, B = _degenerate_pairs()[case]
    keys = [A, B, A] if scheme == "quadratic" else [A, B, A, B]
    Mk = pose_matrices(Multivector_stack(keys))
    t = np.linspace(0, len(keys) - 1, 121)
    f = Interpolant(keys, None, scheme)
    R = f(t)
    assert np.all(np.isfinite(R.data))
    M = f.matrices(t)
    assert np.all(np.isfinite(M))
    np.testing.assert_allclose(f.matrices(np.arange(len(keys), dtype=float)), Mk, atol=1e-9)
    A3 = M[:, :3, :3]
    s = np.cbrt(np.linalg.det(A3))
    np.testing.assert_allclose(np.einsum("tji,tjk->tik", A3, A3) / (s * s)[:, None, None],
                               np.broadcast_to(np.eye(3), A3.shape), atol=1e-9)
    if case == "pure translation" and scheme == "linear":
        np.testing.assert_allclose(M[:31, :3, 3], np.outer(t[:31], [1.0, -2.0, 0.5]), atol=1e-14)
        np.testing.assert_allclose(M[:, :3, :3], np.broadcast_to(np.eye(3), A3.shape), atol=1e-15)
    if case.startswith("identical") or case in ("identity", "opposite signs"):
        np.testing.assert_allclose(M, np.broadcast_to(Mk[0], M.shape), atol=1e-12)


# ------------------------------------------------------------ the pi branch
def test_unwrapping_keeps_motions_and_avoids_the_long_way_round():
    rng = np.random.default_rng(2)
    ang = np.radians([150.0, 170.0, 190.0, 215.0, 240.0])
    keys = [translation(rng.normal(size=3)) * rotation([0, 0, 1.0], a) * dilation(0.2 * i)
            for i, a in enumerate(ang)]
    g = generators(Multivector_stack(keys))
    gu = unwrap_generators(g)
    assert not np.allclose(g, gu)
    Mk = pose_matrices(Multivector_stack(keys))
    Mu = pose_matrices(rotor_exp(bivector(s=gu[:, :3], t=gu[:, 3:6], omega=gu[:, 6])))
    np.testing.assert_allclose(Mu, Mk, atol=1e-11)      # same motions
    t = np.linspace(0, 4, 161)
    for scheme in ("cubic", "bezier", "linear"):
        q = rotor_to_quaternion(interpolate(keys, t, scheme))
        assert np.abs(q[:, 1:3]).max() < 1e-12                 # stays about z
        turn = np.degrees(np.unwrap(2 * np.arctan2(q[:, 3], q[:, 0])))
        turn += 360 * np.round((150 - turn[0]) / 360)
        assert np.all(np.diff(turn) > 0), scheme               # turns one way, through 180
        np.testing.assert_allclose(turn[::40], np.degrees(ang), atol=1e-9)


# ---------------------------------------------------------------- bad input
def test_bad_input_is_a_clear_value_error():
    good = np.stack([np.eye(4)] * 3)
    shear = good.copy()
    shear[1, 0, 1] = 0.3
    with pytest.raises(ValueError, match="pose matrix 1 is not a rigid motion.*shear"):
        key_rotors(shear)
    refl = good.copy()
    refl[2, 0, 0] = -1
    with pytest.raises(ValueError, match="pose matrix 2 is not a rigid motion: det"):
        key_rotors(refl)
    proj = good.copy()
    proj[0, 3, 0] = 0.1
    with pytest.raises(ValueError, match="pose matrix 0 is not affine"):
        key_rotors(proj)
    with pytest.raises(ValueError, match="at least 2 key poses, got 1"):
        Interpolant(good[:1])
    with pytest.raises(ValueError, match="strictly increasing: t\\[1\\] = 1 and t\\[2\\] = 1"):
        Interpolant(good, times=[0, 1, 1])
    with pytest.raises(ValueError, match="expected 3 key times"):
        Interpolant(good, times=[0, 1])
    with pytest.raises(ValueError, match="time -0.5 is outside the key times \\[0, 2\\]"):
        interpolate(good, [0.0, -0.5])
    with pytest.raises(ValueError, match="lam = -0.1 is outside \\[0, 1\\]"):
        lerp(rotation([0, 0, 1.0], 0.1), rotation([0, 0, 1.0], 0.2), -0.1)
    with pytest.raises(ValueError, match="lam = 1.2 is outside \\[-1, 1\\]"):
        quadratic_bivector(np.zeros(7), np.zeros(7), np.zeros(7), 1.2)
    with pytest.raises(ValueError, match="unknown interpolation scheme 'spline'"):
        Interpolant(good, scheme="spline")
    with pytest.raises(ValueError, match="exactly 3 key poses, got 4"):
        Interpolant(np.stack([np.eye(4)] * 4), scheme="quadratic")
    with pytest.raises(ValueError, match="quaternion 1 has norm 2"):
        key_rotors(rotation=[[1.0, 0, 0, 0], [2.0, 0, 0, 0]])
    with pytest.raises(ValueError, match="scale 0 is -1.0"):
        key_rotors(translation=[[0, 0, 0], [1.0, 0, 0]], scale=[-1.0, 1.0])
    with pytest.raises(ValueError, match="even multivectors"):
        key_rotors([G41.blade("e1"), G41.blade("e2")])
    transversion = 1.0 + G41.blade("e1") * (G41.blade("e4") - G41.blade("e5")) * 0.5
    with pytest.raises(ValueError, match="fix the point at infinity"):
        key_rotors([transversion, transversion])
    with pytest.raises(ValueError, match="rotation matrix 0 has determinant"):
        key_rotors(rotation=[-np.eye(3), np.eye(3)])

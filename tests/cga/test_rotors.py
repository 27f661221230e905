"""Rotors, exp (§2.1, §3.4), ell (Theorem 1, eq. 12), screws, SLERP (eq. 4)."""

import numpy as np
import pytest

from raycga.cga.conformal import G41, e, n, I3, N, up, down
from raycga.cga.rotors import (rotation, translation, dilation, invert, inversion, rotor_exp,
                               rotor_log, screw_parameters, versor_matrix, apply_to_points,
                               rotor_to_quaternion, quaternion_to_rotor, rotor_from_matrix,
                               bivector, bivector_parts, sinc, sinhc)

TOL = 1e-12


def rod(k, ang, x):
    """Rodrigues rotation (independent of the algebra), batched over k, ang."""
    k = k / np.linalg.norm(k, axis=-1, keepdims=True)
    c, s = np.cos(ang)[..., None], np.sin(ang)[..., None]
    return x * c + np.cross(k, x) * s + k * np.sum(k * x, -1, keepdims=True) * (1 - c)


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def check_roundtrip(R, tol=TOL):
    """exp(ell(R)) == R to tol relative to the rotor's size.

    Exact sign with ``rotor_log(R)`` (tolerance widened by the conditioning
    ``pi / (pi - phi)`` of the exact-sign generator near R = -1), and up to
    sign with ``shortest=True`` at the full tolerance everywhere.
    """
    scale = np.maximum(1.0, np.max(np.abs(R.data), axis=-1, keepdims=True))
    Bs = rotor_log(R)
    assert np.all(np.isfinite(Bs.data))
    sign = np.where(R.scalar_part() < 0, -1.0, 1.0)[..., None]
    err_s = np.abs(rotor_exp(Bs).data - sign * R.data) / scale
    assert err_s.max() < tol, err_s.max()
    assert np.all(np.linalg.norm(bivector_parts(Bs)[0], axis=-1) <= np.pi / 2 + 1e-15)
    # exact sign: full tolerance plus the conditioning term ~ eps pi / (pi - phi)
    B = rotor_log(R, shortest=False)
    assert np.all(np.isfinite(B.data))
    err = np.max(np.abs(rotor_exp(B).data - R.data) / scale, axis=-1)
    phi = np.linalg.norm(bivector_parts(B)[0], axis=-1)
    bound = tol + 50 * np.finfo(float).eps * np.pi / np.maximum(np.pi - phi, 1e-300)
    assert np.all(err < bound), (err / bound).max()
    notrans = np.max(np.abs(R.data[..., 8:15]), axis=-1) == 0      # no e_i4, e_i5 part
    if np.any(notrans):
        assert np.all(err[notrans] < tol)
    return Bs


def test_sinc_sinhc_series_continuity():
    x = np.array([0.0, 1e-9, 0.0999999, 0.1, 0.5, 3.0])
    np.testing.assert_allclose(sinc(x)[1:], np.sin(x[1:]) / x[1:], rtol=1e-15)
    np.testing.assert_allclose(sinhc(x)[1:], np.sinh(x[1:]) / x[1:], rtol=1e-15)
    assert sinc(0.0) == 1 and sinhc(0.0) == 1


# ----------------------------------------------------------- exp closed forms
def rand_generators(rng, k, phi_max=np.pi, omega=0.0):
    a = unit(rng.normal(size=(k, 3)))
    s = a * rng.uniform(0, phi_max, (k, 1))
    t = rng.normal(size=(k, 3)) * 2
    w = omega * rng.uniform(-1, 1, k)
    return bivector(s=s, t=t, omega=w)


@pytest.mark.parametrize("omega", [0.0, 0.4, 2.0])
def test_exp_closed_form_matches_series(omega):
    """§2.1 (omega = 0) and §3.4 closed forms against a Taylor-series exp."""
    rng = np.random.default_rng(11)
    B = rand_generators(rng, 200, omega=omega)
    # plus small and tiny angles
    s, t, w = bivector_parts(B)
    s[:50] *= np.logspace(-12, -1, 50)[:, None]
    B = bivector(s=s, t=t, omega=w)
    R = rotor_exp(B)
    Rs = G41.exp_series(B)
    np.testing.assert_allclose(R.data, Rs.data, atol=1e-12 * max(1, np.abs(Rs.data).max()))
    RR = R * ~R
    np.testing.assert_allclose(RR.data[:, 0], 1, atol=1e-12)
    np.testing.assert_allclose(RR.data[:, 1:], 0, atol=1e-11)


def test_exp_sec21_structure():
    """exp(phi P + t n) = [cos + sin P][1 + t_perp n] + sinc(phi) t_par n (§2.1)."""
    rng = np.random.default_rng(12)
    k = 50
    a = unit(rng.normal(size=(k, 3)))
    phi = rng.uniform(0.01, 3, k)
    t = rng.normal(size=(k, 3))
    t_perp = np.sum(t * a, 1, keepdims=True) * a
    t_par = t - t_perp
    P = bivector(s=a)
    vec = lambda v: G41.vector(np.c_[v, np.zeros((k, 2))])
    ref = ((np.cos(phi) + P * np.sin(phi)) * (1 + vec(t_perp) * n)
           + vec(t_par) * n * sinc(phi))
    R = rotor_exp(bivector(s=a * phi[:, None], t=t))
    np.testing.assert_allclose(R.data, ref.data, atol=1e-13)
    # the grade identities of §2.2 (with B = psi/2 P + t n /2 -> phi = psi/2)
    np.testing.assert_allclose(R.grade(0).scalar_part(), np.cos(phi), atol=1e-14)
    g2 = P * np.sin(phi) + vec(t_perp) * n * np.cos(phi) + vec(t_par) * n * sinc(phi)
    np.testing.assert_allclose(R.grade(2).data, g2.data, atol=1e-13)
    g4 = P * vec(t_perp) * n * np.sin(phi)
    np.testing.assert_allclose(R.grade(4).data, g4.data, atol=1e-13)


def test_sec34_printed_inverse_relations():
    """§3.4: omega = atanh(<R|N>/<R|1>), phi = acos(<R|N>/sinh(omega))."""
    rng = np.random.default_rng(13)
    k = 40
    a = unit(rng.normal(size=(k, 3)))
    phi = rng.uniform(0.1, 1.4, k)
    w = rng.uniform(0.2, 1.5, k) * rng.choice([-1, 1], k)
    R = rotor_exp(bivector(s=a * phi[:, None], t=rng.normal(size=(k, 3)), omega=w))
    rN, r0 = R.coef("e45"), R.scalar_part()
    np.testing.assert_allclose(np.arctanh(rN / r0), w, atol=1e-12)
    np.testing.assert_allclose(np.arccos(rN / np.sinh(w)), phi, atol=1e-10)
    # P = S(<R>_2) / (sin phi cosh omega)
    Sp = np.stack([R.coef("e23"), -R.coef("e13"), R.coef("e12")], -1)
    np.testing.assert_allclose(Sp / (np.sin(phi) * np.cosh(w))[:, None], a, atol=1e-12)
    # and the stable ell recovers the generator
    s2, t2, w2 = bivector_parts(rotor_log(R))
    np.testing.assert_allclose(w2, w, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s2, axis=1), phi, atol=1e-12)


# ------------------------------------------------------------------ ell
def test_theorem1_as_printed():
    """Theorem 1 evaluated literally in the algebra (generic angles)."""
    rng = np.random.default_rng(14)
    k = 30
    a = unit(rng.normal(size=(k, 3)))
    phi = rng.uniform(0.2, 2.9, k)
    t = rng.normal(size=(k, 3))
    R = rotor_exp(bivector(s=a * phi[:, None], t=t))
    norm_ab = np.arccos(R.scalar_part())
    sc = sinc(norm_ab)
    ab = ((R.grade(2) * n) | e) * (1 / sc)
    cperp_n = -(ab * R.grade(4)) * (1 / (norm_ab ** 2 * sc))
    cpar_n = -(ab * (ab * R.grade(2)).grade(2)) * (1 / (norm_ab ** 2 * sc))
    ell = ab + cperp_n + cpar_n
    np.testing.assert_allclose(ell.data, rotor_log(R, shortest=False).data, atol=1e-11)
    np.testing.assert_allclose(ell.data, bivector(s=a * phi[:, None], t=t).data, atol=1e-11)


def test_eq12_roundtrip_random_motions():
    rng = np.random.default_rng(15)
    k = 5000
    R = rotor_exp(rand_generators(rng, k))
    check_roundtrip(R)
    # composed rotors (not produced by exp), including negative scalar parts
    R2 = translation(rng.normal(size=(k, 3)) * 5) * rotation(rng.normal(size=(k, 3)),
                                                               rng.uniform(-7, 7, k))
    assert np.any(R2.scalar_part() < 0)
    check_roundtrip(R2)
    check_roundtrip(-R2)                     # exactly -R, not R


@pytest.mark.parametrize("eps", [0.0, 1e-300, 1e-16, 1e-12, 1e-8, 1e-5, 1e-3, 0.05])
@pytest.mark.parametrize("where", ["zero", "pi"])
def test_eq12_roundtrip_near_0_and_pi(eps, where):
    rng = np.random.default_rng(16)
    k = 64
    axis = unit(rng.normal(size=(k, 3)))
    ang = eps if where == "zero" else 2 * np.pi - 2 * eps    # rotation angle psi
    rot = rotation(axis, np.full(k, ang))
    t_in = np.cross(axis, rng.normal(size=(k, 3)))             # in the rotation plane
    t_out = axis * rng.normal(size=(k, 1))                     # along the axis
    for t in (t_in, t_out, t_in + t_out, rng.normal(size=(k, 3)) * 10):
        for R in (translation(t) * rot, rot * translation(t)):
            check_roundtrip(R)
    check_roundtrip(rot)


def test_pi_exact_and_pure_translation_and_identity():
    R = rotation([0, 0, 1.0], np.pi)                     # scalar part ~6e-17
    check_roundtrip(R)
    Rm = G41.scalar(-1.0) + 0 * n                        # -1: rotation by 2pi
    check_roundtrip(Rm)
    Rt = -translation([1.0, 2.0, 3.0])                   # phi = pi, no plane, translation
    check_roundtrip(Rt)
    B = rotor_log(Rt, shortest=False)
    assert np.isclose(np.linalg.norm(bivector_parts(B)[0]), np.pi)
    np.testing.assert_allclose(rotor_exp(B).data, Rt.data, atol=1e-15)
    T = translation(np.random.default_rng(1).normal(size=(10, 3)))
    B = check_roundtrip(T)
    s, t, w = bivector_parts(B)
    assert np.all(s == 0) and np.all(w == 0)
    check_roundtrip(G41.scalar(np.ones(3)))


def test_widely_reported_failure_cases():
    """1e-8 rad rotation with a translation; rotation near pi with translation."""
    R = translation([1.0, -2.0, 0.5]) * rotation([0.3, 0.4, 0.5], 1e-8)
    B = check_roundtrip(R)
    sp = screw_parameters(B)
    np.testing.assert_allclose(sp.psi, 1e-8, rtol=1e-8)
    R = translation([1.0, -2.0, 0.5]) * rotation([0.3, 0.4, 0.5], np.pi - 1e-9)
    check_roundtrip(R)
    x = np.random.default_rng(2).normal(size=(20, 3))
    np.testing.assert_allclose(apply_to_points(rotor_exp(rotor_log(R)), x),
                               apply_to_points(R, x), atol=1e-12)


@pytest.mark.parametrize("phi_scale", [0.0, 1e-10, 1e-4, 0.2, 1.0, 3.0])
def test_eq12_roundtrip_dilations(phi_scale):
    rng = np.random.default_rng(17)
    k = 300
    a = unit(rng.normal(size=(k, 3)))
    s = a * phi_scale * rng.uniform(0.5, 1.0, (k, 1))
    t = rng.normal(size=(k, 3)) * rng.choice([0.0, 1.0, 3.0], (k, 1))
    w = rng.uniform(-3, 3, k)
    w[:20] = 0.0
    w[20:40] *= 1e-9
    R = rotor_exp(bivector(s=s, t=t, omega=w))
    B = check_roundtrip(R)
    np.testing.assert_allclose(bivector_parts(B)[2], w, atol=1e-12)
    # pure dilations, and products rotor * dilation not produced by exp
    check_roundtrip(dilation(rng.uniform(-4, 4, k)))
    R2 = translation(rng.normal(size=(k, 3))) * rotation(a, rng.uniform(-6, 6, k)) * \
        dilation(rng.uniform(-2, 2, k))
    check_roundtrip(R2)
    check_roundtrip(dilation(rng.uniform(-4, 4, k)) * translation(rng.normal(size=(k, 3))))


def test_ell_is_quaternion_log_for_rotations():
    rng = np.random.default_rng(18)
    q = unit(rng.normal(size=(500, 4)))
    q[:5, 0] = -np.abs(q[:5, 0])
    R = quaternion_to_rotor(q)
    # independent quaternion log: (0, atan2(|v|, w) v/|v|)
    v = q[:, 1:]
    vn = np.linalg.norm(v, axis=1)
    logq = np.arctan2(vn, q[:, 0])[:, None] * v / vn[:, None]
    B = rotor_log(R, shortest=False)
    np.testing.assert_allclose(rotor_to_quaternion(B)[:, 1:], logq, atol=1e-13)
    np.testing.assert_allclose(rotor_to_quaternion(B)[:, 0], 0)
    qs = q * np.where(q[:, :1] < 0, -1.0, 1.0)                  # default: of +-q, w >= 0
    logqs = np.arctan2(vn, qs[:, 0])[:, None] * qs[:, 1:] / vn[:, None]
    np.testing.assert_allclose(rotor_to_quaternion(rotor_log(R))[:, 1:], logqs, atol=1e-13)
    # the quaternion map agrees with the rotation it represents (q v q*)
    x = rng.normal(size=(500, 3))
    w = q[:, :1]
    qv_rot = x + 2 * w * np.cross(v, x) + 2 * np.cross(v, np.cross(v, x))
    np.testing.assert_allclose(
        (R * G41.vector(np.c_[x, np.zeros((500, 2))]) * ~R).data[:, 1:4], qv_rot, atol=1e-12)


def test_eq4_piecewise_linear_is_slerp():
    """§3.1: exp(lam ell(R2 ~R1)) R1 reduces to quaternion SLERP (eq. 4)."""
    rng = np.random.default_rng(19)
    q0 = unit(rng.normal(size=(100, 4)))
    q1 = unit(rng.normal(size=(100, 4)))
    R1, R2 = quaternion_to_rotor(q0), quaternion_to_rotor(q1)
    d = R2 * ~R1               # rotor_log's shortest branch is eq. (4)'s sign choice
    q1s = q1 * np.where(np.sum(q0 * q1, 1) < 0, -1.0, 1.0)[:, None]
    Om = np.arccos(np.clip(np.sum(q0 * q1s, 1), -1, 1))
    for lam in (0.0, 0.25, 0.5, 0.9, 1.0):
        R = rotor_exp(rotor_log(d) * lam) * R1
        slerp = (np.sin((1 - lam) * Om)[:, None] * q0 + np.sin(lam * Om)[:, None] * q1s) \
            / np.sin(Om)[:, None]
        np.testing.assert_allclose(rotor_to_quaternion(R), slerp, atol=1e-10)


# ----------------------------------------------------------- screw parameters
def test_screw_parameters_describe_the_motion():
    rng = np.random.default_rng(20)
    k = 200
    B = rand_generators(rng, k)
    sp = screw_parameters(B)
    R = rotor_exp(B)
    x = rng.normal(size=(k, 3))
    y = down(R * up(x) * ~R)
    ref = rod(sp.axis, sp.psi, x - sp.t_perp) + sp.t_par_prime
    np.testing.assert_allclose(y, ref, atol=1e-11)
    np.testing.assert_allclose(np.sum(sp.t_par * sp.axis, 1), 0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(np.cross(sp.t_perp, sp.axis), axis=1), 0,
                               atol=1e-12)
    P2 = sp.plane * sp.plane
    np.testing.assert_allclose(P2.scalar_part(), -1, atol=1e-14)   # P^2 = -1
    # from ell of a composed rigid motion, too
    R = translation(rng.normal(size=(k, 3))) * rotation(rng.normal(size=(k, 3)),
                                                        rng.uniform(-3, 3, k))
    sp = screw_parameters(rotor_log(R))
    np.testing.assert_allclose(down(R * up(x) * ~R),
                               rod(sp.axis, sp.psi, x - sp.t_perp) + sp.t_par_prime, atol=1e-11)


def test_sec33_linear_interpolation_is_a_helix():
    """§3.3: exp(lam B) moves the origin on a cylindrical helix about the axis."""
    rng = np.random.default_rng(21)
    B = rand_generators(rng, 1)
    sp = screw_parameters(B)
    lams = np.linspace(0, 1, 9)
    r = np.stack([down(rotor_exp(B * l) * up(np.zeros(3)) * ~rotor_exp(B * l))[0] for l in lams])
    ax = sp.axis[0]
    along = r @ ax
    np.testing.assert_allclose(np.diff(along, 2), 0, atol=1e-12)    # linear in lambda
    inplane = r - np.outer(along, ax)
    # points of a circle: fit centre by least squares, check constant radius
    A = np.c_[2 * inplane, np.ones(len(lams))]
    sol = np.linalg.lstsq(A, np.sum(inplane ** 2, 1), rcond=None)[0]
    rad = np.linalg.norm(inplane - sol[:3], axis=1)
    np.testing.assert_allclose(rad, rad[0], atol=1e-10)
    np.testing.assert_allclose(rad[0], np.linalg.norm(sp.t_par[0]) / sp.psi[0], rtol=1e-10)


# --------------------------------------------------------- linear action
def test_versor_matrix_and_apply_to_points():
    rng = np.random.default_rng(22)
    x = rng.normal(size=(1000, 3))
    Vs = [rotor_exp(rand_generators(rng, 1, omega=1.0))[0],
          translation([1.0, 2, 3]) * rotation([1, 1, 0.0], 2.0),
          dilation(0.7) * rotation([0, 1, 0.0], 0.3),
          inversion]
    for V in Vs:
        Y = V * up(x) * (V.inv() if V is inversion else ~V)
        np.testing.assert_allclose(apply_to_points(V, x), down(Y), atol=1e-11)
        M = versor_matrix(V)
        np.testing.assert_allclose(up(x).data[:, 1:6] @ M.T,
                                   (Y.data[:, 1:6] / (V * ~V).scalar_part()), atol=1e-11)
    np.testing.assert_allclose(apply_to_points(inversion, x), down(invert(up(x))), atol=1e-12)
    scale = 2.5
    R = Vs[1]
    np.testing.assert_allclose(apply_to_points(R, x, scale), down(R * up(x, scale) * ~R, scale),
                               atol=1e-11)
    # batched versors
    Rb = rotor_exp(rand_generators(rng, 1000))
    np.testing.assert_allclose(apply_to_points(Rb, x), down(Rb * up(x) * ~Rb), atol=1e-11)


def test_rotor_from_matrix():
    rng = np.random.default_rng(23)
    k = 200
    Q, _ = np.linalg.qr(rng.normal(size=(k, 3, 3)))
    Q = Q * np.sign(np.linalg.det(Q))[:, None, None]
    M = np.zeros((k, 4, 4))
    M[:, :3, :3] = Q
    M[:, :3, 3] = rng.normal(size=(k, 3))
    M[:, 3, 3] = 1
    # include near-180-degree and identity rotations
    M[0, :3, :3] = np.diag([1.0, -1, -1])
    M[1, :3, :3] = np.eye(3)
    R = rotor_from_matrix(M)
    x = rng.normal(size=(k, 3))
    np.testing.assert_allclose(apply_to_points(R, x),
                               np.einsum("kij,kj->ki", M[:, :3, :3], x) + M[:, :3, 3], atol=1e-12)

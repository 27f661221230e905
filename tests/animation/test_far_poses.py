"""Poses far from the origin (issue #10, A): pose_matrices, key_rotors and
deform with dilation keys, against references built from rotation matrices.

Before: pose_matrices took differences of the images of 0 and e_i, each with
the 5x5 matrix's ``eps |c|^2`` round-off (rotation-block error 7.5e-8 at ``|c|
= 1e3``, 0.08 at 1e5); key_rotors refused valid poses from ``|c| ~ 1e4`` on (``R
~R`` computed as a whole has ``eps |c|^2`` non-scalar round-off against a fixed
1e-9); deform's dilation path lost ``eps |c|^2 |x|^2`` (4e-4 at mesh size 1e3).
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.animation.deform import cube_mesh, deform, trilinear_weights
from raycga.animation.motion import interpolate, key_rotors, pose_components, pose_matrices
from raycga.cga import G41, Multivector

EPS = np.finfo(float).eps


def random_pose_matrices(rng, k, cmag, smin=1.0, smax=1.0):
    Q = Rotation.random(k, random_state=rng).as_matrix()
    c = rng.normal(size=(k, 3))
    c *= cmag / np.linalg.norm(c, axis=1, keepdims=True)
    s = np.exp(rng.uniform(np.log(smin), np.log(smax), k))
    M = np.zeros((k, 4, 4))
    M[:, :3, :3] = s[:, None, None] * Q
    M[:, :3, 3] = c
    M[:, 3, 3] = 1.0
    return M, Q, s, c


@pytest.mark.parametrize("cmag", [1.0, 1e3, 1e4, 1e5, 1e6])
def test_pose_matrices_far_from_origin(cmag):
    """The rotation block to eps (not eps |c|^3), the translation to eps |c|."""
    rng = np.random.default_rng(int(np.log10(cmag)) + 40)
    M, Q, s, c = random_pose_matrices(rng, 30, cmag, 0.5, 2.0)
    R = key_rotors(M)
    got = pose_matrices(R)
    assert np.abs(got[:, :3, :3] - M[:, :3, :3]).max() <= 32 * EPS
    assert np.abs(got[:, :3, 3] - c).max() <= 16 * EPS * cmag
    assert np.all(got[:, 3] == [0, 0, 0, 1])
    q, t, sc = pose_components(R)
    np.testing.assert_allclose(sc, s, rtol=32 * EPS)
    np.testing.assert_allclose(Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix(), Q,
                               rtol=0, atol=32 * EPS)
    # the interpolants at the keys reproduce them as accurately
    Mi = pose_matrices(interpolate(M[:3], [0.0, 1.0, 2.0], "linear"))
    assert np.abs(Mi[:, :3, :3] - M[:3, :3, :3]).max() <= 1e-12
    assert np.abs(Mi[:, :3, 3] - c[:3]).max() <= 1e-13 * cmag


@pytest.mark.parametrize("cmag", [1e3, 1e4, 1e5, 1e6])
def test_key_rotors_accepts_far_rigid_poses(cmag):
    """Valid rigid poses (and with a uniform scale) far from the origin are
    accepted, as matrices, as rotation + translation and as rotors; the result
    is normalised."""
    rng = np.random.default_rng(int(np.log10(cmag)))
    for smin, smax in ((1.0, 1.0), (0.05, 20.0)):
        M, Q, s, c = random_pose_matrices(rng, 20, cmag, smin, smax)
        R = key_rotors(M)
        # normalised: R ~R = A ~A = 1 for the part A without e4, e5 content
        # (cosh^2 - sinh^2 of the dilation times |q|^2 of the rotation)
        nfree = (G41.bitmasks & 0b11000) != 0b01000
        nfree &= (G41.bitmasks & 0b11000) != 0b10000
        k2 = np.sum(R.data[:, nfree] ** 2 * G41.square_signs[nfree], axis=-1)
        np.testing.assert_allclose(k2, 1.0, rtol=1e-12)
        np.testing.assert_allclose(R.data[:, G41.index("e14")], R.data[:, G41.index("e15")],
                                   rtol=0, atol=0)
        rot = key_rotors(rotation=Q, translation=c, scale=s)
        np.testing.assert_allclose(rot.data, R.data, rtol=0, atol=1e-12 * cmag)
        again = key_rotors(R)
        np.testing.assert_allclose(again.data, R.data, rtol=0, atol=1e-14 * cmag)


@pytest.mark.parametrize("cmag", [1.0, 1e6])
def test_key_rotors_refuses_perturbed_non_versors(cmag):
    """Even multivectors that fix infinity but are no versors are still refused,
    however far the pose: a rotation/dilation part that is no versor (the
    ``e_ij45`` part not proportional to the rotation), and a translation part
    with an ``I3 n`` component that no translation has, each perturbed by
    1e-6 of the part it perturbs."""
    rng = np.random.default_rng(9)
    M, _, _, _ = random_pose_matrices(rng, 2, cmag, 0.5, 2.0)
    R = key_rotors(M)
    # the rotation/dilation part A has size ~1, the translation part ~ |c|
    d = R.data.copy()
    d[1, G41.index("e1245")] += 1e-6
    with pytest.raises(ValueError, match="R ~R = positive scalar"):
        key_rotors(Multivector(G41, d))
    d = R.data.copy()
    d[1, G41.index("e1234")] += 1e-6 * cmag
    d[1, G41.index("e1235")] += 1e-6 * cmag
    with pytest.raises(ValueError, match="R ~R = positive scalar"):
        key_rotors(Multivector(G41, d))
    d = R.data.copy()
    d[1, G41.index("e14")] += 1e-6 * cmag                       # an nbar part
    with pytest.raises(ValueError, match="fix the point at infinity"):
        key_rotors(Multivector(G41, d))
    # a perturbation at the rounding level of the parts is accepted
    d = R.data.copy()
    d[1, G41.index("e1234")] += 1e-13 * cmag
    d[1, G41.index("e1235")] += 1e-13 * cmag
    d[1, G41.index("e1245")] += 1e-13
    key_rotors(Multivector(G41, d))


@pytest.mark.parametrize("size", [1.0, 1e2, 1e3, 1e4])
def test_deform_with_dilation_far_from_origin(size):
    """deform with dilation keys (the general path, a rotor per vertex): one
    similarity on every corner moves the whole mesh by it, to eps of the mesh
    size; a vertex on a corner moves by its key exactly."""
    rng = np.random.default_rng(int(size) % 97)
    V, _ = cube_mesh(4)
    V = V * size
    W = trilinear_weights(V)
    M, _, _, _ = random_pose_matrices(rng, 1, size, 1.3, 1.3)
    Vd = deform(V, W, key_rotors(np.repeat(M, 8, axis=0)), backend="numpy")
    want = V @ M[0, :3, :3].T + M[0, :3, 3]
    assert np.abs(Vd - want).max() <= 64 * EPS * size
    # eight different keys: the corners move by their own keys
    Ms, _, _, _ = random_pose_matrices(rng, 8, size, 0.7, 1.4)
    Vd = deform(V, W, key_rotors(Ms), backend="numpy")
    corner = np.flatnonzero(np.isclose(W.max(axis=1), 1.0))
    j = np.argmax(W[corner], axis=1)
    want = np.einsum("kij,kj->ki", Ms[j, :3, :3], V[corner]) + Ms[j, :3, 3]
    assert np.abs(Vd[corner] - want).max() <= 256 * EPS * size

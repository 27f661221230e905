"""Mesh deformation by key rotors (§3.5): the closed-form kernels against the
naive multivector path and Euclidean motions, key parts, rigidity, no tears."""
import numpy as np
import pytest

from raycga.cga import rotation, translation, dilation
from raycga.animation.deform import (RotorDeformer, box_corners, cube_mesh, deform, deform_reference,
                           demo_key_rotors, edges, shepard_weights, torus_knot_mesh,
                           trilinear_weights, twist_about, _drjit_usable)
from raycga.animation.motion import interpolate, key_rotors

BACKENDS = ["numpy"] + (["drjit"] if _drjit_usable() else [])


def rodrigues(u, ang):
    u = np.asarray(u, float) / np.linalg.norm(u)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K


def rigid(rng, max_angle=np.pi):
    M = np.eye(4)
    M[:3, :3] = rodrigues(rng.normal(size=3), rng.uniform(0, max_angle))
    M[:3, 3] = rng.normal(size=3) * 2
    return M


def volume(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return np.einsum("ij,ij->", a, np.cross(b, c)) / 6


def areas(V, F):
    return 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=-1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_closed_form_kernel_matches_the_multivector_path(backend):
    rng = np.random.default_rng(0)
    J, V = 6, 4000
    s = rng.normal(size=(J, 3))
    s *= (np.array([0.0, 1e-9, 0.3, np.pi / 2, 2.5, 3.1]) / np.linalg.norm(s, axis=1))[:, None]
    g = np.concatenate([s, rng.normal(size=(J, 3)) * 3, np.zeros((J, 1))], axis=1)
    x = rng.normal(size=(V, 3)) * 2
    w = rng.dirichlet(np.full(J, 0.3), size=V)
    w[:J] = np.eye(J)                                   # pure keys, incl. phi = 0 exactly
    d = RotorDeformer(x, w, backend=backend)
    for lam in (1.0, 0.37, 0.0):
        got = d(generators=g, lam=lam)
        want = deform_reference(x, w, generators=g, lam=lam)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    np.testing.assert_array_equal(d(generators=g, lam=0.0), x)
    d.close()


@pytest.mark.parametrize("backend", BACKENDS)
def test_vertices_of_a_key_part_move_by_its_key_motion(backend):
    """Corners (trilinear weight 1) and Shepard handles move exactly by their
    key rotors, here given as 4x4 matrices and checked with x -> Q x + c."""
    rng = np.random.default_rng(1)
    Ms = np.stack([rigid(rng, 2.8) for _ in range(8)])
    V, F = cube_mesh(6)
    W = trilinear_weights(V)
    Vd = deform(V, W, key_rotors(Ms), backend=backend)
    corners = box_corners([-1.0] * 3, [1.0] * 3)
    for j, c in enumerate(corners):
        idx = np.flatnonzero(np.all(V == c, axis=1))
        assert idx.size == 3                           # three faces meet at a corner
        np.testing.assert_allclose(Vd[idx], np.tile(Ms[j, :3, :3] @ c + Ms[j, :3, 3], (3, 1)),
                                   atol=1e-12)
    handles = V[[0, 100, 200]]
    Wh = shepard_weights(V, handles)
    Vh = deform(V, Wh, key_rotors(Ms[:3]), backend=backend)
    for j, i in enumerate([0, 100, 200]):
        np.testing.assert_allclose(Vh[i], Ms[j, :3, :3] @ V[i] + Ms[j, :3, 3], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_equal_keys_move_the_mesh_rigidly_and_lam_animates(backend):
    rng = np.random.default_rng(2)
    M = rigid(rng, 2.0)
    V, F = torus_knot_mesh(60, 12)
    W = trilinear_weights(V, [-1.0] * 3, [1.0] * 3)
    R = key_rotors(M[None])[0]
    d = RotorDeformer(V, W, backend=backend)
    np.testing.assert_allclose(d([R] * 8), V @ M[:3, :3].T + M[:3, 3], atol=1e-12)
    # lam = 1/2: half-way along the screw of R (the linear interpolant of §3.1)
    half = interpolate(np.stack([np.eye(4), M]), [0.5], "linear")
    from raycga.animation.motion import pose_matrices
    H = pose_matrices(half)[0]
    np.testing.assert_allclose(d([R] * 8, lam=0.5), V @ H[:3, :3].T + H[:3, 3], atol=1e-12)
    np.testing.assert_array_equal(d([R] * 8, lam=0.0), V)


def test_dilating_keys_take_the_general_rotor_path():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(500, 3))
    w = rng.dirichlet(np.ones(3), size=500)
    keys = [dilation(0.4) * translation([1.0, 0, 0]), rotation([0, 1.0, 0], 1.0),
            translation([0, 0, 2.0]) * dilation(-0.3) * rotation([1.0, 1, 0], 2.0)]
    for backend in BACKENDS:
        got = deform(x, w, keys, lam=0.8, backend=backend)
        np.testing.assert_allclose(got, deform_reference(x, w, keys, lam=0.8), atol=1e-12)
    # a pure key scales its vertex: dilation(alpha) scales by exp(-alpha) (§1.2)
    w1 = np.zeros((1, 3))
    w1[0, 0] = 1.0
    np.testing.assert_allclose(deform([[1.0, 2, 3]], w1, keys), [[np.exp(-0.4) * 2, np.exp(-0.4) * 2,
                                                                  np.exp(-0.4) * 3]], atol=1e-12)


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_cube_of_fig3_keeps_its_seams_closed(backend):
    """Flat-shaded cube: each face has its own vertices, duplicated along the
    edges.  Coincident rest vertices stay coincident (no tears), the welded
    mesh stays closed, no triangle collapses or flips."""
    V, F = cube_mesh(12)
    W = trilinear_weights(V)
    Vd = deform(V, W, demo_key_rotors(), backend=backend)
    assert np.abs(Vd - V).max() > 0.5                  # it really is deformed
    key = np.round(V * 1e6).astype(np.int64)
    _, inv, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    assert counts.max() == 3 and (counts == 2).sum() > 0          # seams and corners
    spread = np.zeros(len(counts))
    for k in range(3):
        lo = np.full(len(counts), np.inf)
        hi = np.full(len(counts), -np.inf)
        np.minimum.at(lo, inv, Vd[:, k])
        np.maximum.at(hi, inv, Vd[:, k])
        spread = np.maximum(spread, hi - lo)
    assert spread.max() < 1e-12
    welded = inv[F]
    _, ecount = edges(welded)
    assert np.all(ecount == 2)                         # closed 2-manifold
    a0, a1 = areas(V, F), areas(Vd, F)
    assert a1.min() > 0.2 * a0.min()
    assert volume(Vd, F) > 0.5 * volume(V, F)           # not turned inside out


@pytest.mark.parametrize("backend", BACKENDS)
def test_36k_vertex_mesh_deforms_without_tears(backend):
    V, F = torus_knot_mesh()
    assert V.shape == (36000, 3) and F.shape == (72000, 3)
    _, ecount = edges(F)
    assert np.all(ecount == 2)                         # closed, watertight
    assert volume(V, F) > 0                            # outward faces
    W = trilinear_weights(V, [-1.0] * 3, [1.0] * 3)
    Vd = deform(V, W, demo_key_rotors(), backend=backend)
    assert np.all(np.isfinite(Vd))
    assert np.abs(Vd - V).max() > 0.3
    e, _ = edges(F)
    ratio = (np.linalg.norm(Vd[e[:, 0]] - Vd[e[:, 1]], axis=-1)
             / np.linalg.norm(V[e[:, 0]] - V[e[:, 1]], axis=-1))
    assert 0.3 < ratio.min() and ratio.max() < 3.0     # a tear would stretch an edge
    assert volume(Vd, F) > 0.5 * volume(V, F)
    np.testing.assert_allclose(Vd[:2000], deform_reference(V[:2000], W[:2000],
                                                           demo_key_rotors()), atol=1e-12)


def test_twist_about_turns_about_the_point():
    R = twist_about([1.0, 2, 3], [0, 0, 1.0], np.pi / 2, move=[0.0, 0, 1])
    w = np.ones((2, 1))
    got = deform([[1.0, 2, 3], [2.0, 2, 3]], w, [R])
    np.testing.assert_allclose(got, [[1.0, 2, 4], [1.0, 3, 4]], atol=1e-14)


def test_bad_input_is_a_clear_value_error():
    V, F = cube_mesh(2)
    W = trilinear_weights(V)
    bad = W.copy()
    bad[5] *= 1.1
    with pytest.raises(ValueError, match="weights of vertex 5 sum to 1.1, not 1"):
        RotorDeformer(V, bad)
    with pytest.raises(ValueError, match="weights must have shape"):
        RotorDeformer(V, W[:10])
    with pytest.raises(ValueError, match="vertices must have shape"):
        RotorDeformer(V[:, :2], W)
    d = RotorDeformer(V, W)
    with pytest.raises(ValueError, match="lam = 1.5 is outside"):
        d(demo_key_rotors(), lam=1.5)
    with pytest.raises(ValueError, match="3 key rotors for 8 weight columns"):
        d(demo_key_rotors()[:3])
    shear = np.stack([np.eye(4)] * 8)
    shear[2, 0, 1] = 0.5
    with pytest.raises(ValueError, match="pose matrix 2 is not a rigid motion"):
        d(shear)
    with pytest.raises(ValueError, match="backend must be"):
        RotorDeformer(V, W, backend="cuda")
    with pytest.raises(ValueError, match="the box .* is empty or flat"):
        trilinear_weights(V, [0, 0, 0], [1, 0, 1])
    d.close()


def test_render_demo_writes_pngs(tmp_path):
    """`raycga deform` renders both demos (tiny, scalar variant)."""
    from raycga.apps.cli import main
    from raycga.rendering.outputs import read_exr

    assert main(["deform", "--out", str(tmp_path), "--spp", "1", "--resolution", "48x40",
                 "--variant", "scalar_rgb", "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["deform_cube.png", "deform_knot.png"]
    img = read_exr(tmp_path / "deform_knot.png")
    assert img.shape[:2] == (40, 144)                  # three panels side by side
    assert img.max() > 0.2

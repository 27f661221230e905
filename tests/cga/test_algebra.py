"""Algebra identities of raycga.cga.algebra, and agreement with kingdon."""

import numpy as np
import pytest

from raycga.cga.algebra import Algebra, Multivector

RNG_SEED = 20240611


def rand_mv(g, rng, shape=(64,), grades=None):
    d = rng.normal(size=shape + (g.n_blades,))
    if grades is not None:
        d = np.where(np.isin(g.grades, grades), d, 0.0)
    return Multivector(g, d)


@pytest.fixture(params=[(4, 1), (3, 0), (2, 2), (1, 3)])
def alg(request):
    return Algebra(*request.param)


def test_basis_vectors_square_to_signature(alg):
    vs = alg.basis_vectors()
    for i, v in enumerate(vs):
        expect = 1.0 if i < alg.p else -1.0
        assert (v * v).data.tolist() == [expect] + [0.0] * (alg.n_blades - 1)
    for i in range(alg.dim):
        for j in range(i + 1, alg.dim):
            # orthogonal basis: e_i e_j = -e_j e_i
            np.testing.assert_array_equal((vs[i] * vs[j]).data, -(vs[j] * vs[i]).data)


def test_eq2_bivector_squares_to_minus_one():
    g = Algebra(3, 0)
    e1, e2, _ = g.basis_vectors()
    assert (e1 * e2 * e1 * e2).data.tolist() == [-1.0] + [0.0] * 7          # eq. (2)
    assert ((e1 * e2).data == (e1 ^ e2).data).all()                           # e1e2 = e1^e2
    # eq. (1): {1, e1, e2, e12} spans G(2,0)
    g2 = Algebra(2, 0)
    assert g2.blade_names == ["1", "e1", "e2", "e12"]


def test_associativity_and_distributivity(alg):
    rng = np.random.default_rng(RNG_SEED)
    A, B, C = (rand_mv(alg, rng) for _ in range(3))
    np.testing.assert_allclose(((A * B) * C).data, (A * (B * C)).data, atol=1e-11)
    np.testing.assert_allclose(((A ^ B) ^ C).data, (A ^ (B ^ C)).data, atol=1e-11)
    np.testing.assert_allclose((A * (B + C)).data, (A * B + A * C).data, atol=1e-12)


def test_vector_products_decompose(alg):
    rng = np.random.default_rng(RNG_SEED + 1)
    a = rand_mv(alg, rng, grades=[1])
    b = rand_mv(alg, rng, grades=[1])
    # ab = a.b + a^b, and a.b = (ab + ba)/2 is the metric bilinear form
    np.testing.assert_allclose((a * b).data, ((a | b) + (a ^ b)).data, atol=1e-12)
    dot = np.sum(a.vector_part() * b.vector_part() * alg.metric, axis=-1)
    np.testing.assert_allclose((a | b).scalar_part(), dot, atol=1e-12)
    np.testing.assert_allclose(((a * b + b * a) * 0.5).data[..., 1:], 0, atol=1e-12)


def test_grade_rules(alg):
    rng = np.random.default_rng(RNG_SEED + 2)
    for r in range(alg.dim + 1):
        for s in range(alg.dim + 1):
            Ar = rand_mv(alg, rng, shape=(4,), grades=[r])
            Bs = rand_mv(alg, rng, shape=(4,), grades=[s])
            P = Ar * Bs
            allowed = list(range(abs(r - s), min(r + s, alg.dim) + 1, 2))
            assert set(P.grades_present(1e-12)) <= set(allowed)
            np.testing.assert_allclose((Ar ^ Bs).data, P.grade(r + s).data, atol=1e-12)
            if r > 0 and s > 0:
                np.testing.assert_allclose((Ar | Bs).data, P.grade(abs(r - s)).data, atol=1e-12)
            else:
                assert not np.any((Ar | Bs).data)       # Hestenes: scalars give 0
            # reverse of a product, and of a grade-r part
            np.testing.assert_allclose((~P).data, ((~Bs) * (~Ar)).data, atol=1e-12)
            np.testing.assert_allclose((~Ar).data, (-1) ** (r * (r - 1) // 2) * Ar.data)
            np.testing.assert_allclose(Ar.involute().data, (-1) ** r * Ar.data)


def test_versors_have_scalar_norm_and_inverse(alg):
    rng = np.random.default_rng(RNG_SEED + 3)
    V = alg.scalar(np.ones(16))
    for _ in range(4):                     # product of 4 random (non-null) vectors
        V = V * rand_mv(alg, rng, shape=(16,), grades=[1])
    VV = V * ~V
    np.testing.assert_allclose(VV.data[..., 1:], 0, atol=1e-10 * np.abs(VV.data[..., :1]).max())
    np.testing.assert_allclose(VV.scalar_part(), V.norm2(), rtol=1e-12)
    one = V * V.inv()
    np.testing.assert_allclose(one.data[..., 0], 1, atol=1e-10)
    np.testing.assert_allclose(one.data[..., 1:], 0, atol=1e-10)
    with pytest.raises(ValueError):
        (alg.scalar(1.0) + alg.basis_vectors()[0] * alg.basis_vectors()[1] * 0.5
         + alg.basis_vectors()[0]).inv()


def test_duality(alg):
    rng = np.random.default_rng(RNG_SEED + 4)
    I = alg.pseudoscalar
    for r in range(alg.dim + 1):
        A = rand_mv(alg, rng, shape=(8,), grades=[r])
        D = A.dual()
        assert set(D.grades_present(1e-12)) <= {alg.dim - r}       # X* = X I
        np.testing.assert_allclose(D.undual().data, A.data, atol=1e-12)
        B = rand_mv(alg, rng, shape=(8,), grades=[1])
        if 0 < r < alg.dim:
            # (a ^ A) I = a . (A I): outer and inner products are dual
            np.testing.assert_allclose(((B ^ A) * I).data, (B | (A * I)).data, atol=1e-11)


def test_pseudoscalar_square():
    # I^2 = (-1)^(n(n-1)/2) (-1)^q
    for p, q in [(4, 1), (3, 0), (2, 0), (1, 1)]:
        g = Algebra(p, q)
        n = p + q
        expect = (-1) ** (n * (n - 1) // 2) * (-1) ** q
        assert (g.pseudoscalar * g.pseudoscalar).scalar_part() == expect


def test_broadcasting_and_sparse_product_match_dense():
    g = Algebra(4, 1)
    rng = np.random.default_rng(RNG_SEED + 5)
    A = rand_mv(g, rng, shape=(3, 1), grades=[0, 2, 4])
    B = rand_mv(g, rng, shape=(5,), grades=[1])
    P = A * B
    assert P.shape == (3, 5)
    # dense reference via explicit 32x32 loops on one element
    idx, sign = g._gp_table
    a, b = A.data[1, 0], B.data[3]
    ref = np.zeros(32)
    for i in range(32):
        for j in range(32):
            ref[idx[i, j]] += sign[i, j] * a[i] * b[j]
    np.testing.assert_allclose(P.data[1, 3], ref, atol=1e-12)


def test_exp_series_of_bivector_is_rotor():
    g = Algebra(3, 0)
    e1, e2, _ = g.basis_vectors()
    phi = 0.7
    R = g.exp_series(e1 * e2 * (-phi / 2))
    np.testing.assert_allclose(R.scalar_part(), np.cos(phi / 2), atol=1e-14)
    np.testing.assert_allclose(R.coef("e12"), -np.sin(phi / 2), atol=1e-14)


# ------------------------------------------------------- independent library
import kingdon  # noqa: E402  (test-only dependency, in the "test" extra; never skipped)


def _to_kingdon(ka, g, X):
    keys = tuple(int(m) for m in g.bitmasks)
    return ka.multivector(values=np.ascontiguousarray(X.data.T), keys=keys)


def _from_kingdon(g, m, shape):
    out = np.zeros(shape + (g.n_blades,))
    for k, v in zip(m.keys(), m.values()):
        out[..., g.index_of_mask[k]] = v
    return out


@pytest.mark.parametrize("sig", [(4, 1), (3, 0)])
def test_agrees_with_kingdon(sig):
    g = Algebra(*sig)
    ka = kingdon.Algebra(*sig)
    rng = np.random.default_rng(RNG_SEED + 6)
    N = 50
    A, B = rand_mv(g, rng, (N,)), rand_mv(g, rng, (N,))
    kA, kB = _to_kingdon(ka, g, A), _to_kingdon(ka, g, B)
    np.testing.assert_allclose(_from_kingdon(g, kA * kB, (N,)), (A * B).data, atol=1e-11)
    np.testing.assert_allclose(_from_kingdon(g, kA ^ kB, (N,)), (A ^ B).data, atol=1e-11)
    np.testing.assert_allclose(_from_kingdon(g, ~kA, (N,)), (~A).data, atol=0)
    # kingdon's | also lets scalar parts contribute; Hestenes' does not, so
    # compare on scalar-free inputs
    A0 = A - A.grade(0)
    B0 = B - B.grade(0)
    kA0, kB0 = _to_kingdon(ka, g, A0), _to_kingdon(ka, g, B0)
    np.testing.assert_allclose(_from_kingdon(g, kA0 | kB0, (N,)), (A0 | B0).data, atol=1e-11)

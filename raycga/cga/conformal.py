"""The conformal model G(4,1) of §1.2: basis, ``up``/``down``, Table 1, meet.

Basis ``{e1, e2, e3, e, ebar}`` (stored as ``e1..e5``, so ``e = e4`` and
``ebar = e5`` and the paper's ``e145`` is ``e1 ^ e ^ ebar``), with
``e^2 = 1``, ``ebar^2 = -1``, null vectors ``n = e + ebar`` (the point at
infinity) and ``nbar = e - ebar`` (``F(0) = -nbar/2``, the origin), and
pseudoscalar ``I = e1 e2 e3 e ebar`` (``I^2 = -1``, central in G(4,1)).

Relation to the ``clifford`` package's vocabulary
-------------------------------------------------
clifford's conformal ``up(x) = x + x^2/2 einf + eo`` with ``einf = ep + en``
and ``eo = (en - ep)/2`` where ``ep^2 = 1, en^2 = -1``.  With ``ep = e``
and ``en = ebar`` this is ``einf = n`` and ``eo = -nbar/2``, so for
``lambda = 1`` our :func:`up` (the paper's eq. 5) is *identical* to
clifford's ``up`` (same scale of ``einf`` and ``eo``, both normalised so that
``X . n = -1``), and for a general length scale ``lambda`` (the paper's eq. 5),
``up(x, scale) = clifford_up(x/scale)``.

Examples
--------
>>> import numpy as np
>>> from raycga.cga.conformal import up, down, n
>>> X = up(np.array([1.0, 2.0, 3.0]))
>>> float((X | X).scalar_part()), float((X | n).scalar_part())
(0.0, -1.0)
>>> down(X)
array([1., 2., 3.])
"""

from __future__ import annotations

import numpy as np

from .algebra import Algebra, Multivector

__all__ = [
    "G41", "e1", "e2", "e3", "e", "ebar", "n", "nbar", "einf", "eo", "I", "I3", "N",
    "up", "down", "normalise_point", "spatial", "euclidean_vector",
    "line", "circle", "plane", "sphere", "meet", "point_pair_points",
    "line_direction", "plane_normal", "VECTOR_SLICE",
]

#: The conformal algebra G(4,1) (tables are built lazily on first product).
G41 = Algebra(4, 1)
e1, e2, e3, e, ebar = G41.basis_vectors()
n = e + ebar            # point at infinity
nbar = e - ebar         # F(0) = -nbar/2
einf = n                # clifford's name for n
eo = -0.5 * nbar        # clifford's name for F(0)
I = G41.pseudoscalar    # e1 e2 e3 e ebar
I3 = G41.blade("e123")  # Euclidean pseudoscalar
N = G41.blade("e45")    # e ebar, generator of dilations (§3.4)
#: slice of the component axis holding the vector (grade-1) part
VECTOR_SLICE = slice(1, 6)


def up(x, scale: float = 1.0) -> Multivector:
    """Conformal embedding ``F(x)`` of eq. (5).

    ``F(x) = (x^2 n + 2 scale x - scale^2 nbar) / (2 scale^2)``

    Parameters
    ----------
    x : array_like, shape (..., 3)
        Euclidean points.
    scale : float
        The length scale lambda of eq. (5).

    Returns
    -------
    Multivector, batch shape ``(...)``: null vectors with ``X . n = -1``.

    Examples
    --------
    >>> import numpy as np
    >>> print(up(np.zeros(3)))        # the origin is -nbar/2
    -0.5 e4 + 0.5 e5
    >>> print(up([2.0, 0, 0], scale=2.0))   # = clifford's up(x / scale)
    1 e1 + 1 e5
    """
    x = np.asarray(x, dtype=float)
    x2 = np.sum(x * x, axis=-1)
    scale = float(scale)
    d = np.zeros(x.shape[:-1] + (32,))
    d[..., 1:4] = x / scale
    # x^2 n/(2 scale^2) - nbar/2 on e and ebar
    d[..., 4] = x2 / (2 * scale * scale) - 0.5
    d[..., 5] = x2 / (2 * scale * scale) + 0.5
    return Multivector(G41, d)


def normalise_point(X: Multivector) -> Multivector:
    """Scale a (possibly non-null) conformal vector so that ``X . n = -1``.

    This is the paper's normalisation constraint (§4); it fixes the factor
    ``beta`` of the conic transform.
    """
    xn = (X | n).scalar_part()
    return X * (-1.0 / xn)


def spatial(X: Multivector) -> Multivector:
    """``S(X)``: keep only components with no ``e`` or ``ebar`` factor (§3.4)."""
    keep = (G41.bitmasks & 0b11000) == 0
    return Multivector(G41, np.where(keep, X.data, 0.0))


def euclidean_vector(X: Multivector) -> np.ndarray:
    """The ``e1, e2, e3`` coefficients of ``X`` as an array ``(..., 3)``."""
    return X.data[..., 1:4].copy()


def down(X: Multivector, scale: float = 1.0) -> np.ndarray:
    """Inverse embedding ``F^{-1}`` of eq. (6).

    ``F^{-1}(X) = scale S[(X ^ n) . e] / (-X . n)``

    The division by ``-X . n`` makes any multiple of a point (and the
    non-null ``C_alpha(X)`` of §4) acceptable; for ``X . n = -1`` it is 1.
    ``S`` keeps the spatial part: literally, ``scale (F(x) ^ n) . e`` equals
    ``x + scale ebar`` (the ``-scale^2 nbar`` term of eq. 5 contributes
    ``scale ebar``), and §4 says to "extract a spatial vector", which is what
    we return.

    Parameters
    ----------
    X : Multivector (vectors)
    scale : float

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 0.0]])
    >>> bool(np.allclose(down(3.0 * up(x, 2.0), 2.0), x))
    True
    """
    y = ((X ^ n) | e)
    xn = (X | n).scalar_part()
    return float(scale) * y.data[..., 1:4] / (-xn)[..., None]


# ---------------------------------------------------------------- Table 1
def line(X1: Multivector, X2: Multivector) -> Multivector:
    """Line through two points, ``L = X1 ^ X2 ^ n`` (Table 1)."""
    return X1 ^ X2 ^ n


def circle(X1: Multivector, X2: Multivector, X3: Multivector) -> Multivector:
    """Circle through three points, ``C = X1 ^ X2 ^ X3`` (Table 1)."""
    return X1 ^ X2 ^ X3


def plane(X1: Multivector, X2: Multivector, X3: Multivector) -> Multivector:
    """Plane through three points, ``Phi = X1 ^ X2 ^ X3 ^ n`` (Table 1)."""
    return X1 ^ X2 ^ X3 ^ n


def sphere(X1: Multivector, X2: Multivector, X3: Multivector, X4: Multivector) -> Multivector:
    """Sphere through four points, ``Sigma = X1 ^ X2 ^ X3 ^ X4`` (Table 1, eq. 9)."""
    return X1 ^ X2 ^ X3 ^ X4


def _single_grade(X: Multivector, rtol: float = 1e-9) -> int:
    """The grade of a blade (other grades must be rounding-level, < rtol)."""
    mags = np.array([np.max(np.abs(X.data[..., G41.grade_slice(k)]), initial=0.0)
                     for k in range(G41.dim + 1)])
    k = int(np.argmax(mags))
    if np.any(np.delete(mags, k) > rtol * mags[k]):
        raise ValueError(f"meet needs blades of a single grade, got magnitudes {mags}")
    return k


def meet(Mr: Multivector, Ms: Multivector) -> Multivector:
    """Meet of §1.2: ``Mr v Ms = [<Mr Ms>_{2l - r - s}]*`` with ``l = 5``.

    The grades ``r`` and ``s`` are read from the blades (each must be of a
    single grade across the batch).  The result is defined up to a scalar
    factor; for two objects whose join is not the whole space (e.g.
    intersecting lines) it vanishes, which is the condition of eq. (14).

    Examples
    --------
    >>> import numpy as np
    >>> Sigma = sphere(up([1., 0, 0]), up([0., 1, 0]), up([0., 0, 1]), up([-1., 0, 0]))
    >>> L = line(up([-5., 0, 0]), up([5., 0, 0]))     # the e1 axis
    >>> A, B, T2 = point_pair_points(meet(Sigma, L))
    >>> np.round(np.sort([down(A)[0], down(B)[0]]), 12)
    array([-1.,  1.])
    """
    r, s = _single_grade(Mr), _single_grade(Ms)
    k = 2 * G41.dim - r - s
    return (Mr.grade(r) * Ms.grade(s)).grade(k).dual()


def point_pair_points(T: Multivector) -> tuple[Multivector, Multivector, np.ndarray]:
    """Split a point pair (2-blade) ``T = A ^ B`` into its two points.

    ``A`` and ``B`` are the eigenvectors of ``X -> T . X``; with
    ``delta = sqrt(T^2)`` they are ``T.(T.n) -/+ delta (T.n)``, returned
    normalised (``X . n = -1``).  ``T^2 < 0`` means an imaginary pair (no
    real intersection); the third return value is ``T^2``.
    """
    T2 = (T * T).scalar_part()
    delta = np.sqrt(np.maximum(T2, 0.0))
    Tn = T | n
    TTn = T | Tn
    A = TTn - Tn * delta
    B = TTn + Tn * delta
    return normalise_point(A), normalise_point(B), T2


def line_direction(L: Multivector) -> np.ndarray:
    """Direction ``d`` of a line ``L = X1 ^ X2 ^ n`` (``d = x2 - x1``).

    For ``L = A ^ B ^ n`` with normalised points,
    ``L = a ^ b ^ n + (b - a) ^ e ^ ebar``; the direction is read from the
    ``e_i ^ e ^ ebar`` (``e145, e245, e345``) components.
    """
    return np.stack([L.coef("e145"), L.coef("e245"), L.coef("e345")], axis=-1)


def plane_normal(Phi: Multivector) -> tuple[np.ndarray, np.ndarray]:
    """Normal ``m`` and offset ``d`` of a plane blade: ``Phi I^{-1} = m + d n``.

    The plane is ``{x : x . m = d}`` (``m`` not normalised).
    """
    v = Phi.undual()
    m = v.data[..., 1:4]
    # v = m + d n  => coefficient of e equals coefficient of ebar equals d
    d = 0.5 * (v.data[..., 4] + v.data[..., 5])
    return m, d

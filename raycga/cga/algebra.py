"""Geometric algebra G(p, q) with product tables generated from the signature.

Nothing here is typed by hand per algebra: :class:`Algebra` enumerates the
basis blades as bitmasks, orders them by grade (then lexicographically, so
G(4,1) has ``1, e1..e5, e12, e13, ..., e12345``) and derives the sign and
target blade of every product of two basis blades from the signature
(``e_i^2 = +1`` for ``i <= p``, ``-1`` after).  Tables are built with numpy
on first use and cached per signature; importing this module builds nothing.

A :class:`Multivector` holds a *batch*: ``data`` has shape ``(..., 2**n)``.
Products broadcast over the leading axes and only visit the components that
are non-zero somewhere in the batch (a grade-aware sparse product), so a
rotor acting on a million points costs ``16 x 5`` multiply-adds per point,
not ``32 x 32``.

Inner product
-------------
``A | B`` is the *Hestenes inner product* used throughout the paper
(e.g. ``F^{-1}(X) = lambda (X ^ n) . e`` of eq. 6 and Theorem 1):
for homogeneous parts of grades ``r, s >= 1``,
``A_r . B_s = <A_r B_s>_{|r - s|}``, and any scalar part contributes
nothing (Hestenes & Sobczyk's convention).

Examples
--------
>>> from raycga.cga.algebra import Algebra
>>> g3 = Algebra(3, 0)
>>> e1, e2, e3 = g3.basis_vectors()
>>> (e1 * e2 * e1 * e2).scalar_part()   # eq. (2): (e1 e2)^2 = -1
array(-1.)
>>> print(e1 * e2 + 2 * e3)
2 e3 + 1 e12
"""

from __future__ import annotations

import functools
import math
from typing import Sequence

import numpy as np

__all__ = ["Algebra", "Multivector"]

_CHUNK = 1 << 13  # rows per chunk in the batched sparse product


def _popcount(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.int64)
    c = np.zeros_like(x)
    while np.any(x):
        c += x & 1
        x = x >> 1
    return c


class Algebra:
    """The geometric algebra G(p, q) of a real vector space of signature (p, q).

    Parameters
    ----------
    p, q : int
        Number of basis vectors squaring to +1 and to -1 (in that order).
    names : sequence of str, optional
        Names of the ``p + q`` basis vectors, used only for printing and
        :meth:`blade` lookups (default ``e1 .. e{p+q}``).

    Notes
    -----
    Instances are cached: ``Algebra(4, 1) is Algebra(4, 1)``.

    Examples
    --------
    >>> g = Algebra(4, 1)
    >>> g.n_blades, g.blade_names[6], g.blade_names[31]
    (32, 'e12', 'e12345')
    >>> g.grades[:7].tolist()
    [0, 1, 1, 1, 1, 1, 2]
    """

    _cache: dict = {}

    def __new__(cls, p: int, q: int = 0, names: Sequence[str] | None = None):
        key = (int(p), int(q), tuple(names) if names is not None else None)
        inst = cls._cache.get(key)
        if inst is None:
            inst = super().__new__(cls)
            inst._init(*key)
            cls._cache[key] = inst
        return inst

    def _init(self, p, q, names):
        self.p, self.q = p, q
        self.dim = n = p + q
        if n > 10:
            raise ValueError("dimension too large for dense tables")
        self.metric = np.array([1.0] * p + [-1.0] * q)
        self.vector_names = list(names) if names is not None else [
            f"e{i + 1}" for i in range(n)]
        masks = np.arange(1 << n)
        grades = _popcount(masks)
        # grade-major, then lexicographic order of index tuples
        keys = [(g, tuple(i for i in range(n) if (m >> i) & 1))
                for m, g in zip(masks.tolist(), grades.tolist())]
        order = sorted(range(1 << n), key=lambda m: keys[m])
        self.bitmasks = np.array(order, dtype=np.int64)
        self.grades = grades[self.bitmasks]
        self.n_blades = 1 << n
        self.index_of_mask = np.empty(1 << n, dtype=np.int64)
        self.index_of_mask[self.bitmasks] = np.arange(1 << n)

        def _name(m):
            idx = [i for i in range(n) if (m >> i) & 1]
            if not idx:
                return "1"
            if names is None:
                return "e" + "".join(str(i + 1) for i in idx)
            return "^".join(self.vector_names[i] for i in idx)

        self.blade_names = [_name(m) for m in self.bitmasks.tolist()]
        self._name_index = {nm: i for i, nm in enumerate(self.blade_names)}

    # ------------------------------------------------------------------ tables
    @functools.cached_property
    def _gp_table(self):
        """(index, sign) of the geometric product of basis blades i, j."""
        a = self.bitmasks[:, None]
        b = self.bitmasks[None, :]
        # reordering sign: for each bit of a count the bits of b below it
        swaps = np.zeros(a.shape[:1] + b.shape[1:], dtype=np.int64)
        for i in range(self.dim):
            bit_a = (a >> i) & 1
            lower_b = _popcount(b & ((1 << i) - 1))
            swaps = swaps + bit_a * lower_b
        sign = np.where(swaps % 2 == 0, 1.0, -1.0)
        common = a & b
        for i in range(self.dim):
            sign = sign * np.where((common >> i) & 1, self.metric[i], 1.0)
        idx = self.index_of_mask[a ^ b]
        return idx, sign

    @functools.cached_property
    def _masks(self):
        """Which blade pairs contribute to the outer and inner products."""
        ga = self.grades[:, None]
        gb = self.grades[None, :]
        idx, _ = self._gp_table
        gout = self.grades[idx]
        outer = gout == ga + gb
        inner = (gout == np.abs(ga - gb)) & (ga > 0) & (gb > 0)
        return {"gp": np.ones_like(outer), "op": outer, "ip": inner}

    @functools.cached_property
    def reverse_signs(self) -> np.ndarray:
        """Sign of each basis blade under reversion, ``(-1)^(k(k-1)/2)``."""
        g = self.grades
        return np.where((g * (g - 1) // 2) % 2 == 0, 1.0, -1.0)

    @functools.cached_property
    def square_signs(self) -> np.ndarray:
        """``<E ~E>_0`` for each basis blade ``E`` (+1 or -1)."""
        return np.diagonal(self._gp_table[1]) * self.reverse_signs

    @functools.cached_property
    def involute_signs(self) -> np.ndarray:
        """Sign of each basis blade under grade involution, ``(-1)^k``."""
        return np.where(self.grades % 2 == 0, 1.0, -1.0)

    # --------------------------------------------------------------- creation
    def index(self, name: str) -> int:
        """Component index of a basis blade given by name (``'e12'``, ``'1'``)."""
        return self._name_index[name]

    def mv(self, data) -> "Multivector":
        """Wrap an array of shape ``(..., 2**n)`` as a :class:`Multivector`."""
        return Multivector(self, data)

    def zeros(self, shape=()) -> "Multivector":
        """The zero multivector with batch shape ``shape``."""
        shape = (shape,) if np.isscalar(shape) else tuple(shape)
        return Multivector(self, np.zeros(shape + (self.n_blades,)))

    def scalar(self, s) -> "Multivector":
        """A scalar multivector (batched over the shape of ``s``)."""
        s = np.asarray(s, dtype=float)
        d = np.zeros(s.shape + (self.n_blades,))
        d[..., 0] = s
        return Multivector(self, d)

    def vector(self, coeffs) -> "Multivector":
        """A vector from coefficients of shape ``(..., n)`` on ``e1..en``."""
        c = np.asarray(coeffs, dtype=float)
        if c.shape[-1] != self.dim:
            raise ValueError(f"expected last axis {self.dim}, got {c.shape}")
        d = np.zeros(c.shape[:-1] + (self.n_blades,))
        d[..., 1:1 + self.dim] = c
        return Multivector(self, d)

    def blade(self, name: str, coeff=1.0) -> "Multivector":
        """A multiple of one basis blade, e.g. ``blade('e45')``."""
        c = np.asarray(coeff, dtype=float)
        d = np.zeros(c.shape + (self.n_blades,))
        d[..., self.index(name)] = c
        return Multivector(self, d)

    def basis_vectors(self) -> list["Multivector"]:
        """The basis vectors ``e1 .. en`` as multivectors."""
        return [self.blade(self.blade_names[1 + i]) for i in range(self.dim)]

    @property
    def pseudoscalar(self) -> "Multivector":
        """``I = e1 e2 ... en``."""
        return self.blade(self.blade_names[-1])

    def grade_slice(self, k: int) -> slice:
        """Slice of the component axis holding grade ``k``."""
        start = int(np.searchsorted(self.grades, k, side="left"))
        stop = int(np.searchsorted(self.grades, k, side="right"))
        return slice(start, stop)

    # --------------------------------------------------------------- products
    def product(self, a: np.ndarray, b: np.ndarray, kind: str = "gp",
                sparse: bool = True) -> np.ndarray:
        """Bilinear product of component arrays (broadcast over leading axes).

        Parameters
        ----------
        a, b : ndarray, shape (..., 2**n)
        kind : {'gp', 'op', 'ip'}
            Geometric, outer, or Hestenes inner product.
        sparse : bool
            Skip components that are zero across the whole batch (default);
            ``False`` visits all ``4**n`` blade pairs (the naive baseline).

        Returns
        -------
        ndarray, shape (broadcast(...), 2**n)
        """
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        idx, sign = self._gp_table
        mask = self._masks[kind]
        if sparse:
            nza = np.flatnonzero(np.any(a != 0, axis=tuple(range(a.ndim - 1))))
            nzb = np.flatnonzero(np.any(b != 0, axis=tuple(range(b.ndim - 1))))
        else:
            nza = nzb = np.arange(self.n_blades)
        lead = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
        out = np.zeros(lead + (self.n_blades,))
        if nza.size == 0 or nzb.size == 0:
            return out
        sub_mask = mask[np.ix_(nza, nzb)]
        pi, pj = np.nonzero(sub_mask)
        if pi.size == 0:
            return out
        tgt = idx[nza[pi], nzb[pj]]
        sgn = sign[nza[pi], nzb[pj]]
        order = np.argsort(tgt, kind="stable")
        pi, pj, tgt, sgn = pi[order], pj[order], tgt[order], sgn[order]
        uniq, starts = np.unique(tgt, return_index=True)
        A = np.broadcast_to(a[..., nza], lead + (nza.size,)).reshape(-1, nza.size)
        B = np.broadcast_to(b[..., nzb], lead + (nzb.size,)).reshape(-1, nzb.size)
        flat_out = out.reshape(-1, self.n_blades)
        rows = A.shape[0]
        for s in range(0, rows, _CHUNK):
            e = min(rows, s + _CHUNK)
            terms = A[s:e, pi] * B[s:e, pj]
            terms *= sgn
            flat_out[s:e, uniq] = np.add.reduceat(terms, starts, axis=1)
        return out

    def exp_series(self, B: "Multivector", terms: int = 30) -> "Multivector":
        """``exp(B)`` by scaling-and-squaring of the Taylor series.

        A generic, slow reference (used by the tests to check the closed forms
        of :mod:`raycga.cga.rotors`).
        """
        norm = np.sqrt(np.sum(B.data ** 2, axis=-1))
        k = int(max(0, math.ceil(math.log2(max(float(np.max(norm, initial=0.0)), 1e-300))) + 4))
        X = B / float(2 ** k)
        result = self.scalar(np.ones(B.shape))
        term = self.scalar(np.ones(B.shape))
        for i in range(1, terms):
            term = (term * X) / float(i)
            result = result + term
        for _ in range(k):
            result = result * result
        return result


class Multivector:
    """A batch of multivectors of one :class:`Algebra`.

    Parameters
    ----------
    algebra : Algebra
    data : array_like, shape (..., 2**n)
        Components on the grade-ordered basis ``algebra.blade_names``.

    Notes
    -----
    Operators: ``*`` geometric product (or scaling by an array broadcast over
    the batch), ``^`` outer product, ``|`` Hestenes inner product,
    ``~X`` reverse, ``+``, ``-``, ``/`` by scalars.  Indexing ``X[i]`` indexes
    the batch, never the components (use :meth:`coef` for those).

    Examples
    --------
    >>> import numpy as np
    >>> g = Algebra(3, 0)
    >>> x = g.vector(np.random.default_rng(0).normal(size=(1000, 3)))
    >>> x.shape
    (1000,)
    >>> bool(np.allclose((x * x).data[:, 1:], 0))   # x^2 is a scalar
    True
    """

    __array_ufunc__ = None  # make ``ndarray * Multivector`` call __rmul__
    __slots__ = ("algebra", "data")

    def __init__(self, algebra: Algebra, data):
        data = np.asarray(data, dtype=float)
        if data.shape[-1:] != (algebra.n_blades,):
            raise ValueError(f"last axis must be {algebra.n_blades}, got {data.shape}")
        self.algebra = algebra
        self.data = data

    # ------------------------------------------------------------ utilities
    @property
    def shape(self) -> tuple:
        """Batch shape (``data.shape[:-1]``)."""
        return self.data.shape[:-1]

    def __getitem__(self, item) -> "Multivector":
        if not isinstance(item, tuple):
            item = (item,)
        if any(it is Ellipsis for it in item):
            return Multivector(self.algebra, self.data[item + (slice(None),)])
        return Multivector(self.algebra, self.data[item + (Ellipsis, slice(None))])

    def __len__(self):
        return self.shape[0]

    def coef(self, name: str) -> np.ndarray:
        """Coefficient array of basis blade ``name`` (shape = batch shape)."""
        return self.data[..., self.algebra.index(name)]

    def scalar_part(self) -> np.ndarray:
        """``<X>_0`` as an array of the batch shape."""
        return self.data[..., 0]

    def vector_part(self) -> np.ndarray:
        """Grade-1 coefficients, shape ``(..., n)``."""
        return self.data[..., 1:1 + self.algebra.dim]

    def _wrap(self, data) -> "Multivector":
        return Multivector(self.algebra, data)

    def _coerce(self, other):
        if isinstance(other, Multivector):
            if other.algebra is not self.algebra:
                raise TypeError("multivectors of different algebras")
            return other.data
        s = np.asarray(other, dtype=float)
        d = np.zeros(s.shape + (self.algebra.n_blades,))
        d[..., 0] = s
        return d

    # ----------------------------------------------------------- arithmetic
    def __add__(self, other):
        return self._wrap(self.data + self._coerce(other))

    __radd__ = __add__

    def __sub__(self, other):
        return self._wrap(self.data - self._coerce(other))

    def __rsub__(self, other):
        return self._wrap(self._coerce(other) - self.data)

    def __neg__(self):
        return self._wrap(-self.data)

    def __pos__(self):
        return self

    def __mul__(self, other):
        if isinstance(other, Multivector):
            return self._wrap(self.algebra.product(self.data, other.data, "gp"))
        return self._wrap(self.data * np.asarray(other, dtype=float)[..., None])

    def __rmul__(self, other):
        return self._wrap(self.data * np.asarray(other, dtype=float)[..., None])

    def __truediv__(self, other):
        if isinstance(other, Multivector):
            return self * other.inv()
        return self._wrap(self.data / np.asarray(other, dtype=float)[..., None])

    def __xor__(self, other):
        if isinstance(other, Multivector):
            return self._wrap(self.algebra.product(self.data, other.data, "op"))
        return self * other

    def __rxor__(self, other):
        return self * other

    def __or__(self, other):
        if isinstance(other, Multivector):
            return self._wrap(self.algebra.product(self.data, other.data, "ip"))
        return self._wrap(np.zeros_like(self.data))

    def __ror__(self, other):
        return self._wrap(np.zeros_like(self.data))

    def __invert__(self):
        return self.reverse()

    # ------------------------------------------------------------ unary ops
    def reverse(self) -> "Multivector":
        """Reversion ``~X`` (§1.1): ``e_i e_j .. e_k -> e_k .. e_j e_i``."""
        return self._wrap(self.data * self.algebra.reverse_signs)

    def involute(self) -> "Multivector":
        """Grade involution ``X^``: grade-k part times ``(-1)^k``."""
        return self._wrap(self.data * self.algebra.involute_signs)

    def grade(self, *ks: int) -> "Multivector":
        """Grade projection ``<X>_k`` (several grades: their sum)."""
        keep = np.isin(self.algebra.grades, ks)
        return self._wrap(np.where(keep, self.data, 0.0))

    def grades_present(self, tol: float = 0.0) -> list[int]:
        """Grades with some component of magnitude > ``tol`` in the batch."""
        nz = np.any(np.abs(self.data) > tol, axis=tuple(range(self.data.ndim - 1)))
        return sorted(set(self.algebra.grades[nz].tolist()))

    def dual(self) -> "Multivector":
        """Dual ``X* = X I`` as in §1.1."""
        return self * self.algebra.pseudoscalar

    def undual(self) -> "Multivector":
        """Inverse of :meth:`dual`: ``X I^{-1}``."""
        return self * self.algebra.pseudoscalar.inv()

    def norm2(self) -> np.ndarray:
        """``<X ~X>_0`` (may be negative in a mixed signature)."""
        return np.sum(self.data * self.data * self.algebra.square_signs, axis=-1)

    def norm(self) -> np.ndarray:
        """``sqrt(|<X ~X>_0|)``."""
        return np.sqrt(np.abs(self.norm2()))

    def inv(self) -> "Multivector":
        """Inverse of a versor (or blade): ``~X / (X ~X)``.

        Raises
        ------
        ValueError
            If ``X ~X`` is not a scalar (``X`` is not a versor).
        """
        r = self.reverse()
        xx = (self * r).data
        s = xx[..., 0]
        if not np.allclose(xx[..., 1:], 0.0, atol=1e-9 * np.max(np.abs(s), initial=1.0)):
            raise ValueError("inverse: X ~X is not a scalar; X is not a versor")
        return self._wrap(r.data / s[..., None])

    def sandwich(self, X: "Multivector") -> "Multivector":
        """``V X ~V`` (eq. 3 with ``~R = R^{-1}`` for rotors)."""
        return self * X * self.reverse()

    # ---------------------------------------------------------------- misc
    def __repr__(self):
        if self.data.ndim == 1:
            return f"Multivector({self})"
        return f"Multivector(shape={self.shape}, algebra=G({self.algebra.p},{self.algebra.q}))"

    def __str__(self):
        if self.data.ndim != 1:
            return repr(self)
        parts = []
        for c, nm in zip(self.data.tolist(), self.algebra.blade_names):
            if c != 0:
                parts.append(f"{c:.6g}" if nm == "1" else f"{c:.6g} {nm}")
        return " + ".join(parts) if parts else "0"

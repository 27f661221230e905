"""Mesh deformation by key rotors (§3.5 of the paper, Figs. 3 and 4).

Chosen parts of a mesh are given *key rotors* ``R_j`` that they must move
with ("grab a corner and twist it into place").  Every vertex ``x`` gets the
rotor interpolated from the key rotors by weights ``w_j(x)`` (a partition of
unity, ``sum_j w_j = 1``), by direct linear interpolation of the generators
(§3)::

    B(x) = lam sum_j w_j(x) ell(R_j),     x -> exp(B(x)) F(x) ~exp(B(x))

``lam`` in [0, 1] animates the deformation from the rest pose (0) to the key
rotors (1).  The weights are continuous functions of the rest position, so the
deformed positions are too: the mesh keeps its connectivity (the face array is
untouched) and cannot tear; vertices that coincide at rest (duplicated along
the seams of a flat-shaded mesh) stay together.  A vertex with ``w_j = 1``
moves exactly by ``R_j``, and if all key rotors are the same rigid motion the
whole mesh moves rigidly by it.

Weights: :func:`trilinear_weights` interpolates the rotors of the eight
corners of a box (the cube of Fig. 3, and any mesh placed inside that box,
Fig. 4, "distorted by the same rotors"); :func:`shepard_weights` attaches key
rotors to arbitrary handle points (inverse-distance weights, exactly 1 at a
handle).

Speed: for rigid key rotors (no dilation) :class:`RotorDeformer` evaluates
``exp(B)`` and its action on the vertex in closed form (§2.1) with about 80
branch-free float64 operations per vertex (no multivector is formed), either
in numpy (in place, in cache-sized blocks, ``threads`` chunks in parallel) or
traced into one kernel by Dr.Jit's LLVM backend; see
``benchmarks/bench_deform.py``.  Key rotors with a dilation (§3.4) go through
the general rotor path (:func:`~raycga.cga.rotors.rotor_exp` and the rotor's
affine map read off its components, :func:`~raycga.cga.rotors.apply_to_points`),
which is exact (to ``eps`` of the mesh's extent, however far from the origin)
but slower.

Examples
--------
>>> import numpy as np
>>> from raycga.cga import rotation, translation
>>> V, F = cube_mesh(2)
>>> W = trilinear_weights(V)                       # corners of the bounding box
>>> keys = [translation([0.0, 0, 0])] * 4 + [rotation([0, 0, 1.0], 0.8)] * 4   # twist the top
>>> Vd = RotorDeformer(V, W)(keys)
>>> bool(np.allclose(Vd[V[:, 2] == -1], V[V[:, 2] == -1]))   # the bottom stays
True
>>> Vd.shape == V.shape
True
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .. import llvm_status
from ..cga.algebra import Multivector
from ..cga.conformal import G41, up, down
from ..cga.rotors import apply_to_points, bivector_parts, rotation, translation
from .motion import _check_lam as _motion_check_lam
from .motion import _exp7
from .motion import generators as _generators
from .motion import key_rotors as _key_rotors

__all__ = [
    "box_corners", "trilinear_weights", "shepard_weights", "twist_about", "RotorDeformer",
    "deform", "deform_reference", "key_generators", "cube_mesh", "torus_knot_mesh",
    "vertex_normals", "edges", "demo_key_rotors",
]

_TINY = 1e-300


# ------------------------------------------------------------------ weights
def box_corners(lo, hi) -> np.ndarray:
    """The 8 corners of the box ``[lo, hi]``; corner ``i = ix + 2 iy + 4 iz``.

    Examples
    --------
    >>> box_corners([0, 0, 0], [1, 2, 3])[[0, 1, 2, 7]]
    array([[0., 0., 0.],
           [1., 0., 0.],
           [0., 2., 0.],
           [1., 2., 3.]])
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    bits = (np.arange(8)[:, None] >> np.arange(3)) & 1
    return np.where(bits == 1, hi, lo)


def trilinear_weights(vertices, lo=None, hi=None) -> np.ndarray:
    """Trilinear weights ``(V, 8)`` of the vertices on the corners of a box.

    The box defaults to the vertices' bounding box; vertices outside it take
    the weights of the nearest point of the box (continuous everywhere).
    Rows sum to 1; a vertex at corner ``i`` has ``w_i = 1``.

    Examples
    --------
    >>> trilinear_weights([[0.5, 0.0, 0.0], [1.0, 1.0, 1.0]], [0, 0, 0], [1, 1, 1])
    array([[0.5, 0.5, 0. , 0. , 0. , 0. , 0. , 0. ],
           [0. , 0. , 0. , 0. , 0. , 0. , 0. , 1. ]])
    """
    x = _check_vertices(vertices)
    lo = x.min(axis=0) if lo is None else np.asarray(lo, float)
    hi = x.max(axis=0) if hi is None else np.asarray(hi, float)
    if np.any(hi <= lo):
        raise ValueError(f"the box [{lo.tolist()}, {hi.tolist()}] is empty or flat")
    u = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    bits = (np.arange(8)[None, :, None] >> np.arange(3)[None, None, :]) & 1
    f = np.where(bits == 1, u[:, None, :], 1.0 - u[:, None, :])
    return f.prod(axis=-1)


def shepard_weights(vertices, handles, power: float = 2.0) -> np.ndarray:
    """Inverse-distance (Shepard) weights ``(V, J)`` on handle points.

    ``w_j = d_j^-p / sum_k d_k^-p``: continuous, a partition of unity, and
    exactly 1 at handle ``j`` (0 at the others).

    Examples
    --------
    >>> np.round(shepard_weights([[0.0, 0, 0], [1.0, 0, 0]], [[0.0, 0, 0], [3.0, 0, 0]]), 6)
    array([[1. , 0. ],
           [0.8, 0.2]])
    """
    x = _check_vertices(vertices)
    h = np.asarray(handles, dtype=float)
    if h.ndim != 2 or h.shape[1] != 3 or len(h) < 1:
        raise ValueError(f"handles must have shape (J, 3), got {h.shape}")
    if not power > 0:
        raise ValueError(f"power must be > 0, got {power}")
    d2 = np.sum((x[:, None, :] - h[None, :, :]) ** 2, axis=-1)
    at = d2 == 0
    with np.errstate(divide="ignore"):
        inv = np.where(at, 0.0, d2 ** (-power / 2))
    w = inv / np.where(inv.sum(-1, keepdims=True) > 0, inv.sum(-1, keepdims=True), 1.0)
    hit = at.any(axis=1)
    w[hit] = at[hit] / at[hit].sum(-1, keepdims=True)
    return w


def twist_about(point, axis, angle, move=(0.0, 0.0, 0.0)) -> Multivector:
    """The rotor that turns a part about ``point`` and then moves it by ``move``.

    ``T_{point + move} R_{axis, angle} T_{-point}``: "grab it at ``point`` and
    twist".

    Examples
    --------
    >>> from raycga.cga import apply_to_points
    >>> R = twist_about([1.0, 1, 1], [0, 0, 1.0], np.pi / 2, move=[0, 0, 0.5])
    >>> np.round(apply_to_points(R, [[1.0, 1, 1], [2.0, 1, 1]]), 12) + 0.0
    array([[1. , 1. , 1.5],
           [1. , 2. , 1.5]])
    """
    p = np.asarray(point, dtype=float)
    return translation(p + np.asarray(move, float)) * rotation(axis, angle) * translation(-p)


def _check_vertices(vertices) -> np.ndarray:
    x = np.asarray(vertices, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"vertices must have shape (V, 3), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("vertices must be finite")
    return x


def key_generators(key_rotors=None, generators=None) -> np.ndarray:
    """Key generators ``(J, 7)`` = ``(s, t, omega)`` of ``ell(R_j)`` (or given).

    ``generators`` (a bivector :class:`Multivector` or an array ``(J, 7)``)
    bypasses ``ell`` (whose rotation angle is at most ``pi``) for twists of
    more than half a turn.
    """
    if generators is not None:
        if isinstance(generators, Multivector):
            s, t, w = bivector_parts(generators)
            g = np.concatenate([s, t, w[..., None]], -1)
        else:
            g = np.asarray(generators, dtype=float)
        if g.ndim != 2 or g.shape[1] != 7:
            raise ValueError(f"key generators must have shape (J, 7), got {g.shape}")
    else:
        if key_rotors is None:
            raise ValueError("give key rotors or key generators")
        if isinstance(key_rotors, Multivector) and key_rotors.data.ndim == 1:
            key_rotors = [key_rotors]
        g = _generators(_key_rotors(key_rotors))
    if not np.all(np.isfinite(g)):
        raise ValueError("key generators must be finite")
    return g


# --------------------------------------------------------------- the kernel
def _rigid_kernel(G: np.ndarray, X: np.ndarray, out: np.ndarray, lam: float,
                  S: np.ndarray) -> None:
    """``exp(lam B) x ~exp(lam B)`` for ``B = s I3 + t n`` in closed form (§2.1).

    ``G`` is ``(6, n)`` (rows ``s, t``), ``X`` and ``out`` are ``(3, n)``,
    ``S`` is scratch ``(>= 20, n)``.  With ``phi = |s|``, ``c = cos phi``,
    ``sc = sinc phi``, the rotor is ``R = T_d R_Q`` with ``R_Q = c + sc S``
    (quaternion ``(c, -v)``, ``v = sc s``) and, from ``exp(B) = [c + sin(phi)
    P][1 + t_perp n] + sinc(phi) t_par n``::

        x' = x + 2 [v x (v x x) - c (v x x) - D]
        D  = c sc t + sc^2 t x s + (1 - c sc)/phi^2 (t . s) s      (d = -2 D)

    The ``(1 - c sc)/phi^2`` cancellation costs only ``eps |t|`` absolutely
    (its term is ``O(phi^2)``), and ``phi^2 + 1e-300`` makes ``phi = 0``
    exact without a branch.  Every operation is in place on the scratch rows.
    """
    mul, add, sub = np.multiply, np.add, np.subtract
    s = S[0:3]
    t = S[3:6]
    mul(G, lam, out=S[0:6])
    s0, s1, s2 = s
    t0, t1, t2 = t
    x0, x1, x2 = X
    p2, phi, c, sc, tmp, k = S[6:12]
    v0, v1, v2 = S[12:15]
    a0, a1, a2 = S[15:18]
    q0, q1 = S[18:20]
    mul(s0, s0, out=p2); mul(s1, s1, out=tmp); p2 += tmp; mul(s2, s2, out=tmp); p2 += tmp
    p2 += _TINY
    np.sqrt(p2, out=phi)
    np.cos(phi, out=c)
    np.sin(phi, out=sc)
    sc /= phi
    mul(sc, s0, out=v0); mul(sc, s1, out=v1); mul(sc, s2, out=v2)
    # a = v x x
    mul(v1, x2, out=a0); mul(v2, x1, out=tmp); a0 -= tmp
    mul(v2, x0, out=a1); mul(v0, x2, out=tmp); a1 -= tmp
    mul(v0, x1, out=a2); mul(v1, x0, out=tmp); a2 -= tmp
    o0, o1, o2 = out
    # o = v x a - c a
    mul(v1, a2, out=o0); mul(v2, a1, out=tmp); o0 -= tmp; mul(c, a0, out=tmp); o0 -= tmp
    mul(v2, a0, out=o1); mul(v0, a2, out=tmp); o1 -= tmp; mul(c, a1, out=tmp); o1 -= tmp
    mul(v0, a1, out=o2); mul(v1, a0, out=tmp); o2 -= tmp; mul(c, a2, out=tmp); o2 -= tmp
    # coefficients of D: c sc -> c, sc^2 -> q0, k (t . s) -> k
    mul(c, sc, out=c)
    sub(1.0, c, out=k); k /= p2
    mul(t0, s0, out=tmp); mul(t1, s1, out=q1); tmp += q1; mul(t2, s2, out=q1); tmp += q1
    k *= tmp
    mul(sc, sc, out=q0)
    # o -= D, component by component (t x s = (t1 s2 - t2 s1, t2 s0 - t0 s2, t0 s1 - t1 s0))
    mul(t1, s2, out=tmp); mul(t2, s1, out=q1); tmp -= q1; tmp *= q0; o0 -= tmp
    mul(t2, s0, out=tmp); mul(t0, s2, out=q1); tmp -= q1; tmp *= q0; o1 -= tmp
    mul(t0, s1, out=tmp); mul(t1, s0, out=q1); tmp -= q1; tmp *= q0; o2 -= tmp
    mul(c, t0, out=tmp); o0 -= tmp; mul(k, s0, out=tmp); o0 -= tmp
    mul(c, t1, out=tmp); o1 -= tmp; mul(k, s1, out=tmp); o1 -= tmp
    mul(c, t2, out=tmp); o2 -= tmp; mul(k, s2, out=tmp); o2 -= tmp
    # x' = x + 2 o
    o0 += o0; o0 += x0
    o1 += o1; o1 += x1
    o2 += o2; o2 += x2


_BLOCK = 8192
_NSCRATCH = 20


def _rigid_kernel_dr(G, X, lam):
    """:func:`_rigid_kernel` written for Dr.Jit arrays (the same float64 formulas)."""
    import drjit as dr

    s0, s1, s2, t0, t1, t2 = (g * lam for g in G)
    x0, x1, x2 = X
    p2 = dr.fma(s0, s0, dr.fma(s1, s1, s2 * s2)) + _TINY
    phi = dr.sqrt(p2)
    sn, c = dr.sincos(phi)
    sc = sn / phi
    v0, v1, v2 = sc * s0, sc * s1, sc * s2
    a0, a1, a2 = v1 * x2 - v2 * x1, v2 * x0 - v0 * x2, v0 * x1 - v1 * x0
    o0 = v1 * a2 - v2 * a1 - c * a0
    o1 = v2 * a0 - v0 * a2 - c * a1
    o2 = v0 * a1 - v1 * a0 - c * a2
    csc = c * sc
    k = (1.0 - csc) / p2 * (t0 * s0 + t1 * s1 + t2 * s2)
    q0 = sc * sc
    o0 = o0 - (q0 * (t1 * s2 - t2 * s1) + csc * t0 + k * s0)
    o1 = o1 - (q0 * (t2 * s0 - t0 * s2) + csc * t1 + k * s1)
    o2 = o2 - (q0 * (t0 * s1 - t1 * s0) + csc * t2 + k * s2)
    return x0 + 2.0 * o0, x1 + 2.0 * o1, x2 + 2.0 * o2


def _drjit_usable() -> bool:
    try:
        if llvm_status().path is None:
            return False
        import drjit as dr

        return bool(dr.has_backend(dr.JitBackend.LLVM))
    except Exception:
        return False


def _llvm_reason() -> str:
    try:
        return llvm_status().reason or "not available"
    except Exception as e:
        return str(e)


class RotorDeformer:
    """Deform a fixed mesh by key rotors, many times (one call per frame).

    Parameters
    ----------
    vertices : array_like (V, 3)
        Rest positions.
    weights : array_like (V, J)
        Weights of the key rotors per vertex; each row must sum to 1.
    threads : int, optional
        numpy backend: chunks evaluated in parallel (default:
        ``min(2, os.cpu_count())``).
    backend : {"auto", "numpy", "drjit"}
        Where the closed-form kernel runs for rigid key rotors: numpy
        (float64, in place), or the same float64 arithmetic traced once by
        Dr.Jit's LLVM backend into a vectorised, multi-threaded kernel
        (compiled on first use, not at import).  ``"auto"`` picks Dr.Jit when
        its LLVM backend is usable (:func:`raycga.llvm_status`).

    Notes
    -----
    The blended generators ``sum_j w_j ell(R_j)`` are cached for the last key
    rotors seen (compared by value), so animating ``lam`` with fixed keys
    costs only the closed-form kernel per frame.

    Examples
    --------
    >>> from raycga.cga import rotation
    >>> d = RotorDeformer([[1.0, 0, 0], [0.0, 0, 0]], [[1.0, 0.0], [0.5, 0.5]])
    >>> np.round(d([rotation([0, 0, 1.0], np.pi / 2), rotation([0, 0, 1.0], 0.0)]), 12) + 0.0
    array([[0., 1., 0.],
           [0., 0., 0.]])
    """

    def __init__(self, vertices, weights, threads: int | None = None, backend: str = "auto"):
        if backend not in ("auto", "numpy", "drjit"):
            raise ValueError(f"backend must be 'auto', 'numpy' or 'drjit', got '{backend}'")
        if backend == "auto":
            backend = "drjit" if _drjit_usable() else "numpy"
        elif backend == "drjit" and not _drjit_usable():
            raise ValueError("the drjit backend needs Dr.Jit's LLVM backend: "
                             f"{_llvm_reason()}")
        self.backend = backend
        self._dj = None
        x = _check_vertices(vertices)
        w = np.asarray(weights, dtype=float)
        if w.ndim != 2 or w.shape[0] != x.shape[0]:
            raise ValueError(f"weights must have shape (V, J) = ({x.shape[0]}, J), "
                             f"got {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("weights must be finite")
        dev = np.abs(w.sum(axis=1) - 1.0)
        if np.any(dev > 1e-9):
            i = int(np.argmax(dev))
            raise ValueError(f"the weights of vertex {i} sum to {w[i].sum():.12g}, not 1 "
                             "(they must be a partition of unity)")
        self.vertices = x
        self.weights = w
        self._XT = np.ascontiguousarray(x.T)
        self._WT = np.ascontiguousarray(w.T)
        self.threads = max(1, int(threads if threads is not None else min(2, os.cpu_count() or 1)))
        n = x.shape[0]
        cuts = np.linspace(0, n, self.threads + 1).astype(int)
        self._chunks = [(int(a), int(b)) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]
        self._scratch = [np.empty((_NSCRATCH, _BLOCK)) for _ in self._chunks]
        self._pool = ThreadPoolExecutor(len(self._chunks)) if len(self._chunks) > 1 else None
        self._key_data = None
        self._G = None
        self._Gd = None

    def set_keys(self, key_rotors=None, generators=None) -> np.ndarray:
        """Set the key rotors (or generators); returns the per-vertex generators (7, V)."""
        g = key_generators(key_rotors, generators)
        if g.shape[0] != self.weights.shape[1]:
            raise ValueError(f"{g.shape[0]} key rotors for {self.weights.shape[1]} weight "
                             "columns")
        G = g.T @ self._WT
        if np.all(np.abs(g[:, 6]) <= 1e-14):
            G[6] = 0.0
        self._G = G
        self._Gd = None
        return G

    def _keys_changed(self, key_rotors, generators) -> bool:
        if generators is not None:
            data = ("g", np.array(generators.data if isinstance(generators, Multivector)
                                  else generators, dtype=float))
        elif isinstance(key_rotors, Multivector):
            data = ("r", key_rotors.data.copy())
        else:
            try:
                data = ("r", np.array([r.data for r in key_rotors]))
            except (AttributeError, TypeError):
                data = ("m", np.array(key_rotors, dtype=float))
        old = self._key_data
        self._key_data = data
        return (old is None or old[0] != data[0] or old[1].shape != data[1].shape
                or not np.array_equal(old[1], data[1]))

    def _current(self, key_rotors, generators) -> np.ndarray:
        if key_rotors is not None or generators is not None:
            if self._keys_changed(key_rotors, generators) or self._G is None:
                try:
                    self.set_keys(key_rotors, generators)
                except BaseException:
                    self._key_data = None
                    raise
        if self._G is None:
            raise ValueError("no key rotors set")
        return self._G

    def __call__(self, key_rotors=None, lam: float = 1.0, generators=None) -> np.ndarray:
        """Deformed vertex positions ``(V, 3)`` (see the module docstring)."""
        lam = _check_lam(lam)
        G = self._current(key_rotors, generators)
        if np.any(G[6] != 0):                          # dilations: the general path
            return _general_path(self.vertices, lam * G)
        if self.backend == "drjit":
            return self._call_drjit(G, lam)
        out = np.empty((3, self.vertices.shape[0]))

        def work(c):
            (a, b), S = self._chunks[c], self._scratch[c]
            for i in range(a, b, _BLOCK):
                j = min(b, i + _BLOCK)
                _rigid_kernel(G[:6, i:j], self._XT[:, i:j], out[:, i:j], lam, S[:, :j - i])

        if self._pool is None:
            for c in range(len(self._chunks)):
                work(c)
        else:
            list(self._pool.map(work, range(len(self._chunks))))
        return out.T

    def _call_drjit(self, G, lam):
        import drjit as dr
        from drjit.llvm import Float64

        if self._dj is None:
            self._dj = [Float64(np.ascontiguousarray(r)) for r in self._XT]
        if self._Gd is None:
            self._Gd = [Float64(np.ascontiguousarray(r)) for r in G[:6]]
        # lam as an opaque variable: one compiled kernel for every lam
        r = _rigid_kernel_dr(self._Gd, self._dj, dr.opaque(Float64, lam))
        dr.eval(*r)
        return np.stack([np.asarray(c.numpy()) for c in r], axis=-1)

    def close(self):
        """Stop the worker threads."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _check_lam(lam) -> float:
    return float(_motion_check_lam(lam, 0.0, 1.0))


def _general_path(x: np.ndarray, G: np.ndarray) -> np.ndarray:
    """Any generators (with dilation): a rotor per vertex and its affine map."""
    R = _exp7(G.T)
    out = np.empty_like(x)
    step = 8192
    for a in range(0, x.shape[0], step):
        out[a:a + step] = apply_to_points(R[a:a + step], x[a:a + step])
    return out


def deform(vertices, weights, key_rotors=None, lam: float = 1.0, generators=None,
           threads: int | None = None, backend: str = "auto") -> np.ndarray:
    """One-shot :class:`RotorDeformer` (``RotorDeformer(vertices, weights)(...)``)."""
    d = RotorDeformer(vertices, weights, threads=threads, backend=backend)
    try:
        return d(key_rotors, lam, generators)
    finally:
        d.close()


def deform_reference(vertices, weights, key_rotors=None, lam: float = 1.0,
                     generators=None) -> np.ndarray:
    """The naive per-vertex multivector path (the benchmark's baseline).

    Per vertex: ``B = lam sum_j w_j ell(R_j)`` as a bivector, ``R = exp(B)``
    (:func:`~raycga.cga.rotors.rotor_exp`), ``Y = R F(x) ~R`` with the full
    32 x 32-component geometric product, and ``x' = F^-1(Y)`` (eqs. 5, 6).
    """
    x = _check_vertices(vertices)
    w = np.asarray(weights, dtype=float)
    lam = _check_lam(lam)
    g = key_generators(key_rotors, generators)
    G = lam * (w @ g)
    R = _exp7(G)
    X = up(x)
    Y = G41.product(G41.product(R.data, X.data, sparse=False),
                    R.data * G41.reverse_signs, sparse=False)
    return down(Multivector(G41, Y))


# ------------------------------------------------------------------ meshes
def cube_mesh(n: int = 16, half: float = 1.0):
    """A cube ``[-half, half]^3`` with an ``n x n`` grid on each face.

    Each face has its own vertices (flat-shaded seams: the edge vertices are
    duplicated), ``6 (n+1)^2`` vertices and ``12 n^2`` outward triangles.

    Examples
    --------
    >>> V, F = cube_mesh(2)
    >>> V.shape, F.shape
    ((54, 3), (48, 3))
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    g = np.linspace(-half, half, n + 1)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    uu, vv = uu.ravel(), vv.ravel()
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    a = ii * (n + 1) + jj
    quads = np.stack([a, a + (n + 1), a + (n + 1) + 1, a + 1], -1)
    verts, faces = [], []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            p = np.empty((uu.size, 3))
            o1, o2 = (axis + 1) % 3, (axis + 2) % 3
            p[:, axis] = sgn * half
            p[:, o1], p[:, o2] = uu, vv
            q = quads if sgn > 0 else quads[:, ::-1]
            base = sum(len(v) for v in verts)
            faces.append(np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]) + base)
            verts.append(p)
    return np.concatenate(verts), np.concatenate(faces).astype(np.int64)


def torus_knot_mesh(n_along: int = 360, n_around: int = 100, p: int = 2, q: int = 3,
                    tube: float = 0.16):
    """A closed tube around a ``(p, q)`` torus knot (a trefoil by default).

    ``n_along * n_around`` vertices (36,000 by default) on a periodic grid,
    ``2 n_along n_around`` outward triangles, watertight.  Fits in
    ``[-1, 1]^3`` (the box of :func:`demo_key_rotors`).

    Examples
    --------
    >>> V, F = torus_knot_mesh(36, 10)
    >>> V.shape, F.shape, bool(np.abs(V).max() <= 1.0)
    ((360, 3), (720, 3), True)
    """
    if n_along < 3 or n_around < 3:
        raise ValueError("n_along and n_around must be >= 3")
    t = np.linspace(0, 2 * np.pi, n_along, endpoint=False)
    r = 0.58 + 0.24 * np.cos(q * t)
    C = np.stack([r * np.cos(p * t), r * np.sin(p * t), 0.68 * np.sin(q * t)], -1)
    T = np.roll(C, -1, 0) - np.roll(C, 1, 0)
    T /= np.linalg.norm(T, axis=-1, keepdims=True)
    # frame: the radial direction made normal to the tangent (never parallel to
    # it, the knot always winds round the z axis), so the tube closes up
    rad = np.stack([np.cos(p * t), np.sin(p * t), np.zeros_like(t)], -1)
    N2 = rad - np.sum(rad * T, -1, keepdims=True) * T
    N2 /= np.linalg.norm(N2, axis=-1, keepdims=True)
    B2 = np.cross(T, N2)
    th = np.linspace(0, 2 * np.pi, n_around, endpoint=False)
    V = (C[:, None, :] + tube * (np.cos(th)[None, :, None] * N2[:, None, :]
                                 + np.sin(th)[None, :, None] * B2[:, None, :]))
    V = V.reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_along), np.arange(n_around), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a = i * n_around + j
    b = ((i + 1) % n_along) * n_around + j
    c = ((i + 1) % n_along) * n_around + (j + 1) % n_around
    d = i * n_around + (j + 1) % n_around
    F = np.concatenate([np.stack([a, c, b], -1), np.stack([a, d, c], -1)])
    return V, F.astype(np.int64)


def edges(faces) -> np.ndarray:
    """Unique undirected edges ``(E, 2)`` of a triangle mesh, with their face counts.

    Returns
    -------
    edges : ndarray (E, 2)
    counts : ndarray (E,)
        How many faces share each edge (2 everywhere for a closed manifold).
    """
    f = np.asarray(faces)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    e = np.sort(e, axis=1)
    u, counts = np.unique(e, axis=0, return_counts=True)
    return u, counts


def vertex_normals(vertices, faces) -> np.ndarray:
    """Area-weighted vertex normals (unit)."""
    v = np.asarray(vertices, float)
    f = np.asarray(faces)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    ln = np.linalg.norm(n, axis=-1, keepdims=True)
    return n / np.where(ln > 0, ln, 1.0)


# ------------------------------------------------------------------- demos
def demo_key_rotors():
    """The key rotors of the demo (the cube of Fig. 3), on the corners of ``[-1, 1]^3``.

    The bottom corners stay, the top face is twisted by 50 degrees about the
    vertical axis, and the top corner ``(1, 1, 1)`` is grabbed, twisted a
    further 70 degrees about its diagonal and pulled out and up.

    Returns
    -------
    list of Multivector (8,), ordered as :func:`box_corners`
    """
    corners = box_corners([-1.0] * 3, [1.0] * 3)
    keys = []
    top = rotation([0, 0, 1.0], np.radians(50.0))
    for c in corners:
        if c[2] < 0:
            keys.append(translation([0.0, 0.0, 0.0]))
        elif np.all(c > 0):
            grab = twist_about(c, [1.0, 1.0, 1.0], np.radians(70.0), move=[0.35, 0.35, 0.45])
            keys.append(top * grab)
        else:
            keys.append(top)
    return keys

"""Conics of the image plane (numpy only): type, evaluation, foot points, curvature.

A pixel conic is a symmetric 3x3 matrix ``C`` with ``[u, v, 1] C [u, v, 1]^T
= 0``; its coefficient vector is ``(a, b, c, d, e, f)`` of ``a u^2 + b u v +
c v^2 + d u + e v + f = 0``.  The line images of every central rig are such
conics (:meth:`raycga.cameras.UnifiedCamera.conic_from_normal`).
"""
from __future__ import annotations

import numpy as np

__all__ = ["conic_type", "conic_eval", "conic_foot", "conic_curvature_radius", "conic_vec",
           "conic_mat"]


def conic_type(C, rtol=1e-9):
    """Kind of the (non-degenerate) pixel conic ``C``: ``'circle'``,
    ``'ellipse'``, ``'parabola'`` or ``'hyperbola'`` (from the quadratic part).

    Examples
    --------
    >>> conic_type(np.diag([1.0, 1.0, -4.0])), conic_type(np.diag([1.0, -2.0, 1.0]))
    ('circle', 'hyperbola')
    """
    C = np.asarray(C, dtype=np.float64)
    a, b, c = C[0, 0], C[0, 1], C[1, 1]
    s = max(abs(a), abs(c), abs(b), 1e-300)
    if abs(b) <= rtol * s and abs(a - c) <= rtol * s:
        return "circle"
    det = (a * c - b * b) / (s * s)
    if abs(det) <= rtol:
        return "parabola"
    return "ellipse" if det > 0 else "hyperbola"


def conic_eval(C, x):
    """``F = h^T C h`` and ``grad F`` (pixels) at points ``x`` (N, 2)."""
    h = np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)
    Ch = h @ C
    return np.einsum("...i,...i->...", h, Ch), 2.0 * Ch[..., :2]


def conic_foot(C, q, iters=12):
    """Nearest points on the conic ``C`` to the points ``q`` (N, 2) and their distances.

    Alternates a Newton step onto the curve, ``x -= F grad F / |grad F|^2``,
    with the projection of ``q`` onto the tangent at ``x``; started at ``q``
    this converges to the orthogonal foot point on the nearby branch.

    Examples
    --------
    >>> C = np.diag([1.0, 1.0, -25.0])                      # circle of radius 5
    >>> x, d = conic_foot(C, np.array([[6.0, 0.0], [0.0, -4.5]]))
    >>> np.round(x, 12), np.round(d, 12)
    (array([[ 5.,  0.],
           [ 0., -5.]]), array([1. , 0.5]))
    """
    q = np.asarray(q, dtype=np.float64)
    x = q.copy()
    for _ in range(iters):
        F, G = conic_eval(C, x)
        g2 = np.sum(G * G, axis=-1)
        x = x - (F / g2)[..., None] * G
        _, G = conic_eval(C, x)
        t = np.stack([-G[..., 1], G[..., 0]], axis=-1) / np.sqrt(np.sum(G * G, axis=-1))[..., None]
        x = x + np.sum((q - x) * t, axis=-1)[..., None] * t
    F, G = conic_eval(C, x)
    x = x - (F / np.sum(G * G, axis=-1))[..., None] * G
    return x, np.hypot(q[..., 0] - x[..., 0], q[..., 1] - x[..., 1])


def conic_curvature_radius(C, x):
    """Radius of curvature of the conic ``C`` at points ``x`` on it (pixels)."""
    _, G = conic_eval(C, x)
    Fx, Fy = G[..., 0], G[..., 1]
    Fxx, Fxy, Fyy = 2 * C[0, 0], 2 * C[0, 1], 2 * C[1, 1]
    k = np.abs(Fy * Fy * Fxx - 2 * Fx * Fy * Fxy + Fx * Fx * Fyy) / (Fx * Fx + Fy * Fy) ** 1.5
    with np.errstate(divide="ignore"):
        return 1.0 / k


def conic_vec(C):
    """``(a, b, c, d, e, f)`` of ``a u^2 + b u v + c v^2 + d u + e v + f`` (unit norm)."""
    v = np.array([C[0, 0], 2 * C[0, 1], C[1, 1], 2 * C[0, 2], 2 * C[1, 2], C[2, 2]])
    return v / np.linalg.norm(v)


def conic_mat(v):
    a, b, c, d, e, f = v
    return np.array([[a, b / 2, d / 2], [b / 2, c, e / 2], [d / 2, e / 2, f]])

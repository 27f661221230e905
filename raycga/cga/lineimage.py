"""Line images in a para-catadioptric camera (§5).

Coordinates are the paper's: mirror axis ``e1``, focus at the origin, mirror
the paraboloid ``2 x1 = x2^2 + x3^2 - 1`` (``alpha = 1``, ``ell = 1``),
orthographic camera looking along ``e1``, image plane spanned by ``e2, e3``.

Sign convention of eq. (15)
---------------------------
With ``X* = X I`` (§1.1) the printed ``L = [m I3 + ((a ^ m) I3) n]^*`` is
the line through ``-a`` (direction ``m``): ``F(-a) ^ L = 0``.  The line
through ``a`` has the moment term the other way round,
``[m I3 + n ((a ^ m) I3)]^*`` (``v n = -n v`` for the spatial vector
``v``), which is what :func:`line_from_plucker` builds; the two differ only
by ``a -> -a``, under which eq. (16) is invariant (it depends on
``a x m`` only through ratios).  Likewise the printed
``S1 = [e23 + (x e3 - y e2) n]^*`` is the ray through ``(0, -x, -y)``;
:func:`image_ray` is the ray through ``(0, x, y)``, and reflecting it in the
mirror (§4.3) gives exactly eq. (13).

Examples
--------
>>> import numpy as np
>>> img = para_line_image_cga([1.0, 2.0, 3.0], [0.6, 0.0, 0.8])
>>> ref = para_line_image_eq16([1.0, 2.0, 3.0], [0.6, 0.0, 0.8])
>>> bool(np.allclose(img.center, ref.center) and np.allclose(img.radius, ref.radius))
True
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .algebra import Multivector
from .conformal import G41, I, I3, n, nbar, meet

__all__ = [
    "line_from_plucker", "image_ray", "reflected_image_ray", "LineImage",
    "para_line_image_cga", "para_line_image_eq16", "line_image_condition",
]


def _spatial(v) -> Multivector:
    v = np.asarray(v, dtype=float)
    return G41.vector(np.concatenate([v, np.zeros(v.shape[:-1] + (2,))], axis=-1))


def line_from_plucker(a, m) -> Multivector:
    """Line through ``a`` with direction ``m`` in the dual form of eq. (15).

    ``L = [m I3 + n ((a ^ m) I3)]^*`` (see the module note on the sign of
    the moment term).  Equal to ``-F(a) ^ F(a + m) ^ n``.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga.conformal import up, line
    >>> L = line_from_plucker([1.0, 2, 3], [0.0, 0, 1])
    >>> bool(np.allclose(L.data, -line(up([1.0, 2, 3]), up([1.0, 2, 4])).data))
    True
    """
    A, M = _spatial(a), _spatial(m)
    return (M * I3 + n * ((A ^ M) * I3)).grade(2).dual()


def image_ray(x, y) -> Multivector:
    """The ray of image point ``x e2 + y e3``: direction ``e1`` through it (§5)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    a = np.stack(np.broadcast_arrays(np.zeros_like(x * y), x + 0 * y, y + 0 * x), axis=-1)
    return line_from_plucker(a, np.array([1.0, 0.0, 0.0]))


def reflected_image_ray(x, y) -> Multivector:
    """``S2 = (1 - x^2 - y^2)/2 e145 - x e245 - y e345`` (eq. 13)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    x, y = np.broadcast_arrays(x, y)
    d = np.zeros(x.shape + (32,))
    d[..., G41.index("e145")] = 0.5 * (1.0 - x * x - y * y)
    d[..., G41.index("e245")] = -x
    d[..., G41.index("e345")] = -y
    return Multivector(G41, d)


def line_image_condition(L: Multivector, x, y) -> np.ndarray:
    """Scalar ``f`` with ``L v S2(x, y) = f n`` (eq. 14; ``f = 0`` on the image).

    For two lines the meet's grade-4 part vanishes exactly when they are
    coplanar; for these two it is always a multiple of ``n``, and
    ``f = (L v S2) . nbar / 2``.
    """
    S2 = reflected_image_ray(x, y)
    M = meet(L, S2)
    return 0.5 * (M | nbar).scalar_part()


class LineImage(NamedTuple):
    """A circle in the image plane: ``|p - center|^2 = radius^2``."""

    center: np.ndarray   #: (..., 2) in (x, y) = (e2, e3) coordinates
    radius: np.ndarray   #: (...)
    coeffs: np.ndarray   #: (..., 4) ``c0 + c1 x + c2 y + c3 (x^2 + y^2) = 0`` (None for eq. 16)


_SAMPLES = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])


def para_line_image_cga(a, m) -> LineImage:
    """Image circle of the 3-D line through ``a`` with direction ``m`` (§5).

    Evaluates eq. (14), ``L v S2 = 0``, in the algebra with ``L`` from
    eq. (15) and ``S2`` from eq. (13): ``S2`` is linear in
    ``(1, x, y, x^2 + y^2)`` so the condition is a quadratic
    ``c0 + c1 x + c2 y + c3 (x^2 + y^2)``; it is evaluated at five image
    points and the coefficients are solved for (least squares, exact here).

    Parameters
    ----------
    a, m : array_like, shape (..., 3)
        A point on the line and its direction (need not be unit).

    Returns
    -------
    LineImage
    """
    a = np.asarray(a, dtype=float)
    m = np.asarray(m, dtype=float)
    L = line_from_plucker(a, m)
    Lb = Multivector(G41, L.data[..., None, :])         # (..., 1) against 5 samples
    f = line_image_condition(Lb, _SAMPLES[:, 0], _SAMPLES[:, 1])   # (..., 5)
    design = np.column_stack([np.ones(5), _SAMPLES[:, 0], _SAMPLES[:, 1],
                              np.sum(_SAMPLES ** 2, axis=1)])
    coeffs = f @ np.linalg.pinv(design).T              # (..., 4)
    c0, c1, c2, c3 = np.moveaxis(coeffs, -1, 0)
    center = np.stack([-c1 / (2 * c3), -c2 / (2 * c3)], axis=-1)
    radius = np.sqrt(np.sum(center ** 2, axis=-1) - c0 / c3)
    return LineImage(center, radius, coeffs)


def para_line_image_eq16(a, m) -> LineImage:
    """Closed form of eq. (16).

    ``(x + p)^2 + (y + q)^2 - (1 + p^2 + q^2) = 0`` with
    ``p = (a3 m1 - a1 m3)/(a2 m3 - a3 m2)`` and
    ``q = (a1 m2 - a2 m1)/(a2 m3 - a3 m2)``.
    """
    a = np.asarray(a, dtype=float)
    m = np.asarray(m, dtype=float)
    a1, a2, a3 = np.moveaxis(a, -1, 0)
    m1, m2, m3 = np.moveaxis(m, -1, 0)
    den = a2 * m3 - a3 * m2
    p = (a3 * m1 - a1 * m3) / den
    q = (a1 * m2 - a2 * m1) / den
    center = np.stack([-p, -q], axis=-1)
    radius = np.sqrt(1.0 + p * p + q * q)
    coeffs = np.stack([-np.ones_like(p), 2 * p, 2 * q, np.ones_like(p)], axis=-1)
    return LineImage(center, radius, coeffs)

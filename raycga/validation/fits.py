"""The validator's fits: circles and conics to detected curve points, small
circles on the viewing sphere, the background under a band.

A failed fit is ``None`` (``fit_conic`` with standard errors: ``(None, None)``).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from skimage.filters import threshold_otsu
from skimage.measure import CircleModel

from ..geometry.imageconics import conic_foot, conic_mat  # noqa: F401  (conic_foot: doctests)

__all__ = ["band_threshold", "fit_circle", "fit_conic", "fit_small_circle", "fit_background"]


def fit_circle(pts):
    """CircleModel (algebraic) start + geometric least squares refinement.

    Returns ``(cx, cy, r)`` and their standard errors (from the Gauss-Newton
    covariance ``s^2 (J^T J)^-1`` with ``s`` the residual RMS), or ``None``.
    """
    model = CircleModel.from_estimate(pts)
    if not model:
        return None
    c0 = np.r_[np.asarray(model.center, float), float(model.radius)]

    def res(p):
        return np.hypot(pts[:, 0] - p[0], pts[:, 1] - p[1]) - p[2]

    sol = least_squares(res, c0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    dof = max(pts.shape[0] - 3, 1)
    s2 = float(sol.fun @ sol.fun) / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    except np.linalg.LinAlgError:
        se = np.full(3, np.inf)
    return sol.x, se


def fit_conic(pts, at=None):
    """General conic through points (N, 2): algebraic start, Sampson refinement.

    The points are centred and scaled (RMS distance sqrt 2); the algebraic fit
    is the smallest right singular vector of ``[x^2, xy, y^2, x, y, 1]``; it
    is refined by Levenberg-Marquardt on the Sampson (first-order geometric)
    distances ``F / |grad F|``, in the 5 directions orthogonal to the start
    (the conic's scale is free).  Returns the 3x3 pixel conic or ``None``;
    with ``at`` (pixels, (M, 2)) also the standard errors (px) of the fitted
    curve's position across itself at those points, from the Gauss-Newton
    covariance ``s^2 (J^T J)^-1`` (``s`` the residual RMS) propagated through
    the Sampson distance ``D(x) B / |grad F(x)|``.

    Examples
    --------
    >>> t = np.linspace(0.3, 2.0, 40)
    >>> pts = np.c_[30 + 20 * np.cos(t), 40 + 10 * np.sin(t)]
    >>> C = fit_conic(pts)
    >>> bool(np.max(np.abs(conic_foot(C, pts)[1])) < 1e-9)
    True
    """
    pts = np.asarray(pts, dtype=np.float64)
    failed = None if at is None else (None, None)
    if pts.shape[0] < 6:
        return failed
    mu = pts.mean(axis=0)
    sc = np.sqrt(np.mean(np.sum((pts - mu) ** 2, axis=1)) / 2.0)
    if not sc > 0:
        return failed
    xn = (pts - mu) / sc
    x, y = xn[:, 0], xn[:, 1]
    D = np.stack([x * x, x * y, y * y, x, y, np.ones_like(x)], axis=1)
    _, _, Vt = np.linalg.svd(D, full_matrices=False)
    v0 = Vt[-1]
    B = Vt[:-1].T                                   # orthonormal complement of v0

    def res(p):
        v = v0 + B @ p
        F = D @ v
        Gx = 2 * v[0] * x + v[1] * y + v[3]
        Gy = v[1] * x + 2 * v[2] * y + v[4]
        return F / np.sqrt(Gx * Gx + Gy * Gy)

    sol = least_squares(res, np.zeros(5), method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    v = v0 + B @ sol.x
    Cn = conic_mat(v)
    T = np.array([[1 / sc, 0, -mu[0] / sc], [0, 1 / sc, -mu[1] / sc], [0, 0, 1.0]])
    C = T.T @ Cn @ T
    if not np.all(np.isfinite(C)):
        return failed
    C = C / np.linalg.norm(C)
    if at is None:
        return C
    s2 = float(sol.fun @ sol.fun) / max(pts.shape[0] - 5, 1)
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
    except np.linalg.LinAlgError:
        return C, np.full(len(at), np.inf)
    an = (np.asarray(at, dtype=np.float64) - mu) / sc
    xa, ya = an[:, 0], an[:, 1]
    Da = np.stack([xa * xa, xa * ya, ya * ya, xa, ya, np.ones_like(xa)], axis=1)
    Gx = 2 * v[0] * xa + v[1] * ya + v[3]
    Gy = v[1] * xa + 2 * v[2] * ya + v[4]
    g = (Da @ B) / np.sqrt(Gx * Gx + Gy * Gy)[:, None]
    se = sc * np.sqrt(np.clip(np.einsum("ij,jk,ik->i", g, cov, g), 0.0, None))
    return C, se


def fit_small_circle(U, w, n_ref):
    """Weighted fit of the plane ``u . n = d`` to unit vectors (small circle).

    Minimises ``sum w (u . n - d)**2`` over unit ``n`` and ``d``: ``n`` is
    the eigenvector of the smallest eigenvalue of the weighted scatter matrix.
    """
    sw = w.sum()
    if not np.isfinite(sw) or sw <= 0:
        return None
    ubar = (w[:, None] * U).sum(axis=0) / sw
    X = U - ubar
    C = (w[:, None] * X).T @ X
    evals, evecs = np.linalg.eigh(C)
    n = evecs[:, 0]
    if n @ n_ref < 0:
        n = -n
    return n, float(n @ ubar)


def fit_background(kb, o, v, nbins, order=1, min_side=3, pool=1, n_iter=2, clip=2.5):
    """Robust per-bin fit ``B = a + b o`` (``order`` 1) or ``B = a`` (0) of
    background pixels (bin ``kb``, offset ``o`` across the band, value ``v``).

    Pixels are pooled over ``pool`` neighbouring bins on each side; a bin's
    fit is valid only with at least ``min_side`` pixels on each side of the
    band (``o < 0`` and ``o > 0``), so that the background under the band is
    interpolated, never extrapolated.  Outliers beyond ``clip`` x RMS are
    dropped and the fit repeated.  Returns ``(coef (nbins, 2), ok (nbins,))``.
    """
    if kb.size == 0:
        return np.zeros((nbins, 2)), np.zeros(nbins, dtype=bool)
    K = np.concatenate([kb + s for s in range(-pool, pool + 1)])
    O = np.tile(o, 2 * pool + 1)
    V = np.tile(v, 2 * pool + 1)
    inr = (K >= 0) & (K < nbins)
    K, O, V = K[inr], O[inr], V[inr]
    wgt = np.ones(K.size)
    coef = np.zeros((nbins, 2))
    for it in range(n_iter + 1):
        def bc(x):
            return np.bincount(K, weights=wgt * x, minlength=nbins)
        S0, S1, S2, Sy, Soy = bc(1.0), bc(O), bc(O * O), bc(V), bc(O * V)
        if order >= 1:
            det = S0 * S2 - S1 * S1
            okd = det > 1e-9 * np.maximum(S0 * S2, 1e-300)
            a = np.where(okd, (S2 * Sy - S1 * Soy) / np.where(okd, det, 1.0), 0.0)
            b = np.where(okd, (S0 * Soy - S1 * Sy) / np.where(okd, det, 1.0), 0.0)
        else:
            a = Sy / np.maximum(S0, 1e-300)
            b = np.zeros(nbins)
        coef = np.stack([a, b], axis=-1)
        if it == n_iter:
            break
        res = V - a[K] - b[K] * O
        rms = np.sqrt(np.bincount(K, weights=wgt * res * res, minlength=nbins) / np.maximum(S0, 1e-300))
        wgt = (np.abs(res) <= clip * np.maximum(rms[K], 1e-12)).astype(float)
    nneg = np.bincount(K, weights=wgt * (O < 0), minlength=nbins)
    npos = np.bincount(K, weights=wgt * (O > 0), minlength=nbins)
    ok = (nneg >= min_side * (2 * pool + 1)) & (npos >= min_side * (2 * pool + 1))
    return coef, ok


def band_threshold(values):
    """The threshold that tells a band's pixels from the background in a gate:
    Otsu's (:func:`skimage.filters.threshold_otsu`), or the gate's median (the
    background: the band is its minority) plus 5 robust sigmas where that is
    lower -- a band much narrower than a pixel stands out of the noise but not
    always above Otsu's threshold.  ``inf`` for an empty or constant gate.

    >>> float(band_threshold(np.r_[np.zeros(90), np.full(10, 0.3)]))
    0.0
    """
    v = np.asarray(values, dtype=np.float64)
    try:
        thr = float(threshold_otsu(v))
    except ValueError:
        return np.inf
    med = float(np.median(v))
    return min(thr, med + 5.0 * 1.4826 * float(np.median(np.abs(v - med))))


"""The validator's forward model: every pixel's value predicted from the exact band.

A line of the scene is an emissive cylinder of radius ``rho`` about the axis
``a + s m``.  A ray meets it (from outside, where it emits) exactly when it
passes within ``rho`` of the axis, so for a pixel ``p`` with viewing ray
``(o(p), d(p))`` -- the rig's own ray after the mirror: from the focus for a
central rig, from the mirror point for a non-central one -- the signed
distance between the ray's line and the axis,

    G(p) = (o - a) . (d x m) / |d x m|,                                   (F1)

is a smooth function of the pixel, the band is ``|G| <= rho``, its two edges
are the level curves ``G = +rho`` and ``G = -rho``, and the image of the axis
(the line image: eq. 16's circle for the para-catadioptric rig, a conic for the
other central rigs, the curve of projected points for a non-central rig) is
``G = 0``.  Nothing about the camera is assumed beyond its rays.

A pixel of a box-filtered image is ``I = B + A c`` (``B`` the background,
``A`` the emitter's radiance less ``B``), ``c`` the fraction of the pixel's
unit square between the edges.  Near a pixel each edge is its osculating
circle, found from ``G``'s value, gradient and Hessian at the pixel centre
(central differences of the rig's rays): the edge point ``q`` on the gradient
line (a quadratic in the step), the inward normal ``n`` and the curvature
``kappa`` there.  The area of the square on the inner side of the edge is
that of the osculating disk (or its complement) in the square, in closed form
(:func:`edge_area`):

    A_in = sum over the square's edges of the disk's share of the
           triangle (centre, edge): triangles and circular sectors,            (F2)

exact for a circular edge (the para rig's circles) and within the change of
curvature over the pixel otherwise; nearly straight edges (``|kappa| <
1e-7``) use the half-plane's trapezoidal CDF
(:func:`~raycga.validation.arcs.box2_cdf`).  With both edges, ``c = A_in(+)
+ A_in(-) - 1`` (clipped to [0, 1]).
Unlike a per-bin centroid or median over pixels, nothing here locks to pixel
centres: a band of any width (0.2 px included) along a pixel row or column is
modelled as exactly as an oblique one.

:func:`fit_band` fits the picture: both edges moved by the curve's
displacement ``D(p) = sum_j x_j phi_j(p)`` along the curve's normal (the
caller's basis: a circle's ``dr, dcx, dcy``, a conic's five coefficients, or
Legendre polynomials along the arc), the band's width changed by ``w0 + w1 t``
and its amplitude ``A(t)`` a quadratic along the arc (``t`` in [-1, 1]: a
mirror's reflectance varies with the angle of incidence), by least squares
over the gate's pixels, with the sandwich (heteroscedasticity-robust)
covariance: Monte Carlo noise is larger in the band's pixels than outside.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import legendre
from scipy.optimize import least_squares

from .arcs import box2_cdf

__all__ = ["edge_area", "line_frame", "axis_coordinates", "Band", "BandFit", "fit_band",
           "CircleBasis", "ConicBasis", "ArcBasis"]


_CORNERS = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])


def _disk_square_area(C, R):
    """Area of the unit square (centred at the origin) inside the disks of
    centres ``C`` (N, 2) and radii ``R`` (N,): the sum over the square's
    edges of the disk's share of the triangle (centre, edge) -- triangles
    and circular sectors only, so well conditioned for radii up to ~1e8 px."""
    total = np.zeros(C.shape[0])
    R2 = R * R
    for k in range(4):
        A = _CORNERS[k] - C
        B = _CORNERS[(k + 1) % 4] - C
        E = B - A
        a = np.einsum("ij,ij->i", E, E)
        b = np.einsum("ij,ij->i", A, E)
        c = np.einsum("ij,ij->i", A, A) - R2
        disc = b * b - a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        s1 = np.where(disc > 0, np.clip((-b - sq) / a, 0.0, 1.0), 0.0)
        s2 = np.where(disc > 0, np.clip((-b + sq) / a, 0.0, 1.0), 0.0)
        P1 = A + s1[:, None] * E
        P2 = A + s2[:, None] * E

        def sector(X, Y):
            return 0.5 * R2 * np.arctan2(X[:, 0] * Y[:, 1] - X[:, 1] * Y[:, 0],
                                         np.einsum("ij,ij->i", X, Y))

        tri = 0.5 * (P1[:, 0] * P2[:, 1] - P1[:, 1] * P2[:, 0])
        total += sector(A, P1) + tri + sector(P2, B)
    return total


def edge_area(q, n, kappa):
    """Area of the unit pixel square (centred at the origin) on the inner side
    of an edge that is its osculating circle at ``q`` (F2).

    Parameters
    ----------
    q : ndarray, shape (N, 2)
        A point of the edge, relative to the pixel centre (px).
    n : ndarray, shape (N, 2)
        The edge's unit normal at ``q``, pointing to its inner side.
    kappa : ndarray, shape (N,)
        The edge's curvature at ``q`` (1/px), positive where it bends towards
        its inner side (the inside of a disk).

    Returns
    -------
    ndarray, shape (N,)
        Exact for a circular edge (the disk's area in the square, from
        triangles and sectors); for ``|kappa| < 1e-7`` the half-plane's
        (trapezoidal CDF), within ``|kappa| / 24`` of the circle's.

    Examples
    --------
    A disk of radius 3 px through the pixel's centre, against quadrature;
    a straight edge through the centre halves the square:

    >>> from scipy.integrate import quad
    >>> R = 3.0
    >>> exact = quad(lambda x: 2 * min(0.5, np.sqrt(max(R * R - (x + R) ** 2, 0.0))),
    ...              -0.5, 0.5, points=[np.sqrt(8.75) - R, 0.0])[0]     # the kinks
    >>> a = edge_area(np.zeros((1, 2)), np.array([[-1.0, 0.0]]), np.array([1.0 / R]))
    >>> bool(abs(a[0] - exact) < 1e-10)
    True
    >>> float(edge_area(np.zeros((1, 2)), np.array([[0.6, 0.8]]), np.zeros(1))[0])
    0.5
    """
    q = np.asarray(q, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    kappa = np.asarray(kappa, dtype=np.float64)
    sigma = np.einsum("ij,ij->i", q, n)
    out = 1.0 - box2_cdf(sigma, np.abs(n[:, 0]), np.abs(n[:, 1]))
    curved = np.abs(kappa) >= 1e-7
    if np.any(curved):
        k = kappa[curved]
        R = 1.0 / np.abs(k)
        C = q[curved] + (1.0 / k)[:, None] * n[curved]
        disk = np.clip(_disk_square_area(C, R), 0.0, 1.0)
        out[curved] = np.where(k > 0, disk, 1.0 - disk)
    return np.clip(out, 0.0, 1.0)


def line_frame(p0, p1):
    """The frame of the line ``p0 -> p1`` (local): ``(m, n, e_a, e_b)``, its
    unit direction, the unit normal of its plane with the focus (``p0 x m``),
    and the arc frame of :class:`~raycga.cameras.LineImage` (``e_a`` towards
    ``p0``, ``e_b = n x e_a``)."""
    a = np.asarray(p0, dtype=np.float64)
    b = np.asarray(p1, dtype=np.float64)
    m = (b - a) / np.linalg.norm(b - a)
    n = np.cross(a, m)
    n /= np.linalg.norm(n)
    e_a = a / np.linalg.norm(a)
    return m, n, e_a, np.cross(n, e_a)


def axis_coordinates(o, d, a, m, e_a, e_b):
    """Rays ``(o, d)`` (N, 3) against the axis ``a + s m``: ``G`` (F1), the arc
    parameter ``psi`` (frame ``e_a, e_b``) of the axis point nearest to each
    ray, and whether that point lies ahead along the ray (not behind its
    origin).  NaN where a ray is parallel to the axis."""
    c = np.cross(d, m)
    w = o - a
    dm = d @ m
    with np.errstate(invalid="ignore", divide="ignore"):
        G = np.einsum("ij,ij->i", w, c) / np.linalg.norm(c, axis=-1)
        s = (w @ m - np.einsum("ij,ij->i", w, d) * dm) / (1.0 - dm * dm)
    X = a + s[:, None] * m
    psi = np.arctan2(X @ e_b, X @ e_a)
    ahead = np.einsum("ij,ij->i", X - o, d) > 0
    return G, psi, ahead


def _perp(v):
    return np.stack([-v[:, 1], v[:, 0]], axis=-1)


class Band:
    """The exact band of one line at a set of pixel centres (F1).

    Parameters
    ----------
    rig : UnifiedCamera or TracedRig
        Anything with ``local_rays(px) -> (origin, direction, mask)`` (local frame).
    p0, p1 : array_like, shape (3,)
        The axis's end points, local frame.
    rho : float
        The cylinder's radius, local units.
    px : ndarray, shape (N, 2)
        Pixel centres (continuous pixel coordinates).
    h : float
        Step (px) of the central differences for ``G``'s gradient and Hessian.

    Attributes
    ----------
    G, grad, hess : ndarray
        ``G`` (local units), its gradient (N, 2) and Hessian (N, 2, 2) in pixels.
    ok : ndarray of bool
        The pixel's ray and its neighbours' exist (on the mirror).
    ahead : ndarray of bool
        The nearest axis point lies ahead along the pixel's ray.
    psi : ndarray
        Arc parameter of the axis point nearest to the pixel's ray, radians, in
        the frame of :class:`~raycga.cameras.LineImage` (``e_a`` towards
        ``p0``, ``n`` along ``p0 x (p1 - p0)``).
    foot : ndarray, shape (N, 2)
        The pixel's foot on the line image ``G = 0`` (first order).
    nu : ndarray, shape (N, 2)
        Unit normal of the line image at ``foot``, towards increasing ``G``.
    """

    _STENCIL = np.array([[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1],
                         [1, 1], [1, -1], [-1, 1], [-1, -1]], dtype=np.float64)

    def __init__(self, rig, p0, p1, rho, px, h=0.5):
        self.a = np.asarray(p0, dtype=np.float64)
        self.m, self.n_line, self.e_a, self.e_b = line_frame(self.a, p1)
        self.rho = float(rho)
        self.px = np.asarray(px, dtype=np.float64)
        N = self.px.shape[0]
        P = (self.px[None, :, :] + h * self._STENCIL[:, None, :]).reshape(-1, 2)
        o, d, ok = rig.local_rays(P)
        G, psi, ahead = axis_coordinates(o, d, self.a, self.m, self.e_a, self.e_b)
        Gs = G.reshape(9, N)
        self.ok = ok.reshape(9, N).all(axis=0) & np.isfinite(Gs).all(axis=0)
        G0 = Gs[0]
        gx = (Gs[1] - Gs[2]) / (2 * h)
        gy = (Gs[3] - Gs[4]) / (2 * h)
        hxx = (Gs[1] - 2 * G0 + Gs[2]) / (h * h)
        hyy = (Gs[3] - 2 * G0 + Gs[4]) / (h * h)
        hxy = (Gs[5] - Gs[6] - Gs[7] + Gs[8]) / (4 * h * h)
        self.G = G0
        self.grad = np.stack([gx, gy], axis=-1)
        self.hess = np.stack([np.stack([hxx, hxy], -1), np.stack([hxy, hyy], -1)], -2)
        gn = np.linalg.norm(self.grad, axis=-1)
        self.gnorm = np.where(gn > 0, gn, np.nan)
        self.nu = self.grad / self.gnorm[:, None]
        self.foot = self.px - (G0 / self.gnorm)[:, None] * self.nu
        self.psi, self.ahead = psi[:N], ahead[:N]
        self.edges = [self._edge(+self.rho), self._edge(-self.rho)]

    def _edge(self, level):
        """The edge ``G = level`` near every pixel: ``(q, nu_q, kappa_nu)``, the
        edge point relative to the pixel centre, the unit normal there towards
        increasing ``G`` and the curvature towards ``+nu_q``."""
        g, H, nu = self.grad, self.hess, self.nu
        gn = self.gnorm
        hnn = np.einsum("ni,nij,nj->n", nu, H, nu)
        r = level - self.G
        disc = gn * gn + 2.0 * hnn * r
        t = np.where(disc > 0, 2.0 * r / (gn + np.sqrt(np.maximum(disc, 0.0))), r / gn)
        q = t[:, None] * nu
        gq = g + np.einsum("nij,nj->ni", H, q)
        gqn = np.linalg.norm(gq, axis=-1)
        nq = gq / gqn[:, None]
        tq = _perp(nq)
        kappa = -np.einsum("ni,nij,nj->n", tq, H, tq) / gqn
        return q, nq, kappa

    def take(self, mask):
        """The band at the pixels ``mask`` selects (a new :class:`Band`)."""
        out = object.__new__(Band)
        out.__dict__.update(self.__dict__)
        for k in ("px", "ok", "G", "grad", "hess", "gnorm", "nu", "foot", "psi", "ahead"):
            setattr(out, k, getattr(self, k)[mask])
        out.edges = [tuple(x[mask] for x in e) for e in self.edges]
        return out

    def coverage(self, shift=None, width=None):
        """Fraction of each pixel inside the band, both edges moved by ``shift``
        (px along ``nu``) and apart by ``width`` (px).

        Parameters
        ----------
        shift, width : ndarray, shape (N,), optional
            Default 0: the predicted band.
        """
        N = self.px.shape[0]
        s = np.zeros(N) if shift is None else shift
        w = np.zeros(N) if width is None else width
        (qp, np_, kp), (qm, nm, km) = self.edges
        ap = edge_area(qp + (s + 0.5 * w)[:, None] * np_, -np_, -kp)
        am = edge_area(qm + (s - 0.5 * w)[:, None] * nm, nm, km)
        return np.clip(ap + am - 1.0, 0.0, 1.0)


@dataclass
class BandFit:
    """The forward-model fit of one band (:func:`fit_band`).

    ``coef`` are the displacement coefficients (px, the caller's basis) and
    ``cov`` their covariance; ``width`` ``(w0, w1)`` the change of the band's
    width (px; ``None`` when held at the prediction), ``amplitude`` the
    Legendre coefficients of ``A(t)``, ``rms`` the RMS of the pixel residuals
    relative to ``A``, ``n_pixels`` the pixels fitted, ``success`` the
    optimiser's verdict, ``t_range`` the arc parameters that map to
    ``t = -1, 1``.
    """

    coef: np.ndarray
    cov: np.ndarray
    width: tuple | None
    amplitude: np.ndarray
    rms: float
    n_pixels: int
    success: bool
    t_range: tuple

    @property
    def se(self):
        """Standard errors of ``coef``."""
        return np.sqrt(np.maximum(np.diag(self.cov), 0.0))

    def displacement(self, phi):
        """``D`` and its standard error at points with basis values ``phi`` (K, nb)."""
        phi = np.atleast_2d(phi)
        return phi @ self.coef, np.sqrt(np.maximum(np.einsum("ki,ij,kj->k", phi, self.cov, phi),
                                                   0.0))

    def along_arc(self, phi):
        """The displacement at points spread along the arc (basis values ``phi``
        (K, nb), signed as the result's distances): ``(D, mean, its standard
        error, max |D|, the largest standard error of D)`` -- the mean signed
        distance and the shape error with their standard errors."""
        D, se = self.displacement(phi)
        g = np.mean(phi, axis=0)
        return (D, float(D.mean()), float(np.sqrt(max(g @ self.cov @ g, 0.0))),
                float(np.max(np.abs(D))), float(np.max(se)))


def fit_band(band, values, background, phi, *, phi_arc=None, fit_width=True, amp_degree=2,
             t_range=None):
    """Fit the forward model to a band's pixels.

    Parameters
    ----------
    band : Band
    values, background : ndarray, shape (N,)
        The pixels' values and the background under them.
    phi : ndarray, shape (N, nb)
        The displacement basis at the pixels' feet, px along ``band.nu`` per
        unit coefficient.
    fit_width : bool
        Fit the width (``w0 + w1 t``); hold it at the prediction for bands
        much narrower than a pixel, whose width and amplitude only show
        through their product.
    amp_degree : int
        Degree of the amplitude's Legendre polynomial along the arc.
    phi_arc : ndarray, shape (K, nb), optional
        The basis at points spread along the arc: the fit then runs in the
        basis orthonormalised over them (one unit = 1 px RMS along the arc),
        well conditioned on short arcs; the results are in the given basis.
    t_range : (float, float), optional
        Arc parameters mapped to ``t = -1, 1`` (default: the pixels' range).

    Returns
    -------
    BandFit
    """
    v = np.asarray(values, dtype=np.float64) - np.asarray(background, dtype=np.float64)
    phi = np.asarray(phi, dtype=np.float64)
    nb = phi.shape[1]
    Tb = np.eye(nb)
    if phi_arc is not None:
        R = np.linalg.qr(np.asarray(phi_arc, dtype=np.float64) / np.sqrt(len(phi_arc)),
                         mode="r")
        Tb = np.linalg.inv(R)
        phi = phi @ Tb
    psi = band.psi
    lo, hi = (float(psi.min()), float(psi.max())) if t_range is None else t_range
    t = 2.0 * (psi - lo) / max(hi - lo, 1e-300) - 1.0
    V = legendre.legvander(t, amp_degree)
    nw = 2 if fit_width else 0

    def model(x):
        s = phi @ x[:nb]
        w = x[nb] + x[nb + 1] * t if fit_width else None
        return band.coverage(s, w), V @ x[nb + nw:]

    c0 = band.coverage()
    A0, *_ = np.linalg.lstsq(V * c0[:, None], v, rcond=None)
    x0 = np.concatenate([np.zeros(nb + nw), A0])

    def resid(x):
        c, A = model(x)
        return v - A * c

    def jac(x):
        # central differences with absolute steps in px (the coefficients are
        # tiny: relative steps would vanish below round-off); A is linear
        c, A = model(x)
        J = np.empty((v.size, x.size))
        for j in range(nb + nw):
            e = np.zeros_like(x)
            e[j] = 1e-4
            J[:, j] = -A * (model(x + e)[0] - model(x - e)[0]) / 2e-4
        J[:, nb + nw:] = -V * c[:, None]
        return J

    scale = np.concatenate([np.full(nb + nw, 0.05), np.maximum(np.abs(A0), 1e-12)])
    sol = least_squares(resid, x0, jac=jac, x_scale=scale, method="lm", xtol=1e-12,
                        ftol=1e-12)
    J, r = sol.jac, sol.fun
    # sandwich covariance: (J^T J)^-1 J^T diag(r^2) J (J^T J)^-1
    JtJ_inv = np.linalg.pinv(J.T @ J)
    meat = (J * (r * r)[:, None]).T @ J
    n, k = J.shape
    cov = JtJ_inv @ meat @ JtJ_inv * (n / max(n - k, 1))
    A_mean = float(np.mean(V @ sol.x[nb + nw:]))
    return BandFit(coef=Tb @ sol.x[:nb], cov=Tb @ cov[:nb, :nb] @ Tb.T,
                   width=(float(sol.x[nb]), float(sol.x[nb + 1])) if fit_width else None,
                   amplitude=sol.x[nb + nw:], rms=float(np.sqrt(np.mean(r * r))) / abs(A_mean),
                   n_pixels=int(n), success=bool(sol.success), t_range=(lo, hi))


class CircleBasis:
    """Displacements of a circle (centre ``(cx, cy)``): ``D = dr + dc . e``
    along the outward unit radial ``e``, coefficients ``(dr, dcx, dcy)``."""

    def __init__(self, cx, cy):
        self.c = np.array([cx, cy], dtype=np.float64)

    def __call__(self, pts):
        """``(phi (N, 3), unit normals (N, 2))`` at points on (or near) the circle."""
        e = pts - self.c
        e = e / np.linalg.norm(e, axis=-1, keepdims=True)
        return np.column_stack([np.ones(len(pts)), e[:, 0], e[:, 1]]), e


class ConicBasis:
    """Displacements of a pixel conic ``C`` (3x3): the conic ``C' = C +
    sum_j x_j E_j`` (in coordinates normalised by ``centre`` and ``scale``;
    ``E_j`` an orthonormal basis of the symmetric matrices orthogonal to
    ``C``) moves the curve by ``D = -sum_j x_j (h^T E_j h) / |grad (h^T C h)|``
    along ``grad (h^T C h)`` (first order)."""

    def __init__(self, C, centre, scale):
        self.T = np.array([[scale, 0.0, centre[0]], [0.0, scale, centre[1]], [0.0, 0.0, 1.0]])
        self.scale = float(scale)
        self.Cn = self.T.T @ np.asarray(C, dtype=np.float64) @ self.T
        self.Cn /= np.linalg.norm(self.Cn)
        v = self._vec(self.Cn)
        # orthonormal complement of vec(Cn) in the 6 coefficients (Frobenius metric)
        Q, _ = np.linalg.qr(np.column_stack([v, np.eye(6)]))
        self.E = [self._mat(Q[:, k]) for k in range(1, 6)]

    @staticmethod
    def _vec(M):
        r2 = np.sqrt(2.0)
        return np.array([M[0, 0], M[1, 1], M[2, 2], r2 * M[0, 1], r2 * M[0, 2], r2 * M[1, 2]])

    @staticmethod
    def _mat(v):
        r2 = np.sqrt(2.0)
        return np.array([[v[0], v[3] / r2, v[4] / r2], [v[3] / r2, v[1], v[5] / r2],
                         [v[4] / r2, v[5] / r2, v[2]]])

    def _h(self, pts):
        x = (pts - self.T[:2, 2]) / self.scale
        return np.column_stack([x, np.ones(len(pts))])

    def __call__(self, pts):
        h = self._h(pts)
        g = 2.0 * (h @ self.Cn)[:, :2]                 # gradient, normalised coordinates
        gn = np.linalg.norm(g, axis=-1)
        phi = np.column_stack([-np.einsum("ni,ij,nj->n", h, E, h) for E in self.E])
        return phi * (self.scale / gn)[:, None], g / gn[:, None]

    def fitted(self, coef):
        """The fitted pixel conic (3x3, Frobenius norm 1)."""
        Cn = self.Cn + sum(c * E for c, E in zip(coef, self.E))
        Ti = np.linalg.inv(self.T)
        C = Ti.T @ Cn @ Ti
        return C / np.linalg.norm(C)


class ArcBasis:
    """Displacements along the arc: ``D = sum_k x_k P_k(t)``, ``P_k`` the
    Legendre polynomials in ``t in [-1, 1]`` over arc parameters ``lo..hi``,
    along the normals the caller gives (curves with no closed form: the
    images of lines under non-central rigs)."""

    def __init__(self, lo, hi, degree=3):
        self.lo, self.hi, self.degree = float(lo), float(hi), int(degree)

    def phi(self, psi):
        t = 2.0 * (np.asarray(psi, dtype=np.float64) - self.lo) / (self.hi - self.lo) - 1.0
        return legendre.legvander(t, self.degree)

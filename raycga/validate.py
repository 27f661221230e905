"""Validate line images in rendered catadioptric images: circles (eq. 16) for the
para-catadioptric camera, conics for every central rig (unified model).

For every scene line (segment ``p0 - p1`` rendered as a thin emissive
cylinder of radius ``radius``) the validator

1. predicts the analytic image circle and its visible arc with
   :meth:`ParaCatadioptricCamera.line_image` -- used **only** to gate and
   associate pixels with lines (a band of the predicted width plus a margin),
   to drop arc portions near other lines' images (crossings), near the
   segment's ends, the mirror rim and the image border;
2. detects the line's emissive band in the gate from the image alone
   (Otsu threshold, :func:`skimage.filters.threshold_otsu`, dilated by
   :func:`skimage.morphology.binary_dilation`) and checks that it covers the
   predicted arc;
3. locates the curve with sub-pixel precision: the gated pixels are mapped to
   directions on the unit sphere (inverse stereographic map of the camera) and,
   in short bins along the arc (pixels split between neighbouring bins by their
   footprint), the offset across the band that splits the band's
   radiance x solid angle into equal halves (area median, each pixel a
   square of uniform density) is found.  On the sphere the band of a
   cylinder is exactly symmetric about the line's great circle
   (``|u.n| <= rho |u x m| / |M|`` is even in the offset), so the median (or
   centroid) there has no band-asymmetry bias, unlike an image-plane
   centroid, which is biased by the varying conformal scale of the
   stereographic map (~ h^2 grad(log scale) / 2) and by the circle's
   curvature (~ h^2 / 3R), both ~0.01 px for 2-px half-width bands.  The
   area median, unlike a centroid over pixel centres, has no pixel-phase
   error for box-filtered edges (a centroid errs by up to ~0.03 px where
   the band runs along a pixel row or column);
4. maps the medians back to pixels (the detected curve points), fits a
   circle to them in the image (:class:`skimage.measure.CircleModel` followed
   by a geometric least-squares refinement) and compares it with the analytic
   circle.

A secondary estimate (``sphere_fit_*``) fits a small circle on the sphere to
all band pixels (weighted plane fit) and maps it to the image.

Measured accuracy (exact reference images, 1024x1024, 16x16 spp, bands
3-5 px wide, 5 judged lines with crossings): ``|mean signed distance|``
<= 0.001 px, centre <= 0.008 px, radius <= 0.005 px; with Gaussian noise
sigma = 5% / 10% of the radiance (10 seeds) the mean biases stay <= 0.0013 /
0.0028 px (mean signed) and <= 0.010 / 0.023 px (centre).  Run
``python -m raycga.validate`` to reproduce.

Any central rig (:class:`~raycga.omnidir.UnifiedCamera`: para-, hyper-
catadioptric, ellipsoidal) is validated the same way, because the band of a
cylinder is symmetric about the line's great circle on the viewing sphere for
any central camera: the pixels are mapped to directions with the camera's exact
inverse, their solid angles and footprints in the arc coordinates ``(psi,
delta)`` come from the Jacobian of that map (the map is not conformal for ``xi
!= 1``), and the detected points are compared with the analytic conic ``K^-T
Omega K^-1`` of :meth:`~raycga.omnidir.UnifiedCamera.line_image`: the mean signed
geometric distance of the points from it (px; positive on the side of the
great circle holding the camera's ``-z`` pole, i.e. outside the circle for ``xi
= 1``), their RMS, and the shape error of a general conic fitted to the points
(algebraic start, Sampson-distance refinement): the largest distance between
the fitted and the analytic conic over the arc the points span, judged like
centre and radius on arcs of at least ``min_arc_deg`` (turning angle of the
tangent).  Circles (``xi = 1``) also get centre and radius.  On the
para-catadioptric image the conic path agrees with the circle path to 1e-5 px
in mean signed distance.  Measured (exact ray-traced renders of the
hyperbolic and ellipsoidal rigs, 384x384, 6x6 spp, four lines each):
``|mean signed distance|`` <= 0.0011 px, shape error <= 0.007 px; a 0.1%
error in ``xi`` gives >= 0.06 px, a principal point 0.2 px off a shape error
of >= 0.14 px.  ``python -m raycga.validate N spp sigmas seeds hyper``
reproduces it for the hyperbolic rig.

The result per line is a :class:`LineResult`; :func:`format_table` and
:func:`results_to_dict` / :func:`results_to_json` serialise them.

Examples
--------
>>> import numpy as np
>>> from raycga.catadioptric import ParaCatadioptricCamera
>>> from raycga.reference import render_reference
>>> cam = ParaCatadioptricCamera.centered(1.0, 40.0, 175.0, (256, 256))
>>> lines = [([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3], 0.06)]     # (p0, p1, radius)
>>> img = render_reference(cam, [l + (1.0,) for l in lines], spp=8)
>>> res = validate_line_images(img, cam, lines)
>>> res[0].status, res[0].n_points
('pass', 37)
>>> bool(abs(res[0].mean_signed_distance) < 0.005 and res[0].centre_error < 0.02)
True
>>> print(format_table(res))                            # doctest: +NORMALIZE_WHITESPACE
line  status  r_px   dx       dy       |dc|    dr       mean_sd  se_c    rms     npts  arc_deg  reason
0     pass    48.64  -0.0015  +0.0051  0.0053  -0.0039  +0.0007  0.0179  0.0082  37    84
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import least_squares
from skimage.filters import threshold_otsu
from skimage.measure import CircleModel
from skimage.morphology import dilation, disk

from raycga.catadioptric import (ParaCatadioptricCamera, direction_to_stereo,
                                 stereo_to_direction)
from raycga.omnidir import UnifiedCamera

__all__ = [
    "Tolerances",
    "LineResult",
    "validate_line_images",
    "format_table",
    "results_to_dict",
    "results_to_json",
]


@dataclass
class Tolerances:
    """Pass/fail tolerances in pixels.

    Attributes
    ----------
    centre_px : float
        Maximum ``|fitted centre - analytic centre|``.
    radius_px : float
        Maximum ``|fitted radius - analytic radius|``.
    mean_signed_px : float
        Maximum ``|mean signed distance|`` of the detected curve points from
        the analytic circle (conic).
    shape_px : float
        Maximum conic shape error: the largest distance, over the judged arc,
        between the fitted and the analytic conic (unified cameras only).
    """

    centre_px: float = 0.05
    radius_px: float = 0.05
    mean_signed_px: float = 0.015
    shape_px: float = 0.05


@dataclass
class LineResult:
    """Validation result for one line.

    ``status`` is ``'pass'``, ``'fail'`` or ``'skipped'`` (with ``reason``).
    Errors are *fitted minus analytic*; the signed distance of a detected
    point is ``|q - c| - r`` with respect to the analytic circle (positive =
    outside).  ``rms`` is the RMS of those signed distances, ``fit_rms`` the
    RMS about the fitted circle.  ``n_points`` is the number of detected
    curve points (arc bins), ``n_pixels`` the number of pixels used,
    ``coverage`` the fraction of usable arc bins where the band was detected,
    ``arc_deg`` the angle of the image circle covered by the points.
    ``centre_se`` and ``radius_se`` are the standard errors of the fitted
    centre (``hypot`` of both coordinates) and radius.

    Conic results (``model == 'unified'``, a :class:`~raycga.omnidir.UnifiedCamera`):
    the signed distance of a detected point is its geometric distance (px)
    from the analytic conic, positive on the side of the line's great circle
    that holds the camera's ``-z`` pole (for ``xi = 1`` the outside of the
    circle, as above); ``conic_kind`` is the analytic conic's type,
    ``min_radius_px`` its smallest radius of curvature over the visible arc,
    ``shape_error`` the largest distance between the fitted and the analytic
    conic over the arc spanned by the detected points (judged like centre and
    radius, and left unjudged under ``max_se_fraction`` when ``shape_se``, the
    largest standard error of the fitted curve's position over that arc, is
    too large), ``analytic_conic`` / ``fit_conic`` the coefficients ``(a, b, c,
    d, e, f)`` of ``a u^2 + b u v + c v^2 + d u + e v + f = 0`` (unit norm);
    centre and radius are filled in (and judged) when the analytic conic is a
    circle.  ``arc_deg`` is the turning angle of the conic's tangent over the
    points (the arc angle for a circle).  For the para-catadioptric camera
    ``shape_error`` is the same distance between the fitted and analytic
    circles (reported, not judged).
    """

    index: int
    status: str
    reason: str = ""
    analytic_cx: float = math.nan
    analytic_cy: float = math.nan
    analytic_r: float = math.nan
    fit_cx: float = math.nan
    fit_cy: float = math.nan
    fit_r: float = math.nan
    dx: float = math.nan
    dy: float = math.nan
    centre_error: float = math.nan
    radius_error: float = math.nan
    mean_signed_distance: float = math.nan
    rms: float = math.nan
    fit_rms: float = math.nan
    n_points: int = 0
    n_pixels: int = 0
    coverage: float = math.nan
    arc_deg: float = math.nan
    band_halfwidth_px: float = math.nan
    centre_radius_judged: bool = False
    centre_se: float = math.nan
    radius_se: float = math.nan
    sphere_fit_cx: float = math.nan
    sphere_fit_cy: float = math.nan
    sphere_fit_r: float = math.nan
    model: str = "para"
    conic_kind: str = ""
    min_radius_px: float = math.nan
    shape_error: float = math.nan
    shape_se: float = math.nan
    shape_judged: bool = False
    analytic_conic: tuple | None = None
    fit_conic: tuple | None = None
    points: np.ndarray | None = field(default=None, repr=False)

    @property
    def passed(self):
        """True if ``status == 'pass'``."""
        return self.status == "pass"


# ----------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------

def _to_gray(image):
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        img = img[..., :3].mean(axis=-1)
    if img.ndim != 2:
        raise ValueError("image must be (H, W) or (H, W, C)")
    return np.nan_to_num(img, nan=0.0, posinf=0.0, neginf=0.0)


def _norm_line(l):
    if isinstance(l, dict):
        return (np.asarray(l["p0"], float), np.asarray(l["p1"], float), float(l["radius"]))
    return (np.asarray(l[0], float), np.asarray(l[1], float), float(l[2]))


class _Geom:
    """Per-line analytic geometry used for gating (never as the answer)."""

    def __init__(self, cam, li, radius_world):
        self.cam = cam
        self.li = li
        a, b = li.p0_local, li.p1_local
        m = b - a
        self.mhat = m / np.linalg.norm(m)
        self.dline = np.linalg.norm(np.cross(a, self.mhat))     # focus-line distance
        self.rho = radius_world * cam._local_scale
        self.n, self.ea, self.eb = li.n, li.e_a, li.e_b

    def coords(self, U):
        """(psi, delta) of unit directions U in the analytic frame."""
        psi = np.arctan2(U @ self.eb, U @ self.ea)
        delta = np.arcsin(np.clip(U @ self.n, -1.0, 1.0))
        return psi, delta

    def half_width(self, psi):
        """Angular half-width of the band at arc parameter psi."""
        g = self.li.directions(psi)
        D = self.dline / np.linalg.norm(np.cross(g, self.mhat), axis=-1)
        return np.arcsin(np.clip(self.rho / D, 0.0, 1.0))

    def depth(self, psi):
        """Distance from the focus to the line point seen along g(psi)."""
        g = self.li.directions(psi)
        return self.dline / np.linalg.norm(np.cross(g, self.mhat), axis=-1)

    def lam(self, psi, delta=None):
        """Conformal scale (px / rad) at (psi, delta): scale * ell / (1 - u_z)."""
        psi = np.asarray(psi, dtype=np.float64)
        delta = np.zeros_like(psi) if delta is None else np.asarray(delta, dtype=np.float64)
        u = self.direction(psi, delta)
        return self.cam.scale_px * self.cam.ell / (1.0 - u[..., 2])

    # the conformal map has one scale along and across the arc
    lam_along = lam
    lam_across = lam

    def direction(self, psi, delta):
        """Unit direction at arc coordinates ``(psi, delta)``."""
        return (np.cos(delta)[..., None] * self.li.directions(psi)
                + np.sin(delta)[..., None] * self.n)

    def pixel(self, psi, delta):
        u = self.direction(psi, delta)
        return self.cam.local_to_pixel(direction_to_stereo(u, self.cam.ell)), u


class _UGeom(_Geom):
    """:class:`_Geom` for a unified camera (not conformal for ``xi != 1``)."""

    def _jac(self, psi, delta=None):
        """Pixel velocities ``d px / d psi`` and ``d px / d delta`` at (psi, delta)."""
        psi = np.asarray(psi, dtype=np.float64)
        delta = np.zeros_like(psi) if delta is None else np.asarray(delta, dtype=np.float64)
        g = self.li.directions(psi)
        dg = -np.sin(psi)[..., None] * self.ea + np.cos(psi)[..., None] * self.eb
        u = np.cos(delta)[..., None] * g + np.sin(delta)[..., None] * self.n
        jp = self.cam.pixel_derivative(u, np.cos(delta)[..., None] * dg)
        jd = self.cam.pixel_derivative(u, -np.sin(delta)[..., None] * g
                                       + np.cos(delta)[..., None] * self.n)
        return jp, jd

    def lam_along(self, psi, delta=None):
        """Pixels per radian of ``psi`` along the arc, ``|d px / d psi|``."""
        jp, _ = self._jac(psi, delta)
        return np.hypot(jp[..., 0], jp[..., 1])

    def lam_across(self, psi, delta=None):
        """Pixels per radian of ``delta`` across the arc, ``1 / |grad delta|``."""
        jp, jd = self._jac(psi, delta)
        det = np.abs(jp[..., 0] * jd[..., 1] - jp[..., 1] * jd[..., 0])
        return det / np.hypot(jp[..., 0], jp[..., 1])

    def pixel(self, psi, delta):
        u = self.direction(psi, delta)
        return self.cam.direction_to_pixel(u), u


class _ParaModel:
    """Per-pixel quantities of the para-catadioptric camera (conformal map)."""

    unified = False
    geom = _Geom

    def __init__(self, cam, PX):
        self.cam, self.PX = cam, PX
        XY = cam.pixel_to_local(PX)
        self.U = stereo_to_direction(XY, cam.ell)
        self.LAM = cam.scale_px * (np.sum(XY * XY, axis=-1) + cam.ell ** 2) / (2 * cam.ell)
        self.lam_min = float(self.LAM.min())
        self.rim_in, self.rim_out = cam.rim_radii_px()
        self.ctr = cam.center_px()

    def scales(self, pix, g):
        """(px / rad along psi, px / rad across) at pixels ``pix``."""
        lam = self.LAM[pix]
        return lam, lam

    def weight(self, x, pix, g):
        """``x`` times the pixel's solid angle."""
        return x / self.LAM[pix] ** 2

    def footprint(self, pix, g):
        """Extents of a pixel square in ``psi`` and ``delta``: ``|d/du|``, ``|d/dv|``."""
        rv = self.PX[pix] - np.array([g.li.cx, g.li.cy])
        rn = np.hypot(rv[:, 0], rv[:, 1])
        lam = self.LAM[pix]
        return ((np.abs(rv[:, 1]) / rn / lam, np.abs(rv[:, 0]) / rn / lam),
                (np.abs(rv[:, 0]) / rn / lam, np.abs(rv[:, 1]) / rn / lam))

    def rim_ok(self, px, u):
        """In the mirror range and at least 1 px from the rim."""
        rr = np.hypot(px[:, 0] - self.ctr[0], px[:, 1] - self.ctr[1])
        return (self.cam.in_mirror_direction(u) & (rr >= self.rim_in + 1.0)
                & (rr <= self.rim_out - 1.0))

    def depth_ok(self, g, ps, ub):
        """The line (less two radii) lies in front of the mirror."""
        return g.depth(ps) - 2.0 * g.rho > self.cam.ell / (1.0 - ub[:, 2])


class _UnifiedModel:
    """Per-pixel quantities of a :class:`~raycga.omnidir.UnifiedCamera`: the
    Jacobian of its pixel -> direction map gives the solid angle per pixel and
    the gradients of the arc coordinates ``(psi, delta)`` in pixels."""

    unified = True
    geom = _UGeom

    def __init__(self, cam, PX):
        self.cam, self.PX = cam, PX
        self.U = cam.pixel_to_direction(PX)
        self.JU = cam.direction_jacobian(PX)
        self.SA = cam.solid_angle(PX)
        self.lam_min = float(np.nanmin(cam.scale_at_pixel(PX)))
        self.ctr = cam.center_px()

    def _grads(self, pix, g):
        U, J = self.U[pix], self.JU[pix]
        un = U @ g.n
        cd = np.sqrt(np.maximum(1.0 - un * un, 1e-300))
        gd = np.einsum("i,nij->nj", g.n, J) / cd[:, None]
        ua, ub = U @ g.ea, U @ g.eb
        w = ua[:, None] * g.eb - ub[:, None] * g.ea
        gp = np.einsum("ni,nij->nj", w, J) / (ua * ua + ub * ub)[:, None]
        return gp, gd

    def scales(self, pix, g):
        gp, gd = self._grads(pix, g)
        return 1.0 / np.hypot(gp[:, 0], gp[:, 1]), 1.0 / np.hypot(gd[:, 0], gd[:, 1])

    def weight(self, x, pix, g):
        return x * self.SA[pix]

    def footprint(self, pix, g):
        gp, gd = self._grads(pix, g)
        return (np.abs(gp[:, 0]), np.abs(gp[:, 1])), (np.abs(gd[:, 0]), np.abs(gd[:, 1]))

    def rim_ok(self, px, u):
        """In the visible range and at least 1 px (along the meridian) from its ends."""
        cam = self.cam
        ok = cam.in_view_direction(u)
        th = np.radians(cam.theta_of_direction(u))
        phi = np.arctan2(u[:, 1], u[:, 0])
        et = np.stack([np.cos(th) * np.cos(phi), np.cos(th) * np.sin(phi), -np.sin(th)], axis=-1)
        jt = cam.pixel_derivative(u / np.linalg.norm(u, axis=-1, keepdims=True), et)
        lt = np.hypot(jt[:, 0], jt[:, 1])
        with np.errstate(invalid="ignore"):
            for b in cam.view_boundaries():
                ok &= np.abs(th - math.radians(b)) * lt >= 1.0
        return ok

    def depth_ok(self, g, ps, ub):
        return self.cam.depth_ok(ub, g.depth(ps), margin=2.0 * g.rho)


def _needs_trim(cam, g, psi_e, sgn, eps=1e-6):
    """True if a visible-arc end at ``psi_e`` is a segment end or a mirror crossing."""
    pb = psi_e + sgn * eps
    if pb <= 0.0 or pb >= g.li.psi_end:
        return True
    pxb, ub = g.pixel(np.array([pb]), np.array([0.0]))
    return bool(cam.in_image(pxb)[0] and cam.in_mirror_direction(ub)[0])


def _box2_cdf(s, a, b):
    """CDF at ``s`` of ``X + Y``, ``X ~ U(-a/2, a/2)``, ``Y ~ U(-b/2, b/2)`` (trapezoid)."""
    a, b = np.maximum(a, b), np.maximum(np.minimum(a, b), 1e-12)
    h = 0.5 * (a + b)
    k = 0.5 * (a - b)
    out = np.where(s <= -h, 0.0, np.where(s >= h, 1.0, 0.0))
    rise = (s > -h) & (s < -k)
    flat = (s >= -k) & (s <= k)
    fall = (s > k) & (s < h)
    out = np.where(rise, (s + h) ** 2 / (2 * a * b), out)
    out = np.where(flat, (s + 0.5 * a) / a, out)
    out = np.where(fall, 1.0 - (h - s) ** 2 / (2 * a * b), out)
    return out


def _fit_small_circle(U, w, n_ref):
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


def _small_circle_to_image(n, d, ell):
    """Stereographic image (local plane) of the small circle ``u . n = d``.

    Returns ``(centre (2,), radius)``; for ``d = 0`` this is eq. (16).
    """
    den = n[2] - d
    c = -ell * n[:2] / den
    r2 = c @ c + ell ** 2 * (n[2] + d) / den
    return c, float(np.sqrt(max(r2, 0.0)))


def _fit_background(kb, o, v, nbins, order=1, min_side=3, pool=1, n_iter=2, clip=2.5):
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


def _fit_circle(pts):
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


def _conic_eval(C, x):
    """``F = h^T C h`` and ``grad F`` (pixels) at points ``x`` (N, 2)."""
    h = np.concatenate([x, np.ones(x.shape[:-1] + (1,))], axis=-1)
    Ch = h @ C
    return np.einsum("...i,...i->...", h, Ch), 2.0 * Ch[..., :2]


def _conic_foot(C, q, iters=12):
    """Nearest points on the conic ``C`` to the points ``q`` (N, 2) and their distances.

    Alternates a Newton step onto the curve, ``x -= F grad F / |grad F|^2``,
    with the projection of ``q`` onto the tangent at ``x``; started at ``q``
    this converges to the orthogonal foot point on the nearby branch.

    Examples
    --------
    >>> C = np.diag([1.0, 1.0, -25.0])                      # circle of radius 5
    >>> x, d = _conic_foot(C, np.array([[6.0, 0.0], [0.0, -4.5]]))
    >>> np.round(x, 12), np.round(d, 12)
    (array([[ 5.,  0.],
           [ 0., -5.]]), array([1. , 0.5]))
    """
    q = np.asarray(q, dtype=np.float64)
    x = q.copy()
    for _ in range(iters):
        F, G = _conic_eval(C, x)
        g2 = np.sum(G * G, axis=-1)
        x = x - (F / g2)[..., None] * G
        _, G = _conic_eval(C, x)
        t = np.stack([-G[..., 1], G[..., 0]], axis=-1) / np.sqrt(np.sum(G * G, axis=-1))[..., None]
        x = x + np.sum((q - x) * t, axis=-1)[..., None] * t
    F, G = _conic_eval(C, x)
    x = x - (F / np.sum(G * G, axis=-1))[..., None] * G
    return x, np.hypot(q[..., 0] - x[..., 0], q[..., 1] - x[..., 1])


def _conic_curvature_radius(C, x):
    """Radius of curvature of the conic ``C`` at points ``x`` on it (pixels)."""
    _, G = _conic_eval(C, x)
    Fx, Fy = G[..., 0], G[..., 1]
    Fxx, Fxy, Fyy = 2 * C[0, 0], 2 * C[0, 1], 2 * C[1, 1]
    k = np.abs(Fy * Fy * Fxx - 2 * Fx * Fy * Fxy + Fx * Fx * Fyy) / (Fx * Fx + Fy * Fy) ** 1.5
    with np.errstate(divide="ignore"):
        return 1.0 / k


def _conic_vec(C):
    """``(a, b, c, d, e, f)`` of ``a u^2 + b u v + c v^2 + d u + e v + f`` (unit norm)."""
    v = np.array([C[0, 0], 2 * C[0, 1], C[1, 1], 2 * C[0, 2], 2 * C[1, 2], C[2, 2]])
    return v / np.linalg.norm(v)


def _conic_mat(v):
    a, b, c, d, e, f = v
    return np.array([[a, b / 2, d / 2], [b / 2, c, e / 2], [d / 2, e / 2, f]])


def _fit_conic(pts, at=None):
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
    >>> C = _fit_conic(pts)
    >>> bool(np.max(np.abs(_conic_foot(C, pts)[1])) < 1e-9)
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
    Cn = _conic_mat(v)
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


# ----------------------------------------------------------------------------
# main entry point
# ----------------------------------------------------------------------------

def validate_line_images(image, camera, lines, *,
                         max_radius_px=None, tolerances: Tolerances | None = None,
                         gate_margin_px=2.0, crossing_margin_px=1.5, bin_px=2.0,
                         end_trim_px=None, min_points=12, min_coverage=0.8,
                         min_arc_deg=45.0, max_se_fraction=None, keep_points=False,
                         locator="median",
                         background="linear", bg_width_px=3.0, bg_min_pixels=3, bg_pool_bins=1,
                         bg_max_fraction=0.5, min_separable=0.5):
    """Detect and validate the circle (conic) image of every line.

    Parameters
    ----------
    image : array_like, shape (H, W) or (H, W, C)
        Linear radiance (e.g. read from an EXR); channels are averaged.
    camera : ParaCatadioptricCamera or UnifiedCamera
        A para-catadioptric camera is validated with circles (eq. 16), a
        :class:`~raycga.omnidir.UnifiedCamera` (any central rig) with conics
        (``model = 'unified'`` results; see :class:`LineResult`).
    lines : sequence of (p0, p1, radius) or dicts with those keys
        World-space segments and cylinder radii (extra entries ignored).
    max_radius_px : float, optional
        Lines whose analytic circle is larger are skipped (nearly straight
        images constrain centre and radius poorly); default 400 px.  For a
        conic that is not a circle the smallest radius of curvature over the
        visible arc is compared, and there is no limit by default: its shape is
        judged over the arc, which a nearly straight image determines well.
    tolerances : Tolerances, optional
        Defaults: centre and radius 0.05 px, mean signed distance 0.015 px,
        conic shape 0.05 px.
    gate_margin_px : float
        Gate half-width beyond the predicted band edge.
    crossing_margin_px : float
        Extra margin around *other* lines' gates; arc bins touching them are
        dropped (crossings, near-overlaps).
    bin_px : float
        Arc length of a bin (one detected curve point per bin), pixels.
    end_trim_px : float, optional
        Arc trimmed at the segment ends (default ``3 * band width + gate
        margin + bin``), to avoid the cylinder ends.
    min_points : int
        Minimum number of curve points for a verdict.
    min_coverage : float
        Minimum fraction of usable arc bins where the band is detected.
    min_arc_deg : float
        Centre and radius (and the conic shape) are judged only when the
        detected points span at least this angle of the circle (turning angle
        of the conic's tangent) (short arcs determine centre and
        radius poorly: errors grow like 1/arc^2 while the curve itself is
        still accurately located); the mean signed distance is always judged.
    max_se_fraction : float, optional
        If given, centre and radius are also left unjudged when their standard error
        from the circle fit (image noise propagated through the fit) exceeds
        this fraction of their tolerance: then the verdict would measure the
        noise, not the curve.  A systematic error (a wrong circle detected
        cleanly) has a small standard error and is judged.  Off by default:
        a noisy image then fails rather than passes unjudged.  Likewise for
        the conic shape (``shape_se`` against ``shape_px``).
    keep_points : bool
        Store the detected curve points (pixels) in ``LineResult.points``.
    locator : {'median', 'centroid'}
        Sub-pixel locator across the band: area median (default; exact for
        box-filtered straight edges when the band is >= ~3 px wide, i.e. no
        pixel reaches both edges) or intensity centroid (simpler, suffers a
        pixel-phase error of up to ~0.03 px on axis-aligned stretches).

    Returns
    -------
    list of LineResult
        One per input line, in order.
    """
    tol = tolerances or Tolerances()
    circle_max = 400.0 if max_radius_px is None else float(max_radius_px)
    conic_max = math.inf if max_radius_px is None else float(max_radius_px)
    img = _to_gray(image)
    H, W = img.shape
    if (W, H) != tuple(camera.resolution):
        raise ValueError(f"image size {(W, H)} != camera resolution {camera.resolution}")

    # all pixel centres -> directions (flattened)
    vv, uu = np.mgrid[0:H, 0:W]
    PX = np.stack([uu.ravel() + 0.5, vv.ravel() + 0.5], axis=-1)
    if isinstance(camera, ParaCatadioptricCamera):
        model = _ParaModel(camera, PX)
    elif isinstance(camera, UnifiedCamera):
        model = _UnifiedModel(camera, PX)
    else:
        raise ValueError(f"camera must be a ParaCatadioptricCamera or a UnifiedCamera "
                         f"(got {type(camera).__name__}); a non-central rig has no analytic "
                         "line images")
    unified = model.unified
    U = model.U
    VAL = img.ravel()

    norm = [_norm_line(l) for l in lines]
    lis = [camera.line_image(p0, p1) for p0, p1, _ in norm]
    geoms = [None if li.degenerate else model.geom(camera, li, r)
             for li, (_, _, r) in zip(lis, norm)]

    # gates of all lines (pixel index arrays), used for crossings
    lam_min = model.lam_min

    def gate(gi, margin_px, pad_px):
        g = geoms[gi]
        dmax = math.asin(min(1.0, g.rho / g.dline)) + margin_px / lam_min
        with np.errstate(invalid="ignore"):
            cand = np.flatnonzero(np.abs(U @ g.n) <= math.sin(min(dmax, math.pi / 2)))
        psi, delta = g.coords(U[cand])
        hw = g.half_width(psi)
        lam_a, lam = model.scales(cand, g)
        pad = (3 * hw * lam + pad_px) / lam_a      # generous around the segment ends
        inside = (np.abs(delta) <= hw + margin_px / lam) & (psi >= -pad) & (psi <= g.li.psi_end + pad)
        return cand[inside], psi[inside], delta[inside], hw[inside]

    other_gates = {}
    for j, g in enumerate(geoms):
        if g is not None:
            other_gates[j] = gate(j, gate_margin_px + crossing_margin_px, gate_margin_px)[0]

    results = []
    for i, ((p0, p1, rad), li, g) in enumerate(zip(norm, lis, geoms)):
        base = dict(index=i, analytic_cx=li.cx, analytic_cy=li.cy, analytic_r=li.r)
        if unified:
            base.update(model="unified", conic_kind=li.kind)
        if li.degenerate:
            results.append(LineResult(status="skipped", reason=li.reason, **base))
            continue
        if unified:
            base["analytic_conic"] = tuple(float(c) for c in _conic_vec(li.conic))
            base["min_radius_px"] = math.nan
            if li.visible:
                pv = np.concatenate([li.pixels(np.linspace(a_, b_, 257)) for a_, b_ in li.visible])
                base["min_radius_px"] = float(np.min(_conic_curvature_radius(li.conic, pv)))
            if li.kind != "circle" and base["min_radius_px"] > conic_max:
                results.append(LineResult(
                    status="skipped", reason=(f"radius of curvature >= {base['min_radius_px']:.1f} px "
                                              f"> max_radius_px {conic_max:g}"), **base))
                continue
        if li.r > circle_max:
            results.append(LineResult(status="skipped",
                                      reason=f"radius {li.r:.1f} px > max_radius_px {circle_max:g}",
                                      **base))
            continue
        if not li.visible:
            results.append(LineResult(status="skipped", reason="no visible arc", **base))
            continue
        idx, psi, delta, _ = gate(i, gate_margin_px, 0.0)
        # excluded pixels: other lines' gates
        excl = np.zeros(idx.size, dtype=bool)
        for j, og in other_gates.items():
            if j != i:
                excl |= np.isin(idx, og, assume_unique=True)

        # usable arc: visible intervals, trimmed at the segment's ends
        psi_c = np.linspace(0, li.psi_end, 512)
        hw_c = g.half_width(psi_c)
        lam_c = g.lam_along(psi_c)
        lam_med = float(np.median(lam_c))
        hpx_med = float(np.median(hw_c * g.lam_across(psi_c)))
        trim_px = end_trim_px if end_trim_px is not None else 6 * hpx_med + gate_margin_px + bin_px
        dpsi = bin_px / lam_med
        runs = []                                   # (first psi, n bins, first bin index)
        nb_tot = 0
        for lo, hi in li.visible:
            # trim interval ends caused by the segment's ends or by the line
            # passing behind the mirror; rim/image ends are handled per bin
            if _needs_trim(camera, g, lo, -1.0):
                lo = lo + trim_px / float(g.lam_along(np.array([lo]))[0])
            if _needs_trim(camera, g, hi, +1.0):
                hi = hi - trim_px / float(g.lam_along(np.array([hi]))[0])
            nb = int((hi - lo) // dpsi)
            if nb >= 1:
                runs.append((lo, nb, nb_tot))
                nb_tot += nb
        if not runs:
            results.append(LineResult(status="skipped", reason="visible arc too short after trimming",
                                      band_halfwidth_px=hpx_med, **base))
            continue
        lo_e = np.concatenate([lo + dpsi * np.arange(nb) for lo, nb, _ in runs])
        hi_e = lo_e + dpsi
        nbins = lo_e.size
        # bin validity from geometry: gate cross-section inside image & mirror
        ok_bin = np.ones(nbins, dtype=bool)
        for ps in (lo_e, hi_e, 0.5 * (lo_e + hi_e)):
            hwb = g.half_width(ps)
            for sgn in (-1.0, 0.0, 1.0):
                lam_b = g.lam_across(ps)
                dl = sgn * (hwb + (gate_margin_px + 1.0) / lam_b)
                pxb, ub = g.pixel(ps, dl)
                # the line must lie in front of the mirror (ray starts on it)
                ok_bin &= model.depth_ok(g, ps, ub)
                with np.errstate(invalid="ignore"):
                    ok_bin &= ((pxb[:, 0] >= 1) & (pxb[:, 0] <= W - 1) & (pxb[:, 1] >= 1)
                               & (pxb[:, 1] <= H - 1) & model.rim_ok(pxb, ub))
        # assign pixels to bins: centre bin + anti-aliased split between
        # neighbouring bins (pixel footprint projected on the arc tangent)
        bidx = np.full(idx.size, -1)
        r_lo = np.zeros(idx.size)
        r_nb = np.zeros(idx.size, dtype=int)
        r_off = np.zeros(idx.size, dtype=int)
        krel = np.zeros(idx.size, dtype=int)
        for lo, nb, off in runs:
            k = np.floor((psi - lo) / dpsi)
            sel = (k >= -1) & (k <= nb)
            bidx[sel] = off + np.clip(k[sel], 0, nb - 1).astype(int)
            r_lo[sel], r_nb[sel], r_off[sel], krel[sel] = lo, nb, off, k[sel].astype(int)
        inb = bidx >= 0
        sub = np.flatnonzero(inb)
        # |d psi / du|, |d psi / dv|: the pixel square's extents in psi
        (ext_a, ext_b), _ = model.footprint(idx[sub], g)
        F_pix, F_bin, F_frac = [], [], []
        for o in (-1, 0, 1):
            kk = krel[sub] + o
            okk = (kk >= 0) & (kk < r_nb[sub])
            blo = r_lo[sub] + kk * dpsi - psi[sub]
            f = (_box2_cdf(blo + dpsi, ext_a, ext_b) - _box2_cdf(blo, ext_a, ext_b))
            okk &= f > 1e-12
            F_pix.append(sub[okk]); F_bin.append((r_off[sub] + kk)[okk]); F_frac.append(f[okk])
        F_pix = np.concatenate(F_pix); F_bin = np.concatenate(F_bin); F_frac = np.concatenate(F_frac)
        bad = np.bincount(F_bin[excl[F_pix]], minlength=nbins) > 0
        ok_bin &= ~bad
        n_usable = int(ok_bin.sum())
        if n_usable < min_points:
            results.append(LineResult(status="skipped",
                                      reason=f"only {n_usable} usable arc bins (crossings/rim/ends)",
                                      band_halfwidth_px=hpx_med, **base))
            continue
        keepF = ok_bin[F_bin]
        F_pix, F_bin, F_frac = F_pix[keepF], F_bin[keepF], F_frac[keepF]
        use = np.zeros(idx.size, dtype=bool)
        use[F_pix] = True
        cbin_ok = inb & ok_bin[np.maximum(bidx, 0)]

        # ---------------- detection from the image (skimage) ----------------
        vals_all = VAL[idx]
        vals = vals_all[cbin_ok]
        try:
            thr = threshold_otsu(vals)
        except ValueError:
            thr = np.inf
        det_all = vals_all > thr
        det = det_all[cbin_ok]
        has = (np.bincount(bidx[cbin_ok][det], minlength=nbins) > 0) if np.isfinite(thr) \
            else np.zeros(nbins, bool)
        coverage = float(has[ok_bin].mean())
        if coverage < min_coverage:
            results.append(LineResult(status="fail",
                                      reason=f"line not found (band detected in {coverage:.0%} of the arc)",
                                      coverage=coverage, band_halfwidth_px=hpx_med, **base))
            continue
        # support: detected band dilated by 2 px (image crop), within the gate
        upix = np.flatnonzero(use)
        rows, cols = np.divmod(idx[upix], W)
        r0, c0 = rows.min(), cols.min()
        crop = np.zeros((rows.max() - r0 + 1, cols.max() - c0 + 1), dtype=bool)
        dsel = det_all[upix]
        crop[rows[dsel] - r0, cols[dsel] - c0] = True
        crop = dilation(crop, disk(2))
        support = np.zeros(idx.size, dtype=bool)
        support[upix] = crop[rows - r0, cols - c0]

        # ---------------- local background per bin ----------------
        # The band's pixels mix the emitter (radiance L) and the background
        # B seen around it: I = c L + (1 - c) B, c the pixel's coverage.  B is
        # fitted per bin (robust, B = a + b o across the band, o the offset
        # in px) to the pixels of a ring just outside the detected band on
        # *both* sides; the median then weighs each pixel by its coverage
        # c = (I - B) / (L - B).  On a black background this is I / L.
        vals_w = None
        if background == "none":
            Bpix = np.zeros(idx.size)
            Lband = 1.0
        else:
            idx_w, psi_w, delta_w, _ = gate(i, gate_margin_px + bg_width_px, 0.0)
            kb = np.full(idx_w.size, -1)
            for lo, nb, off in runs:
                k = np.floor((psi_w - lo) / dpsi)
                s_ = (k >= 0) & (k < nb)
                kb[s_] = off + k[s_].astype(int)
            vals_w = VAL[idx_w]
            rows_w, cols_w = np.divmod(idx_w, W)
            r0w, c0w = rows_w.min(), cols_w.min()
            cw = np.zeros((rows_w.max() - r0w + 1, cols_w.max() - c0w + 1), dtype=bool)
            dw = vals_w > thr
            cw[rows_w[dw] - r0w, cols_w[dw] - c0w] = True
            cw = dilation(cw, disk(2))
            ring = (~cw[rows_w - r0w, cols_w - c0w]) & (kb >= 0)
            ring &= ok_bin[np.maximum(kb, 0)]
            if other_gates:
                for j, og in other_gates.items():
                    if j != i:
                        ring &= ~np.isin(idx_w, og, assume_unique=True)
            ring &= model.rim_ok(PX[idx_w], U[idx_w])
            o_w = delta_w * model.scales(idx_w, g)[1]
            rsel = np.flatnonzero(ring)
            bg_coef, bg_ok = _fit_background(kb[rsel], o_w[rsel], vals_w[rsel], nbins,
                                             order=1 if background == "linear" else 0,
                                             min_side=bg_min_pixels, pool=bg_pool_bins)
            bg_ok &= ok_bin
            # emitter radiance: median over bins of the brightest band pixel
            cb = np.flatnonzero(cbin_ok & det_all)
            bmax = np.full(nbins, -np.inf)
            np.maximum.at(bmax, bidx[cb], vals_all[cb])
            bm = bmax[ok_bin & has & np.isfinite(bmax)]
            Lband = float(np.median(bm)) if bm.size else 1.0
            # background at each pixel (its centre bin's fit)
            ob = bidx.clip(0)
            o_c = delta * model.scales(idx, g)[1]
            Bpix = bg_coef[ob, 0] + bg_coef[ob, 1] * o_c
            # separability: the band must stand clearly above its background
            Bb_max = np.abs(bg_coef[:, 0]) + np.abs(bg_coef[:, 1]) * (hpx_med + 1.0)
            sep = bg_ok & (Bb_max < bg_max_fraction * Lband)
            n_drop = int(np.count_nonzero(ok_bin & ~sep))
            n_before = int(np.count_nonzero(ok_bin))
            ok_bin &= sep
            if int(np.count_nonzero(ok_bin)) < max(min_points, min_separable * n_before):
                why = []
                nb_ = int(np.count_nonzero(~bg_ok & (ok_bin | ~sep)))
                results.append(LineResult(
                    status="skipped",
                    reason=(f"band not separable from the background in {n_drop} of {n_before} "
                            f"arc bins (no clean background on both sides, or background > "
                            f"{bg_max_fraction:.0%} of the band)"),
                    coverage=coverage, band_halfwidth_px=hpx_med, **base))
                continue
        denom = np.maximum(Lband - Bpix, 1e-6 * max(abs(Lband), 1e-12))

        # ---------------- sub-pixel location on the sphere ----------------
        # radiance x solid angle (coverage x solid angle with a background)
        wpix = np.where(support, model.weight((vals_all - Bpix) / denom, idx, g), 0.0)
        wF = wpix[F_pix] * F_frac
        sw = np.bincount(F_bin, weights=wF, minlength=nbins)
        spsi = np.bincount(F_bin, weights=wF * psi[F_pix], minlength=nbins)
        sdl = np.bincount(F_bin, weights=wF * delta[F_pix], minlength=nbins)
        good = ok_bin & has & (sw > 0)
        if np.count_nonzero(good) < min_points:
            results.append(LineResult(status="fail", reason="too few curve points detected",
                                      coverage=coverage, band_halfwidth_px=hpx_med, **base))
            continue
        mpsi = spsi[good] / sw[good]
        if locator == "centroid":
            mdl = sdl[good] / sw[good]
        else:
            # area median across the band: the offset c splitting the bin's
            # band (radiance x solid angle) into equal halves, with each pixel
            # treated as a square of uniform density whose extent in delta is
            # |d delta/du| + |d delta/dv| (side 1/lambda, rotated to the local
            # normal, for the conformal para-catadioptric map).  Exact for
            # box-filtered straight edges as long as the edge pixels do not
            # reach the centre line.
            _, (ea, eb) = model.footprint(idx[F_pix], g)
            dF = delta[F_pix]
            c_lo = np.full(nbins, float(np.min(dF - ea - eb)))
            c_hi = np.full(nbins, float(np.max(dF + ea + eb)))
            for _ in range(60):
                c = 0.5 * (c_lo + c_hi)
                Gc = np.bincount(F_bin, weights=wF * (2.0 * _box2_cdf(c[F_bin] - dF, ea, eb) - 1.0),
                                 minlength=nbins)
                up = Gc > 0
                c_hi = np.where(up, c, c_hi)
                c_lo = np.where(up, c_lo, c)
            mdl = (0.5 * (c_lo + c_hi))[good]
        pts, _ = g.pixel(mpsi, mdl)
        wfit = np.bincount(F_pix, weights=F_frac * good[F_bin], minlength=idx.size) * wpix
        # the analytic curve over the arc spanned by the detected points
        # (gaps up to 5 bins between points bridged), for the shape error
        ps_s = np.sort(mpsi)
        psi_arc = np.linspace(ps_s[0], ps_s[-1], max(64, 4 * int(ps_s.size)))
        k_ = np.clip(np.searchsorted(ps_s, psi_arc), 1, ps_s.size - 1)
        near = np.minimum(np.abs(psi_arc - ps_s[k_ - 1]), np.abs(psi_arc - ps_s[k_])) <= 5 * dpsi
        arc_px = g.pixel(psi_arc[near], np.zeros(int(near.sum())))[0]
        if unified:
            results.append(_conic_result(li, g, camera, pts, mdl, arc_px, wfit, tol, min_arc_deg,
                                         max_se_fraction, keep_points, coverage, hpx_med, base))
            continue
        # secondary estimate: weighted small-circle (plane) fit of the band's
        # pixels on the sphere (centroid based); a small circle maps to a circle
        sfit = _fit_small_circle(U[idx], wfit, g.n)
        if sfit is not None:
            c_loc, r_loc = _small_circle_to_image(sfit[0], sfit[1], camera.ell)
            c_px = camera.local_to_pixel(c_loc)
            sfit = (float(c_px[0]), float(c_px[1]), r_loc * camera.scale_px)
        # primary: circle fitted to the detected curve points in the image
        fit = _fit_circle(pts)
        if fit is None:
            results.append(LineResult(status="fail", reason="circle fit failed",
                                      coverage=coverage, band_halfwidth_px=hpx_med, **base))
            continue
        sd = np.hypot(pts[:, 0] - li.cx, pts[:, 1] - li.cy) - li.r
        ang = np.unwrap(np.arctan2(pts[:, 1] - li.cy, pts[:, 0] - li.cx))
        msd = float(sd.mean())
        arc = float(np.degrees(ang.max() - ang.min()))
        circ, fails, se_note = _judge_circle(fit, li, tol, arc >= min_arc_deg, max_se_fraction)
        fcx, fcy, fr = circ["fit_cx"], circ["fit_cy"], circ["fit_r"]
        fres = np.hypot(pts[:, 0] - fcx, pts[:, 1] - fcy) - fr
        shape = float(np.max(np.abs(np.hypot(arc_px[:, 0] - fcx, arc_px[:, 1] - fcy) - fr)))
        if abs(msd) > tol.mean_signed_px:
            fails.append(f"mean signed {msd:+.4f} > {tol.mean_signed_px:g}")
        notes = list(fails)
        if arc < min_arc_deg:
            notes.append(f"arc {arc:.0f} deg < min_arc_deg {min_arc_deg:g}: centre/radius not judged")
        elif se_note:
            notes.append(se_note)
        results.append(LineResult(
            status="fail" if fails else "pass", reason="; ".join(notes), **circ,
            mean_signed_distance=msd, rms=float(np.sqrt(np.mean(sd ** 2))),
            fit_rms=float(np.sqrt(np.mean(fres ** 2))), n_points=int(pts.shape[0]),
            n_pixels=int(np.count_nonzero(wfit)), coverage=coverage,
            arc_deg=arc, band_halfwidth_px=hpx_med,
            sphere_fit_cx=sfit[0] if sfit is not None else math.nan,
            sphere_fit_cy=sfit[1] if sfit is not None else math.nan,
            sphere_fit_r=sfit[2] if sfit is not None else math.nan,
            shape_error=shape,
            points=pts if keep_points else None, **base))
    return results


def _judge_circle(fit, li, tol, long_arc, max_se_fraction):
    """A circle fit (:func:`_fit_circle`) against the analytic circle ``li``:
    ``(fields, fails, note)``, the LineResult fields of the fit, the centre
    and radius failures (judged on long arcs whose fit is well posed), and
    the note saying the fit's standard errors left them unjudged (or None)."""
    (fcx, fcy, fr), se = map(float, fit[0]), fit[1]
    se_c, se_r = float(math.hypot(se[0], se[1])), float(se[2])
    dx, dy = fcx - li.cx, fcy - li.cy
    de, drr = math.hypot(dx, dy), fr - li.r
    well_posed = max_se_fraction is None or (se_c <= max_se_fraction * tol.centre_px
                                             and se_r <= max_se_fraction * tol.radius_px)
    judged = long_arc and well_posed
    fails = []
    if judged and de > tol.centre_px:
        fails.append(f"centre {de:.4f} > {tol.centre_px:g}")
    if judged and abs(drr) > tol.radius_px:
        fails.append(f"radius {drr:+.4f} > {tol.radius_px:g}")
    note = None
    if long_arc and not well_posed:
        note = (f"fit standard error (centre {se_c:.3f}, radius {se_r:.3f} px) > "
                f"{max_se_fraction:.2g} x tolerance: centre/radius not judged")
    fields = dict(fit_cx=fcx, fit_cy=fcy, fit_r=fr, dx=dx, dy=dy, centre_error=de,
                  radius_error=drr, centre_se=se_c, radius_se=se_r, centre_radius_judged=judged)
    return fields, fails, note


def _conic_result(li, g, camera, pts, mdl, arc_px, wfit, tol, min_arc_deg, max_se_fraction,
                  keep_points, coverage, hpx_med, base):
    """Verdict of one line of a unified camera from its detected points ``pts``."""
    C = li.conic
    foot, dist = _conic_foot(C, pts)
    # positive on the side of the great circle holding the camera's -z pole
    # (the outside of the circle for xi = 1); delta > 0 is the side of +n
    pole = -camera.R_cam_from_local[2]
    side = 1.0 if float(g.n @ pole) >= 0.0 else -1.0
    sd = side * np.sign(mdl) * dist
    msd = float(sd.mean())
    _, Gf = _conic_eval(C, foot)
    ang = np.unwrap(np.arctan2(Gf[:, 1], Gf[:, 0]))
    arc = float(np.degrees(ang.max() - ang.min()))
    common = dict(coverage=coverage, band_halfwidth_px=hpx_med, mean_signed_distance=msd,
                  rms=float(np.sqrt(np.mean(sd ** 2))), n_points=int(pts.shape[0]),
                  n_pixels=int(np.count_nonzero(wfit)), arc_deg=arc,
                  points=pts if keep_points else None, **base)
    Cf, se_arc = _fit_conic(pts, at=arc_px)
    if Cf is None:
        return LineResult(status="fail", reason="conic fit failed", **common)
    fres = _conic_foot(Cf, pts)[1]
    shape = float(np.max(_conic_foot(Cf, arc_px)[1]))
    shape_se = float(np.max(se_arc))
    fails, notes = [], []
    long_arc = arc >= min_arc_deg
    shape_posed = max_se_fraction is None or shape_se <= max_se_fraction * tol.shape_px
    judged = long_arc and shape_posed
    if judged and not shape <= tol.shape_px:
        fails.append(f"conic shape {shape:.4f} > {tol.shape_px:g}")
    circ = {}
    if li.kind == "circle":
        fit = _fit_circle(pts)
        if fit is not None:
            circ, cfails, se_note = _judge_circle(fit, li, tol, long_arc, max_se_fraction)
            fails += cfails
            if se_note:
                notes.append(se_note)
    if abs(msd) > tol.mean_signed_px:
        fails.append(f"mean signed {msd:+.4f} > {tol.mean_signed_px:g}")
    if not long_arc:
        notes.append(f"arc {arc:.0f} deg < min_arc_deg {min_arc_deg:g}: conic shape not judged")
    elif not shape_posed:
        notes.append(f"conic fit standard error {shape_se:.3f} px > {max_se_fraction:.2g} x "
                     "tolerance: conic shape not judged")
    return LineResult(status="fail" if fails else "pass", reason="; ".join(fails + notes),
                      shape_error=shape, shape_se=shape_se, shape_judged=judged,
                      fit_conic=tuple(float(c) for c in _conic_vec(Cf)),
                      fit_rms=float(np.sqrt(np.mean(fres ** 2))), **circ, **common)


# ----------------------------------------------------------------------------
# reporting
# ----------------------------------------------------------------------------

_COLS = [("index", "line", "{:d}"), ("status", "status", "{}"), ("analytic_r", "r_px", "{:.2f}"),
         ("dx", "dx", "{:+.4f}"), ("dy", "dy", "{:+.4f}"), ("centre_error", "|dc|", "{:.4f}"),
         ("radius_error", "dr", "{:+.4f}"), ("mean_signed_distance", "mean_sd", "{:+.4f}"),
         ("centre_se", "se_c", "{:.4f}"), ("rms", "rms", "{:.4f}"), ("n_points", "npts", "{:d}"),
         ("arc_deg", "arc_deg", "{:.0f}")]

_COLS_CONIC = [("index", "line", "{:d}"), ("status", "status", "{}"), ("conic_kind", "conic", "{}"),
               ("min_radius_px", "rmin_px", "{:.1f}"),
               ("mean_signed_distance", "mean_sd", "{:+.4f}"), ("rms", "rms", "{:.4f}"),
               ("shape_error", "shape", "{:.4f}"), ("centre_error", "|dc|", "{:.4f}"),
               ("radius_error", "dr", "{:+.4f}"), ("n_points", "npts", "{:d}"),
               ("arc_deg", "arc_deg", "{:.0f}")]


def format_table(results, names=None):
    """Format results as a fixed-width text table (``names``: optional line
    names, indexed like the lines, shown in a last column).

    Circle results (para-catadioptric camera) show centre and radius errors;
    if any result is a conic (unified camera) the columns are the conic's
    kind, smallest radius of curvature, mean signed distance, RMS, shape
    error, and centre/radius errors for circles.

    Examples
    --------
    >>> print(format_table([LineResult(index=0, status="skipped", reason="demo",
    ...                                analytic_r=500.0)]))  # doctest: +NORMALIZE_WHITESPACE
    line  status   r_px    dx  dy  |dc|  dr  mean_sd  se_c  rms  npts  arc_deg  reason
    0     skipped  500.00  -   -   -     -   -        -     -    0     -        demo
    """
    cols = _COLS_CONIC if any(r.model == "unified" for r in results) else _COLS
    rows = []
    for r in results:
        row = []
        for attr, _, fmt in cols:
            v = getattr(r, attr)
            if (isinstance(v, float) and not math.isfinite(v)) or v == "":
                row.append("-")
            else:
                row.append(fmt.format(v))
        row.append(r.reason)
        if names is not None:
            row.append(str(names[r.index]))
        rows.append(row)
    head = [c[1] for c in cols] + ["reason"] + (["name"] if names is not None else [])
    widths = [max(len(head[k]), *(len(rw[k]) for rw in rows)) if rows else len(head[k])
              for k in range(len(head))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip()]
    for rw in rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(rw, widths)).rstrip())
    return "\n".join(lines)


def results_to_dict(results, tolerances: Tolerances | None = None, names=None):
    """JSON-ready dict: ``{'tolerances': ..., 'all_passed': bool, 'lines': [...]}``.

    ``all_passed`` is True when no line failed (skipped lines do not count).
    NaNs become ``None``.

    Examples
    --------
    >>> d = results_to_dict([LineResult(index=0, status="pass")])
    >>> d["all_passed"], d["lines"][0]["status"], d["lines"][0]["dx"]
    (True, 'pass', None)
    """
    tol = tolerances or Tolerances()
    out = []
    for r in results:
        d = asdict(r)
        pts = d.pop("points")
        if pts is not None:
            d["points"] = np.asarray(pts).tolist()
        d = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}
        if names is not None:
            d["name"] = str(names[r.index])
        out.append(d)
    return {"tolerances": asdict(tol),
            "all_passed": all(r.status != "fail" for r in results),
            "n_pass": sum(r.status == "pass" for r in results),
            "n_fail": sum(r.status == "fail" for r in results),
            "n_skipped": sum(r.status == "skipped" for r in results),
            "lines": out}


def results_to_json(results, tolerances: Tolerances | None = None, **kw):
    """``json.dumps(results_to_dict(...))``."""
    return json.dumps(results_to_dict(results, tolerances), **kw)


# ----------------------------------------------------------------------------
# self-test / bias measurement:  python -m raycga.validate [N] [spp] [sigma,...] [seeds]
# ----------------------------------------------------------------------------

_DEMO_SEGMENTS = [
    ([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3]),
    ([-1.6, -4.0, 0.5], [-1.6, 4.0, 0.5]),
    ([-2.5, -3.8, -0.9], [3.5, 2.2, 0.3]),
    ([-3.3, 0.2, 1.3], [3.7, -3.3, -0.8]),
    ([0.8, 0.6, -1.0], [1.6, -0.4, -0.6]),
    ([0.6, -3.0, -1.5], [2.4, 3.0, 1.5]),
]

#: the ellipsoidal rig sees the directions above the focus (theta <= 90 deg)
_DEMO_SEGMENTS_ELL = [
    ([-4.0, 1.0, 0.5], [4.0, 1.0, 0.5]),
    ([-1.6, -4.0, 0.9], [-1.6, 4.0, 0.6]),
    ([0.6, -3.0, 1.5], [2.4, 3.0, 0.4]),
    ([-2.5, -3.8, 0.9], [3.5, 2.2, 0.7]),
]


def demo_scene(N=1024, halfwidth_px=2.0, rig="para"):
    """Camera and lines ``(p0, p1, radius)`` of the bias study.

    Radii give a band half-width of ``halfwidth_px`` at each segment's point
    closest to the focus.  ``rig``: ``'para'`` (a
    :class:`ParaCatadioptricCamera`), ``'hyper'`` (alpha 1.6, fov 70 deg) or
    ``'ellipsoidal'`` (alpha 0.6, lines above the focus): a
    :class:`~raycga.omnidir.UnifiedCamera`; :func:`demo_render_camera` gives
    the independent ray tracer of the same rig.
    """
    if rig == "para":
        cam = ParaCatadioptricCamera.centered(1.0, 40.0, 175.0, (N, N))
    elif rig == "hyper":
        cam = UnifiedCamera.hyperbolic(1.6, 0.8, (N, N), fov=70.0, theta_min=60.0)
    elif rig == "ellipsoidal":
        cam = UnifiedCamera.ellipsoidal(0.6, 0.8, (N, N), f=331.2 * N / 384, theta_min=90.0)
    else:
        raise ValueError(f"rig must be 'para', 'hyper' or 'ellipsoidal' (got {rig!r})")
    lines = []
    for p0, p1 in (_DEMO_SEGMENTS_ELL if rig == "ellipsoidal" else _DEMO_SEGMENTS):
        p0, p1 = np.asarray(p0), np.asarray(p1)
        t = np.clip(-(p0 @ (p1 - p0)) / ((p1 - p0) @ (p1 - p0)), 0, 1)
        c = p0 + t * (p1 - p0)
        D = np.linalg.norm(c)
        if rig == "para":
            lam = cam.scale_px * cam.ell / (1 - c[2] / D)
        else:
            lam = float(cam.scale_at_pixel(cam.direction_to_pixel(c / D)))
        lines.append((p0, p1, float(halfwidth_px * D / lam)))
    return cam, lines


def demo_render_camera(cam):
    """What renders the demo: the camera itself (para-catadioptric) or a
    :class:`~raycga.reference.TracedRig` of the same unified rig (independent)."""
    from raycga.reference import TracedRig

    if isinstance(cam, ParaCatadioptricCamera):
        return cam
    K = cam.K
    if cam.rig == "hyper":
        f = abs(K[0, 0]) * (cam.alpha ** 2 + 1) / (cam.alpha ** 2 - 1)
        return TracedRig(cam.alpha, cam.ell, cam.resolution, f=f, principal_point=K[:2, 2],
                         theta_min=cam.theta_min, theta_max=cam.theta_max)
    f = abs(K[0, 0]) * (1 + cam.alpha ** 2) / (1 - cam.alpha ** 2)
    return TracedRig(cam.alpha, cam.ell, cam.resolution, f=f, principal_point=K[:2, 2],
                     theta_min=180.0 - cam.theta_max, theta_max=180.0 - cam.theta_min)


def _main(argv):
    from raycga.reference import render_reference
    N = int(argv[0]) if len(argv) > 0 else 1024
    spp = int(argv[1]) if len(argv) > 1 else 16
    sigmas = [float(x) for x in argv[2].split(",") if x] if len(argv) > 2 else [0.05, 0.1]
    seeds = int(argv[3]) if len(argv) > 3 else 10
    rig = argv[4] if len(argv) > 4 else "para"
    cam, lines = demo_scene(N, rig=rig)
    img = render_reference(demo_render_camera(cam), [l + (1.0,) for l in lines], spp=spp)
    res = validate_line_images(img, cam, lines)
    print(f"{rig}: exact image {N}x{N}, {spp}x{spp} spp")
    print(format_table(res))
    for sig in sigmas:
        acc = []
        for seed in range(seeds):
            noisy = img + np.random.default_rng(seed).normal(0.0, sig, img.shape)
            acc.append([(r.index, r.dx, r.dy, r.radius_error, r.mean_signed_distance, r.passed)
                        if rig == "para" else
                        (r.index, r.shape_error, math.nan, math.nan, r.mean_signed_distance,
                         r.passed)
                        for r in validate_line_images(noisy, cam, lines)
                        if r.centre_radius_judged or r.shape_judged])
        a = np.array(acc, dtype=float)
        print(f"noise sigma={sig:g} x radiance, {seeds} seeds: mean (std) over seeds")
        for k in range(a.shape[1]):
            m, sd = a[:, k].mean(0), a[:, k].std(0)
            if rig != "para":
                print(f"  line {int(m[0])}: shape {m[1]:.4f} ({sd[1]:.4f})  "
                      f"mean_sd {m[4]:+.5f} ({sd[4]:.5f})  pass {m[5]:.0%}")
                continue
            print(f"  line {int(m[0])}: dx {m[1]:+.4f} ({sd[1]:.4f})  dy {m[2]:+.4f} ({sd[2]:.4f})  "
                  f"dr {m[3]:+.4f} ({sd[3]:.4f})  mean_sd {m[4]:+.5f} ({sd[4]:.5f})  pass {m[5]:.0%}")


if __name__ == "__main__":  # pragma: no cover
    import sys
    _main(sys.argv[1:])

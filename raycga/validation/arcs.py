"""What the validator knows of a camera and a line before it looks at the image.

:class:`PixelModel`: every pixel centre's viewing direction, the Jacobian of
the camera's pixel -> direction map, the solid angle per pixel (the map is not
conformal for ``xi != 1``).  :class:`ArcGeometry`: one line's arc coordinates
``(psi, delta)`` on the viewing sphere (``psi`` along the line's great circle,
``delta`` across it), the band's angular half-width and the depth of the line,
and their pixel scales.  Both are used to gate and associate pixels with lines
and to measure in arc coordinates, never as the answer.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["PixelModel", "ArcGeometry", "box2_cdf"]


class ArcGeometry:
    """The analytic arc of one line (a :class:`~raycga.cameras.LineImage`)
    and the band of a cylinder of radius ``radius_world`` around it."""

    def __init__(self, cam, li, radius_world):
        self.cam = cam
        self.li = li
        a, b = li.p0_local, li.p1_local
        m = b - a
        self.mhat = m / np.linalg.norm(m)
        self.dline = np.linalg.norm(np.cross(a, self.mhat))     # focus-line distance
        self.rho = radius_world * cam.local_scale
        self.n, self.ea, self.eb = li.n, li.e_a, li.e_b

    def coords(self, U):
        """(psi, delta) of unit directions U in the arc's frame."""
        psi = np.arctan2(U @ self.eb, U @ self.ea)
        delta = np.arcsin(np.clip(U @ self.n, -1.0, 1.0))
        return psi, delta

    def depth(self, psi):
        """Distance from the focus to the line point seen along g(psi)."""
        g = self.li.directions(psi)
        return self.dline / np.linalg.norm(np.cross(g, self.mhat), axis=-1)

    def half_width(self, psi):
        """Angular half-width of the band at arc parameter psi."""
        return np.arcsin(np.clip(self.rho / self.depth(psi), 0.0, 1.0))

    def direction(self, psi, delta):
        """Unit direction at arc coordinates ``(psi, delta)``."""
        return (np.cos(delta)[..., None] * self.li.directions(psi)
                + np.sin(delta)[..., None] * self.n)

    def pixel(self, psi, delta):
        """Pixels and unit directions at arc coordinates ``(psi, delta)``."""
        u = self.direction(psi, delta)
        return self.cam.direction_to_pixel(u), u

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

    def px_per_rad_along(self, psi, delta=None):
        """Pixels per radian of ``psi`` along the arc, ``|d px / d psi|``."""
        jp, _ = self._jac(psi, delta)
        return np.hypot(jp[..., 0], jp[..., 1])

    def px_per_rad_across(self, psi, delta=None):
        """Pixels per radian of ``delta`` across the arc, ``1 / |grad delta|``."""
        jp, jd = self._jac(psi, delta)
        det = np.abs(jp[..., 0] * jd[..., 1] - jp[..., 1] * jd[..., 0])
        return det / np.hypot(jp[..., 0], jp[..., 1])

    def needs_trim(self, psi_e, sgn, eps=1e-6):
        """True if a visible-arc end at ``psi_e`` is a segment end or a place
        where the line passes behind the mirror (not the rim or the border)."""
        pb = psi_e + sgn * eps
        if pb <= 0.0 or pb >= self.li.psi_end:
            return True
        pxb, ub = self.pixel(np.array([pb]), np.array([0.0]))
        return bool(self.cam.in_image(pxb)[0] and self.cam.in_view_direction(ub)[0])


class PixelModel:
    """Per-pixel quantities of a :class:`~raycga.cameras.UnifiedCamera` at the
    pixel centres ``PX`` (N, 2): directions ``U``, the Jacobian ``JU`` of the
    pixel -> direction map, the solid angle per pixel ``SA`` and the smallest
    pixels-per-radian ``min_px_per_rad``; the gradients of a line's arc
    coordinates ``(psi, delta)`` in pixels follow from them."""

    def __init__(self, cam, PX):
        self.cam, self.PX = cam, PX
        self.U = cam.pixel_to_direction(PX)
        self.JU = cam.direction_jacobian(PX)
        self.SA = cam.solid_angle(PX)
        self.min_px_per_rad = float(np.nanmin(cam.scale_at_pixel(PX)))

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
        """(px / rad along psi, px / rad across) at pixels ``pix``."""
        gp, gd = self._grads(pix, g)
        return 1.0 / np.hypot(gp[:, 0], gp[:, 1]), 1.0 / np.hypot(gd[:, 0], gd[:, 1])

    def weight(self, x, pix):
        """``x`` times the pixels' solid angle."""
        return x * self.SA[pix]

    def footprint(self, pix, g):
        """Extents of the pixel squares in ``psi`` and ``delta``: ``(|d/du|, |d/dv|)`` each."""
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
        """The line (less two radii) lies in front of the mirror."""
        return self.cam.depth_ok(ub, g.depth(ps), margin=2.0 * g.rho)


def box2_cdf(s, a, b):
    """CDF at ``s`` of ``X + Y``, ``X ~ U(-a/2, a/2)``, ``Y ~ U(-b/2, b/2)`` (trapezoid):
    the share of a pixel square (extents ``a``, ``b`` along a direction) below ``s``.

    >>> float(box2_cdf(0.0, 1.0, 1.0)), float(box2_cdf(0.5, 1.0, 0.5))
    (0.5, 0.9375)
    """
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

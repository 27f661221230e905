"""A camera and a conic mirror ray traced in numpy: the model of every rig,
central or not, and the independent reference for the unified model.

Camera rays are intersected with the mirror's quadric ``|p| = ell + alpha
p_z`` in implicit form (its own stable quadratic, not the plugins' conic
transform) and reflected about the mirror's normal.  Renders of a
:class:`TracedRig` (:func:`raycga.validation.reference.render_reference`) test
the unified model and the validator independently; the non-central rigs (a
displaced camera, a spherical mirror, an orthographic camera with ``alpha !=
1``) have no other model.
"""
from __future__ import annotations

import numpy as np

from ..geometry.frames import MirrorFrame, local_from
from ..geometry.mirror import conic_normal, reflect, second_focus

__all__ = ["TracedRig"]


class TracedRig(MirrorFrame):
    """A pinhole or orthographic camera and a conic mirror, ray traced in numpy.

    The mirror is the sheet around the focus ``F1`` (local origin) of the
    quadric ``|p| = ell + alpha p_z`` (§4: ``alpha = 0`` sphere of radius
    ``ell`` about ``F1``, ``< 1`` ellipsoid, ``1`` paraboloid, ``> 1``
    hyperboloid), cut to the patch of mirror points whose direction from
    ``F1`` has ``theta in [theta_min, theta_max]`` (degrees from ``+z``).
    The camera looks along local ``+z`` (``look = +1``, camera frame
    ``(x, y, z)``: column ``u`` along ``+x``, row ``v`` along ``+y``) or along
    ``-z`` (``look = -1``, camera frame ``(x, -y, -z)``).  Camera rays are
    intersected with the quadric (first hit on the sheet, stable quadratic
    roots) and reflected about the normal ``p / |p| - alpha e_z``; a first hit
    outside the patch (or no hit) is masked, and so is a reflected ray that
    meets the patch again (as the ``catadioptric`` sensor does).  Nothing here uses the unified
    model, so it serves as ground truth for it; displaced cameras and spheres
    (non-central rigs) render as well.

    Parameters
    ----------
    eccentricity, semi_latus_rectum : float
        Eccentricity (``>= 0``) and semi-latus rectum (``> 0``).
    resolution : (int, int)
    f, fov : float, optional
        Pinhole focal length (pixels) or full horizontal field of view
        (degrees).  Give one of ``f``, ``fov`` and ``width``.
    width : float, optional
        Orthographic camera: image width in local units.
    principal_point : (float, float), optional
        Default: image centre.
    camera_position : array_like (3,), optional
        Pinhole position (local); default the second focus
        ``(0, 0, 2 alpha ell / (1 - alpha**2))`` (required for ``alpha = 0``).
    look : {+1, -1}, optional
        Default ``+1`` for ``alpha >= 1``, ``-1`` for ``alpha < 1``.
    K, R_cam : array_like (3, 3), optional
        A general pinhole instead: intrinsics ``K`` (continuous pixels; then
        give neither ``f`` nor ``fov``) and the rotation ``R_cam`` from the
        local frame to its camera frame (rows: camera axes; default from ``look``).
    theta_min, theta_max : float
    world_from_local : array_like (4, 4), optional

    Examples
    --------
    >>> rig = TracedRig(1.6, 1.0, (64, 64), f=120.0, theta_min=60.0)
    >>> o, d, ok = rig.local_rays(np.array([[40.0, 30.0]]))
    >>> bool(ok[0]), bool(np.allclose(np.cross(o[0], d[0]), 0.0, atol=1e-12))  # through F1
    (True, True)
    """

    def __init__(self, eccentricity, semi_latus_rectum, resolution, *, f=None, fov=None,
                 width=None, principal_point=None, camera_position=None, look=None, K=None,
                 R_cam=None, theta_min=0.0, theta_max=180.0, world_from_local=None):
        self.alpha, self.ell = float(eccentricity), float(semi_latus_rectum)
        if not (self.alpha >= 0 and self.ell > 0):
            raise ValueError("need eccentricity >= 0 and semi_latus_rectum > 0")
        W, H = int(resolution[0]), int(resolution[1])
        self.resolution = (W, H)
        if sum(x is not None for x in (f, fov, width, K)) != 1:
            raise ValueError("give exactly one of f, fov, K (pinhole) and width (orthographic)")
        self.orthographic = width is not None
        self.c = (np.array([W / 2.0, H / 2.0]) if principal_point is None
                  else np.asarray(principal_point, dtype=np.float64))
        if self.orthographic:
            self.s = W / float(width)
        elif K is None:
            f = float(f) if f is not None else W / 2.0 / np.tan(np.radians(fov) / 2.0)
            K = [[f, 0.0, self.c[0]], [0.0, f, self.c[1]], [0.0, 0.0, 1.0]]
        self.K = None if K is None else np.asarray(K, dtype=np.float64)
        self.look = (1 if self.alpha >= 1.0 else -1) if look is None else int(look)
        if self.look not in (1, -1):
            raise ValueError("look must be +1 or -1")
        if camera_position is None and not self.orthographic:
            z2 = second_focus(self.alpha, self.ell)
            if not np.isfinite(z2) or self.alpha == 0.0:
                raise ValueError("give camera_position (no finite second focus)")
            camera_position = [0.0, 0.0, z2]
        self.camera_position = (None if camera_position is None
                                else np.asarray(camera_position, dtype=np.float64))
        self.theta_min, self.theta_max = float(theta_min), float(theta_max)
        self.local_from_world = local_from(world_from_local)
        self._init_frame()
        # camera frame -> local (columns: camera axes in local coordinates)
        self._C = (np.diag([1.0, float(self.look), float(self.look)]) if R_cam is None
                   else np.asarray(R_cam, dtype=np.float64).T)

    def camera_rays(self, px):
        """Camera rays (local origin, unit direction) of continuous pixels."""
        px = np.asarray(px, dtype=np.float64)
        q = px - self.c
        if self.orthographic:
            o = np.stack([q[..., 0] / self.s, q[..., 1] / self.s, np.zeros(q.shape[:-1])], axis=-1)
            o = o @ self._C.T
            d = np.broadcast_to(self._C[:, 2], o.shape).copy()
            return o, d
        h = np.concatenate([px, np.ones(px.shape[:-1] + (1,))], axis=-1)
        dc = h @ np.linalg.inv(self.K).T
        d = dc @ self._C.T
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return np.broadcast_to(self.camera_position, d.shape).copy(), d

    def pinhole_pixel(self, p_local):
        """Pixel at which the camera sees local point(s) (no mirror involved)."""
        p = np.asarray(p_local, dtype=np.float64)
        if self.orthographic:
            q = p @ self._C
            return q[..., :2] * self.s + self.c
        q = (p - self.camera_position) @ self._C          # camera frame
        h = (q / q[..., 2:3]) @ self.K.T
        return h[..., :2]

    def _hits(self, o, d, tmin):
        """First and second roots (``t > tmin``) of rays with the sheet, with validity."""
        a, ell = self.alpha, self.ell
        k = 1.0 - a * a
        A = d[..., 0] ** 2 + d[..., 1] ** 2 + k * d[..., 2] ** 2
        B = o[..., 0] * d[..., 0] + o[..., 1] * d[..., 1] + k * o[..., 2] * d[..., 2] - a * ell * d[..., 2]
        C = o[..., 0] ** 2 + o[..., 1] ** 2 + k * o[..., 2] ** 2 - 2 * a * ell * o[..., 2] - ell * ell
        disc = B * B - A * C
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0.0))
        qq = -(B + np.copysign(sq, B))
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = np.where(A != 0, qq / A, np.inf)
            t2 = np.where(qq != 0, C / qq, np.inf)
        lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)

        def on_sheet(t):
            p = o + np.where(np.isfinite(t), t, 0.0)[..., None] * d
            return p, ok & np.isfinite(t) & (t > tmin) & (ell + a * p[..., 2] > 0)

        return on_sheet(lo), on_sheet(hi)

    def trace(self, px):
        """Mirror hit ``p`` (local), reflected unit direction and mask for pixels."""
        o, d = self.camera_rays(px)
        a = self.alpha
        tmin = -np.inf if self.orthographic else 1e-12 * max(1.0, float(np.abs(o).max()))
        (p_lo, s_lo), (p_hi, s_hi) = self._hits(o, d, tmin)
        p = np.where(s_lo[..., None], p_lo, p_hi)
        hit = s_lo | s_hi
        r = np.linalg.norm(p, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            nrm = conic_normal(p / r[..., None], a)
        refl = reflect(d, nrm)
        mask = hit & self.in_patch(p)
        # a reflected ray that meets the patch again is blocked by it
        eps = 1e-9 * max(self.ell, float(np.nanmax(np.abs(np.where(hit[..., None], p, 0.0)),
                                                    initial=0.0)))
        (q1, h1), (q2, h2) = self._hits(np.where(hit[..., None], p, 0.0), refl, eps)
        mask &= ~((h1 & self.in_patch(q1)) | (h2 & self.in_patch(q2)))
        p = np.where(hit[..., None], p, np.nan)
        refl = np.where(hit[..., None], refl, np.nan)
        return p, refl, mask

    def local_rays(self, px):
        """``(origin, direction, mask)`` of the reflected rays (local frame)."""
        p, d, mask = self.trace(px)
        ok = mask & np.all(np.isfinite(d), axis=-1)
        return (np.where(ok[..., None], p, 0.0),
                np.where(ok[..., None], d, np.array([0.0, 0.0, 1.0])), ok)

    def ray_footprint(self, px, h=0.5):
        """Per-pixel spread of the reflected rays for the renderer's candidate test.

        Returns ``(fo, fd)``: bounds on how far the ray origin (local units)
        and direction (radians) move per pixel, from differences over the
        pixel (``h`` px each way, times ``sqrt 2``).  ``-inf`` where the centre
        and all four corners of the pixel miss the mirror (the pixel is black),
        ``nan`` where the difference is unavailable near the rim (the
        renderer then supersamples the pixel).
        """
        px = np.asarray(px, dtype=np.float64)
        p0, d0, m0 = self.trace(px)
        fo = np.zeros(px.shape[:-1])
        fd = np.zeros(px.shape[:-1])
        for e in (np.array([h, 0.0]), np.array([0.0, h])):
            pa, da, ma = self.trace(px + e)
            pb, db, mb = self.trace(px - e)
            dpo = np.linalg.norm(pa - pb, axis=-1) / (2 * h)
            dpd = np.linalg.norm(da - db, axis=-1) / (2 * h)
            fo = np.maximum(fo, np.where(ma & mb, dpo, np.nan))
            fd = np.maximum(fd, np.where(ma & mb, dpd, np.nan))
        anyhit = m0.copy()
        for e in ([h, h], [h, -h], [-h, h], [-h, -h]):
            anyhit |= self.trace(px + np.array(e))[2]
        fo = np.where(anyhit, np.sqrt(2.0) * fo, -np.inf)
        fd = np.where(anyhit, np.sqrt(2.0) * fd, 0.0)
        return fo, fd

    def in_patch(self, u):
        """True where direction(s) or point(s) ``u`` have ``theta`` in the mirror patch."""
        t = self.theta_of_direction(u)
        return (t >= self.theta_min) & (t <= self.theta_max)

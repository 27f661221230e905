"""Independent analytic (float64 numpy) renderer of catadioptric line scenes.

The scene is a set of finite, open (uncapped), emissive cylinders
``(p0, p1, radius, radiance)`` in world coordinates, seen through a camera:

- a :class:`~raycga.catadioptric.ParaCatadioptricCamera` (each sample's camera
  ray is reflected exactly by the paraboloid, closed form, see
  :mod:`raycga.catadioptric`);
- a :class:`~raycga.omnidir.UnifiedCamera` (the viewing ray of each sample
  through the model's exact inverse, starting on the mirror);
- a :class:`TracedRig`: a pinhole or orthographic camera and a conic mirror of
  any eccentricity, traced and reflected in numpy without the unified model
  (central or not: the camera may be displaced, the mirror a sphere).  Renders
  of a :class:`TracedRig` test the unified model and the validator independently.

Each pixel is supersampled on a regular (or jittered) ``n x n`` stratified
grid with a box filter, and each sample's viewing ray is intersected with every
cylinder.  The nearest hit wins; hitting the outer (front-facing) side of a
cylinder returns its radiance, hitting the inside through an open end returns
0 (one-sided area emitter, as Mitsuba's ``area`` emitter).  Rays outside the
mirror patch return 0, as does the background.

By default the renderer is *adaptive*: a cheap conservative test at the pixel
centres (distance from the viewing ray to each segment against the cylinder
radius plus 1.5 pixel footprints) selects the pixels that may be touched;
only those are supersampled, all others are exactly 0.  ``adaptive=False``
supersamples every pixel (slow, for checks).
"""

from __future__ import annotations

import numpy as np

from raycga.catadioptric import MirrorFrame

__all__ = ["Cylinder", "render_reference", "ray_cylinder_radiance", "TracedRig"]


def Cylinder(p0, p1, radius, radiance=1.0):
    """Convenience constructor: a cylinder tuple ``(p0, p1, radius, radiance)``.

    Examples
    --------
    >>> Cylinder([0, 0, 0], [1, 0, 0], 0.01)
    (array([0., 0., 0.]), array([1., 0., 0.]), 0.01, 1.0)
    """
    return (np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64),
            float(radius), float(radiance))


def _norm_cyl(c):
    if isinstance(c, dict):
        return Cylinder(c["p0"], c["p1"], c["radius"], c.get("radiance", 1.0))
    c = tuple(c)
    return Cylinder(*c) if len(c) == 4 else Cylinder(c[0], c[1], c[2], 1.0)


def ray_cylinder_radiance(o, d, cylinders, eps=1e-9):
    """Radiance along rays ``o + s d`` (``s > eps``), nearest-hit over cylinders.

    Parameters
    ----------
    o, d : ndarray, shape (N, 3)
        Ray origins and unit directions (same frame as the cylinders).
    cylinders : sequence of (p0, p1, radius, radiance)

    Returns
    -------
    ndarray, shape (N,)

    Examples
    --------
    >>> o = np.array([[0.0, -5.0, 0.5], [0.0, -5.0, 2.0]])
    >>> d = np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    >>> ray_cylinder_radiance(o, d, [([0, 0, 0], [0, 0, 1], 0.1, 3.0)])
    array([3., 0.])
    """
    o = np.asarray(o, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    N = o.shape[0]
    best = np.full(N, np.inf)
    val = np.zeros(N)
    for c in cylinders:
        p0, p1, rad, L = _norm_cyl(c)
        axis = p1 - p0
        length = np.linalg.norm(axis)
        e = axis / length
        w = o - p0
        de = d @ e
        we = w @ e
        dp = d - de[:, None] * e
        wp = w - we[:, None] * e
        A = np.einsum("ij,ij->i", dp, dp)
        B = np.einsum("ij,ij->i", wp, dp)          # half of b
        C = np.einsum("ij,ij->i", wp, wp) - rad * rad
        disc = B * B - A * C
        hitq = (disc >= 0) & (A > 0)
        sq = np.sqrt(np.where(hitq, disc, 0.0))
        # numerically stable roots of A s^2 + 2 B s + C = 0
        qq = -(B + np.copysign(sq, B))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(qq != 0, qq / A, 0.0)
            r2 = np.where(qq != 0, C / qq, 0.0)
        s_near = np.minimum(r1, r2)
        s_far = np.maximum(r1, r2)
        t_near = we + s_near * de
        t_far = we + s_far * de
        ok_near = hitq & (s_near > eps) & (t_near >= 0) & (t_near <= length)
        ok_far = hitq & (s_far > eps) & (t_far >= 0) & (t_far <= length)
        # first valid intersection; the near root is the outer (front) face
        s_hit = np.where(ok_near, s_near, np.where(ok_far, s_far, np.inf))
        v_hit = np.where(ok_near, L, 0.0)
        closer = s_hit < best
        best = np.where(closer, s_hit, best)
        val = np.where(closer, v_hit, val)
    return val


def _segment_ray_distance(o, d, p0, p1):
    """Exact distance between rays ``o + s d`` (``s >= 0``, unit ``d``) and a segment.

    The minimum of the convex distance function is either the interior
    stationary point or lies on the boundary (``s = 0`` or a segment end);
    all candidates are evaluated.  Returns ``(distance, s_closest)``.
    """
    u = p1 - p0
    c = u @ u
    w0 = o - p0
    b = d @ u
    dd = np.einsum("ij,ij->i", d, w0)
    e = w0 @ u
    cands = []
    # interior stationary point of |w0 + s d - tau u|^2 (tau in [0, 1], s >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = (e - b * dd) / (c - b * b)
        s_i = tau * b - dd
    ok = np.isfinite(tau) & (tau >= 0) & (tau <= 1) & (s_i >= 0)
    di = np.linalg.norm(w0 + s_i[:, None] * d - tau[:, None] * u, axis=-1)
    cands.append((np.where(ok, di, np.inf), np.where(ok, s_i, 0.0)))
    # ray vs end points
    for P in (p0, p1):
        wp = o - P
        sp = np.maximum(-np.einsum("ij,ij->i", d, wp), 0.0)
        cands.append((np.linalg.norm(wp + sp[:, None] * d, axis=-1), sp))
    # ray origin vs segment (s = 0)
    tau0 = np.clip(e / c, 0.0, 1.0)
    cands.append((np.linalg.norm(w0 - tau0[:, None] * u, axis=-1), np.zeros(o.shape[0])))
    dist = np.stack([x[0] for x in cands])
    ss = np.stack([x[1] for x in cands])
    k = np.argmin(dist, axis=0)
    j = np.arange(o.shape[0])
    return dist[k, j], ss[k, j]


def render_reference(camera, cylinders, spp=4, *, jitter=False,
                     seed=0, adaptive=True, chunk=1 << 18, dtype=np.float64):
    """Render the radiance image of emissive cylinders seen by ``camera``.

    Parameters
    ----------
    camera : ParaCatadioptricCamera, UnifiedCamera or TracedRig
    cylinders : sequence of (p0, p1, radius[, radiance]) or dicts
        World-space segments.  ``radiance`` defaults to 1.
    spp : int
        Samples per pixel *per axis* (``spp x spp`` stratified samples).
    jitter : bool
        Jitter inside the strata (seeded by ``seed``); default is the strata
        centres (deterministic).
    adaptive : bool
        Only supersample pixels that may be touched by a cylinder (exact:
        the skipped pixels are provably 0 up to a 1.5-pixel safety margin).
    chunk : int
        Rays per vectorised batch (bounds memory).
    dtype : numpy dtype
        Output dtype (float64 or float32).

    Returns
    -------
    ndarray, shape (H, W)
        Box-filtered radiance.

    Examples
    --------
    >>> from raycga.catadioptric import ParaCatadioptricCamera
    >>> cam = ParaCatadioptricCamera.centered(1.0, 30.0, 170.0, (64, 64))
    >>> scene = [([-3, 0.5, -1], [3, 0.5, -1], 0.15, 2.0)]
    >>> img = render_reference(cam, scene, spp=4)
    >>> img.shape, float(img.max())
    ((64, 64), 1.875)
    >>> full = render_reference(cam, scene, spp=4, adaptive=False)
    >>> bool(np.array_equal(img, full))
    True
    """
    cyls = [_norm_cyl(c) for c in cylinders]
    W, H = camera.resolution
    n = int(spp)
    out = np.zeros(H * W, dtype=np.float64)
    if not cyls:
        return out.reshape(H, W).astype(dtype)
    # cylinders in the local frame (radius scaled by the uniform scale)
    ls = camera._local_scale
    cl = [(camera.world_to_local(p0), camera.world_to_local(p1), r * ls, L) for p0, p1, r, L in cyls]

    rows, cols = np.divmod(np.arange(H * W), W)
    if adaptive:
        cand = np.zeros(H * W, dtype=bool)
        for s0 in range(0, H * W, chunk):
            sl = slice(s0, min(s0 + chunk, H * W))
            pc = np.stack([cols[sl] + 0.5, rows[sl] + 0.5], axis=-1)
            o, dvec, _ = camera.local_rays(pc)
            fp = getattr(camera, "ray_footprint", None)
            if fp is None:
                lam = camera.scale_at_pixel(pc)          # px per radian
            else:
                fo, fd = fp(pc)                          # non-central: per-pixel spread
            c = np.zeros(pc.shape[0], dtype=bool)
            for p0, p1, r, _ in cl:
                dist, s = _segment_ray_distance(o, dvec, p0, p1)
                if fp is None:
                    # rays through the focus: the distance from the focus to
                    # the closest point bounds the angular -> metric
                    # conversion of a pixel footprint
                    reach = np.linalg.norm(o + s[:, None] * dvec, axis=-1)
                    c |= dist <= r + 1.5 * reach / lam + 1e-12
                else:
                    with np.errstate(invalid="ignore"):
                        c |= ~(dist > r + 1.5 * (fo + s * fd) + 1e-12)   # nan -> candidate
            cand[sl] = c
        idx = np.flatnonzero(cand)
    else:
        idx = np.arange(H * W)

    rng = np.random.default_rng(seed)
    offs = (np.arange(n) + 0.5) / n
    su, sv = np.meshgrid(offs, offs)
    su, sv = su.ravel(), sv.ravel()
    ns = n * n
    per = max(1, chunk // ns)
    for s0 in range(0, idx.size, per):
        ii = idx[s0:s0 + per]
        if jitter:
            ju = (np.floor(su * n)[None, :] + rng.random((ii.size, ns))) / n
            jv = (np.floor(sv * n)[None, :] + rng.random((ii.size, ns))) / n
        else:
            ju = np.broadcast_to(su, (ii.size, ns))
            jv = np.broadcast_to(sv, (ii.size, ns))
        pu = (cols[ii][:, None] + ju).ravel()
        pv = (rows[ii][:, None] + jv).ravel()
        o, dvec, inm = camera.local_rays(np.stack([pu, pv], axis=-1))
        v = ray_cylinder_radiance(o, dvec, cl)
        v = np.where(inm, v, 0.0)
        out[ii] = v.reshape(ii.size, ns).mean(axis=1)
    return out.reshape(H, W).astype(dtype)


# ----------------------------------------------------------------------------
# a camera + conic mirror traced in numpy (independent of the unified model)
# ----------------------------------------------------------------------------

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
    alpha, ell : float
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
    to_world : array_like (4, 4), optional

    Examples
    --------
    >>> rig = TracedRig(1.6, 1.0, (64, 64), f=120.0, theta_min=60.0)
    >>> o, d, ok = rig.local_rays(np.array([[40.0, 30.0]]))
    >>> bool(ok[0]), bool(np.allclose(np.cross(o[0], d[0]), 0.0, atol=1e-12))  # through F1
    (True, True)
    """

    def __init__(self, alpha, ell, resolution, *, f=None, fov=None, width=None,
                 principal_point=None, camera_position=None, look=None, K=None, R_cam=None,
                 theta_min=0.0, theta_max=180.0, to_world=None):
        from raycga.omnidir import _to_local, second_focus

        self.alpha, self.ell = float(alpha), float(ell)
        if not (self.alpha >= 0 and self.ell > 0):
            raise ValueError("need alpha >= 0 and ell > 0")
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
        self.to_local = _to_local(to_world)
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
            nrm = p / r[..., None] - a * np.array([0.0, 0.0, 1.0])
            nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        refl = d - 2.0 * np.sum(d * nrm, axis=-1, keepdims=True) * nrm
        mask = hit & self.in_mirror_direction(p)
        # a reflected ray that meets the patch again is blocked by it
        eps = 1e-9 * max(self.ell, float(np.nanmax(np.abs(np.where(hit[..., None], p, 0.0)),
                                                    initial=0.0)))
        (q1, h1), (q2, h2) = self._hits(np.where(hit[..., None], p, 0.0), refl, eps)
        mask &= ~((h1 & self.in_mirror_direction(q1)) | (h2 & self.in_mirror_direction(q2)))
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

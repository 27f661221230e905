"""Independent analytic (float64 numpy) renderer of catadioptric line scenes.

The scene is a set of finite, open (uncapped), emissive cylinders
``(p0, p1, radius, radiance)`` in world coordinates, seen through a camera:

- a :class:`~raycga.cameras.UnifiedCamera` (the viewing ray of each sample
  through the model's exact inverse, starting on the mirror; the
  para-catadioptric rig is its ``xi = 1`` member);
- a :class:`~raycga.cameras.TracedRig`: a pinhole or orthographic camera and a conic mirror of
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


__all__ = ["Cylinder", "render_reference", "ray_cylinder_radiance"]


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
    camera : UnifiedCamera or TracedRig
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
    >>> from raycga.cameras import UnifiedCamera
    >>> cam = UnifiedCamera.para(1.0, 2.0 / np.tan(np.radians(15.0)), (64, 64), 30.0, 170.0)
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
    ls = camera.local_scale
    cl = [(camera.points_to_local(p0), camera.points_to_local(p1), r * ls, L) for p0, p1, r, L in cyls]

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



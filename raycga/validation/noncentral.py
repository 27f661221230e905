"""Line images of the non-central rigs: the curve of a line's projected points.

A rig without a single viewpoint (a camera displaced from the mirror's second
focus, a spherical mirror, an orthographic camera with ``alpha != 1``) has no
analytic line images; the image of a line is the curve of its points'
projections (:func:`raycga.cameras.project`: the exact reflection points).
This module validates a rendered image of such a rig against those curves,
with the same instrument as the central rigs' (:mod:`raycga.validation.forward`):

1. **gate**: for every pixel the rig's own ray (:meth:`TracedRig.local_rays`)
   and its signed distance ``G`` from the line's axis (F1); a line's gate is
   ``|G| <= rho`` plus a margin in pixels (``|grad G|`` from the image grid),
   where the axis lies ahead along the ray;
2. **predict**: the line's points seen along ``psi`` (the arc parameter of
   :class:`~raycga.cameras.LineImage`) projected exactly; the visible runs of
   that curve, trimmed at their ends, cut into bins of ``bin_px`` along the
   curve; a bin is dropped where its pixels touch another line's gate, the
   mirror's rim (a pixel or its neighbours without a ray) or the border;
3. **detect** and **background** as for the central rigs;
4. **fit**: the forward model with the curve's displacement a Legendre
   polynomial (degree 3) along the arc;
5. **verdict**: the displacement over the arc gives the mean signed distance
   from the projected curve (positive away from the image centre) and the
   shape error (the largest distance between the fitted and the projected
   curve), each judged against its tolerance plus ``se_factor`` standard
   errors (:func:`~raycga.validation.verdicts.judge`).
"""
from __future__ import annotations

import numpy as np
from skimage.morphology import dilation, disk

from ..cameras import project
from .fits import band_threshold, fit_background
from .forward import ArcBasis, Band, axis_coordinates, fit_band, line_frame
from .records import ConicFit, LineResult
from .verdicts import judge_all

__all__ = ["validate_traced_line_images"]

_N_ARC = 768          # samples of the projected curve per line


def _coarse(o, d, ok, a, b, W, H):
    """``G``, ``|grad G|`` (px, from the grid), ``psi`` and ``ahead`` at every pixel."""
    m, _, e_a, e_b = line_frame(a, b)
    G, psi, ahead = axis_coordinates(o, d, a, m, e_a, e_b)
    G = np.where(ok, G, np.nan)
    gy, gx = np.gradient(G.reshape(H, W))
    return G, np.hypot(gx, gy).ravel(), psi, ahead


def _dilate(mask, W, H):
    return dilation(mask.reshape(H, W), disk(2)).ravel()


def validate_traced_line_images(img, rig, lines, tol, opt):
    """Validate the line images of a non-central :class:`~raycga.cameras.TracedRig`.

    ``img`` (H, W) float64, ``lines`` ``(p0, p1, radius)`` in world
    coordinates, ``tol`` and ``opt`` as for
    :func:`~raycga.validation.pipeline.validate_line_images`.  Returns one
    :class:`~raycga.validation.records.LineResult` per line (``model =
    'traced'``).
    """
    H, W = img.shape
    VAL = img.ravel()
    vv, uu = np.mgrid[0:H, 0:W]
    PX = np.stack([uu.ravel() + 0.5, vv.ravel() + 0.5], axis=-1)
    o, d, ok = rig.local_rays(PX)
    ok = ok & np.all(np.isfinite(d), axis=-1)
    loc = [(rig.points_to_local(np.asarray(p0, float)), rig.points_to_local(np.asarray(p1, float)),
            float(r) * rig.local_scale) for p0, p1, r in lines]
    coarse = [_coarse(o, d, ok, a, b, W, H) for a, b, _ in loc]

    def gate(k, margin_px):
        G, gn, psi, ahead = coarse[k]
        with np.errstate(invalid="ignore"):
            return ok & ahead & np.isfinite(gn) & (np.abs(G) <= loc[k][2] + margin_px * gn)

    others = [gate(k, opt.gate_margin_px + opt.crossing_margin_px) for k in range(len(loc))]
    out = []
    for k, (a, b, rho) in enumerate(loc):
        try:
            out.append(_one(k, a, b, rho, rig, PX, VAL, ok, W, H, coarse[k], gate, others, tol,
                            opt))
        except _Stop as stop:
            out.append(stop.result)
    return out


class _Stop(Exception):
    def __init__(self, result):
        self.result = result


def _one(k, a, b, rho, rig, PX, VAL, ok, W, H, coarse, gate, others, tol, opt):
    base = dict(index=k, model="traced", conic=ConicFit(kind="projected"))
    G, gn, psi_px, ahead = coarse
    m, _, e_a, e_b = line_frame(a, b)
    psi_end = float(np.arctan2(b @ e_b, b @ e_a))
    # predict: the projected curve of the line's points along psi
    psi = np.linspace(0.0, psi_end, _N_ARC)
    g = np.cos(psi)[:, None] * e_a + np.sin(psi)[:, None] * e_b
    X = (np.linalg.norm(np.cross(a, m)) / np.linalg.norm(np.cross(g, m), axis=-1))[:, None] * g
    pr = project(rig, rig.points_to_world(X))
    px = pr.pixels[:, 0]
    vis = pr.visible[:, 0] & np.all(np.isfinite(px), axis=-1)
    if np.count_nonzero(vis) < 2:
        raise _Stop(LineResult(status="skipped", reason="no visible arc", **base))
    seg = np.hypot(*np.diff(px, axis=0).T)
    both = vis[1:] & vis[:-1]
    px_per_rad = float(np.median(seg[both] / np.diff(psi)[both]))
    inner = gate(k, 0.0)
    hpx = float(np.median(rho / gn[inner & np.isfinite(gn)])) if inner.any() else 0.5
    trim = (opt.end_trim_px if opt.end_trim_px is not None
            else 6 * hpx + opt.gate_margin_px + opt.bin_px) / px_per_rad
    dpsi = opt.bin_px / px_per_rad
    edges = np.flatnonzero(np.diff(np.r_[0, vis.astype(int), 0]))
    lo_bins = []
    for i, j in zip(edges[::2], edges[1::2]):
        lo, hi = psi[i] + trim, psi[j - 1] - trim
        nb = int((hi - lo) // dpsi)
        lo_bins += [lo + dpsi * q for q in range(max(nb, 0))]
    if not lo_bins:
        raise _Stop(LineResult(status="skipped", reason="visible arc too short after trimming",
                               band_halfwidth_px=hpx, **base))
    lo_b = np.array(lo_bins)
    nbins = lo_b.size

    def bin_of(ps):
        q = np.searchsorted(lo_b, ps, side="right") - 1
        inside = (q >= 0) & (ps < lo_b[np.maximum(q, 0)] + dpsi)
        return np.where(inside, q, -1)

    # the gate, its pixels' bins; bins touching other gates, the rim or the border dropped
    gmask = gate(k, opt.gate_margin_px)
    idx = np.flatnonzero(gmask)
    kb = bin_of(psi_px[idx])
    near_all = np.flatnonzero(gate(k, opt.gate_margin_px + 1.5) | (_dilate(gmask, W, H) & ~ok))
    kb_near = bin_of(psi_px[near_all])
    bad = ~ok[near_all]
    cols, rows = near_all % W, near_all // W
    bad |= (cols < 1) | (cols > W - 2) | (rows < 1) | (rows > H - 2)
    for j, og in enumerate(others):
        if j != k:
            bad |= og[near_all]
    usable = np.ones(nbins, dtype=bool)
    usable[kb_near[bad & (kb_near >= 0)]] = False
    if np.count_nonzero(usable) < opt.min_points:
        raise _Stop(LineResult(status="skipped",
                               reason=f"only {int(usable.sum())} usable arc bins "
                                      "(crossings/rim/ends)", band_halfwidth_px=hpx, **base))
    sel = (kb >= 0) & usable[np.maximum(kb, 0)]
    idx, kb = idx[sel], kb[sel]
    vals = VAL[idx]
    # detect
    det = vals > band_threshold(vals)
    has = np.bincount(kb[det], minlength=nbins) > 0
    coverage = float(has[usable].mean())
    base.update(coverage=coverage, band_halfwidth_px=hpx)
    if coverage < opt.min_coverage:
        raise _Stop(LineResult(status="fail", reason=f"line not found (band detected in "
                                                     f"{coverage:.0%} of the arc)", **base))
    # background: a ring outside the detected band on both sides, per bin
    detected = np.zeros(W * H, dtype=bool)
    detected[idx[det]] = True
    ring = gate(k, opt.gate_margin_px + opt.bg_width_px) & ~_dilate(detected, W, H)
    for j, og in enumerate(others):
        if j != k:
            ring &= ~og
    ridx = np.flatnonzero(ring)
    rkb = bin_of(psi_px[ridx])
    keep = (rkb >= 0) & usable[np.maximum(rkb, 0)]
    ridx, rkb = ridx[keep], rkb[keep]
    coef, bg_ok = fit_background(rkb, G[ridx] / gn[ridx], VAL[ridx], nbins,
                                 order=1 if opt.background == "linear" else 0,
                                 min_side=opt.bg_min_pixels, pool=opt.bg_pool_bins)
    if opt.background == "none":
        coef, bg_ok = np.zeros((nbins, 2)), np.ones(nbins, dtype=bool)
    good = usable & has & bg_ok
    if np.count_nonzero(good) < opt.min_points:
        raise _Stop(LineResult(status="skipped", reason="too few arc bins with the band and a "
                                                        "clean background", **base))
    use = good[kb]
    idx, kb = idx[use], kb[use]
    B = coef[kb, 0] + coef[kb, 1] * G[idx] / gn[idx]
    # fit
    band = Band(rig, a, b, rho, PX[idx])
    fine = band.ok & band.ahead
    band = band.take(fine)
    psi_k = lo_b[good] + 0.5 * dpsi
    basis = ArcBasis(float(psi_k.min()), float(psi_k.max()))
    fit = fit_band(band, VAL[idx][fine], B[fine], basis.phi(band.psi), phi_arc=basis.phi(psi_k),
                   fit_width=hpx >= 0.75, t_range=(basis.lo, basis.hi))
    # verdict: the displacement over the arc's points (along grad G there)
    arc_px = np.column_stack([np.interp(psi_k, psi, px[:, c]) for c in (0, 1)])
    nu = Band(rig, a, b, rho, arc_px).nu
    centre = np.array([0.5 * W, 0.5 * H])
    sign = np.sign(np.einsum("ij,ij->i", nu, arc_px - centre))
    D, msd, msd_se, shape, shape_se = fit.along_arc(basis.phi(psi_k) * sign[:, None])
    mf = opt.max_se_fraction if opt.max_se_fraction is not None else 1.0
    states, fails, notes, parts, bounds = judge_all(
        [("shape", shape, shape_se, tol.shape_px), ("sd", msd, msd_se, tol.mean_signed_px)],
        tol, mf)
    base["conic"].shape_judged = states["shape"] != "unjudged"
    base["conic"].shape_se = shape_se
    judged = any(v != "unjudged" for v in states.values())
    tang = np.diff(arc_px, axis=0)
    ang = np.unwrap(np.arctan2(tang[:, 1], tang[:, 0]))
    return LineResult(status="fail" if fails else ("pass" if judged else "skipped"),
                      reason="; ".join(fails + notes) if judged
                      else "too noisy to judge: " + "; ".join(notes),
                      mean_signed_distance=msd, mean_signed_se=msd_se,
                      rms=float(np.sqrt(np.mean(D ** 2))), fit_rms=fit.rms,
                      arc_deg=float(np.degrees(ang.max() - ang.min())) if ang.size else np.nan,
                      shape_error=shape, verdict=", ".join(parts), shape_bound=bounds["shape"],
                      mean_signed_bound=bounds["sd"], n_points=int(psi_k.size),
                      n_pixels=fit.n_pixels,
                      points=arc_px + (D * sign)[:, None] * nu if opt.keep_points else None,
                      **base)

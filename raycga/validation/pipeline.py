"""Validate the line images of a rendered central catadioptric image: one pipeline
for circles (eq. 16: the para-catadioptric rig) and conics (every other central rig).

For every scene line (segment ``p0 - p1`` rendered as a thin emissive
cylinder of radius ``radius``) the validator runs these stages:

1. **predict** (:meth:`UnifiedCamera.line_image`): the analytic image conic
   and its visible arc, used **only** to gate and associate pixels with lines
   (a band of the predicted width plus a margin) and to drop arc portions near
   other lines' images (crossings), near the segment's ends, the rim and the
   image border (:func:`_bins`);
2. **detect** (:func:`_detect`): the line's emissive band in the gate, from the
   image alone (Otsu threshold, :func:`skimage.filters.threshold_otsu`, or
   the gate's median plus 5 robust sigmas where that is lower, dilated
   by :func:`skimage.morphology.dilation`), which must cover the predicted arc;
3. **background** (:func:`_background`): a robust linear fit, per arc bin, of
   the pixels on both sides of the band, so that each pixel's share of the
   emitter is ``(I - B) / (L - B)``;
4. **locate**: by default (``locator='forward'``, :func:`_forward`) the
   forward model of :mod:`raycga.validation.forward`: every gate pixel in the
   usable bins against background + amplitude x the exact area of the pixel
   inside the band (whose edges are where the pixel's ray passes at the
   cylinder's radius from the line's axis), fitted for the curve's
   displacement (a circle's ``dr, dcx, dcy``; a conic's five coefficients),
   the band's width and the amplitude along the arc, with sandwich standard
   errors; nothing locks to pixel centres.  The older locators
   (:func:`_locate`: ``'median'``, the area median across the band per 2-px
   bin on the viewing sphere, where a cylinder's band is symmetric about the
   line's great circle; ``'centroid'``) give one curve point per bin;
5. **verdict** (:mod:`raycga.validation.verdicts`): with the forward model
   (:func:`~raycga.validation.verdicts.forward_verdict`) the displacement
   over the arc gives the mean signed distance (px; positive on the side of
   the great circle holding the camera's ``-z`` pole, outside the circle for
   ``xi = 1``), its RMS and the shape error (the largest distance between the
   fitted and the analytic curve), and a circle's coefficients its centre and
   radius; each is judged within its tolerance plus ``se_factor`` standard
   errors, and left unjudged where its standard error exceeds
   ``max_se_fraction`` x its tolerance (default 1).  With the older locators
   a circle (:class:`skimage.measure.CircleModel`, then geometric least
   squares) or a general conic (algebraic start, Sampson refinement) is
   fitted to the points and judged against fixed tolerances on arcs of at
   least ``min_arc_deg``.

Rigs without a single viewpoint (a :class:`~raycga.cameras.TracedRig`) are
validated by :mod:`raycga.validation.noncentral`, against the curves of their
lines' exactly projected points.

The result per line is a :class:`~raycga.validation.records.LineResult`;
:mod:`raycga.validation.report` formats and serialises them.

Examples
--------
>>> import numpy as np
>>> from raycga.cameras import UnifiedCamera
>>> from raycga.validation.reference import render_reference
>>> cam = UnifiedCamera.para(1.0, 2.0 / np.tan(np.radians(20.0)), (256, 256), 40.0, 175.0)
>>> lines = [([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3], 0.06)]     # (p0, p1, radius)
>>> img = render_reference(cam, [l + (1.0,) for l in lines], spp=8)
>>> res = validate_line_images(img, cam, lines)
>>> res[0].status, res[0].conic.kind, res[0].n_points > 30
('pass', 'circle', True)
>>> bool(abs(res[0].mean_signed_distance) < 0.005 and res[0].circle.centre_error < 0.02)
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from skimage.morphology import dilation, disk

from ..cameras import TracedRig, UnifiedCamera
from ..geometry.imageconics import conic_curvature_radius, conic_vec
from .arcs import ArcGeometry, PixelModel, box2_cdf
from .fits import band_threshold, fit_background
from .forward import Band, CircleBasis, ConicBasis, fit_band
from .noncentral import validate_traced_line_images
from .records import CircleFit, ConicFit, LineResult, Tolerances
from .verdicts import circle_verdict, conic_verdict, forward_verdict

__all__ = ["validate_line_images", "Options"]


@dataclass(frozen=True)
class Options:
    """The validator's knobs (see :func:`validate_line_images`)."""

    gate_margin_px: float = 2.0
    crossing_margin_px: float = 1.5
    bin_px: float = 2.0
    end_trim_px: float | None = None
    min_points: int = 12
    min_coverage: float = 0.8
    min_arc_deg: float = 45.0
    max_se_fraction: float | None = None
    keep_points: bool = False
    locator: str = "forward"
    background: str = "linear"
    bg_width_px: float = 4.0
    bg_min_pixels: int = 3
    bg_pool_bins: int = 1
    bg_max_fraction: float = 0.5
    min_separable: float = 0.5


class _Stop(Exception):
    """A stage's verdict on a line that ends its validation early."""

    def __init__(self, result: LineResult):
        self.result = result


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


class _Gates:
    """The gates of all lines: pixels within a band's predicted width plus a
    margin, as flat pixel indices with their arc coordinates."""

    def __init__(self, model: PixelModel, geoms, opt: Options):
        self.model, self.geoms = model, geoms
        self.others = {j: self(j, opt.gate_margin_px + opt.crossing_margin_px,
                               opt.gate_margin_px)[0]
                       for j, g in enumerate(geoms) if g is not None}

    def __call__(self, gi, margin_px, pad_px):
        g, model = self.geoms[gi], self.model
        dmax = math.asin(min(1.0, g.rho / g.dline)) + margin_px / model.min_px_per_rad
        with np.errstate(invalid="ignore"):
            cand = np.flatnonzero(np.abs(model.U @ g.n) <= math.sin(min(dmax, math.pi / 2)))
        psi, delta = g.coords(model.U[cand])
        hw = g.half_width(psi)
        along, across = model.scales(cand, g)
        pad = (3 * hw * across + pad_px) / along      # generous around the segment ends
        inside = ((np.abs(delta) <= hw + margin_px / across) & (psi >= -pad)
                  & (psi <= g.li.psi_end + pad))
        return cand[inside], psi[inside], delta[inside]

    def excluded(self, i, idx):
        """Pixels ``idx`` that lie in another line's gate."""
        ex = np.zeros(idx.size, dtype=bool)
        for j, og in self.others.items():
            if j != i:
                ex |= np.isin(idx, og, assume_unique=True)
        return ex


@dataclass
class _Bins:
    """The usable arc of one line cut into bins of ``dpsi`` (one curve point each)."""

    runs: list            # (first psi, number of bins, first bin index) per visible run
    dpsi: float
    lo: np.ndarray        # bins' first psi
    ok: np.ndarray        # bins usable so far
    hpx: float            # the band's median half-width, px

    @property
    def n(self):
        return self.lo.size

    def index(self, psi, clip_to_run=True):
        """Bin of each ``psi`` (-1 outside the runs); with ``clip_to_run`` the
        neighbours just outside a run belong to its end bins.  Also returns the
        bin offset within its run and the run's first psi, bin count and offset."""
        b = np.full(psi.size, -1)
        r_lo = np.zeros(psi.size)
        r_nb = np.zeros(psi.size, dtype=int)
        r_off = np.zeros(psi.size, dtype=int)
        krel = np.zeros(psi.size, dtype=int)
        for lo, nb, off in self.runs:
            k = np.floor((psi - lo) / self.dpsi)
            sel = (k >= -1) & (k <= nb) if clip_to_run else (k >= 0) & (k < nb)
            b[sel] = off + np.clip(k[sel], 0, nb - 1).astype(int)
            r_lo[sel], r_nb[sel], r_off[sel], krel[sel] = lo, nb, off, k[sel].astype(int)
        return b, krel, r_lo, r_nb, r_off


def _bins(g, model, cam, opt, base):
    """The usable arc: visible intervals trimmed at the segment's ends, cut in
    bins; a bin is usable where the gate's cross-section is inside the image
    and the visible range and the line lies in front of the mirror."""
    li = g.li
    W, H = cam.resolution
    psi_c = np.linspace(0, li.psi_end, 512)
    along_c = g.px_per_rad_along(psi_c)
    along_med = float(np.median(along_c))
    hpx = float(np.median(g.half_width(psi_c) * g.px_per_rad_across(psi_c)))
    trim_px = (opt.end_trim_px if opt.end_trim_px is not None
               else 6 * hpx + opt.gate_margin_px + opt.bin_px)
    dpsi = opt.bin_px / along_med
    runs, nb_tot = [], 0
    for lo, hi in li.visible:
        # trim interval ends caused by the segment's ends or by the line
        # passing behind the mirror; rim/image ends are handled per bin
        if g.needs_trim(lo, -1.0):
            lo = lo + trim_px / float(g.px_per_rad_along(np.array([lo]))[0])
        if g.needs_trim(hi, +1.0):
            hi = hi - trim_px / float(g.px_per_rad_along(np.array([hi]))[0])
        nb = int((hi - lo) // dpsi)
        if nb >= 1:
            runs.append((lo, nb, nb_tot))
            nb_tot += nb
    if not runs:
        raise _Stop(LineResult(status="skipped", reason="visible arc too short after trimming",
                               band_halfwidth_px=hpx, **base))
    lo_e = np.concatenate([lo + dpsi * np.arange(nb) for lo, nb, _ in runs])
    hi_e = lo_e + dpsi
    ok = np.ones(lo_e.size, dtype=bool)
    for ps in (lo_e, hi_e, 0.5 * (lo_e + hi_e)):
        hwb = g.half_width(ps)
        across = g.px_per_rad_across(ps)
        for sgn in (-1.0, 0.0, 1.0):
            pxb, ub = g.pixel(ps, sgn * (hwb + (opt.gate_margin_px + 1.0) / across))
            ok &= model.depth_ok(g, ps, ub)      # the line in front of the mirror
            with np.errstate(invalid="ignore"):
                ok &= ((pxb[:, 0] >= 1) & (pxb[:, 0] <= W - 1) & (pxb[:, 1] >= 1)
                       & (pxb[:, 1] <= H - 1) & model.rim_ok(pxb, ub))
    return _Bins(runs, dpsi, lo_e, ok, hpx)


@dataclass
class _Split:
    """The gate's pixels shared out among the bins by their footprint along the arc."""

    pix: np.ndarray      # index into the gate, per share
    bin: np.ndarray      # bin, per share
    frac: np.ndarray     # fraction of the pixel in the bin, per share
    cbin: np.ndarray     # each gate pixel's centre bin (-1: none)
    cbin_ok: np.ndarray  # the centre bin exists and is usable


def _split(idx, psi, excl, g, model, bins, opt, base):
    """Assign pixels to bins: the centre bin and an anti-aliased split between
    neighbouring bins (the pixel square's extent along the arc); bins touching
    another line's gate are dropped."""
    cbin, krel, r_lo, r_nb, r_off = bins.index(psi)
    sub = np.flatnonzero(cbin >= 0)
    (ext_a, ext_b), _ = model.footprint(idx[sub], g)
    P, B, F = [], [], []
    for o in (-1, 0, 1):
        kk = krel[sub] + o
        okk = (kk >= 0) & (kk < r_nb[sub])
        blo = r_lo[sub] + kk * bins.dpsi - psi[sub]
        f = box2_cdf(blo + bins.dpsi, ext_a, ext_b) - box2_cdf(blo, ext_a, ext_b)
        okk &= f > 1e-12
        P.append(sub[okk])
        B.append((r_off[sub] + kk)[okk])
        F.append(f[okk])
    pix, b, frac = np.concatenate(P), np.concatenate(B), np.concatenate(F)
    bins.ok &= ~(np.bincount(b[excl[pix]], minlength=bins.n) > 0)
    n_usable = int(bins.ok.sum())
    if n_usable < opt.min_points:
        raise _Stop(LineResult(status="skipped",
                               reason=f"only {n_usable} usable arc bins (crossings/rim/ends)",
                               band_halfwidth_px=bins.hpx, **base))
    keep = bins.ok[b]
    return _Split(pix[keep], b[keep], frac[keep], cbin, (cbin >= 0) & bins.ok[np.maximum(cbin, 0)])


def _dilated(idx, mask, W):
    """``mask`` over the pixels ``idx`` dilated by 2 px in the image (on a crop)."""
    rows, cols = np.divmod(idx, W)
    r0, c0 = rows.min(), cols.min()
    crop = np.zeros((rows.max() - r0 + 1, cols.max() - c0 + 1), dtype=bool)
    crop[rows[mask] - r0, cols[mask] - c0] = True
    return dilation(crop, disk(2))[rows - r0, cols - c0]


def _detect(vals, idx, split, bins, W, opt, base):
    """The band from the image alone: Otsu's threshold over the usable gate, its
    coverage of the arc bins and the support (the detected band dilated by 2 px)."""
    thr = band_threshold(vals[split.cbin_ok])
    det = vals > thr
    has = (np.bincount(split.cbin[split.cbin_ok & det], minlength=bins.n) > 0) \
        if np.isfinite(thr) else np.zeros(bins.n, bool)
    coverage = float(has[bins.ok].mean())
    if coverage < opt.min_coverage:
        raise _Stop(LineResult(status="fail",
                               reason=f"line not found (band detected in {coverage:.0%} of the arc)",
                               coverage=coverage, band_halfwidth_px=bins.hpx, **base))
    used = np.zeros(idx.size, dtype=bool)
    used[split.pix] = True
    upix = np.flatnonzero(used)
    support = np.zeros(idx.size, dtype=bool)
    support[upix] = _dilated(idx[upix], det[upix], W)
    return thr, det, has, coverage, support


def _background(i, g, gates, model, VAL, idx, delta, thr, det, vals, split, bins, has,
                coverage, W, opt, base):
    """``(B per gate pixel, L)``: the background under the band and the
    emitter's radiance.  The band's pixels mix the emitter (radiance ``L``)
    and the background ``B`` seen around it, ``I = c L + (1 - c) B`` with ``c``
    the pixel's coverage.  ``B`` is fitted per bin (robust, ``B = a + b o``
    across the band, ``o`` the offset in px) to a ring of pixels just outside
    the detected band on *both* sides; bins where the band does not stand
    clearly above it are dropped.  On a black background ``c = I / L``."""
    if opt.background == "none":
        return np.zeros(idx.size), 1.0
    idx_w, psi_w, delta_w = gates(i, opt.gate_margin_px + opt.bg_width_px, 0.0)
    kb = bins.index(psi_w, clip_to_run=False)[0]
    vals_w = VAL[idx_w]
    ring = ~_dilated(idx_w, vals_w > thr, W) & (kb >= 0)
    ring &= bins.ok[np.maximum(kb, 0)]
    ring &= ~gates.excluded(i, idx_w)
    ring &= model.rim_ok(model.PX[idx_w], model.U[idx_w])
    o_w = delta_w * model.scales(idx_w, g)[1]
    rsel = np.flatnonzero(ring)
    coef, bg_ok = fit_background(kb[rsel], o_w[rsel], vals_w[rsel], bins.n,
                                 order=1 if opt.background == "linear" else 0,
                                 min_side=opt.bg_min_pixels, pool=opt.bg_pool_bins)
    bg_ok &= bins.ok
    # emitter radiance: median over bins of the brightest band pixel
    cb = np.flatnonzero(split.cbin_ok & det)
    bmax = np.full(bins.n, -np.inf)
    np.maximum.at(bmax, split.cbin[cb], vals[cb])
    bm = bmax[bins.ok & has & np.isfinite(bmax)]
    L = float(np.median(bm)) if bm.size else 1.0
    o_c = delta * model.scales(idx, g)[1]
    ob = split.cbin.clip(0)
    B = coef[ob, 0] + coef[ob, 1] * o_c
    # separability: the band must stand clearly above its background
    Bb_max = np.abs(coef[:, 0]) + np.abs(coef[:, 1]) * (bins.hpx + 1.0)
    sep = bg_ok & (Bb_max < opt.bg_max_fraction * L)
    n_drop = int(np.count_nonzero(bins.ok & ~sep))
    n_before = int(np.count_nonzero(bins.ok))
    bins.ok &= sep
    if int(np.count_nonzero(bins.ok)) < max(opt.min_points, opt.min_separable * n_before):
        raise _Stop(LineResult(
            status="skipped",
            reason=(f"band not separable from the background in {n_drop} of {n_before} "
                    f"arc bins (no clean background on both sides, or background > "
                    f"{opt.bg_max_fraction:.0%} of the band)"),
            coverage=coverage, band_halfwidth_px=bins.hpx, **base))
    return B, L


def _locate(idx, psi, delta, w, split, bins, has, model, g, opt, coverage, base):
    """The detected curve points: per usable bin, the band's centre across the
    arc (area median, or centroid) in arc coordinates ``(psi, delta)``."""
    wF = w[split.pix] * split.frac
    sw = np.bincount(split.bin, weights=wF, minlength=bins.n)
    spsi = np.bincount(split.bin, weights=wF * psi[split.pix], minlength=bins.n)
    sdl = np.bincount(split.bin, weights=wF * delta[split.pix], minlength=bins.n)
    good = bins.ok & has & (sw > 0)
    if np.count_nonzero(good) < opt.min_points:
        raise _Stop(LineResult(status="fail", reason="too few curve points detected",
                               coverage=coverage, band_halfwidth_px=bins.hpx, **base))
    mpsi = spsi[good] / sw[good]
    if opt.locator == "centroid":
        return mpsi, sdl[good] / sw[good], good
    # area median across the band: the offset c splitting the bin's band
    # (radiance x solid angle) into equal halves, each pixel a square of
    # uniform density whose extent in delta is |d delta/du| + |d delta/dv|.
    # Exact for box-filtered straight edges as long as the edge pixels do
    # not reach the centre line.
    _, (ea, eb) = model.footprint(idx[split.pix], g)
    dF = delta[split.pix]
    c_lo = np.full(bins.n, float(np.min(dF - ea - eb)))
    c_hi = np.full(bins.n, float(np.max(dF + ea + eb)))
    for _ in range(60):
        c = 0.5 * (c_lo + c_hi)
        Gc = np.bincount(split.bin, weights=wF * (2.0 * box2_cdf(c[split.bin] - dF, ea, eb) - 1.0),
                         minlength=bins.n)
        up = Gc > 0
        c_hi = np.where(up, c, c_hi)
        c_lo = np.where(up, c_lo, c)
    return mpsi, (0.5 * (c_lo + c_hi))[good], good


def _forward(li, g, camera, model, idx, excl, vals, B, split, bins, has, opt, tol, common):
    """The forward-model fit (:mod:`raycga.validation.forward`) of the band's
    pixels in the usable bins, and its verdict."""
    cb_ok = (split.cbin >= 0) & bins.ok[np.maximum(split.cbin, 0)] & ~excl
    kb = bins.ok & has
    if np.count_nonzero(kb) < opt.min_points:
        raise _Stop(LineResult(status="fail", reason="too few arc bins with the band detected",
                               **common))
    band = Band(camera, li.p0_local, li.p1_local, g.rho, model.PX[idx[cb_ok]])
    use = band.ok & band.ahead
    band = band.take(use)
    v, b = vals[cb_ok][use], B[cb_ok][use]
    psi_k = bins.lo[kb] + 0.5 * bins.dpsi
    arc_px = g.pixel(psi_k, np.zeros(psi_k.size))[0]
    if li.kind == "circle":
        basis = CircleBasis(li.cx, li.cy)
    else:
        W, H = camera.resolution
        basis = ConicBasis(li.conic, (0.5 * W, 0.5 * H), 0.5 * max(W, H))
    phi, nrm = basis(band.foot)
    phi = phi * np.sign(np.einsum("ij,ij->i", nrm, band.nu))[:, None]
    phi_k, nrm_k = basis(arc_px)
    fit = fit_band(band, v, b, phi, phi_arc=phi_k, fit_width=bins.hpx >= 0.75,
                   t_range=(float(psi_k.min()), float(psi_k.max())))
    # signed distance: positive towards the side of the great circle holding
    # the camera's -z pole (for a circle: outside, the basis' own normal)
    if li.kind == "circle":
        sign = np.ones(psi_k.size)
        ang = np.unwrap(np.arctan2(arc_px[:, 1] - li.cy, arc_px[:, 0] - li.cx))
    else:
        pole = -camera.cam_from_local[2]
        side = 1.0 if float(g.n @ pole) >= 0.0 else -1.0
        dp = g.pixel(psi_k, np.full(psi_k.size, 1e-6))[0] - arc_px
        sign = side * np.sign(np.einsum("ij,ij->i", dp, nrm_k))
        ang = np.unwrap(np.arctan2(nrm_k[:, 1], nrm_k[:, 0]))
    arc_deg = float(np.degrees(ang.max() - ang.min()))
    common = dict(common, n_pixels=int(fit.n_pixels))
    return forward_verdict(li, fit, basis, arc_px, sign, arc_deg, tol, opt, common)


def _analytic_arc(g, mpsi, dpsi):
    """The analytic curve (pixels) over the arc spanned by the detected points,
    gaps of up to 5 bins bridged: where the shape error is measured."""
    ps = np.sort(mpsi)
    psi_arc = np.linspace(ps[0], ps[-1], max(64, 4 * int(ps.size)))
    k = np.clip(np.searchsorted(ps, psi_arc), 1, ps.size - 1)
    near = np.minimum(np.abs(psi_arc - ps[k - 1]), np.abs(psi_arc - ps[k])) <= 5 * dpsi
    return g.pixel(psi_arc[near], np.zeros(int(near.sum())))[0]


def validate_line_images(image, camera, lines, *, max_radius_px=None,
                         tolerances: Tolerances | None = None, **options):
    """Detect and validate the circle (conic) image of every line.

    Parameters
    ----------
    image : array_like, shape (H, W) or (H, W, C)
        Linear radiance (e.g. read from an EXR); channels are averaged.
    camera : UnifiedCamera or TracedRig
        A central rig (:class:`~raycga.cameras.UnifiedCamera`; its ``xi = 1``
        member, the para-catadioptric rig, gives circles), or any rig as a
        :class:`~raycga.cameras.TracedRig`: the non-central ones are
        validated against the curves of their lines' projected points
        (:mod:`raycga.validation.noncentral`).
    lines : sequence of (p0, p1, radius) or dicts with those keys
        World-space segments and cylinder radii (extra entries ignored).
    max_radius_px : float, optional
        Circle images larger than this are skipped (nearly straight images
        constrain centre and radius poorly); default: no limit with the
        forward locator (its standard errors leave them unjudged), 400 px
        with the others.  For a conic that
        is not a circle the smallest radius of curvature over the visible arc
        is compared, and there is no limit by default: its shape is judged over
        the arc, which a nearly straight image determines well.
    tolerances : Tolerances, optional
        Defaults: centre and radius 0.05 px, mean signed distance 0.015 px,
        conic shape 0.05 px, each plus 4 standard errors.
    **options
        The fields of :class:`Options`: ``gate_margin_px`` (gate half-width
        beyond the predicted band edge), ``crossing_margin_px`` (extra margin
        around *other* lines' gates; arc bins touching them are dropped),
        ``bin_px`` (arc length of a bin, one curve point each),
        ``end_trim_px`` (arc trimmed at the segment ends; default ``6 x band
        half-width + gate margin + bin``), ``min_points``, ``min_coverage``
        (fraction of usable bins where the band is detected),
        ``min_arc_deg`` (older locators: centre, radius and shape are judged
        only over at least this turning angle of the tangent; the forward
        locator's standard errors decide instead), ``max_se_fraction``
        (a quantity whose standard error exceeds this fraction of its
        tolerance is left unjudged; default 1 with the forward locator, whose
        bounds add ``Tolerances.se_factor`` standard errors to each
        tolerance, and off with the older ones, which judge against the
        tolerances alone), ``keep_points`` (store the detected points in
        ``LineResult.points``), ``locator`` (``'forward'``, the default: the
        forward model of :mod:`raycga.validation.forward`; ``'median'``: area
        median per bin, exact for box-filtered straight edges when the band
        is >= ~3 px wide and locked to pixel centres for thinner ones;
        ``'centroid'``: simpler, with a pixel-phase error of up to ~0.03 px),
        ``background`` (``'linear'``,
        ``'constant'`` or ``'none'``), ``bg_width_px``, ``bg_min_pixels``,
        ``bg_pool_bins``, ``bg_max_fraction``, ``min_separable``.

    Returns
    -------
    list of LineResult
        One per input line, in order.
    """
    opt = Options(**options)
    tol = tolerances or Tolerances()
    # the forward fit's standard errors decide whether a large circle's centre
    # and radius are determined; the older locators skip circles over 400 px
    circle_max = ((math.inf if opt.locator == "forward" else 400.0) if max_radius_px is None
                  else float(max_radius_px))
    conic_max = math.inf if max_radius_px is None else float(max_radius_px)
    if not isinstance(camera, (UnifiedCamera, TracedRig)):
        raise ValueError(f"camera must be a UnifiedCamera (a central rig) or a TracedRig (any "
                         f"rig), got {type(camera).__name__}")
    img = _to_gray(image)
    H, W = img.shape
    if (W, H) != tuple(camera.resolution):
        raise ValueError(f"image size {(W, H)} != camera resolution {camera.resolution}")
    if isinstance(camera, TracedRig):
        if opt.locator != "forward":
            raise ValueError("a TracedRig is validated with the forward locator only")
        return validate_traced_line_images(img, camera, [_norm_line(l) for l in lines], tol, opt)

    vv, uu = np.mgrid[0:H, 0:W]
    model = PixelModel(camera, np.stack([uu.ravel() + 0.5, vv.ravel() + 0.5], axis=-1))
    VAL = img.ravel()
    norm = [_norm_line(l) for l in lines]
    lis = [camera.line_image(p0, p1) for p0, p1, _ in norm]
    geoms = [None if li.degenerate else ArcGeometry(camera, li, r)
             for li, (_, _, r) in zip(lis, norm)]
    gates = _Gates(model, geoms, opt)
    rig = "para" if camera.xi == 1.0 else "unified"

    results = []
    for i, (li, g) in enumerate(zip(lis, geoms)):
        try:
            results.append(_validate_one(i, li, g, camera, model, gates, VAL, W, opt, tol,
                                         circle_max, conic_max, rig))
        except _Stop as stop:
            results.append(stop.result)
    return results


def _validate_one(i, li, g, camera, model, gates, VAL, W, opt, tol, circle_max, conic_max, rig):
    is_circle = li.kind == "circle"
    base = dict(index=i, model=rig,
                circle=CircleFit(analytic_cx=li.cx, analytic_cy=li.cy, analytic_r=li.r)
                if is_circle or li.degenerate else None,
                conic=ConicFit(kind=li.kind))
    if li.degenerate:
        raise _Stop(LineResult(status="skipped", reason=li.reason, **base))
    base["conic"].analytic = tuple(float(c) for c in conic_vec(li.conic))
    if li.visible:
        pv = np.concatenate([li.pixels(np.linspace(a, b, 257)) for a, b in li.visible])
        base["conic"].min_radius_px = float(np.min(conic_curvature_radius(li.conic, pv)))
    if is_circle and li.r > circle_max:
        raise _Stop(LineResult(status="skipped",
                               reason=f"radius {li.r:.1f} px > max_radius_px {circle_max:g}",
                               **base))
    if not is_circle and base["conic"].min_radius_px > conic_max:
        raise _Stop(LineResult(
            status="skipped", reason=(f"radius of curvature >= {base['conic'].min_radius_px:.1f} "
                                      f"px > max_radius_px {conic_max:g}"), **base))
    if not li.visible:
        raise _Stop(LineResult(status="skipped", reason="no visible arc", **base))

    idx, psi, delta = gates(i, opt.gate_margin_px, 0.0)
    excl = gates.excluded(i, idx)
    bins = _bins(g, model, camera, opt, base)
    split = _split(idx, psi, excl, g, model, bins, opt, base)
    vals = VAL[idx]
    thr, det, has, coverage, support = _detect(vals, idx, split, bins, W, opt, base)
    B, L = _background(i, g, gates, model, VAL, idx, delta, thr, det, vals, split, bins, has,
                       coverage, W, opt, base)
    if opt.locator == "forward":
        return _forward(li, g, camera, model, idx, excl, vals, B, split, bins, has, opt, tol,
                        dict(coverage=coverage, band_halfwidth_px=bins.hpx, **base))
    denom = np.maximum(L - B, 1e-6 * max(abs(L), 1e-12))
    # radiance x solid angle (coverage x solid angle with a background)
    w = np.where(support, model.weight((vals - B) / denom, idx), 0.0)
    mpsi, mdl, good = _locate(idx, psi, delta, w, split, bins, has, model, g, opt, coverage,
                              base)
    pts, _ = g.pixel(mpsi, mdl)
    wfit = np.bincount(split.pix, weights=split.frac * good[split.bin], minlength=idx.size) * w
    arc_px = _analytic_arc(g, mpsi, bins.dpsi)
    common = dict(coverage=coverage, band_halfwidth_px=bins.hpx,
                  n_points=int(pts.shape[0]), n_pixels=int(np.count_nonzero(wfit)),
                  points=pts if opt.keep_points else None, **base)
    if is_circle:
        return circle_verdict(li, g, camera, pts, arc_px, model.U[idx], wfit, tol, opt, common)
    return conic_verdict(li, g, camera, pts, mdl, arc_px, tol, opt, common)

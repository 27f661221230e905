"""The validator's verdicts: detected curve points against the analytic curve.

:func:`circle_verdict` for circle images (eq. 16): centre and radius of the
fitted circle against the analytic circle, and the mean signed distance;
:func:`conic_verdict` for the other conics: the mean signed distance and the
shape error of a fitted general conic.  Both judge centre, radius and shape
only on arcs of at least ``min_arc_deg`` whose fit is well posed.
"""
from __future__ import annotations

import math

import numpy as np

from ..geometry.imageconics import conic_eval, conic_foot, conic_vec
from .fits import fit_circle, fit_conic, fit_small_circle
from .records import CircleFit, LineResult

__all__ = ["judge_circle", "circle_verdict", "conic_verdict", "judge", "judge_all",
           "forward_verdict"]


def judge_circle(fit, li, tol, long_arc, max_se_fraction):
    """A circle fit (:func:`~raycga.validation.fits.fit_circle`) against the
    analytic circle ``li``: ``(CircleFit, fails, note)``; centre and radius are
    judged on long arcs whose fit is well posed, and ``note`` says when the
    fit's standard errors left them unjudged (else ``None``)."""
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
    circle = CircleFit(analytic_cx=li.cx, analytic_cy=li.cy, analytic_r=li.r, fit_cx=fcx,
                       fit_cy=fcy, fit_r=fr, dx=dx, dy=dy, centre_error=de, radius_error=drr,
                       centre_radius_judged=judged, centre_se=se_c, radius_se=se_r)
    return circle, fails, note


def circle_verdict(li, g, camera, pts, arc_px, U, wfit, tol, opt, common):
    """Verdict on a circle image from its detected points ``pts`` (pixels)."""
    fit = fit_circle(pts)
    if fit is None:
        return LineResult(status="fail", reason="circle fit failed",
                          **{k: common[k] for k in ("coverage", "band_halfwidth_px", "index",
                                                    "model", "circle", "conic")})
    sd = np.hypot(pts[:, 0] - li.cx, pts[:, 1] - li.cy) - li.r
    ang = np.unwrap(np.arctan2(pts[:, 1] - li.cy, pts[:, 0] - li.cx))
    msd = float(sd.mean())
    arc = float(np.degrees(ang.max() - ang.min()))
    circle, fails, se_note = judge_circle(fit, li, tol, arc >= opt.min_arc_deg,
                                          opt.max_se_fraction)
    # secondary estimate: a weighted small-circle (plane) fit of the band's
    # pixels on the sphere; a small circle maps to a circle for xi = 1
    sfit = fit_small_circle(U, wfit, g.n)
    img = camera.small_circle_image(*sfit) if sfit is not None else None
    if img is not None:
        circle.sphere_fit_cx, circle.sphere_fit_cy, circle.sphere_fit_r = img
    fres = np.hypot(pts[:, 0] - circle.fit_cx, pts[:, 1] - circle.fit_cy) - circle.fit_r
    shape = float(np.max(np.abs(np.hypot(arc_px[:, 0] - circle.fit_cx,
                                         arc_px[:, 1] - circle.fit_cy) - circle.fit_r)))
    if abs(msd) > tol.mean_signed_px:
        fails.append(f"mean signed {msd:+.4f} > {tol.mean_signed_px:g}")
    notes = list(fails)
    if arc < opt.min_arc_deg:
        notes.append(f"arc {arc:.0f} deg < min_arc_deg {opt.min_arc_deg:g}: centre/radius "
                     "not judged")
    elif se_note:
        notes.append(se_note)
    common = dict(common, circle=circle)
    return LineResult(status="fail" if fails else "pass", reason="; ".join(notes),
                      mean_signed_distance=msd, rms=float(np.sqrt(np.mean(sd ** 2))),
                      fit_rms=float(np.sqrt(np.mean(fres ** 2))), arc_deg=arc,
                      shape_error=shape, **common)


def conic_verdict(li, g, camera, pts, mdl, arc_px, tol, opt, common):
    """Verdict on a conic image (not a circle) from its detected points ``pts``
    (pixels) and their offsets ``mdl`` across the arc."""
    C = li.conic
    foot, dist = conic_foot(C, pts)
    # positive on the side of the great circle holding the camera's -z pole
    # (the outside of the circle for xi = 1); delta > 0 is the side of +n
    pole = -camera.cam_from_local[2]
    side = 1.0 if float(g.n @ pole) >= 0.0 else -1.0
    sd = side * np.sign(mdl) * dist
    msd = float(sd.mean())
    _, Gf = conic_eval(C, foot)
    ang = np.unwrap(np.arctan2(Gf[:, 1], Gf[:, 0]))
    arc = float(np.degrees(ang.max() - ang.min()))
    common = dict(common, mean_signed_distance=msd, rms=float(np.sqrt(np.mean(sd ** 2))),
                  arc_deg=arc)
    conic = common["conic"]
    Cf, se_arc = fit_conic(pts, at=arc_px)
    if Cf is None:
        return LineResult(status="fail", reason="conic fit failed", **common)
    fres = conic_foot(Cf, pts)[1]
    shape = float(np.max(conic_foot(Cf, arc_px)[1]))
    conic.shape_se = float(np.max(se_arc))
    conic.fit = tuple(float(c) for c in conic_vec(Cf))
    long_arc = arc >= opt.min_arc_deg
    shape_posed = (opt.max_se_fraction is None
                   or conic.shape_se <= opt.max_se_fraction * tol.shape_px)
    conic.shape_judged = long_arc and shape_posed
    fails, notes = [], []
    if conic.shape_judged and not shape <= tol.shape_px:
        fails.append(f"conic shape {shape:.4f} > {tol.shape_px:g}")
    if abs(msd) > tol.mean_signed_px:
        fails.append(f"mean signed {msd:+.4f} > {tol.mean_signed_px:g}")
    if not long_arc:
        notes.append(f"arc {arc:.0f} deg < min_arc_deg {opt.min_arc_deg:g}: conic shape not "
                     "judged")
    elif not shape_posed:
        notes.append(f"conic fit standard error {conic.shape_se:.3f} px > "
                     f"{opt.max_se_fraction:.2g} x tolerance: conic shape not judged")
    return LineResult(status="fail" if fails else "pass", reason="; ".join(fails + notes),
                      shape_error=shape, fit_rms=float(np.sqrt(np.mean(fres ** 2))), **common)


def judge(err, se, tol, se_factor, max_se_fraction):
    """One quantity against its tolerance and its standard error.

    The bound is ``tol + se_factor x se``: the tolerance is the instrument's
    floor, the standard error the image's noise.  A quantity whose standard
    error exceeds ``max_se_fraction x tol`` is not judged (the image cannot
    tell).  Returns ``(state, bound, basis)``: ``state`` ``'pass'``,
    ``'fail'`` or ``'unjudged'``; ``basis`` ``'tol'`` where the tolerance
    dominates the bound, ``'se'`` where the noise does.

    >>> state, bound, basis = judge(0.004, 0.001, 0.02, 4.0, 1.0)
    >>> state, round(bound, 9), basis
    ('pass', 0.024, 'tol')
    >>> state, bound, basis = judge(0.05, 0.008, 0.02, 4.0, 1.0)
    >>> state, round(bound, 9), basis
    ('pass', 0.052, 'se')
    >>> judge(0.01, 0.03, 0.02, 4.0, 1.0)[0], judge(0.03, 0.001, 0.02, 4.0, 1.0)[0]
    ('unjudged', 'fail')
    """
    bound = tol + se_factor * se
    if not (se <= max_se_fraction * tol):
        return "unjudged", bound, "se"
    basis = "tol" if se_factor * se <= tol else "se"
    return ("pass" if abs(err) <= bound else "fail"), bound, basis


#: the quantities' names in the reasons
_LABEL = {"c": "centre", "r": "radius", "shape": "conic shape", "sd": "mean signed"}


def judge_all(checks, tol, max_se_fraction):
    """:func:`judge` for every ``(name, error, standard error, tolerance)``
    of ``checks`` (names ``'c'``, ``'r'``, ``'shape'``, ``'sd'``): returns
    ``(states, fails, notes, parts, bounds)``: per name its state and bound,
    the failures' and the unjudged quantities' sentences, and the verdict's
    words per quantity (``'c tol'``, ``'sd se'``, ``'shape unjudged'``)."""
    z = tol.se_factor
    states, fails, notes, parts, bounds = {}, [], [], [], {}
    for name, err, se, t in checks:
        state, bound, how = judge(err, se, t, z, max_se_fraction)
        states[name], bounds[name] = state, bound
        parts.append(f"{name} {how}" if state != "unjudged" else f"{name} unjudged")
        if state == "unjudged":
            notes.append(f"{_LABEL[name]} not judged: standard error {se:.4f} > "
                         f"{max_se_fraction:.2g} x {t:g}")
        elif state == "fail":
            fails.append(f"{_LABEL[name]} {err:+.4f} > {t:g} + {z:g} x {se:.4f}")
    return states, fails, notes, parts, bounds


def forward_verdict(li, fit, basis, arc_px, sign, arc_deg, tol, opt, common):
    """Verdict from a forward-model fit (:func:`raycga.validation.forward.fit_band`).

    ``arc_px`` are points of the analytic curve along the judged arc (one per
    arc bin), ``sign`` (per point) turns the basis' normal into the signed
    distance's (positive on the side of the great circle holding the
    camera's ``-z`` pole; outside the circle for ``xi = 1``).  The curve's
    displacement ``D`` there gives the mean signed distance, its RMS and the
    shape error (largest ``|D|``); a circle's coefficients give its centre
    and radius.  Every quantity is judged by :func:`judge`.
    """
    phi_k, nrm = basis(arc_px)
    D, msd, msd_se, shape, shape_se = fit.along_arc(phi_k * sign[:, None])
    mf = opt.max_se_fraction if opt.max_se_fraction is not None else 1.0
    is_circle = li.kind == "circle"
    checks = [("sd", msd, msd_se, tol.mean_signed_px)]
    circle = common["circle"]
    conic = common["conic"]
    if is_circle:
        dr, dcx, dcy = (float(c) for c in fit.coef)
        se = fit.se
        se_c, se_r = float(np.hypot(se[1], se[2])), float(se[0])
        de = float(np.hypot(dcx, dcy))
        circle = CircleFit(analytic_cx=li.cx, analytic_cy=li.cy, analytic_r=li.r,
                           fit_cx=li.cx + dcx, fit_cy=li.cy + dcy, fit_r=li.r + dr, dx=dcx,
                           dy=dcy, centre_error=de, radius_error=dr, centre_se=se_c,
                           radius_se=se_r)
        checks = [("c", de, se_c, tol.centre_px), ("r", dr, se_r, tol.radius_px)] + checks
    else:
        conic.fit = tuple(float(c) for c in conic_vec(basis.fitted(fit.coef)))
        conic.shape_se = shape_se
        checks = [("shape", shape, shape_se, tol.shape_px)] + checks
    states, fails, notes, parts, bounds = judge_all(checks, tol, mf)
    if is_circle:
        circle.centre_radius_judged = states["c"] != "unjudged" and states["r"] != "unjudged"
    else:
        conic.shape_judged = states["shape"] != "unjudged"
    judged = [s for s in states.values() if s != "unjudged"]
    status = "fail" if fails else ("pass" if judged else "skipped")
    reason = "; ".join(fails + notes) if judged else "too noisy to judge: " + "; ".join(notes)
    pts = arc_px + (D * sign)[:, None] * nrm
    return LineResult(status=status, reason=reason, mean_signed_distance=msd,
                      mean_signed_se=msd_se, rms=float(np.sqrt(np.mean(D ** 2))),
                      fit_rms=fit.rms, arc_deg=arc_deg, shape_error=shape,
                      verdict=", ".join(parts),
                      centre_bound=bounds.get("c", math.nan),
                      radius_bound=bounds.get("r", math.nan),
                      mean_signed_bound=bounds["sd"], shape_bound=bounds.get("shape", math.nan),
                      n_points=int(len(arc_px)), points=pts if opt.keep_points else None,
                      **dict(common, circle=circle, conic=conic))

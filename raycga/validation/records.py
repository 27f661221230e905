"""The validator's records: tolerances and the per-line result.

A :class:`LineResult` holds what every detected curve has (status, the mean
signed distance from the analytic curve, its RMS, the points, the arc they
span, the shape error); a :class:`CircleFit` what circles add (centre and
radius, fitted against the analytic circle of eq. 16); a :class:`ConicFit`
what conics add (the analytic and fitted conic, the smallest radius of
curvature, the shape error's standard error).  Every line image is a conic
(``conic`` is set whenever there is an analytic curve); ``circle`` is set for
circle images.  :meth:`LineResult.flat` is the one flat dict the tables and
the JSON files use.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np

__all__ = ["Tolerances", "CircleFit", "ConicFit", "LineResult"]

_NAN = math.nan


@dataclass
class Tolerances:
    """Pass/fail tolerances in pixels.

    Attributes
    ----------
    centre_px : float
        Maximum ``|fitted centre - analytic centre|`` (circles).
    radius_px : float
        Maximum ``|fitted radius - analytic radius|`` (circles).
    mean_signed_px : float
        Maximum ``|mean signed distance|`` of the detected curve points from
        the analytic curve.
    shape_px : float
        Maximum conic shape error: the largest distance, over the judged arc,
        between the fitted and the analytic conic (conics that are not circles).

    se_factor : float
        Standard errors added to each tolerance (forward-model verdicts): a
        quantity passes within ``tolerance + se_factor x standard error``.

    The tolerances are the instrument's floor (what an exact, noise-free
    image may show); the standard errors are the image's noise, so that a
    correct render passes at any resolution and sample count while a wrong
    one that the image determines well fails.
    """

    centre_px: float = 0.05
    radius_px: float = 0.05
    mean_signed_px: float = 0.015
    shape_px: float = 0.05
    se_factor: float = 4.0


@dataclass
class CircleFit:
    """A circle image: the analytic circle (eq. 16) and the fitted one, pixels.

    Errors are *fitted minus analytic*; ``centre_error = hypot(dx, dy)``;
    ``centre_se`` and ``radius_se`` are the standard errors of the fitted
    centre (``hypot`` of both coordinates) and radius from the fit's
    covariance; ``centre_radius_judged`` says whether they were judged (arcs
    of at least ``min_arc_deg`` whose fit is well posed).  ``sphere_fit_*``
    is a secondary estimate: a small circle fitted to the band's pixels on
    the viewing sphere, mapped to the image.
    """

    analytic_cx: float = _NAN
    analytic_cy: float = _NAN
    analytic_r: float = _NAN
    fit_cx: float = _NAN
    fit_cy: float = _NAN
    fit_r: float = _NAN
    dx: float = _NAN
    dy: float = _NAN
    centre_error: float = _NAN
    radius_error: float = _NAN
    centre_radius_judged: bool = False
    centre_se: float = _NAN
    radius_se: float = _NAN
    sphere_fit_cx: float = _NAN
    sphere_fit_cy: float = _NAN
    sphere_fit_r: float = _NAN


@dataclass
class ConicFit:
    """A conic image: the analytic conic and, once fitted, the fitted one.

    ``kind`` is the analytic conic's type (``'circle'``, ``'ellipse'``,
    ``'parabola'``, ``'hyperbola'``); ``min_radius_px`` its smallest radius of
    curvature over the visible arc; ``analytic`` / ``fit`` the coefficients
    ``(a, b, c, d, e, f)`` of ``a u^2 + b u v + c v^2 + d u + e v + f = 0``
    (unit norm); ``shape_se`` the largest standard error of the fitted curve's
    position over the judged arc, and ``shape_judged`` whether the shape error
    was judged (conics that are not circles, on long arcs, well posed).
    """

    kind: str = ""
    min_radius_px: float = _NAN
    shape_se: float = _NAN
    shape_judged: bool = False
    analytic: tuple | None = None
    fit: tuple | None = None


#: The keys of :meth:`LineResult.flat`, in order (the JSON files and the table).
FLAT_KEYS = (
    "index", "status", "reason", "analytic_cx", "analytic_cy", "analytic_r", "fit_cx", "fit_cy",
    "fit_r", "dx", "dy", "centre_error", "radius_error", "mean_signed_distance", "rms", "fit_rms",
    "n_points", "n_pixels", "coverage", "arc_deg", "band_halfwidth_px", "centre_radius_judged",
    "centre_se", "radius_se", "sphere_fit_cx", "sphere_fit_cy", "sphere_fit_r", "model",
    "conic_kind", "min_radius_px", "shape_error", "shape_se", "shape_judged", "analytic_conic",
    "fit_conic", "mean_signed_se", "centre_bound", "radius_bound", "mean_signed_bound",
    "shape_bound", "verdict", "points")

_CONIC_KEYS = {"kind": "conic_kind", "min_radius_px": "min_radius_px", "shape_se": "shape_se",
               "shape_judged": "shape_judged", "analytic": "analytic_conic", "fit": "fit_conic"}


@dataclass
class LineResult:
    """Validation result for one line: what every curve has.

    ``status`` is ``'pass'``, ``'fail'`` or ``'skipped'`` (with ``reason``).
    The signed distance of a detected point is its distance from the analytic
    curve, positive on the side of the line's great circle that holds the
    camera's ``-z`` pole (outside the circle for the para-catadioptric rig);
    ``mean_signed_distance`` is their mean, ``rms`` their RMS, ``fit_rms``
    the RMS about the fitted curve.  ``n_points`` is the number of detected
    curve points (arc bins), ``n_pixels`` the number of pixels used,
    ``coverage`` the fraction of usable arc bins where the band was detected,
    ``arc_deg`` the turning angle of the curve's tangent over the points (the
    arc angle for a circle), ``band_halfwidth_px`` the band's median
    half-width.  ``shape_error`` is the largest distance between the fitted
    and the analytic curve over the arc spanned by the points.  ``model`` is
    ``'para'`` for the para-catadioptric rig (``xi = 1``: eq. 16's circles)
    and ``'unified'`` for the other central rigs, ``'traced'`` for the
    non-central ones.  With the forward-model locator, ``mean_signed_se`` is
    the mean signed distance's standard error, ``*_bound`` the bounds each
    quantity was judged against (tolerance + ``se_factor`` x standard error)
    and ``verdict`` says per quantity how: ``tol`` (the tolerance dominates
    the bound: a measured pass or fail), ``se`` (the noise does) or
    ``unjudged`` (the standard error exceeds ``max_se_fraction`` x the
    tolerance), for ``c`` (centre), ``r`` (radius), ``shape`` and ``sd``
    (mean signed distance).
    """

    index: int
    status: str
    reason: str = ""
    model: str = "unified"
    mean_signed_distance: float = _NAN
    rms: float = _NAN
    fit_rms: float = _NAN
    n_points: int = 0
    n_pixels: int = 0
    coverage: float = _NAN
    arc_deg: float = _NAN
    band_halfwidth_px: float = _NAN
    shape_error: float = _NAN
    mean_signed_se: float = _NAN
    centre_bound: float = _NAN
    radius_bound: float = _NAN
    mean_signed_bound: float = _NAN
    shape_bound: float = _NAN
    verdict: str = ""
    circle: CircleFit | None = None
    conic: ConicFit | None = None
    points: np.ndarray | None = field(default=None, repr=False)

    @property
    def passed(self) -> bool:
        """True if ``status == 'pass'``."""
        return self.status == "pass"

    def flat(self) -> dict:
        """One flat dict with the keys :data:`FLAT_KEYS` (NaN where a record
        is absent).

        >>> r = LineResult(index=0, status="pass", circle=CircleFit(dx=0.01))
        >>> f = r.flat()
        >>> f["dx"], f["model"], math.isnan(f["fit_r"]), f["conic_kind"]
        (0.01, 'unified', True, '')
        """
        out = {f.name: getattr(self, f.name) for f in fields(self)
               if f.name not in ("circle", "conic")}
        out.update(asdict(self.circle if self.circle is not None else CircleFit()))
        con = asdict(self.conic if self.conic is not None else ConicFit())
        out.update({_CONIC_KEYS[k]: v for k, v in con.items()})
        return {k: out[k] for k in FLAT_KEYS}

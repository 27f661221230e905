"""Precision fuzzing of the conic mirror plugins against an independent reference.

Seeded random rays through seeded random mirrors -- the ``paraboloid``,
``spheroid`` and ``hyperboloid`` shapes (semi-latus rectum 1e-2 to 1e2, random
``to_world``: rotation, scale 0.1-10, translation 0 to 10 mirror sizes;
eccentricities 0, near 0, in between, near 1 from both sides down to 2^-25 and
2^-24 from it, and up to 1e4 for the hyperboloid; theta_min at the far vertex, at
any angle, or close to the asymptotes, theta_max 180 or a second rim) and the
``catadioptric`` sensor's rigs -- compared with a reference that shares nothing
with ``plugins/conic.h``: the conic as the implicit surface

    f(p) = |p| - ell - alpha p_z = 0          (local frame, focus at the origin, axis +z)

met by the ray in extended precision (numpy ``longdouble``, 64-bit mantissa: the
ray's own float32 data exactly, the float32 ``to_world`` inverted in float64): the
roots of the squared form ``|p|^2 = (ell + alpha p_z)^2`` by the quadratic formula,
those on the focus's sheet (``ell + alpha p_z > 0``; the hyperboloid's other sheet
has ``< 0``) polished by Newton's method on f itself, and the patch
``theta_min <= theta <= theta_max`` tested on the polar angle ``atan2(rho, z)``.
(tests/plugins/test_precision.py holds these roots to the bisection of
tests/shape_helpers.py.)

The bounds.  ``EPS`` = 2^-24, the float32 unit roundoff; ``L`` = |o| + |p| + |T|,
the sizes of the float32 data of the problem in world units: the ray's origin, the
hit and the mirror's focus (the plugins compute in the mirror's frame, about its
focus).  A float32 computation is given the ray and the mirror exactly and returns
a float32 point, so the best it can promise is a *backward* error of a few EPS L:
the returned point within ``K_POINT`` EPS L of the true surface and of the ray (the
exact hit of a ray and a mirror moved by that much).  Its *forward* error along the
ray is then up to ``K_FORWARD`` EPS L / cos_inc (cos_inc: the incidence cosine);
it is reported times cos_inc.  The normal: within ``NORMAL_TOL`` (1e-5 rad) of the
true normal at the returned point's nearest surface point, beyond the normal's
change over that point's own float32 uncertainty, kappa ``K_NORMAL`` EPS L (kappa
<= 1/(s ell), the largest curvature of the conics: their vertex curvature); and
within the same of the normal at the reference hit, beyond kappa |p - p_ref|.
Where kappa EPS L <= 1e-6 (a mirror not far smaller than its distance from the
origin) the raw angle is reported too.  The derivatives dp_du, dp_dv, dn_du, dn_dv
at the returned point: within ``DERIV_TOL`` relative where the point is known to
1e-6 of its distance from the axis (they turn with phi).  The bounds apply to every
hit, including those whose float32 data do not resolve the mirror, ``K_POINT`` EPS L >
s ell (its smallest curvature radius: an origin 1e5 mirror sizes away, a mirror placed
1e6 of its sizes from the world origin), where a float32 point is already many radii
off the surface before any computation; the report counts those hits apart, with their
worst backward error (column 'unresolved'), so that one sees how often the bound is
looser than the mirror itself.

Hit or miss (``MARGIN`` EPS L = m).  A root of the reference is *ambiguous* when a
perturbation of the ray or the mirror by m could change whether it counts: near
tangency (cos_inc < sqrt(2 m kappa): the chord's depth below the surface is at
least ``R cos^2 / 2``, R >= 1/kappa), near a rim (within m/cos_inc + m of a rim
circle), near the ray's origin (|t| |d| < m/cos_inc + m), and, for the
hyperboloid, where its other sheet is within 2 m (a large alpha near the vertex,
where the sheets are 2/(alpha^2 - 1) apart: the other sheet's roots there are
candidates too).  The plugin may report
any ambiguous root before the first robust one, or that one; a ray whose roots are
all ambiguous may also miss.  Anything else is a disagreement: a false miss, a
false hit (a hit where the reference has none, at a point of its own that is
neither grazing nor at a rim nor at the origin), or a wrong root.  Non-finite
values in a hit, or a finite t on a miss, are counted separately.

Families: ``random`` (origins about the mirror, aimed at the patch or isotropic),
``axial`` (parallel to the axis, on it too), ``focus`` (through the focus, and from
it), ``tangent`` (tangent to the surface at a patch point, and tilted off it by
1e-7 to 1e-1 rad), ``on_surface`` (origin a patch point rounded to float32),
``near`` (origin 1e-7 to 1e-2 of its distance from the focus off the surface),
``far`` (origin 1e2 to 1e5 mirror sizes away, aimed at the patch).  The sensor's
rigs (``para``, ``para_wide`` with theta_min 0.1-10 degrees, ``hyper``,
``ellipsoidal``, ``ortho_conic``, ``displaced``): its camera rays as
catadioptric.cpp defines them, in float64; the reflected ray's origin held to the
reference hit, to the surface and to the camera ray, its direction to the
reflection in the true normal ('normal': at its origin, 'normal vs ref': at the
reference hit, both beyond twice the point-uncertainty allowance).

Run from the repository's root:

    python validation/fuzz_mirrors.py [--rays 1e7] [--scalar-rays 2e4] [--sensor-rays 1e6]
                                      [--batch 131072] [--seed 0]
                                      [--variants llvm_ad_rgb,scalar_rgb]
                                      [--out validation/fuzz_mirrors.md]

``--rays`` is per mirror type in llvm_ad_rgb (split evenly over the families, in
``--batch``-ray batches, one random mirror per batch, traced through a scene:
Embree's packets); scalar_rgb traces one ray at a time in Python and gets
``--scalar-rays`` per mirror type.  tests/plugins/test_precision.py runs the same
checks at a size CI affords (and the direct ``shape.ray_intersect`` path).  Exit
status 1 if a check fails.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import raycga  # noqa: F401  (first: sets up Dr.Jit's LLVM backend and raycga's plugins)
import mitsuba as mi

LD = np.longdouble
EPS = 2.0 ** -24
F32 = np.float32

#: the bounds the checks apply (see the module docstring)
K_POINT = 16.0          # backward: distance of si.p from the surface and from the ray, in EPS L
K_FORWARD = 16.0        # forward: |p - p_ref| cos_inc (and |t - t_ref| |d| cos_inc), in EPS L
NORMAL_TOL = 1e-5       # rad, plus kappa K_NORMAL EPS L
K_NORMAL = 4.0          # the float32 uncertainty of the point the normal is computed at, in EPS L
MARGIN = 16.0           # hit/miss margin m, in EPS L
DERIV_TOL = 1e-4        # relative error of dp_du, dp_dv, dn_du, dn_dv at the returned point

KINDS = ("paraboloid", "spheroid", "hyperboloid")
FAMILIES = ("random", "axial", "focus", "tangent", "on_surface", "near", "far")

#: eccentricities drawn for each plugin (the hyperboloid's 'large' ones included)
ALPHAS = {
    "paraboloid": [1.0],
    "spheroid": [0.0, 1e-7, 1e-3, 0.1, 0.5, 0.8, 0.9, 0.99, 0.999, 0.9999, 0.99999,
                 1 - 1e-6, 1 - 1e-7, 1 - 2.0 ** -25, "uniform"],
    "hyperboloid": [1 + 2.0 ** -24, 1 + 1e-7, 1 + 1e-6, 1.00001, 1.0001, 1.001, 1.01, 1.1,
                    1.5, 2.0, 3.0, 10.0, 100.0, 1e3, 1e4, "uniform"],
}


# ---------------------------------------------------------------------------
# mirrors
# ---------------------------------------------------------------------------

def f32(a):
    return np.asarray(a, np.float64).astype(F32).astype(np.float64)


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def polar_r(alpha, theta):
    """r(theta) = 1 / (1 - alpha cos theta), unit space (theta in radians)."""
    return 1.0 / (1.0 - alpha * np.cos(theta))


def limit_deg(alpha):
    return math.degrees(math.acos(1.0 / alpha)) if alpha >= 1.0 else 0.0


@dataclass
class Case:
    """One mirror: plugin, eccentricity, semi-latus rectum, patch (degrees) and
    to_world (4x4, the float32 matrix Mitsuba receives, in float64)."""
    kind: str
    alpha: float
    ell: float
    tmin: float
    tmax: float
    M: np.ndarray
    A: np.ndarray = field(init=False)
    T: np.ndarray = field(init=False)
    Ainv: np.ndarray = field(init=False)
    s: float = field(init=False)

    def __post_init__(self):
        self.M = f32(self.M)
        self.A, self.T = self.M[:3, :3].copy(), self.M[:3, 3].copy()
        self.Ainv = np.linalg.inv(self.A)
        self.s = float(np.cbrt(np.linalg.det(self.A)))

    @property
    def size(self):
        """Largest distance from the focus over the patch, unit space."""
        return float(polar_r(self.alpha, math.radians(self.tmin)))

    def label(self):
        return (f"{self.kind} a={self.alpha:.9g} l={self.ell:.3g} s={self.s:.3g} "
                f"|T|={np.linalg.norm(self.T):.3g} th=[{self.tmin:.6g},{self.tmax:.6g}]")

    def shape_dict(self):
        d = {"type": self.kind, "semi_latus_rectum": self.ell, "theta_min": self.tmin,
             "theta_max": self.tmax, "to_world": mi.ScalarTransform4f(self.M.tolist())}
        if self.kind != "paraboloid":
            d["eccentricity"] = self.alpha
        return d


def random_case(kind, rng, alpha=None):
    """A seeded random mirror of plugin ``kind``."""
    if alpha is None:
        alpha = ALPHAS[kind][rng.integers(len(ALPHAS[kind]))]
    if alpha == "uniform":
        alpha = float(rng.uniform(0.0, 1.0)) if kind == "spheroid" else float(
            1.0 + 10.0 ** rng.uniform(-3.0, 1.0))
    alpha = float(alpha)
    ell = float(10.0 ** rng.uniform(-2.0, 2.0))
    lim = limit_deg(alpha)
    # theta_min: the far vertex (spheroid), or a rim whose distance from the focus
    # r(theta_min) is log-uniform up to 1e6 (1e4 for the paraboloid's 0.1 degrees)
    if kind == "spheroid" and rng.random() < 0.5:
        tmin = 0.0
    else:
        while True:
            if kind == "spheroid":
                tmin = float(rng.uniform(0.0, 150.0)) if rng.random() < 0.5 else float(
                    10.0 ** rng.uniform(-3.0, 2.0))
            else:
                frac = 10.0 ** rng.uniform(-5.0, -0.3)
                tmin = lim + frac * (180.0 - lim)
            if tmin < 170.0 and polar_r(alpha, math.radians(tmin)) < 1e6 and (
                    tmin > lim if alpha >= 1.0 else True):
                break
    tmax = 180.0 if rng.random() < 0.5 else float(rng.uniform(tmin + 0.5 * (180.0 - tmin), 180.0))
    if tmax <= tmin:
        tmax = 180.0
    M = np.eye(4)
    s = float(10.0 ** rng.uniform(-1.0, 1.0))
    M[:3, :3] = s * random_rotation(rng)
    size_w = s * ell * polar_r(alpha, math.radians(tmin))
    M[:3, 3] = rng.normal(size=3) * size_w * rng.choice([0.0, 0.1, 1.0, 10.0])
    return Case(kind, alpha, ell, tmin, tmax, M)


# ---------------------------------------------------------------------------
# ray families (built in unit space, rounded to float32 in world space)
# ---------------------------------------------------------------------------

def unit_sph(theta, phi):
    st = np.sin(theta)
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta)], axis=-1)


def isotropic(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def patch_points(case, rng, n):
    """Points of the patch (unit space) and their outward unit normals: theta
    uniform, or crowded towards theta_min (the part far from the focus)."""
    t0, t1 = math.radians(case.tmin), math.radians(case.tmax)
    u = rng.uniform(0.0, 1.0, n)
    u = np.where(rng.random(n) < 0.5, u, u ** 4)
    th = t0 + (t1 - t0) * u
    ph = rng.uniform(0.0, 2 * np.pi, n)
    y = unit_sph(th, ph)
    p = y * polar_r(case.alpha, th)[:, None]
    nrm = y - np.array([0.0, 0.0, case.alpha])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return p, nrm


def family_rays(case, family, n, rng):
    """``n`` rays of ``family`` for ``case``: world origins and unit directions,
    float32 values (as float64 arrays)."""
    size = case.size
    a = case.alpha
    q, nq = patch_points(case, rng, n)
    if family == "random":
        o = rng.uniform(-2.0, 2.0, (n, 3)) * size
        d = np.where((rng.random(n) < 0.6)[:, None], q - o, isotropic(rng, n))
    elif family == "axial":
        rho_max = np.max(np.hypot(q[:, 0], q[:, 1])) * 1.2 + 1e-3
        rho = rho_max * rng.uniform(0.0, 1.0, n) ** 2
        rho[rng.random(n) < 0.1] = 0.0
        ph = rng.uniform(0, 2 * np.pi, n)
        z = rng.uniform(-2.0, 2.0, n) * size
        o = np.c_[rho * np.cos(ph), rho * np.sin(ph), z]
        d = np.c_[np.zeros(n), np.zeros(n), rng.choice([-1.0, 1.0], n)]
    elif family == "focus":
        o = isotropic(rng, n) * (size * 10.0 ** rng.uniform(-3.0, 1.0, n))[:, None]
        d = -o
        at = rng.random(n) < 0.15                          # from the focus itself
        o[at] = 0.0
        d[at] = np.where((rng.random(at.sum()) < 0.7)[:, None], q[at], isotropic(rng, at.sum()))
    elif family == "tangent":
        t1 = np.cross(nq, isotropic(rng, n))
        t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
        ang = 10.0 ** rng.uniform(-7.0, -1.0, n) * rng.choice([-1.0, 1.0], n)
        ang[rng.random(n) < 0.25] = 0.0
        d = t1 * np.cos(ang)[:, None] + nq * np.sin(ang)[:, None]
        tau = np.linalg.norm(q, axis=1) * rng.uniform(0.01, 2.0, n)
        o = q - tau[:, None] * d
    elif family == "on_surface":
        o = q
        d = isotropic(rng, n)
    elif family == "near":
        h = np.linalg.norm(q, axis=1) * 10.0 ** rng.uniform(-7.0, -2.0, n) * rng.choice([-1.0, 1.0], n)
        o = q + h[:, None] * nq
        d = isotropic(rng, n)
    elif family == "far":
        dist = size * 10.0 ** rng.uniform(2.0, 5.0, n)
        o = q + isotropic(rng, n) * dist[:, None]
        d = q - o
    else:
        raise ValueError(family)
    o_w = f32((o * case.ell) @ case.A.T + case.T)
    d_w = d @ case.A.T
    d_w = f32(d_w / np.linalg.norm(d_w, axis=1, keepdims=True))
    return o_w, d_w


# ---------------------------------------------------------------------------
# the independent reference (extended precision)
# ---------------------------------------------------------------------------

def to_unit(case, o_w, d_w):
    """World rays -> unit space (longdouble)."""
    Ai = case.Ainv.astype(LD) / LD(case.ell)
    o = (o_w.astype(LD) - case.T.astype(LD)) @ Ai.T
    d = d_w.astype(LD) @ Ai.T
    return o, d


def _f_and_grad(p, alpha):
    """f = |p| - 1 - alpha p_z and grad f (unit space, longdouble)."""
    r = np.maximum(np.sqrt(np.sum(p * p, axis=-1)), LD(1e-300))   # (a point at the focus)
    f = r - 1 - LD(alpha) * p[..., 2]
    g = p / r[..., None]
    g[..., 2] -= LD(alpha)
    return f, g, r


def reference_roots(o, d, alpha, other=False):
    """The (up to two) points where the line o + t d meets the focus's sheet
    ``|p| = 1 + alpha p_z`` (unit space, longdouble): t (N, 2) sorted, NaN for
    none; with ``other``, also the roots on the hyperboloid's other sheet
    ``|p| = -(1 + alpha p_z)`` (N, 2), unpolished."""
    a_ = LD(alpha)
    w0 = 1 + a_ * o[:, 2]
    A = np.sum(d * d, axis=1) - a_ * a_ * d[:, 2] ** 2
    B = np.sum(o * d, axis=1) - a_ * d[:, 2] * w0
    C = np.sum(o * o, axis=1) - w0 * w0
    disc = B * B - A * C
    with np.errstate(all="ignore"):
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        qq = -(B + np.where(B >= 0, sq, -sq))
        r1, r2 = qq / A, C / qq
        both = np.c_[r1, r2]
        both[~np.isfinite(both)] = np.nan
        both[(A == 0) & (B == 0)] = np.nan
        others = np.full_like(both, np.nan)
        # Newton on the unsquared f; roots on the other sheet (1 + alpha p_z < 0) set aside
        for k in range(2):
            t = both[:, k]
            # the sheet first (Newton on f could carry an other-sheet root across
            # when the sheets are close: large alpha near the vertex)
            pre = o + t[:, None] * d
            others[:, k] = np.where((1 + a_ * pre[:, 2]) < 0, t, np.nan)
            t = np.where((1 + a_ * pre[:, 2]) > 0, t, np.nan)
            for _ in range(3):
                p = o + t[:, None] * d
                f, g, _ = _f_and_grad(p, alpha)
                fp = np.sum(g * d, axis=1)
                step = f / fp
                ok = np.isfinite(step) & (np.abs(step) * np.sqrt(np.sum(d * d, axis=1))
                                          < 1e-6 * (np.sqrt(np.sum(p * p, axis=1)) + 1))
                t = np.where(ok, t - step, t)
            p = o + t[:, None] * d
            sheet = (1 + a_ * p[:, 2]) > 0
            both[:, k] = np.where(sheet, t, np.nan)
    both.sort(axis=1)          # NaN last
    if other:
        others.sort(axis=1)
        return both, others
    return both


@dataclass
class Roots:
    """Per ray and root (N, 2): the reference's roots and their classification."""
    t: np.ndarray          # float64 ray parameter (world = unit)
    p_w: np.ndarray        # (N, 2, 3) world point
    n_w: np.ndarray        # (N, 2, 3) world outward unit normal
    cos: np.ndarray        # incidence cosine
    L: np.ndarray          # |o| + |p| + |T|
    cand: np.ndarray       # a root that may count (in the patch or near the rim, t > 0 or near 0)
    robust: np.ndarray     # a root that must count


def classify(case, o_w, d_w, roots_t, o_u, d_u, other_t=None):
    """The reference's roots (focus's sheet, and with ``other_t`` the other
    sheet's) classified, sorted by t: each root's point, normal, incidence,
    L, and whether it is a candidate or a robust hit (module docstring).  For
    alpha > 1 the sheets can be within the margin of each other (a large
    alpha near the vertex, 2/(alpha^2 - 1) apart there, or near the
    asymptotes): there a root of either sheet is ambiguous."""
    N = len(o_w)
    alpha = case.alpha
    sl = case.s * case.ell
    kappa = 1.0 / sl
    dn_w = np.linalg.norm(d_w, axis=1)
    t = roots_t
    n_focus = t.shape[1]
    if other_t is not None:
        t = np.concatenate([t, other_t], axis=1)
    on_focus = np.zeros(t.shape, bool)
    on_focus[:, :n_focus] = True
    order = np.argsort(np.where(np.isfinite(t), t, np.inf), axis=1, kind="stable")
    t = np.take_along_axis(t, order, axis=1)
    on_focus = np.take_along_axis(on_focus, order, axis=1)
    has = np.isfinite(t)
    tt = np.where(has, t, 0)
    p_u = o_u[:, None, :] + tt[..., None] * d_u[:, None, :]
    f, g, r = _f_and_grad(p_u, alpha)
    # world normal: the inverse transpose of the unit -> world map
    n_w = (g @ case.Ainv.astype(LD)).astype(np.float64)
    with np.errstate(all="ignore"):
        n_w /= np.linalg.norm(n_w, axis=-1, keepdims=True)
        p_w = (p_u * LD(case.ell)) @ case.A.astype(LD).T + case.T.astype(LD)
        p_w = p_w.astype(np.float64)
        cos = np.abs(np.einsum("nkj,nj->nk", n_w, d_w)) / dn_w[:, None]
        L = (np.linalg.norm(o_w, axis=1)[:, None] + np.linalg.norm(p_w, axis=-1)
             + np.linalg.norm(case.T))
        m = MARGIN * EPS * L
        c = np.maximum(cos, 1e-12)
        theta = np.degrees(np.arctan2(np.hypot(p_u[..., 0], p_u[..., 1]), p_u[..., 2])).astype(np.float64)
        in_patch = (theta >= case.tmin) & (theta <= case.tmax)
        near_rim = np.zeros_like(in_patch)
        rho = np.hypot(p_u[..., 0], p_u[..., 1]).astype(np.float64)
        pz = p_u[..., 2].astype(np.float64)
        for b, has_rim in ((case.tmin, case.tmin > 0.0), (case.tmax, case.tmax < 180.0)):
            if not has_rim:
                continue
            tb = math.radians(b)
            rb = polar_r(alpha, tb)
            dist = sl * np.hypot(rho - rb * math.sin(tb), pz - rb * math.cos(tb))
            near_rim |= dist < m / c + m
        near_t0 = np.abs(tt) * dn_w[:, None] < m / c + m
        grazing = cos < np.sqrt(2.0 * m * kappa)
        # the distance to the other sheet (|p| + 1 + alpha p_z = 0: 2 |p| / |p/|p| + alpha e_z|
        # from the focus's) or to the focus's sheet (2 |p| / |p/|p| - alpha e_z| from the other)
        near_sheet = np.zeros_like(in_patch)
        if alpha > 1.0:
            y = p_u / r[..., None]
            n_o = np.sqrt(y[..., 0] ** 2 + y[..., 1] ** 2 + (y[..., 2] + LD(alpha)) ** 2)
            n_f = np.sqrt(y[..., 0] ** 2 + y[..., 1] ** 2 + (y[..., 2] - LD(alpha)) ** 2)
            gap = (2 * r / np.where(on_focus, n_o, n_f)).astype(np.float64) * sl
            near_sheet = gap < 2 * m
    cand = has & (in_patch | near_rim) & ((tt > 0) | near_t0) & (on_focus | near_sheet)
    robust = cand & on_focus & in_patch & (tt > 0) & ~near_t0 & ~near_rim & ~grazing & ~near_sheet
    return Roots(np.where(has, tt.astype(np.float64), np.nan), p_w, n_w, cos, L, cand, robust)


def surface_distance(case, p_w, known=None):
    """Distance (world) of points from the true surface, the nearest surface
    point (world, unit) and the outward normal there (longdouble).  The
    distance is |p - q| for q the point's projection onto the surface (three
    Newton steps on f along its gradient) where q is on it, an upper bound that
    is the distance for points near the surface; else the first-order f /
    |grad f| (a point many curvature radii away: a ray origin far beyond the
    float32 resolution of the mirror), capped by the distance to any of the
    surface points ``known`` (N, k, 3), world (the reference's roots)."""
    Ai = case.Ainv.astype(LD) / LD(case.ell)
    p = (p_w.astype(LD) - case.T.astype(LD)) @ Ai.T
    f0, g0, _ = _f_and_grad(p, case.alpha)
    q = p.copy()
    with np.errstate(all="ignore"):
        for _ in range(3):
            f, g, _ = _f_and_grad(q, case.alpha)
            q = q - (f / np.sum(g * g, axis=-1))[..., None] * g
        fq, gq, rq = _f_and_grad(q, case.alpha)
        on = np.abs(fq) / np.sqrt(np.sum(gq * gq, axis=-1)) <= LD(1e-12) * (rq + 1)
        first = np.abs(f0) / np.sqrt(np.sum(g0 * g0, axis=-1))
        d_u = np.where(on, np.sqrt(np.sum((p - q) ** 2, axis=-1)), first)
    n_w = (gq @ case.Ainv.astype(LD)).astype(np.float64)
    n_w /= np.linalg.norm(n_w, axis=-1, keepdims=True)
    q_w = ((q * LD(case.ell)) @ case.A.astype(LD).T + case.T.astype(LD)).astype(np.float64)
    d = d_u.astype(np.float64) * case.s * case.ell
    if known is not None:
        with np.errstate(invalid="ignore"):
            gap = np.linalg.norm(known - p_w[:, None, :], axis=-1)
        d = np.minimum(d, np.min(np.where(np.isfinite(gap), gap, np.inf), axis=1))
    return d, q_w, n_w, q


def sheet_gaps(case, q_u, p_w):
    """For points q_u (unit, longdouble) of the focus's sheet: the distance
    (world) to the hyperboloid's other sheet, 2 |q| / |q/|q| + alpha e_z|; and
    for world points p_w, their first-order distance to the other sheet."""
    a = LD(case.alpha)
    r = np.sqrt(np.sum(q_u * q_u, axis=-1))
    y = q_u / r[..., None]
    n_o = np.sqrt(y[..., 0] ** 2 + y[..., 1] ** 2 + (y[..., 2] + a) ** 2)
    gap = (2 * r / n_o).astype(np.float64) * case.s * case.ell
    Ai = case.Ainv.astype(LD) / LD(case.ell)
    p = (p_w.astype(LD) - case.T.astype(LD)) @ Ai.T
    rp = np.sqrt(np.sum(p * p, axis=-1))
    g = p / rp[..., None]
    g[..., 2] += a
    d_o = (np.abs(rp + 1 + a * p[..., 2]) / np.sqrt(np.sum(g * g, axis=-1))).astype(np.float64)
    return gap, d_o * case.s * case.ell


def derivatives_at(case, q):
    """dp/du, dp/dv, dn/du, dn/dv (world) of the plugins' parameterisation
    uv = (phi / 2 pi, (theta - theta_min)/(theta_max - theta_min)) at unit-space
    surface points q (longdouble), from the polar form."""
    a = LD(case.alpha)
    rho = np.hypot(q[:, 0], q[:, 1])
    r = np.sqrt(np.sum(q * q, axis=1))
    c, s = q[:, 2] / r, rho / r
    pole = rho == 0
    cp = np.where(pole, 1, q[:, 0] / np.where(pole, 1, rho))
    sp = np.where(pole, 0, q[:, 1] / np.where(pole, 1, rho))
    qf = 1 - a * c
    Nn = np.sqrt(1 - 2 * a * c + a * a)
    dth = LD(math.radians(case.tmax - case.tmin))
    two_pi = 2 * LD(np.pi)
    z = np.zeros_like(r)
    dp_dphi = np.stack([-q[:, 1], q[:, 0], z], axis=1)
    mer = np.stack([(c - a) * cp, (c - a) * sp, -s], axis=1)
    dp_dth = mer * (r * r)[:, None]
    y = q / r[:, None]
    dn_dphi = np.stack([-y[:, 1], y[:, 0], z], axis=1) / Nn[:, None]
    dn_dth = mer * (qf / Nn ** 3)[:, None]
    A = case.A.astype(LD) * LD(case.ell)
    R = case.A.astype(LD) / LD(case.s)
    out = [(dp_dphi @ A.T) * two_pi, (dp_dth @ A.T) * dth,
           (dn_dphi @ R.T) * two_pi, (dn_dth @ R.T) * dth]
    return [o.astype(np.float64) for o in out], (rho / r).astype(np.float64)


# ---------------------------------------------------------------------------
# tracing through the plugins
# ---------------------------------------------------------------------------

def all_flags():
    return mi.RayFlags.All | mi.RayFlags.dNSdUV | mi.RayFlags.dNGdUV


FIELDS = ("p", "n", "uv", "dp_du", "dp_dv", "dn_du", "dn_dv")


def trace(obj, o, d):
    """Intersect world rays with a scene (Embree's path: packets in the LLVM
    variants) or a shape (shape.ray_intersect: Dr.Jit's arrays) in the current
    variant; float64 arrays."""
    N = len(o)
    flags = all_flags()
    if isinstance(obj, mi.Scene):
        hit = lambda ray: obj.ray_intersect(ray, int(flags), False)     # noqa: E731
    else:
        hit = lambda ray: obj.ray_intersect(ray, flags)                # noqa: E731
    if mi.variant().startswith("scalar"):
        out = {k: np.empty((N, 3)) for k in FIELDS}
        out["uv"] = np.empty((N, 2))
        out["t"], out["valid"] = np.empty(N), np.empty(N, bool)
        for i in range(N):
            si = hit(mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i])))
            out["valid"][i] = bool(si.is_valid())
            out["t"][i] = si.t
            for k in FIELDS:
                out[k][i] = getattr(si, k)
        return out
    ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o.T, F32)),
                   mi.Vector3f(np.ascontiguousarray(d.T, F32)))
    si = hit(ray)
    out = dict(valid=np.array(si.is_valid()), t=np.array(si.t, np.float64))
    for k in FIELDS:
        out[k] = np.array(getattr(si, k), np.float64).T
    return out


# ---------------------------------------------------------------------------
# evaluation
# ---------------------------------------------------------------------------

METRICS = ("backward_surface", "backward_ray", "forward_p", "forward_t", "normal", "normal_ref",
           "normal_abs", "deriv")
METRIC_DOC = {
    "backward_surface": "dist(si.p, surface) / (EPS L)",
    "backward_ray": "dist(si.p, ray) / (EPS L)",
    "forward_p": "|si.p - p_ref| cos_inc / (EPS L)",
    "forward_t": "|si.t - t_ref| |d| cos_inc / (EPS L)",
    "normal": "angle(si.n, n(proj si.p)) - kappa K_NORMAL EPS L, rad",
    "normal_ref": "angle(si.n, n_ref) - kappa (|si.p - p_ref| + K_NORMAL EPS L), rad",
    "normal_abs": "angle(si.n, n(proj si.p)) where kappa EPS L <= 1e-6, rad",
    "deriv": "max rel. error of dp_du, dp_dv, dn_du, dn_dv at proj si.p",
    "unresolved": "hits whose float32 data do not resolve the mirror (K_POINT EPS L > s ell; "
                  "held to the same bounds): their count and largest backward error in EPS L",
}
LIMITS = {"backward_surface": K_POINT, "backward_ray": K_POINT, "forward_p": K_FORWARD,
          "forward_t": K_FORWARD, "normal": NORMAL_TOL, "normal_ref": NORMAL_TOL,
          "normal_abs": NORMAL_TOL,
          "deriv": DERIV_TOL}


def _angle(a, b):
    """Angle between unit vectors, accurate for small angles."""
    return 2.0 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


class Where(str):
    """A worst case's description, with what reproduces it (the case and the ray)."""

    def __new__(cls, text, case=None, o=None, d=None):
        s = super().__new__(cls, text)
        s.case, s.o, s.d = case, o, d
        return s


@dataclass
class Tally:
    """Worst errors and counts of one (plugin, family, variant)."""
    rays: int = 0
    hits: int = 0                 # robust hits compared
    unresolved: int = 0           # hits whose float32 data do not resolve the mirror
    ambiguous: int = 0            # rays with an ambiguous root before/instead of a robust one
    false_miss: int = 0
    false_hit: int = 0
    wrong_root: int = 0
    nan: int = 0
    worst: dict = field(default_factory=dict)      # metric -> (value, description)

    def note(self, metric, values, describe):
        if values.size == 0:
            return
        bad = ~np.isfinite(values)
        i = int(np.flatnonzero(bad)[0]) if bad.any() else int(np.argmax(values))
        v = float(values[i])
        if metric not in self.worst or v > self.worst[metric][0] or not math.isfinite(v):
            self.worst[metric] = (v, describe(i))

    def merge(self, other):
        for k in ("rays", "hits", "unresolved", "ambiguous", "false_miss", "false_hit",
                  "wrong_root", "nan"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        for k, (v, d) in other.worst.items():
            if k not in self.worst or v > self.worst[k][0] or not math.isfinite(v):
                self.worst[k] = (v, d)

    @property
    def disagreements(self):
        return self.false_miss + self.false_hit + self.wrong_root

    def failures(self):
        out = []
        if self.disagreements:
            out.append(f"{self.disagreements} hit/miss disagreements")
        if self.nan:
            out.append(f"{self.nan} non-finite values")
        for k, lim in LIMITS.items():
            if k in self.worst and not (self.worst[k][0] <= lim):
                out.append(f"{k} {self.worst[k][0]:.3g} > {lim:g}")
        return out


def evaluate(case, family, o_w, d_w, out, describe_prefix=""):
    """Compare one batch's plugin output with the reference: a Tally."""
    N = len(o_w)
    tal = Tally(rays=N)
    o_u, d_u = to_unit(case, o_w, d_w)
    rt, rt_other = reference_roots(o_u, d_u, case.alpha, other=True)
    R = classify(case, o_w, d_w, rt, o_u, d_u, other_t=rt_other)
    dn_w = np.linalg.norm(d_w, axis=1)
    valid = out["valid"].astype(bool)
    # non-finite values: in a hit's fields, or a miss with a finite t
    bad = np.zeros(N, bool)
    for k in FIELDS:
        bad |= valid & ~np.all(np.isfinite(out[k]), axis=1)
    bad |= valid & ~np.isfinite(out["t"])
    bad |= ~valid & np.isfinite(out["t"])
    tal.nan = int(bad.sum())

    # the expected root: the first robust one; an ambiguous root before it may be taken
    tt = np.where(np.isfinite(R.t), R.t, np.inf)
    first_robust = np.where(np.any(R.robust, axis=1), np.argmax(R.robust, axis=1), -1)
    has_robust = first_robust >= 0
    t_exp = np.where(has_robust, tt[np.arange(N), np.maximum(first_robust, 0)], np.inf)
    allowed = R.cand & (tt <= t_exp[:, None])
    allowed[np.arange(N), np.maximum(first_robust, 0)] |= has_robust
    ambiguous_before = np.any(allowed & ~R.robust, axis=1)
    tal.ambiguous = int((ambiguous_before | (~has_robust & np.any(R.cand, axis=1))).sum())

    # the plugin's hit matched to the nearest candidate root (in t)
    t_p = np.where(valid, out["t"], np.nan)
    with np.errstate(invalid="ignore"):
        gap = np.abs(t_p[:, None] - np.where(R.cand, R.t, np.nan)) * dn_w[:, None]
    gap = np.where(np.isfinite(gap), gap, np.inf)
    k_near = np.argmin(gap, axis=1)
    g_near = gap[np.arange(N), k_near]
    matched_allowed = allowed[np.arange(N), k_near] & np.isfinite(g_near)
    is_expected = has_robust & (k_near == first_robust) & np.isfinite(g_near)

    # backward errors of every hit (ambiguous ones too): on the surface, on the ray
    roots_w = np.where(np.isfinite(R.t)[..., None], R.p_w, np.nan)
    dist_s, q_w, n_q, q_u = surface_distance(case, out["p"], known=roots_w)
    rel = out["p"] - o_w
    cr = np.cross(rel, d_w) / dn_w[:, None]
    dist_r = np.linalg.norm(cr, axis=1)
    L_p = np.linalg.norm(o_w, axis=1) + np.linalg.norm(out["p"], axis=1) + np.linalg.norm(case.T)
    # a hit the reference lacks is excused when its own point is grazing / at the rim / at t ~ 0
    with np.errstate(all="ignore"):
        cos_p = np.abs(np.sum(n_q * d_w, axis=1)) / dn_w
        m_p = MARGIN * EPS * L_p
        grazing_p = cos_p < np.sqrt(2.0 * m_p / (case.s * case.ell))
        th_p = np.degrees(np.arctan2(np.hypot(q_u[:, 0], q_u[:, 1]), q_u[:, 2])).astype(np.float64)
        rim_p = np.zeros(N, bool)
        rho = np.hypot(q_u[:, 0], q_u[:, 1]).astype(np.float64)
        pz = q_u[:, 2].astype(np.float64)
        for b, has_rim in ((case.tmin, case.tmin > 0.0), (case.tmax, case.tmax < 180.0)):
            if has_rim:
                tb = math.radians(b)
                rb = polar_r(case.alpha, tb)
                rim_p |= case.s * case.ell * np.hypot(rho - rb * math.sin(tb), pz - rb * math.cos(tb)) \
                    < m_p / np.maximum(cos_p, 1e-12) + m_p
        t0_p = np.abs(out["t"]) * dn_w < m_p / np.maximum(cos_p, 1e-12) + m_p
        sheet_p = np.zeros(N, bool)
        if case.alpha > 1.0:
            # the other sheet within 2 m of the point (see classify), and the
            # backward error to the nearer sheet (an ambiguous hit may be on either)
            gap_o, d_o = sheet_gaps(case, q_u, out["p"])
            sheet_p = gap_o < 2 * m_p
            dist_s = np.where(sheet_p, np.minimum(dist_s, d_o), dist_s)
    excused = grazing_p | rim_p | t0_p | sheet_p

    # disagreements
    false_miss = ~valid & has_robust
    hit_unmatched = valid & ~matched_allowed
    false_hit = hit_unmatched & ~has_robust & ~excused
    wrong_root = hit_unmatched & has_robust & ~excused
    # a hit on a later robust root while the expected one was skipped
    tal.false_miss = int(false_miss.sum())
    tal.false_hit = int(false_hit.sum())
    tal.wrong_root = int(wrong_root.sum())

    def describe(i):
        return Where(f"{describe_prefix}{case.label()} ray o={np.array2string(o_w[i], precision=6)} "
                     f"d={np.array2string(d_w[i], precision=6)}", case, o_w[i], d_w[i])

    for name, mask in (("false_miss", false_miss), ("false_hit", false_hit), ("wrong_root", wrong_root)):
        if mask.any():
            i = int(np.flatnonzero(mask)[0])
            tal.worst.setdefault("first_" + name, (float(mask.sum()), describe(i)))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        tal.worst.setdefault("first_nan", (float(bad.sum()), describe(i)))

    hv_all = valid & np.all(np.isfinite(out["p"]), axis=1)
    # every hit is held to the bounds; those whose float32 data do not resolve
    # the mirror's smallest curvature radius s ell (K_POINT EPS L > s ell: the
    # bound is looser than the mirror) are also counted apart (column 'unresolved')
    resolved = K_POINT * EPS * L_p <= case.s * case.ell
    hv = hv_all
    un = hv_all & ~resolved
    tal.unresolved = int(un.sum())
    with np.errstate(all="ignore"):
        e_un = np.maximum(dist_s, dist_r) / (EPS * L_p)
    tal.note("unresolved", e_un[un], lambda j: describe(np.flatnonzero(un)[j]))
    with np.errstate(all="ignore"):
        e_surf = np.where(hv, dist_s / (EPS * L_p), np.nan)
        e_ray = np.where(hv, dist_r / (EPS * L_p), np.nan)
        kappa = 1.0 / (case.s * case.ell)
        n_p = out["n"] / np.linalg.norm(out["n"], axis=1, keepdims=True)
        ang_q = _angle(n_p, n_q)
        e_n = np.where(hv, ang_q - kappa * K_NORMAL * EPS * L_p, np.nan)
        placed = hv & (kappa * EPS * L_p <= 1e-6)
    tal.note("backward_surface", e_surf[hv], lambda j: describe(np.flatnonzero(hv)[j]))
    tal.note("backward_ray", e_ray[hv], lambda j: describe(np.flatnonzero(hv)[j]))
    tal.note("normal", e_n[hv], lambda j: describe(np.flatnonzero(hv)[j]))
    tal.note("normal_abs", ang_q[placed], lambda j: describe(np.flatnonzero(placed)[j]))

    # derivatives at the returned point (away from the pole for dp_dv, dn_dv)
    (dpu, dpv, dnu, dnv), sin_t = derivatives_at(case, q_u)
    with np.errstate(all="ignore"):
        sp = np.linalg.norm(dpu, axis=1) + np.linalg.norm(dpv, axis=1)
        sn = np.linalg.norm(dnu, axis=1) + np.linalg.norm(dnv, axis=1)
        off_pole = sin_t > 1e-3
        # only where the point itself is known to 1e-6 of its distance from the
        # axis (the derivatives turn with phi: a float32 hit within K EPS L of
        # the exact one, a far origin's or one near a pole, has derivatives
        # that differ by that much relative to rho)
        rho_w = np.hypot(q_u[:, 0], q_u[:, 1]).astype(np.float64) * case.s * case.ell
        sharp = K_POINT * EPS * L_p <= 1e-6 * rho_w
        e_d = np.maximum.reduce([
            np.linalg.norm(out["dp_du"] - dpu, axis=1) / sp,
            np.where(off_pole, np.linalg.norm(out["dp_dv"] - dpv, axis=1) / sp, 0.0),
            np.linalg.norm(out["dn_du"] - dnu, axis=1) / sn,
            np.where(off_pole, np.linalg.norm(out["dn_dv"] - dnv, axis=1) / sn, 0.0)])
    hd = hv & sharp
    tal.note("deriv", e_d[hd], lambda j: describe(np.flatnonzero(hd)[j]))

    # forward errors of the robust hits
    e = is_expected & hv
    tal.hits = int(e.sum())
    idx = np.flatnonzero(e)
    k = first_robust[idx]
    p_ref = R.p_w[idx, k]
    c_ref = R.cos[idx, k]
    L_ref = R.L[idx, k]
    with np.errstate(all="ignore"):
        fp = np.linalg.norm(out["p"][idx] - p_ref, axis=1)
        e_fp = fp * c_ref / (EPS * L_ref)
        e_ft = np.abs(out["t"][idx] - R.t[idx, k]) * dn_w[idx] * c_ref / (EPS * L_ref)
        e_nr = _angle(n_p[idx], R.n_w[idx, k]) - kappa * (fp + K_NORMAL * EPS * L_ref)
    tal.note("forward_p", e_fp, lambda j: describe(idx[j]))
    tal.note("forward_t", e_ft, lambda j: describe(idx[j]))
    tal.note("normal_ref", e_nr, lambda j: describe(idx[j]))
    return tal


# ---------------------------------------------------------------------------
# the catadioptric sensor
# ---------------------------------------------------------------------------

SENSOR_RIGS = ("para", "para_wide", "hyper", "ellipsoidal", "ortho_conic", "displaced")


def random_sensor_case(rig, rng, res=(64, 48)):
    """(Case, extra sensor properties, camera) of a random rig: ``para`` (the
    para-catadioptric camera, theta_min 20-80 degrees), ``para_wide`` (theta_min
    0.1-10 degrees: hits far from the focus), ``hyper`` and ``ellipsoidal`` (the
    pinhole at the second focus), ``ortho_conic`` (an orthographic camera, alpha !=
    1) and ``displaced`` (a pinhole off the second focus).  Width and fov are
    given explicitly (the mirror about filling the image) so that the camera rays
    are known here."""
    from raycga.geometry.mirror import ConicMirror
    aspect = res[1] / res[0]
    if rig in ("para", "para_wide"):
        alpha = 1.0
        tmin = float(rng.uniform(20.0, 80.0)) if rig == "para" else float(10.0 ** rng.uniform(-1.0, 1.0))
    elif rig == "hyper" or (rig == "displaced" and rng.random() < 0.5):
        alphas = [a for a in ALPHAS["hyperboloid"] if a != "uniform"]
        alpha = float(alphas[rng.integers(len(alphas))])
        lim = limit_deg(alpha)
        while True:
            tmin = lim + 10.0 ** rng.uniform(-3.0, -0.5) * (180.0 - lim)
            if polar_r(alpha, math.radians(tmin)) < 1e6 and tmin > lim:
                break
    elif rig == "ortho_conic":
        alpha = float(rng.choice([0.0, 0.5, 0.99, 0.9999, 1.0001, 1.5, 10.0]))
        lim = limit_deg(alpha)
        tmin = lim + 10.0 ** rng.uniform(-2.0, -0.5) * (180.0 - lim) if alpha >= 1 else \
            float(rng.uniform(60.0, 120.0))
    else:
        alphas = [a for a in ALPHAS["spheroid"] if a != "uniform" and 0.0 < a <= 0.9999]
        alpha = float(alphas[rng.integers(len(alphas))])
        tmin = float(rng.uniform(90.0, 150.0)) if rig == "ellipsoidal" else float(rng.uniform(30.0, 150.0))
    ell = float(10.0 ** rng.uniform(-2.0, 2.0))
    M = np.eye(4)
    s = float(10.0 ** rng.uniform(-1.0, 1.0))
    M[:3, :3] = s * random_rotation(rng)
    M[:3, 3] = rng.normal(size=3) * s * ell * rng.choice([0.0, 1.0, 10.0])
    case = Case("catadioptric", alpha, ell, tmin, 180.0, M)
    mirror = ConicMirror(alpha, ell, tmin, 180.0)
    extra = {}
    if rig in ("para", "para_wide", "ortho_conic"):
        if rig == "ortho_conic":
            extra["camera"] = "orthographic"
        width = 2.0 * mirror.unit_extent()[0] * float(rng.uniform(0.8, 1.3))
        extra["width"] = width
        cam = dict(perspective=False, width=width, aspect=aspect)
    else:
        f2 = 2.0 * alpha / abs(1.0 - alpha * alpha)          # unit space
        c = np.array([0.0, 0.0, f2 if alpha < 1 else -f2])
        if rig == "displaced":
            c = c + rng.normal(size=3) * 0.05 * max(1.0, abs(c[2]))
        try:
            fov = mirror.default_fov(c * ell) * float(rng.uniform(0.8, 1.1))
        except ValueError:
            fov = 90.0
        fov = min(fov, 170.0)
        extra["camera_position"] = mi.ScalarPoint3f(*(c * ell))
        extra["fov"] = fov
        cam = dict(perspective=True, c=c, fov=fov, aspect=aspect)
    return case, extra, cam


def sensor_rays(case, cam, pos):
    """The camera rays (unit space, float64) of film positions ``pos`` (N, 2),
    as catadioptric.cpp defines them (a W x H film, no crop)."""
    if cam["perspective"]:
        th = math.tan(0.5 * math.radians(cam["fov"]))
        xc = (2.0 * pos[:, 0] - 1.0) * th
        yc = (2.0 * pos[:, 1] - 1.0) * th * cam["aspect"]
        look = 1.0 if cam["c"][2] < 0 else -1.0
        d = np.c_[xc, yc * look, np.full(len(pos), look)]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.broadcast_to(cam["c"], d.shape).copy()
        return o, d
    w = cam["width"] / case.ell
    z0 = polar_r(case.alpha, math.radians(case.tmax)) * math.cos(math.radians(case.tmax))
    o = np.c_[(pos[:, 0] - 0.5) * w, (pos[:, 1] - 0.5) * w * cam["aspect"],
              np.full(len(pos), z0 - 1.0)]
    d = np.broadcast_to([0.0, 0.0, 1.0], o.shape).copy()
    return o, d


def sample_sensor(sensor, pos):
    if mi.variant().startswith("scalar"):
        res = [sensor.sample_ray(0.0, 0.5, mi.Point2f(*p), mi.Point2f(0.5, 0.5)) for p in pos]
        o = np.array([np.array(r.o) for r, _ in res], np.float64)
        d = np.array([np.array(r.d) for r, _ in res], np.float64)
        w = np.array([np.array(wt)[0] for _, wt in res], np.float64)
        return o, d, w
    ray, wt = sensor.sample_ray(0.0, 0.5, mi.Point2f(np.ascontiguousarray(pos.T, F32)),
                                mi.Point2f(0.5, 0.5))
    return (np.array(ray.o, np.float64).T, np.array(ray.d, np.float64).T,
            np.array(wt, np.float64)[0])


def evaluate_sensor(case, cam, sensor, pos, describe_prefix=""):
    """The sensor's rays against the reference: the reflected ray's origin is
    the reference hit of the camera ray (forward), on the surface and on the
    camera ray (backward), and its direction the reflection in the true normal
    at that origin ('normal') and at the reference hit ('normal_ref')."""
    N = len(pos)
    tal = Tally(rays=N)
    pos = f32(pos)
    o_r, d_r, w = sample_sensor(sensor, pos)
    o_c, d_c = sensor_rays(case, cam, pos)
    # the camera ray in world space, with the unit-space parameter t
    o_cw = (o_c * case.ell) @ case.A.T + case.T
    d_cw = (d_c * case.ell) @ case.A.T
    u_cw = d_cw / np.linalg.norm(d_cw, axis=1, keepdims=True)
    o_u, d_u = o_c.astype(LD), d_c.astype(LD)
    rt, rt_other = reference_roots(o_u, d_u, case.alpha, other=True)
    R = classify(case, o_cw, d_cw, rt, o_u, d_u, other_t=rt_other)
    ar = np.arange(N)
    first = np.where(np.any(R.cand, axis=1), np.argmax(R.cand, axis=1), -1)
    has = first >= 0
    fi = np.maximum(first, 0)
    rob = has & R.robust[ar, fi]
    p_ref, n_ref = R.p_w[ar, fi], R.n_w[ar, fi]
    # seen from the camera's side: from outside the conic the ray runs against n
    side = np.sign(np.linalg.norm(o_c, axis=1) - (1.0 + case.alpha * o_c[:, 2]))
    expect = has & (np.sum(u_cw * n_ref, axis=1) * side < 0)
    r_ref = u_cw - 2.0 * np.sum(u_cw * n_ref, axis=1)[:, None] * n_ref
    amb = ~rob
    if np.any(side < 0):
        # a camera inside: the reflected ray must not meet the patch again (its other
        # root than the start point)
        start = np.where(expect[:, None], p_ref, case.T)
        oo, dd = to_unit(case, start, r_ref)
        rt2 = reference_roots(oo, dd, case.alpha)
        R2 = classify(case, start, r_ref, rt2, oo, dd)
        other = np.argmax(np.where(np.isfinite(R2.t), np.abs(R2.t), -1.0), axis=1)
        again_rob = R2.robust[ar, other]
        amb |= R2.cand[ar, other] & ~again_rob
        expect &= ~again_rob
    got = w > 0
    tal.ambiguous = int((amb & has).sum())
    fm, fh = expect & ~got & ~amb, got & ~expect & ~amb
    tal.false_miss, tal.false_hit = int(fm.sum()), int(fh.sum())
    bad = ~np.all(np.isfinite(o_r), axis=1) | ~np.all(np.isfinite(d_r), axis=1) | ~np.isfinite(w)
    tal.nan = int(bad.sum())

    def describe(i):
        return Where(f"{describe_prefix}{case.label()} cam={cam.get('c', 'ortho')} "
                     f"pos={np.array2string(pos[i], precision=7)}", case, pos[i], None)

    for name, mask in (("false_miss", fm), ("false_hit", fh), ("nan", bad)):
        if mask.any():
            i = int(np.flatnonzero(mask)[0])
            tal.worst.setdefault("first_" + name, (float(mask.sum()), describe(i)))
    h = got & expect & np.all(np.isfinite(o_r), axis=1)
    idx = np.flatnonzero(h & rob)
    hv = np.flatnonzero(h)
    tal.hits = int(len(idx))
    L = np.linalg.norm(o_cw, axis=1) + np.linalg.norm(p_ref, axis=1) + np.linalg.norm(case.T)
    kappa = 1.0 / (case.s * case.ell)
    with np.errstate(all="ignore"):
        roots_w = np.where(np.isfinite(R.t)[..., None], R.p_w, np.nan)
        dist_s, q_w, n_q, q_u = surface_distance(case, o_r, known=roots_w)
        tal.note("backward_surface", dist_s[hv] / (EPS * L[hv]), lambda j: describe(hv[j]))
        cr = np.linalg.norm(np.cross(o_r - o_cw, u_cw), axis=1)
        tal.note("backward_ray", cr[hv] / (EPS * L[hv]), lambda j: describe(hv[j]))
        fp = np.linalg.norm(o_r - p_ref, axis=1)
        tal.note("forward_p", (fp * R.cos[ar, fi] / (EPS * L))[idx], lambda j: describe(idx[j]))
        dr_u = d_r / np.linalg.norm(d_r, axis=1, keepdims=True)
        r_q = u_cw - 2.0 * np.sum(u_cw * n_q, axis=1)[:, None] * n_q
        e_r = _angle(dr_u, r_q) - 2 * kappa * K_NORMAL * EPS * L
        tal.note("normal", e_r[hv], lambda j: describe(hv[j]))
        placed = hv[kappa * EPS * L[hv] <= 1e-6]
        tal.note("normal_abs", _angle(dr_u, r_q)[placed], lambda j: describe(placed[j]))
        e_rr = _angle(dr_u, r_ref) - 2 * kappa * (fp + K_NORMAL * EPS * L)
        tal.note("normal_ref", e_rr[idx], lambda j: describe(idx[j]))
    return tal


def sensor_dict(case, extra, res=(64, 48)):
    d = {"type": "catadioptric", "eccentricity": case.alpha, "semi_latus_rectum": case.ell,
         "theta_min": case.tmin, "theta_max": case.tmax,
         "to_world": mi.ScalarTransform4f(case.M.tolist()),
         "film": {"type": "hdrfilm", "width": res[0], "height": res[1]}}
    d.update(extra)
    return d


# ---------------------------------------------------------------------------
# driver
# ---------------------------------------------------------------------------

def fuzz_shapes(kind, variant, n_rays, batch, seed, families=FAMILIES, log=None):
    """Tallies per family for ``n_rays`` rays of plugin ``kind`` in ``variant``."""
    mi.set_variant(variant)
    rng = np.random.default_rng([seed, KINDS.index(kind), 0 if variant.startswith("llvm") else 1])
    tallies = {f: Tally() for f in families}
    per_family = max(1, n_rays // len(families))
    for fam in families:
        done = 0
        while done < per_family:
            n = min(batch, per_family - done)
            case = random_case(kind, rng)
            scene = mi.load_dict({"type": "scene", "m": case.shape_dict()})
            o, d = family_rays(case, fam, n, rng)
            out = trace(scene, o, d)
            tallies[fam].merge(evaluate(case, fam, o, d, out, describe_prefix=f"[{fam}] "))
            done += n
        if log:
            log(f"  {variant} {kind:<11} {fam:<10} {per_family:>9} rays: "
                + (", ".join(tallies[fam].failures()) or "ok"))
    return tallies


def fuzz_sensor(variant, n_rays, batch, seed, log=None):
    mi.set_variant(variant)
    rng = np.random.default_rng([seed, 7, 0 if variant.startswith("llvm") else 1])
    tallies = {r: Tally() for r in SENSOR_RIGS}
    per_rig = max(1, n_rays // len(SENSOR_RIGS))
    for rig in SENSOR_RIGS:
        done = 0
        while done < per_rig:
            n = min(batch, per_rig - done)
            case, extra, cam = random_sensor_case(rig, rng)
            try:
                sensor = mi.load_dict(sensor_dict(case, extra))
            except RuntimeError:
                continue                        # e.g. no part of the mirror in view
            pos = rng.uniform(0.0, 1.0, (n, 2))
            tallies[rig].merge(evaluate_sensor(case, cam, sensor, pos, describe_prefix=f"[{rig}] "))
            done += n
        if log:
            log(f"  {variant} sensor      {rig:<11} {per_rig:>9} rays: "
                + (", ".join(tallies[rig].failures()) or "ok"))
    return tallies


def table(results):
    """Markdown table: one row per (variant, mirror, family)."""
    head = ("| variant | mirror | family | rays | robust hits | ambiguous | disagreements "
            "(miss/hit/root) | non-finite | backward surface | backward ray | forward p "
            "| forward t | normal (rad) | normal vs ref (rad) | normal, well placed (rad) "
            "| derivatives | unresolved hits: count, worst backward |")
    lines = [head, "|" + "---|" * 17]
    for (variant, kind, fam), t in results.items():
        def g(k, spec=".2f"):
            if k not in t.worst:
                return "–"
            v = t.worst[k][0]
            return format(v, spec) if math.isfinite(v) else str(v)
        lines.append(
            f"| {variant} | {kind} | {fam} | {t.rays} | {t.hits} | {t.ambiguous} | "
            f"{t.disagreements} ({t.false_miss}/{t.false_hit}/{t.wrong_root}) | {t.nan} | "
            f"{g('backward_surface')} | {g('backward_ray')} | {g('forward_p')} | {g('forward_t')} | "
            f"{g('normal', '.2e')} | {g('normal_ref', '.2e')} | {g('normal_abs', '.2e')} | "
            f"{g('deriv', '.2e')} | {t.unresolved}, {g('unresolved', '.1f')} |")
    return "\n".join(lines)


def worst_cases(results):
    out = []
    for (variant, kind, fam), t in results.items():
        for k in ("forward_p", "backward_surface", "normal", "first_false_miss", "first_false_hit",
                  "first_wrong_root", "first_nan"):
            if k in t.worst and (k.startswith("first") or t.worst[k][0] > 0.5 * LIMITS.get(k, 0)):
                out.append(f"- {variant} {kind} {fam} {k} = {t.worst[k][0]:.3g}: {t.worst[k][1]}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rays", type=float, default=1e7, help="llvm_ad_rgb rays per mirror type")
    ap.add_argument("--scalar-rays", type=float, default=2e4, help="scalar_rgb rays per mirror type")
    ap.add_argument("--sensor-rays", type=float, default=1e6, help="llvm_ad_rgb sensor rays")
    ap.add_argument("--batch", type=int, default=1 << 17)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variants", default="llvm_ad_rgb,scalar_rgb")
    ap.add_argument("--kinds", default=",".join(KINDS))
    ap.add_argument("--out", default=None, help="markdown report (default: print only)")
    args = ap.parse_args(argv)
    t_start = time.time()
    log = lambda s: print(s, file=sys.stderr, flush=True)       # noqa: E731
    results = {}
    for variant in args.variants.split(","):
        scalar = variant.startswith("scalar")
        n = int(args.scalar_rays if scalar else args.rays)
        batch = min(args.batch, 1024) if scalar else args.batch
        for kind in args.kinds.split(","):
            for fam, t in fuzz_shapes(kind, variant, n, batch, args.seed, log=log).items():
                results[(variant, kind, fam)] = t
        ns = int(args.scalar_rays / 5 if scalar else args.sensor_rays)
        for rig, t in fuzz_sensor(variant, ns, min(batch, 1 << 16), args.seed, log=log).items():
            results[(variant, "catadioptric", rig)] = t
    elapsed = time.time() - t_start
    failures = [f"{k}: {', '.join(t.failures())}" for k, t in results.items() if t.failures()]
    text = ["# Precision fuzzing of the conic mirror plugins", "",
            f"Command: `python validation/fuzz_mirrors.py "
            + " ".join(a for a in (argv if argv is not None else sys.argv[1:])) + "`", ""]
    try:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        import _common as C
        text += C.machine_facts([f"run time: {elapsed / 60:.1f} min"]) + [""]
    except Exception:                                   # pragma: no cover
        text += [f"- run time: {elapsed / 60:.1f} min", ""]
    text += [
        "Worst errors per family (see the script's docstring for the reference and the bounds). "
        f"EPS = 2^-24, L = |o| + |p| + |T| (world). Bounds: backward (surface, ray) <= {K_POINT:g} EPS L; "
        f"forward (p, t; times the incidence cosine) <= {K_FORWARD:g} EPS L; normal <= {NORMAL_TOL:g} rad "
        f"beyond kappa {K_NORMAL:g} EPS L (at the returned point) or kappa (|p - p_ref| + {K_NORMAL:g} "
        f"EPS L) (against the reference hit), and the raw angle where kappa EPS L <= 1e-6; "
        f"derivatives <= {DERIV_TOL:g} relative; hit/miss margin {MARGIN:g} EPS L. "
        "For the sensor rows 'normal' is the reflected direction's angle from the reflection in "
        "the true normal at its origin, 'normal vs ref' from the reference ray's (allowances doubled). "
        "Negative normal figures: within the allowance by that much.", "",
        table(results), "",
        "Columns: " + "; ".join(f"{k}: {v}" for k, v in METRIC_DOC.items()) + ".", ""]
    wc = worst_cases(results)
    if wc:
        text += ["Where the largest errors (above half their bound) and the first disagreements occur:", ""] + wc + [""]
    text += ["Checks: " + ("all passed." if not failures else "FAILED:"), ""] + [f"- {f}" for f in failures]
    report = "\n".join(text) + "\n"
    if args.out:
        try:
            C.finish(report, Path(args.out))
        except NameError:                               # pragma: no cover
            Path(args.out).write_text(report)
            print(report)
    else:
        print(report)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())

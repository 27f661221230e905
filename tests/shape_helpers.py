"""Helpers shared by the conic mirror shape tests (test_paraboloid.py,
test_conic_shapes.py): float32 tolerance constants, the variant fixture, a
random similarity transform, tracing rays through a shape or a scene in any
variant and collecting the surface interaction as float64 arrays."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import raycga  # noqa: F401  (registers the plugins with Mitsuba)
import mitsuba as mi
import drjit as dr

U = 2.0 ** -24                 # float32 unit roundoff
K = 32.0                       # tolerance multiplier (test_paraboloid.py docstring)
KA = 32.0                      # perturbation (in U L) for the ambiguity test
F32 = np.float32
VARIANTS = ["scalar_rgb", "llvm_ad_rgb"]
def _variant_usable(v):
    if v not in mi.variants():
        return False, f"{v} is not compiled into this Mitsuba"
    if v.startswith("llvm") and not dr.has_backend(dr.JitBackend.LLVM):
        return False, "Dr.Jit's LLVM backend could not be initialised"
    return True, ""


@pytest.fixture(params=VARIANTS)
def variant(request):
    ok, why = _variant_usable(request.param)
    if not ok:
        pytest.skip(why)
    mi.set_variant(request.param)
    return request.param


def set_variant(v):
    ok, why = _variant_usable(v)
    if not ok:
        pytest.skip(why)
    mi.set_variant(v)


def polar_angle_deg(p):
    return np.degrees(np.arctan2(np.hypot(p[..., 0], p[..., 1]), p[..., 2]))


def uv_to_angles(u, v, tmin, tmax):
    return 2 * np.pi * np.asarray(u), np.radians(tmin + np.asarray(v) * (tmax - tmin))


def central_fd(fun, u, v, h=1e-6):
    """Central differences of fun(u, v) (float64) in u and in v."""
    return ((fun(u + h, v) - fun(u - h, v)) / (2 * h),
            (fun(u, v + h) - fun(u, v - h)) / (2 * h))


class Xform:
    """to_world = [s R | T], stored as the float32-rounded matrix that Mitsuba
    actually receives, with its exact float64 inverse."""

    def __init__(self, R=np.eye(3), s=1.0, T=(0.0, 0.0, 0.0)):
        M = np.eye(4)
        M[:3, :3] = s * np.asarray(R, np.float64)
        M[:3, 3] = T
        self.M = M.astype(F32).astype(np.float64)
        self.Minv = np.linalg.inv(self.M)
        self.s = float(np.cbrt(np.linalg.det(self.M[:3, :3])))
        self.R = self.M[:3, :3] / self.s
        self.T = self.M[:3, 3].copy()

    @staticmethod
    def random(rng, scale_range=(0.01, 100.0), trans=5.0):
        R = Rotation.random(random_state=rng).as_matrix()
        s = 10 ** rng.uniform(np.log10(scale_range[0]), np.log10(scale_range[1]))
        T = rng.uniform(-trans, trans, 3) * s
        return Xform(R, s, T)

    def mi(self):
        return mi.ScalarTransform4f(self.M.tolist())

    def point(self, p):
        return p @ self.M[:3, :3].T + self.M[:3, 3]

    def vector(self, v):
        return v @ self.M[:3, :3].T

    def normal(self, n):
        return n @ self.R.T

    def inv_point(self, p):
        return p @ self.Minv[:3, :3].T + self.Minv[:3, 3]

    def inv_vector(self, v):
        return v @ self.Minv[:3, :3].T


def f32(a):
    return np.asarray(a, np.float64).astype(F32).astype(np.float64)


def normalize(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def all_flags():
    """Everything, normal derivatives included (RayFlags.All leaves them out)."""
    return mi.RayFlags.All | mi.RayFlags.dNSdUV | mi.RayFlags.dNGdUV


def intersect(obj, ray):
    """ray_intersect with all_flags() for a shape or a scene."""
    if isinstance(obj, mi.Scene):
        return obj.ray_intersect(ray, int(all_flags()), False)
    return obj.ray_intersect(ray, all_flags())


FIELDS = ("t", "p", "n", "sh_n", "uv", "dp_du", "dp_dv", "dn_du", "dn_dv")
def trace(obj, o, d, maxt=None):
    """Intersect world rays (N,3 arrays) with a shape or scene in the current
    variant; returns a dict of float64 numpy arrays (and 'valid')."""
    o = np.asarray(o, np.float64)
    d = np.asarray(d, np.float64)
    N = len(o)
    mt = np.full(N, np.inf) if maxt is None else np.broadcast_to(maxt, (N,)).astype(np.float64)
    if mi.variant().startswith("scalar"):
        out = {k: np.empty((N, 3)) for k in ("p", "n", "sh_n", "dp_du", "dp_dv", "dn_du", "dn_dv")}
        out["t"], out["uv"], out["valid"] = np.empty(N), np.empty((N, 2)), np.empty(N, bool)
        for i in range(N):
            ray = mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i]))
            if np.isfinite(mt[i]):
                ray.maxt = float(mt[i])
            si = intersect(obj, ray)
            out["valid"][i] = si.is_valid()
            out["t"][i] = si.t
            out["p"][i], out["n"][i], out["sh_n"][i] = si.p, si.n, si.sh_frame.n
            out["uv"][i] = si.uv
            out["dp_du"][i], out["dp_dv"][i] = si.dp_du, si.dp_dv
            out["dn_du"][i], out["dn_dv"][i] = si.dn_du, si.dn_dv
        return out
    ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o.T, F32)),
                   mi.Vector3f(np.ascontiguousarray(d.T, F32)))
    if maxt is not None:
        ray.maxt = mi.Float(np.where(np.isfinite(mt), mt, np.finfo(F32).max).astype(F32))
    si = intersect(obj, ray)
    g = lambda a: np.array(a, np.float64).T  # noqa: E731
    return dict(valid=np.array(si.is_valid()), t=np.array(si.t, np.float64),
                p=g(si.p), n=g(si.n), sh_n=g(si.sh_frame.n), uv=g(si.uv),
                dp_du=g(si.dp_du), dp_dv=g(si.dp_dv), dn_du=g(si.dn_du), dn_dv=g(si.dn_dv))


def trace_valid_only(obj, o, d):
    """ray_test and ray_intersect_preliminary validity/t (current variant)."""
    o, d = np.asarray(o), np.asarray(d)
    if mi.variant().startswith("scalar"):
        test = np.empty(len(o), bool)
        pt = np.empty(len(o))
        for i in range(len(o)):
            ray = mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i]))
            test[i] = obj.ray_test(ray)
            pt[i] = obj.ray_intersect_preliminary(ray).t
        return test, pt
    ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o.T, F32)),
                   mi.Vector3f(np.ascontiguousarray(d.T, F32)))
    return np.array(obj.ray_test(ray)), np.array(obj.ray_intersect_preliminary(ray).t, np.float64)


def assert_finite_hits(out, what=""):
    """No NaN/Inf anywhere in the interaction of a valid hit; misses have t = inf."""
    v = out["valid"]
    for k in FIELDS:
        a = out[k][v]
        bad = ~np.isfinite(a)
        if bad.ndim > 1:
            bad = bad.any(axis=1)
        assert not bad.any(), f"{what}: non-finite si.{k} for {bad.sum()} valid hits"
    assert np.all(np.isinf(out["t"][~v])), f"{what}: a miss with finite t"


def angdiff(a, b):
    """|a - b| on the circle of circumference 1 (for u = phi / 2 pi)."""
    x = np.abs(a - b) % 1.0
    return np.minimum(x, 1.0 - x)


def np_box(box):
    return np.array(box.min, np.float64), np.array(box.max, np.float64)


# ---- the independent reference: the implicit conic |p| = l + alpha p_z, float64


def f_implicit(p, ell, alpha):
    return np.linalg.norm(p, axis=-1) - ell - alpha * p[..., 2]


def ref_normal_local(p, alpha):
    """Outward unit normal from grad f = p/|p| - alpha e_z."""
    g = p / np.linalg.norm(p, axis=-1, keepdims=True)
    g[..., 2] -= alpha
    return g / np.linalg.norm(g, axis=-1, keepdims=True)


def ref_roots(o, d, ell, alpha, iters=200):
    """Both roots t1 <= t2 of f(o + t d) = 0 (NaN where absent) and min f.

    f is convex in t: bisection on the sign of f' gives its minimiser t* (or
    an end of the search interval where f keeps decreasing: a line into the
    hyperboloid's asymptotic cone); if f(t*) <= 0 there is one root on each
    side of t* unless f never becomes positive on that side.
    """
    o = np.asarray(o, np.float64)
    d = np.asarray(d, np.float64)

    def f(t):
        return f_implicit(o + t[:, None] * d, ell, alpha)

    def fprime(t):
        p = o + t[:, None] * d
        r = np.linalg.norm(p, axis=1)
        dot = np.einsum("ij,ij->i", p, d)
        return np.where(r > 0, dot / np.where(r > 0, r, 1.0), 0.0) - alpha * d[:, 2]

    T = 1e7 * (np.linalg.norm(o, axis=1) + ell) / np.linalg.norm(d, axis=1)
    lo, hi = -T.copy(), T.copy()
    for _ in range(iters):
        m = 0.5 * (lo + hi)
        up = fprime(m) > 0
        hi = np.where(up, m, hi)
        lo = np.where(up, lo, m)
    ts = 0.5 * (lo + hi)
    fmin = f(ts)

    def bisect(a, b):
        fa = f(a)
        for _ in range(iters):
            m = 0.5 * (a + b)
            fm = f(m)
            same = (fm > 0) == (fa > 0)
            a, fa = np.where(same, m, a), np.where(same, fm, fa)
            b = np.where(same, b, m)
        return 0.5 * (a + b)

    t1, t2 = bisect(ts, -4 * T), bisect(ts, 4 * T)
    ok1 = (fmin <= 0) & (f(-4 * T) > 0)
    ok2 = (fmin <= 0) & (f(4 * T) > 0)
    return np.where(ok1, t1, np.nan), np.where(ok2, t2, np.nan), fmin


def ref_intersect(o, d, ell, alpha, tmin, tmax, margin, maxt=np.inf):
    """Reference first hit of the patch theta in [tmin, tmax] (degrees).

    o, d: local-frame rays (float64).  ``margin``: local-frame length by
    which the plugin's float32 geometry may be off; rays whose answer a
    perturbation of that size could change are flagged ``ambiguous``.
    theta = 0 (spheroid) and theta = 180 are not edges: the surface is closed
    there.  Returns dict(hit, t, p, n, theta, cos_inc, ambiguous).
    """
    o = np.asarray(o, np.float64)
    d = np.asarray(d, np.float64)
    N = len(o)
    margin = np.broadcast_to(np.asarray(margin, np.float64), (N,))
    dn = np.linalg.norm(d, axis=1)
    t1, t2, fmin = ref_roots(o, d, ell, alpha)
    hit = np.zeros(N, bool)
    t = np.full(N, np.inf)
    amb = np.abs(fmin) < 2 * margin             # grazing: nearly tangent
    edge_lo = tmin > 0.0
    edge_hi = tmax < 180.0
    for tr in (t1, t2):                          # in increasing order of t
        has = ~np.isnan(tr)
        trc = np.where(has, tr, 0.0)
        p = o + trc[:, None] * d
        th = polar_angle_deg(p)
        pn = np.maximum(np.linalg.norm(p, axis=1), 1e-300)
        cos_inc = np.abs(np.einsum("ij,ij->i", ref_normal_local(p + (pn == 1e-300)[:, None],
                                                                alpha), d)) / dn
        cos_c = np.maximum(cos_inc, 1e-12)
        dth = np.degrees(2 * margin / (cos_c * pn))   # angular uncertainty
        dtt = 2 * margin / (cos_c * dn)               # uncertainty in t
        inside = (th >= tmin) & (th <= tmax)
        near_edge = (edge_lo & (np.abs(th - tmin) < dth)) | (edge_hi & (np.abs(th - tmax) < dth))
        near_t0 = np.abs(trc) < dtt
        near_maxt = np.abs(trc - maxt) < dtt
        cand = has & ~hit
        amb |= cand & (near_edge | near_t0 | near_maxt) & (trc > -dtt)
        take = cand & inside & (trc > 0) & (trc <= maxt)
        hit |= take
        t = np.where(take, trc, t)
    p = np.where(hit[:, None], o + np.where(hit, t, 0)[:, None] * d, np.nan)
    n = np.where(hit[:, None], ref_normal_local(np.where(hit[:, None], p, 1.0), alpha), np.nan)
    cos_inc = np.abs(np.einsum("ij,ij->i", np.nan_to_num(n), d)) / dn
    amb |= hit & (cos_inc < 1e-3)
    return dict(hit=hit, t=t, p=p, n=n, theta=polar_angle_deg(p), cos_inc=cos_inc,
                ambiguous=amb)


def polar_r(ell, alpha, theta):
    return ell / (1.0 - alpha * np.cos(theta))


def surface_point_local(ell, alpha, phi, theta):
    """p(phi, theta) = l / (1 - alpha cos theta) (sin t cos f, sin t sin f, cos t)."""
    phi, theta = np.broadcast_arrays(np.asarray(phi, np.float64), np.asarray(theta, np.float64))
    r = polar_r(ell, alpha, theta)
    return r[..., None] * np.stack([np.sin(theta) * np.cos(phi),
                                    np.sin(theta) * np.sin(phi), np.cos(theta)], -1)

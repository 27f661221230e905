"""Helpers shared by the conic mirror shape tests (test_paraboloid.py,
test_conic_shapes.py): float32 tolerance constants, a
random similarity transform, tracing rays through a shape or a scene in any
variant and collecting the surface interaction as float64 arrays."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import raycga  # noqa: F401  (registers the plugins with Mitsuba)
import mitsuba as mi
import drjit as dr
from conftest import use_variant

U = 2.0 ** -24                 # float32 unit roundoff
K = 32.0                       # tolerance multiplier (test_paraboloid.py docstring)
KA = 32.0                      # perturbation (in U L) for the ambiguity test
F32 = np.float32
VARIANTS = ["scalar_rgb", "llvm_ad_rgb"]
def set_variant(v):
    """The suite's variant policy (conftest.use_variant): the variant or a failure."""
    use_variant(v)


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


def param_point(ell, alpha, u, v, tmin, tmax):
    """The plugin's parameterisation p(u, v), local frame."""
    return surface_point_local(ell, alpha, *uv_to_angles(u, v, tmin, tmax))


def param_normal(ell, alpha, u, v, tmin, tmax):
    return ref_normal_local(param_point(ell, alpha, u, v, tmin, tmax), alpha)


def mirror_size(ell, alpha, tmin):
    """Largest distance from the focus over the patch (r decreases with theta)."""
    return float(polar_r(ell, alpha, np.radians(tmin)))


def world_rays(xf, ell, o_loc, d_loc):
    """Local rays (units of l) -> float32-exact world rays (unit directions)."""
    return f32(xf.point(o_loc * ell)), f32(normalize(xf.vector(d_loc)))


def scene_scale(xf, ell, alpha, tmin, ow):
    size = xf.s * mirror_size(ell, alpha, tmin)
    return max(np.abs(xf.T).max(), np.abs(ow).max(), size)


def focus_rays(xf, u, v, tmin, tmax):
    """World rays from the focus along the direction of p(u, v): they hit
    exactly p(u, v) (the polar angle of a point seen from the focus is its
    theta)."""
    phi, th = uv_to_angles(u, v, tmin, tmax)
    d_loc = np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], -1)
    o = f32(np.broadcast_to(xf.T, d_loc.shape))
    return o, f32(normalize(xf.vector(d_loc)))


def check_against_reference(out, ref, xf, ell, alpha, tmin, tmax, L, ow, dw, what,
                            check_derivs=True, dv_slack=True):
    """Compares a traced batch with the independent reference.

    ``dv_slack`` widens the v-derivative tolerance where phi is ill-conditioned
    (near the vertex, by the angular tolerance); the paraboloid's tests hold
    without it."""
    amb = ref["ambiguous"]
    sure = ~amb
    assert amb.mean() < 0.05, f"{what}: too many ambiguous rays ({amb.sum()})"
    # hit / miss
    wrong = sure & (out["valid"] != ref["hit"])
    if wrong.any():
        i = np.nonzero(wrong)[0][0]
        pytest.fail(f"{what}: {wrong.sum()} hit/miss disagreements; e.g. ray o={ow[i]} "
                    f"d={dw[i]}: plugin valid={out['valid'][i]} t={out['t'][i]}, "
                    f"reference hit={ref['hit'][i]} t={ref['t'][i]}")
    miss = sure & ~ref["hit"]
    assert np.all(np.isinf(out["t"][miss])), f"{what}: a miss with finite t"
    assert_finite_hits(out, what)
    both = sure & ref["hit"]
    tol_p = K * U * L / np.maximum(ref["cos_inc"][both], 1e-3) + K * U * L
    # ray parameter and hit point (world space)
    p_ref = ow[both] + ref["t"][both, None] * dw[both]
    err_t = np.abs(out["t"][both] - ref["t"][both])
    assert np.all(err_t <= tol_p), \
        f"{what}: t error up to {np.max(err_t / (U * L)):.0f} U*L"
    err_p = np.linalg.norm(out["p"][both] - p_ref, axis=1)
    assert np.all(err_p <= tol_p), \
        f"{what}: hit point error up to {np.max(err_p / (U * L)):.0f} U*L"
    # the plugin's point lies on the surface (better than along the ray)
    p_loc = xf.inv_point(out["p"][both])
    on = np.abs(f_implicit(p_loc, ell, alpha)) * xf.s
    assert np.all(on <= 4 * K * U * L), \
        f"{what}: si.p off the surface by up to {np.max(on / (U * L)):.0f} U*L"
    # normal
    n_ref = xf.normal(ref["n"][both])
    tol_n = K * U * (1 + tol_p / (K * U * xf.s * ell))
    err_n = np.linalg.norm(out["n"][both] - n_ref, axis=1)
    assert np.all(err_n <= tol_n), f"{what}: normal error up to {err_n.max():.2e}"
    assert np.allclose(out["sh_n"][both], out["n"][both], atol=4 * U)
    assert np.allclose(np.linalg.norm(out["n"][both], axis=1), 1.0, atol=16 * U)
    # uv = (phi / 2 pi, (theta - theta_min) / (theta_max - theta_min))
    q = ref["p"][both]
    rho = np.hypot(q[:, 0], q[:, 1])
    u_ref = (np.arctan2(q[:, 1], q[:, 0]) / (2 * np.pi)) % 1.0
    v_ref = (ref["theta"][both] - tmin) / (tmax - tmin)
    tol_ang = tol_p / (xf.s * np.maximum(rho, 1e-30))         # radians in phi
    ok_u = rho * xf.s > 1e-3 * L                              # phi well defined
    err_u = angdiff(out["uv"][both, 0], u_ref)
    assert np.all((err_u <= tol_ang / (2 * np.pi) + 4 * U) | ~ok_u), f"{what}: u error"
    tol_v = tol_p / (xf.s * np.linalg.norm(q, axis=1)) / np.radians(tmax - tmin) + 4 * U
    err_v = np.abs(out["uv"][both, 1] - v_ref)
    assert np.all(err_v <= tol_v), f"{what}: v error up to {err_v.max():.2e}"
    assert np.all((out["uv"][both] >= -4 * U) & (out["uv"][both] <= 1 + 4 * U))
    if not check_derivs:
        return
    # derivatives against central differences of the float64 parameterisation
    uu, vv = u_ref, v_ref
    dpu, dpv = central_fd(lambda a, b: param_point(ell, alpha, a, b, tmin, tmax), uu, vv)
    dnu, dnv = central_fd(lambda a, b: param_normal(ell, alpha, a, b, tmin, tmax), uu, vv)
    rel = tol_p / (xf.s * ell) + K * U + 1e-6                 # relative tolerances
    for name, ref_loc, world in (("dp_du", dpu, xf.vector), ("dp_dv", dpv, xf.vector),
                                 ("dn_du", dnu, xf.normal), ("dn_dv", dnv, xf.normal)):
        r = world(ref_loc)
        scale = np.maximum(np.linalg.norm(r, axis=1),
                           np.linalg.norm(world(dpv if name[1] == "p" else dnv), axis=1))
        err = np.linalg.norm(out[name][both] - r, axis=1)
        # u derivatives need a well-defined phi; the v derivatives' direction
        # turns with phi, ill-conditioned near the vertex (by tol_ang)
        okm = ok_u if name.endswith("du") else np.ones_like(ok_u)
        slack = 0.0 if name.endswith("du") or not dv_slack else np.minimum(tol_ang, 1.0)
        bad = (err > 8 * (rel + slack) * scale) & okm
        assert not bad.any(), \
            f"{what}: si.{name} error up to {np.max(err[okm] / scale[okm]):.2e} (relative)"


def check_parameterization(shape, xf, ell, alpha, tmin, tmax, L, what):
    """Rays from the focus towards p(u, v) on a (u, v) grid and at +-h in u and
    v: si.p = p(u, v), si.uv = (u, v), the analytic outward normal, and dp/du,
    dp/dv, dn/du, dn/dv against central differences of the float64
    parameterisation and of the plugin's own hits, with n orthogonal to the
    tangents and to its derivatives.  Returns (u, v, p_ref) of the grid."""
    uu, vv = np.meshgrid(np.linspace(0.03, 0.97, 9), np.linspace(0.05, 0.95, 7))
    uu, vv = uu.ravel(), vv.ravel()
    h = 1e-3
    U5 = np.concatenate([uu, uu + h, uu - h, uu, uu])
    V5 = np.concatenate([vv, vv, vv, vv + h, vv - h])
    o, d = focus_rays(xf, U5, V5, tmin, tmax)
    out = trace(shape, o, d)
    assert out["valid"].all(), "a ray from the focus towards p(u, v) missed"
    assert_finite_hits(out, what)
    n = len(uu)
    sl = [slice(i * n, (i + 1) * n) for i in range(5)]
    # hit points are p(u, v), and si.uv is (u, v)
    p_ref = xf.point(param_point(ell, alpha, U5, V5, tmin, tmax))
    assert np.max(np.linalg.norm(out["p"] - p_ref, axis=1)) <= K * U * L
    assert np.all(angdiff(out["uv"][:, 0], U5) <= 1e-5)
    assert np.allclose(out["uv"][:, 1], V5, atol=1e-5)
    # analytic normal of the implicit surface
    n_ref = xf.normal(param_normal(ell, alpha, uu, vv, tmin, tmax))
    assert np.allclose(out["n"][sl[0]], n_ref, atol=1e-5)
    # orientation: outwards = away from the focus = along these rays
    assert np.all(np.einsum("ij,ij->i", out["n"][sl[0]], d[sl[0]]) > 0)
    # derivatives against central differences of the float64 parameterisation
    dpu, dpv = central_fd(lambda a, b: param_point(ell, alpha, a, b, tmin, tmax), uu, vv)
    dnu, dnv = central_fd(lambda a, b: param_normal(ell, alpha, a, b, tmin, tmax), uu, vv)
    for name, r in (("dp_du", xf.vector(dpu)), ("dp_dv", xf.vector(dpv)),
                    ("dn_du", xf.normal(dnu)), ("dn_dv", xf.normal(dnv))):
        got = out[name][sl[0]]
        err = np.linalg.norm(got - r, axis=1) / np.linalg.norm(r, axis=1)
        assert err.max() < 1e-4, f"{name}: relative error {err.max():.2e}"
    # ... and against central differences of the plugin's own hits
    for name, key, a, b in (("dp_du", "p", 1, 2), ("dp_dv", "p", 3, 4),
                            ("dn_du", "n", 1, 2), ("dn_dv", "n", 3, 4)):
        fd = (out[key][sl[a]] - out[key][sl[b]]) / (2 * h)
        got = out[name][sl[0]]
        err = np.linalg.norm(got - fd, axis=1) / np.linalg.norm(got, axis=1)
        assert err.max() < 2e-3, f"{name} vs FD of si.{key}: relative error {err.max():.2e}"
    # the normal is orthogonal to the tangents and to its own derivatives
    nn = out["n"][sl[0]]
    for name in ("dp_du", "dp_dv"):
        t = out[name][sl[0]]
        c = np.abs(np.einsum("ij,ij->i", nn, t)) / np.linalg.norm(t, axis=1)
        assert c.max() < 1e-5, f"n . {name} / |{name}| = {c.max():.2e}"
    for name in ("dn_du", "dn_dv"):
        c = np.abs(np.einsum("ij,ij->i", nn, out[name][sl[0]]))
        assert c.max() < 1e-5
    cr = np.cross(out["dp_du"][sl[0]], out["dp_dv"][sl[0]])
    assert np.allclose(np.abs(np.einsum("ij,ij->i", normalize(cr), nn)), 1, atol=1e-5)
    return uu, vv, p_ref[sl[0]]


def check_flip_normals(make_shape, xf, tmin, tmax, rng):
    """flip_normals=True negates n, sh_n, dn_du and dn_dv and changes nothing
    else; default normals point away from the focus, flipped ones towards it.
    ``make_shape(**kw)`` loads the shape with the extra properties kw."""
    uu, vv = rng.uniform(0.05, 0.95, 50), rng.uniform(0.05, 0.95, 50)
    o, d = focus_rays(xf, uu, vv, tmin, tmax)
    a = trace(make_shape(), o, d)
    b = trace(make_shape(flip_normals=True), o, d)
    assert a["valid"].all() and b["valid"].all()
    for k in ("t", "p", "uv", "dp_du", "dp_dv"):
        assert np.allclose(a[k], b[k], rtol=0, atol=1e-6 * max(1, np.abs(a[k]).max())), k
    for k in ("n", "sh_n", "dn_du", "dn_dv"):
        assert np.allclose(a[k], -b[k], atol=1e-6), k
    assert np.all(np.einsum("ij,ij->i", a["n"], d) > 0)
    assert np.all(np.einsum("ij,ij->i", b["n"], d) < 0)

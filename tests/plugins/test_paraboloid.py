"""Tests of raycga's ``paraboloid`` Mitsuba shape (plugins/paraboloid.cpp).

Style: Mitsuba's own ``src/shapes/tests/test_sphere.py`` (one behaviour per
test, ``mi.load_dict`` everywhere) and pbrt-v4's shape tests (many seeded
random rays against many seeded random transforms).

Every expected value here is computed independently of the plugin, in float64
numpy, from the *implicit* description of the surface only:

    f(p) = |p| - l - p_z   (local frame, focus at the origin, axis +z)

f = 0 is x^2 + y^2 = l^2 + 2 l z (the paraboloid), f < 0 inside the bowl (the
convex region that holds the focus), grad f = p/|p| - e_z points outwards.
Along any line f(o + t d) is a *convex* function of t (|p| is convex, p_z is
linear), so a line meets the surface at most twice, with f < 0 in between:
``ref_roots`` finds the minimiser of f by bisection on the sign of f' and the
two roots by bisection on either side.  No quadratic formula, no conic
transform: nothing is shared with the plugin's method (conic.h).

Tolerances.  The plugin works in float32 (si.p, si.n, ... are float32; the
llvm_ad_* variants compute everything in float32).  Every world-space input
(ray origin, direction, to_world) is rounded to float32 first and the
reference uses exactly those rounded values, so the remaining error is the
plugin's arithmetic: a few dozen float32 roundings of quantities of the size
of the scene.  Position tolerances are therefore ``K * U * L`` with U = 2^-24
(float32 unit roundoff), L the scene scale (largest of |ray origin|, |to_world
translation| and the mirror's world size) and K = 32 (about a bit of
margin over the 1-2 dozen roundings; shape_helpers.py).  Where the hit is
ill-conditioned the bound is divided by the conditioning: |cos| of the
incidence angle for the ray parameter, |p| for angles; rays whose hit/miss
status a perturbation of K U L could flip (grazing, at the rim, starting on
the surface) are "ambiguous" and only checked for NaN-freedom, and the tests
assert that they are a small minority so that they cannot hide failures.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import raycga  # noqa: F401  (registers the plugins with Mitsuba)
import mitsuba as mi
import drjit as dr

from shape_helpers import (F32, FIELDS, KA, U, VARIANTS, K, Xform, all_flags, angdiff,  # noqa: F401
                           assert_finite_hits, central_fd, f32, intersect, normalize, np_box,
                           polar_angle_deg, set_variant, trace, trace_valid_only, uv_to_angles,
                           )
from shape_helpers import (check_flip_normals, check_parameterization, focus_rays,  # noqa: F401
                           world_rays)
import shape_helpers as _ref  # noqa: E402


# ---------------------------------------------------------------------------
# Independent float64 reference (implicit surface only)
# ---------------------------------------------------------------------------

def f_implicit(p, ell):
    return _ref.f_implicit(p, ell, 1.0)


def ref_normal_local(p):
    """Outward unit normal from grad f = p/|p| - e_z."""
    return _ref.ref_normal_local(p, 1.0)


def ref_roots(o, d, ell):
    """Both roots of f(o + t d) = 0 and min f along the line (shape_helpers.ref_roots, alpha = 1)."""
    return _ref.ref_roots(o, d, ell, 1.0)


def ref_intersect(o, d, ell, tmin, tmax, margin, maxt=np.inf):
    """First hit with the patch, and ambiguity flags (shape_helpers.ref_intersect, alpha = 1)."""
    return _ref.ref_intersect(o, d, ell, 1.0, tmin, tmax, margin, maxt)


def surface_point_local(ell, phi, theta):
    """p(phi, theta) = l / (1 - cos theta) (sin t cos f, sin t sin f, cos t)."""
    return _ref.surface_point_local(ell, 1.0, phi, theta)


def param_point(ell, u, v, tmin, tmax):
    return _ref.param_point(ell, 1.0, u, v, tmin, tmax)


def rim_radius(ell, theta_deg):
    """Distance from the axis of the circle of polar angle theta: l cot(theta/2)."""
    return ell / np.tan(np.radians(theta_deg) / 2)


# ---------------------------------------------------------------------------
# Transforms, shapes, tracing
# ---------------------------------------------------------------------------


def paraboloid(ell=1.0, tmin=45.0, tmax=180.0, xf=None, **kw):
    d = {"type": "paraboloid", "semi_latus_rectum": ell, "theta_min": tmin,
         "theta_max": tmax}
    if xf is not None:
        d["to_world"] = xf.mi()
    d.update(kw)
    return mi.load_dict(d)


# ---------------------------------------------------------------------------
# Random rays in the local frame (in units of l), with known categories
# ---------------------------------------------------------------------------

def random_local_rays(rng, n_per, tmin, tmax):
    """Returns (o, d, category) in the unit local frame (l = 1)."""
    O, D, C = [], [], []

    def unit(k):
        return normalize(rng.normal(size=(k, 3)))

    k = n_per
    # 0: aimed at points of the surface slightly beyond the patch, from anywhere
    th = np.radians(rng.uniform(max(tmin - 10, 0.5), min(tmax + 10, 180), k))
    tgt = surface_point_local(1.0, rng.uniform(0, 2 * np.pi, k), th)
    dd = unit(k)
    O.append(tgt - rng.uniform(0.05, 10, k)[:, None] * dd); D.append(dd)
    # 1: uniformly random origins and directions
    O.append(rng.uniform(-5, 5, (k, 3))); D.append(unit(k))
    # 2: parallel to the axis, both ways (pbrt-v3's paraboloid misses these)
    rim = rim_radius(1.0, tmin)
    xy = rng.uniform(-1.2 * rim, 1.2 * rim, (k, 2))
    O.append(np.column_stack([xy, rng.uniform(-10, 10, k)]))
    D.append(np.column_stack([np.zeros((k, 2)), rng.choice([-1.0, 1.0], k)]))
    # 3: through the focus, from outside and from inside
    oo = rng.uniform(-5, 5, (k, 3))
    O.append(oo); D.append(-normalize(oo) * rng.choice([-1.0, 1.0], k)[:, None])
    # 4: from inside the bowl (concave side), near the focus
    O.append(rng.uniform(-0.4, 0.4, (k, 3))); D.append(unit(k))
    o = np.concatenate(O)
    return o, np.concatenate(D), np.repeat(np.arange(5), k)


def scene_scale(xf, ell, tmin, ow):
    return _ref.scene_scale(xf, ell, 1.0, tmin, ow)


def check_against_reference(out, ref, xf, ell, tmin, tmax, L, ow, dw, what,
                            check_derivs=True):
    """shape_helpers.check_against_reference at alpha = 1."""
    _ref.check_against_reference(out, ref, xf, ell, 1.0, tmin, tmax, L, ow, dw, what,
                                 check_derivs, dv_slack=False)


# ---------------------------------------------------------------------------
# 0. Creation, parameters, import order
# ---------------------------------------------------------------------------

def test00_import_order_both_ways():
    """`import raycga` works before and after `import mitsuba`: load_dict
    returns a real mi.Shape and Mitsuba's C++ exceptions stay catchable
    (a C++ runtime loaded with RTLD_GLOBAL breaks both)."""
    code = r"""
import sys
{imports}
mi.set_variant('scalar_rgb')
s = mi.load_dict({{'type': 'paraboloid'}})
assert isinstance(s, mi.Shape), type(s)
assert s.bbox().valid()
try:
    mi.load_dict({{'type': 'paraboloid', 'semi_latus_rectum': -1.0}})
except RuntimeError as e:
    assert 'semi_latus_rectum' in str(e), str(e)
else:
    sys.exit('no error raised')
print('OK')
"""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [os.path.dirname(os.path.dirname(raycga.__file__))] +
        ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    for imports in ("import raycga\nimport mitsuba as mi",
                    "import mitsuba as mi\nimport raycga"):
        r = subprocess.run([sys.executable, "-c", code.format(imports=imports)],
                           capture_output=True, text=True, env=env, timeout=120)
        assert r.returncode == 0 and "OK" in r.stdout, \
            f"with {imports!r}: rc={r.returncode}\n{r.stdout}\n{r.stderr[-2000:]}"


def test01_create_and_traverse(variant):
    s = paraboloid()
    assert isinstance(s, mi.Shape)
    assert s.primitive_count() == 1
    assert not s.is_emitter() and not s.is_sensor()
    assert not s.has_flipped_normals()
    assert paraboloid(flip_normals=True).has_flipped_normals()
    p = mi.traverse(paraboloid(2.5, 30.0, 150.0))
    expected = {"eccentricity": 1.0, "semi_latus_rectum": 2.5, "theta_min": 30.0,
                "theta_max": 150.0}
    for k, v in expected.items():
        assert k in p.keys(), k
        assert p[k] == v, k                 # the double the shape computes with
        assert not p.flags(k) & int(mi.ParamFlags.ReadOnly), f"{k} should be writable"
    # defaults: l = 1, theta in [45, 180]
    p = mi.traverse(mi.load_dict({"type": "paraboloid"}))
    assert (p["semi_latus_rectum"], p["theta_min"], p["theta_max"]) == (1.0, 45.0, 180.0)


def test02_defaults_geometry(variant):
    """The default shape: focus at the origin, vertex (0, 0, -1/2), rim at
    theta = 45 deg, i.e. radius cot(22.5 deg) = 1 + sqrt 2 at z = (r^2-1)/2."""
    s = mi.load_dict({"type": "paraboloid"})
    rim = 1 + np.sqrt(2)
    o = np.array([[0, 0, -5.0], [0.999 * rim, 0, -5], [1.001 * rim, 0, -5], [0, 0, 5.0]])
    d = np.array([[0, 0, 1.0], [0, 0, 1], [0, 0, 1], [0, 0, -1]])
    out = trace(s, o, d)
    assert list(out["valid"]) == [True, True, False, True]
    assert out["t"][0] == pytest.approx(4.5, abs=1e-6)
    assert out["t"][3] == pytest.approx(5.5, abs=1e-6)
    z = ((0.999 * rim) ** 2 - 1) / 2
    assert out["p"][1] == pytest.approx([0.999 * rim, 0, z], abs=1e-5)


# ---------------------------------------------------------------------------
# 1. Random rays x random transforms against the independent reference
# ---------------------------------------------------------------------------

N_TRIALS = 8
N_PER_CAT = 250


def random_trial(seed):
    rng = np.random.default_rng(seed)
    ell = 10 ** rng.uniform(-1, 1)
    tmin = rng.uniform(5, 80)
    tmax = 180.0 if seed % 2 == 0 else rng.uniform(tmin + 15, 179)
    xf = Xform.random(rng)
    o_loc, d_loc, cat = random_local_rays(rng, N_PER_CAT, tmin, tmax)
    ow, dw = world_rays(xf, ell, o_loc, d_loc)
    L = scene_scale(xf, ell, tmin, ow)
    ou, du = xf.inv_point(ow), xf.inv_vector(dw)
    ref = ref_intersect(ou, du, ell, tmin, tmax, margin=KA * U * L / xf.s)
    return dict(ell=ell, tmin=tmin, tmax=tmax, xf=xf, ow=ow, dw=dw, L=L, ref=ref, cat=cat)


@pytest.mark.parametrize("seed", range(N_TRIALS))
def test03_random_rays_random_transforms(variant, seed):
    tr = random_trial(seed)
    ref = tr["ref"]
    # every category must contribute hits and misses, or the test is too weak
    for c in range(5):
        m = (tr["cat"] == c) & ~ref["ambiguous"]
        assert ref["hit"][m].any(), f"category {c} has no hit"
        if c != 4:
            assert (~ref["hit"][m]).any(), f"category {c} has no miss"
    shape = paraboloid(tr["ell"], tr["tmin"], tr["tmax"], tr["xf"])
    what = (f"{variant} seed={seed} l={tr['ell']:.3g} theta=[{tr['tmin']:.2f}, "
            f"{tr['tmax']:.2f}] scale={tr['xf'].s:.3g}")
    out = trace(shape, tr["ow"], tr["dw"])
    check_against_reference(out, ref, tr["xf"], tr["ell"], tr["tmin"], tr["tmax"],
                            tr["L"], tr["ow"], tr["dw"], what)
    # ray_test / ray_intersect_preliminary agree with ray_intersect
    test, pt = trace_valid_only(shape, tr["ow"], tr["dw"])
    assert np.array_equal(test, out["valid"])
    assert np.allclose(pt[out["valid"]], out["t"][out["valid"]], rtol=4 * U, atol=0)
    # the same shape inside a scene (Embree's user geometry path and its bbox cull)
    scene = mi.load_dict({"type": "scene", "s": {
        "type": "paraboloid", "semi_latus_rectum": tr["ell"], "theta_min": tr["tmin"],
        "theta_max": tr["tmax"], "to_world": tr["xf"].mi()}})
    out_s = trace(scene, tr["ow"], tr["dw"])
    check_against_reference(out_s, ref, tr["xf"], tr["ell"], tr["tmin"], tr["tmax"],
                            tr["L"], tr["ow"], tr["dw"], what + " (scene)", check_derivs=False)


def test04_far_away_rays(variant):
    """Rays from 10^3..10^4 mirror sizes away (camera far from a small mirror):
    errors stay within float32 of the origin's magnitude."""
    rng = np.random.default_rng(123)
    ell, tmin, tmax = 0.3, 30.0, 180.0
    xf = Xform.random(rng, scale_range=(0.1, 10))
    k = 600
    th = np.radians(rng.uniform(tmin + 1, 179, k))
    tgt = surface_point_local(1.0, rng.uniform(0, 2 * np.pi, k), th)
    dd = normalize(rng.normal(size=(k, 3)))
    n_loc = ref_normal_local(tgt)
    c = np.einsum("ij,ij->i", dd, n_loc)
    dd = np.where((c > 0)[:, None], -dd, dd)                   # from outside
    keep = np.abs(c) > 0.2                                      # not grazing
    tgt, dd = tgt[keep], dd[keep]
    o_loc = tgt - (10 ** rng.uniform(3, 4, len(dd)))[:, None] * dd
    ow, dw = world_rays(xf, ell, o_loc, dd)
    L = scene_scale(xf, ell, tmin, ow)
    ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, tmin, tmax, KA * U * L / xf.s)
    out = trace(paraboloid(ell, tmin, tmax, xf), ow, dw)
    check_against_reference(out, ref, xf, ell, tmin, tmax, L, ow, dw, f"{variant} far",
                            check_derivs=False)


# ---------------------------------------------------------------------------
# 2. Parameterisation: normals and derivatives against finite differences
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(3))
def test05_parameterization_and_derivatives(variant, seed):
    rng = np.random.default_rng(100 + seed)
    ell = 10 ** rng.uniform(-0.5, 0.5)
    tmin, tmax = [(45.0, 180.0), (20.0, 120.0), (60.0, 170.0)][seed]
    xf = Xform.random(rng, scale_range=(0.1, 10), trans=2.0)
    shape = paraboloid(ell, tmin, tmax, xf)
    try:
        shape.eval_parameterization(mi.Point2f(0.5, 0.5))
        have_eval = True
    except RuntimeError:
        have_eval = False   # not implemented by the plugin: rays from the focus instead
    L = max(np.abs(xf.T).max(), xf.s * ell * rim_radius(1.0, tmin) * 2)
    uu, vv, p_ref = check_parameterization(shape, xf, ell, 1.0, tmin, tmax, L, variant)
    if have_eval:   # if eval_parameterization ever gets implemented, it must agree
        for i in range(0, len(uu), 7):
            si = shape.eval_parameterization(mi.Point2f(uu[i], vv[i]))
            assert np.allclose(np.array(si.p).ravel(), p_ref[i], atol=K * U * L)


def test06_flip_normals(variant):
    rng = np.random.default_rng(7)
    xf = Xform.random(rng, scale_range=(0.5, 2))
    ell, tmin, tmax = 1.3, 40.0, 170.0
    check_flip_normals(lambda **kw: paraboloid(ell, tmin, tmax, xf, **kw), xf, tmin, tmax, rng)


# ---------------------------------------------------------------------------
# 3. Special rays
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("tmax", [180.0, 150.0])
def test07_rim_and_hole(variant, tmax):
    """From the focus just inside/outside theta_min (and theta_max < 180: the
    hole at the vertex); parallel to the axis just inside/outside the rim
    radius and the hole radius."""
    ell, tmin = 0.7, 50.0
    xf = Xform(Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix(), 3.0,
               [1.0, -2.0, 0.5])
    shape = paraboloid(ell, tmin, tmax, xf)
    phis = np.linspace(0, 2 * np.pi, 12, endpoint=False) + 0.1
    dth = 1e-3  # degrees
    th_in = [tmin + dth] + ([tmax - dth] if tmax < 180 else [90.0])
    th_out = [tmin - dth] + ([tmax + dth] if tmax < 180 else [])
    for ths, expect in ((th_in, True), (th_out, False)):
        for th in ths:
            v = (th - tmin) / (tmax - tmin)
            o, d = focus_rays(xf, phis / (2 * np.pi), np.full(12, v), tmin, tmax)
            out = trace(shape, o, d)
            assert np.all(out["valid"] == expect), f"theta={th}: valid={out['valid']}"
            if expect:
                p = xf.point(surface_point_local(ell, phis, np.radians(th)))
                assert np.allclose(out["p"], p, atol=K * U * 10)
    # parallel to the axis, from below (+z) and from above (-z)
    rho_rim = rim_radius(ell, tmin)
    rhos = [(0.9999 * rho_rim, True), (1.0001 * rho_rim, False)]
    if tmax < 180:
        rho_hole = rim_radius(ell, tmax)
        rhos += [(1.0001 * rho_hole, True), (0.9999 * rho_hole, False), (0.0, False)]
    else:
        rhos += [(0.0, True)]
    for rho, expect in rhos:
        for sgn in (1.0, -1.0):
            x = rho * np.cos(phis)
            y = rho * np.sin(phis)
            o_loc = np.column_stack([x, y, np.full(12, -sgn * 20 * ell)])
            d_loc = np.tile([0.0, 0.0, sgn], (12, 1))
            ow, dw = f32(xf.point(o_loc)), f32(normalize(xf.vector(d_loc)))
            out = trace(shape, ow, dw)
            assert np.all(out["valid"] == expect), f"rho={rho} sgn={sgn}: {out['valid']}"
            if expect:
                z = (rho ** 2 - ell ** 2) / (2 * ell)
                p = xf.point(np.column_stack([x, y, np.full(12, z)]))
                assert np.allclose(out["p"], p, atol=K * U * 60 * ell * xf.s)
                assert np.allclose(out["t"], np.abs(z + sgn * 20 * ell) * xf.s,
                                   atol=K * U * 60 * ell * xf.s)


def test08_axis_parallel_rays_always_hit(variant):
    """Every ray parallel to the axis inside the rim hits exactly once at
    z = (rho^2 - l^2) / (2 l): the implicit quadratic's leading coefficient
    vanishes for these rays (pbrt-v3's analytic paraboloid misses them)."""
    rng = np.random.default_rng(5)
    for trial in range(4):
        ell = 10 ** rng.uniform(-1, 1)
        tmin = rng.uniform(10, 80)
        xf = Xform.random(rng)
        n = 400
        rho = rim_radius(ell, tmin) * np.sqrt(rng.uniform(0, 0.999, n))
        phi = rng.uniform(0, 2 * np.pi, n)
        sgn = rng.choice([-1.0, 1.0], n)
        z = (rho ** 2 - ell ** 2) / (2 * ell)
        start = z - sgn * ell * rng.uniform(0.1, 100, n)
        o_loc = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), start])
        d_loc = np.column_stack([np.zeros(n), np.zeros(n), sgn])
        ow, dw = f32(xf.point(o_loc)), f32(normalize(xf.vector(d_loc)))
        out = trace(paraboloid(ell, tmin, 180.0, xf), ow, dw)
        assert out["valid"].all(), f"trial {trial}: {np.sum(~out['valid'])} axis-parallel misses"
        assert_finite_hits(out)
        L = scene_scale(xf, ell, tmin, ow)
        # the float32 rounding of o and d tilts the rays slightly: the exact
        # reference is that of the rounded rays; the closed form holds up to
        # the rounding, amplified by the slope rho / l of the surface
        ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, tmin, 180.0,
                            KA * U * L / xf.s)
        assert ref["hit"].all()
        cond = 1.0 / ref["cos_inc"]
        assert np.all(np.linalg.norm(out["p"] - xf.point(ref["p"]), axis=1) <= K * U * L * cond)
        assert np.all(np.abs(out["t"] - ref["t"]) <= K * U * L * cond)
        p = xf.point(np.column_stack([o_loc[:, :2], z]))
        assert np.all(np.linalg.norm(out["p"] - p, axis=1) <= 1e-5 * L * cond)
        n_ref = xf.normal(ref_normal_local(np.column_stack([o_loc[:, :2], z])))
        assert np.allclose(out["n"], n_ref, atol=1e-5 * L / (xf.s * ell))


def test09_focus_vertex_and_degenerate_rays(variant):
    ell = 2.0
    xf = Xform(Rotation.from_euler("zyx", [10, 20, 30], degrees=True).as_matrix(), 0.5,
               [3.0, 1.0, -2.0])
    shape = paraboloid(ell, 45.0, 180.0, xf)
    R, s, T = xf.R, xf.s, xf.T
    ez = R @ [0, 0, 1.0]
    rays = [  # (origin local, direction local, expected hit point local or None)
        ([0, 0, -10.0], [0, 0, 1.0], [0, 0, -ell / 2]),     # vertex from outside
        ([0, 0, 0.0], [0, 0, -1.0], [0, 0, -ell / 2]),      # vertex from the focus
        ([0, 0, 30.0], [0, 0, -1.0], [0, 0, -ell / 2]),     # vertex from above
        ([0, 0, 0.0], [0, 0, 1.0], None),                   # up the axis: theta = 0
        ([0, 0, -10.0], [0, 0, -1.0], None),                # away from it
        ([0, 0, 0.0], [1.0, 0, 0], [ell, 0, 0]),            # focus, theta = 90
        ([-5.0, 0, 0], [1.0, 0, 0], [-ell, 0, 0]),          # through the focus
        ([0, 0, -ell], [1.0, 0, 0], None),                  # in the directrix plane
        ([0, 0, -ell / 2 - 1e-3], [1.0, 0.3, 0], None),     # just below the vertex
    ]
    o = f32(np.array([xf.point(np.array(r[0])) for r in rays]))
    d = f32(np.array([normalize(xf.vector(np.array(r[1]))) for r in rays]))
    out = trace(shape, o, d)
    assert_finite_hits(out, "special rays")
    for i, (ol, dl, pl) in enumerate(rays):
        if pl is None:
            assert not out["valid"][i], f"ray {i} {ol}->{dl} should miss, t={out['t'][i]}"
            assert np.isinf(out["t"][i])
        else:
            assert out["valid"][i], f"ray {i} {ol}->{dl} should hit"
            assert np.allclose(out["p"][i], xf.point(np.array(pl)), atol=K * U * 40)
            assert np.isclose(out["t"][i], np.linalg.norm(np.subtract(pl, ol)) * s,
                              atol=K * U * 40)
    # exact vertex: x = y = 0, normal -z (local), v = 1 (theta = 180), no NaN
    for i in (0, 1, 2):
        assert np.allclose(out["n"][i], -ez, atol=1e-6)
        assert np.allclose(xf.inv_point(out["p"][i])[:2], 0, atol=K * U * 40 / s)
        assert out["uv"][i, 1] == pytest.approx(1.0, abs=1e-6)
    # theta = 90 from the focus: normal (1, 0, -1)/sqrt 2, u = 0, v = 45/135
    assert np.allclose(out["n"][5], R @ (np.array([1, 0, -1]) / np.sqrt(2)), atol=1e-6)
    assert np.allclose(out["uv"][5], [0, 45 / 135], atol=1e-6) or \
        np.allclose(out["uv"][5], [1, 45 / 135], atol=1e-6)
    # zero direction, maxt = 0, maxt below / above the hit: no hit, no NaN
    o2 = f32(np.array([xf.point(np.array([0, 0, -10.0]))] * 4))
    d2 = f32(np.array([[0, 0, 0.0]] + [ez] * 3))
    t_hit = (10.0 - ell / 2) * s
    out2 = trace(shape, o2, d2, maxt=np.array([np.inf, 0.0, t_hit * (1 - 1e-4),
                                               t_hit * (1 + 1e-4)]))
    assert list(out2["valid"]) == [False, False, False, True]
    assert np.isinf(out2["t"][:3]).all()
    assert out2["t"][3] == pytest.approx(t_hit, rel=1e-5)


def test10_rays_from_inside_the_bowl(variant):
    """Rays from the focus hit iff their polar angle is in the patch, at
    r(theta) = l / (1 - cos theta); rays from other points inside the bowl
    hit exactly once (the bowl's interior is convex and the full paraboloid
    surrounds it) wherever the exit point is in the patch."""
    rng = np.random.default_rng(11)
    ell, tmin, tmax = 1.5, 35.0, 160.0
    xf = Xform.random(rng, scale_range=(0.05, 20))
    n = 500
    d_loc = normalize(rng.normal(size=(n, 3)))
    th = polar_angle_deg(d_loc)
    ow, dw = world_rays(xf, 1.0, np.zeros((n, 3)), d_loc)
    out = trace(paraboloid(ell, tmin, tmax, xf), ow, dw)
    margin = 1e-3
    sure = (np.abs(th - tmin) > margin) & (np.abs(th - tmax) > margin)
    expect = (th >= tmin) & (th <= tmax)
    assert np.array_equal(out["valid"][sure], expect[sure])
    hit = out["valid"] & sure
    r = ell / (1 - np.cos(np.radians(th[hit]))) * xf.s
    L = max(np.abs(xf.T).max(), r.max())
    assert np.allclose(out["t"][hit], r, atol=K * U * L)
    assert np.all(np.einsum("ij,ij->i", out["n"][hit], dw[hit]) > 0)
    # other interior points (f < 0), random directions
    o_loc = rng.uniform(-1, 1, (4 * n, 3)) * ell * [3, 3, 2] + [0, 0, ell]
    o_loc = o_loc[f_implicit(o_loc, ell) < -1e-3 * ell][:n]
    d_loc = normalize(rng.normal(size=(len(o_loc), 3)))
    ow, dw = world_rays(xf, 1.0, o_loc, d_loc)
    L = scene_scale(xf, ell, tmin, ow)
    ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, tmin, tmax, KA * U * L / xf.s)
    out = trace(paraboloid(ell, tmin, tmax, xf), ow, dw)
    check_against_reference(out, ref, xf, ell, tmin, tmax, L, ow, dw, f"{variant} inside")
    # from inside, the surface is seen from its concave side: n . d > 0
    h = out["valid"]
    assert np.all(np.einsum("ij,ij->i", out["n"][h], dw[h]) > 0)


def test11_grazing_rays(variant):
    """Lines tangent to the surface at p, moved by delta along the normal:
    outwards they miss (the bowl's interior is convex), inwards they hit near p
    (reference t); exactly tangent they may do either, without NaN."""
    rng = np.random.default_rng(21)
    ell, tmin, tmax = 1.0, 40.0, 180.0
    xf = Xform.random(rng, scale_range=(0.1, 10), trans=2)
    n = 120
    uu, vv = rng.uniform(0, 1, n), rng.uniform(0.15, 0.85, n)
    p = param_point(ell, uu, vv, tmin, tmax)
    nl = ref_normal_local(p)
    a = rng.uniform(0, 2 * np.pi, n)
    e1 = normalize(np.cross(nl, [0.3, 0.5, 0.8]))
    e2 = np.cross(nl, e1)
    tang = np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2
    shape = paraboloid(ell, tmin, tmax, xf)
    delta = 1e-3 * ell
    for off, kind in ((+delta, "out"), (-delta, "in"), (0.0, "tangent")):
        o_loc = p + off * nl - 3 * ell * tang
        ow, dw = world_rays(xf, 1.0, o_loc, tang)
        out = trace(shape, ow, dw)
        assert_finite_hits(out, f"grazing {kind}")
        if kind == "out":
            assert not out["valid"].any(), f"{out['valid'].sum()} outward-offset tangents hit"
        elif kind == "in":
            L = scene_scale(xf, ell, tmin, ow)
            ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, tmin, tmax,
                                KA * U * L / xf.s)
            assert ref["hit"].all()
            assert out["valid"].all()
            tol = K * U * L / ref["cos_inc"]
            assert np.all(np.abs(out["t"] - ref["t"]) <= tol)
        else:
            h = out["valid"]
            on = np.abs(f_implicit(xf.inv_point(out["p"][h]), ell)) * xf.s
            assert np.all(on <= 4 * K * U * scene_scale(xf, ell, tmin, ow))


def test12_rays_starting_on_the_surface(variant):
    """Origin on the surface: spawn_ray (Mitsuba's offset along the normal)
    into the bowl finds the far side (reference), out of it must miss
    (convexity); the raw ray either self-intersects at t ~ 0 or finds the far
    side."""
    rng = np.random.default_rng(31)
    ell, tmin, tmax = 0.8, 30.0, 180.0
    xf = Xform.random(rng, scale_range=(0.2, 5), trans=2)
    shape = paraboloid(ell, tmin, tmax, xf)
    n = 150
    uu, vv = rng.uniform(0, 1, n), rng.uniform(0.05, 0.95, n)
    o, d = focus_rays(xf, uu, vv, tmin, tmax)
    out = trace(shape, o, d)
    assert out["valid"].all()
    L = scene_scale(xf, ell, tmin, out["p"])
    dirs = normalize(rng.normal(size=(n, 3)))
    cosn = np.einsum("ij,ij->i", dirs, out["n"])
    dirs = f32(normalize(dirs))
    if mi.variant().startswith("scalar"):
        rays = []
        for i in range(n):
            si = shape.ray_intersect(mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i])))
            rays.append(si.spawn_ray(mi.Vector3f(*dirs[i])))
        so = np.array([np.array(r.o) for r in rays], np.float64)
    else:
        ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o.T, F32)),
                       mi.Vector3f(np.ascontiguousarray(d.T, F32)))
        si = shape.ray_intersect(ray)
        r = si.spawn_ray(mi.Vector3f(np.ascontiguousarray(dirs.T, F32)))
        so = np.array(r.o, np.float64).T
    spawned = trace(shape, so, dirs)
    ref = ref_intersect(xf.inv_point(so), xf.inv_vector(dirs), ell, tmin, tmax,
                        KA * U * L / xf.s)
    inward, outward = cosn < -0.05, cosn > 0.05
    assert not spawned["valid"][outward].any(), "an outward spawned ray hit the bowl"
    sure = inward & ~ref["ambiguous"]
    assert np.array_equal(spawned["valid"][sure], ref["hit"][sure])
    both = sure & ref["hit"]
    assert both.sum() > 20
    tol = K * U * L / np.maximum(ref["cos_inc"][both], 1e-3)
    assert np.all(np.abs(spawned["t"][both] - ref["t"][both]) <= tol)
    # raw rays exactly from the surface point: a self-hit at t ~ 0 or the
    # far root (if it is in the patch), nothing else
    raw = trace(shape, out["p"], dirs)
    assert_finite_hits(raw, "raw rays from the surface")
    ro, rd = xf.inv_point(out["p"]), xf.inv_vector(dirs)
    t1, t2, _ = ref_roots(ro, rd, ell)
    tf = np.where(np.abs(np.nan_to_num(t1)) > np.abs(np.nan_to_num(t2)), t1, t2)
    pf = ro + np.nan_to_num(tf)[:, None] * rd
    th_f = polar_angle_deg(pf)
    far_ok = (tf > 0) & (th_f > tmin + 0.1) & (th_f < tmax - 0.1)
    cos_f = np.abs(np.einsum("ij,ij->i", ref_normal_local(pf), normalize(rd)))
    eps_self = 16 * K * U * L
    self_hit = raw["t"] <= eps_self
    far = far_ok & (np.abs(np.nan_to_num(raw["t"] - np.nan_to_num(tf), posinf=np.inf))
                    <= K * U * L / cos_f.clip(1e-2))
    bad = raw["valid"] & ~self_hit & ~far
    assert not bad.any(), (f"raw ray from the surface: t={raw['t'][bad][:3]}, far root "
                           f"{tf[bad][:3]}")
    assert np.all(raw["valid"][far_ok & inward])


# ---------------------------------------------------------------------------
# 4. Scalar against LLVM on one batch
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 3])
def test13_scalar_matches_llvm(seed):
    tr = random_trial(seed)
    outs = {}
    for v in ("scalar_rgb", "llvm_ad_rgb"):
        set_variant(v)
        outs[v] = trace(paraboloid(tr["ell"], tr["tmin"], tr["tmax"], tr["xf"]),
                        tr["ow"], tr["dw"])
    a, b = outs["scalar_rgb"], outs["llvm_ad_rgb"]
    ref = tr["ref"]
    sure = ~ref["ambiguous"]
    assert np.array_equal(a["valid"][sure], b["valid"][sure])
    both = a["valid"] & b["valid"] & sure
    assert both.sum() > 300
    L = tr["L"]
    tol_p = 2 * K * U * L / np.maximum(ref["cos_inc"][both], 1e-3)
    assert np.all(np.abs(a["t"][both] - b["t"][both]) <= tol_p)
    assert np.all(np.linalg.norm(a["p"][both] - b["p"][both], axis=1) <= tol_p)
    tol_n = 2 * K * U * (1 + tol_p / (K * U * tr["xf"].s * tr["ell"]))
    assert np.all(np.linalg.norm(a["n"][both] - b["n"][both], axis=1) <= tol_n)
    assert np.all(angdiff(a["uv"][both, 0], b["uv"][both, 0]) <= 1e-3)
    assert np.allclose(a["uv"][both, 1], b["uv"][both, 1], atol=1e-3)
    for k in ("dp_du", "dp_dv", "dn_du", "dn_dv"):
        sc = np.maximum(np.linalg.norm(a[k][both], axis=1), np.linalg.norm(a["dp_dv" if k[1] == "p"
                                                                              else "dn_dv"][both], axis=1))
        err = np.linalg.norm(a[k][both] - b[k][both], axis=1) / sc
        assert np.quantile(err, 0.99) < 1e-4 and err.max() < 1e-2, k


# ---------------------------------------------------------------------------
# 5. Bounding box and surface area
# ---------------------------------------------------------------------------

def closed_form_area(ell, tmin, tmax, s=1.0):
    """2 pi l^2/3 [(1 + rho^2/l^2)^(3/2)] between the two rim radii."""
    F = lambda rho: 2 * np.pi * ell ** 2 / 3 * (1 + (rho / ell) ** 2) ** 1.5  # noqa: E731
    r_out = rim_radius(ell, tmin)
    r_in = 0.0 if tmax >= 180 else rim_radius(ell, tmax)
    return (F(r_out) - F(r_in)) * s ** 2


def exact_world_aabb(ell, tmin, tmax, xf):
    """Exact world AABB of the transformed patch, independently: for each
    world axis e and sign, max of w . p over the patch with w = +-R^T e; the
    maximum of a linear function over this convex-bowl patch is on one of the
    two boundary circles (the vertex if theta_max = 180) or at the interior
    point whose outward normal (cos(t/2) cos f, cos(t/2) sin f, -sin(t/2))
    is w."""
    def support(w):
        best = -np.inf
        for th in (tmin, tmax):
            t = np.radians(th)
            rho, z = ell * np.sin(t) / (1 - np.cos(t)), ell * np.cos(t) / (1 - np.cos(t))
            best = max(best, rho * np.hypot(w[0], w[1]) + w[2] * z)
        if w[2] < 0:
            t = 2 * np.degrees(np.arcsin(min(1.0, -w[2])))
            if tmin < t < tmax:
                p = surface_point_local(ell, np.arctan2(w[1], w[0]), np.radians(t))
                best = max(best, float(p @ w))
        return best
    lo, hi = np.empty(3), np.empty(3)
    for i in range(3):
        w = xf.R[i]                 # row i of R = R^T e_i
        hi[i] = xf.T[i] + xf.s * support(w)
        lo[i] = xf.T[i] - xf.s * support(-w)
    return lo, hi


def local_box(ell, tmin, tmax):
    z = lambda th: ell * np.cos(np.radians(th)) / (1 - np.cos(np.radians(th)))  # noqa: E731
    r = rim_radius(ell, tmin)
    return np.array([-r, -r, z(tmax)]), np.array([r, r, z(tmin)])


def bbox_trial(seed):
    rng = np.random.default_rng(200 + seed)
    ell = 10 ** rng.uniform(-1, 1)
    tmin = rng.uniform(5, 90)
    tmax = 180.0 if seed % 2 == 0 else rng.uniform(tmin + 10, 179)
    return ell, tmin, tmax, Xform.random(rng)


@pytest.mark.parametrize("seed", range(4))
def test14_bbox(variant, seed):
    ell, tmin, tmax, xf = bbox_trial(seed)
    # axis-aligned: the box is exactly [-rho_rim, rho_rim]^2 x [z(tmax), z(tmin)]
    bmin, bmax = np_box(paraboloid(ell, tmin, tmax).bbox())
    exact_min, exact_max = local_box(ell, tmin, tmax)
    ext = (exact_max - exact_min).max()
    assert np.all(bmin <= exact_min) and np.all(bmax >= exact_max)
    assert np.allclose(bmin, exact_min, atol=1e-5 * ext)
    assert np.allclose(bmax, exact_max, atol=1e-5 * ext)
    # the exact AABB routine agrees with the axis-aligned closed form
    lo, hi = exact_world_aabb(ell, tmin, tmax, Xform())
    assert np.allclose(lo, exact_min) and np.allclose(hi, exact_max)
    # random transforms: contains every sampled surface point and the exact
    # AABB, and is no larger than the AABB of the transformed local box
    bmin, bmax = np_box(paraboloid(ell, tmin, tmax, xf).bbox())
    uu, vv = np.meshgrid(np.linspace(0, 1, 181), np.linspace(0, 1, 91))
    pts = xf.point(param_point(ell, uu.ravel(), vv.ravel(), tmin, tmax))
    assert np.all(pts >= bmin) and np.all(pts <= bmax)
    lo, hi = exact_world_aabb(ell, tmin, tmax, xf)
    assert np.all(pts >= lo - 1e-9 * ext * xf.s) and np.all(pts <= hi + 1e-9 * ext * xf.s)
    assert np.all(bmin <= lo) and np.all(bmax >= hi)
    a, b = local_box(ell, tmin, tmax)
    corners = np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
    cw = xf.point(corners)
    ext = (cw.max(0) - cw.min(0)).max()
    assert np.all(bmin >= cw.min(0) - 1e-5 * ext) and np.all(bmax <= cw.max(0) + 1e-5 * ext)


@pytest.mark.parametrize("seed", range(8))
def test14b_bbox_tight_under_rotation(variant, seed):
    """The box is the exact AABB of the rotated patch (not of its rotated local box)."""
    ell, tmin, tmax, xf = bbox_trial(seed)
    bmin, bmax = np_box(paraboloid(ell, tmin, tmax, xf).bbox())
    lo, hi = exact_world_aabb(ell, tmin, tmax, xf)
    ext = (hi - lo).max()
    assert np.all(bmin <= lo) and np.all(bmax >= hi)
    assert np.allclose(bmin, lo, atol=1e-5 * ext) and np.allclose(bmax, hi, atol=1e-5 * ext)


@pytest.mark.parametrize("tmin,tmax", [(45, 180), (10, 180), (90, 180), (30, 120),
                                       (60, 61), (1, 179)])
@pytest.mark.parametrize("ell,s", [(1.0, 1.0), (0.25, 3.0), (4.0, 0.01), (2.0, 100.0)])
def test15_surface_area(tmin, tmax, ell, s):
    set_variant("scalar_rgb")
    xf = Xform(Rotation.from_euler("xyz", [15, 25, 35], degrees=True).as_matrix(), s,
               [10.0, -3.0, 2.0])
    got = float(np.array(paraboloid(ell, tmin, tmax, xf).surface_area()).ravel()[0])
    assert got == pytest.approx(closed_form_area(ell, tmin, tmax, s), rel=2e-6)


def test15b_closed_form_area_cross_check():
    """Cross-check of the closed form itself, so that a wrong formula here
    cannot agree with a wrong plugin: quadrature of |dp_du x dp_dv| of the
    (uv) parameterisation, by central differences."""
    from scipy.integrate import quad
    for ell, tmin, tmax in ((1.7, 30.0, 150.0), (0.3, 5.0, 180.0), (2.0, 89.0, 91.0)):
        def jac(v):
            dpu, dpv = central_fd(lambda a, b: param_point(ell, a, b, tmin, tmax),
                                  np.array([0.3]), np.array([v]), h=1e-5)
            return float(np.linalg.norm(np.cross(dpu, dpv)))
        area = quad(jac, 0, 1, epsabs=0, epsrel=1e-10, limit=200)[0]
        assert area == pytest.approx(closed_form_area(ell, tmin, tmax), rel=1e-6)


# ---------------------------------------------------------------------------
# 6. Bad input
# ---------------------------------------------------------------------------

BAD = [
    ({"semi_latus_rectum": 0.0}, "semi_latus_rectum"),
    ({"semi_latus_rectum": -1.0}, "semi_latus_rectum"),
    ({"semi_latus_rectum": float("nan")}, "semi_latus_rectum"),
    ({"semi_latus_rectum": float("inf")}, "semi_latus_rectum"),
    ({"theta_min": 90.0, "theta_max": 90.0}, "theta_min"),
    ({"theta_min": 100.0, "theta_max": 90.0}, "theta_min"),
    ({"theta_min": 0.0}, "theta_min"),
    ({"theta_min": -10.0}, "theta_min"),
    ({"theta_max": 180.5}, "theta_max"),
    ({"theta_min": float("nan")}, "theta_min"),
]
BAD_XF = [
    ("shear", [[1, 0.2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    ("non-uniform scale", [[1, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    ("negative scale", [[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]),
    ("mirror", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]),
    ("zero scale", [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]),
    ("projection", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.5, 1]]),
]


@pytest.mark.parametrize("params,name", BAD, ids=[f"{k}" for k, _ in
                                                  [(str(p), n) for p, n in BAD]])
def test16_bad_parameters(variant, params, name):
    with pytest.raises(RuntimeError, match=name):
        mi.load_dict({"type": "paraboloid", **params})


@pytest.mark.parametrize("kind,m", BAD_XF, ids=[k for k, _ in BAD_XF])
def test17_bad_to_world(variant, kind, m):
    with pytest.raises(RuntimeError, match="to_world"):
        mi.load_dict({"type": "paraboloid", "to_world": mi.ScalarTransform4f(m)})


def test18_good_to_world_accepted(variant):
    """Rigid motions with a uniform positive scale, including a rotation by
    180 degrees written as diag(-1, -1, 1), are accepted, also via traverse."""
    for m in ([[-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
              (mi.ScalarTransform4f().translate([1, 2, 3]) @
               mi.ScalarTransform4f().rotate(list(np.array([1, 1, 0]) / np.sqrt(2)), 33) @
               mi.ScalarTransform4f().scale(0.02))):
        mi.load_dict({"type": "paraboloid", "to_world": mi.ScalarTransform4f(m)
                      if isinstance(m, list) else m})
    s = paraboloid()
    p = mi.traverse(s)
    p["to_world"] = mi.Transform4f().translate([0, 0, 1.0])
    p.update()
    out = trace(s, np.array([[0, 0, -5.0]]), np.array([[0, 0, 1.0]]))
    assert out["t"][0] == pytest.approx(5.5, abs=1e-5)
    p["to_world"] = mi.Transform4f().scale([1, 2, 1])
    with pytest.raises(RuntimeError, match="to_world"):
        p.update()


def test19_area_emitter_rejected(variant):
    with pytest.raises(RuntimeError, match="emitter"):
        mi.load_dict({"type": "paraboloid", "emitter": {"type": "area"}})


def test20_cuda_variant_rejected():
    """The shape has no OptiX program: in a CUDA variant the constructor must
    fail with a clear error.  Needs a working CUDA device (else skipped)."""
    cuda = [v for v in mi.variants() if v.startswith("cuda") and v.endswith("rgb")]
    if not cuda:
        pytest.skip("Mitsuba has no CUDA variant compiled in")
    if not dr.has_backend(dr.JitBackend.CUDA):
        pytest.skip("no usable CUDA device / driver: the CUDA failure path cannot be tested")
    code = ("import raycga, mitsuba as mi, sys\nmi.set_variant(%r)\n"
            "try:\n    mi.load_dict({'type': 'paraboloid'})\n"
            "except RuntimeError as e:\n    print('ERR', e)\n") % cuda[0]
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert "ERR" in r.stdout and "CUDA" in r.stdout, r.stdout + r.stderr


# ---------------------------------------------------------------------------
# 7. Rendering
# ---------------------------------------------------------------------------

def ortho_scene(integrator, bsdf, xf, ell=1.0, tmin=45.0, tmax=180.0, res=32, from_below=True,
                others=True):
    """Orthographic camera along the mirror's axis, looking at it from below
    (convex side) or from above (concave side), framing the rim."""
    rim = rim_radius(ell, tmin)
    z0 = -10.0 * ell if from_below else 10.0 * ell
    target = [0, 0, 0]
    cam_local = (mi.ScalarTransform4f().look_at(origin=[0, 0, z0], target=target, up=[0, 1, 0])
                 @ mi.ScalarTransform4f().scale([1.1 * rim, 1.1 * rim, 1]))
    cam = xf.mi() @ cam_local
    d = {
        "type": "scene", "integrator": integrator,
        "sensor": {"type": "orthographic", "to_world": cam,
                   "sampler": {"type": "stratified", "sample_count": 1, "jitter": False},
                   "film": {"type": "hdrfilm", "width": res, "height": res,
                            "rfilter": {"type": "box"}, "pixel_format": "rgba"}},
        "mirror": {"type": "paraboloid", "semi_latus_rectum": ell, "theta_min": tmin,
                   "theta_max": tmax, "to_world": xf.mi(), "bsdf": bsdf},
        "light": {"type": "point", "position": xf.point(np.array([0, 0, -3.0 * ell])).tolist(),
                  "intensity": {"type": "rgb", "value": 5.0 * xf.s ** 2}},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": 0.25}},
        "ball": {"type": "sphere", "center": xf.point(np.array([0, 0, 3.0 * ell])).tolist(),
                 "radius": 0.5 * ell * xf.s},
    }
    if not others:      # the mirror alone
        del d["ball"], d["light"]
    return mi.load_dict(d)


@pytest.mark.parametrize("integrator", [{"type": "path", "max_depth": 5}, {"type": "direct"},
                                        {"type": "aov", "aovs": "dd:depth,nn:sh_normal"},
                                        {"type": "depth"}],
                         ids=["path", "direct", "aov", "depth"])
@pytest.mark.parametrize("bsdf", [{"type": "conductor"}, {"type": "diffuse"}],
                         ids=["conductor", "diffuse"])
def test21_render(variant, integrator, bsdf):
    xf = Xform(Rotation.from_euler("xyz", [30, 0, 45], degrees=True).as_matrix(), 2.0,
               [1.0, 0.0, -1.0])
    sc = ortho_scene(integrator, bsdf, xf)
    img = np.array(mi.render(sc, spp=4 if integrator["type"] in ("path", "direct") else 1))
    assert img.shape[:2] == (32, 32)
    assert np.all(np.isfinite(img))
    assert img[..., 0].max() > 0, "black image: the mirror is not seen"
    if integrator["type"] in ("path", "direct"):
        # the mirror occupies the centre of the frame, the corners see the sky
        assert img.min() >= 0
        corners = img[[0, 0, -1, -1], [0, -1, 0, -1], :3]
        assert np.allclose(corners, 0.25, atol=1e-4) if integrator["type"] == "path" else True


def sensor_rays(sensor, res):
    """The orthographic sensor's rays at pixel centres (row-major)."""
    j, i = np.meshgrid(np.arange(res), np.arange(res))
    pos = np.stack([(j.ravel() + 0.5) / res, (i.ravel() + 0.5) / res], 1)
    if mi.variant().startswith("scalar"):
        o, d, mt = [], [], []
        for x, y in pos:
            r, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(x, y), mi.Point2f(0.5, 0.5))
            o.append(np.array(r.o)); d.append(np.array(r.d)); mt.append(r.maxt)
        return np.array(o, np.float64), np.array(d, np.float64), np.array(mt)
    r, _ = sensor.sample_ray(0.0, 0.5, mi.Point2f(np.ascontiguousarray(pos.T, F32)),
                             mi.Point2f(0.5, 0.5))
    o = np.array(r.o, np.float64).T          # (width-1 literals are broadcast)
    return (np.broadcast_to(o, pos.shape[:1] + (3,)).copy(),
            np.broadcast_to(np.array(r.d, np.float64).T, pos.shape[:1] + (3,)).copy(),
            np.broadcast_to(np.array(r.maxt, np.float64), pos.shape[:1]).copy())


@pytest.mark.parametrize("from_below,tmax", [(True, 180.0), (False, 180.0), (True, 140.0)],
                         ids=["convex-side", "concave-side", "hole"])
def test22_aov_depth_and_normal_match_analytic(variant, from_below, tmax):
    """aov dd:depth / nn:sh_normal and the depth integrator against the
    reference hit of each pixel centre's camera ray (the orthographic sensor
    is Mitsuba's own; only the mirror is under test)."""
    rng = np.random.default_rng(41)
    xf = Xform.random(rng, scale_range=(0.1, 10), trans=3)
    ell, tmin, res = 0.9, 50.0, 32
    sc = ortho_scene({"type": "aov", "aovs": "dd:depth,nn:sh_normal"}, {"type": "diffuse"},
                     xf, ell, tmin, tmax, res, from_below, others=False)
    img = np.array(mi.render(sc, spp=1), np.float64)
    names = list(sc.integrator().aov_names())
    iz, inx = names.index("dd.T"), names.index("nn.X")
    o, d, maxt = sensor_rays(sc.sensors()[0], res)
    L = scene_scale(xf, ell, tmin, o)
    ref = ref_intersect(xf.inv_point(o), xf.inv_vector(d), ell, tmin, tmax, KA * U * L / xf.s,
                        maxt=maxt)
    depth = img[..., iz].ravel()
    nrm = img[..., inx:inx + 3].reshape(-1, 3)
    sure = ~ref["ambiguous"]
    hit = ref["hit"] & sure
    assert hit.sum() > res * res / 4 and (sure & ~ref["hit"]).sum() > 20
    assert np.all(depth[sure & ~ref["hit"]] == 0)
    tol = K * U * L / np.maximum(ref["cos_inc"][hit], 1e-3)
    assert np.all(np.abs(depth[hit] - ref["t"][hit]) <= tol), \
        f"depth error up to {np.max(np.abs(depth[hit] - ref['t'][hit]) / (U * L)):.0f} U*L"
    n_ref = xf.normal(ref["n"][hit])
    assert np.allclose(nrm[hit], n_ref, atol=1e-4)
    # the side seen: convex from below (n towards the camera), concave from above
    cosv = np.einsum("ij,ij->i", nrm[hit], d[hit])
    assert np.all(cosv < 0) if from_below else np.all(cosv > 0)
    # the depth integrator gives the same t
    sc2 = ortho_scene({"type": "depth"}, {"type": "diffuse"}, xf, ell, tmin, tmax, res,
                      from_below, others=False)
    img2 = np.array(mi.render(sc2, spp=1), np.float64)[..., 0].ravel()
    assert np.all(np.abs(img2[hit] - ref["t"][hit]) <= tol)
    assert np.all(img2[sure & ~ref["hit"]] == 0)


@pytest.mark.parametrize("v", [v for v in mi.variants() if v.split("_")[0] in ("scalar", "llvm")])
def test23_every_scalar_and_llvm_variant(v):
    """The shape and the sensor load, intersect and render in every scalar_* and
    llvm_* variant the wheel ships (rgb, mono, spectral, polarized)."""
    if v.startswith("llvm") and not dr.has_backend(dr.JitBackend.LLVM):
        pytest.fail("Dr.Jit's LLVM backend could not be initialised")
    mi.set_variant(v)
    scene = mi.load_dict({"type": "scene", "m": {"type": "paraboloid", "bsdf": {"type": "conductor"}}})
    si = scene.ray_intersect(mi.Ray3f(mi.Point3f(0.3, 0.2, -5.0), mi.Vector3f(0, 0, 1)))
    # x^2 + y^2 = 1 + 2 z  ->  z = (0.13 - 1) / 2, t = 5 + z
    assert float(np.array(si.t).ravel()[0]) == pytest.approx(5.0 - 0.435, abs=1e-5)
    p = np.array([0.3, 0.2, -0.435])
    n = p / np.linalg.norm(p) - [0, 0, 1]
    np.testing.assert_allclose(np.array(si.n).ravel(), n / np.linalg.norm(n), atol=1e-5)
    lines = mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 3},
        "sensor": {"type": "catadioptric", "film": {"type": "hdrfilm", "width": 16, "height": 16},
                   "sampler": {"type": "independent", "sample_count": 4}},
        "sky": {"type": "constant"}})
    img = np.array(mi.render(lines))
    assert np.isfinite(img).all() and img.max() > 0

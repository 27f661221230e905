"""Tests of raycga's conic mirror shapes ``spheroid`` (0 <= alpha < 1) and
``hyperboloid`` (alpha > 1), the members of the ``paraboloid``'s family
(plugins/spheroid.cpp, plugins/hyperboloid.cpp, one implementation in
plugins/conic_shape.h over the conic transform of plugins/conic.h).

Style and tolerances as in ``tests/test_paraboloid.py`` (read its docstring):
one behaviour per test, ``mi.load_dict`` everywhere, seeded random rays
against seeded random transforms, and every expected value computed
independently of the plugins, in float64 numpy, from the *implicit*
description of the surface only:

    f(p) = |p| - l - alpha p_z   (local frame, focus at the origin, axis +z)

f = 0 is the prolate spheroid for alpha < 1 and, for alpha > 1, exactly the
sheet of the two-sheet hyperboloid that surrounds the focus (on the other
sheet |p| = -(l + alpha p_z), so f = 2 |p| > 0 there): the surface the plugins
render.  f < 0 is the convex region that holds the focus, grad f =
p/|p| - alpha e_z points outwards, and along any line f is convex in t, so
``ref_roots`` finds both roots by bisection (no quadratic formula, no conic
transform, nothing shared with conic.h).  Float32 tolerances are K U L
(U = 2^-24, L the scene scale), divided by the conditioning where the hit is
ill-conditioned; rays whose hit/miss status a perturbation of KA U L could
flip are "ambiguous", only checked for NaN-freedom, and kept a small
minority.

The module also holds the family together: alpha -> 1 from both sides
approaches the ``paraboloid`` linearly in |alpha - 1|, alpha = 0 is Mitsuba's
own ``sphere``, and the documented second foci (2 alpha l / (1 - alpha^2) on
+z for the spheroid, 2 alpha l / (alpha^2 - 1) on -z for the hyperboloid) are
checked by reflection.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

import raycga  # noqa: F401  (registers the plugins with Mitsuba)
import mitsuba as mi
import drjit as dr

from shape_helpers import (F32, FIELDS, KA, U, VARIANTS, K, Xform, all_flags, angdiff,  # noqa: F401
                           assert_finite_hits, central_fd, f32, intersect, normalize, np_box,
                           polar_angle_deg, set_variant, trace, trace_valid_only, uv_to_angles,
                           )
from shape_helpers import (f_implicit, polar_r, ref_intersect, ref_normal_local,  # noqa: F401
                           ref_roots, surface_point_local)
from shape_helpers import (check_against_reference, check_flip_normals,  # noqa: F401
                           check_parameterization, focus_rays, mirror_size, param_point,
                           param_normal, scene_scale, world_rays)


SPHEROID_ALPHAS = [0.05, 0.3, 0.6, 0.85, 0.97]
HYPERBOLOID_ALPHAS = [1.03, 1.3, 1.8, 2.4, 2.9]
ALPHAS = SPHEROID_ALPHAS + HYPERBOLOID_ALPHAS


# ---------------------------------------------------------------------------
# Independent float64 reference (implicit surface only)
# ---------------------------------------------------------------------------

def plugin_for(alpha):
    return "spheroid" if alpha < 1 else ("paraboloid" if alpha == 1 else "hyperboloid")


def theta_limit_deg(alpha):
    """Polar angles theta <= this have no point of the focus's sheet."""
    return float(np.degrees(np.arccos(1.0 / alpha))) if alpha >= 1 else 0.0


def rho_of(ell, alpha, theta_deg):
    """Distance from the axis of the circle of polar angle theta."""
    t = np.radians(theta_deg)
    return polar_r(ell, alpha, t) * np.sin(t)


def z_of(ell, alpha, theta_deg):
    t = np.radians(theta_deg)
    return polar_r(ell, alpha, t) * np.cos(t)


def second_focus(ell, alpha):
    """The documented second focus, local frame (None for the paraboloid).

    Derivation, from the polar form alone: the vertices on the axis are at
    z = r(0) = l / (1 - alpha) (theta = 0) and z = -r(180) = -l / (1 + alpha);
    the centre is their midpoint and the second focus the mirror image of the
    first (the origin) in it: z_F2 = l/(1 - alpha) - l/(1 + alpha) =
    2 alpha l / (1 - alpha^2).  For alpha < 1 that is > 0 (on +z, towards the
    far vertex); for alpha > 1, r(0) < 0 is the other sheet's vertex, on -z,
    and z_F2 = -2 alpha l / (alpha^2 - 1).  ``test_second_focus_reflection``
    checks it by the reflection property.
    """
    if alpha == 1:
        return None
    return np.array([0.0, 0.0, 2 * alpha * ell / (1 - alpha ** 2)])


# ---------------------------------------------------------------------------
# Transforms, shapes, tracing
# ---------------------------------------------------------------------------


def shape_dict(alpha, ell=1.0, tmin=None, tmax=180.0, xf=None, **kw):
    d = {"type": plugin_for(alpha), "semi_latus_rectum": ell, "theta_max": tmax}
    if alpha != 1:
        d["eccentricity"] = alpha
    if tmin is not None:
        d["theta_min"] = tmin
    if xf is not None:
        d["to_world"] = xf.mi()
    d.update(kw)
    return d


def conic(alpha, ell=1.0, tmin=None, tmax=180.0, xf=None, **kw):
    return mi.load_dict(shape_dict(alpha, ell, tmin, tmax, xf, **kw))


# ---------------------------------------------------------------------------
# Random rays in the local frame (l = 1), with known categories
# ---------------------------------------------------------------------------

def patch_extent(alpha, tmin, tmax):
    """(largest rim/belt radius, z range) of the unit patch, by sampling."""
    th = np.linspace(tmin, tmax, 2001)
    return rho_of(1.0, alpha, th).max(), z_of(1.0, alpha, th).min(), z_of(1.0, alpha, th).max()


def random_local_rays(rng, n_per, alpha, tmin, tmax):
    """Returns (o, d, category) in the unit local frame (l = 1)."""
    O, D, C = [], [], []
    rho_max, z_lo, z_hi = patch_extent(alpha, tmin, tmax)
    B = max(2.0, 1.2 * mirror_size(1.0, alpha, tmin))

    def unit(k):
        return normalize(rng.normal(size=(k, 3)))

    k = n_per
    # 0: aimed at points of the surface slightly beyond the patch, from anywhere
    lim = theta_limit_deg(alpha)
    th = np.radians(rng.uniform(max(tmin - 10, lim + 0.5 if alpha > 1 else 0.0),
                                min(tmax + 10, 180), k))
    tgt = surface_point_local(1.0, alpha, rng.uniform(0, 2 * np.pi, k), th)
    dd = unit(k)
    O.append(tgt - rng.uniform(0.05, 2 * B, k)[:, None] * dd); D.append(dd)
    # 1: uniformly random origins and directions
    O.append(rng.uniform(-B, B, (k, 3))); D.append(unit(k))
    # 2: parallel to the axis, both ways
    xy = rng.uniform(-1.2 * rho_max, 1.2 * rho_max, (k, 2))
    O.append(np.column_stack([xy, rng.uniform(z_lo - B, z_hi + B, k)]))
    D.append(np.column_stack([np.zeros((k, 2)), rng.choice([-1.0, 1.0], k)]))
    # 3: through the focus, from outside and from inside
    oo = rng.uniform(-B, B, (k, 3))
    O.append(oo); D.append(-normalize(oo) * rng.choice([-1.0, 1.0], k)[:, None])
    # 4: from inside (f < 0, the convex side that holds the focus)
    cand = rng.uniform(-1, 1, (40 * k, 3)) * [rho_max, rho_max, 0.5 * (z_hi - z_lo)] + \
        [0, 0, 0.5 * (z_hi + z_lo)]
    cand = cand[f_implicit(cand, 1.0, alpha) < -1e-3][:k]
    O.append(cand); D.append(unit(len(cand)))
    # 5: from the second focus (inside the spheroid, outside the hyperboloid),
    # towards the patch and a little beyond it
    F2 = second_focus(1.0, alpha)
    th = np.radians(rng.uniform(max(tmin - 5, lim + 0.5 if alpha > 1 else 0.0),
                                min(tmax + 5, 180), k))
    tgt = surface_point_local(1.0, alpha, rng.uniform(0, 2 * np.pi, k), th)
    O.append(np.tile(F2, (k, 1)) + 1e-3 * rng.normal(size=(k, 3)))
    D.append(normalize(normalize(tgt - O[-1]) + 0.02 * rng.normal(size=(k, 3))))
    cats = np.concatenate([np.full(len(o), i) for i, o in enumerate(O)])
    return np.concatenate(O), np.concatenate(D), cats


def trial_thetas(rng, alpha, seed):
    lim = theta_limit_deg(alpha)
    if alpha < 1:
        tmin = 0.0 if seed % 3 == 0 else rng.uniform(5, 80)
    else:
        tmin = rng.uniform(lim + 3, lim + 0.5 * (180 - lim))
    tmax = 180.0 if seed % 2 == 0 else rng.uniform(tmin + 15, 179)
    return tmin, tmax


def random_trial(alpha, seed, n_per=200, thetas=None):
    rng = np.random.default_rng([seed, int(round(alpha * 1000))])
    ell = 10 ** rng.uniform(-1, 1)
    tmin, tmax = trial_thetas(rng, alpha, seed) if thetas is None else thetas
    xf = Xform.random(rng)
    o_loc, d_loc, cat = random_local_rays(rng, n_per, alpha, tmin, tmax)
    ow, dw = world_rays(xf, ell, o_loc, d_loc)
    L = scene_scale(xf, ell, alpha, tmin, ow)
    ou, du = xf.inv_point(ow), xf.inv_vector(dw)
    ref = ref_intersect(ou, du, ell, alpha, tmin, tmax, margin=KA * U * L / xf.s)
    return dict(alpha=alpha, ell=ell, tmin=tmin, tmax=tmax, xf=xf, ow=ow, dw=dw, L=L,
                ref=ref, cat=cat)


# ---------------------------------------------------------------------------
# 0. Creation, parameters, defaults
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.9, 1.5, 2.0, 3.0])
def test01_create_and_traverse(variant, alpha):
    s = conic(alpha, 2.5, tmin=theta_limit_deg(alpha) + 20, tmax=150.0)
    assert isinstance(s, mi.Shape)
    assert s.primitive_count() == 1
    assert not s.is_emitter() and not s.is_sensor()
    assert not s.has_flipped_normals()
    assert conic(alpha, flip_normals=True).has_flipped_normals()
    name = plugin_for(alpha)
    assert str(s).startswith(name.capitalize() + "["), str(s)[:40]
    assert f"eccentricity = {alpha:g}" in str(s)
    p = mi.traverse(s)
    expected = {"eccentricity": alpha, "semi_latus_rectum": 2.5,
                "theta_min": theta_limit_deg(alpha) + 20, "theta_max": 150.0}
    for k, v in expected.items():
        assert k in p.keys(), k
        assert p[k] == v, k                 # the double the shape computes with
        assert not p.flags(k) & int(mi.ParamFlags.ReadOnly), f"{k} should be writable"


@pytest.mark.parametrize("plugin,alpha,tmin", [
    ("spheroid", 0.5, 45.0), ("hyperboloid", 2.0, 90.0),
    ("hyperboloid", 3.0, None), ("spheroid", 0.0, 45.0), ("spheroid", 0.99, 45.0),
    ("hyperboloid", 1.0001, None)])
def test02_defaults(variant, plugin, alpha, tmin):
    """Defaults: spheroid alpha = 0.5, hyperboloid alpha = 2, l = 1,
    theta_max = 180, theta_min = lim + (180 - lim)/4 with lim = acos(1/alpha)
    for the hyperboloid (90 for alpha = 2) and 45 for the spheroid."""
    p = mi.traverse(mi.load_dict({"type": plugin}))
    assert p["eccentricity"] == {"spheroid": 0.5, "hyperboloid": 2.0}[plugin]
    assert (p["semi_latus_rectum"], p["theta_max"]) == (1.0, 180.0)
    assert p["theta_min"] == pytest.approx({"spheroid": 45.0, "hyperboloid": 90.0}[plugin])
    p = mi.traverse(mi.load_dict({"type": plugin, "eccentricity": alpha}))
    lim = theta_limit_deg(alpha)
    want = tmin if tmin is not None else lim + (180 - lim) / 4
    assert p["theta_min"] == pytest.approx(want, abs=1e-4)


@pytest.mark.parametrize("alpha", [0.0, 0.4, 0.8, 1.2, 2.0, 2.9])
def test03_vertices_latus_rectum_and_far_vertex(variant, alpha):
    """Closed-form points: the near vertex z = -l/(1 + alpha) (theta = 180),
    the latus rectum (theta = 90, r = l) and, for the closed spheroid, the far
    vertex z = l/(1 - alpha) (theta = 0), with their normals."""
    ell = 1.7
    xf = Xform(Rotation.from_euler("zyx", [10, 20, 30], degrees=True).as_matrix(), 0.5,
               [3.0, 1.0, -2.0])
    tmin = 0.0 if alpha < 1 else theta_limit_deg(alpha) + 5
    shape = conic(alpha, ell, tmin, 180.0, xf)
    zv = -ell / (1 + alpha)
    rays = [([0, 0, -10.0], [0, 0, 1.0], [0, 0, zv], [0, 0, -1.0]),    # vertex from below
            ([0, 0, 0.0], [0, 0, -1.0], [0, 0, zv], [0, 0, -1.0]),     # vertex from the focus
            ([0, 0, 0.0], [1.0, 0, 0], [ell, 0, 0], [1, 0, -alpha]),   # latus rectum
            ([-5.0, 0, 0], [1.0, 0, 0], [-ell, 0, 0], [-1, 0, -alpha])]  # through the focus
    if alpha < 1:
        zf = ell / (1 - alpha)
        rays += [([0, 0, 0.0], [0, 0, 1.0], [0, 0, zf], [0, 0, 1.0]),      # far vertex
                 ([0, 0, zf + 3], [0, 0, -1.0], [0, 0, zf], [0, 0, 1.0])]  # far vertex, outside
    else:
        rays += [([0, 0, 0.0], [0, 0, 1.0], None, None)]                 # up the axis: no sheet
    o = f32(np.array([xf.point(np.array(r[0], float)) for r in rays]))
    d = f32(np.array([normalize(xf.vector(np.array(r[1], float))) for r in rays]))
    out = trace(shape, o, d)
    assert_finite_hits(out, "special rays")
    for i, (ol, dl, pl, nl) in enumerate(rays):
        if pl is None:
            assert not out["valid"][i], f"ray {i} should miss"
            continue
        assert out["valid"][i], f"ray {i} {ol}->{dl} should hit"
        L = 20 * ell * xf.s + np.abs(xf.T).max()
        assert np.allclose(out["p"][i], xf.point(np.array(pl)), atol=K * U * L)
        assert np.isclose(out["t"][i], np.linalg.norm(np.subtract(pl, ol)) * xf.s, atol=K * U * L)
        assert np.allclose(out["n"][i], xf.normal(normalize(np.array(nl, float))), atol=1e-5)


@pytest.mark.parametrize("alpha", [1.2, 2.0, 10.0])
def test04_other_sheet_is_not_part_of_the_hyperboloid(variant, alpha):
    """Rays that meet only the other sheet of the two-sheet hyperboloid
    (|p| = -(l + alpha p_z), vertex at z = -l/(alpha - 1)) miss; rays that
    cross the other sheet first hit the focus's sheet.  With theta_max = 180
    the plugin's only guard against the other sheet is its height bound
    p_z > -l/alpha, between the two vertices (close together for alpha = 10)."""
    ell = 1.0
    xf = Xform(Rotation.from_euler("xyz", [30, 0, 45], degrees=True).as_matrix(), 2.0,
               [1.0, 0.0, -1.0])
    shape = conic(alpha, ell, theta_limit_deg(alpha) + 10.0, 180.0, xf)
    z_other = -ell / (alpha - 1)
    n = 50
    rng = np.random.default_rng(3)
    # horizontal chords below the other sheet's vertex: they cross only the other sheet
    z = rng.uniform(z_other - 5, z_other - 0.1, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    o_loc = np.column_stack([-20 * np.cos(phi), -20 * np.sin(phi), z])
    d_loc = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n)])
    out = trace(shape, *world_rays(xf, ell, o_loc, d_loc))
    assert not out["valid"].any()
    assert_finite_hits(out)
    # from deep inside the other sheet up the axis (near it): they pass the
    # other sheet, then hit the focus's sheet near its vertex
    xy = rng.uniform(-0.2, 0.2, (n, 2))
    o_loc = np.column_stack([xy, np.full(n, -10.0)])
    d_loc = np.tile([0.0, 0.0, 1.0], (n, 1))
    ow, dw = world_rays(xf, ell, o_loc, d_loc)
    out = trace(shape, ow, dw)
    assert out["valid"].all()
    p = xf.inv_point(out["p"])
    assert np.all(p[:, 2] > -ell / (1 + alpha) - 1e-4)
    assert np.allclose(f_implicit(p, ell, alpha), 0, atol=1e-4)


# ---------------------------------------------------------------------------
# 1. Random rays x random transforms against the independent reference
# ---------------------------------------------------------------------------

TRIALS = [(a, s) for a in ALPHAS for s in range(2)]


@pytest.mark.parametrize("alpha,seed", TRIALS, ids=[f"a{a}-s{s}" for a, s in TRIALS])
def test05_random_rays_random_transforms(variant, alpha, seed):
    tr = random_trial(alpha, seed)
    ref = tr["ref"]
    for c in range(6):
        m = (tr["cat"] == c) & ~ref["ambiguous"]
        assert ref["hit"][m].any(), f"category {c} has no hit"
    assert (~ref["hit"] & ~ref["ambiguous"]).sum() > 100
    shape = conic(alpha, tr["ell"], tr["tmin"], tr["tmax"], tr["xf"])
    what = (f"{variant} alpha={alpha} seed={seed} l={tr['ell']:.3g} theta=[{tr['tmin']:.2f}, "
            f"{tr['tmax']:.2f}] scale={tr['xf'].s:.3g}")
    out = trace(shape, tr["ow"], tr["dw"])
    check_against_reference(out, ref, tr["xf"], tr["ell"], alpha, tr["tmin"], tr["tmax"],
                            tr["L"], tr["ow"], tr["dw"], what)
    test, pt = trace_valid_only(shape, tr["ow"], tr["dw"])
    assert np.array_equal(test, out["valid"])
    assert np.allclose(pt[out["valid"]], out["t"][out["valid"]], rtol=4 * U, atol=0)
    # inside a scene (Embree's user geometry and its bbox cull)
    scene = mi.load_dict({"type": "scene", "s": shape_dict(alpha, tr["ell"], tr["tmin"],
                                                           tr["tmax"], tr["xf"])})
    out_s = trace(scene, tr["ow"], tr["dw"])
    check_against_reference(out_s, ref, tr["xf"], tr["ell"], alpha, tr["tmin"], tr["tmax"],
                            tr["L"], tr["ow"], tr["dw"], what + " (scene)", check_derivs=False)


ELONGATED = [(1.03, 0.5), (1.3, 1.0), (2.9, 0.3), (0.97, 0.0), (0.995, 0.0)]


@pytest.mark.parametrize("alpha,offset", ELONGATED, ids=[f"a{a}" for a, _ in ELONGATED])
@pytest.mark.parametrize("seed", range(2))
def test05b_elongated_mirrors(variant, alpha, offset, seed):
    """Mirrors that reach far from the focus: a hyperboloid patch from
    `offset` degrees above its asymptotes (r up to 450 l) and closed spheroids
    with alpha near 1 (far vertex at 33 and 200 l).  There c_alpha is
    ill-conditioned (1 - alpha y_z small); the plugins' Newton polish on the
    implicit quadric keeps t, p and n within the same float32 tolerances."""
    tmin = theta_limit_deg(alpha) + offset if alpha > 1 else offset
    tr = random_trial(alpha, seed, thetas=(tmin, 180.0))
    shape = conic(alpha, tr["ell"], tr["tmin"], tr["tmax"], tr["xf"])
    what = (f"{variant} alpha={alpha} theta_min={tmin:.2f} R={mirror_size(1, alpha, tmin):.0f} l")
    out = trace(shape, tr["ow"], tr["dw"])
    check_against_reference(out, tr["ref"], tr["xf"], tr["ell"], alpha, tr["tmin"], tr["tmax"],
                            tr["L"], tr["ow"], tr["dw"], what)


@pytest.mark.parametrize("alpha", [0.6, 2.4])
def test06_far_away_rays(variant, alpha):
    """Rays from 10^3..10^4 mirror sizes away: errors stay within float32 of
    the origin's magnitude."""
    rng = np.random.default_rng(123)
    ell = 0.3
    tmin = 30.0 if alpha < 1 else theta_limit_deg(alpha) + 10
    tmax = 180.0
    xf = Xform.random(rng, scale_range=(0.1, 10))
    k = 600
    th = np.radians(rng.uniform(tmin + 1, 179, k))
    tgt = surface_point_local(1.0, alpha, rng.uniform(0, 2 * np.pi, k), th)
    dd = normalize(rng.normal(size=(k, 3)))
    c = np.einsum("ij,ij->i", dd, ref_normal_local(tgt, alpha))
    dd = np.where((c > 0)[:, None], -dd, dd)
    keep = np.abs(c) > 0.2
    tgt, dd = tgt[keep], dd[keep]
    o_loc = tgt - (10 ** rng.uniform(3, 4, len(dd)))[:, None] * dd
    ow, dw = world_rays(xf, ell, o_loc, dd)
    L = scene_scale(xf, ell, alpha, tmin, ow)
    ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, alpha, tmin, tmax,
                        KA * U * L / xf.s)
    out = trace(conic(alpha, ell, tmin, tmax, xf), ow, dw)
    check_against_reference(out, ref, xf, ell, alpha, tmin, tmax, L, ow, dw,
                            f"{variant} far", check_derivs=False)


# ---------------------------------------------------------------------------
# 2. Parameterisation: normals and derivatives against finite differences
# ---------------------------------------------------------------------------

PARAM_CASES = [(0.0, 10.0, 170.0), (0.3, 20.0, 120.0), (0.8, 5.0, 175.0), (0.95, 45.0, 180.0),
               (1.1, None, 170.0), (1.6, None, 180.0), (2.5, None, 160.0)]


@pytest.mark.parametrize("alpha,tmin,tmax", PARAM_CASES)
def test07_parameterization_and_derivatives(variant, alpha, tmin, tmax):
    rng = np.random.default_rng(int(100 * alpha) + 7)
    ell = 10 ** rng.uniform(-0.5, 0.5)
    if tmin is None:
        tmin = theta_limit_deg(alpha) + 8
    xf = Xform.random(rng, scale_range=(0.1, 10), trans=2.0)
    shape = conic(alpha, ell, tmin, tmax, xf)
    L = max(np.abs(xf.T).max(), xf.s * mirror_size(ell, alpha, tmin))
    check_parameterization(shape, xf, ell, alpha, tmin, tmax, L, variant)


@pytest.mark.parametrize("alpha", [0.5, 2.0])
def test08_flip_normals(variant, alpha):
    rng = np.random.default_rng(7)
    xf = Xform.random(rng, scale_range=(0.5, 2))
    ell, tmin, tmax = 1.3, theta_limit_deg(alpha) + 10, 170.0
    check_flip_normals(lambda **kw: conic(alpha, ell, tmin, tmax, xf, **kw), xf, tmin, tmax, rng)


# ---------------------------------------------------------------------------
# 3. Special rays: rim, focus, axis-parallel, inside, degenerate
# ---------------------------------------------------------------------------

RIM_CASES = [(0.5, 70.0, 180.0), (0.5, 70.0, 150.0), (0.9, 30.0, 120.0), (0.2, 0.0, 100.0),
             (1.5, 55.0, 180.0), (2.0, 61.0, 150.0), (2.8, 100.0, 170.0)]


@pytest.mark.parametrize("alpha,tmin,tmax", RIM_CASES)
def test09_rim_hit_and_miss(variant, alpha, tmin, tmax):
    """From the focus just inside / outside theta_min and theta_max; parallel
    to the axis, from the convex side, just inside / outside the rim radius
    and the hole radius where rho(theta) is monotonic on the patch (always for
    the hyperboloid; theta_min >= acos(alpha) for the spheroid)."""
    ell = 0.7
    xf = Xform(Rotation.from_euler("xyz", [20, -35, 70], degrees=True).as_matrix(), 3.0,
               [1.0, -2.0, 0.5])
    shape = conic(alpha, ell, tmin, tmax, xf)
    phis = np.linspace(0, 2 * np.pi, 12, endpoint=False) + 0.1
    dth = 1e-3
    th_in = [max(tmin + dth, 0.5), tmax - dth if tmax < 180 else 179.0]
    th_out = ([tmin - dth] if tmin > 0 else []) + ([tmax + dth] if tmax < 180 else [])
    for ths, expect in ((th_in, True), (th_out, False)):
        for th in ths:
            v = (th - tmin) / (tmax - tmin)
            o, d = focus_rays(xf, phis / (2 * np.pi), np.full(12, v), tmin, tmax)
            out = trace(shape, o, d)
            assert np.all(out["valid"] == expect), f"theta={th}: valid={out['valid']}"
            assert_finite_hits(out)
            if expect:
                p = xf.point(surface_point_local(ell, alpha, phis, np.radians(th)))
                L = xf.s * mirror_size(ell, alpha, tmin) + np.abs(xf.T).max()
                assert np.allclose(out["p"], p, atol=K * U * L)
    monotonic = alpha >= 1 or tmin >= np.degrees(np.arccos(alpha))
    if not monotonic:
        return
    # from below (convex side at the vertex), going +z
    rhos = [(0.9999 * rho_of(ell, alpha, tmin), True), (1.0001 * rho_of(ell, alpha, tmin), False)]
    if tmax < 180:
        rho_h = rho_of(ell, alpha, tmax)
        rhos += [(1.0001 * rho_h, True), (0.9999 * rho_h, False), (0.0, False)]
    else:
        rhos += [(0.0, True)]
    z0 = -20 * ell
    for rho, expect in rhos:
        x, y = rho * np.cos(phis), rho * np.sin(phis)
        o_loc = np.column_stack([x, y, np.full(12, z0)])
        d_loc = np.tile([0.0, 0.0, 1.0], (12, 1))
        ow, dw = f32(xf.point(o_loc)), f32(normalize(xf.vector(d_loc)))
        out = trace(shape, ow, dw)
        assert np.all(out["valid"] == expect), f"rho={rho}: {out['valid']}"
        if expect:
            L = scene_scale(xf, ell, alpha, tmin, ow)
            ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, alpha, tmin, tmax,
                                KA * U * L / xf.s)
            assert ref["hit"].all()
            assert np.allclose(out["t"], ref["t"], atol=K * U * L / ref["cos_inc"].min())


@pytest.mark.parametrize("alpha", [0.0, 0.5, 0.97, 1.05, 2.0, 2.9])
def test10_rays_from_the_focus(variant, alpha):
    """Rays from the focus hit iff their polar angle is in the patch, at
    r(theta) = l / (1 - alpha cos theta), with n . d > 0."""
    rng = np.random.default_rng(11)
    ell = 1.5
    tmin = 20.0 if alpha < 1 else theta_limit_deg(alpha) + 2
    tmax = 160.0
    xf = Xform.random(rng, scale_range=(0.05, 20))
    n = 500
    d_loc = normalize(rng.normal(size=(n, 3)))
    th = polar_angle_deg(d_loc)
    ow, dw = world_rays(xf, 1.0, np.zeros((n, 3)), d_loc)
    out = trace(conic(alpha, ell, tmin, tmax, xf), ow, dw)
    assert_finite_hits(out)
    sure = (np.abs(th - tmin) > 1e-3) & (np.abs(th - tmax) > 1e-3)
    expect = (th >= tmin) & (th <= tmax)
    assert np.array_equal(out["valid"][sure], expect[sure])
    hit = out["valid"] & sure
    th_w = polar_angle_deg(xf.inv_vector(dw[hit]))        # of the float32-rounded rays
    r = polar_r(ell, alpha, np.radians(th_w)) * xf.s
    L = max(np.abs(xf.T).max(), r.max())
    # dr/dtheta amplifies the direction's rounding near the asymptotes
    cond = 1 + alpha * r / (xf.s * ell)
    assert np.all(np.abs(out["t"][hit] - r) <= K * U * L * cond)
    assert np.all(np.einsum("ij,ij->i", out["n"][hit], dw[hit]) > 0)


@pytest.mark.parametrize("alpha", [0.1, 0.7, 0.95, 1.2, 2.5])
def test11_axis_parallel_rays(variant, alpha):
    """Rays parallel to the axis, both ways, within the patch's largest radius,
    against the reference; from below inside the rim every ray hits (the
    implicit quadratic's leading coefficient 1 - alpha^2 is small near
    alpha = 1 and vanishes at 1: no special case here)."""
    rng = np.random.default_rng(5)
    for trial in range(3):
        ell = 10 ** rng.uniform(-1, 1)
        tmin = (rng.uniform(0, 60) if alpha < 1 else theta_limit_deg(alpha) + rng.uniform(3, 30))
        xf = Xform.random(rng)
        n = 300
        rho_max, z_lo, z_hi = patch_extent(alpha, tmin, 180.0)
        rho = rho_max * np.sqrt(rng.uniform(0, 1.2, n)) * ell
        phi = rng.uniform(0, 2 * np.pi, n)
        sgn = rng.choice([-1.0, 1.0], n)
        start = np.where(sgn > 0, z_lo - rng.uniform(0.1, 10, n), z_hi + rng.uniform(0.1, 10, n))
        o_loc = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), start * ell])
        d_loc = np.column_stack([np.zeros(n), np.zeros(n), sgn])
        ow, dw = f32(xf.point(o_loc)), f32(normalize(xf.vector(d_loc)))
        out = trace(conic(alpha, ell, tmin, 180.0, xf), ow, dw)
        assert_finite_hits(out)
        L = scene_scale(xf, ell, alpha, tmin, ow)
        ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, alpha, tmin, 180.0,
                            KA * U * L / xf.s)
        check_against_reference(out, ref, xf, ell, alpha, tmin, 180.0, L, ow, dw,
                                f"axis-parallel alpha={alpha} trial {trial}")
        inside_rim = (rho < 0.999 * ell * rho_of(1.0, alpha, tmin)) & (sgn > 0)
        if alpha >= 1 or tmin >= np.degrees(np.arccos(alpha)):
            assert out["valid"][inside_rim].all()


@pytest.mark.parametrize("alpha", [0.0, 0.4, 0.9, 1.4, 2.2])
def test12_rays_from_inside(variant, alpha):
    """From interior points (f < 0): for the closed spheroid (theta in
    [0, 180]) every ray hits exactly once, at the reference; for partial
    patches and the hyperboloid, against the reference."""
    rng = np.random.default_rng(17)
    ell = 1.3
    xf = Xform.random(rng, scale_range=(0.05, 20))
    patches = [(0.0, 180.0), (25.0, 160.0)] if alpha < 1 else \
        [(theta_limit_deg(alpha) + 4, 180.0), (theta_limit_deg(alpha) + 10, 150.0)]
    for tmin, tmax in patches:
        rho_max, z_lo, z_hi = patch_extent(alpha, tmin, tmax)
        c = rng.uniform(-1, 1, (20000, 3)) * [rho_max, rho_max, 0.5 * (z_hi - z_lo)] + \
            [0, 0, 0.5 * (z_hi + z_lo)]
        o_loc = c[f_implicit(c, 1.0, alpha) < -1e-3][:600]
        d_loc = normalize(rng.normal(size=(len(o_loc), 3)))
        ow, dw = world_rays(xf, ell, o_loc, d_loc)
        out = trace(conic(alpha, ell, tmin, tmax, xf), ow, dw)
        L = scene_scale(xf, ell, alpha, tmin, ow)
        ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, alpha, tmin, tmax,
                            KA * U * L / xf.s)
        check_against_reference(out, ref, xf, ell, alpha, tmin, tmax, L, ow, dw,
                                f"{variant} inside alpha={alpha} [{tmin:.1f}, {tmax}]")
        h = out["valid"]
        assert np.all(np.einsum("ij,ij->i", out["n"][h], dw[h]) > 0)   # concave side
        if alpha < 1 and (tmin, tmax) == (0.0, 180.0):
            assert out["valid"].all(), "a ray from inside the closed spheroid escaped"


@pytest.mark.parametrize("alpha", [0.5, 0.99, 1.01, 2.0])
def test13_degenerate_rays_and_no_nan(variant, alpha):
    """Zero direction, maxt = 0 / below / above the hit, origins on the
    directrix plane z = -l/alpha (where C_alpha^-1 sends them to infinity),
    rays in that plane, rays from the second focus, huge and tiny origins:
    no NaN anywhere, misses have t = inf, and hits are on the surface."""
    ell = 2.0
    xf = Xform(Rotation.from_euler("zyx", [10, 20, 30], degrees=True).as_matrix(), 0.5,
               [3.0, 1.0, -2.0])
    tmin = 10.0 if alpha < 1 else theta_limit_deg(alpha) + 5
    shape = conic(alpha, ell, tmin, 180.0, xf)
    ez = xf.R @ [0, 0, 1.0]
    zv = -ell / (1 + alpha)
    o2 = f32(np.array([xf.point(np.array([0, 0, -10.0]))] * 4))
    d2 = f32(np.array([[0, 0, 0.0]] + [ez] * 3))
    t_hit = (10.0 + zv) * xf.s
    out2 = trace(shape, o2, d2, maxt=np.array([np.inf, 0.0, t_hit * (1 - 1e-4),
                                               t_hit * (1 + 1e-4)]))
    assert list(out2["valid"]) == [False, False, False, True]
    assert np.isinf(out2["t"][:3]).all()
    assert out2["t"][3] == pytest.approx(t_hit, rel=1e-5)
    zd = -ell / alpha                                 # the directrix plane
    rng = np.random.default_rng(9)
    n = 200
    rays_o = [np.column_stack([rng.uniform(-3, 3, (n, 2)), np.full(n, zd)]),     # on it
              np.column_stack([rng.uniform(-3, 3, (n, 2)), np.full(n, zd)]),     # in it
              np.tile(second_focus(ell, alpha), (n, 1)),                         # from F2
              rng.normal(size=(n, 3)) * 1e4,                                     # far away
              rng.normal(size=(n, 3)) * 1e-6]                                    # at the focus
    dirs = [normalize(rng.normal(size=(n, 3))),
            normalize(np.column_stack([rng.normal(size=(n, 2)), np.zeros(n)])),
            normalize(rng.normal(size=(n, 3))),
            normalize(rng.normal(size=(n, 3))),
            normalize(rng.normal(size=(n, 3)))]
    for k, (ol, dl) in enumerate(zip(rays_o, dirs)):
        ow, dw = f32(xf.point(ol)), f32(normalize(xf.vector(dl)))
        out = trace(shape, ow, dw)
        assert_finite_hits(out, f"ray set {k}")
        if k == 1:
            assert not out["valid"].any(), "the directrix plane misses the focus's sheet"
        h = out["valid"]
        L = scene_scale(xf, ell, alpha, tmin, ow)
        on = np.abs(f_implicit(xf.inv_point(out["p"][h]), ell, alpha)) * xf.s
        assert np.all(on <= 4 * K * U * L)
        if k in (0, 2, 4):
            ref = ref_intersect(xf.inv_point(ow), xf.inv_vector(dw), ell, alpha, tmin, 180.0,
                                KA * U * L / xf.s)
            check_against_reference(out, ref, xf, ell, alpha, tmin, 180.0, L, ow, dw,
                                    f"ray set {k}", check_derivs=False)


def test14_scalar_matches_llvm():
    for alpha in (0.6, 1.8):
        tr = random_trial(alpha, 0)
        outs = {}
        for v in ("scalar_rgb", "llvm_ad_rgb"):
            set_variant(v)
            outs[v] = trace(conic(alpha, tr["ell"], tr["tmin"], tr["tmax"], tr["xf"]),
                            tr["ow"], tr["dw"])
        a, b = outs["scalar_rgb"], outs["llvm_ad_rgb"]
        sure = ~tr["ref"]["ambiguous"]
        assert np.array_equal(a["valid"][sure], b["valid"][sure])
        both = a["valid"] & b["valid"] & sure
        assert both.sum() > 200
        tol = 2 * K * U * tr["L"] / np.maximum(tr["ref"]["cos_inc"][both], 1e-3)
        assert np.all(np.abs(a["t"][both] - b["t"][both]) <= tol)
        assert np.all(np.linalg.norm(a["p"][both] - b["p"][both], axis=1) <= tol)


# ---------------------------------------------------------------------------
# 4. Bounding box and surface area
# ---------------------------------------------------------------------------

def exact_world_aabb(ell, alpha, tmin, tmax, xf):
    """World AABB of the transformed patch, independently of the plugin's
    closed form: for each world axis e and sign, the max over the patch of
    w . p with w = +-R^T e is max over theta of |w_xy| rho(theta) + w_z z(theta)
    (the best azimuth), found by a dense grid refined by bounded Brent."""
    def support(w):
        s, wz = np.hypot(w[0], w[1]), w[2]

        def g(th):
            return -(s * rho_of(ell, alpha, th) + wz * z_of(ell, alpha, th))
        grid = np.linspace(tmin, tmax, 4001)
        vals = -g(grid)
        best = vals.max()
        i = int(np.argmax(vals))
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
        if hi > lo:
            r = minimize_scalar(g, bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-12 * max(1.0, tmax)})
            best = max(best, -r.fun)
        return best
    lo, hi = np.empty(3), np.empty(3)
    for i in range(3):
        w = xf.R[i]
        hi[i] = xf.T[i] + xf.s * support(w)
        lo[i] = xf.T[i] - xf.s * support(-w)
    return lo, hi


BBOX_CASES = [(a, s) for a in (0.0, 0.2, 0.5, 0.8, 0.97, 1.02, 1.5, 2.0, 2.9) for s in range(3)]


@pytest.mark.parametrize("alpha,seed", BBOX_CASES, ids=[f"a{a}-s{s}" for a, s in BBOX_CASES])
def test15_bbox_contains_the_patch_and_is_tight(variant, alpha, seed):
    rng = np.random.default_rng([seed, int(alpha * 100)])
    ell = 10 ** rng.uniform(-1, 1)
    tmin, tmax = trial_thetas(rng, alpha, seed)
    for xf in (Xform(), Xform.random(rng)):
        bmin, bmax = np_box(conic(alpha, ell, tmin, tmax, xf).bbox())
        uu, vv = np.meshgrid(np.linspace(0, 1, 181), np.linspace(0, 1, 181))
        pts = xf.point(param_point(ell, alpha, uu.ravel(), vv.ravel(), tmin, tmax))
        assert np.all(pts >= bmin) and np.all(pts <= bmax), "bbox cuts the patch"
        lo, hi = exact_world_aabb(ell, alpha, tmin, tmax, xf)
        ext = (hi - lo).max()
        assert np.all(pts >= lo - 1e-9 * ext) and np.all(pts <= hi + 1e-9 * ext)
        assert np.all(bmin <= lo) and np.all(bmax >= hi), "bbox cuts the exact AABB"
        assert np.allclose(bmin, lo, atol=1e-5 * ext) and np.allclose(bmax, hi, atol=1e-5 * ext), \
            f"bbox not tight: {bmin - lo}, {bmax - hi} (extent {ext:.3g})"


def ref_area(ell, alpha, tmin, tmax, s=1.0):
    """Area as a surface of revolution about z, in z (not theta, the plugin's
    variable): on the surface rho^2 = (l + alpha z)^2 - z^2, so
    rho^2 (1 + rho'^2) = rho^2 + (alpha l + (alpha^2 - 1) z)^2 and
    A = 2 pi int sqrt(rho^2 + (alpha l + (alpha^2 - 1) z)^2) dz."""
    z0, z1 = z_of(ell, alpha, tmax), z_of(ell, alpha, tmin)

    def g(z):
        rho2 = (ell + alpha * z) ** 2 - z ** 2
        return np.sqrt(max(rho2, 0.0) + (alpha * ell + (alpha ** 2 - 1) * z) ** 2)
    val = quad(g, z0, z1, epsabs=0, epsrel=1e-12, limit=500)[0]
    return 2 * np.pi * val * s ** 2


AREA_CASES = [(0.0, 0.0, 180.0), (0.0, 30.0, 120.0), (0.3, 0.0, 180.0), (0.5, 45.0, 180.0),
              (0.9, 10.0, 170.0), (0.99, 0.0, 180.0), (0.999, 5.0, 180.0),
              (1.01, None, 180.0), (1.5, None, 180.0), (2.0, 61.0, 180.0), (2.0, 60.01, 179.0),
              (2.9, None, 140.0), (3.0, 70.53, 180.0)]


@pytest.mark.parametrize("alpha,tmin,tmax", AREA_CASES)
@pytest.mark.parametrize("ell,s", [(1.0, 1.0), (0.25, 3.0), (4.0, 0.01)])
def test16_surface_area(alpha, tmin, tmax, ell, s):
    """Against an independent quadrature, including a hyperboloid patch that
    starts 0.01 degrees from its asymptotes (r ~ 10^4 l) and a long spheroid."""
    set_variant("scalar_rgb")
    if tmin is None:
        tmin = theta_limit_deg(alpha) + 15
    xf = Xform(Rotation.from_euler("xyz", [15, 25, 35], degrees=True).as_matrix(), s,
               [10.0, -3.0, 2.0])
    got = float(np.array(conic(alpha, ell, tmin, tmax, xf).surface_area()).ravel()[0])
    assert got == pytest.approx(ref_area(ell, alpha, tmin, tmax, xf.s), rel=2e-6)


def test16b_area_reference_cross_check():
    """The z-form reference against quadrature of |dp_du x dp_dv| of the (uv)
    parameterisation by central differences, so a wrong reference cannot agree
    with a wrong plugin; and the closed forms: sphere 4 pi l^2, and the whole
    prolate spheroid 2 pi b^2 (1 + a asin(e) / (b e)), a = l/(1-e^2),
    b = l/sqrt(1-e^2)."""
    for ell, alpha, tmin, tmax in ((1.7, 0.4, 30.0, 150.0), (0.3, 0.9, 0.0, 180.0),
                                   (2.0, 1.5, 60.0, 170.0), (1.0, 2.5, 80.0, 100.0)):
        def jac(v):
            dpu, dpv = central_fd(lambda a, b: param_point(ell, alpha, a, b, tmin, tmax),
                                  np.array([0.3]), np.array([v]), h=1e-6)
            return float(np.linalg.norm(np.cross(dpu, dpv)))
        area = quad(jac, 0, 1, epsabs=0, epsrel=1e-10, limit=200)[0]
        assert area == pytest.approx(ref_area(ell, alpha, tmin, tmax), rel=1e-6)
    assert ref_area(1.3, 0.0, 0.0, 180.0) == pytest.approx(4 * np.pi * 1.3 ** 2, rel=1e-12)
    for e in (0.2, 0.7, 0.95):
        a, b = 1 / (1 - e * e), 1 / np.sqrt(1 - e * e)
        closed = 2 * np.pi * b * b * (1 + a * np.arcsin(e) / (b * e))
        assert ref_area(1.0, e, 0.0, 180.0) == pytest.approx(closed, rel=1e-10)


# ---------------------------------------------------------------------------
# 5. Bad input
# ---------------------------------------------------------------------------

BAD = [
    ("spheroid", {"eccentricity": 1.0}, "eccentricity"),
    ("spheroid", {"eccentricity": 1.5}, "eccentricity"),
    ("spheroid", {"eccentricity": -0.1}, "eccentricity"),
    ("spheroid", {"eccentricity": float("nan")}, "eccentricity"),
    ("spheroid", {"eccentricity": float("inf")}, "eccentricity"),
    ("hyperboloid", {"eccentricity": 1.0}, "eccentricity"),
    ("hyperboloid", {"eccentricity": 0.5}, "eccentricity"),
    ("hyperboloid", {"eccentricity": -2.0}, "eccentricity"),
    ("hyperboloid", {"eccentricity": float("nan")}, "eccentricity"),
    ("hyperboloid", {"eccentricity": float("inf")}, "eccentricity"),
    ("paraboloid", {"eccentricity": 1.0}, "eccentricity"),   # fixed: not a property
    ("hyperboloid", {"eccentricity": 2.0, "theta_min": 60.0}, "theta_min"),     # = acos(1/2)
    ("hyperboloid", {"eccentricity": 2.0, "theta_min": 45.0}, "theta_min"),
    ("hyperboloid", {"eccentricity": 3.0, "theta_min": 70.0}, "theta_min"),     # < 70.53
    ("hyperboloid", {"eccentricity": 1.5, "theta_min": 0.0}, "theta_min"),
    ("hyperboloid", {"theta_min": 120.0, "theta_max": 100.0}, "theta_min"),
    ("hyperboloid", {"theta_min": 120.0, "theta_max": 120.0}, "theta_min"),
    ("hyperboloid", {"theta_max": 180.5}, "theta_max"),
    ("hyperboloid", {"theta_min": float("nan")}, "theta_min"),
    ("spheroid", {"theta_min": -1.0}, "theta_min"),
    ("spheroid", {"theta_min": 90.0, "theta_max": 90.0}, "theta_min"),
    ("spheroid", {"theta_max": 181.0}, "theta_max"),
    ("spheroid", {"semi_latus_rectum": 0.0}, "semi_latus_rectum"),
    ("hyperboloid", {"semi_latus_rectum": -1.0}, "semi_latus_rectum"),
    ("spheroid", {"semi_latus_rectum": float("inf")}, "semi_latus_rectum"),
]


@pytest.mark.parametrize("plugin,params,name", BAD,
                         ids=[f"{p}-{list(q.items())}" for p, q, _ in BAD])
def test17_bad_parameters(variant, plugin, params, name):
    with pytest.raises(RuntimeError, match=name):
        mi.load_dict({"type": plugin, **params})


@pytest.mark.parametrize("plugin", ["spheroid", "hyperboloid"])
@pytest.mark.parametrize("kind,m", [
    ("shear", [[1, 0.2, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    ("non-uniform scale", [[1, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    ("mirror", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]),
    ("projection", [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0.5, 1]])])
def test18_bad_to_world_and_emitter(variant, plugin, kind, m):
    with pytest.raises(RuntimeError, match="to_world"):
        mi.load_dict({"type": plugin, "to_world": mi.ScalarTransform4f(m)})
    with pytest.raises(RuntimeError, match="emitter"):
        mi.load_dict({"type": plugin, "emitter": {"type": "area"}})


@pytest.mark.parametrize("alpha", [0.0, 0.3, 1.5])
def test18b_good_edge_parameters_accepted(variant, alpha):
    """theta_min = 0 closes the spheroid (and is refused for alpha >= 1);
    theta_min just above acos(1/alpha) is accepted; to_world updates via
    traverse."""
    lim = theta_limit_deg(alpha)
    s = conic(alpha, 1.0, 0.0 if alpha < 1 else lim + 1e-3, 180.0)
    p = mi.traverse(s)
    p["to_world"] = mi.Transform4f().translate([0, 0, 1.0])
    p.update()
    out = trace(s, np.array([[0, 0, -5.0]]), np.array([[0, 0, 1.0]]))
    assert out["t"][0] == pytest.approx(6.0 - 1 / (1 + alpha), abs=1e-5)


# ---------------------------------------------------------------------------
# 6. The eccentricity limits and the second foci
# ---------------------------------------------------------------------------

def limit_rays(rng, n=300):
    """Rays that hit the unit paraboloid's patch [45, 180] well inside it,
    non-grazing: from the convex side, from the focus and from inside."""
    th = np.radians(rng.uniform(55, 175, n))
    tgt = surface_point_local(1.0, 1.0, rng.uniform(0, 2 * np.pi, n), th)
    nrm = ref_normal_local(tgt, 1.0)
    dd = normalize(rng.normal(size=(n, 3)))
    c = np.einsum("ij,ij->i", dd, nrm)
    dd = np.where((c > 0)[:, None], -dd, dd)
    keep = np.abs(c) > 0.3
    o1, d1 = tgt[keep] - 3 * dd[keep], dd[keep]                 # convex side
    d2 = normalize(tgt)                                          # from the focus
    o3 = np.array([[0.1, -0.2, 0.3]]) + 0 * tgt                  # from inside
    d3 = normalize(tgt - o3)
    return (np.concatenate([o1, np.zeros_like(d2), o3]),
            np.concatenate([d1, d2, d3]))


def test19_alpha_to_one_approaches_the_paraboloid(variant):
    """alpha -> 1 from below (spheroid) and above (hyperboloid): hit distances
    and normals converge to the paraboloid's linearly in |alpha - 1| (the
    slope dt/d(alpha) is the same at every level from 3e-2 down to 1e-4), and
    the slopes from the two sides agree (the family is smooth through
    alpha = 1: the paraboloid is not a special case)."""
    rng = np.random.default_rng(77)
    ell, tmin, tmax = 1.3, 45.0, 180.0
    xf = Xform.random(rng, scale_range=(0.5, 2), trans=2)
    o_loc, d_loc = limit_rays(rng)
    ow, dw = world_rays(xf, ell, o_loc, d_loc)
    L = scene_scale(xf, ell, 1.0, tmin, ow)
    base = trace(conic(1.0, ell, tmin, tmax, xf), ow, dw)
    assert base["valid"].all()
    noise_t, noise_n = 2 * K * U * L, 2 * K * U     # float32 error of a difference of hits
    deltas = (3e-2, 1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6)
    dts, dns = {}, {}
    for sgn in (-1, 1):
        for delta in deltas:
            a = 1.0 + sgn * delta
            out = trace(conic(a, ell, tmin, tmax, xf), ow, dw)
            assert out["valid"].all(), f"alpha={a}: a ray missed"
            assert_finite_hits(out)
            dts[sgn, delta] = out["t"] - base["t"]
            dns[sgn, delta] = out["n"] - base["n"]
    signed = lambda v: np.einsum("ij,ij->i", v, dns[1, 1e-2])   # noqa: E731
    for sgn in (-1, 1):
        s_t = dts[sgn, 1e-2] / 1e-2                   # slopes at the reference level
        s_n = signed(dns[sgn, 1e-2]) / 1e-2
        assert np.abs(s_t).max() > 0.1 * xf.s * ell   # the conics do differ
        for delta in deltas:
            rtol = 0.02 + 3 * delta
            got_t = dts[sgn, delta] / delta
            assert np.all(np.abs(got_t - s_t) <= rtol * np.abs(s_t) + 2 * noise_t / delta + 1e-9), \
                f"side {sgn}, delta={delta}: t not linear in |alpha - 1|"
            got_n = signed(dns[sgn, delta]) / delta
            scale_n = np.linalg.norm(dns[1, 1e-2], axis=1)
            assert np.all(np.abs(got_n - s_n) <= rtol * np.abs(s_n) + 2 * noise_n * scale_n / delta
                          + 1e-9), f"side {sgn}, delta={delta}: n not linear in |alpha - 1|"
            # and the difference itself vanishes (down to float32 noise)
            assert np.abs(dts[sgn, delta]).max() <= 1.1 * np.abs(s_t).max() * delta + noise_t
    # the same slope from both sides: t(1 + d) - t(1) = -(t(1 - d) - t(1)) + O(d^2)
    for delta in (1e-2, 1e-3):
        sp, sm = dts[1, delta] / delta, dts[-1, delta] / delta
        # |sp + sm| = |t''| delta: second order, bounded by the first-order scale
        assert np.all(np.abs(sp + sm) <= 10 * delta * np.abs(sp).max() + 2 * noise_t / delta)
        assert np.median(np.abs(sp + sm)) <= 0.02 * np.median(np.abs(sp))


def test20_alpha_zero_is_mitsubas_sphere(variant):
    """The spheroid with alpha = 0 and theta in [0, 180] is the sphere of
    radius l about the focus: same hits, t and normals as Mitsuba's own
    `sphere` (placed with the same to_world) for the same rays."""
    rng = np.random.default_rng(99)
    for trial in range(3):
        ell = 10 ** rng.uniform(-1, 1)
        xf = Xform.random(rng, scale_range=(0.05, 20))
        ours = conic(0.0, ell, 0.0, 180.0, xf)
        sph = mi.load_dict({"type": "sphere", "to_world": xf.mi() @
                            mi.ScalarTransform4f().scale(ell)})
        n = 600
        tgt = normalize(rng.normal(size=(n, 3))) * rng.uniform(0, 1.3, n)[:, None]
        dd = normalize(rng.normal(size=(n, 3)))
        o_loc = np.concatenate([tgt - rng.uniform(0.5, 10, n)[:, None] * dd,
                                rng.uniform(-0.5, 0.5, (n // 3, 3))])       # outside, inside
        d_loc = np.concatenate([dd, normalize(rng.normal(size=(n // 3, 3)))])
        ow, dw = world_rays(xf, ell, o_loc, d_loc)
        a, b = trace(ours, ow, dw), trace(sph, ow, dw)
        assert_finite_hits(a)
        # grazing lines (closest approach within 1e-4 of the radius) may differ
        ou, du = xf.inv_point(ow), normalize(xf.inv_vector(dw))
        dist = np.linalg.norm(np.cross(ou, du), axis=1)
        sure = np.abs(dist - ell) > 1e-4 * ell
        assert np.array_equal(a["valid"][sure], b["valid"][sure])
        both = a["valid"] & b["valid"] & sure
        assert both.sum() > n / 3
        L = scene_scale(xf, ell, 0.0, 0.0, ow)
        cosi = np.abs(np.einsum("ij,ij->i", b["n"][both], dw[both]))
        tol = K * U * L / np.maximum(cosi, 1e-3)
        assert np.all(np.abs(a["t"][both] - b["t"][both]) <= tol)
        assert np.all(np.linalg.norm(a["p"][both] - b["p"][both], axis=1) <= tol)
        assert np.allclose(a["n"][both], b["n"][both], atol=1e-5 / np.maximum(cosi, 1e-2)[:, None])


@pytest.mark.parametrize("alpha", [0.2, 0.6, 0.9, 1.2, 2.0, 2.8])
def test21_second_focus_reflection(variant, alpha):
    """The documented second focus F2 = (0, 0, 2 alpha l / (1 - alpha^2)):
    spheroid: rays from the focus reflect (inside) through F2; hyperboloid:
    rays aimed at the focus from the convex side reflect towards F2.  Checked with the independent reference
    normal in float64 (the formula) and with the plugin's hits and normals."""
    rng = np.random.default_rng(int(alpha * 10))
    ell = 1.1
    tmin = 10.0 if alpha < 1 else theta_limit_deg(alpha) + 5
    tmax = 175.0
    xf = Xform.random(rng, scale_range=(0.2, 5), trans=2)
    F2 = second_focus(ell, alpha)
    n = 200
    th = np.radians(rng.uniform(tmin + 1, tmax - 1, n))
    p = surface_point_local(ell, alpha, rng.uniform(0, 2 * np.pi, n), th)
    nl = ref_normal_local(p, alpha)
    if alpha < 1:
        d_in = normalize(p)                       # from the focus, out to the mirror
    else:
        d_in = -normalize(p)                      # towards the focus, from outside
    d_out = d_in - 2 * np.einsum("ij,ij->i", d_in, nl)[:, None] * nl
    # float64, formula: the reflected line through p passes through F2
    w = F2 - p
    miss = np.linalg.norm(np.cross(w, d_out), axis=1) / np.linalg.norm(w, axis=1)
    assert miss.max() < 1e-12
    # ... forwards: the reflected ray travels towards F2 (through it, for the
    # spheroid; for the hyperboloid F2 is on the convex side, where it goes)
    assert np.all(np.einsum("ij,ij->i", w, d_out) > 0)
    # the plugin: trace the incoming rays, reflect with si.n
    o_loc = np.zeros_like(p) if alpha < 1 else p - 5 * ell * d_in
    ow, dw = world_rays(xf, 1.0, o_loc, d_in)
    out = trace(conic(alpha, ell, tmin, tmax, xf), ow, dw)
    assert out["valid"].all()
    nw = out["n"]
    r = dw - 2 * np.einsum("ij,ij->i", dw, nw)[:, None] * nw
    F2w = xf.point(F2)
    ww = F2w - out["p"]
    miss = np.linalg.norm(np.cross(ww, r), axis=1)
    L = scene_scale(xf, ell, alpha, tmin, ow) + np.linalg.norm(F2w)
    assert miss.max() <= 1e-5 * np.linalg.norm(ww, axis=1).max() + K * U * L


# ---------------------------------------------------------------------------
# 7. Rendering
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("alpha", [0.6, 2.0])
def test22_render_path_conductor(variant, alpha):
    """A small catadioptric-like scene: a perspective camera at the second
    focus looking at the conductor mirror, a lit diffuse ball and a constant
    sky; path tracing gives a finite, non-black image that differs from the
    same scene without the mirror."""
    ell = 1.0
    xf = Xform(Rotation.from_euler("xyz", [30, 0, 45], degrees=True).as_matrix(), 2.0,
               [1.0, 0.0, -1.0])
    F2 = second_focus(ell, alpha)
    tmin = 60.0 if alpha < 1 else theta_limit_deg(alpha) + 20
    look = [0, 0, -ell] if alpha < 1 else [0, 0, 0]    # the mirror's vertex side / the focus
    up = [1, 0, 0]
    ball = [0.0, 0.0, 5.0] if alpha < 1 else [1.5, 0.0, -2.5]    # outside the mirror
    cam = mi.ScalarTransform4f().look_at(origin=xf.point(F2).tolist(),
                                         target=xf.point(np.array(look, float)).tolist(),
                                         up=(xf.R @ up).tolist())

    def scene(with_mirror):
        d = {"type": "scene", "integrator": {"type": "path", "max_depth": 6},
             "sensor": {"type": "perspective", "fov": 60, "to_world": cam,
                        "sampler": {"type": "independent", "sample_count": 4},
                        "film": {"type": "hdrfilm", "width": 24, "height": 24,
                                 "rfilter": {"type": "box"}}},
             "env": {"type": "constant", "radiance": {"type": "rgb", "value": 0.25}},
             "light": {"type": "point", "position": xf.point(np.array([0, 2.0, 1.0])).tolist(),
                       "intensity": {"type": "rgb", "value": 20.0}},
             "ball": {"type": "sphere", "center": xf.point(np.array(ball)).tolist(),
                      "radius": 0.4 * xf.s,
                      "bsdf": {"type": "diffuse",
                               "reflectance": {"type": "rgb", "value": [0.8, 0.2, 0.1]}}}}
        if with_mirror:
            # the spheroid is seen from inside: Mitsuba's conductor reflects
            # on the side the normal points to, hence flip_normals
            d["mirror"] = shape_dict(alpha, ell, tmin, 180.0, xf, flip_normals=alpha < 1,
                                     bsdf={"type": "conductor", "material": "Au"})
        return mi.load_dict(d)
    img = np.array(mi.render(scene(True), spp=4))
    assert img.shape[:2] == (24, 24)
    assert np.all(np.isfinite(img))
    assert img.min() >= 0 and img[..., :3].mean() > 0.01, "black image"
    ref = np.array(mi.render(scene(False), spp=4))
    assert np.abs(img - ref).mean() > 1e-3, "the mirror is not seen"

"""Float32 precision of the conic mirror plugins (issue #10, "Rigs and mirrors"),
at a size CI affords; ``validation/fuzz_mirrors.py`` runs the same checks on
1e7 rays per mirror type and writes ``validation/fuzz_mirrors.md``.

The reference is that script's independent solver: the implicit surface
``|p| = ell + alpha p_z`` met by the ray in extended precision (numpy
``longdouble``: the squared form's roots, each polished by Newton's method on
the unsquared one), the patch tested on the polar angle ``atan2(rho, z)``;
nothing of ``plugins/conic.h`` (the conic transform, the expansion about the
closest approach, the rim tests).  It is itself held here to the bisection
reference of ``tests/shape_helpers.py`` (``ref_roots``).

The bounds (EPS = 2^-24, L = |o| + |p| + |T| in world units: the sizes of
the float32 ray origin, hit and mirror focus): the returned point is within
16 EPS L of the true surface and of the ray (backward error), within
16 EPS L / cos_inc of the exact hit (forward error); the normal within 1e-5 rad
of the true normal at the point's nearest surface point, beyond the normal's
own change over the point's float32 uncertainty (kappa 4 EPS L, kappa <=
1 / (s ell) the surface's largest curvature); the derivatives within 1e-4
relative; no hit/miss disagreement outside a margin of 16 EPS L about
tangency, the rims, the ray's origin and (hyperboloid) the other sheet; no
non-finite value.  The bounds apply to every hit, also where the float32
data do not resolve the mirror (16 EPS L > s ell: counted apart in the
report).  The script's docstring says why each is the float32 floor.

Families: random, axial, through the focus, tangent, from the surface, from
near it, from far away; mirrors: paraboloid, spheroid (alpha from 0 to
1 - 2^-25) and hyperboloid (1 + 2^-24 to 1e4), semi-latus rectum 1e-2 to
1e2, random to_world; and the catadioptric sensor's rigs.
"""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins with Mitsuba)
import mitsuba as mi

from shape_helpers import ref_roots

ROOT = Path(__file__).resolve().parents[2]


def _load_fuzz():
    """validation/fuzz_mirrors.py as a module (registered before it runs, as
    its dataclasses need)."""
    name = "raycga_validation_fuzz_mirrors"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "validation" / "fuzz_mirrors.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


F = _load_fuzz()
KINDS = F.KINDS

#: rays per mirror type (split over the seven families) and per batch (one random mirror each)
SIZE = {"llvm_ad_rgb": (7 * 6000, 3000), "scalar_rgb": (7 * 120, 60)}


def _assert_clean(tallies, what):
    bad = {k: t.failures() for k, t in tallies.items() if t.failures()}
    detail = {k: {m: v[1] for m, v in tallies[k].worst.items()
                  if m.startswith("first") or (m in F.LIMITS and not v[0] <= F.LIMITS[m])}
              for k in bad}
    assert not bad, f"{what}: {bad}\n{detail}"
    assert sum(t.hits for t in tallies.values()) > 0


@pytest.mark.parametrize("kind", KINDS)
def test_random_mirrors_and_families(variant, kind):
    """Every family of rays on seeded random mirrors of one plugin: within the
    bounds, no disagreement, no NaN."""
    n, batch = SIZE[variant]
    tallies = F.fuzz_shapes(kind, variant, n, batch, seed=2026)
    _assert_clean(tallies, f"{variant} {kind}")


def test_catadioptric_sensor_rigs(variant):
    """The sensor's reflected rays start on the mirror at the camera ray's
    exact hit and leave in the reflected direction, for every rig."""
    n = 6 * (4000 if variant.startswith("llvm") else 40)
    tallies = F.fuzz_sensor(variant, n, n // 6, seed=2026)
    _assert_clean(tallies, f"{variant} catadioptric")


@pytest.mark.parametrize("alpha", [0.999, 0.9999, 0.99999, 1 - 1e-7, 1 - 2.0 ** -25])
def test_far_vertex_of_a_long_spheroid(variant, alpha):
    """The issue's case: theta_min = 0, axial rays from inside onto the far
    vertex z = ell / (1 - alpha) (and near it).  Before the fix the hit was the far
    vertex of the spheroid of eccentricity fl32(alpha), ell (alpha -
    fl32(alpha)) / (1 - alpha)^2 away (1.48 ell and 35.9 degrees of normal at
    alpha = 0.9999), and fl32(1 - 2^-25) = 1 made it a paraboloid."""
    ell = 1.0
    shape = mi.load_dict({"type": "spheroid", "eccentricity": alpha, "semi_latus_rectum": ell,
                          "theta_min": 0.0, "theta_max": 180.0})
    scene = mi.load_dict({"type": "scene", "m": shape})
    z_far = ell / (1.0 - alpha)
    b = ell / math.sqrt((1.0 - alpha) * (1.0 + alpha))         # semi-minor axis
    rho = np.r_[0.0, np.geomspace(1e-4, 0.3, 15)] * b
    z_c = alpha * ell / ((1.0 - alpha) * (1.0 + alpha))        # the centre: inside for rho < b
    o = np.c_[rho, np.zeros_like(rho), np.full_like(rho, z_c)]
    d = np.tile([0.0, 0.0, 1.0], (len(rho), 1))
    out = F.trace(scene, o, d)
    assert out["valid"].all()
    # exact: the far root of x^2 + y^2 + (1 - alpha^2) z^2 - 2 alpha ell z - ell^2 = 0 on x = rho
    e = (1.0 - alpha) * (1.0 + alpha)
    z = (alpha * ell + np.sqrt((alpha * ell) ** 2 + e * (ell ** 2 - rho ** 2))) / e
    p_ref = np.c_[rho, np.zeros_like(rho), z]
    n_ref = np.c_[rho, np.zeros_like(rho), e * z - alpha * ell]
    n_ref /= np.linalg.norm(n_ref, axis=1, keepdims=True)
    L = np.linalg.norm(o, axis=1) + np.linalg.norm(p_ref, axis=1)
    cos = np.abs(n_ref[:, 2])
    err = np.linalg.norm(out["p"] - p_ref, axis=1) * cos / (F.EPS * L)
    assert err.max() <= F.K_FORWARD, err.max()
    assert np.allclose(out["p"][0], [0.0, 0.0, z_far], rtol=0, atol=4 * F.EPS * z_far)
    t_err = np.abs(out["t"] - (z - z_c)) * cos / (F.EPS * L)
    assert t_err.max() <= F.K_FORWARD, t_err.max()
    # the normal: curvature ~1/ell at the vertex, so the point's own rounding
    # (a few EPS z_far) turns it by that much
    ang = F._angle(out["n"], n_ref)
    assert np.all(ang <= F.NORMAL_TOL + F.K_NORMAL * F.EPS * L / ell), ang.max()
    assert np.all(np.isfinite(out["dp_du"])) and np.all(np.isfinite(out["dp_dv"]))


@pytest.mark.parametrize("alpha", [1.0 + 2.0 ** -24, 1.0 + 1e-6, 1.0001, 1.01])
def test_hyperboloid_near_its_asymptotes(variant, alpha):
    """alpha -> 1+: rays from the focus hitting the sheet close to the
    asymptotic cone, where r(theta) = ell / (1 - alpha cos theta) is huge."""
    ell = 1.0
    lim = math.degrees(math.acos(1.0 / alpha))
    tmin = lim + 1e-3 * (180.0 - lim)
    shape = {"type": "hyperboloid", "eccentricity": alpha, "semi_latus_rectum": ell,
             "theta_min": tmin}
    scene = mi.load_dict({"type": "scene", "m": shape})
    th = np.radians(np.linspace(tmin + 1e-3 * (180.0 - tmin), 179.0, 40))
    d = np.c_[np.sin(th), np.zeros_like(th), np.cos(th)].astype(np.float32).astype(np.float64)
    o = np.zeros_like(d)
    out = F.trace(scene, o, d)
    assert out["valid"].all()
    thd = np.arctan2(d[:, 0], d[:, 2])
    r = ell / (1.0 - alpha * np.cos(thd))
    p_ref = r[:, None] * np.c_[np.sin(thd), np.zeros_like(thd), np.cos(thd)]
    y = p_ref / r[:, None]
    n_ref = y - [0.0, 0.0, alpha]
    n_ref /= np.linalg.norm(n_ref, axis=1, keepdims=True)
    L = np.linalg.norm(p_ref, axis=1)
    cos = np.abs(np.sum(n_ref * d, axis=1))
    err = np.linalg.norm(out["p"] - p_ref, axis=1) * cos / (F.EPS * L)
    assert err.max() <= F.K_FORWARD, err.max()
    ang = F._angle(out["n"], n_ref)
    assert np.all(ang <= F.NORMAL_TOL + F.K_NORMAL * F.EPS * L / ell), ang.max()


def test_large_alpha_hyperboloid_near_its_asymptotes_and_vertex(variant):
    """alpha = 1e4: the sheet is nearly the plane p_z = -1/alpha, the other
    sheet passes 2/(alpha^2 - 1) below the vertex, and a rim near the
    asymptote (theta_min within 1e-4 degrees of acos(1/alpha)) is nearly
    level: the rim is tested on the normal line there, not on the height
    (conic.h: ConicRim), and the first solve's rounding is redone above 16
    roundoffs (RAYCGA_SECOND_SOLVE_ABOVE).  Every family on mirrors of that
    kind: within the bounds, no disagreement."""
    rng = np.random.default_rng(10_000)
    per = 2500 if variant.startswith("llvm") else 40
    for _ in range(4):
        case = F.random_case("hyperboloid", rng, alpha=1e4)
        scene = mi.load_dict({"type": "scene", "m": case.shape_dict()})
        for fam in F.FAMILIES:
            o, d = F.family_rays(case, fam, per, rng)
            tal = F.evaluate(case, fam, o, d, F.trace(scene, o, d))
            assert not tal.failures(), (fam, tal.failures(), case.label())


def test_other_sheet_is_a_candidate_near_a_large_alpha_vertex():
    """The reference's other sheet: an axial ray down through the vertex of
    the alpha = 1e4 hyperboloid meets the focus's sheet at p_z = -1/(1 + alpha)
    and the other at -1/(alpha - 1), 2/(alpha^2 - 1) apart (below float32's
    resolution at the vertex), and both roots are ambiguous, so that a plugin
    may return either; at alpha = 3 they are far apart and the focus's root
    is robust."""
    for alpha, ambiguous in ((1e4, True), (3.0, False)):
        o = np.array([[0.0, 0.0, 0.5]], dtype=np.longdouble)
        d = np.array([[0.0, 0.0, -1.0]], dtype=np.longdouble)
        focus, other = F.reference_roots(o, d, alpha, other=True)
        p_focus = 0.5 - float(np.nanmin(focus))
        p_other = 0.5 - float(np.nanmin(other))
        assert math.isclose(p_focus, -1.0 / (1.0 + alpha), rel_tol=1e-12)
        assert math.isclose(p_other, -1.0 / (alpha - 1.0), rel_tol=1e-9)
        case = F.Case("hyperboloid", alpha, 1.0, F.limit_deg(alpha) + 1.0, 180.0, np.eye(4))
        R = F.classify(case, o.astype(np.float64), d.astype(np.float64), focus,
                       o, d, other_t=other)
        first = int(np.nanargmin(np.where(R.cand[0], R.t[0], np.nan)))
        assert bool(R.robust[0, first]) is not ambiguous
        assert int(R.cand[0].sum()) == (2 if ambiguous else 1)


def test_direct_shape_path_matches_the_reference(llvm):
    """shape.ray_intersect (Dr.Jit's arrays, not Embree's packets) on the hard
    mirrors: the same bounds."""
    rng = np.random.default_rng(7)
    for kind, alpha in (("spheroid", 0.9999), ("hyperboloid", 1.0001), ("paraboloid", 1.0),
                        ("hyperboloid", 1e4)):
        case = F.random_case(kind, rng, alpha=alpha)
        shape = mi.load_dict(case.shape_dict())
        for fam in ("random", "focus", "on_surface", "far"):
            o, d = F.family_rays(case, fam, 3000, rng)
            tal = F.evaluate(case, fam, o, d, F.trace(shape, o, d))
            assert not tal.failures(), (kind, fam, tal.failures(), case.label())


def test_reference_agrees_with_bisection():
    """The fuzzing's reference roots (quadratic + Newton in longdouble) are the
    bisection roots of tests/shape_helpers.py (a third, slower method)."""
    rng = np.random.default_rng(3)
    for kind, alpha in (("spheroid", 0.3), ("spheroid", 0.999), ("paraboloid", 1.0),
                        ("hyperboloid", 1.5), ("hyperboloid", 100.0)):
        case = F.random_case(kind, rng, alpha=alpha)
        o, d = F.family_rays(case, "random", 400, rng)
        ou, du = F.to_unit(case, o, d)
        ours = F.reference_roots(ou, du, alpha).astype(np.float64)
        t1, t2, _ = ref_roots(ou.astype(np.float64), du.astype(np.float64), 1.0, alpha)
        theirs = np.sort(np.c_[t1, t2], axis=1)
        both = np.isfinite(ours) & np.isfinite(theirs)
        scale = np.linalg.norm(ou.astype(np.float64), axis=1)[:, None] + 1.0
        dn = np.linalg.norm(du.astype(np.float64), axis=1)[:, None]
        assert np.all(np.abs(ours - theirs)[both] * dn.repeat(2, 1)[both]
                      <= 1e-9 * scale.repeat(2, 1)[both])
        # the same roots exist (bisection misses only grazing ones)
        assert np.mean(np.isfinite(ours) == np.isfinite(theirs)) > 0.99

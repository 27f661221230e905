"""The Python twin (raycga/geometry/mirror.py) held to the compiled C++
(plugins/conic_mirror.h, plugins/conic.h, plugins/conic_shape.h) through
Mitsuba, in ``scalar_rgb`` and ``llvm_ad_rgb`` (a failure, not a skip, when a
variant or Dr.Jit's LLVM backend is not available).

For each shape plugin (``paraboloid``: alpha = 1; ``spheroid``: 0 <= alpha <
1; ``hyperboloid``: alpha > 1), seeded random mirrors (alpha, ell, theta_min,
theta_max) and seeded random ``to_world`` (rigid motion and uniform scale):

- ``surface_area()`` is ``ConicMirror.surface_area()`` times scale^2;
- ``bbox()`` holds the world image of the patch and is tight: its faces are
  the world support of ``ConicMirror.support`` along the world axes, within
  the plugin's padding (1e-6 of the box's size) and float32 rounding;
- rays from the focus hit at ``ConicMirror.point`` with the normal
  ``ConicMirror.normal`` (away from the focus; reversed by ``flip_normals``),
  and rays whose polar angle is outside the patch miss;
- ``mi.traverse`` exposes the parameters (float32) and the defaults are the
  Python's;
- the plugins reject exactly the parameters the Python constructor rejects,
  with the same wording;
- every twinned name of conic_mirror.h / conic.h exists on the Python side
  (the headers are parsed, so a rename on either side fails).

Float32 tolerances are K U L: U = 2^-24, K = 32, L the scene's size (|focus|
+ distance of the hit from it), divided by the incidence cosine of the ray on
the mirror (the hit's error along the ray); the normal's is K U (1 + 1/N), N =
|y - alpha e_z| the length conic_normal normalises.  (Measured: at most 4.4
U L / cos and 8.6 U (1 + 1/N), both variants.)
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import raycga  # noqa: F401  (makes the plugins loadable)
import mitsuba as mi

from raycga.geometry import mirror as pymirror
from raycga.geometry.mirror import ConicMirror, solve_mirror

pytestmark = pytest.mark.mitsuba

PLUGIN_DIR = Path(__file__).resolve().parents[2] / "plugins"
U = 2.0 ** -24
K = 32.0
F32 = np.float32

# plugin -> eccentricities tested
PLUGIN_ALPHAS = [("paraboloid", 1.0), ("spheroid", 0.0), ("spheroid", 0.3), ("spheroid", 0.9),
                 ("hyperboloid", 1.5), ("hyperboloid", 3.0)]
SEEDS = [0, 1, 2, 3]


# ---------------------------------------------------------------- helpers

from mirror_helpers import limit_deg, sph, theta_deg_of  # noqa: E402


class World:
    """to_world = [A | T], A = s R, as the float32 matrix Mitsuba receives
    (all the Python side uses is that rounded matrix, in float64)."""

    def __init__(self, rng):
        R = Rotation.random(random_state=rng).as_matrix()
        s = 10.0 ** rng.uniform(-1.0, 1.0)
        M = np.eye(4)
        M[:3, :3] = s * R
        M[:3, 3] = rng.uniform(-3.0, 3.0, 3) * s * rng.choice([0.0, 1.0, 10.0])
        self.M = M.astype(F32).astype(np.float64)
        self.A, self.T = self.M[:3, :3], self.M[:3, 3].copy()
        self.Ainv = np.linalg.inv(self.A)
        # the plugin's scale: the rms length of the columns (conic_mirror.h: set_to_world)
        self.s = math.sqrt(np.trace(self.A.T @ self.A) / 3.0)

    def mi(self):
        return mi.ScalarTransform4f(self.M.tolist())

    def point(self, p):
        return p @ self.A.T + self.T

    def normal(self, n):
        n = n @ self.A.T
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


def random_case(plugin, alpha, seed):
    """A seeded random mirror (ConicMirror), its plugin dict and its World."""
    rng = np.random.default_rng([seed, int(round(alpha * 10)), len(plugin)])
    ell = float(10.0 ** rng.uniform(-1.5, 1.5))
    lim = limit_deg(alpha)
    kind = seed % 4
    if kind == 0:                                     # the plugins' defaults
        tmin, tmax = None, None
    elif kind == 1:                                   # a band inside (0, 180)
        tmin = rng.uniform(lim + 2.0, 140.0)
        tmax = rng.uniform(tmin + 5.0, 178.0)
    elif kind == 2:                                   # the whole sheet (from the cone + 1 degree)
        tmin, tmax = (0.0 if alpha < 1 else lim + rng.uniform(1.0, 3.0)), 180.0
    else:                                             # a cap about the far vertex, or a rim
        tmin = 0.0 if alpha < 1 else lim + rng.uniform(2.0, 10.0)
        tmax = rng.uniform(90.0, 175.0)
    w = World(rng)
    d = {"type": plugin, "semi_latus_rectum": ell, "to_world": w.mi()}
    if plugin != "paraboloid":
        d["eccentricity"] = alpha
    if tmin is not None:
        d["theta_min"], d["theta_max"] = float(tmin), float(tmax)
        m = ConicMirror(alpha, ell, float(tmin), float(tmax))
    else:
        m = ConicMirror(alpha, ell)
    return m, d, w, rng


def case_params(fn):
    fn = pytest.mark.parametrize("seed", SEEDS)(fn)
    return pytest.mark.parametrize("plugin,alpha", PLUGIN_ALPHAS,
                                   ids=[f"{p}-{a}" for p, a in PLUGIN_ALPHAS])(fn)


def trace(scene, o, d):
    """World rays (N,3) through the scene in the current variant: valid, t, p, n (float64)."""
    o = np.asarray(o, np.float64)
    d = np.asarray(d, np.float64)
    if mi.variant().startswith("scalar"):
        out = dict(valid=np.empty(len(o), bool), t=np.empty(len(o)), p=np.empty((len(o), 3)),
                   n=np.empty((len(o), 3)))
        for i in range(len(o)):
            si = scene.ray_intersect(mi.Ray3f(mi.Point3f(*o[i]), mi.Vector3f(*d[i])))
            out["valid"][i] = bool(si.is_valid())
            out["t"][i], out["p"][i], out["n"][i] = si.t, si.p, si.n
        return out
    ray = mi.Ray3f(mi.Point3f(np.ascontiguousarray(o.T, F32)),
                   mi.Vector3f(np.ascontiguousarray(d.T, F32)))
    si = scene.ray_intersect(ray)
    return dict(valid=np.array(si.is_valid()), t=np.array(si.t, np.float64),
                p=np.array(si.p, np.float64).T, n=np.array(si.n, np.float64).T)


# ---------------------------------------------------------------- area and box

@case_params
def test_surface_area(variant, plugin, alpha, seed):
    m, d, w, _ = random_case(plugin, alpha, seed)
    shape = mi.load_dict(d)
    got = float(np.ravel(np.array(shape.surface_area()))[0])
    want = m.surface_area() * w.s ** 2
    assert got == pytest.approx(want, rel=4 * U), (got, want)     # float32 rounding of the double


@case_params
def test_bbox_holds_the_patch_and_is_tight(variant, plugin, alpha, seed):
    m, d, w, _ = random_case(plugin, alpha, seed)
    box = mi.load_dict(d).bbox()
    lo, hi = np.array(box.min, np.float64), np.array(box.max, np.float64)
    # the world support along +-e_i: e_i . (A p + T) = T_i + (A^T e_i) . p
    want_hi = np.array([w.T[i] + m.support(w.A[i]) for i in range(3)])
    want_lo = np.array([w.T[i] - m.support(-w.A[i]) for i in range(3)])
    ext = float(np.max(want_hi - want_lo))
    # the plugin pads by 1e-6 of the box's size, then rounds outwards to float32:
    # each face is beyond the support by the pad plus less than one float32 ulp
    pad = 1e-6 * ext
    ulp = lambda x: np.spacing(np.abs(x).astype(F32)).astype(np.float64)      # noqa: E731
    fuzz = 1e-12 * (ext + np.abs(w.T))
    for beyond, want in ((want_lo - lo, want_lo), (hi - want_hi, want_hi)):
        assert np.all(beyond >= pad - fuzz), (beyond / ext, lo, hi, want_lo, want_hi)
        assert np.all(beyond <= pad + 1.01 * ulp(want) + fuzz), (beyond / ext, lo, hi, want_lo,
                                                                want_hi)
    # the world image of the patch (a dense sample) is inside, and reaches the faces
    th = np.radians(np.linspace(m.theta_min, m.theta_max, 721))
    ph = np.linspace(0.0, 2 * np.pi, 721)
    P = w.point(m.point(sph(th[:, None], ph[None, :])).reshape(-1, 3))
    assert np.all(P >= lo) and np.all(P <= hi)
    # (the sample misses the faces by at most its spacing: 1/4 degree of arc)
    gap = 0.01 * ext
    assert np.all(P.min(axis=0) - lo <= gap) and np.all(hi - P.max(axis=0) <= gap)


# ---------------------------------------------------------------- rays from the focus

@case_params
@pytest.mark.parametrize("flip", [False, True])
def test_rays_from_the_focus(variant, plugin, alpha, seed, flip):
    m, d, w, rng = random_case(plugin, alpha, seed)
    d["flip_normals"] = flip
    scene = mi.load_dict({"type": "scene", "m": d})
    margin = 0.01                                                  # degrees
    n = 300
    # directions in the patch (uniform in theta, and in cos theta), then outside it
    lo_in, hi_in = m.theta_min + margin, m.theta_max - margin
    t_in = np.r_[rng.uniform(lo_in, hi_in, n // 2),
                 np.degrees(np.arccos(rng.uniform(math.cos(math.radians(hi_in)),
                                                  math.cos(math.radians(lo_in)), n - n // 2)))]
    outside = []
    if m.theta_min > margin:
        outside.append(rng.uniform(0.0, m.theta_min - margin, n))
    if m.theta_max < 180.0 - margin:
        outside.append(rng.uniform(m.theta_max + margin, 180.0, n))
    t_out = np.concatenate(outside) if outside else np.zeros(0)
    u_loc = np.r_[sph(np.radians(t_in), rng.uniform(0, 2 * np.pi, t_in.size)),
                  sph(np.radians(t_out), rng.uniform(0, 2 * np.pi, t_out.size))]
    dirs = (u_loc @ w.A.T * rng.uniform(0.5, 2.0, (len(u_loc), 1))).astype(F32).astype(np.float64)
    u_loc = dirs @ w.Ainv.T                         # the local direction of the float32 ray
    t_deg = theta_deg_of(u_loc)
    should_hit = (t_deg >= m.theta_min + 0.5 * margin) & (t_deg <= m.theta_max - 0.5 * margin)
    should_miss = (t_deg <= m.theta_min - 0.5 * margin) | (t_deg >= m.theta_max + 0.5 * margin)
    assert should_hit.sum() >= n - 2 and (t_out.size == 0 or should_miss.sum() >= 0.9 * t_out.size)

    out = trace(scene, np.broadcast_to(w.T, dirs.shape), dirs)
    np.testing.assert_array_equal(out["valid"][should_hit], True)
    np.testing.assert_array_equal(out["valid"][should_miss], False)

    h = should_hit
    p_loc = m.point(u_loc[h])
    p_w = w.point(p_loc)
    n_w = w.normal(m.normal(p_loc)) * (-1.0 if flip else 1.0)
    # incidence cosine of the ray on the mirror, and the scene's size at the hit
    y = u_loc[h] / np.linalg.norm(u_loc[h], axis=-1, keepdims=True)
    cos_inc = np.abs(np.sum(y * m.normal(p_loc), axis=-1))
    L = np.linalg.norm(w.T) + np.linalg.norm(p_w - w.T, axis=-1)
    err = np.linalg.norm(out["p"][h] - p_w, axis=-1)
    tol = K * U * L / np.minimum(cos_inc, 1.0)
    assert np.all(err <= tol), (err / (U * L)).max()
    t_want = np.linalg.norm(p_w - w.T, axis=-1) / np.linalg.norm(dirs[h], axis=-1)
    np.testing.assert_array_less(np.abs(out["t"][h] - t_want),
                                 tol / np.linalg.norm(dirs[h], axis=-1))
    # the normal: away from the focus, reversed by flip_normals
    # (its rounding grows as 1/|y - alpha e_z|, the length normalised by conic_normal)
    nerr = np.linalg.norm(out["n"][h] - n_w, axis=-1)
    N = np.linalg.norm(y - np.array([0.0, 0.0, alpha]), axis=-1)
    assert np.all(nerr <= K * U * (1.0 + 1.0 / N)), (nerr / (U * (1 + 1 / N))).max()
    side = np.sum(out["n"][h] * (out["p"][h] - w.T), axis=-1)
    assert np.all(side < 0) if flip else np.all(side > 0)


# ---------------------------------------------------------------- parameters

@case_params
def test_traverse_exposes_the_parameters(variant, plugin, alpha, seed):
    m, d, _, _ = random_case(plugin, alpha, seed)
    params = mi.traverse(mi.load_dict(d))
    for key, value in (("eccentricity", m.alpha), ("semi_latus_rectum", m.ell),
                       ("theta_min", m.theta_min), ("theta_max", m.theta_max)):
        assert float(params[key]) == float(value), key    # the doubles, not float32 copies


@pytest.mark.parametrize("plugin,alpha", PLUGIN_ALPHAS + [
    ("spheroid", None), ("hyperboloid", None), ("hyperboloid", 1.01), ("hyperboloid", 10.0)])
def test_defaults_are_the_pythons(variant, plugin, alpha):
    d = {"type": plugin}
    if alpha is not None and plugin != "paraboloid":
        d["eccentricity"] = alpha
    params = mi.traverse(mi.load_dict(d))
    a = float(params["eccentricity"])
    if alpha is None:
        # the plugin's default eccentricity is solve_mirror's
        assert a == solve_mirror(plugin)[0]
        a = solve_mirror(plugin)[0]
    else:
        a = alpha
    m = ConicMirror(a)                                  # all defaults but alpha
    assert float(params["semi_latus_rectum"]) == m.ell
    # the same default rule in C++ and Python: equal to rounding of the double
    assert float(params["theta_min"]) == pytest.approx(ConicMirror.default_theta_min_deg(a),
                                                       rel=1e-15)
    assert float(params["theta_min"]) == pytest.approx(m.theta_min, rel=1e-15)
    assert float(params["theta_max"]) == m.theta_max == 180.0


BAD = [("spheroid", 0.5, 1.0, -1.0, 180.0), ("paraboloid", 1.0, 1.0, 0.0, 180.0),
       ("hyperboloid", 2.0, 1.0, 60.0, 180.0), ("hyperboloid", 2.0, 1.0, 30.0, 120.0),
       ("hyperboloid", 3.0, 1.0, float("nan"), 180.0), ("spheroid", 0.5, 1.0, float("inf"), 180.0),
       ("spheroid", 0.5, 1.0, 200.0, 180.0), ("spheroid", 0.5, 1.0, 10.0, 190.0),
       ("spheroid", 0.3, 1.0, 10.0, 10.0), ("hyperboloid", 2.0, 1.0, 100.0, 90.0),
       ("hyperboloid", 2.0, 1.0, 100.0, float("inf")), ("spheroid", 0.5, 0.0, 45.0, 180.0),
       ("hyperboloid", 2.0, -1.0, 90.0, 180.0), ("paraboloid", 1.0, float("inf"), 45.0, 180.0)]
GOOD = [("spheroid", 0.0, 1.0, 0.0, 180.0), ("spheroid", 0.5, 1.0, 0.0, 1e-6),
        ("spheroid", 0.99, 1e-3, 179.0, 180.0), ("paraboloid", 1.0, 1.0, 1e-6, 180.0),
        ("hyperboloid", 2.0, 1.0, 60.0001, 180.0), ("hyperboloid", 30.0, 1e3, 89.0, 90.0)]


@pytest.mark.parametrize("plugin,alpha,ell,tmin,tmax", BAD + GOOD)
def test_the_plugins_reject_what_the_python_rejects(variant, plugin, alpha, ell, tmin, tmax):
    d = {"type": plugin, "semi_latus_rectum": ell, "theta_min": tmin, "theta_max": tmax}
    if plugin != "paraboloid":
        d["eccentricity"] = alpha
    try:
        ConicMirror(alpha, ell, tmin, tmax)
        py_error = None
    except ValueError as e:
        py_error = str(e)
    try:
        mi.load_dict(d)
        cpp_error = None
    except RuntimeError as e:
        cpp_error = str(e)
    assert (py_error is None) == (cpp_error is None), (py_error, cpp_error)
    if py_error is not None:
        # the same wording, after the parameter's name (Python) / the plugin's (C++)
        tail = py_error.split(": ", 1)[1]
        assert f"{plugin}: " in cpp_error and tail in cpp_error, (py_error, cpp_error)


# ---------------------------------------------------------------- the names are twins

def _strip(src):
    """C++ source without comments, string/char literals and preprocessor lines."""
    src = re.sub(r"/\*.*?\*/", " ", src, flags=re.S)
    src = re.sub(r"//[^\n]*", " ", src)
    src = re.sub(r'"(?:\\.|[^"\\])*"', '""', src)
    src = re.sub(r"'(?:\\.|[^'\\])'", "''", src)
    return "\n".join(l for l in src.splitlines() if not l.lstrip().startswith("#"))


def _top_level(body):
    """The text of a brace block at its own level: nested blocks become {}."""
    out, depth = [], 0
    for ch in body:
        if ch == "{":
            if depth == 0:
                out.append("{")
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                out.append("}")
        elif depth == 0:
            out.append(ch)
    return "".join(out)


def _block(src, opener):
    """The body of the brace block that follows the regex `opener`."""
    mt = re.search(opener, src)
    assert mt, f"no {opener!r}"
    i = src.index("{", mt.end() - 1)
    depth = 0
    for j in range(i, len(src)):
        depth += {"{": 1, "}": -1}.get(src[j], 0)
        if depth == 0:
            return src[i + 1:j]
    raise AssertionError("unbalanced braces")


_FUNC = re.compile(r"\b([A-Za-z_]\w*)\s*\((?:[^(){}]|\([^(){}]*\))*\)\s*(?:const\s*)?"
                   r"(?:noexcept\s*)?(?:override\s*)?\{\}")
_KEYWORDS = {"if", "for", "while", "switch", "return", "sizeof"}


def _functions(level_text):
    return {f for f in _FUNC.findall(level_text) if f not in _KEYWORDS}


# conic_mirror.h's struct ConicMirror: twinned (same name in the Python class)
# and C++ only (reading properties and transforms, Mitsuba's traversal and the
# parameters written through it, the float bounding box and the intersection
# record, which the Python has no use for)
MIRROR_TWINS = ["theta_limit", "default_theta_min_deg", "cos_min", "cos_max", "z_of_cos",
                "polar_r", "patch_z", "unit_extent", "support", "surface_area"]
MIRROR_CPP_ONLY = {"traverse", "patch", "read_eccentricity", "read", "set_to_world", "world_bbox",
                   "check_eccentricity", "set", "changed", "committed", "update"}
# conic.h's free functions: twinned (same name in raycga.geometry.mirror) and
# C++ only (the intersection machinery)
CONIC_TWINS = ["polar_radius", "sphere_to_conic", "conic_normal", "reflect"]
CONIC_CPP_ONLY = {"ray_param", "sphere_meets", "intersect_conic", "conic_implicit",
                  "refine_conic_hit", "project_to_conic"}


def test_conic_mirror_names_are_twins():
    src = _strip((PLUGIN_DIR / "conic_mirror.h").read_text())
    level = _top_level(_block(src, r"\bstruct\s+ConicMirror\s*\{"))
    funcs = _functions(level)
    for name in MIRROR_TWINS:
        # a method, or (patch_z) the member array the method's Python twin returns
        assert re.search(rf"\b{name}\s*[\[(]", level), f"ConicMirror::{name} not in conic_mirror.h"
        assert callable(getattr(ConicMirror, name, None)), f"ConicMirror.{name} not in mirror.py"
    # every C++ method is classified: a new one needs a Python twin or a place here
    _assert_classified(funcs, MIRROR_TWINS, MIRROR_CPP_ONLY, "conic_mirror.h's ConicMirror",
                       "methods")


def _assert_classified(funcs, twins, cpp_only, where, what):
    """Every C++ name ``funcs`` is a twin or listed C++-only, and every listed
    C++-only name still exists."""
    unknown = funcs - set(twins) - cpp_only
    assert not unknown, f"{where} has untwinned {what} {sorted(unknown)}"
    gone = cpp_only - funcs
    assert not gone, f"{where} no longer has {sorted(gone)}"


def test_conic_h_names_are_twins():
    src = _strip((PLUGIN_DIR / "conic.h").read_text())
    level = _top_level(_block(src, r"\bnamespace\s+raycga\s*\{"))
    funcs = _functions(level)
    for name in CONIC_TWINS:
        assert name in funcs, f"{name} not in conic.h"
        assert callable(getattr(pymirror, name, None)), f"{name} not in raycga.geometry.mirror"
        assert name in pymirror.__all__
    _assert_classified(funcs, CONIC_TWINS, CONIC_CPP_ONLY, "conic.h", "functions")


def test_the_name_parser_sees_renames():
    """The parser itself: a renamed method or function is noticed."""
    src = _strip((PLUGIN_DIR / "conic_mirror.h").read_text())
    renamed = src.replace("double support(const double w[3]) const",
                          "double support_fn(const double w[3]) const")
    assert renamed != src
    funcs = _functions(_top_level(_block(renamed, r"\bstruct\s+ConicMirror\s*\{")))
    assert "support_fn" in funcs and "support" not in funcs
    src = _strip((PLUGIN_DIR / "conic.h").read_text())
    funcs = _functions(_top_level(_block(src.replace("Vector3 reflect(", "Vector3 mirror_dir("),
                                         r"\bnamespace\s+raycga\s*\{")))
    assert "mirror_dir" in funcs and "reflect" not in funcs

"""The conic mirror: the one Python home of its geometry (numpy only).

The Python twin of ``plugins/conic_mirror.h`` (``struct ConicMirror``) and of
the surface functions of ``plugins/conic.h``, with the same method names; a
test holds the two to each other through the compiled plugins
(``tests/geometry/test_mirror_twin.py``).

Frame and surface
-----------------
The mirror's *local frame* has the focus ``F1`` at the origin and the mirror
axis along ``+z``.  (The paper, §4, puts the axis along ``e1``; raycga maps the
paper's ``(e1, e2, e3)`` to local ``(z, x, y)`` everywhere, and
:mod:`raycga.cga.conic`, which follows the paper, says so where it converts:
:func:`raycga.cga.conic.paper_from_local`.)  The surface is the conic of
revolution of eccentricity ``alpha`` and semi-latus rectum ``ell`` with a focus
at the origin, in polar form about the focus (§4: the image of the unit
sphere under the conic transform ``C_alpha``, scaled by ``ell``)::

    r(theta) = ell / (1 - alpha cos theta)         |p| = ell + alpha p_z

``theta`` is the polar angle of the direction from the focus, measured from
``+z``: ``alpha = 0`` a sphere of radius ``ell``, ``0 < alpha < 1`` a prolate
spheroid, ``alpha = 1`` the paraboloid ``x^2 + y^2 = ell^2 + 2 ell z``,
``alpha > 1`` the sheet of the hyperboloid around the focus (``1 - alpha cos
theta > 0``, i.e. ``theta > theta_limit = acos(1 / alpha)``).  The mirror is
the *patch* ``theta_min <= theta <= theta_max`` (degrees, as the plugins'
parameters).

Units: the C++ struct works in *unit space* (``ell = 1``; ``unit_to_world``
scales by ``ell``); this class gives the same quantities in the mirror's
local units, i.e. the C++ value times ``ell`` for lengths.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np

__all__ = ["ConicMirror", "solve_mirror", "second_focus", "semi_latus_rectum_from_foci",
           "semi_latus_rectum_from_rim", "check_number", "polar_radius", "sphere_to_conic",
           "conic_normal", "reflect"]


# ---------------------------------------------------------------- conic.h's surface functions
# (unit space: the semi-latus rectum is 1; the same names as in plugins/conic.h)

def polar_radius(cos_t, sin_t, alpha):
    """``(r, dr/dtheta)`` of ``r(theta) = 1 / (1 - alpha cos theta)`` (§4: the
    conic transform of the unit sphere in polar form about the focus); as
    ``conic.h``'s ``polar_radius``.

    >>> polar_radius(0.0, 1.0, 1.0)
    (1.0, -1.0)
    """
    cos_t = np.asarray(cos_t, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (1.0 - alpha * cos_t)
    out = (inv, -alpha * np.asarray(sin_t, dtype=np.float64) * inv * inv)
    return tuple(float(v) for v in out) if np.ndim(inv) == 0 else out


def sphere_to_conic(y, alpha):
    """``c_alpha``: unit-sphere point(s) ``y`` -> the conic, ``p = y / (1 -
    alpha y_z)`` (§4, with the axis along ``+z``); as ``conic.h``'s."""
    y = np.asarray(y, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return y / (1.0 - alpha * y[..., 2:3])


def conic_normal(y, alpha):
    """Outward unit normal of the conic at ``c_alpha(y)``: ``(y_x, y_y, y_z -
    alpha)`` normalised (§4.3, from the mapped tangent plane); as ``conic.h``'s."""
    y = np.asarray(y, dtype=np.float64)
    n = y - alpha * np.array([0.0, 0.0, 1.0])
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def reflect(d, n):
    """Reflection of direction(s) ``d`` in the plane(s) of unit normal ``n``
    (``L' = n L n``, §4.3); as ``conic.h``'s."""
    d = np.asarray(d, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    return d - 2.0 * np.sum(d * n, axis=-1, keepdims=True) * n


@dataclass(frozen=True)
class ConicMirror:
    """A conic mirror patch in its local frame (focus at the origin, axis ``+z``).

    Parameters
    ----------
    alpha : float
        Eccentricity (``>= 0``): the plugins' ``eccentricity``.
    ell : float
        Semi-latus rectum (``> 0``, local units): ``semi_latus_rectum``.
    theta_min, theta_max : float, optional
        The patch, degrees from ``+z`` as seen from the focus; default
        :meth:`default_theta_min_deg` and 180 (the plugins' defaults).

    Raises
    ------
    ValueError
        With the parameter's name, for the values ``ConicMirror::read``
        rejects (the same conditions and wording).

    Examples
    --------
    >>> m = ConicMirror(alpha=1.0, ell=2.0, theta_min=90.0)
    >>> round(float(m.polar_r(math.pi / 2)), 12), m.point([0.0, 0.0, -1.0]).tolist()  # vertex: -ell/2
    (2.0, [0.0, 0.0, -1.0])
    >>> m.second_focus(), ConicMirror(0.5, 1.5).second_focus()
    (inf, 2.0)
    >>> ConicMirror(2.0, 1.0, theta_min=50.0)
    Traceback (most recent call last):
    ...
    ValueError: theta_min: need 60 < theta_min < theta_max <= 180 degrees for eccentricity 2 (got theta_min = 50, theta_max = 180); theta is the polar angle seen from the focus, measured from the axis (+z), and the sheet around the focus has theta > acos(1/eccentricity)
    """

    alpha: float = 1.0
    ell: float = 1.0
    theta_min: float | None = None
    theta_max: float = 180.0

    def __post_init__(self):
        a, ell = float(self.alpha), float(self.ell)
        if not (math.isfinite(a) and a >= 0.0):
            raise ValueError(f"eccentricity: must be a finite number >= 0 (got {a:g})")
        if not (math.isfinite(ell) and ell > 0.0):
            raise ValueError(f"semi_latus_rectum: must be a finite number > 0 (got {ell:g})")
        tmin = self.default_theta_min_deg(a) if self.theta_min is None else float(self.theta_min)
        tmax = float(self.theta_max)
        limit = math.degrees(self.theta_limit(a))
        closed = a < 1.0                  # theta = 0 is on the surface (ellipse, sphere)
        if not (math.isfinite(tmin) and math.isfinite(tmax)
                and (tmin >= 0.0 if closed else tmin > limit) and tmin < tmax <= 180.0):
            # theta_min is at fault when no theta_max could make it valid
            tmin_ok = (math.isfinite(tmin) and (tmin >= 0.0 if closed else tmin > limit)
                       and tmin < 180.0)
            which = "theta_max" if tmin_ok else "theta_min"
            raise ValueError(
                f"{which}: need {limit:g} {'<=' if closed else '<'} theta_min < theta_max <= 180 "
                f"degrees for eccentricity {a:g} (got theta_min = {tmin:g}, theta_max = {tmax:g}); "
                "theta is the polar angle seen from the focus, measured from the axis (+z)"
                + (", and the sheet around the focus has theta > acos(1/eccentricity)"
                   if a > 1.0 else ""))
        object.__setattr__(self, "alpha", a)
        object.__setattr__(self, "ell", ell)
        object.__setattr__(self, "theta_min", tmin)
        object.__setattr__(self, "theta_max", tmax)

    # ------------------------------------------------------------ C++ twins
    @staticmethod
    def theta_limit(alpha: float) -> float:
        """Polar angle (radians) below which the focus's sheet has no point:
        ``acos(1 / alpha)`` for ``alpha >= 1``, else 0."""
        return math.acos(1.0 / alpha) if alpha >= 1.0 else 0.0

    @staticmethod
    def default_theta_min_deg(alpha: float) -> float:
        """The plugins' default ``theta_min`` (degrees): a quarter of the way
        from the limit to 180 (45 for ``alpha <= 1``).

        >>> ConicMirror.default_theta_min_deg(1.0), ConicMirror.default_theta_min_deg(2.0)
        (45.0, 90.0)
        """
        limit = math.degrees(ConicMirror.theta_limit(alpha))
        return limit + 0.25 * (180.0 - limit)

    def cos_min(self) -> float:
        """``cos(theta_max)``."""
        return math.cos(math.radians(self.theta_max))

    def cos_max(self) -> float:
        """``cos(theta_min)``."""
        return math.cos(math.radians(self.theta_min))

    def z_of_cos(self, c):
        """Height ``p_z = ell c / (1 - alpha c)`` of the surface point at ``cos theta = c``."""
        c = np.asarray(c, dtype=np.float64)
        with np.errstate(divide="ignore"):
            return self.ell * c / (1.0 - self.alpha * c)

    def polar_r(self, theta):
        """``r(theta) = ell / (1 - alpha cos theta)``, theta in radians (``inf``
        or negative off the focus's sheet)."""
        theta = np.asarray(theta, dtype=np.float64)
        return self.ell * polar_radius(np.cos(theta), np.sin(theta), self.alpha)[0]

    def patch_z(self) -> tuple[float, float]:
        """The patch as a slab of heights ``z_lo <= p_z <= z_hi`` on the focus's
        sheet (``ConicMirror::patch_z``): with no lower bound (``theta_max =
        180``) ``z_lo`` is ``-ell / alpha``, the boundary between the
        hyperboloid's sheets."""
        if self.theta_max < 180.0:
            lo = float(self.z_of_cos(self.cos_min()))
        else:
            lo = -self.ell / self.alpha if self.alpha > 0.0 else -math.inf
        hi = float(self.z_of_cos(self.cos_max())) if self.theta_min > 0.0 else math.inf
        return lo, hi

    def unit_extent(self) -> tuple[float, float, float]:
        """``(rho_max, z_min, z_max)`` of the patch (local units): its largest
        distance from the axis and its heights."""
        t0, t1 = math.radians(self.theta_min), math.radians(self.theta_max)
        cands = [t0, t1]
        if self.alpha < 1.0:
            ts = math.acos(self.alpha)            # widest point of the ellipse
            if t0 < ts < t1:
                cands.append(ts)
        rho = max(float(np.sin(t) * self.polar_r(t)) for t in cands)
        return rho, float(self.z_of_cos(math.cos(t1))), float(self.z_of_cos(math.cos(t0)))

    def support(self, w) -> float:
        """``max_p w . p`` over the patch (local units), as ``ConicMirror::support``."""
        w = np.asarray(w, dtype=np.float64)
        s = math.hypot(w[0], w[1])
        t0, t1 = math.radians(self.theta_min), math.radians(self.theta_max)

        def f(t):
            return self.ell * (w[2] * math.cos(t) + s * math.sin(t)) / (1.0 - self.alpha * math.cos(t))

        best = max(f(t0), f(t1))
        b, q = math.atan2(s, w[2]), -self.alpha * math.sin(math.atan2(s, w[2]))
        if abs(q) <= 1.0:
            for t in (b + math.asin(q), b + math.pi - math.asin(q)):
                for k in (-1, 0, 1):
                    tk = t + 2.0 * math.pi * k
                    if t0 < tk < t1:
                        best = max(best, f(tk))
        return best

    def surface_area(self) -> float:
        """Area of the patch (local units squared): ``2 pi int r sin t sqrt(r^2 +
        r'^2) dt`` by Gauss-Legendre quadrature on panels refined where ``1 -
        alpha cos theta`` is small (as ``ConicMirror::surface_area``).

        >>> round(ConicMirror(0.0, 2.0, 0.0, 180.0).surface_area() / (16 * math.pi), 12)
        1.0
        """
        x, w = np.polynomial.legendre.leggauss(32)
        t0, t1 = math.radians(self.theta_min), math.radians(self.theta_max)
        q = lambda t: 1.0 - self.alpha * math.cos(t)           # noqa: E731
        edges = list(np.linspace(t0, t1, 9))
        out = [edges[0]]
        for a, b in zip(edges[:-1], edges[1:]):
            # split [a, b] until q varies by at most a factor 2 on each panel
            stack = [(a, b)]
            while stack:
                lo, hi = stack.pop()
                qs = [q(lo), q(hi), q(0.5 * (lo + hi))]
                if max(qs) > 2.0 * max(min(qs), 1e-300) and hi - lo > 1e-12:
                    mid = 0.5 * (lo + hi)
                    stack += [(mid, hi), (lo, mid)]
                else:
                    out.append(hi)
        out = np.array(sorted(set(out)))
        a, b = out[:-1, None], out[1:, None]
        t = 0.5 * (b - a) * x[None, :] + 0.5 * (a + b)
        r, dr = polar_radius(np.cos(t), np.sin(t), self.alpha)
        f = self.ell ** 2 * r * np.sin(t) * np.sqrt(r * r + dr * dr)
        return float(2.0 * math.pi * np.sum(0.5 * (b - a) * (f @ w)[:, None]))

    # ------------------------------------------------------------ the surface
    def point(self, u):
        """Mirror point (local) seen from the focus along direction(s) ``u``:
        ``r(u) u / |u|`` (``nan`` off the focus's sheet)."""
        u = np.asarray(u, dtype=np.float64)
        un = u / np.linalg.norm(u, axis=-1, keepdims=True)
        p = self.ell * sphere_to_conic(un, self.alpha)
        return np.where((1.0 - self.alpha * un[..., 2] > 0.0)[..., None], p, np.nan)

    def normal(self, p):
        """Unit normal at surface point(s) ``p`` (local), pointing away from the
        focus (the convex side): ``p / |p| - alpha e_z``, normalised (§4.3:
        the gradient of ``|p| - alpha p_z``)."""
        p = np.asarray(p, dtype=np.float64)
        return conic_normal(p / np.linalg.norm(p, axis=-1, keepdims=True), self.alpha)

    def on_sheet(self, p):
        """True for points on the focus's side of the conic's sheet boundary,
        ``ell + alpha p_z > 0`` (the hyperboloid's other sheet has ``< 0``)."""
        p = np.asarray(p, dtype=np.float64)
        return self.ell + self.alpha * p[..., 2] > 0.0

    def side(self, p):
        """``|p| - (ell + alpha p_z)``: ``< 0`` inside the focus's sheet (the
        focus's, concave side), ``> 0`` outside (the convex side)."""
        p = np.asarray(p, dtype=np.float64)
        return np.linalg.norm(p, axis=-1) - (self.ell + self.alpha * p[..., 2])

    def in_patch(self, u):
        """True where direction(s) or point(s) ``u`` have ``theta`` in the patch."""
        u = np.asarray(u, dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = u[..., 2] / np.linalg.norm(u, axis=-1)
        t = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
        return (t >= self.theta_min) & (t <= self.theta_max)

    def profile(self, theta):
        """``(rho, z)``: distance from the axis and height of the surface at
        polar angle(s) ``theta`` (radians)."""
        theta = np.asarray(theta, dtype=np.float64)
        r = self.polar_r(theta)
        return r * np.sin(theta), r * np.cos(theta)

    # ------------------------------------------------------------ foci and sizes
    def second_focus(self) -> float:
        """Local ``z`` of the second focus, ``2 alpha ell / (1 - alpha^2)``: on
        the ``+z`` side for the spheroid, ``-z`` for the hyperboloid, ``0`` (the
        centre) for the sphere, ``+inf`` (at infinity) for the paraboloid."""
        return second_focus(self.alpha, self.ell)

    def focal_distance(self) -> float:
        """Distance between the foci, ``2 alpha ell / |alpha^2 - 1|`` (``inf``
        for the paraboloid)."""
        return abs(self.second_focus())

    def rim_radius(self) -> float:
        """Radius of the rim circle at ``theta_min``."""
        return float(self.profile(math.radians(self.theta_min))[0])

    def default_fov(self, camera_position) -> float:
        """The ``catadioptric`` sensor's default fov (degrees) for a pinhole at
        ``camera_position`` (local) looking along the axis towards the focus's
        plane: the mirror just fills the image width, ``tan(fov/2) = max (rho +
        |c_x|) / depth``.  ``ValueError`` if part of the mirror is not in front."""
        c = np.asarray(camera_position, dtype=np.float64)
        if c[2] == 0.0:
            raise ValueError("camera_position: must be above or below the focus's plane z = 0")
        look = 1.0 if c[2] < 0.0 else -1.0

        def f(t):
            rho, z = self.profile(t)
            depth = look * (z - c[2])
            return (rho + abs(c[0])) / depth, depth

        th = np.linspace(math.radians(self.theta_min), math.radians(self.theta_max), 4097)
        vals, depth = f(th)
        if not np.all(depth > 0.0):
            raise ValueError("fov: part of the mirror is behind the camera, so no field of view "
                             "holds all of it; give fov or focal_px")
        i = int(np.argmax(vals))
        lo, hi = th[max(i - 1, 0)], th[min(i + 1, th.size - 1)]
        g = 0.5 * (math.sqrt(5.0) - 1.0)                 # golden-section refinement
        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = f(x1)[0], f(x2)[0]
        for _ in range(100):
            if hi - lo <= 1e-15:
                break
            if f1 < f2:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + g * (hi - lo)
                f2 = f(x2)[0]
            else:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - g * (hi - lo)
                f1 = f(x1)[0]
        fov = 2.0 * math.degrees(math.atan(max(float(vals.max()), f1, f2)))
        if not fov < 180.0 - 1e-6:
            raise ValueError("fov: the mirror needs a field of view of 180 degrees or more; "
                             "give fov or focal_px")
        return fov


def second_focus(alpha: float, ell: float) -> float:
    """Local ``z`` of the second focus of the conic ``(alpha, ell)``
    (:meth:`ConicMirror.second_focus`; no patch needed).

    >>> second_focus(0.5, 1.5), second_focus(2.0, 1.5), second_focus(1.0, 1.0)
    (2.0, -2.0, inf)
    """
    alpha, ell = float(alpha), float(ell)
    if alpha == 1.0:
        return math.inf
    return 2.0 * alpha * ell / (1.0 - alpha * alpha)


def semi_latus_rectum_from_foci(alpha: float, focal_distance: float) -> float:
    """``ell`` of the conic with eccentricity ``alpha`` whose foci are
    ``focal_distance`` apart: ``ell = |1 - alpha^2| d / (2 alpha)``.

    >>> ell = semi_latus_rectum_from_foci(2.0, 4.0)
    >>> ell, abs(second_focus(2.0, ell))
    (3.0, 4.0)
    """
    alpha, d = float(alpha), float(focal_distance)
    if not (alpha > 0 and alpha != 1.0 and d > 0):
        raise ValueError("need alpha > 0, alpha != 1 and a positive focal distance")
    return abs(1.0 - alpha * alpha) * d / (2.0 * alpha)


def semi_latus_rectum_from_rim(alpha: float, rim_radius: float, theta_min: float) -> float:
    """``ell`` of the conic with eccentricity ``alpha`` whose rim at ``theta_min``
    (degrees) has radius ``rim_radius``: ``ell = R (1 - alpha cos t) / sin t``
    (the inverse of :meth:`ConicMirror.rim_radius`).

    >>> ell = semi_latus_rectum_from_rim(2.0, 1.5, 80.0)
    >>> round(ConicMirror(2.0, ell, 80.0).rim_radius(), 12)
    1.5
    """
    t = math.radians(theta_min)
    return rim_radius * (1.0 - alpha * math.cos(t)) / math.sin(t)


def solve_mirror(kind: str, *, eccentricity=None, semi_latus_rectum=None, focal_distance=None,
                 rim_radius=None, theta_min=None, check=None):
    """``(alpha, ell, theta_min)`` of a ``kind`` = 'hyperboloid' or 'spheroid'
    mirror from two of eccentricity, semi_latus_rectum, focal_distance and
    rim_radius (the rim at ``theta_min``, which defaults to the plugins' rule
    for the solved eccentricity).  With fewer than two, eccentricity defaults to
    2 (hyperboloid) or 0.5 (spheroid), then semi_latus_rectum to 1.
    ``ValueError`` naming the parameter when no mirror fits.  ``check(name,
    value, **bounds)`` validates a number (default: finite, within bounds).

    >>> a, ell, tmin = solve_mirror("hyperboloid", eccentricity=2.0, focal_distance=4.0)
    >>> a, ell, tmin
    (2.0, 3.0, 90.0)
    """
    check = check or check_number
    if kind == "hyperboloid":
        a_lo, a_hi, a_def = 1.0, math.inf, 2.0
    elif kind == "spheroid":
        a_lo, a_hi, a_def = 0.0, 1.0, 0.5
    else:
        raise ValueError(f"kind: 'hyperboloid' or 'spheroid' (got {kind!r})")
    given = {k: v for k, v in (("eccentricity", eccentricity),
                               ("semi_latus_rectum", semi_latus_rectum),
                               ("focal_distance", focal_distance),
                               ("rim_radius", rim_radius)) if v is not None}
    if len(given) > 2:
        raise ValueError(f"{list(given)[2]}: the mirror is fixed by two of eccentricity, "
                         f"semi_latus_rectum, focal_distance, rim_radius (got {', '.join(given)})")
    if "eccentricity" in given:
        a = check("eccentricity", given["eccentricity"])
        if not a_lo < a < a_hi:
            hi = "inf" if math.isinf(a_hi) else f"{a_hi:g}"
            raise ValueError(f"eccentricity: a {kind} needs eccentricity in ({a_lo:g}, {hi}) "
                             f"(got {a:g})")
        given["eccentricity"] = a
    for k in ("semi_latus_rectum", "focal_distance", "rim_radius"):
        if k in given:
            given[k] = check(k, given[k], positive=True)
    if len(given) < 2 and "eccentricity" not in given:
        given["eccentricity"] = a_def
    if len(given) < 2:
        given["semi_latus_rectum"] = 1.0
    tmin_given = None if theta_min is None else check("theta_min", theta_min)

    def tmin_of(a):
        return ConicMirror.default_theta_min_deg(a) if tmin_given is None else tmin_given

    def ell_of(a):
        if "semi_latus_rectum" in given:
            return given["semi_latus_rectum"]
        if "focal_distance" in given:
            return semi_latus_rectum_from_foci(a, given["focal_distance"])
        return semi_latus_rectum_from_rim(a, given["rim_radius"], tmin_of(a))

    if "eccentricity" in given:
        a = given["eccentricity"]
        if "rim_radius" in given:
            ConicMirror(a, 1.0, tmin_of(a), 180.0)        # the theta range is valid
            if not math.sin(math.radians(tmin_of(a))) > 0.0:
                raise ValueError("rim_radius: the rim at theta_min = 0 or 180 is a point")
        ell = ell_of(a)
        return a, check("semi_latus_rectum", ell, positive=True), tmin_of(a)

    # Two of l, d, R: solve for alpha, with l(alpha) from the first of them.
    target = "rim_radius" if "rim_radius" in given else "focal_distance"

    def residual(a):
        ell = ell_of(a)
        if target == "rim_radius":
            t = math.radians(tmin_of(a))
            q = 1.0 - a * math.cos(t)
            if not (q > 0.0 and math.sin(t) > 0.0):
                return math.nan
            return math.log(ell * math.sin(t) / q) - math.log(given["rim_radius"])
        return math.log(2.0 * a * ell / abs(a * a - 1.0)) - math.log(given["focal_distance"])

    if kind == "hyperboloid":
        grid = 1.0 + np.logspace(-9, 4, 2601)
    else:
        grid = np.r_[np.logspace(-9, -1, 801)[:-1], np.linspace(0.1, 1 - 1e-9, 1801)]
    vals = np.array([residual(a) for a in grid])
    ok = np.isfinite(vals)
    roots = [i for i in range(len(grid) - 1)
             if ok[i] and ok[i + 1] and np.sign(vals[i]) != np.sign(vals[i + 1])]
    if len(roots) != 1:
        span = np.exp(vals[ok]) * given[target] if ok.any() else np.array([math.nan])
        raise ValueError(f"{target}: no {kind} mirror has {target} = {given[target]:g} with "
                         + ", ".join(f"{k} = {v:g}" for k, v in given.items() if k != target)
                         + (f" (attainable: about {span.min():.4g} to {span.max():.4g})"
                            if len(roots) == 0 else " (the solution is not unique)"))
    lo, hi = grid[roots[0]], grid[roots[0] + 1]
    flo = vals[roots[0]]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        fm = residual(mid)
        if np.sign(fm) == np.sign(flo):
            lo, flo = mid, fm
        else:
            hi = mid
    a = 0.5 * (lo + hi)
    return a, ell_of(a), tmin_of(a)


def check_number(name, value, *, positive=False, lo=None, hi=None, lo_open=False, hi_open=False):
    """``float(value)``, checked: finite, positive or within ``[lo, hi]``
    (open ends with ``lo_open``/``hi_open``); ``ValueError`` naming ``name``.

    >>> check_number("fov", 200.0, hi=180.0)
    Traceback (most recent call last):
    ...
    ValueError: fov: must be <= 180 (got 200)
    """
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name}: must be finite (got {v})")
    if positive and not v > 0.0:
        raise ValueError(f"{name}: must be > 0 (got {v:g})")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name}: must be {'>' if lo_open else '>='} {lo:g} (got {v:g})")
    if hi is not None and (v >= hi if hi_open else v > hi):
        raise ValueError(f"{name}: must be {'<' if hi_open else '<='} {hi:g} (got {v:g})")
    return v

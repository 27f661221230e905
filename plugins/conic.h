/*
 * raycga/plugins/conic.h -- the conic transform C_alpha, in closed form, for
 * every raycga Mitsuba plugin (the conic mirror shapes `paraboloid`,
 * `spheroid` and `hyperboloid`, one class in conic_shape.h, and the
 * `catadioptric` sensor call these routines; nothing else intersects a conic
 * mirror).
 *
 * Reference: R. Wareham, J. Cameron, J. Lasenby, "Applications of Conformal
 * Geometric Algebra in Computer Vision and Graphics", section 4.  The Python
 * reference of the same mathematics, written in the algebra itself, is
 * `raycga/cga/conic.py`; the plugin tests compare the two.
 *
 * Frames.  "Unit space" is the paper's frame with the paper's e1 as local +z:
 * the focus is at the origin, the axis is +z, and the conic of eccentricity
 * alpha is the image of the unit sphere under C_alpha.  A mirror with
 * semi-latus rectum l is unit space dilated by l (the dilation rotor D of
 * section 1.2), then moved by the rigid motion of `to_world`.
 *
 * The conic transform (section 4):
 *
 *     C_alpha(X) = beta [ X + (alpha/2) (X . e1) ^ nbar ],   C_alpha(X) . n = -1
 *
 * For a conformal point X = F(x) (eq. 5, lambda = 1) one has X . e1 = x_z, so
 * C_alpha(F(x)) = beta [ x^2 n/2 + x - (1 - alpha x_z) nbar/2 ] with
 * beta = 1/(1 - alpha x_z), and F^-1 (eq. 6) of it is the spatial point
 *
 *     c_alpha(x)      = x / (1 - alpha x_z)          (sphere  -> conic)
 *     c_alpha^-1(p)   = p / (1 + alpha p_z)          (conic   -> sphere)
 *
 * a projective map that keeps every direction from the origin (section 4.1,
 * "directions of points from the origin are preserved") and maps lines to
 * lines and planes to planes (C_alpha is an outermorphism that keeps n).  On
 * the unit sphere x = (sin t cos f, sin t sin f, cos t) it gives the polar
 * equation of the conic about its focus, r(t) = 1 / (1 - alpha cos t).
 *
 * Lines (section 4.2).  A ray o + t d has the Pluecker coordinates
 * (direction d, moment o x d); these are the coefficients of the dual line of
 * section 5, L* = m I3 + ((a ^ m) I3) n.  In homogeneous coordinates the
 * point o + t d is (o + t d, 1) and c_alpha^-1 sends it to
 * (o + t d, 1 + alpha (o_z + t d_z)), so the image of the ray under
 * C_alpha^-1 is the line through the homogeneous points (o, k) and
 * (d, alpha d_z), k = 1 + alpha o_z.  Its Pluecker coordinates are
 *
 *     D = k d - alpha d_z o,        M = o x d,
 *
 * finite for every ray: no division by k (k = 0 on the directrix plane).  The
 * meet with the unit sphere Sigma (A' ^ B' = Sigma v C_alpha^-1(L)) is the pair
 * of points
 *
 *     y_pm = (D x M)/|D|^2  pm  sqrt(1 - |M|^2/|D|^2) D/|D|        (sphere_meets)
 *
 * and A = c_alpha(A'), B = c_alpha(B') are the hits on the conic.  The ray's
 * own parameter t of A and B follows without mapping back at all: c_alpha^-1
 * moves the points of the line, not their homogeneous parameter, so the meet
 * taken along the homogeneous line X(t) = (o + t d, k + t alpha d_z) gives t
 * directly (intersect_conic, which the shapes and the sensor use).
 *
 * Tangent planes and reflection (section 4.3).  The tangent plane of the unit
 * sphere at y, {x : x . y = 1}, is mapped by C_alpha to the plane
 * {p : p . (y - alpha e_z) = 1}: the conic's normal at c_alpha(y) is
 * y - alpha e_z (outward, away from the focus).  Reflecting the ray in that
 * plane (L' = Phi L Phi) reflects its direction d -> d - 2 (d . n) n.
 */
#pragma once

#include <drjit/array.h>
#include <drjit/math.h>

namespace raycga {

namespace dr = drjit;

/**
 * The mirror patch theta_min <= theta <= theta_max of the focus's sheet, the
 * polar angle theta being measured from +z at the focus (unit space), in two
 * equivalent forms: bounds on the sphere point's y_z = cos(theta), and bounds
 * on the surface point's height p_z.  On the focus's sheet
 * p_z = z(theta) = cos(theta) / (1 - alpha cos(theta)) increases with
 * cos(theta), so the patch is the slab z(theta_max) <= p_z <= z(theta_min) of
 * that sheet.  The sheet is the part of the quadric with 1 + alpha p_z > 0
 * (there |p| = 1 + alpha p_z), i.e. p_z > -1/alpha; the hyperboloid's other
 * sheet lies below, and the vertex of the paraboloid, spheroid and
 * hyperboloid above, at z(pi) = -1/(1 + alpha).  So z_lo >= -1/alpha also
 * rejects the other sheet, and a patch without a lower bound (theta_max = 180)
 * has z_lo = -1/alpha, not the vertex's height, which rounding could cut.
 * ConicMirror::patch() fills it.
 */
template <typename Value> struct ConicPatch {
    Value alpha;      ///< eccentricity
    Value cos_min;    ///< cos(theta_max), or -2: no bound (theta_max = 180)
    Value cos_max;    ///< cos(theta_min), or  2: no bound (theta_min = 0)
    Value z_lo;       ///< z(theta_max), or -1/alpha (-inf for alpha = 0): no bound
    Value z_hi;       ///< z(theta_min), or +inf: no bound
};

/// A small intersection record (the full surface interaction is built from it).
template <typename Value, typename Vector3> struct ConicHit {
    dr::mask_t<Value> valid;
    Value t;          ///< ray parameter of the hit (same in unit and world space)
    Vector3 y;        ///< the hit's preimage on the unit sphere (if asked for)
};

/// c_alpha: unit sphere (or any point) -> conic, p = y / (1 - alpha y_z).
template <typename Value, typename Vector3>
Vector3 sphere_to_conic(const Vector3 &y, const Value &alpha) {
    return y * dr::rcp(dr::fnmadd(alpha, y.z(), Value(1)));
}

/// Outward unit normal of the conic at c_alpha(y), from the mapped tangent plane.
template <typename Value, typename Vector3>
Vector3 conic_normal(const Vector3 &y, const Value &alpha) {
    Vector3 n(y.x(), y.y(), y.z() - alpha);
    return n * dr::rsqrt(dr::squared_norm(n));
}

/// Reflection of a direction in the plane with unit normal n (L' = Phi L Phi).
template <typename Vector3> Vector3 reflect(const Vector3 &d, const Vector3 &n) {
    return dr::fnmadd(n, 2.f * dr::dot(d, n), d);
}

/// Ray parameter of the point p on the ray o + t d.
template <typename Vector3>
dr::value_t<Vector3> ray_param(const Vector3 &o, const Vector3 &d, const Vector3 &p) {
    return dr::dot(p - o, d) * dr::rcp(dr::squared_norm(d));
}

/**
 * The two meets of C_alpha^-1(ray) with the unit sphere, in unit space.
 * Returns (exists, y_plus, y_minus).  Exact for every ray, parallel to the axis
 * or not; the only rays with no representation (D = 0) are rays of zero
 * direction and rays through the focus's antipode at infinity, which miss.
 */
template <typename Value, typename Vector3>
std::tuple<dr::mask_t<Value>, Vector3, Vector3>
sphere_meets(const Vector3 &o, const Vector3 &d, const Value &alpha) {
    Value k = dr::fmadd(alpha, o.z(), Value(1));
    Vector3 D = dr::fnmadd(o, alpha * d.z(), k * d);   // k d - alpha d_z o
    Vector3 M = dr::cross(o, d);                        // o x d (kept by C_alpha)
    Value D2 = dr::squared_norm(D), inv_D2 = dr::rcp(D2);
    Value h2 = dr::fnmadd(dr::squared_norm(M), inv_D2, Value(1));
    dr::mask_t<Value> exists = (D2 > Value(0)) && (h2 >= Value(0));
    Vector3 c = dr::cross(D, M) * inv_D2;              // closest point to the centre
    Vector3 w = D * dr::sqrt(dr::maximum(h2, Value(0)) * inv_D2);
    return { exists, c + w, c - w };
}

/**
 * First hit of the ray o + t d, t in (0, maxt], with the conic patch, in unit
 * space (section 4.2): the meet of C_alpha^-1(ray) with the unit sphere, taken
 * along the homogeneous line
 *
 *     X(t) = (o + t d, k + t alpha d_z),   k = 1 + alpha o_z,
 *
 * whose parameter t is the ray's own (see the file comment).  x . x = w^2 on it
 * is A t^2 + 2 B t + C = 0 with, written without cancellation,
 *
 *     A = d_x^2 + d_y^2 + (1 - alpha)(1 + alpha) d_z^2,
 *     B = o_x d_x + o_y d_y + d_z ((1 - alpha)(1 + alpha) o_z - alpha),
 *     C = o_x^2 + o_y^2 + ((1 - alpha) o_z - 1)((1 + alpha) o_z + 1).
 *
 * o is first moved along the ray to its closest approach to the focus (t0),
 * so that a far ray's B^2 and A C are of the mirror's size and their
 * difference keeps its digits.  The roots are taken in the stable form
 * q = -(B + sign(B) sqrt(B^2 - A C)), t = q / A and C / q: for a ray parallel
 * to the paraboloid's axis A = 0 exactly -- its line meets the sphere at the
 * north pole, the paraboloid's point at infinity -- so q / A is infinite and
 * C / q = -C / 2B is the hit, the case an implicit-quadric solver that divides
 * by A loses.  A root is a hit when its point is in the patch, which is the
 * slab z_lo <= p_z <= z_hi (ConicPatch: no division, and it rejects the
 * hyperboloid's other sheet), and when t0 + t is in (0, maxt], maxt clamped to
 * the largest finite value so that an infinite root is no hit.  A ray that
 * misses the quadric has B^2 - A C < 0: its roots are NaN and fail every
 * comparison, as do the roots of a ray of zero direction.  The nearer valid
 * root is taken (the projective map does not keep the order along the ray).
 * Returns the small intersection record (valid, t, y), y the hit's sphere
 * point c_alpha^-1(p) = p / (1 + alpha p_z) if SpherePoint, else zero: the
 * shapes' preliminary intersection does without it, and the compiler does not
 * drop it on its own (skipping it raised that routine's throughput from about
 * 0.70x to 0.87x Mitsuba's sphere in benchmarks/bench_mirrors.py).
 */
template <bool SpherePoint = true, typename Value, typename Vector3>
ConicHit<Value, Vector3> intersect_conic(const Vector3 &o_ray, const Vector3 &d,
                                         const ConicPatch<Value> &patch,
                                         const Value &maxt,
                                         dr::mask_t<Value> active) {
    using Mask = dr::mask_t<Value>;
    const Value &a = patch.alpha;
    Value t0 = -dr::dot(o_ray, d) * dr::rcp(dr::squared_norm(d));
    Vector3 o = dr::fmadd(d, t0, o_ray);
    Value one_m = Value(1) - a, one_p = Value(1) + a, e = one_m * one_p;   // 1 - alpha^2
    Value A = dr::fmadd(d.x(), d.x(), dr::fmadd(d.y(), d.y(), e * dr::square(d.z()))),
          B = dr::fmadd(o.x(), d.x(), dr::fmadd(o.y(), d.y(), d.z() * dr::fmsub(e, o.z(), a))),
          C = dr::fmadd(o.x(), o.x(), dr::fmadd(o.y(), o.y(),
                        dr::fmsub(one_m, o.z(), Value(1)) * dr::fmadd(one_p, o.z(), Value(1))));
    Value q = -(B + dr::copysign(dr::sqrt(dr::fmsub(B, B, A * C)), B));
    Value t_1 = q / A, t_2 = C / q;            // relative to t0

    // t0 + t in (0, maxt] as t in (lo, hi]; the slab test on p_z = o_z + t d_z
    Value lo = -t0, hi = dr::minimum(maxt, dr::Largest<Value>) - t0;
    auto accept = [&](const Value &t) {
        Value pz = dr::fmadd(t, d.z(), o.z());
        return (pz >= patch.z_lo) && (pz <= patch.z_hi) && (t > lo) && (t <= hi);
    };
    Mask ok_1 = active && accept(t_1),
         ok_2 = active && accept(t_2);
    Mask take_2 = ok_2 && (!ok_1 || (t_2 < t_1));

    ConicHit<Value, Vector3> hit;
    hit.valid = ok_1 || ok_2;
    Value t_rel = dr::select(take_2, t_2, t_1);
    hit.t     = dr::select(hit.valid, t_rel + t0, dr::Infinity<Value>);
    if constexpr (SpherePoint) {
        Vector3 p = dr::fmadd(d, dr::select(hit.valid, t_rel, Value(0)), o);
        hit.y = p * dr::rcp(dr::fmadd(a, p.z(), Value(1)));   // c_alpha^-1(p)
    } else {
        hit.y = dr::zeros<Vector3>();
    }
    return hit;
}

/**
 * The implicit quadric of the conic in unit space, in a form without
 * cancellation, and half its gradient:
 *
 *     g(p) = |p|^2 - (1 + alpha p_z)^2
 *          = p_x^2 + p_y^2 + ((1 - alpha) p_z - 1) ((1 + alpha) p_z + 1),
 *     grad g / 2 = p - alpha (1 + alpha p_z) e_z.
 *
 * g = 0 on both sheets of the hyperboloid; near a hit on the focus's sheet
 * (|p| = 1 + alpha p_z) grad g / 2 = |p| (p/|p| - alpha e_z) is |p| times the
 * mapped tangent plane's normal.  The rounding error of g is a few ulps of
 * max(p_x^2 + p_y^2, |p_z|, 1), so a point's distance from the surface,
 * g / |grad g|, is known to about a unit roundoff of |p| everywhere --
 * also where c_alpha is ill-conditioned (1 - alpha y_z small: far from the
 * focus, near the hyperboloid's asymptotes or a long ellipsoid's far vertex),
 * which is why hits are refined with it.
 */
template <typename Value, typename Vector3>
std::pair<Value, Vector3> conic_implicit(const Vector3 &p, const Value &alpha) {
    Value m = dr::fmsub(Value(1) - alpha, p.z(), Value(1)),
          s = dr::fmadd(Value(1) + alpha, p.z(), Value(1)),
          g = dr::fmadd(p.x(), p.x(), dr::fmadd(p.y(), p.y(), m * s));
    Vector3 half_grad(p.x(), p.y(), dr::fnmadd(alpha, dr::fmadd(alpha, p.z(), Value(1)), p.z()));
    return { g, half_grad };
}

/**
 * One Newton step on g(o + t d) = 0 from a hit t of intersect_conic (the
 * sensor polishes its float64 hits with it; t's error becomes a few ulps of
 * the hit's distance, divided by the incidence cosine).  Steps that are not small
 * (grazing rays, where g' ~ 0), not finite, or that would leave (0, maxt]
 * are not taken.
 */
template <typename Value, typename Vector3>
Value refine_conic_hit(const Vector3 &o, const Vector3 &d, const Value &alpha, const Value &t,
                       const Value &maxt) {
    Vector3 p = dr::fmadd(d, t, o);
    auto [g, half_grad] = conic_implicit(p, alpha);
    Value dg = dr::dot(half_grad, d);                      // g'(t) / 2
    Value step = g * dr::rcp(2.f * dg);
    Value t_new = t - step;
    // |step d| <= 1e-3 (|p| + 1), squared
    dr::mask_t<Value> ok = dr::isfinite(step) &&
                           dr::square(step) * dr::squared_norm(d) <=
                               Value(1e-6) * (dr::squared_norm(p) + Value(1)) &&
                           t_new > Value(0) && t_new <= maxt;
    return dr::select(ok, t_new, t);
}

/// Moves a point that is near the surface onto it along grad g (one Newton
/// step of g along its gradient: the move is normal to the surface, so a
/// point's position along the surface is kept; see conic_implicit).
template <typename Value, typename Vector3>
Vector3 project_to_conic(const Vector3 &p, const Value &alpha) {
    auto [g, half_grad] = conic_implicit(p, alpha);
    Value k = g * dr::rcp(4.f * dr::squared_norm(half_grad));
    return dr::select(dr::isfinite(k), dr::fnmadd(half_grad, 2.f * k, p), p);
}

/// Polar radius r(theta) = 1/(1 - alpha cos theta) and its theta-derivative.
template <typename Value>
std::pair<Value, Value> polar_radius(const Value &cos_t, const Value &sin_t, const Value &alpha) {
    Value inv = dr::rcp(dr::fnmadd(alpha, cos_t, Value(1)));
    return { inv, -alpha * sin_t * inv * inv };
}

} // namespace raycga

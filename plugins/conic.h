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
 * plane (L' = Phi L Phi) reflects its direction d -> d - 2 (d . n) n.  At the
 * surface point p = c_alpha(y) that normal is grad g(p) / (2 |p|) of the
 * conic's implicit form (conic_implicit; ConicPatch::sheet_normal), which is
 * how the shapes and the sensor compute it: y_z - alpha cancels where
 * N = |y - alpha e_z| is small (far from the focus, the far vertex of a long
 * ellipsoid), grad g does not.
 *
 * Precision.  Every routine here is generic in Value (float32 under autodiff,
 * float64 otherwise) and reads the conic through ConicPatch, whose
 * coefficients (alpha, 1 - alpha, 1 + alpha, 1 - alpha^2) are derived in double
 * once: nothing that cancels as alpha -> 1 is formed in Value.
 */
#pragma once

#include <drjit/array.h>
#include <drjit/math.h>

namespace raycga {

namespace dr = drjit;

/**
 * One rim of the mirror patch, theta = theta_b, as a linear test of a point p
 * of the focus's sheet in its meridian half-plane (rho = |p_xy|, p_z):
 *
 *     F_b(p) = rho c - p_z s + k,    theta >= theta_min <=> F_min >= 0,
 *                                    theta <= theta_max <=> F_max <= 0,
 *
 * in one of two forms, chosen per rim by ConicMirror::read() for its
 * conditioning; both are exact on the whole sheet, and they differ in how
 * finely they resolve the rim in float32.
 *
 * Height (c = 0, s = 1, k = z(theta_b)): the sheet's height z(theta) =
 * cos(theta) / (1 - alpha cos(theta)) decreases monotonically with theta, so
 * theta >= theta_b <=> p_z <= z(theta_b).  No square root; it resolves the rim
 * to roundoff(p) / |dz/ds| along the surface (s: arc length; a computed
 * point's p_z is off by a few roundoffs of |p|, whatever z), |dz/ds| =
 * sin(theta_b) / N on the unit conic, N = |y - alpha e_z|: a few roundoffs of
 * r(theta_b) where N <= 4 sin(theta_b) (the paraboloid, the spheroid and
 * moderate hyperboloids away from the vertex), but not where the surface is
 * nearly level: near the vertex (in float32 a rim at theta_max = 179.9
 * degrees would be known to a degree or more) and everywhere on a hyperboloid
 * of large alpha, nearly the plane p_z = -1/alpha (N ~ alpha; rims near its
 * asymptotes known to a few hundred roundoffs of |p| only).
 *
 * Normal line (c = cos(theta_b) - alpha, s = sin(theta_b),
 * k = alpha sin(theta_b) r(theta_b)): F_b = 0 is the surface's normal line at
 * the rim point b = r(theta_b) (sin, cos)(theta_b): F_b(p) = N (p - b) . T
 * with T the unit tangent of the meridian at b,
 * (cos(theta_b) - alpha, -sin(theta_b)) / N (the direction of dp/dtheta,
 * conic_shape.h).  That line runs from b into the convex region that the
 * focus's sheet bounds and meets the axis inside it, so the meridian meets it
 * in the half-plane rho >= 0 at b alone: F_b has one sign on each side of b.
 * F_b changes by N per unit length along the surface at the rim and its
 * rounding is a few ulps of N (|p| + r(theta_b)), so it resolves the rim to a
 * few roundoffs of |p| everywhere -- unlike the polar angle itself (for
 * alpha = 0 F_b is the angle test rho cos(theta_b) - p_z sin(theta_b)): near
 * the hyperboloid's asymptotes r(theta) = 1 / (1 - alpha cos(theta)) is so
 * steep that a float32 angle puts the rim hundreds of roundoffs of |p| off.
 *
 * A bound at a vertex (theta_min = 0, theta_max = 180) is no bound: c = s = 0
 * and k = +1 (theta_min) or -1 (theta_max), which every point passes, so that
 * rounding of a hit at the vertex cannot cut it.
 */
template <typename Value> struct ConicRim {
    Value c, s, k;

    template <typename V> ConicRim<V> cast() const { return { V(c), V(s), V(k) }; }
};

/**
 * The mirror patch theta_min <= theta <= theta_max of the focus's sheet, the
 * polar angle theta being measured from +z at the focus (unit space), and the
 * conic's coefficients.
 *
 * The patch test of a point p of the quadric (intersect_conic) is the
 * focus's sheet, 1 + alpha p_z > 0 (there |p| = 1 + alpha p_z; the
 * hyperboloid's other sheet has 1 + alpha p_z < 0; tested only for
 * alpha > 1), and the two rims (ConicRim), rho = |p_xy| computed only when
 * a rim is a normal line.  cos_min and cos_max bound a
 * sphere point's y_z = cos(theta) instead (the sensor's meets_again, in
 * double).
 *
 * With the patch go the conic's coefficients: alpha and the three quantities
 * derived from it that cancel as alpha -> 1 (1 - alpha, 1 + alpha and
 * 1 - alpha^2), each computed once in double precision from the double alpha
 * the plugin read and then rounded, so that each is known to its own relative
 * precision in any Value type.  Derived in Value from a rounded alpha instead,
 * 1 - alpha would carry an absolute error of a unit roundoff of alpha: in
 * float32 the conic would be the one of eccentricity fl32(alpha), whose far
 * vertex 1/(1 - alpha) is off by (alpha - fl32(alpha))/(1 - alpha)^2 (1.5 at
 * alpha = 0.9999, and a paraboloid for alpha within 3e-8 of 1).  With these
 * four coefficients every formula below is well conditioned in the
 * coefficients (conic_implicit).  ConicMirror::read() fills it all in
 * double and rounds each field once to float (ConicMirror::patch64, patch32).
 */
template <typename Value> struct ConicPatch {
    Value alpha;               ///< eccentricity
    Value one_minus_alpha;     ///< 1 - alpha
    Value one_plus_alpha;      ///< 1 + alpha
    Value one_minus_alpha_sq;  ///< 1 - alpha^2 = (1 - alpha)(1 + alpha)
    Value cos_min;    ///< cos(theta_max), or -2: no bound (theta_max = 180)
    Value cos_max;    ///< cos(theta_min), or  2: no bound (theta_min = 0)
    ConicRim<Value> rim_min, rim_max;   ///< theta >= theta_min, theta <= theta_max
    bool rho_needed;  ///< a rim is a normal line (c != 0): the tests need rho
    bool two_sheets;  ///< alpha > 1: the other sheet (1 + alpha p_z < 0) is rejected
    bool second_solve;  ///< intersect_conic solves again about its first root
    bool normal_from_norm;  ///< alpha > 2: sheet_normal from |p| (see there)

    /**
     * The outward normal of the focus's sheet at a point p of it (or near it),
     * times |p| N (N = |y - alpha e_z|), r = |p|: the half gradient of g,
     * (p_x, p_y, (1 - alpha^2) p_z - alpha) (conic_implicit), which has no
     * cancellation for alpha <= 2 (it is exact for the paraboloid), and for
     * alpha > 2 the same on the sheet, (p_x, p_y, p_z - alpha |p|) = |p| grad f,
     * where the first loses alpha |p_z| / |h_z| ulps near the vertex (a
     * large alpha's surface is nearly the plane p_z = -1/alpha there) and,
     * off the sheet, turns towards the other sheet's.
     */
    template <typename Vector3>
    DRJIT_INLINE Vector3 sheet_normal(const Vector3 &p, const Value &r) const {
        return Vector3(p.x(), p.y(), normal_from_norm ? dr::fnmadd(alpha, r, p.z())
                                                      : dr::fmsub(one_minus_alpha_sq, p.z(), alpha));
    }

    /// The same patch in another Value type (each field converted once: a
    /// scalar float patch broadcast into packets costs no conversions).
    template <typename V> ConicPatch<V> cast() const {
        ConicPatch<V> p;
        p.alpha = V(alpha);
        p.one_minus_alpha = V(one_minus_alpha);
        p.one_plus_alpha = V(one_plus_alpha);
        p.one_minus_alpha_sq = V(one_minus_alpha_sq);
        p.cos_min = V(cos_min);
        p.cos_max = V(cos_max);
        p.rim_min = rim_min.template cast<V>();
        p.rim_max = rim_max.template cast<V>();
        p.rho_needed = rho_needed;
        p.two_sheets = two_sheets;
        p.second_solve = second_solve;
        p.normal_from_norm = normal_from_norm;
        return p;
    }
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
 * The implicit quadric of the conic in unit space, in a form without
 * cancellation, and half its gradient:
 *
 *     g(p) = |p|^2 - (1 + alpha p_z)^2
 *          = p_x^2 + p_y^2 + ((1 - alpha) p_z - 1) ((1 + alpha) p_z + 1),
 *     grad g / 2 = p - alpha (1 + alpha p_z) e_z = (p_x, p_y, (1 - alpha^2) p_z - alpha),
 *
 * with the coefficients 1 - alpha, 1 + alpha, 1 - alpha^2 and alpha of the
 * ConicPatch, each rounded on its own (never derived from a rounded alpha).
 * g = 0 on both sheets of the hyperboloid; near a hit on the focus's sheet
 * (|p| = 1 + alpha p_z) grad g / 2 = |p| (p/|p| - alpha e_z) is |p| times the
 * mapped tangent plane's normal (section 4.3), |p| N with
 * N = |y - alpha e_z| = sqrt(1 - 2 alpha cos(theta) + alpha^2).
 *
 * Conditioning.  A relative perturbation of each coefficient, and the
 * rounding of each term, changes g by a few ulps of its terms
 * p_x^2 + p_y^2 + |1 - alpha^2| p_z^2 + 2 alpha |p_z| + 1, and that moves the
 * surface by those ulps over |grad g| = 2 |p| N.  On the focus's sheet the
 * terms are at most about 4 |p|^2 N (at the far vertex of a long ellipsoid,
 * where N = 1 - alpha is small, they are 2/(1 - alpha) ~ 2 |p|, and
 * |grad g| / 2 = 1), so a point's distance from the surface, g / |grad g|, is
 * known to a few unit roundoffs of |p| for every alpha -- also where c_alpha is
 * ill-conditioned (1 - alpha y_z small: far from the focus, near the
 * hyperboloid's asymptotes or a long ellipsoid's far vertex), which is why
 * hits are refined and projected with it, and normals taken from its
 * gradient: (p_x, p_y, (1 - alpha^2) p_z - alpha) has no cancellation there,
 * where y_z - alpha of conic_normal loses 1/N ulps.  (For alpha > 2 its z
 * component loses alpha |p_z| / |h_z| ulps near the vertex, harmless for the
 * normal's direction, which is nearly e_z there, but not for the tangent
 * dp/dtheta; on the surface it equals p_z - alpha |p|, which has no
 * cancellation for alpha >= 1: ConicPatch::sheet_normal takes that one.)
 */
template <typename Value, typename Vector3>
DRJIT_INLINE std::pair<Value, Vector3> conic_implicit(const Vector3 &p,
                                                      const ConicPatch<Value> &patch) {
    Value m = dr::fmsub(patch.one_minus_alpha, p.z(), Value(1)),
          s = dr::fmadd(patch.one_plus_alpha, p.z(), Value(1)),
          g = dr::fmadd(p.x(), p.x(), dr::fmadd(p.y(), p.y(), m * s));
    Vector3 half_grad(p.x(), p.y(), dr::fmsub(patch.one_minus_alpha_sq, p.z(), patch.alpha));
    return { g, half_grad };
}

/**
 * First hit of the ray o + t d, t in (0, maxt], with the conic patch, in unit
 * space (section 4.2): the meet of C_alpha^-1(ray) with the unit sphere, taken
 * along the homogeneous line
 *
 *     X(t) = (o + t d, k + t alpha d_z),   k = 1 + alpha o_z,
 *
 * whose parameter t is the ray's own (see the file comment).  x . x = w^2 on it
 * is A t^2 + 2 B t + C = 0 with, written without cancellation (and with the
 * coefficients of ConicPatch),
 *
 *     A = d_x^2 + d_y^2 + (1 - alpha^2) d_z^2,
 *     B = o_x d_x + o_y d_y + d_z ((1 - alpha^2) o_z - alpha)  = grad g(o) . d / 2,
 *     C = o_x^2 + o_y^2 + ((1 - alpha) o_z - 1)((1 + alpha) o_z + 1) = g(o)
 *
 * (g: conic_implicit).  o is first moved along the ray to its closest
 * approach to the focus (t0), so that a far ray's B^2 and A C are of the
 * mirror's size and their difference keeps its digits.  The roots are taken
 * in the stable form q = -(B + sign(B) sqrt(B^2 - A C)), t = q / A and C / q:
 * for a ray parallel to the paraboloid's axis A = 0 exactly -- its line meets
 * the sphere at the north pole, the paraboloid's point at infinity -- so q / A
 * is infinite and C / q = -C / 2B is the hit, the case an implicit-quadric
 * solver that divides by A loses.
 *
 * The first solve's C, B t and A t^2 are of the size of g's terms at the
 * closest approach and along the chord, which can exceed those at the hit by
 * far (a ray that meets the far part of a paraboloid, the far vertex of a long
 * spheroid or a hyperboloid near its asymptotes, where grad g is small against
 * them): there the roots can be hundreds of float32 roundoffs of the hit's
 * distance off, and a short chord far from the focus can round to
 * B^2 - A C < 0.  On such mirrors (ConicPatch::second_solve, which
 * ConicMirror::read sets from a bound on the first solve's rounding over the
 * patch; never needed in double) the quadratic is solved once more, about the
 * point p_c = o + t_c d of its root t_c = C / q (the one nearer o; where
 * B^2 - A C < 0, t_c = -B / A, the line's point nearest to being on the
 * quadric, the middle of a short chord): the same quadratic in the offset s
 * from p_c, A s^2 + 2 B_c s + C_c = 0 with C_c = g(p_c) and
 * B_c = grad g(p_c) . d / 2, whose roots C_c / q_c (small: t_c's correction)
 * and q_c / A (the other root) give both hits.  g is quadratic, so this is
 * exact, not an iteration; what it buys is conditioning: about p_c the terms
 * are g's own at (nearly) the hit, where g is well conditioned
 * (conic_implicit), so the hit is within a few roundoffs of |p| of the
 * surface along the ray, and the other root, |q_c / A| away, is as accurate
 * relative to the chord.
 *
 * A root is a hit when its point is on the focus's sheet and between the rims
 * (ConicPatch, ConicRim: no division, well conditioned at any theta), and when
 * t0 + t is in (0, maxt], maxt clamped to the largest finite value so that an
 * infinite root is no hit.  A ray that misses the quadric has B^2 - A C < 0
 * (in the last solve): its roots are NaN and fail every comparison, as do the
 * roots of a ray of zero direction.  The nearer valid root is taken (the
 * projective map does not keep the order along the ray).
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
    // (written out component by component: Dr.Jit's loops over a Vector3 are
    // not always unrolled at -O2, and this is the hot path of every ray)
    const Value &dx = d.x(), &dy = d.y(), &dz = d.z();
    Value t0 = -dr::fmadd(o_ray.x(), dx, dr::fmadd(o_ray.y(), dy, o_ray.z() * dz)) /
               dr::fmadd(dx, dx, dr::fmadd(dy, dy, dz * dz));
    Vector3 o(dr::fmadd(dx, t0, o_ray.x()), dr::fmadd(dy, t0, o_ray.y()),
              dr::fmadd(dz, t0, o_ray.z()));
    Value A = dr::fmadd(dx, dx, dr::fmadd(dy, dy, patch.one_minus_alpha_sq * dz * dz));
    auto [C, h_o] = conic_implicit(o, patch);
    Value B = dr::fmadd(h_o.x(), dx, dr::fmadd(h_o.y(), dy, h_o.z() * dz));
    Value D = dr::fmsub(B, B, A * C), t_1, t_2;
    if (!patch.second_solve) {
        // a mirror on which the first solve is accurate (ConicMirror::read)
        Value q = -(B + dr::copysign(dr::sqrt(D), B));
        t_1 = C / q;                            // relative to t0
        t_2 = q / A;
    } else {
        // (where B^2 - A C < 0 -- a miss, or rounding of a short chord far
        // from the focus -- t_c is the line's point nearest to being on the
        // quadric, -B / A, and the second solve decides whether the ray hits)
        Value inv_A = Value(1) / A;
        Value q = -(B + dr::copysign(dr::sqrt(dr::maximum(D, Value(0))), B));
        Value t_c = dr::select(D >= Value(0), C / q, -B * inv_A);   // relative to t0

        // the same quadratic about p_c = o + t_c d (see above): both roots
        Vector3 p_c(dr::fmadd(dx, t_c, o.x()), dr::fmadd(dy, t_c, o.y()),
                    dr::fmadd(dz, t_c, o.z()));
        auto [C_c, h_c] = conic_implicit(p_c, patch);
        Value B_c = dr::fmadd(h_c.x(), dx, dr::fmadd(h_c.y(), dy, h_c.z() * dz));
        Value q_c = -(B_c + dr::copysign(dr::sqrt(dr::fmsub(B_c, B_c, A * C_c)), B_c));
        t_1 = t_c + C_c / q_c;                  // relative to t0
        t_2 = dr::fmadd(q_c, inv_A, t_c);
    }

    // t0 + t in (0, maxt] as t in (lo, hi]; the focus's sheet and the rims at
    // p = o + t d (ConicPatch, ConicRim)
    Value lo = -t0, hi = dr::minimum(maxt, dr::Largest<Value>) - t0;
    auto accept = [&](const Value &t) DRJIT_INLINE_LAMBDA {
        Value pz = dr::fmadd(t, dz, o.z());
        Value f_min = dr::fnmadd(pz, patch.rim_min.s, patch.rim_min.k),
              f_max = dr::fnmadd(pz, patch.rim_max.s, patch.rim_max.k);
        if (patch.rho_needed) {
            Value px = dr::fmadd(t, dx, o.x()), py = dr::fmadd(t, dy, o.y()),
                  rho = dr::sqrt(dr::fmadd(px, px, py * py));
            f_min = dr::fmadd(rho, patch.rim_min.c, f_min);
            f_max = dr::fmadd(rho, patch.rim_max.c, f_max);
        }
        Mask ok = (f_min >= Value(0)) && (f_max <= Value(0)) && (t > lo) && (t <= hi);
        if (patch.two_sheets)
            ok &= dr::fmadd(patch.alpha, pz, Value(1)) > Value(0);
        return ok;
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
        hit.y = p * dr::rcp(dr::fmadd(patch.alpha, p.z(), Value(1)));   // c_alpha^-1(p)
    } else {
        hit.y = dr::zeros<Vector3>();
    }
    return hit;
}

/**
 * One Newton step along the ray on f(o + t d) = 0 from a hit t of
 * intersect_conic, f = |p| - (1 + alpha p_z) of the focus's sheet, computed
 * as g / (|p| + 1 + alpha p_z) with g from conic_implicit, and
 * f' = grad f . d = h . d / |p| with h = ConicPatch::sheet_normal (see
 * project_to_conic for why f, not g).  t's error becomes a few ulps of the
 * hit's distance divided by the incidence cosine: the sensor's double rigs
 * take it, and the shapes' double surface interaction, whose t has been
 * rounded to float32 by Mitsuba's preliminary intersection record.  Steps that
 * are not small (grazing rays, where f' ~ 0), not finite, or that would leave
 * (0, maxt] are not taken.
 */
template <typename Value, typename Vector3>
Value refine_conic_hit(const Vector3 &o, const Vector3 &d, const ConicPatch<Value> &patch,
                       const Value &t, const Value &maxt) {
    Vector3 p = dr::fmadd(d, t, o);
    Value g = conic_implicit(p, patch).first, r = dr::norm(p);
    Vector3 h = patch.sheet_normal(p, r);
    Value step = g * r / ((r + dr::fmadd(patch.alpha, p.z(), Value(1))) * dr::dot(h, d));
    Value t_new = t - step;
    // |step d| <= 1e-3 (|p| + 1), squared
    dr::mask_t<Value> ok = dr::isfinite(step) &&
                           dr::square(step) * dr::squared_norm(d) <=
                               Value(1e-6) * (dr::squared_norm(p) + Value(1)) &&
                           t_new > Value(0) && t_new <= maxt;
    return dr::select(ok, t_new, t);
}

/**
 * Moves a point that is near the focus's sheet onto it along the surface's
 * normal (so that its position along the surface is kept): one Newton step on
 * f = |p| - (1 + alpha p_z), with f = g / (|p| + 1 + alpha p_z) from the
 * factored g of conic_implicit (no cancellation, where |p| - (1 + alpha p_z)
 * would lose |p| / f ulps) and the direction of ConicPatch::sheet_normal,
 * which on the sheet is |p| grad f:
 *
 *     p <- p - f h / |grad f|^2 / |p| = p - g |p| h / ((|p| + 1 + alpha p_z) |h|^2).
 *
 * On the sheet 1 + alpha p_z = |p| and this is the Newton step of g along its
 * gradient; off it, it stays right where g's is not: for a large alpha the
 * other sheet passes within 2 / (alpha^2 - 1) of the vertex, and a float32
 * point near the vertex can lie between the sheets, where grad g vanishes.
 */
template <typename Value, typename Vector3>
Vector3 project_to_conic(const Vector3 &p, const ConicPatch<Value> &patch) {
    Value g = conic_implicit(p, patch).first, r = dr::norm(p);
    Vector3 h = patch.sheet_normal(p, r);
    Value k = g * r / ((r + dr::fmadd(patch.alpha, p.z(), Value(1))) * dr::squared_norm(h));
    return dr::select(dr::isfinite(k), dr::fnmadd(h, k, p), p);
}

/// Polar radius r(theta) = 1/(1 - alpha cos theta) and its theta-derivative.
template <typename Value>
std::pair<Value, Value> polar_radius(const Value &cos_t, const Value &sin_t, const Value &alpha) {
    Value inv = dr::rcp(dr::fnmadd(alpha, cos_t, Value(1)));
    return { inv, -alpha * sin_t * inv * inv };
}

} // namespace raycga

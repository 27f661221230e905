/*
 * raycga/plugins/conic_mirror.h -- what every raycga conic mirror needs besides
 * the conic transform itself (conic.h): its parameters, checked, and the
 * transforms between world space and unit space (focus at the origin, axis +z,
 * semi-latus rectum 1).  Shared by the conic mirror shapes (`paraboloid`,
 * `spheroid`, `hyperboloid`: conic_shape.h) and the `catadioptric` sensor, so
 * that all of them read the same mirror the same way.
 *
 * Its Python twin is `ConicMirror` in raycga/geometry/mirror.py (the same method
 * names, in the mirror's local units instead of unit space), held to this one
 * through the compiled plugins by tests/geometry/test_mirror_twin.py.
 */
#pragma once

#include "conic.h"

#include <mitsuba/core/properties.h>
#include <mitsuba/core/transform.h>
#include <mitsuba/core/bbox.h>
#include <mitsuba/core/logger.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

/// The first solve's conditioning bound above which intersect_conic solves a
/// second time in float32 (ConicMirror::read).  Measured with
/// validation/fuzz_mirrors.py on mirrors solved once only: the largest
/// forward errors were about 6 float32 roundoffs of |o| + |p| + |T| for
/// bounds below 16 (in 2e6 rays), up to 18 for 16-32 (1e7 rays: alpha = 10 at
/// its vertex, from the focus), 8 for 32-64 and 20 for 64-128 (2e6 rays) and
/// up to 1e4 and more above, against the 16 the fuzzing accepts.
#ifndef RAYCGA_SECOND_SOLVE_ABOVE
#  define RAYCGA_SECOND_SOLVE_ABOVE 16.0
#endif

/// Mitsuba's Throw() needs a class scope; this one names the plugin instead.
#define RAYCGA_THROW(...)                                                      \
    (mitsuba::detail::Throw)(mitsuba::LogLevel::Error, "raycga", __FILE__, __LINE__, \
                           tfm::format(__VA_ARGS__))

namespace raycga {

/**
 * A 4x4 affine map (world <-> unit space) with entries of type `Entry`:
 * double (Affine3d, the mirror's own, applied to any Vector3 by broadcasting
 * each entry, which in a JIT variant bakes it into the kernel as a literal),
 * or a Dr.Jit array type (opaque_affine()).
 */
template <typename Entry> struct Affine {
    Entry m[3][4];

    template <typename Vector3> Vector3 point(const Vector3 &p) const {
        using Value = dr::value_t<Vector3>;
        return Vector3(fma3(0, p) + Value(m[0][3]), fma3(1, p) + Value(m[1][3]),
                       fma3(2, p) + Value(m[2][3]));
    }
    template <typename Vector3> Vector3 vector(const Vector3 &v) const {
        return Vector3(fma3(0, v), fma3(1, v), fma3(2, v));
    }
    template <typename Vector3> dr::value_t<Vector3> fma3(int r, const Vector3 &v) const {
        using Value = dr::value_t<Vector3>;
        return dr::fmadd(Value(m[r][0]), v.x(),
                         dr::fmadd(Value(m[r][1]), v.y(), Value(m[r][2]) * v.z()));
    }
};

/// The affine map in double precision: what the mirror computes with.
using Affine3d = Affine<double>;

/**
 * `a` with each entry an opaque Dr.Jit variable of type `Value` (float32
 * entries: the float32 roundings Affine3d::point() and vector() apply to
 * float32 vectors, so the arithmetic is the same).  Exists so that traced
 * code applying a map that changes with the pose (to_world) reads its entries
 * from memory instead of baking them into the kernel as literals: the kernel
 * traced at one pose is then reused at every other one, not compiled anew.
 */
template <typename Value> Affine<Value> opaque_affine(const Affine3d &a) {
    Affine<Value> o;
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c)
            o.m[r][c] = dr::opaque<Value>(a.m[r][c]);
    return o;
}

/// Geometry of a conic mirror patch, as read from a plugin's properties.
struct ConicMirror {
    /**
     * The admissible eccentricities of one plugin: [lo, hi] with each end open
     * or closed; lo == hi (both closed) fixes alpha, which is then not a
     * property (the paraboloid).
     */
    struct EccentricityRange {
        double lo, hi;
        bool lo_closed, hi_closed;
        double default_value;
        const char *hint;   ///< appended to the error message
        bool fixed() const { return lo == hi; }
    };

    double alpha = 1.0;            ///< eccentricity
    double ell = 1.0;              ///< semi-latus rectum (object units)
    double theta_min = 0.0;        ///< radians
    double theta_max = 0.0;        ///< radians
    double theta_min_deg = 0.0;    ///< theta_min in degrees, as given
    double theta_max_deg = 0.0;    ///< theta_max in degrees, as given
    double scale = 1.0;            ///< uniform scale of to_world
    Affine3d unit_to_world{}, world_to_unit{};
    /// The plugin's eccentricities (read(); update() checks against them)
    EccentricityRange range{ 0.0, std::numeric_limits<double>::infinity(), true, false, 1.0,
                             nullptr };
    /// Whether theta_min was given (a property, or written through traverse);
    /// if not, it is default_theta_min_deg(alpha) and follows alpha (update())
    bool theta_min_given = false;
    /// The parameters as mi.traverse() exposes them: the doubles the plugin
    /// computes with (theta in degrees), writable.  A plugin's
    /// parameters_changed() calls update(), which checks what was written and
    /// re-derives everything from it, or puts it back and throws.
    double param_alpha = 1.0, param_ell = 1.0, param_theta_min = 0.0, param_theta_max = 0.0;

    /// The names of the parameters traverse() exposes.
    static constexpr const char *ParamNames[4] = { "eccentricity", "semi_latus_rectum",
                                                   "theta_min", "theta_max" };

    /// Exposes the mirror's parameters (writable: update()) to mi.traverse().
    template <typename Callback> void traverse(Callback *cb) {
        auto f = mitsuba::ParamFlags::NonDifferentiable;
        cb->put(ParamNames[0], param_alpha, f);
        cb->put(ParamNames[1], param_ell, f);
        cb->put(ParamNames[2], param_theta_min, f);
        cb->put(ParamNames[3], param_theta_max, f);
    }

    /// Whether a parameters_changed() with `keys` (empty: everything) may
    /// concern the mirror's parameters: one of them is named, or was written.
    bool changed(const std::vector<std::string> &keys) const {
        if (keys.empty() || param_alpha != alpha || param_ell != ell ||
            param_theta_min != theta_min_deg || param_theta_max != theta_max_deg)
            return true;
        for (const char *k : ParamNames)
            if (std::find(keys.begin(), keys.end(), k) != keys.end())
                return true;
        return false;
    }

    /// This mirror as last set(): the exposed parameters put back to the
    /// values it computes with.
    ConicMirror committed() const {
        ConicMirror m = *this;
        m.param_alpha = alpha;
        m.param_ell = ell;
        m.param_theta_min = theta_min_deg;
        m.param_theta_max = theta_max_deg;
        return m;
    }

    /**
     * Takes the parameters written through traverse(), `keys` as a plugin's
     * parameters_changed() gets them: checks them as the constructors do and
     * re-derives everything from them (set()) and from `to_world`
     * (set_to_world()).  theta_min, if never given, follows alpha as its
     * default.  On a refused value the mirror is left as it was, its exposed
     * parameters put back, and the error (naming the parameter and the
     * value) is rethrown.
     */
    template <typename Matrix4>
    void update(const std::string &plugin, const std::vector<std::string> &keys,
                const Matrix4 &to_world) {
        ConicMirror old = committed();
        try {
            if (param_theta_min != theta_min_deg ||
                std::find(keys.begin(), keys.end(), std::string("theta_min")) != keys.end())
                theta_min_given = true;
            set(plugin, param_alpha, param_ell,
                theta_min_given ? param_theta_min : default_theta_min_deg(param_alpha),
                param_theta_max);
            set_to_world(plugin, to_world);
        } catch (...) {
            *this = old;
            throw;
        }
    }

    double cos_min() const { return std::cos(theta_max); }
    double cos_max() const { return std::cos(theta_min); }

    /// The patch's bounds, computed once by read(): on a sphere point's
    /// cos(theta) (patch_cos) and as the slab of heights z(theta_max) <= p_z
    /// <= z(theta_min) of the focus's sheet (patch_z, as the Python twin's).
    /// A bound at a vertex (theta_min = 0 on the spheroid, theta_max = 180) is
    /// no bound, so that rounding of a hit at the vertex cannot cut it.
    double patch_cos[2] = { -2.0, 2.0 };
    double patch_z[2] = { -std::numeric_limits<double>::infinity(),
                          std::numeric_limits<double>::infinity() };
    /// The patch and the conic's coefficients as intersect_conic reads them
    /// (conic.h: ConicPatch, ConicRim), in double and rounded once to float,
    /// computed by read(): 1 - alpha, 1 + alpha and 1 - alpha^2 are formed in
    /// double from the double alpha (1 - alpha exactly) and only then
    /// rounded, so that each keeps its own relative precision in float32.
    ConicPatch<double> patch64;
    ConicPatch<float> patch32;
    /// The bound on the first solve's rounding over the patch (read(); above
    /// RAYCGA_SECOND_SOLVE_ABOVE intersect_conic solves a second time)
    double first_solve_kappa = 0.0;

    /// The patch in any Value type: the float or the double one, broadcast.
    template <typename Value> ConicPatch<Value> patch() const {
        if constexpr (std::is_same_v<dr::scalar_t<Value>, float>)
            return patch32.template cast<Value>();
        else
            return patch64.template cast<Value>();
    }

    /// Height p_z = cos(theta) / (1 - alpha cos(theta)) of the focus's sheet
    /// at polar angle theta, in unit space.
    double z_of_cos(double c) const { return c / (1.0 - alpha * c); }

    /// Polar radius r(theta) = 1 / (1 - alpha cos(theta)) about the focus, unit
    /// space (conic.h: polar_radius).
    double polar_r(double theta) const {
        return polar_radius(std::cos(theta), 0.0, alpha).first;
    }

    /// Polar angle below which the conic has no point of the focus's sheet:
    /// the half-angle acos(1/alpha) of the asymptotic cone for alpha >= 1 (the
    /// paraboloid's limit, 0, is its point at infinity), none for alpha < 1.
    static double theta_limit(double alpha) {
        return alpha >= 1.0 ? std::acos(1.0 / alpha) : 0.0;
    }

    /// Default theta_min in degrees, one rule for every eccentricity: a quarter
    /// of the way from the limit to 180, i.e. 45 degrees for alpha <= 1 and
    /// acos(1/alpha) + (180 - acos(1/alpha)) / 4 for the hyperboloid
    /// (continuous in alpha; 90 degrees for alpha = 2).
    static double default_theta_min_deg(double alpha) {
        double limit = theta_limit(alpha) * 180.0 / M_PI;
        return limit + 0.25 * (180.0 - limit);
    }

    /// Checks an eccentricity against the plugin's range; throws naming it.
    static void check_eccentricity(const std::string &plugin, double a,
                                   const EccentricityRange &range) {
        bool ok = std::isfinite(a) && (range.lo_closed ? a >= range.lo : a > range.lo) &&
                  (range.hi_closed ? a <= range.hi : a < range.hi);
        if (ok)
            return;
        if (range.fixed())
            RAYCGA_THROW("%s: 'eccentricity' must be %g (got %g)%s", plugin, range.lo, a,
                         range.hint ? range.hint : "");
        std::string hi = std::isfinite(range.hi)
            ? tfm::format("%g%s", range.hi, range.hi_closed ? "]" : ")") : std::string("inf)");
        RAYCGA_THROW("%s: 'eccentricity' must be a finite number in %s%g, %s (got %g)%s",
                     plugin, range.lo_closed ? "[" : "(", range.lo, hi, a,
                     range.hint ? range.hint : "");
    }

    /// Reads and checks `eccentricity` (unless the range fixes it).
    template <typename Props>
    static double read_eccentricity(const std::string &plugin, const Props &props,
                                    const EccentricityRange &range) {
        if (range.fixed())
            return range.lo;
        double a = props.template get<double>("eccentricity", range.default_value);
        check_eccentricity(plugin, a, range);
        return a;
    }

    /**
     * Reads and checks `eccentricity` (in `range`, the plugin's),
     * `semi_latus_rectum`, `theta_min` (default: default_theta_min_deg(alpha)),
     * `theta_max` (default 180; degrees) and derives everything from them
     * (set()).  Throws with the parameter's name on bad values.  The
     * transforms follow with set_to_world().
     */
    template <typename Props>
    void read(const std::string &plugin, const Props &props, const EccentricityRange &range_) {
        range = range_;
        double a = read_eccentricity(plugin, props, range);
        double l = props.template get<double>("semi_latus_rectum", 1.0);
        theta_min_given = props.has_property("theta_min");
        double tmin = theta_min_given ? props.template get<double>("theta_min")
                                      : default_theta_min_deg(a);
        set(plugin, a, l, tmin, props.template get<double>("theta_max", 180.0));
    }

    /**
     * Checks the mirror's parameters (eccentricity in `range`, theta in
     * degrees) and derives everything from them: the patch's bounds, the rim
     * tests, the second-solve bound, the float64 and float32 patches.  Throws
     * with the parameter's name and value on a bad one, changing nothing.
     * theta_min may be 0 for alpha < 1 (the far vertex is a point of the
     * surface); for alpha >= 1 it must exceed theta_limit(alpha).  The
     * transforms depend on ell: set_to_world() must follow.
     */
    void set(const std::string &plugin, double alpha_, double ell_, double tmin, double tmax) {
        if (!(std::isfinite(alpha_) && alpha_ >= 0.0))
            RAYCGA_THROW("%s: 'eccentricity' must be a finite number >= 0 (got %g)",
                           plugin, alpha_);
        check_eccentricity(plugin, alpha_, range);
        if (!(std::isfinite(ell_) && ell_ > 0.0))
            RAYCGA_THROW("%s: 'semi_latus_rectum' must be a finite number > 0 (got %g)",
                           plugin, ell_);
        double limit = theta_limit(alpha_) * 180.0 / M_PI;
        bool closed = alpha_ < 1.0;   // theta = 0 is on the surface (ellipse, sphere)
        if (!(std::isfinite(tmin) && std::isfinite(tmax) &&
              (closed ? tmin >= 0.0 : tmin > limit) && tmin < tmax && tmax <= 180.0))
            RAYCGA_THROW("%s: need %g %s theta_min < theta_max <= 180 degrees for "
                           "eccentricity %g (got theta_min = %g, theta_max = %g); theta is the "
                           "polar angle seen from the focus, measured from the axis (+z)%s",
                           plugin, limit, closed ? "<=" : "<", alpha_, tmin, tmax,
                           alpha_ > 1.0 ? ", and the sheet around the focus has "
                                          "theta > acos(1/eccentricity)" : "");
        // checked: from here on nothing throws
        alpha = alpha_;
        ell = ell_;
        theta_min_deg = tmin;
        theta_max_deg = tmax;
        theta_min = tmin * M_PI / 180.0;
        theta_max = tmax == 180.0 ? M_PI : tmax * M_PI / 180.0;   // exactly pi at the vertex
        param_alpha = alpha;
        param_ell = ell;
        param_theta_min = tmin;
        param_theta_max = tmax;
        patch_cos[0] = theta_max >= M_PI ? -2.0 : cos_min();
        patch_cos[1] = theta_min <= 0.0 ? 2.0 : cos_max();
        patch_z[0] = theta_max < M_PI ? z_of_cos(cos_min())
                   : alpha > 0.0 ? -1.0 / alpha : -std::numeric_limits<double>::infinity();
        patch_z[1] = theta_min > 0.0 ? z_of_cos(cos_max()) : std::numeric_limits<double>::infinity();

        // What intersect_conic reads (conic.h: ConicPatch), in double
        ConicPatch<double> &p = patch64;
        p.alpha = alpha;
        p.one_minus_alpha = 1.0 - alpha;
        p.one_plus_alpha = 1.0 + alpha;
        p.one_minus_alpha_sq = (1.0 - alpha) * (1.0 + alpha);
        p.cos_min = patch_cos[0];
        p.cos_max = patch_cos[1];
        // each rim's test (conic.h: ConicRim): none at a vertex; the height
        // where it resolves the rim to a few roundoffs of r(theta_b)
        // (N <= 4 sin), else the normal line
        p.rho_needed = false;
        for (int b = 0; b < 2; ++b) {
            ConicRim<double> &rim = b == 0 ? p.rim_min : p.rim_max;
            double t = b == 0 ? theta_min : theta_max, c = std::cos(t), s = std::sin(t),
                   N = std::sqrt((c - alpha) * (c - alpha) + s * s);
            if (b == 0 ? theta_min <= 0.0 : theta_max >= M_PI)
                rim = { 0.0, 0.0, b == 0 ? 1.0 : -1.0 };
            else if (N <= 4.0 * s)
                rim = { 0.0, 1.0, patch_z[1 - b] };
            else {
                rim = { c - alpha, s, alpha * s * polar_r(t) };
                p.rho_needed = true;
            }
        }
        p.two_sheets = alpha > 1.0;
        p.normal_from_norm = alpha > 2.0;
        // The first solve's rounding, relative to a roundoff of the hit's
        // distance along the ray, is bounded by about the largest
        // (1 + |1 - alpha^2| + alpha / r + 1 / r^2) / N over the patch (conic.h:
        // intersect_conic; r = r(theta), N = |y - alpha e_z|): g's terms at
        // the closest approach against |grad g| at the hit.  Above
        // RAYCGA_SECOND_SOLVE_ABOVE the float32 intersection solves a second
        // time about its first root; in double the same rounding is 2^29
        // times smaller.
        first_solve_kappa = 0.0;
        double e = std::abs((1.0 - alpha) * (1.0 + alpha));
        for (int i = 0; i <= 256; ++i) {
            double t = theta_min + (theta_max - theta_min) * i / 256.0, c = std::cos(t),
                   r = polar_r(t), N = std::sqrt((c - alpha) * (c - alpha) + std::sin(t) * std::sin(t));
            first_solve_kappa = std::max(first_solve_kappa, (1.0 + e + alpha / r + 1.0 / (r * r)) / N);
        }
        p.second_solve = !(first_solve_kappa <= RAYCGA_SECOND_SOLVE_ABOVE * 536870912.0);
        patch32 = p.template cast<float>();
        patch32.second_solve = !(first_solve_kappa <= RAYCGA_SECOND_SOLVE_ABOVE);
    }

    /// Sets the transforms from a to_world matrix (rigid motion and uniform scale).
    template <typename Matrix4>
    void set_to_world(const std::string &plugin, const Matrix4 &M) {
        double a[3][3];
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                a[i][j] = (double) M(i, j);
        // Columns must be orthogonal with one common positive length.
        double g[3][3];
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                g[i][j] = a[0][i] * a[0][j] + a[1][i] * a[1][j] + a[2][i] * a[2][j];
        double s2 = (g[0][0] + g[1][1] + g[2][2]) / 3.0;
        double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
        bool ok = std::isfinite(s2) && s2 > 0.0 && det > 0.0 &&
                  (double) M(3, 0) == 0.0 && (double) M(3, 1) == 0.0 &&
                  (double) M(3, 2) == 0.0;
        for (int i = 0; ok && i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                if (std::abs(g[i][j] - (i == j ? s2 : 0.0)) > 1e-5 * s2)
                    ok = false;
        if (!ok)
            RAYCGA_THROW("%s: 'to_world' must be a rigid motion with a uniform positive "
                           "scale (no shear, no non-uniform or negative scale, no projection)",
                           plugin);
        scale = std::sqrt(s2);
        double f = scale * ell;   // unit space -> world: rotate, scale by scale*ell, translate
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                unit_to_world.m[i][j] = a[i][j] * ell;
                // inverse of (scale R) * ell is R^T / (scale * ell)
                world_to_unit.m[i][j] = a[j][i] / (scale * f);
            }
            unit_to_world.m[i][3] = (double) M(i, 3);
        }
        for (int i = 0; i < 3; ++i)
            world_to_unit.m[i][3] = -(world_to_unit.m[i][0] * (double) M(0, 3) +
                                      world_to_unit.m[i][1] * (double) M(1, 3) +
                                      world_to_unit.m[i][2] * (double) M(2, 3));
    }

    /// Radius of the rim circle of largest radius, and z range, in unit space.
    void unit_extent(double &rho_max, double &z_min, double &z_max) const {
        auto rho = [&](double t) { return std::sin(t) * polar_r(t); };
        rho_max = std::max(rho(theta_min), rho(theta_max));
        // rho(theta) is stationary where cos(theta) = alpha (ellipse and sphere only)
        if (alpha < 1.0) {
            double ts = std::acos(alpha);
            if (ts > theta_min && ts < theta_max)
                rho_max = std::max(rho_max, rho(ts));
        }
        // z(theta) is monotonic in cos(theta)
        z_min = z_of_cos(std::cos(theta_max));
        z_max = z_of_cos(std::cos(theta_min));
    }

    /**
     * Support of the patch along a unit-space direction w: max of w . p over
     * the patch.  Over phi, w . p(theta, phi) peaks at
     *   f(theta) = w_z z(theta) + |w_xy| rho(theta) = |w| cos(theta - b) / (1 - alpha cos theta)
     * with b = atan2(|w_xy|, w_z); f' = 0 where sin(theta - b) = -alpha sin b,
     * so the maximum is at theta_min, theta_max or one of those two angles.
     */
    double support(const double w[3]) const {
        double s = std::hypot(w[0], w[1]);
        auto f = [&](double t) {
            return (w[2] * std::cos(t) + s * std::sin(t)) / (1.0 - alpha * std::cos(t));
        };
        double best = std::max(f(theta_min), f(theta_max));
        double b = std::atan2(s, w[2]), q = -alpha * std::sin(b);
        if (std::abs(q) <= 1.0) {
            double c[2] = { b + std::asin(q), b + M_PI - std::asin(q) };
            for (double t : c) {
                for (int k = -1; k <= 1; ++k) {
                    double tk = t + 2.0 * M_PI * k;
                    if (tk > theta_min && tk < theta_max)
                        best = std::max(best, f(tk));
                }
            }
        }
        return best;
    }

    /// World-space bounding box of the patch: tight, from the support function
    /// along each world axis (the rows of the unit -> world map).
    template <typename BBox> BBox world_bbox() const {
        using P = typename BBox::Point;
        using S = dr::value_t<P>;
        P lo, hi;
        double ext = 0.0;
        double h[3][2];
        for (int i = 0; i < 3; ++i) {
            double w[3] = { unit_to_world.m[i][0], unit_to_world.m[i][1], unit_to_world.m[i][2] },
                   mw[3] = { -w[0], -w[1], -w[2] };
            h[i][0] = unit_to_world.m[i][3] - support(mw);
            h[i][1] = unit_to_world.m[i][3] + support(w);
            ext = std::max(ext, h[i][1] - h[i][0]);
        }
        // Pad by a few ulps of the box's size so that float rounding cannot cut the rim.
        double pad = 1e-6 * ext + 1e-30;
        for (int i = 0; i < 3; ++i) {
            // round outwards, so that the box holds the patch in any precision
            S l = (S) (h[i][0] - pad), u = (S) (h[i][1] + pad);
            if ((double) l > h[i][0] - pad) l = std::nextafter(l, -std::numeric_limits<S>::infinity());
            if ((double) u < h[i][1] + pad) u = std::nextafter(u, std::numeric_limits<S>::infinity());
            lo[i] = l;
            hi[i] = u;
        }
        return BBox(lo, hi);
    }

    /**
     * Area of the patch in world units: 2 pi int r sin(t) sqrt(r^2 + r'^2) dt
     * (surface of revolution, polar form about the focus), by 32-point
     * Gauss-Legendre quadrature on panels in theta: 8 equal ones, refined
     * geometrically where q = 1 - alpha cos(theta) is small (the integrand
     * grows like q^-3 towards the hyperboloid's asymptotic cone and near the
     * far vertex of a long ellipsoid), so that q varies by at most a factor 2
     * over a panel.  Relative error ~1e-12 down to 0.01 degrees from the cone.
     */
    double surface_area() const {
        // Gauss-Legendre nodes and weights by Newton's method on P_n.
        const int n = 32;
        double x[n], w[n];
        for (int i = 0; i < n; ++i) {
            double z = std::cos(M_PI * (i + 0.75) / (n + 0.5)), dp = 1.0;
            for (int it = 0; it < 100; ++it) {
                double p0 = 1.0, p1 = 0.0;
                for (int j = 1; j <= n; ++j) {
                    double p2 = p1;
                    p1 = p0;
                    p0 = ((2.0 * j - 1.0) * z * p1 - (j - 1.0) * p2) / j;
                }
                dp = n * (z * p0 - p1) / (z * z - 1.0);
                double dz = p0 / dp;
                z -= dz;
                if (std::abs(dz) < 1e-16)
                    break;
            }
            x[i] = z;
            w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        }
        auto f = [&](double t) {
            double s = std::sin(t);
            auto [r, dr_] = polar_radius(std::cos(t), s, alpha);
            return r * s * std::sqrt(r * r + dr_ * dr_);
        };
        // Panel ends: 8 equal panels, and the angles where q doubles (q grows
        // with theta on [0, pi]).
        std::vector<double> ends;
        const int panels = 8;
        for (int p = 0; p <= panels; ++p)
            ends.push_back(theta_min + (theta_max - theta_min) * p / panels);
        if (alpha > 0.0) {
            double q0 = 1.0 - alpha * std::cos(theta_min), q1 = 1.0 - alpha * std::cos(theta_max);
            for (double q = 2.0 * q0; q < q1 && ends.size() < 2000; q *= 2.0) {
                double t = std::acos(std::min(1.0, std::max(-1.0, (1.0 - q) / alpha)));
                if (t > theta_min && t < theta_max)
                    ends.push_back(t);
            }
        }
        std::sort(ends.begin(), ends.end());
        double sum = 0.0;
        for (size_t p = 0; p + 1 < ends.size(); ++p) {
            double mid = 0.5 * (ends[p] + ends[p + 1]), half = 0.5 * (ends[p + 1] - ends[p]);
            for (int i = 0; i < n; ++i)
                sum += w[i] * half * f(mid + half * x[i]);
        }
        double L = scale * ell;
        return 2.0 * M_PI * sum * L * L;
    }
};

} // namespace raycga

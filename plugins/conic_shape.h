/*
 * raycga/plugins/conic_shape.h -- the one shape implementation behind every
 * raycga conic mirror: `paraboloid` (alpha = 1), `spheroid` (0 <= alpha < 1)
 * and `hyperboloid` (alpha > 1, the sheet around the focus).  The three plugin
 * files are only names, documentation and an eccentricity policy over
 * ConicShape; the geometry is the conic transform C_alpha of conic.h (one
 * implementation, generic in alpha) and the mirror's parameters, transforms,
 * bounding box and area are ConicMirror's (conic_mirror.h).
 *
 * An eccentricity policy is a struct with
 *
 *     static constexpr const char *Name;        // plugin name, for messages
 *     static constexpr const char *ClassName;   // Mitsuba class name
 *     static raycga::ConicMirror::EccentricityRange eccentricity_range();
 *
 * and a plugin file is
 *
 *     template <typename Float, typename Spectrum>
 *     using Spheroid = ConicShape<Float, Spectrum, raycga::SpheroidConic>;
 *     MI_EXPORT_PLUGIN(Spheroid)
 *
 * Local frame (all three): the focus is the origin, the axis is +z, the
 * surface is r(theta) = l / (1 - alpha cos theta) about the focus, i.e.
 * |p| = l + alpha p_z, and the patch is theta_min <= theta <= theta_max.
 *
 * Numerics.  The hit (t, which of the two meets, whether it is in the patch
 * and on the focus's sheet) comes from the meet of C_alpha^-1(ray) with the
 * unit sphere, taken along the ray's own parameter and solved again about
 * its first root (conic.h: intersect_conic), exact for axial rays and
 * accurate for far ones; si.p is the ray's point moved onto the surface along
 * the normal (project_to_conic); the normal, uv and derivatives are computed
 * from that point and the gradient of the implicit form (conic.h:
 * ConicPatch::sheet_normal).
 * All of it in the preliminary intersection's precision (float32 under
 * autodiff, like `sphere`, else float64), with the conic's coefficients
 * 1 - alpha, 1 + alpha, 1 - alpha^2 derived in double (ConicPatch), so that
 * alpha -> 1 from either side costs no precision: hit points within a few
 * float32 roundoffs of |o| + |p| of the surface and the ray, normals within
 * a few roundoffs (validation/fuzz_mirrors.py measures both).
 */
#pragma once

#include <mitsuba/core/fwd.h>
#include <mitsuba/core/math.h>
#include <mitsuba/core/properties.h>
#include <mitsuba/core/transform.h>
#include <mitsuba/core/util.h>
#include <mitsuba/render/fwd.h>
#include <mitsuba/render/interaction.h>
#include <mitsuba/render/shape.h>

#include "conic_mirror.h"

NAMESPACE_BEGIN(mitsuba)

template <typename Float, typename Spectrum, typename Conic>
class ConicShape final : public Shape<Float, Spectrum> {
public:
    MI_IMPORT_BASE(Shape, m_to_world, m_is_instance, initialize, mark_dirty,
                   get_children_string, m_emitter)
    MI_IMPORT_TYPES()

    using typename Base::ScalarSize;
    using typename Base::ScalarIndex;

    static constexpr const char *PluginName = Conic::Name;

    ConicShape(const Properties &props) : Base(props) {
        if constexpr (dr::is_cuda_v<Float>)
            Throw("%s: the CUDA variants are not supported (an out-of-tree shape has no "
                  "OptiX program); use a scalar_* or llvm_* variant", PluginName);
        m_flip_normals = props.get<bool>("flip_normals", false);
        m_mirror.read(PluginName, props, Conic::eccentricity_range());
        if (m_emitter)
            Throw("%s: cannot be an area emitter: position sampling is not implemented",
                  PluginName);
        m_mirror.set_to_world(PluginName, m_to_world.scalar().matrix);
        set_pose_jit();
        m_to_world_committed = m_to_world.scalar();
        mark_dirty();
        initialize();
    }

    /// `to_world` flagged as Mitsuba's `sphere` flags it; the mirror's
    /// parameters writable (ConicMirror::traverse, parameters_changed).
    void traverse(TraversalCallback *cb) override {
        Base::traverse(cb);
        cb->put("to_world", m_to_world, ParamFlags::Differentiable | ParamFlags::Discontinuous);
        m_mirror.traverse(cb);
    }

    /// Re-derives the mirror from its written parameters and `to_world`, with
    /// the constructor's checks (ConicMirror::update), and marks the shape
    /// dirty so that the scene rebuilds its acceleration structure.  On a
    /// refused value the shape is left as it was (the written values put
    /// back; the opaque maps of set_pose_jit() were not touched) and the
    /// error, naming the parameter, is rethrown.
    void parameters_changed(const std::vector<std::string> &keys) override {
        bool to_world = keys.empty() || string::contains(keys, "to_world");
        if (to_world || m_mirror.changed(keys)) {
            // LLVM backend: don't overwrite local state until currently
            // running ray tracing kernels finish
            if constexpr (dr::is_llvm_v<Float>)
                dr::sync_thread();
            try {
                if (to_world)
                    m_to_world = m_to_world.value().update();
                m_mirror.update(PluginName, keys, m_to_world.scalar().matrix);
            } catch (...) {
                m_to_world = m_to_world_committed;
                throw;
            }
            set_pose_jit();
            m_to_world_committed = m_to_world.scalar();
            mark_dirty();
        }
        Base::parameters_changed(keys);
    }

    ScalarBoundingBox3f bbox() const override {
        return m_mirror.template world_bbox<ScalarBoundingBox3f>();
    }

    Float surface_area() const override { return Float(m_mirror.surface_area()); }

    bool has_flipped_normals() const override { return m_flip_normals; }

    // =============================================================
    //! @{ \name Ray tracing routines
    // =============================================================

    /// Computation type: float64 on the CPU except under autodiff (as `sphere`).
    template <typename FloatP>
    using ValueT = std::conditional_t<dr::is_cuda_v<FloatP> || dr::is_diff_v<Float>,
                                      dr::float32_array_t<FloatP>,
                                      dr::float64_array_t<FloatP>>;


    template <typename FloatP, typename Ray3fP>
    std::tuple<dr::mask_t<FloatP>, FloatP, Point<FloatP, 2>,
               dr::uint32_array_t<FloatP>, dr::uint32_array_t<FloatP>>
    ray_intersect_preliminary_impl(const Ray3fP &ray, ScalarIndex /*prim_index*/,
                                   dr::mask_t<FloatP> active) const {
        MI_MASK_ARGUMENT(active);
        using Value = ValueT<FloatP>;
        using Value3 = Vector<Value, 3>;
        const auto &W2U = world_to_unit<Value>();
        Value3 o = W2U.point(Value3(ray.o)), d = W2U.vector(Value3(ray.d));
        Value maxt(ray.maxt);
        auto hit = raycga::intersect_conic</*SpherePoint=*/false>(
            o, d, m_mirror.template patch<Value>(), maxt, dr::mask_t<Value>(active));
        // hit.t is infinite where there is no hit
        return { dr::mask_t<FloatP>(hit.valid), FloatP(hit.t), dr::zeros<Point<FloatP, 2>>(),
                 ((uint32_t) -1), 0 };
    }

    template <typename FloatP, typename Ray3fP>
    dr::mask_t<FloatP> ray_test_impl(const Ray3fP &ray, ScalarIndex prim_index,
                                     dr::mask_t<FloatP> active) const {
        MI_MASK_ARGUMENT(active);
        return std::get<0>(ray_intersect_preliminary_impl<FloatP>(ray, prim_index, active));
    }

    MI_SHAPE_DEFINE_RAY_INTERSECT_METHODS()

    SurfaceInteraction3f compute_surface_interaction(const Ray3f &ray,
                                                     const PreliminaryIntersection3f &pi,
                                                     uint32_t ray_flags,
                                                     uint32_t recursion_depth,
                                                     Mask active) const override {
        MI_MASK_ARGUMENT(active);
        if (!m_is_instance && recursion_depth > 0)
            return dr::zeros<SurfaceInteraction3f>();

        bool need_dn_duv = has_flag(ray_flags, RayFlags::dNSdUV) ||
                           has_flag(ray_flags, RayFlags::dNGdUV);
        bool need_dp_duv = has_flag(ray_flags, RayFlags::dPdUV) || need_dn_duv;
        bool need_uv     = has_flag(ray_flags, RayFlags::UV) || need_dp_duv;

        // In the precision of the preliminary intersection (ValueT: float32
        // under autodiff, else float64), with the conic's coefficients of
        // ConicPatch (derived in double: conic.h)
        using Value = ValueT<Float>;
        using Value3 = Vector<Value, 3>;
        const auto &U2W = unit_to_world<Value>();
        const auto &W2U = world_to_unit<Value>();
        const raycga::ConicPatch<Value> patch = m_mirror.template patch<Value>();

        SurfaceInteraction3f si = dr::zeros<SurfaceInteraction3f>();

        // The hit point on the ray, moved onto the surface along its normal
        // (conic.h: project_to_conic), in unit space.  Everything below is
        // computed from that point p and the implicit form's half gradient
        // h = |p| N n (conic.h: ConicPatch::sheet_normal: (p_x, p_y,
        // (1 - alpha^2) p_z - alpha), for alpha > 2 (p_x, p_y, p_z - alpha |p|)),
        // never from 1 - alpha cos(theta) or y_z - alpha, which cancel far
        // from the focus (c_alpha is ill-conditioned there: mapping the
        // sphere point y = p / |p| back would lose 1/(1 - alpha y_z) ulps).
        Value3 o = W2U.point(Value3(ray.o)), d = W2U.vector(Value3(ray.d));
        Value t_hit = dr::select(dr::mask_t<Value>(active), Value(pi.t), Value(0));
        // in double, undo the float32 rounding of pi.t (one Newton step along
        // the ray: conic.h: refine_conic_hit), so that the point is on the ray too
        if constexpr (std::is_same_v<dr::scalar_t<Value>, double>)
            t_hit = raycga::refine_conic_hit(o, d, patch, t_hit, Value(dr::Largest<double>));
        Value3 p_u = raycga::project_to_conic(dr::fmadd(d, t_hit, o), patch);
        Value r = dr::norm(p_u);
        Value3 h = patch.sheet_normal(p_u, r);      // |p| N n (conic.h: ConicPatch)
        Value inv_h = dr::rsqrt(dr::squared_norm(h));
        si.p = Point3f(U2W.point(p_u));
        si.t = dr::select(active, pi.t, dr::Infinity<Float>);

        Value3 n_u = h * inv_h;                     // outward unit normal (section 4.3)
        Float inv_scale = inv_scale_world();
        Vector3f n = Vector3f(U2W.vector(n_u)) * inv_scale;   // rotation only

        if (likely(need_uv)) {
            // theta, phi of the direction y = p / |p| from the focus
            Value rho2 = dr::fmadd(p_u.x(), p_u.x(), dr::square(p_u.y())),
                  rho = dr::sqrt(rho2),
                  theta = dr::atan2(rho, p_u.z()),
                  phi = dr::atan2(p_u.y(), p_u.x());
            dr::masked(phi, phi < Value(0)) += dr::TwoPi<Value>;
            double dtheta = m_mirror.theta_max - m_mirror.theta_min;
            si.uv = Point2f(Float(phi * dr::InvTwoPi<Value>),
                            Float((theta - Value(m_mirror.theta_min)) * Value(1.0 / dtheta)));

            if (likely(need_dp_duv)) {
                // p(theta, phi) = r(theta) y(theta, phi):
                //   dp/dphi   = (-p_y, p_x, 0),
                //   dp/dtheta = r' y + r dy/dtheta = r (h_z cos(phi), h_z sin(phi), -rho)
                // (with r' = -alpha sin(theta) r^2 and h_z = r (cos(theta) - alpha)
                // on the surface; cos(phi) = 1, sin(phi) = 0 at the poles)
                dr::mask_t<Value> pole = rho == Value(0);
                Value inv_rho = dr::select(pole, Value(0), dr::rcp(rho));
                Value cos_p = dr::select(pole, Value(1), p_u.x() * inv_rho),
                      sin_p = dr::select(pole, Value(0), p_u.y() * inv_rho);
                Value3 dp_dphi(-p_u.y(), p_u.x(), Value(0)),
                       dp_dtheta = Value3(h.z() * cos_p, h.z() * sin_p, -rho) * r;
                si.dp_du = Vector3f(U2W.vector(dp_dphi)) * dr::TwoPi<Float>;
                si.dp_dv = Vector3f(U2W.vector(dp_dtheta)) * Float(dtheta);

                if (need_dn_duv) {
                    // n = (y - alpha e_z) / N with |h| = r N: dn/dphi = (-p_y, p_x, 0) / |h|,
                    // and dn/dtheta = (dy/dtheta - n dN/dtheta) / N
                    //   = (1 - alpha cos(theta)) / N^3 ((cos(theta) - alpha) cos(phi),
                    //                                  (cos(theta) - alpha) sin(phi), -sin(theta))
                    //   = dp/dtheta / |h|^3      (1 - alpha cos(theta) = 1 / r)
                    Value3 dn_dphi = dp_dphi * inv_h,
                           dn_dtheta = dp_dtheta * (inv_h * inv_h * inv_h);
                    Float sign = m_flip_normals ? -1.f : 1.f;
                    si.dn_du = Vector3f(U2W.vector(dn_dphi)) * (inv_scale * dr::TwoPi<Float> * sign);
                    si.dn_dv = Vector3f(U2W.vector(dn_dtheta)) * (inv_scale * Float(dtheta) * sign);
                }
            }
        }

        if (m_flip_normals)
            n = -n;
        si.n = n;
        si.sh_frame.n = n;
        si.prim_index = pi.prim_index;
        si.shape = this;
        si.instance = nullptr;
        return si;
    }

    bool parameters_grad_enabled() const override { return false; }

    //! @}
    // =============================================================

    std::string to_string() const override {
        std::ostringstream oss;
        oss << Conic::ClassName << "[" << std::endl
            << "  to_world = " << string::indent(m_to_world, 13) << "," << std::endl
            << "  eccentricity = " << m_mirror.alpha << "," << std::endl
            << "  semi_latus_rectum = " << m_mirror.ell << "," << std::endl
            << "  theta_min = " << m_mirror.theta_min * 180.0 / M_PI << "," << std::endl
            << "  theta_max = " << m_mirror.theta_max * 180.0 / M_PI << "," << std::endl
            << "  surface_area = " << m_mirror.surface_area() << "," << std::endl
            << "  " << string::indent(get_children_string()) << std::endl
            << "]";
        return oss.str();
    }

    // MI_DECLARE_CLASS(Name), with the name taken from the policy
    static constexpr const char *ClassName = Conic::ClassName;
    virtual std::string_view class_name() const override { return ClassName; }

private:
    /// The world -> unit and unit -> world maps as the code of `Value` (ValueT)
    /// applies them: the mirror's own (double) for scalars and Embree's
    /// packets, their opaque copies (set_pose_jit) in a JIT variant's traced
    /// code.
    template <typename Value> const auto &world_to_unit() const {
        return pose_map<Value>(m_w2u_jit, m_mirror.world_to_unit);
    }
    template <typename Value> const auto &unit_to_world() const {
        return pose_map<Value>(m_u2w_jit, m_mirror.unit_to_world);
    }
    template <typename Value>
    static const auto &pose_map(const raycga::Affine<ValueT<Float>> &jit,
                                const raycga::Affine3d &own) {
        if constexpr (dr::is_jit_v<Value>) {
            static_assert(std::is_same_v<Value, ValueT<Float>>);
            return jit;
        } else
            return own;
    }
    /// 1 / (scale ell): unit-space normals and their derivatives -> world
    Float inv_scale_world() const {
        if constexpr (dr::is_jit_v<Float>)
            return m_inv_scale_jit;
        else
            return Float(1.0 / (m_mirror.scale * m_mirror.ell));
    }

    /// Copies the mirror's pose-dependent maps into m_w2u_jit, m_u2w_jit and
    /// m_inv_scale_jit (JIT variants); called wherever they change.
    void set_pose_jit() {
        if constexpr (dr::is_jit_v<Float>) {
            m_w2u_jit = raycga::opaque_affine<ValueT<Float>>(m_mirror.world_to_unit);
            m_u2w_jit = raycga::opaque_affine<ValueT<Float>>(m_mirror.unit_to_world);
            m_inv_scale_jit = dr::opaque<Float>(1.0 / (m_mirror.scale * m_mirror.ell));
        }
    }

    raycga::ConicMirror m_mirror;
    /// The mirror's world_to_unit, unit_to_world and 1 / (scale ell) for the
    /// traced code of a JIT variant, as opaque variables (raycga::opaque_affine)
    /// in the precision of ValueT: so that a new pose (to_world) reuses the
    /// kernels compute_surface_interaction (and a traced
    /// ray_intersect_preliminary) went into instead of compiling new ones with
    /// the new entries as literals.  Unused in scalar variants.
    raycga::Affine<ValueT<Float>> m_w2u_jit{}, m_u2w_jit{};
    Float m_inv_scale_jit;
    /// to_world as last accepted (put back on a refused change)
    ScalarTransform4f m_to_world_committed;
    bool m_flip_normals;
};

NAMESPACE_END(mitsuba)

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
 * unit sphere, taken along the ray's own parameter (conic.h:
 * intersect_conic), exact for axial rays and accurate for far ones; si.p is
 * the ray's point moved onto the surface along the normal (project_to_conic);
 * its direction from the focus is the sphere point that the normal, uv and
 * derivatives are computed from.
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
        double alpha = raycga::ConicMirror::read_eccentricity(PluginName, props,
                                                              Conic::eccentricity_range());
        m_mirror.read(PluginName, props, alpha,
                      raycga::ConicMirror::default_theta_min_deg(alpha), 180.0);
        if (m_emitter)
            Throw("%s: cannot be an area emitter: position sampling is not implemented",
                  PluginName);
        update();
        initialize();
    }

    void update() {
        m_mirror.set_to_world(PluginName, m_to_world.scalar().matrix);
        mark_dirty();
    }

    void traverse(TraversalCallback *cb) override {
        Base::traverse(cb);
        cb->put("to_world", m_to_world, ParamFlags::NonDifferentiable);
        m_mirror.traverse(cb);
    }

    void parameters_changed(const std::vector<std::string> &keys) override {
        if (keys.empty() || string::contains(keys, "to_world")) {
            if constexpr (dr::is_llvm_v<Float>)
                dr::sync_thread();
            m_to_world = m_to_world.value().update();
            update();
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
        Value3 o = m_mirror.world_to_unit.point(Value3(ray.o)),
               d = m_mirror.world_to_unit.vector(Value3(ray.d));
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

        const auto &U2W = m_mirror.unit_to_world;
        const auto &W2U = m_mirror.world_to_unit;
        Float alpha = Float(m_mirror.alpha);

        SurfaceInteraction3f si = dr::zeros<SurfaceInteraction3f>();

        // The hit point on the ray, moved onto the surface along its normal
        // (conic.h: project_to_conic).  Its direction from the focus is its
        // sphere point y (C_alpha keeps directions).  Mapping y back with
        // c_alpha would be exactly on the surface too, but loses
        // 1/(1 - alpha y_z) ulps along it far from the focus.
        Vector3f o = W2U.point(Vector3f(ray.o)), d = W2U.vector(Vector3f(ray.d));
        Float t_hit = dr::select(active, pi.t, 0.f);
        Vector3f p_u = raycga::project_to_conic(dr::fmadd(d, t_hit, o), alpha);
        Vector3f y = dr::normalize(p_u);
        si.p = Point3f(U2W.point(p_u));
        si.t = dr::select(active, pi.t, dr::Infinity<Float>);

        Vector3f n_u = raycga::conic_normal(y, alpha);
        Float inv_scale = Float(1.0 / (m_mirror.scale * m_mirror.ell));
        Vector3f n = U2W.vector(n_u) * inv_scale;   // rotation only

        if (likely(need_uv)) {
            Float rho = dr::sqrt(dr::fmadd(y.x(), y.x(), y.y() * y.y())),
                  cos_t = y.z(),
                  theta = dr::atan2(rho, cos_t),
                  phi = dr::atan2(y.y(), y.x());
            dr::masked(phi, phi < 0.f) += dr::TwoPi<Float>;
            Float dtheta = Float(m_mirror.theta_max - m_mirror.theta_min);
            si.uv = Point2f(phi * dr::InvTwoPi<Float>,
                            (theta - Float(m_mirror.theta_min)) / dtheta);

            if (likely(need_dp_duv)) {
                Mask pole = rho == 0.f;
                Float cos_p = dr::select(pole, 1.f, y.x() / rho),
                      sin_p = dr::select(pole, 0.f, y.y() / rho);
                auto [r, dr_dt] = raycga::polar_radius(cos_t, rho, alpha);
                Vector3f dy_dphi(-y.y(), y.x(), 0.f),
                         dy_dtheta(cos_t * cos_p, cos_t * sin_p, -rho);
                Vector3f dp_dphi = dy_dphi * r,
                         dp_dtheta = dr::fmadd(y, dr_dt, dy_dtheta * r);
                si.dp_du = U2W.vector(dp_dphi) * dr::TwoPi<Float>;
                si.dp_dv = U2W.vector(dp_dtheta) * dtheta;

                if (need_dn_duv) {
                    // n = (y - alpha e_z)/N with N^2 = 1 - 2 alpha cos(theta) + alpha^2
                    Float inv_N = dr::rsqrt(dr::squared_norm(Vector3f(y.x(), y.y(), y.z() - alpha))),
                          dN_dt = alpha * rho * inv_N;
                    Vector3f dn_dphi = dy_dphi * inv_N,
                             dn_dtheta = (dy_dtheta - n_u * dN_dt) * inv_N;
                    Float sign = m_flip_normals ? -1.f : 1.f;
                    si.dn_du = U2W.vector(dn_dphi) * (inv_scale * dr::TwoPi<Float> * sign);
                    si.dn_dv = U2W.vector(dn_dtheta) * (inv_scale * dtheta * sign);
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
    raycga::ConicMirror m_mirror;
    bool m_flip_normals;
};

NAMESPACE_END(mitsuba)

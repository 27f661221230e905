#include <mitsuba/core/fwd.h>
#include <mitsuba/core/properties.h>
#include <mitsuba/core/transform.h>
#include <mitsuba/render/fwd.h>
#include <mitsuba/render/film.h>
#include <mitsuba/render/interaction.h>
#include <mitsuba/render/sensor.h>

#include "conic_mirror.h"

NAMESPACE_BEGIN(mitsuba)

/**!

.. _sensor-catadioptric:

Catadioptric camera (:monosp:`catadioptric`)
---------------------------------------------

.. pluginparameters::

 * - eccentricity
   - |float|
   - Eccentricity alpha >= 0 of the conic mirror: 0 a sphere, (0, 1) a
     spheroid (ellipsoidal mirror), 1 a paraboloid, > 1 a hyperboloid (the
     sheet around the focus), exactly as for the `spheroid`, `paraboloid` and
     `hyperboloid` shapes. (Default: 1)
 * - semi_latus_rectum, theta_min, theta_max
   - |float|
   - The mirror, exactly as for the shapes: the surface
     r(theta) = l / (1 - alpha cos theta) about the focus at the local origin,
     axis +z, restricted to polar angles theta_min <= theta <= theta_max
     (degrees, measured from +z at the focus).  (Defaults: l = 1,
     theta_max = 180, theta_min = ConicMirror::default_theta_min_deg(alpha):
     45 for alpha <= 1, a quarter of the way from the asymptotes acos(1/alpha)
     to 180 for the hyperboloid, 90 for alpha = 2.)
 * - camera
   - |string|
   - "orthographic" or "perspective". (Default: "orthographic" for alpha = 1,
     the para-catadioptric camera; "perspective" otherwise)
 * - width
   - |float|
   - Orthographic camera only: width of its image, in the mirror's local units
     (Default: the diameter of the mirror's widest circle, so that the mirror
     just fills the image's width).
 * - camera_position
   - |point|
   - Perspective camera only: the pinhole, in the mirror's local frame and
     units (before `to_world`).  (Default: the conic's second focus,
     (0, 0, +2 alpha l / (1 - alpha^2)) for the spheroid and
     (0, 0, -2 alpha l / (alpha^2 - 1)) for the hyperboloid, which makes the
     rig central.  Required for alpha = 0, where both foci are the centre, and
     for alpha = 1, whose second focus is at infinity.)
 * - fov
   - |float|
   - Perspective camera only: full horizontal field of view, in degrees,
     0 < fov < 180.  (Default: the mirror just fills the image's width as
     seen from the camera: tan(fov/2) is the largest (rho + |c_x|) / depth over
     the mirror, rho the distance of a mirror circle from the axis, depth its
     distance in front of the camera along the viewing direction, c_x the
     camera's lateral offset; for a camera on the axis this is the rim at
     theta_min in the usual rigs.)
 * - to_world
   - |transform|
   - Rigid motion and uniform scale from the mirror's local frame to world
     space, as for the shapes; the camera moves with it (Default: none).
 * - film, sampler
   - |film|, |sampler|
   - As for every sensor.

A sensor that is a camera and a mirror in one: a camera looks along the
mirror's axis at the mirror, and the sensor emits the rays that leave the
mirror after one reflection.  The mirror is analytic and the reflection is done
here, with the conic transform of `conic.h` (the one the mirror shapes use),
and the reflected ray starts exactly on the mirror.  A mirror *shape* lit by a
camera in the scene is only as exact as Mitsuba's ray-spawn offset (about 1500
float epsilons of the scene's size along the normal) allows, which biases every
reflected ray and grows at small scene scales.  Use this sensor for ground
truth at any scene scale, and the shapes for physically complete scenes (the
mirror casts shadows and appears in other reflections).  The mirror and the
camera are not part of the scene: add the mirror shape as well if it must be.

Cameras.  The *orthographic* camera looks along local +z from below the mirror
at its convex side (image column u grows with local +x, row v with local +y;
pixel (0, 0)'s top-left corner is at local (x, y) = (-width/2, -width H/(2 W))).
The *perspective* camera is a pinhole at `camera_position` with square pixels
and its principal point at the image centre, focal length
f = (W / 2) / tan(fov / 2) pixels, looking along the axis towards the focus's
plane z = 0: along +z when camera_position is below it (the hyperboloid, whose
second focus is below the mirror; camera frame x_cam = +x, y_cam = +y,
z_cam = +z) and along -z when it is above (the spheroid, whose second focus is
above the focus; camera frame x_cam = +x, y_cam = -y, z_cam = -z).  Pixel
coordinates (u, v) in [0, W] x [0, H] (pixel centres at i + 0.5) see the camera
direction (x_cam, y_cam, z_cam) = ((u - W/2) / f, (v - H/2) / f, 1), so u grows
with local +x in both cases and v with +y (camera below) or -y (above).

The mirror is seen from the side the camera is on: from outside (the convex
side) when |c| > l + alpha c_z for the camera position c, from inside (the
concave side: the ellipsoidal rig) otherwise.  Camera rays that miss the
mirror, and rays that reach it from the other side (through the mirror's hole
at theta_min or theta_max), carry zero weight (black pixels); for a camera
inside, so do rays that would meet the mirror again after the reflection.  The
mirror is a perfect reflector (weight 1): put reflectance in the scene if
needed.

Central rigs (a single effective viewpoint, the focus at the local origin:
every emitted ray lies on a line through it): the orthographic camera with the
paraboloid, and the perspective camera at the second focus of the hyperboloid
or the spheroid.  Everything else is a non-central rig and renders just as
correctly: a camera displaced from the focus, a spherical mirror (alpha = 0)
with a perspective camera, an orthographic camera with alpha != 1.  The
ellipsoidal rig sees, through the focus, the directions opposite to its
mirror points; with theta_min >= 90 no reflected ray meets the mirror again.

The orthographic camera with alpha = 1 is computed in the variant's precision;
every other rig is computed in double precision (hit, one Newton step on the
implicit quadric for the far hits, normal, reflection) and rounded to the
variant's precision at the end.  In both, the hit is the camera ray's point
(conic.h: intersect_conic) moved onto the surface (project_to_conic) and the
normal the implicit form's gradient there
(ConicPatch::sheet_normal), with the conic's coefficients derived in double
(ConicPatch): no step maps a sphere point back through c_alpha, which loses
1/(1 - alpha y_z) ulps far from the focus.

Parameters for `mi.traverse()`, as the doubles the sensor computes with:
`eccentricity`, `semi_latus_rectum`, `theta_min`, `theta_max` (degrees),
`width` (orthographic camera) or `fov` (degrees) and `camera_position` (local
point, `ScalarPoint3d`) (perspective camera), and `to_world`: all writable;
`params.update()` re-derives the rig with the checks above.  A camera
parameter that was not given (the default `width`, `camera_position` at the
second focus, `fov` filling the image) and `theta_min` follow the mirror's
parameters as their defaults do (as in a scene loaded afresh with the new
values) until they are written.  `perspective` (bool, the camera kind) is
read-only: the camera kind is fixed when the sensor is loaded.  A refused
value raises an error naming the parameter and the value and leaves the
sensor as it was.

.. code-block:: xml

    <!-- para-catadioptric: orthographic camera + paraboloid (central) -->
    <sensor type="catadioptric">
        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="45"/>
        <film type="hdrfilm">
            <integer name="width" value="1024"/>
            <integer name="height" value="1024"/>
        </film>
    </sensor>

.. code-block:: xml

    <!-- hyper-catadioptric: perspective camera at the second focus
         (0, 0, -2 alpha l / (alpha^2 - 1)) = (0, 0, -1) of the hyperboloid
         (central) -->
    <sensor type="catadioptric">
        <float name="eccentricity" value="1.5"/>
        <float name="semi_latus_rectum" value="0.416666666666667"/>
        <float name="theta_min" value="60"/>
        <film type="hdrfilm">
            <integer name="width" value="1024"/>
            <integer name="height" value="1024"/>
        </film>
    </sensor>

.. code-block:: xml

    <!-- ellipsoidal: perspective camera at the second focus
         (0, 0, 2 alpha l / (1 - alpha^2)) = (0, 0, 1) of the spheroid, looking
         down (-z) into the bowl (central) -->
    <sensor type="catadioptric">
        <float name="eccentricity" value="0.5"/>
        <float name="semi_latus_rectum" value="0.75"/>
        <float name="theta_min" value="90"/>
        <film type="hdrfilm">
            <integer name="width" value="1024"/>
            <integer name="height" value="1024"/>
        </film>
    </sensor>

.. code-block:: xml

    <!-- non-central: the hyper-catadioptric camera displaced from the focus -->
    <sensor type="catadioptric">
        <float name="eccentricity" value="1.5"/>
        <float name="semi_latus_rectum" value="0.416666666666667"/>
        <float name="theta_min" value="60"/>
        <point name="camera_position" x="0.05" y="0" z="-1.1"/>
        <float name="fov" value="80"/>
        <film type="hdrfilm"> ... </film>
    </sensor>

.. code-block:: xml

    <!-- non-central: a spherical mirror of radius 1 seen from 4 below its centre -->
    <sensor type="catadioptric">
        <float name="eccentricity" value="0"/>
        <float name="theta_min" value="100"/>
        <point name="camera_position" x="0" y="0" z="-4"/>
        <film type="hdrfilm"> ... </film>
    </sensor>
 */

template <typename Float, typename Spectrum>
class CatadioptricCamera final : public Sensor<Float, Spectrum> {
public:
    MI_IMPORT_BASE(Sensor, m_to_world, m_film, m_needs_sample_3, sample_wavelengths)
    MI_IMPORT_TYPES()

    static constexpr const char *PluginName = "catadioptric";

    /// The type of the rigs computed in double precision (no derivatives).
    using Double = dr::float64_array_t<dr::detached_t<Float>>;
    using Double3 = Vector<Double, 3>;
    using DMask = dr::mask_t<Double>;

    CatadioptricCamera(const Properties &props) : Base(props) {
        m_mirror.read(PluginName, props, { 0.0, std::numeric_limits<double>::infinity(),
                                           true, false, 1.0, nullptr });
        std::string camera = props.get<std::string>(
            "camera", m_mirror.alpha == 1.0 ? "orthographic" : "perspective");
        if (camera == "orthographic")
            m_perspective = false;
        else if (camera == "perspective")
            m_perspective = true;
        else
            Throw("%s: 'camera' must be \"orthographic\" or \"perspective\" (got \"%s\")",
                  PluginName, camera);

        if (!m_perspective) {
            for (const char *p : { "fov", "camera_position" })
                if (props.has_property(p))
                    Throw("%s: '%s' applies to camera = \"perspective\" only (the "
                          "orthographic camera takes 'width')", PluginName, p);
            m_camera.width_given = props.has_property("width");
            if (m_camera.width_given)
                m_camera.width = props.get<double>("width");
        } else {
            if (props.has_property("width"))
                Throw("%s: 'width' applies to camera = \"orthographic\" only (the "
                      "perspective camera takes 'fov')", PluginName);
            m_camera.position_given = props.has_property("camera_position");
            if (m_camera.position_given) {
                dr::Array<double, 3> c = props.get<dr::Array<double, 3>>("camera_position");
                m_camera.position = ScalarPoint3d(c[0], c[1], c[2]);
            }
            m_camera.fov_given = props.has_property("fov");
            if (m_camera.fov_given)
                m_camera.fov = props.get<double>("fov");
        }
        m_needs_sample_3 = false;
        setup_camera();
        m_mirror.set_to_world(PluginName, m_to_world.scalar().matrix);
        set_pose_jit();
        m_committed = m_camera;
        m_to_world_committed = m_to_world.scalar();
    }

    /// Exposes the mirror's parameters, the camera's (`width`; `fov`,
    /// `camera_position`) and `to_world`, all writable (parameters_changed),
    /// as the doubles the sensor computes with; `perspective` (the camera
    /// kind, which decides which camera parameters there are) read-only.
    void traverse(TraversalCallback *cb) override {
        Base::traverse(cb);
        auto f = ParamFlags::NonDifferentiable;
        cb->put("to_world", m_to_world, f);
        m_mirror.traverse(cb);
        cb->put("perspective", m_perspective, f | ParamFlags::ReadOnly);
        if (m_perspective) {
            cb->put("fov", m_camera.fov, f);
            cb->put("camera_position", m_camera.position, f);
        } else {
            cb->put("width", m_camera.width, f);
        }
    }

    /**
     * Re-derives the rig from its written parameters, with the constructor's
     * checks: the mirror (ConicMirror::update), the camera (setup_camera) and
     * the transforms.  A camera parameter that was not given (`width`,
     * `camera_position`, `fov`) is re-derived from the mirror as the
     * constructor derives it, until it is written.  On a refused value the
     * sensor is left as it was (the written values put back) and the error,
     * naming the parameter and the value, is rethrown.
     */
    void parameters_changed(const std::vector<std::string> &keys) override {
        auto named = [&](const char *k) { return string::contains(keys, k); };
        // written (a new value, or named): given from now on
        bool width = m_camera.width != m_committed.width || named("width"),
             fov = m_camera.fov != m_committed.fov || named("fov"),
             position = dr::any(m_camera.position != m_committed.position) ||
                        named("camera_position");
        if (!(keys.empty() || width || fov || position || named("to_world") || named("film") ||
              m_mirror.changed(keys))) {
            Base::parameters_changed(keys);
            return;
        }
        // LLVM backend: don't overwrite local state until currently running
        // kernels finish
        if constexpr (dr::is_llvm_v<Float>)
            dr::sync_thread();
        raycga::ConicMirror old_mirror = m_mirror.committed();
        try {
            Base::parameters_changed(keys);          // to_world, the film's size
            m_camera.width_given |= width;
            m_camera.fov_given |= fov;
            m_camera.position_given |= position;
            m_mirror.update(PluginName, keys, m_to_world.scalar().matrix);
            setup_camera();
        } catch (...) {
            m_mirror = old_mirror;
            m_camera = m_committed;
            m_to_world = m_to_world_committed;
            setup_camera();                          // as it was: it passed before
            set_pose_jit();
            throw;
        }
        set_pose_jit();
        m_committed = m_camera;
        m_to_world_committed = m_to_world.scalar();
    }

    std::pair<Ray3f, Spectrum> sample_ray(Float time, Float wavelength_sample,
                                          const Point2f &position_sample,
                                          const Point2f & /*aperture_sample*/,
                                          Mask active) const override {
        MI_MASKED_FUNCTION(ProfilerPhase::EndpointSampleRay, active);
        auto [wavelengths, wav_weight] =
            sample_wavelengths(dr::zeros<SurfaceInteraction3f>(), wavelength_sample, active);

        ScalarVector2f film_size(m_film->size()), crop_size(m_film->crop_size()),
                       crop_offset(m_film->crop_offset());
        Ray3f ray;
        ray.time = time;
        ray.wavelengths = wavelengths;
        ray.maxt = dr::Infinity<Float>;

        // Film position -> [0, 1]^2 of the film, in double precision
        Double sx = (Double(dr::detach<false>(position_sample.x())) * (double) crop_size.x() +
                     (double) crop_offset.x()) / (double) film_size.x(),
               sy = (Double(dr::detach<false>(position_sample.y())) * (double) crop_size.y() +
                     (double) crop_offset.y()) / (double) film_size.y();
        double aspect = (double) film_size.y() / (double) film_size.x();

        if (!m_perspective && m_mirror.alpha == 1.0) {
            // The para-catadioptric camera, in the variant's precision, from
            // the point of the orthographic image plane (unit space) rounded
            // once from double: (px - 1/2) w in float32 would carry an error of
            // a roundoff of the image's width w, however near the centre.
            double w = m_camera.width / m_mirror.ell, h = w * aspect;
            Vector3f o(to_float((sx - 0.5) * w), to_float((sy - 0.5) * h),
                       (ScalarFloat) m_z_start),
                     d(0.f, 0.f, 1.f);

            // The hit on the axial ray and its normal from the implicit form
            // (conic.h: ConicPatch::sheet_normal; for the paraboloid h = (p_x, p_y, -1)):
            // not through the sphere point, whose map back c_alpha(y) =
            // y / (1 - y_z) loses 1/(1 - y_z) ulps far from the focus (a small
            // theta_min).
            raycga::ConicPatch<Float> patch = m_mirror.patch<Float>();
            auto hit = raycga::intersect_conic</*SpherePoint=*/false>(
                o, d, patch, Float(dr::Infinity<ScalarFloat>), active);
            Vector3f p = raycga::project_to_conic(
                dr::fmadd(d, dr::select(hit.valid, hit.t, 0.f), o), patch);
            Vector3f n = dr::normalize(patch.sheet_normal(p, dr::norm(p))),
                     r = raycga::reflect(d, n);

            const auto &U2W = unit_to_world<Float>();
            ray.o = Point3f(U2W.point(dr::select(hit.valid, p, o)));
            ray.d = dr::normalize(U2W.vector(dr::select(hit.valid, r, d)));
            return { ray, dr::select(hit.valid, wav_weight, dr::zeros<Spectrum>()) };
        }

        // Every other rig, in double precision.
        Double3 o, d;
        if (m_perspective) {
            // pinhole: camera direction ((u - W/2)/f, (v - H/2)/f, 1) in the camera frame
            Double xc = (2.0 * sx - 1.0) * m_tan_half,
                   yc = (2.0 * sy - 1.0) * (m_tan_half * aspect);
            o = Double3(m_cam_unit[0], m_cam_unit[1], m_cam_unit[2]);
            d = Double3(xc, yc * m_look, Double(m_look));
        } else {
            double w = m_camera.width / m_mirror.ell, h = w * aspect;
            o = Double3((sx - 0.5) * w, (sy - 0.5) * h, Double(m_z_start));
            d = Double3(0.0, 0.0, 1.0);
        }
        d = dr::normalize(d);

        Double alpha(m_mirror.alpha);
        raycga::ConicPatch<Double> patch = m_mirror.patch<Double>();
        DMask act = DMask(dr::detach<false>(active));
        Double inf(dr::Infinity<double>);
        auto hit = raycga::intersect_conic</*SpherePoint=*/false>(o, d, patch, inf, act);
        Double t = raycga::refine_conic_hit(o, d, patch, dr::select(hit.valid, hit.t, Double(0.0)), inf);
        Double3 p = raycga::project_to_conic(dr::fmadd(d, t, o), patch);
        Double3 y = dr::normalize(p);
        // outward: away from the focus; from the implicit form's gradient (conic.h)
        Double3 n = dr::normalize(patch.sheet_normal(p, dr::norm(p)));
        // from the camera's side only: outside the ray runs against n, inside along it
        DMask valid = hit.valid && (dr::dot(d, n) * m_side < 0.0);
        Double3 r = raycga::reflect(d, n);
        if (m_side < 0.0)
            valid &= !meets_again(p, y, r, alpha, patch);

        const auto &U2W = unit_to_world<Double>();
        Double3 o_w = U2W.point(dr::select(valid, p, o)),
                d_w = dr::normalize(U2W.vector(dr::select(valid, r, d)));
        ray.o = Point3f(to_float(o_w.x()), to_float(o_w.y()), to_float(o_w.z()));
        ray.d = Vector3f(to_float(d_w.x()), to_float(d_w.y()), to_float(d_w.z()));
        Mask valid_f = Mask(valid);
        return { ray, dr::select(valid_f, wav_weight, dr::zeros<Spectrum>()) };
    }

    ScalarBoundingBox3f bbox() const override {
        ScalarBoundingBox3f b = m_mirror.template world_bbox<ScalarBoundingBox3f>();
        if (m_perspective) {
            const auto &U2W = m_mirror.unit_to_world;
            dr::Array<double, 3> c(m_cam_unit[0], m_cam_unit[1], m_cam_unit[2]);
            dr::Array<double, 3> cw = U2W.point(c);
            b.expand(ScalarPoint3f((ScalarFloat) cw[0], (ScalarFloat) cw[1], (ScalarFloat) cw[2]));
        }
        return b;
    }

    std::string to_string() const override {
        std::ostringstream oss;
        oss << "CatadioptricCamera[" << std::endl
            << "  eccentricity = " << m_mirror.alpha << "," << std::endl
            << "  semi_latus_rectum = " << m_mirror.ell << "," << std::endl
            << "  theta_min = " << m_mirror.theta_min * 180.0 / M_PI << "," << std::endl
            << "  theta_max = " << m_mirror.theta_max * 180.0 / M_PI << "," << std::endl
            << "  camera = " << (m_perspective ? "perspective" : "orthographic") << "," << std::endl;
        if (m_perspective)
            oss << "  camera_position = [" << m_camera.position[0] << ", "
                << m_camera.position[1] << ", " << m_camera.position[2] << "],"
                << std::endl
                << "  fov = " << m_camera.fov << "," << std::endl;
        else
            oss << "  width = " << m_camera.width << "," << std::endl;
        oss << "  film = " << string::indent(m_film) << "," << std::endl
            << "  to_world = " << string::indent(m_to_world) << std::endl
            << "]";
        return oss.str();
    }

    MI_DECLARE_CLASS(CatadioptricCamera)

private:
    static Float to_float(const Double &x) { return Float(dr::float32_array_t<Double>(x)); }

    /// The unit -> world map as sample_ray applies it to vectors of `Value`
    /// (Float or Double): the mirror's own in scalar variants, its opaque
    /// copy (m_u2w_float, m_u2w_double) in JIT ones.
    template <typename Value> const auto &unit_to_world() const {
        if constexpr (!dr::is_jit_v<Value>)
            return m_mirror.unit_to_world;
        else if constexpr (std::is_same_v<Value, Double>)
            return m_u2w_double;
        else
            return m_u2w_float;
    }

    /// Copies m_mirror.unit_to_world into m_u2w_float and m_u2w_double (JIT
    /// variants); called wherever unit_to_world changes.
    void set_pose_jit() {
        if constexpr (dr::is_jit_v<Float>) {
            m_u2w_float = raycga::opaque_affine<Float>(m_mirror.unit_to_world);
            m_u2w_double = raycga::opaque_affine<Double>(m_mirror.unit_to_world);
        }
    }

    /**
     * Whether the ray p + t r, p on the conic with sphere point y, meets the
     * mirror patch again at some t > 0 (only possible for a camera inside: the
     * region inside the focus's sheet is convex, so a ray reflected to the
     * outside never comes back).  The line meets the whole conic in p and one
     * other point, the sphere point farther from y.
     */
    template <typename Value, typename Vector3>
    static dr::mask_t<Value> meets_again(const Vector3 &p, const Vector3 &y, const Vector3 &r,
                                         const Value &alpha,
                                         const raycga::ConicPatch<Value> &patch) {
        auto [exists, y_p, y_m] = raycga::sphere_meets(p, r, alpha);
        dr::mask_t<Value> plus_far = dr::squared_norm(y_p - y) > dr::squared_norm(y_m - y);
        Vector3 yo = dr::select(plus_far, y_p, y_m);
        Value q = dr::fnmadd(alpha, yo.z(), Value(1));
        Vector3 other = raycga::sphere_to_conic(yo, alpha);
        Value t = raycga::ray_param(p, r, other);
        return exists && (yo.z() >= patch.cos_min) && (yo.z() <= patch.cos_max) &&
               (q > Value(0)) && dr::isfinite(t) &&
               (t > Value(1e-9) * (dr::norm(p) + Value(1)));
    }

    /// Signed distance-like test of a unit-space point from the conic's
    /// sheet around the focus: < 0 inside (the focus's side), > 0 outside.
    double side_of(const double c[3]) const {
        return std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) - (1.0 + m_mirror.alpha * c[2]);
    }

    /// A point of the mirror in unit space from (theta, phi).
    void mirror_point(double theta, double phi, double p[3]) const {
        double r = m_mirror.polar_r(theta);
        p[0] = r * std::sin(theta) * std::cos(phi);
        p[1] = r * std::sin(theta) * std::sin(phi);
        p[2] = r * std::cos(theta);
    }

    /// Largest (rho + |c_x|) / depth over the patch (the default fov's tangent);
    /// NaN if a part of the patch is not in front of the camera.
    double default_tan_half() const {
        const double t0 = m_mirror.theta_min, t1 = m_mirror.theta_max;
        const double cx = std::abs(m_cam_unit[0]), cz = m_cam_unit[2];
        bool behind = false;
        auto f = [&](double t) {
            double r = m_mirror.polar_r(t);
            double depth = m_look * (r * std::cos(t) - cz);
            if (!(depth > 0.0))
                behind = true;
            return (r * std::sin(t) + cx) / depth;
        };
        const int n = 4096;
        double best = -1.0;
        int best_i = 0;
        for (int i = 0; i <= n; ++i) {
            double v = f(t0 + (t1 - t0) * i / n);
            if (v > best) { best = v; best_i = i; }
        }
        if (behind)
            return std::numeric_limits<double>::quiet_NaN();
        // golden-section search in the bracket around the best sample
        double lo = t0 + (t1 - t0) * std::max(best_i - 1, 0) / n,
               hi = t0 + (t1 - t0) * std::min(best_i + 1, n) / n;
        const double g = 0.5 * (std::sqrt(5.0) - 1.0);
        double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = f(x1), f2 = f(x2);
        for (int it = 0; it < 100 && hi - lo > 1e-15; ++it) {
            if (f1 < f2) { lo = x1; x1 = x2; f1 = f2; x2 = lo + g * (hi - lo); f2 = f(x2); }
            else         { hi = x2; x2 = x1; f2 = f1; x1 = hi - g * (hi - lo); f1 = f(x1); }
        }
        return std::max({ best, f1, f2, f(t0), f(t1) });
    }

    /**
     * Derives the camera from its parameters (m_camera) and the mirror, with
     * the checks: the start of the orthographic rays and its default
     * `width`, or the perspective camera (setup_perspective).  Throws naming
     * the parameter on a bad value (the caller restores the sensor).
     */
    void setup_camera() {
        double rho, z0, z1;
        m_mirror.unit_extent(rho, z0, z1);
        m_z_start = z0 - 1.0;
        m_side = 1.0;
        if (m_perspective) {
            setup_perspective();
            return;
        }
        if (!m_camera.width_given)
            m_camera.width = 2.0 * rho * m_mirror.ell;
        if (!(std::isfinite(m_camera.width) && m_camera.width > 0.0))
            Throw("%s: 'width' must be a finite number > 0 (got %g)", PluginName,
                  m_camera.width);
    }

    void setup_perspective() {
        const double alpha = m_mirror.alpha, ell = m_mirror.ell;
        dr::Array<double, 3> c_local;
        if (m_camera.position_given) {
            c_local = dr::Array<double, 3>(m_camera.position[0], m_camera.position[1],
                                           m_camera.position[2]);
        } else if (alpha == 0.0 || alpha == 1.0) {
            Throw("%s: a perspective camera with eccentricity %g needs 'camera_position' (%s)",
                  PluginName, alpha,
                  alpha == 0.0 ? "the sphere's two foci are its centre"
                               : "the paraboloid's second focus is at infinity: the central "
                                 "para-catadioptric rig is camera = \"orthographic\"");
        } else {
            double f2 = 2.0 * alpha * ell / std::abs(1.0 - alpha * alpha);
            c_local = dr::Array<double, 3>(0.0, 0.0, alpha < 1.0 ? f2 : -f2);
        }
        for (int i = 0; i < 3; ++i) {
            if (!std::isfinite(c_local[i]))
                Throw("%s: 'camera_position' must be a finite point (got [%g, %g, %g])",
                      PluginName, c_local[0], c_local[1], c_local[2]);
            m_cam_unit[i] = c_local[i] / ell;
        }
        m_camera.position = ScalarPoint3d(c_local[0], c_local[1], c_local[2]);
        if (m_cam_unit[2] == 0.0)
            Throw("%s: 'camera_position' [%g, %g, %g] is in the focus's plane z = 0: the "
                  "camera looks along the axis towards that plane, so it must be above or "
                  "below it", PluginName, c_local[0], c_local[1], c_local[2]);
        m_look = m_cam_unit[2] < 0.0 ? 1.0 : -1.0;
        double s = side_of(m_cam_unit);
        if (!(std::abs(s) > 1e-9 * (1.0 + std::abs(m_cam_unit[2]))))
            Throw("%s: 'camera_position' [%g, %g, %g] lies on the mirror's conic "
                  "|p| = semi_latus_rectum + eccentricity p_z: it must be off it, on the "
                  "side the mirror is seen from",
                  PluginName, c_local[0], c_local[1], c_local[2]);
        m_side = s > 0.0 ? 1.0 : -1.0;

        ScalarVector2f film_size(m_film->size());
        double aspect = (double) film_size.y() / (double) film_size.x();
        double &fov = m_camera.fov;
        if (m_camera.fov_given) {
            if (!(std::isfinite(fov) && fov > 0.0 && fov < 180.0))
                Throw("%s: 'fov' must be in (0, 180) degrees (got %g)", PluginName, fov);
            m_tan_half = std::tan(0.5 * fov * M_PI / 180.0);
        } else {
            m_tan_half = default_tan_half();
            if (!std::isfinite(m_tan_half) || !(m_tan_half > 0.0))
                Throw("%s: part of the mirror is behind the camera at 'camera_position' "
                      "[%g, %g, %g] (looking along %sz), so no field of view holds all of it: "
                      "give 'fov'", PluginName, c_local[0], c_local[1], c_local[2],
                      m_look > 0.0 ? "+" : "-");
            fov = 2.0 * std::atan(m_tan_half) * 180.0 / M_PI;
            if (!(fov < 180.0 - 1e-6))
                Throw("%s: the mirror seen from 'camera_position' [%g, %g, %g] needs a field "
                      "of view of 180 degrees or more: give 'fov'", PluginName,
                      c_local[0], c_local[1], c_local[2]);
        }

        // Some part of the mirror must be seen, from the camera's side, in the image.
        using D3 = dr::Array<double, 3>;
        raycga::ConicPatch<double> patch = m_mirror.patch<double>();
        D3 o(m_cam_unit[0], m_cam_unit[1], m_cam_unit[2]);
        bool seen = false;
        const int nt = 64, np = 32;
        for (int i = 0; i <= nt && !seen; ++i) {
            double th = m_mirror.theta_min + (m_mirror.theta_max - m_mirror.theta_min) * i / nt;
            for (int j = 0; j < np && !seen; ++j) {
                double pt[3];
                mirror_point(th, 2.0 * M_PI * j / np, pt);
                D3 d = dr::normalize(D3(pt[0], pt[1], pt[2]) - o);
                double zc = m_look * d[2];
                if (!(zc > 0.0) || std::abs(d[0] / zc) > m_tan_half ||
                    std::abs(d[1] / zc) > m_tan_half * aspect)
                    continue;
                auto hit = raycga::intersect_conic(o, d, patch, dr::Infinity<double>, true);
                if (!hit.valid)
                    continue;
                D3 n = raycga::conic_normal(hit.y, alpha);
                seen = dr::dot(d, n) * m_side < 0.0;
            }
        }
        if (!seen)
            Throw("%s: no part of the mirror is seen from 'camera_position' [%g, %g, %g] "
                  "looking along %sz with 'fov' %g degrees (the camera is %s the conic; a "
                  "mirror is seen from the side the camera is on)", PluginName,
                  c_local[0], c_local[1], c_local[2], m_look > 0.0 ? "+" : "-", fov,
                  m_side > 0.0 ? "outside" : "inside");
    }

    /// The camera's parameters as mi.traverse() exposes them (writable), and
    /// whether each was given (a property, or written): if not, setup_camera()
    /// derives it from the mirror, again whenever the mirror changes.
    struct Camera {
        double width = 0.0;         ///< orthographic: image width, local units
        double fov = 0.0;           ///< perspective: full horizontal fov, degrees
        ScalarPoint3d position = ScalarPoint3d(0.0); ///< perspective: pinhole, local
        bool width_given = false, fov_given = false, position_given = false;
    };

    raycga::ConicMirror m_mirror;
    /// m_mirror.unit_to_world for the traced code of a JIT variant, its
    /// entries opaque variables (raycga::opaque_affine): rounded to float32
    /// for the para-catadioptric camera, in double for the other rigs.  So
    /// that a new pose (to_world) reuses the kernel sample_ray was traced into
    /// instead of compiling one with the new entries as literals.
    raycga::Affine<Float> m_u2w_float;
    raycga::Affine<Double> m_u2w_double;
    bool m_perspective = false;
    Camera m_camera;
    Camera m_committed;             ///< m_camera as last accepted
    ScalarTransform4f m_to_world_committed;   ///< to_world as last accepted
    double m_z_start;
    // perspective camera (unit space: local / semi_latus_rectum)
    double m_cam_unit[3] = { 0.0, 0.0, 0.0 };
    double m_look = 1.0;            ///< +1: looks along +z, -1: along -z
    double m_side = 1.0;            ///< +1: camera outside the conic, -1: inside
    double m_tan_half = 0.0;
};

MI_EXPORT_PLUGIN(CatadioptricCamera)
NAMESPACE_END(mitsuba)

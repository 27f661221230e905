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
   - Eccentricity alpha of the conic mirror (Default: 1, a paraboloid: with the
     orthographic camera below it, the para-catadioptric camera with a single
     viewpoint at the focus).
 * - semi_latus_rectum, theta_min, theta_max
   - |float|
   - The mirror, exactly as for the :monosp:`paraboloid` shape (Defaults: 1, 45, 180).
 * - width
   - |float|
   - Width of the orthographic camera's image, in the mirror's local units
     (Default: the diameter of the mirror's rim, so that the mirror just fills
     the image's width).
 * - to_world
   - |transform|
   - Rigid motion and uniform scale from the mirror's local frame to world
     space, as for the shape (Default: none).
 * - film, sampler
   - |film|, |sampler|
   - As for every sensor.

A sensor that is a camera and a mirror in one: an orthographic camera looks
along the mirror's axis (local +z) at its convex side, and the sensor emits the
rays that leave the mirror.  The mirror is analytic and the reflection is done
here, with the conic transform of `conic.h` (the one the `paraboloid` shape
uses), and the reflected ray starts exactly on the mirror.  A mirror *shape*
lit by a camera in the scene is only as exact as Mitsuba's ray-spawn offset
(about 1500 float epsilons of the scene's size along the normal) allows, which
biases every reflected ray and grows at small scene scales.  Use this sensor
for ground truth at any scene scale, and the shape for physically complete
scenes (the mirror casts shadows and appears in other reflections).  The mirror
is not part of the scene: add a `paraboloid` shape as well if it must be.

Image coordinates: column u grows with local +x, row v with local +y; pixel
(0, 0)'s top-left corner is at local (x, y) = (-width/2, -width H/(2 W)).  The
rays that miss the mirror carry zero weight (black pixels).  The mirror is a
perfect reflector (weight 1): put reflectance in the scene if needed.

.. code-block:: xml

    <sensor type="catadioptric">
        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="45"/>
        <film type="hdrfilm">
            <integer name="width" value="1024"/>
            <integer name="height" value="1024"/>
        </film>
    </sensor>
 */

template <typename Float, typename Spectrum>
class CatadioptricCamera final : public Sensor<Float, Spectrum> {
public:
    MI_IMPORT_BASE(Sensor, m_to_world, m_film, m_needs_sample_3, sample_wavelengths)
    MI_IMPORT_TYPES()

    static constexpr const char *PluginName = "catadioptric";

    CatadioptricCamera(const Properties &props) : Base(props) {
        m_mirror.read(PluginName, props, props.get<double>("eccentricity", 1.0), 45.0, 180.0);
        double rho, z0, z1;
        m_mirror.unit_extent(rho, z0, z1);
        m_width = props.get<double>("width", 2.0 * rho * m_mirror.ell);
        if (!(std::isfinite(m_width) && m_width > 0.0))
            Throw("%s: 'width' must be a finite number > 0 (got %g)", PluginName, m_width);
        m_width_f = (float) m_width;
        m_z_start = z0 - 1.0;
        m_needs_sample_3 = false;
        update();
    }

    void update() { m_mirror.set_to_world(PluginName, m_to_world.scalar().matrix); }

    void traverse(TraversalCallback *cb) override {
        Base::traverse(cb);
        cb->put("to_world", m_to_world, ParamFlags::NonDifferentiable);
        m_mirror.traverse(cb);
        cb->put("width", m_width_f, ParamFlags::NonDifferentiable | ParamFlags::ReadOnly);
    }

    void parameters_changed(const std::vector<std::string> &keys) override {
        Base::parameters_changed(keys);
        update();
    }

    std::pair<Ray3f, Spectrum> sample_ray(Float time, Float wavelength_sample,
                                          const Point2f &position_sample,
                                          const Point2f & /*aperture_sample*/,
                                          Mask active) const override {
        MI_MASKED_FUNCTION(ProfilerPhase::EndpointSampleRay, active);
        auto [wavelengths, wav_weight] =
            sample_wavelengths(dr::zeros<SurfaceInteraction3f>(), wavelength_sample, active);

        // Film position -> point of the orthographic image plane, in unit space
        ScalarVector2f film_size(m_film->size()), crop_size(m_film->crop_size()),
                       crop_offset(m_film->crop_offset());
        Point2f px = dr::fmadd(position_sample, crop_size, crop_offset) / film_size;
        ScalarFloat w = (ScalarFloat) (m_width / m_mirror.ell),
                    h = w * film_size.y() / film_size.x();
        Vector3f o((px.x() - .5f) * w, (px.y() - .5f) * h, (ScalarFloat) m_z_start),
                 d(0.f, 0.f, 1.f);

        raycga::ConicPatch<Float> patch{ Float(m_mirror.alpha), Float(m_mirror.cos_min()),
                                         Float(m_mirror.cos_max()) };
        auto hit = raycga::intersect_conic(o, d, patch, Float(dr::Infinity<ScalarFloat>), active);
        Vector3f p = raycga::sphere_to_conic(hit.y, patch.alpha),
                 n = raycga::conic_normal(hit.y, patch.alpha),
                 r = raycga::reflect(d, n);

        const auto &U2W = m_mirror.unit_to_world;
        Ray3f ray;
        ray.time = time;
        ray.wavelengths = wavelengths;
        ray.o = Point3f(U2W.point(dr::select(hit.valid, p, o)));
        ray.d = dr::normalize(U2W.vector(dr::select(hit.valid, r, d)));
        ray.maxt = dr::Infinity<Float>;
        return { ray, dr::select(hit.valid, wav_weight, dr::zeros<Spectrum>()) };
    }

    ScalarBoundingBox3f bbox() const override {
        return m_mirror.template world_bbox<ScalarBoundingBox3f>();
    }

    std::string to_string() const override {
        std::ostringstream oss;
        oss << "CatadioptricCamera[" << std::endl
            << "  eccentricity = " << m_mirror.alpha << "," << std::endl
            << "  semi_latus_rectum = " << m_mirror.ell << "," << std::endl
            << "  theta_min = " << m_mirror.theta_min * 180.0 / M_PI << "," << std::endl
            << "  theta_max = " << m_mirror.theta_max * 180.0 / M_PI << "," << std::endl
            << "  width = " << m_width << "," << std::endl
            << "  film = " << string::indent(m_film) << "," << std::endl
            << "  to_world = " << string::indent(m_to_world) << std::endl
            << "]";
        return oss.str();
    }

    MI_DECLARE_CLASS(CatadioptricCamera)

private:
    raycga::ConicMirror m_mirror;
    double m_width;
    float m_width_f;   ///< for traverse()
    double m_z_start;
};

MI_EXPORT_PLUGIN(CatadioptricCamera)
NAMESPACE_END(mitsuba)

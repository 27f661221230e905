#include "conic_shape.h"

NAMESPACE_BEGIN(mitsuba)

/**!

.. _shape-paraboloid:

Paraboloid (:monosp:`paraboloid`)
-------------------------------------------------

.. pluginparameters::

 * - semi_latus_rectum
   - |float|
   - Semi-latus rectum l of the parabola, twice its focal length (Default: 1).
     The paper's unit paraboloid 2 x.e1 = (x.e2)^2 + (x.e3)^2 - 1 is l = 1.
 * - theta_min, theta_max
   - |float|
   - The mirror is the part of the surface whose polar angle theta, seen from
     the focus and measured from the axis +z, lies in [theta_min, theta_max]
     degrees: the field of view it reflects.  0 < theta_min < theta_max <= 180.
     (Default: 45 and 180: the bowl from its vertex out to the rim where the
     surface is seen 45 degrees from the axis, rim radius 2.414 l, which
     reflects 225 degrees of field of view.)
 * - to_world
   - |transform|
   - Rigid motion and uniform scale from the local frame to world space.
     Anything else (shear, non-uniform or negative scale) is an error.
     (Default: none)
 * - flip_normals
   - |bool|
   - Flip the normals, which by default point out of the bowl, away from the
     focus (towards the convex side). (Default: |false|)

Local frame: the focus is at the origin and the axis is +z; the surface is

    r(theta) = l / (1 - cos theta)      (polar form about the focus),

that is x^2 + y^2 = l^2 + 2 l z, with its vertex at (0, 0, -l/2).  It is the
image of the unit sphere under the conic transform C_alpha of section 4 of
Wareham, Cameron & Lasenby with eccentricity alpha = 1 (the paper's e1 is local
+z), dilated by l: the conic family's member between the `spheroid`
(alpha < 1) and the `hyperboloid` (alpha > 1), with the same parameters and
the same implementation (`conic_shape.h`); `eccentricity` is fixed at 1.

Parameters for `mi.traverse()`, all writable (`params.update()` re-derives the
patch, its bounds and the bounding box, with the checks above, and the scene
rebuilds its acceleration structure): `semi_latus_rectum`, `theta_min`,
`theta_max` (degrees; doubles, the values the shape computes with),
`eccentricity` (1; any other value is refused) and `to_world` (flagged
differentiable and discontinuous as for Mitsuba's `sphere`; the shape itself
does not propagate gradients).  A refused value raises an error naming the
parameter and the value and leaves the shape as it was.

Second focus: at infinity.  A ray aimed at the focus from the convex side
(below the vertex) is reflected parallel to the axis, towards -z (the
para-catadioptric camera: an orthographic camera looking along +z); a ray from
the focus is reflected by the inside of the bowl parallel to the axis, towards
+z.  (The spheroid's second focus, 2 alpha l / (1 - alpha^2) along +z, and the
hyperboloid's, 2 alpha l / (alpha^2 - 1) along -z, tend to these two points at
infinity as alpha -> 1.)

Intersection maps the ray through C_alpha^-1 onto the unit sphere, meets it
with the sphere and maps the points back (section 4.2); the normal is the
sphere's tangent plane mapped back (section 4.3).  The derivation, with the
equations, is in `conic.h`.  Unlike the implicit quadric x^2 + y^2 - 2 l z - l^2,
whose quadratic loses its leading term for every ray parallel to the axis, this
is exact for rays parallel to the axis, through the focus and at the vertex.

`uv` is (phi / 2 pi, (theta - theta_min) / (theta_max - theta_min)), phi the
azimuth about +z from +x.  The shape works with every BSDF and integrator; a
`conductor` BSDF makes a mirror.  It cannot be an area emitter (position
sampling is not implemented) and runs in the scalar and LLVM variants only.

.. tabs::
    .. code-tab:: xml
        :name: paraboloid

        <shape type="paraboloid">
            <float name="semi_latus_rectum" value="1"/>
            <float name="theta_min" value="45"/>
            <transform name="to_world">
                <translate z="1"/>
            </transform>
            <bsdf type="conductor"/>
        </shape>

    .. code-tab:: python

        'mirror': {
            'type': 'paraboloid',
            'semi_latus_rectum': 1.0,
            'theta_min': 45.0,
            'bsdf': {'type': 'conductor'},
        }
 */

NAMESPACE_END(mitsuba)

namespace raycga {
/// Eccentricity policy of the `paraboloid`: alpha = 1, not a property.
struct ParaboloidConic {
    static constexpr const char *Name = "paraboloid";
    static constexpr const char *ClassName = "Paraboloid";
    static ConicMirror::EccentricityRange eccentricity_range() {
        return { 1.0, 1.0, true, true, 1.0,
                 ": the 'paraboloid' is the conic of eccentricity 1; below 1 is the "
                 "'spheroid', above 1 the 'hyperboloid'" };
    }
};
} // namespace raycga

NAMESPACE_BEGIN(mitsuba)
template <typename Float, typename Spectrum>
using Paraboloid = ConicShape<Float, Spectrum, raycga::ParaboloidConic>;
MI_EXPORT_PLUGIN(Paraboloid)
NAMESPACE_END(mitsuba)

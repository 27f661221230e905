#include "conic_shape.h"

NAMESPACE_BEGIN(mitsuba)

/**!

.. _shape-spheroid:

Spheroidal mirror (:monosp:`spheroid`)
-------------------------------------------------

.. pluginparameters::

 * - eccentricity
   - |float|
   - Eccentricity alpha of the ellipse, 0 <= alpha < 1 (Default: 0.5).
     alpha = 0 is the sphere of radius l about the focus; alpha -> 1 tends to
     the `paraboloid` of the same l.
 * - semi_latus_rectum
   - |float|
   - Semi-latus rectum l > 0 of the ellipse: the distance from the focus to
     the surface perpendicular to the axis (Default: 1).
 * - theta_min, theta_max
   - |float|
   - The mirror is the part of the surface whose polar angle theta, seen from
     the focus and measured from the axis +z, lies in [theta_min, theta_max]
     degrees.  0 <= theta_min < theta_max <= 180; theta_min = 0 closes the
     surface at its far vertex, and [0, 180] is the whole spheroid.
     (Default: 45 and 180: the part around the near vertex, open where the
     surface is seen 45 degrees from the axis, as for the `paraboloid`.)
 * - to_world
   - |transform|
   - Rigid motion and uniform scale from the local frame to world space.
     Anything else (shear, non-uniform or negative scale) is an error.
     (Default: none)
 * - flip_normals
   - |bool|
   - Flip the normals, which by default point out of the spheroid, away from
     the focus (towards the convex side).  A mirror seen from inside (the
     ellipsoidal catadioptric camera) needs |true| here, or a `twosided`
     BSDF: Mitsuba's `conductor` reflects only on the side the normal points
     to and is black from the other. (Default: |false|)

An ellipsoidal mirror: the prolate spheroid that one focus of an ellipse
sweeps when the ellipse turns about its major axis.  (Not Mitsuba's
`ellipsoids` plugin, a point-cloud primitive for Gaussian splatting.)  Local
frame: that focus is at the origin and the major axis is +z; the surface is

    r(theta) = l / (1 - alpha cos theta)      (polar form about the focus),

that is |p| = l + alpha p_z, the image of the unit sphere under the conic
transform C_alpha of section 4 of Wareham, Cameron & Lasenby (the paper's e1 is
local +z) dilated by l.  Near vertex (theta = 180) at z = -l / (1 + alpha), far
vertex (theta = 0) at z = l / (1 - alpha); centre at z = alpha l / (1 - alpha^2);
semi-axes l / (1 - alpha^2) along z and l / sqrt(1 - alpha^2) across it.

Second focus: at (0, 0, 2 alpha l / (1 - alpha^2)) in the local frame, on +z
(towards the far vertex; the centre is half-way).  Every ray from the focus at
the origin is reflected by the inside of the mirror through the second focus
(the ellipsoidal catadioptric camera has its pinhole there).

The shape is the `paraboloid`'s, with alpha < 1 (one implementation,
`conic_shape.h`, of the conic transform in `conic.h`): intersection, normals,
`uv` = (phi / 2 pi, (theta - theta_min) / (theta_max - theta_min)) and their
derivatives, the tight bounding box and the area are exact for every alpha.
It works with every BSDF and integrator (a `conductor` BSDF makes a mirror),
cannot be an area emitter and runs in the scalar and LLVM variants only.

Parameters for `mi.traverse()`, all writable (`params.update()` re-derives the
patch, its bounds and the bounding box, with the checks above, and the scene
rebuilds its acceleration structure): `eccentricity`, `semi_latus_rectum`,
`theta_min`, `theta_max` (degrees; doubles, the values the shape computes
with) and `to_world` (flagged differentiable and discontinuous as for
Mitsuba's `sphere`; the shape itself does not propagate gradients).  A
refused value (an eccentricity out of the range above, a bad theta range)
raises an error naming the parameter and the value and leaves the shape as it
was.

.. tabs::
    .. code-tab:: xml
        :name: spheroid

        <shape type="spheroid">
            <float name="eccentricity" value="0.5"/>
            <float name="semi_latus_rectum" value="1"/>
            <float name="theta_min" value="30"/>
            <transform name="to_world">
                <translate z="1"/>
            </transform>
            <boolean name="flip_normals" value="true"/>  <!-- seen from inside -->
            <bsdf type="conductor"/>
        </shape>

    .. code-tab:: python

        'mirror': {
            'type': 'spheroid',
            'eccentricity': 0.5,
            'semi_latus_rectum': 1.0,
            'theta_min': 30.0,
            'flip_normals': True,   # seen from inside
            'bsdf': {'type': 'conductor'},
        }
 */

NAMESPACE_END(mitsuba)

namespace raycga {
/// Eccentricity policy of the `spheroid`: 0 <= alpha < 1.
struct SpheroidConic {
    static constexpr const char *Name = "spheroid";
    static constexpr const char *ClassName = "Spheroid";
    static ConicMirror::EccentricityRange eccentricity_range() {
        return { 0.0, 1.0, true, false, 0.5,
                 "; 1 is the 'paraboloid', above 1 the 'hyperboloid'" };
    }
};
} // namespace raycga

NAMESPACE_BEGIN(mitsuba)
template <typename Float, typename Spectrum>
using Spheroid = ConicShape<Float, Spectrum, raycga::SpheroidConic>;
MI_EXPORT_PLUGIN(Spheroid)
NAMESPACE_END(mitsuba)

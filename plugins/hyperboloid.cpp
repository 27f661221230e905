#include "conic_shape.h"

NAMESPACE_BEGIN(mitsuba)

/**!

.. _shape-hyperboloid:

Hyperboloidal mirror (:monosp:`hyperboloid`)
-------------------------------------------------

.. pluginparameters::

 * - eccentricity
   - |float|
   - Eccentricity alpha > 1 of the hyperbola (Default: 2).  alpha -> 1 tends
     to the `paraboloid` of the same l.
 * - semi_latus_rectum
   - |float|
   - Semi-latus rectum l > 0 of the hyperbola: the distance from the focus to
     the surface perpendicular to the axis (Default: 1).
 * - theta_min, theta_max
   - |float|
   - The mirror is the part of the surface whose polar angle theta, seen from
     the focus and measured from the axis +z, lies in [theta_min, theta_max]
     degrees.  acos(1/alpha) < theta_min < theta_max <= 180: the sheet goes
     to infinity as theta approaches acos(1/alpha), the direction of its
     asymptotes (60 degrees for alpha = 2).  (Default: theta_max = 180 and
     theta_min = acos(1/alpha) + (180 - acos(1/alpha)) / 4, a quarter of the
     way from the asymptotes to the axis, as 45 is for the `paraboloid`:
     90 degrees for alpha = 2.)
 * - to_world
   - |transform|
   - Rigid motion and uniform scale from the local frame to world space.
     Anything else (shear, non-uniform or negative scale) is an error.
     (Default: none)
 * - flip_normals
   - |bool|
   - Flip the normals, which by default point away from the focus (towards
     the convex side). (Default: |false|)

A hyperbolic mirror: one sheet of the hyperboloid of two sheets that a
hyperbola sweeps when it turns about its focal axis.  Local frame: one focus is
at the origin and the axis is +z; the two-sheet surface is the image of the
unit sphere under the conic transform C_alpha of section 4 of Wareham, Cameron
& Lasenby (the paper's e1 is local +z) dilated by l,

    r(theta) = l / (1 - alpha cos theta)      (polar form about the focus),

and the plugin renders the sheet around the focus at the origin, the points
with 1 - alpha cos theta > 0 (|p| = l + alpha p_z, theta > acos(1/alpha)).  Its
vertex (theta = 180) is at z = -l / (1 + alpha) and it opens towards +z.  The
other sheet (1 - alpha cos theta < 0, r < 0: |p| = -(l + alpha p_z)), with
vertex at z = -l / (alpha - 1), is not part of the shape.  Centre at
z = -alpha l / (alpha^2 - 1); semi-axes l / (alpha^2 - 1) along z and
l / sqrt(alpha^2 - 1) across it.

Second focus: at (0, 0, -2 alpha l / (alpha^2 - 1)) in the local frame, on -z,
below the vertex (inside the other sheet; the centre is half-way).  A ray
aimed at the focus at the origin from the convex side is reflected towards the
second focus (the hyper-catadioptric camera has its pinhole there, looking
along +z at the mirror); a ray from the second focus is reflected as if it came
from the focus at the origin.

The shape is the `paraboloid`'s, with alpha > 1 (one implementation,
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
Mitsuba's `sphere`; the shape itself does not propagate gradients).
`theta_min`, if neither given nor written, follows `eccentricity` as its
default does (as in a scene loaded afresh with the new eccentricity).  A
refused value (an eccentricity out of the range above, a bad theta range)
raises an error naming the parameter and the value and leaves the shape as it
was.

.. tabs::
    .. code-tab:: xml
        :name: hyperboloid

        <shape type="hyperboloid">
            <float name="eccentricity" value="2"/>
            <float name="semi_latus_rectum" value="1"/>
            <float name="theta_min" value="80"/>
            <transform name="to_world">
                <translate z="1"/>
            </transform>
            <bsdf type="conductor"/>
        </shape>

    .. code-tab:: python

        'mirror': {
            'type': 'hyperboloid',
            'eccentricity': 2.0,
            'semi_latus_rectum': 1.0,
            'theta_min': 80.0,
            'bsdf': {'type': 'conductor'},
        }
 */

NAMESPACE_END(mitsuba)

namespace raycga {
/// Eccentricity policy of the `hyperboloid`: alpha > 1.
struct HyperboloidConic {
    static constexpr const char *Name = "hyperboloid";
    static constexpr const char *ClassName = "Hyperboloid";
    static ConicMirror::EccentricityRange eccentricity_range() {
        return { 1.0, std::numeric_limits<double>::infinity(), false, false, 2.0,
                 "; 1 is the 'paraboloid', below 1 the 'spheroid'" };
    }
};
} // namespace raycga

NAMESPACE_BEGIN(mitsuba)
template <typename Float, typename Spectrum>
using Hyperboloid = ConicShape<Float, Spectrum, raycga::HyperboloidConic>;
MI_EXPORT_PLUGIN(Hyperboloid)
NAMESPACE_END(mitsuba)

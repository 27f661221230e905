"""Writes the demo scenes of raycga as plain Mitsuba 3 XML (run from anywhere):

    python scenes/make_scenes.py

- ``lines.xml``: the straight lines (thin emissive cylinders, long compared with
  the mirror) shared by the two rigs below, in the mirror's frame (focus at the
  origin, axis +z, world units of the semi-latus rectum), scaled by ``$scale``.
- ``lines_shape.xml``: the para-catadioptric rig made of Mitsuba parts: an
  orthographic camera looking along +z at the convex side of a ``paraboloid``
  shape with a perfect ``conductor``, under the ``path`` integrator.
- ``lines_exact.xml``: the same rig as one ``catadioptric`` sensor (camera and
  mirror in one; the exact path).
- ``room.xml``: a room whose edges are emissive lines, seen by the exact rig.
- ``hyper_lines_exact.xml`` / ``hyper_lines_shape.xml``: the hyper-catadioptric
  rig over the same lines: a hyperboloid (eccentricity 1.5, semi-latus rectum
  5/12, theta 60..180, so that the foci are 1 apart) and a perspective camera
  at its second focus (0, 0, -1) looking up (+z), as one ``catadioptric``
  sensor (exact) or as Mitsuba's ``perspective`` sensor and a ``hyperboloid``
  shape with a perfect ``conductor`` (shape).
- ``displaced_lines_exact.xml`` / ``sphere_lines_exact.xml``: non-central
  rigs over the same lines, through the exact path: the hyper-catadioptric
  mirror with its camera displaced from the second focus to (0.05, -0.03,
  -1.1), and a spherical mirror of radius 1 seen from (0, 0, -4).
- ``ellipsoid_lines_exact.xml`` / ``ellipsoid_lines_shape.xml``: the
  ellipsoidal rig over the same lines: a spheroid (eccentricity 0.5,
  semi-latus rectum 3/4, theta 90..180: the bowl below the focus; foci 1
  apart) and a perspective camera at its second focus (0, 0, 1) looking down
  (-z) into it; it sees the upper hemisphere through the focus.

Every file takes ``$scale`` (the rig's size: world units per unit of the
mirror frame, default 1), ``$spp`` and ``$res``; the validator reads the lines
back from the scene itself.  The perspective rigs have their foci exactly 1
apart so that the shape scenes can put Mitsuba's camera (which allows no scale
in its transform) at ``0, 0, -$scale`` or ``0, 0, $scale``; their near clip,
1e-5, holds for ``$scale`` >= 1e-4.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))          # this checkout's raycga
from raycga.geometry import ConicMirror  # noqa: E402  (numpy only: no Mitsuba needed)

#: Mirror: semi-latus rectum 1 (scaled by $scale), theta in [45, 180] degrees;
#: the rim radius is cot(22.5 deg) = 2.4142, which the image width spans.
THETA_MIN = 45.0
RIM = 2.414213562373095

# (p0, p1, radius): lines on the floor z = -2 (seen below the horizon), lines
# at z = 4 and 5 (seen up to 45 degrees above it, as major arcs) and slanted
# ones; long, so that every image arc spans more than 100 degrees of its circle.
# Image circles of radius 210-290 px at 1024 x 1024, bands 3-5 px wide.
LINES = [
    ((-40.0, 5.0, -2.0), (40.0, 5.0, -2.0), 0.06),
    ((-40.0, -4.0, -2.0), (40.0, -4.0, -2.0), 0.05),
    ((4.5, -40.0, -2.0), (4.5, 40.0, -2.0), 0.055),
    ((-6.0, -40.0, -2.0), (-6.0, 40.0, -2.0), 0.07),
    ((-30.0, 35.0, -2.0), (35.0, -30.0, -2.0), 0.06),
    ((-30.0, 6.0, 4.0), (30.0, 6.0, 4.0), 0.035),
    ((-5.0, -30.0, 4.0), (-5.0, 30.0, 4.0), 0.035),
    ((-30.0, -7.0, 5.0), (30.0, -7.0, 5.0), 0.04),
    ((-9.0, -4.0, -2.5), (9.0, -4.0, 3.0), 0.03),
    ((4.5, -9.0, -1.5), (4.5, 9.0, 2.5), 0.03),
]


def _v(name: str, p) -> str:
    return f'<point name="{name}" x="{p[0]:g}" y="{p[1]:g}" z="{p[2]:g}"/>'


def lines_xml() -> str:
    out = ['<scene version="3.0.0">',
           '    <!-- Straight lines: thin emissive cylinders (p0, p1, radius) in the',
           '         mirror frame, semi-latus rectum 1, scaled by $scale. -->',
           '    <default name="scale" value="1"/>']
    for i, (p0, p1, r) in enumerate(LINES):
        out += [f'    <shape type="cylinder" id="line_{i:02d}">',
                f'        {_v("p0", p0)}',
                f'        {_v("p1", p1)}',
                f'        <float name="radius" value="{r:g}"/>',
                '        <transform name="to_world"><scale value="$scale"/></transform>',
                '        <emitter type="area"><rgb name="radiance" value="1"/></emitter>',
                '    </shape>']
    out.append('</scene>')
    return "\n".join(out) + "\n"


HEADER = '''<scene version="3.0.0">
    <default name="scale" value="1"/>
    <default name="spp" value="64"/>
    <default name="res" value="1024"/>
'''

FILM = '''        <sampler type="stratified"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>'''

MIRROR = f'''        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="{THETA_MIN:g}"/>
        <float name="theta_max" value="180"/>'''


def shape_rig() -> str:
    half = RIM
    return HEADER + f'''    <!-- Para-catadioptric rig of Mitsuba parts: orthographic camera along +z,
         paraboloid mirror (focus at the origin) with a perfect conductor.  The
         camera's rays start at z = -1 (near_clip), below the vertex z = -0.5. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="orthographic">
        <float name="near_clip" value="9"/>
        <float name="far_clip" value="20"/>
        <transform name="to_world">
            <scale x="{half:.15g}" y="{half:.15g}"/>
            <lookat origin="0, 0, -10" target="0, 0, 0" up="0, -1, 0"/>
            <scale value="$scale"/>
        </transform>
{FILM}
    </sensor>
    <shape type="paraboloid" id="mirror">
{MIRROR}
        <transform name="to_world"><scale value="$scale"/></transform>
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <include filename="lines.xml"/>
</scene>
'''


def exact_rig(include: str = "lines.xml", integrator: str = '<integrator type="path"><integer name="max_depth" value="3"/></integrator>') -> str:
    return HEADER + f'''    <!-- The same rig as one sensor: camera and analytic mirror in one, the
         reflected rays start exactly on the mirror (no ray-spawn offset). -->
    {integrator}
    <sensor type="catadioptric" id="camera">
{MIRROR}
        <transform name="to_world"><scale value="$scale"/></transform>
{FILM}
    </sensor>
    <include filename="{include}"/>
</scene>
'''


def room_xml() -> str:
    """A 8 x 10 x 5 room (floor z = -2, ceiling z = 3) with emissive edges."""
    x0, x1, y0, y1, z0, z1 = -4.0, 4.0, -5.0, 5.0, -2.0, 3.0
    r = 0.025
    # The emissive edges run along the room's edges, set in by `g` from both
    # walls so that no wall hides part of a cylinder (a half-hidden band is
    # not symmetric about its line), and far enough that, in the image, the
    # room's creases and the glow each edge casts on the walls next to it
    # (amplitude ~ albedo * r / g, width ~ g) are smooth across the band and
    # its background ring (the validator fits the background linearly).
    g = 0.25
    a0, a1, b0, b1, c0, c1 = x0 + g, x1 - g, y0 + g, y1 - g, z0 + g, z1 - g
    edges = []
    for z in (c0, c1):
        edges += [((a0, b0, z), (a1, b0, z)), ((a0, b1, z), (a1, b1, z)),
                  ((a0, b0, z), (a0, b1, z)), ((a1, b0, z), (a1, b1, z))]
    for x in (a0, a1):
        for y in (b0, b1):
            edges.append(((x, y, c0), (x, y, c1)))
    # a door frame in the wall y = y1 and a window frame in the wall x = x1
    edges += [((-1.0, b1, c0), (-1.0, b1, 0.2)), ((1.0, b1, c0), (1.0, b1, 0.2)),
              ((-1.0, b1, 0.2), (1.0, b1, 0.2)),
              ((a1, -2.0, -0.5), (a1, 2.0, -0.5)), ((a1, -2.0, 1.5), (a1, 2.0, 1.5))]
    out = ['<scene version="3.0.0">', '    <default name="scale" value="1"/>',
           '    <!-- walls: dim diffuse, lit by a ceiling light behind the mirror -->']
    walls = [  # (translate, rotate axis/angle, scale x, scale y)
        ((0, 0, z0), None, (x1 - x0) / 2, (y1 - y0) / 2),
        ((0, 0, z1), ((1, 0, 0), 180), (x1 - x0) / 2, (y1 - y0) / 2),
        ((x0, 0, (z0 + z1) / 2), ((0, 1, 0), 90), (z1 - z0) / 2, (y1 - y0) / 2),
        ((x1, 0, (z0 + z1) / 2), ((0, 1, 0), -90), (z1 - z0) / 2, (y1 - y0) / 2),
        ((0, y0, (z0 + z1) / 2), ((1, 0, 0), -90), (x1 - x0) / 2, (z1 - z0) / 2),
        ((0, y1, (z0 + z1) / 2), ((1, 0, 0), 90), (x1 - x0) / 2, (z1 - z0) / 2),
    ]
    for i, (t, rot, sx, sy) in enumerate(walls):
        rot_xml = f'<rotate x="{rot[0][0]}" y="{rot[0][1]}" z="{rot[0][2]}" angle="{rot[1]}"/>' if rot else ""
        out += [f'    <shape type="rectangle" id="wall_{i}">',
                f'        <transform name="to_world"><scale x="{sx:g}" y="{sy:g}"/>{rot_xml}'
                f'<translate x="{t[0]:g}" y="{t[1]:g}" z="{t[2]:g}"/><scale value="$scale"/></transform>',
                '        <bsdf type="diffuse"><rgb name="reflectance" value="0.25, 0.22, 0.18"/></bsdf>',
                '    </shape>']
    out += ['    <shape type="rectangle" id="ceiling_light">',
            f'        <transform name="to_world"><scale value="0.8"/><rotate x="1" y="0" z="0" angle="180"/>'
            f'<translate z="{z1 - 0.01:g}"/><scale value="$scale"/></transform>',
            '        <emitter type="area"><rgb name="radiance" value="6"/></emitter>',
            '    </shape>']
    for i, (p0, p1) in enumerate(edges):
        out += [f'    <shape type="cylinder" id="edge_{i:02d}">',
                f'        {_v("p0", p0)}', f'        {_v("p1", p1)}',
                f'        <float name="radius" value="{r:g}"/>',
                '        <transform name="to_world"><scale value="$scale"/></transform>',
                '        <emitter type="area"><rgb name="radiance" value="4"/></emitter>',
                '    </shape>']
    out.append('</scene>')
    return "\n".join(out) + "\n"


#: The perspective rigs: (eccentricity, semi-latus rectum, theta_min); the foci
#: are 1 apart (2 alpha l / |alpha^2 - 1| = 1).
HYPER = (1.5, 5.0 / 12.0, 60.0)
ELLIPSOID = (0.5, 0.75, 90.0)


def _conic_params(alpha: float, ell: float, theta_min: float, indent: str = "        ") -> str:
    return "\n".join(indent + line for line in (
        f'<float name="eccentricity" value="{alpha:.17g}"/>',
        f'<float name="semi_latus_rectum" value="{ell:.17g}"/>',
        f'<float name="theta_min" value="{theta_min:.17g}"/>',
        '<float name="theta_max" value="180"/>'))


def focal_exact_rig(name: str, rig) -> str:
    alpha, ell, theta_min = rig
    f2 = ConicMirror(alpha, ell, theta_min).second_focus()
    where = "below the mirror, looking up (+z)" if f2 < 0 else "above the bowl, looking down (-z)"
    return HEADER + f'''    <!-- The {name} rig as one sensor: a perspective camera at the second
         focus (0, 0, {f2:.15g}) {where}, and the analytic mirror;
         the reflected rays start exactly on the mirror.  Default fov: the
         mirror just fills the image width. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="catadioptric" id="camera">
{_conic_params(alpha, ell, theta_min)}
        <transform name="to_world"><scale value="$scale"/></transform>
{FILM}
    </sensor>
    <include filename="lines.xml"/>
</scene>
'''


def focal_shape_rig(name: str, rig) -> str:
    alpha, ell, theta_min = rig
    mirror = ConicMirror(alpha, ell, theta_min, 180.0)
    f2 = mirror.second_focus()
    assert abs(abs(f2) - 1.0) < 1e-12
    fov = mirror.default_fov((0.0, 0.0, f2))
    kind = "hyperboloid" if alpha > 1.0 else "spheroid"
    # Mitsuba's camera: image u along -left, v along -up.  Looking up: u = +x,
    # v = +y (up = -y); looking down: u = +x, v = -y (up = +y), as the sensor.
    if f2 < 0:
        origin, up = "0, 0, -$scale", "0, -1, 0"
        flip = ""
    else:
        origin, up = "0, 0, $scale", "0, 1, 0"
        flip = '\n        <boolean name="flip_normals" value="true"/>  <!-- seen from inside -->'
    return HEADER + f'''    <!-- The {name} rig of Mitsuba parts: a perspective camera at the
         second focus (0, 0, {f2:.15g}) times $scale, looking at the focus, with
         the catadioptric sensor's default field of view (the mirror just fills
         the width), and a {kind} mirror with a perfect conductor. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="{fov:.17g}"/>
        <string name="fov_axis" value="x"/>
        <float name="near_clip" value="1e-5"/>
        <float name="far_clip" value="1e6"/>
        <transform name="to_world">
            <lookat origin="{origin}" target="0, 0, 0" up="{up}"/>
        </transform>
{FILM}
    </sensor>
    <shape type="{kind}" id="mirror">
{_conic_params(alpha, ell, theta_min)}
        <transform name="to_world"><scale value="$scale"/></transform>{flip}
        <bsdf type="conductor"><string name="material" value="none"/></bsdf>
    </shape>
    <include filename="lines.xml"/>
</scene>
'''


#: The non-central rigs: the hyper-catadioptric camera displaced from its
#: second focus (0, 0, -1), and a spherical mirror (radius 1) seen from 4 below
#: its centre; both through the exact path.
DISPLACED_CAMERA = (0.05, -0.03, -1.1)
SPHERE_CAMERA = (0.0, 0.0, -4.0)
#: the cap the camera sees (its silhouette at 180 - acos(1/4)), less 1 % of it
#: (as raycga.rendering.rigs.spherical)
_VIS = 180.0 - math.degrees(math.acos(1.0 / 4.0))
SPHERE_THETA_MIN = _VIS + 0.01 * (180.0 - _VIS)


def noncentral_exact_rig(name: str, alpha: float, ell: float, theta_min: float, camera) -> str:
    mirror = ConicMirror(alpha, ell, theta_min, 180.0)
    fov = mirror.default_fov(camera)
    x, y, z = camera
    return HEADER + f'''    <!-- A non-central rig as one sensor: {name}.  The camera at
         ({x:g}, {y:g}, {z:g}), looking up (+z), with the field of view that
         just fits the mirror; no single viewpoint, so its line images are
         validated against the curves of the lines' projected points. -->
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="catadioptric" id="camera">
{_conic_params(alpha, ell, theta_min)}
        <point name="camera_position" x="{x:.17g}" y="{y:.17g}" z="{z:.17g}"/>
        <float name="fov" value="{fov:.17g}"/>
        <transform name="to_world"><scale value="$scale"/></transform>
{FILM}
    </sensor>
    <include filename="lines.xml"/>
</scene>
'''


def main() -> None:
    files = {
        "lines.xml": lines_xml(),
        "lines_shape.xml": shape_rig(),
        "lines_exact.xml": exact_rig(),
        "room_geometry.xml": room_xml(),
        "room.xml": exact_rig("room_geometry.xml",
                              '<integrator type="path"><integer name="max_depth" value="4"/></integrator>'),
        "hyper_lines_exact.xml": focal_exact_rig("hyper-catadioptric", HYPER),
        "hyper_lines_shape.xml": focal_shape_rig("hyper-catadioptric", HYPER),
        "ellipsoid_lines_exact.xml": focal_exact_rig("ellipsoidal", ELLIPSOID),
        "ellipsoid_lines_shape.xml": focal_shape_rig("ellipsoidal", ELLIPSOID),
        "displaced_lines_exact.xml": noncentral_exact_rig(
            "the hyper-catadioptric mirror with the camera displaced from its second focus",
            *HYPER, DISPLACED_CAMERA),
        "sphere_lines_exact.xml": noncentral_exact_rig(
            "a spherical mirror of radius 1", 0.0, 1.0,
            SPHERE_THETA_MIN, SPHERE_CAMERA),
    }
    for name, text in files.items():
        (HERE / name).write_text(text)
        print("wrote", HERE / name)


if __name__ == "__main__":
    main()

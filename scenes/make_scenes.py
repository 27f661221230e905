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

The world (issue #11), the same rigs in an outdoor scene of realistic content:

- ``world_geometry.xml``: a checkerboard ground (z = -2) under a generated HDR
  sky (``textures/world_sky.exr``, an ``envmap``, with the sun's disk) and the
  sun's light (a ``directional`` emitter), a brick wall, three marble columns,
  a wooden crate, a sphere with a coloured grid, a rough gold sphere and a red
  plastic cube, all around the rig (4 to 6.2 from the axis, in the mirror
  frame, scaled by ``$scale``; the sky and the sun are at infinity).
- ``world_para.xml``, ``world_hyper.xml``, ``world_ellipsoid.xml``,
  ``world_sphere.xml``, ``world_displaced.xml``: the rigs of
  ``lines_exact.xml``, ``hyper_lines_exact.xml``,
  ``ellipsoid_lines_exact.xml``, ``sphere_lines_exact.xml`` and
  ``displaced_lines_exact.xml`` (the exact ``catadioptric`` sensor), and
  ``world_shape.xml``, the rig of ``lines_shape.xml`` (orthographic camera,
  ``paraboloid`` shape, ``conductor``), each over the world, under ``path``.
- ``textures/``: the sky (1024 x 512, lat-long, half-float OpenEXR) and the
  PNG textures, generated from a fixed seed (``WORLD_SEED``).

``python scenes/make_scenes.py --check`` writes nothing: it exits 1, naming
each file that differs from what this script writes (the XML byte for byte;
the textures pixel for pixel, to one 8-bit level or one half-float step).
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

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


# ---------------------------------------------------------------------------
# The world (issue #11): an outdoor scene with an HDR sky and textured
# surfaces, around the rig, for every rig.  Everything is in the mirror frame
# of the line scenes (focus at the origin, axis +z, semi-latus rectum 1, the
# ground at z = -2 like the lines' floor), scaled by $scale; the textures are
# generated here from a fixed seed (numpy; Mitsuba's Bitmap writes and reads them).

#: the seed of every random number of the world's textures
WORLD_SEED = 11
#: the sun: direction (degrees; azimuth from +x towards +y, elevation above the
#: horizon z = 0), angular radius (degrees), colour, and irradiance on a
#: surface facing it.  At 20 degrees it is in every rig's field of view (the
#: hyperbolic mirror's reaches 30 degrees above the horizon, the parabolic
#: one's 45).  The map holds the sun's disk at SUN_DISK_RADIANCE, bright enough
#: to be seen (50 times the sky); the rest of its light is a ``directional``
#: emitter.  A disk of the full radiance (some 1300) would light the scene
#: just as well through the exact sensor, but the paraboloid shape of
#: world_shape.xml would then throw the sun on the ground as a caustic that a
#: path tracer finds only by chance (fireflies); a delta light has none.
SUN_AZIMUTH = -135.0
SUN_ELEVATION = 20.0
SUN_RADIUS = 2.0
SUN_COLOUR = (1.0, 0.95, 0.86)
SUN_IRRADIANCE = 5.0
SUN_DISK_RADIANCE = 50.0
#: the sky map's size (lat-long: width = 2 x height)
SKY_SIZE = (1024, 512)
#: ground: 1 x 1 tiles of these two reflectances, over a 400 x 400 square
GROUND_COLOURS = ((0.56, 0.53, 0.48), (0.16, 0.17, 0.19))
GROUND_HALF = 200.0
#: max_depth of the path integrator: the exact rigs' rays start on the mirror;
#: the shape rig's mirror is one bounce more
WORLD_DEPTH = 5


def _smoothstep(a: float, b: float, x):
    t = np.clip((x - a) / (b - a), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def _fbm(rng, rows: int, cols: int, beta: float = 1.8):
    """Periodic fractal noise (rows, cols): white noise with a power-law
    spectrum |k|^-beta (the constant removed), zero mean, unit deviation."""
    white = rng.standard_normal((rows, cols))
    ky = np.fft.fftfreq(rows)[:, None] * rows
    kx = np.fft.fftfreq(cols)[None, :] * cols
    k = np.hypot(kx, ky)
    amp = np.where(k >= 1.0, np.maximum(k, 1.0) ** -beta, 0.0)
    f = np.real(np.fft.ifft2(np.fft.fft2(white) * amp))
    return (f - f.mean()) / f.std()


def _wrap_bilinear(img, x, y):
    """img (rows, cols) sampled at (x, y) in tile units, periodically."""
    rows, cols = img.shape
    x = np.mod(x, 1.0) * cols - 0.5
    y = np.mod(y, 1.0) * rows - 0.5
    x0 = np.floor(x).astype(np.int64)
    y0 = np.floor(y).astype(np.int64)
    fx, fy = x - x0, y - y0
    x0, y0 = x0 % cols, y0 % rows
    x1, y1 = (x0 + 1) % cols, (y0 + 1) % rows
    return (img[y0, x0] * (1 - fx) * (1 - fy) + img[y0, x1] * fx * (1 - fy)
            + img[y1, x0] * (1 - fx) * fy + img[y1, x1] * fx * fy)


def _direction(azimuth_deg: float, elevation_deg: float):
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


def sky_directions(width: int, height: int):
    """The world direction of each pixel centre of the sky map (height,
    width, 3), as Mitsuba's ``envmap`` turned by ``<rotate x="1" angle="90"/>``
    (its +y up made +z) reads it: row i at polar angle (i + 1/2) pi / height
    from +z, column j at azimuth 90 deg - 360 deg (j + 1/2) / width from +x
    towards +y."""
    theta = ((np.arange(height) + 0.5) / height * np.pi)[:, None]
    phi = (np.pi / 2 - 2 * np.pi * (np.arange(width) + 0.5) / width)[None, :]
    x = np.sin(theta) * np.cos(phi)
    y = np.sin(theta) * np.sin(phi)
    z = np.cos(theta) * np.ones_like(phi)
    return np.stack([x, y, z], axis=-1)


def world_sky(width: int = SKY_SIZE[0], height: int = SKY_SIZE[1]):
    """The HDR sky (height, width, 3), float32 linear RGB: a blue gradient
    to a pale horizon, an aureole around the sun, clouds (periodic fractal
    noise on a plane above the ground, so they shrink and thin towards the
    horizon), a brown-grey ground below the horizon and the sun's disk at
    ``SUN_DISK_RADIANCE`` (:func:`sun_light` is the rest of the sun)."""
    rng = np.random.default_rng([WORLD_SEED, 0])
    d = sky_directions(width, height)
    z = d[..., 2]
    elevation = np.arcsin(np.clip(z, -1.0, 1.0))
    sun = _direction(SUN_AZIMUTH, SUN_ELEVATION)
    gamma = np.arccos(np.clip(d @ sun, -1.0, 1.0))        # angle to the sun
    zenith, horizon = np.array([0.10, 0.23, 0.58]), np.array([0.72, 0.80, 0.92])
    w = (1.0 - np.clip(np.sin(elevation), 0.0, 1.0))[..., None] ** 3
    colour = zenith + (horizon - zenith) * w
    aureole = 1.6 * np.exp(-gamma / 0.08) + 0.35 * np.exp(-gamma / 0.5)
    colour = colour + (aureole * _smoothstep(-0.02, 0.02, elevation))[..., None] * np.array([1.0, 0.86, 0.62])
    # clouds: noise of period 2.5 cloud heights, seen on the plane z = 1
    noise = _fbm(rng, 256, 256, beta=1.9)
    zc = np.maximum(z, 1e-3)
    n = _wrap_bilinear(noise, d[..., 0] / zc / 2.5, d[..., 1] / zc / 2.5)
    cover = (_smoothstep(0.3, 1.3, n) * _smoothstep(0.02, 0.3, z)
             * _smoothstep(0.12, 0.35, gamma))[..., None]
    cloud = np.array([0.92, 0.92, 0.95]) * (0.75 + 0.5 * np.exp(-gamma / 0.6))[..., None]
    colour = colour * (1.0 - cover) + cloud * cover
    ground = np.array([0.34, 0.31, 0.26])
    above = _smoothstep(-0.03, 0.0, elevation)[..., None]
    colour = ground * (1.0 - above) + colour * above
    # the sun's disk, its edge spread over one pixel
    r = math.radians(SUN_RADIUS)
    half_px = 0.5 * math.pi / height
    disk = _smoothstep(r + half_px, r - half_px, gamma)[..., None]
    colour = colour + SUN_DISK_RADIANCE * disk * np.array(SUN_COLOUR)
    return colour.astype(np.float32)


def sun_light() -> tuple:
    """(direction of travel, RGB irradiance) of the ``directional`` emitter
    that is the sun's light less its disk in the map (SUN_DISK_RADIANCE over
    the disk's solid angle)."""
    omega = 2.0 * math.pi * (1.0 - math.cos(math.radians(SUN_RADIUS)))
    e = SUN_IRRADIANCE - SUN_DISK_RADIANCE * omega
    return tuple(-_direction(SUN_AZIMUTH, SUN_ELEVATION)), tuple(e * c for c in SUN_COLOUR)


def _u8(rgb):
    return np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)


def brick_texture():
    """An 8 x 4 wall of bricks (480 x 240 px, 60 px a unit): bricks of
    2/3 x 1/3 with 2-px mortar, the rows offset by half a brick, each brick
    its own shade of red-brown, with a little fractal grain."""
    rng = np.random.default_rng([WORLD_SEED, 1])
    h, w, bw, bh, m = 240, 480, 40, 20, 2
    y, x = np.mgrid[0:h, 0:w]
    row = y // bh
    xs = x + (row % 2) * (bw // 2)
    col = xs // bw
    ncols = w // bw + 1
    shade = rng.uniform(0.72, 1.12, size=(h // bh, ncols))
    hue = rng.uniform(-0.04, 0.04, size=(h // bh, ncols))
    base = np.array([0.50, 0.22, 0.14])
    brick = (base[None, None, :] * shade[row, col][..., None]
             + np.stack([hue[row, col], 0.5 * hue[row, col], 0 * hue[row, col]], -1))
    grain = _fbm(rng, h, w, beta=1.2)[..., None]
    brick = brick * (1.0 + 0.06 * grain)
    mortar = ((y % bh) < m) | ((xs % bw) < m)
    rgb = np.where(mortar[..., None], np.array([0.60, 0.58, 0.54]) * (1.0 + 0.03 * grain), brick)
    return _u8(rgb)


def grid_texture():
    """A lat-long grid for the sphere (512 x 256): 16 x 8 cells whose hue
    runs once around, light and dark alternating, on dark lines."""
    h, w, c = 256, 512, 32
    y, x = np.mgrid[0:h, 0:w]
    i, j = x // c, y // c
    hue = (i + 0.5) / (w // c)
    value = np.where((i + j) % 2 == 0, 0.92, 0.62)
    k = (hue[..., None] * 6.0 + np.array([0.0, 4.0, 2.0])) % 6.0     # hsv -> rgb, s = 0.75
    rgb = value[..., None] * (1.0 - 0.75 * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0))
    line = ((x % c) < 2) | ((y % c) < 2)
    return _u8(np.where(line[..., None], 0.06, rgb))


def wood_texture():
    """A crate face (256 x 256): four planks of grained wood in a dark frame."""
    rng = np.random.default_rng([WORLD_SEED, 2])
    n = 256
    y, x = np.mgrid[0:n, 0:n]
    plank = y // 64
    offset = rng.uniform(0.0, 1.0, size=4)[plank]
    turb = _fbm(rng, n, n, beta=2.2)
    rings = np.sin(2.0 * np.pi * (((y % 64) / 64.0) * 3.0 + offset * 5.0 + 0.35 * turb
                                  + 0.15 * np.sin(2.0 * np.pi * x / n * 2.0)))
    t = (0.5 + 0.5 * rings)[..., None] ** 2
    light, dark = np.array([0.62, 0.43, 0.24]), np.array([0.40, 0.25, 0.12])
    rgb = dark + (light - dark) * t
    rgb = rgb * (0.9 + 0.1 * rng.uniform(0.0, 1.0, size=4)[plank])[..., None]
    gap = (y % 64) < 2
    frame = (x < 14) | (x >= n - 14) | (y < 14) | (y >= n - 14)
    rgb = np.where(gap[..., None], 0.12, rgb)
    rgb = np.where(frame[..., None], dark * 0.8 * (1.0 + 0.08 * turb[..., None]), rgb)
    return _u8(rgb)


def marble_texture():
    """A column's marble (256 around x 512 along, periodic around): white
    stone with grey-green veins (a sine turbulated by fractal noise)."""
    rng = np.random.default_rng([WORLD_SEED, 3])
    h, w = 512, 256
    y, x = np.mgrid[0:h, 0:w]
    turb = _fbm(rng, h, w, beta=2.3)
    s = np.sin(2.0 * np.pi * (2.0 * x / w + 3.0 * y / h) + 2.5 * turb)
    vein = (1.0 - np.abs(s)) ** 8
    stone, veins = np.array([0.86, 0.85, 0.81]), np.array([0.30, 0.34, 0.32])
    rgb = stone * (1.0 - 0.03 * _fbm(rng, h, w, beta=1.6))[..., None]
    return _u8(rgb + (veins - rgb) * vein[..., None])


def world_textures() -> dict:
    """name (under scenes/) -> pixel array of every texture of the world."""
    return {
        "textures/world_sky.exr": world_sky(),
        "textures/world_bricks.png": brick_texture(),
        "textures/world_grid.png": grid_texture(),
        "textures/world_wood.png": wood_texture(),
        "textures/world_marble.png": marble_texture(),
    }


def _mitsuba():
    """Mitsuba, imported after raycga (which sets up Dr.Jit's libLLVM first);
    only its Bitmap is used, in any variant or none."""
    import importlib
    importlib.import_module("raycga")
    import mitsuba
    return mitsuba


def _texture_bitmap(pixels):
    """The Bitmap a texture is written as: the sky as half floats, the rest
    8-bit sRGB."""
    mi = _mitsuba()
    if pixels.dtype == np.uint8:
        bmp = mi.Bitmap(np.ascontiguousarray(pixels), mi.Bitmap.PixelFormat.RGB)
        bmp.set_srgb_gamma(True)
        return bmp
    return mi.Bitmap(np.ascontiguousarray(pixels, dtype=np.float32),
                     mi.Bitmap.PixelFormat.RGB).convert(component_format=mi.Struct.Type.Float16)


def write_texture(path: Path, pixels) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    bmp = _texture_bitmap(pixels)
    if path.suffix == ".png":
        bmp.write(str(path), quality=9)
    else:
        bmp.write(str(path))


def texture_differs(path: Path, pixels) -> str | None:
    """Why the texture file ``path`` is not ``pixels`` (``None`` if it is, to
    one 8-bit level or one half-float step: numpy's transcendental functions
    may round differently on another machine)."""
    mi = _mitsuba()
    if not path.is_file():
        return "missing"
    have = np.array(mi.Bitmap(str(path)))
    if have.shape != pixels.shape:
        return f"size {have.shape} instead of {pixels.shape}"
    if pixels.dtype == np.uint8:
        diff = np.abs(have.astype(np.int32) - pixels.astype(np.int32)).max()
        return None if diff <= 1 else f"pixels differ by up to {diff} levels"
    want = pixels.astype(np.float16).astype(np.float64)
    have = have.astype(np.float64)
    step = np.abs(want) * 2.0 ** -10 + 2.0 ** -24
    bad = np.abs(have - want) > step * 1.01
    return None if not bad.any() else f"{int(bad.sum())} values differ by more than a half-float step"


def _t(scale=None, rotate=None, translate=None, pre: str = "") -> str:
    """A to_world: pre, scale, rotate (axis, degrees), translate, then $scale."""
    out = pre
    if scale is not None:
        sx, sy, sz = scale if isinstance(scale, tuple) else (scale,) * 3
        out += f'<scale x="{sx:g}" y="{sy:g}" z="{sz:g}"/>'
    if rotate is not None:
        (ax, ay, az), angle = rotate
        out += f'<rotate x="{ax:g}" y="{ay:g}" z="{az:g}" angle="{angle:g}"/>'
    if translate is not None:
        out += f'<translate x="{translate[0]:g}" y="{translate[1]:g}" z="{translate[2]:g}"/>'
    return f'<transform name="to_world">{out}<scale value="$scale"/></transform>'


def _bitmap(name: str, file: str, extra: str = "") -> str:
    return (f'<texture type="bitmap" name="{name}"><string name="filename" value="{file}"/>'
            f'{extra}</texture>')


#: (centre x, y) on the ground of the columns (radius 0.3, ground to z = 3)
WORLD_COLUMNS = ((5.0, 2.3), (-4.2, 4.6), (1.0, -5.9))
GROUND_Z = -2.0


def world_geometry_xml() -> str:
    """The world's content (included by every ``world_*.xml``)."""
    g = GROUND_Z
    c0, c1 = GROUND_COLOURS
    rgb = lambda c: ", ".join(f"{v:.6g}" for v in c)   # noqa: E731
    sun_dir, sun_e = sun_light()
    out = ['<scene version="3.0.0">',
           '    <!-- The world: everything in the mirror frame (focus at the origin,',
           '         axis +z, semi-latus rectum 1), the ground at z = -2, scaled by',
           '         $scale; the sky is at infinity.  Nothing stands above z = -1 within',
           '         |x|, |y| < 2.42, where the orthographic rays of world_shape.xml pass',
           '         the mirror.  Written by make_scenes.py. -->',
           '    <default name="scale" value="1"/>',
           '    <!-- the sky: textures/world_sky.exr, lat-long, its +y made +z, with the',
           f'         sun\'s disk at azimuth {SUN_AZIMUTH:g}, elevation {SUN_ELEVATION:g} degrees -->',
           '    <emitter type="envmap" id="sky">',
           '        <string name="filename" value="textures/world_sky.exr"/>',
           '        <transform name="to_world"><rotate x="1" y="0" z="0" angle="90"/></transform>',
           '    </emitter>',
           f'    <!-- the rest of the sun\'s light ({SUN_IRRADIANCE:g} in all, the disk included) -->',
           '    <emitter type="directional" id="sun">',
           f'        <vector name="direction" x="{sun_dir[0]:.9g}" y="{sun_dir[1]:.9g}" z="{sun_dir[2]:.9g}"/>',
           f'        <rgb name="irradiance" value="{rgb(sun_e)}"/>',
           '    </emitter>',
           f'    <!-- the ground: {2 * GROUND_HALF:g} x {2 * GROUND_HALF:g}, tiles of 1 x 1 -->',
           '    <shape type="rectangle" id="ground">',
           f'        {_t(scale=GROUND_HALF, translate=(0, 0, g))}',
           '        <bsdf type="diffuse">',
           '            <texture type="checkerboard" name="reflectance">',
           f'                <rgb name="color0" value="{rgb(c0)}"/>',
           f'                <rgb name="color1" value="{rgb(c1)}"/>',
           f'                <transform name="to_uv"><scale x="{GROUND_HALF:g}" y="{GROUND_HALF:g}"/></transform>',
           '            </texture>',
           '        </bsdf>',
           '    </shape>',
           '    <!-- a brick wall, 8 wide and 4 high, 6 to the north (+y) -->',
           '    <shape type="rectangle" id="wall">',
           f'        {_t(scale=(4, 2, 1), rotate=((1, 0, 0), -90), translate=(0, 6, g + 2))}',
           '        <bsdf type="twosided"><bsdf type="diffuse">',
           f'            {_bitmap("reflectance", "textures/world_bricks.png")}',
           '        </bsdf></bsdf>',
           '    </shape>']
    for i, (x, y) in enumerate(WORLD_COLUMNS):
        out += [f'    <!-- marble column {i}, and its capital -->',
                f'    <shape type="cylinder" id="column_{i}">',
                f'        {_v("p0", (x, y, g))}',
                f'        {_v("p1", (x, y, g + 5))}',
                '        <float name="radius" value="0.3"/>',
                '        <transform name="to_world"><scale value="$scale"/></transform>',
                '        <bsdf type="diffuse">',
                f'            {_bitmap("reflectance", "textures/world_marble.png")}',
                '        </bsdf>',
                '    </shape>',
                f'    <shape type="cube" id="capital_{i}">',
                f'        {_t(scale=(0.42, 0.42, 0.12), translate=(x, y, g + 5.12))}',
                '        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.73, 0.68"/></bsdf>',
                '    </shape>']
    out += ['    <!-- a sphere with a coloured lat-long grid, a little glossy -->',
            '    <shape type="sphere" id="grid_sphere">',
            f'        <point name="center" x="3.75" y="-1.4" z="{g + 1.1:g}"/>',
            '        <float name="radius" value="1.1"/>',
            '        <transform name="to_world"><scale value="$scale"/></transform>',
            '        <bsdf type="roughplastic">',
            '            <float name="alpha" value="0.15"/>',
            f'            {_bitmap("diffuse_reflectance", "textures/world_grid.png")}',
            '        </bsdf>',
            '    </shape>',
            '    <!-- a rough gold sphere (rough enough that its glossy reflection of',
            '         the sun on the ground does not sparkle) -->',
            '    <shape type="sphere" id="gold_sphere">',
            f'        <point name="center" x="-3.5" y="-2.3" z="{g + 0.9:g}"/>',
            '        <float name="radius" value="0.9"/>',
            '        <transform name="to_world"><scale value="$scale"/></transform>',
            '        <bsdf type="roughconductor">',
            '            <string name="material" value="Au"/>',
            '            <float name="alpha" value="0.25"/>',
            '        </bsdf>',
            '    </shape>',
            '    <!-- a wooden crate, 1.4 on a side, turned 25 degrees -->',
            '    <shape type="cube" id="crate">',
            f'        {_t(scale=0.7, rotate=((0, 0, 1), 25), translate=(-3.9, 1.1, g + 0.7))}',
            '        <bsdf type="diffuse">',
            f'            {_bitmap("reflectance", "textures/world_wood.png")}',
            '        </bsdf>',
            '    </shape>',
            '    <!-- a red plastic cube, 1 on a side, turned 40 degrees -->',
            '    <shape type="cube" id="red_cube">',
            f'        {_t(scale=0.5, rotate=((0, 0, 1), 40), translate=(-1.4, -3.9, g + 0.5))}',
            '        <bsdf type="roughplastic">',
            '            <float name="alpha" value="0.3"/>',
            '            <rgb name="diffuse_reflectance" value="0.62, 0.08, 0.06"/>',
            '        </bsdf>',
            '    </shape>',
            '</scene>']
    return "\n".join(out) + "\n"


def _world_rig(text: str, rig: str, like: str, depth: int) -> str:
    """A line scene's rig over the world: the same sensor (and mirror), the
    world instead of the lines, ``path`` with ``depth``."""
    line_integrator = '<integrator type="path"><integer name="max_depth" value="3"/></integrator>'
    include = '<include filename="lines.xml"/>'
    assert text.startswith(HEADER) and text.count(line_integrator) == 1 and text.count(include) == 1
    text = text.replace(line_integrator,
                        f'<integrator type="path"><integer name="max_depth" value="{depth}"/></integrator>')
    text = text.replace(include, '<include filename="world_geometry.xml"/>')
    note = (f'    <!-- The world (world_geometry.xml: an HDR sky, textured surfaces) seen\n'
            f'         by the {rig} of {like}. -->\n')
    return HEADER + note + text[len(HEADER):]


def world_files() -> dict:
    """name -> text of the world's scene files."""
    exact = '<integrator type="path"><integer name="max_depth" value="3"/></integrator>'
    return {
        "world_geometry.xml": world_geometry_xml(),
        "world_para.xml": _world_rig(exact_rig("lines.xml", exact), "para-catadioptric rig (exact sensor)",
                                     "lines_exact.xml", WORLD_DEPTH),
        "world_hyper.xml": _world_rig(focal_exact_rig("hyper-catadioptric", HYPER),
                                      "hyper-catadioptric rig", "hyper_lines_exact.xml", WORLD_DEPTH),
        "world_ellipsoid.xml": _world_rig(focal_exact_rig("ellipsoidal", ELLIPSOID),
                                          "ellipsoidal rig", "ellipsoid_lines_exact.xml", WORLD_DEPTH),
        "world_sphere.xml": _world_rig(noncentral_exact_rig(
            "a spherical mirror of radius 1", 0.0, 1.0, SPHERE_THETA_MIN, SPHERE_CAMERA),
            "spherical rig (non-central)", "sphere_lines_exact.xml", WORLD_DEPTH),
        "world_displaced.xml": _world_rig(noncentral_exact_rig(
            "the hyper-catadioptric mirror with the camera displaced from its second focus",
            *HYPER, DISPLACED_CAMERA),
            "displaced hyper-catadioptric rig (non-central)", "displaced_lines_exact.xml", WORLD_DEPTH),
        "world_shape.xml": _world_rig(shape_rig(), "para-catadioptric rig of Mitsuba parts",
                                      "lines_shape.xml", WORLD_DEPTH + 1),
    }


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    check = argv == ["--check"]
    if argv and not check:
        print("usage: make_scenes.py [--check]", file=sys.stderr)
        return 2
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
    files.update(world_files())
    textures = world_textures()
    if check:
        stale = [name for name, text in files.items()
                 if not (HERE / name).is_file() or (HERE / name).read_bytes() != text.encode()]
        stale += [f"{name} ({why})" for name, pixels in textures.items()
                  if (why := texture_differs(HERE / name, pixels)) is not None]
        for name in stale:
            print("differs:", HERE / name)
        if not stale:
            print(f"{len(files)} scenes and {len(textures)} textures as make_scenes.py writes them")
        return 1 if stale else 0
    for name, text in files.items():
        (HERE / name).write_text(text)
        print("wrote", HERE / name)
    for name, pixels in textures.items():
        write_texture(HERE / name, pixels)
        print("wrote", HERE / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())

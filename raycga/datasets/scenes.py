"""The scenes of a dataset: shipped and any Mitsuba XML, procedural line sets
and rooms, and the rig put into them.

A dataset's scene is its *content*: shapes, emitters and, optionally, an
integrator.  An XML scene's sensors are dropped (the manifest's rig is the
camera); its integrator is used unless the manifest names one, else the
dataset's (``dataset.integrator``).  The rig is added by :func:`compose` as
the scene's one sensor (the exact path: the ``catadioptric`` sensor), or as
Mitsuba's camera and the mirror shape (the shape path,
:func:`raycga.rendering.rigs.shape_rig`); the content's shapes and emitters
are shared, not reloaded, between the scenes of several rigs.

Procedural scenes (:data:`GENERATORS`), in the mirror frame's world units,
each drawn from ``numpy.random.default_rng(seed)`` in the order its
docstring gives, so that a seed names one scene on every machine:

- ``lines`` (:class:`LineSet`): long thin emissive cylinders around the rig;
- ``room`` (:class:`Room`): a box room with diffuse walls, emissive edges and a
  ceiling light, the rig inside it.
"""
from __future__ import annotations

import math
from numbers import Integral, Real
from pathlib import Path

import mitsuba as mi
import numpy as np

from .. import _installed_package
from ..errors import RenderError, UsageError

__all__ = ["GENERATORS", "LineSet", "Room", "shipped_scene", "shipped_scenes_dir",
           "load_content", "compose", "Content"]


# ------------------------------------------------------------------ shipped scenes

def shipped_scenes_dir() -> Path:
    """The scenes shipped with raycga: the checkout's ``scenes/``, else the
    copy installed with the package (``raycga/scenes``)."""
    here = Path(__file__).resolve().parents[1]
    installed = _installed_package()
    for c in [here.parent / "scenes", here / "scenes"] + (
            [installed / "scenes"] if installed is not None else []):
        if (c / "lines.xml").is_file():
            return c
    raise UsageError(f"raycga's shipped scenes not found (looked beside {here})")


def shipped_scene(name: str) -> Path:
    """The shipped scene ``name`` (``scenes/NAME.xml``: ``lines``,
    ``room_geometry``, ``world_geometry``, or a whole scene such as
    ``lines_exact``, whose sensor is then dropped)."""
    folder = shipped_scenes_dir()
    names = sorted(p.stem for p in folder.glob("*.xml"))
    if not isinstance(name, str) or name not in names:
        raise UsageError(f"no shipped scene {name!r} (shipped: {', '.join(names)})")
    return folder / f"{name}.xml"


# ------------------------------------------------------------------ procedural scenes

def _interval(params, key, lo=-math.inf, positive=False):
    v = params[key]
    if not (isinstance(v, (list, tuple)) and len(v) == 2
            and all(isinstance(x, Real) and not isinstance(x, bool) for x in v)):
        raise ValueError(f"{key}: expected [low, high], got {v!r}")
    a, b = float(v[0]), float(v[1])
    if not (math.isfinite(a) and math.isfinite(b) and a <= b):
        raise ValueError(f"{key}: expected finite [low, high] with low <= high, got {v!r}")
    if a < lo or (positive and not a > 0):
        raise ValueError(f"{key}: must be {'> 0' if positive else f'>= {lo:g}'} (got {v!r})")
    return [a, b]


def _number(params, key, positive=True):
    v = params[key]
    if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(float(v)) or \
            (positive and not float(v) > 0):
        raise ValueError(f"{key}: expected a {'positive ' if positive else ''}number, got {v!r}")
    return float(v)


def _count(params, key, lo, hi):
    v = params[key]
    if isinstance(v, bool) or not isinstance(v, Integral) or not lo <= v <= hi:
        raise ValueError(f"{key}: expected an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def _emissive(radiance: float) -> dict:
    return {"type": "area", "radiance": {"type": "rgb", "value": float(radiance)}}


def _cylinder(p0, p1, radius, radiance) -> dict:
    return {"type": "cylinder", "p0": [float(v) for v in p0], "p1": [float(v) for v in p1],
            "radius": float(radius), "emitter": _emissive(radiance)}


class LineSet:
    """Straight lines around the rig: ``count`` emissive cylinders.

    For each line in turn, from ``default_rng(seed)``: its direction's
    azimuth, uniform in [0, 360) degrees; its distance from the z axis (the
    rig's axis at the identity pose), uniform in ``distance``; the height of
    its closest point, uniform in ``height``; its slant (elevation of its
    direction), uniform in ``[-slant_deg[1], -slant_deg[0]] U [slant_deg[0],
    slant_deg[1]]`` (a sign draw, then the magnitude); its radius, uniform in
    ``radius``.  Each is ``length`` long, centred on its closest point, with
    ``radiance`` (rgb).  The defaults fit the shipped rigs at scale 1 (the
    para rig sees 45 degrees above its horizon).

    >>> d = LineSet.build(LineSet.check({"seed": 3, "count": 2}))
    >>> sorted(d), d["line_00"]["type"]
    (['line_00', 'line_01'], 'cylinder')
    >>> LineSet.build(LineSet.check({"seed": 3, "count": 2})) == d
    True
    """

    PARAMS = {"seed": 0, "count": 10, "distance": [2.5, 8.0], "height": [-3.0, 5.0],
              "slant_deg": [0.0, 30.0], "radius": [0.03, 0.07], "length": 80.0,
              "radiance": 1.0}
    #: parameters that are [low, high] pairs (one value in a manifest)
    VECTORS = {"distance": 2, "height": 2, "slant_deg": 2, "radius": 2}

    @classmethod
    def check(cls, given: dict) -> dict:
        """The parameters with their defaults, checked (``ValueError`` naming one)."""
        p = {**cls.PARAMS, **given}
        out = {"seed": _count(p, "seed", 0, 2 ** 63 - 1), "count": _count(p, "count", 1, 10000),
               "distance": _interval(p, "distance", positive=True),
               "height": _interval(p, "height"), "slant_deg": _interval(p, "slant_deg", 0.0),
               "radius": _interval(p, "radius", positive=True),
               "length": _number(p, "length"), "radiance": _number(p, "radiance")}
        if out["slant_deg"][1] >= 90.0:
            raise ValueError(f"slant_deg: must be below 90 (got {p['slant_deg']!r})")
        return out

    @staticmethod
    def build(p: dict) -> dict:
        """The scene entries (Mitsuba dicts, plain values) of checked parameters."""
        rng = np.random.default_rng(p["seed"])
        out = {}
        for i in range(p["count"]):
            phi = rng.uniform(0.0, 2.0 * math.pi)
            dist = rng.uniform(*p["distance"])
            z = rng.uniform(*p["height"])
            sign = 1.0 if rng.uniform() < 0.5 else -1.0
            slant = math.radians(sign * rng.uniform(*p["slant_deg"]))
            radius = rng.uniform(*p["radius"])
            u = np.array([math.cos(phi) * math.cos(slant), math.sin(phi) * math.cos(slant),
                          math.sin(slant)])
            c = np.array([-math.sin(phi) * dist, math.cos(phi) * dist, z])
            out[f"line_{i:02d}"] = _cylinder(c - 0.5 * p["length"] * u,
                                             c + 0.5 * p["length"] * u, radius, p["radiance"])
        return out


def _frame(centre, a, b) -> list:
    """The ``to_world`` of Mitsuba's ``rectangle`` ([-1, 1]^2 at z = 0, normal
    +z) with half-axes ``a``, ``b`` at ``centre``: its normal is a x b."""
    n = np.cross(a, b)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = a, b, n / np.linalg.norm(n), centre
    return M.tolist()


class Room:
    """A box room around the rig: diffuse walls (their normals inward), an
    emissive cylinder along each of the 12 edges (set in by ``edge_inset``
    from both walls), and a square ceiling light above the rig.

    From ``default_rng(seed)``, in turn: the width (x) uniform in ``width``,
    the depth (y) in ``depth``, the floor's height in ``floor``, the ceiling's
    in ``ceiling``, the room centre's x and y offsets uniform in
    ``[-offset, offset]``, and the walls' grey albedo uniform in ``albedo``.

    >>> d = Room.build(Room.check({"seed": 1}))
    >>> len([k for k in d if k.startswith("wall")]), len([k for k in d if k.startswith("edge")])
    (6, 12)
    """

    PARAMS = {"seed": 0, "width": [6.0, 10.0], "depth": [6.0, 12.0], "floor": [-2.5, -1.5],
              "ceiling": [2.0, 3.5], "offset": 0.5, "albedo": [0.15, 0.35],
              "edge_radius": 0.025, "edge_inset": 0.25, "edge_radiance": 4.0,
              "light_radiance": 6.0, "light_size": 0.8}
    VECTORS = {"width": 2, "depth": 2, "floor": 2, "ceiling": 2, "albedo": 2}

    @classmethod
    def check(cls, given: dict) -> dict:
        p = {**cls.PARAMS, **given}
        out = {"seed": _count(p, "seed", 0, 2 ** 63 - 1),
               "width": _interval(p, "width", positive=True),
               "depth": _interval(p, "depth", positive=True), "floor": _interval(p, "floor"),
               "ceiling": _interval(p, "ceiling"), "offset": _number(p, "offset", False),
               "albedo": _interval(p, "albedo", 0.0), "edge_radius": _number(p, "edge_radius"),
               "edge_inset": _number(p, "edge_inset"),
               "edge_radiance": _number(p, "edge_radiance"),
               "light_radiance": _number(p, "light_radiance"),
               "light_size": _number(p, "light_size")}
        if not out["floor"][1] < 0.0 < out["ceiling"][0]:
            raise ValueError("floor: the floor must lie below the rig (z < 0) and the ceiling "
                             f"above it (got floor {out['floor']}, ceiling {out['ceiling']})")
        if out["albedo"][1] > 1.0:
            raise ValueError(f"albedo: must be within [0, 1] (got {out['albedo']})")
        if out["offset"] < 0.0 or 2 * (out["offset"] + out["edge_inset"]) >= min(
                out["width"][0], out["depth"][0]):
            raise ValueError("offset: the rig must stay inside the room (2 (offset + "
                             "edge_inset) < the smallest width and depth)")
        return out

    @staticmethod
    def build(p: dict) -> dict:
        rng = np.random.default_rng(p["seed"])
        wx, wy = rng.uniform(*p["width"]), rng.uniform(*p["depth"])
        z0, z1 = rng.uniform(*p["floor"]), rng.uniform(*p["ceiling"])
        cx, cy = rng.uniform(-p["offset"], p["offset"], size=2)
        albedo = rng.uniform(*p["albedo"])
        x0, x1, y0, y1 = cx - wx / 2, cx + wx / 2, cy - wy / 2, cy + wy / 2
        hx, hy, hz, zc = wx / 2, wy / 2, (z1 - z0) / 2, (z0 + z1) / 2
        X, Y, Z = np.eye(3)
        walls = [((cx, cy, z0), hx * X, hy * Y), ((cx, cy, z1), hy * Y, hx * X),
                 ((x0, cy, zc), hy * Y, hz * Z), ((x1, cy, zc), hz * Z, hy * Y),
                 ((cx, y0, zc), hz * Z, hx * X), ((cx, y1, zc), hx * X, hz * Z)]
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": float(albedo)}}
        out = {f"wall_{i}": {"type": "rectangle", "to_world": _frame(np.array(c), a, b),
                             "bsdf": bsdf} for i, (c, a, b) in enumerate(walls)}
        g = p["edge_inset"]
        a0, a1, b0, b1, c0, c1 = x0 + g, x1 - g, y0 + g, y1 - g, z0 + g, z1 - g
        edges = []
        for z in (c0, c1):
            edges += [((a0, b0, z), (a1, b0, z)), ((a0, b1, z), (a1, b1, z)),
                      ((a0, b0, z), (a0, b1, z)), ((a1, b0, z), (a1, b1, z))]
        edges += [((x, y, c0), (x, y, c1)) for x in (a0, a1) for y in (b0, b1)]
        for i, (e0, e1) in enumerate(edges):
            out[f"edge_{i:02d}"] = _cylinder(e0, e1, p["edge_radius"], p["edge_radiance"])
        s = p["light_size"]
        out["ceiling_light"] = {"type": "rectangle",
                                "to_world": _frame(np.array([0.0, 0.0, z1 - 0.01]), s * Y, s * X),
                                "emitter": _emissive(p["light_radiance"])}
        return out


#: The procedural scenes a manifest may name (``procedural = "lines"``).
GENERATORS = {"lines": LineSet, "room": Room}


# ------------------------------------------------------------------ Mitsuba

class Content:
    """A scene's content, loaded: its shapes, its emitters that belong to no
    shape (environment, directional, point lights) and its integrator (or
    ``None``)."""

    def __init__(self, scene):
        self.shapes = list(scene.shapes())
        self.emitters = [e for e in scene.emitters() if e.get_shape() is None]
        self.integrator = scene.integrator()
        self._scene = scene              # keeps every object alive


def _transforms(entries: dict) -> dict:
    """Plain ``to_world`` matrices of procedural entries as Mitsuba transforms."""
    out = {}
    for k, v in entries.items():
        v = dict(v)
        if "to_world" in v:
            v["to_world"] = mi.ScalarTransform4f(v["to_world"])
        out[k] = v
    return out


def load_content(scene: dict, path: str | None = None) -> Content:
    """Load the content of a scene (the ``scene`` identity of a frame
    specification; ``path`` the XML file for an XML scene), in the current
    variant; :class:`~raycga.errors.RenderError` naming the scene if Mitsuba
    refuses it."""
    if scene["kind"] == "procedural":
        gen = GENERATORS[scene["source"]]
        entries = _transforms(gen.build(scene["params"]))
        try:
            return Content(mi.load_dict({"type": "scene", **entries}))
        except Exception as e:          # Mitsuba's plain exceptions
            raise RenderError(f"procedural scene '{scene['id']}': {str(e).strip()}") from e
    if path is None or not Path(path).is_file():
        raise RenderError(f"scene '{scene['id']}': file '{path}' not found")
    try:
        loaded = mi.load_file(str(path), **{k: str(v).lower() if isinstance(v, bool) else str(v)
                                            for k, v in scene["params"].items()})
    except Exception as e:
        raise RenderError(f"cannot load scene '{path}': {str(e).strip()}") from e
    return Content(loaded)


def compose(content: Content, integrator, parts: dict):
    """A Mitsuba scene of ``content`` with ``parts`` (``{"sensor": ...}``, and
    ``"mirror"`` on the shape path) and ``integrator`` (a dict or a loaded
    integrator; ``None``: Mitsuba's default)."""
    d = {"type": "scene", **parts}
    if integrator is not None:
        d["integrator"] = integrator
    for i, s in enumerate(content.shapes):
        d[f"content_shape_{i:04d}"] = s
    for i, e in enumerate(content.emitters):
        d[f"content_emitter_{i:04d}"] = e
    try:
        return mi.load_dict(d)
    except Exception as e:
        raise RenderError(f"cannot put the rig into the scene: {str(e).strip()}") from e

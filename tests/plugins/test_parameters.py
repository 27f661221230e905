"""Writable parameters through ``mi.traverse`` and the doubles they carry (issue #11).

The conic mirror shapes (``paraboloid``, ``spheroid``, ``hyperboloid``) and the
``catadioptric`` sensor expose their parameters as the doubles they compute
with, writable: ``params[k] = v; params.update()`` re-derives the plugin with
the constructor's checks.  Each change is held to a plugin loaded afresh with
the new value: a seeded grid of rays must meet the updated mirror in a scene
exactly as it meets the fresh one (hits, ``t``, normals; the scene rebuilds
its acceleration structure), and the updated sensor must sample exactly the
fresh sensor's rays.  A refused value raises an error naming the parameter
and the value and leaves the plugin as it was.  The read-backs, the camera
files and the trajectory's camera model carry the scene file's doubles,
compared with the numbers parsed from the XML text.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi
from sensor_helpers import load_sensor, sample_rays
from shape_helpers import trace

from raycga.animation.trajectory import camera_model
from raycga.cameras import camera_files
from raycga.rendering import scene as S

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
NAN, INF = float("nan"), float("inf")


def matrix(angle_deg=20.0, axis=(0.3, -0.5, 1.0), translation=(0.4, -0.2, 0.7), scale=1.5):
    """A rigid motion times a uniform scale, as a 4 x 4 list (float32-exact)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = math.radians(angle_deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    M = np.eye(4)
    M[:3, :3] = scale * (np.eye(3) + math.sin(t) * K + (1 - math.cos(t)) * K @ K)
    M[:3, 3] = translation
    return M.astype(np.float32).astype(np.float64).tolist()


SHEAR = [[1, 0.3, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def as_load_value(key, value):
    """A written value as load_dict takes it."""
    return mi.ScalarTransform4f(value) if key == "to_world" else value


def write(params, changes, prefix=""):
    """Write ``changes`` through ``params`` (a transform as the parameter's own type)."""
    for k, v in changes.items():
        key = prefix + k
        params[key] = type(params[key])(v) if k == "to_world" else v
    params.update()


def readback(params, prefix=""):
    """The plugin's parameters as read back (transforms as float64 matrices)."""
    out = {}
    for k in params.keys():
        if not k.startswith(prefix) or "." in k[len(prefix):]:
            continue
        v = params[k]
        if k.endswith("to_world"):
            v = np.array(v.matrix, dtype=np.float64).reshape(4, 4)
        elif not isinstance(v, (bool, float, int)):
            v = np.array(v, dtype=np.float64).ravel()
        out[k[len(prefix):]] = v
    return out


def assert_same_readback(a, b):
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


# ---------------------------------------------------------------- the shapes

def shape_scene(plugin, params):
    shape = {"type": plugin, **{k: as_load_value(k, v) for k, v in params.items()}}
    return mi.load_dict({"type": "scene", "mirror": shape})


def shape_rays(*scenes, seed=3, n=1000):
    """A seeded grid of rays through the union of the scenes' bounding boxes
    (grown by a tenth), from 4 box sizes away."""
    lo = np.min([np.array(s.bbox().min, dtype=np.float64) for s in scenes], axis=0)
    hi = np.max([np.array(s.bbox().max, dtype=np.float64) for s in scenes], axis=0)
    size = float(np.max(hi - lo))
    rng = np.random.default_rng(seed)
    target = rng.uniform(lo - 0.1 * size, hi + 0.1 * size, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return target - 4.0 * size * d, d


def hits(scene, rays):
    o, d = rays
    out = trace(scene, o, d)
    v = out["valid"]
    return v, np.where(v, out["t"], np.inf), np.where(v[:, None], out["n"], 0.0)


def assert_same_hits(a, b):
    for name, x, y in zip(("hits", "t", "normals"), a, b):
        np.testing.assert_array_equal(x, y, err_msg=name)


SHAPE_CASES = [
    ("paraboloid", {}, {"semi_latus_rectum": 2.0}),
    ("paraboloid", {}, {"theta_min": 30.0}),
    ("paraboloid", {"theta_min": 30.0}, {"theta_max": 120.0}),
    ("paraboloid", {}, {"to_world": matrix()}),
    ("spheroid", {}, {"eccentricity": 0.8}),
    ("spheroid", {}, {"semi_latus_rectum": 0.6}),
    ("spheroid", {"eccentricity": 0.3}, {"theta_min": 0.0}),          # closed at the far vertex
    ("spheroid", {"flip_normals": True}, {"theta_max": 120.0}),
    ("spheroid", {}, {"to_world": matrix(-40.0, scale=0.7), "eccentricity": 0.2}),
    ("hyperboloid", {}, {"eccentricity": 3.0}),            # theta_min follows its default rule
    ("hyperboloid", {"theta_min": 100.0}, {"eccentricity": 1.5}),     # a given theta_min stays
    # valid together only: theta_min 55 is inside the asymptotes of eccentricity 2
    ("hyperboloid", {"theta_min": 70.0}, {"eccentricity": 1.5, "theta_min": 55.0}),
    ("hyperboloid", {}, {"semi_latus_rectum": 0.3}),
    ("hyperboloid", {}, {"theta_min": 120.0, "theta_max": 170.0}),
]


@pytest.mark.parametrize("plugin,base,change", SHAPE_CASES,
                         ids=[f"{p}-{'-'.join(c)}" for p, _, c in SHAPE_CASES])
def test_shape_parameter_change_is_a_fresh_load(variant, plugin, base, change):
    scene = shape_scene(plugin, base)
    fresh = shape_scene(plugin, {**base, **change})
    rays = shape_rays(scene, fresh)
    before = hits(scene, rays)
    params = mi.traverse(scene)
    for k in change:
        assert not params.flags("mirror." + k) & int(mi.ParamFlags.ReadOnly), k
    write(params, change, "mirror.")
    now, want = hits(scene, rays), hits(fresh, rays)
    assert want[0].sum() > 20, "the ray grid must meet the mirror"
    assert not np.array_equal(now[1], before[1]), "the change must change the hits"
    assert_same_hits(now, want)
    assert_same_readback(readback(mi.traverse(scene), "mirror."),
                         readback(mi.traverse(fresh), "mirror."))
    assert scene.bbox() == fresh.bbox()
    area = [np.array(s.shapes()[0].surface_area()).item() for s in (scene, fresh)]
    assert area[0] == area[1]


def test_shape_to_world_is_flagged_as_the_spheres(variant):
    """Mitsuba 3.9.1's ``sphere`` flags ``to_world`` Differentiable | Discontinuous
    (src/shapes/sphere.cpp); the mirror parameters are plain doubles."""
    sphere = mi.traverse(mi.load_dict({"type": "sphere"}))
    for plugin in ("paraboloid", "spheroid", "hyperboloid"):
        p = mi.traverse(mi.load_dict({"type": plugin}))
        assert p.flags("to_world") == sphere.flags("to_world"), plugin
        assert p.flags("to_world") & int(mi.ParamFlags.Discontinuous)
        assert not p.flags("to_world") & int(mi.ParamFlags.NonDifferentiable)
        for k in ("eccentricity", "semi_latus_rectum", "theta_min", "theta_max"):
            assert type(p[k]) is float, k
            assert p.flags(k) == int(mi.ParamFlags.NonDifferentiable), k


SHAPE_BAD = [
    ("paraboloid", {}, {"eccentricity": 1.5}, "eccentricity"),
    ("paraboloid", {}, {"eccentricity": 0.5}, "eccentricity"),
    ("spheroid", {}, {"eccentricity": 1.0}, "eccentricity"),
    ("spheroid", {}, {"eccentricity": -0.1}, "eccentricity"),
    ("spheroid", {}, {"eccentricity": NAN}, "eccentricity"),
    ("hyperboloid", {}, {"eccentricity": 1.0}, "eccentricity"),
    ("hyperboloid", {}, {"eccentricity": 0.5}, "eccentricity"),
    ("hyperboloid", {}, {"eccentricity": INF}, "eccentricity"),
    # theta_min 70 is inside the asymptotes of eccentricity 4 (75.5 degrees)
    ("hyperboloid", {"theta_min": 70.0}, {"eccentricity": 4.0}, "theta_min"),
    ("spheroid", {}, {"semi_latus_rectum": 0.0}, "semi_latus_rectum"),
    ("hyperboloid", {}, {"semi_latus_rectum": -1.0}, "semi_latus_rectum"),
    ("paraboloid", {}, {"semi_latus_rectum": INF}, "semi_latus_rectum"),
    ("hyperboloid", {}, {"theta_min": 50.0}, "theta_min"),           # below acos(1/2)
    ("paraboloid", {}, {"theta_min": 0.0}, "theta_min"),
    ("spheroid", {}, {"theta_min": -1.0}, "theta_min"),
    ("spheroid", {}, {"theta_min": 180.0}, "theta_min"),             # not below theta_max
    ("spheroid", {}, {"theta_max": 181.0}, "theta_max"),
    ("paraboloid", {}, {"theta_max": 30.0}, "theta_max"),            # below theta_min
    ("hyperboloid", {}, {"theta_max": NAN}, "theta_max"),
    ("spheroid", {}, {"to_world": SHEAR}, "to_world"),
    ("hyperboloid", {}, {"to_world": SHEAR}, "to_world"),
]


def message_names(message, key, changes):
    assert f"'{key}'" in message or f"{key} =" in message, message
    for v in changes.values():
        if isinstance(v, float):
            assert f"{v:g}" in message, (v, message)


@pytest.mark.parametrize("plugin,base,change,key", SHAPE_BAD,
                         ids=[f"{p}-{list(c.items())}" for p, _, c, _ in SHAPE_BAD])
def test_shape_refuses_a_bad_value_and_stays_as_it_was(variant, plugin, base, change, key):
    scene = shape_scene(plugin, base)
    good = {"semi_latus_rectum": 1.25}
    fresh_good = shape_scene(plugin, {**base, **good})
    rays = shape_rays(scene, fresh_good)
    params = mi.traverse(scene)
    before, before_params = hits(scene, rays), readback(params, "mirror.")
    assert before[0].sum() > 20, "the ray grid must meet the mirror"
    with pytest.raises(RuntimeError) as e:
        write(params, change, "mirror.")
    message_names(str(e.value), key, change)
    assert plugin in str(e.value)
    assert_same_readback(readback(mi.traverse(scene), "mirror."), before_params)
    assert_same_hits(hits(scene, rays), before)
    assert_same_hits(hits(shape_scene(plugin, base), rays), before)
    # the same SceneParameters take a good value afterwards
    write(params, good, "mirror.")
    assert_same_hits(hits(scene, rays), hits(fresh_good, rays))


# ---------------------------------------------------------------- the sensor

W, H = 40, 30
PARA = {"camera": "orthographic", "theta_min": 45.0}
HYPER = {"camera": "perspective", "eccentricity": 1.5,
         "semi_latus_rectum": 0.41666666666666669, "theta_min": 70.0}
ELLIPSOID = {"camera": "perspective", "eccentricity": 0.5, "semi_latus_rectum": 0.75,
             "theta_min": 90.0}
SPHERE = {"camera": "perspective", "eccentricity": 0.0, "theta_min": 100.0,
          "camera_position": [0.0, 0.0, -4.0]}


def sensor(params):
    p = dict(params)
    tw = p.pop("to_world", None)
    return load_sensor(tw, W, H, **p)


def film_positions(seed=5, n=300):
    return np.random.default_rng(seed).uniform(0.0, 1.0, (n, 2))


def rays(cam):
    return sample_rays(cam, film_positions())


def assert_same_rays(a, b):
    for name, x, y in zip(("o", "d", "weight"), a, b):
        np.testing.assert_array_equal(x, y, err_msg=name)


SENSOR_CASES = [
    ("para", PARA, {"semi_latus_rectum": 2.0}),           # the default width follows
    ("para", PARA, {"theta_min": 30.0}),
    ("para", PARA, {"width": 3.0}),
    ("para", PARA, {"theta_max": 150.0}),
    ("para", PARA, {"eccentricity": 1.2}),                # non-central, the double path
    ("para", PARA, {"to_world": matrix()}),
    ("hyper", HYPER, {"eccentricity": 2.0}),              # camera_position and fov follow
    ("hyper", HYPER, {"semi_latus_rectum": 0.5}),
    ("hyper", HYPER, {"theta_min": 80.0}),                # the default fov follows
    ("hyper", HYPER, {"theta_max": 150.0}),
    ("hyper", HYPER, {"fov": 60.0}),
    ("hyper", HYPER, {"camera_position": [0.05, -0.03, -1.1]}),
    ("hyper", {**HYPER, "fov": 90.0}, {"eccentricity": 1.8}),   # a given fov stays
    ("hyper", HYPER, {"to_world": matrix(75.0, scale=0.3)}),
    ("ellipsoid", ELLIPSOID, {"eccentricity": 0.6}),
    ("ellipsoid", ELLIPSOID, {"camera_position": [0.0, 0.0, 0.9]}),
    ("ellipsoid", ELLIPSOID, {"fov": 70.0, "semi_latus_rectum": 1.0}),
    ("sphere", SPHERE, {"semi_latus_rectum": 0.5}),       # a given camera_position stays
    ("sphere", SPHERE, {"camera_position": [0.2, 0.0, -3.0]}),
]


@pytest.mark.parametrize("rig,base,change", SENSOR_CASES,
                         ids=[f"{r}-{'-'.join(c)}" for r, _, c in SENSOR_CASES])
def test_sensor_parameter_change_is_a_fresh_load(variant, rig, base, change):
    cam = sensor(base)
    before = rays(cam)
    params = mi.traverse(cam)
    for k in change:
        assert not params.flags(k) & int(mi.ParamFlags.ReadOnly), k
    write(params, change)
    fresh = sensor({**base, **change})
    now, want = rays(cam), rays(fresh)
    assert (want[2] > 0).sum() > 30, "the film positions must see the mirror"
    assert not all(np.array_equal(a, b) for a, b in zip(now, before)), \
        "the change must change the rays"
    assert_same_rays(now, want)
    assert_same_readback(readback(mi.traverse(cam)), readback(mi.traverse(fresh)))


def on_the_hyperboloid(theta_deg=120.0):
    a, ell = HYPER["eccentricity"], HYPER["semi_latus_rectum"]
    t = math.radians(theta_deg)
    r = ell / (1.0 - a * math.cos(t))
    return [r * math.sin(t), 0.0, r * math.cos(t)]


SENSOR_BAD = [
    (PARA, {"width": 0.0}, "width"),
    (PARA, {"width": -1.0}, "width"),
    (PARA, {"width": NAN}, "width"),
    (PARA, {"semi_latus_rectum": 0.0}, "semi_latus_rectum"),
    (PARA, {"theta_min": 0.0}, "theta_min"),
    (PARA, {"theta_max": 30.0}, "theta_max"),
    (PARA, {"to_world": SHEAR}, "to_world"),
    (HYPER, {"eccentricity": -0.5}, "eccentricity"),
    (HYPER, {"eccentricity": 3.0}, "theta_min"),         # 70 is inside its asymptotes
    # the default camera_position, the second focus, is at infinity for eccentricity 1
    (HYPER, {"eccentricity": 1.0}, "camera_position"),
    (HYPER, {"fov": 0.0}, "fov"),
    (HYPER, {"fov": 180.0}, "fov"),
    (HYPER, {"fov": NAN}, "fov"),
    (HYPER, {"theta_min": 45.0}, "theta_min"),
    (HYPER, {"camera_position": [0.0, 0.0, 0.0]}, "camera_position"),   # the plane z = 0
    (HYPER, {"camera_position": on_the_hyperboloid()}, "camera_position"),
    (HYPER, {"camera_position": [30.0, 0.0, -5.0], "fov": 10.0}, "camera_position"),  # unseen
    (HYPER, {"to_world": SHEAR}, "to_world"),
    (SPHERE, {"camera_position": [0.0, 0.0, INF]}, "camera_position"),
]


@pytest.mark.parametrize("base,change,key", SENSOR_BAD,
                         ids=[f"{b['camera'][:5]}-{list(c.items())}" for b, c, _ in SENSOR_BAD])
def test_sensor_refuses_a_bad_value_and_stays_as_it_was(variant, base, change, key):
    cam = sensor(base)
    params = mi.traverse(cam)
    before, before_params = rays(cam), readback(params)
    with pytest.raises(RuntimeError) as e:
        write(params, change)
    message_names(str(e.value), key, change)
    assert "catadioptric" in str(e.value)
    assert_same_readback(readback(mi.traverse(cam)), before_params)
    assert_same_rays(rays(cam), before)
    assert_same_rays(rays(sensor(base)), before)
    good = {"theta_max": 160.0}
    write(params, good)
    assert_same_rays(rays(cam), rays(sensor({**base, **good})))


def test_sensor_camera_kind_is_read_only(variant):
    """``perspective`` decides which camera parameters there are: fixed at load."""
    for base in (PARA, HYPER):
        p = mi.traverse(sensor(base))
        assert p.flags("perspective") & int(mi.ParamFlags.ReadOnly)
        with pytest.raises(Exception, match="Read-Only"):
            p["perspective"] = not p["perspective"]


# ------------------------------------------------ the scene file's doubles

def xml_element(path: Path, tag: str, plugin: str) -> dict:
    """The ``float`` and ``point`` properties of the first ``<tag type="plugin">``
    of a scene file, parsed from its text: {name: float or [x, y, z]}."""
    text = path.read_text()
    m = re.search(rf'<{tag} type="{plugin}"[^>]*>(.*?)</{tag}>', text, re.S)
    assert m, (path, plugin)
    body = m.group(1)
    out = {n: float(v) for n, v in re.findall(r'<float name="(\w+)" value="([^"]+)"/>', body)}
    for n, x, y, z in re.findall(
            r'<point name="(\w+)" x="([^"]+)" y="([^"]+)" z="([^"]+)"/>', body):
        out[n] = [float(x), float(y), float(z)]
    return out


def load_scene_file(path, **params):
    return mi.load_file(str(path), res="48", spp="1", **{k: str(v) for k, v in params.items()})


SENSOR_FILES = ["hyper_lines_exact.xml", "displaced_lines_exact.xml",
                "ellipsoid_lines_exact.xml", "lines_exact.xml", "sphere_lines_exact.xml"]


@pytest.mark.parametrize("name", SENSOR_FILES)
def test_traverse_reads_back_the_scene_files_doubles(variant, name):
    xml = xml_element(SCENES / name, "sensor", "catadioptric")
    assert xml, name
    p = mi.traverse(load_scene_file(SCENES / name).sensors()[0])
    for k, v in xml.items():
        got = p[k] if isinstance(v, float) else np.array(p[k], dtype=np.float64).ravel().tolist()
        assert got == v, (k, got, v)


def test_the_hyperboloid_shape_reads_back_the_scene_files_doubles(variant):
    path = SCENES / "hyper_lines_shape.xml"
    xml = xml_element(path, "shape", "hyperboloid")
    assert xml["semi_latus_rectum"] == 0.41666666666666669
    mirror = [s for s in load_scene_file(path).shapes() if s.class_name() == "Hyperboloid"][0]
    p = mi.traverse(mirror)
    for k, v in xml.items():
        assert p[k] == v, k
    assert p["semi_latus_rectum"] != float(np.float32(v))


def yaml_number(text, key):
    return float(re.search(rf"^{key}: (\S+)$", text, re.M).group(1))


def assert_files_carry(files, xml, W_px):
    """The camera files of a central rig hold the scene's doubles: the mirror's
    parameters exactly, and the projection's numbers computed from them."""
    js = json.loads(files[".omnidir.json"])
    cv = files[".opencv.yaml"]
    alpha = xml.get("eccentricity", 1.0)
    assert js["eccentricity"] == alpha == yaml_number(cv, "eccentricity")
    assert js["semi_latus_rectum"] == xml["semi_latus_rectum"] == \
        yaml_number(cv, "semi_latus_rectum")
    theta = [xml["theta_min"], xml["theta_max"]]
    if alpha >= 1.0:                      # a convex mirror: its own polar angles
        assert js["theta_view_deg"] == theta
    else:                                 # the ellipsoid is seen through the focus: opposite
        assert js["theta_view_deg"] == pytest.approx([180.0 - theta[1], 180.0 - theta[0]],
                                                     rel=1e-15, abs=1e-13)
    # xi = 2 alpha / (1 + alpha^2) for every central rig (the unified model of the conic)
    xi = 2.0 * alpha / (1.0 + alpha * alpha)
    assert js["xi"] == pytest.approx(xi, rel=1e-15, abs=0)
    intrinsics = re.search(r"^ +intrinsics: \[([^\]]+)\]", files[".kalibr.yaml"], re.M).group(1)
    assert float(intrinsics.split(",")[0]) == js["xi"]
    if "fov" in xml:
        # the pinhole's focal length f = (W / 2) / tan(fov / 2) px, and the unified
        # model's gamma = f (psi - xi) (Barreto & Araujo), psi - xi = l / sqrt(d^2 + l^2)
        # = |1 - alpha^2| / (1 + alpha^2) for the foci d = 2 alpha l / |1 - alpha^2| apart
        f = W_px / 2.0 / math.tan(math.radians(xml["fov"]) / 2.0)
        gamma = f * abs(1.0 - alpha * alpha) / (1.0 + alpha * alpha)
        assert js["gamma"] == pytest.approx(gamma, rel=1e-14, abs=0)
    if "width" in xml:                    # the orthographic camera: gamma = W ell / width
        f = W_px * xml["semi_latus_rectum"] / xml["width"]
        assert js["gamma"] == pytest.approx(f, rel=1e-14, abs=0)


@pytest.mark.parametrize("name", ["hyper_lines_exact.xml", "ellipsoid_lines_exact.xml",
                                  "lines_exact.xml"])
def test_camera_files_carry_the_scene_files_doubles(variant, name):
    xml = xml_element(SCENES / name, "sensor", "catadioptric")
    files = camera_files(S.rig(load_scene_file(SCENES / name)))
    assert_files_carry(files, xml, 48)


def test_camera_files_of_a_shape_rig_carry_the_mirrors_doubles(variant):
    path = SCENES / "hyper_lines_shape.xml"
    xml = xml_element(path, "shape", "hyperboloid")
    assert_files_carry(camera_files(S.rig(load_scene_file(path))), xml, 48)


RIG_XML = """<scene version="3.0.0">
    <sensor type="catadioptric">
        <string name="camera" value="{camera}"/>
        {floats}
        <film type="hdrfilm">
            <integer name="width" value="64"/>
            <integer name="height" value="48"/>
        </film>
    </sensor>
</scene>
"""


@pytest.mark.parametrize("camera,values", [
    ("perspective", {"eccentricity": "1.7320508075688772", "semi_latus_rectum": "0.3333333333333333",
                     "theta_min": "64.123456789012345", "theta_max": "179.99999999999997",
                     "fov": "76.426421403476397"}),
    ("perspective", {"eccentricity": "0.30000000000000004", "semi_latus_rectum": "1.1",
                     "theta_min": "95.5", "theta_max": "170.1", "fov": "33.333333333333336"}),
    ("orthographic", {"semi_latus_rectum": "0.7071067811865476", "theta_min": "33.3",
                      "theta_max": "180", "width": "4.8284271247461898"}),
])
def test_camera_files_carry_given_fov_and_width(variant, tmp_path, camera, values):
    floats = "\n        ".join(f'<float name="{k}" value="{v}"/>' for k, v in values.items())
    path = tmp_path / "rig.xml"
    path.write_text(RIG_XML.format(camera=camera, floats=floats))
    xml = xml_element(path, "sensor", "catadioptric")
    scene = mi.load_file(str(path))
    p = mi.traverse(scene.sensors()[0])
    for k, v in xml.items():
        assert p[k] == v, k
    assert_files_carry(camera_files(S.rig(scene)), xml, 64)


def test_trajectory_camera_model_carries_the_scene_files_doubles(variant):
    path = SCENES / "displaced_lines_exact.xml"
    xml = xml_element(path, "sensor", "catadioptric")
    model = camera_model(load_scene_file(path).sensors()[0])
    assert model["eccentricity"] == xml["eccentricity"]
    assert model["semi_latus_rectum"] == xml["semi_latus_rectum"]
    assert [model["theta_min_deg"], model["theta_max_deg"]] == [xml["theta_min"],
                                                                 xml["theta_max"]]
    assert model["fov_deg"] == xml["fov"]
    assert model["camera_position_local"] == xml["camera_position"]

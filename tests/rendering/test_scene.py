"""Reading the camera model back from a loaded Mitsuba scene
(:func:`raycga.rendering.scene.camera`) and writing it beside a render: held to
the rays Mitsuba itself traces, for the exact path (the ``catadioptric``
sensor) and the shape path (a mirror shape and Mitsuba's own camera)."""
from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import raycga  # noqa: F401  (before mitsuba: raycga points Dr.Jit at a usable libLLVM)
import mitsuba as mi
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.cameras import UnifiedCamera, opencv_project, sidecar_path
from raycga.errors import SceneError
from raycga.geometry import ConicMirror, second_focus
from raycga.rendering import rigs
from raycga.rendering import scene as S
from raycga.rendering.outputs import write_render_sidecar

ROOT = Path(__file__).resolve().parents[2]


def _placement(rotation, scale=1.0, translation=(0.0, 0.0, 0.0)):
    M = np.eye(4)
    M[:3, :3] = scale * np.asarray(rotation)
    M[:3, 3] = translation
    return M


def _placements(seed, scales=(1e-2, 1.0, 1e2)):
    """Tilts of 0, 25 and 90 degrees about x and two random rotations (with a
    translation), at each scale."""
    rng = np.random.default_rng(seed)
    out = []
    for s in scales:
        for name, R in (("0", np.eye(3)),
                        ("25x", Rotation.from_euler("x", 25.0, degrees=True).as_matrix()),
                        ("90x", Rotation.from_euler("x", 90.0, degrees=True).as_matrix()),
                        ("random", Rotation.random(random_state=rng).as_matrix()),
                        ("random", Rotation.random(random_state=rng).as_matrix())):
            t = rng.normal(size=3) * 3.0 * s if name == "random" else np.zeros(3)
            out.append((f"{name} x{s:g}", _placement(R, s, t)))
    return out


def _traced(sc, film_pos):
    """The shape path's reflected rays at film positions: valid, hit point, direction."""
    ray, _ = sc.sensors()[0].sample_ray(0.0, 0.5, mi.Point2f(film_pos.T), mi.Point2f(0.5, 0.5))
    si = sc.ray_intersect(ray)
    n = np.array(si.n).T
    d = np.array(ray.d).T
    r = d - 2 * np.sum(d * n, axis=1, keepdims=True) * n
    return np.array(si.is_valid()), np.array(si.p).T, r


def test_scene_camera_matches_mitsuba_rays(llvm):
    """scene.camera() of a catadioptric sensor (exact path) and of a perspective
    sensor at the second focus of a hyperboloid / spheroid shape (shape path):
    the unified model reproduces the rays Mitsuba traces (float32 accuracy)."""
    tw = np.eye(4)
    tw[:3, :3] = 1.5 * Rotation.from_rotvec([0.2, 0.4, 0.1]).as_matrix()
    tw[:3, 3] = [0.3, -0.2, 1.0]
    Wm, Hm = 96, 72
    film = {"type": "hdrfilm", "width": Wm, "height": Hm}
    rng = np.random.default_rng(16)
    s = rng.uniform(0, 1, size=(3000, 2))
    checked = 0
    for alpha, tmin in ((1.8, 75.0), (0.6, 95.0)):
        sensor = mi.load_dict({"type": "catadioptric", "eccentricity": alpha,
                               "semi_latus_rectum": 0.7, "theta_min": tmin,
                               "to_world": mi.ScalarTransform4f(tw.tolist()), "film": film})
        cam = S.camera(mi.load_dict({"type": "scene", "sensor": sensor}))
        assert isinstance(cam, UnifiedCamera)
        ray, w = sensor.sample_ray(0.0, 0.5, mi.Point2f(s.T), mi.Point2f(0.5, 0.5))
        valid = np.array(w)[0] > 0
        o2, d2, m2 = cam.pixel_to_ray(s * [Wm, Hm], return_mask=True)
        assert (valid == m2).mean() > 0.998
        ok = valid & m2
        np.testing.assert_allclose(d2[ok], np.array(ray.d).T[ok], atol=2e-6)
        np.testing.assert_allclose(o2[ok], np.array(ray.o).T[ok], atol=2e-6 * 4)
        checked += ok.sum()
        # shape path: a perspective sensor at the second focus, a mirror shape
        z2 = second_focus(alpha, 0.7)
        look = 1.0 if z2 < 0 else -1.0
        org = (tw @ [0, 0, z2, 1])[:3]
        tgt = (tw @ [0, 0, z2 + look, 1])[:3]
        up = tw[:3, :3] @ np.array([1.0, 1.0, 0.0])
        sc = mi.load_dict({
            "type": "scene",
            "sensor": {"type": "perspective", "fov": 70.0, "film": film,
                       "to_world": mi.ScalarTransform4f().look_at(origin=org.tolist(),
                                                                  target=tgt.tolist(),
                                                                  up=up.tolist())},
            "mirror": {"type": "hyperboloid" if alpha > 1 else "spheroid", "eccentricity": alpha,
                       "semi_latus_rectum": 0.7, "theta_min": tmin, "bsdf": {"type": "conductor"},
                       "to_world": mi.ScalarTransform4f(tw.tolist())}})
        cam = S.camera(sc)
        ray, _ = sc.sensors()[0].sample_ray(0.0, 0.5, mi.Point2f(s.T), mi.Point2f(0.5, 0.5))
        si = sc.ray_intersect(ray)
        valid = np.array(si.is_valid())
        n = np.array(si.n).T
        d = np.array(ray.d).T
        r = d - 2 * np.sum(d * n, axis=1, keepdims=True) * n
        o2, d2, m2 = cam.pixel_to_ray(s * [Wm, Hm], return_mask=True)
        assert (valid == m2).mean() > 0.998
        ok = valid & m2
        np.testing.assert_allclose(d2[ok], r[ok], atol=5e-6)
        np.testing.assert_allclose(o2[ok], np.array(si.p).T[ok], atol=1e-5)
        checked += ok.sum()
    assert checked > 4000
    # non-central: a displaced camera has no unified model
    sensor = mi.load_dict({"type": "catadioptric", "eccentricity": 1.8, "semi_latus_rectum": 0.7,
                           "theta_min": 75.0, "camera_position": [0.05, 0.0, -1.0], "fov": 60.0,
                           "film": film})
    with pytest.raises(SceneError, match="non-central"):
        S.camera(mi.load_dict({"type": "scene", "sensor": sensor}))


def test_render_sidecar(tmp_path, llvm):
    """write_render_sidecar: the sidecar of a loaded rig, next to the render
    (points along the sensor's own rays project, with the sidecar's numbers in
    the OpenCV convention, to the pixels that traced them); nothing for a scene
    that is not a central rig."""
    Wm, Hm = 64, 48
    film = {"type": "hdrfilm", "width": Wm, "height": Hm}
    rng = np.random.default_rng(17)
    s = rng.uniform(0, 1, size=(500, 2))
    for extra in ({}, {"eccentricity": 1.8, "theta_min": 75.0}):
        sensor = mi.load_dict({"type": "catadioptric", "theta_min": 40.0, "film": film, **extra})
        sc = mi.load_dict({"type": "scene", "sensor": sensor})
        out = write_render_sidecar(sc, tmp_path / "rig.exr")
        assert out == sidecar_path(tmp_path / "rig.exr") and out.is_file()
        side = json.loads(out.read_text())
        assert side["K"][1][1] < 0 < side["K"][0][0] and side["image_size"] == [Wm, Hm]
        ray, w = sensor.sample_ray(0.0, 0.5, mi.Point2f(s.T), mi.Point2f(0.5, 0.5))
        ok = np.array(w)[0] > 0
        pts = (np.array(ray.o).T + 3.0 * np.array(ray.d).T)[ok]
        np.testing.assert_allclose(opencv_project(pts, side) + 0.5, (s * [Wm, Hm])[ok], atol=2e-3)
    assert write_render_sidecar(mi.load_dict({"type": "scene", "sensor": {
        "type": "perspective", "film": film}}), tmp_path / "plain.exr") is None
    assert not (tmp_path / "plain.omnidir.json").exists()


def test_orthographic_shape_rig_any_placement(llvm):
    """An orthographic sensor along a paraboloid's axis, the rig placed as a whole
    by to_world (tilted 0, 25, 90 degrees, random rotations and translations,
    scales 1e-2 to 1e2): scene.camera() gives its unified model, which agrees
    with the model of the rig's double parameters and with the rays Mitsuba
    traces (float32 accuracy).  (The pixel map was read off three float32
    rays and held to a similarity to 1e-9: every placement but the 90-degree
    tilt and the identity at scale 1 was refused.)"""
    W, H = 128, 96
    rng = np.random.default_rng(30)
    film_pos = rng.uniform(0, 1, size=(2000, 2))
    px0 = film_pos * [W, H]
    m = ConicMirror(1.0, 1.0, 45.0, 180.0)
    width = 2.0 * float(m.profile(np.radians(45.0))[0])
    for name, M in _placements(31):
        r = rigs.shape_rig(rigs.para(resolution=(W, H), theta_min=45.0, to_world=M))
        sc = mi.load_dict({"type": "scene", "sensor": r["camera"], "mirror": r["mirror"]})
        cam = S.camera(sc)
        assert isinstance(cam, UnifiedCamera) and cam.xi == 1.0, name
        ideal = UnifiedCamera.para(1.0, width, (W, H), 45.0, 180.0, world_from_local=M)
        np.testing.assert_allclose(cam.K, ideal.K, rtol=0, atol=2e-5, err_msg=name)
        np.testing.assert_allclose(cam.cam_from_local, ideal.cam_from_local, rtol=0, atol=1e-6,
                                   err_msg=name)
        # the pixels of points along the ideal rig's rays
        o, d, mk = ideal.pixel_to_ray(px0, return_mask=True)
        px, _ = cam.project(o[mk] + 10.0 * M[0, :3].dot(M[0, :3]) ** 0.5 * d[mk])
        assert np.abs(px - px0[mk]).max() < 1e-4, name
        # the pixels of points along the rays Mitsuba traces (float32 hits and normals)
        valid, p, rd = _traced(sc, film_pos)
        pts = p + (10.0 / cam.local_scale) * rd
        px, vis = cam.project(pts)
        ok = valid & vis
        assert ok.sum() > 1000 and (valid == vis).mean() > 0.995, name
        assert np.abs(px[ok] - px0[ok]).max() < 5e-4, name
        o2, d2, m2 = cam.pixel_to_ray(px0, return_mask=True)
        ok = valid & m2
        np.testing.assert_allclose(d2[ok], rd[ok], rtol=0, atol=1e-5, err_msg=name)
        np.testing.assert_allclose(o2[ok], p[ok], rtol=0, atol=1e-5 / cam.local_scale,
                                   err_msg=name)


def test_orthographic_shape_rig_refused(llvm):
    """Orthographic cameras that are no para-catadioptric camera are still
    refused: pixels not square in the mirror's frame (1e-3 more scale in x),
    a camera tilted off the mirror's axis."""
    W, H = 64, 48
    tilt = _placement(Rotation.from_euler("x", 25.0, degrees=True).as_matrix(), 2.0, [1.0, 2, 3])
    r = rigs.shape_rig(rigs.para(resolution=(W, H), to_world=tilt))
    cam = dict(r["camera"])
    Mc = np.array(cam["to_world"].matrix, dtype=np.float64)
    stretched = dict(cam, to_world=mi.ScalarTransform4f((Mc @ np.diag([1.001, 1, 1, 1])).tolist()))
    with pytest.raises(SceneError, match="not square"):
        S.camera(mi.load_dict({"type": "scene", "sensor": stretched, "mirror": r["mirror"]}))
    off = _placement(Rotation.from_euler("y", 1.0, degrees=True).as_matrix())
    turned = dict(cam, to_world=mi.ScalarTransform4f((Mc @ off).tolist()))
    with pytest.raises(SceneError, match="does not look along the mirror's axis"):
        S.camera(mi.load_dict({"type": "scene", "sensor": turned, "mirror": r["mirror"]}))


@pytest.mark.parametrize("kind", ["hyper", "ellipsoidal"])
def test_perspective_shape_rig_any_placement(llvm, kind):
    """The perspective sensor at the second focus of a hyperboloid / spheroid
    shape, under the same placements: its model (pinhole read off the float32
    rays, checked to 1e-5) is found for every one and reproduces the traced
    rays."""
    W, H = 96, 72
    rng = np.random.default_rng(32)
    film_pos = rng.uniform(0, 1, size=(1500, 2))
    px0 = film_pos * [W, H]
    for name, M in _placements(33):
        r = rigs.shape_rig(getattr(rigs, kind)(resolution=(W, H), to_world=M))
        sc = mi.load_dict({"type": "scene", "sensor": r["camera"], "mirror": r["mirror"]})
        cam = S.camera(sc)
        valid, p, rd = _traced(sc, film_pos)
        px, vis = cam.project(p + (10.0 / cam.local_scale) * rd)
        ok = valid & vis
        assert ok.sum() > 500 and (valid == vis).mean() > 0.99, name
        assert np.abs(px[ok] - px0[ok]).max() < 1e-3, name


def _tilted_para_scene(path: Path, degrees: float = 25.0) -> Path:
    """scenes/lines_shape.xml (an orthographic sensor and a paraboloid shape)
    with the rig and the lines of scenes/lines.xml turned about x by ``degrees``."""
    R = Rotation.from_euler("x", degrees, degrees=True).as_matrix()
    root = ET.parse(ROOT / "scenes" / "lines_shape.xml").getroot()
    for tr in root.iter("transform"):
        ET.SubElement(tr, "rotate", {"x": "1", "angle": repr(degrees)})
    for inc in root.findall("include"):
        root.remove(inc)
    for shape in ET.parse(ROOT / "scenes" / "lines.xml").getroot().findall("shape"):
        for pt in shape.findall("point"):
            v = R @ np.array([float(pt.get(k)) for k in "xyz"])
            for k, c in zip("xyz", v):
                pt.set(k, repr(float(c)))
        for tr in shape.findall("transform"):
            shape.remove(tr)
        root.append(shape)
    ET.ElementTree(root).write(path)
    return path


def test_tilted_para_shape_scene_renders_and_validates(tmp_path):
    """`raycga render` and `raycga validate` on a para-catadioptric shape rig
    tilted by 25 degrees (was: exit 2, 'A must be a similarity'): the render
    and its camera file are written, and validate prints its table and exits
    0 or 1."""
    scene = _tilted_para_scene(tmp_path / "tilted.xml")

    def run(*args):
        return subprocess.run([sys.executable, "-m", "raycga", *map(str, args)], cwd=ROOT,
                              capture_output=True, text=True, timeout=600)

    out = tmp_path / "tilted.exr"
    p = run("render", scene, "-o", out, "--resolution", "64x64", "--spp", "4")
    assert p.returncode == 0, p.stderr
    side = json.loads(sidecar_path(out).read_text())
    assert side["xi"] == 1.0 and side["image_size"] == [64, 64]
    p = run("validate", scene, "--resolution", "256x256", "--spp", "16")
    assert p.returncode in (0, 1), p.stderr
    assert "line  status" in p.stdout and "line_05" in p.stdout, p.stdout

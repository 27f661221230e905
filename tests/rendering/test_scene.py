"""Reading the camera model back from a loaded Mitsuba scene
(:func:`raycga.rendering.scene.camera`) and writing it beside a render: held to
the rays Mitsuba itself traces, for the exact path (the ``catadioptric``
sensor) and the shape path (a mirror shape and Mitsuba's own camera)."""
from __future__ import annotations

import json

import mitsuba as mi
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.cameras import UnifiedCamera, opencv_project, sidecar_path
from raycga.errors import SceneError
from raycga.geometry import second_focus
from raycga.rendering import scene as S
from raycga.rendering.outputs import write_render_sidecar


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

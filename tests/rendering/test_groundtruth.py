"""The ground truth split in two (raycga/rendering/groundtruth.py): the rig's
own layers (viewing_rays) and the scene's (trace_depth), and a rig's rays at
the identity pose moved to a pose (pose_rays) against the rays of the rig
rendered at that pose, for seeded random poses of every central and
non-central rig family."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import use_variant
from raycga.rendering import groundtruth as gtm
from raycga.rendering import rigs

import mitsuba as mi  # noqa: E402  (after raycga: the LLVM backend)

pytestmark = pytest.mark.mitsuba

RES = 48
RIGS = {
    "para": lambda: rigs.para(resolution=RES),
    "hyper": lambda: rigs.hyper(resolution=RES),
    "ellipsoidal": lambda: rigs.ellipsoidal(resolution=RES),
    "spherical": lambda: rigs.spherical(resolution=RES),
    "displaced": lambda: rigs.displaced(rigs.hyper(resolution=RES), [0.02, -0.01, 0.03]),
}


def random_pose(rng, scale=1.0):
    M = np.eye(4)
    M[:3, :3] = scale * Rotation.random(random_state=rng).as_matrix()
    M[:3, 3] = rng.uniform(-2.0, 2.0, 3)
    return M


def scene_at(sensor: dict, M, content: bool):
    d = dict(sensor, to_world=mi.ScalarTransform4f(np.asarray(M).tolist()))
    scene = {"type": "scene", "sensor": d}
    if content:        # a box of the world around the rig, far enough for every ray
        scene["room"] = {"type": "cube", "flip_normals": True,
                         "to_world": mi.ScalarTransform4f().scale(30.0)}
    return mi.load_dict(scene)


@pytest.mark.parametrize("name", sorted(RIGS))
def test_posed_rays_are_the_rays_at_the_pose(name):
    """pose_rays(viewing_rays at identity, M) = viewing_rays at M up to their
    float32 rounding; depth from the posed rays = the ground truth's depth
    at M, but where a ray's rounding decides what it meets."""
    use_variant("llvm_ad_rgb")
    rng = np.random.default_rng(sorted(RIGS).index(name) + 101)
    sensor = RIGS[name]()
    base = gtm.viewing_rays(scene_at(sensor, np.eye(4), content=False))
    m = base["mask"] > 0
    assert 0.2 < m.mean() < 1.0
    for scale in (1.0, 1.0, 2.5):
        M = random_pose(rng, scale)
        scene = scene_at(sensor, M, content=True)
        direct = gtm.groundtruth(scene)
        posed = gtm.pose_rays(base, M)
        np.testing.assert_array_equal(posed["mask"], direct["mask"])
        size = 1.0 + np.abs(M[:3, 3]).max() + scale * np.abs(base["ray_o"]).max()
        for k, tol in (("ray_o", 4e-7 * size), ("ray_d", 4e-7), ("normal", 4e-7)):
            err = np.abs(posed[k][m].astype(np.float64) - direct[k][m]).max()
            assert err < tol, (name, k, err, tol)
        np.testing.assert_allclose(posed["mirror"][m], direct["mirror"][m],
                                   atol=4e-7 * (1 + np.abs(base["mirror"]).max()) * size)
        depth = gtm.trace_depth(scene, posed["ray_o"], posed["ray_d"], posed["mask"])
        assert np.all(np.isinf(depth[~m]))
        assert np.all(np.isfinite(depth[m]))            # the room closes every ray
        np.testing.assert_allclose(depth[m], direct["depth"][m], rtol=2e-5, atol=2e-5 * size)
        # a known depth: the rays start inside the room and end on its walls
        end = posed["ray_o"][m] + depth[m][:, None] * posed["ray_d"][m]
        np.testing.assert_allclose(np.abs(end).max(axis=1), 30.0, rtol=1e-5)


def test_groundtruth_is_the_rays_and_their_depth(tmp_path):
    """groundtruth() = viewing_rays() plus trace_depth() of those rays, bit for
    bit; write_layers/read_groundtruth round-trip any set of layers."""
    use_variant("llvm_ad_rgb")
    scene = scene_at(rigs.hyper(resolution=RES), random_pose(np.random.default_rng(5)), True)
    gt = gtm.groundtruth(scene)
    rays = gtm.viewing_rays(scene)
    assert list(gt) == list(gtm.LAYERS) and set(rays) == set(gtm.RAY_LAYERS)
    for k in rays:
        np.testing.assert_array_equal(rays[k], gt[k])
    np.testing.assert_array_equal(
        gtm.trace_depth(scene, rays["ray_o"], rays["ray_d"], rays["mask"]), gt["depth"])
    np.testing.assert_array_equal(gtm.sensor_depth(scene), gt["depth"])
    assert np.isfinite(gt["depth"]).sum() > 0.2 * gt["depth"].size
    for layers in (gtm.RAY_LAYERS, gtm.DEPTH_LAYERS):
        gtm.write_layers(tmp_path / "x.exr", gt, layers)
        back = gtm.read_groundtruth(tmp_path / "x.exr", layers)
        assert list(back) == list(layers)
        for k in layers:
            np.testing.assert_array_equal(back[k], gt[k])
    with pytest.raises(Exception, match="not a raycga ground-truth file"):
        gtm.read_groundtruth(tmp_path / "x.exr")           # depth only: no rays


def test_trace_depth_of_no_ray():
    use_variant("llvm_ad_rgb")
    scene = scene_at(rigs.para(resolution=8), np.eye(4), True)
    z = np.zeros((8, 8, 3), np.float32)
    assert np.all(np.isinf(gtm.trace_depth(scene, z, z, np.zeros((8, 8)))))

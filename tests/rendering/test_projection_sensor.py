"""The exact forward projection (raycga.cameras.projection) against the
``catadioptric`` sensor's own rays: the ground truth of a displaced hyperbolic
rig and of a spherical rig seen from off its axis (float32 rays, pixel
centres), through the :class:`~raycga.cameras.TracedRig` built from the
sensor's parameters by :func:`~raycga.cameras.traced_rig_from_sensor_params`."""
from __future__ import annotations

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi

from raycga.cameras import project, traced_rig_from_sensor_params
from raycga.geometry import as_matrix4, clean_similarity
from raycga.rendering import rigs
from raycga.rendering.groundtruth import groundtruth

from sensor_helpers import random_to_world  # noqa: E402

W, H = 64, 48
RIGS = ["hyperbolic, displaced", "spherical, off axis"]


def sensor_rig(name):
    """The sensor dict of a hyperbolic rig displaced from the second focus (fov
    given) or of a spherical mirror seen from off its axis (the default fov)."""
    rng = np.random.default_rng(21)
    if name == "hyperbolic, displaced":
        return rigs.displaced(rigs.hyper(eccentricity=1.6, semi_latus_rectum=0.8, theta_min=70.0,
                                         resolution=(W, H), fov=70.0,
                                         to_world=random_to_world(rng, 2.0)), (0.06, -0.04, 0.1))
    return rigs.spherical(radius=0.7, camera_position=(0.25, -0.15, -2.5), theta_min=110.0,
                          resolution=(W, H), to_world=random_to_world(rng, 0.5))


def sensor_params(d):
    """A rig dict's sensor parameters as plain values; ``to_world`` the float32
    matrix the sensor holds, as the nearest similarity (as raycga reads scenes)."""
    out = {k: d.get(k) for k in ("eccentricity", "semi_latus_rectum", "theta_min", "theta_max",
                                 "camera_position", "fov", "width")}
    out["perspective"] = d["camera"] == "perspective"
    out["to_world"] = clean_similarity(as_matrix4(d["to_world"]))
    return out


def pixel_centres():
    jj, ii = np.mgrid[0:H, 0:W]
    return np.c_[ii.ravel() + 0.5, jj.ravel() + 0.5]


@pytest.mark.parametrize("name", RIGS)
def test_traced_rig_reproduces_the_sensors_rays(name, variant):
    """TracedRig.local_rays of the sensor's parameters = the ground truth's
    rays at the pixel centres, to float32 precision: measured 4e-7 world units
    (origins, to_world scale 2) and 7e-7 in direction (the sphere near its
    silhouette, which magnifies the float32 round-off of to_world); asserted
    2e-6."""
    d = sensor_rig(name)
    gt = groundtruth(mi.load_dict({"type": "scene", "sensor": d}))
    rig = traced_rig_from_sensor_params(sensor_params(d), (W, H))
    o, dl, ok = rig.local_rays(pixel_centres())
    mask = gt["mask"].ravel() > 0
    assert mask.mean() > 0.3, name
    # the rim may fall either way in the last bits
    near_rim = np.abs(rig.theta_of_direction(gt["mirror"].reshape(-1, 3)) - rig.theta_min) < 1e-3
    assert np.all((ok == mask) | near_rim), name
    both = ok & mask
    np.testing.assert_allclose(rig.points_to_world(o[both]), gt["ray_o"].reshape(-1, 3)[both],
                               atol=2e-6 * max(1.0, 1.0 / rig.local_scale))
    np.testing.assert_allclose(rig.directions_to_world(dl[both]), gt["ray_d"].reshape(-1, 3)[both],
                               atol=2e-6)


@pytest.mark.parametrize("name", RIGS)
def test_points_on_the_sensors_rays_project_to_their_pixel_centres(name, variant):
    """Points at 0.05 to 20 semi-latus recta along the ground truth's float32
    rays (600 pixels) project to the pixel centres.  The tolerance is the
    rays' float32 round-off (about 6e-8 relative in origin and direction, and
    to_world's), which moves the points off the exact rays: measured 8e-6 px
    (the sphere; 5e-6 px the displaced hyperbolic rig) at 64 x 48; asserted
    3e-5 px.  (On float64 rays the projection holds 1e-6 px at 640 x 480:
    tests/cameras/test_projection.py.)"""
    d = sensor_rig(name)
    gt = groundtruth(mi.load_dict({"type": "scene", "sensor": d}))
    rig = traced_rig_from_sensor_params(sensor_params(d), (W, H))
    mask = gt["mask"].ravel() > 0
    pick = np.random.default_rng(3).choice(np.flatnonzero(mask), 600, replace=False)
    o = gt["ray_o"].reshape(-1, 3)[pick].astype(np.float64)
    dw = gt["ray_d"].reshape(-1, 3)[pick].astype(np.float64)
    ts = np.array([0.05, 1.0, 20.0]) * rig.ell / rig.local_scale
    X = (o[:, None] + ts[None, :, None] * dw[:, None]).reshape(-1, 3)
    pr = project(rig, X)
    want = np.repeat(pixel_centres()[pick], len(ts), axis=0)
    err = np.where(pr.visible, np.linalg.norm(pr.pixels - want[:, None], axis=-1), np.inf)
    assert err.min(axis=1).max() <= 3e-5, (name, float(err.min(axis=1).max()))

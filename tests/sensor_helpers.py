"""Helpers shared by the tests of the ``catadioptric`` sensor (test_catadioptric_sensor.py,
test_rigs.py, test_agreement.py): seeded random placements, loading the sensor, and
sampling its rays in any variant."""
from __future__ import annotations

import numpy as np

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi
import drjit as dr


def random_rigid(rng, translation=3.0):
    """A seeded random rigid motion (4x4): uniform rotation (unit quaternion),
    translation uniform in [-translation, translation]^3."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    M = np.eye(4)
    M[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    M[:3, 3] = rng.uniform(-translation, translation, 3)
    return M


def random_to_world(rng, scale):
    """A random rigid motion followed by a uniform scale (translation scaled too)."""
    M = random_rigid(rng)
    M[:3, :] *= scale
    return M


def load_sensor(to_world=None, W=64, H=48, **kw):
    """A ``catadioptric`` sensor with a W x H film and the given parameters."""
    d = {"type": "catadioptric", "film": {"type": "hdrfilm", "width": W, "height": H}, **kw}
    if to_world is not None:
        d["to_world"] = mi.ScalarTransform4f(np.asarray(to_world).tolist())
    return mi.load_dict(d)


def sample_rays(cam, s):
    """The sensor's rays for film positions ``s`` (N, 2) in [0, 1]^2: origins,
    directions (N, 3) and weights (N,), float64, in the current variant."""
    if dr.size_v(mi.Float) == 1:   # scalar variant: one ray at a time
        out = [cam.sample_ray(0.0, 0.5, mi.Point2f(*p), mi.Point2f(0.5, 0.5)) for p in s]
        o = np.array([np.array(r.o) for r, _ in out], dtype=np.float64)
        d = np.array([np.array(r.d) for r, _ in out], dtype=np.float64)
        w = np.array([np.array(wt)[0] for _, wt in out], dtype=np.float64)
        return o, d, w
    ray, wt = cam.sample_ray(0.0, 0.5, mi.Point2f(np.asarray(s).T.astype(np.float32)),
                             mi.Point2f(0.5, 0.5))
    return (np.array(ray.o, dtype=np.float64).T, np.array(ray.d, dtype=np.float64).T,
            np.array(wt, dtype=np.float64)[0])

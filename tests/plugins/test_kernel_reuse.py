"""Moving the ``catadioptric`` sensor compiles no new kernel (plugins/catadioptric.cpp).

Datasets move the sensor every frame through ``mi.traverse``; the sensor's
pose must therefore reach its traced code as opaque Dr.Jit variables
(``raycga::opaque_affine`` in plugins/conic_mirror.h), not as literals baked
into the kernel, which would make every new pose compile a new kernel.  On
llvm_ad_rgb, with Dr.Jit's kernel history, a render and a ``sample_ray`` +
``ray_intersect`` at pose B, after the same at pose A, must be all kernel-cache
hits, and give exactly what a scene loaded afresh at pose B gives.
"""
from __future__ import annotations

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi
import drjit as dr
from sensor_helpers import random_to_world

from raycga.rendering import rigs

RES, SPP = 64, 1

#: the rigs: the para-catadioptric one (the float32 path of the sensor) and a
#: hyper-catadioptric one (the double-precision path)
RIGS = {
    "para": lambda to_world: rigs.para(resolution=RES, spp=SPP, to_world=to_world),
    "hyper": lambda to_world: rigs.hyper(eccentricity=1.5, semi_latus_rectum=0.5, theta_min=60.0,
                                         resolution=RES, spp=SPP, to_world=to_world),
}


def scene(sensor: dict):
    """The sensor amid six emissive spheres of different radiance, one on each
    side, so that every pose sees some of them."""
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": 2}, "sensor": sensor}
    for i, axis in enumerate(np.vstack([np.eye(3), -np.eye(3)])):
        d[f"ball_{i}"] = {"type": "sphere", "center": (9.0 * axis).tolist(), "radius": 4.0,
                          "emitter": {"type": "area", "radiance": {"type": "rgb",
                                                                   "value": [0.2 + 0.15 * i,
                                                                             1.0 - 0.1 * i,
                                                                             0.5]}}}
    return mi.load_dict(d)


def traced(sc):
    """The sensor's rays at a seeded set of film positions and what they hit:
    origins, directions, weights and hit distances, as numpy arrays."""
    s = np.random.default_rng(3).uniform(0, 1, (2, 1000)).astype(np.float32)
    ray, w = sc.sensors()[0].sample_ray(0.0, 0.5, mi.Point2f(s), mi.Point2f(0.5, 0.5))
    si = sc.ray_intersect(ray)
    dr.eval(ray.o, ray.d, w, si.t)
    return tuple(np.array(x) for x in (ray.o, ray.d, w, si.t))


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_a_new_pose_compiles_no_kernel(llvm, rig):
    """Render and trace at pose A, move the sensor to pose B through
    mi.traverse, render and trace again: every kernel of pose B is one of
    pose A (none compiled), the image changed, and B's image and rays are
    exactly those of the scene loaded afresh at pose B."""
    rng = np.random.default_rng(11)
    pose_a, pose_b = random_to_world(rng, 1.0), random_to_world(rng, 1.7)
    sc = scene(RIGS[rig](pose_a))
    params = mi.traverse(sc)
    history = dr.flag(dr.JitFlag.KernelHistory)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        image_a = np.array(mi.render(sc, seed=0))
        traced(sc)
        dr.kernel_history()                      # clears it
        params["sensor.to_world"] = mi.ScalarTransform4f(pose_b.tolist())
        params.update()
        image_b = np.array(mi.render(sc, seed=0))
        rays_b = traced(sc)
        kernels = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, history)
    assert len(kernels) >= 2, len(kernels)        # the render's and the trace's
    # reused: found in this process's kernel cache (the kernels of pose A),
    # not compiled, nor loaded from Dr.Jit's disk cache (where an earlier run
    # may have left the kernels of this seeded pose B)
    missed = sum(not k["cache_hit"] or k["cache_disk"] for k in kernels)
    assert missed == 0, f"{missed} of {len(kernels)} kernels not reused at pose B"
    assert not np.array_equal(image_a, image_b)   # the pose did change the view

    fresh = scene(RIGS[rig](pose_b))
    assert np.array_equal(image_b, np.array(mi.render(fresh, seed=0)))
    for name, got, want in zip(("o", "d", "weight", "t"), rays_b, traced(fresh)):
        assert np.array_equal(got, want), name
    assert np.count_nonzero(rays_b[2][0]) > 100   # rays that leave the mirror
    assert np.isfinite(rays_b[3]).sum() > 100     # and meet a sphere

"""Moving the ``catadioptric`` sensor, or a mirror shape, compiles no new kernel
(plugins/catadioptric.cpp, plugins/conic_shape.h).

Datasets move the sensor every frame through ``mi.traverse``; the sensor's
pose must therefore reach its traced code as opaque Dr.Jit variables
(``raycga::opaque_affine`` in plugins/conic_mirror.h), not as literals baked
into the kernel, which would make every new pose compile a new kernel.  On
llvm_ad_rgb, with Dr.Jit's kernel history, a render and a ``sample_ray`` +
``ray_intersect`` at pose B, after the same at pose A, must be all kernel-cache
hits, and give exactly what a scene loaded afresh at pose B gives.

The same for the mirror shapes (``paraboloid``, ``spheroid``, ``hyperboloid``)
of a shape-path rig (``rigs.shape_rig``): their ``to_world`` reaches
compute_surface_interaction as opaque variables.  Only the mirror moves there:
the camera of those rigs is Mitsuba's own ``orthographic`` or ``perspective``
sensor, whose pose is Mitsuba's business.
"""
from __future__ import annotations

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi
import drjit as dr
from scipy.spatial.transform import Rotation
from sensor_helpers import random_to_world
from shape_helpers import Xform, focus_rays, trace

from raycga.rendering import rigs

RES, SPP = 64, 1

#: the rigs: the para-catadioptric one (the float32 path of the sensor) and a
#: hyper-catadioptric one (the double-precision path)
RIGS = {
    "para": lambda to_world: rigs.para(resolution=RES, spp=SPP, to_world=to_world),
    "hyper": lambda to_world: rigs.hyper(eccentricity=1.5, semi_latus_rectum=0.5, theta_min=60.0,
                                         resolution=RES, spp=SPP, to_world=to_world),
}


#: shape-path rigs (a Mitsuba camera and a raycga mirror shape) of each mirror shape
SHAPE_RIGS = {
    "paraboloid": lambda to_world: rigs.para(resolution=RES, spp=SPP, to_world=to_world),
    "spheroid": lambda to_world: rigs.ellipsoidal(resolution=RES, spp=SPP, to_world=to_world),
    "hyperboloid": lambda to_world: rigs.hyper(eccentricity=1.5, semi_latus_rectum=0.5,
                                               theta_min=60.0, resolution=RES, spp=SPP,
                                               to_world=to_world),
}


def scene(**parts):
    """``parts`` (the catadioptric ``sensor``, or a shape rig's ``camera`` and
    ``mirror``) amid six emissive spheres of different radiance, one on each
    side, so that every pose sees some of them."""
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": 2}, **parts}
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


def moved(sc, key: str, to_world, trace_a, trace_b):
    """Renders ``sc`` and calls ``trace_a(sc)``, writes ``to_world`` to
    ``mi.traverse(sc)[key]``, renders and calls ``trace_b(sc)`` again, with
    Dr.Jit's kernel history on.  Asserts that the image changed and that every
    kernel of the new pose was reused: found in this process's kernel cache
    (the kernels of the first pose), not compiled, nor loaded from Dr.Jit's
    disk cache (where an earlier run may have left the kernels of this seeded
    pose).  Returns the new pose's image and what ``trace_b`` returned."""
    params = mi.traverse(sc)
    history = dr.flag(dr.JitFlag.KernelHistory)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        image_a = np.array(mi.render(sc, seed=0))
        trace_a(sc)
        dr.kernel_history()                      # clears it
        params[key] = to_world
        params.update()
        image_b = np.array(mi.render(sc, seed=0))
        traced_b = trace_b(sc)
        kernels = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, history)
    assert len(kernels) >= 2, len(kernels)        # the render's and the trace's
    missed = sum(not k["cache_hit"] or k["cache_disk"] for k in kernels)
    assert missed == 0, f"{missed} of {len(kernels)} kernels not reused at the new pose"
    assert not np.array_equal(image_a, image_b)   # the pose did change the view
    return image_b, traced_b


@pytest.mark.parametrize("rig", sorted(RIGS))
def test_a_new_pose_compiles_no_kernel(llvm, rig):
    """Render and trace at pose A, move the sensor to pose B through
    mi.traverse, render and trace again: every kernel of pose B is one of
    pose A (none compiled), the image changed, and B's image and rays are
    exactly those of the scene loaded afresh at pose B."""
    rng = np.random.default_rng(11)
    pose_a, pose_b = random_to_world(rng, 1.0), random_to_world(rng, 1.7)
    sc = scene(sensor=RIGS[rig](pose_a))
    image_b, rays_b = moved(sc, "sensor.to_world", mi.ScalarTransform4f(pose_b.tolist()),
                            traced, traced)
    fresh = scene(sensor=RIGS[rig](pose_b))
    assert np.array_equal(image_b, np.array(mi.render(fresh, seed=0)))
    for name, got, want in zip(("o", "d", "weight", "t"), rays_b, traced(fresh)):
        assert np.array_equal(got, want), name
    assert np.count_nonzero(rays_b[2][0]) > 100   # rays that leave the mirror
    assert np.isfinite(rays_b[3]).sum() > 100     # and meet a sphere


def mirror_hits(sc, mirror: dict, pose):
    """shape_helpers.trace of rays from the focus of ``mirror`` (a shape dict)
    at ``pose`` to a seeded set of points of its patch: every field of the
    surface interaction, as numpy arrays."""
    rng = np.random.default_rng(5)
    s = float(np.cbrt(np.linalg.det(pose[:3, :3])))
    o, d = focus_rays(Xform(pose[:3, :3] / s, s, pose[:3, 3]), rng.uniform(0, 1, 1000),
                      rng.uniform(0.02, 0.98, 1000), mirror["theta_min"], mirror["theta_max"])
    return trace(sc, o, d)


@pytest.mark.parametrize("kind", sorted(SHAPE_RIGS))
def test_a_new_mirror_shape_pose_compiles_no_kernel(llvm, kind):
    """Render and intersect the mirror of a shape-path rig at pose A, move the
    mirror to pose B (rotated by 8 degrees, shifted, scaled by 1.1) through
    mi.traverse, render and intersect again: every kernel of pose B is one
    of pose A, the image changed, and B's image and surface interactions are
    exactly those of the scene loaded afresh at pose B."""
    rng = np.random.default_rng(12)
    pose_a = random_to_world(rng, 1.0)
    move = np.eye(4)
    move[:3, :3] = 1.1 * Rotation.from_rotvec(np.radians(8.0) * np.array([0.6, 0.0, 0.8])
                                              ).as_matrix()
    move[:3, 3] = [0.05, -0.03, 0.02]
    pose_b = pose_a @ move
    rig_a = rigs.shape_rig(SHAPE_RIGS[kind](pose_a))
    mirror_b = rigs.shape_rig(SHAPE_RIGS[kind](pose_b))["mirror"]
    sc = scene(**rig_a)
    image_b, hits_b = moved(sc, "mirror.to_world", mirror_b["to_world"],
                            lambda s: mirror_hits(s, rig_a["mirror"], pose_a),
                            lambda s: mirror_hits(s, mirror_b, pose_b))
    fresh = scene(camera=rig_a["camera"], mirror=mirror_b)
    assert np.array_equal(image_b, np.array(mi.render(fresh, seed=0)))
    for name, want in mirror_hits(fresh, mirror_b, pose_b).items():
        assert np.array_equal(hits_b[name], want, equal_nan=True), name
    assert hits_b["valid"].sum() > 900            # the rays do meet the moved mirror
    assert np.count_nonzero(image_b.sum(axis=-1)) > RES * RES // 20   # and the camera sees it

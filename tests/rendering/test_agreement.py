"""The C++ plugins against the CGA reference (raycga.cga); the validator's circles
are held to it in tests/cameras/test_unified.py.

The CGA core evaluates the paper's construction in the algebra itself (the
meet with the unit sphere after C_alpha^-1, the mapped tangent plane, eq. 14);
the plugins and the validator use closed forms derived from it.  These tests
hold them to each other.  The paper's axis e1 is the plugins' local +z:
paper (e1, e2, e3) = local (z, x, y).
"""
from __future__ import annotations

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi

from raycga import cga

from sensor_helpers import random_rigid  # noqa: E402


def cases(seed, n_transforms=6, n_rays=400):
    rng = np.random.default_rng(seed)
    for _ in range(n_transforms):
        rigid = random_rigid(rng)
        scale = float(np.exp(rng.uniform(np.log(0.05), np.log(20))))
        ell = float(rng.uniform(0.3, 3.0))
        to_world = rigid.copy()
        to_world[:3, :3] *= scale
        L = scale * ell                      # semi-latus rectum in world units
        # rays from a sphere around the mirror towards random points near it
        c = to_world[:3, 3]
        o = c + L * 6 * rng.normal(size=(n_rays, 3)) / np.sqrt(3)
        target = c + L * rng.uniform(-2.5, 2.5, size=(n_rays, 3))
        d = target - o
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        yield to_world, rigid, ell, L, o, d


@pytest.mark.parametrize("variant", ["scalar_rgb", "llvm_ad_rgb"])
def test_paraboloid_plugin_matches_the_cga_reference(variant):
    mi.set_variant(variant)
    n_hits = 0
    for to_world, rigid, ell, L, o, d in cases(7):
        shape = mi.load_dict({"type": "paraboloid", "semi_latus_rectum": ell,
                              "theta_min": 30.0, "theta_max": 180.0,
                              "to_world": mi.ScalarTransform4f(to_world.tolist())})
        # CGA: the same mirror as a rigid placement and a semi-latus rectum L
        to_local = np.linalg.inv(rigid)              # raycga's local frame, axis +z
        ref = cga.intersect_conic(o, d, 1.0, L, local_from_world=to_local, theta_range=(30.0, 180.0))
        hit_ref, t, p, nrm, refl = ref.hit, ref.t, ref.points, ref.normals, ref.reflected
        # rays near the rim (either candidate, whole conic) may decide differently in float32
        cand = cga.intersect_conic(o, d, 1.0, L, local_from_world=to_local).candidates
        cos_c = []
        for c in cand:
            loc = (np.linalg.inv(rigid) @ np.c_[c, np.ones(len(c))].T).T[:, :3]
            cos_c.append(loc[:, 2] / np.linalg.norm(loc, axis=1))

        if variant.startswith("scalar"):
            res = [shape.ray_intersect(mi.Ray3f(oi, di)) for oi, di in zip(o, d)]
            valid = np.array([bool(s.is_valid()) for s in res])
            ts = np.array([float(s.t) if s.is_valid() else np.inf for s in res])
            ps = np.array([list(s.p) for s in res])
            ns = np.array([list(s.n) for s in res])
        else:
            ray = mi.Ray3f(mi.Point3f(o.T), mi.Vector3f(d.T))
            si = shape.ray_intersect(ray)
            valid = np.array(si.is_valid())
            ts, ps, ns = np.array(si.t), np.array(si.p).T, np.array(si.n).T

        near_rim = np.zeros(len(o), bool)
        for c in cos_c:
            near_rim |= np.abs(np.nan_to_num(c, nan=9.0) - np.cos(np.radians(30.0))) < 1e-4
        agree = (valid == hit_ref) | near_rim
        assert agree.mean() == 1.0, f"hit/miss differs on {np.count_nonzero(~agree)} rays"
        both = valid & hit_ref & ~near_rim
        n_hits += both.sum()
        scale_len = max(L, 1.0) * 10
        np.testing.assert_allclose(ts[both], t[both], rtol=2e-5, atol=2e-5 * scale_len)
        np.testing.assert_allclose(ps[both], p[both], atol=2e-5 * scale_len)
        np.testing.assert_allclose(ns[both], nrm[both], atol=5e-4)
        # reflection with the plugin's normal = the reference L' = Phi L Phi
        r_plugin = d - 2 * np.sum(d * ns, axis=1, keepdims=True) * ns
        np.testing.assert_allclose(r_plugin[both], refl[both], atol=1e-3)
    assert n_hits > 500


def test_catadioptric_sensor_rays_match_the_cga_reference():
    mi.set_variant("llvm_ad_rgb")
    rng = np.random.default_rng(3)
    for _ in range(4):
        rigid = random_rigid(rng)
        scale = float(np.exp(rng.uniform(np.log(0.01), np.log(100))))
        ell = float(rng.uniform(0.5, 2.0))
        to_world = rigid.copy()
        to_world[:3, :3] *= scale
        W, H = 64, 48
        cam = mi.load_dict({"type": "catadioptric", "semi_latus_rectum": ell, "theta_min": 40.0,
                            "to_world": mi.ScalarTransform4f(to_world.tolist()),
                            "film": {"type": "hdrfilm", "width": W, "height": H}})
        width = float(mi.traverse(cam)["width"])
        s = rng.uniform(0, 1, size=(2000, 2))
        ray, w = cam.sample_ray(0.0, 0.5, mi.Point2f(s.T), mi.Point2f(0.5, 0.5))
        o, dr_, weight = np.array(ray.o).T, np.array(ray.d).T, np.array(w)[0]
        # the same camera ray, traced through the CGA reference
        xl = (s[:, 0] - 0.5) * width
        yl = (s[:, 1] - 0.5) * width * H / W
        o_loc = np.c_[xl, yl, np.full_like(xl, -10 * ell)]
        o_w = (to_world @ np.c_[o_loc, np.ones(len(o_loc))].T).T[:, :3]
        d_w = np.tile(rigid[:3, 2], (len(o_w), 1))
        ref = cga.intersect_conic(o_w, d_w, 1.0, scale * ell, local_from_world=np.linalg.inv(rigid))
        hit, p, refl = ref.hit, ref.points, ref.reflected
        loc = (np.linalg.inv(to_world) @ np.c_[p, np.ones(len(p))].T).T[:, :3]
        inside = hit & (loc[:, 2] / np.linalg.norm(loc, axis=1) <= np.cos(np.radians(40.0)))
        rim = np.abs(loc[:, 2] / np.linalg.norm(loc, axis=1) - np.cos(np.radians(40.0))) < 1e-4
        assert np.all(((weight > 0) == inside) | rim)
        ok = inside & ~rim
        L = scale * ell
        np.testing.assert_allclose(o[ok], p[ok], atol=3e-6 * L * 10)
        np.testing.assert_allclose(dr_[ok], refl[ok], atol=2e-5)

"""Tests of raycga's ``catadioptric`` Mitsuba sensor (plugins/catadioptric.cpp).

The expectations are computed here from geometry alone, in float64 numpy: the
paraboloid ``|p| = l + p_z`` about its focus, its normal ``p/|p| - e_z``, the
law of reflection, and the para-catadioptric camera's defining property, that
every ray leaving the mirror lies on a line through the focus (the single
viewpoint).  The cross-check against the CGA reference is in
``test_agreement.py``.
"""
from __future__ import annotations

import numpy as np
import pytest

import raycga  # noqa: F401  (registers the plugins)
import mitsuba as mi
import drjit as dr

from sensor_helpers import load_sensor as sensor, random_to_world, sample_rays as sample


@pytest.mark.parametrize("seed", range(3))
def test_single_viewpoint_and_reflection_law(variant, seed):
    """Every ray that leaves the mirror starts on the paraboloid, obeys the law
    of reflection for a camera ray along +z, and lies on a line through the
    focus: the para-catadioptric camera is central."""
    rng = np.random.default_rng(seed)
    scale = float(10.0 ** rng.uniform(-2, 2))
    ell = float(rng.uniform(0.5, 2.0))
    M = random_to_world(rng, scale)
    cam = sensor(M, semi_latus_rectum=ell, theta_min=50.0)
    n = 300 if variant.startswith("scalar") else 4000
    o, d, w = sample(cam, rng.uniform(0, 1, (n, 2)))
    Minv = np.linalg.inv(M)
    lo = (Minv[:3, :3] @ o.T).T + Minv[:3, 3]            # local, in units of scale
    ld = (Minv[:3, :3] @ d.T).T * scale
    hit = w > 0
    assert 0.3 * n < hit.sum() < n
    lo, ld = lo[hit] / ell, ld[hit]                       # unit paraboloid |p| = 1 + p_z
    r = np.linalg.norm(lo, axis=1)
    np.testing.assert_allclose(r - lo[:, 2], 1.0, atol=2e-5 * (1 + r.max()))
    np.testing.assert_allclose(np.linalg.norm(ld, axis=1), 1.0, atol=1e-5)
    # law of reflection about the normal p/|p| - e_z, for the camera ray +z
    nrm = lo / r[:, None] - [0, 0, 1]
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    ez = np.array([0.0, 0.0, 1.0])
    expect = ez - 2 * (nrm @ ez)[:, None] * nrm
    np.testing.assert_allclose(ld, expect, atol=3e-5)
    # central: the reflected ray's line passes through the focus (distance ~ 0)
    dist = np.linalg.norm(np.cross(lo, ld), axis=1)
    assert dist.max() < 5e-5 * (1 + r.max())
    # and it points away from the focus (the ray leaves the mirror outwards)
    assert np.all(np.einsum("ij,ij->i", lo, ld) > 0)
    # inside the field of view: polar angle seen from the focus within theta_min..180
    cos_t = lo[:, 2] / r
    assert np.all(cos_t <= np.cos(np.radians(50.0)) + 1e-5)


def test_width_maps_film_to_local_xy(variant):
    """Column u grows with local +x, row v with local +y; the image is `width` wide."""
    width = 3.0
    cam = sensor(None, W=80, H=40, semi_latus_rectum=1.0, theta_min=30.0, width=width)
    s = np.array([[0.5, 0.5], [0.75, 0.5], [0.5, 0.75], [0.2, 0.3]])
    o, d, w = sample(cam, s)
    assert np.all(w > 0)
    np.testing.assert_allclose(o[:, 0], (s[:, 0] - 0.5) * width, atol=1e-6)
    np.testing.assert_allclose(o[:, 1], (s[:, 1] - 0.5) * width * 40 / 80, atol=1e-6)


def test_default_width_is_the_rim_and_misses_are_black(variant):
    """By default the mirror's rim just fills the image's width; pixels outside
    the rim (and outside the mirror's hole at theta_min) get zero weight."""
    ell, tmin = 1.0, 45.0
    cam = sensor(None, W=64, H=64, semi_latus_rectum=ell, theta_min=tmin)
    t = np.radians(tmin)
    rim = ell * np.sin(t) / (1 - np.cos(t))
    assert float(np.array(mi.traverse(cam)["width"]).ravel()[0]) == pytest.approx(2 * rim, rel=1e-6)
    rho = np.array([0.0, 0.3, 0.9, 0.999, 1.001, 1.2, 1.4])         # in units of the rim radius
    s = np.c_[0.5 + rho / 2, np.full_like(rho, 0.5)]
    s = s[s[:, 0] < 1.0]
    _, _, w = sample(cam, s)
    expect = rho[: len(s)] < 1.0
    np.testing.assert_array_equal(w > 0, expect)


@pytest.mark.parametrize("params,name", [
    ({"width": 0.0}, "width"), ({"width": -1.0}, "width"), ({"width": float("nan")}, "width"),
    ({"semi_latus_rectum": 0.0}, "semi_latus_rectum"), ({"theta_min": 0.0}, "theta_min"),
    ({"theta_min": 90.0, "theta_max": 80.0}, "theta_min"),
])
def test_bad_parameters(variant, params, name):
    with pytest.raises(RuntimeError, match=name):
        sensor(None, **params)


def test_bad_to_world(variant):
    with pytest.raises(RuntimeError, match="to_world"):
        sensor([[1, 0.3, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def test_bbox_holds_the_mirror(variant):
    rng = np.random.default_rng(5)
    M = random_to_world(rng, 2.0)
    cam = sensor(M, semi_latus_rectum=1.5, theta_min=60.0)
    b = cam.bbox()
    lo, hi = np.array(b.min).ravel(), np.array(b.max).ravel()
    th = np.radians(np.r_[rng.uniform(60.0, 180.0, 20000), np.full(2000, 60.0)])
    ph = rng.uniform(0, 2 * np.pi, th.size)
    r = 1.5 / (1 - np.cos(th))
    p = np.c_[r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)]
    pw = (M[:3, :3] @ p.T).T + M[:3, 3]
    assert np.all(pw >= lo) and np.all(pw <= hi)
    # and it is tight: the extreme sampled points come within 0.5% of the box
    ext = hi - lo
    assert np.all(pw.min(0) - lo < 0.005 * ext) and np.all(hi - pw.max(0) < 0.005 * ext)

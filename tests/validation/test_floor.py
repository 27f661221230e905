"""The validator's floor: the forward model's pixel areas, and its verdicts on
exact synthetic images of seeded random lines (bands 0.2-3 px wide, along
rows, columns and everything between, long and short arcs) at 1024^2."""

import numpy as np
import pytest
from scipy.integrate import quad

from raycga.validation.forward import Band, edge_area
from raycga.validation.reference import render_reference
from raycga.validation.study import demo_render_camera, demo_scene, floor_sweep, random_lines
from raycga.validation import format_table, validate_line_images

#: the issue's floor at 1024^2: centre and radius (conic shape), mean signed distance
FLOOR_CR, FLOOR_SD = 0.003, 0.001


def _disk_area_quad(C, R):
    """Area of the unit square inside the disk (C, R) by adaptive quadrature."""
    def height(x):
        h = np.sqrt(max(R * R - (x - C[0]) ** 2, 0.0))
        return max(0.0, min(0.5, C[1] + h) - max(-0.5, C[1] - h))
    # the integrand's kinks: where the circle meets the square's lines y = +-1/2
    ks = [C[0] - R, C[0] + R]
    for y in (-0.5, 0.5):
        if abs(y - C[1]) < R:
            w = np.sqrt(R * R - (y - C[1]) ** 2)
            ks += [C[0] - w, C[0] + w]
    xs = sorted(x for x in ks if -0.5 < x < 0.5)
    return quad(height, -0.5, 0.5, points=xs or None, limit=200, epsabs=1e-13)[0]


@pytest.mark.parametrize("R", [2.0, 7.0, 40.0, 300.0, 5000.0])
def test_edge_area_is_the_disk_area(R):
    rng = np.random.default_rng(int(R))
    for _ in range(60):
        th = rng.uniform(0, 2 * np.pi)
        if rng.random() < 0.4:                      # edges along rows and columns
            th = rng.choice([0, 0.5, 1, 1.5]) * np.pi + rng.normal(0, 1e-4)
        n = np.array([np.cos(th), np.sin(th)])
        q = rng.uniform(-0.8, 0.8) * n + rng.uniform(-0.4, 0.4) * np.array([-n[1], n[0]])
        inside = edge_area(q[None], n[None], np.array([1.0 / R]))[0]
        outside = edge_area(q[None], -n[None], np.array([-1.0 / R]))[0]
        exact = _disk_area_quad(q + R * n, R)
        # (the quadrature's R^2 - x^2 carries ~1e-16 R^2 of round-off)
        assert abs(inside - exact) < 1e-9 + 1e-15 * R * R
        assert abs(inside + outside - 1.0) < 1e-12


def test_band_coverage_matches_the_reference_renderer():
    """The model's coverage against the independent ray tracer's (32 x 32
    samples): unbiased, and within the samples' resolution per pixel."""
    for rig in ("para", "hyper"):
        cam, _ = demo_scene(256, rig=rig)
        lines = random_lines(cam, np.random.default_rng(5), 2)
        img = render_reference(demo_render_camera(cam), [l + (1.0,) for l in lines], spp=32)
        H, W = img.shape
        vv, uu = np.mgrid[0:H, 0:W]
        px = np.stack([uu.ravel() + 0.5, vv.ravel() + 0.5], axis=-1)
        for p0, p1, r in lines:
            li = cam.line_image(p0, p1)
            band = Band(cam, li.p0_local, li.p1_local, r * cam.local_scale, px)
            psi_lo, psi_hi = li.visible[0][0] + 0.05, li.visible[-1][1] - 0.05
            near = (band.ok & band.ahead & (np.abs(band.G) < band.rho + 4 * band.gnorm)
                    & (band.psi > psi_lo) & (band.psi < psi_hi))
            single = render_reference(demo_render_camera(cam), [(p0, p1, r, 1.0)], spp=32)
            d = (band.coverage() - single.ravel())[near]
            assert near.sum() > 100
            assert np.abs(d).max() < 0.04, (rig, np.abs(d).max())
            assert abs(d.mean()) < 2e-3, (rig, d.mean())


@pytest.mark.parametrize("rig,seed", [("para", 0), ("hyper", 1)])
def test_floor_on_random_lines_at_1024(rig, seed):
    """No line fails (a line the background stage cannot separate is skipped,
    saying so); judged quantities are within the floor plus three of
    their standard errors (the renderer's own sampling noise, 12 x 12 jittered
    samples here; validation/floor.py measures at 32 x 32)."""
    cam, lines, img, res = floor_sweep(rig, 1024, 6, spp=12, seed=seed)
    table = format_table(res)
    assert all(r.status != "fail" for r in res), table
    n_judged = 0
    for r in res:
        if r.status != "pass":
            continue
        assert abs(r.mean_signed_distance) <= FLOOR_SD + 3 * r.mean_signed_se, table
        if r.circle is not None and r.circle.centre_radius_judged:
            n_judged += 1
            assert r.circle.centre_error <= FLOOR_CR + 3 * r.circle.centre_se, table
            assert abs(r.circle.radius_error) <= FLOOR_CR + 3 * r.circle.radius_se, table
        if r.conic.shape_judged and r.conic.kind != "circle":
            n_judged += 1
            assert r.shape_error <= FLOOR_CR + 3 * r.conic.shape_se, table
    assert n_judged >= 3, table


def test_mean_signed_standard_error_is_calibrated():
    """The standard error of the mean signed distance describes its scatter
    over noise draws (within a factor 2: twelve draws), for circles and conics."""
    for rig in ("para", "hyper"):
        cam, lines = demo_scene(384, halfwidth_px=1.2, rig=rig)
        lines = lines[:3]
        img = render_reference(demo_render_camera(cam), [l + (1.0,) for l in lines], spp=6)
        rng = np.random.default_rng(11)
        runs = [validate_line_images(img + rng.normal(0.0, 0.1, img.shape), cam, lines)
                for _ in range(12)]
        for k in range(len(lines)):
            msd = [run[k].mean_signed_distance for run in runs if run[k].status == "pass"]
            se = np.sqrt(np.mean([run[k].mean_signed_se ** 2 for run in runs
                                  if run[k].status == "pass"]))
            assert len(msd) >= 10
            assert 0.5 < np.std(msd, ddof=1) / se < 2.0, (rig, k, np.std(msd, ddof=1), se)

"""Tests of the reference renderer and the line-image validator."""

import dataclasses
import json

import numpy as np
import pytest

from raycga.cameras import TracedRig, UnifiedCamera
from raycga.validation.reference import render_reference
from raycga.validation.study import band_lines
from raycga.validation import (Tolerances, format_table, results_to_dict, results_to_json,
                             validate_line_images)

N = 384
SEGMENTS = [
    ([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3]),
    ([-1.6, -4.0, 0.5], [-1.6, 4.0, 0.5]),
    ([0.6, -3.0, -1.5], [2.4, 3.0, 1.5]),
]
HALF_WIDTH_PX = 1.8


def _plane_map(n, shift=(0.0, 0.0)):
    """The orthographic camera's map from the local plane to pixels: the rim at
    theta_min = 40 deg of the ell = 1 mirror touches the image sides."""
    s = (n / 2.0) / (1.0 / np.tan(np.radians(20.0)))
    return np.array([[s, 0.0, n / 2.0 + shift[0]], [0.0, s, n / 2.0 + shift[1]]])


def _camera(ell=1.0, shift=(0.0, 0.0), n=N):
    return UnifiedCamera.para_from_plane_map(ell, _plane_map(n, shift), (n, n), 40.0, 175.0)


def _lines(cam):
    """Cylinder radii giving a band of about HALF_WIDTH_PX at the closest point."""
    return band_lines(cam, SEGMENTS, HALF_WIDTH_PX)


@pytest.fixture(scope="module")
def scene():
    cam = _camera()
    lines = _lines(cam)
    img = render_reference(cam, [l + (1.0,) for l in lines], spp=8)
    return cam, lines, img


def _judged(res):
    return [r for r in res if r.circle.centre_radius_judged]


def test_reference_adaptive_equals_full():
    cam = _camera(n=96)
    lines = _lines(_camera())
    cyl = [l + (2.0,) for l in lines]
    a = render_reference(cam, cyl, spp=3)
    b = render_reference(cam, cyl, spp=3, adaptive=False)
    np.testing.assert_array_equal(a, b)
    assert a.max() == 2.0 and (a > 0).sum() > 50


def test_reference_band_on_analytic_circle(scene):
    """The rendered bands lie on the analytic circles (coarse, independent check)."""
    cam, lines, img = scene
    vv, uu = np.nonzero(img > 0.5)
    d = np.full(uu.size, np.inf)
    for p0, p1, _ in lines:
        li = cam.line_image(p0, p1)
        d = np.minimum(d, np.abs(np.hypot(uu + 0.5 - li.cx, vv + 0.5 - li.cy) - li.r))
    assert np.max(d) < HALF_WIDTH_PX + 1.0


def test_exact_image_passes(scene):
    cam, lines, img = scene
    res = validate_line_images(img, cam, lines)
    assert len(res) == len(lines)
    assert all(r.status == "pass" for r in res), format_table(res)
    j = _judged(res)
    assert len(j) >= 2
    for r in j:
        assert abs(r.mean_signed_distance) < 0.005
        assert r.circle.centre_error < 0.03 and abs(r.circle.radius_error) < 0.03
        assert r.n_points >= 30 and r.coverage > 0.95


def test_noisy_image_passes(scene):
    cam, lines, img = scene
    rng = np.random.default_rng(12345)
    noisy = img + rng.normal(0.0, 0.03, img.shape)
    res = validate_line_images(noisy, cam, lines)
    assert all(r.status == "pass" for r in res), format_table(res)
    for r in _judged(res):
        assert abs(r.mean_signed_distance) < 0.015


def test_rgb_input(scene):
    cam, lines, img = scene
    r1 = validate_line_images(img, cam, lines)
    r3 = validate_line_images(np.repeat(img[..., None], 3, axis=2).astype(np.float32), cam, lines)
    for a, b in zip(r1, r3):
        assert a.status == b.status
        assert a.circle.fit_r == pytest.approx(b.circle.fit_r, abs=1e-4)


def test_fails_when_ell_perturbed():
    nominal = _camera()
    lines = _lines(nominal)
    wrong = _camera(ell=1.01)
    img = render_reference(wrong, [l + (1.0,) for l in lines], spp=4)
    res = validate_line_images(img, nominal, lines)
    judged = _judged(res)
    assert judged and all(r.status == "fail" for r in judged), format_table(res)


def test_fails_when_shifted():
    nominal = _camera()
    lines = _lines(nominal)
    shifted = _camera(shift=(0.2, 0.0))
    img = render_reference(shifted, [l + (1.0,) for l in lines], spp=4)
    res = validate_line_images(img, nominal, lines)
    judged = _judged(res)
    assert judged and all(r.status == "fail" for r in judged), format_table(res)
    for r in judged:
        assert r.circle.dx == pytest.approx(0.2, abs=0.05)


def test_blank_image_fails(scene):
    cam, lines, img = scene
    res = validate_line_images(np.zeros_like(img), cam, lines)
    assert all(r.status == "fail" for r in res)
    assert all("not found" in r.reason for r in res)


def test_skips_degenerate_and_large(scene):
    cam, lines, img = scene
    extra = [([1.0, 2.0, -1.0], [1.0, 2.0, 1.0], 0.01)]
    res = validate_line_images(img, cam, list(lines) + extra, max_radius_px=80.0)
    assert res[-1].status == "skipped" and "M_z" in res[-1].reason
    for r in res[:-1]:
        if r.circle.analytic_r > 80.0:
            assert r.status == "skipped" and "max_radius_px" in r.reason


def test_tolerances_configurable(scene):
    cam, lines, img = scene
    res = validate_line_images(img, cam, lines, tolerances=Tolerances(1e-6, 1e-6, 1e-7))
    assert all(r.status == "fail" for r in _judged(res))


def test_report_formats(scene):
    cam, lines, img = scene
    res = validate_line_images(img, cam, lines, keep_points=True)
    table = format_table(res)
    assert table.splitlines()[0].startswith("line")
    assert len(table.splitlines()) == len(res) + 1
    d = json.loads(results_to_json(res))
    assert d["all_passed"] and d["n_pass"] == len(res)
    assert d["lines"][0]["points"] and len(d["lines"][0]["points"][0]) == 2
    assert set(res[0].flat()) <= set(d["lines"][0]) | {"points"}
    assert results_to_dict(res)["tolerances"]["centre_px"] == 0.05


def test_doctests():
    import doctest
    import raycga.validation.reference as ref
    import raycga.validation.pipeline as val
    for m in (ref, val):
        r = doctest.testmod(m, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                            extraglobs={"np": np})
        assert r.failed == 0 and r.attempted > 3


def test_standard_errors_are_calibrated(scene):
    """The circle fit's standard errors describe the scatter of the centre and
    radius over independent noise draws (within a factor of 2)."""
    cam, lines, img = scene
    rng = np.random.default_rng(2024)
    runs = [validate_line_images(img + rng.normal(0.0, 0.15, img.shape), cam, lines)
            for _ in range(12)]
    for k in range(len(lines)):
        rs = [run[k] for run in runs if np.isfinite(run[k].circle.fit_r)]
        assert len(rs) >= 10
        scatter_r = np.std([r.circle.fit_r for r in rs], ddof=1)
        scatter_c = np.sqrt(np.var([r.circle.fit_cx for r in rs], ddof=1) + np.var([r.circle.fit_cy for r in rs], ddof=1))
        se_r = np.sqrt(np.mean([r.circle.radius_se ** 2 for r in rs]))
        se_c = np.sqrt(np.mean([r.circle.centre_se ** 2 for r in rs]))
        assert 0.5 < scatter_r / se_r < 2.0, (k, scatter_r, se_r)
        assert 0.5 < scatter_c / se_c < 2.0, (k, scatter_c, se_c)


def test_max_se_fraction_leaves_noise_unjudged_but_judges_systematic_errors(scene):
    cam, lines, img = scene
    noisy = img + np.random.default_rng(7).normal(0.0, 0.05, img.shape)
    strict = validate_line_images(noisy, cam, lines)
    gated = validate_line_images(noisy, cam, lines, max_se_fraction=1 / 3)
    for a, b in zip(strict, gated):
        np.testing.assert_equal(a.mean_signed_distance, b.mean_signed_distance)
        if b.circle.centre_radius_judged:
            assert max(b.circle.centre_se, b.circle.radius_se) <= 0.05 / 3
        elif a.circle.centre_radius_judged:
            assert "c unjudged" in b.verdict and "r" in b.verdict
    assert any(a.circle.centre_radius_judged and not b.circle.centre_radius_judged for a, b in zip(strict, gated))
    # a clean image of a shifted camera: tiny standard errors, so still judged and failed
    nominal = _camera()
    img_s = render_reference(_camera(shift=(0.2, 0.0)), [l + (1.0,) for l in _lines(nominal)], spp=4)
    res = validate_line_images(img_s, nominal, _lines(nominal), max_se_fraction=1 / 3)
    judged = _judged(res)
    assert judged and all(r.status == "fail" for r in judged), format_table(res)


# ----------------------------------------------------------------------------
# conics: the unified camera of the hyperbolic and ellipsoidal rigs
# ----------------------------------------------------------------------------

SEG_HYPER = [([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3]), ([-1.6, -4.0, 0.5], [-1.6, 4.0, 0.5]),
             ([0.6, -3.0, -1.5], [2.4, 3.0, 1.5]), ([-2.5, -3.8, -0.9], [3.5, 2.2, 0.3])]
SEG_ELL = [([-4.0, 1.0, 0.5], [4.0, 1.0, 0.5]), ([-1.6, -4.0, 0.9], [-1.6, 4.0, 0.6]),
           ([0.6, -3.0, 1.5], [2.4, 3.0, 0.4]), ([-2.5, -3.8, 0.9], [3.5, 2.2, 0.7])]


def _unified_lines(cam, segments, hw=HALF_WIDTH_PX):
    """Radii giving a band of about ``hw`` px at each segment's closest point."""
    return band_lines(cam, segments, hw)


def _conic_rig(kind):
    if kind == "hyper":
        args = (1.6, 0.8, (N, N))
        kw = dict(fov=70.0, theta_min=60.0)
        return UnifiedCamera.hyper(*args, **kw), TracedRig(*args, **kw), SEG_HYPER
    args = (0.6, 0.8, (N, N))
    kw = dict(f=331.2, theta_min=90.0)
    return UnifiedCamera.ellipsoidal(*args, **kw), TracedRig(*args, **kw), SEG_ELL


@pytest.fixture(scope="module", params=["hyper", "ellipsoidal"])
def conic_scene(request):
    """Renders ray traced through the mirror in numpy (TracedRig): independent
    of the unified model the validator is given."""
    cam, rig, segs = _conic_rig(request.param)
    lines = _unified_lines(cam, segs)
    img = render_reference(rig, [l + (1.0,) for l in lines], spp=6)
    return cam, lines, img


def test_conic_exact_image_passes(conic_scene):
    cam, lines, img = conic_scene
    res = validate_line_images(img, cam, lines)
    assert all(r.status == "pass" for r in res), format_table(res)
    assert all(r.model == "unified" and r.conic.kind == "ellipse" for r in res)
    judged = [r for r in res if r.conic.shape_judged]
    assert len(judged) >= 3
    for r in res:
        assert abs(r.mean_signed_distance) < 0.005
        assert r.rms < 0.03 and r.coverage > 0.95 and r.n_points >= 40
    for r in judged:
        assert r.shape_error < 0.02 and r.arc_deg >= 45


def test_conic_fails_when_xi_perturbed(conic_scene):
    cam, lines, img = conic_scene
    wrong = dataclasses.replace(cam, xi=cam.xi * 1.002)
    res = validate_line_images(img, wrong, lines)
    assert all(r.status == "fail" for r in res), format_table(res)
    assert all("mean signed" in r.reason for r in res)


def test_conic_fails_when_principal_point_shifted(conic_scene):
    cam, lines, img = conic_scene
    K = cam.K.copy()
    K[0, 2] += 0.2
    res = validate_line_images(img, dataclasses.replace(cam, K=K), lines)
    judged = [r for r in res if r.conic.shape_judged]
    assert judged and all(r.status == "fail" and "conic shape" in r.reason for r in judged), \
        format_table(res)


def test_conic_noisy_image_passes(conic_scene):
    cam, lines, img = conic_scene
    noisy = img + np.random.default_rng(321).normal(0.0, 0.03, img.shape)
    res = validate_line_images(noisy, cam, lines)
    assert all(r.status == "pass" for r in res), format_table(res)
    for r in res:
        assert abs(r.mean_signed_distance) < 0.015


def test_conic_degenerate_lines_skipped(conic_scene):
    cam, lines, img = conic_scene
    extra = [([1.0, 2.0, -1.0], [1.0, 2.0, 1.0], 0.01),          # plane contains the axis
             ([0.3, 0.3, 0.3], [0.6, 0.6, 0.6], 0.01)]           # through the focus
    res = validate_line_images(img, cam, list(lines) + extra)
    assert res[-2].status == "skipped" and "axis" in res[-2].reason
    assert res[-1].status == "skipped" and "focus" in res[-1].reason
    assert all(r.status == "pass" for r in res[:-2])
    res = validate_line_images(img, cam, lines, max_radius_px=100.0)
    assert all(r.status == "skipped" and "radius of curvature" in r.reason for r in res)


def test_conic_report_formats(conic_scene):
    cam, lines, img = conic_scene
    res = validate_line_images(img, cam, lines, keep_points=True)
    table = format_table(res)
    head = table.splitlines()[0].split()
    assert head[:3] == ["line", "status", "conic"] and "shape" in head and "mean_sd" in head
    d = json.loads(results_to_json(res))
    assert d["all_passed"] and d["tolerances"]["shape_px"] == 0.05
    line = d["lines"][0]
    assert line["model"] == "unified" and len(line["analytic_conic"]) == 6
    assert len(line["fit_conic"]) == 6 and line["points"]
    assert line["centre_error"] is None


def test_para_rig_traced_independently(scene):
    """The para rig's image traced by TracedRig (orthographic camera, the
    paraboloid's quadric, the law of reflection: nothing of the unified model)
    passes with the exact tolerances, with the same detected curves as the
    image rendered through the model itself."""
    cam, lines, img = scene
    rig = TracedRig(1.0, cam.ell, cam.resolution, width=cam.resolution[0] * cam.ell / cam.gamma,
                    principal_point=cam.principal_point, theta_min=cam.theta_min,
                    theta_max=cam.theta_max)
    traced = render_reference(rig, [l + (1.0,) for l in lines], spp=8)
    tol = Tolerances(centre_px=0.02, radius_px=0.02, mean_signed_px=0.005)
    a = validate_line_images(img, cam, lines, tolerances=tol)
    b = validate_line_images(traced, cam, lines, tolerances=tol)
    for ra, rb in zip(a, b):
        assert rb.status == ra.status == "pass" and rb.conic.kind == "circle", format_table(b)
        assert rb.mean_signed_distance == pytest.approx(ra.mean_signed_distance, abs=1e-3)
        assert rb.n_points == ra.n_points


def test_not_a_camera_rejected(scene):
    _, lines, img = scene
    with pytest.raises(ValueError, match="UnifiedCamera .* or a TracedRig"):
        validate_line_images(img, object(), lines)


def test_conic_shape_standard_error_is_calibrated():
    """shape_se (largest standard error of the fitted conic over the arc)
    describes the scatter of the fitted curve over noise draws (within 2x), and
    max_se_fraction leaves a noise-dominated shape unjudged."""
    cam, rig, segs = _conic_rig("hyper")
    lines = _unified_lines(cam, segs)[:2]
    img = render_reference(rig, [l + (1.0,) for l in lines], spp=4)
    rng = np.random.default_rng(99)
    runs = [validate_line_images(img + rng.normal(0.0, 0.15, img.shape), cam, lines)
            for _ in range(10)]
    for k in range(len(lines)):
        rs = [run[k] for run in runs if np.isfinite(run[k].shape_error)]
        assert len(rs) >= 8
        se = np.sqrt(np.mean([r.conic.shape_se ** 2 for r in rs]))
        # the shape error is the largest |deviation| over the arc: about 1-3 standard errors
        rms_shape = np.sqrt(np.mean([r.shape_error ** 2 for r in rs]))
        assert 0.5 < rms_shape / se < 4.0, (k, rms_shape, se)
    res = validate_line_images(img + rng.normal(0.0, 0.15, img.shape), cam, lines,
                               max_se_fraction=0.05)
    assert all(not r.conic.shape_judged and "standard error" in r.reason for r in res)


def test_conic_fit_too_few_or_coincident_points():
    """The conic fit reports failure in the shape its caller unpacks: None
    without ``at``, (None, None) with it (fewer than 6 points; all coincident)."""
    from raycga.validation.fits import fit_conic as _fit_conic
    at = np.zeros((3, 2))
    t = np.linspace(0.0, 1.0, 5)
    few = np.c_[np.cos(t), np.sin(t)]
    same = np.ones((8, 2))
    assert _fit_conic(few) is None
    assert _fit_conic(few, at=at) == (None, None)
    assert _fit_conic(same) is None
    assert _fit_conic(same, at=at) == (None, None)

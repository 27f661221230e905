"""Line images of non-central rigs: the validator against the curves of the
lines' exactly projected points, on images of the independent ray tracer."""

import numpy as np
import pytest

from raycga.cameras import TracedRig
from raycga.geometry.mirror import second_focus
from raycga.validation import format_table, validate_line_images
from raycga.validation.reference import render_reference

N = 384
SEGMENTS = [([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3]), ([-1.6, -4.0, 0.5], [-1.6, 4.0, 0.5]),
            ([0.6, -3.0, -1.5], [2.4, 3.0, 1.5]), ([-2.5, -3.8, -0.9], [3.5, 2.2, 0.3])]


def _rig(kind, **change):
    if kind == "sphere":
        kw = dict(eccentricity=0.0, semi_latus_rectum=1.0, fov=40.0, camera_position=[0.0, 0.0, -4.0], theta_min=110.0)
    elif kind == "displaced":
        z2 = second_focus(1.5, 5 / 12)
        kw = dict(eccentricity=1.5, semi_latus_rectum=5 / 12, fov=90.0, camera_position=[0.03, -0.02, z2],
                  theta_min=60.0)
    else:      # an orthographic camera at a hyperboloid: no single viewpoint
        kw = dict(eccentricity=1.3, semi_latus_rectum=1.0, width=5.0, theta_min=60.0)
    kw.update(change)
    return TracedRig(resolution=(N, N), look=1, **kw)


@pytest.fixture(scope="module", params=["sphere", "displaced", "ortho"])
def rendered(request):
    rig = _rig(request.param)
    lines = [(np.array(a), np.array(b), 0.03) for a, b in SEGMENTS]
    img = render_reference(rig, [l + (1.0,) for l in lines], spp=8)
    return request.param, rig, lines, img


def test_exact_image_passes(rendered):
    kind, rig, lines, img = rendered
    res = validate_line_images(img, rig, lines)
    table = format_table(res)
    passed = [r for r in res if r.status == "pass"]
    assert len(passed) >= 3 and not any(r.status == "fail" for r in res), table
    assert all(r.model == "traced" and r.conic.kind == "projected" for r in res)
    assert max(abs(r.mean_signed_distance) for r in passed) < 0.005, table
    assert max(r.shape_error for r in passed) < 0.015, table


def test_noisy_image_passes(rendered):
    kind, rig, lines, img = rendered
    noisy = img + np.random.default_rng(3).normal(0.0, 0.05, img.shape)
    res = validate_line_images(noisy, rig, lines)
    assert not any(r.status == "fail" for r in res), format_table(res)
    assert sum(r.status == "pass" for r in res) >= 3, format_table(res)


def test_wrong_rig_fails(rendered):
    """The camera moved by 1 % of its distance from the mirror (the sphere's
    and the hyperboloid's), the orthographic image 0.3 % wider: every judged
    line fails."""
    kind, rig, lines, img = rendered
    if kind == "sphere":
        wrong = _rig(kind, camera_position=[0.0, 0.0, -4.04])
    elif kind == "displaced":
        z2 = second_focus(1.5, 5 / 12)
        wrong = _rig(kind, camera_position=[0.03, -0.02 + 0.01 * abs(z2), z2])
    else:
        wrong = _rig(kind, width=5.0 * 1.003)
    res = validate_line_images(img, wrong, lines)
    judged = [r for r in res if r.status != "skipped"]
    assert len(judged) >= 3 and all(r.status == "fail" for r in judged), format_table(res)

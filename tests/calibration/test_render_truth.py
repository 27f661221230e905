"""The rendered views against their exact ground truth: the squares' colours
where the truth puts them, and OpenCV's own corner detector on the rendered
pictures.  Marked ``mitsuba`` (the ``llvm`` fixture) and needing OpenCV."""
from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.special import ndtr

from raycga.calibration import (Checkerboard, degrade, detect_checkerboard, grey, make_view_set,
                                match, rig_sensor)
from raycga.calibration.scene import BLACK, ENVIRONMENT, WHITE
from raycga.cameras import project
from raycga.rendering.render import Image

#: Mitsuba and raycga's plugins (tests/conftest.py marks by folder only the Mitsuba
#: layers' folders and the tests taking a variant fixture; these need them all).
pytestmark = pytest.mark.mitsuba


def test_the_squares_are_where_the_truth_says(llvm):
    """Each square's centre, projected exactly, lands on a pixel of exactly its
    colour (the shading has no variance: module notes of raycga.calibration.scene);
    and the environment shows past the target."""
    board = Checkerboard(rows=4, cols=5, square=0.6)
    vs = make_view_set(rig_sensor("hyper", resolution=300, eccentricity=1.5), board, 2,
                       seed=1, spp=4, distance=(2.5, 3.0), tilt=(0.0, 30.0))
    s = board.square
    r, c = np.mgrid[0:board.rows, 0:board.cols]
    centres = np.c_[(c.ravel() - 0.5) * s, (r.ravel() - 0.5) * s, np.zeros(r.size)]
    is_black = ((r + c) % 2 == 0).ravel()
    for t, img in zip(vs.truths, vs.images):
        X = centres @ t.world_from_target[:3, :3].T + t.world_from_target[:3, 3]
        pr = project(vs.model, X)
        assert pr.visible[:, 0].all()
        ij = np.floor(pr.pixels[:, 0]).astype(int)
        values = img.radiance[ij[:, 1], ij[:, 0]]
        assert np.all(values == np.where(is_black, BLACK, WHITE)[:, None].astype(np.float32))
        # past the target the environment, outside the mirror nothing
        assert np.any(img.radiance == np.float32(ENVIRONMENT)) and np.any(img.radiance == 0.0)


@pytest.mark.parametrize("kind, params", [("para", {}), ("hyper", {"eccentricity": 1.5})])
def test_opencv_finds_the_exact_corners(llvm, kind, params):
    """``cv2.findChessboardCornersSB`` on the rendered PNG finds every board's
    corners where the exact projection puts them.

    Tolerances, from the study (validation/calibration_opencv.md, 800², 16
    spp, 12 views a rig: per-view medians 0.03-0.13 px, all corners' median
    0.05-0.07 px, mean offsets within 0.02 px) and this test's set-up at
    seeds 5-7 (per-view medians 0.04-0.10 px, single corners up to 1.6 px,
    mean offsets within 0.031 px): per view a median of 0.2 px and a max of
    2 px (the study's threshold of a false detection); over the views a mean
    offset of 0.05 px in u and v.  A pixel convention off by half a pixel,
    or a target rendered a square away from its truth, fails them."""
    board = Checkerboard()
    t0 = time.perf_counter()
    vs = make_view_set(rig_sensor(kind, resolution=600, **params), board, 3, seed=5, spp=16)
    offsets = []
    for t, img in zip(vs.truths, vs.images):
        found = detect_checkerboard(grey(img), board, "sb")
        assert found is not None
        paired = match(found, t.opencv_pixels)
        assert paired is not None
        ids, err = paired
        assert len(ids) == board.corner_count
        assert np.median(err) <= 0.2 and err.max() <= 2.0, (np.median(err), err.max())
        offsets.append((found - t.opencv_pixels[ids]).mean(axis=0))
    assert np.all(np.abs(np.mean(offsets, axis=0)) <= 0.05), offsets
    print(f"{kind}: 3 views rendered and detected in {time.perf_counter() - t0:.1f} s")


def _flat(value, shape=(64, 64, 3)):
    return Image(np.full(shape, value, np.float32), ("R", "G", "B"), "RGB", 3, 1, 1)


def test_noise_is_seeded_gaussian_of_its_sigma():
    a = degrade(_flat(0.5), noise=0.02, rng=np.random.default_rng([7, 0]))
    b = degrade(_flat(0.5), noise=0.02, rng=np.random.default_rng([7, 0]))
    c = degrade(_flat(0.5), noise=0.02, rng=np.random.default_rng([7, 1]))
    assert np.array_equal(a.pixels, b.pixels) and not np.array_equal(a.pixels, c.pixels)
    d = a.pixels - 0.5
    assert abs(d.mean()) < 3 * 0.02 / np.sqrt(d.size)
    assert abs(d.std() / 0.02 - 1.0) < 0.02
    assert a.metadata == {"noise_sigma": 0.02, "blur_sigma_px": 0.0}
    im = _flat(0.5)
    assert degrade(im) is im                         # off by default: the render itself


def test_blur_is_a_gaussian_of_its_sigma_in_pixels():
    """A step edge blurred by sigma: its profile is the Gaussian's integral
    (0.5 at the edge, ~0.841 one sigma inside), the total kept."""
    px = np.zeros((8, 64, 3), np.float32)
    px[:, 32:] = 1.0
    im = Image(px, ("R", "G", "B"), "RGB", 3, 1, 1)
    out = degrade(im, blur=3.0).pixels[4, :, 0]
    x = np.arange(64) + 0.5 - 32.0                   # pixel centres from the edge
    assert np.allclose(out, ndtr(x / 3.0), atol=0.02)
    assert np.isclose(out.sum(), px[4, :, 0].sum(), rtol=1e-3)

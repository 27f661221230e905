"""The calibration targets' geometry and the poses' rules, in numpy alone (no
Mitsuba): checked against the targets' definitions, not against the code's
own formulas."""
from __future__ import annotations

import numpy as np
import pytest

from raycga.calibration.poses import sample_poses, to_world, view_truth
from raycga.calibration.targets import Checkerboard, SquareGrid, make_target
from raycga.cameras import UnifiedCamera
from raycga.errors import UsageError


def _area(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return 0.5 * np.cross(b - a, c - a)


def _colour_at(target, points):
    """The colour (True: black) of the cell of each target-frame point, from the mesh."""
    V, black, white = target.mesh()
    out = []
    for p in points:
        hit = None
        for F, colour in ((black, True), (white, False)):
            a, b, c = V[F[:, 0], :2], V[F[:, 1], :2], V[F[:, 2], :2]

            def side(u, v):
                return ((v[:, 0] - u[:, 0]) * (p[1] - u[:, 1])
                        - (v[:, 1] - u[:, 1]) * (p[0] - u[:, 0]))
            s1, s2, s3 = side(a, b), side(b, c), side(c, a)
            inside = ((s1 <= 0) & (s2 <= 0) & (s3 <= 0)) | ((s1 >= 0) & (s2 >= 0) & (s3 >= 0))
            if inside.any():
                hit = colour
        out.append(hit)
    return out


@pytest.mark.parametrize("rows, cols, square, margin", [(7, 9, 0.35, None), (4, 3, 1.0, 0.0),
                                                        (5, 6, 0.2, 0.5)])
def test_checkerboard_corners_and_cells(rows, cols, square, margin):
    b = Checkerboard(rows=rows, cols=cols, square=square, margin=margin)
    m = square if margin is None else margin
    C = b.corners()
    assert b.pattern_size == (cols - 1, rows - 1) and len(C) == (rows - 1) * (cols - 1)
    # OpenCV's order: x fastest, spacing one square, origin the first corner, z = 0
    grid = C.reshape(rows - 1, cols - 1, 3)
    assert np.allclose(np.diff(grid[..., 0], axis=1), square)
    assert np.allclose(np.diff(grid[..., 1], axis=0), square)
    assert np.all(C[:, 2] == 0) and np.all(C[0] == 0)
    V, black, white = b.mesh()
    # the cells tile the plate (rows + 2 margins) x (cols + 2 margins), every triangle facing -z
    A = np.concatenate([_area(V, black), _area(V, white)])
    assert np.all(A[:, 2] < 0) and np.allclose(A[:, :2], 0)
    assert np.isclose(-A[:, 2].sum(), (cols * square + 2 * m) * (rows * square + 2 * m))
    # half the squares black (square (0, 0) black: the larger half for odd counts)
    assert np.isclose(-_area(V, black)[:, 2].sum(), ((rows * cols + 1) // 2) * square ** 2)
    # every inner corner is a vertex, and an X-junction: its diagonal neighbours alike,
    # its side neighbours opposite; square (0, 0) (left of and above corner 0) black
    for c in C[[0, len(C) // 2, len(C) - 1]]:
        assert np.min(np.linalg.norm(V - c, axis=1)) == 0.0
        q = 0.25 * square
        nw, ne, se, sw = _colour_at(b, [c + [-q, -q, 0], c + [q, -q, 0], c + [q, q, 0],
                                        c + [-q, q, 0]])
        assert nw == se and ne == sw and nw != ne
    assert _colour_at(b, [C[0] + [-0.5 * square, -0.5 * square, 0]]) == [True]
    if m > 0:       # the margin is white
        assert _colour_at(b, [C[0] + [-square - 0.5 * m, -square - 0.5 * m, 0]]) == [False]


def test_square_grid_corners_and_cells():
    g = SquareGrid(rows=2, cols=3, square=1.0, gap=0.5, margin=0.25)
    C = g.corners()
    assert len(C) == 4 * 2 * 3
    pts = C.reshape(4, 6, 3)
    # along x: square, gap, square, ...: 0, 1, 1.5, 2.5, 3, 4
    assert np.allclose(pts[0, :, 0], [0, 1, 1.5, 2.5, 3, 4])
    assert np.allclose(pts[:, 0, 1], [0, 1, 1.5, 2.5])
    V, black, white = g.mesh()
    assert np.isclose(-_area(V, black)[:, 2].sum(), 6 * 1.0)
    assert np.isclose(-np.concatenate([_area(V, black), _area(V, white)])[:, 2].sum(),
                      (4 + 0.5) * (2.5 + 0.5))
    # square centres black, gap centres white, the margin white
    assert _colour_at(g, [[0.5, 0.5, 0], [2.0, 0.5, 0], [3.5, 2.0, 0]]) == [True, True, True]
    assert _colour_at(g, [[1.25, 0.5, 0], [0.5, 1.25, 0], [-0.1, -0.1, 0]]) == [False] * 3
    # each corner is a vertex of a black cell
    used = np.unique(black)
    for c in C:
        assert np.min(np.linalg.norm(V[used] - c, axis=1)) == 0.0


@pytest.mark.parametrize("kind, params, words", [
    ("checkerboard", {"rows": 2}, "rows"),
    ("checkerboard", {"square": -1.0}, "square"),
    ("checkerboard", {"margin": float("nan")}, "margin"),
    ("checkerboard", {"gap": 0.1}, "gap"),
    ("squares", {"cols": 0}, "cols"),
    ("hexagons", {}, "target"),
])
def test_bad_targets_are_refused(kind, params, words):
    with pytest.raises(UsageError, match=words):
        make_target(kind, **params)


# ---------------------------------------------------------------- poses

CAM = UnifiedCamera.para(1.0, 4.8, (400, 400))


def test_poses_are_seeded_and_follow_their_ranges():
    board = Checkerboard(rows=5, cols=6, square=0.3)
    a = sample_poses(CAM, board, 6, seed=3, distance=(3.0, 4.0), tilt=(10.0, 40.0))
    b = sample_poses(CAM, board, 6, seed=3, distance=(3.0, 4.0), tilt=(10.0, 40.0))
    c = sample_poses(CAM, board, 6, seed=4, distance=(3.0, 4.0), tilt=(10.0, 40.0))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not any(np.allclose(x, y) for x, y in zip(a, c))
    for M in a:
        R = M[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
        centre = to_world(M, board.centre)
        # the centre lies on a viewing ray at a distance in range from its mirror point
        px, vis = CAM.project(centre)
        assert vis
        o, d = CAM.pixel_to_ray(px)
        v = centre - o
        assert np.linalg.norm(np.cross(v, d)) < 1e-9 and 3.0 - 1e-9 <= v @ d <= 4.0 + 1e-9
        # the printed side (-z of the target) is tilted 10-40 deg from the reversed ray
        tilt = np.degrees(np.arccos(np.clip(-M[:3, 2] @ -d, -1, 1)))
        assert 10.0 - 1e-6 <= tilt <= 40.0 + 1e-6


def test_the_truth_is_on_the_pixels_rays():
    """Each exact pixel's viewing ray (the model's inverse map) passes through its corner."""
    board = Checkerboard(rows=4, cols=5, square=0.3)
    for M in sample_poses(CAM, board, 3, seed=0):
        t = view_truth(CAM, board, M)
        assert t.visible.all()
        o, d = CAM.pixel_to_ray(t.pixels)
        miss = np.linalg.norm(np.cross(t.corners_world - o, d), axis=1)
        assert miss.max() < 1e-9
        assert np.allclose(t.opencv_pixels, t.pixels - 0.5)


def test_partly_visible_targets():
    """min_visible < 1 lets corners leave the view; they are marked, with NaN pixels."""
    board = Checkerboard(rows=7, cols=9, square=0.5)
    poses = sample_poses(CAM, board, 8, seed=2, distance=(2.0, 3.0), min_visible=0.5)
    seen = [view_truth(CAM, board, M) for M in poses]
    assert all(t.visible.mean() >= 0.5 for t in seen)
    partial = [t for t in seen if not t.visible.all()]
    assert partial, "no view with hidden corners: the test does not test"
    for t in partial:
        assert np.all(np.isnan(t.pixels[~t.visible])) and np.all(np.isfinite(t.pixels[t.visible]))


def test_impossible_poses_say_so():
    board = Checkerboard(rows=7, cols=9, square=0.35)
    narrow = UnifiedCamera.para(1.0, 4.8, (400, 400), theta_min=150.0)   # a 60 deg cone
    with pytest.raises(UsageError, match="no pose"):     # a board far wider than the view
        sample_poses(narrow, Checkerboard(square=100.0), 1, distance=(2.0, 3.0), max_tries=50)
    with pytest.raises(UsageError, match="tilt"):
        sample_poses(CAM, board, 1, tilt=(0.0, 90.0))
    with pytest.raises(UsageError, match="min_visible"):
        sample_poses(CAM, board, 1, min_visible=0.0)

"""Target poses a rig sees, and the exact pixels of their corners (numpy).

:func:`sample_poses` draws seeded random poses of a planar target
(:mod:`raycga.calibration.targets`) in front of a catadioptric rig, and
:func:`view_truth` gives each pose's ground truth: the exact pixel of every
corner, by :func:`raycga.cameras.project` (the unified model's projection for
a central rig, the exact reflection points for any rig), with its visibility.

The ground truth is that of the ideal target: its float64 corners
(:func:`to_world`) projected in float64, so that the target's object points
and the exact pixels agree to round-off (a calibration on them is exact).
Mitsuba renders the same points rounded to float32 (its vertices) through
the sensor's float32 rays: the render differs from the ideal by float32
rounding, about 1e-5 px at the study's sizes (the sensor's rays themselves
land within 1.4e-5 px of the exact model, ``tests/cameras/test_camera_files.py``).

How a pose is drawn
-------------------
1. A pixel, uniformly over the image, whose viewing ray exists (a mirror
   pixel); its ray (origin on the mirror, direction ``d``) from the rig's model.
2. The plate's centre on that ray at a distance uniform in ``distance``
   (world units, from the ray's mirror point).
3. The printed side's normal: ``-d`` tilted by an angle uniform in ``tilt``
   (degrees) about a random axis perpendicular to ``d``; the target's ``x``
   axis at a uniformly random angle in its plane.

A pose is kept when

- the target does not reach into the mirror (convex rigs: no point of a 9 x 9
  grid on the plate inside the mirror's quadric; the ellipsoidal rig's scene
  lies inside its spheroid) and does not stand between the camera and the
  mirror (the plate crosses none of the segments from the camera, or from far
  below for an orthographic camera, to the mirror points of a 16 x 16 grid of
  pixels): the exact path would render such a target, a real rig would not
  see past it;
- at least ``min_visible`` of the corners are visible (``project``: in the
  rig's view, in front of the mirror, inside the image) and none at two
  pixels; with ``min_visible = 1`` the whole plate too (48 points of its
  outline), so that a detector sees the white border;
- the printed side faces every visible corner's incoming ray.

For a spread of the targets over the image, each view keeps, of the first
``candidates`` poses that pass (Mitchell's best-candidate rule; 6 by default), the one whose
corners' mean pixel is farthest from those of the views already chosen.  The
draws use ``numpy.random.default_rng(seed)`` alone: the same seed, rig and
target give the same poses.

Examples
--------
>>> from raycga.cameras import UnifiedCamera
>>> from raycga.calibration.targets import Checkerboard
>>> cam = UnifiedCamera.para(1.0, 4.8, (400, 400))
>>> board = Checkerboard(rows=5, cols=6, square=0.3)
>>> poses = sample_poses(cam, board, 3, seed=1)
>>> truth = [view_truth(cam, board, M) for M in poses]
>>> [bool(t.visible.all()) for t in truth]
[True, True, True]
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from ..cameras import TracedRig, UnifiedCamera, project
from ..errors import UsageError

__all__ = ["ViewTruth", "DISTANCE", "TILT", "to_world", "view_truth", "sample_poses",
           "check_range"]

#: The default range of the target's distance from the mirror (world units:
#: for mirrors of semi-latus rectum 1 and the default target) and of its tilt (degrees).
DISTANCE = (2.5, 4.5)
TILT = (0.0, 50.0)

#: points per side of the plate grid tested against the mirror's body
_PLATE_GRID = 9
#: pixels per side of the grid whose camera-to-mirror segments the plate must not cross
_CAMERA_GRID = 16
#: points on the plate's outline that must be visible with ``min_visible = 1``
_OUTLINE = 12


class ViewTruth:
    """The ground truth of one view: a target at a pose, seen by a rig.

    Attributes
    ----------
    world_from_target : ndarray (4, 4)
        The pose: world point = ``world_from_target @ (target point, 1)``.
    corners_world : ndarray (N, 3)
        The corners in world coordinates (float64).
    pixels : ndarray (N, 2)
        Their exact pixels, raycga's continuous coordinates (pixel centres at
        ``i + 0.5``); NaN where not visible.
    visible : ndarray of bool (N,)
        Seen by the rig (:func:`raycga.cameras.project`'s ``visible``).
    """

    def __init__(self, world_from_target, corners_world, pixels, visible):
        self.world_from_target = np.asarray(world_from_target, dtype=np.float64)
        self.corners_world = np.asarray(corners_world, dtype=np.float64)
        self.pixels = np.asarray(pixels, dtype=np.float64)
        self.visible = np.asarray(visible, dtype=bool)

    @property
    def opencv_pixels(self) -> np.ndarray:
        """:attr:`pixels` in OpenCV's convention (pixel centres at integers): less 0.5."""
        return self.pixels - 0.5


def to_world(world_from_target, points) -> np.ndarray:
    """Target points (..., 3) in world coordinates (float64)."""
    M = np.asarray(world_from_target, dtype=np.float64)
    P = np.asarray(points, dtype=np.float64)
    return P @ M[:3, :3].T + M[:3, 3]


def view_truth(model, target, world_from_target) -> ViewTruth:
    """The exact pixels of ``target``'s corners at a pose (module notes).

    ``model`` is the rig's :class:`~raycga.cameras.UnifiedCamera` (central)
    or :class:`~raycga.cameras.TracedRig` (any rig).  A corner is visible if
    one of its solutions is; its pixel is that solution's (the first visible
    one, should a point be seen twice).
    """
    return _truth(model, target, world_from_target)[0]


def _first_visible(values, visible):
    """Per point, the slot of ``values`` (N, K, ...) of its first visible solution."""
    first = np.argmax(visible, axis=-1)
    return np.take_along_axis(values, first[:, None, None], axis=1)[:, 0]


def _truth(model, target, M):
    """:func:`view_truth` and the corners' :class:`~raycga.cameras.Projection`."""
    X = to_world(M, target.corners())
    pr = project(model, X)
    vis = pr.visible.any(axis=-1)
    px = _first_visible(pr.pixels, pr.visible)
    return ViewTruth(M, X, np.where(vis[:, None], px, np.nan), vis), pr


def check_range(name, value, lo=None, hi=None):
    """``(a, b)`` with ``lo <= a <= b <= hi``, finite, or ``UsageError`` naming ``name``."""
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError) as e:
        raise UsageError(f"{name}: expected two numbers (min, max), got {value!r}") from e
    if not (math.isfinite(a) and math.isfinite(b) and a <= b):
        raise UsageError(f"{name}: expected finite min <= max, got {value!r}")
    if (lo is not None and a < lo) or (hi is not None and b > hi):
        raise UsageError(f"{name}: expected values in [{lo}, {hi}], got {value!r}")
    return a, b


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _outline(target, n=_OUTLINE) -> np.ndarray:
    """Points along the plate's edges (target frame)."""
    P = target.plate()
    t = np.arange(n)[:, None] / n
    return np.concatenate([P[k] + t * (P[(k + 1) % 4] - P[k]) for k in range(4)])


def _plate_grid(target, n=_PLATE_GRID) -> np.ndarray:
    P = target.plate()
    s, t = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    s, t = s.ravel()[:, None], t.ravel()[:, None]
    return P[0] + s * (P[1] - P[0]) + t * (P[3] - P[0])


def _camera_segments(traced: TracedRig):
    """Segments (local) from the camera to the mirror points of a grid of pixels."""
    W, H = traced.resolution
    g = (np.arange(_CAMERA_GRID) + 0.5) / _CAMERA_GRID
    px = np.stack(np.meshgrid(g * W, g * H), axis=-1).reshape(-1, 2)
    p, _, ok = traced.trace(px)
    p = p[ok]
    if traced.orthographic:
        d = traced.camera_rays(px[ok])[1]
        far = 1e4 * max(traced.ell, float(np.abs(p).max(initial=0.0)))
        return p - far * d, p
    return np.broadcast_to(traced.camera_position, p.shape), p


def _crosses(a, b, M, target) -> bool:
    """Whether any segment ``a -> b`` (world) crosses the plate at pose ``M``."""
    P = target.plate()
    R, t = M[:3, :3], M[:3, 3]
    # segment end points in the target frame
    A, B = (a - t) @ R, (b - t) @ R
    za, zb = A[:, 2], B[:, 2]
    cross = za * zb < 0.0
    if not cross.any():
        return False
    f = za[cross] / (za[cross] - zb[cross])
    Q = A[cross] + f[:, None] * (B[cross] - A[cross])
    inside = ((Q[:, 0] >= P[0, 0]) & (Q[:, 0] <= P[1, 0]) & (Q[:, 1] >= P[0, 1])
              & (Q[:, 1] <= P[2, 1]))
    return bool(inside.any())


def _inside_mirror(traced: TracedRig, X_world) -> bool:
    """Whether a world point lies inside a convex rig's mirror body (``|p| < ell
    + alpha p_z``, the focus's side; alpha = 0: the sphere); never for the
    ellipsoidal rig (0 < alpha < 1), whose scene is inside its spheroid."""
    a = traced.alpha
    if 0.0 < a < 1.0:
        return False
    p = traced.points_to_local(X_world)
    return bool(np.any(np.linalg.norm(p, axis=-1) < traced.ell + a * p[:, 2]))


def _random_pose(model, target, rng, distance, tilt):
    """One pose drawn as the module notes say, or ``None`` (the pixel has no ray)."""
    W, H = model.resolution
    px = rng.uniform([0.0, 0.0], [W, H])
    o, d, ok = model.local_rays(px[None])
    if not ok[0]:
        return None
    o, d = model.points_to_world(o)[0], model.directions_to_world(d)[0]
    dist = rng.uniform(*distance)
    axis = _unit(np.cross(d, rng.normal(size=3)))
    n_front = Rotation.from_rotvec(math.radians(rng.uniform(*tilt)) * axis).apply(-d)
    z = -n_front
    u = rng.normal(size=3)
    x = _unit(u - (u @ z) * z)
    R = np.column_stack([x, np.cross(z, x), z])
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = o + dist * d - R @ target.centre
    return M


def _accept(model, traced, segments, target, M, min_visible):
    """``(truth, centre pixel)`` of a pose that passes every test (module notes), else ``None``."""
    if traced is not None:
        if _inside_mirror(traced, to_world(M, _plate_grid(target))):
            return None
        if segments is not None and _crosses(*segments, M, target):
            return None
    if min_visible >= 1.0:
        # the plate's corners first (most rejections, one cheap projection), then its outline
        if not project(model, to_world(M, target.plate())).visible.any(axis=-1).all():
            return None
        if not project(model, to_world(M, _outline(target))).visible.any(axis=-1).all():
            return None
    truth, pr = _truth(model, target, M)
    vis = truth.visible
    if vis.mean() < min_visible or not vis.any():
        return None
    if np.any(pr.visible.sum(axis=-1) > 1):
        return None                           # a corner seen twice
    mirror = _first_visible(pr.mirror_points, pr.visible)[vis]
    if isinstance(model, UnifiedCamera) and model.mirror_side < 0:
        towards = model.points_to_world(np.zeros(3)) - truth.corners_world[vis]   # the focus
    else:
        towards = model.points_to_world(mirror) - truth.corners_world[vis]
    n_front = -M[:3, 2]
    if np.any(towards @ n_front <= 0.0):
        return None
    return truth, truth.pixels[vis].mean(axis=0)


def sample_poses(model, target, views, *, seed=0, distance=DISTANCE, tilt=TILT,
                 min_visible=1.0, traced=None, candidates=6, max_tries=4000) -> list:
    """Seeded random poses of ``target`` that the rig sees (module notes).

    Parameters
    ----------
    model : UnifiedCamera or TracedRig
        The rig's model (what :func:`view_truth` projects with).
    target : Checkerboard or SquareGrid
    views : int
        How many poses.
    seed : int
    distance : (float, float)
        Range of the plate centre's distance along the viewing ray from the
        mirror, world units (default :data:`DISTANCE`).
    tilt : (float, float)
        Range of the angle between the printed side's normal and the reversed
        viewing ray, degrees, in [0, 85] (default :data:`TILT`).
    min_visible : float
        The fraction of corners that must be visible, in (0, 1]; 1: every
        corner and the whole plate.
    traced : TracedRig, optional
        The rig's camera and mirror, for the mirror-body and camera-blocking
        tests (default: ``model`` if it is a TracedRig, else no such tests).
    candidates : int
        Poses that pass, of which each view keeps the farthest from the others.
    max_tries : int
        Draws per view before giving up (:class:`~raycga.errors.UsageError`).

    Returns
    -------
    list of ndarray (4, 4)
        ``world_from_target`` of each view.
    """
    if isinstance(views, bool) or int(views) != views or views < 1:
        raise UsageError(f"views: expected a positive integer, got {views!r}")
    distance = check_range("distance", distance, lo=0.0)
    if distance[0] <= 0.0:
        raise UsageError(f"distance: expected positive distances, got {distance!r}")
    tilt = check_range("tilt", tilt, lo=0.0, hi=85.0)
    if not (0.0 < float(min_visible) <= 1.0):
        raise UsageError(f"min_visible: expected a fraction in (0, 1], got {min_visible!r}")
    if traced is None and isinstance(model, TracedRig):
        traced = model
    segments = None
    if traced is not None:
        a, b = _camera_segments(traced)
        segments = (traced.points_to_world(a), traced.points_to_world(b))
    rng = np.random.default_rng(seed)
    poses, centres = [], []
    for k in range(int(views)):
        found, tries = [], 0
        while len(found) < candidates and tries < max_tries:
            tries += 1
            M = _random_pose(model, target, rng, distance, tilt)
            if M is None:
                continue
            ok = _accept(model, traced, segments, target, M, float(min_visible))
            if ok is not None:
                found.append((M, ok[1]))
        if not found:
            raise UsageError(
                f"view {k}: no pose of the {target.kind} in {max_tries} draws keeps "
                f"{100 * float(min_visible):g} % of its corners visible in front of the rig "
                f"(distance {distance[0]:g}-{distance[1]:g}, tilt {tilt[0]:g}-{tilt[1]:g} deg): "
                "change the distances or the target's size")
        if centres:
            far = [min(np.linalg.norm(c - q) for q in centres) for _, c in found]
            M, c = found[int(np.argmax(far))]
        else:
            M, c = found[0]
        poses.append(M)
        centres.append(c)
    return poses

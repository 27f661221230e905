"""Frames and transforms (numpy only): one naming convention for every transform.

A transform is named for what it maps to and from, ``B_from_A`` (as pbrt-v4's
``RenderFromCamera``): ``world_from_local`` (4x4: the mirror's ``to_world``
in Mitsuba's terms), ``local_from_world`` (its inverse), ``cam_from_local``
(3x3 rotation to the omnidir camera frame).  Applying one is
:func:`transform_points` / :func:`transform_directions`; composing is ``@``.

The mirror's local frame: focus at the origin, mirror axis ``+z``
(:mod:`raycga.geometry.mirror`).  The paper's frame puts the axis along ``e1``;
:mod:`raycga.cga.conic` converts (``paper_from_local``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["as_matrix4", "check_similarity", "local_from", "transform_points",
           "transform_directions", "similarity_scale", "clean_similarity", "f32_decimal",
           "MirrorFrame"]


def as_matrix4(transform) -> np.ndarray:
    """The 4x4 float64 matrix of a Mitsuba transform (its ``.matrix``), an
    array, or ``None`` (the identity); a copy.

    >>> as_matrix4(None)[0].tolist()
    [1.0, 0.0, 0.0, 0.0]
    """
    if transform is None:
        return np.eye(4)
    return np.array(getattr(transform, "matrix", transform), dtype=np.float64).reshape(4, 4)


def check_similarity(T, what: str) -> np.ndarray:
    """``T`` as a float64 4x4 rigid motion with a positive uniform scale, or
    ``ValueError`` naming ``what``."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{what} must be a finite 4x4 matrix")
    M = T[:3, :3]
    det = np.linalg.det(M)
    if not det > 0:
        raise ValueError(f"{what} must be a rigid motion with a positive uniform scale "
                         f"(det = {det:g})")
    s2 = det ** (2.0 / 3.0)
    if not np.allclose(M.T @ M, s2 * np.eye(3), rtol=1e-7, atol=1e-9 * s2):
        raise ValueError(f"{what} must be a rigid motion with a uniform scale")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise ValueError(f"{what} must be affine (last row 0 0 0 1)")
    return T


def local_from(world_from_local) -> np.ndarray:
    """``local_from_world`` of a ``world_from_local`` similarity (``None``:
    the identity), checked by :func:`check_similarity`."""
    if world_from_local is None:
        return np.eye(4)
    return np.linalg.inv(check_similarity(world_from_local, "to_world"))


def transform_points(T, p) -> np.ndarray:
    """Apply the 4x4 affine ``T`` to points ``p`` (..., 3)."""
    p = np.asarray(p, dtype=np.float64)
    return p @ T[:3, :3].T + T[:3, 3]


def transform_directions(T, d) -> np.ndarray:
    """Apply the linear part of ``T`` (4x4 or 3x3) to directions ``d`` (..., 3), normalised."""
    d = np.asarray(d, dtype=np.float64) @ np.asarray(T)[:3, :3].T
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def similarity_scale(T) -> float:
    """The uniform scale of a similarity ``T`` (4x4 or 3x3)."""
    return float(np.cbrt(abs(np.linalg.det(np.asarray(T)[:3, :3]))))


def f32_decimal(x: float) -> float:
    """A float32 value as the shortest decimal that rounds to it (``1.7``
    for float32(1.7)): Mitsuba's ``to_world`` transforms are float32, and scene
    files give short decimals (the plugins' own parameters come as doubles).

    >>> f32_decimal(float(np.float32(1.7)))
    1.7
    """
    x = float(x)
    f = np.float32(x)
    if not np.isfinite(f) or float(f) != x:
        return x
    return float(np.format_float_positional(f, unique=True, trim="-"))


def clean_similarity(M, rtol: float = 1e-5) -> np.ndarray:
    """Snap a float32-rounded rigid-motion-plus-uniform-scale matrix to the
    nearest exact one (polar decomposition), if it is one within ``rtol``."""
    M = np.array([[f32_decimal(v) for v in row] for row in np.asarray(M, dtype=np.float64)])
    U, sv, Vt = np.linalg.svd(M[:3, :3])
    s = float(sv.mean())
    if np.linalg.det(U @ Vt) > 0 and np.all(np.abs(sv / s - 1.0) < rtol):
        M[:3, :3] = s * (U @ Vt)
    return M


class MirrorFrame:
    """World <-> mirror-local maps of a camera model with a
    ``local_from_world`` attribute (rigid + uniform scale); shared by every
    camera model (:class:`raycga.cameras.UnifiedCamera`,
    :class:`raycga.cameras.TracedRig`).  :meth:`_init_frame` derives
    ``world_from_local`` and ``local_scale`` (local units per world unit)."""

    def _init_frame(self):
        self.world_from_local = np.linalg.inv(self.local_from_world)
        self.local_scale = similarity_scale(self.local_from_world)

    def points_to_local(self, p):
        """World points (..., 3) in the local frame."""
        return transform_points(self.local_from_world, p)

    def points_to_world(self, p):
        """Local points (..., 3) in world space."""
        return transform_points(self.world_from_local, p)

    def directions_to_world(self, d):
        """Local directions (..., 3) in world space, normalised."""
        return transform_directions(self.world_from_local, d)

    # the image (models with ``resolution``)
    def in_image(self, px):
        """True where continuous pixel coordinates are inside the image."""
        px = np.asarray(px, dtype=np.float64)
        W, H = self.resolution
        return ((px[..., 0] >= 0) & (px[..., 0] <= W) & (px[..., 1] >= 0) & (px[..., 1] <= H))

    @staticmethod
    def theta_of_direction(u):
        """Angle of (local) directions or points from local ``+z``, degrees
        (NaN for the zero vector)."""
        u = np.asarray(u, dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = u[..., 2] / np.linalg.norm(u, axis=-1)
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))

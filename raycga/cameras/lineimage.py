"""The line-image record: the analytic image of a 3-D segment in a central camera.

One record for circles (the para-catadioptric rig, eq. 16 of the paper) and
conics (every other central rig): the conic, its kind, the circle's centre and
radius where it is one, the arc of directions under which the segment is seen
from the focus and its visible part.  Built by
:meth:`raycga.cameras.UnifiedCamera.line_image`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["LineArc", "LineImage", "runs"]


class LineArc:
    """The arc of directions under which a segment ``p0 -> p1`` is seen from
    the focus, ``g(psi) = cos(psi) e_a + sin(psi) e_b``, ``psi in [0,
    psi_end]``, and the line's points along it.  The base of
    :class:`LineImage`, which provides ``e_a``, ``e_b``, ``p0_local`` and
    ``p1_local``.
    """

    def directions(self, psi):
        """Local unit directions ``g(psi)`` of the arc.

        Parameters
        ----------
        psi : array_like
            Arc parameter(s) in radians (0 at ``p0``, ``psi_end`` at ``p1``).

        Returns
        -------
        ndarray, shape (..., 3)
        """
        psi = np.asarray(psi, dtype=np.float64)[..., None]
        return np.cos(psi) * self.e_a + np.sin(psi) * self.e_b

    def points_local(self, psi):
        """3-D points of the line (local frame) seen along ``g(psi)``.

        Parameters
        ----------
        psi : array_like
            Arc parameter(s), radians.

        Returns
        -------
        ndarray, shape (..., 3)
            Intersection of the ray from the focus along ``g(psi)`` with the
            (infinite) line.
        """
        g = self.directions(psi)
        m = self.p1_local - self.p0_local
        a = self.p0_local
        # a + t m = s g  ->  solve in least squares (exact when coplanar)
        # s = |a x m| / |g x m|
        s = np.linalg.norm(np.cross(a, m)) / np.linalg.norm(np.cross(g, m), axis=-1)
        return s[..., None] * g


@dataclass
class LineImage(LineArc):
    """Analytic image of a 3-D segment in a central camera: a conic (a circle for
    the para-catadioptric rig, eq. 16).

    The segment's points are seen along the arc ``g(psi) = cos(psi) e_a +
    sin(psi) e_b`` (``psi in [0, psi_end]``) of the great circle ``u . n = 0``
    (local frame); ``n`` is the unit normal of the plane through the focus and
    the line, oriented as the moment ``a x (b - a)``.

    Attributes
    ----------
    conic : ndarray, shape (3, 3)
        Symmetric pixel conic ``[u, v, 1] C [u, v, 1]^T = 0`` (Frobenius norm
        1, ``nan`` if degenerate); it also contains the image of the
        great circle's part outside the model's domain (``v_z < -xi``).
    kind : str
        ``'circle'``, ``'ellipse'``, ``'parabola'``, ``'hyperbola'`` or
        ``'degenerate'``.
    cx, cy, r : float
        Centre and radius (pixels) when ``kind == 'circle'``, else ``nan``.
    degenerate, reason
        As for the circle: the plane contains the mirror axis (the image is a
        straight line through the principal point) or the line passes through
        the viewpoint.
    n, e_a, e_b : ndarray, shape (3,)
        The plane's unit normal and the arc's basis (local frame).
    psi_end : float
        Angle (radians) subtended at the focus by the segment.
    p0_local, p1_local : ndarray, shape (3,)
        End points in the local frame.
    visible : list of (float, float)
        ``psi`` intervals of the arc that are seen (visible range, in front of
        the mirror, inside the image).
    polyline : list of ndarray, shape (K, 2)
        The visible arcs sampled in pixels (one array per interval).
    """

    conic: np.ndarray
    kind: str
    cx: float
    cy: float
    r: float
    degenerate: bool
    reason: str
    n: np.ndarray
    e_a: np.ndarray
    e_b: np.ndarray
    psi_end: float
    p0_local: np.ndarray
    p1_local: np.ndarray
    visible: list = field(default_factory=list)
    polyline: list = field(default_factory=list)
    camera: "object | None" = field(default=None, repr=False)

    def pixels(self, psi):
        """Pixel coordinates of the arc at parameter(s) ``psi``.

        Examples
        --------
        >>> from raycga.cameras import UnifiedCamera
        >>> cam = UnifiedCamera.hyper(1.4, 1.0, (400, 400), f=500.0, theta_min=60.0)
        >>> li = cam.line_image([-3.0, 1.0, -0.5], [3.0, 1.2, -0.3])
        >>> px = li.pixels(np.linspace(0.0, li.psi_end, 7))
        >>> h = np.c_[px, np.ones(7)]
        >>> bool(np.max(np.abs(np.einsum('ij,jk,ik->i', h, li.conic, h))) < 1e-12)
        True
        """
        if self.camera is None:
            raise ValueError("LineImage has no camera attached")
        return self.camera.direction_to_pixel(self.directions(psi))


def runs(mask):
    """Half-open index ranges ``[i, j)`` of the True runs of a 1-D mask."""
    mask = np.asarray(mask, dtype=bool)
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist()))

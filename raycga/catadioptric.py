"""Para-catadioptric camera model (orthographic camera + paraboloid mirror).

Conventions
-----------
*Mirror ("local") frame*: the paraboloid's focus is the origin and its axis
is local ``+z``.  The mirror surface is ``x**2 + y**2 = ell**2 + 2 ell z``
(vertex at ``z = -ell/2``), i.e. ``r(theta) = ell / (1 - cos theta)`` about
the focus, ``theta`` measured from ``+z``.  The usable mirror patch is
``theta in [theta_min, theta_max]`` (degrees), as seen from the focus.

*Imaging*: an orthographic camera looks along local ``+z`` at the convex side
of the mirror.  The camera ray through local plane point ``(x, y)`` hits the
mirror at ``p`` and leaves along the unit direction ``u = p / |p|``
(the ray appears to come from the focus).  The plane point and ``u`` are
related by the stereographic projection::

    (x, y) = ell * (u_x, u_y) / (1 - u_z)
    u      = (2 ell x, 2 ell y, x**2 + y**2 - ell**2) / (x**2 + y**2 + ell**2)

*Pixels*: continuous pixel coordinates ``(u, v) = A @ [x, y, 1]`` with a
2x3 similarity ``A``; pixel ``(0, 0)`` is the top-left corner of the
top-left pixel, so pixel centres are at ``i + 0.5``.  ``u`` is the column,
``v`` the row.  ``to_local`` (4x4, rigid + uniform scale) maps scene (world)
points to the local frame.

*Line images* (eq. 16 of the paper with e1 -> z, e2 -> x, e3 -> y): a line
through ``a`` with direction ``m`` (local) has moment ``M = a x m``; its image
is the circle with centre ``-ell (M_x, M_y) / M_z`` and radius
``ell |M| / |M_z|`` (local plane units).  This follows from the fact that the
directions ``u`` of the points of the line span the plane ``u . M = 0`` and
substituting the inverse stereographic map.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "ParaCatadioptricCamera",
    "LineImage",
    "stereo_to_direction",
    "direction_to_stereo",
]


# ----------------------------------------------------------------------------
# Elementary maps
# ----------------------------------------------------------------------------

def stereo_to_direction(xy, ell):
    """Inverse stereographic map: local plane point -> unit direction.

    Parameters
    ----------
    xy : array_like, shape (..., 2)
        Local image-plane coordinates ``(x, y)``.
    ell : float
        Semi-latus rectum of the paraboloid.

    Returns
    -------
    u : ndarray, shape (..., 3)
        Unit direction from the focus through the mirror point.

    Examples
    --------
    >>> stereo_to_direction([0.0, 0.0], 1.0)      # the vertex looks down
    array([ 0.,  0., -1.])
    >>> stereo_to_direction([1.0, 0.0], 1.0)      # theta = 90 deg
    array([1., 0., 0.])
    """
    xy = np.asarray(xy, dtype=np.float64)
    x, y = xy[..., 0], xy[..., 1]
    q = x * x + y * y
    den = q + ell * ell
    return np.stack([2 * ell * x, 2 * ell * y, q - ell * ell], axis=-1) / den[..., None]


def direction_to_stereo(u, ell):
    """Stereographic map: unit direction -> local plane point.

    Parameters
    ----------
    u : array_like, shape (..., 3)
        Directions (need not be normalised).
    ell : float
        Semi-latus rectum.

    Returns
    -------
    xy : ndarray, shape (..., 2)
        ``ell * (u_x, u_y) / (1 - u_z)`` for the normalised ``u``.

    Examples
    --------
    >>> direction_to_stereo([0.0, 1.0, 0.0], 2.0)
    array([0., 2.])
    """
    u = np.asarray(u, dtype=np.float64)
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return ell * u[..., :2] / (1.0 - u[..., 2:3])


# ----------------------------------------------------------------------------
# Line image
# ----------------------------------------------------------------------------

class LineArc:
    """The arc of directions under which a segment ``p0 -> p1`` is seen from
    the focus, ``g(psi) = cos(psi) e_a + sin(psi) e_b``, ``psi in [0,
    psi_end]``, and the line's points along it.  Shared by the circle record
    :class:`LineImage` and the conic record
    :class:`raycga.omnidir.ConicLineImage`, which provide ``e_a``, ``e_b``,
    ``p0_local`` and ``p1_local``.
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
    """Analytic image of a 3-D segment in a para-catadioptric camera.

    The line's points are seen along the directions of the great circle
    ``u . n = 0`` (``n = M / |M|``, local).  The segment ``p0 -> p1`` covers
    the arc ``g(psi) = cos(psi) e_a + sin(psi) e_b`` for ``psi in
    [0, psi_end]`` with ``e_a = a/|a|`` (``a = p0`` local) and ``e_b`` in the
    plane, towards ``p1``.

    Attributes
    ----------
    cx, cy, r : float
        Circle in continuous pixel coordinates (``nan`` if degenerate).
    degenerate : bool
        True when ``|M_z|`` is (nearly) zero: the image is a straight line
        through the image of the axis, or the line passes through the focus.
    reason : str
        Why the line is degenerate (empty otherwise).
    centre_local, r_local : ndarray, float
        Same circle in local plane units.
    n, e_a, e_b : ndarray, shape (3,)
        Unit normal of the line's plane through the focus and the arc basis
        (local frame).
    psi_end : float
        Angle (radians) subtended at the focus by the segment.
    p0_local, p1_local : ndarray, shape (3,)
        End points in the local frame.
    visible : list of (float, float)
        ``psi`` intervals of the arc that are visible (mirror range, in front
        of the mirror, inside the image).
    polyline : list of ndarray, shape (K, 2)
        The visible arcs sampled in pixels (one array per interval).
    """

    cx: float
    cy: float
    r: float
    degenerate: bool
    reason: str
    centre_local: np.ndarray
    r_local: float
    n: np.ndarray
    e_a: np.ndarray
    e_b: np.ndarray
    psi_end: float
    p0_local: np.ndarray
    p1_local: np.ndarray
    visible: list = field(default_factory=list)
    polyline: list = field(default_factory=list)
    camera: "ParaCatadioptricCamera | None" = field(default=None, repr=False)

    def pixels(self, psi):
        """Pixel coordinates of the arc at parameter(s) ``psi``.

        Examples
        --------
        >>> cam = ParaCatadioptricCamera.centered(1.0, 20.0, 160.0, (201, 201))
        >>> li = cam.line_image([-3, 1.0, 0.5], [3, 1.0, 0.5])
        >>> px = li.pixels(np.linspace(0, li.psi_end, 5))
        >>> bool(np.allclose(np.hypot(px[:, 0] - li.cx, px[:, 1] - li.cy), li.r))
        True
        """
        if self.camera is None:
            raise ValueError("LineImage has no camera attached")
        return self.camera.local_to_pixel(direction_to_stereo(self.directions(psi), self.camera.ell))


# ----------------------------------------------------------------------------
# Camera
# ----------------------------------------------------------------------------

class MirrorFrame:
    """World <-> mirror-local maps of a camera model with ``to_local`` (world ->
    local, rigid + uniform scale) and ``to_world`` (its inverse) attributes;
    shared by every camera model (:class:`ParaCatadioptricCamera`,
    :class:`raycga.omnidir.UnifiedCamera`, :class:`raycga.reference.TracedRig`)."""

    def world_to_local(self, pts):
        """Apply ``to_local`` to points, shape (..., 3)."""
        pts = np.asarray(pts, dtype=np.float64)
        return pts @ self.to_local[:3, :3].T + self.to_local[:3, 3]

    def local_to_world(self, pts):
        """Apply ``to_world`` to points, shape (..., 3)."""
        pts = np.asarray(pts, dtype=np.float64)
        return pts @ self.to_world[:3, :3].T + self.to_world[:3, 3]

    def local_dir_to_world(self, d):
        """Rotate local directions to world and normalise."""
        d = np.asarray(d, dtype=np.float64) @ self.to_world[:3, :3].T
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def _init_frame(self):
        """Sets ``to_world`` (the inverse of ``to_local``) and the local units
        per world unit, ``_local_scale``, from ``to_local``."""
        self.to_world = np.linalg.inv(self.to_local)
        self._local_scale = float(np.cbrt(abs(np.linalg.det(self.to_local[:3, :3]))))

    # the image and the mirror patch (models with ``resolution``, ``theta_min``
    # and ``theta_max``)
    def pixel_centers(self):
        """Pixel centres, shape (H, W, 2), as ``(u, v)`` = ``(col+0.5, row+0.5)``."""
        W, H = self.resolution
        uu, vv = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
        return np.stack([uu, vv], axis=-1)

    def in_image(self, px):
        """True where continuous pixel coordinates are inside the image."""
        px = np.asarray(px, dtype=np.float64)
        W, H = self.resolution
        return ((px[..., 0] >= 0) & (px[..., 0] <= W) & (px[..., 1] >= 0) & (px[..., 1] <= H))

    def theta_of_direction(self, u):
        """Angle of (local) directions or points from local ``+z``, degrees
        (NaN for the zero vector)."""
        u = np.asarray(u, dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = u[..., 2] / np.linalg.norm(u, axis=-1)
        return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))

    def in_mirror_direction(self, u):
        """True where the direction's theta is inside the mirror patch."""
        t = self.theta_of_direction(u)
        return (t >= self.theta_min) & (t <= self.theta_max)


@dataclass
class ParaCatadioptricCamera(MirrorFrame):
    """Orthographic camera looking at a paraboloid mirror (para-catadioptric).

    Parameters
    ----------
    ell : float
        Semi-latus rectum of the mirror (local units).
    theta_min, theta_max : float
        Mirror patch in degrees, angle from local ``+z`` of the direction
        from the focus.  ``theta`` close to 180 is the vertex (image centre).
    to_local : ndarray, shape (4, 4)
        World -> local transform (rigid + uniform scale); inverse of the
        mirror's ``to_world``.
    A : ndarray, shape (2, 3)
        Similarity from local plane ``(x, y, 1)`` to continuous pixels.
    resolution : (int, int)
        Image size ``(W, H)``.

    Examples
    --------
    >>> cam = ParaCatadioptricCamera.centered(ell=1.0, theta_min=30.0,
    ...                                       theta_max=170.0, resolution=(256, 256))
    >>> t = np.radians(20.0)        # second point: theta = 20 deg < theta_min
    >>> px, vis = cam.project([[3.0, 0.0, 0.0], [3 * np.sin(t), 0.0, 3 * np.cos(t)]])
    >>> px[0]                       # theta = 90 deg -> radius ell from the centre
    array([162.29..., 128.   ...])
    >>> vis
    array([ True, False])
    """

    ell: float
    theta_min: float
    theta_max: float
    to_local: np.ndarray = field(default_factory=lambda: np.eye(4))
    A: np.ndarray = field(default_factory=lambda: np.array([[1.0, 0, 0], [0, 1.0, 0]]))
    resolution: tuple = (512, 512)

    def __post_init__(self):
        self.to_local = np.asarray(self.to_local, dtype=np.float64).reshape(4, 4)
        self.A = np.asarray(self.A, dtype=np.float64).reshape(2, 3)
        self.resolution = (int(self.resolution[0]), int(self.resolution[1]))
        self.ell = float(self.ell)
        self.theta_min = float(self.theta_min)
        self.theta_max = float(self.theta_max)
        L = self.A[:, :2]
        s2 = abs(np.linalg.det(L))
        if s2 <= 0:
            raise ValueError("A is singular")
        s = np.sqrt(s2)
        if not np.allclose(L.T @ L, s2 * np.eye(2), rtol=1e-9, atol=1e-12 * s2):
            raise ValueError("A must be a similarity (uniform scale, rotation/flip)")
        self._scale = s
        self._Ainv = np.linalg.inv(np.vstack([self.A, [0.0, 0.0, 1.0]]))
        self._init_frame()

    # ------------------------------------------------------------------ builders
    @classmethod
    def centered(cls, ell, theta_min, theta_max, resolution, to_local=None,
                 margin_px=0.0, flip_v=False):
        """Camera whose mirror rim (``theta_min``) fits the image.

        The focus axis maps to the image centre; the scale is chosen so that
        the outer rim ``rho = ell * cot(theta_min / 2)`` touches the shorter
        image side (minus ``margin_px``).  ``flip_v=True`` makes the row
        ``v`` increase with local ``-y`` (a mirrored image).

        Returns
        -------
        ParaCatadioptricCamera

        Examples
        --------
        >>> cam = ParaCatadioptricCamera.centered(2.0, 90.0, 180.0, (100, 80))
        >>> cam.A
        array([[20.,  0., 50.],
               [ 0., 20., 40.]])
        """
        W, H = int(resolution[0]), int(resolution[1])
        rho = ell / np.tan(np.radians(theta_min) / 2.0)
        s = (min(W, H) / 2.0 - margin_px) / rho
        sy = -s if flip_v else s
        A = np.array([[s, 0.0, W / 2.0], [0.0, sy, H / 2.0]])
        return cls(ell, theta_min, theta_max,
                   np.eye(4) if to_local is None else to_local, A, (W, H))

    # ------------------------------------------------------------------ basic maps
    @property
    def scale_px(self):
        """Pixels per local plane unit (uniform scale of ``A``)."""
        return self._scale

    def local_to_pixel(self, xy):
        """Local plane ``(x, y)`` -> continuous pixel ``(u, v)``."""
        xy = np.asarray(xy, dtype=np.float64)
        return xy @ self.A[:, :2].T + self.A[:, 2]

    def pixel_to_local(self, px):
        """Continuous pixel ``(u, v)`` -> local plane ``(x, y)``."""
        px = np.asarray(px, dtype=np.float64)
        return px @ self._Ainv[:2, :2].T + self._Ainv[:2, 2]

    def rim_radii_px(self):
        """Image radii (pixels) of the mirror boundary ``(rho(theta_max), rho(theta_min))``.

        Examples
        --------
        >>> cam = ParaCatadioptricCamera.centered(1.0, 90.0, 180.0, (64, 64))
        >>> np.round(cam.rim_radii_px(), 9)
        array([ 0., 32.])
        """
        def rho(t):
            t = np.radians(t)
            return 0.0 if t >= np.pi else self.ell / np.tan(t / 2.0)
        return (float(rho(self.theta_max) * self.scale_px),
                float(rho(self.theta_min) * self.scale_px))

    def center_px(self):
        """Pixel position of the mirror axis (image of the vertex)."""
        return self.A[:, 2].copy()

    def scale_at_pixel(self, px):
        """Pixels per radian of direction at pixel(s) ``px`` (conformal scale).

        Equals ``scale_px * (x**2 + y**2 + ell**2) / (2 ell)``.
        """
        xy = self.pixel_to_local(px)
        q = np.sum(xy * xy, axis=-1)
        return self.scale_px * (q + self.ell ** 2) / (2.0 * self.ell)

    # ------------------------------------------------------------------ projection
    def project(self, points_world):
        """Project world points to pixels.

        Parameters
        ----------
        points_world : array_like, shape (N, 3) or (3,)

        Returns
        -------
        px : ndarray, shape (N, 2)
            Continuous pixel coordinates (``nan`` for the focus itself).
        visible : ndarray of bool, shape (N,)
            Direction inside ``[theta_min, theta_max]``, point beyond the
            mirror surface (not inside the mirror) and pixel inside the image.

        Examples
        --------
        >>> cam = ParaCatadioptricCamera.centered(1.0, 30.0, 180.0, (100, 100))
        >>> px, vis = cam.project([0.0, 0.0, -3.0])   # straight below -> centre
        >>> px, vis
        (array([[50., 50.]]), array([ True]))
        """
        P = np.atleast_2d(np.asarray(points_world, dtype=np.float64))
        Pl = self.world_to_local(P)
        dist = np.linalg.norm(Pl, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = Pl / dist[:, None]
            xy = direction_to_stereo(u, self.ell)
            mirror_r = self.ell / (1.0 - u[:, 2])
        px = self.local_to_pixel(xy)
        vis = (self.in_mirror_direction(u) & self.in_image(px)
               & (dist > mirror_r) & np.all(np.isfinite(px), axis=-1))
        return px, vis

    def pixel_to_ray(self, px, return_mask=False):
        """Reflected ray for continuous pixel coordinates.

        Parameters
        ----------
        px : array_like, shape (N, 2) or (2,)
        return_mask : bool
            Also return whether the ray is inside the mirror patch.

        Returns
        -------
        origin : ndarray, shape (N, 3)
            Point on the mirror (world).
        direction : ndarray, shape (N, 3)
            Unit reflected direction (world).
        mask : ndarray of bool, shape (N,), optional

        Examples
        --------
        >>> cam = ParaCatadioptricCamera.centered(1.0, 30.0, 180.0, (100, 100))
        >>> o, d = cam.pixel_to_ray([50.0, 50.0])
        >>> o, d                  # the vertex, reflecting straight back down
        (array([[ 0. ,  0. , -0.5]]), array([[ 0.,  0., -1.]]))
        """
        p, u, mask = self.local_rays(np.atleast_2d(np.asarray(px, dtype=np.float64)))
        origin = self.local_to_world(p)
        direction = self.local_dir_to_world(u)
        if return_mask:
            return origin, direction, mask
        return origin, direction

    def local_rays(self, px):
        """``(origin, direction, mask)`` of pixels' reflected rays in the local
        frame: the mirror point above the pixel, the direction from the focus
        (stereographic), and whether it is in the mirror patch."""
        xy = self.pixel_to_local(px)
        u = stereo_to_direction(xy, self.ell)
        q = np.sum(xy * xy, axis=-1)
        p = np.concatenate([xy, ((q - self.ell ** 2) / (2 * self.ell))[..., None]], axis=-1)
        return p, u, self.in_mirror_direction(u)

    # ------------------------------------------------------------------ line images
    def line_image(self, p0, p1, n_samples=None, degenerate_tol=1e-9):
        """Analytic image circle of the segment ``p0 - p1`` (world points).

        Parameters
        ----------
        p0, p1 : array_like, shape (3,)
            Segment end points (world).
        n_samples : int, optional
            Samples of the arc used to find the visible intervals (default:
            about one per half pixel of arc, at least 256).
        degenerate_tol : float
            Relative threshold on ``|M_z| / |M|`` below which the image is
            treated as a straight line (degenerate).

        Returns
        -------
        LineImage

        Examples
        --------
        >>> cam = ParaCatadioptricCamera.centered(1.0, 30.0, 170.0, (301, 301))
        >>> li = cam.line_image([-2.0, 0.5, -1.0], [2.0, 0.5, -1.0])
        >>> round(li.cx, 6), round(li.cy, 6), round(li.r, 6)   # doctest: +NORMALIZE_WHITESPACE
        (150.5, 69.847293, 90.172468)
        >>> len(li.visible), li.degenerate
        (1, False)

        A line in a plane containing the mirror axis is degenerate:

        >>> cam.line_image([1.0, 0.0, -1.0], [1.0, 0.0, 1.0]).reason
        'line plane contains the mirror axis (M_z ~ 0): image is a straight line'
        """
        a = self.world_to_local(np.asarray(p0, dtype=np.float64))
        b = self.world_to_local(np.asarray(p1, dtype=np.float64))
        m = b - a
        M = np.cross(a, m)
        nM = np.linalg.norm(M)
        nan = float("nan")
        scale = max(np.linalg.norm(a), np.linalg.norm(b), 1e-300) * max(np.linalg.norm(m), 1e-300)
        if nM <= 1e-14 * scale:
            return LineImage(nan, nan, nan, True, "line passes through the focus",
                             np.array([nan, nan]), nan, np.full(3, nan), np.full(3, nan),
                             np.full(3, nan), nan, a, b, [], [], self)
        n = M / nM
        e_a = a / np.linalg.norm(a)
        e_b = np.cross(n, e_a)
        psi_end = float(np.arctan2(np.dot(b, e_b), np.dot(b, e_a)))
        if abs(n[2]) <= degenerate_tol:
            return LineImage(nan, nan, nan, True,
                             "line plane contains the mirror axis (M_z ~ 0): image is a straight line",
                             np.array([nan, nan]), nan, n, e_a, e_b, psi_end, a, b, [], [], self)
        c_loc = -self.ell * M[:2] / M[2]
        r_loc = self.ell * nM / abs(M[2])
        c_px = self.local_to_pixel(c_loc)
        r_px = r_loc * self.scale_px
        li = LineImage(float(c_px[0]), float(c_px[1]), float(r_px), False, "",
                       c_loc, float(r_loc), n, e_a, e_b, psi_end, a, b, [], [], self)
        # visible intervals
        if n_samples is None:
            n_samples = int(np.clip(2.0 * r_px * psi_end * 4, 256, 200000))
        psi = np.linspace(0.0, psi_end, n_samples)
        g = li.directions(psi)
        pts = li.points_local(psi)
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = direction_to_stereo(g, self.ell)
            mirror_r = self.ell / (1.0 - g[:, 2])
        px = self.local_to_pixel(xy)
        ok = (self.in_mirror_direction(g) & self.in_image(px)
              & (np.linalg.norm(pts, axis=-1) > mirror_r) & np.all(np.isfinite(px), axis=-1))
        runs = _runs(ok)
        li.visible = [(float(psi[i]), float(psi[j - 1])) for i, j in runs if j - i >= 2]
        li.polyline = [px[i:j] for i, j in runs if j - i >= 2]
        return li


def _runs(mask):
    """Half-open index ranges ``[i, j)`` of the True runs of a 1-D mask."""
    mask = np.asarray(mask, dtype=bool)
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), ends.tolist()))

"""The unified (sphere) camera model of every central catadioptric rig, in the
convention of OpenCV's ``cv2.omnidir`` (Geyer & Daniilidis; Mei & Rives).

The model
---------
A point ``X`` in the *omnidir camera frame* is projected as::

    (xs, ys, zs) = X / |X|                              (onto the unit sphere)
    m            = (xs / (zs + xi), ys / (zs + xi))     (from (0, 0, -xi))
    (u, v, 1)    = K (m, 1),  K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]

with no distortion (``D = 0``).  Only the points with ``zs + xi > 0`` are
in the model's domain.  :class:`UnifiedCamera` holds ``K``, ``xi``, the rotation
``cam_from_local`` from the mirror-local frame to the omnidir camera frame,
``local_from_world`` (world -> mirror-local, rigid + uniform scale, the inverse
of the mirror's ``world_from_local``), the resolution and the visible range of viewing
directions ``theta in [theta_min, theta_max]`` (degrees from local ``+z``).

Pixels are continuous coordinates as everywhere in raycga: ``(0, 0)`` is the
top-left corner of the top-left pixel, pixel centres are at ``i + 0.5``; ``u``
is the column, ``v`` the row.  OpenCV puts pixel centres at integers, so
:func:`raycga.cameras.opencv.to_opencv` writes ``K`` with ``cx - 0.5`` and ``cy - 0.5``.

Mirror-local frame
------------------
As for the ``paraboloid`` shape (see :mod:`raycga.geometry.mirror`): the mirror's
focus ``F1`` is the origin (the single viewpoint), its axis is ``+z`` and the
mirror is the conic of §4 of the paper, ``r(theta) = ell / (1 - alpha cos
theta)`` about ``F1`` (``alpha`` the eccentricity, ``ell`` the semi-latus
rectum), i.e. the quadric ``|p| = ell + alpha p_z``.  The second focus is
``F2 = (0, 0, 2 alpha ell / (1 - alpha**2))``: on the ``+z`` side for the
ellipsoid (``alpha < 1``), on the ``-z`` side for the hyperboloid (``alpha > 1``,
beyond the vertex ``z = -ell / (1 + alpha)`` of the sheet ``1 - alpha cos theta
> 0`` around ``F1``), at infinity for the paraboloid.  The *viewing direction*
``d`` of a pixel is the direction from ``F1`` towards the scene points it sees.

Closed forms of the three central rigs
--------------------------------------
Write ``d`` for a unit viewing direction (local) and ``kappa = |alpha**2 - 1| /
(alpha**2 + 1)``.

*Para-catadioptric* (``alpha = 1``, orthographic camera looking along ``+z``
at the convex side, ``width`` local units across ``W`` pixels, image centre on
the axis): the pixel is ``s ell (d_x, d_y) / (1 - d_z) + c`` with ``s = W /
width`` (the stereographic map).  With ``v =
R_x(pi) d = (d_x, -d_y, -d_z)`` this is ``(gamma v_x / (v_z + 1), -gamma v_y /
(v_z + 1)) + c``: ``xi = 1``, ``gamma = s ell`` and ``K = [[gamma, 0, cx], [0,
-gamma, cy], [0, 0, 1]]``.

*Hyper-catadioptric* (``alpha > 1``, pinhole of focal length ``f`` pixels at
``F2 = (0, 0, -2 alpha ell / (alpha**2 - 1))`` looking along ``+z``, column
``u`` along ``+x``, row ``v`` along ``+y``): the scene direction ``d`` meets the
mirror at ``p = ell d / (1 - alpha d_z)`` (the light travelling to ``F1`` is
reflected towards ``F2``), and the pinhole sees it at ``f (p - F2)_xy / (p -
F2)_z + c``.  With ``c2 = 2 alpha ell / (alpha**2 - 1)``::

    (p - F2)_xy / (p - F2)_z = d_xy / (d_z + c2 (1 - alpha d_z) / ell)
                             = (alpha**2 - 1) d_xy / (2 alpha - (1 + alpha**2) d_z)
                             = kappa d_xy / (xi - d_z),   xi = 2 alpha / (1 + alpha**2).

So ``v = R_x(pi) d`` again, ``xi = 2 alpha / (1 + alpha**2)`` (the standard
``d / sqrt(d**2 + 4 p**2)`` of Geyer & Daniilidis with ``d = c2`` the
distance between the foci and ``4 p = 2 ell`` the latus rectum) and ``gamma = f
kappa = f (alpha**2 - 1) / (alpha**2 + 1)``.  The mirror's directions ``d_z <
1 / alpha`` all lie in the model's domain (``1 / alpha < xi`` for ``alpha > 1``).

*Ellipsoidal* (``0 < alpha < 1``, pinhole at ``F2 = (0, 0, 2 alpha ell / (1 -
alpha**2))`` looking along ``-z`` at the concave inside; camera frame ``x_cam =
+x``, ``y_cam = -y``, ``z_cam = -z``, so ``u`` grows along ``+x`` and ``v`` along
``-y``): light from the scene passes through ``F1`` and meets the mirror on the
far side, at ``p = -ell d / (1 + alpha d_z)`` (the mirror direction is ``-d``),
and is reflected to ``F2``.  In the pinhole's frame ``p - F2 = (-r d_x, r d_y,
r d_z + c2)`` with ``r = ell / (1 + alpha d_z)`` and ``c2 = 2 alpha ell / (1 -
alpha**2)``, so the normalised image point is ``kappa (-d_x, d_y) / (d_z +
xi)`` with the same ``xi``: ``v = R_z(pi) d = (-d_x, -d_y, d_z)``, ``gamma = f
(1 - alpha**2) / (1 + alpha**2)`` and the same ``K``.  The visible viewing
directions are those opposite the mirror patch, ``theta_view = 180 deg -
theta_mirror``, less those whose ray would meet the patch again after passing
``F1`` (the ``catadioptric`` sensor gives them zero weight; none for
``theta_min >= 90``).  (Points inside the ellipsoid between ``F1`` and the
mirror are imaged too, along the same rays, but not by this model.)

:meth:`UnifiedCamera.from_pinhole` does the same for any pinhole intrinsics and
any rotation about the axis (its notes give the general ``R`` and ``K``);
:func:`raycga.cameras.central.camera_from_pinhole` adds the central-rig checks, and
:func:`raycga.rendering.scene.camera` reads the pinhole of a Mitsuba ``perspective``
sensor off its rays for the shape path (a ``hyperboloid`` or ``spheroid``
shape with the sensor at its second focus).  Every closed form here is tested
against an independent numpy ray trace (:class:`raycga.cameras.TracedRig`)
to 1e-9 px, and against the rays of the ``catadioptric`` sensor and of the
shape path in Mitsuba (float32 accuracy).

Handedness
----------
A one-mirror image is a mirror image: ``pixel = s ell (d_x, d_y) / (1 - d_z) +
c`` has the orientation of ``diag(1, 1, -1)`` and no proper rotation ``R``
with ``fx, fy > 0`` reproduces it.  ``cam_from_local`` is therefore a proper
rotation and ``fy = -gamma`` is negative.  ``cv2.omnidir.projectPoints`` takes
``K`` as given, so the negative ``fy`` reproduces the render exactly (a
calibration routine that forces ``fy > 0`` would instead return the camera of the
horizontally flipped image).

Rigs without a single viewpoint (a camera displaced from the focus, a spherical
mirror, a perspective camera with a paraboloid, an orthographic camera with an
ellipsoid or hyperboloid) have no unified model: :func:`raycga.cameras.central.camera_from_sensor_params`
raises :class:`raycga.errors.SceneError` for them.

Line images (§5)
----------------
The points of a 3-D line are seen along the great circle ``d . n = 0`` of the
plane through the viewpoint and the line (its normal ``n`` is taken from the CGA
plane ``F(0) ^ F(p0) ^ F(p1) ^ n``, :mod:`raycga.cga`).  With ``n`` rotated to
the camera frame and ``L = nx x + ny y + nz`` the points ``m = (x, y)`` of the
normalised plane on its image satisfy (substitute ``v = lift (x, y, 1) - xi e_z``
with ``lift**2 (x**2 + y**2 + 1) - 2 lift xi + xi**2 - 1 = 0`` into ``v . n = 0``,
``lift = xi nz / L``)::

    nz**2 xi**2 (x**2 + y**2 + 1) - 2 nz xi**2 L + (xi**2 - 1) L**2 = 0,

the conic ``Omega = xi**2 nz**2 I - xi**2 nz (e3 n^T + n e3^T) + (xi**2 - 1) n
n^T`` of ``(x, y, 1)``, and in pixels ``C = K^-T Omega K^-1``.  For ``xi = 1``
it is (``nz`` times) the circle of centre ``(nx, ny) / nz`` and radius ``1 /
|nz|``, eq. (16).  For ``nz = 0`` (the plane contains the mirror axis) the image
is a straight line through the principal point: degenerate.

Examples
--------
>>> cam = UnifiedCamera.hyper(eccentricity=1.5, semi_latus_rectum=1.0, resolution=(640, 480),
...                           f=800.0, theta_min=60.0)
>>> round(cam.xi, 12), round(cam.gamma, 6)
(0.923076923077, 307.692308)
>>> px, vis = cam.project([2.0, 0.0, -1.0])          # (..., 3) -> (..., 2), like numpy
>>> px.shape, bool(vis), bool(np.allclose(cam.pixel_to_direction(px), [2, 0, -1] / np.sqrt(5)))
((2,), True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import cga
from ..geometry.frames import MirrorFrame, check_similarity, local_from
from ..geometry.imageconics import conic_type
from ..geometry.mirror import ConicMirror, polar_radius
from . import opencv
from .lineimage import LineImage, runs

__all__ = ["UnifiedCamera"]

#: R_x(pi): v = (d_x, -d_y, -d_z), the camera frame of the convex rigs.
_RX_PI = np.diag([1.0, -1.0, -1.0])
#: R_z(pi): v = (-d_x, -d_y, d_z), the camera frame of the ellipsoidal rig.
_RZ_PI = np.diag([-1.0, -1.0, 1.0])


@dataclass
class UnifiedCamera(MirrorFrame):
    """Central catadioptric camera in the unified (sphere) model, cv2.omnidir style.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in raycga's continuous pixel
        coordinates (pixel centres at ``i + 0.5``).
    xi : float
        Mirror parameter ``xi >= 0`` (1: paraboloid, 0: perspective).
    cam_from_local : array_like, shape (3, 3)
        Proper rotation from the mirror-local frame to the omnidir camera frame.
    local_from_world : array_like, shape (4, 4)
        World -> mirror-local (rigid + uniform scale).
    resolution : (int, int)
        ``(W, H)``.
    theta_min, theta_max : float
        Visible viewing directions, degrees from local ``+z``.
    eccentricity, semi_latus_rectum : float, optional
        The mirror (the plugins' parameters: eccentricity ``alpha``,
        semi-latus rectum ``ell`` in local units; the attributes :attr:`alpha`
        and :attr:`ell` are their short names), for the mirror points of
        :meth:`pixel_to_ray` and the occlusion test of :meth:`project`;
        ``None``: no mirror surface (every point in the visible range is seen).
    mirror_side : {+1, -1}
        ``+1`` if the mirror point lies along the viewing direction (convex
        rigs: para-, hyper-catadioptric), ``-1`` if opposite (ellipsoid: the
        light passes through the focus first).
    rig : str
        The rig's name: ``'para'``, ``'hyper'`` or ``'ellipsoidal'`` (the names of the rig
        builders, :mod:`raycga.rendering.rigs`, and of the camera files).

    Examples
    --------
    >>> cam = UnifiedCamera.para(semi_latus_rectum=1.0, width=4.0, resolution=(200, 200),
    ...                         theta_min=30.0)
    >>> cam.K
    array([[ 50.,   0., 100.],
           [  0., -50., 100.],
           [  0.,   0.,   1.]])
    >>> cam.direction_to_pixel([1.0, 0.0, 0.0])      # theta = 90 deg: radius gamma
    array([150., 100.])
    """

    K: np.ndarray
    xi: float
    cam_from_local: np.ndarray = field(default_factory=lambda: _RX_PI.copy())
    local_from_world: np.ndarray = field(default_factory=lambda: np.eye(4))
    resolution: tuple = (512, 512)
    theta_min: float = 0.0
    theta_max: float = 180.0
    eccentricity: float | None = None
    semi_latus_rectum: float | None = None
    mirror_side: int = 1
    rig: str = ""

    def __post_init__(self):
        K = np.asarray(self.K, dtype=np.float64)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)):
            raise ValueError("K must be a finite 3x3 matrix")
        if K[1, 0] != 0 or K[2, 0] != 0 or K[2, 1] != 0 or K[2, 2] != 1:
            raise ValueError("K must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]]")
        if K[0, 0] == 0 or K[1, 1] == 0:
            raise ValueError("K must have non-zero fx and fy")
        self.K = K
        self.xi = float(self.xi)
        if not (math.isfinite(self.xi) and self.xi >= 0):
            raise ValueError(f"xi must be finite and >= 0 (got {self.xi})")
        R = np.asarray(self.cam_from_local, dtype=np.float64)
        if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9) \
                or np.linalg.det(R) < 0:
            raise ValueError("cam_from_local must be a proper rotation (3x3, det +1)")
        self.cam_from_local = R
        self.local_from_world = check_similarity(self.local_from_world, "local_from_world")
        self.resolution = (int(self.resolution[0]), int(self.resolution[1]))
        if min(self.resolution) <= 0:
            raise ValueError("resolution must be positive")
        self.theta_min, self.theta_max = float(self.theta_min), float(self.theta_max)
        if not (0.0 <= self.theta_min < self.theta_max <= 180.0):
            raise ValueError("need 0 <= theta_min < theta_max <= 180 (degrees)")
        if self.mirror_side not in (1, -1):
            raise ValueError("mirror_side must be +1 or -1")
        if (self.eccentricity is None) != (self.semi_latus_rectum is None):
            raise ValueError("give both eccentricity and semi_latus_rectum, or neither")
        if self.eccentricity is not None:
            self.eccentricity = float(self.eccentricity)
            self.semi_latus_rectum = float(self.semi_latus_rectum)
            if not (self.eccentricity >= 0 and self.semi_latus_rectum > 0):
                raise ValueError("need eccentricity >= 0 and semi_latus_rectum > 0")
        self._Kinv = np.linalg.inv(K)
        self._init_frame()

    # ------------------------------------------------------------------ constructors
    @classmethod
    def para(cls, semi_latus_rectum, width, resolution, theta_min=45.0, theta_max=180.0,
             world_from_local=None):
        """Para-catadioptric rig (``xi = 1``): orthographic camera, paraboloid.

        ``semi_latus_rectum`` is the paraboloid's ``ell`` (local units),
        ``width`` the orthographic image width in local units (the
        ``catadioptric`` sensor's ``width``; the rim's diameter ``2 ell
        cot(theta_min / 2)`` makes the mirror fill the image width), the image
        centre lies on the axis; ``gamma = (W / width) ell`` (see the module
        notes).  Column ``u`` grows with local ``+x``, row ``v`` with ``+y``.

        Returns
        -------
        UnifiedCamera
        """
        W, H = int(resolution[0]), int(resolution[1])
        ell = float(semi_latus_rectum)
        if not (ell > 0 and width > 0):
            raise ValueError(f"need semi_latus_rectum > 0 and width > 0 (got {ell}, {width})")
        g = W / float(width) * ell
        K = np.array([[g, 0.0, W / 2.0], [0.0, -g, H / 2.0], [0.0, 0.0, 1.0]])
        return cls(K, 1.0, _RX_PI.copy(), local_from(world_from_local), (W, H), theta_min, theta_max,
                   1.0, ell, 1, "para")

    @classmethod
    def para_from_plane_map(cls, semi_latus_rectum, pixel_from_plane, resolution, theta_min=45.0,
                            theta_max=180.0, local_from_world=None):
        """Para-catadioptric rig whose orthographic camera maps the local plane
        point ``(x, y, 1)`` to the pixel ``A (x, y, 1)`` (``A = pixel_from_plane``
        a 2x3 similarity: uniform scale, rotation, possibly a flip; the
        ``pixel_from_plane`` of ``raycga animate``'s ``camera.json``).

        The pixel map is ``A_L ell (d_x, d_y) / (1 - d_z) + a`` with ``A_L = s
        Q`` (``Q`` orthogonal).  With ``R = [[P, 0], [0, -1]]`` (``det P =
        -1``) and ``K_2 P = s ell Q``: if ``det Q = +1`` (a plain, mirrored,
        image) ``P = diag(1, -1) Q`` and ``K_2 = s ell diag(1, -1)`` (``fy <
        0``); if ``det Q = -1`` (the pixel map already flips) ``P = Q`` and
        ``K_2 = s ell I``.

        Examples
        --------
        >>> A = [[32.0, 0.0, 64.0], [0.0, 32.0, 64.0]]
        >>> cam = UnifiedCamera.para_from_plane_map(1.0, A, (128, 128))
        >>> bool(np.allclose(cam.K, UnifiedCamera.para(1.0, 4.0, (128, 128)).K))
        True
        >>> cam.direction_to_pixel([1.0, 0.0, 0.0])    # the plane point (ell, 0)
        array([96., 64.])
        """
        A = np.asarray(pixel_from_plane, dtype=np.float64).reshape(2, 3)
        L = A[:, :2]
        s2 = abs(np.linalg.det(L))
        s = math.sqrt(s2)
        if not (s2 > 0 and np.allclose(L.T @ L, s2 * np.eye(2), rtol=1e-9, atol=1e-12 * s2)):
            raise ValueError("pixel_from_plane must be a similarity (uniform scale, rotation/flip)")
        ell = float(semi_latus_rectum)
        if not ell > 0:
            raise ValueError(f"need semi_latus_rectum > 0 (got {ell})")
        Q = L / s
        if np.linalg.det(Q) > 0:
            P = np.diag([1.0, -1.0]) @ Q
            K2 = s * ell * np.diag([1.0, -1.0])
        else:
            P = Q.copy()
            K2 = s * ell * np.eye(2)
        R = np.zeros((3, 3))
        R[:2, :2] = P
        R[2, 2] = -1.0
        K = np.eye(3)
        K[:2, :2] = K2
        K[:2, 2] = A[:, 2]
        return cls(K, 1.0, R, np.eye(4) if local_from_world is None else local_from_world,
                   resolution, theta_min, theta_max, 1.0, ell, 1, "para")

    @classmethod
    def _pinhole_K(cls, resolution, f, fov, principal_point):
        f = cls._focal(resolution, f, fov)
        W, H = resolution
        cx, cy = (W / 2.0, H / 2.0) if principal_point is None else map(float, principal_point)
        return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])

    @staticmethod
    def _focal(resolution, f, fov):
        if (f is None) == (fov is None):
            raise ValueError("give exactly one of f (pixels) and fov (degrees)")
        if f is None:
            fov = float(fov)
            if not 0.0 < fov < 180.0:
                raise ValueError(f"fov must be in (0, 180) degrees (got {fov})")
            f = resolution[0] / 2.0 / math.tan(math.radians(fov) / 2.0)
        f = float(f)
        if not (f > 0 and math.isfinite(f)):
            raise ValueError(f"the focal length must be positive (got {f})")
        return f

    @classmethod
    def from_pinhole(cls, eccentricity, semi_latus_rectum, K_pin, R_pin, resolution, theta_min=None,
                     theta_max=180.0, world_from_local=None, atol=1e-9):
        """Pinhole with any intrinsics at the second focus, optical axis on the mirror axis.

        Parameters
        ----------
        eccentricity, semi_latus_rectum : float
            The mirror's eccentricity ``alpha`` (``0 < alpha < 1`` or ``alpha > 1``)
            and semi-latus rectum ``ell`` (local units), as the plugins name them.
        K_pin : array_like (3, 3)
            The pinhole's intrinsics (continuous pixels): pixel ``= K_pin (q_x
            / q_z, q_y / q_z, 1)`` for ``q`` in its camera frame.
        R_pin : array_like (3, 3)
            Proper rotation, mirror-local -> pinhole frame (rows: camera axes);
            its optical axis ``R_pin[2]`` must be ``+z`` or ``-z`` (within
            ``atol``): a tilted pinhole at ``F2`` is central too, but the
            cv2.omnidir model (a camera on the mirror axis) cannot express it.
        resolution, theta_min, theta_max, world_from_local
            As for :meth:`hyper` (``theta_*`` describe the mirror patch).

        Notes
        -----
        With ``sigma = +1`` (hyperboloid: the mirror point ``p = sigma r d``
        lies along the viewing direction ``d``) or ``-1`` (ellipsoid),
        ``R_pin = [[B, 0], [0, sigma_c]]`` and ``z2`` the focus, ``q = R_pin (p -
        F2)`` gives ``q_xy / q_z = k B d_xy / (xi - sigma d_z)`` with ``k = -sigma
        sigma_c (1 - alpha**2) / (1 + alpha**2)`` (the derivation of the
        module notes with ``c = z2 / ell = 2 alpha / (1 - alpha**2)``).  The
        unified frame ``v = R d`` with ``v_z = -sigma d_z`` and ``v_xy = P
        d_xy`` (``det P = -sigma``) gives ``m = P d_xy / (v_z + xi)``, so the
        pixel is ``K_pin (k B P^-1 m, 1)``.  ``k B P^-1`` has determinant ``-sigma
        sigma_c k**2``; choosing ``P = sign(k) diag(1, e) B`` with ``e = -sigma
        sigma_c`` makes it ``|k| diag(1, e)``, and ``K = K_pin diag(|k|, e |k|, 1)``
        stays upper triangular.  The camera must look towards ``F1`` (``sigma_c =
        sigma``); then ``e = -1``: a mirrored image, ``fy`` of the opposite sign
        to the pinhole's.  (A pinhole at an ellipsoid's ``F2`` looking away from
        ``F1``, at the far cap, sees directions with ``d_z + xi < 0``, behind the
        model's projection centre: its inverse would pick the wrong root.)

        Returns
        -------
        UnifiedCamera
        """
        alpha, ell = float(eccentricity), float(semi_latus_rectum)
        if not (alpha > 0 and alpha != 1.0 and ell > 0):
            raise ValueError("a pinhole rig needs 0 < eccentricity != 1 and semi_latus_rectum > 0 "
                             "(eccentricity 1: use the orthographic camera, para(); 0: no single "
                             "viewpoint)")
        K_pin = np.asarray(K_pin, dtype=np.float64)
        R_pin = np.asarray(R_pin, dtype=np.float64)
        if R_pin.shape != (3, 3) or not np.allclose(R_pin @ R_pin.T, np.eye(3), atol=1e-9) \
                or np.linalg.det(R_pin) < 0:
            raise ValueError("R_pin must be a proper rotation")
        if K_pin.shape != (3, 3) or not np.allclose(K_pin[[1, 2, 2], [0, 0, 1]], 0) \
                or K_pin[2, 2] != 1:
            raise ValueError("K_pin must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]]")
        sc = R_pin[2, 2]
        if abs(abs(sc) - 1.0) > atol or np.max(np.abs(R_pin[2, :2])) > atol:
            raise ValueError("the pinhole's optical axis is not the mirror axis: a pinhole at the "
                             "second focus is central, but the cv2.omnidir model (camera on the "
                             "mirror axis) cannot express a tilted one")
        sc = 1.0 if sc > 0 else -1.0
        sigma = 1.0 if alpha > 1.0 else -1.0
        if sigma > 0 and sc < 0:
            raise ValueError("the pinhole at the hyperboloid's second focus looks away from the "
                             "mirror (it must look along +z)")
        if sigma < 0 and sc > 0:
            raise ValueError("the pinhole at the ellipsoid's second focus looks away from the "
                             "focus (+z, at the far cap): the unified model covers the rig looking "
                             "along -z at the mirror around the near vertex only")
        W, H = int(resolution[0]), int(resolution[1])
        if sigma > 0:
            asym = math.degrees(ConicMirror.theta_limit(alpha))
            if theta_min is None:
                theta_min = min(asym + 5.0, 0.5 * (asym + theta_max))
            if theta_min <= asym:
                raise ValueError(f"theta_min {theta_min:g} deg must exceed the hyperboloid's "
                                 f"asymptote angle arccos(1/alpha) = {asym:.6g} deg (the sheet is "
                                 "unbounded there)")
            view = (float(theta_min), float(theta_max))
        else:
            theta_min = 90.0 if theta_min is None else theta_min
            view = (180.0 - float(theta_max), 180.0 - float(theta_min))
        B = R_pin[:2, :2]
        k = -sigma * sc * (1.0 - alpha * alpha) / (1.0 + alpha * alpha)
        e = -sigma * sc
        P = math.copysign(1.0, k) * np.diag([1.0, e]) @ B
        R = np.zeros((3, 3))
        R[:2, :2] = P
        R[2, 2] = -sigma
        K = np.eye(3)
        K[:2, :2] = K_pin[:2, :2] @ np.diag([abs(k), e * abs(k)])
        K[:2, 2] = K_pin[:2, 2]
        return cls(K, 2.0 * alpha / (1.0 + alpha * alpha), R, local_from(world_from_local), (W, H),
                   view[0], view[1], alpha, ell, int(sigma), "hyper" if sigma > 0 else "ellipsoidal")

    @classmethod
    def hyper(cls, eccentricity, semi_latus_rectum, resolution, f=None, *, fov=None,
              principal_point=None, theta_min=None, theta_max=180.0, world_from_local=None):
        """Hyper-catadioptric rig: pinhole at ``F2`` (``-z`` side) looking along ``+z``.

        Parameters
        ----------
        eccentricity : float
            ``alpha > 1`` (the plugins' ``eccentricity``).
        semi_latus_rectum : float
            ``ell`` (local units; the plugins' ``semi_latus_rectum``).
        resolution : (int, int)
        f : float, optional
            Focal length in pixels (or give ``fov``, the full horizontal field
            of view in degrees: ``f = W / 2 / tan(fov / 2)``).
        principal_point : (float, float), optional
            Default: the image centre ``(W/2, H/2)``.
        theta_min, theta_max : float
            Mirror patch (degrees; as seen from ``F1``).  ``theta_min`` must
            exceed the asymptote angle ``arccos(1 / alpha)`` (default: 5 deg
            beyond it).
        world_from_local : array_like (4, 4), optional
            Mirror-local -> world.

        Returns
        -------
        UnifiedCamera
            ``xi = 2 alpha / (1 + alpha**2)``, ``gamma = f (alpha**2 - 1) /
            (alpha**2 + 1)``, ``cam_from_local = R_x(pi)``, ``fy = -gamma``.
        """
        alpha, ell = float(eccentricity), float(semi_latus_rectum)
        if not (alpha > 1.0 and ell > 0):
            raise ValueError(f"a hyperboloid needs eccentricity > 1 and semi_latus_rectum > 0 "
                             f"(got {alpha}, {ell})")
        W, H = int(resolution[0]), int(resolution[1])
        K_pin = cls._pinhole_K((W, H), f, fov, principal_point)
        return cls.from_pinhole(alpha, ell, K_pin, np.eye(3), (W, H), theta_min, theta_max,
                                world_from_local)

    @classmethod
    def ellipsoidal(cls, eccentricity, semi_latus_rectum, resolution, f=None, *, fov=None,
                    principal_point=None, theta_min=90.0, theta_max=180.0, world_from_local=None):
        """Ellipsoidal rig: pinhole at ``F2`` (``+z`` side) looking along ``-z``.

        ``theta_min, theta_max`` describe the *mirror patch* (degrees, as seen
        from ``F1``, like the shape's parameters); the visible viewing
        directions are ``[180 - theta_max, 180 - theta_min]``.  Image column
        ``u`` grows along local ``+x``, row ``v`` along ``-y``.  ``eccentricity``
        is ``0 < alpha < 1``; other parameters as for :meth:`hyper`.

        Returns
        -------
        UnifiedCamera
            ``xi = 2 alpha / (1 + alpha**2)``, ``gamma = f (1 - alpha**2) /
            (1 + alpha**2)``, ``cam_from_local = R_z(pi)``, ``fy = -gamma``,
            ``mirror_side = -1``.

        Examples
        --------
        >>> cam = UnifiedCamera.ellipsoidal(0.6, 1.0, (300, 300), f=400.0)
        >>> cam.theta_min, cam.theta_max, round(cam.xi, 12)
        (0.0, 90.0, 0.882352941176)
        >>> cam.direction_to_pixel([0.0, 0.0, 1.0])      # straight up: principal point
        array([150., 150.])
        """
        alpha, ell = float(eccentricity), float(semi_latus_rectum)
        if not (0.0 < alpha < 1.0 and ell > 0):
            raise ValueError(f"an ellipsoid needs 0 < eccentricity < 1 and semi_latus_rectum > 0 "
                             f"(got {alpha}, {ell})")
        W, H = int(resolution[0]), int(resolution[1])
        K_pin = cls._pinhole_K((W, H), f, fov, principal_point)
        return cls.from_pinhole(alpha, ell, K_pin, np.diag([1.0, -1.0, -1.0]), (W, H),
                                theta_min, theta_max, world_from_local)

    # ------------------------------------------------------------------ properties
    @property
    def alpha(self):
        """The mirror's eccentricity (short name of :attr:`eccentricity`; ``None``: no mirror)."""
        return self.eccentricity

    @property
    def ell(self):
        """The mirror's semi-latus rectum, local units (short name of
        :attr:`semi_latus_rectum`; ``None``: no mirror)."""
        return self.semi_latus_rectum

    @property
    def gamma(self):
        """Generalised focal length ``|fx|`` (pixels)."""
        return float(abs(self.K[0, 0]))

    @property
    def principal_point(self):
        """``(cx, cy)`` in continuous pixel coordinates."""
        return self.K[:2, 2].copy()

    def center_px(self):
        """Pixel of the mirror axis (the principal point)."""
        return self.principal_point

    # ------------------------------------------------------------------ frames
    def in_view_direction(self, u):
        """True for viewing directions inside ``[theta_min, theta_max]``, in
        the model's domain and (convex rigs) on the mirror sheet.

        For the ellipsoid (``mirror_side = -1``) the directions whose ray,
        after passing the focus, would meet the mirror patch again (``theta``
        in the patch, ``[180 - theta_max, 180 - theta_min]``) are excluded, as
        the ``catadioptric`` sensor gives those rays zero weight.
        """
        u = np.asarray(u, dtype=np.float64)
        un = u / np.linalg.norm(u, axis=-1, keepdims=True)
        t = self.theta_of_direction(u)
        ok = (t >= self.theta_min) & (t <= self.theta_max)
        vz = un @ self.cam_from_local[2]
        ok &= vz + self.xi > 0
        if self.alpha is not None:
            ok &= 1.0 - self.mirror_side * self.alpha * un[..., 2] > 0
            if self.mirror_side < 0:
                ok &= ~((t >= 180.0 - self.theta_max) & (t <= 180.0 - self.theta_min))
        return ok

    def view_boundaries(self):
        """Polar angles (degrees, strictly between 0 and 180) where the visible
        range of viewing directions ends: its rims."""
        b = [self.theta_min, self.theta_max]
        if self.alpha is not None and self.mirror_side < 0:
            b += [180.0 - self.theta_max, 180.0 - self.theta_min]
        return sorted({x for x in b if 0.0 < x < 180.0})

    def mirror_distance(self, u):
        """Distance from ``F1`` to the mirror point of viewing direction ``u``
        (``ell / (1 - sigma alpha u_z)``, ``sigma = mirror_side``); ``0`` without a mirror."""
        u = np.asarray(u, dtype=np.float64)
        un = u / np.linalg.norm(u, axis=-1, keepdims=True)
        if self.alpha is None:
            return np.zeros(un.shape[:-1])
        r = polar_radius(self.mirror_side * un[..., 2], 0.0, self.alpha)[0]
        return np.asarray(self.ell * r, dtype=np.float64)

    def mirror_point(self, u):
        """Mirror point (local) of viewing direction(s) ``u``."""
        u = np.asarray(u, dtype=np.float64)
        un = u / np.linalg.norm(u, axis=-1, keepdims=True)
        return (self.mirror_side * np.asarray(self.mirror_distance(un)))[..., None] * un

    def depth_ok(self, u, s, margin=0.0):
        """Whether points at distance ``s`` from ``F1`` along viewing
        direction(s) ``u`` are seen (not hidden by the mirror), with ``margin``.

        Convex rigs: the point must lie beyond the mirror, ``s - margin > r(u)``.
        Ellipsoid: the light passes through ``F1`` to the mirror at ``-u``;
        any point beyond ``F1`` is seen (directions in which the mirror patch
        would block it are outside the visible range, :meth:`in_view_direction`).
        """
        u = np.asarray(u, dtype=np.float64)
        s = np.asarray(s, dtype=np.float64)
        if self.alpha is None or self.mirror_side < 0:
            return np.broadcast_to(s > margin, np.broadcast_shapes(s.shape, u.shape[:-1])).copy()
        un = u / np.linalg.norm(u, axis=-1, keepdims=True)
        return s - margin > self.mirror_distance(un)

    # ------------------------------------------------------------------ the model
    def direction_to_pixel(self, u):
        """Local viewing direction(s) -> continuous pixels (``nan`` outside the domain).

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100))
        >>> cam.direction_to_pixel([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
        array([[50., 75.],
               [50., 50.]])
        """
        u = np.asarray(u, dtype=np.float64)
        v = u @ self.cam_from_local.T
        v = v / np.linalg.norm(v, axis=-1, keepdims=True)
        den = v[..., 2] + self.xi
        with np.errstate(divide="ignore", invalid="ignore"):
            x = np.where(den > 0, v[..., 0] / den, np.nan)
            y = np.where(den > 0, v[..., 1] / den, np.nan)
        K = self.K
        return np.stack([K[0, 0] * x + K[0, 1] * y + K[0, 2], K[1, 1] * y + K[1, 2]], axis=-1)

    def _normalised(self, px):
        px = np.asarray(px, dtype=np.float64)
        Ki = self._Kinv
        x = Ki[0, 0] * px[..., 0] + Ki[0, 1] * px[..., 1] + Ki[0, 2]
        y = Ki[1, 1] * px[..., 1] + Ki[1, 2]
        return x, y

    def _lift(self, rho):
        """The lift onto the sphere, ``lift(rho) = (xi + sqrt(1 + (1 - xi**2) rho)) / (1 + rho)``,
        and ``d lift / d rho``."""
        xi = self.xi
        q = 1.0 + (1.0 - xi * xi) * rho
        with np.errstate(invalid="ignore"):
            s = np.sqrt(np.where(q >= 0, q, np.nan))
        lift = (xi + s) / (1.0 + rho)
        ds = (1.0 - xi * xi) / (2.0 * s)
        dlift = (ds * (1.0 + rho) - (xi + s)) / (1.0 + rho) ** 2
        return lift, dlift

    def pixel_to_direction(self, px):
        """Continuous pixel(s) -> local unit viewing direction(s) (exact inverse).

        ``m = K^-1 (u, v, 1)``; ``v = lift (m_x, m_y, 1) - xi e_z`` with ``lift =
        (xi + sqrt(1 + (1 - xi**2) |m|**2)) / (1 + |m|**2)`` (the root with
        ``v_z + xi = lift > 0``); ``u = R^T v``.  ``nan`` where no direction
        exists (``xi > 1`` only).

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100))
        >>> cam.pixel_to_direction([[50.0, 50.0], [75.0, 50.0]])
        array([[ 0.,  0., -1.],
               [ 1.,  0.,  0.]])
        """
        x, y = self._normalised(px)
        rho = x * x + y * y
        lift, _ = self._lift(rho)
        v = np.stack([lift * x, lift * y, lift - self.xi], axis=-1)
        return v @ self.cam_from_local

    def direction_jacobian(self, px):
        """``d u / d px`` (local, shape ``(..., 3, 2)``) of :meth:`pixel_to_direction`.

        With ``P = (x, y, 1)``: ``d v / d m = lift [e_x e_y] + 2 lift' P (x, y)``,
        times ``K_2^-1`` (upper-left 2x2 of ``K^-1``), rotated by ``R^T``.
        """
        x, y = self._normalised(px)
        rho = x * x + y * y
        lift, dlift = self._lift(rho)
        P = np.stack([x, y, np.ones_like(x)], axis=-1)
        J = 2.0 * dlift[..., None, None] * P[..., :, None] * np.stack([x, y], axis=-1)[..., None, :]
        J[..., 0, 0] += lift
        J[..., 1, 1] += lift
        Jpx = J @ self._Kinv[:2, :2]
        return np.einsum("ji,...jk->...ik", self.cam_from_local, Jpx)

    def solid_angle(self, px):
        """Solid angle per unit pixel area (sr / px**2) at pixel(s) ``px``.

        Closed form: ``|d v/dx x d v/dy| = lift sqrt(4 rho lift'**2 + (lift + 2
        rho lift')**2)`` (``rho = |m|**2``) divided by ``|det K_2|``; for ``xi = 1``
        this is ``(2 / (gamma (1 + rho)))**2``, the inverse square of the
        conformal scale ``gamma (1 + rho) / 2`` of the para-catadioptric rig (stereographic).

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100))
        >>> float(cam.solid_angle([50.0, 50.0]))      # (2 / gamma)**2 at the centre
        0.0064
        """
        x, y = self._normalised(px)
        rho = x * x + y * y
        lift, dlift = self._lift(rho)
        a = np.abs(lift) * np.sqrt(4.0 * rho * dlift ** 2 + (lift + 2.0 * rho * dlift) ** 2)
        return a / abs(self.K[0, 0] * self.K[1, 1])

    def scale_at_pixel(self, px):
        """Smallest pixels-per-radian at pixel(s) ``px``: ``1 / sigma_max(d u / d px)``.

        Equals the conformal scale of the para-catadioptric camera for ``xi = 1``.
        """
        J = self.direction_jacobian(px)
        JtJ = np.swapaxes(J, -1, -2) @ J
        a, b, c = JtJ[..., 0, 0], JtJ[..., 0, 1], JtJ[..., 1, 1]
        smax2 = 0.5 * (a + c) + np.sqrt(0.25 * (a - c) ** 2 + b * b)
        return 1.0 / np.sqrt(smax2)

    def pixel_derivative(self, u, du):
        """Pixel velocity of a direction moving with (local) velocity ``du``
        at the unit direction ``u``: ``K_2 d m``, ``d m = (dv_xy (v_z + xi) -
        v_xy dv_z) / (v_z + xi)**2``."""
        u = np.asarray(u, dtype=np.float64)
        du = np.asarray(du, dtype=np.float64)
        v = u @ self.cam_from_local.T
        dv = du @ self.cam_from_local.T
        den = v[..., 2] + self.xi
        dm = (dv[..., :2] * den[..., None] - v[..., :2] * dv[..., 2:3]) / (den ** 2)[..., None]
        return dm @ self.K[:2, :2].T

    # ------------------------------------------------------------------ projection
    def project(self, points_world):
        """Project world points to continuous pixels; broadcasts like numpy.

        Parameters
        ----------
        points_world : array_like, shape (..., 3)

        Returns
        -------
        px : ndarray, shape (..., 2)
            Continuous pixels (``nan`` outside the model's domain).
        visible : ndarray of bool, shape (...)
            In the visible range, not hidden by the mirror, inside the image.

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100), theta_min=30.0)
        >>> cam.project([[0.0, 0.0, -3.0], [0.0, 0.0, -0.2]])   # the second is inside the mirror
        (array([[50., 50.],
               [50., 50.]]), array([ True, False]))
        >>> px, vis = cam.project(np.zeros((2, 5, 3)) + [1.0, 0.0, -3.0])
        >>> px.shape, vis.shape, cam.project([1.0, 0.0, -3.0])[0].shape
        ((2, 5, 2), (2, 5), (2,))
        """
        P = np.asarray(points_world, dtype=np.float64)
        if P.ndim == 0 or P.shape[-1] != 3:
            raise ValueError(f"points_world must have shape (..., 3) (got {P.shape})")
        Pl = self.points_to_local(P)
        dist = np.linalg.norm(Pl, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = Pl / dist[..., None]
        px = self.direction_to_pixel(u)
        fin = np.all(np.isfinite(px), axis=-1)
        with np.errstate(invalid="ignore"):
            vis = fin & self.in_view_direction(u) & self.in_image(px) & self.depth_ok(u, dist)
        return px, vis

    def pixel_to_ray(self, px, return_mask=False):
        """Viewing ray of continuous pixel(s) ``(..., 2)``: origin on the mirror
        (world) and unit direction (world), each ``(..., 3)``; ``mask``
        (optional, ``(...)``): direction in the visible range.

        Without a mirror (``alpha is None``) the origin is the viewpoint.

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100))
        >>> o, d, m = cam.pixel_to_ray([75.0, 50.0], return_mask=True)   # theta = 90 deg
        >>> o, d, bool(m)
        (array([1., 0., 0.]), array([1., 0., 0.]), True)
        """
        px = np.asarray(px, dtype=np.float64)
        if px.ndim == 0 or px.shape[-1] != 2:
            raise ValueError(f"px must have shape (..., 2) (got {px.shape})")
        o, d, mask = self.local_rays(px)
        out = (self.points_to_world(o), self.directions_to_world(d))
        return out + (mask,) if return_mask else out

    def local_rays(self, px):
        """``(origin, direction, mask)`` of pixels' viewing rays in the local frame."""
        px = np.asarray(px, dtype=np.float64)
        u = self.pixel_to_direction(px)
        fin = np.all(np.isfinite(u), axis=-1)
        u = np.where(fin[..., None], u, np.array([0.0, 0.0, 1.0]))
        if self.alpha is None:
            o = np.zeros_like(u)
        else:
            o = self.mirror_point(u)
        return o, u, fin & self.in_view_direction(u)

    # ------------------------------------------------------------------ line images
    def line_normal(self, p0, p1):
        """Unit normal (local) of the plane through ``F1`` and the line
        ``p0 p1`` (world), from the CGA plane ``F(0) ^ F(a) ^ F(b) ^ n`` and
        oriented as the moment ``a x (b - a)``; ``None`` if the line passes
        through the viewpoint.

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100))
        >>> cam.line_normal([1.0, 0.0, -1.0], [1.0, 1.0, -1.0])
        array([0.70710678, 0.        , 0.70710678])
        """
        a = self.points_to_local(np.asarray(p0, dtype=np.float64))
        b = self.points_to_local(np.asarray(p1, dtype=np.float64))
        sc = max(np.linalg.norm(a), np.linalg.norm(b), 1e-300)
        an, bn = a / sc, b / sc
        m, _ = cga.plane_normal(cga.plane(cga.up(np.zeros(3)), cga.up(an), cga.up(bn)))
        m = -np.asarray(m, dtype=np.float64)          # the CGA plane's normal is -(a x b)
        nm = float(np.linalg.norm(m))
        if nm <= 1e-13 * max(np.linalg.norm(an) * np.linalg.norm(bn - an), 1e-300):
            return None
        return m / nm + 0.0

    def conic_from_normal(self, n_local):
        """Pixel conic (3x3, Frobenius norm 1) of the great circle ``u . n = 0``.

        ``Omega = xi**2 nz**2 I - xi**2 nz (e3 n^T + n e3^T) + (xi**2 - 1) n n^T``
        (camera-frame ``n``; module notes), ``C = K^-T Omega K^-1``.
        """
        n = self.cam_from_local @ np.asarray(n_local, dtype=np.float64)
        n = n / np.linalg.norm(n)
        xi2 = self.xi * self.xi
        nz = n[2]
        e3 = np.array([0.0, 0.0, 1.0])
        Om = xi2 * nz * nz * np.eye(3) - xi2 * nz * (np.outer(e3, n) + np.outer(n, e3)) \
            + (xi2 - 1.0) * np.outer(n, n)
        C = self._Kinv.T @ Om @ self._Kinv
        C = 0.5 * (C + C.T)
        return C / np.linalg.norm(C)

    def line_conic(self, p0, p1):
        """Pixel-space conic (3x3 symmetric, up to scale) of the image of the
        line through world points ``p0``, ``p1``.

        Examples
        --------
        >>> cam = UnifiedCamera.ellipsoidal(0.5, 1.0, (200, 200), f=300.0)
        >>> C = cam.line_conic([-2.0, 1.0, 2.0], [2.0, 1.5, 2.5])
        >>> px, _ = cam.project([[0.0, 1.25, 2.25]])
        >>> h = np.r_[px[0], 1.0]
        >>> bool(abs(h @ C @ h) < 1e-12)
        True
        """
        n = self.line_normal(p0, p1)
        if n is None:
            raise ValueError("the line passes through the viewpoint: its image is a point")
        return self.conic_from_normal(n)

    def line_image(self, p0, p1, n_samples=None, degenerate_tol=1e-9):
        """Analytic image conic and visible arc of the segment ``p0 - p1`` (world).

        Parameters
        ----------
        p0, p1 : array_like, shape (3,)
        n_samples : int, optional
            Samples of the arc used to find the visible intervals (default:
            about 8 per pixel of arc, at least 256).
        degenerate_tol : float
            Threshold on ``|n_z|`` (``n``: the unit moment ``M / |M|`` of the line)
            below which the image is a straight line (``M_z ~ 0``).

        Returns
        -------
        LineImage

        Examples
        --------
        >>> cam = UnifiedCamera.hyper(2.0, 1.0, (301, 301), f=350.0, theta_min=70.0)
        >>> li = cam.line_image([-2.0, 0.5, -1.0], [2.0, 0.5, -1.0])
        >>> li.kind, len(li.visible), li.degenerate
        ('hyperbola', 1, False)
        >>> cam.line_image([1.0, 0.0, -1.0], [1.0, 0.0, 1.0]).reason
        'line plane contains the mirror axis (M_z ~ 0): image is a straight line'
        """
        a = self.points_to_local(np.asarray(p0, dtype=np.float64))
        b = self.points_to_local(np.asarray(p1, dtype=np.float64))
        nan = float("nan")
        n = self.line_normal(p0, p1)
        if n is None:
            return LineImage(np.full((3, 3), nan), "degenerate", nan, nan, nan, True,
                                  "line passes through the focus", np.full(3, nan),
                                  np.full(3, nan), np.full(3, nan), nan, a, b, [], [], self)
        e_a = a / np.linalg.norm(a)
        e_b = np.cross(n, e_a)
        psi_end = float(np.arctan2(np.dot(b, e_b), np.dot(b, e_a)))
        if abs(n[2]) <= degenerate_tol:
            return LineImage(np.full((3, 3), nan), "degenerate", nan, nan, nan, True,
                                  "line plane contains the mirror axis (M_z ~ 0): image is a "
                                  "straight line", n, e_a, e_b, psi_end, a, b, [], [], self)
        C = self.conic_from_normal(n)
        kind = conic_type(C)
        cx = cy = r = nan
        if kind == "circle":
            A = C[0, 0]
            cx, cy = -C[0, 2] / A, -C[1, 2] / A
            r = float(np.sqrt(max(cx * cx + cy * cy - C[2, 2] / A, 0.0)))
        li = LineImage(C, kind, float(cx), float(cy), r, False, "", n, e_a, e_b, psi_end,
                            a, b, [], [], self)
        if n_samples is None:
            # about 8 samples per pixel of the arc's part inside the image
            pc = li.pixels(np.linspace(0.0, psi_end, 513))
            inside = self.in_image(pc)
            seg = np.hypot(*np.diff(pc, axis=0).T)
            length = float(np.nansum(np.where(inside[1:] | inside[:-1], seg, 0.0)))
            n_samples = int(np.clip(8.0 * length * 513 / max(np.count_nonzero(inside), 1)
                                    if length > 0 else 256, 256, 200000))
        psi = np.linspace(0.0, psi_end, n_samples)
        g = li.directions(psi)
        pts = li.points_local(psi)
        px = self.direction_to_pixel(g)
        with np.errstate(invalid="ignore"):
            ok = (self.in_view_direction(g) & self.in_image(px)
                  & self.depth_ok(g, np.linalg.norm(pts, axis=-1))
                  & np.all(np.isfinite(px), axis=-1))
        rr = runs(ok)
        li.visible = [(float(psi[i]), float(psi[j - 1])) for i, j in rr if j - i >= 2]
        li.polyline = [px[i:j] for i, j in rr if j - i >= 2]
        return li

    def small_circle_image(self, n_local, d):
        """Image of the small circle ``u . n = d`` of viewing directions, for
        ``xi = 1`` (stereographic: circles map to circles) and a similarity
        ``K``: ``(cx, cy, r)`` in pixels, else ``None``.

        In the camera frame (``n_c = R n``) the projection from ``(0, 0, -1)``
        gives ``(d + n_cz) |m|^2 - 2 m . n_cxy + (d - n_cz) = 0``: centre ``m0 =
        n_cxy / (d + n_cz)``, radius^2 ``|m0|^2 - (d - n_cz) / (d + n_cz)``; for
        ``d = 0`` eq. (16).

        Examples
        --------
        >>> cam = UnifiedCamera.para(1.0, 4.0, (100, 100))
        >>> cam.small_circle_image([0.0, 0.0, 1.0], 0.0)   # the horizon: radius gamma
        (50.0, 50.0, 25.0)
        """
        K2 = self.K[:2, :2]
        if self.xi != 1.0 or K2[0, 1] != 0.0 or abs(abs(K2[0, 0]) - abs(K2[1, 1])) > 1e-12 * abs(K2[0, 0]):
            return None
        n = self.cam_from_local @ np.asarray(n_local, dtype=np.float64)
        den = float(d) + n[2]
        if den == 0.0:
            return None
        m0 = n[:2] / den
        r2 = float(m0 @ m0 - (float(d) - n[2]) / den)
        if not r2 >= 0.0:
            return None
        c = K2 @ m0 + self.K[:2, 2]
        return float(c[0]), float(c[1]), abs(float(K2[0, 0])) * math.sqrt(r2)

    # ------------------------------------------------------------------ OpenCV
    def to_opencv(self) -> dict:
        """The model in ``cv2.omnidir``'s convention (:func:`raycga.cameras.opencv.to_opencv`)."""
        return opencv.to_opencv(self)

    def write_sidecar(self, path):
        """Write :meth:`to_opencv` as JSON to ``path``, atomically."""
        return opencv.write_sidecar(self, path)

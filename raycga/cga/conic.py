"""The conic transform C_alpha of §4 and the ray-conic reference of §4.2-§4.3.

The conic transform (§4, from Lasenby [16])::

    C_alpha(X) = beta [X + (alpha/2) (X . e1) ^ nbar]

is, apart from the scale ``beta``, the *linear* map ``K_alpha`` of the 5-d
vector space R^{4,1} with

    K_alpha(e1) = e1 + (alpha/2) nbar,   K_alpha(e2, e3, e, ebar) = (e2, e3, e, ebar)

(``X . e1`` is a scalar, so ``(X . e1) ^ nbar = (X . e1) nbar``).  This is
the one place the conic transform lives: :func:`conic_matrix` is its 5x5
matrix and :func:`conic_transform` applies it to vectors and, as an
outermorphism (``C(X ^ Y) = C(X) ^ C(Y)``, §4.1), to blades of any grade.
``beta`` is a homogeneous scale: for points it is fixed by the normalisation
``C . n = -1`` (:func:`raycga.cga.conformal.normalise_point`, which
:func:`raycga.cga.conformal.down` applies anyway); for blades it does not
change the object.  ``K_alpha`` fixes ``n`` and ``nbar`` (§4.1), has
determinant 1, and its inverse is ``K_{-alpha}``.

On points (``lambda = 1``)::

    F^{-1}(C_alpha(F(x))) = x / (1 - alpha x . e1)      inverse  y / (1 + alpha y . e1)

so the unit sphere maps onto the quadric ``|y| - alpha y . e1 = 1`` whose
cross-section is the conic of eccentricity ``alpha`` with a focus at the
origin (§4 list), and a conic placed by a versor ``V`` (rotor times
dilation) is ``{V C_alpha(X) ~V : X on the unit sphere}``.

Axis convention: the paper's frame and raycga's local frame
-----------------------------------------------------------
The paper puts the mirror axis along ``e1``: the conic transform of §4 acts
through ``X . e1``, the §4 list rotates the conic "about ``e1``" (the
paraboloid ``2 x . e1 = (x . e2)^2 + (x . e3)^2 - 1``), §4.1's
``F^{-1}(C_alpha(F(a_i e_i))) = a_i / (1 - alpha a_i) e_i`` and §5's
para-catadioptric camera (orthographic along ``e1``, image point
``x e2 + y e3``, eqs. 13-16) all use it.  The rest of raycga (the plugins,
:mod:`raycga.geometry`) puts the axis along local ``+z``.  The one
conversion is the rotation (a cyclic permutation, determinant +1)
:data:`PAPER_FROM_LOCAL`::

    paper (e1, e2, e3) = local (z, x, y)      y_paper = PAPER_FROM_LOCAL @ y_local

applied to ``(..., 3)`` arrays by :func:`paper_from_local` and, inverse,
:func:`local_from_paper`.  With it the local quadric is
``|p| - alpha p_z = ell`` (polar angle ``theta`` from ``+z``).

* Paper frame (``e1`` axis): the algebra of §4-§4.3, :func:`conic_matrix`,
  :func:`conic_transform`, :func:`conic_point`, :func:`unit_sphere`,
  :func:`conic_ray_hits` (and :mod:`raycga.cga.lineimage`, §5).
* raycga's local frame (``+z`` axis): :func:`intersect_conic`, whose
  ``local_from_world`` and ``theta_range`` mean what the plugins' ``to_world`` and
  ``theta_min``/``theta_max`` mean; it converts with
  :data:`PAPER_FROM_LOCAL` internally.

Examples
--------
>>> import numpy as np
>>> from raycga.cga.conformal import up, down
>>> x = np.array([0.6, 0.8, 0.0])               # on the unit sphere
>>> y = down(conic_transform(up(x), 0.5))
>>> y, round(float(np.linalg.norm(y) - 0.5 * y[0]), 12)   # on |y| - alpha y1 = 1
(array([0.85714286, 1.14285714, 0.        ]), 1.0)
>>> p = local_from_paper(y)                     # the same point, axis along +z
>>> p, round(float(np.linalg.norm(p) - 0.5 * p[2]), 12)   # on |p| - alpha p_z = 1
(array([1.14285714, 0.        , 0.85714286]), 1.0)
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from .algebra import Multivector
from .conformal import (G41, I, n, nbar, up, down, sphere, meet, point_pair_points,
                        normalise_point, line, line_direction, plane_normal)
from .rotors import dilation, rotor_from_matrix

__all__ = [
    "PAPER_FROM_LOCAL", "paper_from_local", "local_from_paper",
    "conic_matrix", "outermorphism_matrix", "conic_transform", "conic_transform_inverse",
    "conic_point", "conic_point_inverse", "unit_sphere", "ray_line",
    "ConicHits", "conic_ray_hits", "intersect_conic",
]


#: Rotation from raycga's local frame (mirror axis ``+z``) to the paper's
#: frame (axis ``e1``, §4): ``y_paper = PAPER_FROM_LOCAL @ y_local``, i.e.
#: paper ``(e1, e2, e3)`` = local ``(z, x, y)``.  Read-only.
PAPER_FROM_LOCAL = np.array([[0.0, 0.0, 1.0],
                             [1.0, 0.0, 0.0],
                             [0.0, 1.0, 0.0]])
PAPER_FROM_LOCAL.setflags(write=False)


def paper_from_local(v) -> np.ndarray:
    """Vectors or points from raycga's local frame (axis ``+z``) to the paper's (axis ``e1``).

    ``(..., 3) -> (..., 3)``: ``(x, y, z) -> (z, x, y)``, i.e.
    ``PAPER_FROM_LOCAL @ v`` (see the module docstring).

    Examples
    --------
    >>> paper_from_local([0.0, 0.0, 1.0])          # the local axis is e1
    array([1., 0., 0.])
    >>> paper_from_local([[1.0, 2.0, 3.0]])
    array([[3., 1., 2.]])
    """
    return np.asarray(v, dtype=float) @ PAPER_FROM_LOCAL.T


def local_from_paper(v) -> np.ndarray:
    """Inverse of :func:`paper_from_local`: ``(e1, e2, e3)`` components to local ``(x, y, z)``.

    Examples
    --------
    >>> local_from_paper([1.0, 0.0, 0.0])          # e1 is the local +z
    array([0., 0., 1.])
    >>> local_from_paper(paper_from_local([1.0, 2.0, 3.0]))
    array([1., 2., 3.])
    """
    return np.asarray(v, dtype=float) @ PAPER_FROM_LOCAL


def conic_matrix(alpha: float) -> np.ndarray:
    """5x5 matrix of the conic transform ``K_alpha`` on R^{4,1} (§4), paper frame.

    In the paper's frame (axis ``e1``, see :data:`PAPER_FROM_LOCAL`).
    Columns are the images of ``e1, e2, e3, e, ebar``.  Only the first
    column differs from the identity: ``e1 -> e1 + (alpha/2) nbar`` with
    ``nbar = e - ebar``.  ``conic_matrix(-alpha)`` is the inverse.

    Examples
    --------
    >>> conic_matrix(2.0)[:, 0]
    array([ 1.,  0.,  0.,  1., -1.])
    """
    K = np.eye(5)
    # C_alpha(X) = beta[X + (alpha/2)(X . e1) nbar]            (§4, conic transform)
    K[3, 0] += 0.5 * alpha
    K[4, 0] -= 0.5 * alpha
    return K


@functools.lru_cache(maxsize=64)
def _outermorphism_cached(key: bytes) -> np.ndarray:
    M = np.frombuffer(key, dtype=float).reshape(5, 5)
    images = [G41.vector(M[:, j]) for j in range(5)]
    out = np.zeros((32, 32))
    for col, mask in enumerate(G41.bitmasks.tolist()):
        blade = G41.scalar(1.0)
        for i in range(5):
            if (mask >> i) & 1:
                blade = blade ^ images[i]
        out[:, col] = blade.data
    return out


def outermorphism_matrix(M: np.ndarray) -> np.ndarray:
    """32x32 matrix of the outermorphism of a linear map ``M`` of R^{4,1}.

    Column for blade ``e_i ^ .. ^ e_k`` is ``M e_i ^ .. ^ M e_k``.
    """
    M = np.ascontiguousarray(np.asarray(M, dtype=float).reshape(5, 5))
    return _outermorphism_cached(M.tobytes())


def conic_transform(X: Multivector, alpha: float) -> Multivector:
    """``C_alpha`` (with ``beta = 1``) on vectors and blades (§4, §4.1), paper frame.

    In the paper's frame (axis ``e1``, see :data:`PAPER_FROM_LOCAL`).
    Vectors: ``X + (alpha/2)(X . e1) nbar``; blades: the outermorphism,
    ``C(X1 ^ .. ^ Xk) = C(X1) ^ .. ^ C(Xk)``.  Normalise points afterwards
    with :func:`~raycga.cga.conformal.normalise_point` (or just call
    :func:`~raycga.cga.conformal.down`) to apply the paper's ``beta``.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga.conformal import up, down, n
    >>> float(np.abs(conic_transform(n, 0.7).data - n.data).max())   # C(n) = n
    0.0
    >>> np.round(down(conic_transform(up([0.5, 1.0, 0.0]), 1.0)), 12)  # x/(1 - x1)
    array([1., 2., 0.])
    """
    Om = outermorphism_matrix(conic_matrix(alpha))
    return Multivector(G41, X.data @ Om.T)


def conic_transform_inverse(X: Multivector, alpha: float) -> Multivector:
    """``C_alpha^{-1}`` (= ``C_{-alpha}``) on vectors and blades."""
    return conic_transform(X, -alpha)


def conic_point(x, alpha: float) -> np.ndarray:
    """Euclidean form of ``F^{-1}(C_alpha(F(x)))``: ``x / (1 - alpha x1)`` (§4.1).

    In the paper's frame: ``x1 = x . e1`` is the axis component (for raycga's
    local frame, axis ``+z``, wrap with :func:`paper_from_local` /
    :func:`local_from_paper`).

    Examples
    --------
    >>> conic_point([0.5, 1.0, 0.0], 1.0)
    array([1., 2., 0.])
    """
    x = np.asarray(x, dtype=float)
    return x / (1.0 - alpha * x[..., :1])


def conic_point_inverse(y, alpha: float) -> np.ndarray:
    """Euclidean form of the inverse: ``y / (1 + alpha y1)`` (paper frame, ``y1 = y . e1``)."""
    y = np.asarray(y, dtype=float)
    return y / (1.0 + alpha * y[..., :1])


def unit_sphere() -> Multivector:
    """``Sigma = F(e1) ^ F(e2) ^ F(e3) ^ F(-e1)`` (§4.2)."""
    return sphere(up([1.0, 0, 0]), up([0, 1.0, 0]), up([0, 0, 1.0]), up([-1.0, 0, 0]))


def ray_line(origins, directions) -> Multivector:
    """Line ``F(o) ^ F(o + d) ^ n`` of rays (Table 1), direction ``d``."""
    o = np.asarray(origins, dtype=float)
    d = np.asarray(directions, dtype=float)
    return line(up(o), up(o + d))


class ConicHits(NamedTuple):
    """Ray-conic hits: the result of :func:`conic_ray_hits` and :func:`intersect_conic`.

    Batch shape ``(N,)``; every vector and blade is in world coordinates
    (whatever frame convention the caller used to place the conic).  Read
    the fields by name (``res.hit``, ``res.t``, ...), as pbrt-v4's
    ``QuadricIntersection``.
    """

    hit: np.ndarray            #: bool, a valid intersection with ``t > t_min``
    t: np.ndarray              #: ray parameter of the nearest hit (inf if none)
    points: np.ndarray         #: (N, 3) hit points (nan if none)
    normals: np.ndarray        #: (N, 3) unit normals, away from the focus's side of the conic
    reflected: np.ndarray      #: (N, 3) unit reflected directions
    tangent_planes: Multivector  #: world tangent planes ``Phi`` (4-blades)
    reflected_lines: Multivector  #: ``L' = Phi L Phi`` (3-blades)
    candidates: np.ndarray     #: (2, N, 3) both meet points (world), nan if invalid
    candidate_t: np.ndarray    #: (2, N) their ray parameters (inf if invalid)


def conic_ray_hits(origins, directions, alpha: float, V: Multivector | None = None,
                   t_min: float = 0.0, theta_range=None) -> ConicHits:
    """Ray-conic intersection (§4.2) and reflection (§4.3) in the algebra.

    Paper frame: the conic is ``{V C_alpha(X) ~V : X on the unit sphere}``
    for a versor ``V`` (rotor, or rotor times dilation; ``None`` =
    identity), i.e. ``~V`` maps world to the paper's frame (axis ``e1``),
    where the conic is the sheet ``|y| - alpha y1 = 1`` of the quadric (for
    ``alpha > 1`` the other sheet, ``= -1``, which the unit sphere points
    with ``1 - alpha x1 < 0`` map to, is excluded, and so is the point at
    infinity).  :func:`intersect_conic` is the same in raycga's local frame
    (axis ``+z``).

    Steps, all on multivectors batched over the rays:

    1. ``L = F(o) ^ F(o + d) ^ n``; ``L' = C_alpha^{-1}(~V L V)``,
    2. ``A' ^ B' = Sigma v L'`` (meet, §1.2) split into two points
       (imaginary pair = miss),
    3. ``A = V C_alpha(A') ~V`` (and ``B``), ray parameter
       ``t = (a - o) . d / d^2``, nearest ``t > t_min`` kept,
    4. tangent plane of the sphere at ``A'``: ``Phi' = (A' . Sigma) ^ n``,
       mapped back ``Phi = V C_alpha(Phi') ~V`` (a plane, §4.1, §4.3),
    5. reflected ray ``L'' = Phi L Phi`` (§4.3); its direction is the
       reflected direction (``Phi L Phi = pi^2 x`` the reflection of ``L``
       in the plane with dual ``pi``, so the sign is that of the outgoing
       ray).

    Parameters
    ----------
    origins, directions : array_like, shape (N, 3)
    alpha : float
        Eccentricity.
    V : Multivector, optional
        Placement versor (single).
    t_min : float
        Hits with ``t <= t_min`` are ignored.
    theta_range : (float, float), optional
        Keep only the patch whose polar angle seen from the focus, measured
        from the paper's axis ``e1``, lies in ``[theta_min, theta_max]``
        degrees (a mirror patch, as the plugins' ``theta_min``/``theta_max``
        from local ``+z``).  C_alpha keeps directions from the origin, so
        this is tested on ``A'``.

    Returns
    -------
    ConicHits
    """
    o = np.atleast_2d(np.asarray(origins, dtype=float))
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    L = ray_line(o, d)
    if V is None:
        Vr = None
        L_loc = L
    else:
        Vr = V.reverse()
        L_loc = (Vr * L * V).grade(3)
    L_loc = conic_transform_inverse(L_loc, alpha)                        # §4.2
    Sigma = unit_sphere()
    T = meet(Sigma, L_loc)                                               # A'^B' = Sigma v C^-1(~R L R)
    A, B, T2 = point_pair_points(T)
    real = T2 > 0
    cands, ts, planes_loc = [], [], []
    for P in (A, B):
        p_loc = down(P)
        sheet = (1.0 - alpha * p_loc[..., 0]) > 0
        if theta_range is not None:
            c = p_loc[..., 0] / np.linalg.norm(p_loc, axis=-1)
            sheet &= (c <= np.cos(np.radians(theta_range[0]))) & \
                     (c >= np.cos(np.radians(theta_range[1])))
        W = conic_transform(P, alpha)
        if V is not None:
            W = (V * W * Vr).grade(1)
        with np.errstate(invalid="ignore", divide="ignore"):
            p = down(W)                                                   # A = R C(A') ~R
            t = np.sum((p - o) * d, axis=-1) / np.sum(d * d, axis=-1)
        ok = real & sheet & np.all(np.isfinite(p), axis=-1) & (t > t_min)
        cands.append(np.where(ok[..., None], p, np.nan))
        ts.append(np.where(ok, t, np.inf))
        planes_loc.append((P | Sigma) ^ n)                                # tangent plane at A'
    cand_t = np.stack(ts)
    pick = np.argmin(cand_t, axis=0)                                      # nearest positive t
    t_best = np.take_along_axis(cand_t, pick[None], 0)[0]
    hit = np.isfinite(t_best)
    pts = np.where((pick == 0)[..., None], cands[0], cands[1])
    Pl = Multivector(G41, np.where((pick == 0)[..., None], planes_loc[0].data,
                                   planes_loc[1].data))
    P_sel = Multivector(G41, np.where((pick == 0)[..., None], A.data, B.data))
    # orientation of the local plane's normal relative to the outward p'
    m_loc, _ = plane_normal(Pl)
    orient = np.sign(np.sum(m_loc * down(P_sel), axis=-1))
    Phi = conic_transform(Pl, alpha)                                      # C(Phi') is a plane
    if V is not None:
        Phi = (V * Phi * Vr).grade(4)
    m, _ = plane_normal(Phi)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = orient[..., None] * m / np.linalg.norm(m, axis=-1, keepdims=True)
        Lr = (Phi * L * Phi).grade(3)                                     # L' = Phi L Phi (§4.3)
        dr = line_direction(Lr)
        dr = dr / np.linalg.norm(dr, axis=-1, keepdims=True)
    nanv = np.full_like(pts, np.nan)
    return ConicHits(hit, t_best, pts, np.where(hit[..., None], normals, nanv),
                     np.where(hit[..., None], dr, nanv), Phi, Lr,
                     np.stack(cands), cand_t)


def _placement(ell: float, local_from_world) -> Multivector:
    """Versor ``V`` with world conic ``V C_alpha(unit sphere) ~V``.

    ``local_from_world`` is raycga's world-to-local transform (axis ``+z``); ``~V``
    maps world to the paper's frame: the rigid part is
    ``rotor(PAPER_FROM_LOCAL) * R_local``, then the dilation by ``1/ell``.
    """
    D = dilation(-np.log(float(ell)))          # scales by ell
    R_paper = rotor_from_matrix(PAPER_FROM_LOCAL)     # local (+z axis) -> paper (e1 axis)
    if local_from_world is not None:
        if isinstance(local_from_world, Multivector):
            R_loc = local_from_world
        else:
            R_loc = rotor_from_matrix(np.asarray(local_from_world, dtype=float))
        R_paper = R_paper * R_loc
    return R_paper.reverse() * D


def intersect_conic(origins, directions, alpha: float, ell: float, local_from_world=None,
                    t_min: float = 0.0, theta_range=None) -> ConicHits:
    """Reference ray-conic intersection for the Mitsuba shape plugin.

    raycga's frame convention (as the plugins): in local coordinates
    ``y = local_from_world(x)`` the surface is the sheet ``|y| - alpha y_z = ell`` of
    the quadric of revolution about local ``+z`` with a focus at the origin,
    eccentricity ``alpha`` and semi-latus rectum ``ell``, i.e.
    ``r(theta) = ell / (1 - alpha cos theta)`` with ``theta`` from ``+z``.
    Internally the local frame is rotated to the paper's (axis ``e1``) with
    :data:`PAPER_FROM_LOCAL` and the intersection is computed through the
    CGA objects (:func:`conic_ray_hits`: a meet with the unit sphere after
    ``C_alpha^{-1}``), in float64.

    Parameters
    ----------
    origins, directions : ndarray, shape (N, 3)
        World rays ``o + t d`` (``d`` need not be unit; ``t`` is in units of ``d``).
    alpha : float
        Eccentricity (0 sphere, <1 ellipsoid, 1 paraboloid, >1 hyperboloid).
    ell : float
        Semi-latus rectum (the scale: a dilation by ``ell``).
    local_from_world : None, (4, 4) ndarray or Multivector
        Rigid world-to-local transform into raycga's local frame (axis
        ``+z``; the inverse of the plugins' rigid ``to_world``), as an affine
        matrix ``y = M[:3,:3] x + M[:3,3]`` or as a rotor ``R``
        (``Y = R X ~R``).  ``None``: world is the local frame.
    t_min : float
        Only hits with ``t > t_min`` count.
    theta_range : (float, float), optional
        The mirror patch ``theta_min <= theta <= theta_max``, in degrees from
        local ``+z`` seen from the focus (the plugins' ``theta_min`` /
        ``theta_max``).

    Returns
    -------
    ConicHits
        All in world coordinates; read by name.  ``hit`` (N,) bool; ``t``
        (N,) nearest ray parameter ``> t_min`` (``inf`` where no hit);
        ``points`` (N, 3); ``normals`` (N, 3) unit normals towards
        ``|y| - alpha y_z > ell`` (away from the focus's side); ``reflected``
        (N, 3) unit reflected directions (``L' = Phi L Phi``); and the
        algebra's objects (``tangent_planes``, ``reflected_lines``) and both
        candidates (``candidates``, ``candidate_t``).

    Examples
    --------
    >>> import numpy as np
    >>> res = intersect_conic([[0.5, 0.0, 5.0]], [[0, 0, -1.0]], 1.0, 1.0)
    >>> # paraboloid 2 z = x^2 + y^2 - 1: an axial ray from inside hits at
    >>> # z = -0.375 and is reflected through the focus (the origin)
    >>> bool(res.hit[0]), round(float(res.t[0]), 12)
    (True, 5.375)
    >>> p, r = res.points[0], res.reflected[0]
    >>> np.round(p, 12) + 0.0, bool(np.allclose(r, -p / np.linalg.norm(p)))
    (array([ 0.5  ,  0.   , -0.375]), True)
    """
    V = _placement(ell, local_from_world)
    return conic_ray_hits(origins, directions, alpha, V, t_min=t_min, theta_range=theta_range)

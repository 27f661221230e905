"""Pose and position interpolation by bivectors (§2-§3 of the paper).

A *pose* is a rigid motion, optionally with a uniform scale, ``x -> s Q x +
c`` (``Q`` a rotation, ``s > 0``).  It is represented by the rotor::

    R = T_c R_Q D_{-log s}          (translation * rotation * dilation, §1.2)

which maps ``F(x)`` to a multiple of ``F(s Q x + c)``.  Every such rotor is
``exp(B)`` of a generator ``B = phi P + t n + omega N`` (§2, §3.4), computed
by :func:`~raycga.cga.rotors.rotor_log` (the paper's ``ell``).  Key poses may
be given as rotors, as 4x4 matrices ``[[s Q, c], [0, 1]]`` or as rotation
(3x3 matrices or unit quaternions) + translation (+ scale); all become the same
rotors (:func:`key_rotors`), so the result does not depend on the form.

Schemes (``SCHEMES``), all passing through every key pose:

``"linear"``
    Piece-wise linear interpolation of the *relative* rotors (§3.1)::

        R_{n,lam} = exp(lam ell(R_{n+1} ~R_n)) R_n,   lam in [0, 1].

    Each piece is a screw motion (§3.3: the frame origin runs along a
    cylindrical helix about the screw axis of Chasles' theorem); with a
    dilation, a spiral similarity (the conical helix of §3.4).  For pure
    rotations it *is* quaternion SLERP, eq. (4).  Continuous (C0), with kinks
    at the key poses.  Bi-invariant: moving the world frame (``R -> Q R``) or
    the body frame (``R -> R Q``) moves the interpolant the same way.
``"quadratic"``
    Direct quadratic interpolation of the three generators ``B_i = ell(R_i)``
    (§3.2), ``R = exp(B'_lam)``; exactly three key poses.  With equally spaced
    key times this is the paper's formula (:func:`quadratic_bivector`,
    ``lam in [-1, 1]``); otherwise the Lagrange quadratic through
    ``(t_i, B_i)``.  Smooth (C-infinity), but, like every *direct* scheme,
    it depends on the choice of world origin (``ell(Q R)`` is not
    ``ell(Q) + ell(R)``).
``"cubic"``
    Natural cubic spline (C2) through the generators ``ell(R_i)``, any number
    of key poses (>= 2).  C2 in the pose (``exp`` is analytic), minimises
    ``int |B''|^2 dt`` among C2 interpolants of the generators, reproduces a
    one-parameter motion ``R_i = exp(t_i B)`` exactly (linear precision), and
    with two key poses it is the direct linear interpolant.  Depends on the
    world origin (a direct scheme).
``"bezier"``
    C1 piece-wise cubic Bezier curve in the group (de Casteljau's algorithm
    with the screw interpolant of §3.1 as its "lerp"), control poses
    ``exp(+-h V_i / 3) R_i`` from Catmull-Rom-like (Bessel) velocities
    ``V_i``, the average of the neighbouring relative generators
    ``ell(R_{i+1} ~R_i) / h_i``.  Interpolating and C1 (velocity
    ``dR/dt ~R`` continuous at the keys, not the acceleration), bi-invariant
    like ``"linear"``, and it reproduces any uniform screw motion
    ``R_i = exp(t_i B) R_0``; with two keys it is ``"linear"``.

The direct schemes interpolate generators, which have a branch at rotation
angle ``pi``: ``ell`` returns the one with angle ``<= pi``.  Before
interpolating, each key's generator is replaced by the equivalent one (same
motion, angle changed by a multiple of ``2 pi``, translation part rescaled so
that ``exp`` is still ``+-R``) whose rotation part is closest to the previous
key's (:func:`unwrap_generators`), so a sequence of keys turning steadily
through ``pi`` is not sent the long way round.

Examples
--------
>>> import numpy as np
>>> from raycga.cga import rotation, translation
>>> keys = key_rotors(rotation=[[1.0, 0, 0, 0], [np.cos(0.5), 0, 0, np.sin(0.5)]],
...                   translation=[[0, 0, 0], [2.0, 0, 1.0]])
>>> M = pose_matrices(interpolate(keys, [0.0, 0.5, 1.0], scheme="linear"))
>>> np.round(M[1, :3, 3], 6) + 0.0        # half-way along the screw
array([ 1.      , -0.255342,  0.5     ])
>>> bool(np.allclose(M[2], pose_matrices(keys)[1]))
True
"""
from __future__ import annotations

import numpy as np

from ..cga.algebra import Multivector
from ..cga.conformal import G41
from ..cga.rotors import (bivector, bivector_parts, dilation, rotor_exp, rotor_from_matrix,
                         rotor_log, rotor_to_quaternion, quaternion_to_rotor, similarity_map,
                         similarity_product)
from ..cga.rotors import translation as _translation
from ..cga.rotors import _E1234, _E1235, _EI4, _EI5
# the blades E e4, E e5 (E spatial): the n part Y n = Y e4 + Y e5 of a rotor
from ..cga.rotors import _NPART, _S4 as _N4, _S5 as _N5

__all__ = [
    "SCHEMES", "key_rotors", "key_times", "lerp", "quadratic_bivector", "unwrap_generators",
    "generators", "Interpolant", "interpolate", "pose_matrices", "pose_components",
    "rotor_from_pose", "chain_signs",
]

SCHEMES = ("linear", "quadratic", "cubic", "bezier")

#: products of pose rotors: the translation parts are never multiplied together
#: (their |c|^2 products cancel exactly, n n = 0, but not in floating point)
_mul = similarity_product

_SQ = G41.square_signs          # <e_i ~e_i>_0 per blade: <A ~B>_0 = sum a_i b_i sq_i
_ODD = (G41.grades % 2) == 1


# ---------------------------------------------------------------- key poses
def rotor_from_pose(rotation=None, translation=None, scale=None) -> Multivector:
    """``T_c R_Q D_{-log s}`` for ``x -> s Q x + c`` (batched, validated).

    Parameters
    ----------
    rotation : array_like (..., 3, 3) or (..., 4), optional
        Rotation matrices, or unit Hamilton quaternions ``(w, x, y, z)``.
        Default: no rotation.
    translation : array_like (..., 3), optional
        The image ``c`` of the origin.
    scale : array_like (...), optional
        Uniform scale ``s > 0``.

    Examples
    --------
    >>> import numpy as np
    >>> R = rotor_from_pose(np.eye(3), [1.0, 2.0, 3.0], 2.0)
    >>> pose_matrices(R)[:3]
    array([[2., 0., 0., 1.],
           [0., 2., 0., 2.],
           [0., 0., 2., 3.]])
    """
    parts = []
    if rotation is not None:
        rot = np.asarray(rotation, dtype=float)
        if not np.all(np.isfinite(rot)):
            raise ValueError("rotation has non-finite entries")
        if rot.shape[-1] == 4:
            qn = np.linalg.norm(rot, axis=-1)
            bad = np.flatnonzero(np.abs(np.ravel(qn) - 1.0) > 1e-6)
            if bad.size:
                raise ValueError(f"rotation quaternion {int(bad[0])} has norm "
                                 f"{float(np.ravel(qn)[bad[0]]):.9g}, expected a unit "
                                 "quaternion (w, x, y, z)")
            Rq = quaternion_to_rotor(rot / qn[..., None])
        elif rot.shape[-2:] == (3, 3):
            _check_rotation_matrices(rot)
            Rq = rotor_from_matrix(rot)
        else:
            raise ValueError(f"rotation must be 3x3 matrices or quaternions (w, x, y, z), "
                             f"got shape {rot.shape}")
        parts.append(Rq)
    if scale is not None:
        s = np.asarray(scale, dtype=float)
        bad = np.flatnonzero(~(np.ravel(s) > 0) | ~np.isfinite(np.ravel(s)))
        if bad.size:
            raise ValueError(f"scale {int(bad[0])} is {float(np.ravel(s)[bad[0]])!r}; "
                             "a scale must be a finite number > 0")
        la = np.log(s)
        parts.append(dilation(np.where(np.abs(la) < 4 * np.finfo(float).eps, 0.0, -la)))
    if translation is not None:
        c = np.asarray(translation, dtype=float)
        if c.shape[-1:] != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"translation must be finite 3-vectors, got shape {c.shape}")
        parts.insert(0, _translation(c))
    if not parts:
        raise ValueError("a pose needs a rotation, a translation or a scale")
    R = parts[0]
    for P in parts[1:]:
        R = R * P
    return R


def _check_rotation_matrices(rot: np.ndarray) -> None:
    flat = rot.reshape(-1, 3, 3)
    err = np.abs(np.einsum("kji,kjl->kil", flat, flat) - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(flat)
    for k in range(flat.shape[0]):
        if err[k] > 1e-9:
            raise ValueError(f"rotation matrix {k} is not orthonormal (|Q^T Q - I| = "
                             f"{err[k]:.3g})")
        if det[k] < 0:
            raise ValueError(f"rotation matrix {k} has determinant {det[k]:.6g}: a reflection, "
                             "not a rotation")


def _rotors_from_matrices(M: np.ndarray) -> Multivector:
    if M.ndim < 2 or M.shape[-2:] != (4, 4):
        raise ValueError(f"pose matrices must be 4x4, got shape {M.shape}")
    flat = M.reshape(-1, 4, 4)
    if not np.all(np.isfinite(flat)):
        k = int(np.flatnonzero(~np.all(np.isfinite(flat), axis=(1, 2)))[0])
        raise ValueError(f"pose matrix {k} has non-finite entries")
    scales = np.empty(flat.shape[0])
    for k, Mk in enumerate(flat):
        if np.abs(Mk[3] - [0, 0, 0, 1]).max() > 1e-9:
            raise ValueError(f"pose matrix {k} is not affine: its last row is "
                             f"{Mk[3].tolist()}, expected [0, 0, 0, 1]")
        A = Mk[:3, :3]
        det = np.linalg.det(A)
        if not det > 0:
            raise ValueError(f"pose matrix {k} is not a rigid motion: det = {det:.6g} "
                             "(a reflection or a singular matrix)")
        s = np.cbrt(det)
        err = np.abs(A.T @ A / (s * s) - np.eye(3)).max()
        if err > 1e-9:
            raise ValueError(f"pose matrix {k} is not a rigid motion (with uniform scale): "
                             f"its 3x3 block has shear or non-uniform scale "
                             f"(|A^T A / s^2 - I| = {err:.3g})")
        scales[k] = s
    s = scales.reshape(M.shape[:-2])
    rot = M[..., :3, :3] / s[..., None, None]
    return rotor_from_pose(rot, M[..., :3, 3], s)


def _check_rotors(R: Multivector) -> Multivector:
    """Validated, normalised (``R ~R = 1``) key rotors: even, fixing ``n``, versors.

    A rotor that fixes the point at infinity is ``R = A + Y n`` with ``A = A0 +
    A1 N`` (the rotation and dilation, no ``n`` content) and ``Y n`` (the
    translation part, of size ``|c|``).  ``R ~R = A ~A + (Y n ~A + A ~(Y n))``
    exactly (``n n = 0``: the ``|c|^2`` products of the translation part with
    itself cancel identically, but in floating point only to ``eps |c|^2``, so
    ``R ~R`` computed as a whole is not a scalar to better than that for a far
    translated pose).  Each of the two parts is held to ``1e-9`` of the size of
    what it is made of: ``A ~A`` of ``|A|^2``, the cross part of ``|A| |Y|``;
    the first ``1e-9`` is a relative deviation of the rotation or dilation
    from a versor, the second one of the translation part (whatever ``|c|``).
    """
    d = R.data
    if not np.all(np.isfinite(d)):
        raise ValueError("key rotors have non-finite components")
    size = np.max(np.abs(d), axis=-1)
    if np.any(np.max(np.abs(d[..., _ODD]), axis=-1) > 1e-9 * size):
        raise ValueError("key rotors must be even multivectors (a versor with odd parts "
                         "is a reflection or an inversion, not a pose)")
    # R = A + Y n + (nbar content); A ~A is the part of R ~R without the n part
    dA = np.where(_NPART, 0.0, d)
    AA = G41.product(dA, dA * G41.reverse_signs)
    k2 = AA[..., 0]
    # R n ~R ∝ n (a similarity: T_c R_Q D) iff R has no nbar content: its
    # e_i4 and e_i5 parts pair up as t n and e1234, e1235 as I3 n
    dev = np.maximum(np.abs(d[..., _EI4] - d[..., _EI5]).max(axis=-1),
                     np.abs(d[..., _E1234] - d[..., _E1235]))
    if np.any(dev > 1e-9 * np.maximum(np.sqrt(np.abs(k2)), size)):
        raise ValueError("key rotors must fix the point at infinity n (rigid motions and "
                         "dilations only; this one is a transversion or an inversion)")
    dY = np.zeros_like(d)
    dY[..., _N4] = dY[..., _N5] = 0.5 * (d[..., _N4] + d[..., _N5])
    cross = G41.product(dY, dA * G41.reverse_signs) + G41.product(dA, dY * G41.reverse_signs)
    a2 = np.sum(dA * dA, axis=-1)
    y2 = np.sum(dY * dY, axis=-1)
    if (np.any(~(k2 > 0))
            or np.any(np.max(np.abs(AA[..., 1:]), axis=-1) > 1e-9 * a2)
            or np.any(np.max(np.abs(cross), axis=-1) > 1e-9 * np.sqrt(a2 * y2))):
        raise ValueError("key rotors must satisfy R ~R = positive scalar")
    d = np.where(_NPART, dY, dA) / np.sqrt(k2)[..., None]
    return Multivector(G41, d)


def chain_signs(R: Multivector) -> Multivector:
    """Flip signs along a batch ``(K,)`` so that ``<R_{k+1} ~R_k>_0 >= 0``.

    ``R`` and ``-R`` are the same motion; this fixes the choice the way eq. (4)
    does (``q_0 . q_1 >= 0``), keeping the sign of the first key.

    Examples
    --------
    >>> from raycga.cga import rotation
    >>> import numpy as np
    >>> R = rotation([[0, 0, 1.0]] * 3, [0.0, 3.0, 6.0])   # cos(1.5) > 0 > cos(3)
    >>> np.sign(chain_signs(R).scalar_part())
    array([ 1.,  1., -1.])
    """
    d = R.data
    # the n parts contribute <Y n ~(Z n)>_0 = 0 exactly (n n = 0); left out, so
    # that their |c|^2 products do not round into the sign
    dots = np.sum(np.where(_NPART, 0.0, d[1:] * d[:-1] * _SQ), axis=-1)
    sign = np.concatenate([[1.0], np.cumprod(np.where(dots < 0, -1.0, 1.0))])
    return Multivector(G41, d * sign[:, None])


def key_rotors(poses=None, *, rotation=None, translation=None, scale=None) -> Multivector:
    """Key poses in any form -> a sign-chained batch ``(K,)`` of rotors.

    Parameters
    ----------
    poses : Multivector (K,), sequence of Multivectors, or array_like (K, 4, 4), optional
        Rotors, or matrices ``[[s Q, c], [0, 1]]`` (rigid motion with
        optional uniform scale; anything else is a ``ValueError`` naming the
        offending matrix).
    rotation, translation, scale : optional
        Instead of ``poses``: see :func:`rotor_from_pose`.

    Returns
    -------
    Multivector (K,)
        Normalised rotors (``R ~R = 1``), signs chained by :func:`chain_signs`.

    Examples
    --------
    >>> import numpy as np
    >>> M = np.eye(4); M[:3, 3] = [1.0, 0, 0]
    >>> a = key_rotors([np.eye(4), M])
    >>> b = key_rotors(translation=[[0, 0, 0], [1.0, 0, 0]])
    >>> bool(np.allclose(a.data, b.data))
    True
    >>> key_rotors([[[1.0, 0, 0, 0], [0, 2, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]])
    Traceback (most recent call last):
    ...
    ValueError: pose matrix 0 is not a rigid motion (with uniform scale): its 3x3 block has shear or non-uniform scale (|A^T A / s^2 - I| = 1.52)
    """
    if poses is not None:
        if rotation is not None or translation is not None or scale is not None:
            raise ValueError("give either poses or rotation/translation/scale, not both")
        if isinstance(poses, Multivector):
            R = poses
        elif (isinstance(poses, (list, tuple)) and poses
              and all(isinstance(p, Multivector) for p in poses)):
            R = Multivector(G41, np.stack([p.data for p in poses]))
        else:
            R = _rotors_from_matrices(np.asarray(poses, dtype=float))
    else:
        R = rotor_from_pose(rotation, translation, scale)
    if R.algebra is not G41:
        raise ValueError("key rotors must be multivectors of G(4,1)")
    R = _check_rotors(R)
    if R.data.ndim != 2:
        R = Multivector(G41, R.data.reshape(-1, 32))
    return chain_signs(R)


def key_times(times, k: int) -> np.ndarray:
    """Validated key times: ``k`` finite, strictly increasing (default ``0..k-1``)."""
    if k < 2:
        raise ValueError(f"interpolation needs at least 2 key poses, got {k}")
    if times is None:
        return np.arange(k, dtype=float)
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size != k:
        raise ValueError(f"expected {k} key times (one per key pose), got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("key times must be finite")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"key times must be strictly increasing: t[{i}] = {t[i]:g} and "
                         f"t[{i + 1}] = {t[i + 1]:g}")
    return t


# ---------------------------------------------------------------- generators
def generators(R: Multivector) -> np.ndarray:
    """``ell(R)`` as coordinates ``(s, t, omega)`` of shape ``(..., 7)``.

    ``B = s I3 + t n + omega N`` (:func:`~raycga.cga.rotors.bivector`): the
    linear subspace of bivectors the schemes interpolate in.
    """
    s, t, w = bivector_parts(rotor_log(R, shortest=True))
    return np.concatenate([s, t, w[..., None]], axis=-1)


def _exp7(g: np.ndarray) -> Multivector:
    return rotor_exp(bivector(s=g[..., 0:3], t=g[..., 3:6], omega=g[..., 6]))


def unwrap_generators(g: np.ndarray) -> np.ndarray:
    """Replace each generator by the equivalent one nearest the previous.

    For ``B = phi a I3 + t n + omega N`` (``|a| = 1``) the generators with
    angle ``phi + m pi`` and in-plane translation ``tau' = tau (z + i m pi)/z``
    (``z = omega + i phi``; the complex unit acting as ``a x`` on vectors
    normal to ``a``) exponentiate to ``(-1)^m exp(B)``, the same motion: the
    ``sinh(z)/z`` factor of §3.4 (``sinc(phi)`` of §2.1) changes by
    ``(-1)^m z / (z + i m pi)``.  ``m`` minimises ``|s_k - s_{k-1}|``.
    Keys without rotation part are left alone.

    Parameters
    ----------
    g : ndarray (K, 7)
        Generators from :func:`generators`.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga import rotation
    >>> g = generators(rotation([[0, 0, 1.0]] * 2, np.radians([170.0, 190.0])))
    >>> np.degrees(-2 * g[:, 2]).round(6)           # rotation angles about z
    array([ 170., -170.])
    >>> np.degrees(-2 * unwrap_generators(g)[:, 2]).round(6)
    array([170., 190.])
    """
    g = np.array(g, dtype=float, copy=True)
    for k in range(1, g.shape[0]):
        s, t, w = g[k, :3], g[k, 3:6], g[k, 6]
        phi = float(np.linalg.norm(s))
        if phi < 1e-9:
            continue
        a = s / phi
        m = int(np.round(np.dot(g[k - 1, :3] - s, a) / np.pi))
        if m == 0:
            continue
        z = complex(w, phi)
        r = (z + 1j * m * np.pi) / z
        t_ax = np.dot(t, a) * a
        tau = t - t_ax
        g[k, :3] = (phi + m * np.pi) * a
        g[k, 3:6] = t_ax + r.real * tau + r.imag * np.cross(a, tau)
    return g


# ---------------------------------------------------------------- primitives
def _check_lam(lam, lo, hi, what="lam"):
    lam = np.asarray(lam, dtype=float)
    if not np.all(np.isfinite(lam)):
        raise ValueError(f"{what} must be finite")
    if np.any(lam < lo) or np.any(lam > hi):
        bad = lam[(lam < lo) | (lam > hi)].ravel()[0]
        raise ValueError(f"{what} = {bad:g} is outside [{lo:g}, {hi:g}]")
    return lam


def lerp(R1: Multivector, R2: Multivector, lam) -> Multivector:
    """Screw interpolation ``exp(lam ell(R2 ~R1)) R1`` of §3.1, ``lam in [0, 1]``.

    ``ell`` takes the shortest generator (eq. 4's sign choice), so for pure
    rotations this is SLERP.  Batched: ``R1``, ``R2`` and ``lam`` broadcast.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga import rotation, rotor_to_quaternion
    >>> R = lerp(rotation([0, 0, 1.0], 0.0), rotation([0, 0, 1.0], 1.0), [0.25, 0.5])
    >>> np.round(rotor_to_quaternion(R), 12) + 0.0       # (w, x, y, z): angles 0.25, 0.5
    array([[0.99219767, 0.        , 0.        , 0.12467473],
           [0.96891242, 0.        , 0.        , 0.24740396]])
    >>> lerp(rotation([0, 0, 1.0], 0.0), rotation([0, 0, 1.0], 1.0), 1.5)
    Traceback (most recent call last):
    ...
    ValueError: lam = 1.5 is outside [0, 1]
    """
    return _lerp_unchecked(R1, R2, _check_lam(lam, 0.0, 1.0))


def quadratic_bivector(B1, B2, B3, lam):
    """The quadratic of §3.2 through three generators, ``lam in [-1, 1]``::

        B'_lam = ((B3 + B1)/2 - B2) lam^2 + (B3 - B1)/2 lam + B2

    so ``B'_{-1} = B1``, ``B'_0 = B2``, ``B'_{+1} = B3``.  Works on
    :class:`Multivector` bivectors or on coordinate arrays (broadcast over
    ``lam``).

    Examples
    --------
    >>> import numpy as np
    >>> quadratic_bivector(np.array([0.0]), np.array([1.0]), np.array([4.0]), [-1, 0, 0.5, 1])
    array([[0.  ],
           [1.  ],
           [2.25],
           [4.  ]])
    """
    lam = _check_lam(lam, -1.0, 1.0)
    if isinstance(B1, Multivector):
        d = quadratic_bivector(B1.data, B2.data, B3.data, lam)
        return Multivector(B1.algebra, d)
    B1, B2, B3 = (np.asarray(b, dtype=float) for b in (B1, B2, B3))
    L = lam[..., None]
    return ((B3 + B1) / 2 - B2) * L * L + (B3 - B1) / 2 * L + B2


# ---------------------------------------------------------------- interpolant
class Interpolant:
    """Interpolation through key poses by one of :data:`SCHEMES`.

    Parameters
    ----------
    keys : key poses
        Anything :func:`key_rotors` takes (rotors or 4x4 matrices).
    times : array_like (K,), optional
        Strictly increasing key times (default ``0, 1, ..., K-1``).
    scheme : str
        ``"linear"``, ``"quadratic"``, ``"cubic"`` or ``"bezier"`` (see the
        module docstring for what each keeps).

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga import rotation, translation
    >>> keys = translation([[0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]])
    >>> f = Interpolant(keys, times=[0, 1, 3], scheme="cubic")
    >>> np.round(pose_matrices(f([0, 1, 3]))[:, :3, 3], 12) + 0.0
    array([[0., 0., 0.],
           [1., 0., 0.],
           [1., 1., 0.]])
    >>> f(3.5)
    Traceback (most recent call last):
    ...
    ValueError: time 3.5 is outside the key times [0, 3]
    """

    def __init__(self, keys, times=None, scheme: str = "linear"):
        if scheme not in SCHEMES:
            raise ValueError(f"unknown interpolation scheme '{scheme}'; choose one of "
                             f"{', '.join(SCHEMES)}")
        self.keys = key_rotors(keys)
        K = self.keys.shape[0]
        self.times = key_times(times, K)
        self.scheme = scheme
        if scheme == "quadratic" and K != 3:
            raise ValueError(f"the quadratic scheme (§3.2) interpolates exactly 3 key poses, "
                             f"got {K}")
        h = np.diff(self.times)
        self._h = h
        if scheme in ("linear", "bezier"):
            rel = _mul(self.keys[1:], self.keys[:-1].reverse())
            self._dB = generators(rel)                  # (K-1, 7): ell(R_{i+1} ~R_i)
        if scheme in ("quadratic", "cubic"):
            self._g = unwrap_generators(generators(self.keys))
        if scheme == "cubic":
            self._M = _natural_spline_moments(self.times, self._g)
        if scheme == "bezier":
            self._ctrl = self._bezier_controls()

    # -- helpers
    def _segments(self, t):
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError("times must be finite")
        t0, t1 = self.times[0], self.times[-1]
        tol = 1e-12 * (t1 - t0)
        out = (t < t0 - tol) | (t > t1 + tol)
        if np.any(out):
            bad = t[out].ravel()[0]
            raise ValueError(f"time {bad:g} is outside the key times [{t0:g}, {t1:g}]")
        t = np.clip(t, t0, t1)
        i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2)
        lam = (t - self.times[i]) / self._h[i]
        return t, i, np.clip(lam, 0.0, 1.0)

    def _bezier_controls(self):
        """Control rotors ``(C0, C1, C2, C3)`` of each segment, shape (K-1, 4)."""
        v = self._dB / self._h[:, None]                 # velocities of the segments
        K = self.keys.shape[0]
        V = np.empty((K, 7))
        if K == 2:
            V[:] = v[0]
        else:
            h = self._h
            # Bessel (non-uniform Catmull-Rom) velocities at the inner keys
            V[1:-1] = (h[1:, None] * v[:-1] + h[:-1, None] * v[1:]) / (h[:-1] + h[1:])[:, None]
            # "natural" ends: zero second derivative of the Hermite cubic
            V[0] = 1.5 * v[0] - 0.5 * V[1]
            V[-1] = 1.5 * v[-1] - 0.5 * V[-2]
        h = self._h[:, None]
        C0 = self.keys[:-1]
        C3 = self.keys[1:]
        C1 = _mul(_exp7(V[:-1] * h / 3.0), C0)
        C2 = _mul(_exp7(-V[1:] * h / 3.0), C3)
        return np.stack([C0.data, C1.data, C2.data, C3.data], axis=1)

    # -- evaluation
    def __call__(self, t) -> Multivector:
        """Interpolated rotors at time(s) ``t`` (batch shape of ``t``)."""
        t = np.asarray(t, dtype=float)
        shape = t.shape
        t, i, lam = self._segments(t.ravel())
        if self.scheme == "linear":
            # §3.1: R_{n,lam} = exp(lam dB_n) R_n
            R = _mul(_exp7(lam[:, None] * self._dB[i]), self.keys[i])
        elif self.scheme == "quadratic":
            R = _exp7(_lagrange3(self.times, self._g, t))
        elif self.scheme == "cubic":
            R = _exp7(_spline_eval(self.times, self._g, self._M, t, i))
        else:
            R = self._de_casteljau(i, lam)
        return Multivector(G41, R.data.reshape(shape + (32,)))


    def _de_casteljau(self, i, lam):
        P = [Multivector(G41, self._ctrl[i, j]) for j in range(4)]
        while len(P) > 1:
            P = [_lerp_unchecked(P[j], P[j + 1], lam) for j in range(len(P) - 1)]
        return P[0]

    def matrices(self, t) -> np.ndarray:
        """4x4 pose matrices at time(s) ``t``."""
        return pose_matrices(self(t))


def _lerp_unchecked(A, B, lam):
    return _mul(rotor_exp(rotor_log(_mul(B, A.reverse()), shortest=True) * lam), A)


def _lagrange3(tk, g, t):
    t0, t1, t2 = tk
    L0 = (t - t1) * (t - t2) / ((t0 - t1) * (t0 - t2))
    L1 = (t - t0) * (t - t2) / ((t1 - t0) * (t1 - t2))
    L2 = (t - t0) * (t - t1) / ((t2 - t0) * (t2 - t1))
    return L0[:, None] * g[0] + L1[:, None] * g[1] + L2[:, None] * g[2]


def _natural_spline_moments(tk, g):
    """Second derivatives ``M_i`` of the natural cubic spline through ``(t_i, g_i)``."""
    K = len(tk)
    M = np.zeros_like(g)
    if K < 3:
        return M
    h = np.diff(tk)
    A = np.zeros((K - 2, K - 2))
    idx = np.arange(K - 2)
    A[idx, idx] = 2.0 * (h[:-1] + h[1:])
    A[idx[1:], idx[:-1]] = h[1:-1]
    A[idx[:-1], idx[1:]] = h[1:-1]
    slope = np.diff(g, axis=0) / h[:, None]
    rhs = 6.0 * (slope[1:] - slope[:-1])
    M[1:-1] = np.linalg.solve(A, rhs)
    return M


def _spline_eval(tk, g, M, t, i):
    h = (tk[i + 1] - tk[i])[:, None]
    a = (tk[i + 1] - t)[:, None]
    b = (t - tk[i])[:, None]
    return (M[i] * a ** 3 / (6 * h) + M[i + 1] * b ** 3 / (6 * h)
            + (g[i] / h - M[i] * h / 6) * a + (g[i + 1] / h - M[i + 1] * h / 6) * b)


def interpolate(keys, t, scheme: str = "linear", times=None) -> Multivector:
    """Rotors at time(s) ``t`` through the key poses (see :class:`Interpolant`)."""
    return Interpolant(keys, times=times, scheme=scheme)(t)


# ---------------------------------------------------------------- read-out

def pose_matrices(R: Multivector) -> np.ndarray:
    """The 4x4 matrices ``[[s Q, c], [0, 1]]`` of rigid(+scale) rotors.

    The affine map of each rotor read off its components in closed form
    (:func:`~raycga.cga.rotors.similarity_map`): ``s Q`` to ``eps max(s, 1/s)``
    and ``c`` to ``eps |c|``, however far the pose is from the origin (no
    ``|c|^2`` round-off, and no difference of two images of size ``|c|``).

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga import rotation, translation
    >>> np.round(pose_matrices(translation([1.0, 0, 0]) * rotation([0, 0, 1.0], np.pi / 2)), 12) + 0.0
    array([[ 0., -1.,  0.,  1.],
           [ 1.,  0.,  0.,  0.],
           [ 0.,  0.,  1.,  0.],
           [ 0.,  0.,  0.,  1.]])
    """
    A, b = similarity_map(R)
    out = np.zeros(R.shape + (4, 4))
    out[..., :3, :3] = A
    out[..., :3, 3] = b
    out[..., 3, 3] = 1.0
    return out


def pose_components(R: Multivector):
    """``(quaternion (w, x, y, z), translation, scale)`` of rigid(+scale) rotors.

    The quaternion keeps the rotor's sign (continuous along an interpolant):
    ``R = T_c R_Q D`` has the scalar and spatial-bivector parts of
    ``R_Q cosh(alpha/2)``, so it is those parts normalised.

    Examples
    --------
    >>> import numpy as np
    >>> q, c, s = pose_components(rotor_from_pose([1.0, 0, 0, 0], [0.0, 0, 2.0], 3.0))
    >>> q + 0.0, c, round(float(s), 12)
    (array([1., 0., 0., 0.]), array([0., 0., 2.]), 3.0)
    """
    M = pose_matrices(R)
    q = rotor_to_quaternion(R)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    s = np.cbrt(np.linalg.det(M[..., :3, :3]))
    return q, M[..., :3, 3], s

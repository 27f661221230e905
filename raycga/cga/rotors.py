"""Rotors of G(4,1): rotation, translation, dilation, inversion; exp and ell.

Conventions (all from the paper):

* rotation: ``R = exp(-phi B/2)`` rotates by ``phi`` anticlockwise in the
  plane ``B`` (eq. 3); :func:`rotation` takes a right-handed axis ``a`` and
  uses ``B = a I3`` (so ``a = e3`` gives the ``e12`` plane),
* translation: ``T_a = 1 + n a / 2`` sends ``F(x)`` to ``F(x + a)`` (§1.2),
* dilation: ``D_alpha = exp(alpha e ebar / 2)`` sends ``F(x)`` to a multiple
  of ``F(exp(-alpha) x)`` (§1.2),
* inversion: ``F(x) -> e F(x) e`` (a multiple of ``F(x / x^2)``, §1.2),
* generators: ``B = phi P + t n + omega N`` with ``P^2 = -1`` spatial,
  ``t`` spatial and ``N = e ebar`` (§2.1, §3.4); ``R = exp(B)``.

:func:`rotor_exp` evaluates the closed forms of §2.1 / §3.4 and
:func:`rotor_log` is their inverse, the paper's ``ell(R)`` (Theorem 1 and
§3.4), written with numerically stable pieces: ``phi = atan2(|<R>_2 spatial|,
<R>_0)`` (never an ``acos`` of a clipped scalar), series for ``sinc`` and
the other entire functions near 0, and translation parts recovered from the
grade-2 and grade-4 parts together (``cos`` and ``sin`` weighted) so that
neither ``phi -> 0`` nor ``phi -> pi`` divides by a vanishing number.

Note on §3.4: the displayed expansion of ``exp(phi P + t n + omega N)``
misprints its second line; the ``P`` there must be ``P t_par n``.  Deriving
the exponential by the Duhamel formula (exact here because every term is at
most linear in ``n``) gives::

    exp(B) = (cos phi + sin phi P)(cosh w + sinh w N + sinhc(w) t_perp n)
             + I1 t_par n + I2 (a x t_par) n
    I1 + i I2 = sinh(z)/z,  z = omega + i phi,  P = a I3

which reduces to §2.1 at ``omega = 0``; the tests check it against a
Taylor-series exponential.

Examples
--------
>>> import numpy as np
>>> from raycga.cga.conformal import up, down
>>> R = translation([1.0, 0, 0]) * rotation([0, 0, 1.0], np.pi / 2)
>>> np.round(down(R.sandwich(up([1.0, 0, 0]))), 12) + 0.0
array([1., 1., 0.])
>>> B = rotor_log(R)
>>> bool(np.allclose(rotor_exp(B).data, R.data, atol=1e-14))
True
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .algebra import Algebra, Multivector
from .conformal import G41, I3, e, n, N

__all__ = [
    "rotation", "translation", "dilation", "inversion", "invert",
    "rotor_exp", "rotor_log", "screw_parameters", "Screw",
    "versor_matrix", "apply_to_points", "similarity_map", "similarity_product",
    "rotor_to_quaternion", "quaternion_to_rotor", "rotor_from_matrix",
    "bivector", "bivector_parts", "sinc", "sinhc",
]

_ix = G41.index
# bivector / rotor component indices (grade-ordered layout of G41)
_E12, _E13, _E23 = _ix("e12"), _ix("e13"), _ix("e23")
_EI4 = np.array([_ix("e14"), _ix("e24"), _ix("e34")])
_EI5 = np.array([_ix("e15"), _ix("e25"), _ix("e35")])
_E45 = _ix("e45")
_E1234, _E1235 = _ix("e1234"), _ix("e1235")
_E1245, _E1345, _E2345 = _ix("e1245"), _ix("e1345"), _ix("e2345")


# ------------------------------------------------------------ scalar helpers
def sinc(x) -> np.ndarray:
    """``sin(x)/x`` with a Taylor series near 0 (unnormalised sinc)."""
    x = np.asarray(x, dtype=float)
    x2 = x * x
    small = np.abs(x) < 0.1
    series = 1 - x2 / 6 * (1 - x2 / 20 * (1 - x2 / 42 * (1 - x2 / 72 * (1 - x2 / 110))))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(small, series, np.sin(x) / np.where(small, 1.0, x))


def sinhc(x) -> np.ndarray:
    """``sinh(x)/x`` with a Taylor series near 0."""
    x = np.asarray(x, dtype=float)
    x2 = x * x
    small = np.abs(x) < 0.1
    series = 1 + x2 / 6 * (1 + x2 / 20 * (1 + x2 / 42 * (1 + x2 / 72 * (1 + x2 / 110))))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(small, series, np.sinh(x) / np.where(small, 1.0, x))


def _moments(w: np.ndarray, mmax: int):
    """``C_m = int_0^1 u^m cosh(w u) du`` and ``S_m = int_0^1 u^m sinh(w u) du``.

    Power series (all terms positive, no cancellation) for ``|w| <= 20``,
    upward recursion (stable for ``|w| > m``) above.  Returns arrays of
    shape ``(mmax + 1,) + w.shape``.
    """
    aw = np.abs(w)
    sgn = np.where(w < 0, -1.0, 1.0)
    C = np.zeros((mmax + 1,) + w.shape)
    S = np.zeros((mmax + 1,) + w.shape)
    small = aw <= 20.0
    if np.any(small):
        ws = aw[small]
        terms = 60
        m = np.arange(mmax + 1)[:, None]
        term_c = np.ones_like(ws)          # w^(2j)/(2j)!
        term_s = ws.copy()                 # w^(2j+1)/(2j+1)!
        Cs = np.zeros((mmax + 1,) + ws.shape)
        Ss = np.zeros((mmax + 1,) + ws.shape)
        for j in range(terms):
            Cs += term_c / (m + 2 * j + 1)
            Ss += term_s / (m + 2 * j + 2)
            term_c = term_c * ws * ws / ((2 * j + 1) * (2 * j + 2))
            term_s = term_s * ws * ws / ((2 * j + 2) * (2 * j + 3))
        C[:, small] = Cs
        S[:, small] = Ss
    big = ~small
    if np.any(big):
        wb = aw[big]
        ch, sh = np.cosh(wb), np.sinh(wb)
        Cb = np.zeros((mmax + 1,) + wb.shape)
        Sb = np.zeros((mmax + 1,) + wb.shape)
        Cb[0] = sh / wb
        Sb[0] = (ch - 1.0) / wb
        for m in range(1, mmax + 1):
            Cb[m] = (sh - m * Sb[m - 1]) / wb
            Sb[m] = (ch - m * Cb[m - 1]) / wb
        C[:, big] = Cb
        S[:, big] = Sb
    return C, S * sgn


def _screw_coefficients(phi: np.ndarray, w: np.ndarray):
    """Stable ``I1, I2/phi, h`` for ``z = w + i phi``.

    ``I1 + i I2 = sinh(z)/z = int_0^1 cosh(z u) du`` and
    ``h = (cos(phi) sinhc(w) - I1) / phi^2``.
    """
    phi = np.asarray(phi, dtype=float)
    w = np.asarray(w, dtype=float)
    I1 = np.empty(np.broadcast_shapes(phi.shape, w.shape))
    I2p = np.empty_like(I1)
    h = np.empty_like(I1)
    phi, w = np.broadcast_to(phi, I1.shape), np.broadcast_to(w, I1.shape)
    small = phi < 0.25
    if np.any(small):
        ps, ws = phi[small], w[small]
        K = 9
        C, S = _moments(ws, 2 * K + 1)
        p2 = ps * ps
        i1 = np.zeros_like(ps)
        i2 = np.zeros_like(ps)
        hh = np.zeros_like(ps)
        fact_even = 1.0   # (2k)!
        fact_odd = 1.0    # (2k+1)!
        pk = np.ones_like(ps)   # phi^(2k)
        for k in range(K):
            if k > 0:
                fact_even *= (2 * k - 1) * (2 * k)
                fact_odd *= (2 * k) * (2 * k + 1)
            sgn = -1.0 if k % 2 else 1.0
            i1 += sgn * pk * C[2 * k] / fact_even
            i2 += sgn * pk * S[2 * k + 1] / fact_odd
            if k > 0:
                # term phi^(2k-2) (C0 - C_2k) (-1)^k / (2k)!
                hh += sgn * pk_prev * (C[0] - C[2 * k]) / fact_even
            pk_prev = pk
            pk = pk * p2
        I1[small], I2p[small], h[small] = i1, i2, hh
    big = ~small
    if np.any(big):
        pb, wb = phi[big], w[big]
        z = wb + 1j * pb
        shz = np.sinh(z) / z
        I1[big] = shz.real
        I2p[big] = shz.imag / pb
        h[big] = (np.cos(pb) * sinhc(wb) - shz.real) / (pb * pb)
    return I1, I2p, h


# ------------------------------------------------------------ constructors
def _dual_vec_to_spatial_bivector(s: np.ndarray, out: np.ndarray):
    """Write ``s I3`` (= s1 e23 + s2 e31 + s3 e12) into ``out``."""
    out[..., _E23] = s[..., 0]
    out[..., _E13] = -s[..., 1]
    out[..., _E12] = s[..., 2]


def bivector(s=None, t=None, omega=None) -> Multivector:
    """The generator ``B = S + t n + omega N`` with ``S = s I3``.

    Parameters
    ----------
    s : array_like (..., 3), optional
        Dual vector of the spatial part: ``S = s I3 = phi P`` with
        ``phi = |s|`` and ``P = (s/|s|) I3``.
    t : array_like (..., 3), optional
        The spatial vector multiplying ``n``.
    omega : array_like (...), optional
        Coefficient of ``N = e ebar``.

    Examples
    --------
    >>> print(bivector(s=[0, 0, 0.5], t=[1.0, 0, 0]))
    0.5 e12 + 1 e14 + 1 e15
    """
    parts = [np.asarray(v, dtype=float) for v in (s, t) if v is not None]
    shape = np.broadcast_shapes(*[p.shape[:-1] for p in parts],
                                *([np.shape(omega)] if omega is not None else []))
    d = np.zeros(shape + (32,))
    if s is not None:
        _dual_vec_to_spatial_bivector(np.broadcast_to(np.asarray(s, float), shape + (3,)), d)
    if t is not None:
        t = np.broadcast_to(np.asarray(t, float), shape + (3,))
        d[..., _EI4] = t
        d[..., _EI5] = t
    if omega is not None:
        d[..., _E45] = omega
    return Multivector(G41, d)


def bivector_parts(B: Multivector):
    """Split a generator ``B = S + t n + omega N`` into ``(s, t, omega)``.

    ``s`` is the dual vector of the spatial bivector (``S = s I3``).  The
    ``e_i ^ nbar`` part, which a displacement/dilation generator does not have,
    is ignored.
    """
    d = B.data
    s = np.stack([d[..., _E23], -d[..., _E13], d[..., _E12]], axis=-1)
    t = 0.5 * (d[..., _EI4] + d[..., _EI5])
    return s, t, d[..., _E45].copy()


def rotation(axis, angle) -> Multivector:
    """Rotation rotor ``R = exp(-angle P/2)``, ``P = a I3`` (eq. 3).

    Rotates by ``angle`` right-handedly about the unit axis ``a``
    (anticlockwise in the plane ``P``).  Batched over ``axis (..., 3)`` and
    ``angle (...)``.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga.conformal import up, down
    >>> R = rotation([0, 0, 1.0], np.pi / 2)
    >>> np.round(down(R.sandwich(up([1.0, 0, 0]))), 12) + 0.0
    array([0., 1., 0.])
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    angle = np.asarray(angle, dtype=float)
    shape = np.broadcast_shapes(a.shape[:-1], angle.shape)
    d = np.zeros(shape + (32,))
    d[..., 0] = np.cos(angle / 2)
    _dual_vec_to_spatial_bivector(-np.sin(angle / 2)[..., None] * a, d)
    return Multivector(G41, d)


def translation(a) -> Multivector:
    """Translation rotor ``T_a = 1 + n a / 2`` (§1.2): ``F(x) -> F(x + a)``.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga.conformal import up, down
    >>> down(translation([1.0, 2.0, 3.0]).sandwich(up(np.zeros(3))))
    array([1., 2., 3.])
    """
    a = np.asarray(a, dtype=float)
    a_mv = G41.vector(np.concatenate([a, np.zeros(a.shape[:-1] + (2,))], axis=-1))
    return 1.0 + (n * a_mv) * 0.5


def dilation(alpha) -> Multivector:
    """Dilation rotor ``D_alpha = exp(alpha e ebar / 2)`` (§1.2).

    ``D F(x) ~D`` is a multiple of ``F(exp(-alpha) x)``: scaling by ``s``
    is ``dilation(-log(s))``.

    Examples
    --------
    >>> import numpy as np
    >>> from raycga.cga.conformal import up, down
    >>> down(dilation(-np.log(2.0)).sandwich(up([1.0, 2.0, 3.0])))
    array([2., 4., 6.])
    """
    alpha = np.asarray(alpha, dtype=float)
    d = np.zeros(alpha.shape + (32,))
    d[..., 0] = np.cosh(alpha / 2)
    d[..., _E45] = np.sinh(alpha / 2)
    return Multivector(G41, d)


#: The versor of the inversion ``F(x) -> e F(x) e`` (§1.2).
inversion = e


def invert(X: Multivector) -> Multivector:
    """Inversion in the unit sphere, ``X -> e X e`` (§1.2); ``x -> x / x^2``.

    Examples
    --------
    >>> from raycga.cga.conformal import up, down
    >>> down(invert(up([2.0, 0, 0]))) + 0.0
    array([0.5, 0. , 0. ])
    """
    return e * X * e


# --------------------------------------------------------------- exp / ell
def rotor_exp(B: Multivector) -> Multivector:
    """Closed-form ``exp(B)`` of a generator ``B = phi P + t n + omega N``.

    §2.1 for ``omega = 0``::

        exp(B) = [cos phi + sin phi P][1 + t_perp n] + sinc(phi) t_par n

    and the dilation form of §3.4 otherwise (with the misprint noted in the
    module docstring corrected).  Evaluated through ``s = phi a`` (``P = a
    I3``) without normalising ``P``, so ``phi = 0`` (pure translation or
    dilation) and ``phi`` near ``pi`` need no special cases.

    Parameters
    ----------
    B : Multivector
        Bivectors of the form above (batch shape ``(...)``); any
        ``e_i ^ nbar`` component is ignored.

    Returns
    -------
    Multivector
        Rotors ``R`` with ``R ~R = 1``.

    Examples
    --------
    >>> import numpy as np
    >>> R = rotor_exp(bivector(t=[-0.5, 0, 0]))  # exp(t n) = 1 + t n = T_{-2t}
    >>> bool(np.allclose(R.data, translation([1.0, 0, 0]).data))
    True
    """
    s, t, w = bivector_parts(B)
    phi = np.sqrt(np.sum(s * s, axis=-1))
    c = np.cos(phi)
    sc = sinc(phi)
    chw, shw = np.cosh(w), np.sinh(w)
    shcw = sinhc(w)
    I1, I2p, h = _screw_coefficients(phi, w)
    ts = np.sum(t * s, axis=-1)
    d = np.zeros(B.shape + (32,))
    d[..., 0] = c * chw
    _dual_vec_to_spatial_bivector((sc * chw)[..., None] * s, d)
    d[..., _E45] = c * shw
    # (sin phi sinh w) P N  ->  e_ij45 with the spatial bivector sc*shw*S
    q = (sc * shw)[..., None] * s
    d[..., _E2345] = q[..., 0]
    d[..., _E1345] = -q[..., 1]
    d[..., _E1245] = q[..., 2]
    # n-vector: u = I1 t + h (t.s) s + (I2/phi) s x t   (coefficient of u n)
    u = I1[..., None] * t + (h * ts)[..., None] * s + I2p[..., None] * np.cross(s, t)
    d[..., _EI4] = u
    d[..., _EI5] = u
    # 4-vector: sin(phi) sinhc(w) (a.t) I3 n = sinc(phi) sinhc(w) (s.t) I3 n
    w4 = sc * shcw * ts
    d[..., _E1234] = w4
    d[..., _E1235] = w4
    return Multivector(G41, d)


def rotor_log(R: Multivector, shortest: bool = True) -> Multivector:
    """The paper's ``ell(R)``: the generator ``B`` with ``exp(B) = R``.

    Inverse of :func:`rotor_exp` for displacement rotors (Theorem 1) and
    displacement-with-dilation rotors (§3.4).  ``R`` is first normalised to
    ``R ~R = 1``.  The rotation angle is ``phi = atan2(|S(<R>_2)|, <R>_0)``
    (never an ``acos``).  ``R`` and ``-R`` are the same motion; by default
    (``shortest=True``) the generator of the one with ``<R>_0 >= 0`` is
    returned (``phi <= pi/2``, rotation angle ``psi <= pi``), so
    ``exp(ell(R)) = +-R`` and §3.1's interpolation ``exp(lam ell(R2 ~R1)) R1``
    is exactly SLERP with eq. (4)'s sign choice.  With ``shortest=False``
    ``phi`` is in ``[0, pi]`` and ``exp(ell(R)) = R`` with its sign (at
    ``phi = pi`` exactly with no spatial bivector part the plane is chosen
    perpendicular to the translation).

    For a pure rotation ``R = q0 - q . (e23, e31, e12)`` this is the
    quaternion logarithm: ``ell(R) = -phi (q/|q|) I3`` with
    ``phi = atan2(|q|, q0)`` (of ``q`` or, by default, of ``-q`` when
    ``q0 < 0``).

    Parameters
    ----------
    R : Multivector
        Displacement rotors, optionally times dilations.
    shortest : bool
        Return ``ell(-R)`` where ``<R>_0 < 0`` (default).  The exact-sign
        generator (``False``) is ill-conditioned near ``R = -1`` with a
        translation: its in-plane translation has size ``|t| / sinc(phi)``
        (``phi -> pi``), so the float64 rounding of ``B`` itself limits
        ``exp(ell(R))`` to about ``|t| eps / (pi - phi)``; the shortest
        generator is always well conditioned (``sinc(phi) >= 2/pi``).

    Returns
    -------
    Multivector
        Bivectors ``phi P + t n + omega N``.

    Examples
    --------
    >>> import numpy as np
    >>> R = rotation([1.0, 0, 0], 1e-8) * translation([0.0, 3.0, 0])
    >>> bool(np.allclose(rotor_exp(rotor_log(R)).data, R.data, atol=1e-15))
    True
    """
    d = R.data
    if shortest:
        d = d * np.where(d[..., :1] < 0, -1.0, 1.0)
    r0 = d[..., 0]
    sp = np.stack([d[..., _E23], -d[..., _E13], d[..., _E12]], axis=-1)
    rN = d[..., _E45]
    q = np.stack([d[..., _E2345], -d[..., _E1345], d[..., _E1245]], axis=-1)
    u = 0.5 * (d[..., _EI4] + d[..., _EI5])
    w4 = 0.5 * (d[..., _E1234] + d[..., _E1235])
    # normalise: R ~R = r0^2 + |sp|^2 - rN^2 - |q|^2
    k2 = r0 * r0 + np.sum(sp * sp, -1) - rN * rN - np.sum(q * q, -1)
    k = np.sqrt(np.abs(k2))
    r0, rN, w4 = r0 / k, rN / k, w4 / k
    sp, q, u = sp / k[..., None], q / k[..., None], u / k[..., None]

    spn = np.sqrt(np.sum(sp * sp, axis=-1))
    ch = np.hypot(r0, spn)                     # cosh(omega)
    phi = np.arctan2(spn, r0)                  # in [0, pi]
    cphi, sphi = r0 / ch, spn / ch
    has_plane = spn > 0
    # unit axis of the rotation plane; when there is none pick one
    # perpendicular... to the translation (matters only at phi = pi)
    un = np.sqrt(np.sum(u * u, axis=-1))
    fallback = np.where((un > 0)[..., None], u / np.where(un > 0, un, 1.0)[..., None],
                        np.array([0.0, 0.0, 1.0]))
    a = np.where(has_plane[..., None], sp / np.where(has_plane, spn, 1.0)[..., None], fallback)
    shw = rN * cphi + np.sum(q * a, axis=-1) * sphi
    w = np.arcsinh(shw)
    s = phi[..., None] * a
    shcw = sinhc(w)
    I1, I2p, _ = _screw_coefficients(phi, w)
    I2 = I2p * phi
    ua = np.sum(u * a, axis=-1)
    t_a = (cphi * ua + sphi * w4) / shcw
    upar = u - ua[..., None] * a
    den = I1 * I1 + I2 * I2
    den_safe = np.where(den > 0, den, 1.0)
    t_par = (I1[..., None] * upar - I2[..., None] * np.cross(a, upar)) / den_safe[..., None]
    t_par = np.where((den > 0)[..., None], t_par, 0.0)
    t = t_a[..., None] * a + t_par
    return bivector(s=s, t=t, omega=w)


class Screw(NamedTuple):
    """Screw parameters of ``R = exp(psi/2 P + t n / 2)`` (§2.1)."""

    psi: np.ndarray          #: rotation angle (``2 phi``)
    plane: Multivector       #: unit spatial 2-blade ``P`` (``P^2 = -1``), 0 if none
    axis: np.ndarray         #: right-handed rotation axis, ``P = -axis I3`` (0 if none)
    t_perp: np.ndarray       #: component of ``t`` not in the plane of ``P``
    t_par: np.ndarray        #: component of ``t`` in the plane of ``P``
    t_par_prime: np.ndarray  #: ``-sinc(psi/2) t_par (cos(psi/2) - sin(psi/2) P)``
    omega: np.ndarray        #: dilation coefficient (``2x`` that of ``N`` in ``B``)


def screw_parameters(B: Multivector) -> Screw:
    """Screw parameters ``psi, P, t_perp, t_par`` of §2.1 from ``B = ell(R)``.

    With ``B = (psi/2) P + t n / 2`` (the parametrisation of §2.1), the rotor
    ``exp(B)`` acts on points as: translate by ``-t_perp``, rotate by ``psi``
    right-handedly about ``axis`` (``P = -axis I3``: by eq. 3's convention
    ``exp(psi P / 2)`` turns *clockwise* in the plane ``P``), then translate
    by ``t_par_prime = -sinc(psi/2) t_par (cos(psi/2) - sin(psi/2) P)``.
    The tests check this against Euclidean formulas; the paper's wording
    ("translate along t_perp", "rotate by psi in the plane of P") leaves
    these orientations implicit.

    Examples
    --------
    >>> import numpy as np
    >>> sp = screw_parameters(rotor_log(rotation([0, 0, 1.0], 0.5)))
    >>> round(float(sp.psi), 12), sp.axis.round(12) + 0.0
    (0.5, array([0., 0., 1.]))
    """
    s, tB, w = bivector_parts(B)
    phi = np.sqrt(np.sum(s * s, axis=-1))
    has = phi > 0
    a = np.where(has[..., None], s / np.where(has, phi, 1.0)[..., None], 0.0)
    t = 2.0 * tB
    t_perp = np.where(has[..., None], np.sum(t * a, -1)[..., None] * a, t)
    t_par = t - t_perp
    psi = 2.0 * phi
    c, sn = np.cos(psi / 2), np.sin(psi / 2)
    # t_par P = a x t_par for P = a I3 and t_par in the plane
    t_par_prime = -sinc(psi / 2)[..., None] * (c[..., None] * t_par
                                                - sn[..., None] * np.cross(a, t_par))
    P = bivector(s=a)
    return Screw(psi, P, -a, t_perp, t_par, t_par_prime, 2.0 * w)


# ------------------------------------------------------ linear action on R^{4,1}
_VEC = [G41.blade(nm) for nm in ("e1", "e2", "e3", "e4", "e5")]


def versor_matrix(V: Multivector) -> np.ndarray:
    """The 5x5 matrix of ``X -> V X V^{-1}`` on the vector space R^{4,1}.

    Column ``j`` is ``<V e_j ~V>_1 / <V ~V>_0``; a versor acts linearly on
    vectors, so this matrix (built once from five sandwiches) applies it to any
    number of conformal points with one matmul.  (For odd versors, e.g. the
    inversion ``e``, this is ``V X V^{-1}`` without the grade-involution sign.)

    Returns
    -------
    ndarray, shape (..., 5, 5)
    """
    Vr = V.reverse()
    scale = (V * Vr).scalar_part()
    cols = [(V * b * Vr).data[..., 1:6] / scale[..., None] for b in _VEC]
    return np.stack(cols, axis=-1)


# ---------------------------------------- similarities: V = A0 + A1 N + Y n
#
# A versor that fixes the point at infinity (rigid motions, dilations,
# reflections in planes and their products) has no nbar content: written on the
# spatial blades E of G(3) as V = X + Y4 e4 + Y5 e5 + U N (E on the left), it
# has Y4 = Y5 = Y, i.e. V = A0 + A1 N + Y n with A0 = X, A1 = U.  Its action
# on points is an affine map that can be read off these parts without ever
# multiplying the n part by itself (n n = 0 exactly, but in floating point the
# products of two n-part components, of size |c|^2 for a translation c, cancel
# only to eps |c|^2: the round-off of the 5x5 matrix).  With P = A0 + A1 and
# x a spatial vector (derivation in similarity_map):
#
#     S(V x ~V)        = <A0 x ~A0 - A1 x ~A1>_1
#     S(V F(0) ~V)     = -2 <Y ~P>_1
#     -(V F(x) ~V) . n = <~P P^>_0                (the same for every x)
_G3 = Algebra(3, 0)
_SPATIAL = ("1", "e1", "e2", "e3", "e12", "e13", "e23", "e123")


def _times(nm: str, suffix: str) -> int:
    return _ix("e" + suffix if nm == "1" else nm + suffix)


_SX = np.array([_ix(nm) for nm in _SPATIAL])            # E
_S4 = np.array([_times(nm, "4") for nm in _SPATIAL])    # E e4
_S5 = np.array([_times(nm, "5") for nm in _SPATIAL])    # E e5
_S45 = np.array([_times(nm, "45") for nm in _SPATIAL])  # E e4 e5 = E N
_G3_VEC = np.eye(8)[1:4]                                # e1, e2, e3 of G(3)
#: |Y4 - Y5| (the nbar content) up to this fraction of max |V| counts as zero
_FIX_TOL = 1e-13


def _similarity_split(d: np.ndarray):
    """``(A0, A1, Y, dev)`` of component arrays ``d`` (..., 32): ``V = A0 + A1 N
    + Y n + (nbar content)``, ``dev = max |Y4 - Y5|`` (0 iff ``V`` has no
    ``nbar`` content)."""
    y4, y5 = d[..., _S4], d[..., _S5]
    return d[..., _SX], d[..., _S45], 0.5 * (y4 + y5), np.max(np.abs(y4 - y5), axis=-1)


def _similarity_from_parts(A0, A1, Y, scale: float = 1.0):
    """``(A, b)`` with ``x -> A x + b`` the action of ``V = A0 + A1 N + Y n``."""
    g3 = _G3
    rev = g3.reverse_signs
    P = A0 + A1
    w = np.sum(P * P * g3.involute_signs, axis=-1)          # <~P P^>_0
    A0r, A1r = A0 * rev, A1 * rev
    cols = []
    for ej in _G3_VEC:
        col = (g3.product(g3.product(A0, ej), A0r) - g3.product(g3.product(A1, ej), A1r))
        cols.append(col[..., 1:4])
    L = np.stack(cols, axis=-1)
    t = g3.product(Y, P * rev)[..., 1:4] * (-2.0 * float(scale))
    with np.errstate(divide="ignore", invalid="ignore"):
        # + 0.0: no negative zeros (of -2 <Y ~P> where Y has no such part)
        return L / w[..., None, None] + 0.0, t / w[..., None] + 0.0


def similarity_map(V: Multivector, scale: float = 1.0):
    """The affine map ``x -> A x + b`` of a versor that fixes the point at infinity.

    ``down(V up(x) ~V) = A x + b`` for rigid motions, dilations, reflections in
    planes and their products (any ``V`` with ``V n ~V`` a multiple of
    ``n``), read off the versor's components in closed form.  Writing ``V =
    A0 + A1 N + Y n`` with ``A0, A1, Y`` in the spatial algebra G(3) (``N =
    e ebar``; a versor fixes ``n`` iff it has no ``nbar`` part) and ``P = A0
    + A1``, the identities ``n n = 0``, ``n N = n = -N n``, ``n a = a^ n``,
    ``F(0) a = a^ F(0)`` (``a`` spatial, ``^`` the grade involution) and
    ``n F(0) = N - 1`` give::

        S(V x ~V)        = <A0 x ~A0 - A1 x ~A1>_1      (x spatial)
        S(V F(0) ~V)     = -(Y ~P + P ~Y) = -2 <Y ~P>_1
        -(V F(x) ~V) . n = -F(0) . (~V n V) = <~P P^>_0 = w

    (the ``x^2 n / 2`` part of ``F(x)`` maps to a multiple of ``n``, which has
    no spatial part and ``n . n = 0``), so ``A = <A0 (.) ~A0 - A1 (.) ~A1>_1 /
    w`` and ``b = -2 scale <Y ~P>_1 / w``.  Nothing multiplies the ``n`` part
    by itself, so for ``V = T_c R_Q D`` the result has the rounding of the
    rotor's own components: ``A = s Q`` to ``eps max(s, 1/s)`` relative
    whatever ``c``, and ``b = c`` to ``eps max(s, 1/s) |c|`` (``cosh`` and
    ``sinh`` of the dilation are stored apart; the 5x5 matrix,
    :func:`versor_matrix`, has entries of size ``|c|^2`` and loses ``eps
    |c|^2``).

    Parameters
    ----------
    V : Multivector
        Versors, batch shape ``(...)``.
    scale : float
        Length scale of eq. (5).

    Returns
    -------
    A : ndarray (..., 3, 3)
    b : ndarray (..., 3)

    Raises
    ------
    ValueError
        If some ``V`` does not fix the point at infinity (a transversion, an
        inversion): its action is not affine.

    Examples
    --------
    >>> import numpy as np
    >>> A, b = similarity_map(translation([1e6, 0, 0]) * rotation([0, 0, 1.0], np.pi / 2)
    ...                       * dilation(-np.log(2.0)))
    >>> np.round(A, 12) + 0.0, b
    (array([[ 0., -2.,  0.],
           [ 2.,  0.,  0.],
           [ 0.,  0.,  2.]]), array([1000000.,       0.,       0.]))
    """
    d = V.data
    A0, A1, Y, dev = _similarity_split(d)
    if np.any(dev > _FIX_TOL * np.max(np.abs(d), axis=-1)):
        raise ValueError("similarity_map: the versor does not fix the point at infinity "
                         "(it has an nbar part: a transversion or an inversion), its action "
                         "is not affine")
    return _similarity_from_parts(A0, A1, Y, scale)


_NPART = np.zeros(32, dtype=bool)
_NPART[_S4] = _NPART[_S5] = True


def similarity_product(U: Multivector, V: Multivector) -> Multivector:
    """The geometric product ``U V`` of versors that fix the point at infinity,
    without the round-off of their translation parts multiplied together.

    With ``U = U0 + Y n`` and ``V = V0 + Z n`` (``U0, V0`` without ``n`` part,
    :func:`similarity_map`), ``(Y n)(Z n) = Y Z^ n n = 0``, so ``U V = U0 V0 +
    U0 (Z n) + (Y n) V0`` exactly.  The plain product forms the ``|c_U| |c_V|``
    products of the two translation parts and lets them cancel, to ``eps |c_U|
    |c_V|``: the rotation part of ``T_c2 R2 ~(T_c1 R1)`` (the relative motion of
    two poses far from the origin) then carries an error ``eps |c|^2``.  Here
    every part has the rounding of what it is made of.  Versors with an
    ``nbar`` part (inversions, transversions) get the plain product.

    Examples
    --------
    >>> import numpy as np
    >>> R1 = translation([1e7, 0, 0]) * rotation([0, 0, 1.0], 0.3)
    >>> R2 = translation([1e7, 1.0, 0]) * rotation([0, 0, 1.0], 0.5)
    >>> A, b = similarity_map(similarity_product(R2, R1.reverse()))
    >>> bool(abs(A[0, 0] - np.cos(0.2)) < 1e-15)
    True
    """
    a, b = U.data, V.data
    da, db = _similarity_split(a)[3], _similarity_split(b)[3]
    if (np.any(da > _FIX_TOL * np.max(np.abs(a), axis=-1))
            or np.any(db > _FIX_TOL * np.max(np.abs(b), axis=-1))):
        return U * V

    def split(d):
        dn = np.zeros_like(d)
        dn[..., _S4] = dn[..., _S5] = 0.5 * (d[..., _S4] + d[..., _S5])
        return np.where(_NPART, 0.0, d), dn

    a0, an = split(a)
    b0, bn = split(b)
    g = G41.product
    return Multivector(G41, g(a0, b0) + g(a0, bn) + g(an, b0))


def apply_to_points(V: Multivector, x, scale: float = 1.0) -> np.ndarray:
    """``down(V up(x) ~V)`` for a batch of Euclidean points.

    A versor that fixes the point at infinity (rigid motions, dilations,
    reflections in planes: ``V n ~V`` a multiple of ``n``) acts as the affine
    map of :func:`similarity_map`, evaluated from the versor's components;
    a single such ``V`` is one ``(3, 3) @ (3, N)`` matmul plus a translation,
    a batch of them one per point, with the same accuracy (about ``eps (|x|
    max(s, 1/s) s + |c|)`` for ``V = T_c R_Q D`` of scale ``s``, whatever
    ``|c|``).  Any other versor (inversions, transversions) goes through the
    5x5 matrix of :func:`versor_matrix`, with ``up``, the matrix and ``down``
    folded into one map of ``(x, x^2, 1)``.

    Parameters
    ----------
    V : Multivector
        A single versor (rotor, dilation, inversion, ...) or a batch
        broadcastable against ``x[..., 0]``.
    x : array_like, shape (..., 3)
    scale : float
        Length scale of eq. (5).

    Examples
    --------
    >>> import numpy as np
    >>> R = translation([0.0, 0, 1.0]) * rotation([0, 0, 1.0], np.pi)
    >>> np.round(apply_to_points(R, [[1.0, 0, 0], [0, 2.0, 0]]), 12) + 0.0
    array([[-1.,  0.,  1.],
           [ 0., -2.,  1.]])
    """
    x = np.asarray(x, dtype=float)
    d = V.data
    A0, A1, Yn, dev = _similarity_split(d)
    fixes = dev <= _FIX_TOL * np.max(np.abs(d), axis=-1)
    if d.ndim == 1:
        if fixes:
            A, b = _similarity_from_parts(A0, A1, Yn, scale)
            # As (3, 3) @ (3, N): OpenBLAS runs an (N, 3) @ (3, 3) product (inner
            # dimension 3) up to 30x slower, and erratically so on a busy machine.
            Y = A @ x.reshape(-1, 3).T
            Y += b[:, None]
            return Y.T.reshape(x.shape)
        return _apply_general(V, x, scale)
    if not np.any(fixes):
        return _apply_general(V, x, scale)
    A, b = _similarity_from_parts(A0, A1, Yn, scale)
    out = np.einsum("...ij,...j->...i", A, x) + b
    if not np.all(fixes):
        out = np.where(fixes[..., None], out, _apply_general(V, x, scale))
    return out


def _apply_general(V: Multivector, x: np.ndarray, scale: float) -> np.ndarray:
    """``down(V up(x) ~V)`` through the 5x5 matrix (any versor)."""
    M = versor_matrix(V)
    # up(x) = x/scale + (x^2/(2 scale^2)) n - nbar/2, so M up(x) = A x + b x^2 + c
    A = M[..., :, :3] / scale
    b = (M[..., :, 3] + M[..., :, 4]) / (2.0 * scale * scale)
    c = 0.5 * (M[..., :, 4] - M[..., :, 3])
    # down: scale * spatial / (-Y.n), -Y.n = Y5 - Y4
    rows = np.concatenate([A[..., :3, :], (A[..., 4:5, :] - A[..., 3:4, :])], axis=-2)
    bb = np.concatenate([b[..., :3], b[..., 4:5] - b[..., 3:4]], axis=-1)
    cc = np.concatenate([c[..., :3], c[..., 4:5] - c[..., 3:4]], axis=-1)
    if M.ndim == 2:
        Y = (rows @ x.reshape(-1, 3).T).T.reshape(x.shape[:-1] + (4,))   # see above
        Y += np.einsum("...i,...i->...", x, x)[..., None] * bb
        Y += cc
    else:
        Y = (np.einsum("...ij,...j->...i", rows, x)
             + np.einsum("...i,...i->...", x, x)[..., None] * bb + cc)
    return scale * Y[..., :3] / Y[..., 3:4]


# ----------------------------------------------------------- quaternions
def rotor_to_quaternion(R: Multivector) -> np.ndarray:
    """Hamilton quaternion ``(w, x, y, z)`` of the rotation part of ``R``.

    ``R = q0 - qx e23 - qy e31 - qz e12`` rotates like ``q v q*`` (so
    ``rotation(a, th)`` maps to ``(cos th/2, sin th/2 a)``).
    """
    d = R.data
    return np.stack([d[..., 0], -d[..., _E23], d[..., _E13], -d[..., _E12]], axis=-1)


def quaternion_to_rotor(q) -> Multivector:
    """Inverse of :func:`rotor_to_quaternion` (pure rotation rotor)."""
    q = np.asarray(q, dtype=float)
    d = np.zeros(q.shape[:-1] + (32,))
    d[..., 0] = q[..., 0]
    _dual_vec_to_spatial_bivector(-q[..., 1:], d)
    return Multivector(G41, d)


def rotor_from_matrix(M) -> Multivector:
    """Rotor of a rigid transform given as a 3x3 rotation or 4x4 affine matrix.

    ``x -> M[:3,:3] x + M[:3,3]`` becomes ``R = T_t R_rot``.  The rotation is
    converted with Shepperd's method (largest-pivot branch, no ``acos``).
    Batched over leading axes.
    """
    M = np.asarray(M, dtype=float)
    Rm = M[..., :3, :3]
    t = M[..., :3, 3] if M.shape[-1] == 4 else np.zeros(M.shape[:-2] + (3,))
    tr = np.trace(Rm, axis1=-2, axis2=-1)
    cand = np.stack([
        np.stack([1 + tr, Rm[..., 2, 1] - Rm[..., 1, 2], Rm[..., 0, 2] - Rm[..., 2, 0],
                  Rm[..., 1, 0] - Rm[..., 0, 1]], -1),
        np.stack([Rm[..., 2, 1] - Rm[..., 1, 2], 1 + 2 * Rm[..., 0, 0] - tr,
                  Rm[..., 0, 1] + Rm[..., 1, 0], Rm[..., 0, 2] + Rm[..., 2, 0]], -1),
        np.stack([Rm[..., 0, 2] - Rm[..., 2, 0], Rm[..., 0, 1] + Rm[..., 1, 0],
                  1 + 2 * Rm[..., 1, 1] - tr, Rm[..., 1, 2] + Rm[..., 2, 1]], -1),
        np.stack([Rm[..., 1, 0] - Rm[..., 0, 1], Rm[..., 0, 2] + Rm[..., 2, 0],
                  Rm[..., 1, 2] + Rm[..., 2, 1], 1 + 2 * Rm[..., 2, 2] - tr], -1),
    ], axis=-2)
    diag = np.stack([tr, Rm[..., 0, 0], Rm[..., 1, 1], Rm[..., 2, 2]], -1)
    k = np.argmax(diag, axis=-1)
    qv = np.take_along_axis(cand, k[..., None, None], axis=-2)[..., 0, :]
    qv = qv / np.linalg.norm(qv, axis=-1, keepdims=True)
    return translation(t) * quaternion_to_rotor(qv)

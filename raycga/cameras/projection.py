"""Exact forward projection: the pixel(s) at which a rig sees a 3-D point.

A :class:`~raycga.cameras.TracedRig` sees a point ``X`` at every *reflection
point* ``p`` of its mirror sheet: a point that the camera ray reaches and at
which the reflected ray, ``reflect(a, n)`` for the unit camera-ray direction
``a`` and the mirror normal ``n``, points at ``X``.  By Fermat's principle
these are the critical points of the path length ``|p - c| + |X - p|`` over the
sheet (``c`` the pinhole), less the straight passages ``X - p`` parallel to
``a``.  :func:`project` finds all of them in float64 and says which are seen;
for a :class:`~raycga.cameras.UnifiedCamera` (a central rig) it is the unified
model's own projection, in the same record.

The mirror points are found as unit directions ``y`` from the focus, ``p =
ell y / (1 - alpha y_z)`` (the conic transform of the unit sphere), in two
ways:

*Symmetric rigs*: a camera on the mirror axis (a pinhole at ``(0, 0, z_c)``,
or an orthographic camera looking along it), any ``alpha``; and the sphere
(``alpha = 0``) with any camera.  The normal at a mirror point lies in the
plane through the symmetry axis (the mirror axis; for the sphere the line
through the centre and the pinhole, or through the centre along the
orthographic direction) and the point, so the incident ray, the normal and
the reflected ray all lie in that plane, and so does ``X``: the reflection
points of ``X`` lie in the plane through the symmetry axis and ``X``.  In that
plane the profile is the conic ``rho = 2 ell t / D, z = ell (t^2 - 1) / D, D
= (1 + alpha) + (1 - alpha) t^2`` with ``t = tan((pi - theta') / 2)``
(``theta'`` the polar angle from the symmetry axis, signed across it), and the
reflection condition, that the reflection of the camera ray about the normal
``m = (2 t, (1 - alpha) t^2 - (1 + alpha))`` is collinear with ``X - p``, is a
polynomial in ``t``::

    F(t) = X_z Q1(t) - X_rho Q2(t) + Q0(t),

of degree 8 for a pinhole (5 for the paraboloid) and 6 for the orthographic
camera (2 for the paraboloid: the para-catadioptric rig), ``Q0, Q1, Q2``
fixed by the rig; for the sphere ``F`` is ``(1 + t^2)^2`` times Alhazen's
quartic.  Its real roots are eigenvalues of its companion matrix (batched over
the points; in ``t`` or in ``1 / t``, whichever end of the polynomial is
larger).  Every reflection point is a root, so the solutions are complete (but
for the hyperboloid's points within ``1 - alpha y_z <= 1e-6`` of its
asymptotes, where ``F`` has spurious roots; a point on the symmetry axis has
a ring of solutions, of which those in one plane through the axis are
returned).

*General rigs*: a pinhole off the axis of a conic that is not a sphere (the
``displaced`` rigs), or an orthographic camera oblique to the axis.  Seeds are
the local minima of the misfit, the angle between the reflected direction at
``p`` and ``X - p``, over a grid of ``48 x 96`` directions ``(theta, phi)``
covering the sheet (the best 24 per point), and the mirror point towards ``X``
from the focus (for a point next to the mirror).  This finds every reflection
point whose basin of attraction holds a seed: in the tests, every visible
point's traced pixel; against a grid four times finer with 96 seeds, the same
solutions for 7000 random points on seven rigs but one, of a pair of reflection
points about to merge (closer than the grid's spacing).

Both are then polished by Gauss-Newton on ``R = reflect(a, n) - (X - p) / |X
- p|`` over the unit sphere of directions ``y`` (steps in the tangent plane,
analytic Jacobian, a backtracking line search), to float64 round-off, and
classified (a solution found from several seeds counts once):

- ``valid``: on the focus's sheet, ``|R| <= 1e-9`` (the law of reflection
  with ``X`` in front along the reflected ray), and for a pinhole the mirror
  point in front of the camera;
- ``visible``: valid, the mirror point in the patch ``theta_min..theta_max``,
  the camera ray's first hit on the sheet, the reflected ray not meeting the
  patch again, and the pixel inside the image: exactly the pixels to which
  the ``catadioptric`` sensor and :meth:`TracedRig.trace` give a ray (they
  black out a pixel whose reflected ray meets the patch again anywhere).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as npoly

from ..geometry.mirror import ConicMirror
from .traced import TracedRig
from .unified import UnifiedCamera

__all__ = ["Projection", "project"]

_EZ = np.array([0.0, 0.0, 1.0])
#: (theta, phi) directions of the seeding grid of the general rigs, and its seeds per point
_GRID = (48, 96)
_SEEDS = 24
#: most Gauss-Newton steps from the polynomial's roots and from the grid's seeds
_POLISH = (8, 30)
#: largest |R| of a valid solution, and the distance of directions that are one solution
_LAW_TOL = 1e-9
_SAME = 1e-7
#: points per block of the seeding grid's misfit (memory)
_BLOCK = 128


@dataclass(frozen=True)
class Projection:
    """The pixels at which a rig sees points: ``K`` solution slots per point.

    Slots are ordered valid first, among them visible first, then by the
    polar angle ``theta`` of the mirror point (ascending); the slots after the
    valid ones hold NaN and ``False``.

    Attributes
    ----------
    pixels : ndarray, shape (N, K, 2)
        Continuous pixel coordinates (NaN where no solution).
    valid : ndarray of bool, shape (N, K)
        A reflection point on the mirror sheet (module notes).
    visible : ndarray of bool, shape (N, K)
        Valid and seen: in the patch, first hit, not blocked, in the image.
    mirror_points : ndarray, shape (N, K, 3)
        The reflection points, local frame (NaN where no solution).
    count : ndarray of int, shape (N,)
        The number of valid solutions found (more than ``K`` if
        ``max_solutions`` cut them).
    """

    pixels: np.ndarray
    valid: np.ndarray
    visible: np.ndarray
    mirror_points: np.ndarray
    count: np.ndarray


def project(rig, points_world, *, max_solutions=None) -> Projection:
    """Project world points through a rig: every pixel that sees each point.

    Parameters
    ----------
    rig : TracedRig or UnifiedCamera
        A traced rig (any camera and conic; the exact reflection points,
        module notes) or a unified camera (a central rig: its
        :meth:`~raycga.cameras.UnifiedCamera.project`, one solution, the one
        through the viewpoint; inside an ellipsoid a point is also on the
        reflected ray of the opposite direction before it reaches the focus,
        which a TracedRig of the rig returns as well).
    points_world : array_like, shape (..., 3)
    max_solutions : int, optional
        Solution slots per point ``K`` (default: as many as the most found,
        at least 1).

    Returns
    -------
    Projection
        Its arrays broadcast like numpy: ``pixels`` (..., K, 2), ``valid`` and
        ``visible`` (..., K), ``mirror_points`` (..., K, 3), ``count`` (...)
        for points (..., 3) (the shapes of the class's docstring for (N, 3)).

    Examples
    --------
    A sphere seen from below its centre: a point on the side has two reflection
    points in its meridian plane, the visible one on the near side.

    >>> rig = TracedRig(0.0, 1.0, (64, 64), f=40.0, camera_position=[0.0, 0.0, -4.0],
    ...                 look=1, theta_min=100.0)
    >>> pr = project(rig, [[3.0, 0.0, -1.0]])
    >>> pr.count.tolist(), pr.visible.tolist()
    ([2], [[True, False]])
    >>> o, d, ok = rig.local_rays(pr.pixels[0, :1])
    >>> bool(ok[0]), float(np.linalg.norm(np.cross([3.0, 0.0, -1.0] - o[0], d[0]))) < 1e-12
    (True, True)
    """
    P = np.asarray(points_world, dtype=np.float64)
    if P.ndim == 0 or P.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3) (got {P.shape})")
    batch = P.shape[:-1]
    if max_solutions is not None and int(max_solutions) < 1:
        raise ValueError(f"max_solutions must be at least 1 (got {max_solutions})")
    flat = _project_flat(rig, P.reshape(-1, 3), max_solutions)
    return Projection(pixels=flat.pixels.reshape(batch + flat.pixels.shape[1:]),
                      valid=flat.valid.reshape(batch + flat.valid.shape[1:]),
                      visible=flat.visible.reshape(batch + flat.visible.shape[1:]),
                      mirror_points=flat.mirror_points.reshape(batch + flat.mirror_points.shape[1:]),
                      count=flat.count.reshape(batch))


def _project_flat(rig, P, max_solutions) -> Projection:
    """:func:`project` of points (N, 3)."""
    if isinstance(rig, UnifiedCamera):
        return _project_unified(rig, P, 1 if max_solutions is None else int(max_solutions))
    if not isinstance(rig, TracedRig):
        raise TypeError(f"rig must be a TracedRig or a UnifiedCamera (got {type(rig).__name__})")
    X = rig.points_to_local(P)
    centre, a = _camera(rig)
    axis = _symmetry_axis(rig, centre, a)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if axis is not None:
            y = _polish(rig, X, _meridian_seeds(rig, X, centre, a, axis), centre, a, _POLISH[0])
        else:
            y = _polish(rig, X, _grid_seeds(rig, X, centre, a), centre, a, _POLISH[1])
        p, px, res, valid, visible = _classify(rig, X, y, centre, a)
    return _pack(rig, y, p, px, res, valid, visible, max_solutions)


# ---------------------------------------------------------------- the camera

def _camera(rig):
    """``(centre, direction)``: the pinhole (local) and ``None``, or ``None``
    and the orthographic camera's unit ray direction (local)."""
    if rig.orthographic:
        return None, rig.camera_rays(rig.c[None])[1][0]
    return rig.camera_position, None


def _symmetry_axis(rig, centre, a):
    """Unit axis of the plane of the reflection points (symmetric rigs), else ``None``."""
    v = a if centre is None else centre
    if rig.alpha == 0.0:                  # the sphere: the line through the centre and the camera
        nv = float(np.linalg.norm(v))
        return v / nv if nv > 0.0 else _EZ
    tol = 1e-12 * max(rig.ell, float(np.linalg.norm(v)))
    return _EZ if float(np.hypot(v[0], v[1])) <= tol else None


# ---------------------------------------------------------------- the reflection

def _reflection(rig, y, centre, a):
    """Mirror point ``p``, unit camera-ray direction, unit normal and reflected
    direction at unit direction(s) ``y`` from the focus."""
    q = 1.0 - rig.alpha * y[..., 2]
    p = rig.ell * y / q[..., None]
    if centre is None:
        ah = np.broadcast_to(a, p.shape)
    else:
        A = p - centre
        ah = A / np.linalg.norm(A, axis=-1, keepdims=True)
    g = y - rig.alpha * _EZ
    n = g / np.linalg.norm(g, axis=-1, keepdims=True)
    b = ah - 2.0 * np.sum(ah * n, axis=-1, keepdims=True) * n
    return p, ah, n, b


def _residual(rig, X, y, centre, a, jacobian=True):
    """``R = reflect(a, n) - (X - p) / |X - p|`` at directions ``y`` (..., 3)
    and (``jacobian``) its Jacobian ``dR / dy`` (..., 3, 3)."""
    al, ell = rig.alpha, rig.ell
    I3 = np.eye(3)
    q = 1.0 - al * y[..., 2]
    p, ah, n, b = _reflection(rig, y, centre, a)
    E = X - p
    le = np.linalg.norm(E, axis=-1)
    e = E / le[..., None]
    if not jacobian:
        return b - e
    # dp/dy = ell (I / q + alpha y e_z^T / q^2)
    dp = ell * (I3 / q[..., None, None]
                + al * y[..., :, None] * _EZ[None, :] / (q * q)[..., None, None])
    if centre is None:
        da = np.zeros(dp.shape)
    else:
        la = np.linalg.norm(p - centre, axis=-1)[..., None, None]
        da = (I3 - ah[..., :, None] * ah[..., None, :]) / la @ dp
    lg = np.linalg.norm(y - al * _EZ, axis=-1)[..., None, None]
    dn = (I3 - n[..., :, None] * n[..., None, :]) / lg
    an = np.sum(ah * n, axis=-1)[..., None, None]
    # b = a - 2 (a . n) n
    db = ((I3 - 2.0 * n[..., :, None] * n[..., None, :]) @ da
          - 2.0 * n[..., :, None] * np.einsum("...k,...kj->...j", ah, dn)[..., None, :]
          - 2.0 * an * dn)
    de = -(I3 - e[..., :, None] * e[..., None, :]) / le[..., None, None] @ dp
    return b - e, db - de


def _tangents(y):
    """An orthonormal basis ``(t1, t2)`` of the tangent plane of the unit sphere at ``y``."""
    h = np.eye(3)[np.argmin(np.abs(y), axis=-1)]
    t1 = np.cross(y, h)
    t1 /= np.linalg.norm(t1, axis=-1, keepdims=True)
    return t1, np.cross(y, t1)


def _polish(rig, X, y, centre, a, iterations):
    """Gauss-Newton on ``R`` over the unit sphere from directions ``y`` (N, S, 3;
    NaN: no seed): at most ``iterations`` steps, each the longest of 1, 1/4,
    1/16, 1/64 times the Gauss-Newton step (at most 0.3 rad) that stays on the
    sheet and decreases ``|R|``; a seed stops when none does (at round-off) or
    its step falls below 1e-15."""
    seeded = np.all(np.isfinite(y), axis=-1)
    Xs, y = X[np.nonzero(seeded)[0]], y[seeded]
    active = np.ones(len(y), dtype=bool)
    for _ in range(iterations):
        i = np.flatnonzero(active)
        if i.size == 0:
            break
        y[i], moved = _gauss_newton_step(rig, Xs[i], y[i], centre, a)
        active[i] = moved > 1e-15
    out = np.full(seeded.shape + (3,), np.nan)
    out[seeded] = y
    return out


def _gauss_newton_step(rig, X, y, centre, a):
    """One step of :func:`_polish` for directions ``y`` (M, 3) and points ``X``
    (M, 3): the new directions and the length of the step taken."""
    R, J3 = _residual(rig, X, y, centre, a)
    t1, t2 = _tangents(y)
    j1 = np.einsum("...ij,...j->...i", J3, t1)
    j2 = np.einsum("...ij,...j->...i", J3, t2)
    a11, a12, a22 = np.sum(j1 * j1, -1), np.sum(j1 * j2, -1), np.sum(j2 * j2, -1)
    g1, g2 = np.sum(j1 * R, -1), np.sum(j2 * R, -1)
    mu = 1e-15 * (a11 + a22)
    det = (a11 + mu) * (a22 + mu) - a12 * a12
    step = (-((a22 + mu) * g1 - a12 * g2) / det)[:, None] * t1 \
        + (-((a11 + mu) * g2 - a12 * g1) / det)[:, None] * t2
    size = np.linalg.norm(step, axis=-1)
    step *= np.minimum(1.0, 0.3 / np.where(size > 0, size, 1.0))[:, None]
    r0 = np.linalg.norm(R, axis=-1)
    new, moved = y.copy(), np.zeros(len(y))
    done = np.zeros(len(y), dtype=bool)
    for frac in (1.0, 0.25, 0.0625, 0.015625):
        cand = y + frac * step
        cand /= np.linalg.norm(cand, axis=-1, keepdims=True)
        r = np.linalg.norm(_residual(rig, X, cand, centre, a, jacobian=False), axis=-1)
        ok = ~done & (1.0 - rig.alpha * cand[:, 2] > 0.0) & (r < r0)
        new[ok] = cand[ok]
        moved[ok] = np.linalg.norm(cand[ok] - y[ok], axis=-1)
        done |= ok
    return new, moved


# ---------------------------------------------------------------- seeds

def _meridian_seeds(rig, X, centre, a, axis):
    """Directions (N, deg F, 3) of the real roots of the meridian polynomial
    ``F`` in the plane of ``axis`` and each point (module notes; NaN in unused
    slots)."""
    al, ell = rig.alpha, rig.ell
    Xz = X @ axis
    Xp = X - Xz[:, None] * axis
    Xr = np.linalg.norm(Xp, axis=-1)
    perp = np.cross(axis, np.eye(3)[np.argmin(np.abs(axis))])
    perp /= np.linalg.norm(perp)
    e_rho = np.where((Xr > 0.0)[:, None], Xp / np.where(Xr > 0.0, Xr, 1.0)[:, None], perp)

    mul, add, sub = npoly.polymul, npoly.polyadd, npoly.polysub
    D = np.array([1.0 + al, 0.0, 1.0 - al])
    Nr, Nz = np.array([0.0, 2.0 * ell]), np.array([-ell, 0.0, ell])
    mr, mz = np.array([0.0, 2.0]), np.array([-(1.0 + al), 0.0, 1.0 - al])
    mm = add(mul(mr, mr), mul(mz, mz))
    if centre is None:                          # W = a |m|^2 - 2 (a . m) m, a = (0, a_z)
        am = (a @ axis) * mz
        Wr, Wz = -2.0 * mul(am, mr), sub((a @ axis) * mm, 2.0 * mul(am, mz))
    else:                                       # W = U |m|^2 - 2 (U . m) m, U = C D - N
        Ur, Uz = -Nr, sub((centre @ axis) * D, Nz)
        Um = add(mul(Ur, mr), mul(Uz, mz))
        Wr, Wz = sub(mul(Ur, mm), 2.0 * mul(Um, mr)), sub(mul(Uz, mm), 2.0 * mul(Um, mz))
    Q = [mul(Wr, D), mul(Wz, D), sub(mul(Wz, Nr), mul(Wr, Nz))]
    L = max(len(c) for c in Q)
    Q1, Q2, Q0 = (np.pad(c, (0, L - len(c))) for c in Q)
    coef = Xz[:, None] * Q1 - Xr[:, None] * Q2 + Q0            # (N, L), ascending powers
    coef /= np.max(np.abs(coef), axis=-1, keepdims=True)
    deg = L - 1
    # roots in t where the top coefficient is the larger end, else in s = 1 / t
    flip = np.abs(coef[:, -1]) < np.abs(coef[:, 0])
    c = np.where(flip[:, None], coef[:, ::-1], coef)
    comp = np.zeros((len(X), deg, deg))
    comp[:, np.arange(1, deg), np.arange(deg - 1)] = 1.0
    comp[:, :, -1] = -c[:, :-1] / c[:, -1:]
    ok = np.all(np.isfinite(comp), axis=(1, 2))
    roots = np.full((len(X), deg), np.nan + 0j)
    if ok.any():
        roots[ok] = np.linalg.eigvals(comp[ok])
    for i in np.flatnonzero(~ok & np.all(np.isfinite(c), axis=-1)):
        # both ends zero (a point on the axis): roots t = 0 and t = inf besides np.roots'
        r = np.roots(c[i, ::-1])
        r = np.append(r, [np.inf] * int(c[i, -1] == 0.0))
        roots[i, :len(r)] = r
    real = np.abs(roots.imag) <= 1e-4 * (1.0 + np.abs(roots.real))
    t = np.where(real, roots.real, np.nan)
    # unit direction in the plane, (sin, cos) of theta' from the axis, from t or s = 1 / t
    # (forms that hold at t = 0 and t = inf)
    y_rho = 2.0 / (t + 1.0 / t)
    y_z = np.where(flip[:, None], -1.0, 1.0) * (1.0 - 2.0 / (t * t + 1.0))
    y = y_rho[..., None] * e_rho[:, None, :] + y_z[..., None] * axis
    # the roots D(t) = 0 of the hyperboloid's asymptotes are no mirror points
    return np.where((1.0 - al * y[..., 2] > 1e-6)[..., None], y, np.nan)


def _grid_seeds(rig, X, centre, a):
    """Directions (N, 25, 3): the best 24 local minima of the misfit on the
    ``(theta, phi)`` grid over the sheet (NaN in unused slots) and the
    direction of ``X``.

    The misfit is ranked as ``-cos |cos|`` of the angle between the reflected
    direction and ``X - p`` (no square root), in float32 (seeds only)."""
    nt, nf = _GRID
    lim = ConicMirror.theta_limit(rig.alpha)
    th = lim + (np.pi - lim) * (np.arange(nt) + 0.5) / nt
    ph = 2.0 * np.pi * np.arange(nf) / nf
    yg = np.stack([np.sin(th)[:, None] * np.cos(ph), np.sin(th)[:, None] * np.sin(ph),
                   np.broadcast_to(np.cos(th)[:, None], (nt, nf))], axis=-1).reshape(-1, 3)
    pg, _, _, bg = _reflection(rig, yg, centre, a)
    usable = np.all(np.isfinite(pg), axis=-1) & _in_front(rig, pg, centre)
    pg, bg = np.where(usable[:, None], pg, 0.0), np.where(usable[:, None], bg, 0.0)
    pb, pp = np.sum(pg * bg, axis=-1), np.sum(pg * pg, axis=-1)
    pg32, bg32 = pg.T.astype(np.float32), bg.T.astype(np.float32)
    pb32, pp32 = pb.astype(np.float32), pp.astype(np.float32)
    blocked = np.where(usable, 0.0, np.inf).astype(np.float32).reshape(nt, nf)
    # across theta = pi, and theta = 0 of a closed conic, the neighbour row is the
    # same row turned by pi
    half = nf // 2
    out = np.full((len(X), _SEEDS, 3), np.nan)
    for s in range(0, len(X), _BLOCK):
        Xb = X[s:s + _BLOCK].astype(np.float32)
        c = Xb @ bg32 - pb32
        d2 = np.sum(Xb * Xb, -1)[:, None] - 2.0 * (Xb @ pg32) + pp32
        mis = (-c * np.abs(c) / d2).reshape(-1, nt, nf) + blocked
        mis[~np.isfinite(mis)] = np.inf
        top = (np.roll(mis[:, :1], half, axis=-1) if rig.alpha < 1.0
               else np.full_like(mis[:, :1], np.inf))
        pad = np.concatenate([top, mis, np.roll(mis[:, -1:], half, axis=-1)], axis=1)
        pad = np.concatenate([pad[..., -1:], pad, pad[..., :1]], axis=-1)
        is_min = np.isfinite(mis)
        for di in (0, 1, 2):
            for dj in (0, 1, 2):
                if di != 1 or dj != 1:
                    is_min &= mis <= pad[:, di:di + nt, dj:dj + nf]
        score = np.where(is_min, mis, np.inf).reshape(len(Xb), -1)
        idx = np.argpartition(score, _SEEDS - 1, axis=-1)[:, :_SEEDS]
        found = np.isfinite(np.take_along_axis(score, idx, axis=-1))
        out[s:s + _BLOCK] = np.where(found[..., None], yg[idx], np.nan)
    # and the mirror point towards X from the focus (a point next to the mirror)
    radial = X / np.linalg.norm(X, axis=-1, keepdims=True)
    return np.concatenate([out, radial[:, None]], axis=1)


# ---------------------------------------------------------------- classification

def _in_front(rig, p, centre):
    """True where the camera ray reaches mirror point(s) ``p`` (the pinhole
    looks towards it; any point for the orthographic camera)."""
    if centre is None:
        return np.ones(p.shape[:-1], dtype=bool)
    d = rig.camera_rays(rig.pinhole_pixel(p))[1]
    return np.sum(d * (p - centre), axis=-1) > 0.0


def _classify(rig, X, y, centre, a):
    """Mirror points, pixels, ``|R|`` and the ``valid`` and ``visible`` masks
    of directions ``y`` (N, S, 3) for points ``X`` (N, 3)."""
    al, ell = rig.alpha, rig.ell
    Xs = X[:, None, :]
    p, ah, n, b = _reflection(rig, y, centre, a)
    E = Xs - p
    le = np.linalg.norm(E, axis=-1)
    res = np.linalg.norm(b - E / le[..., None], axis=-1)
    fin = np.all(np.isfinite(p), axis=-1) & np.isfinite(res)
    valid = fin & (1.0 - al * y[..., 2] > 0.0) & (le > 0.0) & (res <= _LAW_TOL)
    p0 = np.where(valid[..., None], p, 0.0)
    valid &= _in_front(rig, p0, centre)
    px = rig.pinhole_pixel(p0)
    scale = np.maximum(ell, np.linalg.norm(p0, axis=-1))
    # the camera ray's first hit on the sheet is p
    if centre is None:
        o, tmin = p0, -np.inf
    else:
        o, tmin = np.broadcast_to(centre, p0.shape), 1e-12 * max(1.0, float(np.abs(centre).max()))
    (h_lo, s_lo), (h_hi, s_hi) = rig._hits(o, ah, tmin)
    first = np.where(s_lo[..., None], h_lo, h_hi)
    # (two hits closer than this are one: a grazing ray, whose roots are ill-conditioned)
    first_ok = (s_lo | s_hi) & (np.linalg.norm(first - p0, axis=-1) <= 1e-7 * scale)
    # the reflected ray does not meet the patch again (anywhere: the sensor and
    # TracedRig.trace give such a pixel no ray, so it shows nothing)
    blocked = np.zeros(valid.shape, dtype=bool)
    for h, s in rig._hits(p0, np.where(valid[..., None], b, _EZ), 1e-9 * scale):
        blocked |= s & rig.in_patch(h)
    visible = valid & rig.in_patch(p0) & first_ok & ~blocked & rig.in_image(px)
    return p, px, res, valid, visible


def _pack(rig, y, p, px, res, valid, visible, max_solutions):
    """The :class:`Projection` of candidate solutions: duplicates dropped (of
    candidates closer than ``_SAME``, the one of smallest ``|R|`` stays),
    sorted, cut to ``K`` slots."""
    S = valid.shape[1]

    def take(order, *arrays):
        return [np.take_along_axis(v, order if v.ndim == 2 else order[..., None], axis=1)
                for v in arrays]

    y, p, px, valid, visible = take(np.lexsort((res, ~valid), axis=-1), y, p, px, valid, visible)
    close = np.linalg.norm(y[:, :, None, :] - y[:, None, :, :], axis=-1) <= _SAME
    earlier = np.tril(np.ones((S, S), dtype=bool), -1)
    valid = valid & ~np.any(close & earlier & valid[:, None, :], axis=-1)
    visible = visible & valid
    theta = np.where(valid, rig.theta_of_direction(np.where(valid[..., None], y, _EZ)), np.inf)
    count = valid.sum(axis=-1)
    K = max(int(count.max(initial=0)), 1) if max_solutions is None else int(max_solutions)
    order = np.lexsort((theta, ~visible, ~valid), axis=-1)[:, :K]
    p, px, valid, visible = take(np.pad(order, ((0, 0), (0, max(K - S, 0)))), p, px, valid,
                                 visible)
    valid = valid & (np.arange(K) < S)
    return Projection(np.where(valid[..., None], px, np.nan), valid, visible & valid,
                      np.where(valid[..., None], p, np.nan), count)


# ---------------------------------------------------------------- the unified model

def _project_unified(cam, P, K):
    """:meth:`UnifiedCamera.project` as a :class:`Projection` with ``K`` slots."""
    px, vis = cam.project(P)
    Pl = cam.points_to_local(P)
    s = np.linalg.norm(Pl, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = Pl / s[:, None]
        m = cam.mirror_point(u)
        valid = np.all(np.isfinite(px), axis=-1) & np.all(np.isfinite(m), axis=-1)
        if cam.alpha is not None:
            valid &= 1.0 - cam.mirror_side * cam.alpha * u[:, 2] > 0.0
        valid &= cam.depth_ok(u, s)
    pixels = np.full((len(P), K, 2), np.nan)
    points = np.full((len(P), K, 3), np.nan)
    ok = np.zeros((len(P), K), dtype=bool)
    seen = np.zeros((len(P), K), dtype=bool)
    pixels[:, 0] = np.where(valid[:, None], px, np.nan)
    points[:, 0] = np.where(valid[:, None], m, np.nan)
    ok[:, 0] = valid
    seen[:, 0] = vis & valid
    return Projection(pixels, ok, seen, points, valid.astype(int))

"""The validator's bias study on exact synthetic images.

``python -m raycga.validation.study [N] [spp] [sigma,...] [seeds] [rig]``
renders the study's lines (:func:`demo_scene`) with the independent ray
tracer (:func:`demo_render_camera`, :func:`~raycga.validation.reference.render_reference`),
validates them, then adds seeded Gaussian noise and reports the mean and
spread of the errors over the seeds.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from ..cameras import TracedRig, UnifiedCamera
from ..geometry.mirror import ConicMirror
from .arcs import ArcGeometry
from .pipeline import validate_line_images
from .reference import render_reference
from .report import format_table

__all__ = ["demo_scene", "band_lines", "demo_render_camera", "random_lines", "floor_sweep",
           "main"]

_DEMO_SEGMENTS = [
    ([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3]),
    ([-1.6, -4.0, 0.5], [-1.6, 4.0, 0.5]),
    ([-2.5, -3.8, -0.9], [3.5, 2.2, 0.3]),
    ([-3.3, 0.2, 1.3], [3.7, -3.3, -0.8]),
    ([0.8, 0.6, -1.0], [1.6, -0.4, -0.6]),
    ([0.6, -3.0, -1.5], [2.4, 3.0, 1.5]),
]

#: the ellipsoidal rig sees the directions above the focus (theta <= 90 deg)
_DEMO_SEGMENTS_ELL = [
    ([-4.0, 1.0, 0.5], [4.0, 1.0, 0.5]),
    ([-1.6, -4.0, 0.9], [-1.6, 4.0, 0.6]),
    ([0.6, -3.0, 1.5], [2.4, 3.0, 0.4]),
    ([-2.5, -3.8, 0.9], [3.5, 2.2, 0.7]),
]


def demo_scene(N=1024, halfwidth_px=2.0, rig="para"):
    """Camera and lines ``(p0, p1, radius)`` of the bias study.

    Radii give a band half-width of ``halfwidth_px`` at each segment's point
    closest to the focus.  ``rig``: ``'para'`` (``xi = 1``), ``'hyper'``
    (alpha 1.6, fov 70 deg) or ``'ellipsoidal'`` (alpha 0.6, lines above the
    focus), each a :class:`~raycga.cameras.UnifiedCamera`;
    :func:`demo_render_camera` gives the independent ray tracer of the same rig.
    """
    if rig == "para":
        # the rim (theta_min) touches the image sides
        rim = ConicMirror(1.0, 1.0, 40.0, 175.0).rim_radius()
        cam = UnifiedCamera.para(1.0, 2.0 * rim, (N, N), 40.0, 175.0)
    elif rig == "hyper":
        cam = UnifiedCamera.hyper(1.6, 0.8, (N, N), fov=70.0, theta_min=60.0)
    elif rig == "ellipsoidal":
        cam = UnifiedCamera.ellipsoidal(0.6, 0.8, (N, N), f=331.2 * N / 384, theta_min=90.0)
    else:
        raise ValueError(f"rig must be 'para', 'hyper' or 'ellipsoidal' (got {rig!r})")
    return cam, band_lines(cam, _DEMO_SEGMENTS_ELL if rig == "ellipsoidal" else _DEMO_SEGMENTS,
                           halfwidth_px)


def band_lines(cam, segments, halfwidth_px):
    """``(p0, p1, radius)`` of segments whose cylinders are seen as bands of
    half-width ``halfwidth_px`` at their points closest to the focus."""
    lines = []
    for p0, p1 in segments:
        p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
        t = np.clip(-(p0 @ (p1 - p0)) / ((p1 - p0) @ (p1 - p0)), 0, 1)
        c = p0 + t * (p1 - p0)
        D = np.linalg.norm(c)
        px_per_rad = float(cam.scale_at_pixel(cam.direction_to_pixel(c / D)))
        lines.append((p0, p1, float(halfwidth_px * D / px_per_rad)))
    return lines


def random_lines(cam, rng, n, width_px=(0.2, 3.0), length=(6.0, 14.0)):
    """``n`` seeded random lines ``(p0, p1, radius)`` the rig sees, with band
    full widths uniform in ``width_px`` (at the segments' points closest to
    the focus): segments through points 1.5-4 units from the focus in random
    viewing directions, random directions and lengths."""
    out = []
    while len(out) < n:
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        if not cam.in_view_direction(u[None])[0]:
            continue
        c = u * rng.uniform(1.5, 4.0)
        m = rng.normal(size=3)
        m -= (m @ u) * u
        m /= np.linalg.norm(m)
        half = 0.5 * rng.uniform(*length)
        p0, p1 = c - half * m, c + half * m
        li = cam.line_image(p0, p1)
        if li.degenerate or not li.visible:
            continue
        line = band_lines(cam, [(p0, p1)], 0.5 * rng.uniform(*width_px))[0]
        # the band keeps at least the narrowest width over its visible arc
        g = ArcGeometry(cam, li, line[2])
        psi = np.concatenate([np.linspace(a, b, 64) for a, b in li.visible])
        if np.min(2.0 * g.half_width(psi) * g.px_per_rad_across(psi)) < 0.9 * width_px[0]:
            continue
        out.append(line)
    return out


def floor_sweep(rig="para", N=1024, n_lines=6, spp=20, seed=0, sigma=0.0):
    """Exact synthetic image of :func:`random_lines` (``seed``) seen by the
    study's rig (:func:`demo_scene`), rendered by the independent ray tracer
    at ``spp x spp`` jittered samples per pixel, plus Gaussian noise of
    ``sigma`` x radiance, and its validation: ``(camera, lines, image,
    results)``."""
    cam, _ = demo_scene(N, rig=rig)
    rng = np.random.default_rng(seed)
    lines = random_lines(cam, rng, n_lines)
    img = render_reference(demo_render_camera(cam), [l + (1.0,) for l in lines], spp=spp,
                           jitter=True, seed=seed)
    if sigma:
        img = img + rng.normal(0.0, sigma, img.shape)
    return cam, lines, img, validate_line_images(img, cam, lines)


def demo_render_camera(cam):
    """What renders the study: a :class:`~raycga.cameras.TracedRig` of the same
    rig (an independent ray trace of camera and mirror)."""
    K = cam.K
    if cam.rig == "para":
        return TracedRig(1.0, cam.ell, cam.resolution, width=cam.resolution[0] * cam.ell / cam.gamma,
                         principal_point=K[:2, 2], theta_min=cam.theta_min,
                         theta_max=cam.theta_max)
    if cam.rig == "hyper":
        f = abs(K[0, 0]) * (cam.alpha ** 2 + 1) / (cam.alpha ** 2 - 1)
        return TracedRig(cam.alpha, cam.ell, cam.resolution, f=f, principal_point=K[:2, 2],
                         theta_min=cam.theta_min, theta_max=cam.theta_max)
    f = abs(K[0, 0]) * (1 + cam.alpha ** 2) / (1 - cam.alpha ** 2)
    return TracedRig(cam.alpha, cam.ell, cam.resolution, f=f, principal_point=K[:2, 2],
                     theta_min=180.0 - cam.theta_max, theta_max=180.0 - cam.theta_min)


def main(argv):
    N = int(argv[0]) if len(argv) > 0 else 1024
    spp = int(argv[1]) if len(argv) > 1 else 16
    sigmas = [float(x) for x in argv[2].split(",") if x] if len(argv) > 2 else [0.05, 0.1]
    seeds = int(argv[3]) if len(argv) > 3 else 10
    rig = argv[4] if len(argv) > 4 else "para"
    cam, lines = demo_scene(N, rig=rig)
    img = render_reference(demo_render_camera(cam), [l + (1.0,) for l in lines], spp=spp)
    res = validate_line_images(img, cam, lines)
    print(f"{rig}: exact image {N}x{N}, {spp}x{spp} spp")
    print(format_table(res))
    for sig in sigmas:
        acc = []
        for seed in range(seeds):
            noisy = img + np.random.default_rng(seed).normal(0.0, sig, img.shape)
            acc.append([(r.index, r.circle.dx, r.circle.dy, r.circle.radius_error,
                         r.mean_signed_distance, r.passed)
                        if rig == "para" else
                        (r.index, r.shape_error, math.nan, math.nan, r.mean_signed_distance,
                         r.passed)
                        for r in validate_line_images(noisy, cam, lines)
                        if (r.circle is not None and r.circle.centre_radius_judged)
                        or (r.conic is not None and r.conic.shape_judged)])
        a = np.array(acc, dtype=float)
        print(f"noise sigma={sig:g} x radiance, {seeds} seeds: mean (std) over seeds")
        for k in range(a.shape[1]):
            m, sd = a[:, k].mean(0), a[:, k].std(0)
            if rig != "para":
                print(f"  line {int(m[0])}: shape {m[1]:.4f} ({sd[1]:.4f})  "
                      f"mean_sd {m[4]:+.5f} ({sd[4]:.5f})  pass {m[5]:.0%}")
                continue
            print(f"  line {int(m[0])}: dx {m[1]:+.4f} ({sd[1]:.4f})  dy {m[2]:+.4f} ({sd[2]:.4f})  "
                  f"dr {m[3]:+.4f} ({sd[3]:.4f})  mean_sd {m[4]:+.5f} ({sd[4]:.5f})  pass {m[5]:.0%}")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:])

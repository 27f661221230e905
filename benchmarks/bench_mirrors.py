"""Benchmark of the conic mirror plugins (prints figures measured in this run).

1. Ray-intersection throughput (``Scene.ray_intersect_preliminary`` on Dr.Jit's
   LLVM backend) of each mirror shape against Mitsuba's built-in ``sphere`` in
   the same place, on the same rays: a batch of rays aimed at the mirror from
   below (the para-catadioptric camera's side); the share that hits is printed.
2. The para-catadioptric line scene (``scenes/lines_shape.xml``) rendered at
   1024 x 1024, 16 spp, ``path`` with ``max_depth`` 3, with the analytic
   ``paraboloid`` shape, with the exact path (the ``catadioptric`` sensor,
   ``scenes/lines_exact.xml``) and with the same mirror tessellated into about
   10k, 100k and 1M triangles (vertices on the exact surface, exact vertex
   normals, smooth shading): render time (best of ``--repeat``, after one
   warm-up render that compiles the kernels) and the validator's accuracy
   (largest ``|mean signed distance|`` and centre error over the lines, in px).

Ratios are against baselines measured in the same run (the sphere; the
analytic shape).  These machines are shared and noisy: compare ratios, not
absolute figures, across runs.

Run: ``python benchmarks/bench_mirrors.py [--rays 4194304] [--repeat 3] [--quick]``
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import raycga  # noqa: F401  (registers the plugins, sets up the LLVM backend)
import mitsuba as mi
import drjit as dr

SCENES = Path(__file__).resolve().parent.parent / "scenes"


def best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


# ----------------------------------------------------------------------------
# 1. intersection throughput
# ----------------------------------------------------------------------------

MIRRORS = [
    # (label, shape dict); every mirror with semi_latus_rectum 1 about its focus
    ("paraboloid", {"type": "paraboloid", "theta_min": 45.0}),
    ("spheroid e=0.5", {"type": "spheroid", "eccentricity": 0.5, "theta_min": 45.0}),
    ("hyperboloid e=2", {"type": "hyperboloid", "eccentricity": 2.0, "theta_min": 75.0}),
]


def _available(shape):
    try:
        mi.load_dict(shape)
        return True
    except Exception:
        return False


def throughput(n_rays, repeat):
    rng = np.random.default_rng(1)
    rounds = max(10, 3 * repeat)
    print(f"\n1. ray_intersect_preliminary, {n_rays} rays per batch, llvm_ad_rgb, best of "
          f"{rounds} rounds, mirror and sphere alternating")

    def rays_for(radius):
        # origins on the plane z = -3 radius under the object, aimed at random
        # points of the disk of radius 1.05 x the object's radius at z = 0
        o = np.c_[rng.uniform(-1.2, 1.2, (n_rays, 2)) * radius, np.full(n_rays, -3.0 * radius)]
        r = 1.05 * radius * np.sqrt(rng.uniform(0, 1, n_rays))
        ph = rng.uniform(0, 2 * np.pi, n_rays)
        t = np.c_[r * np.cos(ph), r * np.sin(ph), np.zeros(n_rays)]
        d = t - o
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return mi.Ray3f(mi.Point3f(o.T.astype(np.float32)), mi.Vector3f(d.T.astype(np.float32)))

    def runner(shape, ray):
        scene = mi.load_dict({"type": "scene", "s": shape})

        def run():
            pi = scene.ray_intersect_preliminary(ray)
            dr.eval(pi.t)
            dr.sync_thread()
            return pi
        pi = run()                              # compile the kernel
        hit = float(np.count_nonzero(np.array(pi.is_valid()))) / n_rays
        return run, hit

    for label, shape in MIRRORS:
        if not _available(shape):
            print(f"  {label:<18}: plugin not available, skipped")
            continue
        bbox = mi.load_dict(shape).bbox()
        radius = float(dr.max(bbox.extents())) / 2
        ray = rays_for(radius)
        # Mitsuba's sphere of the same size, centred at the focus, on the same
        # rays; the two alternate, so that both see the same load on the machine
        run_m, h_mirror = runner(shape, ray)
        run_s, h_sphere = runner({"type": "sphere", "center": [0.0, 0.0, 0.0],
                                  "radius": radius}, ray)
        t_m = t_s = np.inf
        for _ in range(rounds):
            t_m = min(t_m, best_of(run_m, 1)[0])
            t_s = min(t_s, best_of(run_s, 1)[0])
        r_mirror, r_sphere = n_rays / t_m, n_rays / t_s
        print(f"  {label:<18}: {r_mirror / 1e6:7.1f} M rays/s (hit {h_mirror:.0%})   "
              f"sphere {r_sphere / 1e6:7.1f} M rays/s (hit {h_sphere:.0%})   "
              f"ratio {r_mirror / r_sphere:5.2f}x")


# ----------------------------------------------------------------------------
# 2. render time and accuracy against tessellated mirrors
# ----------------------------------------------------------------------------

def paraboloid_mesh(ell, theta_min, n_triangles, path):
    """The paraboloid patch as a triangle mesh: vertices on the exact surface on
    a polar grid uniform in the image radius rho = l cot(theta/2) (near-
    equilateral triangles), a fan at the vertex, exact vertex normals."""
    rho_rim = ell / np.tan(np.radians(theta_min) / 2)
    nr = max(2, int(round(np.sqrt(n_triangles / (4 * np.pi)))))
    nphi = max(8, int(round(2 * np.pi * nr)))
    rho = rho_rim * np.arange(1, nr + 1) / nr
    phi = 2 * np.pi * np.arange(nphi) / nphi
    R, P = np.meshgrid(rho, phi, indexing="ij")
    x, y = R * np.cos(P), R * np.sin(P)
    z = (x * x + y * y - ell * ell) / (2 * ell)
    V = np.r_[[[0.0, 0.0, -ell / 2]], np.c_[x.ravel(), y.ravel(), z.ravel()]]
    p = V / np.linalg.norm(V, axis=1, keepdims=True)
    Nrm = p - [0, 0, 1]
    Nrm /= np.linalg.norm(Nrm, axis=1, keepdims=True)
    idx = 1 + np.arange(nr * nphi).reshape(nr, nphi)
    j, j1 = np.arange(nphi), (np.arange(nphi) + 1) % nphi
    faces = [np.c_[np.zeros(nphi, int), idx[0, j1], idx[0, j]]]
    for i in range(nr - 1):
        a, b, c, d = idx[i, j], idx[i, j1], idx[i + 1, j1], idx[i + 1, j]
        faces += [np.c_[a, b, c], np.c_[a, c, d]]
    F = np.concatenate(faces).astype(np.uint32)
    mesh = mi.Mesh("mirror", V.shape[0], F.shape[0], has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(V.astype(np.float32).ravel())
    params["vertex_normals"] = mi.Float(Nrm.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(F.ravel())
    params.update()
    mesh.write_ply(str(path))
    return F.shape[0]


def render_and_validate(scene_file, spp, repeat, camera_scene=None):
    from raycga.rendering import render as R
    from raycga.rendering import scene as S
    from raycga.validation import validate_line_images

    scene = R.load_scene(scene_file, (1024, 1024), spp=spp)
    mi.render(scene, spp=spp)                          # warm-up: compiles the kernels
    t, img = best_of(lambda: np.array(mi.render(scene, spp=spp, seed=1)), repeat)
    cam = S.camera(camera_scene if camera_scene is not None else scene)
    lines = [(l.p0, l.p1, l.radius) for l in S.lines(scene)]
    res = [r for r in validate_line_images(img, cam, lines) if r.status != "skipped"]
    msd = max(abs(r.mean_signed_distance) for r in res) if res else np.nan
    dc = max(r.circle.centre_error for r in res if r.circle.centre_radius_judged) if res else np.nan
    return t, msd, dc, sum(r.status == "pass" for r in res), len(res)


def renders(spp, repeat, sizes):
    from raycga.rendering import render as R

    print(f"\n2. para-catadioptric line scene, 1024x1024, {spp} spp, path max_depth 3, llvm_ad_rgb, "
          f"best of {repeat} (after a warm-up render)")
    print(f"  {'mirror':<28} {'render s':>9} {'ratio':>7}   {'max|mean_sd|':>12} {'max|dc|':>8}  lines")
    shape_xml = SCENES / "lines_shape.xml"
    rows = []
    t_shape, *acc = render_and_validate(shape_xml, spp, repeat)
    rows.append(("paraboloid shape (analytic)", t_shape, *acc))
    t_exact, *acc = render_and_validate(SCENES / "lines_exact.xml", spp, repeat)
    rows.append(("catadioptric sensor (exact)", t_exact, *acc))
    camera_scene = R.load_scene(shape_xml, (1024, 1024))
    text = shape_xml.read_text()
    start = text.index('<shape type="paraboloid"')
    end = text.index("</shape>", start) + len("</shape>")
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            ply = Path(tmp) / f"mirror_{n}.ply"
            nf = paraboloid_mesh(1.0, 45.0, n, ply)
            xml = (text[:start] + f'<shape type="ply"><string name="filename" value="{ply}"/>'
                   '<bsdf type="conductor"><string name="material" value="none"/></bsdf></shape>'
                   + text[end:]).replace('filename="lines.xml"', f'filename="{SCENES / "lines.xml"}"')
            f = Path(tmp) / f"mesh_{n}.xml"
            f.write_text(xml)
            t, *acc = render_and_validate(f, spp, repeat, camera_scene=camera_scene)
            rows.append((f"mesh, {nf} triangles", t, *acc))
    for name, t, msd, dc, npass, n in rows:
        print(f"  {name:<28} {t:9.2f} {t / t_shape:6.2f}x   {msd:12.4f} {dc:8.4f}  {npass}/{n} pass")
    print(f"  exact path / shape path time: {t_exact / t_shape:.2f}x")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rays", type=int, default=1 << 22)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--quick", action="store_true", help="fewer rays, meshes of 10k triangles only")
    args = ap.parse_args()
    mi.set_variant("llvm_ad_rgb")
    if args.quick:
        args.rays, args.repeat = 1 << 18, 1
    throughput(args.rays, args.repeat)
    renders(args.spp, args.repeat, [10_000] if args.quick else [10_000, 100_000, 1_000_000])


if __name__ == "__main__":
    main()

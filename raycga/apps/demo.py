"""``make demo``: render the para-catadioptric demo scenes and validate their line images.

Runs, at 1024 x 1024 on Dr.Jit's LLVM backend:

1. ``lines_shape.xml``: the ``paraboloid`` shape under Mitsuba's ``path``
   integrator (scale 1), against the shape tolerances (centre and radius
   0.05 px, mean signed distance 0.015 px);
2. ``lines_exact.xml``: the ``catadioptric`` sensor (the exact path) with the
   whole scene at semi-latus rectum 0.01, 1 and 100, against the exact
   tolerances (centre and radius 0.02 px, mean signed distance 0.005 px);
3. ``room.xml``: a room whose edges are the lines, through the exact path,
   against the shape tolerances.  Its walls are lit by the lines, so the
   bands stand on a noisy, sloping background and many arcs are short: the
   curve (mean signed distance) is judged on every line, centre and radius
   only where the circle fit determines them to a third of their tolerance
   (``max_se_fraction``; the table prints the standard error ``se_c``);
4. ``hyper_lines_shape.xml`` (Mitsuba's ``perspective`` camera at the second
   focus of a ``hyperboloid`` shape, scale 1) and ``hyper_lines_exact.xml``
   (the ``catadioptric`` sensor's hyper-catadioptric rig at scales 0.01, 1,
   100), the same lines: their images are conics, compared with the
   analytic conics of the unified model (mean signed distance, and the conic
   shape error ``shape`` against ``shape_px``), with the shape and exact
   tolerances;
5. ``ellipsoid_lines_exact.xml``: the ellipsoidal rig (exact path);
6. ``displaced_lines_exact.xml`` and ``sphere_lines_exact.xml``: the
   non-central rigs (the hyper-catadioptric camera displaced from the second
   focus; a spherical mirror), validated against the curves of the lines'
   exactly projected points (mean signed distance and shape).

Every quantity is judged within its tolerance plus four of its standard
errors; the tables say how (``judged``).

Each run also writes ``<run>.omnidir.json``, the rig's unified camera model.

Writes ``<out>/<run>.exr``, ``.png`` and ``.json`` per run and
``<out>/summary.json``; prints each table.  Exits 1 if any line fails.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from .. import _installed_package
from ..atomic import OutputSet, write_text
from ..errors import EXIT_FAILED, EXIT_OK, UsageError
from ..validation.run import validate_scene

SHAPE_TOL = dict(centre_px=0.05, radius_px=0.05, mean_signed_px=0.015, shape_px=0.05)
EXACT_TOL = dict(centre_px=0.02, radius_px=0.02, mean_signed_px=0.005, shape_px=0.02)

RUNS = [
    # (run name, scene file, scene parameters, tolerances, validator options)
    ("lines_shape_l1", "lines_shape.xml", {"scale": 1}, SHAPE_TOL, {}),
    ("lines_exact_l0.01", "lines_exact.xml", {"scale": 0.01}, EXACT_TOL, {}),
    ("lines_exact_l1", "lines_exact.xml", {"scale": 1}, EXACT_TOL, {}),
    ("lines_exact_l100", "lines_exact.xml", {"scale": 100}, EXACT_TOL, {}),
    ("room_exact_l1", "room.xml", {"scale": 1}, SHAPE_TOL, {"max_se_fraction": 1.0 / 3.0}),
    ("hyper_shape_l1", "hyper_lines_shape.xml", {"scale": 1}, SHAPE_TOL, {}),
    ("hyper_exact_l0.01", "hyper_lines_exact.xml", {"scale": 0.01}, EXACT_TOL, {}),
    ("hyper_exact_l1", "hyper_lines_exact.xml", {"scale": 1}, EXACT_TOL, {}),
    ("hyper_exact_l100", "hyper_lines_exact.xml", {"scale": 100}, EXACT_TOL, {}),
    ("ellipsoid_exact_l1", "ellipsoid_lines_exact.xml", {"scale": 1}, EXACT_TOL, {}),
    ("displaced_exact_l1", "displaced_lines_exact.xml", {"scale": 1}, EXACT_TOL, {}),
    ("sphere_exact_l1", "sphere_lines_exact.xml", {"scale": 1}, EXACT_TOL, {}),
]


def default_scenes_dir() -> Path:
    """The demo scenes: the checkout's ``scenes/``, else the copy installed with
    the package (``pip install .`` puts them in ``raycga/scenes``)."""
    here = Path(__file__).resolve().parents[1]
    candidates = [here.parent / "scenes", here / "scenes"]
    installed = _installed_package()
    if installed is not None:
        candidates.append(installed / "scenes")
    for c in candidates:
        if (c / "lines_exact.xml").is_file():
            return c
    raise UsageError("demo scenes not found (looked in "
                     + ", ".join(str(c) for c in candidates) + "); pass --scenes")


def run_demo(out: Path, scenes=None, spp: int = 256, resolution=(1024, 1024),
             variant: str = "llvm_ad_rgb", runs=RUNS) -> int:
    scenes = Path(scenes) if scenes else default_scenes_dir()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary, ok = [], True
    for name, fname, params, tol, opts in runs:
        t0 = time.time()
        exr = out / f"{name}.exr"
        print(f"\n== {name}: {fname} {params} at {resolution[0]}x{resolution[1]}, {spp} spp, {variant}")
        with OutputSet() as files:      # the run's images, camera model and table land together
            run = validate_scene(scenes / fname, spp=spp, resolution=resolution,
                                 variant=variant, params=params, tolerances=tol, save=exr,
                                 out=files, **opts)
            d = run.to_dict(run=name, scene=str(scenes / fname), params=params, spp=spp,
                            resolution=list(resolution), variant=variant, options=opts,
                            seconds=round(time.time() - t0, 2))
            text = json.dumps(d, indent=2)
            files.add(out / f"{name}.json", lambda tmp: Path(tmp).write_text(text))
        print(run.table(title=name))
        ok &= run.passed
        summary.append(d)
    write_text(out / "summary.json", json.dumps(summary, indent=2))
    print(f"\ndemo: {'all lines within tolerance' if ok else 'SOME LINES FAILED'}; "
          f"images and tables in {out}/")
    return EXIT_OK if ok else EXIT_FAILED

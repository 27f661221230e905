"""The raycga command line: render scenes, validate line images, run the demo.

    raycga render SCENE.xml [SCENE.xml ...] [-o OUT.exr|.png|.jpg|FOLDER] [-m VARIANT] [...]
    raycga validate SCENE.xml [--exr IMAGE.exr] [--json OUT.json] [--save OUT.exr] [...]
    raycga demo [--out renders]
    raycga animate SCENE.xml -o OUTDIR [--keys KEYS] [--scheme S] [--frames N] [...]
    raycga deform [--out renders]
    raycga groundtruth SCENE.xml -o GT.exr [...]
    raycga dataset MANIFEST.toml --out DIR [--dry-run] [--scheduler ADDR] [--workers N] [...]
    raycga calibration --out DIR [--rig RIG] [--target checkerboard|squares] [--views N] [...]
    raycga plugin-dir
    raycga --version

The scene options follow the ``mitsuba`` program's: ``-m/--mode`` (or
``--variant``) for the variant, ``-s/--sensor`` for the sensor index,
``-t/--threads``, ``-D/--define NAME=VALUE``.

Every command exits 0 on success, 1 when a validation fails, 2 on bad input
(missing file, malformed scene, out-of-range parameter, an output path that
cannot be written: checked before the work) with one line that names the
problem, 130 / 143 when interrupted by SIGINT / SIGTERM (one line,
"interrupted"), and 3 on an internal error (a bug: the traceback is printed);
see :mod:`raycga.errors`.  No command leaves a partial output file behind, nor
part of a set of outputs (a render's EXR, PNG and camera model land together
or not at all), nor its temporary files when interrupted.
"""
from __future__ import annotations

import argparse
import json
import sys
import traceback
from pathlib import Path

from .. import __version__, plugin_dir
from ..animation.motion import SCHEMES
from ..animation.trajectory import render_trajectory
from ..atomic import OutputSet, check_output_dir, check_output_file, signals_as_interrupts
from ..calibration import (RIG_KINDS, TARGET_KINDS, make_target, make_view_set, rig_sensor,
                           view_set_paths, write_view_set)
from ..calibration.poses import DISTANCE, TILT
from ..datasets import dry_run, run_dataset
from ..datasets.engine import RECYCLE_AFTER
from ..errors import (EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL, EXIT_OK, EXIT_SIGINT,
                      Interrupted, RaycgaError, SceneError, UsageError)
from ..rendering import outputs
from ..rendering import render as R
from ..rendering import scene as S
from ..progress import Progress
from ..rendering.groundtruth import write_groundtruth
from ..rendering.render import DEFAULT_VARIANT, parse_resolution
from ..validation.run import validate_scene
from .deform_demo import render_demo
from .demo import run_demo

try:
    from importlib.metadata import version as _version
    _MITSUBA_VERSION, _DRJIT_VERSION = _version("mitsuba"), _version("drjit")
except Exception:              # not installed as distributions: say so rather than guess
    _MITSUBA_VERSION = _DRJIT_VERSION = "unknown"


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got '{text}'") from e
    if v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a positive number, got '{text}'") from e
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text}")
    return v


def _non_negative_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got '{text}'") from e
    if not (v >= 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a non-negative finite number, got {text}")
    return v


def _resolution(text: str):
    try:
        return parse_resolution(text)
    except UsageError as e:
        raise argparse.ArgumentTypeError(str(e)) from e


def _scene_params(pairs):
    out = {}
    for p in pairs or ():
        if "=" not in p:
            raise UsageError(f"scene parameter must be NAME=VALUE (got '{p}')")
        k, v = p.split("=", 1)
        out[k] = v
    return out


def _add_variant_and_threads(p: argparse.ArgumentParser) -> None:
    """The ``mitsuba`` program's ``-m`` and ``-t``."""
    p.add_argument("-m", "--mode", "--variant", dest="variant", default=DEFAULT_VARIANT,
                   metavar="VARIANT", help=f"Mitsuba variant (default: {DEFAULT_VARIANT})")
    p.add_argument("-t", "--threads", type=_positive_int, default=None, metavar="N",
                   help="number of rendering threads (default: all cores)")


def _add_scene_options(p: argparse.ArgumentParser, sensor: bool = True) -> None:
    """The ``mitsuba`` program's scene options of the commands that load a scene."""
    _add_variant_and_threads(p)
    if sensor:
        p.add_argument("-s", "--sensor", dest="sensor", type=_index, default=0, metavar="INDEX",
                       help="index of the sensor to render (default 0, the first)")
    p.add_argument("-D", "--define", dest="params", action="append", metavar="NAME=VALUE",
                   help="scene parameter ($NAME in the XML), repeatable")
    p.add_argument("--resolution", type=_resolution, metavar="WxH",
                   help="film resolution (default: the scene's)")


def _add_render_options(p: argparse.ArgumentParser, sensor: bool = True) -> None:
    p.add_argument("--spp", type=_positive_int, help="samples per pixel (default: the scene's)")
    _add_scene_options(p, sensor)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def _index(text: str) -> int:
    try:
        v = int(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"expected a sensor index (0, 1, ...), got '{text}'") from e
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a sensor index (0, 1, ...), got {v}")
    return v


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="raycga", description="raycga: exact quadric mirrors and catadioptric "
                 "cameras for Mitsuba 3. Render scenes, validate line images, write ground truth.",
                 epilog="Exit status: 0 success, 1 a validation failed, 2 bad input, 3 a bug, "
                 "130/143 interrupted (SIGINT/SIGTERM). 'raycga COMMAND --help' for a "
                 "command's options.")
    ap.add_argument("--version", action="version", version=f"raycga {__version__} "
                    f"(Mitsuba {_MITSUBA_VERSION}, Dr.Jit {_DRJIT_VERSION})")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    ap._commands = {}

    def command(name, **k):
        c = sub.add_parser(name, **k)
        ap._commands[name] = c
        return c

    r = command("render", help="render Mitsuba scenes to EXR (with a PNG preview) or PNG/JPEG",
                description="Render one or more Mitsuba scenes. An .exr output holds every "
                "channel of the film (AOVs as layers) and gets a PNG preview beside it; a .png "
                "or .jpg output is the tonemapped picture alone. A central catadioptric rig "
                "also gets its camera model (.omnidir.json).")
    r.add_argument("scenes", nargs="+", metavar="SCENE", help="Mitsuba XML scene(s)")
    r.add_argument("-o", "--output", help="output file (.exr, .png or .jpg) for one scene, or "
                   "a folder for several (each written as <scene name>.exr); default: "
                   "<scene name>.exr beside each scene, as the mitsuba program does")
    _add_render_options(r)

    v = command("validate", help="validate the line images (circles, conics, projected "
                "curves) of a catadioptric scene")
    v.add_argument("scene", help="Mitsuba XML scene (a catadioptric rig of emissive lines: central, "
                                 "or non-central through the 'catadioptric' sensor)")
    v.add_argument("--exr", help="validate this image instead of rendering the scene")
    v.add_argument("--json", help="write the table as JSON to this file")
    v.add_argument("--save", help="also write the rendered image to this .exr (with its PNG "
                                  "preview and the rig's .omnidir.json, as render does)")
    v.add_argument("--max-radius", type=_positive_float, default=None,
                   help="validate lines whose image circle has at most this radius, px (conics: "
                        "the smallest radius of curvature; default no limit: the fit's standard "
                        "errors decide what is judged)")
    v.add_argument("--tol-centre", type=_positive_float, default=0.05,
                   help="tolerance on the centre error, px (default 0.05)")
    v.add_argument("--tol-radius", type=_positive_float, default=0.05,
                   help="tolerance on the radius error, px (default 0.05)")
    v.add_argument("--tol-mean", type=_positive_float, default=0.015,
                   help="tolerance on the mean signed distance, px (default 0.015)")
    v.add_argument("--tol-shape", type=_positive_float, default=0.05,
                   help="tolerance on the shape error (conics; projected curves of non-central "
                        "rigs), px (default 0.05)")
    v.add_argument("--max-se-fraction", type=_positive_float, default=None, metavar="F",
                   help="judge a quantity only where its standard error is at most F x its "
                        "tolerance (default 1); each judged quantity passes within its "
                        "tolerance plus 4 standard errors")
    _add_render_options(v)

    d = command("demo", help="render and validate the demo scenes (make demo)")
    d.add_argument("--out", default="renders", help="output folder (default: renders)")
    d.add_argument("--scenes", default=None, help="folder of the demo scenes (default: the "
                   "checkout's scenes/, else the copy installed with raycga)")
    d.add_argument("--spp", type=_positive_int, default=256, help="samples per pixel (default 256)")
    d.add_argument("--resolution", type=_resolution, default=(1024, 1024), metavar="WxH",
                   help="film resolution (default 1024x1024)")
    _add_variant_and_threads(d)

    command("plugin-dir", help="print the folder to pass to 'mitsuba -a'")

    g = command("groundtruth", help="write the per-pixel ground truth of a scene's "
                "catadioptric sensor (viewing rays, mirror hits, depth, mask) as a "
                "multi-layer EXR")
    g.add_argument("scene", help="Mitsuba XML scene with a 'catadioptric' sensor")
    g.add_argument("-o", "--output", required=True, help="output .exr")
    _add_scene_options(g)

    a = command("animate", help="render a catadioptric rig moved along interpolated "
                "key poses, with TUM ground truth and the camera model")
    a.add_argument("scene", help="Mitsuba XML scene whose first sensor is a 'catadioptric' rig")
    a.add_argument("-o", "--out", required=True, help="output folder for the frames, "
                   "groundtruth.txt and camera.json")
    a.add_argument("--keys", help="key poses: a JSON key file or a TUM trajectory (default: a "
                   "built-in demo; see scenes/keys_example.json)")
    a.add_argument("--scheme", choices=SCHEMES, help="interpolation scheme (default: the keys "
                   "file's, else bezier)")
    a.add_argument("--frames", type=_positive_int, default=24, help="number of frames (default 24)")
    _add_render_options(a, sensor=False)

    ds = command("dataset", help="render a dataset (rigs x scenes x trajectories, with ground "
                 "truth) from a manifest, resumably, on Dask",
                 description="Render the frames a TOML manifest names (raycga.datasets.manifest) "
                 "into DIR: images, ground truth, poses, camera files, index.csv. A rerun "
                 "keeps the complete frames and renders the rest. Exit 1 if frames failed "
                 "(index.csv, failures.json).")
    ds.add_argument("manifest", help="the dataset manifest (.toml; examples in "
                    "raycga/datasets/examples/)")
    ds.add_argument("--out", help="the dataset folder (created; resumed if it holds frames)")
    ds.add_argument("--dry-run", action="store_true", help="print the number of frames and "
                    "estimates of time and disk (the per-pixel cost model), render nothing")
    ds.add_argument("--calibrate", action="store_true", help="with --dry-run: estimate from "
                    "two frames rendered here instead of the cost model")
    ds.add_argument("--scheduler", default="local", metavar="ADDR",
                    help="'local' (default: a Dask LocalCluster on this machine), a Dask "
                    "scheduler's address (tcp://HOST:PORT), or 'none' (in this process, no Dask)")
    ds.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                    help="worker processes of the LocalCluster (default: one per two cores)")
    ds.add_argument("-t", "--threads-per-worker", "--threads", dest="threads",
                    type=_positive_int, default=None, metavar="N",
                    help="rendering threads of each worker (default: all cores)")
    ds.add_argument("-m", "--mode", "--variant", dest="variant", default=None, metavar="VARIANT",
                    help=f"Mitsuba variant (default: the manifest's, else {DEFAULT_VARIANT})")
    ds.add_argument("--retries", type=int, default=2, metavar="N",
                    help="retries of a frame after an unexpected error (default 2)")
    ds.add_argument("--recycle-after", type=int, default=RECYCLE_AFTER, metavar="N",
                    help=f"frames a Dask worker renders before a fresh process replaces it "
                    f"(default {RECYCLE_AFTER}; 0: never)")
    ds.add_argument("--verify", choices=("checksums", "sizes"), default="checksums",
                    help="how a rerun checks the frames on disk: every file's SHA-256 "
                    "(default) or the records and the files' sizes only (faster)")
    ds.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    f = command("deform", help="render the mesh-deformation demos (paper section 3.5) to PNG")
    f.add_argument("--out", default="renders", help="output folder (default: renders)")
    f.add_argument("--spp", type=_positive_int, default=32, help="samples per pixel (default 32)")
    f.add_argument("--resolution", type=_resolution, default=(480, 400), metavar="WxH",
                   help="size of each panel (default 480x400)")
    _add_variant_and_threads(f)
    f.add_argument("-q", "--quiet", action="store_true", help="no progress output")

    c = command("calibration", help="render a calibration target at seeded poses in front of "
                "a catadioptric rig, with the exact pixel of every corner (OpenCV, Kalibr, "
                "JSON and CSV files)",
                description="Put a checkerboard (or a grid of squares) at seeded random poses "
                "that the rig sees, render each view through the exact catadioptric sensor and "
                "write the views, the exact corners of every view (OpenCV object/image points "
                "as .npz and .json, corners.csv, calibration.json), Kalibr's target file and, "
                "for a central rig, the true camera model (camera.omnidir.json, "
                ".opencv.yaml, .kalibr.yaml), all or nothing. Pixels in OpenCV's convention.")
    c.add_argument("--out", required=True, help="output folder")
    c.add_argument("--rig", choices=RIG_KINDS, default="para",
                   help="the rig (default para; spherical and displaced are non-central)")
    c.add_argument("--eccentricity", type=_positive_float, help="the mirror's eccentricity "
                   "(hyper > 1, ellipsoidal in (0, 1), displaced; default the rig builder's)")
    c.add_argument("--semi-latus-rectum", type=_positive_float, dest="semi_latus_rectum",
                   help="the mirror's semi-latus rectum (spherical: its radius; default 1)")
    c.add_argument("--theta-min", type=float, help="the mirror patch's smallest polar angle, deg")
    c.add_argument("--theta-max", type=float, help="the mirror patch's largest polar angle, deg")
    c.add_argument("--fov", type=_positive_float, help="the pinhole's horizontal field of view, "
                   "deg (default: the mirror fills the image)")
    c.add_argument("--camera-offset", type=float, nargs=3, metavar=("DX", "DY", "DZ"),
                   help="move the camera off the second focus (hyper, ellipsoidal: then "
                   "non-central; displaced: default 0.05 -0.03 -0.1)")
    c.add_argument("--camera-distance", type=_positive_float,
                   help="spherical: the camera's distance below the centre (default 4)")
    c.add_argument("--target", choices=tuple(TARGET_KINDS), default="checkerboard",
                   help="checkerboard (inner corners) or squares (a grid of black squares, "
                   "their corners; no tags); default checkerboard")
    c.add_argument("--rows", type=_positive_int, help="squares along the target's y "
                   "(default 7 checkerboard, 5 squares)")
    c.add_argument("--cols", type=_positive_int, help="squares along the target's x "
                   "(default 9 checkerboard, 6 squares)")
    c.add_argument("--square", type=_positive_float, help="the squares' side, world units "
                   "(default 0.35)")
    c.add_argument("--margin", type=_non_negative_float, help="the white border, world units "
                   "(default one square)")
    c.add_argument("--gap", type=_positive_float, help="squares: the white gap between "
                   "squares, world units (default 0.3 squares)")
    c.add_argument("--views", type=_positive_int, default=12, help="views (default 12)")
    c.add_argument("--resolution", type=_resolution, default=(800, 800), metavar="WxH",
                   help="image size (default 800x800)")
    c.add_argument("--spp", type=_positive_int, default=16, help="samples per pixel (default 16)")
    c.add_argument("--seed", type=int, default=0, help="seed of the poses, the render and the "
                   "noise (default 0)")
    c.add_argument("--distance", type=_positive_float, nargs=2, default=DISTANCE,
                   metavar=("MIN", "MAX"), help="the target's distance from the mirror along "
                   f"the viewing ray, world units (default {DISTANCE[0]:g} {DISTANCE[1]:g})")
    c.add_argument("--tilt", type=_non_negative_float, nargs=2, default=TILT,
                   metavar=("MIN", "MAX"), help="the target's tilt from facing the rig, deg "
                   f"(default {TILT[0]:g} {TILT[1]:g})")
    c.add_argument("--min-visible", type=_positive_float, default=1.0, metavar="F",
                   help="fraction of the corners each view must see (default 1: every corner "
                   "and the whole plate)")
    c.add_argument("--noise", type=_non_negative_float, default=0.0, metavar="SIGMA",
                   help="Gaussian sensor noise added to the render, linear units (white = 0.9; "
                   "default 0)")
    c.add_argument("--blur", type=_non_negative_float, default=0.0, metavar="SIGMA",
                   help="Gaussian blur of the render, px (default 0)")
    c.add_argument("--no-render", action="store_true", help="the ground truth only, no images")
    _add_variant_and_threads(c)
    c.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    return ap


def _check_render_outputs(path, what="output"):
    """The files of a render at ``path`` (an image :data:`~raycga.rendering.outputs.IMAGE_SUFFIXES`):
    checked before the work."""
    out = check_output_file(path, what, suffixes=outputs.IMAGE_SUFFIXES)
    for p in outputs.render_paths(out)[1:]:
        check_output_file(p, what)
    return out


def _scene(args, progress=None, scene=None):
    """The command's scene (``scene`` or ``args.scene``), loaded in ``--mode``."""
    R.set_variant(args.variant)
    if getattr(args, "threads", None):
        R.set_thread_count(args.threads)
    path = args.scene if scene is None else scene
    if progress is not None:
        progress.stage(f"loading {path} ({args.variant})")
    return R.load_scene(path, args.resolution, sensor_index=getattr(args, "sensor", 0),
                        **_scene_params(args.params))


def _render_targets(args) -> list[tuple[Path, Path]]:
    """(scene, output) pairs of ``raycga render``, checked before any work."""
    scenes = [Path(s) for s in args.scenes]
    out = Path(args.output) if args.output else None
    if len(scenes) > 1 or (out is not None and out.suffix == "" and not out.is_file()):
        if out is not None:
            check_output_dir(out, "-o")
        folder = out
        targets = [(s, (folder if folder is not None else s.parent) / f"{s.stem}.exr")
                   for s in scenes]
        names = [t.name for _, t in targets]
        if len(set(names)) < len(names) and folder is not None:
            raise UsageError("several scenes of the same name would be written to one folder "
                             f"'{folder}': render them one at a time")
    else:
        targets = [(scenes[0], out if out is not None else scenes[0].with_suffix(".exr"))]
    for _, t in targets:
        _check_render_outputs(t)
    return targets


def cmd_render(args) -> int:
    prog = Progress(not args.quiet)
    for scene_path, out in _render_targets(args):
        scene = _scene(args, prog, scene_path)
        try:
            cam = S.rig(scene, args.sensor)   # before the render: a rig that cannot be modelled fails now
        except SceneError:
            cam = False                   # not a catadioptric rig: no camera model
        img = R.render_image(scene, spp=args.spp, progress=prog, sensor_index=args.sensor)
        prog.stage(f"writing {out}")
        paths = outputs.write_render(scene, img, out, camera=cam, sensor_index=args.sensor)
        print(f"wrote {', '.join(str(p) for p in paths)} ({img.pixels.shape[1]}x"
              f"{img.pixels.shape[0]}, {img.spp} spp)")
    return EXIT_OK


def cmd_validate(args) -> int:
    if args.save:
        check_output_file(args.save, "--save", suffixes=[".exr"])
        _check_render_outputs(args.save, "--save")
    if args.json:
        check_output_file(args.json, "--json")
    tol = dict(centre_px=args.tol_centre, radius_px=args.tol_radius, mean_signed_px=args.tol_mean,
               shape_px=args.tol_shape)
    with OutputSet() as files:        # --save and --json land together, at the end
        if args.threads:
            R.set_variant(args.variant)
            R.set_thread_count(args.threads)
        run = validate_scene(args.scene, exr=args.exr, spp=args.spp, resolution=args.resolution,
                             variant=args.variant, params=_scene_params(args.params),
                             tolerances=tol, max_radius=args.max_radius, save=args.save,
                             progress=Progress(not args.quiet),
                             max_se_fraction=args.max_se_fraction, out=files,
                             sensor_index=args.sensor)
        if args.json:
            text = json.dumps(run.to_dict(scene=str(args.scene)), indent=2)
            files.add(args.json, lambda tmp: Path(tmp).write_text(text))
    print(run.table(title=str(args.scene)))
    if not run.passed:
        print("validation FAILED" if any(r.status == "fail" for r in run.results)
              else "validation FAILED: no line could be judged", file=sys.stderr)
    return EXIT_OK if run.passed else EXIT_FAILED


def cmd_plugin_dir(args) -> int:
    try:
        print(plugin_dir())
    except FileNotFoundError as e:
        raise UsageError(str(e)) from e
    return EXIT_OK


def cmd_demo(args) -> int:
    check_output_dir(args.out)
    if args.threads:
        R.set_variant(args.variant)
        R.set_thread_count(args.threads)
    return run_demo(out=Path(args.out), scenes=args.scenes, spp=args.spp,
                    resolution=args.resolution, variant=args.variant)


def cmd_animate(args) -> int:
    check_output_dir(args.out)
    if args.threads:
        R.set_variant(args.variant)
        R.set_thread_count(args.threads)
    model = render_trajectory(args.scene, args.out, keys=args.keys, scheme=args.scheme,
                              frames=args.frames, spp=args.spp, resolution=args.resolution,
                              variant=args.variant, params=_scene_params(args.params),
                              progress=not args.quiet)
    print(f"wrote {len(model['frames'])} frames, groundtruth.txt and camera.json to {args.out} "
          f"({model['scheme']})")
    return EXIT_OK


def cmd_groundtruth(args) -> int:
    out = check_output_file(args.output, "output", suffixes=[".exr"])
    gt = write_groundtruth(_scene(args, Progress()), out, sensor_index=args.sensor)
    print(f"wrote {out}: {gt['mask'].shape[1]}x{gt['mask'].shape[0]}, "
          f"{int(gt['mask'].sum())} mirror pixels")
    return EXIT_OK


def cmd_dataset(args) -> int:
    if args.dry_run:
        print(dry_run(args.manifest, calibrate_frames=args.calibrate, variant=args.variant,
                      threads=args.threads))
        return EXIT_OK
    if args.calibrate:
        raise UsageError("--calibrate goes with --dry-run")
    if not args.out:
        raise UsageError("--out DIR is needed (the dataset folder), or --dry-run")
    if args.retries < 0 or args.recycle_after < 0:
        raise UsageError("--retries and --recycle-after must be >= 0")
    summary = run_dataset(args.manifest, args.out, scheduler=args.scheduler,
                          workers=args.workers, threads_per_worker=args.threads,
                          variant=args.variant, progress=not args.quiet, retries=args.retries,
                          recycle_after=args.recycle_after, verify=args.verify)
    print(summary.line())
    return EXIT_FAILED if summary.failed else EXIT_OK


def cmd_deform(args) -> int:
    check_output_dir(args.out)
    if args.threads:
        R.set_variant(args.variant)
        R.set_thread_count(args.threads)
    paths = render_demo(out=Path(args.out), spp=args.spp, resolution=args.resolution,
                        variant=args.variant, progress=not args.quiet)
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def cmd_calibration(args) -> int:
    out = check_output_dir(args.out, "--out")
    for p in view_set_paths(out, args.views, not args.no_render):
        check_output_file(p, "--out")
    if args.seed < 0:
        raise UsageError(f"--seed: expected a non-negative integer, got {args.seed}")
    target = make_target(args.target, rows=args.rows, cols=args.cols, square=args.square,
                         margin=args.margin, gap=args.gap)
    R.set_variant(args.variant)
    if args.threads:
        R.set_thread_count(args.threads)
    sensor = rig_sensor(args.rig, resolution=args.resolution, spp=args.spp,
                        eccentricity=args.eccentricity, semi_latus_rectum=args.semi_latus_rectum,
                        theta_min=args.theta_min, theta_max=args.theta_max, fov=args.fov,
                        camera_offset=args.camera_offset, camera_distance=args.camera_distance)
    prog = Progress(not args.quiet)
    prog.stage(f"placing the {target.kind} in front of the {args.rig} rig")
    vs = make_view_set(sensor, target, args.views, rig=args.rig, seed=args.seed,
                       distance=args.distance, tilt=args.tilt, min_visible=args.min_visible,
                       render=not args.no_render, spp=args.spp, noise=args.noise,
                       blur=args.blur, progress=prog)
    prog.stage(f"writing {out}")
    paths = write_view_set(out, vs)
    W, H = vs.resolution
    print(f"wrote {len(paths)} files to {out}: {len(vs)} views of a {target.kind} "
          f"({target.corner_count} corners) through the "
          f"{'central' if vs.central else 'non-central'} {args.rig} rig, {W}x{H}"
          + ("" if args.no_render else f", {vs.settings['spp']} spp"))
    return EXIT_OK


COMMANDS = {"render": cmd_render, "calibration": cmd_calibration, "validate": cmd_validate, "demo": cmd_demo,
            "plugin-dir": cmd_plugin_dir, "animate": cmd_animate, "deform": cmd_deform,
            "groundtruth": cmd_groundtruth, "dataset": cmd_dataset}


def main(argv=None) -> int:
    """Run one command; returns its exit status (:mod:`raycga.errors`)."""
    ap = build_parser()
    args, extra = ap.parse_known_args(argv)
    if extra:                   # a bad flag: the usage of the command it was given to
        ap._commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        with signals_as_interrupts(f"raycga {args.command}"):
            return COMMANDS[args.command](args)
    except (Interrupted, KeyboardInterrupt) as e:
        print(f"raycga {args.command}: interrupted", file=sys.stderr)
        return getattr(e, "exit_status", EXIT_SIGINT)
    except RaycgaError as e:
        print(f"raycga {args.command}: error: {e}", file=sys.stderr)
        return e.exit_status
    except OSError as e:          # the file system said no (a path, a permission, space)
        print(f"raycga {args.command}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception:
        traceback.print_exc()
        print(f"raycga {args.command}: internal error (a bug in raycga; the traceback is "
              "above): please report it", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark of ``raycga dataset`` against the ways to render frames without it.

The same frames (the para-catadioptric rig over ``scenes/lines.xml``, 1024^2,
16 spp, ``path`` of depth 3, llvm_ad_rgb; ``--frames`` random poses near the
origin, one TUM file for every mode) rendered six ways, in this run:

1. **plain loop**: this process loads ``scenes/lines_exact.xml`` once and, per
   frame, moves the sensor (``mi.traverse``, ``to_world``) and renders
   (:func:`raycga.rendering.render.render_image`); no files: the rendering
   itself, the baseline;
2. **raycga render**: one ``raycga render FRAME.xml -o K.exr`` process per
   frame (a scene file per pose): start-up, loading, kernel compilation,
   the render, EXR + PNG and the posed camera files;
3. **dataset, no Dask**: ``run_dataset(..., scheduler="none")``: every file
   of a dataset frame (EXR, PNG, ground truth, pose, camera files, record,
   checksums, the index), in this process;
4. **dataset, Dask**: the same on a LocalCluster (``--workers``);
5. **dataset, Dask, no ground truth**: as 4 with ``groundtruth = false``;
6. **dataset, Dask, world ground truth**: as 4 with ``groundtruth = "world"``
   (every layer per frame, from the posed sensor; ``--world-frames`` frames).

Printed: seconds per frame of each, the ratios to the plain loop, the
per-frame overhead beyond the rendering (mode - plain loop), Dask's overhead
(4 against 3), the stages of a dataset frame (means of the workers' own
timings, ``log.jsonl``), each worker process's resident memory at its first
and last frame, and frames per second per core.  The machines are shared:
compare ratios within a run.

Run: ``python benchmarks/bench_dataset.py [--frames 100] [--workers 1] [--render-frames N]
[--world-frames N]`` (``--render-frames``: frames of mode 2, default all; ``--world-frames``:
of mode 6, default 20).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))                 # this checkout's raycga

import raycga  # noqa: E402  (the plugins, the LLVM backend)
import mitsuba as mi  # noqa: E402

from raycga.animation.motion import key_rotors  # noqa: E402
from raycga.animation.trajectory import tum_lines  # noqa: E402
from raycga.datasets import run_dataset  # noqa: E402
from raycga.datasets.manifest import random_poses  # noqa: E402
from raycga.rendering import render as R  # noqa: E402

SCENES = ROOT / "scenes"
RES, SPP = 1024, 16

MANIFEST = """
[dataset]
name = "bench"
seed = 1
spp = {spp}
resolution = {res}
groundtruth = {gt}
integrator = {{ type = "path", max_depth = 3 }}

[[rigs]]
builder = "para"
semi_latus_rectum = 1.0
theta_min = 45.0

[[scenes]]
shipped = "lines"

[[trajectories]]
name = "poses"
tum = "{poses}"
"""

FRAME_XML = """<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="catadioptric">
        <float name="semi_latus_rectum" value="1"/>
        <float name="theta_min" value="45"/>
        <float name="theta_max" value="180"/>
        <transform name="to_world"><matrix value="{matrix}"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="{spp}"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="{res}"/>
            <integer name="height" value="{res}"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <include filename="{lines}"/>
</scene>
"""


def rss() -> int:
    return psutil.Process().memory_info().rss


def plain_loop(poses) -> dict:
    R.set_variant("llvm_ad_rgb")
    m0 = rss()
    t0 = time.perf_counter()
    scene = R.load_scene(SCENES / "lines_exact.xml", (RES, RES))
    params = mi.traverse(scene.sensors()[0])
    T = type(params["to_world"])
    times = []
    for k, M in enumerate(poses):
        t = time.perf_counter()
        params["to_world"] = T(np.asarray(M).tolist())
        params.update()
        R.render_image(scene, spp=SPP, seed=k, progress=False)
        times.append(time.perf_counter() - t)
    return {"seconds": time.perf_counter() - t0, "frames": len(poses), "first": times[0],
            "steady": float(np.mean(times[1:])) if len(times) > 1 else times[0],
            "start": time.perf_counter() - t0 - sum(times) + times[0] - (
                float(np.mean(times[1:])) if len(times) > 1 else times[0]),
            "rss": (m0, rss())}


def render_processes(poses, folder: Path) -> dict:
    folder.mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t0 = time.perf_counter()
    for k, M in enumerate(poses):
        xml = folder / f"frame_{k:04d}.xml"
        xml.write_text(FRAME_XML.format(matrix=" ".join(repr(float(v)) for v in np.ravel(M)),
                                        spp=SPP, res=RES, lines=SCENES / "lines.xml"))
        r = subprocess.run([sys.executable, "-m", "raycga", "render", str(xml), "-o",
                            str(folder / f"frame_{k:04d}.exr"), "-q"], cwd=ROOT, env=env,
                           capture_output=True, text=True)
        if r.returncode:
            raise SystemExit(f"raycga render failed: {r.stderr}")
    seconds = time.perf_counter() - t0
    return {"seconds": seconds, "frames": len(poses), "steady": seconds / len(poses),
            "start": 0.0}


def dataset(manifest: Path, out: Path, scheduler: str, workers: int) -> dict:
    m0 = rss()
    t0, wall0 = time.perf_counter(), time.time()
    s = run_dataset(manifest, out, scheduler=scheduler, workers=workers, progress=False)
    seconds = time.perf_counter() - t0
    if s.failed or s.rendered != s.total:
        raise SystemExit(f"dataset run incomplete: {s.line()}")
    log = [json.loads(ln) for ln in (out / "log.jsonl").read_text().splitlines()]
    ends = sorted(datetime.fromisoformat(e["time"]).timestamp() for e in log)
    steady = (ends[-1] - ends[0]) / (len(ends) - 1) if len(ends) > 1 else seconds
    stages: dict = {}
    steady_log = sorted(log, key=lambda e: e["time"])[1:] or log     # after the first frame
    for e in steady_log:
        for k, v in e["seconds"].items():
            stages.setdefault(k, []).append(v)
    workers_rss: dict = {}
    for e in sorted(log, key=lambda e: e["time"]):
        workers_rss.setdefault(e["worker"], []).append(e["rss"])
    return {"seconds": seconds, "frames": s.total, "steady": steady,
            "start": ends[0] - wall0 - steady,
            "stages": {k: float(np.sum(v)) / len(steady_log) for k, v in stages.items()},
            "workers": workers_rss,
            "client_rss": (m0, rss())}


def per_frame(r):
    return r["seconds"] / r["frames"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--render-frames", type=int, default=None,
                    help="frames of the raycga-render loop (default: --frames)")
    ap.add_argument("--world-frames", type=int, default=20,
                    help="frames of the groundtruth = \"world\" mode (default 20)")
    ap.add_argument("--workers", type=int, default=max(1, (os.cpu_count() or 1) // 2))
    args = ap.parse_args(argv)
    cores = os.cpu_count() or 1
    poses = random_poses(args.frames, 3, [[-0.5, 0.5], [-0.5, 0.5], [0.0, 0.3]],
                         tilt_deg=[0.0, 5.0])
    times = np.arange(args.frames, dtype=float)
    with tempfile.TemporaryDirectory(prefix="raycga-bench-dataset-") as name:
        tmp = Path(name)
        (tmp / "poses.txt").write_text(tum_lines(times, key_rotors(poses)))
        nw = min(args.world_frames, args.frames)
        (tmp / "poses_world.txt").write_text(tum_lines(times[:nw], key_rotors(poses[:nw])))
        manifests = {}
        for gt, name in (("true", "poses.txt"), ("false", "poses.txt"),
                         ('"world"', "poses_world.txt")):
            manifests[gt] = tmp / f"gt_{gt.strip(chr(34))}.toml"
            manifests[gt].write_text(MANIFEST.format(spp=SPP, res=RES, gt=gt, poses=name))
        results = {}
        t_all = time.perf_counter()
        print(f"{args.frames} frames, {RES}x{RES}, {SPP} spp, {cores} cores, "
              f"{args.workers} Dask worker(s)", flush=True)
        results["plain loop"] = plain_loop(poses)
        print(f"  plain loop done: {per_frame(results['plain loop']):.2f} s/frame", flush=True)
        nr = args.render_frames or args.frames
        results["raycga render"] = render_processes(poses[:nr], tmp / "render")
        print(f"  raycga render done: {per_frame(results['raycga render']):.2f} s/frame",
              flush=True)
        results["dataset, no Dask"] = dataset(manifests["true"], tmp / "ds_none", "none", 1)
        print(f"  dataset (none) done: {per_frame(results['dataset, no Dask']):.2f} s/frame",
              flush=True)
        results["dataset, Dask"] = dataset(manifests["true"], tmp / "ds_dask", "local",
                                           args.workers)
        print(f"  dataset (Dask) done: {per_frame(results['dataset, Dask']):.2f} s/frame",
              flush=True)
        results["dataset, Dask, no ground truth"] = dataset(manifests["false"],
                                                            tmp / "ds_dask_nogt", "local",
                                                            args.workers)
        print("  dataset (Dask, no ground truth) done", flush=True)
        results["dataset, Dask, world ground truth"] = dataset(manifests['"world"'],
                                                               tmp / "ds_dask_world", "local",
                                                               args.workers)
        total = time.perf_counter() - t_all
    base = results["plain loop"]["steady"]
    print()
    print("| mode | frames | s / frame, steady | vs plain loop | beyond the rendering, s / frame "
          "| start-up, s | wall, s | frames / s / core |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in results.items():
        pf = r["steady"]
        print(f"| {name} | {r['frames']} | {pf:.2f} | {pf / base:.2f}x | {pf - base:+.2f} | "
              f"{r['start']:.1f} | {r['seconds']:.0f} | {1.0 / pf / cores:.3f} |")
    print("(steady: between consecutive frames after the first; start-up: loading, kernel "
          "compilation, the LocalCluster's start, beyond one steady frame)")
    pl = results["plain loop"]
    print(f"\nplain loop: first frame {pl['first']:.2f} s (loading, compiling), then "
          f"{pl['steady']:.2f} s/frame; RSS {pl['rss'][0] / 2**20:.0f} -> "
          f"{pl['rss'][1] / 2**20:.0f} MiB")
    dn, dd = results["dataset, no Dask"], results["dataset, Dask"]
    print(f"Dask's overhead, steady: {dd['steady'] / dn['steady'] - 1:+.1%} of the in-process "
          f"dataset run ({dd['steady'] - dn['steady']:+.2f} s/frame); with the start-up, "
          f"{per_frame(dd) / per_frame(dn) - 1:+.1%}")
    for name in ("dataset, no Dask", "dataset, Dask", "dataset, Dask, no ground truth",
                 "dataset, Dask, world ground truth"):
        r = results[name]
        st = ", ".join(f"{k} {v:.3f}" for k, v in sorted(r["stages"].items(),
                                                          key=lambda kv: -kv[1]) if v >= 5e-4)
        work = sum(r["stages"].values())
        parallel = 1 if name == "dataset, no Dask" else args.workers
        print(f"{name}: worker stages after the first frame, s/frame: {st} (sum {work:.2f}); "
              f"the steady interval less the stages / workers: "
              f"{r['steady'] - work / parallel:+.3f} s/frame; less the render stage / workers: "
              f"{r['steady'] - r['stages']['render'] / parallel:+.3f} s/frame")
        for w, v in r["workers"].items():
            marks = sorted({0, len(v) // 4, len(v) // 2, 3 * len(v) // 4, len(v) - 1})
            trend = " -> ".join(f"{v[i] / 2**20:.0f}" for i in marks)
            print(f"    worker {w}: {len(v)} frames, RSS after frames "
                  f"{', '.join(str(i + 1) for i in marks)}: {trend} MiB")
    print(f"\n(whole benchmark {total:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The dataset engine: a manifest's frames rendered on Dask, resumably.

:func:`run_dataset` (``raycga dataset MANIFEST --out DIR``) plans the frames
(:mod:`raycga.datasets.manifest`), keeps the ones already complete in
``DIR`` (:func:`raycga.datasets.layout.verify_frame`) and has the others
rendered by :func:`raycga.datasets.frames.render_frame`, one task per frame:

``scheduler="local"`` (the default)
    a Dask ``LocalCluster`` on this machine: ``workers`` worker processes
    (each under a nanny, one task thread each), started and stopped by the
    run; nothing to set up.
``scheduler="tcp://HOST:PORT"``
    an existing Dask cluster (``dask scheduler`` and ``dask worker``, or
    dask-jobqueue's ``SLURMCluster`` / ``PBSCluster``, whose
    ``cluster.scheduler_address`` this is).  Its workers need raycga and the
    dataset folder at the same path (a shared file system); the run checks
    that each one sees it.
``scheduler="none"``
    no Dask: the frames are rendered in this process, one after another (the
    reference the tests compare the distributed runs with; the same files).

Decisions, for a tool that is left to run:

- **One task per frame**, submitted all at once; results stream back
  (``as_completed``) and feed the progress bar (frames, rate, ETA) and the
  index.  Workers keep the loaded scene with the rig in it
  (:mod:`raycga.datasets.frames`), so consecutive frames of a sequence move
  the sensor instead of reloading; Dask's scheduler places tasks.
- **Recycling**: Mitsuba's and Dr.Jit's state grows over many scenes and
  kernels (mitsuba3 #1533, #703; every pose of raycga's sensor is a new
  kernel).  A worker plugin (:class:`raycga.datasets.cluster.RecycleWorkers`) closes a worker after
  ``recycle_after`` frames and its nanny starts a fresh process (Dask's own
  ``lifetime_restart`` mechanism, counted in frames instead of seconds).
  Workers without a nanny are not recycled (use ``dask worker --lifetime
  1h --lifetime-restart`` there, or dask-jobqueue's ``worker_extra_args``).
- **Failures**: a :class:`~raycga.errors.RaycgaError` in a frame is recorded
  at once (retrying would repeat it); any other exception is retried
  ``retries`` times (Dask's ``retries``); a worker that dies mid-frame has
  its task rescheduled by the scheduler (up to
  ``distributed.scheduler.allowed-failures`` times, then it fails as
  ``KilledWorker``).  Failed frames are recorded in ``index.csv`` (status
  ``failed``, ``error``) and ``failures.json`` (with the traceback), the run
  goes on, and the command exits 1; a rerun retries them.
- **The index** is written by the client alone, atomically (a new file
  renamed into place), after each completed frame, at most as often as
  keeps its writing under ~5 % of the run (:data:`INDEX_SHARE`), and at the
  end: any reader, at any moment, finds a whole index whose ``done`` rows
  are complete frames.  A frame finished after the last write is found
  complete on disk by the next run.
- **Resumable**: a rerun verifies every frame (record, sizes, SHA-256) and
  renders only the others.  One run at a time per dataset folder (an
  exclusive lock, ``DIR/.raycga-dataset.lock``).
"""
from __future__ import annotations

import contextlib
import fcntl
import hashlib
import importlib.util
import json
import os
import secrets
import sys
import tempfile
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from ..atomic import check_output_dir, write_text
from ..errors import OutputError, UsageError
from ..progress import Progress
from ..rendering import render as R
from . import layout as L
from .frames import render_frame, rig_description, write_rig_rays
from .manifest import Plan, load_manifest, spec_sha256

__all__ = ["run_dataset", "dry_run", "estimate", "calibrate", "plan_subset", "Summary",
           "INDEX_SHARE", "COST_MODEL", "RECYCLE_AFTER", "format_estimate"]

#: The index is rewritten after a frame when the time since the last write is
#: at least ``1 / INDEX_SHARE`` times that write's duration.
INDEX_SHARE = 0.05

#: Frames a worker renders before it is recycled (a fresh process).
RECYCLE_AFTER = 200


# ------------------------------------------------------------------ engines

def _lazy_import(name: str):
    """The module ``name``, executed at its first use (``importlib.util.LazyLoader``).

    :mod:`raycga.datasets.cluster` imports ``distributed``, which takes about
    a second to import: loaded lazily, it costs nothing to the commands that
    do not use Dask (every ``raycga`` command imports this module through the
    command line; ``--scheduler none`` never touches Dask)."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    spec.loader = importlib.util.LazyLoader(spec.loader)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


cluster = _lazy_import("raycga.datasets.cluster")


def _in_process(tasks, retries: int):
    """Render the tasks here, in order; yields ``(task, result)``."""
    for task in tasks:
        for attempt in range(retries + 1):
            try:
                result = render_frame(task)
                break
            except Exception as e:        # retried as Dask would (a RaycgaError is returned)
                if attempt == retries:
                    result = {"frame_id": task["spec"]["frame_id"], "status": "failed",
                              "error": f"{type(e).__name__}: {e}",
                              "traceback": traceback.format_exc(), "attempts": attempt + 1}
        yield task, result


# ------------------------------------------------------------------ the run

@dataclass
class Summary:
    """What a run did: frames ``total``, ``rendered`` now, ``complete_before``
    (kept), ``failed`` (with ``failures``: frame id -> error), ``seconds``."""

    out: Path
    total: int
    rendered: int = 0
    complete_before: int = 0
    failed: int = 0
    seconds: float = 0.0
    failures: dict = field(default_factory=dict)

    @property
    def done(self) -> int:
        return self.rendered + self.complete_before

    def line(self) -> str:
        return (f"dataset {self.out}: {self.done}/{self.total} frames complete ({self.rendered} "
                f"rendered now, {self.complete_before} before), {self.failed} failed"
                + (" (failures.json)" if self.failed else "") + f", {self.seconds:.1f} s")


@contextlib.contextmanager
def _dataset_lock(out: Path):
    path = out / ".raycga-dataset.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as e:
            raise OutputError(f"--out '{out}': another raycga dataset run is writing this "
                              "dataset (its lock is held)") from e
        yield
    finally:
        os.close(fd)


def _write_if_changed(path: Path, data: bytes) -> None:
    if not (path.is_file() and path.read_bytes() == data):
        write_text(path, data.decode())


def _rig_files(plan: Plan, out: Path, variant: str, prog: Progress) -> tuple[dict, dict]:
    """Write ``rigs/RIG.*`` for every rig the sequences use (a file whose
    bytes are already those is left alone); returns ``({rig: {"camera_files":
    {suffix: sha256}, "rays": sha256 or None}}, {rig: description})``."""
    used = sorted({s.rig for s in plan.sequences})
    shas, descs = {}, {}
    for rig_id in used:
        prog.stage(f"rig {rig_id}: camera model")
        desc, files = rig_description(plan.rigs[rig_id], variant, plan.spp)
        paths = L.rig_paths(rig_id)
        for suffix, text in files.items():
            _write_if_changed(out / paths[suffix], text.encode())
        rays = None
        if plan.groundtruth == "depth":
            prog.stage(f"rig {rig_id}: its rays")
            rays = write_rig_rays(plan.rigs[rig_id], variant, out / paths["rays"])
        desc["rays"] = paths["rays"] if rays else None
        _write_if_changed(out / paths["json"],
                          (json.dumps(desc, indent=2, allow_nan=False) + "\n").encode())
        shas[rig_id] = {"camera_files": {s: hashlib.sha256(t.encode()).hexdigest()
                                         for s, t in files.items()}, "rays": rays}
        descs[rig_id] = desc
    return shas, descs


def _with_rig_files(spec: dict, rig_shas: dict) -> dict:
    """The frame's specification with its rig's files' checksums (a changed
    rig file changes the frame)."""
    spec["camera_files"] = rig_shas[spec["rig"]["id"]]["camera_files"]
    if rig_shas[spec["rig"]["id"]]["rays"]:
        spec["rig_rays"] = rig_shas[spec["rig"]["id"]]["rays"]
    return spec


def _specs(plan: Plan, variant: str, rig_shas: dict):
    out = []
    for spec in plan.frames(variant):
        _with_rig_files(spec, rig_shas)
        out.append((spec, spec_sha256(spec)))
    return out


class _State:
    """The client's view of every frame: index rows, failures, the log."""

    def __init__(self, out: Path, specs, run: str):
        self.out, self.run = out, run
        self.rows = {spec["frame_id"]: L.index_row(spec, sha, "pending") for spec, sha in specs}
        self.failures: dict = {}
        self.last_write = 0.0
        self.write_cost = 0.0
        self.log = open(out / "log.jsonl", "a", buffering=1)

    def done(self, spec, sha, record, record_sha):
        self.rows[spec["frame_id"]] = L.index_row(spec, sha, "done", record, record_sha)
        self.failures.pop(spec["frame_id"], None)

    def failed(self, spec, sha, result):
        self.rows[spec["frame_id"]] = L.index_row(spec, sha, "failed", error=result["error"])
        self.failures[spec["frame_id"]] = {k: result.get(k) for k in
                                           ("error", "traceback", "worker", "attempts")}

    def note(self, result: dict):
        entry = {"time": datetime.now(timezone.utc).isoformat(timespec="milliseconds"),
                 "run": self.run, **{k: result.get(k) for k in
                                     ("frame_id", "status", "worker", "seconds", "rss", "error")}}
        self.log.write(json.dumps(entry) + "\n")

    def write(self, force: bool = False):
        now = time.perf_counter()
        if not force and now - self.last_write < self.write_cost / INDEX_SHARE:
            return
        write_text(self.out / "index.csv", L.index_text(self.rows.values()))
        L.write_json(self.out / "failures.json", {
            "format": "raycga.dataset-failures", "format_version": 1,
            "failures": [{"frame_id": k, **v} for k, v in sorted(self.failures.items())]})
        self.last_write = time.perf_counter()
        self.write_cost = self.last_write - now

    def close(self):
        self.log.close()


def _sequence_poses(out: Path, plan: Plan, specs, rows) -> None:
    """``frames/SEQ/groundtruth.txt``: the TUM lines of each sequence's complete frames."""
    by_seq: dict = {}
    for spec, _ in specs:
        if rows[spec["frame_id"]]["status"] == "done":
            by_seq.setdefault(spec["sequence"], []).append(spec["tum"])
    for seq in plan.sequences:
        lines = by_seq.get(seq.id, [])
        if not lines:
            continue
        text = (f"# raycga dataset: {seq.id} (rig {seq.rig}, scene {seq.scene}, trajectory "
                f"{seq.trajectory}), {len(lines)} complete frames\n"
                "# world-from-rig (see dataset.json: conventions.pose)\n"
                "# timestamp tx ty tz qx qy qz qw\n" + "\n".join(lines) + "\n")
        _write_if_changed(out / "frames" / seq.id / "groundtruth.txt", text.encode())


def _verify_all(out: Path, specs, prog: Progress, verify: str) -> dict:
    """``frame_id -> (record, record_sha)`` of the frames complete on disk."""
    found = {}

    def check(item):
        spec, sha = item
        record, _ = L.verify_frame(out, spec, sha, verify)
        if record is None:
            return spec["frame_id"], None
        return spec["frame_id"], (record, L.sha256_file(out / L.record_path(spec)))

    with prog.count(len(specs), "frames", "verifying") as bar, ThreadPoolExecutor(4) as pool:
        for fid, got in pool.map(check, specs):
            if got is not None:
                found[fid] = got
            bar.update(1)
    return found


def run_dataset(manifest, out, *, scheduler: str = "local", workers: int | None = None,
                threads_per_worker: int | None = None, variant: str | None = None,
                progress: bool | Progress = True, retries: int = 2,
                recycle_after: int = RECYCLE_AFTER, verify: str = "checksums") -> Summary:
    """Render the dataset of ``manifest`` (a path or a :class:`Plan`) into the
    folder ``out``; see the module notes.  A script that runs it on a
    LocalCluster does so under ``if __name__ == "__main__":`` (the workers are
    started by multiprocessing's ``spawn``, which imports the script again).

    Parameters
    ----------
    scheduler : str
        ``"local"`` (a LocalCluster of ``workers`` processes), ``"none"``
        (in this process) or a Dask scheduler's address (``tcp://HOST:PORT``).
    workers : int, optional
        Worker processes of the LocalCluster (default: one per two cores, at
        least one).
    threads_per_worker : int, optional
        Rendering threads of each worker (Dr.Jit's pool; default all cores).
    variant : str, optional
        The Mitsuba variant (default: the manifest's, else ``llvm_ad_rgb``).
    retries : int
        Retries of a frame after an exception that is not raycga's own.
    recycle_after : int
        Frames a Dask worker renders before it is replaced by a fresh
        process (0: never).
    verify : str
        How the frames on disk are checked: ``"checksums"`` (every file's
        SHA-256, the default) or ``"sizes"`` (the records and the files'
        sizes only; :func:`raycga.datasets.layout.verify_frame`).

    Returns
    -------
    Summary
    """
    t0 = time.perf_counter()
    plan = manifest if isinstance(manifest, Plan) else load_manifest(manifest)
    variant = variant or plan.variant
    prog = progress if isinstance(progress, Progress) else Progress(bool(progress))
    if scheduler not in ("local", "none") and "://" not in scheduler:
        raise UsageError(f"--scheduler: expected 'local', 'none' or a scheduler address "
                         f"(tcp://HOST:PORT), got '{scheduler}'")
    if workers is None:
        workers = max(1, (os.cpu_count() or 1) // 2)
    if workers < 1:
        raise UsageError(f"--workers: must be positive (got {workers})")
    if verify not in L.VERIFY:
        raise UsageError(f"--verify: expected one of {', '.join(L.VERIFY)}, got '{verify}'")
    R.set_variant(variant)                       # an unusable variant: exit 2 before any work
    out = check_output_dir(out, "--out").resolve()
    out.mkdir(parents=True, exist_ok=True)
    with _dataset_lock(out):
        L.clear_staging(out)
        rig_shas, descs = _rig_files(plan, out, variant, prog)
        specs = _specs(plan, variant, rig_shas)
        _write_if_changed(out / "manifest.toml", plan.text.encode())
        desc = L.describe(plan, variant, descs, len(specs))
        _write_if_changed(out / "dataset.json",
                          (json.dumps(desc, indent=2, allow_nan=False) + "\n").encode())
        _write_if_changed(out / "README.md", L.readme(desc).encode())
        found = _verify_all(out, specs, prog, verify)
        state = _State(out, specs, secrets.token_hex(4))
        summary = Summary(out, len(specs), complete_before=len(found))
        for spec, sha in specs:
            if spec["frame_id"] in found:
                state.done(spec, sha, *found[spec["frame_id"]])
        state.write(force=True)
        scenes = plan.scenes
        tasks = [{"spec": spec, "spec_sha256": sha, "root": str(out),
                  "scene_path": scenes[spec["scene"]["id"]].path, "threads": threads_per_worker,
                  "verify": verify}
                 for spec, sha in specs if spec["frame_id"] not in found]
        try:
            with contextlib.ExitStack() as stack:
                if not tasks:
                    results = iter(())
                elif scheduler == "none":
                    R.set_thread_count(threads_per_worker)
                    results = _in_process(tasks, retries)
                else:
                    where = scheduler if scheduler != "local" else \
                        f"a LocalCluster of {workers} workers"
                    prog.stage(f"starting Dask ({where})")
                    client = stack.enter_context(cluster.connect(scheduler, workers))
                    seen = client.run(cluster.worker_sees, str(out))
                    if not seen:
                        prog.stage("the cluster has no workers yet: the frames wait for them")
                    blind = [w for w, ok in seen.items() if not ok]
                    if blind:
                        raise UsageError(f"--out '{out}': Dask worker(s) {', '.join(blind)} "
                                         "cannot write there (the dataset folder must be on a "
                                         "file system the workers share, at the same path)")
                    results = cluster.submit_all(client, tasks, retries, recycle_after)
                    stack.callback(results.close)            # cancels what is left, first
                desc = f"dataset ({summary.complete_before} complete)" if found else "dataset"
                with prog.count(len(tasks), "frames", desc) as bar:
                    for task, result in results:
                        spec = task["spec"]
                        if result["status"] in ("done", "skipped"):
                            state.done(spec, task["spec_sha256"], result["record"],
                                       result["record_sha256"])
                            summary.rendered += 1
                        else:
                            state.failed(spec, task["spec_sha256"], result)
                        state.note(result)
                        state.write()
                        bar.update(1)
        finally:
            state.write(force=True)
            state.close()
            # every task of this run has ended (or, interrupted on a cluster, may be ending:
            # one whose staging folder goes fails whole): what staging is left is garbage
            L.clear_staging(out)
        summary.failures = {k: v["error"] for k, v in state.failures.items()}
        summary.failed = len(summary.failures)
        _sequence_poses(out, plan, specs, state.rows)
    summary.seconds = time.perf_counter() - t0
    return summary


# ------------------------------------------------------------------ estimates

#: The per-pixel cost model of :func:`estimate` (``--dry-run`` without
#: ``--calibrate``), measured by ``benchmarks/bench_dataset.py --frames 100``
#: on this project's 2-core machine (the para line scene, ``path`` of depth
#: 3, llvm_ad_rgb, 1024^2, 16 spp; README: Datasets), on the Dask worker:
#: render core-seconds per sample (0.74 s a frame on 2 cores); seconds per
#: pixel of the image files (EXR and PNG, encoded at once, checksummed and
#: committed: 0.13 s a frame), of each frame's ground truth (``groundtruth``
#: "depth": the depth traced, and its encoding beside the images', 0.09 s;
#: "world": every layer computed, written and checksummed, 2.4 s) and of a
#: rig's rays (once per rig, "depth": 2.5 to 3.3 s at 1024^2, the client's);
#: bytes per pixel of each file at its bound (float32 uncompressed: the
#: image's RGB, the depth, the rays' 13 channels; the PNG's 8-bit RGB; the
#: line scene's compress to 0.17, 0.04, 0.3 and 22 B/px), the "world" file's
#: as measured (26 MB a frame).  A loaded machine takes up to twice as long.
COST_MODEL = {
    "render_core_seconds_per_sample": 8.8e-8,
    "files_seconds_per_pixel": 1.3e-7,
    "image_bytes_per_pixel": 12.0,
    "preview_bytes_per_pixel": 3.0,
    "groundtruth_seconds_per_pixel": {"depth": 8.2e-8, "world": 2.3e-6},
    "groundtruth_bytes_per_pixel": {"depth": 4.0, "world": 25.2},
    "rays_seconds_per_pixel": 3.0e-6,
    "rays_bytes_per_pixel": 52.0,
}


def estimate(plan: Plan, calibration: dict | None = None, cores: int | None = None) -> dict:
    """Frames, samples and estimates of time and disk for ``plan``.

    Without ``calibration`` the per-pixel :data:`COST_MODEL`; with one (the
    result of :func:`calibrate`), its measured seconds and bytes scaled by
    each frame's pixels (and samples, for the render).  The time is that of
    one worker using ``cores`` cores (default this machine's); divide by the
    number of such workers of a cluster.
    """
    cores = cores or os.cpu_count() or 1
    c = dict(COST_MODEL)
    mode = plan.groundtruth
    for k in ("groundtruth_seconds_per_pixel", "groundtruth_bytes_per_pixel"):
        c[k] = c[k][mode] if mode else 0.0
    if calibration:
        c.update(calibration["model"])
    frames = pixels = samples = 0
    seconds = disk = 0.0
    if mode == "depth":                        # each rig's rays, once
        for rig_id in sorted({s.rig for s in plan.sequences}):
            W, H = plan.rigs[rig_id].resolution
            seconds += W * H * c["rays_seconds_per_pixel"]
            disk += W * H * c["rays_bytes_per_pixel"]
    for seq in plan.sequences:
        n = plan.trajectories[seq.trajectory].frames
        W, H = plan.rigs[seq.rig].resolution
        px = W * H
        frames += n
        pixels += n * px
        samples += n * px * plan.spp
        per = px * plan.spp * c["render_core_seconds_per_sample"] / cores + \
            px * c["files_seconds_per_pixel"]
        b = px * (c["image_bytes_per_pixel"] + c["preview_bytes_per_pixel"])
        per += px * c["groundtruth_seconds_per_pixel"]
        b += px * c["groundtruth_bytes_per_pixel"]
        seconds += n * per
        disk += n * b
    return {"frames": frames, "sequences": len(plan.sequences), "pixels": pixels,
            "samples": samples, "seconds": seconds, "bytes": disk, "cores": cores,
            "method": ("a calibration: " + calibration["what"]) if calibration else
            "the per-pixel cost model (raycga.datasets.engine.COST_MODEL, measured on a 2-core "
            "machine; the image EXR at its uncompressed bound)"}


def calibrate(plan: Plan, variant: str | None = None, threads: int | None = None) -> dict:
    """Render two frames of the plan's costliest sequence (most pixels x
    samples) in this process, into a temporary folder, and measure the second
    (the first pays for loading); returns the model :func:`estimate` takes."""
    variant = variant or plan.variant
    R.set_variant(variant)
    R.set_thread_count(threads)
    seq = max(plan.sequences, key=lambda s: plan.rigs[s.rig].resolution[0]
              * plan.rigs[s.rig].resolution[1])
    rig = plan.rigs[seq.rig]
    W, H = rig.resolution
    px = W * H
    specs = [s for s in plan.frames(variant) if s["sequence"] == seq.id][:2]
    with tempfile.TemporaryDirectory(prefix="raycga-calibration-") as name:
        tmp = Path(name)
        t_rig = time.perf_counter()
        rig_shas, _ = _rig_files(plan_subset(plan, seq), tmp, variant, Progress(False))
        t_rig = time.perf_counter() - t_rig
        rays = tmp / L.rig_paths(seq.rig)["rays"]
        rays_bytes = rays.stat().st_size if rays.is_file() else 0
        result = None
        for spec in specs:
            _with_rig_files(spec, rig_shas)
            result = render_frame({"spec": spec, "spec_sha256": spec_sha256(spec),
                                   "root": str(tmp), "scene_path": plan.scenes[seq.scene].path,
                                   "threads": threads})
            if result["status"] == "failed":
                raise UsageError(f"calibration frame {spec['frame_id']}: {result['error']}")
    s, files = result["seconds"], result["record"]["files"]
    cores = os.cpu_count() or 1
    model = {"render_core_seconds_per_sample": s["render"] * cores / (px * plan.spp),
             "files_seconds_per_pixel": (s.get("write", 0.0) + s.get("checksums", 0.0)
                                         + s.get("commit", 0.0) + s.get("move", 0.0)) / px,
             "groundtruth_seconds_per_pixel": s.get("groundtruth", 0.0) / px,
             # (the ground truth's checksum is counted with the files)
             "image_bytes_per_pixel": files["image"]["bytes"] / px,
             "preview_bytes_per_pixel": files["preview"]["bytes"] / px,
             "groundtruth_bytes_per_pixel": sum(files.get(role, {"bytes": 0})["bytes"]
                                                for role in ("depth", "groundtruth")) / px,
             # the rig's files, its rays with them: a bound of the rays' time
             "rays_seconds_per_pixel": t_rig / px if rays_bytes else 0.0,
             "rays_bytes_per_pixel": rays_bytes / px}
    return {"model": model, "what": f"frame {specs[-1]['frame_id']} rendered here ({W}x{H}, "
                                    f"{plan.spp} spp: render {s['render']:.2f} s, ground truth "
                                    f"{s.get('groundtruth', 0.0):.2f} s), scaled by pixels and "
                                    "samples"}


def plan_subset(plan: Plan, seq) -> Plan:
    """The plan reduced to one sequence."""
    sub = Plan(**{k: getattr(plan, k) for k in plan.__dataclass_fields__})
    sub.sequences = [seq]
    return sub


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} TB"


def format_estimate(est: dict) -> str:
    """The lines ``--dry-run`` prints."""
    h = est["seconds"] / 3600.0
    return "\n".join([
        f"{est['frames']} frames in {est['sequences']} sequences ({est['pixels'] / 1e6:.3g} "
        f"Mpixel, {est['samples'] / 1e9:.3g} G samples)",
        f"time: about {est['seconds']:.0f} s ({h:.2g} h) for one worker of {est['cores']} "
        "cores (divide by the workers of a cluster)",
        f"disk: about {_size(est['bytes'])}",
        f"estimated from {est['method']}"])


def dry_run(manifest, calibrate_frames: bool = False, variant: str | None = None,
            threads: int | None = None) -> str:
    """The text of ``--dry-run``: the plan's frame count and estimates."""
    plan = manifest if isinstance(manifest, Plan) else load_manifest(manifest)
    cal = calibrate(plan, variant, threads) if calibrate_frames else None
    return format_estimate(estimate(plan, cal))


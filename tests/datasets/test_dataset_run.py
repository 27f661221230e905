"""Datasets rendered for real: in this process, on a real Dask scheduler with
two worker processes (one killed mid-frame), on a LocalCluster that recycles
its worker, resumed after corruption and after an interruption; every
result compared file by file with the single-process run."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from distributed import Client

from conftest import use_variant
from scipy.spatial.transform import Rotation

from raycga.datasets import frame_groundtruth, load_manifest, read_index, run_dataset, verify_frame
from raycga.datasets.engine import calibrate, estimate
from raycga.datasets.frames import current_frame
from raycga.errors import UsageError

pytestmark = pytest.mark.mitsuba

ROOT = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).parent / "dask"

MANIFEST = """
[dataset]
name = "tiny"
seed = 11
spp = 2
resolution = 96

[[rigs]]
builder = "para"

[[rigs]]
builder = "spherical"            # non-central: no camera files

[[scenes]]
shipped = "lines"

[[trajectories]]
name = "walk"
random = { translation = [[-0.5, 0.5], [-0.5, 0.5], [0.0, 0.3]], tilt_deg = [0, 5] }
frames = 5
"""
FRAMES = 10
SKIP = {"log.jsonl", ".raycga-dataset.lock"}


def dataset_files(d: Path) -> dict:
    """Every file of a dataset (but the run log and the lock), by path: its SHA-256."""
    return {p.relative_to(d).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file() and p.name not in SKIP}


def hidden_dirs(d: Path) -> list:
    return [p for p in (d / "frames").rglob(".*") if p.is_dir()]


def records(d: Path) -> int:
    return len(list((d / "frames").glob("*/*[0-9].json"))) if (d / "frames").is_dir() else 0


def env():
    return dict(os.environ, PYTHONPATH=str(ROOT))


def cli(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "raycga", "dataset", *map(str, args)],
                            cwd=ROOT, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kw)


@pytest.fixture(scope="module")
def manifest(tmp_path_factory):
    p = tmp_path_factory.mktemp("manifest") / "tiny.toml"
    p.write_text(MANIFEST)
    return p


@pytest.fixture(scope="module")
def reference(manifest, tmp_path_factory):
    """The dataset rendered in this process, without Dask."""
    use_variant("llvm_ad_rgb")
    out = tmp_path_factory.mktemp("reference") / "ds"
    s = run_dataset(manifest, out, scheduler="none", progress=False)
    assert (s.total, s.rendered, s.failed) == (FRAMES, FRAMES, 0)
    return out


def test_a_dataset_is_complete_described_and_checksummed(reference):
    rows = read_index(reference)
    assert len(rows) == FRAMES and {r["status"] for r in rows} == {"done"}
    for r in rows:
        record = json.loads((reference / r["record"]).read_text())
        assert verify_frame(reference, record["spec"], r["spec_sha256"])[0] is not None
        assert hashlib.sha256((reference / r["record"]).read_bytes()).hexdigest() == \
            r["record_sha256"]
        assert r["groundtruth"] == ""                 # "depth": the rays are the rig's
        for role in ("image", "preview", "depth", "pose"):
            data = (reference / r[role]).read_bytes()
            assert hashlib.sha256(data).hexdigest() == r[f"{role}_sha256"], role
        tum = (reference / r["pose"]).read_text().splitlines()[1].split()
        assert tum[1:] == [r[k] for k in ("tx", "ty", "tz", "qx", "qy", "qz", "qw")]
        if r["rig"] == "para":                 # central: the rig's camera files, verbatim
            for role, suffix in (("omnidir", ".omnidir.json"), ("opencv", ".opencv.yaml"),
                                 ("kalibr", ".kalibr.yaml")):
                assert (reference / r[role]).read_bytes() == \
                    (reference / "rigs" / f"para{suffix}").read_bytes()
        else:                                  # non-central: the rays are the model
            assert r["omnidir"] == r["opencv"] == r["kalibr"] == ""
        gt = frame_groundtruth(reference, r["frame_id"])
        m = gt["mask"] > 0
        assert gt["mask"].shape == (96, 96) and 500 < m.sum() < 96 * 96
        assert np.all(np.isinf(gt["depth"][~m])) and np.isfinite(gt["depth"][m]).any()
        assert np.allclose(np.linalg.norm(gt["ray_d"][m], axis=-1), 1.0, atol=1e-5)
    seeds = {r["seed"] for r in rows}
    assert len(seeds) > 1
    desc = json.loads((reference / "dataset.json").read_text())
    assert desc["frames"] == FRAMES and "camera_files" in desc["conventions"]
    assert "## Conventions" in (reference / "README.md").read_text()
    assert json.loads((reference / "failures.json").read_text())["failures"] == []
    for seq in ("para__lines__walk", "spherical__lines__walk"):
        lines = (reference / "frames" / seq / "groundtruth.txt").read_text().splitlines()
        assert len([ln for ln in lines if not ln.startswith("#")]) == 5
    assert not hidden_dirs(reference)


def test_the_camera_files_and_the_pose_project_the_ground_truth(reference):
    """The documented convention, with the real cv2.omnidir: a world point on a
    pixel's ground-truth ray, taken into the rig's frame by the frame's TUM
    pose, lands on that pixel's centre; the world point itself, with the
    rig-frame files alone, does not (the pose matters)."""
    for r in (r for r in read_index(reference) if r["rig"] == "para"):
        cam = json.loads((reference / r["omnidir"]).read_text())
        gt = frame_groundtruth(reference, r["frame_id"])
        jj, ii = np.nonzero(gt["mask"] > 0)
        X = gt["ray_o"][jj, ii].astype(np.float64) + 3.0 * gt["ray_d"][jj, ii]
        t = np.array([float(r[k]) for k in ("tx", "ty", "tz")])
        q = np.array([float(r[k]) for k in ("qx", "qy", "qz", "qw")])
        Rq = Rotation.from_quat(q).as_matrix()       # TUM: x, y, z, w (scipy's order)
        X_rig = (X - t) @ Rq                       # R^T (X - t), row vectors
        args = (np.array(cam["rvec"]), np.array(cam["tvec"]), np.array(cam["K"]),
                float(cam["xi"]), np.array(cam["D"]))
        px = cv2.omnidir.projectPoints(X_rig.reshape(-1, 1, 3), *args)[0].reshape(-1, 2)
        err = np.hypot(px[:, 0] - ii, px[:, 1] - jj)
        assert err.max() < 1e-4, (r["frame_id"], err.max())
        wrong = cv2.omnidir.projectPoints(X.reshape(-1, 1, 3), *args)[0].reshape(-1, 2)
        assert np.nanmedian(np.hypot(wrong[:, 0] - ii, wrong[:, 1] - jj)) > 1.0


def test_the_rig_rays_posed_are_the_world_ground_truth(reference, manifest, tmp_path):
    """groundtruth "depth" (the rig's rays once, a depth per frame) against
    "world" (every layer per frame, from the posed sensor): the same images,
    byte for byte, the same depth, bit for bit, and the rays posed equal to
    the sensor's own up to float32 rounding; a rays
    file changed on disk is refused, and a rerun writes it back without
    rendering a frame."""
    m = tmp_path / "world.toml"
    m.write_text(manifest.read_text().replace("resolution = 96",
                                              'resolution = 96\ngroundtruth = "world"'))
    world = tmp_path / "world"
    s = run_dataset(m, world, scheduler="none", progress=False)
    assert (s.rendered, s.failed) == (FRAMES, 0)
    assert not list((world / "rigs").glob("*.rays.exr"))
    rows, wrows = read_index(reference), read_index(world)
    for r, w in zip(rows, wrows):
        assert r["frame_id"] == w["frame_id"] and r["image_sha256"] == w["image_sha256"]
        assert w["depth"] == "" and w["groundtruth"].endswith(".gt.exr")
        a, b = frame_groundtruth(reference, r["frame_id"]), frame_groundtruth(world, w["frame_id"])
        mask = b["mask"] > 0
        np.testing.assert_array_equal(a["mask"], b["mask"])
        for k, tol in (("ray_o", 2e-6), ("ray_d", 1e-6), ("normal", 1e-6), ("mirror", 2e-6)):
            assert np.abs(a[k][mask] - b[k][mask]).max() < tol, (r["frame_id"], k)
        np.testing.assert_array_equal(a["depth"], b["depth"])     # the sensor's own rays
        assert np.isfinite(a["depth"]).sum() > 20
    rays = world.parent / "ds-copy"
    shutil.copytree(reference, rays)
    f = rays / "rigs" / "para.rays.exr"
    good = f.read_bytes()
    f.write_bytes(good[:-1] + bytes([good[-1] ^ 1]))
    with pytest.raises(Exception, match="not the rig's rays"):
        frame_groundtruth(rays, rows[0]["frame_id"])
    for bad in ("para__lines__walk/000099", "para__lines__walk", "nowhere/000000"):
        with pytest.raises(UsageError, match="no complete frame"):
            frame_groundtruth(rays, bad)
    s = run_dataset(manifest, rays, scheduler="none", progress=False)
    assert (s.rendered, s.complete_before) == (0, FRAMES)
    assert f.read_bytes() == good


DILATING = """
[dataset]
seed = 3
spp = 1
resolution = 48
groundtruth = "{gt}"

[[rigs]]
builder = "hyper"

[[scenes]]
procedural = "room"
seed = 2

[[trajectories]]
name = "grow"
poses = [ {{ t = 0, translation = [0, 0, 0] }},
          {{ t = 1, translation = [0.2, -0.1, 0.1], axis = [0, 0, 1], angle_deg = 30, scale = 1.4 }} ]
scheme = "linear"
frames = 3
"""


def test_dilating_poses_give_the_world_ground_truth(tmp_path):
    """Key poses with a scale (§3.4): the rig's rays moved by a dilating pose
    are the posed sensor's, and the depth is the world's, not scaled again."""
    use_variant("llvm_ad_rgb")
    out = {}
    for gt in ("depth", "world"):
        m = tmp_path / f"{gt}.toml"
        m.write_text(DILATING.format(gt=gt))
        out[gt] = tmp_path / gt
        s = run_dataset(m, out[gt], scheduler="none", progress=False)
        assert (s.rendered, s.failed) == (3, 0), s.failures
    scales = [float(r["pose_scale"]) for r in read_index(out["depth"])]
    assert scales[0] == 1.0 and scales[-1] == pytest.approx(1.4)
    for r in read_index(out["depth"]):
        a, b = (frame_groundtruth(out[k], r["frame_id"]) for k in ("depth", "world"))
        np.testing.assert_array_equal(a["depth"], b["depth"])
        mask = b["mask"] > 0
        assert np.isfinite(b["depth"][mask]).all() and mask.sum() > 300
        for k in ("ray_o", "ray_d", "normal", "mirror"):
            assert np.abs(a[k][mask] - b[k][mask]).max() < 3e-6, (r["frame_id"], k)


@pytest.fixture
def dask_cluster(tmp_path):
    """A `dask scheduler` and two `dask worker` processes (no nannies) on
    127.0.0.1, random free ports; always torn down."""
    procs, logs = [], []
    sfile = tmp_path / "scheduler.json"

    def start(name, *args):
        log = open(tmp_path / f"{name}.log", "w")
        logs.append(log)
        p = subprocess.Popen([str(DASK), *map(str, args)], cwd=ROOT, env=env(), stdout=log,
                             stderr=subprocess.STDOUT, start_new_session=True)
        procs.append(p)
        return p

    client = None
    try:
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", sfile)
        deadline = time.time() + 120
        while not (sfile.is_file() and sfile.stat().st_size) and time.time() < deadline:
            assert procs[0].poll() is None, (tmp_path / "scheduler.log").read_text()
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        workers = [start(f"worker{i}", "worker", address, "--nthreads", "1", "--no-nanny",
                         "--host", "127.0.0.1", "--no-dashboard", "--name", f"w{i}")
                   for i in range(2)]
        client = Client(address, timeout=60)
        client.wait_for_workers(2, timeout=180)
        yield address, workers, client
    finally:
        if client is not None:
            client.close()
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=15)
        for log in logs:
            log.close()


def test_a_real_cluster_with_a_worker_killed_mid_frame_gives_the_same_bytes(
        manifest, reference, dask_cluster, tmp_path):
    address, workers, client = dask_cluster
    out = tmp_path / "ds"
    run = cli(manifest, "--out", out, "--scheduler", address, "-t", "1", "-q")
    try:
        killed = None
        deadline = time.time() + 300
        while run.poll() is None and time.time() < deadline and killed is None:
            if records(out) >= 1:
                busy = {a: f for a, f in client.run(current_frame).items() if f}
                if busy:
                    addr, frame = next(iter(busy.items()))
                    pid = client.run(os.getpid, workers=[addr])[addr]
                    assert pid in {w.pid for w in workers}
                    os.kill(pid, signal.SIGKILL)
                    killed = (frame, pid)
            time.sleep(0.05)
        stdout, stderr = run.communicate(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert killed is not None, "no worker was caught mid-frame"
    assert run.returncode == 0, stderr
    assert f"{FRAMES}/{FRAMES} frames complete" in stdout
    assert [w.poll() for w in workers].count(-signal.SIGKILL) == 1
    assert dataset_files(out) == dataset_files(reference)
    assert not hidden_dirs(out)
    frame, pid = killed
    done_by = [json.loads(ln)["worker"] for ln in (out / "log.jsonl").read_text().splitlines()
               if json.loads(ln)["frame_id"] == frame]
    assert done_by and not done_by[-1].endswith(f":{pid}"), done_by


def test_a_local_cluster_recycles_its_worker_and_gives_the_same_bytes(manifest, reference,
                                                                     tmp_path):
    out = tmp_path / "ds"
    s = run_dataset(manifest, out, scheduler="local", workers=1, threads_per_worker=1,
                    recycle_after=3, progress=False)
    assert (s.done, s.failed) == (FRAMES, 0)
    log = [json.loads(ln) for ln in (out / "log.jsonl").read_text().splitlines()]
    # a process renders 3 frames and the one it had begun when the third ended; it hands
    # every result to the client before it ends: 10 frames need 3 processes at least
    per = {w: sum(e["status"] == "done" for e in log if e["worker"] == w)
           for w in {e["worker"] for e in log}}
    assert len(per) >= 3 and max(per.values()) <= 4, per
    assert sum(per.values()) + sum(e["status"] == "skipped" for e in log) == FRAMES
    assert dataset_files(out) == dataset_files(reference)


def test_resume_renders_only_the_missing_and_corrupt_frames(reference, manifest, tmp_path):
    out = tmp_path / "ds"
    shutil.copytree(reference, out)
    rows = read_index(out)
    gt = out / rows[1]["depth"]
    data = bytearray(gt.read_bytes())
    data[len(data) // 2] ^= 0xFF                        # one flipped byte, same size
    gt.write_bytes(bytes(data))
    (out / rows[5]["preview"]).unlink()
    (out / rows[8]["record"]).write_text("{")           # an unreadable record
    s = run_dataset(manifest, out, scheduler="none", progress=False, verify="sizes")
    assert (s.rendered, s.complete_before, s.failed) == (2, FRAMES - 2, 0)   # sizes: not the byte
    assert dataset_files(out) != dataset_files(reference)
    s = run_dataset(manifest, out, scheduler="none", progress=False)
    assert (s.rendered, s.complete_before, s.failed) == (1, FRAMES - 1, 0)
    assert dataset_files(out) == dataset_files(reference)
    s = run_dataset(manifest, out, scheduler="none", progress=False)
    assert (s.rendered, s.complete_before) == (0, FRAMES)


def test_an_interrupted_run_leaves_a_valid_index_and_resumes(tmp_path):
    m = tmp_path / "long.toml"
    m.write_text(MANIFEST.replace("frames = 5", "frames = 20"))
    out = tmp_path / "ds"
    run = cli(m, "--out", out, "--scheduler", "none", "-q")
    try:
        deadline = time.time() + 300
        while run.poll() is None and records(out) < 2 and time.time() < deadline:
            time.sleep(0.05)
        run.send_signal(signal.SIGINT)
        _, stderr = run.communicate(timeout=120)
    finally:
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert run.returncode == 130, stderr
    assert "interrupted" in stderr
    rows = read_index(out)
    assert len(rows) == 40
    done = [r for r in rows if r["status"] == "done"]
    # the first frame's result reached the index (the second's may not have: the signal can
    # come between its commit and its result, and the next run finds it complete on disk)
    assert 1 <= len(done) <= records(out) < 40
    assert {r["status"] for r in rows} <= {"done", "pending"}
    for r in done:
        record = json.loads((out / r["record"]).read_text())
        assert verify_frame(out, record["spec"], r["spec_sha256"])[0] is not None
    assert not hidden_dirs(out)
    use_variant("llvm_ad_rgb")
    s = run_dataset(m, out, scheduler="none", progress=False)
    assert s.done == 40 and s.complete_before >= len(done) and s.failed == 0
    assert {r["status"] for r in read_index(out)} == {"done"}


def test_failed_frames_are_recorded_and_the_others_rendered(tmp_path):
    use_variant("llvm_ad_rgb")
    broken = tmp_path / "broken.xml"
    broken.write_text('<scene version="3.0.0"><shape type="no_such_plugin"/></scene>\n')
    m = tmp_path / "m.toml"
    m.write_text(MANIFEST.replace("frames = 5", "frames = 2").replace(
        'builder = "spherical"            # non-central: no camera files', 'builder = "para"\n'
        'name = "para2"') + '[[scenes]]\nname = "broken"\nxml = "broken.xml"\n')
    out = tmp_path / "ds"
    s = run_dataset(m, out, scheduler="none", progress=False)
    assert (s.total, s.rendered, s.failed) == (8, 4, 4)
    rows = read_index(out)
    failed = [r for r in rows if r["status"] == "failed"]
    assert {r["scene"] for r in failed} == {"broken"} and len(failed) == 4
    assert all("no_such_plugin" in r["error"] for r in failed)
    fails = json.loads((out / "failures.json").read_text())["failures"]
    assert sorted(f["frame_id"] for f in fails) == sorted(r["frame_id"] for r in failed)
    assert all("RenderError" in f["error"] and "Traceback" in f["traceback"] for f in fails)
    again = run_dataset(m, out, scheduler="none", progress=False)
    assert (again.complete_before, again.rendered, again.failed) == (4, 0, 4)


def test_a_calibrated_estimate_scales_two_rendered_frames(manifest):
    use_variant("llvm_ad_rgb")
    plan = load_manifest(manifest)
    cal = calibrate(plan)
    est = estimate(plan, cal)
    model = estimate(plan)
    assert est["frames"] == model["frames"] == FRAMES and est["pixels"] == FRAMES * 96 * 96
    assert "rendered here (96x96, 2 spp" in est["method"] and "cost model" in model["method"]
    m = cal["model"]
    assert m["render_core_seconds_per_sample"] > 0 and m["groundtruth_seconds_per_pixel"] > 0
    # the disk estimate is the calibration frame's own files, per pixel, times the pixels,
    # and the two rigs' rays
    assert m["rays_bytes_per_pixel"] > 0
    assert est["bytes"] == pytest.approx(FRAMES * 96 * 96 * (
        m["image_bytes_per_pixel"] + m["preview_bytes_per_pixel"]
        + m["groundtruth_bytes_per_pixel"]) + 2 * 96 * 96 * m["rays_bytes_per_pixel"])
    assert 96 * 96 * 0.5 < m["groundtruth_bytes_per_pixel"] * 96 * 96 < 96 * 96 * 5   # 1 channel
    assert 96 * 96 * 5 < m["rays_bytes_per_pixel"] * 96 * 96 < 96 * 96 * 60   # 13 channels


KINDS = """
[dataset]
seed = 2
spp = 1
resolution = 64

[[rigs]]
builder = "hyper"
eccentricity = 1.5
semi_latus_rectum = 0.4166666666666667

[[rigs]]
builder = "ellipsoidal"
eccentricity = 0.5
semi_latus_rectum = 0.75

[[rigs]]
name = "shape"
builder = "para"
path = "shape"                   # the paraboloid shape and Mitsuba's orthographic camera

[[rigs]]
name = "moved"
builder = "hyper"
eccentricity = 1.5
displace = [0.05, -0.03, -0.1]   # non-central

[[scenes]]
procedural = "lines"
seed = 4
count = 6

[[scenes]]
procedural = "room"
seed = 9
integrator = { type = "path", max_depth = 4 }

[[trajectories]]
name = "one"
random = { translation = [[-0.3, 0.3], [-0.3, 0.3], [0, 0.2]], tilt_deg = [0, 4] }
frames = 1
"""


def test_every_kind_of_rig_and_procedural_scene_renders_with_its_model(tmp_path):
    """The perspective rigs, the shape path and a displaced rig, in procedural
    line sets and rooms: each frame complete, the central rigs' camera files
    projecting the ground truth, the shape path's ground truth the exact
    sensor's (its depth the scene's, not the mirror shape's 0)."""
    use_variant("llvm_ad_rgb")
    m = tmp_path / "kinds.toml"
    m.write_text(KINDS)
    out = tmp_path / "ds"
    s = run_dataset(m, out, scheduler="none", progress=False)
    assert (s.total, s.rendered, s.failed) == (8, 8, 0), s.failures
    for r in read_index(out):
        gt = frame_groundtruth(out, r["frame_id"])
        mask = gt["mask"] > 0
        img = cv2.imread(str(out / r["preview"]))
        assert mask.sum() > 300 and img.max() > 0, r["frame_id"]
        depth = gt["depth"][mask]
        assert np.median(depth[np.isfinite(depth)]) > 0.5, r["frame_id"]
        if r["rig"] == "moved":
            assert r["omnidir"] == ""
            continue
        cam = json.loads((out / r["omnidir"]).read_text())
        jj, ii = np.nonzero(mask)
        X = gt["ray_o"][jj, ii].astype(np.float64) + 2.0 * gt["ray_d"][jj, ii]
        Rq = Rotation.from_quat([float(r[k]) for k in ("qx", "qy", "qz", "qw")]).as_matrix()
        X_rig = (X - np.array([float(r[k]) for k in ("tx", "ty", "tz")])) @ Rq
        px = cv2.omnidir.projectPoints(X_rig.reshape(-1, 1, 3), np.array(cam["rvec"]),
                                       np.array(cam["tvec"]), np.array(cam["K"]),
                                       float(cam["xi"]), np.array(cam["D"]))[0].reshape(-1, 2)
        err = np.hypot(px[:, 0] - ii, px[:, 1] - jj)
        assert err.max() < 1e-4, (r["frame_id"], err.max())

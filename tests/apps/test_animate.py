"""`raycga animate`: a catadioptric rig moved along interpolated key poses.

The ground truth is checked against the frames themselves: the analytic line
images (the xi = 1 member of raycga.cameras.UnifiedCamera, eq. 16) of the scene's lines, projected with the
pose read back from groundtruth.txt and the intrinsics from camera.json, fall
on the bright pixels of the rendered frame, and do not for another frame's
pose.
"""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from raycga.animation.trajectory import frame_times, load_keys, parse_keys, read_tum, tum_lines
from raycga.apps.cli import main
from raycga.animation.motion import Interpolant
from raycga.errors import RenderError
from raycga.rendering.outputs import read_exr

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
RES = 128

# key poses in three forms: a matrix, a TUM-order quaternion, an axis and angle
c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
KEYS = {"scheme": "cubic", "poses": [
    {"t": 0.0, "matrix": [[c, -s, 0, 0.2], [s, c, 0, -0.3], [0, 0, 1, 0.1], [0, 0, 0, 1]]},
    {"t": 0.5, "translation": [1.0, 0.4, 0.3],
     "quaternion_xyzw": [0.0, 0.08715574274765817, 0.0, 0.9961946980917455]},
    {"t": 1.5, "translation": [1.6, 1.5, 0.5], "axis": [0.1, -0.1, 1.0], "angle_deg": 120.0},
]}
FRAMES = 5


def qmat(q):
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    d = tmp_path_factory.mktemp("anim")
    keys = d / "keys.json"
    keys.write_text(json.dumps(KEYS))
    out = d / "seq"
    r = subprocess.run([sys.executable, "-m", "raycga", "animate", str(SCENES / "lines_exact.xml"),
                        "-o", str(out), "--keys", str(keys), "--frames", str(FRAMES),
                        "--spp", "4", "--resolution", f"{RES}x{RES}", "--variant", "scalar_rgb",
                        "--quiet"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out


def test_sequence_files_and_ground_truth_format(sequence):
    names = sorted(p.name for p in sequence.iterdir())
    frames = [f"frame_{k:04d}.{e}" for k in range(FRAMES) for e in ("exr", "png", "omnidir.json",
                                                                    "opencv.yaml", "kalibr.yaml")]
    assert names == sorted(["camera.json", "groundtruth.txt"] + frames)
    t, c_, q = read_tum(sequence / "groundtruth.txt")
    np.testing.assert_allclose(t, np.linspace(0.0, 1.5, FRAMES), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-11)
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)          # continuous signs
    # first and last frames are the first and last key poses, as given
    np.testing.assert_allclose(c_[0], [0.2, -0.3, 0.1], atol=1e-11)
    np.testing.assert_allclose(qmat(q[0]), np.array(KEYS["poses"][0]["matrix"])[:3, :3],
                               atol=1e-11)
    a = np.array([0.1, -0.1, 1.0]) / np.linalg.norm([0.1, -0.1, 1.0])
    th = np.radians(120.0)
    want = np.r_[np.sin(th / 2) * a, np.cos(th / 2)]
    assert abs(abs(q[-1] @ want) - 1) < 1e-11
    np.testing.assert_allclose(c_[-1], [1.6, 1.5, 0.5], atol=1e-11)
    cam = json.loads((sequence / "camera.json").read_text())
    assert cam["model"] == "para-catadioptric" and cam["resolution"] == [RES, RES]
    assert cam["scheme"] == "cubic" and cam["pose_file"] == "groundtruth.txt"
    assert "world-from-camera" in cam["pose_convention"]
    assert [f["file"] for f in cam["frames"]] == [f"frame_{k:04d}.exr" for k in range(FRAMES)]
    np.testing.assert_allclose(cam["key_times"], [0.0, 0.5, 1.5])


def _para_model(cam, M):
    """The para-catadioptric model of camera.json's closed form (its plane-to-pixel
    map) at the frame's world-from-camera pose M."""
    from raycga.cameras import UnifiedCamera

    return UnifiedCamera.para_from_plane_map(cam["semi_latus_rectum"], cam["pixel_from_plane"],
                                             cam["resolution"], cam["theta_min_deg"],
                                             cam["theta_max_deg"], np.linalg.inv(M))


def _arc_hits(img, cam, tx, q, lines):
    """Fraction of the predicted line-image arcs that land on bright pixels."""
    M = np.eye(4)
    M[:3, :3] = qmat(q) * cam["rig_scale"]
    M[:3, 3] = tx
    pc = _para_model(cam, M)
    lum = img.mean(axis=-1)
    hits = []
    for ln in lines:
        for poly in pc.line_image(ln.p0, ln.p1).polyline:
            ij = np.floor(poly).astype(int)
            ij = ij[(ij.min(axis=1) >= 1) & (ij.max(axis=1) < RES - 1)]
            near = np.max([lum[ij[:, 1] + dv, ij[:, 0] + du]
                           for du in (-1, 0, 1) for dv in (-1, 0, 1)], axis=0)
            hits.append(near > 0.05)
    h = np.concatenate(hits)
    assert h.size > 200
    return h.mean()


def test_ground_truth_poses_are_the_rendered_poses(sequence):
    from raycga.rendering import render as R
    from raycga.rendering import scene as S

    cam = json.loads((sequence / "camera.json").read_text())
    t, tx, q = read_tum(sequence / "groundtruth.txt")
    R.set_variant("scalar_rgb")
    lines = S.lines(R.load_scene(SCENES / "lines_exact.xml", (RES, RES)))
    imgs = [read_exr(sequence / f"frame_{k:04d}.exr") for k in range(FRAMES)]
    for k in range(FRAMES):
        assert _arc_hits(imgs[k], cam, tx[k], q[k], lines) > 0.9
        j = (k + 2) % FRAMES                                # another frame's pose
        assert _arc_hits(imgs[k], cam, tx[j], q[j], lines) < 0.7
    assert np.abs(imgs[0] - imgs[-1]).mean() > 1e-3        # the rig moved


def test_frames_rerendered_from_the_tum_file_match(sequence):
    """Setting the sensor's to_world from groundtruth.txt reproduces the frame."""
    import mitsuba as mi
    from raycga.rendering import render as R

    cam = json.loads((sequence / "camera.json").read_text())
    _, tx, q = read_tum(sequence / "groundtruth.txt")
    R.set_variant("scalar_rgb")
    scene = R.load_scene(SCENES / "lines_exact.xml", (RES, RES))
    p = mi.traverse(scene.sensors()[0])
    k = 3
    M = np.eye(4)
    M[:3, :3] = qmat(q[k]) * cam["rig_scale"]
    M[:3, 3] = tx[k]
    p["to_world"] = type(p["to_world"])(M.tolist())
    p.update()
    img = R.render(scene, spp=4, seed=k, progress=False)
    ref = read_exr(sequence / f"frame_{k:04d}.exr")
    assert np.mean(np.abs(img - ref) > 1e-5) < 2e-3       # float32 pose rounding only
    assert np.abs(img - ref).mean() < 1e-4


def test_tum_round_trip_as_key_poses(tmp_path):
    rng = np.random.default_rng(0)
    M = np.stack([np.eye(4)] * 4)
    for k in range(4):
        a = rng.normal(size=3)
        a /= np.linalg.norm(a)
        th = rng.uniform(0, 3)
        K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        M[k, :3, :3] = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K
        M[k, :3, 3] = rng.normal(size=3)
    f = Interpolant(M, [0.0, 0.3, 1.0, 2.0], "bezier")
    ft = frame_times(f.times, 9)
    path = tmp_path / "traj.txt"
    path.write_text("# a comment\n" + tum_lines(ft, f(ft)))
    R, t, scheme = load_keys(path)
    np.testing.assert_allclose(t, ft)
    np.testing.assert_allclose(Interpolant(R, t, "linear").matrices(ft), f.matrices(ft),
                               atol=1e-11)


def _bad(tmp_path, *extra, keys=None, scene="lines_exact.xml"):
    out = tmp_path / "out"
    args = ["animate", str(SCENES / scene), "-o", str(out), "--frames", "3", "--spp", "1",
            "--resolution", "16x16", "--variant", "scalar_rgb", "--quiet", *extra]
    if keys is not None:
        kf = tmp_path / "keys.json"
        kf.write_text(keys if isinstance(keys, str) else json.dumps(keys))
        args += ["--keys", str(kf)]
    code = main(args)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name not in ("keys.json",)]
    return code, leftovers


@pytest.mark.parametrize("case,expect", [
    ("missing keys", "not found"),
    ("malformed", "malformed JSON"),
    ("shear", "key pose 1: the matrix is not a rigid motion"),
    ("one key", "at least 2 key poses, got 1"),
    ("times", "strictly increasing"),
    ("quadratic", "exactly 3 key poses, got 2"),
    ("not unit", "key pose 0: rotation quaternion 0 has norm 2"),
    ("not catadioptric", "not a 'catadioptric' rig"),
])
def test_bad_input_exits_2_with_no_output(tmp_path, capsys, case, expect):
    two = [{"t": 0.0, "translation": [0, 0, 0]}, {"t": 1.0, "translation": [1, 0, 0]}]
    kw = {}
    extra = []
    if case == "missing keys":
        extra = ["--keys", str(tmp_path / "nope.json")]
    elif case == "malformed":
        kw["keys"] = '{"poses": [}'
    elif case == "shear":
        kw["keys"] = {"poses": [two[0], {"matrix": [[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                                    [0, 0, 0, 1]]}]}
    elif case == "one key":
        kw["keys"] = {"poses": two[:1]}
    elif case == "times":
        kw["keys"] = {"poses": [two[0], dict(two[1], t=0.0)]}
    elif case == "quadratic":
        kw["keys"] = {"poses": two}
        extra = ["--scheme", "quadratic"]
    elif case == "not unit":
        kw["keys"] = {"poses": [dict(two[0], quaternion_wxyz=[2, 0, 0, 0]), two[1]]}
    elif case == "not catadioptric":
        kw["scene"] = "lines_shape.xml"
    code, leftovers = _bad(tmp_path, *extra, **kw)
    assert code == 2
    assert expect in capsys.readouterr().err
    assert leftovers == []                               # no output folder, no temp files


def test_frames_must_be_positive(tmp_path):
    with pytest.raises(SystemExit) as e:
        main(["animate", str(SCENES / "lines_exact.xml"), "-o", str(tmp_path / "o"),
              "--frames", "0"])
    assert e.value.code == 2


def test_failure_mid_sequence_leaves_nothing_behind(tmp_path, monkeypatch):
    from raycga.rendering import render as R

    calls = {"n": 0}
    real = R.render_image

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RenderError("the render has non-finite pixels")
        return real(*a, **k)

    monkeypatch.setattr(R, "render_image", flaky)
    out = tmp_path / "seq"
    code = main(["animate", str(SCENES / "lines_exact.xml"), "-o", str(out), "--frames", "4",
                 "--spp", "1", "--resolution", "16x16", "--variant", "scalar_rgb", "--quiet"])
    assert code == 2 and calls["n"] == 3
    assert list(tmp_path.iterdir()) == []


def test_rerun_replaces_a_longer_earlier_sequence(tmp_path):
    out = tmp_path / "seq"
    common = [str(SCENES / "lines_exact.xml"), "-o", str(out), "--spp", "1", "--resolution",
              "16x16", "--variant", "scalar_rgb", "--quiet", "--scheme", "linear"]
    assert main(["animate", *common, "--frames", "4"]) == 0
    (out / "notes.txt").write_text("mine")
    assert main(["animate", *common, "--frames", "2"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "camera.json", *sorted(f"frame_{k:04d}.{e}" for k in range(2) for e in (
            "exr", "png", "omnidir.json", "opencv.yaml", "kalibr.yaml")), "groundtruth.txt",
        "notes.txt"]
    assert len(read_tum(out / "groundtruth.txt")[0]) == 2


def test_hyper_catadioptric_rig_sequence(tmp_path):
    """A perspective rig moves too: every frame's sidecar projects world points where
    the unified model of the frame's TUM pose puts them."""
    from raycga.cameras import UnifiedCamera, opencv_project

    out = tmp_path / "seq"
    r = subprocess.run([sys.executable, "-m", "raycga", "animate",
                        str(SCENES / "hyper_lines_exact.xml"), "-o", str(out), "--frames", "3",
                        "--spp", "1", "--resolution", "32x32", "--variant", "scalar_rgb",
                        "--quiet"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    cam = json.loads((out / "camera.json").read_text())
    assert cam["model"] == "hyper-catadioptric" and "omnidir" in cam["projection"]
    t, tx, q = read_tum(out / "groundtruth.txt")
    rng = np.random.default_rng(5)
    for k in range(3):
        side = json.loads((out / f"frame_{k:04d}.omnidir.json").read_text())
        M = np.eye(4)
        M[:3, :3] = qmat(q[k]) * cam["rig_scale"]
        M[:3, 3] = tx[k]
        uc = UnifiedCamera.hyper(cam["eccentricity"], cam["semi_latus_rectum"], (32, 32),
                                      fov=cam["fov_deg"], theta_min=cam["theta_min_deg"],
                                      theta_max=cam["theta_max_deg"], world_from_local=M)
        d = rng.normal(size=(50, 3))
        d[:, 2] = -np.abs(d[:, 2])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        p_w = (d * rng.uniform(3, 8, (50, 1))) @ M[:3, :3].T + M[:3, 3]
        px, vis = uc.project(p_w)
        assert vis.sum() > 10
        np.testing.assert_allclose(opencv_project(p_w[vis], side) + 0.5, px[vis], atol=2e-3)


def test_frame_sidecars_agree_with_the_tum_poses(sequence):
    """Each frame's cv2.omnidir sidecar projects a world point where the frame's TUM
    pose and camera.json's para-catadioptric model put it."""
    from raycga.cameras import opencv_project

    cam = json.loads((sequence / "camera.json").read_text())
    t, tx, q = read_tum(sequence / "groundtruth.txt")
    rng = np.random.default_rng(4)
    for k in range(FRAMES):
        side = json.loads((sequence / f"frame_{k:04d}.omnidir.json").read_text())
        M = np.eye(4)
        M[:3, :3] = qmat(q[k]) * cam["rig_scale"]
        M[:3, 3] = tx[k]
        pc = _para_model(cam, M)
        # world points seen by the mirror: local directions below the horizon, 3-8 units away
        d = rng.normal(size=(50, 3))
        d[:, 2] = -np.abs(d[:, 2])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        p_loc = d * rng.uniform(3, 8, (50, 1))
        p_w = p_loc @ M[:3, :3].T + M[:3, 3]
        px, vis = pc.project(p_w)
        cv = opencv_project(p_w[vis], side) + 0.5       # OpenCV: pixel centres at integers
        np.testing.assert_allclose(cv, px[vis], atol=2e-3)


def test_flat_matrices_are_accepted():
    """'matrix' and 'rotation_matrix' may be given flat (16 and 9 numbers, row
    major), as the parser's own checks admit, and mean the nested forms."""
    c, s = np.cos(0.4), np.sin(0.4)
    M = [[c, -s, 0, 0.2], [s, c, 0, -0.3], [0, 0, 1, 0.1], [0, 0, 0, 1]]
    Q = [[1, 0, 0], [0, c, -s], [0, s, c]]
    nested = parse_keys({"poses": [{"matrix": M}, {"rotation_matrix": Q, "translation": [1, 2, 3]}]})
    flat = parse_keys({"poses": [{"matrix": np.ravel(M).tolist()},
                                 {"rotation_matrix": np.ravel(Q).tolist(), "translation": [1, 2, 3]}]})
    np.testing.assert_allclose(flat[0].data, nested[0].data, atol=1e-15)


def test_the_shipped_key_file_animates(tmp_path):
    """scenes/keys_example.json, the README's example: every kind of rotation it
    documents, a scale, times; it renders and its poses come back in the TUM file."""
    keys = json.loads((SCENES / "keys_example.json").read_text())
    kinds = {k for p in keys["poses"] for k in p}
    assert {"quaternion_wxyz", "quaternion_xyzw", "axis", "angle_deg", "scale", "t",
            "translation"} <= kinds
    out = tmp_path / "seq"
    code = main(["animate", str(SCENES / "lines_exact.xml"), "-o", str(out), "--keys",
                 str(SCENES / "keys_example.json"), "--frames", "4", "--spp", "1",
                 "--resolution", "16x16", "--variant", "scalar_rgb", "--quiet"])
    assert code == 0
    rows = np.loadtxt(out / "groundtruth.txt")
    assert rows.shape == (4, 8)
    assert np.allclose(rows[0, 1:4], keys["poses"][0]["translation"])
    assert np.allclose(rows[-1, 1:4], keys["poses"][-1]["translation"])
    q = np.array(keys["poses"][-1]["quaternion_xyzw"])
    assert min(np.abs(rows[-1, 4:] - q).max(), np.abs(rows[-1, 4:] + q).max()) < 1e-9

"""The camera files of a render (``.omnidir.json``, ``.opencv.yaml``,
``.kalibr.yaml``) against the real ``cv2.omnidir`` and ``cv2.FileStorage``, and
against Kalibr's omni projection (its published equations, implemented here).

The ground truth is an independent numpy ray trace of each rig
(:class:`raycga.cameras.TracedRig`: camera rays, quadric intersection, law of
reflection; nothing of the unified model) and, in the ``mitsuba`` test, the
``catadioptric`` sensor's own rays (:func:`raycga.rendering.groundtruth.groundtruth`).
Points along a pixel's ground-truth ray must project onto that pixel's centre.
"""
from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from raycga.atomic import OutputSet
from raycga.cameras import (CAMERA_FILE_SUFFIXES, TracedRig, UnifiedCamera, camera_file_paths,
                            camera_files, camera_from_sensor_params, to_opencv,
                            write_camera_files, write_sidecar)
from raycga.cameras.kalibr import kalibr_camchain, kalibr_yaml
from raycga.cameras.opencv import FIELDS, _cv_matrix, _num, backward_bearings, opencv_yaml
from raycga.geometry import second_focus

cv2 = pytest.importorskip("cv2")      # opencv-contrib-python-headless: a test dependency
if not hasattr(cv2, "omnidir"):
    pytest.fail("cv2 has no omnidir module: install opencv-contrib-python-headless")

W, H = 96, 72
#: Multiples k of the viewpoint-to-mirror distance beyond the mirror (convex
#: rigs) or beyond the focus (ellipsoid) at which ground-truth points are taken.
STEPS = (0.05, 1.0, 10.0, 1000.0)
#: float64 ground truth (TracedRig) against cv2.omnidir and Kalibr's formulas, px.
TOL_F64 = 1e-6
#: the brief's bound, for the float32 rays of the catadioptric sensor, px.
TOL_F32 = 1e-3


def random_pose(rng):
    M = np.eye(4)
    M[:3, :3] = float(np.exp(rng.uniform(np.log(0.05), np.log(20.0)))) \
        * Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    M[:3, 3] = rng.uniform(-5.0, 5.0, 3)
    return M


def rim_focal(alpha, ell, theta_rim, radius_px):
    t = math.radians(theta_rim)
    r = ell / (1.0 - alpha * math.cos(t))
    q = np.array([r * math.sin(t), r * math.cos(t) - second_focus(alpha, ell)])
    return radius_px * abs(q[1]) / q[0]


def central_rigs(seed=0, n=2):
    """``(name, UnifiedCamera, TracedRig)``: every central rig, unposed and posed."""
    rng = np.random.default_rng(seed)
    for posed in (False, True):
        for i in range(n):
            tw = random_pose(rng) if posed else None
            tag = f"{'posed' if posed else 'unposed'} {i}"
            ell = float(rng.uniform(0.3, 3.0))
            width = float(rng.uniform(2.0, 6.0)) * ell
            tmin = float(rng.uniform(20.0, 60.0))
            yield (f"para {tag}",
                   UnifiedCamera.para(semi_latus_rectum=ell, width=width, resolution=(W, H),
                                      theta_min=tmin, world_from_local=tw),
                   TracedRig(1.0, ell, (W, H), width=width, theta_min=tmin, world_from_local=tw))
            a = float(rng.uniform(1.1, 4.0))
            tmin = math.degrees(math.acos(1.0 / a)) + float(rng.uniform(2.0, 20.0))
            f = rim_focal(a, ell, tmin, 0.45 * W)
            yield (f"hyper {tag}",
                   UnifiedCamera.hyper(eccentricity=a, semi_latus_rectum=ell, resolution=(W, H),
                                       f=f, theta_min=tmin, world_from_local=tw),
                   TracedRig(a, ell, (W, H), f=f, theta_min=tmin, world_from_local=tw))
            a = float(rng.uniform(0.1, 0.9))
            tmin = float(rng.uniform(90.0, 120.0))
            f = rim_focal(a, ell, tmin, 0.45 * W)
            yield (f"ellipsoidal {tag}",
                   UnifiedCamera.ellipsoidal(eccentricity=a, semi_latus_rectum=ell,
                                             resolution=(W, H), f=f, theta_min=tmin,
                                             world_from_local=tw),
                   TracedRig(a, ell, (W, H), f=f, theta_min=tmin, world_from_local=tw))


def pixel_centres(W_, H_):
    """Every pixel's ``(i, j)`` (OpenCV's pixel centres) as (W*H, 2) floats."""
    jj, ii = np.mgrid[0:H_, 0:W_]
    return np.c_[ii.ravel(), jj.ravel()].astype(np.float64)


def points_along(o, d, F, ellipsoid, steps=STEPS):
    """World points along rays ``o + s d`` (origin on the mirror): beyond the
    mirror (convex rigs) or beyond the focus ``F`` (the ellipsoid), each step
    a block of ``len(o)`` rows."""
    r = np.linalg.norm(o - F, axis=1)
    return np.concatenate([o + ((1.0 if ellipsoid else 0.0) + k) * r[:, None] * d for k in steps])


def ground_truth(cam, rig):
    """``(ij, X)``: the pixels the traced rig sees (OpenCV's pixel centres) and
    world points along their traced rays (``len(STEPS)`` blocks)."""
    ij = pixel_centres(W, H)
    o, d, ok = rig.local_rays(ij + 0.5)
    ij, o, d = ij[ok], rig.points_to_world(o[ok]), rig.directions_to_world(d[ok])
    F = cam.points_to_world(np.zeros(3))
    return ij, points_along(o, d, F, cam.mirror_side < 0)


def read_filestorage(path):
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    try:
        out = {k: fs.getNode(k).mat() for k in ("K", "D", "rvec", "tvec", "R")}
        out["xi"] = fs.getNode("xi").real()
        out["image_size"] = [int(fs.getNode("image_size").at(i).real()) for i in range(2)]
        out["width"] = int(fs.getNode("image_width").real())
        out["height"] = int(fs.getNode("image_height").real())
        out["format"] = fs.getNode("format").string()
        out["format_version"] = int(fs.getNode("format_version").real())
        out["model"] = fs.getNode("model").string()
    finally:
        fs.release()
    return out


def cv2_project(X, p):
    ip, _ = cv2.omnidir.projectPoints(np.ascontiguousarray(X.reshape(-1, 1, 3)), p["rvec"],
                                      p["tvec"], p["K"], float(p["xi"]), p["D"])
    return ip.reshape(-1, 2)


# ---------------------------------------------------------------- a minimal YAML 1.1 reader
# PyYAML is not a dependency; Kalibr reads camchains with yaml.safe_load (PyYAML, YAML 1.1).
# These are PyYAML's implicit resolvers for floats and ints (yaml/resolver.py), so that a
# number this reader calls a float, PyYAML (and so Kalibr's isinstance(x, float) checks) does.
_YAML_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?
                            |\.[0-9_]+(?:[eE][-+][0-9]+)?
                            |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
                            |[-+]?\.(?:inf|Inf|INF)
                            |\.(?:nan|NaN|NAN))$""", re.X)
_YAML_INT = re.compile(r"""^(?:[-+]?0b[0-1_]+
                          |[-+]?0[0-7_]+
                          |[-+]?(?:0|[1-9][0-9_]*)
                          |[-+]?0x[0-9a-fA-F_]+
                          |[-+]?[1-9][0-9_]*(?::[0-5]?[0-9])+)$""", re.X)


def _scalar(text):
    text = text.strip()
    if _YAML_FLOAT.match(text):
        return float(text.replace("_", ""))
    if _YAML_INT.match(text):
        return int(text.replace("_", ""), 0)
    return text


def read_camchain(text):
    """The block mapping of a camchain (``camN:`` keys holding ``key: value``
    lines, values scalars or flow sequences of scalars), comments dropped."""
    data, cam = {}, None
    for line in text.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = re.match(r"^(\S[^:]*):\s*$", line)
        if m:
            cam = data.setdefault(m.group(1), {})
            continue
        m = re.match(r"^  (\w+):\s*(.*)$", line)
        assert m and cam is not None, f"not camchain YAML: {line!r}"
        value = m.group(2).strip()
        if value.startswith("["):
            assert value.endswith("]")
            inner = value[1:-1].strip()
            cam[m.group(1)] = [_scalar(v) for v in inner.split(",")] if inner else []
        else:
            cam[m.group(1)] = _scalar(value)
    return data


def kalibr_checks(data):
    """The checks of Kalibr's ``kalibr_common/ConfigReader.py`` on a camchain
    (``CameraChainParameters``: every top-level key is a camera;
    ``CameraParameters.checkIntrinsics``, ``checkDistortion``, ``checkResolution``)."""
    assert list(data) == [f"cam{i}" for i in range(len(data))]
    for cam in data.values():
        assert cam["camera_model"] == "omni"
        intr = cam["intrinsics"]
        assert len(intr) == 5 and intr[0] >= 0
        focal, pp = intr[1:3], intr[3:5]
        assert all(isinstance(v, float) and v >= 0.0 for v in focal), "invalid focalLength"
        assert all(isinstance(v, float) and v >= 0.0 for v in pp), "invalid principalPoint"
        n_coeffs = {"radtan": 4, "equidistant": 4, "fov": 1, "none": 0}
        assert len(cam["distortion_coeffs"]) == n_coeffs[cam["distortion_model"]]
        res = cam["resolution"]
        assert len(res) == 2 and all(isinstance(v, int) for v in res)


def kalibr_frame(text):
    """``(A, b)`` of ``X = A X_world + b`` from the file's comments."""
    A = json.loads(re.search(r"^#\s+A = (\[\[.*\]\])$", text, re.M).group(1))
    b = json.loads(re.search(r"^#\s+b = (\[.*\])$", text, re.M).group(1))
    return np.array(A), np.array(b)


def kalibr_project(X, intr):
    """Kalibr's ``OmniProjection::euclideanToKeypoint`` with no distortion:
    ``d = |X|``, valid iff ``X_z > -fov_parameter d`` (``xi`` for ``xi <= 1``,
    else ``1 / xi``), ``u = fu X_x / (X_z + xi d) + cu``, ``v = fv X_y / (X_z + xi
    d) + cv``."""
    xi, fu, fv, cu, cv = intr
    d = np.linalg.norm(X, axis=-1)
    rz = 1.0 / (X[..., 2] + xi * d)
    valid = X[..., 2] > -(xi if xi <= 1.0 else 1.0 / xi) * d
    return np.stack([fu * X[..., 0] * rz + cu, fv * X[..., 1] * rz + cv], axis=-1), valid


def kalibr_unproject(k, intr):
    """Kalibr's ``OmniProjection::keypointToEuclidean`` with no distortion."""
    xi, fu, fv, cu, cv = intr
    mx, my = (k[..., 0] - cu) / fu, (k[..., 1] - cv) / fv
    rho2 = mx * mx + my * my
    z = 1.0 - xi * (rho2 + 1.0) / (xi + np.sqrt(1.0 + (1.0 - xi * xi) * rho2))
    return np.stack([mx, my, z], axis=-1)


# ---------------------------------------------------------------- the files

def test_paths_and_the_set_of_files(tmp_path):
    paths = camera_file_paths(tmp_path / "r.exr")
    assert list(paths) == list(CAMERA_FILE_SUFFIXES)
    assert [p.name for p in paths.values()] == ["r.omnidir.json", "r.opencv.yaml",
                                                 "r.kalibr.yaml"]
    cam = UnifiedCamera.hyper(1.5, 1.0, (W, H), f=60.0, theta_min=60.0)
    files = camera_files(cam)
    assert list(files) == list(CAMERA_FILE_SUFFIXES)
    assert json.loads(files[".omnidir.json"]) == to_opencv(cam)
    assert files[".opencv.yaml"] == opencv_yaml(cam) and files[".kalibr.yaml"] == kalibr_yaml(cam)
    written = write_camera_files(cam, tmp_path / "r.exr")
    assert written == list(paths.values())
    assert {p.name: p.read_text() for p in written} == {paths[s].name: t for s, t in files.items()}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.kalibr.yaml", "r.omnidir.json",
                                                         "r.opencv.yaml"]
    # write_sidecar: the JSON alone, the same text
    assert write_sidecar(cam, tmp_path / "s.omnidir.json").read_text() == files[".omnidir.json"]
    # into a caller's set: nothing until it commits, nothing at all when it fails
    with pytest.raises(RuntimeError, match="later"):
        with OutputSet() as out:
            write_camera_files(cam, tmp_path / "q.exr", out=out)
            assert not (tmp_path / "q.omnidir.json").exists()
            raise RuntimeError("a later file of the render failed")
    assert not list(tmp_path.glob("q.*")) and not list(tmp_path.glob(".*"))


def test_a_skewed_camera_has_no_kalibr_file():
    K = np.array([[80.0, 3.0, 48.0], [0.0, -80.0, 36.0], [0.0, 0.0, 1.0]])
    cam = UnifiedCamera(K, 0.9, resolution=(W, H))
    assert list(camera_files(cam)) == [".omnidir.json", ".opencv.yaml"]
    with pytest.raises(ValueError, match="no skew"):
        kalibr_yaml(cam)
    # the float32 skew of a pinhole read off Mitsuba's rays (the shape path) is left out, and said
    K[0, 1] = 4.8e-7
    cam = UnifiedCamera(K, 0.9, resolution=(W, H))
    text = camera_files(cam)[".kalibr.yaml"]
    assert "K[0, 1] = 4.8e-07 px, left out" in text
    ij = pixel_centres(W, H)
    X = cam.pixel_to_direction(ij + 0.5)             # unposed: world = local
    A, b = kalibr_frame(text)
    np.testing.assert_array_equal(b, 0.0)
    uv, valid = kalibr_project(X @ A.T, read_camchain(text)["cam0"]["intrinsics"])
    assert valid.all() and np.abs(uv - ij).max() <= kalibr_camchain(cam)["skew_shift_px"] + 1e-9


def test_json_format_frame_and_fields():
    """The JSON's format tag, that every field is documented, and that the
    stated camera frame is the one cv2.omnidir projects with."""
    for name, cam, _ in central_rigs(1, n=1):
        d = json.loads(camera_files(cam)[".omnidir.json"])
        assert d["format"] == "raycga.omnidir" and d["format_version"] == 2
        assert set(d) == set(d["fields"]) == set(FIELDS), name
        assert "[k1, k2, p1, p2]" in d["fields"]["D"] and "[W, H]" in d["fields"]["image_size"]
        assert d["image_size"] == [W, H] and d["D"] == [0.0] * 4 and d["K"][0][1] == 0.0
        R = np.array(d["R"])
        fr = d["camera_frame"]
        np.testing.assert_array_equal(np.array([fr["x_cam_world"], fr["y_cam_world"],
                                                fr["z_cam_world"]]), R)
        np.testing.assert_allclose(-R.T @ np.array(d["t"]), d["viewpoint_world"],
                                   atol=1e-9 * max(1.0, np.abs(d["viewpoint_world"]).max()))
        assert np.linalg.det(R) > 0 and "fx > 0, fy < 0" in fr["pixels"], name
        # the principal point sees +z_cam: points along the viewing direction there
        F = np.array(d["viewpoint_world"])
        ip = cv2_project(F + 3.0 * R[2], {
            "rvec": np.array(d["rvec"]), "tvec": np.array(d["tvec"]), "K": np.array(d["K"]),
            "xi": d["xi"], "D": np.zeros((1, 4))})
        np.testing.assert_allclose(ip[0], np.array(d["K"])[:2, 2], atol=1e-9)
        # the local axes named in the frame are R_cam_from_local's rows
        axes = {"+x": [1, 0, 0], "-x": [-1, 0, 0], "+y": [0, 1, 0], "-y": [0, -1, 0],
                "+z": [0, 0, 1], "-z": [0, 0, -1]}
        for k, row in zip(("x_cam", "y_cam", "z_cam"), d["R_cam_from_local"]):
            np.testing.assert_allclose(axes[fr[k].split()[-1]], row, atol=1e-12)


def test_filestorage_reads_back_exactly(tmp_path):
    """cv2.FileStorage reads the .opencv.yaml's K (3x3), D, xi, rvec, tvec and R
    back bit for bit (the JSON's today is not FileStorage-readable)."""
    for name, cam, _ in central_rigs(2, n=1):
        paths = camera_file_paths(tmp_path / "r.exr")
        write_camera_files(cam, tmp_path / "r.exr")
        p = read_filestorage(paths[".opencv.yaml"])
        d = to_opencv(cam)
        assert p["K"].shape == (3, 3) and p["K"].dtype == np.float64
        np.testing.assert_array_equal(p["K"], d["K"])
        np.testing.assert_array_equal(p["D"], np.reshape(d["D"], (1, 4)))
        assert p["xi"] == d["xi"]
        np.testing.assert_array_equal(p["rvec"].ravel(), d["rvec"])
        np.testing.assert_array_equal(p["tvec"].ravel(), d["tvec"])
        np.testing.assert_array_equal(p["R"], d["R"])
        assert p["image_size"] == [W, H] and (p["width"], p["height"]) == (W, H)
        assert (p["format"], p["format_version"], p["model"]) == ("raycga.opencv-omnidir", 1,
                                                                  "omnidir")


def test_numbers_read_back_exactly(tmp_path):
    """Every double the files print reads back bit for bit, in cv2.FileStorage
    and as a YAML 1.1 float (PyYAML reads ``1e-05`` as a string)."""
    rng = np.random.default_rng(5)
    x = np.r_[rng.normal(size=40) * 10.0 ** rng.integers(-30, 30, 40), 1e-5, -2.5e-300, 5e-324,
              1e300, 0.0, -0.0, 1.0, 0.1, 1.0 / 3.0]
    texts = [_num(v) for v in x]
    assert all(_YAML_FLOAT.match(t) for t in texts) and "1.0e-05" in texts
    assert [float(t) for t in texts] == x.tolist()
    path = tmp_path / "n.yaml"
    path.write_text("\n".join(["%YAML:1.0", "---", *_cv_matrix("x", x[None])]) + "\n")
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    back = fs.getNode("x").mat().ravel()
    fs.release()
    assert back.tobytes() == x.tobytes()


def test_cv2_omnidir_lands_ground_truth_rays_on_pixel_centres(tmp_path):
    """cv2.omnidir.projectPoints with the .opencv.yaml's parameters (as
    cv2.FileStorage reads them) lands points along every traced ray on its
    pixel's centre: every central rig, unposed and posed."""
    worst = {}
    for name, cam, rig in central_rigs(3):
        path = camera_file_paths(tmp_path / "r.exr")[".opencv.yaml"]
        path.write_text(camera_files(cam)[".opencv.yaml"])
        p = read_filestorage(path)
        ij, X = ground_truth(cam, rig)
        assert len(ij) > 0.3 * W * H, name
        err = np.hypot(*(cv2_project(X, p) - np.tile(ij, (len(STEPS), 1))).T)
        worst[name] = float(err.max())
        assert err.max() <= TOL_F64, (name, err.max())
    print("cv2.omnidir.projectPoints - pixel centre, max px:", worst)


def test_kalibr_file_lands_ground_truth_rays_on_pixel_centres():
    """The .kalibr.yaml passes Kalibr's ConfigReader checks; Kalibr's omni
    projection in the frame the file states lands points along every traced
    ray on its pixel's centre, the points are valid for it, and Kalibr's
    back-projection gives the rays' directions (signed)."""
    yaml = None
    try:
        import yaml                                  # noqa: F401  (Kalibr's reader, if present)
    except ImportError:
        pass
    for name, cam, rig in central_rigs(4):
        text = camera_files(cam)[".kalibr.yaml"]
        data = read_camchain(text)
        if yaml is not None:
            assert yaml.safe_load(text) == data
        kalibr_checks(data)
        c = data["cam0"]
        assert (c["distortion_model"], c["distortion_coeffs"], c["resolution"]) == ("none", [],
                                                                                  [W, H])
        intr = c["intrinsics"]
        assert intr == kalibr_camchain(cam)["intrinsics"]
        A, b = kalibr_frame(text)
        assert np.linalg.det(A) == pytest.approx(-1.0), name      # a reflection (fy < 0)
        ij, X = ground_truth(cam, rig)
        uv, valid = kalibr_project(X @ A.T + b, intr)
        assert valid.all(), name
        err = np.hypot(*(uv - np.tile(ij, (len(STEPS), 1))).T)
        assert err.max() <= TOL_F64, (name, err.max())
        # keypointToEuclidean: a positive multiple of the ray's direction in this frame
        o, d, ok = rig.local_rays(ij + 0.5)
        dk = rig.directions_to_world(d) @ A.T
        bk = kalibr_unproject(ij, intr)
        bk /= np.linalg.norm(bk, axis=-1, keepdims=True)
        np.testing.assert_allclose(bk, dk, atol=1e-9, err_msg=name)


def test_undistort_points_bearings_are_unsigned():
    """cv2.omnidir.undistortPoints returns (Xs_x / Xs_z, Xs_y / Xs_z): its
    bearing (x, y, 1) points backwards exactly at the mirror pixels with Xs_z
    < 0, as many as the files state; on the demo's para rig (lines_exact.xml,
    theta 45-180 deg, 1024 x 1024) 82.8 % of the mirror pixels."""
    rigs = [("para", {"semi_latus_rectum": 1.0, "theta_min": 45.0}, (1024, 1024)),
            ("hyper", {"eccentricity": 1.5, "semi_latus_rectum": 5.0 / 12.0, "theta_min": 60.0,
                       "perspective": True, "fov": 76.4264214034764}, (256, 256)),
            ("ellipsoidal", {"eccentricity": 0.5, "semi_latus_rectum": 0.75, "theta_min": 90.0,
                             "perspective": True, "fov": 73.73979529168804}, (256, 256))]
    got = {}
    for name, params, res in rigs:
        cam = camera_from_sensor_params(params, res)
        d = to_opencv(cam)
        ij = pixel_centres(*res)
        u = cam.pixel_to_direction(ij + 0.5)
        mirror = np.all(np.isfinite(u), axis=-1)
        mirror[mirror] = cam.in_view_direction(u[mirror])
        ij, Xs = ij[mirror], u[mirror] @ cam.cam_from_local.T        # true bearings, camera frame
        out = cv2.omnidir.undistortPoints(np.ascontiguousarray(ij.reshape(-1, 1, 2)),
                                          np.array(d["K"]), np.zeros((1, 4)),
                                          np.array([[d["xi"]]]), np.eye(3)).reshape(-1, 2)
        front = Xs[:, 2] > 1e-9
        np.testing.assert_allclose(out[front], Xs[front, :2] / Xs[front, 2:], rtol=1e-7, atol=1e-9)
        bearing = np.c_[out, np.ones(len(out))]
        backward = np.einsum("ij,ij->i", bearing, Xs) < 0
        np.testing.assert_array_equal(backward, Xs[:, 2] < 0)
        cav = d["undistort_caveat"]
        assert cav["mirror_pixels"] == len(ij) and cav["backward_pixels"] == int(backward.sum())
        assert cav == {**cav, **{k: v for k, v in backward_bearings(cam).items()
                                 if k != "fraction"}}
        got[name] = cav["backward_fraction"]
    # para: the mirror is the disc of radius gamma cot(22.5 deg) (theta 45 deg) inscribed in the
    # image, and Xs_z < 0 outside the horizon's circle (radius gamma): 1 - tan^2(22.5 deg)
    assert got["para"] == pytest.approx(1.0 - math.tan(math.radians(22.5)) ** 2, abs=2e-3)
    assert got["ellipsoidal"] == 0.0 and 0.5 < got["hyper"] < 0.9
    print("backward bearings of cv2.omnidir.undistortPoints (fraction of mirror pixels):", got)


# ---------------------------------------------------------------- Mitsuba's rays

def test_cv2_omnidir_lands_the_sensors_rays_on_pixel_centres(tmp_path, llvm):
    """The files of each central rig of the ``catadioptric`` sensor, unposed and
    posed, as ``raycga render`` builds its camera (:func:`raycga.rendering.scene.camera`):
    cv2.omnidir.projectPoints (.opencv.yaml) and Kalibr's projection
    (.kalibr.yaml) land points along the sensor's own rays (float32) on the
    pixel centres to 1e-3 px."""
    import mitsuba as mi

    from raycga.rendering import groundtruth as G
    from raycga.rendering import scene as S

    rng = np.random.default_rng(7)
    film = {"type": "hdrfilm", "width": 64, "height": 48}
    rigs = {"para": {"theta_min": 40.0},
            "hyper": {"eccentricity": 1.8, "theta_min": 75.0},
            "ellipsoidal": {"eccentricity": 0.5, "theta_min": 100.0}}
    worst = {}
    for name, extra in rigs.items():
        for posed in (False, True):
            M = random_pose(rng) if posed else np.eye(4)
            sensor = {"type": "catadioptric", "semi_latus_rectum": 0.8, "film": film,
                      "to_world": mi.ScalarTransform4f(M.tolist()), **extra}
            scene = mi.load_dict({"type": "scene", "sensor": sensor})
            cam = S.camera(scene)
            assert cam.rig == name
            files = camera_files(cam)
            path = tmp_path / "r.opencv.yaml"
            path.write_text(files[".opencv.yaml"])
            p = read_filestorage(path)
            gt = G.groundtruth(scene)
            jj, ii = np.nonzero(gt["mask"] > 0)
            o = gt["ray_o"][jj, ii].astype(np.float64)
            d = gt["ray_d"][jj, ii].astype(np.float64)
            F = cam.points_to_world(np.zeros(3))
            X = points_along(o, d, F, cam.mirror_side < 0, steps=(1.0, 10.0, 1000.0))
            ij = np.tile(np.c_[ii, jj].astype(np.float64), (3, 1))
            err = np.hypot(*(cv2_project(X, p) - ij).T)
            text = files[".kalibr.yaml"]
            A, b = kalibr_frame(text)
            uv, valid = kalibr_project(X @ A.T + b, read_camchain(text)["cam0"]["intrinsics"])
            kerr = np.hypot(*(uv - ij).T)
            worst[f"{name} {'posed' if posed else 'unposed'}"] = (float(err.max()),
                                                                  float(kerr.max()))
            assert len(ii) > 500 and valid.all()
            assert err.max() <= TOL_F32 and kerr.max() <= TOL_F32, (name, posed, err.max(),
                                                                      kerr.max())
    print("sensor rays: (cv2.omnidir, Kalibr) max px:", worst)

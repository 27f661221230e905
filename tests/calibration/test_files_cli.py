"""The files of a view set read back by their readers (numpy, json, csv,
cv2.FileStorage, a YAML 1.1 reading of Kalibr's files), written all or nothing;
``raycga calibration`` on good and bad input; the package without OpenCV.
Marked ``mitsuba`` (the ``llvm`` fixture)."""
from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest

from raycga.apps.cli import main
from raycga.calibration import (Checkerboard, SquareGrid, calibrate_frame, make_view_set,
                                opencv_points, read_opencv_points, rig_sensor, write_view_set)
from raycga.cameras.opencv import to_opencv
from raycga.errors import OutputError
from raycga.rendering.outputs import read_exr

#: Mitsuba and raycga's plugins (tests/conftest.py marks by folder only the Mitsuba
#: layers' folders and the tests taking a variant fixture; these need them all).
pytestmark = pytest.mark.mitsuba

ROOT = Path(__file__).resolve().parents[2]


def _names(d: Path):
    return sorted(p.name for p in d.iterdir())


# ---------------------------------------------------------------- YAML 1.1, as PyYAML reads it
_FLOAT = re.compile(r"^[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+][0-9]+)?$")
_INT = re.compile(r"^[-+]?(?:0|[1-9][0-9_]*)$")


def read_flat_yaml(text):
    """A block mapping of scalars (Kalibr's target file): quoted strings, YAML
    1.1's ints and floats (a float needs its decimal point, as PyYAML's
    resolver), comments dropped."""
    out = {}
    for line in text.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        m = re.match(r"^(\w+):\s*(.*?)\s*(#.*)?$", line)
        assert m, f"not a flat YAML mapping: {line!r}"
        v = m.group(2)
        if v[:1] in "'\"":
            assert v[-1] == v[0]
            out[m.group(1)] = v[1:-1]
        elif _INT.match(v):
            out[m.group(1)] = int(v)
        elif _FLOAT.match(v):
            out[m.group(1)] = float(v)
        else:
            out[m.group(1)] = v
    return out


@pytest.fixture(scope="module")
def hyper_set(tmp_path_factory):
    from conftest import use_variant
    use_variant("llvm_ad_rgb")
    vs = make_view_set(rig_sensor("hyper", resolution=(96, 80), eccentricity=1.5),
                       Checkerboard(rows=4, cols=5, square=0.6), 3, seed=2, spp=1,
                       distance=(2.5, 3.0))
    out = tmp_path_factory.mktemp("hyper")
    return vs, out, write_view_set(out, vs)


def test_the_files_of_a_central_rig(llvm, hyper_set):
    vs, out, written = hyper_set
    assert _names(out) == sorted(
        ["calibration.json", "camera.kalibr.yaml", "camera.omnidir.json", "camera.opencv.yaml",
         "corners.csv", "opencv_points.json", "opencv_points.npz", "target.kalibr.yaml"]
        + [f"view_{k:04d}.{e}" for k in range(3) for e in ("exr", "png")])
    assert sorted(p.name for p in written) == _names(out)
    # the images
    png = cv2.imread(str(out / "view_0001.png"), cv2.IMREAD_GRAYSCALE)
    assert png.shape == (80, 96) and png.max() > 200
    assert np.array_equal(read_exr(out / "view_0001.exr"), vs.images[1].pixels)


def test_opencv_points_read_back_alike(llvm, hyper_set):
    vs, out, _ = hyper_set
    obj, img, ids = opencv_points(vs)
    for path in (out / "opencv_points.npz", out / "opencv_points.json"):
        o2, i2, ids2, size = read_opencv_points(path)
        assert size == (96, 80) and len(o2) == 3
        for a, b in zip(obj + img + ids, o2 + i2 + ids2):
            assert np.array_equal(a, b)              # numbers written to read back exactly
    with np.load(out / "opencv_points.npz") as d:
        assert d["object_points_0000"].shape[0] == 1 and d["object_points_0000"].dtype == np.float64
        assert d["image_points_0002"].shape[2] == 2 and d["pattern_size"].tolist() == [4, 3]
    for k, t in enumerate(vs.truths):                 # OpenCV pixels: raycga's less 0.5
        assert np.array_equal(img[k].reshape(-1, 2), t.pixels[ids[k]] - 0.5)
        assert np.array_equal(obj[k].reshape(-1, 3), vs.target.corners()[ids[k]])


def test_csv_and_manifest_agree_with_the_truth(llvm, hyper_set):
    vs, out, _ = hyper_set
    rows = list(csv.DictReader((out / "corners.csv").open()))
    assert list(rows[0]) == ["view", "corner", "X", "Y", "Z", "u", "v", "visible"]
    assert len(rows) == 3 * vs.target.corner_count
    man = json.loads((out / "calibration.json").read_text())
    assert man["format"] == "raycga.calibration" and man["model"]["central"] is True
    for row in rows:
        k, i = int(row["view"]), int(row["corner"])
        t = vs.truths[k]
        assert [float(row[c]) for c in "XYZ"] == t.corners_world[i].tolist()
        assert bool(int(row["visible"])) == bool(t.visible[i])
        if t.visible[i]:
            assert [float(row["u"]), float(row["v"])] == (t.pixels[i] - 0.5).tolist()
            assert man["views"][k]["corners"]["pixel"][i] == (t.pixels[i] - 0.5).tolist()
        else:
            assert row["u"] == row["v"] == "" and man["views"][k]["corners"]["pixel"][i] is None
    for k, t in enumerate(vs.truths):
        assert np.array_equal(man["views"][k]["world_from_target"], t.world_from_target)
        assert man["views"][k]["image"] == f"view_{k:04d}.exr"
    cal = calibrate_frame(vs.model, vs.truths)
    assert man["model"]["calibrate"]["xi"] == cal["xi"] and man["model"]["calibrate"]["fy"] > 0
    assert man["views"][1]["target_in_calibrate_frame"] == cal["views"][1]


def test_camera_files_and_kalibr_files_read_back(llvm, hyper_set):
    vs, out, _ = hyper_set
    fs = cv2.FileStorage(str(out / "camera.opencv.yaml"), cv2.FILE_STORAGE_READ)
    try:
        K, xi = fs.getNode("K").mat(), fs.getNode("xi").real()
    finally:
        fs.release()
    side = to_opencv(vs.model)
    assert np.array_equal(K, side["K"]) and xi == side["xi"]
    # Kalibr's camchain is the camera in calibrate's frame (fu, fv > 0)
    cal = calibrate_frame(vs.model)
    text = (out / "camera.kalibr.yaml").read_text()
    intr = json.loads(re.search(r"^  intrinsics: (\[.*\])$", text, re.M).group(1))
    assert intr == [cal["xi"], cal["fx"], cal["fy"], cal["cx"], cal["cy"]]
    target = read_flat_yaml((out / "target.kalibr.yaml").read_text())
    # Kalibr's checks (kalibr_common/ConfigReader.py): ints >= 3 and float spacings
    assert target == {"target_type": "checkerboard", "targetCols": 4, "targetRows": 3,
                      "rowSpacingMeters": 0.6, "colSpacingMeters": 0.6}
    assert isinstance(target["rowSpacingMeters"], float)


def test_a_square_grid_and_a_noncentral_rig(llvm, tmp_path):
    """No Kalibr target for a grid of squares (Kalibr has no such type), no
    camera files for a non-central rig (no unified model)."""
    vs = make_view_set(rig_sensor("spherical", resolution=64), SquareGrid(rows=2, cols=3), 2,
                       render=False)
    write_view_set(tmp_path, vs)
    assert _names(tmp_path) == ["calibration.json", "corners.csv", "opencv_points.json",
                                "opencv_points.npz"]
    man = json.loads((tmp_path / "calibration.json").read_text())
    assert man["model"]["central"] is False and "calibrate" not in man["model"]
    assert man["target"]["kind"] == "squares" and man["target"]["corners"] == 24


def test_all_or_nothing(llvm, tmp_path):
    """A set that cannot be written leaves the folder as it was; a smaller set
    replaces a larger one whole (its extra views removed)."""
    board = Checkerboard(rows=4, cols=5, square=0.6)
    sensor = rig_sensor("para", resolution=48)
    big = make_view_set(sensor, board, 3, seed=0, spp=1, distance=(2.5, 3.0))
    write_view_set(tmp_path, big)
    before = {n: (tmp_path / n).read_bytes() for n in _names(tmp_path)}
    small = make_view_set(sensor, board, 2, seed=1, spp=1, distance=(2.5, 3.0))
    (tmp_path / "corners.csv").unlink()
    (tmp_path / "corners.csv").mkdir()                 # an output that is a folder
    with pytest.raises(OutputError, match="corners.csv"):
        write_view_set(tmp_path, small)
    (tmp_path / "corners.csv").rmdir()
    after = {n: (tmp_path / n).read_bytes() for n in _names(tmp_path)}
    assert after == {n: b for n, b in before.items() if n != "corners.csv"}   # nothing else moved
    assert not [n for n in os.listdir(tmp_path) if n.startswith(".")]          # no staging left
    write_view_set(tmp_path, small)
    assert "view_0002.exr" not in _names(tmp_path) and "view_0001.png" in _names(tmp_path)
    man = json.loads((tmp_path / "calibration.json").read_text())
    assert len(man["views"]) == 2 and man["settings"]["seed"] == 1


# ---------------------------------------------------------------- the command line

def test_cli_writes_a_view_set(tmp_path):
    """As a user runs it: a subprocess, the checkout's raycga."""
    out = tmp_path / "set"
    r = subprocess.run([sys.executable, "-m", "raycga", "calibration", "--out", str(out),
                        "--rig", "ellipsoidal", "--views", "2", "--resolution", "64x64",
                        "--spp", "1", "--noise", "0.01", "--blur", "0.5", "-q"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "2 views of a checkerboard" in r.stdout and "central ellipsoidal" in r.stdout
    man = json.loads((out / "calibration.json").read_text())
    assert man["settings"]["noise_sigma"] == 0.01 and man["settings"]["blur_sigma_px"] == 0.5
    assert (out / "view_0001.png").is_file() and (out / "camera.omnidir.json").is_file()


@pytest.mark.parametrize("args, words", [
    (["--rig", "para", "--eccentricity", "2"], "does not take eccentricity"),
    (["--rig", "hyper", "--eccentricity", "0.5"], "eccentricity"),
    (["--rows", "2"], "rows"),
    (["--target", "checkerboard", "--gap", "0.1"], "gap"),
    (["--tilt", "0", "90"], "tilt"),
    (["--distance", "5", "1"], "distance"),
    (["--min-visible", "2"], "min_visible"),
    (["--seed", "-1"], "seed"),
    (["--rig", "para", "--theta-min", "170", "--square", "5"], "no pose"),
])
def test_cli_bad_input(llvm, tmp_path, capsys, args, words):
    out = tmp_path / "set"
    assert main(["calibration", "--out", str(out), "--views", "1", "--resolution", "32x32",
                 "--no-render", "-q", *args]) == 2
    err = capsys.readouterr().err
    assert "raycga calibration: error:" in err and words in err, err
    assert not out.exists() or not os.listdir(out)


def test_cli_bad_output_and_arguments(llvm, tmp_path, capsys):
    f = tmp_path / "a_file"
    f.write_text("x")
    assert main(["calibration", "--out", str(f), "--no-render"]) == 2
    assert "is a file" in capsys.readouterr().err and f.read_text() == "x"
    for bad in (["--views", "0"], ["--noise", "-1"], ["--rig", "fisheye"]):
        with pytest.raises(SystemExit) as e:
            main(["calibration", "--out", str(tmp_path / "x"), *bad])
        assert e.value.code == 2
    assert not (tmp_path / "x").exists()


def test_without_opencv():
    """raycga.calibration imports without cv2; what needs it names the extra."""
    code = textwrap.dedent("""
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split('.')[0] == 'cv2':
                    raise ImportError('blocked: ' + name)
        sys.meta_path.insert(0, Block())
        import numpy as np
        import raycga.calibration as C
        from raycga.errors import UsageError
        assert C.FIX_D == 0 and 'cv2' not in sys.modules
        for call in (lambda: C.detect_checkerboard(np.zeros((8, 8), np.uint8), C.Checkerboard()),
                     lambda: C.calibrate([np.zeros((1, 4, 3))], [np.zeros((1, 4, 2))], (8, 8))):
            try:
                call()
            except UsageError as e:
                assert 'raycga[opencv]' in str(e), e
            else:
                raise AssertionError('no error')
        print('ok')
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr

"""The raycga command line on good and bad input, run as a user runs it."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"


def run(*args, env=None, cwd=ROOT):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "raycga", *map(str, args)], cwd=cwd, env=e,
                          capture_output=True, text=True, timeout=600)


def files_in(d: Path):
    return sorted(p.name for p in d.iterdir())


def test_render_writes_exr_and_png(tmp_path):
    out = tmp_path / "img.exr"
    r = run("render", SCENES / "lines_exact.xml", "-o", out, "--spp", 4, "--resolution", "96x64")
    assert r.returncode == 0, r.stderr
    assert files_in(tmp_path) == ["img.exr", "img.kalibr.yaml", "img.omnidir.json", "img.opencv.yaml", "img.png"]
    from raycga.rendering.outputs import read_exr

    img = read_exr(out)
    assert img.shape[:2] == (64, 96)
    assert np.isfinite(img).all() and img.max() > 0.1  # the lines are there


def test_render_scalar_variant_and_scene_parameter(tmp_path):
    out = tmp_path / "s.exr"
    r = run("render", SCENES / "lines_shape.xml", "-o", out, "--spp", 2, "--resolution", "32x32",
            "--variant", "scalar_rgb", "-D", "scale=0.01")
    assert r.returncode == 0, r.stderr
    assert out.is_file()


@pytest.mark.parametrize("case", ["missing", "malformed", "bad_param", "bad_spp", "bad_res",
                                  "bad_suffix", "bad_variant", "unknown_param"])
def test_render_bad_input(tmp_path, case):
    out = tmp_path / "out.exr"
    scene = SCENES / "lines_exact.xml"
    extra = []
    expect = None
    if case == "missing":
        scene, expect = tmp_path / "nope.xml", "not found"
    elif case == "malformed":
        scene = tmp_path / "bad.xml"
        scene.write_text('<scene version="3.0.0"><shape type="sphere"></scene>')
        expect = "cannot load scene"
    elif case == "bad_param":
        scene = tmp_path / "badp.xml"
        scene.write_text('<scene version="3.0.0"><sensor type="catadioptric">'
                         '<float name="semi_latus_rectum" value="-1"/></sensor></scene>')
        expect = "semi_latus_rectum"
    elif case == "bad_spp":
        extra, expect = ["--spp", "0"], "--spp"
    elif case == "bad_res":
        extra, expect = ["--resolution", "100"], "resolution"
    elif case == "bad_suffix":
        out, expect = tmp_path / "out.tiff", ".exr"
    elif case == "bad_variant":
        extra, expect = ["--variant", "llvm_rgb_nonexistent"], "unknown Mitsuba variant"
    elif case == "unknown_param":
        extra, expect = ["-D", "nonexistent=3"], "cannot load scene"
    r = run("render", scene, "-o", out, "--resolution", "16x16", *extra) if case != "bad_res" \
        else run("render", scene, "-o", out, *extra)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert expect in r.stderr, r.stderr
    assert files_in(tmp_path) in ([], ["bad.xml"], ["badp.xml"])  # nothing written


def test_plugin_dir_works_with_the_mitsuba_program(tmp_path):
    r = run("plugin-dir")
    assert r.returncode == 0
    d = Path(r.stdout.strip())
    assert (d / "plugins" / "paraboloid.so").is_file()
    assert (d / "plugins" / "catadioptric.so").is_file()
    mitsuba = shutil.which("mitsuba", path=str(Path(sys.executable).parent))
    assert mitsuba, "the mitsuba program of the environment"
    out = tmp_path / "m.exr"
    p = subprocess.run([mitsuba, "-a", str(d), "-m", "scalar_rgb", "-Dspp=2", "-Dres=32",
                        str(SCENES / "lines_shape.xml"), "-o", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert out.is_file()


def test_validate_exact_scene_passes_and_writes_json(tmp_path):
    js = tmp_path / "v.json"
    # at 1024 x 1024 the bands are 3-5 px wide, as the validator wants them
    r = run("validate", SCENES / "lines_exact.xml", "--spp", 32, "--resolution", "1024x1024",
            "--json", js, "--save", tmp_path / "v.exr", "--quiet")
    assert r.returncode == 0, r.stdout + r.stderr
    d = json.loads(js.read_text())
    assert d["passed"] is True
    names = {l["name"] for l in d["lines"]}
    assert names == {f"line_{i:02d}" for i in range(10)}
    assert sum(l["status"] == "pass" for l in d["lines"]) >= 8
    assert "mean_sd" in r.stdout and "line_00" in r.stdout


def test_validate_fails_on_the_wrong_mirror(tmp_path):
    """An image made with a mirror 1% larger than the scene says must fail
    (the camera's width held at the scene's default, twice the rim radius
    of the l = 1 mirror: the para rig's image is otherwise the same for any
    mirror scale)."""
    xml = (SCENES / "lines_exact.xml").read_text().replace(
        '<float name="semi_latus_rectum" value="1"/>',
        '<float name="semi_latus_rectum" value="1.01"/><float name="width" value="4.82842712474619"/>')
    assert "1.01" in xml
    wrong = tmp_path / "wrong.xml"
    wrong.write_text(xml.replace('filename="lines.xml"', f'filename="{SCENES / "lines.xml"}"'))
    exr = tmp_path / "wrong.exr"
    r = run("render", wrong, "-o", exr, "--spp", 32, "--resolution", "512x512", "--quiet")
    assert r.returncode == 0, r.stderr
    r = run("validate", SCENES / "lines_exact.xml", "--exr", exr, "--resolution", "512x512")
    assert r.returncode == 1, r.stdout + r.stderr
    assert "fail" in r.stdout and "FAILED" in r.stderr


def test_validate_bad_input(tmp_path):
    exr = tmp_path / "small.exr"
    assert run("render", SCENES / "lines_exact.xml", "-o", exr, "--spp", 1,
               "--resolution", "32x32", "--quiet").returncode == 0
    r = run("validate", SCENES / "lines_exact.xml", "--exr", exr, "--resolution", "64x64")
    assert r.returncode == 2 and "32x32" in r.stderr
    r = run("validate", SCENES / "lines_exact.xml", "--exr", tmp_path / "none.exr")
    assert r.returncode == 2 and "not found" in r.stderr
    empty = tmp_path / "empty.xml"
    empty.write_text('<scene version="3.0.0"><sensor type="catadioptric"/></scene>')
    r = run("validate", empty, "--spp", 1, "--resolution", "16x16")
    assert r.returncode == 2 and "no emissive cylinders" in r.stderr
    notrig = tmp_path / "persp.xml"
    notrig.write_text('<scene version="3.0.0"><sensor type="perspective"/>'
                      '<shape type="cylinder"><emitter type="area"/></shape></scene>')
    r = run("validate", notrig, "--spp", 1, "--resolution", "16x16")
    assert r.returncode == 2 and "not a para-catadioptric camera" in r.stderr
    js = tmp_path / "out.json"
    assert not js.exists()


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    from raycga.atomic import atomic_write as _atomic

    def boom(tmp):
        Path(tmp).write_text("partial")
        raise OSError("disk full")

    with pytest.raises(OSError):
        _atomic(tmp_path / "x.exr", boom)
    assert files_in(tmp_path) == []


def test_atomic_write_gives_ordinary_permissions(tmp_path):
    """The temporary file is private (mkstemp's 0600); the finished file is not."""
    import os
    from raycga.atomic import atomic_write as _atomic

    old = os.umask(0o022)
    try:
        _atomic(tmp_path / "x.json", lambda tmp: Path(tmp).write_text("{}"))
    finally:
        os.umask(old)
    assert (tmp_path / "x.json").stat().st_mode & 0o777 == 0o644


def test_llvm_choice_respects_the_user(tmp_path):
    code = "import raycga; s = raycga.llvm_status(); print(s.source, s.path)"
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "DRJIT_LIBLLVM_PATH": "/opt/my/libLLVM.so"})
    assert r.stdout.split() == ["user", "/opt/my/libLLVM.so"]
    env = {k: v for k, v in os.environ.items() if k != "DRJIT_LIBLLVM_PATH"}
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=env)
    source, path = r.stdout.split()
    assert source in ("system", "karellen-llvm-core") and Path(path).is_file()


def test_groundtruth_command(tmp_path):
    out = tmp_path / "gt.exr"
    r = run("groundtruth", SCENES / "hyper_lines_exact.xml", "-o", out, "--resolution", "64x64",
            "--variant", "scalar_rgb")
    assert r.returncode == 0, r.stderr
    from raycga.rendering.groundtruth import read_groundtruth
    gt = read_groundtruth(out)
    assert gt["mask"].shape == (64, 64) and 0 < gt["mask"].sum() < 64 * 64
    assert np.isfinite(gt["depth"][gt["mask"] > 0]).any()
    # bad input: not a catadioptric sensor; nothing written
    bad = tmp_path / "bad.exr"
    r = run("groundtruth", SCENES / "lines_shape.xml", "-o", bad, "--resolution", "32x32")
    assert r.returncode == 2 and "catadioptric" in r.stderr and not bad.exists()


def test_render_writes_the_unified_camera_sidecar(tmp_path):
    """Every render of a central rig gets its cv2.omnidir model beside it; a
    render of a plain camera gets none."""
    out = tmp_path / "hyper.exr"
    r = run("render", SCENES / "hyper_lines_exact.xml", "-o", out, "--spp", 1,
            "--resolution", "64x48", "--variant", "scalar_rgb", "--quiet")
    assert r.returncode == 0, r.stderr
    side = json.loads((tmp_path / "hyper.omnidir.json").read_text())
    assert side["image_size"] == [64, 48]
    assert abs(side["xi"] - 2 * 1.5 / (1 + 1.5 ** 2)) < 1e-6    # xi = 2 alpha / (1 + alpha^2)
    plain = tmp_path / "plain.xml"
    plain.write_text('<scene version="3.0.0"><integrator type="path"/>'
                     '<sensor type="perspective"><film type="hdrfilm">'
                     '<integer name="width" value="8"/><integer name="height" value="8"/></film>'
                     '</sensor><emitter type="constant"/></scene>')
    r = run("render", plain, "-o", tmp_path / "p.exr", "--spp", 1, "--quiet")
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "p.omnidir.json").exists()
    # a scene without an integrator: a clear error, nothing written
    plain.write_text(plain.read_text().replace('<integrator type="path"/>', ""))
    r = run("render", plain, "-o", tmp_path / "q.exr", "--spp", 1, "--quiet")
    assert r.returncode == 2 and "no integrator" in r.stderr
    assert not list(tmp_path.glob("q.*"))


def test_exit_statuses_tell_bad_input_from_bugs(monkeypatch, capsys):
    """A raycga error or the file system's refusal is bad input (exit 2, one line,
    the cause kept on the exception); any other exception is a bug: exit 3 with
    the traceback."""
    from raycga.apps import cli
    from raycga.errors import EXIT_BAD_INPUT, EXIT_INTERNAL, SceneError

    def bad_input(args):
        try:
            int("x")
        except ValueError as e:
            raise SceneError("not a rig") from e

    def bug(args):
        raise ValueError("an internal ValueError is not the user's fault")

    monkeypatch.setitem(cli.COMMANDS, "plugin-dir", bad_input)
    assert cli.main(["plugin-dir"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.strip() == "raycga plugin-dir: error: not a rig"
    def no_space(args):
        raise OSError(28, "No space left on device", "out.exr")

    monkeypatch.setitem(cli.COMMANDS, "plugin-dir", no_space)
    assert cli.main(["plugin-dir"]) == EXIT_BAD_INPUT
    assert "No space left on device: 'out.exr'" in capsys.readouterr().err
    monkeypatch.setitem(cli.COMMANDS, "plugin-dir", bug)
    assert cli.main(["plugin-dir"]) == EXIT_INTERNAL
    err = capsys.readouterr().err
    assert "Traceback" in err and "an internal ValueError" in err and "internal error" in err

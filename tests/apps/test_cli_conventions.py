"""The command line keeps the ``mitsuba`` program's habits (issue #11): ``-m``,
``-s``, ``-t``, ``--define``, several scenes, PNG/JPEG outputs, ``--version``,
a command's own usage on a bad flag, plain help, plain progress lines in logs;
and it works from a checkout whose ``raycga/`` has no compiled plugins when an
installed raycga has them (``pip install .`` then run from the checkout)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
SMALL = ["--spp", "2", "--resolution", "40x24", "-m", "scalar_rgb"]


def run(*args, cwd=ROOT, env=None):
    e = dict(os.environ)
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "raycga", *map(str, args)], cwd=cwd, env=e,
                          capture_output=True, text=True, timeout=600)


def test_version_names_raycga_mitsuba_and_drjit():
    import raycga

    r = run("--version")
    assert r.returncode == 0
    assert r.stdout.strip() == f"raycga {raycga.__version__} (Mitsuba 3.9.1, Dr.Jit 1.5.0)"


@pytest.mark.parametrize("command", ["render", "validate", "groundtruth", "animate", "deform",
                                     "demo"])
def test_a_bad_flag_prints_that_commands_usage(command):
    required = ["-o", "x"] if command in ("groundtruth", "animate") else []
    r = run(command, "--no-such-flag", *required, "x.xml")
    assert r.returncode == 2
    assert r.stderr.startswith(f"usage: raycga {command} ")
    assert f"raycga {command}: error: unrecognized arguments: --no-such-flag" in r.stderr


@pytest.mark.parametrize("command", [None, "render", "validate", "groundtruth", "animate",
                                     "deform", "demo", "plugin-dir"])
def test_help_is_plain_text(command):
    r = run(*([command] if command else []), "--help")
    assert r.returncode == 0 and "usage: raycga" in r.stdout
    for markup in ("``", ":mod:", ":func:", ":class:", ".. "):
        assert markup not in r.stdout, (markup, r.stdout)


def test_mitsuba_flags_select_variant_sensor_threads_and_parameters(tmp_path):
    """-m, -s, -t and --define as the mitsuba program takes them: the second
    sensor of a two-sensor scene renders at its own film size."""
    scene = tmp_path / "two.xml"
    scene.write_text("""<scene version="3.0.0">
  <default name="r" value="0.5"/>
  <integrator type="path"/>
  <sensor type="perspective"><film type="hdrfilm"><integer name="width" value="20"/>
    <integer name="height" value="10"/></film></sensor>
  <sensor type="perspective"><transform name="to_world"><lookat origin="0,0,4" target="0,0,0"
    up="0,1,0"/></transform><film type="hdrfilm"><integer name="width" value="30"/>
    <integer name="height" value="18"/></film></sensor>
  <emitter type="constant"/>
  <shape type="sphere"><float name="radius" value="$r"/></shape>
</scene>
""")
    out = tmp_path / "s1.exr"
    r = run("render", scene, "-o", out, "-m", "scalar_rgb", "-s", "1", "-t", "1",
            "--define", "r=1.5", "--spp", "4", "-q")
    assert r.returncode == 0, r.stderr
    from raycga.rendering.outputs import read_exr

    img = read_exr(out)
    assert img.shape[:2] == (18, 30)
    wide = read_exr(out)
    r = run("render", scene, "-o", tmp_path / "s1b.exr", "--mode", "scalar_rgb", "--sensor", "1",
            "-D", "r=0.2", "--spp", "4", "-q")
    assert r.returncode == 0, r.stderr
    assert read_exr(tmp_path / "s1b.exr").mean() != pytest.approx(wide.mean(), rel=1e-3)
    r = run("render", scene, "-o", tmp_path / "s2.exr", "-m", "scalar_rgb", "-s", "2")
    assert r.returncode == 2 and "sensor index 2" in r.stderr and "2 sensor(s)" in r.stderr
    assert not (tmp_path / "s2.exr").exists()


def test_several_scenes_and_png_jpeg_outputs(tmp_path):
    a, b = tmp_path / "a.xml", tmp_path / "b.xml"
    shutil.copy(SCENES / "lines_exact.xml", a)
    shutil.copy(SCENES / "lines.xml", tmp_path / "lines.xml")
    shutil.copy(SCENES / "lines_shape.xml", b)
    out = tmp_path / "out"
    r = run("render", a, b, "-o", out, *SMALL, "-q")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"{s}{e}" for s in "ab" for e in (".exr", ".png", ".omnidir.json", ".opencv.yaml",
                                         ".kalibr.yaml"))
    # no -o: beside each scene, as the mitsuba program writes
    r = run("render", a, *SMALL, "-q")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "a.exr").is_file() and (tmp_path / "a.png").is_file()
    import mitsuba as mi

    for name, channels in (("p.png", 3), ("j.jpg", 3)):
        r = run("render", a, "-o", tmp_path / name, *SMALL, "-q")
        assert r.returncode == 0, r.stderr
        pic = np.array(mi.Bitmap(str(tmp_path / name)))
        assert pic.dtype == np.uint8 and pic.shape == (24, 40, channels) and pic.max() > 50
        assert (tmp_path / (Path(name).stem + ".omnidir.json")).is_file()
        assert not (tmp_path / (Path(name).stem + ".exr")).exists()


def test_progress_in_a_log_is_plain_lines():
    """stderr a pipe: one line per stage and per count update, no carriage return."""
    r = run("render", SCENES / "lines_exact.xml", "-o", "/dev/null/x.exr", *SMALL)
    assert r.returncode == 2               # the output is checked first: nothing said before
    import tempfile

    d = Path(tempfile.mkdtemp())
    r = run("render", SCENES / "lines_exact.xml", "-o", d / "o.exr", "--spp", "32",
            "--resolution", "40x24", "-m", "scalar_rgb")
    assert r.returncode == 0, r.stderr
    assert "\r" not in r.stderr
    lines = r.stderr.splitlines()
    assert lines[0].startswith("loading ") and "scalar_rgb" in lines[0]
    assert any(l.startswith("rendering: 32/32 spp, 100%") for l in lines)
    assert lines[-1].startswith("writing ")
    shutil.rmtree(d)


def test_a_checkout_without_plugins_uses_the_installed_ones(tmp_path):
    """The checkout's raycga/ shadows the installed package (it is first on
    sys.path from the checkout's root) and has no compiled plugins: the
    plugins of the installed distribution are found, and the README's
    commands work."""
    import raycga

    installed = raycga._installed_package()
    assert installed is not None and (installed / "plugins" / "catadioptric.so").is_file()
    co = tmp_path / "checkout"
    shutil.copytree(ROOT / "raycga", co / "raycga",
                    ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    shutil.copytree(SCENES, co / "scenes")
    assert not list((co / "raycga").rglob("*.so"))
    r = run("plugin-dir", cwd=co)
    assert r.returncode == 0, r.stderr
    assert Path(r.stdout.strip()) == installed
    r = run("render", "scenes/lines_exact.xml", "-o", "out.exr", *SMALL, "-q", cwd=co)
    assert r.returncode == 0, r.stderr
    mitsuba = Path(sys.executable).parent / "mitsuba"
    m = subprocess.run([str(mitsuba), "-a", str(installed), "-m", "scalar_rgb",
                        "scenes/lines_exact.xml", "-o", "m.exr"], cwd=co, capture_output=True,
                       text=True, timeout=600)
    assert m.returncode == 0, m.stderr
    code = ("import sys; sys.path.insert(0, '.'); import raycga, mitsuba as mi; "
            "assert raycga.__file__.startswith(sys.argv[1]), raycga.__file__; "
            "mi.set_variant('scalar_rgb'); mi.load_dict({'type': 'paraboloid'}); print('ok')")
    r = subprocess.run([sys.executable, "-c", code, str(co)], cwd=co, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_demo_scenes_are_found_without_a_checkout():
    """raycga demo after a pip install: the scenes travel with the package."""
    import raycga
    from raycga.apps.demo import default_scenes_dir

    installed = raycga._installed_package()
    assert installed is not None and (installed / "scenes" / "lines_exact.xml").is_file()
    assert (default_scenes_dir() / "lines_exact.xml").is_file()

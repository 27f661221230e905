"""The pip-only path of a new user (issue #11): ``pip install <checkout>`` into a
fresh venv, then the README's commands with that venv's programs, from the
checkout's root and from a folder outside it.

"The checkout" is a copy of the files git tracks (``git ls-files``, with the
new files not yet added that git does not ignore: the tree a clone has once the
working tree is committed) in a temporary folder: it has no compiled plugins
(the ones ``make`` copies into ``raycga/plugins/`` are ignored), so from its
root the source folder ``raycga/`` shadows the installed package and must find
the installed plugins.
``pip install`` is the plain one, with build isolation (the build takes minutes:
this test is slow on purpose).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: environment variables of the test run that a new user's shell would not have
UNSET = ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "RAYCGA_PLUGIN_DIR")


def copy_tracked_files(dst: Path) -> Path:
    """The files git tracks, and the new ones it does not ignore, as they are in
    the working tree."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         cwd=ROOT, capture_output=True, check=True)
    names = [n for n in out.stdout.decode().split("\0") if n]
    assert "pyproject.toml" in names and "scenes/lines_exact.xml" in names
    for name in names:
        src = ROOT / name
        if src.is_file():            # a tracked file deleted in the working tree is left out
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / name)
    return dst


class Venv:
    """A fresh virtual environment and the commands run with its programs."""

    def __init__(self, path: Path):
        self.bin = path / "bin"
        self.python = self.bin / "python"
        self.env = {k: v for k, v in os.environ.items() if k not in UNSET}
        self.env["PATH"] = f"{self.bin}{os.pathsep}{self.env.get('PATH', '')}"
        self.env["VIRTUAL_ENV"] = str(path)
        r = subprocess.run([sys.executable, "-m", "venv", str(path)], capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, r.stderr

    def run(self, *args, cwd: Path, timeout: int = 900, expect: int = 0):
        args = [str(a) for a in args]
        exe = str(self.bin / args[0]) if (self.bin / args[0]).exists() else args[0]
        r = subprocess.run([exe, *args[1:]], cwd=cwd, env=self.env, capture_output=True,
                           text=True, timeout=timeout)
        assert r.returncode == expect, (
            f"{' '.join(args)} (in {cwd}): exit {r.returncode}, expected {expect}\n"
            f"--- stdout\n{r.stdout[-4000:]}\n--- stderr\n{r.stderr[-4000:]}")
        return r


def exr_summary(venv: Venv, path: Path, cwd: Path) -> dict:
    """Shape and largest value of an EXR, read with the venv's Mitsuba."""
    code = ("import json, sys, numpy as np, mitsuba as mi; mi.set_variant('scalar_rgb'); "
            "a = np.array(mi.Bitmap(sys.argv[1]), dtype=np.float64); "
            "print(json.dumps({'shape': list(a.shape), 'max': float(a.max()), "
            "'finite': bool(np.isfinite(a).all())}))")
    return json.loads(venv.run("python", "-c", code, path, cwd=cwd).stdout)


def test_pip_install_then_the_readme_commands(tmp_path):
    checkout = copy_tracked_files(tmp_path / "checkout")
    assert not list((checkout / "raycga").rglob("*.so")), "the copy has no compiled plugins"
    venv = Venv(tmp_path / "venv")
    venv.run("python", "-m", "pip", "install", checkout, cwd=tmp_path, timeout=3600)

    site = Path(venv.run("python", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                         cwd=tmp_path).stdout.strip())
    installed = site / "raycga"
    for name in ("paraboloid", "spheroid", "hyperboloid", "catadioptric"):
        assert (installed / "plugins" / f"{name}.so").is_file(), name
    assert (installed / "scenes" / "lines_exact.xml").is_file()
    outside = tmp_path / "elsewhere"
    outside.mkdir()

    # ---- from the checkout's root: its raycga/ (no plugins) shadows the install
    r = venv.run("python", "-c", "import raycga; print(raycga.__file__)", cwd=checkout)
    assert Path(r.stdout.strip()).resolve() == (checkout / "raycga" / "__init__.py").resolve()
    r = venv.run("python", "-m", "raycga", "plugin-dir", cwd=checkout)
    plugin_dir = Path(r.stdout.strip())
    assert plugin_dir.resolve() == installed.resolve()
    # the README's command (at 256 x 256, 4 spp: the scene's own 1024 x 1024 takes
    # a minute in scalar_rgb, and the size changes nothing of what is checked)
    venv.run("mitsuba", "-a", plugin_dir, "-m", "scalar_rgb", "-Dres=256", "-Dspp=4",
             "scenes/lines_exact.xml", "-o", "out.exr", cwd=checkout)
    img = exr_summary(venv, checkout / "out.exr", checkout)
    assert img["shape"][:2] == [256, 256] and img["finite"] and img["max"] > 0.1, img
    # the README's Python: import raycga first, then the plugins load
    code = ("import raycga\nimport mitsuba as mi\nmi.set_variant('llvm_ad_rgb')\n"
            "mirror = mi.load_dict({'type': 'paraboloid', 'semi_latus_rectum': 1.0, "
            "'theta_min': 45.0, 'theta_max': 180.0, "
            "'bsdf': {'type': 'conductor', 'material': 'none'}})\nprint(mirror.class_name())")
    assert venv.run("python", "-c", code, cwd=checkout).stdout.strip() == "Paraboloid"
    js = tmp_path / "validate.json"
    r = venv.run("raycga", "validate", "scenes/sphere_lines_exact.xml", "--json", js,
                 cwd=checkout)
    v = json.loads(js.read_text())
    assert v["passed"] is True and len(v["lines"]) == 10
    assert all(line["status"] != "fail" for line in v["lines"])
    assert "line_09" in r.stdout

    # ---- from a folder outside the checkout: the installed package alone
    assert venv.run("raycga", "--version", cwd=outside).stdout.startswith("raycga ")
    r = venv.run("python", "-m", "raycga", "plugin-dir", cwd=outside)
    assert Path(r.stdout.strip()).resolve() == installed.resolve()
    venv.run("mitsuba", "-a", r.stdout.strip(), "-m", "scalar_rgb", "-Dres=96", "-Dspp=4",
             checkout / "scenes" / "lines_exact.xml", "-o", "out.exr", cwd=outside)
    img = exr_summary(venv, outside / "out.exr", outside)
    assert img["shape"][:2] == [96, 96] and img["finite"] and img["max"] > 0.1, img
    # raycga demo finds the scenes installed with the package.  At the default
    # 1024 x 1024 and 256 spp it renders for many minutes; at 256 x 256, 8 spp,
    # the validator judges fewer lines (a run with none judged does not pass:
    # exit 1), but none may fail.
    demo = outside / "demo"
    r = subprocess.run([str(venv.bin / "raycga"), "demo", "--out", str(demo),
                        "--resolution", "256x256", "--spp", "8"], cwd=outside, env=venv.env,
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode in (0, 1), r.stdout[-4000:] + r.stderr[-4000:]
    summary = json.loads((demo / "summary.json").read_text())
    assert len(summary) == 12
    assert r.returncode == (0 if all(run["passed"] for run in summary) else 1)
    for run in summary:
        assert Path(run["scene"]).resolve().parent == (installed / "scenes").resolve(), run["scene"]
        assert run["resolution"] == [256, 256] and run["spp"] == 8
        assert (demo / f"{run['run']}.exr").is_file() and (demo / f"{run['run']}.png").is_file()
        assert run["n_fail"] == 0, (run["run"], [l for l in run["lines"] if l["status"] == "fail"])
    assert sum(run["n_pass"] for run in summary) >= 10, "the demo judged hardly any line"
    for run in ("lines_exact_l1", "hyper_exact_l1", "ellipsoid_exact_l1"):
        assert (demo / f"{run}.omnidir.json").is_file(), run

"""The world scenes (issue #11): a generated HDR sky and textured surfaces
seen through every rig (``scenes/world_*.xml``, written with their textures
by ``scenes/make_scenes.py``), rendered as a user renders them."""
from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import use_variant

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"
#: rig -> whether it is central (a unified camera model, a .omnidir.json)
RIGS = {"para": True, "hyper": True, "ellipsoid": True, "shape": True,
        "sphere": False, "displaced": False}


def make_scenes():
    """scenes/make_scenes.py as a module (it is a script, not a package)."""
    spec = importlib.util.spec_from_file_location("make_scenes_under_test", SCENES / "make_scenes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(*args, cwd=ROOT):
    """``python -m raycga ARGS`` as a user runs it (this checkout's raycga
    from any folder)."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return subprocess.run([sys.executable, "-m", "raycga", *map(str, args)], cwd=cwd,
                          env=dict(os.environ, PYTHONPATH=path), capture_output=True, text=True,
                          timeout=600)


def sun_point(ms) -> np.ndarray:
    """A point towards the sun, far beyond the world (the sky is at infinity)."""
    a, e = math.radians(ms.SUN_AZIMUTH), math.radians(ms.SUN_ELEVATION)
    return 1e6 * np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])


# ------------------------------------------------------------ the generator

def test_make_scenes_check_reproduces_every_file():
    """The committed scenes are what make_scenes.py writes, byte for byte,
    and the textures pixel for pixel."""
    r = subprocess.run([sys.executable, str(SCENES / "make_scenes.py"), "--check"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    names = set(make_scenes().world_files())
    assert names == {"world_geometry.xml", *(f"world_{rig}.xml" for rig in RIGS)}
    assert all((SCENES / n).is_file() for n in names)


def test_check_names_what_differs_and_write_round_trips(tmp_path, monkeypatch, capsys):
    ms = make_scenes()
    monkeypatch.setattr(ms, "HERE", tmp_path)
    assert ms.main([]) == 0                              # writes everything into tmp_path
    for name in ms.world_files():
        assert (tmp_path / name).read_bytes() == (SCENES / name).read_bytes(), name
    assert ms.main(["--check"]) == 0
    capsys.readouterr()
    with open(tmp_path / "world_para.xml", "a") as f:
        f.write(" ")
    grid = ms.grid_texture()
    grid[:8, :8] = 255 - grid[:8, :8]
    ms.write_texture(tmp_path / "textures" / "world_grid.png", grid)
    (tmp_path / "world_hyper.xml").unlink()
    assert ms.main(["--check"]) == 1
    out = capsys.readouterr().out
    assert "world_para.xml" in out and "world_grid.png" in out and "world_hyper.xml" in out
    assert "world_ellipsoid.xml" not in out and "world_sky.exr" not in out
    assert ms.main(["--bogus"]) == 2


def test_textures_are_small_and_seeded():
    ms = make_scenes()
    textures = ms.world_textures()
    total = sum((SCENES / n).stat().st_size for n in textures)
    assert total < 3_000_000, total
    sky = textures["textures/world_sky.exr"]
    assert sky.shape == (ms.SKY_SIZE[1], ms.SKY_SIZE[0], 3) and sky.dtype == np.float32
    assert np.isfinite(sky).all() and sky.min() >= 0.0
    # the same seed, the same pixels
    assert np.array_equal(ms.world_sky(), sky)
    # the sun's disk (the map less the map without it) has its radius and
    # radiance, and with the directional emitter makes SUN_IRRADIANCE
    h, w = sky.shape[:2]
    theta = (np.arange(h) + 0.5) / h * np.pi
    d_omega = (np.pi / h) * (2 * np.pi / w) * np.sin(theta)[:, None]
    s = sun_point(ms) / 1e6
    cos_s = ms.sky_directions(w, h) @ s
    disk_radiance = ms.SUN_DISK_RADIANCE
    try:
        ms.SUN_DISK_RADIANCE = 0.0
        disk = (sky - ms.world_sky()).astype(np.float64)
    finally:
        ms.SUN_DISK_RADIANCE = disk_radiance
    gamma = np.arccos(np.clip(cos_s, -1, 1))
    assert not disk[gamma > math.radians(ms.SUN_RADIUS) + np.pi / h].any()
    assert disk[gamma < math.radians(ms.SUN_RADIUS) - np.pi / h].min() == pytest.approx(
        disk_radiance * min(ms.SUN_COLOUR), rel=1e-3)
    omega = 2 * math.pi * (1 - math.cos(math.radians(ms.SUN_RADIUS)))
    flux = (disk * (d_omega * cos_s)[..., None]).sum(axis=(0, 1))
    np.testing.assert_allclose(flux, disk_radiance * omega * np.array(ms.SUN_COLOUR), rtol=0.03)
    direction, irradiance = ms.sun_light()
    np.testing.assert_allclose(direction, -s, atol=1e-12)
    np.testing.assert_allclose(np.array(irradiance) + disk_radiance * omega * np.array(ms.SUN_COLOUR),
                               ms.SUN_IRRADIANCE * np.array(ms.SUN_COLOUR), rtol=1e-12)


def test_mitsuba_sees_the_sky_as_written():
    """Mitsuba's envmap, turned as world_geometry.xml turns it, shows the sun
    in the sun's direction, blue at the zenith and the ground below."""
    use_variant("scalar_rgb")
    import mitsuba as mi

    ms = make_scenes()
    em = mi.load_dict({"type": "envmap", "filename": str(SCENES / "textures" / "world_sky.exr"),
                       "to_world": mi.ScalarTransform4f().rotate([1, 0, 0], 90)})

    def radiance(d):
        si = mi.SurfaceInteraction3f()
        si.wi = -mi.ScalarVector3f(*np.asarray(d, dtype=float))
        return np.array(em.eval(si))

    s = sun_point(ms) / 1e6
    assert radiance(s).mean() > 0.5 * ms.SUN_DISK_RADIANCE
    zenith, nadir = radiance([0, 0, 1]), radiance([0, 0, -1])
    assert zenith[2] > 2 * zenith[0] and 0.2 < zenith[2] < 1.0
    assert nadir[0] > nadir[2] and 0.1 < nadir.mean() < 0.5
    # the other side of the sky, at the sun's elevation, is sky, not sun
    assert radiance(s * [-1, -1, 1]).mean() < 2.0


# ------------------------------------------------------------ the renders

def _sun_pixel(rig: str, out: Path, scene: Path, ms):
    """(row, column) of the sun in the image: for a central rig from its
    .omnidir.json with cv2.omnidir, else by raycga's exact projection."""
    if RIGS[rig]:
        import cv2

        side = json.loads(out.with_suffix(".omnidir.json").read_text())
        pts, _ = cv2.omnidir.projectPoints(sun_point(ms).reshape(1, 1, 3), np.array(side["rvec"], float),
                                           np.array(side["tvec"], float), np.array(side["K"], float),
                                           float(side["xi"]), np.array(side["D"], float))
        x, y = pts.reshape(2)
        return int(round(y)), int(round(x))               # OpenCV: pixel centres at integers
    use_variant("scalar_rgb")
    from raycga.cameras import project
    from raycga.rendering import render as R
    from raycga.rendering import scene as S

    rig_model = S.rig(R.load_scene(scene, (64, 64)))
    pr = project(rig_model, np.reshape(sun_point(ms), (1, 3)))
    assert pr.visible[0, 0], "the sun is not in view"
    x, y = pr.pixels[0, 0]
    return int(math.floor(y)), int(math.floor(x))        # continuous pixels: centres at +1/2


@pytest.mark.parametrize("rig", list(RIGS))
def test_world_scene_renders(rig, tmp_path):
    from raycga.rendering.outputs import read_exr

    ms = make_scenes()
    scene = SCENES / f"world_{rig}.xml"
    out = tmp_path / f"{rig}.exr"
    # from another folder: the include and the textures resolve beside the scene
    r = run("render", scene, "-o", out, "--spp", 16, "--resolution", "64x64",
            "-m", "scalar_rgb", "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert out.with_suffix(".omnidir.json").is_file() == RIGS[rig]
    img = read_exr(out)[..., :3].astype(np.float64)
    assert img.shape == (64, 64, 3) and np.isfinite(img).all() and img.min() >= 0.0
    # not black, and not the sun everywhere: sky, ground and objects
    lum = img.mean(-1)
    assert 0.2 < np.median(lum) < 1.5, np.median(lum)
    # the sky is seen: blue pixels, and the sun where the rig's model puts it
    blue = (img[..., 2] > 1.3 * img[..., 0]) & (img[..., 2] > 0.3)
    assert blue.mean() > 0.15, blue.mean()
    row, col = _sun_pixel(rig, out, scene, ms)
    # (the disk is 50 times the sky, and some 4 degrees across: at 64 x 64 a
    # fraction of a pixel; the sky beside it stays under 3)
    window = lum[max(row - 1, 0):row + 2, max(col - 1, 0):col + 2]
    assert window.max() > 8.0, (row, col, window.max(), np.unravel_index(lum.argmax(), lum.shape))
    # the image corners are outside the mirror: no weight through the exact
    # sensor, the zenith's sky past the paraboloid shape
    corners = img[[0, 0, -1, -1], [0, -1, 0, -1]]
    if rig == "shape":
        assert (corners[:, 2] > 1.5 * corners[:, 0]).all() and (corners[:, 2] > 0.2).all(), corners
    else:
        assert (corners == 0).all(), corners


def test_world_llvm_and_scale(tmp_path):
    """The default variant renders the world too, and the picture does not
    change with $scale (the rig and the world scale together, the sky is at
    infinity)."""
    from raycga.rendering.outputs import read_exr

    imgs = []
    for scale in (1, 0.01):
        out = tmp_path / f"s{scale}.exr"
        r = run("render", SCENES / "world_para.xml", "-o", out, "--spp", 16, "--resolution", "48x48",
                "-D", f"scale={scale}", "-q")
        assert r.returncode == 0, r.stderr
        imgs.append(np.clip(read_exr(out)[..., :3].astype(np.float64), 0, 1))
    a, b = imgs
    assert abs(a.mean() - b.mean()) < 0.02 * a.mean()
    assert np.median(np.abs(a - b)) < 0.02


def test_world_scene_needs_its_textures(tmp_path):
    """A world scene copied without its textures fails with exit 2 and a
    message naming the missing file, not a crash."""
    for name in ("world_para.xml", "world_geometry.xml"):
        shutil.copy(SCENES / name, tmp_path / name)
    r = run("render", tmp_path / "world_para.xml", "-o", tmp_path / "x.png", "--spp", 1,
            "--resolution", "8x8", "-m", "scalar_rgb", "-q")
    assert r.returncode == 2, r.stderr
    assert "textures/world_sky.exr" in r.stderr and "Traceback" not in r.stderr, r.stderr

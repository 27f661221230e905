"""Nothing lost, nothing half-written, every failure a clear one (issue #10).

Fault injection as a user meets it, on the real command line in child
processes: read-only folders (``chmod 555``; when the suite runs as root, for
whom no folder is read-only, the child runs in a mount namespace of its own
where the folder is a read-only bind mount), outputs that are folders or files,
signals sent at chosen moments (while rendering, while writing, while an
animation is staged), two writers of the same outputs, absurd resolutions
under a memory limit, and the films Mitsuba makes besides RGB (AOVs, RGBA).
"""
from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from raycga import atomic
from raycga.errors import Interrupted, OutputError

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "scenes"


def _env(home: Path, extra=None) -> dict:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e["HOME"] = str(home)            # Dr.Jit's kernel cache
    e.update(extra or {})
    return e


def read_only(folder: Path) -> list[str]:
    """Make ``folder`` read-only for the child: ``chmod 555``, and for root a
    command prefix that runs the child with ``folder`` a read-only bind mount."""
    folder.chmod(0o555)
    if os.geteuid() != 0:
        return []
    return ["unshare", "--map-root-user", "--mount", "sh", "-c",
            'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" "$0" && exec "$@"',
            str(folder)]


def cli(*args, cwd=ROOT, env=None, read_only_dir=None, limit_as=None, timeout=600):
    def pre():
        resource.setrlimit(resource.RLIMIT_AS, (limit_as, limit_as))
    prefix = read_only(read_only_dir) if read_only_dir is not None else []
    return subprocess.run([*prefix, sys.executable, "-m", "raycga", *map(str, args)], cwd=cwd,
                          env=_env(Path.home(), env), capture_output=True, text=True,
                          timeout=timeout, preexec_fn=pre if limit_as is not None else None)


def one_error_line(r, *words):
    """Exit 2 with one line on stderr naming the problem (after the progress's
    stage lines, if any), no traceback, no render."""
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = [l for l in r.stderr.splitlines() if l.strip()]
    errors = [l for l in lines if "error:" in l]
    assert len(errors) == 1 and lines[-1] == errors[0], r.stderr
    assert all(l.startswith("loading ") for l in lines[:-1]), r.stderr
    assert "Traceback" not in r.stderr and "rendering:" not in r.stderr
    for w in words:
        assert str(w) in errors[0], (w, errors[0])
    return errors[0]


def entries(d: Path):
    return sorted(p.name for p in Path(d).iterdir())


RENDER = ["render", SCENES / "lines_exact.xml", "--spp", 2, "--resolution", "48x32",
          "--variant", "scalar_rgb", "--quiet"]


# -- outputs checked before the work --------------------------------------------------------

def test_read_only_folder_is_refused_before_rendering(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    r = cli(*RENDER, "-o", ro / "out.exr", read_only_dir=ro)
    one_error_line(r, ro, "cannot write")
    assert entries(ro) == []
    # the same folder, writable: the same command renders (the refusal was the folder's)
    ro.chmod(0o755)
    r = cli(*RENDER, "-o", ro / "out.exr")
    assert r.returncode == 0, r.stderr
    assert entries(ro) == ["out.exr", "out.kalibr.yaml", "out.omnidir.json", "out.opencv.yaml", "out.png"]


@pytest.mark.parametrize("command", ["groundtruth", "validate --save", "validate --json",
                                     "animate", "deform", "demo"])
def test_read_only_folder_every_command(tmp_path, command):
    ro = tmp_path / "ro"
    ro.mkdir()
    scene = SCENES / "lines_exact.xml"
    common = ["--variant", "scalar_rgb"]
    args = {
        "groundtruth": ["groundtruth", scene, "-o", ro / "gt.exr", *common],
        "validate --save": ["validate", scene, "--save", ro / "v.exr", *common],
        "validate --json": ["validate", scene, "--json", ro / "v.json", *common],
        "animate": ["animate", scene, "-o", ro / "seq", *common],
        "deform": ["deform", "--out", ro / "d", *common],
        "demo": ["demo", "--out", ro / "d", *common],
    }[command]
    one_error_line(cli(*args, read_only_dir=ro), ro)
    ro.chmod(0o755)
    assert entries(ro) == []


def test_outputs_that_are_folders_or_files(tmp_path):
    (tmp_path / "out.exr").mkdir()
    one_error_line(cli(*RENDER, "-o", tmp_path / "out.exr"), "out.exr", "is a folder")
    (tmp_path / "b.png").mkdir()              # the preview's path is a folder
    one_error_line(cli(*RENDER, "-o", tmp_path / "b.exr"), "b.png", "is a folder")
    (tmp_path / "file").write_text("x")
    one_error_line(cli(*RENDER, "-o", tmp_path / "file" / "c.exr"), "is not a folder")
    one_error_line(cli("animate", SCENES / "lines_exact.xml", "-o", tmp_path / "file"),
                   "file", "is a file, not a folder")
    one_error_line(cli("deform", "--out", tmp_path / "file"), "is a file, not a folder")
    one_error_line(cli("validate", SCENES / "lines_exact.xml", "--save", tmp_path / "v.png"),
                   "v.png", ".exr")
    one_error_line(cli("groundtruth", SCENES / "lines_exact.xml", "-o", tmp_path / "g.png"),
                   "g.png", ".exr")
    assert entries(tmp_path) == ["b.png", "file", "out.exr"]
    assert entries(tmp_path / "b.png") == [] and entries(tmp_path / "out.exr") == []


def test_scene_that_is_a_folder_and_a_wrong_plugin_dir(tmp_path):
    (tmp_path / "s.xml").mkdir()
    one_error_line(cli("render", tmp_path / "s.xml", "-o", tmp_path / "o.exr"), "is a folder")
    r = cli(*RENDER, "-o", tmp_path / "o.exr", env={"RAYCGA_PLUGIN_DIR": str(tmp_path / "nope")})
    assert r.returncode == 2
    assert "RAYCGA_PLUGIN_DIR" in r.stderr.splitlines()[-1] and "Traceback" not in r.stderr
    assert entries(tmp_path) == ["s.xml"]


# -- all or nothing -------------------------------------------------------------------------

def test_a_set_fails_whole_and_keeps_the_earlier_one(tmp_path, monkeypatch):
    """The PNG cannot be written, or the last rename fails: the earlier
    complete set stays as it was, and no staging folder is left."""
    from raycga.apps.cli import main
    from raycga.rendering import outputs

    out = tmp_path / "out.exr"
    assert main([*map(str, RENDER), "-o", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert sorted(before) == ["out.exr", "out.kalibr.yaml", "out.omnidir.json", "out.opencv.yaml", "out.png"]

    class Full:
        def write(self, path):
            raise OSError(28, "No space left on device", path)

    with monkeypatch.context() as m:
        m.setattr(outputs, "png_bitmap", lambda image: Full())
        assert main([*map(str, RENDER), "-o", str(out), "--resolution", "40x24"]) == 2
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before

    real, calls = os.replace, {"n": 0, "failed": 0}

    def replace(a, b):
        calls["n"] += 1
        if (Path(b).name == "out.omnidir.json" and Path(a).name == "out.omnidir.json"
                and not calls["failed"]):
            calls["failed"] += 1          # the new camera file's rename fails, once
            raise OSError(5, "Input/output error", str(b))
        return real(a, b)

    with monkeypatch.context() as m:
        m.setattr(atomic.os, "replace", replace)
        assert main([*map(str, RENDER), "-o", str(out), "--resolution", "40x24"]) == 2
    assert calls["failed"] == 1 and calls["n"] > 4
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_add_many_writes_at_once_and_fails_whole(tmp_path):
    """OutputSet.add_many: the writers run at the same time (three of them
    meet at a barrier, which one at a time could not pass), and one that
    fails, after the others have written, leaves nothing: no output, no
    staging folder."""
    meet = threading.Barrier(3, timeout=20)

    def writer(text, fail=False):
        def write(tmp):
            Path(tmp).write_text(text)
            meet.wait()
            if fail:
                raise OSError(28, "No space left on device", tmp)
        return write

    with atomic.OutputSet() as out:
        out.add_many({tmp_path / f"{k}.txt": writer(k) for k in "abc"})
    assert sorted(p.read_text() for p in tmp_path.iterdir()) == ["a", "b", "c"]
    meet.reset()
    with pytest.raises(OSError, match="No space"):
        with atomic.OutputSet() as out:
            out.add_many({tmp_path / "d.txt": writer("d"), tmp_path / "e.txt": writer("e"),
                          tmp_path / "a.txt": writer("new a", fail=True)})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt", "c.txt"]
    assert (tmp_path / "a.txt").read_text() == "a"


def test_output_set_under_concurrent_writers_and_a_locked_reader(tmp_path):
    """Two writers commit sets of the same paths over and over; a reader
    that takes the shared lock never finds a mixed set, and the last set is whole."""
    names = ["a.exr", "a.png", "a.json"]
    stop, bad, seen = threading.Event(), [], set()

    def writer(tag):
        for k in range(60):
            with atomic.OutputSet() as out:
                for n in names:
                    out.add(tmp_path / n, lambda tmp: Path(tmp).write_text(f"{tag}:{k}"))

    def reader():
        while not stop.is_set():
            with atomic.locked(tmp_path, shared=True):
                got = {(tmp_path / n).read_text() for n in names if (tmp_path / n).exists()}
            seen.update(got)
            if len(got) > 1:
                bad.append(got)

    ts = [threading.Thread(target=writer, args=(t,)) for t in "xy"]
    rd = threading.Thread(target=reader)
    rd.start()
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    stop.set()
    rd.join()
    assert bad == []
    assert len(seen) > 2            # the reader saw sets of both writers come and go
    assert len({(tmp_path / n).read_text() for n in names}) == 1
    assert entries(tmp_path) == sorted(names)


def test_two_concurrent_renders_leave_one_complete_set(tmp_path):
    out = tmp_path / "out.exr"
    args = [sys.executable, "-m", "raycga", *map(str, RENDER[:-5]), "--variant", "scalar_rgb",
            "--quiet", "-o", str(out)]
    for _ in range(2):
        ps = [subprocess.Popen(args + ["--resolution", res], cwd=ROOT, stderr=subprocess.PIPE,
                               text=True) for res in ("48x32", "64x40")]
        for p in ps:
            assert p.wait(timeout=600) == 0, p.stderr.read()
        import mitsuba as mi
        from raycga.rendering.outputs import read_exr

        exr = read_exr(out).shape[:2]
        png = np.array(mi.Bitmap(str(out.with_suffix(".png")))).shape[:2]
        side = json.loads((tmp_path / "out.omnidir.json").read_text())["image_size"]
        assert exr == png == (side[1], side[0])
        assert entries(tmp_path) == ["out.exr", "out.kalibr.yaml", "out.omnidir.json", "out.opencv.yaml", "out.png"]


# -- signals --------------------------------------------------------------------------------

def _signal_when(args, sig, ready, cwd, timeout=600):
    """Start ``raycga args``, wait until ``ready(stderr_so_far)`` or a staging
    folder appears (as ``ready`` says), send ``sig``; return (rc, stderr, moment)."""
    p = subprocess.Popen([sys.executable, "-m", "raycga", *map(str, args)], cwd=ROOT,
                         env=_env(Path.home()), stderr=subprocess.PIPE, text=True, bufsize=1)
    err: list[str] = []
    t = threading.Thread(target=lambda: err.extend(iter(lambda: p.stderr.read(1), "")))
    t.start()
    t0 = time.time()
    moment = None
    while p.poll() is None and time.time() - t0 < timeout:
        moment = ready("".join(err))
        if moment:
            p.send_signal(sig)
            break
        time.sleep(0.002)
    rc = p.wait(timeout=timeout)
    t.join()
    return rc, "".join(err), moment


def _interrupted(rc, err, sig, command):
    assert rc == 128 + sig, (rc, err)
    last = [l for l in err.replace("\r", "\n").splitlines() if l.strip()][-1]
    assert last == f"raycga {command}: interrupted" and "Traceback" not in err, err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_while_rendering_leaves_nothing(tmp_path, sig):
    args = ["render", SCENES / "lines_exact.xml", "-o", tmp_path / "out.exr", "--spp", 64,
            "--resolution", "512x512"]
    rc, err, moment = _signal_when(args, sig, lambda e: "rendering: " in e and "spp," in e,
                                   tmp_path)
    assert moment
    _interrupted(rc, err, sig, "render")
    assert entries(tmp_path) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_while_writing_leaves_nothing_or_the_whole_set(tmp_path, sig):
    """The signal goes the moment the staging folder appears (the EXR being
    written); the run ends interrupted with nothing left, or, when the set was
    already being renamed into place, complete with the whole set."""
    out = tmp_path / "out.exr"
    args = ["render", SCENES / "lines_exact.xml", "-o", out, "--spp", 1, "--resolution",
            "2048x2048", "--quiet"]

    def staging(_):
        return any(p.name.startswith(".out.") for p in tmp_path.iterdir())

    rc, err, moment = _signal_when(args, sig, staging, tmp_path)
    assert moment, err
    if rc == 0:
        assert entries(tmp_path) == ["out.exr", "out.kalibr.yaml", "out.omnidir.json", "out.opencv.yaml", "out.png"]
    else:
        _interrupted(rc, err, sig, "render")
        assert entries(tmp_path) == []


def test_sigterm_during_animate_leaves_no_partial_sequence(tmp_path):
    out = tmp_path / "seq"
    args = ["animate", SCENES / "lines_exact.xml", "-o", out, "--frames", 12, "--spp", 4,
            "--resolution", "128x128"]

    def two_frames(_):
        st = [p for p in tmp_path.iterdir() if p.name.startswith(".seq.")]
        return bool(st) and len(list(st[0].glob("frame_*.exr"))) >= 2

    rc, err, moment = _signal_when(args, signal.SIGTERM, two_frames, tmp_path)
    assert moment
    _interrupted(rc, err, signal.SIGTERM, "animate")
    assert entries(tmp_path) == []


def test_a_signal_during_the_commit_waits_for_the_whole_set(tmp_path, monkeypatch):
    """In process: SIGTERM arrives between two renames of a set; the set is
    renamed whole, and the interruption is raised at the next checkpoint."""
    real = os.replace

    def replace(a, b):
        if Path(b).name == "a.png":
            os.kill(os.getpid(), signal.SIGTERM)
        return real(a, b)

    monkeypatch.setattr(atomic.os, "replace", replace)
    with atomic.signals_as_interrupts():
        with atomic.OutputSet() as out:
            for n in ("a.exr", "a.png", "a.json"):
                out.add(tmp_path / n, lambda tmp: Path(tmp).write_text("1"))
        assert entries(tmp_path) == ["a.exr", "a.json", "a.png"]
        with pytest.raises(Interrupted) as e:
            atomic.checkpoint()
    assert e.value.exit_status == 143


# -- sizes and memory -----------------------------------------------------------------------

def test_absurd_resolutions_are_refused_up_front(tmp_path):
    t0 = time.time()
    for res in ("65536x65536", "30000x30000"):      # more values than one Dr.Jit array holds
        line = one_error_line(cli(*RENDER, "-o", tmp_path / "o.exr", "--resolution", res),
                              res, "Dr.Jit")
        assert "Mpixel" in line
    # under a memory limit: the estimate against the room left, both figures in the message
    lim = 3 * 2 ** 30
    for cmd in (["render", *RENDER[1:], "-o", tmp_path / "o.exr"],
                ["groundtruth", SCENES / "lines_exact.xml", "-o", tmp_path / "g.exr",
                 "--variant", "scalar_rgb"],
                ["deform", "--out", tmp_path / "d", "--variant", "scalar_rgb", "--quiet"]):
        line = one_error_line(cli(*cmd, "--resolution", "20000x20000", limit_as=lim),
                              "20000x20000", "GB")
        assert "needs about" in line and ("ulimit -v" in line or "available" in line)
    assert entries(tmp_path) == []
    # a render that fits renders under the same limit
    r = cli(*RENDER, "-o", tmp_path / "o.exr", limit_as=lim)
    assert r.returncode == 0, r.stderr
    assert time.time() - t0 < 300


def test_check_memory_names_both_figures():
    from raycga.resources import available_memory, check_memory

    room, source = available_memory()
    assert room is not None and room > 0 and source
    with pytest.raises(Exception) as e:
        check_memory(room * 10 + 1e12, "a test job", "ask for less")
    assert "a test job needs about" in str(e.value) and "ask for less" in str(e.value)
    check_memory(1, "a small job")


# -- films besides RGB ------------------------------------------------------------------------

_BOX = """<scene version="3.0.0">
  <integrator type="{integrator}">{aovs}</integrator>
  <sensor type="perspective">
    <float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, -4, 1" target="0, 0, 0.5" up="0, 0, 1"/></transform>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="32"/>
      <string name="pixel_format" value="{pixel_format}"/></film>
    <sampler type="{sampler}"><integer name="sample_count" value="16"/></sampler>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.2, 0.3, 1.0"/></emitter>
  <shape type="sphere"><point name="center" x="0" y="0" z="0.5"/><float name="radius" value="0.8"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.9, 0.2, 0.1"/></bsdf></shape>
</scene>
"""


def _box(tmp_path, integrator="path", aovs="", pixel_format="rgb", sampler="independent"):
    p = tmp_path / f"box_{integrator}_{pixel_format}_{sampler}.xml"
    p.write_text(_BOX.format(integrator=integrator, aovs=aovs, pixel_format=pixel_format,
                             sampler=sampler))
    return p


def _channels(path):
    import mitsuba as mi

    b = mi.Bitmap(str(path))
    return [b.struct_()[k].name for k in range(b.channel_count())], np.array(b), b.metadata()


def test_aov_scene_writes_the_mitsuba_programs_layers(tmp_path):
    import raycga

    scene = _box(tmp_path, "aov", '<string name="aovs" value="dd.y:depth,nn:sh_normal"/>'
                 '<integrator type="path" name="col"/>')
    r = cli("render", scene, "-o", tmp_path / "ours.exr", "--spp", 16, "--quiet")
    assert r.returncode == 0, r.stderr
    ref = tmp_path / "ref.exr"
    m = subprocess.run([str(Path(sys.executable).parent / "mitsuba"), "-a",
                        str(raycga.plugin_dir()), "-m", "llvm_ad_rgb", str(scene), "-o", str(ref)],
                       capture_output=True, text=True, cwd=ROOT, timeout=600, env=_env(Path.home()))
    assert m.returncode == 0, m.stderr
    ours, ref_names = _channels(tmp_path / "ours.exr"), _channels(ref)
    assert ours[0] == ref_names[0] and len(ours[0]) > 3 and "dd.y.T" in ours[0]
    # the same picture: the depth layer agrees where both see the sphere
    k = ours[0].index("dd.y.T")
    assert np.allclose(ours[1][..., k], ref_names[1][..., k], rtol=0, atol=0.05)
    png = np.array(__import__("mitsuba").Bitmap(str(tmp_path / "ours.png")))
    assert png.shape[2] == 3 and png.dtype == np.uint8
    assert png[..., 0].mean() != png[..., 2].mean()        # colour, not grey


def test_rgba_film_gives_a_colour_png_with_alpha(tmp_path):
    r = cli("render", _box(tmp_path, pixel_format="rgba"), "-o", tmp_path / "o.exr", "--spp", 8,
            "--quiet")
    assert r.returncode == 0, r.stderr
    names, exr, _ = _channels(tmp_path / "o.exr")
    assert names == ["R", "G", "B", "A"]
    import mitsuba as mi

    png = np.array(mi.Bitmap(str(tmp_path / "o.png")))
    assert png.shape[2] == 4
    centre = png[16, 24].astype(int)        # the red sphere, opaque
    assert centre[0] > centre[1] + 40 and centre[3] == 255
    alpha = np.round(np.clip(exr[..., 3], 0, 1) * 255)     # alpha is not gamma-encoded
    assert np.abs(png[..., 3].astype(int) - alpha).max() <= 1


def test_stratified_spp_is_the_count_asked_for(tmp_path):
    out = tmp_path / "o.exr"
    r = cli("render", _box(tmp_path, sampler="stratified"), "-o", out, "--spp", 100)
    assert r.returncode == 0, r.stderr
    assert "WARN" not in r.stderr and "rounding" not in r.stderr, r.stderr
    assert "100/100 spp" in r.stderr and "100 spp" in r.stdout
    _, _, meta = _channels(out)
    assert int(meta["raycga.spp"]) == 100


def test_a_count_the_sampler_cannot_render_is_announced_once(tmp_path, monkeypatch, capsys):
    """A sampler that takes only squares of at least 4 samples cannot render
    7 spp in passes: one notice, and the image says what was rendered."""
    from raycga.rendering import render as R

    rule = lambda n: max(4, (int(np.ceil(np.sqrt(n)))) ** 2)   # noqa: E731
    monkeypatch.setattr(R, "_sample_count_rule", lambda sampler: rule)
    R.set_variant("scalar_rgb")
    scene = R.load_scene(_box(tmp_path))
    im = R.render_image(scene, spp=7, progress=True)
    err = capsys.readouterr().err
    assert err.count("note:") == 1 and f"rendering {im.spp} spp" in err
    assert im.spp != 7 and all(rule(n) == n for n in [im.spp // im.passes])
    assert f"{im.spp}/{im.spp} spp" in err


# -- start-up -------------------------------------------------------------------------------

def test_mitsuba_llvm_variant_before_import_raycga_never_aborts():
    code = ("import mitsuba as mi; mi.set_variant('llvm_ad_rgb'); import raycga; "
            "s = mi.load_dict(mi.cornell_box()); mi.render(s, spp=1); print('rendered')")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=600, env=_env(Path.home()))
    assert r.returncode != -signal.SIGABRT and "LLVM ERROR" not in r.stderr, r.stderr[-2000:]
    if r.returncode != 0:     # this machine's Dr.Jit found an old libLLVM first: say what to do
        assert "ImportError" in r.stderr and "import raycga before mitsuba" in r.stderr, r.stderr
    else:
        assert "rendered" in r.stdout


_HANG = """
import ctypes, sys
from pathlib import Path
from raycga import atomic
atomic.GRACE_SECONDS = float(sys.argv[2])
with atomic.signals_as_interrupts("hang"):
    with atomic.OutputSet() as out:
        out.add(Path(sys.argv[1]) / "a.txt", lambda tmp: Path(tmp).write_text("a"))
        print("staged", flush=True)
        m = ctypes.create_string_buffer(64)          # a glibc mutex, zeroed: unlocked
        libc = ctypes.CDLL(None)
        libc.pthread_mutex_lock(m)
        libc.pthread_mutex_lock(m)                   # native code that never returns
"""


@pytest.mark.parametrize("how", ["grace", "second signal"])
def test_a_process_stuck_in_native_code_still_ends_clean(tmp_path, how):
    """The main thread waits in native code (a deadlock: no Python runs, the
    signal's exception can never be raised): the watchdog removes the staging
    folder and ends the process with 143, after the grace period or at once
    on a second signal."""
    p = subprocess.Popen([sys.executable, "-c", _HANG, str(tmp_path),
                          "1.0" if how == "grace" else "600"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=_env(Path.home()))
    assert p.stdout.readline().strip() == "staged"
    assert any(e.name.startswith(".a.") for e in tmp_path.iterdir())
    time.sleep(0.5)                          # into the native call
    t0 = time.time()
    p.send_signal(signal.SIGTERM)
    if how == "second signal":
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
    rc = p.wait(timeout=60)
    dt = time.time() - t0
    assert rc == 143 and dt < 30
    assert dt >= 0.9 if how == "grace" else dt < 5
    assert p.stderr.read().strip().splitlines()[-1] == "hang: interrupted"
    assert entries(tmp_path) == []

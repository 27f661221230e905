"""The dataset manifest: what it expands to, and an error naming the key for
each kind of bad input (no rendering here)."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from raycga.datasets import EXAMPLES, ManifestError, load_manifest, parse_manifest
from raycga.datasets.manifest import expand, frame_seed, frame_seeds, random_poses, spec_sha256
from raycga.errors import RenderError, UsageError
from raycga.rendering.render import pass_seed
from raycga.datasets.scenes import LineSet, Room

# the manifest module imports Mitsuba (the rig builders): the Mitsuba layer's tests
pytestmark = pytest.mark.mitsuba

ROOT = Path(__file__).resolve().parents[2]

BASE = """
[dataset]
seed = 5
spp = 4
resolution = 64
[[rigs]]
builder = "para"
[[scenes]]
shipped = "lines"
[[trajectories]]
name = "walk"
random = { translation = [[-1, 1], [-1, 1], [0, 0.5]] }
frames = 3
"""


def plan_of(text, base=ROOT):
    return parse_manifest(textwrap.dedent(text), base=base)


def error_of(text, base=ROOT) -> str:
    with pytest.raises(ManifestError) as e:
        plan_of(text, base)
    return str(e.value)


# ------------------------------------------------------------------ what it expands to

def test_the_shipped_examples_parse_to_their_products():
    counts = {}
    for path in sorted(EXAMPLES.glob("*.toml")):
        counts[path.name] = load_manifest(path).frame_count
    # para_lines: 1 rig x 1 scene x (24 + 16 frames); rigs_rooms: (para, hyper x 2,
    # ellipsoidal) x (room x 2, lines x 2) x 8 frames; sweep_list: 4 hyper variants x 4
    # frames + displaced x 4 + shape x 4 (an explicit list)
    assert counts == {"para_lines.toml": 40, "rigs_rooms.toml": 128, "sweep_list.toml": 24}


def test_lists_and_ranges_make_rig_variants_in_order():
    plan = plan_of(BASE.replace('builder = "para"', 'builder = "hyper"\n'
                                'eccentricity = [1.5, 2.0]\n'
                                'theta_max = { start = 170, stop = 180, step = 5 }'))
    assert list(plan.rigs) == [f"hyper-{i:02d}" for i in range(6)]
    got = [(r.params["eccentricity"], r.params["theta_max"]) for r in plan.rigs.values()]
    assert got == [(1.5, 170), (1.5, 175), (1.5, 180), (2.0, 170), (2.0, 175), (2.0, 180)]
    assert plan.frame_count == 6 * 3


def test_vector_values_and_their_alternatives():
    assert expand([0.1, 0.0, 0.0], vector=3) == [[0.1, 0.0, 0.0]]
    assert expand([[0.1, 0, 0], [0, 0.1, 0]], vector=3) == [[0.1, 0, 0], [0, 0.1, 0]]
    assert expand({"start": 1.0, "stop": 2.0, "num": 5}) == [1.0, 1.25, 1.5, 1.75, 2.0]
    plan = plan_of(BASE.replace('builder = "para"', 'builder = "hyper"\n'
                                'camera_offset = [[0.05, 0, 0], [0, 0.05, 0]]\n'
                                'resolution = [96, 48]'))
    assert [r.params["camera_offset"] for r in plan.rigs.values()] == [[0.05, 0, 0],
                                                                        [0, 0.05, 0]]
    assert {r.resolution for r in plan.rigs.values()} == {(96, 48)}


def test_the_dataset_resolution_is_the_default_of_the_rigs():
    plan = plan_of(BASE)
    assert plan.rigs["para"].resolution == (64, 64)


def test_scene_parameters_and_procedural_seeds_make_scene_variants():
    plan = plan_of(BASE.replace('shipped = "lines"',
                                'shipped = "lines"\nparams = { scale = [1, 2] }')
                   + '[[scenes]]\nprocedural = "room"\nseed = [3, 4, 5]\n')
    assert list(plan.scenes) == ["lines-00", "lines-01", "room-00", "room-01", "room-02"]
    assert [plan.scenes[k].params["scale"] for k in ("lines-00", "lines-01")] == [1, 2]
    assert [plan.scenes[k].params["seed"] for k in ("room-00", "room-01", "room-02")] == [3, 4, 5]
    assert plan.frame_count == 5 * 3


def test_list_mode_takes_the_named_sequences_only():
    text = BASE.replace("seed = 5", 'seed = 5\ncombine = "list"') + textwrap.dedent("""
        [[rigs]]
        name = "h"
        builder = "hyper"
        eccentricity = [1.5, 3.0]
        [[sequences]]
        rig = "h"
        scene = "lines"
        trajectory = "walk"
        [[sequences]]
        rig = "para"
        scene = "lines"
        trajectory = "walk"
        """)
    plan = plan_of(text)
    assert [s.id for s in plan.sequences] == ["h-00__lines__walk", "h-01__lines__walk",
                                              "para__lines__walk"]


def test_frame_specs_are_stable_when_the_manifest_grows():
    """A frame keeps its seed and its specification when other rigs or
    trajectories are added (so a grown manifest resumes the frames it had)."""
    small = {s["frame_id"]: s for s in plan_of(BASE).frames()}
    grown = plan_of(BASE + '[[rigs]]\nbuilder = "spherical"\n[[trajectories]]\nname = "b"\n'
                    'random = {}\nframes = 2\n')
    big = {s["frame_id"]: s for s in grown.frames()}
    assert len(big) == 2 * (3 + 2) and set(small) < set(big)
    for fid, spec in small.items():
        assert spec_sha256(spec) == spec_sha256(big[fid]) and spec["seed"] == big[fid]["seed"]
    seeds = [s["seed"] for s in big.values()]
    assert all(0 <= s < 2 ** 32 for s in seeds) and len(set(seeds)) == len(seeds)
    assert max(seeds) >= 65536                 # 32 bits, not 16
    assert frame_seed(5, "x/000000") != frame_seed(6, "x/000000")


def test_frame_seeds_are_distinct_and_stable():
    """Forced collisions (8-bit seeds for 200 frames): every seed distinct; a
    frame whose first choice no earlier frame took keeps it; the same set
    of frames, in any order, gives the same seeds; more frames than seeds
    is refused."""
    ids = [f"s{j}/{k:06d}" for j in range(4) for k in range(50)]
    seeds = frame_seeds(3, ids, bits=8)
    assert len(set(seeds.values())) == len(ids) and max(seeds.values()) < 256
    assert frame_seeds(3, ids[::-1], bits=8) == seeds
    first = {fid: frame_seed(3, fid, 0, 8) for fid in ids}
    kept = [fid for fid in ids if seeds[fid] == first[fid]]
    assert 100 < len(kept) < len(ids)                      # collisions were resolved
    taken = set()
    for fid in sorted(ids):                                # the earliest id keeps its choice
        if first[fid] not in taken:
            assert seeds[fid] == first[fid]
        taken.add(seeds[fid])
    with pytest.raises(UsageError, match="distinct 8-bit seeds"):
        frame_seeds(3, [f"a/{k:06d}" for k in range(257)], bits=8)


def test_pass_seeds_are_distinct():
    """render_image's pass seeds: the old seed * 65536 + i below 2^16; for
    32-bit seeds, pass 0 of distinct seeds is distinct (here 2^16 seeds
    sharing their low bits, the worst case of the old scheme)."""
    assert [pass_seed(7, i) for i in range(3)] == [7 * 65536 + i for i in range(3)]
    s = [5 + (k << 16) for k in range(2 ** 16)]
    assert len({pass_seed(x, 0) for x in s}) == len(s)
    assert len({pass_seed(2 ** 32 - 1, i) for i in range(16)}) == 16
    for bad in (-1, 2 ** 32):
        with pytest.raises(RenderError, match="seed must be in"):
            pass_seed(bad, 0)


def test_random_poses_stay_within_their_bounds():
    box = [[-1.0, 2.0], [0.5, 0.75], [0.0, 0.0]]
    P = random_poses(200, 9, box, yaw_deg=[10, 20], tilt_deg=[0, 5])
    t = P[:, :3, 3]
    assert np.all((t >= np.array(box)[:, 0]) & (t <= np.array(box)[:, 1]))
    R = P[:, :3, :3]
    assert np.allclose(np.einsum("kji,kjl->kil", R, R), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(R), 1.0)
    tilt = np.degrees(np.arccos(np.clip(R[:, 2, 2], -1, 1)))      # rig axis from world +z
    assert tilt.max() <= 5.0 + 1e-9 and tilt.max() > 3.0
    assert np.allclose(random_poses(200, 9, box, [10, 20], [0, 5]), P)
    assert not np.allclose(random_poses(200, 10, box, [10, 20], [0, 5]), P)


def test_a_tum_file_gives_one_frame_per_pose(tmp_path):
    tum = tmp_path / "traj.txt"
    tum.write_text("# t tx ty tz qx qy qz qw\n0.0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1\n"
                   "1.0 1 1 0 0 0 0.7071067811865476 0.7071067811865476\n")
    text = BASE.replace('random = { translation = [[-1, 1], [-1, 1], [0, 0.5]] }\nframes = 3',
                        'tum = "traj.txt"')
    plan = plan_of(text, base=tmp_path)
    tr = plan.trajectories["walk"]
    assert tr.frames == 3 and list(tr.times) == [0.0, 0.5, 1.0]
    assert np.allclose(tr.matrices[2][:3, 3], [1, 1, 0])
    assert np.allclose(tr.matrices[2][:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    interp = plan_of(text.replace('tum = "traj.txt"', 'tum = "traj.txt"\nframes = 5'),
                     base=tmp_path).trajectories["walk"]
    assert interp.frames == 5 and np.allclose(interp.matrices[1][:3, 3], [0.5, 0, 0])


def test_inline_key_poses_are_interpolated():
    text = BASE.replace('random = { translation = [[-1, 1], [-1, 1], [0, 0.5]] }', """poses = [
        { t = 0, translation = [0, 0, 0] }, { t = 2, translation = [2, 0, 0] } ]
        scheme = "linear"
        """).replace("frames = 3", "frames = 5")
    tr = plan_of(text).trajectories["walk"]
    assert np.allclose([m[0, 3] for m in tr.matrices], [0, 0.5, 1, 1.5, 2])
    assert tr.tum[2].split()[:2] == ["1.000000000", "1.000000000000"]


def test_procedural_scenes_are_seeded():
    a = LineSet.build(LineSet.check({"seed": 4, "count": 6}))
    assert a == LineSet.build(LineSet.check({"seed": 4, "count": 6}))
    assert a != LineSet.build(LineSet.check({"seed": 5, "count": 6}))
    for line in a.values():
        p0, p1 = np.array(line["p0"]), np.array(line["p1"])
        mid = (p0 + p1) / 2
        assert 2.5 <= math.hypot(mid[0], mid[1]) <= 8.0 and -3 <= mid[2] <= 5
        assert np.linalg.norm(p1 - p0) == pytest.approx(80.0)
    r = Room.build(Room.check({"seed": 2}))
    assert r != Room.build(Room.check({"seed": 3}))
    for k, v in r.items():              # every wall faces the rig at the origin
        if k.startswith("wall"):
            M = np.array(v["to_world"])
            assert np.dot(M[:3, 2], -M[:3, 3]) > 0, k


# ------------------------------------------------------------------ errors name the key

def test_groundtruth_values_and_a_shape_rig_of_a_known_material():
    assert plan_of(BASE).groundtruth == "depth"
    for value, mode in (("true", "depth"), ('"depth"', "depth"), ('"world"', "world"),
                        ("false", False)):
        plan = plan_of(BASE.replace("spp = 4", f"spp = 4\ngroundtruth = {value}"))
        assert plan.groundtruth == mode and next(plan.frames())["groundtruth"] == mode
    shape = plan_of(BASE.replace('builder = "para"',
                                 'builder = "hyper"\npath = "shape"\nmaterial = "Au"'))
    assert shape.rigs["hyper"].material == "Au"


@pytest.mark.parametrize("edit, words", [
    (("[[rigs]]", "[[rigs]]\ncolour = 1"), ["rigs[0]", "unknown key 'colour'"]),
    (('builder = "para"', 'builder = "fisheye"'), ["rigs[0].builder", "fisheye"]),
    (('builder = "para"', 'builder = "hyper"\neccentricity = 0.5'),
     ["rigs[0] (hyper)", "eccentricity"]),
    (('builder = "para"', 'builder = "para"\nto_world = 1'), ["rigs[0].to_world"]),
    (('builder = "para"', 'builder = "para"\nscale = -1'), ["rigs[0] (para).scale"]),
    (('builder = "para"', 'builder = "para"\ntheta_min = []'), ["rigs[0] (para).theta_min",
                                                               "empty list"]),
    (('builder = "para"', 'builder = "para"\ntheta_min = { start = 1, num = 2 }'),
     ["rigs[0] (para).theta_min", "range"]),
    (('shipped = "lines"', 'shipped = "nowhere"'),
     ["scenes[0] (nowhere).shipped", "no shipped scene"]),
    (('shipped = "lines"', 'xml = "missing.xml"'), ["scenes[0] (missing).xml", "not found"]),
    (('shipped = "lines"', 'procedural = "lines"\nslant_deg = [0, 95]'),
     ["scenes[0] (lines).slant_deg", "90"]),
    (('shipped = "lines"', 'procedural = "maze"'), ["scenes[0].procedural", "maze"]),
    (("frames = 3", ""), ["trajectories[0] (walk).frames"]),
    (("frames = 3", "frames = 3\nscheme = \"bezier\""), ["trajectories[0] (walk).scheme"]),
    (("random = { translation = [[-1, 1], [-1, 1], [0, 0.5]] }",
      "random = { translation = [[1, -1], [0, 0], [0, 0]] }"),
     ["trajectories[0] (walk).random.translation[0]"]),
    (("spp = 4", "spp = 0"), ["dataset.spp"]),
    (("seed = 5", 'seed = 5\ncombine = "all"'), ["dataset.combine"]),
    (("seed = 5", 'seed = 5\ncombine = "list"'), ["[[sequences]]"]),
    (("[[scenes]]", "[[scene]]"), ["unknown key 'scene'"]),
    (("[dataset]", "format = 2\n[dataset]"), ["format", "2"]),
    (("seed = 5", "seed = 5 5"), ["not valid TOML"]),
    (('builder = "para"', 'builder = "hyper"\npath = "shape"\nmaterial = "unobtainium"'),
     ["rigs[0] (hyper).material", "shape path cannot be built", "unobtainium"]),
    (("spp = 4", 'spp = 4\ngroundtruth = "all"'), ["dataset.groundtruth", '"world"']),
    (("spp = 4", "spp = 4\ngroundtruth = 1"), ["dataset.groundtruth", "got 1"]),
])
def test_bad_manifests_name_the_key_and_the_problem(edit, words):
    msg = error_of(BASE.replace(*edit, 1))
    assert msg.startswith("manifest '<string>': "), msg
    for w in words:
        assert w in msg, (w, msg)


def test_a_missing_or_folder_manifest(tmp_path):
    with pytest.raises(ManifestError, match="not found"):
        load_manifest(tmp_path / "none.toml")
    with pytest.raises(ManifestError, match="is a folder"):
        load_manifest(tmp_path)


def test_two_rigs_of_one_name_are_refused():
    msg = error_of(BASE + '[[rigs]]\nbuilder = "para"\n')
    assert "two rigs have the id 'para'" in msg


def test_a_list_sequence_naming_no_rig():
    msg = error_of(BASE.replace("seed = 5", 'seed = 5\ncombine = "list"')
                   + '[[sequences]]\nrig = "hyper"\nscene = "lines"\ntrajectory = "walk"\n')
    assert "sequences[0].rig: no rig named 'hyper'" in msg and "para" in msg


# ------------------------------------------------------------------ the command line

def run_cli(*args, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "raycga", "dataset", *map(str, args)],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_cli_bad_manifest_exits_2_naming_the_key(tmp_path):
    m = tmp_path / "m.toml"
    m.write_text(BASE.replace('builder = "para"', 'builder = "para"\nfov = 40'))
    r = run_cli(m, "--out", tmp_path / "out")
    assert r.returncode == 2, r.stderr
    assert "rigs[0] (para): fov" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()
    r = run_cli(tmp_path / "none.toml", "--out", tmp_path / "out")
    assert r.returncode == 2 and "not found" in r.stderr
    r = run_cli(EXAMPLES / "para_lines.toml", "--out", tmp_path / "o", "--scheduler", "mars")
    assert r.returncode == 2 and "--scheduler" in r.stderr


def test_cli_dry_run_prints_the_count_and_estimates(tmp_path):
    r = run_cli(EXAMPLES / "rigs_rooms.toml", "--dry-run")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("128 frames in 16 sequences")
    assert lines[1].startswith("time: about ") and lines[2].startswith("disk: about ")
    assert "cost model" in lines[3]
    assert not list(tmp_path.iterdir())


TOMLI_CHECK = """
import json, sys
sys.modules["tomllib"] = None            # as on Python < 3.11: no tomllib
import raycga.datasets.manifest as m
from raycga.datasets import EXAMPLES
assert m.tomllib.__name__ == "tomli", m.tomllib
print(json.dumps({p.name: [m.spec_sha256(s) for s in m.load_manifest(p).frames()]
                  for p in sorted(EXAMPLES.glob("*.toml"))}))
"""


def test_the_tomli_parser_of_older_pythons_reads_the_same_plans():
    """With tomllib hidden (Python < 3.11), the manifest module takes the
    tomli package pyproject.toml declares for those Pythons, and every shipped
    example expands to the same frames as with tomllib."""
    r = subprocess.run([sys.executable, "-c", TOMLI_CHECK], cwd=ROOT, capture_output=True,
                       text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout.strip().splitlines()[-1])
    want = {p.name: [spec_sha256(s) for s in load_manifest(p).frames()]
            for p in sorted(EXAMPLES.glob("*.toml"))}
    assert got == want and len(want) == 3 and all(want.values())

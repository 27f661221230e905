"""The dataset manifest: a TOML file naming rigs, scenes and trajectories.

A manifest is read (:func:`load_manifest`, :func:`parse_manifest`),
validated, with a :class:`ManifestError` naming the key and the problem
(``manifest 'm.toml': rigs[1] (hyper).eccentricity: must be > 1 (got 0.5)``),
and expanded into a :class:`Plan`: every rig variant, scene variant and
trajectory, the sequences (their product, or an explicit list) and one
frame specification per frame (:meth:`Plan.frames`), which is what the
engine renders (:mod:`raycga.datasets.engine`).

Format (``format = 1``)
-----------------------

.. code-block:: toml

    format = 1                     # optional: this format's version

    [dataset]
    name = "para-lines"            # optional, for the description
    seed = 7                       # base of every frame's seed (default 0)
    spp = 16                       # samples per pixel (default 16)
    resolution = 256               # default for rigs without one: N or [W, H] (default 512)
    variant = "llvm_ad_rgb"        # default Mitsuba variant (the CLI's -m overrides it)
    groundtruth = true             # true/"depth" (default): the rig's rays once, each frame's
                                   # depth; "world": each frame's whole ground truth; false
    combine = "product"            # "product" (default) or "list" (then [[sequences]])
    integrator = { type = "path", max_depth = 3 }   # for scenes without an integrator

    [[rigs]]                       # one table per rig; values, lists or ranges
    name = "para"                  # default: the builder's name
    builder = "para"               # para | hyper | ellipsoidal | spherical (raycga.rigs)
    semi_latus_rectum = [0.5, 1.0] # a list: one rig per value
    theta_min = { start = 40, stop = 50, num = 3 }   # a range: linspace, stop included
    path = "exact"                 # "exact" (the catadioptric sensor) or "shape" (rigs.shape_rig)
    scale = 1.0                    # the rig's size: world units per mirror-frame unit
    displace = [0.05, 0.0, 0.0]    # optional: rigs.displaced (the camera moved; non-central)

    [[scenes]]                     # exactly one of shipped, xml, procedural
    name = "lines"
    shipped = "lines"              # a scene shipped with raycga (scenes/lines.xml)
    params = { scale = 1 }         # $name parameters of the XML (values, lists or ranges)

    [[scenes]]
    name = "random-lines"
    procedural = "lines"           # "lines" or "room" (raycga.datasets.scenes)
    seed = [1, 2]                  # the generator's parameters: values, lists or ranges
    count = 12

    [[trajectories]]               # exactly one of tum, keys, poses, random
    name = "orbit"
    poses = [ { t = 0, translation = [0, 0, 0] },
              { t = 1, translation = [1, 0, 0.2], axis = [0, 0, 1], angle_deg = 90 } ]
    scheme = "bezier"              # linear | quadratic | cubic | bezier
    frames = 24

    [[trajectories]]
    name = "shake"
    random = { translation = [[-0.5, 0.5], [-0.5, 0.5], [0, 0.3]], yaw_deg = [0, 360],
               tilt_deg = [0, 8] }
    frames = 10
    seed = 3                       # default: the dataset's seed

Rig parameters are the keyword arguments of the builders of
:mod:`raycga.rendering.rigs` (``to_world`` and ``spp`` excepted: the pose
comes from the trajectory, the samples from ``spp``), checked by calling the
builder.  A value is one value, a list of alternatives, or a range
``{start, stop, num}`` (``numpy.linspace``) or ``{start, stop, step}``
(``stop`` included when it falls on the grid); the rig's variants are the
product of its parameters' alternatives.  For the vector parameters
(``camera_position``, ``camera_offset``, ``displace``: 3 numbers;
``resolution``: N or ``[W, H]``) a flat list of numbers of the vector's
length is one value, a list of such lists the alternatives.  Variants of a
rig (and of a scene) are named ``NAME-00``, ``NAME-01``, ... in the order of
the product (the last parameter varying fastest, parameters in the order of
the table); the rig files (``rigs/NAME-00.json``) list each one's values.

Trajectories: ``tum`` (a TUM file: every pose a frame at its timestamp, or,
with ``frames``, interpolated through them by ``scheme``, default
``linear``), ``keys`` (a key-poses file of ``raycga animate``, JSON or TUM,
interpolated by ``scheme``, default the file's, else ``bezier``, at
``frames`` equal steps from the first key time to the last), ``poses`` (the
same key poses inline) and ``random`` (``frames`` independent poses,
:func:`random_poses`; timestamps ``k / fps``, ``fps`` default 1).  Poses are
world-from-rig (:mod:`raycga.animation.trajectory`'s convention).

Sequences are ``rig x scene x trajectory``: with ``combine = "product"``
every rig variant with every scene variant along every trajectory; with
``combine = "list"``, the ``[[sequences]]`` tables, each naming a ``rig``, a
``scene`` and a ``trajectory`` (a name stands for all its variants, a
variant id for itself).  Relative paths are relative to the manifest's
folder.

Determinism: every frame's seed is :func:`frame_seed` of the dataset's seed
and the frame's id, 32 bits, made distinct within the dataset
(:func:`frame_seeds`; stable when frames are added to or removed from the
manifest, but where two first choices collide); random trajectories and procedural scenes draw from
``numpy.random.default_rng(seed)`` in a documented order.
"""
from __future__ import annotations

import hashlib
import inspect
import itertools
import json
import math
import os
import re
from dataclasses import dataclass, field
from numbers import Integral, Real
from pathlib import Path

import mitsuba as mi
import numpy as np
from scipy.spatial.transform import Rotation

try:
    import tomllib
except ImportError:                     # Python < 3.11: the same parser, as a package
    import tomli as tomllib  # type: ignore[no-redef]

from ..animation.motion import SCHEMES, Interpolant, key_rotors, pose_matrices
from ..animation.trajectory import frame_times, load_keys, parse_keys, tum_lines
from ..errors import UsageError
from ..rendering import rigs as rig_builders
from ..rendering.render import DEFAULT_VARIANT
from . import scenes as scene_sources

__all__ = ["FORMAT", "ManifestError", "Plan", "RigVariant", "SceneVariant", "Trajectory",
           "Sequence", "load_manifest", "parse_manifest", "expand", "frame_seed", "frame_seeds",
           "random_poses", "spec_sha256", "BUILDERS"]

#: The manifest format this module reads.
FORMAT = 1

#: The rig builders a manifest may name (:mod:`raycga.rendering.rigs`).
BUILDERS = {"para": rig_builders.para, "hyper": rig_builders.hyper,
            "ellipsoidal": rig_builders.ellipsoidal, "spherical": rig_builders.spherical}

#: Rig keys that are not builder parameters.
RIG_KEYS = ("name", "builder", "path", "material", "scale", "displace")
#: Builder parameters a manifest may not give (the engine sets them).
RESERVED = ("to_world", "spp")
#: Vector parameters: a flat list of this many numbers is one value.
VECTORS = {"camera_position": 3, "camera_offset": 3, "displace": 3, "resolution": 2}

#: The ``groundtruth`` values and what each writes: ``"depth"`` (``true``, the
#: default): the rig's rays once (``rigs/RIG.rays.exr``) and every frame's
#: depth; ``"world"``: every frame's whole ground truth in world coordinates
#: (``NNNNNN.gt.exr``, as ``raycga groundtruth`` writes); ``false``: none.
GROUNDTRUTH = {True: "depth", "depth": "depth", "world": "world", False: False}

DATASET_KEYS = ("name", "seed", "spp", "resolution", "variant", "groundtruth", "combine",
                "integrator")
SCENE_KEYS = ("name", "shipped", "xml", "procedural", "params", "integrator")
TRAJECTORY_KEYS = ("name", "tum", "keys", "poses", "random", "scheme", "frames", "seed", "fps")
RANDOM_KEYS = ("translation", "yaw_deg", "tilt_deg")
SEQUENCE_KEYS = ("rig", "scene", "trajectory")

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


class ManifestError(UsageError):
    """A manifest that cannot be read or is not valid: the message names the
    file, the key and the problem (exit status 2)."""


# ------------------------------------------------------------------ values

def _is_number(v) -> bool:
    return isinstance(v, (Real, np.floating, np.integer)) and not isinstance(v, bool)


def _range(value: dict, where: str) -> list:
    keys = set(value)
    if not {"start", "stop"} <= keys or keys - {"start", "stop", "num", "step"} or \
            ("num" in keys) == ("step" in keys):
        raise ManifestError(f"{where}: a range is {{start, stop, num}} or {{start, stop, step}}"
                            f", got the keys {sorted(keys)}")
    for k in keys:
        if not _is_number(value[k]) or not math.isfinite(float(value[k])):
            raise ManifestError(f"{where}.{k}: expected a finite number, got {value[k]!r}")
    a, b = value["start"], value["stop"]
    if "num" in value:
        n = value["num"]
        if not isinstance(n, Integral) or n < 1:
            raise ManifestError(f"{where}.num: expected a positive integer, got {n!r}")
        if n == 1:
            return [a]
        return [float(v) for v in np.linspace(float(a), float(b), int(n))]
    step = value["step"]
    if not step or (b - a) / step < 0:
        raise ManifestError(f"{where}.step: must be non-zero and lead from start to stop "
                            f"(got start {a}, stop {b}, step {step})")
    n = int(math.floor((b - a) / step + 1e-9)) + 1
    if n > 100000:
        raise ManifestError(f"{where}: the range has {n} values (at most 100000)")
    if all(isinstance(v, Integral) for v in (a, b, step)):
        return [int(a + i * step) for i in range(n)]
    return [float(a + i * step) for i in range(n)]


def expand(value, where: str = "value", vector: int = 0) -> list:
    """The alternatives a manifest value stands for.

    One value, a list of values, or a range ``{start, stop, num}`` /
    ``{start, stop, step}``; ``vector`` > 0: a flat list of that many
    numbers is one value (a vector), a list of such lists the alternatives.

    Examples
    --------
    >>> expand(1.5), expand([1, 2]), expand({"start": 0, "stop": 1, "num": 3})
    ([1.5], [1, 2], [0.0, 0.5, 1.0])
    >>> expand({"start": 40, "stop": 50, "step": 5})
    [40, 45, 50]
    >>> expand([0, 0, -1], vector=3), expand([[0, 0, -1], [0, 0, -2]], vector=3)
    ([[0, 0, -1]], [[0, 0, -1], [0, 0, -2]])
    >>> expand([], "rigs[0].fov")
    Traceback (most recent call last):
    ...
    raycga.datasets.manifest.ManifestError: rigs[0].fov: an empty list has no value
    """
    if isinstance(value, dict):
        return _range(value, where)
    if isinstance(value, list):
        if not value:
            raise ManifestError(f"{where}: an empty list has no value")
        if vector and len(value) == vector and all(_is_number(v) for v in value):
            return [value]
        out = []
        for i, v in enumerate(value):
            if isinstance(v, dict):
                raise ManifestError(f"{where}[{i}]: a range cannot stand in a list; give the "
                                    "range itself")
            if isinstance(v, list) and not vector:
                raise ManifestError(f"{where}[{i}]: expected a value, got a list")
            out.append(v)
        return out
    return [value]


def _product(table: dict, keys, where: str, vectors: dict = VECTORS) -> list[dict]:
    """The product of the alternatives of ``keys`` of ``table`` (in their order)."""
    names = [k for k in keys if k in table]
    alts = [expand(table[k], f"{where}.{k}", vectors.get(k, 0)) for k in names]
    return [dict(zip(names, combo)) for combo in itertools.product(*alts)]


def _variant_ids(name: str, n: int) -> list[str]:
    if n == 1:
        return [name]
    width = max(2, len(str(n - 1)))
    return [f"{name}-{i:0{width}d}" for i in range(n)]


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def spec_sha256(spec: dict) -> str:
    """The SHA-256 of a frame specification's canonical JSON (sorted keys,
    shortest round-trip floats): a frame on disk is the planned frame when
    its record carries this checksum."""
    return hashlib.sha256(_canonical(spec).encode()).hexdigest()


def frame_seed(dataset_seed: int, frame_id: str, attempt: int = 0, bits: int = 32) -> int:
    """A frame's first-choice seed (``attempt`` 0): the first ``bits`` (32)
    bits of ``sha256(f"{dataset_seed}:{frame_id}")``, in [0, 2**32) (what
    :func:`raycga.rendering.render.render_image` takes,
    :func:`raycga.rendering.render.pass_seed`); ``attempt`` k > 0 hashes
    ``f"{dataset_seed}:{frame_id}:{k}"`` instead (:func:`frame_seeds`).

    >>> frame_seed(0, "para__lines__orbit/000000") == frame_seed(0, "para__lines__orbit/000000")
    True
    >>> 0 <= frame_seed(7, "a/000001") < 2**32
    True
    """
    text = f"{int(dataset_seed)}:{frame_id}" + (f":{int(attempt)}" if attempt else "")
    h = int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "big")
    return h >> (64 - int(bits))


def frame_seeds(dataset_seed: int, frame_ids, bits: int = 32) -> dict:
    """Every frame's seed, distinct: frame ids in sorted order, each takes
    its first :func:`frame_seed` attempt that no earlier one took.  A frame's
    seed depends on its own id, and on the others' only where two first
    choices collide (for n frames, about n^2 / 2^33 collisions: 0.01 at
    10^4 frames); ``bits`` (below 32) is for tests.

    >>> s = frame_seeds(1, [f"a/{k:06d}" for k in range(30)], bits=5)
    >>> len(set(s.values())), max(s.values()) < 32
    (30, True)
    """
    ids = sorted(set(frame_ids))
    taken, out = set(), {}
    if len(ids) > 2 ** int(bits):
        raise UsageError(f"{len(ids)} frames cannot have distinct {bits}-bit seeds")
    for fid in ids:
        k = 0
        while (seed := frame_seed(dataset_seed, fid, k, bits)) in taken:
            k += 1
        taken.add(seed)
        out[fid] = seed
    return out


# ------------------------------------------------------------------ parts

@dataclass
class RigVariant:
    """One rig: a builder of :mod:`raycga.rendering.rigs` and its values."""

    id: str
    name: str
    builder: str
    params: dict
    path: str = "exact"
    material: str = "none"
    scale: float = 1.0
    displace: list | None = None

    @classmethod
    def from_identity(cls, d: dict) -> "RigVariant":
        """The rig of a frame specification's ``rig`` (:meth:`identity`)."""
        return cls(d["id"], d["id"], d["builder"], dict(d["params"]), d["path"], d["material"],
                   d["scale"], d["displace"])

    def identity(self) -> dict:
        """What the frames' specifications say of this rig (JSON)."""
        return {"id": self.id, "builder": self.builder, "params": self.params,
                "path": self.path, "material": self.material, "scale": self.scale,
                "displace": self.displace}

    def sensor(self, spp: int | None = None) -> dict:
        """The ``catadioptric`` sensor dict (the builder's output, displaced
        if asked), at the identity pose."""
        d = BUILDERS[self.builder](**self.params, spp=spp)
        return d if self.displace is None else rig_builders.displaced(d, self.displace)

    @property
    def resolution(self) -> tuple[int, int]:
        film = self.sensor()["film"]
        return int(film["width"]), int(film["height"])


@dataclass
class SceneVariant:
    """One scene: a shipped or any Mitsuba XML scene (its sensors dropped),
    or a procedural one (:mod:`raycga.datasets.scenes`)."""

    id: str
    name: str
    kind: str                    # "xml" or "procedural"
    source: str                  # shipped name, the XML path as written, or the generator
    path: str | None = None      # the XML file, resolved (not part of the identity)
    sha256: str | None = None    # of the XML file
    params: dict = field(default_factory=dict)
    integrator: dict | None = None
    shipped: bool = False

    def identity(self) -> dict:
        """What the frames' specifications say of this scene (JSON): the
        source as written and the XML file's checksum, not where it is."""
        return {"id": self.id, "kind": self.kind, "source": self.source, "shipped": self.shipped,
                "sha256": self.sha256, "params": self.params, "integrator": self.integrator}


@dataclass
class Trajectory:
    """The poses of one trajectory: times (F,), world-from-rig matrices (F, 4, 4)
    (rigid, times a uniform scale for dilating key poses) and their TUM lines."""

    id: str
    kind: str
    times: np.ndarray
    matrices: np.ndarray
    tum: list[str]
    scheme: str | None = None

    @property
    def frames(self) -> int:
        return len(self.times)


@dataclass(frozen=True)
class Sequence:
    """A rig along a trajectory through a scene: the frames of one folder."""

    id: str
    rig: str
    scene: str
    trajectory: str


@dataclass
class Plan:
    """A validated, expanded manifest."""

    path: Path | None
    text: str
    name: str
    seed: int
    spp: int
    variant: str
    groundtruth: str | bool        # "depth", "world" or False (GROUNDTRUTH)
    integrator: dict
    rigs: dict[str, RigVariant]
    scenes: dict[str, SceneVariant]
    trajectories: dict[str, Trajectory]
    sequences: list[Sequence]

    @property
    def frame_count(self) -> int:
        return sum(self.trajectories[s.trajectory].frames for s in self.sequences)

    def frames(self, variant: str | None = None):
        """The specification of every frame, sequence by sequence (dicts of
        JSON values; :func:`spec_sha256` identifies each).  ``variant``
        overrides the manifest's."""
        variant = variant or self.variant
        seeds = frame_seeds(self.seed, [f"{seq.id}/{k:06d}" for seq in self.sequences
                                        for k in range(self.trajectories[seq.trajectory].frames)])
        for seq in self.sequences:
            traj = self.trajectories[seq.trajectory]
            rig = self.rigs[seq.rig].identity()
            scene = self.scenes[seq.scene].identity()
            for k in range(traj.frames):
                fid = f"{seq.id}/{k:06d}"
                yield {"format": FORMAT, "frame_id": fid, "sequence": seq.id, "frame": k,
                       "rig": rig, "scene": scene, "trajectory": seq.trajectory,
                       "timestamp": float(traj.times[k]),
                       "pose": np.asarray(traj.matrices[k], dtype=np.float64).tolist(),
                       "tum": traj.tum[k], "seed": seeds[fid],
                       "spp": self.spp, "variant": variant, "groundtruth": self.groundtruth,
                       "integrator": self.integrator}


# ------------------------------------------------------------------ parsing helpers

class _Where:
    def __init__(self, source: str):
        self.source = source

    def error(self, msg: str) -> ManifestError:
        return ManifestError(f"manifest '{self.source}': {msg}")


def _check_keys(table, allowed, where: str, w: _Where):
    if not isinstance(table, dict):
        raise w.error(f"{where}: expected a table, got {type(table).__name__}")
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise w.error(f"{where}: unknown key '{unknown[0]}' (expected one of "
                      f"{', '.join(allowed)})")


def _int(table, key, where, w, default, lo=0):
    v = table.get(key, default)
    if isinstance(v, bool) or not isinstance(v, Integral) or v < lo:
        raise w.error(f"{where}.{key}: expected an integer >= {lo}, got {v!r}")
    return int(v)


def _name(table, where, w, default):
    v = table.get("name", default)
    if not isinstance(v, str) or not _NAME.match(v):
        raise w.error(f"{where}.name: expected a name of letters, digits, '_', '.', '-' (at "
                      f"most 64, not starting with a symbol), got {v!r}")
    return v


def _tables(doc, key, w, required=True):
    v = doc.get(key)
    if v is None:
        if required:
            raise w.error(f"no [[{key}]]: a dataset needs at least one")
        return []
    if not isinstance(v, list) or not v or not all(isinstance(t, dict) for t in v):
        raise w.error(f"'{key}' must be an array of tables ([[{key}]])")
    return v


def _unique(ids, what, w):
    seen = set()
    for i in ids:
        if i in seen:
            raise w.error(f"two {what} have the id '{i}': give them different names")
        seen.add(i)


def _path(base: Path, text, where, w) -> Path:
    if not isinstance(text, str) or not text:
        raise w.error(f"{where}: expected a file path, got {text!r}")
    p = Path(text).expanduser()
    p = p if p.is_absolute() else base / p
    if not p.is_file():
        raise w.error(f"{where}: file '{p}' not found")
    return p


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ------------------------------------------------------------------ sections

def _dataset(doc, w) -> dict:
    d = doc.get("dataset", {})
    _check_keys(d, DATASET_KEYS, "dataset", w)
    out = {"name": d.get("name", "dataset"), "seed": _int(d, "seed", "dataset", w, 0),
           "spp": _int(d, "spp", "dataset", w, 16, lo=1)}
    if not isinstance(out["name"], str):
        raise w.error(f"dataset.name: expected a string, got {out['name']!r}")
    res = d.get("resolution", 512)
    try:
        rig_builders.para(resolution=res if isinstance(res, Integral) else tuple(res))
    except (TypeError, ValueError) as e:
        raise w.error(f"dataset.resolution: {e}".replace("resolution: ", "")) from e
    out["resolution"] = res
    variant = d.get("variant", DEFAULT_VARIANT)
    if not isinstance(variant, str) or not variant:
        raise w.error(f"dataset.variant: expected a Mitsuba variant name, got {variant!r}")
    out["variant"] = variant
    gt = d.get("groundtruth", True)
    if not (isinstance(gt, bool) or isinstance(gt, str) and gt in GROUNDTRUTH):
        raise w.error(f"dataset.groundtruth: expected true, false, \"depth\" or \"world\", "
                      f"got {gt!r}")
    out["groundtruth"] = GROUNDTRUTH[gt]
    combine = d.get("combine", "product")
    if combine not in ("product", "list"):
        raise w.error(f"dataset.combine: expected \"product\" or \"list\", got {combine!r}")
    out["combine"] = combine
    out["integrator"] = _integrator(d.get("integrator", {"type": "path", "max_depth": 3}),
                                    "dataset.integrator", w)
    return out


def _integrator(v, where, w):
    if not isinstance(v, dict) or not isinstance(v.get("type"), str):
        raise w.error(f"{where}: expected a table with a 'type' (a Mitsuba integrator, e.g. "
                      "{ type = \"path\", max_depth = 3 }), got " + repr(v))
    return v


def _builder_params(builder: str) -> list[str]:
    sig = inspect.signature(BUILDERS[builder])
    return [p for p in sig.parameters if p not in RESERVED]


def _check_shape_rig(sensor: dict, material: str, where: str, w) -> None:
    """The shape path's parts of a rig (:func:`raycga.rendering.rigs.shape_rig`),
    loaded in ``scalar_rgb`` (a variant set before is set again after): the
    mirror shape with its conductor, so that a material Mitsuba does not know,
    or a rig the shape plugins refuse, is the manifest's error, not every
    frame's."""
    before = mi.variant()
    try:
        mi.set_variant("scalar_rgb")
        parts = rig_builders.shape_rig(sensor, material=material)
        mi.load_dict({"type": "scene", "sensor": parts["camera"], "mirror": parts["mirror"]})
    except Exception as e:               # the builders' ValueError, Mitsuba's plain errors
        msg = str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__
        key = "material" if "material" in msg or "/ior/" in msg else "path"
        raise w.error(f"{where}.{key}: the shape path cannot be built "
                      f"({msg.split(': ', 2)[-1]})") from e
    finally:
        if before is not None and mi.variant() != before:
            mi.set_variant(before)


def _rigs(doc, ds, w) -> dict[str, RigVariant]:
    out: dict[str, RigVariant] = {}
    for i, t in enumerate(_tables(doc, "rigs", w)):
        builder = t.get("builder")
        where = f"rigs[{i}]"
        if builder not in BUILDERS:
            raise w.error(f"{where}.builder: expected one of {', '.join(BUILDERS)}, got "
                          f"{builder!r}")
        params = _builder_params(builder)
        for k in RESERVED:
            if k in t:
                raise w.error(f"{where}.{k}: not a manifest key (the pose comes from the "
                              "trajectory, the samples from dataset.spp; use 'scale' for the "
                              "rig's size)")
        _check_keys(t, RIG_KEYS + tuple(params), where, w)
        name = _name(t, where, w, builder)
        where = f"rigs[{i}] ({name})"
        path = t.get("path", "exact")
        if path not in ("exact", "shape"):
            raise w.error(f"{where}.path: expected \"exact\" or \"shape\", got {path!r}")
        material = t.get("material", "none")
        if not isinstance(material, str):
            raise w.error(f"{where}.material: expected a conductor material name, got "
                          f"{material!r}")
        if "material" in t and path != "shape":
            raise w.error(f"{where}.material: applies to path = \"shape\" only")
        table = dict(t)
        table.setdefault("resolution", ds["resolution"])
        combos = _product(table, [k for k in table if k in params or k in ("scale", "displace")],
                          where)
        ids = _variant_ids(name, len(combos))
        for vid, combo in zip(ids, combos):
            scale = combo.pop("scale", 1.0)
            displace = combo.pop("displace", None)
            if not _is_number(scale) or not float(scale) > 0 or not math.isfinite(float(scale)):
                raise w.error(f"{where}.scale: expected a number > 0, got {scale!r}")
            rig = RigVariant(vid, name, builder, combo, path, material, scale, displace)
            variant_of = f" (variant {vid})" if vid != name else ""
            try:
                sensor = rig.sensor()         # the builder checks every value
            except (TypeError, ValueError) as e:
                raise w.error(f"{where}: {e}{variant_of}") from e
            if path == "shape":
                _check_shape_rig(sensor, material, f"{where}{variant_of}", w)
            if vid in out:
                raise w.error(f"two rigs have the id '{vid}': give them different names")
            out[vid] = rig
    return out


def _scenes(doc, base, ds, w) -> dict[str, SceneVariant]:
    out: dict[str, SceneVariant] = {}
    ids_seen: list[str] = []
    for i, t in enumerate(_tables(doc, "scenes", w)):
        where = f"scenes[{i}]"
        kinds = [k for k in ("shipped", "xml", "procedural") if k in t]
        if len(kinds) != 1:
            raise w.error(f"{where}: give exactly one of shipped, xml, procedural (got "
                          f"{', '.join(kinds) or 'none'})")
        kind = kinds[0]
        allowed = SCENE_KEYS
        if kind == "procedural":
            gen = t["procedural"]
            if gen not in scene_sources.GENERATORS:
                raise w.error(f"{where}.procedural: expected one of "
                              f"{', '.join(scene_sources.GENERATORS)}, got {gen!r}")
            allowed = ("name", "procedural", "integrator") + tuple(
                scene_sources.GENERATORS[gen].PARAMS)
        _check_keys(t, allowed, where, w)
        name = _name(t, where, w, t[kind] if kind != "xml" else Path(str(t["xml"])).stem)
        where = f"scenes[{i}] ({name})"
        integ = _integrator(t["integrator"], f"{where}.integrator", w) if "integrator" in t \
            else None
        if kind == "procedural":
            gen = scene_sources.GENERATORS[t["procedural"]]
            combos = _product(t, list(gen.PARAMS), where, gen.VECTORS)
            for vid, combo in zip(_variant_ids(name, len(combos)), combos):
                try:
                    params = gen.check(combo)
                except ValueError as e:
                    raise w.error(f"{where}.{e}") from e
                out[vid] = SceneVariant(vid, name, "procedural", t["procedural"],
                                        params=params, integrator=integ)
                ids_seen.append(vid)
            continue
        if kind == "shipped":
            src = t["shipped"]
            try:
                path = scene_sources.shipped_scene(src)
            except UsageError as e:
                raise w.error(f"{where}.shipped: {e}") from e
        else:
            src = t["xml"]
            path = _path(base, src, f"{where}.xml", w)
        params = t.get("params", {})
        _check_keys(params, tuple(params), f"{where}.params", w)
        for k, v in params.items():
            if not re.match(r"^[A-Za-z_][A-Za-z0-9_]*$", k):
                raise w.error(f"{where}.params: '{k}' is not a scene parameter name")
        combos = _product(params, list(params), f"{where}.params", {})
        for vid, combo in zip(_variant_ids(name, len(combos)), combos):
            for k, v in combo.items():
                if not (_is_number(v) or isinstance(v, (str, bool))):
                    raise w.error(f"{where}.params.{k}: expected a number, string or boolean, "
                                  f"got {v!r}")
            out[vid] = SceneVariant(vid, name, "xml", src, str(path), _file_sha256(path),
                                    combo, integ, shipped=(kind == "shipped"))
            ids_seen.append(vid)
    _unique(ids_seen, "scenes", w)
    return out


def random_poses(frames: int, seed: int, translation, yaw_deg=(0.0, 360.0),
                 tilt_deg=(0.0, 0.0)) -> np.ndarray:
    """``frames`` independent random world-from-rig poses (F, 4, 4).

    From ``numpy.random.default_rng(seed)``, for each frame in turn: the
    translation, uniform in the box ``translation`` (``[[x0, x1], [y0, y1],
    [z0, z1]]``, one draw per axis); the yaw about +z, uniform in
    ``yaw_deg``; the tilt's axis, a horizontal direction of uniform azimuth
    in [0, 360); and the tilt angle about it, uniform in ``tilt_deg``.  The
    rotation is ``R_z(yaw) R_axis(tilt)`` (the rig is tilted, then turned).

    >>> P = random_poses(3, 0, [[0, 1], [0, 1], [0, 0]])
    >>> P.shape, bool(np.allclose(P[:, 2, 3], 0))
    ((3, 4, 4), True)
    >>> bool(np.allclose(random_poses(3, 0, [[0, 1], [0, 1], [0, 0]]), P))
    True
    """
    rng = np.random.default_rng(int(seed))
    box = np.asarray(translation, dtype=np.float64)
    out = np.zeros((int(frames), 4, 4))
    for k in range(int(frames)):
        t = rng.uniform(box[:, 0], box[:, 1])
        yaw = math.radians(rng.uniform(*yaw_deg))
        az = rng.uniform(0.0, 2.0 * math.pi)
        tilt = math.radians(rng.uniform(*tilt_deg))
        R = Rotation.from_rotvec([0.0, 0.0, yaw]) * Rotation.from_rotvec(
            tilt * np.array([math.cos(az), math.sin(az), 0.0]))
        out[k, :3, :3] = R.as_matrix()
        out[k, :3, 3] = t
        out[k, 3, 3] = 1.0
    return out


def _interval(v, where, w):
    if not (isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)
            and all(math.isfinite(float(x)) for x in v) and float(v[0]) <= float(v[1])):
        raise w.error(f"{where}: expected [low, high] with low <= high, got {v!r}")
    return [float(v[0]), float(v[1])]


def _trajectory(t, i, base, ds, w) -> Trajectory:
    where = f"trajectories[{i}]"
    _check_keys(t, TRAJECTORY_KEYS, where, w)
    kinds = [k for k in ("tum", "keys", "poses", "random") if k in t]
    if len(kinds) != 1:
        raise w.error(f"{where}: give exactly one of tum, keys, poses, random (got "
                      f"{', '.join(kinds) or 'none'})")
    kind = kinds[0]
    name = _name(t, where, w, kind)
    where = f"trajectories[{i}] ({name})"
    scheme = t.get("scheme")
    if scheme is not None and scheme not in SCHEMES:
        raise w.error(f"{where}.scheme: expected one of {', '.join(SCHEMES)}, got {scheme!r}")
    frames = _int(t, "frames", where, w, None, lo=1) if "frames" in t else None
    for k in ("seed", "fps"):
        if k in t and kind != "random":
            raise w.error(f"{where}.{k}: applies to random trajectories only")
    if kind == "random":
        if frames is None:
            raise w.error(f"{where}.frames: a random trajectory needs a number of frames")
        if scheme is not None:
            raise w.error(f"{where}.scheme: a random trajectory is not interpolated")
        r = t["random"]
        _check_keys(r, RANDOM_KEYS, f"{where}.random", w)
        box = r.get("translation", [[0, 0], [0, 0], [0, 0]])
        if not (isinstance(box, list) and len(box) == 3):
            raise w.error(f"{where}.random.translation: expected [[x0, x1], [y0, y1], [z0, z1]],"
                          f" got {box!r}")
        box = [_interval(b, f"{where}.random.translation[{j}]", w) for j, b in enumerate(box)]
        yaw = _interval(r.get("yaw_deg", [0, 360]), f"{where}.random.yaw_deg", w)
        tilt = _interval(r.get("tilt_deg", [0, 0]), f"{where}.random.tilt_deg", w)
        seed = _int(t, "seed", where, w, ds["seed"])
        fps = t.get("fps", 1)
        if not _is_number(fps) or not float(fps) > 0:
            raise w.error(f"{where}.fps: expected a number > 0, got {fps!r}")
        M = random_poses(frames, seed, box, yaw, tilt)
        times = np.arange(frames) / float(fps)
        rot = key_rotors(M)
        return Trajectory(name, kind, times, M, tum_lines(times, rot).splitlines())
    try:
        if kind in ("tum", "keys"):
            rotors, times, file_scheme = load_keys(_path(base, t[kind], f"{where}.{kind}", w))
        else:
            if not isinstance(t["poses"], list):
                raise ValueError("poses: expected an array of key-pose tables")
            rotors, times, file_scheme = parse_keys({"poses": t["poses"]})
    except (ValueError, UsageError) as e:
        if isinstance(e, ManifestError):
            raise
        raise w.error(f"{where}.{kind}: {e}") from e
    if kind == "tum" and frames is None:
        if scheme is not None:
            raise w.error(f"{where}.scheme: the poses of a TUM file are used as they are "
                          "unless 'frames' asks for an interpolation")
        return Trajectory(name, kind, np.asarray(times, dtype=float), pose_matrices(rotors),
                          tum_lines(times, rotors).splitlines())
    if frames is None:
        raise w.error(f"{where}.frames: key poses are interpolated at 'frames' equal steps; "
                      "give the number of frames")
    scheme = scheme or file_scheme or ("linear" if kind == "tum" else "bezier")
    try:
        interp = Interpolant(rotors, times=times, scheme=scheme)
        ft = frame_times(interp.times, frames)
        R = interp(ft)
    except ValueError as e:
        raise w.error(f"{where}: {e}") from e
    return Trajectory(name, kind, ft, pose_matrices(R), tum_lines(ft, R).splitlines(), scheme)


def _sequences(doc, ds, rigs, scenes, trajs, w) -> list[Sequence]:
    def pick(kind, value, table, where):
        if not isinstance(value, str):
            raise w.error(f"{where}.{kind}: expected a {kind} name, got {value!r}")
        ids = [k for k, v in table.items() if k == value or getattr(v, "name", None) == value]
        if not ids:
            have = sorted({getattr(v, "name", k) for k, v in table.items()})
            raise w.error(f"{where}.{kind}: no {kind} named '{value}' (have {', '.join(have)})")
        return ids

    if ds["combine"] == "product":
        if "sequences" in doc:
            raise w.error("[[sequences]]: applies to dataset.combine = \"list\" only")
        combos = itertools.product(rigs, scenes, trajs)
    else:
        combos = []
        for i, t in enumerate(_tables(doc, "sequences", w)):
            where = f"sequences[{i}]"
            _check_keys(t, SEQUENCE_KEYS, where, w)
            missing = [k for k in SEQUENCE_KEYS if k not in t]
            if missing:
                raise w.error(f"{where}: missing '{missing[0]}'")
            combos += itertools.product(pick("rig", t["rig"], rigs, where),
                                        pick("scene", t["scene"], scenes, where),
                                        pick("trajectory", t["trajectory"], trajs, where))
    out, seen = [], set()
    for r, s, tr in combos:
        sid = f"{r}__{s}__{tr}"
        if sid in seen:
            raise w.error(f"sequence '{sid}' is listed twice")
        seen.add(sid)
        out.append(Sequence(sid, r, s, tr))
    return out


# ------------------------------------------------------------------ entry points

def parse_manifest(text: str, base: str | os.PathLike = ".", source: str = "<string>") -> Plan:
    """Validate and expand a manifest's TOML text (relative paths from ``base``).

    >>> plan = parse_manifest('''
    ... [[rigs]]
    ... builder = "para"
    ... semi_latus_rectum = [0.5, 1.0]
    ... [[scenes]]
    ... procedural = "lines"
    ... seed = 1
    ... [[trajectories]]
    ... random = { translation = [[-1, 1], [-1, 1], [0, 0]] }
    ... frames = 3
    ... ''')
    >>> sorted(plan.rigs), plan.frame_count, [s.id for s in plan.sequences]
    (['para-00', 'para-01'], 6, ['para-00__lines__random', 'para-01__lines__random'])
    >>> parse_manifest('[[rigs]]\\nbuilder = "para"\\nfov = 40\\n[[scenes]]\\nshipped = "lines"\\n'
    ...                '[[trajectories]]\\nrandom = {}\\nframes = 1\\n')  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    raycga.datasets.manifest.ManifestError: manifest '<string>': rigs[0] (para): fov: the ...
    """
    w = _Where(source)
    try:
        return _parse(text, Path(base), w)
    except ManifestError as e:
        if str(e).startswith("manifest '"):
            raise
        raise w.error(str(e)) from e          # a value's error, without the file's name


def _parse(text: str, base: Path, w: _Where) -> Plan:
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise w.error(f"not valid TOML: {e}") from e
    top = ("format", "dataset", "rigs", "scenes", "trajectories", "sequences")
    _check_keys(doc, top, "the top level", w)
    fmt = doc.get("format", FORMAT)
    if fmt != FORMAT:
        raise w.error(f"format: this raycga reads manifest format {FORMAT}, got {fmt!r}")
    ds = _dataset(doc, w)
    rigs = _rigs(doc, ds, w)
    scenes = _scenes(doc, base, ds, w)
    trajs = {}
    for i, t in enumerate(_tables(doc, "trajectories", w)):
        tr = _trajectory(t, i, base, ds, w)
        if tr.id in trajs:
            raise w.error(f"two trajectories have the name '{tr.id}': give them different names")
        trajs[tr.id] = tr
    sequences = _sequences(doc, ds, rigs, scenes, trajs, w)
    return Plan(path=None, text=text, name=ds["name"], seed=ds["seed"], spp=ds["spp"],
                variant=ds["variant"], groundtruth=ds["groundtruth"],
                integrator=ds["integrator"], rigs=rigs, scenes=scenes, trajectories=trajs,
                sequences=sequences)


def load_manifest(path: str | os.PathLike) -> Plan:
    """Read, validate and expand the manifest file ``path``
    (:class:`ManifestError` naming the file, the key and the problem)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as e:
        raise ManifestError(f"manifest '{path}' not found") from e
    except IsADirectoryError as e:
        raise ManifestError(f"manifest '{path}' is a folder, not a file") from e
    except (OSError, UnicodeDecodeError) as e:
        raise ManifestError(f"manifest '{path}': cannot read it ({e})") from e
    plan = parse_manifest(text, base=path.resolve().parent, source=str(path))
    plan.path = path
    return plan

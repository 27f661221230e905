"""A calibration view set: a rig, a target at seeded poses, the exact corners
of every view and (optionally) its rendered images.

:func:`rig_sensor` builds the rig (:mod:`raycga.rendering.rigs`) by name,
:func:`make_view_set` draws the poses (:func:`raycga.calibration.poses.sample_poses`),
takes their ground truth (:func:`~raycga.calibration.poses.view_truth`) and
renders them (:func:`raycga.calibration.scene.render_views`);
:func:`raycga.calibration.files.write_view_set` writes the set, all or nothing.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..cameras import TracedRig, UnifiedCamera
from ..errors import UsageError
from ..rendering import rigs
from .poses import DISTANCE, TILT, check_range, sample_poses, view_truth
from .scene import load_rig, render_views

__all__ = ["RIG_KINDS", "CENTRAL_RIGS", "DISPLACED_OFFSET", "rig_sensor", "ViewSet",
           "make_view_set"]

#: The rigs by name: the central ones (a single viewpoint: the unified model)
#: and the non-central ones.
CENTRAL_RIGS = ("para", "hyper", "ellipsoidal")
RIG_KINDS = CENTRAL_RIGS + ("spherical", "displaced")
#: The camera's offset from the second focus of the ``displaced`` rig (a
#: hyper-catadioptric rig whose camera is off its focus), local units: that of
#: ``scenes/displaced_lines_exact.xml``.
DISPLACED_OFFSET = (0.05, -0.03, -0.1)


def rig_sensor(kind: str, *, resolution=800, spp=None, eccentricity=None,
               semi_latus_rectum=None, theta_min=None, theta_max=None, fov=None,
               camera_offset=None, camera_distance=None) -> dict:
    """The ``catadioptric`` sensor dict of a rig by name (:data:`RIG_KINDS`).

    ``para``, ``hyper``, ``ellipsoidal`` and ``spherical`` are the builders of
    :mod:`raycga.rendering.rigs` with their defaults (``semi_latus_rectum`` is
    the sphere's radius for ``spherical``); ``displaced`` is ``hyper`` with
    its camera moved by ``camera_offset`` (default :data:`DISPLACED_OFFSET`).
    ``camera_offset`` makes the hyperbolic and ellipsoidal rigs non-central
    too.  A parameter a rig does not take is an error, as is any value its
    builder refuses (:class:`~raycga.errors.UsageError` naming it).

    >>> d = rig_sensor("hyper", resolution=64, eccentricity=1.5)
    >>> d["type"], d["camera"], d["film"]["width"]
    ('catadioptric', 'perspective', 64)
    """
    if kind not in RIG_KINDS:
        raise UsageError(f"rig: expected one of {', '.join(RIG_KINDS)}, got {kind!r}")
    given = {"eccentricity": eccentricity, "semi_latus_rectum": semi_latus_rectum,
             "theta_min": theta_min, "theta_max": theta_max, "fov": fov,
             "camera_offset": camera_offset, "camera_distance": camera_distance}
    takes = {"para": {"semi_latus_rectum", "theta_min", "theta_max"},
             "hyper": {"eccentricity", "semi_latus_rectum", "theta_min", "theta_max", "fov",
                       "camera_offset"},
             "spherical": {"semi_latus_rectum", "theta_min", "theta_max", "fov",
                           "camera_distance"}}
    takes["ellipsoidal"] = takes["displaced"] = takes["hyper"]
    extra = sorted(k for k, v in given.items() if v is not None and k not in takes[kind])
    if extra:
        raise UsageError(f"rig {kind}: does not take {', '.join(extra)}")
    p = {k: v for k, v in given.items() if v is not None}
    common = {"resolution": resolution, "spp": spp}
    try:
        if kind == "para":
            return rigs.para(**common, **p)
        if kind == "spherical":
            if "semi_latus_rectum" in p:
                p["radius"] = p.pop("semi_latus_rectum")
            return rigs.spherical(**common, **p)
        if kind == "displaced":
            p.setdefault("camera_offset", DISPLACED_OFFSET)
            return rigs.hyper(**common, **p)
        return getattr(rigs, kind)(**common, **p)
    except ValueError as e:
        raise UsageError(f"rig {kind}: {e}") from e


@dataclass
class ViewSet:
    """Views of a target through a rig, with their exact ground truth.

    Attributes
    ----------
    rig : str
        The rig's name (:data:`RIG_KINDS`, or ``""`` for a sensor given as a dict).
    sensor : dict
        The rig's ``catadioptric`` sensor dict (:mod:`raycga.rendering.rigs`).
    model : UnifiedCamera or TracedRig
        What the renders show: the unified model of a central rig, else the traced rig.
    target : Checkerboard or SquareGrid
    truths : list of ViewTruth
        Per view: the pose, the corners' world points, exact pixels and visibility.
    images : list of Image, or None
        The rendered (and degraded) images, or ``None`` (ground truth only).
    settings : dict
        How the set was made (seed, distances, tilts, spp, noise, blur, ...).
    """

    rig: str
    sensor: dict
    model: UnifiedCamera | TracedRig
    target: object
    truths: list
    images: list | None = None
    settings: dict = field(default_factory=dict)

    @property
    def central(self) -> bool:
        """Whether the rig has a single viewpoint (a unified camera model)."""
        return isinstance(self.model, UnifiedCamera)

    @property
    def resolution(self) -> tuple[int, int]:
        return tuple(self.model.resolution)

    def __len__(self) -> int:
        return len(self.truths)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UsageError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def make_view_set(sensor: dict, target, views: int = 12, *, rig: str = "", seed: int = 0,
                  distance=DISTANCE, tilt=TILT, min_visible: float = 1.0,
                  render: bool = True, spp: int | None = None, noise: float = 0.0,
                  blur: float = 0.0, progress=False) -> ViewSet:
    """Draw ``views`` poses of ``target`` in front of the rig ``sensor``, take
    their exact ground truth and, with ``render``, render them (``spp``
    samples per pixel, default the sensor's sampler's) and degrade the images
    (``noise``, ``blur``: :func:`raycga.calibration.scene.degrade`; 0 by
    default).  Poses: :func:`raycga.calibration.poses.sample_poses` with
    ``seed``, ``distance`` (world units), ``tilt`` (degrees) and
    ``min_visible``.  Needs a Mitsuba variant with raycga's plugins."""
    seed = _check_seed(seed)
    distance = check_range("distance", distance, lo=0.0)
    tilt = check_range("tilt", tilt, lo=0.0, hi=85.0)
    for name, v in (("noise", noise), ("blur", blur)):
        if not (float(v) >= 0.0 and np.isfinite(float(v))):
            raise UsageError(f"{name}: expected a non-negative number, got {v!r}")
    model, traced = load_rig(sensor)
    poses = sample_poses(model, target, views, seed=seed, distance=distance, tilt=tilt,
                         min_visible=min_visible, traced=traced)
    truths = [view_truth(model, target, M) for M in poses]
    images = None
    if render:
        images = render_views(sensor, target, poses, spp=spp, seed=seed, noise=noise,
                              blur=blur, progress=progress)
    settings = {"views": int(views), "seed": seed, "distance": list(distance),
                "tilt_deg": list(tilt), "min_visible": float(min_visible),
                "rendered": bool(render), "spp": None if not render else images[0].spp,
                "noise_sigma": float(noise), "blur_sigma_px": float(blur)}
    return ViewSet(rig=rig, sensor=sensor, model=model, target=target, truths=truths,
                   images=images, settings=settings)

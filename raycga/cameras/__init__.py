"""The camera layer (numpy and scipy; imports neither Mitsuba nor Dr.Jit).

One family of central models, :class:`UnifiedCamera` (cv2.omnidir's unified
sphere model: the hyper-catadioptric and ellipsoidal rigs, and the
para-catadioptric rig as its ``xi = 1`` member), with one line-image record
(:class:`LineImage`: circles and conics) and, beside them, the traced model of
every rig, central or not (:class:`TracedRig`), with its exact forward
projection (:func:`project`: every pixel that sees a point).  :mod:`.central`
builds the models from a rig's parameters, :mod:`.opencv` gives them in
OpenCV's convention (the ``.omnidir.json`` and the FileStorage
``.opencv.yaml``) and :mod:`.kalibr` as a Kalibr camchain (the
``.kalibr.yaml``).

The camera files of a render: :func:`camera_files` (their texts, by suffix),
:func:`camera_file_paths` (where they go beside the image) and
:func:`write_camera_files` (all or nothing, or into a caller's
:class:`raycga.atomic.OutputSet`).  A render writer computes the texts before
it stages anything and adds them to its own set::

    files = camera_files(cam)                  # {".omnidir.json": text, ...}
    paths = camera_file_paths(image_path)      # {".omnidir.json": Path, ...}
    for suffix, text in files.items():
        out.add(paths[suffix], lambda tmp, text=text: Path(tmp).write_text(text))
"""
from __future__ import annotations

import json
from pathlib import Path

from ..atomic import OutputSet
from .central import camera_from_pinhole, camera_from_sensor_params, traced_rig_from_sensor_params
from .kalibr import SKEW_TOL_PX, kalibr_yaml, skew_shift
from .lineimage import LineArc, LineImage
from .opencv import opencv_project, opencv_yaml, sidecar_path, to_opencv, write_sidecar
from .projection import Projection, project
from .traced import TracedRig
from .unified import UnifiedCamera

__all__ = ["UnifiedCamera", "TracedRig", "LineImage", "LineArc", "Projection", "project",
           "camera_from_sensor_params", "camera_from_pinhole", "traced_rig_from_sensor_params",
           "to_opencv", "opencv_project", "sidecar_path", "write_sidecar", "camera_files",
           "camera_file_paths", "write_camera_files", "CAMERA_FILE_SUFFIXES"]

#: The camera files of a render, by suffix (``image.exr`` -> ``image.omnidir.json``, ...).
CAMERA_FILE_SUFFIXES = (".omnidir.json", ".opencv.yaml", ".kalibr.yaml")


def camera_file_paths(render_path) -> dict:
    """Where the camera files of a render go, by suffix (:data:`CAMERA_FILE_SUFFIXES`).

    Examples
    --------
    >>> {k: v.as_posix() for k, v in camera_file_paths("renders/hyper.exr").items()}
    ... # doctest: +NORMALIZE_WHITESPACE
    {'.omnidir.json': 'renders/hyper.omnidir.json', '.opencv.yaml': 'renders/hyper.opencv.yaml',
     '.kalibr.yaml': 'renders/hyper.kalibr.yaml'}
    """
    p = Path(render_path)
    return {suffix: p.with_name(p.stem + suffix) for suffix in CAMERA_FILE_SUFFIXES}


def camera_files(camera) -> dict:
    """The texts of ``camera``'s files, by suffix: ``{".omnidir.json": ...,
    ".opencv.yaml": ..., ".kalibr.yaml": ...}``.

    Everything is computed here (no I/O): write each text to
    ``camera_file_paths(render)[suffix]``.  A camera with a skewed ``K`` (none
    of raycga's rigs: :meth:`UnifiedCamera.from_pinhole` with a skewed
    pinhole; the float32 skew of the shape path's pinhole, about 1e-7 px, is
    left out) has no Kalibr file (Kalibr's ``omni`` model has no skew;
    :data:`.kalibr.SKEW_TOL_PX`): the dict then lacks
    ``".kalibr.yaml"``.

    Examples
    --------
    >>> files = camera_files(UnifiedCamera.para(1.0, 4.0, (100, 100)))
    >>> list(files)
    ['.omnidir.json', '.opencv.yaml', '.kalibr.yaml']
    >>> print("\\n".join(l for l in files[".kalibr.yaml"].splitlines() if not l.startswith("#")))
    cam0:
      camera_model: omni
      intrinsics: [1.0, 25.0, 25.0, 49.5, 49.5]
      distortion_model: none
      distortion_coeffs: []
      resolution: [100, 100]
    """
    side = to_opencv(camera)
    out = {".omnidir.json": json.dumps(side, indent=2) + "\n",
           ".opencv.yaml": opencv_yaml(camera, side)}
    if skew_shift(camera) <= SKEW_TOL_PX:           # else a skewed K: no Kalibr file
        out[".kalibr.yaml"] = kalibr_yaml(camera)
    return out


def write_camera_files(camera, render_path, out: OutputSet | None = None) -> list:
    """Write :func:`camera_files` of ``camera`` beside ``render_path``: all or
    nothing (:class:`~raycga.atomic.OutputSet`), or staged into the caller's
    ``out`` (committed by its owner).  Returns the paths."""
    files = camera_files(camera)
    paths = camera_file_paths(render_path)
    own = out is None
    out = OutputSet() if own else out
    try:
        for suffix, text in files.items():
            out.add(paths[suffix], lambda tmp, text=text: Path(tmp).write_text(text))
        if own:
            out.commit()
    except BaseException:
        if own:
            out.discard()
        raise
    return [paths[s] for s in files]


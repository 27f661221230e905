"""The Mitsuba side of a calibration view: the target as geometry in front of a
rig's exact sensor, rendered, and the image degraded on request.

The scene of a view is

- the rig: one ``catadioptric`` sensor (:mod:`raycga.rendering.rigs`; the
  exact path: its rays leave the mirror exactly, so the target is imaged
  exactly, with no ray-spawn offset);
- the target: two triangle meshes over the same vertices
  (:meth:`~raycga.calibration.targets.Checkerboard.mesh` at the pose,
  :func:`raycga.calibration.poses.to_world`, stored by Mitsuba in float32),
  the black cells with a
  ``diffuse`` BSDF of reflectance :data:`BLACK`, the white cells and the
  margin :data:`WHITE`;
- the light: a ``constant`` environment of radiance :data:`ENVIRONMENT`
  (also the background seen past the target);
- the integrator: ``direct`` with one BSDF sample and no emitter sample.  A
  diffuse plane under a constant environment with nothing else in the scene
  then shades without variance (a cosine-weighted direction returns exactly
  reflectance x radiance), so a pixel's only sampling noise is its area
  integral across an edge: inside a square the image is exactly 0.9 or 0.05.

Nothing but the rig's own parameters sets the image geometry: the ground
truth of :func:`raycga.calibration.poses.view_truth` holds for every render.
"""
from __future__ import annotations

import mitsuba as mi
import numpy as np
from scipy.ndimage import gaussian_filter

from ..cameras import TracedRig, traced_rig_from_sensor_params
from ..errors import RenderError, SceneError, UsageError
from ..geometry.frames import as_matrix4
from ..progress import Progress
from ..rendering import render as R
from ..rendering import scene as S
from ..rendering.render import Image
from .poses import to_world

__all__ = ["WHITE", "BLACK", "ENVIRONMENT", "target_shapes", "view_scene", "load_rig",
           "render_views", "degrade"]

#: Diffuse reflectance of the white cells (and the margin) and of the black cells.
WHITE = 0.9
BLACK = 0.05
#: Radiance of the constant environment: the light and the background.
ENVIRONMENT = 1.0

#: The ids of the two meshes (``mi.traverse`` keys ``target_black.vertex_positions``, ...).
_MESHES = ("target_black", "target_white")


def _mesh(name, V, F, reflectance):
    props = mi.Properties()
    props["bsdf"] = mi.load_dict({"type": "diffuse",
                                  "reflectance": {"type": "rgb", "value": float(reflectance)}})
    mesh = mi.Mesh(name, len(V), len(F), props=props)
    p = mi.traverse(mesh)
    p["vertex_positions"] = mi.Float(np.ascontiguousarray(V, dtype=np.float32).ravel())
    p["faces"] = mi.UInt32(np.ascontiguousarray(F, dtype=np.uint32).ravel())
    p.update()
    return mesh


def target_shapes(target, world_from_target, black=BLACK, white=WHITE) -> dict:
    """The target at a pose as two Mitsuba meshes, ``{"target_black": ...,
    "target_white": ...}`` (needs a Mitsuba variant): the black cells and the
    white ones (module notes)."""
    V, Fb, Fw = target.mesh()
    Vw = to_world(world_from_target, V)
    return {_MESHES[0]: _mesh(_MESHES[0], Vw, Fb, black),
            _MESHES[1]: _mesh(_MESHES[1], Vw, Fw, white)}


def view_scene(sensor: dict, target, world_from_target):
    """The loaded Mitsuba scene of one view (module notes): ``sensor`` (a rig
    dict of :mod:`raycga.rendering.rigs`) and the target at ``world_from_target``."""
    d = {"type": "scene", "sensor": sensor,
         "integrator": {"type": "direct", "emitter_samples": 0, "bsdf_samples": 1},
         "environment": {"type": "constant",
                         "radiance": {"type": "rgb", "value": ENVIRONMENT}}}
    d.update(target_shapes(target, world_from_target))
    try:
        return mi.load_dict(d)
    except Exception as e:       # Mitsuba reports a bad dict as a plain exception
        raise RenderError(f"cannot load the calibration scene: {str(e).strip()}") from e


def load_rig(sensor: dict):
    """``(model, traced)`` of a rig dict: ``model`` what the render shows
    (:func:`raycga.rendering.scene.rig` of the loaded sensor: the unified
    camera of a central rig, else its :class:`~raycga.cameras.TracedRig`) and
    ``traced`` the rig's camera and mirror ray traced (the ``model`` itself
    for a non-central rig), for the pose tests of
    :func:`raycga.calibration.poses.sample_poses`.  Needs a Mitsuba variant."""
    try:
        scene = mi.load_dict({"type": "scene", "sensor": sensor})
        model = S.rig(scene)
    except SceneError:
        raise
    except Exception as e:
        raise UsageError(f"cannot load the rig: {str(e).strip()}") from e
    if isinstance(model, TracedRig):
        return model, model
    params = dict(sensor)
    params["perspective"] = sensor.get("camera") == "perspective"
    params["to_world"] = as_matrix4(sensor.get("to_world"))
    return model, traced_rig_from_sensor_params(params, model.resolution)


def degrade(image: Image, noise: float = 0.0, blur: float = 0.0, rng=None) -> Image:
    """The render as a camera would record it: the colour channels blurred by
    a Gaussian of ``blur`` pixels (sigma; the optics, first) and then given
    additive Gaussian noise of ``noise`` (sigma, in the image's linear units:
    the white cells are 0.9; the sensor), from ``rng``
    (``numpy.random.Generator``).  Both 0 (the default): the image unchanged.
    The result's metadata records both (the EXR header's ``raycga.noise_sigma``
    and ``raycga.blur_sigma_px``).

    >>> im = Image(np.zeros((4, 4, 3), np.float32), ("R", "G", "B"), "RGB", 3, 1, 1)
    >>> out = degrade(im, noise=0.1, rng=np.random.default_rng(0))
    >>> out.pixels.shape, bool(out.pixels.std() > 0.05), out.metadata["noise_sigma"]
    ((4, 4, 3), True, 0.1)
    """
    noise, blur = float(noise), float(blur)
    if not (noise >= 0.0 and np.isfinite(noise)):
        raise UsageError(f"noise: expected a non-negative sigma, got {noise!r}")
    if not (blur >= 0.0 and np.isfinite(blur)):
        raise UsageError(f"blur: expected a non-negative sigma in pixels, got {blur!r}")
    if noise == 0.0 and blur == 0.0:
        return image
    px = np.array(image.pixels, dtype=np.float64)
    n = image.radiance.shape[-1]
    colour = px[..., :n]
    if blur > 0.0:
        colour = gaussian_filter(colour, sigma=(blur, blur, 0.0), mode="nearest")
    if noise > 0.0:
        if rng is None:
            raise UsageError("noise: give the random generator (rng) that draws it")
        colour = colour + rng.normal(0.0, noise, colour.shape)
    px[..., :n] = colour
    meta = dict(image.metadata)
    meta.update({"noise_sigma": noise, "blur_sigma_px": blur})
    return Image(px.astype(np.float32), image.channels, image.pixel_format, image.base_channels,
                 image.spp, image.passes, meta)


def render_views(sensor: dict, target, poses, *, spp=None, seed=0, noise=0.0, blur=0.0,
                 progress=False) -> list:
    """Render ``target`` at each of ``poses`` through the rig ``sensor``, and
    :func:`degrade` each image (noise from ``numpy.random.default_rng([seed,
    view])``).  One scene is loaded and its meshes' vertices moved per view;
    view ``k`` is rendered with seed ``(seed * 4096 + k) mod 65536``
    (:func:`~raycga.rendering.render.render_image`'s, whose passes take
    ``seed * 65536 + pass``: a 32-bit Mitsuba seed).
    Returns the :class:`~raycga.rendering.render.Image` of each view."""
    if not poses:
        return []
    prog = progress if isinstance(progress, Progress) else Progress(bool(progress))
    scene = view_scene(sensor, target, poses[0])
    params = mi.traverse(scene)
    V = target.mesh()[0]
    out = []
    for k, M in enumerate(poses):
        if k:
            Vw = mi.Float(to_world(M, V).astype(np.float32).ravel())
            for name in _MESHES:
                params[f"{name}.vertex_positions"] = Vw
            params.update()
        prog.stage(f"view {k + 1}/{len(poses)}")
        img = R.render_image(scene, spp=spp, seed=(int(seed) * 4096 + k) % 65536,
                             progress=prog)
        out.append(degrade(img, noise, blur, np.random.default_rng([int(seed), k])))
    return out

"""Validation of a scene: render it (or read its image), read its camera and
lines back from the loaded scene, validate every line.  Needs Mitsuba."""
from __future__ import annotations

from ..errors import SceneError, UsageError
from ..rendering import outputs, render as R
from ..rendering import scene as S
from .pipeline import validate_line_images
from .records import Tolerances
from .report import format_table, results_to_dict

__all__ = ["validate_scene", "ValidationRun"]


class ValidationRun:
    """The per-line results of one validation, with the tolerances and line names."""

    def __init__(self, results, tolerances, names):
        self.results, self.tolerances, self.names = results, tolerances, names

    @property
    def passed(self) -> bool:
        """No line failed and at least one was judged."""
        return (any(r.status == "pass" for r in self.results)
                and all(r.status != "fail" for r in self.results))

    def table(self, title: str = "") -> str:
        t = self.tolerances
        head = (f"{title}\ntolerances: centre {t.centre_px:g} px, radius {t.radius_px:g} px, "
                f"mean signed distance {t.mean_signed_px:g} px")
        if any(r.model != "para" for r in self.results):
            head += f", conic shape {t.shape_px:g} px"
        head += f"; each within tolerance + {t.se_factor:g} standard errors"
        return head + "\n" + format_table(self.results, names=self.names)

    def to_dict(self, **extra) -> dict:
        d = results_to_dict(self.results, self.tolerances, names=self.names)
        d["passed"] = self.passed
        d.update(extra)
        return d


def validate_scene(scene_path, *, exr=None, spp=None, resolution=None, variant="llvm_ad_rgb",
                   params=None, tolerances=None, max_radius=None, save=None, progress=True,
                   max_se_fraction=None, out=None, sensor_index: int = 0) -> ValidationRun:
    """Render (or read) a catadioptric scene and validate its line images (a
    central rig's against its analytic line images, a non-central one's
    against the curves of its lines' projected points).

    Returns a :class:`ValidationRun` (per-line results of
    :func:`~raycga.validation.pipeline.validate_line_images`).  Raises
    :class:`~raycga.errors.UsageError` (or its :class:`~raycga.errors.SceneError`)
    for a scene that is not a catadioptric rig of emissive lines or an image that
    does not fit it.  ``save`` (an .exr path) also writes the render, all or
    nothing (:func:`~raycga.rendering.outputs.write_render`); into the
    :class:`~raycga.atomic.OutputSet` ``out`` if given (its owner commits it).
    """
    R.set_variant(variant)
    scene = R.load_scene(scene_path, resolution, sensor_index=sensor_index, **(params or {}))
    try:
        cam = S.rig(scene, sensor_index)
    except SceneError as e:
        raise SceneError(f"{scene_path}: {e}") from e
    lines = S.lines(scene)
    if not lines:
        raise UsageError(f"{scene_path}: no emissive cylinders (lines) in the scene")
    if exr is not None:
        img = outputs.read_exr(exr)
        if img.shape[1] != cam.resolution[0] or img.shape[0] != cam.resolution[1]:
            raise UsageError(f"image '{exr}' is {img.shape[1]}x{img.shape[0]} but the scene's "
                             f"film is {cam.resolution[0]}x{cam.resolution[1]}")
    else:
        img = R.render_image(scene, spp=spp, progress=progress, sensor_index=sensor_index)
        if save:
            outputs.write_render(scene, img, save, camera=cam, out=out,   # EXR, PNG, camera model
                                 sensor_index=sensor_index)
    tol = Tolerances(**(tolerances or {}))
    pixels = img.radiance if isinstance(img, R.Image) else img     # colour only: no AOVs, no alpha
    results = validate_line_images(pixels, cam, [(l.p0, l.p1, l.radius) for l in lines],
                                   max_radius_px=max_radius, tolerances=tol,
                                   max_se_fraction=max_se_fraction)
    return ValidationRun(results=results, tolerances=tol, names=[l.name for l in lines])

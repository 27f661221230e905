"""Rendering Mitsuba scenes with raycga's plugins: variants, scenes, passes.

Renders in passes (each with its own seed) so that progress can be shown and
memory stays bounded.  The output files are :mod:`raycga.rendering.outputs`'.
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import PLUGINS, llvm_status, plugin_dir
from ..atomic import checkpoint
from ..errors import Interrupted, RenderError, UsageError
from ..progress import Progress
from ..resources import check_memory

__all__ = ["DEFAULT_VARIANT", "MAX_SIDE", "set_variant", "set_thread_count",
           "parse_resolution", "load_scene",
           "render", "render_image", "pass_seed", "Image", "plan_passes", "estimate_render_memory"]

DEFAULT_VARIANT = "llvm_ad_rgb"

#: The largest film side :func:`parse_resolution` takes; the pixel count is
#: checked against Dr.Jit's array size and the machine's memory when rendering.
MAX_SIDE = 65536

#: Dr.Jit indexes arrays with 32-bit integers: no array (the film's block, the
#: image tensor, one pass's wavefront of samples) may hold 2**32 entries.
DRJIT_MAX_ARRAY = 2 ** 32 - 1


def set_variant(variant: str) -> None:
    """Select a Mitsuba variant, with a clear error for unusable ones."""
    if variant not in mi.variants():
        raise RenderError(f"unknown Mitsuba variant '{variant}'; available: "
                          f"{', '.join(mi.variants())}")
    if variant.startswith("llvm_") and llvm_status().path is None:
        raise RenderError(f"variant '{variant}' needs Dr.Jit's LLVM backend: "
                          f"{llvm_status().reason}; or choose a scalar_* variant")
    if variant.startswith("cuda_"):
        raise RenderError(f"variant '{variant}': raycga's shapes are CPU-only in Mitsuba 3.9.1 "
                          "(an out-of-tree shape has no OptiX program); use llvm_* or scalar_*")
    mi.set_variant(variant)


_render_threads: list[int] = []         # set_thread_count's choice (empty: Dr.Jit's default)


def set_thread_count(n: int | None) -> None:
    """Render with ``n`` threads (the ``mitsuba`` program's ``-t``; ``None``:
    all cores): the size of Dr.Jit's thread pool, which Mitsuba's scalar and
    LLVM variants render with, while :func:`render_image` renders.  (Only
    then: Mitsuba 3.9.1's OpenEXR writer deadlocks in a pool of one thread.)"""
    if n is not None and int(n) <= 0:
        raise UsageError(f"the number of threads must be positive (got {n})")
    _render_threads[:] = [] if n is None else [int(n)]


@contextlib.contextmanager
def _rendering_threads():
    if not _render_threads:
        yield
        return
    old = dr.thread_count()
    dr.set_thread_count(_render_threads[0])
    try:
        yield
    finally:
        dr.set_thread_count(old)


def parse_resolution(text: str) -> tuple[int, int]:
    """'WxH' -> (W, H), both positive."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError as e:
        raise UsageError(f"resolution must be WxH with positive integers (got '{text}')") from e
    if w <= 0 or h <= 0 or w > MAX_SIDE or h > MAX_SIDE:
        raise UsageError(f"resolution must be WxH with 1 <= W, H <= {MAX_SIDE} (got '{text}')")
    return w, h


def load_scene(path: str | os.PathLike, resolution: tuple[int, int] | None = None,
               sensor_index: int = 0, **params):
    """Load a Mitsuba XML scene (raycga's plugins available); ``resolution``
    resizes the film of sensor ``sensor_index``.  Scene parameters (``$name``)
    go in ``params`` (Mitsuba rejects parameters that the scene does not use)."""
    path = Path(path)
    if path.is_dir():
        raise RenderError(f"scene '{path}' is a folder, not a scene file")
    if not path.is_file():
        raise RenderError(f"scene file '{path}' not found")
    try:
        scene = mi.load_file(str(path), **{k: str(v) for k, v in params.items()})
    except Exception as e:  # Mitsuba raises RuntimeError/ValueError with its parser message
        msg = str(e).strip()
        if any(f'"{n}"' in msg and "not found" in msg.lower() for n in PLUGINS):
            try:
                plugin_dir()
            except FileNotFoundError as why:      # raycga's plugins are not where they should be
                msg += f" ({why})"
        raise RenderError(f"cannot load scene '{path}': {msg}") from e
    if not scene.sensors():
        raise RenderError(f"scene '{path}' has no sensor")
    _sensor(scene, sensor_index)
    if resolution is not None:
        p = mi.traverse(scene.sensors()[sensor_index])
        p["film.size"] = list(resolution)
        p["film.crop_size"] = list(resolution)
        p["film.crop_offset"] = [0, 0]
        p.update()
    return scene


@dataclass
class Image:
    """A render: the film's channels averaged over the passes.

    ``pixels`` is float32 (H, W, C), linear, in the channels of the film's
    developed bitmap (``channels``, as the ``mitsuba`` program writes them:
    ``R, G, B`` for an RGB film, ``R, G, B, A`` for ``pixel_format="rgba"``,
    the colour then the AOVs' own names for the ``aov`` integrator);
    ``pixel_format`` is the bitmap's (``mi.Bitmap.PixelFormat`` name) and the
    first ``base_channels`` channels are the colour image.  ``spp`` is the
    number of samples per pixel actually rendered, in ``passes`` passes.
    """

    pixels: np.ndarray
    channels: tuple[str, ...]
    pixel_format: str
    base_channels: int
    spp: int
    passes: int
    metadata: dict = field(default_factory=dict)

    @property
    def colour(self) -> np.ndarray:
        """The colour channels (H, W, base_channels)."""
        return self.pixels[..., : self.base_channels]

    @property
    def radiance(self) -> np.ndarray:
        """The colour channels without alpha (H, W, 3 or 1): what the
        validator and other measurements read."""
        fmt = self.colour_format
        return self.colour[..., :-1] if fmt in ("RGBA", "YA", "XYZA") else self.colour

    @property
    def colour_format(self) -> str:
        """The pixel format of :attr:`colour` (``RGB``, ``RGBA``, ``Y``, ``YA``, ``XYZ``, ...)."""
        names = "".join(self.channels[: self.base_channels])
        return {"RGB": "RGB", "RGBA": "RGBA", "Y": "Y", "YA": "YA", "XYZ": "XYZ",
                "XYZA": "XYZA"}.get(names, "MultiChannel")


def _chain(e: BaseException):
    seen = set()
    while e is not None and id(e) not in seen:
        seen.add(id(e))
        yield e
        e = e.__cause__ or e.__context__


def _reraise_interruption(e: BaseException) -> None:
    """An interruption (SIGINT, SIGTERM) that Dr.Jit wrapped in its own error
    (``drjit.custom(...): error while performing ...``) is raised as itself."""
    for c in _chain(e):
        if isinstance(c, (KeyboardInterrupt, Interrupted)):
            raise c from None


def _reason(e: BaseException) -> str:
    """The message of a Mitsuba / Dr.Jit error with the causes it points to
    ("(see above)") appended: ``Tensor(): invalid size`` rather than nothing."""
    parts = []
    for c in _chain(e):
        msg = str(c).strip().replace(" (see above).", "").replace(" (see above)", "")
        if msg and msg not in parts:
            parts.append(msg)
    return ": ".join(parts) or type(e).__name__


@contextlib.contextmanager
def _quiet_mitsuba():
    """Mitsuba's warnings held back (probing a sampler's sample counts warns)."""
    logger = mi.logger()
    level = logger.log_level()
    logger.set_log_level(mi.LogLevel.Error)
    try:
        yield
    finally:
        logger.set_log_level(level)


def _sample_count_rule(sampler):
    """``n -> the sample count the sampler takes for n`` (a stratified sampler
    rounds up to a square, a multijitter one to a product of two near factors,
    ...), memoised."""
    memo = {}

    def rule(n: int) -> int:
        if n not in memo:
            s = sampler.clone()
            with _quiet_mitsuba():
                s.set_sample_count(int(n))
            memo[n] = int(s.sample_count())
        return memo[n]
    return rule


def plan_passes(total: int, passes: int, rule=lambda n: n, min_passes: int = 1) -> list[int]:
    """Sample counts of the passes of a render of ``total`` samples per pixel.

    ``passes`` is the number wanted; at least ``min_passes``.  Each pass's
    count is one that the sampler takes as it is (``rule(n) == n``), so that
    it renders what it is asked.  When ``total`` cannot be split so (a
    stratified sampler and a total that is no sum of equal squares), the
    plan is the smallest total above it that can, which the caller reports.

    Examples
    --------
    >>> plan_passes(100, 6)                       # an independent sampler: as equal as possible
    [17, 17, 17, 17, 16, 16]
    >>> square = lambda n: (math.isqrt(n - 1) + 1) ** 2     # a stratified sampler's rule
    >>> plan_passes(100, 6, square)               # stratified: 100 = 4 x 5^2
    [25, 25, 25, 25]
    >>> plan_passes(7, 1, square)                 # 7 = 7 x 1^2
    [1, 1, 1, 1, 1, 1, 1]
    >>> plan_passes(200, 1, square, min_passes=1)  # 200 = 2 x 10^2
    [100, 100]
    """
    total = int(total)
    p = max(int(min_passes), min(max(1, int(passes)), total))
    base, extra = divmod(total, p)
    counts = [base + (1 if i < extra else 0) for i in range(p)]
    if all(rule(c) == c for c in set(counts)):
        return counts
    passes = p
    best = None
    for p in range(max(1, int(min_passes)), max(int(min_passes), 4 * passes, 64) + 1):
        c = rule(math.ceil(total / p))
        key = (p * c - total, abs(math.log(p / passes)))
        if best is None or key < best[0]:
            best = (key, [c] * p)
        if key[0] == 0 and p >= passes:
            break
    return best[1]


def _sensor(scene, sensor_index: int):
    sensors = scene.sensors()
    if not 0 <= int(sensor_index) < len(sensors):
        raise UsageError(f"sensor index {sensor_index}: the scene has {len(sensors)} sensor(s) "
                         f"(0 to {len(sensors) - 1})")
    return sensors[int(sensor_index)]


def _film_channels(scene, sensor) -> int:
    """A count of the film's channels before rendering (colour and AOVs)."""
    film = sensor.film()
    aovs = scene.integrator().aov_names() if scene.integrator() is not None else []
    return int(film.base_channels_count()) + len(aovs) + (4 if aovs else 0)


def estimate_render_memory(width: int, height: int, channels: int) -> int:
    """Bytes a render of a W x H film of ``channels`` channels needs, about:
    Mitsuba's film block, developed tensor and bitmap (float32, ``channels + 2``
    values a pixel each, plus ~48 B of its own) and this module's float64
    accumulators.  Measured peaks (llvm_ad_rgb, RGB, 1024^2 to 4096^2): 100
    to 120 B a pixel; this estimate gives 148."""
    return int(width) * int(height) * (28 * int(channels) + 64)


def _check_size(scene, sensor, total_spp: int) -> tuple[int, int, int]:
    """Refuse a film Dr.Jit cannot hold or the machine cannot afford; returns
    ``(W, H, min_passes)``, the passes that keep each wavefront under Dr.Jit's
    array size."""
    film = sensor.film()
    W, H = (int(v) for v in film.crop_size())
    C = _film_channels(scene, sensor)
    if W * H * (C + 2) > DRJIT_MAX_ARRAY:
        raise RenderError(f"a {W}x{H} film ({W * H / 1e6:.1f} Mpixel x {C + 2} values) is more "
                          f"than the {DRJIT_MAX_ARRAY + 1:.3g} values Dr.Jit can hold in one "
                          "array; lower the resolution")
    check_memory(estimate_render_memory(W, H, C), f"a {W}x{H} render ({W * H / 1e6:.1f} Mpixel, "
                 f"{C} channels)", "lower the resolution")
    wavefront = max(1, DRJIT_MAX_ARRAY // 2 // (W * H))
    return W, H, math.ceil(total_spp / wavefront)


def pass_seed(seed: int, i: int) -> int:
    """The Mitsuba seed (32 bits) of pass ``i`` of a render seeded ``seed``
    (0 <= seed < 2**32, 0 <= i < 2**16): ``seed * 65536 + i`` for seeds below
    2**16, and in general the low 16 bits of ``seed`` above ``i`` XOR its
    high 16 bits.  Distinct seeds give distinct seeds of pass 0 (and of any
    one pass), and one seed's passes are distinct.

    >>> pass_seed(3, 1) == 3 * 65536 + 1
    True
    >>> len({pass_seed(s, 0) for s in (5, 5 + 2**16, 5 + 2**17)})
    3
    """
    seed, i = int(seed), int(i)
    if not 0 <= seed < 2 ** 32:
        raise RenderError(f"seed must be in [0, 2**32) (got {seed})")
    if not 0 <= i < 2 ** 16:
        raise RenderError(f"a render has at most 65536 passes (pass {i})")
    return ((seed & 0xFFFF) << 16) | ((i ^ (seed >> 16)) & 0xFFFF)


def render(scene, spp: int | None = None, passes: int | None = None, seed: int = 0,
           progress: bool | Progress = True, sensor_index: int = 0) -> np.ndarray:
    """Render one of the scene's sensors (the first by default); returns the
    image as float32 (H, W, C) (:attr:`Image.pixels` of :func:`render_image`)."""
    return render_image(scene, spp=spp, passes=passes, seed=seed, progress=progress,
                        sensor_index=sensor_index).pixels


def render_image(scene, spp: int | None = None, passes: int | None = None, seed: int = 0,
                 progress: bool | Progress = True, sensor_index: int = 0) -> Image:
    """Render sensor ``sensor_index`` of the scene in passes; returns an :class:`Image`.

    ``spp`` overrides the sampler's sample count; the samples are split into
    ``passes`` renders with different seeds (:func:`pass_seed`; default: one per 16 samples, at
    most 16) and averaged, each pass a count the sampler takes as it is
    (:func:`plan_passes`).  If the sampler cannot render ``spp`` exactly (a
    stratified sampler renders squares), one notice says the count rendered,
    which the progress and :attr:`Image.spp` report.  The film's size is
    checked first against Dr.Jit's array size and the machine's memory
    (:class:`~raycga.errors.RenderError`, :class:`~raycga.errors.UsageError`).
    """
    if scene.integrator() is None:
        raise RenderError("the scene has no integrator (add e.g. <integrator type=\"path\"/>)")
    sensor = _sensor(scene, sensor_index)
    sampler = sensor.sampler()
    total = int(spp) if spp is not None else int(sampler.sample_count())
    if total <= 0:
        raise RenderError(f"spp must be a positive integer (got {total})")
    W, H, min_passes = _check_size(scene, sensor, total)
    if passes is None:
        passes = max(1, min(16, total // 16))
    counts = plan_passes(total, passes, _sample_count_rule(sampler), min_passes)
    pass_seed(seed, len(counts) - 1)            # the seed and the passes in range
    done_total = sum(counts)
    if done_total != total:
        sys.stderr.write(f"note: the '{sampler.class_name()}' sampler cannot render {total} spp "
                         f"in passes; rendering {done_total} spp ({len(counts)} x {counts[0]})\n")
    acc = None
    bmp = None
    prog = progress if isinstance(progress, Progress) else Progress(bool(progress))
    with prog.count(done_total, "spp", "rendering") as bar, _rendering_threads():
        for i, n in enumerate(counts):
            checkpoint()
            try:
                mi.render(scene, sensor=int(sensor_index), spp=n, seed=pass_seed(seed, i))
                bmp = sensor.film().bitmap()
                img = np.array(bmp, dtype=np.float64)
            except Exception as e:      # Mitsuba reports render errors as plain exceptions
                _reraise_interruption(e)
                raise RenderError(f"rendering failed: {_reason(e)}") from e
            if img.ndim == 2:
                img = img[..., None]
            acc = img * n if acc is None else acc + img * n
            del img
            bar.update(n)
    acc /= done_total
    out = acc.astype(np.float32)
    del acc
    base = int(sensor.film().base_channels_count())
    if not np.all(np.isfinite(out[..., :base])):
        raise RenderError("the render has non-finite pixels")
    struct = bmp.struct_()
    names = tuple(struct[k].name for k in range(bmp.channel_count()))
    return Image(pixels=out, channels=names, pixel_format=bmp.pixel_format().name,
                 base_channels=base, spp=done_total,
                 passes=len(counts))

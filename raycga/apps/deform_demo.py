"""``raycga deform``: the mesh-deformation demos of §3.5 rendered with Mitsuba.

The cube of Fig. 3 and a 36,000-vertex trefoil tube (the stand-in for Fig. 4's
bunny) in the same box, deformed by the same key rotors
(:func:`raycga.animation.deform.demo_key_rotors`) at ``lam = 0, 1/2, 1``.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import mitsuba as mi
import numpy as np

from ..animation.deform import (RotorDeformer, cube_mesh, demo_key_rotors, torus_knot_mesh,
                                trilinear_weights, vertex_normals)
from ..atomic import OutputSet
from ..rendering.outputs import png_bitmap
from ..rendering.render import render, set_variant

__all__ = ["render_mesh", "render_demo"]


def _write_ply(path, V, F, N):
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(V)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    vert = np.concatenate([V, N], axis=1).astype("<f4")
    face = np.empty(len(F), dtype=[("n", "u1"), ("i", "<i4", 3)])
    face["n"], face["i"] = 3, F
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(vert.tobytes())
        fh.write(face.tobytes())


def render_mesh(V, F, resolution=(480, 400), spp=32, colour=(0.8, 0.45, 0.2), seed=0):
    """Render a triangle mesh with Mitsuba (current variant); float image (H, W, 3)."""
    W, H = resolution
    with tempfile.TemporaryDirectory(prefix="raycga-mesh-") as tmp:
        ply = Path(tmp) / "mesh.ply"
        _write_ply(ply, V, F, vertex_normals(V, F))
        scene = mi.load_dict({
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 4},
            "sensor": {
                "type": "perspective", "fov": 34.0,
                "to_world": mi.ScalarTransform4f().look_at(origin=[5.2, -6.4, 4.2],
                                                           target=[0.0, 0.0, 0.1],
                                                           up=[0.0, 0.0, 1.0]),
                "film": {"type": "hdrfilm", "width": W, "height": H,
                         "rfilter": {"type": "gaussian"}},
                "sampler": {"type": "independent", "sample_count": spp},
            },
            "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 0.35}},
            "sun": {"type": "directional", "direction": [-0.45, 0.65, -0.9],
                    "irradiance": {"type": "rgb", "value": 2.2}},
            "mesh": {"type": "ply", "filename": str(ply), "face_normals": False,
                     "bsdf": {"type": "diffuse",
                              "reflectance": {"type": "rgb", "value": list(colour)}}},
            "floor": {"type": "rectangle",
                      "to_world": mi.ScalarTransform4f().translate([0, 0, -1.3]).scale(60.0),
                      "bsdf": {"type": "diffuse",
                               "reflectance": {"type": "rgb", "value": 0.6}}},
        })
        return render(scene, spp=spp, seed=seed, progress=False)


def render_demo(out="renders", spp: int = 32, resolution=(480, 400), variant="llvm_ad_rgb",
                lams=(0.0, 0.5, 1.0), progress: bool = True):
    """Render the §3.5 demos: the cube of Fig. 3 and a 36,000-vertex trefoil
    tube in the same box deformed by the same key rotors (Fig. 4), each at
    ``lam = 0, 0.5, 1`` side by side.  Writes ``deform_cube.png`` and
    ``deform_knot.png`` under ``out``; returns their paths."""
    set_variant(variant)
    keys = demo_key_rotors()
    paths = []
    with OutputSet() as files:          # both pictures or neither
        for name, (V, F), colour in (("cube", cube_mesh(24), (0.8, 0.45, 0.2)),
                                     ("knot", torus_knot_mesh(), (0.25, 0.5, 0.8))):
            W = trilinear_weights(V, [-1.0] * 3, [1.0] * 3)
            d = RotorDeformer(V, W)
            panels = []
            try:
                for lam in lams:
                    Vd = d(keys, lam)
                    panels.append(render_mesh(Vd, F, resolution, spp, colour))
                    if progress:
                        print(f"  deform {name}: lam = {lam:g} ({len(V)} vertices, "
                              f"{len(F)} faces)")
            finally:
                d.close()
            png = png_bitmap(np.concatenate(panels, axis=1))
            path = files.add(Path(out) / f"deform_{name}.png", lambda tmp: png.write(tmp))
            paths.append(path)
    return paths

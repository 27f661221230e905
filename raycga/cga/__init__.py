"""Conformal geometric algebra core of raycga (pure Python + numpy).

Implements §1-§5 of Wareham, Cameron & Lasenby, "Applications of Conformal
Geometric Algebra in Computer Vision and Graphics":

* :mod:`~raycga.cga.algebra` - G(p, q) with tables generated from the
  signature; batched :class:`Multivector` (shape ``(..., 2**n)``),
* :mod:`~raycga.cga.conformal` - G(4,1), ``up``/``down`` (eqs. 5, 6),
  ``n``, ``nbar``, ``einf``, ``eo``, Table 1 objects, the meet,
* :mod:`~raycga.cga.rotors` - rotation, translation, dilation, inversion,
  ``rotor_exp``/``rotor_log`` (§2.1, Theorem 1, §3.4), screw parameters,
  the 5x5 matrix of a versor and the affine map of one that fixes infinity,
* :mod:`~raycga.cga.conic` - the conic transform (§4, §4.1), ray-conic
  intersection and reflection (§4.2, §4.3), all in the paper's frame (mirror
  axis ``e1``); :func:`intersect_conic` in raycga's local frame (axis ``+z``),
  converting with ``PAPER_FROM_LOCAL`` (paper ``(e1, e2, e3)`` = local
  ``(z, x, y)``; :func:`paper_from_local`, :func:`local_from_paper`),
* :mod:`~raycga.cga.lineimage` - para-catadioptric line images (§5).

Importing builds no tables and compiles nothing; only numpy is needed.

Examples
--------
>>> import numpy as np
>>> from raycga import cga
>>> R = cga.rotor_exp(cga.bivector(s=[0, 0, 0.3], t=[1.0, 0, 0]))
>>> bool(np.allclose(cga.rotor_exp(cga.rotor_log(R)).data, R.data))
True
"""

from .algebra import Algebra, Multivector
from .conformal import (G41, e1, e2, e3, e, ebar, n, nbar, einf, eo, I, I3, N,
                        up, down, normalise_point, spatial, line, circle, plane, sphere,
                        meet, point_pair_points, line_direction, plane_normal)
from .rotors import (rotation, translation, dilation, inversion, invert, rotor_exp,
                     rotor_log, screw_parameters, Screw, versor_matrix, apply_to_points,
                     similarity_map, similarity_product, rotor_to_quaternion,
                     quaternion_to_rotor, rotor_from_matrix,
                     bivector, bivector_parts, sinc, sinhc)
from .conic import (PAPER_FROM_LOCAL, paper_from_local, local_from_paper,
                    conic_matrix, outermorphism_matrix, conic_transform,
                    conic_transform_inverse, conic_point, conic_point_inverse,
                    unit_sphere, ray_line, ConicHits, conic_ray_hits, intersect_conic)
from .lineimage import (line_from_plucker, image_ray, reflected_image_ray, LineImage,
                        para_line_image_cga, para_line_image_eq16, line_image_condition)

__all__ = [
    "Algebra", "Multivector",
    "G41", "e1", "e2", "e3", "e", "ebar", "n", "nbar", "einf", "eo", "I", "I3", "N",
    "up", "down", "normalise_point", "spatial", "line", "circle", "plane", "sphere",
    "meet", "point_pair_points", "line_direction", "plane_normal",
    "rotation", "translation", "dilation", "inversion", "invert", "rotor_exp",
    "rotor_log", "screw_parameters", "Screw", "versor_matrix", "apply_to_points",
    "similarity_map", "similarity_product", "rotor_to_quaternion", "quaternion_to_rotor",
    "rotor_from_matrix",
    "bivector", "bivector_parts", "sinc", "sinhc",
    "PAPER_FROM_LOCAL", "paper_from_local", "local_from_paper",
    "conic_matrix", "outermorphism_matrix", "conic_transform", "conic_transform_inverse",
    "conic_point", "conic_point_inverse", "unit_sphere", "ray_line", "ConicHits",
    "conic_ray_hits", "intersect_conic",
    "line_from_plucker", "image_ray", "reflected_image_ray", "LineImage",
    "para_line_image_cga", "para_line_image_eq16", "line_image_condition",
]

"""The geometry layer (numpy only): the conic mirror, frames and transforms,
conics of the image plane.  Imports neither Mitsuba nor Dr.Jit."""
from .frames import (MirrorFrame, as_matrix4, check_similarity, clean_similarity, f32_decimal,
                     local_from, similarity_scale, transform_directions, transform_points)
from .imageconics import (conic_curvature_radius, conic_eval, conic_foot, conic_mat, conic_type,
                          conic_vec)
from .mirror import (ConicMirror, conic_normal, polar_radius, reflect, second_focus,
                     semi_latus_rectum_from_foci, solve_mirror, sphere_to_conic)

__all__ = ["ConicMirror", "solve_mirror", "second_focus", "semi_latus_rectum_from_foci", "polar_radius", "sphere_to_conic",
           "conic_normal", "reflect", "MirrorFrame", "as_matrix4", "check_similarity",
           "clean_similarity", "f32_decimal", "local_from", "similarity_scale",
           "transform_points", "transform_directions", "conic_type", "conic_eval", "conic_foot",
           "conic_curvature_radius", "conic_vec", "conic_mat"]

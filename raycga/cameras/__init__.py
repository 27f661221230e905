"""The camera layer (numpy and scipy; imports neither Mitsuba nor Dr.Jit).

One family of central models, :class:`UnifiedCamera` (cv2.omnidir's unified
sphere model: the hyper-catadioptric and ellipsoidal rigs, and the
para-catadioptric rig as its ``xi = 1`` member), with one line-image record
(:class:`LineImage`: circles and conics) and, beside them, the traced model of
every rig, central or not (:class:`TracedRig`), with its exact forward
projection (:func:`project`: every pixel that sees a point).  :mod:`.central`
builds the models from a rig's parameters, :mod:`.opencv` writes them in
OpenCV's convention.
"""
from .central import camera_from_pinhole, camera_from_sensor_params, traced_rig_from_sensor_params
from .lineimage import LineArc, LineImage
from .opencv import opencv_project, sidecar_path, to_opencv, write_sidecar
from .projection import Projection, project
from .traced import TracedRig
from .unified import UnifiedCamera

__all__ = ["UnifiedCamera", "TracedRig", "LineImage", "LineArc", "Projection", "project",
           "camera_from_sensor_params", "camera_from_pinhole", "traced_rig_from_sensor_params",
           "to_opencv", "opencv_project", "sidecar_path", "write_sidecar"]

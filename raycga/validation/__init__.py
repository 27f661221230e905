"""Validation: the line-image validator and the independent references.

- :mod:`.pipeline` (``validate_line_images``): the stages, from the image and
  a central camera model to a :class:`~.records.LineResult` per line;
  :mod:`.arcs`, :mod:`.fits`, :mod:`.verdicts`, :mod:`.records`,
  :mod:`.report` are its parts; numpy, scipy and scikit-image only.
- :mod:`.reference`: an independent float64 renderer of line scenes;
  :mod:`.study`: the validator's bias study on exact synthetic images.
- :mod:`.run` (``validate_scene``): a Mitsuba scene rendered and validated
  (imports the Mitsuba layer).
"""
from .pipeline import Options, validate_line_images
from .records import CircleFit, ConicFit, LineResult, Tolerances
from .report import format_table, results_to_dict, results_to_json

__all__ = ["validate_line_images", "Options", "Tolerances", "LineResult", "CircleFit",
           "ConicFit", "format_table", "results_to_dict", "results_to_json"]

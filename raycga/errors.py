"""The errors raycga raises on purpose, and the exit statuses of its command line.

=====================  ======  ==============================================
exception              exit    meaning
=====================  ======  ==============================================
(none)                 0       success
(a failed validation)  1       the images were made, but a line is off by
                               more than its tolerance (or none could be
                               judged): :data:`EXIT_FAILED`
:class:`UsageError`    2       bad input: a missing file, a malformed scene,
                               an out-of-range parameter, a scene that is not
                               the kind of rig the command needs; one line
                               that names the problem (:data:`EXIT_BAD_INPUT`)
:class:`SceneError`    2       a :class:`UsageError`: the scene is not a rig
                               raycga can model
:class:`RenderError`   2       Mitsuba could not load or render the scene
``OSError``            2       the file system refused (a path, a permission)
anything else          3       an internal error (a bug in raycga): the CLI
                               prints the traceback (:data:`EXIT_INTERNAL`)
=====================  ======  ==============================================

``UsageError`` is a ``ValueError`` and ``RenderError`` a ``RuntimeError``, so
library callers may catch them by the built-in kinds too.  Every error raised
while handling another keeps it as its cause (``raise ... from err``).
"""
from __future__ import annotations

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERNAL",
           "RaycgaError", "UsageError", "SceneError", "NonCentralError", "RenderError"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3


class RaycgaError(Exception):
    """Base of the errors raycga raises on purpose (never for a bug)."""

    exit_status = EXIT_BAD_INPUT


class UsageError(RaycgaError, ValueError):
    """Bad input (a file, a parameter, a scene): exit status 2, one line."""


class SceneError(UsageError):
    """The scene is not a rig raycga can model (the message says why)."""


class NonCentralError(SceneError):
    """The rig has no single viewpoint, so no unified camera model; its
    :class:`~raycga.cameras.TracedRig` still models it."""


class RenderError(RaycgaError, RuntimeError):
    """Mitsuba could not load or render a scene (the message says why)."""

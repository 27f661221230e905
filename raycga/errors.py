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
:class:`OutputError`   2       a :class:`UsageError`: an output path that
                               cannot be written (checked before the work)
``OSError``            2       the file system refused (a path, a permission)
:class:`Interrupted`   130     SIGINT (Ctrl-C), :data:`EXIT_SIGINT`; the
                       143     SIGTERM, :data:`EXIT_SIGTERM`: temporary files
                               are removed and nothing is left at the
                               output paths
anything else          3       an internal error (a bug in raycga): the CLI
                               prints the traceback (:data:`EXIT_INTERNAL`)
=====================  ======  ==============================================

``UsageError`` is a ``ValueError`` and ``RenderError`` a ``RuntimeError``, so
library callers may catch them by the built-in kinds too.  Every error raised
while handling another keeps it as its cause (``raise ... from err``).
"""
from __future__ import annotations

import signal

__all__ = ["EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_SIGINT",
           "EXIT_SIGTERM", "RaycgaError", "UsageError", "SceneError", "NonCentralError",
           "OutputError", "RenderError", "Interrupted"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_SIGINT = 128 + signal.SIGINT     # 130, the shells' convention
EXIT_SIGTERM = 128 + signal.SIGTERM   # 143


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


class OutputError(UsageError):
    """An output path that cannot be written (a folder that is a file or is not
    writable, an output that is a folder, a file format the command does not
    write); raised before any work is done."""


class Interrupted(BaseException):
    """The process got SIGINT or SIGTERM (raised by the handlers of
    :func:`raycga.atomic.signals_as_interrupts`).

    A ``BaseException``, as ``KeyboardInterrupt``, so that ``except Exception``
    does not swallow it; every ``finally`` and clean-up runs as it unwinds.
    ``exit_status`` is ``128 + signum`` (130 for SIGINT, 143 for SIGTERM).
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = int(signum)
        self.exit_status = 128 + self.signum

    def __str__(self) -> str:
        return f"interrupted ({signal.Signals(self.signum).name})"

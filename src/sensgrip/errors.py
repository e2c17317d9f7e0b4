"""Exceptions raised by sensgrip.

Every error names the argument, the value it got and what was expected.  Input errors
subclass :class:`ValueError`; solver and run-time failures subclass :class:`RuntimeError`,
so callers can catch them with the built-in types as well as with :class:`SensgripError`.
"""

from __future__ import annotations


class SensgripError(Exception):
    """Base class of every error sensgrip raises on purpose."""


class InputError(SensgripError, ValueError):
    """An argument, a parameter or a file holds a value sensgrip cannot use."""


class DesignError(InputError):
    """A design file or design parameter is malformed or physically impossible."""


class UnknownPresetError(DesignError):
    """A named preset (design, stage, protocol) does not exist."""


class LogFormatError(InputError):
    """A log file is malformed: missing channel, bad time axis, NaN, wrong units, truncated."""


class ProtectedChannelError(InputError):
    """An estimator was asked to read ground truth: a ``true_*`` channel or the metadata's ``truth``."""


class OutputFileError(SensgripError, OSError):
    """An output file cannot be written (missing folder, full disk, size limit, not a regular file).

    Raised by :mod:`sensgrip.io._atomic`; the previous file at that path, if any, is unchanged.
    """


class SolverError(SensgripError, RuntimeError):
    """A numerical solver failed (no convergence, singular system)."""


class ConvergenceError(SolverError):
    """Newton iterations did not converge within the allowed iterations."""


class LinkageClosureError(SolverError):
    """A kinematic loop of the linkage cannot close at the requested slider position.

    Parameters
    ----------
    message : str
        What failed, naming the slider position.
    x_reached : float or None
        The last slider position [m] up to which the branch was followed before it failed, when
        known: a caller that keeps what was solved (``sweep(..., keep_partial=True)``) solves up to
        there instead of searching for it.
    """

    def __init__(self, message: str, x_reached: float | None = None) -> None:
        super().__init__(message)
        self.x_reached = x_reached


class StrokeError(InputError):
    """A slider position lies outside the design's stroke."""


class ObjectSizeError(InputError):
    """An object is too large or too small for the gripper."""


class MissingDependencyError(SensgripError, ImportError):
    """An optional dependency (a ``sensgrip[...]`` extra) is needed but not installed."""

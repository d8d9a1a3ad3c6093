"""Errors graspctl raises on purpose.

Everything a user can cause (a bad flag, a bad YAML file, a missing port) or a rig can report (a
sensor that is absent, a port that vanished) is a :class:`GraspctlError`. The CLI prints these as
one line and exits non-zero; anything else is a bug and keeps its traceback.

::

    GraspctlError
    +-- ProfileError          a profile or calibration file is missing, unreadable or invalid
    +-- CalibrationError      a calibration run or file cannot be used (too few samples, ...)
    +-- RecordingError        a log cannot be written, or a file is not a readable graspctl log
    +-- RigError              the rig failed: connection, timeout, transport
        +-- SensorAbsentError a sensor is missing or reports its "absent" code
        +-- SafetyError       a limit (joint, force ceiling) would be violated
"""

from __future__ import annotations


class GraspctlError(Exception):
    """Base of all errors graspctl reports to the user as one line."""

    exit_code: int = 2


class ProfileError(GraspctlError):
    """A profile file is missing, unreadable, or fails validation.

    The message names the file, the field path and what is allowed.
    """

    def __init__(self, source: str, field: str | None, problem: str) -> None:
        self.source = source
        self.field = field
        self.problem = problem
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {problem}")

    def __reduce__(self) -> tuple[type[ProfileError], tuple[str, str | None, str]]:
        # Rebuilt from its three parts: the default (from args, the one message) fails to
        # unpickle, and a batch worker's error then killed the pool's result thread.
        return (type(self), (self.source, self.field, self.problem))


class CalibrationError(GraspctlError):
    """A calibration cannot be computed, written or used."""


class RecordingError(GraspctlError):
    """A log cannot be written, or a file is not a readable graspctl log."""


class RigError(GraspctlError):
    """The rig (simulated or real) failed: connection, timeout, transport error."""

    exit_code = 5


class SensorAbsentError(RigError):
    """A sensor is not there or reports its 'absent' value; never treated as 'no contact'."""


class SafetyError(RigError):
    """A command would break a safety limit."""

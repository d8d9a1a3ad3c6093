"""What a rig is: the small interfaces a trial and a calibration talk to.

Hardware contract (every backend honours it):

- Constructors do no I/O. ``connect()`` / ``__enter__`` opens transports; ``close()`` /
  ``__exit__`` releases them and is safe to call twice.
- Native errors (serial, ROS, RTDE, MuJoCo) are translated to :mod:`graspctl.errors` types.
- A sensor that is missing, or reports its "absent" code, raises
  :class:`~graspctl.errors.SensorAbsentError`. It never reads as zeros.
- Reads return everything that arrived since the previous read, in time order, at the sensor's
  own rate (nothing resampled); an empty list means nothing new yet.
- Time is the rig's: ``clock.now_ns()`` is the trial clock, monotonic, in nanoseconds.
  ``clock.wait_until(t)`` returns once the rig's time has reached ``t``. On a real rig it sleeps;
  on the simulator it advances the physics, so the same trial loop drives both.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import TracebackType
from typing import Protocol, Self, runtime_checkable

from graspctl.errors import SafetyError
from graspctl.frames import (
    ArmCommand,
    ArmState,
    BioTacFrame,
    ForceSample,
    FsrFrame,
    HandCommand,
    JointState,
    SimTruth,
)


@dataclass(frozen=True)
class JointLimit:
    lower_rad: float
    upper_rad: float


class Connection:
    """Lifecycle for backends: ``with backend:`` connects on entry and closes on exit.

    Subclasses implement ``connect()`` (the first I/O) and ``close()`` (idempotent).
    """

    def connect(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


@runtime_checkable
class RigClock(Protocol):
    def now_ns(self) -> int: ...

    def wait_until(self, t_ns: int) -> None: ...


@runtime_checkable
class Hand(Protocol):
    """A multi-fingered hand under joint position control."""

    @property
    def joint_limits(self) -> Mapping[str, JointLimit]: ...

    def read_joints(self) -> JointState: ...

    def command(self, cmd: HandCommand) -> None:
        """Send position targets. Targets outside ``joint_limits`` raise SafetyError."""
        ...

    def make_safe(self) -> None:
        """Leave the hand in a safe state (hold position with low effort)."""
        ...


@runtime_checkable
class Arm(Protocol):
    """The arm, as far as a grasp trial needs it: a vertical lift and a stop."""

    def read_arm(self) -> ArmState: ...

    def command_arm(self, cmd: ArmCommand) -> None: ...

    def stop(self) -> None:
        """Stop the arm where it is. Safe to call at any time, more than once."""
        ...


@runtime_checkable
class TactileSensors(Protocol):
    """Fingertip tactile sensors (BioTac SP on the reference rig)."""

    @property
    def fingers(self) -> Sequence[str]: ...

    def read_biotac(self) -> list[BioTacFrame]: ...


@runtime_checkable
class FsrPads(Protocol):
    """FSR pads at the finger bases, raw ADC counts."""

    @property
    def pads(self) -> Sequence[str]: ...

    def read_fsr(self) -> list[FsrFrame]: ...


@runtime_checkable
class ReferenceForce(Protocol):
    """Reference force sensor for calibration (HX711 load cell, or a serial force gauge)."""

    def read_force(self) -> list[ForceSample]: ...


@runtime_checkable
class TruthSource(Protocol):
    """Ground truth: only the simulator has it."""

    def read_truth(self) -> list[SimTruth]: ...


class Rig(Protocol):
    """Everything a grasp trial needs, bundled. A backend may leave ``reference``/``truth`` None."""

    @property
    def name(self) -> str: ...
    @property
    def clock(self) -> RigClock: ...
    @property
    def hand(self) -> Hand: ...
    @property
    def arm(self) -> Arm: ...
    @property
    def tactile(self) -> TactileSensors: ...
    @property
    def fsr(self) -> FsrPads: ...
    @property
    def reference(self) -> ReferenceForce | None: ...
    @property
    def truth(self) -> TruthSource | None: ...

    def connect(self) -> None: ...

    def close(self) -> None: ...


class TactileRig(Protocol):
    """The part of a rig a tare needs: fingertip sensors and the rig's clock. A :class:`Rig` is
    one; a backend may also offer one that connects nothing else (no arm for a tare)."""

    @property
    def name(self) -> str: ...
    @property
    def clock(self) -> RigClock: ...
    @property
    def tactile(self) -> TactileSensors: ...

    def connect(self) -> None: ...

    def close(self) -> None: ...


def check_hand_command(cmd: HandCommand, limits: Mapping[str, JointLimit]) -> None:
    """The hardware contract's rule for position targets, shared by every backend: each target
    names a known joint and is finite and within that joint's limits, else SafetyError before
    anything of the command is applied."""
    for j, v in cmd.targets_rad.items():
        lim = limits.get(j)
        if lim is None:
            raise SafetyError(f"hand command names unknown joint {j!r}")
        if not math.isfinite(v) or not lim.lower_rad - 1e-9 <= v <= lim.upper_rad + 1e-9:
            raise SafetyError(
                f"{j} target {math.degrees(v):.2f} deg outside "
                f"[{math.degrees(lim.lower_rad):.1f}, {math.degrees(lim.upper_rad):.1f}] deg"
            )

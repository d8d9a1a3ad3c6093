"""What the grasp controller consumes and produces: its observation, state, events and output.

Plain data, shared by the state machine (:mod:`graspctl.control.grasp`), the trial loop, the
recorder and the dashboard; split out of the state machine so the types can be read (and
imported) without it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from enum import Enum, StrEnum
from typing import Any

from graspctl.control.tare import HandBaseline
from graspctl.frames import (
    ArmCommand,
    ArmState,
    BioTacFrame,
    FsrForces,
    HandCommand,
    JointState,
)


class Phase(StrEnum):
    PREGRASP = "pregrasp"
    TARE = "tare"
    CONTACT = "contact"
    WRAP = "wrap"
    LIFT = "lift"
    HOLD = "hold"
    RELEASE = "release"  # a recognised failure: open, arm back down, then the next attempt
    DONE = "done"


class Outcome(StrEnum):
    SUCCESS = "success"
    DROPPED = "dropped"
    FAILED_TO_CLOSE = "failed_to_close"
    ABORTED = "aborted"
    FAULT = "fault"


class FingerStatus(StrEnum):
    IDLE = "idle"
    MOVING = "moving"  # contact phase: flexing the contact joint
    FSR_CONTACT = "fsr_contact"  # contact joint stopped on FSR contact
    CONTACT_LIMIT = "contact_limit"  # contact joint reached its limit (or the phase timed out)
    WRAPPING = "wrapping"
    TIP_CONTACT = "tip_contact"  # wrap stopped at S >= tau_termination
    WRAP_LIMIT = "wrap_limit"  # wrap reached J0's limit (or the phase timed out)
    ABSENT = "absent"


@dataclass(frozen=True)
class Observation:
    """What the controller sees at one tick."""

    stamp_ns: int
    biotac: Sequence[BioTacFrame]
    """ALL BioTac frames since the previous tick, all fingers, in time order."""
    fsr: FsrForces | None
    """Latest calibrated FSR forces (None until the first reading)."""
    joints: JointState
    arm: ArmState


@dataclass(frozen=True)
class FingerState:
    status: FingerStatus
    s: float
    """Contact signal S in [0, 1] (wrap.channel; 0 before tare)."""
    fsr_force_n: float
    slope: float | None
    """Slope of the last closed slip window (lift/hold only)."""
    slip: bool
    """A slip event for this finger at this tick."""
    contact_time_ns: int | None
    """When the FSR reported contact (contact phase)."""
    tip_contact_time_ns: int | None
    contact_target_rad: float
    j0_target_rad: float
    j0_measured_rad: float
    pdc_above_baseline: float | None
    at_force_ceiling: bool
    n_slips: int
    n_tightens: int


@dataclass(frozen=True)
class ControllerState:
    stamp_ns: int
    phase: Phase
    outcome: Outcome | None
    fingers: Mapping[str, FingerState]
    arm_target_m: float
    phase_started_ns: int
    baseline: HandBaseline | None
    targets_rad: Mapping[str, float]
    reason: str | None = None
    """Why the trial ended as it did (fault / abort / verdict), for the log."""
    lift_started_ns: int | None = None
    attempt: int = 1
    """1 for the first grasp; each re-grasp after a recognised failure adds one."""

    def to_dict(self, include_baseline: bool = True) -> dict[str, Any]:
        """Plain, JSON-able form for logging (NaN -> None, enums -> their values)."""
        return {
            "stamp_ns": self.stamp_ns,
            "phase": self.phase.value,
            "outcome": self.outcome.value if self.outcome else None,
            "fingers": {
                f: _jsonable({fl.name: getattr(fs, fl.name) for fl in fields(fs)})
                for f, fs in self.fingers.items()
            },
            "arm_target_m": self.arm_target_m,
            "phase_started_ns": self.phase_started_ns,
            "baseline": self.baseline.to_dict() if self.baseline and include_baseline else None,
            "targets_rad": dict(self.targets_rad),
            "reason": self.reason,
            "lift_started_ns": self.lift_started_ns,
            "attempt": self.attempt,
        }


def _jsonable(d: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Enum):
            v = v.value
        elif isinstance(v, float) and not math.isfinite(v):
            v = None
        out[k] = v
    return out


@dataclass(frozen=True)
class ControlEvent:
    stamp_ns: int
    kind: str
    """'phase', 'fsr_contact', 'contact_limit', 'limit_without_pad', 'tip_contact',
    'wrap_limit', 'slip_watch', 'slip', 'tighten', 'compensation_skipped', 'force_ceiling',
    'grasp_failure', 'retry', 'fault', 'outcome'."""
    finger: str | None
    detail: Mapping[str, float | str | int]

    def to_dict(self) -> dict[str, Any]:
        return {
            "stamp_ns": self.stamp_ns,
            "kind": self.kind,
            "finger": self.finger,
            "detail": dict(self.detail),
        }


@dataclass(frozen=True)
class ControlOutput:
    hand: HandCommand | None
    """None: no new targets (the hand holds its last ones)."""
    arm: ArmCommand | None
    state: ControllerState
    events: tuple[ControlEvent, ...]

"""What the grasp controller publishes each tick, for
:class:`~graspctl.control.grasp.GraspController`: its joint targets, checked against the joint
limits and the J1 <= J2 coupling as the servos' last line of defence; the hand and arm commands;
and the controller's state with each finger's.

The objects are built with :func:`graspctl.frames.frozen_new` (no ``__init__``): a command, a
state and five finger states a tick, the controller's largest per-tick cost after the slip
detectors (tests/unit/test_control_fast_output.py: equal to the constructors'). Targets that
are bit for bit those last published are not checked again: the controller holds them on most
ticks.

A mixin, as :mod:`graspctl.control.recovery` is: the controller's state it reads is declared
below, and the controller owns it (created in ``GraspController.__init__``). Pure like the rest
of the core: no I/O, no clock.
"""

from __future__ import annotations

import math
import struct

from graspctl.control.finger import Finger, finger_states
from graspctl.control.params import ControlParams
from graspctl.control.state import (
    ControlEvent,
    ControllerState,
    ControlOutput,
    Observation,
    Outcome,
    Phase,
)
from graspctl.control.tare import HandBaseline
from graspctl.errors import SafetyError
from graspctl.frames import ArmCommand, ArmMode, HandCommand, frozen_new

EPS_RAD = 1e-9
"""The "at the limit" tolerance for float targets (rad)."""


class TickPublisher:
    """The controller's per-tick output (module docstring)."""

    control: ControlParams
    _limits: dict[str, tuple[float, float]]
    _fingers: dict[str, Finger]
    _flist: tuple[Finger, ...]
    _targets: dict[str, float]
    # The last targets that passed _check_targets, as published (a copy) and as their exact
    # bits with their joint order, and the struct that packs them (one per joint count).
    _published: dict[str, float]
    _published_key: tuple[tuple[str, ...], bytes] | None
    _pack: struct.Struct
    _stamp: int
    _phase: Phase
    _phase_started: int | None
    _outcome: Outcome | None
    _reason: str | None
    _baseline: HandBaseline | None
    _arm_target: float
    _lift_start_ns: int | None
    _pause_until: int | None
    _attempt: int

    def _output(self, obs: Observation, events: list[ControlEvent]) -> ControlOutput:
        targets = self._checked_targets()
        stamp = self._stamp
        # Built with frames.frozen_new (no __init__): a command, a state and five finger
        # states a tick (tests/unit/test_control_fast_output.py: equal to the constructors').
        hand = frozen_new(HandCommand, {"stamp_ns": stamp, "targets_rad": targets})
        if (self._phase is Phase.LIFT or self._phase is Phase.RELEASE) and not (
            self._pause_until is not None and stamp < self._pause_until
        ):
            mode, speed = ArmMode.MOVE, self.control.lift.speed_mps
        else:
            mode, speed = ArmMode.HOLD, 0.0
        arm = frozen_new(
            ArmCommand,
            {
                "stamp_ns": stamp,
                "mode": mode,
                "target_height_m": self._arm_target,
                "speed_mps": speed,
            },
        )
        return frozen_new(
            ControlOutput,
            {"hand": hand, "arm": arm, "state": self._state(targets), "events": tuple(events)},
        )

    def _checked_targets(self) -> dict[str, float]:
        """The targets, checked (:meth:`_check_targets`), as one copy for the command and the
        state. Targets bit for bit those last published (same joints, same order, every float
        the same, -0.0 told from 0.0) are that copy again: they passed the check already."""
        t = self._targets
        pack = self._pack
        if pack.size != 8 * len(t):
            pack = self._pack = struct.Struct(f"{len(t)}d")
        key = (tuple(t), pack.pack(*t.values()))
        if key == self._published_key:
            return self._published
        self._check_targets()
        self._published = dict(t)
        self._published_key = key
        return self._published

    def _check_targets(self) -> None:
        """Last line of defence: a bug here must not reach the servos."""
        for j, v in self._targets.items():
            lo, hi = self._limits[j]
            if not (lo - EPS_RAD <= v <= hi + EPS_RAD) or not math.isfinite(v):
                raise SafetyError(f"controller bug: target {j} = {v} rad outside [{lo}, {hi}]")
        for fi in self._fingers.values():
            if fi.wrap.coupled:
                j2, j1 = fi.wrap.names
                if self._targets[j1] > self._targets[j2] + EPS_RAD:
                    raise SafetyError(f"controller bug: {j1} > {j2} (J1 <= J2 violated)")

    def _state(self, targets: dict[str, float]) -> ControllerState:
        """The published state; ``targets`` is the targets' copy it holds (not copied again)."""
        fingers = finger_states(self._flist, targets, self.control.safety)
        return frozen_new(
            ControllerState,
            {
                "stamp_ns": self._stamp,
                "phase": self._phase,
                "outcome": self._outcome,
                "fingers": fingers,
                "arm_target_m": self._arm_target,
                "phase_started_ns": self._phase_started
                if self._phase_started is not None
                else self._stamp,
                "baseline": self._baseline,
                "targets_rad": targets,
                "reason": self._reason,
                "lift_started_ns": self._lift_start_ns,
                "attempt": self._attempt,
            },
        )


__all__ = ["EPS_RAD", "TickPublisher"]

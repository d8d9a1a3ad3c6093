"""The grasp state machine: pre-grasp, tare, FSR contact, wrap, lift with slip compensation, hold.

Paper Algorithms 1-2 as docs/method.md describes them, a pure, deterministic controller: it is built
from the rig profile's ``control`` and ``hand`` sections (no I/O), steps on one
:class:`Observation` per control tick, and returns the commands, its state and the events of that
tick. It never receives anything about the object (zero-shot) and never reads a clock: time is the
observation's ``stamp_ns``. Every constant comes from the profile.

Phases::

    PREGRASP -> TARE -> CONTACT -> WRAP -> LIFT -> HOLD -> DONE
                  \\ fault        \\ too few contacts: DONE (FAILED_TO_CLOSE)
    abort()/fault() or an absent sensor, at any time: DONE (ABORTED / FAULT), arm STOP

Failures recognised from touch alone, and the re-grasps after them (``control.recovery``:
``RELEASE`` and back to ``CONTACT``), are :mod:`graspctl.control.recovery`'s::

    CONTACT -> WRAP -(empty fist / no contact)-> RELEASE -> CONTACT ...
                      LIFT -(not lifted)-------> RELEASE -> CONTACT ...

Position servos and force. Every closing target (a finger's contact joint, and the J0 of its
wrap joints) is kept within ``safety.max_lead_deg`` of the *measured* angle. A finger blocked by
the object therefore cannot wind up an unbounded target (and force): with position servos the
lead is what sets the grip force, so the lead is also the squeeze. ``wrap.squeeze_deg`` sets a
deliberate lead on tip contact, and each slip compensation step (Algorithm 2) adds to it, up to
``max_lead_deg``. The pre-grasp pose is exempt (it opens the hand).

Slip detection (Algorithm 2; :mod:`graspctl.control.compensation`) runs in LIFT and HOLD for
the fingers in contact when the lift starts (each attempt's lift: a retry gets new detectors), one
:class:`~graspctl.control.slip_cues.FingerSlip` each, by ``control.slip.method`` (the paper's
slope change on ``control.slip.channel``, or a cue method: docs/slip.md), with its windows
counted from ``ControllerState.lift_started_ns``. To replay it from a log:
:func:`graspctl.analysis.replay.replay_slip` feeds each attempt's logged frames to the same
objects (the online detector reports a window once a later sample arrives, so the last window
of a run may be missing online).

Size: one controller, because the phases share each finger's state and hand over to each other;
the slip half (:mod:`~graspctl.control.compensation`) and the failure half
(:mod:`~graspctl.control.recovery`) are mixins on that shared state, as is what it publishes
each tick (:mod:`~graspctl.control.publish`); its data types live in
:mod:`graspctl.control.state` and the per-finger loops in :mod:`graspctl.control.finger`.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from typing import Any

from graspctl.control.compensation import SlipCompensation
from graspctl.control.coupling import WrapJoint
from graspctl.control.easing import wrap_step_rad
from graspctl.control.finger import Fault as _Fault
from graspctl.control.finger import Finger as _Finger
from graspctl.control.finger import capped as _capped  # noqa: F401 (tests import it here)
from graspctl.control.finger import enforce_lead, sense
from graspctl.control.params import ControlParams, HandParams
from graspctl.control.publish import EPS_RAD as _EPS
from graspctl.control.publish import TickPublisher
from graspctl.control.recovery import TouchRecovery
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.slip_drift import HandDrift
from graspctl.control.state import (
    ControlEvent,
    ControllerState,
    ControlOutput,
    FingerState,
    FingerStatus,
    Observation,
    Outcome,
    Phase,
)
from graspctl.control.tare import (
    HandBaseline,
    TareBaseline,
    check_baseline,
    compute_baseline,
)
from graspctl.errors import SensorAbsentError
from graspctl.frames import (
    FINGERS,
    SHADOW_ABSENT_PDC,
    ArmCommand,
    ArmMode,
    BioTacFrame,
)


class GraspController(SlipCompensation, TouchRecovery, TickPublisher):
    """Pure grasp controller (paper Algorithms 1-2). One instance per trial."""

    def __init__(self, control: ControlParams, hand: HandParams) -> None:
        self.control = control
        self.hand = hand
        self._limits = {
            j: (math.radians(lim.lower_deg), math.radians(lim.upper_deg))
            for j, lim in hand.joint_limits.items()
        }
        order = [f for f in FINGERS if f in hand.fingers]
        self._fingers = {
            f: _Finger(
                f, hand.fingers[f].contact_joint, WrapJoint.from_profile(hand.fingers[f], hand)
            )
            for f in order
        }
        self._flist = tuple(self._fingers.values())  # the same fingers, for the per-tick loops
        self._lead = math.radians(control.safety.max_lead_deg)
        # Every joint some finger needs in the joint state (_ingest checks them all at once).
        self._needed_joints = frozenset(j for fi in self._fingers.values() for j in fi.joints)
        self._targets: dict[str, float] = {}
        # The last targets published, and their bits (graspctl.control.publish).
        self._published: dict[str, float] = {}
        self._published_key: tuple[tuple[str, ...], bytes] | None = None
        self._pack = struct.Struct("0d")  # the targets' floats as bytes (one per joint count)
        self._phase = Phase.PREGRASP
        self._phase_started: int | None = None
        self._outcome: Outcome | None = None
        self._reason: str | None = None
        self._baseline: HandBaseline | None = None
        self._arm_target = 0.0
        self._arm_start: float | None = None
        self._release_low: tuple[float, int] | None = None
        self._unrecovered: str | None = None  # the last failure no re-grasp followed
        self._lift_start_ns: int | None = None
        self._last_tighten: tuple[int, str] | None = None  # (stamp, finger) of the last tighten
        self._hand_drift: HandDrift | None = None  # the hold's load cue (slip.drift_threshold)
        self._slip_windows: dict[str, set[int]] = {}  # windows each finger's detector alarmed
        self._pause_until: int | None = None
        self._stamp = 0
        self._obs: Observation | None = None
        self._attempt = 1
        self._closed_ns: int | None = None  # when the wrap's last finger stopped (settle_s)
        # (arm height, PDC load) at the lift start; the load is None once checked at lift_check_m
        self._lift_check: tuple[float, float | None] | None = None

    # ------------------------------------------------------------------------ public API ---

    @property
    def phase(self) -> Phase:
        return self._phase

    @property
    def outcome(self) -> Outcome | None:
        return self._outcome

    def step(self, obs: Observation) -> ControlOutput:
        """Advance one control tick on ``obs``; returns commands, state and this tick's events."""
        self._stamp = int(obs.stamp_ns)
        self._obs = obs
        if self._phase is Phase.DONE:  # finished: nothing new to command
            return ControlOutput(None, None, self._state(dict(self._targets)), ())
        events: list[ControlEvent] = []
        for fi in self._flist:
            fi.slip_now = False
        if self._phase_started is None:
            self._phase_started = self._stamp
            self._arm_start = obs.arm.height_m
            self._arm_target = obs.arm.height_m
            self._enter(Phase.PREGRASP, events, announce=False)
        try:
            self._ingest(obs)
            self._advance(obs, events)
        except SensorAbsentError as e:  # raised by the tare/normalisation layer
            return self._terminate(Outcome.FAULT, str(e), events, None)
        except _Fault as e:
            return self._terminate(Outcome.FAULT, str(e), events, e.finger)
        return self._output(obs, events)

    def abort(self, stamp_ns: int, reason: str) -> ControlOutput:
        """Operator abort (Ctrl-C): arm STOP, hand holds, outcome ABORTED."""
        self._stamp = int(stamp_ns)
        return self._terminate(Outcome.ABORTED, reason, [], None)

    def fault(self, stamp_ns: int, reason: str) -> ControlOutput:
        """A fault reported from outside (rig error): arm STOP, hand holds, outcome FAULT."""
        self._stamp = int(stamp_ns)
        return self._terminate(Outcome.FAULT, reason, [], None)

    # ------------------------------------------------------------------------- internals ---

    def _ev(self, events: list[ControlEvent], kind: str, finger: str | None, **d: Any) -> None:
        events.append(ControlEvent(self._stamp, kind, finger, d))

    def _elapsed_s(self) -> float:
        assert self._phase_started is not None
        return (self._stamp - self._phase_started) * 1e-9

    def _enter(self, phase: Phase, events: list[ControlEvent], announce: bool = True) -> None:
        if announce:
            self._ev(events, "phase", None, previous=self._phase.value, phase=phase.value)
        self._phase = phase
        self._phase_started = self._stamp
        if phase in (Phase.RELEASE, Phase.LIFT):
            self._hand_drift = None  # a hold's cue; each attempt's lift has new detectors
            self._slip_windows = {}
        if phase is Phase.RELEASE:
            self._arm_target = self._arm_start if self._arm_start is not None else 0.0
            self._release_low = None
            for fi in self._fingers.values():
                fi.status = FingerStatus.IDLE
                fi.detector = None
        if phase in (Phase.PREGRASP, Phase.RELEASE):
            pose: dict[str, float] = {}
            for fj in self.hand.fingers.values():
                pose.update({j: math.radians(v) for j, v in fj.pregrasp_deg.items()})
            # Fully extended fingers (0 rad, clamped into range); the thumb's pose from the profile.
            self._targets = {j: self._clamp(j, pose.get(j, 0.0)) for j in self._limits}
            for fi in self._fingers.values():
                fi.j0_target = fi.wrap.measured(self._targets)
        elif phase is Phase.CONTACT:
            for fi in self._fingers.values():
                fi.status = FingerStatus.MOVING
        elif phase is Phase.WRAP:
            self._closed_ns = None
            squeeze = min(math.radians(self.control.wrap.squeeze_deg), self._lead)
            pos = self._obs.joints.position_rad if self._obs is not None else {}
            for fi in self._fingers.values():
                fi.status = FingerStatus.WRAPPING
                fi.j0_target = fi.wrap.clamp(fi.wrap.measured(self._targets))
                j = fi.contact_joint
                if squeeze > 0 and j in pos:
                    # A base joint that ended the contact phase pushing at up to the full lead
                    # (at its limit or blocked) grips with the same deliberate lead as the wrap;
                    # so does one that stopped on its fingertip's touch (held at one step).
                    if fi.tip_stopped:
                        self._targets[j] = self._clamp(j, pos[j] + squeeze)
                    self._targets[j] = self._clamp(j, min(self._targets[j], pos[j] + squeeze))
        elif phase is Phase.HOLD:
            self._start_hand_drift()
        elif phase is Phase.LIFT:
            self._lift_start_ns = self._stamp
            h0 = self._obs.arm.height_m if self._obs is not None else self._arm_target
            self._lift_check = (h0, self._pdc_load())
            start = self._arm_target
            self._arm_target = start + self.control.lift.height_m
            sp = self.control.slip
            for fi in self._fingers.values():
                if self._in_contact(fi):
                    assert self._baseline is not None
                    fi.detector = FingerSlip(
                        fi.name, sp, self.control.tare, self._baseline[fi.name], self._stamp
                    )
            # Which fingers are watched from here on: what a log replay needs to redo this.
            watched = [fi.name for fi in self._fingers.values() if fi.detector is not None]
            self._ev(
                events,
                "slip_watch",
                None,
                fingers=",".join(watched),
                channel=sp.channel,
                method=sp.method,
            )
            if self._obs is not None:  # this tick's frames stamped at the lift start count too
                self._slip(self._obs, events)

    def _clamp(self, joint: str, value: float) -> float:
        lo, hi = self._limits[joint]
        return min(max(value, lo), hi)

    def _ingest(self, obs: Observation) -> None:
        """Absent checks, latest frame/S/FSR per finger, measured J0."""
        fingers = self._fingers
        latest: dict[str, BioTacFrame] = {}
        for fr in obs.biotac:
            f = fr.finger
            if f not in fingers:
                continue
            if fr.pdc == SHADOW_ABSENT_PDC:  # fr.absent, without its property call
                fingers[f].status = FingerStatus.ABSENT
                raise _Fault(f"BioTac {f}: sensor absent (pdc = {fr.pdc}) at {fr.stamp_ns} ns", f)
            latest[f] = fr
        if obs.fsr is not None:
            force = obs.fsr.force_n
            watch = self._phase is Phase.CONTACT or self._phase is Phase.WRAP
            pad = self.control.contact.fsr_contact_force_n
            for fi in self._flist:
                f = fi.name
                if f not in force:
                    fi.status = FingerStatus.ABSENT
                    raise _Fault(f"FSR {f}: no reading in the FSR forces (sensor absent)", f)
                fi.fsr_force_n = float(force[f])
                if watch and fi.fsr_force_n >= pad:
                    fi.pad_seen = True
        pos = obs.joints.position_rad
        # Every joint there (one set test a tick), or each finger's looked up in turn (sense).
        complete = pos.keys() >= self._needed_joints
        sense(self._flist, pos, complete, latest, self.control.tare, self.control.wrap.channel)

    def _advance(self, obs: Observation, events: list[ControlEvent]) -> None:
        if self._phase is Phase.PREGRASP:
            if self._elapsed_s() >= self.control.settle_s:
                self._enter(Phase.TARE, events)
        elif self._phase is Phase.TARE:
            self._tare(obs, events)
        elif self._phase is Phase.CONTACT:
            self._contact(obs, events)
        elif self._phase is Phase.WRAP:
            self._wrap(obs, events)
        elif self._phase in (Phase.LIFT, Phase.HOLD):
            self._slip(obs, events)
            if self._phase is Phase.LIFT:
                self._lift(obs, events)
            else:
                self._hold(events)
        elif self._phase is Phase.RELEASE:
            self._release(obs, events)
        if self._phase not in (Phase.PREGRASP, Phase.TARE, Phase.RELEASE):
            self._enforce_lead(obs.joints.position_rad)

    # --- phases ---

    def _tare(self, obs: Observation, events: list[ControlEvent]) -> None:
        tp = self.control.tare
        assert self._phase_started is not None
        for fr in obs.biotac:
            fi = self._fingers.get(fr.finger)
            if fi is not None and fr.stamp_ns >= self._phase_started:
                fi.tare_frames.append(fr)
        short = [f for f, fi in self._fingers.items() if len(fi.tare_frames) < tp.samples]
        if short:
            if self._elapsed_s() >= tp.timeout_s:
                got = ", ".join(f"{f}: {len(self._fingers[f].tare_frames)}" for f in short)
                raise _Fault(
                    f"tare: fewer than {tp.samples} BioTac frames within {tp.timeout_s:g} s "
                    f"({got})",
                    short[0],
                )
            return
        baselines: dict[str, TareBaseline] = {}
        for f, fi in self._fingers.items():
            b = compute_baseline(fi.tare_frames[: tp.samples])
            problem = check_baseline(b, tp)
            if problem is not None:
                raise _Fault(f"tare refused: {problem}", f)
            baselines[f] = b
            fi.tare_frames = []
        self._baseline = HandBaseline(baselines)
        for f, fi in self._fingers.items():
            fi.baseline = baselines[f]
        self._enter(Phase.CONTACT, events)

    def _contact(self, obs: Observation, events: list[ControlEvent]) -> None:
        """Algorithm 1, "until FSR contact": J3 += step per tick, never past its limit.

        A digit with ``tip_stop`` (hand profile) also stops when its fingertip BioTac reads
        contact first (S >= tau_termination): a rule on the digit's own sensors, not on the
        object; it then grips with the wrap's squeeze lead (see the WRAP entry)."""
        cp = self.control.contact
        step = math.radians(cp.step_deg)
        pos = obs.joints.position_rad
        for f, fi in self._fingers.items():
            if fi.status is not FingerStatus.MOVING:
                continue
            j = fi.contact_joint
            if fi.fsr_force_n >= cp.fsr_contact_force_n:
                fi.status = FingerStatus.FSR_CONTACT
                fi.contact_time_ns = self._stamp
                self._ev(
                    events, "fsr_contact", f, force_n=fi.fsr_force_n, joint_deg=math.degrees(pos[j])
                )
                continue
            if self.hand.fingers[f].tip_stop and fi.s >= self.control.wrap.tau_termination:
                # Touching with the fingertip, off the pad: hold there with one step of lead.
                self._targets[j] = self._clamp(j, min(self._targets[j], pos[j] + step))
                fi.status = FingerStatus.CONTACT_LIMIT
                fi.contact_time_ns = self._stamp
                fi.tip_stopped = True
                self._ev(
                    events, "contact_limit", f, joint_deg=math.degrees(pos[j]), reason="tip", s=fi.s
                )
                continue
            hi = self._limits[j][1]
            self._targets[j] = self._clamp(j, min(self._targets[j] + step, pos[j] + self._lead))
            if self._stalled(fi, pos[j]):
                # Blocked (full lead, no FSR): in touch with the object off the pad. Hold there
                # with one step of lead rather than the full-torque lead.
                self._targets[j] = self._clamp(j, pos[j] + step)
                fi.status = FingerStatus.CONTACT_LIMIT
                fi.contact_time_ns = self._stamp
                self._ev(
                    events, "contact_limit", f, joint_deg=math.degrees(pos[j]), reason="stalled"
                )
            elif self._targets[j] >= hi - _EPS:
                fi.status = FingerStatus.CONTACT_LIMIT
                self._ev(events, "contact_limit", f, joint_deg=math.degrees(hi), reason="limit")
                self._limit_without_pad(fi, events)
        moving = [fi for fi in self._fingers.values() if fi.status is FingerStatus.MOVING]
        if moving and self._elapsed_s() >= cp.timeout_s:
            for fi in moving:
                fi.status = FingerStatus.CONTACT_LIMIT
                self._ev(
                    events,
                    "contact_limit",
                    fi.name,
                    joint_deg=math.degrees(self._targets[fi.contact_joint]),
                    reason="timeout",
                )
                self._limit_without_pad(fi, events)
            moving = []
        if not moving:
            self._enter(Phase.WRAP, events)

    def _stalled(self, fi: _Finger, measured: float) -> bool:
        """Contact joint at the full lead (within one step) for ``contact.stall_s``."""
        cp = self.control.contact
        if cp.stall_s <= 0:
            return False
        lag = self._targets[fi.contact_joint] - measured
        if lag < self._lead - math.radians(cp.step_deg):
            fi.stall_since_ns = None
            return False
        if fi.stall_since_ns is None:
            fi.stall_since_ns = self._stamp
        return (self._stamp - fi.stall_since_ns) * 1e-9 >= cp.stall_s

    def _wrap(self, obs: Observation, events: list[ControlEvent]) -> None:
        """Algorithm 1, coupled joints: J0 += dtheta(S) (eqs. 1-3) until S >= tau."""
        wp = self.control.wrap
        for f, fi in self._fingers.items():
            if fi.status is not FingerStatus.WRAPPING:
                continue
            if fi.s >= wp.tau_termination:
                fi.status = FingerStatus.TIP_CONTACT
                fi.tip_time_ns = self._stamp
                fi.tip_j0_fraction = fi.j0_measured / fi.wrap.j0_max_rad
                if wp.squeeze_deg > 0:
                    squeeze = min(math.radians(wp.squeeze_deg), self._lead)
                    fi.j0_target = fi.wrap.clamp(max(fi.j0_target, fi.j0_measured + squeeze))
                self._ev(events, "tip_contact", f, s=fi.s, j0_deg=math.degrees(fi.j0_measured))
                continue
            d = wrap_step_rad(fi.s, wp)
            fi.j0_target = fi.wrap.clamp(min(fi.j0_target + d, fi.j0_measured + self._lead))
            if fi.j0_target >= fi.wrap.j0_max_rad - _EPS:
                fi.status = FingerStatus.WRAP_LIMIT
                self._ev(
                    events,
                    "wrap_limit",
                    f,
                    j0_deg=math.degrees(fi.wrap.j0_max_rad),
                    reason="limit",
                )
        wrapping = [fi for fi in self._fingers.values() if fi.status is FingerStatus.WRAPPING]
        if wrapping and self._elapsed_s() >= wp.timeout_s:
            for fi in wrapping:
                fi.status = FingerStatus.WRAP_LIMIT
                self._ev(
                    events,
                    "wrap_limit",
                    fi.name,
                    j0_deg=math.degrees(fi.j0_target),
                    reason="timeout",
                )
            wrapping = []
        if wrapping:
            return
        if wp.settle_s > 0:  # the grip settles before the checks and the lift
            if self._closed_ns is None:
                self._closed_ns = self._stamp
            if (self._stamp - self._closed_ns) * 1e-9 < wp.settle_s - 1e-12:
                return
        if self._wrap_closed(events):
            self._enter(Phase.LIFT, events)

    def _lift(self, obs: Observation, events: list[ControlEvent]) -> None:
        lp = self.control.lift
        if not self._lift_kept(obs, events):
            return
        if obs.arm.height_m >= self._arm_target - lp.height_tolerance_m:
            self._enter(Phase.HOLD, events)
        elif self._elapsed_s() >= lp.timeout_s:
            raise _Fault(
                f"lift: arm at {obs.arm.height_m:.3f} m, target {self._arm_target:.3f} m not "
                f"reached within {lp.timeout_s:g} s"
            )

    def _hold(self, events: list[ControlEvent]) -> None:
        if self._elapsed_s() < self.control.hold.duration_s:
            return
        n = self._n_in_contact()
        need = self.control.hold.min_fingers_in_contact
        if n >= need:
            self._finish(Outcome.SUCCESS, f"{n} finger(s) still in contact after the hold", events)
        else:
            why = f"{n} finger(s) in contact after the hold, {need} needed"
            if self._unrecovered is not None:  # e.g. not lifted: the hand held nothing
                why += f"; earlier, with no re-grasp left: {self._unrecovered}"
            self._finish(Outcome.DROPPED, why, events)

    # --- helpers ---

    def _enforce_lead(self, pos: Mapping[str, float]) -> None:
        """No closing target leads its measured joint by more than max_lead (module docstring)."""
        enforce_lead(self._flist, self._targets, self._limits, pos, self._lead)

    def _finish(self, outcome: Outcome, reason: str, events: list[ControlEvent]) -> None:
        self._outcome = outcome
        self._reason = reason
        self._enter(Phase.DONE, events)
        self._ev(events, "outcome", None, outcome=outcome.value, reason=reason)

    def _terminate(
        self, outcome: Outcome, reason: str, events: list[ControlEvent], finger: str | None
    ) -> ControlOutput:
        """Abort/fault: arm STOP, no new hand targets (the hand holds its last ones)."""
        if outcome is Outcome.FAULT:
            self._ev(events, "fault", finger, reason=reason)
        if self._outcome is None:
            if self._phase_started is None:
                self._phase_started = self._stamp
            self._finish(outcome, reason, events)
        arm = ArmCommand(self._stamp, ArmMode.STOP)
        return ControlOutput(None, arm, self._state(dict(self._targets)), tuple(events))


__all__ = [
    "ControlEvent",
    "ControlOutput",
    "ControllerState",
    "FingerState",
    "FingerStatus",
    "GraspController",
    "Observation",
    "Outcome",
    "Phase",
]

"""The one real-time loop: read the rig, step the controller, command the rig, record, display.

The loop is the same for the simulator and a real rig; only the rig's clock differs (the
simulator's ``wait_until`` advances physics, a real rig's sleeps). ``realtime=True`` additionally
paces a simulated rig at wall-clock speed, as a real rig runs.

Interruption: ``stop`` (set from a SIGINT/SIGTERM handler by the CLI) is checked every tick; the
controller's ``abort`` then stops the arm and holds the hand, and the log is closed with outcome
"aborted". A rig fault (any :class:`~graspctl.errors.RigError`) does the same with "fault".
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from graspctl.control.grasp import (
    ControlEvent,
    ControlOutput,
    GraspController,
    Observation,
    Outcome,
    Phase,
)
from graspctl.errors import GraspctlError, RecordingError, RigError
from graspctl.frames import ArmCommand, ArmMode, FsrForces, FsrFrame, SimTruth, frozen_new
from graspctl.recording.api import BioTacBlock, FsrBlock, NullRecorder, Recorder, TruthBlock
from graspctl.rig.base import Rig

# Exit codes of `graspctl grasp`, one per outcome (documented in its --help).
EXIT_CODES: Mapping[Outcome, int] = {
    Outcome.SUCCESS: 0,
    Outcome.DROPPED: 3,
    Outcome.FAILED_TO_CLOSE: 4,
    Outcome.FAULT: 5,
    Outcome.ABORTED: 130,
}


class ForceConverter(Protocol):
    """Counts -> newtons for FSR frames (graspctl.calibration's FsrCalibration)."""

    def convert(self, frame: FsrFrame) -> FsrForces: ...


class Display(Protocol):
    def update(self, output: ControlOutput, extra: Mapping[str, Any]) -> None: ...


@dataclass(frozen=True)
class VerdictRule:
    """Physics verdict on the simulator: lifted at least ``min_lift_m`` and held at the end."""

    min_lift_m: float


@dataclass
class TrialResult:
    outcome: Outcome
    controller_outcome: Outcome | None
    verdict_source: str  # "physics" | "sensors" | "operator"
    reason: str
    sim_duration_s: float
    wall_s: float
    ticks: int
    phases: list[tuple[str, float]] = field(default_factory=list)  # (phase, start s)
    final_object_height_m: float | None = None
    tick_lateness_ms: np.ndarray | None = None  # realtime pacing: wall lateness per tick
    attempts: int = 1  # grasp attempts (re-grasps after failures recognised from touch)
    failures: list[dict[str, Any]] = field(default_factory=list)
    """The grasp failures recognised from touch, in order (the controller's ``grasp_failure``
    events): attempt, check, reason, action ("retry" or "none") and the time (s from the start).
    A trial that lands "dropped" after three attempts says here why each one was given up."""

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.outcome]

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "outcome": self.outcome.value,
            "controller_outcome": self.controller_outcome.value
            if self.controller_outcome
            else None,
            "verdict_source": self.verdict_source,
            "reason": self.reason,
            "sim_duration_s": round(self.sim_duration_s, 4),
            "wall_s": round(self.wall_s, 4),
            "ticks": self.ticks,
            "phases": [{"phase": p, "start_s": round(t, 4)} for p, t in self.phases],
            "final_object_height_m": self.final_object_height_m,
            "attempts": self.attempts,
            "first_try_success": self.outcome is Outcome.SUCCESS and self.attempts == 1,
            "failures": [dict(f) for f in self.failures],
        }
        if self.tick_lateness_ms is not None and self.tick_lateness_ms.size:
            lat = self.tick_lateness_ms
            out["tick_lateness_ms"] = {
                "p50": float(np.percentile(lat, 50)),
                "p99": float(np.percentile(lat, 99)),
                "max": float(lat.max()),
            }
        return out


def _record_rows(
    read: Callable[[], TruthBlock],
    record: Callable[[TruthBlock], None],
    last: TruthBlock | None,
) -> TruthBlock | None:
    """Read the rig's truth rows and record them; the latest non-empty block (``last`` when
    this read had none)."""
    tb = read()
    if not tb.stamps:
        return last
    record(tb)
    return tb


def run_trial(
    rig: Rig,
    controller: GraspController,
    recorder: Recorder,
    converter: ForceConverter,
    *,
    tick_hz: float,
    max_duration_s: float,
    verdict: VerdictRule | None = None,
    realtime: bool = False,
    stop: threading.Event | None = None,
    display: Display | None = None,
    wall_clock: Callable[[], float] = time.perf_counter,
) -> TrialResult:
    """Run one grasp trial on a connected rig until the controller is done (or stopped)."""
    stop = stop or threading.Event()
    clock = rig.clock
    tick_ns = round(1e9 / tick_hz)
    t0 = clock.now_ns()
    wall0 = wall_clock()
    deadline = t0 + round(max_duration_s * 1e9)
    next_t = t0
    ticks = 0
    lateness: list[float] = []
    phases: list[tuple[str, float]] = []
    failures: list[dict[str, Any]] = []
    last_phase: Phase | None = None
    last_truth: SimTruth | None = None
    last_forces: FsrForces | None = None
    out: ControlOutput | None = None
    reason = ""
    last_pdc: dict[str, int] = {}
    last_now = t0
    keep_all_forces = getattr(recorder, "records_fsr_forces", True)
    # A recorder that converts the other frames itself, off the loop (TrialRecorder: on its
    # worker, with the same converter): the loop converts only the controller's frame.
    defer = getattr(recorder, "defer_fsr_forces", None)
    if keep_all_forces and defer is not None and defer(converter.convert):
        keep_all_forces = False
    # A rig that hands a tick's FSR readings over as rows and a recorder that takes them so
    # (api.FsrBlock): one frame a tick (the controller's) instead of five, one call.
    read_block: Callable[[], FsrBlock] | None = getattr(rig.fsr, "read_fsr_block", None)
    rec_block: Callable[[FsrBlock, FsrForces | None], None] = getattr(
        recorder, "fsr_block", _no_block
    )
    if keep_all_forces or rec_block is _no_block:
        read_block = None
    # The same for the BioTac frames, which the controller reads every one of: a rig that
    # hands over the rows it made them from, to a recorder that takes its columns from them.
    read_bt_block: Callable[[], BioTacBlock] | None = getattr(
        rig.tactile, "read_biotac_block", None
    )
    rec_bt_block: Callable[[BioTacBlock], None] | None = getattr(recorder, "biotac_block", None)
    if rec_bt_block is None:
        read_bt_block = None
    # Nothing reads the truth during the trial (no log, no display): a rig that can drop its
    # rows keeps only the latest, which the read after the loop gives (one frame a tick fewer).
    skip_truth: Callable[[], None] | None = None
    no_reader = display is None and getattr(type(recorder), "truth", None) is NullRecorder.truth
    if rig.truth is not None and no_reader:
        skip_truth = getattr(rig.truth, "skip_truth", None)
    # A log and no display: a rig that hands its truth over as rows, to a recorder that takes
    # them so (api.TruthBlock), makes no frame for it (the last one only, after the loop).
    read_truth_block: Callable[[], TruthBlock] | None = None
    rec_truth_block: Callable[[TruthBlock], None] | None = getattr(recorder, "truth_block", None)
    if rig.truth is not None and display is None and skip_truth is None and rec_truth_block:
        read_truth_block = getattr(rig.truth, "read_truth_block", None)
    last_truth_block: TruthBlock | None = None
    # All of a tick's readings as blocks, to a recorder that takes them in one call
    # (TrialRecorder.sensors: in the trial each call costs microseconds of cold caches).
    rec_sensors: Callable[..., None] | None = getattr(recorder, "sensors", None)
    if (
        read_bt_block is None
        or read_block is None
        or (rig.truth is not None and read_truth_block is None)
    ):
        rec_sensors = None

    def now_or_last() -> int:
        # After a transport fault the rig's clock may be gone too; the log keeps its last time.
        with contextlib.suppress(GraspctlError):
            return clock.now_ns()
        return last_now

    def apply(o: ControlOutput) -> None:
        if o.hand is not None:
            rig.hand.command(o.hand)
            recorder.hand_command(o.hand)
        if o.arm is not None:
            rig.arm.command_arm(o.arm)
            recorder.arm_command(o.arm)
        recorder.controller_state(o.state.stamp_ns, o.state)
        for ev in o.events:
            recorder.event(ev.stamp_ns, ev.kind, ev.finger, ev.detail)
            if ev.kind == "grasp_failure":
                failures.append(_failure_entry(ev, t0))

    try:
        # The rig's and the recorder's per-tick methods, looked up once (two dozen attribute
        # lookups a tick otherwise). The rig is connected: its parts are in place.
        now_ns, read_biotac, read_fsr = clock.now_ns, rig.tactile.read_biotac, rig.fsr.read_fsr
        read_joints, read_arm, truth = rig.hand.read_joints, rig.arm.read_arm, rig.truth
        rec_biotac, rec_fsr, convert = recorder.biotac, recorder.fsr, converter.convert
        rec_joints, rec_arm, rec_truth = recorder.joints, recorder.arm, recorder.truth
        step = controller.step
        while True:
            now = last_now = now_ns()
            if stop.is_set():
                out = controller.abort(now, "interrupted by the operator (SIGINT/SIGTERM)")
                reason = "interrupted"
                apply(out)
                break
            if now > deadline:
                out = controller.abort(now, f"trial exceeded {max_duration_s:g} s")
                reason = "timeout"
                apply(out)
                break
            # Rig reads first (BioTac, FSR, joints, arm), then the recorder's calls.
            bt_block = read_bt_block() if read_bt_block is not None else None
            frames = bt_block.frames if bt_block is not None else read_biotac()
            block = read_block() if read_block is not None else None
            fsr_frames = read_fsr() if block is None else []
            joints = read_joints()
            arm = read_arm()
            if (
                rec_sensors is not None
                and bt_block is not None
                and block is not None
                and block.last is not None
            ):
                last_forces = convert(block.last)
                tb = read_truth_block() if read_truth_block is not None else None
                rec_sensors(bt_block, block, last_forces, joints, arm, tb)
                if tb is not None and tb.stamps:
                    last_truth_block = tb
            else:  # each reading apart (a recorder or rig without blocks, a display)
                if bt_block is not None and rec_bt_block is not None:
                    rec_bt_block(bt_block)
                else:
                    rec_biotac(frames)
                if block is not None:
                    if block.last is not None:
                        last_forces = convert(block.last)
                        rec_block(block, last_forces)
                else:
                    # Only the last frame's forces reach the controller: when the recorder keeps
                    # no forces, the others need no conversion (5 frames a tick at 500 Hz).
                    last = len(fsr_frames) - 1
                    for i, f in enumerate(fsr_frames):
                        forces = convert(f) if keep_all_forces or i == last else None
                        rec_fsr(f, forces)
                        if i == last:
                            last_forces = forces
                rec_joints(joints)
                rec_arm(arm)
                if skip_truth is not None:
                    skip_truth()
                elif read_truth_block is not None and rec_truth_block is not None:
                    last_truth_block = _record_rows(
                        read_truth_block, rec_truth_block, last_truth_block
                    )
                elif truth is not None:
                    for t in truth.read_truth():
                        rec_truth(t)
                        last_truth = t
            # frozen_new: the Observation's fields without its __init__ (one a tick)
            obs = frozen_new(
                Observation,
                {
                    "stamp_ns": now,
                    "biotac": frames,
                    "fsr": last_forces,
                    "joints": joints,
                    "arm": arm,
                },
            )
            out = step(obs)
            apply(out)
            if out.state.phase != last_phase:
                last_phase = out.state.phase
                phases.append((last_phase.value, (now - t0) / 1e9))
            if display is not None:
                for fr in frames:
                    last_pdc[fr.finger] = fr.pdc
                display.update(
                    out,
                    {
                        "t_s": (now - t0) / 1e9,
                        "joints": joints,
                        "arm": arm,
                        "pdc": dict(last_pdc),
                        "truth": last_truth,
                        # this tick's frames and latest forces (the live Foxglove view), by
                        # reference: no copy on the hot path
                        "biotac": frames,
                        "fsr": last_forces,
                    },
                )
            ticks += 1
            if out.state.phase == Phase.DONE:
                break
            next_t += tick_ns
            clock.wait_until(next_t)
            if realtime:
                target = wall0 + (next_t - t0) / 1e9
                _sleep_until(target, wall_clock)
                lateness.append((wall_clock() - target) * 1e3)
    except RigError as e:  # SensorAbsentError included
        out = _fault(rig, controller, recorder, str(e), now_or_last())
        reason = str(e)
    except RecordingError as e:
        # The log cannot be written (disk full, I/O error): the rig stops safely as on a rig
        # fault, and nothing more goes to the broken log (what it holds stays readable).
        out = _fault(rig, controller, NullRecorder(), f"log: {e}", now_or_last())
        reason = f"the log could not be written: {e}"
    except KeyboardInterrupt:
        out = controller.abort(now_or_last(), "interrupted")
        reason = "interrupted"
        _safe_stop(rig)
        apply(out)
    finally:
        _safe_stop(rig)

    assert out is not None
    if rig.truth is not None:
        with contextlib.suppress(GraspctlError):
            if read_truth_block is not None and rec_truth_block is not None:
                last_truth_block = _record_rows(read_truth_block, rec_truth_block, last_truth_block)
                if last_truth_block is not None:
                    last_truth = last_truth_block.last()
            else:
                for t in rig.truth.read_truth():
                    recorder.truth(t)
                    last_truth = t
    ctrl_outcome = out.state.outcome
    outcome, source, why = _verdict(ctrl_outcome, last_truth, verdict)
    why = why or out.state.reason or ""
    if out.state.phase != last_phase and out.state.phase is not None:
        phases.append((out.state.phase.value, (now_or_last() - t0) / 1e9))
    return TrialResult(
        outcome=outcome,
        controller_outcome=ctrl_outcome,
        verdict_source=source,
        reason=reason or why,
        sim_duration_s=(now_or_last() - t0) / 1e9,
        wall_s=wall_clock() - wall0,
        ticks=ticks,
        phases=phases,
        final_object_height_m=last_truth.object_height_m if last_truth else None,
        tick_lateness_ms=np.asarray(lateness) if realtime else None,
        attempts=out.state.attempt,
        failures=failures,
    )


def _no_block(block: FsrBlock, forces: FsrForces | None) -> None:
    raise AssertionError("unreachable: a recorder without fsr_block gets frames")


def _failure_entry(ev: ControlEvent, t0_ns: int) -> dict[str, Any]:
    d = ev.detail
    return {
        "attempt": d.get("attempt"),
        "check": d.get("check"),
        "reason": d.get("reason"),
        "action": d.get("action"),
        "t_s": round((ev.stamp_ns - t0_ns) / 1e9, 3),
    }


SPIN_S = 0.0015
"""Realtime pacing sleeps until this close to the tick, then spins: the OS wakes a sleeper up to
~1-2 ms late here (p99 1.1 ms measured with plain sleep), a spin is exact to microseconds."""


def _sleep_until(target: float, wall_clock: Callable[[], float]) -> None:
    delay = target - wall_clock()
    if delay > SPIN_S:
        time.sleep(delay - SPIN_S)
    while wall_clock() < target:
        pass


def _safe_stop(rig: Rig) -> None:
    """Stop the arm and make the hand safe; never raise from here (we may be unwinding)."""
    for action in (rig.arm.stop, rig.hand.make_safe):
        with contextlib.suppress(GraspctlError):
            action()


def _fault(
    rig: Rig, controller: GraspController, recorder: Recorder, why: str, now: int
) -> ControlOutput:
    _safe_stop(rig)
    out = controller.fault(now, why)
    recorder.controller_state(out.state.stamp_ns, out.state)
    for ev in out.events:
        recorder.event(ev.stamp_ns, ev.kind, ev.finger, ev.detail)
    recorder.arm_command(ArmCommand(stamp_ns=now, mode=ArmMode.STOP))
    return out


def _verdict(
    ctrl: Outcome | None, truth: SimTruth | None, rule: VerdictRule | None
) -> tuple[Outcome, str, str]:
    """Final outcome. On the simulator, success and drop come from the physics, not the sensors."""
    if ctrl in (Outcome.ABORTED, Outcome.FAULT, Outcome.FAILED_TO_CLOSE) or ctrl is None:
        return ctrl or Outcome.ABORTED, "controller", ""
    if truth is None or rule is None:
        return ctrl, "sensors", "contact kept on enough fingers" if ctrl == Outcome.SUCCESS else ""
    lifted = truth.object_height_m >= rule.min_lift_m
    if lifted and truth.object_held:
        return Outcome.SUCCESS, "physics", f"object held {truth.object_height_m * 100:.1f} cm up"
    if not lifted:
        why = f"object only {truth.object_height_m * 100:.1f} cm up at the end"
    else:
        why = "object no longer held by the hand"
    return Outcome.DROPPED, "physics", why

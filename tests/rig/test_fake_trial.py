"""The whole trial loop (controller, calibration, recorder) on the fake rig: no MuJoCo, seconds.

These pin the loop's behaviour on scripted physics the tests control: a grasp that closes, an
empty hand, a tactile stream that stops, a transport fault, and an interrupt.
"""

from __future__ import annotations

import dataclasses
import threading
from pathlib import Path

from graspctl.profiles import ObjectProfile, RigProfile, load_rig
from graspctl.recording import open_log
from graspctl.rig.base import Rig
from graspctl.rig.factory import RigOptions
from graspctl.rig.fake import FakeRig, FakeScript
from graspctl.session import TrialSetup, open_trial
from graspctl.trial import TrialResult


def _run(
    script: FakeScript,
    log: Path | None = None,
    stop: threading.Event | None = None,
    rig_profile: RigProfile | None = None,
) -> tuple[TrialResult, FakeRig]:
    made: list[FakeRig] = []

    def factory(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
        made.append(FakeRig(profile, script, seed=options.seed))
        return made[0]

    setup = TrialSetup(log_path=log, rig_profile=rig_profile)
    with open_trial(setup, rig_factory=factory) as trial:
        result = trial.run(stop=stop)
    return result, made[0]


def test_a_grasp_on_the_fake_object_closes_lifts_and_holds(tmp_path: Path) -> None:
    log = tmp_path / "fake.mcap"
    result, rig = _run(FakeScript(), log)
    assert result.outcome.value == "success", result.reason
    assert rig.commands, "the controller never commanded the hand"
    with open_log(log) as lg:
        assert lg.metadata["seed"] == 0
        kinds = {e.kind for e in lg.events()}
        phases = [str(e.detail) for e in lg.events() if e.kind == "phase"]
    assert "phase" in kinds and any("hold" in p for p in phases), phases


def test_an_empty_hand_fails_to_close() -> None:
    # Nothing touched: no re-grasp from the same pose, though the sim profile has retries left.
    result, _ = _run(FakeScript(obj=None))
    assert result.outcome.value == "failed_to_close" and result.attempts == 1
    assert [(f["check"], f["action"]) for f in result.failures] == [("no_contact", "none")]
    # With retry_empty the re-grasps happen: every attempt's failure is in the result, in
    # order, all but the last re-grasping.
    sim = load_rig("sim")
    control = dataclasses.replace(
        sim.control, recovery=dataclasses.replace(sim.control.recovery, retry_empty=True)
    )
    result, _ = _run(FakeScript(obj=None), rig_profile=dataclasses.replace(sim, control=control))
    assert result.outcome.value == "failed_to_close"
    fails = result.failures
    assert [f["attempt"] for f in fails] == list(range(1, result.attempts + 1))
    assert result.attempts > 1, "the sim profile's retries should have re-grasped"
    assert [f["action"] for f in fails] == ["retry"] * (result.attempts - 1) + ["none"]
    assert all(f["check"] and f["reason"] for f in fails), fails
    assert [f["t_s"] for f in fails] == sorted(f["t_s"] for f in fails)
    assert result.summary()["failures"] == fails


def test_a_grasp_that_holds_first_time_has_no_failures() -> None:
    result, _ = _run(FakeScript())
    assert result.outcome.value == "success", result.reason
    assert result.failures == [] and result.summary()["failures"] == []


def test_a_stopped_tactile_stream_is_a_fault_with_a_readable_log(tmp_path: Path) -> None:
    log = tmp_path / "stopped.mcap"
    result, _ = _run(FakeScript(tactile_stops_at_s=2.0), log)
    assert result.outcome.value == "fault"
    assert "stream stopped" in result.reason
    with open_log(log) as lg:
        assert (lg.outcome or {}).get("outcome") == "fault"


def test_a_transport_fault_and_an_interrupt_end_the_trial_safely() -> None:
    result, rig = _run(FakeScript(fault_at_s=3.0))
    assert result.outcome.value == "fault"
    stop = threading.Event()
    stop.set()
    result, rig = _run(FakeScript(), stop=stop)
    assert result.outcome.value == "aborted"


def test_a_log_that_cannot_be_written_mid_trial_stops_the_rig_as_a_fault() -> None:
    """Disk full during the lift: the trial ends as a fault (exit 5), the arm is stopped and the
    hand made safe, and the error names the cause; nothing more is sent to the broken log."""
    from graspctl.control.grasp import GraspController
    from graspctl.errors import RecordingError
    from graspctl.profiles import load_rig
    from graspctl.recording.api import NullRecorder
    from graspctl.trial import run_trial

    class FullDisk(NullRecorder):
        calls = 0

        def joints(self, state: object) -> None:  # type: ignore[override]
            FullDisk.calls += 1
            if FullDisk.calls > 300:  # ~3 s in: the wrap or the lift
                raise RecordingError("/tmp/x.mcap: cannot write the log: No space left on device")

    class Newtons:
        def convert(self, frame: object) -> object:
            from graspctl.frames import FsrForces

            return FsrForces(frame.stamp_ns, {f: 0.0 for f in frame.counts})  # type: ignore[attr-defined]

    profile = load_rig("sim")
    rig = FakeRig(profile, FakeScript())
    with rig:
        result = run_trial(
            rig,
            GraspController(profile.control, profile.hand),
            FullDisk(),
            Newtons(),  # type: ignore[arg-type]
            tick_hz=100.0,
            max_duration_s=30.0,
        )
        assert result.outcome.value == "fault" and result.exit_code == 5
        assert "No space left on device" in result.reason
        z = rig.arm.read_arm().height_m
        rig.clock.wait_until(rig.clock.now_ns() + 500_000_000)
        assert rig.arm.read_arm().height_m == z  # the arm was stopped

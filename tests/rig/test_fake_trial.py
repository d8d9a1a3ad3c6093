"""The whole trial loop (controller, calibration, recorder) on the fake rig: no MuJoCo, seconds.

These pin the loop's behaviour on scripted physics the tests control: a grasp that closes, an
empty hand, a tactile stream that stops, a transport fault, and an interrupt.
"""

from __future__ import annotations

import threading
from pathlib import Path

from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.recording import open_log
from graspctl.rig.base import Rig
from graspctl.rig.factory import RigOptions
from graspctl.rig.fake import FakeRig, FakeScript
from graspctl.session import TrialSetup, open_trial
from graspctl.trial import TrialResult


def _run(
    script: FakeScript, log: Path | None = None, stop: threading.Event | None = None
) -> tuple[TrialResult, FakeRig]:
    made: list[FakeRig] = []

    def factory(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
        made.append(FakeRig(profile, script, seed=options.seed))
        return made[0]

    with open_trial(TrialSetup(log_path=log), rig_factory=factory) as trial:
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
    result, _ = _run(FakeScript(obj=None))
    assert result.outcome.value == "failed_to_close"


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

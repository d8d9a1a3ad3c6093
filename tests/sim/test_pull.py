"""The pull test (``sim.hold_pull_n_per_s``): a growing downward force on the held object, from
a delay after the lift has come to rest, so that drops happen and the slip detector's warning
before them can be measured."""

from __future__ import annotations

from pathlib import Path

import pytest

from graspctl.analysis.scoring import drop_time
from graspctl.batch.plan import single_setting
from graspctl.frames import ArmCommand, ArmMode
from graspctl.profiles import load_object, load_rig
from graspctl.recording import open_log
from graspctl.rig.sim import SimRig
from graspctl.session import TrialSetup, open_trial

TICK = 10_000_000


def test_the_pull_starts_after_the_lift_has_rested_and_grows_at_its_rate() -> None:
    rig = single_setting(load_rig("sim"), ["sim.hold_pull_n_per_s=10", "sim.hold_pull_delay_s=0.2"])
    with SimRig(rig, load_object("bottle"), seed=0) as sim:
        # an empty hand lifted 6 cm: nothing about the object starts the pull, only the arm
        sim.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 0.06, 0.1))
        t, during_lift = 0, []
        while sim.arm.read_arm().velocity_mps > 1e-4 or t < 100_000_000:
            t += TICK
            sim.clock.wait_until(t)
            during_lift.append(sim.pull_force_n())
        assert sim.arm.read_arm().height_m == pytest.approx(0.06, abs=2e-3)
        assert max(during_lift) == 0.0
        rest = t
        sim.clock.wait_until(rest + 150_000_000)  # within the delay
        assert sim.pull_force_n() == 0.0
        sim.clock.wait_until(rest + 700_000_000)
        f1 = sim.pull_force_n()
        sim.clock.wait_until(rest + 1_200_000_000)
        f2 = sim.pull_force_n()
        assert 1.0 < f1 < 6.0
        assert f2 - f1 == pytest.approx(10.0 * 0.5, abs=0.15)  # the rate, one tick's step
    with SimRig(load_rig("sim"), load_object("bottle"), seed=0) as sim:  # the default: none
        sim.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 0.06, 0.1))
        sim.clock.wait_until(3_000_000_000)
        assert sim.pull_force_n() == 0.0


def _trial(log: Path, *settings: str) -> str:
    rig = single_setting(load_rig("sim"), ["control.hold.duration_s=4", *settings])
    setup = TrialSetup(object_name="bottle", seed=3, log_path=log, rig_profile=rig)
    with open_trial(setup) as trial:
        return trial.run().outcome.value


def test_a_strong_pull_drops_a_held_bottle_that_holds_without_it(tmp_path: Path) -> None:
    assert _trial(tmp_path / "still.mcap") == "success"
    assert _trial(tmp_path / "pulled.mcap", "sim.hold_pull_n_per_s=25") == "dropped"
    lg = open_log(tmp_path / "pulled.mcap")
    assert lg.metadata["profile"]["sim"]["hold_pull_n_per_s"] == 25.0
    drop = drop_time(lg.truth())
    hold = [e.stamp_ns for e in lg.events() if e.kind == "phase" and e.detail["phase"] == "hold"]
    assert drop is not None and hold
    # dropped in the hold, after the delay: not in the lift
    assert drop > hold[0] + 1_000_000_000


def test_the_load_cue_fires_under_a_pull_and_the_log_replay_agrees(tmp_path: Path) -> None:
    from graspctl.analysis.params import log_params
    from graspctl.analysis.replay import replay_slip

    log = tmp_path / "drift.mcap"
    _trial(log, "sim.hold_pull_n_per_s=4", "control.slip.drift_threshold=0.5")
    lg = open_log(log)
    evs = lg.events()
    hold = next(e.stamp_ns for e in evs if e.kind == "phase" and e.detail["phase"] == "hold")
    drift = [e for e in evs if e.kind == "slip" and e.detail["channel"] == "drift"]
    assert drift and all(e.stamp_ns > hold for e in drift)
    res = replay_slip(lg, log_params(lg.metadata, str(log)))
    assert res.agrees and res.matched == len([e for e in evs if e.kind == "slip"])

"""The grasp state machine on synthetic frames: whole grasps, limits, faults, properties."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from synthetic import (
    FRAME_NS,
    IDLE_PDC,
    FakePlant,
    FingerScript,
    absent_frame,
    make_frame,
)

from graspctl.control.grasp import (
    ControlOutput,
    FingerStatus,
    GraspController,
    Observation,
    Outcome,
    Phase,
)
from graspctl.control.slip import slip_events, window_slopes
from graspctl.control.tare import channel_value
from graspctl.frames import ArmMode, ArmState, FsrForces, JointState
from graspctl.profiles import ControlParams, HandParams, load_rig

RIG = load_rig("sim")
HAND = RIG.hand


def fast_control(**changes: object) -> ControlParams:
    """The sim profile with a short lift and hold, so a whole grasp takes few ticks, and the
    paper's slip compensation (each tighten the slipping finger's own: no shared share, which
    test_compensation_spread_* turns on)."""
    c = RIG.control
    c = dataclasses.replace(
        c,
        lift=dataclasses.replace(c.lift, height_m=0.03, compensation_spread=0.0),
        hold=dataclasses.replace(c.hold, duration_s=1.0),
    )
    return dataclasses.replace(c, **changes)  # type: ignore[arg-type]


def check_command(out: ControlOutput, hand: HandParams) -> None:
    if out.hand is not None:
        for j, v in out.hand.targets_rad.items():
            lim = hand.joint_limits[j]
            assert math.radians(lim.lower_deg) - 1e-9 <= v <= math.radians(lim.upper_deg) + 1e-9
        for fj in hand.fingers.values():
            if len(fj.wrap_joints) == 2:
                j2, j1 = fj.wrap_joints
                assert out.hand.targets_rad[j1] <= out.hand.targets_rad[j2] + 1e-9
    if out.arm is not None:
        assert math.isfinite(out.arm.target_height_m) and out.arm.speed_mps >= 0


def run(ctrl: GraspController, plant: FakePlant, max_ticks: int = 5000) -> list[ControlOutput]:
    outs = []
    for _ in range(max_ticks):
        out = ctrl.step(plant.observe())
        check_command(out, plant.hand)
        outs.append(out)
        plant.apply(out)
        if ctrl.phase is Phase.DONE:
            break
        plant.advance()
    return outs


def events(outs: list[ControlOutput], kind: str) -> list:
    return [e for o in outs for e in o.events if e.kind == kind]


def good_scripts(**extra: FingerScript) -> dict[str, FingerScript]:
    s = {
        "ff": FingerScript(fsr_block_deg=30, tip_block_deg=60),
        "mf": FingerScript(fsr_block_deg=40, tip_block_deg=50),
        "rf": FingerScript(fsr_block_deg=50, tip_block_deg=70),
        "lf": FingerScript(),  # never touches: contact_limit, then wrap_limit
        "th": FingerScript(fsr_block_deg=10, tip_block_deg=40),
    }
    s.update(extra)
    return s


def test_whole_grasp_success_finger_by_finger() -> None:
    ctrl = GraspController(fast_control(), HAND)
    outs = run(ctrl, FakePlant(HAND, good_scripts()))
    final = outs[-1].state
    assert final.phase is Phase.DONE and final.outcome is Outcome.SUCCESS
    phases = [e.detail["phase"] for e in events(outs, "phase")]
    assert phases == ["tare", "contact", "wrap", "lift", "hold", "done"]
    # Contact arrives finger by finger, in the order of the surfaces' angles.
    fsr = events(outs, "fsr_contact")
    assert [e.finger for e in fsr] == ["th", "ff", "mf", "rf"]
    assert len({e.stamp_ns for e in fsr}) == 4
    lim = events(outs, "contact_limit")
    assert [e.finger for e in lim] == ["lf"] and lim[0].detail["reason"] == "limit"
    assert {e.finger for e in events(outs, "tip_contact")} == {"ff", "mf", "rf", "th"}
    assert [e.finger for e in events(outs, "wrap_limit")] == ["lf"]
    f = final.fingers
    assert f["lf"].status is FingerStatus.WRAP_LIMIT
    assert f["ff"].status is FingerStatus.TIP_CONTACT
    # Pre-grasp: the thumb's base to its profile angle, fingers extended.
    first = outs[0].hand
    assert first is not None
    assert first.targets_rad["rh_THJ4"] == pytest.approx(math.radians(70))
    assert first.targets_rad["rh_FFJ3"] == 0.0
    assert outs[0].arm is not None and outs[0].arm.mode is ArmMode.HOLD
    # The arm moved up during the lift.
    moves = [o.arm for o in outs if o.arm is not None and o.arm.mode is ArmMode.MOVE]
    assert moves and moves[0].target_height_m == pytest.approx(0.03)
    assert final.baseline is not None and set(final.baseline) == set(HAND.fingers)
    json.dumps(final.to_dict())
    json.dumps([e.to_dict() for o in outs for e in o.events])


def test_tip_stop_thumb_stops_on_its_tip_and_grips_with_the_squeeze() -> None:
    """A tip_stop digit whose tip meets the object off its FSR pad stops there (contact_limit,
    reason tip) at one step of lead, then grips with the wrap's squeeze lead."""
    assert HAND.fingers["th"].tip_stop
    ctrl = GraspController(fast_control(), HAND)
    th = FingerScript(tip_on_contact_deg=20, tip_block_deg=0)
    outs = run(ctrl, FakePlant(HAND, good_scripts(th=th)))
    lim = [e for e in events(outs, "contact_limit") if e.finger == "th"]
    assert len(lim) == 1 and lim[0].detail["reason"] == "tip"
    assert lim[0].detail["joint_deg"] == pytest.approx(20, abs=0.6)
    assert not [e for e in events(outs, "fsr_contact") if e.finger == "th"]
    j = HAND.fingers["th"].contact_joint
    cp, wp = RIG.control.contact, RIG.control.wrap
    stop = next(
        o for o in outs if any(e.kind == "contact_limit" and e.finger == "th" for e in o.events)
    )
    assert stop.hand is not None
    assert stop.hand.targets_rad[j] <= math.radians(20 + cp.step_deg) + 1e-6
    wrap = next(o for o in outs if o.state.phase is Phase.WRAP)
    assert wrap.hand is not None
    assert wrap.hand.targets_rad[j] == pytest.approx(math.radians(20 + wp.squeeze_deg), abs=1e-3)
    # A digit without tip_stop keeps flexing through a tip touch until its pad or its limit.
    hand = dataclasses.replace(
        HAND,
        fingers={**HAND.fingers, "th": dataclasses.replace(HAND.fingers["th"], tip_stop=False)},
    )
    outs = run(GraspController(fast_control(), hand), FakePlant(hand, good_scripts(th=th)))
    assert not [
        e for e in events(outs, "contact_limit") if e.finger == "th" and e.detail["reason"] == "tip"
    ]


def test_lead_bounds_blocked_finger() -> None:
    """A blocked finger's targets never lead the measured joint by more than max_lead_deg."""
    ctrl = GraspController(fast_control(), HAND)
    plant = FakePlant(HAND, good_scripts())
    lead = math.radians(RIG.control.safety.max_lead_deg)
    for _ in range(2000):
        obs = plant.observe()
        out = ctrl.step(obs)
        plant.apply(out)
        if ctrl.phase in (Phase.CONTACT, Phase.WRAP, Phase.LIFT, Phase.HOLD):
            for fs in out.state.fingers.values():
                assert fs.j0_target_rad <= fs.j0_measured_rad + lead + 1e-9
        if ctrl.phase is Phase.DONE:
            break
        plant.advance()


def test_slip_during_lift_triggers_tighten() -> None:
    c = fast_control()
    c = dataclasses.replace(c, wrap=dataclasses.replace(c.wrap, squeeze_deg=3.0))
    scripts = good_scripts(
        ff=FingerScript(fsr_block_deg=30, tip_block_deg=60, slip_at_height_m=0.01)
    )
    ctrl = GraspController(c, HAND)
    outs = run(ctrl, FakePlant(HAND, scripts))
    slips = events(outs, "slip")
    tight = events(outs, "tighten")
    assert slips and all(e.finger == "ff" for e in slips)
    assert tight and tight[0].finger == "ff"
    lift_start = outs[-1].state.lift_started_ns
    assert lift_start is not None
    # Slip events name whole windows counted from the lift start (timestamps, not samples).
    w = int(round(c.slip.window_s * 1e9))
    for e in slips:
        assert (e.detail["window_start_ns"] - lift_start) % w == 0
    # Algorithm 2: step grows with |delta| / threshold, capped.
    for s_ev, t_ev in zip(slips, tight, strict=False):
        want = min(
            c.lift.compensation_gain_deg * abs(s_ev.detail["delta"]) / c.slip.threshold,
            c.lift.compensation_max_step_deg,
        )
        assert t_ev.detail["requested_deg"] == pytest.approx(want)
    assert outs[-1].state.fingers["ff"].n_tightens == len(tight)
    assert outs[-1].state.outcome is Outcome.SUCCESS


def test_slip_replay_from_log_matches_controller() -> None:
    """What analysis does with a log gives the controller's own slip events (the contract)."""
    c = fast_control()
    c = dataclasses.replace(c, wrap=dataclasses.replace(c.wrap, squeeze_deg=3.0))
    scripts = good_scripts(
        ff=FingerScript(fsr_block_deg=30, tip_block_deg=60, slip_at_height_m=0.01)
    )
    plant = FakePlant(HAND, scripts)
    log = []
    ctrl = GraspController(c, HAND)
    outs = []
    for _ in range(5000):
        obs = plant.observe()
        log.extend(obs.biotac)
        out = ctrl.step(obs)
        outs.append(out)
        plant.apply(out)
        if ctrl.phase is Phase.DONE:
            break
        plant.advance()
    st_ = outs[-1].state
    assert st_.lift_started_ns is not None and st_.baseline is not None
    frames = [f for f in log if f.finger == "ff" and f.stamp_ns >= st_.lift_started_ns]
    t, x = channel_value(frames, st_.baseline["ff"], c.slip.channel, c.tare)
    w = window_slopes(t, x, c.slip.window_s, c.slip.min_samples, st_.lift_started_ns)
    replay = slip_events(
        w,
        c.slip.threshold,
        "ff",
        c.slip.channel,
        c.slip.window_s,
        c.slip.direction,
        c.slip.confirm_windows,
        c.slip.confirm_slope,
    )
    online = [e for e in events(outs, "slip") if e.finger == "ff"]
    assert online
    replay = [e for e in replay if e.stamp_ns <= outs[-1].state.stamp_ns]
    assert [(e.window_start_ns, e.delta) for e in replay] == [
        (e.detail["window_start_ns"], e.detail["delta"]) for e in online
    ]


def test_force_ceiling_blocks_tighten() -> None:
    c = fast_control()
    c = dataclasses.replace(
        c,
        wrap=dataclasses.replace(c.wrap, squeeze_deg=3.0),
        safety=dataclasses.replace(c.safety, force_ceiling_n=0.2),  # FSR already above it
    )
    scripts = good_scripts(
        ff=FingerScript(fsr_block_deg=30, tip_block_deg=60, slip_at_height_m=0.01)
    )
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    assert events(outs, "slip")
    assert events(outs, "force_ceiling")
    assert not [e for e in events(outs, "tighten") if e.finger == "ff"]


def test_too_few_contacts_failed_to_close() -> None:
    scripts = {f: FingerScript() for f in HAND.fingers}
    scripts["ff"] = FingerScript(fsr_block_deg=30, tip_block_deg=60)
    outs = run(GraspController(with_retries(0), HAND), FakePlant(HAND, scripts))
    final = outs[-1].state
    assert final.outcome is Outcome.FAILED_TO_CLOSE
    assert not [o for o in outs if o.arm is not None and o.arm.mode is ArmMode.MOVE]
    assert len(events(outs, "wrap_limit")) == 4
    # With re-grasps: every attempt fails the same way, then FAILED_TO_CLOSE as before.
    outs = run(GraspController(with_retries(2), HAND), FakePlant(HAND, scripts))
    assert outs[-1].state.outcome is Outcome.FAILED_TO_CLOSE and outs[-1].state.attempt == 3
    checks = [(e.detail["check"], e.detail["action"]) for e in events(outs, "grasp_failure")]
    assert checks == [("no_contact", "retry")] * 2 + [("no_contact", "none")]


def test_absent_sensor_faults_mid_grasp() -> None:
    scripts = good_scripts(
        mf=FingerScript(fsr_block_deg=40, tip_block_deg=50, absent_at_ns=int(1.5e9))
    )
    outs = run(GraspController(fast_control(), HAND), FakePlant(HAND, scripts))
    last = outs[-1]
    assert last.state.outcome is Outcome.FAULT
    assert last.arm is not None and last.arm.mode is ArmMode.STOP
    assert last.hand is None
    fault = events(outs, "fault")
    assert fault and fault[0].finger == "mf" and "absent" in str(fault[0].detail["reason"])
    assert last.state.fingers["mf"].status is FingerStatus.ABSENT


def test_absent_sensor_during_tare_faults() -> None:
    scripts = good_scripts(th=FingerScript(absent_at_ns=0))
    outs = run(GraspController(fast_control(), HAND), FakePlant(HAND, scripts))
    assert outs[-1].state.outcome is Outcome.FAULT
    assert outs[-1].state.baseline is None


def test_tare_refused_when_noisy() -> None:
    plant = FakePlant(HAND, good_scripts(), noise_counts=60.0)
    outs = run(GraspController(fast_control(), HAND), plant)
    assert outs[-1].state.outcome is Outcome.FAULT
    assert "tare refused" in str(outs[-1].state.reason)


def test_dropped_when_contact_lost_in_hold() -> None:
    """A slip larger than the compensation can follow (the lead is capped at max_lead_deg):
    the tips lose contact and the sensors' verdict is DROPPED."""
    scripts = {f: FingerScript() for f in HAND.fingers}
    for f in ("ff", "th"):
        scripts[f] = FingerScript(tip_block_deg=60, slip_at_height_m=0.02, slip_duration_s=2.0)
    outs = run(GraspController(fast_control(), HAND), FakePlant(HAND, scripts))
    assert events(outs, "tighten")
    final = outs[-1].state
    assert final.outcome is Outcome.DROPPED
    assert all(fs.s < RIG.control.wrap.tau_termination for fs in final.fingers.values())


def test_abort_and_after_done() -> None:
    ctrl = GraspController(fast_control(), HAND)
    plant = FakePlant(HAND, good_scripts())
    for _ in range(80):
        plant.apply(ctrl.step(plant.observe()))
        plant.advance()
    out = ctrl.abort(plant.t_ns, "operator pressed Ctrl-C")
    assert out.state.outcome is Outcome.ABORTED and out.state.phase is Phase.DONE
    assert out.arm is not None and out.arm.mode is ArmMode.STOP and out.hand is None
    assert [e.kind for e in out.events] == ["phase", "outcome"]
    later = ctrl.step(plant.observe())
    assert later.hand is None and later.arm is None and later.state.outcome is Outcome.ABORTED
    out = ctrl.fault(plant.t_ns, "late fault")
    assert out.arm is not None and out.arm.mode is ArmMode.STOP
    assert out.state.outcome is Outcome.ABORTED  # the first verdict stands


def test_fault_from_outside() -> None:
    ctrl = GraspController(fast_control(), HAND)
    out = ctrl.fault(5, "serial port vanished")
    assert out.state.outcome is Outcome.FAULT and out.state.reason == "serial port vanished"
    assert [e.kind for e in out.events] == ["fault", "phase", "outcome"]


def test_tare_timeout_when_a_finger_is_silent() -> None:
    ctrl = GraspController(fast_control(), HAND)
    plant = FakePlant(HAND, good_scripts())
    for _ in range(2000):
        obs = plant.observe()
        obs = dataclasses.replace(obs, biotac=[f for f in obs.biotac if f.finger != "rf"])
        out = ctrl.step(obs)
        if ctrl.phase is Phase.DONE:
            break
        plant.apply(out)
        plant.advance()
    assert out.state.outcome is Outcome.FAULT and "rf: 0" in str(out.state.reason)


def test_constructor_does_no_work_and_first_step_pregrasp() -> None:
    ctrl = GraspController(RIG.control, HAND)
    assert ctrl.phase is Phase.PREGRASP and ctrl.outcome is None
    shadow = load_rig("shadow")
    GraspController(shadow.control, shadow.hand)


# ---------------------------------------------------------------------- property tests ---

JOINTS = sorted(HAND.joint_limits)


def _small_control() -> ControlParams:
    c = RIG.control
    return dataclasses.replace(
        c,
        settle_s=0.0,
        tare=dataclasses.replace(c.tare, samples=5, max_spread_counts=4000, max_offset_counts=4000),
        contact=dataclasses.replace(c.contact, step_deg=5.0, timeout_s=0.3),
        wrap=dataclasses.replace(c.wrap, theta_max_deg=10.0, timeout_s=0.3),
        lift=dataclasses.replace(c.lift, height_m=0.01, compensation_max_step_deg=45.0),
        hold=dataclasses.replace(c.hold, duration_s=0.2, min_fingers_in_contact=1),
        slip=dataclasses.replace(c.slip, window_s=0.02, min_samples=2, threshold=0.0),
    )


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_ticks=st.integers(1, 300),
    lag=st.floats(0, 1),
    kick_rad=st.floats(0, 0.5),
    press_counts=st.floats(0, 800),
    fsr_n=st.floats(0, 30),
)
def test_commands_always_within_limits(
    seed: int, n_ticks: int, lag: float, kick_rad: float, press_counts: float, fsr_n: float
) -> None:
    """For any sensor/joint sequence: targets within limits, J1 <= J2, arm commands sane.

    Hypothesis picks the character of the sequence; a seeded RNG draws its ticks (long
    sequences reach every phase without oversized examples).
    """
    rng = np.random.default_rng(seed)
    c = _small_control()
    ctrl = GraspController(c, HAND)
    fingers = list(HAND.fingers)
    meas = dict.fromkeys(JOINTS, 0.0)
    targets = dict(meas)
    t = 0
    height = 0.0
    first_height: float | None = None
    for _ in range(n_ticks):
        frames = []
        for i in range(int(rng.integers(0, 4))):
            for f in fingers:
                pdc = IDLE_PDC + rng.normal(0, 3) + press_counts * rng.random() * (t > 2e8)
                frames.append(make_frame(f, t + i * 1_000_000, int(pdc)))
        t += 3 * FRAME_NS
        height += float(rng.uniform(0, 0.004))
        first_height = height if first_height is None else first_height
        forces = {f: float(fsr_n * rng.random()) for f in fingers}
        obs = Observation(
            stamp_ns=t,
            biotac=frames,
            fsr=FsrForces(t, forces),
            joints=JointState(t, dict(meas)),
            arm=ArmState(t, height),
        )
        out = ctrl.step(obs)
        check_command(out, HAND)
        if out.hand is not None:
            targets.update(out.hand.targets_rad)
        for j in JOINTS:
            meas[j] += lag * (targets[j] - meas[j]) + float(rng.uniform(-kick_rad, kick_rad))
        if out.arm is not None and out.arm.mode is ArmMode.MOVE:
            assert 0 < out.arm.speed_mps <= c.lift.speed_mps
            # Up to the lift height, or (a re-grasp's release) back down to the start.
            assert out.arm.target_height_m in (
                pytest.approx(first_height + c.lift.height_m),
                pytest.approx(first_height),
            )
        lead = math.radians(c.safety.max_lead_deg)
        for fs in out.state.fingers.values():
            assert 0.0 <= fs.s <= 1.0
            if ctrl.phase not in (Phase.PREGRASP, Phase.TARE):
                assert fs.j0_target_rad <= max(fs.j0_measured_rad + lead, 0.0) + 1e-9
        assert out.state.outcome is not Outcome.ABORTED


def test_absent_frame_in_any_phase_faults() -> None:
    for n_ticks in (1, 30, 70, 200):
        ctrl = GraspController(fast_control(), HAND)
        plant = FakePlant(HAND, good_scripts())
        for _ in range(n_ticks):
            plant.apply(ctrl.step(plant.observe()))
            plant.advance()
        obs = plant.observe()
        obs = dataclasses.replace(obs, biotac=[*obs.biotac, absent_frame("lf", obs.stamp_ns)])
        out = ctrl.step(obs)
        assert out.state.outcome is Outcome.FAULT, n_ticks
        assert out.arm is not None and out.arm.mode is ArmMode.STOP


def test_missing_fsr_reading_faults() -> None:
    ctrl = GraspController(fast_control(), HAND)
    plant = FakePlant(HAND, good_scripts())
    obs = plant.observe()
    assert obs.fsr is not None
    forces = {f: v for f, v in obs.fsr.force_n.items() if f != "th"}
    out = ctrl.step(dataclasses.replace(obs, fsr=FsrForces(obs.stamp_ns, forces)))
    assert out.state.outcome is Outcome.FAULT and "FSR th" in str(out.state.reason)


def test_idle_pdc_reads_no_contact_after_tare() -> None:
    ctrl = GraspController(fast_control(), HAND)
    plant = FakePlant(HAND, good_scripts())
    while ctrl.phase is not Phase.CONTACT:
        plant.apply(ctrl.step(plant.observe()))
        plant.advance()
    out = ctrl.step(plant.observe())
    assert all(fs.s < 0.05 for fs in out.state.fingers.values())
    assert abs(out.state.baseline["ff"].pdc_mean - IDLE_PDC) < 3  # type: ignore[index]
    assert np.all(np.isfinite(out.state.baseline["ff"].electrodes_mean))  # type: ignore[index]


# ------------------------------------------------------ failures from touch, re-grasps ---


def with_retries(retries: int, **changes: object) -> ControlParams:
    c = fast_control(**changes)
    return dataclasses.replace(c, recovery=dataclasses.replace(c.recovery, retries=retries))


def lifting(height_m: float, retries: int = 1) -> ControlParams:
    """``retries`` re-grasps (one by default), and a lift of ``height_m``."""
    c = with_retries(retries)
    return dataclasses.replace(c, lift=dataclasses.replace(c.lift, height_m=height_m))


def fading_grip(at_height_m: float, duration_s: float) -> dict[str, FingerScript]:
    """The good grasp on the first, middle and ring fingers and the thumb (pads at 30 deg, tips
    at 60), each contact fading at 4000 counts/s for ``duration_s`` once the arm is
    ``at_height_m`` up (the object staying on the table, or a grip settling)."""
    fade = FingerScript(
        fsr_block_deg=30,
        tip_block_deg=60,
        slip_at_height_m=at_height_m,
        slip_counts_per_s=4000.0,
        slip_duration_s=duration_s,
    )
    return good_scripts(ff=fade, mf=fade, rf=fade, th=fade)


def lost_grip(at_height_m: float) -> dict[str, FingerScript]:
    """The good grasp on the first, middle and ring fingers and the thumb, every pad and tip
    touching nothing from ``at_height_m`` up (fingers that slid up an object left on the
    table)."""
    lost = FingerScript(fsr_block_deg=30, tip_block_deg=60, lost_at_height_m=at_height_m)
    return good_scripts(ff=lost, mf=lost, rf=lost, th=lost)


def empty_fist_scripts() -> dict[str, FingerScript]:
    """No object: the fingers flex J3 to its limit (no pad contact) and curl until their tips
    meet the palm at J0 = 150 deg; the thumb touches nothing."""
    s = {f: FingerScript(tip_block_deg=150) for f in ("ff", "mf", "rf", "lf")}
    s["th"] = FingerScript()
    return s


def test_empty_fist_is_recognised_and_regrasped_a_bounded_number_of_times() -> None:
    ctrl = GraspController(with_retries(1), HAND)
    outs = run(ctrl, FakePlant(HAND, empty_fist_scripts()))
    limits = events(outs, "limit_without_pad")
    assert {e.finger for e in limits} == {"ff", "mf", "rf", "lf", "th"}
    fails = events(outs, "grasp_failure")
    # Both attempts are recognised; only the first (of 1 retry) acts on it.
    assert [(e.detail["check"], e.detail["action"]) for e in fails] == [
        ("empty_fist", "retry"),
        ("empty_fist", "none"),
    ]
    assert "unconfirmed tips: ff, mf, rf, lf" in str(fails[0].detail["reason"])
    phases = [e.detail["phase"] for e in events(outs, "phase")]
    assert phases[:6] == ["tare", "contact", "wrap", "release", "contact", "wrap"]
    assert [e.detail["attempt"] for e in events(outs, "retry")] == [2]
    # The release opened the hand (pre-grasp pose) before the second attempt.
    rel = next(i for i, o in enumerate(outs) if o.state.phase is Phase.RELEASE)
    hand = outs[rel].hand
    assert hand is not None and hand.targets_rad["rh_FFJ3"] == 0.0
    assert outs[-1].state.attempt == 2


def test_retries_zero_logs_the_failure_and_keeps_the_papers_behaviour() -> None:
    outs = run(GraspController(with_retries(0), HAND), FakePlant(HAND, empty_fist_scripts()))
    fails = events(outs, "grasp_failure")
    assert [(e.detail["check"], e.detail["action"]) for e in fails] == [("empty_fist", "none")]
    phases = [e.detail["phase"] for e in events(outs, "phase")]
    assert "release" not in phases and "lift" in phases  # the paper lifts the empty fist
    assert outs[-1].state.attempt == 1


def test_a_real_grasp_raises_no_failure() -> None:
    """The good grasp (pads on three fingers and the thumb, the little finger missing)."""
    outs = run(GraspController(with_retries(2), HAND), FakePlant(HAND, good_scripts()))
    assert [e.finger for e in events(outs, "limit_without_pad")] == ["lf"]
    assert events(outs, "grasp_failure") == []
    assert outs[-1].state.outcome is Outcome.SUCCESS and outs[-1].state.attempt == 1


def test_object_not_coming_up_with_the_arm_is_recognised_and_regrasped() -> None:
    """Every contact fades as the arm rises from 1 cm: the object stayed on the table."""
    fade = {"slip_at_height_m": 0.01, "slip_counts_per_s": 4000.0, "slip_duration_s": 1.0}
    scripts = good_scripts(
        ff=FingerScript(fsr_block_deg=30, tip_block_deg=60, **fade),  # type: ignore[arg-type]
        mf=FingerScript(fsr_block_deg=40, tip_block_deg=50, **fade),  # type: ignore[arg-type]
        rf=FingerScript(fsr_block_deg=50, tip_block_deg=70, **fade),  # type: ignore[arg-type]
        th=FingerScript(fsr_block_deg=10, tip_block_deg=40, **fade),  # type: ignore[arg-type]
    )
    c = with_retries(1)
    c = dataclasses.replace(c, lift=dataclasses.replace(c.lift, height_m=0.04))
    ctrl = GraspController(c, HAND)
    outs = run(ctrl, FakePlant(HAND, scripts))
    fails = events(outs, "grasp_failure")
    assert [(e.detail["check"], e.detail["action"]) for e in fails] == [
        ("not_lifted", "retry"),
        ("not_lifted", "none"),
    ]
    # Recognised once the arm had risen lift_check_m, not before.
    first = next(o for o in outs if any(e.kind == "grasp_failure" for e in o.events))
    i = outs.index(first)
    assert outs[i].state.arm_target_m == pytest.approx(0.0)  # release: arm back to its start
    phases = [e.detail["phase"] for e in events(outs, "phase")]
    assert phases[:7] == ["tare", "contact", "wrap", "lift", "release", "contact", "wrap"]
    # The arm went down again before the second attempt.
    downs = [o.arm for o in outs if o.arm is not None and o.arm.mode is ArmMode.MOVE]
    assert any(a.target_height_m == pytest.approx(0.0) for a in downs)


@dataclasses.dataclass
class BlockedArmPlant(FakePlant):
    """The arm cannot come lower than ``floor_m`` once it has risen: what fell from the hand
    lies under it."""

    floor_m: float = 0.004
    risen: bool = False

    def advance(self) -> None:
        super().advance()
        self.risen = self.risen or self.height_m > self.floor_m
        if self.risen:
            self.height_m = max(self.height_m, self.floor_m)


def test_a_release_whose_arm_is_blocked_above_its_start_goes_on_to_the_next_attempt() -> None:
    """The failed lift's object lies under the hand: the arm stops 4 mm above its start and
    never gets within the lift tolerance. The release waits release_s with no descent, logs
    release_blocked and starts the next attempt there (it waited for the trial's timeout)."""
    scripts = fading_grip(at_height_m=0.01, duration_s=1.0)
    c = lifting(0.04)
    assert c.lift.height_tolerance_m < 0.004
    outs = run(GraspController(c, HAND), BlockedArmPlant(HAND, scripts))
    blocked = events(outs, "release_blocked")
    assert len(blocked) == 1 and blocked[0].detail["arm_height_m"] == pytest.approx(0.004)
    phases = [e.detail["phase"] for e in events(outs, "phase")]
    assert phases[:7] == ["tare", "contact", "wrap", "lift", "release", "contact", "wrap"]
    assert outs[-1].state.attempt == 2 and outs[-1].state.phase is Phase.DONE
    # It waited release_s after the arm's last descent, not less.
    i_rel = next(i for i, o in enumerate(outs) if o.state.phase is Phase.RELEASE)
    i_blk = next(
        i for i, o in enumerate(outs) if any(e.kind == "release_blocked" for e in o.events)
    )
    assert (i_blk - i_rel) * FRAME_NS * 1e-9 >= c.recovery.release_s


def test_a_release_that_reaches_its_start_is_not_blocked() -> None:
    scripts = fading_grip(at_height_m=0.01, duration_s=1.0)
    c = lifting(0.04)
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    assert events(outs, "release_blocked") == []
    assert [e.detail["attempt"] for e in events(outs, "retry")] == [2]


def test_object_lost_higher_up_in_the_lift_is_recognised_too() -> None:
    """Contacts and load hold past lift_check_m; every pad and tip loses the object at 5 cm
    (fingers that slid up a tall object left on the table): recognised during the lift, not
    first at the end of the hold."""
    c = lifting(0.08)
    assert c.recovery.lift_check_m < 0.05
    outs = run(GraspController(c, HAND), FakePlant(HAND, lost_grip(0.05)))
    fails = events(outs, "grasp_failure")
    assert [(e.detail["check"], e.detail["action"]) for e in fails][:1] == [("not_lifted", "retry")]
    assert "lost on the way up" in str(fails[0].detail["reason"]), fails[0].detail["reason"]
    assert "after 5." in str(fails[0].detail["reason"]), fails[0].detail["reason"]


def test_a_drop_after_a_failure_with_no_regrasp_left_names_that_failure() -> None:
    """Every pad and tip loses the object at 3 cm and none is left to re-grasp: the paper's
    behaviour lifts and holds the empty hand, and the verdict says what happened before the
    hold, not only that nothing was in the hand after it."""
    outs = run(GraspController(lifting(0.06, retries=0), HAND), FakePlant(HAND, lost_grip(0.03)))
    fails = events(outs, "grasp_failure")
    assert [(e.detail["check"], e.detail["action"]) for e in fails] == [("not_lifted", "none")]
    (verdict,) = events(outs, "outcome")
    assert verdict.detail["outcome"] == "dropped"
    reason = str(verdict.detail["reason"])
    assert reason.startswith("0 finger(s) in contact after the hold, 2 needed; "), reason
    assert reason.endswith("earlier, with no re-grasp left: " + str(fails[0].detail["reason"]))


def test_a_load_dip_after_the_lift_check_is_not_a_failure() -> None:
    """Past lift_check_m only lost contacts count: a grip whose load falls for a moment (the
    fingers settling) while every finger stays on the object is carried on up."""
    scripts = fading_grip(at_height_m=0.03, duration_s=0.2)
    c = lifting(0.06)
    assert c.recovery.lift_check_m < 0.03
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    assert [e.detail["check"] for e in events(outs, "grasp_failure")] == []
    assert "hold" in [e.detail["phase"] for e in events(outs, "phase")]


@pytest.mark.parametrize("refractory_s", [0.0, 0.5])
def test_a_slip_just_after_another_fingers_tighten_is_logged_not_compensated(
    refractory_s: float,
) -> None:
    """lift.compensation_refractory_s: after one finger tightens, the others' slip events for
    that long are logged (slip, compensation_skipped) without a tighten; the finger that
    tightened may tighten again; 0 compensates every event (the paper)."""
    c = fast_control()
    c = dataclasses.replace(
        c,
        wrap=dataclasses.replace(c.wrap, squeeze_deg=3.0),
        lift=dataclasses.replace(c.lift, compensation_refractory_s=refractory_s),
    )
    scripts = good_scripts(
        ff=FingerScript(fsr_block_deg=30, tip_block_deg=60, slip_at_height_m=0.01),
        mf=FingerScript(fsr_block_deg=40, tip_block_deg=50, slip_at_height_m=0.01),
    )
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    slips, tight = events(outs, "slip"), events(outs, "tighten")
    skipped = events(outs, "compensation_skipped")
    assert {e.finger for e in slips} == {"ff", "mf"}
    if refractory_s == 0:
        assert skipped == [] and len(tight) == len(slips)
        return
    assert skipped and len(tight) + len(skipped) == len(slips)
    window = int(refractory_s * 1e9)
    for s in skipped:
        before = [t for t in tight if t.stamp_ns <= s.stamp_ns]
        last = max(before, key=lambda t: t.stamp_ns)
        assert last.finger != s.finger and s.stamp_ns - last.stamp_ns < window
        assert s.detail == {"reason": "refractory", "after": last.finger}
    # a tighten never follows another finger's within the window
    for a, b in zip(tight, tight[1:], strict=False):
        assert b.finger == a.finger or b.stamp_ns - a.stamp_ns >= window


def test_an_empty_hand_is_not_regrasped_from_the_same_pose() -> None:
    # No finger touches anything: every contact joint goes to its limit with nothing met.
    scripts = {f: FingerScript() for f in HAND.fingers}
    outs = run(GraspController(with_retries(2), HAND), FakePlant(HAND, scripts))
    final = outs[-1].state
    assert final.outcome is Outcome.FAILED_TO_CLOSE and final.attempt == 1
    assert "no re-grasp" in (final.reason or "")
    checks = [(e.detail["check"], e.detail["action"]) for e in events(outs, "grasp_failure")]
    assert checks == [("no_contact", "none")]
    # retry_empty: the re-grasps happen, and each closes on the same empty space.
    c = with_retries(2)
    c = dataclasses.replace(c, recovery=dataclasses.replace(c.recovery, retry_empty=True))
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    assert outs[-1].state.attempt == 3
    checks = [(e.detail["check"], e.detail["action"]) for e in events(outs, "grasp_failure")]
    assert checks == [("no_contact", "retry")] * 2 + [("no_contact", "none")]


def test_compensation_spread_shares_each_tighten_with_the_watched_fingers() -> None:
    scripts = good_scripts(
        ff=FingerScript(fsr_block_deg=30, tip_block_deg=60, slip_at_height_m=0.01)
    )
    c = fast_control()
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    assert events(outs, "tighten")
    assert not [e for e in events(outs, "tighten") if "spread_from" in e.detail]  # the paper's
    c = dataclasses.replace(c, lift=dataclasses.replace(c.lift, compensation_spread=0.5))
    outs = run(GraspController(c, HAND), FakePlant(HAND, scripts))
    watched = str(events(outs, "slip_watch")[0].detail["fingers"]).split(",")
    tight = events(outs, "tighten")
    own = [e for e in tight if "spread_from" not in e.detail]
    assert own
    for t in sorted({o.stamp_ns for o in own}):
        mine = [o for o in own if o.stamp_ns == t]
        shared = [e for e in tight if "spread_from" in e.detail and e.stamp_ns == t]
        # every other watched finger takes half the tick's largest step, once; none unwatched
        moved = {o.finger for o in mine if o.finger != "th"}
        if not moved:  # the thumb's tighten is its own
            assert not shared
            continue
        # the fingers' tightens are shared by the other watched fingers, never the thumb
        assert sorted(e.finger for e in shared) == sorted(set(watched) - moved - {"th"})
        big = max(float(o.detail["requested_deg"]) for o in mine if o.finger != "th")
        for e in shared:
            assert e.detail["requested_deg"] == pytest.approx(0.5 * big)
            assert float(e.detail["applied_deg"]) <= float(e.detail["requested_deg"]) + 1e-9
            assert set(str(e.detail["spread_from"]).split(",")) == moved


def test_the_grip_settles_before_the_lift_for_wrap_settle_s() -> None:
    def closing(settle: float) -> tuple[int, int, list[ControlOutput]]:
        c = fast_control()
        c = dataclasses.replace(c, wrap=dataclasses.replace(c.wrap, settle_s=settle))
        outs = run(GraspController(c, HAND), FakePlant(HAND, good_scripts()))
        assert outs[-1].state.outcome is Outcome.SUCCESS
        stops = [e.stamp_ns for k in ("tip_contact", "wrap_limit") for e in events(outs, k)]
        lift = next(e.stamp_ns for e in events(outs, "phase") if e.detail["phase"] == "lift")
        return max(stops), lift, outs

    last, lift, _ = closing(0.0)
    assert lift == last  # the paper's: the lift starts in the tick the last finger stops
    last, lift, outs = closing(0.25)
    assert lift - last == 250_000_000
    # meanwhile the arm holds and nothing else happens
    between = [o for o in outs if last < o.state.stamp_ns < lift]
    assert between and all(o.arm is not None and o.arm.mode is ArmMode.HOLD for o in between)
    assert all(o.state.phase is Phase.WRAP and not o.events for o in between)

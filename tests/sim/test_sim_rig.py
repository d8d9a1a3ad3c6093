"""The simulated rig, on the real MuJoCo simulator, seeded, a few simulated seconds per test."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from graspctl.errors import RigError, SafetyError, SensorAbsentError
from graspctl.frames import (
    FINGERS,
    N_ELECTRODES,
    SHADOW_ABSENT_PDC,
    ArmCommand,
    ArmMode,
    HandCommand,
)
from graspctl.profiles import list_profiles, load_object, load_rig
from graspctl.rig.base import Arm, FsrPads, Hand, RigClock, TactileSensors, TruthSource
from graspctl.rig.sim import SimRig
from graspctl.rig.sim.placement import presented_yaw, sample_placement
from graspctl.rig.sim.scripted import ScriptParams, run_scripted

TICK = 10_000_000


@pytest.fixture(scope="module")
def rig_profile():  # type: ignore[no-untyped-def]
    return load_rig("sim")


@pytest.fixture(scope="module")
def bottle():  # type: ignore[no-untyped-def]
    return load_object("bottle")


@pytest.fixture(scope="module")
def closed_bottle(rig_profile, bottle):  # type: ignore[no-untyped-def]
    """A scripted close on the bottle (seed 0): frames before and after, and the result."""
    rig = SimRig(rig_profile, bottle, seed=0)
    with rig:
        res = run_scripted(rig, ScriptParams(), until="close")
    return res


def _run(rig: SimRig, seconds: float) -> tuple[list, list, list]:
    bt, fs, tr = [], [], []
    t = rig.clock.now_ns()
    for _ in range(int(round(seconds / 0.01))):
        t += TICK
        rig.clock.wait_until(t)
        bt += rig.tactile.read_biotac()
        fs += rig.fsr.read_fsr()
        tr += rig.truth.read_truth()
    return bt, fs, tr


# ------------------------------------------------------------------------------ contract ---


def test_implements_the_rig_protocols(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    rig = SimRig(rig_profile, bottle, seed=0)
    assert isinstance(rig.clock, RigClock)
    assert isinstance(rig.hand, Hand)
    assert isinstance(rig.arm, Arm)
    assert isinstance(rig.tactile, TactileSensors)
    assert isinstance(rig.fsr, FsrPads)
    assert isinstance(rig.truth, TruthSource)
    assert rig.reference is None
    # The constructor did no work: nothing can be read before connect().
    with pytest.raises(RigError):
        rig.clock.now_ns()
    rig.close()
    rig.close()  # safe twice
    rig.arm.stop()  # safe at any time
    rig.hand.make_safe()


def test_wait_until_advances_time_and_sensors_at_their_rates(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=0) as rig:
        assert rig.clock.now_ns() == 0
        bt, fs, tr = _run(rig, 0.5)
        assert rig.clock.now_ns() == 500_000_000
        sim = rig_profile.sim
        assert len(fs) == pytest.approx(0.5 * sim.fsr_rate_hz, abs=1)
        assert len(bt) == pytest.approx(0.5 * sim.biotac_rate_hz * len(FINGERS), abs=len(FINGERS))
        assert len(tr) == pytest.approx(0.5 * sim.biotac_rate_hz, abs=1)
        ff = [f for f in bt if f.finger == "ff"]
        stamps = [f.stamp_ns for f in ff]
        assert stamps == sorted(stamps)
        # PAC arrives in batches of ~20 samples at 2 kHz, contiguous from frame to frame.
        pac_t = np.concatenate([f.pac_stamps_ns() for f in ff])
        assert np.all(np.diff(pac_t) == int(1e9 / sim.pac_rate_hz))
        assert all(abs(f.pac.size - sim.pac_rate_hz / sim.biotac_rate_hz) <= 1 for f in ff[1:])
        assert rig.tactile.read_biotac() == []  # everything was read


def test_idle_channels_within_documented_ranges(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=3) as rig:
        bt, fs, tr = _run(rig, 0.5)
    pdc = np.array([f.pdc for f in bt])
    assert pdc.min() >= 2520 and pdc.max() <= 2556  # docs/sensors.md: idle ~2533-2543
    pac = np.concatenate([f.pac for f in bt])
    assert abs(pac.mean() - 2050) < 10 and pac.std() < 6
    for finger in FINGERS:
        el = np.stack([f.electrodes for f in bt if f.finger == finger])
        assert el.shape[1] == N_ELECTRODES
        assert el.min() >= 2750 and el.max() <= 3750  # idle 2800-3700 plus noise tails
        # Steady when nothing touches. The electrode noise is Student-t (docs/sensors.md: ~5
        # counts spread, 1 % of changes beyond ~17), so single tail samples of 50-80 counts are
        # part of the model: measure the spread robustly (MAD) and bound the tail separately.
        dev = np.abs(el - np.median(el, axis=0))
        assert (1.4826 * np.median(dev, axis=0)).max() < 10
        assert dev.max() < 150
        assert el.mean(axis=0).std() > 100  # electrodes differ from one another
    tdc = np.array([f.tdc for f in bt])
    assert tdc.min() >= 2440 and tdc.max() <= 2570
    counts = np.array([list(f.counts.values()) for f in fs])
    assert counts.min() >= 0 and counts.max() < 20  # open pads read ~0
    assert not any(t.object_in_contact for t in tr)
    assert all(abs(t.object_height_m) < 1e-3 for t in tr)


# --------------------------------------------------------------------------- the grasp ---


def test_scripted_close_raises_pdc_lowers_electrodes_raises_fsr(closed_bottle) -> None:  # type: ignore[no-untyped-def]
    res = closed_bottle
    for f in ("ff", "mf", "th"):
        frames = [x for x in res.biotac if x.finger == f]
        first, last = frames[:20], frames[-10:]
        pdc0 = np.mean([x.pdc for x in first])
        pdc1 = np.mean([x.pdc for x in last])
        assert pdc1 - pdc0 > 50, (f, pdc0, pdc1)
        e0 = np.mean([x.electrodes for x in first], axis=0)
        e1 = np.mean([x.electrodes for x in last], axis=0)
        assert (e1 - e0).min() < -30, f  # the electrodes nearest the contact fall
        assert np.all(np.array([x.pdc for x in frames]) <= 4095)
    counts = np.array([[fr.counts[f] for f in FINGERS] for fr in res.fsr])
    rose = (counts.max(axis=0) - counts[:50].mean(axis=0)) > 150
    assert rose.sum() >= 3, counts.max(axis=0)
    assert counts.max() <= 1023
    t = res.truth[-1]
    assert t.object_in_contact
    assert sum(v > 0.2 for v in t.normal_force_n.values()) >= 3


@pytest.mark.slow
def test_scripted_grasp_lifts_and_holds_the_bottle(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=0) as rig:
        res = run_scripted(rig, ScriptParams(hold_s=10.0), keep_frames=False)
    assert res.held_at_end()
    assert res.final_height_m() > 0.10


def test_weak_grip_slides_with_pac_vibration_and_true_slip(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    """Weak servos, a heavy slippery bottle: the hand slides up it; PAC rings, truth slips."""
    weak = dataclasses.replace(
        rig_profile, sim=dataclasses.replace(rig_profile.sim, servo_torque_nm=0.15)
    )
    heavy = dataclasses.replace(
        bottle,
        mass_kg=0.55,
        friction=0.45,
        randomise=dataclasses.replace(
            bottle.randomise, mass_kg=(0.55, 0.55), friction=(0.45, 0.45)
        ),
    )
    with SimRig(weak, heavy, seed=0) as rig:
        res = run_scripted(rig, ScriptParams(hold_s=0.0, squeeze_deg=0.0, pdc_contact_counts=8))
    t_lift = res.phase_t_s["lift"]
    tr = [t for t in res.truth if t.stamp_ns / 1e9 > t_lift]
    slip = np.array([max(t.slip_speed_mps.values()) for t in tr])
    assert slip.max() > 0.01  # sliding at ~ the lift speed (0.03 m/s)
    assert not res.held_at_end() or res.final_height_m() < 0.02

    # PAC energy per frame against the true slip of that finger at that instant, once contact
    # has settled: frames that slide ring, frames that stick are quiet.
    truth_at = {t.stamp_ns: t for t in res.truth}
    sliding, sticking = [], []
    for f in res.biotac:
        t = truth_at.get(f.stamp_ns)
        if t is None or f.stamp_ns / 1e9 < t_lift - 0.2 or t.normal_force_n[f.finger] < 0.2:
            continue
        e = float(np.var(f.pac.astype(float)))
        v = t.slip_speed_mps[f.finger]
        if v > 0.01:
            sliding.append(e)
        elif v < 0.001:
            sticking.append(e)
    assert len(sliding) > 10 and len(sticking) > 10
    assert np.median(sliding) > 5 * np.median(sticking), (np.median(sliding), np.median(sticking))
    # The slide starts while the hand lifts and the object has not come up with it.
    i = int(np.argmax(slip > 0.01))
    assert tr[i].object_height_m < 0.01


# ------------------------------------------------------------------------ determinism ---


def test_same_seed_same_frames_different_seed_different_trial(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    def frames(seed: int):  # type: ignore[no-untyped-def]
        with SimRig(rig_profile, bottle, seed=seed) as rig:
            rig.hand.command(HandCommand(0, {"rh_FFJ3": 0.6, "rh_MFJ3": 0.6}))
            return _run(rig, 0.6)

    a, b, c = frames(7), frames(7), frames(8)
    for x, y in zip(a[0], b[0], strict=True):
        assert (x.finger, x.stamp_ns, x.pdc, x.tdc, x.tac) == (
            y.finger,
            y.stamp_ns,
            y.pdc,
            y.tdc,
            y.tac,
        )
        assert np.array_equal(x.electrodes, y.electrodes) and np.array_equal(x.pac, y.pac)
    assert [f.counts for f in a[1]] == [f.counts for f in b[1]]
    assert a[2][-1].object_pos_m == b[2][-1].object_pos_m
    assert a[2][-1].object_pos_m != c[2][-1].object_pos_m
    assert any(x.pdc != y.pdc for x, y in zip(a[0], c[0], strict=True))


def test_placements_stay_within_profile_ranges() -> None:
    for name in list_profiles("objects"):
        obj = load_object(name)
        r = obj.randomise
        ps = [sample_placement(obj, s) for s in range(40)]
        assert len({p.offset_xy_m for p in ps}) == 40
        for p in ps:
            assert math.hypot(*p.offset_xy_m) <= r.offset_m + 1e-12
            yaw = math.degrees(p.yaw_rad)
            if presented_yaw(obj, 0.3) != 0.3:
                # Turned face-on by the arm: the drawn yaw survives as the residual within 45 deg.
                yaw = (yaw + 45.0) % 90.0 - 45.0
                lo, hi = max(r.yaw_deg[0], -45.0), min(r.yaw_deg[1], 45.0)
            else:
                lo, hi = r.yaw_deg
            assert lo - 1e-9 <= yaw <= hi + 1e-9, (name, yaw)
            assert r.mass_kg[0] <= p.mass_kg <= r.mass_kg[1]
            assert r.friction[0] <= p.friction <= r.friction[1]
        assert sample_placement(obj, 5) == sample_placement(obj, 5)


def _relative_draws(name: str, seed: int) -> tuple[float, float, float, float]:
    """Where in its profile's ranges a placement fell: offset radius fraction, yaw, mass and
    friction positions in [0, 1] (comparable across objects with different ranges)."""
    obj = load_object(name)
    r = obj.randomise
    p = sample_placement(obj, seed)

    def pos(v: float, lo_hi: tuple[float, float]) -> float:
        lo, hi = lo_hi
        return (v - lo) / (hi - lo) if hi > lo else 0.0

    return (
        round(math.hypot(*p.offset_xy_m) / r.offset_m, 9) if r.offset_m else 0.0,
        round(pos(math.degrees(p.yaw_rad), r.yaw_deg), 9),
        round(pos(p.mass_kg, r.mass_kg), 9),
        round(pos(p.friction, r.friction), 9),
    )


def test_seed_draws_are_independent_per_object() -> None:
    """Seed k must not draw the same offset/yaw/mass/friction positions for every object."""
    names = list_profiles("objects")
    for seed in (0, 1, 7, 100):
        draws = [_relative_draws(n, seed) for n in names]
        for i in range(4):  # each quantity on its own: no shared position across objects
            assert len({d[i] for d in draws}) == len(names), (seed, i)
    # and the seed still matters for one object
    assert _relative_draws(names[0], 1) != _relative_draws(names[0], 2)


# -------------------------------------------------------------------- absent / missing ---


def test_absent_biotac_reports_the_shadow_code(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=0, absent=("mf",)) as rig:
        bt, _, _ = _run(rig, 0.1)
    mf = [f for f in bt if f.finger == "mf"]
    assert mf and all(f.pdc == SHADOW_ABSENT_PDC and f.absent for f in mf)
    assert all(not f.absent for f in bt if f.finger != "mf")


def test_missing_sensors_raise(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=0, missing=("biotac", "fsr")) as rig:
        rig.clock.wait_until(TICK)
        with pytest.raises(SensorAbsentError):
            rig.tactile.read_biotac()
        with pytest.raises(SensorAbsentError):
            rig.fsr.read_fsr()
    with pytest.raises(RigError):
        SimRig(rig_profile, bottle, absent=("xx",))


# ----------------------------------------------------------------------- hand and arm ---


def test_hand_limits_and_j0_coupling(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=0) as rig:
        with pytest.raises(SafetyError):
            rig.hand.command(HandCommand(0, {"rh_FFJ3": math.radians(95)}))
        with pytest.raises(SafetyError):
            rig.hand.command(HandCommand(0, {"rh_FFJ9": 0.1}))
        # J1 > J2 cannot be commanded apart: J0 = J1 + J2 is split J2 first (Shadow J0 driver).
        rig.hand.command(HandCommand(0, {"rh_MFJ2": 0.2, "rh_MFJ1": 0.5}))
        rig.clock.wait_until(400_000_000)
        q = rig.hand.read_joints().position_rad
        assert q["rh_MFJ2"] == pytest.approx(0.7, abs=0.03)
        assert q["rh_MFJ1"] == pytest.approx(0.0, abs=0.03)
        assert set(rig.hand.joint_limits) >= {f"rh_FFJ{i}" for i in (1, 2, 3, 4)}


def test_repeated_hand_command_reapplied_once_targets_moved(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    """SimHand.command skips a command equal to the one before (every joint named) only
    while nothing else has set the targets: make_safe and a partial command do."""
    with SimRig(rig_profile, bottle, seed=0) as rig:
        e = rig._eng()
        full = dict(e.targets)
        full["rh_FFJ3"] = 0.4
        full["rh_MFJ2"], full["rh_MFJ1"] = 0.3, 0.2  # split again: J2 first
        rig.hand.command(HandCommand(0, full))
        want = e.ctrl.copy()
        assert e.targets["rh_MFJ2"] == pytest.approx(0.5) and e.targets["rh_MFJ1"] == 0.0
        rig.hand.command(HandCommand(1, dict(full)))
        assert np.array_equal(e.ctrl, want)
        rig.hand.command(HandCommand(2, {"rh_FFJ3": 0.1}))  # partial: FFJ3 moves
        assert e.targets["rh_FFJ3"] == 0.1
        rig.hand.command(HandCommand(3, dict(full)))
        assert np.array_equal(e.ctrl, want)
        rig.clock.wait_until(50_000_000)
        rig.hand.make_safe()  # targets := where the joints are
        assert not np.array_equal(e.ctrl, want)
        rig.hand.command(HandCommand(4, dict(full)))
        assert np.array_equal(e.ctrl, want)
        with pytest.raises(SafetyError):
            rig.hand.command(HandCommand(5, {**full, "rh_FFJ3": math.radians(95)}))


def test_arm_moves_to_height_at_speed_and_stops(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, bottle, seed=0) as rig:
        rig.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 0.03, 0.05))
        rig.clock.wait_until(300_000_000)
        mid = rig.arm.read_arm()
        assert 0.01 < mid.height_m < 0.02 and mid.velocity_mps == pytest.approx(0.05, abs=0.01)
        rig.clock.wait_until(900_000_000)
        assert rig.arm.read_arm().height_m == pytest.approx(0.03, abs=1e-3)
        rig.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 0.0, 0.05))
        rig.clock.wait_until(1_100_000_000)
        rig.arm.stop()
        h = rig.arm.read_arm().height_m
        rig.clock.wait_until(1_400_000_000)
        assert rig.arm.read_arm().height_m == pytest.approx(h, abs=2e-3)
        with pytest.raises(SafetyError):
            rig.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 2.0, 0.05))
        with pytest.raises(SafetyError):
            rig.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 0.1, 5.0))


def test_arm_speeds_up_and_slows_down_at_the_profiles_acceleration(rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    """A UR's movel ramps its speed (a = ur.acceleration_mps2); the simulated lift does the same
    with sim.arm_acceleration_mps2, also when a HOLD arrives mid-move (it comes to rest at that
    rate, however often HOLD is repeated), while STOP stops at once."""
    accel = rig_profile.sim.arm_acceleration_mps2
    with SimRig(rig_profile, bottle, seed=0) as rig:
        rig.arm.command_arm(ArmCommand(0, ArmMode.MOVE, 0.1, 0.05))
        v = []
        for k in range(1, 16):
            rig.clock.wait_until(k * 10_000_000)
            v.append(rig.arm.read_arm().velocity_mps)
        # 0.05 m/s at 0.5 m/s^2 takes 100 ms: no faster than the ramp (servo lag aside).
        for k, vk in enumerate(v, start=1):
            assert vk <= accel * (k + 1) * 0.010 + 1e-3, (k, vk)
        assert v[2] < 0.5 * 0.05 and v[-1] == pytest.approx(0.05, abs=3e-3)
        h0 = rig.arm.read_arm().height_m
        t = 150_000_000
        for _ in range(20):  # the controller repeats HOLD every tick
            rig.arm.command_arm(ArmCommand(t, ArmMode.HOLD))
            t += 10_000_000
            rig.clock.wait_until(t)
        rest = rig.arm.read_arm()
        assert abs(rest.velocity_mps) < 1e-3
        # It came to rest about v^2 / 2a = 2.5 mm on, not within one servo time constant.
        assert 0.0015 < rest.height_m - h0 < 0.0045, rest.height_m - h0
        rig.arm.command_arm(ArmCommand(t, ArmMode.MOVE, 0.0, 0.05))
        rig.clock.wait_until(t + 120_000_000)  # past the 100 ms ramp, ~7 mm from the target
        moving = rig.arm.read_arm()
        assert moving.velocity_mps == pytest.approx(-0.05, abs=3e-3)
        rig.arm.stop()
        rig.clock.wait_until(t + 160_000_000)
        assert rig.arm.read_arm().height_m == pytest.approx(moving.height_m, abs=2.5e-3)


# ---------------------------------------------------------------------- every object ---


@pytest.mark.parametrize("name", list_profiles("objects"))
def test_every_object_builds_and_steps(rig_profile, name: str) -> None:  # type: ignore[no-untyped-def]
    with SimRig(rig_profile, load_object(name), seed=1) as rig:
        bt, fs, tr = _run(rig, 0.2)
    assert len(bt) == 20 * len(FINGERS) and len(fs) == 100 and len(tr) == 20
    assert all(np.isfinite(t.object_pos_m).all() for t in tr)
    assert abs(tr[-1].object_height_m) < 2e-3  # resting on the table, not falling
    assert not tr[-1].object_held


@pytest.mark.parametrize("name", list_profiles("objects"))
def test_pregrasp_hand_starts_clear_of_the_object(rig_profile, name: str) -> None:  # type: ignore[no-untyped-def]
    """The arm places the pre-grasp hand (thumb included) a few mm off the object: nothing of the
    hand touches it before the controller moves, so the tare sees unloaded BioTacs."""
    obj = load_object(name)
    for seed in range(5):
        with SimRig(rig_profile, obj, seed=seed) as rig:
            _, _, tr = _run(rig, 0.1)
        assert not any(t.object_in_contact for t in tr), (name, seed)
        assert max(max(t.normal_force_n.values()) for t in tr) == 0.0, (name, seed)


def test_render_png(tmp_path, rig_profile, bottle) -> None:  # type: ignore[no-untyped-def]
    from graspctl.rig.sim.render import choose_gl_backend

    try:
        choose_gl_backend()
    except RigError as e:
        pytest.skip(str(e))
    with SimRig(rig_profile, bottle, seed=0) as rig:
        p = rig.render(tmp_path / "f.png", width=160, height=120)
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000

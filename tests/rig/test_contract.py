"""The backend contract (graspctl/rig/base.py), held against every backend the factory knows.

Each backend is given as a fixture that builds an unconnected rig with an optional absent
finger; a new backend (the real rig's, behind its stand-in) adds itself to ``BACKENDS``. The
rules: constructors do no I/O and parts refuse to work before ``connect()``; ``close()`` is
idempotent; an absent BioTac carries the driver's absent code (never zeros); stamps are in
time order on the rig's clock; commands outside the limits (or NaN) raise SafetyError and
change nothing; ``make_safe()`` and ``arm.stop()`` hold where they are and are safe at any time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import pytest

from graspctl.errors import RigError, SafetyError
from graspctl.frames import FINGERS, SHADOW_ABSENT_PDC, ArmCommand, ArmMode, HandCommand
from graspctl.profiles import load_object, load_rig
from graspctl.rig.base import Rig
from graspctl.rig.factory import RigOptions, build_rig

MakeRig = Callable[[tuple[str, ...]], Rig]


def _fake(absent: tuple[str, ...]) -> Rig:
    from graspctl.rig.fake import FakeRig, FakeScript

    return FakeRig(load_rig("sim"), FakeScript(absent=absent), seed=1)


def _sim(absent: tuple[str, ...]) -> Rig:
    pytest.importorskip("mujoco")
    return build_rig(load_rig("sim"), load_object("bottle"), RigOptions(seed=1, absent=absent))


BACKENDS: dict[str, MakeRig] = {"fake": _fake, "sim": _sim}


@pytest.fixture(params=sorted(BACKENDS))
def make_rig(request: pytest.FixtureRequest) -> MakeRig:
    return BACKENDS[request.param]


@pytest.fixture
def rig(make_rig: MakeRig) -> Iterator[Rig]:
    r = make_rig(())
    r.connect()
    yield r
    r.close()


def _advance(rig: Rig, seconds: float) -> None:
    rig.clock.wait_until(rig.clock.now_ns() + int(seconds * 1e9))


def test_parts_refuse_before_connect_and_close_is_idempotent(make_rig: MakeRig) -> None:
    r = make_rig(())
    for call in (
        r.clock.now_ns,
        r.hand.read_joints,
        r.arm.read_arm,
        r.tactile.read_biotac,
        r.fsr.read_fsr,
    ):
        with pytest.raises(RigError):
            call()
    r.arm.stop()  # safe stops are safe before connect, too
    r.hand.make_safe()
    r.connect()
    assert r.clock.now_ns() >= 0
    r.close()
    r.close()
    with pytest.raises(RigError):
        r.hand.read_joints()


def test_absent_biotac_reads_as_the_absent_code_never_zeros(make_rig: MakeRig) -> None:
    r = make_rig(("mf",))
    r.connect()
    try:
        _advance(r, 0.1)
        frames = r.tactile.read_biotac()
    finally:
        r.close()
    by_finger = {f: [fr for fr in frames if fr.finger == f] for f in FINGERS}
    assert by_finger["mf"] and all(fr.pdc == SHADOW_ABSENT_PDC for fr in by_finger["mf"])
    for f in ("ff", "rf", "lf", "th"):
        assert by_finger[f] and all(fr.pdc > 0 and not fr.absent for fr in by_finger[f])


def test_stamps_are_in_time_order_on_the_rig_clock(rig: Rig) -> None:
    t0 = rig.clock.now_ns()
    last: dict[str, int] = {}
    last_fsr = -1
    for _ in range(5):
        _advance(rig, 0.05)
        now = rig.clock.now_ns()
        assert now >= t0 + 0.05e9 - 1
        frames = rig.tactile.read_biotac()
        assert frames, "no BioTac frames in 50 ms"
        for fr in frames:
            assert t0 <= fr.stamp_ns <= now
            assert fr.stamp_ns > last.get(fr.finger, -1)
            last[fr.finger] = fr.stamp_ns
            assert fr.pac.shape[0] > 0  # every PAC sample since the last frame
        fsr = rig.fsr.read_fsr()
        assert fsr
        for ff in fsr:
            assert ff.stamp_ns > last_fsr and set(ff.counts) == set(rig.fsr.pads)
            last_fsr = ff.stamp_ns
        assert rig.tactile.read_biotac() == []  # a read returns only what is new
        t0 = now


def test_commands_outside_limits_raise_and_change_nothing(rig: Rig) -> None:
    limits = rig.hand.joint_limits
    joint = "rh_FFJ3"
    lim = limits[joint]
    before = rig.hand.read_joints().position_rad[joint]
    for bad in (lim.upper_rad + 0.1, lim.lower_rad - 0.1, math.nan, math.inf):
        with pytest.raises(SafetyError):
            rig.hand.command(HandCommand(rig.clock.now_ns(), {joint: bad}))
    with pytest.raises(SafetyError):
        rig.hand.command(HandCommand(rig.clock.now_ns(), {"rh_NOPE": 0.1}))
    _advance(rig, 0.2)
    assert rig.hand.read_joints().position_rad[joint] == pytest.approx(before, abs=1e-3)
    for bad_cmd in (
        ArmCommand(0, ArmMode.MOVE, target_height_m=math.nan, speed_mps=0.03),
        ArmCommand(0, ArmMode.MOVE, target_height_m=0.05, speed_mps=math.nan),
        ArmCommand(0, ArmMode.MOVE, target_height_m=0.05, speed_mps=50.0),
        ArmCommand(0, ArmMode.MOVE, target_height_m=10.0, speed_mps=0.03),
    ):
        with pytest.raises(SafetyError):
            rig.arm.command_arm(bad_cmd)


def test_joints_follow_targets_and_make_safe_holds(rig: Rig) -> None:
    joint = "rh_FFJ3"
    start = rig.hand.read_joints().position_rad[joint]
    rig.hand.command(HandCommand(rig.clock.now_ns(), {joint: start + 0.3}))
    _advance(rig, 0.15)
    moving = rig.hand.read_joints().position_rad[joint]
    assert moving > start + 0.02
    rig.hand.make_safe()
    held = rig.hand.read_joints().position_rad[joint]
    _advance(rig, 0.5)
    assert rig.hand.read_joints().position_rad[joint] == pytest.approx(held, abs=0.02)
    rig.hand.make_safe()  # twice is fine


def test_arm_lifts_and_stop_holds_where_it_is(rig: Rig) -> None:
    rig.arm.command_arm(ArmCommand(rig.clock.now_ns(), ArmMode.MOVE, 0.05, 0.05))
    _advance(rig, 0.3)
    h = rig.arm.read_arm().height_m
    assert 0.005 < h < 0.05
    rig.arm.stop()
    stopped = rig.arm.read_arm().height_m
    _advance(rig, 0.3)
    assert rig.arm.read_arm().height_m == pytest.approx(stopped, abs=0.002)
    rig.arm.stop()

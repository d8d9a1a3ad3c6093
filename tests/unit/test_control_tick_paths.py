"""The control core's per-tick shortcuts give what the general paths give.

- ``pdc_value`` (and so ``contact_signal`` / ``channel_sample``) on one frame: normalise's
  array path on the same count, bit for bit, in both modes, clipped or not; an absent frame
  still raises;
- ``FingerSlip.push_frames`` on one frame: the same events, slopes and deltas as the list
  path (one frame a call, or all at once), on every slip channel; a refused frame raises;
- ``_capped`` (the lead cap and range in _enforce_lead): builtin min/max's float, bit for bit;
- the controller's joint check (one set test a tick): a joint missing from the joint state
  still faults naming it and its finger, after the fingers before it took this tick's angles.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from synthetic import FakePlant, FingerScript, absent_frame, make_frame

from graspctl.control.grasp import GraspController, Outcome, Phase, _capped
from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.tare import (
    PDC_SIGN,
    TareBaseline,
    channel_sample,
    contact_signal,
    normalise,
    pdc_value,
    to_contact_signal,
)
from graspctl.errors import SensorAbsentError
from graspctl.frames import JointState
from graspctl.profiles import load_rig

RIG = load_rig("sim")
HAND = RIG.hand
MS = 1_000_000


def _same(a: float, b: float) -> bool:
    """Equal as bits: NaN equals NaN, and 0.0 differs from -0.0."""
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


def _baseline(pdc_mean: float = 2540.25) -> TareBaseline:
    return TareBaseline("ff", pdc_mean, 1.0, np.full(24, 3000.0), np.ones(24), 2050.0, 2500.0, 50)


@pytest.mark.parametrize("mode", ["signed", "minmax"])
@pytest.mark.parametrize("pdc_mean", [2540.25, 2540.0, 0.0])
def test_pdc_value_is_normalise_of_the_count(mode: str, pdc_mean: float) -> None:
    tare = TareParams(window_counts=200.0, normalisation=mode)  # type: ignore[arg-type]
    b = _baseline(pdc_mean)
    counts = [0, 1, 2340, 2440, 2540, 2541, 2640, 2740, 2741, 4095, 70000, -70000]
    counts += [int(v) for v in np.random.default_rng(3).integers(0, 4096, 200)]
    for pdc in counts:
        fr = make_frame("ff", 0, pdc=pdc)
        for clip in (True, False):
            want = float(
                np.asarray(normalise(np.array([float(pdc)]), pdc_mean, PDC_SIGN, tare, clip))[0]
            )
            assert _same(pdc_value(fr, b, tare, clip), want), (pdc, clip)
        got = channel_sample(fr, b, "pdc", tare, False)
        assert got is not None and _same(got, pdc_value(fr, b, tare, False))
        want_s = to_contact_signal(pdc_value(fr, b, tare), tare)
        assert _same(contact_signal(fr, b, tare), want_s), pdc
    with pytest.raises(SensorAbsentError, match="absent"):
        pdc_value(absent_frame("ff", 5), b, tare)


def _frames(n: int) -> list:  # type: ignore[type-arg]
    """A press and release at 100 Hz; every 7th frame carries no PAC samples."""
    rng = np.random.default_rng(11)
    out = []
    for i in range(n):
        press = 300 * max(0.0, math.sin(i / 25))
        pac = rng.integers(2040, 2060, 20 if i % 7 else 0)
        el = (3000 - press * rng.random(24)).astype(np.int32)
        out.append(make_frame("ff", i * 10 * MS, pdc=int(2540 + press), electrodes=el, pac=pac))
    return out


@pytest.mark.parametrize("channel", ["pdc", "electrodes", "pac_energy"])
def test_finger_slip_one_frame_path_equals_the_list_path(channel: str) -> None:
    frames = _frames(300)
    b = dataclasses.replace(_baseline(), electrodes_mean=np.full(24, 3000.0))
    tare = TareParams()
    sp = dataclasses.replace(SlipParams(), method="slope", channel=channel, threshold=0.05)
    one, listed, whole = (FingerSlip("ff", sp, tare, b, 0) for _ in range(3))
    got_one, got_list = [], []
    for fr in frames:
        got_one += one.push_frames(fr)
        got_list += listed.push_frames([fr])
        assert one.last_slope == listed.last_slope or (
            one.last_slope is not None and listed.last_slope is not None
            and math.isnan(one.last_slope) and math.isnan(listed.last_slope)
        )  # fmt: skip
        assert one.last_delta == listed.last_delta
    assert got_one == got_list == whole.push_frames(frames)
    assert got_one  # the press and release are slip events on every channel
    with pytest.raises(ValueError, match="baseline of ff"):
        one.push_frames(make_frame("mf", 4000 * MS))


def test_a_missing_joint_faults_after_the_fingers_before_it() -> None:
    scripts = {f: FingerScript(fsr_block_deg=40) for f in ("ff", "mf", "rf", "lf", "th")}
    ctrl = GraspController(RIG.control, HAND)
    plant = FakePlant(HAND, scripts)
    for _ in range(20):
        plant.apply(ctrl.step(plant.observe()))
        plant.advance()
    before = ctrl.step(plant.observe()).state.fingers
    plant.advance()
    obs = plant.observe()
    moved = {j: v + 0.01 for j, v in obs.joints.position_rad.items() if j != "rh_RFJ2"}
    out = ctrl.step(dataclasses.replace(obs, joints=JointState(obs.stamp_ns, moved)))
    assert out.state.outcome is Outcome.FAULT and out.state.phase is Phase.DONE
    assert "joint rh_RFJ2 missing" in str(out.state.reason)
    assert [e.finger for e in out.events if e.kind == "fault"] == ["rf"]
    after = out.state.fingers
    for f in ("ff", "mf"):  # before rf: this tick's angles
        wrap = HAND.fingers[f].wrap_joints
        assert after[f].j0_measured_rad == sum(moved[j] for j in wrap)
        assert after[f].j0_measured_rad != before[f].j0_measured_rad
    for f in ("rf", "lf", "th"):  # rf and after: the tick before's
        assert after[f].j0_measured_rad == before[f].j0_measured_rad


def test_capped_is_min_max_min() -> None:
    """_enforce_lead's comparisons give builtin min/max's float, bit for bit, on edge values."""
    vals = [0.0, -0.0, 1e-300, -1e-300, 0.5, 1.0, -1.0, math.inf, -math.inf, math.nan]
    vals += [float(v) for v in np.random.default_rng(5).uniform(-2, 2, 6)]
    for target in vals:
        for cap in vals:
            for lo, hi in [(0.0, 1.0), (-0.0, 0.0), (0.0, -0.0), (-1.0, math.inf), (1.0, 0.5)]:
                want = min(max(min(target, cap), lo), hi)
                assert _same(_capped(target, cap, lo, hi), want), (target, cap, lo, hi)

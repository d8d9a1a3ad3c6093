"""The controller's per-tick finger loops (graspctl/control/finger.py) give what the methods
they write out give, bit for bit: ``sense`` against ``WrapJoint.measured`` and
``contact_signal``, ``enforce_lead`` against ``capped`` and ``WrapJoint.put_targets``
(``split_j0``), ``finger_states`` against the constructor and ``_at_ceiling``.

Edge values: NaN, both zeros, values past either limit, the thumb's single wrap joint, a
coupled finger whose maxima ``split_j0`` refuses (it must still raise), ``minmax`` mode and
the electrode channel (not written out: they take ``contact_signal`` itself).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import struct

import numpy as np
import pytest
from synthetic import FakePlant, FingerScript, make_frame

from graspctl.control.coupling import WrapJoint
from graspctl.control.finger import Finger, capped, enforce_lead, finger_states, sense
from graspctl.control.grasp import GraspController
from graspctl.control.params import TareParams
from graspctl.control.state import FingerState
from graspctl.control.tare import TareBaseline, contact_signal
from graspctl.profiles import load_rig

RIG = load_rig("sim")
HAND = RIG.hand
EDGE = [0.0, -0.0, 1e-300, -1e-300, 0.3, 1.2, 1.5707963267948966, 2.0, 3.2, 3.3, -0.4, 100.0]
EDGE += [-100.0, math.inf, -math.inf, math.nan]


def _bits(v: float) -> bytes:
    return struct.pack("d", v)


def _fingers() -> list[Finger]:
    return [
        Finger(f, HAND.fingers[f].contact_joint, WrapJoint.from_profile(HAND.fingers[f], HAND))
        for f in HAND.fingers
    ]


def _baseline(finger: str, pdc_mean: float) -> TareBaseline:
    return TareBaseline(finger, pdc_mean, 1.0, np.full(24, 3000.0), np.ones(24), 2050.0, 2500.0, 50)


def _limits() -> dict[str, tuple[float, float]]:
    return {
        j: (math.radians(lim.lower_deg), math.radians(lim.upper_deg))
        for j, lim in HAND.joint_limits.items()
    }


@pytest.mark.parametrize("mode", ["signed", "minmax"])
@pytest.mark.parametrize("channel", ["pdc", "electrodes"])
def test_sense_is_measured_and_contact_signal(mode: str, channel: str) -> None:
    tare = TareParams(window_counts=200.0, normalisation=mode)  # type: ignore[arg-type]
    rng = np.random.default_rng(5)
    pdcs = [0, 2339, 2340, 2540, 2541, 2740, 2741, 4095, 70000, -70000]
    pdcs += [int(v) for v in rng.integers(0, 4096, 40)]
    joints = sorted({j for fi in _fingers() for j in fi.joints})
    for i, pdc in enumerate(pdcs):
        fingers = _fingers()
        for k, fi in enumerate(fingers):
            fi.baseline = None if i % 7 == k else _baseline(fi.name, [2540.25, 2540.0, 0.0][k % 3])
        pos = {j: EDGE[(i + n) % len(EDGE)] for n, j in enumerate(joints)}
        el = (3000 - 300 * rng.random(24)).astype(np.int32)
        latest = {fi.name: make_frame(fi.name, 0, pdc=pdc, electrodes=el) for fi in fingers[1:]}
        sense(fingers, pos, True, latest, tare, channel)  # type: ignore[arg-type]
        for fi in fingers:
            want = fi.wrap.measured(pos)
            assert _bits(fi.j0_measured) == _bits(want) and type(fi.j0_measured) is float
            new = latest.get(fi.name)
            assert fi.last_frame is new
            if new is None or fi.baseline is None:
                assert fi.s == 0.0 and fi.pdc_above is None
                continue
            s = contact_signal(new, fi.baseline, tare, channel)  # type: ignore[arg-type]
            assert _bits(fi.s) == _bits(s) and type(fi.s) is float, (pdc, fi.name)
            assert fi.pdc_above == float(pdc) - fi.baseline.pdc_mean


def test_enforce_lead_is_capped_and_put_targets() -> None:
    limits = _limits()
    joints = sorted({j for fi in _fingers() for j in fi.joints})
    lead = math.radians(15.0)
    for n, (target, measured, j0, m0) in enumerate(
        itertools.product(EDGE, EDGE[::3], EDGE, EDGE[1::3])
    ):
        fingers, ref = _fingers(), _fingers()
        t = {j: target for j in limits}
        pos = {j: measured for j in joints}
        for fi in fingers + ref:
            fi.j0_target, fi.j0_measured = j0, m0
        want = dict(t)
        for fi in ref:  # the method it replaces
            j = fi.contact_joint
            lo, hi = limits[j]
            want[j] = capped(want[j], pos[j] + lead, lo, hi)
            w = fi.wrap
            fi.j0_target = capped(fi.j0_target, fi.j0_measured + lead, w.j0_min_rad, w.j0_max_rad)
            w.put_targets(fi.j0_target, want)
        enforce_lead(fingers, t, limits, pos, lead)
        assert list(t) == list(want), n
        assert [_bits(v) for v in t.values()] == [_bits(v) for v in want.values()], n
        assert all(type(v) is float for v in t.values())
        for fi, r in zip(fingers, ref, strict=True):
            assert _bits(fi.j0_target) == _bits(r.j0_target)


def test_enforce_lead_keeps_split_j0s_refusal() -> None:
    """A coupled wrap with a negative maximum goes through split_j0, which raises."""
    fi = _fingers()[0]
    fi.wrap = dataclasses.replace(fi.wrap, j1_max_rad=-0.1)
    fi.__post_init__()
    assert fi.coupled and not fi.split_inline
    t = {j: 0.0 for j in _limits()}
    with pytest.raises(ValueError, match="maxima"):
        enforce_lead([fi], t, _limits(), {j: 0.0 for j in fi.joints}, 0.2)


def test_finger_states_equal_the_constructor() -> None:
    ctrl = GraspController(RIG.control, HAND)
    plant = FakePlant(HAND, {f: FingerScript(fsr_block_deg=30) for f in HAND.fingers})
    for _ in range(5):
        plant.apply(ctrl.step(plant.observe()))
        plant.advance()
    sp = ctrl.control.safety
    targets = dict(ctrl._targets)
    for fsr, pdc in itertools.product(
        (0.0, sp.force_ceiling_n - 1e-9, sp.force_ceiling_n, math.nan),
        (None, 0.0, sp.pdc_ceiling_counts, math.nan, 1e9),
    ):
        for fi in ctrl._flist:
            fi.fsr_force_n, fi.pdc_above = fsr, pdc
        got = finger_states(ctrl._flist, targets, sp)
        assert list(got) == [fi.name for fi in ctrl._flist]
        for fi in ctrl._flist:
            fs = got[fi.name]
            names = [f.name for f in dataclasses.fields(FingerState)]
            assert list(vars(fs)) == names
            assert fs.at_force_ceiling is ctrl._at_ceiling(fi)
            want = FingerState(**{n: getattr(fs, n) for n in names})
            assert dataclasses.replace(fs) == want
            assert fs.contact_target_rad == targets.get(fi.contact_joint, 0.0)

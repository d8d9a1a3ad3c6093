"""The controller's fast output path: frozen objects built without __init__, and the targets'
copy reused while the targets are bit for bit the same (graspctl/control/grasp.py, _output).

What could go wrong: a published object missing a field or differing from its constructor's; a
reused copy that is stale (targets changed, even only in the sign of a zero, or in their joint
order), that skips the safety check on new targets, or that the controller mutates after
publishing it.
"""

from __future__ import annotations

import dataclasses
import math
import struct

import pytest
from synthetic import FakePlant, FingerScript

from graspctl.control.grasp import ControlOutput, GraspController, Phase
from graspctl.errors import SafetyError
from graspctl.profiles import load_rig

RIG = load_rig("sim")
HAND = RIG.hand


def _control():  # type: ignore[no-untyped-def]
    c = RIG.control
    return dataclasses.replace(
        c,
        lift=dataclasses.replace(c.lift, height_m=0.03),
        hold=dataclasses.replace(c.hold, duration_s=1.0),
    )


def _scripts() -> dict[str, FingerScript]:
    return {
        "ff": FingerScript(fsr_block_deg=30, tip_block_deg=60),
        "mf": FingerScript(fsr_block_deg=40, tip_block_deg=50),
        "rf": FingerScript(fsr_block_deg=50, tip_block_deg=70),
        "lf": FingerScript(),
        "th": FingerScript(fsr_block_deg=10, tip_block_deg=40),
    }


def _bits(targets: dict[str, float]) -> tuple[tuple[str, ...], bytes]:
    return tuple(targets), struct.pack(f"{len(targets)}d", *targets.values())


def _grasp() -> tuple[GraspController, list[ControlOutput], list[tuple[tuple[str, ...], bytes]]]:
    """A whole synthetic grasp: every output, and the controller's targets (bits) at each."""
    ctrl = GraspController(_control(), HAND)
    plant = FakePlant(HAND, _scripts())
    outs, seen = [], []
    for _ in range(3000):
        out = ctrl.step(plant.observe())
        outs.append(out)
        seen.append(_bits(ctrl._targets))
        plant.apply(out)
        if ctrl.phase is Phase.DONE:
            break
        plant.advance()
    assert ctrl.phase is Phase.DONE
    return ctrl, outs, seen


def test_published_objects_equal_their_constructors() -> None:
    _, outs, _ = _grasp()
    phases = {o.state.phase for o in outs}
    assert {Phase.CONTACT, Phase.WRAP, Phase.LIFT, Phase.HOLD} <= phases
    for o in outs:
        objs = [o, o.hand, o.arm, o.state, *o.state.fingers.values()]
        for obj in (x for x in objs if x is not None):
            names = [f.name for f in dataclasses.fields(obj)]
            assert list(vars(obj)) == names  # every field, in field order
            assert dataclasses.replace(obj) == obj  # __init__ from the same values
            with pytest.raises(dataclasses.FrozenInstanceError):
                setattr(obj, names[0], None)


def test_commands_and_states_hold_the_targets_of_their_tick() -> None:
    """Each tick's command and state hold the targets the controller had at that tick, bit for
    bit, still at the end of the grasp (a copy mutated later, or a stale one, fails)."""
    _, outs, seen = _grasp()
    reused = 0
    for i, (o, want) in enumerate(zip(outs, seen, strict=True)):
        if o.hand is None:
            continue
        assert _bits(dict(o.hand.targets_rad)) == want, i
        assert o.state.targets_rad is o.hand.targets_rad
        for fs, fi in zip(o.state.fingers.values(), HAND.fingers.values(), strict=True):
            assert fs.contact_target_rad == o.hand.targets_rad[fi.contact_joint]
        prev = outs[i - 1].hand if i else None
        if prev is not None:
            # the copy is reused exactly when the targets are bit for bit the tick before's
            same = prev.targets_rad is o.hand.targets_rad
            assert same == (want == seen[i - 1]), i
            reused += same
    # Both cases occur, many times (else this proves little).
    assert reused > 100 and len(outs) - reused > 100


def test_reused_targets_never_stale() -> None:
    ctrl = GraspController(_control(), HAND)
    plant = FakePlant(HAND, _scripts())
    o1 = ctrl.step(plant.observe())
    plant.advance()
    o2 = ctrl.step(plant.observe())  # pre-grasp: the same targets, the same checked copy
    assert o1.hand is not None and o2.hand is not None
    assert o2.hand.targets_rad is o1.hand.targets_rad
    j = "rh_FFJ3"
    assert o1.hand.targets_rad[j] == 0.0 and math.copysign(1, o1.hand.targets_rad[j]) == 1

    def again() -> ControlOutput:
        plant.advance()
        return ctrl.step(plant.observe())

    ctrl._targets[j] = -0.0  # equal to 0.0 under ==, yet another command
    o3 = again()
    assert o3.hand is not None and math.copysign(1, o3.hand.targets_rad[j]) == -1
    ctrl._targets[j] = 0.1
    o4 = again()
    assert o4.hand is not None and o4.hand.targets_rad[j] == 0.1
    assert o4.state.fingers["ff"].contact_target_rad == 0.1
    # The same values in another joint order: a new copy, in that order.
    ctrl._targets = dict(reversed(list(ctrl._targets.items())))
    o5 = again()
    assert o5.hand is not None and list(o5.hand.targets_rad) == list(ctrl._targets)
    # New targets are checked again: out of range, or J1 > J2, raises.
    ctrl._targets[j] = 100.0
    with pytest.raises(SafetyError, match="rh_FFJ3"):
        again()
    ctrl._targets[j] = 0.1
    ctrl._targets["rh_MFJ1"] = ctrl._targets["rh_MFJ2"] + 0.1
    with pytest.raises(SafetyError, match="J1 <= J2"):
        again()
    # What was published is untouched.
    assert o1.hand.targets_rad[j] == 0.0 and math.copysign(1, o1.hand.targets_rad[j]) == 1
    assert o4.hand.targets_rad[j] == 0.1 and "rh_MFJ1" in o4.hand.targets_rad


def test_force_ceiling_flag_is_at_ceiling() -> None:
    """The state's at_force_ceiling (inlined in _state) is _at_ceiling's verdict."""
    ctrl = GraspController(_control(), HAND)
    ctrl.step(FakePlant(HAND, _scripts()).observe())
    sp = ctrl.control.safety
    fi = ctrl._fingers["ff"]
    for fsr in (0.0, sp.force_ceiling_n - 1e-9, sp.force_ceiling_n, sp.force_ceiling_n + 5):
        for pdc in (None, 0.0, sp.pdc_ceiling_counts - 1, sp.pdc_ceiling_counts, 1e9):
            fi.fsr_force_n, fi.pdc_above = fsr, pdc
            flag = ctrl._state(dict(ctrl._targets)).fingers["ff"].at_force_ceiling
            assert flag is ctrl._at_ceiling(fi), (fsr, pdc)

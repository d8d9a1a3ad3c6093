"""The grip: wrap or tips, picked by the object's size class and the approach, and what it sets."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from graspctl.control.params import HandParams
from graspctl.errors import ProfileError
from graspctl.profiles import load_object, load_rig
from graspctl.recording import open_log
from graspctl.rig.factory import resolve_approach, resolve_grip
from graspctl.rig.sim import approach as ap
from graspctl.session import TrialSetup, open_trial

DEV = Path(__file__).resolve().parents[2] / "profiles" / "dev"


def _grip(name: str) -> str:
    sim = load_rig("sim")
    obj = load_object(name)
    return resolve_grip(sim, obj, resolve_approach(sim, obj, "auto"), "auto")


def test_objects_too_deep_to_wrap_side_on_get_the_tips_grip_the_rest_wrap() -> None:
    for name in ("bottle", "apple", "tomato", "wine_glass", "jello_box"):
        assert _grip(name) == "wrap", name
    for name in ("softball", "electronics_box", "soft_toy"):
        assert _grip(name) == "tips", name
    for path in ("dev_heavy_tin", "dev_soft_ball"):
        assert _grip(str(DEV / f"{path}.yaml")) == "tips", path
    # a box too deep whichever face it shows comes palm down, and palm down wraps
    assert _grip(str(DEV / "dev_soft_block.yaml")) == "wrap"
    # palm down is always wrap, however big (the tuna can is 85 mm across)
    assert _grip("tuna_can") == "wrap"
    assert ap.default_grip(load_object("softball"), "top") == "wrap"
    # the class is the depth from the palm in the presented pose: the jello box's 90 mm side
    # lies along the fingers, its 35 mm along the palm normal
    assert ap.default_grip(load_object("jello_box"), "side") == "wrap"


def test_a_named_grip_is_kept_and_a_rig_without_tips_wraps() -> None:
    sim, shadow = load_rig("sim"), load_rig("shadow")
    bottle, ball = load_object("bottle"), load_object("softball")
    assert resolve_grip(sim, bottle, "side", "tips") == "tips"
    assert resolve_grip(sim, ball, "side", "wrap") == "wrap"
    assert not shadow.hand.tips_tip_stop
    assert resolve_grip(shadow, ball, "side", "auto") == "wrap"
    with pytest.raises(ProfileError, match=r"shadow: hand\.tips_tip_stop: not set"):
        shadow.for_grip("tips")


def test_the_tips_grip_sets_the_digits_tip_stops_and_nothing_else() -> None:
    hand = load_rig("sim").hand
    assert hand.for_grip("wrap") is hand
    tips = hand.for_grip("tips")
    assert [f for f, fj in hand.fingers.items() if fj.tip_stop] == ["th"]
    assert [f for f, fj in tips.fingers.items() if fj.tip_stop] == ["ff", "mf", "rf", "th"]
    for f, fj in tips.fingers.items():
        assert dataclasses.replace(fj, tip_stop=hand.fingers[f].tip_stop) == hand.fingers[f]
    # a digit named that the hand lacks is a problem naming the field, and for_grip refuses it
    no_lf = {f: fj for f, fj in hand.fingers.items() if f != "lf"}
    bad = HandParams(no_lf, hand.joint_limits, hand.top_pregrasp_deg, {"lf": True})
    assert any(field == "tips_tip_stop.lf" for field, _ in bad.validate())
    assert not any(field.startswith("tips_tip_stop") for field, _ in hand.validate())
    with pytest.raises(ValueError, match="lf"):
        bad.for_grip("tips")


def test_a_trial_runs_with_its_grip_and_logs_it(tmp_path: Path) -> None:
    log = tmp_path / "softball.mcap"
    setup = TrialSetup(
        rig_name="sim", object_name="softball", seed=5, log_path=log, max_duration_s=3.0
    )
    with open_trial(setup) as trial:
        assert trial.grip == "tips" and trial.approach == "side"
        # the controller gets the grip's hand: the first finger stops at its tip's touch
        assert trial.rig_profile.hand.fingers["ff"].tip_stop
        trial.run()
    lg = open_log(log)
    assert lg.metadata["grip"] == "tips"
    assert lg.metadata["profile"]["hand"]["fingers"]["ff"]["tip_stop"] is True
    with open_trial(dataclasses.replace(setup, log_path=None, grip="wrap")) as trial:
        assert trial.grip == "wrap" and not trial.rig_profile.hand.fingers["ff"].tip_stop

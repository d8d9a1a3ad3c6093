"""The top approach: chosen by size class, its pre-grasp pose, its placement, and the trial."""

from __future__ import annotations

import dataclasses
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from graspctl.control.params import HandParams
from graspctl.errors import ProfileError
from graspctl.profiles import load_object, load_rig
from graspctl.rig.factory import resolve_approach
from graspctl.rig.sim import approach as ap
from graspctl.rig.sim.placement import clear_placement, sample_placement
from graspctl.rig.sim.rig import SimRig
from graspctl.rig.sim.scene import palm_to_world
from graspctl.session import TrialSetup, open_trial


def test_low_objects_come_from_the_top_and_the_others_from_the_side() -> None:
    sim = load_rig("sim")
    assert resolve_approach(sim, load_object("tuna_can"), "auto") == "top"
    for name in ("bottle", "tomato", "jello_box"):
        assert resolve_approach(sim, load_object(name), "auto") == "side"
    # the rugby ball lies on its side (its long axis horizontal): wrapped from the top
    assert resolve_approach(sim, load_object("football"), "auto") == "top"
    assert ap.top_clearance_m(load_object("football")) == ap.TOP_MIN_CLEARANCE_M
    assert resolve_approach(sim, load_object("tuna_can"), "side") == "side"
    # a real rig's operator places the hand: auto is the paper's side-on approach
    assert resolve_approach(load_rig("shadow"), load_object("tuna_can"), "auto") == "side"


DEV = Path(__file__).resolve().parents[2] / "profiles" / "dev"


@pytest.mark.parametrize(
    ("name", "approach"),
    [
        ("dev_cube55", "top"),  # small, flat top
        ("dev_small_cyl", "top"),
        ("dev_small_cup", "top"),  # a handle does not change the class
        ("dev_small_ball", "side"),  # small but round: it rolls from under the palm
        ("dev_box70", "side"),  # above the small class
        ("dev_cyl68", "side"),
        ("dev_tin_lying", "top"),  # lying on its side, 74 mm thick
        ("dev_tube_lying", "top"),
    ],
)
def test_small_flat_topped_and_lying_objects_come_from_the_top(name: str, approach: str) -> None:
    assert ap.default_approach(load_object(str(DEV / f"{name}.yaml"))) == approach


def test_a_lying_object_too_thick_to_reach_round_comes_from_the_side() -> None:
    tin = load_object(str(DEV / "dev_tin_lying.yaml"))
    fat = dataclasses.replace(tin.shape, radius_m=0.055)
    assert ap.default_approach(dataclasses.replace(tin, shape=fat)) == "side"


def test_a_box_too_big_to_wrap_from_any_side_comes_from_the_top() -> None:
    block = load_object(str(DEV / "dev_soft_block.yaml"))  # 110 x 90 x 80 mm
    assert ap.too_big_to_wrap_any_way(block)
    assert ap.default_approach(block) == "top"
    assert ap.default_grip(block, "top") == "wrap"
    # one side under the limit: the arm can show the palm that side, and it stays side-on
    box = load_object("electronics_box")  # 60 x 100 x 120 mm
    assert not ap.too_big_to_wrap_any_way(box)
    assert ap.default_approach(box) == "side"
    narrow = dataclasses.replace(block.shape, size_m=(0.11, 0.079, 0.08))
    assert ap.default_approach(dataclasses.replace(block, shape=narrow)) == "side"
    at_limit = dataclasses.replace(block.shape, size_m=(0.11, ap.LARGE_BOX_SIDE_M, 0.08))
    assert ap.default_approach(dataclasses.replace(block, shape=at_limit)) == "top"
    # palm down its palm comes nearer its top than a small object's, the fingertips lower
    face = ap.top_placement(block, sample_placement(block, 3)).palm_pos_m[2] - ap.PALM_FACE_M
    assert face - block.shape.height_extent_m() == pytest.approx(ap.TOP_LARGE_BOX_CLEARANCE_M)
    assert ap.TOP_LARGE_BOX_CLEARANCE_M < ap.TOP_PALM_CLEARANCE_M
    # flat sides only: a cylinder as wide stays side-on, on the tips
    tin = load_object(str(DEV / "dev_heavy_tin.yaml"))  # 90 mm across
    assert not ap.too_big_to_wrap_any_way(tin)
    assert ap.default_approach(tin) == "side"
    assert ap.default_grip(tin, "side") == "tips"


def test_palm_down_a_lying_shape_is_presented_turned_and_a_standing_one_square() -> None:
    turn = math.radians(ap.LYING_YAW_TURN_DEG)
    tube = load_object(str(DEV / "dev_tube_lying.yaml"))
    cube = load_object(str(DEV / "dev_cube55.yaml"))
    for drawn_deg in (-170.0, -30.0, 0.0, 20.0, 44.0, 100.0):
        drawn = math.radians(drawn_deg)
        residual = (drawn + math.pi / 4) % (math.pi / 2) - math.pi / 4
        square = ap.top_yaw(cube, drawn)
        assert square == pytest.approx(residual)  # the cube's sides are equal: no quarter turn
        # the tube shows its long side across the palm, then turned, the residual on top
        lying = ap.top_yaw(tube, drawn) - turn
        off = (lying - residual + math.pi / 4) % (math.pi / 2) - math.pi / 4
        assert off == pytest.approx(0.0, abs=1e-9)  # a whole number of quarter turns
    # the placement the rig builds takes that yaw
    side = sample_placement(tube, 4)
    assert ap.top_placement(tube, side).yaw_rad == pytest.approx(ap.top_yaw(tube, side.yaw_rad))


def test_an_egg_lies_only_when_clearly_longer_than_high() -> None:
    foot = load_object("football")  # 170 x 100 x 100 mm
    assert ap.lies(foot)
    squat = dataclasses.replace(foot.shape, size_m=(0.10, 0.10, 0.098))  # a near-ball
    assert not ap.lies(dataclasses.replace(foot, shape=squat))
    wider = dataclasses.replace(foot.shape, size_m=(0.10, 0.08, 0.09))  # 1.11x: lies palm down
    assert ap.lies(dataclasses.replace(foot, shape=wider))
    standing = dataclasses.replace(foot.shape, size_m=(0.10, 0.10, 0.17))
    assert not ap.lies(dataclasses.replace(foot, shape=standing))


def test_over_a_lying_object_the_palm_face_sits_at_the_wrapping_height() -> None:
    for name in ("dev_tin_lying", "dev_tube_lying"):
        obj = load_object(str(DEV / f"{name}.yaml"))
        p = ap.top_placement(obj, sample_placement(obj, 5))
        face = p.palm_pos_m[2] - ap.PALM_FACE_M
        assert face == pytest.approx(ap.TOP_LYING_PALM_HEIGHT_M, abs=1e-9)
        assert face - obj.shape.height_extent_m() >= ap.TOP_MIN_CLEARANCE_M
    # a low lying object is pinched like a low standing one, the palm no lower than the floor
    rod = load_object(str(DEV / "dev_rod_lying.yaml"))
    h = rod.shape.height_extent_m()
    assert h + ap.TOP_PALM_CLEARANCE_M < ap.TOP_MIN_PALM_HEIGHT_M
    assert h + ap.top_clearance_m(rod) == pytest.approx(ap.TOP_MIN_PALM_HEIGHT_M, abs=1e-12)


def test_a_thin_low_object_never_brings_the_palm_under_the_thumbs_floor() -> None:
    for name, h in (("dev_puck", 0.025), ("dev_rod_lying", 0.026)):
        obj = load_object(str(DEV / f"{name}.yaml"))
        assert obj.shape.height_extent_m() == pytest.approx(h)
        face = ap.top_placement(obj, sample_placement(obj, 2)).palm_pos_m[2] - ap.PALM_FACE_M
        assert face == pytest.approx(ap.TOP_MIN_PALM_HEIGHT_M, abs=1e-9)
    # the tuna can (35 mm) is just at the floor with the standing clearance
    tuna = load_object("tuna_can")
    assert ap.top_clearance_m(tuna) == pytest.approx(ap.TOP_PALM_CLEARANCE_M)


def test_the_top_pregrasp_replaces_the_thumbs_own_angles() -> None:
    hand = load_rig("sim").hand
    assert hand.for_approach("side") is hand
    top = hand.for_approach("top")
    assert top.fingers["th"].pregrasp_deg == {"rh_THJ4": 70.0, "rh_THJ5": -60.0}
    assert top.fingers["ff"] == hand.fingers["ff"]
    with pytest.raises(ValueError, match="no top approach"):
        load_rig("shadow").hand.for_approach("top")


def test_a_top_pregrasp_joint_outside_its_limits_or_digits_is_a_problem() -> None:
    hand = load_rig("sim").hand
    bad = HandParams(hand.fingers, hand.joint_limits, {"rh_THJ5": -75.0})
    assert any(f == "top_pregrasp_deg.rh_THJ5" for f, _ in bad.validate())
    fingers = {f: fj for f, fj in hand.fingers.items() if f != "th"}
    no_thumb = HandParams(fingers, hand.joint_limits, {"rh_THJ5": -60.0})
    assert any("not a joint of a digit" in p for _, p in no_thumb.validate())
    unknown = HandParams(hand.fingers, hand.joint_limits, {"rh_THJ9": 10.0})
    assert ("top_pregrasp_deg.rh_THJ9", "joint has no entry in joint_limits") in unknown.validate()


def test_a_simulated_rig_told_top_starts_in_the_top_pregrasp_whatever_profile_it_got() -> None:
    # The plain sim profile (side pre-grasp, THJ5 0): the rig applies the approach's pose itself
    with SimRig(load_rig("sim"), load_object("tuna_can"), seed=2, approach="top") as rig:
        m, d = rig.physics
        thj5 = math.degrees(float(d.qpos[m.joint("rh_THJ5").qposadr[0]]))
        assert thj5 == pytest.approx(-60.0, abs=3.0)


def test_top_placement_puts_the_palm_face_down_above_the_object() -> None:
    profile = load_rig("sim")
    profile = dataclasses.replace(profile, hand=profile.hand.for_approach("top"))
    obj = load_object("tuna_can")
    for seed in (3, 4):
        p = ap.top_placement(obj, sample_placement(obj, seed))
        r = palm_to_world(p.palm_tilt_deg)
        assert p.approach == "top"
        assert r[:, 1] @ np.array([0.0, 0.0, 1.0]) == pytest.approx(1.0)  # back of the hand up
        h = obj.shape.height_extent_m()
        face = p.palm_pos_m[2] - ap.PALM_FACE_M
        assert face - h == pytest.approx(ap.TOP_PALM_CLEARANCE_M, abs=1e-9)
        cleared = clear_placement(profile, obj, p)
        assert cleared.palm_pos_m[2] >= p.palm_pos_m[2] - 1e-9  # never lowered


def test_palm_down_a_narrow_object_sits_with_its_edge_under_the_middle_finger() -> None:
    can = load_object(str(DEV / "dev_small_cyl.yaml"))  # 54 mm across
    x = ap.top_grasp_x_m(can)
    assert x == pytest.approx(ap.TOP_INNER_EDGE_X_PALM_M + 0.027, abs=1e-12)
    assert x < ap.TOP_GRASP_X_PALM_M
    # wide ones stay at the outer place: a lying tube shown long side across at the most, a
    # low standing one (the tuna can, 35 mm tall) nearer the middle
    assert ap.top_grasp_x_m(load_object(str(DEV / "dev_tube_lying.yaml"))) == ap.TOP_GRASP_X_PALM_M
    assert ap.top_grasp_x_m(load_object("tuna_can")) == ap.TOP_LOW_GRASP_X_PALM_M
    assert ap.TOP_INNER_EDGE_X_PALM_M < ap.TOP_LOW_GRASP_X_PALM_M < ap.TOP_GRASP_X_PALM_M
    # the placement error is added to it, in the palm's own frame
    for seed in (1, 2):
        side = sample_placement(can, seed)
        p = ap.top_placement(can, side)
        centre = np.array([0.0, 0.0, 0.5 * can.shape.height_extent_m()])
        in_palm = palm_to_world(p.palm_tilt_deg).T @ (centre - np.array(p.palm_pos_m))
        assert in_palm[0] == pytest.approx(x + side.offset_xy_m[0], abs=1e-9)


def test_a_tuna_can_trial_starts_palm_down_with_the_top_pregrasp(tmp_path: Path) -> None:
    setup = TrialSetup(
        object_name="tuna_can", seed=11, calibration_dir=tmp_path, max_duration_s=0.6
    )
    with open_trial(setup) as trial:
        assert trial.approach == "top"
        rig = trial.rig
        assert isinstance(rig, SimRig)
        assert rig.metadata()["approach"] == "top"
        trial.run()
        m, d = rig.physics
        thj5 = math.degrees(float(d.qpos[m.joint("rh_THJ5").qposadr[0]]))
        assert thj5 == pytest.approx(-60.0, abs=3.0)  # commanded by the controller, held
        palm_z = float(d.xpos[m.body("palm").id][2])
        assert palm_z > load_object("tuna_can").shape.height_extent_m() + ap.TOP_PALM_CLEARANCE_M


def test_profile_errors_survive_a_trip_to_a_worker_process() -> None:
    e = ProfileError("sim", "hand.top_pregrasp_deg", "no top approach")
    back = pickle.loads(pickle.dumps(e))
    assert isinstance(back, ProfileError) and str(back) == str(e) and back.field == e.field


def test_a_rig_without_a_top_approach_is_one_line_from_grasp_and_batch(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from graspctl.cli import app

    with pytest.raises(ProfileError, match=r"shadow: hand\.top_pregrasp_deg: not set"):
        load_rig("shadow").for_approach("top")
    assert load_rig("shadow").for_approach("side") == load_rig("shadow")
    sim = (Path(__file__).resolve().parents[2] / "profiles" / "rigs" / "sim.yaml").read_text()
    kept = [x for x in sim.splitlines() if not x.lstrip().startswith("top_pregrasp_deg:")]
    assert len(kept) == len(sim.splitlines()) - 1
    (tmp_path / "sim_side_only.yaml").write_text("\n".join(kept) + "\n")
    runner = CliRunner()
    for args in (
        ["grasp", "--rig", "shadow", "--object", "bottle", "--approach", "top"],
        ["batch", "--rig", str(tmp_path / "sim_side_only.yaml"), "--objects", "bottle",
         "--seeds", "0", "--approach", "top", "--workers", "1"],
    ):  # fmt: skip
        r = runner.invoke(app, args)
        assert r.exit_code == 2, r.output
        assert "hand.top_pregrasp_deg: not set" in r.output and "Traceback" not in r.output

"""Pre-grasp placement (graspctl.rig.sim.scene): where the arm puts the hand, from what an operator
sees of the object (its size class), never from its mass or friction."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from graspctl.profiles import ObjectProfile, load_object, load_rig
from graspctl.rig.sim import scene

ROOT = Path(__file__).resolve().parents[2]
ALL_OBJECTS = sorted(
    [str(p) for p in (ROOT / "profiles" / "objects").glob("*.yaml")]
    + [str(p) for p in (ROOT / "profiles" / "unseen").glob("*.yaml")]
)
LOW = ["tuna_can", str(ROOT / "profiles" / "unseen" / "sponge.yaml")]


@pytest.fixture(scope="module")
def rig_profile():  # type: ignore[no-untyped-def]
    return load_rig("sim")


@pytest.mark.parametrize("path", ALL_OBJECTS, ids=lambda p: Path(p).stem)
def test_pregrasp_hand_clears_table_and_object(rig_profile, path: str) -> None:  # type: ignore[no-untyped-def]
    """No hand geom starts inside the table or on the object: a tilted hand is raised until its
    lowest geom clears the table, and the pre-shaped thumb is stood off the object."""
    obj = load_object(path)
    p = scene.clear_placement(rig_profile, obj, scene.sample_placement(obj, 3))
    table = scene._table_clearance(rig_profile, obj, p)
    dist, _ = scene._hand_clearance(rig_profile, obj, p)
    assert table > 0.0, (obj.name, table)
    if p.palm_tilt_deg != (0.0, 0.0):
        assert table >= scene.LOWEST_FINGER_CLEARANCE_M - 1e-4, (obj.name, table)
    assert dist >= scene.PREGRASP_CLEARANCE_M - 1e-6, (obj.name, dist)


def _variant(obj: ObjectProfile, **randomise: object) -> ObjectProfile:
    return dataclasses.replace(obj, randomise=dataclasses.replace(obj.randomise, **randomise))


@pytest.mark.parametrize("name", ["tuna_can", "bottle"])
def test_wrist_pose_depends_on_size_class_only(name: str) -> None:
    """The wrist tilt and the grasp height come from the object's size, as an operator sees it:
    a heavier or more slippery object of the same shape gets the same pose."""
    obj = load_object(name)
    other = _variant(obj, mass_kg=(1.0, 1.2), friction=(0.1, 0.2))
    assert scene.palm_tilt_deg(other) == scene.palm_tilt_deg(obj)
    assert scene.grasp_height_m(other) == scene.grasp_height_m(obj)


@pytest.mark.parametrize("name", LOW)
def test_low_objects_are_grasped_with_the_wrist_rolled(name: str) -> None:
    """Objects lower than the little finger's clearance height get the short-object roll; tall
    ones stay upright side-on (their pose is what the landed success figures were measured on)."""
    assert scene.palm_tilt_deg(load_object(name)) != (0.0, 0.0)
    for tall in ("bottle", str(ROOT / "profiles" / "unseen" / "spray_can.yaml")):
        assert scene.palm_tilt_deg(load_object(tall)) == (0.0, 0.0)


def _box(x: float, y: float) -> ObjectProfile:
    obj = load_object("jello_box")
    return dataclasses.replace(obj, shape=dataclasses.replace(obj.shape, size_m=(x, y, 0.1)))


def _depth(obj: ObjectProfile, yaw: float) -> float:
    """The box's extent along the palm normal (world x) at ``yaw``."""
    import math

    assert obj.shape.size_m is not None
    x, y = obj.shape.size_m[0], obj.shape.size_m[1]
    return abs(x * math.cos(yaw)) + abs(y * math.sin(yaw))


@pytest.mark.parametrize("drawn_deg", [-170.0, -95.0, -44.0, 0.0, 12.0, 46.0, 89.0, 130.0, 179.0])
def test_boxes_are_approached_face_on_from_the_side_an_operator_would_pick(
    drawn_deg: float,
) -> None:
    """The arm faces a box side (residual yaw within 45 deg of the drawn one modulo a quarter
    turn): a box the fingers can close round shows its broad face (thin side as depth), a thicker
    one its narrow side along the fingers (the thick side as depth)."""
    import math

    drawn = math.radians(drawn_deg)
    for x, y, depth_side in [(0.035, 0.09, 0.035), (0.09, 0.035, 0.035), (0.06, 0.10, 0.10),
                             (0.10, 0.06, 0.10)]:  # fmt: skip
        obj = _box(x, y)
        yaw = scene.presented_yaw(obj, drawn)
        residual = (yaw - drawn + math.pi / 4) % (math.pi / 2) - math.pi / 4
        assert abs(residual) < 1e-9, (x, y, drawn_deg, yaw)
        square = yaw - round(yaw / (math.pi / 2)) * (math.pi / 2)
        assert abs(square) <= math.pi / 4 + 1e-9
        aligned = yaw - square  # the face-on pose the residual is measured from
        assert _depth(obj, aligned) == pytest.approx(depth_side), (x, y, drawn_deg)
    sphere = load_object("apple")
    assert scene.presented_yaw(sphere, drawn) == drawn


@pytest.mark.parametrize("drawn_deg", [-170.0, -60.0, 0.0, 30.0, 100.0])
def test_ellipsoids_show_the_palm_one_end_of_their_long_horizontal_axis(drawn_deg: float) -> None:
    import math

    drawn = math.radians(drawn_deg)
    foot = load_object("football")  # lying: 170 mm long horizontally, 100 mm across
    assert foot.shape.size_m is not None
    for size in [foot.shape.size_m, (foot.shape.size_m[1], foot.shape.size_m[0], 0.1)]:
        obj = dataclasses.replace(foot, shape=dataclasses.replace(foot.shape, size_m=size))
        yaw = scene.presented_yaw(obj, drawn)
        aligned = yaw - ((yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4)
        assert _depth(obj, aligned) == pytest.approx(max(size[0], size[1])), (size, drawn_deg)

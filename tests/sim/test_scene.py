"""Pre-grasp placement (graspctl.rig.sim.placement): where the arm puts the hand, from what an operator
sees of the object (its size class), never from its mass or friction."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from graspctl.config import from_data
from graspctl.profiles import ObjectProfile, ObjectShape, load_object, load_rig
from graspctl.rig.sim import placement, scene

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
    p = placement.clear_placement(rig_profile, obj, placement.sample_placement(obj, 3))
    table = placement._table_clearance(rig_profile, obj, p)
    dist, _ = placement._hand_clearance(rig_profile, obj, p)
    assert table > 0.0, (obj.name, table)
    if p.palm_tilt_deg != (0.0, 0.0):
        assert table >= placement.LOWEST_FINGER_CLEARANCE_M - 1e-4, (obj.name, table)
    assert dist >= placement.PREGRASP_CLEARANCE_M - 1e-6, (obj.name, dist)


def _variant(obj: ObjectProfile, **randomise: object) -> ObjectProfile:
    return dataclasses.replace(obj, randomise=dataclasses.replace(obj.randomise, **randomise))


@pytest.mark.parametrize("name", ["tuna_can", "bottle"])
def test_wrist_pose_depends_on_size_class_only(name: str) -> None:
    """The wrist tilt and the grasp height come from the object's size, as an operator sees it:
    a heavier or more slippery object of the same shape gets the same pose."""
    obj = load_object(name)
    other = _variant(obj, mass_kg=(1.0, 1.2), friction=(0.1, 0.2))
    assert placement.palm_tilt_deg(other) == placement.palm_tilt_deg(obj)
    assert placement.grasp_height_m(other) == placement.grasp_height_m(obj)


@pytest.mark.parametrize("name", LOW)
def test_low_objects_are_grasped_with_the_wrist_rolled(name: str) -> None:
    """Objects lower than the little finger's clearance height get the short-object roll; tall
    ones stay upright side-on (their pose is what the landed success figures were measured on)."""
    assert placement.palm_tilt_deg(load_object(name)) != (0.0, 0.0)
    for tall in ("bottle", str(ROOT / "profiles" / "unseen" / "spray_can.yaml")):
        assert placement.palm_tilt_deg(load_object(tall)) == (0.0, 0.0)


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
        yaw = placement.presented_yaw(obj, drawn)
        residual = (yaw - drawn + math.pi / 4) % (math.pi / 2) - math.pi / 4
        assert abs(residual) < 1e-9, (x, y, drawn_deg, yaw)
        square = yaw - round(yaw / (math.pi / 2)) * (math.pi / 2)
        assert abs(square) <= math.pi / 4 + 1e-9
        aligned = yaw - square  # the face-on pose the residual is measured from
        assert _depth(obj, aligned) == pytest.approx(depth_side), (x, y, drawn_deg)
    sphere = load_object("apple")
    assert placement.presented_yaw(sphere, drawn) == drawn


@pytest.mark.parametrize("drawn_deg", [-170.0, -60.0, 0.0, 30.0, 100.0])
def test_ellipsoids_show_the_palm_one_end_of_their_long_horizontal_axis(drawn_deg: float) -> None:
    import math

    drawn = math.radians(drawn_deg)
    foot = load_object("football")  # lying: 170 mm long horizontally, 100 mm across
    assert foot.shape.size_m is not None
    for size in [foot.shape.size_m, (foot.shape.size_m[1], foot.shape.size_m[0], 0.1)]:
        obj = dataclasses.replace(foot, shape=dataclasses.replace(foot.shape, size_m=size))
        yaw = placement.presented_yaw(obj, drawn)
        aligned = yaw - ((yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4)
        assert _depth(obj, aligned) == pytest.approx(max(size[0], size[1])), (size, drawn_deg)


def _shaped(**shape: object) -> ObjectProfile:
    obj = load_object("bottle")
    return dataclasses.replace(obj, shape=from_data(ObjectShape, shape, "<test>"))


LYING = {
    "cylinder": {"kind": "cylinder", "radius_m": 0.033, "height_m": 0.12, "orientation": "lying"},
    "capsule": {"kind": "capsule", "radius_m": 0.015, "length_m": 0.16, "orientation": "lying"},
}
MUG = {
    "kind": "mug", "radius_m": 0.041, "height_m": 0.095, "handle_width_m": 0.032,
    "handle_height_m": 0.07, "handle_radius_m": 0.006,
}  # fmt: skip


@pytest.mark.parametrize("kind", sorted(LYING))
@pytest.mark.parametrize("drawn_deg", [-170.0, -60.0, 0.0, 30.0, 100.0])
def test_lying_shapes_show_the_palm_one_end_like_an_ellipsoid(kind: str, drawn_deg: float) -> None:
    """A can or a torch on its side: its axis along the palm normal (within the residual), one
    end towards the palm, its round section across the fingers."""
    import math

    obj = _shaped(**LYING[kind])
    yaw = placement.presented_yaw(obj, math.radians(drawn_deg))
    residual = (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4
    aligned = yaw - residual
    assert abs(math.cos(aligned)) == pytest.approx(1.0)  # the body's x (its axis) along world x
    r = LYING[kind]["radius_m"]
    length = obj.shape.length_m or obj.shape.height_m
    assert length is not None
    assert placement._near_half_width(obj, aligned) == pytest.approx(length / 2)
    assert placement._near_half_width(obj, aligned + math.pi / 2) == pytest.approx(r)


def test_lying_shapes_are_low_by_their_diameter() -> None:
    """Height extent, grasp height and wrist tilt of a lying shape come from its diameter: a can
    on its side is a short object for the placement rule, the same can standing is not."""
    lying = _shaped(**LYING["cylinder"])
    standing = _shaped(**{**LYING["cylinder"], "orientation": "standing"})
    assert lying.shape.height_extent_m() == pytest.approx(0.066)
    assert standing.shape.height_extent_m() == pytest.approx(0.12)
    assert placement.palm_tilt_deg(lying) != (0.0, 0.0)
    assert placement.palm_tilt_deg(standing) == (0.0, 0.0)
    assert placement.grasp_height_m(standing) == pytest.approx(0.06)


@pytest.mark.parametrize("drawn_deg", [-179.0, -120.0, -44.0, 0.0, 44.0, 91.0, 179.0])
def test_a_mug_shows_the_palm_the_side_opposite_its_handle(drawn_deg: float) -> None:
    import math

    obj = _shaped(**MUG)
    yaw = placement.presented_yaw(obj, math.radians(drawn_deg))
    # The handle (the body's +x) points away from the palm, within the 45 deg residual.
    assert math.cos(yaw) >= math.cos(math.pi / 4) - 1e-9, (drawn_deg, yaw)
    # The palm meets the body: the handle never reaches towards it.
    assert placement._near_half_width(obj, yaw) == pytest.approx(MUG["radius_m"])
    # Turned round, the handle would be the near side.
    far = placement._near_half_width(obj, math.pi)
    assert far == pytest.approx(MUG["radius_m"] + MUG["handle_width_m"])


def test_rounded_boxes_follow_the_box_rule() -> None:
    import math

    for size in [(0.09, 0.038, 0.13), (0.038, 0.09, 0.13), (0.10, 0.06, 0.05)]:
        sharp = _box(size[0], size[1])
        box = dataclasses.replace(sharp, shape=dataclasses.replace(sharp.shape, size_m=size))
        rounded = _shaped(kind="rounded_box", size_m=list(size), corner_radius_m=0.012)
        for drawn in (-2.0, 0.3, 1.9):
            assert placement.presented_yaw(rounded, drawn) == placement.presented_yaw(box, drawn)
        # Face-on, the near half-width is the box's; at 45 deg the rounded corner is nearer.
        assert placement._near_half_width(rounded, 0.0) == pytest.approx(size[0] / 2)
        assert placement._near_half_width(rounded, math.pi / 4) < placement._near_half_width(
            box, math.pi / 4
        )


def test_which_end_of_an_off_centre_object_faces_the_palm_is_drawn() -> None:
    """A centre-of-mass offset cannot be seen: the drawn yaw, not a rule, decides which end of a
    lying torch is towards the palm (both ends come up), while its symmetric twin keeps the
    landed rule's pose."""
    import math

    plain = _shaped(**LYING["capsule"])
    heavy = _shaped(**LYING["capsule"], com_offset_m=[0.0, 0.0, 0.03])
    ends = set()
    for drawn_deg in range(-180, 180, 15):
        drawn = math.radians(drawn_deg)
        a, b = placement.presented_yaw(plain, drawn), placement.presented_yaw(heavy, drawn)
        assert math.sin(b - a) == pytest.approx(0.0, abs=1e-9)  # the same pose or half a turn
        assert math.cos(b - drawn) >= -1e-9  # the end nearer the drawn yaw's
        ends.add(math.cos(b) > 0)
    assert ends == {True, False}


def test_the_rig_profile_sets_mujocos_noslip_pass(rig_profile) -> None:  # type: ignore[no-untyped-def]
    """``sim.noslip_iterations`` reaches the compiled model; a rig file without it gets 0, the
    physics of logs recorded before the field existed."""
    import mujoco

    obj = load_object("tuna_can")
    drawn = placement.sample_placement(obj, 1)
    data = dict(rig_profile.sim.__dict__)
    data.pop("noslip_iterations")
    assert from_data(type(rig_profile.sim), data, "sim").noslip_iterations == 0
    for n in (0, 4):
        rig = dataclasses.replace(
            rig_profile, sim=dataclasses.replace(rig_profile.sim, noslip_iterations=n)
        )
        m = mujoco.MjModel.from_xml_string(scene.build_mjcf(rig, obj, drawn))
        assert m.opt.noslip_iterations == n


def _hold_drift_mm(rig_profile, noslip: int) -> float:  # type: ignore[no-untyped-def]
    """How far the scripted hand's held bottle moves (mm) over the last 1.5 s of a 2 s hold."""
    import numpy as np

    from graspctl.rig.sim import SimRig
    from graspctl.rig.sim.scripted import ScriptParams, run_scripted

    rig = dataclasses.replace(
        rig_profile, sim=dataclasses.replace(rig_profile.sim, noslip_iterations=noslip)
    )
    with SimRig(rig, load_object("bottle"), seed=3) as sim:
        res = run_scripted(sim, ScriptParams(hold_s=2.0), keep_frames=False)
    assert res.held_at_end()
    late = [t for t in res.truth if t.stamp_ns >= (res.phase_t_s["hold"] + 0.5) * 1e9]
    moved = np.subtract(late[-1].object_pos_m, late[0].object_pos_m)
    return float(np.linalg.norm(moved) * 1e3)


def test_a_held_object_does_not_creep_with_the_shipped_noslip_pass(rig_profile) -> None:  # type: ignore[no-untyped-def]
    """The soft contacts alone let a held bottle drift ~0.1 mm in 1.5 s (0.07 mm/s: a pinch
    crept out over a 10 s hold); the shipped profile's noslip pass holds it still."""
    assert rig_profile.sim.noslip_iterations > 0
    assert _hold_drift_mm(rig_profile, 0) > 0.05
    assert _hold_drift_mm(rig_profile, rig_profile.sim.noslip_iterations) < 0.02


@pytest.mark.parametrize("name", ["bottle", "tuna_can"])
def test_forced_offset_keeps_the_seeds_other_draws(name: str) -> None:
    """A forced placement error (benchmarks/bench_placement.py) moves the object's place in the
    palm, and only that: yaw, mass and friction are those the seed draws without it."""
    from graspctl.rig.sim.approach import top_placement

    obj = load_object(name)
    drawn = placement.sample_placement(obj, 77)
    forced = placement.sample_placement(obj, 77, offset_xy_m=(0.015, -0.01))
    assert forced.offset_xy_m == (0.015, -0.01)
    assert drawn.offset_xy_m != forced.offset_xy_m
    assert (forced.yaw_rad, forced.mass_kg, forced.friction) == (
        drawn.yaw_rad,
        drawn.mass_kg,
        drawn.friction,
    )
    if name == "tuna_can":  # palm down: the top placement moves the hand with the error
        drawn, forced = top_placement(obj, drawn), top_placement(obj, forced)
    assert forced.palm_pos_m != drawn.palm_pos_m

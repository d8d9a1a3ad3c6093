"""Object shapes in the simulator (graspctl.rig.sim.shapes): every kind compiles into the scene
with the profile's mass and extents, a rounded box is rounded, a mug's handle stands out with a
hole, and a centre-of-mass offset lands in the body's inertial."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from graspctl.config import from_data
from graspctl.profiles import ObjectProfile, ObjectShape, load_object, load_rig
from graspctl.rig.sim import placement, scene, shapes

ROOT = Path(__file__).resolve().parents[2]
NEW_PROFILES = sorted(
    str(p)
    for p in (ROOT / "profiles" / "unseen").glob("*.yaml")
    if load_object(str(p)).shape.kind in ("capsule", "rounded_box", "mug")
    or load_object(str(p)).shape.orientation == "lying"
    or load_object(str(p)).shape.com_offset_m is not None
)
SHAPES: dict[str, dict[str, Any]] = {
    "capsule_standing": {"kind": "capsule", "radius_m": 0.02, "length_m": 0.12},
    "capsule_lying": {"kind": "capsule", "radius_m": 0.015, "length_m": 0.16,
                      "orientation": "lying"},
    "cylinder_lying": {"kind": "cylinder", "radius_m": 0.033, "height_m": 0.12,
                       "orientation": "lying"},
    "rounded_box": {"kind": "rounded_box", "size_m": [0.09, 0.058, 0.032],
                    "corner_radius_m": 0.014},
    "mug": {"kind": "mug", "radius_m": 0.041, "height_m": 0.095, "handle_width_m": 0.032,
            "handle_height_m": 0.07, "handle_radius_m": 0.006},
}  # fmt: skip
AXES = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]


@pytest.fixture(scope="module")
def rig_profile():  # type: ignore[no-untyped-def]
    return load_rig("sim")


def _with_shape(shape: dict[str, Any]) -> ObjectProfile:
    return dataclasses.replace(load_object("bottle"), shape=from_data(ObjectShape, shape, "<test>"))


def _model(rig: Any, obj: ObjectProfile, seed: int = 4) -> tuple[Any, Any, scene.Placement]:
    p = placement.sample_placement(obj, seed)
    m = mujoco.MjModel.from_xml_string(scene.build_mjcf(rig, obj, p))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d, p


def _body_aabb(m: Any) -> tuple[np.ndarray, np.ndarray]:
    """The object's geoms' bounding box in the object body's own frame."""
    b = m.body("object").id
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != b:
            continue
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.geom_quat[g])
        rot = rot.reshape(3, 3)
        centre = m.geom_pos[g] + rot @ m.geom_aabb[g][:3]
        half = np.abs(rot) @ m.geom_aabb[g][3:]
        lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
    return lo, hi


def _expected_aabb(s: ObjectShape) -> tuple[list[float], list[float]]:
    """The bounding box each kind should have, from the profile's own fields."""
    r = s.radius_m or 0.0
    if s.kind == "rounded_box":
        assert s.size_m is not None
        x, y, z = s.size_m
        return [-x / 2, -y / 2, 0.0], [x / 2, y / 2, z]
    if s.kind == "mug":
        assert s.height_m is not None and s.handle_width_m is not None
        return [-r, -r, 0.0], [r + s.handle_width_m, r, s.height_m]
    length = s.length_m if s.kind == "capsule" else s.height_m
    assert length is not None
    if s.orientation == "lying":  # the axis along the body's x, resting on its side
        return [-length / 2, -r, 0.0], [length / 2, r, 2 * r]
    return [-r, -r, 0.0], [r, r, length]


@pytest.mark.parametrize("source", sorted(SHAPES) + NEW_PROFILES, ids=lambda s: Path(s).stem)
def test_each_kind_compiles_with_the_profiles_mass_and_extents(rig_profile, source: str) -> None:  # type: ignore[no-untyped-def]
    obj = load_object(source) if source.endswith(".yaml") else _with_shape(SHAPES[source])
    m, _, p = _model(rig_profile, obj)
    b = m.body("object").id
    assert m.body_mass[b] == pytest.approx(p.mass_kg, rel=1e-4)
    assert np.all(m.body_inertia[b] > 0)
    lo, hi = _body_aabb(m)
    want_lo, want_hi = _expected_aabb(obj.shape)
    assert lo == pytest.approx(want_lo, abs=1e-5), obj.shape
    assert hi == pytest.approx(want_hi, abs=1e-5), obj.shape
    # The footprint the placement rules use is the model's.
    support = [shapes.footprint_support_m(obj.shape, ux, uy) for ux, uy in AXES]
    assert support == pytest.approx([hi[0], hi[1], -lo[0], -lo[1]], abs=1e-5)
    assert obj.shape.height_extent_m() == pytest.approx(hi[2] - lo[2], abs=1e-5)
    half = obj.shape.height_extent_m() / 2
    if obj.shape.com_offset_m is None and obj.shape.kind != "mug":
        # A uniform symmetric shape: its centre of mass is its middle (a foot under a rounded
        # end carries its small share of the mass at the bottom).
        tol = shapes.FOOT_MASS_SHARE * half + 1e-6
        assert m.body_ipos[b] == pytest.approx([0.0, 0.0, half], abs=tol)


def _ray(m: Any, d: Any, start: np.ndarray, direction: np.ndarray) -> float:
    """A ray against the object's geoms only, given in the object body's frame: the distance to
    its surface (negative: a miss)."""
    b = m.body("object").id
    rot = d.xmat[b].reshape(3, 3)
    origin, u = d.xpos[b] + rot @ start, rot @ direction
    hits = [
        mujoco.mju_rayGeom(
            d.geom_xpos[g], d.geom_xmat[g], m.geom_size[g], origin, u, int(m.geom_type[g])
        )
        for g in range(m.ngeom)
        if m.geom_bodyid[g] == b
    ]
    return min((h for h in hits if h >= 0), default=-1.0)


def test_rounded_box_has_round_vertical_edges(rig_profile) -> None:  # type: ignore[no-untyped-def]
    obj = _with_shape(SHAPES["rounded_box"])
    m, d, _ = _model(rig_profile, obj)
    hx, hy, hz = (v / 2 for v in SHAPES["rounded_box"]["size_m"])
    rc = SHAPES["rounded_box"]["corner_radius_m"]
    u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    centre = np.array([hx - rc, hy - rc, hz])  # axis of the corner's cylinder
    # From 50 mm out along the diagonal, the surface is rc from the corner's axis; a sharp box
    # corner would be (sqrt(2) - 1) rc nearer.
    assert _ray(m, d, centre + 0.05 * u, -u) == pytest.approx(0.05 - rc, abs=1e-6)
    # The flat faces are where a box's are.
    assert _ray(m, d, np.array([0.1, 0.0, hz]), np.array([-1.0, 0, 0])) == pytest.approx(0.1 - hx)
    assert _ray(m, d, np.array([0.0, 0.1, hz]), np.array([0, -1.0, 0])) == pytest.approx(0.1 - hy)


def test_mug_handle_stands_out_on_one_side_with_a_hole(rig_profile) -> None:  # type: ignore[no-untyped-def]
    sh = SHAPES["mug"]
    obj = _with_shape(sh)
    m, d, _ = _model(rig_profile, obj)
    r, w, z = sh["radius_m"], sh["handle_width_m"], sh["height_m"] / 2
    out = np.array([-1.0, 0.0, 0.0])
    assert _ray(m, d, np.array([0.2, 0.0, z]), out) == pytest.approx(0.2 - r - w, abs=1e-6)
    assert _ray(m, d, np.array([-0.2, 0.0, z]), -out) == pytest.approx(0.2 - r, abs=1e-6)
    # Through the handle's eye, between the wall and the bar, at mid-height: nothing.
    eye_x = r + (w - 2 * sh["handle_radius_m"]) / 2
    assert _ray(m, d, np.array([eye_x, 0.1, z]), np.array([0.0, -1.0, 0.0])) < 0
    # Above the handle's top the body's wall is all there is.
    above = z + sh["handle_height_m"] / 2 + 0.002
    assert _ray(m, d, np.array([0.2, 0.0, above]), out) == pytest.approx(0.2 - r, abs=1e-6)


@pytest.mark.parametrize(
    ("source", "offset"),
    [("capsule_lying", (0.0, 0.0, 0.04)), ("mug", (0.01, -0.005, 0.0)),
     ("rounded_box", (0.02, 0.01, -0.005)), ("cylinder_lying", (0.01, 0.0, -0.03))],
)  # fmt: skip
def test_com_offset_lands_in_the_body_inertial(
    rig_profile,  # type: ignore[no-untyped-def]
    source: str,
    offset: tuple[float, float, float],
) -> None:
    """The centre of mass moves by the offset (turned with a lying shape); the mass and the
    principal moments stay the uniform shape's."""
    plain = _with_shape(SHAPES[source])
    moved = dataclasses.replace(plain, shape=dataclasses.replace(plain.shape, com_offset_m=offset))
    m0, _, p0 = _model(rig_profile, plain)
    m1, _, p1 = _model(rig_profile, moved)
    b0, b1 = m0.body("object").id, m1.body("object").id
    want = shapes.shape_to_body(plain.shape, offset)
    if plain.shape.orientation == "lying":  # the shape's axis (z) is the body's x
        assert want[0] == offset[2] and want[2] == -offset[0]
    assert m1.body_ipos[b1] - m0.body_ipos[b0] == pytest.approx(want, abs=2e-6)
    assert m1.body_mass[b1] == pytest.approx(m0.body_mass[b0], rel=1e-5)
    assert m1.body_inertia[b1] == pytest.approx(m0.body_inertia[b0], rel=1e-4)
    assert p1.mass_kg == p0.mass_kg


@pytest.mark.parametrize("source", ["capsule_standing", "capsule_lying", "cylinder_lying"])
def test_shapes_rest_on_the_table(rig_profile, source: str) -> None:  # type: ignore[no-untyped-def]
    """Left alone, a standing capsule stays up on its foot and a lying shape stays put."""
    obj = _with_shape(SHAPES[source])
    m, d, _ = _model(rig_profile, obj)
    b = m.body("object").id
    start = d.xipos[b].copy()
    for _ in range(250):  # 0.5 s
        mujoco.mj_step(m, d)
    assert d.xipos[b] == pytest.approx(start, abs=1e-3)

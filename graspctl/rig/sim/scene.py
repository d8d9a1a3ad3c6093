"""The simulated scene: trial placement from a seed, and the MJCF of hand, arm, table and object.

Frames and kinematics (Shadow facts; docs/sensors.md):

- **Palm frame** as in Shadow's URDF: ``x`` across the palm towards the first finger and thumb,
  ``y`` out of the back of the hand (the palm faces ``-y``), ``z`` from the wrist towards the
  fingertips. Knuckles (J4) at FF (33, 0, 95) mm, MF (11, 0, 99), RF (-11, 0, 95), LF (-33, 0,
  86.6) (Shadow E-series hand; the little finger's metacarpal joint LFJ5 is not modelled: held at
  0). J4 abducts about ``y``; J3, J2, J1 flex about ``x`` (positive flexes towards the palm).
  Proximal 45 mm, middle 25 mm, distal 26 mm; capsules of 9.5 mm radius (the BioTac SP tip is a
  little wider than the Shadow phalanges).
- **Thumb**: base at (34, -8.6, 29) mm, tilted 45 deg about ``y`` (Shadow E-series). THJ5
  rotates the thumb about its base axis, THJ4 swings it out of the palm plane (the paper's pre-grasp
  "thumb bent at the base to 70 deg"), THJ3 is a small flex at the hub, THJ2 a flex of the middle
  phalanx about the hub's ``-y``, THJ1 the distal flex. Proximal 38 mm, middle 32 mm, distal
  ~27 mm.
- **J1/J2 coupling**. The Shadow hand drives J0 = J1 + J2 with one tendon; its driver takes a J0
  target and the hand splits it (J2 first up to 90 deg, then J1: J1 <= J2). Here each of J2 and
  J1 has its own position servo, and :class:`~graspctl.rig.sim.rig.SimHand` feeds them the J0
  split of whatever J1/J2 targets arrive (as Shadow's J0 controller would): robust, and it keeps
  J1 <= J2 by construction.
- **Servos**: position servos, full torque at a 15 deg lead (so the controller's
  ``max_lead_deg`` maps onto the servo's torque range), torque capped at ``servo_torque_nm``
  times a per-joint factor (the Shadow motor hand's strain-gauge torque control is of the order of
  1-2.4 Nm; uncapped servos gave 75 N fingertip forces in the probe, docs/sensors.md).
- **Arm**: a Cartesian lift (three slide joints with stiff servos; the UR-10 is position-controlled
  and far stiffer than the contacts). The lift uses an integrated-velocity servo whose reference
  saturates at the target height; its velocity ramps at ``sim.arm_acceleration_mps2`` (set per
  10 ms in :mod:`graspctl.rig.sim.engine`, as a UR's movel accelerates and decelerates). The hand is
  gravity-compensated (the UR-10 carries it; the Shadow servos hold their own fingers).

World placement (why side-on, fingers horizontal): the palm stands vertical facing the object
(world ``+x``), the fingers point sideways (world ``-y``), the first finger on top and the thumb
on top by the wrist. Flexing J3 then sweeps each proximal phalanx horizontally onto the object,
J2/J1 wrap the middle and distal phalanges around its far side, and the thumb closes from the wrist
side: a power grasp whose normal forces are horizontal, so friction carries the weight in the lift.
Fingers pointing up would curl over the top of a tall object; a hand above pointing down cannot
reach round a 20 cm bottle and leaves boxes to two fingertip contacts. Side-on is also how the
paper's pictures approach the objects.

Pre-grasp placement (the arm's / operator's job; the controller never sees any of it): the object's
axis over the palm ``GRASP_Z_PALM_M`` along the fingers (10 mm short of the knuckles), its near
side ``PALM_STANDOFF_M`` off the palm's face; the profile's random offset is the placement error
(along the fingers: moves the object along the palm, at most ``MAX_ALONG_ERROR_PAST_KNUCKLE_M``
past the knuckles; along the palm normal: only widens the gap); then :func:`clear_placement`
stands the hand off until no hand geom (the pre-shaped thumb on tall objects) is within
``PREGRASP_CLEARANCE_M`` of the object. An object shorter than the little finger's clearance
height is grasped with the wrist rolled (:func:`palm_tilt_deg`), and the arm raises the tilted
hand until its lowest geom clears the table. The object stays at the world origin; the hand moves.

Size: the placement rules and the MJCF they position are kept together, because every
placement constant is a distance in that model. The object's own geometry (each shape kind's geoms,
its footprint, an off-centre mass) is in :mod:`graspctl.rig.sim.shapes`.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from dataclasses import dataclass

import numpy as np

from graspctl.control.params import Approach
from graspctl.frames import FINGERS, joint_name
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.sim.shapes import footprint_size_m, footprint_support_m, object_geoms

# ------------------------------------------------------------------------ Shadow kinematics ---

KNUCKLE_POS_M: dict[str, tuple[float, float, float]] = {
    # Shadow E-series hand, palm frame (the LF metacarpal's J5 held at 0).
    "ff": (0.033, 0.0, 0.095),
    "mf": (0.011, 0.0, 0.099),
    "rf": (-0.011, 0.0, 0.095),
    "lf": (-0.033, 0.0, 0.0866),
}
J4_AXIS: dict[str, tuple[float, float, float]] = {
    "ff": (0.0, -1.0, 0.0),
    "mf": (0.0, -1.0, 0.0),
    "rf": (0.0, 1.0, 0.0),
    "lf": (0.0, 1.0, 0.0),
}
PROXIMAL_M = 0.045
MIDDLE_M = 0.025
DISTAL_M = 0.026
LINK_RADIUS_M = 0.0095
TH_BASE_POS_M = (0.034, -0.00858, 0.029)
TH_BASE_QUAT = (0.92388, 0.0, 0.382683, 0.0)  # 45 deg about palm y
TH_PROXIMAL_M = 0.038
TH_MIDDLE_M = 0.032
TH_RADIUS_M = 0.0100

FSR_PAD_HALF_M = (0.0075, 0.001, 0.012)
"""Half extents (across, thickness, along) of the FSR pad on a proximal phalanx: a ~15 x 24 mm
Interlink 400-series pad under its rubber cover, on the palm side only (a real pad feels nothing
on the back or the sides of the finger)."""
FSR_PAD_PROUD_M = 0.0008
"""How far the pad stands proud of the phalanx's surface, so palm-side contacts load it."""

LEAD_FOR_FULL_TORQUE_RAD = math.radians(15.0)
"""Servo gain: full torque at this lead (the controller's default ``max_lead_deg``)."""

TORQUE_FACTOR: dict[int, float] = {4: 0.5, 3: 1.0, 2: 0.6, 1: 0.6}
"""Per finger joint, fraction of ``servo_torque_nm`` (abduction and distal joints are weaker)."""
TH_TORQUE_FACTOR: dict[int, float] = {5: 1.0, 4: 1.0, 3: 0.6, 2: 0.8, 1: 0.6}

PALM_STANDOFF_M = 0.004
"""Gap from the palm's face to the object's near side in the pre-grasp pose, before the placement
error: the arm brings the palm up to the object and stops a few mm short of touching it (the
operator's job in the paper's scenario). At the old 12 mm the FSR pad (10.5-34.5 mm along the
proximal phalanx) could not reach a 33 mm-radius object at any J3 angle: the phalanx's end swept
it away from the palm instead."""
NORMAL_ERROR_FRACTION = 0.5
"""The offset's component along the palm normal widens the gap by this fraction of its size
(either sign): an arm that stops short of the object errs away from it, never into it."""
PREGRASP_CLEARANCE_M = 0.003
"""No hand geom (palm, thumb, fingers) may be closer than this to the object in the pre-grasp
pose: where the sampled placement would touch (the pre-shaped thumb over a tall object), the arm
stands the hand off along the separating direction until it is clear (:func:`clear_placement`)."""
GRASP_Z_PALM_M = 0.085
"""Palm-frame z (along the fingers) of the object's axis: over the palm, 10 mm short of the
knuckles (z = 95-99 mm). With the near side a few mm off the palm, the flexing proximal
phalanx then meets the object on its FSR pad (at ~25-33 mm along it, J3 ~ 35-60 deg) for any
object radius (the distance knuckle -> object axis and the pad's contact offset grow together
with the radius), and the flexed fingers close around the object's far side towards the palm."""
SMALL_SHORT_GRASP_Z_PALM_M = 0.093
"""``GRASP_Z_PALM_M`` for a short object (grasped with the wrist rolled, :func:`palm_tilt_deg`)
whose near side is at most ``SMALL_HALF_WIDTH_M`` from its axis: 2 mm short of the knuckles.
Placed towards the wrist by the placement error, a small short object sat beyond the fingers'
reach for a wrap round its middle: they closed over its top and slid off it on the lift (the
tomato failed 4 of 8 first tries in one session's benchmark runs, every failed draw 11-16 mm
towards the wrist, rendered). On stratified random seeds of the tuning objects this affects
(the tomato, dev_small_ball, dev_cyl68, dev_box70, the jello box; 6 seeds each placed over 8 mm
towards the wrist and 6 over 8 mm towards the fingertips, plus 8 unstratified seeds of the first
three): 81/84 first try against 77/84 at 85 mm, the same seeds, 5 trials won and 1 lost (the
jello box, placed past the knuckles)."""
SMALL_HALF_WIDTH_M = 0.035
"""Half-width (palm to axis) up to which a short object counts as small for the placement."""
MAX_ALONG_ERROR_PAST_KNUCKLE_M = 0.010
"""The placement error along the fingers puts the object's axis at most this far past the
knuckle line (an operator puts the object in front of the palm, not in front of the fingers)."""
GRASP_X_PALM_M = 0.008
"""Palm-frame x (across the palm) of the object's grasp height: between FF and MF, under the
thumb, so thumb and fingers squeeze without a large tilting moment."""
SHORT_OBJECT_ROLL_DEG = -25.0
"""Wrist roll (about the fingers' axis; negative tips the palm's top, thumb side, towards the
object) for objects whose centre is below the little finger's clearance height: see
:func:`palm_tilt_deg`. Swept -10 to -30 deg on the small spheres; -25 held them all."""
WRAP_DEPTH_M = PROXIMAL_M
"""Deepest box side (along the palm normal) the fingers can close round: a proximal phalanx's
length. A box thicker than this both ways is presented with its narrower side along the
fingers instead (:func:`presented_yaw`)."""
BOX_KINDS = ("box", "rounded_box")
"""Kinds with flat sides, presented and grasped as boxes (a rounded box is a box here)."""
ELLIPSOID_GRASP_FRACTION = 0.42
"""An ellipsoid (an egg, a mustard bottle: its sides bulge) is grasped this far up its height,
below its equator, instead of at half. The first finger and the thumb stand above the palm's
grasp point, and on a bulging side above the equator their normal forces push the object down:
heavy ones slid out in the lift ("lost on the way up"). Lower, more of the grip is under the
bulge. Chosen on objects outside the held-out set: 13 standing ellipsoids (six heavy and
slippery, 0.3-0.7 kg and friction 0.3-0.5; five from benchmarks/random_objects.py, object seed
871186, in the second and third runs; the soft toy; the dev tall egg), three runs paired at 0.5
and 0.42 (seeds 428820, 725331, 463873; 380897, 112970, 477595, 994678; 853356, 452659,
622226, 550931): 108 of 128 first try at 0.5, 114 at 0.42. Counted by object, 7 more held and 1
fewer, all of them heavy ones. At 0.35, 21 of 24 held on the first seeds, against 22 at 0.42.
The same rule left spheres unchanged (37 of 48 either way, seeds 920172, 329926, 994210), so
it is for ellipsoids only."""
MAX_GRASP_HEIGHT_M = 0.11
LOWEST_FINGER_CLEARANCE_M = 0.004
PALM_FACE_M = 0.012
"""The palm's face below the palm frame's origin (the palm box's half-thickness)."""
TABLE_TOP_Z_M = 0.0

PALM_TO_WORLD = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""Columns: palm x, y, z in world. Palm x up, palm normal (-y) towards +x, fingers towards -y."""


def finger_joints(finger: str) -> tuple[str, ...]:
    """Shadow joint names of one digit, base first."""
    if finger == "th":
        return tuple(joint_name("th", i) for i in (5, 4, 3, 2, 1))
    return tuple(joint_name(finger, i) for i in (4, 3, 2, 1))


ALL_JOINTS: tuple[str, ...] = tuple(j for f in FINGERS for j in finger_joints(f))


# ------------------------------------------------------------------------------ placement ---


@dataclass(frozen=True)
class Placement:
    """One trial's randomised scene (drawn from the object profile's ``randomise`` ranges)."""

    seed: int
    offset_xy_m: tuple[float, float]
    """Object offset from its nominal place, world x (towards/away from the palm) and y."""
    yaw_rad: float
    mass_kg: float
    friction: float
    object_xy_m: tuple[float, float]
    palm_pos_m: tuple[float, float, float]
    """World position of the palm-frame origin in the pre-grasp pose."""
    grasp_height_m: float
    palm_tilt_deg: tuple[float, float] = (0.0, 0.0)
    """Pre-grasp wrist tilt (roll about the fingers' axis, pitch about the palm normal) from the
    upright side-on pose (:func:`palm_tilt_deg`)."""
    approach: Approach = "side"
    """``side`` (the paper's) or ``top`` (palm down over the object: graspctl.rig.sim.approach)."""


def _near_half_width(obj: ObjectProfile, yaw_rad: float = 0.0) -> float:
    """Distance from the object's vertical axis to its side facing the palm (world ``-x``),
    with the object turned by ``yaw_rad``: what an arm bringing the palm up to the object's near
    side sees. A box's or ellipsoid's extent towards the palm depends on the yaw; the profile's
    x half-size alone put the palm 30 mm off a football lying across the palm's normal (the
    fingers then curled in the gap: limit_without_pad on every finger, never lifted). The same
    holds for a rounded box, a lying cylinder or capsule, and a mug turned so its handle shows."""
    # World -x in the body frame turned by the yaw.
    return footprint_support_m(obj.shape, -math.cos(yaw_rad), math.sin(yaw_rad))


def presented_yaw(obj: ObjectProfile, drawn_yaw_rad: float) -> float:
    """The object's yaw once the arm has turned the hand to face it the way an operator would.

    An arm approaches a box face-on and an elongated object end-on or side-on by choice, not at
    whatever angle it lies: for boxes and ellipsoids the drawn yaw is kept only as the residual
    misalignment (within +-45 deg of the chosen pose), and the pose is picked by eye from the
    footprint:

    - a box thin enough for the fingers to close round (its thinner side <= ``WRAP_DEPTH_M``)
      shows the palm its broad face, so the fingers wrap the thin side; a thicker box shows its
      narrow side along the fingers, squeezed end to end between the thumb (on the wrist side)
      and the flexed fingers; a rounded box is a box here;
    - an ellipsoid shows the palm one end of its longer horizontal axis (that axis along the
      palm normal): the fingers close round its short, ball-like section, and its extent along
      the fingers stays within the palm, where the pre-shaped thumb does not push it out in
      front of the fingertips. A cylinder or capsule lying on its side is shown the same way
      (its footprint's longer side along the palm normal);
    - a mug shows the palm the side opposite its handle: the fingers close round the body, the
      handle stands out behind it, away from the palm (to the side it would be in the fingers'
      or the pre-shaped thumb's sweep). Its residual is the same +-45 deg.

    A ``com_offset_m`` cannot be seen: where it breaks the half-turn symmetry of a box or a
    lying shape, which end faces the palm is the drawn yaw's (the pose nearer to it of the two
    half a turn apart).

    Measured on random seeds: the 60 mm-deep electronics box presented broad face first left
    its far half in front of the fingertips, which pushed it away: 2/4 (seeds 9224-9227), turned
    5/5 and 5/6 (23281-23285, 18487-18492). The football at any yaw 2/6, long axis along the
    fingers 0/6, end-on 4/6 (9252-9257) and 8/10 (28802-28811). Spheres, cylinders, standing
    capsules and glasses look the same from every side and keep the drawn yaw.
    """
    s = obj.shape
    quarter = math.pi / 2
    residual = quarter_turn_residual(drawn_yaw_rad)
    if s.kind == "mug":
        return residual  # at yaw 0 the handle (the body's +x) points away from the palm
    if s.kind not in (*BOX_KINDS, "ellipsoid") and s.orientation != "lying":
        return drawn_yaw_rad
    fx, fy = footprint_size_m(s)
    x_thinner = fx <= fy
    if s.kind in BOX_KINDS:
        # At yaw 0 the box's x side lies along the palm normal (its depth from the palm).
        want_x_deep = x_thinner == (min(fx, fy) <= WRAP_DEPTH_M)
    else:
        want_x_deep = not x_thinner
    yaw = residual + (0.0 if want_x_deep else quarter)
    if s.com_offset_m is not None and math.cos(drawn_yaw_rad - yaw) < 0.0:
        yaw += math.pi
    return yaw


def quarter_turn_residual(yaw_rad: float) -> float:
    """``yaw_rad`` less the nearest multiple of a quarter turn (within +-45 deg): how far a
    shape with four-fold symmetric poses lies from the nearest of them."""
    quarter = math.pi / 2
    return (yaw_rad + quarter / 2) % quarter - quarter / 2


def _knuckle_z() -> float:
    return min(k[2] for f, k in KNUCKLE_POS_M.items() if f != "lf")


def grasp_height_m(obj: ObjectProfile) -> float:
    """Height above the table the arm brings the palm's grasp point to (as an operator would)."""
    s = obj.shape
    if s.kind == "stemmed_glass":
        assert s.stem_height_m is not None and s.height_m is not None
        h = s.stem_height_m + 0.5 * s.height_m
    elif s.kind == "ellipsoid":
        h = ELLIPSOID_GRASP_FRACTION * s.height_extent_m()
    else:
        h = 0.5 * s.height_extent_m()
    h = min(h, MAX_GRASP_HEIGHT_M)
    # The little finger (palm x = -33 mm, i.e. 33 mm + GRASP_X below the grasp point) must clear
    # the table.
    lowest = -KNUCKLE_POS_M["lf"][0] + GRASP_X_PALM_M + LINK_RADIUS_M + LOWEST_FINGER_CLEARANCE_M
    return max(h, lowest)


def palm_tilt_deg(obj: ObjectProfile) -> tuple[float, float]:
    """The arm's wrist tilt for this object's size (roll about the fingers' axis, pitch about the
    palm normal), from the upright side-on pose.

    An object shorter than the little finger's clearance height (its centre below the palm's
    grasp point, so the thumb base stands 40-50 mm above it and the pre-shaped thumb presses its
    top) is grasped with the wrist rolled ``SHORT_OBJECT_ROLL_DEG``: the palm faces partly down
    over the object, the thumb (which stands out of the palm) comes down to its equator and the
    palm's face covers its top, so it cannot squeeze out towards the wrist in the lift.
    """
    if grasp_height_m(obj) <= 0.5 * obj.shape.height_extent_m() + 1e-9:
        return (0.0, 0.0)
    return (SHORT_OBJECT_ROLL_DEG, 0.0)


def palm_to_world(tilt_deg: tuple[float, float]) -> np.ndarray:
    """Palm-to-world rotation: the upright side-on pose, rolled about palm z then pitched about
    palm y (both in the palm's own frame)."""
    a, b = (math.radians(t) for t in tilt_deg)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    rotation: np.ndarray = PALM_TO_WORLD @ rz @ ry
    return rotation


def trial_seed_sequence(obj_name: str, seed: int, stream: int = 0) -> np.random.SeedSequence:
    """The random stream of one (object, seed) trial.

    The object's name is hashed into the entropy (crc32), so seed k draws an independent
    placement for every object: with the seed alone, seed k put every object at the same offset,
    yaw and mass/friction position, and "seeds 0-4" was five placements in all. ``stream``
    separates independent uses (placement, sensor noise) of the same trial.
    """
    name_key = zlib.crc32(obj_name.encode("utf-8")) & 0xFFFFFFFF
    return np.random.SeedSequence([int(seed) & 0xFFFFFFFF, name_key, int(stream)])


def sample_placement(
    obj: ObjectProfile, seed: int, offset_xy_m: tuple[float, float] | None = None
) -> Placement:
    """Draw offset (uniform in a disc), yaw, mass and friction from the profile, from ``seed``
    and the object's name (:func:`trial_seed_sequence`: independent draws per object).

    ``offset_xy_m`` puts the placement error there instead of drawing it (the offset's draws are
    still made, so yaw, mass and friction are the seed's): benchmarks/bench_placement.py maps
    the error's disc cell by cell with it."""
    g = np.random.default_rng(trial_seed_sequence(obj.name, seed))
    r = obj.randomise
    rad = r.offset_m * math.sqrt(g.uniform())
    ang = g.uniform(-math.pi, math.pi)
    off = (rad * math.cos(ang), rad * math.sin(ang))
    if offset_xy_m is not None:
        off = (float(offset_xy_m[0]), float(offset_xy_m[1]))
    yaw = presented_yaw(obj, math.radians(g.uniform(*r.yaw_deg)))
    mass = float(g.uniform(*r.mass_kg))
    mu = float(g.uniform(*r.friction))
    h = grasp_height_m(obj)
    # Object axis in the palm frame: GRASP_X across, GRASP_Z along the fingers, the near side
    # PALM_STANDOFF off the palm's face. The sampled offset is the operator's placement error:
    # its world-y part (along the fingers) moves the object along the palm, its world-x part
    # (along the palm normal) only ever widens the gap (the arm stops short, it does not push).
    gap = PALM_STANDOFF_M + NORMAL_ERROR_FRACTION * abs(off[0])
    tilt = palm_tilt_deg(obj)
    near = _near_half_width(obj, yaw)
    small_short = tilt != (0.0, 0.0) and near <= SMALL_HALF_WIDTH_M  # what an operator sees
    z_axis = SMALL_SHORT_GRASP_Z_PALM_M if small_short else GRASP_Z_PALM_M
    z_along = min(z_axis - off[1], _knuckle_z() + MAX_ALONG_ERROR_PAST_KNUCKLE_M)
    y_p = -(PALM_FACE_M + gap + near)
    grasp_in_palm = np.array([GRASP_X_PALM_M, y_p, z_along])
    obj_xy = (0.0, 0.0)
    nominal_obj = np.array([obj_xy[0], obj_xy[1], h])
    palm = nominal_obj - PALM_TO_WORLD @ grasp_in_palm
    if tilt != (0.0, 0.0):
        # Tilt the hand about the object's centre (its palm-frame position is kept).
        centre = np.array([obj_xy[0], obj_xy[1], 0.5 * obj.shape.height_extent_m()])
        in_palm = PALM_TO_WORLD.T @ (centre - palm)
        palm = centre - palm_to_world(tilt) @ in_palm
    return Placement(
        seed=seed,
        offset_xy_m=off,
        yaw_rad=yaw,
        mass_kg=mass,
        friction=mu,
        object_xy_m=obj_xy,
        palm_pos_m=(float(palm[0]), float(palm[1]), float(palm[2])),
        grasp_height_m=h,
        palm_tilt_deg=tilt,
    )


def _hand_clearance(
    rig: RigProfile, obj: ObjectProfile, placement: Placement
) -> tuple[float, bool]:
    """Smallest distance from the object to any colliding hand geom in the pre-grasp pose, and
    whether the nearest hand geom is the thumb's."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(build_mjcf(rig, obj, placement))
    d = mujoco.MjData(m)
    for j, v in pregrasp_targets_rad(rig).items():
        d.qpos[m.joint(j).qposadr[0]] = v
    mujoco.mj_forward(m, d)
    obj_body = m.body("object").id
    arm = m.body("arm").id
    thumb = m.body("th_base").id
    hand = [
        g
        for g in range(m.ngeom)
        if m.geom_contype[g] and _in_subtree(m, int(m.geom_bodyid[g]), arm)
    ]
    objs = [g for g in range(m.ngeom) if m.geom_bodyid[g] == obj_body]
    best, by_thumb = math.inf, False
    fromto = np.zeros(6)
    for go in objs:
        for gh in hand:
            dist = mujoco.mj_geomDistance(m, d, go, gh, 0.05, fromto)
            if dist < best:
                best = dist
                by_thumb = _in_subtree(m, int(m.geom_bodyid[gh]), thumb)
    return best, by_thumb


def _table_clearance(rig: RigProfile, obj: ObjectProfile, placement: Placement) -> float:
    """Height above the table top of the lowest colliding hand geom in the pre-grasp pose."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(build_mjcf(rig, obj, placement))
    d = mujoco.MjData(m)
    for j, v in pregrasp_targets_rad(rig).items():
        d.qpos[m.joint(j).qposadr[0]] = v
    mujoco.mj_forward(m, d)
    arm = m.body("arm").id
    table = m.geom("table").id
    fromto = np.zeros(6)
    best = math.inf
    for g in range(m.ngeom):
        if m.geom_contype[g] and _in_subtree(m, int(m.geom_bodyid[g]), arm):
            best = min(best, mujoco.mj_geomDistance(m, d, table, g, 0.5, fromto))
    return best


def _in_subtree(m: object, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(m.body_parentid[body])  # type: ignore[attr-defined]
    return False


def clear_placement(rig: RigProfile, obj: ObjectProfile, placement: Placement) -> Placement:
    """Stand the pre-grasp hand off the object until every hand geom is at least
    ``PREGRASP_CLEARANCE_M`` from it, as an arm placing a hand next to an object would: the
    pre-shaped thumb (THJ4 = 70 deg sticks it ~9 cm out of the palm, on the wrist side) must not
    start the trial pressed on a tall object, or the tare rightly refuses.

    Where the thumb is the nearest, the hand slides back along the fingers (the object ends up
    nearer the knuckles, the thumb beside it on the wrist side, where it opposes the fingers);
    where the palm or a finger is, the hand backs off along the palm normal. The placement error
    drawn from the seed (``offset_xy_m``) is kept.
    """
    p = placement
    r = palm_to_world(p.palm_tilt_deg)
    along = r[:, 2]  # palm z (towards the fingertips) in world
    normal = -r[:, 1]  # out of the palm's face, towards the object
    if p.palm_tilt_deg != (0.0, 0.0):
        # A tilted hand: the arm raises it until its lowest geom clears the table (palm down,
        # only raises: its height above the object is the approach's own).
        low = _table_clearance(rig, obj, p)
        need = LOWEST_FINGER_CLEARANCE_M - low
        if p.approach == "top":
            need = max(need, 0.0)
        palm = np.array(p.palm_pos_m) + np.array([0.0, 0.0, need])
        p = dataclasses.replace(p, palm_pos_m=(float(palm[0]), float(palm[1]), float(palm[2])))
    for _ in range(60):
        dist, by_thumb = _hand_clearance(rig, obj, p)
        if dist >= PREGRASP_CLEARANCE_M:
            return p
        shift = min(PREGRASP_CLEARANCE_M - dist, 0.01) + 0.0005
        # Moving the hand by -shift * along puts the object shift further along the fingers.
        move = -shift * (along if by_thumb else normal)
        palm = np.array(p.palm_pos_m) + move
        p = dataclasses.replace(p, palm_pos_m=(float(palm[0]), float(palm[1]), float(palm[2])))
    return p


def pregrasp_targets_rad(rig: RigProfile) -> dict[str, float]:
    """Pre-grasp pose: fingers extended (0), thumb pre-shaped from the profile's pregrasp_deg."""
    out = dict.fromkeys(ALL_JOINTS, 0.0)
    for fj in rig.hand.fingers.values():
        for j, v in fj.pregrasp_deg.items():
            out[j] = math.radians(v)
    if "th" in rig.hand.fingers:
        base = rig.hand.fingers["th"]
        if joint_name("th", 4) not in base.pregrasp_deg:
            out[joint_name("th", 4)] = math.radians(rig.control.pregrasp_thumb_base_deg)
    return out


# ----------------------------------------------------------------------------------- MJCF ---


def _f(v: object) -> str:
    if isinstance(v, (tuple, list, np.ndarray)):
        return " ".join(f"{float(x):.6g}" for x in v)
    return f"{float(v):.6g}"  # type: ignore[arg-type]


def _quat_z(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _mat_to_quat(m: np.ndarray) -> tuple[float, float, float, float]:
    q = np.zeros(4)
    import mujoco

    mujoco.mju_mat2Quat(q, np.ascontiguousarray(m, dtype=np.float64).reshape(9))
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _object_solref(obj: ObjectProfile) -> tuple[str, str]:
    """Contact softness. Rigid: MuJoCo's default. Compliant: a longer time constant.

    MuJoCo's soft contact has a time constant, not a stiffness; 0.02 s (the default) behaves
    like a few 10^4 N/m on these masses, so ``tc = 0.02 s * sqrt(2e4 / k)`` maps the profile's
    ``stiffness_n_per_m`` onto it (800 N/m -> 0.1 s: the soft toy squashes by several mm).
    """
    c = obj.compliance
    if c.stiffness_n_per_m is None:
        return "0.02 1", "0.9 0.95 0.001 0.5 2"
    tc = 0.02 * math.sqrt(2.0e4 / c.stiffness_n_per_m)
    return f"{tc:.4g} {c.damping_ratio:.3g}", "0.8 0.95 0.004 0.5 2"


def _object_geoms(obj: ObjectProfile, mass: float, mu: float) -> str:
    s = obj.shape
    solref, solimp = _object_solref(obj)
    alpha = 0.35 if s.kind == "stemmed_glass" else 1.0  # glass: drawn see-through
    rgba = f"0.85 0.45 0.2 {alpha}" if obj.material == "hard" else f"0.9 0.75 0.3 {alpha}"
    common = (
        f'friction="{mu:.4g} 0.004 0.0001" solref="{solref}" solimp="{solimp}" condim="4" '
        f'contype="1" conaffinity="3" rgba="{rgba}"'
    )
    return object_geoms(s, mass, common)


def _finger_xml(rig: RigProfile, f: str) -> str:
    kx, ky, kz = KNUCKLE_POS_M[f]
    lim = rig.hand.joint_limits

    def rng(j: int) -> str:
        jl = lim[joint_name(f, j)]
        return f"{math.radians(jl.lower_deg):.6g} {math.radians(jl.upper_deg):.6g}"

    r = LINK_RADIUS_M
    F = f.upper()
    return f"""
      <body name="{f}_knuckle" pos="{_f((kx, ky, kz))}">
        <joint name="rh_{F}J4" axis="{_f(J4_AXIS[f])}" range="{rng(4)}"/>
        <inertial pos="0 0 0" mass="0.008" diaginertia="3e-7 3e-7 3e-7"/>
        <geom class="visual" type="sphere" size="0.0105" rgba="0.7 0.7 0.72 1"/>
        <body name="{f}_proximal">
          <joint name="rh_{F}J3" axis="1 0 0" range="{rng(3)}"/>
          <geom name="{f}_proximal" class="link" type="capsule" size="{r}"
                fromto="0 0 0.004 0 0 {PROXIMAL_M - 0.004}" rgba="0.25 0.25 0.27 1"/>
          <geom name="{f}_fsr" class="link" type="box" size="{_f(FSR_PAD_HALF_M)}"
                pos="0 {-(r + FSR_PAD_PROUD_M - FSR_PAD_HALF_M[1]):.5f} {PROXIMAL_M / 2}"
                rgba="0.1 0.5 0.9 1"/>
          <body name="{f}_middle" pos="0 0 {PROXIMAL_M}">
            <joint name="rh_{F}J2" axis="1 0 0" range="{rng(2)}"/>
            <geom name="{f}_middle" class="link" type="capsule" size="{r}"
                  fromto="0 0 0.003 0 0 {MIDDLE_M - 0.003}" rgba="0.25 0.25 0.27 1"/>
            <body name="{f}_distal" pos="0 0 {MIDDLE_M}">
              <joint name="rh_{F}J1" axis="1 0 0" range="{rng(1)}"/>
              <geom name="{f}_biotac" class="skin" type="capsule" size="{r}"
                    fromto="0 0 0.004 0 0 {DISTAL_M - r + 0.0015:.4f}"/>
              <site name="{f}_tip" pos="0 0 {DISTAL_M}" size="0.002"/>
            </body>
          </body>
        </body>
      </body>"""


def _thumb_xml(rig: RigProfile) -> str:
    lim = rig.hand.joint_limits

    def rng(j: int) -> str:
        jl = lim[joint_name("th", j)]
        return f"{math.radians(jl.lower_deg):.6g} {math.radians(jl.upper_deg):.6g}"

    r = TH_RADIUS_M
    return f"""
      <body name="th_base" pos="{_f(TH_BASE_POS_M)}" quat="{_f(TH_BASE_QUAT)}">
        <joint name="rh_THJ5" axis="0 0 -1" range="{rng(5)}"/>
        <inertial pos="0 0 0" mass="0.01" diaginertia="2e-7 2e-7 2e-7"/>
        <geom class="visual" type="sphere" size="0.013" rgba="0.7 0.7 0.72 1"/>
        <body name="th_proximal">
          <joint name="rh_THJ4" axis="1 0 0" range="{rng(4)}"/>
          <geom name="th_proximal" class="link" type="capsule" size="{r + 0.001}"
                fromto="0 0 0.008 0 0 {TH_PROXIMAL_M - 0.006}" rgba="0.25 0.25 0.27 1"/>
          <geom name="th_fsr" class="link" type="box"
                size="{_f((FSR_PAD_HALF_M[1], FSR_PAD_HALF_M[0], FSR_PAD_HALF_M[2]))}"
                pos="{-(r + 0.001 + FSR_PAD_PROUD_M - FSR_PAD_HALF_M[1]):.5f} 0 {TH_PROXIMAL_M / 2}"
                rgba="0.1 0.5 0.9 1"/>
          <body name="th_hub" pos="0 0 {TH_PROXIMAL_M}">
            <joint name="rh_THJ3" axis="1 0 0" range="{rng(3)}"/>
            <inertial pos="0 0 0" mass="0.005" diaginertia="1e-6 1e-6 3e-7"/>
            <body name="th_middle">
              <joint name="rh_THJ2" axis="0 -1 0" range="{rng(2)}"/>
              <geom name="th_middle" class="link" type="capsule" size="{r}"
                    fromto="0 0 0.003 0 0 {TH_MIDDLE_M - 0.003}" rgba="0.25 0.25 0.27 1"/>
              <body name="th_distal" pos="0 0 {TH_MIDDLE_M}" quat="0.707107 0 0 -0.707107">
                <joint name="rh_THJ1" axis="1 0 0" range="{rng(1)}"/>
                <geom name="th_biotac" class="skin" type="capsule" size="{LINK_RADIUS_M}"
                      fromto="0 0 0.004 0 0 {DISTAL_M - LINK_RADIUS_M + 0.0015:.4f}"/>
                <site name="th_tip" pos="0 0 {DISTAL_M}" size="0.002"/>
              </body>
            </body>
          </body>
        </body>
      </body>"""


def _actuators_xml(rig: RigProfile) -> str:
    tq = rig.sim.servo_torque_nm
    kp = tq / LEAD_FOR_FULL_TORQUE_RAD
    lines = []
    for f in FINGERS:
        factors = TH_TORQUE_FACTOR if f == "th" else TORQUE_FACTOR
        for j in finger_joints(f):
            idx = int(j[-1])
            t = tq * factors[idx]
            # Weaker joints keep the same lead-to-torque shape: kp scales with the cap.
            lines.append(
                f'<position name="{j}" joint="{j}" kp="{kp * factors[idx]:.5g}" '
                f'forcerange="{-t:.4g} {t:.4g}" forcelimited="true"/>'
            )
    # Arm: x/y hold, z lift by an integrated-velocity servo (reference clamps at actrange).
    # kp 40 kN/m: a held 0.5 kg object sags the lift ~0.1 mm, as stiff as a UR-10's position
    # loop needs to be for the controller's 1 mm arrival tolerance (4 kN/m sagged > 1 mm).
    lines.append('<position name="arm_x" joint="arm_x" kp="40000" forcerange="-300 300"/>')
    lines.append('<position name="arm_y" joint="arm_y" kp="40000" forcerange="-300 300"/>')
    lines.append(
        '<intvelocity name="arm_z" joint="arm_z" kp="40000" actrange="-0.5 0.5" '
        'forcerange="-300 300" ctrlrange="-0.5 0.5"/>'
    )
    return "\n    ".join(lines)


def _sensors_xml() -> str:
    lines = []
    for f in FINGERS:
        # Fingertip: the two strongest contacts with anything (the BioTac feels the table too).
        lines.append(
            f'<contact name="{f}_tipc" geom1="{f}_biotac" num="2" reduce="maxforce" '
            f'data="found force pos normal tangent linvel"/>'
        )
    for f in FINGERS:
        # FSR pad on the proximal phalanx: the net force on it.
        lines.append(
            f'<contact name="{f}_fsrc" geom1="{f}_fsr" num="1" reduce="netforce" data="force"/>'
        )
    for f in FINGERS:
        # Net contact force on the fingertip, world frame: its tangential part shears the skin.
        lines.append(
            f'<contact name="{f}_tipn" geom1="{f}_biotac" num="1" reduce="netforce" data="force"/>'
        )
    # Object: centre of mass (its height is what a lift moves; the body origin of a rolling sphere
    # would rise without any lift) and the body frame's orientation.
    lines.append('<framepos name="obj_pos" objtype="body" objname="object"/>')
    lines.append('<framequat name="obj_quat" objtype="xbody" objname="object"/>')
    lines.append('<contact name="obj_hand" subtree1="arm" body2="object" num="1" data="found"/>')
    lines.append('<contact name="obj_table" geom1="table" body2="object" num="1" data="found"/>')
    return "\n    ".join(lines)


def build_mjcf(rig: RigProfile, obj: ObjectProfile, placement: Placement) -> str:
    """The whole scene as MJCF text."""
    sim = rig.sim
    palm_quat = _mat_to_quat(palm_to_world(placement.palm_tilt_deg))
    ox, oy = placement.object_xy_m
    hand = "".join(_finger_xml(rig, f) for f in FINGERS if f != "th") + _thumb_xml(rig)
    # Every hand body is gravity-compensated (the arm and the finger servos carry it).
    hand = hand.replace("<body ", '<body gravcomp="1" ')
    return f"""<mujoco model="graspctl_sim_{obj.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{sim.timestep_s:.6g}" cone="elliptic" impratio="{sim.impratio:.6g}"
          noslip_iterations="{sim.noslip_iterations:d}" integrator="implicitfast"
          ls_iterations="20"/>
  <visual>
    <global offwidth="960" offheight="720"/>
    <quality shadowsize="2048"/>
  </visual>
  <default>
    <joint damping="0.04" armature="0.0002" frictionloss="0.002"/>
    <default class="link">
      <geom contype="2" conaffinity="1" condim="4" friction="0.3 0.004 0.0001" density="1100"/>
    </default>
    <default class="skin">
      <geom contype="2" conaffinity="1" condim="4" friction="0.3 0.004 0.0001" density="1100"
            rgba="0.95 0.78 0.6 1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" density="0"/>
    </default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.42 0.36 0.3" rgb2="0.46 0.4 0.33"/>
    <material name="table" texture="grid" texrepeat="6 6"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.1 0.1 0.15"
             width="64" height="64"/>
  </asset>
  <worldbody>
    <light pos="0.3 -0.3 1.0" dir="-0.3 0.3 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light pos="-0.4 0.2 0.8" dir="0.4 -0.2 -1" diffuse="0.35 0.35 0.35" castshadow="false"/>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.75" rgba="0.3 0.3 0.32 1"
          contype="1" conaffinity="3"/>
    <geom name="table" type="box" size="0.35 0.35 0.02" pos="0.05 0 {TABLE_TOP_Z_M - 0.02}"
          material="table" contype="1" conaffinity="3" condim="6" friction="0.3 0.004 0.002"/>
    <camera name="side" pos="0.12 -0.6 0.27" xyaxes="1 0.2 0 -0.05 0.25 1" fovy="48"/>
    <camera name="front" pos="0.45 -0.12 0.25" xyaxes="0.2 1 0 -0.35 0.07 1" fovy="45"/>
    <camera name="top" pos="0.0 -0.05 0.55" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <body name="arm" pos="{_f(placement.palm_pos_m)}" gravcomp="1">
      <joint name="arm_x" type="slide" axis="1 0 0" damping="500" range="-0.2 0.2"/>
      <joint name="arm_y" type="slide" axis="0 1 0" damping="500" range="-0.2 0.2"/>
      <joint name="arm_z" type="slide" axis="0 0 1" damping="500" range="-0.3 0.5"/>
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.01 0.01 0.01"/>
      <body name="palm" quat="{_f(palm_quat)}" gravcomp="1">
        <geom name="palm" class="link" type="box" size="0.042 0.012 0.046" pos="0 0 0.043"
              rgba="0.2 0.2 0.22 1"/>
        <geom class="visual" type="capsule" size="0.03" fromto="0 0.002 -0.005 0 0.002 -0.16"
              rgba="0.55 0.55 0.58 1"/>
        <geom class="visual" type="cylinder" size="0.045 0.02" pos="0 0.002 -0.18"
              rgba="0.3 0.45 0.65 1"/>
        {hand}
      </body>
    </body>
    <body name="object" pos="{_f((ox, oy, TABLE_TOP_Z_M))}" quat="{_f(_quat_z(placement.yaw_rad))}">
      <freejoint name="object"/>
      {_object_geoms(obj, placement.mass_kg, placement.friction)}
    </body>
  </worldbody>
  <actuator>
    {_actuators_xml(rig)}
  </actuator>
  <sensor>
    {_sensors_xml()}
  </sensor>
</mujoco>
"""

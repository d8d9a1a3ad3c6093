"""Where the arm puts the hand for a trial: the pre-grasp placement drawn from a seed.

Pre-grasp placement (the arm's / operator's job; the controller never sees any of it): the object's
axis over the palm ``GRASP_Z_PALM_M`` along the fingers (10 mm short of the knuckles), its near
side ``PALM_STANDOFF_M`` off the palm's face; the profile's random offset is the placement error
(along the fingers: moves the object along the palm, at most ``MAX_ALONG_ERROR_PAST_KNUCKLE_M``
past the knuckles; along the palm normal: only widens the gap); then :func:`clear_placement`
stands the hand off until no hand geom (the pre-shaped thumb on tall objects) is within
``PREGRASP_CLEARANCE_M`` of the object. An object shorter than the little finger's clearance
height is grasped with the wrist rolled (:func:`palm_tilt_deg`), and the arm raises the tilted
hand until its lowest geom clears the table. The object stays at the world origin; the hand moves.

Every constant here is a distance in the model of :mod:`graspctl.rig.sim.scene` (its palm frame
and kinematics), which builds the MJCF a :class:`~graspctl.rig.sim.scene.Placement` positions.
The palm-down approach's placement is in :mod:`graspctl.rig.sim.approach`.
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from typing import Any

import numpy as np

from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.sim.scene import (
    KNUCKLE_POS_M,
    LINK_RADIUS_M,
    PALM_FACE_M,
    PALM_TO_WORLD,
    PROXIMAL_M,
    Placement,
    build_mjcf,
    palm_to_world,
    pregrasp_targets_rad,
)
from graspctl.rig.sim.shapes import footprint_size_m, footprint_support_m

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


def _pregrasp_scene(rig: RigProfile, obj: ObjectProfile, placement: Placement) -> tuple[Any, Any]:
    """The scene's MuJoCo model and data with the hand in its pre-grasp pose, kinematics run."""
    import mujoco

    m = mujoco.MjModel.from_xml_string(build_mjcf(rig, obj, placement))
    d = mujoco.MjData(m)
    for j, v in pregrasp_targets_rad(rig).items():
        d.qpos[m.joint(j).qposadr[0]] = v
    mujoco.mj_forward(m, d)
    return m, d


def _hand_clearance(
    rig: RigProfile, obj: ObjectProfile, placement: Placement
) -> tuple[float, bool]:
    """Smallest distance from the object to any colliding hand geom in the pre-grasp pose, and
    whether the nearest hand geom is the thumb's."""
    import mujoco

    m, d = _pregrasp_scene(rig, obj, placement)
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

    m, d = _pregrasp_scene(rig, obj, placement)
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

"""How the simulated arm presents the hand: side-on (the paper's) or palm down over the object.

Side-on, the four knuckles stand 20-80 mm above the table, so on an object under about 45 mm
(the tuna can, a soap bar, a sponge, a torch lying down) only the little and ring fingers reach
its side and the pre-shaped thumb lands on its top: none was ever lifted (docs/sensors.md, "Low
objects"). Side-on also failed on small flat-topped objects (a 55 mm cube, a 54 mm can: the
wrap closes past them, one finger in contact) and on every cylinder lying on its side (the
fingers curl in a horizontal plane, round no axis of it). An operator sees which size and form
class an object is in (low; small with a flat top; lying on its side); that class, and nothing
else about the object, picks the approach (:func:`default_approach`).

Top approach (``top``): the wrist rolled -90 deg so the palm faces the table, the palm face
``TOP_PALM_CLEARANCE_M`` above the object's top, the object's axis under the palm at
``TOP_GRASP_X_PALM_M`` across the palm (towards the thumb; a narrow or a low one nearer the
middle finger) and ``TOP_GRASP_Z_PALM_M`` along the fingers. Geometry (palm frame, mm; scene.py's kinematics): the fingers flexed to J3 = 90 point
straight down from the knuckles (z 95-99), so the first finger's distal phalanx meets the far
side of an object whose far edge lies near z = 95; the proximal and middle phalanges stay above
its top. The thumb (rig profile ``hand.top_pregrasp_deg``: THJ4 70, THJ5 -60) starts pointing
down on the wrist side; its THJ5 sweep carries the tip along an arc 50-100 mm below the palm
from (x 112, z -3) to (2, 107), so with the palm ~107 mm up it runs at table level, into the
object's near side, pushing towards the first finger. The placement error drawn from the seed
moves the object within the palm plane (both axes), as an operator's would.

A lying object above the low class is wrapped, not pinched: its far side has to come under
the fingers' sweep, so the palm face goes ``TOP_LYING_PALM_HEIGHT_M`` above the table (the
height the tuna can's first clearance, 60 mm, gave), at least ``TOP_MIN_CLEARANCE_M`` over its
top.

The constants were swept on the tuna can only (the paper's low object; random seeds, 6-12 per
setting): x 35-60 mm, z 60-92 mm, clearance 50-70 mm; z 80 held 21 of 30 against 14 of 30 at
74 on the same seeds. With the noslip pass (``sim.noslip_iterations``) the hold no longer crept,
and z and the clearance were swept again on the tuna can (24 random seeds a setting): z 72-104
mm, clearance 50-60 mm; z 88 with 55 mm won, and changed nothing on the dev set. The 55 mm
then put a thinner object's palm too low for the thumb, hence ``TOP_MIN_PALM_HEIGHT_M`` (set on
a dev rod and puck). The small and lying classes were set on tuning objects of their own
(``profiles/dev``: three lying cylinders and a lying rod, seven small standing shapes and a
puck; random seeds; the unseen set was never part of it): side-on against top for each, then
the lying palm height (85-105 mm) and z (55-80 mm). The football (the paper's, lying) was
swept on clearance only. docs/sensors.md, "Small flat-topped and lying objects", has the figures.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from graspctl.control.params import Approach, Grip
from graspctl.profiles import ObjectProfile
from graspctl.rig.sim.placement import BOX_KINDS, presented_yaw, quarter_turn_residual
from graspctl.rig.sim.scene import PALM_FACE_M, Placement, palm_to_world
from graspctl.rig.sim.shapes import footprint_size_m, footprint_support_m

LOW_OBJECT_HEIGHT_M = 0.045
"""Objects no taller than this are grasped from the top (the side-on knuckles start at 20 mm
and the thumb base at ~50 mm above the table)."""
SMALL_OBJECT_HEIGHT_M = 0.065
"""Standing objects with a flat top (box, can, cup) up to this height are grasped from the top
too: side-on, 50-60 mm ones were lifted in 6 of 12 trials (palm down 11 of 12), 68-70 mm ones in
10 of 10 (palm down 9 of 10)."""
FLAT_TOP_KINDS = (*BOX_KINDS, "cylinder", "mug")
"""Kinds whose top is flat when they stand: a sphere or an egg rolls out from under the palm."""
LYING_MAX_HEIGHT_M = 0.10
"""Lying objects up to this thick are grasped from the top (tried up to the football's 100 mm;
lying cylinders up to 74 mm)."""
LYING_ELONGATION = 1.05
"""An egg-shaped object lies when its longest horizontal axis is at least this many times its
height (the football: 1.7); a round one is a ball, which palm down rolls away. It was 1.25.
With lying shapes presented turned (:data:`LYING_YAW_TURN_DEG`), random ellipsoids 1.05-1.25
times wider than tall and at most 100 mm tall held 26 of 32 side-on and 30 of 32 palm down
(23 object seeds from 667264; seeds 379944, 693717), and on a fresh draw 21 and 27 of 32 (33
object seeds from 753137; seeds 793563, 95166). No named object is in that band."""
TOP_TILT_DEG = (-90.0, 0.0)
"""Wrist roll -90 deg from the upright side-on pose: the palm faces the table."""
TOP_GRASP_X_PALM_M = 0.045
"""Object axis across the palm, towards the thumb: under the first and middle fingers and
in the thumb sweep's path. The most it is put across; a narrower object goes nearer the
middle finger (:data:`TOP_INNER_EDGE_X_PALM_M`)."""
TOP_LOW_GRASP_X_PALM_M = 0.037
"""The most a low standing object (no taller than :data:`LOW_OBJECT_HEIGHT_M`) is put across
the palm. At 45 mm the tuna can failed where the placement error moved it more than 8 mm
further towards the thumb and not towards the wrist: the first finger met its far side off its
centre line and pushed it 9-16 mm over the table against the thumb, and lifted, it squeezed out
sideways. On its 30 seeds of that finding 45, 37 and 30 mm held 25, 30 and 25 (at 30 mm the
failures were the draws the other way); on 40 fresh seeds 45 mm held 28 and 37 mm 34; the dev
puck on 20 fresh seeds 14 and 17; random low cylinders and boxes 49 and 49 of 57, then 49 and
50 of 54 on a fresh draw (docs/sensors.md, twenty-first session, has the seeds)."""
TOP_INNER_EDGE_X_PALM_M = 0.011
"""A narrow object's edge towards the little finger lies under the middle finger's axis (its
knuckle is 11 mm across the palm): its axis at this plus half its width, never beyond
``TOP_GRASP_X_PALM_M``. With every object's axis at 45 mm, small objects palm down failed
("0 finger(s) in contact after the wrap") mostly where the placement error put them 7-19 mm
further towards the thumb (13 of 17 failed draws on `profiles/dev`), where the rendered
fingers came down beside them. At 11 mm: the small can and the 55 mm cube 54 of 56 against 46 of
56 on seeds 418713-418728 and 200276-200287 (the second set fresh for the comparison); the
puck and the cup are wide enough to stay at 45 mm. An inner edge at 2.5 mm was worse: the can
9 of 16 against 14 of 16 on the first seeds (one finger in contact: the thumb's sweep missed
it)."""
TOP_GRASP_Z_PALM_M = 0.088
"""Object axis along the fingers (the knuckles are at 87-99 mm): the far side of an 85 mm disc
then lies in the fingertips' sweep 20-30 mm under its top. 80 mm held the tuna can 50/72 and
88 mm (with the 55 mm clearance) 60/72 on the same random seeds, once the noslip pass had
stopped the hold's creep (docs/sensors.md, "Low objects")."""
TOP_PALM_CLEARANCE_M = 0.055
"""Palm face above a standing object's top: puts the thumb's sweep at table level. 60 mm (set
before the noslip pass) put the fingertips on the can's rim, where a low-friction can was
pushed off; 50 mm lost it in the lift."""
TOP_LARGE_BOX_CLEARANCE_M = 0.040
"""Palm face above the top of a box too big to wrap (:func:`too_big_to_wrap_any_way`). The
fingertips then come down its far face lower, and the thumb meets the near face lower, than at
``TOP_PALM_CLEARANCE_M`` (set on the 35 mm tuna can, whose thumb sweeps at table level). On
random boxes 85-121 mm both ways, first try: object seed 746774 (seeds 413609, 480210) 40, 55
and 70 mm 24, 14 and 4 of 28; object seed 400412 (seeds 183783, 582835) 25, 32, 40 and 55 mm
19, 20, 19 and 12 of 26."""
TOP_MIN_PALM_HEIGHT_M = 0.090
"""The least height of the palm face above the table over a low object: the thumb's sweep
(50-100 mm below the palm) then runs at table level; lower, it drives into the table. On the
dev set's 26 mm lying rod: 0/6 with the face 81 mm up, 6/6 at 90 mm (and 2/6 at 95)."""
TOP_LYING_PALM_HEIGHT_M = 0.095
"""Palm face above the table over a lying object: the fingertips reach round its far side."""
TOP_MIN_CLEARANCE_M = 0.02
"""The least room between the palm face and a lying object's top."""


LARGE_BOX_SIDE_M = 0.080
"""A box whose footprint's shorter side is at least this is grasped palm down
(:func:`too_big_to_wrap_any_way`). First set at the side-on `tips` class's 85 mm; boxes with
their shorter side 80-85 mm then held 9 of 28 side-on and 22 of 28 palm down (object seeds
683927, 205202, 998484, 339988; seeds 655839, 748900), on a fresh draw 13 and 20 of 28
(object seeds 26474, 255035, 319177, 409829; seeds 728771, 198914), while at 65-80 mm the two
were even, 25 and 26 of 32 (nine object seeds from 261203; seeds 538682, 822153)."""


def default_approach(obj: ObjectProfile) -> Approach:
    """The approach an operator picks by eye: ``top`` for a low object, a small flat-topped
    one, one lying on its side no thicker than the hand can reach round, or a box too big to
    wrap whichever face it shows the palm (:func:`too_big_to_wrap_any_way`); else ``side``."""
    shape = obj.shape
    if _no_taller(obj, LOW_OBJECT_HEIGHT_M):
        return "top"
    if lies(obj):
        return "top" if _no_taller(obj, LYING_MAX_HEIGHT_M) else "side"
    if shape.kind in FLAT_TOP_KINDS and _no_taller(obj, SMALL_OBJECT_HEIGHT_M):
        return "top"
    if too_big_to_wrap_any_way(obj):
        return "top"
    return "side"


def too_big_to_wrap_any_way(obj: ObjectProfile) -> bool:
    """A box (``placement.BOX_KINDS``) whose footprint's shorter side is :data:`LARGE_BOX_SIDE_M`
    or more: whichever face the arm shows the palm, it is too deep for the side-on wrap.

    Side-on such a box is lost: the fingers' middle phalanges (no sensor) meet its near face
    before any fingertip does and push it off the palm, and the `tips` grip does not change
    that (docs/sensors.md, "Boxes too big to wrap"). Palm down, the fingertips come down on its
    far face and the thumb's sweep meets the near one. On boxes 80-121 mm both ways and
    73-199 mm tall, drawn at random (benchmarks/random_objects.py, `random-large`), first
    try: side-on 13 of 54, palm down 26 of 54 (object seeds 131470 and 746774, seeds 734589,
    33643 and 975272, 578218, 947544); on a fresh draw afterwards (object seed 400412) 7
    against 14 of 39. With the palm nearer its top (:data:`TOP_LARGE_BOX_CLEARANCE_M`), on
    another fresh draw (object seed 982138, seeds 332114, 354322, 858846): side-on 9 of 48,
    palm down 31 of 48 (38 with retries). These figures are at 85 mm; the limit is now
    :data:`LARGE_BOX_SIDE_M`. A box with one side under it (the electronics box, 60 x 100 mm)
    keeps the side-on wrap."""
    shape = obj.shape
    return shape.kind in BOX_KINDS and min(footprint_size_m(shape)) >= LARGE_BOX_SIDE_M - 1e-9


LARGE_OBJECT_DEPTH_M = 0.085
"""Side-on, an object at least this deep from the palm (its footprint along the palm normal, in
the pose the arm presents it) is too big for the wrap, and is gripped ``tips``. The fingers are
96 mm long. They closed round the 66-80 mm bottle, apple, tomato and wine glass, but the 90-130
mm heavy tin, soft ball and foam block were met on their near half and pushed off the palm, or
the fingers curled past them to their limits (docs/sensors.md, "Known gaps"). Set between the
80 mm glass and the 90 mm tin and soft toy."""


def default_grip(obj: ObjectProfile, approach: Approach) -> Grip:
    """The grip an operator picks by eye with the approach: ``tips`` side-on for an object too
    big for the hand to close round (:data:`LARGE_OBJECT_DEPTH_M` or more deep from the palm),
    else ``wrap``. Palm down the fingers reach past the object's top to its far side, where a
    fingertip that touches first is expected, so palm down is always ``wrap``."""
    if approach != "side":
        return "wrap"
    yaw = presented_yaw(obj, 0.0)  # the pose the arm turns it to, without the residual
    c, s = math.cos(yaw), math.sin(yaw)
    depth = footprint_support_m(obj.shape, -c, s) + footprint_support_m(obj.shape, c, -s)
    return "tips" if depth >= LARGE_OBJECT_DEPTH_M - 1e-9 else "wrap"


def _no_taller(obj: ObjectProfile, limit_m: float) -> bool:
    """The object's height on the table is within ``limit_m`` (a profile's 45 mm is 45 mm)."""
    return obj.shape.height_extent_m() <= limit_m + 1e-9


def lies(obj: ObjectProfile) -> bool:
    """Lying on its side: a cylinder or capsule laid down, or an egg-shaped object whose long
    axis is horizontal (a rugby ball): what an operator sees, whatever its exact shape."""
    shape = obj.shape
    if shape.orientation == "lying":
        return True
    if shape.kind == "ellipsoid":
        assert shape.size_m is not None
        return max(shape.size_m[0], shape.size_m[1]) >= LYING_ELONGATION * shape.size_m[2]
    return False


def top_clearance_m(obj: ObjectProfile) -> float:
    """Palm face above the object's top, palm down. A lying object above the low class is
    wrapped from ``TOP_LYING_PALM_HEIGHT_M``; a box too big to wrap gets
    ``TOP_LARGE_BOX_CLEARANCE_M``, any other ``TOP_PALM_CLEARANCE_M``, but never a palm lower
    than ``TOP_MIN_PALM_HEIGHT_M`` over the table (a thin one, standing or lying, would put the
    thumb's sweep into the table)."""
    h = obj.shape.height_extent_m()
    if lies(obj) and not _no_taller(obj, LOW_OBJECT_HEIGHT_M):
        return max(TOP_LYING_PALM_HEIGHT_M - h, TOP_MIN_CLEARANCE_M)
    large = too_big_to_wrap_any_way(obj)
    clearance = TOP_LARGE_BOX_CLEARANCE_M if large else TOP_PALM_CLEARANCE_M
    return max(clearance, TOP_MIN_PALM_HEIGHT_M - h)


LYING_YAW_TURN_DEG = -25.0
"""Palm down, a lying shape is presented turned this far from square across the palm (the
drawn misalignment, within +-45 deg, comes on top). The hand is not symmetric: on the lying
shapes of the dev set and random draws, grasps with the object turned one way (negative here)
held and those turned the other way 15-45 deg failed in about half the trials (docs/sensors.md,
"Lying objects: the presented pose turned"). Chosen on random lying shapes, the dev set's
four and the football, first try, paired on the same seeds: 0 against -15 and -25 deg 28
against 31 and 32 of 36 (object seed 87884, seeds 762443, 780761); 0 against -25 and -35 deg
33 against 37 and 34 of 38 (object seed 154162, seeds 186693, 739454). Then on a fresh draw
(object seed 101058, seeds 555168, 425599, 761505): 45 of 57 unturned, 55 of 57 turned."""


def top_yaw(obj: ObjectProfile, presented_yaw_rad: float) -> float:
    """Palm down, a box or a lying shape shows its longer footprint side across the palm
    (world x), keeping the drawn misalignment (within +-45 deg) of the side-on presentation;
    a lying shape turned by :data:`LYING_YAW_TURN_DEG` besides."""
    fx, fy = footprint_size_m(obj.shape)
    yaw = quarter_turn_residual(presented_yaw_rad) + (0.0 if fx >= fy else math.pi / 2)
    return yaw + math.radians(LYING_YAW_TURN_DEG) if lies(obj) else yaw


def top_grasp_x_m(obj: ObjectProfile) -> float:
    """Palm down, the object's axis across the palm before the placement error: a narrow
    object's edge under the middle finger, a wider one at ``TOP_GRASP_X_PALM_M`` (a low standing
    one at ``TOP_LOW_GRASP_X_PALM_M``)."""
    half_width = 0.5 * max(footprint_size_m(obj.shape))
    low = _no_taller(obj, LOW_OBJECT_HEIGHT_M) and not lies(obj)
    most = TOP_LOW_GRASP_X_PALM_M if low else TOP_GRASP_X_PALM_M
    return min(most, TOP_INNER_EDGE_X_PALM_M + half_width)


def top_placement(obj: ObjectProfile, side: Placement) -> Placement:
    """The top approach's pre-grasp placement, from the same draws (offset, yaw, mass,
    friction) as the side-on one; :func:`graspctl.rig.sim.placement.clear_placement` then only
    ever raises the hand off the table."""
    r = palm_to_world(TOP_TILT_DEG)
    h = obj.shape.height_extent_m()
    off_x, off_y = side.offset_xy_m
    centre_in_palm = np.array(
        [
            top_grasp_x_m(obj) + off_x,
            -(PALM_FACE_M + top_clearance_m(obj) + 0.5 * h),
            TOP_GRASP_Z_PALM_M - off_y,
        ]
    )
    centre = np.array([side.object_xy_m[0], side.object_xy_m[1], 0.5 * h])
    palm = centre - r @ centre_in_palm
    return dataclasses.replace(
        side,
        yaw_rad=top_yaw(obj, side.yaw_rad),
        palm_pos_m=(float(palm[0]), float(palm[1]), float(palm[2])),
        palm_tilt_deg=TOP_TILT_DEG,
        approach="top",
    )

"""How the simulated arm presents the hand: side-on (the paper's) or palm down over a low object.

Side-on, the four knuckles stand 20-80 mm above the table, so on an object under about 45 mm
(the tuna can, a soap bar, a sponge, a torch lying down) only the little and ring fingers reach
its side and the pre-shaped thumb lands on its top: none was ever lifted (docs/sensors.md, "Low
objects"). An operator sees that an object is low; that size class, and nothing else about the
object, picks the approach (:func:`default_approach`).

Top approach (``top``): the wrist rolled -90 deg so the palm faces the table, the palm face
``TOP_PALM_CLEARANCE_M`` above the object's top, the object's axis under the palm at
``TOP_GRASP_X_PALM_M`` across the palm (towards the thumb) and ``TOP_GRASP_Z_PALM_M`` along the
fingers. Geometry (palm frame, mm; scene.py's kinematics): the fingers flexed to J3 = 90 point
straight down from the knuckles (z 95-99), so the first finger's distal phalanx meets the far
side of an object whose far edge lies near z = 95; the proximal and middle phalanges stay above
its top. The thumb (rig profile ``hand.top_pregrasp_deg``: THJ4 70, THJ5 -60) starts pointing
down on the wrist side; its THJ5 sweep carries the tip along an arc 50-100 mm below the palm
from (x 112, z -3) to (2, 107), so with the palm ~107 mm up it runs at table level, into the
object's near side, pushing towards the first finger. The placement error drawn from the seed
moves the object within the palm plane (both axes), as an operator's would.

The constants were swept on the tuna can only (the paper's low object; random seeds, 6-12 per
setting): x 35-60 mm, z 60-92 mm, clearance 50-70 mm; z 80 held 21 of 30 against 14 of 30 at
74 on the same seeds. The unseen low objects were never part of it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from graspctl.control.params import Approach
from graspctl.profiles import ObjectProfile
from graspctl.rig.sim.scene import PALM_FACE_M, Placement, palm_to_world, quarter_turn_residual
from graspctl.rig.sim.shapes import footprint_size_m

LOW_OBJECT_HEIGHT_M = 0.045
"""Objects no taller than this are grasped from the top (the side-on knuckles start at 20 mm
and the thumb base at ~50 mm above the table)."""
TOP_TILT_DEG = (-90.0, 0.0)
"""Wrist roll -90 deg from the upright side-on pose: the palm faces the table."""
TOP_GRASP_X_PALM_M = 0.045
"""Object axis across the palm, towards the thumb: under the first and middle fingers and
in the thumb sweep's path."""
TOP_GRASP_Z_PALM_M = 0.080
"""Object axis along the fingers (the knuckles are at 87-99 mm): the far side of an 85 mm disc
then lies under the fingertips' last 20 deg of J3."""
TOP_PALM_CLEARANCE_M = 0.06
"""Palm face above the object's top: puts the thumb's sweep at table level."""


def default_approach(obj: ObjectProfile) -> Approach:
    """The approach an operator picks by eye: ``top`` for a low object, else ``side``."""
    return "top" if obj.shape.height_extent_m() <= LOW_OBJECT_HEIGHT_M + 1e-9 else "side"


def top_yaw(obj: ObjectProfile, presented_yaw_rad: float) -> float:
    """Palm down, a box or a lying shape shows its longer footprint side across the palm
    (world x), keeping the drawn misalignment (within +-45 deg) of the side-on presentation."""
    fx, fy = footprint_size_m(obj.shape)
    return quarter_turn_residual(presented_yaw_rad) + (0.0 if fx >= fy else math.pi / 2)


def top_placement(obj: ObjectProfile, side: Placement) -> Placement:
    """The top approach's pre-grasp placement, from the same draws (offset, yaw, mass,
    friction) as the side-on one; :func:`graspctl.rig.sim.scene.clear_placement` then only
    ever raises the hand off the table."""
    r = palm_to_world(TOP_TILT_DEG)
    h = obj.shape.height_extent_m()
    off_x, off_y = side.offset_xy_m
    centre_in_palm = np.array(
        [
            TOP_GRASP_X_PALM_M + off_x,
            -(PALM_FACE_M + TOP_PALM_CLEARANCE_M + 0.5 * h),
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

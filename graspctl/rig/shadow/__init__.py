"""The reference real rig: Shadow hand + BioTac SP over ROS 1, FSR pads on the Arduino, UR arm.

The factory's ``shadow`` backend (see :mod:`graspctl.rig.factory`). rospy and ur_rtde are
imported only inside :func:`build_rig` / :func:`build_tactile` callers' ``connect()``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from graspctl.profiles import ObjectProfile, RigProfile
    from graspctl.rig.base import Rig, TactileRig
    from graspctl.rig.factory import RigOptions


def build_rig(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
    from graspctl.rig.shadow.rig import ShadowRig

    return ShadowRig(profile, obj, options)  # type: ignore[return-value]


def build_tactile(profile: RigProfile, options: RigOptions) -> TactileRig:
    from graspctl.rig.shadow.rig import ShadowTactileRig

    return ShadowTactileRig(profile, options)

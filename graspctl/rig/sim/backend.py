"""The simulated rig as the factory's ``sim`` backend (see :mod:`graspctl.rig.factory`)."""

from __future__ import annotations

from graspctl.errors import RigError
from graspctl.profiles import ObjectProfile, RigProfile, load_object
from graspctl.rig.base import Rig, TactileRig
from graspctl.rig.factory import RigOptions

TARE_OBJECT = "bottle"
"""A tare on the simulator needs a scene; the hand waits in its pre-grasp pose, touching nothing,
so which object stands in front of it does not matter."""


def build_rig(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
    if obj is None:
        raise RigError(f"rig {profile.name!r}: the simulated rig needs an object (--object)")
    from graspctl.rig.sim.rig import SimRig

    return SimRig(profile, obj, seed=options.seed, absent=options.absent)


def build_tactile(profile: RigProfile, options: RigOptions) -> TactileRig:
    from graspctl.rig.sim.rig import SimRig

    rig = SimRig(profile, load_object(TARE_OBJECT), seed=options.seed, absent=options.absent)
    rig.name = f"{profile.name} (sim seed {options.seed})"
    return rig

"""The simulated reference rig (MuJoCo): Shadow-kinematics hand, BioTac SP, FSR pads, lift."""

from graspctl.rig.sim.rig import SimRig

__all__ = ["SimRig"]

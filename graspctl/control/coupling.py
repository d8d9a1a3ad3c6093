"""The virtual joint J0 of a Shadow finger's coupled J1/J2 (paper eq. 1, docs/method.md sec. 5).

The middle (J2) and distal (J1) joints of each Shadow finger are coupled: they cannot be
commanded apart and always satisfy J1 <= J2. The paper drives both through one virtual joint
``J0 = J1 + J2``: J2 takes the first 90 deg of J0, then J1 takes the rest (eq. 1). The thumb's
wrap has a single joint (THJ1), for which J0 is that joint.

Angles are radians. Both functions accept floats and numpy arrays.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from graspctl.control.params import FingerJoints, HandParams

FloatArray = npt.NDArray[np.float64]
HALF_PI = math.pi / 2


def split_j0(
    j0: float | FloatArray,
    j2_max: float = HALF_PI,
    j1_max: float = HALF_PI,
) -> tuple[float | FloatArray, float | FloatArray]:
    """Paper eq. 1: J0 -> (J1, J2). J2 fills first up to ``j2_max``, then J1 up to ``j1_max``.

    J0 is clamped into [0, j2_max + j1_max] first, so the result never passes a joint limit, and
    J1 is additionally capped at J2 (relevant only if ``j1_max > j2_max``), so J1 <= J2 always.
    """
    if j2_max < 0 or j1_max < 0:
        raise ValueError("joint maxima must be >= 0")
    if isinstance(j0, float) and j0 == j0:
        # One value (every finger, every tick): the same operations in Python floats. np.clip
        # is min(max()); np.minimum(a, b) gives b on a tie (that is the sign of a zero), as
        # here; NaN takes the numpy path (tests/unit/test_control_scalar_paths.py: the two
        # paths agree bit for bit).
        hi = j2_max + j1_max
        a_s = min(max(j0, 0.0), hi)
        j2_s = a_s if a_s < j2_max else j2_max
        r = min(max(a_s - j2_s, 0.0), j1_max)
        return float(r if r < j2_s else j2_s), float(j2_s)
    a = np.clip(np.asarray(j0, dtype=np.float64), 0.0, j2_max + j1_max)
    j2 = np.minimum(a, j2_max)
    j1 = np.minimum(np.clip(a - j2, 0.0, j1_max), j2)
    if np.ndim(j0) == 0:
        return float(j1), float(j2)
    return j1, j2


def j0_of(j1: float | FloatArray, j2: float | FloatArray) -> float | FloatArray:
    """Paper eq. 1 the other way: J0 = J1 + J2."""
    return j1 + j2


@dataclass(frozen=True)
class WrapJoint:
    """One finger's wrap joint(s) as a single J0 with its range (from the rig profile).

    ``names`` is ``(J2, J1)`` for a coupled finger, ``(J,)`` for the thumb's single joint.
    """

    names: tuple[str, ...]
    j0_min_rad: float
    j0_max_rad: float
    j2_max_rad: float = 0.0
    j1_max_rad: float = 0.0

    @property
    def coupled(self) -> bool:
        return len(self.names) == 2

    @classmethod
    def from_profile(cls, fingers: FingerJoints, hand: HandParams) -> WrapJoint:
        names = tuple(fingers.wrap_joints)
        lim = [hand.joint_limits[n] for n in names]
        if len(names) == 1:
            return cls(names, math.radians(lim[0].lower_deg), math.radians(lim[0].upper_deg))
        if lim[0].lower_deg > 0 or lim[1].lower_deg > 0 or lim[0].upper_deg <= 0:
            raise ValueError(f"coupled joints {names} need ranges starting at or below 0 deg")
        j2_max = math.radians(lim[0].upper_deg)
        j1_max = min(math.radians(lim[1].upper_deg), j2_max)
        return cls(names, 0.0, j2_max + j1_max, j2_max, j1_max)

    def clamp(self, j0: float) -> float:
        return min(max(j0, self.j0_min_rad), self.j0_max_rad)

    def targets(self, j0: float) -> dict[str, float]:
        """Joint targets (rad) for a J0 target, within limits, J1 <= J2."""
        out: dict[str, float] = {}
        self.put_targets(j0, out)
        return out

    def put_targets(self, j0: float, out: dict[str, float]) -> None:
        """``out.update(self.targets(j0))`` without the dict: the controller does it for every
        finger every tick. The same values, written in the same order."""
        names = self.names
        if not self.coupled:
            out[names[0]] = self.clamp(j0)
            return
        j1, j2 = split_j0(j0, self.j2_max_rad, self.j1_max_rad)
        out[names[0]] = float(j2)
        out[names[1]] = float(j1)

    def measured(self, position_rad: Mapping[str, float]) -> float:
        """J0 from measured joint positions (rad): J1 + J2, or the single joint."""
        names = self.names
        if len(names) == 2:
            # sum()'s own order, 0 + J2 + J1, without its generator (every finger, every tick)
            return float(0 + position_rad[names[0]] + position_rad[names[1]])
        return float(sum(position_rad[n] for n in names))

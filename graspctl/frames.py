"""The data that flows: rig -> frames -> controller -> commands -> rig, and all of it to the log.

Conventions (every module relies on them):

- Timestamps are ``int`` nanoseconds on the trial's monotonic clock (``stamp_ns``).
- Angles are radians, lengths metres, forces newtons. Profiles may hold degrees (``*_deg``) and
  convert on load; frames never do.
- Fingers are named and ordered as on the Shadow hand's tactile topic: ff, mf, rf, lf, th
  (docs/sensors.md). Joints use Shadow's names: ``rh_FFJ1`` .. ``rh_FFJ4``, ``rh_THJ1`` ..
  ``rh_THJ5``.
- BioTac values are raw sensor counts exactly as the hardware reports them (12-bit, ~2048/2540
  idle); tare and normalisation happen in the control core.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:  # numpy only for the types: profiles and the CLI import this module, and
    # `graspctl --help` must not pay numpy's import (frames carry arrays made elsewhere).
    import numpy as np
    import numpy.typing as npt

FINGERS: tuple[str, ...] = ("ff", "mf", "rf", "lf", "th")
"""Finger order of the Shadow tactile topic (/rh/tactile)."""
THUMB = "th"
"""The digit that opposes the four fingers (the last of :data:`FINGERS`)."""

N_ELECTRODES = 24
"""BioTac SP impedance electrodes (SynTouch product manual)."""

SHADOW_ABSENT_PDC = -9784
"""PDC value a Shadow hand reports for a disconnected BioTac (docs/sensors.md, BioTac SP)."""


_T = TypeVar("_T")
_new = object.__new__
_put = object.__setattr__


def frozen_new(cls: type[_T], values: dict[str, Any]) -> _T:
    """An instance of the frozen dataclass ``cls`` holding ``values`` (every field, by name, in
    field order), built without its ``__init__``, which sets each field through
    ``object.__setattr__``: the per-tick paths (the simulated rig's frames, the controller's
    command and state, the FSR forces) build a few dozen a 10 ms tick, and the constructor was
    about half their cost. Equal to the constructor's object (tests/sim/test_sim_kernels.py,
    tests/unit/test_control_fast_output.py check the fields)."""
    obj = _new(cls)
    _put(obj, "__dict__", values)
    return obj


def joint_name(finger: str, index: int) -> str:
    """Shadow joint name, e.g. ``joint_name("ff", 3) == "rh_FFJ3"``."""
    return f"rh_{finger.upper()}J{index}"


if TYPE_CHECKING:
    IntArray = npt.NDArray[np.int32]
    FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BioTacFrame:
    """One BioTac SP reading of one finger, as the Shadow driver publishes it (~100 Hz).

    ``pac`` holds every PAC sample taken since the previous frame of this finger (about 20 at
    2 kHz against 100 Hz frames); sample ``i`` was taken at
    ``pac_start_ns + round(i * 1e9 / pac_rate_hz)``.
    """

    finger: str
    stamp_ns: int
    pdc: int
    tdc: int
    tac: int
    electrodes: IntArray  # shape (24,)
    pac: IntArray  # shape (n,), n >= 0
    pac_start_ns: int
    pac_rate_hz: float

    def pac_stamps_ns(self) -> npt.NDArray[np.int64]:
        import numpy as np

        i = np.arange(self.pac.shape[0], dtype=np.float64)
        return self.pac_start_ns + np.round(i * 1e9 / self.pac_rate_hz).astype(np.int64)

    @property
    def absent(self) -> bool:
        return self.pdc == SHADOW_ABSENT_PDC


@dataclass(frozen=True)
class FsrFrame:
    """Raw FSR pad readings (10-bit ADC counts, 0..1023), one per finger base, same instant."""

    stamp_ns: int
    counts: Mapping[str, int]


@dataclass(frozen=True)
class FsrForces:
    """FSR readings converted to newtons through the calibration in use."""

    stamp_ns: int
    force_n: Mapping[str, float]


@dataclass(frozen=True)
class ForceSample:
    """One reading of the reference force sensor (load cell or force gauge), newtons."""

    stamp_ns: int
    force_n: float


@dataclass(frozen=True)
class JointState:
    """Measured joint positions (rad), keyed by Shadow joint name."""

    stamp_ns: int
    position_rad: Mapping[str, float]
    effort_nm: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ArmState:
    """The arm's lift: height of the hand above where the trial started (m)."""

    stamp_ns: int
    height_m: float
    velocity_mps: float = 0.0


@dataclass(frozen=True)
class HandCommand:
    """Joint position targets (rad) for the joints to move; joints not named hold."""

    stamp_ns: int
    targets_rad: Mapping[str, float]


class ArmMode(StrEnum):
    HOLD = "hold"
    MOVE = "move"
    STOP = "stop"  # emergency / end: stop where it is


@dataclass(frozen=True)
class ArmCommand:
    """Move the hand to ``target_height_m`` (relative to trial start) at ``speed_mps``."""

    stamp_ns: int
    mode: ArmMode
    target_height_m: float = 0.0
    speed_mps: float = 0.0


@dataclass(frozen=True)
class SimTruth:
    """Simulator ground truth; the controller never sees it (docs/sensors.md, Ground truth)."""

    stamp_ns: int
    normal_force_n: Mapping[str, float]  # per fingertip (distal)
    tangential_force_n: Mapping[str, float]
    slip_speed_mps: Mapping[str, float]  # per fingertip, relative sliding speed
    fsr_force_n: Mapping[str, float]  # true force on each proximal pad
    object_pos_m: tuple[float, float, float]
    object_quat: tuple[float, float, float, float]  # w, x, y, z
    object_height_m: float  # object's lift above its resting height
    object_in_contact: bool  # touched by any hand geom
    object_held: bool  # off the table and touched by the hand

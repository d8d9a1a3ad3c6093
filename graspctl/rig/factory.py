"""The one place that knows which rig backends exist.

A rig profile names its ``backend``; everything that needs hardware (a trial, a tare, a
calibration bench, ``doctor``) asks this module for it and never imports a backend itself. Each
backend is imported only when chosen, so the simulator's MuJoCo and the real rig's rospy and
ur_rtde load only for the commands that use them.

Adding a backend: write a module with a ``build_rig(profile, obj, options) -> Rig`` (and, where
the backend can tare, a ``build_tactile``), add its name to ``_BACKENDS`` and to the profile's
``backend`` choices, and run it through ``tests/rig/test_contract.py``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal, Protocol

from graspctl.control.params import Approach, Grip
from graspctl.errors import CalibrationError, RigError

if TYPE_CHECKING:
    from graspctl.calibration.procedure import PadProgress
    from graspctl.profiles import ObjectProfile, RigProfile
    from graspctl.rig.base import Rig, TactileRig


@dataclass(frozen=True)
class RigOptions:
    """What the command line adds to a rig profile for one run."""

    seed: int = 0
    """Simulator seed (placement, object draws, sensor noise). Real rigs ignore it."""
    absent: tuple[str, ...] = ()
    """Fault injection on the simulator: fingers whose BioTac reads as disconnected."""
    arm_host: str | None = None
    """The UR controller's address (real rig); ``None`` takes the profile's."""
    ros_master_uri: str | None = None
    """ROS 1 master (real rig); ``None`` takes ``ROS_MASTER_URI`` from the environment."""
    fsr_port: str | None = None
    """Serial port (or pyserial URL) of the FSR Arduino; ``None`` takes the profile's."""
    approach: Approach = "side"
    """How the arm presents the hand (the simulator places it so; a real rig's operator does)."""


class RigBuilder(Protocol):
    def __call__(
        self, profile: RigProfile, obj: ObjectProfile | None, options: RigOptions
    ) -> Rig: ...


class TactileBuilder(Protocol):
    def __call__(self, profile: RigProfile, options: RigOptions) -> TactileRig: ...


# backend name -> module implementing ``build_rig`` (and optionally ``build_tactile``).
_BACKENDS: dict[str, str] = {
    "sim": "graspctl.rig.sim.backend",
    "shadow": "graspctl.rig.shadow",
}


def backend_names() -> tuple[str, ...]:
    return tuple(_BACKENDS)


def _module(profile: RigProfile) -> object:
    name = _BACKENDS.get(profile.backend)
    if name is None:
        raise RigError(
            f"rig {profile.name!r}: unknown backend {profile.backend!r}; "
            f"known: {', '.join(_BACKENDS)}"
        )
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as e:
        if e.name is not None and (name == e.name or name.startswith(e.name + ".")):
            raise RigError(
                f"rig {profile.name!r}: backend {profile.backend!r} is not part of this build"
            ) from None
        # A backend's own dependency (rospy, ur_rtde, mujoco) is missing.
        raise RigError(
            f"rig {profile.name!r}: backend {profile.backend!r} needs the Python module "
            f"{e.name!r}, which is not installed (see `graspctl doctor` and docs/real-rig.md)"
        ) from None


def resolve_approach(
    profile: RigProfile, obj: ObjectProfile | None, requested: Approach | Literal["auto"]
) -> Approach:
    """``auto``: the backend's choice for this object by its size class (the simulator's
    operator rule, graspctl.rig.sim.approach); a backend without one, or no object: ``side``."""
    if requested != "auto":
        return requested
    chooser: Callable[[ObjectProfile], Approach] | None = getattr(
        _module(profile), "default_approach", None
    )
    return "side" if chooser is None or obj is None else chooser(obj)


def resolve_grip(
    profile: RigProfile,
    obj: ObjectProfile | None,
    approach: Approach,
    requested: Grip | Literal["auto"],
) -> Grip:
    """``auto``: the backend's choice for this object by its size class and the approach (the
    simulator's operator rule, graspctl.rig.sim.approach.default_grip) where the hand has a
    ``tips`` grip; a backend without one, a hand without one, or no object: ``wrap``."""
    if requested != "auto":
        return requested
    if not profile.hand.tips_tip_stop:
        return "wrap"
    chooser: Callable[[ObjectProfile, Approach], Grip] | None = getattr(
        _module(profile), "default_grip", None
    )
    return "wrap" if chooser is None or obj is None else chooser(obj, approach)


def build_rig(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
    """The rig for ``profile``, not yet connected (constructors do no I/O)."""
    builder: RigBuilder | None = getattr(_module(profile), "build_rig", None)
    if builder is None:
        raise RigError(f"rig {profile.name!r}: backend {profile.backend!r} cannot run trials")
    return builder(profile, obj, options)


def build_tactile(profile: RigProfile, options: RigOptions) -> TactileRig:
    """The fingertip sensors and clock of a rig, for a tare (nothing else is connected)."""
    builder: TactileBuilder | None = getattr(_module(profile), "build_tactile", None)
    if builder is None:
        raise RigError(f"rig {profile.name!r}: backend {profile.backend!r} cannot tare")
    return builder(profile, options)


FSR_FILE = "fsr.yaml"


def fsr_calibration_path(
    profile: RigProfile,
    calibration_dir: Path,
    on_progress: Callable[[PadProgress], None] | None = None,
) -> Path:
    """The FSR calibration file a trial on ``profile`` uses.

    A backend that can make its own (the simulator calibrates its simulated pads on a simulated
    press) offers ``fsr_calibration``; a real rig's is the one ``graspctl calibrate-fsr`` wrote.
    """
    make = getattr(_module(profile), "fsr_calibration", None)
    if make is not None:
        path: Path = make(profile, calibration_dir, on_progress)
        return path
    path = calibration_dir / FSR_FILE
    if not path.is_file():  # a set-up step not done yet: a usage error (exit 2), not a fault
        raise CalibrationError(
            f"{path}: no FSR calibration for rig {profile.name!r}; make one with "
            f"`graspctl calibrate-fsr --rig {profile.name} --port PORT`"
        )
    return path

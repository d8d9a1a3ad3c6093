"""The simulated rig as the factory's ``sim`` backend (see :mod:`graspctl.rig.factory`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from graspctl.control.params import Approach, Grip
from graspctl.errors import ProfileError, RigError
from graspctl.profiles import ObjectProfile, RigProfile, load_object
from graspctl.rig.base import Rig, TactileRig
from graspctl.rig.factory import RigOptions

if TYPE_CHECKING:
    from graspctl.calibration.procedure import PadProgress

TARE_OBJECT = "bottle"
"""A tare on the simulator needs a scene; the hand waits in its pre-grasp pose, touching nothing,
so which object stands in front of it does not matter."""

FSR_FILE = "fsr.yaml"
SIM_PRESS_REFERENCE = "sim press, HX711 load cell 80 Hz"


def build_rig(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
    if obj is None:
        raise RigError(f"rig {profile.name!r}: the simulated rig needs an object (--object)")
    from graspctl.rig.sim.rig import SimRig

    return SimRig(profile, obj, seed=options.seed, absent=options.absent, approach=options.approach)


def default_approach(obj: ObjectProfile) -> Approach:
    """The simulated operator's approach for this object's size class."""
    from graspctl.rig.sim.approach import default_approach as by_size

    return by_size(obj)


def default_grip(obj: ObjectProfile, approach: Approach) -> Grip:
    """The simulated operator's grip for this object's size class and the approach."""
    from graspctl.rig.sim.approach import default_grip as by_size

    return by_size(obj, approach)


def build_tactile(profile: RigProfile, options: RigOptions) -> TactileRig:
    from graspctl.rig.sim.rig import SimRig

    rig = SimRig(profile, load_object(TARE_OBJECT), seed=options.seed, absent=options.absent)
    rig.name = f"{profile.name} (sim seed {options.seed})"
    return rig


def sim_rig_identity(rig_name: str, seed: int) -> str:
    """The ``rig`` field of a calibration made on the simulated press for this rig and seed."""
    return f"{rig_name} (sim seed {seed})"


def _matches(path: Path, identity: str, pads: tuple[str, ...]) -> bool:
    if not path.exists():
        return False
    from graspctl.calibration.store import load_fsr_file

    try:
        data = load_fsr_file(path)
    except ProfileError:
        return False
    return data.rig == identity and all(p in data.pads for p in pads)


def fsr_calibration(
    profile: RigProfile,
    calibration_dir: Path,
    on_progress: Callable[[PadProgress], None] | None = None,
) -> Path:
    """The FSR calibration of the simulated hand's pads, made if missing.

    ``calibration_dir/fsr.yaml`` is used when it was made on the simulated press for this rig and
    its ``sim.pad_seed`` (``graspctl calibrate-fsr --seed N``); otherwise a cached one under
    ``calibration_dir/sim/pads-N/fsr.yaml`` is used or made (a 5-pad press run). The pads of the
    simulated hand and of the press come from the same seed, so the fit is theirs.
    """
    from graspctl.calibration.procedure import PressPlan, calibrate_fsr
    from graspctl.calibration.store import build_fsr_file, write_fsr_calibration
    from graspctl.frames import FINGERS
    from graspctl.rig.sim.press import SimPress

    seed = profile.sim.pad_seed
    identity = sim_rig_identity(profile.name, seed)
    top = calibration_dir / FSR_FILE
    if _matches(top, identity, FINGERS):
        return top
    cache_dir = calibration_dir / "sim" / f"pads-{seed}"
    cached = cache_dir / FSR_FILE
    if _matches(cached, identity, FINGERS):
        return cached
    press = SimPress(FINGERS, seed=seed)
    with press:
        run = calibrate_fsr(
            press,
            press,
            press,
            guide=press,
            plan=PressPlan(max_force_n=20.0),
            on_progress=on_progress,
        )
    data = build_fsr_file(run, rig=identity, reference=SIM_PRESS_REFERENCE)
    write_fsr_calibration(data, cache_dir, merge=False)
    return cached

"""Rig and object profiles: YAML files -> frozen, validated dataclasses.

Rig profiles (``profiles/rigs/*.yaml``) hold every controller constant (docs/method.md) and the
rig's hardware facts; the controller's parameter types are the control core's own
(:mod:`graspctl.control.params`, re-exported here). Object profiles (``profiles/objects/*.yaml``)
describe test objects for the simulator and for labelling logs; **the controller never reads them**
(zero-shot).

Where profiles are found, first match wins: the folders given with ``--profiles DIR``
(:func:`set_profile_dirs`), then those in ``$GRASPCTL_PROFILES`` (``os.pathsep``-separated), then
the shipped ones. Each folder holds ``rigs/*.yaml`` and ``objects/*.yaml``. A name containing a
``/`` or ending in ``.yaml`` is a path and read as it is.

Angles in profiles are degrees (``*_deg``); the control core converts to radians.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from graspctl.config import (
    NAME_PATTERN,
    Problems,
    from_data,
    name_field,
    read_yaml,
    rng,
    safe_name_problem,
    show,
    to_data,
)
from graspctl.control.params import (
    SHADOW_JOINTS,
    Approach,
    ContactParams,
    ControlParams,
    FingerJoints,
    Grip,
    HandParams,
    HoldParams,
    JointLimitDeg,
    LiftParams,
    Normalisation,
    SafetyParams,
    SlipChannel,
    SlipParams,
    TareParams,
    WrapParams,
)
from graspctl.errors import ProfileError
from graspctl.object_shape import LYING_KINDS, ObjectShape, Orientation, ShapeKind

SCHEMA_VERSION = 1
ENV_VAR = "GRASPCTL_PROFILES"


def _shipped_dir() -> Path:
    # Installed from a wheel, the profiles are package data in graspctl/_profiles (setup.py maps
    # the package graspctl._profiles onto the repository's profiles/ folder); in a source
    # checkout or an editable install they are the repository's own profiles/, next to graspctl/.
    here = Path(__file__).resolve().parent
    packaged = here / "_profiles"
    return packaged if packaged.is_dir() else here.parent / "profiles"


PROFILES_DIR = _shipped_dir()
"""Profiles shipped with the package (the repository's ``profiles/``)."""


# --------------------------------------------------------------------------------------- rig ---


@dataclass(frozen=True)
class SimParams:
    timestep_s: float = field(default=0.002, metadata=rng(0.0001, 0.01))
    impratio: float = field(default=100.0, metadata=rng(1, 1000))
    noslip_iterations: int = field(default=0, metadata=rng(0, 100))
    """MuJoCo's noslip post-pass over the friction forces. MuJoCo's contacts are soft: under a
    steady tangential load a held object drifts at a speed set by the friction's impedance
    (0.07-0.3 mm/s over 10 s holds here at ``impratio`` 100, under 0.007 with 3 iterations), so
    a two-finger pinch at its load crept out of the hand in the hold; static friction does not
    do that. 0 (the default for a rig file without it) is the physics older logs were made
    with."""
    biotac_rate_hz: float = field(default=100.0, metadata=rng(1, 1000))
    pac_rate_hz: float = field(default=2000.0, metadata=rng(100, 20000))
    fsr_rate_hz: float = field(default=500.0, metadata=rng(1, 5000))
    loadcell_rate_hz: float = field(default=80.0, metadata=rng(1, 1000))
    servo_torque_nm: float = field(default=1.5, metadata=rng(0.01, 20))
    arm_acceleration_mps2: float = field(default=0.5, metadata=rng(0.01, 100))
    """The lift's acceleration and deceleration (the real rig's UR movel ``a``, the ``ur``
    block's ``acceleration_mps2``): the simulated arm used to start and stop its lift within one
    servo time constant (~1.5 m/s^2 and more), a jolt a UR does not give."""
    pad_seed: int = field(default=0, metadata=rng(0, 2**31 - 1))
    """Seed of the simulated FSR pads' part-to-part variation. The pads are hardware: fixed
    across trials (the trial seed randomises the object), so one calibration serves them all."""
    noise: bool = True
    hold_pull_n_per_s: float = field(default=0.0, metadata=rng(0, 1000))
    """A pull test: a downward force on the object, growing at this rate, from
    ``hold_pull_delay_s`` after the arm has first come to rest lifted (``PULL_ARM_HEIGHT_M``
    up) to the trial's end, as a lab hangs a growing weight from a held object. It makes drops
    happen, so that the slip detector's warning before a drop can be measured
    (docs/slip.md, "Pull test"). 0 (the default): no pull. Only the simulator has it; the
    controller feels it through the sensors only."""
    hold_pull_delay_s: float = field(default=1.0, metadata=rng(0, 60))
    """How long the lifted object is held still before the pull starts."""


@dataclass(frozen=True)
class SerialParams:
    port: str = "/dev/ttyUSB0"
    baud: int = field(default=1_000_000, metadata=rng(300, 10_000_000))
    timeout_s: float = field(default=1.0, metadata=rng(0.01, 60))


@dataclass(frozen=True)
class RosParams:
    """Real rig: the Shadow hand's ROS 1 side (docs/real-rig.md)."""

    tactile_topic: str = "/rh/tactile"
    joint_states_topic: str = "/joint_states"
    trajectory_state_topic: str = "/rh_trajectory_controller/state"
    """Published while Shadow's trajectory controller runs; it overwrites direct commands."""
    stream_timeout_s: float = field(default=0.1, metadata=rng(0.005, 10))
    """Fault when no tactile (or joint) message arrived for this long."""
    connect_timeout_s: float = field(default=5.0, metadata=rng(0.1, 120))
    electrodes: int = field(default=24, metadata=rng(19, 24))
    """Electrodes per BioTac: 24 on the BioTac SP, 19 on the older BioTac."""
    pac_rate_hz: float = field(default=2000.0, metadata=rng(100, 20000))


@dataclass(frozen=True)
class UrParams:
    """Real rig: the UR arm (RTDE for state, URScript for motion; docs/real-rig.md)."""

    host: str = "192.168.1.102"
    rtde_port: int = field(default=30004, metadata=rng(1, 65535))
    script_port: int = field(default=30002, metadata=rng(1, 65535))
    rtde_frequency_hz: float = field(default=125.0, metadata=rng(1, 500))
    acceleration_mps2: float = field(default=0.5, metadata=rng(0.01, 5))
    stop_deceleration_mps2: float = field(default=2.0, metadata=rng(0.01, 10))
    watchdog_hz: float = field(default=10.0, metadata=rng(1, 500))
    """The robot stops by itself when graspctl has not kicked its watchdog for 1/this s."""
    max_speed_mps: float = field(default=0.25, metadata=rng(0.001, 1))
    connect_timeout_s: float = field(default=3.0, metadata=rng(0.1, 60))


@dataclass(frozen=True)
class RigProfile:
    schema_version: int
    name: str = field(metadata=name_field())
    """Becomes part of file and folder names (logs, calibration): see ``config.NAME_PATTERN``."""
    backend: Literal["sim", "shadow"]
    description: str
    control: ControlParams
    hand: HandParams
    sim: SimParams = field(default_factory=SimParams)
    serial: SerialParams = field(default_factory=SerialParams)
    ros: RosParams = field(default_factory=RosParams)
    ur: UrParams = field(default_factory=UrParams)

    def for_grip(self, grip: Grip) -> RigProfile:
        """This profile with the grip's tip stops (:meth:`HandParams.for_grip`); a hand without
        a ``tips`` grip is a ProfileError naming ``hand.tips_tip_stop``."""
        try:
            hand = self.hand.for_grip(grip)
        except ValueError as e:
            raise ProfileError(self.name, "hand.tips_tip_stop", str(e)) from None
        return self if hand is self.hand else dataclasses.replace(self, hand=hand)

    def for_approach(self, approach: Approach) -> RigProfile:
        """This profile with the approach's pre-grasp pose (:meth:`HandParams.for_approach`);
        a hand without a top approach is a ProfileError naming ``hand.top_pregrasp_deg``."""
        try:
            hand = self.hand.for_approach(approach)
        except ValueError as e:
            raise ProfileError(self.name, "hand.top_pregrasp_deg", str(e)) from None
        return self if hand is self.hand else dataclasses.replace(self, hand=hand)

    def validate(self) -> Problems:
        problems: list[tuple[str, str]] = []
        if self.schema_version != SCHEMA_VERSION:
            problems.append(
                ("schema_version", f"{self.schema_version} is not supported; use {SCHEMA_VERSION}")
            )
        need, have = self.control.hold.min_fingers_in_contact, len(self.hand.fingers)
        if need > have:
            problems.append(
                (
                    "control.hold.min_fingers_in_contact",
                    f"{need} exceeds the {have} finger(s) in hand.fingers",
                )
            )
        if self.control.lift.compensation_gain_deg > 0 and self.control.slip.threshold <= 0:
            problems.append(
                (
                    "control.slip.threshold",
                    "must be above 0 while lift.compensation_gain_deg is (the step divides by it)",
                )
            )
        return problems


# ------------------------------------------------------------------------------------ object ---

# ObjectShape (the ``shape:`` block) is in graspctl.object_shape, imported above.


@dataclass(frozen=True)
class Compliance:
    """Contact softness. ``stiffness_n_per_m`` None means rigid (MuJoCo default contact)."""

    stiffness_n_per_m: float | None = field(default=None, metadata=rng(10, 1e7))
    damping_ratio: float = field(default=1.0, metadata=rng(0.01, 10))


@dataclass(frozen=True)
class Randomisation:
    mass_kg: tuple[float, float] = field(metadata=rng(0.001, 20))
    friction: tuple[float, float] = field(metadata=rng(0.01, 3))
    offset_m: float = field(default=0.02, metadata=rng(0, 0.2))
    """Max horizontal placement offset from nominal (uniform in a disc)."""
    yaw_deg: tuple[float, float] = field(default=(-180.0, 180.0), metadata=rng(-360, 360))

    def validate(self) -> Problems:
        return [
            (name, "give [low, high] with low <= high")
            for name in ("mass_kg", "friction", "yaw_deg")
            if getattr(self, name)[0] > getattr(self, name)[1]
        ]


@dataclass(frozen=True)
class ObjectProfile:
    schema_version: int
    name: str = field(metadata=name_field())
    """Becomes part of file names (logs, renders): see ``config.NAME_PATTERN``."""
    label: str
    shape: ObjectShape
    mass_kg: float = field(metadata=rng(0.001, 20))
    friction: float = field(metadata=rng(0.01, 3))
    compliance: Compliance
    randomise: Randomisation
    material: Literal["hard", "soft"] = "hard"
    notes: str = ""

    def validate(self) -> Problems:
        problems: list[tuple[str, str]] = []
        if self.schema_version != SCHEMA_VERSION:
            problems.append(
                ("schema_version", f"{self.schema_version} is not supported; use {SCHEMA_VERSION}")
            )
        lo, hi = self.randomise.mass_kg
        if not lo <= self.mass_kg <= hi:
            problems.append(
                ("mass_kg", f"{self.mass_kg} lies outside randomise.mass_kg [{lo}, {hi}]")
            )
        lo, hi = self.randomise.friction
        if not lo <= self.friction <= hi:
            problems.append(
                ("friction", f"{self.friction} lies outside randomise.friction [{lo}, {hi}]")
            )
        return problems


# ----------------------------------------------------------------------------------- loading ---


ProfileKind = Literal["rigs", "objects"]


@dataclass(frozen=True)
class ProfileDir:
    """A folder searched for profiles, and what named it."""

    path: Path
    origin: str
    """``--profiles``, ``$GRASPCTL_PROFILES`` or ``shipped``."""


@dataclass(frozen=True)
class FoundProfile:
    kind: ProfileKind
    name: str
    path: Path
    origin: str


_option_dirs: tuple[Path, ...] = ()


def set_profile_dirs(dirs: Sequence[Path | str]) -> None:
    """Search these folders first (the CLI's ``--profiles DIR`` option calls this).

    Each must exist; a folder that is not there is a one-line ProfileError, never silently
    skipped (the user would get the shipped profile of the same name without noticing)."""
    global _option_dirs
    checked: list[Path] = []
    for d in dirs:
        p = Path(d).expanduser()
        if not _is_dir(p):
            raise ProfileError(str(d), None, "--profiles: not a folder")
        checked.append(p)
    _option_dirs = tuple(checked)


def profile_dirs(base: Path | None = None) -> list[ProfileDir]:
    """The folders searched, in order: ``--profiles``, ``$GRASPCTL_PROFILES``, shipped.

    ``base`` replaces them all (tests, and callers that pin one folder)."""
    if base is not None:
        return [ProfileDir(Path(base), "base")]
    out = [ProfileDir(p, "--profiles") for p in _option_dirs]
    for part in os.environ.get(ENV_VAR, "").split(os.pathsep):
        if not part.strip():
            continue
        p = Path(part).expanduser()
        if not _is_dir(p):
            raise ProfileError(f"${ENV_VAR}", None, f"{show(part)} is not a folder")
        out.append(ProfileDir(p, f"${ENV_VAR}"))
    out.append(ProfileDir(PROFILES_DIR, "shipped"))
    return out


def _is_dir(p: Path) -> bool:
    try:
        return p.is_dir()
    except (OSError, ValueError):  # a NUL byte, a name too long
        return False


def find_profiles(kind: ProfileKind, base: Path | None = None) -> list[FoundProfile]:
    """Every profile of ``kind`` by name, sorted; a name found in several folders is the first's.

    Files whose stem is not a valid name (see ``config.NAME_PATTERN``) are left out: they can
    still be loaded by path. So is a folder named ``x.yaml``: no profile, and no suggestion."""
    found: dict[str, FoundProfile] = {}
    for d in profile_dirs(base):
        folder = d.path / kind
        if not _is_dir(folder):
            continue
        for p in sorted(folder.glob("*.yaml")):
            if p.stem in found or not NAME_PATTERN.fullmatch(p.stem) or ".." in p.stem:
                continue
            if not _is_dir(p):
                found[p.stem] = FoundProfile(kind, p.stem, p, d.origin)
    return [found[n] for n in sorted(found)]


def list_profiles(kind: ProfileKind, base: Path | None = None) -> list[str]:
    return [f.name for f in find_profiles(kind, base)]


def is_path(name_or_path: str) -> bool:
    """A profile argument naming a file (has a separator or a YAML suffix), not a name."""
    return "/" in name_or_path or os.sep in name_or_path or name_or_path.endswith((".yaml", ".yml"))


def _resolve(kind: ProfileKind, name_or_path: str, base: Path | None) -> Path:
    if is_path(name_or_path):
        return Path(name_or_path)
    what = kind[:-1]
    problem = safe_name_problem(name_or_path)
    if problem:
        raise ProfileError(f"{what} profile", None, f"{problem}; or give a path to a .yaml file")
    for f in find_profiles(kind, base):
        if f.name == name_or_path:
            return f.path
    known = ", ".join(list_profiles(kind, base)) or "none"
    where = ", ".join(str(d.path / kind) for d in profile_dirs(base))
    raise ProfileError(
        name_or_path, None, f"no {what} profile {name_or_path!r} in {where}; known: {known}"
    )


def load_rig(name_or_path: str = "sim", base: Path | None = None) -> RigProfile:
    path = _resolve("rigs", name_or_path, base)
    return from_data(RigProfile, read_yaml(path), str(path))


def load_object(name_or_path: str, base: Path | None = None) -> ObjectProfile:
    path = _resolve("objects", name_or_path, base)
    return from_data(ObjectProfile, read_yaml(path), str(path))


def load_profile_file(path: Path) -> RigProfile | ObjectProfile:
    """Read one file as a rig profile (under a ``rigs/`` folder, or a mapping with ``backend``)
    or else as an object profile; the file is read once."""
    data = read_yaml(path)
    is_rig = path.parent.name == "rigs" or (isinstance(data, dict) and "backend" in data)
    if is_rig:
        return from_data(RigProfile, data, str(path))
    return from_data(ObjectProfile, data, str(path))


def profile_to_data(profile: RigProfile | ObjectProfile) -> dict[str, object]:
    data = to_data(profile)
    assert isinstance(data, dict)
    return data


def deg(x: float) -> float:
    return math.radians(x)


__all__ = [
    "ENV_VAR",
    "PROFILES_DIR",
    "SCHEMA_VERSION",
    "SHADOW_JOINTS",
    "Compliance",
    "ContactParams",
    "ControlParams",
    "FingerJoints",
    "FoundProfile",
    "HandParams",
    "HoldParams",
    "JointLimitDeg",
    "LYING_KINDS",
    "LiftParams",
    "Normalisation",
    "ObjectProfile",
    "ObjectShape",
    "Orientation",
    "ProfileDir",
    "ProfileKind",
    "Randomisation",
    "RigProfile",
    "RosParams",
    "SafetyParams",
    "SerialParams",
    "ShapeKind",
    "SimParams",
    "SlipChannel",
    "SlipParams",
    "TareParams",
    "UrParams",
    "WrapParams",
    "deg",
    "find_profiles",
    "is_path",
    "list_profiles",
    "load_object",
    "load_profile_file",
    "load_rig",
    "profile_dirs",
    "profile_to_data",
    "set_profile_dirs",
]

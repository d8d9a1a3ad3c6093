"""Rig and object profiles: YAML files -> frozen, validated dataclasses.

Rig profiles (``profiles/rigs/*.yaml``) hold every controller constant (DESIGN.md section 2) and the
rig's hardware facts. Object profiles (``profiles/objects/*.yaml``) describe test objects for the
simulator and for labelling logs; **the controller never reads them** (zero-shot).

Angles in profiles are degrees (``*_deg``); the control core converts to radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from graspctl.config import from_data, read_yaml, rng, to_data
from graspctl.errors import ProfileError
from graspctl.frames import FINGERS

SCHEMA_VERSION = 1
PROFILES_DIR = Path(__file__).resolve().parent.parent / "profiles"
"""Profiles shipped with the package (the repository's ``profiles/``)."""

SlipChannel = Literal["pdc", "electrodes", "pac_energy"]
Normalisation = Literal["signed", "minmax"]


# --------------------------------------------------------------------------------------- rig ---


@dataclass(frozen=True)
class TareParams:
    samples: int = field(default=50, metadata=rng(5, 10000))
    window_counts: float = field(default=200.0, metadata=rng(1, 4000))
    normalisation: Normalisation = "signed"
    """'signed': S = clip(sign*(x-baseline)/window, 0, 1); 'minmax': the paper's literal
    min-max over [baseline-window, baseline+window] (idle reads 0.5)."""
    max_spread_counts: float = field(default=25.0, metadata=rng(0, 4000))
    """Refuse a tare whose PDC standard deviation exceeds this (finger moving or in contact)."""
    max_offset_counts: float = field(default=60.0, metadata=rng(0, 4000))
    """Refuse a tare whose PDC mean is this far from the rig's idle PDC (finger pressed)."""
    idle_pdc_counts: float = field(default=2540.0, metadata=rng(0, 4095))
    electrode_top_k: int = field(default=4, metadata=rng(1, 24))
    """Electrodes: the finger's value is the mean of the k largest per-electrode values."""
    timeout_s: float = field(default=5.0, metadata=rng(0.1, 600))
    """Fault if a finger has not delivered ``samples`` BioTac frames within this time."""


@dataclass(frozen=True)
class ContactParams:
    """FSR contact phase: flex each finger's base joint until its FSR reads contact."""

    fsr_contact_force_n: float = field(default=0.3, metadata=rng(0.01, 50))
    step_deg: float = field(default=0.5, metadata=rng(0.001, 10))
    timeout_s: float = field(default=8.0, metadata=rng(0.1, 600))
    stall_s: float = field(default=0.0, metadata=rng(0, 60))
    """A contact joint held at the full ``safety.max_lead_deg`` lead this long is blocked by
    the object with a part the FSR pad does not cover: it stops there (event ``contact_limit``,
    reason ``stalled``) instead of pushing until the phase times out. 0 disables it."""


@dataclass(frozen=True)
class WrapParams:
    """Coupled-joint wrap with Bezier easing (paper eqs. 1-3)."""

    bezier_k1: float = field(default=3.0, metadata=rng(-10, 10))
    bezier_k2: float = field(default=2.0, metadata=rng(-10, 10))
    theta_min_deg: float = field(default=0.05, metadata=rng(0, 10))
    theta_max_deg: float = field(default=1.0, metadata=rng(0, 10))
    tau_termination: float = field(default=0.1, metadata=rng(0, 1))
    channel: Literal["pdc", "electrodes"] = "pdc"
    timeout_s: float = field(default=10.0, metadata=rng(0.1, 600))
    squeeze_deg: float = field(default=0.0, metadata=rng(0, 45))
    """On tip contact, lead the measured J0 by this much (bounded by safety.max_lead_deg):
    with position servos the lead sets the grip force. 0 keeps the paper's stop-on-contact."""

    def validate(self) -> tuple[str, str] | None:
        if self.theta_min_deg > self.theta_max_deg:
            return "theta_min_deg", "must not exceed theta_max_deg"
        return None


@dataclass(frozen=True)
class SlipParams:
    window_s: float = field(default=0.1, metadata=rng(0.005, 10))
    channel: SlipChannel = "pdc"
    threshold: float = field(default=0.5, metadata=rng(0, None))
    """Change of slope between consecutive windows that counts as slip, in normalised-signal
    units per second (S/s) for pdc/electrodes, and in counts^2/s for pac_energy."""
    min_samples: int = field(default=3, metadata=rng(2, 100000))
    clip_signal: bool = False
    """Clip the pdc/electrode slip signal to [0, 1] like the contact signal S (the paper's
    literal normalisation). Off by default: a grip pressing PDC more than ``window_counts`` above
    its baseline then reads a flat 1, and a flat signal hides every slip."""


@dataclass(frozen=True)
class LiftParams:
    height_m: float = field(default=0.12, metadata=rng(0.0, 1.0))
    speed_mps: float = field(default=0.03, metadata=rng(0.001, 0.5))
    compensation_gain_deg: float = field(default=2.0, metadata=rng(0, 45))
    """Tightening step (deg of J0) per unit of |slope change| / threshold."""
    compensation_max_step_deg: float = field(default=4.0, metadata=rng(0, 45))
    pause_on_slip_s: float = field(default=0.0, metadata=rng(0, 10))
    height_tolerance_m: float = field(default=0.001, metadata=rng(0, 0.1))
    """The lift is done when the arm is within this of its target height."""
    timeout_s: float = field(default=30.0, metadata=rng(0.1, 600))
    """Fault if the arm has not reached the lift height within this time."""


@dataclass(frozen=True)
class HoldParams:
    duration_s: float = field(default=10.0, metadata=rng(0, 3600))
    min_fingers_in_contact: int = field(default=2, metadata=rng(1, 5))


@dataclass(frozen=True)
class SafetyParams:
    force_ceiling_n: float = field(default=15.0, metadata=rng(0.1, 200))
    """Per-finger ceiling on the FSR force; a finger at the ceiling stops tightening."""
    pdc_ceiling_counts: float = field(default=1200.0, metadata=rng(1, 4095))
    """Per-finger ceiling on PDC above its baseline."""
    max_lead_deg: float = field(default=15.0, metadata=rng(0.1, 90))
    """A closing target never leads the measured joint (J3, or J0 of the wrap) by more than this,
    so a blocked finger cannot wind up an unbounded servo force."""


@dataclass(frozen=True)
class ControlParams:
    tick_hz: float = field(default=100.0, metadata=rng(1, 2000))
    pregrasp_thumb_base_deg: float = field(default=70.0, metadata=rng(-90, 90))
    settle_s: float = field(default=0.5, metadata=rng(0, 60))
    tare: TareParams = field(default_factory=TareParams)
    contact: ContactParams = field(default_factory=ContactParams)
    wrap: WrapParams = field(default_factory=WrapParams)
    slip: SlipParams = field(default_factory=SlipParams)
    lift: LiftParams = field(default_factory=LiftParams)
    hold: HoldParams = field(default_factory=HoldParams)
    safety: SafetyParams = field(default_factory=SafetyParams)


@dataclass(frozen=True)
class FingerJoints:
    """Which Shadow joints play which role for one finger (fingers: J3 contact, J2/J1 wrap)."""

    contact_joint: str
    wrap_joints: tuple[str, ...]
    """One joint, or two coupled (J2, J1) driven through J0 = J1 + J2 with J1 <= J2."""
    pregrasp_deg: dict[str, float] = field(default_factory=dict)
    tip_stop: bool = False
    """Contact phase: also stop this digit's contact joint when its fingertip BioTac reads
    contact (S >= ``wrap.tau_termination``) before its FSR pad does (event ``contact_limit``,
    reason ``tip``). For a digit whose contact joint lies distal to its FSR pad (the sim thumb's
    THJ2 moves the middle and distal phalanges, not the proximal one carrying the pad) the pad
    can never report the contact that joint makes: without this the tip pushes the object at
    full lead until the joint's limit (it toppled the wine glass)."""


@dataclass(frozen=True)
class JointLimitDeg:
    lower_deg: float = field(metadata=rng(-180, 180))
    upper_deg: float = field(metadata=rng(-180, 180))

    def validate(self) -> tuple[str, str] | None:
        if self.lower_deg >= self.upper_deg:
            return "upper_deg", "must be greater than lower_deg"
        return None


@dataclass(frozen=True)
class HandParams:
    fingers: dict[str, FingerJoints]
    joint_limits: dict[str, JointLimitDeg]

    def validate(self) -> tuple[str, str] | None:
        for f in self.fingers:
            if f not in FINGERS:
                return f"fingers.{f}", f"unknown finger; use: {', '.join(FINGERS)}"
        for f, fj in self.fingers.items():
            for j in (fj.contact_joint, *fj.wrap_joints, *fj.pregrasp_deg):
                if j not in self.joint_limits:
                    return f"fingers.{f}", f"joint {j} has no entry in joint_limits"
            if not 1 <= len(fj.wrap_joints) <= 2:
                return f"fingers.{f}.wrap_joints", "give one joint, or two coupled (J2, J1)"
        return None


@dataclass(frozen=True)
class SimParams:
    timestep_s: float = field(default=0.002, metadata=rng(0.0001, 0.01))
    impratio: float = field(default=100.0, metadata=rng(1, 1000))
    biotac_rate_hz: float = field(default=100.0, metadata=rng(1, 1000))
    pac_rate_hz: float = field(default=2000.0, metadata=rng(100, 20000))
    fsr_rate_hz: float = field(default=500.0, metadata=rng(1, 5000))
    loadcell_rate_hz: float = field(default=80.0, metadata=rng(1, 1000))
    servo_torque_nm: float = field(default=1.5, metadata=rng(0.01, 20))
    pad_seed: int = field(default=0, metadata=rng(0, 2**31 - 1))
    """Seed of the simulated FSR pads' part-to-part variation. The pads are hardware: fixed
    across trials (the trial seed randomises the object), so one calibration serves them all."""
    noise: bool = True


@dataclass(frozen=True)
class SerialParams:
    port: str = "/dev/ttyUSB0"
    baud: int = field(default=1_000_000, metadata=rng(300, 10_000_000))
    timeout_s: float = field(default=1.0, metadata=rng(0.01, 60))


@dataclass(frozen=True)
class RigProfile:
    schema_version: int
    name: str
    backend: Literal["sim", "shadow"]
    description: str
    control: ControlParams
    hand: HandParams
    sim: SimParams = field(default_factory=SimParams)
    serial: SerialParams = field(default_factory=SerialParams)

    def validate(self) -> tuple[str, str] | None:
        if self.schema_version != SCHEMA_VERSION:
            return "schema_version", f"{self.schema_version} is not supported; use {SCHEMA_VERSION}"
        return None


# ------------------------------------------------------------------------------------ object ---

ShapeKind = Literal["cylinder", "sphere", "box", "ellipsoid", "stemmed_glass"]


@dataclass(frozen=True)
class ObjectShape:
    kind: ShapeKind
    radius_m: float | None = field(default=None, metadata=rng(0.001, 0.5))
    height_m: float | None = field(default=None, metadata=rng(0.001, 1.0))
    size_m: tuple[float, float, float] | None = field(default=None, metadata=rng(0.001, 1.0))
    """Full extents (box) or full axis lengths (ellipsoid), x y z."""
    stem_radius_m: float | None = field(default=None, metadata=rng(0.001, 0.1))
    stem_height_m: float | None = field(default=None, metadata=rng(0.001, 0.5))
    base_radius_m: float | None = field(default=None, metadata=rng(0.001, 0.2))

    def validate(self) -> tuple[str, str] | None:
        need = {
            "cylinder": ("radius_m", "height_m"),
            "sphere": ("radius_m",),
            "box": ("size_m",),
            "ellipsoid": ("size_m",),
            "stemmed_glass": (
                "radius_m",
                "height_m",
                "stem_radius_m",
                "stem_height_m",
                "base_radius_m",
            ),
        }[self.kind]
        for name in need:
            if getattr(self, name) is None:
                return name, f"required for kind {self.kind}"
        return None

    def height_extent_m(self) -> float:
        """Total height of the object when standing on the table."""
        if self.kind == "cylinder":
            assert self.height_m is not None
            return self.height_m
        if self.kind == "sphere":
            assert self.radius_m is not None
            return 2 * self.radius_m
        if self.kind in ("box", "ellipsoid"):
            assert self.size_m is not None
            return self.size_m[2]
        assert self.height_m is not None and self.stem_height_m is not None
        return self.height_m + self.stem_height_m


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

    def validate(self) -> tuple[str, str] | None:
        for name in ("mass_kg", "friction", "yaw_deg"):
            lo, hi = getattr(self, name)
            if lo > hi:
                return name, "give [low, high] with low <= high"
        return None


@dataclass(frozen=True)
class ObjectProfile:
    schema_version: int
    name: str
    label: str
    shape: ObjectShape
    mass_kg: float = field(metadata=rng(0.001, 20))
    friction: float = field(metadata=rng(0.01, 3))
    compliance: Compliance
    randomise: Randomisation
    material: Literal["hard", "soft"] = "hard"
    notes: str = ""

    def validate(self) -> tuple[str, str] | None:
        if self.schema_version != SCHEMA_VERSION:
            return "schema_version", f"{self.schema_version} is not supported; use {SCHEMA_VERSION}"
        lo, hi = self.randomise.mass_kg
        if not lo <= self.mass_kg <= hi:
            return "mass_kg", f"{self.mass_kg} lies outside randomise.mass_kg [{lo}, {hi}]"
        lo, hi = self.randomise.friction
        if not lo <= self.friction <= hi:
            return "friction", f"{self.friction} lies outside randomise.friction [{lo}, {hi}]"
        return None


# ----------------------------------------------------------------------------------- loading ---


ProfileKind = Literal["rigs", "objects"]


def _resolve(kind: ProfileKind, name_or_path: str, base: Path | None) -> Path:
    root = (base or PROFILES_DIR) / kind
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.parent != Path("."):
        return p
    candidate = root / f"{name_or_path}.yaml"
    if not candidate.exists():
        known = ", ".join(list_profiles(kind, base)) or "none"
        raise ProfileError(
            str(candidate), None, f"no {kind[:-1]} profile {name_or_path!r}; known: {known}"
        )
    return candidate


def list_profiles(kind: ProfileKind, base: Path | None = None) -> list[str]:
    root = (base or PROFILES_DIR) / kind
    return sorted(p.stem for p in root.glob("*.yaml"))


def load_rig(name_or_path: str = "sim", base: Path | None = None) -> RigProfile:
    path = _resolve("rigs", name_or_path, base)
    return from_data(RigProfile, read_yaml(path), str(path))


def load_object(name_or_path: str, base: Path | None = None) -> ObjectProfile:
    path = _resolve("objects", name_or_path, base)
    return from_data(ObjectProfile, read_yaml(path), str(path))


def profile_to_data(profile: RigProfile | ObjectProfile) -> dict[str, object]:
    data = to_data(profile)
    assert isinstance(data, dict)
    return data


def deg(x: float) -> float:
    return math.radians(x)

"""A fake rig for tests: scripted sensor physics in plain Python, no MuJoCo, no hardware.

It plays the part ``httpx.MockTransport`` plays for httpx: the real trial loop, controller,
calibration and recorder run against it in milliseconds, and the backend contract tests
(``tests/rig/test_contract.py``) hold it to the same rules as the simulator and the real rig.

The "object" is a set of joint angles: each finger's base pad meets it when the finger's contact
joint reaches ``pad_contact_deg``, its fingertip when the coupled J0 (J1 + J2, or the thumb's
wrap joint) reaches ``tip_contact_deg``. Past those angles the joint stops and the servo's lead
(target minus position) becomes force, as with a position-controlled hand pressing an object.
``FakeObject`` is ``None`` for an empty hand: nothing is ever touched.

Sensors follow the real rig's formats and rates (BioTac frames at 100 Hz with 20 PAC samples at
2 kHz, FSR counts through the simulated pads' model so the simulated calibration fits them);
the arm integrates its commanded speed. Faults are scripted in :class:`FakeScript`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from graspctl.errors import RigError, SafetyError, SensorAbsentError
from graspctl.frames import (
    FINGERS,
    N_ELECTRODES,
    SHADOW_ABSENT_PDC,
    ArmCommand,
    ArmMode,
    ArmState,
    BioTacFrame,
    FsrFrame,
    HandCommand,
    JointState,
)
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.base import Connection, JointLimit, Rig, check_hand_command
from graspctl.rig.factory import RigOptions

STEP_NS = 5_000_000  # 200 Hz internal step (FSR frames); BioTac frames every 2nd step, 100 Hz
BIOTAC_EVERY = 2
PAC_PER_FRAME = 20  # 2 kHz PAC over a 10 ms frame
PAC_RATE_HZ = 2000.0
JOINT_SPEED_RAD_S = 2.0  # servo slew: a Shadow finger joint moves ~2 rad/s unloaded
ARM_HEIGHT_RANGE_M = (-0.05, 0.30)
MAX_ARM_SPEED_MPS = 0.25


@dataclass(frozen=True)
class FakeObject:
    pad_contact_deg: float = 25.0
    """Contact-joint angle at which the finger's base pad meets the object."""
    tip_contact_deg: float = 35.0
    """J0 (coupled J1 + J2) angle at which the fingertip meets it."""
    pad_n_per_deg: float = 0.4
    """Base-pad force per degree of servo lead past the contact angle."""
    tip_n_per_deg: float = 0.5
    pdc_counts_per_n: float = 60.0
    """PDC rise per newton at the fingertip (a BioTac reads ~50-100 counts/N at light loads)."""


@dataclass(frozen=True)
class FakeScript:
    obj: FakeObject | None = FakeObject()
    absent: tuple[str, ...] = ()
    """Fingers whose BioTac reports the Shadow driver's absent code."""
    tactile_stops_at_s: float | None = None
    """The BioTac stream goes silent at this time; reads raise after ``stream_timeout_s``."""
    stream_timeout_s: float = 0.1
    fault_at_s: float | None = None
    """Every read and command raises RigError from this time (a transport that died)."""


class _State:
    def __init__(self, profile: RigProfile, script: FakeScript, seed: int) -> None:
        self.script = script
        self.rng = np.random.default_rng(seed)
        self.t_ns = 0
        self.steps = 0
        lim = profile.hand.joint_limits
        self.limits = {
            j: JointLimit(math.radians(v.lower_deg), math.radians(v.upper_deg))
            for j, v in lim.items()
        }
        self.q = {j: min(max(0.0, v.lower_rad), v.upper_rad) for j, v in self.limits.items()}
        self.target = dict(self.q)
        self.fingers = dict(profile.hand.fingers)
        self.arm_z = 0.0
        self.arm_target = 0.0
        self.arm_speed = 0.0
        self.biotac: list[BioTacFrame] = []
        self.fsr: list[FsrFrame] = []
        self.last_biotac_ns = 0
        self.electrode_base = self.rng.integers(2200, 3200, size=N_ELECTRODES)
        self.pdc_base = 2540
        from graspctl.rig.sim.fsr_model import FsrPadModel  # numpy only; no MuJoCo

        self.pads = FsrPadModel.from_seed(FINGERS, profile.sim.pad_seed)

    def _wrap_deg(self, f: str) -> float:
        return math.degrees(sum(self.q[j] for j in self.fingers[f].wrap_joints))

    def _wrap_target_deg(self, f: str) -> float:
        return math.degrees(sum(self.target[j] for j in self.fingers[f].wrap_joints))

    def forces(self) -> tuple[dict[str, float], dict[str, float]]:
        """(base-pad force, fingertip force) per finger, N."""
        pad: dict[str, float] = {}
        tip: dict[str, float] = {}
        obj = self.script.obj
        for f, fj in self.fingers.items():
            if obj is None:
                pad[f] = tip[f] = 0.0
                continue
            lead_pad = math.degrees(self.target[fj.contact_joint]) - obj.pad_contact_deg
            lead_tip = self._wrap_target_deg(f) - obj.tip_contact_deg
            reached_pad = math.degrees(self.q[fj.contact_joint]) >= obj.pad_contact_deg - 1e-6
            reached_tip = self._wrap_deg(f) >= obj.tip_contact_deg - 1e-6
            pad[f] = obj.pad_n_per_deg * lead_pad if reached_pad and lead_pad > 0 else 0.0
            tip[f] = obj.tip_n_per_deg * lead_tip if reached_tip and lead_tip > 0 else 0.0
        return pad, tip

    def _move_joints(self, dt: float) -> None:
        obj = self.script.obj
        step = JOINT_SPEED_RAD_S * dt
        for j, tgt in self.target.items():
            q = self.q[j]
            self.q[j] = q + max(-step, min(step, tgt - q))
        if obj is None:
            return
        for fj in self.fingers.values():
            c = fj.contact_joint
            self.q[c] = min(self.q[c], math.radians(obj.pad_contact_deg))
            wrap = fj.wrap_joints
            total = sum(self.q[j] for j in wrap)
            stop = math.radians(obj.tip_contact_deg)
            if total > stop:  # take the excess off the last joint first (J1 before J2)
                excess = total - stop
                for j in reversed(wrap):
                    cut = min(excess, self.q[j] - self.limits[j].lower_rad)
                    self.q[j] -= cut
                    excess -= cut

    def step(self) -> None:
        dt = STEP_NS / 1e9
        self.t_ns += STEP_NS
        self.steps += 1
        self._move_joints(dt)
        dz = self.arm_target - self.arm_z
        self.arm_z += math.copysign(min(abs(dz), self.arm_speed * dt), dz)
        pad, tip = self.forces()
        force = np.array([pad.get(f, 0.0) for f in FINGERS])
        self.fsr.append(
            FsrFrame(
                self.t_ns,
                dict(zip(FINGERS, self.pads.counts(force, self.rng).tolist(), strict=True)),
            )
        )
        stops = self.script.tactile_stops_at_s
        if self.steps % BIOTAC_EVERY == 0 and (stops is None or self.t_ns < stops * 1e9):
            self._biotac_frames(tip)

    def _biotac_frames(self, tip: Mapping[str, float]) -> None:
        obj = self.script.obj
        per_n = obj.pdc_counts_per_n if obj is not None else 0.0
        start = self.t_ns - STEP_NS * BIOTAC_EVERY
        for f in FINGERS:
            if f in self.script.absent:
                pdc = SHADOW_ABSENT_PDC
                electrodes = np.zeros(N_ELECTRODES, dtype=np.int32)
            else:
                force = tip.get(f, 0.0)
                pdc = int(round(self.pdc_base + per_n * force + self.rng.normal(0, 2)))
                drop = np.zeros(N_ELECTRODES)
                drop[:6] = 25.0 * force  # the electrodes under the contact
                noise = self.rng.normal(0, 5, N_ELECTRODES)  # stable electrode noise ~5 counts
                electrodes = np.round(self.electrode_base - drop + noise).astype(np.int32)
            pac = np.round(self.rng.normal(2048, 3, PAC_PER_FRAME)).astype(np.int32)
            self.biotac.append(
                BioTacFrame(f, self.t_ns, pdc, 2300, 2048, electrodes, pac, start, PAC_RATE_HZ)
            )
        self.last_biotac_ns = self.t_ns


class FakeRig(Connection):
    """A :class:`~graspctl.rig.base.Rig` whose physics is :class:`FakeScript`; see the module
    docstring. ``FakeRig(profile, script, seed)``; like every backend, the constructor does no
    work and every part raises :class:`RigError` until :meth:`connect`."""

    def __init__(self, profile: RigProfile, script: FakeScript | None = None, seed: int = 0):
        self.name = f"fake ({profile.name})"
        self.profile = profile
        self.script = script or FakeScript()
        self.seed = seed
        self._state: _State | None = None
        self.clock = _Clock(self)
        self.hand = _Hand(self)
        self.arm = _Arm(self)
        self.tactile = _Tactile(self)
        self.fsr = _Fsr(self)
        self.reference = None
        self.truth = None
        self.commands: list[HandCommand] = []
        """Every hand command applied, for tests."""

    def connect(self) -> None:
        if self._state is None:
            self._state = _State(self.profile, self.script, self.seed)

    def close(self) -> None:
        self._state = None

    def state(self) -> _State:
        s = self._state
        if s is None:
            raise RigError(f"{self.name}: not connected (use connect() or 'with')")
        fault = self.script.fault_at_s
        if fault is not None and s.t_ns >= fault * 1e9:
            raise RigError(f"{self.name}: scripted transport fault at {fault:g} s")
        return s


def build_rig(profile: RigProfile, obj: ObjectProfile | None, options: RigOptions) -> Rig:
    """The factory signature, for ``open_trial(..., rig_factory=fake.build_rig)``: the object
    profile only labels the trial; the fake's object is the default :class:`FakeObject`."""
    return FakeRig(profile, FakeScript(absent=options.absent), seed=options.seed)


class _Part:
    def __init__(self, rig: FakeRig) -> None:
        self._rig = rig


class _Clock(_Part):
    def now_ns(self) -> int:
        return self._rig.state().t_ns

    def wait_until(self, t_ns: int) -> None:
        s = self._rig.state()
        while s.t_ns + STEP_NS <= t_ns:
            s.step()


class _Hand(_Part):
    @property
    def joint_limits(self) -> Mapping[str, JointLimit]:
        return self._rig.state().limits

    def read_joints(self) -> JointState:
        s = self._rig.state()
        return JointState(s.t_ns, dict(s.q), {j: 0.0 for j in s.q})

    def command(self, cmd: HandCommand) -> None:
        s = self._rig.state()
        check_hand_command(cmd, s.limits)
        s.target.update(cmd.targets_rad)
        self._rig.commands.append(cmd)

    def make_safe(self) -> None:
        s = self._rig._state
        if s is not None:
            s.target = dict(s.q)


class _Arm(_Part):
    def read_arm(self) -> ArmState:
        s = self._rig.state()
        moving = abs(s.arm_target - s.arm_z) > 1e-9
        return ArmState(
            s.t_ns, s.arm_z, math.copysign(s.arm_speed, s.arm_target - s.arm_z) * moving
        )

    def command_arm(self, cmd: ArmCommand) -> None:
        s = self._rig.state()
        if cmd.mode is not ArmMode.MOVE:
            self.stop()
            return
        lo, hi = ARM_HEIGHT_RANGE_M
        h, v = cmd.target_height_m, cmd.speed_mps
        if not (math.isfinite(h) and lo <= h <= hi):
            raise SafetyError(f"arm target height {h!r} m outside [{lo}, {hi}] m")
        if not (math.isfinite(v) and 0.0 < v <= MAX_ARM_SPEED_MPS):
            raise SafetyError(f"arm speed {v!r} m/s outside (0, {MAX_ARM_SPEED_MPS}]")
        s.arm_target, s.arm_speed = h, v

    def stop(self) -> None:
        s = self._rig._state
        if s is not None:
            s.arm_target, s.arm_speed = s.arm_z, 0.0


class _Tactile(_Part):
    @property
    def fingers(self) -> Sequence[str]:
        return FINGERS

    def read_biotac(self) -> list[BioTacFrame]:
        s = self._rig.state()
        stops = s.script.tactile_stops_at_s
        if stops is not None and s.t_ns - s.last_biotac_ns > s.script.stream_timeout_s * 1e9:
            raise SensorAbsentError(
                f"{self._rig.name}: no BioTac frame for "
                f"{(s.t_ns - s.last_biotac_ns) / 1e6:.0f} ms (stream stopped)"
            )
        out, s.biotac = s.biotac, []
        return out


class _Fsr(_Part):
    @property
    def pads(self) -> Sequence[str]:
        return FINGERS

    def read_fsr(self) -> list[FsrFrame]:
        s = self._rig.state()
        out, s.fsr = s.fsr, []
        return out

"""Synthetic BioTac/FSR frames and a tiny pure "plant" for the control core's tests.

No physics: just enough behaviour to drive the grasp controller through every phase with
deterministic, seeded data. Other tests may reuse the frame factories.

Numbers follow docs/sensors.md: PDC idle ~2540, PAC ~2048 at 2 kHz, electrodes ~2800-3700
at rest and falling under contact, frames at 100 Hz.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from graspctl.control.coupling import WrapJoint
from graspctl.control.grasp import ControlOutput, Observation
from graspctl.frames import (
    N_ELECTRODES,
    SHADOW_ABSENT_PDC,
    ArmMode,
    ArmState,
    BioTacFrame,
    FsrForces,
    JointState,
)
from graspctl.profiles import HandParams

IDLE_PDC = 2540
IDLE_PAC = 2050
IDLE_TDC = 2500
IDLE_ELECTRODES = np.linspace(2800, 3700, N_ELECTRODES).round().astype(np.int32)
PAC_RATE_HZ = 2000.0
FRAME_NS = 10_000_000  # 100 Hz


def make_frame(
    finger: str,
    stamp_ns: int,
    pdc: int = IDLE_PDC,
    electrodes: Sequence[int] | np.ndarray | None = None,
    pac: Sequence[int] | np.ndarray | None = None,
    tdc: int = IDLE_TDC,
    tac: int = 2000,
    pac_rate_hz: float = PAC_RATE_HZ,
) -> BioTacFrame:
    """A BioTac frame; PAC defaults to 20 idle samples ending at ``stamp_ns``."""
    el = IDLE_ELECTRODES.copy() if electrodes is None else np.asarray(electrodes, dtype=np.int32)
    p = np.full(20, IDLE_PAC, dtype=np.int32) if pac is None else np.asarray(pac, dtype=np.int32)
    start = stamp_ns - int(round(p.shape[0] * 1e9 / pac_rate_hz))
    return BioTacFrame(finger, stamp_ns, int(pdc), tdc, tac, el, p, start, pac_rate_hz)


def absent_frame(finger: str, stamp_ns: int) -> BioTacFrame:
    return make_frame(finger, stamp_ns, pdc=SHADOW_ABSENT_PDC)


def idle_frames(
    finger: str, n: int, t0_ns: int = 0, seed: int = 0, noise_counts: float = 2.0
) -> list[BioTacFrame]:
    """``n`` idle frames at 100 Hz with small seeded noise (a good tare)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        pdc = IDLE_PDC + int(round(rng.normal(0, noise_counts)))
        el = IDLE_ELECTRODES + rng.normal(0, noise_counts, N_ELECTRODES).round().astype(np.int32)
        pac = IDLE_PAC + rng.normal(0, noise_counts, 20).round().astype(np.int32)
        out.append(make_frame(finger, t0_ns + i * FRAME_NS, pdc, el, pac))
    return out


@dataclass
class FingerScript:
    """Where this finger's object surface is (None: never touched)."""

    fsr_block_deg: float | None = None  # contact joint angle at which the FSR pad meets the object
    tip_block_deg: float | None = None  # J0 at which the fingertip meets the object
    fsr_n_per_deg: float = 0.4  # pad force per degree the target leads a blocked joint
    pdc_per_deg: float = 30.0  # PDC counts per degree the J0 target leads a blocked J0
    slip_at_height_m: float | None = None  # arm height where a slip starts (PDC falls)
    slip_counts_per_s: float = 400.0
    slip_duration_s: float = 0.3
    absent_at_ns: int | None = None  # from then on the BioTac reports the absent code
    tip_on_contact_deg: float | None = None  # contact joint angle at which the TIP meets it
    lost_at_height_m: float | None = None  # arm height from which pad and tip touch nothing


@dataclass
class FakePlant:
    """Commands -> joint states (rate-limited servos, blocked by the 'object'), arm, sensors."""

    hand: HandParams
    scripts: Mapping[str, FingerScript]
    servo_deg_per_tick: float = 3.0
    seed: int = 0
    noise_counts: float = 1.0
    t_ns: int = 0
    pos: dict[str, float] = field(default_factory=dict)
    targets: dict[str, float] = field(default_factory=dict)
    height_m: float = 0.0
    arm_mode: ArmMode = ArmMode.HOLD
    arm_target_m: float = 0.0
    arm_speed_mps: float = 0.0
    slip_started_ns: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.pos = {j: 0.0 for j in self.hand.joint_limits}
        self.targets = dict(self.pos)
        self.wrap = {
            f: WrapJoint.from_profile(fj, self.hand) for f, fj in self.hand.fingers.items()
        }

    # ---- plant ----
    def apply(self, out: ControlOutput) -> None:
        if out.hand is not None:
            self.targets.update(out.hand.targets_rad)
        if out.arm is not None:
            self.arm_mode = out.arm.mode
            self.arm_target_m = out.arm.target_height_m
            self.arm_speed_mps = out.arm.speed_mps

    def _blocked_j0(self, f: str) -> float | None:
        s = self.scripts.get(f)
        return None if s is None or s.tip_block_deg is None else math.radians(s.tip_block_deg)

    def advance(self) -> None:
        dt = FRAME_NS * 1e-9
        self.t_ns += FRAME_NS
        rate = math.radians(self.servo_deg_per_tick)
        for j, tgt in self.targets.items():
            self.pos[j] += float(np.clip(tgt - self.pos[j], -rate, rate))
        for f, fj in self.hand.fingers.items():
            s = self.scripts.get(f, FingerScript())
            cj = fj.contact_joint
            if s.fsr_block_deg is not None:
                self.pos[cj] = min(self.pos[cj], math.radians(s.fsr_block_deg))
            if s.tip_on_contact_deg is not None:
                self.pos[cj] = min(self.pos[cj], math.radians(s.tip_on_contact_deg))
            blk = self._blocked_j0(f)
            if blk is not None:
                w = self.wrap[f]
                j0 = w.measured(self.pos)
                if j0 > blk:
                    self.pos.update(w.targets(blk))
        if self.arm_mode is ArmMode.MOVE:
            step = self.arm_speed_mps * dt
            self.height_m += float(np.clip(self.arm_target_m - self.height_m, -step, step))

    # ---- sensors ----
    def _lead_deg(self, f: str) -> float:
        blk = self._blocked_j0(f)
        if blk is None:
            return 0.0
        w = self.wrap[f]
        j0_t = w.measured(self.targets)
        return max(0.0, math.degrees(j0_t - w.measured(self.pos)))

    def fsr_force(self, f: str) -> float:
        s = self.scripts.get(f, FingerScript())
        if s.fsr_block_deg is None or self._lost(s):
            return 0.0
        cj = self.hand.fingers[f].contact_joint
        lead = math.degrees(self.targets[cj] - self.pos[cj])
        at_block = self.pos[cj] >= math.radians(s.fsr_block_deg) - 1e-9
        return max(0.0, lead) * s.fsr_n_per_deg if at_block else 0.0

    def _lost(self, s: FingerScript) -> bool:
        return s.lost_at_height_m is not None and self.height_m >= s.lost_at_height_m

    def frame(self, f: str) -> BioTacFrame:
        s = self.scripts.get(f, FingerScript())
        if s.absent_at_ns is not None and self.t_ns >= s.absent_at_ns:
            return absent_frame(f, self.t_ns)
        pdc = IDLE_PDC + (0.0 if self._lost(s) else s.pdc_per_deg * self._lead_deg(f))
        if s.tip_on_contact_deg is not None:
            cj = self.hand.fingers[f].contact_joint
            if self.pos[cj] >= math.radians(s.tip_on_contact_deg) - 1e-9:
                pdc += s.pdc_per_deg * (
                    1.0 + max(0.0, math.degrees(self.targets[cj] - self.pos[cj]))
                )
        if s.slip_at_height_m is not None and self.height_m >= s.slip_at_height_m:
            t0 = self.slip_started_ns.setdefault(f, self.t_ns)
            el = min((self.t_ns - t0) * 1e-9, s.slip_duration_s)
            pdc -= s.slip_counts_per_s * el
        pdc += self.rng.normal(0, self.noise_counts)
        pac = IDLE_PAC + self.rng.normal(0, 2, 20).round().astype(np.int32)
        return make_frame(f, self.t_ns, int(round(pdc)), pac=pac)

    def observe(self) -> Observation:
        frames = [self.frame(f) for f in self.hand.fingers]
        fsr = FsrForces(self.t_ns, {f: self.fsr_force(f) for f in self.hand.fingers})
        return Observation(
            stamp_ns=self.t_ns,
            biotac=frames,
            fsr=fsr,
            joints=JointState(self.t_ns, dict(self.pos)),
            arm=ArmState(self.t_ns, self.height_m),
        )

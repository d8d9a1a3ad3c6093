"""A scripted (non-controller) grasp-lift-hold, to exercise and measure the simulated rig.

It mirrors the paper's method closely enough to test the scene -- flex each digit's contact joint
until its FSR pad reads contact, curl the wrap joints until the BioTac's PDC rises, squeeze, lift,
hold -- but it is deliberately simple and independent of :mod:`graspctl.control`: tests of the
simulator must not depend on the controller they will later be used to judge. It talks to the rig
only through the public interfaces (plus truth, which it only records).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, field

import numpy as np

from graspctl.frames import (
    FINGERS,
    ArmCommand,
    ArmMode,
    BioTacFrame,
    FsrFrame,
    HandCommand,
    SimTruth,
)
from graspctl.rig.sim.rig import SimRig


@dataclass
class ScriptParams:
    tick_s: float = 0.01
    settle_s: float = 0.3
    contact_step_deg: float = 0.5
    wrap_step_deg: float = 0.8
    fsr_contact_counts: int = 250
    """~0.2-0.3 N on a nominal pad (Interlink divider: 0.2 N ~ 30 kOhm ~ 1.3 V ~ 256 counts)."""
    pdc_contact_counts: float = 20.0
    max_lead_deg: float = 15.0
    squeeze_deg: float = 6.0
    """Extra lead on every closing joint after the wrap: sets the grip force."""
    close_timeout_s: float = 6.0
    lift_height_m: float = 0.12
    lift_speed_mps: float = 0.03
    hold_s: float = 10.0


@dataclass
class ScriptResult:
    truth: list[SimTruth] = field(default_factory=list)
    biotac: list[BioTacFrame] = field(default_factory=list)
    fsr: list[FsrFrame] = field(default_factory=list)
    fsr_contact: dict[str, bool] = field(default_factory=dict)
    tip_contact: dict[str, bool] = field(default_factory=dict)
    phase_t_s: dict[str, float] = field(default_factory=dict)

    def final_height_m(self) -> float:
        return self.truth[-1].object_height_m if self.truth else float("nan")

    def held_at_end(self) -> bool:
        return bool(self.truth) and self.truth[-1].object_held

    def max_height_m(self) -> float:
        return max((t.object_height_m for t in self.truth), default=float("nan"))


def run_scripted(
    rig: SimRig,
    p: ScriptParams | None = None,
    *,
    keep_frames: bool = True,
    until: str = "hold",
    stop_after_s: float | None = None,
) -> ScriptResult:
    """Run the scripted trial on a connected rig; ``until`` in close | lift | hold.

    ``stop_after_s`` ends it early once the rig's clock passes that time.
    """
    p = p or ScriptParams()
    res = ScriptResult()
    with contextlib.suppress(_Stop):
        _script(rig, p, res, keep_frames, until, stop_after_s)
    return res


class _Stop(Exception):
    pass


def _script(
    rig: SimRig,
    p: ScriptParams,
    res: ScriptResult,
    keep_frames: bool,
    until: str,
    stop_after_s: float | None,
) -> None:
    stop_ns = None if stop_after_s is None else int(stop_after_s * 1e9)
    hp = rig.profile.hand
    clock, hand = rig.clock, rig.hand
    tick = int(round(p.tick_s * 1e9))
    t = clock.now_ns()
    lim = hand.joint_limits
    lead = math.radians(p.max_lead_deg)

    def step() -> list[BioTacFrame]:
        nonlocal t
        t += tick
        clock.wait_until(t)
        if stop_ns is not None and t >= stop_ns:
            raise _Stop
        bt = rig.tactile.read_biotac()
        fs = rig.fsr.read_fsr()
        tr = rig.truth.read_truth() if rig.truth else []
        res.truth.extend(tr)
        if keep_frames:
            res.biotac.extend(bt)
            res.fsr.extend(fs)
        step.last_fsr = fs[-1] if fs else step.last_fsr  # type: ignore[attr-defined]
        for frame in bt:
            step.last_pdc[frame.finger] = frame.pdc  # type: ignore[attr-defined]
        return bt

    step.last_fsr = None  # type: ignore[attr-defined]
    step.last_pdc = {}  # type: ignore[attr-defined]

    # Settle and tare (PDC baseline per finger).
    pdcs: dict[str, list[int]] = {f: [] for f in FINGERS}
    while t < clock.now_ns() + int(p.settle_s * 1e9) or not any(pdcs.values()):
        for frame in step():
            pdcs[frame.finger].append(frame.pdc)
        if len(pdcs["ff"]) >= int(p.settle_s / p.tick_s):
            break
    base = {f: float(np.mean(v)) if v else 0.0 for f, v in pdcs.items()}

    fingers = [f for f in FINGERS if f in hp.fingers]
    contact_j = {f: hp.fingers[f].contact_joint for f in fingers}
    wrap_j = {f: tuple(hp.fingers[f].wrap_joints) for f in fingers}
    targets = {j: v for j, v in hand.read_joints().position_rad.items()}
    # Start the command from the pre-grasp targets the rig holds.
    targets.update(rig._eng().targets)
    phase = {f: "contact" for f in fingers}
    t_close0 = clock.now_ns()
    res.phase_t_s["close"] = t_close0 / 1e9

    def j0(f: str, pos: dict[str, float]) -> float:
        return sum(pos[j] for j in wrap_j[f])

    def set_j0(f: str, value: float) -> None:
        names = wrap_j[f]
        if len(names) == 1:
            lo, hi = lim[names[0]].lower_rad, lim[names[0]].upper_rad
            targets[names[0]] = min(max(value, lo), hi)
            return
        j2, j1 = names
        hi2, hi1 = lim[j2].upper_rad, min(lim[j1].upper_rad, lim[j2].upper_rad)
        v = min(max(value, 0.0), hi2 + hi1)
        targets[j2] = min(v, hi2)
        targets[j1] = v - targets[j2]

    while any(ph in ("contact", "wrap") for ph in phase.values()):
        if clock.now_ns() - t_close0 > p.close_timeout_s * 1e9:
            break
        pos = dict(hand.read_joints().position_rad)
        fsr = step.last_fsr  # type: ignore[attr-defined]
        for f in fingers:
            if phase[f] == "contact":
                j = contact_j[f]
                if fsr is not None and fsr.counts[f] >= p.fsr_contact_counts:
                    res.fsr_contact[f] = True
                    phase[f] = "wrap"
                elif targets[j] >= lim[j].upper_rad - 1e-9:
                    res.fsr_contact[f] = False
                    phase[f] = "wrap"
                else:
                    v = targets[j] + math.radians(p.contact_step_deg)
                    targets[j] = min(v, lim[j].upper_rad, pos[j] + lead)
            elif phase[f] == "wrap":
                if step.last_pdc.get(f, 0) - base[f] >= p.pdc_contact_counts:  # type: ignore[attr-defined]
                    res.tip_contact[f] = True
                    phase[f] = "done"
                    continue
                cur = j0(f, targets)
                names = wrap_j[f]
                top = sum(lim[n].upper_rad for n in names)
                if cur >= top - 1e-9:
                    res.tip_contact[f] = False
                    phase[f] = "done"
                    continue
                set_j0(f, min(cur + math.radians(p.wrap_step_deg), j0(f, pos) + lead))
        hand.command(HandCommand(t, dict(targets)))
        step()

    # Squeeze: lead every closing joint by squeeze_deg past where it is.
    pos = dict(hand.read_joints().position_rad)
    sq = math.radians(p.squeeze_deg)
    for f in fingers:
        j = contact_j[f]
        targets[j] = min(max(targets[j], pos[j] + sq), lim[j].upper_rad)
        set_j0(f, max(j0(f, targets), j0(f, pos) + sq))
    hand.command(HandCommand(t, dict(targets)))
    for _ in range(int(0.3 / p.tick_s)):
        step()
    res.phase_t_s["lift"] = clock.now_ns() / 1e9
    if until == "close":
        return
    rig.arm.command_arm(ArmCommand(t, ArmMode.MOVE, p.lift_height_m, p.lift_speed_mps))
    for _ in range(int((p.lift_height_m / p.lift_speed_mps + 0.2) / p.tick_s)):
        step()
    res.phase_t_s["hold"] = clock.now_ns() / 1e9
    if until == "lift":
        return
    rig.arm.command_arm(ArmCommand(t, ArmMode.HOLD))
    for _ in range(int(p.hold_s / p.tick_s)):
        step()
    res.phase_t_s["end"] = clock.now_ns() / 1e9

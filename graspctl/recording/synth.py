"""Synthetic trials at the simulated rig's rates: for tests, benchmarks and analysis checks.

Not a simulator: a scripted grasp whose signals are known in closed form, so tests can compare
analysis results with hand-computed values. Per finger the PDC is idle, ramps up on contact
at ``pdc_ramp_counts_per_s`` to a plateau, falls at ``slip_pdc_counts_per_s`` during each slip
episode, and returns to idle after a drop. Electrodes fall with the PDC rise; PAC is centred
noise whose amplitude grows during slip. Truth follows the script: the object rises with the
arm, slides down at the episode's speed during a slip, and falls at a drop.

A small scripted controller produces what the real trial loop records: 'phase' events, the tare
baseline (from the core's ``compute_baseline``), per-tick controller state, and 'slip' events
from the core's :class:`~graspctl.control.slip.SlipDetector`, fed exactly as the grasp
controller feeds it (the frames of each tick that starts in lift or hold, from the lift start).

Size: synthetic logs for tests and benchmarks, one builder per channel; they mirror the
recorder's channels one for one, so they change together.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspctl.frames import (
    FINGERS,
    N_ELECTRODES,
    ArmCommand,
    ArmMode,
    ArmState,
    BioTacFrame,
    FsrForces,
    FsrFrame,
    HandCommand,
    JointState,
    SimTruth,
    joint_name,
)

_NS = 1_000_000_000
IDLE_PDC = 2540
IDLE_PAC = 2048


@dataclass(frozen=True)
class SlipEpisode:
    start_s: float
    end_s: float
    speed_mps: float = 0.01
    fingers: tuple[str, ...] = FINGERS


@dataclass(frozen=True)
class Scenario:
    duration_s: float = 6.0
    tick_hz: float = 100.0
    biotac_hz: float = 100.0
    pac_hz: float = 2000.0
    fsr_hz: float = 500.0
    settle_s: float = 0.5  # pregrasp; tare follows (50 frames)
    contact_s: float = 1.5  # contact starts: PDC ramps
    lift_s: float = 2.5
    lift_speed_mps: float = 0.03
    lift_height_m: float = 0.12
    pdc_ramp_counts_per_s: float = 400.0
    pdc_plateau_counts: float = 150.0
    slip_pdc_counts_per_s: float = -300.0
    slips: tuple[SlipEpisode, ...] = ()
    drop_s: float | None = None
    noise_counts: float = 1.0
    fingers: tuple[str, ...] = FINGERS
    truth: bool = True
    seed: int = 0
    # slip detector settings of the scripted controller (as in a rig profile)
    window_s: float = 0.1
    threshold: float = 0.5
    min_samples: int = 3
    tare_samples: int = 50


@dataclass
class Tick:
    stamp_ns: int
    biotac: list[BioTacFrame]
    fsr: list[tuple[FsrFrame, FsrForces]]
    joints: JointState
    hand: HandCommand
    arm_cmd: ArmCommand
    arm: ArmState
    truth: SimTruth | None
    phase: str = "pregrasp"
    events: list[tuple[int, str, str | None, dict[str, Any]]] = field(default_factory=list)
    state: dict[str, Any] = field(default_factory=dict)


def pdc_counts(sc: Scenario, finger: str, t_s: np.ndarray) -> np.ndarray:
    """The noiseless PDC of ``finger`` at times ``t_s`` (float counts)."""
    x = np.zeros_like(t_s, dtype=np.float64)
    dt = np.clip(t_s - sc.contact_s, 0.0, None)
    x += np.minimum(dt * sc.pdc_ramp_counts_per_s, sc.pdc_plateau_counts)
    for ep in sc.slips:
        if finger in ep.fingers:
            d = np.clip(t_s, ep.start_s, ep.end_s) - ep.start_s
            x += d * sc.slip_pdc_counts_per_s
    if sc.drop_s is not None:
        x[t_s >= sc.drop_s] = 0.0
    return IDLE_PDC + np.maximum(x, 0.0)


def _sliding(sc: Scenario, t: float, finger: str | None = None) -> float:
    for ep in sc.slips:
        if ep.start_s <= t < ep.end_s and (finger is None or finger in ep.fingers):
            return ep.speed_mps
    return 0.0


def slid_m(sc: Scenario, t: float) -> float:
    """How far the object has slid down in the hand by time t."""
    d = 0.0
    for ep in sc.slips:
        d += max(0.0, min(t, ep.end_s) - ep.start_s) * ep.speed_mps
    return d


def ticks(sc: Scenario) -> Iterator[Tick]:
    """The trial, tick by tick: sensor frames since the previous tick, commands, truth."""
    rng = np.random.default_rng(sc.seed)
    n_ticks = int(round(sc.duration_s * sc.tick_hz))
    tick_ns = int(round(_NS / sc.tick_hz))
    bt_ns = int(round(_NS / sc.biotac_hz))
    fsr_ns = int(round(_NS / sc.fsr_hz))
    pac_per = max(1, int(round(sc.pac_hz / sc.biotac_hz)))
    el_base = {f: rng.integers(2800, 3700, N_ELECTRODES).astype(np.float64) for f in sc.fingers}
    el_gain = {f: rng.uniform(0.0, 1.5, N_ELECTRODES) for f in sc.fingers}
    joints = [joint_name(f, i) for f in FINGERS for i in (1, 2, 3, 4)] + ["rh_THJ5"]
    next_bt = 0
    next_fsr = 0
    hold_s = sc.lift_s + sc.lift_height_m / sc.lift_speed_mps
    for k in range(n_ticks):
        stamp = k * tick_ns
        t = stamp / _NS
        # BioTac frames with stamps in (previous tick, this tick]
        frames: list[BioTacFrame] = []
        bt_stamps = []
        while next_bt <= stamp:
            bt_stamps.append(next_bt)
            next_bt += bt_ns
        if bt_stamps:
            ts = np.asarray(bt_stamps, dtype=np.int64)
            for f in sc.fingers:
                pdc = pdc_counts(sc, f, ts / _NS)
                noise = rng.normal(0.0, sc.noise_counts, (len(ts), 2 + N_ELECTRODES))
                pdc_i = np.rint(pdc + noise[:, 0]).astype(np.int32)
                rise = (pdc - IDLE_PDC)[:, None]
                el = np.rint(el_base[f] - el_gain[f] * rise + noise[:, 2:]).astype(np.int32)
                for i, s in enumerate(bt_stamps):
                    amp = 3.0 + (40.0 if _sliding(sc, s / _NS, f) > 0 else 0.0)
                    pac = np.rint(IDLE_PAC + rng.normal(0.0, amp, pac_per)).astype(np.int32)
                    frames.append(
                        BioTacFrame(
                            finger=f,
                            stamp_ns=s,
                            pdc=int(pdc_i[i]),
                            tdc=2500,
                            tac=2000 + int(noise[i, 1]),
                            electrodes=el[i],
                            pac=pac,
                            pac_start_ns=s - bt_ns + int(round(_NS / sc.pac_hz)),
                            pac_rate_hz=sc.pac_hz,
                        )
                    )
        frames.sort(key=lambda fr: fr.stamp_ns)
        fsr: list[tuple[FsrFrame, FsrForces]] = []
        while next_fsr <= stamp:
            tf = next_fsr / _NS
            force = 0.0 if t < sc.contact_s else min(2.0, (tf - sc.contact_s) * 4.0)
            if sc.drop_s is not None and tf >= sc.drop_s:
                force = 0.0
            counts = {f: int(100 + 200 * force) for f in sc.fingers}
            fsr.append(
                (FsrFrame(next_fsr, counts), FsrForces(next_fsr, {f: force for f in sc.fingers}))
            )
            next_fsr += fsr_ns
        lifting = t >= sc.lift_s
        arm_h = min(max(0.0, (t - sc.lift_s) * sc.lift_speed_mps), sc.lift_height_m)
        arm = ArmState(stamp, arm_h, sc.lift_speed_mps if lifting and t < hold_s else 0.0)
        arm_cmd = ArmCommand(
            stamp,
            ArmMode.MOVE if lifting and t < hold_s else ArmMode.HOLD,
            sc.lift_height_m if lifting else 0.0,
            sc.lift_speed_mps,
        )
        pos = {j: 0.3 + 0.001 * k for j in joints}
        truth = None
        if sc.truth:
            dropped = sc.drop_s is not None and t >= sc.drop_s
            slide = slid_m(sc, t)
            obj_h = 0.0 if dropped else max(0.0, arm_h - slide)
            touching = sc.contact_s <= t and not dropped
            truth = SimTruth(
                stamp_ns=stamp,
                normal_force_n={f: 1.5 if touching else 0.0 for f in sc.fingers},
                tangential_force_n={f: 0.5 if touching else 0.0 for f in sc.fingers},
                slip_speed_mps={f: _sliding(sc, t, f) for f in sc.fingers},
                fsr_force_n={f: 2.0 if touching else 0.0 for f in sc.fingers},
                object_pos_m=(0.3, 0.0, 0.1 + obj_h),
                object_quat=(1.0, 0.0, 0.0, 0.0),
                object_height_m=obj_h,
                object_in_contact=touching,
                object_held=touching and obj_h > 0.005,
            )
        yield Tick(
            stamp_ns=stamp,
            biotac=frames,
            fsr=fsr,
            joints=JointState(stamp, pos),
            hand=HandCommand(stamp, {j: v + 0.01 for j, v in pos.items()}),
            arm_cmd=arm_cmd,
            arm=arm,
            truth=truth,
        )


class ScriptedController:
    """Phases, tare, slip detection and events the way the grasp controller records them."""

    def __init__(self, sc: Scenario) -> None:
        from graspctl.profiles import TareParams

        self.sc = sc
        self.tare = TareParams(samples=sc.tare_samples)
        self.phase = "pregrasp"
        self.phase_start = 0
        self.tare_frames: dict[str, list[BioTacFrame]] = {f: [] for f in sc.fingers}
        self.baseline: Any = None
        self.detectors: dict[str, Any] = {}
        self.lift_start: int | None = None
        self.n_slips = {f: 0 for f in sc.fingers}

    def _enter(self, tick: Tick, phase: str) -> None:
        tick.events.append((tick.stamp_ns, "phase", None, {"previous": self.phase, "phase": phase}))
        self.phase = phase
        self.phase_start = tick.stamp_ns

    def step(self, tick: Tick) -> None:
        from graspctl.control.slip import SlipDetector
        from graspctl.control.tare import HandBaseline, channel_value, compute_baseline

        sc = self.sc
        t = tick.stamp_ns / _NS
        hold_s = sc.lift_s + sc.lift_height_m / sc.lift_speed_mps
        slipped: set[str] = set()
        if self.phase in ("lift", "hold"):
            assert self.baseline is not None and self.lift_start is not None
            for f, det in self.detectors.items():
                fr = [x for x in tick.biotac if x.finger == f and x.stamp_ns >= self.lift_start]
                if not fr:
                    continue
                ts, xs = channel_value(fr, self.baseline[f], "pdc", self.tare)
                for ev in det.push(ts, xs):
                    slipped.add(f)
                    self.n_slips[f] += 1
                    tick.events.append(
                        (
                            tick.stamp_ns,
                            "slip",
                            f,
                            {
                                "channel": ev.channel,
                                "window_start_ns": ev.window_start_ns,
                                "window_end_ns": ev.stamp_ns,
                                "slope_prev": ev.slope_prev,
                                "slope": ev.slope,
                                "delta": ev.delta,
                            },
                        )
                    )
        if self.phase == "pregrasp" and t >= sc.settle_s:
            self._enter(tick, "tare")
        elif self.phase == "tare":
            for frame in tick.biotac:
                if frame.stamp_ns >= self.phase_start:
                    self.tare_frames[frame.finger].append(frame)
            if all(len(v) >= sc.tare_samples for v in self.tare_frames.values()):
                self.baseline = HandBaseline(
                    {f: compute_baseline(v[: sc.tare_samples]) for f, v in self.tare_frames.items()}
                )
                self._enter(tick, "contact")
        elif self.phase == "contact" and t >= sc.contact_s + 0.3:
            self._enter(tick, "wrap")
        elif self.phase == "wrap" and t >= sc.lift_s:
            self._enter(tick, "lift")
            self.lift_start = tick.stamp_ns
            self.detectors = {
                f: SlipDetector(f, "pdc", sc.window_s, sc.threshold, sc.min_samples, tick.stamp_ns)
                for f in sc.fingers
            }
            tick.events.append((tick.stamp_ns, "slip_watch", None,
                                {"fingers": ",".join(sc.fingers), "channel": "pdc"}))  # fmt: skip
        elif self.phase == "lift" and t >= hold_s:
            self._enter(tick, "hold")
        tick.phase = self.phase
        tick.state = {
            "stamp_ns": tick.stamp_ns,
            "phase": self.phase,
            "outcome": None,
            "fingers": {
                f: {
                    "s": 0.0,
                    "fsr_force_n": tick.fsr[-1][1].force_n[f] if tick.fsr else 0.0,
                    "slope": (self.detectors[f].last_slope if f in self.detectors else None),
                    "slip": f in slipped,
                    "n_slips": self.n_slips[f],
                }
                for f in sc.fingers
            },
            "phase_started_ns": self.phase_start,
            "baseline": self.baseline.to_dict() if self.baseline is not None else None,
            "lift_started_ns": self.lift_start,
        }


def record(ticks_: Iterator[Tick] | Sequence[Tick], rec: Any, sc: Scenario) -> dict[str, Any]:
    """Feed a trial to a recorder (TrialRecorder or NullRecorder) like the trial loop does."""
    ctl = ScriptedController(sc)
    last: Tick | None = None
    for tk in ticks_:
        ctl.step(tk)
        if tk.biotac:
            rec.biotac(tk.biotac)
        for fr, fo in tk.fsr:
            rec.fsr(fr, fo)
        rec.joints(tk.joints)
        rec.hand_command(tk.hand)
        rec.arm_command(tk.arm_cmd)
        rec.arm(tk.arm)
        rec.controller_state(tk.stamp_ns, tk.state)
        for ev in tk.events:
            rec.event(*ev)
        if tk.truth is not None:
            rec.truth(tk.truth)
        last = tk
    dropped = sc.drop_s is not None
    outcome = "dropped" if dropped else "success"
    if last is not None:
        rec.event(last.stamp_ns, "outcome", None, {"outcome": outcome, "reason": "scripted"})
    return {"outcome": outcome, "n_slips": dict(ctl.n_slips)}


def metadata(sc: Scenario, label: str = "bottle") -> dict[str, Any]:
    """Metadata in the shape the trial loop writes (profile as a dict)."""
    return {
        "object": label,
        "seed": sc.seed,
        "software_version": "synthetic",
        "profile": {
            "name": "synthetic",
            "control": {
                "tick_hz": sc.tick_hz,
                "tare": {"samples": sc.tare_samples, "window_counts": 200.0},
                "slip": {
                    "window_s": sc.window_s,
                    "channel": "pdc",
                    "threshold": sc.threshold,
                    "min_samples": sc.min_samples,
                },
            },
        },
        "scenario": {
            "lift_s": sc.lift_s,
            "slips": [[e.start_s, e.end_s, e.speed_mps] for e in sc.slips],
            "drop_s": sc.drop_s,
        },
    }


def write_log(path: Path, sc: Scenario, **recorder_kw: Any) -> dict[str, Any]:
    """Write a whole synthetic trial to ``path`` with the real recorder; returns its summary."""
    from graspctl.recording.writer import TrialRecorder

    rec = TrialRecorder(Path(path), metadata(sc), **recorder_kw)
    rec.open()
    summary = record(ticks(sc), rec, sc)
    rec.close(summary["outcome"], summary)
    summary["message_counts"] = dict(rec.message_counts)
    return summary


def expected_slope_s_per_s(counts_per_s: float, window_counts: float = 200.0) -> float:
    """A PDC ramp of ``counts_per_s`` in the signed normalised signal S (per second)."""
    return counts_per_s / window_counts if not math.isnan(counts_per_s) else math.nan


def write_long_log(
    path: Path, duration_s: float, seed: int = 0, slip_every_s: float = 30.0
) -> dict[str, Any]:
    """A full-rate log of ``duration_s`` written second by second through the bulk recorder
    API (5 BioTac at 100 Hz with 20 PAC samples, FSR at 500 Hz, joints / commands / arm /
    controller state / truth at 100 Hz), with a slip of 0.4 s every ``slip_every_s`` seconds
    detected by the core's live SlipDetector and recorded as the controller would."""
    from graspctl.control.slip import SlipDetector
    from graspctl.control.tare import HandBaseline, channel_value, compute_baseline
    from graspctl.profiles import TareParams
    from graspctl.recording.writer import TrialRecorder

    sc = Scenario(duration_s=duration_s, seed=seed)
    rng = np.random.default_rng(seed)
    tare = TareParams()
    rec = TrialRecorder(Path(path), metadata(sc, "synthetic-hour"))
    rec.open()
    el_base = {f: rng.integers(2800, 3700, N_ELECTRODES) for f in FINGERS}
    joints = [joint_name(f, i) for f in FINGERS for i in (1, 2, 3, 4)] + ["rh_THJ5"]
    lift_ns, hold_ns = int(2.0 * _NS), int(6.0 * _NS)
    phases = [(int(0.5 * _NS), "tare"), (int(1.0 * _NS), "contact"), (int(1.5 * _NS), "wrap"),
              (lift_ns, "lift"), (hold_ns, "hold")]  # fmt: skip
    baseline: HandBaseline | None = None
    detectors: dict[str, SlipDetector] = {}
    phase = "pregrasp"
    n_events = 0

    def pdc_of(t_s: np.ndarray) -> np.ndarray:
        x = np.minimum(np.clip(t_s - 1.2, 0, None) * 400.0, 150.0)
        ph = np.mod(t_s, slip_every_s)
        down = np.clip(ph - 10.0, 0, 0.4)
        up = np.clip(ph - 10.4, 0, 0.4)
        slipping = t_s > 10.0
        return IDLE_PDC + x + np.where(slipping, -300.0 * down + 300.0 * up, 0.0)

    for sec in range(int(math.ceil(duration_s))):
        t_bt = sec * _NS + np.arange(0, _NS, 10_000_000, dtype=np.int64)
        ts = t_bt / _NS
        pdc = pdc_of(ts)
        frames_by: dict[str, list[BioTacFrame]] = {}
        for f in FINGERS:
            noise = rng.normal(0, 1.0, (len(t_bt), 1 + N_ELECTRODES))
            p_i = np.rint(pdc + noise[:, 0]).astype(np.int64)
            el = np.rint(el_base[f] - 0.8 * (pdc - IDLE_PDC)[:, None] + noise[:, 1:]).astype(
                np.int64
            )
            pac = np.rint(IDLE_PAC + rng.normal(0, 3.0, (len(t_bt), 20))).astype(np.int64)
            pac_start = t_bt - 9_500_000
            rec.biotac_arrays(f, t_bt, p_i, np.full(len(t_bt), 2500), np.full(len(t_bt), 2000),
                              el, pac, pac_start, 2000.0)  # fmt: skip
            if baseline is None or (sec + 1) * _NS > lift_ns:
                frames_by[f] = [
                    BioTacFrame(
                        f,
                        int(t_bt[i]),
                        int(p_i[i]),
                        2500,
                        2000,
                        el[i],
                        pac[i],
                        int(pac_start[i]),
                        2000.0,
                    )  # fmt: skip
                    for i in range(len(t_bt))
                ]
        if baseline is None and sec == 0:
            # tare from the frames of [0.5 s, 1.0 s), as the controller does (50 frames)
            baseline = HandBaseline(
                {
                    f: compute_baseline([x for x in fr if x.stamp_ns >= phases[0][0]][:50])
                    for f, fr in frames_by.items()
                }  # fmt: skip
            )
        t_fsr = sec * _NS + np.arange(0, _NS, 2_000_000, dtype=np.int64)
        force = np.minimum(np.clip(t_fsr / _NS - 1.0, 0, None) * 4.0, 2.0)
        counts = np.rint(100 + 200 * force)[:, None].repeat(5, 1)
        rec.fsr_arrays(t_fsr, FINGERS, counts, force[:, None].repeat(5, 1))
        arm_h = np.clip((ts - 2.0) * 0.03, 0, 0.12)
        rec.arm_arrays(t_bt, arm_h, np.where((ts >= 2.0) & (ts < 6.0), 0.03, 0.0))
        for i, t in enumerate(t_bt.tolist()):
            pos = {j: 0.5 for j in joints}
            rec.joints(JointState(t, pos))
            rec.hand_command(HandCommand(t, pos))
            rec.arm_command(ArmCommand(t, ArmMode.HOLD, 0.12, 0.0))
            for pt, name in phases:
                if pt == t:
                    rec.event(t, "phase", None, {"previous": phase, "phase": name})
                    phase = name
                    if name == "lift":
                        detectors = {
                            f: SlipDetector(f, "pdc", 0.1, 0.5, 3, lift_ns) for f in FINGERS
                        }
                        rec.event(t, "slip_watch", None,
                                  {"fingers": ",".join(FINGERS), "channel": "pdc"})  # fmt: skip
            if detectors and phase in ("lift", "hold") and t > lift_ns:
                assert baseline is not None
                for f, det in detectors.items():
                    fr = frames_by[f][i]
                    tt, xx = channel_value(fr, baseline[f], "pdc", tare)
                    for ev in det.push(tt, xx):
                        n_events += 1
                        rec.event(t, "slip", f, {
                            "channel": "pdc", "window_start_ns": ev.window_start_ns,
                            "window_end_ns": ev.stamp_ns, "slope_prev": ev.slope_prev,
                            "slope": ev.slope, "delta": ev.delta,
                        })  # fmt: skip
            rec.controller_state(
                t,
                {
                    "stamp_ns": t,
                    "phase": phase,
                    "fingers": {f: {"s": 0.5, "fsr_force_n": 2.0} for f in FINGERS},
                    "baseline": baseline.to_dict() if baseline is not None else None,
                },
            )
            rec.truth(
                SimTruth(
                    t,
                    {f: 1.5 for f in FINGERS},
                    {f: 0.5 for f in FINGERS},
                    {f: 0.0 for f in FINGERS},
                    {f: 2.0 for f in FINGERS},
                    (0.3, 0.0, 0.1 + float(arm_h[i])),
                    (1.0, 0.0, 0.0, 0.0),
                    float(arm_h[i]),
                    True,
                    bool(arm_h[i] > 0.005),
                )  # fmt: skip
            )
    rec.close("success", {"slip_events": n_events})
    return {"slip_events": n_events, "message_counts": rec.message_counts}

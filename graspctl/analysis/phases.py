"""Phase summary of a trial: phase spans, contact times per finger, lift, hold, verdict, peaks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspctl.recording.reader import FsrSeries, LoggedEvent

NS = 1_000_000_000


@dataclass(frozen=True)
class PhaseSpan:
    phase: str
    start_ns: int
    end_ns: int | None  # None: still running when the log ends

    @property
    def duration_s(self) -> float | None:
        return None if self.end_ns is None else (self.end_ns - self.start_ns) / NS


@dataclass(frozen=True)
class PhaseSummary:
    phases: tuple[PhaseSpan, ...]
    fsr_contact_ns: dict[str, int]
    tip_contact_ns: dict[str, int]
    limits: dict[str, list[str]]  # finger -> ['contact_limit', 'wrap_limit', ...]
    lift_start_ns: int | None
    hold_start_ns: int | None
    hold_end_ns: int | None
    lift_height_m: float | None
    verdict: str | None
    reason: str | None
    peak_fsr_n: dict[str, float]
    peak_pdc_above_baseline: dict[str, float]
    peak_truth_normal_n: dict[str, float] = field(default_factory=dict)
    n_slip_events: dict[str, int] = field(default_factory=dict)
    n_tightens: dict[str, int] = field(default_factory=dict)

    def phase(self, name: str) -> PhaseSpan | None:
        return next((p for p in self.phases if p.phase == name), None)

    @property
    def hold_s(self) -> float | None:
        if self.hold_start_ns is None or self.hold_end_ns is None:
            return None
        return (self.hold_end_ns - self.hold_start_ns) / NS

    def to_dict(self) -> dict[str, Any]:
        return {
            "phases": [
                {
                    "phase": p.phase,
                    "start_ns": p.start_ns,
                    "end_ns": p.end_ns,
                    "duration_s": p.duration_s,
                }  # fmt: skip
                for p in self.phases
            ],
            "fsr_contact_ns": self.fsr_contact_ns,
            "tip_contact_ns": self.tip_contact_ns,
            "limits": self.limits,
            "lift_start_ns": self.lift_start_ns,
            "hold_start_ns": self.hold_start_ns,
            "hold_end_ns": self.hold_end_ns,
            "hold_s": self.hold_s,
            "lift_height_m": self.lift_height_m,
            "verdict": self.verdict,
            "reason": self.reason,
            "peak_fsr_n": self.peak_fsr_n,
            "peak_pdc_above_baseline": self.peak_pdc_above_baseline,
            "peak_truth_normal_n": self.peak_truth_normal_n,
            "n_slip_events": self.n_slip_events,
            "n_tightens": self.n_tightens,
        }


def summarise(
    events: list[LoggedEvent],
    *,
    first_ns: int,
    last_ns: int,
    outcome: dict[str, Any] | None,
    fsr: FsrSeries | None,
    arm_t: np.ndarray | None,
    arm_h: np.ndarray | None,
    pdc_peaks: dict[str, float],
    truth_peaks: dict[str, float] | None = None,
) -> PhaseSummary:
    phase_ev = [e for e in events if e.kind == "phase"]
    spans: list[PhaseSpan] = []
    if phase_ev:
        first_phase = str(phase_ev[0].detail.get("previous", "pregrasp"))
        starts = [(first_phase, first_ns)] + [
            (str(e.detail.get("phase")), e.stamp_ns) for e in phase_ev
        ]
    else:
        starts = []
    for i, (ph, t0) in enumerate(starts):
        end = starts[i + 1][1] if i + 1 < len(starts) else None
        if ph == "done":
            end = t0
        spans.append(PhaseSpan(ph, t0, end))
    fsr_c: dict[str, int] = {}
    tip_c: dict[str, int] = {}
    limits: dict[str, list[str]] = {}
    n_slip: dict[str, int] = {}
    n_tight: dict[str, int] = {}
    verdict = reason = None
    for e in events:
        f = e.finger
        if e.kind == "fsr_contact" and f is not None:
            fsr_c.setdefault(f, e.stamp_ns)
        elif e.kind == "tip_contact" and f is not None:
            tip_c.setdefault(f, e.stamp_ns)
        elif e.kind in ("contact_limit", "wrap_limit", "force_ceiling") and f is not None:
            limits.setdefault(f, []).append(e.kind)
        elif e.kind == "slip" and f is not None:
            n_slip[f] = n_slip.get(f, 0) + 1
        elif e.kind == "tighten" and f is not None:
            n_tight[f] = n_tight.get(f, 0) + 1
        elif e.kind == "outcome":
            verdict = str(e.detail.get("outcome"))
            reason = e.detail.get("reason")
    if outcome is not None and outcome.get("outcome"):
        verdict = str(outcome["outcome"])  # the trial loop's verdict (physics on the simulator)
    lift = next((s for s in spans if s.phase == "lift"), None)
    hold = next((s for s in spans if s.phase == "hold"), None)
    height = None
    if arm_h is not None and arm_h.size:
        height = float(np.nanmax(arm_h) - arm_h[0])
    peaks: dict[str, float] = {}
    if fsr is not None and fsr.force_n.size:
        for j, f in enumerate(fsr.fingers):
            col = fsr.force_n[:, j]
            if np.isfinite(col).any():
                peaks[f] = float(np.nanmax(col))
    return PhaseSummary(
        phases=tuple(spans),
        fsr_contact_ns=fsr_c,
        tip_contact_ns=tip_c,
        limits=limits,
        lift_start_ns=lift.start_ns if lift else None,
        hold_start_ns=hold.start_ns if hold else None,
        hold_end_ns=(hold.end_ns if hold.end_ns is not None else last_ns) if hold else None,
        lift_height_m=height,
        verdict=verdict,
        reason=None if reason is None else str(reason),
        peak_fsr_n=peaks,
        peak_pdc_above_baseline=pdc_peaks,
        peak_truth_normal_n=truth_peaks or {},
        n_slip_events=n_slip,
        n_tightens=n_tight,
    )

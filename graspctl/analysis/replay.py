"""Replay a log's BioTac frames through the control core's slip detection.

When the lift begins the grasp controller (graspctl.control.grasp) creates one SlipDetector per
finger in contact, records which in a 'slip_watch' event at the lift start, and from then to the
end of the hold feeds each every frame stamped at or after the lift start, through
``channel_value`` with the tare baseline. The replay selects the same frames from the log and
runs the core's vectorised detector maths (``window_slopes`` + ``slip_events``, equal to the live
detector by property test) over them: an hour of frames in seconds. If the controller and the
log agree, the replayed slip events equal the recorded ones exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspctl.analysis.params import LogParams
from graspctl.analysis.slopes import channel_signal
from graspctl.control.slip import SlipEvent, slip_events, window_slopes
from graspctl.control.tare import HandBaseline
from graspctl.recording.reader import GraspctlLog, LoggedEvent


@dataclass(frozen=True)
class ReplayResult:
    ran: bool
    reason: str = ""
    fingers: tuple[str, ...] = ()
    origin_ns: int | None = None
    replayed: tuple[SlipEvent, ...] = ()
    recorded: tuple[LoggedEvent, ...] = ()
    matched: int = 0
    missing: tuple[tuple[str, int], ...] = ()  # recorded, not replayed: (finger, window start)
    extra: tuple[tuple[str, int], ...] = ()  # replayed, not recorded
    max_delta_error: float = 0.0
    notes: list[str] = field(default_factory=list)

    @property
    def agrees(self) -> bool:
        return self.ran and not self.missing and not self.extra

    def to_dict(self) -> dict[str, Any]:
        return {
            "ran": self.ran,
            "reason": self.reason,
            "agrees": self.agrees,
            "fingers": list(self.fingers),
            "origin_ns": self.origin_ns,
            "replayed": len(self.replayed),
            "recorded": len(self.recorded),
            "matched": self.matched,
            "missing": [list(x) for x in self.missing],
            "extra": [list(x) for x in self.extra],
            "max_delta_error": self.max_delta_error,
        }


def replay_slip(log: GraspctlLog, p: LogParams) -> ReplayResult:
    """Redo the controller's slip detection over the log; compare with the recorded events."""
    events = log.events()
    recorded = tuple(e for e in events if e.kind == "slip")
    lift = [e for e in events if e.kind == "phase" and e.detail.get("phase") == "lift"]
    if not lift:
        return ReplayResult(False, "the log has no lift phase", recorded=recorded)
    origin = lift[0].stamp_ns
    bd = log.baseline()
    if bd is None:
        return ReplayResult(False, "the log has no tare baseline", recorded=recorded)
    baseline = HandBaseline.from_dict(bd)
    watch = next((e for e in events if e.kind == "slip_watch" and e.stamp_ns == origin), None)
    if watch is None:
        return ReplayResult(
            False, "the log has no slip_watch event at the lift start", recorded=recorded
        )
    return _replay_watched(log, p, events, recorded, baseline, origin, watch)


def _replay_watched(
    log: GraspctlLog,
    p: LogParams,
    events: list[LoggedEvent],
    recorded: tuple[LoggedEvent, ...],
    baseline: HandBaseline,
    origin: int,
    watch: LoggedEvent,
) -> ReplayResult:
    """Replay from the controller's 'slip_watch' event: it names the watched fingers, and every
    frame stamped from the lift start to the end of the hold (the 'done' or 'outcome' event) was
    fed. No per-tick controller state is needed, so an hour of log replays in seconds."""
    sp = p.slip
    fingers = tuple(f for f in str(watch.detail.get("fingers", "")).split(",") if f)
    ends = [e.stamp_ns for e in events if e.stamp_ns >= origin and (
        e.kind == "outcome" or (e.kind == "phase" and e.detail.get("phase") == "done"))]  # fmt: skip
    end = min(ends) if ends else None
    replayed: list[SlipEvent] = []
    for f in fingers:
        if f not in log.biotac_fingers() or f not in baseline:
            continue
        t, x = channel_signal(log.biotac(f), baseline[f], sp.channel, p.tare, sp.clip_signal)
        use = t >= origin
        if end is not None:
            use &= t <= end
        replayed.extend(_detect(t[use], x[use], f, sp, origin))
    return _compare(recorded, replayed, fingers, origin)


def _detect(t: np.ndarray, x: np.ndarray, f: str, sp: Any, origin: int) -> list[SlipEvent]:
    """The core's offline detector maths (window_slopes + slip_events), which property tests hold
    equal to the live SlipDetector on the same samples; a window the live detector never closed
    (no later sample came) yields no event."""
    if t.size == 0:
        return []
    w = window_slopes(t, x, sp.window_s, sp.min_samples, origin)
    evs = slip_events(
        w, sp.threshold, f, sp.channel, sp.window_s, sp.direction,
        sp.confirm_windows, sp.confirm_slope,
    )  # fmt: skip
    last = int(t[-1])
    return [e for e in evs if e.stamp_ns <= last]


def _compare(
    recorded: tuple[LoggedEvent, ...],
    replayed: list[SlipEvent],
    fingers: tuple[str, ...],
    origin: int,
) -> ReplayResult:
    rec_keys = {(e.finger, int(e.detail.get("window_start_ns", -1))): e for e in recorded}
    rep_keys = {(e.finger, e.window_start_ns): e for e in replayed}
    matched = [k for k in rep_keys if k in rec_keys]
    err = 0.0
    for k in matched:
        d = rec_keys[k].detail.get("delta")
        if d is not None:
            err = max(err, abs(float(d) - rep_keys[k].delta))
    return ReplayResult(
        ran=True,
        fingers=fingers,
        origin_ns=origin,
        replayed=tuple(replayed),
        recorded=recorded,
        matched=len(matched),
        missing=tuple(sorted((str(f), t) for f, t in rec_keys if (f, t) not in rep_keys)),
        extra=tuple(sorted((f, t) for f, t in rep_keys if (f, t) not in rec_keys)),
        max_delta_error=err,
    )

"""Replay a log's BioTac frames through the control core's live slip detector.

The grasp controller (graspctl.control.grasp) creates one :class:`SlipDetector` per finger in
contact when the lift begins (origin = the lift start stamp, which its 'phase' event records),
and at every tick that starts in lift or hold feeds it that tick's frames stamped at or after
the lift start, through :func:`channel_value` with the tare baseline. The replay rebuilds the
ticks from the log (one /controller/state message per tick; a tick's frames are those stamped
after the previous tick and up to its own stamp), and does the same. If the controller and
the log agree, the replayed slip events equal the recorded ones exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspctl.analysis.params import LogParams
from graspctl.control.slip import SlipDetector, SlipEvent
from graspctl.control.tare import HandBaseline, channel_value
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


def _in_contact(state: dict[str, Any], finger: str, p: LogParams) -> bool:
    fs = (state.get("fingers") or {}).get(finger) or {}
    s = fs.get("s") or 0.0
    force = fs.get("fsr_force_n") or 0.0
    return bool(s >= p.wrap.tau_termination or force >= p.contact.fsr_contact_force_n)


def replay_slip(log: GraspctlLog, p: LogParams) -> ReplayResult:
    """Run the core's SlipDetector over the log as the controller did; compare the events."""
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
    states = log.controller_states()
    if not states:
        return ReplayResult(False, "the log has no controller states", recorded=recorded)
    tick_t = np.array([t for t, _ in states], dtype=np.int64)
    phases = [st.get("phase") for _t, st in states]
    lift_state = next((st for t, st in states if t == origin), None)
    sp = p.slip
    if lift_state is not None:
        fingers = tuple(f for f in baseline if _in_contact(lift_state, f, p))
    else:  # no state at the lift tick: every finger with a baseline
        fingers = tuple(baseline)
    # ticks that *start* in lift or hold (the previous tick's state is lift/hold), and the lift
    # tick itself: the controller enters the lift and feeds that tick's frames stamped at the lift
    # start in the same step.
    feeding = tick_t == origin
    for i in range(1, len(states)):
        feeding[i] |= phases[i - 1] in ("lift", "hold")
    replayed: list[SlipEvent] = []
    for f in fingers:
        if f not in log.biotac_fingers():
            continue
        s = log.biotac(f)
        det = SlipDetector(f, sp.channel, sp.window_s, sp.threshold, sp.min_samples, origin)
        # tick index of each frame: first tick stamp >= frame stamp
        tick_of = np.searchsorted(tick_t, s.stamp_ns, side="left")
        use = (tick_of < len(states)) & (s.stamp_ns >= origin)
        use &= feeding[np.minimum(tick_of, len(states) - 1)]
        idx = np.flatnonzero(use)
        if idx.size == 0:
            continue
        # One push of every fed frame in time order gives the same events as one push per
        # tick: a window closes on the first later sample either way (SlipDetector's rule).
        frames = [
            fr for i, fr in enumerate(s.frames(int(idx[0]), int(idx[-1]) + 1)) if use[idx[0] + i]
        ]
        t, x = channel_value(frames, baseline[f], sp.channel, p.tare, sp.clip_signal)
        replayed.extend(det.push(t, x))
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

"""Replay a log's BioTac frames through the control core's slip detection.

At every lift start (the first, and each retry's) the grasp controller (graspctl.control.grasp)
creates one slip detector per finger in contact, records which in a 'slip_watch' event at that
instant, and from then to the end of that attempt's hold (the next phase that is neither lift
nor hold: 'release' before a retry, or 'done') feeds each every frame stamped in between. The
replay selects the same frames from the log, attempt by attempt, and runs the profile's method
over them:

- ``slope`` (the paper's): the core's vectorised maths (``window_slopes`` + ``slip_events``,
  equal to the live ``SlipDetector`` by property test): an hour of frames in seconds;
- the cue methods (graspctl.control.slip_cues): the logged frames through
  :class:`~graspctl.control.slip_cues.FingerSlip`, the very object the controller feeds.

If the controller and the log agree, the replayed slip events equal the recorded ones exactly;
with other parameters (:func:`replay_events`) the replay is what that detector would have
reported on the same frames. It cannot show what an alarm would have changed: live, each alarm
tightens the finger, and the frames after it are those of the tightened grip.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspctl.analysis.params import LogParams
from graspctl.analysis.slopes import channel_signal
from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip import SlipEvent, slip_events, window_slopes
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.slip_drift import profile_hand_drift
from graspctl.control.slip_onset import OnsetDetector
from graspctl.control.slip_ringing import (
    RingingDetector,
    first_per_window,
    frame_ringing,
    pac_ringing,
)
from graspctl.control.slip_sustain import SustainDetector
from graspctl.control.tare import HandBaseline, TareBaseline, channel_sample
from graspctl.frames import BioTacFrame
from graspctl.recording.reader import BioTacSeries, GraspctlLog, LoggedEvent


@dataclass(frozen=True)
class Watch:
    """One attempt's slip watch: from its lift start to the end of its hold."""

    origin_ns: int
    end_ns: int | None
    """Stamp of the phase change that ended the hold (frames up to it were fed); None: the log
    ends first."""
    fingers: tuple[str, ...]
    hold_ns: int | None = None
    """Stamp of the hold's start (the load cue watches from it); None: no hold."""
    tightens_ns: tuple[int, ...] = ()
    """Stamps of the tightens within the watch (the load cue re-takes its reference)."""


def watches(events: Sequence[LoggedEvent]) -> tuple[list[Watch], str]:
    """Every lift's watch, in order, and why the list is short (empty: none missing)."""
    evs = sorted(events, key=lambda e: e.stamp_ns)
    lifts = [e for e in evs if e.kind == "phase" and e.detail.get("phase") == "lift"]
    if not lifts:
        return [], "the log has no lift phase"
    out: list[Watch] = []
    for lift in lifts:
        origin = lift.stamp_ns
        w = next((e for e in evs if e.kind == "slip_watch" and e.stamp_ns == origin), None)
        if w is None:
            return out, "the log has no slip_watch event at the lift start"
        fingers = tuple(f for f in str(w.detail.get("fingers", "")).split(",") if f)
        end = next(
            (
                e.stamp_ns
                for e in evs
                if e.stamp_ns >= origin
                and e is not lift
                and (
                    e.kind == "outcome"
                    or (e.kind == "phase" and e.detail.get("phase") not in ("lift", "hold"))
                )
            ),
            None,
        )
        inside = [e for e in evs if e.stamp_ns >= origin and (end is None or e.stamp_ns <= end)]
        hold = next(
            (e.stamp_ns for e in inside if e.kind == "phase" and e.detail.get("phase") == "hold"),
            None,
        )
        tightens = tuple(e.stamp_ns for e in inside if e.kind == "tighten")
        out.append(Watch(origin, end, fingers, hold, tightens))
    return out, ""


@dataclass(frozen=True)
class ReplayResult:
    ran: bool
    reason: str = ""
    fingers: tuple[str, ...] = ()
    origin_ns: int | None = None
    """The first lift start (each attempt has its own: ``attempts``)."""
    replayed: tuple[SlipEvent, ...] = ()
    recorded: tuple[LoggedEvent, ...] = ()
    matched: int = 0
    missing: tuple[tuple[str, int], ...] = ()  # recorded, not replayed: (finger, window start)
    extra: tuple[tuple[str, int], ...] = ()  # replayed, not recorded
    max_delta_error: float = 0.0
    attempts: int = 0
    """Lifts replayed (a retry lifts again, with new detectors)."""
    method: str = "slope"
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
            "attempts": self.attempts,
            "method": self.method,
            "replayed": len(self.replayed),
            "recorded": len(self.recorded),
            "matched": self.matched,
            "missing": [list(x) for x in self.missing],
            "extra": [list(x) for x in self.extra],
            "max_delta_error": self.max_delta_error,
        }


class LoggedTrial:
    """What a replay needs from a log, read once: events, tare baseline, the watched fingers'
    BioTac series. :meth:`detect` then runs any slip parameters over it (a benchmark runs many
    variants without re-reading the log)."""

    def __init__(
        self,
        events: list[LoggedEvent],
        baseline: HandBaseline,
        series: dict[str, BioTacSeries],
        watch: list[Watch],
    ) -> None:
        self.events = events
        self.baseline = baseline
        self.series = series
        self.watches = watch

    @classmethod
    def from_log(cls, log: GraspctlLog) -> tuple[LoggedTrial | None, str]:
        events = log.events()
        ws, why = watches(events)
        if not ws:
            return None, why
        bd = log.baseline()
        if bd is None:
            return None, "the log has no tare baseline"
        baseline = HandBaseline.from_dict(bd)
        have = set(log.biotac_fingers())
        fingers = {f for w in ws for f in w.fingers if f in have and f in baseline}
        series = {f: log.biotac(f) for f in sorted(fingers)}
        return cls(events, baseline, series, ws), why

    def detect(self, sp: SlipParams, tare: TareParams) -> list[SlipEvent]:
        """The slip events the controller's detectors report with ``sp`` on these frames."""
        out: list[SlipEvent] = []
        for w in self.watches:
            moved: dict[str, list[SlipEvent]] = {}
            for ev in _drift_watch(self.series, self.baseline, w, sp, tare):
                moved.setdefault(ev.finger, []).append(ev)
            for f in w.fingers:
                s = self.series.get(f)
                if s is None:
                    continue
                own = _detect_watch(s, self.baseline, w, sp, tare)
                # one alarm a finger a window, the finger's own detector's first (as live)
                out.extend(first_per_window(own, moved[f]) if f in moved else own)
        return out


def _detect_watch(
    s: BioTacSeries, baseline: HandBaseline, w: Watch, sp: SlipParams, tare: TareParams
) -> list[SlipEvent]:
    f = s.finger
    use = s.stamp_ns >= w.origin_ns
    if w.end_ns is not None:
        use &= s.stamp_ns <= w.end_ns
    if sp.method == "slope":
        t, x = channel_signal(s, baseline[f], sp.channel, tare, sp.clip_signal)
        keep = t >= w.origin_ns
        if w.end_ns is not None:
            keep &= t <= w.end_ns
        own = _detect(t[keep], x[keep], f, sp, w.origin_ns)
        # The PAC cues (ringing, sustained ringing) and the onset cue beside the slope rule, as
        # FingerSlip runs them (every frame, in order, those the slope rule drops too: live,
        # the controller feeds it every frame), one event per window.
        rung, long = _pac_cues(s, np.flatnonzero(use), sp, w.origin_ns)
        onset = (
            _onset(s, np.flatnonzero(use), sp, tare, baseline[f], w) if sp.onset_dose > 0 else []
        )
        return first_per_window(own, rung, onset, long) if rung or onset or long else own
    idx = np.flatnonzero(use)
    if idx.size == 0:
        return []
    # The very object the controller runs, fed the logged frames (exactly its inputs).
    det = FingerSlip(f, sp, tare, baseline[f], w.origin_ns)
    return det.push_frames(s.frames(int(idx[0]), int(idx[-1]) + 1))


def _drift_watch(
    series: Mapping[str, BioTacSeries],
    baseline: HandBaseline,
    w: Watch,
    sp: SlipParams,
    tare: TareParams,
) -> list[SlipEvent]:
    """The hold's load cue over one watch, as the controller runs it
    (:mod:`graspctl.control.slip_drift`): the watched fingers' frames from the hold's start,
    tick by tick (frames of one stamp together, then the judgement), started at the logged
    hold start and restarted at each logged tighten, each taking effect from the first frame
    stamped after it."""
    if sp.drift_threshold <= 0 or w.hold_ns is None:
        return []
    fingers = [f for f in w.fingers if f in series and f in baseline]
    if not fingers:
        return []
    hd = profile_hand_drift(
        {f: baseline[f].electrodes_mean for f in fingers}, sp, w.origin_ns, tare.window_counts
    )
    hd.start(w.hold_ns)
    restarts = sorted({t for t in w.tightens_ns if t >= w.hold_ns})  # a shared one: one stamp
    frames: list[tuple[int, int, BioTacFrame]] = []
    for order, f in enumerate(fingers):
        s = series[f]
        use = s.stamp_ns > w.hold_ns
        if w.end_ns is not None:
            use &= s.stamp_ns <= w.end_ns
        idx = np.flatnonzero(use)
        if idx.size:
            frames.extend(
                (int(fr.stamp_ns), order, fr) for fr in s.frames(int(idx[0]), int(idx[-1]) + 1)
            )
    frames.sort(key=lambda x: (x[0], x[1]))
    out: list[SlipEvent] = []
    i = r = 0
    while i < len(frames):
        stamp = frames[i][0]
        while r < len(restarts) and restarts[r] < stamp:
            hd.regrip(restarts[r])
            r += 1
        while i < len(frames) and frames[i][0] == stamp:
            fr = frames[i][2]
            hd.push(fr.finger, stamp, fr.electrodes)
            i += 1
        out.extend(hd.judge())
    return out


def _pac_cues(
    s: BioTacSeries, idx: np.ndarray, sp: SlipParams, origin: int
) -> tuple[list[SlipEvent], list[SlipEvent]]:
    """The ringing cue's and the sustained-ringing cue's events on frames ``idx`` of a series
    (:func:`pac_ringing` per frame, the function the live frames go through); none for a cue
    the profile has off."""
    ring = (
        RingingDetector(
            s.finger, sp.window_s, sp.ringing_floor, sp.ringing_dose, origin, sp.ringing_immediate
        )
        if sp.ringing_dose > 0
        else None
    )
    sustain = (
        SustainDetector(
            s.finger,
            sp.window_s,
            sp.sustain_floor,
            sp.sustain_s,
            sp.sustain_fraction,
            sp.sustain_after_s,
            origin,
        )
        if sp.sustain_floor > 0
        else None
    )
    rung: list[SlipEvent] = []
    long: list[SlipEvent] = []
    if ring is None and sustain is None:
        return rung, long
    off, rate, pac = s.pac_offsets, s.pac_rate_hz, s.pac
    for i in idx.tolist():
        e, span = pac_ringing(pac[int(off[i]) : int(off[i + 1])], float(rate[i]))
        t = int(s.stamp_ns[i])
        if ring is not None:
            rung.extend(ring.push_one(t, e, span))
        if sustain is not None:
            long.extend(sustain.push_one(t, e))
    return rung, long


def _onset(
    s: BioTacSeries, idx: np.ndarray, sp: SlipParams, tare: TareParams, b: TareBaseline, w: Watch
) -> list[SlipEvent]:
    """The lift-onset cue's event on frames ``idx`` of a series, fed as FingerSlip feeds it
    (each frame's channel sample and PAC ringing) until it has judged its two windows."""
    det = OnsetDetector(
        s.finger, sp.window_s, sp.onset_threshold, sp.onset_confirm_slope, sp.onset_dose,
        sp.ringing_floor, sp.min_samples, w.origin_ns,
    )  # fmt: skip
    out: list[SlipEvent] = []
    if idx.size == 0:
        return out
    for fr in s.frames(int(idx[0]), int(idx[-1]) + 1):
        val = channel_sample(fr, b, sp.channel, tare, sp.clip_signal)
        out.extend(det.push_one(int(fr.stamp_ns), val, *frame_ringing(fr)))
        if det.done:
            break
    return out


def replay_events(log: GraspctlLog, sp: SlipParams, tare: TareParams) -> list[SlipEvent]:
    """What the controller's detectors with ``sp`` would have reported on this log's frames
    (every attempt); [] for a log without a lift or slip watch."""
    trial, _why = LoggedTrial.from_log(log)
    return [] if trial is None else trial.detect(sp, tare)


def replay_slip(log: GraspctlLog, p: LogParams) -> ReplayResult:
    """Redo the controller's slip detection over the log; compare with the recorded events."""
    events = log.events()
    recorded = tuple(e for e in events if e.kind == "slip")
    trial, why = LoggedTrial.from_log(log)
    if trial is None:
        return ReplayResult(False, why, recorded=recorded, method=p.slip.method)
    replayed = trial.detect(p.slip, p.tare)
    fingers = tuple(dict.fromkeys(f for w in trial.watches for f in w.fingers))
    r = _compare(recorded, replayed, fingers, trial.watches[0].origin_ns)
    notes = [why] if why else []
    return ReplayResult(
        r.ran, r.reason, r.fingers, r.origin_ns, r.replayed, r.recorded, r.matched, r.missing,
        r.extra, r.max_delta_error, attempts=len(trial.watches), method=p.slip.method,
        notes=notes,
    )  # fmt: skip


def _detect(t: np.ndarray, x: np.ndarray, f: str, sp: Any, origin: int) -> list[SlipEvent]:
    """The core's offline detector maths (window_slopes + slip_events), which property tests hold
    equal to the live SlipDetector on the same samples; a window the live detector never closed
    (no later sample came) yields no event."""
    if t.size == 0:
        return []
    w = window_slopes(t, x, sp.window_s, sp.min_samples, origin)
    evs = slip_events(
        w, sp.threshold, f, sp.channel, sp.window_s, sp.direction,
        sp.confirm_windows, sp.confirm_slope, sp.strong_factor,
        origin if sp.from_rest else None,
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

"""Scoring the slip detector against the simulator's ground truth.

True slip episodes come from the truth channels, two ways, merged:

- *object slide*: the object's position relative to the hand (object height minus arm height)
  changes by more than ``slide_m`` (default 2 mm) from where it was when the episode began;
  an episode starts when the relative position starts moving (speed above ``speed_floor_mps``)
  and ends when it stops, and counts only if its total slide reaches ``slide_m``;
- *contact slide*: a fingertip's integrated slip speed exceeds ``slide_m`` within one run of
  slip speed above the floor (per finger; episodes of all fingers are merged in time), counted
  only once that fingertip has touched (normal force above ``contact_floor_n``) for
  ``contact_settle_s``. A fingertip still closing lands on the surface with the speed of its
  sweep and skids while its force builds: 2-7 mm in the first 50-150 ms, on the bottle, the
  electronics box and the soft toy where one finger's wrap ended at the lift start. That is
  the finger arriving, not a grasp slipping, and no detector watching for a release could
  see it (the PDC rises).

The floor defaults to 2 mm/s: held simulated grasps creep at 0.15-1.5 mm/s (docs/sensors.md),
which any slip threshold must clear. Detections are the slip events (recorded by the trial,
or computed offline). A true episode is *detected* if a slip event falls within
[start - tolerance, end + tolerance]; an event matching no episode is a *false alarm*. The lead
time before a drop is the drop time (object no longer held, after having been held) minus the
first detection within the ``lead_window_s`` before it.

**The detector's remit.** The controller watches for slip only from each lift start to the end
of that attempt's hold (graspctl.control.grasp: one detector per finger in contact, made at the
lift start); a fingertip sliding over the object while the fingers close, or the object let go
in a retry's release, is no slip it was asked to see. Given the log's events,
:func:`remit_spans` gives those spans and :func:`score` (``remit=``) counts only the truth inside
them: episodes found on the truth clipped to the spans, false alarms per span, a *stable hold*
being a span that reached the hold phase with no true episode, and a drop only while the hand
was lifting or holding (not a deliberate release). The whole-trial counts stay in the score
(``episodes_all``, ``detected_all``), so both readings are reported.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from graspctl.recording.reader import ArmSeries, LoggedEvent, TruthSeries

NS = 1_000_000_000


@dataclass(frozen=True)
class Episode:
    start_ns: int
    end_ns: int
    slide_m: float
    source: str  # "object", "contact:<finger>", or merged "object+contact"

    def to_dict(self) -> dict[str, Any]:
        return {
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "slide_mm": self.slide_m * 1e3,
            "source": self.source,
        }


@dataclass(frozen=True)
class RemitSpan:
    """One attempt's [lift start, end of its hold) span, where the slip detector runs."""

    start_ns: int
    end_ns: int
    held: bool
    """The attempt reached the hold phase (a lift that failed its checks ends in 'release')."""
    false_alarms: int = 0
    episodes: int = 0

    @property
    def stable_hold(self) -> bool:
        """A hold without a true slip episode: every alarm in it is a false one."""
        return self.held and self.episodes == 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "start_ns": self.start_ns,
            "end_ns": self.end_ns,
            "held": self.held,
            "episodes": self.episodes,
            "false_alarms": self.false_alarms,
        }


def remit_spans(events: Sequence[LoggedEvent], end_ns: int) -> list[RemitSpan]:
    """The spans the controller watched for slip: from each 'lift' phase event to the next phase
    event that is neither lift nor hold (a retry's 'release', 'done'), the outcome, or
    ``end_ns`` (a log cut short)."""
    out: list[RemitSpan] = []
    start: int | None = None
    held = False
    for e in sorted(events, key=lambda e: e.stamp_ns):
        phase = e.detail.get("phase") if e.kind == "phase" else None
        if e.kind == "phase" and phase == "lift":
            if start is not None:  # a lift straight after a lift: close the first
                out.append(RemitSpan(start, e.stamp_ns, held))
            start, held = e.stamp_ns, False
        elif e.kind == "phase" and phase == "hold":
            held = held or start is not None
        elif start is not None and (e.kind == "outcome" or e.kind == "phase"):
            out.append(RemitSpan(start, e.stamp_ns, held))
            start = None
    if start is not None:
        out.append(RemitSpan(start, max(start, end_ns), held))
    return out


def _in_spans(t: np.ndarray, spans: Sequence[RemitSpan] | None) -> np.ndarray:
    if spans is None:
        return np.ones(t.shape, dtype=bool)
    m = np.zeros(t.shape, dtype=bool)
    for s in spans:
        m |= (t >= s.start_ns) & (t < s.end_ns)
    return m


@dataclass(frozen=True)
class Score:
    episodes: tuple[Episode, ...]
    detections: int
    detected: int
    false_alarms: int
    drop_ns: int | None
    lead_time_s: float | None
    first_detection_ns: tuple[int | None, ...] = ()  # per episode
    settings: dict[str, float] = field(default_factory=dict)
    remit: tuple[RemitSpan, ...] | None = None
    """The spans scored (None: the whole trial)."""
    episodes_all: int = 0
    """True episodes over the whole trial, in the remit or not (== len(episodes) without one)."""
    detected_all: int = 0
    alarms_on_minor_slips: int = 0
    """Of the false alarms, those within ``tolerance_s`` of a slip too short to be an episode
    (motion above the speed floor that slid less than ``slide_m``): alarms at real, small slips."""

    @property
    def recall(self) -> float | None:
        return self.detected / len(self.episodes) if self.episodes else None

    @property
    def stable_holds(self) -> int:
        return sum(1 for s in self.remit or () if s.stable_hold)

    @property
    def false_alarms_in_stable_holds(self) -> int:
        return sum(s.false_alarms for s in self.remit or () if s.stable_hold)

    def to_dict(self) -> dict[str, Any]:
        return {
            "episodes": [e.to_dict() for e in self.episodes],
            "n_episodes": len(self.episodes),
            "detections": self.detections,
            "detected": self.detected,
            "recall": self.recall,
            "false_alarms": self.false_alarms,
            "drop_ns": self.drop_ns,
            "lead_time_s": self.lead_time_s,
            "first_detection_ns": list(self.first_detection_ns),
            "settings": dict(self.settings),
            "remit": None if self.remit is None else [r.to_dict() for r in self.remit],
            "stable_holds": self.stable_holds,
            "false_alarms_in_stable_holds": self.false_alarms_in_stable_holds,
            "n_episodes_all": self.episodes_all,
            "detected_all": self.detected_all,
            "alarms_on_minor_slips": self.alarms_on_minor_slips,
        }


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[lo, hi) index runs where mask is True."""
    if mask.size == 0:
        return []
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def relative_position(truth: TruthSeries, arm: ArmSeries | None) -> np.ndarray:
    """Object height relative to the hand: object height minus arm height, at truth stamps."""
    h = np.asarray(truth.object_height_m, dtype=np.float64)
    if arm is None or len(arm.stamp_ns) == 0:
        return h.copy()
    rel: np.ndarray = h - np.interp(truth.object_stamp_ns, arm.stamp_ns, arm.height_m)
    return rel


def true_episodes(
    truth: TruthSeries,
    arm: ArmSeries | None,
    slide_m: float = 0.002,
    speed_floor_mps: float = 0.002,
    min_held_s: float = 0.0,
    spans: Sequence[RemitSpan] | None = None,
    contact_settle_s: float = 0.15,
    contact_floor_n: float = 0.05,
) -> list[Episode]:
    """True slip episodes (see the module docstring), merged where they overlap; with ``spans``
    only the motion inside them (an episode crossing a span's edge is cut there)."""
    eps: list[Episode] = []
    # object relative to the hand, while held or in contact
    t = truth.object_stamp_ns
    if t.shape[0] >= 2:
        rel = relative_position(truth, arm)
        dt = np.diff(t) / NS
        v = np.zeros_like(rel)
        with np.errstate(invalid="ignore", divide="ignore"):
            v[1:] = np.abs(np.diff(rel)) / np.where(dt > 0, dt, np.nan)
        v = np.nan_to_num(v)
        moving = (v > speed_floor_mps) & (truth.object_in_contact | truth.object_held)
        moving &= _in_spans(t, spans)
        for lo, hi in _runs(moving):
            a = max(lo - 1, 0)
            slide = float(np.max(np.abs(rel[a:hi] - rel[a])))
            if slide >= slide_m:
                eps.append(Episode(int(t[a]), int(t[hi - 1]), slide, "object"))
    # integrated fingertip slip speed
    tc = truth.stamp_ns
    if tc.shape[0] >= 2:
        dtc = np.r_[0.0, np.diff(tc) / NS]
        inside = _in_spans(tc, spans)
        for j, f in enumerate(truth.fingers):
            sp = np.nan_to_num(truth.slip_speed_mps[:, j])
            fn = np.nan_to_num(truth.normal_force_n[:, j])
            settled = _settled(tc, fn > contact_floor_n, contact_settle_s)
            for lo, hi in _runs((sp > speed_floor_mps) & inside & settled):
                dist = float(np.sum(sp[lo:hi] * dtc[lo:hi]))
                if dist >= slide_m:
                    eps.append(
                        Episode(int(tc[max(lo - 1, 0)]), int(tc[hi - 1]), dist, f"contact:{f}")
                    )
    return merge(eps)


def _settled(t: np.ndarray, touching: np.ndarray, settle_s: float) -> np.ndarray:
    """Where a contact has lasted ``settle_s`` (each run of ``touching`` from its start)."""
    out = np.zeros(t.shape, dtype=bool)
    settle = int(settle_s * NS)
    for lo, hi in _runs(touching):
        out[lo:hi] = t[lo:hi] - t[lo] >= settle
    return out


def merge(eps: Sequence[Episode]) -> list[Episode]:
    out: list[Episode] = []
    for e in sorted(eps, key=lambda e: e.start_ns):
        if out and e.start_ns <= out[-1].end_ns:
            last = out[-1]
            srcs = sorted(set(last.source.split("+")) | set(e.source.split("+")))
            out[-1] = Episode(
                last.start_ns,
                max(last.end_ns, e.end_ns),
                max(last.slide_m, e.slide_m),
                "+".join(srcs),
            )
        else:
            out.append(e)
    return out


def drop_time(truth: TruthSeries, min_held_s: float = 0.5, min_lost_s: float = 0.5) -> int | None:
    """First stamp the object is lost after having been held; None if never.

    Both states must last: contact flickers while the fingers close and the object can leave the
    table for a few milliseconds during the wrap, which is no grasp and no drop. Held means held
    for ``min_held_s``; lost means not held for ``min_lost_s`` (or until the log ends).
    """
    held = np.asarray(truth.object_held, dtype=bool)
    t = np.asarray(truth.object_stamp_ns, dtype=np.int64)
    runs_held = _runs(held)
    runs_lost = _runs(~held)
    held_since: int | None = None
    for lo, hi in runs_held:
        if (t[hi - 1] - t[lo]) / NS >= min_held_s:
            held_since = int(t[lo])
            break
    if held_since is None:
        return None
    for lo, hi in runs_lost:
        if t[lo] <= held_since:
            continue
        lasts = (t[hi - 1] - t[lo]) / NS >= min_lost_s or hi == len(held)
        if lasts:
            return int(t[lo])
    return None


def score(
    detections_ns: Sequence[int],
    truth: TruthSeries,
    arm: ArmSeries | None,
    *,
    slide_m: float = 0.002,
    speed_floor_mps: float = 0.002,
    tolerance_s: float = 0.2,
    lead_window_s: float = 5.0,
    remit: Sequence[RemitSpan] | None = None,
) -> Score:
    """Recall, false alarms and lead time of ``detections_ns`` (slip event stamps); with
    ``remit`` (:func:`remit_spans`) only the truth inside the detector's remit counts (module
    docstring), and each span gets its own episode and false-alarm counts."""
    eps_all = true_episodes(truth, arm, slide_m, speed_floor_mps)
    eps = (
        eps_all
        if remit is None
        else true_episodes(truth, arm, slide_m, speed_floor_mps, 0.0, remit)
    )
    det = np.sort(np.asarray(list(detections_ns), dtype=np.int64))
    tol = int(tolerance_s * NS)
    used, firsts = _match(det, eps, tol)
    # Every run of motion above the floor, however short: alarms there are at a real slip.
    moving = true_episodes(truth, arm, 0.0, speed_floor_mps, 0.0, remit)
    minor = ~used & _match(det, moving, tol)[0]
    detected = sum(1 for f in firsts if f is not None)
    detected_all = (
        detected if remit is None else sum(1 for f in _match(det, eps_all, tol)[1] if f is not None)
    )
    drop = drop_time(truth)
    if drop is not None and remit is not None and not _in_spans(np.array([drop]), remit)[0]:
        drop = None  # let go in a retry's release, not dropped while lifted or held
    lead = None
    if drop is not None:
        before = det[(det <= drop) & (det >= drop - int(lead_window_s * NS))]
        if before.size:
            lead = (drop - int(before[0])) / NS
    spans = None
    if remit is not None:
        spans = tuple(
            RemitSpan(
                r.start_ns, r.end_ns, r.held,
                false_alarms=int(np.count_nonzero(~used & (det >= r.start_ns) & (det < r.end_ns))),
                episodes=sum(1 for e in eps if r.start_ns <= e.end_ns and e.start_ns < r.end_ns),
            )
            for r in remit
        )  # fmt: skip
    return Score(
        episodes=tuple(eps),
        detections=int(det.shape[0]),
        detected=detected,
        false_alarms=int(np.count_nonzero(~used)),
        drop_ns=drop,
        lead_time_s=lead,
        first_detection_ns=tuple(firsts),
        settings={
            "slide_m": slide_m,
            "speed_floor_mps": speed_floor_mps,
            "tolerance_s": tolerance_s,
            "lead_window_s": lead_window_s,
        },
        remit=spans,
        episodes_all=len(eps_all),
        detected_all=detected_all,
        alarms_on_minor_slips=int(np.count_nonzero(minor)),
    )


def _match(
    det: np.ndarray, eps: Sequence[Episode], tol: int
) -> tuple[np.ndarray, list[int | None]]:
    """Which detections fall within some episode (+- tol), and each episode's first one."""
    used = np.zeros(det.shape[0], dtype=bool)
    firsts: list[int | None] = []
    for e in eps:
        m = (det >= e.start_ns - tol) & (det <= e.end_ns + tol)
        used |= m
        firsts.append(int(det[m][0]) if m.any() else None)
    return used, firsts

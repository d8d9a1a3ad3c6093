"""Slip detectors beyond the paper's slope change: what else a BioTac's signals say about slip.

The paper's rule (:mod:`graspctl.control.slip`, ``method: slope``) looks at one scalar channel.
A lift loads the fingers as much as a slip unloads them, and the scalar cannot tell which moved
it. The other cues a BioTac SP offers (docs/slip.md; SynTouch BioTac SP product manual, Fishel &
Loeb 2012 for the PAC vibration of sliding skin):

- ``load_compensated``: the paper's rule on the *relative* rate ``slope / max(level, load_floor)``
  (``d ln S / dt`` above the floor), so a finger pressing hard does not read a proportionally
  larger slope change than a light one for the same relative release;
- ``pattern_shift``: the electrode pattern moves. Window by window, the mean normalised
  deformation of the 24 electrodes (``(E_tare - E) / window_counts`` each) is compared with the
  previous window's; the norm of the change per second is the cue. A slide carries the contact
  over the electrodes (some fall, others rise); a steady grip leaves the pattern in place;
- ``vibration``: the mean PAC energy of the window's frames (counts^2 about the tare PAC mean):
  stick-slip vibration of the skin sliding over a surface;
- ``fusion``: the three cues above (slope change in ``direction`` on ``channel``, pattern shift,
  vibration), each against its own threshold; a window is slip when at least ``fusion_votes``
  of the cues that have data in it fire.

Windows are the paper's: non-overlapping, ``window_s`` long from the lift start, by timestamp
(docs/method.md sec. 7). A window is closed, and judged, when the first sample at or after its
end arrives, as in :class:`~graspctl.control.slip.SlipDetector`; the same code serves the
controller (one frame at a time) and the analysis of a log (a whole series at once), so the two
cannot disagree. ``confirm_windows`` > 0: the change counts only if each of the next that many
consecutive windows fires too (for ``load_compensated``, keeps moving faster than
``confirm_slope``, the slope rule's confirmation); the event belongs to the last.

Every event carries ``strength``: the deciding cue's value over its threshold (>= 1), which the
controller's compensation step scales with.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip import (
    Float64Array,
    Int64Array,
    SlipDetector,
    SlipEvent,
    _confirms,
    _is_slip,
    _out_of_order,
    window_ns,
    window_runs,
    window_slopes,
)
from graspctl.control.slip_onset import OnsetDetector
from graspctl.control.slip_ringing import (
    RingingDetector,
    first_per_window,
    frame_ringing,
    pac_ringing,
)
from graspctl.control.slip_sustain import SustainDetector
from graspctl.control.tare import (
    ELECTRODE_SIGN,
    TareBaseline,
    channel_sample,
    electrode_value,
    pac_energy,
    pdc_value,
)
from graspctl.frames import BioTacFrame

CUES = ("slope", "pattern", "vibration")
"""The cues fusion counts: slope change on ``channel``, electrode pattern shift, PAC energy."""


@dataclass(frozen=True, eq=False)
class WindowSummary:
    """What one closed window holds, reduced to what the cues need."""

    k: int
    start_ns: int
    n: int
    slope: float
    """Least-squares slope of the scalar channel (NaN with fewer than min_samples samples)."""
    level: float
    """Mean of the scalar channel (NaN without samples)."""
    pattern: Float64Array | None
    """Mean normalised electrode deformation (E,), None without electrode data."""
    vibration: float
    """Mean PAC energy of the window's frames that carried PAC samples (NaN: none did)."""


@dataclass
class _Open:
    k: int
    t: list[Int64Array] = field(default_factory=list)
    x: list[Float64Array] = field(default_factory=list)
    p: list[npt.NDArray[np.float64]] = field(default_factory=list)
    v: list[Float64Array] = field(default_factory=list)


def _summarise(win: _Open, min_samples: int, w: int, origin_ns: int) -> WindowSummary:
    t = np.concatenate(win.t)
    x = np.concatenate(win.x)
    ok = np.isfinite(x)
    slope, level = math.nan, math.nan
    if ok.any():
        sw = window_slopes(t[ok], x[ok], w / 1e9, min_samples, origin_ns)
        slope = float(sw.slope[0])
        level = float(np.mean(x[ok]))
    pattern = None
    p = np.concatenate(win.p) if win.p else np.zeros((0, 0))
    if p.ndim == 2 and p.shape[1] > 0:
        rows = np.all(np.isfinite(p), axis=1)
        if rows.any():
            pattern = p[rows].mean(axis=0)
    v = np.concatenate(win.v)
    vv = v[np.isfinite(v)]
    vib = float(np.mean(vv)) if vv.size else math.nan
    return WindowSummary(win.k, origin_ns + win.k * w, int(t.shape[0]), slope, level, pattern, vib)


class CueDetector:
    """Online slip detector for one finger by one of the cue methods (module docstring).

    ``push`` takes, per sample: its stamp, the scalar channel value (NaN where the frame has
    none), the normalised electrode deformation (``(n, E)``, or None), and the frame's PAC
    energy (NaN where the frame carried no PAC samples). Samples must be time-ordered across
    windows, as for :class:`~graspctl.control.slip.SlipDetector`.
    """

    def __init__(self, finger: str, params: SlipParams, origin_ns: int) -> None:
        if params.method == "slope":
            raise ValueError("method 'slope' is graspctl.control.slip.SlipDetector's")
        if params.min_samples < 2:
            raise ValueError("min_samples must be at least 2 (a slope needs two points)")
        self.finger = finger
        self.params = params
        self.channel = _label(params)
        self.origin_ns = int(origin_ns)
        self._w = window_ns(params.window_s)
        self._open: _Open | None = None
        self._prev: WindowSummary | None = None
        self._pending: list[tuple[SlipEvent, int]] = []
        self._last_slope: float | None = None
        self._last_delta: float | None = None

    @property
    def last_slope(self) -> float | None:
        """Slope of the scalar channel in the most recently closed window."""
        return self._last_slope

    @property
    def last_delta(self) -> float | None:
        """The method's cue value at the most recent window comparison."""
        return self._last_delta

    def push(
        self,
        t_ns: npt.ArrayLike,
        signal: npt.ArrayLike,
        pattern: npt.ArrayLike | None = None,
        vibration: npt.ArrayLike | None = None,
    ) -> list[SlipEvent]:
        """Add samples; returns the slip events of every window these samples closed."""
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        x = np.asarray(signal, dtype=np.float64).reshape(-1)
        n = t.shape[0]
        p = (
            np.zeros((n, 0))
            if pattern is None
            else np.asarray(pattern, dtype=np.float64).reshape(n, -1)
        )
        v = (
            np.full(n, math.nan)
            if vibration is None
            else np.asarray(vibration, dtype=np.float64).reshape(-1)
        )
        if x.shape[0] != n or v.shape[0] != n:
            raise ValueError(f"{self.finger}: stamps, signal and vibration differ in length")
        events: list[SlipEvent] = []
        if n == 0:
            return events
        for kk, lo, hi in window_runs(t, self.origin_ns, self._w):
            if self._open is not None and kk < self._open.k:
                raise _out_of_order(f"{self.finger}/{self.channel}", int(t[lo]))
            if self._open is not None and kk > self._open.k:
                events.extend(self._close())
            if self._open is None:
                self._open = _Open(kk)
            self._open.t.append(t[lo:hi])
            self._open.x.append(x[lo:hi])
            self._open.p.append(p[lo:hi])
            self._open.v.append(v[lo:hi])
        return events

    def flush(self) -> list[SlipEvent]:
        """Close the open window now (end of a series); returns its slip events."""
        return self._close() if self._open is not None else []

    def _close(self) -> list[SlipEvent]:
        win = self._open
        assert win is not None
        self._open = None
        sp = self.params
        cur = _summarise(win, sp.min_samples, self._w, self.origin_ns)
        prev = self._prev if self._prev is not None and self._prev.k == cur.k - 1 else None
        self._prev = cur
        self._last_slope = cur.slope
        end = cur.start_ns + self._w
        events: list[SlipEvent] = []
        # Changes waiting for confirmation: this window must fire too (and follow directly).
        still: list[tuple[SlipEvent, int]] = []
        for ev, due in self._pending:
            if prev is not None and self._confirmed(ev, cur, prev):
                if due == 1:
                    events.append(_moved(ev, cur.start_ns, end))
                else:
                    still.append((ev, due - 1))
        self._pending = still
        if prev is None:
            return events
        hit = self._judge(prev, cur)
        if hit is not None:
            if sp.confirm_windows > 0:
                self._pending.append((hit, sp.confirm_windows))
            else:
                events.append(hit)
        return events

    def _judge(self, prev: WindowSummary, cur: WindowSummary) -> SlipEvent | None:
        """The method's verdict on window ``cur`` after ``prev``: an event, or None."""
        sp = self.params
        cues = cue_values(prev, cur, sp)
        if sp.method == "load_compensated":
            value, thr = cues["relative"], sp.threshold
            self._last_delta = value if math.isfinite(value) else self._last_delta
            r = _relative(cur, sp)
            if not (math.isfinite(value) and _is_slip(value, r, thr, sp.direction)):
                return None
            return self._event(cur, _relative(prev, sp), r, value, abs(value) / thr if thr else 1)
        if sp.method in ("pattern_shift", "vibration"):
            key = "pattern" if sp.method == "pattern_shift" else "vibration"
            thr = sp.pattern_threshold if key == "pattern" else sp.vibration_threshold
            value = cues[key]
            self._last_delta = value if math.isfinite(value) else self._last_delta
            if not (math.isfinite(value) and value > thr):
                return None
            return self._event(cur, prev.slope, cur.slope, value, value / thr if thr else 1)
        # fusion: k of the cues with data in this window
        fired = fusion_fired(cues, cur, sp)
        present = sum(1 for c in CUES if math.isfinite(cues[c]))
        need = min(sp.fusion_votes, present)
        strength = max((s for s in fired.values()), default=0.0)
        self._last_delta = float(len(fired))
        if present == 0 or len(fired) < need:
            return None
        return self._event(cur, prev.slope, cur.slope, float(len(fired)), strength)

    def _confirmed(self, ev: SlipEvent, cur: WindowSummary, prev: WindowSummary) -> bool:
        sp = self.params
        if sp.method == "load_compensated":
            r = _relative(cur, sp)
            return _confirms(r, ev.slope, sp.confirm_slope, sp.direction)
        cues = cue_values(prev, cur, sp)
        if sp.method == "pattern_shift":
            return cues["pattern"] > sp.pattern_threshold
        if sp.method == "vibration":
            return cues["vibration"] > sp.vibration_threshold
        present = sum(1 for c in CUES if math.isfinite(cues[c]))
        return present > 0 and len(fusion_fired(cues, cur, sp)) >= min(sp.fusion_votes, present)

    def _event(
        self, cur: WindowSummary, before: float, after: float, value: float, strength: float
    ) -> SlipEvent:
        return SlipEvent(
            finger=self.finger,
            channel=self.channel,
            stamp_ns=cur.start_ns + self._w,
            window_start_ns=cur.start_ns,
            slope_prev=before,
            slope=after,
            delta=value,
            strength=max(1.0, strength),
        )


def _moved(ev: SlipEvent, start_ns: int, end_ns: int) -> SlipEvent:
    """The confirmed event, stamped at its last confirming window."""
    return SlipEvent(
        ev.finger, ev.channel, end_ns, start_ns, ev.slope_prev, ev.slope, ev.delta, ev.strength
    )


def _label(sp: SlipParams) -> str:
    """The channel name events carry: what the method reads."""
    if sp.method == "pattern_shift":
        return "electrodes"
    if sp.method == "vibration":
        return "pac_energy"
    if sp.method == "fusion":
        return "fusion"
    return str(sp.channel)


def _relative(w: WindowSummary, sp: SlipParams) -> float:
    """Slope over the level (floored): the load-compensated rate, 1/s."""
    if not (math.isfinite(w.slope) and math.isfinite(w.level)):
        return math.nan
    return w.slope / max(abs(w.level), sp.load_floor)


def cue_values(prev: WindowSummary, cur: WindowSummary, sp: SlipParams) -> dict[str, float]:
    """Every cue's value for window ``cur`` after the consecutive window ``prev`` (NaN where
    its data is missing): slope change, relative slope change, pattern shift (S/s), vibration
    (counts^2)."""
    d = cur.slope - prev.slope
    rel = _relative(cur, sp) - _relative(prev, sp)
    shift = math.nan
    if cur.pattern is not None and prev.pattern is not None:
        shift = float(np.linalg.norm(cur.pattern - prev.pattern)) / sp.window_s
    return {"slope": d, "relative": rel, "pattern": shift, "vibration": cur.vibration}


def fusion_fired(cues: dict[str, float], cur: WindowSummary, sp: SlipParams) -> dict[str, float]:
    """The fusion cues that fire in ``cur``, each with its value over its threshold."""
    out: dict[str, float] = {}
    d = cues["slope"]
    if math.isfinite(d) and _is_slip(d, cur.slope, sp.threshold, sp.direction):
        out["slope"] = abs(d) / sp.threshold if sp.threshold else 1.0
    p = cues["pattern"]
    if math.isfinite(p) and p > sp.pattern_threshold:
        out["pattern"] = p / sp.pattern_threshold if sp.pattern_threshold else 1.0
    v = cues["vibration"]
    if math.isfinite(v) and v > sp.vibration_threshold:
        out["vibration"] = v / sp.vibration_threshold if sp.vibration_threshold else 1.0
    return out


def frame_inputs(
    frames: Iterable[BioTacFrame], baseline: TareBaseline, tare: TareParams, sp: SlipParams
) -> tuple[Int64Array, Float64Array, Float64Array, Float64Array]:
    """A cue detector's inputs from BioTac frames, one row per frame: stamps, the scalar channel
    (``sp.channel``, NaN where a frame has none), the normalised electrode deformation
    ``(E_tare - E) / window_counts`` per electrode (unclipped, idle 0 in either normalisation
    mode: the pattern is compared with itself, never with a threshold on S), and the frame's PAC
    energy (NaN without PAC samples, or without a tare PAC mean)."""
    seq = list(frames)
    n = len(seq)
    t = np.fromiter((f.stamp_ns for f in seq), dtype=np.int64, count=n)
    x = np.full(n, math.nan)
    ne = seq[0].electrodes.shape[0] if n else 0
    p = np.zeros((n, ne))
    v = np.full(n, math.nan)
    has_pac = math.isfinite(baseline.pac_mean)
    for i, fr in enumerate(seq):
        if fr.finger != baseline.finger:
            raise ValueError(f"frame of {fr.finger} given with the baseline of {baseline.finger}")
        e = pac_energy(fr, baseline) if has_pac and fr.pac.shape[0] > 0 else None
        v[i] = math.nan if e is None else e
        if sp.channel == "pdc":
            x[i] = pdc_value(fr, baseline, tare, sp.clip_signal)
        elif sp.channel == "electrodes":
            x[i] = electrode_value(fr, baseline, tare, sp.clip_signal)
        else:
            x[i] = v[i]
        if fr.electrodes.shape[0] == ne and ne:
            p[i] = ELECTRODE_SIGN * (fr.electrodes.astype(np.float64) - baseline.electrodes_mean)
            p[i] /= tare.window_counts
        else:
            p[i] = math.nan
    return t, x, p, v


class FingerSlip:
    """The slip detection one finger runs in lift and hold, by the profile's ``method``.

    ``slope`` is the paper's :class:`~graspctl.control.slip.SlipDetector` on
    :func:`~graspctl.control.tare.channel_value`, exactly as before; every other method is a
    :class:`CueDetector` on :func:`frame_inputs`. The controller feeds frames; the analysis of
    a log feeds the logged frames the same way (graspctl.analysis.replay).
    """

    def __init__(
        self,
        finger: str,
        params: SlipParams,
        tare: TareParams,
        baseline: TareBaseline,
        origin_ns: int,
    ) -> None:
        self.finger = finger
        self.params = params
        self.tare = tare
        self.baseline = baseline
        self.detector: SlipDetector | CueDetector
        if params.method == "slope":
            self.detector = SlipDetector(
                finger, params.channel, params.window_s, params.threshold, params.min_samples,
                origin_ns, params.direction, params.confirm_windows, params.confirm_slope,
                params.strong_factor, params.from_rest,
            )  # fmt: skip
        else:
            self.detector = CueDetector(finger, params, origin_ns)
        self.ringing = (
            RingingDetector(
                finger,
                params.window_s,
                params.ringing_floor,
                params.ringing_dose,
                origin_ns,
                params.ringing_immediate,
            )
            if params.ringing_dose > 0
            else None
        )
        """The PAC ringing cue beside the method (``ringing_dose`` > 0), or None."""
        self.onset = (
            OnsetDetector(
                finger,
                params.window_s,
                params.onset_threshold,
                params.onset_confirm_slope,
                params.onset_dose,
                params.ringing_floor,
                params.min_samples,
                origin_ns,
            )
            if params.onset_dose > 0
            else None
        )
        """The lift-onset cue beside the method (``onset_dose`` > 0), or None."""
        self.sustain = (
            SustainDetector(
                finger,
                params.window_s,
                params.sustain_floor,
                params.sustain_s,
                params.sustain_fraction,
                params.sustain_after_s,
                origin_ns,
            )
            if params.sustain_floor > 0
            else None
        )
        """The sustained-ringing cue beside the method (``sustain_floor`` > 0), or None."""
        self._alarmed: set[int] = set()
        """Windows an event was reported for (``ringing_immediate``: one event per window)."""

    @property
    def channel(self) -> str:
        return self.detector.channel

    @property
    def last_slope(self) -> float | None:
        return self.detector.last_slope

    @property
    def last_delta(self) -> float | None:
        return self.detector.last_delta

    def push_frames(self, frames: BioTacFrame | Iterable[BioTacFrame]) -> list[SlipEvent]:
        """Feed frames (time-ordered); the slip events of every window they closed (with the
        ringing, onset or sustained-ringing cue, one per window: :func:`~graspctl.control.
        slip_ringing.first_per_window`; an immediate ringing or sustained-ringing event as its
        frame comes)."""
        ringing, sustain = self.ringing, self.sustain
        if self.onset is None or self.onset.done:
            if ringing is None and sustain is None:
                return self._push_method(frames)
            if isinstance(frames, BioTacFrame):
                # The controller's usual tick (one frame a finger, the PAC cues beside the
                # method): the path below without its lists and the calls between.
                own = self._push_method(frames)
                t = int(frames.stamp_ns)
                energy, span = pac_ringing(frames.pac, frames.pac_rate_hz)
                rung = ringing.push_one(t, energy, span) if ringing is not None else []
                long = sustain.push_one(t, energy) if sustain is not None else []
                if not (rung or long):
                    return self._fresh(own)
                return self._fresh(first_per_window(own, rung, long))
        seq = [frames] if isinstance(frames, BioTacFrame) else list(frames)
        own = self._push_method(seq[0] if len(seq) == 1 else seq)
        # Each frame's PAC ringing once, for every cue that reads it.
        rings = [frame_ringing(fr) for fr in seq]
        rang: list[SlipEvent] = []
        held: list[SlipEvent] = []
        for fr, (energy, span) in zip(seq, rings, strict=True):
            if ringing is not None:
                rang.extend(ringing.push_one(int(fr.stamp_ns), energy, span))
            if sustain is not None:
                held.extend(sustain.push_one(int(fr.stamp_ns), energy))
        fired: list[SlipEvent] = []
        if self.onset is not None and not self.onset.done:
            sp = self.params
            for fr, ring in zip(seq, rings, strict=True):
                val = channel_sample(fr, self.baseline, sp.channel, self.tare, sp.clip_signal)
                fired.extend(self.onset.push_one(int(fr.stamp_ns), val, *ring))
        if not (rang or fired or held):
            return self._fresh(own)
        return self._fresh(first_per_window(own, rang, fired, held))

    def _fresh(self, events: list[SlipEvent]) -> list[SlipEvent]:
        """The events of windows that had none yet: an immediate ringing event comes while its
        window is open, the method's for that window when it closes, in a later call."""
        if not events or not (self.params.ringing_immediate or self.sustain is not None):
            return events  # most ticks: nothing to filter (this runs per finger, every tick)
        out = [e for e in events if e.window_start_ns not in self._alarmed]
        self._alarmed.update(e.window_start_ns for e in out)
        return out

    def _push_method(self, frames: BioTacFrame | Iterable[BioTacFrame]) -> list[SlipEvent]:
        sp = self.params
        det = self.detector
        if isinstance(frames, BioTacFrame) and isinstance(det, SlipDetector):
            # One frame (the controller's usual tick: one frame a finger): the loop below on
            # it without its lists, a few us a finger a tick.
            val = channel_sample(frames, self.baseline, sp.channel, self.tare, sp.clip_signal)
            return [] if val is None else det.push_one(int(frames.stamp_ns), val)
        seq = [frames] if isinstance(frames, BioTacFrame) else list(frames)
        if not seq:
            return []
        if isinstance(det, SlipDetector):
            # channel_value's samples as Python numbers, every frame's first (so that a frame
            # it would refuse still refuses the whole call), then the detector's scalar path.
            got = [
                channel_sample(fr, self.baseline, sp.channel, self.tare, sp.clip_signal)
                for fr in seq
            ]
            events: list[SlipEvent] = []
            for fr, val in zip(seq, got, strict=True):
                if val is not None:
                    events.extend(det.push_one(int(fr.stamp_ns), val))
            return events
        t, x, p, v = frame_inputs(seq, self.baseline, self.tare, sp)
        return det.push(t, x, p if p.shape[1] else None, v)


def cue_events(
    t_ns: npt.ArrayLike,
    signal: npt.ArrayLike,
    pattern: npt.ArrayLike | None,
    vibration: npt.ArrayLike | None,
    *,
    finger: str,
    params: SlipParams,
    origin_ns: int,
) -> list[SlipEvent]:
    """The events a live :class:`CueDetector` reports on this series (no flush: the last
    window is never closed live either)."""
    det = CueDetector(finger, params, origin_ns)
    return det.push(t_ns, signal, pattern, vibration)


__all__ = [
    "CUES",
    "CueDetector",
    "FingerSlip",
    "WindowSummary",
    "cue_events",
    "cue_values",
    "frame_inputs",
    "fusion_fired",
]

"""PAC ringing: the stick-slip vibration of a fingertip sliding, as a slip cue beside any method.

Skin sliding over a surface rings: the BioTac's PAC (the fluid pressure's AC part, 2.2 kHz on
the real sensor) carries a broadband vibration while the skin slides, and little while it
sticks (Fishel, Santos & Loeb, "A robust micro-vibration sensor for biomimetic fingertips",
IEEE BioRob 2008; Fishel & Loeb 2012). PAC also carries the fluid
pressure's slow swings: a finger taking load or being tightened moves it by hundreds of counts
over tens of ms (the skin's lag: docs/sensors.md, BioTac model), enough for the raw PAC energy
(``vibration`` method) to read a tightening as slip. The first difference of consecutive PAC
samples passes the vibration band (gain ``2 sin(pi f / fs)``: 0.9 at 300 Hz, 0.19 at 60 Hz at
2 kHz) and all but removes those swings, so a frame *rings* when the mean squared first
difference of its PAC samples exceeds ``ringing_floor`` (counts^2; the noise floor of the
simulated sensor is about 8).

A grip's micro-slips ring too: the arm stopping at the top of the lift jolts every finger by
0.1-0.3 mm, for 30-90 ms. What marks a slide of millimetres is how much it rings, for how long:
the *dose* of a run of ringing frames, the sum of each frame's energy times the time its PAC
samples span (counts^2 s), reset by the first frame that does not ring. A run is slip once its
dose reaches ``ringing_dose``, once per run; the event belongs to the window in which it did and
is reported when that window closes (the paper's windows, :mod:`graspctl.control.slip`), so it
comes with the other cues' events of that window. Without PAC samples (an electrodes-only
recording) nothing rings and the cue never fires.

The cue only adds events: :class:`~graspctl.control.slip_cues.FingerSlip` runs it next to the
profile's ``method`` when ``ringing_dose`` > 0 and keeps one event per window (the method's,
where both fired: :func:`merge_events`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from graspctl.control.slip import SlipEvent, window_ns
from graspctl.frames import BioTacFrame

CHANNEL = "pac_ringing"
"""The channel name ringing events carry."""


def pac_ringing(pac: npt.NDArray[np.integer], rate_hz: float) -> tuple[float, float]:
    """(energy, span_s) of one frame's PAC samples: the mean squared first difference of
    consecutive samples (counts^2) and the time the samples cover (n / rate, s); (NaN, 0.0)
    with fewer than two samples. The live frame and a log's series both come here."""
    n = int(pac.shape[0])
    if n < 2 or not rate_hz > 0:
        return math.nan, 0.0
    # A frame has ~22 samples: plain Python on the list costs ~3 us where np.diff and np.dot
    # took 5-15 us each inside the trial (cache misses after mj_step; bench_trial: the cue
    # raised the trial's overhead from 0.29 to 0.35 of its physics). Counts are integers, so
    # the sum of squares is exact either way (below 2^53) and the result is the same float.
    vals = pac.tolist()
    total = 0
    prev = vals[0]
    for v in vals[1:]:
        d = v - prev
        total += d * d
        prev = v
    return float(total) / (n - 1), n / float(rate_hz)


def frame_ringing(frame: BioTacFrame) -> tuple[float, float]:
    """:func:`pac_ringing` of a frame."""
    return pac_ringing(frame.pac, frame.pac_rate_hz)


class RingingDetector:
    """Online PAC-ringing slip cue for one finger (module docstring).

    Samples (one per frame: stamp, energy, span) must arrive in time order across windows;
    within the open window any order of arrival is the order used.
    """

    def __init__(
        self,
        finger: str,
        window_s: float,
        floor: float,
        dose: float,
        origin_ns: int,
        immediate: bool = False,
    ) -> None:
        if dose <= 0:
            raise ValueError("ringing dose must be positive")
        self.finger = finger
        self.floor = float(floor)
        self.dose = float(dose)
        self.origin_ns = int(origin_ns)
        self.immediate = bool(immediate)
        """Report the event at the frame whose ringing reached the dose, not when its window
        closes (SlipParams.ringing_immediate)."""
        self._w = window_ns(window_s)
        self._k: int | None = None
        """The open window (None before the first sample)."""
        self._acc = 0.0
        """The current run's dose."""
        self._fired = False
        """The current run has fired already."""
        self._hit: float | None = None
        """The dose at which the run fired in the open window (None: it did not)."""

    @property
    def run_dose(self) -> float:
        """The dose of the run in progress (0 when the last frame did not ring)."""
        return self._acc

    def push_one(self, t_ns: int, energy: float, span_s: float) -> list[SlipEvent]:
        """One frame's ringing; the event of the window it closed, if that window fired."""
        kk = (t_ns - self.origin_ns) // self._w
        out: list[SlipEvent] = []
        if self._k is not None and kk < self._k:
            raise ValueError(
                f"{self.finger}/{CHANNEL}: sample at {t_ns} ns falls in a window that is "
                "already closed (samples must be time-ordered)"
            )
        if self._k is not None and kk > self._k:
            out = self._close()
        self._k = kk
        if energy > self.floor:  # NaN (no PAC) never rings
            self._acc += energy * span_s
            if not self._fired and self._acc >= self.dose:
                self._fired = True
                if self.immediate:
                    out.append(self._event(t_ns, self.origin_ns + kk * self._w, self._acc))
                else:
                    self._hit = self._acc
        else:
            self._acc = 0.0
            self._fired = False
        return out

    def push(
        self, t_ns: npt.ArrayLike, energy: npt.ArrayLike, span_s: npt.ArrayLike
    ) -> list[SlipEvent]:
        """Several frames' ringing, in order; the events of every window they closed."""
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1).tolist()
        e = np.asarray(energy, dtype=np.float64).reshape(-1).tolist()
        s = np.asarray(span_s, dtype=np.float64).reshape(-1).tolist()
        if not len(t) == len(e) == len(s):
            raise ValueError(f"{self.finger}: stamps, energy and span differ in length")
        out: list[SlipEvent] = []
        for ti, ei, si in zip(t, e, s, strict=True):
            out.extend(self.push_one(ti, ei, si))
        return out

    def push_frames(self, frames: Sequence[BioTacFrame]) -> list[SlipEvent]:
        out: list[SlipEvent] = []
        for fr in frames:
            out.extend(self.push_one(int(fr.stamp_ns), *frame_ringing(fr)))
        return out

    def flush(self) -> list[SlipEvent]:
        """Close the open window now (end of a series)."""
        return self._close() if self._k is not None else []

    def _close(self) -> list[SlipEvent]:
        hit, self._hit = self._hit, None
        if hit is None or self._k is None:
            return []
        start = self.origin_ns + self._k * self._w
        return [self._event(start + self._w, start, hit)]

    def _event(self, stamp_ns: int, start_ns: int, dose: float) -> SlipEvent:
        return pac_event(self.finger, CHANNEL, stamp_ns, start_ns, dose, self.dose)


def pac_event(
    finger: str, channel: str, stamp_ns: int, start_ns: int, value: float, threshold: float
) -> SlipEvent:
    """A PAC cue's event: no slopes (NaN), ``delta`` the cue's value, ``strength`` the value
    over its threshold (at least 1), which the compensation step scales with."""
    return SlipEvent(
        finger=finger,
        channel=channel,
        stamp_ns=stamp_ns,
        window_start_ns=start_ns,
        slope_prev=math.nan,
        slope=math.nan,
        delta=value,
        strength=max(1.0, value / threshold),
    )


def merge_events(primary: Sequence[SlipEvent], extra: Sequence[SlipEvent]) -> list[SlipEvent]:
    """One finger's events of two cues: every ``primary`` event, and each ``extra`` event whose
    window has none (one alarm, one tightening, per window), in stamp order."""
    taken = {e.window_start_ns for e in primary}
    out = list(primary) + [e for e in extra if e.window_start_ns not in taken]
    out.sort(key=lambda e: e.stamp_ns)
    return out


def first_per_window(*streams: Sequence[SlipEvent]) -> list[SlipEvent]:
    """One finger's events of several cues, one per window: in each window the earliest event,
    and of events stamped alike the one of the earlier stream (the method's, then the cues' in
    the order given), in stamp order. Without an immediate cue every event of a window carries
    its end as its stamp, and this is :func:`merge_events` applied stream after stream."""
    tagged = sorted(
        ((e.stamp_ns, i, n, e) for i, st in enumerate(streams) for n, e in enumerate(st)),
        key=lambda x: (x[0], x[1], x[2]),
    )
    seen: set[int] = set()
    out: list[SlipEvent] = []
    for _stamp, _i, _n, e in tagged:
        if e.window_start_ns not in seen:
            seen.add(e.window_start_ns)
            out.append(e)
    return out


__all__ = [
    "CHANNEL",
    "RingingDetector",
    "first_per_window",
    "frame_ringing",
    "merge_events",
    "pac_event",
    "pac_ringing",
]

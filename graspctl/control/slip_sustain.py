"""Sustained ringing: a slide that goes on for a long time at a steady rate, as a slip cue.

A lying rod or tube held palm down can be drawn through the grip by the lift: the object slides
10-40 mm over 1.5-3 s from the lift start while every finger keeps its grip (docs/slip.md,
"Sustained ringing"). The paper's slope rule sees nothing, because a finger's PDC falls at a
steady rate and the slope does not change from one window to the next. The ringing cue
(:mod:`graspctl.control.slip_ringing`) sees nothing either: the sliding fingers' PAC rings at
1e3-3e4 counts^2, with a quiet frame now and then, so no single run reaches the dose.

What marks such a slide is how long it rings. A frame *rings loud* when the mean squared first
difference of its PAC samples (:func:`~graspctl.control.slip_ringing.pac_ringing`) is above
``sustain_floor``. The cue fires when, over the last ``sustain_s``, at least ``sustain_fraction``
of the finger's frames rang loud. It waits ``sustain_after_s`` from the watch's start first: the
grip settling as the lift takes the load rings too, for up to ~0.3 s, and the slides at the lift
start are the other cues' (docs/slip.md). After an event it waits ``sustain_s`` before the next,
so a slide that goes on tightens the finger again every ``sustain_s``.

Without PAC samples (an electrodes-only recording) nothing rings and the cue never fires.
"""

from __future__ import annotations

from collections import deque

from graspctl.control.slip import SlipEvent, window_ns
from graspctl.control.slip_ringing import pac_event

CHANNEL = "pac_sustain"
"""The channel name sustained-ringing events carry."""


class SustainDetector:
    """Online sustained-ringing slip cue for one finger (module docstring).

    Frames (stamp, ringing energy) must arrive in time order.
    """

    def __init__(
        self,
        finger: str,
        window_s: float,
        floor: float,
        span_s: float,
        fraction: float,
        after_s: float,
        origin_ns: int,
    ) -> None:
        if not floor > 0 or not span_s > 0 or not 0 < fraction <= 1:
            raise ValueError("sustain cue: floor and span must be positive, fraction in (0, 1]")
        self.finger = finger
        self.floor = float(floor)
        self.fraction = float(fraction)
        self.origin_ns = int(origin_ns)
        self._w = window_ns(window_s)
        self._span_ns = int(round(span_s * 1e9))
        self._quiet_until = self.origin_ns + int(round(after_s * 1e9))
        """No event before this stamp (the watch's first ``after_s``, then ``span_s`` after
        each event)."""
        self._first_ns: int | None = None
        self._frames: deque[tuple[int, bool]] = deque()
        self._loud = 0
        self._last_ns: int | None = None

    def push_one(self, t_ns: int, energy: float) -> list[SlipEvent]:
        """One frame's ringing energy (NaN: no PAC, never loud); the event it completes, if
        any."""
        if self._last_ns is not None and t_ns < self._last_ns:
            raise ValueError(
                f"{self.finger}/{CHANNEL}: sample at {t_ns} ns is older than the last one "
                "(samples must be time-ordered)"
            )
        self._last_ns = t_ns
        if self._first_ns is None:
            self._first_ns = t_ns
        loud = energy > self.floor  # NaN compares False
        frames = self._frames
        frames.append((t_ns, loud))
        self._loud += loud
        horizon = t_ns - self._span_ns
        while frames[0][0] <= horizon:
            self._loud -= frames.popleft()[1]
        if t_ns < self._quiet_until or t_ns - self._first_ns < self._span_ns:
            return []
        share = self._loud / len(frames)
        if share < self.fraction:
            return []
        self._quiet_until = t_ns + self._span_ns
        start = self.origin_ns + (t_ns - self.origin_ns) // self._w * self._w
        return [pac_event(self.finger, CHANNEL, t_ns, start, share, self.fraction)]


__all__ = ["CHANNEL", "SustainDetector"]

"""The lift-onset cue: a finger released in the watch's first window while its PAC rang.

The paper's rule (:mod:`graspctl.control.slip`) compares each window's slope with the window
before it, so the first window of a watch (which starts at the lift) is never judged, and a
change in the second window needs a third to confirm it. A slide that begins with the lift, as
the load comes onto the fingers, and is over within 100-250 ms (2-4 mm, docs/slip.md "Slides
at the lift start") leaves a fall in the first one or two windows and a flat signal after it:
nothing the rule compares.

This cue judges the first two windows once. The watch starts on a grip the wrap has just set,
at rest, so the first window is compared with a slope of 0: a finger whose channel falls faster
than ``threshold`` there (S/s) and still faster than ``confirm_slope`` in the second window is
being released. A grip settling as it takes the load does that too (the PDC of 27 of 81 stable
lifts fell so, on the simulated rig), but without sliding: the cue also asks the finger's PAC to
have rung (:mod:`graspctl.control.slip_ringing`: the first difference above ``floor``) for a run
whose dose reached ``dose`` (counts^2 s) within those two windows. Skin that slides rings
(Fishel, Santos & Loeb, IEEE BioRob 2008); a grip that only settles rings little.

One event at most per watch, stamped at the second window's end (when the second window is
closed, by the first sample at or after its end, as every window here). Without PAC samples
nothing rings and the cue never fires; without channel samples (NaN) a window has no slope.
"""

from __future__ import annotations

import math

from graspctl.control.slip import SlipEvent, _window_slope, window_ns

CHANNEL = "onset"
"""The channel name onset events carry."""


class OnsetDetector:
    """Online lift-onset cue for one finger (module docstring). One frame at a time, in time
    order: its stamp, its channel value (None or NaN: none), its PAC ringing energy and span
    (:func:`~graspctl.control.slip_ringing.pac_ringing`)."""

    def __init__(
        self,
        finger: str,
        window_s: float,
        threshold: float,
        confirm_slope: float,
        dose: float,
        floor: float,
        min_samples: int,
        origin_ns: int,
    ) -> None:
        if dose <= 0:
            raise ValueError("onset dose must be positive")
        if min_samples < 2:
            raise ValueError("min_samples must be at least 2 (a slope needs two points)")
        self.finger = finger
        self.threshold = float(threshold)
        self.confirm_slope = float(confirm_slope)
        self.dose = float(dose)
        self.floor = float(floor)
        self.min_samples = int(min_samples)
        self.origin_ns = int(origin_ns)
        self._w = window_ns(window_s)
        self._t: tuple[list[int], list[int]] = ([], [])
        self._x: tuple[list[float], list[float]] = ([], [])
        self._acc = 0.0
        """The current ringing run's dose."""
        self._best = 0.0
        """The highest run dose reached in the first two windows."""
        self._done = False
        """Judged (or past the second window): the cue says nothing more."""
        self._last_k: int | None = None

    @property
    def done(self) -> bool:
        return self._done

    def push_one(
        self, t_ns: int, value: float | None, energy: float, span_s: float
    ) -> list[SlipEvent]:
        """One frame; the onset event if this frame closed the second window and it fired."""
        if self._done:
            return []
        k = (t_ns - self.origin_ns) // self._w
        if self._last_k is not None and k < self._last_k:
            raise ValueError(
                f"{self.finger}/{CHANNEL}: sample at {t_ns} ns falls in a window that is "
                "already closed (samples must be time-ordered)"
            )
        self._last_k = k
        if k >= 2:
            self._done = True
            return self._judge()
        if k < 0:
            return []
        if value is not None and math.isfinite(value):
            self._t[k].append(int(t_ns))
            self._x[k].append(float(value))
        if energy > self.floor:  # NaN (no PAC) never rings
            self._acc += energy * span_s
            self._best = max(self._best, self._acc)
        else:
            self._acc = 0.0
        return []

    def _judge(self) -> list[SlipEvent]:
        s = [
            _window_slope(self._t[k], self._x[k], self.origin_ns + k * self._w, self.min_samples)
            if self._t[k]
            else math.nan
            for k in (0, 1)
        ]
        released = s[0] < -self.threshold and s[1] < -self.confirm_slope  # NaN: False
        if not (released and self._best >= self.dose):
            return []
        start = self.origin_ns + self._w
        return [
            SlipEvent(
                finger=self.finger,
                channel=CHANNEL,
                stamp_ns=start + self._w,
                window_start_ns=start,
                slope_prev=s[0],
                slope=s[1],
                delta=s[0],
                strength=max(1.0, -s[0] / self.threshold) if self.threshold > 0 else 1.0,
            )
        ]


__all__ = ["CHANNEL", "OnsetDetector"]

"""The hold's load cue: a held finger's electrode pattern moving while the grip stands still.

The slip rules (:mod:`graspctl.control.slip`, :mod:`graspctl.control.slip_cues`) look for the
release of a slide that has begun. A load that grows on a still grip (a weight hung on a held
object, a pull, something poured in) gives them nothing until the friction gives way, and then
the object can be gone within 0.1-0.3 s: on the simulated rig's pull test 13 of 33 drops of
the paper's ten came less than 200 ms after the first alarm (docs/slip.md, "Pull test"). The
BioTac's electrodes see the load before that: the tangential force shears the skin, which moves
the electrode pattern steadily as the load grows, while a still grip leaves it in place (Wettels
et al., "Biomimetic tactile sensor array", Advanced Robotics 22, 2008; the simulated sensor's
shear term, docs/sensors.md). People grip the same way: grip force follows the load force,
before any slip (Johansson & Westling, Exp. Brain Res. 56, 1984).

This cue watches from the hold's start, and starts over after every tighten of the hand, once
``settle_s`` has passed (the squeeze itself moves the pattern). Each closed window's mean
pattern is compared with the one ``lag_s`` before it (with the first window since the start
until that long has passed): a window farther than ``threshold`` from it (the norm over the
electrodes, in the normalised units of ``pattern_shift``: ``(E_tare - E) / window_counts``
each) reports an event and the cue starts over, as after a tighten: it fires once per change
of load beyond the threshold, not at every window after it. The reference slides because a
still grip is not quite still: on the simulated rig a palm-down thumb's pattern crept
steadily, 0.44 in a 10 s hold, and a fixed reference would meet any threshold in a longer
hold; over 1 s the creep is a tenth of that, a 4 N/s pull's move several times it
(docs/slip.md, "Pull test"). Windows are the watch's (from its origin, ``window_s`` long); a
window is judged when the first sample at or after its end arrives, and its event is stamped
at its end, as the other cues'.

:meth:`DriftDetector.start` and :meth:`DriftDetector.regrip` take effect from the first sample
stamped after the instant given: the controller calls them in the tick of the phase change or
the tighten, after frames of that tick may already have been fed, and the analysis of a log
replays them the same way from the logged events.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np
import numpy.typing as npt

from graspctl.control.slip import SlipEvent, window_ns
from graspctl.control.tare import ELECTRODE_SIGN

CHANNEL = "drift"
"""The channel name the load cue's events carry."""


class DriftDetector:
    """Online load cue for one finger (module docstring): frames one at a time, in time order,
    each as its stamp and its electrodes. With ``electrodes_mean`` (the tare's) they are raw
    counts, summed per window and normalised once, when the window closes (the mean of the
    normalised patterns, at one subtraction a window instead of one a frame); without it they
    are patterns already. A frame whose electrodes are of another count than the window's
    first is left out of it; a NaN in a window keeps that window from firing."""

    def __init__(
        self,
        finger: str,
        window_s: float,
        threshold: float,
        settle_s: float,
        lag_s: float,
        origin_ns: int,
        electrodes_mean: npt.NDArray[np.float64] | None = None,
        window_counts: float = 1.0,
    ) -> None:
        if threshold <= 0:
            raise ValueError("drift threshold must be positive")
        self.finger = finger
        self.threshold = float(threshold)
        self.settle_ns = int(round(settle_s * 1e9))
        self.origin_ns = int(origin_ns)
        self._w = window_ns(window_s)
        self._lag = max(1, int(round(lag_s * 1e9 / self._w)))
        """The reference's distance back, in windows."""
        self._mean = None if electrodes_mean is None else np.asarray(electrodes_mean, np.float64)
        self._scale = ELECTRODE_SIGN / float(window_counts)
        self._watching = False
        """Started (the hold has begun)."""
        self._pending: int | None = None
        """A start or regrip instant not yet in effect (it is, from the first later sample)."""
        self._from_k: int | None = None
        """The reference window's index (None: not watching)."""
        self._refs: deque[tuple[int, npt.NDArray[np.float64]]] = deque()
        """Window means since the start, (index, mean), the reference first: the latest that
        is at least ``lag`` windows back, or the first one until there is such."""
        self._k: int | None = None
        """The window being filled."""
        self._rows: list[npt.NDArray[np.floating[Any] | np.integer[Any]]] = []
        """Its frames' electrodes."""

    def start(self, t_ns: int) -> None:
        """Watch from ``t_ns`` (the hold's start): a reference once the settling time is over."""
        self._watching = True
        self._pending = int(t_ns)

    def regrip(self, t_ns: int) -> None:
        """The hand tightened at ``t_ns``: a new reference once it has settled (only where the
        cue is watching already: a tighten in the lift does not start it)."""
        if self._watching:
            self._pending = int(t_ns)

    def _restart(self, t_ns: int) -> None:
        # The first whole window starting at or after t + settle is the reference.
        self._from_k = -(-(t_ns + self.settle_ns - self.origin_ns) // self._w)
        self._refs.clear()
        self._k = None
        self._rows = []

    def push_one(
        self, t_ns: int, pattern: npt.NDArray[np.floating[Any] | np.integer[Any]]
    ) -> list[SlipEvent]:
        """One frame's electrodes; the event if this frame closed a window that fired."""
        if self._pending is not None and t_ns > self._pending:
            self._restart(self._pending)
            self._pending = None
        k = (t_ns - self.origin_ns) // self._w
        if k == self._k:  # the window being filled (nine frames in ten): keep the frame
            if pattern.size:
                self._rows.append(pattern)
            return []
        if self._from_k is None:
            return []
        if k < self._from_k:
            return []
        out: list[SlipEvent] = []
        if self._k is not None and k != self._k:
            if k < self._k:
                raise ValueError(
                    f"{self.finger}/{CHANNEL}: sample at {t_ns} ns falls in a window that is "
                    "already closed (samples must be time-ordered)"
                )
            out = self._close()
        if out:  # the closed window fired: a new reference after the settling time
            self._restart(out[0].stamp_ns)
            assert self._from_k is not None
            if k < self._from_k:
                return out
        if self._k != k:
            self._k = k
            self._rows = []
        if pattern.size:
            self._rows.append(pattern)  # summed when the window closes: one call a window
        return out

    def _close(self) -> list[SlipEvent]:
        assert self._k is not None
        k, rows = self._k, self._rows
        self._k, self._rows = None, []
        if rows:
            shape = rows[0].shape
            rows = [r for r in rows if r.shape == shape]  # one electrode count a window
        if not rows:
            return []
        mean: npt.NDArray[np.float64] = np.add.reduce(np.asarray(rows, dtype=np.float64)) / len(
            rows
        )
        if self._mean is not None:
            if mean.shape != self._mean.shape:
                return []
            mean -= self._mean
            mean *= self._scale
        refs = self._refs
        while len(refs) > 1 and refs[1][0] <= k - self._lag:
            refs.popleft()
        ref = refs[0][1] if refs else None
        refs.append((k, mean))
        if ref is None or mean.shape != ref.shape:
            return []
        diff = mean - ref
        d = math.sqrt(float(diff @ diff))
        if not d > self.threshold:
            return []
        start = self.origin_ns + k * self._w
        return [
            SlipEvent(
                finger=self.finger,
                channel=CHANNEL,
                stamp_ns=start + self._w,
                window_start_ns=start,
                slope_prev=0.0,
                slope=d,
                delta=d,
                strength=max(1.0, d / self.threshold) if math.isfinite(d) else 1.0,
            )
        ]


__all__ = ["CHANNEL", "DriftDetector"]

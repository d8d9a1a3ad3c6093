"""The hold's load cue: the held fingers' electrode patterns moving while the grip stands still.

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

Per finger (:class:`FingerDrift`): from the hold's start, and again after every tighten of the
hand, once ``settle_s`` has passed (the squeeze itself moves the pattern), each closed window's
mean pattern is compared with the one ``lag_s`` before it (with the first window since the
start until that long has passed): the distance is the norm over the electrodes, in the
normalised units of ``pattern_shift`` (``(E_tare - E) / window_counts`` each). The reference
slides because a still grip is not quite still: on the simulated rig a palm-down thumb's pattern
crept steadily, 0.44 in a 10 s hold, and a fixed reference would meet any threshold in a longer
hold; over 1 s the creep is a tenth of that.

For the hand (:class:`HandDrift`): a load on the object is shared by the fingers holding it, so
the cue pools them: once every finger that is reporting has closed window k, the root of the sum
of their squared distances is compared with ``threshold``. The stillest holds' creep is one
finger's, so pooling raised the noise floor little (0.26 -> 0.27 over 233 holds) and the
warnings before drops a good deal (55 -> 62 of 74 at 0.45, offline; docs/slip.md). Past the
threshold it reports one event, on the finger that moved most, and every finger starts over,
as after a tighten: it fires once per change of load, not at every window after it.

A load that grows faster and faster (the grip starting to give: the stick region of each
contact shrinks and the skin's shear runs ahead of the load) can reach a drop before the pooled
distance reaches ``threshold``: under the simulated pull test small objects held by two or
three fingers dropped 0.1-0.5 s after the pooled distance over 1 s had tripled, still under
half the threshold. With a :class:`DriftRise` the cue also reports when the pooled distance has
been at least ``ratio`` times its value ``lag`` windows before (and at least ``floor``) in
``windows`` consecutive windows since the last (re)start; a steady creep keeps the ratio near 1,
and one window's glitch (a single pattern off, seen again ``lag_s`` later as the reference) does
not last two windows. Its event carries the earlier distance as ``slope_prev``.

Windows are the watch's (from its origin, ``window_s`` long); a finger's window is closed when
its first sample at or after the window's end arrives, and an event is stamped at its window's
end, as the other cues'. :meth:`HandDrift.start` and :meth:`HandDrift.regrip` take effect from
each finger's first sample stamped after the instant given: the controller calls them in the
tick of the phase change or the tighten, after frames of that tick may already have been fed,
and the analysis of a log replays them the same way from the logged events.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from graspctl.control.params import SlipParams
from graspctl.control.slip import SlipEvent, window_ns
from graspctl.control.tare import ELECTRODE_SIGN

CHANNEL = "drift"
"""The channel name the load cue's events carry."""

Electrodes = npt.NDArray[np.floating[Any] | np.integer[Any]]


class FingerDrift:
    """One finger's part of the load cue (module docstring): frames one at a time, in time
    order, each as its stamp and its electrodes; out come the closed windows' distances from
    their reference. With ``electrodes_mean`` (the tare's) the electrodes are raw counts, kept
    per window and normalised once, when it closes; without it they are patterns already. A
    frame whose electrodes are of another count than the window's first is left out of it."""

    def __init__(
        self,
        window_s: float,
        settle_s: float,
        lag_s: float,
        origin_ns: int,
        electrodes_mean: npt.NDArray[np.float64] | None = None,
        window_counts: float = 1.0,
    ) -> None:
        self.settle_ns = int(round(settle_s * 1e9))
        self.origin_ns = int(origin_ns)
        self.window_ns = window_ns(window_s)
        self._lag = max(1, int(round(lag_s * 1e9 / self.window_ns)))
        """The reference's distance back, in windows."""
        self._mean = None if electrodes_mean is None else np.asarray(electrodes_mean, np.float64)
        self._scale = ELECTRODE_SIGN / float(window_counts)
        self._watching = False
        """Started (the hold has begun)."""
        self._pending: int | None = None
        """A start or restart instant not yet in effect (it is, from the first later sample)."""
        self._from_k: int | None = None
        """The first window since the (re)start (None: not watching)."""
        self._refs: deque[tuple[int, npt.NDArray[np.float64]]] = deque()
        """Window means since the start, (index, mean), the reference first: the latest that
        is at least ``lag`` windows back, or the first one until there is such."""
        self._k: int | None = None
        """The window being filled."""
        self._rows: list[Electrodes] = []
        """Its frames' electrodes."""

    @property
    def first_window(self) -> int | None:
        """The first window since the last (re)start that is in effect (None: not watching)."""
        return self._from_k

    def start(self, t_ns: int) -> None:
        """Watch from ``t_ns`` (the hold's start), once the settling time is over."""
        self._watching = True
        self._pending = int(t_ns)

    def regrip(self, t_ns: int) -> None:
        """Start over from ``t_ns`` (a tighten, or the cue's own event), once it has settled;
        only where the finger is watched already: a tighten in the lift does not start it."""
        if self._watching:
            self._pending = int(t_ns)

    def _restart(self, t_ns: int) -> None:
        # The first whole window starting at or after t + settle comes first.
        self._from_k = -(-(t_ns + self.settle_ns - self.origin_ns) // self.window_ns)
        self._refs.clear()
        self._k = None
        self._rows = []

    def push_one(self, t_ns: int, electrodes: Electrodes) -> tuple[int, float] | None:
        """One frame's electrodes; ``(window index, distance)`` if the frame closed a window
        (the distance NaN for the first one, which has nothing to compare with)."""
        if self._pending is not None and t_ns > self._pending:
            self._restart(self._pending)
            self._pending = None
        k = (t_ns - self.origin_ns) // self.window_ns
        if k == self._k:  # the window being filled (nine frames in ten): keep the frame
            if electrodes.size:
                self._rows.append(electrodes)
            return None
        if self._from_k is None or k < self._from_k:
            return None
        closed = None
        if self._k is not None:
            if k < self._k:
                raise ValueError(
                    f"{CHANNEL}: sample at {t_ns} ns falls in a window that is already closed "
                    "(samples must be time-ordered)"
                )
            closed = self._close()
        self._k = k
        self._rows = [electrodes] if electrodes.size else []
        return closed

    def _close(self) -> tuple[int, float] | None:
        assert self._k is not None
        k, rows = self._k, self._rows
        if rows:
            shape = rows[0].shape
            rows = [r for r in rows if r.shape == shape]  # one electrode count a window
        if not rows:
            return None
        stacked = np.asarray(rows, dtype=np.float64)
        mean: npt.NDArray[np.float64] = np.add.reduce(stacked) / len(rows)
        if self._mean is not None:
            if mean.shape != self._mean.shape:
                return None
            mean -= self._mean
            mean *= self._scale
        refs = self._refs
        while len(refs) > 1 and refs[1][0] <= k - self._lag:
            refs.popleft()
        ref = refs[0][1] if refs else None
        refs.append((k, mean))
        if ref is None or mean.shape != ref.shape:
            return (k, math.nan)
        diff = mean - ref
        return (k, math.sqrt(float(diff @ diff)))


@dataclass(frozen=True)
class DriftRise:
    """The load cue's rise rule (module docstring): in ``windows`` consecutive windows the
    pooled distance at least ``floor`` and at least ``ratio`` times its value ``lag`` windows
    before."""

    ratio: float
    floor: float
    lag: int
    windows: int

    def __post_init__(self) -> None:
        if not (self.ratio > 1.0 and self.floor > 0 and self.lag >= 1 and self.windows >= 1):
            raise ValueError(
                "drift rise needs ratio > 1, floor > 0, a lag of at least one window and "
                "at least one window"
            )


class HandDrift:
    """The load cue over the held fingers (module docstring). Feed every finger's frames of a
    tick (:meth:`push`), then :meth:`judge`: the events of the windows every reporting finger
    has closed."""

    def __init__(
        self, fingers: Mapping[str, FingerDrift], threshold: float, rise: DriftRise | None = None
    ) -> None:
        if threshold <= 0:
            raise ValueError("drift threshold must be positive")
        self.rise = rise
        self._pooled: dict[int, float] = {}
        """The rise rule's pooled distances since the fingers' last (re)start, by window."""
        self._starts: tuple[int | None, ...] | None = None
        """The fingers' first windows when ``_pooled`` began (a change: a restart)."""
        self._rising = 0
        """Consecutive windows up to the last pooled one that met the rise rule."""
        self._last_k: int | None = None
        self.fingers = dict(fingers)
        grids = {(fd.origin_ns, fd.window_ns) for fd in self.fingers.values()}
        if len(grids) != 1:
            raise ValueError("the load cue needs one or more fingers on one window grid")
        ((self._origin_ns, self._window_ns),) = grids
        self.threshold = float(threshold)
        self._d: dict[int, dict[str, float]] = {}
        """Closed windows not judged yet: index -> finger -> distance."""
        self._closed: dict[str, int] = {}
        """Each finger's last closed window since the (re)start."""

    def start(self, t_ns: int) -> None:
        for fd in self.fingers.values():
            fd.start(t_ns)

    def regrip(self, t_ns: int) -> None:
        """The hand tightened at ``t_ns``: every finger starts over once it has settled."""
        for fd in self.fingers.values():
            fd.regrip(t_ns)

    def push(self, finger: str, t_ns: int, electrodes: Electrodes) -> None:
        fd = self.fingers.get(finger)
        if fd is None:
            return
        got = fd.push_one(t_ns, electrodes)
        if got is not None:
            k, d = got
            self._d.setdefault(k, {})[finger] = d
            self._closed[finger] = k

    def judge(self) -> list[SlipEvent]:
        """The events of the windows every finger that has closed one since the (re)start has
        closed too; at most one (the cue starts over after it)."""
        if not self._d:
            return []
        ready = min(self._closed.values())
        if self.rise is not None:
            starts = tuple(fd.first_window for fd in self.fingers.values())
            if starts != self._starts:  # some finger started over: distances from new references
                self._starts = starts
                self._pooled.clear()
                self._rising = 0
                self._last_k = None
        for k in sorted(x for x in self._d if x <= ready):
            ds = {f: d for f, d in self._d.pop(k).items() if math.isfinite(d)}
            if not ds:
                continue
            pooled = math.sqrt(math.fsum(d * d for d in ds.values()))
            if pooled > self.threshold:
                return self._fire(k, ds, 0.0, pooled, max(1.0, pooled / self.threshold))
            before = self._rise(k, pooled)
            if before is not None:
                return self._fire(k, ds, before, pooled, 1.0)
        return []

    def _rise(self, k: int, pooled: float) -> float | None:
        """Window ``k``'s pooled distance into the rise rule; the distance ``lag`` windows
        before when the rule is met (None: not, or no rule)."""
        rise = self.rise
        if rise is None:
            return None
        pooled_by_k = self._pooled
        pooled_by_k[k] = pooled
        pooled_by_k.pop(k - rise.lag - rise.windows, None)  # older ones are never compared
        before = pooled_by_k.get(k - rise.lag)
        met = before is not None and pooled >= rise.floor and pooled >= rise.ratio * before
        self._rising = (self._rising + 1 if self._last_k == k - 1 else 1) if met else 0
        self._last_k = k
        return before if met and self._rising >= rise.windows else None

    def _fire(
        self, k: int, ds: Mapping[str, float], before: float, pooled: float, strength: float
    ) -> list[SlipEvent]:
        """One event for window ``k`` on the finger that moved most; every finger starts over."""
        finger = max(ds, key=lambda f: ds[f])
        start = self._origin_ns + k * self._window_ns
        end = start + self._window_ns
        self._d.clear()
        self._closed.clear()
        for fd in self.fingers.values():
            fd.regrip(end)  # starts over, as a tighten would make it
        return [
            SlipEvent(
                finger=finger,
                channel=CHANNEL,
                stamp_ns=end,
                window_start_ns=start,
                slope_prev=before,
                slope=pooled,
                delta=pooled - before,
                strength=strength,
            )
        ]


def hand_drift(
    baselines: Mapping[str, npt.NDArray[np.float64]],
    window_s: float,
    threshold: float,
    settle_s: float,
    lag_s: float,
    origin_ns: int,
    window_counts: float,
    rise: DriftRise | None = None,
) -> HandDrift:
    """A :class:`HandDrift` over the fingers of ``baselines`` (finger -> tare electrode mean)."""
    fingers = {
        f: FingerDrift(window_s, settle_s, lag_s, origin_ns, mean, window_counts)
        for f, mean in baselines.items()
    }
    return HandDrift(fingers, threshold, rise)


def drift_rise(
    ratio: float, floor: float, lag_s: float, windows: int, window_s: float
) -> DriftRise | None:
    """The profile's rise rule (``slip.drift_rise*``), its lag in windows; None when
    ``ratio`` is 0 (off)."""
    if ratio <= 0:
        return None
    lag = max(1, int(round(lag_s * 1e9 / window_ns(window_s))))
    return DriftRise(ratio=ratio, floor=floor, lag=lag, windows=windows)


def profile_hand_drift(
    baselines: Mapping[str, npt.NDArray[np.float64]],
    slip: SlipParams,
    origin_ns: int,
    window_counts: float,
) -> HandDrift:
    """The profile's load cue (``slip.drift_*``, the rise rule included) over the fingers of
    ``baselines``: what the controller runs in the hold and a log's replay redoes, built in
    one place so the two cannot differ."""
    rise = drift_rise(
        slip.drift_rise, slip.drift_rise_floor, slip.drift_rise_lag_s, slip.drift_rise_windows,
        slip.window_s,
    )  # fmt: skip
    return hand_drift(
        baselines, slip.window_s, slip.drift_threshold, slip.drift_settle_s, slip.drift_lag_s,
        origin_ns, window_counts, rise,
    )  # fmt: skip


__all__ = [
    "CHANNEL",
    "DriftRise",
    "FingerDrift",
    "HandDrift",
    "drift_rise",
    "hand_drift",
    "profile_hand_drift",
]

"""Slip detection: least-squares slope over non-overlapping windows, compared window to window.

The paper (section "Slippage Detection", Fig. "slope comparison") fits a linear regression to the
BioTac signal over non-overlapping windows of 100 ms and calls it slip when the slope changes
between consecutive windows. docs/method.md section 7: windows are defined BY TIMESTAMP, never
by sample count, because a 100 ms window holds 7-10 PDC samples but ~200 PAC samples.

Window ``k`` covers ``[origin + k*w, origin + (k+1)*w)`` with ``w = window_ns(window_s)``.

Numerics (docs/method.md sec. 7): a cumulative-sum regression lost 5-8 % accuracy half an hour into
a series through float cancellation. Here every window is centred on its own means, with time in
seconds relative to the window start, so the error does not grow with the length of the series.

The same maths serves two callers and must give the same numbers:

- :func:`window_slopes` + :func:`slip_events`, vectorised, for analysis of a whole log;
- :class:`SlipDetector`, online, one per finger and channel, inside the grasp controller.
  It closes a window when the first sample at or after the window's end arrives, and fits it
  with :func:`window_slopes` on exactly that window's samples (in arrival order), so the online
  and offline results are identical.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

_MIN_SXX_S2 = 0.25e-18
"""(0.5 ns)^2: below this a window's time spread is only rounding (all stamps equal)."""

Int64Array = npt.NDArray[np.int64]
Float64Array = npt.NDArray[np.float64]


def window_ns(window_s: float) -> int:
    """Window length in integer nanoseconds (the one rounding rule every caller shares)."""
    w = int(round(window_s * 1e9))
    if w <= 0:
        raise ValueError(f"window_s must be positive, got {window_s}")
    return w


@dataclass(frozen=True, eq=False)
class SlopeWindows:
    """Per-window least-squares slopes; one entry per window holding at least one sample.

    ``slope`` is in signal units per second, NaN where ``n < min_samples`` or where every sample
    of the window has the same timestamp (reported, not fitted).
    """

    start_ns: Int64Array
    """Window k covers [origin + k*w, origin + (k+1)*w); entries are in increasing order."""
    n: Int64Array
    slope: Float64Array
    window_ns: int = 0
    """Window length the slopes were computed with (0 when unknown)."""

    @property
    def end_ns(self) -> Int64Array:
        return self.start_ns + self.window_ns

    def __len__(self) -> int:
        return int(self.start_ns.shape[0])


def window_slopes(
    t_ns: npt.ArrayLike,
    x: npt.ArrayLike,
    window_s: float,
    min_samples: int,
    origin_ns: int = 0,
) -> SlopeWindows:
    """Least-squares slope of ``x`` against time in each non-overlapping window, vectorised.

    Samples need not be sorted; a window's sums run over its samples in the order given.
    """
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    xv = np.asarray(x, dtype=np.float64).reshape(-1)
    if t.shape != xv.shape:
        raise ValueError(f"t_ns and x differ in length: {t.shape[0]} vs {xv.shape[0]}")
    if min_samples < 2:
        raise ValueError("min_samples must be at least 2 (a slope needs two points)")
    w = window_ns(window_s)
    if t.shape[0] == 0:
        empty_i = np.zeros(0, dtype=np.int64)
        return SlopeWindows(empty_i, empty_i.copy(), np.zeros(0, dtype=np.float64), w)

    k = np.floor_divide(t - np.int64(origin_ns), np.int64(w))
    uk, inv = np.unique(k, return_inverse=True)
    inv = inv.reshape(-1)
    m = uk.shape[0]
    start = np.int64(origin_ns) + uk * np.int64(w)
    n = np.bincount(inv, minlength=m).astype(np.int64)

    # Time in seconds from the window start: an exact int64 difference, then a small float.
    ts = (t - start[inv]).astype(np.float64) * 1e-9
    t_mean = np.bincount(inv, weights=ts, minlength=m) / n
    x_mean = np.bincount(inv, weights=xv, minlength=m) / n
    tc = ts - t_mean[inv]
    xc = xv - x_mean[inv]
    sxx = np.bincount(inv, weights=tc * tc, minlength=m)
    sxy = np.bincount(inv, weights=tc * xc, minlength=m)

    slope = np.full(m, np.nan, dtype=np.float64)
    # Stamps are integer ns: unless all stamps of a window are equal, sxx >= 0.5 ns^2, far
    # above the rounding residue of equal stamps (~1e-34 s^2); such windows cannot be fitted.
    ok = (n >= min_samples) & (sxx > _MIN_SXX_S2)
    slope[ok] = sxy[ok] / sxx[ok]
    return SlopeWindows(start.astype(np.int64), n, slope, w)


def window_runs(t: Int64Array, origin_ns: int, w_ns: int) -> Iterable[tuple[int, int, int]]:
    """(window index, first, end) of each run of samples in one window; ``t`` time-ordered,
    so each run is a whole window's share of these samples."""
    k = np.floor_divide(t - np.int64(origin_ns), np.int64(w_ns))
    cuts = (np.flatnonzero(np.diff(k)) + 1).tolist()
    starts = [0, *cuts]
    return zip((int(k[i]) for i in starts), starts, [*cuts, t.shape[0]], strict=True)


def _out_of_order(name: str, stamp_ns: int) -> ValueError:
    return ValueError(
        f"{name}: sample at {stamp_ns} ns falls in a window that is already closed "
        "(samples must be time-ordered)"
    )


@dataclass(frozen=True)
class SlipEvent:
    """A change of slope beyond the threshold between two consecutive windows."""

    finger: str
    channel: str
    stamp_ns: int
    """End of the later window (the earliest instant the slip could be known)."""
    window_start_ns: int
    """Start of the later window."""
    slope_prev: float
    slope: float
    delta: float
    """slope - slope_prev (for the cue methods of graspctl.control.slip_cues: the deciding
    cue's value)."""
    strength: float = 1.0
    """How far past its threshold the change was: |delta| / threshold (>= 1; 1 where the
    threshold is 0). The controller's tightening step scales with it."""


SlipDirection = Literal["both", "falling", "rising"]
"""Which slope changes count as slip. ``both``: the paper's |change| > threshold. ``falling``:
only a change downwards into a falling signal (change < -threshold and the later slope < 0): a
contact signal (PDC, electrodes) that is being released, which is what a slip does; a grip that
takes on load as the arm lifts raises or holds it, and the paper's rule read that as slip on
every finger (measured on 20 random-seed trials: false alarms 5.5 -> 2.4 per trial, recall of
slides > 2 mm unchanged at 28/28; docs/method.md). ``rising``: the mirror (PAC energy rises
with slip)."""


def _is_slip(delta: float, slope: float, threshold: float, direction: str) -> bool:
    if direction == "falling":
        return delta < -threshold and slope < 0.0
    if direction == "rising":
        return delta > threshold and slope > 0.0
    return abs(delta) > threshold


def _confirms(slope: float, trigger_slope: float, confirm_slope: float, direction: str) -> bool:
    """A window after a slope change confirms it when the signal keeps moving the same way:
    falling below ``-confirm_slope`` (falling), rising above it (rising), or for ``both`` past it
    with the triggering window's sign. NaN never confirms."""
    if not math.isfinite(slope):
        return False
    if direction == "falling":
        return slope < -confirm_slope
    if direction == "rising":
        return slope > confirm_slope
    return abs(slope) > confirm_slope and (slope > 0) == (trigger_slope > 0)


def slip_events(
    windows: SlopeWindows,
    threshold: float,
    finger: str,
    channel: str,
    window_s: float,
    direction: SlipDirection = "both",
    confirm_windows: int = 0,
    confirm_slope: float = 0.0,
    strong_factor: float = 0.0,
    rest_origin_ns: int | None = None,
) -> list[SlipEvent]:
    """Slip wherever consecutive windows k-1, k (both present, finite slopes) differ by more
    than ``threshold`` in slope (in ``direction``, see :data:`SlipDirection`). A gap (an empty
    window) breaks the chain: no comparison.

    ``rest_origin_ns``: the watch's origin when its first window is compared with a grip at rest
    (slope 0; SlipParams.from_rest): a window starting there gets a virtual predecessor.

    ``confirm_windows`` > 0: the change counts only if each of the next that many consecutive
    windows confirms it (:func:`_confirms`); the event then belongs to the last of them. A grip
    settling at the lift onset gives one window's kink and levels off; a slide keeps releasing
    the fingertip (SlipParams.confirm_windows). A change of at least ``strong_factor`` x
    ``threshold`` (> 0) needs no confirmation: the event belongs to its own window."""
    w = window_ns(window_s)
    if rest_origin_ns is not None and len(windows) and int(windows.start_ns[0]) == rest_origin_ns:
        windows = _with_rest(windows, w)
    if len(windows) < 2:
        return []
    s0, s1 = windows.slope[:-1], windows.slope[1:]
    consecutive = (windows.start_ns[1:] - windows.start_ns[:-1]) == w
    delta = s1 - s0
    with np.errstate(invalid="ignore"):
        if direction == "falling":
            beyond = (delta < -threshold) & (s1 < 0.0)
        elif direction == "rising":
            beyond = (delta > threshold) & (s1 > 0.0)
        else:
            beyond = np.abs(delta) > threshold
        hit = consecutive & np.isfinite(delta) & beyond
    out: list[SlipEvent] = []
    n = len(windows)
    for i in np.flatnonzero(hit):
        j = int(i) + 1
        last = j + confirm_windows
        if _strong(float(delta[i]), threshold, strong_factor):
            last = j
        elif last >= n or any(
            windows.start_ns[c] - windows.start_ns[c - 1] != w
            or not _confirms(float(windows.slope[c]), float(s1[i]), confirm_slope, direction)
            for c in range(j + 1, last + 1)
        ):
            continue
        start = int(windows.start_ns[last])
        out.append(
            SlipEvent(
                finger=finger,
                channel=channel,
                stamp_ns=start + w,
                window_start_ns=start,
                slope_prev=float(s0[i]),
                slope=float(s1[i]),
                delta=float(delta[i]),
                strength=_strength(float(delta[i]), threshold),
            )
        )
    return out


def _with_rest(windows: SlopeWindows, w: int) -> SlopeWindows:
    """``windows`` after a virtual window of slope 0 just before the first (the grip at rest)."""
    return SlopeWindows(
        np.r_[windows.start_ns[:1] - w, windows.start_ns].astype(np.int64),
        np.r_[np.zeros(1, np.int64), windows.n].astype(np.int64),
        np.r_[0.0, windows.slope],
        w,
    )


def _strong(delta: float, threshold: float, strong_factor: float) -> bool:
    """A change so large it is slip without confirmation (SlipParams.strong_factor)."""
    return strong_factor > 0.0 and abs(delta) >= strong_factor * threshold


def _strength(delta: float, threshold: float) -> float:
    return max(1.0, abs(delta) / threshold) if threshold > 0 else 1.0


@dataclass
class _Window:
    """The open window's samples as Python numbers (the live detector adds one a tick; a list
    append is a fraction of an array's bookkeeping)."""

    k: int
    t: list[int] = field(default_factory=list)
    x: list[float] = field(default_factory=list)


def _window_slope(t: list[int], x: list[float], start_ns: int, min_samples: int) -> float:
    """:func:`window_slopes`' slope of one window, in Python floats: the same IEEE operations
    in the same order (``np.bincount`` sums its weights one by one from 0.0, as these loops do;
    ``int - int`` then a float product is numpy's exact int64 difference cast and scaled), so
    the same bits (tests/sim/test_sim_fast_paths.py). One window of ~10 samples: numpy's
    unique/bincount machinery cost ~0.1 ms a close, the loops a few us."""
    n = len(t)
    ts = [(ti - start_ns) * 1e-9 for ti in t]
    st = 0.0
    sx = 0.0
    for a, b in zip(ts, x, strict=True):
        st += a
        sx += b
    t_mean = st / n
    x_mean = sx / n
    sxx = 0.0
    sxy = 0.0
    for a, b in zip(ts, x, strict=True):
        tc = a - t_mean
        sxx += tc * tc
        sxy += tc * (b - x_mean)
    if n >= min_samples and sxx > _MIN_SXX_S2:
        return sxy / sxx
    return math.nan


class SlipDetector:
    """Online slip detector for one finger and one channel (same results as the offline pair).

    Samples must arrive in time order across windows: a sample that falls in a window already
    closed raises ValueError (within the open window any order is accepted).
    """

    def __init__(
        self,
        finger: str,
        channel: str,
        window_s: float,
        threshold: float,
        min_samples: int,
        origin_ns: int,
        direction: SlipDirection = "both",
        confirm_windows: int = 0,
        confirm_slope: float = 0.0,
        strong_factor: float = 0.0,
        from_rest: bool = False,
    ) -> None:
        if min_samples < 2:
            raise ValueError("min_samples must be at least 2 (a slope needs two points)")
        self.finger = finger
        self.channel = channel
        self.window_s = window_s
        self.threshold = threshold
        self.min_samples = min_samples
        self.origin_ns = int(origin_ns)
        self.direction = direction
        self.confirm_windows = int(confirm_windows)
        self.confirm_slope = float(confirm_slope)
        self.strong_factor = float(strong_factor)
        self.from_rest = bool(from_rest)
        self._pending: list[tuple[SlipEvent, int]] = []
        """Slope changes waiting for confirmation: (the change as an event, windows still due)."""
        self._w = window_ns(window_s)
        self._open: _Window | None = None
        # from_rest: window 0 follows a virtual window -1 of slope 0 (the grip at rest).
        self._prev_k: int | None = -1 if self.from_rest else None
        self._prev_slope = 0.0 if self.from_rest else math.nan
        self._last_slope: float | None = None
        self._last_delta: float | None = None

    @property
    def last_slope(self) -> float | None:
        """Slope of the most recently closed window (NaN if it had too few samples)."""
        return self._last_slope

    @property
    def last_delta(self) -> float | None:
        """Slope change at the most recent comparison of consecutive windows."""
        return self._last_delta

    def push(self, t_ns: npt.ArrayLike, x: npt.ArrayLike) -> list[SlipEvent]:
        """Add samples; returns the slip events of every window these samples closed."""
        t = np.asarray(t_ns, dtype=np.int64)
        xv = np.asarray(x, dtype=np.float64)
        if t.ndim == 0:  # np.atleast_1d without its Python wrapper (7k calls a trial)
            t = t.reshape(1)
        if xv.ndim == 0:
            xv = xv.reshape(1)
        if t.shape != xv.shape:
            raise ValueError(f"t_ns and x differ in length: {t.shape[0]} vs {xv.shape[0]}")
        n = t.shape[0]
        if n == 0:
            return []
        if n == 1:
            return self.push_one(int(t[0]), float(xv[0]))
        events: list[SlipEvent] = []
        tl, xl = t.tolist(), xv.tolist()
        for kk, lo, hi in window_runs(t, self.origin_ns, self._w):
            if self._open is not None and kk < self._open.k:
                raise _out_of_order(f"{self.finger}/{self.channel}", tl[lo])
            if self._open is not None and kk > self._open.k:
                events.extend(self._close())
            if self._open is None:
                self._open = _Window(kk)
            self._open.t.extend(tl[lo:hi])
            self._open.x.extend(xl[lo:hi])
        return events

    def push_one(self, t_ns: int, x: float) -> list[SlipEvent]:
        """:meth:`push` of one sample given as Python numbers (the live case: one frame per
        finger per tick; the array path cost ~70 us a call, a third of a simulated trial's
        loop)."""
        kk = (t_ns - self.origin_ns) // self._w
        win = self._open
        if win is not None and kk == win.k:  # the open window: no close
            win.t.append(t_ns)
            win.x.append(x)
            return []
        if win is not None and kk < win.k:
            raise _out_of_order(f"{self.finger}/{self.channel}", t_ns)
        events = self._close() if win is not None else []
        self._open = _Window(kk, [t_ns], [x])
        return events

    def flush(self) -> list[SlipEvent]:
        """Close the open window now (end of a series); returns its slip events."""
        return self._close() if self._open is not None else []

    def _close(self) -> list[SlipEvent]:
        win = self._open
        assert win is not None
        self._open = None
        start = self.origin_ns + win.k * self._w
        slope = _window_slope(win.t, win.x, start, self.min_samples)
        events: list[SlipEvent] = []
        consecutive = self._prev_k is not None and win.k == self._prev_k + 1
        still: list[tuple[SlipEvent, int]] = []
        for ev, due in self._pending if consecutive else ():
            if _confirms(slope, ev.slope, self.confirm_slope, self.direction):
                if due == 1:
                    events.append(
                        dataclasses.replace(ev, stamp_ns=start + self._w, window_start_ns=start)
                    )
                else:
                    still.append((ev, due - 1))
        self._pending = still
        if consecutive:
            delta = slope - self._prev_slope
            if math.isfinite(delta):
                self._last_delta = delta
                if _is_slip(delta, slope, self.threshold, self.direction):
                    change = SlipEvent(
                        finger=self.finger,
                        channel=self.channel,
                        stamp_ns=start + self._w,
                        window_start_ns=start,
                        slope_prev=self._prev_slope,
                        slope=slope,
                        delta=delta,
                        strength=_strength(delta, self.threshold),
                    )
                    if self.confirm_windows > 0 and not _strong(
                        delta, self.threshold, self.strong_factor
                    ):
                        self._pending.append((change, self.confirm_windows))
                    else:
                        events.append(change)
        self._prev_k = win.k
        self._prev_slope = slope
        self._last_slope = slope
        return events

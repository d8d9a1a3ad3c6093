"""Slip slopes over a whole log: the detector's input signal, per-window slopes, slip events.

The slope maths and the event rule are the control core's (:func:`graspctl.control.slip.
window_slopes`, :func:`~graspctl.control.slip.slip_events`), so the offline analysis and the
live detector cannot disagree. The signal is the core's too: :func:`channel_signal` is the
vectorised form of :func:`graspctl.control.tare.channel_value` (built on the core's
:func:`~graspctl.control.tare.normalise`); a test checks the two give identical values, and
the replay (:mod:`graspctl.analysis.replay`) uses ``channel_value`` itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip import (
    SlipDirection,
    SlipEvent,
    SlopeWindows,
    slip_events,
    window_slopes,
)
from graspctl.control.tare import ELECTRODE_SIGN, PDC_SIGN, TareBaseline, normalise
from graspctl.frames import SHADOW_ABSENT_PDC
from graspctl.recording.reader import BioTacSeries

CHANNELS = ("pdc", "electrodes", "pac_energy")


def channel_signal(
    s: BioTacSeries,
    baseline: TareBaseline,
    channel: str,
    tare: TareParams,
    clip: bool = False,
    pdc_means_sensor: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """(stamps_ns, values): what channel_value gives frame by frame, for a whole series.

    Frames reporting the 'absent' PDC are dropped here (the live controller faults on them),
    unless ``pdc_means_sensor`` is False: an imported log whose metadata marks only the PDC
    channel absent (graspctl.importers.model), where the other channels are still data.
    """
    present = (s.pdc != SHADOW_ABSENT_PDC) | (not pdc_means_sensor and channel != "pdc")
    t = s.stamp_ns[present]
    if channel == "pdc":
        v = np.asarray(normalise(s.pdc[present].astype(np.float64), baseline.pdc_mean, PDC_SIGN,
                                 tare, clip), dtype=np.float64)  # fmt: skip
        return t, np.atleast_1d(v)
    if channel == "electrodes":
        e = s.electrodes[present].astype(np.float64)
        if e.shape[0] == 0:
            return t, np.zeros(0)
        v = np.asarray(normalise(e, baseline.electrodes_mean, ELECTRODE_SIGN, tare, clip))
        k = max(1, min(tare.electrode_top_k, v.shape[1]))
        # mean of the k largest per frame (the core's combination of the 24 electrodes)
        top = np.partition(v, v.shape[1] - k, axis=1)[:, -k:]
        return t, top.mean(axis=1)
    if channel == "pac_energy":
        counts = np.diff(s.pac_offsets)
        keep = present & (counts > 0)
        if not np.any(keep):
            return np.zeros(0, np.int64), np.zeros(0)
        if not np.isfinite(baseline.pac_mean):
            raise ValueError(f"BioTac {s.finger}: baseline has no PAC mean")
        d = s.pac.astype(np.float64) - baseline.pac_mean
        sq = d * d
        starts = s.pac_offsets[:-1]
        sums = np.add.reduceat(sq, starts[counts > 0]) if sq.size else np.zeros(0)
        energy = np.zeros(len(s))
        energy[counts > 0] = sums / counts[counts > 0]
        return s.stamp_ns[keep], energy[keep]
    raise ValueError(f"unknown slip channel {channel!r}; use one of {', '.join(CHANNELS)}")


@dataclass(frozen=True, eq=False)
class FingerSlopes:
    """Windows, slopes, their changes and the slip events of one finger and channel."""

    finger: str
    channel: str
    window_s: float
    threshold: float
    min_samples: int
    origin_ns: int
    windows: SlopeWindows
    delta: np.ndarray  # slope change from the previous window (NaN if not consecutive/fitted)
    events: list[SlipEvent]

    @property
    def n_windows(self) -> int:
        return len(self.windows)

    @property
    def n_too_few(self) -> int:
        """Windows reported but not fitted: fewer than min_samples samples."""
        return int(np.count_nonzero(self.windows.n < self.min_samples))

    def too_few_windows(self) -> list[tuple[int, int]]:
        """(window start ns, samples) of each window with too few samples to fit."""
        m = self.windows.n < self.min_samples
        return list(zip(self.windows.start_ns[m].tolist(), self.windows.n[m].tolist(), strict=True))


def finger_slopes(
    t_ns: np.ndarray,
    x: np.ndarray,
    *,
    finger: str,
    channel: str,
    window_s: float,
    threshold: float,
    min_samples: int,
    origin_ns: int = 0,
    direction: SlipDirection = "both",
    confirm_windows: int = 0,
    confirm_slope: float = 0.0,
    strong_factor: float = 0.0,
) -> FingerSlopes:
    """Windows, slope changes and slip events of one finger's signal, with the core's maths and
    event rule (``direction``: which changes count, control.slip.direction)."""
    w = window_slopes(t_ns, x, window_s, min_samples, origin_ns)
    delta = np.full(len(w), np.nan)
    if len(w) > 1:
        consecutive = np.diff(w.start_ns) == w.window_ns
        d = np.diff(w.slope)
        delta[1:] = np.where(consecutive, d, np.nan)
    ev = slip_events(
        w, threshold, finger, channel, window_s, direction, confirm_windows, confirm_slope,
        strong_factor,
    )  # fmt: skip
    return FingerSlopes(finger, channel, window_s, threshold, min_samples, origin_ns, w, delta, ev)


def cue_inputs(
    s: BioTacSeries,
    baseline: TareBaseline,
    sp: SlipParams,
    tare: TareParams,
    pdc_means_sensor: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What :func:`graspctl.control.slip_cues.frame_inputs` gives for a whole series, one row
    per frame: stamps, the scalar channel (NaN where a frame has none), the normalised electrode
    deformation per electrode, the frame's PAC energy (NaN without PAC). The same operations in
    the same order per value, so a cue detector fed these reports what it reports live (a test
    holds the two equal). Frames reporting the 'absent' PDC are dropped as in
    :func:`channel_signal` (``pdc_means_sensor``: see there)."""
    present = (s.pdc != SHADOW_ABSENT_PDC) | (not pdc_means_sensor and sp.channel != "pdc")
    idx = np.flatnonzero(present)
    t = s.stamp_ns[idx]
    vib = np.full(idx.shape[0], np.nan)
    if np.isfinite(baseline.pac_mean):
        for j, i in enumerate(idx.tolist()):
            lo, hi = int(s.pac_offsets[i]), int(s.pac_offsets[i + 1])
            if hi > lo:
                d = s.pac[lo:hi].astype(np.float64) - baseline.pac_mean
                vib[j] = float(np.mean(d * d))
    if sp.channel == "pac_energy":
        x = vib.copy()
    elif idx.size:
        tt, x = channel_signal(s, baseline, sp.channel, tare, sp.clip_signal, pdc_means_sensor)
        assert tt.shape == t.shape
    else:
        x = np.zeros(0)
    e = s.electrodes[idx].astype(np.float64)
    pattern = ELECTRODE_SIGN * (e - baseline.electrodes_mean) if e.ndim == 2 and e.shape[1] else e
    if pattern.ndim == 2 and pattern.shape[1]:
        pattern = pattern / tare.window_counts
    return t, x, pattern, vib

"""The material cue: how fast the slip slope changes while a finger holds the object.

The paper notes that soft objects' slopes change more slowly than hard ones'. The statistic
here is the *slope rate*: for consecutive fitted windows in which the finger is in contact
(the window's mean signal at or above the contact threshold ``tau``), ``|slope_k - slope_(k-1)|
/ window_s``, in signal units per second squared; per finger we report its median (robust to
the few windows that straddle a slip) and the count of windows used, and per trial the median
over all contact window pairs of all fingers. A soft object spreads the load over time, so
its slopes drift; a hard one transmits every change at once, so its slope changes are larger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from graspctl.analysis.slopes import FingerSlopes


@dataclass(frozen=True)
class SlopeRate:
    finger: str
    median_rate: float  # NaN if no contact window pairs
    n_pairs: int


def window_means(fs: FingerSlopes, t_ns: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Mean signal of each of ``fs``'s windows."""
    w = fs.windows
    if len(w) == 0:
        return np.zeros(0)
    k = np.floor_divide(t_ns - np.int64(fs.origin_ns), np.int64(w.window_ns))
    starts = np.int64(fs.origin_ns) + k * np.int64(w.window_ns)
    idx = np.searchsorted(w.start_ns, starts)
    sums = np.bincount(idx, weights=x, minlength=len(w))[: len(w)]
    return sums / np.maximum(w.n, 1)


def slope_rate(
    fs: FingerSlopes,
    t_ns: np.ndarray,
    x: np.ndarray,
    tau: float,
    span: tuple[int, int] | None = None,
) -> tuple[SlopeRate, np.ndarray]:
    """Per-finger slope rate over contact windows (optionally within ``span`` [t0, t1))."""
    means = window_means(fs, t_ns, x)
    contact = means >= tau
    if span is not None:
        contact &= (fs.windows.start_ns >= span[0]) & (fs.windows.start_ns < span[1])
    both = np.zeros(len(fs.windows), dtype=bool)
    both[1:] = contact[1:] & contact[:-1]
    d = fs.delta[both]
    d = np.abs(d[np.isfinite(d)]) / fs.window_s
    med = float(np.median(d)) if d.size else float("nan")
    return SlopeRate(fs.finger, med, int(d.size)), d

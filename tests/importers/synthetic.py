"""Synthetic BioTac recordings for the import tests: a tare, a slow press, then a slip.

PDC (counts) idles at 2540 for 1 s (the tare reads the first 50 frames), rises 100 counts over
1 s (0.5 S/s with the default 200-count window: slope changes of 0.5, under the default
threshold 1.0), holds, and at ``SLIP_S`` drops 100 counts in 0.1 s (-5 S/s): the slip. The four
electrodes under the contact fall by the same counts (they fall under pressure), the others stay.
A +-1 count dither keeps the signal from being flat.
"""

from __future__ import annotations

import numpy as np

RATE_HZ = 100.0
DURATION_S = 4.0
SLIP_S = 3.0
IDLE_PDC = 2540
ELECTRODE_IDLE = 3000


def pdc_counts(slip: bool = True, n: int | None = None) -> np.ndarray:
    n = n or int(DURATION_S * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    press = np.clip(t - 1.0, 0.0, 1.0) * 100.0
    drop = np.clip((t - SLIP_S) / 0.1, 0.0, 1.0) * 100.0 if slip else 0.0
    dither = np.where(np.arange(n) % 2 == 0, 1, -1)
    return np.round(IDLE_PDC + press - drop + dither).astype(np.int64)


def electrodes(pdc: np.ndarray) -> np.ndarray:
    """(N, 24): electrodes 3-6 fall by PDC's rise above idle; the rest stay at idle (+ dither)."""
    n = pdc.shape[0]
    e = np.full((n, 24), ELECTRODE_IDLE, np.int64) + np.where(np.arange(n) % 2 == 0, 1, -1)[:, None]
    e[:, 2:6] -= (pdc - IDLE_PDC)[:, None]
    return e


def pac_samples(n: int, k: int = 20) -> np.ndarray:
    rng = np.random.default_rng(0)
    return (2048 + rng.integers(-3, 4, size=(n, k))).astype(np.int64)

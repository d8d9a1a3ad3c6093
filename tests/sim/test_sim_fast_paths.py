"""The simulated trial's scalar fast paths give the reference paths' numbers, bit for bit.

The trial loop's speed work (issue 14 item 5) replaced numpy calls on one value or one short
window by Python arithmetic in the same IEEE order. Each path is checked here against the
numpy code it replaces, on random inputs drawn from a seed chosen per run (printed on failure).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from graspctl.control.slip import SlipDetector, _window_slope, slip_events, window_slopes

SEED = int(np.random.default_rng().integers(2**32))


@pytest.fixture
def rng() -> np.random.Generator:
    print(f"seed {SEED}")
    return np.random.default_rng(SEED)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_window_slope_is_window_slopes_bit_for_bit(rng: np.random.Generator) -> None:
    w = 100_000_000
    for trial in range(400):
        n = int(rng.integers(1, 25))
        origin = int(rng.integers(0, 2**40)) if trial % 2 else 0
        k = int(rng.integers(0, 2**20))
        start = origin + k * w
        if trial % 7 == 0:  # every stamp equal: not fitted
            t = np.full(n, start + int(rng.integers(0, w)), dtype=np.int64)
        else:
            t = start + rng.integers(0, w, n).astype(np.int64)
        x = rng.normal(0.0, 10.0 ** rng.uniform(-6, 3), n)
        if trial % 11 == 0:
            x[rng.integers(0, n)] = math.nan
        for min_samples in (2, 3, 8):
            ref = float(window_slopes(t, x, 0.1, min_samples, origin).slope[0])
            got = _window_slope(t.tolist(), x.tolist(), start, min_samples)
            assert _same(ref, got), (trial, n, min_samples, ref, got)


def test_live_detector_equals_offline_rule(rng: np.random.Generator) -> None:
    """One sample at a time (push_one) and in chunks (push) give the offline rule's events."""
    origin = int(rng.integers(0, 10**12))
    n = 600
    t = origin + np.cumsum(rng.integers(5_000_000, 15_000_000, n)).astype(np.int64)
    # a ramp with kinks and noise: several slope changes beyond the threshold
    x = np.cumsum(rng.normal(0.0, 0.02, n) + np.repeat(rng.normal(0.0, 0.05, n // 50), 50))
    for direction, confirm in (("both", 0), ("falling", 1)):
        offline = slip_events(
            window_slopes(t, x, 0.1, 3, origin), 0.5, "ff", "pdc", 0.1, direction, confirm, 0.1
        )
        one = SlipDetector("ff", "pdc", 0.1, 0.5, 3, origin, direction, confirm, 0.1)  # type: ignore[arg-type]
        chunked = SlipDetector("ff", "pdc", 0.1, 0.5, 3, origin, direction, confirm, 0.1)  # type: ignore[arg-type]
        got_one = [e for ti, xi in zip(t.tolist(), x.tolist(), strict=True)
                   for e in one.push_one(ti, xi)]  # fmt: skip
        got_chunked = []
        cuts = np.sort(rng.integers(0, n, 40))
        for a, b in zip([0, *cuts], [*cuts, n], strict=True):
            got_chunked += chunked.push(t[a:b], x[a:b])
        # the offline rule also judges the last window, which the live one never closes
        last_start = origin + ((int(t[-1]) - origin) // 100_000_000) * 100_000_000
        expect = [e for e in offline if e.window_start_ns != last_start]
        assert expect, "the series should hold slip events"
        assert got_one == expect
        assert got_chunked == expect
        assert one.last_slope == chunked.last_slope


def test_push_one_refuses_a_closed_window() -> None:
    det = SlipDetector("ff", "pdc", 0.1, 0.5, 3, 0)
    det.push_one(250_000_000, 1.0)
    with pytest.raises(ValueError, match="already closed"):
        det.push_one(150_000_000, 1.0)

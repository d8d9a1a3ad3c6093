"""Slip detection: windowed least-squares slopes by timestamp, offline and online."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.control.slip import SlipDetector, slip_events, window_ns, window_slopes

MS = 1_000_000


def test_ramp_hand_computed() -> None:
    t = np.arange(0, 1000 * MS, 10 * MS)  # 100 Hz, 10 samples per 100 ms window
    x = 2.0 + 3.0 * t * 1e-9
    w = window_slopes(t, x, 0.1, 3)
    assert list(w.start_ns) == [k * 100 * MS for k in range(10)]
    assert list(w.n) == [10] * 10
    assert np.allclose(w.slope, 3.0, rtol=1e-12)
    assert list(w.end_ns) == [(k + 1) * 100 * MS for k in range(10)]
    assert slip_events(w, 0.1, "ff", "pdc", 0.1) == []


def test_slope_change_gives_one_event_at_window_end() -> None:
    t = np.arange(0, 600 * MS, 10 * MS)
    ts = t * 1e-9
    x = np.where(ts < 0.3, 1.0 * ts, 0.3 + 6.0 * (ts - 0.3))  # slope 1 -> 6 at 300 ms
    w = window_slopes(t, x, 0.1, 3)
    ev = slip_events(w, 2.0, "ff", "pdc", 0.1)
    assert len(ev) == 1
    e = ev[0]
    assert (e.finger, e.channel) == ("ff", "pdc")
    assert e.window_start_ns == 300 * MS and e.stamp_ns == 400 * MS
    assert e.slope_prev == pytest.approx(1.0) and e.slope == pytest.approx(6.0)
    assert e.delta == pytest.approx(5.0)
    # Below threshold: nothing; a negative change counts by magnitude.
    assert slip_events(w, 5.5, "ff", "pdc", 0.1) == []
    w2 = window_slopes(t, -x, 0.1, 3)
    assert slip_events(w2, 2.0, "ff", "pdc", 0.1)[0].delta == pytest.approx(-5.0)


def test_too_few_samples_is_nan_and_breaks_comparison() -> None:
    t = np.array([0, 10, 20, 30, 100, 110, 200, 210, 220, 230]) * MS
    x = np.array([0, 1, 2, 3, 50, 0, 0, 0, 0, 0], dtype=float)
    w = window_slopes(t, x, 0.1, 3)
    assert list(w.n) == [4, 2, 4]
    assert np.isfinite(w.slope[0]) and np.isnan(w.slope[1]) and w.slope[2] == 0.0
    assert slip_events(w, 0.0, "ff", "pdc", 0.1) == []  # k=1 NaN: no pair is compared


def test_gap_breaks_comparison() -> None:
    t = np.r_[np.arange(0, 100, 10), np.arange(300, 400, 10)] * MS
    x = np.r_[np.zeros(10), np.arange(10.0)]
    w = window_slopes(t, x, 0.1, 3)
    assert list(w.start_ns) == [0, 300 * MS]
    assert slip_events(w, 0.0, "ff", "pdc", 0.1) == []


def test_same_timestamps_is_nan() -> None:
    w = window_slopes(np.array([5, 5, 5]), np.array([1.0, 2.0, 3.0]), 0.1, 2)
    assert np.isnan(w.slope[0]) and w.n[0] == 3


def test_origin_and_samples_before_it() -> None:
    t = np.array([-50, -40, -30, 50, 60, 70, 150, 160]) * MS + 1_000 * MS
    x = np.arange(8.0)
    w = window_slopes(t, x, 0.1, 2, origin_ns=1_000 * MS)
    assert list(w.start_ns) == [900 * MS, 1000 * MS, 1100 * MS]
    assert list(w.n) == [3, 3, 2]


def test_irregular_pdc_rates_exact_on_lines() -> None:
    """7-10 PDC samples per 100 ms, jittered stamps: a line still gives its slope exactly."""
    rng = np.random.default_rng(1)
    stamps = []
    for k in range(50):
        n = int(rng.integers(7, 11))
        stamps.append(k * 100 * MS + np.sort(rng.choice(100 * MS, n, replace=False)))
    t = np.concatenate(stamps)
    slopes = rng.uniform(-5, 5, 50)
    kk = t // (100 * MS)
    x = 2540.0 + slopes[kk] * (t * 1e-9)
    w = window_slopes(t, x, 0.1, 3)
    assert np.all((w.n >= 7) & (w.n <= 10))
    assert np.allclose(w.slope, slopes, rtol=1e-9, atol=1e-9)


def test_pac_rate_windows() -> None:
    """~200 PAC samples per 100 ms at 2 kHz: counts and slopes by timestamp."""
    t = np.arange(0, 2_000 * MS, 500_000)  # 2 kHz
    x = 2048.0 + 40.0 * t * 1e-9
    w = window_slopes(t, x, 0.1, 3)
    assert np.all(w.n == 200)
    assert np.allclose(w.slope, 40.0, rtol=1e-9)


def _exact_slope(t: np.ndarray, x: np.ndarray) -> float:
    tf = [Fraction(int(v)) for v in t]
    xf = [Fraction(float(v)) for v in x]
    tm = sum(tf) / len(tf)
    xm = sum(xf) / len(xf)
    num = sum((a - tm) * (b - xm) for a, b in zip(tf, xf, strict=True))
    den = sum((a - tm) ** 2 for a in tf)
    return float(num / den * 10**9)


def test_hour_long_series_stays_exact() -> None:
    """1 h at 100 Hz with a large offset (cumulative sums gave 5-8 % error, docs/method.md 7)."""
    rng = np.random.default_rng(7)
    n = 3600 * 100
    t = np.arange(n, dtype=np.int64) * 10 * MS + rng.integers(-2 * MS, 2 * MS, n)
    ts = t * 1e-9
    x = 2540.0 + 0.02 * ts + 30.0 * np.sin(ts * 1.3) + rng.normal(0, 2.0, n)
    w = window_slopes(t, x, 0.1, 3)
    assert len(w) == 36_000
    for k in (0, 1, 17_999, 35_998, 35_999):
        sel = (t >= w.start_ns[k]) & (t < w.start_ns[k] + 100 * MS)
        ref = _exact_slope(t[sel], x[sel])
        assert w.slope[k] == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_online_matches_offline_simple() -> None:
    t = np.arange(0, 600 * MS, 10 * MS)
    ts = t * 1e-9
    x = np.where(ts < 0.3, ts, 0.3 + 6.0 * (ts - 0.3))
    det = SlipDetector("ff", "pdc", 0.1, 2.0, 3, 0)
    got = []
    for a, b in zip(t, x, strict=True):
        got += det.push(int(a), float(b))
    assert len(got) == 1 and got[0].stamp_ns == 400 * MS
    assert det.last_slope == pytest.approx(6.0)  # window [400, 500) closed by the sample at 500
    assert det.last_delta == pytest.approx(0.0, abs=1e-9)
    got += det.flush()
    assert got == slip_events(window_slopes(t, x, 0.1, 3), 2.0, "ff", "pdc", 0.1)


def test_online_rejects_sample_in_closed_window() -> None:
    det = SlipDetector("ff", "pdc", 0.1, 1.0, 2, 0)
    det.push(np.array([0, 10 * MS, 150 * MS]), np.zeros(3))
    det.push(120 * MS, 1.0)  # same open window, earlier stamp: accepted
    with pytest.raises(ValueError):
        det.push(50 * MS, 0.0)


@settings(max_examples=80, deadline=None)
@given(
    gaps=st.lists(st.integers(1, 60 * MS), min_size=0, max_size=120),
    xs=st.lists(st.floats(-1e4, 1e4), min_size=120, max_size=120),
    cuts=st.lists(st.integers(0, 120), max_size=10),
    window_ms=st.sampled_from([20, 50, 100]),
    min_samples=st.integers(2, 5),
    threshold=st.floats(0, 50),
    origin=st.integers(-200 * MS, 200 * MS),
)
def test_online_equals_offline(
    gaps: list[int],
    xs: list[float],
    cuts: list[int],
    window_ms: int,
    min_samples: int,
    threshold: float,
    origin: int,
) -> None:
    t = np.cumsum(np.r_[0, gaps]).astype(np.int64)
    x = np.asarray(xs[: t.shape[0]], dtype=float)
    ws = window_ms / 1000
    off = window_slopes(t, x, ws, min_samples, origin)
    want = slip_events(off, threshold, "mf", "pac_energy", ws)
    det = SlipDetector("mf", "pac_energy", ws, threshold, min_samples, origin)
    got = []
    bounds = sorted({0, *(c for c in cuts if c <= t.shape[0]), t.shape[0]})
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        got += det.push(t[lo:hi], x[lo:hi])
    got += det.flush()
    assert got == want
    if len(off):
        last = det.last_slope
        assert last is not None
        assert (np.isnan(last) and np.isnan(off.slope[-1])) or last == off.slope[-1]


def test_window_ns_and_bad_args() -> None:
    assert window_ns(0.1) == 100 * MS
    with pytest.raises(ValueError):
        window_ns(0.0)
    with pytest.raises(ValueError):
        window_slopes(np.array([1, 2]), np.array([1.0]), 0.1, 3)
    with pytest.raises(ValueError):
        window_slopes(np.array([1, 2]), np.array([1.0, 2.0]), 0.1, 1)
    w = window_slopes(np.array([], dtype=np.int64), np.array([]), 0.1, 3)
    assert len(w) == 0 and slip_events(w, 0.1, "ff", "pdc", 0.1) == []


# -------------------------------------------------------------- direction-aware slip ---


def _ramp_then(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """100 Hz signal: flat 0.5 s, then 0.3 s of loading (rising 3 S/s) or release (falling)."""
    t = np.arange(80, dtype=np.int64) * 10_000_000
    x = np.full(80, 1.0)
    sign = 1.0 if kind == "load" else -1.0
    ramp = t >= 500_000_000
    x[ramp] += sign * 3.0 * (t[ramp] - 500_000_000) * 1e-9
    return t, x


@pytest.mark.parametrize("direction", ["both", "falling", "rising"])
def test_direction_online_matches_offline(direction: str) -> None:
    for kind in ("load", "release"):
        t, x = _ramp_then(kind)
        offline = slip_events(window_slopes(t, x, 0.1, 3), 1.0, "ff", "pdc", 0.1, direction)  # type: ignore[arg-type]
        det = SlipDetector("ff", "pdc", 0.1, 1.0, 3, 0, direction)  # type: ignore[arg-type]
        online = [e for i in range(t.shape[0]) for e in det.push(t[i : i + 1], x[i : i + 1])]
        online += det.flush()
        assert online == offline


def test_falling_separates_release_from_loading() -> None:
    def n_events(kind: str, direction: str) -> int:
        t, x = _ramp_then(kind)
        return len(slip_events(window_slopes(t, x, 0.1, 3), 1.0, "ff", "pdc", 0.1, direction))  # type: ignore[arg-type]

    assert n_events("load", "both") >= 1  # the paper's rule alarms on loading
    assert n_events("load", "falling") == 0
    assert n_events("release", "falling") >= 1  # a release (slip) still alarms
    assert n_events("release", "rising") == 0


# --------------------------------------------------------------- confirmed slip events ---


def _settle_or_slide(kind: str, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """100 Hz, noisy: flat 0.5 s, then a one-window dip (a grip settling: falls 3 S/s for
    0.1 s, then level), a slide (falls 3 S/s for 0.4 s) or a jump (a finger released by a
    sudden slide: falls 60 S/s for 30 ms, then level)."""
    t = np.arange(120, dtype=np.int64) * 10_000_000
    s = (t - 500_000_000) * 1e-9
    if kind == "jump":
        x = 2.0 - 60.0 * np.clip(s, 0.0, 0.03)
    else:
        span = 0.1 if kind == "settle" else 0.4
        x = 2.0 - 3.0 * np.clip(s, 0.0, span)
    x += np.random.default_rng(seed).normal(0.0, 0.003, t.shape[0])
    return t, x


def _events(
    t: np.ndarray, x: np.ndarray, confirm: int, online: bool, strong: float = 0.0
) -> list[object]:
    if not online:
        w = window_slopes(t, x, 0.1, 3)
        return list(slip_events(w, 1.0, "ff", "pdc", 0.1, "falling", confirm, 1.0, strong))
    det = SlipDetector("ff", "pdc", 0.1, 1.0, 3, 0, "falling", confirm, 1.0, strong)
    out = [e for i in range(t.shape[0]) for e in det.push(t[i : i + 1], x[i : i + 1])]
    return out + det.flush()


def test_confirmation_drops_a_settling_kink_and_keeps_a_slide() -> None:
    for seed in range(5):
        settle, slide = _settle_or_slide("settle", seed), _settle_or_slide("slide", seed)
        assert len(_events(*settle, 0, False)) == 1  # the one-comparison rule alarms on both
        assert len(_events(*slide, 0, False)) == 1
        assert _events(*settle, 1, False) == []
        (ev,) = _events(*slide, 1, False)
        assert ev.window_start_ns == 600_000_000  # type: ignore[attr-defined]  # a window later
        assert ev.slope < -1.0  # type: ignore[attr-defined]  # the change's own slopes kept


@pytest.mark.parametrize("confirm", [0, 1, 2, 3])
@pytest.mark.parametrize("strong", [0.0, 2.0, 12.0])
def test_confirmation_online_matches_offline(confirm: int, strong: float) -> None:
    for kind in ("settle", "slide", "jump"):
        for seed in range(3):
            t, x = _settle_or_slide(kind, seed)
            assert _events(t, x, confirm, True, strong) == _events(t, x, confirm, False, strong)


def test_a_strong_release_needs_no_confirmation() -> None:
    for seed in range(5):
        t, x = _settle_or_slide("jump", seed)  # falls 1.8 within one window, then rests
        assert _events(t, x, 1, False) == []  # the confirmation misses it
        (ev,) = _events(t, x, 1, False, strong=12.0)
        assert ev.window_start_ns == 500_000_000  # type: ignore[attr-defined]  # its own window
        # the settling kink (a 3 S/s change) stays below 12 thresholds: still rejected
        assert _events(*_settle_or_slide("settle", seed), 1, False, strong=12.0) == []

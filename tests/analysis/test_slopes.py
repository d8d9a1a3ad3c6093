"""Slopes against hand-computed ramps; too-few-sample windows reported, not fitted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
from graspctl.analysis.material import slope_rate
from graspctl.analysis.slopes import channel_signal, finger_slopes
from graspctl.control.params import TareParams
from graspctl.control.tare import HandBaseline, channel_value
from graspctl.recording.reader import open_log

NS = 1_000_000_000


def _slope_at(fs, t_s: float) -> float:  # noqa: ANN001
    i = int(np.flatnonzero(fs.windows.start_ns == round(t_s * NS))[0])
    return float(fs.windows.slope[i])


def test_ramps_give_the_hand_computed_slopes(slip_log: Path) -> None:
    a = analyze_log(slip_log, AnalyzeOptions(replay=False, score=False))
    fs = a.slopes[("ff", "pdc")]
    assert a.origin_ns == int(2.5 * NS)  # windows on the lift start's grid
    # contact ramp: +4 counts per 10 ms sample = 400 counts/s = 2.0 S/s (window 200 counts)
    for t in (1.5, 1.6, 1.7):
        assert _slope_at(fs, t) == pytest.approx(2.0, rel=1e-9)
    # plateau, then the slip: -300 counts/s = -1.5 S/s
    assert _slope_at(fs, 3.0) == pytest.approx(0.0, abs=1e-12)
    for t in (4.0, 4.1, 4.4):
        assert _slope_at(fs, t) == pytest.approx(-1.5, rel=1e-9)
    # the slope changes by 1.5 at both ends of the slip: two events per finger, threshold 0.5
    ev = [e for e in a.slip_events() if e.finger == "ff"]
    assert [(e.window_start_ns, round(e.delta, 9)) for e in ev] == [
        (int(4.0 * NS), -1.5),
        (int(4.5 * NS), 1.5),
    ]
    assert a.threshold == 0.5 and a.window_s == 0.1


def test_threshold_and_window_options(slip_log: Path) -> None:
    hi = analyze_log(slip_log, AnalyzeOptions(threshold=2.0, replay=False, score=False))
    assert hi.slip_events() == []
    w = analyze_log(slip_log, AnalyzeOptions(window_s=0.05, replay=False, score=False))
    fs = w.slopes[("ff", "pdc")]
    assert np.all(np.diff(fs.windows.start_ns) % int(0.05 * NS) == 0)
    assert _slope_at(fs, 4.05) == pytest.approx(-1.5, rel=1e-9)


def test_windows_with_too_few_samples_are_reported_not_fitted() -> None:
    t = np.array([0, 10, 20, 100, 110, 200, 210, 220], dtype=np.int64) * 1_000_000
    x = np.array([0.0, 1.0, 2.0, 5.0, 6.0, 1.0, 1.0, 1.0])
    fs = finger_slopes(t, x, finger="ff", channel="pdc", window_s=0.1, threshold=0.5,
                       min_samples=3)  # fmt: skip
    assert fs.windows.n.tolist() == [3, 2, 3]
    assert fs.windows.slope[0] == pytest.approx(100.0)
    assert np.isnan(fs.windows.slope[1])
    assert fs.too_few_windows() == [(100_000_000, 2)]
    assert fs.n_too_few == 1
    assert np.isnan(fs.delta[1]) and np.isnan(fs.delta[2])  # no fit, no comparison
    assert fs.events == []


def test_exact_an_hour_into_a_series() -> None:
    """No cumulative-sum drift: the same ramp gives the same slope at t = 1 h (docs/method.md 7)."""
    base = 3600 * NS
    t = base + np.arange(0, 100_000_000, 1_000_000, dtype=np.int64)
    x = 2540.0 + 0.37 * (t - base) / NS
    fs = finger_slopes(t, x, finger="ff", channel="pdc", window_s=0.1, threshold=1.0,
                       min_samples=3)  # fmt: skip
    assert fs.windows.slope[0] == pytest.approx(0.37, rel=1e-9)


def test_vectorised_signal_equals_the_cores_channel_value(drop_log: Path) -> None:
    tare = TareParams()
    with open_log(drop_log) as log:
        b = HandBaseline.from_dict(log.baseline())  # type: ignore[arg-type]
        s = log.biotac("mf")
        frames = list(s.frames())
    for ch in ("pdc", "electrodes", "pac_energy"):
        for clip in (False, True):
            t1, v1 = channel_signal(s, b["mf"], ch, tare, clip)
            t2, v2 = channel_value(frames, b["mf"], ch, tare, clip)  # type: ignore[arg-type]
            assert np.array_equal(t1, t2)
            np.testing.assert_allclose(v1, v2, rtol=1e-12, atol=0)


def test_slope_rate_uses_consecutive_contact_windows() -> None:
    t = (np.arange(40) * 10_000_000).astype(np.int64)
    x = np.r_[np.zeros(10), 0.5 + 0.1 * np.arange(10) * 0.01, 0.5 + 0.3 * np.arange(10) * 0.01,
              np.zeros(10)]  # fmt: skip
    fs = finger_slopes(t, x, finger="ff", channel="pdc", window_s=0.1, threshold=9.0,
                       min_samples=3)  # fmt: skip
    r, d = slope_rate(fs, t, x, tau=0.1)
    # contact windows 1 and 2 only: slopes 0.1 and 0.3 S/s -> |0.2| / 0.1 s = 2 S/s^2
    assert r.n_pairs == 1 and r.median_rate == pytest.approx(2.0)

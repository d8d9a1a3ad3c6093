"""Slip cue methods (graspctl.control.slip_cues): behaviour on constructed signals, online equal
to offline, the profile's validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.config import from_data
from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip import SlipDetector
from graspctl.control.slip_cues import CueDetector, FingerSlip, cue_events, frame_inputs
from graspctl.control.tare import TareBaseline, channel_value
from graspctl.errors import ProfileError
from graspctl.frames import BioTacFrame

MS = 1_000_000
T = np.arange(0, 2000 * MS, 10 * MS, dtype=np.int64)  # 100 Hz for 2 s
TS = T * 1e-9
X = np.linspace(-1.0, 1.0, 24)  # electrode positions along a line, in units of 10 mm


def _pattern(centre: np.ndarray, amp: np.ndarray) -> np.ndarray:
    """A contact's deformation over the electrodes: a bump of width 5 mm at ``centre``."""
    out: np.ndarray = amp[:, None] * np.exp(-((X[None, :] - centre[:, None]) ** 2) / 0.5)
    return out


def _p(**kw: object) -> SlipParams:
    return dataclasses.replace(SlipParams(), **kw)  # type: ignore[arg-type]


def test_pattern_shift_sees_a_slide_not_a_steady_grip() -> None:
    rng = np.random.default_rng(1)
    noise = rng.normal(0, 5 / 200, (T.size, 24))  # ~5 counts of electrode noise, normalised
    amp = np.ones(T.size)
    still = _pattern(np.zeros(T.size), amp) + noise
    # slide 4 mm at 20 mm/s from 1.0 s: the bump moves over the electrodes
    centre = np.clip(TS - 1.0, 0, 0.2) * 2.0
    slide = _pattern(centre, amp) + noise
    sp = _p(method="pattern_shift", pattern_threshold=2.0)
    x = np.full(T.size, np.nan)
    assert cue_events(T, x, still, None, finger="ff", params=sp, origin_ns=0) == []
    ev = cue_events(T, x, slide, None, finger="ff", params=sp, origin_ns=0)
    assert ev and all(1000 * MS <= e.window_start_ns < 1300 * MS for e in ev)
    assert all(e.channel == "electrodes" and e.strength == pytest.approx(e.delta / 2.0)
               for e in ev)  # fmt: skip


def test_vibration_fires_on_energy_and_never_without_pac() -> None:
    v = np.where((TS >= 1.0) & (TS < 1.1), 1e6, 50.0)
    sp = _p(method="vibration", vibration_threshold=3e5)
    x = np.zeros(T.size)
    ev = cue_events(T, x, None, v, finger="th", params=sp, origin_ns=0)
    assert [e.window_start_ns for e in ev] == [1000 * MS]
    assert ev[0].channel == "pac_energy" and ev[0].strength == pytest.approx(1e6 / 3e5)
    none = np.full(T.size, np.nan)  # frames without PAC samples
    assert cue_events(T, x, None, none, finger="th", params=sp, origin_ns=0) == []


def test_load_compensation_judges_the_relative_release() -> None:
    """The same 30 %/s release from a grip at level 1 and at level 4: the paper's slope change
    is four times larger at the firm grip, the load-compensated one is the same."""
    release = np.where(TS < 1.0, 1.0, 1.0 - 0.3 * (TS - 1.0))
    common = dict(direction="falling", confirm_windows=0, load_floor=0.1)
    slope = _p(method="slope", threshold=0.5, **common)
    comp = _p(method="load_compensated", threshold=0.2, **common)
    found = {}
    for level in (1.0, 4.0):
        x = level * release
        det = SlipDetector("ff", "pdc", 0.1, slope.threshold, 3, 0, "falling")
        n_slope = len(det.push(T, x))
        n_comp = len(cue_events(T, x, None, None, finger="ff", params=comp, origin_ns=0))
        found[level] = (n_slope, n_comp)
    assert found[1.0] == (0, 1) and found[4.0] == (1, 1)


def test_fusion_needs_its_votes_among_the_cues_with_data() -> None:
    v = np.where((TS >= 1.0) & (TS < 1.1), 1e6, 50.0)  # vibration fires at 1.0-1.1 s only
    still = _pattern(np.zeros(T.size), np.ones(T.size))
    x = np.ones(T.size)  # flat contact level: the slope cue never fires
    sp = _p(method="fusion", fusion_votes=2, vibration_threshold=3e5, pattern_threshold=2.0)
    assert cue_events(T, x, still, v, finger="ff", params=sp, origin_ns=0) == []
    # the same vibration with the pattern moving at the same time: two votes
    moving = _pattern(np.clip(TS - 1.0, 0, 0.1) * 4.0, np.ones(T.size))
    ev = cue_events(T, x, moving, v, finger="ff", params=sp, origin_ns=0)
    assert [e.window_start_ns for e in ev] == [1000 * MS] and ev[0].delta == 2.0
    # no electrodes, no PDC slope to compare (NaN): vibration alone is all there is, and fires
    nan = np.full(T.size, np.nan)
    ev = cue_events(T, nan, None, v, finger="ff", params=sp, origin_ns=0)
    assert [e.window_start_ns for e in ev] == [1000 * MS]


def test_confirmation_drops_a_one_window_spike() -> None:
    spike = np.where((TS >= 1.0) & (TS < 1.1), 1e6, 50.0)
    long = np.where((TS >= 1.0) & (TS < 1.3), 1e6, 50.0)
    sp = _p(method="vibration", vibration_threshold=3e5, confirm_windows=1)
    x = np.zeros(T.size)
    assert cue_events(T, x, None, spike, finger="ff", params=sp, origin_ns=0) == []
    ev = cue_events(T, x, None, long, finger="ff", params=sp, origin_ns=0)
    # the change at [1.0, 1.1) confirmed by [1.1, 1.2), and [1.1, 1.2) by [1.2, 1.3)
    assert [e.window_start_ns for e in ev] == [1100 * MS, 1200 * MS]


@settings(max_examples=25, deadline=None)
@given(
    method=st.sampled_from(["load_compensated", "pattern_shift", "vibration", "fusion"]),
    confirm=st.integers(0, 2),
    seed=st.integers(0, 10_000),
    chunk=st.integers(1, 40),
)
def test_online_in_any_chunks_equals_one_push(method: str, confirm: int, seed: int,
                                              chunk: int) -> None:  # fmt: skip
    rng = np.random.default_rng(seed)
    n = 150
    t = np.cumsum(rng.integers(5 * MS, 15 * MS, n)).astype(np.int64)
    x = np.cumsum(rng.normal(0, 0.05, n)) + 1.0
    p = np.cumsum(rng.normal(0, 0.05, (n, 24)), axis=0)
    v = np.where(rng.random(n) < 0.2, np.nan, rng.exponential(2e5, n))
    sp = _p(method=method, confirm_windows=confirm, threshold=0.5, pattern_threshold=3.0,
            vibration_threshold=3e5, direction="falling", confirm_slope=0.1)  # fmt: skip
    want = cue_events(t, x, p, v, finger="mf", params=sp, origin_ns=int(t[0]) - 3 * MS)
    det = CueDetector("mf", sp, int(t[0]) - 3 * MS)
    got = []
    for i in range(0, n, chunk):
        got += det.push(t[i : i + chunk], x[i : i + chunk], p[i : i + chunk], v[i : i + chunk])
    assert got == want


def _frames(n: int, seed: int) -> tuple[list[BioTacFrame], TareBaseline]:
    rng = np.random.default_rng(seed)
    base_e = rng.uniform(2800, 3700, 24)
    frames = []
    for i in range(n):
        press = 300 * max(0.0, math.sin(i / 40))
        e = (base_e - press * rng.random(24)).astype(np.int32)
        pac = rng.integers(2040, 2060, 20 if i % 7 else 0).astype(np.int32)
        frames.append(BioTacFrame("ff", i * 10 * MS, int(2540 + press), 2500, 2000, e, pac,
                                  i * 10 * MS - 9 * MS, 2000.0))  # fmt: skip
    b = TareBaseline("ff", 2540.0, 1.0, base_e, np.ones(24), 2050.0, 2500.0, 50)
    return frames, b


def test_finger_slip_slope_is_the_papers_detector() -> None:
    frames, b = _frames(300, 3)
    tare = TareParams()
    sp = _p(method="slope", threshold=0.5)
    fs = FingerSlip("ff", sp, tare, b, 0)
    got = [e for fr in frames for e in fs.push_frames(fr)]
    det = SlipDetector("ff", "pdc", 0.1, 0.5, 3, 0)
    want = det.push(*channel_value(frames, b, "pdc", tare))
    assert got == want and got


def test_finger_slip_cue_methods_one_frame_at_a_time_equal_all_at_once() -> None:
    frames, b = _frames(300, 4)
    tare = TareParams()
    for method in ("pattern_shift", "vibration", "fusion", "load_compensated"):
        sp = _p(method=method, pattern_threshold=1.0, vibration_threshold=60.0, threshold=0.3)
        live = FingerSlip("ff", sp, tare, b, 0)
        got = [e for fr in frames for e in live.push_frames(fr)]
        t, x, p, v = frame_inputs(frames, b, tare, sp)
        assert got == cue_events(t, x, p, v, finger="ff", params=sp, origin_ns=0)
        assert np.isnan(v[0]) and np.isfinite(v[1])  # frame 0 carried no PAC samples


def test_profile_rejects_load_compensation_on_pac_energy() -> None:
    with pytest.raises(ProfileError, match="load_compensated"):
        from_data(SlipParams, {"method": "load_compensated", "channel": "pac_energy"}, "x.yaml")
    with pytest.raises(ProfileError):
        from_data(SlipParams, {"method": "edge"}, "x.yaml")
    assert from_data(SlipParams, {"method": "fusion"}, "x.yaml").fusion_votes == 2

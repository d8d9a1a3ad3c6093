"""PAC ringing cue (graspctl.control.slip_ringing): what rings and what does not, the dose, the
merge with the method's events, live equal to the replay of a log's series."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.analysis.replay import Watch, _detect_watch
from graspctl.config import from_data
from graspctl.control.params import SlipMethod, SlipParams, TareParams
from graspctl.control.slip import SlipEvent
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.slip_ringing import (
    CHANNEL,
    RingingDetector,
    first_per_window,
    frame_ringing,
    merge_events,
    pac_ringing,
)
from graspctl.control.tare import HandBaseline, TareBaseline
from graspctl.errors import ProfileError
from graspctl.frames import BioTacFrame
from graspctl.recording.series import BioTacSeries

MS = 1_000_000
RATE = 2000.0
N_PAC = 20  # 2 kHz PAC against 100 Hz frames
FLOOR = 100.0
DOSE = 1e4


def _pac_frames(pac: np.ndarray, pdc: np.ndarray | None = None, seed: int = 0) -> list[BioTacFrame]:
    """100 Hz frames carrying consecutive 20-sample slices of ``pac`` (2 kHz)."""
    rng = np.random.default_rng(seed)
    n = pac.shape[0] // N_PAC
    e = rng.integers(3000, 3100, 24).astype(np.int32)
    out = []
    for i in range(n):
        stamp = (i + 1) * 10 * MS
        p = int(2540 if pdc is None else pdc[i])
        sl = np.clip(np.round(pac[i * N_PAC : (i + 1) * N_PAC]), 0, 4095).astype(np.int32)
        out.append(BioTacFrame("ff", stamp, p, 2500, 2000, e, sl, stamp - 10 * MS, RATE))
    return out


def _still(n_frames: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return 2048.0 + rng.normal(0.0, 2.0, n_frames * N_PAC)  # ~2 counts of PAC noise


def _burst(pac: np.ndarray, t0_s: float, dur_s: float, rms: float, seed: int = 1) -> np.ndarray:
    """Add stick-slip vibration: white noise of ``rms`` counts (mostly above 60 Hz)."""
    rng = np.random.default_rng(seed)
    out = pac.copy()
    i0, i1 = int(t0_s * RATE), int((t0_s + dur_s) * RATE)
    out[i0:i1] += rng.normal(0.0, rms, i1 - i0)
    return out


def _events(frames: list[BioTacFrame], floor: float = FLOOR, dose: float = DOSE) -> list[SlipEvent]:
    det = RingingDetector("ff", 0.1, floor, dose, 0)
    return det.push_frames(frames) + det.flush()


def test_noise_and_a_pressure_swing_do_not_ring_a_slide_does() -> None:
    n = 200  # 2 s
    assert _events(_pac_frames(_still(n))) == []
    # a finger taking 3 N more load: the fluid pressure climbs ~800 counts through the skin's
    # 20 ms lag and decays (PAC is AC-coupled) -- raw PAC energy reads ~1e5 counts^2 here
    t = np.arange(n * N_PAC) / RATE
    swing = np.where(t >= 1.0, 800.0 * np.exp(-(t - 1.0) / 0.02) * (1 - np.exp(-(t - 1.0) / 0.005)),
                     0.0)  # fmt: skip
    frames = _pac_frames(_still(n) + swing)
    raw = [float(np.mean((f.pac - 2048.0) ** 2)) for f in frames]
    assert max(raw) > 3e4  # the ``vibration`` method's energy sees it
    assert _events(frames) == []
    # 80 ms of stick-slip vibration at 300 counts rms from 1.01 s (~1.8e5 counts^2 a frame,
    # 1.8e3 counts^2 s): the dose is reached in its 6th frame, in window [1.0, 1.1)
    ev = _events(_pac_frames(_burst(_still(n), 1.01, 0.08, 300.0)))
    assert [e.window_start_ns for e in ev] == [1000 * MS]
    assert ev[0].channel == CHANNEL and ev[0].stamp_ns == 1100 * MS
    assert ev[0].delta >= DOSE and ev[0].strength == pytest.approx(ev[0].delta / DOSE)


def test_the_dose_separates_a_twitch_from_a_slide() -> None:
    n = 200
    # the same ringing, 20 ms and 120 ms long: energy ~2 * 150^2 = 4.5e4 a frame, 450 counts^2 s
    # per 10 ms frame; 1e4 needs ~22 frames of it
    short = _events(_pac_frames(_burst(_still(n), 1.0, 0.02, 150.0)), dose=2e3)
    long = _events(_pac_frames(_burst(_still(n), 1.0, 0.12, 150.0)), dose=2e3)
    assert short == [] and len(long) == 1
    # once per run: a slide ringing on for 600 ms fires once; a pause, then a second slide, again
    one = _events(_pac_frames(_burst(_still(n), 0.5, 0.6, 150.0)), dose=2e3)
    assert len(one) == 1
    pac = _burst(_burst(_still(n), 0.5, 0.2, 150.0, seed=2), 1.2, 0.2, 150.0, seed=3)
    two = _events(_pac_frames(pac), dose=2e3)
    assert [e.window_start_ns for e in two] == [500 * MS, 1200 * MS]


def test_no_pac_never_rings() -> None:
    e = np.zeros(24, dtype=np.int32)
    fr = BioTacFrame("ff", 10 * MS, 2540, 2500, 2000, e, np.zeros(0, np.int32), 0, RATE)
    energy, span = frame_ringing(fr)
    assert np.isnan(energy) and span == 0.0
    det = RingingDetector("ff", 0.1, 0.0, 1e-9, 0)  # even a zero floor and a tiny dose
    assert det.push_frames([dataclasses.replace(fr, stamp_ns=i * 10 * MS) for i in range(50)]) == []
    assert pac_ringing(np.array([5, 9], np.int32), RATE) == (16.0, 2 / RATE)


def test_merge_keeps_one_event_per_window() -> None:
    a = SlipEvent("ff", "pdc", 200, 100, -0.1, -1.5, -1.4, 1.4)
    b = SlipEvent("ff", CHANNEL, 200, 100, float("nan"), float("nan"), 2e4, 2.0)
    c = SlipEvent("ff", CHANNEL, 400, 300, float("nan"), float("nan"), 2e4, 2.0)
    assert merge_events([a], [b, c]) == [a, c]
    assert merge_events([], [c, b]) == [b, c]


def _key(e: SlipEvent) -> tuple[str, ...]:
    """Every field, NaN equal to NaN (a ringing event has no slope)."""
    return tuple(repr(x) for x in dataclasses.astuple(e))


def _baseline() -> TareBaseline:
    return TareBaseline("ff", 2540.0, 1.0, np.full(24, 3050.0), np.ones(24), 2048.0, 2500.0, 50)


def _slide_frames(seed: int) -> list[BioTacFrame]:
    """A finger ringing for 150 ms at a steady grip (from 0.45 s), then releasing (PDC falling
    from 1.0 s) while it rings from 1.05 s for 150 ms."""
    n = 200
    rng = np.random.default_rng(seed)
    pdc = 3500.0 - np.clip(np.arange(n) / 100.0 - 1.0, 0, 0.5) * 800 + rng.normal(0, 1.2, n)
    pac = _burst(_burst(_still(n, seed), 1.05, 0.15, 150.0, seed + 1), 0.45, 0.15, 150.0, seed)
    return _pac_frames(pac, pdc, seed)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), chunk=st.integers(1, 37),
       method=st.sampled_from(["slope", "pattern_shift"]))  # fmt: skip
def test_finger_slip_with_ringing_in_any_chunks_equals_one_frame_at_a_time(
    seed: int, chunk: int, method: SlipMethod
) -> None:
    frames = _slide_frames(seed)
    sp = dataclasses.replace(SlipParams(), method=method, direction="falling",
                             ringing_dose=3e3, ringing_floor=FLOOR)  # fmt: skip
    tare, b = TareParams(), _baseline()
    one = FingerSlip("ff", sp, tare, b, 5 * MS)
    want = [e for fr in frames for e in one.push_frames(fr)]
    assert any(e.channel == CHANNEL for e in want)
    assert len({e.window_start_ns for e in want}) == len(want)  # one event a window
    many = FingerSlip("ff", sp, tare, b, 5 * MS)
    got = [e for i in range(0, len(frames), chunk) for e in many.push_frames(frames[i : i + chunk])]
    assert [_key(e) for e in got] == [_key(e) for e in want]


def _series(frames: list[BioTacFrame]) -> BioTacSeries:
    """The frames as the log reader's series of finger ff (TAC and TDC held constant)."""
    n = len(frames)
    t = np.array([f.stamp_ns for f in frames], np.int64)
    pac = np.concatenate([f.pac for f in frames]).astype(np.int32)
    off = np.r_[0, np.cumsum([f.pac.shape[0] for f in frames])].astype(np.int64)
    return BioTacSeries("ff", t, np.array([f.pdc for f in frames], np.int32),
                        np.full(n, 2500, np.int32), np.full(n, 2000, np.int32),
                        np.stack([f.electrodes for f in frames]), t - 10 * MS, np.full(n, RATE),
                        pac, off)  # fmt: skip


def test_replay_of_a_series_equals_the_live_detector() -> None:
    """The log replay's slope path (vectorised slope rule + ringing over the series) reports
    what the controller's FingerSlip reported on the same frames."""
    frames = _slide_frames(7)
    s = _series(frames)
    t = s.stamp_ns
    tare = TareParams()
    sp = dataclasses.replace(SlipParams(), method="slope", direction="falling",
                             confirm_windows=1, confirm_slope=1.0, ringing_dose=3e3)  # fmt: skip
    origin = int(t[20])
    live = FingerSlip("ff", sp, tare, _baseline(), origin)
    want = [e for fr in frames if fr.stamp_ns >= origin for e in live.push_frames(fr)]
    hand = HandBaseline({"ff": _baseline()})
    got = _detect_watch(s, hand, Watch(origin, None, ("ff",)), sp, tare)
    assert [_key(e) for e in got] == [_key(e) for e in want]
    assert {e.channel for e in got} == {"pdc", CHANNEL}


def test_profile_fields() -> None:
    assert SlipParams().ringing_dose == 0.0  # off unless a profile turns it on
    with pytest.raises(ProfileError):
        from_data(SlipParams, {"ringing_dose": -1.0}, "x.yaml")
    sp = from_data(SlipParams, {"ringing_dose": 1e4, "ringing_floor": 50.0}, "x.yaml")
    assert (sp.ringing_dose, sp.ringing_floor) == (1e4, 50.0)


def test_first_per_window_keeps_the_earliest_then_the_earlier_stream() -> None:
    a = SlipEvent("ff", "pdc", 200, 100, -0.1, -1.5, -1.4, 1.4)
    b = SlipEvent("ff", CHANNEL, 200, 100, float("nan"), float("nan"), 2e4, 2.0)
    early = SlipEvent("ff", CHANNEL, 150, 100, float("nan"), float("nan"), 2e4, 2.0)
    c = SlipEvent("ff", CHANNEL, 400, 300, float("nan"), float("nan"), 2e4, 2.0)
    assert first_per_window([a], [b, c]) == merge_events([a], [b, c]) == [a, c]
    assert first_per_window([a], [early, c]) == [early, c]  # an immediate event comes first


def test_immediate_ringing_alarms_at_the_frame_that_reached_the_dose() -> None:
    frames = _pac_frames(_burst(_still(200), 1.01, 0.08, 300.0))
    late = _events(frames)
    det = RingingDetector("ff", 0.1, FLOOR, DOSE, 0, immediate=True)
    now = det.push_frames(frames) + det.flush()
    assert [e.window_start_ns for e in now] == [e.window_start_ns for e in late] == [1000 * MS]
    # the frame whose ringing crossed the dose, inside the window, not its end
    assert 1010 * MS < now[0].stamp_ns < late[0].stamp_ns == 1100 * MS
    assert now[0].delta == late[0].delta


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), chunk=st.integers(1, 37))
def test_immediate_ringing_one_event_a_window_in_any_chunks_and_in_the_replay(
    seed: int, chunk: int
) -> None:
    """With the ringing cue immediate, FingerSlip reports one event per window however the
    frames come (the method's event of a window the ringing already alarmed in is dropped),
    and the log replay's slope path the same events."""
    frames = _slide_frames(seed)
    sp = dataclasses.replace(SlipParams(), method="slope", direction="falling",
                             confirm_windows=0, threshold=0.5, ringing_dose=3e3,
                             ringing_immediate=True)  # fmt: skip
    tare, b = TareParams(), _baseline()
    origin = 5 * MS
    one = FingerSlip("ff", sp, tare, b, origin)
    want = [e for fr in frames for e in one.push_frames(fr)]
    assert any(e.channel == CHANNEL and e.stamp_ns % (100 * MS) != origin for e in want)
    assert len({e.window_start_ns for e in want}) == len(want)
    many = FingerSlip("ff", sp, tare, b, origin)
    got = [e for i in range(0, len(frames), chunk) for e in many.push_frames(frames[i : i + chunk])]
    assert [_key(e) for e in got] == [_key(e) for e in want]
    s = _series(frames)
    rep = _detect_watch(s, HandBaseline({"ff": b}), Watch(origin, None, ("ff",)), sp, tare)
    assert [_key(e) for e in rep] == [_key(e) for e in want]

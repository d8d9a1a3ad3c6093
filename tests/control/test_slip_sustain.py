"""Sustained-ringing cue (graspctl.control.slip_sustain): a long steady slide fires, after the
watch's first ``sustain_after_s`` and again every ``sustain_s``; short bursts, a patchy ring and
no PAC do not; FingerSlip in any chunks and the log replay report the same events."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.analysis.replay import Watch, _detect_watch
from graspctl.config import from_data
from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip import SlipEvent
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.slip_ringing import frame_ringing
from graspctl.control.slip_sustain import CHANNEL, SustainDetector
from graspctl.control.tare import HandBaseline
from graspctl.errors import ProfileError
from graspctl.frames import BioTacFrame
from tests.control.test_slip_ringing import (
    MS,
    _baseline,
    _burst,
    _key,
    _pac_frames,
    _series,
    _still,
)

FLOOR = 1000.0  # counts^2: white PAC noise of 60 counts rms rings at ~7e3, the still sensor ~8


def _events(frames: list[BioTacFrame], origin_ns: int = 0) -> list[SlipEvent]:
    det = SustainDetector("ff", 0.1, FLOOR, 0.3, 0.9, 0.7, origin_ns)
    return [e for fr in frames for e in det.push_one(int(fr.stamp_ns), frame_ringing(fr)[0])]


def _steady_slide(t0_s: float, dur_s: float, n: int = 400, seed: int = 0) -> list[BioTacFrame]:
    """A finger ringing at ~7e3 counts^2 from ``t0_s`` for ``dur_s`` (frames of 10 ms)."""
    return _pac_frames(_burst(_still(n, seed), t0_s, dur_s, 60.0, seed + 1), seed=seed)


def test_a_long_steady_slide_fires_after_the_wait_and_again_each_window() -> None:
    ev = _events(_steady_slide(0.2, 2.0))
    stamps = [e.stamp_ns / 1e9 for e in ev]
    # Not before 0.7 s into the watch (the slide rang from 0.2 s), then every 0.3 s while it
    # rings (the last one at most 0.3 s after its end at 2.2 s).
    assert stamps[0] == pytest.approx(0.7, abs=0.011)
    assert np.allclose(np.diff(stamps), 0.3, atol=0.011)
    assert 1.9 <= stamps[-1] <= 2.21
    assert all(e.channel == CHANNEL and e.strength >= 1.0 for e in ev)
    assert all(e.window_start_ns <= e.stamp_ns < e.window_start_ns + 100 * MS for e in ev)


def test_a_slide_that_starts_late_fires_once_it_has_rung_most_of_a_window() -> None:
    stamps = [e.stamp_ns / 1e9 for e in _events(_steady_slide(1.5, 1.0))]
    assert 1.76 <= stamps[0] <= 1.81  # 27 of the last 30 frames rang


def test_short_bursts_a_patchy_ring_and_no_pac_do_not_fire() -> None:
    pac = _still(400)
    for k in range(8):  # 0.15 s bursts every 0.4 s: the lift-start settling's kind
        pac = _burst(pac, 0.2 + 0.4 * k, 0.15, 150.0, seed=k)
    assert _events(_pac_frames(pac)) == []
    # Rings loud in 8 of every 10 frames for 3 s: under the 90 % share.
    rng = np.random.default_rng(3)
    patchy = _still(400).copy()
    for i in range(20, 320):
        if i % 10 < 8:
            patchy[i * 20 : (i + 1) * 20] += rng.normal(0.0, 60.0, 20)
    assert _events(_pac_frames(patchy)) == []
    # Quiet below the floor: 10 counts rms rings at ~200 counts^2.
    assert _events(_pac_frames(_burst(_still(400), 0.2, 3.0, 10.0))) == []
    e = np.zeros(24, dtype=np.int32)
    empty = [
        BioTacFrame("ff", i * 10 * MS, 2540, 2500, 2000, e, np.zeros(0, np.int32), 0, 2000.0)
        for i in range(1, 300)
    ]
    assert _events(empty) == []


def test_out_of_order_frames_are_an_error() -> None:
    det = SustainDetector("ff", 0.1, FLOOR, 0.3, 0.9, 0.7, 0)
    det.push_one(20 * MS, 5e3)
    with pytest.raises(ValueError, match="time-ordered"):
        det.push_one(10 * MS, 5e3)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), chunk=st.integers(1, 37))
def test_finger_slip_in_any_chunks_and_the_replay_report_the_same_events(
    seed: int, chunk: int
) -> None:
    """FingerSlip with the sustained-ringing cue beside the slope rule and the ringing cue
    reports one event per window however the frames come, and the log replay's slope path the
    same events."""
    frames = _steady_slide(0.3, 1.8, seed=seed)
    sp = dataclasses.replace(SlipParams(), method="slope", direction="falling",
                             ringing_dose=2e4, ringing_immediate=True,
                             sustain_floor=FLOOR)  # fmt: skip
    tare, b = TareParams(), _baseline()
    origin = 5 * MS
    one = FingerSlip("ff", sp, tare, b, origin)
    want = [e for fr in frames for e in one.push_frames(fr)]
    assert any(e.channel == CHANNEL for e in want)
    assert len({e.window_start_ns for e in want}) == len(want)
    many = FingerSlip("ff", sp, tare, b, origin)
    got = [e for i in range(0, len(frames), chunk) for e in many.push_frames(frames[i : i + chunk])]
    assert [_key(e) for e in got] == [_key(e) for e in want]
    rep = _detect_watch(
        _series(frames), HandBaseline({"ff": b}), Watch(origin, None, ("ff",)), sp, tare
    )
    assert [_key(e) for e in rep] == [_key(e) for e in want]


def test_profile_fields() -> None:
    assert SlipParams().sustain_floor == 0.0  # off unless a profile turns it on
    sp = from_data(SlipParams, {"sustain_floor": 1e3, "sustain_s": 0.5}, "x.yaml")
    assert (sp.sustain_floor, sp.sustain_s, sp.sustain_fraction) == (1e3, 0.5, 0.9)
    for bad in ({"sustain_floor": -1.0}, {"sustain_fraction": 1.5}, {"sustain_s": 0.0}):
        with pytest.raises(ProfileError):
            from_data(SlipParams, bad, "x.yaml")
    with pytest.raises(ProfileError, match="sustain_fraction"):
        from_data(SlipParams, {"sustain_floor": 1e3, "sustain_fraction": 0.0}, "x.yaml")

"""Lift-onset cue (graspctl.control.slip_onset) and the slope rule's ``from_rest`` first window:
what fires at the lift start and what does not, live equal to the replay of a log's series."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.analysis.replay import Watch, _detect_watch
from graspctl.config import from_data
from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip import SlipDetector, SlipEvent, slip_events, window_slopes
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.slip_onset import CHANNEL, OnsetDetector
from graspctl.control.slip_ringing import frame_ringing
from graspctl.control.tare import HandBaseline, TareBaseline
from graspctl.errors import ProfileError
from graspctl.frames import BioTacFrame
from graspctl.recording.series import BioTacSeries

MS = 1_000_000
RATE = 2000.0
N_PAC = 20
ORIGIN = 1000 * MS  # the lift starts at 1 s, on a frame


def _frames(pdc: np.ndarray, rms: np.ndarray, seed: int = 0) -> list[BioTacFrame]:
    """100 Hz frames from 0.01 s: PDC counts per frame, PAC white noise of ``rms`` counts per
    frame on ~2 counts of noise (``rms`` 0: a still finger)."""
    rng = np.random.default_rng(seed)
    e = rng.integers(3000, 3100, 24).astype(np.int32)
    out = []
    for i, (p, r) in enumerate(zip(pdc, rms, strict=True)):
        stamp = (i + 1) * 10 * MS
        pac = 2048.0 + rng.normal(0.0, 2.0, N_PAC) + rng.normal(0.0, r, N_PAC) * (r > 0)
        sl = np.clip(np.round(pac), 0, 4095).astype(np.int32)
        out.append(
            BioTacFrame("ff", stamp, int(round(p)), 2500, 2000, e, sl, stamp - 10 * MS, RATE)
        )
    return out


def _baseline() -> TareBaseline:
    return TareBaseline("ff", 2540.0, 1.0, np.full(24, 3050.0), np.ones(24), 2048.0, 2500.0, 50)


def _lift(
    fall_0: float, fall_1: float, ring_s: float, n: int = 200, seed: int = 0
) -> list[BioTacFrame]:
    """A grip at 3500 counts; from the lift start (1 s) its PDC falls ``fall_0`` S/s in the first
    window and ``fall_1`` in the second, then holds; PAC rings at 150 counts rms (~4.5e4
    counts^2 of first difference, 450 counts^2 s a frame) for ``ring_s`` from the lift start."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + 1) * 0.01
    rate = np.where((t >= 1.0) & (t < 1.1), fall_0, 0.0) + np.where(
        (t >= 1.1) & (t < 1.2), fall_1, 0.0
    )
    pdc = 3500.0 + np.cumsum(rate * 0.01) * 200.0 + rng.normal(0, 1.2, n)  # 200 counts per S
    rms = np.where((t >= 1.0) & (t < 1.0 + ring_s), 150.0, 0.0)
    return _frames(pdc, rms, seed)


def _onset(frames: list[BioTacFrame], dose: float = 2e3) -> list[SlipEvent]:
    det = OnsetDetector("ff", 0.1, 1.0, 2.0, dose, 100.0, 3, ORIGIN)
    out: list[SlipEvent] = []
    b = _baseline()
    for fr in frames:
        if fr.stamp_ns >= ORIGIN:
            out.extend(det.push_one(fr.stamp_ns, (fr.pdc - b.pdc_mean) / 200.0, *frame_ringing(fr)))
    return out


def test_a_release_that_rings_in_the_first_two_windows_fires_once() -> None:
    ev = _onset(_lift(-6.0, -4.0, 0.15))
    assert [(e.channel, e.window_start_ns, e.stamp_ns) for e in ev] == [
        (CHANNEL, ORIGIN + 100 * MS, ORIGIN + 200 * MS)
    ]
    assert ev[0].slope_prev == pytest.approx(-6.0, abs=0.5)
    assert ev[0].slope == pytest.approx(-4.0, abs=0.5)
    assert ev[0].strength == pytest.approx(-ev[0].slope_prev / 1.0)


def test_settling_without_ringing_a_twitch_a_kink_or_a_late_fall_do_not_fire() -> None:
    assert _onset(_lift(-6.0, -4.0, 0.0)) == []  # the grip settles: falls, does not ring
    assert _onset(_lift(-6.0, -4.0, 0.02)) == []  # two frames of ringing: below the dose
    assert _onset(_lift(-6.0, 0.0, 0.15)) == []  # one window's kink, then flat
    assert _onset(_lift(0.0, -6.0, 0.15)) == []  # the rule's own case: window 1 after window 0
    assert _onset(_lift(+6.0, -4.0, 0.15)) == []  # a finger still pressing on, not released
    # never again after its two windows: a fall and ringing at 1.5 s say nothing here
    late = _lift(0.0, 0.0, 0.0)
    late[50:70] = _lift(-6.0, -4.0, 0.2)[:20]
    assert _onset(late) == []


def test_no_pac_never_fires_and_out_of_order_raises() -> None:
    frames = [dataclasses.replace(f, pac=np.zeros(0, np.int32)) for f in _lift(-6.0, -4.0, 0.15)]
    assert _onset(frames, dose=1e-9) == []
    det = OnsetDetector("ff", 0.1, 1.0, 2.0, 1.0, 100.0, 3, ORIGIN)
    det.push_one(ORIGIN + 150 * MS, -0.1, 0.0, 0.01)
    with pytest.raises(ValueError, match="already closed"):
        det.push_one(ORIGIN + 50 * MS, -0.1, 0.0, 0.01)
    with pytest.raises(ValueError):
        OnsetDetector("ff", 0.1, 1.0, 2.0, 0.0, 100.0, 3, ORIGIN)


def _series(frames: list[BioTacFrame]) -> BioTacSeries:
    n = len(frames)
    t = np.array([f.stamp_ns for f in frames], np.int64)
    pac = np.concatenate([f.pac for f in frames]).astype(np.int32)
    off = np.r_[0, np.cumsum([f.pac.shape[0] for f in frames])].astype(np.int64)
    return BioTacSeries("ff", t, np.array([f.pdc for f in frames], np.int32),
                        np.full(n, 2500, np.int32), np.full(n, 2000, np.int32),
                        np.stack([f.electrodes for f in frames]), t - 10 * MS, np.full(n, RATE),
                        pac, off)  # fmt: skip


def _key(e: SlipEvent) -> tuple[str, ...]:
    return tuple(repr(x) for x in dataclasses.astuple(e))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), chunk=st.integers(1, 37), ring=st.booleans())
def test_finger_slip_live_in_any_chunks_equals_the_replay(
    seed: int, chunk: int, ring: bool
) -> None:
    """FingerSlip with the cue (the slope rule, the ringing cue beside it) reports the same
    events one frame at a time, in chunks, and in the log replay's slope path."""
    frames = _lift(-6.0, -4.0, 0.15, seed=seed)
    sp = dataclasses.replace(SlipParams(), method="slope", direction="falling",
                             confirm_windows=1, confirm_slope=1.0, onset_dose=2e3,
                             ringing_dose=2e4 if ring else 0.0)  # fmt: skip
    tare, b = TareParams(), _baseline()
    live = [f for f in frames if f.stamp_ns >= ORIGIN]
    one = FingerSlip("ff", sp, tare, b, ORIGIN)
    want = [e for fr in live for e in one.push_frames(fr)]
    assert [e.channel for e in want if e.window_start_ns == ORIGIN + 100 * MS] == [CHANNEL]
    many = FingerSlip("ff", sp, tare, b, ORIGIN)
    got = [e for i in range(0, len(live), chunk) for e in many.push_frames(live[i : i + chunk])]
    assert [_key(e) for e in got] == [_key(e) for e in want]
    hand = HandBaseline({"ff": b})
    rep = _detect_watch(_series(frames), hand, Watch(ORIGIN, None, ("ff",)), sp, tare)
    assert [_key(e) for e in rep] == [_key(e) for e in want]


def test_from_rest_judges_the_first_window_online_as_offline() -> None:
    """``from_rest``: the watch's first window is compared with slope 0; without it the first
    window is never judged. The live detector and the vectorised pair agree either way."""
    frames = _lift(-6.0, -4.0, 0.0)
    b = _baseline()
    t = np.array([f.stamp_ns for f in frames if f.stamp_ns >= ORIGIN], np.int64)
    x = np.array([(f.pdc - b.pdc_mean) / 200.0 for f in frames if f.stamp_ns >= ORIGIN])
    for rest in (False, True):
        det = SlipDetector("ff", "pdc", 0.1, 1.0, 3, ORIGIN, "falling", 1, 1.0, 0.0, rest)
        live = [e for ti, xi in zip(t.tolist(), x.tolist(), strict=True)
                for e in det.push_one(ti, xi)]  # fmt: skip
        w = window_slopes(t, x, 0.1, 3, ORIGIN)
        off = slip_events(w, 1.0, "ff", "pdc", 0.1, "falling", 1, 1.0, 0.0,
                          ORIGIN if rest else None)  # fmt: skip
        assert [_key(e) for e in live] == [_key(e) for e in off]
        # the fall in window 0 (-6 S/s), confirmed by window 1 (-4): only from rest
        assert [e.window_start_ns for e in live] == ([ORIGIN + 100 * MS] if rest else [])


def test_profile_fields() -> None:
    sp = SlipParams()
    assert sp.onset_dose == 0.0 and not sp.from_rest  # off unless a profile turns them on
    with pytest.raises(ProfileError):
        from_data(SlipParams, {"onset_dose": -1.0}, "x.yaml")
    sp = from_data(SlipParams, {"onset_dose": 1e3, "onset_confirm_slope": 1.5}, "x.yaml")
    assert (sp.onset_dose, sp.onset_confirm_slope, sp.onset_threshold) == (1e3, 1.5, 1.0)

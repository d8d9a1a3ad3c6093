"""The detector's remit (each attempt's lift and hold) in scoring and replay; cue inputs from a
logged series equal the controller's."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from graspctl.analysis.replay import LoggedTrial, watches
from graspctl.analysis.scoring import remit_spans, score
from graspctl.analysis.slopes import cue_inputs
from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip_cues import frame_inputs
from graspctl.control.tare import HandBaseline, TareBaseline
from graspctl.recording.reader import ArmSeries, LoggedEvent, TruthSeries
from graspctl.recording.series import BioTacSeries

NS = 1_000_000_000


def _ev(t_s: float, kind: str, **detail: Any) -> LoggedEvent:
    return LoggedEvent(int(t_s * NS), kind, None, detail)


def _phase(t_s: float, phase: str) -> LoggedEvent:
    return _ev(t_s, "phase", phase=phase)


# Two attempts: the first lift fails its check and releases, the second holds to the end.
EVENTS = [
    _phase(1.0, "contact"), _phase(2.0, "wrap"),
    _phase(3.0, "lift"), _ev(3.0, "slip_watch", fingers="ff,th"),
    _phase(4.0, "release"), _phase(5.0, "contact"), _phase(6.0, "wrap"),
    _phase(7.0, "lift"), _ev(7.0, "slip_watch", fingers="ff"),
    _phase(9.0, "hold"), _phase(12.0, "done"),
]  # fmt: skip


def test_remit_spans_are_each_attempts_lift_and_hold() -> None:
    spans = remit_spans(EVENTS, int(13 * NS))
    assert [(s.start_ns, s.end_ns, s.held) for s in spans] == [
        (3 * NS, 4 * NS, False),
        (7 * NS, 12 * NS, True),
    ]
    # a log cut during the hold: the span runs to the log's end
    cut = remit_spans(EVENTS[:-1], int(10.5 * NS))
    assert cut[-1].end_ns == int(10.5 * NS) and cut[-1].held
    ws, why = watches(EVENTS)
    assert why == "" and [(w.origin_ns, w.end_ns, w.fingers) for w in ws] == [
        (3 * NS, 4 * NS, ("ff", "th")),
        (7 * NS, 12 * NS, ("ff",)),
    ]


def _truth(t_s: np.ndarray, rel_mm: np.ndarray, held: np.ndarray) -> TruthSeries:
    n = t_s.shape[0]
    t = (t_s * NS).astype(np.int64)
    one = np.ones((n, 1))
    return TruthSeries(
        stamp_ns=t, fingers=("ff",), normal_force_n=one, tangential_force_n=one * 0.1,
        slip_speed_mps=np.zeros((n, 1)), pads=("ff",), fsr_force_n=one, object_stamp_ns=t,
        object_pos_m=np.zeros((n, 3)), object_quat=np.tile([1.0, 0, 0, 0], (n, 1)),
        object_height_m=0.1 + rel_mm / 1e3, object_in_contact=held, object_held=held,
    )  # fmt: skip


def _slide(t: np.ndarray, at: float, mm: float) -> np.ndarray:
    return -np.clip(t - at, 0, 0.2) * mm / 0.2


def test_score_in_the_remit_ignores_the_wrap_and_a_release() -> None:
    t = np.arange(0, 13, 0.01)
    arm = ArmSeries((t * NS).astype(np.int64), np.full(t.shape, 0.1), np.zeros(t.shape))
    held = (t >= 2.0) & ~((t >= 4.0) & (t < 6.0))  # let go in the release, held again after
    # slides: 5 mm in the wrap (2.5 s), 5 mm in the hold (10 s), 0.5 mm in the hold (11 s)
    rel = _slide(t, 2.5, 5.0) + _slide(t, 10.0, 5.0) + _slide(t, 11.0, 0.5)
    tr = _truth(t, rel, held)
    spans = remit_spans(EVENTS, int(13 * NS))
    alarms = [int(10.1 * NS), int(11.1 * NS), int(8.0 * NS)]
    whole = score(alarms, tr, arm)
    sc = score(alarms, tr, arm, remit=spans)
    assert len(whole.episodes) == 2 and whole.recall == 0.5
    assert len(sc.episodes) == 1 and sc.recall == 1.0
    assert (sc.episodes_all, sc.detected_all) == (2, 1)
    # 8.0 s: nothing moves; 11.1 s: at a 0.5 mm slip (too short to be an episode)
    assert sc.false_alarms == 2 and sc.alarms_on_minor_slips == 1
    assert [(r.episodes, r.false_alarms) for r in sc.remit or ()] == [(0, 0), (1, 2)]
    assert sc.stable_holds == 0  # the one hold had a slide
    # the release's let-go (4.0 s) is a drop for the whole trial, not in the remit
    assert whole.drop_ns == 4 * NS and sc.drop_ns is None


def _series(n: int, seed: int) -> tuple[BioTacSeries, TareBaseline]:
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=np.int64) * 10_000_000
    base = rng.uniform(2800, 3700, 24)
    press = 200 * np.clip(np.sin(np.arange(n) / 30), 0, None)
    el = (base[None, :] - press[:, None] * rng.random((n, 24))).astype(np.int32)
    counts = np.where(np.arange(n) % 5 == 0, 0, 20)
    offs = np.r_[0, np.cumsum(counts)].astype(np.int64)
    pac = rng.integers(2030, 2070, int(offs[-1])).astype(np.int32)
    s = BioTacSeries("ff", t, (2540 + press).astype(np.int32), np.full(n, 2500, np.int32),
                     np.full(n, 2000, np.int32), el, t - 9_000_000, np.full(n, 2000.0), pac,
                     offs)  # fmt: skip
    b = TareBaseline("ff", 2540.0, 1.0, base, np.ones(24), 2050.0, 2500.0, 50)
    return s, b


def test_cue_inputs_of_a_series_equal_the_controllers_frame_inputs() -> None:
    s, b = _series(400, 5)
    tare = TareParams()
    for ch in ("pdc", "electrodes", "pac_energy"):
        sp = dataclasses.replace(SlipParams(), method="fusion", channel=ch)
        got = cue_inputs(s, b, sp, tare)
        want = frame_inputs(list(s.frames()), b, tare, sp)
        for g, w in zip(got, want, strict=True):
            assert np.array_equal(g, w, equal_nan=True)


def test_replay_feeds_each_attempt_only_its_own_frames() -> None:
    """Between the attempts (release, contact, wrap) the signal swings wildly; the replay must
    not see it, and each attempt's windows start at its own lift."""
    s, b = _series(1300, 6)
    tare = TareParams()
    sp = dataclasses.replace(SlipParams(), method="vibration", vibration_threshold=10.0)
    trial = LoggedTrial(EVENTS, HandBaseline({"ff": b}), {"ff": s}, watches(EVENTS)[0])
    ev = trial.detect(sp, tare)
    assert ev, "PAC noise of ~130 counts^2 is above the 10 counts^2 threshold"
    starts = [e.window_start_ns for e in ev]
    for t0 in starts:
        assert 3 * NS <= t0 < 4 * NS or 7 * NS <= t0 < 12 * NS
        assert (t0 - (3 * NS if t0 < 4 * NS else 7 * NS)) % (NS // 10) == 0
    assert any(t0 < 4 * NS for t0 in starts) and any(t0 >= 7 * NS for t0 in starts)
    assert math.isfinite(ev[0].strength) and ev[0].strength >= 1.0

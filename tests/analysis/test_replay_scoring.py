"""Replay through the core's live detector reproduces the recorded events; scoring on truth."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
from graspctl.analysis.scoring import score, true_episodes
from graspctl.recording import synth
from graspctl.recording.reader import ArmSeries, TruthSeries, open_log
from tests.analysis.conftest import SLIP

NS = 1_000_000_000


def test_replay_reproduces_the_recorded_slip_events(drop_log: Path, slip_log: Path) -> None:
    for p in (slip_log, drop_log):
        a = analyze_log(p)
        r = a.replay
        assert r is not None and r.ran
        assert len(r.recorded) > 0
        assert r.agrees, (r.missing, r.extra)
        assert r.matched == len(r.recorded)
        assert r.max_delta_error == 0.0  # same maths on the same numbers: exact
        assert r.origin_ns == int(2.5 * NS)


def test_replay_uses_the_logs_own_parameters(slip_log: Path) -> None:
    a = analyze_log(slip_log, AnalyzeOptions(threshold=5.0))
    assert a.slip_events() == [] and a.replay is not None and a.replay.agrees


def test_scoring_on_the_synthetic_truth(drop_log: Path) -> None:
    a = analyze_log(drop_log)
    sc = a.score
    assert sc is not None
    assert len(sc.episodes) == 1
    ep = sc.episodes[0]
    assert ep.start_ns <= 4.01 * NS and ep.end_ns >= 4.49 * NS
    assert ep.slide_m == pytest.approx(0.005, rel=0.05)  # 10 mm/s for 0.5 s
    assert sc.recall == 1.0 and sc.false_alarms == 0
    assert sc.drop_ns == int(4.6 * NS)
    # first recorded slip event: the window [4.0, 4.1) closes at the 4.1 s tick
    assert sc.lead_time_s == pytest.approx(0.5)


def _truth(t_s: np.ndarray, rel_mm: np.ndarray, slip: np.ndarray, held: np.ndarray) -> TruthSeries:
    n = t_s.shape[0]
    t = (t_s * NS).astype(np.int64)
    one = np.ones((n, 1))
    return TruthSeries(
        stamp_ns=t, fingers=("ff",), normal_force_n=one, tangential_force_n=one * 0.1,
        slip_speed_mps=slip[:, None], pads=("ff",), fsr_force_n=one, object_stamp_ns=t,
        object_pos_m=np.zeros((n, 3)), object_quat=np.tile([1.0, 0, 0, 0], (n, 1)),
        object_height_m=0.1 + rel_mm / 1e3, object_in_contact=held, object_held=held,
    )  # fmt: skip


def test_episode_rules_creep_short_slides_and_false_alarms() -> None:
    t = np.arange(0, 10, 0.01)
    arm = ArmSeries((t * NS).astype(np.int64), np.full(t.shape, 0.1), np.zeros(t.shape))
    held = np.ones(t.shape, dtype=bool)
    # creep at 1 mm/s for 5 s (5 mm in total) is below the 2 mm/s floor: no episode
    creep = np.clip(t - 2, 0, 5) * 1.0
    tr = _truth(t, -creep, np.zeros_like(t), held)
    assert true_episodes(tr, arm) == []
    # a 1.5 mm quick slide is below the 2 mm distance: no episode; a 4 mm one is
    small = -np.clip(t - 3, 0, 0.1) * 15.0  # 15 mm/s for 0.1 s
    big = -np.clip(t - 6, 0, 0.2) * 20.0  # 20 mm/s for 0.2 s = 4 mm
    tr = _truth(t, small + big, np.zeros_like(t), held)
    eps = true_episodes(tr, arm)
    assert len(eps) == 1 and eps[0].source == "object"
    assert eps[0].start_ns <= 6.0 * NS <= eps[0].end_ns
    sc = score([int(6.1 * NS), int(1.0 * NS), int(8.0 * NS)], tr, arm)
    assert sc.detected == 1 and sc.recall == 1.0 and sc.false_alarms == 2
    assert sc.lead_time_s is None and sc.drop_ns is None
    # fingertip slip speed alone (object barely moves) also makes an episode
    sp = np.where((t >= 2) & (t < 2.5), 0.01, 0.0)
    eps = true_episodes(_truth(t, np.zeros_like(t), sp, held), arm)
    assert len(eps) == 1 and eps[0].source == "contact:ff"
    assert score([], _truth(t, np.zeros_like(t), sp, held), arm).recall == 0.0


def test_lead_time_before_a_drop() -> None:
    t = np.arange(0, 5, 0.01)
    arm = ArmSeries((t * NS).astype(np.int64), np.full(t.shape, 0.1), np.zeros(t.shape))
    held = t < 3.0
    rel = -np.clip(t - 2.0, 0, 1.0) * 10.0  # slides 10 mm/s from 2 s until the drop at 3 s
    tr = _truth(t, rel, np.zeros_like(t), held)
    sc = score([int(2.3 * NS), int(2.5 * NS)], tr, arm)
    assert sc.drop_ns == int(round(3.0 * NS, -6)) or abs(sc.drop_ns - 3.0 * NS) < 0.011 * NS
    assert sc.lead_time_s == pytest.approx(0.7, abs=0.011)
    assert sc.recall == 1.0


def test_log_without_truth_has_no_score(tmp_path: Path) -> None:
    sc = synth.Scenario(duration_s=3.0, truth=False)
    p = tmp_path / "real.mcap"
    synth.write_log(p, sc)
    a = analyze_log(p)
    assert a.score is None
    with open_log(p) as log:
        assert log.truth() is None


def test_drop_needs_a_lasting_hold_then_a_lasting_loss() -> None:
    from graspctl.analysis.scoring import drop_time

    t = np.arange(0, 10, 0.01)
    zero = np.zeros_like(t)
    # a 50 ms flicker of "held" during the wrap, then a real hold from 3 s to the end: no drop
    held = ((t >= 2.0) & (t < 2.05)) | (t >= 3.0)
    assert drop_time(_truth(t, zero, zero, held)) is None
    # held 3-6 s, a 0.1 s contact loss at 4 s (re-grip), lost for good at 6 s: drop at 6 s
    held = (t >= 3.0) & (t < 6.0) & ~((t >= 4.0) & (t < 4.1))
    assert drop_time(_truth(t, zero, zero, held)) == int(round(6.0 * 100)) * 10_000_000


def test_a_fingertip_skidding_as_it_lands_is_no_slip_but_the_same_skid_later_is() -> None:
    t = np.arange(0, 6, 0.01)
    arm = ArmSeries((t * NS).astype(np.int64), np.full(t.shape, 0.1), np.zeros(t.shape))
    held = np.ones(t.shape, dtype=bool)
    zero = np.zeros_like(t)

    def skid(at_s: float) -> np.ndarray:  # 100 mm/s decaying over ~0.1 s: ~4 mm
        dt = t - at_s
        return np.where((dt >= 0) & (dt < 0.12), 0.1 * np.exp(-np.clip(dt, 0, None) / 0.04), 0.0)

    tr = _truth(t, zero, skid(2.0), held)
    force = np.where(t >= 2.0, 2.0, 0.0)  # the finger lands at 2 s, skidding as it does
    tr_landing = dataclasses.replace(tr, normal_force_n=force[:, None])
    assert true_episodes(tr_landing, arm) == []
    assert len(true_episodes(tr_landing, arm, contact_settle_s=0.0)) == 1
    # the same skid 2 s into a contact is a slide of an established grip
    tr_later = dataclasses.replace(_truth(t, zero, skid(4.0), held), normal_force_n=force[:, None])
    (ep,) = true_episodes(tr_later, arm)
    assert ep.source == "contact:ff" and ep.slide_m > 0.003


def test_a_watching_controller_that_raised_nothing_is_scored_as_silent(tmp_path: Path) -> None:
    # The scripted controller watches (a slip_watch event at the lift start) with a threshold
    # nothing reaches, so the log records no slip; analyze with a low threshold finds events
    # offline. The score is of what the controller said (nothing), not of those offline events.
    sc = dataclasses.replace(SLIP, threshold=50.0)
    p = tmp_path / "silent.mcap"
    synth.write_log(p, sc)
    a = analyze_log(p, AnalyzeOptions(threshold=0.5))
    assert a.slip_events(), "the offline detector at 0.5 should see the slide"
    assert a.score is not None
    assert a.score.detections == 0 and a.score.detected == 0
    assert len(a.score.episodes) == 1  # the slide is still there, and missed

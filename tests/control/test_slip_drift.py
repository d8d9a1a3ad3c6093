"""The hold's load cue (graspctl.control.slip_drift) on synthetic electrode patterns and frames."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from graspctl.control.params import SlipParams, TareParams
from graspctl.control.slip_cues import FingerSlip
from graspctl.control.slip_drift import DriftDetector
from graspctl.control.tare import TareBaseline
from graspctl.frames import BioTacFrame

MS = 1_000_000
TICK = 10 * MS


def _feed(det: DriftDetector, patterns: np.ndarray, t0: int = 0) -> list[tuple[int, float]]:
    out = []
    for i, p in enumerate(patterns):
        for e in det.push_one(t0 + i * TICK, p):
            out.append((e.stamp_ns, e.strength))
    return out


def _still(n: int, seed: int, noise: float = 0.025) -> np.ndarray:
    """A still grip's patterns: a fixed deformation and the electrodes' noise (~5 counts of a
    200-count window: 0.025)."""
    rng = np.random.default_rng(seed)
    return 0.8 + noise * rng.standard_normal((n, 24))


def test_a_still_grip_never_fires_a_growing_load_does_after_its_reference() -> None:
    det = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    det.start(0)
    assert _feed(det, _still(1000, 1)) == []  # 10 s of noise
    ramp = _still(300, 2)
    ramp[:, :6] += np.linspace(0, 1.5, 300)[:, None]  # shear moving six electrodes
    det = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    assert _feed(det, ramp) == []  # never started (the lift): nothing
    det = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    det.start(0)
    got = _feed(det, ramp)
    # reference: the window 0.2-0.3 s; norm of 6 electrodes' shift reaches 0.5 at a shift of
    # 0.204 each, ~41 ticks after the reference's middle: the window ending at 0.8 s
    assert got and got[0][0] == 800 * MS
    assert all(stamp % (100 * MS) == 0 for stamp, _ in got)
    assert all(s >= 1.0 for _, s in got)
    # it starts over after each event (0.2 s settling, a new reference), not every window
    gaps = np.diff([stamp for stamp, _ in got])
    assert len(got) >= 3 and np.all(gaps >= 400 * MS)


def test_the_sliding_reference_ignores_a_slow_creep_a_fixed_one_does_not() -> None:
    # A palm-down thumb's creep on the simulated rig: ~0.044 a second along one direction.
    creep = _still(3000, 6)
    creep[:, :4] += np.linspace(0, 30 * 0.044 / 2, 3000)[:, None]  # norm 0.044/s over 30 s
    sliding = DriftDetector("ff", 0.1, 0.45, 0.2, 1.0, origin_ns=0)
    fixed = DriftDetector("ff", 0.1, 0.45, 0.2, 600.0, origin_ns=0)
    sliding.start(0)
    fixed.start(0)
    assert _feed(sliding, creep) == []
    got = _feed(fixed, creep)
    assert got and 10e9 < got[0][0] < 12e9  # 0.45 of creep after ~10 s


def test_a_regrip_drops_the_reference_so_the_squeeze_itself_does_not_fire() -> None:
    pats = _still(200, 3)
    pats[100:] += 0.6  # the squeeze after a tighten at 1.0 s moves every electrode
    det = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    det.start(0)
    fired = []
    for i, p in enumerate(pats):
        if i == 100:
            det.regrip(i * TICK - 5 * MS)  # the tick before this frame
        fired += det.push_one(i * TICK, p)
    assert fired == []
    det = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    det.start(0)
    assert [e.stamp_ns for e in (x for i, p in enumerate(pats) for x in det.push_one(i * TICK, p))]
    # a regrip before start (a tighten in the lift) does not start the cue
    det = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    det.regrip(0)
    assert _feed(det, pats) == []


def test_start_takes_effect_from_the_first_sample_after_it() -> None:
    pats = _still(200, 4)
    pats[:, :6] += np.linspace(0, 1.5, 200)[:, None]
    a = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    b = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, origin_ns=0)
    a.start(300 * MS)
    got_b = []
    for i, p in enumerate(pats):
        if i * TICK == 300 * MS:
            got_b += b.push_one(i * TICK, p)
            b.start(300 * MS)  # called after that tick's frame: the same
            continue
        got_b += b.push_one(i * TICK, p)
    assert _feed(a, pats) == [(e.stamp_ns, e.strength) for e in got_b] != []
    with pytest.raises(ValueError):
        DriftDetector("ff", 0.1, 0.0, 0.2, 1.0, origin_ns=0)


def _frames(pats: np.ndarray, base: np.ndarray) -> list[BioTacFrame]:
    tare = TareParams()
    out = []
    for i, p in enumerate(pats):
        e = np.round(base - p * tare.window_counts).astype(np.int32)  # deformation lowers them
        out.append(
            BioTacFrame(
                "ff", i * TICK, 2600, 2500, 2000, e, np.zeros(0, np.int32), i * TICK, 2000.0
            )
        )
    return out


def test_finger_slip_runs_the_cue_from_the_hold_on_tare_normalised_electrodes() -> None:
    base = np.full(24, 3000.0)
    b = TareBaseline("ff", 2540.0, 1.0, base, np.ones(24), float("nan"), 2500.0, 50)
    tare = TareParams()
    pats = _still(400, 5)
    pats[200:, :6] += np.linspace(0, 1.5, 200)[:, None]
    frames = _frames(pats, base)
    # raw counts with the tare's mean give what the patterns themselves give
    raw = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, 0, base, tare.window_counts)
    norm = DriftDetector("ff", 0.1, 0.5, 0.2, 1.0, 0)
    raw.start(0)
    norm.start(0)
    a = [e for fr in frames for e in raw.push_one(fr.stamp_ns, fr.electrodes)]
    rounded = (base - np.array([fr.electrodes for fr in frames], float)) / tare.window_counts
    b_ev = [e for fr, p in zip(frames, rounded, strict=True) for e in norm.push_one(fr.stamp_ns, p)]
    assert a and [e.stamp_ns for e in a] == [e.stamp_ns for e in b_ev]
    assert [e.delta for e in a] == pytest.approx([e.delta for e in b_ev], rel=1e-9)
    sp = dataclasses.replace(SlipParams(), method="pattern_shift", pattern_threshold=1e9)
    assert FingerSlip("ff", sp, tare, b, 0).drift is None  # off by default
    on = dataclasses.replace(sp, drift_threshold=0.5)
    fs = FingerSlip("ff", on, tare, b, 0)
    ev = [e for fr in frames[:150] for e in fs.push_frames(fr)]
    assert ev == []  # the lift: the cue waits for the hold
    fs.start_hold(frames[149].stamp_ns)
    ev = [e for fr in frames[150:] for e in fs.push_frames(fr)]
    assert ev and {e.channel for e in ev} == {"drift"}
    assert ev[0].stamp_ns > frames[200].stamp_ns  # after the load began to grow

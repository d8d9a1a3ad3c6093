"""The hold's load cue (graspctl.control.slip_drift) on synthetic electrode patterns."""

from __future__ import annotations

import numpy as np
import pytest

from graspctl.control.slip_drift import FingerDrift, HandDrift, drift_rise, hand_drift

MS = 1_000_000
TICK = 10 * MS


def _hand(*fingers: str, threshold: float = 0.5, lag_s: float = 1.0) -> HandDrift:
    return HandDrift({f: FingerDrift(0.1, 0.2, lag_s, 0) for f in fingers}, threshold)


def _feed(hd: HandDrift, patterns: dict[str, np.ndarray], t0: int = 0) -> list[tuple[int, str]]:
    """Tick by tick: every finger's frame of the tick, then the judgement."""
    out = []
    n = len(next(iter(patterns.values())))
    for i in range(n):
        for f, p in patterns.items():
            hd.push(f, t0 + i * TICK, p[i])
        out += [(e.stamp_ns, e.finger) for e in hd.judge()]
    return out


def _still(n: int, seed: int, noise: float = 0.025) -> np.ndarray:
    """A still grip's patterns: a fixed deformation and the electrodes' noise (~5 counts of a
    200-count window: 0.025)."""
    rng = np.random.default_rng(seed)
    return 0.8 + noise * rng.standard_normal((n, 24))


def _ramp(n: int, seed: int, rate: float, electrodes: int = 6) -> np.ndarray:
    """A growing load shearing the skin: ``electrodes`` electrodes moving at ``rate`` (norm
    per second)."""
    p = _still(n, seed)
    per = rate / np.sqrt(electrodes)
    p[:, :electrodes] += per * np.arange(n)[:, None] * TICK / 1e9
    return p


def test_a_still_grip_never_fires_a_growing_load_does_once_per_change() -> None:
    hd = _hand("ff", "th")
    hd.start(0)
    assert _feed(hd, {"ff": _still(1000, 1), "th": _still(1000, 2)}) == []  # 10 s of noise
    hd = _hand("ff", "th")
    assert _feed(hd, {"ff": _ramp(300, 3, 1.2), "th": _still(300, 4)}) == []  # never started
    hd = _hand("ff", "th")
    hd.start(0)
    got = _feed(hd, {"ff": _ramp(300, 3, 1.2), "th": _still(300, 4)})
    # the first window after 0.2 s of settling is 0.2-0.3 s; 0.5 of move at 1.2/s is ~0.42 s
    # after its middle: in the window ending at 0.8 s
    assert got and got[0] == (800 * MS, "ff")  # the finger that moved
    assert all(stamp % (100 * MS) == 0 for stamp, _ in got)
    # it starts over after each event (0.2 s settling, a new first window), not every window
    gaps = np.diff([stamp for stamp, _ in got])
    assert len(got) >= 3 and np.all(gaps >= 400 * MS)


def test_the_fingers_are_pooled_two_moving_below_the_threshold_fire_together() -> None:
    # each finger's move is 0.4 a second, below 0.5; the two together sqrt(2) * 0.4 = 0.57
    pats = {"ff": _ramp(300, 5, 0.4), "th": _ramp(300, 6, 0.4)}
    alone = _hand("ff", threshold=0.5)
    alone.start(0)
    assert _feed(alone, {"ff": pats["ff"]}) == []
    both = _hand("ff", "th", threshold=0.5)
    both.start(0)
    assert _feed(both, pats)


def test_the_sliding_reference_ignores_a_slow_creep_a_fixed_one_does_not() -> None:
    # A palm-down thumb's creep on the simulated rig: ~0.044 a second along one direction.
    creep = {"th": _ramp(3000, 7, 0.044, electrodes=4)}
    sliding = _hand("th", threshold=0.45, lag_s=1.0)
    fixed = _hand("th", threshold=0.45, lag_s=600.0)
    sliding.start(0)
    fixed.start(0)
    assert _feed(sliding, creep) == []
    got = _feed(fixed, creep)
    assert got and 10e9 < got[0][0] < 12e9  # 0.45 of creep after ~10 s


def test_a_regrip_starts_over_so_the_squeeze_itself_does_not_fire() -> None:
    pats = _still(200, 8)
    pats[100:] += 0.6  # the squeeze after a tighten at 1.0 s moves every electrode
    hd = _hand("ff")
    hd.start(0)
    fired = []
    for i, p in enumerate(pats):
        if i == 100:
            hd.regrip(i * TICK - 5 * MS)  # in the tick before this frame
        hd.push("ff", i * TICK, p)
        fired += hd.judge()
    assert fired == []
    hd = _hand("ff")
    hd.start(0)
    assert _feed(hd, {"ff": pats})  # without the regrip the squeeze reads as a load
    hd = _hand("ff")
    hd.regrip(0)  # a tighten in the lift (before the hold) does not start the cue
    assert _feed(hd, {"ff": pats}) == []


def test_start_takes_effect_from_the_first_sample_after_it_and_raw_counts_normalise() -> None:
    pats = _ramp(200, 9, 1.2)
    a, b = _hand("ff"), _hand("ff")
    a.start(300 * MS)
    got_b = []
    for i, p in enumerate(pats):
        b.push("ff", i * TICK, p)
        if i * TICK == 300 * MS:
            b.start(300 * MS)  # called after that tick's frame: the same
        got_b += [(e.stamp_ns, e.finger) for e in b.judge()]
    assert _feed(a, {"ff": pats}) == got_b != []
    # raw counts with the tare's electrode mean and window: (E_tare - E) / window_counts
    base = np.full(24, 3000.0)
    raw = np.round(base - pats * 200.0).astype(np.int32)
    r = hand_drift({"ff": base}, 0.1, 0.5, 0.2, 1.0, 0, 200.0)
    r.start(300 * MS)
    assert _feed(r, {"ff": raw}) == got_b
    with pytest.raises(ValueError):
        _hand("ff", threshold=0.0)
    with pytest.raises(ValueError, match="one window grid"):
        HandDrift({"ff": FingerDrift(0.1, 0.2, 1.0, 0), "th": FingerDrift(0.1, 0.2, 1.0, 5)}, 0.5)
    with pytest.raises(ValueError, match="one window grid"):
        HandDrift({}, 0.5)


def test_a_finger_that_stops_reporting_does_not_hold_up_the_others() -> None:
    ff, th = _ramp(300, 10, 1.2), _still(300, 11)
    hd = _hand("ff", "th", "mf")  # mf never reports (an absent sensor)
    hd.start(0)
    assert _feed(hd, {"ff": ff, "th": th})


def _rising(
    n: int, seed: int, t_knee_s: float, rate: float = 0.08, after: float = 0.7
) -> np.ndarray:
    """A grip that gives: a slow steady shear at ``rate`` (norm per second), and from
    ``t_knee_s`` on at ``after`` (the stick region shrinking, the skin's shear running ahead
    of the load, as the simulated pull test's small objects show it), six electrodes moving."""
    p = _still(n, seed)
    t = np.arange(n) * TICK / 1e9
    move = rate * t + (after - rate) * np.clip(t - t_knee_s, 0.0, None)
    p[:, :6] += (move / np.sqrt(6))[:, None]
    return p


def _rise_hand(*fingers: str, ratio: float = 2.5, floor: float = 0.15) -> HandDrift:
    rise = drift_rise(ratio, floor, 0.5, 2, 0.1)
    return HandDrift({f: FingerDrift(0.1, 0.2, 1.0, 0) for f in fingers}, 0.55, rise)


def test_the_rise_rule_fires_on_a_grip_that_gives_before_the_threshold_does() -> None:
    pats = {"ff": _rising(400, 12, 2.0), "th": _still(400, 13)}
    plain = _hand("ff", "th", threshold=0.55)
    plain.start(0)
    first_plain = _feed(plain, pats)[0][0]
    hd = _rise_hand("ff", "th")
    hd.start(0)
    got = []
    for i in range(400):
        for f, p in pats.items():
            hd.push(f, i * TICK, p[i])
        got += hd.judge()
    assert got and got[0].stamp_ns < first_plain  # earlier than the threshold alone
    ev = got[0]
    assert ev.finger == "ff" and ev.channel == "drift"
    assert ev.slope >= 2.5 * ev.slope_prev and ev.slope >= 0.15 and ev.slope < 0.55
    assert 2.2e9 < ev.stamp_ns < 2.6e9  # after the knee, within a few windows
    assert first_plain - ev.stamp_ns >= 200 * MS  # the warning the pull test asks for


def test_the_rise_rule_ignores_a_steady_creep_a_still_grip_and_a_one_window_glitch() -> None:
    # a steady shear of 0.3 a second: far above the floor over 1 s, but not rising
    hd = _rise_hand("ff", "th")
    hd.start(0)
    assert _feed(hd, {"ff": _ramp(600, 14, 0.3), "th": _still(600, 15)}) == []
    hd = _rise_hand("ff", "th")
    hd.start(0)
    assert _feed(hd, {"ff": _still(1000, 16), "th": _still(1000, 17)}) == []
    # one window's patterns off (a glitch): a spike, and the same again when it is the
    # reference 1 s later; neither lasts two windows
    glitch = _still(600, 18)
    glitch[300:310, :6] += 0.2
    hd = _rise_hand("ff")
    hd.start(0)
    assert _feed(hd, {"ff": glitch}) == []
    one = HandDrift({"ff": FingerDrift(0.1, 0.2, 1.0, 0)}, 0.55, drift_rise(2.5, 0.15, 0.5, 1, 0.1))
    one.start(0)
    assert _feed(one, {"ff": glitch})  # with one window enough, the glitch fires


def test_the_rise_rule_is_off_at_0_and_checked_when_on() -> None:
    assert drift_rise(0.0, 0.15, 0.5, 2, 0.1) is None
    r = drift_rise(2.5, 0.15, 0.5, 2, 0.1)
    assert r is not None and r.lag == 5 and r.windows == 2
    with pytest.raises(ValueError):
        drift_rise(1.0, 0.15, 0.5, 2, 0.1)
    with pytest.raises(ValueError):
        drift_rise(2.5, 0.0, 0.5, 2, 0.1)

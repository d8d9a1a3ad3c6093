"""Tare and normalisation (docs/method.md section 3) and the slip channel's input signal."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from synthetic import IDLE_ELECTRODES, IDLE_PAC, IDLE_PDC, absent_frame, idle_frames, make_frame

from graspctl.control.tare import (
    HandBaseline,
    channel_value,
    check_baseline,
    compute_baseline,
    contact_signal,
    electrode_value,
    normalise,
    pac_energy,
    pdc_value,
)
from graspctl.errors import SensorAbsentError
from graspctl.profiles import TareParams

SIGNED = TareParams()  # window 200 counts
MINMAX = dataclasses.replace(SIGNED, normalisation="minmax")


def _baseline(seed: int = 0):
    return compute_baseline(idle_frames("ff", 50, seed=seed, noise_counts=0.0))


def test_baseline_is_mean_per_channel() -> None:
    frames = [make_frame("ff", i, pdc=2530 + 2 * i, pac=[2040, 2060]) for i in range(11)]
    b = compute_baseline(frames)
    assert b.finger == "ff" and b.n == 11
    assert b.pdc_mean == pytest.approx(2540.0)
    assert b.pdc_std == pytest.approx(np.std(2530 + 2 * np.arange(11)))
    assert np.array_equal(b.electrodes_mean, IDLE_ELECTRODES.astype(float))
    assert np.all(b.electrodes_std == 0)
    assert b.pac_mean == pytest.approx(2050.0)
    assert b.electrodes_mean.shape == (24,)


def test_baseline_refuses_absent_mixed_empty() -> None:
    with pytest.raises(SensorAbsentError):
        compute_baseline([make_frame("ff", 0), absent_frame("ff", 1)])
    with pytest.raises(ValueError):
        compute_baseline([make_frame("ff", 0), make_frame("mf", 1)])
    with pytest.raises(ValueError):
        compute_baseline([])


def test_check_baseline_spread_and_offset() -> None:
    assert check_baseline(_baseline(), SIGNED) is None
    noisy = compute_baseline(idle_frames("ff", 50, noise_counts=80.0))
    assert "spread" in str(check_baseline(noisy, SIGNED))
    pressed = compute_baseline([make_frame("ff", i, pdc=IDLE_PDC + 100) for i in range(50)])
    assert "from idle" in str(check_baseline(pressed, SIGNED))


def test_normalise_signed_and_minmax_hand_values() -> None:
    assert normalise(2640.0, 2540.0, +1, SIGNED) == pytest.approx(0.5)
    assert normalise(2440.0, 2540.0, +1, SIGNED) == 0.0  # unloading: no contact
    assert normalise(3000.0, 2540.0, +1, SIGNED) == 1.0
    assert normalise(3000.0, 3100.0, -1, SIGNED) == pytest.approx(0.5)  # electrodes fall
    assert normalise(2540.0, 2540.0, +1, MINMAX) == pytest.approx(0.5)  # idle reads 0.5
    assert normalise(2340.0, 2540.0, +1, MINMAX) == 0.0
    assert normalise(2740.0, 2540.0, +1, MINMAX) == 1.0
    assert normalise(2640.0, 2540.0, +1, MINMAX) == pytest.approx(0.75)


def test_contact_signal_same_in_both_modes() -> None:
    b = _baseline()
    for d in (-150, 0, 20, 100, 300):
        fr = make_frame("ff", 0, pdc=IDLE_PDC + d)
        assert contact_signal(fr, b, SIGNED) == pytest.approx(contact_signal(fr, b, MINMAX))
    assert contact_signal(make_frame("ff", 0, pdc=IDLE_PDC + 20), b, SIGNED) == pytest.approx(0.1)
    assert contact_signal(make_frame("ff", 0), b, MINMAX) == 0.0


def test_electrodes_mean_of_top_k() -> None:
    b = _baseline()
    el = IDLE_ELECTRODES.copy()
    el[[0, 5, 9, 13]] -= np.array([200, 100, 100, 0])  # per-electrode S: 1, .5, .5, 0
    el[20] += 300  # rising electrode: clipped to 0, not negative
    fr = make_frame("ff", 0, electrodes=el)
    assert electrode_value(fr, b, SIGNED) == pytest.approx((1 + 0.5 + 0.5 + 0) / 4)
    k1 = dataclasses.replace(SIGNED, electrode_top_k=1)
    assert electrode_value(fr, b, k1) == pytest.approx(1.0)
    assert contact_signal(fr, b, SIGNED, "electrodes") == pytest.approx(0.5)
    # minmax: per-electrode 1.0, .75, .75, .5 -> mean .75
    assert electrode_value(fr, b, MINMAX) == pytest.approx(0.75)


def test_channel_value_all_channels() -> None:
    b = _baseline()
    frames = [
        make_frame("ff", 10, pdc=IDLE_PDC + 40, pac=[IDLE_PAC + 3, IDLE_PAC - 3]),
        make_frame("ff", 20, pdc=IDLE_PDC + 80, pac=[]),
        make_frame("ff", 30, pdc=IDLE_PDC, pac=[IDLE_PAC + 4] * 5),
    ]
    t, x = channel_value(frames, b, "pdc", SIGNED)
    assert t.dtype == np.int64 and list(t) == [10, 20, 30]
    assert np.allclose(x, [0.2, 0.4, 0.0])
    t, x = channel_value(frames, b, "pdc", MINMAX)
    assert np.allclose(x, [0.6, 0.7, 0.5])
    t, x = channel_value(frames, b, "electrodes", SIGNED)
    assert np.allclose(x, 0.0) and len(t) == 3
    t, x = channel_value(frames, b, "pac_energy", SIGNED)
    assert list(t) == [10, 30]  # a frame without PAC samples gives no value
    assert np.allclose(x, [9.0, 16.0])
    t1, x1 = channel_value(frames[0], b, "pdc", SIGNED)
    assert list(t1) == [10] and x1[0] == pytest.approx(0.2)
    assert pac_energy(frames[1], b) is None
    assert pdc_value(frames[1], b, SIGNED) == pytest.approx(0.4)


def test_channel_value_deterministic() -> None:
    b = _baseline()
    frames = idle_frames("ff", 30, seed=4, noise_counts=30.0)
    for ch in ("pdc", "electrodes", "pac_energy"):
        a = channel_value(frames, b, ch, SIGNED)
        c = channel_value(frames, b, ch, SIGNED)
        assert np.array_equal(a[0], c[0]) and np.array_equal(a[1], c[1])


def test_absent_never_reads_as_no_contact() -> None:
    b = _baseline()
    for ch in ("pdc", "electrodes", "pac_energy"):
        with pytest.raises(SensorAbsentError):
            channel_value([make_frame("ff", 0), absent_frame("ff", 1)], b, ch, SIGNED)
    with pytest.raises(SensorAbsentError):
        contact_signal(absent_frame("ff", 1), b, SIGNED)


def test_channel_value_rejects_wrong_finger_and_channel() -> None:
    b = _baseline()
    with pytest.raises(ValueError):
        channel_value([make_frame("mf", 0)], b, "pdc", SIGNED)
    with pytest.raises(ValueError):
        channel_value([make_frame("ff", 0)], b, "tac", SIGNED)  # type: ignore[arg-type]


def test_hand_baseline_dict_round_trip() -> None:
    hb = HandBaseline({f: compute_baseline(idle_frames(f, 20, seed=i)) for i, f in enumerate("ab")})
    d = hb.to_dict()
    back = HandBaseline.from_dict(json.loads(json.dumps(d)))
    assert set(back) == {"a", "b"} and len(back) == 2
    for f in back:
        assert back[f].pdc_mean == hb[f].pdc_mean
        assert np.array_equal(back[f].electrodes_mean, hb[f].electrodes_mean)
        assert back[f].n == 20
    d["a"]["finger"] = "b"
    with pytest.raises(ValueError):
        HandBaseline.from_dict(d)

"""The log's own slip settings by default; absent, empty, sparse and flat channels flagged."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
from graspctl.analysis.signal_check import check_signal
from graspctl.analysis.slopes import finger_slopes
from graspctl.control.params import SlipParams
from graspctl.frames import SHADOW_ABSENT_PDC
from graspctl.recording import synth

NS = 1_000_000_000
SC = synth.Scenario(duration_s=5.0, slips=(synth.SlipEpisode(3.5, 3.8, 0.01),), noise_counts=0.5)
FAST = AnalyzeOptions(replay=False, score=False)


def _write(path: Path, sc: synth.Scenario, mp: pytest.MonkeyPatch, **slip: Any) -> Path:
    """A synthetic log whose profile's control.slip carries ``slip`` (None: no profile)."""
    real = synth.metadata

    def meta(s: synth.Scenario, label: str = "bottle") -> dict[str, Any]:
        m = real(s, label)
        if slip.get("profile") is False:
            del m["profile"]
        else:
            m["profile"]["control"]["slip"].update(slip)
        return m

    with mp.context() as m:
        m.setattr(synth, "metadata", meta)
        synth.write_log(path, sc)
    return path


def test_the_logs_profile_channel_and_threshold_are_in_force(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = _write(tmp_path / "el.mcap", SC, monkeypatch, channel="electrodes", threshold=0.7)
    a = analyze_log(p, FAST)
    assert a.channels == ("electrodes",) and a.channel_source == "profile"
    assert a.threshold == 0.7 and a.threshold_source == "profile"
    assert {ch for _f, ch in a.slopes} == {"electrodes"}
    d = a.to_dict()
    assert d["channels"] == ["electrodes"] and d["units"]["electrodes"]["slope"] == "S/s"
    o = analyze_log(p, replace(FAST, channels=("pdc",), threshold=2.0))
    assert o.channels == ("pdc",) and o.channel_source == "option"
    assert o.threshold == 2.0 and o.threshold_source == "option"


def test_the_profiles_slip_direction_is_in_force(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The synthetic slip: PDC falls for 0.3 s, then holds. 'both' sees the fall start and its
    # end (two events per finger); 'falling' only the start (the signal being released).
    p = _write(tmp_path / "fall.mcap", SC, monkeypatch, direction="falling")
    a = analyze_log(p, FAST)
    assert a.direction == "falling" and a.to_dict()["direction"] == "falling"
    ff = [e for e in a.slip_events() if e.finger == "ff"]
    assert [e.window_start_ns for e in ff] == [int(3.5 * NS)] and ff[0].delta < 0
    both = analyze_log(p, replace(FAST, direction="both"))
    assert [e.window_start_ns for e in both.slip_events() if e.finger == "ff"] == [
        int(3.5 * NS), int(3.8 * NS)]  # fmt: skip


def test_a_log_without_a_profile_uses_the_one_default(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    p = _write(tmp_path / "np.mcap", SC, monkeypatch, profile=False)
    a = analyze_log(p, FAST)
    d = SlipParams()
    assert (a.channels, a.threshold, a.window_s) == ((d.channel,), d.threshold, d.window_s)
    assert a.direction == d.direction
    assert a.channel_source == "default" and a.threshold_source == "default"
    assert any("no rig profile" in w for w in a.warnings)


def test_a_profile_threshold_on_another_channels_units_is_a_warning(slip_log: Path) -> None:
    a = analyze_log(slip_log, replace(FAST, channels=("pac_energy",)))
    assert any("counts^2/s" in w and "--threshold" in w for w in a.warnings)
    b = analyze_log(slip_log, replace(FAST, channels=("pac_energy",), threshold=1e4))
    assert not any("--threshold" in w for w in b.warnings)


def test_a_real_signal_is_ok(slip_log: Path) -> None:
    a = analyze_log(slip_log, FAST)
    assert a.signal_ok and a.signal_problems() == []
    assert a.to_dict()["signal_ok"] is True
    assert all(c.status == "ok" and c.samples > 0 for c in a.checks)


def test_a_flat_channel_is_flagged_not_zero_slip_events(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A recording without PDC faked with a constant (issue 13): every finger reads idle.
    sc = replace(SC, noise_counts=0.0)
    monkeypatch.setattr(
        synth, "pdc_counts", lambda s, f, t: np.full(t.shape, float(synth.IDLE_PDC))
    )
    p = tmp_path / "flat.mcap"
    synth.write_log(p, sc)
    a = analyze_log(p, FAST)
    assert a.slip_events() == []
    assert not a.signal_ok
    assert {(c.finger, c.status) for c in a.checks} == {(f, "flat") for f in sc.fingers}
    assert sum("FLAT slip signal" in w for w in a.warnings) == len(sc.fingers)
    d = a.to_dict()
    assert d["signal_ok"] is False and len(d["signal_problems"]) == len(sc.fingers)
    assert d["slopes"]["ff"]["pdc"]["signal"] == "flat"
    # PAC is still noise there: that channel is fine
    pac = analyze_log(p, replace(FAST, channels=("pac_energy",), threshold=1e6))
    assert pac.signal_ok


def _ticks_with(
    sc: synth.Scenario, finger: str, keep: Any, absent: bool = False
) -> Iterator[synth.Tick]:
    """The scenario's ticks with ``finger``'s BioTac frames kept only where ``keep(t_s)``,
    and reporting the 'absent' PDC if ``absent``."""
    for tk in synth.ticks(sc):
        frames = []
        for fr in tk.biotac:
            if fr.finger == finger:
                if not keep(fr.stamp_ns / NS):
                    continue
                if absent:
                    fr = replace(fr, pdc=SHADOW_ABSENT_PDC)
            frames.append(fr)
        tk.biotac = frames
        yield tk


def _record(path: Path, ticks: Iterator[synth.Tick], sc: synth.Scenario) -> Path:
    from graspctl.recording import TrialRecorder

    rec = TrialRecorder(path, synth.metadata(sc))
    rec.open()
    out = synth.record(ticks, rec, sc)
    rec.close(out["outcome"], out)
    return path


def test_a_sensor_lost_before_the_lift_is_empty(tmp_path: Path) -> None:
    p = _record(tmp_path / "empty.mcap", _ticks_with(SC, "lf", lambda t: t < 2.0), SC)
    a = analyze_log(p, FAST)
    assert {(c.finger, c.status) for c in a.signal_problems()} == {("lf", "empty")}
    assert any("lf/pdc: EMPTY slip signal" in w for w in a.warnings)


def test_a_sensor_absent_on_every_frame_is_absent(tmp_path: Path) -> None:
    # 'lf' reports 'absent' throughout (none of its frames reach the scripted tare, which
    # tares the other four): in the log, on the topic, never usable.
    four = replace(SC, fingers=("th", "ff", "mf", "rf"))
    ticks = _ticks_with(SC, "lf", lambda t: not 0.4 <= t <= 1.3, absent=True)
    p = _record(tmp_path / "absent.mcap", ticks, four)
    a = analyze_log(p, FAST)
    assert {(c.finger, c.status) for c in a.signal_problems()} == {("lf", "absent")}
    assert a.to_dict()["slopes"]["lf"]["pdc"] == {"signal": "absent", "events": []}
    assert [c.status for c in a.checks if c.finger == "ff"] == ["ok"]


def test_too_few_samples_per_window_is_sparse(slip_log: Path) -> None:
    a = analyze_log(slip_log, replace(FAST, min_samples=50))  # 10 frames per 100 ms window
    assert {c.status for c in a.checks} == {"sparse"}
    assert "50 samples a slope needs" in a.checks[0].detail


def test_check_signal_classes_on_arrays() -> None:
    t = np.arange(0, 2 * NS, 10_000_000, dtype=np.int64)
    ramp = np.where(t > NS, (t - NS) / NS, 0.0) + 0.01 * np.sin(t / 1e8)

    def cls(x: np.ndarray, span: tuple[int, int], tt: np.ndarray = t) -> str:
        fs = finger_slopes(tt, x, finger="ff", channel="pdc", window_s=0.1, threshold=1.0,
                           min_samples=3)  # fmt: skip
        return check_signal(tt, x, fs, span, 0).status

    assert cls(ramp, (0, 2 * NS)) == "ok"
    assert cls(np.full(t.shape, 0.25), (0, 2 * NS)) == "flat"
    assert cls(ramp, (3 * NS, 4 * NS)) == "empty"
    assert cls(ramp[:0], (0, NS), t[:0]) == "absent"
    assert cls(ramp[::20], (0, 2 * NS), t[::20]) == "sparse"  # one sample per 200 ms

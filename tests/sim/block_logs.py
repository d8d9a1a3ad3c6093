"""Shared by the row-block tests (test_fsr_block, test_biotac_block): two simulated rigs
stepped in lockstep, a recorder opened at a pinned wall time, and a short trial's log."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from graspctl.profiles import load_object, load_rig
from graspctl.recording import TrialRecorder
from graspctl.rig.sim import SimRig
from graspctl.session import TrialSetup, open_trial

WAITS_NS = [600_000_000, 3_300_000, 1, 700_001, 9_000_000, 2_000_000, 250_000, 10_499_999]
"""Uneven waits between reads: none, one or several readings of each rate in between."""
PINNED_NS = 1_700_000_000_000_000_000
"""The wall time a recorder under test opens at, so two logs can be compared byte for byte."""


def lockstep(seed: int, repeats: int) -> Iterator[tuple[SimRig, SimRig]]:
    """Two bottle rigs on the same seed, advanced together by ``WAITS_NS`` ``repeats`` times."""
    rig_p, obj = load_rig("sim"), load_object("bottle")
    with SimRig(rig_p, obj, seed) as a, SimRig(rig_p, obj, seed) as b:
        t = 0
        for w in WAITS_NS * repeats:
            t += w
            a.clock.wait_until(t)
            b.clock.wait_until(t)
            yield a, b


def pinned_recorder(path: Path, flush_interval_s: float) -> TrialRecorder:
    """An inline recorder opened at ``PINNED_NS``."""
    rec = TrialRecorder(path, {}, threaded=False, flush_interval_s=flush_interval_s)
    real = time.time_ns
    time.time_ns = lambda: PINNED_NS  # type: ignore[assignment]
    try:
        rec.open()
    finally:
        time.time_ns = real  # type: ignore[assignment]
    return rec


def trial_log(
    path: Path, monkeypatch: pytest.MonkeyPatch, without: tuple[type, str] | None
) -> tuple[bytes, dict[str, Any]]:
    """A 2.5 s bottle trial (seed 6) logged to ``path`` with the wall clock pinned, with the
    rig method ``without`` (class, name) taken away, if given: the log's bytes and the
    result's summary (its wall time left out)."""
    with monkeypatch.context() as mp:
        if without is not None:
            mp.delattr(*without)
        with open_trial(TrialSetup(object_name="bottle", seed=6, max_duration_s=2.5)) as trial:
            rec = TrialRecorder(path, {"seed": 6}, threaded=False, flush_interval_s=0.37)
            mp.setattr(time, "time_ns", lambda: PINNED_NS)
            rec.open()
            trial.recorder = rec
            res = trial.run()
            rec.close("success", {})
    out = res.summary()
    out.pop("wall_s")
    return path.read_bytes(), out

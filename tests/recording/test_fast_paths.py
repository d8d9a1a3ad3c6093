"""The recorder's fast paths write the bytes of its general paths (issue 14: the recorder's cost
on a trial). Byte for byte: the trial's wall-clock start is pinned, so two logs of the same
input are the same file."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from graspctl.frames import FINGERS, BioTacFrame, FsrForces, FsrFrame
from graspctl.recording import tactile
from graspctl.recording.reader import open_log
from graspctl.recording.writer import TrialRecorder
from tests.recording.test_recorder import _frame

NS = 1_000_000_000


@pytest.fixture
def fixed_start(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The log's wall-clock start (time.time_ns at open) pinned: equal input, equal bytes."""
    monkeypatch.setattr(time, "time_ns", lambda: 1_700_000_000 * NS)
    yield


def _write(path: Path, feed: Callable[[TrialRecorder], None], threaded: bool = False) -> bytes:
    rec = TrialRecorder(path, {"object": "bottle"}, threaded=threaded)
    rec.open()
    feed(rec)
    rec.close("success", {})
    return path.read_bytes()


def _ticks(rng: np.random.Generator, n: int, odd: int | None = None) -> list[list[BioTacFrame]]:
    """n ticks of all five fingers (each finger's stamp a little apart); tick ``odd`` breaks
    the regular pattern (rf missing)."""
    out = []
    for k in range(n):
        t = k * 10_000_000 + 1
        out.append(
            [_frame(rng, f, t + j * 1000) for j, f in enumerate(FINGERS) if k != odd or f != "rf"]
        )
    return out


@pytest.mark.parametrize("odd", [None, 57, 230])
def test_regular_biotac_ticks_write_the_general_paths_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fixed_start: None, odd: int | None
) -> None:
    """Five fingers a tick in one order: the per-finger and /rh/tactile records are the ones
    the general path (per-frame groups, message keys) writes; a chunk with a tick missing a
    finger takes the general path (the others stay regular)."""
    ticks = _ticks(np.random.default_rng(3), 250, odd)  # 2.5 s: three chunks

    def feed(rec: TrialRecorder) -> None:
        for fr in ticks:
            rec.biotac(fr)

    regular = []
    real = tactile._regular
    monkeypatch.setattr(tactile, "_regular", lambda f, t: regular.append(1) or real(f, t))
    fast = _write(tmp_path / "fast.mcap", feed)
    monkeypatch.setattr(tactile, "_regular", lambda f, t: [])
    slow = _write(tmp_path / "slow.mcap", feed)
    assert fast == slow
    assert regular  # the fast path was asked
    with open_log(tmp_path / "fast.mcap") as log:
        assert log.message_counts()["/rh/tactile"] == 250
        assert np.array_equal(
            log.biotac("rf").pdc, [f.pdc for t in ticks for f in t if f.finger == "rf"]
        )


def test_regular_is_refused_unless_every_tick_has_the_five_fingers_in_one_order() -> None:
    rng = np.random.default_rng(0)
    ticks = _ticks(rng, 4)
    flat = [f for t in ticks for f in t]
    assert [s[0] for s in tactile._regular(flat, [5] * 4)] == list(FINGERS)
    swapped = flat[:5] + [flat[6], flat[5], *flat[7:]]  # one tick in another order
    assert tactile._regular(swapped, [5] * 4) == []
    short = [*flat[:-1], _frame(rng, "th", flat[-1].stamp_ns, 19)]  # one PAC length differs
    assert tactile._regular(short, [5] * 4) == []
    assert tactile._regular(flat, [10, 10]) == []
    assert tactile._regular(flat, []) == []


@pytest.mark.parametrize("threaded", [True, False])
def test_deferred_forces_convert_each_distinct_reading_once(
    tmp_path: Path, fixed_start: None, threaded: bool
) -> None:
    """defer_fsr_forces on a trial's kind of stream (few distinct readings, many repeats): the
    same bytes as converting every frame on the loop, one conversion per distinct reading of
    the log; a frame given with forces keeps its own, even where they differ."""
    rng = np.random.default_rng(5)
    levels = [{f: int(c) for f, c in zip(FINGERS, rng.integers(0, 1024, 5), strict=True)}
              for _ in range(7)]  # fmt: skip
    frames = [FsrFrame(i * 2_000_000, levels[int(rng.integers(0, 7))]) for i in range(1500)]
    calls: list[int] = []

    def convert(fr: FsrFrame) -> FsrForces:
        calls.append(fr.stamp_ns)
        return FsrForces(fr.stamp_ns, {p: 0.01 * c + 0.5 for p, c in fr.counts.items()})

    def own(fr: FsrFrame) -> FsrForces:  # given on the loop: not what convert says
        return FsrForces(fr.stamp_ns, {p: 0.02 * c for p, c in fr.counts.items()})

    def feed_given(rec: TrialRecorder) -> None:
        for i, fr in enumerate(frames):
            rec.fsr(fr, own(fr) if i % 5 == 4 else convert(fr))

    def feed_deferred(rec: TrialRecorder) -> None:
        assert rec.defer_fsr_forces(convert)
        for i, fr in enumerate(frames):
            rec.fsr(fr, own(fr) if i % 5 == 4 else None)

    given = _write(tmp_path / "given.mcap", feed_given, threaded)
    calls.clear()
    deferred = _write(tmp_path / "deferred.mcap", feed_deferred, threaded)
    assert deferred == given
    assert len(calls) <= len({tuple(c.items()) for c in levels})
    with open_log(tmp_path / "deferred.mcap") as log:
        force = log.fsr().force_n
    assert np.allclose(force[4::5], [[0.02 * c for c in frames[i].counts.values()]
                                      for i in range(4, 1500, 5)])  # fmt: skip


def test_deferred_forces_with_other_pad_sets_take_the_general_path(
    tmp_path: Path, fixed_start: None
) -> None:
    """A frame with other pads (or a conversion missing one) goes through the general path:
    every frame converted, the bytes as if given."""
    frames = [FsrFrame(i * 2_000_000, {f: i % 3 for f in FINGERS}) for i in range(300)]
    frames[100] = FsrFrame(frames[100].stamp_ns, {"ff": 7, "th": 1})

    def convert(fr: FsrFrame) -> FsrForces:
        return FsrForces(fr.stamp_ns, {p: 0.1 * c for p, c in fr.counts.items()})

    def feed(deferred: bool) -> Callable[[TrialRecorder], None]:
        def run(rec: TrialRecorder) -> None:
            if deferred:
                rec.defer_fsr_forces(convert)
            for fr in frames:
                rec.fsr(fr, None if deferred else convert(fr))

        return run

    assert _write(tmp_path / "a.mcap", feed(True)) == _write(tmp_path / "b.mcap", feed(False))

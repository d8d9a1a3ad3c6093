"""A tick's FSR readings as rows (issue 14): the simulated rig's ``read_fsr_block`` holds the
frames ``read_fsr`` gives, and a trial that hands the rows to the recorder (``fsr_block``)
writes the log the per-frame path writes, byte for byte. The truth rows a trial without a log
never reads (``skip_truth``) leave its result as it was."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from graspctl.frames import FsrFrame
from graspctl.recording import TrialRecorder
from graspctl.recording.api import FsrBlock, NullRecorder
from graspctl.rig.sim.readers import SimFsr, SimTruthSource
from graspctl.session import TrialSetup, open_trial
from tests.sim.block_logs import lockstep, pinned_recorder, trial_log


def test_block_holds_the_frames_read_fsr_gives() -> None:
    for a, b in lockstep(seed=2, repeats=3):
        frames = a.fsr.read_fsr()
        block = b.fsr.read_fsr_block()  # type: ignore[attr-defined]
        assert block.frames() == frames
        assert block.last == (frames[-1] if frames else None)
        assert len(block.counts) == len(block.stamps) == len(frames)


class _Frames(NullRecorder):
    """Keeps fsr()'s frames: a NullRecorder subclass gets a block through fsr()."""

    def __init__(self) -> None:
        super().__init__()
        self.got: list[tuple[FsrFrame, Any]] = []

    def fsr(self, frame: FsrFrame, forces: Any) -> None:
        self.got.append((frame, forces))


def test_null_recorder_subclass_gets_the_block_as_frames() -> None:
    last = FsrFrame(30, {"ff": 3})
    rec = _Frames()
    rec.fsr_block(FsrBlock([10, 20, 30], [[1], [2], [3]], ("ff",), last), "forces")  # type: ignore[arg-type]
    assert rec.got == [(FsrFrame(10, {"ff": 1}), None), (FsrFrame(20, {"ff": 2}), None),
                       (last, "forces")]  # fmt: skip


def test_a_trial_writes_the_same_log_through_blocks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[str] = []
    real = TrialRecorder.fsr_block

    def counted(self: TrialRecorder, block: FsrBlock, forces: Any) -> None:
        calls.append("block")
        real(self, block, forces)

    monkeypatch.setattr(TrialRecorder, "fsr_block", counted)
    with_blocks = trial_log(tmp_path / "blocks.mcap", monkeypatch, None)
    assert calls, "the trial did not take the block path"
    n = len(calls)
    frames = trial_log(tmp_path / "frames.mcap", monkeypatch, (SimFsr, "read_fsr_block"))
    assert len(calls) == n
    assert with_blocks == frames


def test_frames_and_blocks_mixed_in_one_chunk_write_the_frames_bytes(tmp_path: Path) -> None:
    pads = ("ff", "mf", "rf", "lf", "th")

    def convert(fr: FsrFrame) -> Any:
        from graspctl.frames import FsrForces

        return FsrForces(fr.stamp_ns, {k: v * 0.01 + 0.5 for k, v in fr.counts.items()})

    ticks = []
    for t in range(40):
        stamps = [t * 10_000_000 + k * 2_000_000 for k in range(5 if t % 3 else 1)]
        rows = [[(t * 7 + k * 3 + j) % 11 for j in range(5)] for k in range(len(stamps))]
        last = FsrFrame(stamps[-1], dict(zip(pads, rows[-1], strict=True)))
        ticks.append(FsrBlock(stamps, rows, pads, last))

    def write(path: Path, how: str) -> bytes:
        rec = pinned_recorder(path, 0.13)
        rec.defer_fsr_forces(convert)
        for i, b in enumerate(ticks):
            forces = convert(b.last)  # type: ignore[arg-type]
            if how == "blocks" or (how == "mixed" and i % 4 in (1, 2)):
                rec.fsr_block(b, forces)
            else:
                frs = b.frames()
                for f in frs[:-1]:
                    rec.fsr(f, None)
                rec.fsr(frs[-1], forces)
        rec.close("success", {})
        return path.read_bytes()

    ref = write(tmp_path / "f.mcap", "frames")
    assert write(tmp_path / "b.mcap", "blocks") == ref
    assert write(tmp_path / "m.mcap", "mixed") == ref


def test_skip_truth_keeps_the_last_truth_read_truth_gives() -> None:
    for a, b in lockstep(seed=2, repeats=2):
        assert a.truth is not None and b.truth is not None
        got = a.truth.read_truth()
        b.truth.skip_truth()  # type: ignore[attr-defined]
        assert b.truth.read_truth() == got[-1:]


def test_a_trial_without_a_log_skipping_the_truth_ends_the_same(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    def result(skip: bool) -> dict[str, Any]:
        with monkeypatch.context() as mp:
            if not skip:
                mp.delattr(SimTruthSource, "skip_truth")
            calls: list[int] = []
            if skip:
                real = SimTruthSource.skip_truth
                mp.setattr(SimTruthSource, "skip_truth", lambda self: calls.append(1) or real(self))
            with open_trial(TrialSetup(object_name="bottle", seed=6)) as tr:
                res = tr.run()
            assert bool(calls) == skip
        out = res.summary()
        out.pop("wall_s")
        out["final_object_height_m"] = res.final_object_height_m
        return out

    assert result(True) == result(False)

"""The simulator's truth as rows (issue 14): the simulated rig's ``read_truth_block`` holds the
frames ``read_truth`` gives, and a recorder given the rows (``truth_block``) writes the log the
frames write, byte for byte: alone, mixed with frames in one chunk, cut by chunk boundaries
inside a block, and in a whole trial with /tf (which places the object from the truth). Also
the trial loop's one-call feed, ``sensors``, against the calls it stands for."""

from __future__ import annotations

import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from graspctl.frames import FINGERS
from graspctl.live.hand_model import model_for_trial
from graspctl.recording import TrialRecorder
from graspctl.recording.api import TruthBlock
from graspctl.rig.sim import readers
from graspctl.rig.sim.readers import SimTruthSource
from graspctl.session import TrialSetup, open_trial
from tests.sim.block_logs import PINNED_NS, lockstep


def test_block_holds_the_frames_read_truth_gives() -> None:
    for a, b in lockstep(seed=3, repeats=3):
        assert a.truth is not None and b.truth is not None
        frames = a.truth.read_truth()
        block = b.truth.read_truth_block()  # type: ignore[attr-defined]
        assert block.frames() == frames
        assert block.last() == (frames[-1] if frames else None)
        assert len(block.rows) == len(block.stamps) == len(frames)


def _blocks(n_ticks: int, z_rest: float = 0.07) -> list[TruthBlock]:
    rng = np.random.default_rng(11)
    make = partial(readers._truth_frames, z_rest)
    out = []
    for t in range(n_ticks):
        k = 1 if t % 4 else 3  # now and then several rows in one read
        stamps = [t * 10_000_000 + j * 3_000_000 + 7 for j in range(k)]
        rows = rng.normal(size=(k, 4 * len(FINGERS) + 9))
        rows[:, -2:] = rng.integers(0, 2, size=(k, 2))  # touched, on the table
        out.append(TruthBlock(stamps, rows.tolist(), tuple(FINGERS), z_rest, make))
    return out


def _write(path: Path, blocks: list[TruthBlock], how: str, **kw: Any) -> bytes:
    rec = TrialRecorder(path, {}, threaded=False, **kw)
    real = time.time_ns
    time.time_ns = lambda: PINNED_NS  # type: ignore[assignment]
    try:
        rec.open()
    finally:
        time.time_ns = real  # type: ignore[assignment]
    for i, b in enumerate(blocks):
        if how == "rows" or (how == "mixed" and i % 5 in (1, 2, 3)):
            rec.truth_block(b)
        else:
            for t in b.frames():
                rec.truth(t)
    rec.close("success", {})
    return path.read_bytes()


@pytest.mark.parametrize("kw", [{"flush_interval_s": 0.13}, {"max_pending": 10}])
def test_rows_write_the_frames_bytes(tmp_path: Path, kw: dict[str, Any]) -> None:
    blocks = _blocks(60)
    ref = _write(tmp_path / "f.mcap", blocks, "frames", **kw)
    assert _write(tmp_path / "r.mcap", blocks, "rows", **kw) == ref
    assert _write(tmp_path / "m.mcap", blocks, "mixed", **kw) == ref


def test_rows_of_two_layouts_in_a_chunk_go_as_frames(tmp_path: Path) -> None:
    blocks = _blocks(20)[:10] + _blocks(20, z_rest=0.02)[10:]  # the resting height changes
    ref = _write(tmp_path / "f.mcap", blocks, "frames", flush_interval_s=1.0)
    assert _write(tmp_path / "r.mcap", blocks, "rows", flush_interval_s=1.0) == ref


def _trial_log(path: Path, monkeypatch: pytest.MonkeyPatch, rows: bool) -> tuple[bytes, Any]:
    """A 2 s bottle trial (seed 6) logged with /tf and the wall clock pinned, the truth as
    rows or (``read_truth_block`` taken away) as frames; the log and the final height."""
    with monkeypatch.context() as mp:
        if not rows:
            mp.delattr(SimTruthSource, "read_truth_block")
        with open_trial(TrialSetup(object_name="bottle", seed=6, max_duration_s=2.0)) as trial:
            hand = model_for_trial(trial.rig, None, None, 6)
            rec = TrialRecorder(path, {"seed": 6}, threaded=False, flush_interval_s=0.37,
                                hand_model=hand)  # fmt: skip
            mp.setattr(time, "time_ns", lambda: PINNED_NS)
            rec.open()
            trial.recorder = rec
            res = trial.run()
            rec.close("success", {})
    return path.read_bytes(), res.final_object_height_m


def test_a_trial_writes_the_same_log_through_truth_blocks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[int] = []
    real = TrialRecorder.truth_block

    def counted(self: TrialRecorder, block: TruthBlock) -> None:
        calls.append(len(block.stamps))
        real(self, block)

    monkeypatch.setattr(TrialRecorder, "truth_block", counted)
    with_rows = _trial_log(tmp_path / "rows.mcap", monkeypatch, True)
    assert calls, "the trial did not take the row path"
    n = len(calls)
    frames = _trial_log(tmp_path / "frames.mcap", monkeypatch, False)
    assert len(calls) == n
    assert with_rows[1] is not None
    assert with_rows == frames


def test_sensors_writes_what_the_five_calls_write(tmp_path: Path) -> None:
    """TrialRecorder.sensors (a tick's readings in one call) against biotac_block, fsr_block,
    joints, arm and truth_block, with chunks cut by time and by count inside ticks."""
    from graspctl.frames import ArmState, JointState
    from graspctl.recording.api import FsrBlock
    from tests.sim.block_logs import lockstep

    ticks = []
    for k, (rig, _b) in enumerate(lockstep(seed=5, repeats=2)):
        assert rig.truth is not None
        bt = rig.tactile.read_biotac_block()  # type: ignore[attr-defined]
        fb = rig.fsr.read_fsr_block()  # type: ignore[attr-defined]
        tb = rig.truth.read_truth_block()  # type: ignore[attr-defined]
        joints = JointState(bt.frames[-1].stamp_ns if bt.frames else k, {"j": 0.1 * k}, {})
        arm = ArmState(joints.stamp_ns, 0.01 * k, 0.0)
        ticks.append((bt, fb, joints, arm, tb))

    def write(path: Path, merged: bool, **kw: Any) -> bytes:
        rec = TrialRecorder(path, {}, threaded=False, **kw)
        real = time.time_ns
        time.time_ns = lambda: PINNED_NS  # type: ignore[assignment]
        try:
            rec.open()
        finally:
            time.time_ns = real  # type: ignore[assignment]
        for bt, fb, joints, arm, tb in ticks:
            forces = None  # no converter: no forces
            assert isinstance(fb, FsrBlock)
            if merged:
                rec.sensors(bt, fb, forces, joints, arm, tb)
            else:
                rec.biotac_block(bt)
                rec.fsr_block(fb, forces)
                rec.joints(joints)
                rec.arm(arm)
                rec.truth_block(tb)
        rec.close("success", {})
        return path.read_bytes()

    for kw in ({"flush_interval_s": 0.011}, {"max_pending": 13}, {}):
        assert write(tmp_path / "m.mcap", True, **kw) == write(tmp_path / "a.mcap", False, **kw)

"""A tick's BioTac readings with their rows (issue 14): the simulated rig's
``read_biotac_block`` gives the frames ``read_biotac`` gives plus rows holding the same values,
and a trial that hands them to the recorder (``biotac_block``) writes the log the frame path
writes, byte for byte, with the same frames reaching the controller."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from graspctl.frames import FINGERS
from graspctl.profiles import load_object, load_rig
from graspctl.recording import TrialRecorder, tactile
from graspctl.recording.api import BioTacBlock
from graspctl.rig.sim import SimRig
from graspctl.rig.sim.readers import SimTactile
from tests.sim.block_logs import WAITS_NS, lockstep, pinned_recorder, trial_log


def test_block_holds_the_frames_read_biotac_gives_and_their_rows() -> None:
    for a, b in lockstep(seed=2, repeats=3):
        frames = a.tactile.read_biotac()
        block = b.tactile.read_biotac_block()  # type: ignore[attr-defined]
        assert len(block.frames) == len(frames)
        for x, y in zip(block.frames, frames, strict=True):
            assert (x.finger, x.stamp_ns, x.pdc, x.tdc, x.tac) == (
                y.finger, y.stamp_ns, y.pdc, y.tdc, y.tac)  # fmt: skip
            assert np.array_equal(x.electrodes, y.electrodes)
            assert np.array_equal(x.pac, y.pac)
            assert (x.pac_start_ns, x.pac_rate_hz) == (y.pac_start_ns, y.pac_rate_hz)
        assert block.rows is not None
        i = 0
        for r in block.rows:  # the rows hold each frame's values, FINGERS order a stamp
            for k, stamp in enumerate(r.stamps):
                for j, finger in enumerate(FINGERS):
                    f = frames[i]
                    i += 1
                    assert (f.finger, f.stamp_ns) == (finger, stamp)
                    assert [f.pdc, f.tdc, f.tac] == r.values[k, j].tolist()
                    assert np.array_equal(f.electrodes, r.electrodes[k, j])
                    assert np.array_equal(f.pac, r.pac[k][j])
                    assert f.pac_start_ns == r.pac_start[k]
                    assert f.pac_rate_hz == block.pac_rate_hz
        assert i == len(frames)


def test_an_absent_finger_gives_no_rows() -> None:
    with SimRig(load_rig("sim"), load_object("bottle"), seed=0, absent=("mf",)) as rig:
        rig.clock.wait_until(50_000_000)
        block = rig.tactile.read_biotac_block()  # type: ignore[attr-defined]
        assert block.frames and block.rows is None


def test_a_trial_writes_the_same_log_through_biotac_blocks(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[bool] = []
    real = TrialRecorder.biotac_block

    def counted(self: TrialRecorder, block: BioTacBlock) -> None:
        calls.append(block.rows is not None)
        real(self, block)

    monkeypatch.setattr(TrialRecorder, "biotac_block", counted)
    used = _rows_used(monkeypatch)
    with_blocks = trial_log(tmp_path / "blocks.mcap", monkeypatch, None)
    assert calls and all(calls) and all(used), "the trial did not take the rows path"
    used.clear()
    n = len(calls)
    frames = trial_log(tmp_path / "frames.mcap", monkeypatch, (SimTactile, "read_biotac_block"))
    assert len(calls) == n and not used
    assert with_blocks == frames


def test_frames_and_blocks_mixed_in_one_chunk_write_the_frames_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    rig_p, obj = load_rig("sim"), load_object("bottle")
    ticks: list[BioTacBlock] = []
    with SimRig(rig_p, obj, 3) as rig:
        t = 0
        # 10 ms ticks (one stamp each: the rows path) with uneven waits between (0 and several)
        for w in [10_000_000] * 30 + WAITS_NS + [10_000_000] * 30 + WAITS_NS[1:4]:
            t += w
            rig.clock.wait_until(t)
            ticks.append(rig.tactile.read_biotac_block())  # type: ignore[attr-defined]

    def write(path: Path, how: str) -> bytes:
        rec = pinned_recorder(path, 0.05)
        for i, b in enumerate(ticks):
            if how == "blocks" or (how == "mixed" and i % 4 in (1, 2)):
                rec.biotac_block(b)
            else:
                rec.biotac(b.frames)
        rec.close("success", {})
        return path.read_bytes()

    ref = write(tmp_path / "f.mcap", "frames")
    used = _rows_used(monkeypatch)
    assert write(tmp_path / "b.mcap", "blocks") == ref
    assert any(used) and not all(used), "the rows path and the fallback both taken"
    assert write(tmp_path / "m.mcap", "mixed") == ref


def _rows_used(monkeypatch: pytest.MonkeyPatch) -> list[bool]:
    """Whether each chunk's BioTac columns came from the rows (tactile._row_columns)."""
    used: list[bool] = []
    real = tactile._row_columns

    def noted(*a: Any) -> Any:
        cols = real(*a)
        used.append(bool(cols))
        return cols

    monkeypatch.setattr(tactile, "_row_columns", noted)
    return used

"""The sim rig's frame building (graspctl/rig/sim/emit.py) on its own: BioTac frames that take
the queued PAC samples up to their stamps, over several stamps a batch; counts that are not
one row of five fingers a stamp refused (the zips there are not strict: the lengths are
checked once), and the one-reading FSR frame equal to the list path's."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from graspctl.frames import FINGERS
from graspctl.rig.sim import emit


def _engine(npac: int) -> Any:
    pac = np.arange(5 * npac, dtype=np.int32).reshape(5, npac)
    return SimpleNamespace(
        pac_pending=pac,
        pac_pending_j=1,
        pac_period=500_000.0,
        _pac_int=True,
        pac_rate_hz=2000.0,
        _absent_idx=[],
        out_bt=[],
        bt_rows=[],
    )


def test_frames_take_their_pac_samples_up_to_their_stamps() -> None:
    e = _engine(40)  # PAC samples 1..40 at 0.5 ms: up to 20 ms
    stamps = [10_000_000, 20_000_000]
    scal = np.arange(2 * 5 * 3, dtype=np.int32).reshape(2, 5, 3)
    elec = np.arange(2 * 5 * 24, dtype=np.int32).reshape(2, 5, 24)
    emit.biotac_frames(e, stamps, scal, elec)
    frames = e.out_bt
    assert [f.finger for f in frames] == list(FINGERS) * 2
    for k, fr in enumerate(frames):
        s, f = divmod(k, 5)
        assert fr.stamp_ns == stamps[s]
        assert (fr.pdc, fr.tdc, fr.tac) == tuple(scal[s, f].tolist())
        assert np.array_equal(fr.electrodes, elec[s, f])
        # samples j = 1..20 (stamp 0.5..10 ms) go with the first, 21..40 with the second
        want = np.arange(5 * 40).reshape(5, 40)[f, 20 * s : 20 * s + 20]
        assert np.array_equal(fr.pac, want)
        assert fr.pac_start_ns == (1 + 20 * s) * 500_000
    assert e.pac_pending.shape == (5, 0) and e.pac_pending_j == 41
    (rows,) = e.bt_rows
    assert rows.stamps == stamps and rows.pac_start == [500_000, 10_500_000]


@pytest.mark.parametrize(
    "stamps, scal_shape, elec_shape",
    [
        ([10_000_000], (2, 5, 3), (2, 5, 24)),  # more rows than stamps
        ([10_000_000], (1, 5, 3), (1, 4, 24)),  # a finger short
        ([10_000_000], (1, 4, 3), (1, 4, 24)),  # four fingers a row
    ],
)
def test_counts_not_a_row_of_five_fingers_a_stamp_are_refused(
    stamps: list[int], scal_shape: tuple[int, ...], elec_shape: tuple[int, ...]
) -> None:
    e = _engine(20)
    with pytest.raises(ValueError, match="not one row of 5 fingers a stamp"):
        emit.biotac_frames(
            e, stamps, np.zeros(scal_shape, dtype=np.int32), np.zeros(elec_shape, dtype=np.int32)
        )
    assert e.out_bt == []


def test_one_fsr_frame_is_the_list_paths() -> None:
    out: list[Any] = []
    emit.fsr_frames(out, [2_000_000, 4_000_000], [[1, 2, 3, 4, 5], [6, 7, 8, 9, 10]])
    one = emit.fsr_frame(4_000_000, [6, 7, 8, 9, 10])
    assert one == out[-1] and vars(one) == vars(out[-1])
    assert list(one.counts) == list(FINGERS)

"""The simulated rig's frames from its sensor pipeline's counts: BioTac (each with the PAC samples
taken up to its stamp), FSR and ground truth.

Both pipelines (the engine's numpy one and :mod:`.fast_pipeline`) end here. A control tick
builds about a dozen frames (five BioTac, five FSR at 500 Hz, one truth); this was about a third
of the pipeline's Python time, so each frame is made the way :func:`graspctl.frames.frozen_new`
makes it (no ``__init__``, the field dict set at once) with that call inlined: one Python call
fewer per frame, the same object (tests/sim/test_sim_kernels.py compares the fields).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from graspctl.frames import FINGERS, SHADOW_ABSENT_PDC, BioTacFrame, FsrFrame, SimTruth
from graspctl.recording.api import BioTacRows

if TYPE_CHECKING:
    from graspctl.rig.sim.engine import Engine

_NF = len(FINGERS)
_new = object.__new__
_put = object.__setattr__
_tuple_new = tuple.__new__


def fsr_frames(out: list[FsrFrame], stamps: list[int], counts: list[list[int]]) -> None:
    """One :class:`FsrFrame` per stamp (``counts``: one row of five pads each) onto ``out``."""
    add = out.append
    f0, f1, f2, f3, f4 = FINGERS
    for stamp, (c0, c1, c2, c3, c4) in zip(stamps, counts, strict=True):
        fr = _new(FsrFrame)
        _put(
            fr, "__dict__", {"stamp_ns": stamp, "counts": {f0: c0, f1: c1, f2: c2, f3: c3, f4: c4}}
        )
        add(fr)


def fsr_frame(stamp: int, counts: list[int]) -> FsrFrame:
    """:func:`fsr_frames`' frame of one reading (the controller's, every tick), built alone."""
    c0, c1, c2, c3, c4 = counts
    f0, f1, f2, f3, f4 = FINGERS
    fr = _new(FsrFrame)
    _put(fr, "__dict__", {"stamp_ns": stamp, "counts": {f0: c0, f1: c1, f2: c2, f3: c3, f4: c4}})
    return fr


def queue_pac(e: Engine, pac: npt.NDArray[np.int32], p0: int) -> None:
    """Append this batch's PAC counts (fingers x samples, the first sample's index ``p0``) to
    those not yet in a BioTac frame."""
    pending = e.pac_pending
    if pending is not None and pending.shape[1]:
        pac = np.concatenate((pending, pac), axis=1)
    else:
        e.pac_pending_j = p0
    e.pac_pending = pac


def biotac_frames(
    e: Engine, stamps: list[int], scal: npt.NDArray[np.int32], elec: npt.NDArray[np.int32]
) -> None:
    """BioTac frames onto ``e.out_bt`` (``scal``: PDC, TDC, TAC, stamps x fingers x 3; ``elec``:
    the electrodes, stamps x fingers x 24); each takes the queued PAC samples up to its stamp.
    The same readings go onto ``e.bt_rows`` as :class:`BioTacRows` (the lists and arrays the
    frames hold: a recorder's columns without walking the frames), unless a finger is absent."""
    pac = e.pac_pending
    if pac is None:
        pac = np.zeros((_NF, 0), dtype=np.int32)
    npend = pac.shape[1]
    pj = e.pac_pending_j
    period = e.pac_period
    p_int = int(period) if e._pac_int else 0
    rate = e.pac_rate_hz
    absent = e._absent_idx
    out = e.out_bt
    add = out.append
    start = 0
    segs: list[npt.NDArray[np.int32]] = []
    starts: list[int] = []
    # The zips below are not strict: at its end a strict zip asks each iterator for one more
    # item, and an array's iterator answers with an IndexError (an exception made, message
    # and all, then dropped), three a tick here, ~20 us of the trial's ~75 us in this function
    # (alternated calls in one trial). The lengths are checked here instead, once.
    if not len(stamps) == scal.shape[0] == elec.shape[0] or not (
        _NF == scal.shape[1] == elec.shape[1] == pac.shape[0]
    ):
        raise ValueError(
            f"biotac_frames: {len(stamps)} stamps, counts {scal.shape} and {elec.shape}, "
            f"PAC {pac.shape}: not one row of {_NF} fingers a stamp"
        )
    for stamp, sc, el5 in zip(stamps, scal.tolist(), elec, strict=False):
        # last PAC sample with round(j * period) <= stamp
        if p_int:
            j = stamp // p_int
        else:
            j = int(stamp // period)
            while round((j + 1) * period) <= stamp:
                j += 1
            while j >= 0 and round(j * period) > stamp:
                j -= 1
        end = min(max(j - pj + 1, start), npend)
        j0 = pj + start
        p0 = (j0 * p_int if p_int else round(j0 * period)) if end > start else stamp
        seg = pac if start == 0 and end == npend else pac[:, start:end]
        segs.append(seg)
        starts.append(p0)
        for finger, (pdc, tdc, tac), el, sg in zip(FINGERS, sc, el5, seg, strict=False):
            fr = _new(BioTacFrame)
            _put(
                fr,
                "__dict__",
                {
                    "finger": finger,
                    "stamp_ns": stamp,
                    "pdc": pdc,
                    "tdc": tdc,
                    "tac": tac,
                    "electrodes": el,
                    "pac": sg,
                    "pac_start_ns": p0,
                    "pac_rate_hz": rate,
                },
            )
            add(fr)
        for fi in absent:  # what a Shadow hand publishes for a disconnected BioTac
            out[-_NF + fi] = BioTacFrame(
                FINGERS[fi],
                stamp,
                SHADOW_ABSENT_PDC,
                0,
                0,
                e._zero_e,
                np.zeros(end - start, dtype=np.int32),
                p0,
                rate,
            )
        start = end
    if not absent:
        # the named tuple made as its __new__ makes it (tuple.__new__), a Python call fewer
        e.bt_rows.append(_tuple_new(BioTacRows, (stamps, scal, elec, segs, starts)))
    e.pac_pending = pac[:, start:]
    e.pac_pending_j = pj + start


def truth_frames(
    out: list[SimTruth], z_rest: float, stamps: list[int], rows: list[list[float]]
) -> None:
    """Truth frames onto ``out`` from rows [normal x5, tangential x5, slip x5, FSR force x5,
    object position x3, quaternion x4, touched by the hand, touching the table]; the object's
    height is above ``z_rest``."""
    f0, f1, f2, f3, f4 = FINGERS
    for stamp, r in zip(stamps, rows, strict=True):
        touching = r[27] > 0
        fr = _new(SimTruth)
        _put(
            fr,
            "__dict__",
            {
                "stamp_ns": stamp,
                "normal_force_n": {f0: r[0], f1: r[1], f2: r[2], f3: r[3], f4: r[4]},
                "tangential_force_n": {f0: r[5], f1: r[6], f2: r[7], f3: r[8], f4: r[9]},
                "slip_speed_mps": {f0: r[10], f1: r[11], f2: r[12], f3: r[13], f4: r[14]},
                "fsr_force_n": {f0: r[15], f1: r[16], f2: r[17], f3: r[18], f4: r[19]},
                "object_pos_m": (r[20], r[21], r[22]),
                "object_quat": (r[23], r[24], r[25], r[26]),
                "object_height_m": r[22] - z_rest,
                "object_in_contact": touching,
                "object_held": touching and not r[28] > 0,
            },
        )
        out.append(fr)

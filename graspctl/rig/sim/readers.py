"""The simulated rig's clock and sensor readers: what :class:`~.rig.SimRig` hands the trial
loop from its engine's output buffers (split out of rig.py, which holds the engine).

The FSR readings and the truth wait in the engine as rows (stamps and values), not frames:
``read_fsr`` makes every frame, ``read_fsr_block`` only the last one (the controller's) and
hands the rows over as an :class:`~graspctl.recording.api.FsrBlock`, for a recorder that keeps
rows, or none (the trial loop without a log: four frames fewer a tick at 500 Hz);
``skip_truth`` drops the truth rows a trial without a log or a display never reads (it keeps
the last), and ``read_truth_block`` hands them over as a
:class:`~graspctl.recording.api.TruthBlock` to a recorder that keeps rows (the trial loop with
a log and no display: one frame a tick fewer). The frames are the same either way
(tests/sim/test_fsr_block.py, tests/recording/test_truth_block.py).

The BioTac frames are all made (the controller reads every one), but the engine also keeps
the rows they view (``emit.biotac_frames``: the PDC/TDC/TAC and electrode arrays, the PAC
segments and their start stamps); ``read_biotac_block`` hands both over, so a recorder takes
its columns from the rows instead of ~20 attribute reads a frame
(tests/sim/test_biotac_block.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import TYPE_CHECKING

from graspctl.errors import SensorAbsentError
from graspctl.frames import FINGERS, BioTacFrame, FsrFrame, SimTruth
from graspctl.recording.api import BioTacBlock, FsrBlock, TruthBlock
from graspctl.rig.sim import emit

if TYPE_CHECKING:
    from graspctl.rig.sim.rig import SimRig

_PADS = tuple(FINGERS)
# The readers take the engine as ``rig._engine or rig._eng()``: the attribute, one Python call
# fewer a read (a few reads a tick); ``_eng()`` only for its error when the rig is not connected.


def _truth_frames(z_rest: float, stamps: list[int], rows: list[list[float]]) -> list[SimTruth]:
    out: list[SimTruth] = []
    emit.truth_frames(out, z_rest, stamps, rows)
    return out


class SimClock:
    """Simulated time: ``wait_until`` steps the physics."""

    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    def now_ns(self) -> int:
        e = self._rig._engine or self._rig._eng()
        return e.steps * e.dt_ns  # e.now_ns()

    def wait_until(self, t_ns: int) -> None:
        (self._rig._engine or self._rig._eng()).advance_to(t_ns)


class SimTactile:
    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    @property
    def fingers(self) -> Sequence[str]:
        return FINGERS

    def read_biotac(self) -> list[BioTacFrame]:
        return self._take().frames

    def read_biotac_block(self) -> BioTacBlock:
        """``read_biotac``'s frames with the rows they were made from (none when a finger is
        absent: its frames are stand-ins, not rows)."""
        return self._take()

    def _take(self) -> BioTacBlock:
        if "biotac" in self._rig.missing:
            raise SensorAbsentError("no BioTac data: the tactile sensors are not connected")
        e = self._rig._engine or self._rig._eng()
        out, e.out_bt = e.out_bt, []
        rows, e.bt_rows = e.bt_rows, []
        return BioTacBlock(out, None if e._absent_idx else rows, e.pac_rate_hz)


class SimFsr:
    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    @property
    def pads(self) -> Sequence[str]:
        return FINGERS

    def read_fsr(self) -> list[FsrFrame]:
        if "fsr" in self._rig.missing:
            raise SensorAbsentError("no FSR data: the FSR pads' Arduino is not connected")
        e = self._rig._eng()
        stamps, rows = e.fsr_stamps, e.fsr_rows
        e.fsr_stamps, e.fsr_rows = [], []
        out: list[FsrFrame] = []
        emit.fsr_frames(out, stamps, rows)
        return out

    def read_fsr_block(self) -> FsrBlock:
        """The readings since the last read as rows, the last one also as its frame."""
        if "fsr" in self._rig.missing:
            raise SensorAbsentError("no FSR data: the FSR pads' Arduino is not connected")
        e = self._rig._engine or self._rig._eng()
        stamps, rows = e.fsr_stamps, e.fsr_rows
        e.fsr_stamps, e.fsr_rows = [], []
        last = emit.fsr_frame(stamps[-1], rows[-1]) if stamps else None
        return FsrBlock(stamps, rows, _PADS, last)


class SimTruthSource:
    def __init__(self, rig: SimRig) -> None:
        self._rig = rig
        self._make: Callable[[list[int], list[list[float]]], list[SimTruth]] | None = None
        self._z_rest = 0.0

    def read_truth(self) -> list[SimTruth]:
        e = self._rig._eng()
        stamps, rows = e.truth_stamps, e.truth_rows
        e.truth_stamps, e.truth_rows = [], []
        out: list[SimTruth] = []
        emit.truth_frames(out, e.z_rest, stamps, rows)
        return out

    def read_truth_block(self) -> TruthBlock:
        """The truth rows since the last read, as they wait (no frame made): ``read_truth``'s
        frames are ``block.frames()``."""
        e = self._rig._engine or self._rig._eng()
        stamps, rows = e.truth_stamps, e.truth_rows
        e.truth_stamps, e.truth_rows = [], []
        make = self._make
        if make is None or self._z_rest != e.z_rest:
            make = self._make = partial(_truth_frames, e.z_rest)
            self._z_rest = e.z_rest
        return TruthBlock(stamps, rows, _PADS, e.z_rest, make)

    def skip_truth(self) -> None:
        """Drop every truth row not yet read but the latest: for a reader that only wants
        the last truth (the trial loop without a log or a display), which ``read_truth``
        then gives as ever, without a frame made per tick."""
        e = self._rig._engine or self._rig._eng()
        if len(e.truth_stamps) > 1:
            del e.truth_stamps[:-1], e.truth_rows[:-1]

"""What a trial feeds a recorder: the typed :class:`Recorder` protocol and :class:`NullRecorder`.

The trial loop and the session depend on this module only, never on the MCAP writer: importing
it loads no mcap, zstandard or numpy (the frames carry arrays made elsewhere), so a trial run
without a log (``--no-log``, benchmarks) pays for none of them.
:class:`~graspctl.recording.writer.TrialRecorder` is the recorder that writes a log.

Ownership: a recorder keeps what it is given by reference until its chunk is written, so
callers hand over frozen frames, ControllerState and a fresh ``detail`` mapping per event.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

from graspctl.frames import (
    ArmCommand,
    ArmState,
    BioTacFrame,
    FsrForces,
    FsrFrame,
    HandCommand,
    JointState,
    SimTruth,
)

if TYPE_CHECKING:
    from graspctl.control.grasp import ControllerState


class BioTacRows(NamedTuple):
    """A run of BioTac readings as the simulator computed them, every finger each stamp (in
    ``FINGERS`` order): the values its frames hold, kept as the rows and arrays they view."""

    stamps: list[int]
    values: Any  # int array (stamps, fingers, 3): pdc, tdc, tac
    electrodes: Any  # int array (stamps, fingers, electrodes)
    pac: list[Any]  # per stamp: int array (fingers, samples), its frames' PAC samples
    pac_start: list[int]  # per stamp: its frames' pac_start_ns


class BioTacBlock(NamedTuple):
    """A tick's BioTac readings: ``frames`` is what ``read_biotac`` gives (the controller
    reads every one, so they are made anyway); ``rows`` the same readings as
    :class:`BioTacRows` (None where the rig has none for them, e.g. a disconnected finger's
    stand-in frames), from which a recorder takes its columns without walking the frames
    (the simulator's ``read_biotac_block``, a recorder's ``biotac_block``)."""

    frames: list[BioTacFrame]
    rows: list[BioTacRows] | None
    pac_rate_hz: float


class FsrBlock(NamedTuple):
    """A tick's FSR readings as rows: what :meth:`Rig.fsr.read_fsr` would give as frames,
    from a rig that can hand them over so (the simulator's ``read_fsr_block``).

    ``counts[i]`` are the pads' counts at ``stamps[i]`` in ``pads`` order; ``last`` is the
    last reading as the frame ``read_fsr`` would have made (the one the controller reads).
    :meth:`frames` makes the others (equal to ``read_fsr``'s): a recorder that keeps rows
    needs no frame for them, and a trial without a log builds none (4 of 5 at 500 Hz). A
    named tuple: made once a tick, in about a fifth of a frozen dataclass's time. Like the
    frames, its lists are handed over: a recorder may keep them until its chunk is written
    (the simulator gives new ones at each read)."""

    stamps: list[int]
    counts: list[list[int]]
    pads: tuple[str, ...]
    last: FsrFrame | None

    def frames(self) -> list[FsrFrame]:
        """Every reading as the frame ``read_fsr`` would have made."""
        pads = self.pads
        out = [
            FsrFrame(s, dict(zip(pads, c, strict=True)))
            for s, c in zip(self.stamps[:-1], self.counts[:-1], strict=True)
        ]
        if self.last is not None:
            out.append(self.last)
        return out


class TruthBlock(NamedTuple):
    """The simulator's truth since the last read as rows (the simulator's
    ``read_truth_block``, a recorder's ``truth_block``): what ``read_truth`` would give as
    frames, with no frame made. With k = ``len(fingers)``, a row holds the fingertips' normal
    forces [0, k), tangential forces [k, 2k), slip speeds [2k, 3k) and the pads' true FSR
    forces [3k, 4k) (pads are ``fingers``, in their order), the object's position x y z
    [4k, 4k + 3) and quaternion w x y z [4k + 3, 4k + 7), whether the hand touches it
    (4k + 7, > 0) and whether it touches the table (4k + 8, > 0); its height is z - ``z_rest``.
    ``to_frames(stamps, rows)`` makes the frames ``read_truth`` gives (:meth:`frames`). Like
    the FSR rows, its lists are handed over: a recorder may keep them until its chunk is
    written."""

    stamps: list[int]
    rows: list[list[float]]
    fingers: tuple[str, ...]
    z_rest: float
    to_frames: Callable[[list[int], list[list[float]]], list[SimTruth]]

    def frames(self) -> list[SimTruth]:
        """Every row as the frame ``read_truth`` would have made."""
        return self.to_frames(self.stamps, self.rows)

    def last(self) -> SimTruth | None:
        """The last row's frame (None when there is none)."""
        if not self.stamps:
            return None
        return self.to_frames(self.stamps[-1:], self.rows[-1:])[0]


class Recorder(Protocol):
    """What the trial loop calls, per tick; each call must return within microseconds."""

    def biotac(self, frames: Sequence[BioTacFrame]) -> None:
        """The BioTac frames of one tick (any fingers).

        A recorder may also take them with their rows, ``biotac_block(block)``
        (:class:`BioTacBlock`): the trial loop uses it where the rig has
        ``read_biotac_block``; the log is the one ``biotac(block.frames)`` writes."""

    def fsr(self, frame: FsrFrame, forces: FsrForces | None) -> None:
        """One FSR reading and its newtons (None when uncalibrated).

        A recorder may also take a tick's readings at once, ``fsr_block(block, forces)``
        (:class:`FsrBlock`, the newtons of its last reading; the others' as ``fsr`` gets
        them without forces): the trial loop uses it where the rig has ``read_fsr_block``
        and every reading but the last goes without its newtons."""

    def joints(self, state: JointState) -> None: ...

    def hand_command(self, cmd: HandCommand) -> None: ...

    def arm_command(self, cmd: ArmCommand) -> None: ...

    def arm(self, state: ArmState) -> None: ...

    def controller_state(self, stamp_ns: int, state: ControllerState) -> None:
        """The state object itself: a recorder encodes what it keeps (nothing, for a null one)."""

    def event(
        self, stamp_ns: int, kind: str, finger: str | None, detail: Mapping[str, Any]
    ) -> None: ...

    def truth(self, t: SimTruth) -> None:
        """The simulator's ground truth (never a real rig's).

        A recorder may also take it as rows, ``truth_block(block)`` (:class:`TruthBlock`):
        the trial loop uses it where the rig has ``read_truth_block``, for the log ``truth``
        of each of ``block.frames()`` writes."""


class NullRecorder:
    """Same interface as :class:`~graspctl.recording.writer.TrialRecorder`; records nothing."""

    records_fsr_forces = False  # the trial loop converts only the last FSR frame (trial.py)

    def __init__(
        self,
        path: Path | None = None,
        metadata: Mapping[str, Any] | None = None,
        attachments: Sequence[Path] = (),
    ) -> None:
        self.path = path
        self.message_counts: dict[str, int] = {}

    def open(self) -> None:
        pass

    def biotac(self, frames: Sequence[BioTacFrame]) -> None:
        pass

    def fsr(self, frame: FsrFrame, forces: FsrForces | None) -> None:
        pass

    def fsr_block(self, block: FsrBlock, forces: FsrForces | None) -> None:
        if type(self).fsr is not NullRecorder.fsr:  # a subclass that keeps fsr()'s frames
            frames = block.frames()
            for f in frames[:-1]:
                self.fsr(f, None)
            if frames:
                self.fsr(frames[-1], forces)

    def joints(self, state: JointState) -> None:
        pass

    def hand_command(self, cmd: HandCommand) -> None:
        pass

    def arm_command(self, cmd: ArmCommand) -> None:
        pass

    def arm(self, state: ArmState) -> None:
        pass

    def controller_state(self, stamp_ns: int, state: ControllerState | Mapping[str, Any]) -> None:
        pass

    def event(
        self, stamp_ns: int, kind: str, finger: str | None, detail: Mapping[str, Any]
    ) -> None:
        pass

    def truth(self, t: SimTruth) -> None:
        pass

    def close(self, outcome: str, summary: Mapping[str, Any]) -> None:
        pass

    def __enter__(self) -> NullRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

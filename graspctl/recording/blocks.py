"""The recorder's row feeds (``biotac_block``, ``fsr_block``, ``truth_block``): a tick's
readings as the simulator keeps them, for the log the per-frame feeds (``biotac``, ``fsr``,
``truth``) would write from their frames, with fewer objects made on the loop and fewer read
at the chunk.

A mixin of :class:`~graspctl.recording.writer.TrialRecorder` (split out of writer.py for its
size): it touches only the recorder's pending chunk and its boundary check. A chunk holds one
form of each: rows given after frames of the same kind go in as frames (and frames after rows
turn the rows into frames first), so the chunks are cut where the frames would cut them.
"""

from __future__ import annotations

from collections.abc import Sequence

from graspctl.frames import ArmState, BioTacFrame, FsrForces, FsrFrame, JointState, SimTruth
from graspctl.recording.api import BioTacBlock, FsrBlock, TruthBlock
from graspctl.recording.encoders import Pending


class BlockFeeds:
    """The row feeds; the recorder's state and per-frame feeds they use are declared here."""

    _p: Pending
    _pending: int
    _flush_at: int
    _max_pending: int

    def _boundary(self, stamp_ns: int) -> None:
        raise NotImplementedError  # the recorder's

    def biotac(self, frames: Sequence[BioTacFrame]) -> None:
        raise NotImplementedError  # the recorder's

    def fsr(self, frame: FsrFrame, forces: FsrForces | None) -> None:
        raise NotImplementedError  # the recorder's

    def joints(self, state: JointState) -> None:
        raise NotImplementedError  # the recorder's

    def arm(self, state: ArmState) -> None:
        raise NotImplementedError  # the recorder's

    def sensors(
        self,
        bt: BioTacBlock,
        fsr: FsrBlock,
        forces: FsrForces | None,
        joints: JointState,
        arm: ArmState,
        truth: TruthBlock | None,
    ) -> None:
        """A tick's readings in one call (the trial loop's, with a rig that hands all of them
        over as blocks): what ``biotac_block(bt)``, ``fsr_block(fsr, forces)``,
        ``joints(joints)``, ``arm(arm)`` and ``truth_block(truth)`` write, in that order.
        In a trial each call costs microseconds before its first line runs (the physics left
        the caches cold): where none of these readings reaches the chunk boundary and each
        would take its common path, their appends are made here; otherwise the five calls."""
        frames, rows = bt.frames, bt.rows
        stamps = fsr.stamps
        t_st = truth.stamps if truth is not None else ()
        p = self._p
        n = len(frames) + len(stamps) + 2 + 3 * len(t_st)
        fa = self._flush_at
        if (
            frames
            and rows is not None
            and stamps
            and not p.fsr
            and not p.truth
            and not (p.biotac and p.biotac_rate != bt.pac_rate_hz)
            and self._pending + n < self._max_pending
            and frames[-1].stamp_ns < fa
            and max(stamps) < fa
            and joints.stamp_ns < fa
            and arm.stamp_ns < fa
            and (not t_st or max(t_st) < fa)
        ):
            p.biotac_rows += rows
            p.biotac_rate = bt.pac_rate_hz
            p.biotac.extend(frames)
            p.biotac_ticks.append(len(frames))
            p.fsr_blocks.append((stamps, fsr.counts, fsr.pads, forces))
            p.joints.append(joints)
            p.arm.append(arm)
            if t_st:
                p.truth_blocks.append(truth)  # type: ignore[arg-type]
            self._pending += n
            return
        self.biotac_block(bt)
        self.fsr_block(fsr, forces)
        self.joints(joints)
        self.arm(arm)
        if truth is not None:
            self.truth_block(truth)

    def biotac_block(self, block: BioTacBlock) -> None:
        """A tick's BioTac frames with their rows (the trial loop's, from a rig with
        ``read_biotac_block``): the log ``biotac(block.frames)`` writes, its columns taken
        from the rows (encode_biotac) rather than from each frame's fields."""
        frames, rows = block.frames, block.rows
        if not frames:
            return
        p = self._p
        if rows is None or (p.biotac and p.biotac_rate != block.pac_rate_hz):
            self.biotac(frames)
            return
        p.biotac_rows += rows
        p.biotac_rate = block.pac_rate_hz
        p.biotac.extend(frames)
        p.biotac_ticks.append(len(frames))
        self._pending += len(frames)
        s = frames[-1].stamp_ns
        if s >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(max(f.stamp_ns for f in frames))

    def fsr_block(self, block: FsrBlock, forces: FsrForces | None) -> None:
        """A tick's FSR readings as rows (the trial loop's, from a rig with
        ``read_fsr_block``), ``forces`` its last reading's: the log ``fsr()`` of each would
        write (the others without forces; the chunks cut at the same reading), with no frame
        made for them."""
        stamps, counts = block.stamps, block.counts
        n = len(stamps)
        if self._p.fsr:  # this chunk has frames already: these go as frames too
            frames = block.frames()
            for k, f in enumerate(frames):
                self.fsr(f, forces if k == n - 1 else None)
            return
        if (
            n
            and self._pending + n <= self._max_pending
            and (n == 1 or max(stamps[:-1]) < self._flush_at)
        ):
            # the common case, what the loop below does when no reading but the last reaches
            # the boundary: one run, the block's own lists (handed over, as frames are)
            self._p.fsr_blocks.append((stamps, counts, block.pads, forces))
            self._pending += n
            s = stamps[-1]
            if s >= self._flush_at or self._pending >= self._max_pending:
                self._boundary(s)
            return
        i = 0
        while i < n:
            # readings i..j go in as one run: j is the first that reaches the chunk boundary
            # (its stamp, or the pending count, as fsr() checks each), else the last
            room = self._max_pending - self._pending
            lim = min(n - 1, i + max(room - 1, 0))
            fa = self._flush_at
            j = i
            while j < lim and stamps[j] < fa:
                j += 1
            self._p.fsr_blocks.append(
                (stamps[i : j + 1], counts[i : j + 1], block.pads, forces if j == n - 1 else None)
            )
            self._pending += j + 1 - i
            s = stamps[j]
            if s >= self._flush_at or self._pending >= self._max_pending:
                self._boundary(s)
            i = j + 1

    def _unblock(self) -> None:
        """The chunk's rows as frames, before a frame joins them (one form a chunk)."""
        p = self._p
        runs, p.fsr_blocks = p.fsr_blocks, []
        for stamps, counts, pads, fo in runs:
            for k, (s, c) in enumerate(zip(stamps, counts, strict=True)):
                f = FsrFrame(s, dict(zip(pads, c, strict=True)))
                p.fsr.append((f, fo if k == len(stamps) - 1 else None))

    def truth(self, t: SimTruth) -> None:
        """One truth frame (``truth_block``'s rows before it in the chunk become frames)."""
        p = self._p
        if p.truth_blocks:
            self._untruth()
        p.truth.append(t)
        self._pending += 3
        if t.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(t.stamp_ns)

    def truth_block(self, block: TruthBlock) -> None:
        """The simulator's truth as rows (the trial loop's, from a rig with
        ``read_truth_block``): the log ``truth()`` of each of its frames would write (three
        messages each, the chunks cut at the same row), with no frame made for them."""
        stamps = block.stamps
        n = len(stamps)
        if not n:
            return
        if self._p.truth:  # this chunk has frames already: these go as frames too
            for t in block.frames():
                self.truth(t)
            return
        if n > 1 and (
            self._pending + 3 * (n - 1) >= self._max_pending or max(stamps[:-1]) >= self._flush_at
        ):
            # a row before the last reaches the boundary: one row at a time, as truth() goes
            for k in range(n):
                self.truth_block(
                    block._replace(stamps=stamps[k : k + 1], rows=block.rows[k : k + 1])
                )
            return
        self._p.truth_blocks.append(block)
        self._pending += 3 * n
        s = stamps[-1]
        if s >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(s)

    def _untruth(self) -> None:
        """The chunk's truth rows as frames, before a frame joins them (one form a chunk)."""
        p = self._p
        blocks, p.truth_blocks = p.truth_blocks, []
        for b in blocks:
            p.truth.extend(b.frames())

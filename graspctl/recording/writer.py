"""The trial recorder: every frame, command and event of one trial into one MCAP file.

How it stays off the control loop's critical path (issue 4's target: a trial with the recorder
on <= 1.05x the same trial with it off):

- a ``biotac()``/``fsr()``/``controller_state()``/... call only appends the object to a list
  and compares its stamp with the next chunk boundary (well under a microsecond);
- about once per second of *trial time* (or every ``max_pending`` messages) the lists are
  handed to a worker thread, which encodes them in batches (one numpy structured array per
  channel and message shape, laid out as complete MCAP Message records, see
  :mod:`graspctl.recording.cdr`; controller state too; events, the tare baseline and the
  outcome one CDR message each, their free-form part as JSON text), compresses the chunk with zstd and writes it. The worker yields
  the GIL after every batch (``time.sleep(0)``), so the loop never waits more than one batch
  for it; zstd and file writes release the GIL anyway.
  A crash therefore loses at most about a second (1 MiB chunks would lose ~10 s of BioTac
  data at these rates; a flush per second <= 1 s) plus the chunk being encoded.
- Holding a second of frames (~55 GC-tracked objects per 100 Hz tick) makes CPython's cyclic
  GC run ~100 young and ~10 middle collections per trial and, every other trial, a full one
  (measured 25-85 ms on a ~2 s simulated trial, where the loop alone allocates nothing that
  lives long enough to trigger any). So between ``open()`` and ``close()`` the recorder raises
  the generation-0 threshold (``gc_threshold0``; None leaves the GC alone) and restores the
  previous thresholds at ``close()``.
- Objects handed to the recorder are kept by reference until their chunk is written: frames,
  commands and ControllerState are frozen dataclasses; pass a fresh dict to ``event`` (and
  to ``controller_state`` when feeding dicts rather than ControllerState objects).

Rooms: this module buffers, decides when a chunk is due and runs the worker;
:mod:`~graspctl.recording.encoders` turns a chunk's frames into Message records;
:mod:`~graspctl.recording.container` writes the MCAP records (docs/log-format.md says why it is
hand-written rather than ``mcap.writer.Writer``: measured faster on a trial's load).

The file is a standard chunked, indexed MCAP (message indexes after each chunk, chunk /
attachment / metadata indexes and statistics in the summary), header profile ``ros2``, every
channel CDR with its ``ros2msg`` schema: readable by ``mcap``'s own reader, ``mcap_ros2``,
rosbags (and so ``ros2 bag`` after conversion) and Foxglove. Log and publish times are wall
clock: the header stamps (trial time, monotonic) plus the trial's start, ``time.time_ns()`` at
``open()``, stored as ``trial_start_unix_ns``; the reader subtracts it again. Messages inside a chunk are grouped by channel rather than
interleaved by time; MCAP readers order by the message indexes, which are sorted.

Metadata record ``graspctl`` (written at ``open()`` so a crashed log still has it): key
``graspctl_format`` marks a graspctl log; every key of the ``metadata`` mapping is stored with
its value JSON-encoded. Expected keys (the trial loop writes them): ``profile`` (the rig
profile as a dict), ``object``, ``seed``, ``calibration``, ``software_version``. ``close()``
adds a ``graspctl.outcome`` metadata record and a ``/trial/outcome`` message.

Size: the recorder's buffering, chunk timing and worker thread, one class; encoding lives in
:mod:`graspctl.recording.encoders` and the bytes in :mod:`graspctl.recording.container`.
"""

from __future__ import annotations

import gc
import json
import os
import queue
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import graspctl
from graspctl.errors import RecordingError
from graspctl.frames import (
    ArmCommand,
    ArmState,
    BioTacFrame,
    FsrForces,
    FsrFrame,
    HandCommand,
    JointState,
)
from graspctl.recording import schemas as S
from graspctl.recording.api import NullRecorder
from graspctl.recording.blocks import BlockFeeds
from graspctl.recording.bulk import BulkFeeds
from graspctl.recording.container import ChannelRecords, ContainerSink, ContainerWriter
from graspctl.recording.encoders import BatchEncoder, NewChannel, NewSchema, Pending, dumps

if TYPE_CHECKING:
    from graspctl.control.grasp import ControllerState

__all__ = ["NullRecorder", "TrialRecorder", "dumps"]

_NS = 1_000_000_000
_Job = tuple[list[NewSchema | NewChannel], dict[int, ChannelRecords]]


def _media_type(path: Path) -> str:
    return {
        ".yaml": "application/yaml",
        ".yml": "application/yaml",
        ".json": "application/json",
        ".csv": "text/csv",
        ".txt": "text/plain",
    }.get(path.suffix.lower(), "application/octet-stream")


class TrialRecorder(BulkFeeds, BlockFeeds):
    """Writes one trial's log. Construct (no I/O), ``open()``, feed frames, ``close()``.

    Parameters beyond the trial loop's contract: ``flush_interval_s`` (trial time between
    chunks), ``max_pending`` (messages buffered before a chunk regardless of time),
    ``compression_level`` (zstd), ``threaded`` (encode, compress and write on a worker
    thread), ``gc_threshold0`` (see the module docstring), ``container`` (what writes the
    MCAP records: the hand-written :class:`~graspctl.recording.container.ContainerWriter`;
    benchmarks/bench_recorder.py passes an adapter over ``mcap.writer.Writer``),
    ``hand_model`` (a simulated trial's :class:`~graspctl.live.hand_model.HandModel`: adds
    /robot_description and /tf at ``tf_hz`` of trial time, see :mod:`graspctl.recording.tf`).
    """

    def __init__(
        self,
        path: Path,
        metadata: Mapping[str, Any],
        attachments: Sequence[Path] = (),
        *,
        flush_interval_s: float = 1.0,
        max_pending: int = 20_000,
        compression_level: int = 1,
        threaded: bool = True,
        gc_threshold0: int | None = 100_000,
        container: Callable[[IO[bytes], str, str, int], ContainerSink] = ContainerWriter,
        hand_model: Any = None,
        tf_hz: float = 30.0,
    ) -> None:
        self.path = Path(path)
        self._metadata = dict(metadata)
        self._attachments = [Path(p) for p in attachments]
        self._flush_ns = int(flush_interval_s * _NS)
        self._max_pending = max_pending
        self._level = compression_level
        self._threaded = threaded
        self._gc_threshold0 = gc_threshold0
        self._container = container
        self._gc_saved: tuple[int, int, int] | None = None
        self._flush_at = -(2**62)  # the first message opens the first chunk
        self._opened = False
        self._closed = False
        self._file: IO[bytes] | None = None
        self._out: ContainerSink | None = None
        self._p = Pending()  # this chunk's raw objects, kept by reference
        self._ctrl_form: str | None = None  # "cdr" (ControllerState objects) or "json" (dicts)
        self._ctrl_type: type | None = None  # the type of the CDR states seen so far
        self._bulk_pending: dict[str, int] = {}
        self._bulk_last = 0
        self._pending = 0
        self._chunk_t0: int | None = None
        self._enc = BatchEncoder(self.path, yield_between=threaded)
        if hand_model is not None:
            from graspctl.recording.tf import TfTrack

            self._enc.tf = TfTrack(hand_model, tf_hz)
        # worker state (touched only by the worker once open, and by close() after join)
        self._queue: queue.Queue[Pending | None] = queue.Queue(maxsize=4)
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None

    # ------------------------------------------------------------------------- lifecycle ---

    def open(self) -> None:
        """Create the file and write header, metadata and attachments."""
        if self._opened:
            return
        blobs = []
        for p in self._attachments:
            try:
                blobs.append((p, p.read_bytes(), p.stat().st_mtime_ns))
            except OSError as e:
                raise RecordingError(f"{p}: cannot attach to the log: {e.strerror or e}") from None
        try:
            if self.path.parent and not self.path.parent.exists():
                self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "wb")  # noqa: SIM115 - lives until close()
            self._opened = True
            out = self._container(
                self._file, S.PROFILE, f"graspctl {graspctl.__version__}", self._level
            )
            self._out = out
            start = time.time_ns()
            self._enc.log_offset_ns = start
            meta = {
                "graspctl_format": str(S.FORMAT_VERSION),
                "format": S.FORMAT_NAME,
                "recorder": f"graspctl {graspctl.__version__}",
                "created_unix_ns": str(start),
                S.START_KEY: str(start),
            }
            meta.setdefault("software_version", json.dumps(graspctl.__version__))
            for k, v in self._metadata.items():
                meta[str(k)] = dumps(v).decode()
            out.add_metadata(S.METADATA_NAME, meta)
            for p, data, mtime in blobs:
                out.add_attachment(p.name, _media_type(p), data, mtime)
            self._file.flush()
        except OSError as e:
            raise RecordingError(f"{self.path}: cannot write the log: {e.strerror or e}") from None
        if self._gc_threshold0 is not None:
            t0, t1, t2 = gc.get_threshold()
            self._gc_saved = (t0, t1, t2)
            gc.set_threshold(max(self._gc_threshold0, t0), t1, t2)
        if self._threaded:
            self._thread = threading.Thread(
                target=self._work, name=f"recorder:{self.path.name}", daemon=True
            )
            self._thread.start()

    def close(self, outcome: str, summary: Mapping[str, Any]) -> None:
        """Write the outcome, the last chunk and the summary; idempotent."""
        if self._closed or not self._opened:
            self._closed = True
            return
        self._closed = True
        payload = dumps({"outcome": outcome, "summary": dict(summary)})
        self._p.final = True  # the outcome goes in the last chunk: /tf writes what waited
        self._add_json(S.TOPIC_OUTCOME, self._last_stamp(), json.loads(payload))
        assert self._file is not None and self._out is not None
        try:
            self._flush_chunk()
            if self._thread is not None:
                self._queue.put(None)
                self._thread.join()
            self._raise_worker_error()
            self._out.add_metadata(
                S.OUTCOME_METADATA_NAME, {"outcome": outcome, "summary": payload.decode()}
            )
            self._out.finish()
            os.fsync(self._file.fileno())  # the trial is over: make the finished log durable
        except OSError as e:
            raise RecordingError(f"{self.path}: cannot write the log: {e}") from None
        finally:
            self._file.close()
            if self._gc_saved is not None:
                gc.set_threshold(*self._gc_saved)
                self._gc_saved = None

    def _last_stamp(self) -> int:
        """Latest stamp recorded (the outcome message is stamped with it)."""
        p = self._p
        last = max(self._enc.last_ns, self._bulk_last)
        for items in (p.biotac, p.joints, p.arm, p.hand_cmd, p.arm_cmd, p.truth):
            if items:
                last = max(last, max(x.stamp_ns for x in items))
        if p.fsr:
            last = max(last, max(fr.stamp_ns for fr, _ in p.fsr))
        if p.fsr_blocks:
            last = max(last, max(max(b[0]) for b in p.fsr_blocks))
        if p.truth_blocks:
            last = max(last, max(max(b.stamps) for b in p.truth_blocks))
        if p.json:
            last = max(last, max(t for _, t, _ in p.json))
        if p.ctrl:
            last = max(last, max(t for t, _ in p.ctrl))
        return last

    def __enter__(self) -> TrialRecorder:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        if not self._closed:
            self.close("aborted" if exc[0] is not None else "unknown", {})

    # ---------------------------------------------------------------------------- feeding ---

    # Each feeding call is an append, a counter and one comparison: the encoding happens
    # in batches at the next chunk boundary (see the module docstring).

    def _boundary(self, stamp_ns: int) -> None:
        """Called when a stamp reaches the chunk boundary (or on the first message)."""
        if self._chunk_t0 is None:
            self._chunk_t0 = stamp_ns
            self._flush_at = stamp_ns + self._flush_ns
            if self._pending < self._max_pending:
                return
        self._flush_chunk()

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages recorded so far, per topic (written or waiting for the next chunk)."""
        out = dict(self._enc.counted)
        p = self._p
        for f in p.biotac:
            t = S.biotac_topic(f.finger)
            out[t] = out.get(t, 0) + 1
        if p.biotac_ticks:  # one BiotacAll per call (more if a finger repeats in one)
            out[S.TOPIC_TACTILE] = out.get(S.TOPIC_TACTILE, 0) + len(p.biotac_ticks)
        if p.fsr_blocks:  # where the frames' count goes (one of the two is empty)
            out[S.TOPIC_FSR] = out.get(S.TOPIC_FSR, 0) + sum(len(b[0]) for b in p.fsr_blocks)
        n_rows = sum(len(b.stamps) for b in p.truth_blocks)
        for topic in (S.TOPIC_TRUTH_CONTACTS, S.TOPIC_TRUTH_POSE, S.TOPIC_TRUTH_OBJECT):
            if n_rows:
                out[topic] = out.get(topic, 0) + n_rows
        for topic, items in (
            (S.TOPIC_FSR, p.fsr),
            (S.TOPIC_JOINTS, p.joints),
            (S.TOPIC_HAND_COMMAND, p.hand_cmd),
            (S.TOPIC_ARM_COMMAND, p.arm_cmd),
            (S.TOPIC_ARM_STATE, p.arm),
            (S.TOPIC_TRUTH_CONTACTS, p.truth),
            (S.TOPIC_TRUTH_POSE, p.truth),
            (S.TOPIC_TRUTH_OBJECT, p.truth),
        ):
            if items:
                out[topic] = out.get(topic, 0) + len(items)
        for topic, _t, _o in p.json:
            out[topic] = out.get(topic, 0) + 1
        if p.ctrl:
            t = S.TOPIC_CONTROLLER_STATE
            out[t] = out.get(t, 0) + len(p.ctrl)
        for topic, n in self._bulk_pending.items():
            out[topic] = out.get(topic, 0) + n
        return out

    def biotac(self, frames: Sequence[BioTacFrame]) -> None:
        if not frames:
            return
        self._p.biotac_rate = None  # a chunk's rows are used only if they hold all its frames
        self._p.biotac.extend(frames)
        self._p.biotac_ticks.append(len(frames))
        self._pending += len(frames)
        s = frames[-1].stamp_ns
        if s >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(max(f.stamp_ns for f in frames))

    def defer_fsr_forces(self, convert: Callable[[FsrFrame], FsrForces]) -> bool:
        """From now on an FSR frame given without forces gets ``convert(frame)``'s, computed
        when its chunk is encoded (on the worker) rather than on the control loop: the trial
        loop converts only the frame the controller reads (5 frames a tick at 500 Hz, ~50 us
        each on the loop, where the caches are cold after the physics). ``convert`` must be a
        pure function of the frame's counts (a calibration's): it is called once per distinct
        reading of a chunk. Returns True (the trial loop asks)."""
        self._enc.fsr_converter = convert
        return True

    def fsr(self, frame: FsrFrame, forces: FsrForces | None) -> None:
        if self._p.fsr_blocks:  # one form a chunk: the rows before it as frames
            self._unblock()
        self._p.fsr.append((frame, forces))
        self._pending += 1
        if frame.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(frame.stamp_ns)

    def joints(self, state: JointState) -> None:
        self._p.joints.append(state)
        self._pending += 1
        if state.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(state.stamp_ns)

    def hand_command(self, cmd: HandCommand) -> None:
        self._p.hand_cmd.append(cmd)
        self._pending += 1
        if cmd.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(cmd.stamp_ns)

    def arm_command(self, cmd: ArmCommand) -> None:
        self._p.arm_cmd.append(cmd)
        self._pending += 1
        if cmd.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(cmd.stamp_ns)

    def arm(self, state: ArmState) -> None:
        self._p.arm.append(state)
        self._pending += 1
        if state.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(state.stamp_ns)

    def controller_state(self, stamp_ns: int, state: ControllerState | Mapping[str, Any]) -> None:
        """Record the controller's state.

        ``state`` is the :class:`~graspctl.control.grasp.ControllerState` itself (what the trial
        loop passes): kept by reference (it is frozen) and encoded at the next chunk as one
        compact ``graspctl_msgs/msg/ControllerState`` CDR message (per-finger arrays, see
        :mod:`graspctl.recording.schemas`), read from its public fields; nothing is converted
        on the loop. Its ``baseline`` goes to the latched /controller/baseline channel (JSON),
        written only when the controller's baseline object changes.

        A plain mapping (synthetic logs, tools) is written as JSON instead, as older graspctl
        did: pass a fresh dict and do not mutate it afterwards; a ``baseline`` key is moved to
        /controller/baseline the same way, when its value changes. One recorder should get one
        form: a log's channel has one encoding (the first form seen wins; the reader accepts
        either).
        """
        if type(state) is self._ctrl_type:  # the ControllerState class seen before
            self._p.ctrl.append((stamp_ns, state))
            self._pending += 1
            if stamp_ns >= self._flush_at or self._pending >= self._max_pending:
                self._boundary(stamp_ns)
            return
        if isinstance(state, Mapping):
            if self._ctrl_form == "cdr":
                raise RecordingError(
                    f"{self.path}: {S.TOPIC_CONTROLLER_STATE}: a dict after ControllerState "
                    "objects (one channel, one encoding)"
                )
            self._ctrl_form = "json"
            self._add_json(S.TOPIC_CONTROLLER_STATE, stamp_ns, state)
            return
        if self._ctrl_form == "json":  # this log's channel is JSON already
            self._add_json(S.TOPIC_CONTROLLER_STATE, stamp_ns, state.to_dict())
            return
        self._ctrl_form = "cdr"
        # isinstance(x, Mapping) asks the ABC (its registry and caches): ~10 us a call in a
        # trial, where the caches are cold after the physics. A type seen on this path once
        # is not a Mapping: the next state of that type goes straight in, above.
        self._ctrl_type = type(state)
        self._p.ctrl.append((stamp_ns, state))
        self._pending += 1
        if stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(stamp_ns)

    def event(
        self, stamp_ns: int, kind: str, finger: str | None, detail: Mapping[str, Any]
    ) -> None:
        """Record one control event (graspctl_msgs/msg/ControlEvent, ``detail`` as JSON text);
        ``detail`` is kept by reference like the state."""
        self._add_json(
            S.TOPIC_EVENTS,
            stamp_ns,
            {"stamp_ns": stamp_ns, "kind": kind, "finger": finger, "detail": detail},
        )

    def _add_json(self, topic: str, stamp_ns: int, obj: Any) -> None:
        self._p.json.append((topic, stamp_ns, obj))
        self._pending += 1
        if stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(stamp_ns)

    # ---------------------------------------------------------------------------- channels ---

    # ------------------------------------------------------------------- chunks and worker ---

    def _flush_chunk(self) -> None:
        """Hand everything pending to the worker (threaded) or encode and write it now."""
        self._raise_worker_error()
        if self._pending == 0:
            return
        job, self._p = self._p, Pending()
        self._bulk_pending = {}
        self._pending = 0
        self._chunk_t0 = None
        self._flush_at = -(2**62)
        if self._thread is not None:
            self._queue.put(job)
        else:
            self._write_job(self._enc.encode(job))

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            if isinstance(err, RecordingError):
                raise err
            raise RecordingError(f"{self.path}: writing the log failed: {err}") from None

    def _work(self) -> None:
        while True:
            job = self._queue.get()
            if job is None:
                return
            if self._error is not None:
                continue  # drain: the main thread reports the first error
            try:
                self._write_job(self._enc.encode(job))
            except BaseException as e:  # noqa: BLE001 - reported to the main thread
                self._error = e

    def _write_job(self, job: _Job) -> None:
        new, records = job
        out = self._out
        assert out is not None
        for d in new:
            if isinstance(d, NewSchema):
                out.add_schema(d.id, d.name, d.encoding, d.data)
            else:
                out.add_channel(d.id, d.schema_id, d.topic, d.message_encoding)
        out.add_chunk(records)

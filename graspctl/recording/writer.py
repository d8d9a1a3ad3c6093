"""The trial recorder: every frame, command and event of one trial into one MCAP file.

How it stays off the control loop's critical path (DESIGN.md section 5, issue 4 target: a trial
with the recorder on <= 1.05x the same trial with it off):

- a ``biotac()``/``fsr()``/``controller_state()``/... call only appends the object to a list
  and compares its stamp with the next chunk boundary (well under a microsecond);
- about once per second of *trial time* (or every ``max_pending`` messages) the lists are
  handed to a worker thread, which encodes them in batches (one numpy structured array per
  channel and message shape, laid out as complete MCAP Message records, see
  :mod:`graspctl.recording.cdr`; controller state too; JSON only for events, the tare
  baseline and the outcome), compresses the chunk with zstd and writes it. The worker yields the GIL after every batch (``time.sleep(0)``), so the loop
  never waits more than one batch for it; zstd and file writes release the GIL anyway.
  A crash therefore loses at most about a second (DESIGN.md: 1 MiB chunks lost 10.7 s of
  BioTac data, a flush per second <= 1 s) plus the chunk being encoded.
- Holding a second of frames (~55 GC-tracked objects per 100 Hz tick) makes CPython's cyclic
  GC run ~100 young and ~10 middle collections per trial and, every other trial, a full one
  (measured 25-85 ms on a ~2 s simulated trial, where the loop alone allocates nothing that
  lives long enough to trigger any). So between ``open()`` and ``close()`` the recorder raises
  the generation-0 threshold (``gc_threshold0``; None leaves the GC alone) and restores the
  previous thresholds at ``close()``.
- Objects handed to the recorder are kept by reference until their chunk is written: frames,
  commands and ControllerState are frozen dataclasses; pass a fresh dict to ``event`` (and
  to ``controller_state`` when feeding dicts rather than ControllerState objects).

The file is a standard chunked, indexed MCAP (message indexes after each chunk, chunk /
attachment / metadata indexes and statistics in the summary), readable by ``mcap``'s own
reader, ``mcap_ros2`` and Foxglove. Messages inside a chunk are grouped by channel rather than
interleaved by time; MCAP readers order by the message indexes, which are sorted.

Metadata record ``graspctl`` (written at ``open()`` so a crashed log still has it): key
``graspctl_format`` marks a graspctl log; every key of the ``metadata`` mapping is stored with
its value JSON-encoded. Expected keys (the trial loop writes them): ``profile`` (the rig
profile as a dict), ``object``, ``seed``, ``calibration``, ``software_version``. ``close()``
adds a ``graspctl.outcome`` metadata record and a ``/trial/outcome`` message.
"""

from __future__ import annotations

import gc
import json
import math
import os
import queue
import struct
import threading
import time
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, is_dataclass
from enum import Enum
from itertools import chain
from operator import attrgetter, itemgetter
from pathlib import Path
from typing import Any

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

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
    SimTruth,
)
from graspctl.recording import schemas as S
from graspctl.recording.cdr import MESSAGE_OPCODE, RECORD_HEADER, fill_constants, record_dtype

MAGIC = b"\x89MCAP0\r\n"
_MSG_HEADER = struct.Struct("<BQHIQQ")
_NS = 1_000_000_000
_I16 = (-32768, 32767)


def _json_default(o: Any) -> Any:
    # Controller state may hold numpy scalars/arrays, enums and dataclasses.
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Enum):
        return o.value
    if is_dataclass(o) and not isinstance(o, type):
        return asdict(o)
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def _finite(o: Any) -> Any:
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, Mapping):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_finite(v) for v in o]
    return o


_ENCODER = json.JSONEncoder(default=_json_default, separators=(",", ":"), allow_nan=False)
# One encoder for all calls: json.dumps() with arguments builds a new one each time.


def dumps(obj: Any) -> bytes:
    """Compact JSON; NaN/inf become null (Foxglove and strict parsers reject NaN)."""
    try:
        return _ENCODER.encode(obj).encode()
    except ValueError:  # a non-finite float somewhere: the rare, slower path
        plain = json.loads(json.dumps(obj, default=_json_default))
        return _ENCODER.encode(_finite(plain)).encode()


def _media_type(path: Path) -> str:
    return {
        ".yaml": "application/yaml",
        ".yml": "application/yaml",
        ".json": "application/json",
        ".csv": "text/csv",
        ".txt": "text/plain",
    }.get(path.suffix.lower(), "application/octet-stream")


def _yield() -> None:
    """Let a waiting thread take the GIL now. The worker calls this between batches, so the
    control loop waits at most one batch (~0.1 ms) for it, never a 5 ms switch interval."""
    time.sleep(0)


@dataclass
class _Pending:
    """One chunk's raw frames, handed from the loop to the worker."""

    biotac: list[BioTacFrame]
    fsr: list[tuple[FsrFrame, FsrForces | None]]
    joints: list[JointState]
    hand_cmd: list[HandCommand]
    arm_cmd: list[ArmCommand]
    arm: list[ArmState]
    truth: list[SimTruth]
    json: list[tuple[str, int, Any]]
    bulk: list[tuple[str, Any, Any]]
    ctrl: list[tuple[int, Any]]


class _Encoded:
    """One channel's encoded records waiting for the next chunk."""

    __slots__ = ("parts", "times", "sizes")

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.times: list[np.ndarray] = []  # log times per part
        self.sizes: list[np.ndarray] = []  # record sizes per part


class TrialRecorder:
    """Writes one trial's log. Construct (no I/O), ``open()``, feed frames, ``close()``.

    Parameters beyond the trial loop's contract: ``flush_interval_s`` (trial time between
    chunks), ``max_pending`` (messages buffered before a chunk regardless of time),
    ``compression_level`` (zstd), ``threaded`` (compress and write on a worker thread),
    ``gc_threshold0`` (see the module docstring).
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
    ) -> None:
        self.path = Path(path)
        self._metadata = dict(metadata)
        self._attachments = [Path(p) for p in attachments]
        self._flush_ns = int(flush_interval_s * _NS)
        self._max_pending = max_pending
        self._level = compression_level
        self._threaded = threaded
        self._gc_threshold0 = gc_threshold0
        self._gc_saved: tuple[int, ...] | None = None
        self._counted: dict[str, int] = {}
        self._flush_at = -(2**62)  # the first message opens the first chunk
        self._opened = False
        self._closed = False
        self._file: Any = None
        # pending raw objects, per kind
        self._biotac: list[BioTacFrame] = []
        self._fsr: list[tuple[FsrFrame, FsrForces | None]] = []
        self._joints: list[JointState] = []
        self._hand_cmd: list[HandCommand] = []
        self._arm_cmd: list[ArmCommand] = []
        self._arm: list[ArmState] = []
        self._truth: list[SimTruth] = []
        self._json: list[tuple[str, int, Any]] = []  # topic, stamp, JSON-able object
        self._ctrl: list[tuple[int, Any]] = []  # stamp, ControllerState (CDR)
        self._ctrl_form: str | None = None  # "cdr" (ControllerState objects) or "json" (dicts)
        self._last_baseline_obj: Any = None  # the worker's: last HandBaseline written
        self._bulk: list[tuple[str, Any, Any]] = []
        self._bulk_pending: dict[str, int] = {}
        self._bulk_last = 0
        self._pending = 0
        self._last_baseline: Any = None
        self._chunk_t0: int | None = None
        self._last_ns = 0
        # channels/schemas (ids assigned in the main thread, records written by the worker)
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._new_records: list[Any] = []
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._seq: dict[int, int] = {}
        # worker state (touched only by the worker once open, and by close() after join)
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=4)
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._channel_message_counts: dict[int, int] = {}
        self._message_count = 0
        self._t_min: int | None = None
        self._t_max = 0
        self._zstd: zstandard.ZstdCompressor | None = None
        self._templates: dict[tuple[Any, ...], np.ndarray] = {}  # (channel, shape, consts)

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
        except OSError as e:
            raise RecordingError(f"{self.path}: cannot write the log: {e.strerror or e}") from None
        self._opened = True
        b = RecordBuilder()
        Header(profile="", library=f"graspctl {graspctl.__version__}").write(b)
        self._file.write(MAGIC + b.end())
        meta = {
            "graspctl_format": str(S.FORMAT_VERSION),
            "format": S.FORMAT_NAME,
            "recorder": f"graspctl {graspctl.__version__}",
            "created_unix_ns": str(time.time_ns()),
        }
        meta.setdefault("software_version", json.dumps(graspctl.__version__))
        for k, v in self._metadata.items():
            meta[str(k)] = dumps(v).decode()
        self._write_metadata(S.METADATA_NAME, meta)
        for p, data, mtime in blobs:
            self._write_attachment(p.name, _media_type(p), data, mtime)
        self._file.flush()
        if self._gc_threshold0 is not None:
            self._gc_saved = gc.get_threshold()
            t1, t2 = self._gc_saved[1:]
            gc.set_threshold(max(self._gc_threshold0, self._gc_saved[0]), t1, t2)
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
        self._add_json(S.TOPIC_OUTCOME, self._last_stamp(), json.loads(payload))
        try:
            self._flush_chunk()
            if self._thread is not None:
                self._queue.put(None)
                self._thread.join()
            self._raise_worker_error()
            self._write_metadata(
                S.OUTCOME_METADATA_NAME, {"outcome": outcome, "summary": payload.decode()}
            )
            self._finish()
        except OSError as e:
            raise RecordingError(f"{self.path}: cannot write the log: {e}") from None
        finally:
            self._file.close()
            if self._gc_saved is not None:
                gc.set_threshold(*self._gc_saved)
                self._gc_saved = None

    def _last_stamp(self) -> int:
        """Latest stamp recorded (the outcome message is stamped with it)."""
        last = max(self._last_ns, self._bulk_last)
        for items in (self._biotac, self._joints, self._arm, self._hand_cmd, self._arm_cmd):
            if items:
                last = max(last, max(x.stamp_ns for x in items))
        if self._fsr:
            last = max(last, max(fr.stamp_ns for fr, _ in self._fsr))
        if self._truth:
            last = max(last, max(t.stamp_ns for t in self._truth))
        if self._json:
            last = max(last, max(t for _, t, _ in self._json))
        if self._ctrl:
            last = max(last, max(t for t, _ in self._ctrl))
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
        out = dict(self._counted)
        for f in self._biotac:
            t = S.biotac_topic(f.finger)
            out[t] = out.get(t, 0) + 1
        for topic, items in (
            (S.TOPIC_FSR, self._fsr),
            (S.TOPIC_JOINTS, self._joints),
            (S.TOPIC_HAND_COMMAND, self._hand_cmd),
            (S.TOPIC_ARM_COMMAND, self._arm_cmd),
            (S.TOPIC_ARM_STATE, self._arm),
            (S.TOPIC_TRUTH_CONTACTS, self._truth),
            (S.TOPIC_TRUTH_POSE, self._truth),
            (S.TOPIC_TRUTH_OBJECT, self._truth),
        ):
            if items:
                out[topic] = out.get(topic, 0) + len(items)
        for topic, _t, _p in self._json:
            out[topic] = out.get(topic, 0) + 1
        if self._ctrl:
            t = S.TOPIC_CONTROLLER_STATE
            out[t] = out.get(t, 0) + len(self._ctrl)
        for topic, n in self._bulk_pending.items():
            out[topic] = out.get(topic, 0) + n
        return out

    def biotac(self, frames: Sequence[BioTacFrame]) -> None:
        if not frames:
            return
        self._biotac.extend(frames)
        self._pending += len(frames)
        s = frames[-1].stamp_ns
        if s >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(max(f.stamp_ns for f in frames))

    def fsr(self, frame: FsrFrame, forces: FsrForces | None) -> None:
        self._fsr.append((frame, forces))
        self._pending += 1
        if frame.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(frame.stamp_ns)

    def joints(self, state: JointState) -> None:
        self._joints.append(state)
        self._pending += 1
        if state.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(state.stamp_ns)

    def hand_command(self, cmd: HandCommand) -> None:
        self._hand_cmd.append(cmd)
        self._pending += 1
        if cmd.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(cmd.stamp_ns)

    def arm_command(self, cmd: ArmCommand) -> None:
        self._arm_cmd.append(cmd)
        self._pending += 1
        if cmd.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(cmd.stamp_ns)

    def arm(self, state: ArmState) -> None:
        self._arm.append(state)
        self._pending += 1
        if state.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(state.stamp_ns)

    def truth(self, t: SimTruth) -> None:
        self._truth.append(t)
        self._pending += 3
        if t.stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(t.stamp_ns)

    # Bulk forms: whole arrays at once (log converters, the synthetic hour-long benchmark
    # log). Same messages as the per-frame calls; encoded at the next chunk boundary.

    def biotac_arrays(
        self,
        finger: str,
        stamp_ns: np.ndarray,
        pdc: np.ndarray,
        tdc: np.ndarray,
        tac: np.ndarray,
        electrodes: np.ndarray,
        pac: np.ndarray,
        pac_start_ns: np.ndarray,
        pac_rate_hz: float | np.ndarray,
    ) -> None:
        """N frames of one finger: electrodes (N, E), pac (N, P) with a fixed P."""
        n = int(np.asarray(stamp_ns).shape[0])
        if n == 0:
            return
        cols = {
            "stamp": np.asarray(stamp_ns, np.int64),
            "pdc": np.asarray(pdc),
            "tdc": np.asarray(tdc),
            "tac": np.asarray(tac),
            "electrodes": np.asarray(electrodes).reshape(n, -1),
            "pac": np.asarray(pac).reshape(n, -1),
            "pac_start": np.asarray(pac_start_ns, np.int64),
            "rate": np.broadcast_to(np.asarray(pac_rate_hz, np.float64), (n,)),
        }
        self._bulk.append(("biotac", finger, cols))
        self._bulk_count(S.biotac_topic(finger), n, int(cols["stamp"].max()))

    def fsr_arrays(
        self,
        stamp_ns: np.ndarray,
        fingers: Sequence[str],
        counts: np.ndarray,
        force_n: np.ndarray | None,
    ) -> None:
        """N FSR readings: counts (N, F), force_n (N, F) or None, pads named by ``fingers``."""
        st = np.asarray(stamp_ns, np.int64)
        if st.shape[0] == 0:
            return
        self._bulk.append(("fsr", tuple(fingers), (st, np.asarray(counts), force_n)))
        self._bulk_count(S.TOPIC_FSR, st.shape[0], int(st.max()))

    def arm_arrays(
        self, stamp_ns: np.ndarray, height_m: np.ndarray, velocity_mps: np.ndarray
    ) -> None:
        st = np.asarray(stamp_ns, np.int64)
        if st.shape[0] == 0:
            return
        self._bulk.append(("arm", None, (st, np.asarray(height_m), np.asarray(velocity_mps))))
        self._bulk_count(S.TOPIC_ARM_STATE, st.shape[0], int(st.max()))

    def _bulk_count(self, topic: str, n: int, last: int) -> None:
        self._bulk_pending[topic] = self._bulk_pending.get(topic, 0) + n
        self._bulk_last = max(self._bulk_last, last)
        self._pending += n
        if last >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(last)

    def _encode_bulk(self, out: dict[int, _Encoded], bulk: list[tuple[str, Any, Any]]) -> None:
        for kind, key, data in bulk:
            if kind == "biotac":
                self._biotac_batch(out, str(key), data)  # type: ignore[arg-type]
            elif kind == "fsr":
                st, counts, force = data  # type: ignore[misc]
                names = tuple(key)  # type: ignore[arg-type]
                self._fsr_batch_arrays(out, names, st, counts, force)
            else:
                st, h, v = data  # type: ignore[misc]

                def fill(a: np.ndarray, h: np.ndarray = h, v: np.ndarray = v) -> None:
                    a["height_m"] = h
                    a["velocity_mps"] = v

                self._batch(out, S.TOPIC_ARM_STATE, S.ARM_STATE, (0, 0, 0, 0, 0), st, fill)

    def controller_state(self, stamp_ns: int, state: Any) -> None:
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
        self._ctrl.append((stamp_ns, state))
        self._pending += 1
        if stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(stamp_ns)

    def event(
        self, stamp_ns: int, kind: str, finger: str | None, detail: Mapping[str, Any]
    ) -> None:
        """Record one control event (JSON); ``detail`` is kept by reference like the state."""
        self._add_json(
            S.TOPIC_EVENTS,
            stamp_ns,
            {"stamp_ns": stamp_ns, "kind": kind, "finger": finger, "detail": detail},
        )

    def _add_json(self, topic: str, stamp_ns: int, obj: Any) -> None:
        self._json.append((topic, stamp_ns, obj))
        self._pending += 1
        if stamp_ns >= self._flush_at or self._pending >= self._max_pending:
            self._boundary(stamp_ns)

    # ---------------------------------------------------------------------------- channels ---

    def _channel(
        self, topic: str, schema: str, schema_enc: str, schema_data: bytes, msg_enc: str
    ) -> int:
        ch = self._channel_ids.get(topic)
        if ch is not None:
            return ch
        sid = self._schema_ids.get(schema)
        if sid is None:
            sid = len(self._schema_ids) + 1
            self._schema_ids[schema] = sid
            rec = Schema(id=sid, name=schema, encoding=schema_enc, data=schema_data)
            self._schemas.append(rec)
            self._new_records.append(rec)
        ch = len(self._channel_ids) + 1
        self._channel_ids[topic] = ch
        chan = Channel(id=ch, topic=topic, message_encoding=msg_enc, schema_id=sid, metadata={})
        self._channels.append(chan)
        self._new_records.append(chan)
        self._seq[ch] = 0
        return ch

    def _ros_channel(self, topic: str, msg: str) -> int:
        ch = self._channel_ids.get(topic)
        if ch is None:
            ch = self._channel(topic, msg, "ros2msg", S.schema_text(msg).encode(), "cdr")
        return ch

    # ---------------------------------------------------------------------------- encoding ---

    def _batch(
        self,
        out: dict[int, _Encoded],
        topic: str,
        msg: str,
        shape: tuple[Any, ...],
        stamps: np.ndarray,
        fill: Callable[[np.ndarray], None],
        consts: tuple[tuple[str, Any], ...] = (),
    ) -> None:
        """Encode one batch of same-shape messages of one channel as MCAP Message records.

        ``consts``: (field, value) pairs the same in every message of the batch (names,
        frame ids): written once into the channel's cached template record."""
        ch = self._ros_channel(topic, msg)
        key = (ch, shape, consts)
        tmpl = self._templates.get(key)
        if tmpl is None:
            # One record of this channel, shape and constants with everything that follows
            # from them (record header, encapsulation, length prefixes), copied per batch.
            if len(self._templates) > 4096:
                self._templates.clear()
            slots = S.slots(msg)
            dt = record_dtype(slots, shape)
            tmpl = np.zeros(1, dtype=dt)
            tmpl["_op"] = MESSAGE_OPCODE
            tmpl["_len"] = dt.itemsize - 9
            tmpl["_channel"] = ch
            fill_constants(tmpl, slots, shape)
            for name, value in consts:
                tmpl[name] = value
            self._templates[key] = tmpl
        dt = tmpl.dtype
        n = stamps.shape[0]
        self._counted[topic] = self._counted.get(topic, 0) + n
        lo, hi = int(stamps.min()), int(stamps.max())
        if lo < 0:
            raise RecordingError(f"{self.path}: {topic}: negative timestamp {lo} ns")
        self._last_ns = max(self._last_ns, hi)
        arr = np.repeat(tmpl, n)
        seq0 = self._seq[ch]
        arr["_seq"] = np.arange(seq0, seq0 + n, dtype=np.uint32)
        self._seq[ch] = seq0 + n
        arr["_log_time"] = stamps
        arr["_publish_time"] = stamps
        arr["header.stamp.sec"] = stamps // _NS
        arr["header.stamp.nanosec"] = stamps % _NS
        fill(arr)
        enc = out.setdefault(ch, _Encoded())
        enc.parts.append(arr.tobytes())
        enc.times.append(stamps)
        enc.sizes.append(np.full(n, dt.itemsize, dtype=np.int64))
        if self._thread is not None:
            _yield()

    @staticmethod
    def _i16(name: str, a: np.ndarray) -> np.ndarray:
        if a.size and (a.min() < _I16[0] or a.max() > _I16[1]):
            raise RecordingError(f"BioTac {name} value outside the int16 range of the log format")
        return a

    def _encode_biotac(self, out: dict[int, _Encoded], frames: list[BioTacFrame]) -> None:
        groups: dict[tuple[str, int, int], list[BioTacFrame]] = {}
        for f in frames:
            groups.setdefault((f.finger, f.electrodes.shape[0], f.pac.shape[0]), []).append(f)
        get = attrgetter("stamp_ns", "pdc", "tdc", "tac", "pac_start_ns")
        for (finger, n_el, n_pac), fs in groups.items():
            n = len(fs)
            ints = np.fromiter(chain.from_iterable(map(get, fs)), np.int64, 5 * n).reshape(n, 5)
            cols = {
                "stamp": ints[:, 0],
                "pdc": ints[:, 1],
                "tdc": ints[:, 2],
                "tac": ints[:, 3],
                "pac_start": ints[:, 4],
                "rate": np.fromiter((f.pac_rate_hz for f in fs), np.float64, n),
                "electrodes": np.concatenate([f.electrodes for f in fs]).reshape(n, n_el)
                if n_el
                else np.zeros((n, 0), np.int64),
                "pac": np.concatenate([f.pac for f in fs]).reshape(n, n_pac)
                if n_pac
                else np.zeros((n, 0), np.int64),
            }
            self._i16("pdc/tdc/tac", ints[:, 1:4])
            self._biotac_batch(out, finger, cols, checked=True)

    def _biotac_batch(
        self, out: dict[int, _Encoded], finger: str, c: dict[str, np.ndarray],
        checked: bool = False,
    ) -> None:  # fmt: skip
        n_el = c["electrodes"].shape[1]
        n_pac = c["pac"].shape[1]
        fid = finger.encode()

        def fill(a: np.ndarray) -> None:
            a["pdc"] = c["pdc"] if checked else self._i16("pdc", c["pdc"])
            a["tac"] = c["tac"] if checked else self._i16("tac", c["tac"])
            a["tdc"] = c["tdc"] if checked else self._i16("tdc", c["tdc"])
            if n_el:
                a["electrodes"] = self._i16("electrodes", c["electrodes"])
            ps = c["pac_start"]
            a["pac_start.sec"] = ps // _NS
            a["pac_start.nanosec"] = ps % _NS
            a["pac_rate_hz"] = c["rate"]
            if n_pac:
                pac = self._i16("pac", c["pac"])
                a["pac"] = pac
                a["pac0"] = pac[:, 0]
                if n_pac > 1:
                    a["pac1"] = pac[:, 1]

        shape = (0, 0, len(fid), 0, 0, 0, 0, 0, n_el, 0, 0, 0, n_pac)
        self._batch(out, S.biotac_topic(finger), S.BIOTAC, shape, c["stamp"], fill,
                    (("header.frame_id", fid),))  # fmt: skip

    def _encode_fsr(
        self, out: dict[int, _Encoded], items: list[tuple[FsrFrame, FsrForces | None]]
    ) -> None:
        # Fast path: every frame has the first frame's pads (in any order) and forces for all
        # of them or none; itemgetter pulls the values in C. Otherwise group by pad set.
        names = tuple(items[0][0].counts)
        n, m = len(names), len(items)
        n_f = sum(1 for _, fo in items if fo is not None)
        try:
            if not n or n_f not in (0, m) or any(len(fr.counts) != n for fr, _ in items):
                raise KeyError
            counts = _table([fr.counts for fr, _ in items], names, np.int64)
            forces = _table([fo.force_n for _, fo in items], names, np.float64) if n_f else None  # type: ignore[union-attr]
        except KeyError:
            groups: dict[tuple[Any, ...], list[tuple[FsrFrame, FsrForces | None]]] = {}
            for fr, fo in items:
                key = (tuple(fr.counts), None if fo is None else tuple(sorted(fo.force_n)))
                groups.setdefault(key, []).append((fr, fo))
            if len(groups) > 1 or len(items) == 1:
                for its in groups.values():
                    self._encode_fsr_group(out, its)
                return
            self._encode_fsr_group(out, items)
            return
        stamps = np.fromiter((fr.stamp_ns for fr, _ in items), np.int64, m)
        self._fsr_batch_arrays(out, names, stamps, counts, forces)

    def _encode_fsr_group(
        self, out: dict[int, _Encoded], items: list[tuple[FsrFrame, FsrForces | None]]
    ) -> None:
        names = tuple(items[0][0].counts)
        m = len(items)
        counts = np.array(
            [tuple(fr.counts[k] for k in names) for fr, _ in items], dtype=np.int64
        ).reshape(m, len(names))
        forces = None
        if items[0][1] is not None:
            forces = np.array(
                [tuple(fo.force_n.get(k, math.nan) for k in names) for _, fo in items],  # type: ignore[union-attr]
                dtype=np.float64,
            ).reshape(m, len(names))
        stamps = np.fromiter((fr.stamp_ns for fr, _ in items), np.int64, m)
        self._fsr_batch_arrays(out, names, stamps, counts, forces)

    def _fsr_batch_arrays(
        self,
        out: dict[int, _Encoded],
        names: tuple[str, ...],
        stamps: np.ndarray,
        counts: np.ndarray,
        force: np.ndarray | None,
    ) -> None:
        enc = [k.encode() for k in names]
        nf = len(names) if force is not None else 0

        def fill(a: np.ndarray) -> None:
            if names:
                a["counts"] = counts
            if nf:
                a["force_n"] = force

        shape = (0, 0, 0, tuple(len(e) for e in enc), len(names), nf)
        consts = tuple((f"finger#{k}", e) for k, e in enumerate(enc))
        self._batch(out, S.TOPIC_FSR, S.FSR, shape, stamps, fill, consts)

    def _encode_joint_like(
        self,
        out: dict[int, _Encoded],
        topic: str,
        items: Iterable[tuple[int, Mapping[str, float], Mapping[str, float]]],
    ) -> None:
        groups: dict[tuple[tuple[str, ...], bool], list[Any]] = {}
        for stamp, pos, eff in items:
            groups.setdefault((tuple(pos), bool(eff)), []).append((stamp, pos, eff))
        for (names, has_e), its in groups.items():
            stamps = np.fromiter((s for s, _, _ in its), np.int64, len(its))
            enc = [n.encode() for n in names]
            ne = len(names) if has_e else 0

            def fill(a: np.ndarray, its: Any = its, names: Any = names, ne: int = ne) -> None:
                m, nn = len(its), len(names)
                if names:  # the group's key is tuple(position): values() are in name order
                    a["position"] = np.fromiter(
                        chain.from_iterable(p.values() for _, p, _ in its), np.float64, m * nn
                    ).reshape(m, nn)
                if ne:
                    try:
                        eff = _table([e for _, _, e in its], names, np.float64)
                    except KeyError:  # an effort missing for some joint: NaN there
                        eff = np.array([[e.get(n, np.nan) for n in names] for _, _, e in its])
                    a["effort"] = eff

            shape = (0, 0, 0, tuple(len(e) for e in enc), len(names), 0, ne)
            consts = tuple((f"name#{k}", e) for k, e in enumerate(enc))
            self._batch(out, topic, S.JOINT_STATE, shape, stamps, fill, consts)

    def _encode_arm_cmd(self, out: dict[int, _Encoded], items: list[ArmCommand]) -> None:
        groups: dict[str, list[ArmCommand]] = {}
        for c in items:
            groups.setdefault(_mode_str(c.mode), []).append(c)
        for mode, cs in groups.items():
            stamps = np.fromiter((c.stamp_ns for c in cs), np.int64, len(cs))
            m = mode.encode()

            def fill(a: np.ndarray, cs: list[ArmCommand] = cs) -> None:
                a["target_height_m"] = [c.target_height_m for c in cs]
                a["speed_mps"] = [c.speed_mps for c in cs]

            self._batch(out, S.TOPIC_ARM_COMMAND, S.ARM_COMMAND, (0, 0, 0, len(m), 0, 0),
                        stamps, fill, (("mode", m),))  # fmt: skip

    def _encode_arm(self, out: dict[int, _Encoded], items: list[ArmState]) -> None:
        stamps = np.fromiter((s.stamp_ns for s in items), np.int64, len(items))

        def fill(a: np.ndarray) -> None:
            a["height_m"] = [s.height_m for s in items]
            a["velocity_mps"] = [s.velocity_mps for s in items]

        self._batch(out, S.TOPIC_ARM_STATE, S.ARM_STATE, (0, 0, 0, 0, 0), stamps, fill)

    def _encode_truth(self, out: dict[int, _Encoded], items: list[SimTruth]) -> None:
        stamps = np.fromiter((t.stamp_ns for t in items), np.int64, len(items))

        def fill_pose(a: np.ndarray) -> None:
            p = np.array([t.object_pos_m for t in items], dtype=np.float64).reshape(-1, 3)
            q = np.array([t.object_quat for t in items], dtype=np.float64).reshape(-1, 4)
            a["pose.position.x"], a["pose.position.y"], a["pose.position.z"] = p.T
            # SimTruth is (w, x, y, z); geometry_msgs/Quaternion is (x, y, z, w)
            a["pose.orientation.w"] = q[:, 0]
            a["pose.orientation.x"] = q[:, 1]
            a["pose.orientation.y"] = q[:, 2]
            a["pose.orientation.z"] = q[:, 3]

        self._batch(out, S.TOPIC_TRUTH_POSE, S.POSE_STAMPED, (0,) * 10, stamps, fill_pose)

        def fill_obj(a: np.ndarray) -> None:
            a["height_m"] = [t.object_height_m for t in items]
            a["in_contact"] = [t.object_in_contact for t in items]
            a["held"] = [t.object_held for t in items]

        self._batch(out, S.TOPIC_TRUTH_OBJECT, S.TRUTH_OBJECT, (0,) * 6, stamps, fill_obj)

        groups: dict[tuple[tuple[str, ...], tuple[str, ...]], list[SimTruth]] = {}
        for t in items:
            groups.setdefault((tuple(t.normal_force_n), tuple(t.fsr_force_n)), []).append(t)
        for (fingers, pads), ts in groups.items():
            st = np.fromiter((t.stamp_ns for t in ts), np.int64, len(ts))
            ef = [f.encode() for f in fingers]
            ep = [f.encode() for f in pads]

            def fill_c(a: np.ndarray, ts: list[SimTruth] = ts, fingers: Any = fingers,
                       pads: Any = pads) -> None:  # fmt: skip
                m, nf = len(ts), len(fingers)
                if fingers:
                    a["normal_force_n"] = np.fromiter(
                        chain.from_iterable(t.normal_force_n.values() for t in ts),
                        np.float64, m * nf,
                    ).reshape(m, nf)  # fmt: skip
                    for name, attr in (("tangential_force_n", "tangential_force_n"),
                                       ("slip_speed_mps", "slip_speed_mps")):  # fmt: skip
                        rows = [getattr(t, attr) for t in ts]
                        try:
                            a[name] = _table(rows, fingers, np.float64)
                        except KeyError:  # missing for some finger: NaN there
                            a[name] = [[r.get(f, np.nan) for f in fingers] for r in rows]
                if pads:
                    a["fsr_force_n"] = np.fromiter(
                        chain.from_iterable(t.fsr_force_n.values() for t in ts),
                        np.float64, m * len(pads),
                    ).reshape(m, len(pads))  # fmt: skip

            nf, np_ = len(fingers), len(pads)
            shape = (0, 0, 0, tuple(map(len, ef)), nf, nf, nf, tuple(map(len, ep)), np_)
            consts = tuple((f"finger#{k}", e) for k, e in enumerate(ef)) + tuple(
                (f"fsr_finger#{k}", e) for k, e in enumerate(ep)
            )
            self._batch(out, S.TOPIC_TRUTH_CONTACTS, S.TRUTH_CONTACTS, shape, st, fill_c, consts)

    def _encode_controller(self, out: dict[int, _Encoded], items: list[tuple[int, Any]]) -> None:
        """ControllerState objects -> graspctl_msgs/msg/ControllerState, one batch per shape
        (phase, outcome, reason, fingers and their statuses: they change a few times a trial);
        the baseline to /controller/baseline when the controller's object changes. The joint
        targets are not repeated here: they are the /hand/command messages."""
        groups: dict[tuple[Any, ...], list[tuple[int, Any]]] = {}
        baselines: list[tuple[str, int, Any]] = []
        last_b = self._last_baseline_obj
        for stamp, st in items:
            b = st.baseline
            if b is not None and b is not last_b:
                last_b = b
                baselines.append((S.TOPIC_BASELINE, stamp, {"baseline": b.to_dict()}))
            fs = st.fingers
            key = (st.phase, st.outcome, st.reason, tuple(fs), *[f.status for f in fs.values()])
            groups.setdefault(key, []).append((stamp, st))
        self._last_baseline_obj = last_b
        if baselines:
            self._encode_json(out, baselines)
        for key, sts in groups.items():
            phase, outcome, reason, fingers, *status = key
            self._controller_batch(
                out,
                _enum_str(phase),
                "" if outcome is None else _enum_str(outcome),
                reason or "",
                fingers,
                [_enum_str(x) for x in status],
                sts,
            )

    def _controller_batch(
        self,
        out: dict[int, _Encoded],
        phase: str,
        outcome: str,
        reason: str,
        fingers: tuple[str, ...],
        status: list[str],
        sts: list[tuple[int, Any]],
    ) -> None:
        n, nf = len(sts), len(fingers)
        stamps = np.fromiter((t for t, _ in sts), np.int64, n)
        e_phase, e_outcome, e_reason = phase.encode(), outcome.encode(), reason.encode()
        e_fingers = [f.encode() for f in fingers]
        e_status = [x.encode() for x in status]

        def fill(a: np.ndarray) -> None:
            a["arm_target_m"] = np.fromiter((st.arm_target_m for _, st in sts), np.float64, n)
            a["phase_started_ns"] = [st.phase_started_ns for _, st in sts]  # exact int64
            a["lift_started_ns"] = [
                -1 if st.lift_started_ns is None else st.lift_started_ns for _, st in sts
            ]
            if not nf:
                return
            per = [f for _, st in sts for f in st.fingers.values()]
            # the numeric per-finger fields in one pass (None -> NaN), the stamps exactly
            v = np.fromiter(
                chain.from_iterable(map(_CTRL_NUM, per)), np.float64, n * nf * len(_CTRL_NUM_F)
            ).reshape(n, nf, len(_CTRL_NUM_F))
            for k, name in enumerate(_CTRL_NUM_F):
                a[name] = v[:, :, k] if name not in _CTRL_BOOL_F else v[:, :, k] != 0
            for name in _CTRL_STAMP_F:
                a[name] = np.array(
                    [-1 if x is None else x for x in map(attrgetter(name), per)], np.int64
                ).reshape(n, nf)

        shape = (
            0, 0, 0, len(e_phase), len(e_outcome), len(e_reason), 0, 0, 0,
            tuple(map(len, e_fingers)), tuple(map(len, e_status)),
            *(nf,) * (len(S.CONTROLLER_FINGER_FIELDS) - 1),
        )  # fmt: skip
        consts = (
            ("phase", e_phase),
            ("outcome", e_outcome),
            ("reason", e_reason),
            *((f"finger#{k}", e) for k, e in enumerate(e_fingers)),
            *((f"status#{k}", e) for k, e in enumerate(e_status)),
        )
        self._batch(out, S.TOPIC_CONTROLLER_STATE, S.CONTROLLER_STATE, shape, stamps, fill, consts)

    _JSON_SCHEMA_OF = {
        S.TOPIC_CONTROLLER_STATE: "graspctl/ControllerState",
        S.TOPIC_EVENTS: "graspctl/ControlEvent",
        S.TOPIC_OUTCOME: "graspctl/TrialOutcome",
        S.TOPIC_BASELINE: "graspctl/TareBaseline",
    }

    def _json_channel(self, topic: str) -> int:
        ch = self._channel_ids.get(topic)
        if ch is None:
            schema = self._JSON_SCHEMA_OF[topic]
            ch = self._channel(topic, schema, "jsonschema", S.JSON_SCHEMAS[schema].encode(), "json")
        return ch

    def _encode_json(self, out: dict[int, _Encoded], items: list[tuple[str, int, Any]]) -> None:
        parts: dict[int, list[bytes]] = {}
        times: dict[int, list[int]] = {}
        sizes: dict[int, list[int]] = {}
        pack = _MSG_HEADER.pack
        expanded: list[tuple[str, int, bytes]] = []
        for k, (topic, stamp, obj) in enumerate(items):
            if topic == S.TOPIC_CONTROLLER_STATE and "baseline" in obj:
                b = obj["baseline"]
                if b is not None and b != self._last_baseline:
                    self._last_baseline = b
                    expanded.append((S.TOPIC_BASELINE, stamp, dumps({"baseline": b})))
                obj = {key: v for key, v in obj.items() if key != "baseline"}
            expanded.append((topic, stamp, dumps(obj)))
            if k % 4 == 3 and self._thread is not None:
                _yield()
        for topic, stamp, payload in expanded:
            if stamp < 0:
                raise RecordingError(f"{self.path}: {topic}: negative timestamp {stamp} ns")
            self._counted[topic] = self._counted.get(topic, 0) + 1
            self._last_ns = max(self._last_ns, stamp)
            ch = self._json_channel(topic)
            seq = self._seq[ch]
            self._seq[ch] = seq + 1
            rec = pack(MESSAGE_OPCODE, RECORD_HEADER - 9 + len(payload), ch, seq & 0xFFFFFFFF,
                       stamp, stamp) + payload  # fmt: skip
            parts.setdefault(ch, []).append(rec)
            times.setdefault(ch, []).append(stamp)
            sizes.setdefault(ch, []).append(len(rec))
        for ch, ps in parts.items():
            enc = out.setdefault(ch, _Encoded())
            enc.parts.append(b"".join(ps))
            enc.times.append(np.array(times[ch], dtype=np.int64))
            enc.sizes.append(np.array(sizes[ch], dtype=np.int64))

    def _flush_chunk(self) -> None:
        """Hand everything pending to the worker (threaded) or encode and write it now."""
        self._raise_worker_error()
        if self._pending == 0:
            return
        job = _Pending(
            self._biotac, self._fsr, self._joints, self._hand_cmd, self._arm_cmd, self._arm,
            self._truth, self._json, self._bulk, self._ctrl,
        )  # fmt: skip
        self._biotac, self._fsr, self._joints, self._hand_cmd = [], [], [], []
        self._arm_cmd, self._arm, self._truth, self._json = [], [], [], []
        self._bulk, self._bulk_pending, self._ctrl = [], {}, []
        self._pending = 0
        self._chunk_t0 = None
        self._flush_at = -(2**62)
        if self._thread is not None:
            self._queue.put(job)
        else:
            self._encode_and_write(job)

    def _encode_and_write(self, p: _Pending) -> None:
        """Encode one chunk's worth (yielding the GIL between batches) and write it."""
        out: dict[int, _Encoded] = {}
        if p.biotac:
            self._encode_biotac(out, p.biotac)
        if p.fsr:
            self._encode_fsr(out, p.fsr)
        if p.joints:
            self._encode_joint_like(
                out, S.TOPIC_JOINTS, ((j.stamp_ns, j.position_rad, j.effort_nm) for j in p.joints)
            )
        if p.hand_cmd:
            self._encode_joint_like(
                out, S.TOPIC_HAND_COMMAND, ((c.stamp_ns, c.targets_rad, {}) for c in p.hand_cmd)
            )
        if p.arm_cmd:
            self._encode_arm_cmd(out, p.arm_cmd)
        if p.arm:
            self._encode_arm(out, p.arm)
        if p.truth:
            self._encode_truth(out, p.truth)
        if p.ctrl:
            self._encode_controller(out, p.ctrl)
        if p.json:
            self._encode_json(out, p.json)
        if p.bulk:
            self._encode_bulk(out, p.bulk)
        new, self._new_records = self._new_records, []
        self._write_job((new, out))

    # ------------------------------------------------------------------------------ worker ---

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise RecordingError(f"{self.path}: writing the log failed: {err}") from None

    def _work(self) -> None:
        while True:
            job = self._queue.get()
            if job is None:
                return
            if self._error is not None:
                continue  # drain: the main thread reports the first error
            try:
                self._encode_and_write(job)
            except BaseException as e:  # noqa: BLE001 - reported to the main thread
                self._error = e

    def _write_job(self, job: tuple[list[Any], dict[int, _Encoded]]) -> None:
        new_records, out = job
        f = self._file
        if new_records:
            b = RecordBuilder()
            for r in new_records:
                r.write(b)
            f.write(b.end())
        parts: list[bytes] = []
        offset = 0
        index_entries: dict[int, np.ndarray] = {}
        t_lo: int | None = None
        t_hi = 0
        for ch, enc in out.items():
            times = np.concatenate(enc.times)
            sizes = np.concatenate(enc.sizes)
            offs = offset + np.concatenate(([0], np.cumsum(sizes)[:-1]))
            offset += int(sizes.sum())
            parts.extend(enc.parts)
            order = np.argsort(times, kind="stable")  # message indexes are sorted by time
            e = np.empty((times.shape[0], 2), dtype="<u8")
            e[:, 0] = times[order]
            e[:, 1] = offs[order]
            index_entries[ch] = e
            lo, hi = int(times.min()), int(times.max())
            t_lo = lo if t_lo is None else min(t_lo, lo)
            t_hi = max(t_hi, hi)
            self._channel_message_counts[ch] = self._channel_message_counts.get(ch, 0) + len(times)
            self._message_count += len(times)
        if t_lo is None:
            return
        self._t_min = t_lo if self._t_min is None else min(self._t_min, t_lo)
        self._t_max = max(self._t_max, t_hi)
        raw = b"".join(parts)
        if self._zstd is None:
            self._zstd = zstandard.ZstdCompressor(level=self._level)
        data = self._zstd.compress(raw)
        chunk_start = f.tell()
        b = RecordBuilder()
        Chunk(
            compression="zstd",
            data=data,
            message_start_time=t_lo,
            message_end_time=t_hi,
            uncompressed_crc=zlib.crc32(raw),
            uncompressed_size=len(raw),
        ).write(b)
        chunk_bytes = b.end()
        index_start = chunk_start + len(chunk_bytes)
        idx_parts = []
        idx_offsets: dict[int, int] = {}
        pos = index_start
        for ch, e in index_entries.items():
            body = e.tobytes()
            rec = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 2 + 4 + len(body), ch, len(body))
            idx_offsets[ch] = pos
            idx_parts.append(rec)
            idx_parts.append(body)
            pos += len(rec) + len(body)
        f.write(chunk_bytes)
        f.write(b"".join(idx_parts))
        # Push to the OS: a crash of this process then loses only later chunks.
        f.flush()
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=t_lo,
                message_end_time=t_hi,
                chunk_start_offset=chunk_start,
                chunk_length=len(chunk_bytes),
                message_index_offsets=idx_offsets,
                message_index_length=pos - index_start,
                compression="zstd",
                compressed_size=len(data),
                uncompressed_size=len(raw),
            )
        )

    # ---------------------------------------------------------------------- other records ---

    def _write_metadata(self, name: str, data: Mapping[str, str]) -> None:
        b = RecordBuilder()
        Metadata(name=name, metadata=dict(data)).write(b)
        rec = b.end()
        self._metadata_indexes.append(
            MetadataIndex(offset=self._file.tell(), length=len(rec), name=name)
        )
        self._file.write(rec)

    def _write_attachment(self, name: str, media: str, data: bytes, mtime_ns: int) -> None:
        b = RecordBuilder()
        Attachment(create_time=mtime_ns, log_time=0, name=name, media_type=media, data=data).write(
            b
        )
        rec = b.end()
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=self._file.tell(),
                length=len(rec),
                create_time=mtime_ns,
                log_time=0,
                data_size=len(data),
                name=name,
                media_type=media,
            )
        )
        self._file.write(rec)

    def _finish(self) -> None:
        stats = Statistics(
            message_count=self._message_count,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes),
            message_start_time=self._t_min or 0,
            message_end_time=self._t_max,
            channel_message_counts=dict(self._channel_message_counts),
        )
        write_summary(
            self._file,
            self._schemas,
            self._channels,
            stats,
            self._chunk_indexes,
            self._attachment_indexes,
            self._metadata_indexes,
        )
        self._file.flush()
        os.fsync(self._file.fileno())  # the trial is over: make the finished log durable


def write_summary(
    f: Any,
    schemas: Sequence[Schema],
    channels: Sequence[Channel],
    stats: Statistics,
    chunk_indexes: Sequence[ChunkIndex],
    attachment_indexes: Sequence[AttachmentIndex],
    metadata_indexes: Sequence[MetadataIndex],
) -> None:
    """DataEnd, the summary section, summary offsets, footer and magic, at ``f``'s position."""
    b = RecordBuilder()
    DataEnd(data_section_crc=0).write(b)
    f.write(b.end())
    summary_start = f.tell()
    sb = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: Opcode, records: Sequence[Any]) -> None:
        if not records:
            return
        start = sb.count
        for r in records:
            r.write(sb)
        offsets.append(
            SummaryOffset(
                group_opcode=opcode,
                group_start=summary_start + start,
                group_length=sb.count - start,
            )
        )

    group(Opcode.SCHEMA, schemas)
    group(Opcode.CHANNEL, channels)
    group(Opcode.STATISTICS, [stats])
    group(Opcode.CHUNK_INDEX, chunk_indexes)
    group(Opcode.ATTACHMENT_INDEX, attachment_indexes)
    group(Opcode.METADATA_INDEX, metadata_indexes)
    summary_offset_start = summary_start + sb.count
    for o in offsets:
        o.write(sb)
    summary = sb.end()
    f.write(summary)
    fb = RecordBuilder()
    footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start)
    crc = zlib.crc32(footer_head, zlib.crc32(summary))
    Footer(
        summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc
    ).write(fb)
    f.write(fb.end() + MAGIC)


def _mode_str(mode: Any) -> str:
    return str(mode.value if isinstance(mode, Enum) else mode)


def _table(rows: Sequence[Mapping[str, Any]], names: tuple[str, ...], dtype: Any) -> np.ndarray:
    """(len(rows), len(names)) array of ``row[name]``; KeyError if a row lacks a name."""
    m, n = len(rows), len(names)
    if n == 1:
        k = names[0]
        return np.fromiter((r[k] for r in rows), dtype, m).reshape(m, 1)
    get = itemgetter(*names)
    return np.fromiter(chain.from_iterable(map(get, rows)), dtype, m * n).reshape(m, n)


def _enum_str(v: Any) -> str:
    return str(v.value if isinstance(v, Enum) else v)


_CTRL_NUM_F = tuple(n for n, kind in S.CONTROLLER_FINGER_FIELDS[1:] if kind != "stamp")
_CTRL_BOOL_F = frozenset(n for n, kind in S.CONTROLLER_FINGER_FIELDS if kind == "bool")
_CTRL_STAMP_F = tuple(n for n, kind in S.CONTROLLER_FINGER_FIELDS if kind == "stamp")
_CTRL_NUM = attrgetter(*_CTRL_NUM_F)


class NullRecorder:
    """Same interface as :class:`TrialRecorder`, records nothing (benchmarks, ``--no-log``)."""

    def __init__(
        self, path: Path | None = None, metadata: Mapping[str, Any] | None = None,
        attachments: Sequence[Path] = (),
    ) -> None:  # fmt: skip
        self.path = path
        self.message_counts: dict[str, int] = {}

    def open(self) -> None:
        pass

    def biotac(self, frames: Sequence[BioTacFrame]) -> None:
        pass

    def fsr(self, frame: FsrFrame, forces: FsrForces | None) -> None:
        pass

    def joints(self, state: JointState) -> None:
        pass

    def hand_command(self, cmd: HandCommand) -> None:
        pass

    def arm_command(self, cmd: ArmCommand) -> None:
        pass

    def arm(self, state: ArmState) -> None:
        pass

    def controller_state(self, stamp_ns: int, state: Any) -> None:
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

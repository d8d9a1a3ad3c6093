"""Batch encoders: one chunk's frames -> complete MCAP Message records, per channel.

Pure: no file, no thread, no clock. The recorder's worker hands a :class:`Pending` (one chunk's
raw frames, commands, states and events) to :meth:`BatchEncoder.encode`, which returns the new
schema / channel definitions and, per channel, the records laid end to end
(:class:`~graspctl.recording.container.ChannelRecords`), ready for
:meth:`~graspctl.recording.container.ContainerWriter.add_chunk`.

Why batches (the hand-written CDR codec, :mod:`graspctl.recording.cdr`, is ~40x the library
encoders): messages of one channel and one shape (sequence and string lengths) are one numpy
structured array laid out as whole Message records (header + CDR payload), filled column by
column from the frames and written with one ``tobytes()``. A channel's constant parts (record
header, encapsulation, length prefixes, names and frame ids) are kept in a cached template.
Events, the tare baseline and the outcome (and controller state given as dicts) are CDR too,
one message at a time (:func:`~graspctl.recording.cdr.encode_doc`): strings after a header,
their free-form part as JSON text. Log and publish times are the header stamps plus
:attr:`BatchEncoder.log_offset_ns` (the trial's wall-clock start).

One module for every message type's encoder (over the ~500-line guide): they share the batch
machinery and the channel table, and splitting them would spread one layout over files.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, is_dataclass
from enum import Enum
from itertools import chain
from operator import attrgetter, methodcaller
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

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
from graspctl.recording import arm_truth, control_state, tactile
from graspctl.recording import schemas as S
from graspctl.recording.cdr import (
    MESSAGE_OPCODE,
    RECORD_HEADER,
    Slot,
    encode_doc,
    fill_constants,
    record_dtype,
)
from graspctl.recording.container import MESSAGE_HEADER, ChannelRecords
from graspctl.recording.tactile import table

if TYPE_CHECKING:
    from graspctl.recording.api import BioTacRows, TruthBlock
    from graspctl.recording.tf import TfTrack

_NS = 1_000_000_000
_Encoded = ChannelRecords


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


def _yield() -> None:
    """Let a waiting thread take the GIL now. The worker calls this between batches, so the
    control loop waits at most one batch (~0.1 ms) for it, never a 5 ms switch interval."""
    time.sleep(0)


FsrRun = tuple[list[int], list[list[int]], tuple[str, ...], FsrForces | None]


@dataclass
class Pending:
    """One chunk's raw frames, handed from the loop to the worker (kept by reference)."""

    biotac: list[BioTacFrame] = field(default_factory=list)
    biotac_ticks: list[int] = field(default_factory=list)  # frames per biotac() call
    # the same frames as rows (TrialRecorder.biotac_block), used when every call gave them
    biotac_rows: list[BioTacRows] = field(default_factory=list)
    biotac_rate: float | None = None  # their PAC rate; None: some frames came without rows
    fsr: list[tuple[FsrFrame, FsrForces | None]] = field(default_factory=list)
    # or the same readings as runs of rows (TrialRecorder.fsr_block), never both in a chunk:
    # (stamps, counts, pads, the forces of the run's last reading or None)
    fsr_blocks: list[FsrRun] = field(default_factory=list)
    joints: list[JointState] = field(default_factory=list)
    hand_cmd: list[HandCommand] = field(default_factory=list)
    arm_cmd: list[ArmCommand] = field(default_factory=list)
    arm: list[ArmState] = field(default_factory=list)
    truth: list[SimTruth] = field(default_factory=list)
    # or the same as rows (TrialRecorder.truth_block), never both in a chunk
    truth_blocks: list[TruthBlock] = field(default_factory=list)
    json: list[tuple[str, int, Any]] = field(default_factory=list)  # topic, stamp, JSON-able
    bulk: list[tuple[str, Any, Any]] = field(default_factory=list)  # whole-array batches
    ctrl: list[tuple[int, Any]] = field(default_factory=list)  # stamp, ControllerState
    final: bool = False  # the log's last chunk (close()): nothing is held back for the next


@dataclass(frozen=True)
class NewSchema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class NewChannel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str


class BatchEncoder:
    """Encodes chunks of one log: owns its channel table, sequence numbers and templates.

    ``path`` names the log in errors; ``yield_between`` (a worker thread encodes) gives the GIL
    back after every batch so the control loop waits at most one batch for it.
    """

    def __init__(self, path: Path, yield_between: bool = False) -> None:
        self.path = path
        self._yield_between = yield_between
        self.counted: dict[str, int] = {}  # messages encoded, per topic
        self.last_ns = 0  # latest stamp encoded
        self.log_offset_ns = 0  # added to every stamp for the MCAP log/publish times
        self._schema_ids: dict[str, int] = {}
        self._channel_ids: dict[str, int] = {}
        self._new: list[NewSchema | NewChannel] = []
        self._seq: dict[int, int] = {}
        # (channel, shape, consts) -> the template record, whether it has header.stamp, and
        # its bytes (uint8)
        self._templates: dict[tuple[Any, ...], tuple[np.ndarray, bool, np.ndarray]] = {}
        self._size_cols: dict[tuple[int, int], np.ndarray] = {}
        self._last_baseline: Any = None  # last baseline dict written (JSON states)
        self._last_baseline_obj: Any = None  # last HandBaseline written (CDR states)
        self.tf: TfTrack | None = None  # /robot_description and /tf (simulated trials)
        # the forces of FSR frames given without them (TrialRecorder.defer_fsr_forces)
        self.fsr_converter: Callable[[FsrFrame], FsrForces] | None = None
        # tactile._deferred's conversions: (pads, key form) -> reading key -> newtons
        self.fsr_memo: dict[tuple[Any, ...], dict[Any, tuple[float, ...]]] = {}

    def encode(self, p: Pending) -> tuple[list[NewSchema | NewChannel], dict[int, ChannelRecords]]:
        """One chunk's worth: the definitions first seen in it, and the records per channel."""
        out: dict[int, _Encoded] = {}
        if p.biotac:
            rows = p.biotac_rows if p.biotac_rate is not None else None
            tactile.encode_biotac(self, out, p.biotac, p.biotac_ticks, rows, p.biotac_rate)
        if p.fsr:
            tactile.encode_fsr(self, out, p.fsr, self.fsr_converter)
        elif p.fsr_blocks:
            tactile.encode_fsr_blocks(self, out, p.fsr_blocks, self.fsr_converter)
        if p.joints:
            self._encode_joint_like(out, S.TOPIC_JOINTS, p.joints, "position_rad", "effort_nm")
        if p.hand_cmd:
            self._encode_joint_like(out, S.TOPIC_HAND_COMMAND, p.hand_cmd, "targets_rad", None)
        if p.arm_cmd:
            self._encode_arm_cmd(out, p.arm_cmd)
        if p.arm:
            self._encode_arm(out, p.arm)
        poses = None  # the chunk's object poses, for /tf
        if p.truth:
            poses = self._encode_truth(out, p.truth)
        elif p.truth_blocks:
            poses = arm_truth.encode_truth_rows(self, out, p.truth_blocks)
        if p.ctrl:
            self._encode_controller(out, p.ctrl)
        if p.json:
            self._encode_docs(out, p.json)
        if p.bulk:
            self._encode_bulk(out, p.bulk)
        if self.tf is not None:
            self.tf.encode(self, out, p, poses)
        new, self._new = self._new, []
        return new, out

    def _encode_bulk(self, out: dict[int, _Encoded], bulk: list[tuple[str, Any, Any]]) -> None:
        fingers: list[tuple[int, np.ndarray, dict[str, np.ndarray]]] = []
        for kind, key, data in bulk:
            if kind == "biotac":
                tactile.biotac_batch(self, out, str(key), data)
                if key in S.TACTILE_FINGERS:  # /rh/tactile: the fingers' frames of one stamp
                    fingers.append((S.TACTILE_FINGERS.index(key), data["stamp"], data))
            elif kind == "fsr":
                st, counts, force = data
                names = tuple(key)
                tactile.fsr_batch_arrays(self, out, names, st, counts, force)
            else:
                st, h, v = data

                def fill(a: np.ndarray, h: np.ndarray = h, v: np.ndarray = v) -> None:
                    a["height_m"] = h
                    a["velocity_mps"] = v

                self._batch(out, S.TOPIC_ARM_STATE, S.ARM_STATE, (0, 0, 0, 0, 0), st, fill)
        if fingers:
            tactile.tactile_all(self, out, fingers)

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
            self._new.append(NewSchema(sid, schema, schema_enc, schema_data))
        ch = len(self._channel_ids) + 1
        self._channel_ids[topic] = ch
        self._new.append(NewChannel(ch, sid, topic, msg_enc))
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
        slots: tuple[Slot, ...] | None = None,
    ) -> None:
        """Encode one batch of same-shape messages of one channel as MCAP Message records.

        ``consts``: (field, value) pairs the same in every message of the batch (names,
        frame ids): written once into the channel's cached template record. ``slots``: the
        message's layout when :func:`~graspctl.recording.schemas.slots` cannot give it (a
        sequence of messages unrolled for this batch, /tf); a message without a top-level
        header has its stamps written by ``fill``."""
        ch = self._ros_channel(topic, msg)
        frame = _FRAME_BYTES.get(topic)
        if frame is not None:  # the topic's frame_id, one more constant of the template
            k = _frame_slot(msg)
            shape = (*shape[:k], len(frame), *shape[k + 1 :])
            consts = (*consts, ("header.frame_id", frame))
        key = (ch, shape, consts)
        got = self._templates.get(key)
        if got is None:
            # One record of this channel, shape and constants with everything that follows
            # from them (record header, encapsulation, length prefixes), copied per batch.
            if len(self._templates) > 4096:
                self._templates.clear()
            if slots is None:
                slots = S.slots(msg)
            dt = record_dtype(slots, shape)
            tmpl = np.zeros(1, dtype=dt)
            tmpl["_op"] = MESSAGE_OPCODE
            tmpl["_len"] = dt.itemsize - 9
            tmpl["_channel"] = ch
            fill_constants(tmpl, slots, shape)
            for name, value in consts:
                tmpl[name] = value
            # dtype.fields builds a new mapping of every field at each access (~300 for /tf)
            got = self._templates[key] = (tmpl, "header.stamp.sec" in dt.fields,  # type: ignore[operator]
                                          tmpl.view(np.uint8).reshape(dt.itemsize))  # fmt: skip
        tmpl, stamped, row = got
        dt = tmpl.dtype
        n = stamps.shape[0]
        self.counted[topic] = self.counted.get(topic, 0) + n
        lo, hi = int(stamps.min()), int(stamps.max())
        if lo < 0:
            raise RecordingError(f"{self.path}: {topic}: negative timestamp {lo} ns")
        self.last_ns = max(self.last_ns, hi)
        # n copies of the template record, byte for byte: np.repeat copies a structured
        # dtype field by field (0.7 ms for 29 /tf records of 24 links; a broadcast is a memcpy).
        # The bytes are made first and the records viewed on them: np.empty of a structured
        # dtype, and each .view() between it and uint8, cost ~10-20 us here (numpy checks the
        # dtype's fields), ~290 batches a bottle trial
        buf = np.empty(n * dt.itemsize, np.uint8)
        buf.reshape(n, dt.itemsize)[:] = row
        arr = np.frombuffer(buf, dt)
        seq0 = self._seq[ch]
        arr["_seq"] = np.arange(seq0, seq0 + n, dtype=np.uint32)
        self._seq[ch] = seq0 + n
        log_times = stamps + self.log_offset_ns if self.log_offset_ns else stamps
        arr["_log_time"] = log_times
        arr["_publish_time"] = log_times
        if stamped:
            arr["header.stamp.sec"], arr["header.stamp.nanosec"] = np.divmod(stamps, _NS)
        fill(arr)
        enc = out.setdefault(ch, _Encoded())
        # the records' own buffer (the container joins a chunk's parts: no tobytes() copy)
        enc.parts.append(buf.data)
        enc.times.append(log_times)
        enc.sizes.append(self._sizes(n, dt.itemsize))
        if self._yield_between:
            _yield()

    def _sizes(self, n: int, itemsize: int) -> np.ndarray:
        """n record sizes of ``itemsize`` (read-only, shared: most batches of a trial have
        one of a few lengths; the container only reads them)."""
        col = self._size_cols.get((n, itemsize))
        if col is None:
            if len(self._size_cols) > 256:
                self._size_cols.clear()
            col = self._size_cols[(n, itemsize)] = np.full(n, itemsize, dtype=np.int64)
            col.flags.writeable = False
        return col

    def _encode_joint_like(
        self,
        out: dict[int, _Encoded],
        topic: str,
        items: Sequence[Any],
        pos_attr: str,
        eff_attr: str | None,
    ) -> None:
        """JointState messages from ``items`` (JointState or HandCommand): names from the
        ``pos_attr`` mapping, efforts from ``eff_attr``'s; one batch per name tuple and
        whether efforts are given (one, on a trial: its keys pulled with map() in C)."""
        stamps_all = list(map(_STAMP_NS, items))
        poss = list(map(attrgetter(pos_attr), items))
        effs = list(map(attrgetter(eff_attr), items)) if eff_attr else [{}] * len(items)
        ids = list(map(id, poss))
        repeats = len(set(ids)) * 2 <= len(ids)  # a command while the targets hold
        if repeats:  # each mapping's names once
            name_of = {k: tuple(d) for k, d in dict(zip(ids, poss, strict=True)).items()}
            names_each = list(map(name_of.__getitem__, ids))
        else:
            names_each = list(map(tuple, poss))
        keys = list(zip(names_each, map(bool, effs), strict=True))
        groups: dict[tuple[tuple[str, ...], bool], list[int]] = {}
        if keys.count(keys[0]) == len(keys):  # compared in C, no hash of each name tuple
            groups[keys[0]] = list(range(len(keys)))
        else:
            for i, key in enumerate(keys):
                groups.setdefault(key, []).append(i)
        for (names, has_e), idx in groups.items():
            whole = len(idx) == len(keys)
            ps = poss if whole else [poss[i] for i in idx]
            es = effs if whole else [effs[i] for i in idx]
            st = stamps_all if whole else [stamps_all[i] for i in idx]
            stamps = np.fromiter(st, np.int64, len(st))
            enc = [n.encode() for n in names]
            ne = len(names) if has_e else 0

            def fill(a: np.ndarray, ps: Any = ps, es: Any = es, names: Any = names,
                     ne: int = ne) -> None:  # fmt: skip
                m, nn = len(ps), len(names)
                if names and repeats:  # the key is tuple(position): values() in name order
                    a["position"] = _value_rows(ps, m, nn)
                elif names:
                    a["position"] = np.fromiter(
                        chain.from_iterable(map(_VALUES, ps)), np.float64, m * nn
                    ).reshape(m, nn)
                if ne:
                    try:
                        eff = table(es, names, np.float64)
                    except KeyError:  # an effort missing for some joint: NaN there
                        eff = np.array([[e.get(n, np.nan) for n in names] for e in es])
                    a["effort"] = eff

            shape = (0, 0, 0, tuple(len(e) for e in enc), len(names), 0, ne)
            consts = tuple((f"name#{k}", e) for k, e in enumerate(enc))
            self._batch(out, topic, S.JOINT_STATE, shape, stamps, fill, consts)

    def _encode_arm_cmd(self, out: dict[int, _Encoded], items: list[ArmCommand]) -> None:
        arm_truth.encode_arm_cmd(self, out, items)

    def _encode_arm(self, out: dict[int, _Encoded], items: list[ArmState]) -> None:
        arm_truth.encode_arm(self, out, items)

    def _encode_truth(
        self, out: dict[int, _Encoded], items: list[SimTruth]
    ) -> arm_truth.TruthPoses:
        return arm_truth.encode_truth(self, out, items)

    def _encode_controller(self, out: dict[int, _Encoded], items: list[tuple[int, Any]]) -> None:
        control_state.encode_controller(self, out, items)

    def _encode_docs(self, out: dict[int, _Encoded], items: list[tuple[str, int, Any]]) -> None:
        """Events, baselines, outcomes and dict controller states: one CDR message each
        (header, then strings; see :data:`graspctl.recording.schemas.DOC_TOPICS`)."""
        parts: dict[int, list[bytes]] = {}
        times: dict[int, list[int]] = {}
        sizes: dict[int, list[int]] = {}
        pack = MESSAGE_HEADER.pack
        expanded: list[tuple[str, int, Any]] = []
        for topic, stamp, obj in items:
            if topic == S.TOPIC_CONTROLLER_STATE and "baseline" in obj:
                b = obj["baseline"]
                if b is not None and b != self._last_baseline:
                    self._last_baseline = b
                    expanded.append((S.TOPIC_BASELINE, stamp, {"baseline": b}))
                obj = {key: v for key, v in obj.items() if key != "baseline"}
            expanded.append((topic, stamp, obj))
        off = self.log_offset_ns
        for k, (topic, stamp, obj) in enumerate(expanded):
            if stamp < 0:
                raise RecordingError(f"{self.path}: {topic}: negative timestamp {stamp} ns")
            msg, keys = S.DOC_TOPICS[topic]
            strings = [_doc_field(obj, key) for key in keys]
            payload = encode_doc(stamp, _FRAME_BYTES[topic], strings)
            self.counted[topic] = self.counted.get(topic, 0) + 1
            self.last_ns = max(self.last_ns, stamp)
            ch = self._ros_channel(topic, msg)
            seq = self._seq[ch]
            self._seq[ch] = seq + 1
            t = stamp + off
            rec = pack(MESSAGE_OPCODE, RECORD_HEADER - 9 + len(payload), ch, seq & 0xFFFFFFFF,
                       t, t) + payload  # fmt: skip
            parts.setdefault(ch, []).append(rec)
            times.setdefault(ch, []).append(t)
            sizes.setdefault(ch, []).append(len(rec))
            if k % 4 == 3 and self._yield_between:
                _yield()
        for ch, ps in parts.items():
            enc = out.setdefault(ch, _Encoded())
            enc.parts.append(b"".join(ps))
            enc.times.append(np.array(times[ch], dtype=np.int64))
            enc.sizes.append(np.array(sizes[ch], dtype=np.int64))


def _value_rows(ps: Sequence[Mapping[str, float]], m: int, nn: int) -> np.ndarray:
    """(m, nn) of each mapping's values, in order; a mapping repeated (the same object: a
    controller hands over its targets' dict again while they hold, 1,501 of a bottle trial's
    1,621 hand commands) is read once and its row repeated."""
    ids = list(map(id, ps))
    once = dict(zip(ids, ps, strict=True))
    k = len(once)
    rows = np.fromiter(chain.from_iterable(map(_VALUES, once.values())), np.float64, k * nn)
    at = dict(zip(once, range(k), strict=True))
    out: np.ndarray = rows.reshape(k, nn)[np.fromiter(map(at.__getitem__, ids), np.intp, m)]
    return out


def _doc_field(obj: Any, key: str) -> bytes:
    """One string field of a document message: JSON text for the object-valued keys."""
    if key == "":
        return dumps(obj)
    v = obj.get(key) if isinstance(obj, Mapping) else None
    if key in S.JSON_KEYS:
        return dumps({} if v is None else v)
    return b"" if v is None else S.enum_text(v).encode()


_FRAME_BYTES = {t: f.encode() for t, f in S.FRAME_OF_TOPIC.items()}


def _frame_slot(msg: str) -> int:
    k = _FRAME_SLOT.get(msg)
    if k is None:  # not setdefault: its default (a walk of every slot) is built at each call
        k = _FRAME_SLOT[msg] = [sl.path for sl in S.slots(msg)].index("header.frame_id")
    return k


_FRAME_SLOT: dict[str, int] = {}


_STAMP_NS = attrgetter("stamp_ns")
_VALUES = methodcaller("values")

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
from graspctl.recording import schemas as S
from graspctl.recording import tactile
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
    from graspctl.recording.api import BioTacRows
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
        self._templates: dict[tuple[Any, ...], np.ndarray] = {}  # (channel, shape, consts)
        self._last_baseline: Any = None  # last baseline dict written (JSON states)
        self._last_baseline_obj: Any = None  # last HandBaseline written (CDR states)
        self.tf: TfTrack | None = None  # /robot_description and /tf (simulated trials)
        # the forces of FSR frames given without them (TrialRecorder.defer_fsr_forces)
        self.fsr_converter: Callable[[FsrFrame], FsrForces] | None = None
        self.fsr_memo: dict[tuple[tuple[str, ...], bytes], tuple[float, ...]] = {}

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
        if p.truth:
            self._encode_truth(out, p.truth)
        if p.ctrl:
            self._encode_controller(out, p.ctrl)
        if p.json:
            self._encode_docs(out, p.json)
        if p.bulk:
            self._encode_bulk(out, p.bulk)
        if self.tf is not None:
            self.tf.encode(self, out, p)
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
        tmpl = self._templates.get(key)
        if tmpl is None:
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
            self._templates[key] = tmpl
        dt = tmpl.dtype
        n = stamps.shape[0]
        self.counted[topic] = self.counted.get(topic, 0) + n
        lo, hi = int(stamps.min()), int(stamps.max())
        if lo < 0:
            raise RecordingError(f"{self.path}: {topic}: negative timestamp {lo} ns")
        self.last_ns = max(self.last_ns, hi)
        # n copies of the template record, byte for byte: np.repeat copies a structured
        # dtype field by field (0.7 ms for 29 /tf records of 24 links; a broadcast is a memcpy)
        arr = np.empty(n, dtype=dt)
        arr.view(np.uint8).reshape(n, dt.itemsize)[:] = tmpl.view(np.uint8)
        seq0 = self._seq[ch]
        arr["_seq"] = np.arange(seq0, seq0 + n, dtype=np.uint32)
        self._seq[ch] = seq0 + n
        log_times = stamps + self.log_offset_ns if self.log_offset_ns else stamps
        arr["_log_time"] = log_times
        arr["_publish_time"] = log_times
        if "header.stamp.sec" in dt.fields:  # type: ignore[operator]
            arr["header.stamp.sec"] = stamps // _NS
            arr["header.stamp.nanosec"] = stamps % _NS
        fill(arr)
        enc = out.setdefault(ch, _Encoded())
        enc.parts.append(arr.tobytes())
        enc.times.append(log_times)
        enc.sizes.append(np.full(n, dt.itemsize, dtype=np.int64))
        if self._yield_between:
            _yield()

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
        keys = list(zip(map(tuple, poss), map(bool, effs), strict=True))
        groups: dict[tuple[tuple[str, ...], bool], list[int]] = {}
        if len(dict.fromkeys(keys)) == 1:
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
                if names:  # the group's key is tuple(position): values() are in name order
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
                            a[name] = table(rows, fingers, np.float64)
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
            self._encode_docs(out, baselines)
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
            if "attempt" in (a.dtype.names or ()):
                a["attempt"] = [getattr(st, "attempt", 1) for _, st in sts]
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

        # shape by field name (the definition's order is the schema's business): strings by
        # length, the per-finger sequences by finger count
        lengths = {
            "header.frame_id": 0,
            "phase": len(e_phase),
            "outcome": len(e_outcome),
            "reason": len(e_reason),
            "finger": tuple(map(len, e_fingers)),
            "status": tuple(map(len, e_status)),
        }
        shape = tuple(
            lengths.get(sl.path, nf if sl.kind == "seq" else 0)
            for sl in S.slots(S.CONTROLLER_STATE)
        )
        consts = (
            ("phase", e_phase),
            ("outcome", e_outcome),
            ("reason", e_reason),
            *((f"finger#{k}", e) for k, e in enumerate(e_fingers)),
            *((f"status#{k}", e) for k, e in enumerate(e_status)),
        )
        self._batch(out, S.TOPIC_CONTROLLER_STATE, S.CONTROLLER_STATE, shape, stamps, fill, consts)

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


def _doc_field(obj: Any, key: str) -> bytes:
    """One string field of a document message: JSON text for the object-valued keys."""
    if key == "":
        return dumps(obj)
    v = obj.get(key) if isinstance(obj, Mapping) else None
    if key in S.JSON_KEYS:
        return dumps({} if v is None else v)
    return b"" if v is None else _enum_str(v).encode()


_FRAME_BYTES = {t: f.encode() for t, f in S.FRAME_OF_TOPIC.items()}


def _frame_slot(msg: str) -> int:
    return _FRAME_SLOT.setdefault(msg, [sl.path for sl in S.slots(msg)].index("header.frame_id"))


_FRAME_SLOT: dict[str, int] = {}


def _mode_str(mode: Any) -> str:
    return str(mode.value if isinstance(mode, Enum) else mode)


def _enum_str(v: Any) -> str:
    return str(v.value if isinstance(v, Enum) else v)


_CTRL_NUM_F = tuple(n for n, kind in S.CONTROLLER_FINGER_FIELDS[1:] if kind != "stamp")
_CTRL_BOOL_F = frozenset(n for n, kind in S.CONTROLLER_FINGER_FIELDS if kind == "bool")
_CTRL_STAMP_F = tuple(n for n, kind in S.CONTROLLER_FINGER_FIELDS if kind == "stamp")
_CTRL_NUM = attrgetter(*_CTRL_NUM_F)
_STAMP_NS = attrgetter("stamp_ns")
_VALUES = methodcaller("values")

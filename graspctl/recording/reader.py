"""Reading graspctl logs: metadata, attachments, events, and bulk numpy series per channel.

Fast path (a generic topic-filtered reader took 49-92 s per field for an hour of rig data, an
index-based bulk path ~5 s per topic): each chunk is decompressed once for all requested
channels; its Message Index records give each channel's record offsets; records of one size
are decoded together with the numpy dtype of their CDR layout (:mod:`graspctl.recording.cdr`),
zero-copy when they are contiguous (as the graspctl writer lays them out), by a gather
otherwise (any MCAP writer). The series are built by :mod:`graspctl.recording.series`; the
file's structure is read by :mod:`graspctl.recording.container`.

Bad input (issue 12): a chunk that fails its CRC or any size check, or whose records do not
decode, is skipped with a warning naming it and counted in :attr:`GraspctlLog.bad_chunks`;
never used. Truncated logs (a crash mid-write: no summary, no footer) are scanned record by
record; every complete chunk is kept and :attr:`GraspctlLog.warnings` says where the log ends.
:func:`~graspctl.recording.recover.recover` rewrites such a log into a valid, indexed file.

Times: every time this reader returns is trial time, the header stamps' clock: a format-2
log's MCAP log times are wall clock (trial stamp + ``trial_start_unix_ns``), and the reader
subtracts that offset (:attr:`GraspctlLog.start_unix_ns`) from them, so analysis sees the same
numbers for old and new logs. Document topics (events, baseline, outcome, dict controller
state) come back as the dicts format 1 stored as JSON, whichever encoding the log has.

Errors: a file that is missing, not MCAP, or MCAP but not a graspctl log, or that cannot be
read at all, raises :class:`~graspctl.errors.RecordingError` with one line naming the file.

Size: one log object whose typed series share the preload and decoding caches; the series
types themselves live in :mod:`graspctl.recording.series`.
"""

from __future__ import annotations

import functools
import json
import struct
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import numpy as np

from graspctl.errors import RecordingError
from graspctl.recording import schemas as S
from graspctl.recording.cdr import (
    RECORD_HEADER,
    CdrError,
    Slot,
    decode_doc,
    read_shape,
    record_dtype,
)
from graspctl.recording.container import (
    MAGIC,
    Attachment,
    ChannelInfo,
    ContainerReader,
    CorruptRecord,
)
from graspctl.recording.series import (
    ArmSeries,
    BioTacSeries,
    Block,
    Blocks,
    FsrSeries,
    JointSeries,
    LoggedEvent,
    TruthSeries,
    arm_command_columns,
    arm_series,
    biotac_series,
    controller_dicts,
    fsr_series,
    joint_series,
    truth_series,
)

__all__ = [
    "MAGIC",
    "ArmSeries",
    "Attachment",
    "BioTacSeries",
    "Block",
    "ChannelInfo",
    "FsrSeries",
    "GraspctlLog",
    "JointSeries",
    "LoggedEvent",
    "TruthSeries",
    "open_log",
]

MAX_SHAPES_PER_SIZE = 256
"""Distinct message shapes of one record size in one chunk (graspctl writes a handful: PAC
counts, name sets, controller phases); more means crafted input, refused rather than decoded
in quadratic time."""

_DECODE_ERRORS = (
    CorruptRecord,
    CdrError,
    ValueError,
    IndexError,
    KeyError,
    TypeError,
    struct.error,
    UnicodeDecodeError,
    OverflowError,
    RecursionError,
)

_P = ParamSpec("_P")
_R = TypeVar("_R")


def _one_line(fn: Callable[_P, _R]) -> Callable[_P, _R]:
    """A typed read on corrupt content ends in one RecordingError naming the file, never a
    numpy / json / struct traceback."""

    @functools.wraps(fn)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return fn(*args, **kwargs)
        except RecordingError:
            raise
        except _DECODE_ERRORS as e:
            log = args[0]
            path = getattr(log, "path", "?")
            raise RecordingError(
                f"{path}: corrupt log content ({fn.__name__}: {type(e).__name__}: {e})"
            ) from None

    return wrapper


class GraspctlLog:
    """An open graspctl log. Use :func:`open_log`; close it (or use ``with``).

    ``warnings``: what was skipped or repaired, one line each; ``bad_chunks``: how many chunks
    (or damaged stretches of a scanned file) were skipped as corrupt; ``truncated``: the file
    has no usable summary (a crash mid-write).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        # Warnings then give times from the trial's start, not the wall-clock log times.
        self._c = ContainerReader(self.path, origin=(S.METADATA_NAME, S.START_KEY))
        self.channels: dict[int, ChannelInfo] = self._c.channels
        self._by_topic = {c.topic: c for c in self.channels.values()}
        self._cache: dict[int, list[tuple[np.ndarray, Block | list[bytes]]]] = {}
        self._counts = self._c.counts
        self.start_unix_ns = 0
        """The trial's start in wall-clock ns (log time - trial time); 0 in format-1 logs."""
        try:
            self._check_format()
        except RecordingError:
            self._c.close()
            raise

    def _check_format(self) -> None:
        c = self._c
        meta = c.metadata.get(S.METADATA_NAME)
        if meta is None or "graspctl_format" not in meta:
            if c.truncated and c.size < 64 * 1024 and not c.chunks:
                raise RecordingError(
                    f"{self.path}: truncated MCAP file ({c.size} bytes) that ends before "
                    "any graspctl metadata or data"
                )
            raise RecordingError(
                f"{self.path}: an MCAP file but not a graspctl log (no '{S.METADATA_NAME}' "
                "metadata record)"
            )
        fmt = meta["graspctl_format"]
        if not fmt.isdigit() or len(fmt) > 6:
            raise RecordingError(f"{self.path}: unreadable graspctl_format {fmt[:20]!r}")
        if int(fmt) > S.FORMAT_VERSION:
            raise RecordingError(
                f"{self.path}: graspctl log format {fmt} is newer than this graspctl reads "
                f"({S.FORMAT_VERSION})"
            )
        start = meta.get(S.START_KEY, "0")
        if not start.isdigit() or len(start) > 19:
            raise RecordingError(f"{self.path}: unreadable {S.START_KEY} {start[:24]!r}")
        self.start_unix_ns = int(start)

    @property
    def warnings(self) -> list[str]:
        return self._c.warnings

    @property
    def truncated(self) -> bool:
        return self._c.truncated

    @property
    def bad_chunks(self) -> int:
        """Chunks skipped as corrupt so far (CRC, sizes, undecodable records). Chunks are read
        on first use: after the reads a caller makes (``preload``), this counts those."""
        return self._c.bad_chunks

    @property
    def chunk_count(self) -> int:
        """Chunks found in the file (bad ones included)."""
        return len(self._c.chunks)

    @property
    def scan_end(self) -> int:
        return self._c.scan_end

    def close(self) -> None:
        self._c.close()

    def __enter__(self) -> GraspctlLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------------- metadata ---

    @property
    def metadata(self) -> dict[str, Any]:
        """The trial's metadata as given to the recorder (values JSON-decoded)."""
        raw = self._c.metadata.get(S.METADATA_NAME, {})
        out: dict[str, Any] = {}
        for k, v in raw.items():
            if k in ("graspctl_format", "format", "recorder", "created_unix_ns", S.START_KEY):
                continue
            try:
                out[k] = json.loads(v)
            except (ValueError, RecursionError):
                out[k] = v
        return out

    @property
    def format_info(self) -> dict[str, str]:
        return dict(self._c.metadata.get(S.METADATA_NAME, {}))

    @property
    def outcome(self) -> dict[str, Any] | None:
        """{'outcome': ..., 'summary': {...}} written by close(); None if the log lacks it."""
        m = self._c.metadata.get(S.OUTCOME_METADATA_NAME)
        if m is not None:
            try:
                d = json.loads(m["summary"])
                if isinstance(d, dict):
                    return d
            except (KeyError, ValueError, RecursionError):
                pass
            return {"outcome": m.get("outcome"), "summary": {}}
        msgs = self.json_messages(S.TOPIC_OUTCOME)
        last = msgs[-1][1] if msgs else None
        return dict(last) if isinstance(last, dict) else None

    @property
    def attachments(self) -> list[Attachment]:
        return list(self._c.attachments)

    def topics(self) -> dict[str, str]:
        """topic -> schema name."""
        return {c.topic: c.schema_name for c in self.channels.values()}

    def message_counts(self) -> dict[str, int]:
        """Messages per topic (from the statistics, or by counting a truncated log)."""
        if self._counts is None:
            counts: dict[int, int] = {}
            for c, data in self._good_chunks():
                try:
                    offs = self._c.message_offsets(c, data, self.channels)
                except CorruptRecord as e:
                    self._c.bad(c, str(e))
                    continue
                for ch, (t, _o, _n) in offs.items():
                    counts[ch] = counts.get(ch, 0) + len(t)
            self._counts = counts
        return {self.channels[ch].topic: n for ch, n in self._counts.items() if ch in self.channels}

    @property
    def time_range_ns(self) -> tuple[int, int]:
        ok = [c for c in self._c.chunks if not self._c.is_bad(c)]
        if not ok:
            return (0, 0)
        off = self.start_unix_ns
        return (min(c.start_ns for c in ok) - off, max(c.end_ns for c in ok) - off)

    # ----------------------------------------------------------------------- bulk reading ---

    def _good_chunks(self, wanted: set[int] | None = None) -> Iterator[tuple[Any, bytes]]:
        """(chunk, uncompressed records) of every usable chunk that may hold ``wanted``."""
        for c in self._c.chunks:
            idx = c.index_offsets
            if wanted is not None and idx is not None and not wanted.intersection(idx):
                continue
            data = self._c.chunk_data(c)
            if data is not None:
                yield c, data

    def _load_channels(self, channel_ids: Iterable[int]) -> None:
        """Decode every chunk once for all of ``channel_ids`` not yet cached; a chunk whose
        records do not decode is skipped whole (warned, counted), never half used."""
        wanted = {ch for ch in channel_ids if ch not in self._cache}
        if not wanted:
            return
        for ch in wanted:
            self._cache[ch] = []
        for c, data in self._good_chunks(wanted):
            try:
                got = self._decode_chunk(c, data, wanted)
            except _DECODE_ERRORS as e:
                self._c.bad(c, f"does not decode ({type(e).__name__}: {e})")
                continue
            for ch, items in got.items():
                self._cache[ch].extend(items)

    def _decode_chunk(
        self, c: Any, data: bytes, wanted: set[int]
    ) -> dict[int, list[tuple[np.ndarray, Block | list[bytes]]]]:
        got: dict[int, list[tuple[np.ndarray, Block | list[bytes]]]] = {}
        for ch, (times, offsets, sizes) in self._c.message_offsets(c, data, wanted).items():
            if times.size and (int(times.min()) < c.start_ns or int(times.max()) > c.end_ns):
                raise CorruptRecord("messages stamped outside the chunk's time range")
            info = self.channels.get(ch)
            if info is None:
                continue  # a channel the file never defined: not ours to guess
            if self.start_unix_ns:
                times = times - self.start_unix_ns  # trial time, the header stamps' clock
            if info.message_encoding == "cdr" and info.schema_name not in S.DOC_TYPES:
                got[ch] = list(self._decode_cdr(info, data, times, offsets, sizes))
            else:
                payloads = [
                    data[o + RECORD_HEADER : o + n]
                    for o, n in zip(offsets.tolist(), sizes.tolist(), strict=True)
                ]
                got[ch] = [(times, payloads)]
        return got

    def _decode_cdr(
        self,
        info: ChannelInfo,
        data: bytes,
        times: np.ndarray,
        offsets: np.ndarray,
        sizes: np.ndarray,
    ) -> list[tuple[np.ndarray, Block]]:
        if info.schema_name not in S.DEFINITIONS:
            raise RecordingError(
                f"{self.path}: topic {info.topic} has schema {info.schema_name!r}, unknown to "
                "this graspctl"
            )
        slots = self._slots(info)
        buf = np.frombuffer(data, dtype=np.uint8)
        out: list[tuple[np.ndarray, Block]] = []
        order = np.argsort(sizes, kind="stable")
        cuts = np.flatnonzero(np.diff(sizes[order])) + 1
        for grp in np.split(order, cuts):
            size = int(sizes[grp[0]])
            o = offsets[grp]
            t = times[grp]
            n = o.shape[0]
            o0 = int(o[0])
            if size <= RECORD_HEADER:
                raise CorruptRecord(f"{info.topic}: a message with an empty payload")
            if n == 1 or bool(np.all(np.diff(o) == size)):
                raw2d = buf[o0 : o0 + n * size].reshape(n, size)  # contiguous: a view
            else:  # gather record by record: memory = the records' own size
                joined = b"".join(data[k : k + size] for k in o.tolist())
                raw2d = np.frombuffer(joined, np.uint8).reshape(n, size)
            remaining = np.arange(n)
            for _ in range(MAX_SHAPES_PER_SIZE):
                # Shape from the first remaining record; the records that agree with it on
                # every length prefix and every string (names) form one block.
                k0 = int(remaining[0])
                shape = read_shape(slots, raw2d[k0, RECORD_HEADER:].tobytes())
                dt = record_dtype(slots, shape)
                if dt.itemsize != size:
                    raise CorruptRecord(f"{info.topic}: record size disagrees with its CDR")
                rows = raw2d if remaining.size == n else raw2d[remaining]
                recs = np.ascontiguousarray(rows).view(dt).reshape(-1)
                match = self._uniform(recs, dt)
                if bool(match.all()):
                    out.append((t[remaining], Block(shape, recs.copy(), slots)))
                    break
                out.append((t[remaining[match]], Block(shape, recs[match], slots)))
                remaining = remaining[~match]
            else:
                raise CorruptRecord(f"{info.topic}: over {MAX_SHAPES_PER_SIZE} message shapes")
        return out

    def _slots(self, info: ChannelInfo) -> tuple[Slot, ...]:
        """The message layout the log was written with (its channel's schema text), so logs
        of an older definition keep reading; ours when the log carries no usable text."""
        if info.schema_encoding != "ros2msg" or not info.schema_data:
            return S.slots(info.schema_name)
        try:
            text = info.schema_data.decode()
            return S.slots_from_schema(info.schema_name, text)
        except (UnicodeDecodeError, ValueError, KeyError, RecursionError) as e:
            raise RecordingError(
                f"{self.path}: topic {info.topic}: unreadable schema text ({e})"
            ) from None

    @staticmethod
    def _uniform(recs: np.ndarray, dt: np.dtype) -> np.ndarray:
        """Rows equal to row 0 on every length prefix and every string field."""
        ok = np.ones(recs.shape[0], dtype=bool)
        for name in dt.names or ():
            if name.endswith("#n") or dt.fields[name][0].kind == "S":  # type: ignore[index]
                col = recs[name]
                ok &= col == col[0]
        return ok

    def preload(self, topics: Iterable[str]) -> None:
        """Decode these topics in one pass over the chunks (what analysis calls first)."""
        self._load_channels(self._by_topic[t].id for t in topics if t in self._by_topic)

    def blocks(self, topic: str) -> Blocks:
        """Raw decoded blocks of a CDR topic: (log times, Block) in file order."""
        info = self._by_topic.get(topic)
        if info is None:
            return []
        self._load_channels([info.id])
        return [(t, b) for t, b in self._cache[info.id] if isinstance(b, Block)]

    def json_messages(self, topic: str) -> list[tuple[int, Any]]:
        """(trial time, dict) of a document topic, sorted by time: the JSON object of a
        format-1 log, or the same dict rebuilt from a format-2 CDR message (its strings per
        :data:`~graspctl.recording.schemas.DOC_TOPICS`; an event's ``stamp_ns`` from its
        header stamp, an empty ``finger`` as None)."""
        info = self._by_topic.get(topic)
        if info is None:
            return []
        self._load_channels([info.id])
        keys = None
        if info.message_encoding == "cdr":
            doc = S.DOC_TOPICS.get(topic)
            if doc is None or doc[0] != info.schema_name:
                return []
            keys = doc[1]
        out: list[tuple[int, Any]] = []
        for times, payloads in self._cache[info.id]:
            if isinstance(payloads, Block):
                continue
            for t, p in zip(times.tolist(), payloads, strict=True):
                try:
                    out.append((t, json.loads(p) if keys is None else _doc(topic, keys, p)))
                except (ValueError, RecursionError):
                    self.warnings.append(f"{self.path}: {topic}: undecodable message at {t}")
        out.sort(key=lambda x: x[0])
        return out

    # ------------------------------------------------------------------------ typed reads ---

    def biotac_fingers(self) -> list[str]:
        from graspctl.frames import FINGERS

        fs = [
            t[len(S.TOPIC_BIOTAC_PREFIX) :]
            for t in self._by_topic
            if t.startswith(S.TOPIC_BIOTAC_PREFIX)
        ]
        return sorted(fs, key=lambda f: (FINGERS.index(f) if f in FINGERS else 99, f))

    @_one_line
    def biotac(self, finger: str) -> BioTacSeries:
        return biotac_series(self.blocks(S.biotac_topic(finger)), finger, str(self.path))

    @_one_line
    def fsr(self) -> FsrSeries:
        return fsr_series(self.blocks(S.TOPIC_FSR))

    @_one_line
    def joints(self) -> JointSeries:
        return joint_series(self.blocks(S.TOPIC_JOINTS))

    @_one_line
    def hand_commands(self) -> JointSeries:
        return joint_series(self.blocks(S.TOPIC_HAND_COMMAND))

    @_one_line
    def arm(self) -> ArmSeries:
        return arm_series(self.blocks(S.TOPIC_ARM_STATE))

    @_one_line
    def arm_commands(self) -> dict[str, np.ndarray]:
        return arm_command_columns(self.blocks(S.TOPIC_ARM_COMMAND))

    @_one_line
    def truth(self) -> TruthSeries | None:
        """The simulator's ground truth, or None for a log without truth channels."""
        return truth_series(
            self.blocks(S.TOPIC_TRUTH_CONTACTS),
            self.blocks(S.TOPIC_TRUTH_OBJECT),
            self.blocks(S.TOPIC_TRUTH_POSE),
        )

    @_one_line
    def events(self) -> list[LoggedEvent]:
        out = []
        for t, d in self.json_messages(S.TOPIC_EVENTS):
            if not isinstance(d, dict) or not isinstance(d.get("detail") or {}, dict):
                self.warnings.append(f"{self.path}: {S.TOPIC_EVENTS}: not an event at {t}")
                continue
            finger = d.get("finger")
            out.append(
                LoggedEvent(
                    int(d.get("stamp_ns", t)),
                    str(d.get("kind")),
                    None if finger is None else str(finger),
                    d.get("detail") or {},
                )
            )
        return out

    @_one_line
    def controller_states(self) -> list[tuple[int, dict[str, Any]]]:
        """(log time, state) per control tick, sorted by time; the state in
        ``ControllerState.to_dict()`` form without the baseline (see :meth:`baseline`): None
        where the controller had none, enums as their values. Reads the CDR channel
        (graspctl_msgs/msg/ControllerState) or the JSON one of older/synthetic logs."""
        info = self._by_topic.get(S.TOPIC_CONTROLLER_STATE)
        if info is None:
            return []
        if info.message_encoding != "cdr" or info.schema_name == S.CONTROLLER_STATE_JSON:
            return self.json_messages(S.TOPIC_CONTROLLER_STATE)
        out: list[tuple[int, dict[str, Any]]] = []
        for times, b in self.blocks(S.TOPIC_CONTROLLER_STATE):
            out.extend(zip(times.tolist(), controller_dicts(b), strict=True))
        out.sort(key=lambda x: x[0])
        # The joint targets are the last /hand/command at or before each tick.
        cmd = self.hand_commands()
        t = np.array([st["stamp_ns"] for _t, st in out], dtype=np.int64)
        k = np.searchsorted(cmd.stamp_ns, t, side="right") - 1
        rows = cmd.position.tolist()
        for (_t, st), i in zip(out, k.tolist(), strict=True):
            if i < 0:
                st["targets_rad"] = {}
            else:
                st["targets_rad"] = {
                    j: v for j, v in zip(cmd.names, rows[i], strict=True) if v == v
                }  # NaN: a joint that command did not name
        return out

    @_one_line
    def baseline(self) -> dict[str, Any] | None:
        """The last recorded tare baseline (HandBaseline.to_dict() form), or None."""
        msgs = self.json_messages(S.TOPIC_BASELINE)
        if msgs:
            return dict(msgs[-1][1]["baseline"])
        for _t, st in self.controller_states():  # a log whose states carry it inline
            if isinstance(st, dict) and st.get("baseline"):
                return dict(st["baseline"])
        return None

    # ------------------------------------------------------------------------ raw access ---

    def raw_messages(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time, payload) of every message of the usable chunks (for tests)."""
        wanted = {c.id for c in self.channels.values() if topics is None or c.topic in topics}
        for c, data in self._good_chunks(wanted):
            try:
                offs = self._c.message_offsets(c, data, wanted)
            except CorruptRecord as e:
                self._c.bad(c, str(e))
                continue
            for ch, (times, offsets, sizes) in offs.items():
                if ch not in self.channels:
                    continue
                topic = self.channels[ch].topic
                off = self.start_unix_ns
                for t, o, n in zip(times.tolist(), offsets.tolist(), sizes.tolist(), strict=True):
                    yield topic, t - off, data[o + RECORD_HEADER : o + n]


def _doc(topic: str, keys: tuple[str, ...], payload: bytes) -> Any:
    """The dict form of one document message (ValueError if it does not decode)."""
    stamp, _frame, strings = decode_doc(payload, len(keys))
    d: dict[str, Any] = {}
    for key, raw in zip(keys, strings, strict=True):
        if key == "":  # the whole object (it holds the fields beside it too)
            whole = json.loads(raw)
            if not isinstance(whole, dict):
                raise ValueError("not a JSON object")
            d = whole
        elif key in S.JSON_KEYS:
            d[key] = json.loads(raw)
        else:
            d[key] = raw.decode()
    if topic == S.TOPIC_EVENTS:
        d = {"stamp_ns": stamp, **d, "finger": d.get("finger") or None}
    return d


def open_log(path: Path | str) -> GraspctlLog:
    """Open a graspctl log (truncated or damaged logs too: see ``warnings`` and
    ``bad_chunks``); RecordingError otherwise."""
    return GraspctlLog(Path(path))

"""Reading graspctl logs: metadata, attachments, events, and bulk numpy series per channel.

Fast path (DESIGN.md section 5: a generic topic-filtered reader took 49-92 s per field for an
hour of rig data, an index-based bulk path ~5 s per topic): each chunk is decompressed once
for all requested channels; the chunk's Message Index records give each channel's record
offsets; records of one size are decoded together with the numpy dtype of their CDR layout
(:mod:`graspctl.recording.cdr`), zero-copy when they are contiguous (as the graspctl writer
lays them out), by a gather otherwise (any MCAP writer).

Truncated logs (a crash mid-write: no summary, no footer) are scanned record by record from
the start; every complete chunk is kept and :attr:`GraspctlLog.warnings` says where the log
ends. :func:`recover` rewrites such a log into a valid, indexed MCAP file.

Errors: a file that is missing, not MCAP, or MCAP but not a graspctl log raises
:class:`~graspctl.errors.RecordingError` with one line naming the file.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import zstandard

from graspctl.errors import RecordingError
from graspctl.frames import BioTacFrame
from graspctl.recording import schemas as S
from graspctl.recording.cdr import RECORD_HEADER, read_shape, record_dtype

MAGIC = b"\x89MCAP0\r\n"
_REC = struct.Struct("<BQ")
_FOOTER_LEN = 1 + 8 + 20
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
_OP_CHUNK, _OP_MSG_INDEX, _OP_CHUNK_INDEX, _OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
_OP_ATT_INDEX, _OP_STATS, _OP_METADATA, _OP_META_INDEX, _OP_DATA_END = 0x0A, 0x0B, 0x0C, 0x0D, 0x0F


# ------------------------------------------------------------------------ record parsing ---


class _Buf:
    """Little-endian cursor over one record's bytes."""

    __slots__ = ("b", "i")

    def __init__(self, b: bytes | memoryview, i: int = 0) -> None:
        self.b = b
        self.i = i

    def u16(self) -> int:
        v = int.from_bytes(self.b[self.i : self.i + 2], "little")
        self.i += 2
        return v

    def u32(self) -> int:
        v = int.from_bytes(self.b[self.i : self.i + 4], "little")
        self.i += 4
        return v

    def u64(self) -> int:
        v = int.from_bytes(self.b[self.i : self.i + 8], "little")
        self.i += 8
        return v

    def raw(self, n: int) -> bytes:
        v = bytes(self.b[self.i : self.i + n])
        self.i += n
        return v

    def text(self) -> str:
        return self.raw(self.u32()).decode("utf-8", "replace")

    def map_str(self) -> dict[str, str]:
        end = self.i + 4 + int.from_bytes(self.b[self.i : self.i + 4], "little")
        self.i += 4
        out = {}
        while self.i < end:
            k = self.text()
            out[k] = self.text()
        return out


@dataclass(frozen=True)
class ChannelInfo:
    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes = field(repr=False)


@dataclass
class _ChunkRef:
    offset: int  # of the Chunk record
    length: int  # whole record, header included
    start_ns: int
    end_ns: int
    compression: str
    uncompressed_size: int
    index_offsets: dict[int, int] | None  # channel -> Message Index record offset
    index_length: int = 0


@dataclass(frozen=True)
class LoggedEvent:
    """One /controller/events message (ControlEvent as recorded)."""

    stamp_ns: int
    kind: str
    finger: str | None
    detail: Mapping[str, Any]


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    data: bytes = field(repr=False)


# -------------------------------------------------------------------------- typed series ---


@dataclass(frozen=True, eq=False)
class BioTacSeries:
    """One finger's BioTac frames, sorted by stamp. PAC samples are flattened: frame ``i``'s are
    ``pac[pac_offsets[i]:pac_offsets[i+1]]``, stamped ``pac_stamp_ns`` (the frame's rule)."""

    finger: str
    stamp_ns: np.ndarray  # (N,) int64
    pdc: np.ndarray  # (N,) int32
    tdc: np.ndarray
    tac: np.ndarray
    electrodes: np.ndarray  # (N, E) int32
    pac_start_ns: np.ndarray  # (N,) int64
    pac_rate_hz: np.ndarray  # (N,) float64
    pac: np.ndarray  # (M,) int32
    pac_offsets: np.ndarray  # (N+1,) int64

    def __len__(self) -> int:
        return int(self.stamp_ns.shape[0])

    @property
    def pac_stamp_ns(self) -> np.ndarray:
        counts = np.diff(self.pac_offsets)
        i = np.arange(self.pac.shape[0], dtype=np.float64) - np.repeat(
            self.pac_offsets[:-1], counts
        ).astype(np.float64)
        rate = np.repeat(self.pac_rate_hz, counts)
        return np.repeat(self.pac_start_ns, counts) + np.round(i * 1e9 / rate).astype(np.int64)

    def frames(self, lo: int = 0, hi: int | None = None) -> Iterator[BioTacFrame]:
        """The frames back as :class:`~graspctl.frames.BioTacFrame` (for replay)."""
        hi = len(self) if hi is None else hi
        for i in range(lo, hi):
            yield BioTacFrame(
                finger=self.finger,
                stamp_ns=int(self.stamp_ns[i]),
                pdc=int(self.pdc[i]),
                tdc=int(self.tdc[i]),
                tac=int(self.tac[i]),
                electrodes=self.electrodes[i],
                pac=self.pac[self.pac_offsets[i] : self.pac_offsets[i + 1]],
                pac_start_ns=int(self.pac_start_ns[i]),
                pac_rate_hz=float(self.pac_rate_hz[i]),
            )


@dataclass(frozen=True, eq=False)
class FsrSeries:
    stamp_ns: np.ndarray
    fingers: tuple[str, ...]
    counts: np.ndarray  # (N, F) float64 (NaN where a pad is missing from a message)
    force_n: np.ndarray  # (N, F), NaN where uncalibrated


@dataclass(frozen=True, eq=False)
class JointSeries:
    stamp_ns: np.ndarray
    names: tuple[str, ...]
    position: np.ndarray  # (N, J), NaN where a joint is missing from a message
    effort: np.ndarray  # (N, J), NaN where absent


@dataclass(frozen=True, eq=False)
class ArmSeries:
    stamp_ns: np.ndarray
    height_m: np.ndarray
    velocity_mps: np.ndarray


@dataclass(frozen=True, eq=False)
class TruthSeries:
    stamp_ns: np.ndarray
    fingers: tuple[str, ...]
    normal_force_n: np.ndarray  # (N, F)
    tangential_force_n: np.ndarray
    slip_speed_mps: np.ndarray
    pads: tuple[str, ...]
    fsr_force_n: np.ndarray  # (N, P)
    object_stamp_ns: np.ndarray
    object_pos_m: np.ndarray  # (K, 3)
    object_quat: np.ndarray  # (K, 4) w, x, y, z as in SimTruth
    object_height_m: np.ndarray  # (K,)
    object_in_contact: np.ndarray  # (K,) bool
    object_held: np.ndarray  # (K,) bool


@dataclass(frozen=True, eq=False)
class Block:
    """Decoded records of one channel and one shape: ``records`` has the record dtype."""

    shape: tuple[Any, ...]
    records: np.ndarray


# --------------------------------------------------------------------------------- the log ---


class GraspctlLog:
    """An open graspctl log. Use :func:`open_log`; close it (or use ``with``)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.warnings: list[str] = []
        self.truncated = False
        self.channels: dict[int, ChannelInfo] = {}
        self._by_topic: dict[str, ChannelInfo] = {}
        self._chunks: list[_ChunkRef] = []
        self._metadata: dict[str, dict[str, str]] = {}
        self._attachments: list[Attachment] = []
        self._counts: dict[int, int] | None = None
        self._cache: dict[int, list[tuple[np.ndarray, Block | list[bytes]]]] = {}
        self._dz = zstandard.ZstdDecompressor()
        try:
            self._f = open(self.path, "rb")  # noqa: SIM115 - closed by close()
            self._size = self.path.stat().st_size
        except OSError as e:
            raise RecordingError(f"{self.path}: cannot read the log: {e.strerror or e}") from None
        try:
            self._load()
        except RecordingError:
            self._f.close()
            raise
        except (ValueError, struct.error, IndexError, UnicodeDecodeError) as e:
            self._f.close()
            raise RecordingError(f"{self.path}: corrupt MCAP file ({e})") from None

    # ------------------------------------------------------------------------ structure ---

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> GraspctlLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _read(self, offset: int, n: int) -> bytes:
        self._f.seek(offset)
        return self._f.read(n)

    def _load(self) -> None:
        head = self._read(0, 8)
        if head != MAGIC:
            raise RecordingError(f"{self.path}: not an MCAP file (bad magic bytes)")
        if not self._load_summary():
            self._scan()
        meta = self._metadata.get(S.METADATA_NAME)
        if meta is None or "graspctl_format" not in meta:
            if self.truncated and self._size < 64 * 1024 and not self._chunks:
                raise RecordingError(
                    f"{self.path}: truncated MCAP file ({self._size} bytes) that ends before "
                    "any graspctl metadata or data"
                )
            raise RecordingError(
                f"{self.path}: an MCAP file but not a graspctl log (no '{S.METADATA_NAME}' "
                "metadata record)"
            )
        if int(meta["graspctl_format"]) > S.FORMAT_VERSION:
            raise RecordingError(
                f"{self.path}: graspctl log format {meta['graspctl_format']} is newer than this "
                f"graspctl reads ({S.FORMAT_VERSION})"
            )
        self._chunks.sort(key=lambda c: (c.start_ns, c.offset))

    def _load_summary(self) -> bool:
        """Read the summary section through the footer; False if there is no usable one."""
        if self._size < 8 + _FOOTER_LEN + 8 or self._read(self._size - 8, 8) != MAGIC:
            return False
        foot = self._read(self._size - 8 - _FOOTER_LEN, _FOOTER_LEN)
        op, ln = _REC.unpack_from(foot)
        if op != _OP_FOOTER or ln != 20:
            return False
        summary_start, summary_offset_start, _crc = struct.unpack_from("<QQI", foot, 9)
        if summary_start == 0:
            return False
        end = summary_offset_start or (self._size - 8 - _FOOTER_LEN)
        data = self._read(summary_start, end - summary_start)
        schemas: dict[int, tuple[str, str, bytes]] = {}
        chans: list[tuple[int, str, str, int]] = []
        meta_idx: list[tuple[int, int, str]] = []
        att_idx: list[tuple[int, int]] = []
        pos = 0
        while pos + 9 <= len(data):
            op, ln = _REC.unpack_from(data, pos)
            b = _Buf(data, pos + 9)
            if op == _OP_SCHEMA:
                sid = b.u16()
                schemas[sid] = (b.text(), b.text(), b.raw(b.u32()))
            elif op == _OP_CHANNEL:
                cid, sid = b.u16(), b.u16()
                chans.append((cid, b.text(), b.text(), sid))
            elif op == _OP_CHUNK_INDEX:
                t0, t1, off, clen = b.u64(), b.u64(), b.u64(), b.u64()
                n = b.u32()
                idx = {}
                for _ in range(n // 10):
                    ch = b.u16()
                    idx[ch] = b.u64()
                ilen = b.u64()
                comp = b.text()
                b.u64()
                usize = b.u64()
                self._chunks.append(_ChunkRef(off, clen, t0, t1, comp, usize, idx, ilen))
            elif op == _OP_STATS:
                b.u64()
                b.u16()
                b.u32()
                b.u32()
                b.u32()
                b.u32()
                b.u64()
                b.u64()
                n = b.u32()
                self._counts = {}
                for _ in range(n // 10):
                    ch = b.u16()
                    self._counts[ch] = b.u64()
            elif op == _OP_META_INDEX:
                meta_idx.append((b.u64(), b.u64(), b.text()))
            elif op == _OP_ATT_INDEX:
                att_idx.append((b.u64(), b.u64()))
            pos += 9 + ln
        if not chans:
            return False
        for cid, topic, enc, sid in chans:
            name, senc, sdata = schemas.get(sid, ("", "", b""))
            self._add_channel(ChannelInfo(cid, topic, enc, name, senc, sdata))
        for off, ln, _name in meta_idx:
            self._parse_metadata(self._read(off, ln))
        for off, ln in att_idx:
            self._parse_attachment(self._read(off, ln))
        return True

    def _add_channel(self, c: ChannelInfo) -> None:
        self.channels[c.id] = c
        self._by_topic[c.topic] = c

    def _parse_metadata(self, rec: bytes) -> None:
        b = _Buf(rec, 9)
        name = b.text()
        self._metadata[name] = b.map_str()

    def _parse_attachment(self, rec: bytes) -> None:
        b = _Buf(rec, 9)
        b.u64()
        b.u64()
        name = b.text()
        media = b.text()
        data = b.raw(b.u64())
        self._attachments.append(Attachment(name, media, data))

    def _scan(self) -> None:
        """Sequential scan of a log without a usable summary (a crash mid-write)."""
        self.truncated = True
        schemas: dict[int, tuple[str, str, bytes]] = {}
        pos = 8
        last_chunk: _ChunkRef | None = None
        stop_reason = "end of file"
        size = self._size
        ended = False
        while True:
            if pos + 9 > size:
                if pos < size:
                    stop_reason = f"a partial record header at byte {pos}"
                break
            op, ln = _REC.unpack(self._read(pos, 9))
            if pos + 9 + ln > size:
                stop_reason = f"a partial record (opcode 0x{op:02x}) at byte {pos}"
                break
            if op == _OP_CHUNK:
                h = self._read(pos + 9, 8 * 3 + 4 + 4 + 16)
                t0, t1, usize = struct.unpack_from("<QQQ", h)
                clen = struct.unpack_from("<I", h, 28)[0]
                comp = self._read(pos + 9 + 32, clen).decode()
                last_chunk = _ChunkRef(pos, 9 + ln, t0, t1, comp, usize, {}, 0)
                self._chunks.append(last_chunk)
            elif op == _OP_MSG_INDEX:
                if last_chunk is not None and last_chunk.index_offsets is not None:
                    ch = struct.unpack("<H", self._read(pos + 9, 2))[0]
                    last_chunk.index_offsets[ch] = pos
                    last_chunk.index_length += 9 + ln
            elif op in (_OP_SCHEMA, _OP_CHANNEL, _OP_METADATA, _OP_ATTACHMENT):
                rec = self._read(pos, 9 + ln)
                if op == _OP_SCHEMA:
                    b = _Buf(rec, 9)
                    sid = b.u16()
                    schemas[sid] = (b.text(), b.text(), b.raw(b.u32()))
                elif op == _OP_CHANNEL:
                    b = _Buf(rec, 9)
                    cid, sid = b.u16(), b.u16()
                    topic, enc = b.text(), b.text()
                    name, senc, sdata = schemas.get(sid, ("", "", b""))
                    self._add_channel(ChannelInfo(cid, topic, enc, name, senc, sdata))
                elif op == _OP_METADATA:
                    self._parse_metadata(rec)
                else:
                    self._parse_attachment(rec)
            elif op == _OP_DATA_END:
                ended = True
                stop_reason = "the data end record (summary unreadable)"
                break
            elif op == _OP_MESSAGE:
                raise RecordingError(
                    f"{self.path}: unchunked MCAP messages are not supported for graspctl logs"
                )
            pos += 9 + ln
        self.scan_end = pos
        # A chunk whose Message Index records were cut off is read by walking its records.
        if last_chunk is not None and not ended and last_chunk.index_offsets is not None:
            last_chunk.index_offsets = None
        if ended and not self._chunks:
            self.truncated = False
        end_s = max((c.end_ns for c in self._chunks), default=0) * 1e-9
        self.warnings.append(
            f"{self.path}: log is truncated (no footer: did the trial crash?); read "
            f"{len(self._chunks)} complete chunk(s), up to t = {end_s:.3f} s (stamps), stopped at "
            f"{stop_reason}; {size - pos} of {size} bytes ignored"
        )

    # ------------------------------------------------------------------------- metadata ---

    @property
    def metadata(self) -> dict[str, Any]:
        """The trial's metadata as given to the recorder (values JSON-decoded)."""
        raw = self._metadata.get(S.METADATA_NAME, {})
        out: dict[str, Any] = {}
        for k, v in raw.items():
            if k in ("graspctl_format", "format", "recorder", "created_unix_ns"):
                continue
            try:
                out[k] = json.loads(v)
            except ValueError:
                out[k] = v
        return out

    @property
    def format_info(self) -> dict[str, str]:
        return dict(self._metadata.get(S.METADATA_NAME, {}))

    @property
    def outcome(self) -> dict[str, Any] | None:
        """{'outcome': ..., 'summary': {...}} written by close(); None if the log lacks it."""
        m = self._metadata.get(S.OUTCOME_METADATA_NAME)
        if m is not None:
            try:
                return dict(json.loads(m["summary"]))
            except (KeyError, ValueError):
                return {"outcome": m.get("outcome"), "summary": {}}
        msgs = self.json_messages(S.TOPIC_OUTCOME)
        return dict(msgs[-1][1]) if msgs else None

    @property
    def attachments(self) -> list[Attachment]:
        return list(self._attachments)

    def topics(self) -> dict[str, str]:
        """topic -> schema name."""
        return {c.topic: c.schema_name for c in self.channels.values()}

    def message_counts(self) -> dict[str, int]:
        """Messages per topic (from the statistics, or by counting a truncated log)."""
        if self._counts is None:
            self._counts = {}
            for c in self._chunks:
                for ch, (t, _o) in self._chunk_offsets(c, None, set(self.channels)).items():
                    self._counts[ch] = self._counts.get(ch, 0) + len(t)
        return {self.channels[ch].topic: n for ch, n in self._counts.items() if ch in self.channels}

    @property
    def time_range_ns(self) -> tuple[int, int]:
        if not self._chunks:
            return (0, 0)
        return (min(c.start_ns for c in self._chunks), max(c.end_ns for c in self._chunks))

    # ----------------------------------------------------------------------- bulk reading ---

    def _chunk_data(self, c: _ChunkRef) -> bytes:
        rec = self._read(c.offset, c.length)
        b = _Buf(rec, 9 + 24)
        b.u32()  # crc
        b.text()
        n = b.u64()
        data = rec[b.i : b.i + n]
        if c.compression == "zstd":
            return self._dz.decompress(data, max_output_size=c.uncompressed_size)
        if c.compression == "":
            return data
        if c.compression == "lz4":
            try:
                import lz4.frame  # type: ignore[import-not-found]
            except ImportError:
                raise RecordingError(f"{self.path}: lz4 chunks need the lz4 package") from None
            return bytes(lz4.frame.decompress(data))
        raise RecordingError(f"{self.path}: unknown chunk compression {c.compression!r}")

    def _chunk_offsets(
        self, c: _ChunkRef, data: bytes | None, wanted: set[int]
    ) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """channel -> (log_times, record offsets in the uncompressed chunk), for ``wanted``."""
        out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        if c.index_offsets is not None:
            if not c.index_offsets:
                return out
            lo = min(c.index_offsets.values())
            blob = self._read(lo, c.index_length)
            for ch, off in c.index_offsets.items():
                if ch not in wanted:
                    continue
                p = off - lo
                n = struct.unpack_from("<I", blob, p + 11)[0]
                e = np.frombuffer(blob, dtype="<u8", count=n // 8, offset=p + 15).reshape(-1, 2)
                out[ch] = (e[:, 0].astype(np.int64), e[:, 1].astype(np.int64))
            return out
        # No message index: walk the chunk's records.
        if data is None:
            data = self._chunk_data(c)
        acc: dict[int, tuple[list[int], list[int]]] = {}
        pos = 0
        while pos + 9 <= len(data):
            op, ln = _REC.unpack_from(data, pos)
            if op == _OP_MESSAGE:
                ch, _seq, t = struct.unpack_from("<HIQ", data, pos + 9)
                if ch in wanted:
                    ts, os_ = acc.setdefault(ch, ([], []))
                    ts.append(t)
                    os_.append(pos)
            pos += 9 + ln
        return {ch: (np.array(t, np.int64), np.array(o, np.int64)) for ch, (t, o) in acc.items()}

    def _load_channels(self, channel_ids: Iterable[int]) -> None:
        """Decode every chunk once for all of ``channel_ids`` not yet cached."""
        wanted = {ch for ch in channel_ids if ch not in self._cache}
        if not wanted:
            return
        for ch in wanted:
            self._cache[ch] = []
        for c in self._chunks:
            offs = self._chunk_offsets(c, None, wanted)
            if not offs:
                continue
            data = self._chunk_data(c)
            for ch, (times, offsets) in offs.items():
                info = self.channels[ch]
                if info.message_encoding == "cdr":
                    self._cache[ch].extend(self._decode_cdr(info, data, times, offsets))
                else:
                    lens = [int.from_bytes(data[o + 1 : o + 9], "little") for o in offsets]
                    payloads = [
                        data[o + RECORD_HEADER : o + 9 + n]
                        for o, n in zip(offsets.tolist(), lens, strict=True)
                    ]
                    self._cache[ch].append((times, payloads))

    def _decode_cdr(
        self, info: ChannelInfo, data: bytes, times: np.ndarray, offsets: np.ndarray
    ) -> list[tuple[np.ndarray, Block]]:
        if info.schema_name not in S.DEFINITIONS:
            raise RecordingError(
                f"{self.path}: topic {info.topic} has schema {info.schema_name!r}, unknown to "
                "this graspctl"
            )
        slots = S.slots(info.schema_name)
        buf = np.frombuffer(data, dtype=np.uint8)
        # record length field (u64 at +1) of each message, gathered at once
        lidx = offsets[:, None] + np.arange(1, 9)
        sizes = buf[lidx].copy().view("<u8").reshape(-1).astype(np.int64) + 9
        out: list[tuple[np.ndarray, Block]] = []
        order = np.argsort(sizes, kind="stable")
        sz_sorted = sizes[order]
        cuts = np.flatnonzero(np.diff(sz_sorted)) + 1
        for grp in np.split(order, cuts):
            size = int(sizes[grp[0]])
            o = offsets[grp]
            t = times[grp]
            n = o.shape[0]
            o0 = int(o[0])
            if n == 1 or bool(np.all(np.diff(o) == size)):
                raw2d = buf[o0 : o0 + n * size].reshape(n, size)  # contiguous: a view
            else:
                raw2d = buf[o[:, None] + np.arange(size)]  # gather
            remaining = np.arange(n)
            while remaining.size:
                # Shape from the first remaining record; the records that agree with it on
                # every length prefix and every string (names) form one block.
                k0 = int(remaining[0])
                shape = read_shape(slots, raw2d[k0, RECORD_HEADER:].tobytes())
                dt = record_dtype(slots, shape)
                if dt.itemsize != size:
                    raise RecordingError(f"{self.path}: {info.topic}: record size mismatch")
                rows = raw2d if remaining.size == n else raw2d[remaining]
                recs = np.ascontiguousarray(rows).view(dt).reshape(-1)
                match = self._uniform(recs, dt)
                if bool(match.all()):
                    out.append((t[remaining], Block(shape, recs.copy())))
                    break
                out.append((t[remaining[match]], Block(shape, recs[match])))
                remaining = remaining[~match]
        return out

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

    def blocks(self, topic: str) -> list[tuple[np.ndarray, Block]]:
        """Raw decoded blocks of a CDR topic: (log times, Block) in file order."""
        info = self._by_topic.get(topic)
        if info is None:
            return []
        self._load_channels([info.id])
        return [(t, b) for t, b in self._cache[info.id] if isinstance(b, Block)]

    def json_messages(self, topic: str) -> list[tuple[int, Any]]:
        """(log time, decoded JSON) of a JSON topic, sorted by time."""
        info = self._by_topic.get(topic)
        if info is None:
            return []
        self._load_channels([info.id])
        out: list[tuple[int, Any]] = []
        for times, payloads in self._cache[info.id]:
            if isinstance(payloads, Block):
                continue
            for t, p in zip(times.tolist(), payloads, strict=True):
                try:
                    out.append((t, json.loads(p)))
                except ValueError:
                    self.warnings.append(f"{self.path}: {topic}: undecodable JSON message at {t}")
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

    def biotac(self, finger: str) -> BioTacSeries:
        bl = self.blocks(S.biotac_topic(finger))
        n_el = {b.shape[8] for _t, b in bl}
        if len(n_el) > 1:
            raise RecordingError(
                f"{self.path}: BioTac {finger}: frames with different electrode counts {n_el}"
            )
        ne = n_el.pop() if n_el else 24

        def col(name: str, dtype: Any) -> np.ndarray:
            parts = [b.records[name].astype(dtype) for _t, b in bl]
            return np.concatenate(parts) if parts else np.zeros(0, dtype)

        stamp = _stamp(bl, "header.stamp")
        pac_start = _stamp(bl, "pac_start")
        el_parts = [
            b.records["electrodes"].astype(np.int32)
            if ne
            else np.zeros((len(b.records), 0), np.int32)
            for _t, b in bl
        ]
        electrodes = np.concatenate(el_parts) if el_parts else np.zeros((0, ne), np.int32)
        counts_parts = [np.full(len(b.records), b.shape[12], np.int64) for _t, b in bl]
        pac_counts = np.concatenate(counts_parts) if counts_parts else np.zeros(0, np.int64)
        pac_parts = [
            b.records["pac"].astype(np.int32).reshape(-1) for _t, b in bl if b.shape[12] > 0
        ]
        pac_by_block = np.concatenate(pac_parts) if pac_parts else np.zeros(0, np.int32)
        order = np.argsort(stamp, kind="stable")
        pdc, tdc, tac = col("pdc", np.int32), col("tdc", np.int32), col("tac", np.int32)
        rate = col("pac_rate_hz", np.float64)
        if np.any(order != np.arange(order.shape[0])):
            # reorder frames and their PAC runs together
            starts = np.concatenate(([0], np.cumsum(pac_counts)[:-1]))
            runs = [pac_by_block[starts[i] : starts[i] + pac_counts[i]] for i in order]
            pac_by_block = np.concatenate(runs) if runs else pac_by_block
            stamp, pac_start, pdc, tdc, tac = (a[order] for a in (stamp, pac_start, pdc, tdc, tac))
            rate, electrodes, pac_counts = rate[order], electrodes[order], pac_counts[order]
        offsets = np.concatenate(([0], np.cumsum(pac_counts))).astype(np.int64)
        return BioTacSeries(
            finger, stamp, pdc, tdc, tac, electrodes, pac_start, rate, pac_by_block, offsets
        )

    def fsr(self) -> FsrSeries:
        bl = self.blocks(S.TOPIC_FSR)
        names = _names(bl, "finger", 3)
        n = sum(len(b.records) for _t, b in bl)
        counts = np.full((n, len(names)), np.nan)
        force = np.full((n, len(names)), np.nan)
        stamp = _stamp(bl, "header.stamp")
        i = 0
        for _t, b in bl:
            m = len(b.records)
            cols = [names.index(x) for x in _block_names(b, "finger", 3)]
            if cols:
                counts[i : i + m][:, cols] = b.records["counts"]
                if b.shape[5]:
                    force[i : i + m][:, cols] = b.records["force_n"]
            i += m
        order = np.argsort(stamp, kind="stable")
        return FsrSeries(stamp[order], tuple(names), counts[order], force[order])

    def _joint_like(self, topic: str) -> JointSeries:
        bl = self.blocks(topic)
        names = _names(bl, "name", 3)
        n = sum(len(b.records) for _t, b in bl)
        pos = np.full((n, len(names)), np.nan)
        eff = np.full((n, len(names)), np.nan)
        stamp = _stamp(bl, "header.stamp")
        i = 0
        for _t, b in bl:
            m = len(b.records)
            cols = [names.index(x) for x in _block_names(b, "name", 3)]
            if cols:
                if b.shape[4]:
                    pos[i : i + m][:, cols] = b.records["position"]
                if b.shape[6]:
                    eff[i : i + m][:, cols] = b.records["effort"]
            i += m
        order = np.argsort(stamp, kind="stable")
        return JointSeries(stamp[order], tuple(names), pos[order], eff[order])

    def joints(self) -> JointSeries:
        return self._joint_like(S.TOPIC_JOINTS)

    def hand_commands(self) -> JointSeries:
        return self._joint_like(S.TOPIC_HAND_COMMAND)

    def arm(self) -> ArmSeries:
        bl = self.blocks(S.TOPIC_ARM_STATE)
        stamp = _stamp(bl, "header.stamp")
        h = _col(bl, "height_m", np.float64)
        v = _col(bl, "velocity_mps", np.float64)
        o = np.argsort(stamp, kind="stable")
        return ArmSeries(stamp[o], h[o], v[o])

    def arm_commands(self) -> dict[str, np.ndarray]:
        bl = self.blocks(S.TOPIC_ARM_COMMAND)
        stamp = _stamp(bl, "header.stamp")
        mode: Any = np.concatenate([b.records["mode"].astype("U8") for _t, b in bl]) if bl else []
        o = np.argsort(stamp, kind="stable")
        return {
            "stamp_ns": stamp[o],
            "mode": np.asarray(mode)[o],
            "target_height_m": _col(bl, "target_height_m", np.float64)[o],
            "speed_mps": _col(bl, "speed_mps", np.float64)[o],
        }

    def truth(self) -> TruthSeries | None:
        """The simulator's ground truth, or None for a log without truth channels."""
        bc = self.blocks(S.TOPIC_TRUTH_CONTACTS)
        bo = self.blocks(S.TOPIC_TRUTH_OBJECT)
        bp = self.blocks(S.TOPIC_TRUTH_POSE)
        if not bc and not bo:
            return None
        fingers = _names(bc, "finger", 3)
        pads = _names(bc, "fsr_finger", 7)
        n = sum(len(b.records) for _t, b in bc)
        arrs = {k: np.full((n, len(fingers)), np.nan) for k in ("nf", "tf", "sl")}
        fsr = np.full((n, len(pads)), np.nan)
        i = 0
        for _t, b in bc:
            m = len(b.records)
            cols = [fingers.index(x) for x in _block_names(b, "finger", 3)]
            if cols:
                arrs["nf"][i : i + m][:, cols] = b.records["normal_force_n"]
                arrs["tf"][i : i + m][:, cols] = b.records["tangential_force_n"]
                arrs["sl"][i : i + m][:, cols] = b.records["slip_speed_mps"]
            pc = [pads.index(x) for x in _block_names(b, "fsr_finger", 7)]
            if pc:
                fsr[i : i + m][:, pc] = b.records["fsr_force_n"]
            i += m
        sc = _stamp(bc, "header.stamp")
        oc = np.argsort(sc, kind="stable")
        so = _stamp(bo, "header.stamp")
        oo = np.argsort(so, kind="stable")
        sp = _stamp(bp, "header.stamp")
        op = np.argsort(sp, kind="stable")
        pos = np.stack([_col(bp, f"pose.position.{a}", np.float64) for a in "xyz"], axis=1)
        quat = np.stack([_col(bp, f"pose.orientation.{a}", np.float64) for a in "wxyz"], axis=1)
        if sp.shape != so.shape or not np.array_equal(sp[op], so[oo]):
            # pose and object state come from one SimTruth each, so their stamps match;
            # if not (a foreign log), align the pose to the object stamps by nearest index
            j = np.clip(np.searchsorted(sp[op], so[oo]), 0, max(len(sp) - 1, 0))
            pos_o = pos[op][j] if len(sp) else np.full((len(so), 3), np.nan)
            quat_o = quat[op][j] if len(sp) else np.full((len(so), 4), np.nan)
        else:
            pos_o, quat_o = pos[op], quat[op]
        return TruthSeries(
            stamp_ns=sc[oc],
            fingers=tuple(fingers),
            normal_force_n=arrs["nf"][oc],
            tangential_force_n=arrs["tf"][oc],
            slip_speed_mps=arrs["sl"][oc],
            pads=tuple(pads),
            fsr_force_n=fsr[oc],
            object_stamp_ns=so[oo],
            object_pos_m=pos_o,
            object_quat=quat_o,
            object_height_m=_col(bo, "height_m", np.float64)[oo],
            object_in_contact=_col(bo, "in_contact", bool)[oo],
            object_held=_col(bo, "held", bool)[oo],
        )

    def events(self) -> list[LoggedEvent]:
        out = []
        for t, d in self.json_messages(S.TOPIC_EVENTS):
            out.append(
                LoggedEvent(
                    int(d.get("stamp_ns", t)),
                    str(d.get("kind")),
                    d.get("finger"),
                    d.get("detail") or {},
                )
            )
        return out

    def controller_states(self) -> list[tuple[int, dict[str, Any]]]:
        """(log time, state) per control tick, sorted by time; the state in
        ``ControllerState.to_dict()`` form without the baseline (see :meth:`baseline`): None
        where the controller had none, enums as their values. Reads the CDR channel
        (graspctl_msgs/msg/ControllerState) or the JSON one of older/synthetic logs."""
        info = self._by_topic.get(S.TOPIC_CONTROLLER_STATE)
        if info is None:
            return []
        if info.message_encoding != "cdr":
            return self.json_messages(S.TOPIC_CONTROLLER_STATE)
        out: list[tuple[int, dict[str, Any]]] = []
        for times, b in self.blocks(S.TOPIC_CONTROLLER_STATE):
            out.extend(zip(times.tolist(), _controller_dicts(b), strict=True))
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

    def baseline(self) -> dict[str, Any] | None:
        """The last recorded tare baseline (HandBaseline.to_dict() form), or None."""
        msgs = self.json_messages(S.TOPIC_BASELINE)
        if msgs:
            return dict(msgs[-1][1]["baseline"])
        for _t, st in self.controller_states():  # a log whose states carry it inline
            if st.get("baseline"):
                return dict(st["baseline"])
        return None

    # ------------------------------------------------------------------------ raw access ---

    def raw_messages(self, topics: Sequence[str] | None = None) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time, payload) of every message, chunk by chunk (for recover/tests)."""
        wanted = {c.id for c in self.channels.values() if topics is None or c.topic in topics}
        for c in self._chunks:
            data = self._chunk_data(c)
            offs = self._chunk_offsets(c, data, wanted)
            for ch, (times, offsets) in offs.items():
                topic = self.channels[ch].topic
                for t, o in zip(times.tolist(), offsets.tolist(), strict=True):
                    n = int.from_bytes(data[o + 1 : o + 9], "little")
                    yield topic, t, data[o + RECORD_HEADER : o + 9 + n]

    def chunk_records(self) -> Iterator[tuple[_ChunkRef, bytes]]:
        """Each complete chunk's uncompressed records, CRC-checked (for recover)."""
        for c in self._chunks:
            rec = self._read(c.offset, 9 + 36)
            crc = struct.unpack_from("<I", rec, 9 + 24)[0]
            data = self._chunk_data(c)
            if crc and zlib.crc32(data) != crc:
                self.warnings.append(
                    f"{self.path}: chunk at byte {c.offset} fails its CRC; skipped"
                )
                continue
            yield c, data


def _controller_dicts(b: Block) -> list[dict[str, Any]]:
    """One graspctl_msgs/msg/ControllerState block back to ControllerState.to_dict() form."""
    r = b.records
    n = len(r)
    if not n:
        return []
    r0 = r[0]
    fingers = _block_names(b, "finger", 9)
    status = _block_names(b, "status", 10)
    phase = r0["phase"].decode()
    outcome = r0["outcome"].decode() or None
    reason = r0["reason"].decode() or None
    stamp = (
        r["header.stamp.sec"].astype(np.int64) * 1_000_000_000
        + r["header.stamp.nanosec"].astype(np.int64)
    ).tolist()
    arm = r["arm_target_m"].tolist()
    p_start = r["phase_started_ns"].tolist()
    lift = r["lift_started_ns"].tolist()
    cols: list[tuple[str, list[list[Any]]]] = []
    if fingers:
        for name, kind in S.CONTROLLER_FINGER_FIELDS[1:]:
            a = r[name]
            if kind == "float":
                # NaN -> None, as to_dict()
                v = np.where(np.isnan(a), np.array(None, dtype=object), a).tolist()
            elif kind == "stamp":
                v = np.where(a < 0, np.array(None, dtype=object), a).tolist()
            elif kind == "bool":
                v = a.astype(bool).tolist()
            else:
                v = a.astype(np.int64).tolist()
            cols.append((name, v))
    out = []
    for i in range(n):
        fs = {
            f: {"status": status[k], **{name: v[i][k] for name, v in cols}}
            for k, f in enumerate(fingers)
        }
        out.append(
            {
                "stamp_ns": stamp[i],
                "phase": phase,
                "outcome": outcome,
                "fingers": fs,
                "arm_target_m": arm[i],
                "phase_started_ns": p_start[i],
                "targets_rad": {},  # filled from /hand/command by the caller
                "reason": reason,
                "lift_started_ns": None if lift[i] < 0 else lift[i],
            }
        )
    return out


def _stamp(bl: list[tuple[np.ndarray, Block]], prefix: str) -> np.ndarray:
    if not bl:
        return np.zeros(0, np.int64)
    sec = np.concatenate([b.records[f"{prefix}.sec"].astype(np.int64) for _t, b in bl])
    ns = np.concatenate([b.records[f"{prefix}.nanosec"].astype(np.int64) for _t, b in bl])
    return sec * 1_000_000_000 + ns


def _col(bl: list[tuple[np.ndarray, Block]], name: str, dtype: Any) -> np.ndarray:
    if not bl:
        return np.zeros(0, dtype)
    return np.concatenate([b.records[name].astype(dtype) for _t, b in bl])


def _block_names(b: Block, field_name: str, slot: int) -> list[str]:
    n = len(b.shape[slot])
    if not len(b.records):
        return []
    r0 = b.records[0]
    return [r0[f"{field_name}#{k}"].decode() for k in range(n)]


def _names(bl: list[tuple[np.ndarray, Block]], field_name: str, slot: int) -> list[str]:
    names: list[str] = []
    for _t, b in bl:
        for x in _block_names(b, field_name, slot):
            if x not in names:
                names.append(x)
    return names


def open_log(path: Path | str) -> GraspctlLog:
    """Open a graspctl log (truncated logs too: see ``warnings``); RecordingError otherwise."""
    return GraspctlLog(Path(path))

"""MCAP record layout: opcodes, fixed record headers, record encoders, the bounded parsing
cursor, and the walk over a chunk's records (https://mcap.dev/spec, version 0)."""

from __future__ import annotations

import mmap
import re
import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import IO

import numpy as np
import numpy.typing as npt

MAGIC = b"\x89MCAP0\r\n"


class Op(IntEnum):
    """MCAP record opcodes."""

    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    CHUNK_INDEX = 0x08
    ATTACHMENT = 0x09
    ATTACHMENT_INDEX = 0x0A
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F


PREFIX = struct.Struct("<BQ")
"""Every record starts with opcode u8 and the length u64 of what follows."""
MESSAGE_HEADER = struct.Struct("<BQHIQQ")
"""A Message record up to its payload: opcode, length, channel u16, sequence u32, log time u64,
publish time u64 (all little endian, unaligned)."""
MESSAGE_HEADER_SIZE = MESSAGE_HEADER.size  # 31
MESSAGE_HEADER_FIELDS: tuple[tuple[str, str, int], ...] = (
    ("_op", "u1", 0),
    ("_len", "<u8", 1),
    ("_channel", "<u2", 9),
    ("_seq", "<u4", 11),
    ("_log_time", "<u8", 15),
    ("_publish_time", "<u8", 23),
)
"""The same header as numpy structured-dtype fields (name, format, offset), so a batch of
Message records is one array (see :func:`graspctl.recording.cdr.record_dtype`)."""
FOOTER_BODY = struct.Struct("<QQI")  # summary start, summary offset start, summary CRC
FOOTER_SIZE = PREFIX.size + FOOTER_BODY.size
CHUNK_FIXED = struct.Struct("<QQQI")  # start, end, uncompressed size, uncompressed CRC
INDEX_ENTRY = np.dtype([("time", "<u8"), ("offset", "<u8")])

MAX_CHUNK_BYTES = 128 * 1024 * 1024
"""Largest uncompressed chunk read (graspctl writes ~1 s of data, well under 10 MiB; MCAP's
own writers default to 1 MiB). Bounds what one corrupt size field can make the reader take."""
MAX_COMPRESSION_RATIO = 1000
"""Largest uncompressed/compressed ratio a chunk may claim (graspctl's chunks compress ~3x):
bounds how much work a small crafted file can demand (a walk over 128 MiB of tiny records
per 1 kB chunk, otherwise)."""
COMPRESSIONS = ("", "zstd", "lz4")
DATA_OPS = frozenset(int(o) for o in Op) - {int(Op.FOOTER)}
CHUNK_CANDIDATE = re.compile(rb"\x06[\s\S]{5}\x00\x00\x00[\s\S]{28}[\x00\x03\x04]\x00\x00\x00")
"""Where a Chunk record may start: opcode 6, a length under 1 TiB, a compression name of 0,
3 or 4 bytes ("", "lz4", "zstd")."""

# ------------------------------------------------------------------------------- writing ---


def str_field(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def blob32(b: bytes) -> bytes:
    return struct.pack("<I", len(b)) + b


def map_field(m: Mapping[str, str]) -> bytes:
    body = b"".join(str_field(k) + str_field(v) for k, v in m.items())
    return blob32(body)


def record(op: Op, body: bytes) -> bytes:
    return PREFIX.pack(op, len(body)) + body


def header_record(profile: str, library: str) -> bytes:
    return record(Op.HEADER, str_field(profile) + str_field(library))


def schema_record(sid: int, name: str, encoding: str, data: bytes) -> bytes:
    return record(
        Op.SCHEMA, struct.pack("<H", sid) + str_field(name) + str_field(encoding) + blob32(data)
    )


def channel_record(
    cid: int, schema_id: int, topic: str, message_encoding: str, metadata: Mapping[str, str]
) -> bytes:
    body = struct.pack("<HH", cid, schema_id) + str_field(topic) + str_field(message_encoding)
    return record(Op.CHANNEL, body + map_field(metadata))


def metadata_record(name: str, data: Mapping[str, str]) -> bytes:
    return record(Op.METADATA, str_field(name) + map_field(data))


def attachment_record(log_time: int, create_time: int, name: str, media: str, data: bytes) -> bytes:
    body = struct.pack("<QQ", log_time, create_time) + str_field(name) + str_field(media)
    body += struct.pack("<Q", len(data)) + data
    return record(Op.ATTACHMENT, body + struct.pack("<I", zlib.crc32(body)))


def message_index_record(channel: int, times: np.ndarray, offsets: np.ndarray) -> bytes:
    """Message Index of one channel in one chunk: entries sorted by time (stable)."""
    order = np.argsort(times, kind="stable")
    e = np.empty(times.shape[0], INDEX_ENTRY)
    e["time"] = times[order]
    e["offset"] = offsets[order]
    body = e.tobytes()
    return record(Op.MESSAGE_INDEX, struct.pack("<HI", channel, len(body)) + body)


@dataclass
class ChunkIndex:
    """Where a chunk and its Message Index records are (the summary's Chunk Index record)."""

    start_ns: int
    end_ns: int
    offset: int  # of the Chunk record
    length: int  # of the whole Chunk record
    index_offsets: dict[int, int]  # channel -> Message Index record offset
    index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int

    def record(self) -> bytes:
        offs = b"".join(struct.pack("<HQ", ch, o) for ch, o in self.index_offsets.items())
        body = struct.pack("<QQQQ", self.start_ns, self.end_ns, self.offset, self.length)
        body += blob32(offs) + struct.pack("<Q", self.index_length) + str_field(self.compression)
        body += struct.pack("<QQ", self.compressed_size, self.uncompressed_size)
        return record(Op.CHUNK_INDEX, body)


@dataclass
class ChannelRecords:
    """One channel's Message records for the next chunk: the bytes (whole records, laid end
    to end: bytes, or the uint8 view of the records' array, which the chunk's join copies
    once), each record's log time and size."""

    parts: list[bytes | memoryview] = field(default_factory=list)
    times: list[np.ndarray] = field(default_factory=list)
    sizes: list[np.ndarray] = field(default_factory=list)


def chunk_record(start_ns: int, end_ns: int, raw: bytes, compression: str, data: bytes) -> bytes:
    return chunk_head(start_ns, end_ns, raw, compression, len(data)) + data


def chunk_head(start_ns: int, end_ns: int, raw: bytes, compression: str, n_data: int) -> bytes:
    """A Chunk record up to its compressed data (which follows it): the writer writes the
    two parts, not one more 2 MB copy of the data."""
    body = CHUNK_FIXED.pack(start_ns, end_ns, len(raw), zlib.crc32(raw)) + str_field(compression)
    body += struct.pack("<Q", n_data)
    return PREFIX.pack(Op.CHUNK, len(body) + n_data) + body


# ------------------------------------------------------------------------------- reading ---


class CorruptRecord(Exception):
    """A record's fields do not fit (internal: callers turn it into a warning or one
    RecordingError naming the file)."""


class Cursor:
    """Little-endian reader over one record's body that never reads past ``end``: a length
    or count that does not fit raises :class:`CorruptRecord` before anything is allocated."""

    __slots__ = ("b", "i", "end")

    def __init__(
        self, b: bytes | memoryview | mmap.mmap, i: int = 0, end: int | None = None
    ) -> None:
        self.b = b
        self.i = i
        self.end = len(b) if end is None else min(end, len(b))

    def take(self, n: int) -> int:
        """Claim the next ``n`` bytes; their start. CorruptRecord if they are not there."""
        i = self.i
        if n < 0 or i + n > self.end:
            raise CorruptRecord(f"field of {n} bytes at {i} runs past the record end {self.end}")
        self.i = i + n
        return i

    def u16(self) -> int:
        i = self.take(2)
        return int.from_bytes(self.b[i : i + 2], "little")

    def u32(self) -> int:
        i = self.take(4)
        return int.from_bytes(self.b[i : i + 4], "little")

    def u64(self) -> int:
        i = self.take(8)
        return int.from_bytes(self.b[i : i + 8], "little")

    def raw(self, n: int) -> bytes:
        i = self.take(n)
        return bytes(self.b[i : i + n])

    def text(self) -> str:
        try:
            return self.raw(self.u32()).decode()
        except UnicodeDecodeError as e:
            raise CorruptRecord(f"a string that is not UTF-8 ({e.reason})") from None

    def map_str(self) -> dict[str, str]:
        n = self.u32()
        stop = self.take(n) + n
        out: dict[str, str] = {}
        sub = Cursor(self.b, stop - n, stop)
        while sub.i < stop:
            k = sub.text()
            out[k] = sub.text()
        return out

    def pairs_u16_u64(self) -> dict[int, int]:
        n = self.u32()
        if n % 10:
            raise CorruptRecord(f"a map of u16 -> u64 of {n} bytes (not a multiple of 10)")
        i = self.take(n)
        a = np.frombuffer(self.b, np.dtype([("k", "<u2"), ("v", "<u8")]), n // 10, i)
        return dict(zip(a["k"].tolist(), a["v"].tolist(), strict=True))


@dataclass(frozen=True)
class ChannelInfo:
    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes = field(repr=False)


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    data: bytes = field(repr=False)
    create_time: int = 0


@dataclass
class ChunkRef:
    """A Chunk record found in the file (through the summary or by scanning)."""

    offset: int  # of the Chunk record
    length: int  # whole record, prefix included
    start_ns: int
    end_ns: int
    compression: str
    uncompressed_size: int
    compressed_size: int
    index_offsets: dict[int, int] | None  # channel -> Message Index offset; None: walk records
    index_length: int = 0


MessageOffsets = dict[
    int, tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]
]
"""channel -> (log times, record offsets in the uncompressed chunk, whole record sizes)."""


HEADER_DTYPE = np.dtype(
    {
        "names": [n for n, _f, _o in MESSAGE_HEADER_FIELDS],
        "formats": [f for _n, f, _o in MESSAGE_HEADER_FIELDS],
        "offsets": [o for _n, _f, o in MESSAGE_HEADER_FIELDS],
        "itemsize": MESSAGE_HEADER_SIZE,
    }
)


def walk_messages(data: bytes, wanted: set[int] | None = None) -> MessageOffsets:
    """The Message records of an uncompressed chunk, record by record: channel -> (log times,
    offsets, sizes). CorruptRecord if a record runs past the chunk's end or is not a known
    record."""
    acc: dict[int, tuple[list[int], list[int], list[int]]] = {}
    pos, n = 0, len(data)
    unpack = PREFIX.unpack_from
    while pos < n:
        if pos + PREFIX.size > n:
            raise CorruptRecord(f"a partial record at byte {pos} of the chunk")
        op, ln = unpack(data, pos)
        if pos + PREFIX.size + ln > n:
            raise CorruptRecord(f"a record at byte {pos} of the chunk runs past its end")
        if op == Op.MESSAGE:
            if ln < MESSAGE_HEADER_SIZE - PREFIX.size:
                raise CorruptRecord(f"a Message record at byte {pos} shorter than its header")
            _op, _ln, ch, _seq, t, _pt = MESSAGE_HEADER.unpack_from(data, pos)
            if wanted is None or ch in wanted:
                ts, os_, ls = acc.setdefault(ch, ([], [], []))
                ts.append(t)
                os_.append(pos)
                ls.append(PREFIX.size + ln)
        elif op not in (Op.SCHEMA, Op.CHANNEL):
            raise CorruptRecord(f"a record of opcode 0x{op:02x} inside the chunk at byte {pos}")
        pos += PREFIX.size + ln
    return {
        ch: (np.array(t, np.uint64).astype(np.int64), np.array(o, np.int64), np.array(n, np.int64))
        for ch, (t, o, n) in acc.items()
    }


def message_headers(data: bytes, offsets: npt.NDArray[np.int64]) -> np.ndarray:
    """The 31-byte Message record headers at ``offsets`` (each within ``data``: checked by the
    caller) as a HEADER_DTYPE array: one row copy each through a strided view, not 31 index
    computations per record."""
    buf = np.frombuffer(data, np.uint8)
    if buf.shape[0] < MESSAGE_HEADER_SIZE or offsets.size == 0:
        return np.zeros(0, HEADER_DTYPE)
    rows = np.lib.stride_tricks.as_strided(
        buf, (buf.shape[0] - MESSAGE_HEADER_SIZE + 1, MESSAGE_HEADER_SIZE), (1, 1), writeable=False
    )
    return np.ascontiguousarray(rows[offsets]).view(HEADER_DTYPE).reshape(-1)


def write_records(f: IO[bytes], records: Sequence[bytes]) -> None:
    f.write(b"".join(records))

"""Writing an indexed, chunked MCAP file (the hand-written container writer: docs/log-format.md
has the measurements that keep it over ``mcap.writer.Writer``)."""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from typing import IO, Any, Protocol

import numpy as np

from graspctl.recording.container.layout import (
    FOOTER_BODY,
    MAGIC,
    PREFIX,
    ChannelRecords,
    ChunkIndex,
    ChunkRef,
    Op,
    attachment_record,
    blob32,
    channel_record,
    chunk_head,
    header_record,
    message_index_record,
    metadata_record,
    record,
    schema_record,
    str_field,
)


class ContainerSink(Protocol):
    """What the recorder writes a log through: :class:`ContainerWriter`, or (benchmarks) an
    adapter over ``mcap.writer.Writer``."""

    def add_schema(self, sid: int, name: str, encoding: str, data: bytes) -> None: ...

    def add_channel(self, cid: int, schema_id: int, topic: str, message_encoding: str) -> None: ...

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None: ...

    def add_attachment(self, name: str, media: str, data: bytes, create_time: int) -> None: ...

    def add_chunk(self, channels: Mapping[int, ChannelRecords]) -> None: ...

    def finish(self) -> None: ...


class ContainerWriter:
    """Writes an indexed, chunked MCAP file: records go straight to ``f`` as they come; the
    indexes and statistics are kept for the summary written by :meth:`finish`."""

    def __init__(self, f: IO[bytes], profile: str, library: str, compression_level: int = 1):
        self._f = f
        self._level = compression_level
        self._zstd: Any = None
        self._pos = 0
        self._crc = 0  # of the data section so far (written into Data End)
        self.schemas: list[bytes] = []
        self.channels: list[bytes] = []
        self.chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self.channel_counts: dict[int, int] = {}
        self.message_count = 0
        self.t_min: int | None = None
        self.t_max = 0
        self._write(MAGIC + header_record(profile, library))

    def _write(self, b: bytes) -> None:
        self._f.write(b)
        self._pos += len(b)
        self._crc = zlib.crc32(b, self._crc)

    def tell(self) -> int:
        return self._pos

    def add_schema(self, sid: int, name: str, encoding: str, data: bytes) -> None:
        rec = schema_record(sid, name, encoding, data)
        self.schemas.append(rec)
        self._write(rec)

    def add_channel(self, cid: int, schema_id: int, topic: str, message_encoding: str) -> None:
        rec = channel_record(cid, schema_id, topic, message_encoding, {})
        self.channels.append(rec)
        self._write(rec)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        rec = metadata_record(name, data)
        body = struct.pack("<QQ", self._pos, len(rec)) + str_field(name)
        self._metadata_indexes.append(record(Op.METADATA_INDEX, body))
        self._write(rec)

    def add_attachment(self, name: str, media: str, data: bytes, create_time: int) -> None:
        rec = attachment_record(0, create_time, name, media, data)
        body = struct.pack("<QQQQQ", self._pos, len(rec), 0, create_time, len(data))
        self._attachment_indexes.append(
            record(Op.ATTACHMENT_INDEX, body + str_field(name) + str_field(media))
        )
        self._write(rec)

    def add_chunk(self, channels: Mapping[int, ChannelRecords]) -> None:
        """One zstd Chunk of these channels' records (grouped by channel, not interleaved:
        readers order by the Message Index records), then its Message Index records."""
        parts: list[bytes | memoryview] = []
        offset = 0
        index: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        t_lo: int | None = None
        t_hi = 0
        for ch, enc in channels.items():
            times = np.concatenate(enc.times)
            if times.shape[0] == 0:
                continue
            sizes = np.concatenate(enc.sizes)
            offs = np.empty_like(sizes)  # each record's start: offset + sizes before it
            offs[0] = offset
            np.cumsum(sizes[:-1], out=offs[1:])
            offs[1:] += offset
            offset = int(offs[-1] + sizes[-1])
            parts.extend(enc.parts)
            index[ch] = (times, offs)
            t_lo = int(times.min()) if t_lo is None else min(t_lo, int(times.min()))
            t_hi = max(t_hi, int(times.max()))
            self.channel_counts[ch] = self.channel_counts.get(ch, 0) + times.shape[0]
            self.message_count += times.shape[0]
        if t_lo is None:
            return
        self.t_min = t_lo if self.t_min is None else min(self.t_min, t_lo)
        self.t_max = max(self.t_max, t_hi)
        raw = b"".join(parts)
        if self._zstd is None:
            import zstandard

            self._zstd = zstandard.ZstdCompressor(level=self._level)
        data = self._zstd.compress(raw)
        head = chunk_head(t_lo, t_hi, raw, "zstd", len(data))
        chunk_len = len(head) + len(data)
        start = self._pos
        idx_parts: list[bytes] = []
        idx_offsets: dict[int, int] = {}
        pos = start + chunk_len
        for ch, (times, offs) in index.items():
            rec = message_index_record(ch, times, offs)
            idx_offsets[ch] = pos
            idx_parts.append(rec)
            pos += len(rec)
        self._write(head)
        self._write(data)
        self._write(b"".join(idx_parts))
        self._f.flush()  # to the OS: a crash of this process then loses only later chunks
        self.chunk_indexes.append(
            ChunkIndex(
                t_lo,
                t_hi,
                start,
                chunk_len,
                idx_offsets,
                pos - start - chunk_len,
                "zstd",
                len(data),
                len(raw),
            )  # fmt: skip
        )

    def add_raw_chunk(
        self, chunk: bytes, ref: ChunkRef, index: Mapping[int, tuple[np.ndarray, np.ndarray]]
    ) -> None:
        """A Chunk record copied byte for byte (recover), with Message Index records rebuilt
        from ``index``: channel -> (log times, record offsets)."""
        start = self._pos
        self._write(chunk)
        idx_offsets: dict[int, int] = {}
        for ch, (times, offs) in index.items():
            idx_offsets[ch] = self._pos
            self._write(message_index_record(ch, times, offs))
            self.channel_counts[ch] = self.channel_counts.get(ch, 0) + times.shape[0]
            self.message_count += times.shape[0]
            if times.shape[0]:
                lo, hi = int(times.min()), int(times.max())
                self.t_min = lo if self.t_min is None else min(self.t_min, lo)
                self.t_max = max(self.t_max, hi)
        self.chunk_indexes.append(
            ChunkIndex(
                ref.start_ns,
                ref.end_ns,
                start,
                len(chunk),
                idx_offsets,
                self._pos - start - len(chunk),
                ref.compression,
                ref.compressed_size,
                ref.uncompressed_size,
            )  # fmt: skip
        )

    def finish(self) -> None:
        """Data End, the summary (schemas, channels, statistics, chunk / attachment / metadata
        indexes), summary offsets, the footer with the summary's CRC, the closing magic."""
        # Data End carries the CRC of every byte before it: what no chunk CRC covers (metadata,
        # schemas, channels, message indexes) is checked too
        self._write(record(Op.DATA_END, struct.pack("<I", self._crc)))
        summary_start = self._pos
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self.channel_counts.items())
        stats = struct.pack(
            "<QHIIIIQQ", self.message_count, len(self.schemas), len(self.channels),
            len(self._attachment_indexes), len(self._metadata_indexes), len(self.chunk_indexes),
            self.t_min or 0, self.t_max,
        ) + blob32(counts)  # fmt: skip
        groups: list[tuple[Op, list[bytes]]] = [
            (Op.SCHEMA, self.schemas),
            (Op.CHANNEL, self.channels),
            (Op.STATISTICS, [record(Op.STATISTICS, stats)]),
            (Op.CHUNK_INDEX, [c.record() for c in self.chunk_indexes]),
            (Op.ATTACHMENT_INDEX, self._attachment_indexes),
            (Op.METADATA_INDEX, self._metadata_indexes),
        ]
        body: list[bytes] = []
        offsets: list[bytes] = []
        pos = summary_start
        for op, recs in groups:
            if not recs:
                continue
            blob = b"".join(recs)
            offsets.append(record(Op.SUMMARY_OFFSET, struct.pack("<BQQ", op, pos, len(blob))))
            body.append(blob)
            pos += len(blob)
        summary = b"".join(body) + b"".join(offsets)
        head = PREFIX.pack(Op.FOOTER, FOOTER_BODY.size) + struct.pack("<QQ", summary_start, pos)
        crc = zlib.crc32(head, zlib.crc32(summary))
        self._write(summary + head + struct.pack("<I", crc) + MAGIC)
        self._f.flush()

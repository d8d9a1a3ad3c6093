"""Reading an MCAP file's structure defensively: summary or scan, chunks checked before use.

Every length or count read from the file is checked against what remains of its record, its
chunk or the file, and against a bound, before anything is allocated; chunk CRCs are checked;
a chunk that fails any check is skipped, named in :attr:`ContainerReader.warnings` and counted
in :attr:`ContainerReader.bad_chunks`, never used.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from collections.abc import Iterable
from pathlib import Path
from typing import BinaryIO

import numpy as np

from graspctl.errors import RecordingError
from graspctl.recording.container.layout import (
    CHUNK_CANDIDATE,
    CHUNK_FIXED,
    COMPRESSIONS,
    DATA_OPS,
    FOOTER_BODY,
    FOOTER_SIZE,
    INDEX_ENTRY,
    MAGIC,
    MAX_CHUNK_BYTES,
    MAX_COMPRESSION_RATIO,
    MESSAGE_HEADER_SIZE,
    PREFIX,
    Attachment,
    ChannelInfo,
    ChunkRef,
    CorruptRecord,
    Cursor,
    MessageOffsets,
    Op,
    message_headers,
    walk_messages,
)
from graspctl.regular_file import SPECIAL, NotARegularFile, open_regular


class ContainerReader:
    """An MCAP file's structure: schemas, channels, chunks, metadata, attachments.

    The summary (through the footer, CRC-checked) is used when it is valid; otherwise (a crash
    mid-write, a damaged summary) the data section is scanned record by record, resynchronising
    on the next Chunk record after a damaged one. ``warnings`` says what was skipped and why;
    ``bad_chunks`` counts the chunks (or damaged stretches of a scanned file) left out.
    """

    def __init__(self, path: Path, origin: tuple[str, str] | None = None) -> None:
        """``origin``: (metadata record, key) whose value is the log time, in ns, that times in
        the warnings count from (a graspctl log's trial start); without it, or without that
        record, they count from the first chunk's start (never as raw epoch stamps)."""
        self.path = Path(path)
        self._origin_key = origin
        self.origin_ns = 0
        self.warnings: list[str] = []
        self.truncated = False
        self.bad_chunks = 0
        self.data_crc_ok = True
        self.index_trusted = False  # the Message Index records passed the data section CRC
        self.scan_end = 0
        self.channels: dict[int, ChannelInfo] = {}
        self.chunks: list[ChunkRef] = []
        self.metadata: dict[str, dict[str, str]] = {}
        self.attachments: list[Attachment] = []
        self.counts: dict[int, int] | None = None
        self._bad: set[int] = set()
        self._schemas: dict[int, tuple[str, str, bytes]] = {}
        self._chan_recs: list[tuple[int, int, str, str]] = []
        try:
            f = self._open()
            with f:
                self.size = f.seek(0, 2)
                self._mm: mmap.mmap | bytes = (
                    mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) if self.size else b""
                )
        except (OSError, ValueError) as e:
            msg = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
            raise RecordingError(f"{self.path}: cannot read the log: {msg}") from None
        if self._mm[:8] != MAGIC:
            self.close()
            raise RecordingError(f"{self.path}: not an MCAP file (bad magic bytes)")
        try:
            if not self._load_summary():
                self._reset()
                self._scan()
        except CorruptRecord as e:  # pragma: no cover - the loaders catch their own
            self.close()
            raise RecordingError(f"{self.path}: corrupt MCAP file ({e})") from None
        self._set_origin()
        for cid, sid, topic, enc in self._chan_recs:
            name, senc, sdata = self._schemas.get(sid, ("", "", b""))
            self.channels[cid] = ChannelInfo(cid, topic, enc, name, senc, sdata)
        self.chunks.sort(key=lambda c: (c.start_ns, c.offset))

    def _open(self) -> BinaryIO:
        """The file, opened only if it is a regular one (graspctl.regular_file: a FIFO would
        block the open, a device such as /dev/zero never ends)."""
        try:
            return open_regular(self.path)
        except NotARegularFile as e:
            if e.kind == "folder":
                raise RecordingError(f"{self.path}: is a folder; give a log file (.mcap)") from None
            raise RecordingError(f"{self.path}: {SPECIAL}") from None

    def _set_origin(self) -> None:
        """Where the times in warnings count from (see __init__)."""
        if self._origin_key is not None and self._origin_key[0] in self.metadata:
            name, key = self._origin_key
            # A record without the key: its log times already count from the start.
            raw = self.metadata[name].get(key, "0")
            self.origin_ns = int(raw) if raw.isdigit() and len(raw) <= 19 else 0
        else:
            self.origin_ns = min((c.start_ns for c in self.chunks), default=0)

    def close(self) -> None:
        if isinstance(self._mm, mmap.mmap):
            self._mm.close()

    def read(self, offset: int, n: int) -> bytes:
        """Bytes [offset, offset + n) of the file; CorruptRecord if that is not inside it."""
        if offset < 0 or n < 0 or offset + n > self.size:
            raise CorruptRecord(f"{n} bytes at byte {offset} run past the end ({self.size})")
        return self._mm[offset : offset + n]

    def _reset(self) -> None:
        self.chunks, self.metadata, self.attachments, self.counts = [], {}, [], None
        self._schemas, self._chan_recs = {}, []

    # ---------------------------------------------------------------------------- summary ---

    def _load_summary(self) -> bool:
        """Read the summary through the footer; False if there is none or it is damaged."""
        size = self.size
        if size < 8 + FOOTER_SIZE + 8 or self._mm[size - 8 : size] != MAGIC:
            return False
        foot = self.read(size - 8 - FOOTER_SIZE, FOOTER_SIZE)
        op, ln = PREFIX.unpack_from(foot)
        start, offset_start, crc = FOOTER_BODY.unpack_from(foot, PREFIX.size)
        if op != Op.FOOTER or ln != FOOTER_BODY.size or start == 0:
            return False
        end = size - 8 - FOOTER_SIZE
        if not 8 <= start <= end or not (offset_start == 0 or start <= offset_start <= end):
            self.warnings.append(f"{self.path}: footer points outside the file; scanned instead")
            return False
        summary = self.read(start, end - start)
        if crc and zlib.crc32(foot[: PREFIX.size + 16], zlib.crc32(summary)) != crc:
            self.warnings.append(f"{self.path}: summary fails its CRC; scanned the data instead")
            return False
        try:
            self._parse_summary(summary, start)
        except CorruptRecord as e:
            self.warnings.append(f"{self.path}: summary unreadable ({e}); scanned instead")
            return False
        if not self._chan_recs and self.counts is None:
            return False  # an empty summary: nothing to go by
        self._check_data_crc(start)
        return True

    def _check_data_crc(self, summary_start: int) -> None:
        """Data End's CRC covers every byte before it (0: not computed, as the spec allows):
        damage outside the chunks (metadata, schemas, indexes) is then a warning, not silent."""
        end = summary_start - PREFIX.size - 4
        if end < 8:
            return
        op, ln = PREFIX.unpack_from(self._mm, end)
        if op != Op.DATA_END or ln != 4:
            return
        (crc,) = struct.unpack_from("<I", self._mm, end + PREFIX.size)
        if crc and _crc32_prefix(self._mm, end) == crc:
            self.index_trusted = True
        elif crc:
            self.data_crc_ok = False
            self.warnings.append(
                f"{self.path}: data section fails its CRC: bytes are damaged (chunks are checked "
                "one by one as they are read; metadata, schemas and indexes may be wrong)"
            )

    def _parse_summary(self, data: bytes, base: int) -> None:
        meta_idx: list[tuple[int, int]] = []
        att_idx: list[tuple[int, int]] = []
        pos = 0
        while pos + PREFIX.size <= len(data):
            op, ln = PREFIX.unpack_from(data, pos)
            body, end = pos + PREFIX.size, pos + PREFIX.size + ln
            if end > len(data):
                raise CorruptRecord(f"record (opcode 0x{op:02x}) at byte {base + pos} overruns")
            b = Cursor(data, body, end)
            if op in (Op.SCHEMA, Op.CHANNEL):
                self._parse_schema_or_channel(op, b)
            elif op == Op.CHUNK_INDEX:
                t0, t1, off, clen = b.u64(), b.u64(), b.u64(), b.u64()
                idx = b.pairs_u16_u64()
                ilen, comp, csize, usize = b.u64(), b.text(), b.u64(), b.u64()
                ref = ChunkRef(off, clen, t0, t1, comp, usize, csize, idx, ilen)
                self._check_ref(ref)
                self.chunks.append(ref)
            elif op == Op.STATISTICS:
                b.raw(8 + 2 + 4 * 4 + 8 + 8)
                self.counts = b.pairs_u16_u64()
            elif op == Op.METADATA_INDEX:
                meta_idx.append((b.u64(), b.u64()))
            elif op == Op.ATTACHMENT_INDEX:
                att_idx.append((b.u64(), b.u64()))
            pos = end
        for off, ln in meta_idx:
            self._parse_metadata(self._record_at(off, ln, Op.METADATA))
        for off, ln in att_idx:
            self._parse_attachment(self._record_at(off, ln, Op.ATTACHMENT))

    def _check_ref(self, c: ChunkRef) -> None:
        """An index entry must point inside the file and hold a sane size."""
        if c.offset + c.length > self.size or c.length < PREFIX.size + CHUNK_FIXED.size:
            raise CorruptRecord(f"chunk index: chunk at {c.offset} + {c.length} outside the file")
        if c.uncompressed_size > MAX_CHUNK_BYTES or c.compression not in COMPRESSIONS:
            raise CorruptRecord(f"chunk index: chunk at {c.offset}: implausible size/compression")
        if c.index_offsets is not None:
            lo = min(c.index_offsets.values(), default=c.offset + c.length)
            if lo + c.index_length > self.size or any(
                o < lo or o + 15 > lo + c.index_length for o in c.index_offsets.values()
            ):
                raise CorruptRecord(f"chunk index: message indexes of chunk at {c.offset} outside")

    def _record_at(self, off: int, ln: int, op: Op) -> Cursor:
        rec = self.read(off, ln)
        if len(rec) < PREFIX.size or PREFIX.unpack_from(rec) != (op, ln - PREFIX.size):
            raise CorruptRecord(f"index points at byte {off}, which is not a {op.name} record")
        return Cursor(rec, PREFIX.size)

    def _parse_schema_or_channel(self, op: int, b: Cursor) -> None:
        if op == Op.SCHEMA:
            sid = b.u16()
            self._schemas[sid] = (b.text(), b.text(), b.raw(b.u32()))
        else:
            cid, sid = b.u16(), b.u16()
            self._chan_recs.append((cid, sid, b.text(), b.text()))

    def _parse_metadata(self, b: Cursor) -> None:
        name = b.text()
        self.metadata[name] = b.map_str()

    def _parse_attachment(self, b: Cursor) -> None:
        _log_time, create = b.u64(), b.u64()
        name, media = b.text(), b.text()
        self.attachments.append(Attachment(name, media, b.raw(b.u64()), create))

    # ------------------------------------------------------------------------------- scan ---

    def _scan(self) -> None:
        """Record by record from the start (a crash mid-write, or a damaged summary)."""
        self.truncated = True
        pos, size = 8, self.size
        last: ChunkRef | None = None
        stop_reason = "end of file"
        ended = False
        while True:
            if pos + PREFIX.size > size:
                if pos < size:
                    stop_reason = f"a partial record header at byte {pos}"
                break
            op, ln = PREFIX.unpack_from(self._mm, pos)
            if op not in DATA_OPS:
                nxt = self._resync(pos + 1)
                what = f"an unknown record (opcode 0x{op:02x}) at byte {pos}"
                if nxt is None:
                    stop_reason = what
                    break
                self._skipped(what, pos, nxt)
                pos, last = nxt, None
                continue
            if pos + PREFIX.size + ln > size:
                nxt = self._resync(pos + 1)
                if nxt is None:
                    stop_reason = f"a partial record (opcode 0x{op:02x}) at byte {pos}"
                    break
                self._skipped(f"a record (opcode 0x{op:02x}) longer than the file", pos, nxt)
                pos, last = nxt, None
                continue
            b = Cursor(self._mm, pos + PREFIX.size, pos + PREFIX.size + ln)
            try:
                if op == Op.CHUNK:
                    last = self._chunk_ref(pos, ln)
                    self.chunks.append(last)
                elif op == Op.MESSAGE_INDEX:
                    if last is not None and last.index_offsets is not None:
                        last.index_offsets[b.u16()] = pos
                        last.index_length += PREFIX.size + ln
                elif op in (Op.SCHEMA, Op.CHANNEL):
                    self._parse_schema_or_channel(op, b)
                elif op == Op.METADATA:
                    self._parse_metadata(b)
                elif op == Op.ATTACHMENT:
                    self._parse_attachment(b)
                elif op == Op.DATA_END:
                    ended = True
                    stop_reason = "the data end record (summary unusable)"
                    break
                elif op == Op.MESSAGE:
                    raise RecordingError(
                        f"{self.path}: unchunked MCAP messages are not supported for graspctl logs"
                    )
            except CorruptRecord as e:
                nxt = self._resync(pos + 1)
                self._skipped(f"a damaged record (opcode 0x{op:02x}: {e})", pos, nxt or size)
                if nxt is None:
                    pos = size
                    break
                pos, last = nxt, None
                continue
            pos += PREFIX.size + ln
        self.scan_end = pos
        # A chunk whose Message Index records were cut off is read by walking its records;
        # so is every chunk of a scan (its index records are not CRC-checked: walking is).
        for c in self.chunks:
            c.index_offsets = None
        if ended and not self.chunks and not self.warnings:
            self.truncated = False
        self._set_origin()
        end_ns = max((c.end_ns for c in self.chunks), default=self.origin_ns)
        self.warnings.append(
            f"{self.path}: log is truncated (no usable summary: did the trial crash?); read "
            f"{len(self.chunks)} chunk(s), up to t = {(end_ns - self.origin_ns) * 1e-9:.3f} s "
            f"from the log's start, stopped at "
            f"{stop_reason}; {size - pos} of {size} bytes ignored"
        )

    def _chunk_ref(self, pos: int, ln: int) -> ChunkRef:
        b = Cursor(self._mm, pos + PREFIX.size, pos + PREFIX.size + ln)
        t0, t1, usize, _crc = CHUNK_FIXED.unpack(b.raw(CHUNK_FIXED.size))
        comp = b.text()
        csize = b.u64()
        if b.i + csize != b.end or comp not in COMPRESSIONS or usize > MAX_CHUNK_BYTES:
            raise CorruptRecord("chunk header inconsistent with its record")
        return ChunkRef(pos, PREFIX.size + ln, t0, t1, comp, usize, csize, {}, 0)

    def _resync(self, start: int) -> int | None:
        """Offset of the next record at or after ``start`` that is a self-consistent Chunk
        (its fields add up to its length exactly: a random match is ~impossible)."""
        size = self.size
        i = start
        while True:
            m = CHUNK_CANDIDATE.search(self._mm, i)  # in C: no Python step per byte
            if m is None:
                return None
            i = m.start()
            _op, ln = PREFIX.unpack_from(self._mm, i)
            if i + PREFIX.size + ln <= size:
                try:
                    self._chunk_ref(i, ln)
                    return i
                except CorruptRecord:
                    pass
            i += 1

    def _skipped(self, what: str, pos: int, nxt: int) -> None:
        self.bad_chunks += 1
        self.warnings.append(
            f"{self.path}: {what}; skipped {nxt - pos} bytes to the next chunk at byte {nxt}"
        )

    # ------------------------------------------------------------------------- chunk data ---

    def is_bad(self, c: ChunkRef) -> bool:
        return c.offset in self._bad

    def bad(self, c: ChunkRef, why: str) -> None:
        """Mark a chunk unusable: one warning naming it, counted once."""
        if c.offset in self._bad:
            return
        self._bad.add(c.offset)
        self.bad_chunks += 1
        o = self.origin_ns
        self.warnings.append(
            f"{self.path}: chunk at byte {c.offset} (t = {(c.start_ns - o) * 1e-9:.3f}-"
            f"{(c.end_ns - o) * 1e-9:.3f} s from the log's start) {why}; skipped"
        )

    def chunk_record(self, c: ChunkRef) -> bytes:
        return self.read(c.offset, c.length)

    def chunk_data(self, c: ChunkRef) -> bytes | None:
        """The chunk's uncompressed records, checked (sizes, CRC); None for a bad chunk."""
        if c.offset in self._bad:
            return None
        try:
            return self._chunk_data(c)
        except CorruptRecord as e:
            self.bad(c, str(e))
            return None

    def _chunk_data(self, c: ChunkRef) -> bytes:
        rec = self.read(c.offset, c.length)
        op, ln = PREFIX.unpack_from(rec)
        if op != Op.CHUNK or ln != c.length - PREFIX.size:
            raise CorruptRecord("is not the Chunk record its index says")
        b = Cursor(rec, PREFIX.size)
        t0, t1, usize, crc = CHUNK_FIXED.unpack(b.raw(CHUNK_FIXED.size))
        comp = b.text()
        csize = b.u64()
        if (t0, t1, usize, comp, csize) != (
            c.start_ns,
            c.end_ns,
            c.uncompressed_size,
            c.compression,
            c.compressed_size,
        ):
            raise CorruptRecord("header disagrees with its index entry")
        if b.i + csize != len(rec):
            raise CorruptRecord("compressed size disagrees with the record length")
        if usize > MAX_COMPRESSION_RATIO * csize + 65536:
            raise CorruptRecord(
                f"claims {usize} bytes from {csize} (over {MAX_COMPRESSION_RATIO}x)"
            )
        data = rec[b.i :]
        raw = self._decompress(comp, data, usize)
        if len(raw) != usize:
            raise CorruptRecord(f"decompresses to {len(raw)} bytes, not {usize}")
        if crc and zlib.crc32(raw) != crc:
            raise CorruptRecord("fails its CRC")
        return raw

    def _decompress(self, comp: str, data: bytes, usize: int) -> bytes:
        if comp == "":
            return data
        if comp == "zstd":
            import zstandard

            try:
                # The frame header's content size sizes zstd's output buffer: check it first.
                declared = zstandard.get_frame_parameters(data).content_size
                if declared not in (usize, zstandard.CONTENTSIZE_UNKNOWN):
                    raise CorruptRecord(f"zstd frame says {declared} bytes, the chunk {usize}")
                out: bytes = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
                return out
            except zstandard.ZstdError as e:
                raise CorruptRecord(f"does not decompress ({e})") from None
        try:
            import lz4.frame  # type: ignore[import-not-found,import-untyped,unused-ignore]
        except ImportError:
            raise RecordingError(f"{self.path}: lz4 chunks need the lz4 package") from None
        try:
            d = lz4.frame.LZ4FrameDecompressor()
            return bytes(d.decompress(data, max_length=usize))
        except RuntimeError as e:
            raise CorruptRecord(f"does not decompress ({e})") from None

    def message_offsets(self, c: ChunkRef, data: bytes, wanted: Iterable[int]) -> MessageOffsets:
        """channel -> (log times, record offsets) of the chunk's messages on ``wanted``
        channels: from its Message Index records when each entry is confirmed by the
        (CRC-checked) records it points at, else by walking the records. CorruptRecord if
        the records themselves do not add up."""
        want = set(wanted)
        if c.index_offsets is not None:
            try:
                return self._indexed(c, data, want)
            except CorruptRecord as e:
                self.warnings.append(
                    f"{self.path}: message index of chunk at byte {c.offset} unusable ({e}); "
                    "read its records instead"
                )
                c.index_offsets = None
        return walk_messages(data, want)

    def _indexed(self, c: ChunkRef, data: bytes, want: set[int]) -> MessageOffsets:
        out: MessageOffsets = {}
        assert c.index_offsets is not None
        n_data = len(data)
        lo = min(c.index_offsets.values(), default=0)
        blob = self.read(lo, c.index_length)  # all of the chunk's Message Index records
        for ch, off in c.index_offsets.items():
            if ch not in want:
                continue
            b = Cursor(blob, off - lo)
            op, ln, ch2, n = b.raw(1)[0], b.u64(), b.u16(), b.u32()
            if op != Op.MESSAGE_INDEX or ch2 != ch or ln != 6 + n or n % 16:
                raise CorruptRecord(f"no Message Index for channel {ch} at byte {off}")
            e = np.frombuffer(blob, INDEX_ENTRY, n // 16, b.take(n))
            times = e["time"].astype(np.int64)
            offs = e["offset"].astype(np.int64)
            sizes = np.zeros(0, np.int64)
            if offs.size:
                # every entry must point at a whole Message record of this channel and time,
                # and no two at the same bytes (a decode's memory is then the chunk's size)
                if int(offs.max()) > n_data - MESSAGE_HEADER_SIZE or int(offs.min()) < 0:
                    raise CorruptRecord("an entry points outside the chunk")
                hdr = message_headers(data, offs)
                ln_ = hdr["_len"]
                if np.any(ln_ > n_data) or np.any(ln_ < MESSAGE_HEADER_SIZE - PREFIX.size):
                    raise CorruptRecord("an entry points at a record of impossible length")
                # The index's own bytes are CRC-checked when Data End has a CRC (graspctl
                # logs): then that the entries name their records is certain; else checked.
                if not self.index_trusted and (
                    np.any(hdr["_op"] != int(Op.MESSAGE))
                    or np.any(hdr["_channel"] != ch)
                    or np.any(hdr["_log_time"].astype(np.int64) != times)
                ):
                    raise CorruptRecord("an entry disagrees with the record it points at")
                sizes = ln_.astype(np.int64) + PREFIX.size
                order = np.argsort(offs, kind="stable")
                ends = offs[order] + sizes[order]
                if int(ends[-1]) > n_data or np.any(offs[order][1:] < ends[:-1]):
                    raise CorruptRecord("entries point at overlapping records")
            out[ch] = (times, offs, sizes)
        return out


def _crc32_prefix(buf: mmap.mmap | bytes, n: int) -> int:
    """CRC-32 of ``buf[:n]`` without copying it (the views are released before any close)."""
    with memoryview(buf) as whole, whole[:n] as head:
        return zlib.crc32(head)

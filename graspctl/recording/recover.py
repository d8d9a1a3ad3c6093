"""Rewrite a truncated graspctl log (a crash mid-write) into a valid, indexed MCAP file.

Every complete chunk is kept byte for byte (after checking its CRC); its Message Index records
are rebuilt from its records; schemas, channels, metadata and attachments are copied; a
``graspctl.recovered`` metadata record says what was lost; then the summary and footer are
written as the recorder would have at close().
"""

from __future__ import annotations

import json
import struct
from collections import defaultdict
from pathlib import Path

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
)

import graspctl
from graspctl.errors import RecordingError
from graspctl.recording.reader import MAGIC, GraspctlLog, open_log
from graspctl.recording.writer import write_summary

_REC = struct.Struct("<BQ")


def recover(src: Path, dst: Path) -> dict[str, object]:
    """Write the readable part of ``src`` to ``dst``; returns what was kept and lost."""
    src, dst = Path(src), Path(dst)
    if src.resolve() == dst.resolve():
        raise RecordingError(f"{dst}: recover needs an output path other than the input")
    log = open_log(src)
    try:
        return _recover(log, src, dst)
    finally:
        log.close()


def _recover(log: GraspctlLog, src: Path, dst: Path) -> dict[str, object]:
    try:
        out = open(dst, "wb")  # noqa: SIM115 - closed below
    except OSError as e:
        raise RecordingError(f"{dst}: cannot write: {e.strerror or e}") from None
    with out:
        b = RecordBuilder()
        Header(profile="", library=f"graspctl {graspctl.__version__} (recovered)").write(b)
        out.write(MAGIC + b.end())
        schemas: dict[str, Schema] = {}
        channels: list[Channel] = []
        for info_c in sorted(log.channels.values(), key=lambda c: c.id):
            c = info_c
            key = c.schema_name
            if key and key not in schemas:
                schemas[key] = Schema(
                    id=len(schemas) + 1, name=key, encoding=c.schema_encoding, data=c.schema_data
                )
            sid = schemas[key].id if key else 0
            channels.append(
                Channel(
                    id=c.id,
                    topic=c.topic,
                    message_encoding=c.message_encoding,
                    schema_id=sid,
                    metadata={},
                )
            )
        b = RecordBuilder()
        for s in schemas.values():
            s.write(b)
        for chan in channels:
            chan.write(b)
        out.write(b.end())
        meta_idx: list[MetadataIndex] = []
        att_idx: list[AttachmentIndex] = []
        for name, mdata in log._metadata.items():
            b = RecordBuilder()
            Metadata(name=name, metadata=mdata).write(b)
            rec = b.end()
            meta_idx.append(MetadataIndex(offset=out.tell(), length=len(rec), name=name))
            out.write(rec)
        for a in log.attachments:
            b = RecordBuilder()
            Attachment(
                create_time=0, log_time=0, name=a.name, media_type=a.media_type, data=a.data
            ).write(b)
            rec = b.end()
            att_idx.append(
                AttachmentIndex(
                    offset=out.tell(),
                    length=len(rec),
                    create_time=0,
                    log_time=0,
                    data_size=len(a.data),
                    name=a.name,
                    media_type=a.media_type,
                )
            )
            out.write(rec)
        chunk_idx: list[ChunkIndex] = []
        counts: dict[int, int] = defaultdict(int)
        t_min: int | None = None
        t_max = 0
        for ref, data in log.chunk_records():
            entries: dict[int, tuple[list[int], list[int]]] = {}
            pos = 0
            while pos + 9 <= len(data):
                op, ln = _REC.unpack_from(data, pos)
                if op == Opcode.MESSAGE:
                    cid, _seq, t = struct.unpack_from("<HIQ", data, pos + 9)
                    ts, os_ = entries.setdefault(cid, ([], []))
                    ts.append(t)
                    os_.append(pos)
                pos += 9 + ln
            start = out.tell()
            out.write(log._read(ref.offset, ref.length))
            idx_offsets: dict[int, int] = {}
            ipos = out.tell()
            for cid, (ts, os_) in entries.items():
                tv = np.asarray(ts, np.int64)
                order = np.argsort(tv, kind="stable")
                ent = np.empty((tv.shape[0], 2), "<u8")
                ent[:, 0] = tv[order]
                ent[:, 1] = np.asarray(os_, np.int64)[order]
                body = ent.tobytes()
                idx_offsets[cid] = out.tell()
                out.write(struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(body), cid, len(body)))
                out.write(body)
                counts[cid] += tv.shape[0]
                t_min = int(tv.min()) if t_min is None else min(t_min, int(tv.min()))
                t_max = max(t_max, int(tv.max()))
            chunk_idx.append(
                ChunkIndex(
                    message_start_time=ref.start_ns,
                    message_end_time=ref.end_ns,
                    chunk_start_offset=start,
                    chunk_length=ref.length,
                    message_index_offsets=idx_offsets,
                    message_index_length=out.tell() - ipos,
                    compression=ref.compression,
                    compressed_size=ref.length - 9 - 40 - len(ref.compression),
                    uncompressed_size=len(data),
                )
            )
        info = {
            "source": str(src),
            "was_truncated": log.truncated,
            "chunks": len(chunk_idx),
            "messages": int(sum(counts.values())),
            "end_ns": t_max,
            "warnings": list(log.warnings),
        }
        b = RecordBuilder()
        Metadata(
            name="graspctl.recovered", metadata={k: json.dumps(v) for k, v in info.items()}
        ).write(b)
        rec = b.end()
        meta_idx.append(
            MetadataIndex(offset=out.tell(), length=len(rec), name="graspctl.recovered")
        )
        out.write(rec)
        stats = Statistics(
            message_count=int(sum(counts.values())),
            schema_count=len(schemas),
            channel_count=len(channels),
            attachment_count=len(att_idx),
            metadata_count=len(meta_idx),
            chunk_count=len(chunk_idx),
            message_start_time=t_min or 0,
            message_end_time=t_max,
            channel_message_counts=dict(counts),
        )
        write_summary(out, list(schemas.values()), channels, stats, chunk_idx, att_idx, meta_idx)
    return info

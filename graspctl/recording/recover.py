"""Rewrite a truncated or damaged graspctl log into a valid, indexed MCAP file.

Uses the MCAP container only (:mod:`graspctl.recording.container`), never the CDR decoder:
every chunk that passes its checks (sizes, CRC, records that add up) is kept byte for byte and
its Message Index records are rebuilt from its records; a chunk that fails them is left out and
named in the warnings; schemas, channels, metadata and attachments are copied; a
``graspctl.recovered`` metadata record says what was kept and lost; then the summary and footer
are written as the recorder would have at close(). Time and memory are bounded by the input's
size (the container's reader checks every length before it allocates).

The output is written to a temporary file beside it and moved over it only when complete
(:func:`replacing`), so a failure leaves whatever was there, and the input is never opened for
writing, even under another name (:func:`same_file`: a hard or symbolic link).
"""

from __future__ import annotations

import json
from pathlib import Path

import graspctl
from graspctl.errors import RecordingError
from graspctl.recording import schemas as S
from graspctl.recording.container import (
    ContainerReader,
    ContainerWriter,
    CorruptRecord,
    walk_messages,
)
from graspctl.regular_file import replacing, same_file


def recover(src: Path, dst: Path) -> dict[str, object]:
    """Write the readable part of ``src`` to ``dst``; returns what was kept and lost:
    ``chunks``, ``messages``, ``end_ns`` (a log time), ``origin_ns`` (the log time of the
    trial's start), ``bad_chunks``, ``was_truncated``, ``warnings``."""
    src, dst = Path(src), Path(dst)
    if same_file(src, dst):
        raise RecordingError(f"{dst}: recover needs an output path other than the input")
    log = ContainerReader(src, origin=(S.METADATA_NAME, S.START_KEY))
    try:
        if "graspctl_format" not in log.metadata.get(S.METADATA_NAME, {}):
            if log.truncated and not log.chunks:
                raise RecordingError(
                    f"{src}: truncated MCAP file ({log.size} bytes) that ends before any "
                    "graspctl metadata or data; nothing to recover"
                )
            raise RecordingError(
                f"{src}: an MCAP file but not a graspctl log (no '{S.METADATA_NAME}' metadata)"
            )
        with replacing(dst) as tmp:
            info = _recover(log, src, tmp, dst)
        info["origin_ns"] = log.origin_ns
        return info
    finally:
        log.close()


def _recover(log: ContainerReader, src: Path, tmp: Path, dst: Path) -> dict[str, object]:
    """Write the log to ``tmp``; errors name ``dst``, the file the user asked for."""
    try:
        f = open(tmp, "wb")  # noqa: SIM115 - closed below
    except OSError as e:
        raise RecordingError(f"{dst}: cannot write: {e.strerror or e}") from None
    try:
        with f:
            # ros2 only when every channel is CDR (format 2); a format-1 log keeps no profile
            ros2 = all(c.message_encoding == "cdr" for c in log.channels.values())
            profile = S.PROFILE if ros2 and log.channels else ""
            out = ContainerWriter(f, profile, f"graspctl {graspctl.__version__} (recovered)")
            schema_ids: dict[str, int] = {}
            for c in sorted(log.channels.values(), key=lambda c: c.id):
                if c.schema_name and c.schema_name not in schema_ids:
                    sid = len(schema_ids) + 1
                    schema_ids[c.schema_name] = sid
                    out.add_schema(sid, c.schema_name, c.schema_encoding, c.schema_data)
                sid = schema_ids.get(c.schema_name, 0)
                out.add_channel(c.id, sid, c.topic, c.message_encoding)
            for name, mdata in log.metadata.items():
                out.add_metadata(name, mdata)
            for a in log.attachments:
                out.add_attachment(a.name, a.media_type, a.data, a.create_time)
            kept = 0
            for ref in log.chunks:
                data = log.chunk_data(ref)  # None: failed a check (warned, counted)
                if data is None:
                    continue
                try:
                    index = walk_messages(data)
                except CorruptRecord as e:
                    log.bad(ref, str(e))
                    continue
                if any(
                    t.size and (int(t.min()) < ref.start_ns or int(t.max()) > ref.end_ns)
                    for t, _o, _n in index.values()
                ):
                    log.bad(ref, "holds messages stamped outside its time range")
                    continue
                kept_index = {ch: (t, o) for ch, (t, o, _n) in index.items() if ch in log.channels}
                out.add_raw_chunk(log.chunk_record(ref), ref, kept_index)
                kept += 1
            info: dict[str, object] = {
                "source": str(src),
                "was_truncated": log.truncated,
                "chunks": kept,
                "bad_chunks": log.bad_chunks,
                "messages": out.message_count,
                "end_ns": out.t_max,
                "warnings": list(log.warnings),
            }
            out.add_metadata("graspctl.recovered", {k: json.dumps(v) for k, v in info.items()})
            out.finish()
    except OSError as e:
        raise RecordingError(f"{dst}: cannot write: {e.strerror or e}") from None
    return info

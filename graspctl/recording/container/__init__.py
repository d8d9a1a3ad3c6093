"""The MCAP container, and only it: record layout, chunks and their indexes, CRCs, scanning.

Everything about MCAP's bytes (https://mcap.dev/spec, version 0) is in this package: the writer,
the reader and :func:`~graspctl.recording.recover.recover` use it, the CDR codec takes the
Message record header from it. It knows nothing of graspctl's topics or of CDR.

Reading is defensive (issue 12): every length or count read from a file is checked against
what remains of its record, its chunk or the file, and against a bound, before anything is
allocated (:class:`Cursor`); chunk CRCs are checked; a chunk that fails any check is skipped,
named in :attr:`ContainerReader.warnings` and counted in :attr:`ContainerReader.bad_chunks`,
never used. What cannot be read at all is one :class:`~graspctl.errors.RecordingError`.

:mod:`.layout` (opcodes, record encoders, the bounded cursor), :mod:`.writer`
(:class:`ContainerWriter`), :mod:`.reader` (:class:`ContainerReader`).
"""

from graspctl.recording.container.layout import (
    COMPRESSIONS,
    MAGIC,
    MAX_CHUNK_BYTES,
    MESSAGE_HEADER,
    MESSAGE_HEADER_FIELDS,
    MESSAGE_HEADER_SIZE,
    PREFIX,
    Attachment,
    ChannelInfo,
    ChannelRecords,
    ChunkIndex,
    ChunkRef,
    CorruptRecord,
    Cursor,
    MessageOffsets,
    Op,
    chunk_record,
    message_headers,
    record,
    walk_messages,
)
from graspctl.recording.container.reader import ContainerReader
from graspctl.recording.container.writer import ContainerSink, ContainerWriter

__all__ = [
    "COMPRESSIONS",
    "MAGIC",
    "MAX_CHUNK_BYTES",
    "MESSAGE_HEADER",
    "MESSAGE_HEADER_FIELDS",
    "MESSAGE_HEADER_SIZE",
    "PREFIX",
    "Attachment",
    "ChannelInfo",
    "ChannelRecords",
    "ChunkIndex",
    "ChunkRef",
    "ContainerReader",
    "ContainerSink",
    "ContainerWriter",
    "CorruptRecord",
    "Cursor",
    "MessageOffsets",
    "Op",
    "chunk_record",
    "message_headers",
    "record",
    "walk_messages",
]

"""A batch CDR codec for ROS 2 messages, built on numpy structured dtypes.

Why not encode message by message: at the simulated rig's rates the recorder sees ~1,600
messages per simulated second and must stay within a few per cent of the control loop
(docs/log-format.md, "Why it is built this way": struct ~0.8 M msg/s, numpy over a batch
~3.8 M msg/s). So a message definition is compiled, for one concrete *shape* (the lengths of
its sequences and strings), into a numpy dtype whose fields sit at their exact CDR offsets. Encoding N messages of that
shape is then "fill N rows, ``tobytes()``"; decoding is ``np.frombuffer`` with the same dtype.
The same layout function serves both directions, so writer and reader cannot disagree.

CDR rules implemented (XCDR1 / plain CDR as ROS 2 uses it, little endian):

- a 4-byte encapsulation header ``00 01 00 00`` (CDR_LE) starts the payload;
- every primitive is aligned to its own size, *relative to the end of that header*;
- ``string``: uint32 length including the terminating NUL, the bytes, the NUL;
- ``T[]`` (sequence): uint32 element count, then the elements (each aligned; an empty
  sequence therefore adds no padding);
- ``T[N]`` (fixed array): N elements, no count.

The layout of a whole message record (the MCAP Message record header in front of the CDR
payload) can be produced too (``record_base``), so a chunk's worth of one channel's messages
becomes a single ``tobytes()``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from graspctl.recording.container import MESSAGE_HEADER_FIELDS, MESSAGE_HEADER_SIZE, Op

ENCAPSULATION_CDR_LE = b"\x00\x01\x00\x00"
"""Plain CDR, little endian (the first two bytes are the representation id 0x0001)."""

PRIMITIVES: dict[str, str] = {
    "bool": "u1",
    "byte": "u1",
    "char": "u1",
    "int8": "i1",
    "uint8": "u1",
    "int16": "<i2",
    "uint16": "<u2",
    "int32": "<i4",
    "uint32": "<u4",
    "int64": "<i8",
    "uint64": "<u8",
    "float32": "<f4",
    "float64": "<f8",
}

_FIELD_RE = re.compile(r"^\s*([A-Za-z0-9_/]+)(\[(\d*)\])?\s+([A-Za-z0-9_]+)\s*$")


@dataclass(frozen=True)
class Slot:
    """One leaf of a flattened message: a primitive, string, or an array of either.

    ``kind``: 'scalar', 'fixed' (``count`` elements), 'seq', 'string', 'string_seq'.
    ``path``: dotted field path, e.g. ``header.stamp.sec``.
    """

    path: str
    prim: str  # a PRIMITIVES key, or "string"
    kind: str
    count: int = 0


def parse_msg(text: str) -> list[tuple[str, str, str | None]]:
    """Parse a ros2msg body into (type, name, array) triples; array is None, '' or 'N'."""
    fields: list[tuple[str, str, str | None]] = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = _FIELD_RE.match(line)
        if m is None:
            raise ValueError(f"cannot parse message field line: {raw!r}")
        typ, arr, n, name = m.group(1), m.group(2), m.group(3), m.group(4)
        fields.append((typ, name, None if arr is None else n))
    return fields


def flatten(name: str, definitions: Mapping[str, str], prefix: str = "") -> list[Slot]:
    """Flatten message ``name`` (looked up in ``definitions``, full names) into leaf slots."""
    slots: list[Slot] = []
    pkg = name.split("/")[0]
    for typ, fname, arr in parse_msg(definitions[name]):
        path = f"{prefix}{fname}"
        if typ in PRIMITIVES or typ == "string":
            if arr is None:
                slots.append(Slot(path, typ, "string" if typ == "string" else "scalar"))
            elif arr == "":
                slots.append(Slot(path, typ, "string_seq" if typ == "string" else "seq"))
            else:
                if typ == "string":
                    raise ValueError("fixed arrays of strings are not supported")
                slots.append(Slot(path, typ, "fixed", int(arr)))
        else:
            if arr == "":
                raise ValueError(f"sequences of nested messages are not supported: {path}")
            full = resolve_type(typ, pkg, definitions)
            if arr is None:
                slots.extend(flatten(full, definitions, prefix=f"{path}."))
            else:  # a fixed array of messages (BiotacAll's Biotac[5]): unrolled, path[k].
                for k in range(int(arr)):
                    slots.extend(flatten(full, definitions, prefix=f"{path}[{k}]."))
    return slots


def resolve_type(typ: str, pkg: str, definitions: Mapping[str, str]) -> str:
    if typ in definitions:
        return typ
    if typ == "Header":
        return "std_msgs/msg/Header"
    parts = typ.split("/")
    candidates = [f"{parts[0]}/msg/{parts[-1]}"] if len(parts) == 2 else [f"{pkg}/msg/{typ}"]
    for c in candidates:
        if c in definitions:
            return c
    raise ValueError(f"unknown message type {typ}")


Shape = tuple[int | tuple[int, ...], ...]
"""Per slot: element count of a 'seq', byte length of a 'string' (without NUL), the byte
lengths of each element of a 'string_seq', 0 for scalars and fixed arrays."""


def _align(off: int, size: int) -> int:
    # Alignment counts from the end of the 4-byte encapsulation header.
    rel = off - 4
    return off + (-rel) % size


def layout(slots: Sequence[Slot], shape: Shape, record_base: int = 0) -> np.dtype:
    """The numpy dtype of one CDR payload of this ``shape``, optionally behind a record header.

    Field names: the slot path for data; ``path#n`` for a length prefix; for a string sequence
    ``path#k#n``/``path#k`` per element. ``_encap`` is the encapsulation header. With
    ``record_base`` > 0 every CDR field is shifted by that many bytes (room for the MCAP
    Message record header, see :func:`record_dtype`).
    """
    return _layout(tuple(slots), tuple(shape), record_base)


@lru_cache(maxsize=512)
def _layout(slots: tuple[Slot, ...], shape: Shape, record_base: int) -> np.dtype:
    names: list[str] = []
    formats: list[object] = []
    offsets: list[int] = []

    def put(name: str, fmt: object, off: int) -> None:
        names.append(name)
        formats.append(fmt)
        offsets.append(off + record_base)

    put("_encap", "V4", 0)
    off = 4
    for slot, n in zip(slots, shape, strict=True):
        if slot.kind == "scalar":
            dt = np.dtype(PRIMITIVES[slot.prim])
            off = _align(off, dt.itemsize)
            put(slot.path, dt, off)
            off += dt.itemsize
        elif slot.kind in ("fixed", "seq"):
            dt = np.dtype(PRIMITIVES[slot.prim])
            count = slot.count if slot.kind == "fixed" else int(n)  # type: ignore[arg-type]
            if slot.kind == "seq":
                off = _align(off, 4)
                put(f"{slot.path}#n", "<u4", off)
                off += 4
            if count:
                off = _align(off, dt.itemsize)
                put(slot.path, (dt, (count,)), off)
                off += dt.itemsize * count
        elif slot.kind == "string":
            off = _align(off, 4)
            put(f"{slot.path}#n", "<u4", off)
            off += 4
            put(slot.path, f"S{int(n) + 1}", off)  # type: ignore[arg-type]
            off += int(n) + 1  # type: ignore[arg-type]
        elif slot.kind == "string_seq":
            lens = tuple(n)  # type: ignore[arg-type]
            off = _align(off, 4)
            put(f"{slot.path}#n", "<u4", off)
            off += 4
            for k, ln in enumerate(lens):
                off = _align(off, 4)
                put(f"{slot.path}#{k}#n", "<u4", off)
                off += 4
                put(f"{slot.path}#{k}", f"S{ln + 1}", off)
                off += ln + 1
        else:  # pragma: no cover - flatten() only makes the kinds above
            raise AssertionError(slot.kind)
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": off + record_base}
    )


MESSAGE_OPCODE = int(Op.MESSAGE)
RECORD_HEADER = MESSAGE_HEADER_SIZE


def record_dtype(slots: Sequence[Slot], shape: Shape) -> np.dtype:
    """dtype of a whole Message record of this shape (cached: the reader asks per block)."""
    return _record_dtype(tuple(slots), tuple(shape))


@lru_cache(maxsize=512)
def _record_dtype(slots: tuple[Slot, ...], shape: Shape) -> np.dtype:
    """dtype of a whole MCAP Message record (header + CDR payload) of one shape: the header
    fields as :data:`graspctl.recording.container.MESSAGE_HEADER_FIELDS` lays them out."""
    payload = layout(slots, shape, record_base=RECORD_HEADER)
    assert payload.names is not None and payload.fields is not None
    d = {name: (payload.fields[name][0], payload.fields[name][1]) for name in payload.names}
    names = [n for n, _f, _o in MESSAGE_HEADER_FIELDS] + list(payload.names)
    formats = [f for _n, f, _o in MESSAGE_HEADER_FIELDS] + [d[n][0] for n in payload.names]
    offsets = [o for _n, _f, o in MESSAGE_HEADER_FIELDS] + [d[n][1] for n in payload.names]
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": payload.itemsize}
    )


def fill_constants(arr: np.ndarray, slots: Sequence[Slot], shape: Shape) -> None:
    """Write the parts of a batch that follow from its shape: header and length prefixes."""
    arr["_encap"] = np.frombuffer(ENCAPSULATION_CDR_LE, dtype="V4")[0]
    for slot, n in zip(slots, shape, strict=True):
        if slot.kind == "seq":
            arr[f"{slot.path}#n"] = n
        elif slot.kind == "string":
            arr[f"{slot.path}#n"] = int(n) + 1  # type: ignore[arg-type]
        elif slot.kind == "string_seq":
            lens = tuple(n)  # type: ignore[arg-type]
            arr[f"{slot.path}#n"] = len(lens)
            for k, ln in enumerate(lens):
                arr[f"{slot.path}#{k}#n"] = ln + 1


MAX_STRING_SEQ = 4096
"""Most elements a string sequence may have when read (ours hold finger or joint names, a few
dozen at most): each becomes two dtype fields."""


class CdrError(ValueError):
    """A CDR payload whose lengths or counts do not fit it."""


def read_shape(slots: Sequence[Slot], payload: bytes | memoryview) -> Shape:
    """Walk one CDR payload to find its shape (the generic, per-message slow path).

    Every length and count is checked against what remains of the payload before it is used
    (a corrupt count of 4 G must not become a 4 G-step loop or allocation): CdrError if one
    does not fit."""
    buf = memoryview(payload)
    end = len(buf)
    if bytes(buf[:2]) != ENCAPSULATION_CDR_LE[:2]:
        raise CdrError("not little-endian plain CDR")
    off = 4
    shape: list[int | tuple[int, ...]] = []

    def u32(at: int) -> int:
        if at + 4 > end:
            raise CdrError(f"a length at byte {at} past the payload end ({end})")
        return int.from_bytes(buf[at : at + 4], "little")

    def fits(n: int, size: int, what: str) -> None:
        if n * size > end - off:
            raise CdrError(f"{what}: {n} x {size} bytes at byte {off}, {end - off} left")

    for slot in slots:
        if slot.kind in ("scalar", "fixed"):
            size = np.dtype(PRIMITIVES[slot.prim]).itemsize
            count = 1 if slot.kind == "scalar" else slot.count
            off = _align(off, size) + size * count
            shape.append(0)
        elif slot.kind == "seq":
            size = np.dtype(PRIMITIVES[slot.prim]).itemsize
            off = _align(off, 4)
            n = u32(off)
            off += 4
            if n:
                off = _align(off, size)
                fits(n, size, slot.path)
                off += size * n
            shape.append(n)
        elif slot.kind == "string":
            off = _align(off, 4)
            n = u32(off)
            off += 4
            if n < 1:
                raise CdrError(f"{slot.path}: a string without its NUL")
            fits(n, 1, slot.path)
            off += n
            shape.append(n - 1)
        else:
            off = _align(off, 4)
            count = u32(off)
            off += 4
            if count > MAX_STRING_SEQ:
                raise CdrError(f"{slot.path}: {count} strings (at most {MAX_STRING_SEQ} read)")
            fits(count, 5, slot.path)  # each at least a length and a NUL
            lens = []
            for _ in range(count):
                off = _align(off, 4)
                n = u32(off)
                off += 4
                if n < 1:
                    raise CdrError(f"{slot.path}: a string without its NUL")
                fits(n, 1, slot.path)
                off += n
                lens.append(n - 1)
            shape.append(tuple(lens))
        if off > end:
            raise CdrError("CDR payload shorter than its fields")
    return tuple(shape)


# --------------------------------------------------------------- string-only messages ---
# The low-rate "document" messages (events, baseline, outcome: std_msgs/Header then strings)
# are encoded one by one: a few per second, each with its own string lengths, so a batch
# layout would buy nothing.


def _put_string(out: bytearray, b: bytes) -> None:
    out += b"\x00" * ((-(len(out) - 4)) % 4)
    out += (len(b) + 1).to_bytes(4, "little")
    out += b
    out += b"\x00"


def encode_doc(stamp_ns: int, frame_id: bytes, strings: Sequence[bytes]) -> bytes:
    """CDR payload of ``std_msgs/Header header`` followed by string fields."""
    out = bytearray(ENCAPSULATION_CDR_LE)
    out += (stamp_ns // 1_000_000_000).to_bytes(4, "little", signed=True)
    out += (stamp_ns % 1_000_000_000).to_bytes(4, "little")
    _put_string(out, frame_id)
    for s in strings:
        _put_string(out, s)
    return bytes(out)


def decode_doc(payload: bytes, n_strings: int) -> tuple[int, bytes, list[bytes]]:
    """(header stamp ns, frame_id, the strings) of a payload :func:`encode_doc` wrote;
    CdrError if a length does not fit the payload."""
    if payload[:2] != ENCAPSULATION_CDR_LE[:2] or len(payload) < 12:
        raise CdrError("not a little-endian plain CDR header message")
    sec = int.from_bytes(payload[4:8], "little", signed=True)
    nsec = int.from_bytes(payload[8:12], "little")
    off = 12
    got: list[bytes] = []
    for _ in range(n_strings + 1):
        off += (-(off - 4)) % 4
        if off + 4 > len(payload):
            raise CdrError("a string length past the payload end")
        n = int.from_bytes(payload[off : off + 4], "little")
        off += 4
        if n < 1 or off + n > len(payload):
            raise CdrError(f"a string of {n} bytes at byte {off}, {len(payload) - off} left")
        got.append(payload[off : off + n - 1])
        off += n
    return sec * 1_000_000_000 + nsec, got[0], got[1:]

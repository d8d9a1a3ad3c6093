"""The fsr_stream wire protocol (firmware/fsr_stream/PROTOCOL.md is the full description).

One frame per sample, 1 kHz, little-endian (the AVR's own byte order)::

    offset size  field
    0      2     seq        uint16, +1 per frame, wraps; a gap = frames lost
    2      10    fsr[5]     uint16 ADC counts 0..1023 of A0..A4 = ff, mf, rf, lf, th
    12     4     hx711      int32, the latest HX711 reading, sign-extended from 24 bits
    16     4     t_us       uint32 micros() at the start of the ADC sweep, wraps every 71.6 min
    20     1     flags      bit0 HX_FRESH, bit1 HX_ABSENT, bit2 OVERRUN, bits 5-7 version (1)
    21     1     crc8       CRC-8 over bytes 0..20: poly 0x07, init 0, no reflection, no xor-out

The 22 bytes are COBS-encoded (23 bytes, no zero inside) and followed by one 0x00 delimiter:
24 bytes on the wire. A receiver that starts mid-frame, or loses bytes, resynchronises at the
next 0x00.

:class:`FrameParser` is incremental: feed it whatever bytes are waiting (never ``readline``:
~5k lines/s through pyserial, docs/sensors.md) and it returns the complete valid frames and
counts every fault.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

N_FSR = 5
FRAME_LEN = 22
"""Decoded frame: payload (21) + CRC (1)."""
WIRE_LEN = FRAME_LEN + 2
"""COBS adds one byte for a frame under 254 bytes, plus the 0x00 delimiter."""
PROTOCOL_VERSION = 1

FLAG_HX_FRESH = 0x01
"""The HX711 finished a new conversion since the previous frame (80 Hz: ~1 frame in 12)."""
FLAG_HX_ABSENT = 0x02
"""The HX711 has not signalled a conversion for > 200 ms (not wired, or unpowered)."""
FLAG_OVERRUN = 0x04
"""The firmware missed its 1 ms slot before this frame (the frame is late, not lost)."""
VERSION_SHIFT = 5

_STRUCT = struct.Struct("<H5HiIB")
_MAX_CHUNK = 4 * WIRE_LEN
"""Bytes without a delimiter beyond this are garbage: drop them rather than buffer forever."""


def _crc8_table(poly: int = 0x07) -> tuple[int, ...]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = ((c << 1) ^ poly) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return tuple(table)


_CRC8 = _crc8_table()


def crc8(data: bytes | bytearray | memoryview) -> int:
    """CRC-8 (poly 0x07, init 0; "CRC-8/SMBUS", check value 0xF4 for b"123456789").

    The same as avr-libc's ``_crc8_ccitt_update``. x^8+x^2+x+1 has (x+1) as a factor, so every
    odd number of flipped bits and every burst up to 8 bits is caught.
    """
    c = 0
    t = _CRC8
    for b in data:
        c = t[c ^ b]
    return c


def cobs_encode(data: bytes) -> bytes:
    """Consistent Overhead Byte Stuffing (Cheshire & Baker 1999); no 0x00 in the output."""
    out = bytearray(b"\x00")
    code_at = 0
    code = 1
    for byte in data:
        if byte == 0:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
            continue
        out.append(byte)
        code += 1
        if code == 0xFF:
            out[code_at] = code
            code_at = len(out)
            out.append(0)
            code = 1
    out[code_at] = code
    return bytes(out)


def cobs_decode(data: bytes) -> bytes | None:
    """Inverse of :func:`cobs_encode`; None if ``data`` is not a valid COBS block."""
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0:
            return None
        j = i + code
        if j > n:
            return None
        out += data[i + 1 : j]
        if code < 0xFF and j < n:
            out.append(0)
        i = j
    return bytes(out)


@dataclass(frozen=True)
class Sample:
    """One decoded frame."""

    seq: int
    fsr: tuple[int, ...]
    hx711_raw: int
    t_us: int
    flags: int

    @property
    def hx_fresh(self) -> bool:
        return bool(self.flags & FLAG_HX_FRESH)

    @property
    def hx_absent(self) -> bool:
        return bool(self.flags & FLAG_HX_ABSENT)

    @property
    def overrun(self) -> bool:
        return bool(self.flags & FLAG_OVERRUN)


def encode_frame(
    seq: int, fsr: tuple[int, ...] | list[int], hx711_raw: int, t_us: int, flags: int = 0
) -> bytes:
    """The exact bytes fsr_stream sends for one sample (COBS + 0x00), as the firmware does."""
    body = _STRUCT.pack(
        seq & 0xFFFF,
        *[int(c) & 0xFFFF for c in fsr],
        int(hx711_raw),
        t_us & 0xFFFFFFFF,
        (flags & 0x1F) | (PROTOCOL_VERSION << VERSION_SHIFT),
    )
    return cobs_encode(body + bytes((crc8(body),))) + b"\x00"


@dataclass
class ParserStats:
    """Fault counters; ``line()`` is the one-line report."""

    frames: int = 0
    bad_crc: int = 0
    bad_frames: int = 0
    """Delimited chunks that are not valid COBS, or decode to the wrong length or version."""
    garbage_bytes: int = 0
    """Bytes thrown away outside valid frames (bad frames included)."""
    dropped: int = 0
    """Sequence numbers never received intact (lost on the line, or dropped as corrupt)."""
    gaps: int = 0
    resyncs: int = 0
    """The sequence jumped backwards, or the device clock did (device reset, or a duplicate)."""
    overruns: int = 0
    sync_bytes: int = 0
    """The partial frame before the first delimiter after connecting: expected, not a fault."""

    @property
    def faults(self) -> int:
        return self.bad_crc + self.bad_frames + self.gaps + self.resyncs

    def line(self) -> str:
        return (
            f"{self.frames} frames, {self.dropped} dropped in {self.gaps} gaps, "
            f"{self.bad_crc} bad checksums, {self.bad_frames} bad frames, "
            f"{self.garbage_bytes} garbage bytes, {self.resyncs} resyncs, "
            f"{self.overruns} overruns"
        )


class FrameParser:
    """Incremental fsr_stream decoder: ``feed(bytes) -> list[Sample]``; never raises on input."""

    def __init__(self) -> None:
        self._buf = b""
        self._synced = False
        self._last_seq: int | None = None
        self._last_t_us = 0
        self.stats = ParserStats()

    def feed(self, data: bytes | bytearray) -> list[Sample]:
        buf = self._buf + bytes(data) if self._buf else bytes(data)
        parts = buf.split(b"\x00")
        tail = parts.pop()
        if len(tail) > _MAX_CHUNK:
            self.stats.garbage_bytes += len(tail)
            tail = b""
        self._buf = tail
        out: list[Sample] = []
        st = self.stats
        unpack = _STRUCT.unpack
        table = _CRC8
        for part in parts:
            if not self._synced:
                self._synced = True
                st.sync_bytes += len(part)
                continue
            if not part:
                st.garbage_bytes += 1  # a stray delimiter
                continue
            if len(part) != FRAME_LEN + 1:
                st.bad_frames += 1
                st.garbage_bytes += len(part) + 1
                continue
            body = cobs_decode(part)
            if body is None or len(body) != FRAME_LEN:
                st.bad_frames += 1
                st.garbage_bytes += len(part) + 1
                continue
            c = 0
            for b in body:
                c = table[c ^ b]
            if c != 0:  # CRC over payload + its CRC is 0 for this (non-reflected) CRC
                st.bad_crc += 1
                st.garbage_bytes += len(part) + 1
                continue
            seq, f0, f1, f2, f3, f4, hx, t_us, flags = unpack(body[:-1])
            if flags >> VERSION_SHIFT != PROTOCOL_VERSION:
                st.bad_frames += 1
                st.garbage_bytes += len(part) + 1
                continue
            last = self._last_seq
            if last is not None and seq != (last + 1) & 0xFFFF:
                gap = (seq - last - 1) & 0xFFFF
                # A reset restarts micros() as well as seq: after > 32.8 s of uptime the seq
                # jump alone reads as a forward gap of up to 65535 "dropped" frames.
                clock_back = (t_us - self._last_t_us) & 0xFFFFFFFF >= 0x80000000
                if gap < 0x8000 and not clock_back:
                    st.gaps += 1
                    st.dropped += gap
                else:
                    st.resyncs += 1
            self._last_seq = seq
            self._last_t_us = t_us
            if flags & FLAG_OVERRUN:
                st.overruns += 1
            st.frames += 1
            out.append(Sample(seq, (f0, f1, f2, f3, f4), hx, t_us, flags))
        return out


__all__ = [
    "FLAG_HX_ABSENT",
    "FLAG_HX_FRESH",
    "FLAG_OVERRUN",
    "FRAME_LEN",
    "N_FSR",
    "WIRE_LEN",
    "FrameParser",
    "ParserStats",
    "Sample",
    "cobs_decode",
    "cobs_encode",
    "crc8",
    "encode_frame",
]

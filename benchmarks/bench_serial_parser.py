"""fsr_stream parser throughput (frames/s) against the rate the firmware sends (1000 frames/s).

    .venv/bin/python benchmarks/bench_serial_parser.py [--frames 200000]

Two figures: the bare parser (``FrameParser.feed`` on 4 KiB reads, what ``in_waiting`` hands
over at a time), and the whole backend read path (``ArduinoFsrRig.read_fsr`` + ``read_force``:
parse, stamp, build FsrFrame/ForceSample) over an in-memory port. The ratio to the firmware's
rate is the headroom a control loop has.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from graspctl.rig.serial import ArduinoFsrRig, FrameParser, encode_frame
from graspctl.rig.serial.protocol import FLAG_HX_FRESH

FIRMWARE_HZ = 1000.0


def make_stream(n: int, seed: int = 0) -> bytes:
    rng = np.random.default_rng(seed)
    counts = rng.integers(0, 1024, size=(n, 5))
    raw = rng.integers(-(1 << 23), 1 << 23, size=n)
    return b"\x00" + b"".join(
        encode_frame(
            i, counts[i].tolist(), int(raw[i]), i * 1000, FLAG_HX_FRESH if i % 12 == 0 else 0
        )
        for i in range(n)
    )


class MemoryPort:
    """Just enough of a pyserial Serial for ArduinoFsrRig: hands out ``chunk`` bytes a read."""

    def __init__(self, data: bytes, chunk: int) -> None:
        self.data, self.pos, self.chunk = data, 0, chunk

    @property
    def in_waiting(self) -> int:
        return min(self.chunk, len(self.data) - self.pos)

    def read(self, n: int) -> bytes:
        out = self.data[self.pos : self.pos + n]
        self.pos += len(out)
        return out

    def reset_input_buffer(self) -> None:
        pass

    def close(self) -> None:
        pass


def bench_parser(stream: bytes, chunk: int) -> tuple[float, int]:
    p = FrameParser()
    t0 = time.perf_counter()
    n = 0
    for i in range(0, len(stream), chunk):
        n += len(p.feed(stream[i : i + chunk]))
    return n / (time.perf_counter() - t0), n


def bench_backend(stream: bytes, chunk: int) -> tuple[float, int]:
    port = MemoryPort(stream, chunk)
    rig = ArduinoFsrRig("mem://", serial_factory=lambda *a, **k: port, timeout_s=60.0)
    rig.connect()
    n = len(rig.read_fsr())
    t0 = time.perf_counter()
    while port.pos < len(stream):
        n += len(rig.read_fsr())
        rig.read_force()
    return n / (time.perf_counter() - t0), n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--chunk", type=int, default=4096)
    args = ap.parse_args()
    stream = make_stream(args.frames)
    print(f"{args.frames} frames, {len(stream)} bytes, {args.chunk}-byte reads")
    for name, fn in (("parser", bench_parser), ("backend read path", bench_backend)):
        best = max(fn(stream, args.chunk)[0] for _ in range(3))
        print(
            f"{name:18s} {best:12,.0f} frames/s = {best / FIRMWARE_HZ:6.0f} x the firmware's "
            f"{FIRMWARE_HZ:g} frames/s"
        )


if __name__ == "__main__":
    main()

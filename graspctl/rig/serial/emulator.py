"""Device emulators that speak the exact bytes of the real hardware into a pty (tests, demos).

``FirmwareEmulator`` plays fsr_stream; ``GaugeEmulator`` plays a Mark-10 style gauge. Each runs
in a thread and writes into the *master* end of ``os.openpty()``; the code under test opens the
slave's path (``os.ttyname(slave)``) through pyserial like a real port. Writes are non-blocking
and frames that do not fit are lost, as on a real UART whose host stopped reading, so a slow
reader sees sequence gaps, not a stalled device.

The sketch itself runs, cycle-accurate, on a simulated ATmega328P (firmware/simavr, tests in
tests/firmware): that is where its timing, channel order, HX711 protocol and reset behaviour
are tested. ``FirmwareEmulator`` stays for what the simulated chip does not do: a *faulty
line* between a good chip and the host (bit flips that fail the CRC, frames lost in the USB
bridge, garbage bytes), which the simulated chip's pty never has, plus a silent device and a
port that vanishes mid-run, all injected on purpose, counted, and testable without an AVR
toolchain.
"""

from __future__ import annotations

import contextlib
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from graspctl.rig.serial.protocol import FLAG_HX_ABSENT, FLAG_HX_FRESH, encode_frame


@dataclass
class EmulatorFaults:
    corrupt_every: int = 0
    """Flip a payload bit in every n-th frame (0: never)."""
    skip_every: int = 0
    """Leave out every n-th frame (a sequence gap)."""
    garbage_every: int = 0
    """Send 7 random bytes before every n-th frame."""
    close_after: int | None = None
    """Close the master after this many frames: the port vanishes."""
    silent: bool = False
    """Send nothing at all (a device that never answers)."""
    hx_absent: bool = False


class FirmwareEmulator:
    """fsr_stream at ``rate_hz`` with the load cell at ``hx_rate_hz``.

    ``force_fn(t_s) -> (fsr counts tuple[5], hx711 raw)`` gives the signal; default: a slow
    triangle on every pad.
    """

    def __init__(
        self,
        master_fd: int,
        *,
        rate_hz: float = 1000.0,
        hx_rate_hz: float = 80.0,
        faults: EmulatorFaults | None = None,
        signal: Callable[[float], tuple[tuple[int, ...], int]] | None = None,
        burst: int = 10,
        seed: int = 0,
    ) -> None:
        self.fd = master_fd
        self.rate_hz = rate_hz
        self.hx_period_s = 1.0 / hx_rate_hz
        self.faults = faults or EmulatorFaults()
        self.signal = signal or _triangle
        self.burst = burst
        self._rng = np.random.default_rng(seed)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="fsr-emulator", daemon=True)
        self.sent = 0
        self.lost = 0
        self.closed = False

    def start(self) -> FirmwareEmulator:
        os.set_blocking(self.fd, False)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> FirmwareEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def close_master(self) -> None:
        if not self.closed:
            self.closed = True
            with contextlib.suppress(OSError):
                os.close(self.fd)

    def _write(self, data: bytes) -> None:
        try:
            os.write(self.fd, data)
        except BlockingIOError:
            self.lost += 1
        except OSError:
            self._stop.set()

    def _run(self) -> None:
        f = self.faults
        if f.silent:
            self._stop.wait()
            return
        t_start = time.monotonic()
        seq = 0
        next_hx = self.hx_period_s
        hx_raw = 0
        n = 0
        while not self._stop.is_set():
            out = bytearray()
            for _ in range(self.burst):
                t = seq / self.rate_hz
                counts, raw = self.signal(t)
                flags = 0
                if f.hx_absent:
                    flags |= FLAG_HX_ABSENT
                elif t >= next_hx:
                    hx_raw = raw
                    flags |= FLAG_HX_FRESH
                    next_hx += self.hx_period_s
                n += 1
                frame = encode_frame(seq, counts, hx_raw, int(t * 1e6), flags)
                seq = (seq + 1) & 0xFFFF
                if f.skip_every and n % f.skip_every == 0:
                    continue
                if f.corrupt_every and n % f.corrupt_every == 0:
                    b = bytearray(frame)
                    b[5] = (b[5] ^ 0x10) or 0x01  # stay non-zero: corrupt, not a delimiter
                    frame = bytes(b)
                if f.garbage_every and n % f.garbage_every == 0:
                    out += self._rng.integers(1, 256, size=7, dtype=np.uint8).tobytes()
                out += frame
                self.sent += 1
                if f.close_after is not None and self.sent >= f.close_after:
                    break
            self._write(bytes(out))
            if f.close_after is not None and self.sent >= f.close_after:
                time.sleep(0.02)
                self.close_master()
                return
            # Pace to real time: the firmware is clocked, not free-running.
            ahead = seq / self.rate_hz - (time.monotonic() - t_start)
            if ahead > 0:
                self._stop.wait(ahead)


def _triangle(t: float) -> tuple[tuple[int, ...], int]:
    u = (t % 2.0) / 2.0
    tri = 1.0 - abs(2 * u - 1)
    c = int(100 + 800 * tri)
    return (c, c + 10, c + 20, c + 30, c + 40), int(50_000 + 400_000 * tri)


class GaugeEmulator:
    """A Mark-10 style gauge: answers each ``?`` with ``'<force> N\\r\\n'`` (or stays silent)."""

    def __init__(
        self,
        master_fd: int,
        *,
        force_fn: Callable[[float], float] | None = None,
        silent: bool = False,
        unit: str = "N",
        garbage_every: int = 0,
    ) -> None:
        self.fd = master_fd
        self.force_fn = force_fn or (lambda t: 2.0 + t)
        self.silent = silent
        self.unit = unit
        self.garbage_every = garbage_every
        self.answered = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="gauge-emulator", daemon=True)

    def start(self) -> GaugeEmulator:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def __enter__(self) -> GaugeEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        import select

        t0 = time.monotonic()
        while not self._stop.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.01)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 256)
            except OSError:
                return
            if self.silent:
                continue
            for _ in range(data.count(b"?")):
                self.answered += 1
                line = f"{self.force_fn(time.monotonic() - t0):.3f} {self.unit}\r\n".encode()
                if self.garbage_every and self.answered % self.garbage_every == 0:
                    line = b"ERR\r\n" + line
                with contextlib.suppress(OSError):
                    os.write(self.fd, line)


__all__ = ["EmulatorFaults", "FirmwareEmulator", "GaugeEmulator"]

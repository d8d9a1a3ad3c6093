"""The Arduino Nano FSR rig: fsr_stream firmware over any pyserial URL.

:class:`ArduinoFsrRig` is an :class:`~graspctl.rig.base.FsrPads` (A0..A4 = ff, mf, rf, lf, th)
and a :class:`~graspctl.rig.base.ReferenceForce` (the HX711 on the same board). It polls: every
``read_fsr``/``read_force`` drains what the port holds, decodes it, and files each frame in both
queues. No thread, no I/O in the constructor.

Faults (each counted in ``stats``, reported in one line by :meth:`ArduinoFsrRig.summary`):

- bad checksums, bad frames, garbage bytes, sequence gaps: counted, never raised;
- no valid frame for ``timeout_s``: RigError (a device that never answers, or wrong baud);
- the port vanishing (USB unplugged, pty closed): RigError.

After a fault the samples decoded before it are still returned by the next reads; only once
they are drained does the fault raise. So a run stops safely with everything it got.

Time: frames carry the Arduino's ``micros()``. FSR and HX711 samples are stamped from it, so
their relative timing is exact (what calibration pairs). It is mapped to the rig clock with the
lowest observed (arrival - device time) offset, allowed to creep 10 ms/s so the Nano's ceramic
resonator (+-0.5 %) cannot run away from the host clock.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from typing import Any

from graspctl.errors import RigError, SensorAbsentError
from graspctl.frames import FINGERS, ForceSample, FsrFrame
from graspctl.rig.base import Connection, RigClock
from graspctl.rig.serial._port import (
    SERIAL_ERRORS,
    HostClock,
    SerialFactory,
    open_port,
    read_waiting,
)
from graspctl.rig.serial.protocol import N_FSR, FrameParser, ParserStats, Sample

DEFAULT_BAUD = 1_000_000
"""Exact on a 16 MHz AVR (UBRR 1 with U2X: 0 % error); 115200 is -3.5 % off and too slow."""
HX711_COUNTS_PER_N = 43_781.5
"""A 10 kg, 2 mV/V bar cell at 5 V excitation on an HX711 at gain 128 (see
graspctl.rig.sim.loadcell). A real cell has its own factor: pass ``loadcell_counts_per_n``."""
_OFFSET_CREEP_PER_S = 0.01


class ArduinoFsrRig(Connection):
    """FSR pads + HX711 load cell from the fsr_stream sketch (see module docstring)."""

    def __init__(
        self,
        url: str,
        *,
        baud: int = DEFAULT_BAUD,
        pads: Sequence[str] = FINGERS,
        loadcell_counts_per_n: float = HX711_COUNTS_PER_N,
        timeout_s: float = 1.0,
        connect_timeout_s: float = 3.0,
        clock: RigClock | None = None,
        serial_factory: SerialFactory | None = None,
    ) -> None:
        if len(pads) > N_FSR:
            raise RigError(f"fsr_stream reads {N_FSR} pads, {len(pads)} were named")
        self.url = url
        self.baud = baud
        self._pads = tuple(pads)
        self.loadcell_counts_per_n = loadcell_counts_per_n
        self.timeout_s = timeout_s
        self.connect_timeout_s = connect_timeout_s
        """Includes the Nano's bootloader: opening the port pulses DTR, which resets it (~1.5 s)."""
        self.clock: RigClock = clock or HostClock()
        self._factory = serial_factory
        self._port: Any = None
        self.parser = FrameParser()
        self._fsr: list[FsrFrame] = []
        self._force: list[ForceSample] = []
        self._fault: RigError | None = None
        self._last_frame_ns = 0
        self._offset_ns: int | None = None
        self._offset_at_ns = 0
        self._dev_us_last: int | None = None
        self._dev_us_wraps = 0
        self._last_stamp_ns = -1
        self._hx_absent = False
        self.tare_raw = 0.0

    # ------------------------------------------------------------------------ lifecycle ---

    @property
    def stats(self) -> ParserStats:
        return self.parser.stats

    def summary(self) -> str:
        return f"{self.url}: {self.stats.line()}"

    def connect(self) -> None:
        if self._port is not None:
            return
        self._port = open_port(self.url, self.baud, "FSR Arduino", self._factory)
        self._fault = None
        try:
            self._port.reset_input_buffer()
        except SERIAL_ERRORS as e:
            self.close()
            raise RigError(f"FSR Arduino at {self.url}: {e}") from None
        t0 = self.clock.now_ns()
        self._last_frame_ns = t0
        while self.stats.frames == 0:
            self._pump(check_timeout=False)
            if self._fault is not None:
                fault, self._fault = self._fault, None
                self.close()
                raise fault
            if (self.clock.now_ns() - t0) / 1e9 > self.connect_timeout_s:
                junk = self.stats.garbage_bytes + self.stats.sync_bytes
                hint = f" ({junk} unreadable bytes: wrong baud?)" if junk else ""
                self.close()
                raise RigError(
                    f"FSR Arduino at {self.url}: no frames within {self.connect_timeout_s:g} s"
                    f"{hint}; is fsr_stream flashed and the baud {self.baud}?"
                )
            self.clock.wait_until(self.clock.now_ns() + 2_000_000)

    def close(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            with contextlib.suppress(*SERIAL_ERRORS):
                port.close()

    # --------------------------------------------------------------------------- reading ---

    def _stamp(self, s: Sample, arrival_ns: int) -> int:
        last = self._dev_us_last
        if last is not None and s.t_us < last:
            if s.t_us < last - (1 << 31):
                self._dev_us_wraps += 1  # micros() wrapped (every 71.6 min)
            else:
                # The device restarted (micros() from ~0): its old offset would stamp every
                # new sample 1 ns after the last old one until the creep caught up (~100 s per
                # second of device uptime lost). Start the mapping afresh from this arrival.
                self._dev_us_wraps = 0
                self._offset_ns = None
        self._dev_us_last = s.t_us
        dev_ns = (s.t_us + (self._dev_us_wraps << 32)) * 1000
        seen = arrival_ns - dev_ns
        if self._offset_ns is None:
            self._offset_ns = seen
        else:
            creep = round((arrival_ns - self._offset_at_ns) * _OFFSET_CREEP_PER_S)
            self._offset_ns = min(self._offset_ns + creep, seen)
        self._offset_at_ns = arrival_ns
        stamp = max(dev_ns + self._offset_ns, self._last_stamp_ns + 1)
        self._last_stamp_ns = stamp
        return stamp

    def _pump(self, check_timeout: bool = True) -> None:
        if self._fault is not None:
            return
        if self._port is None:
            self._fault = RigError(f"FSR Arduino at {self.url} is not connected")
            return
        try:
            data = read_waiting(self._port)
        except SERIAL_ERRORS as e:
            self._fault = RigError(
                f"FSR Arduino at {self.url} vanished mid-run ({e}); kept {self.stats.line()}"
            )
            return
        now = self.clock.now_ns()
        samples = self.parser.feed(data) if data else []
        for s in samples:
            stamp = self._stamp(s, now)
            self._fsr.append(
                FsrFrame(stamp_ns=stamp, counts=dict(zip(self._pads, s.fsr, strict=False)))
            )
            self._hx_absent = s.hx_absent
            if s.hx_fresh and not s.hx_absent:
                force = (s.hx711_raw - self.tare_raw) / self.loadcell_counts_per_n
                self._force.append(ForceSample(stamp_ns=stamp, force_n=force))
        if samples:
            self._last_frame_ns = now
        elif check_timeout and (now - self._last_frame_ns) / 1e9 > self.timeout_s:
            self._fault = RigError(
                f"FSR Arduino at {self.url} stopped answering: no valid frame for "
                f"{self.timeout_s:g} s; {self.stats.line()}"
            )

    def _take(self, queue: list[Any]) -> list[Any]:
        if self._port is None and self._fault is None:
            # Closed on purpose (not a fault): reading is a mistake, whatever is still queued.
            raise RigError(f"FSR Arduino at {self.url} is not connected")
        self._pump()
        if queue:
            out = list(queue)
            queue.clear()
            return out
        if self._fault is not None:
            raise self._fault
        return []

    @property
    def pads(self) -> Sequence[str]:
        return self._pads

    def read_fsr(self) -> list[FsrFrame]:
        return self._take(self._fsr)

    def read_force(self) -> list[ForceSample]:
        out = self._take(self._force)
        if not out and self._hx_absent:
            raise SensorAbsentError(
                f"HX711 load cell on {self.url} is absent (no conversion for > 200 ms): "
                "check its DOUT/SCK wiring and power"
            )
        return out

    def tare_reference(self, samples: int = 16, timeout_s: float = 2.0) -> float:
        """Zero the load cell: mean raw of the next ``samples`` HX711 readings (unloaded)."""
        self.tare_raw = 0.0
        got: list[float] = []
        t0 = self.clock.now_ns()
        while len(got) < samples:
            got.extend(f.force_n * self.loadcell_counts_per_n for f in self.read_force())
            if (self.clock.now_ns() - t0) / 1e9 > timeout_s:
                raise RigError(
                    f"HX711 on {self.url}: {len(got)}/{samples} readings in {timeout_s:g} s"
                )
            self.clock.wait_until(self.clock.now_ns() + 5_000_000)
        self.tare_raw = sum(got[:samples]) / samples
        return self.tare_raw


__all__ = ["DEFAULT_BAUD", "HX711_COUNTS_PER_N", "ArduinoFsrRig"]

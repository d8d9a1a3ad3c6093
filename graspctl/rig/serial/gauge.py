"""A serial digital force gauge (Mark-10 style) as the calibration reference.

The gauge answers ``?`` (followed by CR) with one line holding the reading and its unit, e.g.
``4.285 N`` or ``-0.96 lbF``. :class:`SerialForceGauge` keeps one request in flight: each
``read_force`` collects the answers that arrived, and sends the next ``?`` once the previous one
was answered (or given up) and ``1 / rate_hz`` has passed. A reading is stamped midway between
its request and the read that found it.

Faults: an answer later than ``timeout_s`` is a miss; ``max_misses`` misses in a row raise
RigError (a gauge that never answers, switched off, or the wrong port). Unparseable lines are
counted. The port vanishing raises RigError.
"""

from __future__ import annotations

import contextlib
import re
from dataclasses import dataclass
from typing import Any

from graspctl.errors import RigError
from graspctl.frames import ForceSample
from graspctl.rig.base import Connection, RigClock
from graspctl.rig.serial._port import (
    SERIAL_ERRORS,
    HostClock,
    SerialFactory,
    open_port,
    read_waiting,
)

UNIT_N: dict[str, float] = {
    "n": 1.0,
    "mn": 1e-3,
    "kn": 1e3,
    "lbf": 4.4482216152605,
    "ozf": 0.27801385095378,
    "kgf": 9.80665,
    "gf": 9.80665e-3,
}
_LINE = re.compile(r"^\s*([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*([A-Za-z]+)?\s*$")


def parse_reading(line: str) -> float | None:
    """Newtons from a gauge line like ``4.285 N``; None if it is not a reading."""
    m = _LINE.match(line)
    if m is None:
        return None
    unit = (m.group(2) or "N").lower()
    scale = UNIT_N.get(unit)
    return None if scale is None else float(m.group(1)) * scale


@dataclass
class GaugeStats:
    answers: int = 0
    misses: int = 0
    bad_lines: int = 0

    def line(self) -> str:
        return f"{self.answers} readings, {self.misses} unanswered, {self.bad_lines} bad lines"


class SerialForceGauge(Connection):
    """ReferenceForce from a ``?``-polled force gauge on any pyserial URL."""

    def __init__(
        self,
        url: str,
        *,
        baud: int = 115_200,
        rate_hz: float = 50.0,
        timeout_s: float = 0.5,
        max_misses: int = 3,
        clock: RigClock | None = None,
        serial_factory: SerialFactory | None = None,
    ) -> None:
        self.url = url
        self.baud = baud
        self.period_ns = round(1e9 / rate_hz)
        self.timeout_s = timeout_s
        self.max_misses = max_misses
        self.clock: RigClock = clock or HostClock()
        self._factory = serial_factory
        self._port: Any = None
        self._buf = b""
        self._sent_ns: int | None = None
        self._last_sent_ns = -(1 << 62)
        self._misses_in_row = 0
        self._out: list[ForceSample] = []
        self._fault: RigError | None = None
        self.stats = GaugeStats()

    def connect(self) -> None:
        if self._port is not None:
            return
        self._port = open_port(self.url, self.baud, "force gauge", self._factory)
        t0 = self.clock.now_ns()
        while self.stats.answers == 0:
            self._pump()
            never_answered = self._misses_in_row >= self.max_misses
            if self._fault is not None and not never_answered:
                fault, self._fault = self._fault, None
                self.close()
                raise fault
            # A silent device: the miss count or the clock, whichever trips first, says so.
            waited_s = (self.clock.now_ns() - t0) / 1e9
            if never_answered or waited_s > self.timeout_s * self.max_misses:
                self._fault = None
                self.close()
                raise RigError(
                    f"force gauge at {self.url} does not answer '?' "
                    f"({self.stats.line()}); check port, baud {self.baud} and that it is on"
                )
            self.clock.wait_until(self.clock.now_ns() + 2_000_000)
        self._out.clear()  # the connect probe is not part of any run

    def close(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            with contextlib.suppress(*SERIAL_ERRORS):
                port.close()

    def summary(self) -> str:
        return f"{self.url}: {self.stats.line()}"

    def _pump(self) -> None:
        if self._fault is not None:
            return
        if self._port is None:
            self._fault = RigError(f"force gauge at {self.url} is not connected")
            return
        try:
            data = read_waiting(self._port)
        except SERIAL_ERRORS as e:
            self._fault = RigError(
                f"force gauge at {self.url} vanished mid-run ({e}); {self.stats.line()}"
            )
            return
        now = self.clock.now_ns()
        if data:
            self._buf += data
            *lines, self._buf = re.split(rb"[\r\n]", self._buf)
            if len(self._buf) > 256:
                self.stats.bad_lines += 1
                self._buf = b""
            for raw in lines:
                if not raw.strip():
                    continue
                value = parse_reading(raw.decode("ascii", errors="replace"))
                if value is None:
                    self.stats.bad_lines += 1
                    continue
                sent = self._sent_ns if self._sent_ns is not None else now
                self._out.append(ForceSample(stamp_ns=(sent + now) // 2, force_n=value))
                self.stats.answers += 1
                self._misses_in_row = 0
                self._sent_ns = None
        if self._sent_ns is not None and (now - self._sent_ns) / 1e9 > self.timeout_s:
            self.stats.misses += 1
            self._misses_in_row += 1
            self._sent_ns = None
            if self._misses_in_row >= self.max_misses:
                self._fault = RigError(
                    f"force gauge at {self.url} stopped answering: {self._misses_in_row} requests "
                    f"unanswered in {self.timeout_s:g} s each; {self.stats.line()}"
                )
                return
        if self._sent_ns is None and now - self._last_sent_ns >= self.period_ns:
            try:
                self._port.write(b"?\r")
            except SERIAL_ERRORS as e:
                self._fault = RigError(f"force gauge at {self.url}: write failed ({e})")
                return
            self._sent_ns = self._last_sent_ns = now

    def read_force(self) -> list[ForceSample]:
        self._pump()
        if self._out:
            out, self._out = self._out, []
            return out
        if self._fault is not None:
            raise self._fault
        return []


__all__ = ["GaugeStats", "SerialForceGauge", "parse_reading"]

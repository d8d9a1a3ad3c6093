"""Shared serial plumbing: opening a pyserial URL, non-blocking reads, the host clock."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import serial

from graspctl.errors import RigError, SensorAbsentError

SerialFactory = Callable[..., Any]
"""``serial.serial_for_url``-compatible: (url, baudrate=..., timeout=...) -> a Serial."""


class HostClock:
    """The RigClock of a real rig: host monotonic time since construction; ``wait_until`` sleeps."""

    def __init__(self) -> None:
        self._t0 = time.monotonic_ns()

    def now_ns(self) -> int:
        return time.monotonic_ns() - self._t0

    def wait_until(self, t_ns: int) -> None:
        dt = (t_ns - self.now_ns()) / 1e9
        if dt > 0:
            time.sleep(dt)


def open_port(url: str, baud: int, what: str, factory: SerialFactory | None = None) -> Any:
    """Open ``url`` non-blocking (timeout 0), translating every failure to one RigError line.

    A path that does not exist is a SensorAbsentError: the device is not plugged in.
    """
    factory = factory or serial.serial_for_url
    try:
        return factory(url, baudrate=baud, timeout=0, write_timeout=0.5)
    except FileNotFoundError:
        raise SensorAbsentError(f"{what}: no serial device at {url} (plugged in?)") from None
    except serial.SerialException as e:
        msg = str(e)
        if "No such file" in msg or "could not open port" in msg and "[Errno 2]" in msg:
            raise SensorAbsentError(f"{what}: no serial device at {url} (plugged in?)") from None
        raise RigError(f"{what}: cannot open {url}: {msg}") from None
    except (ValueError, OSError) as e:
        raise RigError(f"{what}: cannot open {url}: {e}") from None


def read_waiting(port: Any) -> bytes:
    """Everything waiting on ``port`` without blocking (b"" if nothing).

    Reads ``in_waiting`` bytes in one call: pyserial's ``readline`` costs a syscall per byte.
    With timeout 0 a vanished device (pty master closed, USB unplugged) shows up here as a
    SerialException or OSError, which the caller turns into a RigError.
    """
    n = port.in_waiting
    data: bytes = port.read(n if n > 0 else 1)
    return data


SERIAL_ERRORS: tuple[type[BaseException], ...] = (serial.SerialException, OSError)

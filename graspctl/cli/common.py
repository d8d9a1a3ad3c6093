"""Shared helpers for command modules."""

from __future__ import annotations

import enum
import functools
import math
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import typer

from graspctl.errors import GraspctlError, ProfileError

F = TypeVar("F", bound=Callable[..., Any])

MAX_SEED = 2**32 - 1
"""The largest simulator seed: the simulator seeds its generators with the seed's low 32 bits
(placement, pads, press, load cell), so 2^32 would silently rerun seed 0. Commands refuse more."""

MAX_TRIAL_S = 86_400.0
"""A day of simulated time: the longest trial length or render time a command takes. Past it is a
typo (1e300 s overflows the nanosecond clock), not an experiment."""


def check_seconds(option: str, value: float, low: float, high: float = MAX_TRIAL_S) -> float:
    """``value`` if it is a finite number of seconds in [low, high]; else one line naming
    ``option`` and the range. (typer's ``min=`` lets NaN through: NaN compares false.)"""
    if not (math.isfinite(value) and low <= value <= high):
        raise ProfileError(option, None, f"{value:g}: give seconds from {low:g} to {high:g}")
    return value


class ApproachChoice(enum.StrEnum):
    """``--approach`` of grasp and batch (graspctl.control.params.Approach, plus auto)."""

    auto = "auto"
    side = "side"
    top = "top"


class GripChoice(enum.StrEnum):
    """``--grip`` of grasp (graspctl.control.params.Grip, plus auto)."""

    auto = "auto"
    wrap = "wrap"
    tips = "tips"


def fail(err: GraspctlError) -> typer.Exit:
    """Print ``err`` as one line on stderr (one per problem for a file with several); return the
    Exit to raise."""
    for line in str(err).splitlines() or [""]:
        typer.echo(f"error: {line}", err=True)
    return typer.Exit(code=getattr(err, "exit_code", 2))


_interrupt_reported = False


def report_interrupted() -> None:
    """Say "interrupted" on stderr, once per process (a command and the entry point may both
    see the same Ctrl-C)."""
    global _interrupt_reported
    if not _interrupt_reported:
        typer.echo("interrupted", err=True)
        _interrupt_reported = True


def guarded(fn: F) -> F:
    """Decorator for command functions: GraspctlError -> one line + exit code, no traceback."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except GraspctlError as e:
            raise fail(e) from None
        except KeyboardInterrupt:
            report_interrupted()
            raise typer.Exit(code=130) from None

    return wrapper  # type: ignore[return-value]


@contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """SIGINT/SIGTERM set an event the loop checks every tick, so it can stop cleanly."""
    stop = threading.Event()

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


class CalibrationProgress:
    """Shows a first trial's simulated-pad calibration as it runs (it takes several seconds).

    Nothing is printed unless a calibration actually starts: the callback opens the status line
    on its first call. ``with CalibrationProgress(console) as progress: open_trial(...,
    on_calibration_progress=progress)``.
    """

    def __init__(self, console: Any, enabled: bool = True) -> None:
        self.console = console
        self.enabled = enabled
        self._status: Any = None
        self._pads_done = 0

    def __enter__(self) -> CalibrationProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        if self._status is not None:
            self._status.stop()
            self._status = None

    def __call__(self, p: Any) -> None:
        if not self.enabled:
            return
        if self._status is None and p.phase not in ("done", "rejected"):
            self.console.print(
                "calibrating the simulated FSR pads on the simulated press (first run only)"
            )
            self._status = self.console.status("")
            self._status.start()
        if p.phase == "done":
            self._pads_done += 1
        if self._status is not None:
            self._status.update(
                f"pad {p.pad.upper()} ({self._pads_done}/5 done): {p.phase}, {p.force_n:5.1f} N"
            )

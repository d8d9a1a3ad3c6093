"""Bounds for tests that feed hostile input to the profile loader: wall time and Python memory."""

from __future__ import annotations

import signal
import tracemalloc
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class TookTooLong(Exception):
    pass


@contextmanager
def bounded(seconds: float = 60.0, megabytes: float | None = 64.0) -> Iterator[None]:
    """Fail if the body runs past ``seconds`` (a hang, interrupted by SIGALRM) or its Python
    allocations peak above ``megabytes`` (tracemalloc; None: time only, for bodies that import
    heavy modules, which tracemalloc slows many times over). The limits are generous: a case
    that reads a profile takes milliseconds, yet a test machine shared by many jobs may run it
    100x slower; only a hang or a blow-up comes near them."""

    def on_alarm(signum: int, frame: FrameType | None) -> None:
        raise TookTooLong(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    tracing = tracemalloc.is_tracing()
    if megabytes is not None and not tracing:
        tracemalloc.start()
    tracemalloc.reset_peak()
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        _, peak = tracemalloc.get_traced_memory()
        if megabytes is not None and not tracing:
            tracemalloc.stop()
    if megabytes is not None:
        assert peak < megabytes * 2**20, f"peak Python allocation {peak / 2**20:.0f} MB"

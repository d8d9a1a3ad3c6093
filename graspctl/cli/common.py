"""Shared helpers for command modules."""

from __future__ import annotations

import functools
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import typer

from graspctl.errors import GraspctlError

F = TypeVar("F", bound=Callable[..., Any])


def fail(err: GraspctlError) -> typer.Exit:
    """Print ``err`` as one line on stderr; return the Exit to raise."""
    typer.echo(f"error: {err}", err=True)
    return typer.Exit(code=getattr(err, "exit_code", 2))


def guarded(fn: F) -> F:
    """Decorator for command functions: GraspctlError -> one line + exit code, no traceback."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except GraspctlError as e:
            raise fail(e) from None
        except KeyboardInterrupt:
            typer.echo("interrupted", err=True)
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

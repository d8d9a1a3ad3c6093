"""Running a batch's trials on this machine: in this process, or in worker processes.

Workers are *spawned* (fresh interpreters), never forked: MuJoCo is not fork-safe once imported,
and a fork would also copy this process's signal handlers and threads. Each worker imports the
simulator once and runs trial after trial.

Stopping: ``stop`` (set by the CLI's SIGINT/SIGTERM handler) is relayed to every worker through
one shared event; a worker's running trial sees it at its next tick and aborts cleanly (arm
stopped, log closed as "aborted"), queued trials are cancelled, and the batch returns with what
finished. A terminal's Ctrl-C also reaches the workers themselves (same process group): they
take it as the same stop request rather than dying mid-trial.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from graspctl.batch.execute import TrialJob, execute_trial
from graspctl.errors import GraspctlError

RowCallback = Callable[[TrialJob, dict[str, Any]], None]
"""Called in the calling thread with each finished trial's job and result line (an interrupted
trial's too: it has reason "interrupted"; a trial that could not run has only ``error``)."""

POLL_S = 0.2  # how often the pool loop looks at ``stop`` while waiting for trials


def run_guarded(job: TrialJob, stop: threading.Event) -> dict[str, Any]:
    """:func:`execute_trial`, a user-facing error as an ``{"error": ...}`` line (errors with
    custom constructors do not survive the trip back from another process)."""
    try:
        return execute_trial(job, stop)
    except GraspctlError as e:
        return {"error": str(e)}


def run_in_process(jobs: Sequence[TrialJob], stop: threading.Event, on_row: RowCallback) -> None:
    """One trial after another, here (``--workers 1``: no start-up cost, as before)."""
    for job in jobs:
        if stop.is_set():
            return
        on_row(job, run_guarded(job, stop))


# Worker side ---------------------------------------------------------------------------------

_worker_stop: threading.Event | None = None


def _init_worker(shared_stop: Any) -> None:
    """Pool initializer: a local stop event fed by the shared one and by the worker's SIGINT."""
    global _worker_stop
    local = threading.Event()
    _worker_stop = local

    def relay() -> None:
        shared_stop.wait()
        local.set()

    threading.Thread(target=relay, name="batch-stop-relay", daemon=True).start()
    # SIGINT only: SIGTERM stays fatal, the pool's own way to end a worker it has given up on.
    signal.signal(signal.SIGINT, lambda signum, frame: local.set())


def _pool_task(job: TrialJob) -> dict[str, Any] | None:
    stop = _worker_stop or threading.Event()
    if stop.is_set():
        return None  # queued before the stop: never started, nothing to report
    return run_guarded(job, stop)


# Parent side ---------------------------------------------------------------------------------


def run_in_pool(
    jobs: Sequence[TrialJob], workers: int, stop: threading.Event, on_row: RowCallback
) -> None:
    """The trials over ``workers`` spawned processes; rows arrive as trials finish."""
    if not jobs:
        return
    ctx = multiprocessing.get_context("spawn")
    shared_stop = ctx.Event()
    pool = ProcessPoolExecutor(
        max_workers=max(1, min(workers, len(jobs))),
        mp_context=ctx,
        initializer=_init_worker,
        initargs=(shared_stop,),
    )
    pending: dict[Future[dict[str, Any] | None], TrialJob] = {}
    try:
        pending = {pool.submit(_pool_task, job): job for job in jobs}
        while pending:
            done, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            if stop.is_set() and not shared_stop.is_set():
                shared_stop.set()
                for fut in pending:
                    fut.cancel()  # not yet started: dropped; running: they abort themselves
            for fut in done:
                job = pending.pop(fut)
                if fut.cancelled():
                    continue
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    if stop.is_set():
                        return  # a worker hit by Ctrl-C while it was still starting up
                    raise GraspctlError(
                        "a batch worker process died unexpectedly; the trials that finished "
                        "are kept (rerun with --resume to finish the batch)"
                    ) from None
                if row is not None:
                    on_row(job, row)
    finally:
        shared_stop.set()  # whatever ends the loop (an error, a second Ctrl-C): stop them all
        pool.shutdown(wait=True, cancel_futures=True)


__all__ = ["RowCallback", "run_guarded", "run_in_pool", "run_in_process"]

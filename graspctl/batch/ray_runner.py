"""Running a batch's trials as Ray tasks, on a cluster beyond this machine (optional extra).

Each trial is one task needing one CPU. A task writes its log to its own node's temporary
folder, scores the slip detector there, and returns the result line with the log's bytes; the
driver writes the log into the output folder, so ``--out-dir`` looks the same as a local run's.
The calibration travels inside the job (:class:`~graspctl.batch.execute.TrialJob`), so every
node runs with the fit this machine made.

``--ray`` takes ``auto`` (``$RAY_ADDRESS``, else a cluster started on this machine with
``ray start``, else a private one started here), ``local`` (always a private one here, on the
loopback interface, with ``--workers`` CPUs and no dashboard), or a cluster address
(``HOST:6379``, or ``ray://HOST:10001`` through Ray Client). See docs/batch.md.
"""

from __future__ import annotations

import logging
import os
import tempfile
import threading
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from graspctl.batch.execute import TrialJob
from graspctl.batch.local import POLL_S, RowCallback, run_guarded
from graspctl.errors import GraspctlError

INSTALL_HINT = "pip install 'graspctl[ray]'"
LOCAL_OBJECT_STORE_BYTES = 256 * 1024 * 1024
"""A private local cluster's object store: logs pass through it one at a time (a few MB), and
Ray's default (30 % of memory in /dev/shm) is a lot to take on a shared machine."""


def ray_trial(job: TrialJob) -> tuple[dict[str, Any], bytes | None]:
    """The Ray task: the trial on this node, its log's bytes shipped back with its line."""
    stop = threading.Event()  # a cancelled task gets KeyboardInterrupt; the loop handles it
    if job.log_path is None:
        return run_guarded(job, stop), None
    with tempfile.TemporaryDirectory(prefix="graspctl-batch-") as tmp:
        local_log = Path(tmp) / job.log_path.name
        row = run_guarded(replace(job, log_path=local_log), stop)
        data = local_log.read_bytes() if local_log.is_file() else None
    return row, data


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise GraspctlError(f"--ray needs Ray, an optional extra: {INSTALL_HINT}") from None
    return ray


def connect(address: str, num_cpus: int) -> Callable[[], None]:
    """Join or start the cluster ``address`` names; returns what to call when done."""
    ray = _import_ray()
    if ray.is_initialized():  # the caller's own session (tests, a notebook): use it, keep it
        return lambda: None
    quiet: dict[str, Any] = {"log_to_driver": False, "logging_level": logging.WARNING}

    def start_local() -> None:
        kwargs: dict[str, Any] = {
            "address": "local",
            "num_cpus": num_cpus,
            "include_dashboard": False,
            "object_store_memory": LOCAL_OBJECT_STORE_BYTES,
            "_node_ip_address": "127.0.0.1",
            **quiet,
        }
        # Ray gives its raylet a fixed 30 s to register; a heavily loaded machine can miss that
        # once (seen at load average 10 on 2 cores). One more try, then a one-line error.
        for attempt in (1, 2):
            try:
                ray.init(**kwargs)
                return
            except Exception as e:  # noqa: BLE001 - Ray raises a bare Exception on this timeout
                ray.shutdown()
                if attempt == 2:
                    raise RuntimeError(str(e)) from None

    try:
        if address == "local":
            start_local()
        elif address == "auto":
            env = os.environ.get("RAY_ADDRESS")
            try:
                ray.init(address=env or "auto", **quiet)
            except ConnectionError:
                if env:
                    raise
                start_local()
        else:
            ray.init(address=address, **quiet)
    except (ConnectionError, ValueError, RuntimeError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise GraspctlError(f"--ray {address}: cannot reach a Ray cluster: {first}") from None
    return ray.shutdown  # type: ignore[no-any-return]


def run_on_ray(
    jobs: Sequence[TrialJob],
    stop: threading.Event,
    on_row: RowCallback,
    address: str = "auto",
    num_cpus: int = 2,
) -> None:
    """Every trial as a task on the cluster; rows (and logs) arrive as tasks finish."""
    if not jobs:
        return
    ray = _import_ray()
    disconnect = connect(address, num_cpus)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(ray_trial)
        refs: dict[Any, TrialJob] = {remote.remote(job): job for job in jobs}
        cancelled = False
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1, timeout=POLL_S)
            if stop.is_set() and not cancelled:
                cancelled = True
                for ref in refs:
                    ray.cancel(ref)  # queued: dropped; running: interrupted, aborts cleanly
            for ref in ready:
                job = refs.pop(ref)
                try:
                    row, data = ray.get(ref)
                except (ray.exceptions.TaskCancelledError, ray.exceptions.RayTaskError):
                    if cancelled:
                        continue
                    raise  # an exception inside the trial: a bug, with its traceback
                except ray.exceptions.RayError as e:
                    if cancelled:
                        continue
                    # The cluster lost the task (its worker was killed: out of memory, a node
                    # gone): one line; the trials that finished are kept.
                    first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
                    raise GraspctlError(
                        f"Ray lost the trial {job.spec.object_label} s{job.spec.seed}: {first} "
                        "(finished trials are kept; rerun with --resume)"
                    ) from None
                if data is not None and job.log_path is not None:
                    job.log_path.parent.mkdir(parents=True, exist_ok=True)
                    job.log_path.write_bytes(data)
                on_row(job, row)
    finally:
        disconnect()


__all__ = ["connect", "ray_trial", "run_on_ray"]

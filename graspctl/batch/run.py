"""A whole batch: plan in, trials out to a runner (here, worker processes, or Ray), results kept.

:func:`run_batch` turns :class:`~graspctl.batch.plan.TrialSpec` s into jobs (the rig profile
with the trial's sweep setting applied, the calibration made once), skips what ``--resume``
finds already done, hands the rest to a runner, and writes each finished trial's line to
``results.jsonl`` the moment it arrives. A trial stopped by Ctrl-C is no result: its partial
log is removed and it reruns on ``--resume``. The summary is written at the end, interrupted
or not, over every planned trial that has a line.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from graspctl.batch.execute import INTERRUPTED, TrialJob, calibration_file
from graspctl.batch.plan import TrialSpec, override_profile, row_key
from graspctl.batch.results import RESULTS_FILE, ResultsWriter, read_results, write_summary
from graspctl.errors import GraspctlError, ProfileError
from graspctl.profiles import RigProfile


def available_cores() -> int:
    """CPUs this process may run on (an affinity mask or a container's cpuset counts)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class BatchOptions:
    out_dir: Path | None = None
    resume: bool = False
    calibration_dir: Path | None = None
    workers: int = 1
    ray_address: str | None = None
    """``None``: run here (``workers`` processes); else ``auto``, ``local`` or an address."""
    score_slip: bool = True


@dataclass
class BatchRun:
    rows: list[dict[str, Any]]
    """Every planned trial that has a result, in plan order (resumed ones included)."""
    ran: int
    skipped: int
    interrupted: bool
    summary: dict[str, Any] | None = None
    warnings: list[str] = field(default_factory=list)


def build_jobs(
    specs: Sequence[TrialSpec], base: RigProfile, options: BatchOptions
) -> list[TrialJob]:
    """One job per spec: its setting applied to ``base``; the calibration made once per pad seed."""
    # Keyed by the setting's JSON: a mapping value (--set 'hand.tips_tip_stop={ff: true}') is
    # a dict, which a dict key cannot hold.
    profiles: dict[str, RigProfile] = {}
    calibrations: dict[tuple[str, int], bytes] = {}
    jobs: list[TrialJob] = []
    for spec in specs:
        key = json.dumps(spec.setting, sort_keys=True)
        profile = profiles.get(key)
        if profile is None:
            profile = profiles[key] = override_profile(base, spec.setting)
        ident = (profile.name, profile.sim.pad_seed)
        if ident not in calibrations:
            calibrations[ident] = calibration_file(profile, options.calibration_dir).read_bytes()
        log = options.out_dir / spec.log_relpath() if options.out_dir is not None else None
        jobs.append(TrialJob(spec, profile, calibrations[ident], log, options.score_slip))
    return jobs


def previous_results(
    out_dir: Path | None, resume: bool
) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """The results already in ``out_dir`` by trial key (``--resume``); refuses to mix runs."""
    if out_dir is None:
        if resume:
            raise ProfileError("--resume", None, "needs --out-dir, the folder of the run to resume")
        return {}, []
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ProfileError(
            "--out-dir", None, f"{out_dir}: cannot create: {e.strerror or e}"
        ) from None
    path = out_dir / RESULTS_FILE
    rows, warnings = read_results(path)
    if rows and not resume:
        raise ProfileError(
            str(path),
            None,
            f"already holds {len(rows)} trial results; pass --resume to continue that batch, "
            "or choose another --out-dir",
        )
    done: dict[str, dict[str, Any]] = {}
    for r in rows:
        key = row_key(r)
        if key is not None and "outcome" in r:
            done[key] = r
    return done, warnings


def run_batch(
    specs: Sequence[TrialSpec],
    base_profile: RigProfile,
    options: BatchOptions,
    stop: threading.Event,
    on_result: Callable[[dict[str, Any]], None] | None = None,
    on_start: Callable[[int, int], None] | None = None,
) -> BatchRun:
    """Run the batch. ``on_start(to_run, skipped)`` once the plan is known (progress bars);
    ``on_result(row)`` after each finished trial."""
    done, warnings = previous_results(options.out_dir, options.resume)
    todo = [s for s in specs if s.key() not in done]
    skipped = len(specs) - len(todo)
    jobs = build_jobs(todo, base_profile, options)
    if on_start is not None:
        on_start(len(jobs), skipped)
    results: dict[str, dict[str, Any]] = {s.key(): done[s.key()] for s in specs if s.key() in done}
    errors: list[str] = []
    ran = 0
    writer = ResultsWriter(options.out_dir / RESULTS_FILE) if options.out_dir else None

    def on_row(job: TrialJob, row: dict[str, Any]) -> None:
        nonlocal ran
        if "error" in row:
            errors.append(str(row["error"]))
            stop.set()  # a trial that cannot run: the others would fail alike
            return
        if row.get("reason") == INTERRUPTED:
            if job.log_path is not None:
                job.log_path.unlink(missing_ok=True)  # half a trial: it reruns on --resume
            return
        if job.log_path is not None and options.out_dir is not None:
            row["log"] = job.log_path.relative_to(options.out_dir).as_posix()
        else:
            row["log"] = None
        if writer is not None:
            writer.write(row)
        results[job.spec.key()] = row
        ran += 1
        if on_result is not None:
            on_result(row)

    if writer is not None:
        writer.__enter__()
    try:
        if options.ray_address is not None:
            from graspctl.batch.ray_runner import run_on_ray

            run_on_ray(jobs, stop, on_row, options.ray_address, num_cpus=options.workers)
        elif options.workers > 1 and len(jobs) > 1:
            from graspctl.batch.local import run_in_pool

            run_in_pool(jobs, options.workers, stop, on_row)
        else:
            from graspctl.batch.local import run_in_process

            run_in_process(jobs, stop, on_row)
    except GraspctlError:
        # The runner gave up (a worker died, the cluster lost a task): the summary still covers
        # the trials that finished, so an interrupted big batch is not thrown away.
        if options.out_dir is not None:
            write_summary(options.out_dir, [results[s.key()] for s in specs if s.key() in results])
        raise
    finally:
        if writer is not None:
            writer.__exit__(None, None, None)
    rows = [results[s.key()] for s in specs if s.key() in results]
    run = BatchRun(rows, ran, skipped, interrupted=stop.is_set() and not errors, warnings=warnings)
    if options.out_dir is not None:
        run.summary = write_summary(options.out_dir, rows)
    if errors:
        raise GraspctlError(errors[0])
    return run


__all__ = ["BatchOptions", "BatchRun", "available_cores", "build_jobs", "run_batch"]

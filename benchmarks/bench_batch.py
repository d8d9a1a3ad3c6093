"""Batch throughput: trials per minute with 1 worker, 2 worker processes, and a local Ray cluster.

The same trials (objects x seeds, same settings) run four times in one go: 1 worker (in this
process, as before), 2 spawned workers, Ray tasks on a private local cluster with 2 CPUs, and 1
worker again (the baseline is the mean of the two 1-worker runs, which bracket the others
against load drift on a shared machine). Each run's wall time includes its start-up: spawning
and importing the workers, or starting Ray; that is what a user waits for on a small batch.
A long batch settles at the steady-state rate (results after each worker's first one), also
printed. Ratios against 1 worker (targets: 2 workers >= 1.8x, Ray >= 1.6x on 2 cores), the
load average before each run, and whether all runs gave identical results.

Run: nice -n 10 .venv/bin/python benchmarks/bench_batch.py [--objects a,b] [--seeds 11-13]
     [--max-duration 6] [--no-ray]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from graspctl.batch.plan import plan_trials
from graspctl.batch.run import BatchOptions, available_cores, run_batch
from graspctl.profiles import load_rig


def one_run(
    label: str, specs: list[Any], out: Path, workers: int, ray: str | None
) -> tuple[float, float, list[dict[str, Any]]]:
    """Whole-batch trials/min (start-up included) and steady-state trials/min (between the
    first result of each worker and the last result: the rate a long batch settles at)."""
    load = os.getloadavg()[0]
    stamps: list[float] = []
    t0 = time.perf_counter()
    opts = BatchOptions(out_dir=out, workers=workers, ray_address=ray)
    run = run_batch(specs, load_rig("sim"), opts, threading.Event(),
                    on_result=lambda row: stamps.append(time.perf_counter()))  # fmt: skip
    wall = time.perf_counter() - t0
    rate = 60 * len(run.rows) / wall
    k = workers  # results before stamps[k - 1] include each worker's start-up
    steady = 60 * (len(stamps) - k) / (stamps[-1] - stamps[k - 1])
    print(f"{label:>10}: {len(run.rows)} trials in {wall:6.1f} s = {rate:5.2f} trials/min; "
          f"steady state {steady:5.2f} trials/min; first result after {stamps[0] - t0:5.1f} s "
          f"(load avg before: {load:.1f})", flush=True)  # fmt: skip
    return rate, steady, run.rows


def comparable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", default="bottle,apple,tuna_can")
    ap.add_argument("--seeds", default="11-12")
    ap.add_argument("--max-duration", type=float, default=6.0,
                    help="simulated seconds per trial (None: full trials)")  # fmt: skip
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    lo, _, hi = args.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    specs = plan_trials("sim", args.objects.split(","), seeds, [()], args.max_duration)
    print(f"{len(specs)} trials ({args.objects} x seeds {args.seeds}, "
          f"{args.max_duration} s simulated each); cores available: {available_cores()}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        r1a, s1a, rows1 = one_run("1 worker", specs, d / "w1a", 1, None)
        r2, s2, rows2 = one_run("2 workers", specs, d / "w2", 2, None)
        ray_rates, rows_ray = None, None
        if not args.no_ray:
            r_ray, s_ray, rows_ray = one_run("ray local", specs, d / "ray", 2, "local")
            ray_rates = (r_ray, s_ray)
        r1b, s1b, _ = one_run("1 worker", specs, d / "w1b", 1, None)
    base, sbase = (r1a + r1b) / 2, (s1a + s1b) / 2
    print(f"2 workers / 1 worker: {r2 / base:.2f}x whole batch, {s2 / sbase:.2f}x steady state "
          "(target >= 1.8x)")  # fmt: skip
    if ray_rates is not None:
        print(f"ray local / 1 worker: {ray_rates[0] / base:.2f}x whole batch, "
              f"{ray_rates[1] / sbase:.2f}x steady state (target >= 1.6x)")  # fmt: skip
    same = comparable(rows1) == comparable(rows2) and (
        rows_ray is None or comparable(rows1) == comparable(rows_ray)
    )
    print(f"identical results across runs: {'yes' if same else 'NO'}")


if __name__ == "__main__":  # spawned workers import this module: run only in the parent
    main()

"""Control loop speed with logging on, and tick jitter under --realtime.

1. The full simulated bottle trial with the MCAP recorder on against the same trial (same seed)
   with no recorder, alternated so both see the same machine load; prints the ratio of medians
   (target <= 1.05x).
2. A realtime-paced trial: per-tick wall-clock lateness against the 100 Hz schedule
   (target p99 <= 1 ms).

Run: .venv/bin/python benchmarks/bench_trial.py [--repeats 3] [--realtime-s 5]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from graspctl.session import TrialSetup, open_trial

CPU_S: list[float] = []


def one(setup: TrialSetup) -> float:
    """Wall time of the trial loop; its process CPU time (steadier on a shared VM) to CPU_S."""
    c0 = time.process_time()
    with open_trial(setup) as trial:
        res = trial.run()
    CPU_S.append(time.process_time() - c0)
    assert res.outcome.value == "success", res.summary()
    return res.wall_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--realtime-s", type=float, default=5.0)
    ap.add_argument("--object", default="bottle")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        cal = d / "calibration"
        base = TrialSetup(object_name=args.object, seed=0, calibration_dir=cal)
        one(base)  # warm-up: imports, calibration cache, model compile
        off: list[float] = []
        on: list[float] = []
        cpu_off: list[float] = []
        cpu_on: list[float] = []
        for i in range(args.repeats):
            off.append(one(base))
            cpu_off.append(CPU_S[-1])
            on.append(one(TrialSetup(object_name=args.object, seed=0, calibration_dir=cal,
                                     log_path=d / f"t{i}.mcap")))  # fmt: skip
            cpu_on.append(CPU_S[-1])
        m_off, m_on = statistics.median(off), statistics.median(on)
        size = (d / "t0.mcap").stat().st_size
        cpu = statistics.median(cpu_on) / statistics.median(cpu_off)
        print(
            f"trial wall time, recorder off: {m_off:.3f} s (runs {', '.join(f'{x:.3f}' for x in off)})"
        )
        print(
            f"trial wall time, recorder on : {m_on:.3f} s (runs {', '.join(f'{x:.3f}' for x in on)})"
        )
        pairs = statistics.median(b / a for a, b in zip(off, on, strict=True))
        print(
            f"ratio on/off: {m_on / m_off:.3f}x of medians, {pairs:.3f}x median of pairs "
            f"(target <= 1.05x); log {size / 1e6:.2f} MB"
        )
        print(f"process CPU time on/off (trial incl. setup): {cpu:.3f}x")

        rt = TrialSetup(object_name=args.object, seed=0, calibration_dir=cal, realtime=True,
                        log_path=d / "rt.mcap", max_duration_s=args.realtime_s)  # fmt: skip
        with open_trial(rt) as trial:
            res = trial.run()
        lat = res.tick_lateness_ms if res.tick_lateness_ms is not None else np.zeros(0)
        print(
            f"realtime pacing, {lat.size} ticks at 100 Hz with logging: lateness "
            f"p50 {np.percentile(lat, 50):.3f} ms, p99 {np.percentile(lat, 99):.3f} ms, "
            f"max {lat.max():.3f} ms   (target p99 <= 1 ms)"
        )


if __name__ == "__main__":
    main()

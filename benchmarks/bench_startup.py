"""Start-up: `graspctl --help` and `graspctl profiles list` against `python -c "import typer, rich"`.

Issue target: both within 1.5x of the bare typer+rich import, measured side by side here (the
three commands interleaved, so machine load hits them alike). Median of N runs each.

    .venv/bin/python benchmarks/bench_startup.py [--runs 15]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def _time(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=15)
    args = ap.parse_args()
    graspctl = str(BIN / "graspctl")
    cases = {
        "baseline: python -c 'import typer, rich'": [sys.executable, "-c", "import typer, rich"],
        "graspctl --help": [graspctl, "--help"],
        "graspctl profiles list": [graspctl, "profiles", "list"],
        "graspctl info --json": [graspctl, "info", "--json"],
    }
    for cmd in cases.values():  # warm the file cache and .pyc files
        _time(cmd)
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.runs):
        for name, cmd in cases.items():
            times[name].append(_time(cmd))
    base = statistics.median(next(iter(times.values())))
    print(f"{'command':45s} {'median s':>9s} {'ratio':>6s}")
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"{name:45s} {med:9.3f} {med / base:6.2f}x")
    print("target: --help and profiles list <= 1.50x the baseline")


if __name__ == "__main__":
    main()

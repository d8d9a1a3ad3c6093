"""Start-up: `graspctl --help` and `graspctl profiles list` against `python -c "import typer, rich"`.

Issue target: both within 1.5x of the bare typer+rich import, measured side by side here (the
three commands interleaved, so machine load hits them alike). Median of N runs each.

``--sim`` times what a simulated trial pays before its first tick instead: a process that opens
the simulated rig (bottle, seed 0), against the same with ``scipy.signal`` imported first, the
cost the rig paid before graspctl/rig/sim/pac_filters.py stored the PAC's filter designs (the
band-pass is compiled with numba where installed; without numba the rig imports scipy.signal
itself and the two match). Measured with that change (after b129fb8), load ~2 (a benchmark
running beside it), 5 runs: 2.71 s against 4.10 s wall (0.66x), CPU 2.66 s against 4.07 s.

    .venv/bin/python benchmarks/bench_startup.py [--runs 15] [--sim]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

BIN = Path(sys.executable).parent


def _time(cmd: list[str]) -> tuple[float, float]:
    """(wall s, CPU s) of one run. CPU time (user + sys of the child) is what start-up costs
    on an idle machine; wall time is what a user waits, and swings with the machine's load."""
    before = os.times()
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t
    after = os.times()
    cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=15)
    ap.add_argument("--sim", action="store_true", help="time opening the simulated rig instead")
    args = ap.parse_args()
    graspctl = str(BIN / "graspctl")
    open_rig = (
        "from graspctl.profiles import load_object, load_rig\n"
        "from graspctl.rig.sim import SimRig\n"
        "with SimRig(load_rig('sim'), load_object('bottle'), 0):\n"
        "    pass\n"
    )
    sim_cases = {
        "baseline: scipy.signal imported, sim rig opened": [
            sys.executable,
            "-c",
            "import scipy.signal\n" + open_rig,
        ],
        "sim rig opened": [sys.executable, "-c", open_rig],
    }
    cases = (
        sim_cases
        if args.sim
        else {
            "baseline: python -c 'import typer, rich'": [
                sys.executable,
                "-c",
                "import typer, rich",
            ],
            "graspctl --help": [graspctl, "--help"],
            "graspctl profiles list": [graspctl, "profiles", "list"],
            "graspctl info --json": [graspctl, "info", "--json"],
        }
    )
    for cmd in cases.values():  # warm the file cache and .pyc files
        _time(cmd)
    walls: dict[str, list[float]] = {k: [] for k in cases}
    cpus: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.runs):
        for name, cmd in cases.items():
            w, c = _time(cmd)
            walls[name].append(w)
            cpus[name].append(c)
    base_w = statistics.median(next(iter(walls.values())))
    base_c = statistics.median(next(iter(cpus.values())))
    print(f"{'command':45s} {'wall s':>7s} {'ratio':>6s} {'CPU s':>7s} {'ratio':>6s}")
    for name in cases:
        w, c = statistics.median(walls[name]), statistics.median(cpus[name])
        print(f"{name:45s} {w:7.3f} {w / base_w:5.2f}x {c:7.3f} {c / base_c:5.2f}x")
    if args.sim:
        print(f"median of {args.runs} interleaved runs")
    else:
        print(f"median of {args.runs} interleaved runs; target: --help and profiles list <= 1.50x")


if __name__ == "__main__":
    main()

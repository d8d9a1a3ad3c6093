"""Where the placement error makes a grasp fail: a map over the error's disc, cell by cell.

A random seed draws the operator's placement error (uniform in a disc of the object profile's
``randomise.offset_m``) together with the yaw, mass and friction, so a handful of seeds says
little about which errors fail. This benchmark puts the error on a grid over the disc instead
(``--step-mm`` apart; graspctl.rig.sim.placement.sample_placement's ``offset_xy_m``), one simulated
trial per cell with the controller as it ships. Each cell gets its own random seed for the
other draws (printed, so ``--seeds`` repeats them). A grid over the disc weighs every part of
it as the uniform draw does, so its success rate is a stratified sample of the random-seed one.
The same cells and seeds with ``--override`` give a paired comparison of two settings.

Prints one map per object: world x (towards and away from the palm, side-on; across the palm,
palm down) across, world y down, a cell ``S`` held first try, ``r`` held after a re-grasp, ``.``
not held; then the counts with 95 % Wilson intervals. docs/sensors.md ("Where the placement error
fails") has what the tuna can's grid showed. Not a test: the figures are measurements.

Usage::

    .venv/bin/python benchmarks/bench_placement.py --objects tuna_can --step-mm 6
    .venv/bin/python benchmarks/bench_placement.py --objects profiles/dev/dev_puck.yaml \\
        --seeds 1,2,3,... --override control.wrap.squeeze_deg=12
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import random
from concurrent.futures import ProcessPoolExecutor
from typing import Any

Cell = tuple[int, int]  # mm


def cells(radius_m: float, step_mm: int) -> list[Cell]:
    """Grid points (mm) inside the disc, x then y ascending."""
    r = int(math.floor(radius_m * 1e3 + 1e-9))
    n = r // step_mm
    pts = [i * step_mm for i in range(-n, n + 1)]
    lim = (radius_m * 1e3) ** 2 + 1.0  # a point on the rim counts
    return [(x, y) for x in pts for y in pts if x * x + y * y <= lim]


def _trial(job: tuple[str, Cell, int, str, Any]) -> tuple[str, Cell, int, str, bool]:
    """One trial with the placement error forced to ``cell`` (in a worker process)."""
    from graspctl.rig.sim import placement
    from graspctl.rig.sim import rig as sim_rig
    from graspctl.session import TrialSetup, open_trial

    obj, cell, seed, rig_name, rig = job
    offset = (cell[0] / 1e3, cell[1] / 1e3)
    # The rig draws its placement through this name; the forced error replaces the drawn one.
    sim_rig.sample_placement = functools.partial(  # type: ignore[assignment]
        placement.sample_placement, offset_xy_m=offset
    )
    setup = TrialSetup(rig_name=rig_name, object_name=obj, seed=seed, rig_profile=rig)
    with open_trial(setup) as trial:
        res = trial.run()
    s = res.summary()
    return obj, cell, seed, str(s["outcome"]), bool(s.get("first_try_success"))


def _map(grid: list[Cell], got: dict[Cell, tuple[str, bool]]) -> list[str]:
    xs = sorted({c[0] for c in grid})
    ys = sorted({c[1] for c in grid}, reverse=True)
    lines = ["  y\\x " + "".join(f"{x:>4d}" for x in xs)]
    for y in ys:
        row = ""
        for x in xs:
            r = got.get((x, y))
            mark = " " if r is None else ("S" if r[1] else ("r" if r[0] == "success" else "."))
            row += f"{mark:>4s}"
        lines.append(f"  {y:>4d} {row}")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--objects", default="tuna_can",
                    help="comma-separated object profiles (names or paths)")  # fmt: skip
    ap.add_argument("--step-mm", type=int, default=6, help="grid spacing (mm)")
    ap.add_argument("--seeds", help="comma-separated seeds, one per cell in the printed order "
                    "(per object), instead of random ones")  # fmt: skip
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--rig", default="sim")
    ap.add_argument(
        "--override",
        dest="settings",
        action="append",
        default=[],
        help="FIELD=VALUE on the rig profile (repeatable), as batch --set takes it",
    )
    args = ap.parse_args()
    if args.step_mm < 1:
        raise SystemExit("--step-mm: give a whole number of millimetres >= 1")

    from graspctl.batch.plan import single_setting
    from graspctl.batch.results import wilson_interval
    from graspctl.errors import GraspctlError
    from graspctl.profiles import load_object, load_rig

    objects = [o for o in args.objects.split(",") if o]
    try:
        rig = single_setting(load_rig(args.rig), args.settings) if args.settings else None
        grids = {o: cells(load_object(o).randomise.offset_m, args.step_mm) for o in objects}
    except GraspctlError as e:
        raise SystemExit(f"error: {e}") from None
    try:
        given = [int(s) for s in args.seeds.split(",")] if args.seeds else None
    except ValueError:
        raise SystemExit(
            f"error: --seeds {args.seeds!r}: give whole numbers, comma-separated"
        ) from None
    if args.settings:
        print(f"rig {args.rig} with {', '.join(args.settings)}")
    jobs: list[tuple[str, Cell, int, str, Any]] = []
    for o, grid in grids.items():
        if given is not None and len(given) < len(grid):
            raise SystemExit(f"--seeds: {len(given)} given, {o} has {len(grid)} cells")
        seeds = given or [random.SystemRandom().randrange(1000, 1_000_000) for _ in grid]
        print(
            f"{o}: {len(grid)} cells, seeds (in cell order): {','.join(map(str, seeds[: len(grid)]))}"
        )
        jobs += [(o, c, s, args.rig, rig) for c, s in zip(grid, seeds, strict=False)]

    results: dict[str, dict[Cell, tuple[str, bool]]] = {o: {} for o in objects}
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        for i, (o, cell, _seed, outcome, first) in enumerate(pool.map(_trial, jobs), 1):
            results[o][cell] = (outcome, first)
            print(f"  [{i}/{len(jobs)}] {o} {cell}: {outcome}", flush=True)

    for o in objects:
        got = results[o]
        n = len(got)
        first = sum(1 for r in got.values() if r[1])
        ok = sum(1 for r in got.values() if r[0] == "success")
        print(f"\n{o} (S first try, r after a re-grasp, . not held; mm)")
        print("\n".join(_map(grids[o], got)))
        for label, k in (("first try", first), ("with retry", ok)):
            lo, hi = wilson_interval(k, n) or (0.0, 0.0)
            print(
                f"  {label}: {k}/{n} = {100 * k / n:.0f} % (95 % CI {100 * lo:.0f}-{100 * hi:.0f} %)"
            )


if __name__ == "__main__":
    main()

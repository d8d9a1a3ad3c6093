"""Grasp quality and slip detection on random seeds: the issue-11 targets table.

Runs simulated trials of the paper's ten objects (``profiles/objects``) and of the unseen set
(``profiles/unseen``, never used for tuning) on seeds drawn at random for this run (printed, so
a run can be repeated with ``--seeds``), logs each trial, and prints:

- per object: success on the first try, success with the profile's re-grasps, attempts used;
- the slip detector scored on the logs against the simulator's truth
  (:mod:`graspctl.analysis.scoring`) in its remit, every attempt's lift and hold: recall of
  slides over 2 mm (and over the whole trial), false alarms per hold and per stable hold (no
  true episode), and the lead time of the first alarm before each drop (docs/slip.md; variants
  of the detector: benchmarks/bench_slip.py);
- the targets next to the figures. Not a test: the figures are measurements.

Usage::

    nice -n 10 .venv/bin/python benchmarks/bench_quality.py --per-object 2
    .venv/bin/python benchmarks/bench_quality.py --set unseen --seeds 4411,907
    .venv/bin/python benchmarks/bench_quality.py --set dev --per-object 3 --workers 2
    .venv/bin/python benchmarks/bench_quality.py --set random --random-count 27

``--set dev`` runs the tuning objects (``profiles/dev``), the place to try a change before it
meets the held-out set. ``--set random`` draws new objects for the run (every shape kind, sizes
and masses of things a hand picks up; ``random-large``: only ones too big to wrap side-on) from
an object seed it prints (``--object-seed`` repeats a set; benchmarks/random_objects.py), and
adds a table by shape class: nobody has tuned on them, as nobody has on the team's own. Trials run in ``--workers`` processes (default: the cores here).

The baseline for ratios is the paper's rig (73.5 % on its ten objects).
"""

from __future__ import annotations

import argparse
import os
import random
import tempfile
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

PAPER_RATE = 0.735
ROOT = Path(__file__).resolve().parent.parent


SET_FOLDERS = {"paper": "objects", "unseen": "unseen", "dev": "dev"}
"""Each set's profile folder: the paper's ten, the held-out set (never tuned on), and the
tuning objects (``profiles/dev``: tune there or on the ten, then measure on the held-out set)."""


def _objects(which: str, scratch: Path, object_seed: int, count: int) -> list[tuple[str, str]]:
    """(set, profile path) of every object in ``which`` ("all": the ten and the held-out set;
    the random sets: ``count`` profiles drawn from ``object_seed`` into ``scratch``)."""
    if which in ("random", "random-large"):
        from random_objects import write_random_objects

        paths = write_random_objects(scratch, object_seed, count, large=which == "random-large")
        return [(which, str(p)) for p in paths]
    sets = ("paper", "unseen") if which == "all" else (which,)
    return [
        (st, str(p))
        for st in sets
        for p in sorted((ROOT / "profiles" / SET_FOLDERS[st]).glob("*.yaml"))
    ]


def _trial(job: tuple[str, str, int, str, Any, str]) -> dict[str, Any]:
    """One logged trial and its summary with the slip figures (in a worker process)."""
    from graspctl.session import TrialSetup, open_trial

    st, obj, seed, rig_name, rig, folder = job
    log = Path(folder) / f"{Path(obj).stem}_s{seed}.mcap"
    setup = TrialSetup(rig_name=rig_name, object_name=obj, seed=seed, log_path=log,
                       rig_profile=rig)  # fmt: skip
    with open_trial(setup) as trial:
        res = trial.run()
        approach, grip = trial.approach, trial.grip
    s = res.summary()
    s["approach"], s["grip"] = approach, grip
    s["slip"] = _slip_figures(log)
    s["set"] = st
    s["name"] = Path(obj).stem
    s["seed"] = seed
    return s


def _slip_figures(log_path: Path) -> dict[str, Any] | None:
    """Recall / false alarms / drop lead of the logged slip events, scored in the detector's
    remit (every attempt's lift and hold: graspctl.analysis.scoring.remit_spans, docs/slip.md),
    with the whole-trial recall alongside."""
    from graspctl.analysis.scoring import remit_spans, score
    from graspctl.recording.reader import open_log

    with open_log(log_path) as log:
        evs = log.events()
        truth = log.truth()
        spans = remit_spans(evs, log.time_range_ns[1] + 1)
        if not spans or truth is None:
            return None
        det = [e.stamp_ns for e in evs if e.kind == "slip"]
        sc = score(det, truth, log.arm(), remit=spans)
        return {
            "episodes": len(sc.episodes),
            "found": sc.detected,
            "episodes_all": sc.episodes_all,
            "found_all": sc.detected_all,
            "false_alarms": sc.false_alarms,
            "holds": len(spans),
            "stable_holds": sc.stable_holds,
            "false_alarms_stable": sc.false_alarms_in_stable_holds,
            "stable_holds_alarmed": sum(
                1 for r in sc.remit or () if r.stable_hold and r.false_alarms
            ),
            "drop": sc.drop_ns is not None,
            "lead_s": sc.lead_time_s,
        }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--set", choices=("paper", "unseen", "all", "dev", "random", "random-large"),
                    default="all", help="all: the ten and the held-out set; dev: the tuning "
                    "objects; random, random-large: objects drawn for this run")  # fmt: skip
    ap.add_argument("--random-count", type=int, default=18, help="objects of a random set")
    ap.add_argument("--object-seed", type=int, help="a random set's seed (default: drawn)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="trials at once, in separate processes (each trial is deterministic "
                         "for its object and seed, so the figures do not depend on it)")  # fmt: skip
    ap.add_argument("--per-object", type=int, default=2, help="random seeds per object")
    ap.add_argument("--seeds", help="comma-separated seeds instead of random ones")
    ap.add_argument("--rig", default="sim")
    ap.add_argument("--keep", help="keep the trial logs in this folder (bench_slip replays them)")
    ap.add_argument("--override", dest="settings", action="append", default=[],
                    help="FIELD=VALUE on the rig profile (repeatable), as batch --set takes it, "
                         "e.g. control.slip.ringing_dose=0 for the profile without that cue")  # fmt: skip
    args = ap.parse_args()

    from graspctl.batch.plan import single_setting
    from graspctl.errors import GraspctlError
    from graspctl.profiles import load_rig

    rig = None
    if args.settings:
        try:
            rig = single_setting(load_rig(args.rig), args.settings)
        except GraspctlError as e:
            raise SystemExit(f"error: {e}") from None
        print(f"rig {args.rig} with {', '.join(args.settings)}")

    if args.per_object < 1 and not args.seeds:
        raise SystemExit("error: --per-object: give 1 or more")
    seeds = random.SystemRandom().sample(range(1000, 1_000_000), max(args.per_object, 0))
    if args.seeds:
        try:
            seeds = [int(s) for s in args.seeds.split(",")]
        except ValueError:
            raise SystemExit(
                f"error: --seeds {args.seeds!r}: give whole numbers, comma-separated"
            ) from None
    source = "given" if args.seeds else "drawn for this run"
    print(f"seeds ({source}): {','.join(map(str, seeds))}")
    object_seed = args.object_seed
    if args.set.startswith("random"):
        if args.random_count < 1:
            raise SystemExit("error: --random-count: give 1 or more")
        if object_seed is None:
            object_seed = random.SystemRandom().randrange(1, 1_000_000)
        print(f"object seed: {object_seed} ({args.random_count} objects)")
    rows: dict[str, list[dict[str, Any]]] = defaultdict(list)
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        Path(tmp).mkdir(parents=True, exist_ok=True)
        objects = _objects(args.set, Path(scratch) / "objects", object_seed or 0, args.random_count)
        jobs = [(st, obj, seed, args.rig, rig, tmp) for st, obj in objects for seed in seeds]
        done: dict[int, dict[str, Any]] = {}
        with ProcessPoolExecutor(max(1, args.workers)) as pool:
            futures = {pool.submit(_trial, job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                s = fut.result()
                done[futures[fut]] = s
                print(f"  {s['name']:16s} s{s['seed']}: {s['outcome']:15s} attempts "
                      f"{s['attempts']}  {s['reason']}  [{len(done)}/{len(jobs)}]", flush=True)  # fmt: skip
        for i in range(len(jobs)):  # the table in the jobs' order, whatever order they ended in
            rows[done[i]["name"]].append(done[i])
    _table(rows)


def _table(rows: dict[str, list[dict[str, Any]]]) -> None:
    from graspctl.batch.results import wilson_interval

    targets = {
        "paper": (0.95, 0.85, "first try"),
        "unseen": (0.90, 0.70, "with retry"),
        "dev": (0.90, 0.70, "with retry"),  # no target of its own: the held-out set's
        "random": (0.90, 0.70, "with retry"),  # objects nobody tuned on: the held-out set's
        "random-large": (0.90, 0.70, "with retry"),
    }

    def ci(k: int, n: int) -> str:
        lo_hi = wilson_interval(k, n)
        return "-" if lo_hi is None else f"{100 * lo_hi[0]:.0f}-{100 * lo_hi[1]:.0f} %"

    def counted(rs: list[dict[str, Any]], basis: str) -> int:
        if basis == "first try":
            return sum(bool(r["first_try_success"]) for r in rs)
        return sum(r["outcome"] == "success" for r in rs)

    # The interval (Wilson, 95 %) is of the rate the set's target is judged on.
    print(f"\n{'object':26s} {'set':12s} {'n':>3s} {'first try':>10s} {'with retry':>11s}"
          f"  {'95 % CI (target basis)':>22s}")  # fmt: skip
    per_set: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for name, rs in rows.items():
        n = len(rs)
        first = counted(rs, "first try")
        ok = counted(rs, "with retry")
        st = rs[0]["set"]
        per_set[st].extend(rs)
        print(f"{name:26s} {st:12s} {n:3d} {100 * first / n:9.0f}% {100 * ok / n:10.0f}%"
              f"  {ci(counted(rs, targets[st][2]), n):>22s}")  # fmt: skip
    for st, rs in per_set.items():
        n = len(rs)
        first_rate = counted(rs, "first try") / n
        ok_rate = counted(rs, "with retry") / n
        tot, low, basis = targets[st]
        vs_paper = f" (x{ok_rate / PAPER_RATE:.2f} the paper's 73.5 %)" if st == "paper" else ""
        print(f"{st:7s} overall: first try {100 * first_rate:.1f} %, with retry {100 * ok_rate:.1f} %"
              f"{vs_paper} ({basis}: 95 % CI {ci(counted(rs, basis), n)}); target >= "
              f"{100 * tot:.0f} % overall, every object >= {100 * low:.0f} % ({basis})")  # fmt: skip
    _class_table(rows)
    for label, pick in (("all", None), ("paper", "paper"), ("unseen", "unseen"), ("dev", "dev")):
        sl = [r["slip"] for rs in rows.values() for r in rs
              if r["slip"] and (pick is None or r["set"] == pick)]  # fmt: skip
        if sl and (pick is None or len(per_set) > 1):
            _slip_line(label, sl)


def _class_table(rows: dict[str, list[dict[str, Any]]]) -> None:
    """A random set's figures by shape class (the kind its profile names record), with the
    approach and grip the simulated operator chose for it."""
    from random_objects import kind_of

    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for name, rs in rows.items():
        if rs[0]["set"].startswith("random"):
            by[kind_of(name)].extend(rs)
    if not by:
        return
    print(f"\n{'class':16s} {'n':>3s} {'first try':>10s} {'with retry':>11s}  approach/grip")
    for kind in sorted(by):
        rs = by[kind]
        n = len(rs)
        first = sum(bool(r["first_try_success"]) for r in rs)
        ok = sum(r["outcome"] == "success" for r in rs)
        how = sorted({f"{r.get('approach', '?')}/{r.get('grip', '?')}" for r in rs})
        print(f"{kind:16s} {n:3d} {100 * first / n:9.0f}% {100 * ok / n:10.0f}%  {', '.join(how)}")


def _slip_line(label: str, sl: list[dict[str, Any]]) -> None:
    eps = sum(s["episodes"] for s in sl)
    found = sum(s["found"] for s in sl)
    eps_all = sum(s["episodes_all"] for s in sl)
    found_all = sum(s["found_all"] for s in sl)
    fa = sum(s["false_alarms"] for s in sl)
    holds = sum(s["holds"] for s in sl)
    stable = sum(s["stable_holds"] for s in sl)
    fa_stable = sum(s["false_alarms_stable"] for s in sl)
    alarmed = sum(s.get("stable_holds_alarmed", 0) for s in sl)
    drops = [s for s in sl if s["drop"]]
    leads = [s["lead_s"] for s in drops]
    good = sum(1 for x in leads if x is not None and x >= 0.2)
    print(
        f"slip, {label} (lifts and holds): recall {found}/{eps} slides > 2 mm (target >= 95 %; "
        f"whole trials {found_all}/{eps_all}); false alarms {fa / max(holds, 1):.2f} per "
        f"hold, {fa_stable} in {stable} stable holds ({fa_stable / max(stable, 1):.2f} per stable "
        f"hold, in {alarmed} of them; target <= 0.1 per stable hold); drops "
        f"{len(drops)}, alarm >= 200 ms before {good}/{len(drops)} (leads {leads})"
    )


if __name__ == "__main__":
    main()

"""`graspctl batch`: many simulated trials, one success table (the paper's Table I, simulated).

Trials run in worker processes (``--workers``, default every core available) or as Ray tasks
on a cluster (``--ray``); ``--set`` sweeps profile fields; ``--out-dir`` keeps a log and a
result line per trial plus ``summary.json``/``summary.md``, and ``--resume`` continues it. The
machinery is :mod:`graspctl.batch`; this module is options, progress and printing.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from graspctl.cli.common import (
    MAX_SEED,
    ApproachChoice,
    GripChoice,
    check_seconds,
    guarded,
    stop_on_signals,
)
from graspctl.errors import ProfileError

if TYPE_CHECKING:
    from graspctl.profiles import FoundProfile, RigProfile


def register(app: typer.Typer) -> None:
    app.command("batch")(batch_cmd)


MAX_SEEDS = 100_000
"""More seeds than this per object is a typo (0-30000000 would plan 30 M trials per object and
allocate GBs before any check), not a batch."""


def _parse_seeds(spec: str) -> list[int]:
    """'0-9' or '1,4,7' or '3' -> seeds, each in 0..MAX_SEED, at most MAX_SEEDS in all."""
    seeds: list[int] = []
    bad = f"{spec!r} is not a seed list; use e.g. 0-9 or 1,4,7"
    try:
        for part in spec.split(","):
            if "-" in part.strip()[1:]:
                lo_s, hi_s = part.split("-", 1)
                lo, hi = int(lo_s), int(hi_s)
                if lo < 0 or hi < lo:
                    raise ProfileError(
                        "--seeds", None, f"{part.strip()!r}: give LOW-HIGH, 0 <= LOW <= HIGH"
                    )
                if hi - lo + 1 + len(seeds) > MAX_SEEDS:
                    raise ProfileError(
                        "--seeds", None, f"{spec!r}: at most {MAX_SEEDS} seeds per object"
                    )
                seeds.extend(range(lo, hi + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise ProfileError("--seeds", None, bad) from None
    if len(spec) > 100_000 or len(seeds) > MAX_SEEDS:
        raise ProfileError("--seeds", None, f"at most {MAX_SEEDS} seeds per object")
    if not seeds or min(seeds) < 0:
        raise ProfileError("--seeds", None, f"{spec!r}: give seeds >= 0, e.g. 0-9 or 1,4,7")
    # The simulator uses a seed's low 32 bits: 4294967296 would rerun seed 0 under another name.
    if max(seeds) > MAX_SEED:
        raise ProfileError("--seeds", None, f"{max(seeds)}: seeds go from 0 to {MAX_SEED}")
    return list(dict.fromkeys(seeds))


def _load_rig(rig_name: str) -> RigProfile:
    from graspctl.profiles import load_rig

    rig = load_rig(rig_name)
    if rig.backend != "sim":
        raise ProfileError(
            rig_name, "backend", f"{rig.backend!r}: batch runs simulated rigs only (backend sim)"
        )
    return rig


def _objects(spec: str) -> list[str]:
    from graspctl.config import safe_name_problem
    from graspctl.profiles import find_profiles, is_path, load_object, profile_dirs

    found = find_profiles("objects")
    names: list[str] = []
    for item in (o.strip() for o in spec.split(",")):  # 'all' may stand among names and paths
        if item == "all":
            names.extend(f.name for f in found)
        else:
            names.append(item)
    names = [n for n in dict.fromkeys(names) if n]
    if not names:
        raise ProfileError("--objects", None, f"{spec!r}: name at least one object, or 'all'")
    for n in names:
        # An unknown name: the profiles' own message, listing only the files that load (a
        # folder or a broken file in a --profiles folder is no suggestion).
        if not is_path(n) and not safe_name_problem(n) and n not in {f.name for f in found}:
            raise ProfileError(
                n,
                None,
                f"no object profile {n!r} in "
                f"{', '.join(str(d.path / 'objects') for d in profile_dirs())}; "
                f"known: {', '.join(_loadable(found)) or 'none'}",
            )
        load_object(n)  # a misspelt object fails now, with the known ones, not in a worker
    return names


def _loadable(found: list[FoundProfile]) -> list[str]:
    """The names among ``found`` whose file loads: what a misspelt --objects may have meant."""
    from graspctl.errors import GraspctlError
    from graspctl.profiles import load_object

    names = []
    for f in found:
        try:
            load_object(str(f.path))
        except GraspctlError:
            continue
        names.append(f.name)
    return names


@guarded
def batch_cmd(
    objects: Annotated[
        str,
        typer.Option(
            help="Comma-separated object profiles (names or YAML paths); 'all' is every object "
            "profile found, the shipped ten plus those in --profiles folders and "
            "$GRASPCTL_PROFILES, and may stand among the others (all,my_cup.yaml). Each must "
            "load, or the batch stops before any trial."
        ),
    ] = "all",
    seeds: Annotated[str, typer.Option(help="Seeds per object: '0-9' or '1,4,7'.")] = "0-4",
    rig_name: Annotated[
        str, typer.Option("--rig", help="Rig profile (simulated rigs only).")
    ] = "sim",
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Sweep a rig profile field: FIELD=V1,V2,... (repeatable; the product of all "
            "values is run), e.g. --set control.slip.threshold=0.8,1.0,1.2",
        ),
    ] = None,
    out_dir: Annotated[
        Path | None,
        typer.Option(
            "--out-dir",
            help="Keep one MCAP log per trial, results.jsonl, summary.json and summary.md here.",
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="Skip the trials already in --out-dir's results.")
    ] = False,
    workers: Annotated[
        int | None,
        typer.Option(
            min=1, help="Trials run at once, in separate processes; default: the cores available."
        ),
    ] = None,
    ray_address: Annotated[
        str | None,
        typer.Option(
            "--ray",
            help="Run each trial as a Ray task: 'auto' (RAY_ADDRESS or this machine's cluster, "
            "else a local one), 'local', or a cluster address (HOST:6379, ray://HOST:10001). "
            "Needs the 'ray' extra.",
        ),
    ] = None,
    max_duration: Annotated[
        float | None,
        typer.Option(
            "--max-duration",
            help="Cap each trial at this many simulated seconds, 0.01 to 86400 (it then ends "
            "'aborted').",
        ),
    ] = None,
    calibration: Annotated[
        Path | None,
        typer.Option(
            help="Calibration folder; default: the rig's folder in the user data directory."
        ),
    ] = None,
    approach: Annotated[
        ApproachChoice,
        typer.Option(
            case_sensitive=False,
            help="How the arm presents the hand in every trial: side, top, or auto (by each "
            "object's size class, as `graspctl grasp` does); each result line says which ran.",
        ),
    ] = ApproachChoice.auto,
    grip: Annotated[
        GripChoice,
        typer.Option(
            case_sensitive=False,
            help="How the hand closes in every trial: wrap, tips (the rig profile's "
            "hand.tips_tip_stop digits also stop at their fingertip's first touch), or auto "
            "(by each object's size class, as `graspctl grasp` does); each result line says "
            "which ran.",
        ),
    ] = GripChoice.auto,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print per-trial results as JSON.")
    ] = False,
) -> None:
    """Run simulated trials over objects x seeds (x --set values) and print the success table.

    Ctrl-C stops every running trial cleanly (exit 130); the results and the table cover the
    trials that finished, and --resume runs the rest.
    """
    from graspctl.batch.plan import plan_trials, sweep_settings
    from graspctl.batch.run import BatchOptions, available_cores, run_batch

    if max_duration is not None:  # before any trial: NaN or 1e300 s broke the first one
        check_seconds("--max-duration", max_duration, 0.01)
    seed_list = _parse_seeds(seeds)
    rig = _load_rig(rig_name)
    settings = sweep_settings(rig, sets or [])
    names = _objects(objects)
    if approach is ApproachChoice.top:
        rig.for_approach("top")  # a rig without a top pre-grasp: one line now, not one a trial
    if grip is GripChoice.tips:
        rig.for_grip("tips")  # the same for a hand without tip stops to grip with
    specs = plan_trials(
        rig_name, names, seed_list, settings, max_duration, approach.value, grip.value
    )
    options = BatchOptions(
        out_dir=out_dir,
        resume=resume,
        calibration_dir=calibration,
        workers=workers or available_cores(),
        ray_address=ray_address,
    )
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    console = Console(stderr=True)
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("eta"),
        TimeRemainingColumn(),
    )
    with stop_on_signals() as stop, Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("trials", total=len(specs))

        def started(to_run: int, skipped: int) -> None:
            if skipped:
                console.print(f"resume: {skipped} of {len(specs)} trials already done")
            bar.update(task, total=to_run)

        def finished(row: dict[str, Any]) -> None:
            label = f"{Path(str(row['object'])).stem} s{row['seed']}: {row['outcome']}"
            bar.update(task, advance=1, description=label)

        run = run_batch(specs, rig, options, stop, on_result=finished, on_start=started)
    for w in run.warnings:
        console.print(f"warning: {w}")
    if run.interrupted:
        console.print(f"interrupted: the table covers the {len(run.rows)} trials finished")
    if out_dir is not None:
        console.print(f"results: {out_dir / 'results.jsonl'}, summary: {out_dir / 'summary.md'}")
    if as_json:
        rows = [
            r | {"log": str(out_dir / r["log"]) if out_dir and r.get("log") else None}
            for r in run.rows
        ]
        typer.echo(json.dumps(rows))
    else:
        _print_tables(run.rows)
    if run.interrupted:
        raise typer.Exit(code=130)


def _print_tables(rows: list[dict[str, Any]]) -> None:
    from rich.console import Console
    from rich.table import Table

    from graspctl.batch.results import OUTCOMES, percent, summarise

    summary = summarise(rows)
    tables = summary.get("settings") or [{"label": None, **summary}]
    out = Console()
    for t in tables:
        title = f"{t['overall']['trials']} simulated trials"
        table = Table(title=f"{title}: {t['label']}" if t["label"] else title)
        # Only the outcomes that occurred: the table stays readable in 80 columns.
        seen = [o for o in OUTCOMES if t["overall"]["outcomes"].get(o)]
        table.add_column("object", no_wrap=True)
        for col in ("success %", "95% CI", "paper %", *seen):
            table.add_column(col, justify="right")

        def cells(b: dict[str, Any], seen: list[str] = seen) -> list[str]:
            ci = b["ci95"]
            return [
                percent(b["success_rate"]),
                f"{100 * ci[0]:.0f}-{100 * ci[1]:.0f}" if ci else "-",
                percent(b["paper_rate"]),
                *(str(b["outcomes"].get(o, 0)) for o in seen),
            ]

        for name, b in t["objects"].items():
            table.add_row(name, *cells(b))
        if t["overall"]["trials"]:
            table.add_row("all", *cells(t["overall"]), style="bold")
        out.print(table)

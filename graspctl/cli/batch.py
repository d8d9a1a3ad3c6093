"""`graspctl batch`: many simulated trials, one success table (the paper's Table I, simulated)."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from graspctl.cli.common import guarded, stop_on_signals
from graspctl.errors import ProfileError
from graspctl.profiles import list_profiles


def register(app: typer.Typer) -> None:
    app.command("batch")(batch_cmd)


def _parse_seeds(spec: str) -> list[int]:
    """'0-9' or '1,4,7' or '3' -> seeds."""
    seeds: list[int] = []
    try:
        for part in spec.split(","):
            if "-" in part.strip()[1:]:
                lo, hi = part.split("-", 1)
                seeds.extend(range(int(lo), int(hi) + 1))
            else:
                seeds.append(int(part))
    except ValueError:
        raise ProfileError(
            "--seeds", None, f"{spec!r} is not a seed list; use e.g. 0-9 or 1,4,7"
        ) from None
    if not seeds or min(seeds) < 0:
        raise ProfileError("--seeds", None, f"{spec!r}: give seeds >= 0, e.g. 0-9 or 1,4,7")
    return seeds


@guarded
def batch_cmd(
    objects: Annotated[
        str, typer.Option(help="Comma-separated object profiles, or 'all' for the shipped ten.")
    ] = "all",
    seeds: Annotated[str, typer.Option(help="Seeds per object: '0-9' or '1,4,7'.")] = "0-4",
    rig_name: Annotated[
        str, typer.Option("--rig", help="Rig profile (simulated rigs only).")
    ] = "sim",
    out_dir: Annotated[
        Path | None, typer.Option("--out-dir", help="Write one MCAP log per trial here.")
    ] = None,
    calibration: Annotated[Path, typer.Option(help="Calibration folder.")] = Path("calibration"),
    as_json: Annotated[
        bool, typer.Option("--json", help="Print per-trial results as JSON.")
    ] = False,
) -> None:
    """Run simulated trials over objects x seeds and print the success table.

    Ctrl-C stops after the current trial's clean abort; the table covers the trials run so far.
    """
    from graspctl.session import TrialSetup, open_trial

    names = (
        list_profiles("objects") if objects == "all" else [o.strip() for o in objects.split(",")]
    )
    seed_list = _parse_seeds(seeds)
    console = Console(stderr=True)
    rows: list[dict[str, object]] = []
    with stop_on_signals() as stop, Progress(console=console, transient=True) as progress:
        task = progress.add_task("trials", total=len(names) * len(seed_list))
        for name in names:
            for seed in seed_list:
                if stop.is_set():
                    break
                log = out_dir / f"{Path(name).stem}_s{seed}.mcap" if out_dir else None
                setup = TrialSetup(
                    rig_name=rig_name,
                    object_name=name,
                    seed=seed,
                    log_path=log,
                    calibration_dir=calibration,
                )
                with open_trial(setup) as trial:
                    res = trial.run(stop=stop)
                rows.append({"object": name, "seed": seed, "log": str(log) if log else None}
                            | res.summary())  # fmt: skip
                progress.update(task, advance=1, description=f"{name} s{seed}: {res.outcome.value}")
    if stop.is_set():
        console.print(f"interrupted: the table covers the {len(rows)} trials run so far")
    if as_json:
        typer.echo(json.dumps(rows))
        if stop.is_set():
            raise typer.Exit(code=130)
        return
    table = Table(title=f"{len(rows)} simulated trials")
    outcomes = ["success", "dropped", "failed_to_close", "fault", "aborted"]
    table.add_column("object")
    table.add_column("success %", justify="right")
    for o in outcomes:
        table.add_column(o, justify="right")
    per: dict[str, Counter[str]] = {}
    for r in rows:
        per.setdefault(str(r["object"]), Counter())[str(r["outcome"])] += 1
    total: Counter[str] = Counter()
    for name, c in per.items():
        total.update(c)
        n = sum(c.values())
        table.add_row(name, f"{100 * c['success'] / n:.0f}", *(str(c[o]) for o in outcomes))
    n = sum(total.values())
    if n:
        table.add_row("all", f"{100 * total['success'] / n:.1f}", *(str(total[o]) for o in outcomes),
                      style="bold")  # fmt: skip
    Console().print(table)
    if stop.is_set():
        raise typer.Exit(code=130)

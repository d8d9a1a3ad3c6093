"""`graspctl analyze LOG...` and `graspctl recover LOG`."""

# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import typer

from graspctl.cli.common import guarded
from graspctl.errors import GraspctlError, RecordingError


def register(app: typer.Typer) -> None:
    app.command("analyze")(analyze)
    app.command("recover")(recover)


_JSON_HELP = (
    "Machine-readable result on stdout, the same shape for one log or many: an object "
    '{"format": "graspctl.analyze/1", "logs": [one entry per log analysed, in order], '
    '"failed": [{"path", "error"} per unreadable log], "summary": {totals: verdicts, logs with '
    "signal problems, slip events, recall, false alarms per stable hold, drop lead times}}. "
    'Each log entry flags its slip channel: "signal_ok" and "signal_problems" (absent, empty, '
    "sparse or flat channel per finger)."
)


def _number(
    option: str,
    raw: str | None,
    lo: float | None,
    hi: float | None,
    unit: str = "",
    *,
    lo_open: bool = False,
    integer: bool = False,
) -> float | None:
    """Parse and range-check a numeric option: one line naming the option and its range."""
    from graspctl.analysis.params import check_option

    if raw is None:
        return None
    try:
        v = float(raw)
    except ValueError:
        v = math.nan
    check_option(option, v, lo, hi, lo_open=lo_open, unit=unit, integer=integer, given=raw)
    return v


@guarded
def analyze(
    logs: list[Path] = typer.Argument(..., metavar="LOG", help="One or more trial logs (.mcap)."),
    window: str | None = typer.Option(
        None,
        "--window",
        metavar="SECONDS",
        help="Slip window in seconds (default: the log's profile, control.slip.window_s).",
    ),
    threshold: str | None = typer.Option(
        None,
        "--threshold",
        metavar="S_PER_S",
        help="Slope change that counts as slip, in the channel's slope unit (S/s for pdc and "
        "electrodes, counts^2/s for pac_energy; default: the log's profile).",
    ),
    channel: list[str] | None = typer.Option(
        None,
        "--channel",
        "-c",
        metavar="CHANNEL",
        help="Slip channel(s): pdc, electrodes, pac_energy (default: the log's profile's "
        "control.slip.channel). Repeat for several.",
    ),
    direction: str | None = typer.Option(
        None,
        "--direction",
        metavar="DIRECTION",
        help="Which slope changes are slip: both (the paper's), falling (a signal being "
        "released), rising (PAC energy); default: the log's profile, control.slip.direction.",
    ),
    min_samples: str | None = typer.Option(
        None,
        "--min-samples",
        metavar="N",
        help="Samples a window needs for a slope (default: the log's profile).",
    ),
    slide_mm: str = typer.Option(
        "2", "--slide-mm", metavar="MM", help="Slide (mm) that makes a true slip episode."
    ),
    json_out: bool = typer.Option(False, "--json", help=_JSON_HELP),
    windows: bool = typer.Option(False, "--windows", help="With --json: every window's slope."),
    plot: Path | None = typer.Option(
        None,
        "--plot",
        metavar="FILE",
        help="Write a plot of one log; .png or .svg by the extension (needs the 'plot' extra).",
    ),
    no_replay: bool = typer.Option(False, "--no-replay", help="Skip the live-detector replay."),
) -> None:
    """Slip slopes per window, slip events per finger, phase timing, the detector scored
    against the simulator's truth, and the material cue (slope rate). The slip channel,
    window, threshold and minimum samples in force are the log's own profile's unless given;
    a finger whose channel is absent, empty, sparse or flat is a warning (and a flag in
    --json), never a silent "0 slip events". Many logs go in one call, with a progress bar on
    stderr; a log that cannot be read is reported and the others go on (exit 2 at the end).
    Truncated logs are analysed up to their last complete chunk, with a warning."""
    from graspctl.analysis.params import SLIP_CHANNELS, slip_range

    w_lo, w_hi = slip_range("window_s")
    t_lo, t_hi = slip_range("threshold")
    m_lo, m_hi = slip_range("min_samples")
    window_s = _number("--window", window, w_lo, w_hi, "s")
    thr = _number("--threshold", threshold, t_lo, t_hi)
    ms = _number("--min-samples", min_samples, m_lo, m_hi, integer=True)
    slide = _number("--slide-mm", slide_mm, 0.0, 1000.0, "mm", lo_open=True)
    assert slide is not None
    directions = ("both", "falling", "rising")
    if direction is not None and direction not in directions:
        raise GraspctlError(f"--direction {direction!r}: use one of {', '.join(directions)}")
    for ch in channel or ():
        if ch not in SLIP_CHANNELS:
            raise GraspctlError(f"--channel {ch!r}: use one of {', '.join(SLIP_CHANNELS)}")
    if plot is not None:
        from graspctl.analysis.plot import check_path

        if len(logs) != 1:
            raise GraspctlError(f"--plot takes one log, got {len(logs)}")
        check_path(plot)
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise GraspctlError("--plot needs matplotlib: pip install 'graspctl[plot]'") from None
    from graspctl.analysis.analyze import AnalyzeOptions, LogAnalysis
    from graspctl.analysis.render import print_tables
    from graspctl.analysis.report import LogFailure, analyze_many, document

    opts = AnalyzeOptions(
        channels=tuple(dict.fromkeys(channel)) if channel else None,
        window_s=window_s,
        threshold=thr,
        min_samples=None if ms is None else int(ms),
        direction=direction,  # type: ignore[arg-type]  # checked against the choices above
        replay=not no_replay,
        slide_m=slide / 1e3,
        keep_signals=plot is not None,
    )
    results = _run(logs, opts, analyze_many)
    analyses = [r for r in results if isinstance(r, LogAnalysis)]
    failures = [r for r in results if isinstance(r, LogFailure)]
    if plot is not None and analyses:
        from graspctl.analysis.plot import plot as plot_fn

        plot_fn(analyses[0], plot)
    if json_out:
        typer.echo(json.dumps(document(results, windows=windows), indent=1))
        for a in analyses:
            for w in a.warnings:
                typer.echo(f"warning: {w}", err=True)
    elif analyses:
        print_tables(analyses)
    for f in failures:
        typer.echo(f"error: {f.error}", err=True)
    if failures:
        raise typer.Exit(code=failures[0].exit_code)


def _run(logs: list[Path], opts: Any, analyze_many: Any) -> list[Any]:
    """analyze_many with a progress bar on stderr (shown on a terminal, for two logs or more)."""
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
    with Progress(
        TextColumn("analyze"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        TextColumn("{task.fields[name]}"),
        console=console,
        transient=True,
        disable=len(logs) < 2,
    ) as progress:
        task = progress.add_task("logs", total=len(logs), name="")

        def done(path: Path, _r: Any) -> None:
            progress.update(task, advance=1, name=path.name)

        return list(analyze_many(logs, opts, done))


@guarded
def recover(
    log: Path = typer.Argument(..., help="A truncated log (crash mid-write)."),
    out: Path | None = typer.Option(
        None, "-o", "--out", help="Output (default LOG.recovered.mcap)."
    ),
    force: bool = typer.Option(False, "--force", help="Overwrite OUT if it exists."),
) -> None:
    """Rewrite a truncated log (no footer: the trial crashed) into a valid, indexed MCAP file
    holding every complete chunk. The output is written whole, then moved into place: a
    failure leaves any file already there as it was."""
    from graspctl.recording.recover import recover as recover_fn
    from graspctl.regular_file import output_problem

    dst = out if out is not None else log.with_name(log.stem + ".recovered.mcap")
    problem = output_problem(dst, force, source=log)  # a hard link of the input counts
    if problem:
        raise RecordingError(f"{dst}: {problem}")
    info = recover_fn(log, dst)
    warnings: Any = info.get("warnings", [])
    for w in warnings:
        typer.echo(f"warning: {w}", err=True)
    n = int(info["messages"])  # type: ignore[call-overload]
    # Log times of a graspctl log are wall clock: say the end from the trial's start.
    end = (int(info["end_ns"]) - int(info["origin_ns"])) / 1e9  # type: ignore[call-overload]
    reach = (
        f", up to t = {end:.3f} s from the log's start"
        if n
        else " (no complete chunk: only the log's metadata was recovered)"
    )
    typer.echo(
        f"{dst}: {info['chunks']} chunk(s), {n} messages{reach}"
        + ("" if info["was_truncated"] else " (the input was not truncated)")
    )
    sys.stdout.flush()

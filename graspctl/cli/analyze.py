"""`graspctl analyze LOG...` and `graspctl recover LOG`."""

# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import typer

from graspctl.cli.common import guarded
from graspctl.errors import GraspctlError, RecordingError


def register(app: typer.Typer) -> None:
    app.command("analyze")(analyze)
    app.command("recover")(recover)


@guarded
def analyze(
    logs: list[Path] = typer.Argument(..., help="One or more trial logs (.mcap)."),
    window: float | None = typer.Option(
        None, "--window", help="Slip window in seconds (default: the log's profile, 0.1)."
    ),
    threshold: float | None = typer.Option(
        None, "--threshold", help="Slope-change threshold (default: the log's profile)."
    ),
    channel: list[str] = typer.Option(
        ["pdc"], "--channel", "-c", help="Slip channel(s): pdc, electrodes, pac_energy."
    ),
    min_samples: int | None = typer.Option(None, "--min-samples", help="Samples to fit a window."),
    slide_mm: float = typer.Option(2.0, "--slide-mm", help="Slide that makes a true episode."),
    json_out: bool = typer.Option(False, "--json", help="Machine-readable result on stdout."),
    windows: bool = typer.Option(False, "--windows", help="With --json: every window's slope."),
    plot: Path | None = typer.Option(None, "--plot", help="Write a PNG plot (one log only)."),
    no_replay: bool = typer.Option(False, "--no-replay", help="Skip the live-detector replay."),
) -> None:
    """Slip slopes per 100 ms window, slip events, phase timing, the detector scored against
    the simulator's truth, and the material cue (slope rate). Truncated logs are analysed up
    to their last complete chunk, with a warning."""
    from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
    from graspctl.analysis.render import plot as plot_fn
    from graspctl.analysis.render import print_tables

    if window is not None and window <= 0:
        raise GraspctlError(f"--window must be positive, got {window}")
    if threshold is not None and threshold < 0:
        raise GraspctlError(f"--threshold must be >= 0 (a change of slope), got {threshold}")
    if plot is not None and len(logs) != 1:
        raise GraspctlError("--plot takes one log")
    if plot is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise GraspctlError("--plot needs matplotlib: pip install 'graspctl[plot]'") from None
    opts = AnalyzeOptions(
        channels=tuple(dict.fromkeys(channel)),
        window_s=window,
        threshold=threshold,
        min_samples=min_samples,
        replay=not no_replay,
        slide_m=slide_mm / 1e3,
        keep_signals=plot is not None,
    )
    results = [analyze_log(p, opts) for p in logs]
    if plot is not None:
        from graspctl.recording.reader import open_log

        with open_log(logs[0]) as log:
            arm = log.arm()
            fsr = log.fsr()
        plot_fn(
            results[0], plot, (arm.stamp_ns, arm.height_m), (fsr.stamp_ns, fsr.fingers, fsr.force_n)
        )
    if json_out:
        out = [r.to_dict(windows=windows) for r in results]
        typer.echo(json.dumps(out[0] if len(out) == 1 else out, indent=1))
    else:
        print_tables(results)
    for r in results:
        for w in r.warnings:
            if json_out:
                typer.echo(f"warning: {w}", err=True)


@guarded
def recover(
    log: Path = typer.Argument(..., help="A truncated log (crash mid-write)."),
    out: Path | None = typer.Option(
        None, "-o", "--out", help="Output (default LOG.recovered.mcap)."
    ),
) -> None:
    """Rewrite a truncated log (no footer: the trial crashed) into a valid, indexed MCAP file
    holding every complete chunk."""
    from graspctl.recording.recover import recover as recover_fn

    dst = out if out is not None else log.with_name(log.stem + ".recovered.mcap")
    if dst.exists() and dst.resolve() == log.resolve():
        raise RecordingError(f"{dst}: output would overwrite the input")
    info = recover_fn(log, dst)
    warnings: Any = info.get("warnings", [])
    for w in warnings:
        typer.echo(f"warning: {w}", err=True)
    end = int(info["end_ns"]) / 1e9  # type: ignore[call-overload]
    typer.echo(
        f"{dst}: {info['chunks']} chunk(s), {info['messages']} messages, up to t = {end:.3f} s"
        + ("" if info["was_truncated"] else " (the input was not truncated)")
    )
    sys.stdout.flush()

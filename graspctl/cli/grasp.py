"""`graspctl grasp`: one grasp-lift-hold trial with a live dashboard, a verdict and an MCAP log."""

from __future__ import annotations

import json
from contextlib import nullcontext
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from graspctl.profiles import RigProfile
    from graspctl.trial import Display

from graspctl.cli.common import (
    ApproachChoice,
    CalibrationProgress,
    GripChoice,
    guarded,
    stop_on_signals,
)

# Kept literal so --help needs no control/sim import; tests check it against trial.EXIT_CODES.
_EXIT_HELP = "0 success, 3 dropped, 4 failed_to_close, 5 fault, 130 aborted"


def register(app: typer.Typer) -> None:
    app.command(
        "grasp",
        help=(
            "Run one grasp-lift-hold trial: pre-grasp, tare, FSR contact, coupled-joint wrap with "
            "Bezier easing, lift with slip compensation, hold, verdict. Every sample goes to an "
            "MCAP log. With the default rig 'sim' it runs on the simulated hand (MuJoCo); the "
            f"verdict then comes from the physics. Exit codes: {_EXIT_HELP}; 2 bad input."
        ),
    )(grasp_cmd)


@guarded
def grasp_cmd(
    object_name: Annotated[
        str,
        typer.Option(
            "--object",
            "-o",
            help="Object profile (name under profiles/objects or a YAML path). On the simulator it "
            "builds the scene; on a real rig it only labels the log. The controller never reads it.",
        ),
    ] = "bottle",
    rig_name: Annotated[
        str, typer.Option("--rig", help="Rig profile: sim (default) or a real rig (shadow).")
    ] = "sim",
    seed: Annotated[
        int,
        typer.Option(min=0, help="Simulator seed: placement, yaw, mass, friction, sensor noise."),
    ] = 0,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Log file; default ./runs/<YYYYmmdd-HHMMSS>_<object>_s<seed>.mcap."
        ),
    ] = None,
    calibration: Annotated[
        Path | None,
        typer.Option(
            help="Calibration folder holding fsr.yaml (from graspctl calibrate-fsr); default: "
            "the rig's folder in the user data directory (see graspctl info)."
        ),
    ] = None,
    arm_host: Annotated[
        str | None,
        typer.Option(help="Real rig: the UR controller's address (default: the rig profile's)."),
    ] = None,
    fsr_port: Annotated[
        str | None,
        typer.Option(help="Real rig: the FSR Arduino's serial port or pyserial URL."),
    ] = None,
    approach: Annotated[
        ApproachChoice,
        typer.Option(
            case_sensitive=False,
            help="How the arm presents the hand: side (palm upright beside the object, the "
            "paper's), top (palm down over the object; the rig profile's "
            "hand.top_pregrasp_deg), or auto: the simulator picks top for objects up to 45 mm "
            "tall, flat-topped ones up to 65 mm and lying ones up to 100 mm thick; a real rig "
            "side.",
        ),
    ] = ApproachChoice.auto,
    grip: Annotated[
        GripChoice,
        typer.Option(
            case_sensitive=False,
            help="How the hand closes: wrap (each finger flexes on to its base pad's contact or "
            "its limit, the paper's), tips (the fingers in the rig profile's "
            "hand.tips_tip_stop also stop at their fingertip's first touch, for an object too "
            "big to wrap), or auto: the simulator picks tips side-on for objects 85 mm or more "
            "deep from the palm; a real rig wrap.",
        ),
    ] = GripChoice.auto,
    realtime: Annotated[
        bool, typer.Option("--realtime", help="Pace the simulator at wall-clock speed.")
    ] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="No live dashboard.")] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print a machine-readable summary on stdout.")
    ] = False,
    no_log: Annotated[bool, typer.Option("--no-log", help="Do not write an MCAP log.")] = False,
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            metavar="FIELD=VALUE",
            help="Run this trial with a rig profile field changed (repeatable), e.g. --set "
            "control.safety.max_lead_deg=10; checked as a profile file is, and recorded in the "
            "log's metadata. graspctl batch --set sweeps several values.",
        ),
    ] = None,
    foxglove: Annotated[
        bool,
        typer.Option(
            "--foxglove",
            help="Serve the running trial live to Foxglove over WebSocket (the log's topics plus "
            "/tf and /robot_description). Needs the extra graspctl[foxglove]. Add --realtime to "
            "watch at wall-clock speed.",
        ),
    ] = False,
    foxglove_address: Annotated[
        str | None,
        typer.Option(
            "--foxglove-address",
            metavar="HOST:PORT",
            help="Where --foxglove serves (implies --foxglove); default 127.0.0.1:8765.",
        ),
    ] = None,
) -> None:
    from graspctl.paths import RUNS_DIR
    from graspctl.session import TrialSetup, open_trial

    if out is None and not no_log:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        out = RUNS_DIR / f"{stamp}_{Path(object_name).stem}_s{seed}.mcap"
    setup = TrialSetup(
        rig_name=rig_name,
        rig_profile=_profile_with(rig_name, sets) if sets else None,
        object_name=object_name,
        seed=seed,
        log_path=None if no_log else out,
        calibration_dir=calibration,
        realtime=realtime,
        arm_host=arm_host,
        fsr_port=fsr_port,
        approach=approach.value,
        grip=grip.value,
    )
    from rich.console import Console

    console = Console(stderr=True)
    show = not quiet and not as_json
    # Signals: until the trial loop runs, Ctrl-C/SIGTERM interrupt (one line, exit 130); during
    # it they set `stop`, so the loop stops the arm and closes the log itself.
    with (
        CalibrationProgress(console, enabled=not quiet) as progress,
        open_trial(setup, on_calibration_progress=progress) as trial,
        stop_on_signals() as stop,
    ):
        progress.stop()
        live = None
        if foxglove or foxglove_address is not None:
            from graspctl.live.foxglove_sink import DEFAULT_ADDRESS, start_for_trial

            live = start_for_trial(trial, foxglove_address or DEFAULT_ADDRESS)
            console.print(f"foxglove: serving ws://{live.host}:{live.port}")
        dash = None
        if show:
            from graspctl.cli.dashboard import TrialDashboard

            dash = TrialDashboard(
                trial.rig_profile.hand, trial.title, console=console,
                control=trial.rig_profile.control,  # hold countdown, slip unit and threshold
            )  # fmt: skip
        display: Display | None = dash
        if live is not None:
            from graspctl.live.foxglove_sink import FanOutDisplay

            display = FanOutDisplay(dash, live)
        with dash if dash is not None else nullcontext(), live or nullcontext():
            result = trial.run(stop=stop, display=display)
            if dash is not None:
                dash.verdict = f"verdict: {result.outcome.value.upper()}  ({result.reason})"
    summary = result.summary() | {
        "log": str(out) if out else None,
        "seed": seed,
        "approach": trial.approach,
        "grip": trial.grip,
    }
    if as_json:
        typer.echo(json.dumps(summary))
    elif not quiet:
        where = f"; log {out}" if out else ""
        console.print(
            f"[bold]{result.outcome.value}[/bold] after {result.sim_duration_s:.1f} s "
            f"(verdict from {result.verdict_source}: {result.reason}){where}"
        )
    if result.outcome.value == "fault" and result.reason:
        typer.echo(f"error: {result.reason}", err=True)
    if result.exit_code:
        raise typer.Exit(code=result.exit_code)


def _profile_with(rig_name: str, sets: list[str]) -> RigProfile:
    """The rig profile ``rig_name`` with each ``--set FIELD=VALUE`` put in (one value each)."""
    from graspctl.batch.plan import single_setting
    from graspctl.profiles import load_rig

    return single_setting(load_rig(rig_name), sets)

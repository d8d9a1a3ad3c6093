"""`graspctl grasp`: one grasp-lift-hold trial with a live dashboard, a verdict and an MCAP log."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from graspctl.profiles import RigProfile
    from graspctl.session import TrialSetup
    from graspctl.trial import Display

from graspctl.cli.common import (
    MAX_SEED,
    ApproachChoice,
    CalibrationProgress,
    GripChoice,
    guarded,
    stop_on_signals,
)
from graspctl.errors import ProfileError, RecordingError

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
        typer.Option(
            min=0,
            max=MAX_SEED,
            help="Simulator seed: placement, yaw, mass, friction, sensor noise.",
        ),
    ] = 0,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Log file (an existing one only with --force); default "
            "./runs/<YYYYmmdd-HHMMSS>_<object>_s<seed>.mcap, with -2, -3, ... added should "
            "that name be taken.",
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Overwrite the --out file if it exists.")
    ] = False,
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
    no_log: Annotated[
        bool, typer.Option("--no-log", help="Do not write an MCAP log (not with --out).")
    ] = False,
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
    from graspctl.session import TrialSetup

    if no_log and out is not None:
        raise ProfileError("--out", None, f"{out}: --no-log writes no log; give one or the other")
    if out is not None:
        _check_out(out, force)
    rig_profile = _profile_with(rig_name, sets) if sets else None
    reserved: Path | None = None
    made_folder = False
    if out is None and not no_log:
        stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
        made_folder = not RUNS_DIR.is_dir()
        out = reserved = _reserve_log(RUNS_DIR, f"{stamp}_{Path(object_name).stem}_s{seed}")
    with _removed_if_unused(reserved, made_folder):
        _run(
            TrialSetup(
                rig_name=rig_name,
                rig_profile=rig_profile,
                object_name=object_name,
                seed=seed,
                log_path=out,
                calibration_dir=calibration,
                realtime=realtime,
                arm_host=arm_host,
                fsr_port=fsr_port,
                approach=approach.value,
                grip=grip.value,
            ),
            quiet=quiet,
            as_json=as_json,
            foxglove=foxglove or foxglove_address is not None,
            foxglove_address=foxglove_address,
        )


def _run(
    setup: TrialSetup, *, quiet: bool, as_json: bool, foxglove: bool, foxglove_address: str | None
) -> None:
    """Run the trial of ``setup``: the dashboard, the verdict, the summary, the exit code."""
    from rich.console import Console

    from graspctl.session import open_trial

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
        if foxglove:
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
    out = setup.log_path  # None with --no-log: no file was written, so none is named
    summary = result.summary() | {
        "log": str(out) if out else None,
        "seed": setup.seed,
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


def _check_out(out: Path, force: bool) -> None:
    """Refuse an ``--out`` the log may not go to (graspctl.regular_file.output_problem: an
    existing file without ``--force``, a folder, a device): before the trial, not after it."""
    from graspctl.regular_file import output_problem

    problem = output_problem(out, force)
    if problem:
        raise ProfileError("--out", None, f"{out}: {problem}")


_MAX_SUFFIX = 1000
"""Default log names tried per second (stem, stem-2, ..., stem-1000); more is a runaway loop."""


def _reserve_log(folder: Path, stem: str) -> Path:
    """Create ``folder/stem.mcap`` empty, or ``stem-2.mcap``, ``stem-3.mcap``, ... if taken.

    The name has one-second resolution, so two trials started in the same second would share
    it; O_EXCL makes taking a name atomic, so no two processes get the same one."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RecordingError(
            f"{folder}: cannot create the runs folder: {e.strerror or e}"
        ) from None
    for n in range(1, _MAX_SUFFIX + 1):
        path = folder / (f"{stem}.mcap" if n == 1 else f"{stem}-{n}.mcap")
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        except FileExistsError:
            continue
        except OSError as e:
            raise RecordingError(f"{path}: cannot create the log: {e.strerror or e}") from None
        return path
    raise RecordingError(f"{folder}: {stem}.mcap to {stem}-{_MAX_SUFFIX}.mcap are all taken")


@contextmanager
def _removed_if_unused(reserved: Path | None, made_folder: bool) -> Iterator[None]:
    """Remove the reserved default log on the way out if it is still empty: the trial stopped
    before its log was opened (a bad profile, Ctrl-C during the calibration); and the runs
    folder too if this call made it and it is empty, as it was before the name was reserved."""
    try:
        yield
    finally:
        if reserved is not None:
            try:
                if reserved.stat().st_size == 0:
                    reserved.unlink()
                    if made_folder:
                        reserved.parent.rmdir()  # fails (kept) if another trial wrote there
            except OSError:
                pass  # gone already, or not ours to remove: nothing to clean

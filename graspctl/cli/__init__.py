"""The graspctl command line: thin commands that parse, load profiles, call one function, render.

Each command module exposes ``register(app)``. User mistakes and rig failures arrive here as
:class:`~graspctl.errors.GraspctlError` and are printed as one line with a non-zero exit code.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from pathlib import Path
from typing import Annotated, NoReturn

import typer

app = typer.Typer(
    name="graspctl",
    help=(
        "Tactile-only zero-shot grasping for a multi-fingered hand (Shadow hand + BioTac SP + FSR "
        "pads). With no hardware every command runs on the built-in simulated rig (MuJoCo)."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # Plain help text: typer's rich help renderer imports markdown-it, rich.syntax and more
    # (~0.5 s, more than typer and rich themselves) on every --help.
    rich_markup_mode=None,
)

# Modules that add commands; each owns its own file.
_COMMAND_MODULES = (
    "graspctl.cli.profiles_cmd",
    "graspctl.cli.grasp",
    "graspctl.cli.batch",
    "graspctl.cli.calibrate",
    "graspctl.cli.analyze",
    "graspctl.cli.sim",
    "graspctl.cli.doctor",
    "graspctl.cli.info",
    "graspctl.cli.import_cmd",
)


@app.callback()
def _global_options(
    profiles: Annotated[
        list[Path] | None,
        typer.Option(
            "--profiles",
            metavar="DIR",
            help="A folder of your own profiles (rigs/*.yaml, objects/*.yaml), searched before "
            "$GRASPCTL_PROFILES and the shipped ones; repeatable.",
        ),
    ] = None,
) -> None:
    if profiles:
        from graspctl.cli.common import fail
        from graspctl.errors import GraspctlError
        from graspctl.profiles import set_profile_dirs

        try:
            set_profile_dirs(profiles)
        except GraspctlError as e:
            raise fail(e) from None


for _name in _COMMAND_MODULES:
    try:
        _mod = importlib.import_module(_name)
    except ModuleNotFoundError as _e:  # a command module not written yet
        if _e.name != _name:
            raise
        continue
    _mod.register(app)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main() -> None:
    """The console entry point: the app, with Ctrl-C and SIGTERM anywhere (start-up, a
    calibration, an import) ending in one line and exit 130, never a traceback. Commands that
    must stop cleanly (a trial) install their own handlers while they run."""
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        app(prog_name="graspctl")  # standalone: exits with the command's code
    except KeyboardInterrupt:  # outside a command (inside one, `guarded` says the same)
        _exit_interrupted()
    except SystemExit as e:
        if e.code == 130:
            _exit_interrupted()
        raise


def _exit_interrupted() -> NoReturn:
    # CPython exits by re-raising SIGINT (status -2, not 130) when a KeyboardInterrupt went
    # through certain C frames (an import) even though we handled it; the command has already
    # cleaned up and said "interrupted", so end here with the documented code.
    from graspctl.cli.common import report_interrupted

    report_interrupted()  # typer turns a Ctrl-C outside our commands into a silent exit 130
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(130)

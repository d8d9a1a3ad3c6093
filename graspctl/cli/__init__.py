"""The graspctl command line: thin commands that parse, load profiles, call one function, render.

Each command module exposes ``register(app)``. User mistakes and rig failures arrive here as
:class:`~graspctl.errors.GraspctlError` and are printed as one line with a non-zero exit code.
"""

from __future__ import annotations

import importlib
import signal
import sys
from pathlib import Path
from typing import Annotated

import click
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
)

# Modules that add commands; each owns its own file.
_COMMAND_MODULES = (
    "graspctl.cli.profiles_cmd",
    "graspctl.cli.grasp",
    "graspctl.cli.batch",
    "graspctl.cli.calibrate",
    "graspctl.cli.analyze",
    "graspctl.cli.sim",
    "graspctl.cli.info",
)


@app.callback()
def _global_options(
    profiles: Annotated[
        list[Path] | None,
        typer.Option(
            "--profiles",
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
        code = app(prog_name="graspctl", standalone_mode=False)
    except KeyboardInterrupt:
        typer.echo("interrupted", err=True)
        sys.exit(130)
    except click.exceptions.Abort:
        typer.echo("interrupted", err=True)
        sys.exit(130)
    except click.exceptions.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except click.exceptions.Exit as e:
        sys.exit(e.exit_code)
    sys.exit(code if isinstance(code, int) else 0)

"""The graspctl command line: thin commands that parse, load profiles, call one function, render.

Each command module exposes ``register(app)``. User mistakes and rig failures arrive here as
:class:`~graspctl.errors.GraspctlError` and are printed as one line with a non-zero exit code.
"""

from __future__ import annotations

import importlib
import sys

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
)

for _name in _COMMAND_MODULES:
    try:
        _mod = importlib.import_module(_name)
    except ModuleNotFoundError as _e:  # a command module not written yet
        if _e.name != _name:
            raise
        continue
    _mod.register(app)


def main() -> None:  # pragma: no cover - console entry alternative
    sys.exit(app())

"""`graspctl profiles`: list, show and validate rig and object profiles."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
import yaml
from rich.console import Console
from rich.table import Table

from graspctl.cli.common import guarded
from graspctl.errors import GraspctlError, ProfileError
from graspctl.profiles import (
    PROFILES_DIR,
    list_profiles,
    load_object,
    load_rig,
    profile_to_data,
)

profiles_app = typer.Typer(
    help="List, show and validate rig and object profiles (YAML under profiles/).",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(profiles_app, name="profiles")


@profiles_app.command("list")
@guarded
def list_cmd() -> None:
    """List the rig and object profiles that ship with graspctl."""
    console = Console()
    table = Table(title=f"profiles in {PROFILES_DIR}")
    table.add_column("kind")
    table.add_column("name")
    table.add_column("description")
    for name in list_profiles("rigs"):
        table.add_row("rig", name, load_rig(name).description)
    for name in list_profiles("objects"):
        obj = load_object(name)
        table.add_row("object", name, f"{obj.label} ({obj.shape.kind}, {obj.mass_kg:g} kg)")
    console.print(table)


@profiles_app.command("show")
@guarded
def show_cmd(
    name: Annotated[str, typer.Argument(help="Profile name (e.g. sim, bottle) or a YAML path.")],
    kind: Annotated[str, typer.Option(help="rig or object; default: whichever has the name.")] = "",
) -> None:
    """Print a profile as loaded (with every default filled in)."""
    if kind not in ("", "rig", "object"):
        raise ProfileError("--kind", None, f"{kind!r} is not allowed; use rig or object")
    if kind == "rig" or (not kind and name in list_profiles("rigs")):
        data = profile_to_data(load_rig(name))
    else:
        data = profile_to_data(load_object(name))
    typer.echo(yaml.safe_dump(data, sort_keys=False))


@profiles_app.command("validate")
@guarded
def validate_cmd(
    paths: Annotated[
        list[Path] | None,
        typer.Argument(help="Profile files to check; default: every shipped profile."),
    ] = None,
) -> None:
    """Check profiles; each problem is printed as one line naming file, field and what is allowed.

    A file under a `rigs/` folder is checked as a rig profile, anything else as an object profile.
    """
    targets: list[tuple[str, str]] = []
    if paths:
        for p in paths:
            kind = "rig" if p.parent.name == "rigs" or _looks_like_rig(p) else "object"
            targets.append((kind, str(p)))
    else:
        targets += [
            ("rig", str(PROFILES_DIR / "rigs" / f"{n}.yaml")) for n in list_profiles("rigs")
        ]
        targets += [
            ("object", str(PROFILES_DIR / "objects" / f"{n}.yaml"))
            for n in list_profiles("objects")
        ]
    bad = 0
    for kind, path in targets:
        try:
            (load_rig if kind == "rig" else load_object)(path)
        except GraspctlError as e:
            bad += 1
            typer.echo(f"error: {e}", err=True)
        else:
            typer.echo(f"ok: {path} ({kind})")
    if bad:
        raise typer.Exit(code=2)


def _looks_like_rig(path: Path) -> bool:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return False
    return isinstance(data, dict) and "backend" in data

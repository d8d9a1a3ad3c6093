"""`graspctl profiles`: list, show and validate rig and object profiles.

Profiles are searched in ``--profiles DIR`` (the global option, :func:`use_profiles_option`),
then ``$GRASPCTL_PROFILES``, then the shipped ones (see :mod:`graspctl.profiles`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from graspctl.cli.common import guarded
from graspctl.errors import GraspctlError, ProfileError

profiles_app = typer.Typer(
    help="List, show and validate rig and object profiles (YAML under profiles/).",
    no_args_is_help=True,
)


_JSON_HELP = "Print one JSON document on stdout (problems still go to stderr)."


def register(app: typer.Typer) -> None:
    app.add_typer(profiles_app, name="profiles")


def use_profiles_option(dirs: list[Path] | None) -> None:
    """Apply the global ``--profiles DIR`` option (repeatable): those folders are searched first.

    For the CLI's callback; a folder that does not exist is a one-line ProfileError."""
    from graspctl.profiles import set_profile_dirs

    set_profile_dirs(dirs or [])


def error_lines(err: GraspctlError) -> list[str]:
    """One ``FILE: field: problem`` line per problem of ``err``."""
    return str(err).splitlines()


@profiles_app.command("list")
@guarded
def list_cmd(
    as_json: Annotated[bool, typer.Option("--json", help=_JSON_HELP)] = False,
) -> None:
    """List the rig and object profiles found (yours first, then the shipped ones)."""
    from rich.console import Console
    from rich.table import Table

    from graspctl.profiles import (
        FoundProfile,
        ObjectProfile,
        find_profiles,
        load_object,
        load_rig,
        profile_dirs,
    )

    console = Console()
    dirs = ", ".join(f"{d.path} ({d.origin})" for d in profile_dirs())
    table = Table(title=f"profiles in {dirs}")
    table.add_column("kind")
    table.add_column("name")
    table.add_column("from")
    table.add_column("description")
    invalid = 0
    rows: list[dict[str, object]] = []  # the --json document's entries
    found: list[FoundProfile] = [*find_profiles("rigs"), *find_profiles("objects")]
    for f in found:
        row: dict[str, object] = {"kind": f.kind[:-1], "name": f.name, "from": f.origin}
        row["path"] = str(f.path)
        rows.append(row)
        try:
            profile = (load_rig if f.kind == "rigs" else load_object)(str(f.path))
        except GraspctlError as e:
            invalid += 1
            first = error_lines(e)[0]
            row.update(valid=False, errors=error_lines(e))
            table.add_row(f.kind[:-1], f.name, f.origin, f"[red]invalid[/red]: {_escape(first)}")
            continue
        if isinstance(profile, ObjectProfile):
            what = f"{profile.label} ({profile.shape.kind}, {profile.mass_kg:g} kg)"
        else:
            what = profile.description
        row.update(valid=True, description=" ".join(what.split()))
        table.add_row(f.kind[:-1], f.name, f.origin, _escape(what))
    if as_json:
        searched = [{"path": str(d.path), "origin": d.origin} for d in profile_dirs()]
        typer.echo(json.dumps({"dirs": searched, "profiles": rows}, indent=1))
    else:
        console.print(table)
    if invalid:
        typer.echo(
            f"{invalid} profile(s) invalid; `graspctl profiles validate` lists every problem",
            err=True,
        )


def _escape(text: str) -> str:
    from rich.markup import escape

    return escape(" ".join(text.split()))


@profiles_app.command("show")
@guarded
def show_cmd(
    name: Annotated[str, typer.Argument(help="Profile name (e.g. sim, bottle) or a YAML path.")],
    kind: Annotated[str, typer.Option(help="rig or object; default: whichever has the name.")] = "",
    as_json: Annotated[bool, typer.Option("--json", help="Print it as JSON, not YAML.")] = False,
) -> None:
    """Print a profile as loaded (with every default filled in)."""
    import yaml

    from graspctl.profiles import (
        is_path,
        list_profiles,
        load_object,
        load_profile_file,
        load_rig,
        profile_to_data,
    )

    if kind not in ("", "rig", "object"):
        raise ProfileError("--kind", None, f"{kind!r} is not allowed; use rig or object")
    if kind == "rig" or (not kind and name in list_profiles("rigs")):
        data = profile_to_data(load_rig(name))
    elif kind == "object" or not is_path(name):
        data = profile_to_data(load_object(name))
    else:  # a file of either kind
        data = profile_to_data(load_profile_file(Path(name)))
    if as_json:
        typer.echo(json.dumps(data, indent=1))
    else:
        typer.echo(yaml.safe_dump(data, sort_keys=False))


@profiles_app.command("validate")
@guarded
def validate_cmd(
    paths: Annotated[
        list[Path] | None,
        typer.Argument(help="Profile files to check; default: every profile found."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help=_JSON_HELP)] = False,
) -> None:
    """Check profiles; every problem is printed as one line naming file, field and what is allowed.

    A file under a `rigs/` folder, or one with a `backend` key, is checked as a rig profile,
    anything else as an object profile. Exit 2 if any file has a problem.
    """
    from graspctl.profiles import ObjectProfile, find_profiles, load_profile_file

    targets = list(paths or [])
    if not targets:
        targets = [f.path for f in (*find_profiles("rigs"), *find_profiles("objects"))]
    bad = 0
    files: list[dict[str, object]] = []  # the --json document's entries
    for path in targets:
        try:
            profile = load_profile_file(path)
        except GraspctlError as e:
            bad += 1
            files.append({"path": str(path), "ok": False, "errors": error_lines(e)})
            for line in error_lines(e):
                typer.echo(f"error: {line}", err=True)
        else:
            kind = "object" if isinstance(profile, ObjectProfile) else "rig"
            files.append({"path": str(path), "ok": True, "kind": kind})
            if not as_json:
                typer.echo(f"ok: {path} ({kind})")
    if as_json:
        typer.echo(json.dumps({"ok": bad == 0, "files": files}, indent=1))
    if bad:
        raise typer.Exit(code=2)

"""`graspctl doctor`: check a real rig's wires before a trial, one line per check."""

from __future__ import annotations

from typing import Annotated

import typer

from graspctl.cli.common import guarded


def register(app: typer.Typer) -> None:
    app.command(
        "doctor",
        help=(
            "Check the real rig before a trial: ROS master, topics and their rates, BioTac md5, "
            "electrode count and PAC length, Shadow's trajectory controller off, the FSR "
            "Arduino's rate and frame errors, the UR reachable, in remote control and not "
            "protective-stopped. One line per check and a verdict; exit 0 when all pass, 5 if not."
        ),
    )(doctor_cmd)


@guarded
def doctor_cmd(
    rig_name: Annotated[str, typer.Option("--rig", help="Real rig profile.")] = "shadow",
    arm_host: Annotated[str | None, typer.Option(help="The UR controller's address.")] = None,
    fsr_port: Annotated[str | None, typer.Option(help="FSR Arduino port or pyserial URL.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Machine-readable output.")] = False,
) -> None:
    import json

    from graspctl.errors import ProfileError, RigError
    from graspctl.profiles import load_rig
    from graspctl.rig.factory import RigOptions

    profile = load_rig(rig_name)
    if profile.backend != "shadow":
        # A wrong --rig is the user's choice, not a failed check (exit 5 means "not ready"): the
        # simulated rig has no wires to check, so a usage error (exit 2).
        raise ProfileError(
            rig_name,
            "backend",
            f"{profile.backend!r}: doctor checks a real rig's wires (backend shadow); a "
            "simulated rig has none to check",
        )
    try:
        from graspctl.rig.shadow.doctor import run_checks
    except ModuleNotFoundError as e:
        raise RigError(f"doctor needs {e.name!r}: run .ci/install-ros (docs/real-rig.md)") from None
    checks = run_checks(profile, RigOptions(arm_host=arm_host, fsr_port=fsr_port))
    ok = all(c.ok is not False for c in checks)
    if as_json:
        typer.echo(json.dumps({"ok": ok, "checks": [c.to_dict() for c in checks]}))
    else:
        for c in checks:
            mark = "ok  " if c.ok else ("skip" if c.ok is None else "FAIL")
            typer.echo(f"{mark} {c.name:22s} {c.detail}")
        typer.echo("verdict: ready for a trial" if ok else "verdict: NOT ready (see FAIL lines)")
    if not ok:
        raise typer.Exit(5)

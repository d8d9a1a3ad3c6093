"""`graspctl render`: PNG frames of a simulated trial, rendered offscreen, to look at the grasp."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from graspctl.cli.common import guarded


def register(app: typer.Typer) -> None:
    app.command(
        "render",
        help=(
            "Render PNG frames of a simulated trial at the given simulated times, offscreen: the "
            "real controller's trial by default, or with --scripted the simulator's own scripted "
            "grasp-lift-hold (no controller). Needs EGL or OSMesa "
            "(Debian/Ubuntu: libegl1 + libegl-mesa0, or libosmesa6); MUJOCO_GL picks one."
        ),
    )(render_cmd)


def _parse_times(text: str) -> list[float]:
    from graspctl.errors import ProfileError

    try:
        times = sorted(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ProfileError("--times", None, f"{text!r}: give seconds separated by commas") from None
    if not times or times[0] < 0:
        raise ProfileError("--times", None, "give one or more times >= 0, e.g. 0,2,5")
    return times


@guarded
def render_cmd(
    object_name: Annotated[str, typer.Option("--object", "-o", help="Object profile.")] = "bottle",
    seed: Annotated[
        int, typer.Option(min=0, help="Simulator seed (placement, yaw, mass, noise).")
    ] = 0,
    out: Annotated[Path, typer.Option("--out", help="Folder for the PNG files.")] = Path("frames"),
    times: Annotated[
        str, typer.Option(help="Simulated times (s) to render, comma-separated.")
    ] = "0,2,5,9",
    camera: Annotated[
        str, typer.Option(help="Cameras, comma-separated: side, front, top.")
    ] = "side",
    rig_name: Annotated[str, typer.Option("--rig", help="Rig profile (a sim backend).")] = "sim",
    width: Annotated[int, typer.Option(min=32, max=1920)] = 640,
    height: Annotated[int, typer.Option(min=32, max=1080)] = 480,
    scripted: Annotated[
        bool,
        typer.Option("--scripted", help="Render the scripted grasp instead of the controller's."),
    ] = False,
) -> None:
    from graspctl.errors import RigError
    from graspctl.profiles import load_object, load_rig
    from graspctl.rig.sim import SimRig
    from graspctl.rig.sim.render import FrameGrabber
    from graspctl.rig.sim.scripted import ScriptParams, run_scripted

    rig_p = load_rig(rig_name)
    if rig_p.backend != "sim":
        raise RigError(f"rig {rig_p.name!r} is not simulated: render needs the sim backend")
    obj = load_object(object_name)
    ts = _parse_times(times)
    cams = [c.strip() for c in camera.split(",") if c.strip()]
    prefix = f"{obj.name}_s{seed}"
    if scripted:
        with SimRig(rig_p, obj, seed=seed) as rig:
            _check_cameras(rig, cams)
            with FrameGrabber(rig, ts, out, cams, prefix, width, height) as grab:
                try:
                    run_scripted(rig, ScriptParams(), keep_frames=False, stop_after_s=ts[-1] + 1e-3)
                finally:
                    grab.finish()
    else:
        from graspctl.session import TrialSetup, open_trial

        # The trial stops (aborted) just after the last frame: nothing more to look at.
        setup = TrialSetup(rig_name=rig_name, object_name=object_name, seed=seed,
                           max_duration_s=ts[-1] + 0.01)  # fmt: skip
        with open_trial(setup) as trial:
            _check_cameras(trial.rig, cams)
            with FrameGrabber(trial.rig, ts, out, cams, prefix, width, height) as grab:
                try:
                    trial.run()
                finally:
                    grab.finish()
        for p in grab.written:
            typer.echo(str(p))


def _check_cameras(rig: object, cams: list[str]) -> None:
    from graspctl.errors import RigError

    m = rig.physics[0]  # type: ignore[attr-defined]
    names = {m.camera(i).name for i in range(m.ncam)}
    bad = [c for c in cams if c not in names]
    if bad:
        raise RigError(f"unknown camera {bad[0]!r}; use: {', '.join(sorted(names))}")

"""`graspctl render`: PNG frames of a simulated trial, rendered offscreen, to look at the grasp."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from graspctl.cli.common import MAX_SEED, MAX_TRIAL_S, check_seconds, guarded

if TYPE_CHECKING:
    from graspctl.profiles import RigProfile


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
    sim_app = typer.Typer(help="The simulated rig as a service.", no_args_is_help=True)
    sim_app.command(
        "serve",
        help=(
            "Run the simulated rig in real time behind the real rig's wires (--ros): Shadow's "
            "ROS 1 topics on the master in ROS_MASTER_URI, the FSR Arduino's byte stream, a UR "
            "controller's RTDE/script/dashboard ports on --host, so that `graspctl grasp --rig "
            "shadow --arm-host HOST` runs unchanged against it (docs/real-rig.md). Needs ROS 1 "
            "(.ci/install-ros). Ends on Ctrl-C or after --duration."
        ),
    )(serve_cmd)
    app.add_typer(sim_app, name="sim")


def _parse_times(text: str) -> list[float]:
    from graspctl.errors import ProfileError

    try:
        times = sorted(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ProfileError("--times", None, f"{text!r}: give seconds separated by commas") from None
    if not times:
        raise ProfileError("--times", None, "give one or more times >= 0, e.g. 0,2,5")
    # Each becomes a nanosecond deadline of the trial: NaN cannot, 1e300 s overflows it, and
    # sorted() puts a NaN anywhere, so every time is checked, not the ends.
    for t in times:
        check_seconds("--times", t, 0.0, MAX_TRIAL_S)
    return times


def _parse_cameras(text: str) -> list[str]:
    """``side,top`` -> the cameras, each one the scene has; none named is an error (nothing
    would be rendered)."""
    from graspctl.errors import ProfileError
    from graspctl.rig.sim.scene import CAMERAS as SCENE_CAMERAS

    cams = list(dict.fromkeys(c.strip() for c in text.split(",") if c.strip()))
    allowed = ", ".join(SCENE_CAMERAS)
    if not cams:
        raise ProfileError("--camera", None, f"{text!r}: name at least one camera: {allowed}")
    for c in cams:
        if c not in SCENE_CAMERAS:
            raise ProfileError("--camera", None, f"unknown camera {c!r}; use: {allowed}")
    return cams


def _sim_rig(rig_name: str, command: str) -> RigProfile:
    """The rig profile ``rig_name``, which must be simulated: a real one is a usage error."""
    from graspctl.errors import ProfileError
    from graspctl.profiles import load_rig

    rig_p = load_rig(rig_name)
    if rig_p.backend != "sim":
        raise ProfileError(  # as batch says it
            rig_name, "backend", f"{rig_p.backend!r}: {command} needs a simulated rig (backend sim)"
        )
    return rig_p


@guarded
def render_cmd(
    object_name: Annotated[str, typer.Option("--object", "-o", help="Object profile.")] = "bottle",
    seed: Annotated[
        int,
        typer.Option(min=0, max=MAX_SEED, help="Simulator seed (placement, yaw, mass, noise)."),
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
    log: Annotated[
        Path | None,
        typer.Option(
            "--log",
            help="Draw a recorded simulated trial instead: its joints, arm height and the "
            "object's true pose at each --times (seconds from the log's start), in the scene "
            "rebuilt from the log's own profiles and seed (--object/--seed/--rig ignored).",
        ),
    ] = None,
) -> None:
    ts = _parse_times(times)
    cams = _parse_cameras(camera)
    if log is not None:
        from graspctl.rig.sim.log_render import render_log

        for p in render_log(log, ts, out, cams, width, height):
            typer.echo(str(p))
        return
    from graspctl.profiles import load_object
    from graspctl.rig.sim import SimRig
    from graspctl.rig.sim.render import FrameGrabber
    from graspctl.rig.sim.scripted import ScriptParams, run_scripted

    rig_p = _sim_rig(rig_name, "render")
    obj = load_object(object_name)
    prefix = f"{obj.name}_s{seed}"
    late: list[float] = []
    if scripted:
        with SimRig(rig_p, obj, seed=seed) as rig:
            _check_cameras(rig, cams)
            with FrameGrabber(rig, ts, out, cams, prefix, width, height) as grab:
                try:
                    run_scripted(rig, ScriptParams(), keep_frames=False, stop_after_s=ts[-1] + 1e-3)
                finally:
                    late = grab.finish()
                    end_s = rig.clock.now_ns() / 1e9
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
                    late = grab.finish()
                    end_s = trial.rig.clock.now_ns() / 1e9
    for p in grab.written:
        typer.echo(str(p))
    if late:
        shown = ", ".join(f"{t:g}" for t in late)
        typer.echo(
            f"note: the trial ended at {end_s:.2f} s; frames asked for at {shown} s show its "
            "last state",
            err=True,
        )


def _check_cameras(rig: object, cams: list[str]) -> None:
    from graspctl.rig.sim.render import check_cameras

    check_cameras(rig.physics[0], cams)  # type: ignore[attr-defined]


@guarded
def serve_cmd(
    ros: Annotated[
        bool, typer.Option("--ros", help="Serve over ROS 1 + RTDE (the only mode).")
    ] = False,
    object_name: Annotated[str, typer.Option("--object", "-o", help="Object profile.")] = "bottle",
    seed: Annotated[int, typer.Option(min=0, max=MAX_SEED, help="Simulator seed.")] = 0,
    host: Annotated[
        str, typer.Option(help="Loopback address for the UR ports and the FSR stream.")
    ] = "127.0.0.1",
    rig_name: Annotated[
        str, typer.Option("--rig", help="Rig profile simulated (a sim backend).")
    ] = "sim",
    serves: Annotated[
        str,
        typer.Option(help="The real rig profile whose calibration folder gets the pads' fsr.yaml."),
    ] = "shadow",
    duration: Annotated[
        float | None, typer.Option(min=0.1, help="Stop after this many seconds.")
    ] = None,
    absent: Annotated[
        str, typer.Option(help="Fingers whose BioTac reads disconnected, comma-separated.")
    ] = "",
    stop_tactile_after: Annotated[
        float | None,
        typer.Option(
            help="Fault injection: /rh/tactile stops this many seconds after the first hand command."
        ),
    ] = None,
    protective_stop_at: Annotated[
        float | None,
        typer.Option(help="Fault injection: the arm protective-stops at this lift height (m)."),
    ] = None,
) -> None:
    import ipaddress
    import json
    import math
    import shutil
    import signal

    from graspctl.errors import ProfileError, RigError
    from graspctl.profiles import load_object

    if not ros:
        raise ProfileError("--ros", None, "the stand-in serves ROS 1 + RTDE only; pass --ros")
    try:
        if not ipaddress.ip_address(host).is_loopback:
            raise ProfileError(
                "--host", None, f"{host}: the stand-in serves loopback addresses only"
            )
    except ValueError:
        raise ProfileError("--host", None, f"{host}: give a loopback IP, e.g. 127.0.0.1") from None
    # typer's min= lets NaN through (it compares false); the stand-in's timers need numbers.
    if duration is not None:
        check_seconds("--duration", duration, 0.1)
    if stop_tactile_after is not None:
        check_seconds("--stop-tactile-after", stop_tactile_after, 0.0)
    if protective_stop_at is not None and not math.isfinite(protective_stop_at):
        raise ProfileError("--protective-stop-at", None, "give a finite lift height in metres")
    rig_p = _sim_rig(rig_name, "sim serve")
    obj = load_object(object_name)
    try:
        import rospy  # noqa: F401
    except ModuleNotFoundError:
        raise RigError(
            "sim serve --ros needs ROS 1's rospy: run .ci/install-ros (docs/real-rig.md)"
        ) from None
    from graspctl.paths import calibration_dir
    from graspctl.rig.factory import fsr_calibration_path
    from graspctl.rig.shadow.ros_link import master_reachable, resolve_master_uri
    from graspctl.standin.server import Standin, StandinOptions

    uri = resolve_master_uri(None)
    if not master_reachable(uri):
        raise RigError(
            f"ROS master at {uri} is not reachable: start `rosmaster --core -p PORT` first"
        )
    # The stand-in's pads are the simulated ones: the served rig's FSR calibration must be theirs.
    target = calibration_dir(serves) / "fsr.yaml"
    if not target.exists():
        made = fsr_calibration_path(rig_p, calibration_dir(rig_name))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(made, target)
        typer.echo(f"stand-in: wrote the simulated pads' calibration to {target}", err=True)
    fingers = tuple(f.strip() for f in absent.split(",") if f.strip())
    opts = StandinOptions(host=host, duration_s=duration, stop_tactile_after_s=stop_tactile_after,
                          protective_stop_at_m=protective_stop_at, absent=fingers, seed=seed)  # fmt: skip
    standin = Standin(rig_p, obj, opts)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: standin.stop_event.set())
    standin.on_ready = lambda: typer.echo(
        f"stand-in: ready: {obj.name} seed {seed} on {uri}, UR at {host}; Ctrl-C ends", err=True
    )
    out = standin.run()
    typer.echo(json.dumps(out))

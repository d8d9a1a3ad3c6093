"""`graspctl import SOURCE`: a ROS 1 bag, a ROS 2 bag (MCAP, .db3 or bag folder) or a CSV of BioTac
channels into a graspctl log."""

# ruff: noqa: B008  (typer declares options as call defaults)

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer

from graspctl.cli.common import guarded

FORMATS = ("auto", "bag", "rosbag2", "csv")
_PROGRESS_MIN_BYTES = 2_000_000  # smaller files import in well under a second: no bar
# graspctl.importers.model.rate_range(), spelled out so --help does not import the importers
_RATES = "0.001 to 10000000 Hz"


def register(app: typer.Typer) -> None:
    app.command("import")(import_source)


@guarded
def import_source(
    source: Path = typer.Argument(
        ...,
        metavar="SOURCE",
        help="A ROS 1 bag (.bag), a ROS 2 bag (.mcap or .db3 file, or a bag folder with "
        "metadata.yaml) or a CSV of BioTac channels.",
    ),
    out: Path | None = typer.Option(
        None,
        "--out",
        "-o",
        metavar="FILE",
        help="The log to write (default: SOURCE with the suffix .mcap; an .mcap SOURCE gives "
        "SOURCE.graspctl.mcap).",
    ),
    fmt: str = typer.Option(
        "auto",
        "--format",
        metavar="FORMAT",
        help="bag (ROS 1), rosbag2, csv, or auto (.bag: bag; .mcap, .db3 or a folder with "
        "metadata.yaml: rosbag2; else csv).",
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        metavar="HZ",
        help="CSV frame rate, " + _RATES + " (default: a '# rate_hz: N' line in the file, else "
        "its time_s or stamp_ns column; without either the import refuses).",
    ),
    columns: str | None = typer.Option(
        None,
        "--columns",
        metavar="NAMES",
        help="CSV column names, comma-separated, for a file without a header row, e.g. "
        "'time_s,pdc,e1,...,e24' (names as in the header: [finger_]pdc, tdc, tac, e1..e24, "
        "pac1..pacK, time_s, stamp_ns).",
    ),
    finger: str = typer.Option(
        "ff",
        "--finger",
        metavar="FINGER",
        help="CSV: the finger of columns without a finger prefix (ff mf rf lf th).",
    ),
    pac_rate: float | None = typer.Option(
        None,
        "--pac-rate",
        metavar="HZ",
        help="PAC sample rate, " + _RATES + " (default: bags 2000, Shadow's; CSV K pac columns x "
        "the frame rate).",
    ),
    tactile_topic: str = typer.Option(
        "/rh/tactile", "--tactile-topic", metavar="TOPIC", help="Bag: BiotacAll topic."
    ),
    joints_topic: str = typer.Option(
        "/joint_states", "--joints-topic", metavar="TOPIC", help="Bag: JointState topic."
    ),
    object_label: str | None = typer.Option(
        None, "--object", metavar="LABEL", help="Object label for the log."
    ),
    rig: str | None = typer.Option(
        None,
        "--rig",
        metavar="RIG",
        help="Rig profile (name or YAML file) the recording was made with, stored in the log so "
        "analyze uses its slip channel, window and threshold (default: none; analyze then uses "
        "the defaults and says so).",
    ),
    force: bool = typer.Option(False, "--force", help="Overwrite OUT if it exists."),
    as_json: bool = typer.Option(False, "--json", help="Machine-readable result on stdout."),
) -> None:
    """Import a real recording: a ROS 1 or ROS 2 bag (/rh/tactile sr_robot_msgs/BiotacAll,
    /joint_states) or a CSV. Channels the source lacks are marked absent per finger and channel, never filled in;
    `graspctl analyze` then reads the log."""
    from graspctl.importers.model import (
        ImportSourceError,
        check_source,
        rate_ok,
        rate_range,
        write_log,
    )
    from graspctl.regular_file import output_problem

    if fmt not in FORMATS:
        raise ImportSourceError(f"--format {fmt!r}: allowed: {', '.join(FORMATS)}")
    from graspctl.importers.rosbag2 import is_graspctl_log, is_rosbag2

    check_source(source)  # before any open: a FIFO would block it, /dev/zero never ends
    if is_graspctl_log(source):
        raise ImportSourceError(
            f"{source}: already a graspctl log; give it to graspctl analyze as it is"
        )
    kind = fmt if fmt != "auto" else _kind(source, is_rosbag2(source))
    if source.is_dir() and kind != "rosbag2":
        raise ImportSourceError(f"{source}: a folder; only a rosbag2 bag folder can be imported")
    dest = out if out is not None else _default_out(source)
    problem = output_problem(dest, force, source=source)  # a hard link of the source counts
    if problem:
        raise ImportSourceError(f"{dest}: {problem}")
    for name, v in (("--rate", rate), ("--pac-rate", pac_rate)):
        if v is not None and not rate_ok(v):
            raise ImportSourceError(f"{name} {v:g}: allowed: a positive rate, {rate_range()}")
    extra: dict[str, Any] = {"object": object_label} if object_label else {}
    if rig is not None:  # before a long read: a wrong name fails at once
        from graspctl.profiles import load_rig, profile_to_data

        extra["profile"] = profile_to_data(load_rig(rig))  # ProfileError: one line, exit 2
    show = not as_json and sys.stderr.isatty() and _size(source) >= _PROGRESS_MIN_BYTES
    with _progress(show, f"reading {source.name}") as progress:
        if kind == "bag":
            from graspctl.importers.rosbag1 import read_bag

            imp = read_bag(
                source,
                tactile_topic=tactile_topic,
                joints_topic=joints_topic,
                pac_rate_hz=pac_rate or 2000.0,
                progress=progress,
            )
        elif kind == "rosbag2":
            from graspctl.importers.rosbag2 import read_bag2

            imp = read_bag2(
                source,
                tactile_topic=tactile_topic,
                joints_topic=joints_topic,
                pac_rate_hz=pac_rate or 2000.0,
                progress=progress,
            )
        else:
            from graspctl.importers.csv_biotac import read_csv

            names = [c.strip() for c in columns.split(",")] if columns else None
            imp = read_csv(
                source,
                rate_hz=rate,
                columns=names,
                finger=finger,
                pac_rate_hz=pac_rate,
                progress=progress,
            )
    with _progress(show, f"writing {dest.name}") as progress:
        counts = write_log(imp, dest, extra, progress)
    t0, t1 = imp.span_ns()
    result: dict[str, Any] = {
        "format": "graspctl.import/1",
        "source": str(source),
        "source_format": imp.source_format,
        "log": str(dest),
        "duration_s": (t1 - t0) / 1e9,
        "frames": imp.frame_counts(),
        "joint_states": len(imp.joints),
        "channels": imp.channels,
        "messages": counts,
        "source_info": imp.source_info,
        "warnings": imp.warnings,
    }
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    for w in imp.warnings:
        typer.echo(f"warning: {w}", err=True)
    typer.echo(
        f"{dest}: {sum(imp.frame_counts().values())} BioTac frames, "
        f"{len(imp.joints)} joint states, {result['duration_s']:.2f} s from {source}"
    )
    for f, ch in imp.channels.items():
        have = [c for c, p in ch.items() if p]
        missing = [c for c, p in ch.items() if not p]
        typer.echo(
            f"  {f}: {', '.join(have) or 'no channel'}"
            + (f" (absent: {', '.join(missing)})" if missing else "")
        )


def _kind(source: Path, rosbag2: bool) -> str:
    if source.suffix.lower() == ".bag":
        return "bag"
    return "rosbag2" if rosbag2 else "csv"


def _default_out(source: Path) -> Path:
    """SOURCE.mcap beside the source; an .mcap source (a ROS 2 bag) gets SOURCE.graspctl.mcap."""
    if source.is_dir():
        return source.parent / (source.name + ".mcap")
    if source.suffix.lower() == ".mcap":
        return source.with_name(source.stem + ".graspctl.mcap")
    return source.with_suffix(".mcap")


def _size(source: Path) -> int:
    if source.is_dir():
        return sum(p.stat().st_size for p in source.iterdir() if p.is_file())
    return source.stat().st_size


@contextmanager
def _progress(show: bool, label: str) -> Iterator[Callable[[int, int], None] | None]:
    if not show:
        yield None
        return
    from rich.console import Console
    from rich.progress import Progress

    with Progress(console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update

"""`graspctl info`: every path in use, the versions, the profiles found, the optional stacks."""

from __future__ import annotations

import json
from typing import Annotated, Any

import typer

from graspctl.cli.common import guarded

# Optional stacks: looked up with find_spec, never imported (info must stay instant).
_OPTIONAL = {
    "mujoco": "simulated rig",
    "rospy": "real hand over ROS 1 (Debian's python3-rospy)",
    "rtde_receive": "UR arm over RTDE (extra 'ur': ur-rtde)",
    "ray": "batches on a Ray cluster (extra 'ray')",
    "matplotlib": "plots (extra 'plot')",
    "serial": "FSR Arduino over serial (pyserial)",
}


def register(app: typer.Typer) -> None:
    app.command(
        "info",
        help=(
            "Show where graspctl keeps things (calibration per rig in the user data directory, "
            "logs in ./runs, profile folders searched), the versions, the rig and object "
            "profiles found, and which optional stacks are installed."
        ),
    )(info_cmd)


def _installed(module: str) -> bool:
    import importlib.util

    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def collect() -> dict[str, Any]:
    import platform
    from importlib.metadata import PackageNotFoundError, version

    import graspctl
    from graspctl import paths
    from graspctl.profiles import find_profiles, profile_dirs

    def ver(dist: str) -> str | None:
        try:
            return version(dist)
        except PackageNotFoundError:
            return None

    rigs = find_profiles("rigs")
    calib: dict[str, Any] = {}
    for r in rigs:
        d = paths.calibration_dir(r.name)
        calib[r.name] = {
            "dir": str(d),
            "fsr.yaml": (d / "fsr.yaml").is_file(),
            "biotac_tare.yaml": (d / "biotac_tare.yaml").is_file(),
        }
    return {
        "graspctl": graspctl.__version__,
        "python": platform.python_version(),
        "versions": {d: ver(d) for d in ("typer", "rich", "numpy", "scipy", "mujoco", "mcap")},
        "data_dir": str(paths.data_dir()),
        "data_dir_env": paths.DATA_DIR_ENV,
        "calibration": calib,
        "runs_dir": str(paths.RUNS_DIR.resolve()),
        "profile_dirs": [{"path": str(d.path), "origin": d.origin} for d in profile_dirs()],
        "rigs": [{"name": r.name, "path": str(r.path), "origin": r.origin} for r in rigs],
        "objects": [o.name for o in find_profiles("objects")],
        "optional": {m: _installed(m) for m in _OPTIONAL},
    }


@guarded
def info_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print it as one JSON object.")] = False,
) -> None:
    data = collect()
    if as_json:
        typer.echo(json.dumps(data, indent=2))
        return
    from rich.console import Console

    console = Console()
    console.print(f"graspctl {data['graspctl']} on Python {data['python']}")
    console.print(
        "versions: " + ", ".join(f"{k} {v or 'missing'}" for k, v in data["versions"].items())
    )
    console.print(f"data dir: {data['data_dir']}  (set ${data['data_dir_env']} to move it)")
    console.print(f"logs: {data['runs_dir']}  (--out to write elsewhere)")
    # Plain lines, not a table: the paths are the point, and a table cuts them at 80 columns.
    for r in data["rigs"]:
        c = data["calibration"][r["name"]]
        have = [f for f in ("fsr.yaml", "biotac_tare.yaml") if c[f]]
        console.print(f"rig {r['name']}: {r['path']} ({r['origin']})", soft_wrap=True)
        console.print(
            f"  calibration: {c['dir']} ({', '.join(have) if have else 'none yet'})",
            soft_wrap=True,
        )
    console.print(
        "profile folders searched: "
        + ", ".join(f"{d['path']} ({d['origin']})" for d in data["profile_dirs"])
    )
    console.print(f"objects: {', '.join(data['objects'])}")
    console.print(
        "optional: "
        + ", ".join(
            f"{m} {'yes' if ok else 'no'} ({_OPTIONAL[m]})" for m, ok in data["optional"].items()
        )
    )

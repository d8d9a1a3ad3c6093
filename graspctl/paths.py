"""Where graspctl keeps state: one answer for every command, independent of the working folder.

- **Calibration** is per rig and per machine, so it lives in the user's data directory:
  ``$GRASPCTL_DATA_DIR`` if set, else ``$XDG_DATA_HOME/graspctl``, else
  ``~/.local/share/graspctl``; a rig's files are in ``<data>/calibration/<rig name>/``. The
  CLI's ``--calibration DIR`` overrides it for one command. (Before this module calibration was
  resolved against the working folder, so running from another folder silently made another.)
- **Logs** are the user's results and go where the user works: ``./runs`` unless ``--out`` says
  otherwise.
- **Profiles**: see :mod:`graspctl.profiles` (shipped ones, ``--profiles DIR`` /
  ``$GRASPCTL_PROFILES``, or a path).

``graspctl info`` prints every path in use.
"""

from __future__ import annotations

import os
from pathlib import Path

DATA_DIR_ENV = "GRASPCTL_DATA_DIR"
RUNS_DIR = Path("runs")


def data_dir() -> Path:
    explicit = os.environ.get(DATA_DIR_ENV)
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_DATA_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".local" / "share"
    return base / "graspctl"


def calibration_dir(rig_name: str, override: Path | None = None) -> Path:
    """The folder holding ``fsr.yaml`` and ``biotac_tare.yaml`` for rig ``rig_name``."""
    if override is not None:
        return override
    return data_dir() / "calibration" / _safe_component(rig_name)


def _safe_component(name: str) -> str:
    # A rig name that is a path (a user's YAML file) is reduced to its stem; never escapes.
    stem = Path(name).stem if ("/" in name or name.endswith((".yaml", ".yml"))) else name
    cleaned = "".join(c if c.isalnum() or c in "-_." else "_" for c in stem).strip(".")
    return cleaned or "rig"

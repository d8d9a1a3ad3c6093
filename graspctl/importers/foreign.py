"""``graspctl analyze`` on an MCAP graspctl did not write: a ROS 2 bag (``ros2 bag record`` on a
Shadow hand, or behind ``ros1_bridge``) with ``/rh/tactile`` ``sr_robot_msgs/msg/BiotacAll``.

Such a file is imported as ``graspctl import`` would (:mod:`graspctl.importers.rosbag2`) into a
temporary log, which is analysed and deleted; the analysis is named by the file given and says
so in a warning. ``graspctl import FILE`` keeps the log (and takes ``--rig`` for the profile's
slip settings, ``--tactile-topic`` for another topic).
"""

from __future__ import annotations

import dataclasses
import struct
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from graspctl.errors import RecordingError

if TYPE_CHECKING:
    from graspctl.analysis.analyze import LogAnalysis

_MAGIC = b"\x89MCAP0\r\n"  # https://mcap.dev/spec: magic, then the Header record (opcode 0x01)


def is_foreign_mcap(path: Path) -> bool:
    """A ROS 2 MCAP graspctl did not write: header profile ``ros2`` (read from the first bytes)
    and no graspctl metadata (a graspctl log has the ros2 profile too)."""
    from graspctl.importers.rosbag2 import is_graspctl_log

    return _ros2_profile(path) and not is_graspctl_log(path)


def _ros2_profile(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            head = f.read(64)
    except OSError:
        return False
    if not head.startswith(_MAGIC) or len(head) < 22 or head[8] != 0x01:
        return False
    (n,) = struct.unpack_from("<I", head, 17)  # opcode u8, record length u64, profile string
    return head[21 : 21 + n] == b"ros2"


def analyze_imported(path: Path, analyze: Callable[[Path], LogAnalysis]) -> LogAnalysis:
    """Import ``path`` into a temporary graspctl log, run ``analyze`` on it, name the result by
    ``path``; an import failure is one RecordingError line naming ``path``."""
    from graspctl.importers.model import ImportSourceError, write_log
    from graspctl.importers.rosbag2 import read_bag2

    try:
        imp = read_bag2(
            path, topic_hint=f"graspctl import {path} --tactile-topic TOPIC reads another topic"
        )
    except ImportSourceError as e:
        raise RecordingError(f"not a graspctl log nor a ROS 2 bag analyze reads: {e}") from None
    with tempfile.TemporaryDirectory(prefix="graspctl-analyze-") as d:
        tmp = Path(d) / (path.stem + ".mcap")
        write_log(imp, tmp)
        a = analyze(tmp)
    note = (
        f"{path}: not a graspctl log; a ROS 2 bag, imported into a temporary log for this "
        f"analysis (graspctl import {path} keeps one, --rig sets its profile)"
    )
    warnings = (note, *imp.warnings, *(w.replace(str(tmp), str(path)) for w in a.warnings))
    return dataclasses.replace(a, path=path, warnings=warnings)

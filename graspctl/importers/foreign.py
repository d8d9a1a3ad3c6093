"""``graspctl analyze`` on an MCAP graspctl did not write: a ROS 2 bag (``ros2 bag record`` on a
Shadow hand, or behind ``ros1_bridge``) with ``/rh/tactile`` ``sr_robot_msgs/msg/BiotacAll``.

Such a file is imported as ``graspctl import`` would (:mod:`graspctl.importers.rosbag2`) into a
temporary log, which is analysed and deleted; the analysis is named by the file given and says
so in a warning. ``graspctl import FILE`` keeps the log (and takes ``--rig`` for the profile's
slip settings, ``--tactile-topic`` for another topic).

A file graspctl wrote (its MCAP header names the graspctl library) is never treated as foreign:
a graspctl log cut off before its metadata is reported as the truncated log it is, not as a ROS
2 bag that fails to read.
"""

from __future__ import annotations

import dataclasses
import struct
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from graspctl.errors import RecordingError
from graspctl.regular_file import open_regular

if TYPE_CHECKING:
    from graspctl.analysis.analyze import LogAnalysis

_MAGIC = b"\x89MCAP0\r\n"  # https://mcap.dev/spec: magic, then the Header record (opcode 0x01)


def is_foreign_mcap(path: Path) -> bool:
    """A ROS 2 MCAP graspctl did not write: header profile ``ros2``, a library other than
    graspctl's (read from the first bytes) and no graspctl metadata (a graspctl log has the
    ros2 profile too)."""
    from graspctl.importers.rosbag2 import is_graspctl_log

    head = _header(path)
    if head is None or head[0] != b"ros2" or head[1].startswith(b"graspctl"):
        return False
    return not is_graspctl_log(path)


def _header(path: Path) -> tuple[bytes, bytes] | None:
    """(profile, library) of the MCAP header record, or None (not MCAP, cut off, or not a
    regular file: a FIFO would block the open)."""
    try:
        with open_regular(path) as f:
            head = f.read(512)
    except (OSError, ValueError):  # NotARegularFile is an OSError too
        return None
    if not head.startswith(_MAGIC) or len(head) < 21 or head[8] != 0x01:
        return None
    # opcode u8, record length u64, then two strings (u32 length, bytes): profile, library
    (n,) = struct.unpack_from("<I", head, 17)
    library = b""
    if len(head) >= 25 + n:
        (m,) = struct.unpack_from("<I", head, 21 + n)
        library = head[25 + n : 25 + n + m]
    return head[21 : 21 + n], library


def _truncated(path: Path) -> bool:
    """No MCAP end magic: the file was cut off (a recording that did not finish)."""
    try:
        with open(path, "rb") as f:
            size = f.seek(0, 2)
            f.seek(max(0, size - len(_MAGIC)))
            return size < 2 * len(_MAGIC) or f.read() != _MAGIC
    except OSError:
        return False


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
        if _truncated(path):
            raise RecordingError(
                f"{path}: truncated MCAP file (it ends before the MCAP footer: the recording "
                "did not finish); not a graspctl log, and not readable as a ROS 2 bag"
            ) from None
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

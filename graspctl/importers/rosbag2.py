"""ROS 2 bags (rosbag2): an MCAP file, a ``.db3`` file, or a bag folder (``metadata.yaml`` with
its ``.mcap`` or ``.db3`` files), as ``ros2 bag record`` writes them on a Shadow hand or behind
``ros1_bridge``: ``/rh/tactile`` ``sr_robot_msgs/msg/BiotacAll`` and, optionally,
``/joint_states`` ``sensor_msgs/msg/JointState``.

Read with ``rosbags`` (the ``import`` extra; its rosbag2 reader opens a bare ``.mcap`` or
``.db3`` file without ``metadata.yaml``); messages are CDR, decoded with the bag's own ``.msg``
definition where it carries one (:mod:`graspctl.importers.bags`, shared with ROS 1 bags, which
also says what stamps and absent channels mean).

A graspctl log is itself a ``ros2``-profile MCAP with ``/rh/tactile`` (docs/log-format.md):
it is refused here with one line (:func:`is_graspctl_log`), since importing it again would drop
its controller state, events and truth.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from graspctl.importers.bags import (
    JOINTS_TOPIC,
    SHADOW_PAC_RATE_HZ,
    TACTILE_TOPIC,
    read_connections,
)
from graspctl.importers.model import ImportedLog, ImportSourceError, Progress, check_source

STORAGE_SUFFIXES = (".mcap", ".db3")


def is_rosbag2(path: Path) -> bool:
    """A rosbag2 source by its shape: a folder with metadata.yaml, or a .mcap / .db3 file."""
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    return path.suffix.lower() in STORAGE_SUFFIXES


def is_graspctl_log(path: Path) -> bool:
    """An MCAP file graspctl wrote: it carries the ``graspctl`` metadata record with a format."""
    if not path.is_file() or path.suffix.lower() != ".mcap":
        return False
    from graspctl.errors import RecordingError
    from graspctl.recording import schemas as S
    from graspctl.recording.container import ContainerReader

    try:
        c = ContainerReader(path)
    except RecordingError:
        return False
    try:
        return "graspctl_format" in c.metadata.get(S.METADATA_NAME, {})
    finally:
        c.close()


def _rosbags() -> Any:
    try:
        import rosbags.rosbag2 as rb2
    except ModuleNotFoundError:
        raise ImportSourceError(
            "reading ROS 2 bags needs rosbags: pip install 'graspctl[import]'"
        ) from None
    return rb2


def read_bag2(
    path: Path,
    *,
    tactile_topic: str = TACTILE_TOPIC,
    joints_topic: str = JOINTS_TOPIC,
    pac_rate_hz: float = SHADOW_PAC_RATE_HZ,
    progress: Progress | None = None,
    topic_hint: str = "give --tactile-topic",
) -> ImportedLog:
    if is_graspctl_log(path):
        raise ImportSourceError(
            f"{path}: already a graspctl log; give it to graspctl analyze as it is"
        )
    check_source(path)  # a FIFO would block rosbags' open, a device never ends
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise ImportSourceError(f"{path}: a folder without metadata.yaml; not a rosbag2 bag")
    rb2 = _rosbags()
    try:
        reader = rb2.Reader(path)
        reader.open()
    except Exception as e:  # noqa: BLE001 - rosbags raises its own errors for a bad file
        why = " ".join(str(e).split()) or type(e).__name__
        raise ImportSourceError(f"{path}: not a readable ROS 2 bag ({why})") from None
    try:
        imp = read_connections(
            reader,
            path,
            "rosbag2",
            tactile_topic=tactile_topic,
            joints_topic=joints_topic,
            pac_rate_hz=pac_rate_hz,
            progress=progress,
            topic_hint=topic_hint,
        )
        imp.source_info["ros_distro"] = reader.ros_distro
        return imp
    finally:
        reader.close()

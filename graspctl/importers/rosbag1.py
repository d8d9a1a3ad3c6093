"""ROS 1 bags: Shadow's ``/rh/tactile`` (``sr_robot_msgs/BiotacAll``) and ``/joint_states``.

Read with ``rosbags`` (the ``import`` extra, pure Python, no ROS install); what the message
layout, stamps and absent channels mean is shared with ROS 2 bags in
:mod:`graspctl.importers.bags`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from graspctl.importers.bags import (
    BIOTAC_ALL,
    JOINTS_TOPIC,
    MSG_DIR,
    SHADOW_PAC_RATE_HZ,
    TACTILE_TOPIC,
    read_connections,
    shadow_types,
)
from graspctl.importers.model import ImportedLog, ImportSourceError, Progress, check_source

__all__ = [
    "BIOTAC_ALL",
    "JOINTS_TOPIC",
    "MSG_DIR",
    "SHADOW_PAC_RATE_HZ",
    "TACTILE_TOPIC",
    "read_bag",
    "shadow_types",
]


def _rosbags() -> Any:
    try:
        import rosbags.rosbag1 as rb1
    except ModuleNotFoundError:
        raise ImportSourceError(
            "reading ROS 1 bags needs rosbags: pip install 'graspctl[import]'"
        ) from None
    return rb1


def read_bag(
    path: Path,
    *,
    tactile_topic: str = TACTILE_TOPIC,
    joints_topic: str = JOINTS_TOPIC,
    pac_rate_hz: float = SHADOW_PAC_RATE_HZ,
    progress: Progress | None = None,
) -> ImportedLog:
    check_source(path)  # a FIFO would block rosbags' open, a device never ends
    rb1 = _rosbags()
    try:
        reader = rb1.Reader(path)
        reader.open()
    except Exception as e:  # noqa: BLE001 - rosbags raises its own errors for a bad file
        raise ImportSourceError(f"{path}: not a readable ROS 1 bag ({e})") from None
    try:
        return read_connections(
            reader,
            path,
            "rosbag1",
            tactile_topic=tactile_topic,
            joints_topic=joints_topic,
            pac_rate_hz=pac_rate_hz,
            progress=progress,
        )
    finally:
        reader.close()

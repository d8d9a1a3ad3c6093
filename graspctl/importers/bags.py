"""What ROS 1 and ROS 2 bags share: Shadow's ``/rh/tactile`` ``sr_robot_msgs/msg/BiotacAll`` and
``/joint_states`` ``sensor_msgs/msg/JointState``, read from an open ``rosbags`` reader into an
:class:`~graspctl.importers.model.ImportedLog`.

Each connection is decoded with the message definition the bag itself carries (a bag from
another version of ``sr_robot_msgs`` decodes by its own layout); a connection without one (or
with one rosbags cannot parse) uses the definitions shipped in ``graspctl/rig/shadow/msg``.
Fields are read by name, so an older ``Biotac`` without ``pac[]`` gives PAC from
``pac0``/``pac1`` and one without ``electrodes`` marks them absent.

``tactiles[i]`` is finger ``FINGERS[i]`` (ff, mf, rf, lf, th: Shadow's order, docs/sensors.md).
A finger's frame stamp is the message's ``header.stamp`` (the bag's receive time where the
stamp is zero). PAC: the frame's samples end at the frame stamp, at ``pac_rate_hz``
(Shadow's hand samples PAC at 2 kHz, docs/sensors.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from graspctl.frames import FINGERS, N_ELECTRODES, BioTacFrame, JointState
from graspctl.importers.model import (
    ABSENT_VALUE,
    BIOTAC_CHANNELS,
    ImportedLog,
    ImportSourceError,
    Progress,
)

TACTILE_TOPIC = "/rh/tactile"
JOINTS_TOPIC = "/joint_states"
SHADOW_PAC_RATE_HZ = 2000.0
BIOTAC_ALL = "sr_robot_msgs/msg/BiotacAll"
MSG_DIR = Path(__file__).resolve().parent.parent / "rig" / "shadow" / "msg"

BagKind = Literal["rosbag1", "rosbag2"]


def shadow_types() -> dict[str, Any]:
    """sr_robot_msgs Biotac and BiotacAll from the shipped .msg files, for rosbags' typestore."""
    from rosbags.typesys import get_types_from_msg

    types: dict[str, Any] = {}
    for name in ("Biotac", "BiotacAll"):
        text = (MSG_DIR / f"{name}.msg").read_text()
        types.update(get_types_from_msg(text, f"sr_robot_msgs/msg/{name}"))
    return types


def _typestore(kind: BagKind, wanted: list[Any]) -> Any:
    """A typestore that knows every wanted connection's type: the bag's own definition where it
    carries a ``.msg`` one, else the shipped sr_robot_msgs (JointState is in the base store)."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    base = Stores.ROS1_NOETIC if kind == "rosbag1" else Stores.LATEST
    store = get_typestore(base)
    for c in wanted:
        md = getattr(c, "msgdef", None)
        defn = getattr(md, "data", "") or ""
        # A ROS 2 bag may carry IDL (or nothing); only .msg text is parsed, the rest falls back.
        is_msg = kind == "rosbag1" or getattr(md, "format", None) == MessageDefinitionFormat.MSG
        try:
            types = get_types_from_msg(defn, c.msgtype) if defn and is_msg else shadow_types()
            store.register(types)
        except Exception:  # noqa: BLE001 - conflicting/odd definition: use ours
            store = get_typestore(base)
            store.register(shadow_types())
    return store


def read_connections(
    reader: Any,
    path: Path,
    kind: BagKind,
    *,
    tactile_topic: str = TACTILE_TOPIC,
    joints_topic: str = JOINTS_TOPIC,
    pac_rate_hz: float = SHADOW_PAC_RATE_HZ,
    progress: Progress | None = None,
    topic_hint: str = "give --tactile-topic",
) -> ImportedLog:
    """Read an open rosbags reader (ROS 1 ``Reader`` or rosbag2 ``Reader``) of ``path``."""
    src = str(path)
    conns = {c.topic: c for c in reader.connections}
    if tactile_topic not in conns:
        have = ", ".join(sorted(conns)) or "none"
        raise ImportSourceError(
            f"{src}: no {tactile_topic} topic (topics in the bag: {have}); {topic_hint}"
        )
    tconn = conns[tactile_topic]
    if tconn.msgtype != BIOTAC_ALL:
        raise ImportSourceError(f"{src}: {tactile_topic} is {tconn.msgtype}; allowed: {BIOTAC_ALL}")
    wanted = [tconn] + ([conns[joints_topic]] if joints_topic in conns else [])
    store = _typestore(kind, wanted)
    decode = store.deserialize_ros1 if kind == "rosbag1" else store.deserialize_cdr
    imp = ImportedLog(kind, path)
    total = max(1, sum(c.msgcount for c in wanted))
    first: int | None = None
    raw_frames: list[tuple[int, int, Any]] = []  # (stamp, finger index, Biotac)
    raw_joints: list[tuple[int, Any]] = []
    for n, (conn, bag_t, raw) in enumerate(reader.messages(connections=wanted), start=1):
        try:
            msg: Any = decode(raw, conn.msgtype)
        except Exception as e:  # noqa: BLE001
            raise ImportSourceError(
                f"{src}: {conn.topic}: message at {bag_t} ns cannot be decoded ({e})"
            ) from None
        st = msg.header.stamp
        stamp = int(st.sec) * 1_000_000_000 + int(st.nanosec) or int(bag_t)
        first = stamp if first is None else min(first, stamp)
        if conn.topic == tactile_topic:
            for i, tac in enumerate(msg.tactiles[: len(FINGERS)]):
                raw_frames.append((stamp, i, tac))
        else:
            raw_joints.append((stamp, msg))
        if progress is not None and n % 2000 == 0:
            progress(n, total)
    if not raw_frames:
        raise ImportSourceError(f"{src}: {tactile_topic} has no messages")
    t0 = first or 0
    imp.biotac, imp.channels = frames_from_biotacs(raw_frames, t0, pac_rate_hz, src)
    imp.joints = [joint_state(st - t0, m) for st, m in raw_joints]
    imp.source_info = {
        "start_unix_ns": t0,
        "tactile_topic": tactile_topic,
        "joints_topic": joints_topic if raw_joints else None,
        "pac_rate_hz": pac_rate_hz,
    }
    if not raw_joints:
        imp.warnings.append(f"{src}: no {joints_topic} messages; the log has no joint states")
    if progress is not None:
        progress(total, total)
    return imp


def frames_from_biotacs(
    raw: list[tuple[int, int, Any]], t0: int, pac_rate: float, src: str
) -> tuple[list[BioTacFrame], dict[str, dict[str, bool]]]:
    """Frames per finger with absent channels marked (module docstring of model)."""
    by_finger: dict[int, list[tuple[int, Any]]] = {}
    for stamp, i, tac in raw:
        by_finger.setdefault(i, []).append((stamp, tac))
    frames: list[BioTacFrame] = []
    channels: dict[str, dict[str, bool]] = {}
    for i, items in sorted(by_finger.items()):
        finger = FINGERS[i]
        pdc = np.array([int(getattr(t, "pdc", ABSENT_VALUE)) for _, t in items])
        sensor = bool(np.any(pdc != ABSENT_VALUE))  # Shadow: -9784 on every frame = no BioTac
        n_el = {len(getattr(t, "electrodes", ())) for _, t in items}
        if len(n_el) > 1 or (n_el and next(iter(n_el)) not in (0, N_ELECTRODES)):
            raise ImportSourceError(
                f"{src}: BioTac {finger}: electrodes arrays of {sorted(n_el)} values; "
                f"allowed: {N_ELECTRODES} (BioTac SP) or none"
            )
        has_pac_array = any(len(getattr(t, "pac", ())) for _, t in items)
        has_pac01 = all(hasattr(t, "pac0") for _, t in items)
        present = {
            "pdc": sensor,
            "tdc": sensor and all(hasattr(t, "tdc") for _, t in items),
            "tac": sensor and all(hasattr(t, "tac") for _, t in items),
            "electrodes": sensor and n_el == {N_ELECTRODES},
            "pac": sensor and (has_pac_array or has_pac01),
        }
        channels[finger] = {c: bool(present[c]) for c in BIOTAC_CHANNELS}
        no_el = np.zeros(0, np.int32)
        no_pac = np.zeros(0, np.int32)
        for stamp, t in items:
            if present["pac"]:
                pac = (
                    np.asarray(t.pac, np.int32)
                    if has_pac_array
                    else np.array([t.pac0, t.pac1], np.int32)
                )
            else:
                pac = no_pac
            st = stamp - t0
            frames.append(
                BioTacFrame(
                    finger=finger,
                    stamp_ns=st,
                    pdc=int(t.pdc) if present["pdc"] else ABSENT_VALUE,
                    tdc=int(t.tdc) if present["tdc"] else ABSENT_VALUE,
                    tac=int(t.tac) if present["tac"] else ABSENT_VALUE,
                    electrodes=np.asarray(t.electrodes, np.int32)
                    if present["electrodes"]
                    else no_el,
                    pac=pac,
                    pac_start_ns=st - round((pac.shape[0] - 1) * 1e9 / pac_rate)
                    if pac.size
                    else st,
                    pac_rate_hz=pac_rate,
                )
            )
    return frames, channels


def joint_state(stamp_ns: int, m: Any) -> JointState:
    names = [str(n) for n in m.name]
    pos = list(np.asarray(m.position, np.float64))
    eff = list(np.asarray(m.effort, np.float64))
    return JointState(
        stamp_ns=stamp_ns,
        position_rad=dict(zip(names, (float(v) for v in pos), strict=False)),
        effort_nm=dict(zip(names, (float(v) for v in eff), strict=False)) if eff else {},
    )

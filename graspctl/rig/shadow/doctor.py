"""``graspctl doctor --rig shadow``: what a lab needs to know before a trial on the real rig.

Each check returns one :class:`Check` (name, ok, one-line detail); nothing here raises for a
failed check. Checks that need an earlier one (topic rates need the master) are skipped with
``ok=None`` when it failed.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from typing import Any

from graspctl.errors import GraspctlError
from graspctl.profiles import RigProfile
from graspctl.rig.factory import RigOptions

SAMPLE_S = 1.0


@dataclass
class Check:
    name: str
    ok: bool | None  # None: skipped
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return {"check": self.name, "ok": self.ok, "detail": self.detail}


def run_checks(profile: RigProfile, options: RigOptions) -> list[Check]:
    from graspctl.rig.shadow.hand import STANDIN_PARAM
    from graspctl.rig.shadow.messages import BIOTAC_ALL_MD5, biotac_classes
    from graspctl.rig.shadow.ros_link import RosLink, master_reachable, resolve_master_uri

    out: list[Check] = []
    ros = profile.ros
    try:
        uri = resolve_master_uri(options.ros_master_uri)
    except GraspctlError as e:
        return [Check("ros master", False, str(e))]
    if not master_reachable(uri):
        out.append(Check("ros master", False, f"{uri} not reachable"))
        return [*out, *_ur_checks(profile, options)]
    out.append(Check("ros master", True, uri))
    link = RosLink(uri, node_name="graspctl_doctor")
    standin: Any = None
    try:
        link.connect()
        topics = link.published_topics()
        traj = ros.trajectory_state_topic in topics
        out.append(
            Check(
                "trajectory controller",
                not traj,
                "running: relaunch the hand with hand_trajectory:=false" if traj else "not running",
            )
        )
        bufs = {}
        for t in (ros.tactile_topic, ros.joint_states_topic):
            if t in topics:
                bufs[t] = link.subscribe_raw(t)
            else:
                out.append(Check(t, False, "not published"))
        time.sleep(SAMPLE_S)
        for t, b in bufs.items():
            rate = b.received / SAMPLE_S
            out.append(Check(t, rate > 0, f"{topics[t]} at {rate:.0f} Hz"))
        tb = bufs.get(ros.tactile_topic)
        if tb is not None and tb.queue:
            first = tb.queue[0]
            out.append(
                Check(
                    "biotac md5",
                    first.md5sum == BIOTAC_ALL_MD5,
                    f"publisher {first.publisher} sends {first.md5sum} (graspctl: {BIOTAC_ALL_MD5})",
                )
            )
            if first.md5sum == BIOTAC_ALL_MD5:
                _, cls = biotac_classes()
                msg = cls().deserialize(first.data)
                n_el = sorted({len(x.electrodes) for x in msg.tactiles})
                pac = sorted({len(x.pac) for x in msg.tactiles})
                out.append(
                    Check(
                        "biotac electrodes",
                        n_el == [ros.electrodes],
                        f"{n_el} per finger (profile ros.electrodes {ros.electrodes})",
                    )
                )
                out.append(Check("biotac pac", bool(pac) and pac[0] > 0, f"{pac} samples/msg"))
        standin = link.get_param(STANDIN_PARAM)
    except GraspctlError as e:
        out.append(Check("ros", False, str(e)))
    finally:
        link.close()
    out.append(_fsr_check(profile, options, standin))
    return [*out, *_ur_checks(profile, options)]


def _fsr_check(profile: RigProfile, options: RigOptions, standin: Any) -> Check:
    from graspctl.rig.serial.arduino import ArduinoFsrRig

    url = options.fsr_port or (standin.get("fsr_url") if isinstance(standin, dict) else None)
    url = url or profile.serial.port
    rig = ArduinoFsrRig(url, baud=profile.serial.baud, timeout_s=profile.serial.timeout_s)
    try:
        with rig:
            n = 0
            t_end = time.monotonic() + SAMPLE_S
            while time.monotonic() < t_end:
                n += len(rig.read_fsr())
                time.sleep(0.01)
        st = rig.stats
        return Check(
            "fsr arduino", n > 0 and st.faults == 0, f"{url}: {n / SAMPLE_S:.0f} Hz, {st.line()}"
        )
    except GraspctlError as e:
        return Check("fsr arduino", False, str(e))


def _ur_checks(profile: RigProfile, options: RigOptions) -> list[Check]:
    from graspctl.rig.ur.arm import SAFETY_MODES, port_open

    host = options.arm_host or profile.ur.host
    p = profile.ur
    if not port_open(host, p.rtde_port, p.connect_timeout_s):
        return [Check("ur reachable", False, f"{host}:{p.rtde_port} (RTDE) not reachable")]
    out = [Check("ur reachable", True, f"{host}:{p.rtde_port}")]
    try:
        with socket.create_connection((host, 29999), timeout=p.connect_timeout_s) as s:
            s.recv(4096)
            s.sendall(b"is in remote control\n")
            ans = s.recv(4096).decode().strip()
        out.append(Check("ur remote control", ans == "true", ans))
    except OSError as e:
        out.append(Check("ur remote control", False, f"dashboard 29999: {e}"))
    try:
        import rtde_receive

        r = rtde_receive.RTDEReceiveInterface(
            host,
            p.rtde_frequency_hz,
            ["timestamp", "safety_mode", "safety_status_bits", "robot_mode"],
        )
        time.sleep(0.1)
        mode = int(r.getSafetyMode())
        ps = bool(r.isProtectiveStopped())
        r.disconnect()
        out.append(Check("ur safety", mode in (1, 2) and not ps, SAFETY_MODES.get(mode, str(mode))))
    except (ModuleNotFoundError, RuntimeError) as e:
        out.append(Check("ur safety", False, str(e)))
    return out

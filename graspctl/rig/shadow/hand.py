"""Shadow hand parts over ROS 1: BioTac frames, joint states, position commands, stand-in truth.

Topics and controllers (Shadow's sr_robot_msgs and sr_config; docs/real-rig.md):

- ``/rh/tactile`` ``sr_robot_msgs/BiotacAll``: ``Biotac[5]`` in the order FF, MF, RF, LF, TH,
  usually 100 Hz, each carrying the ~20 PAC samples (2 kHz) taken since the previous message.
- ``/joint_states``: rh_FFJ1..4 .. rh_THJ1..5, rh_WRJ1..2 (J1 and J2 separately).
- Position targets, ``std_msgs/Float64``: ``/sh_rh_{ff,mf,rf,lf}j{0,3,4}_position_controller/
  command`` and ``/sh_rh_thj{1..5}_position_controller/command``. A finger's J0 controller
  drives J1 + J2 together (the sum; the hand splits it, J2 first).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from graspctl.errors import RigError, SensorAbsentError
from graspctl.frames import FINGERS, BioTacFrame, HandCommand, JointState, SimTruth, joint_name
from graspctl.profiles import RigProfile, RosParams
from graspctl.rig.base import JointLimit, RigClock, check_hand_command
from graspctl.rig.shadow.messages import BIOTAC_ALL_MD5, BIOTAC_ALL_TYPE, biotac_classes
from graspctl.rig.shadow.ros_link import LatestBuffer, RawBuffer, RosLink

STANDIN_TRUTH_TOPIC = "/graspctl_standin/truth"
"""The stand-in (``graspctl sim serve --ros``) publishes its physics truth here as JSON."""
STANDIN_PARAM = "/graspctl_standin"
"""The stand-in's parameters: ``fsr_url`` (its FSR serial stream), ``scene`` (JSON metadata)."""


def controller_topic(name: str) -> str:
    return f"/sh_rh_{name}_position_controller/command"


def hand_controllers() -> dict[str, str]:
    """Controller name -> topic, for the joints graspctl drives."""
    names = [f"{f}j{j}" for f in FINGERS[:-1] for j in (0, 3, 4)]
    names += [f"thj{j}" for j in range(1, 6)]
    return {n: controller_topic(n) for n in names}


class StampMapper:
    """ROS header stamps (wall clock, ns) -> the rig's monotonic trial clock."""

    def __init__(self, clock: RigClock) -> None:
        self.clock = clock
        self.offset_ns = time.time_ns() - clock.now_ns()

    def to_rig(self, ros_ns: int, arrival_mono_ns: int) -> int:
        if ros_ns <= 0:  # a publisher that leaves the stamp empty: its arrival time
            t = self.clock.now_ns() - (time.monotonic_ns() - arrival_mono_ns)
        else:
            t = ros_ns - self.offset_ns
        # A message taken before the trial clock started is stamped at its start (logs hold no
        # negative times); later ones keep their own stamps.
        return max(t, 0)


def _stale(buf: RawBuffer | LatestBuffer, timeout_s: float) -> float | None:
    if buf.last_arrival_ns is None:
        return None
    age = (time.monotonic_ns() - buf.last_arrival_ns) / 1e9
    return age if age > timeout_s else None


def wait_first(link: RosLink, buf: RawBuffer | LatestBuffer, timeout_s: float, what: str) -> None:
    t_end = time.monotonic() + timeout_s
    while buf.received == 0:
        link.check()
        if time.monotonic() > t_end:
            raise SensorAbsentError(
                f"{what}: no message on {buf.topic} within {timeout_s:g} s (is the driver "
                "running and its topic named so?)"
            )
        time.sleep(0.005)


class ShadowTactile:
    """BioTac SP frames from ``/rh/tactile`` with their own stamps and every PAC sample."""

    def __init__(self, link: RosLink, params: RosParams, clock: RigClock) -> None:
        self.link = link
        self.params = params
        self.clock = clock
        self.buf: RawBuffer | None = None
        self.stamps: StampMapper | None = None
        self._msg_class: Any = None
        self._last: dict[str, int] = {}
        self.frames = 0
        self.pac_samples = 0

    @property
    def fingers(self) -> Sequence[str]:
        return FINGERS

    def connect(self) -> None:
        topics = self.link.published_topics()
        topic = self.params.tactile_topic
        if topic not in topics:
            raise SensorAbsentError(f"no BioTac data: nothing publishes {topic} (tactile absent)")
        if topics[topic] != BIOTAC_ALL_TYPE:
            raise RigError(f"{topic} carries {topics[topic]}, not {BIOTAC_ALL_TYPE}")
        _, self._msg_class = biotac_classes()
        self.stamps = StampMapper(self.clock)
        self.buf = self.link.subscribe_raw(topic)
        wait_first(self.link, self.buf, self.params.connect_timeout_s, "BioTac")
        first = self.buf.queue[0]
        self._check_md5(first.md5sum, first.publisher)

    def wait_fresh(self) -> None:
        """Block until a message newer than now has arrived (connect_timeout_s at most)."""
        assert self.buf is not None
        seen = self.buf.received
        t_end = time.monotonic() + self.params.connect_timeout_s
        while self.buf.received == seen:
            self.link.check()
            if time.monotonic() > t_end:
                raise RigError(
                    f"BioTac stream stopped: no {self.params.tactile_topic} since connect"
                )
            time.sleep(0.002)
        self.buf.drain()  # frames from before the trial: the tare reads its own

    def _check_md5(self, md5: str, publisher: str) -> None:
        if md5 not in (BIOTAC_ALL_MD5, "*"):
            raise RigError(
                f"{self.params.tactile_topic}: publisher {publisher} sends {BIOTAC_ALL_TYPE} with "
                f"md5 {md5}, graspctl has {BIOTAC_ALL_MD5} (a different sr_robot_msgs release; "
                "see docs/real-rig.md)"
            )

    def read_biotac(self) -> list[BioTacFrame]:
        if self.buf is None or self.stamps is None:
            raise RigError("Shadow tactile is not connected")
        self.link.check()
        raws = self.buf.drain()
        if not raws:
            age = _stale(self.buf, self.params.stream_timeout_s)
            if age is not None:
                raise RigError(
                    f"BioTac stream stopped: no {self.params.tactile_topic} for {age * 1e3:.0f} ms "
                    f"(limit {self.params.stream_timeout_s * 1e3:.0f} ms)"
                )
            return []
        out: list[BioTacFrame] = []
        n_el = self.params.electrodes
        period = 1e9 / self.params.pac_rate_hz
        for raw in raws:
            if raw.md5sum != BIOTAC_ALL_MD5:
                self._check_md5(raw.md5sum, raw.publisher)
            msg = self._msg_class().deserialize(raw.data)
            st = msg.header.stamp
            stamp = self.stamps.to_rig(st.secs * 1_000_000_000 + st.nsecs, raw.arrival_ns)
            for finger, t in zip(FINGERS, msg.tactiles, strict=True):
                if len(t.electrodes) != n_el:
                    raise RigError(
                        f"{self.params.tactile_topic}: {finger} reports {len(t.electrodes)} "
                        f"electrodes, the rig profile's ros.electrodes is {n_el}"
                    )
                s = max(stamp, self._last.get(finger, -1) + 1)
                self._last[finger] = s
                pac = np.asarray(t.pac, dtype=np.int32)
                n = pac.shape[0]
                out.append(
                    BioTacFrame(
                        finger=finger,
                        stamp_ns=s,
                        pdc=int(t.pdc),
                        tdc=int(t.tdc),
                        tac=int(t.tac),
                        electrodes=np.asarray(t.electrodes, dtype=np.int32),
                        pac=pac,
                        # The PAC samples end at the message: the last one is the stamp's.
                        pac_start_ns=s - round(max(n - 1, 0) * period),
                        pac_rate_hz=self.params.pac_rate_hz,
                    )
                )
                self.pac_samples += n
            self.frames += 1
        return out


class ShadowHand:
    """Joint states in, position targets out through the J0/J3/J4 and thumb controllers."""

    def __init__(
        self, link: RosLink, profile: RigProfile, clock: RigClock, stamps: StampMapper | None
    ) -> None:
        self.link = link
        self.params = profile.ros
        self.clock = clock
        self.stamps = stamps
        self._limits = {
            j: JointLimit(math.radians(v.lower_deg), math.radians(v.upper_deg))
            for j, v in profile.hand.joint_limits.items()
        }
        self.buf: LatestBuffer | None = None
        self._pubs: dict[str, Any] = {}
        self._float64: Any = None
        self.targets: dict[str, float] = {}
        self._sent: dict[str, float] = {}
        self.commands_sent = 0

    @property
    def joint_limits(self) -> Mapping[str, JointLimit]:
        return self._limits

    def connect(self) -> None:
        from sensor_msgs.msg import JointState as RosJointState
        from std_msgs.msg import Float64

        topics = self.link.published_topics()
        if self.params.trajectory_state_topic in topics:
            raise RigError(
                f"Shadow's trajectory controller is running ({self.params.trajectory_state_topic} "
                "is published); it overwrites direct joint commands every cycle. Relaunch the "
                "hand with hand_trajectory:=false (docs/real-rig.md)"
            )
        if self.params.joint_states_topic not in topics:
            raise SensorAbsentError(
                f"no joint states: nothing publishes {self.params.joint_states_topic}"
            )
        self.stamps = self.stamps or StampMapper(self.clock)
        self._float64 = Float64
        self.buf = self.link.subscribe_latest(self.params.joint_states_topic, RosJointState)
        for name, topic in hand_controllers().items():
            self._pubs[name] = self.link.publisher(topic, Float64)
        wait_first(self.link, self.buf, self.params.connect_timeout_s, "joint states")
        t_end = time.monotonic() + self.params.connect_timeout_s
        for name, pub in self._pubs.items():
            while pub.get_num_connections() == 0:
                self.link.check()
                if time.monotonic() > t_end:
                    raise RigError(
                        f"controller sh_rh_{name}_position_controller is not running: nothing "
                        f"subscribes to {controller_topic(name)}"
                    )
                time.sleep(0.005)
        self.targets = dict(self.read_joints().position_rad)

    def read_joints(self) -> JointState:
        buf = self.buf
        if buf is None or buf.msg is None or self.stamps is None:
            raise RigError("Shadow hand is not connected")
        self.link.check()
        age = _stale(buf, self.params.stream_timeout_s * 5)
        if age is not None:
            raise RigError(f"joint states stopped: no {buf.topic} for {age * 1e3:.0f} ms")
        m = buf.msg
        st = m.header.stamp
        stamp = self.stamps.to_rig(st.secs * 1_000_000_000 + st.nsecs, buf.last_arrival_ns or 0)
        eff = dict(zip(m.name, m.effort, strict=False)) if m.effort else {}
        return JointState(
            stamp_ns=stamp,
            position_rad=dict(zip(m.name, m.position, strict=False)),
            effort_nm=eff,
        )

    def command(self, cmd: HandCommand) -> None:
        check_hand_command(cmd, self._limits)
        self.link.check()
        self.targets.update(cmd.targets_rad)
        self._publish(set(cmd.targets_rad))

    def _publish(self, named: set[str], force: bool = False) -> None:
        if not self._pubs:
            raise RigError("Shadow hand is not connected")
        t = self.targets
        for f in FINGERS[:-1]:
            j1, j2 = joint_name(f, 1), joint_name(f, 2)
            if j1 in named or j2 in named:
                self._send(f"{f}j0", t.get(j1, 0.0) + t.get(j2, 0.0), force)
            for k in (3, 4):
                if joint_name(f, k) in named:
                    self._send(f"{f}j{k}", t[joint_name(f, k)], force)
        for k in range(1, 6):
            if joint_name("th", k) in named:
                self._send(f"thj{k}", t[joint_name("th", k)], force)

    def _send(self, controller: str, value: float, force: bool = False) -> None:
        # A position controller holds its last target: an unchanged one is not sent again
        # (the trial commands every joint every tick; this keeps TCPROS traffic to the changes).
        if not force and abs(self._sent.get(controller, math.inf) - value) < 1e-7:
            return
        self._sent[controller] = value
        try:
            self._pubs[controller].publish(self._float64(value))
        except Exception as e:  # noqa: BLE001 - rospy.ROSException and socket errors
            raise RigError(
                f"command to sh_rh_{controller}_position_controller failed: {e}"
            ) from None
        self.commands_sent += 1

    def make_safe(self) -> None:
        """Hold where the hand is: every driven joint's target = its measured position."""
        if not self._pubs or self.buf is None or self.buf.msg is None:
            return
        pos = dict(zip(self.buf.msg.name, self.buf.msg.position, strict=False))
        driven = [j for j in self._limits if j in pos]
        self.targets.update({j: float(pos[j]) for j in driven})
        self._publish(set(driven), force=True)

    def close(self) -> None:
        self._pubs.clear()
        self.buf = None


class StandinTruth:
    """Physics truth of the stand-in, from its own topic (absent on a real rig)."""

    def __init__(self, link: RosLink, stamps: StampMapper) -> None:
        from std_msgs.msg import String

        self.stamps = stamps
        self.buf = link.subscribe_raw(STANDIN_TRUTH_TOPIC)
        self._string = String

    def read_truth(self) -> list[SimTruth]:
        out: list[SimTruth] = []
        for raw in self.buf.drain():
            d = json.loads(self._string().deserialize(raw.data).data)
            d["stamp_ns"] = self.stamps.to_rig(int(d.pop("ros_stamp_ns")), raw.arrival_ns)
            d["object_pos_m"] = tuple(d["object_pos_m"])
            d["object_quat"] = tuple(d["object_quat"])
            out.append(SimTruth(**d))
        return out

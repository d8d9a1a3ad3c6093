"""The stand-in: :class:`~graspctl.rig.sim.rig.SimRig` at wall-clock speed behind Shadow's
topics, an FSR Arduino's byte stream and a UR controller's ports, all on one loopback address.

What it serves (the real rig's wires; graspctl's ``shadow`` backend connects unchanged):

- ROS 1 (the master given by ROS_MASTER_URI): ``/rh/tactile`` (sr_robot_msgs/BiotacAll, one
  message per BioTac frame at 100 Hz with every PAC sample), ``/joint_states``, and
  subscriptions on ``/sh_rh_*_position_controller/command`` (J0 = J1 + J2 split as the hand
  does). Its own: ``/graspctl_standin/truth`` (std_msgs/String, JSON of the physics truth) and
  the parameter ``/graspctl_standin`` (``fsr_url``, ``scene``).
- FSR pads: fsr_stream frames (the Nano's exact bytes) on a TCP port, a pyserial ``socket://``
  URL the backend reads with the same parser as a USB port.
- UR: RTDE on 30004, the script port 30002, the dashboard 29999 (graspctl.standin.ur_server).

Fault injection for tests: ``stop_tactile_after_s`` (the stream stops that long after the
first hand command, i.e. inside a trial), ``protective_stop_at_m``
(the arm protective-stops at that lift height), ``absent`` fingers (PDC -9784).

One thread runs the physics and publishes; rospy callbacks and the socket servers only buffer.
"""

from __future__ import annotations

import contextlib
import json
import math
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from graspctl.frames import FINGERS, BioTacFrame, joint_name
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.serial.protocol import encode_frame
from graspctl.rig.shadow.hand import STANDIN_PARAM, STANDIN_TRUTH_TOPIC, hand_controllers
from graspctl.rig.ur import rtde_wire as rw
from graspctl.standin.ur_server import DASHBOARD_PORT, SCRIPT_PORT, LineServer, Program

TICK_S = 0.01
BASE_POSE = (0.5, 0.0, 0.3, 0.0, math.pi, 0.0)
"""The simulated arm's TCP pose at height 0 (base frame, m and rad): the lift moves z."""
EXTRA_JOINTS = ("rh_LFJ5", "rh_WRJ1", "rh_WRJ2")
"""On Shadow's /joint_states but not driven in the simulator: published at 0."""


@dataclass
class StandinOptions:
    host: str = "127.0.0.1"
    fsr_port: int = 0  # 0: a free port
    duration_s: float | None = None
    stop_tactile_after_s: float | None = None
    protective_stop_at_m: float | None = None
    absent: tuple[str, ...] = ()
    seed: int = 0
    counters: dict[str, int] = field(default_factory=dict)


class _FsrStream:
    """One client at a time gets fsr_stream frames (as a Nano on a USB port would send)."""

    def __init__(self, host: str, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, port))
        self.sock.listen(1)
        self.sock.setblocking(False)
        self.url = f"socket://{host}:{self.sock.getsockname()[1]}"
        self.client: socket.socket | None = None
        self.seq = 0

    def send(self, counts: tuple[int, ...], t_us: int) -> None:
        if self.client is None:
            try:
                self.client, _ = self.sock.accept()
                self.client.setblocking(False)
            except BlockingIOError:
                return
        frame = encode_frame(self.seq, counts, 0, t_us & 0xFFFFFFFF, 0)
        self.seq = (self.seq + 1) & 0xFFFF
        try:
            self.client.send(frame)
        except BlockingIOError:
            pass  # a UART whose host stopped reading loses frames
        except OSError:
            self.client.close()
            self.client = None

    def close(self) -> None:
        for s in (self.client, self.sock):
            if s is not None:
                with contextlib.suppress(OSError):
                    s.close()


def _split_j0(v: float, hi1: float, hi2: float) -> tuple[float, float]:
    """Shadow's J0: J2 takes the sum up to its limit, J1 the rest (paper eq. 1)."""
    t2 = min(max(v, 0.0), hi2)
    return min(max(v - t2, 0.0), min(hi1, hi2)), t2


class Standin:
    def __init__(self, profile: RigProfile, obj: ObjectProfile, options: StandinOptions) -> None:
        self.profile = profile
        self.obj = obj
        self.opt = options
        self.commands: deque[tuple[str, float]] = deque()
        self.counts = {"tactile": 0, "joint_states": 0, "commands": 0, "programs": 0, "fsr": 0}
        self.stop_event = threading.Event()
        self._state: dict[str, Any] = {}
        self.outcome: dict[str, Any] = {}
        self.on_ready: Any = None

    def _on_command(self, controller: str) -> Any:
        def cb(msg: Any) -> None:
            self.commands.append((controller, float(msg.data)))

        return cb

    def run(self) -> dict[str, Any]:  # noqa: C901 - one loop, in order
        import genpy
        import rospy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64, String

        from graspctl.rig.shadow.messages import biotac_classes
        from graspctl.rig.sim.rig import SimRig

        biotac_cls, biotac_all_cls = biotac_classes()
        opt = self.opt
        rig = SimRig(self.profile, self.obj, seed=opt.seed, absent=opt.absent)
        rig.connect()
        rospy.init_node("graspctl_standin", anonymous=False, disable_signals=True)
        pub_tac = rospy.Publisher("/rh/tactile", biotac_all_cls, queue_size=100, tcp_nodelay=True)
        pub_js = rospy.Publisher("/joint_states", JointState, queue_size=100, tcp_nodelay=True)
        pub_truth = rospy.Publisher(STANDIN_TRUTH_TOPIC, String, queue_size=100, tcp_nodelay=True)
        subs = [
            rospy.Subscriber(t, Float64, self._on_command(c), tcp_nodelay=True)
            for c, t in hand_controllers().items()
        ]
        fsr = _FsrStream(opt.host, opt.fsr_port)
        scene = rig.metadata()
        rospy.set_param(STANDIN_PARAM, {"fsr_url": fsr.url, "scene": json.dumps(scene)})
        self._state = self._rtde_state(0.0, 0.0, playing=False, pstop=False)
        rtde = rw.RtdeServer(opt.host, lambda: self._state).start()
        script = LineServer(opt.host, SCRIPT_PORT, "ur-script").start()
        dash = LineServer(opt.host, DASHBOARD_PORT, "ur-dashboard").start()
        lim = rig.hand.joint_limits
        if self.on_ready is not None:
            self.on_ready()
        arm_target: Program | None = None
        watchdog: tuple[str, float] | None = None
        pstop = False
        first_cmd_s: float | None = None
        t0_wall = time.time_ns()
        t0 = time.monotonic()
        tick = 0
        try:
            while not self.stop_event.is_set():
                tick += 1
                # Real time: the physics follows the wall clock. A loop that fell behind (a busy
                # machine) advances further in one go instead of lagging, so stamps stay wall time.
                t_s = max(tick * TICK_S, time.monotonic() - t0)
                tick = round(t_s / TICK_S)
                t_s = tick * TICK_S
                if opt.duration_s is not None and t_s > opt.duration_s:
                    break
                delay = t0 + t_s - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                # Commands that arrived since the last tick (the controllers' latest wins).
                targets: dict[str, float] = {}
                while self.commands:
                    c, v = self.commands.popleft()
                    self.counts["commands"] += 1
                    if c.endswith("j0"):
                        f = c[:2]
                        j1, j2 = joint_name(f, 1), joint_name(f, 2)
                        targets[j1], targets[j2] = _split_j0(
                            v, lim[j1].upper_rad, lim[j2].upper_rad
                        )
                    else:
                        j = joint_name(c[:2], int(c[-1]))
                        if j in lim:
                            targets[j] = min(max(v, lim[j].lower_rad), lim[j].upper_rad)
                if targets:
                    rig.hand.command(_hand_cmd(targets))
                # Arm programs.
                while script.programs:
                    prog = script.programs.popleft()
                    self.counts["programs"] += 1
                    if pstop:
                        continue  # a protective-stopped robot runs nothing
                    watchdog = prog.watchdog
                    if prog.stop or prog.move_pose is None:
                        rig.arm.stop()
                        arm_target = None
                    else:
                        arm_target = prog
                        rig.arm.command_arm(
                            _arm_cmd(prog.move_pose[2] - BASE_POSE[2], prog.speed_mps)
                        )
                if arm_target is not None and watchdog is not None:
                    reg, hz = watchdog
                    last = rtde.input_times.get(reg)
                    if last is None or time.monotonic() - last > 1.0 / hz:
                        rig.arm.stop()
                        arm_target = None
                        self.outcome["watchdog_stop_s"] = t_s
                rig.clock.wait_until(round(t_s * 1e9))
                arm = rig.arm.read_arm()
                if (
                    opt.protective_stop_at_m is not None
                    and not pstop
                    and arm.height_m >= opt.protective_stop_at_m
                ):
                    pstop = True
                    rig.arm.stop()
                    arm_target = None
                    dash.safety = "PROTECTIVE_STOP"
                    self.outcome["protective_stop_s"] = t_s
                self._state = self._rtde_state(
                    arm.height_m, 0.0 if pstop else arm.velocity_mps, arm_target is not None, pstop
                )
                self._state["timestamp"] = t_s
                # Tactile: one BiotacAll per BioTac frame instant, stamped with its own time.
                frames = rig.tactile.read_biotac()
                if first_cmd_s is None and self.counts["commands"]:
                    first_cmd_s = t_s
                tactile_on = (
                    opt.stop_tactile_after_s is None
                    or first_cmd_s is None
                    or t_s - first_cmd_s < opt.stop_tactile_after_s
                )
                if tactile_on:
                    for group in _by_instant(frames):
                        msg = biotac_all_cls()
                        msg.header.stamp = genpy.Time.from_sec(0) + genpy.Duration(
                            nsecs=t0_wall + group[0].stamp_ns
                        )
                        msg.tactiles = [_biotac(biotac_cls, fr) for fr in group]
                        pub_tac.publish(msg)
                        self.counts["tactile"] += 1
                js = rig.hand.read_joints()
                jm = JointState()
                jm.header.stamp = genpy.Time() + genpy.Duration(nsecs=t0_wall + js.stamp_ns)
                names = [*js.position_rad, *EXTRA_JOINTS]
                jm.name = names
                jm.position = [*js.position_rad.values(), 0.0, 0.0, 0.0]
                jm.effort = [js.effort_nm.get(n, 0.0) for n in names]
                pub_js.publish(jm)
                self.counts["joint_states"] += 1
                for fr in rig.fsr.read_fsr():
                    fsr.send(tuple(fr.counts[f] for f in FINGERS), fr.stamp_ns // 1000)
                    self.counts["fsr"] += 1
                for tr in rig.truth.read_truth() if rig.truth else []:
                    d = {
                        "ros_stamp_ns": t0_wall + tr.stamp_ns,
                        "normal_force_n": dict(tr.normal_force_n),
                        "tangential_force_n": dict(tr.tangential_force_n),
                        "slip_speed_mps": dict(tr.slip_speed_mps),
                        "fsr_force_n": dict(tr.fsr_force_n),
                        "object_pos_m": list(tr.object_pos_m),
                        "object_quat": list(tr.object_quat),
                        "object_height_m": tr.object_height_m,
                        "object_in_contact": tr.object_in_contact,
                        "object_held": tr.object_held,
                    }
                    pub_truth.publish(String(json.dumps(d)))
                    self.outcome["object_height_m"] = tr.object_height_m
                    self.outcome["object_held"] = tr.object_held
                    if tr.object_held:
                        # Highest point held: the state at stop time comes after the client
                        # has ended its trial and left the hand in make_safe's weak hold.
                        top = max(self.outcome.get("max_held_height_m", 0.0), tr.object_height_m)
                        self.outcome["max_held_height_m"] = top
        finally:
            for s in subs:
                s.unregister()
            for p in (pub_tac, pub_js, pub_truth):
                p.unregister()
            with contextlib.suppress(Exception):
                rospy.delete_param(STANDIN_PARAM)
            rtde.stop()
            script.stop()
            dash.stop()
            fsr.close()
            rig.close()
        self.outcome.update(self.counts)
        self.outcome["rtde_clients"] = rtde.clients
        return self.outcome

    @staticmethod
    def _rtde_state(h: float, v: float, playing: bool, pstop: bool) -> dict[str, Any]:
        pose = (BASE_POSE[0], BASE_POSE[1], BASE_POSE[2] + h, *BASE_POSE[3:])
        return {
            "timestamp": 0.0,
            "actual_TCP_pose": pose,
            "target_TCP_pose": pose,
            "actual_TCP_speed": (0.0, 0.0, v, 0.0, 0.0, 0.0),
            "actual_q": (0.0,) * 6,
            "robot_mode": rw.ROBOT_MODE_RUNNING,
            "safety_mode": rw.SAFETY_MODE_PROTECTIVE_STOP if pstop else rw.SAFETY_MODE_NORMAL,
            "safety_status_bits": rw.SAFETY_BIT_PROTECTIVE_STOPPED
            if pstop
            else rw.SAFETY_BIT_NORMAL,
            "robot_status_bits": 0b11,
            "runtime_state": rw.RUNTIME_PLAYING if playing else rw.RUNTIME_STOPPED,
            "speed_scaling": 1.0,
        }


def _by_instant(frames: list[BioTacFrame]) -> list[list[BioTacFrame]]:
    """Frames of the five fingers grouped per sample instant, in finger order."""
    per: dict[int, dict[str, BioTacFrame]] = {}
    for fr in frames:
        per.setdefault(fr.stamp_ns, {})[fr.finger] = fr
    return [[g[f] for f in FINGERS] for _, g in sorted(per.items()) if len(g) == len(FINGERS)]


def _biotac(cls: type[Any], fr: BioTacFrame) -> Any:
    m = cls()
    pac = fr.pac.tolist()
    m.pac = pac
    m.pac0 = pac[-2] if len(pac) > 1 else 0
    m.pac1 = pac[-1] if pac else 0
    m.pdc, m.tdc, m.tac = int(fr.pdc), int(fr.tdc), int(fr.tac)
    m.electrodes = fr.electrodes.tolist()
    return m


def _hand_cmd(targets: dict[str, float]) -> Any:
    from graspctl.frames import HandCommand

    return HandCommand(stamp_ns=0, targets_rad=targets)


def _arm_cmd(height_m: float, speed: float) -> Any:
    from graspctl.frames import ArmCommand, ArmMode

    return ArmCommand(stamp_ns=0, mode=ArmMode.MOVE, target_height_m=height_m, speed_mps=speed)

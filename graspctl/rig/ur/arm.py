"""The UR arm as a grasp trial's lift: RTDE state (the real ur_rtde library), URScript motion.

State: ``rtde_receive.RTDEReceiveInterface`` (PyPI ``ur-rtde``) on the RTDE port (30004): TCP
pose and speed, robot mode, safety mode and status bits, runtime state. The trial's height is the
TCP z above where the arm was at connect.

Motion: a short URScript program sent to the controller's secondary client interface (30002),
which runs each program it receives in place of the one running. A lift is::

    def graspctl_lift():
      rtde_set_watchdog("input_int_register_24", 10.0, "stop")
      movel(p[x, y, z + h, rx, ry, rz], a=0.5, v=0.03)
    end

and a stop is ``stopl(2.0)``. Why not ``RTDEControlInterface``: it uploads its own control
script, then talks to it through RTDE input registers, a reverse socket and the dashboard
server (29999); emulating that script's semantics in a stand-in would test the emulation, not
graspctl. URScript's ``movel``/``stopl``/``rtde_set_watchdog`` are documented functions whose
behaviour a stand-in can reproduce faithfully (docs/real-rig.md).

Watchdog: graspctl writes ``input_int_register_24`` (the range UR reserves for external RTDE
clients) on every ``read_arm`` (every tick); the controller stops the program by itself when no
update came for 1/``watchdog_hz`` s, so a stalled graspctl cannot leave the arm lifting.

Faults (RigError, then the trial's safe stop): controller unreachable, RTDE connection lost, a
protective stop or any safety mode other than normal/reduced, the robot not running.
"""

from __future__ import annotations

import contextlib
import math
import socket
import time
from typing import Any

from graspctl.errors import RigError, SafetyError
from graspctl.frames import ArmCommand, ArmMode, ArmState
from graspctl.profiles import UrParams
from graspctl.rig.base import RigClock
from graspctl.rig.ur.rtde_wire import (
    ROBOT_MODE_RUNNING,
    SAFETY_MODE_NORMAL,
    SAFETY_MODE_PROTECTIVE_STOP,
    RtdeInputWriter,
)

WATCHDOG_REGISTER = "input_int_register_24"
RTDE_VARIABLES = [
    "timestamp",
    "actual_TCP_pose",
    "actual_TCP_speed",
    "robot_mode",
    "safety_mode",
    "safety_status_bits",
    "runtime_state",
]
SAFETY_MODE_REDUCED = 2
SAFETY_MODES = {
    1: "normal",
    2: "reduced",
    3: "protective stop",
    4: "recovery",
    5: "safeguard stop",
    6: "system emergency stop",
    7: "robot emergency stop",
    8: "violation",
    9: "fault",
}
MAX_LIFT_M = 0.5
"""A lift target above the start pose by more than this is refused (SafetyError)."""


def lift_program(pose: list[float], dz: float, params: UrParams, speed: float) -> str:
    x, y, z, rx, ry, rz = pose
    return (
        "def graspctl_lift():\n"
        f'  rtde_set_watchdog("{WATCHDOG_REGISTER}", {params.watchdog_hz:.3f}, "stop")\n'
        f"  movel(p[{x:.6f}, {y:.6f}, {z + dz:.6f}, {rx:.6f}, {ry:.6f}, {rz:.6f}], "
        f"a={params.acceleration_mps2:.4f}, v={speed:.5f})\n"
        "end\n"
    )


def stop_program(params: UrParams) -> str:
    return f"def graspctl_stop():\n  stopl({params.stop_deceleration_mps2:.3f})\nend\n"


def port_open(host: str, port: int, timeout_s: float) -> bool:
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


class UrArm:
    """See the module docstring. Constructor does no I/O."""

    def __init__(self, host: str, params: UrParams, clock: RigClock) -> None:
        self.host = host
        self.params = params
        self.clock = clock
        self._rtde: Any = None
        self._watchdog: RtdeInputWriter | None = None
        self._script: socket.socket | None = None
        self.start_pose: list[float] = []
        self._last_cmd: tuple[ArmMode, float, float] | None = None
        self.programs_sent = 0

    def connect(self) -> None:
        if self._rtde is not None:
            return
        p = self.params
        if not port_open(self.host, p.rtde_port, p.connect_timeout_s):
            raise RigError(
                f"UR controller at {self.host}: RTDE port {p.rtde_port} not reachable (powered, "
                "network, --arm-host right?)"
            )
        try:
            import rtde_receive
        except ModuleNotFoundError:
            raise RigError(
                "the UR arm needs the Python module 'rtde_receive': pip install 'graspctl[ur]' "
                "(PyPI ur-rtde)"
            ) from None
        try:
            self._rtde = rtde_receive.RTDEReceiveInterface(
                self.host, p.rtde_frequency_hz, RTDE_VARIABLES
            )
        except RuntimeError as e:
            raise RigError(f"UR controller at {self.host}: RTDE: {e}") from None
        t_end = time.monotonic() + p.connect_timeout_s
        while self._rtde.getTimestamp() <= 0.0:
            if time.monotonic() > t_end:
                self.close()
                raise RigError(f"UR controller at {self.host}: no RTDE data")
            time.sleep(0.005)
        try:
            self._check()
            self.start_pose = list(self._rtde.getActualTCPPose())
            self._watchdog = RtdeInputWriter(
                self.host, WATCHDOG_REGISTER, p.connect_timeout_s, p.rtde_port
            )
            self._watchdog.connect()
            self._script = socket.create_connection((self.host, p.script_port), p.connect_timeout_s)
            self._script.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except (OSError, ConnectionError) as e:
            self.close()
            raise RigError(f"UR controller at {self.host}: {e}") from None
        except RigError:
            self.close()
            raise

    def _check(self) -> None:
        r = self._rtde
        if r is None:
            raise RigError("UR arm is not connected")
        if not r.isConnected():
            raise RigError(f"UR controller at {self.host}: RTDE connection lost")
        if r.isProtectiveStopped():
            raise RigError(f"UR controller at {self.host}: protective stop")
        mode = int(r.getSafetyMode())
        if mode not in (SAFETY_MODE_NORMAL, SAFETY_MODE_REDUCED):
            what = SAFETY_MODES.get(mode, f"safety mode {mode}")
            if mode == SAFETY_MODE_PROTECTIVE_STOP:
                what = "protective stop"
            raise RigError(f"UR controller at {self.host}: {what}")
        if int(r.getRobotMode()) != ROBOT_MODE_RUNNING:
            raise RigError(
                f"UR controller at {self.host}: robot mode {int(r.getRobotMode())}, not running "
                "(power on and release the brakes)"
            )

    def read_arm(self) -> ArmState:
        self._check()
        if self._watchdog is not None:
            try:
                self._watchdog.kick()
            except OSError as e:
                raise RigError(
                    f"UR controller at {self.host}: watchdog write failed: {e}"
                ) from None
        pose = self._rtde.getActualTCPPose()
        speed = self._rtde.getActualTCPSpeed()
        return ArmState(
            stamp_ns=self.clock.now_ns(),
            height_m=float(pose[2] - self.start_pose[2]),
            velocity_mps=float(speed[2]),
        )

    def _send(self, program: str) -> None:
        if self._script is None:
            raise RigError("UR arm is not connected")
        try:
            self._script.sendall(program.encode())
        except OSError as e:
            raise RigError(f"UR controller at {self.host}: script port: {e}") from None
        self.programs_sent += 1

    def command_arm(self, cmd: ArmCommand) -> None:
        if cmd.mode in (ArmMode.STOP, ArmMode.HOLD):
            if self._last_cmd is None or self._last_cmd[0] is ArmMode.MOVE:
                self.stop()
            self._last_cmd = (cmd.mode, 0.0, 0.0)
            return
        h, v = cmd.target_height_m, cmd.speed_mps
        if not math.isfinite(h) or not -0.01 <= h <= MAX_LIFT_M:
            raise SafetyError(f"arm target height {h:.3f} m outside [-0.01, {MAX_LIFT_M}] m")
        if not 0.0 < v <= self.params.max_speed_mps:
            raise SafetyError(
                f"arm speed {v} m/s outside (0, {self.params.max_speed_mps}] (ur.max_speed_mps)"
            )
        key = (cmd.mode, h, v)
        if key == self._last_cmd:
            return
        self._check()
        self._send(lift_program(self.start_pose, h, self.params, v))
        self._last_cmd = key

    def stop(self) -> None:
        """stopl on the controller. Not connected: nothing to stop."""
        if self._script is None:
            return
        self._send(stop_program(self.params))
        self._last_cmd = (ArmMode.STOP, 0.0, 0.0)

    def close(self) -> None:
        if self._script is not None:
            with contextlib.suppress(RigError):
                self.stop()
            with contextlib.suppress(OSError):
                self._script.close()
            self._script = None
        if self._watchdog is not None:
            self._watchdog.close()
            self._watchdog = None
        r, self._rtde = self._rtde, None
        if r is not None:
            with contextlib.suppress(Exception):
                r.disconnect()

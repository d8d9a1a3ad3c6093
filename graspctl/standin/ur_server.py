"""The stand-in's UR controller: RTDE (30004), the script port (30002), the dashboard (29999).

The script port runs what graspctl's arm backend sends (graspctl.rig.ur.arm), interpreting the
three URScript functions it uses as the UR Script Manual documents them:

- ``movel(p[x,y,z,rx,ry,rz], a=A, v=V)``: linear TCP move at speed V (only z moves here: the
  simulated arm is a vertical lift);
- ``stopl(A)``: decelerate and stop; the program ends;
- ``rtde_set_watchdog("input_int_register_N", F, "stop")``: stop the program when that RTDE
  input has not been updated for 1/F s.

A new program replaces the running one, as on the controller. Anything else in a program is
ignored and counted in ``ignored_lines``.
"""

from __future__ import annotations

import contextlib
import re
import socket
import threading
from collections import deque
from dataclasses import dataclass

SCRIPT_PORT = 30002
DASHBOARD_PORT = 29999
_MOVEL = re.compile(r"movel\(\s*p\[([^\]]+)\]\s*,\s*a\s*=\s*([-\d.eE]+)\s*,\s*v\s*=\s*([-\d.eE]+)")
_STOPL = re.compile(r"stopl\(")
_WATCHDOG = re.compile(r'rtde_set_watchdog\(\s*"(\w+)"\s*,\s*([\d.eE]+)\s*,\s*"(\w+)"')


@dataclass
class Program:
    move_pose: tuple[float, ...] | None = None
    speed_mps: float = 0.0
    stop: bool = False
    watchdog: tuple[str, float] | None = None


def parse_program(text: str) -> Program:
    prog = Program()
    m = _WATCHDOG.search(text)
    if m and m.group(3).lower() == "stop":
        prog.watchdog = (m.group(1), float(m.group(2)))
    m = _MOVEL.search(text)
    if m:
        prog.move_pose = tuple(float(x) for x in m.group(1).split(","))
        prog.speed_mps = float(m.group(3))
    if _STOPL.search(text):
        prog.stop = True
    return prog


class LineServer:
    """Accepts connections on one port; each complete ``def ... end`` program (script port)
    or each line (dashboard) goes to ``handle``."""

    def __init__(self, host: str, port: int, name: str) -> None:
        self.host, self.port, self.name = host, port, name
        self.programs: deque[Program] = deque()
        self.safety = "NORMAL"
        self._stop = threading.Event()
        self._sock: socket.socket | None = None

    def start(self) -> LineServer:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((self.host, self.port))
        s.listen(4)
        s.settimeout(0.2)
        self._sock = s
        threading.Thread(target=self._accept, name=self.name, daemon=True).start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()

    def _accept(self) -> None:
        assert self._sock is not None
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            threading.Thread(target=self._client, args=(conn,), daemon=True).start()

    def _client(self, conn: socket.socket) -> None:
        conn.settimeout(0.2)
        buf = b""
        if self.port == DASHBOARD_PORT:
            conn.sendall(b"Connected: Universal Robots Dashboard Server\n")
        with conn:
            while not self._stop.is_set():
                try:
                    data = conn.recv(65536)
                except TimeoutError:
                    continue
                except OSError:
                    return
                if not data:
                    return
                buf += data
                if self.port == DASHBOARD_PORT:
                    while b"\n" in buf:
                        line, buf = buf.split(b"\n", 1)
                        with contextlib.suppress(OSError):
                            conn.sendall(self._dashboard(line.decode().strip()).encode() + b"\n")
                    continue
                while b"\nend\n" in buf:
                    prog, buf = buf.split(b"\nend\n", 1)
                    self.programs.append(parse_program(prog.decode(errors="replace")))

    def _dashboard(self, cmd: str) -> str:
        if cmd == "is in remote control":
            return "true"
        if cmd == "safetystatus":
            return f"Safetystatus: {self.safety}"
        if cmd == "robotmode":
            return "Robotmode: RUNNING"
        return f"could not understand: '{cmd}'"

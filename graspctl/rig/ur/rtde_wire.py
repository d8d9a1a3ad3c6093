"""UR's RTDE protocol (version 2) on the wire: a server for the stand-in, an input writer.

Written from Universal Robots' "Real-Time Data Exchange (RTDE) Guide": every packet is
``uint16 size`` (header included) + ``uint8 type`` + payload, big-endian. Types used:

- ``V`` REQUEST_PROTOCOL_VERSION: uint16 version -> uint8 accepted
- ``v`` GET_URCONTROL_VERSION -> uint32 major, minor, bugfix, build
- ``O`` CONTROL_PACKAGE_SETUP_OUTPUTS (v2): double frequency + "name,name" -> uint8 recipe id +
  "TYPE,TYPE" (``NOT_FOUND`` for an unknown name)
- ``I`` CONTROL_PACKAGE_SETUP_INPUTS: "name,name" -> uint8 recipe id + "TYPE,TYPE"
  (``IN_USE`` when another client holds the input)
- ``S`` START / ``P`` PAUSE -> uint8 accepted
- ``U`` DATA_PACKAGE: uint8 recipe id + the recipe's values
- ``M`` TEXT_MESSAGE

The server implements the variables a grasp needs (TCP pose and speed, robot/safety mode,
safety status bits, runtime state, timestamp, the integer input registers); the real
``ur_rtde.RTDEReceiveInterface`` is what reads it in the tests.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

RTDE_PORT = 30004
PROTOCOL_VERSION = 2
_HDR = struct.Struct(">HB")
TYPE_FORMATS: dict[str, str] = {
    "DOUBLE": "d",
    "UINT8": "B",
    "BOOL": "?",
    "INT32": "i",
    "UINT32": "I",
    "UINT64": "Q",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}
OUTPUTS: dict[str, str] = {
    "timestamp": "DOUBLE",
    "actual_TCP_pose": "VECTOR6D",
    "target_TCP_pose": "VECTOR6D",
    "actual_TCP_speed": "VECTOR6D",
    "actual_q": "VECTOR6D",
    "robot_mode": "INT32",
    "safety_mode": "INT32",
    "safety_status_bits": "UINT32",
    "robot_status_bits": "UINT32",
    "runtime_state": "UINT32",
    "speed_scaling": "DOUBLE",
}
INPUTS: dict[str, str] = {f"input_int_register_{i}": "INT32" for i in range(48)}

# Robot modes, safety modes and status bits (RTDE guide / ur_rtde).
ROBOT_MODE_RUNNING = 7
SAFETY_MODE_NORMAL = 1
SAFETY_MODE_PROTECTIVE_STOP = 3
SAFETY_BIT_NORMAL = 1 << 0
SAFETY_BIT_PROTECTIVE_STOPPED = 1 << 2
RUNTIME_PLAYING = 2
RUNTIME_STOPPED = 0


def pack(ptype: str, payload: bytes = b"") -> bytes:
    return _HDR.pack(_HDR.size + len(payload), ord(ptype)) + payload


def recv_packet(sock: socket.socket) -> tuple[str, bytes]:
    head = _recv_exact(sock, _HDR.size)
    size, ptype = _HDR.unpack(head)
    return chr(ptype), _recv_exact(sock, size - _HDR.size)


def _recv_exact(sock: socket.socket, n: int) -> bytes:
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ConnectionError("RTDE peer closed the connection")
        buf += chunk
    return bytes(buf)


def _names(payload: bytes) -> list[str]:
    # ur_rtde ends its variable list with a comma ("timestamp,actual_TCP_pose,").
    return [n for n in payload.decode().split(",") if n]


def encode_values(types: list[str], values: list[Any]) -> bytes:
    out = bytearray()
    for t, v in zip(types, values, strict=True):
        fmt = TYPE_FORMATS[t]
        out += struct.pack(">" + fmt, *v) if fmt[0].isdigit() else struct.pack(">" + fmt, v)
    return bytes(out)


def decode_values(types: list[str], data: bytes) -> list[Any]:
    out: list[Any] = []
    off = 0
    for t in types:
        s = struct.Struct(">" + TYPE_FORMATS[t])
        vals = s.unpack_from(data, off)
        off += s.size
        out.append(vals if len(vals) > 1 else vals[0])
    return out


class RtdeServer:
    """A controller's RTDE port: each client gets its output recipe at its frequency.

    ``state()`` returns the current output values (a dict by variable name); input packages
    land in :attr:`inputs` with their arrival time in :attr:`input_times` (monotonic s).
    """

    def __init__(
        self, host: str, state: Callable[[], Mapping[str, Any]], port: int = RTDE_PORT
    ) -> None:
        self.host = host
        self.port = port
        self.state = state
        self.inputs: dict[str, Any] = {}
        self.input_times: dict[str, float] = {}
        self.clients = 0
        self._held: set[str] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._sock: socket.socket | None = None
        self._threads: list[threading.Thread] = []

    def start(self) -> RtdeServer:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((self.host, self.port))
        s.listen(4)
        s.settimeout(0.2)
        self._sock = s
        t = threading.Thread(target=self._accept, name="rtde-accept", daemon=True)
        t.start()
        self._threads.append(t)
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
        for t in self._threads:
            t.join(timeout=1.0)

    def _accept(self) -> None:
        assert self._sock is not None
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            t = threading.Thread(target=self._serve, args=(conn,), name="rtde-client", daemon=True)
            t.start()
            self._threads.append(t)

    def _serve(self, conn: socket.socket) -> None:
        self.clients += 1
        out_recipes: list[tuple[int, list[str], list[str], float]] = []
        in_recipes: dict[int, tuple[list[str], list[str]]] = {}
        held: set[str] = set()
        next_id = 1
        running = False
        next_send = 0.0
        conn.settimeout(0.001)
        try:
            while not self._stop.is_set():
                if running and out_recipes:
                    now = time.monotonic()
                    if now >= next_send:
                        st = self.state()
                        for rid, names, types, _ in out_recipes:
                            vals = [st[n] for n in names]
                            conn.sendall(pack("U", bytes([rid]) + encode_values(types, vals)))
                        next_send = max(next_send + 1.0 / out_recipes[0][3], now)
                try:
                    streaming = running and bool(out_recipes)
                    # Only a client with an output recipe is waited on at its frequency; an
                    # input-only one (the watchdog writer) blocks: no busy loop.
                    conn.settimeout(max(0.0005, next_send - time.monotonic()) if streaming else 0.2)
                    ptype, payload = recv_packet(conn)
                except TimeoutError:
                    continue
                if ptype == "V":
                    (ver,) = struct.unpack(">H", payload)
                    conn.sendall(pack("V", bytes([1 if ver in (1, 2) else 0])))
                elif ptype == "v":
                    conn.sendall(pack("v", struct.pack(">IIII", 5, 11, 0, 0)))
                elif ptype == "O":
                    (freq,) = struct.unpack(">d", payload[:8])
                    names = _names(payload[8:])
                    types = [OUTPUTS.get(n, "NOT_FOUND") for n in names]
                    ok = "NOT_FOUND" not in types
                    rid = next_id if ok else 0
                    if ok:
                        next_id += 1
                        out_recipes.append((rid, names, types, min(freq, 500.0) or 500.0))
                    conn.sendall(pack("O", bytes([rid]) + ",".join(types).encode()))
                elif ptype == "I":
                    names = _names(payload)
                    with self._lock:
                        types = [
                            "IN_USE" if n in self._held else INPUTS.get(n, "NOT_FOUND")
                            for n in names
                        ]
                        ok = all(t in TYPE_FORMATS for t in types)
                        if ok:
                            self._held.update(names)
                            held.update(names)
                    rid = next_id if ok else 0
                    if ok:
                        in_recipes[rid] = (names, types)
                        next_id += 1
                    conn.sendall(pack("I", bytes([rid]) + ",".join(types).encode()))
                elif ptype == "S":
                    running = True
                    next_send = time.monotonic()
                    conn.sendall(pack("S", b"\x01"))
                elif ptype == "P":
                    running = False
                    conn.sendall(pack("P", b"\x01"))
                elif ptype == "U" and payload and payload[0] in in_recipes:
                    names, types = in_recipes[payload[0]]
                    now = time.monotonic()
                    for n, v in zip(names, decode_values(types, payload[1:]), strict=True):
                        self.inputs[n] = v
                        self.input_times[n] = now
        except (ConnectionError, OSError):
            pass
        finally:
            with self._lock:
                self._held -= held
            with contextlib.suppress(OSError):
                conn.close()


class RtdeInputWriter:
    """Writes one integer input register over RTDE (the watchdog kick). Small and blocking."""

    def __init__(self, host: str, register: str, timeout_s: float, port: int = RTDE_PORT) -> None:
        self.host = host
        self.port = port
        self.register = register
        self.timeout_s = timeout_s
        self._sock: socket.socket | None = None
        self._rid = 0
        self.value = 0

    def connect(self) -> None:
        s = socket.create_connection((self.host, self.port), timeout=self.timeout_s)
        s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            s.sendall(pack("V", struct.pack(">H", PROTOCOL_VERSION)))
            if recv_packet(s) != ("V", b"\x01"):
                raise ConnectionError("RTDE protocol version 2 refused")
            s.sendall(pack("I", self.register.encode()))
            ptype, payload = recv_packet(s)
            if ptype != "I" or not payload or payload[0] == 0:
                raise ConnectionError(f"input {self.register}: {payload[1:].decode() or 'refused'}")
            self._rid = payload[0]
            s.sendall(pack("S"))
            if recv_packet(s) != ("S", b"\x01"):
                raise ConnectionError("RTDE start refused")
        except BaseException:
            s.close()
            raise
        self._sock = s

    def kick(self) -> None:
        if self._sock is None:
            raise ConnectionError("RTDE input writer is not connected")
        self.value = (self.value + 1) & 0x7FFFFFFF
        self._sock.sendall(pack("U", bytes([self._rid]) + struct.pack(">i", self.value)))

    def close(self) -> None:
        s, self._sock = self._sock, None
        if s is not None:
            with contextlib.suppress(OSError):
                s.close()

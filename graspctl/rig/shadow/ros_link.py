"""One rospy node per process, its subscriptions as buffers, and a watch on the master.

Rules from measuring rospy 1.15 on this machine (docs/real-rig.md):

- ``init_node(..., disable_signals=True)``: graspctl's own SIGINT handling stops the trial
  safely; rospy's would shut the node down under it.
- ``tcp_nodelay=True`` on every subscriber: without it p50 latency was 15 ms, with it 0.7 ms.
- Callbacks only append to a buffer (they run on rospy's receive threads); the trial's own
  100 Hz tick drains the buffers and does all decoding.
- Never run rospy under a real-time scheduler: a SCHED_FIFO run livelocked at exit.

rospy is imported inside methods, so importing this module costs nothing.
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlparse

from graspctl.errors import GraspctlError, RigError

MASTER_POLL_S = 0.25
"""How often the watcher probes the master. Existing TCPROS links keep flowing without a master,
so its loss is noticed only by asking it."""


@dataclass
class RawMessage:
    arrival_ns: int  # time.monotonic_ns() when rospy handed it over
    data: bytes
    md5sum: str
    publisher: str


class RawBuffer:
    """Every message of a topic, undecoded, in arrival order (``rospy.AnyMsg``)."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.queue: deque[RawMessage] = deque()
        self.received = 0
        self.last_arrival_ns: int | None = None
        self.sub: Any = None

    def callback(self, msg: Any) -> None:
        hdr = getattr(msg, "_connection_header", None) or {}
        now = time.monotonic_ns()
        self.queue.append(
            RawMessage(now, bytes(msg._buff), hdr.get("md5sum", "?"), hdr.get("callerid", "?"))
        )
        self.received += 1
        self.last_arrival_ns = now

    def drain(self) -> list[RawMessage]:
        out: list[RawMessage] = []
        q = self.queue
        while q:
            out.append(q.popleft())
        return out


class LatestBuffer:
    """The newest message of a typed topic (joint states: only the newest matters)."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.msg: Any = None
        self.received = 0
        self.last_arrival_ns: int | None = None
        self.sub: Any = None

    def callback(self, msg: Any) -> None:
        self.msg = msg
        self.received += 1
        self.last_arrival_ns = time.monotonic_ns()


_node_lock = threading.Lock()
_node_started = False


def resolve_master_uri(uri: str | None) -> str:
    uri = uri or os.environ.get("ROS_MASTER_URI")
    # No master named, or a malformed one: a set-up mistake (exit 2), not a rig fault (exit 5).
    # No command takes the master as an option: the environment is the one way to name it.
    if not uri:
        raise GraspctlError(
            "no ROS master given: set the environment variable ROS_MASTER_URI, e.g. "
            "export ROS_MASTER_URI=http://127.0.0.1:11311"
        )
    u = urlparse(uri)
    if u.scheme != "http" or not u.hostname or not u.port:
        raise GraspctlError(f"ROS_MASTER_URI {uri!r}: give http://HOST:PORT")
    return uri


def master_reachable(uri: str, timeout_s: float = 0.5) -> bool:
    """A TCP connect to the master's XML-RPC port (refused at once when it is gone)."""
    u = urlparse(uri)
    try:
        with socket.create_connection((u.hostname or "", u.port or 0), timeout=timeout_s):
            return True
    except OSError:
        return False


class RosLink:
    """This process's rospy node, seen by one rig: buffers in, publishers out, master watch."""

    def __init__(self, master_uri: str | None, node_name: str = "graspctl") -> None:
        self._uri_arg = master_uri
        self.node_name = node_name
        self.master_uri = ""
        self.master_lost: str | None = None
        self._subs: list[Any] = []
        self._pubs: list[Any] = []
        self._stop = threading.Event()
        self._watch: threading.Thread | None = None

    def connect(self) -> None:
        global _node_started
        self.master_uri = resolve_master_uri(self._uri_arg)
        if not master_reachable(self.master_uri):
            raise RigError(
                f"ROS master at {self.master_uri} is not reachable (is roscore / the hand's "
                "container running, and ROS_MASTER_URI / ROS_IP right?)"
            )
        os.environ["ROS_MASTER_URI"] = self.master_uri
        import rospy

        with _node_lock:
            if not _node_started:
                rospy.init_node(self.node_name, anonymous=True, disable_signals=True)
                _node_started = True
        self.master_lost = None
        self._stop.clear()
        self._watch = threading.Thread(target=self._watch_master, name="ros-master", daemon=True)
        self._watch.start()

    def _watch_master(self) -> None:
        while not self._stop.wait(MASTER_POLL_S):
            if not master_reachable(self.master_uri, timeout_s=MASTER_POLL_S):
                self.master_lost = f"the ROS master at {self.master_uri} went away"
                return

    def check(self) -> None:
        if self.master_lost is not None:
            raise RigError(self.master_lost)

    def published_topics(self) -> dict[str, str]:
        import rosgraph

        try:
            pairs = rosgraph.Master(f"/{self.node_name}").getPublishedTopics("/")
        except Exception as e:  # noqa: BLE001 - xmlrpc/socket errors of every kind
            raise RigError(f"ROS master at {self.master_uri}: {e}") from None
        return {str(t): str(ty) for t, ty in pairs}

    def get_param(self, name: str) -> Any:
        import rospy

        try:
            return rospy.get_param(name, None)
        except Exception:  # noqa: BLE001 - master errors: treat as unset
            return None

    def subscribe_raw(self, topic: str) -> RawBuffer:
        import rospy

        buf = RawBuffer(topic)
        buf.sub = rospy.Subscriber(topic, rospy.AnyMsg, buf.callback, tcp_nodelay=True)
        self._subs.append(buf.sub)
        return buf

    def subscribe_latest(self, topic: str, msg_class: type[Any]) -> LatestBuffer:
        import rospy

        buf = LatestBuffer(topic)
        buf.sub = rospy.Subscriber(topic, msg_class, buf.callback, tcp_nodelay=True, queue_size=1)
        self._subs.append(buf.sub)
        return buf

    def publisher(self, topic: str, msg_class: type[Any], latch: bool = False) -> Any:
        import rospy

        pub = rospy.Publisher(topic, msg_class, queue_size=10, tcp_nodelay=True, latch=latch)
        self._pubs.append(pub)
        return pub

    def close(self) -> None:
        self._stop.set()
        if self._watch is not None:
            self._watch.join(timeout=1.0)
            self._watch = None
        for h in (*self._subs, *self._pubs):
            with contextlib.suppress(Exception):
                h.unregister()
        self._subs.clear()
        self._pubs.clear()

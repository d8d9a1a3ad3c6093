"""A real ROS 1 master on a free loopback port, and the stand-in as a subprocess.

Everything binds to loopback only: the master on 127.0.0.1:<free port>, the stand-in's UR ports
(fixed by UR: 30004/30002/29999) on a random 127.x.y.z address of its own, so parallel runs and a
lab's real stack on 127.0.0.1 never collide. Every process is ended by the PID we started.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
GRASPCTL = [sys.executable, "-m", "graspctl"]
STREAM_TIMEOUT_S = 1.5
"""The tests' rig profile raises ros.stream_timeout_s from 100 ms: this CI machine has 2 cores
shared by several jobs, and a stand-in descheduled for >100 ms is not a stopped sensor. At
500 ms about one run in five of these tests faulted at load ~5 ("no /rh/tactile for 507 ms");
the stopped-stream test stops the stream 4 s into a trial that runs for ~15 s, so it still
sees the fault."""


def _need_ros() -> None:
    if os.environ.get("CI") == "true":
        return
    if shutil.which("rosmaster") is None:
        pytest.skip("ROS 1 not installed (.ci/install-ros)")
    pytest.importorskip("rospy")
    pytest.importorskip("rtde_receive")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def stop_pid(p: subprocess.Popen[bytes], sig: int = signal.SIGTERM) -> None:
    if p.poll() is None:
        p.send_signal(sig)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


@dataclass
class RosEnv:
    env: dict[str, str]
    tmp: Path
    host: str
    profile: Path


@pytest.fixture
def ros_env(tmp_path: Path) -> Iterator[RosEnv]:
    _need_ros()
    port = free_port()
    env = dict(os.environ)
    env.update(
        ROS_MASTER_URI=f"http://127.0.0.1:{port}",
        ROS_IP="127.0.0.1",
        ROS_LOG_DIR=str(tmp_path / "roslog"),
        ROS_HOME=str(tmp_path / "roshome"),
        GRASPCTL_DATA_DIR=str(tmp_path / "data"),
        PYTHONUNBUFFERED="1",
    )
    master = subprocess.Popen(
        ["rosmaster", "--core", "-p", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        t_end = time.monotonic() + 10
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                break
            except OSError:
                if time.monotonic() > t_end:
                    raise RuntimeError("rosmaster did not come up") from None
                time.sleep(0.05)
        host = f"127.{random.randint(1, 254)}.{random.randint(0, 254)}.{random.randint(1, 254)}"
        profile = tmp_path / "shadow.yaml"
        text = (REPO / "profiles" / "rigs" / "shadow.yaml").read_text()
        profile.write_text(text + f"\nros: {{stream_timeout_s: {STREAM_TIMEOUT_S}}}\n")
        yield RosEnv(env, tmp_path, host, profile)
    finally:
        stop_pid(master)


def start_standin(e: RosEnv, *extra: str) -> subprocess.Popen[bytes]:
    err = open(e.tmp / "standin.err", "wb")  # noqa: SIM115 - closed with the process
    p = subprocess.Popen(
        [*GRASPCTL, "sim", "serve", "--ros", "--object", "bottle", "--seed", "0",
         "--host", e.host, "--serves", str(e.profile), "--duration", "90", *extra],
        env=e.env, stdout=open(e.tmp / "standin.out", "wb"), stderr=err,  # noqa: SIM115
    )  # fmt: skip
    t_end = time.monotonic() + 60
    while b"ready" not in (e.tmp / "standin.err").read_bytes():
        if p.poll() is not None or time.monotonic() > t_end:
            stop_pid(p)
            raise RuntimeError((e.tmp / "standin.err").read_text())
        time.sleep(0.1)
    return p


def start_grasp(e: RosEnv, *extra: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [*GRASPCTL, "grasp", "--rig", str(e.profile), "--arm-host", e.host, "--object", "bottle",
         "--json", "--quiet", "--out", str(e.tmp / "trial.mcap"), *extra],
        env=e.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip

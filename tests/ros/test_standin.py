"""The real-rig command line against the stand-in, over a real master, TCPROS and RTDE sockets.

Each test runs ``graspctl sim serve --ros`` and ``graspctl grasp --rig shadow`` as
subprocesses (tests/ros/conftest.py) and asserts what crossed the wires and how the trial ended.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time

import pytest

from tests.ros.conftest import RosEnv, start_grasp, start_standin, stop_pid

pytestmark = pytest.mark.ros


def _finish(g: subprocess.Popen[bytes], timeout: float = 120) -> tuple[int, dict[str, object], str]:
    out, err = g.communicate(timeout=timeout)
    text = out.decode()
    summary = json.loads(text[text.index("{") :]) if "{" in text else {}
    return g.returncode, summary, err.decode()


def _standin_counts(p: subprocess.Popen[bytes], e: RosEnv) -> dict[str, object]:
    stop_pid(p, signal.SIGINT)
    text = (e.tmp / "standin.out").read_text()
    return json.loads(text.strip().splitlines()[-1])


def _log_readable(e: RosEnv) -> str:
    from graspctl.recording.reader import open_log

    log = open_log(e.tmp / "trial.mcap")
    out = log.outcome
    assert out is not None, "log has no outcome"
    return str(out["outcome"])


def test_grasp_succeeds_on_the_standin(ros_env: RosEnv) -> None:
    s = start_standin(ros_env)
    try:
        rc, summary, err = _finish(start_grasp(ros_env))
    finally:
        counts = _standin_counts(s, ros_env)
    assert rc == 0, err
    assert summary["outcome"] == "success" and summary["verdict_source"] == "physics"
    # The stand-in's own physics lifted and held it (its state at stop comes after the client's
    # make_safe, later under load, so that is not what is checked).
    assert float(counts["max_held_height_m"]) > 0.06, counts
    assert int(counts["tactile"]) > 500  # BiotacAll messages published (100 Hz)
    assert int(counts["commands"]) > 50  # position targets received on the controllers
    assert int(counts["programs"]) >= 2  # URScript lift + stop
    assert int(counts["rtde_clients"]) >= 2  # ur_rtde receive + the watchdog writer


def test_protective_stop_faults_the_trial(ros_env: RosEnv) -> None:
    s = start_standin(ros_env, "--protective-stop-at", "0.02")
    try:
        rc, summary, err = _finish(start_grasp(ros_env))
    finally:
        counts = _standin_counts(s, ros_env)
    assert rc == 5, err
    assert "protective stop" in str(summary["reason"])
    assert "protective_stop_s" in counts
    assert _log_readable(ros_env) == "fault"


def test_stopped_tactile_stream_faults_the_trial(ros_env: RosEnv) -> None:
    s = start_standin(ros_env, "--stop-tactile-after", "4")
    try:
        rc, summary, err = _finish(start_grasp(ros_env))
    finally:
        stop_pid(s)
    assert rc == 5, err
    assert "BioTac stream stopped" in str(summary["reason"])
    assert _log_readable(ros_env) == "fault"


def test_killed_standin_and_ctrl_c(ros_env: RosEnv) -> None:
    s = start_standin(ros_env)
    g = start_grasp(ros_env)
    # Kill the rig once the trial runs: the log file appears after the rig has connected (a
    # fixed sleep lost that race on a loaded machine, where connecting took over 12 s).
    log = ros_env.tmp / "trial.mcap"
    deadline = time.monotonic() + 90
    while not (log.exists() and log.stat().st_size > 0) and time.monotonic() < deadline:
        assert g.poll() is None, "the trial ended before it started"
        time.sleep(0.2)
    time.sleep(2.0)  # into the trial
    s.kill()  # the whole rig vanishes at once
    s.wait(timeout=10)
    rc, summary, err = _finish(g)
    assert rc == 5, err
    assert summary["outcome"] == "fault"
    assert _log_readable(ros_env) == "fault"


def test_doctor_on_the_standin_and_without_a_master(ros_env: RosEnv) -> None:
    from tests.ros.conftest import GRASPCTL

    s = start_standin(ros_env)
    try:
        r = subprocess.run(
            [*GRASPCTL, "doctor", "--rig", str(ros_env.profile), "--arm-host", ros_env.host,
             "--json"],
            env=ros_env.env, capture_output=True, timeout=120,
        )  # fmt: skip
    finally:
        stop_pid(s)
    report = json.loads(r.stdout)
    by_name = {c["check"]: c for c in report["checks"]}
    assert r.returncode == 0 and report["ok"], r.stdout
    assert "0022d8afb0897596a0c41f523836ee37" in by_name["biotac md5"]["detail"]
    assert by_name["biotac electrodes"]["ok"] and by_name["ur remote control"]["ok"]
    env = dict(ros_env.env, ROS_MASTER_URI="http://127.0.0.1:1")
    r = subprocess.run(
        [*GRASPCTL, "doctor", "--rig", str(ros_env.profile), "--arm-host", ros_env.host],
        env=env, capture_output=True, timeout=60,
    )  # fmt: skip
    assert r.returncode == 5
    assert b"FAIL ros master" in r.stdout and b"NOT ready" in r.stdout

"""Tick-to-command latency and lost messages through real ROS 1 (rosmaster, rospy, TCPROS).

A "hand" process publishes sr_robot_msgs/BiotacAll at 100 Hz (stamped at publish). A "graspctl"
process reads them the way the shadow backend does (AnyMsg buffer, a 100 Hz tick that drains it)
and, per tick with a new frame, publishes a std_msgs/Float64 position target carrying that
frame's stamp. The hand process receives the targets: latency = arrival - frame stamp (one host,
one wall clock). Run twice: tcp_nodelay=True (what graspctl uses) and the rospy default as the
baseline, and the ratio is printed.

    python benchmarks/bench_ros_latency.py --duration 60
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def node(duration: float, nodelay: bool) -> None:
    import rospy
    from std_msgs.msg import Float64

    from graspctl.rig.shadow.messages import biotac_classes
    from graspctl.rig.shadow.ros_link import RawBuffer

    _, cls = biotac_classes()
    rospy.init_node("bench_graspctl", disable_signals=True)
    buf = RawBuffer("/rh/tactile")
    rospy.Subscriber("/rh/tactile", rospy.AnyMsg, buf.callback, tcp_nodelay=nodelay)
    pub = rospy.Publisher("/sh_rh_ffj3_position_controller/command", Float64, queue_size=10,
                          tcp_nodelay=nodelay)  # fmt: skip
    t_end = time.monotonic() + duration + 3
    next_t = time.monotonic()
    while time.monotonic() < t_end:
        raws = buf.drain()
        if raws:
            st = cls().deserialize(raws[-1].data).header.stamp
            pub.publish(Float64(st.to_sec()))
        next_t += 0.01
        time.sleep(max(0.0, next_t - time.monotonic()))
    print(json.dumps({"received": buf.received}), flush=True)


def hand(duration: float, nodelay: bool) -> dict[str, float]:
    import numpy as np
    import rospy
    from std_msgs.msg import Float64

    from graspctl.rig.shadow.messages import biotac_classes

    _, cls = biotac_classes()
    lat: list[float] = []
    rospy.init_node("bench_hand", disable_signals=True)
    rospy.Subscriber("/sh_rh_ffj3_position_controller/command", Float64,
                     lambda m: lat.append(time.time() - m.data), tcp_nodelay=nodelay)  # fmt: skip
    pub = rospy.Publisher("/rh/tactile", cls, queue_size=100, tcp_nodelay=nodelay)
    child = subprocess.Popen([sys.executable, __file__, "--role", "node", "--duration",
                              str(duration), *(["--no-nodelay"] if not nodelay else [])],
                             stdout=subprocess.PIPE)  # fmt: skip
    t0 = time.monotonic()
    while pub.get_num_connections() == 0 and time.monotonic() - t0 < 10:
        time.sleep(0.01)
    msg = cls()
    for t in msg.tactiles:
        t.pac = list(range(20))
        t.electrodes = [3000] * 24
    sent = 0
    next_t = time.monotonic()
    t_end = next_t + duration
    while time.monotonic() < t_end:
        msg.header.stamp = rospy.Time.from_sec(time.time())
        pub.publish(msg)
        sent += 1
        next_t += 0.01
        time.sleep(max(0.0, next_t - time.monotonic()))
    out, _ = child.communicate(timeout=30)
    received = json.loads(out.decode().strip().splitlines()[-1])["received"]
    a = np.asarray(lat) * 1e3
    return {"sent": sent, "received": received, "lost": sent - received,
            "p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99))}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--role", default="main")
    ap.add_argument("--no-nodelay", action="store_true")
    a = ap.parse_args()
    if a.role == "node":
        node(a.duration, not a.no_nodelay)
        return
    if a.role == "hand":
        print(json.dumps(hand(a.duration, not a.no_nodelay)), flush=True)
        return
    port = _free_port()
    tmp = tempfile.mkdtemp()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1",
               ROS_LOG_DIR=tmp, ROS_HOME=tmp)  # fmt: skip
    os.environ.update(env)
    master = subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        time.sleep(1.0)
        res = {}
        for label, flag in (("tcp_nodelay", []), ("default (baseline)", ["--no-nodelay"])):
            r = subprocess.run([sys.executable, __file__, "--role", "hand", "--duration",
                                str(a.duration), *flag], env=env, capture_output=True,
                               timeout=a.duration + 60)  # fmt: skip
            res[label] = json.loads(r.stdout.decode().strip().splitlines()[-1])
        for label, r in res.items():
            print(f"{label:20s} p50 {r['p50_ms']:.2f} ms  p99 {r['p99_ms']:.2f} ms  "
                  f"sent {r['sent']}  lost {r['lost']}")  # fmt: skip
        b, n = res["default (baseline)"], res["tcp_nodelay"]
        print(f"p50 ratio nodelay/default: {n['p50_ms'] / b['p50_ms']:.3f}  "
              f"p99 ratio: {n['p99_ms'] / b['p99_ms']:.3f}")  # fmt: skip
    finally:
        master.terminate()
        master.wait(timeout=10)


if __name__ == "__main__":
    main()

"""Overhead of `grasp --foxglove` on the trial loop: the same simulated trial (bottle, seed 0,
no log) without a live sink, with one nobody is connected to, and with a client subscribed to
every channel. Prints wall seconds and ratios against the no-sink run measured here."""

from __future__ import annotations

import json
import struct
import threading
import time

import websockets.sync.client as ws_sync

from graspctl.live.foxglove_sink import start_for_trial
from graspctl.session import TrialSetup, open_trial

DURATION_S = 6.0


def run(mode: str) -> tuple[float, int, int]:
    setup = TrialSetup(rig_name="sim", object_name="bottle", seed=0, log_path=None,
                       max_duration_s=DURATION_S)  # fmt: skip
    with open_trial(setup) as trial:
        if mode == "none":
            t0 = time.perf_counter()
            r = trial.run()
            return time.perf_counter() - t0, r.ticks, 0
        sink = start_for_trial(trial, "127.0.0.1:0")
        with sink:
            stop = threading.Event()
            if mode == "client":
                conn = ws_sync.connect(f"ws://127.0.0.1:{sink.port}",
                                       subprotocols=["foxglove.sdk.v1"], legacy=True)  # fmt: skip
                ids: list[int] = []
                while len(ids) < len(sink.topics):
                    m = conn.recv(timeout=5)
                    if isinstance(m, str) and json.loads(m)["op"] == "advertise":
                        ids += [c["id"] for c in json.loads(m)["channels"]]
                conn.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": i, "channelId": c} for i, c in enumerate(ids)]}))  # fmt: skip
                time.sleep(0.3)

                def drain() -> None:
                    while not stop.is_set():
                        try:
                            m = conn.recv(timeout=0.2)
                            if isinstance(m, bytes):
                                struct.unpack_from("<IQ", m, 1)
                        except TimeoutError:
                            continue
                        except Exception:
                            return

                threading.Thread(target=drain, daemon=True).start()
            t0 = time.perf_counter()
            r = trial.run(display=sink)
            wall = time.perf_counter() - t0
            stop.set()
            if mode == "client":
                conn.close()
            return wall, r.ticks, sink.messages


def main() -> None:
    results = [(m, run(m)) for m in ("none", "idle", "client", "none")]
    base = min(r[0] for m, r in results if m == "none")  # the better of two baselines
    for mode, (wall, ticks, msgs) in results:
        print(f"{mode:7s} {wall:6.2f} s  {ticks} ticks  {wall / ticks * 1e6:7.0f} us/tick  "
              f"{msgs} live messages  x{wall / base:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()

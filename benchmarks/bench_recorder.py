"""The recorder in isolation at the simulated rig's rates (issue 4's recorder benchmark).

Synthetic data (graspctl.recording.synth): 5 BioTac at 100 Hz with 20 PAC samples per frame,
FSR at 500 Hz, joints / hand command / arm command / arm state / controller state at 100 Hz,
truth at 100 Hz (3 messages). Frames and controller states are generated first (not timed);
then the same tick list is fed to the NullRecorder and to the TrialRecorder, so the difference
is the recorder's own cost. Reports messages/s, microseconds of main-thread time per simulated
second (what the control loop pays), wall time including the final close, and bytes/message.

    .venv/bin/python benchmarks/bench_recorder.py [--seconds 30] [--repeat 3]
"""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
from pathlib import Path

from graspctl.recording import synth
from graspctl.recording.writer import NullRecorder, TrialRecorder


def feed(ticks: list[synth.Tick], rec: object, physics_s: float = 0.0) -> None:
    r = rec  # the calls the trial loop makes, per tick
    for tk in ticks:
        if physics_s:
            # stand-in for mj_step & co, which run in C with the GIL released
            time.sleep(physics_s)
        if tk.biotac:
            r.biotac(tk.biotac)  # type: ignore[attr-defined]
        for fr, fo in tk.fsr:
            r.fsr(fr, fo)  # type: ignore[attr-defined]
        r.joints(tk.joints)  # type: ignore[attr-defined]
        r.hand_command(tk.hand)  # type: ignore[attr-defined]
        r.arm_command(tk.arm_cmd)  # type: ignore[attr-defined]
        r.arm(tk.arm)  # type: ignore[attr-defined]
        r.controller_state(tk.stamp_ns, tk.state)  # type: ignore[attr-defined]
        for ev in tk.events:
            r.event(*ev)  # type: ignore[attr-defined]
        if tk.truth is not None:
            r.truth(tk.truth)  # type: ignore[attr-defined]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument(
        "--physics-us",
        type=float,
        default=0.0,
        help="per tick, sleep this long (GIL released) as the simulator would compute",
    )
    args = ap.parse_args()
    sc = synth.Scenario(duration_s=args.seconds, slips=(synth.SlipEpisode(5.0, 5.5),))
    ctl = synth.ScriptedController(sc)
    ticks = []
    for tk in synth.ticks(sc):
        ctl.step(tk)
        ticks.append(tk)
    print(f"synthetic trial: {args.seconds:g} s simulated, {len(ticks)} ticks")
    # The pre-generated ticks are ~10^5 long-lived objects a real loop would not hold; keep
    # the cyclic GC from re-scanning them on every collection (it would bill the recorder).
    gc.collect()
    gc.freeze()
    with tempfile.TemporaryDirectory() as d:
        best: dict[str, float] = {}
        for rep in range(args.repeat):
            t0 = time.perf_counter()
            feed(ticks, NullRecorder(), args.physics_us * 1e-6)
            t_null = time.perf_counter() - t0
            for threaded in (True, False):
                path = Path(d) / f"r{rep}_{threaded}.mcap"
                rec = TrialRecorder(path, synth.metadata(sc), threaded=threaded)
                rec.open()
                t0 = time.perf_counter()
                c0 = time.thread_time()
                feed(ticks, rec, args.physics_us * 1e-6)
                main_cpu = time.thread_time() - c0
                t_feed = time.perf_counter() - t0
                rec.close("success", {})
                t_all = time.perf_counter() - t0
                n = sum(rec.message_counts.values())
                size = path.stat().st_size
                key = "threaded" if threaded else "inline"
                print(
                    f"[{rep}] {key:8s}: {n} msgs, feed {t_feed * 1e3:7.1f} ms "
                    f"(null loop {t_null * 1e3:5.1f} ms), with close {t_all * 1e3:7.1f} ms; "
                    f"main-thread CPU {main_cpu * 1e6 / args.seconds:7.0f} us per simulated s; "
                    f"{n / t_all / 1e3:6.0f} k msg/s end to end; "
                    f"{size / n:5.1f} B/msg on disk, {size / args.seconds / 1e3:6.1f} kB/s"
                )
                extra = (t_feed - t_null) * 1e6 / args.seconds
                best[key] = min(best.get(key, float("inf")), extra)
        for k, v in best.items():
            print(f"best {k}: recorder adds {v:7.0f} us of loop wall time per simulated second")


if __name__ == "__main__":
    main()

"""`analyze` on a synthetic full-rate log against the fastest raw bulk decode of its channels.

The log (graspctl.recording.synth.write_long_log): 5 BioTac at 100 Hz with 20 PAC samples per
frame, FSR at 500 Hz, joints / hand and arm commands / arm state / controller state / truth at
100 Hz, a 0.4 s slip every 30 s recorded by the core's live detector. Written once to a temp
dir (or ``--dir``, reused if present).

Timed in the same run, best of ``--repeat``:
- raw: open + one-pass bulk decode of the channels analyze reads, into numpy arrays (BioTac per
  finger, FSR, arm, truth, events) - the index-based path, the fastest this project has;
- analyze: ``analyze_log`` without the replay (slopes, events, phases, truth score, slope rate),
  target <= 1.2x raw;
- analyze + replay: the default, which also replays the slip detection over every lift/hold
  frame (vectorised core maths; the target applies to it too);
- for scale, the generic reader (``mcap`` + ``mcap_ros2`` decode) on one BioTac topic over the
  first ``--generic-s`` seconds, extrapolated to the log's length.

    .venv/bin/python benchmarks/bench_analyze.py [--minutes 60] [--repeat 2] [--dir DIR]

``--many N`` instead times many short logs (N synthetic 4 s trials, as a batch leaves them):
one ``graspctl analyze`` call over all N against one call per log (``--per-log K`` of them,
extrapolated), both as subprocesses so the CLI's start-up is counted where a user pays it.

    .venv/bin/python benchmarks/bench_analyze.py --many 40 [--per-log 5]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
from graspctl.recording import schemas as S
from graspctl.recording import synth
from graspctl.recording.reader import open_log


def raw_decode(path: Path) -> int:
    with open_log(path) as log:
        fingers = log.biotac_fingers()
        log.preload(
            [S.biotac_topic(f) for f in fingers]
            + [S.TOPIC_FSR, S.TOPIC_ARM_STATE, S.TOPIC_EVENTS, S.TOPIC_BASELINE, S.TOPIC_OUTCOME]
            + [S.TOPIC_TRUTH_CONTACTS, S.TOPIC_TRUTH_OBJECT, S.TOPIC_TRUTH_POSE]
        )
        n = sum(len(log.biotac(f)) for f in fingers)
        n += len(log.fsr().stamp_ns) + len(log.arm().stamp_ns) + len(log.events())
        tr = log.truth()
        n += 0 if tr is None else len(tr.stamp_ns)
        log.baseline()
        return n


def generic(path: Path, seconds: float) -> float:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    t0 = time.perf_counter()
    with open(path, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        for _ in r.iter_decoded_messages(
            topics=["/rh/tactile/ff"], ending_before=int(seconds * 1e9)
        ):
            pass
    return time.perf_counter() - t0


def many(n: int, per_log: int) -> None:
    """One CLI call over n short logs against one call per log (module docstring)."""
    import subprocess
    import sys

    tmp = Path(tempfile.mkdtemp(prefix="graspctl-bench-many-"))
    try:
        paths = []
        t0 = time.perf_counter()
        for i in range(n):
            p = tmp / f"trial_{i:03d}.mcap"
            sc = synth.Scenario(duration_s=4.0, slips=(synth.SlipEpisode(3.0, 3.3),), seed=i)
            synth.write_log(p, sc)
            paths.append(p)
        print(f"wrote {n} short logs in {time.perf_counter() - t0:.1f} s")
        cli = [sys.executable, "-m", "graspctl", "analyze", "--json"]
        t0 = time.perf_counter()
        out = subprocess.run(cli + [str(p) for p in paths], capture_output=True, check=False)
        t_one = time.perf_counter() - t0
        assert out.returncode == 0, out.stderr.decode()[-2000:]
        k = max(1, min(per_log, n))
        t0 = time.perf_counter()
        for p in paths[:k]:
            r = subprocess.run(cli + [str(p)], capture_output=True, check=False)
            assert r.returncode == 0, r.stderr.decode()[-2000:]
        t_each = (time.perf_counter() - t0) / k
        t0 = time.perf_counter()
        from graspctl.analysis.report import analyze_many

        analyze_many(paths)
        t_in = time.perf_counter() - t0
        print(
            f"one call over {n} logs: {t_one:.2f} s ({t_one / n * 1e3:.0f} ms/log); one call "
            f"per log: {t_each:.2f} s each -> ~{t_each * n:.1f} s for {n} "
            f"(ratio {t_each * n / t_one:.1f}x); in-process analyze_many {t_in / n * 1e3:.0f} ms/log"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--dir", type=Path, default=None)
    ap.add_argument("--generic-s", type=float, default=30.0)
    ap.add_argument("--many", type=int, default=0, help="time N short logs instead")
    ap.add_argument("--per-log", type=int, default=5)
    args = ap.parse_args()
    if args.many:
        many(args.many, args.per_log)
        return
    tmp = None
    d = args.dir
    if d is None:
        tmp = tempfile.mkdtemp(prefix="graspctl-bench-")
        d = Path(tmp)
    d.mkdir(parents=True, exist_ok=True)
    path = d / f"synthetic_{args.minutes:g}min.mcap"
    free = shutil.disk_usage(d).free
    print(f"log: {path} (free disk {free / 1e9:.1f} GB; ~0.25 GB per hour)")
    try:
        if not path.exists():
            t0 = time.perf_counter()
            info = synth.write_long_log(path, args.minutes * 60.0)
            dt = time.perf_counter() - t0
            n = sum(info["message_counts"].values())
            print(
                f"generated {args.minutes:g} min in {dt:.1f} s: {n} messages, "
                f"{path.stat().st_size / 1e6:.1f} MB ({path.stat().st_size / n:.1f} B/msg), "
                f"{info['slip_events']} slip events"
            )
        raw_decode(path)  # warm the page cache for both
        best = {"raw": 1e9, "analyze": 1e9}
        for rep in range(args.repeat):
            t0 = time.perf_counter()
            n = raw_decode(path)
            t_raw = time.perf_counter() - t0
            t0 = time.perf_counter()
            a = analyze_log(path, AnalyzeOptions(replay=False))
            t_an = time.perf_counter() - t0
            best["raw"] = min(best["raw"], t_raw)
            best["analyze"] = min(best["analyze"], t_an)
            print(
                f"[{rep}] raw bulk decode {t_raw:6.2f} s ({n} samples)  analyze {t_an:6.2f} s "
                f"({len(a.slip_events())} slip events)  ratio {t_an / t_raw:.2f}x"
            )
        print(
            f"best: raw {best['raw']:.2f} s, analyze {best['analyze']:.2f} s, "
            f"ratio {best['analyze'] / best['raw']:.2f}x (target <= 1.2x)"
        )
        t0 = time.perf_counter()
        a = analyze_log(path)
        t_rep = time.perf_counter() - t0
        r = a.replay
        print(
            f"analyze with replay: {t_rep:.2f} s; replay "
            + (f"{r.matched}/{len(r.recorded)} matched, agrees={r.agrees}" if r else "-")
        )
        g = generic(path, args.generic_s)
        scale = args.minutes * 60.0 / args.generic_s
        print(
            f"generic mcap+mcap_ros2 reader, /rh/tactile/ff, first {args.generic_s:g} s: "
            f"{g:.2f} s -> ~{g * scale:.0f} s for the whole log, one topic"
        )
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

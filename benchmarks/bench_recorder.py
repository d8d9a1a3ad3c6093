"""The recorder in isolation at the simulated rig's rates (issue 4's recorder benchmark).

Synthetic data (graspctl.recording.synth): 5 BioTac at 100 Hz with 20 PAC samples per frame,
FSR at 500 Hz, joints / hand command / arm command / arm state / controller state at 100 Hz,
truth at 100 Hz (3 messages). Frames and controller states are generated first (not timed);
then the same tick list is fed to the NullRecorder and to the TrialRecorder, so the difference
is the recorder's own cost. Reports messages/s, microseconds of main-thread time per simulated
second (what the control loop pays), wall time including the final close, and bytes/message.

Then the container writers (issue 9): the same chunks, encoded once by the recorder's fast
batch CDR encoders, written (a) by graspctl's hand-written
:class:`~graspctl.recording.container.ContainerWriter` and (b) through the ``mcap`` library's
own ``mcap.writer.Writer`` (one ``add_message`` per record, ``flush()`` per chunk so the files
have the same chunks); also the whole recorder, inline, with each. Ratios are against the
hand-written writer measured in the same run; docs/log-format.md keeps the figures.

Then (``--sim-trial OBJECT``, issue 14) a real simulated trial: its recorder calls captured once
(seed 0), replayed into the inline recorder ``--repeat`` times; per stage (each encoder, the
container, the whole feed and close), the main thread's CPU time (min and median of the
repeats), and the log's sha256 with its start time pinned (equal across code versions when the
bytes are). Issue 14's second pass (/tf in whole columns, FSR readings as rows: ``fsr_block``
is captured and replayed like the other feeds, 12,992 calls against 19,476), alternated with
the code before it on the 2-core VM at load 3-5: feed + close 405 and 483 ms against 474 and
424 (4.7x the container's own time both rounds, against 5.3x and 5.0x); sha256 530b36649dfd860a
both (at 9e68d20's profiles). Third pass (BioTac frames with their rows, ``biotac_block``
captured and replayed too), alternated with the code before it at load 1.3-2.2: BioTac encode
0.73-0.84x the container's time before against 0.38-0.50x after, feed + close 4.4-4.8x
against 4.1-4.6x; sha256 530b36649dfd860a both (5b6e8e31953c23b0 both with ea4d63c's sim
profile, whose slip cue changes the trial). Fourth pass (controller state, arm and truth
grouped by whole-list passes, repeated target dicts read once, FSR keys packed, /tf in two
byte copies a chunk, fsr_block in one run): sha256 5b6e8e31953c23b0 before and after; at load
6-7 this replay could not resolve it (feed + close 448, 372 ms before against 433, 431), the
captured chunks encoded old/new alternated in one process could (pair ratio median 0.93,
docs/log-format.md). The sha256 is 4728e9380987a975 at ac06897 (the slip settings that commit's
tree added to the profile the log carries) and bf1e163a5b3da6f4 at 9520e65 (the sim profile's
``ringing_immediate``); the stages then, one replay at load ~4: feed + close 288 ms, container
68, controller state 39, /tf 38, FSR 37, BioTac 26, joints 25, truth 21. Sixth pass (truth
as rows, ``truth_block``; a tick's readings in one ``sensors`` call; both captured and
replayed: 6,508 calls against 12,992), alternated with 522d18d at load 3.7-4.6: feed + close
255.8, 240.7 ms against 247.1, 231.7 (min of 5), truth 20.6, 17.6 against 11.4, 10.7; sha256
bf1e163a5b3da6f4 both. The trial loop's own savings (no truth frames, fewer calls) are not in
this replay: docs/log-format.md has the whole-trial figures.

    .venv/bin/python benchmarks/bench_recorder.py [--seconds 30] [--repeat 3] [--trial-s 8]
        [--sim-trial bottle] [--only-sim-trial]
"""

from __future__ import annotations

import argparse
import gc
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from graspctl.recording import synth
from graspctl.recording.container import ChannelRecords, ContainerWriter
from graspctl.recording.encoders import BatchEncoder, NewSchema, Pending
from graspctl.recording.writer import NullRecorder, TrialRecorder


class LibraryContainer:
    """The recorder's container interface over ``mcap.writer.Writer`` (the baseline)."""

    def __init__(self, f: IO[bytes], profile: str, library: str, level: int = 1) -> None:
        from mcap.writer import CompressionType, Writer

        # chunks are cut by flush() at the recorder's boundaries, never by size
        self._w = Writer(f, chunk_size=1 << 40, compression=CompressionType.ZSTD)
        self._w.start(profile, library)
        self._sid: dict[int, int] = {}
        self._cid: dict[int, int] = {}

    def add_schema(self, sid: int, name: str, encoding: str, data: bytes) -> None:
        self._sid[sid] = self._w.register_schema(name, encoding, data)

    def add_channel(self, cid: int, schema_id: int, topic: str, message_encoding: str) -> None:
        self._cid[cid] = self._w.register_channel(topic, message_encoding, self._sid[schema_id])

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._w.add_metadata(name, dict(data))

    def add_attachment(self, name: str, media: str, data: bytes, create_time: int) -> None:
        self._w.add_attachment(create_time, 0, name, media, data)

    def add_chunk(self, channels: Mapping[int, ChannelRecords]) -> None:
        add = self._w.add_message
        for ch, enc in channels.items():
            cid = self._cid[ch]
            blob = b"".join(enc.parts)
            o = 0
            for t, n in zip(
                np.concatenate(enc.times).tolist(), np.concatenate(enc.sizes).tolist(), strict=True
            ):
                seq = int.from_bytes(blob[o + 11 : o + 15], "little")
                add(cid, t, blob[o + 31 : o + n], t, seq)  # the CDR payload our encoder made
                o += n
        self._w.flush()

    def finish(self) -> None:
        self._w.finish()


def encoded_chunks(ticks: list[synth.Tick], flush_s: float = 1.0) -> list[Any]:
    """The trial's chunks as the recorder's encoder makes them (not timed)."""
    enc = BatchEncoder(Path("bench.mcap"))
    jobs, p, t_next = [], Pending(), flush_s * 1e9
    for tk in ticks:
        p.biotac.extend(tk.biotac)
        p.fsr.extend(tk.fsr)
        p.joints.append(tk.joints)
        p.hand_cmd.append(tk.hand)
        p.arm_cmd.append(tk.arm_cmd)
        p.arm.append(tk.arm)
        p.json.append(("/controller/state", tk.stamp_ns, tk.state))
        for ev in tk.events:
            p.json.append(
                ("/controller/events", ev[0], {"stamp_ns": ev[0], "kind": ev[1], "detail": ev[3]})
            )
        if tk.truth is not None:
            p.truth.append(tk.truth)
        if tk.stamp_ns >= t_next:
            jobs.append(enc.encode(p))
            p, t_next = Pending(), t_next + flush_s * 1e9
    jobs.append(enc.encode(p))
    return jobs


def write_chunks(path: Path, jobs: list[Any], factory: Any) -> float:
    """Seconds to write these encoded chunks (and the summary) through ``factory``."""
    with open(path, "wb") as f:
        t0 = time.perf_counter()
        out = factory(f, "", "bench", 1)
        out.add_metadata("graspctl", {"graspctl_format": "1"})
        for new, records in jobs:
            for d in new:
                if isinstance(d, NewSchema):
                    out.add_schema(d.id, d.name, d.encoding, d.data)
                else:
                    out.add_channel(d.id, d.schema_id, d.topic, d.message_encoding)
            out.add_chunk(records)
        out.finish()
        f.flush()
        return time.perf_counter() - t0


def _hand_written_zstd3(f: IO[bytes], profile: str, library: str, level: int = 1) -> Any:
    return ContainerWriter(f, profile, library, 3)  # the library's fixed zstd level


def compare_containers(trial_s: float, repeat: int, d: Path) -> None:
    import mcap.writer  # noqa: F401 - imports outside the timings
    import zstandard  # noqa: F401

    sc = synth.Scenario(
        duration_s=trial_s,
        slips=(synth.SlipEpisode(min(5.0, trial_s / 2), min(5.5, trial_s / 2 + 0.5)),),
    )
    ctl = synth.ScriptedController(sc)
    ticks = []
    for tk in synth.ticks(sc):
        ctl.step(tk)
        ticks.append(tk)
    jobs = encoded_chunks(ticks)
    n_msgs = sum(sum(len(t) for r in recs.values() for t in r.times) for _n, recs in jobs)
    print(f"\ncontainer writers: a {trial_s:g} s trial, {len(jobs)} chunks, {n_msgs} messages")
    best: dict[str, float] = {}
    e2e: dict[str, float] = {}
    for _rep in range(repeat):
        for name, factory in (
            ("hand-written", ContainerWriter),
            ("hand-zstd3", _hand_written_zstd3),
            ("mcap.writer", LibraryContainer),
        ):
            dt = write_chunks(d / f"c_{name}.mcap", jobs, factory)
            best[name] = min(best.get(name, float("inf")), dt)
            path = d / f"e_{name}.mcap"
            rec = TrialRecorder(path, synth.metadata(sc), threaded=False, container=factory)
            rec.open()
            t0 = time.perf_counter()
            feed(ticks, rec)
            rec.close("success", {})
            e2e[name] = min(e2e.get(name, float("inf")), time.perf_counter() - t0)
    base, base_e = best["hand-written"], e2e["hand-written"]
    for name in best:
        size = (d / f"c_{name}.mcap").stat().st_size
        print(
            f"  {name:12s}: container {best[name] * 1e3:7.1f} ms ({best[name] / base:5.2f}x, "
            f"{best[name] * 1e9 / n_msgs:6.0f} ns/msg), file {size / 1e3:7.1f} kB; whole recorder "
            f"inline {e2e[name] * 1e3:7.1f} ms ({e2e[name] / base_e:5.2f}x)"
        )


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


def sim_trial(obj: str, repeat: int, d: Path) -> None:
    """A seeded simulated trial's recorder calls, replayed inline; thread CPU per stage."""
    import hashlib
    import statistics
    from collections.abc import Callable

    from graspctl import session
    from graspctl.recording import arm_truth, encoders, tactile, tf, writer
    from graspctl.session import TrialSetup, open_trial

    calls: list[tuple[str, tuple[Any, ...]]] = []
    kept: dict[str, Any] = {}
    feeds = ("biotac", "biotac_block", "fsr", "fsr_block", "joints", "hand_command",
             "arm_command", "arm", "controller_state", "event", "truth", "truth_block",
             "sensors")  # fmt: skip

    class Capture:  # the trial's recorder, every per-tick call noted on the way
        def __init__(self, real: Any) -> None:
            self.real = real

        def __getattr__(self, name: str) -> Any:
            attr = getattr(self.real, name)
            if name in feeds:

                def noted(*a: Any) -> Any:
                    calls.append((name, a))
                    return attr(*a)

                return noted
            if name == "defer_fsr_forces":

                def deferred(convert: Any) -> Any:
                    kept["convert"] = convert
                    return attr(convert)

                return deferred
            return attr

    real_init = session.OpenTrial.__init__

    def init(self: Any, *a: Any) -> None:
        real_init(self, *a[:5], Capture(a[5]), *a[6:])  # type: ignore[call-arg]

    session.OpenTrial.__init__ = init  # type: ignore[assignment,method-assign]
    try:
        with open_trial(TrialSetup(object_name=obj, seed=0, calibration_dir=d / "cal",
                                   log_path=d / "capture.mcap")) as trial:  # fmt: skip
            res = trial.run()
            real = trial.recorder.real  # type: ignore[attr-defined]
            hand = real._enc.tf.model
            # the calibration path is a temporary folder: pinned, so the sha compares runs
            meta = {**real._metadata, "calibration_file": "calibration/fsr.yaml"}
    finally:
        session.OpenTrial.__init__ = real_init  # type: ignore[method-assign]
    spent: dict[str, list[float]] = {}
    now: dict[str, float] = {}
    tt = time.thread_time

    def timed(owner: Any, name: str, label: str) -> Callable[[], None]:
        fn = getattr(owner, name)

        def run(*a: Any, **k: Any) -> Any:
            t0 = tt()
            try:
                return fn(*a, **k)
            finally:
                now[label] = now.get(label, 0.0) + tt() - t0

        setattr(owner, name, run)
        return lambda: setattr(owner, name, fn)

    undo = [timed(tactile, "encode_biotac", "BioTac + /rh/tactile"),
            timed(tactile, "encode_fsr", "FSR (+ deferred forces)"),
            timed(tactile, "encode_fsr_blocks", "FSR (+ deferred forces)"),
            timed(tf.TfTrack, "encode", "/tf"),
            timed(arm_truth, "encode_truth_rows", "truth"),
            timed(writer.TrialRecorder, "_write_job", "container (zstd, write)")]  # fmt: skip
    for name, label in (("_encode_controller", "controller state"),
                        ("_encode_joint_like", "joints + hand command"),
                        ("_encode_truth", "truth"), ("_encode_arm_cmd", "arm command"),
                        ("_encode_arm", "arm state")):  # fmt: skip
        undo.append(timed(encoders.BatchEncoder, name, label))
    real_ns = time.time_ns
    digest = ""
    try:
        for _ in range(repeat):
            now.clear()
            rec = writer.TrialRecorder(d / "replay.mcap", meta, threaded=False, hand_model=hand)
            time.time_ns = lambda: 1_700_000_000_000_000_000  # pinned start: comparable bytes
            try:
                rec.open()
            finally:
                time.time_ns = real_ns
            rec.defer_fsr_forces(kept["convert"])
            fns = {n: getattr(rec, n) for n in feeds}
            t0 = tt()
            for name, a in calls:
                fns[name](*a)
            now["feed (what the loop pays)"] = tt() - t0
            rec.close("success", {})
            now["feed + close"] = tt() - t0
            for k, t in now.items():
                spent.setdefault(k, []).append(t)
            digest = hashlib.sha256((d / "replay.mcap").read_bytes()).hexdigest()[:16]
    finally:
        for u in undo:
            u()
    print(f"\nsimulated {obj} trial, seed 0: {res.sim_duration_s:.2f} s simulated, {len(calls)} "
          f"recorder calls, replayed {repeat}x inline; main-thread CPU ms (min / median), "
          f"log sha256 {digest} (start pinned)")  # fmt: skip
    for k, v in sorted(spent.items(), key=lambda kv: -min(kv[1])):
        print(f"  {k:28s} {min(v) * 1e3:7.1f} / {statistics.median(v) * 1e3:7.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--trial-s", type=float, default=8.0, help="trial length, container comparison")
    ap.add_argument(
        "--physics-us",
        type=float,
        default=0.0,
        help="per tick, sleep this long (GIL released) as the simulator would compute",
    )
    ap.add_argument("--sim-trial", default="bottle", help="object of the replayed simulated trial")
    ap.add_argument("--only-sim-trial", action="store_true", help="the replayed trial only")
    args = ap.parse_args()
    if args.only_sim_trial:
        with tempfile.TemporaryDirectory() as d:
            sim_trial(args.sim_trial, args.repeat, Path(d))
        return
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
        compare_containers(args.trial_s, args.repeat, Path(d))
        sim_trial(args.sim_trial, args.repeat, Path(d))


if __name__ == "__main__":
    main()

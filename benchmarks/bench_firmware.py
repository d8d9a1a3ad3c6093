"""fsr_stream on the simulated ATmega328P: size, frame rate, CPU headroom, line share.

    .venv/bin/python benchmarks/bench_firmware.py [--seconds 3]

Builds the firmware (``make -C firmware``), runs it in the simavr harness for ``--seconds`` of
simulated time on the varying pad/load-cell pattern of the firmware tests, reads it through
ArduinoFsrRig over the pty, and prints, each against its baseline measured or fixed here:

- flash and RAM against the ATmega328P's 32 KB / 2 KB;
- frames per simulated second (from the frames' own micros() stamps and the simulated cycles)
  against the protocol's 1000/s, and the backend's fault counters;
- CPU cycles busy per frame (core not asleep, interrupts included; mean and worst) against the
  16,000 a 1 ms slot has at 16 MHz;
- the line's share of 1 Mbaud (8N1: 10 bits a byte) against the protocol's 24 %;
- simulator speed: simulated seconds per wall second (simavr runs on one core).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "firmware"))

from simchip import (  # noqa: E402
    F_CPU,
    SimChip,
    build,
    distinct_ramps,
    missing_tools,
)

from graspctl.errors import RigError  # noqa: E402
from graspctl.rig.serial import ArduinoFsrRig  # noqa: E402
from graspctl.rig.serial.protocol import Sample  # noqa: E402

PROTOCOL_HZ = 1000.0
SLOT_CYCLES = F_CPU / PROTOCOL_HZ
LINE_BAUD = 1_000_000


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds to run")
    args = ap.parse_args()
    gone = missing_tools()
    if gone:
        print(f"firmware toolchain missing ({', '.join(gone)}): .ci/install-firmware-toolchain")
        return 2
    t0 = time.perf_counter()
    size = build()
    print(f"{size} (built in {time.perf_counter() - t0:.1f} s)")

    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        sched = distinct_ramps().write(tmp / "sched.txt", args.seconds + 1.0)
        samples: list[Sample] = []
        with SimChip(sched, tmp / "log", seconds=args.seconds) as chip:
            rig = ArduinoFsrRig(chip.path, timeout_s=2.0, connect_timeout_s=10.0)
            feed = rig.parser.feed

            def spy(data: bytes | bytearray) -> list[Sample]:
                out = feed(data)
                samples.extend(out)
                return out

            rig.parser.feed = spy  # type: ignore[method-assign]
            with rig:
                while True:
                    try:
                        rig.read_fsr()
                        rig.read_force()
                    except RigError:
                        break  # the run ended: the pty closed
                    time.sleep(0.01)
            stats = chip.finish()
            tx = chip.tx_bytes()

    t_us = [s.t_us for s in samples]
    rate_dev = (len(t_us) - 1) / ((t_us[-1] - t_us[0]) / 1e6)
    rate_sim = (stats["frames"] - 1) / stats["sim_seconds"]
    print(
        f"frame rate: {rate_dev:.2f} frames/s by the frames' stamps, {rate_sim:.1f} by simulated "
        f"cycles ({rate_dev / PROTOCOL_HZ:.4f}x the protocol's {PROTOCOL_HZ:.0f}/s); backend: "
        f"{rig.stats.line()}"
    )
    mean, worst = stats["frame_busy_mean"], stats["frame_busy_max"]
    print(
        f"CPU per frame: {mean:.0f} cycles busy on average, {worst:.0f} at worst, of "
        f"{SLOT_CYCLES:.0f} a slot ({mean / SLOT_CYCLES:.1%} / {worst / SLOT_CYCLES:.1%}: "
        f"headroom {1 - worst / SLOT_CYCLES:.1%} in the worst frame); all cycles: "
        f"{stats['busy_cycles'] / stats['cycles']:.1%} busy"
    )
    share = len(tx) * 10 / stats["sim_seconds"] / LINE_BAUD
    print(
        f"line: {len(tx) / stats['sim_seconds']:.0f} B/s = {share:.1%} of 1 Mbaud "
        f"({share / 0.24:.3f}x the protocol's 24 %); {stats['bytes_dropped']:.0f} bytes dropped"
    )
    print(
        f"simulator: {stats['sim_seconds']:.2f} simulated s in {stats['wall_seconds']:.2f} wall s "
        f"(paced to real time; {stats['sim_seconds'] / stats['wall_seconds']:.2f}x), "
        f"{stats['hx_reads']:.0f} HX711 reads, {stats['hx_errors']:.0f} protocol errors"
    )
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        sched = distinct_ramps().write(tmp / "sched.txt", args.seconds + 1.0)
        with SimChip(sched, tmp / "log", seconds=args.seconds, fast=True) as chip:
            fast = chip.finish()
    print(
        f"simulator unpaced: {fast['sim_seconds'] / fast['wall_seconds']:.1f}x real time "
        f"on one core"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The real fsr_stream firmware on a simulated ATmega328P, read by the real Arduino backend.

Each test runs firmware/build/fsr_stream.elf in the simavr harness for a few simulated seconds,
opens its pty with :class:`~graspctl.rig.serial.ArduinoFsrRig` as a real Nano's /dev/ttyUSB0,
and checks what the backend got against what the harness applied (events.tsv) and what the
chip sent (tx.bin).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from simchip import (
    ELF_SEQWRAP,
    F_CPU,
    Events,
    SimChip,
    distinct_ramps,
    simavr_counts,
)

from graspctl.errors import RigError, SensorAbsentError
from graspctl.frames import FsrFrame
from graspctl.rig.serial import ArduinoFsrRig
from graspctl.rig.serial.arduino import HX711_COUNTS_PER_N
from graspctl.rig.serial.protocol import FrameParser, ParserStats, Sample, encode_frame

pytestmark = pytest.mark.firmware

FLASH_LIMIT = 32768 - 2048  # the Nano's old bootloader keeps 2 KB
RAM_LIMIT = 2048 - 512  # keep 512 B for the stack


@dataclass
class Run:
    samples: list[Sample] = field(default_factory=list)
    """Every frame the backend's parser decoded, in order (a spy on its feed)."""
    fsr: list[FsrFrame] = field(default_factory=list)
    force_raw: list[int] = field(default_factory=list)
    stats: ParserStats = field(default_factory=ParserStats)
    chip: dict[str, float] = field(default_factory=dict)
    events: Events | None = None
    tx: bytes = b""
    absent_error: str = ""


def read_chip(tmp: Path, seconds: float, **chip_args: object) -> Run:
    """Run the chip for ``seconds`` (simulated) while the backend reads it until it stops."""
    sched = distinct_ramps().write(tmp / "sched.txt", seconds + 1.0)
    run = Run()
    with SimChip(sched, tmp / "log", seconds=seconds, **chip_args) as chip:  # type: ignore[arg-type]
        rig = ArduinoFsrRig(chip.path, timeout_s=2.0, connect_timeout_s=10.0)
        feed = rig.parser.feed

        def spy(data: bytes | bytearray) -> list[Sample]:
            out = feed(data)
            run.samples.extend(out)
            return out

        rig.parser.feed = spy  # type: ignore[method-assign]
        with rig:
            while True:
                try:
                    run.fsr += rig.read_fsr()
                    run.force_raw += [
                        round(f.force_n * HX711_COUNTS_PER_N) for f in rig.read_force()
                    ]
                except SensorAbsentError as e:
                    run.absent_error = str(e)
                except RigError:
                    break  # the harness ended its run: the port vanished
                rig.clock.wait_until(rig.clock.now_ns() + 10_000_000)
        run.stats = rig.stats
        run.chip = chip.finish()
        run.events = chip.events()
        run.tx = chip.tx_bytes()
    return run


def frames_of(ev: Events) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ADC events grouped per frame: (cycles, channels, mV), each (n_frames, 5)."""
    n = ev.adc_cycle.shape[0] // 5
    return (
        ev.adc_cycle[: 5 * n].reshape(n, 5),
        ev.adc_channel[: 5 * n].reshape(n, 5),
        ev.adc_mv[: 5 * n].reshape(n, 5),
    )


@pytest.fixture(scope="module")
def clean_run(firmware_size_line: str, tmp_path_factory: pytest.TempPathFactory) -> Run:
    return read_chip(tmp_path_factory.mktemp("clean"), seconds=2.5)


def test_firmware_fits_the_nano(firmware_size_line: str) -> None:
    m = re.search(r"flash (\d+) B of 32768 .* RAM (\d+) B of 2048", firmware_size_line)
    assert m, firmware_size_line
    flash, ram = int(m.group(1)), int(m.group(2))
    assert 0 < flash <= FLASH_LIMIT and 0 < ram <= RAM_LIMIT


def test_clean_line_has_no_faults_and_the_promised_rate(clean_run: Run) -> None:
    st = clean_run.stats
    assert st.frames > 1000
    assert (st.bad_crc, st.bad_frames, st.gaps, st.dropped, st.resyncs, st.overruns) == (
        0,
        0,
        0,
        0,
        0,
        0,
    ), st.line()
    assert clean_run.chip["bytes_dropped"] == 0
    seqs = np.array([s.seq for s in clean_run.samples])
    assert np.all(np.diff(seqs) == 1)
    # 1 kHz in device time: Timer1 clocks the slots, so micros() steps by 1000 us per frame.
    t_us = np.array([s.t_us for s in clean_run.samples], dtype=np.int64)
    assert np.all(np.abs(np.diff(t_us) - 1000) <= 1)
    rate = (len(t_us) - 1) / ((t_us[-1] - t_us[0]) / 1e6)
    assert rate == pytest.approx(1000.0, rel=1e-3)
    # ... and in simulated cycles: one frame delimiter every 16000 cycles, give or take the
    # ~37 us an HX711 read adds before its frame is queued (the first frames are also off by
    # the first conversion's 25 ADC clocks instead of 13).
    ev = clean_run.events
    assert ev is not None
    period = np.diff(ev.frame_cycle[3:])
    assert np.all(np.abs(period - F_CPU // 1000) < 800)
    assert np.mean(period) == pytest.approx(F_CPU / 1000, abs=1.0)
    # What the backend handed on is what it decoded, pad by pad in A0..A4 order.
    assert [f.counts for f in clean_run.fsr] == [
        dict(zip(("ff", "mf", "rf", "lf", "th"), s.fsr, strict=True)) for s in clean_run.samples
    ]


def test_channels_and_values_match_what_the_pins_were_given(clean_run: Run) -> None:
    ev = clean_run.events
    assert ev is not None
    cyc, ch, mv = frames_of(ev)
    assert np.all(ch == np.arange(5))  # the firmware converts A0..A4 in order, every frame
    got = np.array([s.fsr for s in clean_run.samples])
    # Frame with seq k is the k-th ADC sweep since boot (no reset in this run).
    idx = np.array([s.seq for s in clean_run.samples])
    assert idx[-1] < cyc.shape[0]
    assert np.array_equal(got, simavr_counts(mv[idx]))  # the exact bits, channel by channel
    # Against the physics: the pad model's ideal counts for the force at each conversion, within
    # ADC quantisation (one count, plus simavr's 1023/5000 scale against the datasheet's 1024/5).
    # Below ~0.3 N the pad turns on so steeply that the schedule's 2 ms breakpoints cannot
    # follow it: those samples are held to the exact check above only.
    pattern = distinct_ramps()
    t = cyc[idx].astype(np.float64) / F_CPU
    force = np.stack([pattern.forces(t[:, i])[:, i] for i in range(5)], axis=1)
    ideal = np.stack(
        [pattern.model.ideal_counts(pattern.forces(t[:, i]))[:, i] for i in range(5)], axis=1
    )
    loaded = force > 0.3
    assert loaded.mean() > 0.8
    assert np.max(np.abs(got - ideal)[loaded]) <= 2.0
    assert np.ptp(got, axis=0).min() > 300  # every pad swept a real range
    # t_us stamps the start of the A0 conversion (a constant boot offset apart), and pad i is
    # converted ~107 us after pad i-1 (13 ADC clocks of 8 us, plus the wake-up).
    t_us = np.array([s.t_us for s in clean_run.samples], dtype=np.float64)
    offset = cyc[idx, 0] / 16.0 - t_us
    assert np.ptp(offset[idx >= 3]) <= 2.0  # (the first frames: see the delimiter check)
    spacing_us = np.diff(cyc[idx[idx >= 3]], axis=1) / 16.0  # (frame 0: the first conversion
    assert np.all((spacing_us > 104) & (spacing_us < 115))  # after ADEN takes 25 ADC clocks)


def test_hx711_readings_are_the_harness_conversions(clean_run: Run) -> None:
    ev = clean_run.events
    assert ev is not None
    assert clean_run.chip["hx_errors"] == 0, ev.errors
    assert np.all(ev.hx_read_pulses == 25)  # channel A, gain 128 every time
    fresh = [s.hx711_raw for s in clean_run.samples if s.hx_fresh]
    assert fresh == clean_run.force_raw  # the backend's force samples, before any tare
    reads = ev.hx_read_value.tolist()
    assert len(fresh) > 100 and min(fresh) < -100_000 < 100_000 < max(fresh)
    start = reads.index(fresh[0])
    assert reads[start : start + len(fresh)] == fresh  # every one, in order, none invented
    t_us = np.array([s.t_us for s in clean_run.samples if s.hx_fresh], dtype=np.float64)
    assert 1e6 / np.median(np.diff(t_us)) == pytest.approx(80.0, rel=0.05)


def test_line_share_of_one_megabaud(clean_run: Run) -> None:
    sim_s = clean_run.chip["sim_seconds"]
    share = len(clean_run.tx) * 10 / sim_s / 1e6  # 8N1: 10 bits a byte
    assert share == pytest.approx(0.24, abs=0.005)


def test_sequence_wraps_without_a_gap(firmware_size_line: str, tmp_path: Path) -> None:
    run = read_chip(tmp_path, seconds=1.2, elf=ELF_SEQWRAP)
    seqs = [s.seq for s in run.samples]
    assert 65535 in seqs and 0 in seqs and seqs.index(0) == seqs.index(65535) + 1
    st = run.stats
    assert (st.gaps, st.dropped, st.resyncs, st.bad_crc, st.bad_frames) == (0, 0, 0, 0, 0)


def test_chip_reset_mid_stream(firmware_size_line: str, tmp_path: Path) -> None:
    # The harness resets the chip halfway through the first frame it sends after 1 s.
    run = read_chip(tmp_path, seconds=2.0, reset_at_s=1.0)
    ev = run.events
    assert ev is not None and [why for _, why in ev.resets] == ["scheduled"]
    st = run.stats
    assert st.resyncs == 1 and st.gaps == 0 and st.bad_crc == 0
    assert st.bad_frames == 1  # the frame the reset cut, and only that one
    seqs = [s.seq for s in run.samples]
    k = next(i for i in range(1, len(seqs)) if seqs[i] < seqs[i - 1])
    assert seqs[k] == 0  # the boot delimiter keeps the first frame after the reset intact
    # Never invents a sample: what the backend got is exactly what the chip sent.
    sent = FrameParser()
    sent.feed(b"\x00")
    on_wire = sent.feed(run.tx)
    first = on_wire.index(run.samples[0])
    assert on_wire[first : first + len(run.samples)] == run.samples
    # Stamps stay on the host clock across the reset: 1 ms apart again, not 1 ns apart.
    stamps = np.array([f.stamp_ns for f in run.fsr], dtype=np.int64)
    assert np.all(np.diff(stamps) > 0)
    after = np.diff(stamps[k + 1 :])
    assert 0.5e6 < np.median(after) < 1.5e6


def test_absent_hx711_is_flagged_and_raised(firmware_size_line: str, tmp_path: Path) -> None:
    run = read_chip(tmp_path, seconds=0.8, hx_absent=True)
    late = [s for s in run.samples if s.t_us > 250_000]
    assert late and all(s.hx_absent for s in late)
    assert not run.force_raw and "absent" in run.absent_error
    assert run.stats.frames > 300 and run.stats.bad_crc == 0


def test_reset_after_long_uptime_is_a_resync_not_a_gap() -> None:
    # A reset after > 32.8 s: seq 40000 -> 0 looks like a forward jump of 25535 frames; the
    # device clock going back says it is a restart. (Found with the simulated chip's resets.)
    p = FrameParser()
    wire = b"\x00" + b"".join(
        encode_frame(40_000 + i, [1, 2, 3, 4, 5], 0, 40_000_000 + 1000 * i) for i in range(3)
    )
    wire += b"".join(encode_frame(i, [1, 2, 3, 4, 5], 0, 700 + 1000 * i) for i in range(3))
    assert len(p.feed(wire)) == 6
    assert (p.stats.resyncs, p.stats.gaps, p.stats.dropped) == (1, 0, 0)

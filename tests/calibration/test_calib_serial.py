"""The serial rig against device emulators on real pty pairs, and the parser under fuzz."""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from graspctl.errors import RigError, SensorAbsentError
from graspctl.rig.base import FsrPads, ReferenceForce
from graspctl.rig.serial import ArduinoFsrRig, FrameParser, SerialForceGauge, parse_reading
from graspctl.rig.serial.emulator import EmulatorFaults, FirmwareEmulator, GaugeEmulator
from graspctl.rig.serial.protocol import (
    FLAG_HX_FRESH,
    WIRE_LEN,
    cobs_decode,
    cobs_encode,
    crc8,
    encode_frame,
)


class Pty:
    """A pty pair; the device emulator writes to ``master``, the backend opens ``path``."""

    def __init__(self) -> None:
        self.master, self._slave = os.openpty()
        self.path = os.ttyname(self._slave)
        self.master_closed = False  # set when an emulator closed it (never close a reused fd)

    def close(self) -> None:
        fds = [self._slave] if self.master_closed else [self._slave, self.master]
        for fd in fds:
            with contextlib.suppress(OSError):
                os.close(fd)


@pytest.fixture()
def pty() -> Iterator[tuple[int, str]]:
    p = Pty()
    _open_ptys.append(p)
    yield p.master, p.path
    p.close()
    _open_ptys.remove(p)


_open_ptys: list[Pty] = []


def _drain(rig: ArduinoFsrRig, seconds: float) -> tuple[list, list]:  # type: ignore[type-arg]
    fsr, force = [], []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        fsr += rig.read_fsr()
        force += rig.read_force()
        time.sleep(0.01)
    return fsr, force


# --------------------------------------------------------------------------- protocol ---


def test_crc_and_cobs_known_values() -> None:
    assert crc8(b"123456789") == 0xF4  # CRC-8/SMBUS check value
    assert cobs_encode(b"\x00") == b"\x01\x01"
    assert cobs_encode(b"\x11\x22\x00\x33") == b"\x03\x11\x22\x02\x33"
    assert cobs_decode(b"\x03\x11\x22\x02\x33") == b"\x11\x22\x00\x33"
    big = bytes(range(1, 256)) * 2
    assert cobs_decode(cobs_encode(big)) == big
    frame = encode_frame(1, (256, 512, 768, 1000, 0), -1, 1000, FLAG_HX_FRESH)
    assert len(frame) == WIRE_LEN and frame.count(0) == 1 and frame[-1] == 0
    assert frame.hex() == "020101020102020403e8030107ffffffffe803010321ad00"  # PROTOCOL.md


def test_parser_streams_and_counts_faults() -> None:
    p = FrameParser()
    frames = [encode_frame(i, (i, 2, 3, 4, 5), -i, i * 1000) for i in range(10)]
    bad = bytearray(frames[3])
    bad[4] ^= 0x01
    stream = b"\x12\x34\x00" + frames[0] + frames[1] + frames[2] + bytes(bad) + frames[4]
    stream += frames[6] + b"\xff\xfe\x00" + frames[7]
    out = []
    for i in range(0, len(stream), 5):  # byte-split anywhere
        out += p.feed(stream[i : i + 5])
    assert [s.seq for s in out] == [0, 1, 2, 4, 6, 7]
    assert out[2].fsr == (2, 2, 3, 4, 5) and out[2].hx711_raw == -2 and out[2].t_us == 2000
    st_ = p.stats
    assert st_.sync_bytes == 2 and st_.bad_crc == 1 and st_.bad_frames == 1
    assert st_.gaps == 2 and st_.dropped == 2  # 3 (bad crc) and 5 (missing)
    assert st_.garbage_bytes > 0


def test_parser_sequence_wraps_without_a_gap() -> None:
    p = FrameParser()
    data = b"\x00" + b"".join(encode_frame(s & 0xFFFF, (0,) * 5, 0, 0) for s in range(65530, 65540))
    assert len(p.feed(data)) == 10 and p.stats.gaps == 0 and p.stats.resyncs == 0


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=200), max_size=20))
def test_parser_never_crashes_on_random_bytes(chunks: list[bytes]) -> None:
    p = FrameParser()
    good = encode_frame(9, (1, 2, 3, 4, 5), 7, 8)
    for c in chunks:
        for s in p.feed(c):
            assert len(s.fsr) == 5
    # And it still decodes a valid frame after whatever came before.
    out = p.feed(b"\x00" + good + good)
    assert out and out[-1].seq == 9


# ---------------------------------------------------------------------- Arduino backend ---


def test_streams_at_firmware_rate(pty: tuple[int, str]) -> None:
    master, path = pty
    rig = ArduinoFsrRig(path, connect_timeout_s=2.0)
    assert isinstance(rig, FsrPads) and isinstance(rig, ReferenceForce)
    with FirmwareEmulator(master), rig:
        fsr, force = _drain(rig, 0.6)
    assert len(fsr) > 450  # ~1 kHz
    assert 30 < len(force) < 70  # 80 Hz HX711
    assert set(fsr[0].counts) == {"ff", "mf", "rf", "lf", "th"}
    stamps = [f.stamp_ns for f in fsr]
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    assert rig.stats.gaps == 0 and rig.stats.bad_crc == 0
    with pytest.raises(RigError, match="not connected"):
        rig.read_fsr()


def test_corrupt_frames_gaps_and_garbage_are_counted(pty: tuple[int, str]) -> None:
    master, path = pty
    faults = EmulatorFaults(corrupt_every=50, skip_every=70, garbage_every=90)
    with FirmwareEmulator(master, faults=faults), ArduinoFsrRig(path) as rig:
        fsr, _ = _drain(rig, 0.5)
        st_ = rig.stats
    assert len(fsr) > 350
    assert st_.bad_crc >= 3 and st_.gaps >= 8 and st_.dropped >= st_.gaps
    assert st_.garbage_bytes > 0 and st_.bad_frames >= 1
    assert "bad checksums" in rig.summary()


def test_port_closing_mid_run_raises_and_keeps_samples(pty: tuple[int, str]) -> None:
    master, path = pty
    emu = FirmwareEmulator(master, faults=EmulatorFaults(close_after=300))
    rig = ArduinoFsrRig(path, timeout_s=1.0)
    got: list = []  # type: ignore[type-arg]
    with emu, rig:
        t0 = time.monotonic()
        with pytest.raises(RigError, match="vanished|stopped answering"):
            while time.monotonic() - t0 < 3.0:
                got += rig.read_fsr()
                time.sleep(0.01)
        assert time.monotonic() - t0 < 2.0
    assert emu.closed
    _open_ptys[-1].master_closed = True
    assert len(got) >= 250  # what arrived before the fault was returned first


def test_device_that_never_answers(pty: tuple[int, str]) -> None:
    master, path = pty
    t0 = time.monotonic()
    with (
        FirmwareEmulator(master, faults=EmulatorFaults(silent=True)),
        pytest.raises(RigError, match="no frames within 0.3 s"),
    ):
        ArduinoFsrRig(path, connect_timeout_s=0.3).connect()
    assert time.monotonic() - t0 < 1.5


def test_device_going_silent_mid_run_times_out(pty: tuple[int, str]) -> None:
    master, path = pty
    emu = FirmwareEmulator(master)
    rig = ArduinoFsrRig(path, timeout_s=0.3)
    with emu, rig:
        _drain(rig, 0.1)
        emu.stop()
        t0 = time.monotonic()
        with pytest.raises(RigError, match="stopped answering"):
            while time.monotonic() - t0 < 2.0:
                rig.read_fsr()
                time.sleep(0.01)
        assert time.monotonic() - t0 < 1.0


def test_absent_load_cell(pty: tuple[int, str]) -> None:
    master, path = pty
    with (
        FirmwareEmulator(master, faults=EmulatorFaults(hx_absent=True)),
        ArduinoFsrRig(path) as rig,
    ):
        time.sleep(0.05)
        assert rig.read_fsr()
        with pytest.raises(SensorAbsentError, match="HX711"):
            rig.read_force()


def test_missing_port_is_one_line() -> None:
    with pytest.raises(SensorAbsentError, match="no serial device at /dev/ttyNOPE9"):
        ArduinoFsrRig("/dev/ttyNOPE9").connect()
    with pytest.raises(RigError, match="cannot open"):
        ArduinoFsrRig("bogus://x").connect()


# ----------------------------------------------------------------------- force gauge ---


def test_parse_reading_units() -> None:
    assert parse_reading("4.285 N") == pytest.approx(4.285)
    assert parse_reading("-1.00 lbF") == pytest.approx(-4.4482216)
    assert parse_reading("0.5kgF") == pytest.approx(4.903325)
    assert parse_reading("12") == 12.0
    assert parse_reading("ERR") is None and parse_reading("1.0 parsecs") is None


def test_gauge_polls_and_counts_bad_lines(pty: tuple[int, str]) -> None:
    master, path = pty
    gauge = SerialForceGauge(path, rate_hz=50.0)
    with GaugeEmulator(master, force_fn=lambda t: 4.285, garbage_every=5), gauge:
        got = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.4:
            got += gauge.read_force()
            time.sleep(0.005)
    assert len(got) >= 8
    assert all(s.force_n == pytest.approx(4.285) for s in got)
    assert gauge.stats.bad_lines >= 1


def test_gauge_that_never_answers(pty: tuple[int, str]) -> None:
    master, path = pty
    t0 = time.monotonic()
    with (
        GaugeEmulator(master, silent=True),
        pytest.raises(RigError, match="does not answer"),
    ):
        SerialForceGauge(path, timeout_s=0.1, max_misses=3).connect()
    assert time.monotonic() - t0 < 5.0  # bounded, not hung (generous: CI machines are slow)

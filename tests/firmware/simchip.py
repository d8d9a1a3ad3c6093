"""The fsr_stream firmware on a simulated ATmega328P: build it, write input schedules, run it.

``firmware/Makefile`` builds the sketch with avr-gcc and ``firmware/simavr/harness.c`` (libsimavr);
:class:`SimChip` runs the harness on a pty that :class:`~graspctl.rig.serial.ArduinoFsrRig` opens
like a real Nano. The harness's events file (format in harness.c's opening comment) says what
the chip was given and did, cycle by cycle, so tests can check the host's view against it.

Used by tests/firmware and benchmarks/bench_firmware.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from graspctl.rig.sim.fsr_model import FsrPadModel

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE_DIR = ROOT / "firmware"
BUILD = FIRMWARE_DIR / "build"
ELF = BUILD / "fsr_stream.elf"
ELF_SEQWRAP = BUILD / "fsr_stream_seqwrap.elf"
HARNESS = BUILD / "fsr_harness"
F_CPU = 16_000_000
PADS = ("ff", "mf", "rf", "lf", "th")
TOOLS = ("make", "avr-g++", "avr-objcopy", "avr-size", "cc", "pkg-config")

FloatArray = npt.NDArray[np.float64]


def missing_tools() -> list[str]:
    """What of the firmware toolchain is not installed (.ci/install-firmware-toolchain)."""
    gone = [t for t in TOOLS if shutil.which(t) is None]
    if not gone and subprocess.run(["pkg-config", "--exists", "simavr"]).returncode != 0:
        gone.append("libsimavr-dev")
    return gone


def build() -> str:
    """``make -C firmware``: the firmware, its seq-wrap test build, the harness. Returns the
    size line ("firmware size: flash ... RAM ..."). Raises CalledProcessError on failure."""
    out = subprocess.run(
        ["make", "-s", "-C", str(FIRMWARE_DIR)], capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        raise subprocess.CalledProcessError(out.returncode, out.args, out.stdout, out.stderr)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("firmware size:")]
    if not lines:  # up to date: make printed nothing
        size = subprocess.run(
            ["make", "-s", "-C", str(FIRMWARE_DIR), "size"], capture_output=True, text=True
        )
        lines = [ln for ln in size.stdout.splitlines() if ln.startswith("firmware size:")]
    return lines[0] if lines else ""


# ------------------------------------------------------------------------ schedules ---


@dataclass(frozen=True)
class ForcePattern:
    """Forces on the five pads and the load cell over time; the harness gets their voltages.

    ``forces(t)`` -> (n, 5) newtons per pad; ``hx_raw(t)`` -> (n,) HX711 counts.
    """

    forces: Callable[[FloatArray], FloatArray]
    hx_raw: Callable[[FloatArray], FloatArray]
    model: FsrPadModel = field(default_factory=lambda: FsrPadModel.from_seed(PADS, 7))

    def volts(self, t: FloatArray) -> FloatArray:
        return np.asarray(self.model.voltage_v(self.forces(t)))

    def write(self, path: Path, seconds: float, step_s: float = 0.002) -> Path:
        """Breakpoints every ``step_s`` (the harness interpolates linearly between them)."""
        t = np.arange(0.0, seconds + step_s, step_s)
        v = self.volts(t)
        hx = self.hx_raw(t)
        with path.open("w") as f:
            f.write("# t_s v_a0 v_a1 v_a2 v_a3 v_a4 hx_raw (firmware/simavr/harness.c)\n")
            for i in range(t.shape[0]):
                f.write(f"{t[i]:.6f} " + " ".join(f"{x:.6f}" for x in v[i]) + f" {hx[i]:.1f}\n")
        return path


def distinct_ramps(period_s: float = 2.0, peak_n: float = 15.0) -> ForcePattern:
    """Every pad a triangle of its own phase and peak (so a swapped channel shows), the load
    cell a triangle through zero (+-300000 counts, so the sign extension is exercised)."""

    def forces(t: FloatArray) -> FloatArray:
        out = np.empty((t.shape[0], 5))
        for i in range(5):
            u = ((t / period_s) + 0.2 * i) % 1.0
            out[:, i] = peak_n * (0.3 + 0.14 * i) * (1.0 - np.abs(2.0 * u - 1.0))
        return out

    def hx(t: FloatArray) -> FloatArray:
        u = (t / period_s) % 1.0
        return np.asarray(300_000.0 * (1.0 - 2.0 * np.abs(2.0 * u - 1.0)))

    return ForcePattern(forces, hx)


# ------------------------------------------------------------------------- running ---


@dataclass
class Events:
    """The harness's events.tsv, as arrays (cycles at 16 MHz since the chip's first start)."""

    adc_cycle: npt.NDArray[np.int64]
    adc_channel: npt.NDArray[np.int64]
    adc_mv: npt.NDArray[np.int64]
    hx_read_value: npt.NDArray[np.int64]
    hx_read_pulses: npt.NDArray[np.int64]
    frame_cycle: npt.NDArray[np.int64]
    frame_busy: npt.NDArray[np.int64]
    resets: list[tuple[int, str]]
    errors: list[str]

    @classmethod
    def load(cls, path: Path) -> Events:
        a: list[tuple[int, int, int]] = []
        r: list[tuple[int, int]] = []
        fr: list[tuple[int, int]] = []
        resets: list[tuple[int, str]] = []
        errors: list[str] = []
        for line in path.read_text().splitlines():
            p = line.split()
            if p[0] == "A":
                a.append((int(p[1]), int(p[2]), int(p[3])))
            elif p[0] == "R":
                r.append((int(p[2]), int(p[3])))
            elif p[0] == "F":
                fr.append((int(p[1]), int(p[2])))
            elif p[0] == "X":
                resets.append((int(p[1]), p[2]))
            elif p[0] == "E":
                errors.append(line)
        aa = np.array(a, dtype=np.int64).reshape(-1, 3)
        rr = np.array(r, dtype=np.int64).reshape(-1, 2)
        ff = np.array(fr, dtype=np.int64).reshape(-1, 2)
        return cls(
            aa[:, 0], aa[:, 1], aa[:, 2], rr[:, 0], rr[:, 1], ff[:, 0], ff[:, 1], resets, errors
        )


def simavr_counts(mv: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """What simavr 1.6's ADC returns for ``mv`` at a 5000 mV reference: mV * 1023 / 5000.
    (The datasheet's conversion is V * 1024 / Vref: the two differ by at most one count.)"""
    return np.minimum(np.asarray(mv, dtype=np.int64) * 1023 // 5000, 1023)


class SimChip:
    """One harness run (a context manager): ``path`` is the pty to open, ``finish()`` waits for
    it to end and returns its stats; the events and the raw UART bytes are in ``log_dir``."""

    def __init__(
        self,
        schedule: Path,
        log_dir: Path,
        *,
        seconds: float = 0.0,
        elf: Path = ELF,
        wait_open: bool = False,
        exit_on_close: bool = False,
        reset_at_s: float | None = None,
        hx_absent: bool = False,
        fast: bool = False,
    ) -> None:
        self.log_dir = log_dir
        self.stats_path = log_dir / "stats.txt"
        cmd = [str(HARNESS), "--firmware", str(elf), "--schedule", str(schedule)]
        cmd += ["--log-dir", str(log_dir), "--stats", str(self.stats_path)]
        if seconds:
            cmd += ["--seconds", f"{seconds:g}"]
        if wait_open:
            cmd.append("--wait-open")
        if exit_on_close:
            cmd.append("--exit-on-close")
        if reset_at_s is not None:
            cmd += ["--reset-at", f"{reset_at_s:g}"]
        if hx_absent:
            cmd.append("--hx-absent")
        if fast:
            cmd.append("--fast")
        self.cmd = cmd
        self.proc: subprocess.Popen[str] | None = None
        self.path = ""

    def __enter__(self) -> SimChip:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen(
            self.cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        assert self.proc.stdout is not None
        first: list[str] = []
        for _ in range(20):  # simavr may print a line or two of its own first
            first = self.proc.stdout.readline().split()
            if not first or first[0] == "pty":
                break
        if len(first) != 2 or first[0] != "pty":
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError(f"fsr_harness did not start: {first} {err}")
        self.path = first[1]
        return self

    def finish(self, timeout_s: float = 60.0) -> dict[str, float]:
        """Wait for the run's end (--seconds, or the host closing with exit_on_close)."""
        assert self.proc is not None
        self.proc.wait(timeout=timeout_s)
        return self.stats()

    def stop(self) -> dict[str, float]:
        assert self.proc is not None
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=10)
        return self.stats()

    def stats(self) -> dict[str, float]:
        if not self.stats_path.exists():
            err = self.proc.stderr.read() if self.proc and self.proc.stderr else ""
            raise RuntimeError(f"fsr_harness wrote no stats: {err}")
        out: dict[str, float] = {}
        for line in self.stats_path.read_text().splitlines():
            k, v = line.split()
            out[k] = float(v)
        return out

    def events(self) -> Events:
        return Events.load(self.log_dir / "events.tsv")

    def tx_bytes(self) -> bytes:
        return (self.log_dir / "tx.bin").read_bytes()

    def __exit__(self, *exc: object) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for stream in (self.proc.stdout, self.proc.stderr) if self.proc else ():
            if stream is not None:
                stream.close()


def wait_for(cond: Callable[[], bool], timeout_s: float, poll_s: float = 0.01) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if cond():
            return True
        time.sleep(poll_s)
    return cond()


def ci() -> bool:
    return os.environ.get("CI", "").lower() == "true"

"""`graspctl calibrate-fsr --port <pty>` against the simulated chip recovers the pad's force law.

The harness holds the chip until the command opens the port (the Nano's DTR auto-reset), then
presses pad ff up to 12 N and back while the HX711 reads the same force (plus an offset the
command must zero). The calibration written must turn the counts the chip reports back into the
force the pad model was given.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from simchip import PADS, ROOT, ForcePattern, SimChip, simavr_counts

from graspctl.calibration.store import load_fsr_calibration
from graspctl.rig.serial.arduino import HX711_COUNTS_PER_N
from graspctl.rig.sim.fsr_model import FsrPadModel

pytestmark = pytest.mark.firmware

PEAK_N = 12.0
REST_S, RAMP_S = 2.0, 1.5  # rest: the command zeroes the load cell 0.3 s after connecting
HX_OFFSET = 25_000.0


def press_ff(t: np.ndarray) -> np.ndarray:
    up = np.clip((t - REST_S) / RAMP_S, 0.0, 1.0)
    down = np.clip((t - REST_S - RAMP_S) / RAMP_S, 0.0, 1.0)
    out = np.zeros((t.shape[0], len(PADS)))
    out[:, 0] = PEAK_N * (up - down)
    return out


PATTERN = ForcePattern(
    forces=press_ff,
    hx_raw=lambda t: HX_OFFSET + press_ff(t)[:, 0] * HX711_COUNTS_PER_N,
    model=FsrPadModel.from_seed(PADS, 11),
)


def test_calibrate_fsr_on_the_simulated_chip(firmware_size_line: str, tmp_path: Path) -> None:
    sched = PATTERN.write(tmp_path / "press.txt", REST_S + 2 * RAMP_S + 3.0)
    out = tmp_path / "cal"
    with SimChip(sched, tmp_path / "log", wait_open=True, exit_on_close=True, seconds=30) as chip:
        cmd = [sys.executable, "-m", "graspctl", "calibrate-fsr", "--port", chip.path]
        cmd += ["--pads", "ff", "--max-force", f"{PEAK_N:g}", "--yes", "--quiet"]
        cmd += ["--out", str(out)]
        env = {**os.environ, "COLUMNS": "200"}
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=90, cwd=ROOT, env=env)
        stats = chip.finish(timeout_s=30)
    assert res.returncode == 0, res.stdout + res.stderr
    assert stats["resets"] == 0  # held until the port opened (DTR), then never reset again
    assert stats["hx_errors"] == 0
    cal = load_fsr_calibration(out / "fsr.yaml")
    assert cal.pads == ("ff",)
    lo, hi = cal.data.pads["ff"].valid_counts
    # The counts the chip reports for a force (pad model -> mV on A0 -> simavr's ADC), turned
    # back into newtons by the calibration, against that force.
    force = np.linspace(1.0, PEAK_N - 1.0, 41)
    mv = np.round(PATTERN.model.voltage_v(np.repeat(force[:, None], 5, axis=1))[:, 0] * 1000)
    counts = simavr_counts(mv)
    assert lo <= counts.min() and counts.max() <= hi
    back = cal.model("ff").predict(counts)
    err = back - force
    # The fitted families (a line, or a power law, in conductance) bend less than the pad's
    # log-log curve, so the fit is looser at the bottom of the range: 0.25 N there, 8 % above 2 N.
    assert np.sqrt(np.mean(err**2)) < 0.3, (force, back)
    assert np.all(np.abs(err[force < 2.0]) < 0.25), (force, back)
    assert np.all(np.abs(err[force >= 2.0]) / force[force >= 2.0] < 0.08), (force, back)

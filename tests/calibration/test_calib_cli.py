"""`graspctl calibrate-fsr` and `graspctl tare` through typer's CliRunner."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from graspctl.calibration.store import load_fsr_calibration, load_tare
from graspctl.cli import app
from graspctl.rig.serial.emulator import FirmwareEmulator
from graspctl.rig.sim.fsr_model import FsrPadModel
from graspctl.rig.sim.loadcell import LoadCellModel
from graspctl.rig.sim.press import PressProfile

runner = CliRunner()


def _one_error_line(output: str) -> str:
    assert "Traceback" not in output
    lines = [ln for ln in output.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, output
    return lines[0]


def test_calibrate_fsr_on_the_sim_press(tmp_path: Path) -> None:
    r = runner.invoke(
        app, ["calibrate-fsr", "--pads", "ff", "--ramp-s", "1.5", "--out", str(tmp_path), "-q"]
    )
    assert r.exit_code == 0, r.output
    assert "power_law *" in r.output and "linear_counts" in r.output
    assert f"wrote {tmp_path / 'fsr.yaml'}" in r.output.replace("\n", "")
    cal = load_fsr_calibration(tmp_path)
    assert cal.pads == ("ff",) and cal.data.rig == "sim (sim seed 0)"
    assert (tmp_path / "fsr_series.npz").exists()
    r2 = runner.invoke(
        app, ["calibrate-fsr", "--pads", "ff", "--ramp-s", "1.5", "--out", str(tmp_path), "-q"]
    )
    assert r2.exit_code == 0 and "previous file kept" in r2.output and "change: ff" in r2.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--pads", "ff,xx"], "unknown pad 'xx'"),
        (["--max-force", "80"], "--max-force 80"),
        (["--gauge", "/dev/null"], "--gauge needs --port"),
        (["--port", "/dev/ttyNOPE7"], "no serial device at /dev/ttyNOPE7"),
        (["--port", "nonsense://x"], "cannot open nonsense://x"),
    ],
)
def test_bad_input_is_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    r = runner.invoke(app, ["calibrate-fsr", "--out", str(tmp_path), *args])
    assert r.exit_code != 0
    assert message in _one_error_line(r.output)


def test_unwritable_out_dir(tmp_path: Path) -> None:
    blocker = tmp_path / "f"
    blocker.write_text("")
    r = runner.invoke(app, ["calibrate-fsr", "--out", str(blocker / "cal")])
    assert r.exit_code == 2 and "cannot write there" in _one_error_line(r.output)


def test_calibrate_fsr_over_serial_emulated_bench(tmp_path: Path) -> None:
    """End to end on a pty: fsr_stream bytes from a bench whose pads and load cell are the
    simulator's models, pressed along a 1 s ramp; the operator prompts are skipped (--yes)."""
    pads = FsrPadModel.from_seed(("ff",), 0)
    cell = LoadCellModel.from_seed(0)
    profile = PressProfile(rest_s=1.0, ramp_up_s=1.0, hold_s=0.2, ramp_down_s=1.0)
    rng = np.random.default_rng(0)

    def bench(t: float) -> tuple[tuple[int, ...], int]:
        f = float(profile.force_n(np.array([t % 5.0]), 20.0)[0])
        c = int(pads.counts(np.array([f]), rng)[0])
        return (c, 0, 0, 0, 0), int(cell.raw(np.array([f]), rng)[0])

    master, slave = os.openpty()
    try:
        with FirmwareEmulator(master, signal=bench):
            r = runner.invoke(
                app,
                [
                    "calibrate-fsr",
                    "--port",
                    os.ttyname(slave),
                    "--pads",
                    "ff",
                    "--yes",
                    "-q",
                    "--out",
                    str(tmp_path),
                    "--loadcell-counts-per-n",
                    str(cell.counts_per_n),
                ],
            )
    finally:
        os.close(master)
        os.close(slave)
    assert r.exit_code == 0, r.output
    cal = load_fsr_calibration(tmp_path)
    assert cal.data.pads["ff"].model == "power_law"
    assert cal.data.pads["ff"].quality["power_law"].rmse_n < 0.6
    assert "arduino" in cal.data.rig


def test_tare_on_the_simulated_rig(tmp_path: Path) -> None:
    r = runner.invoke(app, ["tare", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert len(load_tare(tmp_path)) == 5


def test_tare_refuses_an_absent_biotac(tmp_path: Path) -> None:
    r = runner.invoke(app, ["tare", "--out", str(tmp_path), "--absent", "mf"])
    assert r.exit_code == 5
    assert "BioTac mf is absent" in _one_error_line(r.output)
    assert not (tmp_path / "biotac_tare.yaml").exists()

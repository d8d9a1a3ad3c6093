"""Contracts of `calibrate-fsr` and `tare`: --json, --model, exit codes, the ports listed for a
missing --port, help defaults, and each pad's formula and units in fsr.yaml."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from graspctl.calibration.fit import (
    MODEL_CHOICES,
    MODELS,
    FsrModel,
    ModelKind,
    PadFit,
    fit_pad,
    force_model,
    model_formula,
    model_units,
)
from graspctl.calibration.store import load_fsr_calibration, load_fsr_file
from graspctl.cli import app
from graspctl.cli.calibrate import ModelOption
from graspctl.errors import CalibrationError, ProfileError
from graspctl.paths import data_dir
from graspctl.rig.sim.fsr_model import FsrPadModel

runner = CliRunner()
FAST = ["--pads", "ff", "--ramp-s", "1.5"]


def _one_error_line(r: Any) -> str:
    assert "Traceback" not in r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, r.output
    assert r.stdout == ""
    return str(lines[0])


# ------------------------------------------------------------------ formula and --model ---


def _evaluate_formula(text: str, coefficients: tuple[float, ...], kind: str, c: float) -> float:
    """Evaluate the file's formula text as a reader would, by hand: ``F = ..., G = ..., R = ...``
    evaluated right to left, units stripped, coefficients bound by their names."""
    names = {"linear_counts": "ab", "linear_conductance": "ab", "power_law": "kp"}[kind]
    env: dict[str, float] = dict(zip(names, coefficients, strict=True))
    env["c"] = c
    for part in reversed(text.split(", ")):
        name, expr = (s.strip() for s in part.split("=", 1))
        expr = re.sub(r"\s+(uS|ohm)$", "", expr)
        env[name] = float(eval(expr, {"__builtins__": {}}, env))  # noqa: S307 - our own text
    return env["F"]


@pytest.mark.parametrize("kind", MODELS)
def test_formula_text_computes_what_the_model_computes(kind: ModelKind) -> None:
    coef = {"linear_counts": (-3.0, 0.04), "linear_conductance": (0.5, 0.09)}.get(kind, (0.7, 0.9))
    for r_ohm, steps in ((10_000.0, 1024), (4_700.0, 4096)):
        model = FsrModel(kind, coef, r_ohm, steps)
        text = model_formula(kind, r_ohm, steps)
        for c in (100.0, 400.0, 0.8 * steps):
            assert _evaluate_formula(text, coef, kind, c) == pytest.approx(model.force_n(c))
    units = model_units(kind)
    assert units["force"] == "N" and units["counts"] == "ADC counts"
    names = {"linear_counts": "ab", "linear_conductance": "ab", "power_law": "kp"}[kind]
    assert all(n in units for n in names)  # every coefficient has its unit


@pytest.fixture(scope="module")
def ff_fit() -> PadFit:
    """A power-law pad pressed up and down to 20 N (the simulator's pad model, no press)."""
    pads = FsrPadModel.from_seed(("ff",), 0)
    force = np.concatenate([np.linspace(0, 20, 800), np.linspace(20, 0, 800)])
    counts = pads.counts(force[:, None], np.random.default_rng(0))[:, 0]
    return fit_pad("ff", counts, force)


def test_force_model_keeps_every_fit_and_says_what_it_costs(ff_fit: PadFit) -> None:
    assert ff_fit.chosen == "power_law"
    assert force_model(ff_fit, "auto") is ff_fit
    forced = force_model(ff_fit, "linear_counts")
    assert forced.chosen == "linear_counts" and set(forced.fits) == set(ff_fit.fits)
    assert forced.best.model.kind == "linear_counts"
    note = forced.warnings[-1]
    assert "linear_counts forced" in note and "power_law, the automatic choice" in note


def test_forcing_a_model_that_was_not_fitted_is_an_error(ff_fit: PadFit) -> None:
    without = dataclasses.replace(
        ff_fit, fits={k: v for k, v in ff_fit.fits.items() if k != "linear_conductance"}
    )
    with pytest.raises(CalibrationError, match="--model linear_conductance could not be fitted"):
        force_model(without, "linear_conductance")


def test_model_option_matches_the_fit_module() -> None:
    assert tuple(m.value for m in ModelOption) == MODEL_CHOICES


# ---------------------------------------------------------------------- calibrate-fsr ---


@pytest.fixture(scope="module")
def forced_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    out = tmp_path_factory.mktemp("cal")
    r = runner.invoke(
        app, ["calibrate-fsr", *FAST, "--out", str(out), "--model", "linear_counts", "--json"]
    )
    return r, out


def test_calibrate_fsr_json_is_the_only_stdout(forced_run: tuple[Any, Path]) -> None:
    r, out = forced_run
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)  # the whole of stdout is one document
    assert "FSR calibration" in r.stderr and "wrote" in r.stderr  # the human report, on stderr
    assert doc["kind"] == "fsr_calibration" and doc["file"] == str(out / "fsr.yaml")
    assert doc["series"] == str(out / "fsr_series.npz") and Path(doc["series"]).exists()
    pad = doc["pads"]["ff"]
    assert pad["model"] == "linear_counts" and pad["selection"] == "forced"
    assert set(pad["quality"]) == set(MODELS)  # every law still fitted and reported
    assert pad["formula"] == "F = a + b * c" and pad["units"]["b"] == "N/count"
    assert any("linear_counts forced" in w for w in doc["warnings"])


def test_calibrate_fsr_file_states_formula_and_units(forced_run: tuple[Any, Path]) -> None:
    r, out = forced_run
    doc = json.loads(r.stdout)
    raw = yaml.safe_load((out / "fsr.yaml").read_text())
    pad = raw["pads"]["ff"]
    assert pad["formula"] == doc["pads"]["ff"]["formula"]
    assert pad["units"] == model_units("linear_counts")
    # the file's formula, read by hand, gives what a trial computes from the file
    cal = load_fsr_calibration(out)
    a, b = pad["coefficients"]
    for c in (300, 600, 900):
        by_hand = max(_evaluate_formula(pad["formula"], (a, b), "linear_counts", c), 0.0)
        assert by_hand == pytest.approx(cal.model("ff").force_n(c))


def test_old_fsr_file_without_formula_units_selection_still_loads(
    forced_run: tuple[Any, Path], tmp_path: Path
) -> None:
    _, out = forced_run
    raw = yaml.safe_load((out / "fsr.yaml").read_text())
    for key in ("formula", "units", "selection"):
        del raw["pads"]["ff"][key]
    (tmp_path / "fsr.yaml").write_text(yaml.safe_dump(raw, sort_keys=False))
    old = load_fsr_calibration(tmp_path)
    new = load_fsr_calibration(out)
    pc = old.data.pads["ff"]
    assert pc.formula == "" and pc.units == {} and pc.selection == "auto"
    assert old.model("ff").force_n(700) == new.model("ff").force_n(700)


def test_formula_contradicting_the_model_is_refused(
    forced_run: tuple[Any, Path], tmp_path: Path
) -> None:
    _, out = forced_run
    raw = yaml.safe_load((out / "fsr.yaml").read_text())
    raw["pads"]["ff"]["formula"] = model_formula("power_law")  # the model says linear_counts
    path = tmp_path / "fsr.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    with pytest.raises(ProfileError) as e:
        load_fsr_file(path)
    assert len(str(e.value).splitlines()) == 1
    assert "pads.ff.formula" in str(e.value) and "'F = a + b * c'" in str(e.value)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--model", "quadratic"], "Invalid value for '--model'"),
        (["--pads", "ff,xx"], "unknown pad 'xx'"),
        (["--ramp-s", "0.1"], "--ramp-s 0.1"),
        (["--max-force", "-1"], "--max-force -1"),
        (["--seed", "-2"], "Invalid value for '--seed'"),
        (["--no-such-flag"], "No such option"),
    ],
)
def test_calibrate_fsr_usage_errors_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    r = runner.invoke(app, ["calibrate-fsr", "--out", str(tmp_path), "--json", *args])
    assert r.exit_code == 2, r.output
    assert message in r.stderr and r.stdout == ""
    assert not (tmp_path / "fsr.yaml").exists()


def _fake_ports(monkeypatch: pytest.MonkeyPatch, ports: list[tuple[str, str]]) -> None:
    import serial.tools.list_ports

    found = [SimpleNamespace(device=d, description=desc) for d, desc in ports]
    monkeypatch.setattr(serial.tools.list_ports, "comports", lambda: found)


def test_missing_port_names_it_and_the_ports_found(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fake_ports(monkeypatch, [("/dev/ttyUSB0", "FT232R USB UART"), ("/dev/ttyACM0", "n/a")])
    r = runner.invoke(app, ["calibrate-fsr", "--out", str(tmp_path), "--port", "/dev/ttyUSB9"])
    assert r.exit_code == 5  # the rig is not there: SensorAbsentError, as when it is opened
    line = _one_error_line(r)
    assert "/dev/ttyUSB9" in line
    assert line.endswith("serial ports found: /dev/ttyACM0, /dev/ttyUSB0 (FT232R USB UART)")


def test_missing_gauge_port_with_no_ports_says_none_found(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fake_ports(monkeypatch, [])
    gauge = tmp_path / "ttyGAUGE"
    port = tmp_path / "ttyARDUINO"
    port.write_text("")  # present, so the gauge is the one reported
    r = runner.invoke(
        app, ["calibrate-fsr", "--out", str(tmp_path), "--port", str(port), "--gauge", str(gauge)]
    )
    assert r.exit_code == 5
    line = _one_error_line(r)
    assert f"--gauge: no serial device at {gauge}" in line and line.endswith("none found")


def test_without_port_the_ports_seen_are_named(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _fake_ports(monkeypatch, [("/dev/ttyUSB3", "Arduino Nano")])
    r = runner.invoke(app, ["calibrate-fsr", *FAST, "--out", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    assert "serial ports found: /dev/ttyUSB3 (Arduino Nano)" in r.stderr
    assert json.loads(r.stdout)["pads"]["ff"]["selection"] == "auto"


@pytest.mark.parametrize("command", ["calibrate-fsr", "tare"])
def test_help_states_the_real_calibration_folder(command: str) -> None:
    r = runner.invoke(app, [command, "--help"])
    assert r.exit_code == 0
    flat = "".join(r.stdout.split())  # help wraps lines; a path has no spaces of its own
    assert f"default:{data_dir() / 'calibration'}/<rig>/" in flat
    assert "--json" in r.stdout


# ------------------------------------------------------------------------------- tare ---


def test_tare_json_is_the_only_stdout(tmp_path: Path) -> None:
    r = runner.invoke(app, ["tare", "--out", str(tmp_path), "--samples", "20", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["kind"] == "biotac_tare" and doc["file"] == str(tmp_path / "biotac_tare.yaml")
    assert doc["samples"] == 20 and doc["previous"] is None
    assert set(doc["fingers"]) == {"ff", "mf", "rf", "lf", "th"}
    ff = doc["fingers"]["ff"]  # BioTac SP: 24 electrodes
    assert len(ff["electrodes_mean"]) == 24 and ff["n"] >= 20 and ff["pdc_mean"] > 0
    assert "BioTac tare" in r.stderr
    again = runner.invoke(app, ["tare", "--out", str(tmp_path), "--samples", "20", "--json"])
    assert json.loads(again.stdout)["previous"] == str(tmp_path / "biotac_tare.previous.yaml")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--absent", "zz"], "--absent: unknown finger 'zz'"),
        (["--samples", "2"], "--samples 2"),
        (["--rig", "no_such_rig"], "no rig profile 'no_such_rig'"),
        (["--seed", "-1"], "Invalid value for '--seed'"),
    ],
)
def test_tare_usage_errors_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    r = runner.invoke(app, ["tare", "--out", str(tmp_path), "--json", *args])
    assert r.exit_code == 2, r.output
    assert message in r.stderr and r.stdout == ""


def test_tare_on_shadow_without_a_ros_master_is_a_usage_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("ROS_MASTER_URI", raising=False)
    r = runner.invoke(app, ["tare", "--rig", "shadow", "--out", str(tmp_path), "--json"])
    assert r.exit_code == 2
    assert "no ROS master given" in _one_error_line(r)


def test_tare_absent_sensor_is_a_rig_fault(tmp_path: Path) -> None:
    r = runner.invoke(app, ["tare", "--out", str(tmp_path), "--absent", "mf", "--json"])
    assert r.exit_code == 5
    assert "BioTac mf is absent" in _one_error_line(r)

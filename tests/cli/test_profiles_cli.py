"""`graspctl profiles` through typer's CliRunner."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from graspctl.cli import app

runner = CliRunner()


def test_help_lists_commands() -> None:
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0
    assert "profiles" in r.output


def test_validate_all_shipped_profiles() -> None:
    r = runner.invoke(app, ["profiles", "validate"])
    assert r.exit_code == 0, r.output
    assert r.output.count("ok:") >= 12


def test_validate_broken_file_is_one_line_per_problem(tmp_path: Path) -> None:
    p = tmp_path / "obj.yaml"
    p.write_text("schema_version: 1\nname: x\nlabel: y\nshape: {kind: cone}\n")
    r = runner.invoke(app, ["profiles", "validate", str(p)])
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines == [f"error: {p}: shape.kind: 'cone' is not allowed; use one of: "
                     "cylinder, sphere, box, ellipsoid, stemmed_glass, capsule, rounded_box, "
                     "mug"] + [
        f"error: {p}: {key}: missing (required)"
        for key in ("mass_kg", "friction", "compliance", "randomise")
    ]  # fmt: skip
    assert "Traceback" not in r.output


def test_show_unknown_profile_is_one_line() -> None:
    r = runner.invoke(app, ["profiles", "show", "teapot"])
    assert r.exit_code == 2
    assert "no object profile 'teapot'" in r.output
    assert "Traceback" not in r.output


def test_show_rig() -> None:
    r = runner.invoke(app, ["profiles", "show", "sim"])
    assert r.exit_code == 0
    assert "tau_termination: 0.1" in r.output


def test_negative_seed_and_real_rig_are_one_clear_line() -> None:
    r = runner.invoke(app, ["grasp", "--seed", "-1", "--no-log", "-q"])
    assert r.exit_code == 2 and "Traceback" not in r.output
    # The real rig without its FSR calibration: a set-up step, named, before any connection.
    r = runner.invoke(
        app, ["grasp", "--rig", "shadow", "--no-log", "-q", "--calibration", "/nonexistent"]
    )
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.output
    assert "no FSR calibration for rig 'shadow'" in lines[0]
    assert "graspctl calibrate-fsr --rig shadow" in lines[0]


def test_analyze_negative_threshold_and_unwritable_render_are_one_line(tmp_path: Path) -> None:
    log = tmp_path / "x.mcap"
    log.write_bytes(b"not used: the threshold is checked first")
    r = runner.invoke(app, ["analyze", str(log), "--threshold", "-2"])
    assert r.exit_code == 2 and "--threshold must be a finite number in [0, " in r.output
    r = runner.invoke(app, ["render", "--times", "0.05", "--out", "/proc/graspctl/frames"])
    # 2: the frame cannot be written; 5: this machine has no offscreen GL. One line either way.
    assert r.exit_code in (2, 5), r.output
    assert isinstance(r.exception, SystemExit)
    assert r.output.strip().startswith("error: ") and len(r.output.strip().splitlines()) == 1

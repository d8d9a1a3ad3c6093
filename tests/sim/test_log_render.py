"""`graspctl render --log`: a recorded trial drawn from its own joints, arm height and the object's
true pose matches the frame rendered live at the same moment of the same trial."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.session import TrialSetup, open_trial

runner = CliRunner()
T_S = 2.5  # into the wrap/lift: fingers moved, object touched


def _gl_or_skip() -> None:
    from graspctl.errors import RigError
    from graspctl.rig.sim.render import choose_gl_backend

    try:
        choose_gl_backend()
    except RigError as e:
        pytest.skip(str(e))  # no offscreen GL on this machine: nothing to render with


def _png(path: Path) -> np.ndarray:
    import matplotlib.image

    return np.asarray(matplotlib.image.imread(path), dtype=np.float64)


def test_a_log_renders_as_the_trial_looked(tmp_path: Path) -> None:
    _gl_or_skip()
    log = tmp_path / "trial.mcap"
    with open_trial(TrialSetup(log_path=log, max_duration_s=T_S + 0.5)) as trial:
        trial.run()
    size = ["--width", "160", "--height", "120", "--camera", "side"]
    r = runner.invoke(app, ["render", "--log", str(log), "--times", str(T_S), *size,
                            "--out", str(tmp_path / "from_log")])  # fmt: skip
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["render", "--object", "bottle", "--times", str(T_S), *size,
                            "--out", str(tmp_path / "live")])  # fmt: skip
    assert r.exit_code == 0, r.output
    (from_log,) = (tmp_path / "from_log").glob("*.png")
    (live,) = (tmp_path / "live").glob("*.png")
    a, b = _png(from_log), _png(live)
    assert a.shape == b.shape
    differs = np.abs(a - b).max(axis=-1) > 0.1
    assert differs.mean() < 0.01, f"{differs.mean():.1%} of pixels differ"
    # ...and it is not a picture of the scene at rest: the same log at t=0 differs.
    r = runner.invoke(app, ["render", "--log", str(log), "--times", "0", *size,
                            "--out", str(tmp_path / "start")])  # fmt: skip
    (start,) = (tmp_path / "start").glob("*.png")
    assert (np.abs(_png(start) - a).max(axis=-1) > 0.1).mean() > 0.005


def test_a_log_without_profiles_is_one_line(tmp_path: Path) -> None:
    p = tmp_path / "x.mcap"
    p.write_bytes(b"not a log")
    r = runner.invoke(app, ["render", "--log", str(p), "--times", "1"])
    assert r.exit_code == 2
    assert r.output.strip().count("\n") == 0 and "Traceback" not in r.output

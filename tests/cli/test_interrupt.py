"""Ctrl-C and SIGTERM at any moment of a command's start-up end in one line and exit 130.

The first trial on a fresh data directory calibrates the simulated pads for several seconds:
the signal lands in that start-up work (imports, scene building, the press run), not in the
trial loop (whose own clean stop the trial tests cover).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize(("sig", "delay_s"), [(signal.SIGINT, 2.0), (signal.SIGTERM, 3.0)])
def test_a_signal_during_start_up_is_one_line_and_exit_130(
    tmp_path: Path, sig: signal.Signals, delay_s: float
) -> None:
    env = dict(os.environ, GRASPCTL_DATA_DIR=str(tmp_path / "data"))
    p = subprocess.Popen(
        [sys.executable, "-m", "graspctl", "grasp", "--object", "bottle", "--no-log", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=tmp_path,
        # A test run started in the background (`cmd &` without job control) inherits SIGINT
        # ignored, and Python then never turns it into KeyboardInterrupt: give the command
        # the disposition a terminal gives it, which is what this test is about.
        preexec_fn=_default_sigint,
    )
    time.sleep(delay_s)
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err
    assert err.strip().splitlines()[-1] == "interrupted"

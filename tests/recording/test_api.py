"""The recorder API the trial loop imports: typed, light, and met by both recorders."""

from __future__ import annotations

import inspect
import subprocess
import sys

from graspctl.recording.api import NullRecorder, Recorder
from graspctl.recording.writer import TrialRecorder


def test_importing_the_recorder_api_loads_no_mcap_zstd_or_numpy() -> None:
    code = (
        "import sys, graspctl.recording.api, graspctl.recording\n"
        "from graspctl.recording import NullRecorder, Recorder\n"
        "heavy = [m for m in ('mcap', 'zstandard', 'numpy') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_both_recorders_have_every_protocol_method_with_its_parameters() -> None:
    names = [
        n for n, _ in inspect.getmembers(Recorder, inspect.isfunction) if not n.startswith("_")
    ]
    assert set(names) >= {"biotac", "fsr", "joints", "controller_state", "event", "truth"}
    for cls in (NullRecorder, TrialRecorder):
        for n in names:
            want = list(inspect.signature(getattr(Recorder, n)).parameters)
            got = list(inspect.signature(getattr(cls, n)).parameters)
            assert got == want, (cls.__name__, n)


def test_lazy_package_names_resolve_and_unknown_ones_raise() -> None:
    import graspctl.recording as R

    assert R.TrialRecorder is TrialRecorder
    assert callable(R.open_log)
    try:
        R.nothing_here  # noqa: B018
    except AttributeError as e:
        assert "nothing_here" in str(e)
    else:
        raise AssertionError("no AttributeError")

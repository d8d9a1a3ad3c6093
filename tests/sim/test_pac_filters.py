"""The PAC's stored filter designs and compiled band-pass are scipy.signal's, to the bit."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy import signal

from graspctl.rig.sim import kernels, pac_filters
from graspctl.rig.sim.biotac import PAC_HP_HZ, VIB_BAND_HZ


def _scipy_designs(rate: float) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    nyq = rate / 2
    b, a = signal.butter(1, PAC_HP_HZ / nyq, btype="highpass")
    zi0 = float(signal.lfilter_zi(b, a)[0])
    lo, hi = VIB_BAND_HZ
    sos = signal.butter(2, [lo / nyq, min(hi, 0.9 * nyq) / nyq], btype="band", output="sos")
    return b, a, zi0, sos


@pytest.mark.parametrize("rate", [pac_filters.STORED_RATE_HZ, 1000.0, 2200.0])
def test_the_designs_are_scipys_stored_or_not(rate: float) -> None:
    b, a, zi0, sos = pac_filters.designs(rate, PAC_HP_HZ, VIB_BAND_HZ)
    rb, ra, rzi0, rsos = _scipy_designs(rate)
    assert np.array_equal(b, rb) and np.array_equal(a, ra) and zi0 == rzi0
    assert np.array_equal(sos, rsos)
    # the stored arrays are copies: a caller cannot change the next trial's filter
    b[0] = 0.0
    assert pac_filters.designs(rate, PAC_HP_HZ, VIB_BAND_HZ)[0][0] == rb[0]


@pytest.mark.parametrize("mode", ["auto", "numpy"])
def test_the_band_pass_over_columns_is_scipys_sosfilt(
    mode: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(pac_filters.ENV, mode)
    sos = pac_filters.designs(pac_filters.STORED_RATE_HZ, PAC_HP_HZ, VIB_BAND_HZ)[3]
    x = np.random.default_rng(7).normal(size=(5000, 5))
    got = pac_filters.bandpass_columns(sos, x)
    assert np.array_equal(got, signal.sosfilt(sos, x, axis=0))
    # and the loop itself, uncompiled (where numba compiles it, the line above ran that copy)
    out = np.empty_like(x)
    pac_filters._sosfilt_columns(sos, x, out)
    assert np.array_equal(out, got)


def test_the_environment_switch_is_the_kernels_one() -> None:
    assert pac_filters.ENV == kernels.ENV


def test_a_simulated_rig_opens_without_importing_scipy_signal() -> None:
    code = (
        "import sys\n"
        "from graspctl.profiles import load_object, load_rig\n"
        "from graspctl.rig.sim import SimRig\n"
        "with SimRig(load_rig('sim'), load_object('bottle'), 0) as rig:\n"
        "    pass\n"
        "print('scipy.signal' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    have_numba = True
    try:
        import numba  # noqa: F401
    except ImportError:
        have_numba = False
    # without numba the band-pass is scipy's own, and imports it
    assert out.stdout.strip() == ("False" if have_numba else "True"), out.stderr

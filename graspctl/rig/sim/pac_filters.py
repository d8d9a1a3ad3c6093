"""The simulated PAC's two filters, without importing scipy.signal on the common path.

:class:`graspctl.rig.sim.biotac.BioTacBank` needs a first-order Butterworth high-pass (the
PAC's AC coupling) and a second-order Butterworth band-pass run once over 40 s of noise (the
stick-slip texture table), both from ``scipy.signal``. Importing scipy.signal took 1.4-1.9 s
here (it pulls scipy.stats, .linalg and .optimize in), more than the rest of a simulated
trial's start-up together, and every ``graspctl grasp``, render and batch worker paid it.

- The designs for the PAC rate every shipped profile uses (2 kHz) are stored below as the floats
  ``scipy.signal.butter`` returns for it (tests/sim/test_pac_filters.py checks them equal, to
  the bit). Any other rate asks scipy.signal.
- The band-pass over the table is a compiled loop where numba is installed (the ``fast`` extra;
  ``GRASPCTL_SIM_KERNEL=numpy`` turns it off): ``scipy.signal.sosfilt``'s transposed direct
  form II, the same operations in the same order, so the same numbers (checked in the tests).
  Without numba it is scipy's own ``sosfilt``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]

ENV = "GRASPCTL_SIM_KERNEL"
"""graspctl.rig.sim.kernels.ENV, named again: kernels imports biotac, which imports this."""

STORED_RATE_HZ = 2000.0
"""The PAC rate whose designs are stored (``sim.pac_rate_hz``'s default)."""
# scipy.signal.butter(1, 10 / 1000, btype="highpass"), its lfilter_zi's first element, and
# butter(2, [60 / 1000, 600 / 1000], btype="band", output="sos") (scipy 1.17), as plain floats:
# (rate, high-pass edge, band edges) -> (b, a, zi0, sos). Arrays are made per call (copies).
_Design = tuple[list[float], list[float], float, list[list[float]]]
_STORED: dict[tuple[float, float, float, float], _Design] = {
    (STORED_RATE_HZ, 10.0, 60.0, 600.0): (
        [0.9845337085968967, -0.9845337085968967],
        [1.0, -0.9690674171937933],
        -0.9845337085968976,
        [
            [0.33068254757914384, 0.6613650951582877, 0.33068254757914384, 1.0,
             0.30916770969652696, 0.22759240143970497],
            [1.0, -2.0, 1.0, 1.0, -1.7352600307482615, 0.7707287329332915],
        ],
    ),
}  # fmt: skip


def designs(
    pac_rate_hz: float, highpass_hz: float, band_hz: tuple[float, float]
) -> tuple[F64, F64, float, F64]:
    """``(b, a, zi0, sos)``: the high-pass's coefficients and its ``lfilter_zi``'s first element,
    and the band-pass's second-order sections (its upper edge capped at 0.9 of Nyquist)."""
    lo, hi = band_hz
    key = (float(pac_rate_hz), float(highpass_hz), float(lo), float(hi))
    got = _STORED.get(key)
    if got is not None:
        b, a, zi0, sos = got
        return np.array(b), np.array(a), zi0, np.array(sos)
    from scipy import signal  # a rate nothing ships with: the design itself

    nyq = pac_rate_hz / 2
    b, a = signal.butter(1, highpass_hz / nyq, btype="highpass")
    zi0 = float(signal.lfilter_zi(b, a)[0])
    sos = signal.butter(2, [lo / nyq, min(hi, 0.9 * nyq) / nyq], btype="band", output="sos")
    return np.asarray(b), np.asarray(a), zi0, np.asarray(sos)


def _sosfilt_columns(sos: F64, x: F64, out: F64) -> None:
    """scipy.signal.sosfilt(sos, x, axis=0) into ``out``, zero initial state: per column, per
    sample, per section ``y = b0 x + z0``, ``z0 = b1 x - a1 y + z1``, ``z1 = b2 x - a2 y``
    (sections normalised, a0 = 1), evaluated left to right as scipy's loop does."""
    n, m = x.shape
    ns = sos.shape[0]
    z = np.zeros((ns, 2))
    for j in range(m):
        z[:, :] = 0.0
        for i in range(n):
            xc = x[i, j]
            for s in range(ns):
                xn = sos[s, 0] * xc + z[s, 0]
                z[s, 0] = sos[s, 1] * xc - sos[s, 4] * xn + z[s, 1]
                z[s, 1] = sos[s, 2] * xc - sos[s, 5] * xn
                xc = xn
            out[i, j] = xc


_COMPILED: Callable[..., Any] | None = None


def _compiled() -> Callable[..., Any] | None:
    global _COMPILED
    if os.environ.get(ENV, "auto").strip().lower() == "numpy":
        return None
    if _COMPILED is None:
        try:
            import numba
        except ImportError:
            return None
        _COMPILED = numba.njit(cache=True, nogil=True)(_sosfilt_columns)
    return _COMPILED


def bandpass_columns(sos: F64, x: F64) -> F64:
    """``x`` (samples, columns) through the sections ``sos`` along its first axis, from rest:
    ``scipy.signal.sosfilt(sos, x, axis=0)``'s numbers."""
    loop = _compiled()
    if loop is None:
        from scipy import signal  # no numba: scipy's own loop (and its import)

        return np.asarray(signal.sosfilt(sos, x, axis=0))
    out = np.empty_like(x, dtype=np.float64)
    loop(np.ascontiguousarray(sos, dtype=np.float64), np.asarray(x, dtype=np.float64), out)
    return out


__all__ = ["STORED_RATE_HZ", "bandpass_columns", "designs"]

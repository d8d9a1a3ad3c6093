"""Is there a slip signal to detect on? Absent, empty, sparse and flat channels, named.

"0 slip events" from a channel that carries nothing is not a result: a recording without PDC
(faked with a constant, or marked absent), a finger whose BioTac was disconnected, or a log cut
before the lift all gave it silently. Each finger's channel is classified over the detection
span (lift start to the end of the trial, or the whole log without a lift):

- ``absent``: the sensor or channel is not in the log (every frame 'absent', no PAC samples,
  no electrodes, or no tare baseline for the finger);
- ``empty``: the channel exists but has no sample in the detection span;
- ``sparse``: samples, but no two consecutive windows with ``min_samples`` each, so no slope
  change could be compared;
- ``flat``: the signal is constant over the span (to rounding): a constant stands in for data;
- ``ok`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from graspctl.analysis.slopes import FingerSlopes
from graspctl.control.params import TareParams

NS = 1_000_000_000

PROBLEMS = ("absent", "empty", "sparse", "flat")


def units(channel: str) -> tuple[str, str]:
    """(signal unit, slope unit) of a slip channel."""
    if channel == "pac_energy":
        return "counts^2", "counts^2/s"
    return "S", "S/s"


def definition(channel: str, tare: TareParams, clip: bool = False) -> str:
    """What the slip signal's axis means, in words (the core's normalisation, tare.py)."""
    w = f"{tare.window_counts:g}"
    clipped = ", clipped to [0, 1]" if clip else ""
    if channel == "pac_energy":
        return "PAC energy: mean of (PAC - tare PAC mean)^2 over each frame's samples, counts^2"
    if channel == "electrodes":
        what = f"mean of the {tare.electrode_top_k} largest (E_tare - E) / {w} counts"
        return f"S = {what}{clipped} (electrode values fall under pressure)"
    if tare.normalisation == "minmax":
        return f"S = ((PDC - PDC_tare) / {w} counts + 1) / 2: 0.5 at the tare{clipped}"
    return f"S = (PDC - PDC_tare) / {w} counts: 0 at the tare, 1 at {w} counts above{clipped}"


@dataclass(frozen=True)
class SignalCheck:
    finger: str | None
    channel: str
    status: str  # "ok" or one of PROBLEMS
    detail: str = ""
    samples: int = 0
    """Samples in the detection span."""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict[str, Any]:
        return {
            "finger": self.finger,
            "channel": self.channel,
            "status": self.status,
            "detail": self.detail,
            "samples": self.samples,
        }

    def warning(self, source: str) -> str:
        who = f"{self.finger}/{self.channel}" if self.finger else self.channel
        return (
            f"{source}: {who}: {self.status.upper()} slip signal: {self.detail}; "
            "no slip can be detected on it (its '0 slip events' is not a result)"
        )


def absent(finger: str | None, channel: str, why: str) -> SignalCheck:
    return SignalCheck(finger, channel, "absent", why)


def check_signal(
    t_ns: np.ndarray,
    x: np.ndarray,
    fs: FingerSlopes,
    span: tuple[int, int],
    log_start_ns: int,
) -> SignalCheck:
    """Classify one finger's channel over ``span`` [t0, t1) (see the module docstring)."""
    f, ch = fs.finger, fs.channel
    a, b = ((v - log_start_ns) / NS for v in span)
    where = f"in the detection span ({a:.2f}-{b:.2f} s from the log start)"
    if t_ns.size == 0:
        return absent(f, ch, "no samples in the log")
    m = (t_ns >= span[0]) & (t_ns < span[1])
    n = int(np.count_nonzero(m))
    if n == 0:
        return SignalCheck(f, ch, "empty", f"no samples {where}", 0)
    w = fs.windows
    in_span = (w.start_ns >= span[0]) & (w.start_ns < span[1])
    compared = int(np.count_nonzero(in_span & np.isfinite(fs.delta)))
    if compared == 0:
        fitted = int(np.count_nonzero(in_span & np.isfinite(w.slope)))
        return SignalCheck(
            f, ch, "sparse",
            f"{n} samples in {int(np.count_nonzero(in_span))} windows {where}, {fitted} with the "
            f"{fs.min_samples} samples a slope needs, no two consecutive: nothing to compare",
            n,
        )  # fmt: skip
    xs = x[m]
    ptp = float(np.ptp(xs))
    scale = max(1.0, float(np.max(np.abs(xs))))
    if not np.isfinite(ptp) or ptp <= 1e-9 * scale:
        unit = units(ch)[0]
        return SignalCheck(
            f, ch, "flat",
            f"constant {float(xs[0]):.6g} {unit} over all {n} samples {where}", n,
        )  # fmt: skip
    return SignalCheck(f, ch, "ok", "", n)

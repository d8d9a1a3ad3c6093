"""A simulated calibration bench: a motorised press, the hand's FSR pads, and an HX711 load cell.

No MuJoCo and no rig: the press pushes a load cell onto one pad at a time along a known force
profile (rest, ramp 0 -> max, hold, ramp max -> 0, rest), and both sensors see that force:

- the pads through :class:`~graspctl.rig.sim.fsr_model.FsrPadModel` (with hysteresis and creep,
  :class:`~graspctl.rig.sim.fsr_model.FsrPadStream`), sampled at ``fsr_rate_hz`` (500 Hz, as the
  simulated hand's pads);
- the reference through :class:`~graspctl.rig.sim.loadcell.LoadCellModel` at 80 Hz. The HX711
  integrates over its conversion period, so each reading is the mean force over the 12.5 ms before
  its stamp (the procedure centres it).

**Seed contract.** The pads are ``FsrPadModel.from_seed(pads, seed)``: per-pad variation depends
only on ``(seed, pad name)``, and the simulated hand builds its pads the same way
(``FsrPadModel.from_seed(graspctl.frames.FINGERS, rig_seed)``). So a calibration made on this
press with the rig's seed is the calibration of the simulated hand's pads.

The press is a :class:`~graspctl.rig.base.FsrPads`, a :class:`~graspctl.rig.base.ReferenceForce`,
a :class:`~graspctl.rig.base.RigClock` (``wait_until`` advances simulated time; nothing sleeps)
and a :class:`~graspctl.calibration.procedure.PadGuide` (``begin(pad, ...)`` starts the motor).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from graspctl.errors import CalibrationError, RigError
from graspctl.frames import FINGERS, ForceSample, FsrFrame
from graspctl.rig.base import Connection
from graspctl.rig.sim.fsr_model import FsrPadModel, FsrPadStream
from graspctl.rig.sim.loadcell import LoadCellModel

FloatArray = npt.NDArray[np.float64]
MAX_PRESS_FORCE_N = 50.0
"""The paper calibrates to 50 N; the 400-series pads are specified to ~20 N and saturate."""


@dataclass(frozen=True)
class PressProfile:
    """Force against time for one press cycle. The ramps follow ``max * s**shape`` so that low
    forces, where contact is decided (~0.3 N), get as many samples as high ones."""

    rest_s: float = 0.6
    ramp_up_s: float = 4.0
    hold_s: float = 0.5
    ramp_down_s: float = 4.0
    shape_exponent: float = 2.0
    wobble_n: float = 0.02
    """Motor ripple amplitude (3 Hz): a real press is not perfectly smooth."""

    @property
    def duration_s(self) -> float:
        return 2 * self.rest_s + self.ramp_up_s + self.hold_s + self.ramp_down_s

    def force_n(self, t_s: FloatArray, max_force_n: float) -> FloatArray:
        t = np.asarray(t_s, dtype=np.float64)
        t_up = self.rest_s
        t_hold = t_up + self.ramp_up_s
        t_down = t_hold + self.hold_s
        t_end = t_down + self.ramp_down_s
        s = np.zeros_like(t)
        up = (t >= t_up) & (t < t_hold)
        s[up] = (t[up] - t_up) / self.ramp_up_s
        s[(t >= t_hold) & (t < t_down)] = 1.0
        down = (t >= t_down) & (t < t_end)
        s[down] = 1.0 - (t[down] - t_down) / self.ramp_down_s
        f = max_force_n * s**self.shape_exponent
        on = f > 0
        f[on] += self.wobble_n * np.sin(2 * np.pi * 3.0 * t[on]) * np.minimum(f[on], 1.0)
        return np.asarray(np.maximum(f, 0.0))


class SimPress(Connection):
    """Simulated press bench (see module docstring)."""

    name = "sim-press"

    def __init__(
        self,
        pads: Sequence[str] = FINGERS,
        *,
        seed: int = 0,
        max_force_n: float = 20.0,
        fsr_rate_hz: float = 500.0,
        profile: PressProfile | None = None,
        dynamics: bool = True,
    ) -> None:
        if not 0 < max_force_n <= MAX_PRESS_FORCE_N:
            raise CalibrationError(
                f"max force {max_force_n:g} N is outside (0, {MAX_PRESS_FORCE_N:g}] N"
            )
        unknown = [p for p in pads if p not in FINGERS]
        if unknown:
            raise CalibrationError(f"unknown pad {unknown[0]!r}; use: {', '.join(FINGERS)}")
        self._pads = tuple(pads)
        self.seed = seed
        self.max_force_n = max_force_n
        self.profile = profile or PressProfile()
        self.model = FsrPadModel.from_seed(self._pads, seed)
        self.loadcell = LoadCellModel.from_seed(seed)
        self._stream: FsrPadStream | None = self.model.stream() if dynamics else None
        self._rng = np.random.default_rng(np.random.SeedSequence([seed & 0xFFFFFFFF, 0x9E55]))
        self._fsr_period_ns = round(1e9 / fsr_rate_hz)
        self._lc_period_ns = round(1e9 / self.loadcell.rate_hz)
        self._now_ns = 0
        self._next_fsr_ns = 0
        self._next_lc_ns = self._lc_period_ns
        self._presses: list[tuple[int, int, float]] = []  # (pad index, start ns, max N)
        self._fsr: list[FsrFrame] = []
        self._force: list[ForceSample] = []
        self._tare_raw = float(self.loadcell.offset_raw)
        self._open = False

    # ------------------------------------------------------------------------ lifecycle ---

    def connect(self) -> None:
        # Tare the load cell unloaded, as a real bench does at power-up (16 readings).
        raw = self.loadcell.raw(np.zeros(16), self._rng)
        self._tare_raw = float(raw.mean())
        self._open = True

    def close(self) -> None:
        self._open = False

    # --------------------------------------------------------------------------- guide ---

    def press(self, pad: str, max_force_n: float | None = None) -> float:
        """Start a press cycle on ``pad`` now; returns its duration in seconds."""
        if pad not in self._pads:
            raise CalibrationError(f"pad {pad!r} is not on this press; it has {self._pads}")
        self._presses.append((self._pads.index(pad), self._now_ns, max_force_n or self.max_force_n))
        return self.profile.duration_s

    def begin(self, pad: str, instruction: str) -> None:
        """PadGuide: the motor needs no instructions, it just presses."""
        self.press(pad)

    def rejected(self, pad: str, reason: str) -> bool:
        """PadGuide: a motor repeats the same press, so a retry would not help."""
        return False

    # ----------------------------------------------------------------------- the truth ---

    def true_force_n(self, stamps_ns: npt.ArrayLike) -> FloatArray:
        """True force on each pad (n, n_pads) at ``stamps_ns``."""
        t = np.asarray(stamps_ns, dtype=np.int64)
        out = np.zeros((t.shape[0], len(self._pads)))
        for idx, start, fmax in self._presses:
            rel = (t - start) / 1e9
            inside = (rel >= 0) & (rel <= self.profile.duration_s)
            if inside.any():
                out[inside, idx] += self.profile.force_n(rel[inside], fmax)
        return out

    # ---------------------------------------------------------------------- protocols ---

    @property
    def pads(self) -> Sequence[str]:
        return self._pads

    def now_ns(self) -> int:
        return self._now_ns

    def wait_until(self, t_ns: int) -> None:
        if not self._open:
            raise RigError("sim press is not connected")
        if t_ns <= self._now_ns:
            return
        if self._next_fsr_ns <= t_ns:
            stamps = np.arange(self._next_fsr_ns, t_ns + 1, self._fsr_period_ns, dtype=np.int64)
            f = self.true_force_n(stamps)
            dt = self._fsr_period_ns / 1e9
            if self._stream is not None:
                counts = self._stream.counts(f, dt, self._rng)
            else:
                counts = self.model.counts(f, self._rng)
            for s, row in zip(stamps.tolist(), counts.tolist(), strict=True):
                self._fsr.append(
                    FsrFrame(stamp_ns=s, counts=dict(zip(self._pads, row, strict=True)))
                )
            self._next_fsr_ns = int(stamps[-1]) + self._fsr_period_ns
        if self._next_lc_ns <= t_ns:
            stamps = np.arange(self._next_lc_ns, t_ns + 1, self._lc_period_ns, dtype=np.int64)
            # HX711: the reading is the mean over its conversion period (5 sub-samples).
            sub = stamps[:, None] - (np.arange(5)[None, :] * self._lc_period_ns) // 5
            f_true = self.true_force_n(sub.ravel()).sum(axis=1).reshape(sub.shape).mean(axis=1)
            raw = self.loadcell.raw(f_true, self._rng)
            newtons = self.loadcell.to_newtons(raw, self._tare_raw)
            for s, v in zip(stamps.tolist(), newtons.tolist(), strict=True):
                self._force.append(ForceSample(stamp_ns=s, force_n=v))
            self._next_lc_ns = int(stamps[-1]) + self._lc_period_ns
        self._now_ns = t_ns

    def read_fsr(self) -> list[FsrFrame]:
        out, self._fsr = self._fsr, []
        return out

    def read_force(self) -> list[ForceSample]:
        out, self._force = self._force, []
        return out


__all__ = ["MAX_PRESS_FORCE_N", "PressProfile", "SimPress"]

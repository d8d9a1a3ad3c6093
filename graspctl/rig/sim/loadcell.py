"""A load cell on an HX711 24-bit bridge ADC (pure numpy): the calibration reference.

Numbers (Avia Semiconductor HX711 datasheet):

- 24-bit two's complement output, 0x800000..0x7FFFFF; channel A at gain 128 has a full-scale
  differential input of +-0.5 * AVDD / 128 = +-19.53 mV at AVDD = 5 V, so one count is
  ~2.33 nV and one microvolt is ~430 counts.
- Output rate 10 or 80 samples/s (RATE pin); 80 Hz here, as a calibration press needs it.
- Input-referred noise at gain 128: 50 nV rms at 10 SPS, 90 nV rms at 80 SPS.

The cell: a 10 kg (98.1 N) bar cell at 2 mV/V excited from the same 5 V, so 10 mV at full scale,
~102 uV/N, ~43,900 counts/N. Bridge offset (zero imbalance) is up to +-2 % of full scale on cheap
cells, which is why the cell needs a tare. A bench also shakes: a mechanical/electrical noise
floor of ~3 mN rms sits on top of the chip's noise. Non-linearity 0.03 % FS (a typical C3 cell).

``to_newtons`` uses the cell's known sensitivity (its calibration certificate): the reference is
trusted, it only needs taring.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Int64Array = npt.NDArray[np.int64]

HX711_MIN = -(1 << 23)
HX711_MAX = (1 << 23) - 1
HX711_FULL_SCALE_V = 0.5 * 5.0 / 128.0  # +-19.53 mV at gain 128, AVDD 5 V
COUNTS_PER_V = (1 << 23) / HX711_FULL_SCALE_V
CELL_CAPACITY_N = 98.1  # 10 kg
CELL_SENSITIVITY_V_PER_V = 2.0e-3
EXCITATION_V = 5.0
NOMINAL_COUNTS_PER_N = CELL_SENSITIVITY_V_PER_V * EXCITATION_V / CELL_CAPACITY_N * COUNTS_PER_V
_CHIP_NOISE_V = 90e-9  # 80 SPS, gain 128
_BENCH_NOISE_N = 0.003
_NONLIN_FS = 3e-4


@dataclass(frozen=True)
class LoadCellModel:
    """HX711 + bar load cell: force (N) -> raw 24-bit counts, and back through a tare."""

    counts_per_n: float
    offset_raw: float
    rate_hz: float = 80.0
    nonlinearity: float = 0.0
    """Signed fraction of full scale at mid-range (parabolic bow, 0 at 0 and at capacity)."""

    @classmethod
    def from_seed(cls, seed: int, rate_hz: float = 80.0) -> LoadCellModel:
        g = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0x4A711]))
        full_scale_counts = CELL_SENSITIVITY_V_PER_V * EXCITATION_V * COUNTS_PER_V
        return cls(
            counts_per_n=NOMINAL_COUNTS_PER_N,
            offset_raw=float(g.uniform(-0.02, 0.02) * full_scale_counts),
            rate_hz=rate_hz,
            nonlinearity=float(g.uniform(-_NONLIN_FS, _NONLIN_FS)),
        )

    @property
    def noise_n(self) -> float:
        """Total rms noise of one reading, newtons."""
        chip_n = _CHIP_NOISE_V * COUNTS_PER_V / self.counts_per_n
        return float(np.hypot(chip_n, _BENCH_NOISE_N))

    def raw(self, force_n: npt.ArrayLike, rng: np.random.Generator) -> Int64Array:
        """Raw HX711 readings (int64, clipped to the 24-bit range) for true forces ``force_n``."""
        f = np.asarray(force_n, dtype=np.float64)
        u = f / CELL_CAPACITY_N
        bow = 4.0 * self.nonlinearity * CELL_CAPACITY_N * u * (1.0 - u)
        f_meas = f + bow + rng.normal(0.0, self.noise_n, size=f.shape)
        raw = np.round(self.offset_raw + f_meas * self.counts_per_n)
        return np.clip(raw, HX711_MIN, HX711_MAX).astype(np.int64)

    def to_newtons(self, raw: npt.ArrayLike, tare_raw: float) -> FloatArray:
        """Force from raw readings, given the raw reading ``tare_raw`` taken unloaded."""
        return np.asarray((np.asarray(raw, dtype=np.float64) - tare_raw) / self.counts_per_n)


__all__ = ["HX711_MAX", "HX711_MIN", "NOMINAL_COUNTS_PER_N", "LoadCellModel"]

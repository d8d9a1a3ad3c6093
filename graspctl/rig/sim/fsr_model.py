"""Interlink FSR 400-series pads read through a voltage divider by a 10-bit ADC (pure numpy).

The physics (docs/sensors.md, Interlink "FSR 400 Series Integration Guide"):

- Resistance falls as a power law of force, and the exponent flattens at high force (the pad
  saturates). The guide's divider table, for a 10 kOhm resistor at 5 V, gives
  0.2 N ~ 30 kOhm, 1 N ~ 6 kOhm, 10 N ~ 1 kOhm, 100 N ~ 250 Ohm. A quadratic in log-log space
  goes through all four within 3 % (``_LOGR_POLY``), is smooth (no knees for a fit to lock onto)
  and stays monotone far beyond 100 N.
- Below the actuation force (~0.1-0.2 N, guide: "actuation force") the pad is open, > 1 MOhm, so
  it reads ~0 counts. That is modelled as a smooth turn-on of the conductance plus a 10 MOhm leak.
- Part-to-part repeatability is +-15-25 % (guide, "part-to-part repeatability"): each pad gets a
  resistance scale (lognormal, sigma 12 %, clipped to +-22 %), a slightly different exponent and
  its own actuation force. The 10 kOhm resistor is a 1 % part.
- Wiring: FSR from 5 V to the ADC pin, the resistor from the pin to ground, so
  ``V = Vcc * R_m / (R_m + R_fsr)`` and counts rise with force. The ATmega328P ADC gives
  ``counts = floor(V * 1024 / Vref)`` clipped to 1023 (datasheet section 24.7); Vref is the same
  5 V rail, so the divider is ratiometric and the supply drops out of the counts.
- ADC noise of ~1 count (about 0.7 LSB rms of input noise, then quantisation).

Per-pad parameters come from ``(seed, pad name)`` only, so ``FsrPadModel.from_seed(FINGERS, s)``
in the simulated hand and ``FsrPadModel.from_seed(("ff",), s)`` in the simulated calibration press
describe the *same* physical ff pad: a calibration made on the press with the rig seed is the
right calibration for the simulated hand.

:class:`FsrPadModel` is stateless (``counts`` maps force to counts sample by sample). For time
series, :class:`FsrPadStream` adds the guide's hysteresis (~+10 % on unloading) and creep (a few
per cent over seconds under constant load); it carries state, so use one stream per pad set.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int32]

VCC_V = 5.0
"""Arduino Nano supply and ADC reference (AVcc = Vcc, ratiometric)."""
DIVIDER_R_OHM = 10_000.0
"""Measuring resistor of the divider (Interlink guide's worked example: 10 kOhm)."""
ADC_STEPS = 1024
"""ATmega328P 10-bit ADC: counts = Vin * 1024 / Vref, max 1023."""
ADC_MAX = ADC_STEPS - 1

# log10(R / Ohm) = a*x^2 + b*x + c with x = log10(F / N); least squares through the guide's four
# divider points above (0.2 N, 30k), (1 N, 6k), (10 N, 1k), (100 N, 250): residuals < 3 %.
_LOGR_POLY = (0.10458583, -0.90349701, 3.78954018)
_OPEN_R_OHM = 10.0e6
"""Unloaded pad (FSR 402 datasheet: non-actuated resistance > 10 MOhm)."""
_F_CLAMP_N = 500.0
"""Forces beyond this are treated as this (the pad is fully saturated long before)."""
ADC_NOISE_LSB = 0.7
"""Input-referred ADC noise, rms, in LSB: ~1 count of jitter after quantisation."""
_ADC_NOISE_LSB = ADC_NOISE_LSB  # former private name, kept for existing importers

# Dynamics (FsrPadStream): Interlink guide, "hysteresis +10 % average (R_F+ - R_F-)/R_F+" and
# "drift < 5 % per log10(time)" under a constant load.
HYSTERESIS_FRAC = 0.10
HYSTERESIS_TAU_S = 4.0
CREEP_FRAC = 0.04
CREEP_TAU_S = 3.0


def _pad_rng(seed: int, pad: str) -> np.random.Generator:
    # crc32 rather than hash(): stable across processes (PYTHONHASHSEED) and Python versions.
    return np.random.default_rng(
        np.random.SeedSequence([int(seed) & 0xFFFFFFFF, zlib.crc32(pad.encode())])
    )


@dataclass(frozen=True)
class FsrPadModel:
    """Per-pad FSR parameters, vectorised over pads (the last axis of every array)."""

    pads: tuple[str, ...]
    r_scale: FloatArray = field(repr=False)
    """Resistance multiplier per pad (part-to-part variation)."""
    exponent_scale: FloatArray = field(repr=False)
    """Multiplier on the log-log slope per pad."""
    actuation_n: FloatArray = field(repr=False)
    """Force where the pad closes (conductance fully on above it)."""
    divider_r_ohm: FloatArray = field(repr=False)
    """Actual measuring resistor per pad (1 % parts)."""

    @classmethod
    def from_seed(cls, pads: Sequence[str], seed: int) -> FsrPadModel:
        """Pads with their part-to-part variation drawn from ``(seed, pad name)``."""
        r_scale, exp_scale, act, rm = [], [], [], []
        for pad in pads:
            g = _pad_rng(seed, pad)
            r_scale.append(float(np.exp(np.clip(g.normal(0.0, 0.12), -0.2, 0.2))))
            exp_scale.append(float(1.0 + np.clip(g.normal(0.0, 0.04), -0.08, 0.08)))
            act.append(float(g.uniform(0.08, 0.15)))
            rm.append(float(DIVIDER_R_OHM * (1.0 + g.uniform(-0.01, 0.01))))
        return cls(
            pads=tuple(pads),
            r_scale=np.asarray(r_scale),
            exponent_scale=np.asarray(exp_scale),
            actuation_n=np.asarray(act),
            divider_r_ohm=np.asarray(rm),
        )

    @classmethod
    def nominal(cls, pads: Sequence[str]) -> FsrPadModel:
        """Pads exactly on the guide's curve (no variation): useful as a reference in tests."""
        n = len(pads)
        return cls(
            pads=tuple(pads),
            r_scale=np.ones(n),
            exponent_scale=np.ones(n),
            actuation_n=np.full(n, 0.1),
            divider_r_ohm=np.full(n, DIVIDER_R_OHM),
        )

    # ----------------------------------------------------------------------------- physics ---

    def resistance_ohm(self, force_n: npt.ArrayLike) -> FloatArray:
        """Pad resistance for true force ``force_n`` of shape (..., n_pads)."""
        f = np.clip(np.asarray(force_n, dtype=np.float64), 0.0, _F_CLAMP_N)
        x = np.log10(np.maximum(f, 1e-3))
        a, b, c = _LOGR_POLY
        # Scale the slope about the 1 N point so the exponent varies without moving 1 N much.
        log_r = c + self.exponent_scale * (b * x + a * x * x)
        g_closed = 1.0 / (self.r_scale * 10.0**log_r)
        # Smooth turn-on over [actuation/2, actuation]: smoothstep, 0 below, 1 above.
        s = np.clip((f - 0.5 * self.actuation_n) / (0.5 * self.actuation_n), 0.0, 1.0)
        s = s * s * (3.0 - 2.0 * s)
        g = g_closed * s + 1.0 / _OPEN_R_OHM
        return np.asarray(1.0 / g)

    def voltage_v(self, force_n: npt.ArrayLike) -> FloatArray:
        r = self.resistance_ohm(force_n)
        return np.asarray(VCC_V * self.divider_r_ohm / (self.divider_r_ohm + r))

    def ideal_counts(self, force_n: npt.ArrayLike) -> FloatArray:
        """Noise-free, unquantised ADC reading (float counts)."""
        return np.asarray(self.voltage_v(force_n) * (ADC_STEPS / VCC_V))

    def counts(self, force_n: npt.ArrayLike, rng: np.random.Generator) -> IntArray:
        """ADC counts (int, 0..1023) for true force ``force_n`` of shape (..., n_pads)."""
        return _quantise(self.ideal_counts(force_n), rng)

    def stream(self) -> FsrPadStream:
        """A stateful reader of these pads with hysteresis and creep, for time series."""
        return FsrPadStream(self)


class FsrCountsTable:
    """Fast path: :meth:`FsrPadModel.ideal_counts` tabulated once, interpolated per sample.

    The table is uniform in ``sqrt(force)`` (fine where the pad's curve is steep, at small
    forces) up to ``max_force_n``; beyond it a pad reads as at ``max_force_n`` (long saturated).
    All pads are looked up in one ``np.interp`` call over their concatenated tables, so a batch
    of samples costs a handful of numpy calls whatever its size. Agrees with the exact model to
    well under a count (linear interpolation between 8192 points).
    """

    def __init__(self, model: FsrPadModel, max_force_n: float = 200.0, n: int = 8192) -> None:
        self.model = model
        self.n = n
        npad = len(model.pads)
        self.du = float(np.sqrt(max_force_n)) / (n - 1)
        u = np.arange(n) * self.du
        table = model.ideal_counts(np.repeat((u * u)[:, None], npad, axis=1))  # (n, pads)
        self._fp = np.ascontiguousarray(table.T).reshape(-1)  # pad p at [p*n, (p+1)*n)
        self._xp = np.arange(npad * n, dtype=np.float64)
        self._offset = np.arange(npad, dtype=np.float64) * n
        self._inv_du2 = 1.0 / (self.du * self.du)

    def u_scale(self, gain: FloatArray | float = 1.0) -> FloatArray:
        """Per-pad factor ``s`` such that ``sqrt(force * s)`` is the table coordinate.

        ``gain`` multiplies the force before the law (e.g. an effective-force ratio from
        :class:`FsrPadStream`); precompute it when it changes, pass it to :meth:`ideal_counts`.
        """
        return np.asarray(gain, dtype=np.float64) * self._inv_du2 + np.zeros(len(self._offset))

    def ideal_counts(self, force_n: FloatArray, u_scale: FloatArray | None = None) -> FloatArray:
        """Noise-free, unquantised counts for ``force_n`` (..., n_pads) >= 0 (a new array)."""
        u = np.sqrt(force_n * (self._inv_du2 if u_scale is None else u_scale))
        np.minimum(u, self.n - 1, out=u)
        u += self._offset
        return np.interp(u, self._xp, self._fp)


def quantise_counts(ideal_plus_noise: FloatArray) -> IntArray:
    """``floor`` to ADC counts, clipped to 0..1023, in place on a float array (fast path).

    Same result as ``clip(floor(x), 0, ADC_MAX)``: for x >= 0 truncation is the floor, and
    clipping first to [0, ADC_MAX] commutes with it.
    """
    x = ideal_plus_noise
    np.maximum(x, 0.0, out=x)
    np.minimum(x, ADC_MAX, out=x)
    return x.astype(np.int32)


def _quantise(ideal: FloatArray, rng: np.random.Generator) -> IntArray:
    noisy = ideal + rng.normal(0.0, _ADC_NOISE_LSB, size=ideal.shape)
    return np.clip(np.floor(noisy), 0, ADC_MAX).astype(np.int32)


class FsrPadStream:
    """Sequential FSR readings with hysteresis and creep (state per pad).

    - Hysteresis: the pad remembers its recent peak force ``P`` (decaying towards the present
      force with ``HYSTERESIS_TAU_S``); on unloading it reads as if loaded with
      ``F * (1 + 0.10 * (1 - F / P))``, i.e. up to +10 % on the way down, 0 at the peak.
    - Creep: under load the reading rises towards +4 % with ``CREEP_TAU_S``, and relaxes back when
      unloaded (guide: < 5 % per log10 time).

    Both act on the *effective force* before the resistance law, so they also saturate.
    """

    def __init__(self, model: FsrPadModel) -> None:
        self.model = model
        n = len(model.pads)
        self._peak = np.zeros(n)
        self._creep = np.zeros(n)
        self._loaded_at: list[float] = model.actuation_n.tolist()
        self._gains: dict[float, tuple[float, float]] = {}

    def reset(self) -> None:
        self._peak[:] = 0.0
        self._creep[:] = 0.0

    def effective_force_n(self, force_n: npt.ArrayLike, dt_s: float) -> FloatArray:
        """Advance the state through samples ``force_n`` (n_samples, n_pads) spaced ``dt_s``."""
        f = np.atleast_2d(np.asarray(force_n, dtype=np.float64))
        out = np.empty_like(f)
        k_h = 1.0 - np.exp(-dt_s / HYSTERESIS_TAU_S)
        k_c = 1.0 - np.exp(-dt_s / CREEP_TAU_S)
        loaded_at = self.model.actuation_n
        for i in range(f.shape[0]):
            fi = f[i]
            self._peak = np.maximum(fi, self._peak + (fi - self._peak) * k_h)
            target = np.where(fi > loaded_at, CREEP_FRAC, 0.0)
            self._creep += (target - self._creep) * k_c
            rel = np.where(self._peak > 1e-9, 1.0 - fi / np.maximum(self._peak, 1e-9), 0.0)
            out[i] = fi * (1.0 + HYSTERESIS_FRAC * rel) * (1.0 + self._creep)
        return out

    def effective_force_one(self, force_n: Sequence[float], dt_s: float) -> list[float]:
        """:meth:`effective_force_n` of one sample (one force a pad) in Python floats: the same
        operations in the same order, so the same floats (tests/sim/test_fsr_stream.py). The
        rig advances the state this way at ~10 Hz, where numpy's ~20 calls a sample cost ~0.3
        ms inside the trial (the caches cold after the physics) for five pads' arithmetic."""
        gains = self._gains.get(dt_s)
        if gains is None:  # numpy's exp, as effective_force_n takes it
            gains = (
                float(1.0 - np.exp(-dt_s / HYSTERESIS_TAU_S)),
                float(1.0 - np.exp(-dt_s / CREEP_TAU_S)),
            )
            self._gains[dt_s] = gains
        k_h, k_c = gains
        peak, creep = self._peak.tolist(), self._creep.tolist()
        out: list[float] = []
        for i, (fi, loaded_at) in enumerate(zip(force_n, self._loaded_at, strict=True)):
            p = peak[i]
            x = p + (fi - p) * k_h
            # np.maximum(fi, x): NaN if either is (fi != fi: fi is NaN)
            p = fi if fi >= x or fi != fi else x
            peak[i] = p
            c = creep[i]
            c += ((CREEP_FRAC if fi > loaded_at else 0.0) - c) * k_c
            creep[i] = c
            rel = 1.0 - fi / p if p > 1e-9 else 0.0  # max(p, 1e-9) is p there
            out.append(fi * (1.0 + HYSTERESIS_FRAC * rel) * (1.0 + c))
        self._peak[...] = peak
        self._creep[...] = creep
        return out

    def counts(self, force_n: npt.ArrayLike, dt_s: float, rng: np.random.Generator) -> IntArray:
        """Counts (n_samples, n_pads) for consecutive samples ``force_n`` spaced ``dt_s``."""
        return self.model.counts(self.effective_force_n(force_n, dt_s), rng)


__all__ = [
    "ADC_MAX",
    "ADC_NOISE_LSB",
    "ADC_STEPS",
    "DIVIDER_R_OHM",
    "VCC_V",
    "FsrCountsTable",
    "FsrPadModel",
    "FsrPadStream",
    "quantise_counts",
]

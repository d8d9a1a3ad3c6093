"""Fit FSR counts -> newtons (pure: arrays in, fits out; no rig, no files).

Three models (docs/sensors.md, "FSR pads", explains why the first is poor at both ends):

``linear_counts``
    ``F = a + b * c``: the paper's straight line in ADC counts.
``linear_conductance``
    ``F = a + b * G``, with the pad conductance ``G`` (microsiemens) recovered from the counts
    through the divider: ``R_fsr = R_m * (N - c) / c`` so ``G = c / (R_m * (N - c))`` for an
    N-step ADC and measuring resistor ``R_m``. The Interlink guide: conductance is roughly
    linear in force.
``power_law``
    ``F = k * G ** p``: the pad's power-law resistance inverted, fitted in newtons.

Each model is scored by k-fold *held-out* RMSE over contiguous blocks of the series (neighbouring
samples of a ramp are nearly copies of each other, so a random or every-n-th split would grade a
model on points it has in effect seen). The model with the lowest held-out RMSE is chosen
(``auto``) unless one is forced (:func:`force_model`, ``calibrate-fsr --model``). R2, RMSE and max
error are also reported on the full fitting set. :func:`model_formula` and :func:`model_units`
state each law as text for the calibration file, so it can be read without this module.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from graspctl.errors import CalibrationError

FloatArray = npt.NDArray[np.float64]

ModelKind = Literal["linear_counts", "linear_conductance", "power_law"]
MODELS: tuple[ModelKind, ...] = ("linear_counts", "linear_conductance", "power_law")
N_COEFFICIENTS: dict[str, int] = {"linear_counts": 2, "linear_conductance": 2, "power_law": 2}

DEFAULT_DIVIDER_R_OHM = 10_000.0
DEFAULT_ADC_STEPS = 1024

ModelChoice = Literal["auto", "linear_counts", "linear_conductance", "power_law"]
MODEL_CHOICES: tuple[ModelChoice, ...] = ("auto", *MODELS)
"""``auto``: the lowest held-out RMSE; a model name forces that law (see :func:`force_model`)."""

COEFFICIENT_NAMES: dict[str, tuple[str, ...]] = {
    "linear_counts": ("a", "b"),
    "linear_conductance": ("a", "b"),
    "power_law": ("k", "p"),
}


def conductance_formula(divider_r_ohm: float, adc_steps: int) -> str:
    return f"G = 1e6*c/(R*({adc_steps}-c)) uS, R = {divider_r_ohm:g} ohm"


def model_formula(
    kind: ModelKind,
    divider_r_ohm: float = DEFAULT_DIVIDER_R_OHM,
    adc_steps: int = DEFAULT_ADC_STEPS,
) -> str:
    """The law in words a reader of ``fsr.yaml`` can evaluate by hand, as :meth:`FsrModel.predict`
    computes it (``c``: counts, ``G``: pad conductance; a negative result reads as 0 N)."""
    if kind == "linear_counts":
        return "F = a + b * c"
    law = "F = a + b * G" if kind == "linear_conductance" else "F = k * G**p"
    return f"{law}, {conductance_formula(divider_r_ohm, adc_steps)}"


def model_units(kind: ModelKind) -> dict[str, str]:
    """Units of the law's quantities and of each coefficient (``coefficients`` order)."""
    units = {"force": "N", "counts": "ADC counts"}
    if kind == "linear_counts":
        return {**units, "a": "N", "b": "N/count"}
    units["conductance"] = "uS"
    if kind == "linear_conductance":
        return {**units, "a": "N", "b": "N/uS"}
    return {**units, "k": "N/uS**p", "p": "dimensionless"}


def conductance_us(
    counts: npt.ArrayLike,
    divider_r_ohm: float = DEFAULT_DIVIDER_R_OHM,
    adc_steps: int = DEFAULT_ADC_STEPS,
) -> FloatArray:
    """Pad conductance (microsiemens) from divider counts; the top code is clipped one below."""
    c = np.clip(np.asarray(counts, dtype=np.float64), 0.0, adc_steps - 1.5)
    return np.asarray(1e6 * c / (divider_r_ohm * (adc_steps - c)))


@dataclass(frozen=True)
class FsrModel:
    """One fitted counts -> newtons law, with the divider it assumes."""

    kind: ModelKind
    coefficients: tuple[float, ...]
    divider_r_ohm: float = DEFAULT_DIVIDER_R_OHM
    adc_steps: int = DEFAULT_ADC_STEPS

    def predict(self, counts: npt.ArrayLike) -> FloatArray:
        """Force (N) for ``counts``; never negative (an open pad is zero force)."""
        c = np.asarray(counts, dtype=np.float64)
        if self.kind == "linear_counts":
            a, b = self.coefficients
            f = a + b * c
        else:
            g = conductance_us(c, self.divider_r_ohm, self.adc_steps)
            if self.kind == "linear_conductance":
                a, b = self.coefficients
                f = a + b * g
            else:
                k, p = self.coefficients
                f = k * np.power(g, p)
        return np.asarray(np.maximum(f, 0.0))

    def force_n(self, count: float) -> float:
        """Scalar :meth:`predict` in plain floats: the trial converts every FSR frame (500 Hz x 5
        pads), where numpy's per-call overhead on one value cost ~11 us against ~1 us here."""
        if self.kind == "linear_counts":
            a, b = self.coefficients
            return max(a + b * count, 0.0)
        c = min(max(float(count), 0.0), self.adc_steps - 1.5)
        g = 1e6 * c / (self.divider_r_ohm * (self.adc_steps - c))
        if self.kind == "linear_conductance":
            a, b = self.coefficients
            return max(a + b * g, 0.0)
        k, p = self.coefficients
        return max(float(k * g**p), 0.0)


@dataclass(frozen=True)
class FitQuality:
    r2: float
    rmse_n: float
    max_error_n: float
    heldout_rmse_n: float


@dataclass(frozen=True)
class ModelFit:
    model: FsrModel
    quality: FitQuality


@dataclass(frozen=True)
class SeriesCriteria:
    """What a calibration series must satisfy before it is fitted."""

    min_samples: int = 200
    min_span_n: float = 5.0
    """The reference force must cover at least this much (its 1st to 99th percentile)."""
    min_counts_span: int = 150
    min_spearman: float = 0.95
    """Rank correlation of counts with force: below it the pad is not responding monotonically
    (wrong pad pressed, loose wire, press off the pad)."""
    fit_min_force_n: float = 0.2
    """Samples below this are left out of the fit: the pad is open (Interlink: ~0.2 N, the
    bottom of the useful range) and reads ~0 whatever the force."""
    saturation_counts_per_n: float = 1.0
    """Where the pad gives fewer counts per newton than this, it is called saturated."""


@dataclass(frozen=True)
class PadFit:
    pad: str
    fits: dict[str, ModelFit]
    chosen: ModelKind
    valid_force_n: tuple[float, float]
    valid_counts: tuple[int, int]
    n_samples: int
    """Samples used for the fit (inside the fitting range)."""
    warnings: tuple[str, ...] = field(default=())

    @property
    def best(self) -> ModelFit:
        return self.fits[self.chosen]


def check_series(
    pad: str, counts: npt.ArrayLike, force_n: npt.ArrayLike, criteria: SeriesCriteria
) -> None:
    """Raise CalibrationError (one line naming the pad) if the series cannot be fitted."""
    c = np.asarray(counts, dtype=np.float64)
    f = np.asarray(force_n, dtype=np.float64)
    if c.shape != f.shape or c.ndim != 1:
        raise CalibrationError(f"pad {pad}: counts and forces must be 1-D arrays of one length")
    n = c.shape[0]
    if n < criteria.min_samples:
        raise CalibrationError(
            f"pad {pad}: series too short: {n} paired samples, need {criteria.min_samples}"
        )
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(f))):
        raise CalibrationError(f"pad {pad}: series holds non-finite values")
    lo, hi = np.percentile(f, [1, 99])
    if hi - lo < criteria.min_span_n:
        raise CalibrationError(
            f"pad {pad}: series too narrow: force spans {lo:.2f}-{hi:.2f} N, need "
            f"{criteria.min_span_n:g} N; press further"
        )
    in_fit = f >= criteria.fit_min_force_n
    if int(in_fit.sum()) < criteria.min_samples // 2:
        raise CalibrationError(
            f"pad {pad}: only {int(in_fit.sum())} samples above {criteria.fit_min_force_n:g} N"
        )
    c_span = float(np.ptp(c[in_fit]))
    if c_span < criteria.min_counts_span:
        raise CalibrationError(
            f"pad {pad}: counts span only {c_span:.0f} over the press (need "
            f"{criteria.min_counts_span}); is the pad wired to its input?"
        )
    from scipy import stats  # only when fitting: scipy.stats and .optimize take ~1 s to
    # import, and every grasp imports this module (session -> calibration.procedure)

    rho = float(stats.spearmanr(c, f).statistic)
    if not np.isfinite(rho) or rho < criteria.min_spearman:
        raise CalibrationError(
            f"pad {pad}: counts do not follow the force (rank correlation {rho:.2f} < "
            f"{criteria.min_spearman:g}); check the press sits on pad {pad}"
        )


def _fit_model(
    kind: ModelKind, c: FloatArray, f: FloatArray, divider_r_ohm: float, adc_steps: int
) -> FsrModel:
    if kind == "linear_counts":
        b, a = np.polyfit(c, f, 1)
        coef: tuple[float, ...] = (float(a), float(b))
    elif kind == "linear_conductance":
        g = conductance_us(c, divider_r_ohm, adc_steps)
        b, a = np.polyfit(g, f, 1)
        coef = (float(a), float(b))
    else:
        g = conductance_us(c, divider_r_ohm, adc_steps)
        ok = (g > 0) & (f > 0)
        if ok.sum() < 2:
            raise CalibrationError("power law needs positive conductances and forces")
        # Start from the log-log line, then refine in newtons so the error measured is the error
        # minimised (the log fit alone weights small forces far more).
        p0, logk0 = np.polyfit(np.log(g[ok]), np.log(f[ok]), 1)
        lg = np.log(np.maximum(g, 1e-12))

        def resid(x: FloatArray) -> FloatArray:
            return np.asarray(np.exp(x[0] + x[1] * lg) - f)

        from scipy import optimize  # only when fitting (see check_series)

        sol = optimize.least_squares(resid, x0=np.array([logk0, p0]), method="lm")
        coef = (float(np.exp(sol.x[0])), float(sol.x[1]))
    return FsrModel(kind=kind, coefficients=coef, divider_r_ohm=divider_r_ohm, adc_steps=adc_steps)


def _quality(pred: FloatArray, f: FloatArray, heldout_rmse: float) -> FitQuality:
    err = pred - f
    ss_res = float(np.sum(err**2))
    ss_tot = float(np.sum((f - f.mean()) ** 2))
    return FitQuality(
        r2=1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
        rmse_n=float(np.sqrt(np.mean(err**2))),
        max_error_n=float(np.max(np.abs(err))),
        heldout_rmse_n=heldout_rmse,
    )


def _heldout_rmse(
    kind: ModelKind, c: FloatArray, f: FloatArray, folds: int, divider_r_ohm: float, adc_steps: int
) -> float:
    n = c.shape[0]
    edges = np.linspace(0, n, folds + 1).astype(int)
    sq = 0.0
    for i in range(folds):
        test = np.zeros(n, dtype=bool)
        test[edges[i] : edges[i + 1]] = True
        m = _fit_model(kind, c[~test], f[~test], divider_r_ohm, adc_steps)
        sq += float(np.sum((m.predict(c[test]) - f[test]) ** 2))
    return float(np.sqrt(sq / n))


def saturation_force_n(
    counts: FloatArray, force_n: FloatArray, counts_per_n: float, n_bins: int = 24
) -> float | None:
    """Lowest force above which the pad gives fewer than ``counts_per_n`` counts per newton.

    Medians of counts in force bins make this robust to noise and hysteresis. None: no
    saturation within the series.
    """
    lo, hi = float(force_n.min()), float(force_n.max())
    if hi - lo <= 0:
        return None
    edges = np.linspace(lo, hi, n_bins + 1)
    idx = np.clip(np.digitize(force_n, edges) - 1, 0, n_bins - 1)
    centres, med = [], []
    for b in range(n_bins):
        sel = idx == b
        if sel.sum() >= 3:
            centres.append(float(np.median(force_n[sel])))
            med.append(float(np.median(counts[sel])))
    if len(centres) < 3:
        return None
    fc, cm = np.asarray(centres), np.asarray(med)
    slope = np.diff(cm) / np.diff(fc)
    low = slope < counts_per_n
    # Saturated from the first bin after which the slope stays low.
    for i in range(low.shape[0]):
        if low[i:].all():
            return float(fc[i])
    return None


def fit_pad(
    pad: str,
    counts: npt.ArrayLike,
    force_n: npt.ArrayLike,
    *,
    criteria: SeriesCriteria | None = None,
    models: Sequence[ModelKind] = MODELS,
    folds: int = 5,
    divider_r_ohm: float = DEFAULT_DIVIDER_R_OHM,
    adc_steps: int = DEFAULT_ADC_STEPS,
) -> PadFit:
    """Check one pad's paired series, fit every model, choose by held-out RMSE."""
    crit = criteria or SeriesCriteria()
    c_all = np.asarray(counts, dtype=np.float64)
    f_all = np.asarray(force_n, dtype=np.float64)
    check_series(pad, c_all, f_all, crit)
    warnings: list[str] = []

    top = adc_steps - 1
    clipped = c_all >= top
    if clipped.any():
        warnings.append(
            f"pad {pad}: {int(clipped.sum())} samples at the ADC top code {top}; left out of the fit"
        )
    sel = (f_all >= crit.fit_min_force_n) & ~clipped
    c, f = c_all[sel], f_all[sel]

    sat = saturation_force_n(c, f, crit.saturation_counts_per_n)
    if sat is not None:
        warnings.append(
            f"pad {pad} saturates above ~{sat:.1f} N (< {crit.saturation_counts_per_n:g} count/N): "
            "readings there are coarse"
        )

    fits: dict[str, ModelFit] = {}
    for kind in models:
        try:
            m = _fit_model(kind, c, f, divider_r_ohm, adc_steps)
            held = _heldout_rmse(kind, c, f, folds, divider_r_ohm, adc_steps)
        except (CalibrationError, np.linalg.LinAlgError, ValueError) as e:
            warnings.append(f"pad {pad}: model {kind} could not be fitted ({e})")
            continue
        slope = m.coefficients[1]
        if slope <= 0:
            warnings.append(f"pad {pad}: model {kind} fitted a falling law; not used")
            continue
        fits[kind] = ModelFit(model=m, quality=_quality(m.predict(c), f, held))
    if not fits:
        raise CalibrationError(f"pad {pad}: no model could be fitted")
    chosen = min(fits, key=lambda k: fits[k].quality.heldout_rmse_n)
    return PadFit(
        pad=pad,
        fits=fits,
        chosen=chosen,  # type: ignore[arg-type]
        valid_force_n=(float(f.min()), float(f.max())),
        valid_counts=(int(c.min()), int(c.max())),
        n_samples=int(c.shape[0]),
        warnings=tuple(warnings),
    )


def force_model(fit: PadFit, kind: ModelChoice) -> PadFit:
    """``fit`` with ``kind`` as its chosen law (``auto``: unchanged).

    Every model is still fitted and scored, so the report shows what forcing one costs; a forced
    law that could not be fitted is an error, never a silent fallback to another.
    """
    if kind == "auto" or kind == fit.chosen:
        return fit
    if kind not in fit.fits:
        raise CalibrationError(
            f"pad {fit.pad}: --model {kind} could not be fitted (see the warnings); fitted: "
            f"{', '.join(fit.fits) or 'none'}"
        )
    auto = fit.best.quality.heldout_rmse_n
    forced = fit.fits[kind].quality.heldout_rmse_n
    note = (
        f"pad {fit.pad}: model {kind} forced (--model); held-out RMSE {forced:.3f} N against "
        f"{auto:.3f} N for {fit.chosen}, the automatic choice"
    )
    return dataclasses.replace(fit, chosen=kind, warnings=(*fit.warnings, note))


__all__ = [
    "COEFFICIENT_NAMES",
    "MODEL_CHOICES",
    "MODELS",
    "FitQuality",
    "FsrModel",
    "ModelChoice",
    "ModelFit",
    "ModelKind",
    "PadFit",
    "SeriesCriteria",
    "check_series",
    "conductance_us",
    "fit_pad",
    "force_model",
    "model_formula",
    "model_units",
    "saturation_force_n",
]

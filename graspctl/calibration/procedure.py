"""Calibration procedures: they talk to rig interfaces, never to a transport or a file.

``calibrate_fsr``
    Pad by pad: the guide is told which pad to press (an operator is prompted; the simulated
    press starts its motor), the reference is zeroed while the pad is unloaded, the force goes
    up and back down, and the FSR counts are paired with the reference force *interpolated at the
    FSR stamps* (the pads run at 500-1000 Hz, the HX711 at 80 Hz). Each series is checked and
    fitted (:mod:`graspctl.calibration.fit`). Live state goes to ``on_progress``.
``tare``
    Collects ``params.samples`` BioTac frames per finger, refuses an absent sensor or a finger in
    contact, and compares with the previous tare. The maths is
    :func:`graspctl.control.tare.compute_baseline` / ``check_baseline`` (one implementation,
    shared with the grasp trial's own tare).

Both stop on a RigError from the rig; what was collected up to then is left in the ``partial``
argument the caller passes, so it can be saved.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from graspctl.calibration.fit import (
    DEFAULT_ADC_STEPS,
    DEFAULT_DIVIDER_R_OHM,
    PadFit,
    SeriesCriteria,
    fit_pad,
)
from graspctl.control.tare import HandBaseline, TareBaseline, check_baseline, compute_baseline
from graspctl.errors import CalibrationError, RigError, SensorAbsentError
from graspctl.frames import BioTacFrame, ForceSample, FsrFrame
from graspctl.profiles import TareParams
from graspctl.rig.base import FsrPads, ReferenceForce, RigClock, TactileSensors

FloatArray = npt.NDArray[np.float64]


# ------------------------------------------------------------------------------- FSR ---


class PadGuide(Protocol):
    """Whoever applies the force: an operator (prompted by the CLI) or a motorised press."""

    def begin(self, pad: str, instruction: str) -> None:
        """Pad ``pad`` is next; return when pressing may start (an operator confirms)."""
        ...

    def rejected(self, pad: str, reason: str) -> bool:
        """The series of ``pad`` was rejected for ``reason``; True to try that pad again."""
        ...


class _NoGuide:
    def begin(self, pad: str, instruction: str) -> None:
        return None

    def rejected(self, pad: str, reason: str) -> bool:
        return False


@dataclass(frozen=True)
class PressPlan:
    """How one pad's press is recognised and bounded."""

    max_force_n: float = 20.0
    zero_s: float = 0.3
    """The reference is zeroed over this long, pad unloaded, before the press."""
    release_n: float = 0.15
    release_hold_s: float = 0.3
    min_peak_fraction: float = 0.5
    """A press is complete once the force has passed this fraction of ``max_force_n`` and then
    stayed below ``release_n`` for ``release_hold_s``."""
    pad_timeout_s: float = 40.0
    poll_s: float = 0.02
    no_data_timeout_s: float = 2.0
    """No FSR frame or no reference sample for this long is a rig fault."""
    reference_lag_s: float | None = None
    """Delay of the reference behind its stamps. None: half its median sample interval, as an
    integrating converter (HX711) stamps the end of a reading that averages its whole period."""
    max_reference_gap_s: float = 0.1
    """FSR samples between reference samples further apart than this are not paired."""
    attempts: int = 2


@dataclass(frozen=True)
class PadProgress:
    pad: str
    phase: Literal["zeroing", "pressing", "fitting", "rejected", "done"]
    elapsed_s: float
    force_n: float
    counts: int
    peak_n: float
    n_fsr: int
    n_reference: int
    message: str = ""


ProgressFn = Callable[[PadProgress], None]


@dataclass(frozen=True, eq=False)
class PadSeries:
    """One pad's paired samples (FSR stamps, counts, reference force at those stamps), plus the
    raw reference readings they came from."""

    pad: str
    stamps_ns: npt.NDArray[np.int64]
    counts: npt.NDArray[np.int32]
    force_n: FloatArray
    reference_stamps_ns: npt.NDArray[np.int64]
    reference_force_n: FloatArray

    def __len__(self) -> int:
        return int(self.stamps_ns.shape[0])


@dataclass(frozen=True)
class FsrCalibrationRun:
    fits: dict[str, PadFit]
    series: dict[str, PadSeries]
    plan: PressPlan
    divider_r_ohm: float = DEFAULT_DIVIDER_R_OHM
    adc_steps: int = DEFAULT_ADC_STEPS
    warnings: tuple[str, ...] = field(default=())


def instruction_for(pad: str, max_force_n: float) -> str:
    return (
        f"Press pad {pad.upper()} with the load cell: hands off until zeroed, then slowly up to "
        f"{max_force_n:g} N, then release fully"
    )


def pair_series(
    pad: str,
    fsr: Sequence[FsrFrame],
    reference: Sequence[ForceSample],
    *,
    zero_n: float = 0.0,
    lag_s: float | None = None,
    max_gap_s: float = 0.1,
) -> PadSeries:
    """Pair pad counts with the reference force linearly interpolated at the FSR stamps.

    FSR samples outside the reference's time span, or between two reference samples more than
    ``max_gap_s`` apart (a dropped stretch), are left out rather than extrapolated.
    """
    ts = np.array([f.stamp_ns for f in fsr], dtype=np.int64)
    cs = np.array([f.counts[pad] for f in fsr], dtype=np.int32)
    rt = np.array([r.stamp_ns for r in reference], dtype=np.int64)
    rf = np.array([r.force_n for r in reference], dtype=np.float64) - zero_n
    empty = PadSeries(pad, ts[:0], cs[:0], np.zeros(0), rt, rf)
    if ts.shape[0] == 0 or rt.shape[0] < 2:
        return empty
    if lag_s is None:
        lag_s = 0.5 * float(np.median(np.diff(rt))) / 1e9
    rt_c = rt - round(lag_s * 1e9)
    inside = (ts >= rt_c[0]) & (ts <= rt_c[-1])
    j = np.clip(np.searchsorted(rt_c, ts), 1, rt_c.shape[0] - 1)
    gap_ok = (rt_c[j] - rt_c[j - 1]) <= max_gap_s * 1e9
    keep = inside & gap_ok
    f_at = np.interp(ts[keep].astype(np.float64), rt_c.astype(np.float64), rf)
    return PadSeries(pad, ts[keep], cs[keep], f_at, rt, rf)


def _collect_pad(
    pad: str,
    pads: FsrPads,
    reference: ReferenceForce,
    clock: RigClock,
    guide: PadGuide,
    plan: PressPlan,
    on_progress: ProgressFn | None,
    partial: dict[str, PadSeries] | None,
) -> PadSeries:
    # Drop whatever arrived before this pad was announced.
    pads.read_fsr()
    reference.read_force()
    guide.begin(pad, instruction_for(pad, plan.max_force_n))
    t0 = clock.now_ns()
    poll_ns = round(plan.poll_s * 1e9)
    fsr: list[FsrFrame] = []
    ref: list[ForceSample] = []
    zero_n: float | None = None
    peak = 0.0
    released_since: int | None = None
    last_fsr_ns = last_ref_ns = t0
    t = t0

    def progress(phase: Literal["zeroing", "pressing"], force: float, message: str = "") -> None:
        if on_progress is not None:
            counts = fsr[-1].counts[pad] if fsr else 0
            on_progress(
                PadProgress(
                    pad, phase, (t - t0) / 1e9, force, counts, peak, len(fsr), len(ref), message
                )
            )

    try:
        while True:
            t += poll_ns
            clock.wait_until(t)
            t = max(t, clock.now_ns())
            new_fsr = pads.read_fsr()
            new_ref = reference.read_force()
            fsr.extend(new_fsr)
            ref.extend(new_ref)
            if new_fsr:
                last_fsr_ns = t
            if new_ref:
                last_ref_ns = t
            for what, last in (
                ("FSR frames", last_fsr_ns),
                ("reference force samples", last_ref_ns),
            ):
                if (t - last) / 1e9 > plan.no_data_timeout_s:
                    raise RigError(
                        f"no {what} for {plan.no_data_timeout_s:g} s while calibrating pad {pad}"
                    )
            elapsed = (t - t0) / 1e9
            if zero_n is None:
                if elapsed >= plan.zero_s and ref:
                    zero_n = float(np.median([r.force_n for r in ref]))
                    fsr.clear()  # pair only what follows the zero
                    ref.clear()
                progress("zeroing", 0.0, "zeroing the reference: keep the pad unloaded")
                continue
            force = (ref[-1].force_n - zero_n) if ref else 0.0
            peak = max(peak, force)
            if peak >= plan.min_peak_fraction * plan.max_force_n and force < plan.release_n:
                released_since = released_since or t
                if (t - released_since) / 1e9 >= plan.release_hold_s:
                    break
            else:
                released_since = None
            msg = "over the maximum force: release" if force > 1.1 * plan.max_force_n else ""
            progress("pressing", force, msg)
            if elapsed > plan.pad_timeout_s:
                break
    except RigError:
        if partial is not None:
            partial[pad] = pair_series(pad, fsr, ref, zero_n=zero_n or 0.0)
        raise
    return pair_series(
        pad,
        fsr,
        ref,
        zero_n=zero_n or 0.0,
        lag_s=plan.reference_lag_s,
        max_gap_s=plan.max_reference_gap_s,
    )


def calibrate_fsr(
    pads: FsrPads,
    reference: ReferenceForce,
    clock: RigClock,
    *,
    pad_names: Sequence[str] | None = None,
    guide: PadGuide | None = None,
    plan: PressPlan | None = None,
    criteria: SeriesCriteria | None = None,
    on_progress: ProgressFn | None = None,
    divider_r_ohm: float = DEFAULT_DIVIDER_R_OHM,
    adc_steps: int = DEFAULT_ADC_STEPS,
    partial: dict[str, PadSeries] | None = None,
) -> FsrCalibrationRun:
    """Calibrate each pad in ``pad_names`` (default: all of ``pads.pads``) against ``reference``.

    Raises CalibrationError for a pad whose series is rejected with no retry left, RigError if the
    rig fails. Every series collected (also the rejected and the interrupted one) is put in
    ``partial`` if given.
    """
    plan = plan or PressPlan()
    crit = criteria or SeriesCriteria()
    guide = guide or _NoGuide()
    names = tuple(pad_names or pads.pads)
    for p in names:
        if p not in pads.pads:
            raise CalibrationError(f"unknown pad {p!r}; this rig has: {', '.join(pads.pads)}")
    fits: dict[str, PadFit] = {}
    series: dict[str, PadSeries] = {}
    for pad in names:
        for attempt in range(1, plan.attempts + 1):
            s = _collect_pad(pad, pads, reference, clock, guide, plan, on_progress, partial)
            if partial is not None:
                partial[pad] = s
            try:
                fit = fit_pad(
                    pad,
                    s.counts,
                    s.force_n,
                    criteria=crit,
                    divider_r_ohm=divider_r_ohm,
                    adc_steps=adc_steps,
                )
            except CalibrationError as e:
                if on_progress is not None:
                    on_progress(PadProgress(pad, "rejected", 0.0, 0.0, 0, 0.0, len(s), 0, str(e)))
                if attempt < plan.attempts and guide.rejected(pad, str(e)):
                    continue
                raise
            fits[pad] = fit
            series[pad] = s
            if on_progress is not None:
                q = fit.best.quality
                on_progress(
                    PadProgress(
                        pad,
                        "done",
                        0.0,
                        0.0,
                        0,
                        float(s.force_n.max()),
                        len(s),
                        0,
                        f"{fit.chosen}: RMSE {q.rmse_n:.3f} N",
                    )
                )
            break
    warnings = tuple(w for f in fits.values() for w in f.warnings)
    return FsrCalibrationRun(fits, series, plan, divider_r_ohm, adc_steps, warnings)


# ------------------------------------------------------------------------------ tare ---


@dataclass(frozen=True)
class TareResult:
    baseline: HandBaseline
    warnings: tuple[str, ...] = ()
    """Drift against the previous tare, one line per finger that moved."""


def drift_warnings(
    new: Mapping[str, TareBaseline],
    previous: Mapping[str, TareBaseline],
    *,
    pdc_warn_counts: float = 20.0,
    electrode_warn_counts: float = 50.0,
) -> tuple[str, ...]:
    """One line per finger whose baseline moved more than the limits since ``previous``.

    The limits are of the size of real drift: PDC moves ~10 counts with skin temperature, an
    electrode by tens to hundreds of counts under contact (docs/sensors.md, "BioTac SP").
    """
    out: list[str] = []
    for f, b in new.items():
        old = previous.get(f)
        if old is None:
            continue
        d_pdc = b.pdc_mean - old.pdc_mean
        d_el = np.asarray(b.electrodes_mean) - np.asarray(old.electrodes_mean)
        worst = int(np.argmax(np.abs(d_el)))
        if abs(d_pdc) > pdc_warn_counts or abs(d_el[worst]) > electrode_warn_counts:
            out.append(
                f"BioTac {f}: drifted since the previous tare: PDC {d_pdc:+.0f} counts, "
                f"electrode {worst + 1} {d_el[worst]:+.0f} counts"
            )
    return tuple(out)


def tare(
    tactile: TactileSensors,
    clock: RigClock,
    params: TareParams,
    *,
    previous: Mapping[str, TareBaseline] | None = None,
    timeout_s: float = 5.0,
    poll_s: float = 0.01,
) -> TareResult:
    """Baseline of every finger from ``params.samples`` frames each.

    SensorAbsentError for an absent BioTac; CalibrationError (naming each finger) for a finger in
    contact, moving, or off its idle PDC; RigError if the frames do not arrive in ``timeout_s``.
    """
    fingers = tuple(tactile.fingers)
    got: dict[str, list[BioTacFrame]] = {f: [] for f in fingers}
    tactile.read_biotac()  # start fresh: stale frames may predate "hands off"
    t0 = t = clock.now_ns()
    poll_ns = round(poll_s * 1e9)
    while any(len(v) < params.samples for v in got.values()):
        if (t - t0) / 1e9 > timeout_s:
            short = [
                f"{f} {len(v)}/{params.samples}" for f, v in got.items() if len(v) < params.samples
            ]
            raise RigError(f"tare: too few BioTac frames in {timeout_s:g} s ({', '.join(short)})")
        t += poll_ns
        clock.wait_until(t)
        for fr in tactile.read_biotac():
            if fr.absent:
                raise SensorAbsentError(
                    f"BioTac {fr.finger} is absent (pdc = {fr.pdc}): check its cable; tare refused"
                )
            if fr.finger in got and len(got[fr.finger]) < params.samples:
                got[fr.finger].append(fr)
    baselines = {f: compute_baseline(v) for f, v in got.items()}
    problems = [p for b in baselines.values() if (p := check_baseline(b, params))]
    if problems:
        raise CalibrationError("tare refused: " + "; ".join(problems))
    warnings = drift_warnings(baselines, previous) if previous else ()
    return TareResult(HandBaseline(baselines), warnings)


__all__ = [
    "FsrCalibrationRun",
    "PadGuide",
    "PadProgress",
    "PadSeries",
    "PressPlan",
    "TareResult",
    "calibrate_fsr",
    "drift_warnings",
    "instruction_for",
    "pair_series",
    "tare",
]

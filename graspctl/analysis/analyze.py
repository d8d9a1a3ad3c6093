"""One log in, one :class:`LogAnalysis` out: slopes, events, phases, replay, truth score, cue.

What ``graspctl analyze`` runs. Reading is one pass over the log's chunks for every channel
the analysis needs (:meth:`GraspctlLog.preload`); everything after is numpy on whole series.

The slip channel, window, threshold and minimum samples in force are the log's own profile's
(``control.slip``) unless an option overrides them; each analysis says which
(``channel_source``, ``threshold_source``). Every finger's channel is checked for a signal to
detect on (:mod:`graspctl.analysis.signal_check`), so an absent, empty or flat channel is a
warning and a flag, never a silent "0 slip events".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from graspctl.analysis.material import SlopeRate, slope_rate
from graspctl.analysis.params import SLIP_CHANNELS, LogParams, log_params
from graspctl.analysis.phases import PhaseSummary, summarise
from graspctl.analysis.replay import ReplayResult, replay_slip
from graspctl.analysis.scoring import Score, remit_spans, score
from graspctl.analysis.signal_check import SignalCheck, absent, check_signal, definition, units
from graspctl.analysis.slopes import FingerSlopes, channel_signal, finger_slopes
from graspctl.control.slip import SlipDirection
from graspctl.control.tare import HandBaseline, TareBaseline, compute_baseline
from graspctl.errors import RecordingError
from graspctl.frames import N_ELECTRODES, SHADOW_ABSENT_PDC
from graspctl.recording import schemas as S
from graspctl.recording.reader import (
    ArmSeries,
    BioTacSeries,
    FsrSeries,
    GraspctlLog,
    TruthSeries,
    open_log,
)

NS = 1_000_000_000


@dataclass(frozen=True)
class AnalyzeOptions:
    channels: tuple[str, ...] | None = None  # None: the log's profile's control.slip.channel
    window_s: float | None = None  # None: the log's profile
    threshold: float | None = None
    min_samples: int | None = None
    direction: SlipDirection | None = None  # None: the log's profile's control.slip.direction
    replay: bool = True
    score: bool = True
    slide_m: float = 0.002
    speed_floor_mps: float = 0.002
    tolerance_s: float = 0.2
    keep_signals: bool = False  # keep the per-finger signals and series (for plots)


@dataclass(frozen=True, eq=False)
class LogAnalysis:
    path: Path
    object_label: str | None
    truncated: bool
    warnings: tuple[str, ...]
    window_s: float
    threshold: float
    min_samples: int
    origin_ns: int
    span_ns: tuple[int, int]
    slopes: dict[tuple[str, str], FingerSlopes]
    phases: PhaseSummary
    replay: ReplayResult | None
    score: Score | None
    slope_rates: dict[str, SlopeRate]
    slope_rate_median: float
    signals: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    duration_s: float = 0.0
    channels: tuple[str, ...] = ("pdc",)
    channel_source: str = "profile"  # "profile" | "option" | "default" (log without a profile)
    threshold_source: str = "profile"
    direction: SlipDirection = "both"
    """Which slope changes count as slip (control.slip.direction of the profile, or the option)."""
    checks: tuple[SignalCheck, ...] = ()
    start_ns: int = 0
    bad_chunks: int = 0
    """Corrupt chunks the reader skipped (each also a warning)."""
    definitions: dict[str, str] = field(default_factory=dict)
    """Per channel: what its signal axis means (signal_check.definition)."""
    arm: ArmSeries | None = None  # kept with keep_signals, for plots
    fsr: FsrSeries | None = None
    truth: TruthSeries | None = None

    @property
    def signal_ok(self) -> bool:
        """Every finger's slip channel carries a signal (see signal_check)."""
        return bool(self.checks) and all(c.ok for c in self.checks)

    def signal_problems(self) -> list[SignalCheck]:
        return [c for c in self.checks if not c.ok]

    def check(self, finger: str, channel: str) -> SignalCheck | None:
        return next((c for c in self.checks if c.finger == finger and c.channel == channel), None)

    @property
    def verdict(self) -> str | None:
        return self.phases.verdict

    def slip_events(self) -> list[Any]:
        out: list[Any] = []
        for fs in self.slopes.values():
            out.extend(
                e for e in fs.events if self.span_ns[0] <= e.window_start_ns < self.span_ns[1]
            )
        return sorted(out, key=lambda e: (e.stamp_ns, e.finger))

    def to_dict(self, windows: bool = False) -> dict[str, Any]:
        sl: dict[str, Any] = {}
        for (f, ch), fs in self.slopes.items():
            w = fs.windows
            fin = np.isfinite(w.slope)
            d = {
                "windows": len(w),
                "fitted": int(fin.sum()),
                "too_few_samples": fs.n_too_few,
                "too_few_windows": [list(x) for x in fs.too_few_windows()[:50]],
                "max_abs_slope": float(np.max(np.abs(w.slope[fin]))) if fin.any() else None,
                "max_abs_delta": _nanmax_abs(fs.delta),
                "events": [
                    _event_dict(e)
                    for e in fs.events
                    if self.span_ns[0] <= e.window_start_ns < self.span_ns[1]
                ],
            }
            c = self.check(f, ch)
            d["signal"] = c.status if c else None
            if windows:
                d["start_ns"] = w.start_ns.tolist()
                d["n"] = w.n.tolist()
                d["slope"] = [None if not math.isfinite(v) else v for v in w.slope.tolist()]
            sl.setdefault(f, {})[ch] = d
        for c in self.checks:  # fingers/channels that could not be analysed at all
            if c.finger is not None and (c.finger, c.channel) not in self.slopes:
                sl.setdefault(c.finger, {})[c.channel] = {"signal": c.status, "events": []}
        return {
            "path": str(self.path),
            "object": self.object_label,
            "verdict": self.verdict,
            "truncated": self.truncated,
            "bad_chunks_skipped": self.bad_chunks,
            "warnings": list(self.warnings),
            "duration_s": self.duration_s,
            "channels": list(self.channels),
            "channel_source": self.channel_source,
            "units": {
                ch: dict(zip(("signal", "slope"), units(ch), strict=True))
                | {"definition": self.definitions.get(ch)}
                for ch in self.channels
            },  # fmt: skip
            "window_s": self.window_s,
            "threshold": self.threshold,
            "threshold_source": self.threshold_source,
            "direction": self.direction,
            "min_samples": self.min_samples,
            "signal_ok": self.signal_ok,
            "signal_problems": [c.to_dict() for c in self.signal_problems()],
            "origin_ns": self.origin_ns,
            "detection_span_ns": list(self.span_ns),
            "slopes": sl,
            "n_slip_events": len(self.slip_events()),
            "phases": self.phases.to_dict(),
            "replay": self.replay.to_dict() if self.replay else None,
            "score": self.score.to_dict() if self.score else None,
            "slope_rate": {
                "median_s_per_s2": _f(self.slope_rate_median),
                "fingers": {
                    f: {"median_s_per_s2": _f(r.median_rate), "pairs": r.n_pairs}
                    for f, r in self.slope_rates.items()
                },
            },
        }


def _f(v: float) -> float | None:
    return v if math.isfinite(v) else None


def _nanmax_abs(a: np.ndarray) -> float | None:
    a = a[np.isfinite(a)]
    return float(np.max(np.abs(a))) if a.size else None


def _event_dict(e: Any) -> dict[str, Any]:
    return {
        "finger": e.finger,
        "channel": e.channel,
        "stamp_ns": e.stamp_ns,
        "window_start_ns": e.window_start_ns,
        "slope_prev": e.slope_prev,
        "slope": e.slope,
        "delta": e.delta,
    }


def _baseline(log: GraspctlLog, p: LogParams, warnings: list[str]) -> HandBaseline:
    bd = log.baseline()
    if bd is not None:
        try:
            return HandBaseline.from_dict(bd)
        except (KeyError, ValueError, TypeError) as e:
            warnings.append(f"{log.path}: recorded tare baseline unreadable ({e}); re-tared")
    # No recorded baseline (e.g. the trial crashed before tare): tare on the first frames,
    # as the controller would have, and say so.
    out: dict[str, TareBaseline] = {}
    marked = _marked_channels(log.metadata)
    for f in log.biotac_fingers():
        s = log.biotac(f)
        n = min(p.tare.samples, len(s))
        if n == 0:
            continue
        if f in marked and not all(marked[f].values()):
            out[f] = _baseline_partial(s, n, marked[f])  # absent channels are NaN, the rest data
            continue
        try:
            out[f] = compute_baseline(list(s.frames(0, n)))
        except Exception as e:  # noqa: BLE001 - an absent sensor: that finger is skipped
            warnings.append(f"{log.path}: BioTac {f}: cannot tare ({e})")
    if out:
        warnings.append(
            f"{log.path}: no tare baseline recorded; using the first {p.tare.samples} frames"
        )
    return HandBaseline(out)


def _marked_channels(meta: Mapping[str, Any]) -> dict[str, dict[str, bool]]:
    """An imported log's per-finger channel presence (metadata ``biotac_channels``, see
    graspctl.importers.model); {} for a recorded trial (its 'absent' PDC means no sensor)."""
    bc = meta.get("biotac_channels")
    if not isinstance(bc, Mapping):
        return {}
    return {
        str(f): {str(k): bool(v) for k, v in ch.items()}
        for f, ch in bc.items()
        if isinstance(ch, Mapping)
    }


def _baseline_partial(s: BioTacSeries, n: int, marks: Mapping[str, bool]) -> TareBaseline:
    """The tare of an imported finger that lacks some channels (PDC, electrodes or PAC): the
    channels it has over its first ``n`` frames; the absent ones NaN (never a stand-in)."""
    pdc = s.pdc[:n].astype(np.float64)
    el = s.electrodes[:n].astype(np.float64)
    nan24 = np.full(N_ELECTRODES, np.nan)
    full = marks.get("electrodes", False) and el.ndim == 2 and el.shape[1] == N_ELECTRODES
    pac = s.pac[: int(s.pac_offsets[n])].astype(np.float64)
    has_pdc = marks.get("pdc", False)
    return TareBaseline(
        finger=s.finger,
        pdc_mean=float(pdc.mean()) if has_pdc else math.nan,
        pdc_std=float(pdc.std()) if has_pdc else math.nan,
        electrodes_mean=el.mean(axis=0) if full else nan24,
        electrodes_std=el.std(axis=0) if full else nan24,
        pac_mean=float(pac.mean()) if pac.size and marks.get("pac", False) else math.nan,
        tdc_mean=float(s.tdc[:n].mean()) if marks.get("tdc", False) else math.nan,
        n=n,
    )


def analyze_log(path: Path | str, opts: AnalyzeOptions | None = None) -> LogAnalysis:
    opts = opts or AnalyzeOptions()
    for ch in opts.channels or ():
        if ch not in SLIP_CHANNELS:
            raise RecordingError(f"unknown channel {ch!r}; use one of {', '.join(SLIP_CHANNELS)}")
    try:
        log = open_log(path)
    except RecordingError:
        # An MCAP graspctl did not write (a ROS 2 bag of /rh/tactile): import it on the fly.
        from graspctl.importers.foreign import analyze_imported, is_foreign_mcap

        if not is_foreign_mcap(Path(path)):
            raise
        return analyze_imported(Path(path), lambda p: analyze_log(p, opts))
    with log:
        return _analyze(log, opts)


def _analyze(log: GraspctlLog, opts: AnalyzeOptions) -> LogAnalysis:
    warnings = list(log.warnings)
    meta = log.metadata
    p = log_params(meta, str(log.path))
    warnings.extend(p.warnings)
    sp = p.slip
    window_s = opts.window_s if opts.window_s is not None else sp.window_s
    threshold = opts.threshold if opts.threshold is not None else sp.threshold
    min_samples = opts.min_samples if opts.min_samples is not None else sp.min_samples
    from_log = "profile" if p.from_profile else "default"
    channels = opts.channels or (str(sp.channel),)
    channel_source = "option" if opts.channels else from_log
    threshold_source = "option" if opts.threshold is not None else from_log
    direction: SlipDirection = opts.direction or sp.direction
    # The profile's threshold and direction are for its own channel: pac_energy is in
    # counts^2/s and rises with slip, where the pdc/electrode signals fall.
    inherited = (
        [f"--threshold ({threshold:g} {units(str(sp.channel))[1]})"]
        if opts.threshold is None
        else []
    )
    inherited += [f"--direction ({sp.direction})"] if opts.direction is None else []
    for ch in channels:
        if inherited and units(ch) != units(str(sp.channel)):
            warnings.append(
                f"{log.path}: {ch} is in {units(ch)[1]}, but the profile's settings are for "
                f"{sp.channel}: give {' and '.join(inherited)}"
            )
    fingers = log.biotac_fingers()
    log.preload(
        [S.biotac_topic(f) for f in fingers]
        + [S.TOPIC_FSR, S.TOPIC_ARM_STATE, S.TOPIC_EVENTS, S.TOPIC_BASELINE, S.TOPIC_OUTCOME]
        + ([S.TOPIC_TRUTH_CONTACTS, S.TOPIC_TRUTH_OBJECT, S.TOPIC_TRUTH_POSE] if opts.score else [])
    )
    events = log.events()
    lift = next((e for e in events if e.kind == "phase" and e.detail.get("phase") == "lift"), None)
    done = next((e for e in events if e.kind == "phase" and e.detail.get("phase") == "done"), None)
    t0, t1 = log.time_range_ns
    origin = lift.stamp_ns if lift is not None else 0
    # Slip events are what the detector would report: from the lift start to the end of
    # the trial (the controller only watches for slip in lift and hold). Without a lift
    # phase (a partial or foreign log) the whole log is searched.
    span = (origin, (done.stamp_ns + 1) if done is not None else t1 + 1) if lift else (t0, t1 + 1)
    # The material cue is read while the load comes on: the lift. On the simulated objects
    # (held trials, seeds 0-1) its median |slope change| rate was 0.64-1.06 S/s^2 for the hard
    # ones and 1.18-19 for the soft ones; over the quiet hold it was 0.61-0.73 for all alike.
    hold = next((e for e in events if e.kind == "phase" and e.detail.get("phase") == "hold"), None)
    rate_span = (origin, hold.stamp_ns if hold is not None else span[1]) if lift else None
    baseline = _baseline(log, p, warnings)
    marked = _marked_channels(meta)
    checks: list[SignalCheck] = []
    if not fingers:
        checks.extend(absent(None, ch, "the log has no BioTac topic") for ch in channels)
    slopes: dict[tuple[str, str], FingerSlopes] = {}
    signals: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}
    pdc_peaks: dict[str, float] = {}
    rates: dict[str, SlopeRate] = {}
    all_rates: list[np.ndarray] = []
    for f in fingers:
        if f not in baseline:
            why = "no tare baseline (sensor absent on every frame?)"
            checks.extend(absent(f, ch, why) for ch in channels)
            continue
        s = log.biotac(f)
        ok = s.pdc != SHADOW_ABSENT_PDC
        if ok.any():
            pdc_peaks[f] = float(s.pdc[ok].max() - baseline[f].pdc_mean)
        marks = marked.get(f)
        for ch in channels:
            why = _absent_channel(s.pdc, s.electrodes, s.pac, ch, marks)
            if why:
                checks.append(absent(f, ch, why))
                continue
            try:
                t, x = channel_signal(
                    s, baseline[f], ch, p.tare, p.slip.clip_signal, pdc_means_sensor=not marks
                )
            except ValueError as e:
                checks.append(absent(f, ch, str(e)))
                continue
            fs = finger_slopes(
                t, x, finger=f, channel=ch, window_s=window_s, threshold=threshold,
                min_samples=min_samples, origin_ns=origin, direction=direction,
                confirm_windows=sp.confirm_windows if ch == sp.channel else 0,
                confirm_slope=sp.confirm_slope, strong_factor=sp.strong_factor,
            )  # fmt: skip
            slopes[(f, ch)] = fs
            checks.append(check_signal(t, x, fs, span, t0))
            if opts.keep_signals:
                signals[(f, ch)] = (t, x)
            if ch == channels[0] and ch != "pac_energy" and rate_span is not None:
                r, d = slope_rate(fs, t, x, p.wrap.tau_termination, rate_span)
                rates[f] = r
                all_rates.append(d)
    fsr = log.fsr() if S.TOPIC_FSR in log.topics() else None
    arm = log.arm() if S.TOPIC_ARM_STATE in log.topics() else None
    truth = log.truth() if opts.score else None
    truth_peaks = None
    if truth is not None and truth.normal_force_n.size:
        truth_peaks = {
            f: float(np.nanmax(truth.normal_force_n[:, j])) for j, f in enumerate(truth.fingers)
        }
    phases = summarise(
        events,
        first_ns=t0,
        last_ns=t1,
        outcome=log.outcome,
        fsr=fsr,
        arm_t=arm.stamp_ns if arm else None,
        arm_h=arm.height_m if arm else None,
        pdc_peaks=pdc_peaks,
        truth_peaks=truth_peaks,
    )
    rep = None
    if opts.replay:
        try:
            rep = replay_slip(log, p)
        except (ValueError, KeyError, TypeError) as e:
            rep = ReplayResult(False, f"replay failed: {e}")
    sc = None
    if truth is not None:
        recorded = [e.stamp_ns for e in events if e.kind == "slip"]
        # A controller that watched for slip (a 'slip_watch' event at a lift start) and raised
        # none said "no slip": its empty record is what is scored. Only a log without a
        # watching controller (a foreign or partial one) is scored on the offline events.
        watched = any(e.kind == "slip_watch" for e in events)
        if recorded or watched or not any(fs.events for fs in slopes.values()):
            det = recorded
        else:  # no controller watched: score the offline events
            det = [e.stamp_ns for fs in slopes.values() for e in fs.events
                   if span[0] <= e.window_start_ns < span[1]]  # fmt: skip
        # Only the lifts and holds, where the controller watches (docs/slip.md); the score keeps
        # the whole-trial counts too. A log without a lift (partial, foreign) is scored whole.
        remit = remit_spans(events, t1 + 1) if lift is not None else None
        sc = score(
            det, truth, arm, slide_m=opts.slide_m, speed_floor_mps=opts.speed_floor_mps,
            tolerance_s=opts.tolerance_s, remit=remit,
        )  # fmt: skip
    warnings.extend(c.warning(str(log.path)) for c in checks if not c.ok)
    # The reader checks chunks as it reads them: warnings it added during the reads above (a
    # chunk skipped for a bad CRC, a damaged record) are reported too, not only the early ones.
    seen = set(warnings)
    warnings.extend(w for w in log.warnings if w not in seen)
    med = np.concatenate(all_rates) if all_rates else np.zeros(0)
    label = meta.get("object")
    if isinstance(label, dict):
        label = label.get("name")
    return LogAnalysis(
        path=log.path,
        object_label=None if label is None else str(label),
        truncated=log.truncated,
        warnings=tuple(warnings),
        window_s=window_s,
        threshold=threshold,
        min_samples=min_samples,
        origin_ns=origin,
        span_ns=span,
        slopes=slopes,
        phases=phases,
        replay=rep,
        score=sc,
        slope_rates=rates,
        slope_rate_median=float(np.median(med)) if med.size else float("nan"),
        signals=signals,
        duration_s=(t1 - t0) / NS,
        channels=channels,
        channel_source=channel_source,
        threshold_source=threshold_source,
        direction=direction,
        checks=tuple(checks),
        definitions={ch: definition(ch, p.tare, p.slip.clip_signal) for ch in channels},
        start_ns=t0,
        bad_chunks=log.bad_chunks,  # read last: counted as the chunks were decoded
        arm=arm if opts.keep_signals else None,
        fsr=fsr if opts.keep_signals else None,
        truth=truth if opts.keep_signals else None,
    )


def _absent_channel(
    pdc: np.ndarray,
    electrodes: np.ndarray,
    pac: np.ndarray,
    ch: str,
    marks: Mapping[str, bool] | None = None,
) -> str:
    """Why ``ch`` is not in this finger's recording at all ('' if it is). ``marks``: an imported
    log's presence per channel, which overrides 'absent PDC = no sensor'."""
    if marks:
        key = "pac" if ch == "pac_energy" else ch
        if not marks.get(key, False):
            return f"the imported source has no {key} channel for this finger"
        if ch != "pdc":
            pdc = pdc[:0]  # PDC's absent marker says nothing about this channel
    if pdc.size and not np.any(pdc != SHADOW_ABSENT_PDC):
        return f"every frame reports the absent PDC ({SHADOW_ABSENT_PDC})"
    if ch == "electrodes" and (electrodes.ndim < 2 or electrodes.shape[1] == 0):
        return "the recording has no electrode values"
    if ch == "pac_energy" and pac.size == 0:
        return "the recording has no PAC samples"
    return ""


def analyze_logs(paths: Sequence[Path], opts: AnalyzeOptions | None = None) -> list[LogAnalysis]:
    return [analyze_log(p, opts) for p in paths]

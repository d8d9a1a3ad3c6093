"""Rich tables and matplotlib plots of analyses (matplotlib is optional: imported lazily)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rich.console import Console, Group
from rich.table import Table

from graspctl.analysis.analyze import LogAnalysis
from graspctl.errors import GraspctlError
from graspctl.frames import FINGERS

NS = 1_000_000_000


def _s(t_ns: int | None, origin: int = 0) -> str:
    return "-" if t_ns is None else f"{(t_ns - origin) / NS:.2f}"


def _num(v: float | None, fmt: str = ".3g") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def single(a: LogAnalysis) -> Group:
    """The tables of one log."""
    t0 = a.phases.phases[0].start_ns if a.phases.phases else 0
    head = Table(title=f"{a.path.name}", show_header=False, box=None)
    head.add_row("object", a.object_label or "-")
    head.add_row("verdict", a.verdict or "-")
    head.add_row("duration", f"{a.duration_s:.2f} s" + ("  (TRUNCATED)" if a.truncated else ""))
    head.add_row("slip window", f"{a.window_s * 1e3:g} ms, threshold {a.threshold:g}, "
                 f"min {a.min_samples} samples")  # fmt: skip
    ph = Table(title="phases (s from log start)")
    for c in ("phase", "start", "end", "duration"):
        ph.add_column(c)
    for p in a.phases.phases:
        ph.add_row(p.phase, _s(p.start_ns, t0), _s(p.end_ns, t0), _num(p.duration_s, ".2f"))
    names = {f for f, _c in a.slopes} | set(a.phases.fsr_contact_ns)
    fingers = sorted(names, key=lambda f: (FINGERS.index(f) if f in FINGERS else 99, f))
    ft = Table(title="per finger")
    for c in ("finger", "FSR contact s", "tip contact s", "peak FSR N", "peak PDC-base",
              "slip events", "too-few windows", "slope rate S/s^2"):  # fmt: skip
        ft.add_column(c)
    for f in fingers:
        ch = a.slopes.get((f, next(iter(a.slopes))[1])) if a.slopes else None
        n_ev = sum(
            1
            for (ff, _c), fs in a.slopes.items()
            if ff == f
            for e in fs.events
            if a.span_ns[0] <= e.window_start_ns < a.span_ns[1]
        )
        r = a.slope_rates.get(f)
        ft.add_row(
            f,
            _s(a.phases.fsr_contact_ns.get(f), t0),
            _s(a.phases.tip_contact_ns.get(f), t0),
            _num(a.phases.peak_fsr_n.get(f), ".2f"),
            _num(a.phases.peak_pdc_above_baseline.get(f), ".0f"),
            str(n_ev),
            str(ch.n_too_few) if ch else "-",
            _num(r.median_rate if r else None),
        )
    ev = Table(title="slip events (offline, core detector)")
    for c in ("t s", "finger", "channel", "window start s", "slope prev", "slope", "delta"):
        ev.add_column(c)
    for e in a.slip_events()[:40]:
        ev.add_row(_s(e.stamp_ns, t0), e.finger, e.channel, _s(e.window_start_ns, t0),
                   _num(e.slope_prev), _num(e.slope), _num(e.delta))  # fmt: skip
    parts: list[object] = [head, ph, ft, ev]
    if a.replay is not None:
        rp = a.replay
        line = (
            f"replay through the live detector: {rp.reason}"
            if not rp.ran
            else f"replay through the live detector: {len(rp.replayed)} events, "
            f"{len(rp.recorded)} recorded, {rp.matched} matched, {len(rp.missing)} missing, "
            f"{len(rp.extra)} extra" + (" - AGREES" if rp.agrees else " - DIFFERS")
        )
        parts.append(line)
    if a.score is not None:
        sc = a.score
        st = Table(title="slip detector vs truth")
        for c in ("true episodes", "detected", "recall", "detections", "false alarms",
                  "drop s", "lead time s"):  # fmt: skip
            st.add_column(c)
        st.add_row(str(len(sc.episodes)), str(sc.detected), _num(sc.recall, ".2f"),
                   str(sc.detections), str(sc.false_alarms), _s(sc.drop_ns, t0),
                   _num(sc.lead_time_s, ".2f"))  # fmt: skip
        parts.append(st)
    for w in a.warnings:
        parts.append(f"[yellow]warning:[/yellow] {w}")
    return Group(*parts)  # type: ignore[arg-type]


def summary(analyses: Sequence[LogAnalysis]) -> Table:
    """One row per log (several logs at once)."""
    t = Table(title=f"{len(analyses)} logs")
    for c in ("log", "object", "verdict", "dur s", "slip ev", "replay", "recall",
              "false al.", "lead s", "slope rate S/s^2", "trunc"):  # fmt: skip
        t.add_column(c)
    for a in analyses:
        sc = a.score
        rep = "-" if a.replay is None or not a.replay.ran else ("ok" if a.replay.agrees else "DIFF")
        t.add_row(
            a.path.name, a.object_label or "-", a.verdict or "-", f"{a.duration_s:.1f}",
            str(len(a.slip_events())), rep, _num(sc.recall if sc else None, ".2f"),
            str(sc.false_alarms) if sc else "-", _num(sc.lead_time_s if sc else None, ".2f"),
            _num(a.slope_rate_median), "yes" if a.truncated else "",
        )  # fmt: skip
    return t


def print_tables(analyses: Sequence[LogAnalysis], console: Console | None = None) -> None:
    console = console or Console()
    if len(analyses) == 1:
        console.print(single(analyses[0]))
    else:
        console.print(summary(analyses))
        for a in analyses:
            for w in a.warnings:
                console.print(f"[yellow]warning:[/yellow] {w}")


def plot(a: LogAnalysis, path: Path, arm: tuple[np.ndarray, np.ndarray] | None,
         fsr: tuple[np.ndarray, tuple[str, ...], np.ndarray] | None) -> None:  # fmt: skip
    """BioTac signal, FSR force and arm height over time, slip windows shaded (paper-style)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise GraspctlError("--plot needs matplotlib: pip install 'graspctl[plot]'") from None
    t0 = a.phases.phases[0].start_ns if a.phases.phases else a.origin_ns
    fig, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    ax = axes[0]
    for (f, ch), (t, x) in a.signals.items():
        ax.plot((t - t0) / NS, x, lw=0.8, label=f"{f} {ch}")
    for fs in a.slopes.values():
        for e in fs.events:
            if a.span_ns[0] <= e.window_start_ns < a.span_ns[1]:
                for axx in axes:
                    axx.axvspan((e.window_start_ns - t0) / NS, (e.stamp_ns - t0) / NS,
                                color="red", alpha=0.15, lw=0)  # fmt: skip
    ax.set_ylabel("BioTac (normalised)")
    ax.legend(fontsize=7, ncol=5, loc="upper left")
    if fsr is not None:
        ft, names, force = fsr
        for j, f in enumerate(names):
            axes[1].plot((ft - t0) / NS, force[:, j], lw=0.8, label=f)
        axes[1].legend(fontsize=7, ncol=5, loc="upper left")
    axes[1].set_ylabel("FSR force (N)")
    if arm is not None:
        axes[2].plot((arm[0] - t0) / NS, arm[1] * 100, color="k", lw=1)
    axes[2].set_ylabel("arm height (cm)")
    axes[2].set_xlabel("time (s)")
    for p in a.phases.phases:
        for axx in axes:
            axx.axvline((p.start_ns - t0) / NS, color="grey", lw=0.5, ls=":")
        axes[2].text((p.start_ns - t0) / NS, 0, p.phase, fontsize=7, rotation=90, va="bottom")
    fig.suptitle(f"{a.path.name}  ({a.object_label or '?'}, {a.verdict or '?'})")
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as e:
        raise GraspctlError(f"{path}: cannot write the plot: {e.strerror or e}") from None
    finally:
        plt.close(fig)

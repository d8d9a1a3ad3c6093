"""Rich tables of analyses (the plots are :mod:`graspctl.analysis.plot`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from graspctl.analysis.analyze import LogAnalysis
from graspctl.analysis.signal_check import units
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
    slope_unit = units(a.channels[0])[1]
    head.add_row("slip channel", f"{', '.join(a.channels)} ({_source(a.channel_source)})")
    head.add_row("slip window", f"{a.window_s * 1e3:g} ms, threshold {a.threshold:g} "
                 f"{slope_unit} ({_source(a.threshold_source)}), direction {a.direction}, "
                 f"min {a.min_samples} samples")  # fmt: skip
    if a.bad_chunks:
        head.add_row("bad chunks", f"{a.bad_chunks} skipped")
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
        ch = a.slopes.get((f, a.channels[0]))
        n_ev = sum(
            1
            for (ff, _c), fs in a.slopes.items()
            if ff == f
            for e in fs.events
            if a.span_ns[0] <= e.window_start_ns < a.span_ns[1]
        )
        bad = [c for c in a.checks if c.finger == f and not c.ok]
        events_cell: str | Text = str(n_ev)
        if bad:  # no count on a channel without signal: it would read as "no slip"
            events_cell = Text(", ".join(f"{c.status} {c.channel}" for c in bad), style="bold red")
        r = a.slope_rates.get(f)
        ft.add_row(
            f,
            _s(a.phases.fsr_contact_ns.get(f), t0),
            _s(a.phases.tip_contact_ns.get(f), t0),
            _num(a.phases.peak_fsr_n.get(f), ".2f"),
            _num(a.phases.peak_pdc_above_baseline.get(f), ".0f"),
            events_cell,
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
    if not a.signal_ok:
        parts.append(
            Text(
                "NO USABLE SLIP SIGNAL on "
                + ", ".join(
                    f"{c.finger or '-'}/{c.channel} ({c.status})" for c in a.signal_problems()
                )  # fmt: skip
                + ": slip events there are not a result (details in the warnings below)",
                style="bold red",
            )
        )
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
        parts.append(Text.assemble(("warning: ", "yellow"), w))
    return Group(*parts)  # type: ignore[arg-type]


def summary(analyses: Sequence[LogAnalysis]) -> Table:
    """One row per log (several logs at once)."""
    t = Table(title=f"{len(analyses)} logs")
    for c in ("log", "object", "verdict", "dur s", "slip ev", "signal", "replay", "recall",
              "false al.", "lead s", "slope rate S/s^2", "trunc"):  # fmt: skip
        t.add_column(c)
    for a in analyses:
        sc = a.score
        rep = "-" if a.replay is None or not a.replay.ran else ("ok" if a.replay.agrees else "DIFF")
        t.add_row(
            a.path.name, a.object_label or "-", a.verdict or "-", f"{a.duration_s:.1f}",
            str(len(a.slip_events())),
            "ok" if a.signal_ok else Text(
                ",".join(sorted({c.status for c in a.signal_problems()})), style="bold red"),
            rep, _num(sc.recall if sc else None, ".2f"),
            str(sc.false_alarms) if sc else "-", _num(sc.lead_time_s if sc else None, ".2f"),
            _num(a.slope_rate_median), "yes" if a.truncated else "",
        )  # fmt: skip
    return t


def _source(src: str) -> str:
    return {
        "profile": "the log's profile",
        "option": "option",
        "default": "default: no profile",
    }.get(src, src)


def print_tables(analyses: Sequence[LogAnalysis], console: Console | None = None) -> None:
    console = console or Console()
    if len(analyses) == 1:
        console.print(single(analyses[0]))
    else:
        console.print(summary(analyses))
        for a in analyses:
            for w in a.warnings:
                console.print(Text.assemble(("warning: ", "yellow"), w))

"""Rich tables of analyses (the plots are :mod:`graspctl.analysis.plot`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from rich import box
from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from graspctl.analysis.analyze import LogAnalysis
from graspctl.analysis.signal_check import units
from graspctl.frames import FINGERS

NS = 1_000_000_000


def _table(title: str) -> Table:
    """A compact table whose cells fold instead of being cut ('dro...') at 80 columns."""
    # The box's column divider is a space already: one more on the right makes two, not three.
    return Table(title=title, box=box.SIMPLE_HEAD, padding=(0, 1, 0, 0), show_edge=False)


_FOLD = ("log", "object", "verdict", "phase")
"""Text columns that fold when 80 columns are short; numbers never wrap (a cut number lies)."""


def _columns(t: Table, names: Sequence[str]) -> None:
    for c in names:
        t.add_column(c, overflow="fold", no_wrap=c not in _FOLD)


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
    ph = _table("phases (s from log start)")
    _columns(ph, ("phase", "start", "end", "duration"))
    for p in a.phases.phases:
        ph.add_row(p.phase, _s(p.start_ns, t0), _s(p.end_ns, t0), _num(p.duration_s, ".2f"))
    names = {f for f, _c in a.slopes} | set(a.phases.fsr_contact_ns)
    fingers = sorted(names, key=lambda f: (FINGERS.index(f) if f in FINGERS else 99, f))
    ft = _table("per finger")
    _columns(
        ft,
        (
            "finger",
            "FSR\ncontact s",
            "tip\ncontact s",
            "peak\nFSR N",
            "peak PDC\n+tare",
            "slip\nevents",
            "too-few\nwindows",
            "slope rate\nS/s^2",
        ),
    )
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
    ev = _table("slip events (offline, core detector)")
    _columns(ev, ("t s", "finger", "channel", "window\nstart s", "slope\nprev", "slope", "delta"))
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
        st = _table("slip detector vs truth")
        _columns(
            st,
            (
                "true\nepisodes",
                "detected",
                "recall",
                "detections",
                "false\nalarms",
                "drop s",
                "lead\ntime s",
            ),
        )
        st.add_row(str(len(sc.episodes)), str(sc.detected), _num(sc.recall, ".2f"),
                   str(sc.detections), str(sc.false_alarms), _s(sc.drop_ns, t0),
                   _num(sc.lead_time_s, ".2f"))  # fmt: skip
        parts.append(st)
    for w in a.warnings:
        parts.append(Text.assemble(("warning: ", "yellow"), w))
    return Group(*parts)  # type: ignore[arg-type]


def summary(analyses: Sequence[LogAnalysis]) -> Table:
    """One row per log (several logs at once); narrow enough for 80 columns (the slope rate
    and every window's detail are in each log's --json entry)."""
    t = _table(f"{len(analyses)} logs")
    _columns(t, ("log", "object", "verdict", "dur\ns", "slip\nev", "signal", "replay",
                 "recall", "false\nalarms", "lead\ns"))  # fmt: skip
    for a in analyses:
        sc = a.score
        rep = "-" if a.replay is None or not a.replay.ran else ("ok" if a.replay.agrees else "DIFF")
        signal: str | Text = "ok"
        if not a.signal_ok:
            signal = Text(
                ",".join(sorted({c.status for c in a.signal_problems()})), style="bold red"
            )
        verdict = (a.verdict or "-") + (" (truncated)" if a.truncated else "")
        t.add_row(
            a.path.name, a.object_label or "-", verdict, f"{a.duration_s:.1f}",
            str(len(a.slip_events())), signal, rep, _num(sc.recall if sc else None, ".2f"),
            str(sc.false_alarms) if sc else "-", _num(sc.lead_time_s if sc else None, ".2f"),
        )  # fmt: skip
    return t


def totals(analyses: Sequence[LogAnalysis]) -> Text:
    """The detector over all logs with truth (graspctl.analysis.report.aggregate), one line."""
    from graspctl.analysis.report import aggregate

    g = aggregate(analyses)
    fa = g["false_alarms_per_stable_hold"]
    line = Text(
        f"{g['logs']} logs, {g['slip_events']} slip events; against truth ({g['scored_logs']} "
        f"logs): {g['detected']}/{g['true_episodes']} true episodes found, recall "
        f"{_num(g['recall'], '.2f')}; {g['false_alarms']} false alarms, "
        f"{_num(fa, '.2f')} per stable hold ({g['stable_holds']}); "
        f"{g['drops_alarmed_200ms_before']}/{g['drops']} drops alarmed >= 200 ms before"
    )
    if g["logs_with_signal_problems"]:
        line.append(
            f"; {g['logs_with_signal_problems']} log(s) without a usable slip signal",
            style="bold red",
        )
    return line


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
        console.print(totals(analyses))
        for a in analyses:
            for w in a.warnings:
                console.print(Text.assemble(("warning: ", "yellow"), w))

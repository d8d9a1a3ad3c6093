"""Many logs in one call, and the one JSON document ``graspctl analyze --json`` prints.

The document is always an object, for one log or many (see :data:`FORMAT`)::

    {"format": "graspctl.analyze/1",
     "logs":   [<one LogAnalysis.to_dict() per log analysed, in the order given>],
     "failed": [{"path": ..., "error": ...}, ...],   # logs that could not be read
     "summary": {...}}                               # totals over "logs" (see aggregate)

A log that cannot be read does not stop the others: it is listed under "failed" (and reported
on stderr as one line); the command then exits non-zero.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from graspctl.analysis.analyze import AnalyzeOptions, LogAnalysis, analyze_log
from graspctl.errors import GraspctlError

FORMAT = "graspctl.analyze/1"
LEAD_TARGET_S = 0.2
"""Issue 11's target: an alarm at least 200 ms before every drop (counted in the summary)."""


@dataclass(frozen=True)
class LogFailure:
    path: Path
    error: str
    exit_code: int = 2

    def to_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "error": self.error}


Result = LogAnalysis | LogFailure


def analyze_many(
    paths: Sequence[Path],
    opts: AnalyzeOptions | None = None,
    on_done: Callable[[Path, Result], None] | None = None,
) -> list[Result]:
    """Analyse every log in one process (no per-log start-up); a log's GraspctlError becomes a
    :class:`LogFailure` and the rest go on. ``on_done`` is called after each (progress)."""
    out: list[Result] = []
    for p in paths:
        r: Result
        try:
            r = analyze_log(p, opts)
        except GraspctlError as e:
            r = LogFailure(Path(p), str(e), getattr(e, "exit_code", 2))
        out.append(r)
        if on_done is not None:
            on_done(Path(p), r)
    return out


def aggregate(analyses: Sequence[LogAnalysis]) -> dict[str, Any]:
    """Totals over many logs: verdicts, signal problems, slip events, and the detector against
    truth where logs have it: recall over all true episodes, false alarms per stable hold (a
    log with truth and no true slip episode), and the lead time before each drop."""
    verdicts: dict[str, int] = {}
    for a in analyses:
        v = a.verdict or "unknown"
        verdicts[v] = verdicts.get(v, 0) + 1
    scored = [a for a in analyses if a.score is not None]
    episodes = sum(len(a.score.episodes) for a in scored if a.score)
    detected = sum(a.score.detected for a in scored if a.score)
    stable = [a for a in scored if a.score and not a.score.episodes]
    stable_fa = sum(a.score.false_alarms for a in stable if a.score)
    drops = [a for a in scored if a.score and a.score.drop_ns is not None]
    leads = [a.score.lead_time_s if a.score else None for a in drops]
    return {
        "logs": len(analyses),
        "verdicts": verdicts,
        "logs_with_signal_problems": sum(1 for a in analyses if not a.signal_ok),
        "slip_events": sum(len(a.slip_events()) for a in analyses),
        "scored_logs": len(scored),
        "true_episodes": episodes,
        "detected": detected,
        "recall": detected / episodes if episodes else None,
        "false_alarms": sum(a.score.false_alarms for a in scored if a.score),
        "stable_holds": len(stable),
        "false_alarms_in_stable_holds": stable_fa,
        "false_alarms_per_stable_hold": stable_fa / len(stable) if stable else None,
        "drops": len(drops),
        "drop_lead_times_s": leads,
        "drops_alarmed_200ms_before": sum(1 for x in leads if x is not None and x >= LEAD_TARGET_S),
    }


def document(results: Sequence[Result], windows: bool = False) -> dict[str, Any]:
    """The ``--json`` document (module docstring)."""
    analyses = [r for r in results if isinstance(r, LogAnalysis)]
    return {
        "format": FORMAT,
        "logs": [a.to_dict(windows=windows) for a in analyses],
        "failed": [r.to_dict() for r in results if isinstance(r, LogFailure)],
        "summary": aggregate(analyses),
    }

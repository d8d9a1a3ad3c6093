"""A batch's results: one JSON line per trial, and the summary a paper would print.

``results.jsonl`` holds one line per finished trial (appended and flushed as each one finishes,
so an interrupted batch keeps every trial it finished). ``summary.json`` and ``summary.md`` are
derived from those lines: success per object with a Wilson 95 % interval beside the paper's
Table I rate, the same per sweep setting, and the slip detector's recall, false alarms and lead
time where the trials were logged and scored against the simulator's truth.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from graspctl.batch.plan import setting_label
from graspctl.errors import GraspctlError

RESULTS_FILE = "results.jsonl"
SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"

# Success rates of the paper's Table I ("Success rate over different object classes"), real
# Shadow hand, by our object profile names (paper Table I). Their mean is
# the paper's overall 73.5 %.
PAPER_TABLE_I: Mapping[str, float] = {
    "bottle": 0.85,
    "wine_glass": 0.80,
    "tuna_can": 0.70,
    "football": 0.60,
    "softball": 0.65,
    "jello_box": 0.70,
    "electronics_box": 0.85,
    "apple": 0.75,
    "tomato": 0.70,
    "soft_toy": 0.75,
}
PAPER_OVERALL = 0.735

OUTCOMES = ("success", "dropped", "failed_to_close", "fault", "aborted")

FAILURES_FIELD = "failures"
"""A trial line's list of grasp failures recognised from touch (attempt, check, reason, action,
t_s); the summary counts them by check (``failure_checks``)."""
ATTEMPTS_FIELD = "attempts"
"""First-try vs with-retry success: a trial's result line carries ``attempts`` (grasp attempts
made, 1 = first try; ``TrialResult.summary()``). Every group whose rows all carry it gets
``first_try_successes``/``first_try_rate``/``first_try_ci95`` beside ``successes``/
``success_rate`` (which then count success after retries); rows without it (older results
files) leave those out."""

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float] | None:
    """Wilson score interval for a binomial proportion (None for no trials).

    Unlike the normal approximation it stays inside [0, 1] and is sensible at 0/n and n/n,
    which small batches hit all the time.
    """
    if trials <= 0:
        return None
    p = successes / trials
    z2n = z * z / trials
    centre = (p + z2n / 2) / (1 + z2n)
    half = z * math.sqrt(p * (1 - p) / trials + z2n / (4 * trials)) / (1 + z2n)
    # At 0/n and n/n the bound is exactly 0 or 1; rounding would give 1e-17 or 0.9999999999999999.
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == trials else min(1.0, centre + half)
    return (lo, hi)


# ------------------------------------------------------------------------------ the file ---


class ResultsWriter:
    """Appends result lines, flushed one by one (a killed batch loses at most a torn last line)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fh: IO[str] | None = None

    def __enter__(self) -> ResultsWriter:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        torn = _ends_mid_line(self.path)
        self._fh = self.path.open("a", encoding="utf-8")
        if torn:  # a killed batch's torn last line: end it, or the next line would join it
            self._fh.write("\n")
            self._fh.flush()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def write(self, row: Mapping[str, Any]) -> None:
        assert self._fh is not None, "use ResultsWriter as a context manager"
        self._fh.write(json.dumps(row, sort_keys=True) + "\n")
        self._fh.flush()


def _ends_mid_line(path: Path) -> bool:
    """Whether ``path`` is a non-empty file whose last byte is not a newline."""
    try:
        with path.open("rb") as f:
            f.seek(0, 2)
            if f.tell() == 0:
                return False
            f.seek(-1, 2)
            return f.read(1) != b"\n"
    except OSError:  # missing (a new batch), or the open for appending says why
        return False


def read_results(path: Path) -> tuple[list[dict[str, Any]], list[str]]:
    """The rows of a results file, and warnings (a torn or foreign line is skipped, not fatal).

    Lines are decoded one by one: a write torn inside a multibyte character leaves a line that
    is not UTF-8, which is skipped like any torn line. A file of which no line is a result and
    more than one is not even JSON is not a results file (binary data, another program's): a
    one-line error, rather than a warning per line and results appended to it."""
    rows: list[dict[str, Any]] = []
    warnings: list[str] = []
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return rows, warnings
    except OSError as e:
        raise GraspctlError(f"{path}: cannot read: {e.strerror or e}") from None
    bad = 0
    for i, raw in enumerate(data.split(b"\n"), 1):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw.decode("utf-8"))
        except UnicodeDecodeError:
            bad += 1
            warnings.append(f"{path}:{i}: not UTF-8 text (a torn write?); that trial reruns")
            continue
        except json.JSONDecodeError:
            bad += 1
            warnings.append(f"{path}:{i}: not a JSON line (a torn write?); that trial reruns")
            continue
        if isinstance(row, dict):
            rows.append(row)
    if bad > 1 and not rows:
        raise GraspctlError(
            f"{path}: not a batch results file ({bad} lines are not JSON, none is a trial's); "
            "move it away or choose another --out-dir"
        )
    return rows, warnings


# --------------------------------------------------------------------------- the summary ---


def _rate(k: int, n: int) -> float | None:
    return k / n if n else None


def _success_block(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    k = sum(1 for r in rows if r.get("outcome") == "success")
    ci = wilson_interval(k, n)
    out: dict[str, Any] = {
        "trials": n,
        "successes": k,
        "success_rate": _rate(k, n),
        "ci95": list(ci) if ci else None,
        "outcomes": dict(Counter(str(r.get("outcome")) for r in rows)),
    }
    attempts = [r.get(ATTEMPTS_FIELD) for r in rows]
    if rows and all(isinstance(a, int) for a in attempts):
        first = sum(
            1
            for r, a in zip(rows, attempts, strict=True)
            if r.get("outcome") == "success" and a == 1
        )
        out["first_try_successes"] = first
        out["first_try_rate"] = _rate(first, n)
        fci = wilson_interval(first, n)
        out["first_try_ci95"] = list(fci) if fci else None
    checks = _failure_checks(rows)
    if checks is not None:
        out["failure_checks"] = checks
    return out


def _failure_checks(rows: Sequence[Mapping[str, Any]]) -> dict[str, int] | None:
    """How often each touch check gave an attempt up (``failures`` of the trial lines), or None
    when no line carries failures (an older results file): which failure a controller change
    should go after, at a glance."""
    lists = [r.get(FAILURES_FIELD) for r in rows]
    if not rows or not all(isinstance(f, list) for f in lists):
        return None
    counts: Counter[str] = Counter()
    for fails in lists:
        assert isinstance(fails, list)
        for f in fails:
            if isinstance(f, Mapping):
                counts[str(f.get("check"))] += 1
    return dict(sorted(counts.items()))


def slip_block(rows: Iterable[Mapping[str, Any]]) -> dict[str, Any] | None:
    """The slip detector against the truth, over the rows whose log was scored (None: none).

    Recall pools episodes over trials (detected episodes / true episodes); lead time is the
    warning a drop got (the drop minus the first slip event in the 5 s before it).
    """
    scored = [
        r["slip"] for r in rows if isinstance(r.get("slip"), dict) and "error" not in r["slip"]
    ]
    if not scored:
        return None
    episodes = sum(int(s.get("episodes", 0)) for s in scored)
    detected = sum(int(s.get("detected", 0)) for s in scored)
    false_alarms = sum(int(s.get("false_alarms", 0)) for s in scored)
    leads = sorted(float(s["lead_time_s"]) for s in scored if s.get("lead_time_s") is not None)
    drops = sum(1 for s in scored if s.get("drop"))
    # Stable holds (a lift-and-hold with no true slide) are where the false-alarm
    # target is set; lines from before these fields count none.
    stable = sum(int(s.get("stable_holds", 0)) for s in scored)
    fa_stable = sum(int(s.get("false_alarms_in_stable_holds", 0)) for s in scored)
    return {
        "trials_scored": len(scored),
        "episodes": episodes,
        "detected": detected,
        "recall": _rate(detected, episodes),
        "detections": sum(int(s.get("detections", 0)) for s in scored),
        "false_alarms": false_alarms,
        "false_alarms_per_trial": false_alarms / len(scored),
        "false_alarms_on_minor_slips": sum(int(s.get("alarms_on_minor_slips", 0)) for s in scored),
        "stable_holds": stable,
        "false_alarms_in_stable_holds": fa_stable,
        "false_alarms_per_stable_hold": _rate(fa_stable, stable),
        "drops": drops,
        "drops_warned": len(leads),
        "lead_time_s": {"median": _median(leads), "min": leads[0], "max": leads[-1]}
        if leads
        else None,
    }


def _median(xs: Sequence[float]) -> float:
    n = len(xs)
    return xs[n // 2] if n % 2 else (xs[n // 2 - 1] + xs[n // 2]) / 2


def object_label(row: Mapping[str, Any]) -> str:
    return Path(str(row.get("object"))).stem


def _table(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    by_obj: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_obj.setdefault(object_label(r), []).append(r)
    objects: dict[str, Any] = {}
    for name, rs in by_obj.items():
        objects[name] = _success_block(rs) | {
            "paper_rate": PAPER_TABLE_I.get(name),
            "slip_detector": slip_block(rs),
        }
    overall = _success_block(rows) | {
        # The paper's overall rate compares only over its own ten objects.
        "paper_rate": PAPER_OVERALL if set(by_obj) == set(PAPER_TABLE_I) else None,
        "slip_detector": slip_block(rows),
    }
    return {"overall": overall, "objects": objects}


def setting_of(row: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple((row.get("set") or {}).items())


def summarise(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """``{"overall": {...}, "objects": {NAME: {...}}}`` over all rows, plus ``"settings"`` (one
    such table per sweep setting, in the order first seen) when the batch swept parameters."""
    out = _table(rows)
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(json.dumps(r.get("set") or {}, sort_keys=True), []).append(r)
    if any(r.get("set") for r in rows):
        out["settings"] = [
            {"set": dict(setting_of(rs[0])), "label": setting_label(setting_of(rs[0]))} | _table(rs)
            for rs in groups.values()
        ]
    return out


# ------------------------------------------------------------------------------ Markdown ---


def percent(x: float | None) -> str:
    """0.735 -> '73.5', 0.85 -> '85', 1/3 -> '33.3'; None -> '-'."""
    return "-" if x is None else f"{100 * x:.1f}".rstrip("0").rstrip(".")


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{percent(x)} %"


def _ci(ci: Sequence[float] | None) -> str:
    return "-" if not ci else f"{100 * ci[0]:.0f}-{100 * ci[1]:.0f} %"


def _recall(s: Mapping[str, Any] | None) -> str:
    if not s or not s["episodes"]:
        return "-"
    return f"{s['detected']}/{s['episodes']}"


def _table_md(table: Mapping[str, Any]) -> list[str]:
    first_try = "first_try_rate" in table["overall"]
    head = ["Object", "Trials", "Successes", "Success", "95 % CI (Wilson)", "Paper (Table I)"]
    if first_try:
        head[3:4] = ["First try", "With retry"]
    head += ["Slip recall", "False alarms"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def row(name: str, b: Mapping[str, Any]) -> str:
        cells = [name, str(b["trials"]), str(b["successes"])]
        if first_try:
            cells.append(_pct(b.get("first_try_rate")))
        cells += [_pct(b["success_rate"]), _ci(b["ci95"]), _pct(b["paper_rate"])]
        s = b.get("slip_detector")
        cells += [_recall(s), "-" if not s else str(s["false_alarms"])]
        return "| " + " | ".join(cells) + " |"

    for name, b in table["objects"].items():
        lines.append(row(name, b))
    lines.append(row("**all**", table["overall"]))
    s = table["overall"].get("slip_detector")
    if s:
        lead = s["lead_time_s"]
        lines += [
            "",
            f"Slip detector over {s['trials_scored']} logged trials: recall "
            f"{_recall(s)} true slip episodes ({_pct(s['recall'])}), {s['false_alarms']} false "
            f"alarms ({s['false_alarms_per_trial']:.2f} per trial; "
            f"{s.get('false_alarms_on_minor_slips', 0)} of them at slips under the episode size"
            + (
                f"; {s['false_alarms_in_stable_holds']} of them in {s['stable_holds']} stable holds"
                if s.get("stable_holds")
                else "; no stable hold"
            )
            + "); "
            + (
                f"{s['drops_warned']} of {s['drops']} objects lost after being held were warned, "
                f"lead time median {lead['median']:.2f} s (min {lead['min']:.2f}, "
                f"max {lead['max']:.2f})."
                if lead
                else f"{s['drops']} objects lost after being held, none warned."
            ),
        ]
    checks = table["overall"].get("failure_checks")
    if checks:
        given_up = ", ".join(f"{check} {n}" for check, n in checks.items())
        lines += ["", f"Grasp attempts given up, by the touch check that gave them up: {given_up}."]
    return lines


def summary_markdown(summary: Mapping[str, Any], title: str = "Simulated Table I") -> str:
    """The summary as Markdown: one table per sweep setting (or one for the whole batch)."""
    lines = [f"# {title}", ""]
    settings = summary.get("settings")
    if settings:
        for s in settings:
            lines += [f"## {s['label']}", "", *_table_md(s), ""]
    else:
        lines += [*_table_md(summary), ""]
    lines.append(
        "Success: lifted and still held at the end of the hold, by the simulator's physics. "
        "Paper: the real rig's Table I rates."
    )
    return "\n".join(lines) + "\n"


def write_summary(out_dir: Path, rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    summary = summarise(rows)
    (out_dir / SUMMARY_JSON).write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    (out_dir / SUMMARY_MD).write_text(summary_markdown(summary), encoding="utf-8")
    return summary


__all__ = [
    "ATTEMPTS_FIELD",
    "FAILURES_FIELD",
    "OUTCOMES",
    "PAPER_TABLE_I",
    "RESULTS_FILE",
    "ResultsWriter",
    "read_results",
    "slip_block",
    "summarise",
    "summary_markdown",
    "wilson_interval",
    "write_summary",
]

"""Results and summaries from result lines (no simulation): Wilson interval, Table I, Markdown."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from graspctl.batch.results import (
    PAPER_TABLE_I,
    ResultsWriter,
    read_results,
    summarise,
    summary_markdown,
    wilson_interval,
    write_summary,
)


def test_wilson_interval_reference_values() -> None:
    # The Wilson (1927) score interval at z = 1.96, rounded to 4 places.
    lo, hi = wilson_interval(5, 10)  # type: ignore[misc]
    assert lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(0.7634, abs=1e-4)
    lo, hi = wilson_interval(0, 10)  # type: ignore[misc]
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)  # type: ignore[misc]
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    lo, hi = wilson_interval(81, 263)  # type: ignore[misc]
    assert lo == pytest.approx(0.2553, abs=1e-4) and hi == pytest.approx(0.3662, abs=1e-4)
    assert wilson_interval(0, 0) is None


def test_paper_table_i_is_the_papers_ten_objects() -> None:
    shipped = {p.stem for p in (Path(__file__).parents[2] / "profiles" / "objects").glob("*.yaml")}
    assert set(PAPER_TABLE_I) == shipped
    # the paper's overall 73.5 % is the mean of its Table I rows
    assert sum(PAPER_TABLE_I.values()) / 10 == pytest.approx(0.735)


def _row(obj: str, seed: int, outcome: str, **extra: Any) -> dict[str, Any]:
    return {"rig": "sim", "object": obj, "seed": seed, "set": {}, "max_duration_s": None,
            "outcome": outcome} | extra  # fmt: skip


def _slip(episodes: int, detected: int, fa: int, lead: float | None) -> dict[str, Any]:
    return {"episodes": episodes, "detected": detected, "detections": detected + fa,
            "false_alarms": fa, "drop": lead is not None, "lead_time_s": lead}  # fmt: skip


def test_summary_schema_and_numbers() -> None:
    rows = [
        _row("bottle", 0, "success", slip=_slip(1, 1, 0, None)),
        _row("bottle", 1, "dropped", slip=_slip(2, 1, 3, 0.4)),
        _row("bottle", 2, "success", slip=_slip(0, 0, 1, None)),
        _row("mug", 0, "failed_to_close"),
        _row("mug", 1, "success", slip={"error": "no truth"}),
    ]
    s = summarise(rows)
    assert set(s) == {"overall", "objects"}
    o = s["overall"]
    assert (o["trials"], o["successes"]) == (5, 3) and o["success_rate"] == pytest.approx(0.6)
    assert o["ci95"] == pytest.approx(list(wilson_interval(3, 5)))  # type: ignore[arg-type]
    assert o["paper_rate"] is None  # not the paper's ten objects
    assert o["outcomes"] == {"success": 3, "dropped": 1, "failed_to_close": 1}
    b = s["objects"]["bottle"]
    assert {"trials", "successes", "success_rate", "ci95", "paper_rate"} <= set(b)
    assert (b["trials"], b["successes"], b["paper_rate"]) == (3, 2, 0.85)
    assert s["objects"]["mug"]["paper_rate"] is None
    sd = o["slip_detector"]
    assert (sd["trials_scored"], sd["episodes"], sd["detected"]) == (3, 3, 2)
    assert sd["recall"] == pytest.approx(2 / 3)
    assert (sd["false_alarms"], sd["drops"], sd["drops_warned"]) == (4, 1, 1)
    assert sd["lead_time_s"]["median"] == pytest.approx(0.4)
    assert s["objects"]["mug"]["slip_detector"] is None  # nothing scored
    assert "first_try_rate" not in o  # lines without attempts (an older results file)
    # Older lines carry no stable-hold fields: no stable hold, no rate (never 0 of 0).
    assert (sd["stable_holds"], sd["false_alarms_per_stable_hold"]) == (0, None)
    json.dumps(s)  # the summary is plain JSON


def test_false_alarms_split_into_minor_slips_and_stable_holds() -> None:
    def slip(fa: int, minor: int, stable: int, fa_stable: int) -> dict[str, Any]:
        return _slip(1, 1, fa, None) | {"alarms_on_minor_slips": minor, "stable_holds": stable,
                                         "false_alarms_in_stable_holds": fa_stable}  # fmt: skip

    rows = [
        _row("bottle", 0, "success", slip=slip(3, 2, 0, 0)),
        _row("bottle", 1, "success", slip=slip(1, 0, 1, 1)),
        _row("bottle", 2, "success", slip=slip(0, 0, 2, 0)),
    ]
    sd = summarise(rows)["overall"]["slip_detector"]
    assert sd["false_alarms"] == 4 and sd["false_alarms_on_minor_slips"] == 2
    assert (sd["stable_holds"], sd["false_alarms_in_stable_holds"]) == (3, 1)
    assert sd["false_alarms_per_stable_hold"] == pytest.approx(1 / 3)
    assert (
        "2 of them at slips under the episode size; 1 of them in 3 stable holds"
        in summary_markdown(summarise(rows))
    )


def test_paper_overall_only_over_its_ten_objects() -> None:
    rows = [_row(name, 0, "success") for name in PAPER_TABLE_I]
    assert summarise(rows)["overall"]["paper_rate"] == pytest.approx(0.735)
    assert "| **all** | 10 | 10 | 100 % | 100 % | 72-100 % | 73.5 % |" in summary_markdown(
        summarise([r | {"attempts": 1} for r in rows])
    )
    assert summarise(rows[:9])["overall"]["paper_rate"] is None


def test_failure_checks_counted_per_object_and_overall() -> None:
    nl = {"attempt": 1, "check": "not_lifted", "reason": "r", "action": "retry", "t_s": 3.0}
    nc = {"attempt": 2, "check": "no_contact", "reason": "r", "action": "none", "t_s": 8.0}
    rows = [
        _row("bottle", 0, "success", attempts=1, failures=[]),
        _row("bottle", 1, "dropped", attempts=2, failures=[nl, nc]),
        _row("apple", 0, "success", attempts=2, failures=[nl]),
    ]
    s = summarise(rows)
    assert s["objects"]["bottle"]["failure_checks"] == {"no_contact": 1, "not_lifted": 1}
    assert s["objects"]["apple"]["failure_checks"] == {"not_lifted": 1}
    assert s["overall"]["failure_checks"] == {"no_contact": 1, "not_lifted": 2}
    md = summary_markdown(s)
    assert "gave them up: no_contact 1, not_lifted 2." in md
    # An older results file (lines without failures) has no such field, not a zero count.
    assert "failure_checks" not in summarise([_row("bottle", 0, "success")])["overall"]


def test_first_try_and_with_retry_separately() -> None:
    rows = [
        _row("bottle", 0, "success", attempts=1),
        _row("bottle", 1, "success", attempts=2),
        _row("bottle", 2, "dropped", attempts=2),
        _row("bottle", 3, "success", attempts=1),
    ]
    b = summarise(rows)["objects"]["bottle"]
    assert (b["successes"], b["first_try_successes"]) == (3, 2)
    assert (b["success_rate"], b["first_try_rate"]) == (0.75, 0.5)
    md = summary_markdown(summarise(rows))
    assert "| First try | With retry |" in md
    assert "| bottle | 4 | 3 | 50 % | 75 % |" in md


def test_sweep_settings_each_get_a_table() -> None:
    rows = [
        _row("bottle", 0, "success") | {"set": {"control.slip.threshold": 0.8}},
        _row("bottle", 0, "dropped") | {"set": {"control.slip.threshold": 1.2}},
        _row("bottle", 1, "success") | {"set": {"control.slip.threshold": 1.2}},
    ]
    s = summarise(rows)
    assert [x["set"] for x in s["settings"]] == [
        {"control.slip.threshold": 0.8},
        {"control.slip.threshold": 1.2},
    ]
    assert [x["overall"]["successes"] for x in s["settings"]] == [1, 1]
    assert [x["overall"]["trials"] for x in s["settings"]] == [1, 2]
    assert s["overall"]["trials"] == 3
    md = summary_markdown(s)
    assert "## control.slip.threshold=0.8" in md and "## control.slip.threshold=1.2" in md


def test_markdown_table_rows() -> None:
    rows = [_row("bottle", 0, "success"), _row("bottle", 1, "dropped"), _row("apple", 0, "dropped")]
    md = summary_markdown(summarise(rows))
    lines = md.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| Object"))
    assert lines[header + 1].startswith("|---|")
    assert lines[header + 2] == "| bottle | 2 | 1 | 50 % | 9-91 % | 85 % | - | - |"
    assert lines[header + 3] == "| apple | 1 | 0 | 0 % | 0-79 % | 75 % | - | - |"
    assert lines[header + 4].startswith("| **all** | 3 | 1 | 33.3 % |")


def test_results_file_round_trip_and_torn_line(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    with ResultsWriter(path) as w:
        w.write(_row("bottle", 0, "success"))
        w.write(_row("bottle", 1, "dropped"))
    with path.open("a") as f:
        f.write('{"rig": "sim", "obj')  # a batch killed mid-write
    rows, warnings = read_results(path)
    assert [r["seed"] for r in rows] == [0, 1]
    assert len(warnings) == 1 and "results.jsonl:3" in warnings[0]
    summary = write_summary(tmp_path, rows)
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert (tmp_path / "summary.md").read_text().startswith("# Simulated Table I")
    assert read_results(tmp_path / "missing.jsonl") == ([], [])

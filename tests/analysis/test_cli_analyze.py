"""`graspctl analyze`: option checks, one JSON shape, many logs, plots (through CliRunner)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from graspctl.analysis.analyze import AnalyzeOptions
from graspctl.analysis.report import LogFailure, aggregate, analyze_many
from graspctl.cli import app

runner = CliRunner()


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--window", "nan"], "--window"),
        (["--window", "-0.1"], "--window"),
        (["--window", "1e9"], "--window"),
        (["--window", "abc"], "--window"),
        (["--threshold", "inf"], "--threshold"),
        (["--threshold", "-1"], "--threshold"),
        (["--min-samples", "1"], "--min-samples"),
        (["--min-samples", "2.5"], "--min-samples"),
        (["--slide-mm", "0"], "--slide-mm"),
        (["--slide-mm", "nan"], "--slide-mm"),
    ],
)
def test_bad_numbers_are_one_line_naming_the_option_and_range(
    slip_log: Path, args: list[str], option: str
) -> None:
    r = runner.invoke(app, ["analyze", str(slip_log), *args])
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {option} must be")
    assert "[" in lines[0] or "(" in lines[0]  # the allowed range
    assert args[1] in lines[0]  # what was given, quoted back


def test_plot_extension_and_channel_are_checked(slip_log: Path, tmp_path: Path) -> None:
    r = runner.invoke(app, ["analyze", str(slip_log), "--plot", str(tmp_path / "x.jpg")])
    assert r.exit_code == 2 and ".png, .svg" in r.output and r.output.count("\n") == 1
    r = runner.invoke(app, ["analyze", str(slip_log), "-c", "bogus"])
    assert r.exit_code == 2 and "pdc, electrodes, pac_energy" in r.output
    r = runner.invoke(app, ["analyze", str(slip_log), "--direction", "sideways"])
    assert r.exit_code == 2 and "both, falling, rising" in r.output and r.output.count("\n") == 1


def test_one_json_shape_for_one_and_many_logs_and_failures_do_not_stop_the_rest(
    slip_log: Path, drop_log: Path, tmp_path: Path
) -> None:
    r1 = runner.invoke(app, ["analyze", str(slip_log), "--json"])
    assert r1.exit_code == 0, r1.output
    one = json.loads(r1.stdout)
    bad = tmp_path / "bad.mcap"
    bad.write_text("not a log")
    r = runner.invoke(app, ["analyze", str(slip_log), str(bad), str(drop_log), "--json"])
    assert r.exit_code == 2  # one log could not be read
    many = json.loads(r.stdout)
    assert set(one) == set(many) == {"format", "logs", "failed", "summary"}
    assert [d["path"] for d in many["logs"]] == [str(slip_log), str(drop_log)]
    assert many["failed"] == [{"path": str(bad), "error": many["failed"][0]["error"]}]
    assert "not an MCAP file" in many["failed"][0]["error"]
    assert set(one["logs"][0]) == set(many["logs"][0])
    assert one["logs"][0]["channel_source"] == "profile" and one["logs"][0]["signal_ok"]
    assert f"error: {many['failed'][0]['error']}" in r.stderr


def test_summary_over_logs_scores_the_detector(slip_log: Path, drop_log: Path) -> None:
    seen: list[Path] = []
    res = analyze_many([slip_log, drop_log], AnalyzeOptions(), lambda p, _r: seen.append(p))
    assert seen == [slip_log, drop_log] and not any(isinstance(r, LogFailure) for r in res)
    s = aggregate(res)  # type: ignore[arg-type]
    sc = [r.score for r in res]  # type: ignore[union-attr]
    assert s["logs"] == 2 and s["scored_logs"] == 2
    assert s["true_episodes"] == sum(len(x.episodes) for x in sc if x)
    assert s["recall"] == 1.0 and s["drops"] == 1
    assert s["drop_lead_times_s"] == [pytest.approx(0.5)] and s["drops_alarmed_200ms_before"] == 1
    assert s["verdicts"] == {"success": 1, "dropped": 1}


def test_text_output_names_the_channel_and_its_source(slip_log: Path) -> None:
    r = runner.invoke(app, ["analyze", str(slip_log)], env={"COLUMNS": "160"})
    assert r.exit_code == 0, r.output
    assert "pdc (the log's profile)" in r.output
    assert "threshold 0.5 S/s (the log's profile)" in r.output


@pytest.mark.parametrize("ext", ["png", "svg"])
def test_plot_png_and_svg(slip_log: Path, tmp_path: Path, ext: str) -> None:
    out = tmp_path / f"p.{ext}"
    r = runner.invoke(app, ["analyze", str(slip_log), "--plot", str(out), "--no-replay"])
    assert r.exit_code == 0, r.output
    head = out.read_bytes()[:200]
    assert head.startswith(b"\x89PNG") if ext == "png" else b"<svg" in out.read_bytes()[:2000]


def test_the_plot_has_a_panel_per_finger_with_its_events_and_phases_on_every_panel(
    drop_log: Path,
) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from graspctl.analysis.analyze import analyze_log
    from graspctl.analysis.plot import figure

    a = analyze_log(drop_log, AnalyzeOptions(keep_signals=True))
    fig = figure(a)
    try:
        axes = [ax for ax in fig.axes if ax.get_ylabel() and "slip mm/s" not in ax.get_ylabel()]
        fingers = sorted({f for f, _c in a.slopes})
        titles = [ax.get_title(loc="left") for ax in axes]
        for f in fingers:  # events are counted per finger, in that finger's own panel
            n = sum(1 for e in a.slip_events() if e.finger == f)
            assert f"{f}: {n} slip event(s)" in titles
        names = [p.phase for p in a.phases.phases]
        for ax in axes:
            labels = {t.get_text().strip() for t in ax.texts}
            assert set(names) <= labels, ax.get_ylabel()
        legend = [t.get_text() for t in axes[1].get_legend().get_texts()]
        assert any("threshold 0.5 S/s" in x for x in legend)
        assert "slip event (window)" in legend and any("truth" in x for x in legend)
        assert "PDC_tare" in axes[0].get_title(loc="left")  # what "normalised" means
        assert any("object height" in t.get_text() for t in axes[-1].get_legend().get_texts())
    finally:
        plt.close(fig)

"""Crash-truncated logs, recover, bad files, and the CLI through typer's CliRunner."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from typer.testing import CliRunner

from graspctl.analysis.analyze import analyze_log
from graspctl.cli import app
from graspctl.errors import RecordingError
from graspctl.recording import synth
from graspctl.recording.reader import open_log
from graspctl.recording.recover import recover

runner = CliRunner()


@pytest.fixture(scope="module")
def log4(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("t") / "four.mcap"
    synth.write_log(p, synth.Scenario(duration_s=4.0, slips=(synth.SlipEpisode(3.0, 3.3),)))
    return p


def _cuts(size: int) -> list[int]:
    return [
        9,
        40,
        700,
        3000,
        size // 4,
        size // 2,
        (3 * size) // 4,
        size - 200,
        size - 30,
        size - 1,
    ]


def test_truncated_at_many_offsets_is_analysed_without_a_traceback(
    log4: Path, tmp_path: Path
) -> None:
    data = log4.read_bytes()
    seen_chunks = []
    for cut in _cuts(len(data)):
        p = tmp_path / f"cut{cut}.mcap"
        p.write_bytes(data[:cut])
        try:
            a = analyze_log(p)
        except RecordingError as e:  # cut inside the metadata: not readable as a graspctl log
            assert "\n" not in str(e) and str(p) in str(e)
            assert cut < 3000
            continue
        assert a.truncated
        assert any("truncated" in w for w in a.warnings)
        with open_log(p) as log:
            seen_chunks.append(log.chunk_count)
            n_msgs = sum(log.message_counts().values())
        # recover gives a valid file that mcap's own reader indexes, with the same messages
        out = tmp_path / f"cut{cut}.rec.mcap"
        info = recover(p, out)
        with open(out, "rb") as f:
            r = make_reader(f)
            summary = r.get_summary()
            assert summary is not None
            assert summary.statistics.message_count == n_msgs == info["messages"]
            assert sum(1 for _ in r.iter_messages()) == n_msgs
        again = analyze_log(out)
        assert not again.truncated
    assert seen_chunks == sorted(seen_chunks) and seen_chunks[-1] >= 3


def test_not_mcap_and_not_graspctl_are_one_line_errors(tmp_path: Path) -> None:
    txt = tmp_path / "notes.mcap"
    txt.write_text("hello\n")
    foreign = tmp_path / "foreign.mcap"
    with open(foreign, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        ch = w.register_channel("/x", "json", sid)
        w.add_message(ch, 1, b"{}", 1)
        w.finish()
    for p, msg in (
        (txt, "not an MCAP file"),
        (foreign, "not a graspctl log"),
        (tmp_path / "missing.mcap", "cannot read"),
    ):
        with pytest.raises(RecordingError) as e:
            open_log(p)
        assert msg in str(e.value) and str(p) in str(e.value) and "\n" not in str(e.value)
        r = runner.invoke(app, ["analyze", str(p)])
        assert r.exit_code != 0
        assert r.output.strip().count("\n") == 0 and msg in r.output


def test_cli_analyze_tables_json_and_summary(log4: Path, tmp_path: Path) -> None:
    r = runner.invoke(app, ["analyze", str(log4)])
    assert r.exit_code == 0, r.output
    assert "slip events" in r.output and "AGREES" in r.output
    r = runner.invoke(app, ["analyze", str(log4), "--json", "--window", "0.05",
                            "--channel", "pdc", "--channel", "electrodes"])  # fmt: skip
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["format"] == "graspctl.analyze/1" and len(doc["logs"]) == 1
    d = doc["logs"][0]
    assert d["window_s"] == 0.05 and set(d["slopes"]["ff"]) == {"pdc", "electrodes"}
    assert d["replay"]["agrees"] and d["verdict"] == "success"
    other = tmp_path / "b.mcap"
    other.write_bytes(log4.read_bytes()[: len(log4.read_bytes()) // 2])
    r = runner.invoke(app, ["analyze", str(log4), str(other)])
    assert r.exit_code == 0, r.output
    assert "2 logs" in r.output and "warning" in r.output
    r = runner.invoke(app, ["analyze", str(log4), str(other), "--json"])
    logs = json.loads(r.stdout)["logs"]  # the same shape as for one log
    assert [x["path"] for x in logs] == [str(log4), str(other)]
    assert logs[1]["truncated"] and not logs[0]["truncated"]


def test_cli_recover_and_plot(log4: Path, tmp_path: Path) -> None:
    cut = tmp_path / "crash.mcap"
    cut.write_bytes(log4.read_bytes()[:-5000])
    r = runner.invoke(app, ["recover", str(cut), "-o", str(tmp_path / "ok.mcap")])
    assert r.exit_code == 0, r.output
    assert "chunk(s)" in r.output
    with open(tmp_path / "ok.mcap", "rb") as f:
        assert make_reader(f).get_summary() is not None
    r = runner.invoke(app, ["recover", str(tmp_path / "nope.mcap")])
    assert r.exit_code != 0 and "nope.mcap" in r.output
    png = tmp_path / "p.png"
    r = runner.invoke(app, ["analyze", str(log4), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:4] == b"\x89PNG"
    r = runner.invoke(app, ["analyze", str(log4), "--channel", "bogus"])
    assert r.exit_code != 0 and "bogus" in r.output

"""Regression tests for the log-input audit: import of CSVs (rates, long cells, times out of
range, a byte-order mark), outputs that must never destroy the input or a previous file
(recover, import --force), pipes and devices, and truncated logs. Each bad input is one line
naming the file and exit 2; small files only, built in tmp_path from the golden log."""

from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.frames import BioTacFrame
from graspctl.importers.model import ImportedLog, rate_range
from graspctl.recording import open_log

runner = CliRunner()
GOLDEN = Path(__file__).resolve().parents[1] / "recording" / "golden" / "trial_v2.mcap"
"""A format-2 log: its MCAP log times are wall clock (trial time + trial_start_unix_ns)."""
OK_CSV = "time_s,pdc,pac1,pac2\n0,1,1,2\n0.01,2,1,2\n"


def _invoke(args: list[str]) -> Any:
    # A numpy warning printed on the way to an error is a defect too: make it an exception.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return runner.invoke(app, args)


def _one_line_error(r: Any, *must: str) -> str:
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    err: str = r.stderr.strip()
    assert len(err.splitlines()) == 1, err
    for m in must:
        assert m in err, (m, err)
    return err


def _csv(tmp_path: Path, text: str, name: str = "in.csv") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _no_temporaries(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if p.name.endswith(".part")]


# ------------------------------------------------------------------------ 1: rates ---


@pytest.mark.parametrize("option", ["--rate", "--pac-rate"])
def test_rate_below_the_lower_bound_is_refused(tmp_path: Path, option: str) -> None:
    src = _csv(tmp_path, OK_CSV)
    r = _invoke(["import", str(src), option, "1e-300", "-o", str(tmp_path / "o.mcap")])
    _one_line_error(r, option, "1e-300", "0.001")
    assert not (tmp_path / "o.mcap").exists()


def test_help_states_the_rate_range() -> None:
    r = runner.invoke(app, ["import", "--help"], env={"COLUMNS": "300", "TERM": "dumb"})
    assert r.exit_code == 0
    assert " ".join(r.output.split()).count(rate_range()) == 2, r.output


@pytest.mark.parametrize("rate", ["1e-300", "1e300"])
def test_rate_line_of_the_file_is_checked_as_the_option(tmp_path: Path, rate: str) -> None:
    src = _csv(tmp_path, f"# rate_hz: {rate}\npdc\n1\n2\n")
    r = _invoke(["import", str(src), "-o", str(tmp_path / "o.mcap")])
    _one_line_error(r, f"{src}:1:", "rate_hz", rate, "0.001")
    assert not (tmp_path / "o.mcap").exists()


# ------------------------------------------------------------------- 2: long cells ---


@pytest.mark.parametrize(
    ("text", "line"),
    [("time_s,pdc\n0," + "1" * 1_000_000 + "\n", 2), ("time_s," + "p" * 200_000 + "\n", 1)],
    ids=["data row", "header row"],
)
def test_overlong_cell_is_one_line_naming_the_row(tmp_path: Path, text: str, line: int) -> None:
    src = _csv(tmp_path, text)
    r = _invoke(["import", str(src), "-o", str(tmp_path / "o.mcap")])
    _one_line_error(r, f"{src}:{line}:", "131072")


# -------------------------------------------------------------- 3: times in range ---


@pytest.mark.parametrize(
    ("column", "value"), [("time_s", "1e300"), ("stamp_ns", "1e20"), ("time_s", "-1e300")]
)
def test_time_out_of_range_is_named_without_warnings(
    tmp_path: Path, column: str, value: str
) -> None:
    src = _csv(tmp_path, f"{column},pdc\n0,1\n{value},2\n")
    r = _invoke(["import", str(src), "-o", str(tmp_path / "o.mcap")])
    err = _one_line_error(r, f"{src}:3:", repr(column), repr(value), "out of range", "allowed")
    assert "must increase" not in err and "Warning" not in r.output


# -------------------------------------------------------------------------- 4: BOM ---


def test_csv_with_a_byte_order_mark_imports(tmp_path: Path) -> None:
    src = tmp_path / "bom.csv"
    src.write_bytes(b"\xef\xbb\xbf# rate_hz: 100\ntime_s,pdc\n0,1\n0.01,2\n")
    out = tmp_path / "bom.mcap"
    r = _invoke(["import", str(src), "-o", str(out)])
    assert r.exit_code == 0, r.output
    with open_log(out) as log:
        assert log.biotac("ff").pdc.tolist() == [1, 2]


# ------------------------------------------------------------- 5: recover outputs ---


def _half_log(tmp_path: Path) -> Path:
    data = GOLDEN.read_bytes()
    p = tmp_path / "half.mcap"
    p.write_bytes(data[: len(data) * 3 // 4])
    return p


def test_recover_refuses_a_hard_link_of_its_input(tmp_path: Path) -> None:
    src = _half_log(tmp_path)
    before = src.read_bytes()
    link = tmp_path / "link.mcap"
    os.link(src, link)
    for extra in ([], ["--force"]):
        r = _invoke(["recover", str(src), "-o", str(link), *extra])
        _one_line_error(r, str(link), "input")
        assert src.read_bytes() == before


def test_recover_refuses_an_existing_output_without_force(tmp_path: Path) -> None:
    src = _half_log(tmp_path)
    out = tmp_path / "out.mcap"
    out.write_text("keep me\n")
    r = _invoke(["recover", str(src), "-o", str(out)])
    _one_line_error(r, str(out), "exists", "--force")
    assert out.read_text() == "keep me\n"
    r = _invoke(["recover", str(src), "-o", str(out), "--force"])
    assert r.exit_code == 0, r.output
    with open_log(out) as log:
        assert not log.truncated
    _no_temporaries(tmp_path)


def test_failed_recover_leaves_the_old_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from graspctl.errors import RecordingError
    from graspctl.recording import recover as rec

    def half_written(log: Any, src: Path, tmp: Path, dst: Path) -> dict[str, object]:
        tmp.write_bytes(b"half a log")
        raise RecordingError(f"{dst}: cannot write: No space left on device")

    monkeypatch.setattr(rec, "_recover", half_written)
    src = _half_log(tmp_path)
    out = tmp_path / "out.mcap"
    out.write_text("keep me\n")
    r = _invoke(["recover", str(src), "-o", str(out), "--force"])
    _one_line_error(r, str(out), "No space")
    assert out.read_text() == "keep me\n"
    _no_temporaries(tmp_path)


# -------------------------------------------------------------- 6: import outputs ---


def test_failed_import_keeps_the_previous_output_and_leaves_no_stub(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import numpy as np

    import graspctl.importers.csv_biotac as csv_mod

    src = _csv(tmp_path, OK_CSV)
    good = tmp_path / "good.mcap"
    assert _invoke(["import", str(src), "-o", str(good)]).exit_code == 0
    before = good.read_bytes()

    def unwritable(path: Path, **_kw: Any) -> ImportedLog:
        # A source that reads but whose log cannot be written (a stamp before the start).
        imp = ImportedLog("csv", path)
        none = np.zeros(0, np.int32)
        imp.biotac.append(BioTacFrame("ff", -1, 1, 2, 3, none, none, -1, 1.0))
        imp.channels["ff"] = dict.fromkeys(("pdc", "tdc", "tac", "electrodes", "pac"), True)
        return imp

    monkeypatch.setattr(csv_mod, "read_csv", unwritable)
    r = _invoke(["import", "--force", str(src), "-o", str(good)])
    err = _one_line_error(r, str(good), "negative timestamp")
    assert ".part" not in err  # named as the user's file, not the temporary one
    assert good.read_bytes() == before
    fresh = tmp_path / "fresh.mcap"
    r = _invoke(["import", str(src), "-o", str(fresh)])
    _one_line_error(r, str(fresh))
    assert not fresh.exists()  # no stub that a rerun would refuse as "exists"
    _no_temporaries(tmp_path)


def test_import_refuses_a_hard_link_of_its_source(tmp_path: Path) -> None:
    src = _csv(tmp_path, OK_CSV)
    link = tmp_path / "link.csv"
    os.link(src, link)
    r = _invoke(["import", "--force", str(src), "-o", str(link)])
    _one_line_error(r, str(link), "is the input")
    assert src.read_text() == OK_CSV


# ------------------------------------------------------------ 7: pipes and devices ---


def _limit_memory() -> None:  # /dev/zero read whole would pass this at once
    resource.setrlimit(resource.RLIMIT_AS, (1536 << 20, 1536 << 20))


def _graspctl(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    # A child with a timeout: without the check, a FIFO blocks the open for ever.
    return subprocess.run(
        [sys.executable, "-m", "graspctl", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=cwd,
        preexec_fn=_limit_memory,
    )


@pytest.mark.parametrize(
    "args",
    [
        ["analyze", "p.mcap"],
        ["recover", "p.mcap", "-o", "r.mcap"],
        ["import", "p.mcap", "-o", "i.mcap"],
        ["import", "p.csv", "-o", "i.mcap"],
        ["import", "/dev/zero", "--rate", "10", "-o", "z.mcap"],
    ],
    ids=lambda a: " ".join(a[:2]),
)
def test_pipes_and_devices_are_refused_at_once(tmp_path: Path, args: list[str]) -> None:
    os.mkfifo(tmp_path / "p.mcap")
    os.mkfifo(tmp_path / "p.csv")
    r = _graspctl(*args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "not a regular file" in lines[0] and args[1] in lines[0], r.stderr
    assert not [p for p in ("r.mcap", "i.mcap", "z.mcap") if (tmp_path / p).exists()]


@pytest.mark.parametrize(
    "args",
    [
        ["import", "in.csv", "--force", "-o", "p.mcap"],
        ["recover", "half.mcap", "--force", "-o", "p.mcap"],
    ],
    ids=["import", "recover"],
)
def test_pipe_as_output_is_refused(tmp_path: Path, args: list[str]) -> None:
    os.mkfifo(tmp_path / "p.mcap")
    _csv(tmp_path, OK_CSV)
    _half_log(tmp_path)
    r = _graspctl(*args, cwd=tmp_path)  # writing to a FIFO nobody reads blocks for ever
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "p.mcap: not a regular file" in lines[0], r.stderr


# ----------------------------------------------------------------- 8: truncated logs ---


@pytest.mark.parametrize("size", [10, 100, 500])  # the golden log's metadata ends at ~545
@pytest.mark.parametrize("command", ["analyze", "recover"])
def test_truncated_logs_are_called_truncated(tmp_path: Path, size: int, command: str) -> None:
    p = tmp_path / f"cut{size}.mcap"
    p.write_bytes(GOLDEN.read_bytes()[:size])
    r = _invoke(
        [command, str(p)] + (["-o", str(tmp_path / "r.mcap")] if command == "recover" else [])
    )
    err = _one_line_error(r, str(p), "truncated")
    assert "not a graspctl log" not in err and "ROS 2 bag" not in err
    if command == "recover":
        assert "nothing to recover" in err
        assert not (tmp_path / "r.mcap").exists()


def _t_values(text: str) -> list[float]:
    return [float(v) for v in re.findall(r"up to t = ([0-9.]+) s", text)]


def test_times_count_from_the_log_start(tmp_path: Path) -> None:
    src = _half_log(tmp_path)
    with open_log(GOLDEN) as log:
        end_s = log.time_range_ns[1] / 1e9
        assert log.start_unix_ns > 10**18  # wall-clock log times: the case that went wrong
    r = _invoke(["recover", str(src), "-o", str(tmp_path / "r.mcap")])
    assert r.exit_code == 0, r.output
    got = _t_values(r.stdout) + _t_values(r.stderr)
    assert len(got) == 2 and all(0 < t <= end_s + 1e-9 for t in got), r.output
    assert "from the log's start" in r.stdout
    r = _invoke(["analyze", str(src), "--no-replay"])
    assert r.exit_code == 0, r.output
    got = _t_values(" ".join(r.output.split()))
    assert got and all(0 < t <= end_s + 1e-9 for t in got), r.output

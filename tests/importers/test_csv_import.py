"""CSVs of BioTac channels -> graspctl import -> open_log and analyze; bad CSVs are one line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.frames import SHADOW_ABSENT_PDC
from graspctl.recording import open_log

from . import synthetic as syn

runner = CliRunner()


def write_csv(
    path: Path,
    *,
    pdc: bool = True,
    electrodes: bool = True,
    time_col: bool = False,
    rate_line: bool = True,
    prefix: str = "",
    slip: bool = True,
) -> None:
    p = syn.pdc_counts(slip)
    e = syn.electrodes(p)
    cols: list[str] = []
    data: list[np.ndarray] = []
    if time_col:
        cols.append("time_s")
        data.append(np.arange(len(p)) / syn.RATE_HZ)
    if pdc:
        cols.append(prefix + "pdc")
        data.append(p)
    if electrodes:
        cols += [f"{prefix}e{k}" for k in range(1, 25)]
        data += [e[:, k] for k in range(24)]
    lines = ["# a BioTac SP exported from the lab's logger"]
    if rate_line:
        lines.append(f"# rate_hz: {syn.RATE_HZ:g}")
    lines.append(",".join(cols))
    for r in range(len(p)):
        lines.append(",".join(f"{d[r]:.2f}" if c == "time_s" else str(int(d[r]))
                              for c, d in zip(cols, data, strict=True)))  # fmt: skip
    path.write_text("\n".join(lines) + "\n")


def _run(args: list[str]) -> Any:
    return runner.invoke(app, ["import", *args])


def _analyze(log: Path, *extra: str) -> dict[str, Any]:
    r = runner.invoke(app, ["analyze", str(log), "--json", *extra])
    assert r.exit_code == 0, r.output
    entry: dict[str, Any] = json.loads(r.stdout)["logs"][0]
    return entry


def test_electrodes_only_csv_marks_pdc_absent_not_the_finger(tmp_path: Path) -> None:
    src = tmp_path / "electrodes.csv"
    write_csv(src, pdc=False, prefix="th_")
    r = _run([str(src), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["frames"] == {"th": 400}
    assert res["channels"]["th"] == {
        "pdc": False, "tdc": False, "tac": False, "electrodes": True, "pac": False
    }  # fmt: skip
    assert res["source_info"]["rate_source"] == "file"
    log = src.with_suffix(".mcap")
    with open_log(log) as lg:
        s = lg.biotac("th")
        assert np.all(s.pdc == SHADOW_ABSENT_PDC)  # the absent marker, not a stand-in count
        np.testing.assert_array_equal(s.electrodes, syn.electrodes(syn.pdc_counts()))
        assert s.pac.size == 0
        assert lg.metadata["biotac_channels"]["th"]["electrodes"] is True
    el = _analyze(log, "-c", "electrodes")
    th = el["slopes"]["th"]["electrodes"]
    assert th["signal"] == "ok"
    assert th["events"]
    assert all(abs(e["window_start_ns"] / 1e9 - syn.SLIP_S) < 0.3 for e in th["events"])
    # PDC is reported absent for this finger, naming the channel, never "0 events" silently
    pd = _analyze(log)
    assert pd["slopes"]["th"]["pdc"]["signal"] == "absent"
    assert not pd["signal_ok"]


def test_time_column_gives_the_stamps(tmp_path: Path) -> None:
    src = tmp_path / "timed.csv"
    write_csv(src, electrodes=False, time_col=True, rate_line=False, slip=False)
    r = _run([str(src), "--json", "--finger", "mf"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["source_info"]["rate_source"] == "time column"
    assert res["source_info"]["rate_hz"] == pytest.approx(100.0)
    assert res["channels"]["mf"]["electrodes"] is False
    with open_log(src.with_suffix(".mcap")) as lg:
        s = lg.biotac("mf")
        assert s.stamp_ns[-1] == 3_990_000_000
        assert s.electrodes.shape == (400, 0)
    calm = _analyze(src.with_suffix(".mcap"))
    assert calm["slopes"]["mf"]["pdc"]["signal"] == "ok"
    assert calm["n_slip_events"] == 0


def test_headerless_csv_with_columns_and_rate(tmp_path: Path) -> None:
    src = tmp_path / "raw.csv"
    p = syn.pdc_counts()
    src.write_text("".join(f"{v},{2500}\n" for v in p))
    r = _run([str(src), "--columns", "pdc,tdc", "--rate", "100", "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["source_info"]["rate_source"] == "option"
    assert res["channels"]["ff"]["tdc"] is True and res["channels"]["ff"]["tac"] is False
    a = _analyze(src.with_suffix(".mcap"))
    assert a["slopes"]["ff"]["pdc"]["events"]


@pytest.mark.parametrize(
    ("text", "args", "must_name"),
    [
        ("pdc,pressure\n1,2\n", ["--rate", "100"], ["'pressure'", "allowed", "e1..e24"]),
        ("pdc,e1\n2540,3000\n", ["--rate", "100"], ["e2", "24"]),
        ("pdc\n2540\nabc\n", ["--rate", "100"], [":3:", "'pdc'", "'abc'", "not an integer"]),
        ("pdc\n2540\n\n2540.5\n", ["--rate", "100"], ["'2540.5'"]),
        ("pdc\n2540\n70000\n", ["--rate", "100"], [":3:", "'70000'", "int16"]),
        ("pdc\n2540\n2541\n", [], ["rate", "--rate", "time_s"]),
        ("pdc,ff_pdc\n1,2\n", ["--rate", "100"], ["same channel"]),
        ("pdc\n1\n", ["--rate", "-5"], ["--rate", "positive"]),
        ("pdc\n1\n", ["--finger", "xx", "--rate", "10"], ["'xx'", "ff, mf"]),
        ("time_s,pdc\n0,1\n0,2\n", [], ["increase"]),
        ("pdc,tdc\n1\n", ["--rate", "10"], [":2:", "1 values"]),
        ("", [], ["empty"]),
    ],
)
def test_bad_csv_is_one_line_exit_2(
    tmp_path: Path, text: str, args: list[str], must_name: list[str]
) -> None:
    src = tmp_path / "bad.csv"
    src.write_text(text)
    r = _run([str(src), *args])
    assert r.exit_code == 2, r.output
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in r.output
    assert str(src) in err or "--" in err
    for m in must_name:
        assert m in err, (m, err)
    assert not src.with_suffix(".mcap").exists()


def test_missing_file_and_bad_format(tmp_path: Path) -> None:
    r = _run([str(tmp_path / "nope.csv")])
    assert r.exit_code == 2 and "no such file" in r.stderr
    src = tmp_path / "a.csv"
    write_csv(src)
    r = _run([str(src), "--format", "hdf5"])
    assert r.exit_code == 2 and "bag, rosbag2, csv" in r.stderr


def test_rig_profile_is_stored_and_used_by_analyze(tmp_path: Path) -> None:
    src = tmp_path / "rig.csv"
    write_csv(src, electrodes=False)
    r = _run([str(src), "--rig", "shadow", "--object", "mug", "--json"])
    assert r.exit_code == 0, r.output
    with open_log(src.with_suffix(".mcap")) as lg:
        assert lg.metadata["profile"]["name"] == "shadow"
        assert lg.metadata["object"] == "mug"
    a = _analyze(src.with_suffix(".mcap"))
    assert a["threshold_source"] == "profile" and a["object"] == "mug"
    r = _run([str(src), "--rig", "no-such-rig", "--force"])
    assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1


def test_readers_report_progress_to_the_end(tmp_path: Path) -> None:
    from graspctl.importers.csv_biotac import read_csv
    from graspctl.importers.model import write_log

    src = tmp_path / "p.csv"
    write_csv(src)
    seen: list[tuple[int, int]] = []
    imp = read_csv(src, progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == seen[-1][1] == src.stat().st_size
    written: list[tuple[int, int]] = []
    write_log(imp, tmp_path / "p.mcap", progress=lambda d, t: written.append((d, t)))
    assert written[-1] == (400, 400)
    assert all(a[0] <= b[0] for a, b in zip(written, written[1:], strict=False))


def test_pac_columns_are_the_frames_samples(tmp_path: Path) -> None:
    src = tmp_path / "pac.csv"
    p = syn.pdc_counts()
    pac = syn.pac_samples(len(p), k=4)
    rows = [",".join(str(v) for v in (p[i], *pac[i])) for i in range(len(p))]
    src.write_text("# rate_hz=100\nrf_pdc,rf_pac1,rf_pac2,rf_pac3,rf_pac4\n" + "\n".join(rows))
    r = _run([str(src), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["channels"]["rf"]["pac"] is True
    with open_log(src.with_suffix(".mcap")) as lg:
        s = lg.biotac("rf")
        np.testing.assert_array_equal(s.pac, pac.reshape(-1))
        assert s.pac_rate_hz[0] == 400.0  # 4 samples a frame at 100 Hz
        assert s.pac_stamp_ns[3] == s.stamp_ns[0]  # the last sample at the frame stamp
    a = _analyze(src.with_suffix(".mcap"), "-c", "pac_energy", "--threshold", "1000")
    assert a["slopes"]["rf"]["pac_energy"]["signal"] == "ok"

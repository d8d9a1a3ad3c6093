"""`graspctl batch` end to end on small batches: 1 worker, 2 workers and Ray give the same
results; --out-dir's files; --resume; a --set sweep; Ctrl-C keeps what finished.

Trials are capped at a short simulated time (``--max-duration``): long enough to reach the
fingers' contact phase, so the comparison covers physics, sensors and controller, and short
enough for a handful of trials on a loaded 2-core machine.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from graspctl.cli import app

runner = CliRunner()
SMALL = ["--objects", "bottle,apple", "--seeds", "11-12", "--max-duration", "1.5"]
TIMING = {"wall_s"}  # the only field allowed to differ between runs of the same trials


def _batch(*args: str) -> Any:
    r = runner.invoke(app, ["batch", *args])
    assert r.exit_code == 0, r.output
    return r


def _lines(out: Path) -> list[dict[str, Any]]:
    return [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]


def _comparable(rows: list[dict[str, Any]]) -> dict[tuple[str, int], dict[str, Any]]:
    return {(r["object"], r["seed"]): {k: v for k, v in r.items() if k not in TIMING} for r in rows}


def _same(got: list[dict[str, Any]], ref: list[dict[str, Any]]) -> None:
    """Equal trial by trial and field by field (the assertion names what differs)."""
    a, b = _comparable(got), _comparable(ref)
    assert sorted(a) == sorted(b)
    diffs = {(t, k): (a[t].get(k), b[t].get(k)) for t in a for k in a[t].keys() | b[t].keys()
             if a[t].get(k) != b[t].get(k)}  # fmt: skip
    assert not diffs, diffs


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("batch") / "w1"
    _batch(*SMALL, "--workers", "1", "--out-dir", str(out))
    return out


def test_out_dir_files_and_summary_schema(one_worker: Path) -> None:
    rows = _lines(one_worker)
    assert sorted((r["object"], r["seed"]) for r in rows) == [
        ("apple", 11), ("apple", 12), ("bottle", 11), ("bottle", 12),
    ]  # fmt: skip
    for r in rows:  # one log per trial, named in its line, scored against the truth
        assert (one_worker / r["log"]).is_file()
        assert r["max_duration_s"] == 1.5 and r["ticks"] > 100
        assert set(r["slip"]) >= {"episodes", "detected", "false_alarms", "lead_time_s"}
    s = json.loads((one_worker / "summary.json").read_text())
    assert set(s["overall"]) >= {"trials", "successes", "success_rate"}
    assert s["overall"]["trials"] == 4
    assert s["overall"]["successes"] == sum(r["outcome"] == "success" for r in rows)
    for name, paper in (("bottle", 0.85), ("apple", 0.75)):
        o = s["objects"][name]
        assert set(o) >= {"trials", "successes", "success_rate", "ci95", "paper_rate"}
        assert o["trials"] == 2 and o["paper_rate"] == paper
        lo, hi = o["ci95"]
        assert 0 <= lo <= o["success_rate"] <= hi <= 1
        assert "first_try_rate" in o  # trial lines carry their attempts
    assert s["overall"]["slip_detector"]["trials_scored"] == 4
    md = (one_worker / "summary.md").read_text()
    assert "| bottle | 2 |" in md and "| apple | 2 |" in md and "| **all** | 4 |" in md


def test_two_workers_give_the_same_results(one_worker: Path, tmp_path: Path) -> None:
    out = tmp_path / "w2"
    _batch(*SMALL, "--workers", "2", "--out-dir", str(out))
    _same(_lines(out), _lines(one_worker))
    assert (
        json.loads((out / "summary.json").read_text())["objects"]
        == json.loads((one_worker / "summary.json").read_text())["objects"]
    )


def test_ray_local_cluster_gives_the_same_results(one_worker: Path, tmp_path: Path) -> None:
    if os.environ.get("CI") != "true":
        pytest.importorskip("ray", reason="the optional extra 'ray' is not installed")
    out = tmp_path / "ray"
    _batch(*SMALL, "--ray", "local", "--workers", "2", "--out-dir", str(out))
    rows = _lines(out)
    _same(rows, _lines(one_worker))
    from graspctl.recording.reader import open_log

    for r in rows:  # logs came back from the tasks into the output folder, whole
        with open_log(out / r["log"]) as got, open_log(one_worker / r["log"]) as ref:
            assert not got.truncated
            assert got.message_counts() == ref.message_counts()
            assert got.metadata["seed"] == r["seed"] and got.metadata["object"] == r["object"]


def test_resume_skips_what_is_done(one_worker: Path, tmp_path: Path) -> None:
    out = tmp_path / "resumed"
    shutil.copytree(one_worker, out)
    lines = (out / "results.jsonl").read_text().splitlines()
    dropped = json.loads(lines[1])
    (out / "results.jsonl").write_text("\n".join([lines[0], *lines[2:]]) + "\n")
    (out / dropped["log"]).unlink()
    r = runner.invoke(app, ["batch", *SMALL, "--workers", "1", "--out-dir", str(out)])
    assert r.exit_code == 2 and "pass --resume" in r.output  # never silently mixed
    r = _batch(*SMALL, "--workers", "1", "--out-dir", str(out), "--resume")
    assert "3 of 4 trials already done" in r.output
    after = (out / "results.jsonl").read_text().splitlines()
    assert after[:3] == [lines[0], *lines[2:]]  # the done ones untouched, not rerun
    assert len(after) == 4
    _same([json.loads(after[3])], [dropped])
    assert (out / dropped["log"]).is_file()
    assert json.loads((out / "summary.json").read_text())["overall"]["trials"] == 4
    r = _batch(*SMALL, "--workers", "1", "--out-dir", str(out), "--resume")
    assert "4 of 4 trials already done" in r.output
    assert len((out / "results.jsonl").read_text().splitlines()) == 4


def test_set_sweep_runs_the_grid(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    args = ["--objects", "bottle", "--seeds", "11", "--max-duration", "0.8", "--workers", "1"]
    _batch(*args, "--set", "control.settle_s=0.2,0.4", "--set", "control.tare.samples=20,40",
           "--out-dir", str(out))  # fmt: skip
    rows = _lines(out)
    assert [r["set"] for r in rows] == [
        {"control.settle_s": s, "control.tare.samples": n} for s in (0.2, 0.4) for n in (20, 40)
    ]
    for r in rows:
        # the setting reached the trial: the tare starts when the settle ends
        tare = next(p["start_s"] for p in r["phases"] if p["phase"] == "tare")
        assert tare == pytest.approx(r["set"]["control.settle_s"], abs=0.011)
        assert (out / r["log"]).is_file() and Path(r["log"]).parent.name.startswith(
            "control.settle_s="
        )
    s = json.loads((out / "summary.json").read_text())
    assert [x["set"] for x in s["settings"]] == [r["set"] for r in rows]
    assert all(x["objects"]["bottle"]["trials"] == 1 for x in s["settings"])
    r = runner.invoke(app, ["batch", *args, "--set", "control.slip.threshold=-1"])
    assert r.exit_code == 2
    assert "--set: control.slip.threshold: -1" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize(
    ("option", "obj", "auto_ran", "forced", "bad"),
    [("approach", "tuna_can", "top", "side", "diagonal"), ("grip", "softball", "tips", "wrap", "fist")],
)  # fmt: skip
def test_a_forced_choice_is_the_trials_and_part_of_what_resume_matches(
    tmp_path: Path, option: str, obj: str, auto_ran: str, forced: str, bad: str
) -> None:
    """--approach and --grip: auto picks by size class; a forced one is its own trial (a new
    line and log, not one --resume skips); each line says what was asked and what ran."""
    out = tmp_path / option
    args = ["--objects", obj, "--seeds", "3", "--max-duration", "0.6", "--workers", "1",
            "--out-dir", str(out)]  # fmt: skip
    _batch(*args)
    _batch(*args, f"--{option}", forced, "--resume")  # a new trial, not one already done
    rows = _lines(out)
    assert [(r[f"{option}_option"], r[option]) for r in rows] == [
        ("auto", auto_ran),
        (forced, forced),
    ]
    assert len({r["log"] for r in rows}) == 2 and all((out / r["log"]).is_file() for r in rows)
    r = _batch(*args, f"--{option}", forced, "--resume")
    assert "1 of 1 trials already done" in r.output
    r = runner.invoke(app, ["batch", "--objects", obj, f"--{option}", bad])
    assert r.exit_code == 2 and "Traceback" not in r.output


def test_grip_tips_on_a_hand_without_tip_stops_is_one_line_before_any_trial(
    tmp_path: Path,
) -> None:
    sim = (Path(__file__).resolve().parents[2] / "profiles" / "rigs" / "sim.yaml").read_text()
    kept = [x for x in sim.splitlines() if not x.lstrip().startswith("tips_tip_stop:")]
    assert len(kept) == len(sim.splitlines()) - 1
    (tmp_path / "sim_wrap_only.yaml").write_text("\n".join(kept) + "\n")
    r = runner.invoke(app, ["batch", "--rig", str(tmp_path / "sim_wrap_only.yaml"), "--objects",
                            "softball", "--seeds", "3", "--workers", "1", "--grip", "tips"])  # fmt: skip
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "hand.tips_tip_stop: not set" in r.output


def test_ctrl_c_stops_all_workers_and_keeps_what_finished(tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "graspctl", "batch", "--objects", "bottle,apple",
           "--seeds", "11-13", "--max-duration", "3", "--workers", "2", "--out-dir", str(out)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 300
        results = out / "results.jsonl"
        while not (results.is_file() and results.read_text().count("\n") >= 1):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no trial finished in time"
            time.sleep(0.1)
        # SIGINT to the batch process only: it must relay the stop to its workers itself
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    rows = _lines(out)
    assert 1 <= len(rows) < 6
    logs = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.mcap"))
    assert logs == sorted(r["log"] for r in rows)  # interrupted trials leave no half log
    assert json.loads((out / "summary.json").read_text())["overall"]["trials"] == len(rows)


@pytest.mark.slow
def test_all_objects_local_and_ray_auto_agree(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The issue's acceptance run: all ten objects, seeds 11-12, full trials, local vs Ray."""
    if os.environ.get("CI") != "true":
        pytest.importorskip("ray", reason="the optional extra 'ray' is not installed")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    local, ray = tmp_path / "local", tmp_path / "ray"
    _batch("--objects", "all", "--seeds", "11-12", "--out-dir", str(local))
    _batch("--objects", "all", "--seeds", "11-12", "--out-dir", str(ray), "--ray", "auto")
    a = json.loads((local / "summary.json").read_text())
    b = json.loads((ray / "summary.json").read_text())
    assert a == b and a["overall"]["trials"] == 20 and len(a["objects"]) == 10
    _same(_lines(ray), _lines(local))

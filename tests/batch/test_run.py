"""run_batch's bookkeeping with a stand-in runner (no simulation): what is kept when a batch
is interrupted, when a trial cannot run, and when the runner gives up."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any

import pytest

import graspctl.batch.local as local
from graspctl.batch.execute import INTERRUPTED, TrialJob
from graspctl.batch.plan import plan_trials
from graspctl.batch.run import BatchOptions, run_batch
from graspctl.errors import GraspctlError
from graspctl.profiles import load_rig

SPECS = plan_trials("sim", ["bottle", "apple"], [1, 2], [()], 1.0)


def _fake_row(job: TrialJob, outcome: str = "success", reason: str = "") -> dict[str, Any]:
    s = job.spec
    return {"rig": s.rig_name, "object": s.object_name, "seed": s.seed, "set": {},
            "max_duration_s": s.max_duration_s, "outcome": outcome, "reason": reason}  # fmt: skip


def _runner(script: list[str]) -> Any:
    """A run_in_process stand-in: per job, 'ok', 'interrupted', 'error' or 'die'."""

    def run(jobs: list[TrialJob], stop: threading.Event, on_row: Any) -> None:
        for job, what in zip(jobs, script, strict=False):
            if stop.is_set():
                return
            if job.log_path is not None:
                job.log_path.parent.mkdir(parents=True, exist_ok=True)
                job.log_path.write_bytes(b"log")
            if what == "ok":
                on_row(job, _fake_row(job))
            elif what == "interrupted":
                stop.set()
                on_row(job, _fake_row(job, "aborted", INTERRUPTED))
            elif what == "error":
                on_row(job, {"error": "rig 'sim': something a user can fix"})
            elif what == "die":
                raise GraspctlError("a batch worker process died unexpectedly")

    return run


def _opts(out: Path) -> BatchOptions:
    return BatchOptions(out_dir=out, workers=1)


def test_interrupted_trial_is_not_a_result(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(local, "run_in_process", _runner(["ok", "interrupted", "ok"]))
    stop = threading.Event()
    run = run_batch(SPECS, load_rig("sim"), _opts(tmp_path), stop)
    assert run.interrupted and run.ran == 1
    assert [(r["object"], r["seed"]) for r in run.rows] == [("bottle", 1)]
    assert sorted(p.name for p in tmp_path.glob("*.mcap")) == ["bottle_s1.mcap"]  # half log gone
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert [json.loads(x)["log"] for x in lines] == ["bottle_s1.mcap"]
    assert json.loads((tmp_path / "summary.json").read_text())["overall"]["trials"] == 1


def test_a_trial_that_cannot_run_stops_the_batch_with_its_message(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(local, "run_in_process", _runner(["ok", "error", "ok", "ok"]))
    stop = threading.Event()
    with pytest.raises(GraspctlError, match="something a user can fix"):
        run_batch(SPECS, load_rig("sim"), _opts(tmp_path), stop)
    assert stop.is_set()
    assert len((tmp_path / "results.jsonl").read_text().splitlines()) == 1
    assert json.loads((tmp_path / "summary.json").read_text())["overall"]["trials"] == 1


def test_runner_giving_up_keeps_the_summary(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(local, "run_in_process", _runner(["ok", "ok", "die"]))
    with pytest.raises(GraspctlError, match="died unexpectedly"):
        run_batch(SPECS, load_rig("sim"), _opts(tmp_path), threading.Event())
    assert json.loads((tmp_path / "summary.json").read_text())["overall"]["trials"] == 2
    # and --resume then runs only the two missing trials
    seen: list[tuple[str, int]] = []

    def record(jobs: list[TrialJob], stop: threading.Event, on_row: Any) -> None:
        for job in jobs:
            seen.append((job.spec.object_name, job.spec.seed))
            on_row(job, _fake_row(job, "dropped"))

    monkeypatch.setattr(local, "run_in_process", record)
    run = run_batch(
        SPECS, load_rig("sim"), BatchOptions(out_dir=tmp_path, resume=True), threading.Event()
    )
    assert seen == [("apple", 1), ("apple", 2)] and run.skipped == 2
    assert [r["outcome"] for r in run.rows] == ["success", "success", "dropped", "dropped"]


def test_resume_needs_out_dir() -> None:
    with pytest.raises(GraspctlError, match="--resume: needs --out-dir"):
        run_batch(SPECS, load_rig("sim"), BatchOptions(resume=True), threading.Event())


def test_ray_missing_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    from graspctl.batch import ray_runner

    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(GraspctlError, match=r"--ray needs Ray.*pip install 'graspctl\[ray\]'"):
        ray_runner.connect("auto", 2)


def test_a_mapping_valued_sweep_builds_one_profile_per_point(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A --set value that is a mapping is a dict in the setting: the jobs' profiles are still
    # built (once per point) and carry it, rather than the batch dying on an unhashable key.
    from graspctl.batch.plan import sweep_settings

    rig = load_rig("sim")
    seen: list[TrialJob] = []

    def run(jobs: list[TrialJob], stop: threading.Event, on_row: Any) -> None:
        seen.extend(jobs)
        for job in jobs:
            on_row(job, _fake_row(job))

    monkeypatch.setattr(local, "run_in_process", run)
    settings = sweep_settings(rig, ["hand.tips_tip_stop={ff: true},{mf: true, rf: true}"])
    specs = plan_trials("sim", ["bottle"], [1, 2], settings, 1.0)
    run_batch(specs, rig, _opts(tmp_path), threading.Event())
    assert [j.rig_profile.hand.tips_tip_stop for j in seen] == [
        {"ff": True}, {"ff": True}, {"mf": True, "rf": True}, {"mf": True, "rf": True},
    ]  # fmt: skip
    assert seen[0].rig_profile is seen[1].rig_profile
    assert seen[2].rig_profile is not seen[0].rig_profile

"""Bad input to grasp, batch, render, sim serve, calibrate-fsr, tare and doctor (the CLI input
audit): each is one line and the usage-error exit code (2), decided before any trial runs.

The grasp tests that need a finished trial use a stand-in for ``open_trial``: what is checked is
the command's own handling of its options (the log name, the summary), not the simulator.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
import yaml
from typer.testing import CliRunner

from graspctl.batch.plan import single_setting, sweep_settings
from graspctl.batch.results import ResultsWriter, read_results
from graspctl.cli import app
from graspctl.errors import GraspctlError, ProfileError
from graspctl.profiles import ENV_VAR, load_object, load_rig, profile_to_data

runner = CliRunner()
MAX_SEED = 2**32 - 1  # graspctl.cli.common.MAX_SEED
HUGE_SEED = str(MAX_SEED + 1)  # 2^32: the simulator's 32-bit seeding would make it seed 0


def _usage_error(args: list[str], message: str, env: dict[str, str] | None = None) -> str:
    """Run graspctl ``args``: exit 2, no traceback, one ``error:`` line holding ``message``."""
    r = runner.invoke(app, args, env=env)
    assert r.exit_code == 2, r.output
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exception
    assert "Traceback" not in r.output
    errors = [ln for ln in r.output.splitlines() if ln.startswith(("error: ", "Error: "))]
    assert len(errors) == 1 and message in errors[0], r.output
    return errors[0]


# ------------------------------------------------------- 1, 2: non-finite and huge seconds ---


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e300", "86401", "0"])
def test_batch_max_duration_must_be_finite_and_bounded(tmp_path: Path, value: str) -> None:
    out = tmp_path / "bo"
    _usage_error(
        ["batch", "--objects", "bottle", "--seeds", "0", "--workers", "1",
         "--max-duration", value, "--out-dir", str(out)],
        "--max-duration",
    )  # fmt: skip
    assert not out.exists()  # refused before the folder, a log or results.jsonl was made


@pytest.mark.parametrize("times", ["nan", "0,inf", "1e300", "2,nan,5", "-1"])
@pytest.mark.parametrize("log", [False, True])
def test_render_times_must_be_finite_and_bounded(tmp_path: Path, times: str, log: bool) -> None:
    extra = ["--log", str(tmp_path / "ok.mcap")] if log else []
    _usage_error(["render", "--times", times, "--out", str(tmp_path), *extra], "--times")
    assert not list(tmp_path.glob("*.png"))


# ------------------------------------------------- 3, 4: --set values read as profile files ---


DEEP = "[" * 3000 + "]" * 3000
LONG_INT = "9" * 5000


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        (f"description={DEEP}", "exceeded maximum nesting depth"),
        (f"control.tare.samples={LONG_INT}", "a number of 5000 characters"),
    ],
    ids=["deep", "long-number"],
)
@pytest.mark.parametrize("command", ["grasp", "batch"])
def test_set_values_the_yaml_reader_refuses_are_one_line(
    command: str, setting: str, message: str
) -> None:
    args = ["grasp", "-q", "--no-log"] if command == "grasp" else ["batch", "--objects", "bottle"]
    line = _usage_error([*args, "--set", setting], message)
    assert len(line) < 300  # the 6000-character value is not echoed whole


def _rig_file_with(tmp_path: Path, field: str, raw: str) -> Path:
    """The sim rig profile as a file, with control.``field`` written as the YAML text ``raw``."""
    text = yaml.safe_dump(profile_to_data(load_rig("sim")), sort_keys=False)
    text, n = re.subn(rf"(?m)^(  {field}:) .*$", rf"\1 {raw}", text)
    assert n == 1
    path = tmp_path / "rig.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("raw", ["1e2", "1.0e2", "1E2", "100"])
def test_set_reads_numbers_as_profile_files_do(tmp_path: Path, raw: str) -> None:
    from_file = load_rig(str(_rig_file_with(tmp_path, "tick_hz", raw))).control.tick_hz
    from_set = single_setting(load_rig("sim"), [f"control.tick_hz={raw}"]).control.tick_hz
    assert from_file == from_set == 100.0
    (setting,) = sweep_settings(load_rig("sim"), [f"control.tick_hz={raw}"])
    assert setting == (("control.tick_hz", 100.0),)


@pytest.mark.parametrize("raw", [".nan", "nan", ".inf", "1e9", "1e-9"])
def test_set_and_profile_file_give_the_same_message(tmp_path: Path, raw: str) -> None:
    with pytest.raises(ProfileError) as in_file:
        load_rig(str(_rig_file_with(tmp_path, "tick_hz", raw)))
    with pytest.raises(ProfileError) as in_set:
        single_setting(load_rig("sim"), [f"control.tick_hz={raw}"])
    assert in_set.value.problem == in_file.value.problem
    if raw == ".nan":
        assert "give a finite number" in in_set.value.problem


# ------------------------------------------------------------------ 5: a field set twice ---


def test_grasp_refuses_a_field_set_twice() -> None:
    _usage_error(
        ["grasp", "-q", "--no-log", "--set", "control.tick_hz=100", "--set", "control.tick_hz=200"],
        "control.tick_hz: given twice",
    )


# ---------------------------------------------------- 6: a results file that is not UTF-8 ---


def test_resume_on_a_binary_results_file_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / "bo1"
    out.mkdir()
    garbage = bytes(range(128, 256)) * 8
    (out / "results.jsonl").write_bytes(b"\n".join([garbage] * 8))
    _usage_error(
        ["batch", "--objects", "bottle", "--seeds", "0", "--max-duration", "0.05",
         "--out-dir", str(out), "--resume"],
        "not a batch results file",
    )  # fmt: skip
    with pytest.raises(GraspctlError, match="not a batch results file"):
        read_results(out / "results.jsonl")


def _row(seed: int) -> dict[str, Any]:
    return {"rig": "sim", "object": "bottle", "seed": seed, "outcome": "success", "note": "ü"}


def test_a_write_torn_inside_a_character_is_a_torn_line(tmp_path: Path) -> None:
    path = tmp_path / "results.jsonl"
    with ResultsWriter(path) as w:
        w.write(_row(0))
    torn = json.dumps(_row(1), ensure_ascii=False).encode()
    path.write_bytes(path.read_bytes() + torn[: torn.index("ü".encode()) + 1])  # half of "ü"
    rows, warnings = read_results(path)
    assert [r["seed"] for r in rows] == [0]
    assert len(warnings) == 1 and "results.jsonl:2" in warnings[0] and "UTF-8" in warnings[0]
    with ResultsWriter(path) as w:  # --resume appends: the torn line must not swallow the next
        w.write(_row(2))
    rows, warnings = read_results(path)
    assert [r["seed"] for r in rows] == [0, 2] and len(warnings) == 1


# ------------------------------------------- 7, 9: grasp's log file: existing, unique, none ---


class _Trial:
    """What grasp's command needs of an open trial; "runs" by writing a few bytes to the log."""

    approach = "side"
    grip = "wrap"
    title = "a stand-in trial"

    def __init__(self, setup: Any) -> None:
        self.setup = setup
        self.rig_profile = load_rig("sim")  # the dashboard's hand and control

    def run(self, stop: Any = None, display: Any = None) -> Any:
        if self.setup.log_path is not None:
            self.setup.log_path.write_bytes(b"mcap")
        return SimpleNamespace(
            outcome=SimpleNamespace(value="success"),
            reason="held",
            sim_duration_s=1.0,
            verdict_source="fake",
            exit_code=0,
            summary=lambda: {"outcome": "success"},
        )


@pytest.fixture
def trials(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> list[Any]:
    """Replace open_trial; the list collects each setup grasp asked for. Runs in ``tmp_path``
    (the default log goes to ./runs)."""
    import graspctl.session

    seen: list[Any] = []

    @contextmanager
    def fake_open_trial(setup: Any, on_calibration_progress: Any = None) -> Iterator[_Trial]:
        seen.append(setup)
        if setup.object_name == "fails":
            raise ProfileError("fails", None, "no such object")
        yield _Trial(setup)

    monkeypatch.setattr(graspctl.session, "open_trial", fake_open_trial)
    monkeypatch.chdir(tmp_path)
    return seen


def test_grasp_refuses_an_existing_out_unless_force(tmp_path: Path, trials: list[Any]) -> None:
    log = tmp_path / "old.mcap"
    log.write_bytes(b"a previous trial")
    _usage_error(["grasp", "-q", "--out", str(log)], "pass --force")
    assert trials == [] and log.read_bytes() == b"a previous trial"
    _usage_error(["grasp", "-q", "--out", str(tmp_path), "--force"], "is a folder")
    r = runner.invoke(app, ["grasp", "-q", "--json", "--out", str(log), "--force"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["log"] == str(log) and log.read_bytes() == b"mcap"


def test_grasp_default_log_names_never_collide(tmp_path: Path, trials: list[Any]) -> None:
    from graspctl.cli.grasp import _reserve_log

    first = _reserve_log(tmp_path / "runs", "20240101-120000_bottle_s0")
    second = _reserve_log(tmp_path / "runs", "20240101-120000_bottle_s0")
    assert (first.name, second.name) == (
        "20240101-120000_bottle_s0.mcap",
        "20240101-120000_bottle_s0-2.mcap",
    )
    logs = []
    for _ in range(3):  # in the same second, or not: three trials, three files
        r = runner.invoke(app, ["grasp", "-q", "--json"])
        assert r.exit_code == 0, r.output
        logs.append(json.loads(r.stdout)["log"])
    assert len(set(logs)) == 3 and all((tmp_path / p).read_bytes() == b"mcap" for p in logs)
    # A trial that fails before its log is opened leaves no empty file behind, nor a runs
    # folder it made.
    r = runner.invoke(app, ["grasp", "-q", "--object", "fails"])
    assert r.exit_code == 2, r.output
    assert not list((tmp_path / "runs").glob("*fails*"))
    shutil.rmtree(tmp_path / "runs")
    r = runner.invoke(app, ["grasp", "-q", "--object", "fails"])
    assert r.exit_code == 2 and not (tmp_path / "runs").exists(), r.output


def test_no_log_names_no_log_and_refuses_out(tmp_path: Path, trials: list[Any]) -> None:
    _usage_error(
        ["grasp", "-q", "--json", "--no-log", "--out", str(tmp_path / "x.mcap")], "--no-log"
    )
    assert trials == [] and not (tmp_path / "x.mcap").exists()
    r = runner.invoke(app, ["grasp", "-q", "--json", "--no-log"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["log"] is None and trials[-1].log_path is None
    r = runner.invoke(app, ["grasp", "--no-log"])  # the text verdict line, after the dashboard
    assert r.exit_code == 0, r.output
    assert "success after" in r.output and "log" not in r.output.split("success after")[1]


# ------------------------------------------------------------------ 8: seeds of 2^32 and up ---


@pytest.mark.parametrize(
    "args",
    [
        ["grasp", "-q", "--no-log", "--seed", HUGE_SEED],
        ["render", "--seed", HUGE_SEED],
        ["sim", "serve", "--ros", "--seed", HUGE_SEED],
        ["calibrate-fsr", "-y", "-q", "--seed", HUGE_SEED],
        ["tare", "--seed", HUGE_SEED],
    ],
    ids=lambda a: " ".join(a[:2]),
)
def test_seeds_past_32_bits_are_refused(args: list[str], tmp_path: Path) -> None:
    _usage_error([*args], f"0<=x<={MAX_SEED}")


@pytest.mark.parametrize("spec", [HUGE_SEED, "0,4294967296", "4294967290-4294967300"])
def test_batch_seeds_past_32_bits_are_refused(spec: str) -> None:
    _usage_error(
        ["batch", "--objects", "bottle", "--seeds", spec], f"seeds go from 0 to {MAX_SEED}"
    )


def test_batch_accepts_the_largest_seed() -> None:
    from graspctl.cli.batch import _parse_seeds

    assert _parse_seeds(f"{MAX_SEED - 1}-{MAX_SEED}") == [MAX_SEED - 1, MAX_SEED]


# ------------------------------------------------------------------- 10: an empty pad list ---


@pytest.mark.parametrize("pads", [",", " ", ""])
def test_calibrate_fsr_refuses_an_empty_pad_list(tmp_path: Path, pads: str) -> None:
    _usage_error(
        ["calibrate-fsr", "-y", "-q", "--out", str(tmp_path), "--pads", pads],
        "use: ff, mf, rf, lf, th",
    )
    assert not (tmp_path / "fsr.yaml").exists()


# ------------------------------------------------- 11: how to name the ROS master, truly ---


def test_no_ros_master_says_to_set_the_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    from graspctl.rig.shadow.ros_link import resolve_master_uri

    monkeypatch.delenv("ROS_MASTER_URI", raising=False)
    with pytest.raises(GraspctlError) as e:
        resolve_master_uri(None)
    assert "ROS_MASTER_URI" in str(e.value) and "--ros-master-uri" not in str(e.value)
    r = runner.invoke(app, ["doctor"])
    assert "set the environment variable ROS_MASTER_URI" in r.output
    assert "--ros-master-uri" not in r.output


# -------------------------------------------- 12: --objects all and the known objects list ---


def test_batch_objects_lists_only_loadable_profile_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from graspctl.cli.batch import _objects

    objects = tmp_path / "objects"
    (objects / "dir.yaml").mkdir(parents=True)  # a folder, not a profile
    data = profile_to_data(load_object("bottle")) | {"name": "mug"}
    (objects / "mug.yaml").write_text(yaml.safe_dump(data))
    monkeypatch.setenv(ENV_VAR, str(tmp_path))
    assert "mug" in _objects("all") and "dir" not in _objects("all")
    (objects / "broken.yaml").write_text("name: [\n")
    line = _usage_error(["batch", "--objects", "teapot"], "no object profile 'teapot'")
    known = line.split("known: ")[1].split(", ")
    assert "mug" in known and "bottle" in known
    assert "dir" not in known and "broken" not in known
    r = runner.invoke(app, ["batch", "--help"], env={"COLUMNS": "200"})
    assert "GRASPCTL_PROFILES" in r.output and "--profiles" in r.output


def test_batch_objects_all_among_other_objects(tmp_path: Path) -> None:
    """``all,extra.yaml``: the found profiles and the named file, each once, in that order."""
    from graspctl.cli.batch import _objects
    from graspctl.profiles import list_profiles

    extra = tmp_path / "extra_cup.yaml"
    extra.write_text(yaml.safe_dump(profile_to_data(load_object("bottle")) | {"name": "x"}))
    ten = list_profiles("objects")
    assert _objects(f"all,{extra},bottle") == [*ten, str(extra)]


# ------------------------------------------------- 13, 14: wrong choices are usage errors ---


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["render", "--camera", "nope"], "unknown camera 'nope'; use: side, front, top"),
        (["render", "--times", "0", "--camera", ""], "name at least one camera"),
        (["render", "--times", "0", "--camera", " , "], "name at least one camera"),
        (["render", "--rig", "shadow"], "render needs a simulated rig"),
        (["sim", "serve", "--ros", "--rig", "shadow"], "sim serve needs a simulated rig"),
        (["doctor", "--rig", "sim"], "doctor checks a real rig"),
        (["calibrate-fsr", "-y", "-q", "--port", "loop://", "--baud", "-1"], "--baud -1"),
        (["calibrate-fsr", "-y", "-q", "--port", "loop://", "--baud", "0"], "--baud 0"),
    ],
    ids=lambda a: " ".join(a) if isinstance(a, list) else "",
)
def test_wrong_choices_are_usage_errors(tmp_path: Path, args: list[str], message: str) -> None:
    if args[0] == "render":
        args = [*args, "--out", str(tmp_path / "frames")]
    if args[0] == "calibrate-fsr":
        args = [*args, "--out", str(tmp_path)]
    _usage_error(args, message)
    assert not (tmp_path / "frames").exists()


def test_a_folder_named_like_a_profile_is_no_known_object(tmp_path: Path) -> None:
    """``grasp --object`` with a misspelt name lists the known objects: not a folder x.yaml."""
    from graspctl.errors import ProfileError
    from graspctl.profiles import load_object

    objects = tmp_path / "objects"
    (objects / "folder_object.yaml").mkdir(parents=True)
    with pytest.raises(ProfileError) as e:
        load_object("no_such_object", base=tmp_path)
    assert "folder_object" not in str(e.value)

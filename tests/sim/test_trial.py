"""A whole simulated grasp trial through the real loop, its log read back by an independent decoder,
interruption by SIGINT, and the one-line errors of `graspctl grasp`."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.cli.grasp import _EXIT_HELP
from graspctl.control.grasp import Outcome
from graspctl.session import TrialSetup, open_trial
from graspctl.trial import EXIT_CODES, TrialResult

runner = CliRunner()
PHASE_ORDER = ["pregrasp", "tare", "contact", "wrap", "lift", "hold", "done"]


@pytest.fixture(scope="module")
def bottle_trial(
    tmp_path_factory: pytest.TempPathFactory,
) -> tuple[TrialResult, Path, dict[str, int]]:
    d = tmp_path_factory.mktemp("trial")
    log = d / "bottle.mcap"
    setup = TrialSetup(
        object_name="bottle", seed=0, log_path=log, calibration_dir=d / "calibration"
    )
    with open_trial(setup) as trial:
        result = trial.run()
    # After close: /tf is derived from the recorded joints as chunks are encoded, so its count is
    # final only once the last chunk is written.
    counts = dict(trial.recorder.message_counts)  # type: ignore[attr-defined]
    return result, log, counts


def test_bottle_trial_succeeds_by_physics_with_phases_in_order(bottle_trial) -> None:  # type: ignore[no-untyped-def]
    result, _, _ = bottle_trial
    assert result.outcome is Outcome.SUCCESS, result.summary()
    assert result.verdict_source == "physics"
    assert result.final_object_height_m is not None and result.final_object_height_m > 0.1
    assert [p for p, _ in result.phases] == PHASE_ORDER
    starts = [t for _, t in result.phases]
    assert starts == sorted(starts)
    hold_s = starts[PHASE_ORDER.index("done")] - starts[PHASE_ORDER.index("hold")]
    assert hold_s == pytest.approx(10.0, abs=0.02)


def test_log_read_back_by_independent_decoder_matches_the_trial(bottle_trial) -> None:  # type: ignore[no-untyped-def]
    result, log, counts = bottle_trial
    seen: Counter[str] = Counter()
    stamps: dict[str, list[int]] = {}
    with log.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, decoded in reader.iter_decoded_messages(
            topics=["/rh/tactile/ff", "/fsr", "/joint_states", "/truth/object"]
        ):
            seen[channel.topic] += 1
            stamps.setdefault(channel.topic, []).append(message.log_time)
            if channel.topic == "/rh/tactile/ff":
                assert len(decoded.electrodes) == 24
                assert 2000 < decoded.pdc < 4096
                assert len(decoded.pac) > 0
        summary = make_reader(log.open("rb")).get_summary()
    assert summary is not None
    stats = summary.statistics
    assert stats is not None
    by_topic = {ch.topic: stats.channel_message_counts[cid] for cid, ch in summary.channels.items()}
    # What the recorder says it wrote is what is in the file.
    for topic, n in counts.items():
        assert by_topic.get(topic) == n, topic
    for topic in seen:
        assert seen[topic] == by_topic[topic]
    # Native rates: BioTac ~100 Hz, FSR ~500 Hz, over the trial's simulated duration.
    dur = result.sim_duration_s
    assert seen["/rh/tactile/ff"] / dur == pytest.approx(100, rel=0.05)
    assert seen["/fsr"] / dur == pytest.approx(500, rel=0.05)
    for topic, ts in stamps.items():
        assert ts == sorted(ts), f"{topic} stamps not monotonic"
    meta = {m.name: m.metadata for m in make_reader(log.open("rb")).iter_metadata()}
    assert json.loads(meta["graspctl"]["scene"])["object"] == "bottle"
    # Metadata values are JSON-encoded (graspctl.recording.writer).
    assert json.loads(meta["graspctl"]["object"]) == "bottle"
    assert json.loads(meta["graspctl"]["seed"]) == 0
    assert meta["graspctl.outcome"]["outcome"] == "success"


def test_exit_codes_documented_in_help_match_trial() -> None:
    for outcome, code in EXIT_CODES.items():
        assert f"{code} {outcome.value}" in _EXIT_HELP


def test_sigint_aborts_cleanly_with_a_readable_log(tmp_path: Path) -> None:
    log = tmp_path / "interrupted.mcap"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "graspctl", "grasp", "--object", "bottle", "--realtime", "-q",
         "--out", str(log), "--calibration", str(tmp_path / "cal")],
        cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while not log.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    time.sleep(1.5)  # into the trial (pre-grasp/tare/contact at wall-clock pace)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_CODES[Outcome.ABORTED], err.decode()
    assert b"Traceback" not in err
    with log.open("rb") as f:
        summary = make_reader(f).get_summary()  # needs the footer: the log was closed properly
    assert summary is not None
    with log.open("rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert "aborted" in meta["graspctl.outcome"]["outcome"]


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--object", "teapot"], "no object profile 'teapot'"),
        (["--rig", "nope"], "no rig profile 'nope'"),
        (["--object", "/nonexistent/obj.yaml"], "file not found"),
        (["--out", "/proc/graspctl/x.mcap"], "/proc/graspctl/x.mcap"),
        (["--set", "control.slip.threshold=0.8,1.0"], "one value per --set"),
        (["--set", "control.nope=1"], "control.nope: unknown key"),
        (["--set", "control.safety.max_lead_deg=-3"], "control.safety.max_lead_deg"),
    ],
)
def test_bad_input_is_one_line(args: list[str], says: str, tmp_path: Path) -> None:
    r = runner.invoke(app, ["grasp", "-q", "--calibration", str(tmp_path), *args])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    assert says in lines[0]


def test_set_changes_this_trials_profile_and_the_log_says_so(tmp_path: Path) -> None:
    log = tmp_path / "set.mcap"
    args = ["grasp", "-q", "--json", "--seed", "3", "--calibration", str(tmp_path / "cal"),
            "--set", "control.hold.duration_s=0.5", "--set", "control.slip.threshold=1.3",
            "--out", str(log)]  # fmt: skip
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output  # the bottle at seed 3 is held
    summary = json.loads(r.output.splitlines()[-1])
    starts = {p["phase"]: p["start_s"] for p in summary["phases"]}
    # the hold lasted the 0.5 s set, not the profile's 10 s
    assert starts["done"] - starts["hold"] == pytest.approx(0.5, abs=0.02)
    with log.open("rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    control = json.loads(meta["graspctl"]["profile"])["control"]
    assert control["hold"]["duration_s"] == 0.5 and control["slip"]["threshold"] == 1.3


def test_unreadable_profile_is_one_line(tmp_path: Path) -> None:
    p = tmp_path / "obj.yaml"
    p.write_text("shape: [unclosed\n")
    r = runner.invoke(app, ["grasp", "-q", "--object", str(p)])
    assert r.exit_code == 2
    assert r.output.strip().startswith(f"error: {p}: not valid YAML")


def test_render_of_a_controller_trial(tmp_path: Path) -> None:
    from graspctl.errors import RigError
    from graspctl.rig.sim.render import choose_gl_backend

    try:
        choose_gl_backend()
    except RigError as e:
        pytest.skip(str(e))  # no offscreen GL on this machine: nothing to render with
    r = runner.invoke(app, ["render", "--object", "bottle", "--times", "0.2", "--width", "64",
                            "--height", "48", "--out", str(tmp_path)])  # fmt: skip
    assert r.exit_code == 0, r.output
    pngs = list(tmp_path.glob("*.png"))
    assert len(pngs) == 1 and pngs[0].read_bytes()[:4] == b"\x89PNG"


def test_render_past_the_trials_end_draws_its_last_state_and_says_so(tmp_path: Path) -> None:
    from graspctl.errors import RigError
    from graspctl.rig.sim.render import choose_gl_backend

    try:
        choose_gl_backend()
    except RigError as e:
        pytest.skip(str(e))  # no offscreen GL on this machine: nothing to render with
    # The bottle's trial ends at ~16 s: a frame asked for at 100 s used to be dropped in silence.
    r = runner.invoke(app, ["render", "--object", "bottle", "--times", "0.2,100", "--width",
                            "64", "--height", "48", "--out", str(tmp_path)])  # fmt: skip
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "bottle_s0_side_t000.20.png", "bottle_s0_side_t100.00.png",
    ]  # fmt: skip
    assert "frames asked for at 100 s show its last state" in r.output


def test_replaying_the_trial_log_reproduces_its_slip_events(tmp_path: Path) -> None:
    import dataclasses

    from graspctl.analysis.analyze import AnalyzeOptions, analyze_log
    from graspctl.profiles import load_rig

    # A touchy detector (0.3 S/s, no confirm window) so the bottle's lift gives it events to
    # find whatever the physics: the replay must reproduce whatever the profile's detector did.
    rig = load_rig("sim")
    slip = dataclasses.replace(rig.control.slip, threshold=0.3, confirm_windows=0)
    rig = dataclasses.replace(rig, control=dataclasses.replace(rig.control, slip=slip))
    log = tmp_path / "touchy.mcap"
    setup = TrialSetup(
        rig_profile=rig, object_name="bottle", seed=0, log_path=log,
        calibration_dir=tmp_path / "calibration", max_duration_s=8.0,
    )  # fmt: skip
    with open_trial(setup) as trial:
        trial.run()
    a = analyze_log(log, AnalyzeOptions())
    rep = a.to_dict()["replay"]
    assert rep["ran"], rep
    assert rep["recorded"] > 0, rep
    assert rep["missing"] == [] and rep["extra"] == [], rep
    assert rep["max_delta_error"] < 1e-9, rep


def test_batch_table_and_bad_seed_list(tmp_path: Path) -> None:
    r = runner.invoke(app, ["batch", "--objects", "bottle", "--seeds", "0", "--json",
                            "--calibration", str(tmp_path)])  # fmt: skip
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout.strip().splitlines()[-1])
    assert [(x["object"], x["seed"], x["outcome"]) for x in rows] == [("bottle", 0, "success")]
    r = runner.invoke(app, ["batch", "--seeds", "zero"])
    assert r.exit_code == 2
    assert "--seeds: 'zero' is not a seed list" in r.output


def test_pregrasp_gap_follows_the_objects_turn() -> None:
    """The arm brings the palm up to the object's near side as turned: a football lying across the
    palm's normal (yaw 90 deg) presents its 50 mm half-width, not the 85 mm of its long axis, and
    a box turned 45 deg its corner."""
    import math

    from graspctl.profiles import load_object
    from graspctl.rig.sim.placement import _near_half_width

    football = load_object("football")
    hx, hy = (v / 2 for v in (football.shape.size_m or ())[:2])
    assert _near_half_width(football, 0.0) == pytest.approx(hx)
    assert _near_half_width(football, math.pi / 2) == pytest.approx(hy)
    assert hy < _near_half_width(football, math.pi / 4) < hx
    box = load_object("jello_box")
    bx, by = (v / 2 for v in (box.shape.size_m or ())[:2])
    assert _near_half_width(box, math.pi / 4) == pytest.approx((bx + by) / math.sqrt(2))
    assert _near_half_width(box, math.pi) == pytest.approx(bx)

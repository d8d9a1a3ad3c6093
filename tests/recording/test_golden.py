"""The reader keeps reading the frozen golden logs (tests/recording/golden, made once by
make_golden.py): every series, event and state as the generator fed them (expected.json)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from graspctl.recording import schemas as S
from graspctl.recording.reader import open_log
from graspctl.recording.recover import recover

GOLDEN = Path(__file__).parent / "golden"
EXPECTED = json.loads((GOLDEN / "expected.json").read_text())
WHOLE = [
    "trial.mcap",
    "trial_pre_attempt.mcap",
    "json_states.mcap",
    "trial_v2.mcap",  # format 2
    "json_states_v2.mcap",
]


@pytest.mark.parametrize("name", WHOLE)
def test_golden_log_reads_back_what_was_fed(name: str) -> None:
    exp = EXPECTED[name]
    with open_log(GOLDEN / name) as log:
        assert not log.truncated and log.bad_chunks == 0 and log.warnings == []
        assert log.message_counts() == exp["message_counts"]
        assert log.metadata["object"] == "golden-bottle" and log.metadata["seed"] == 3
        assert log.outcome == {"outcome": "success", "summary": {"held": True}}
        assert log.biotac_fingers() == sorted(exp["biotac"], key=["ff", "th"].index)
        for f, d in exp["biotac"].items():
            s = log.biotac(f)
            assert len(s) == d["n"]
            assert int(s.pdc.sum()) == d["pdc_sum"]
            assert int(s.pac.sum()) == d["pac_sum"]
            assert int(s.electrodes.sum()) == d["el_sum"]
            assert (int(s.stamp_ns[0]), int(s.stamp_ns[-1])) == (
                d["first_stamp_ns"],
                d["last_stamp_ns"],
            )
            assert np.all(np.diff(s.stamp_ns) > 0)
        fsr = log.fsr()
        assert fsr.stamp_ns.shape[0] == exp["fsr"]["n"]
        assert int(np.nansum(fsr.counts)) == exp["fsr"]["counts_sum"]
        arm = log.arm()
        assert arm.stamp_ns.shape[0] == exp["arm"]["n"]
        assert float(arm.height_m.sum()) == pytest.approx(exp["arm"]["height_sum"], abs=1e-12)
        assert log.joints().stamp_ns.shape[0] == exp["joints"]["n"]
        truth = log.truth()
        assert truth is not None and truth.stamp_ns.shape[0] == exp["truth"]["n"]
        ev = [(e.stamp_ns, e.kind, e.finger) for e in log.events()]
        assert ev == [tuple(e) for e in exp["events"]] + [ev[-1]] * (len(ev) - len(exp["events"]))
        states = log.controller_states()
        assert len(states) == exp["n_states"]
        assert log.baseline() is not None
        if "phases" in exp:  # ControllerState objects (CDR)
            assert log.topics()[S.TOPIC_CONTROLLER_STATE] == S.CONTROLLER_STATE
            phases: dict[str, int] = {}
            for _t, st in states:
                phases[st["phase"]] = phases.get(st["phase"], 0) + 1
            assert phases == exp["phases"]
            s_sum = sum(fs["s"] for _t, st in states for fs in st["fingers"].values())
            assert s_sum == pytest.approx(exp["s_sum"], rel=1e-12)
            last = states[-1][1]["fingers"]
            assert {f: fs["n_slips"] for f, fs in last.items()} == exp["n_slips_last"]
            assert {f: fs["tip_contact_time_ns"] for f, fs in last.items()} == exp[
                "tip_contact_last"
            ]
            assert sorted({st["attempt"] for _t, st in states}) == exp["attempt"]


def test_golden_pre_attempt_log_carries_the_older_definition() -> None:
    """The point of that file: its ControllerState schema lacks `attempt`, so the reader must
    decode it with the log's own layout (ours would not fit its records)."""
    with open_log(GOLDEN / "trial_pre_attempt.mcap") as log:
        info = log._by_topic[S.TOPIC_CONTROLLER_STATE]
        assert b"attempt" not in info.schema_data
        assert info.schema_data != S.schema_text(S.CONTROLLER_STATE).encode()


def test_golden_truncated_log_reads_its_whole_chunks_and_recovers(tmp_path: Path) -> None:
    exp = EXPECTED["truncated.mcap"]
    src = tmp_path / "t.mcap"
    shutil.copy(GOLDEN / "truncated.mcap", src)
    assert src.stat().st_size == exp["bytes"]
    with open_log(src) as log:
        assert log.truncated and log.bad_chunks == 0
        assert any("truncated" in w for w in log.warnings)
        assert log.message_counts() == exp["message_counts"]
    dst = tmp_path / "r.mcap"
    info = recover(src, dst)
    assert info["was_truncated"] and info["bad_chunks"] == 0
    with open_log(dst) as log:
        assert not log.truncated and log.warnings == []
        assert log.message_counts() == exp["message_counts"]


@pytest.mark.parametrize("name", WHOLE)
def test_golden_log_is_valid_mcap_for_the_mcap_library(name: str) -> None:
    from mcap.reader import make_reader

    counts: dict[str, int] = {}
    with open(GOLDEN / name, "rb") as f:
        for _s, ch, _m in make_reader(f).iter_messages():
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
    assert counts == EXPECTED[name]["message_counts"]

"""The recorder's bytes, read back by independent decoders (mcap's reader + mcap_ros2)."""

from __future__ import annotations

import json
import math
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from graspctl.errors import RecordingError
from graspctl.frames import (
    FINGERS,
    ArmCommand,
    ArmMode,
    ArmState,
    BioTacFrame,
    FsrForces,
    FsrFrame,
    HandCommand,
    JointState,
    SimTruth,
)
from graspctl.recording import schemas as S
from graspctl.recording import synth
from graspctl.recording.reader import open_log
from graspctl.recording.writer import NullRecorder, TrialRecorder

NS = 1_000_000_000


def _oracle(path: Path) -> dict[str, list[tuple[int, object]]]:
    """mcap_ros2's decoding of every message, with its log time made trial time again (the
    log time is wall clock: trial stamp + trial_start_unix_ns)."""
    factory = DecoderFactory()
    out: dict[str, list[tuple[int, object]]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        start = int(meta[S.METADATA_NAME][S.START_KEY])
        assert start > 1_600_000_000 * NS  # wall clock, not 1970
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            assert channel.message_encoding == "cdr" and schema is not None
            assert schema.encoding == "ros2msg"
            fn = factory.decoder_for(channel.message_encoding, schema)
            assert fn is not None
            assert message.publish_time == message.log_time
            out.setdefault(channel.topic, []).append((message.log_time - start, fn(message.data)))
    return out


def _frame(rng: np.random.Generator, finger: str, stamp: int, n_pac: int = 20, n_el: int = 24):
    return BioTacFrame(
        finger=finger,
        stamp_ns=stamp,
        pdc=int(rng.integers(2400, 2700)),
        tdc=int(rng.integers(2400, 2600)),
        tac=int(rng.integers(1900, 2100)),
        electrodes=rng.integers(2800, 3700, n_el).astype(np.int32),
        pac=rng.integers(2000, 2100, n_pac).astype(np.int32),
        pac_start_ns=stamp - 9_500_000,
        pac_rate_hz=2000.0,
    )


def _stamp(h) -> int:  # noqa: ANN001
    return h.stamp.sec * NS + h.stamp.nanosec


def test_every_channel_decodes_with_mcap_ros2_to_what_was_written(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    path = tmp_path / "t.mcap"
    cal = tmp_path / "fsr_cal.yaml"
    cal.write_text("model: power_law\n")
    rec = TrialRecorder(path, {"object": "bottle", "seed": 7}, [cal], threaded=False)
    rec.open()
    frames, fsrs, joints, truths = [], [], [], []
    for k in range(150):
        t = k * 10_000_000 + 1
        # rf misses every 11th call: its /rh/tactile slot is empty there
        fr = [_frame(rng, f, t, 20 if k % 7 else 19) for f in FINGERS if k % 11 or f != "rf"]
        rec.biotac(fr)
        frames += fr
        for j in range(5):
            ff = FsrFrame(t + j * 2_000_000, {f: int(rng.integers(0, 1023)) for f in FINGERS})
            fo = (
                FsrForces(ff.stamp_ns, {f: float(rng.random()) for f in FINGERS}) if k % 3 else None
            )
            rec.fsr(ff, fo)
            fsrs.append((ff, fo))
        js = JointState(t, {"rh_FFJ1": 0.1 * k, "rh_THJ5": -0.2}, {"rh_FFJ1": 0.01, "rh_THJ5": 0.0})
        rec.joints(js)
        joints.append(js)
        rec.hand_command(HandCommand(t, {"rh_FFJ3" if k % 2 else "rh_MFJ3": 0.5}))
        rec.arm_command(ArmCommand(t, ArmMode.MOVE if k % 2 else ArmMode.HOLD, 0.12, 0.03))
        rec.arm(ArmState(t, 0.001 * k, 0.03))
        tr = SimTruth(
            t,
            {f: 1.0 + k for f in FINGERS},
            {f: 0.5 for f in FINGERS},
            {f: 0.001 * k for f in FINGERS},
            {f: 2.0 for f in FINGERS[:4]},
            (0.1, 0.2, 0.3 + k),
            (0.9, 0.1, 0.2, 0.3),
            0.01 * k,
            True,
            k % 2 == 0,
        )
        rec.truth(tr)
        truths.append(tr)
        rec.controller_state(t, {"phase": "lift", "x": np.float64(1.5), "nan": math.nan})
        if k % 50 == 0:
            rec.event(t, "phase", None, {"phase": "lift"})
    rec.close("success", {"held": True})
    got = _oracle(path)

    for f in FINGERS:
        mine = [x for x in frames if x.finger == f]
        dec = got[S.biotac_topic(f)]
        assert len(dec) == len(mine)
        for (lt, m), x in zip(dec, mine, strict=True):
            assert lt == x.stamp_ns == _stamp(m.header)
            assert m.header.frame_id == S.finger_frame(f)
            assert (m.pdc, m.tdc, m.tac) == (x.pdc, x.tdc, x.tac)
            assert list(m.electrodes) == x.electrodes.tolist()
            assert list(m.pac) == x.pac.tolist()
            assert (m.pac0, m.pac1) == (int(x.pac[0]), int(x.pac[1]))
            assert m.pac_start.sec * NS + m.pac_start.nanosec == x.pac_start_ns
            assert m.pac_rate_hz == x.pac_rate_hz
    dec = got[S.TOPIC_FSR]
    assert len(dec) == len(fsrs)
    for (_lt, m), (ff, fo) in zip(dec, fsrs, strict=True):
        assert _stamp(m.header) == ff.stamp_ns
        assert list(m.finger) == list(ff.counts)
        assert list(m.counts) == list(ff.counts.values())
        if fo is None:
            assert list(m.force_n) == []
        else:
            assert np.allclose(m.force_n, list(fo.force_n.values()), rtol=1e-6)  # float32
    for (_lt, m), js in zip(got[S.TOPIC_JOINTS], joints, strict=True):
        assert list(m.name) == list(js.position_rad)
        assert list(m.position) == list(js.position_rad.values())
        assert list(m.effort) == list(js.effort_nm.values())
        assert list(m.velocity) == []
    names = [m.name[0] for _lt, m in got[S.TOPIC_HAND_COMMAND]]
    assert names[:2] == ["rh_MFJ3", "rh_FFJ3"]
    modes = [m.mode for _lt, m in got[S.TOPIC_ARM_COMMAND]]
    assert modes[:2] == ["hold", "move"]
    for (_lt, m), tr in zip(got[S.TOPIC_TRUTH_CONTACTS], truths, strict=True):
        assert list(m.normal_force_n) == list(tr.normal_force_n.values())
        assert list(m.fsr_finger) == list(tr.fsr_force_n)
    for (_lt, m), tr in zip(got[S.TOPIC_TRUTH_POSE], truths, strict=True):
        q = m.pose.orientation
        assert (q.w, q.x, q.y, q.z) == tr.object_quat
        assert m.pose.position.z == tr.object_pos_m[2]
    for (_lt, m), tr in zip(got[S.TOPIC_TRUTH_OBJECT], truths, strict=True):
        assert (m.height_m, m.in_contact, m.held) == (
            tr.object_height_m,
            tr.object_in_contact,
            tr.object_held,
        )
    # /rh/tactile: Shadow's BiotacAll, one per biotac() call, fingers in ff mf rf lf th order
    tactile = got[S.TOPIC_TACTILE]
    stamps = sorted({x.stamp_ns for x in frames})
    assert [lt for lt, _m in tactile] == stamps
    by = {(x.finger, x.stamp_ns): x for x in frames}
    for lt, m in tactile:
        assert _stamp(m.header) == lt and m.header.frame_id == S.FRAME_PALM
        assert len(m.tactiles) == 5
        for f, t in zip(S.TACTILE_FINGERS, m.tactiles, strict=True):
            x = by.get((f, lt))
            if x is None:  # no frame of this finger in that call: empty, never invented
                assert (list(t.electrodes), list(t.pac), t.pdc) == ([], [], 0)
                continue
            assert (t.pdc, t.tdc, t.tac, t.pac0, t.pac1) == (
                x.pdc, x.tdc, x.tac, int(x.pac[0]), int(x.pac[1]))  # fmt: skip
            assert list(t.pac) == x.pac.tolist() and list(t.electrodes) == x.electrodes.tolist()
    assert {m.header.frame_id for _lt, m in got[S.TOPIC_FSR]} == {S.FRAME_PALM}
    assert {m.header.frame_id for _lt, m in got[S.TOPIC_TRUTH_POSE]} == {S.FRAME_WORLD}
    state = json.loads(got[S.TOPIC_CONTROLLER_STATE][0][1].state_json)
    assert state == {"phase": "lift", "x": 1.5, "nan": None}  # NaN -> null: strict JSON
    assert got[S.TOPIC_OUTCOME][0][1].outcome == "success"
    assert json.loads(got[S.TOPIC_OUTCOME][0][1].summary_json) == {"held": True}
    ev = got[S.TOPIC_EVENTS][0][1]
    assert (ev.kind, ev.finger, json.loads(ev.detail_json)) == ("phase", "", {"phase": "lift"})
    with open(path, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        atts = list(reader.iter_attachments())
        stats = reader.get_summary().statistics  # type: ignore[union-attr]
    assert meta[S.METADATA_NAME]["graspctl_format"] == "2"
    assert json.loads(meta[S.METADATA_NAME]["object"]) == "bottle"
    assert meta[S.OUTCOME_METADATA_NAME]["outcome"] == "success"
    assert [(a.name, a.data) for a in atts] == [("fsr_cal.yaml", b"model: power_law\n")]
    assert stats.message_count == sum(rec.message_counts.values())
    # our own reader agrees with the oracle on counts
    with open_log(path) as log:
        assert log.message_counts() == rec.message_counts
        assert log.metadata["seed"] == 7


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    n_pac=st.integers(0, 41),
    n_el=st.integers(0, 24),
    finger=st.sampled_from(["ff", "th", "x", "abc"]),
    stamp=st.integers(0, 2**40),
)
def test_cdr_alignment_odd_shapes(
    tmp_path: Path, n_pac: int, n_el: int, finger: str, stamp: int
) -> None:
    """Odd string lengths, empty and odd-length sequences: mcap_ros2 still agrees byte-wise."""
    rng = np.random.default_rng(n_pac * 100 + n_el)
    path = tmp_path / f"a{n_pac}_{n_el}_{finger}.mcap"
    rec = TrialRecorder(path, {}, threaded=False)
    rec.open()
    fr = _frame(rng, finger, stamp + 10_000_000, n_pac, n_el)
    rec.biotac([fr])
    rec.fsr(FsrFrame(stamp, {finger: 5}), FsrForces(stamp, {finger: 0.25}))
    rec.close("success", {})
    got = _oracle(path)
    m = got[S.biotac_topic(finger)][0][1]
    assert list(m.pac) == fr.pac.tolist() and list(m.electrodes) == fr.electrodes.tolist()
    assert m.pac_rate_hz == 2000.0 and m.pdc == fr.pdc
    assert m.pac_start.sec * NS + m.pac_start.nanosec == fr.pac_start_ns
    f = got[S.TOPIC_FSR][0][1]
    assert list(f.finger) == [finger] and list(f.force_n) == [0.25]
    with open_log(path) as log:
        b = log.biotac(finger)
        assert b.pac.tolist() == fr.pac.tolist()
        assert b.electrodes.shape == (1, n_el)


def test_channel_rates_and_counts_on_a_synthetic_trial(tmp_path: Path) -> None:
    sc = synth.Scenario(duration_s=3.0)
    path = tmp_path / "s.mcap"
    summary = synth.write_log(path, sc)
    got = _oracle(path)
    counts = {t: len(v) for t, v in got.items()}
    assert counts == summary["message_counts"]

    def rate(topic: str) -> float:
        t = np.array([lt for lt, _ in got[topic]])
        return (len(t) - 1) / ((t[-1] - t[0]) / NS)

    assert rate("/rh/tactile/ff") == pytest.approx(100.0, rel=0.01)
    assert rate(S.TOPIC_FSR) == pytest.approx(500.0, rel=0.01)
    assert rate(S.TOPIC_JOINTS) == pytest.approx(100.0, rel=0.01)
    assert rate(S.TOPIC_TRUTH_CONTACTS) == pytest.approx(100.0, rel=0.01)
    # PAC: all samples kept, not resampled (20 per 100 Hz frame = 2 kHz)
    assert all(len(m.pac) == 20 for _lt, m in got["/rh/tactile/ff"])
    # the baseline went to its own channel, once
    assert counts[S.TOPIC_BASELINE] == 1
    assert "baseline" not in json.loads(got[S.TOPIC_CONTROLLER_STATE][-1][1].state_json)


def test_flushed_about_once_a_second_so_a_crash_loses_at_most_a_second(tmp_path: Path) -> None:
    sc = synth.Scenario(duration_s=4.05)
    path = tmp_path / "crash.mcap"
    rec = TrialRecorder(path, synth.metadata(sc), threaded=True)
    rec.open()
    synth_ticks = list(synth.ticks(sc))
    ctl_summary = synth.record(synth_ticks, rec, sc)  # no close(): the process "crashes" here
    assert ctl_summary
    time.sleep(0.3)  # let the worker finish writing the chunks already handed to it
    copy = tmp_path / "copy.mcap"
    shutil.copy(path, copy)
    # the sequential StreamReader (independent) recovers complete chunks up to ~1 s ago
    last = 0
    try:
        for r in StreamReader(open(copy, "rb"), skip_magic=False).records:  # noqa: SIM115
            if isinstance(r, Message):
                last = max(last, r.log_time)
    except Exception:  # noqa: BLE001 - the cut-off tail is expected to fail
        pass
    assert last >= (4.05 - 1.05) * NS
    with open_log(copy) as log:
        assert log.truncated and log.warnings
        assert log.biotac("ff").stamp_ns[-1] >= 3.0 * NS
    rec.close("aborted", {})


def test_unwritable_path_is_one_line_naming_the_path(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rec = TrialRecorder(blocker / "sub" / "t.mcap", {})
    with pytest.raises(RecordingError) as e:
        rec.open()
    assert str(blocker / "sub") in str(e.value) and "\n" not in str(e.value)


def test_missing_attachment_is_a_recording_error(tmp_path: Path) -> None:
    rec = TrialRecorder(tmp_path / "t.mcap", {}, [tmp_path / "nope.yaml"])
    with pytest.raises(RecordingError, match="nope.yaml"):
        rec.open()


def test_close_is_idempotent_and_null_recorder_does_nothing(tmp_path: Path) -> None:
    rec = TrialRecorder(tmp_path / "t.mcap", {"a": 1})
    rec.open()
    rec.arm(ArmState(5, 0.0))
    rec.close("success", {})
    size = (tmp_path / "t.mcap").stat().st_size
    rec.close("dropped", {})
    assert (tmp_path / "t.mcap").stat().st_size == size
    with open_log(tmp_path / "t.mcap") as log:
        assert log.outcome is not None and log.outcome["outcome"] == "success"
    nr = NullRecorder(tmp_path / "n.mcap", {})
    nr.open()
    nr.arm(ArmState(5, 0.0))
    nr.close("success", {})
    assert not (tmp_path / "n.mcap").exists()


def test_context_manager_writes_aborted_on_exception(tmp_path: Path) -> None:
    path = tmp_path / "t.mcap"
    with pytest.raises(KeyboardInterrupt), TrialRecorder(path, {}) as rec:
        rec.arm(ArmState(5, 0.0))
        raise KeyboardInterrupt
    with open_log(path) as log:
        assert not log.truncated
        assert log.outcome is not None and log.outcome["outcome"] == "aborted"


def test_foxglove_layout_plots_fields_that_exist(tmp_path: Path) -> None:
    import re

    layout = json.loads(
        (Path(__file__).parents[2] / "foxglove" / "graspctl_layout.json").read_text()
    )
    paths = [p["value"] for cfg in layout["configById"].values() for p in cfg.get("paths", [])]
    assert any("/rh/tactile/" in p for p in paths)
    log = tmp_path / "l.mcap"
    synth.write_log(log, synth.Scenario(duration_s=1.0))
    with open_log(log) as lg:
        topics = lg.topics()
    for p in paths:
        topic, field = re.match(r"^(/[^.]+)\.([A-Za-z0-9_]+)", p).groups()  # type: ignore[union-attr]
        assert topic in topics, p
        schema = topics[topic]
        # A synthetic log's controller state is ControllerStateJson (a JSON string field); the
        # layout's per-field check on a real trial's log is tests/live/test_layout.py.
        if schema in S.DEFINITIONS and not schema.endswith("Json"):
            assert any(s.path.split(".")[0] == field for s in S.slots(schema)), p


def _controller_states(rng: np.random.Generator) -> list:  # type: ignore[type-arg]
    from graspctl.control.grasp import ControllerState, FingerState, FingerStatus, Outcome, Phase
    from graspctl.control.tare import HandBaseline, compute_baseline

    baseline = HandBaseline(
        {f: compute_baseline([_frame(rng, f, k * 10_000_000 + 1, 20) for k in range(5)])
         for f in FINGERS}
    )  # fmt: skip
    joints = {"rh_FFJ3": 0.1, "rh_THJ5": -0.2}
    out = []
    for k in range(250):
        t = k * 10_000_000 + 1
        phase = Phase.WRAP if k < 100 else Phase.LIFT if k < 249 else Phase.DONE
        fingers = {
            f: FingerState(
                status=FingerStatus.WRAPPING if (k + i) % 3 else FingerStatus.TIP_CONTACT,
                s=float(rng.random()),
                fsr_force_n=float(rng.random()),
                slope=None if k < 120 else float(rng.normal()),
                slip=k % 17 == i,
                contact_time_ns=None if k < 50 else 500_000_001 + i,
                tip_contact_time_ns=None if k < 90 else 2**41 + 7,
                contact_target_rad=0.1 * i,
                j0_target_rad=0.01 * k,
                j0_measured_rad=0.009 * k,
                pdc_above_baseline=None if k < 10 else math.nan if k == 11 else 3.5 * k,
                at_force_ceiling=k > 200,
                n_slips=k // 17,
                n_tightens=k // 20,
            )
            for i, f in enumerate(FINGERS)
        }
        out.append(
            ControllerState(
                stamp_ns=t,
                phase=phase,
                outcome=Outcome.SUCCESS if phase is Phase.DONE else None,
                fingers=fingers,
                arm_target_m=0.12,
                phase_started_ns=t - 1000,
                baseline=baseline if k >= 20 else None,
                targets_rad={j: v + 0.001 * k for j, v in joints.items()},
                reason="held" if phase is Phase.DONE else None,
                lift_started_ns=1_000_000_001 if k >= 100 else None,
            )
        )
    return out


def test_controller_state_objects_are_compact_cdr_and_read_back_as_to_dict(tmp_path: Path) -> None:
    """ControllerState objects go to graspctl_msgs/msg/ControllerState (CDR); mcap_ros2 decodes
    them, and the reader gives back ControllerState.to_dict() without the baseline."""
    import gc

    rng = np.random.default_rng(5)
    states = _controller_states(rng)
    path = tmp_path / "c.mcap"
    before = gc.get_threshold()
    rec = TrialRecorder(path, {}, threaded=False, flush_interval_s=0.7)
    rec.open()
    for cs in states:
        if cs.phase.value != "done":
            rec.hand_command(HandCommand(cs.stamp_ns, dict(cs.targets_rad)))
        rec.controller_state(cs.stamp_ns, cs)
    rec.close("success", {})
    assert gc.get_threshold() == before  # the recorder's GC tuning is undone at close
    got = _oracle(path)
    dec = got[S.TOPIC_CONTROLLER_STATE]
    assert len(dec) == len(states)
    m = dec[150][1]
    cs = states[150]
    assert m.phase == "lift" and m.outcome == "" and list(m.finger) == list(FINGERS)
    assert list(m.status) == [fs.status.value for fs in cs.fingers.values()]
    assert list(m.s) == [fs.s for fs in cs.fingers.values()]
    assert list(m.n_slips) == [fs.n_slips for fs in cs.fingers.values()]
    assert m.lift_started_ns == 1_000_000_001 and dec[0][1].lift_started_ns == -1
    assert len(got[S.TOPIC_BASELINE]) == 1  # once, when the baseline appeared
    assert dec[-1][1].reason == "held"

    def plain(d: dict) -> dict:  # type: ignore[type-arg]
        return json.loads(json.dumps(d, default=str).replace("NaN", "null"))

    with open_log(path) as log:
        back = log.controller_states()
        assert [t for t, _ in back] == [s.stamp_ns for s in states]
        for (_t, d), cs in zip(back, states, strict=True):
            want = cs.to_dict(include_baseline=False)
            del want["baseline"]
            if cs.phase.value == "done":  # no hand command at that tick: the previous targets
                want["targets_rad"] = dict(states[-2].targets_rad)
            assert plain(d) == plain(want)
        assert log.baseline() == plain(states[-1].baseline.to_dict())


@pytest.mark.parametrize("threaded", [True, False])
def test_deferred_fsr_forces_are_the_converters_as_if_given(tmp_path: Path, threaded: bool) -> None:
    """defer_fsr_forces: frames given without forces are logged with convert(frame)'s, the
    same bytes as if the loop had converted them; frames given with forces keep theirs."""
    rng = np.random.default_rng()
    frames = [
        FsrFrame(
            i * 2_000_000,
            {f: int(c) for f, c in zip(FINGERS, rng.integers(0, 1024, 5), strict=True)},
        )
        for i in range(1500)  # 3 s: several chunks
    ]

    def convert(fr: FsrFrame) -> FsrForces:  # a pure function of the counts, as a calibration
        return FsrForces(fr.stamp_ns, {p: 0.01 * c + 1e-3 for p, c in fr.counts.items()})

    logs = []
    for deferred in (False, True):
        path = tmp_path / f"fsr{int(deferred)}.mcap"
        rec = TrialRecorder(path, {}, threaded=threaded)
        rec.open()
        if deferred:
            assert rec.defer_fsr_forces(convert)
        for i, fr in enumerate(frames):
            given = not deferred or i % 5 == 4  # as the trial loop: the controller's frame
            rec.fsr(fr, convert(fr) if given else None)
        rec.close("success", {})
        with open_log(path) as log:
            fs = log.fsr()
            logs.append((fs.stamp_ns, fs.counts, fs.force_n))
    assert not np.isnan(logs[0][2]).any()
    for a, b in zip(*logs, strict=True):
        assert np.array_equal(a, b)

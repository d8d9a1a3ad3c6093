"""ROS 2 tools read a fresh log (issue 13): rosbags opens the MCAP (profile ros2, every channel
CDR with a ros2msg schema), converts it to a rosbag2 bag, and decodes every message of every
channel with a typestore built from graspctl's shipped .msg files (not the log's own text)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest

from graspctl.recording import schemas as S
from graspctl.recording.reader import open_log
from graspctl.recording.writer import TrialRecorder

rosbags = pytest.importorskip("rosbags")  # a dev dependency: installed in CI

REPO = Path(__file__).resolve().parents[2]
MSG_DIR = REPO / "graspctl" / "recording" / "msg" / "graspctl_msgs" / "msg"
SHADOW_MSG = REPO / "graspctl" / "rig" / "shadow" / "msg"


def _golden_module() -> Any:
    spec = importlib.util.spec_from_file_location(
        "make_golden", Path(__file__).parent / "golden" / "make_golden.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _fresh_log(path: Path, objects: bool) -> None:
    """Every channel the trial loop writes (ControllerState objects, or dicts as synthetic
    logs do), with events, baseline and outcome."""
    from graspctl.recording import synth

    g = _golden_module()
    sc = synth.Scenario(**g.SCENARIO)
    ctl = synth.ScriptedController(sc)
    ticks = []
    for tk in synth.ticks(sc):
        ctl.step(tk)
        ticks.append(tk)
    rec = TrialRecorder(path, synth.metadata(sc, "bottle"), threaded=False, flush_interval_s=0.1,
                        hand_model=_hand_model())  # fmt: skip
    rec.open()
    g._feed(rec, ticks, g._states(ticks) if objects else None)
    rec.close("success", {"held": True})


def _hand_model() -> Any:
    """The simulated scene's hand: the log gets /robot_description and /tf too."""
    import mujoco

    from graspctl.live.hand_model import HandModel
    from graspctl.profiles import load_object, load_rig
    from graspctl.rig.sim.placement import sample_placement
    from graspctl.rig.sim.scene import build_mjcf

    obj = load_object("bottle")
    xml = build_mjcf(load_rig("sim"), obj, sample_placement(obj, 0))
    return HandModel(mujoco.MjModel.from_xml_string(xml))


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for d, pkg in ((MSG_DIR, "graspctl_msgs"), (SHADOW_MSG, "sr_robot_msgs")):
        for f in sorted(d.glob("*.msg")):
            types.update(get_types_from_msg(f.read_text(), f"{pkg}/msg/{f.stem}"))
    ts.register(types)
    return ts


def test_shipped_msg_files_are_the_definitions_the_recorder_writes() -> None:
    ours = {k for k in S.DEFINITIONS if k.startswith("graspctl_msgs/")}
    assert {f"graspctl_msgs/msg/{f.stem}" for f in MSG_DIR.glob("*.msg")} == ours
    for name in ours:
        assert (MSG_DIR / f"{name.split('/')[-1]}.msg").read_text() == S.DEFINITIONS[name]
    # sr_robot_msgs: Shadow's field layout, as shipped with the Shadow rig
    from rosbags.typesys import get_types_from_msg

    for m in ("Biotac", "BiotacAll"):
        shipped = get_types_from_msg(
            (SHADOW_MSG / f"{m}.msg").read_text(), f"sr_robot_msgs/msg/{m}"
        )
        written = get_types_from_msg(
            S.DEFINITIONS[f"sr_robot_msgs/msg/{m}"], f"sr_robot_msgs/msg/{m}"
        )
        assert shipped[f"sr_robot_msgs/msg/{m}"] == written[f"sr_robot_msgs/msg/{m}"]


@pytest.mark.parametrize("objects", [True, False], ids=["state-objects", "state-dicts"])
def test_rosbags_converts_a_fresh_log_and_decodes_every_message(
    tmp_path: Path, objects: bool
) -> None:
    from rosbags.rosbag2 import Reader, Writer

    src = tmp_path / "trial.mcap"
    _fresh_log(src, objects)
    ts = _typestore()
    with open_log(src) as log:
        want_counts = log.message_counts()
        start = log.start_unix_ns
        events = log.events()
    assert start > 1_600_000_000 * 10**9
    assert S.TOPIC_TACTILE in want_counts and all(n > 0 for n in want_counts.values())
    bag = tmp_path / "bag"
    with Reader(src) as reader, Writer(bag, version=9) as writer:
        conns = {}
        for c in reader.connections:  # the log's own schema text rides along as msgdef
            conns[c.id] = writer.add_connection(c.topic, c.msgtype, typestore=ts)
        for c, t, raw in reader.messages():
            writer.write(conns[c.id], t, raw)
    decoded: dict[str, list[tuple[int, Any]]] = {}
    with Reader(bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for c, t, raw in reader.messages():
            decoded.setdefault(c.topic, []).append((t, ts.deserialize_cdr(raw, c.msgtype)))
    assert {t: len(v) for t, v in decoded.items()} == want_counts
    assert types[S.TOPIC_TACTILE] == S.BIOTAC_ALL
    assert types[S.TOPIC_TF] == S.TF_MESSAGE and types[S.TOPIC_ROBOT_DESCRIPTION] == S.STRING
    ((t_desc, desc),) = decoded.pop(S.TOPIC_ROBOT_DESCRIPTION)  # no header: at the start
    assert t_desc == start and desc.data.startswith("<robot ")
    for t, m in decoded.pop(S.TOPIC_TF):
        stamps = {(x.header.stamp.sec, x.header.stamp.nanosec) for x in m.transforms}
        ((sec, nsec),) = stamps
        assert t == start + sec * 10**9 + nsec
        assert "rh_ffdistal" in {x.child_frame_id for x in m.transforms}
    for topic, msgs in decoded.items():
        for t, m in msgs:  # wall-clock bag time = header stamp (trial time) + the start
            assert t == start + m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, topic
            want = S.finger_frame(topic.rsplit("/", 1)[1]) if topic.count("/") == 3 else (
                S.FRAME_OF_TOPIC[topic])  # fmt: skip
            assert m.header.frame_id == want, topic
    for _t, m in decoded[S.TOPIC_TACTILE]:
        assert len(m.tactiles) == 5
        present = [len(b.electrodes) > 0 for b in m.tactiles]
        assert present == [True, False, False, False, True]  # the scenario's ff and th
    got_ev = [(m.kind, m.finger or None, json.loads(m.detail_json)) for _t, m in
              decoded[S.TOPIC_EVENTS]]  # fmt: skip
    assert got_ev == [(e.kind, e.finger, e.detail) for e in events]
    ((_t, out),) = decoded[S.TOPIC_OUTCOME]
    assert out.outcome == "success" and json.loads(out.summary_json) == {"held": True}
    assert json.loads(decoded[S.TOPIC_BASELINE][0][1].baseline_json)

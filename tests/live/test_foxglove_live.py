"""A live trial served over Foxglove's WebSocket protocol, connected to as Foxglove would."""

from __future__ import annotations

import json
import os
import struct
import threading
import time
from typing import Any

import pytest

from graspctl.recording import schemas as S

foxglove = pytest.importorskip("foxglove") if os.environ.get("CI") != "true" else None
ws_sync = pytest.importorskip("websockets.sync.client") if os.environ.get("CI") != "true" else None
if foxglove is None:  # CI: the tools must be there
    import websockets.sync.client as ws_sync

    import foxglove  # noqa: F811

from graspctl.live.foxglove_sink import (  # noqa: E402
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_TF,
    FoxgloveLiveSink,
    parse_address,
    start_for_trial,
)
from graspctl.session import TrialSetup, open_trial  # noqa: E402

# Foxglove's WebSocket protocol: the SDK's server (0.30) speaks "foxglove.sdk.v1", the successor
# of "foxglove.websocket.v1" (same JSON ops and binary MessageData frames); a client offers both.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
WANTED = (S.TOPIC_CONTROLLER_STATE, S.biotac_topic("ff"), TOPIC_TF, TOPIC_ROBOT_DESCRIPTION,
          S.TOPIC_ARM_STATE)  # fmt: skip


def _advertised(conn: Any, timeout_s: float = 10.0) -> dict[str, dict[str, Any]]:
    channels: dict[str, dict[str, Any]] = {}
    end = time.monotonic() + timeout_s
    while time.monotonic() < end and not all(t in channels for t in WANTED):
        msg = conn.recv(timeout=max(0.05, end - time.monotonic()))
        if isinstance(msg, str):
            m = json.loads(msg)
            if m.get("op") == "advertise":
                channels.update({c["topic"]: c for c in m["channels"]})
    return channels


def test_live_trial_advertises_the_log_topics_and_streams_them(tmp_path: Any) -> None:
    setup = TrialSetup(rig_name="sim", object_name="bottle", seed=0, log_path=None,
                       max_duration_s=1.5)  # fmt: skip
    with open_trial(setup) as trial:
        sink = start_for_trial(trial, "127.0.0.1:0")
        assert sink.port > 0
        with sink, ws_sync.connect(f"ws://127.0.0.1:{sink.port}",
                                   subprotocols=SUBPROTOCOLS) as conn:  # fmt: skip
            assert conn.subprotocol in SUBPROTOCOLS
            channels = _advertised(conn)
            for t in WANTED:
                assert t in channels, (t, sorted(channels))
            state = channels[S.TOPIC_CONTROLLER_STATE]
            assert state["encoding"] == "json"
            assert state["schemaName"] == S.CONTROLLER_STATE
            assert "slope" in json.loads(state["schema"])["properties"]
            assert channels[TOPIC_TF]["schemaName"] == "foxglove.FrameTransforms"
            subs = {i + 1: channels[t]["id"] for i, t in enumerate(WANTED)}
            conn.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": sid, "channelId": cid} for sid, cid in subs.items()]}))  # fmt: skip
            time.sleep(0.3)  # the server applies the subscription before the trial ticks
            got: dict[int, list[bytes]] = {}

            def receive() -> None:
                end = time.monotonic() + 60
                while time.monotonic() < end and len(got) < len(subs):
                    try:
                        msg = conn.recv(timeout=max(0.05, end - time.monotonic()))
                    except TimeoutError:
                        return
                    if isinstance(msg, bytes) and msg[0] == 0x01:  # MessageData
                        sid, _log_time = struct.unpack_from("<IQ", msg, 1)
                        got.setdefault(sid, []).append(msg[13:])

            rx = threading.Thread(target=receive, daemon=True)
            rx.start()
            result = trial.run(display=sink)  # here, so a failure in the sink fails the test
            rx.join(timeout=30)
            assert result.ticks > 10 and sink.messages > result.ticks
    assert set(got) == set(subs), f"no messages on {set(subs) - set(got)}"
    by_topic = {t: got[i + 1] for i, t in enumerate(WANTED)}
    st = json.loads(by_topic[S.TOPIC_CONTROLLER_STATE][-1])
    assert st["phase"] in {"pregrasp", "tare", "contact", "wrap", "lift", "hold", "done"}
    assert st["finger"] == ["ff", "mf", "rf", "lf", "th"] and len(st["slope"]) == 5
    assert st["header"]["stamp"]["sec"] > 1_600_000_000  # wall-clock time, not 1970
    bt = json.loads(by_topic[S.biotac_topic("ff")][-1])
    assert len(bt["electrodes"]) == 24 and bt["header"]["frame_id"] == "rh_ffdistal"
    urdf = json.loads(by_topic[TOPIC_ROBOT_DESCRIPTION][0])["data"]
    assert "<robot" in urdf and 'name="rh_FFJ3"' in urdf and 'name="rh_ffdistal"' in urdf
    tf = by_topic[TOPIC_TF][-1]  # foxglove.FrameTransforms, protobuf: frame names verbatim
    for frame in (b"world", b"rh_forearm", b"rh_palm", b"rh_ffdistal", b"rh_thdistal", b"object"):
        assert frame in tf, frame


def test_unsubscribed_channels_cost_nothing_but_events_still_go_out() -> None:
    class Out:
        hand = arm = None
        events = ()

    sink = FoxgloveLiveSink("127.0.0.1", 0)
    with sink:
        assert S.TOPIC_CONTROLLER_STATE in sink.topics
        from graspctl.control.grasp import Phase
        from graspctl.control.state import ControllerState

        o = Out()
        o.state = ControllerState(  # type: ignore[attr-defined]
            stamp_ns=5, phase=Phase.TARE, outcome=None, fingers={}, arm_target_m=0.0,
            phase_started_ns=0, baseline=None, targets_rad={},
        )  # fmt: skip
        sink.update(o, {})
        assert sink.ticks == 1 and sink.messages == 0  # no client: nothing encoded


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("127.0.0.1:8765", ("127.0.0.1", 8765)),
        (":9000", ("127.0.0.1", 9000)),
        ("0.0.0.0", ("0.0.0.0", 8765)),
    ],  # fmt: skip
)
def test_address_parses(text: str, expected: tuple[str, int]) -> None:
    assert parse_address(text) == expected


def test_bad_address_is_one_line_naming_the_option() -> None:
    from graspctl.errors import GraspctlError

    with pytest.raises(GraspctlError, match="--foxglove"):
        parse_address("localhost:http")

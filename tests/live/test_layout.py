"""The shipped Foxglove layout: every panel's topic is in a fresh log (or, for the 3D panel's
/tf and /robot_description, served live), its fields exist, and the slope panel states the
simulator's threshold."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from graspctl.profiles import load_rig
from graspctl.recording import open_log
from graspctl.recording import schemas as S
from graspctl.session import TrialSetup, open_trial

LAYOUT = Path(__file__).parents[2] / "foxglove" / "graspctl_layout.json"
LIVE_ONLY = {"/tf", "/robot_description"}  # the 3D view: served by --foxglove, not in the log


def _panel_paths(layout: dict[str, Any]) -> dict[str, list[str]]:
    """Panel id -> the message paths / topics it reads."""
    out: dict[str, list[str]] = {}
    for pid, cfg in layout["configById"].items():
        paths = [p["value"] for p in cfg.get("paths", [])]
        if "topicPath" in cfg:
            paths.append(cfg["topicPath"])
        paths.extend(cfg.get("topics", {}))
        paths.extend(lay["topic"] for lay in cfg.get("layers", {}).values() if "topic" in lay)
        out[pid] = paths
    return out


def _split(path: str) -> tuple[str, str | None]:
    m = re.match(r"^(/[^.{]+)(?:\{[^}]*\})?(?:\.([A-Za-z0-9_]+))?", path)
    assert m is not None, path
    return m.group(1), m.group(2)


@pytest.fixture(scope="module")
def fresh_log(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    log = tmp_path_factory.mktemp("layout") / "bottle.mcap"
    setup = TrialSetup(rig_name="sim", object_name="bottle", seed=0, log_path=log,
                       max_duration_s=2.0)  # fmt: skip
    with open_trial(setup) as trial:
        trial.run()
    with open_log(log) as lg:
        return dict(lg.topics())


def test_every_panel_reads_a_topic_and_field_of_a_fresh_log(fresh_log: dict[str, str]) -> None:
    layout = json.loads(LAYOUT.read_text())
    panels = _panel_paths(layout)
    for pid in ("Plot!slope", "Plot!slip", "RawMessages!slip_events", "3D!hand"):
        assert panels.get(pid), f"layout lacks {pid}"
    for pid, paths in panels.items():
        for p in paths:
            topic, field = _split(p)
            if topic in LIVE_ONLY:
                continue
            assert topic in fresh_log, f"{pid}: {topic} not in the log ({sorted(fresh_log)})"
            schema = fresh_log[topic]
            if field is not None and schema in S.DEFINITIONS:
                names = {s.path.split(".")[0].split("[")[0] for s in S.slots(schema)}
                assert field in names, f"{pid}: {p}: {schema} has no field {field}"


def test_every_panel_topic_is_served_live() -> None:
    pytest.importorskip("foxglove")
    import mujoco

    from graspctl.live.foxglove_sink import FoxgloveLiveSink
    from graspctl.live.hand_model import HandModel
    from graspctl.profiles import load_object
    from graspctl.rig.sim.placement import sample_placement
    from graspctl.rig.sim.scene import build_mjcf

    rig, obj = load_rig("sim"), load_object("bottle")
    model = mujoco.MjModel.from_xml_string(build_mjcf(rig, obj, sample_placement(obj, 0)))
    with FoxgloveLiveSink("127.0.0.1", 0, hand_model=HandModel(model)) as sink:
        live = set(sink.topics)
    for pid, paths in _panel_paths(json.loads(LAYOUT.read_text())).items():
        for p in paths:
            assert _split(p)[0] in live, f"{pid}: {p} not served live"


def test_slope_panel_states_the_simulators_threshold() -> None:
    title = json.loads(LAYOUT.read_text())["configById"]["Plot!slope"]["title"]
    slip = load_rig("sim").control.slip
    m = re.search(r"threshold \(sim: ([0-9.]+) S/s, (\w+)\)", title)
    assert m is not None, title
    assert float(m.group(1)) == slip.threshold and m.group(2) == slip.direction

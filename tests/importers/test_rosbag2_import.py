"""ROS 2 bags made here with rosbags' rosbag2 writer (MCAP and sqlite3 storage) -> graspctl
import -> analyze; a foreign MCAP given straight to analyze; a graspctl log given to import."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.frames import FINGERS, SHADOW_ABSENT_PDC
from graspctl.recording import open_log

from . import synthetic as syn

if os.environ.get("CI") != "true":
    pytest.importorskip("rosbags")

runner = CliRunner()
START_NS = 1_700_000_000_000_000_000


def write_bag2(
    path: Path,
    *,
    storage: str = "mcap",
    slip: bool = True,
    absent_finger: str | None = "lf",
    joints: bool = True,
) -> Path:
    """A rosbag2 folder at ``path``: /rh/tactile BiotacAll at 100 Hz (ROS 2 names, every finger
    the same press, ``absent_finger`` with Shadow's absent PDC and no electrodes) and
    /joint_states; returns the storage file inside it."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from graspctl.importers.bags import shadow_types

    ts = get_typestore(Stores.ROS2_HUMBLE)
    ts.register(shadow_types())
    t = ts.types
    biotac, all_ = t["sr_robot_msgs/msg/Biotac"], t["sr_robot_msgs/msg/BiotacAll"]
    header, time, js = (
        t["std_msgs/msg/Header"],
        t["builtin_interfaces/msg/Time"],
        t["sensor_msgs/msg/JointState"],
    )
    pdc = syn.pdc_counts(slip)
    el = syn.electrodes(pdc)
    pac = syn.pac_samples(len(pdc))
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        tc = w.add_connection("/rh/tactile", all_.__msgtype__, typestore=ts)
        jc = w.add_connection("/joint_states", js.__msgtype__, typestore=ts) if joints else None
        for i in range(len(pdc)):
            st = START_NS + i * 10_000_000
            hdr = header(stamp=time(sec=st // 10**9, nanosec=st % 10**9), frame_id="rh_palm")
            tact = [
                biotac(
                    pac0=int(pac[i, 0]),
                    pac1=int(pac[i, 1]),
                    pac=pac[i].astype(np.int16),
                    pdc=SHADOW_ABSENT_PDC if f == absent_finger else int(pdc[i]),
                    tac=2000,
                    tdc=2500,
                    electrodes=np.zeros(0, np.int16)
                    if f == absent_finger
                    else el[i].astype(np.int16),
                )
                for f in FINGERS
            ]
            w.write(tc, st, ts.serialize_cdr(all_(header=hdr, tactiles=tact), all_.__msgtype__))
            if jc is not None:
                m = js(
                    header=hdr,
                    name=["rh_FFJ1", "rh_FFJ2", "rh_THJ5"],
                    position=np.array([0.1, 0.2, 0.01 * i]),
                    velocity=np.zeros(3),
                    effort=np.array([0.0, 0.5, 1.0]),
                )
                w.write(jc, st, ts.serialize_cdr(m, js.__msgtype__))
    (store,) = [p for p in path.iterdir() if p.suffix in (".mcap", ".db3")]
    return store


def _import(args: list[str]) -> dict[str, Any]:
    r = runner.invoke(app, ["import", *args, "--json"])
    assert r.exit_code == 0, r.output
    out: dict[str, Any] = json.loads(r.stdout)
    return out


def _analyze(log: Path, *extra: str) -> dict[str, Any]:
    r = runner.invoke(app, ["analyze", str(log), "--json", *extra])
    assert r.exit_code == 0, r.output
    doc: dict[str, Any] = json.loads(r.stdout)
    assert not doc["failed"]
    entry: dict[str, Any] = doc["logs"][0]
    return entry


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A slip bag (MCAP storage) and a calm one: their folders and their .mcap files."""
    d = tmp_path_factory.mktemp("bags2")
    slip_mcap = write_bag2(d / "grasp", slip=True)
    calm_mcap = write_bag2(d / "calm", slip=False)
    return {"slip_dir": d / "grasp", "slip": slip_mcap, "calm": calm_mcap}


def _slip_found(entry: dict[str, Any]) -> None:
    lo, hi = (syn.SLIP_S - 0.1) * 1e9, (syn.SLIP_S + 0.3) * 1e9
    for f in ("ff", "mf", "rf", "th"):
        ev = entry["slopes"][f]["pdc"]["events"]
        assert ev, (f, entry["slopes"][f]["pdc"])
        assert all(lo <= e["window_start_ns"] <= hi for e in ev)
    assert entry["slopes"]["lf"]["pdc"]["signal"] == "absent"


def test_mcap_file_imports_and_analyze_finds_the_slip(
    bags: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "grasp.mcap"
    res = _import([str(bags["slip"]), "-o", str(out)])
    assert res["source_format"] == "rosbag2"
    assert res["frames"] == {f: 400 for f in FINGERS}
    assert res["joint_states"] == 400
    assert res["channels"]["ff"] == dict.fromkeys(("pdc", "tdc", "tac", "electrodes", "pac"), True)
    assert not any(res["channels"]["lf"].values())
    with open_log(out) as lg:
        assert lg.metadata["source"]["format"] == "rosbag2"
        assert lg.metadata["source"]["start_unix_ns"] == START_NS
        s = lg.biotac("ff")
        pdc = syn.pdc_counts()
        np.testing.assert_array_equal(s.pdc, pdc)
        np.testing.assert_array_equal(s.electrodes, syn.electrodes(pdc))
        np.testing.assert_array_equal(s.pac, syn.pac_samples(400).reshape(-1))
        assert np.all(lg.biotac("lf").pdc == SHADOW_ABSENT_PDC)
        np.testing.assert_allclose(lg.joints().position[:, 2], 0.01 * np.arange(400))
    _slip_found(_analyze(out))


def test_calm_bag_has_no_slip(bags: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "calm.mcap"
    _import([str(bags["calm"]), "-o", str(out)])
    calm = _analyze(out)
    assert calm["n_slip_events"] == 0
    assert calm["slopes"]["ff"]["pdc"]["signal"] == "ok"


def test_bag_folder_imports_beside_it(bags: dict[str, Path]) -> None:
    res = _import([str(bags["slip_dir"])])
    assert res["log"] == str(bags["slip_dir"].parent / "grasp.mcap")
    assert res["frames"]["ff"] == 400


def test_sqlite3_bag_without_joints_imports(tmp_path: Path) -> None:
    db = write_bag2(tmp_path / "sq", storage="sqlite3", joints=False, absent_finger=None)
    assert db.suffix == ".db3"
    res = _import([str(db), "-o", str(tmp_path / "sq.mcap")])
    assert res["joint_states"] == 0 and res["warnings"]
    assert all(all(ch.values()) for ch in res["channels"].values())
    # every finger has a sensor here, lf included: its slip is found like the others'
    assert _analyze(tmp_path / "sq.mcap")["slopes"]["lf"]["pdc"]["events"]


def test_foreign_mcap_is_analysed_straight(bags: dict[str, Path]) -> None:
    """analyze given a ros2 bag's MCAP imports it in memory and analyses that; the entry is
    named by the file given, with a warning saying it was imported."""
    entry = _analyze(bags["slip"])
    assert entry["path"] == str(bags["slip"])
    _slip_found(entry)
    assert any("graspctl import" in w for w in entry["warnings"])
    assert not list(bags["slip"].parent.glob("*.graspctl.mcap"))  # nothing written beside it


def test_foreign_mcap_without_tactile_is_one_line(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    s = ts.types["std_msgs/msg/String"]
    with Writer(tmp_path / "chat", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/chatter", s.__msgtype__, typestore=ts)
        w.write(c, 1, ts.serialize_cdr(s(data="hi"), s.__msgtype__))
    (mcap,) = (tmp_path / "chat").glob("*.mcap")
    r = runner.invoke(app, ["analyze", str(mcap)])
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(mcap) in lines[0] and "/rh/tactile" in lines[0]


def test_graspctl_log_given_to_import_is_refused(bags: dict[str, Path], tmp_path: Path) -> None:
    log = tmp_path / "g.mcap"
    _import([str(bags["slip"]), "-o", str(log)])
    r = runner.invoke(app, ["import", str(log), "-o", str(tmp_path / "again.mcap")])
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "already a graspctl log" in lines[0] and str(log) in lines[0]
    assert not (tmp_path / "again.mcap").exists()

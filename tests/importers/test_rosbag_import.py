"""A ROS 1 bag made here with rosbags' writer -> graspctl import -> open_log and analyze."""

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
START_NS = 1_700_000_000_000_000_000  # a wall-clock start, as on a real rig


def _types() -> Any:
    from rosbags.typesys import Stores, get_typestore

    from graspctl.importers.rosbag1 import shadow_types

    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(shadow_types())
    return ts


def write_bag(
    path: Path, *, slip: bool = True, absent_finger: str | None = "lf", joints: bool = True
) -> None:
    """/rh/tactile BiotacAll at 100 Hz (every finger the same press; ``absent_finger``
    reports Shadow's absent PDC and no electrodes) and /joint_states at 100 Hz."""
    from rosbags.rosbag1 import Writer

    ts = _types()
    t = ts.types
    biotac, all_, header, time = (
        t["sr_robot_msgs/msg/Biotac"],
        t["sr_robot_msgs/msg/BiotacAll"],
        t["std_msgs/msg/Header"],
        t["builtin_interfaces/msg/Time"],
    )
    js = t["sensor_msgs/msg/JointState"]
    pdc = syn.pdc_counts(slip)
    el = syn.electrodes(pdc)
    pac = syn.pac_samples(len(pdc))
    names = ["rh_FFJ1", "rh_FFJ2", "rh_THJ5"]
    with Writer(path) as w:
        tc = w.add_connection("/rh/tactile", all_.__msgtype__, typestore=ts)
        jc = w.add_connection("/joint_states", js.__msgtype__, typestore=ts) if joints else None
        for i in range(len(pdc)):
            st = START_NS + int(round(i * 1e9 / syn.RATE_HZ))
            hdr = header(seq=i, stamp=time(sec=st // 10**9, nanosec=st % 10**9), frame_id="")
            tact = []
            for f in FINGERS:
                gone = f == absent_finger
                tact.append(
                    biotac(
                        pac0=int(pac[i, 0]),
                        pac1=int(pac[i, 1]),
                        pac=pac[i].astype(np.int16),
                        pdc=SHADOW_ABSENT_PDC if gone else int(pdc[i]),
                        tac=2000,
                        tdc=2500,
                        electrodes=np.zeros(0 if gone else 24, np.int16)
                        if gone
                        else el[i].astype(np.int16),
                    )
                )
            w.write(tc, st, ts.serialize_ros1(all_(header=hdr, tactiles=tact), all_.__msgtype__))
            if jc is not None:
                m = js(
                    header=hdr,
                    name=names,
                    position=np.array([0.1, 0.2, 0.01 * i]),
                    velocity=np.zeros(3),
                    effort=np.array([0.0, 0.5, 1.0]),
                )
                w.write(jc, st, ts.serialize_ros1(m, js.__msgtype__))


def _import(args: list[str]) -> dict[str, Any]:
    r = runner.invoke(app, ["import", *args, "--json"])
    assert r.exit_code == 0, r.output
    out: dict[str, Any] = json.loads(r.stdout)
    return out


def _analyze(log: Path, *extra: str) -> dict[str, Any]:
    r = runner.invoke(app, ["analyze", str(log), "--json", *extra])
    assert r.exit_code == 0, r.output
    doc: dict[str, Any] = json.loads(r.stdout)
    entry: dict[str, Any] = doc["logs"][0]
    return entry


@pytest.fixture(scope="module")
def imported(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any], Path]:
    """A slip bag and a calm one, imported once for the module: (slip log, its import result,
    calm log)."""
    d = tmp_path_factory.mktemp("bags")
    write_bag(d / "grasp.bag", slip=True)
    write_bag(d / "calm.bag", slip=False)
    res = _import([str(d / "grasp.bag")])
    _import([str(d / "calm.bag")])
    return d / "grasp.mcap", res, d / "calm.mcap"


def test_bag_imports_and_reads_back(imported: tuple[Path, dict[str, Any], Path]) -> None:
    log, res, _ = imported
    assert res["log"] == str(log)
    assert res["frames"] == {f: 400 for f in FINGERS}
    assert res["joint_states"] == 400
    assert res["channels"]["ff"] == dict.fromkeys(("pdc", "tdc", "tac", "electrodes", "pac"), True)
    # lf reports Shadow's absent PDC: no sensor, every channel absent
    assert not any(res["channels"]["lf"].values())
    with open_log(log) as lg:
        meta = lg.metadata
        assert meta["source"]["format"] == "rosbag1"
        assert meta["source"]["start_unix_ns"] == START_NS
        assert meta["biotac_channels"]["lf"]["electrodes"] is False
        s = lg.biotac("ff")
        assert s.stamp_ns[0] == 0 and s.stamp_ns[-1] == 3_990_000_000
        pdc = syn.pdc_counts()
        np.testing.assert_array_equal(s.pdc, pdc)
        np.testing.assert_array_equal(s.electrodes, syn.electrodes(pdc))
        np.testing.assert_array_equal(s.pac, syn.pac_samples(400).reshape(-1))
        assert np.all(np.diff(s.pac_offsets) == 20)
        # the frame's last PAC sample is at the frame stamp, at Shadow's 2 kHz
        assert s.pac_stamp_ns[19] == s.stamp_ns[0]
        assert np.all(lg.biotac("lf").pdc == SHADOW_ABSENT_PDC)
        j = lg.joints()
        assert j.position.shape == (400, 3)
        np.testing.assert_allclose(j.position[:, 2], 0.01 * np.arange(400))


def test_bag_slip_is_found_by_analyze(imported: tuple[Path, dict[str, Any], Path]) -> None:
    log, _, calm_log = imported
    slip = _analyze(log)
    calm = _analyze(calm_log)
    ev = slip["slopes"]["ff"]["pdc"]["events"]
    assert ev, slip["slopes"]["ff"]["pdc"]
    lo, hi = (syn.SLIP_S - 0.1) * 1e9, (syn.SLIP_S + 0.3) * 1e9
    assert all(lo <= e["window_start_ns"] <= hi for e in ev)
    # 4 fingers with a sensor (lf absent), each slips once at least
    assert {
        e["finger"] for f in ("ff", "mf", "rf", "th") for e in slip["slopes"][f]["pdc"]["events"]
    } == {"ff", "mf", "rf", "th"}
    assert slip["n_slip_events"] >= 4
    assert calm["n_slip_events"] == 0
    assert calm["slopes"]["ff"]["pdc"]["signal"] == "ok"
    # the absent finger is flagged absent, not a silent 0
    assert slip["slopes"]["lf"]["pdc"]["signal"] == "absent"
    el = _analyze(log, "-c", "electrodes")
    assert el["slopes"]["ff"]["electrodes"]["events"]


def test_bag_without_tactile_topic_is_one_line(
    imported: tuple[Path, dict[str, Any], Path], tmp_path: Path
) -> None:
    bag = imported[0].with_suffix(".bag")
    r = runner.invoke(
        app, ["import", str(bag), "--tactile-topic", "/lh/tactile", "-o", str(tmp_path / "o.mcap")]
    )
    assert r.exit_code == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert "/lh/tactile" in r.stderr and "/rh/tactile" in r.stderr  # names what the bag has


def test_not_a_bag_is_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 50)
    r = runner.invoke(app, ["import", str(bad)])
    assert r.exit_code == 2
    assert len(r.stderr.strip().splitlines()) == 1 and str(bad) in r.stderr


def test_existing_output_needs_force(tmp_path: Path) -> None:
    bag = tmp_path / "g.bag"
    write_bag(bag, joints=False)
    res = _import([str(bag)])
    assert res["joint_states"] == 0 and res["warnings"]
    r = runner.invoke(app, ["import", str(bag)])
    assert r.exit_code == 2 and "--force" in r.stderr
    _import([str(bag), "--force"])


def test_bag_with_an_older_biotac_layout_decodes_by_its_own_definition(tmp_path: Path) -> None:
    """An older sr_robot_msgs/Biotac (pac0, pac1, pdc, tac, tdc: no pac[], no electrodes): the
    bag's own definition decodes it; electrodes are marked absent, PAC is pac0/pac1."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(
        get_types_from_msg(
            "int16 pac0\nint16 pac1\nint16 pdc\nint16 tac\nint16 tdc\n", "sr_robot_msgs/msg/Biotac"
        )
        | get_types_from_msg("Header header\nBiotac[5] tactiles\n", "sr_robot_msgs/msg/BiotacAll")
    )
    t = ts.types
    bt, ba = t["sr_robot_msgs/msg/Biotac"], t["sr_robot_msgs/msg/BiotacAll"]
    hdr_t, time_t = t["std_msgs/msg/Header"], t["builtin_interfaces/msg/Time"]
    pdc = syn.pdc_counts()
    bag = tmp_path / "old.bag"
    with Writer(bag) as w:
        c = w.add_connection("/rh/tactile", ba.__msgtype__, typestore=ts)
        for i in range(len(pdc)):
            st = START_NS + i * 10_000_000
            m = ba(
                header=hdr_t(seq=i, stamp=time_t(sec=st // 10**9, nanosec=st % 10**9), frame_id=""),
                tactiles=[bt(pac0=2048 + i % 3, pac1=2050, pdc=int(pdc[i]), tac=1, tdc=2)] * 5,
            )
            w.write(c, st, ts.serialize_ros1(m, ba.__msgtype__))
    res = _import([str(bag)])
    assert res["channels"]["ff"] == {
        "pdc": True, "tdc": True, "tac": True, "electrodes": False, "pac": True
    }  # fmt: skip
    with open_log(tmp_path / "old.mcap") as lg:
        s = lg.biotac("ff")
        np.testing.assert_array_equal(s.pdc, pdc)
        assert s.electrodes.shape == (400, 0)
        np.testing.assert_array_equal(s.pac[:4], [2048, 2050, 2049, 2050])
    a = _analyze(tmp_path / "old.mcap")
    assert a["slopes"]["ff"]["pdc"]["events"]
    assert (
        _analyze(tmp_path / "old.mcap", "-c", "electrodes")["slopes"]["ff"]["electrodes"]["signal"]
        == "absent"
    )

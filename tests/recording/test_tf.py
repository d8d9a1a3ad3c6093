"""The hand in a simulated trial's log (issue 13 item 2, "after"): /robot_description is a URDF
naming the links /tf places, and /tf puts a fingertip and the object where the simulator had
them at the same instant (within 1 mm), decoded by rosbags, not by graspctl's reader."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from graspctl.recording import schemas as S
from graspctl.session import TrialSetup, open_trial

pytest.importorskip("rosbags")  # a dev dependency: installed in CI

TIP_BODY, TIP_LINK = "ff_distal", "rh_ffdistal"


class _SimPoses:
    """A trial display that notes, per tick, where the simulator's own state puts the
    fingertip and the object: forward kinematics on a copy of its full qpos (every joint,
    the arm's slides, the object's free joint), keyed by the tick's joint-state stamp."""

    def __init__(self, rig: Any) -> None:
        import mujoco

        self._mj = mujoco
        self.m, self.d = rig.physics
        self.copy = mujoco.MjData(self.m)
        self.tip = self.m.body(TIP_BODY).id
        self.obj = self.m.body("object").id
        self.at: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def update(self, output: Any, extra: Any) -> None:
        self.copy.qpos[:] = self.d.qpos
        self._mj.mj_kinematics(self.m, self.copy)
        stamp = extra["joints"].stamp_ns
        self.at[stamp] = (self.copy.xpos[self.tip].copy(), self.copy.xpos[self.obj].copy())


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, _SimPoses]:
    log = tmp_path_factory.mktemp("tf") / "bottle.mcap"
    with open_trial(TrialSetup(log_path=log, max_duration_s=2.0, seed=4)) as trial:
        poses = _SimPoses(trial.rig)
        trial.run(display=poses)
    return log, poses


def _messages(log: Path, topic: str) -> list[tuple[int, Any]]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)  # the standard definitions, not the log's text
    out = []
    with Reader(log) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for c, t, raw in reader.messages(connections=conns):
            out.append((t, ts.deserialize_cdr(raw, c.msgtype)))
    return out


def _rot(q: Any) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _world(tf: Any, link: str) -> np.ndarray:
    """The link's origin in the world, walking /tf's parents up from the link."""
    by_child = {t.child_frame_id: t for t in tf.transforms}
    p = np.zeros(3)
    while link != "world":
        t = by_child[link]
        tr = t.transform.translation
        p = _rot(t.transform.rotation) @ p + np.array([tr.x, tr.y, tr.z])
        link = t.header.frame_id
    return p


def test_tf_places_fingertip_and_object_where_the_simulator_had_them(
    sim_log: tuple[Path, _SimPoses],
) -> None:
    log, poses = sim_log
    msgs = _messages(log, S.TOPIC_TF)
    (_t0, desc), *_ = _messages(log, S.TOPIC_ROBOT_DESCRIPTION) or [(0, None)]
    assert desc is not None
    stamps = [m.transforms[0].header.stamp.sec * 10**9 + m.transforms[0].header.stamp.nanosec
              for _t, m in msgs]  # fmt: skip
    span_s = (stamps[-1] - stamps[0]) / 1e9
    assert span_s > 1.5
    rate = (len(msgs) - 1) / span_s
    assert 20 <= rate <= 50, rate  # bounded, not one per tick
    tip_err, obj_err, moved = [], [], []
    for s, (_t, m) in zip(stamps, msgs, strict=True):
        assert {t.header.stamp.sec * 10**9 + t.header.stamp.nanosec for t in m.transforms} == {s}
        assert s in poses.at, "a /tf stamp that is no tick's joint state"
        tip, obj = poses.at[s]
        tip_err.append(float(np.linalg.norm(_world(m, TIP_LINK) - tip)))
        obj_err.append(float(np.linalg.norm(_world(m, "object") - obj)))
        moved.append(tip)
        for t in m.transforms:
            q = t.transform.rotation
            assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, abs_tol=1e-9)
    assert max(tip_err) < 1e-3, max(tip_err)
    assert max(obj_err) < 1e-3, max(obj_err)
    travel = float(np.linalg.norm(moved[-1] - moved[0]))
    assert travel > 5e-3, "the fingertip never moved: the comparison proves nothing"


def test_robot_description_is_a_urdf_of_the_links_tf_places(
    sim_log: tuple[Path, _SimPoses],
) -> None:
    log, _poses = sim_log
    ((t, desc),) = _messages(log, S.TOPIC_ROBOT_DESCRIPTION)
    (t_tf, tf), *_ = _messages(log, S.TOPIC_TF)
    assert t <= t_tf  # at the trial's start, before any transform
    root = ET.fromstring(desc.data)
    assert root.tag == "robot"
    links = {e.get("name") for e in root.findall("link")}
    children = {x.child_frame_id for x in tf.transforms}
    parents = {x.header.frame_id for x in tf.transforms}
    assert TIP_LINK in children and "object" in children and "rh_palm" in children
    assert links == children | parents
    joints = {(j.find("parent").get("link"), j.find("child").get("link"))  # type: ignore[union-attr]
              for j in root.findall("joint")}  # fmt: skip
    assert joints == {(x.header.frame_id, x.child_frame_id) for x in tf.transforms}


def _batch_row_by_row(hm: Any, names: list[str], pos: np.ndarray, h: Any, op: Any, oq: Any) -> Any:
    """HandModel.transforms_batch as it was written before issue 14 (one row at a time)."""
    mj, m, d = hm._mj, hm.m, hm.d
    n = pos.shape[0]
    pairs = [(k, hm._hinge_qadr[j]) for k, j in enumerate(names) if j in hm._hinge_qadr]
    cols = np.array([k for k, _ in pairs], dtype=np.intp)
    adrs = np.array([a for _, a in pairs], dtype=np.intp)
    ids = hm._ids
    xpos, xquat, xmat = (np.empty((n, len(ids) + 1, w)) for w in (3, 4, 9))
    q = d.qpos
    rot = np.empty(9)
    for i in range(n):
        row = pos[i, cols]
        ok = np.isfinite(row)
        q[adrs[ok]] = row[ok]
        if h is not None:
            q[hm._arm_z] = hm._q0[hm._arm_z] + h[i]
        if op is not None and oq is not None:
            mj.mju_quat2Mat(rot, oq[i])
            q[hm._obj_q : hm._obj_q + 3] = op[i] - rot.reshape(3, 3) @ hm._obj_ipos
            q[hm._obj_q + 3 : hm._obj_q + 7] = oq[i]
        mj.mj_kinematics(m, d)
        for x, src in ((xpos, d.xpos), (xquat, d.xquat), (xmat, d.xmat)):
            x[i, :-1] = src[ids]
            x[i, -1] = src[0]
    pidx = np.array([len(ids) if p == 0 else int(np.flatnonzero(ids == p)[0]) for p in hm.parents])
    pq, cq = xquat[:, pidx].reshape(-1, 4), xquat[:, :-1].reshape(-1, 4)
    rp = xmat[:, pidx].reshape(-1, 9)
    dx = (xpos[:, :-1] - xpos[:, pidx]).reshape(-1, 3, 1)
    t = np.matmul(rp.reshape(-1, 3, 3).transpose(0, 2, 1), dx)[:, :, 0]
    from graspctl.live.hand_model import _quat_conj, _quat_mul

    qr = _quat_mul(_quat_conj(pq), cq)
    return t.reshape(n, -1, 3), np.concatenate([qr[:, 1:], qr[:, :1]], axis=1).reshape(n, -1, 4)


def test_transforms_batch_gives_the_row_by_row_bits() -> None:
    """The batch fills qpos in whole columns (issue 14): the same bits as one row at a time,
    a NaN keeping its column's last value (from an earlier batch too), qpos left as the
    last row's."""
    from graspctl.live.hand_model import model_for_trial
    from graspctl.profiles import load_object, load_rig
    from graspctl.rig.sim import SimRig

    rig_p, obj = load_rig("sim"), load_object("bottle")
    with SimRig(rig_p, obj, 3) as rig:
        a, b = model_for_trial(rig, rig_p, obj, 3), model_for_trial(rig, rig_p, obj, 3)
        names = sorted(a._hinge_qadr) + ["not_a_joint"]
        rng = np.random.default_rng(7)
        for n in (6, 1, 5):
            pos = rng.uniform(-0.2, 1.2, (n, len(names)))
            pos[rng.random(pos.shape) < 0.3] = np.nan
            pos[:2, 0] = np.inf
            h = rng.uniform(0.0, 0.1, n)
            op = rng.normal(0.0, 0.1, (n, 3))
            oq = rng.normal(size=(n, 4))
            oq /= np.linalg.norm(oq, axis=1)[:, None]
            for args in ((h, op, oq), (None, None, None)):
                got = a.transforms_batch(names, pos, *args)
                want = _batch_row_by_row(b, names, pos, *args)
                for x, y in zip(got, want, strict=True):
                    assert x.shape == y.shape and x.tobytes() == y.tobytes()
                assert a.d.qpos.tobytes() == b.d.qpos.tobytes()

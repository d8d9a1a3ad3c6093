"""The hand in the log: ``/robot_description`` (URDF) once and ``/tf`` at a bounded rate.

Written only for a simulated trial, where the recorder is given the scene's hand model
(:class:`graspctl.live.hand_model.HandModel`, the one the live Foxglove view uses): its URDF
goes out once at stamp 0 (the trial's start) as ``std_msgs/msg/String``, and every link's
pose in its URDF parent (world -> forearm -> palm -> ... -> distal, world -> object) as one
``tf2_msgs/msg/TFMessage`` per ``rate_hz`` of trial time.

Nothing of it runs in the trial loop: the transforms are computed where the chunk is encoded
(the recorder's worker, or the chunk boundary when it encodes inline) from the chunk's own
recorded frames, by MuJoCo forward kinematics on the hand model's private ``MjData``: a /tf
message is stamped with the joint state it uses, with the latest arm state and object truth
at or before that stamp. A joint state whose tick's arm or truth has not reached the chunk yet
(a chunk boundary falls inside a tick) waits for the next chunk, so every message uses its own
tick's measurements; the last chunk (``Pending.final``) writes what is left.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from graspctl.frames import ArmState, JointState
from graspctl.recording import schemas as S
from graspctl.recording.cdr import Slot
from graspctl.recording.tactile import table

if TYPE_CHECKING:
    from graspctl.recording.arm_truth import TruthPoses
    from graspctl.recording.container import ChannelRecords
    from graspctl.recording.encoders import BatchEncoder, Pending

_NS = 1_000_000_000
_STAMP_FIELDS = ("header.stamp.sec", "header.stamp.nanosec")
_POSE_FIELDS = tuple(f"transform.{p}.{c}" for p, cs in (("translation", "xyz"), ("rotation", "xyzw"))
                     for c in cs)  # fmt: skip


def _runs(dt: np.dtype[Any], nl: int) -> list[tuple[int, int]] | None:
    """Per link, the byte offsets of its [sec, nanosec] and its 7 pose doubles in a /tf
    record of dtype ``dt`` when each lies end to end (it does: CDR packs them so), else None.
    Cached per dtype: ``dtype.fields`` builds a new mapping of ~300 fields at each access."""
    if dt in _RUNS:
        return _RUNS[dt]
    by_name = dt.fields
    assert by_name is not None
    out: list[tuple[int, int]] | None = []
    for k in range(nl):
        pre = f"transforms[{k}]."
        st = [by_name[pre + f][:2] for f in _STAMP_FIELDS]
        po = [by_name[pre + f][:2] for f in _POSE_FIELDS]
        s0, p0 = st[0][1], po[0][1]
        if (
            st[0][0] != np.dtype("<i4")
            or st[1][0] != np.dtype("<u4")
            or st[1][1] != s0 + 4
            or any(ft != np.dtype("<f8") or off != p0 + 8 * i for i, (ft, off) in enumerate(po))
        ):
            out = None
        if out is None:
            break
        out.append((s0, p0))
    if len(_RUNS) > 64:
        _RUNS.clear()
    _RUNS[dt] = out
    return out


_RUNS: dict[np.dtype[Any], list[tuple[int, int]] | None] = {}


def _byte_columns(dt: np.dtype[Any], nl: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The byte columns of a /tf record (dtype ``dt``) that hold each link's [sec, nanosec]
    (nl, 8) and its 7 pose doubles (nl, 56), from :func:`_runs`; None where it has none.
    Every link is then written by one fancy-indexed copy of the records' bytes (48 strided
    views a chunk, ~10 us each to make, took more than the copies)."""
    got = _COLUMNS.get(dt)
    if got is None:
        runs = _runs(dt, nl)
        if runs is None:
            return None
        st = np.array([s for s, _p in runs], np.intp)[:, None] + np.arange(8)
        po = np.array([p for _s, p in runs], np.intp)[:, None] + np.arange(56)
        if len(_COLUMNS) > 64:
            _COLUMNS.clear()
        got = _COLUMNS[dt] = (st, po)
    return got


_COLUMNS: dict[np.dtype[Any], tuple[np.ndarray, np.ndarray]] = {}


def tf_slots(n_transforms: int) -> tuple[Slot, ...]:
    """TFMessage's layout with its ``transforms`` sequence unrolled for one count: the count
    prefix (a 'seq' slot with no elements of its own, its ``#n`` set to the count), then each
    TransformStamped's fields as ``transforms[k].header.stamp.sec`` ... (CDR aligns each
    field by itself, so an unrolled sequence of structs has the same bytes)."""
    out = [Slot("transforms", "uint8", "seq")]
    # flatten(prefix=p) gives p + each path of the message's own slots: parsed once, not per
    # transform (24 parses of the definitions took ~6 ms a trial at the recorder's start)
    one = S.slots(S.TRANSFORM_STAMPED)
    for k in range(n_transforms):
        pre = f"transforms[{k}]."
        out.extend(Slot(pre + sl.path, sl.prim, sl.kind, sl.count) for sl in one)
    return tuple(out)


class TfTrack:
    """/robot_description and /tf of one log, fed chunk by chunk (one encoder's worker)."""

    def __init__(self, hand_model: Any, rate_hz: float = 30.0) -> None:
        if not rate_hz > 0:
            raise ValueError(f"tf rate must be > 0 Hz, got {rate_hz}")
        self.model = hand_model
        self.period_ns = round(_NS / rate_hz)
        self.frames: list[tuple[str, str]] = list(hand_model.frames)
        self._next_ns: int | None = None
        self._due: list[JointState] = []  # chosen joint states waiting for their arm/truth
        self._arm: list[ArmState] = []  # recent arm states (the last one used, and newer)
        # recent truth stamps and object poses (the last one used, and newer): arm_truth's
        self._truth: TruthPoses | None = None
        self._names: list[str] | None = None
        self._described = False
        n = len(self.frames)
        self._slots = tf_slots(n)
        enc = [(p.encode(), c.encode()) for p, c in self.frames]
        shape: list[Any] = [0]
        consts: list[tuple[str, Any]] = [("transforms#n", n)]
        for sl in self._slots[1:]:
            head, tail = sl.path.split("].", 1)
            pf, cf = enc[int(head[len("transforms[") :])]
            if tail == "header.frame_id":
                shape.append(len(pf))
                consts.append((sl.path, pf))
            elif tail == "child_frame_id":
                shape.append(len(cf))
                consts.append((sl.path, cf))
            else:
                shape.append(0)
        assert len(shape) == len(self._slots)
        self._shape = tuple(shape)
        self._consts = tuple(consts)

    def encode(
        self,
        enc: BatchEncoder,
        out: dict[int, ChannelRecords],
        p: Pending,
        poses: TruthPoses | None = None,
    ) -> None:
        """The chunk's /tf (and /robot_description at the first); ``poses``: its truth's
        stamps and object poses, as the truth's encoder returned them (None: no truth)."""
        if not self._described:
            self._described = True
            urdf = self.model.urdf().encode()

            def fill_urdf(a: np.ndarray) -> None:
                pass  # the text is the template's constant

            enc._batch(out, S.TOPIC_ROBOT_DESCRIPTION, S.STRING, (len(urdf),),
                       np.zeros(1, np.int64), fill_urdf, (("data", urdf),))  # fmt: skip
        nxt = self._next_ns
        per = self.period_ns
        for j in p.joints:  # the first joint state at or after each tick of a rate_hz grid
            if nxt is None:
                nxt = j.stamp_ns
            if j.stamp_ns >= nxt:
                self._due.append(j)
                nxt += per * (1 + (j.stamp_ns - nxt) // per)
        self._next_ns = nxt
        self._arm.extend(p.arm)
        if poses is not None and poses[0].shape[0]:
            if self._truth is None:
                self._truth = poses
            else:
                st, pq = self._truth
                self._truth = (np.concatenate([st, poses[0]]), np.concatenate([pq, poses[1]]))
        if not self._due:
            return
        if p.final:
            ready, self._due = self._due, []
        else:
            lasts = [int(self._truth[0][-1])] if self._truth is not None else []
            if self._arm:
                lasts.append(self._arm[-1].stamp_ns)
            horizon = min(lasts or [self._due[-1].stamp_ns])
            k = sum(1 for j in self._due if j.stamp_ns <= horizon)
            ready, self._due = self._due[:k], self._due[k:]
        if ready:
            self._encode_rows(enc, out, ready)

    def _encode_rows(
        self, enc: BatchEncoder, out: dict[int, ChannelRecords], rows: list[JointState]
    ) -> None:
        n = len(rows)
        if self._names is None:
            self._names = list(rows[0].position_rad)
        names = self._names
        stamps = np.fromiter((j.stamp_ns for j in rows), np.int64, n)
        try:  # every joint in every row (the simulator): pulled in C
            pos = table([j.position_rad for j in rows], tuple(names), np.float64)
        except KeyError:
            pos = np.array([[j.position_rad.get(k, np.nan) for k in names] for j in rows], float)
        height = None
        if self._arm:
            a_st = np.fromiter((a.stamp_ns for a in self._arm), np.int64, len(self._arm))
            ai = np.maximum(np.searchsorted(a_st, stamps, side="right") - 1, 0)
            height = np.array([self._arm[i].height_m for i in ai.tolist()], float)
            self._arm = self._arm[int(ai[-1]) :]  # keep the last used, for the next rows
        opos = oquat = None
        if self._truth is not None:
            t_st, t_pq = self._truth
            ti = np.maximum(np.searchsorted(t_st, stamps, side="right") - 1, 0)
            pq = t_pq[ti]
            opos, oquat = np.ascontiguousarray(pq[:, :3]), np.ascontiguousarray(pq[:, 3:])
            last = int(ti[-1])
            self._truth = (t_st[last:], t_pq[last:])
        trans, rot = self.model.transforms_batch(names, pos, height, opos, oquat)
        # [sec, nanosec] as uint32: the int32 sec field gets the same low 32 bits
        stamp2 = np.stack([stamps // _NS, stamps % _NS], axis=1).astype(np.uint32)
        pose = np.concatenate([trans, rot], axis=2)  # (n, L, 7): x y z, then x y z w
        nl = len(self.frames)

        def fill(a: np.ndarray) -> None:
            cols = _byte_columns(a.dtype, nl)
            if cols is not None:  # each link's two runs of fields, all links at once
                b = a.view(np.uint8).reshape(n, a.dtype.itemsize)
                b[:, cols[0]] = stamp2.astype("<u4", copy=False).view(np.uint8)[:, None, :]
                b[:, cols[1]] = np.ascontiguousarray(pose, "<f8").view(np.uint8).reshape(n, nl, 56)
                return
            for k in range(nl):
                pre = f"transforms[{k}]."
                for j, f in enumerate(_STAMP_FIELDS):
                    a[pre + f] = stamp2[:, j]
                for j, f in enumerate(_POSE_FIELDS):
                    a[pre + f] = pose[:, k, j]

        enc._batch(out, S.TOPIC_TF, S.TF_MESSAGE, self._shape, stamps, fill, self._consts,
                   slots=self._slots)  # fmt: skip

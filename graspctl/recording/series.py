"""The typed series a log reads back as, and how they are built from decoded blocks.

Pure numpy on :class:`Block` s (one channel's records of one shape, already decoded by the
reader, :mod:`graspctl.recording.reader`): sorted by stamp, names united across blocks, NaN
where a message lacks a pad, joint or finger.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from graspctl.errors import RecordingError
from graspctl.frames import BioTacFrame
from graspctl.recording import schemas as S
from graspctl.recording.cdr import Slot

Blocks = list[tuple[np.ndarray, "Block"]]
"""(log times, Block) per decoded block of one channel, in file order."""


@dataclass(frozen=True)
class LoggedEvent:
    """One /controller/events message (ControlEvent as recorded)."""

    stamp_ns: int
    kind: str
    finger: str | None
    detail: Mapping[str, Any]


# -------------------------------------------------------------------------- typed series ---


@dataclass(frozen=True, eq=False)
class BioTacSeries:
    """One finger's BioTac frames, sorted by stamp. PAC samples are flattened: frame ``i``'s are
    ``pac[pac_offsets[i]:pac_offsets[i+1]]``, stamped ``pac_stamp_ns`` (the frame's rule)."""

    finger: str
    stamp_ns: np.ndarray  # (N,) int64
    pdc: np.ndarray  # (N,) int32
    tdc: np.ndarray
    tac: np.ndarray
    electrodes: np.ndarray  # (N, E) int32
    pac_start_ns: np.ndarray  # (N,) int64
    pac_rate_hz: np.ndarray  # (N,) float64
    pac: np.ndarray  # (M,) int32
    pac_offsets: np.ndarray  # (N+1,) int64

    def __len__(self) -> int:
        return int(self.stamp_ns.shape[0])

    @property
    def pac_stamp_ns(self) -> np.ndarray:
        counts = np.diff(self.pac_offsets)
        i = np.arange(self.pac.shape[0], dtype=np.float64) - np.repeat(
            self.pac_offsets[:-1], counts
        ).astype(np.float64)
        rate = np.repeat(self.pac_rate_hz, counts)
        out: np.ndarray = np.repeat(self.pac_start_ns, counts) + np.round(i * 1e9 / rate).astype(
            np.int64
        )
        return out

    def frames(self, lo: int = 0, hi: int | None = None) -> Iterator[BioTacFrame]:
        """The frames back as :class:`~graspctl.frames.BioTacFrame` (for replay)."""
        hi = len(self) if hi is None else hi
        for i in range(lo, hi):
            yield BioTacFrame(
                finger=self.finger,
                stamp_ns=int(self.stamp_ns[i]),
                pdc=int(self.pdc[i]),
                tdc=int(self.tdc[i]),
                tac=int(self.tac[i]),
                electrodes=self.electrodes[i],
                pac=self.pac[self.pac_offsets[i] : self.pac_offsets[i + 1]],
                pac_start_ns=int(self.pac_start_ns[i]),
                pac_rate_hz=float(self.pac_rate_hz[i]),
            )


@dataclass(frozen=True, eq=False)
class FsrSeries:
    stamp_ns: np.ndarray
    fingers: tuple[str, ...]
    counts: np.ndarray  # (N, F) float64 (NaN where a pad is missing from a message)
    force_n: np.ndarray  # (N, F), NaN where uncalibrated


@dataclass(frozen=True, eq=False)
class JointSeries:
    stamp_ns: np.ndarray
    names: tuple[str, ...]
    position: np.ndarray  # (N, J), NaN where a joint is missing from a message
    effort: np.ndarray  # (N, J), NaN where absent


@dataclass(frozen=True, eq=False)
class ArmSeries:
    stamp_ns: np.ndarray
    height_m: np.ndarray
    velocity_mps: np.ndarray


@dataclass(frozen=True, eq=False)
class TruthSeries:
    stamp_ns: np.ndarray
    fingers: tuple[str, ...]
    normal_force_n: np.ndarray  # (N, F)
    tangential_force_n: np.ndarray
    slip_speed_mps: np.ndarray
    pads: tuple[str, ...]
    fsr_force_n: np.ndarray  # (N, P)
    object_stamp_ns: np.ndarray
    object_pos_m: np.ndarray  # (K, 3)
    object_quat: np.ndarray  # (K, 4) w, x, y, z as in SimTruth
    object_height_m: np.ndarray  # (K,)
    object_in_contact: np.ndarray  # (K,) bool
    object_held: np.ndarray  # (K,) bool


@dataclass(frozen=True, eq=False)
class Block:
    """Decoded records of one channel and one shape: ``records`` has the record dtype;
    ``slots`` are the message's leaves as the log defines it (``shape`` has one entry each)."""

    shape: tuple[Any, ...]
    records: np.ndarray
    slots: tuple[Slot, ...] = ()

    def n(self, path: str) -> Any:
        """This block's shape entry for the field ``path`` (a count, a length, or a tuple of
        string lengths); 0 when the log's message has no such field."""
        k = _slot_index(self.slots).get(path)
        return 0 if k is None else self.shape[k]

    def has(self, path: str) -> bool:
        return path in _slot_index(self.slots)


@functools.cache
def _slot_index(slots: tuple[Slot, ...]) -> dict[str, int]:
    return {s.path: k for k, s in enumerate(slots)}


def biotac_series(bl: Blocks, finger: str, source: str = "") -> BioTacSeries:
    n_el = {b.n("electrodes") for _t, b in bl}
    if len(n_el) > 1:
        raise RecordingError(
            f"{source}: BioTac {finger}: frames with different electrode counts {n_el}"
        )
    ne = n_el.pop() if n_el else 24

    def col(name: str, dtype: Any) -> np.ndarray:
        parts = [b.records[name].astype(dtype) for _t, b in bl]
        return np.concatenate(parts) if parts else np.zeros(0, dtype)

    stamp = _stamp(bl, "header.stamp")
    pac_start = _stamp(bl, "pac_start")
    el_parts = [
        b.records["electrodes"].astype(np.int32) if ne else np.zeros((len(b.records), 0), np.int32)
        for _t, b in bl
    ]
    electrodes = np.concatenate(el_parts) if el_parts else np.zeros((0, ne), np.int32)
    counts_parts = [np.full(len(b.records), b.n("pac"), np.int64) for _t, b in bl]
    pac_counts = np.concatenate(counts_parts) if counts_parts else np.zeros(0, np.int64)
    pac_parts = [b.records["pac"].astype(np.int32).reshape(-1) for _t, b in bl if b.n("pac") > 0]
    pac_by_block = np.concatenate(pac_parts) if pac_parts else np.zeros(0, np.int32)
    order = np.argsort(stamp, kind="stable")
    pdc, tdc, tac = col("pdc", np.int32), col("tdc", np.int32), col("tac", np.int32)
    rate = col("pac_rate_hz", np.float64)
    if np.any(order != np.arange(order.shape[0])):
        # reorder frames and their PAC runs together
        starts = np.concatenate(([0], np.cumsum(pac_counts)[:-1]))
        runs = [pac_by_block[starts[i] : starts[i] + pac_counts[i]] for i in order]
        pac_by_block = np.concatenate(runs) if runs else pac_by_block
        stamp, pac_start, pdc, tdc, tac = (a[order] for a in (stamp, pac_start, pdc, tdc, tac))
        rate, electrodes, pac_counts = rate[order], electrodes[order], pac_counts[order]
    offsets = np.concatenate(([0], np.cumsum(pac_counts))).astype(np.int64)
    return BioTacSeries(
        finger, stamp, pdc, tdc, tac, electrodes, pac_start, rate, pac_by_block, offsets
    )


def fsr_series(bl: Blocks) -> FsrSeries:
    names = _names(bl, "finger")
    n = sum(len(b.records) for _t, b in bl)
    counts = np.full((n, len(names)), np.nan)
    force = np.full((n, len(names)), np.nan)
    stamp = _stamp(bl, "header.stamp")
    i = 0
    for _t, b in bl:
        m = len(b.records)
        cols = [names.index(x) for x in _block_names(b, "finger")]
        if cols:
            counts[i : i + m][:, cols] = b.records["counts"]
            if b.n("force_n"):
                force[i : i + m][:, cols] = b.records["force_n"]
        i += m
    order = np.argsort(stamp, kind="stable")
    return FsrSeries(stamp[order], tuple(names), counts[order], force[order])


def joint_series(bl: Blocks) -> JointSeries:
    names = _names(bl, "name")
    n = sum(len(b.records) for _t, b in bl)
    pos = np.full((n, len(names)), np.nan)
    eff = np.full((n, len(names)), np.nan)
    stamp = _stamp(bl, "header.stamp")
    i = 0
    for _t, b in bl:
        m = len(b.records)
        cols = [names.index(x) for x in _block_names(b, "name")]
        if cols:
            if b.n("position"):
                pos[i : i + m][:, cols] = b.records["position"]
            if b.n("effort"):
                eff[i : i + m][:, cols] = b.records["effort"]
        i += m
    order = np.argsort(stamp, kind="stable")
    return JointSeries(stamp[order], tuple(names), pos[order], eff[order])


def arm_series(bl: Blocks) -> ArmSeries:
    stamp = _stamp(bl, "header.stamp")
    h = _col(bl, "height_m", np.float64)
    v = _col(bl, "velocity_mps", np.float64)
    o = np.argsort(stamp, kind="stable")
    return ArmSeries(stamp[o], h[o], v[o])


def arm_command_columns(bl: Blocks) -> dict[str, np.ndarray]:
    stamp = _stamp(bl, "header.stamp")
    mode: Any = np.concatenate([b.records["mode"].astype("U8") for _t, b in bl]) if bl else []
    o = np.argsort(stamp, kind="stable")
    return {
        "stamp_ns": stamp[o],
        "mode": np.asarray(mode)[o],
        "target_height_m": _col(bl, "target_height_m", np.float64)[o],
        "speed_mps": _col(bl, "speed_mps", np.float64)[o],
    }


def truth_series(bc: Blocks, bo: Blocks, bp: Blocks) -> TruthSeries | None:
    """The simulator's ground truth, or None for a log without truth channels."""
    if not bc and not bo:
        return None
    fingers = _names(bc, "finger")
    pads = _names(bc, "fsr_finger")
    n = sum(len(b.records) for _t, b in bc)
    arrs = {k: np.full((n, len(fingers)), np.nan) for k in ("nf", "tf", "sl")}
    fsr = np.full((n, len(pads)), np.nan)
    i = 0
    for _t, b in bc:
        m = len(b.records)
        cols = [fingers.index(x) for x in _block_names(b, "finger")]
        if cols:
            arrs["nf"][i : i + m][:, cols] = b.records["normal_force_n"]
            arrs["tf"][i : i + m][:, cols] = b.records["tangential_force_n"]
            arrs["sl"][i : i + m][:, cols] = b.records["slip_speed_mps"]
        pc = [pads.index(x) for x in _block_names(b, "fsr_finger")]
        if pc:
            fsr[i : i + m][:, pc] = b.records["fsr_force_n"]
        i += m
    sc = _stamp(bc, "header.stamp")
    oc = np.argsort(sc, kind="stable")
    so = _stamp(bo, "header.stamp")
    oo = np.argsort(so, kind="stable")
    sp = _stamp(bp, "header.stamp")
    op = np.argsort(sp, kind="stable")
    pos = np.stack([_col(bp, f"pose.position.{a}", np.float64) for a in "xyz"], axis=1)
    quat = np.stack([_col(bp, f"pose.orientation.{a}", np.float64) for a in "wxyz"], axis=1)
    if sp.shape != so.shape or not np.array_equal(sp[op], so[oo]):
        # pose and object state come from one SimTruth each, so their stamps match;
        # if not (a foreign log), align the pose to the object stamps by nearest index
        j = np.clip(np.searchsorted(sp[op], so[oo]), 0, max(len(sp) - 1, 0))
        pos_o = pos[op][j] if len(sp) else np.full((len(so), 3), np.nan)
        quat_o = quat[op][j] if len(sp) else np.full((len(so), 4), np.nan)
    else:
        pos_o, quat_o = pos[op], quat[op]
    return TruthSeries(
        stamp_ns=sc[oc],
        fingers=tuple(fingers),
        normal_force_n=arrs["nf"][oc],
        tangential_force_n=arrs["tf"][oc],
        slip_speed_mps=arrs["sl"][oc],
        pads=tuple(pads),
        fsr_force_n=fsr[oc],
        object_stamp_ns=so[oo],
        object_pos_m=pos_o,
        object_quat=quat_o,
        object_height_m=_col(bo, "height_m", np.float64)[oo],
        object_in_contact=_col(bo, "in_contact", bool)[oo],
        object_held=_col(bo, "held", bool)[oo],
    )


def controller_dicts(b: Block) -> list[dict[str, Any]]:
    """One graspctl_msgs/msg/ControllerState block back to ControllerState.to_dict() form."""
    r = b.records
    n = len(r)
    if not n:
        return []
    r0 = r[0]
    fingers = _block_names(b, "finger")
    status = _block_names(b, "status")
    phase = r0["phase"].decode()
    outcome = r0["outcome"].decode() or None
    reason = r0["reason"].decode() or None
    stamp = (
        r["header.stamp.sec"].astype(np.int64) * 1_000_000_000
        + r["header.stamp.nanosec"].astype(np.int64)
    ).tolist()
    arm = r["arm_target_m"].tolist()
    p_start = r["phase_started_ns"].tolist()
    lift = r["lift_started_ns"].tolist()
    # older logs' message has no attempt field: their trials had one attempt
    attempt = r["attempt"].tolist() if b.has("attempt") else [1] * n
    cols: list[tuple[str, list[list[Any]]]] = []
    if fingers:
        for name, kind in S.CONTROLLER_FINGER_FIELDS[1:]:
            a = r[name]
            if kind == "float":
                # NaN -> None, as to_dict()
                v = np.where(np.isnan(a), np.array(None, dtype=object), a).tolist()
            elif kind == "stamp":
                v = np.where(a < 0, np.array(None, dtype=object), a).tolist()
            elif kind == "bool":
                v = a.astype(bool).tolist()
            else:
                v = a.astype(np.int64).tolist()
            cols.append((name, v))
    out = []
    for i in range(n):
        fs = {
            f: {"status": status[k], **{name: v[i][k] for name, v in cols}}
            for k, f in enumerate(fingers)
        }
        out.append(
            {
                "stamp_ns": stamp[i],
                "phase": phase,
                "outcome": outcome,
                "fingers": fs,
                "arm_target_m": arm[i],
                "phase_started_ns": p_start[i],
                "targets_rad": {},  # filled from /hand/command by the caller
                "reason": reason,
                "lift_started_ns": None if lift[i] < 0 else lift[i],
                "attempt": attempt[i],
            }
        )
    return out


def _stamp(bl: Blocks, prefix: str) -> np.ndarray:
    if not bl:
        return np.zeros(0, np.int64)
    sec = np.concatenate([b.records[f"{prefix}.sec"].astype(np.int64) for _t, b in bl])
    ns = np.concatenate([b.records[f"{prefix}.nanosec"].astype(np.int64) for _t, b in bl])
    out: np.ndarray = sec * 1_000_000_000 + ns
    return out


def _col(bl: Blocks, name: str, dtype: Any) -> np.ndarray:
    if not bl:
        return np.zeros(0, dtype)
    return np.concatenate([b.records[name].astype(dtype) for _t, b in bl])


def _block_names(b: Block, field_name: str) -> list[str]:
    lens = b.n(field_name)
    if not len(b.records) or not lens:
        return []
    r0 = b.records[0]
    return [r0[f"{field_name}#{k}"].decode() for k in range(len(lens))]


def _names(bl: Blocks, field_name: str) -> list[str]:
    names: list[str] = []
    for _t, b in bl:
        for x in _block_names(b, field_name):
            if x not in names:
                names.append(x)
    return names

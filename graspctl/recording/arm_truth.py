"""The arm's channels and the simulator's truth: /arm/command, /arm/state and /truth/*.

Split out of :mod:`graspctl.recording.encoders` (its channel table and ``_batch`` do the
records); the functions take the chunk's :class:`~graspctl.recording.encoders.BatchEncoder`.

Batches are made per arm mode and per truth name set. Grouping message by message costs a
Python-level ``Enum.value`` (arm modes) or two name tuples hashed (truth) each, ~3 ms a
bottle trial each, so a chunk whose messages all share the first one's key (every chunk of a
trial but the few where the arm's mode changes) is told so by whole-list C passes first; the
others are grouped message by message, with the same bytes either way
(tests/recording/test_fast_paths.py).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from itertools import chain
from operator import attrgetter, methodcaller
from typing import TYPE_CHECKING, Any

import numpy as np

from graspctl.frames import ArmCommand, ArmState, SimTruth
from graspctl.recording import schemas as S
from graspctl.recording.container import ChannelRecords
from graspctl.recording.tactile import table

if TYPE_CHECKING:
    from graspctl.recording.api import TruthBlock
    from graspctl.recording.encoders import BatchEncoder

_Out = dict[int, ChannelRecords]
_STAMP = attrgetter("stamp_ns")
_MODE = attrgetter("mode")
_TARGET = attrgetter("target_height_m")
_SPEED = attrgetter("speed_mps")
_HEIGHT = attrgetter("height_m")
_VELOCITY = attrgetter("velocity_mps")
_POS = attrgetter("object_pos_m")
_QUAT = attrgetter("object_quat")
_OBJ_HEIGHT = attrgetter("object_height_m")
_IN_CONTACT = attrgetter("object_in_contact")
_HELD = attrgetter("object_held")
_NORMAL = attrgetter("normal_force_n")
_FSR = attrgetter("fsr_force_n")
_VALUES = methodcaller("values")
_ROWS = attrgetter("rows")
_STAMPS = attrgetter("stamps")
TruthPoses = tuple[np.ndarray, np.ndarray]
"""A chunk's truth stamps (n,) and the object's poses (n, 7): position x y z, then the
quaternion w x y z (what /tf places the object with)."""


def _all_same(xs: Sequence[Any]) -> bool:
    """Every element is the first (equal, not identical, gives False: the caller's general
    path then compares values)."""
    ids = list(map(id, xs))
    return bool(ids) and ids.count(ids[0]) == len(ids)


def _one_key(keys: list[Any]) -> bool:
    """Every key equals the first (compared in C; no hash of each key's name tuples)."""
    return bool(keys) and keys.count(keys[0]) == len(keys)


def encode_arm_cmd(enc: BatchEncoder, out: _Out, items: list[ArmCommand]) -> None:
    """/arm/command, one batch per mode (by its text) in order of first appearance."""
    groups: dict[str, list[ArmCommand]] = {}
    if _all_same(list(map(_MODE, items))):
        groups[S.enum_text(items[0].mode)] = items
    else:
        for c in items:
            groups.setdefault(S.enum_text(c.mode), []).append(c)
    for mode, cs in groups.items():
        stamps = np.fromiter(map(_STAMP, cs), np.int64, len(cs))
        m = mode.encode()

        def fill(a: np.ndarray, cs: list[ArmCommand] = cs) -> None:
            a["target_height_m"] = list(map(_TARGET, cs))
            a["speed_mps"] = list(map(_SPEED, cs))

        enc._batch(out, S.TOPIC_ARM_COMMAND, S.ARM_COMMAND, (0, 0, 0, len(m), 0, 0),
                   stamps, fill, (("mode", m),))  # fmt: skip


def encode_arm(enc: BatchEncoder, out: _Out, items: list[ArmState]) -> None:
    stamps = np.fromiter(map(_STAMP, items), np.int64, len(items))

    def fill(a: np.ndarray) -> None:
        a["height_m"] = list(map(_HEIGHT, items))
        a["velocity_mps"] = list(map(_VELOCITY, items))

    enc._batch(out, S.TOPIC_ARM_STATE, S.ARM_STATE, (0, 0, 0, 0, 0), stamps, fill)


def encode_truth(enc: BatchEncoder, out: _Out, items: list[SimTruth]) -> TruthPoses:
    """/truth/object_pose, /truth/object and /truth/contacts (one batch per finger and pad
    name set, in order of first appearance). Returns the object's poses, for /tf."""
    n = len(items)
    stamps = np.fromiter(map(_STAMP, items), np.int64, n)
    p = np.fromiter(chain.from_iterable(map(_POS, items)), np.float64, 3 * n).reshape(n, 3)
    q = np.fromiter(chain.from_iterable(map(_QUAT, items)), np.float64, 4 * n).reshape(n, 4)
    _pose(enc, out, stamps, p, q)
    _object(enc, out, stamps, list(map(_OBJ_HEIGHT, items)), list(map(_IN_CONTACT, items)),
            list(map(_HELD, items)))  # fmt: skip
    groups: dict[tuple[tuple[str, ...], tuple[str, ...]], list[SimTruth]] = {}
    keys = list(zip(map(tuple, map(_NORMAL, items)), map(tuple, map(_FSR, items)), strict=True))
    if _one_key(keys):
        groups[keys[0]] = items
    else:
        for key, t in zip(keys, items, strict=True):
            groups.setdefault(key, []).append(t)
    for (fingers, pads), ts in groups.items():
        st = stamps if len(ts) == n else np.fromiter(map(_STAMP, ts), np.int64, len(ts))
        _contacts(enc, out, fingers, pads, st, _frame_contacts(ts, fingers, pads))
    return stamps, np.concatenate([p, q], axis=1)


def encode_truth_rows(enc: BatchEncoder, out: _Out, blocks: list[TruthBlock]) -> TruthPoses:
    """:func:`encode_truth`'s records from the truth given as rows (``Pending.truth_blocks``),
    its columns sliced from one array of the rows rather than read from a frame each: the
    same values (the frames hold the rows' floats; the height is the same subtraction). Rows
    of more than one layout (fingers, resting height, width) go through the frames."""
    b0 = blocks[0]
    fingers, z_rest = b0.fingers, b0.z_rest
    k = len(fingers)
    width = 4 * k + 9
    rows = list(chain.from_iterable(map(_ROWS, blocks)))
    if (
        not k
        or any(b.fingers != fingers or b.z_rest != z_rest for b in blocks)
        or any(len(r) != width for r in rows)
    ):
        return encode_truth(enc, out, list(chain.from_iterable(b.frames() for b in blocks)))
    n = len(rows)
    stamps = np.fromiter(chain.from_iterable(map(_STAMPS, blocks)), np.int64, n)
    r = np.fromiter(chain.from_iterable(rows), np.float64, n * width).reshape(n, width)
    o = 4 * k
    _pose(enc, out, stamps, r[:, o : o + 3], r[:, o + 3 : o + 7])
    touched = r[:, o + 7] > 0
    _object(enc, out, stamps, r[:, o + 2] - z_rest, touched, touched & ~(r[:, o + 8] > 0))

    def fill(a: np.ndarray) -> None:
        a["normal_force_n"] = r[:, :k]
        a["tangential_force_n"] = r[:, k : 2 * k]
        a["slip_speed_mps"] = r[:, 2 * k : 3 * k]
        a["fsr_force_n"] = r[:, 3 * k : o]

    _contacts(enc, out, fingers, fingers, stamps, fill)
    return stamps, r[:, o : o + 7]


def _pose(enc: BatchEncoder, out: _Out, stamps: np.ndarray, p: np.ndarray, q: np.ndarray) -> None:
    def fill(a: np.ndarray) -> None:
        a["pose.position.x"], a["pose.position.y"], a["pose.position.z"] = p.T
        # SimTruth is (w, x, y, z); geometry_msgs/Quaternion is (x, y, z, w)
        a["pose.orientation.w"] = q[:, 0]
        a["pose.orientation.x"] = q[:, 1]
        a["pose.orientation.y"] = q[:, 2]
        a["pose.orientation.z"] = q[:, 3]

    enc._batch(out, S.TOPIC_TRUTH_POSE, S.POSE_STAMPED, (0,) * 10, stamps, fill)


def _object(
    enc: BatchEncoder, out: _Out, stamps: np.ndarray, height: Any, in_contact: Any, held: Any
) -> None:
    def fill(a: np.ndarray) -> None:
        a["height_m"] = height
        a["in_contact"] = in_contact
        a["held"] = held

    enc._batch(out, S.TOPIC_TRUTH_OBJECT, S.TRUTH_OBJECT, (0,) * 6, stamps, fill)


def _frame_contacts(
    ts: list[SimTruth], fingers: tuple[str, ...], pads: tuple[str, ...]
) -> Callable[[np.ndarray], None]:
    """The contacts batch's fill from frames (``fingers`` and ``pads`` their key sets)."""

    def fill(a: np.ndarray) -> None:
        m, nf = len(ts), len(fingers)
        if fingers:
            a["normal_force_n"] = np.fromiter(
                chain.from_iterable(map(_VALUES, map(_NORMAL, ts))), np.float64, m * nf
            ).reshape(m, nf)
            for name in ("tangential_force_n", "slip_speed_mps"):
                rows = list(map(attrgetter(name), ts))
                try:
                    a[name] = table(rows, fingers, np.float64)
                except KeyError:  # missing for some finger: NaN there
                    a[name] = [[r.get(f, np.nan) for f in fingers] for r in rows]
        if pads:
            a["fsr_force_n"] = np.fromiter(
                chain.from_iterable(map(_VALUES, map(_FSR, ts))), np.float64, m * len(pads)
            ).reshape(m, len(pads))

    return fill


def _contacts(
    enc: BatchEncoder,
    out: _Out,
    fingers: tuple[str, ...],
    pads: tuple[str, ...],
    stamps: np.ndarray,
    fill: Callable[[np.ndarray], None],
) -> None:
    ef = [f.encode() for f in fingers]
    ep = [f.encode() for f in pads]
    nf, np_ = len(fingers), len(pads)
    shape = (0, 0, 0, tuple(map(len, ef)), nf, nf, nf, tuple(map(len, ep)), np_)
    consts = tuple((f"finger#{k}", e) for k, e in enumerate(ef)) + tuple(
        (f"fsr_finger#{k}", e) for k, e in enumerate(ep)
    )
    enc._batch(out, S.TOPIC_TRUTH_CONTACTS, S.TRUTH_CONTACTS, shape, stamps, fill, consts)

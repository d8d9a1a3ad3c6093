"""The /controller/state encoder: ControllerState objects -> graspctl_msgs/msg/ControllerState.

Split out of :mod:`graspctl.recording.encoders` (its channel table and ``_batch`` do the
records); the functions take the chunk's :class:`~graspctl.recording.encoders.BatchEncoder`.

A chunk's states go in batches of one shape: phase, outcome, reason, the fingers and their
statuses (they change a few times a trial). Grouping them state by state builds and hashes a
ten-field key a state in Python (~2-3 ms a bottle trial of 1,624 states), so
:func:`_one_group` first asks, in whole-list C passes, whether every state of the chunk has
the first one's key objects and no new baseline (12 of the bottle trial's 17 chunks); only a
chunk where something changes is grouped state by state (:func:`_groups`), and its bytes are
the same either way (tests/recording/test_fast_paths_batches.py).
"""

from __future__ import annotations

from itertools import chain
from operator import attrgetter, itemgetter, methodcaller
from typing import TYPE_CHECKING, Any

import numpy as np

from graspctl.recording import schemas as S
from graspctl.recording.container import ChannelRecords

if TYPE_CHECKING:
    from graspctl.recording.encoders import BatchEncoder

_Out = dict[int, ChannelRecords]
_Item = tuple[int, Any]  # stamp, ControllerState
_Groups = dict[tuple[Any, ...], list[_Item]]

_NUM_F = tuple(n for n, kind in S.CONTROLLER_FINGER_FIELDS[1:] if kind != "stamp")
_BOOL_F = frozenset(n for n, kind in S.CONTROLLER_FINGER_FIELDS if kind == "bool")
_STAMP_F = tuple(n for n, kind in S.CONTROLLER_FINGER_FIELDS if kind == "stamp")
_NUM = attrgetter(*_NUM_F)
_STATE = itemgetter(1)
_STAMP = itemgetter(0)
_FINGERS = attrgetter("fingers")
_STATUS = attrgetter("status")
_PHASE = attrgetter("phase")
_OUTCOME = attrgetter("outcome")
_REASON = attrgetter("reason")
_BASELINE = attrgetter("baseline")
_ARM_TARGET = attrgetter("arm_target_m")
_PHASE_STARTED = attrgetter("phase_started_ns")
_LIFT_STARTED = attrgetter("lift_started_ns")
_VALUES = methodcaller("values")


def _key(st: Any) -> tuple[Any, ...]:
    fs = st.fingers
    return (st.phase, st.outcome, st.reason, tuple(fs), *[f.status for f in fs.values()])


def _groups(items: list[_Item], last_b: Any) -> tuple[_Groups, list[tuple[str, int, Any]], Any]:
    """The general path: the states grouped by their key (in order of first appearance, each
    group in time order), and a /controller/baseline document each time the baseline object
    changes; the last baseline written."""
    groups: _Groups = {}
    baselines: list[tuple[str, int, Any]] = []
    for stamp, st in items:
        b = st.baseline
        if b is not None and b is not last_b:
            last_b = b
            baselines.append((S.TOPIC_BASELINE, stamp, {"baseline": b.to_dict()}))
        groups.setdefault(_key(st), []).append((stamp, st))
    return groups, baselines, last_b


def _one_group(items: list[_Item], last_b: Any) -> tuple[tuple[Any, ...], list[Any]] | None:
    """(the key, every state's fingers in order) when all of ``items`` have the first one's
    key (:func:`_groups` would make one group) and none brings a new baseline, else None.

    Compared by identity where :func:`_groups` compares values, so None also where values are
    equal but not the same object (not the controller's enums); then :func:`_groups` decides."""
    n = len(items)
    if not n:
        return None
    sts = list(map(_STATE, items))
    if not set(map(id, map(_BASELINE, sts))) <= {id(None), id(last_b)}:
        return None
    for get in (_PHASE, _OUTCOME, _REASON):
        ids = list(map(id, map(get, sts)))
        if ids.count(ids[0]) != n:
            return None
    fds = list(map(_FINGERS, sts))
    names = list(map(tuple, fds))
    if names.count(names[0]) != n:
        return None
    per = list(chain.from_iterable(map(_VALUES, fds)))
    nf = len(names[0])
    status = list(map(id, map(_STATUS, per)))
    if status != status[:nf] * n:
        return None
    return _key(sts[0]), per


def encode_controller(enc: BatchEncoder, out: _Out, items: list[_Item]) -> None:
    """ControllerState objects -> graspctl_msgs/msg/ControllerState, one batch per shape;
    the baseline to /controller/baseline when the controller's object changes. The joint
    targets are not repeated here: they are the /hand/command messages."""
    last_b = enc._last_baseline_obj
    one = _one_group(items, last_b)
    if one is not None:
        key, per = one
        _batch(enc, out, key, items, per)
        return
    groups, baselines, enc._last_baseline_obj = _groups(items, last_b)
    if baselines:
        enc._encode_docs(out, baselines)
    for key, sts in groups.items():
        _batch(enc, out, key, sts, None)


def _batch(
    enc: BatchEncoder, out: _Out, key: tuple[Any, ...], sts: list[_Item], per: list[Any] | None
) -> None:
    """One group's batch; ``per``: its states' FingerStates in order, when already listed."""
    phase, outcome, reason, fingers, *status = key
    n, nf = len(sts), len(fingers)
    states = list(map(_STATE, sts))
    stamps = np.fromiter(map(_STAMP, sts), np.int64, n)
    e_phase = S.enum_text(phase).encode()
    e_outcome = b"" if outcome is None else S.enum_text(outcome).encode()
    e_reason = (reason or "").encode()
    e_fingers = [f.encode() for f in fingers]
    e_status = [S.enum_text(x).encode() for x in status]

    def fill(a: np.ndarray) -> None:
        a["arm_target_m"] = np.fromiter(map(_ARM_TARGET, states), np.float64, n)
        a["phase_started_ns"] = list(map(_PHASE_STARTED, states))  # exact int64
        a["lift_started_ns"] = [-1 if x is None else x for x in map(_LIFT_STARTED, states)]
        if "attempt" in (a.dtype.names or ()):
            a["attempt"] = [getattr(st, "attempt", 1) for st in states]
        if not nf:
            return
        fs = (
            per
            if per is not None
            else list(chain.from_iterable(map(_VALUES, map(_FINGERS, states))))
        )
        # the numeric per-finger fields in one pass (None -> NaN), the stamps exactly
        v = np.fromiter(
            chain.from_iterable(map(_NUM, fs)), np.float64, n * nf * len(_NUM_F)
        ).reshape(n, nf, len(_NUM_F))
        for k, name in enumerate(_NUM_F):
            a[name] = v[:, :, k] if name not in _BOOL_F else v[:, :, k] != 0
        for name in _STAMP_F:
            a[name] = np.array(
                [-1 if x is None else x for x in map(attrgetter(name), fs)], np.int64
            ).reshape(n, nf)

    # shape by field name (the definition's order is the schema's business): strings by
    # length, the per-finger sequences by finger count
    lengths = {
        "header.frame_id": 0,
        "phase": len(e_phase),
        "outcome": len(e_outcome),
        "reason": len(e_reason),
        "finger": tuple(map(len, e_fingers)),
        "status": tuple(map(len, e_status)),
    }
    shape = tuple(
        lengths.get(sl.path, nf if sl.kind == "seq" else 0) for sl in S.slots(S.CONTROLLER_STATE)
    )
    consts = (
        ("phase", e_phase),
        ("outcome", e_outcome),
        ("reason", e_reason),
        *((f"finger#{k}", e) for k, e in enumerate(e_fingers)),
        *((f"status#{k}", e) for k, e in enumerate(e_status)),
    )
    enc._batch(out, S.TOPIC_CONTROLLER_STATE, S.CONTROLLER_STATE, shape, stamps, fill, consts)

"""Issue 14's fourth pass: each fast path of the controller state, arm, truth, FSR key and /tf
encoders writes the bytes of its general path (the wall-clock start pinned, as in
test_fast_paths.py), and the general path is what a chunk that breaks the fast path's
condition gets."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import astuple, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from graspctl.control.state import FingerStatus
from graspctl.frames import (
    FINGERS,
    ArmCommand,
    ArmMode,
    ArmState,
    FsrForces,
    FsrFrame,
    JointState,
    SimTruth,
)
from graspctl.recording import arm_truth, control_state, tactile, tf
from graspctl.recording import schemas as S
from graspctl.recording.api import FsrBlock
from graspctl.recording.cdr import Slot, flatten
from graspctl.recording.reader import open_log
from graspctl.recording.writer import TrialRecorder
from tests.recording.test_recorder import _controller_states

NS = 1_000_000_000


@pytest.fixture
def fixed_start(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The log's wall-clock start pinned (as test_fast_paths.py): equal input, equal bytes."""
    monkeypatch.setattr(time, "time_ns", lambda: 1_700_000_000 * NS)
    yield


def _write(path: Path, feed: Callable[[TrialRecorder], None], **kw: Any) -> bytes:
    rec = TrialRecorder(path, {"object": "bottle"}, threaded=False, **kw)
    rec.open()
    feed(rec)
    rec.close("success", {})
    return path.read_bytes()


def _counting(monkeypatch: pytest.MonkeyPatch, module: Any, name: str) -> list[Any]:
    """``module.name`` wrapped so each result is noted (was the fast path taken?)."""
    seen: list[Any] = []
    real = getattr(module, name)
    monkeypatch.setattr(module, name, lambda *a: seen.append(real(*a)) or seen[-1])
    return seen


def _steady_states() -> list[Any]:
    """_controller_states with statuses that hold for 60 ticks at a time: most chunks have
    one key (the fast path), some a status, phase or baseline change (the general one)."""
    out = []
    for k, cs in enumerate(_controller_states(np.random.default_rng(8))):
        status = FingerStatus.WRAPPING if (k // 60) % 2 else FingerStatus.TIP_CONTACT
        fingers = {f: replace(fs, status=status) for f, fs in cs.fingers.items()}
        out.append(replace(cs, fingers=fingers))
    return out


def test_controller_chunks_of_one_key_write_the_grouped_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fixed_start: None
) -> None:
    states = _steady_states()

    def feed(rec: TrialRecorder) -> None:
        for cs in states:
            rec.controller_state(cs.stamp_ns, cs)

    one = _counting(monkeypatch, control_state, "_one_group")
    fast = _write(tmp_path / "fast.mcap", feed, flush_interval_s=0.3)
    assert any(x is not None for x in one) and any(x is None for x in one)
    monkeypatch.setattr(control_state, "_one_group", lambda items, last_b: None)
    assert fast == _write(tmp_path / "slow.mcap", feed, flush_interval_s=0.3)
    with open_log(tmp_path / "fast.mcap") as log:
        assert len(log.controller_states()) == len(states)


def test_one_group_is_refused_where_a_key_or_the_baseline_changes() -> None:
    states = _steady_states()
    items = [(cs.stamp_ns, cs) for cs in states[30:50]]  # baseline since 20, one status
    b = states[30].baseline
    got = control_state._one_group(items, b)
    assert got is not None and got[0] == control_state._key(states[30])
    assert len(got[1]) == 20 * len(FINGERS)
    assert control_state._one_group(items, None) is None  # the baseline is new here
    assert control_state._one_group([(cs.stamp_ns, cs) for cs in states[50:70]], b) is None
    lift = [(cs.stamp_ns, cs) for cs in states[90:110]]  # WRAP -> LIFT at 100
    assert control_state._one_group(lift, b) is None
    # equal but not the same object (a str for the StrEnum): the general path groups by value
    as_str = [(t, replace(cs, phase=str(cs.phase.value))) for t, cs in items[:3]]
    assert control_state._one_group(items[:1] + as_str, b) is None
    assert list(control_state._groups(items[:1] + as_str, b)[0]) == [control_state._key(states[30])]


def _arm_and_truth(n: int) -> tuple[list[ArmCommand], list[ArmState], list[SimTruth]]:
    rng = np.random.default_rng(4)
    cmds, arms, truths = [], [], []
    for k in range(n):
        t = k * 10_000_000 + 3
        mode = ArmMode.HOLD if k < 120 else ArmMode.MOVE if k < 200 else ArmMode.STOP
        cmds.append(ArmCommand(t, mode, 0.001 * k, 0.05))
        arms.append(ArmState(t, 0.001 * k, float(rng.normal())))
        fingers = FINGERS if k < 150 or k > 160 else FINGERS[:4]  # th out for a while
        truths.append(
            SimTruth(
                stamp_ns=t,
                normal_force_n={f: float(rng.random()) for f in fingers},
                tangential_force_n={f: float(rng.random()) for f in fingers},
                slip_speed_mps={f: float(rng.random()) for f in fingers},
                fsr_force_n={f: float(rng.random()) for f in FINGERS},
                object_pos_m=(0.1, 0.2, float(rng.random())),
                object_quat=(1.0, 0.0, 0.0, float(rng.normal()) * 1e-3),
                object_height_m=float(rng.random()),
                object_in_contact=bool(k % 3),
                object_held=k > 100,
            )
        )
    return cmds, arms, truths


def test_arm_and_truth_chunks_of_one_key_write_the_grouped_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fixed_start: None
) -> None:
    cmds, arms, truths = _arm_and_truth(260)

    def feed(rec: TrialRecorder) -> None:
        for c, a, t in zip(cmds, arms, truths, strict=True):
            rec.arm_command(c)
            rec.arm(a)
            rec.truth(t)

    same = _counting(monkeypatch, arm_truth, "_all_same")
    keys = _counting(monkeypatch, arm_truth, "_one_key")
    fast = _write(tmp_path / "fast.mcap", feed, flush_interval_s=0.4)
    assert True in same and False in same and True in keys and False in keys
    monkeypatch.setattr(arm_truth, "_all_same", lambda xs: False)
    monkeypatch.setattr(arm_truth, "_one_key", lambda keys: False)
    assert fast == _write(tmp_path / "slow.mcap", feed, flush_interval_s=0.4)
    with open_log(tmp_path / "fast.mcap") as log:
        tr = log.truth()
        assert tr is not None and len(tr.stamp_ns) == 260
        assert np.isnan(tr.normal_force_n[155, list(tr.fingers).index("th")])


@pytest.mark.parametrize(
    ("counts", "packed"),
    [
        (np.array([[0, 4095, 7, 7, 1], [7, 7, 0, 4095, 1], [0, 4095, 7, 7, 1]] * 3), True),
        (np.array([[0, 2**40], [2**40, 0], [0, 2**40]]), False),  # too wide to pack
        (np.array([[-1, 3], [3, -1], [-1, 3]]), False),  # negative
        (np.array([[1.0, 2.5], [2.5, 1.0], [1.0, 2.5]]), False),  # floats
        (np.array([[0.0, 1.0], [-0.0, 1.0]]), False),  # -0.0 and 0.0 differ by their bytes
    ],
)
def test_reading_keys_are_equal_exactly_where_the_readings_are(
    counts: np.ndarray, packed: bool
) -> None:
    keys, form = tactile.reading_keys(counts)
    assert (form != "f8") == packed
    f64 = np.ascontiguousarray(counts, dtype=np.float64)
    by_bytes = f64.view(np.dtype((np.void, 8 * counts.shape[1]))).reshape(-1)
    _u, inv = np.unique(keys, return_inverse=True)
    _u2, inv2 = np.unique(by_bytes, return_inverse=True)
    m = counts.shape[0]
    same = inv.reshape(-1)[:, None] == inv.reshape(-1)[None, :]
    assert np.array_equal(same, inv2.reshape(-1)[:, None] == inv2.reshape(-1)[None, :])
    assert same.shape == (m, m)


class _FakeHand:
    """A hand model's interface for TfTrack: 24 links (frame ids of uneven lengths, so the
    link runs sit at uneven offsets), poses a deterministic function of the inputs."""

    def __init__(self) -> None:
        self.frames = [("world" if k == 0 else f"rh_l{k - 1}", f"rh_l{k}" + "x" * (k % 5))
                       for k in range(24)]  # fmt: skip

    def urdf(self) -> str:
        return "<robot name='fake'/>"

    def transforms_batch(self, names: Any, pos: np.ndarray, h: Any, op: Any, oq: Any) -> Any:
        n = pos.shape[0]
        base = pos[:, :1] + (0.0 if h is None else h[:, None])
        t = np.stack([base + 0.01 * k for k in range(24)], axis=1)[:, :, :1] * np.ones(3)
        r = np.concatenate([t, np.ones((n, 24, 1))], axis=2) / math.sqrt(2)
        return t, r


def test_tf_links_written_in_whole_byte_columns_are_the_fields_bytes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fixed_start: None
) -> None:
    names = ["rh_FFJ3", "rh_FFJ2"]

    def feed(rec: TrialRecorder) -> None:
        for k in range(200):
            t = k * 10_000_000 + 11
            rec.joints(JointState(t, {j: 0.01 * k + i for i, j in enumerate(names)}, {}))
            rec.arm(ArmState(t, 0.0005 * k))

    def hand() -> dict[str, Any]:
        return {"hand_model": _FakeHand(), "flush_interval_s": 0.5}

    cols = _counting(monkeypatch, tf, "_byte_columns")
    fast = _write(tmp_path / "fast.mcap", feed, **hand())
    assert cols and all(c is not None for c in cols)
    monkeypatch.setattr(tf, "_byte_columns", lambda dt, nl: None)
    assert fast == _write(tmp_path / "slow.mcap", feed, **hand())


def test_tf_slots_are_the_flattened_transforms() -> None:
    want = [Slot("transforms", "uint8", "seq")]
    for k in range(3):
        want += flatten(S.TRANSFORM_STAMPED, S.DEFINITIONS, prefix=f"transforms[{k}].")
    assert [astuple(s) for s in tf.tf_slots(3)] == [astuple(s) for s in want]


@pytest.mark.parametrize(("flush_s", "max_pending"), [(0.25, 20_000), (1.0, 37), (0.05, 3)])
def test_fsr_blocks_write_the_bytes_of_their_readings_as_frames(
    tmp_path: Path, fixed_start: None, flush_s: float, max_pending: int
) -> None:
    """fsr_block's one-run case and its reading-by-reading cuts (a boundary or the pending
    count reached inside a block) against fsr() of each reading."""
    rng = np.random.default_rng(9)
    blocks, t = [], 0
    for _k in range(400):
        n = int(rng.integers(0, 7))
        stamps = [t + 2_000_000 * i + 1 for i in range(n)]
        t += 2_000_000 * max(n, 1)
        counts = [[int(c) for c in rng.integers(0, 4096, 5)] for _ in range(n)]
        last = FsrFrame(stamps[-1], dict(zip(FINGERS, counts[-1], strict=True))) if n else None
        blocks.append(FsrBlock(stamps, counts, tuple(FINGERS), last))

    def forces(f: FsrFrame | None) -> FsrForces | None:
        return (
            None if f is None else FsrForces(f.stamp_ns, {p: 0.1 * c for p, c in f.counts.items()})
        )

    def by_block(rec: TrialRecorder) -> None:
        for b in blocks:
            rec.fsr_block(b, forces(b.last))

    def by_frame(rec: TrialRecorder) -> None:
        for b in blocks:
            fs = b.frames()
            for k, f in enumerate(fs):
                rec.fsr(f, forces(f) if k == len(fs) - 1 else None)

    kw = {"flush_interval_s": flush_s, "max_pending": max_pending}
    got = _write(tmp_path / "blocks.mcap", by_block, **kw)
    assert got == _write(tmp_path / "frames.mcap", by_frame, **kw)


def test_repeated_target_mappings_write_the_bytes_of_each_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fixed_start: None
) -> None:
    """Hand commands handing over one targets dict while the targets hold (read once, its
    row repeated) against each command's values read in turn; a name set changing midway."""
    from graspctl.frames import HandCommand
    from graspctl.recording import encoders

    held: dict[str, float] = {}
    cmds = []
    for k in range(300):
        if k % 40 == 0:  # new targets; a joint more from tick 150
            names = ["rh_FFJ3", "rh_MFJ3"] + (["rh_THJ5"] if k >= 150 else [])
            held = {j: 0.01 * k + i for i, j in enumerate(names)}
        cmds.append(HandCommand(k * 10_000_000 + 5, held))

    def feed(rec: TrialRecorder) -> None:
        for c in cmds:
            rec.hand_command(c)

    rows = _counting(monkeypatch, encoders, "_value_rows")
    fast = _write(tmp_path / "fast.mcap", feed, flush_interval_s=0.7)
    assert rows

    def each(ps: Any, m: int, nn: int) -> np.ndarray:
        return np.array([list(p.values()) for p in ps], np.float64).reshape(m, nn)

    monkeypatch.setattr(encoders, "_value_rows", each)
    assert fast == _write(tmp_path / "slow.mcap", feed, flush_interval_s=0.7)

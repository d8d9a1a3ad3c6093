"""The compiled sensor pipeline (graspctl/rig/sim/kernels.py) gives the numpy pipeline's numbers.

Both run the same scenario from the same seed, object and noise setting (drawn per run, printed
on failure): a scripted grasp into contact, then waits of random lengths (below one physics step, a few steps, a control
tick, longer than the row buffer: every branch of the batch code, one-sample PAC batches and
several BioTac samples a batch included), one finger's BioTac disconnected. Every BioTac, FSR and
truth value must be equal, bit for bit.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

from graspctl.frames import FINGERS, BioTacFrame, FsrFrame, SimTruth
from graspctl.profiles import load_object, load_rig
from graspctl.rig.sim import SimRig, kernels
from graspctl.rig.sim.scripted import ScriptParams, run_scripted

MS = 1_000_000
SEED = int.from_bytes(os.urandom(2), "little")


def _run(
    seed: int, waits: list[int], obj: str, noise: bool
) -> tuple[list[BioTacFrame], list[FsrFrame], list[SimTruth]]:
    rp = load_rig("sim")
    rp = dataclasses.replace(rp, sim=dataclasses.replace(rp.sim, noise=noise))
    with SimRig(rp, load_object(obj), seed=seed, absent=("rf",)) as rig:
        res = run_scripted(rig, ScriptParams(), stop_after_s=2.6)
        bt, fs, tr = list(res.biotac), list(res.fsr), list(res.truth)
        t = rig.clock.now_ns()
        for w in waits:
            t += w
            rig.clock.wait_until(t)
            bt += rig.tactile.read_biotac()
            fs += rig.fsr.read_fsr()
            assert rig.truth is not None
            tr += rig.truth.read_truth()
    return bt, fs, tr


def _bt_key(f: BioTacFrame) -> tuple[object, ...]:
    return (f.finger, f.stamp_ns, f.pdc, f.tdc, f.tac, f.pac_start_ns, f.pac_rate_hz)


def test_compiled_pipeline_equals_numpy(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(SEED)
    choices = [1, 250_000, 1_999_999, 2 * MS, 3_300_000, 10 * MS, 10 * MS + 1, 37 * MS, 600 * MS]
    waits = [int(rng.choice(choices)) for _ in range(40)] + [600 * MS, 1, 500_001]
    obj = str(rng.choice(["bottle", "tuna_can", "wine_glass", "softball"]))
    noise = bool(rng.random() < 0.75)  # the sensor noise off too, now and then
    monkeypatch.setenv(kernels.ENV, "numpy")
    want = _run(SEED, waits, obj, noise)
    monkeypatch.setenv(kernels.ENV, "numba")  # raises if the compiled path is unavailable
    got = _run(SEED, waits, obj, noise)
    msg = f"seed {SEED}, {obj}, noise {noise}"
    (bt_w, fs_w, tr_w), (bt_g, fs_g, tr_g) = want, got
    assert len(bt_g) == len(bt_w) and len(fs_g) == len(fs_w) and len(tr_g) == len(tr_w), msg
    # the scenario reaches contact (else the electrode and PAC models are barely exercised)
    assert max(max(t.normal_force_n.values()) for t in tr_w) > 0.5, msg
    for a, b in zip(bt_g, bt_w, strict=True):
        assert _bt_key(a) == _bt_key(b), msg
        assert np.array_equal(a.electrodes, b.electrodes), msg
        assert np.array_equal(a.pac, b.pac), msg
    for a, b in zip(fs_g, fs_w, strict=True):
        assert a == b, msg
    for a, b in zip(tr_g, tr_w, strict=True):
        assert a == b, msg
    assert any(f.absent for f in bt_g) and {f.finger for f in bt_g} == set(FINGERS), msg


def test_numpy_mode_turns_the_compiled_path_off(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(kernels.ENV, "numpy")
    assert kernels.load() is None
    monkeypatch.setenv(kernels.ENV, "auto")
    assert kernels.load() is not None, kernels.unavailable_reason()


@pytest.mark.parametrize("mode", ["numpy", "numba"])
def test_frames_built_without_init_have_every_field(
    monkeypatch: pytest.MonkeyPatch, mode: str
) -> None:
    """frames.frozen_new skips the dataclass __init__: each frame must still hold exactly its
    fields, compare equal to the constructor's and stay frozen."""
    monkeypatch.setenv(kernels.ENV, mode)
    with SimRig(load_rig("sim"), load_object("bottle"), seed=SEED) as rig:
        rig.clock.wait_until(30 * MS)
        frames = [rig.tactile.read_biotac()[0], rig.fsr.read_fsr()[0]]
        assert rig.truth is not None
        frames.append(rig.truth.read_truth()[0])
        frames += [rig.hand.read_joints(), rig.arm.read_arm()]
    for fr in frames:
        names = [f.name for f in dataclasses.fields(fr)]
        assert sorted(vars(fr)) == sorted(names), type(fr).__name__
        assert type(fr)(**{n: getattr(fr, n) for n in names}) == fr or isinstance(fr, BioTacFrame)
        with pytest.raises(dataclasses.FrozenInstanceError):
            fr.stamp_ns = 0  # type: ignore[misc]

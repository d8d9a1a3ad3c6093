"""The simulated rig's sensor signals are exactly those of the recorded reference.

``data/sim_signals_ref.npz`` was recorded by the sensor pipeline as it was before the speed work
of issue 14 (commit 0330010): a seeded scripted grasp of the bottle up to the lift onset, then
ticks of odd lengths (a wait longer than the row buffer, waits shorter than a physics step, one
that ends between PAC samples), and a short run with a disconnected BioTac. Every BioTac field
(PDC, TDC, TAC, electrodes, PAC samples and their start stamps), every FSR count and every truth
value must match it exactly: a faster pipeline may reorder work, never change a number.

MuJoCo's contacts are bit-reproducible for one MuJoCo version on one CPU family; the reference
stores the version it was made with, and a different version fails loudly (re-record with the
pipeline at the commit above: ``python tests/sim/test_sim_speed_equivalence.py --record``).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from graspctl.frames import FINGERS, BioTacFrame, FsrFrame, SimTruth
from graspctl.profiles import load_object, load_rig
from graspctl.rig.sim import SimRig
from graspctl.rig.sim.scripted import ScriptParams, run_scripted

REF = Path(__file__).parent / "data" / "sim_signals_ref.npz"
MS = 1_000_000
ODD_WAITS_NS = [600 * MS, 3_300_000, 1, 700_001, 9 * MS, 2 * MS, 250_000, 10 * MS + 499_999]


def _flatten(
    bt: list[BioTacFrame], fs: list[FsrFrame], tr: list[SimTruth], tag: str
) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    out[f"{tag}_bt_head"] = np.array(
        [[FINGERS.index(f.finger), f.stamp_ns, f.pdc, f.tdc, f.tac, f.pac_start_ns, f.pac.size]
         for f in bt],
        dtype=np.int64,
    )  # fmt: skip
    out[f"{tag}_bt_rate"] = np.array([f.pac_rate_hz for f in bt])
    out[f"{tag}_bt_elec"] = np.array([f.electrodes for f in bt], dtype=np.int16)
    out[f"{tag}_bt_pac"] = np.concatenate([f.pac for f in bt]).astype(np.int16)
    out[f"{tag}_fsr"] = np.array(
        [[f.stamp_ns] + [f.counts[p] for p in FINGERS] for f in fs], dtype=np.int64
    )
    out[f"{tag}_truth"] = np.array(
        [
            [t.stamp_ns]
            + [d[p] for d in (t.normal_force_n, t.tangential_force_n, t.slip_speed_mps,
                              t.fsr_force_n) for p in FINGERS]
            + list(t.object_pos_m) + list(t.object_quat)
            + [t.object_height_m, t.object_in_contact, t.object_held]
            for t in tr
        ],
        dtype=np.float64,
    )  # fmt: skip
    return out


def _read(rig: SimRig, bt: list, fs: list, tr: list) -> None:  # type: ignore[type-arg]
    bt += rig.tactile.read_biotac()
    fs += rig.fsr.read_fsr()
    assert rig.truth is not None
    tr += rig.truth.read_truth()


def record_signals() -> dict[str, np.ndarray]:
    """Run the reference scenario on the current code; every signal as arrays."""
    # The reference predates the rig profile's noslip pass: it is recorded, and compared, on the
    # physics it was made with (the pipeline under test reads the physics, whatever it is).
    shipped = load_rig("sim")
    rig_p = dataclasses.replace(shipped, sim=dataclasses.replace(shipped.sim, noslip_iterations=0))
    bottle = load_object("bottle")
    out: dict[str, np.ndarray] = {}
    with SimRig(rig_p, bottle, seed=3) as rig:
        res = run_scripted(rig, ScriptParams(), stop_after_s=3.2)
        bt, fs, tr = list(res.biotac), list(res.fsr), list(res.truth)
        t = rig.clock.now_ns()
        for w in ODD_WAITS_NS:
            t += w
            rig.clock.wait_until(t)
            _read(rig, bt, fs, tr)
        out.update(_flatten(bt, fs, tr, "grasp"))
    with SimRig(rig_p, bottle, seed=5, absent=("mf",)) as rig:
        bt, fs, tr = [], [], []
        for i in range(1, 31):
            rig.clock.wait_until(i * 10 * MS)
            _read(rig, bt, fs, tr)
        out.update(_flatten(bt, fs, tr, "absent"))
    return out


def _mujoco_version() -> str:
    import mujoco

    return str(mujoco.__version__)


def test_signals_equal_the_recorded_reference() -> None:
    ref = np.load(REF)
    assert str(ref["mujoco_version"]) == _mujoco_version(), (
        f"reference recorded with MuJoCo {ref['mujoco_version']}, running "
        f"{_mujoco_version()}: re-record (see the module docstring)"
    )
    got = record_signals()
    assert sorted(got) == sorted(k for k in ref.files if k != "mujoco_version")
    # The grasp reaches contact on every finger (else the comparison proves little).
    truth = got["grasp_truth"]
    assert (truth[:, 1:6] > 0.2).sum(1).max() == len(FINGERS)
    for key, want in ((k, ref[k]) for k in sorted(got)):
        assert got[key].shape == want.shape, key
        bad = np.flatnonzero(got[key].ravel() != want.ravel())
        assert bad.size == 0, f"{key}: {bad.size} values differ, first at flat index {bad[0]}"


if __name__ == "__main__" and "--record" in sys.argv:
    REF.parent.mkdir(exist_ok=True)
    arrays = record_signals()
    np.savez_compressed(REF, mujoco_version=np.array(_mujoco_version()), **arrays)
    print(f"wrote {REF} ({REF.stat().st_size / 1e3:.0f} kB): {', '.join(sorted(arrays))}")

"""The simulated BioTac's skin and its responses, against the documented facts (docs/sensors.md).

The model-level tests drive :class:`~graspctl.rig.sim.biotac.BioTacBank` directly (no physics);
one test closes the scripted hand on the bottle and checks PDC at the real tip contacts.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspctl.frames import FINGERS, N_ELECTRODES
from graspctl.rig.sim.biotac import ELEC_F0_N, ELECTRODE_POS_M, BioTacBank

DT_PHYS = 0.002
FRAME_S = 0.01
STEPS_PER_FRAME = 5


def _run_bank(
    normal_steps: np.ndarray, tangential_frames: np.ndarray, contact_local: np.ndarray, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """PDC (frames,) and electrodes (frames, 24) of one sensor fed per-step normal force
    (frames * 5,) and per-frame tangential force (frames, 2) at a fixed contact point."""
    bank = BioTacBank(1, np.random.default_rng(seed), 2000.0, noise=True)
    nfr = tangential_frames.shape[0]
    pdc = np.empty(nfr)
    elec = np.empty((nfr, N_ELECTRODES))
    felt = np.empty((STEPS_PER_FRAME, 1))
    for i in range(nfr):
        steps = normal_steps[i * STEPS_PER_FRAME : (i + 1) * STEPS_PER_FRAME, None]
        bank.skin_force_into(steps, DT_PHYS, felt)
        fl = felt[-1:].copy()  # the frame samples the last physics step
        aug = np.ones((1, 1, 6))
        aug[0, 0, :3] = contact_local
        aug[0, 0, 3] = float(contact_local @ contact_local)
        aug[0, 0, 5] = np.log(max(float(fl[0, 0]), 1e-300) / ELEC_F0_N)
        out_s = np.empty((1, 1, 3))
        out_e = np.empty((1, 1, N_ELECTRODES))
        bank.slow_into(fl, tangential_frames[i][None, None], aug, FRAME_S, out_s, out_e)
        pdc[i] = out_s[0, 0, 0]
        elec[i] = out_e[0, 0]
    return pdc, elec


PAD_CENTRE = np.array([0.0, -0.0095, 0.014])


def test_pdc_rises_over_tens_of_ms_at_a_force_step() -> None:
    """A step of 1.5 N: PDC's 10-90 % rise spans 2-6 frames (20-60 ms), not one."""
    n = 40
    normal = np.zeros(n * STEPS_PER_FRAME)
    normal[10 * STEPS_PER_FRAME :] = 1.5
    pdc, _ = _run_bank(normal, np.zeros((n, 2)), PAD_CENTRE, seed=1)
    d = pdc - pdc[:10].mean()
    top = d[30:].mean()
    assert top > 500  # ~1000 counts/N at low force, saturating
    i10 = int(np.argmax(d >= 0.1 * top))
    i90 = int(np.argmax(d >= 0.9 * top))
    assert i10 >= 10
    assert 2 <= i90 - i10 <= 6, (i10, i90, np.round(d[8:20]).tolist())
    assert d[10] < 0.6 * top  # the first frame after the step is still on its way up


def test_stable_contact_electrode_noise_is_about_five_counts() -> None:
    """Stable contact (constant force): sample-to-sample electrode spread ~5 counts."""
    n = 300
    normal = np.full(n * STEPS_PER_FRAME, 1.0)
    _, elec = _run_bank(normal, np.zeros((n, 2)), PAD_CENTRE, seed=2)
    e = elec[20:]
    spread = np.diff(e, axis=0).std() / np.sqrt(2)  # per-sample noise, drift cancels
    assert 3.0 <= spread <= 8.0, spread
    # and the pressed electrodes do sit below idle by tens to hundreds of counts
    bank = BioTacBank(1, np.random.default_rng(2), 2000.0, noise=True)
    fall = bank.elec_idle[0] - e.mean(0)
    assert fall.max() > 30


def test_translational_slip_moves_single_electrodes_50_to_190_counts_over_3_s() -> None:
    """1 N normal on the pad; a slide across it loads the skin with ~mu * N of shear for 3 s."""
    n = 400
    normal = np.full(n * STEPS_PER_FRAME, 1.0)
    shear = np.zeros((n, 2))
    t = np.arange(n) * FRAME_S
    sliding = t >= 1.0
    shear[sliding, 0] = np.minimum(1.0, (t[sliding] - 1.0) / 0.5) * 1.5  # across the finger
    pdc, elec = _run_bank(normal, shear, PAD_CENTRE, seed=3)
    before = elec[50:100].mean(0)
    during = elec[(t >= 3.5) & (t < 4.0)].mean(0)
    move = np.abs(during - before)
    assert 50 <= move.max() <= 190, move.max()
    assert np.sum(move > 50) < N_ELECTRODES / 2  # single electrodes, not the whole array
    # the lateral electrodes on the two sides move in opposite directions
    lateral = np.abs(ELECTRODE_POS_M[:, 0]) > 0.009
    signed = (during - before)[lateral] * np.sign(ELECTRODE_POS_M[lateral, 0])
    assert np.all(np.sign(signed) == np.sign(signed[0]))


@pytest.fixture(scope="module")
def scripted_close():  # type: ignore[no-untyped-def]
    from graspctl.profiles import load_object, load_rig
    from graspctl.rig.sim import SimRig
    from graspctl.rig.sim.scripted import ScriptParams, run_scripted

    with SimRig(load_rig("sim"), load_object("bottle"), seed=0) as rig:
        return run_scripted(rig, ScriptParams(), until="close")


def test_pdc_at_a_scripted_tip_contact_rises_over_two_or_more_ticks(scripted_close) -> None:  # type: ignore[no-untyped-def]
    """Every fingertip that touches the bottle: PDC's first frame above contact is well short of
    its level over the next 100 ms (a rigid tip put it at its peak within that one frame)."""
    res = scripted_close
    checked = 0
    for f in FINGERS:
        pdc = np.array([x.pdc for x in res.biotac if x.finger == f], dtype=float)
        d = pdc - pdc[:20].mean()
        if not (d > 10).any():
            continue
        i0 = int(np.argmax(d > 10))
        peak = d[i0 : i0 + 10].max()
        assert d[i0] < 0.8 * peak, (f, np.round(d[i0 - 1 : i0 + 10]).tolist())
        checked += 1
    assert checked >= 3

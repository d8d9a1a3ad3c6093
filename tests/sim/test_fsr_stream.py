"""FsrPadStream.effective_force_one (the rig's ~10 Hz update) gives effective_force_n's floats."""

from __future__ import annotations

import numpy as np

from graspctl.frames import FINGERS
from graspctl.rig.sim.fsr_model import FsrPadModel


def test_one_sample_in_floats_equals_the_array_path() -> None:
    model = FsrPadModel.from_seed(FINGERS, 11)
    a, b = model.stream(), model.stream()
    rng = np.random.default_rng(5)
    n = len(FINGERS)
    for step in range(600):
        f = rng.choice([0.0, 0.05, 0.12, 1.0, 30.0]) * rng.random(n)
        if step % 7 == 0:
            f[: step % n] = 0.0  # unloading, below the actuation force, exactly zero
        dt = float(rng.choice([0.1, 0.1, 0.11, 0.002]))
        want = a.effective_force_n(f[None], dt)[0]
        got = b.effective_force_one(f.tolist(), dt)
        assert np.array_equal(np.array(got).view(np.int64), want.view(np.int64)), step
        assert np.array_equal(a._peak.view(np.int64), b._peak.view(np.int64)), step
        assert np.array_equal(a._creep.view(np.int64), b._creep.view(np.int64)), step

"""numpy's exp and log inner loops as graspctl/rig/sim/ufunc_loops.py finds and calls them."""

from __future__ import annotations

import numpy as np
import pytest

from graspctl.rig.sim import kernels
from graspctl.rig.sim.ufunc_loops import call_unary, unary_loop, unary_loop_matches


@pytest.mark.parametrize("uf", [np.exp, np.log, np.sqrt])
def test_the_loop_gives_numpys_bits(uf: np.ufunc) -> None:
    loop = unary_loop(uf)
    assert loop is not None and loop.fn != 0
    rng = np.random.default_rng(7)
    for n in (1, 7, 8, 9, 64, 1001):
        x = rng.exponential(3.0, n) * (-1.0 if uf is np.exp else 1.0)
        assert unary_loop_matches(uf, loop, x)
        assert unary_loop_matches(uf, loop, x, 6)  # into every 6th float, as the log is
        out = np.empty(n)
        call_unary(loop, x, out)
        assert np.array_equal(out.view(np.int64), uf(x).view(np.int64))


def test_only_a_one_argument_ufunc_is_read() -> None:
    assert unary_loop(np.add) is None
    assert unary_loop(np.divmod) is None


def test_the_pipeline_finds_exp_and_log() -> None:
    got = kernels.numpy_loops()
    assert got is not None
    assert got == (unary_loop(np.exp), unary_loop(np.log))

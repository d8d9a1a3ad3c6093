"""ordered_matmul: the sensor pipeline's products, one summation order on every machine."""

from __future__ import annotations

import numpy as np
import pytest

from graspctl.rig.sim.products import ordered_matmul


def _python_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each term rounded, added left to right, in Python floats (no BLAS, no fused ops)."""
    out = np.empty((a.shape[0], b.shape[1]))
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            acc = float(a[i, 0]) * float(b[0, j])
            for c in range(1, a.shape[1]):
                acc = acc + float(a[i, c]) * float(b[c, j])
            out[i, j] = acc
    return out


# (9, 9, 5) and (23, 23, 5): odd-rowed high-pass blocks, where OpenBLAS' AVX2 kernel sums the
# last row in another order than the rows above it.
@pytest.mark.parametrize("shape", [(1, 1, 5), (2, 3, 3), (9, 9, 5), (23, 23, 5), (65, 65, 5)])
def test_sums_in_index_order(shape: tuple[int, int, int]) -> None:
    m, n, p = shape
    rng = np.random.default_rng(m * 100 + n)
    a, b = rng.normal(size=(m, n)), rng.normal(size=(n, p))
    got = ordered_matmul(a, b)
    assert got.shape == (m, p)
    assert np.array_equal(got, _python_sum(a, b))
    assert np.allclose(got, a @ b, rtol=0, atol=1e-12)


def test_broadcasts_over_leading_axes_as_matmul_does() -> None:
    rng = np.random.default_rng(7)
    x, rot = rng.normal(size=(4, 5, 2, 3)), rng.normal(size=(5, 3, 3))  # contact frames
    aug, mx = rng.normal(size=(3, 5, 6)), rng.normal(size=(6, 24))  # electrode exponents
    for a, b in ((x, rot), (aug, mx)):
        got = ordered_matmul(a, b)
        assert got.shape == (a @ b).shape
        assert np.allclose(got, a @ b, rtol=0, atol=1e-12)
    i, f = 2, 3
    assert np.array_equal(ordered_matmul(x, rot)[i, f], _python_sum(x[i, f], rot[f]))

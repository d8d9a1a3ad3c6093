"""Matrix products of the simulated sensors, summed in one order on every machine.

numpy's ``@`` hands float64 products to BLAS, whose kernels choose the order of the multiplies
and adds by CPU and by shape: OpenBLAS' Haswell kernel (an AMD EPYC with AVX2) sums the last row
of a product with an odd number of rows and 9 or more terms differently from the rows above it,
where the AVX-512 kernels of the machines before summed every row as one fused multiply-add
chain. The same trial's sensor signals could then differ in their last bits between machines
(a Ray cluster of mixed CPUs, or a CI runner), and the compiled loops (``kernels.py``) could
match numpy's only where BLAS happened to sum as they do.

Here each term is rounded on its own and the terms are added in index order, with no fused
multiply-add: ``np.add.accumulate`` is sequential by definition, and the compiled loops compute
exactly the same sums. Any machine gives the same bits.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def ordered_matmul(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """``a @ b`` (broadcast over leading axes as ``@`` does) as
    ``sum_c a[..., i, c] * b[..., c, j]``: each product rounded, added in order c = 0, 1, ...

    The terms are formed at once, ``(..., m, n, p)``: the products here are small (at most a
    65 x 65 high-pass block times 5 fingers)."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    terms = x[..., :, :, None] * y[..., None, :, :]
    out: FloatArray = np.add.accumulate(terms, axis=-2)[..., -1, :]
    return out

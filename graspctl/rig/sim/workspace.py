"""The compiled sensor pipeline's workspace: where its buffers, state and constants lie.

The loops of :mod:`.kernels` keep everything they share across a batch and across batches in
one float array ``ws``, located by one int array ``ix`` (:func:`build`, called once by
:class:`~graspctl.rig.sim.fast_pipeline.FastPipeline`): a compiled call's cost inside the
trial was mostly its arguments', each array type-checked and unboxed with the caches cold after
the physics (a no-op with 25 arguments took 37-45 us a call there, 8 us warm). Region ``r`` of
``ws`` is described at ``ix[REG + 4 r :]`` by its offset and up to three dimensions: the shapes
are given once, by the pipeline; the loops know only each region's number of axes. ``ix``
also holds a header (flags, the object's column count, numpy's loops) and the sensor columns.
The Python side works in views of the same regions (:func:`build` returns them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from graspctl.frames import FINGERS

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
_NF = len(FINGERS)

# header: the bank's drift on, FSR noise on, object columns; numpy's exp and log inner loops
# (ufunc_loops.Loop: address, data) where _tick calls them
IX_DRIFT, IX_FSR_NOISY, IX_NOBJ, IX_EXP, IX_EXP_DATA, IX_LOG, IX_LOG_DATA = range(7)
REG = 8
(
    R_SC, R_FIN, R_NSF, R_ST, R_DRIFT_GAIN, R_DEPTH, R_MX, R_SHEAR, R_AUG, R_LG, R_TL, R_G,
    R_TRUTH, R_EBUF, R_INTERP, R_FSR_F, R_Q, R_FP,
) = range(18)  # fmt: skip
N_REGIONS = 18
IX_TIP = REG + 4 * N_REGIONS  # then the sensor columns: tip contacts, net, FSR, distal, object
IX_NET = IX_TIP + _NF * 2 * 16
IX_FSR = IX_NET + _NF * 3
IX_DISTAL = IX_FSR + _NF * 3
IX_OBJ = IX_DISTAL + _NF

SC_SKIN_A, SC_SKIN_R, SC_ZI0, SC_U_MAX, SC_HP_FIRST = range(5)  # scalars (R_SC)
N_SC = 5
# per-finger rows (R_FIN): the skin lag's, the cooling's, the last TDC's and the high-pass's
# state, then constants of the bank and the FSR table
FIN_SKIN, FIN_COOL, FIN_LAST_TDC, FIN_HP_Z, FIN_P_SCALE, FIN_PDC_SAT, FIN_TAC_IDLE = range(7)
FIN_U_OFF, FIN_FSR_U = 7, 8
N_FIN = 9

# the plan's ints (a batch's counts, cached with its plan; fast_pipeline._Plan), then the rows of
# its BioTac samples (nbt), then of its FSR samples (nfsr)
P_K, P_NPAC, P_NPAC_C, P_NBT, P_NFSR, P_PDC_OFF, P_NSLOW, P_NQ, P_CARRY, P_FELT_ROW = range(10)
P_SEL = 10
# the plan's floats
PF_WALK_SCALE, PF_A_COOL = 0, 1


def build(
    shapes: Sequence[tuple[int, ...]], head: Sequence[int], cols: Sequence[I64]
) -> tuple[F64, I64, list[F64]]:
    """``ws`` (zeros) holding regions of ``shapes`` (in ``R_*`` order), ``ix`` (``head``, the
    regions, then ``cols`` one after another, from ``IX_TIP``) and a view of each region."""
    if len(shapes) != N_REGIONS or len(head) > REG:
        raise ValueError(f"{len(shapes)} regions, {len(head)} header entries")
    sizes = [math.prod(sh) for sh in shapes]
    ws = np.zeros(sum(sizes))
    regions = np.zeros(REG + 4 * N_REGIONS, dtype=np.int64)
    regions[: len(head)] = head
    views: list[F64] = []
    o = 0
    for r, (sh, n) in enumerate(zip(shapes, sizes, strict=True)):
        if not 1 <= len(sh) <= 3:
            raise ValueError(f"region {r}: {len(sh)} axes")
        regions[REG + 4 * r : REG + 4 * r + 1 + len(sh)] = (o, *sh)
        views.append(ws[o : o + n].reshape(sh))
        o += n
    return ws, np.concatenate((regions, *cols)), views

"""The simulated rig's sensor pipeline compiled with numba (optional extra ``fast``).

:meth:`graspctl.rig.sim.engine.Engine.process` in numpy costs ~130 numpy calls a control tick, and
their call overhead (1-10 us each here) was most of the trial's time beside the physics. This
module computes the same numbers in three compiled loops (run by :mod:`.fast_pipeline`), with
numpy kept for exactly the operations whose bits a loop would not reproduce:

- ``exp`` and ``log``: numpy's own SIMD versions (AVX-512 with Intel's SVML here; neither the C
  library's nor numpy's portable Tang table code, both measured) differ from the C library's in
  the last bit for ~5 % (exp) and ~0.01 % (log) of inputs, so they stay numpy calls on
  contiguous buffers between the loops (an element's result does not depend on its neighbours:
  checked at load);
- matrix products: neither side uses BLAS, whose summation order depends on the CPU and the
  shape (on an AVX2 machine OpenBLAS sums the last row of an odd-rowed product differently
  from the rows above it). Both compute :func:`~graspctl.rig.sim.products.ordered_matmul`'s
  sums, each term rounded and added in index order; :func:`load` checks the loops against it
  for every shape used before the compiled path is taken, and a PAC interpolation longer than
  ``MAX_K`` steps stays a numpy call.

Every other operation (+ - * /, sqrt, hypot, rint, the C library's exp for Python-float
temperature, ``np.interp``'s formula, the order of every sum) is written in the order numpy
evaluates it, so the frames are the numpy pipeline's to the bit: tests/sim/test_sim_kernels.py
compares the two, tests/sim/test_sim_speed_equivalence.py compares with the recorded reference.

``GRASPCTL_SIM_KERNEL=numpy`` turns the compiled path off (``numba`` insists on it; default
``auto``: used when numba imports and the checks pass).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from graspctl.frames import FINGERS, N_ELECTRODES
from graspctl.rig.sim.biotac import ELEC_F0_N, PDC_F0_N, VIB_V0_MPS
from graspctl.rig.sim.products import ordered_matmul

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
I32 = npt.NDArray[np.int32]

ENV = "GRASPCTL_SIM_KERNEL"
_NF = len(FINGERS)
_NE = N_ELECTRODES
HP_BLOCK = 64  # biotac.HP_BLOCK
MAX_K = 64
"""Longest sum (physics steps + 1) the compiled PAC interpolation takes (checked shapes)."""


# -------------------------------------------------------------------------- workspace ---
# The loops' buffers, state and constants live in one float workspace ``ws``, located by one int
# index ``ix`` (fast_pipeline.FastPipeline builds both): a compiled call's cost inside the trial
# was mostly its arguments', each array type-checked and unboxed with the caches cold after the
# physics (a no-op with stage a's 25 arguments 37-45 us a call there, 8 us warm). Region ``r``
# of ``ws`` is ``ix[_REG + 4 r :]``: its offset and up to three dimensions (the shapes are the
# pipeline's, given once in FastPipeline; the loops know only each region's number of axes).

IX_DRIFT, IX_FSR_NOISY, IX_NOBJ = 0, 1, 2  # header: the bank's drift on, FSR noise on, obj cols
_REG = 8
(
    R_SC, R_FIN, R_NSF, R_ST, R_DRIFT_GAIN, R_DEPTH, R_MX, R_SHEAR, R_AUG, R_LG, R_TL, R_G,
    R_TRUTH, R_EBUF, R_INTERP, R_FSR_F, R_Q, R_FP,
) = range(18)  # fmt: skip
N_REGIONS = 18
IX_TIP = _REG + 4 * N_REGIONS  # then the sensor columns: tip contacts, net, FSR, distal, object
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

# the plan's ints (a batch's counts, cached with its plan; fast_pipeline._Plan), then its rows
P_K, P_NPAC, P_NPAC_C, P_NBT, P_NFSR, P_PDC_OFF, P_NSLOW, P_NQ, P_CARRY, P_FELT_ROW = range(10)
P_SEL = 10
# the plan's floats
PF_WALK_SCALE, PF_A_COOL = 0, 1


def _v1(ws: F64, ix: I64, r: int) -> F64:
    b = _REG + 4 * r
    o = ix[b]
    return ws[o : o + ix[b + 1]]


def _v2(ws: F64, ix: I64, r: int) -> F64:
    b = _REG + 4 * r
    o, d0, d1 = ix[b], ix[b + 1], ix[b + 2]
    return ws[o : o + d0 * d1].reshape((d0, d1))


def _v3(ws: F64, ix: I64, r: int) -> F64:
    b = _REG + 4 * r
    o, d0, d1, d2 = ix[b], ix[b + 1], ix[b + 2], ix[b + 3]
    return ws[o : o + d0 * d1 * d2].reshape((d0, d1, d2))


# ------------------------------------------------------------------------------ loops ---
# Plain Python, compiled by load(). Each mirrors the numpy code in rig.py / biotac.py named in
# its docstring, operation by operation.


def _stage_a(rows: F64, ix: I64, ws: F64, xmat: F64, xpos: F64, pi: I64, w: F64) -> None:
    """Per-step normal force, slip, skin lag, FSR force (``process``), the BioTac rows' contact
    geometry up to the log and exp inputs (``_slow``), the PAC interpolation ``w @ felt``,
    ``w @ slip`` when ``npac > 0``, and with ``carry`` the last step's row to row 0 (the end of
    ``process``)."""
    sc = _v1(ws, ix, R_SC)
    fin = _v2(ws, ix, R_FIN)
    nsf = _v3(ws, ix, R_NSF)
    aug = _v3(ws, ix, R_AUG)
    lg = _v2(ws, ix, R_LG)
    tl = _v3(ws, ix, R_TL)
    ebuf = _v1(ws, ix, R_EBUF)
    truth = _v2(ws, ix, R_TRUTH)
    fsr_f = _v2(ws, ix, R_FSR_F)
    interp = _v2(ws, ix, R_INTERP)
    k = pi[P_K]
    pdc_off = pi[P_PDC_OFF]
    a = sc[SC_SKIN_A]
    r = sc[SC_SKIN_R]
    for i in range(k):
        for f in range(5):
            b0 = IX_TIP + (f * 2) * 16
            b1 = b0 + 16
            fn0 = rows[i, ix[b0 + 1]]
            fn1 = rows[i, ix[b1 + 1]]
            normal = fn0 + fn1
            sp0 = math.hypot(rows[i, ix[b0 + 14]], rows[i, ix[b0 + 15]]) * fn0
            sp1 = math.hypot(rows[i, ix[b1 + 14]], rows[i, ix[b1 + 15]]) * fn1
            nsf[0, i + 1, f] = normal
            nsf[1, i + 1, f] = (sp0 + sp1) / (normal + 1e-12)
            y = fin[FIN_SKIN, f] + a * normal
            fin[FIN_SKIN, f] = r * y
            nsf[2, i + 1, f] = y
            c3 = IX_FSR + f * 3
            fsr_f[i, f] = math.hypot(
                math.hypot(rows[i, ix[c3]], rows[i, ix[c3 + 1]]), rows[i, ix[c3 + 2]]
            )
    x = np.empty((2, 3))
    loc = np.empty((2, 3))
    for s in range(pi[P_NBT]):
        i = pi[P_SEL + s]
        for f in range(5):
            b0 = IX_TIP + (f * 2) * 16
            b1 = b0 + 16
            fn0 = rows[i, ix[b0 + 1]]
            fn1 = rows[i, ix[b1 + 1]]
            nrm = nsf[0, i + 1, f]
            d = ix[IX_DISTAL + f]
            for j in range(3):
                pw = fn0 * rows[i, ix[b0 + 4 + j]] + fn1 * rows[i, ix[b1 + 4 + j]]
                pw /= nrm + 1e-12
                x[0, j] = pw - xpos[d, j]
            c3 = IX_NET + f * 3
            f0 = rows[i, ix[c3]]
            f1 = rows[i, ix[c3 + 1]]
            f2 = rows[i, ix[c3 + 2]]
            n0 = rows[i, ix[b0 + 7]]
            n1 = rows[i, ix[b0 + 8]]
            n2 = rows[i, ix[b0 + 9]]
            dot = (f0 * n0 + f1 * n1) + f2 * n2
            x[1, 0] = f0 - dot * n0
            x[1, 1] = f1 - dot * n1
            x[1, 2] = f2 - dot * n2
            tang = math.sqrt((x[1, 0] * x[1, 0] + x[1, 1] * x[1, 1]) + x[1, 2] * x[1, 2])
            for p in range(2):  # x @ rot: (2, 3) @ (3, 3), rot = xmat row as 3 x 3
                for j in range(3):
                    acc = x[p, 0] * xmat[d, j]
                    for q in range(1, 3):
                        acc += x[p, q] * xmat[d, q * 3 + j]
                    loc[p, j] = acc
            aug[s, f, 0] = loc[0, 0]
            aug[s, f, 1] = loc[0, 1]
            aug[s, f, 2] = loc[0, 2]
            aug[s, f, 3] = (loc[0, 0] * loc[0, 0] + loc[0, 1] * loc[0, 1]) + loc[0, 2] * loc[0, 2]
            tl[s, f, 0] = loc[1, 0]
            tl[s, f, 1] = loc[1, 1]
            fl = nsf[2, i + 1, f]
            g = fl * (1.0 / ELEC_F0_N)
            if nrm <= 1e-6 or fl <= 1e-6:
                g = 1e-300
            lg[s, f] = g
            ebuf[pdc_off + s * 5 + f] = fl * (-1.0 / PDC_F0_N)
            truth[s, f] = nrm
            truth[s, 5 + f] = tang
            truth[s, 10 + f] = nsf[1, i + 1, f]
            truth[s, 15 + f] = fsr_f[i, f]
        for j in range(ix[IX_NOBJ]):
            truth[s, 20 + j] = rows[i, ix[IX_OBJ + j]]
    for m in range(pi[P_NPAC_C]):  # w @ felt, w @ slip over rows 0..k (row 0: the last batch's)
        for f in range(5):
            af = w[m, 0] * nsf[2, 0, f]
            asl = w[m, 0] * nsf[1, 0, f]
            for q in range(1, k + 1):
                af += w[m, q] * nsf[2, q, f]
                asl += w[m, q] * nsf[1, q, f]
            interp[m, f] = af
            interp[m, 5 + f] = asl
            ebuf[m * 5 + f] = af * (-1.0 / PDC_F0_N)
    if pi[P_CARRY]:
        for c in range(3):
            for f in range(5):
                nsf[c, 0, f] = nsf[c, k, f]


def _stage_b(
    ws: F64, ix: I64, pi: I64, h_full: F64, h_last: F64, vib: F64, noise_idle: F64
) -> None:
    """PAC float counts into ``q`` (``BioTacBank.pac_into``, finger-major after ``nslow``) and
    the electrodes' exponent ``aug @ mx`` into ``g`` (``slow_into``)."""
    sc = _v1(ws, ix, R_SC)
    fin = _v2(ws, ix, R_FIN)
    ebuf = _v1(ws, ix, R_EBUF)
    interp = _v2(ws, ix, R_INTERP)
    q = _v1(ws, ix, R_Q)
    aug = _v3(ws, ix, R_AUG)
    mx = _v2(ws, ix, R_MX)
    g = _v3(ws, ix, R_G)
    npac = pi[P_NPAC]
    nslow = pi[P_NSLOW]
    zi0 = sc[SC_ZI0]
    v0sq = VIB_V0_MPS**2
    p = np.empty((HP_BLOCK + 1, 5))
    hz = np.empty((HP_BLOCK + 1, 5))
    for s in range(0, npac, HP_BLOCK):
        e = min(npac, s + HP_BLOCK)
        mm = e - s
        h = h_full if mm == HP_BLOCK else h_last
        for i in range(mm):
            for f in range(5):
                p[i, f] = (1.0 - ebuf[(s + i) * 5 + f]) * fin[FIN_P_SCALE, f]
        if sc[SC_HP_FIRST] != 0.0 and s == 0:
            for f in range(5):
                fin[FIN_HP_Z, f] = zi0 * p[0, f]
        for f in range(5):
            p[mm, f] = fin[FIN_HP_Z, f]
        for i in range(mm + 1):
            for f in range(5):
                acc = h[i, 0] * p[0, f]
                for c in range(1, mm + 1):
                    acc += h[i, c] * p[c, f]
                hz[i, f] = acc
        for f in range(5):
            fin[FIN_HP_Z, f] = hz[mm, f]
        for i in range(mm):
            t = s + i
            for f in range(5):
                sl = interp[t, 5 + f]
                qq = sl * sl
                amp = interp[t, f] * qq
                qq += v0sq
                amp /= qq
                amp *= vib[t, f]
                q[nslow + f * npac + t] = (amp + hz[i, f]) + noise_idle[t, f]
    if npac > 0:
        sc[SC_HP_FIRST] = 0.0
    for s in range(pi[P_NBT]):
        for f in range(5):
            for j in range(_NE):
                acc = aug[s, f, 0] * mx[0, j]
                for c in range(1, 6):
                    acc += aug[s, f, c] * mx[c, j]
                g[s, f, j] = acc


def _stage_c(
    ws: F64,
    ix: I64,
    pi: I64,
    pf: F64,
    enoise: F64,
    walk: F64,
    snoise: F64,
    out: I32,
    fsr_f: F64,
    fsr_noise: F64,
    fsr_out: I32,
) -> None:
    """Electrodes, PDC, TDC, TAC (``slow_into``), all BioTac counts quantised (``quantise``),
    and the FSR counts (``FsrCountsTable.ideal_counts`` + noise + ``quantise_counts``)."""
    sc = _v1(ws, ix, R_SC)
    fin = _v2(ws, ix, R_FIN)
    nsf = _v3(ws, ix, R_NSF)
    g = _v3(ws, ix, R_G)
    depth = _v2(ws, ix, R_DEPTH)
    st = _v2(ws, ix, R_ST)
    tl = _v3(ws, ix, R_TL)
    shear = _v2(ws, ix, R_SHEAR)
    drift_gain = _v1(ws, ix, R_DRIFT_GAIN)
    ebuf = _v1(ws, ix, R_EBUF)
    q = _v1(ws, ix, R_Q)
    fp = _v1(ws, ix, R_FP)
    nbt = pi[P_NBT]
    pdc_off = pi[P_PDC_OFF]
    nel = nbt * 5 * _NE
    if nbt > 0:
        if ix[IX_DRIFT]:
            walk_scale = pf[PF_WALK_SCALE]
            for f in range(5):
                for c in range(_NE + 2):
                    st[f, c] += (walk[f, c] * walk_scale) * drift_gain[c]
        for s in range(nbt):
            for f in range(5):
                t0 = tl[s, f, 0]
                t1 = tl[s, f, 1]
                base = (s * 5 + f) * _NE
                for j in range(_NE):
                    sh = t0 * shear[0, j] + t1 * shear[1, j]
                    v = g[s, f, j] * depth[f, j]
                    v += st[f, 2 + j]
                    v -= sh
                    q[base + j] = v + enoise[s, f, j]
        a_cool = pf[PF_A_COOL]
        felt_row = pi[P_FELT_ROW]
        for f in range(5):
            fn = nsf[2, felt_row, f]
            target = 60.0 * (1.0 - math.exp(-fn)) if fn > 0.05 else 0.0
            fin[FIN_COOL, f] += (target - fin[FIN_COOL, f]) * a_cool
            tdc = st[f, 1] - fin[FIN_COOL, f]
            tac = fin[FIN_TAC_IDLE, f] - 40.0 * (tdc - fin[FIN_LAST_TDC, f])
            fin[FIN_LAST_TDC, f] = tdc
            for s in range(nbt):
                b = nel + (s * 5 + f) * 3
                e = ebuf[pdc_off + s * 5 + f] * -fin[FIN_PDC_SAT, f]
                e += st[f, 0]
                q[b] = (snoise[s, f, 0] + 0.0) + e
                q[b + 1] = snoise[s, f, 1] + tdc
                q[b + 2] = snoise[s, f, 2] + tac
    for i in range(pi[P_NQ]):
        v = np.rint(q[i])
        if v < 0.0:
            v = 0.0
        if v > 4095.0:
            v = 4095.0
        out[i] = np.int32(v)
    n = fp.shape[0]
    u_max = sc[SC_U_MAX]
    fsr_noisy = ix[IX_FSR_NOISY] != 0
    for i in range(pi[P_NFSR]):
        for f in range(5):
            u = math.sqrt(fsr_f[i, f] * fin[FIN_FSR_U, f])
            if u > u_max:
                u = u_max
            u += fin[FIN_U_OFF, f]
            j = int(math.floor(u))  # np.interp on xp = 0, 1, ..., n - 1
            if j >= n - 1 or u == float(j):
                v = fp[min(j, n - 1)]
            else:
                slope = (fp[j + 1] - fp[j]) / ((j + 1.0) - j)
                v = slope * (u - j) + fp[j]
            if fsr_noisy:
                v += fsr_noise[i, f]
            if v < 0.0:
                v = 0.0
            if v > 1023.0:
                v = 1023.0
            fsr_out[i, f] = np.int32(v)


def _matmul(a: F64, b: F64, out: F64) -> None:
    """``a @ b`` as the loops compute it (for the load-time check)."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            acc = a[i, 0] * b[0, j]
            for c in range(1, a.shape[1]):
                acc += a[i, c] * b[c, j]
            out[i, j] = acc


# ----------------------------------------------------------------------------- loading ---

_LOADED: dict[str, Any] | None = None
_FAILED: str | None = None


def _compile() -> dict[str, Any]:
    import numba

    for n in ("_v1", "_v2", "_v3"):  # the workspace's views, inlined into the loops
        globals()[n] = numba.njit(inline="always")(globals()[n])
    jit: Callable[[Any], Any] = numba.njit(cache=True, nogil=True)
    return {n: jit(globals()[n]) for n in ("_stage_a", "_stage_b", "_stage_c", "_matmul")}


def same_product(k: dict[str, Any], a: F64, b: F64) -> bool:
    """Whether the loops' ``a @ b`` equals the numpy pipeline's (``ordered_matmul``; ``a``,
    ``b`` as the pipeline lays them out). Unequal only where the compiler fused a multiply and
    an add, which numba does not do unless told to (no ``fastmath``)."""
    out = np.empty((a.shape[0], b.shape[1]))
    k["_matmul"](np.ascontiguousarray(a), np.ascontiguousarray(b), out)
    return bool(np.array_equal(out, ordered_matmul(a, b)))


def _check(k: dict[str, Any]) -> str | None:
    """None if the loops' products with C-ordered operands (the PAC high-pass and the contact
    frames' rotation) equal the numpy pipeline's, and numpy's exp is elementwise; else why not."""
    rng = np.random.default_rng(0x51)
    shapes = [(2, 3, 3)] + [(mm + 1, mm + 1, 5) for mm in range(1, HP_BLOCK + 1)]
    for _ in range(3):
        for m, n, p in shapes:
            if not same_product(k, rng.normal(size=(m, n)), rng.normal(size=(n, p))):
                return f"the loops' ({m}x{n}) @ ({n}x{p}) differs from ordered_matmul's"
        x = rng.exponential(3.0, 999) * -1.0
        parts = np.concatenate([np.exp(x[i : i + 7]) for i in range(0, x.size, 7)])
        if not np.array_equal(parts, np.exp(x)):
            return "numpy's exp depends on the array around an element"
    return None


def load() -> dict[str, Any] | None:
    """The compiled loops, or None (numba absent, ``GRASPCTL_SIM_KERNEL=numpy``, a check
    failed). Compiles on first use (cached on disk by numba), once per process."""
    global _LOADED, _FAILED
    mode = os.environ.get(ENV, "auto").strip().lower()
    if mode == "numpy":
        return None
    if _LOADED is None and _FAILED is None:
        try:
            k = _compile()
        except ImportError as e:
            _FAILED = f"numba is not installed ({e})"
        else:
            _FAILED = _check(k)
            if _FAILED is None:
                _LOADED = k
    if _LOADED is None and mode == "numba":
        raise RuntimeError(f"{ENV}=numba: compiled sensor pipeline unavailable: {_FAILED}")
    return _LOADED


def unavailable_reason() -> str | None:
    """Why :func:`load` returned None (after it was called), else None."""
    return _FAILED


def mark_unavailable(reason: str) -> None:
    """Record why an engine could not take the compiled path (see unavailable_reason)."""
    global _FAILED
    _FAILED = reason

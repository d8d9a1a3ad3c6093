"""The simulated rig's sensor pipeline compiled with numba (optional extra ``fast``).

:meth:`graspctl.rig.sim.rig._Engine.process` in numpy costs ~130 numpy calls a control tick, and
their call overhead (1-10 us each here) was most of the trial's time beside the physics. This
module computes the same numbers in three compiled loops (run by :mod:`.fast_pipeline`, their
buffers laid out by :mod:`.workspace`), with numpy kept for exactly the operations whose bits a
loop would not reproduce:

- ``exp`` and ``log``: numpy's own SIMD versions (AVX-512 with Intel's SVML here; neither the C
  library's nor numpy's portable Tang table code, both measured) differ from the C library's in
  the last bit for ~5 % (exp) and ~0.01 % (log) of inputs, so they stay numpy's: its own inner
  loops, called from inside the compiled code on the same buffers with the same strides
  (:func:`_tick`, the whole batch in one call; :mod:`.ufunc_loops` finds the loops and
  :func:`numpy_loops` compares them with numpy's results), or else numpy calls between the
  three loops (an element's result does not depend on its neighbours: checked at load);
- matrix products: OpenBLAS computes each element of a small ``dgemm`` as one fused
  multiply-add chain over k in order, which the loops do with LLVM's ``fma``; :func:`load`
  checks that against numpy's ``@`` for every shape used before the compiled path is taken, and
  a shape that is not covered (one-row products, which numpy sends to ``gemv``; sums over more
  than 64 steps) stays a numpy call.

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
from graspctl.rig.sim import workspace as W
from graspctl.rig.sim.biotac import ELEC_F0_N, PDC_F0_N, VIB_V0_MPS
from graspctl.rig.sim.ufunc_loops import Loop, unary_loop, unary_loop_matches

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
I32 = npt.NDArray[np.int32]

ENV = "GRASPCTL_SIM_KERNEL"
_NF = len(FINGERS)
_NE = N_ELECTRODES
HP_BLOCK = 64  # biotac.HP_BLOCK
MAX_K = 64
"""Longest sum (physics steps + 1) the compiled PAC interpolation takes (checked shapes)."""


def _fma(a: float, b: float, c: float) -> float:
    """``a * b + c`` rounded once; replaced by LLVM's ``fma`` intrinsic when compiled."""
    return a * b + c  # pragma: no cover - only the compiled version is ever called


def _v1(ws: F64, ix: I64, r: int) -> F64:
    b = W.REG + 4 * r
    o = ix[b]
    return ws[o : o + ix[b + 1]]


def _v2(ws: F64, ix: I64, r: int) -> F64:
    b = W.REG + 4 * r
    o, d0, d1 = ix[b], ix[b + 1], ix[b + 2]
    return ws[o : o + d0 * d1].reshape((d0, d1))


def _v3(ws: F64, ix: I64, r: int) -> F64:
    b = W.REG + 4 * r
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
    sc = _v1(ws, ix, W.R_SC)
    fin = _v2(ws, ix, W.R_FIN)
    nsf = _v3(ws, ix, W.R_NSF)
    aug = _v3(ws, ix, W.R_AUG)
    lg = _v2(ws, ix, W.R_LG)
    tl = _v3(ws, ix, W.R_TL)
    ebuf = _v1(ws, ix, W.R_EBUF)
    truth = _v2(ws, ix, W.R_TRUTH)
    fsr_f = _v2(ws, ix, W.R_FSR_F)
    interp = _v2(ws, ix, W.R_INTERP)
    k = pi[W.P_K]
    pdc_off = pi[W.P_PDC_OFF]
    a = sc[W.SC_SKIN_A]
    r = sc[W.SC_SKIN_R]
    for i in range(k):
        for f in range(5):
            b0 = W.IX_TIP + (f * 2) * 16
            b1 = b0 + 16
            fn0 = rows[i, ix[b0 + 1]]
            fn1 = rows[i, ix[b1 + 1]]
            normal = fn0 + fn1
            sp0 = math.hypot(rows[i, ix[b0 + 14]], rows[i, ix[b0 + 15]]) * fn0
            sp1 = math.hypot(rows[i, ix[b1 + 14]], rows[i, ix[b1 + 15]]) * fn1
            nsf[0, i + 1, f] = normal
            nsf[1, i + 1, f] = (sp0 + sp1) / (normal + 1e-12)
            y = fin[W.FIN_SKIN, f] + a * normal
            fin[W.FIN_SKIN, f] = r * y
            nsf[2, i + 1, f] = y
            c3 = W.IX_FSR + f * 3
            fsr_f[i, f] = math.hypot(
                math.hypot(rows[i, ix[c3]], rows[i, ix[c3 + 1]]), rows[i, ix[c3 + 2]]
            )
    x = np.empty((2, 3))
    loc = np.empty((2, 3))
    for s in range(pi[W.P_NBT]):
        i = pi[W.P_SEL + s]
        for f in range(5):
            b0 = W.IX_TIP + (f * 2) * 16
            b1 = b0 + 16
            fn0 = rows[i, ix[b0 + 1]]
            fn1 = rows[i, ix[b1 + 1]]
            nrm = nsf[0, i + 1, f]
            d = ix[W.IX_DISTAL + f]
            for j in range(3):
                pw = fn0 * rows[i, ix[b0 + 4 + j]] + fn1 * rows[i, ix[b1 + 4 + j]]
                pw /= nrm + 1e-12
                x[0, j] = pw - xpos[d, j]
            c3 = W.IX_NET + f * 3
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
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(x[p, q], xmat[d, q * 3 + j], acc)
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
        for j in range(ix[W.IX_NOBJ]):
            truth[s, 20 + j] = rows[i, ix[W.IX_OBJ + j]]
    for m in range(pi[W.P_NPAC_C]):  # w @ felt, w @ slip over rows 0..k (row 0: the last batch's)
        for f in range(5):
            af = 0.0
            asl = 0.0
            for q in range(k + 1):
                af = _fma(w[m, q], nsf[2, q, f], af)
                asl = _fma(w[m, q], nsf[1, q, f], asl)
            interp[m, f] = af
            interp[m, 5 + f] = asl
            ebuf[m * 5 + f] = af * (-1.0 / PDC_F0_N)
    if pi[W.P_CARRY]:
        for c in range(3):
            for f in range(5):
                nsf[c, 0, f] = nsf[c, k, f]


def _stage_b(
    ws: F64, ix: I64, pi: I64, h_full: F64, h_last: F64, vib: F64, noise_idle: F64
) -> None:
    """PAC float counts into ``q`` (``BioTacBank.pac_into``, finger-major after ``nslow``) and
    the electrodes' exponent ``aug @ mx`` into ``g`` (``slow_into``)."""
    sc = _v1(ws, ix, W.R_SC)
    fin = _v2(ws, ix, W.R_FIN)
    ebuf = _v1(ws, ix, W.R_EBUF)
    interp = _v2(ws, ix, W.R_INTERP)
    q = _v1(ws, ix, W.R_Q)
    aug = _v3(ws, ix, W.R_AUG)
    mx = _v2(ws, ix, W.R_MX)
    g = _v3(ws, ix, W.R_G)
    npac = pi[W.P_NPAC]
    nslow = pi[W.P_NSLOW]
    zi0 = sc[W.SC_ZI0]
    v0sq = VIB_V0_MPS**2
    p = np.empty((HP_BLOCK + 1, 5))
    hz = np.empty((HP_BLOCK + 1, 5))
    for s in range(0, npac, HP_BLOCK):
        e = min(npac, s + HP_BLOCK)
        mm = e - s
        h = h_full if mm == HP_BLOCK else h_last
        for i in range(mm):
            for f in range(5):
                p[i, f] = (1.0 - ebuf[(s + i) * 5 + f]) * fin[W.FIN_P_SCALE, f]
        if sc[W.SC_HP_FIRST] != 0.0 and s == 0:
            for f in range(5):
                fin[W.FIN_HP_Z, f] = zi0 * p[0, f]
        for f in range(5):
            p[mm, f] = fin[W.FIN_HP_Z, f]
        for i in range(mm + 1):
            for f in range(5):
                acc = 0.0
                for c in range(mm + 1):
                    acc = _fma(h[i, c], p[c, f], acc)
                hz[i, f] = acc
        for f in range(5):
            fin[W.FIN_HP_Z, f] = hz[mm, f]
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
        sc[W.SC_HP_FIRST] = 0.0
    for s in range(pi[W.P_NBT]):
        for f in range(5):
            for j in range(_NE):
                acc = 0.0
                for c in range(6):
                    acc = _fma(aug[s, f, c], mx[c, j], acc)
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
    nfsr: int,
    fsr_f: F64,
    fsr_noise: F64,
    fsr_out: I32,
) -> None:
    """Electrodes, PDC, TDC, TAC (``slow_into``), all BioTac counts quantised (``quantise``),
    and the first ``nfsr`` FSR samples' counts (:func:`_stage_fsr`)."""
    fin = _v2(ws, ix, W.R_FIN)
    nsf = _v3(ws, ix, W.R_NSF)
    g = _v3(ws, ix, W.R_G)
    depth = _v2(ws, ix, W.R_DEPTH)
    st = _v2(ws, ix, W.R_ST)
    tl = _v3(ws, ix, W.R_TL)
    shear = _v2(ws, ix, W.R_SHEAR)
    drift_gain = _v1(ws, ix, W.R_DRIFT_GAIN)
    ebuf = _v1(ws, ix, W.R_EBUF)
    q = _v1(ws, ix, W.R_Q)
    nbt = pi[W.P_NBT]
    pdc_off = pi[W.P_PDC_OFF]
    nel = nbt * 5 * _NE
    if nbt > 0:
        if ix[W.IX_DRIFT]:
            walk_scale = pf[W.PF_WALK_SCALE]
            for f in range(5):
                for c in range(_NE + 2):
                    st[f, c] += (walk[f, c] * walk_scale) * drift_gain[c]
        for s in range(nbt):
            for f in range(5):
                t0 = tl[s, f, 0]
                t1 = tl[s, f, 1]
                base = (s * 5 + f) * _NE
                for j in range(_NE):
                    sh = _fma(t1, shear[1, j], _fma(t0, shear[0, j], 0.0))
                    v = g[s, f, j] * depth[f, j]
                    v += st[f, 2 + j]
                    v -= sh
                    q[base + j] = v + enoise[s, f, j]
        a_cool = pf[W.PF_A_COOL]
        felt_row = pi[W.P_FELT_ROW]
        for f in range(5):
            fn = nsf[2, felt_row, f]
            target = 60.0 * (1.0 - math.exp(-fn)) if fn > 0.05 else 0.0
            fin[W.FIN_COOL, f] += (target - fin[W.FIN_COOL, f]) * a_cool
            tdc = st[f, 1] - fin[W.FIN_COOL, f]
            tac = fin[W.FIN_TAC_IDLE, f] - 40.0 * (tdc - fin[W.FIN_LAST_TDC, f])
            fin[W.FIN_LAST_TDC, f] = tdc
            for s in range(nbt):
                b = nel + (s * 5 + f) * 3
                e = ebuf[pdc_off + s * 5 + f] * -fin[W.FIN_PDC_SAT, f]
                e += st[f, 0]
                q[b] = (snoise[s, f, 0] + 0.0) + e
                q[b + 1] = snoise[s, f, 1] + tdc
                q[b + 2] = snoise[s, f, 2] + tac
    for i in range(pi[W.P_NQ]):
        v = np.rint(q[i])
        if v < 0.0:
            v = 0.0
        if v > 4095.0:
            v = 4095.0
        out[i] = np.int32(v)
    _stage_fsr(ws, ix, nfsr, fsr_f, fsr_noise, fsr_out)


def _stage_fsr(ws: F64, ix: I64, nfsr: int, fsr_f: F64, fsr_noise: F64, fsr_out: I32) -> None:
    """FSR counts of ``nfsr`` samples' forces ``fsr_f`` (``FsrCountsTable.ideal_counts`` +
    noise + ``quantise_counts``)."""
    sc = _v1(ws, ix, W.R_SC)
    fin = _v2(ws, ix, W.R_FIN)
    fp = _v1(ws, ix, W.R_FP)
    n = fp.shape[0]
    u_max = sc[W.SC_U_MAX]
    fsr_noisy = ix[W.IX_FSR_NOISY] != 0
    for i in range(nfsr):
        for f in range(5):
            u = math.sqrt(fsr_f[i, f] * fin[W.FIN_FSR_U, f])
            if u > u_max:
                u = u_max
            u += fin[W.FIN_U_OFF, f]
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


def _loop_call(fn: int, args: int, dims: int, steps: int, data: int) -> None:
    """numpy's inner loop at ``fn`` on the pointers given as integers; an LLVM call through
    the address when compiled (load())."""
    raise NotImplementedError  # pragma: no cover - only the compiled version is ever called


def _unary(ix: I64, fn: int, x: int, y: int, n: int, sx: int, sy: int, sp: I64) -> None:
    """numpy's loop ``ix[fn]`` (data ``ix[fn + 1]``) over ``n`` floats from address ``x`` to
    ``y``, strides ``sx``, ``sy`` bytes, as a ufunc call with one loop hands them over
    (``sp``: five ints of scratch for its args, dims and steps)."""
    sp[0] = x
    sp[1] = y
    sp[2] = n
    sp[3] = sx
    sp[4] = sy
    a = sp.ctypes.data
    _loop_call(ix[fn], a, a + 16, a + 24, ix[fn + 1])


def _tick(
    rows: F64,
    ix: I64,
    ws: F64,
    xmat: F64,
    xpos: F64,
    pi: I64,
    pf: F64,
    w: F64,
    h_full: F64,
    h_last: F64,
    vib: F64,
    noise_idle: F64,
    enoise: F64,
    walk: F64,
    snoise: F64,
    out: I32,
    nfsr: int,
    fsr_f: F64,
    fsr_noise: F64,
    fsr_out: I32,
) -> None:
    """A whole batch in one call: :func:`_stage_a`, numpy's exp and log loops on the same
    buffers as ``FastPipeline.process`` calls them between the loops, :func:`_stage_b`, the
    electrodes' ``exp(-exp(g))``, :func:`_stage_c`; the FSR samples' forces copied into
    ``fsr_f`` (the hysteresis keeps them) and the first ``nfsr`` quantised."""
    _stage_a(rows, ix, ws, xmat, xpos, pi, w)
    nbt = pi[W.P_NBT]
    sp = np.empty(5, dtype=np.int64)
    base = ws.ctypes.data
    ne = pi[W.P_PDC_OFF] + nbt * 5
    if ne > 0:
        e = base + 8 * ix[W.REG + 4 * W.R_EBUF]
        _unary(ix, W.IX_EXP, e, e, ne, 8, 8, sp)
    if nbt > 0:  # log(lg) into aug[..., 5]: a strided output, 6 floats apart
        lg = base + 8 * ix[W.REG + 4 * W.R_LG]
        aug5 = base + 8 * (ix[W.REG + 4 * W.R_AUG] + 5)
        _unary(ix, W.IX_LOG, lg, aug5, nbt * 5, 8, 48, sp)
    _stage_b(ws, ix, pi, h_full, h_last, vib, noise_idle)
    if nbt > 0:
        g = _v1(ws, ix, W.R_G)
        ng = nbt * 5 * _NE
        ga = base + 8 * ix[W.REG + 4 * W.R_G]
        _unary(ix, W.IX_EXP, ga, ga, ng, 8, 8, sp)
        for i in range(ng):
            g[i] = -g[i]
        _unary(ix, W.IX_EXP, ga, ga, ng, 8, 8, sp)
    src = _v2(ws, ix, W.R_FSR_F)
    for i in range(pi[W.P_NFSR]):
        r = pi[W.P_SEL + nbt + i]
        for f in range(5):
            fsr_f[i, f] = src[r, f]
    _stage_c(ws, ix, pi, pf, enoise, walk, snoise, out, nfsr, fsr_f, fsr_noise, fsr_out)


def _matmul(a: F64, b: F64, out: F64) -> None:
    """``a @ b`` as the loops compute it (for the load-time check)."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            acc = 0.0
            for c in range(a.shape[1]):
                acc = _fma(a[i, c], b[c, j], acc)
            out[i, j] = acc


# ----------------------------------------------------------------------------- loading ---

_LOADED: dict[str, Any] | None = None
_FAILED: str | None = None


def _compile() -> dict[str, Any]:
    import numba
    from llvmlite import ir
    from numba.core import types
    from numba.extending import intrinsic

    def fma_typing(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
        sig = types.float64(types.float64, types.float64, types.float64)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            d = ir.DoubleType()
            fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d] * 3))
            return builder.call(fn, args)

        return sig, codegen

    def loop_typing(typingctx: Any, fn: Any, args: Any, dims: Any, steps: Any, data: Any) -> Any:
        sig = types.void(types.int64, types.int64, types.int64, types.int64, types.int64)

        def codegen(context: Any, builder: Any, signature: Any, argv: Any) -> Any:
            p8 = ir.IntType(8).as_pointer()
            i64p = ir.IntType(64).as_pointer()
            fnty = ir.FunctionType(ir.VoidType(), [p8.as_pointer(), i64p, i64p, p8])
            f = builder.inttoptr(argv[0], fnty.as_pointer())
            ptrs = [p8.as_pointer(), i64p, i64p, p8]
            builder.call(f, [builder.inttoptr(v, t) for v, t in zip(argv[1:], ptrs, strict=True)])
            return context.get_dummy_value()

        return sig, codegen

    # The loops below call the module-level _fma, _loop_call, the views and each other: numba
    # resolves those globals when it compiles them.
    globals()["_fma"] = intrinsic(fma_typing)
    globals()["_loop_call"] = intrinsic(loop_typing)
    for n in ("_v1", "_v2", "_v3", "_unary"):  # inlined into the loops
        globals()[n] = numba.njit(inline="always")(globals()[n])
    jit: Callable[[Any], Any] = numba.njit(cache=True, nogil=True)
    out = {}
    for n in ("_stage_fsr", "_stage_a", "_stage_b", "_stage_c", "_tick", "_matmul"):
        out[n] = globals()[n] = jit(globals()[n])
    return out


def same_product(k: dict[str, Any], a: F64, b: F64) -> bool:
    """Whether the loops' ``a @ b`` equals numpy's (``a``, ``b`` as the pipeline lays them out)."""
    out = np.empty((a.shape[0], b.shape[1]))
    k["_matmul"](np.ascontiguousarray(a), np.ascontiguousarray(b), out)
    return bool(np.array_equal(out, a @ b))


def _check(k: dict[str, Any]) -> str | None:
    """None if the loops' products with C-ordered operands (the PAC high-pass and the contact
    frames' rotation) equal numpy's, and numpy's exp is elementwise; else why not."""
    rng = np.random.default_rng(0x51)
    shapes = [(2, 3, 3)] + [(mm + 1, mm + 1, 5) for mm in range(1, HP_BLOCK + 1)]
    for _ in range(3):
        for m, n, p in shapes:
            if not same_product(k, rng.normal(size=(m, n)), rng.normal(size=(n, p))):
                return f"numpy's ({m}x{n}) @ ({n}x{p}) is not an fma chain here"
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


_LOOPS: tuple[Loop, Loop] | None = None
_LOOPS_SEEN = False


def numpy_loops() -> tuple[Loop, Loop] | None:
    """numpy's float64 exp and log inner loops (:mod:`.ufunc_loops`) for :func:`_tick`, where
    they read as numpy's and give its bits, called as the pipeline calls them (exp in place,
    log into every 6th float), on lengths around its SIMD blocks' and the pipeline's; else None
    (the pipeline then calls numpy between the loops)."""
    global _LOOPS, _LOOPS_SEEN
    if not _LOOPS_SEEN:
        _LOOPS_SEEN = True
        le, ll = unary_loop(np.exp), unary_loop(np.log)
        ok = le is not None and ll is not None
        rng = np.random.default_rng(0x53)
        special = np.array([0.0, -0.0, 1e-300, 5e-324, -745.2, 709.8, -1e300, 1e300, 1.0])
        for n in [*range(1, 70), 105, 255, 999, 6400]:
            if not ok:
                break
            x = np.concatenate((special, rng.normal(0.0, 30.0, n)))[:n]
            y = np.abs(np.concatenate((special, rng.exponential(2.0, n))))[:n]
            assert le is not None and ll is not None
            ok = unary_loop_matches(np.exp, le, x) and unary_loop_matches(np.log, ll, y, 6)
        _LOOPS = (le, ll) if ok and le is not None and ll is not None else None
    return _LOOPS


def unavailable_reason() -> str | None:
    """Why :func:`load` returned None (after it was called), else None."""
    return _FAILED


def mark_unavailable(reason: str) -> None:
    """Record why an engine could not take the compiled path (see unavailable_reason)."""
    global _FAILED
    _FAILED = reason

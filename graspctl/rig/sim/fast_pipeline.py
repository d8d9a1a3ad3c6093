"""The simulated rig's sensor pipeline over the compiled loops of :mod:`.kernels`.

:class:`FastPipeline` is :meth:`graspctl.rig.sim.engine.Engine.process` for the loops: it keeps
the batch bookkeeping (what each batch samples, cached for repeating batches), the noise
draws (the same tables, in the same order), numpy's exp and log between the loops, and frame
building; the engine's numpy path stays the reference it must equal (tests/sim/
test_sim_kernels.py).
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from graspctl.frames import FINGERS, N_ELECTRODES
from graspctl.rig.sim import emit, kernels
from graspctl.rig.sim.biotac import PDC_F0_N, SKIN_TAU_S
from graspctl.rig.sim.kernels import F64, HP_BLOCK, I64, MAX_K
from graspctl.rig.sim.products import ordered_matmul

if TYPE_CHECKING:
    from graspctl.rig.sim.engine import Engine

_NF = len(FINGERS)
_NE = N_ELECTRODES


def pipeline(eng: Engine) -> FastPipeline | None:
    """The compiled pipeline for ``eng``, or None where :func:`load` gives no loops or the
    electrode products with this bank's matrices (their own memory layout) would differ."""
    k = kernels.load()
    if k is None:
        return None
    bt = eng.bt
    rng = np.random.default_rng(0x52)
    for _ in range(3):
        aug = rng.normal(size=(_NF, 6))
        tang = rng.normal(size=(_NF, 2, 3))[:, 1, :2]  # a strided view, as _slow passes it
        if not (
            kernels.same_product(k, aug, bt._elec_aug)
            and kernels.same_product(k, tang, bt._elec_shear)
        ):
            why = "the loops' electrode products differ from ordered_matmul's"
            kernels.mark_unavailable(why)
            if os.environ.get(kernels.ENV, "auto").strip().lower() == "numba":
                raise RuntimeError(f"{kernels.ENV}=numba: {why}")
            return None
    return FastPipeline(eng, k)


class _Plan:
    """What one batch samples (:meth:`FastPipeline._plan`) and the buffer views it works in,
    taken once: a batch that repeats (the control tick's) reuses them, so the tick slices no
    array and allocates only the counts its frames keep. ``pi`` and ``pf`` are its counts and
    rows as the loops read them (``kernels.P_*``, ``kernels.PF_*``)."""

    __slots__ = (
        "npac", "nbt", "nfsr", "rel_b", "rel_f", "fsel", "w", "npac_c", "h_full", "h_last",
        "pdc_off", "nel", "nslow", "ebuf", "lg", "aug_log", "g", "fcounts", "truth",
        "carry_to", "carry_from", "interp_f", "interp_s", "felt_w", "slip_w", "pdc_in",
        "carry_in_a", "fsr_rows", "nq", "pi", "pf",
    )  # fmt: skip

    def __init__(self, fp: FastPipeline, k: int, npac: int, nbt: int, nfsr: int) -> None:
        nsf = fp.nsf
        self.npac, self.nbt, self.nfsr = npac, nbt, nfsr
        self.rel_b: list[int] = []
        self.rel_f: list[int] = []
        self.fsel: slice | list[int] = slice(0, 0)
        self.w: F64 = fp.no_w
        self.npac_c = 0  # PAC samples interpolated in the loop (the rest: numpy, see process)
        self.h_full: F64 = fp.no_w
        self.h_last: F64 = fp.no_w
        self.pdc_off = npac * _NF
        self.nel = nbt * _NF * _NE
        # q (the workspace's): [electrodes | PDC, TDC, TAC | PAC (finger-major)], this long
        self.nslow = self.nel + nbt * _NF * 3
        self.nq = self.nslow + npac * _NF
        self.ebuf = fp.ebuf[: self.pdc_off + nbt * _NF]
        self.lg = fp.lg[:nbt]
        self.aug_log = fp.aug[:nbt, :, 5]
        self.g = fp.g[:nbt]
        self.fcounts = np.empty((nfsr, _NF), dtype=np.int32)  # scratch: only its tolist() leaves
        self.truth = fp.truth[:nbt]
        self.carry_to = nsf[:, 0]
        self.carry_from = nsf[:, k]
        self.interp_f = fp.interp[:npac, :_NF]
        self.interp_s = fp.interp[:npac, _NF:]
        self.felt_w = nsf[2, : k + 1]
        self.slip_w = nsf[1, : k + 1]
        self.pdc_in = fp.ebuf[: self.pdc_off].reshape(-1, 5)
        self.carry_in_a = True
        self.fsr_rows: F64 | None = None  # fp.fsr_f's rows of the FSR samples, a slice of them
        self.pi: I64 = np.zeros(kernels.P_SEL, dtype=np.int64)  # set by FastPipeline._plan
        self.pf = np.array([math.sqrt(nbt * fp.dt_bt), min(1.0, nbt * fp.dt_bt / 8.0)])


class FastPipeline:
    """``Engine.process`` over the compiled loops: same state, same numbers (module doc)."""

    def __init__(self, eng: Engine, k: dict[str, Any]) -> None:
        self.e = eng
        self.a, self.b, self.c, self.mm = (
            k[n] for n in ("_stage_a", "_stage_b", "_stage_c", "_matmul")
        )
        self._checked: dict[tuple[int, int], bool] = {}
        self._plans: dict[tuple[int, int, int, int], _Plan] = {}
        periods = (eng.pac_period, eng.bt_period, eng.fsr_period)
        self._int_periods = all(float(p).is_integer() for p in periods)
        # With integer-ns periods round(j * period) is j * int(period) (exact below 2**53 ns):
        # the plan's key in integer arithmetic.
        self._pac_ns, self._bt_ns, self._fsr_ns = (int(p) for p in periods)
        m = eng.m
        bt = eng.bt
        table = eng.fsr_table
        rows = eng.buf.shape[0]
        max_bt = int(rows * eng.dt_ns / eng.bt_period) + 2
        self.max_pac = int(rows * eng.dt_ns / eng.pac_period) + 2
        nobj = len(_idx(eng.obj_cols))
        # The workspace's regions (kernels.R_*, in that order) and their shapes.
        shapes: list[tuple[int, ...]] = [
            (kernels.N_SC,),
            (kernels.N_FIN, _NF),
            eng._nsf.shape,
            bt._state.shape,
            bt._drift_gain.shape,
            bt.elec_depth.shape,
            bt._elec_aug.shape,
            bt._elec_shear.shape,
            (max_bt, _NF, 6),  # aug
            (max_bt, _NF),  # lg
            (max_bt, _NF, 2),  # tl
            (max_bt, _NF, _NE),  # g
            (max_bt, 20 + nobj),  # truth
            ((self.max_pac + max_bt) * _NF,),  # ebuf
            (self.max_pac, 2 * _NF),  # interp
            (rows, _NF),  # fsr_f
            (max_bt * _NF * (_NE + 3) + self.max_pac * _NF,),  # q
            table._fp.shape,
        ]
        assert len(shapes) == kernels.N_REGIONS
        head = [int(bool(bt.noise)), int(eng._fsr_noise is not None), nobj, 0, 0, 0, 0, 0]
        cols = [_idx(c) for c in (eng.tip_cols, eng.net_cols, eng.fsr_cols, eng.distal_ids)]
        self.ix = np.concatenate(
            (np.array(head + [0] * (4 * len(shapes)), dtype=np.int64), *cols, _idx(eng.obj_cols))
        )
        sizes = [math.prod(sh) for sh in shapes]
        self.ws = np.zeros(sum(sizes))
        views: list[F64] = []
        o = 0
        for r, (sh, n) in enumerate(zip(shapes, sizes, strict=True)):
            self.ix[kernels._REG + 4 * r : kernels._REG + 4 * r + 1 + len(sh)] = (o, *sh)
            views.append(self.ws[o : o + n].reshape(sh))
            o += n
        (
            sc, self.fin, self.nsf, st, gain, depth, mx, shear, self.aug, self.lg, _tl, self.g,
            self.truth, self.ebuf, self.interp, self.fsr_f, _q, fp_table,
        ) = views  # fmt: skip
        self.aug[...] = 1.0  # its column 4, the augmented contact's 1, is never written
        self.lg[...] = 1.0
        # The engine's and the bank's state and constants, moved into the workspace (this
        # engine only ever runs this path): the arrays become its views, the floats its rows.
        self.nsf[...] = eng._nsf
        eng._nsf = self.nsf
        eng._normal, eng._slip, eng._felt = self.nsf
        st[...] = bt._state
        bt._state = st
        gain[...] = bt._drift_gain
        depth[...] = bt.elec_depth
        mx[...] = bt._elec_aug
        shear[...] = bt._elec_shear
        fp_table[...] = table._fp
        fin = self.fin
        fin[kernels.FIN_SKIN] = bt._skin_z
        fin[kernels.FIN_COOL] = bt._cool
        fin[kernels.FIN_LAST_TDC] = bt._last_tdc_l
        fin[kernels.FIN_P_SCALE] = bt._p_scale
        fin[kernels.FIN_PDC_SAT] = bt._pdc_sat
        fin[kernels.FIN_TAC_IDLE] = bt.tac_idle
        fin[kernels.FIN_U_OFF] = table._offset
        self._fsr_u = eng._fsr_u
        fin[kernels.FIN_FSR_U] = self._fsr_u
        dt = float(m.opt.timestep)
        skin_a = 1.0 - math.exp(-dt / SKIN_TAU_S)
        sc[kernels.SC_SKIN_A] = skin_a
        sc[kernels.SC_SKIN_R] = -(skin_a - 1.0)
        sc[kernels.SC_ZI0] = bt._hp_zi0
        sc[kernels.SC_U_MAX] = float(table.n - 1)
        sc[kernels.SC_HP_FIRST] = 1.0
        self.dt_bt = eng.bt_period / 1e9
        self.no_w = np.zeros((1, 1))
        self.no_fsr_noise = np.zeros((1, _NF))  # placeholders of the right dimensions
        self.no_walk = np.zeros((_NF, _NE + 2))
        self.no_snoise = np.zeros((1, _NF, 3))

    def _interp_checked(self, m: int, n: int) -> bool:
        """Whether the loop's (m x n) @ (n x 5) equals ordered_matmul's (checked once per shape)."""
        ok = self._checked.get((m, n))
        if ok is None:
            rng = np.random.default_rng(m * 1000 + n)
            ok = True
            for _ in range(3):
                a, b = rng.normal(size=(m, n)), rng.normal(size=(n, _NF))
                out = np.empty((m, _NF))
                self.mm(a, b, out)
                ok = ok and bool(np.array_equal(out, ordered_matmul(a, b)))
            self._checked[(m, n)] = ok
        return ok

    def _plan(self, k: int, step0: int, t_end: int) -> _Plan:
        """What this batch of ``k`` steps samples: counts, stamps (relative to the batch's
        start), rows, PAC weights and high-pass matrices. With integer-ns periods it depends
        only on where the next samples fall in the batch, so repeating batches (the control
        tick's) take it from a cache."""
        e = self.e
        base = step0 * e.dt_ns
        key = None
        if self._int_periods:
            key = (
                k,
                e.next_pac * self._pac_ns - base,
                e.next_bt * self._bt_ns - base,
                e.next_fsr * self._fsr_ns - base,
            )
            got = self._plans.get(key)
            if got is not None:
                return got
        p0, p1 = e._due(e.next_pac, e.pac_period, t_end)
        b0, b1 = e._due(e.next_bt, e.bt_period, t_end)
        f0, f1 = e._due(e.next_fsr, e.fsr_period, t_end)
        npac = max(0, p1 - p0 + 1)
        plan = _Plan(self, k, npac, max(0, b1 - b0 + 1), max(0, f1 - f0 + 1))
        sel: list[int] = []
        if plan.nbt:
            stamps = e._stamps(b0, b1, e.bt_period)
            sel = _idx(e._rows(stamps, step0, k)).tolist()
            plan.rel_b = [t - base for t in stamps]
        if plan.nfsr:
            stamps = e._stamps(f0, f1, e.fsr_period)
            plan.fsel = e._rows(stamps, step0, k)
            if isinstance(plan.fsel, slice):
                plan.fsr_rows = self.fsr_f[plan.fsel]
            plan.rel_f = [t - base for t in stamps]
        if npac:
            plan.w = e._pac_weights(p0, npac, step0, k)
            if npac >= 2 and k + 1 <= MAX_K and self._interp_checked(npac, k + 1):
                plan.npac_c = npac
        # Row k to row 0 (the next batch's interpolation starts there) in the first loop, unless
        # numpy's product still reads the rows after it.
        plan.carry_in_a = not (npac and not plan.npac_c)
        last = npac - (npac - 1) // HP_BLOCK * HP_BLOCK if npac else 1
        plan.h_full = e.bt._hp_matrix(HP_BLOCK)
        plan.h_last = e.bt._hp_matrix(last)
        felt_row = sel[-1] + 1 if sel else 0  # the last BioTac sample's felt force
        plan.pi = np.array(
            [k, npac, plan.npac_c, plan.nbt, plan.nfsr, plan.pdc_off, plan.nslow, plan.nq,
             int(plan.carry_in_a), felt_row, *sel],
            dtype=np.int64,
        )  # fmt: skip
        if key is not None:
            if len(self._plans) > 256:
                self._plans.clear()
            self._plans[key] = plan
        return plan

    def process(self) -> None:
        e = self.e
        k = e.nbuf
        if k == 0:
            return
        e.nbuf = 0
        bt = e.bt
        step0 = e.steps - k
        t_end = e.steps * e.dt_ns
        base = step0 * e.dt_ns
        pl = self._plan(k, step0, t_end)
        npac, nbt, nfsr = pl.npac, pl.nbt, pl.nfsr
        p0 = e.next_pac
        ws, ix, pi = self.ws, self.ix, pl.pi
        self.a(e.buf, ix, ws, e.xmat, e.xpos, pi, pl.w)
        if npac and not pl.npac_c:  # in numpy where the loop's is not checked (one row, long)
            pl.interp_f[...] = ordered_matmul(pl.w, pl.felt_w)  # into a strided view: a copy
            pl.interp_s[...] = ordered_matmul(pl.w, pl.slip_w)
            np.multiply(pl.interp_f, -1.0 / PDC_F0_N, out=pl.pdc_in)
        if pl.ebuf.shape[0]:
            np.exp(pl.ebuf, out=pl.ebuf)
        if nbt:
            np.log(pl.lg, out=pl.aug_log)
        # FSR: the hysteresis state and the noise, as _emit_fsr does them.
        fvals = fnoise = self.no_fsr_noise
        if nfsr:
            e.next_fsr += nfsr
            if pl.fsr_rows is not None:  # a copy: the hysteresis keeps it
                fvals = pl.fsr_rows.copy()
            else:
                fvals = self.fsr_f[pl.fsel]
                if fvals.base is not None:
                    fvals = fvals.copy()
            e._fsr_hysteresis(fvals, t_end)
            if e._fsr_u is not self._fsr_u:  # the hysteresis' new gains (every ~0.1 s)
                self._fsr_u = e._fsr_u
                self.fin[kernels.FIN_FSR_U] = self._fsr_u
            if e._fsr_noise is not None:
                fnoise = e._fsr_noise.take(nfsr)
        vib = noise_idle = self.no_fsr_noise
        if npac:
            e.next_pac += npac
            vib = bt._vib.take(npac)
            noise_idle = bt._pac_noise.take(npac)
        self.b(ws, ix, pi, pl.h_full, pl.h_last, vib, noise_idle)
        walk, enoise, snoise = self.no_walk, self.g, self.no_snoise
        if nbt:
            e.next_bt += nbt
            g = pl.g
            np.exp(g, out=g)
            np.negative(g, out=g)
            np.exp(g, out=g)
            if bt.noise:
                walk = bt._walk.take(1)[0]
            enoise = bt._elec_noise.take(nbt)
            snoise = bt._slow_noise.take(nbt)
        counts = np.empty(pl.nq, dtype=np.int32)  # the frames keep views of it
        fcounts = pl.fcounts
        self.c(ws, ix, pi, pl.pf, enoise, walk, snoise, counts, fvals, fnoise, fcounts)
        if nfsr:
            e.fsr_stamps += [base + t for t in pl.rel_f]
            e.fsr_rows += fcounts.tolist()
        if npac:
            emit.queue_pac(e, counts[pl.nslow :].reshape(_NF, npac), p0)
        if nbt:
            bstamps = [base + t for t in pl.rel_b]
            nel = pl.nel
            emit.biotac_frames(
                e,
                bstamps,
                counts[nel : pl.nslow].reshape(nbt, _NF, 3),
                counts[:nel].reshape(nbt, _NF, _NE),
            )
            e.truth_stamps += bstamps
            e.truth_rows += pl.truth.tolist()
        if not pl.carry_in_a:
            pl.carry_to[...] = pl.carry_from


def _idx(cols: slice | list[int] | npt.NDArray[np.intp]) -> I64:
    """Indices (a slice's, a list's or an index array's) as int64."""
    if isinstance(cols, slice):
        return np.arange(cols.start, cols.stop, dtype=np.int64)
    return np.asarray(cols, dtype=np.int64)

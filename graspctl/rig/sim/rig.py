"""The simulated reference rig: a Shadow-kinematics hand with BioTac SP and FSR pads on a lift.

:class:`SimRig` implements every interface of :mod:`graspctl.rig.base` over one MuJoCo model
(:mod:`graspctl.rig.sim.scene`). Time is the physics: ``clock.wait_until(t)`` steps MuJoCo until
``t``; sensors sample at their own rates as time passes and their frames wait in buffers until
read.

How the sensors stay cheap (DESIGN.md 3b: ~250 us per Python contact call): MuJoCo's own
``contact`` sensors (C, computed inside ``mj_step``) report each fingertip's two strongest
contacts (force in the contact frame, position, frame, relative velocity) and each FSR pad's net
force; ``framepos``/``framequat`` sensors report the object and the distal phalanges. The Python
step loop only copies the sensor row into a preallocated buffer; the buffered rows are turned into
counts in vectorised batches (numpy over samples x fingers) at the end of each ``wait_until``.

Sensor absent vs missing (DESIGN.md section 3, the hardware contract):

- ``absent=("mf",)``: that BioTac is *disconnected*. The rig reports what the Shadow driver
  publishes for it: frames with ``pdc = -9784`` (and zeros elsewhere). The rig does not raise:
  deciding that -9784 means "absent, never no contact" is the control core's job, as it is on
  the real hand.
- ``missing=("biotac",)`` or ``("fsr",)``: the whole sensor system is not there (no topic, no
  Arduino). Reading it raises :class:`~graspctl.errors.SensorAbsentError`.

Ground truth (:class:`~graspctl.frames.SimTruth`, at the BioTac rate) is read from the same rows
and is never mixed into what the controller sees.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from graspctl.errors import RigError, SafetyError, SensorAbsentError
from graspctl.frames import (
    FINGERS,
    N_ELECTRODES,
    SHADOW_ABSENT_PDC,
    ArmCommand,
    ArmMode,
    ArmState,
    BioTacFrame,
    FsrFrame,
    HandCommand,
    JointState,
    SimTruth,
    joint_name,
)
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.base import JointLimit
from graspctl.rig.sim.biotac import BioTacBank
from graspctl.rig.sim.fsr_model import _ADC_NOISE_LSB as _FSR_ADC_NOISE_LSB
from graspctl.rig.sim.fsr_model import ADC_MAX as FSR_ADC_MAX
from graspctl.rig.sim.fsr_model import FsrPadModel
from graspctl.rig.sim.scene import (
    ALL_JOINTS,
    Placement,
    build_mjcf,
    pregrasp_targets_rad,
    sample_placement,
)

_NF = len(FINGERS)
_NC = 2  # contacts per fingertip sensor (num="2")
_CW = 15  # force3 pos3 normal3 tangent3 linvel3
_BUF_ROWS = 256
SETTLE_S = 0.3
"""Physics run before t = 0 so the object rests on the table and the hand holds its pose."""
MAX_LIFT_SPEED_MPS = 0.5
SAFE_TORQUE_FRACTION = 0.3
FSR_TABLE_MAX_N = 200.0
"""FSR lookup table range; beyond it the pad reads as at this force (long saturated by then)."""
"""make_safe(): servos hold where they are with this fraction of their torque."""


class _Engine:
    """Model, data, step loop, sample schedules and the buffered sensor pipeline."""

    def __init__(
        self, rig: RigProfile, obj: ObjectProfile, seed: int, absent: frozenset[str]
    ) -> None:
        self.rig = rig
        self.obj = obj
        self.seed = seed
        self.absent = absent
        self.placement: Placement = sample_placement(obj, seed)
        self.xml = build_mjcf(rig, obj, self.placement)
        try:
            self.m = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as e:  # MuJoCo compile error -> a rig error, one line
            raise RigError(f"simulator model for {obj.name!r} does not compile: {e}") from None
        self.d = mujoco.MjData(self.m)
        m = self.m
        sim = rig.sim
        self.dt_ns = int(round(m.opt.timestep * 1e9))
        self.steps = 0
        # Independent, seeded streams per sensor so that adding one never shifts another.
        ss = np.random.SeedSequence([int(seed) & 0xFFFFFFFF, 0xB107AC])
        s_bt, s_fsr = ss.spawn(2)
        self.bt = BioTacBank(_NF, np.random.default_rng(s_bt), sim.pac_rate_hz, sim.noise)
        self.fsr_rng = np.random.default_rng(s_fsr)
        self._setup_fsr(seed, sim.noise)
        # Joint and actuator indices.
        self.jnt_qadr = {j: int(m.joint(j).qposadr[0]) for j in ALL_JOINTS}
        self.act = {j: int(m.actuator(j).id) for j in ALL_JOINTS}
        self.q_idx = np.array([self.jnt_qadr[j] for j in ALL_JOINTS])
        self.act_idx = np.array([self.act[j] for j in ALL_JOINTS])
        self.torque_range = m.actuator_forcerange[self.act_idx].copy()
        self.arm_z_q = int(m.joint("arm_z").qposadr[0])
        self.arm_z_v = int(m.joint("arm_z").dofadr[0])
        self.arm_z_act = int(m.actuator("arm_z").id)
        self.obj_body = int(m.body("object").id)
        self.distal_ids = np.array([m.body(f"{f}_distal").id for f in FINGERS])
        # Sensor columns (every sensor is computed in C inside mj_step).
        adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}

        def cols(name: str, start: int, width: int) -> npt.NDArray[np.intp]:
            base = np.array([adr[f"{f}_{name}"] + start for f in FINGERS])
            return (base[:, None] + np.arange(width)[None]).reshape(-1)

        self.tip_cols = cols("tipc", 1, _NC * _CW)  # skip 'found'
        self.net_cols = cols("tipn", 0, 3)
        self.fsr_cols = cols("fsrc", 0, 3)
        self.col_opos = adr["obj_pos"]
        self.col_oquat = adr["obj_quat"]
        self.col_hand = adr["obj_hand"]
        self.col_table = adr["obj_table"]
        # Buffers and schedules (sample j of a stream at round(j * period) ns).
        self.buf = np.zeros((_BUF_ROWS, m.nsensordata))
        self.nbuf = 0
        self.buf_step0 = 0  # step index of buf[0] (row i is the state after step buf_step0+i+1)
        self.fsr_period = 1e9 / sim.fsr_rate_hz
        self.bt_period = 1e9 / sim.biotac_rate_hz
        self.pac_period = 1e9 / sim.pac_rate_hz
        self.next_fsr = 1
        self.next_bt = 1
        self.next_pac = 1
        self.pac_pending_t = np.zeros(0, dtype=np.int64)
        self.pac_pending = np.zeros((0, _NF), dtype=np.int32)
        self.out_bt: list[BioTacFrame] = []
        self.out_fsr: list[FsrFrame] = []
        self.out_truth: list[SimTruth] = []
        self._zero_e = np.zeros(N_ELECTRODES, dtype=np.int32)
        self._absent_idx = [i for i, f in enumerate(FINGERS) if f in absent]
        # Hand state.
        self.targets: dict[str, float] = pregrasp_targets_rad(rig)
        self.limits = {
            j: JointLimit(*(float(x) for x in m.jnt_range[m.joint(j).id])) for j in ALL_JOINTS
        }
        self._setup_initial_state()

    # ------------------------------------------------------------------------- setup ---

    def _setup_fsr(self, seed: int, noise: bool) -> None:
        """FSR pads from the shared model (fsr_model.py), tabulated for speed.

        ``FsrPadModel.ideal_counts`` is evaluated once on a grid (uniform in sqrt(force), fine
        at small forces where the pad's curve is steep) and interpolated per sample; the ADC
        noise and quantisation are the model's (``_ADC_NOISE_LSB``, floor, 0..1023). The
        stream's hysteresis and creep (time constants of seconds) advance at ~10 Hz.
        """
        self.fsr_model = FsrPadModel.from_seed(FINGERS, seed)
        self.fsr_stream = self.fsr_model.stream()
        self._fsr_ratio = np.ones(_NF)
        self._fsr_acc = np.zeros(_NF)
        self._fsr_acc_n = 0
        self._fsr_acc_t = 0
        g = 8192
        self._fsr_du = math.sqrt(FSR_TABLE_MAX_N) / (g - 1)
        u = np.arange(g) * self._fsr_du
        self._fsr_table = self.fsr_model.ideal_counts(np.repeat((u * u)[:, None], _NF, axis=1))
        self._fsr_g = g
        self._fsr_noise = _FSR_ADC_NOISE_LSB if noise else 0.0
        self._pad_idx = np.arange(_NF)[None, :]

    def _setup_initial_state(self) -> None:
        m, d = self.m, self.d
        for j, v in self.targets.items():
            lim = self.limits[j]
            v = min(max(v, lim.lower_rad), lim.upper_rad)
            self.targets[j] = v
            d.qpos[self.jnt_qadr[j]] = v
        self._apply_targets()
        mujoco.mj_forward(m, d)
        for _ in range(int(round(SETTLE_S / m.opt.timestep))):
            mujoco.mj_step(m, d)
        d.time = 0.0
        self.z_rest = float(d.xipos[self.obj_body][2])
        self.prev_t = 0
        self.prev_normal = np.zeros(_NF)
        self.prev_slip = np.zeros(_NF)

    def _apply_targets(self) -> None:
        ctrl = self.d.ctrl
        for j, v in self.targets.items():
            ctrl[self.act[j]] = v

    # -------------------------------------------------------------------------- time ---

    def now_ns(self) -> int:
        return self.steps * self.dt_ns

    def advance_to(self, t_ns: int) -> None:
        n = -(-(int(t_ns) - self.now_ns()) // self.dt_ns)  # ceil
        if n <= 0:
            return
        m, d = self.m, self.d
        step = mujoco.mj_step
        sd = d.sensordata
        buf = self.buf
        while n > 0:
            k = min(n, _BUF_ROWS - self.nbuf)
            i0 = self.nbuf
            for i in range(i0, i0 + k):
                step(m, d)
                buf[i] = sd
            self.steps += k
            self.nbuf += k
            n -= k
            if self.nbuf == _BUF_ROWS:
                self.process()
        if not math.isfinite(d.qacc[0]) or not math.isfinite(d.qpos[self.arm_z_q]):
            raise RigError("simulator became unstable (non-finite state)")
        self.process()

    # --------------------------------------------------------------------- pipeline ---

    def process(self) -> None:
        """Turn the buffered physics rows into sensor frames, vectorised over the batch.

        Called once per ``wait_until`` (a control tick): it costs a fixed ~40 numpy calls
        whatever the batch holds, which is what keeps the rig near bare-physics speed.
        """
        k = self.nbuf
        if k == 0:
            return
        rows = self.buf[:k]
        step0 = self.steps - k
        t = (np.arange(step0 + 1, self.steps + 1, dtype=np.int64)) * self.dt_ns
        t_end = int(t[-1])
        c = rows[:, self.tip_cols].reshape(k, _NF, _NC, _CW)
        fn = c[..., 0]  # (k, 5, 2) normal force per contact (>= 0; 0 for unused slots)
        normal = fn[..., 0] + fn[..., 1]
        lv = c[..., 13:15]
        slip = (fn * np.sqrt((lv * lv).sum(-1))).sum(-1) / (normal + 1e-12)
        fsr_v = rows[:, self.fsr_cols].reshape(k, _NF, 3)
        fsr_f = np.sqrt((fsr_v * fsr_v).sum(-1))
        self._emit_fsr(t, t_end, fsr_f)
        self._emit_pac(t, t_end, normal, slip)
        self._emit_slow(rows, t, t_end, c, normal, slip, fsr_f)
        self.prev_t = t_end
        self.prev_normal = normal[-1]
        self.prev_slip = slip[-1]
        self.nbuf = 0

    def _due(self, next_j: int, period: float, t_end: int) -> tuple[int, int]:
        """Sample indices [next_j, last] due by ``t_end``."""
        return next_j, int(math.floor(t_end / period + 1e-9))

    def _emit_fsr(
        self, t: npt.NDArray[np.int64], t_end: int, force: npt.NDArray[np.float64]
    ) -> None:
        j0, j1 = self._due(self.next_fsr, self.fsr_period, t_end)
        if j1 < j0:
            return
        self.next_fsr = j1 + 1
        ts = np.round(np.arange(j0, j1 + 1) * self.fsr_period).astype(np.int64)
        f = force[np.minimum(np.searchsorted(t, ts), t.size - 1)] if ts.size != t.size else force
        # Hysteresis/creep state: advance every ~0.1 s on the mean force since the last update.
        self._fsr_acc += f.sum(0)
        self._fsr_acc_n += f.shape[0]
        if t_end - self._fsr_acc_t >= 100_000_000:
            mean_f = self._fsr_acc / self._fsr_acc_n
            eff = self.fsr_stream.effective_force_n(mean_f[None], (t_end - self._fsr_acc_t) / 1e9)
            self._fsr_ratio = np.where(mean_f > 1e-6, eff[0] / np.maximum(mean_f, 1e-9), 1.0)
            self._fsr_acc[:] = 0.0
            self._fsr_acc_n = 0
            self._fsr_acc_t = t_end
        u = np.sqrt(f * self._fsr_ratio) * (1.0 / self._fsr_du)
        i = np.minimum(u.astype(np.intp), self._fsr_g - 2)
        w = np.minimum(u - i, 1.0)
        tab = self._fsr_table
        ideal = tab[i, self._pad_idx] * (1.0 - w) + tab[i + 1, self._pad_idx] * w
        if self._fsr_noise:
            ideal += self.fsr_rng.normal(0.0, self._fsr_noise, ideal.shape)
        counts = np.minimum(np.maximum(np.floor(ideal), 0), FSR_ADC_MAX).astype(np.int32).tolist()
        out = self.out_fsr
        for stamp, row in zip(ts.tolist(), counts, strict=True):
            out.append(FsrFrame(stamp, dict(zip(FINGERS, row, strict=True))))

    def _emit_pac(
        self,
        t: npt.NDArray[np.int64],
        t_end: int,
        normal: npt.NDArray[np.float64],
        slip: npt.NDArray[np.float64],
    ) -> None:
        j0, j1 = self._due(self.next_pac, self.pac_period, t_end)
        if j1 < j0:
            return
        self.next_pac = j1 + 1
        ts = np.round(np.arange(j0, j1 + 1) * self.pac_period).astype(np.int64)
        # Linear interpolation of the physics (one row per step) to the PAC instants.
        t_ext = np.empty(t.size + 1)
        t_ext[0] = self.prev_t
        t_ext[1:] = t
        ext = np.empty((t.size + 1, 2, _NF))
        ext[0, 0] = self.prev_normal
        ext[0, 1] = self.prev_slip
        ext[1:, 0] = normal
        ext[1:, 1] = slip
        idx = np.minimum(np.maximum(np.searchsorted(t_ext, ts), 1), t.size)
        w = ((ts - t_ext[idx - 1]) / (t_ext[idx] - t_ext[idx - 1]))[:, None, None]
        v = ext[idx - 1] * (1.0 - w) + ext[idx] * w
        pac = self.bt.pac(v[:, 0], v[:, 1])
        if self.pac_pending_t.size:
            self.pac_pending_t = np.concatenate((self.pac_pending_t, ts))
            self.pac_pending = np.concatenate((self.pac_pending, pac))
        else:
            self.pac_pending_t, self.pac_pending = ts, pac

    def _emit_slow(
        self,
        rows: npt.NDArray[np.float64],
        t: npt.NDArray[np.int64],
        t_end: int,
        c: npt.NDArray[np.float64],
        normal: npt.NDArray[np.float64],
        slip: npt.NDArray[np.float64],
        fsr_f: npt.NDArray[np.float64],
    ) -> None:
        j0, j1 = self._due(self.next_bt, self.bt_period, t_end)
        if j1 < j0:
            return
        self.next_bt = j1 + 1
        ts = np.round(np.arange(j0, j1 + 1) * self.bt_period).astype(np.int64)
        idx = np.minimum(np.searchsorted(t, ts), t.size - 1)
        nk = idx.size
        r = rows[idx]
        ci = c[idx]
        fn = ci[..., 0]
        nrm = normal[idx]
        # Contact point (force-weighted) and net tangential force, in each distal frame. The
        # distal pose is the current one: the samples are at most one control tick old.
        d = self.d
        rot = d.xmat[self.distal_ids].reshape(_NF, 3, 3)  # local -> world, rows = world axes
        org = d.xpos[self.distal_ids]
        pos_w = (fn[..., None] * ci[..., 3:6]).sum(-2) / (nrm + 1e-12)[..., None]
        loc = np.einsum("nji,knj->kni", rot, pos_w - org)
        loc[nrm <= 1e-6] = 1.0  # no contact: far from every electrode
        fnet = r[:, self.net_cols].reshape(nk, _NF, 3)
        n0 = ci[..., 0, 6:9]  # normal of the strongest contact
        ft = fnet - (fnet * n0).sum(-1)[..., None] * n0
        tangential = np.sqrt((ft * ft).sum(-1))
        ft_loc = np.einsum("nji,knj->kni", rot, ft)
        pdc, tdc, tac, elec = self.bt.slow(nrm, ft_loc, loc, self.bt_period / 1e9)
        # Attach the PAC samples taken up to each frame's stamp.
        pac_t, pac_v = self.pac_pending_t, self.pac_pending
        cut = np.searchsorted(pac_t, ts, side="right").tolist()
        pac_cols = np.ascontiguousarray(pac_v.T)  # (5, m): one contiguous row per finger
        rate = self.rig.sim.pac_rate_hz
        absent = self._absent_idx
        start = 0
        out = self.out_bt
        pdc_l, tdc_l, tac_l = pdc.tolist(), tdc.tolist(), tac.tolist()
        stamps = ts.tolist()
        for i in range(nk):
            stamp = stamps[i]
            e = cut[i]
            p0 = int(pac_t[start]) if e > start else stamp
            seg = pac_cols[:, start:e]
            el = elec[i]
            pi, ti, ai = pdc_l[i], tdc_l[i], tac_l[i]
            for fi in range(_NF):
                out.append(
                    BioTacFrame(
                        FINGERS[fi], stamp, pi[fi], ti[fi], ai[fi], el[fi], seg[fi], p0, rate
                    )
                )
            for fi in absent:  # what a Shadow hand publishes for a disconnected BioTac
                out[-_NF + fi] = BioTacFrame(
                    FINGERS[fi],
                    stamp,
                    SHADOW_ABSENT_PDC,
                    0,
                    0,
                    self._zero_e,
                    np.zeros(e - start, dtype=np.int32),
                    p0,
                    rate,
                )
            start = e
        self.pac_pending_t = pac_t[start:]
        self.pac_pending = pac_v[start:]
        # Truth, from the same rows.
        nl, tl, sl, fl = nrm.tolist(), tangential.tolist(), slip[idx].tolist(), fsr_f[idx].tolist()
        for i in range(nk):
            ri = r[i]
            op = ri[self.col_opos : self.col_opos + 3].tolist()
            oq = ri[self.col_oquat : self.col_oquat + 4].tolist()
            touching = bool(ri[self.col_hand] > 0)
            self.out_truth.append(
                SimTruth(
                    stamp_ns=stamps[i],
                    normal_force_n=dict(zip(FINGERS, nl[i], strict=True)),
                    tangential_force_n=dict(zip(FINGERS, tl[i], strict=True)),
                    slip_speed_mps=dict(zip(FINGERS, sl[i], strict=True)),
                    fsr_force_n=dict(zip(FINGERS, fl[i], strict=True)),
                    object_pos_m=(op[0], op[1], op[2]),
                    object_quat=(oq[0], oq[1], oq[2], oq[3]),
                    object_height_m=op[2] - self.z_rest,
                    object_in_contact=touching,
                    object_held=touching and not ri[self.col_table] > 0,
                )
            )


# ------------------------------------------------------------------------------- parts ---


class SimClock:
    """Simulated time: ``wait_until`` steps the physics."""

    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    def now_ns(self) -> int:
        return self._rig._eng().now_ns()

    def wait_until(self, t_ns: int) -> None:
        self._rig._eng().advance_to(t_ns)


class SimHand:
    """Shadow hand joints under position servos (Shadow names, radians)."""

    def __init__(self, rig: SimRig) -> None:
        self._rig = rig
        self._limits: dict[str, JointLimit] = {}
        lim = rig.profile.hand.joint_limits
        for j in ALL_JOINTS:
            if j in lim:
                self._limits[j] = JointLimit(
                    math.radians(lim[j].lower_deg), math.radians(lim[j].upper_deg)
                )

    @property
    def joint_limits(self) -> Mapping[str, JointLimit]:
        return self._limits

    def read_joints(self) -> JointState:
        e = self._rig._eng()
        q = e.d.qpos[e.q_idx]
        eff = e.d.actuator_force[e.act_idx]
        return JointState(
            stamp_ns=e.now_ns(),
            position_rad=dict(zip(ALL_JOINTS, q.tolist(), strict=True)),
            effort_nm=dict(zip(ALL_JOINTS, eff.tolist(), strict=True)),
        )

    def command(self, cmd: HandCommand) -> None:
        """Position targets. J1/J2 of a finger go through J0 = J1 + J2 as on the Shadow hand.

        Each finger's J1 and J2 targets are summed (a joint not named keeps its current target)
        and split again, J2 first up to its limit, then J1 (paper eq. 1), which is what Shadow's
        J0 position controller does with the sum. A target outside ``joint_limits`` or an
        unknown joint raises :class:`SafetyError` and nothing of the command is applied.
        """
        e = self._rig._eng()
        new = dict(e.targets)
        for j, v in cmd.targets_rad.items():
            lim = self._limits.get(j)
            if lim is None:
                raise SafetyError(f"hand command names unknown joint {j!r}")
            if not math.isfinite(v) or not lim.lower_rad - 1e-9 <= v <= lim.upper_rad + 1e-9:
                raise SafetyError(
                    f"{j} target {math.degrees(v):.2f} deg outside "
                    f"[{math.degrees(lim.lower_rad):.1f}, {math.degrees(lim.upper_rad):.1f}] deg"
                )
            new[j] = v
        for f in FINGERS[:-1]:
            j1, j2 = joint_name(f, 1), joint_name(f, 2)
            if j1 in cmd.targets_rad or j2 in cmd.targets_rad:
                j0 = new[j1] + new[j2]
                hi2 = self._limits[j2].upper_rad
                hi1 = min(self._limits[j1].upper_rad, hi2)
                t2 = min(max(j0, 0.0), hi2)
                new[j2] = t2
                new[j1] = min(max(j0 - t2, 0.0), hi1)
        e.targets = new
        e._apply_targets()

    def make_safe(self) -> None:
        e = self._rig._eng_or_none()
        if e is None:
            return
        q = e.d.qpos[e.q_idx]
        e.targets = dict(zip(ALL_JOINTS, q.tolist(), strict=True))
        e._apply_targets()
        e.m.actuator_forcerange[e.act_idx] = e.torque_range * SAFE_TORQUE_FRACTION


class SimArm:
    """The lift: MOVE to a height (relative to trial start) at a speed, HOLD, STOP."""

    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    def read_arm(self) -> ArmState:
        e = self._rig._eng()
        return ArmState(
            stamp_ns=e.now_ns(),
            height_m=float(e.d.qpos[e.arm_z_q]),
            velocity_mps=float(e.d.qvel[e.arm_z_v]),
        )

    def command_arm(self, cmd: ArmCommand) -> None:
        e = self._rig._eng()
        m, d, a = e.m, e.d, e.arm_z_act
        lo, hi = (float(x) for x in m.jnt_range[m.joint("arm_z").id])
        if cmd.mode is ArmMode.STOP:
            self.stop()
            return
        ref = float(d.act[m.actuator_actadr[a]])
        if cmd.mode is ArmMode.HOLD:
            d.ctrl[a] = 0.0
            m.actuator_actrange[a] = (ref - 1e-9, ref + 1e-9)
            return
        h = cmd.target_height_m
        if not math.isfinite(h) or not lo <= h <= hi:
            raise SafetyError(f"arm target height {h:.3f} m outside [{lo:.2f}, {hi:.2f}] m")
        if not 0.0 < cmd.speed_mps <= MAX_LIFT_SPEED_MPS:
            raise SafetyError(f"arm speed {cmd.speed_mps} m/s outside (0, {MAX_LIFT_SPEED_MPS}]")
        # The reference integrates the velocity and saturates at the target (actrange).
        m.actuator_actrange[a] = (min(ref, h), max(ref, h))
        d.ctrl[a] = math.copysign(cmd.speed_mps, h - ref) if h != ref else 0.0

    def stop(self) -> None:
        e = self._rig._eng_or_none()
        if e is None:
            return
        m, d, a = e.m, e.d, e.arm_z_act
        z = float(d.qpos[e.arm_z_q])
        d.ctrl[a] = 0.0
        d.act[m.actuator_actadr[a]] = z
        m.actuator_actrange[a] = (z - 1e-9, z + 1e-9)


class SimTactile:
    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    @property
    def fingers(self) -> Sequence[str]:
        return FINGERS

    def read_biotac(self) -> list[BioTacFrame]:
        if "biotac" in self._rig.missing:
            raise SensorAbsentError("no BioTac data: the tactile sensors are not connected")
        e = self._rig._eng()
        out, e.out_bt = e.out_bt, []
        return out


class SimFsr:
    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    @property
    def pads(self) -> Sequence[str]:
        return FINGERS

    def read_fsr(self) -> list[FsrFrame]:
        if "fsr" in self._rig.missing:
            raise SensorAbsentError("no FSR data: the FSR pads' Arduino is not connected")
        e = self._rig._eng()
        out, e.out_fsr = e.out_fsr, []
        return out


class SimTruthSource:
    def __init__(self, rig: SimRig) -> None:
        self._rig = rig

    def read_truth(self) -> list[SimTruth]:
        e = self._rig._eng()
        out, e.out_truth = e.out_truth, []
        return out


class SimRig:
    """The simulated reference rig (see the module docstring).

    ``SimRig(rig_profile, object_profile, seed, absent=("mf",), missing=("fsr",))``. The
    constructor does no work; :meth:`connect` (or ``with``) builds the scene: the object placed,
    turned and weighted from ``seed`` within its profile's ranges, the hand in the pre-grasp pose
    in front of it. The same seed gives the same trial, frame for frame.
    """

    name = "sim"

    def __init__(
        self,
        rig: RigProfile,
        obj: ObjectProfile,
        seed: int = 0,
        absent: Iterable[str] = (),
        missing: Iterable[str] = (),
    ) -> None:
        self.profile = rig
        self.object = obj
        self.seed = int(seed)
        self.absent = frozenset(absent)
        self.missing = frozenset(missing)
        for f in self.absent:
            if f not in FINGERS:
                raise RigError(f"absent: unknown finger {f!r}; use: {', '.join(FINGERS)}")
        for s in self.missing:
            if s not in ("biotac", "fsr"):
                raise RigError(f"missing: unknown sensor {s!r}; use: biotac, fsr")
        self._engine: _Engine | None = None
        self.clock = SimClock(self)
        self.hand = SimHand(self)
        self.arm = SimArm(self)
        self.tactile = SimTactile(self)
        self.fsr = SimFsr(self)
        self.truth: SimTruthSource | None = SimTruthSource(self)
        self.reference = None

    # lifecycle
    def connect(self) -> None:
        if self._engine is None:
            self._engine = _Engine(self.profile, self.object, self.seed, self.absent)

    def close(self) -> None:
        self._engine = None

    def __enter__(self) -> SimRig:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _eng(self) -> _Engine:
        if self._engine is None:
            raise RigError("simulated rig is not connected (use connect() or 'with')")
        return self._engine

    def _eng_or_none(self) -> _Engine | None:
        return self._engine

    # simulator extras
    @property
    def physics(self) -> tuple[Any, Any]:
        """``(mujoco.MjModel, mujoco.MjData)`` of the running scene (for rendering, tests)."""
        e = self._eng()
        return e.m, e.d

    @property
    def placement(self) -> Placement:
        """This trial's randomised placement (simulator truth; never for the controller)."""
        return self._eng().placement

    def metadata(self) -> dict[str, Any]:
        """What a log should record about the simulated scene (truth-side metadata)."""
        p = self._eng().placement
        return {
            "seed": self.seed,
            "object": self.object.name,
            "object_offset_m": list(p.offset_xy_m),
            "object_yaw_deg": math.degrees(p.yaw_rad),
            "object_mass_kg": p.mass_kg,
            "object_friction": p.friction,
            "absent": sorted(self.absent),
        }

    def render(
        self, path: str | Path, camera: str = "side", width: int = 640, height: int = 480
    ) -> Path:
        """Write a PNG of the scene now (offscreen; see :mod:`graspctl.rig.sim.render`)."""
        from graspctl.rig.sim.render import render_png

        m, d = self.physics
        return render_png(m, d, Path(path), camera=camera, width=width, height=height)

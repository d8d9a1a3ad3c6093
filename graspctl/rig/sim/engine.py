"""The simulated rig's engine: one MuJoCo model and data, the step loop, the sensors' sample
schedules and the buffered sensor pipeline, behind :class:`~graspctl.rig.sim.rig.SimRig`'s
interfaces (:mod:`graspctl.rig.sim.rig`: the hand, the arm and the rig; :mod:`.readers`: the
clock and the sensor readers). Time is the physics: ``advance_to(t)`` steps MuJoCo until ``t``;
sensors sample at their own rates as time passes and their frames wait in buffers until read.

How the sensors stay cheap (docs/sensors.md: ~250 us per Python contact call): MuJoCo's own
``contact`` sensors (C, computed inside ``mj_step``) report each fingertip's two strongest
contacts (force in the contact frame, position, frame, relative velocity) and each FSR pad's net
force; ``framepos``/``framequat`` sensors report the object and the distal phalanges. The Python
step loop only copies the sensor row into a preallocated buffer; the buffered rows are turned into
counts in vectorised batches (numpy over samples x fingers) at the end of each ``wait_until``;
with numba installed, the same numbers come from compiled loops (:mod:`.kernels`,
:mod:`.fast_pipeline`).

Sensor absent vs missing (docs/sensors.md; the hardware contract in graspctl/rig/base.py):

- ``absent=("mf",)``: that BioTac is *disconnected*. The rig reports what the Shadow driver
  publishes for it: frames with ``pdc = -9784`` (and zeros elsewhere). The rig does not raise:
  deciding that -9784 means "absent, never no contact" is the control core's job, as it is on
  the real hand.
- ``missing=("biotac",)`` or ``("fsr",)``: the whole sensor system is not there (no topic, no
  Arduino). Reading it raises :class:`~graspctl.errors.SensorAbsentError`.

Ground truth (:class:`~graspctl.frames.SimTruth`, at the BioTac rate) is read from the same rows
and is never mixed into what the controller sees.

Size: one class, because its per-step sensor pipeline shares its buffers and row indices with
the hand's and the arm's commands and reads (:mod:`graspctl.rig.sim.rig`), which work on its
state directly.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence

import mujoco
import numpy as np
import numpy.typing as npt

from graspctl.control.params import Approach
from graspctl.errors import RigError
from graspctl.frames import (
    FINGERS,
    N_ELECTRODES,
    BioTacFrame,
)
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.recording.api import BioTacRows
from graspctl.rig.base import JointLimit
from graspctl.rig.sim import emit, fast_pipeline
from graspctl.rig.sim.approach import top_placement
from graspctl.rig.sim.biotac import ELEC_F0_N, BioTacBank, quantise
from graspctl.rig.sim.fsr_model import ADC_NOISE_LSB as FSR_ADC_NOISE_LSB
from graspctl.rig.sim.fsr_model import FsrCountsTable, FsrPadModel, quantise_counts
from graspctl.rig.sim.placement import clear_placement, sample_placement, trial_seed_sequence
from graspctl.rig.sim.products import ordered_matmul
from graspctl.rig.sim.scene import ALL_JOINTS, Placement, build_mjcf, pregrasp_targets_rad

_NF = len(FINGERS)
_NC = 2  # contacts per fingertip sensor (num="2")
_SLOT = 16  # per contact: found1 force3 pos3 normal3 tangent3 linvel3
_F, _POS, _NRM, _LV = 1, 4, 7, 13  # field offsets within a slot
_BT_CH = 3 + N_ELECTRODES  # PDC, TDC, TAC, electrodes
_BUF_ROWS = 256
_sum = np.add.reduce
"""``ndarray.sum`` without its Python wrapper: the same reduction, the same bits, ~1 us less
a call (this pipeline makes a few dozen numpy calls per 10 ms tick; their overhead is its cost)."""
SETTLE_S = 0.3
"""Physics run before t = 0 so the object rests on the table and the hand holds its pose."""
ARM_RAMP_NS = 10_000_000
"""The simulated lift sets its velocity once per this slice while it speeds up or slows down."""
FSR_TABLE_MAX_N = 200.0
"""FSR lookup table range; beyond it the pad reads as at this force (long saturated by then)."""
FSR_UPDATE_NS = 100_000_000
"""The FSR hysteresis and creep (time constants of seconds) advance once per this long."""
PULL_ARM_HEIGHT_M = 0.05
"""The pull test (``sim.hold_pull_n_per_s``) arms once the lift has come to rest at least this
high: the hold, not the lift's start or a re-grasp's return to the table."""
PULL_STEP_NS = 10_000_000
"""The pull test's force is updated once per this long (one control tick at 100 Hz)."""


_ALL_TARGETS = operator.itemgetter(*ALL_JOINTS)
"""A targets dict's values in ALL_JOINTS order, as one tuple (one C call, no comprehension)."""


def _span(idx: npt.NDArray[np.int_]) -> slice | npt.NDArray[np.int_]:
    """``idx`` as a slice where it is consecutive, else itself."""
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


class Engine:
    """Model, data, step loop, sample schedules and the buffered sensor pipeline."""

    def __init__(
        self,
        rig: RigProfile,
        obj: ObjectProfile,
        seed: int,
        absent: frozenset[str],
        approach: Approach = "side",
    ) -> None:
        placement = sample_placement(obj, seed)
        if approach == "top":
            placement = top_placement(obj, placement)
            # The scene's start pose is the approach's pre-grasp (the session hands the
            # controller the same profile; applying it twice changes nothing).
            rig = rig.for_approach(approach)
        self.rig = rig
        self.obj = obj
        self.seed = seed
        self.absent = absent
        self.placement: Placement = clear_placement(rig, obj, placement)
        self.xml = build_mjcf(rig, obj, self.placement)
        try:
            self.m = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as e:  # MuJoCo compile error -> a rig error, one line
            raise RigError(f"simulator model for {obj.name!r} does not compile: {e}") from None
        self.d = mujoco.MjData(self.m)
        m = self.m
        d = self.d
        # MjData's and MjModel's attributes build a new numpy view at every access (~1 us here);
        # the per-tick paths read these through views taken once (the buffers never move).
        self.qpos, self.qvel, self.qacc, self.ctrl = d.qpos, d.qvel, d.qacc, d.ctrl
        self.act_state, self.sensordata, self.act_force = d.act, d.sensordata, d.actuator_force
        self.xmat, self.xpos, self.actrange = d.xmat, d.xpos, m.actuator_actrange
        # The arm's move in progress (target height, speed, acceleration), ramped in
        # advance_to: a UR's movel accelerates to its speed and decelerates into its target.
        self.arm_move: tuple[float, float, float] | None = None
        self.arm_stopping = False  # arm_move is a HOLD's deceleration to rest
        sim = rig.sim
        # The pull test: its rate, delay, and the stamp it starts from once armed.
        self.pull_rate_n_per_s = sim.hold_pull_n_per_s
        self.pull_delay_ns = int(round(sim.hold_pull_delay_s * 1e9))
        self.pull_from_ns: int | None = None
        self.dt_ns = int(round(m.opt.timestep * 1e9))
        self.steps = 0
        # Independent, seeded streams per sensor so that adding one never shifts another.
        # Sensor noise per (object, seed) too, independent of the placement's stream.
        ss = trial_seed_sequence(obj.name, seed, 0xB107AC)
        s_bt, s_fsr = ss.spawn(2)
        self.bt = BioTacBank(_NF, np.random.default_rng(s_bt), sim.pac_rate_hz, sim.noise)
        self.fsr_rng = np.random.default_rng(s_fsr)
        self._setup_fsr(sim.pad_seed, sim.noise)
        # Joint and actuator indices.
        self.jnt_qadr = {j: int(m.joint(j).qposadr[0]) for j in ALL_JOINTS}
        self.act = {j: int(m.actuator(j).id) for j in ALL_JOINTS}
        self.q_idx = np.array([self.jnt_qadr[j] for j in ALL_JOINTS])
        self.act_idx = np.array([self.act[j] for j in ALL_JOINTS])
        self.torque_range = m.actuator_forcerange[self.act_idx].copy()
        # The same as views where the joints are consecutive (they are in the scene): a slice
        # reads without the gather of an index array.
        self.q_span = _span(self.q_idx)
        self.act_span = _span(self.act_idx)
        # ... and those views themselves, taken once (read_joints, every tick), where they are
        # views (an index array's gather is a copy: taken at each read then).
        self.q_view = self.qpos[self.q_span] if isinstance(self.q_span, slice) else None
        self.effort_view = (
            self.act_force[self.act_span] if isinstance(self.act_span, slice) else None
        )
        self.arm_z_q = int(m.joint("arm_z").qposadr[0])
        self.arm_z_v = int(m.joint("arm_z").dofadr[0])
        self.arm_z_act = int(m.actuator("arm_z").id)
        self.arm_z_actadr = int(m.actuator_actadr[self.arm_z_act])
        self.arm_z_range = tuple(float(x) for x in m.jnt_range[m.joint("arm_z").id])
        self.obj_body = int(m.body("object").id)
        self.distal_ids = np.array([m.body(f"{f}_distal").id for f in FINGERS])
        # Sensor columns (every sensor is computed in C inside mj_step).
        adr = {m.sensor(i).name: int(m.sensor_adr[i]) for i in range(m.nsensor)}

        def cols(spans: Sequence[tuple[str, int]]) -> slice | npt.NDArray[np.intp]:
            idx = np.concatenate([adr[n] + np.arange(w) for n, w in spans])
            if np.all(np.diff(idx) == 1):  # contiguous: a view, no gather
                return slice(int(idx[0]), int(idx[-1]) + 1)
            return idx

        self.tip_cols = cols([(f"{f}_tipc", _NC * _SLOT) for f in FINGERS])
        self.net_cols = cols([(f"{f}_tipn", 3) for f in FINGERS])
        self.fsr_cols = cols([(f"{f}_fsrc", 3) for f in FINGERS])
        self.obj_cols = cols([("obj_pos", 3), ("obj_quat", 4), ("obj_hand", 1), ("obj_table", 1)])
        # Buffers and schedules (sample j of a stream at round(j * period) ns).
        self.buf = np.zeros((_BUF_ROWS, m.nsensordata))
        self.nbuf = 0
        # Per-step normal force and slip speed; row 0 carries the last step of the previous
        # batch (the PAC interpolates across the batch boundary).
        # One array for the three, so that carrying row k to row 0 is one copy.
        self._nsf = np.zeros((3, _BUF_ROWS + 1, _NF))
        self._normal = self._nsf[0]
        self._slip = self._nsf[1]
        self._felt = self._nsf[2]  # normal force through the skin's lag
        self._aug = np.ones((_BUF_ROWS, _NF, 6))  # electrode inputs, see BioTacBank.slow_into
        self.fsr_period = 1e9 / sim.fsr_rate_hz
        self.bt_period = 1e9 / sim.biotac_rate_hz
        self.pac_period = 1e9 / sim.pac_rate_hz
        self.pac_rate_hz = sim.pac_rate_hz
        self._pac_int = float(self.pac_period).is_integer()
        self._pac_w: dict[tuple[int, int, int], npt.NDArray[np.float64]] = {}
        self.next_fsr = self.next_bt = self.next_pac = 1
        self.pac_pending: npt.NDArray[np.int32] | None = None  # (5, n) PAC not yet in a frame
        self.pac_pending_j = 0  # sample index of its first column
        self.out_bt: list[BioTacFrame] = []
        self.bt_rows: list[BioTacRows] = []  # the same readings as rows (readers.SimTactile)
        self.fsr_stamps: list[int] = []  # FSR readings not yet read (readers.SimFsr)
        self.fsr_rows: list[list[int]] = []
        self.truth_stamps: list[int] = []  # truth rows not yet read (readers.SimTruthSource)
        self.truth_rows: list[list[float]] = []
        self._zero_e = np.zeros(N_ELECTRODES, dtype=np.int32)
        self._absent_idx = [i for i, f in enumerate(FINGERS) if f in absent]
        # Hand state.
        self.targets: dict[str, float] = pregrasp_targets_rad(rig)
        self.limits = {
            j: JointLimit(*(float(x) for x in m.jnt_range[m.joint(j).id])) for j in ALL_JOINTS
        }
        self._setup_initial_state()
        # The same pipeline compiled (optional numba; identical numbers, see kernels.py).
        self._fast = fast_pipeline.pipeline(self)

    # ------------------------------------------------------------------------- setup ---

    def _setup_fsr(self, seed: int, noise: bool) -> None:
        """FSR pads from the shared model (fsr_model.py) through its tabulated fast path.

        :class:`~graspctl.rig.sim.fsr_model.FsrCountsTable` interpolates the model's ideal
        counts; the ADC noise and quantisation are the model's (``ADC_NOISE_LSB``, floor,
        0..1023). The stream's hysteresis and creep (time constants of seconds) advance at ~10 Hz.
        """
        self.fsr_model = FsrPadModel.from_seed(FINGERS, seed)
        self.fsr_stream = self.fsr_model.stream()
        self.fsr_table = FsrCountsTable(self.fsr_model, FSR_TABLE_MAX_N)
        self._fsr_u = self.fsr_table.u_scale(1.0)
        self._fsr_acc: list[npt.NDArray[np.float64]] = []  # forces since the last update
        self._fsr_acc_t = 0
        self._fsr_noise = _BlockNormal(self.fsr_rng, FSR_ADC_NOISE_LSB, _NF) if noise else None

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

    def _apply_targets(self) -> None:
        # every joint of ALL_JOINTS (SimHand.command keeps the keys), in actuator order
        self.ctrl[self.act_span] = _ALL_TARGETS(self.targets)

    # -------------------------------------------------------------------------- time ---

    def now_ns(self) -> int:
        return self.steps * self.dt_ns

    def advance_to(self, t_ns: int) -> None:
        if self.pull_rate_n_per_s > 0.0:
            # The pull's force is set once per slice of PULL_STEP_NS, whatever the call spans.
            self._pull()
            while self.steps * self.dt_ns + PULL_STEP_NS < t_ns:
                self._advance_arm_to(self.steps * self.dt_ns + PULL_STEP_NS)
                self._pull()
        self._advance_arm_to(t_ns)

    def _advance_arm_to(self, t_ns: int) -> None:
        if self.arm_move is not None:
            # The lift's speed is set per slice of ARM_RAMP_NS (5 physics steps at 2 ms).
            while self.arm_move is not None and self.steps * self.dt_ns + ARM_RAMP_NS < t_ns:
                self._ramp_arm()
                self._advance(self.steps * self.dt_ns + ARM_RAMP_NS)
            if self.arm_move is not None:
                self._ramp_arm()
        self._advance(t_ns)

    def _pull(self) -> None:
        """The pull test's force on the object for the coming tick (a step every tick: at a
        few N/s that is a few hundredths of a newton, far below the grip's own ripple)."""
        now = self.steps * self.dt_ns
        if self.pull_from_ns is None:
            lifted = self.qpos.item(self.arm_z_q) >= PULL_ARM_HEIGHT_M
            if lifted and self.arm_move is None:
                self.pull_from_ns = now + self.pull_delay_ns
            return
        if now > self.pull_from_ns:
            force = self.pull_rate_n_per_s * (now - self.pull_from_ns) / 1e9
            self.d.xfrc_applied[self.obj_body, 2] = -force

    def pull_force_n(self) -> float:
        """The pull test's force on the object now (0 before it starts or without one)."""
        return -float(self.d.xfrc_applied[self.obj_body, 2])

    def _ramp_arm(self) -> None:
        """The lift's velocity for the next slice: speed up at the acceleration, slow down so it
        stops at the target (v = sqrt(2 a d)), the integrated reference saturating there."""
        assert self.arm_move is not None
        target, speed, accel = self.arm_move
        a = self.arm_z_act
        ref = float(self.act_state[self.arm_z_actadr])
        left = abs(target - ref)
        if left <= 1e-9:
            self.ctrl[a] = 0.0
            self.arm_move = None
            return  # (arm_stopping stays: resting there is the HOLD it was asked for)
        dt = ARM_RAMP_NS / 1e9
        v = min(speed, abs(float(self.ctrl[a])) + accel * dt, math.sqrt(2.0 * accel * left))
        self.ctrl[a] = math.copysign(v, target - ref)

    def _advance(self, t_ns: int) -> None:
        n = -(-(int(t_ns) - self.steps * self.dt_ns) // self.dt_ns)  # ceil; now_ns()
        if n <= 0:
            return
        m, d = self.m, self.d
        step = mujoco.mj_step
        sd = self.sensordata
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
        # .item: the floats, without numpy scalars (the first reads after the physics: cold)
        if not math.isfinite(self.qacc.item(0)) or not math.isfinite(self.qpos.item(self.arm_z_q)):
            raise RigError("simulator became unstable (non-finite state)")
        self.process()

    # --------------------------------------------------------------------- pipeline ---

    def _due(self, next_j: int, period: float, t_end: int) -> tuple[int, int]:
        """Sample indices [next_j, last] due by ``t_end``."""
        return next_j, int(math.floor(t_end / period + 1e-9))

    @staticmethod
    def _stamps(j0: int, j1: int, period: float) -> list[int]:
        """Stamps ``round(j * period)`` of samples j0..j1."""
        if period.is_integer():
            p = int(period)
            return list(range(j0 * p, j1 * p + 1, p))
        return [round(j * period) for j in range(j0, j1 + 1)]

    def _rows(self, stamps: list[int], step0: int, k: int) -> slice | list[int]:
        """Buffer rows holding the first physics state at or after each stamp."""
        dt = self.dt_ns
        lo, hi = step0 + 1, step0 + k
        first = min(max(-(-stamps[0] // dt), lo), hi) - lo
        last = min(max(-(-stamps[-1] // dt), lo), hi) - lo
        if last - first == len(stamps) - 1:  # consecutive (stamps at least one step apart)
            return slice(first, last + 1)
        return [min(max(-(-ts // dt), lo), hi) - lo for ts in stamps]

    def process(self) -> None:
        """Turn the buffered physics rows into sensor frames, vectorised over the batch.

        Called once per ``wait_until`` (a control tick) and whenever the row buffer fills. It
        costs a fixed number of numpy calls (all fingers and samples of a stream in each) and
        one quantisation for every BioTac channel, whatever the batch holds.
        """
        if self._fast is not None:
            self._fast.process()
            return
        k = self.nbuf
        if k == 0:
            return
        self.nbuf = 0
        step0 = self.steps - k
        t_end = self.steps * self.dt_ns
        rows = self.buf[:k]
        c = rows[:, self.tip_cols].reshape(k, _NF, _NC, _SLOT)
        fn = c[..., _F]  # (k, 5, 2) normal force per contact (>= 0; 0 for unused slots)
        normal = self._normal[1 : k + 1]
        slip = self._slip[1 : k + 1]
        np.add(fn[..., 0], fn[..., 1], out=normal)
        sp = np.hypot(c[..., _LV + 1], c[..., _LV + 2])  # tangential slip speed per contact
        sp *= fn
        np.add(sp[..., 0], sp[..., 1], out=slip)
        slip /= normal + 1e-12  # force-weighted
        felt = self._felt[1 : k + 1]
        self.bt.skin_force_into(normal, self.m.opt.timestep, felt)
        fv = rows[:, self.fsr_cols].reshape(k, _NF, 3)
        fsr_f = np.hypot(np.hypot(fv[..., 0], fv[..., 1]), fv[..., 2])
        self._emit_fsr(step0, k, t_end, fsr_f)
        # PAC and the slow channels land in one float buffer, quantised in one go.
        p0, p1 = self._due(self.next_pac, self.pac_period, t_end)
        b0, b1 = self._due(self.next_bt, self.bt_period, t_end)
        npac = max(0, p1 - p0 + 1)
        nbt = max(0, b1 - b0 + 1)
        nel = nbt * _NF * N_ELECTRODES
        nslow = nbt * _NF * _BT_CH
        q = np.empty(nslow + npac * _NF)  # [electrodes | PDC, TDC, TAC | PAC (finger-major)]
        if npac:
            self.next_pac = p1 + 1
            w = self._pac_weights(p0, npac, step0, k)
            out = q[nslow:].reshape(_NF, npac).T
            pac_felt = ordered_matmul(w, self._felt[: k + 1])
            self.bt.pac_into(pac_felt, ordered_matmul(w, self._slip[: k + 1]), out)
        if nbt:
            self.next_bt = b1 + 1
            stamps = self._stamps(b0, b1, self.bt_period)
            sel = self._rows(stamps, step0, k)
            tangential = self._slow(
                rows,
                c,
                normal,
                felt,
                sel,
                q[nel:nslow].reshape(nbt, _NF, 3),
                q[:nel].reshape(nbt, _NF, N_ELECTRODES),
            )
        counts = quantise(q)
        if npac:
            emit.queue_pac(self, counts[nslow:].reshape(_NF, npac), p0)
        if nbt:
            emit.biotac_frames(
                self,
                stamps,
                counts[nel:nslow].reshape(nbt, _NF, 3),
                counts[:nel].reshape(nbt, _NF, N_ELECTRODES),
            )
            self._emit_truth(stamps, rows, sel, normal, tangential, slip, fsr_f)
        nsf = self._nsf
        nsf[:, 0] = nsf[:, k]

    def _pac_weights(self, j0: int, m: int, step0: int, k: int) -> npt.NDArray[np.float64]:
        """(m, k+1) linear interpolation of the per-step rows (row 0: the previous batch's last)
        to PAC samples j0..j0+m-1; cached when the pattern repeats (integer-ns periods)."""
        dt = self.dt_ns
        key = (0, 0, 0)
        if self._pac_int:
            key = (round(j0 * self.pac_period) - step0 * dt, m, k)
            got = self._pac_w.get(key)
            if got is not None:
                return got
        ts = np.round(np.arange(j0, j0 + m) * self.pac_period).astype(np.int64) - step0 * dt
        hi = np.minimum(np.maximum(-(-ts // dt), 1), k)  # first row at or after the sample
        frac = (ts - (hi - 1) * dt) / dt
        w = np.zeros((m, k + 1))
        r = np.arange(m)
        w[r, hi - 1] = 1.0 - frac
        w[r, hi] = frac
        if self._pac_int:
            if len(self._pac_w) > 64:
                self._pac_w.clear()
            self._pac_w[key] = w
        return w

    def _emit_fsr(self, step0: int, k: int, t_end: int, force: npt.NDArray[np.float64]) -> None:
        j0, j1 = self._due(self.next_fsr, self.fsr_period, t_end)
        if j1 < j0:
            return
        self.next_fsr = j1 + 1
        stamps = self._stamps(j0, j1, self.fsr_period)
        f = force[self._rows(stamps, step0, k)]
        self._fsr_hysteresis(f, t_end)
        ideal = self.fsr_table.ideal_counts(f, self._fsr_u)
        if self._fsr_noise is not None:
            ideal += self._fsr_noise.take(ideal.shape[0])
        self.fsr_stamps += stamps
        self.fsr_rows += quantise_counts(ideal).tolist()

    def _fsr_hysteresis(self, f: npt.NDArray[np.float64], t_end: int) -> None:
        """Hysteresis/creep state: advance every ~0.1 s on the mean force since the last update
        (``f``: this batch's FSR samples, kept until then)."""
        self._fsr_acc.append(f)
        if t_end - self._fsr_acc_t >= FSR_UPDATE_NS:
            acc = np.concatenate(self._fsr_acc)
            mean_f = (_sum(acc, 0) / acc.shape[0]).tolist()
            eff = self.fsr_stream.effective_force_one(mean_f, (t_end - self._fsr_acc_t) / 1e9)
            # np.where(mean > 1e-6, eff / np.maximum(mean, 1e-9), 1.0), in floats
            ratio = [e / m if m > 1e-6 else 1.0 for e, m in zip(eff, mean_f, strict=True)]
            self._fsr_u = self.fsr_table.u_scale(np.array(ratio))
            self._fsr_acc = []
            self._fsr_acc_t = t_end

    def _slow(
        self,
        rows: npt.NDArray[np.float64],
        c: npt.NDArray[np.float64],
        normal: npt.NDArray[np.float64],
        felt: npt.NDArray[np.float64],
        sel: slice | list[int],
        out_scalar: npt.NDArray[np.float64],
        out_elec: npt.NDArray[np.float64],
    ) -> npt.NDArray[np.float64]:
        """PDC, TDC, TAC, electrodes (float counts) into the outs; returns the tangential force."""
        ci = c[sel]
        nk = ci.shape[0]
        fn = ci[..., _F]
        nrm = normal[sel]
        # Contact point (force-weighted) and net tangential force, in each distal frame. The
        # distal pose is the current one: the samples are at most one control tick old.
        d = self.d
        rot = d.xmat[self.distal_ids].reshape(_NF, 3, 3)  # local -> world, rows = world axes
        x = np.empty((nk, _NF, 2, 3))  # [contact point - origin, tangential force], world
        pos_w = _sum(fn[..., None] * ci[..., _POS : _POS + 3], -2)
        pos_w /= (nrm + 1e-12)[..., None]
        np.subtract(pos_w, d.xpos[self.distal_ids], out=x[:, :, 0])
        fnet = rows[sel][:, self.net_cols].reshape(nk, _NF, 3)
        n0 = ci[..., 0, _NRM : _NRM + 3]  # normal of the strongest contact
        ft = x[:, :, 1]
        np.subtract(fnet, _sum(fnet * n0, -1)[..., None] * n0, out=ft)
        tangential: npt.NDArray[np.float64] = np.sqrt(_sum(ft * ft, -1))
        loc = ordered_matmul(x, rot)  # (nk, 5, 2, 3) in the distal frames
        aug = self._aug[:nk]
        cp = loc[:, :, 0]
        aug[..., :3] = cp
        _sum(cp * cp, -1, out=aug[..., 3])
        # The sensor feels the force through its skin (felt: lagged); the contact point is where
        # the force is now.
        fl = felt[sel]
        lg = fl * (1.0 / ELEC_F0_N)
        lg[(nrm <= 1e-6) | (fl <= 1e-6)] = 1e-300  # no contact: no electrode feels it
        np.log(lg, out=aug[..., 5])
        self.bt.slow_into(fl, loc[:, :, 1, :2], aug, self.bt_period / 1e9, out_scalar, out_elec)
        return tangential

    def _emit_truth(
        self,
        stamps: list[int],
        rows: npt.NDArray[np.float64],
        sel: slice | list[int],
        normal: npt.NDArray[np.float64],
        tangential: npt.NDArray[np.float64],
        slip: npt.NDArray[np.float64],
        fsr_f: npt.NDArray[np.float64],
    ) -> None:
        """Truth, from the same rows as the BioTac frames."""
        per = np.concatenate(
            (normal[sel], tangential, slip[sel], fsr_f[sel], rows[sel][:, self.obj_cols]), 1
        )
        self.truth_stamps += stamps
        self.truth_rows += per.tolist()


class _BlockNormal:
    """Gaussian noise drawn from a generator in blocks and handed out row by row.

    The same values, in the same order, as one ``rng.normal(0, scale, (rows, width))`` per use
    would give, at one generator call per few thousand rows.
    """

    def __init__(self, rng: np.random.Generator, scale: float, width: int, block: int = 4096):
        self.rng = rng
        self.scale = scale
        self.width = width
        self.block = block
        self.buf = np.zeros((0, width))
        self.i = 0

    def take(self, n: int) -> npt.NDArray[np.float64]:
        if self.i + n > self.buf.shape[0]:
            fresh = self.rng.normal(0.0, self.scale, (max(self.block, n), self.width))
            self.buf = np.concatenate((self.buf[self.i :], fresh))
            self.i = 0
        out = self.buf[self.i : self.i + n]
        self.i += n
        return out


# ------------------------------------------------------------------------------- parts ---

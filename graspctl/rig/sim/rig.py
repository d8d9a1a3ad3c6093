"""The simulated reference rig: a Shadow-kinematics hand with BioTac SP and FSR pads on a lift.

:class:`SimRig` implements every interface of :mod:`graspctl.rig.base` over one MuJoCo model
(:mod:`graspctl.rig.sim.scene`), run by :class:`~graspctl.rig.sim.engine.Engine` (the step loop
and the sensor pipeline; its docstring says how the sensors stay cheap, and what an absent and
a missing sensor are). :class:`SimHand` and :class:`SimArm` command and read it; the clock and
the sensor readers are in :mod:`.readers`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from graspctl.control.params import Approach
from graspctl.errors import RigError, SafetyError
from graspctl.frames import (
    FINGERS,
    ArmCommand,
    ArmMode,
    ArmState,
    HandCommand,
    JointState,
    frozen_new,
    joint_name,
)
from graspctl.profiles import ObjectProfile, RigProfile
from graspctl.rig.base import Connection, JointLimit, check_hand_command
from graspctl.rig.sim.engine import Engine
from graspctl.rig.sim.readers import SimClock, SimFsr, SimTactile, SimTruthSource
from graspctl.rig.sim.scene import ALL_JOINTS, Placement

MAX_LIFT_SPEED_MPS = 0.5
"""The fastest lift :meth:`SimArm.command_arm` accepts."""
SAFE_TORQUE_FRACTION = 0.3
"""make_safe(): servos hold where they are with this fraction of their torque."""
_ALL_KEYS = frozenset(ALL_JOINTS)
"""Every joint: a command naming all of them can be remembered as the last one (command())."""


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
        # The last command that named every joint and the targets it gave (command()).
        self._last_cmd: Mapping[str, float] | None = None
        self._last_targets: dict[str, float] | None = None
        # Each coupled finger's (J1, J2, J1's and J2's upper target limits) for command().
        self._coupled: list[tuple[str, str, float, float]] = []
        for f in FINGERS[:-1]:
            j1, j2 = joint_name(f, 1), joint_name(f, 2)
            if j1 in self._limits and j2 in self._limits:
                hi2 = self._limits[j2].upper_rad
                self._coupled.append((j1, j2, min(self._limits[j1].upper_rad, hi2), hi2))

    @property
    def joint_limits(self) -> Mapping[str, JointLimit]:
        return self._limits

    def read_joints(self) -> JointState:
        e = self._rig._engine or self._rig._eng()  # _eng(): the error when not connected
        q = e.q_view if e.q_view is not None else e.qpos[e.q_span]
        effort = e.effort_view if e.effort_view is not None else e.act_force[e.act_span]
        return frozen_new(
            JointState,
            {
                "stamp_ns": e.steps * e.dt_ns,
                "position_rad": dict(zip(ALL_JOINTS, q.tolist(), strict=True)),
                "effort_nm": dict(zip(ALL_JOINTS, effort.tolist(), strict=True)),
            },
        )

    def command(self, cmd: HandCommand) -> None:
        """Position targets. J1/J2 of a finger go through J0 = J1 + J2 as on the Shadow hand.

        Each finger's J1 and J2 targets are summed (a joint not named keeps its current target)
        and split again, J2 first up to its limit, then J1 (paper eq. 1), which is what Shadow's
        J0 position controller does with the sum. A target outside ``joint_limits`` or an
        unknown joint raises :class:`SafetyError` and nothing of the command is applied.
        """
        e = self._rig._engine or self._rig._eng()
        got = cmd.targets_rad
        if e.targets is self._last_targets and got == self._last_cmd:
            # The command before again (the controller holds its targets most ticks), every
            # joint named, and nothing has moved the targets since: they would come out the
            # same (the split below depends on the command alone then), and it passed the
            # check. (== takes -0.0 for 0.0: a zero target of either sign drives the servo
            # the same.)
            return
        check_hand_command(cmd, self._limits)
        new = dict(e.targets)
        new.update(got)
        for j1, j2, hi1, hi2 in self._coupled:
            if j1 in got or j2 in got:
                j0 = new[j1] + new[j2]
                t2 = min(max(j0, 0.0), hi2)
                new[j2] = t2
                new[j1] = min(max(j0 - t2, 0.0), hi1)
        e.targets = new
        e._apply_targets()
        full = got.keys() == _ALL_KEYS
        self._last_cmd = dict(got) if full else None
        self._last_targets = new if full else None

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
        e = self._rig._engine or self._rig._eng()
        return frozen_new(
            ArmState,
            {
                "stamp_ns": e.steps * e.dt_ns,
                "height_m": e.qpos.item(e.arm_z_q),  # the float, without a numpy scalar
                "velocity_mps": e.qvel.item(e.arm_z_v),
            },
        )

    def command_arm(self, cmd: ArmCommand) -> None:
        e = self._rig._engine or self._rig._eng()
        if cmd.mode is ArmMode.HOLD and e.arm_stopping:
            return  # already coming to rest (the controller repeats HOLD every tick)
        a, ctrl, actrange = e.arm_z_act, e.ctrl, e.actrange
        lo, hi = e.arm_z_range
        if cmd.mode is ArmMode.STOP:
            self.stop()
            return
        ref = float(e.act_state[e.arm_z_actadr])
        e.arm_move, e.arm_stopping = None, False
        if cmd.mode is ArmMode.HOLD:
            v = float(ctrl[a])
            accel = e.rig.sim.arm_acceleration_mps2
            if v != 0.0:
                # Still moving: come to rest at the acceleration (v^2 / 2a further on), as the
                # real arm's move does, not within one servo time constant.
                stop_at = ref + math.copysign(v * v / (2.0 * accel), v)
                actrange[a] = (min(ref, stop_at), max(ref, stop_at))
                e.arm_move, e.arm_stopping = (stop_at, abs(v), accel), True
                return
            actrange[a] = (ref - 1e-9, ref + 1e-9)
            return
        h = cmd.target_height_m
        if not math.isfinite(h) or not lo <= h <= hi:
            raise SafetyError(f"arm target height {h:.3f} m outside [{lo:.2f}, {hi:.2f}] m")
        if not 0.0 < cmd.speed_mps <= MAX_LIFT_SPEED_MPS:
            raise SafetyError(f"arm speed {cmd.speed_mps} m/s outside (0, {MAX_LIFT_SPEED_MPS}]")
        # The reference integrates the velocity and saturates at the target (actrange); the
        # velocity ramps at the rig's arm acceleration (advance_to), as a UR's movel does.
        actrange[a] = (min(ref, h), max(ref, h))
        if h == ref:
            ctrl[a] = 0.0
            e.arm_move = None
            return
        if (float(ctrl[a]) > 0.0) != (h > ref):
            ctrl[a] = 0.0  # a move the other way starts from rest
        e.arm_move = (h, cmd.speed_mps, e.rig.sim.arm_acceleration_mps2)

    def stop(self) -> None:
        e = self._rig._eng_or_none()
        if e is None:
            return
        m, d, a = e.m, e.d, e.arm_z_act
        z = float(d.qpos[e.arm_z_q])
        e.arm_move, e.arm_stopping = None, False
        d.ctrl[a] = 0.0
        d.act[m.actuator_actadr[a]] = z
        m.actuator_actrange[a] = (z - 1e-9, z + 1e-9)


class SimRig(Connection):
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
        approach: Approach = "side",
    ) -> None:
        self.profile = rig
        self.approach: Approach = approach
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
        self._engine: Engine | None = None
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
            self._engine = Engine(self.profile, self.object, self.seed, self.absent, self.approach)

    def close(self) -> None:
        self._engine = None

    def _eng(self) -> Engine:
        if self._engine is None:
            raise RigError("simulated rig is not connected (use connect() or 'with')")
        return self._engine

    def _eng_or_none(self) -> Engine | None:
        return self._engine

    # simulator extras
    def pull_force_n(self) -> float:
        """The pull test's downward force on the object now (``sim.hold_pull_n_per_s``; 0
        before it starts and without one)."""
        return self._eng().pull_force_n()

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
            "palm_tilt_deg": list(p.palm_tilt_deg),
            "approach": p.approach,
            "absent": sorted(self.absent),
        }

    def render(
        self, path: str | Path, camera: str = "side", width: int = 640, height: int = 480
    ) -> Path:
        """Write a PNG of the scene now (offscreen; see :mod:`graspctl.rig.sim.render`)."""
        from graspctl.rig.sim.render import render_png

        m, d = self.physics
        return render_png(m, d, Path(path), camera=camera, width=width, height=height)

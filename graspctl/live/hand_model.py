"""The simulated hand as a URDF and as per-tick link transforms, both from the MuJoCo scene.

The robot description is generated, not drawn by hand: every body of the scene's ``arm``
subtree (arm, palm, knuckles, phalanges, thumb) becomes a URDF link with its visual geoms
(capsules as cylinders: URDF has no capsule), every body with one hinge a revolute joint
named as the Shadow joint it carries (``rh_FFJ3`` ...), the others fixed; the object is a
second link on a floating joint from ``world``, and so is the arm (its three slide joints
are one floating joint here: the lift is a pose, not a URDF joint).

Transforms come from MuJoCo's own forward kinematics on a private ``MjData`` (never the
simulator's): measured joint angles, the arm's height above its start and the object's pose
from the simulator's truth go into ``qpos``, ``mj_kinematics`` places every body, and each
link's pose is expressed in its URDF parent (``parent^-1 * child``), the tree Foxglove's 3D
panel walks. On a real rig the same model is built from the rig profile (joint limits) with
a nominal placement, and the object is left where the scene put it (no truth there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import numpy.typing as npt

from graspctl.frames import ArmState, JointState, SimTruth

WORLD_FRAME = "world"
ROOT_BODY = "arm"
OBJECT_BODY = "object"

_SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX = 2, 3, 4, 5, 6  # mujoco.mjtGeom values
_SLIDE, _HINGE = 2, 3  # mujoco.mjtJoint values


@dataclass(frozen=True)
class LinkTransform:
    """The pose of ``child`` in ``parent``: translation (m) and quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation_xyzw: tuple[float, float, float, float]


def link_name(body: str) -> str:
    """Shadow's link name (sr_description, prefix ``rh_``) of a scene body: ``ff_distal`` ->
    ``rh_ffdistal``, ``palm`` -> ``rh_palm``, ``arm`` -> ``rh_forearm``; the object keeps its
    name. The log's frame_ids use the same names, so its messages sit on the links."""
    if body == OBJECT_BODY:
        return body
    if body == ROOT_BODY:
        return "rh_forearm"
    return "rh_" + body.replace("_", "")


def _rpy(q_wxyz: npt.ArrayLike) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = (float(v) for v in np.asarray(q_wxyz, dtype=float))
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _v(values: Any) -> str:
    return " ".join(f"{float(v):.6g}" for v in values)


class HandModel:
    """One scene's hand and object: its URDF text and its link transforms for a tick.

    ``model`` is a ``mujoco.MjModel`` of the scene (graspctl.rig.sim.scene.build_mjcf);
    ``start_qpos`` is the scene's ``qpos`` when the trial starts (arm and object placement),
    the model's ``qpos0`` when None.
    """

    def __init__(self, model: Any, start_qpos: npt.ArrayLike | None = None) -> None:
        import mujoco

        self._mj = mujoco
        m = model
        self.m = m
        self.d = mujoco.MjData(m)
        self._q0 = np.array(m.qpos0 if start_qpos is None else start_qpos, dtype=float)
        self.d.qpos[:] = self._q0
        root = m.body(ROOT_BODY).id
        self._obj = m.body(OBJECT_BODY).id
        self.bodies: list[int] = [b for b in range(1, m.nbody) if self._under(b, root)]
        self.bodies.append(self._obj)
        self.names = {b: link_name(m.body(b).name) for b in self.bodies}
        self.parents = np.array(
            [0 if b in (root, self._obj) else int(m.body_parentid[b]) for b in self.bodies]
        )
        self._hinge_qadr: dict[str, int] = {}
        for j in range(m.njnt):
            if m.jnt_type[j] == _HINGE and self._under(int(m.jnt_bodyid[j]), root):
                self._hinge_qadr[m.joint(j).name] = int(m.jnt_qposadr[j])
        self._arm_z = int(m.joint("arm_z").qposadr[0])
        self._obj_q = int(m.jnt_qposadr[m.body_jntadr[self._obj]])
        self._obj_ipos = np.array(m.body_ipos[self._obj], dtype=float)
        self._ids = np.array(self.bodies)
        self._parent_frames = [self._frame(int(p)) for p in self.parents]
        self._child_frames = [self.names[b] for b in self.bodies]

    def _under(self, body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = int(self.m.body_parentid[body])
        return False

    def _frame(self, b: int) -> str:
        return WORLD_FRAME if b == 0 else self.names[b]

    # ------------------------------------------------------------------------- URDF ---

    def urdf(self, name: str = "graspctl_sim_hand") -> str:
        """The hand and the object as URDF text (visual geometry only)."""
        m = self.m
        out = [f"<robot name={quoteattr(name)}>", f'  <link name="{WORLD_FRAME}"/>']
        for b, parent in zip(self.bodies, self.parents, strict=True):
            out.append(f"  <link name={quoteattr(self.names[b])}>")
            for g in range(m.ngeom):
                if m.geom_bodyid[g] == b:
                    out.extend(self._visual(g))
            out.append("  </link>")
            out.append(self._joint(b, int(parent)))
        out.append("</robot>")
        return "\n".join(out) + "\n"

    def _visual(self, g: int) -> list[str]:
        m = self.m
        typ = int(m.geom_type[g])
        size = m.geom_size[g]
        if typ in (_SPHERE,):
            shape = f'<sphere radius="{size[0]:.6g}"/>'
        elif typ == _ELLIPSOID:  # URDF has no ellipsoid: its largest sphere
            shape = f'<sphere radius="{max(size):.6g}"/>'
        elif typ in (_CAPSULE, _CYLINDER):
            length = 2 * size[1] + (2 * size[0] if typ == _CAPSULE else 0.0)
            shape = f'<cylinder radius="{size[0]:.6g}" length="{length:.6g}"/>'
        elif typ == _BOX:
            shape = f'<box size="{_v(2 * size[:3])}"/>'
        else:  # planes, meshes, height fields: not part of the hand or the objects here
            return []
        rgba = m.geom_rgba[g]
        return [
            "    <visual>",
            f'      <origin xyz="{_v(m.geom_pos[g])}" rpy="{_v(_rpy(m.geom_quat[g]))}"/>',
            f"      <geometry>{shape}</geometry>",
            f'      <material name="g{g}"><color rgba="{_v(rgba)}"/></material>',
            "    </visual>",
        ]

    def _joint(self, b: int, parent: int) -> str:
        m = self.m
        child = quoteattr(self.names[b])
        par = quoteattr(self._frame(parent))
        if parent == 0:  # arm and object: posed by /tf every tick
            return (
                f'  <joint name={quoteattr(self.names[b] + "_pose")} type="floating">'
                f"<parent link={par}/><child link={child}/></joint>"
            )
        origin = f'<origin xyz="{_v(m.body_pos[b])}" rpy="{_v(_rpy(m.body_quat[b]))}"/>'
        hinges = [
            j
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b])
            if m.jnt_type[j] == _HINGE
        ]
        if len(hinges) != 1:
            return (
                f'  <joint name={quoteattr(self.names[b] + "_fixed")} type="fixed">'
                f"<parent link={par}/><child link={child}/>{origin}</joint>"
            )
        j = hinges[0]
        lo, hi = m.jnt_range[j]
        return (
            f'  <joint name={quoteattr(m.joint(j).name)} type="revolute">'
            f"<parent link={par}/><child link={child}/>{origin}"
            f'<axis xyz="{_v(m.jnt_axis[j])}"/>'
            f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="1" velocity="10"/></joint>'
        )

    # ------------------------------------------------------------------- transforms ---

    def transforms(
        self,
        joints: JointState | None,
        arm: ArmState | None,
        truth: SimTruth | None,
    ) -> list[LinkTransform]:
        """Every link's pose in its URDF parent for this tick's measurements."""
        q = self.d.qpos
        if joints is not None:
            for name, value in joints.position_rad.items():
                adr = self._hinge_qadr.get(name)
                if adr is not None:
                    q[adr] = value
        if arm is not None:
            q[self._arm_z] = self._q0[self._arm_z] + arm.height_m
        if truth is not None:
            w, x, y, z = truth.object_quat
            quat = np.array([w, x, y, z], dtype=float)
            rot = np.empty(9)
            self._mj.mju_quat2Mat(rot, quat)
            # Truth gives the centre of mass; the free joint holds the body frame's origin.
            pos = np.asarray(truth.object_pos_m, dtype=float) - rot.reshape(3, 3) @ self._obj_ipos
            q[self._obj_q : self._obj_q + 3] = pos
            q[self._obj_q + 3 : self._obj_q + 7] = quat
        self._mj.mj_kinematics(self.m, self.d)
        return self._relative()

    def _relative(self) -> list[LinkTransform]:
        d = self.d
        ids, par = self._ids, self.parents
        xpos, xquat = d.xpos, d.xquat
        rp = d.xmat[par].reshape(-1, 3, 3)
        # R_parent^T (x_child - x_parent), and q_parent^-1 q_child.
        t = np.matmul(rp.transpose(0, 2, 1), (xpos[ids] - xpos[par])[:, :, None])[:, :, 0]
        qr = _quat_mul(_quat_conj(xquat[par]), xquat[ids])
        rows = np.concatenate([t, qr[:, 1:], qr[:, :1]], axis=1).tolist()
        return [
            LinkTransform(pf, cf, (r[0], r[1], r[2]), (r[3], r[4], r[5], r[6]))
            for pf, cf, r in zip(self._parent_frames, self._child_frames, rows, strict=True)
        ]

    @property
    def frames(self) -> list[tuple[str, str]]:
        """(parent, child) of each link transform, in the order of :meth:`transforms`."""
        return list(zip(self._parent_frames, self._child_frames, strict=True))

    def transforms_batch(
        self,
        joint_names: list[str],
        positions: npt.NDArray[np.float64],
        arm_height_m: npt.NDArray[np.float64] | None,
        object_pos_m: npt.NDArray[np.float64] | None,
        object_quat_wxyz: npt.NDArray[np.float64] | None,
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """:meth:`transforms` for N rows at once (the log's /tf, written off the loop):
        ``positions`` (N, J) in ``joint_names`` order (NaN: keep the previous row's value),
        arm heights (N,), object centre-of-mass positions (N, 3) and quaternions (N, 4), each
        None to leave that part where the scene put it. Returns translations (N, L, 3) and
        rotations (N, L, 4, x y z w), L in :attr:`frames` order."""
        mj, m, d = self._mj, self.m, self.d
        n = positions.shape[0]
        pairs = [
            (k, self._hinge_qadr[j]) for k, j in enumerate(joint_names) if j in self._hinge_qadr
        ]
        cols = np.array([k for k, _ in pairs], dtype=np.intp)
        adrs = np.array([a for _, a in pairs], dtype=np.intp)
        q = d.qpos
        # Every row's qpos first, in whole columns (~90 us a row of small numpy calls when
        # done row by row), so the loop below is one copy in, the kinematics and three
        # copies out. The values are those the row-by-row fill gave: a NaN (or inf) keeps
        # the latest finite value of its column, the state before this batch where none.
        qs = np.tile(q, (n, 1))
        if n and cols.size:
            vals = positions[:, cols]
            rows = np.where(np.isfinite(vals), np.arange(n)[:, None], -1)
            np.maximum.accumulate(rows, axis=0, out=rows)
            filled = np.take_along_axis(vals, np.maximum(rows, 0), axis=0)
            qs[:, adrs] = np.where(rows >= 0, filled, q[adrs])
        if arm_height_m is not None:
            qs[:, self._arm_z] = self._q0[self._arm_z] + arm_height_m[:n]
        if object_pos_m is not None and object_quat_wxyz is not None:
            rot = np.empty((n, 9))
            for i in range(n):
                mj.mju_quat2Mat(rot[i], object_quat_wxyz[i])
            # Truth gives the centre of mass; the free joint holds the body frame's origin.
            # (A stacked matmul runs the one-matrix product's loop per row: the same bits.)
            oq = self._obj_q
            qs[:, oq : oq + 3] = object_pos_m[:n] - np.matmul(rot.reshape(n, 3, 3), self._obj_ipos)
            qs[:, oq + 3 : oq + 7] = object_quat_wxyz[:n]
        nb = m.nbody
        xpos = np.empty((n, nb, 3))
        xquat = np.empty((n, nb, 4))
        xmat = np.empty((n, nb, 9))
        # MjData's attributes are new views at every access: taken once (they never move)
        dpos, dquat, dmat = d.xpos, d.xquat, d.xmat
        kin = mj.mj_kinematics
        for i in range(n):
            q[:] = qs[i]
            kin(m, d)
            xpos[i] = dpos
            xquat[i] = dquat
            xmat[i] = dmat
        ids, par = self._ids, self.parents  # par: body ids, the world (body 0) included
        pq = xquat[:, par].reshape(-1, 4)
        cq = xquat[:, ids].reshape(-1, 4)
        rp = xmat[:, par].reshape(-1, 9)
        dx = (xpos[:, ids] - xpos[:, par]).reshape(-1, 3, 1)
        t = np.matmul(rp.reshape(-1, 3, 3).transpose(0, 2, 1), dx)[:, :, 0]
        qr = _quat_mul(_quat_conj(pq), cq)
        return t.reshape(n, -1, 3), np.concatenate([qr[:, 1:], qr[:, :1]], axis=1).reshape(n, -1, 4)

    def world_pose(self, body: str) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(position, quaternion w x y z) of a body in the world after the last transforms()."""
        b = self.m.body(body).id
        return np.array(self.d.xpos[b]), np.array(self.d.xquat[b])


def _quat_conj(q: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    out: npt.NDArray[np.float64] = q * np.array([1.0, -1.0, -1.0, -1.0])
    return out


def _quat_mul(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=1,
    )


def model_for_trial(rig: Any, rig_profile: Any, obj: Any, seed: int) -> HandModel:
    """The hand model of a trial: the simulator's own scene when the rig is simulated (its
    placement and start pose), else the scene built from the profiles with the seed's nominal
    placement (the hand's geometry and joint limits are the profile's either way)."""
    physics: tuple[Any, Any] | None = None
    try:
        physics = rig.physics
    except Exception:  # a real rig has no physics; a failing one is not the live view's concern
        physics = None
    if physics is not None:
        m, d = physics
        return HandModel(m, np.array(d.qpos))
    import mujoco

    from graspctl.rig.sim.placement import clear_placement, sample_placement
    from graspctl.rig.sim.scene import build_mjcf

    placement = clear_placement(rig_profile, obj, sample_placement(obj, seed))
    m = mujoco.MjModel.from_xml_string(build_mjcf(rig_profile, obj, placement))
    return HandModel(m)
